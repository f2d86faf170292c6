//! Exact solution of the one-dimensional special-relativistic Riemann problem for an ideal gas
//! with no tangential velocities (Martí & Müller 1994; 2003, Living Rev. Relativ. 6, 7, section
//! 4.1-4.2). Formulas are in `docs/equations.md`, section 5.
//!
//! The solution consists of a left wave (rarefaction or shock), a contact discontinuity moving
//! at v*, and a right wave, separating the constant states L, L*, R*, R. The pressure p* and
//! velocity v* of the intermediate states solve v_L*(p*) = v_R*(p*), found by bisection on a
//! monotone function.

/// A constant state.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct State {
    /// Rest-frame density.
    pub rho: f64,
    /// Pressure.
    pub p: f64,
    /// Velocity (normal to the discontinuity).
    pub v: f64,
}

/// The kind of a nonlinear wave.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Wave {
    /// Rarefaction with head and tail speeds.
    Rarefaction {
        /// Speed of the wave's head (into the undisturbed state).
        head: f64,
        /// Speed of the wave's tail (at the intermediate state).
        tail: f64,
    },
    /// Shock with its speed.
    Shock {
        /// Shock speed.
        speed: f64,
    },
}

/// The solved Riemann problem.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Solution {
    /// Adiabatic exponent.
    pub gamma: f64,
    /// Left state.
    pub left: State,
    /// Right state.
    pub right: State,
    /// Pressure of the intermediate states.
    pub p_star: f64,
    /// Velocity of the intermediate states (the contact speed).
    pub v_star: f64,
    /// Density of L* (left of the contact).
    pub rho_left_star: f64,
    /// Density of R* (right of the contact).
    pub rho_right_star: f64,
    /// The left wave.
    pub left_wave: Wave,
    /// The right wave.
    pub right_wave: Wave,
}

/// Errors of the solver.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum RiemannError {
    /// A state is unphysical (rho <= 0, p <= 0, |v| >= 1) or Gamma is not in (1, 2].
    InvalidInput(&'static str, f64),
    /// The states separate into vacuum (not handled).
    Vacuum,
}

impl core::fmt::Display for RiemannError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            RiemannError::InvalidInput(what, v) => write!(f, "invalid Riemann input: {what} = {v}"),
            RiemannError::Vacuum => write!(f, "the Riemann problem generates vacuum"),
        }
    }
}

impl std::error::Error for RiemannError {}

fn enthalpy(gamma: f64, rho: f64, p: f64) -> f64 {
    1.0 + gamma * p / ((gamma - 1.0) * rho)
}

/// Sound speed c_s^2 = Gamma p / (rho h).
fn sound_speed(gamma: f64, rho: f64, p: f64) -> f64 {
    (gamma * p / (rho * enthalpy(gamma, rho, p))).sqrt()
}

/// Side of a wave: the left wave moves into the left state (sign -1), the right one into the
/// right state (sign +1).
#[derive(Clone, Copy, PartialEq, Eq)]
enum Side {
    Left,
    Right,
}

impl Side {
    fn sign(self) -> f64 {
        match self {
            Side::Left => -1.0,
            Side::Right => 1.0,
        }
    }
}

/// Velocity behind a rarefaction connecting state `a` to pressure `p` along the isentrope
/// p = K rho^Gamma (Martí & Müller 2003, eq. 4.11-4.12):
/// v = [(1 + v_a) A - (1 - v_a)] / [(1 + v_a) A + (1 - v_a)],
/// A = [((sqrt(G-1) - c)/(sqrt(G-1) + c)) ((sqrt(G-1) + c_a)/(sqrt(G-1) - c_a))]^(-+2/sqrt(G-1)),
/// with the upper exponent sign (+) for the left wave. Also returns the density.
fn rarefaction(gamma: f64, a: &State, p: f64, side: Side) -> (f64, f64) {
    let rho = a.rho * (p / a.p).powf(1.0 / gamma);
    let c = sound_speed(gamma, rho, p);
    let ca = sound_speed(gamma, a.rho, a.p);
    let sg = (gamma - 1.0).sqrt();
    let ratio = ((sg - c) / (sg + c)) * ((sg + ca) / (sg - ca));
    let exponent = -side.sign() * 2.0 / sg;
    let big_a = ratio.powf(exponent);
    let v = ((1.0 + a.v) * big_a - (1.0 - a.v)) / ((1.0 + a.v) * big_a + (1.0 - a.v));
    (v, rho)
}

/// Velocity, density and shock speed behind a shock into state `a` with post-shock pressure
/// `p` (Martí & Müller 2003, eqs. 4.3-4.9): the Taub adiabat for an ideal gas gives h_b from
/// (1 + (G-1)(p_a - p)/(G p)) h_b^2 - ((G-1)(p_a - p)/(G p)) h_b + h_a (p_a - p)/rho_a - h_a^2 = 0,
/// rho_b = G p / ((G - 1)(h_b - 1)), mass flux j^2 = (p - p_a)/(h_a/rho_a - h_b/rho_b),
/// shock speed V_s = (rho_a^2 W_a^2 v_a +- |j| sqrt(j^2 + rho_a^2 W_a^2 (1 - v_a^2)))/(rho_a^2 W_a^2 + j^2),
/// and v_b = (h_a W_a v_a + W_s (p - p_a)/j)/(h_a W_a + (p - p_a)(W_s v_a/j + 1/(rho_a W_a))),
/// with j > 0 for the right wave and j < 0 for the left one.
fn shock(gamma: f64, a: &State, p: f64, side: Side) -> (f64, f64, f64) {
    let ha = enthalpy(gamma, a.rho, a.p);
    let k = (gamma - 1.0) * (a.p - p) / (gamma * p);
    let qa = 1.0 + k;
    let qb = -k;
    let qc = ha * (a.p - p) / a.rho - ha * ha;
    let hb = (-qb + (qb * qb - 4.0 * qa * qc).sqrt()) / (2.0 * qa);
    let rho_b = gamma * p / ((gamma - 1.0) * (hb - 1.0));
    let j2 = (p - a.p) / (ha / a.rho - hb / rho_b);
    let j = side.sign() * j2.sqrt();
    let wa2 = 1.0 / (1.0 - a.v * a.v);
    let wa = wa2.sqrt();
    let r2w2 = a.rho * a.rho * wa2;
    let vs = (r2w2 * a.v + j * (j2 + r2w2 * (1.0 - a.v * a.v)).sqrt()) / (r2w2 + j2);
    let ws = 1.0 / (1.0 - vs * vs).sqrt();
    let vb = (ha * wa * a.v + ws * (p - a.p) / j)
        / (ha * wa + (p - a.p) * (ws * a.v / j + 1.0 / (a.rho * wa)));
    (vb, rho_b, vs)
}

/// Velocity and density behind the wave into `a` at intermediate pressure `p`.
fn behind(gamma: f64, a: &State, p: f64, side: Side) -> (f64, f64) {
    if p < a.p {
        rarefaction(gamma, a, p, side)
    } else {
        let (v, rho, _) = shock(gamma, a, p, side);
        (v, rho)
    }
}

/// Solves the Riemann problem with ideal-gas exponent `gamma` in (1, 2].
pub fn solve(gamma: f64, left: State, right: State) -> Result<Solution, RiemannError> {
    if !(gamma > 1.0 && gamma <= 2.0) {
        return Err(RiemannError::InvalidInput("gamma", gamma));
    }
    for s in [&left, &right] {
        if !(s.rho > 0.0 && s.rho.is_finite()) {
            return Err(RiemannError::InvalidInput("rho", s.rho));
        }
        if !(s.p > 0.0 && s.p.is_finite()) {
            return Err(RiemannError::InvalidInput("p", s.p));
        }
        if !(s.v.abs() < 1.0) {
            return Err(RiemannError::InvalidInput("v", s.v));
        }
    }
    // f(p) = v_L*(p) - v_R*(p) decreases monotonically in p.
    let f =
        |p: f64| behind(gamma, &left, p, Side::Left).0 - behind(gamma, &right, p, Side::Right).0;
    let mut lo = 1e-14 * left.p.min(right.p);
    if f(lo) < 0.0 {
        return Err(RiemannError::Vacuum);
    }
    let mut hi = left.p.max(right.p);
    while f(hi) > 0.0 {
        lo = hi;
        hi *= 2.0;
    }
    for _ in 0..300 {
        let mid = 0.5 * (lo + hi);
        if f(mid) > 0.0 {
            lo = mid;
        } else {
            hi = mid;
        }
        if hi - lo <= 1e-15 * hi {
            break;
        }
    }
    let p_star = 0.5 * (lo + hi);
    let (v_l, rho_l) = behind(gamma, &left, p_star, Side::Left);
    let (v_r, rho_r) = behind(gamma, &right, p_star, Side::Right);
    let v_star = 0.5 * (v_l + v_r);
    let wave = |a: &State, rho_star: f64, side: Side| -> Wave {
        if p_star < a.p {
            let ca = sound_speed(gamma, a.rho, a.p);
            let cs = sound_speed(gamma, rho_star, p_star);
            let s = side.sign();
            Wave::Rarefaction {
                head: (a.v + s * ca) / (1.0 + s * a.v * ca),
                tail: (v_star + s * cs) / (1.0 + s * v_star * cs),
            }
        } else {
            Wave::Shock {
                speed: shock(gamma, a, p_star, side).2,
            }
        }
    };
    Ok(Solution {
        gamma,
        left,
        right,
        p_star,
        v_star,
        rho_left_star: rho_l,
        rho_right_star: rho_r,
        left_wave: wave(&left, rho_l, Side::Left),
        right_wave: wave(&right, rho_r, Side::Right),
    })
}

impl Solution {
    /// The state at similarity coordinate xi = (x - x0) / t.
    pub fn sample(&self, xi: f64) -> State {
        let g = self.gamma;
        if xi < self.v_star {
            self.sample_side(
                xi,
                &self.left,
                self.left_wave,
                self.rho_left_star,
                Side::Left,
            )
        } else {
            self.sample_side(
                xi,
                &self.right,
                self.right_wave,
                self.rho_right_star,
                Side::Right,
            )
        }
        .unwrap_or_else(|| {
            // Inside a rarefaction fan: solve lambda(p) = xi for p by bisection, with
            // lambda = (v + s c) / (1 + s v c) along the isentrope from the outer state.
            let (a, side) = if xi < self.v_star {
                (self.left, Side::Left)
            } else {
                (self.right, Side::Right)
            };
            let s = side.sign();
            let lam = |p: f64| {
                let (v, rho) = rarefaction(g, &a, p, side);
                let c = sound_speed(g, rho, p);
                (v + s * c) / (1.0 + s * v * c)
            };
            let (mut lo, mut hi) = (self.p_star, a.p);
            for _ in 0..200 {
                let mid = 0.5 * (lo + hi);
                // For the left fan lambda decreases with p (the head, at p_a, is leftmost).
                let go_up = if side == Side::Left {
                    lam(mid) > xi
                } else {
                    lam(mid) < xi
                };
                if go_up {
                    lo = mid;
                } else {
                    hi = mid;
                }
            }
            let p = 0.5 * (lo + hi);
            let (v, rho) = rarefaction(g, &a, p, side);
            State { rho, p, v }
        })
    }

    /// The state on one side of the contact, or None inside a rarefaction fan.
    fn sample_side(
        &self,
        xi: f64,
        outer: &State,
        wave: Wave,
        rho_star: f64,
        side: Side,
    ) -> Option<State> {
        let star = State {
            rho: rho_star,
            p: self.p_star,
            v: self.v_star,
        };
        let s = side.sign();
        match wave {
            Wave::Shock { speed } => Some(if s * (xi - speed) > 0.0 { *outer } else { star }),
            Wave::Rarefaction { head, tail } => {
                if s * (xi - head) >= 0.0 {
                    Some(*outer)
                } else if s * (xi - tail) <= 0.0 {
                    Some(star)
                } else {
                    None
                }
            }
        }
    }
}
