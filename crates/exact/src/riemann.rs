//! Exact solution of the one-dimensional special-relativistic Riemann problem for an ideal gas
//! (Martí & Müller 1994; 2003, Living Rev. Relativ. 6, 7, section 4.1-4.2), with velocities
//! tangential to the initial discontinuity (Pons, Martí & Müller 2000, J. Fluid Mech. 422, 125).
//! Formulas are in `docs/equations.md`, section 5.
//!
//! The solution consists of a left wave (rarefaction or shock), a contact discontinuity moving
//! at v*, and a right wave, separating the constant states L, L*, R*, R. The pressure p* and
//! normal velocity v* of the intermediate states solve v_L*(p*) = v_R*(p*), found by bisection
//! on a monotone function. Across both kinds of wave h W v_t is invariant (Pons et al. 2000);
//! without tangential velocity the rarefaction has a closed form, with it the normal velocity
//! follows from an ordinary differential equation in p, integrated here by RK4 in ln p.

/// A constant state.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct State {
    /// Rest-frame baryon number density (the name the other modules and grsph use).
    pub n: f64,
    /// Pressure.
    pub p: f64,
    /// Velocity normal to the discontinuity (along x).
    pub v: f64,
    /// Velocity tangential to the discontinuity (along y); v^2 + vt^2 < 1.
    pub vt: f64,
}

/// A standard Riemann problem: adiabatic index, the two states and the time its published
/// figures are drawn at (the interface at x0; the solution is self-similar in (x - x0) / t).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Preset {
    /// Adiabatic index Gamma.
    pub gamma: f64,
    /// State left of the interface.
    pub left: State,
    /// State right of the interface.
    pub right: State,
    /// The time of the published figures.
    pub t_end: f64,
}

impl Preset {
    /// Martí & Müller (2003, Living Rev. Relativ. 6, 7), problem 1: a mildly relativistic
    /// blast wave, left n = 10, p = 40/3, right n = 1 and cold, Gamma = 5/3, t = 0.4. The
    /// cold state's pressure is 1e-6 here, as in grsph's scenes (a positive value keeps its
    /// sound speed defined).
    pub fn marti_mueller_1() -> Self {
        Self {
            gamma: 5.0 / 3.0,
            left: State::normal(10.0, 40.0 / 3.0, 0.0),
            right: State::normal(1.0, 1e-6, 0.0),
            t_end: 0.4,
        }
    }

    /// Martí & Müller (2003), problem 2: the strong blast wave, left n = 1, p = 1000, right
    /// n = 1, p = 0.01, Gamma = 5/3, t = 0.4.
    pub fn marti_mueller_2() -> Self {
        Self {
            gamma: 5.0 / 3.0,
            left: State::normal(1.0, 1000.0, 0.0),
            right: State::normal(1.0, 0.01, 0.0),
            t_end: 0.4,
        }
    }

    /// The exact solution of this problem.
    pub fn solve(&self) -> Result<Solution, RiemannError> {
        solve(self.gamma, self.left, self.right)
    }
}

impl State {
    /// A state without tangential velocity.
    pub fn normal(n: f64, p: f64, v: f64) -> Self {
        Self { n, p, v, vt: 0.0 }
    }

    /// Lorentz factor W = (1 - v^2 - vt^2)^(-1/2).
    pub fn lorentz(&self) -> f64 {
        1.0 / (1.0 - self.v * self.v - self.vt * self.vt).sqrt()
    }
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
    pub n_left_star: f64,
    /// Density of R* (right of the contact).
    pub n_right_star: f64,
    /// Tangential velocity of L*.
    pub vt_left_star: f64,
    /// Tangential velocity of R*.
    pub vt_right_star: f64,
    /// The left wave.
    pub left_wave: Wave,
    /// The right wave.
    pub right_wave: Wave,
}

/// Errors of the solver.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum RiemannError {
    /// A state is unphysical (n <= 0, p <= 0, |v| >= 1) or Gamma is not in (1, 2].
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

fn enthalpy(gamma: f64, n: f64, p: f64) -> f64 {
    1.0 + gamma * p / ((gamma - 1.0) * n)
}

/// Sound speed c_s^2 = Gamma p / (n h).
fn sound_speed(gamma: f64, n: f64, p: f64) -> f64 {
    (gamma * p / (n * enthalpy(gamma, n, p))).sqrt()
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

/// Tangential velocity at normal velocity `v` and enthalpy `h` for the invariant A = h W vt:
/// vt^2 (h^2 + A^2) = A^2 (1 - v^2).
fn tangential(big_a: f64, h: f64, v: f64) -> f64 {
    if big_a == 0.0 {
        return 0.0;
    }
    big_a.signum() * (big_a * big_a * (1.0 - v * v) / (h * h + big_a * big_a)).sqrt()
}

/// Characteristic speed lambda_-+ (left/right) of a state with normal velocity v, tangential
/// vt and sound speed c (docs/equations.md, section 3.6, with
/// gamma^xx = 1 and V^2 = v^2 + vt^2):
/// [v (1 - c^2) -+ c sqrt((1 - v^2 - vt^2)(1 - v^2 - vt^2 c^2))] / (1 - (v^2 + vt^2) c^2).
fn characteristic(v: f64, vt: f64, c: f64, side: Side) -> f64 {
    let v2 = v * v + vt * vt;
    let root = ((1.0 - v2) * (1.0 - v * v - vt * vt * c * c))
        .max(0.0)
        .sqrt();
    (v * (1.0 - c * c) + side.sign() * c * root) / (1.0 - v2 * c * c)
}

/// Number of RK4 steps in ln p across a rarefaction with tangential velocity (the
/// integration error, about (step)^4, is below 1e-12 for the ranges of p used here).
const FAN_STEPS: usize = 2000;

/// Right-hand side dv/d(ln p) of the rarefaction ODE (Pons et al. 2000, eq. 3.10):
/// dv/dp = -+ 1 / (rho h W^2 c_s sqrt(1 + g)) (upper sign for the left wave), g = vt^2 (xi^2 - 1) / (1 - xi v)^2, with xi
/// the wave's characteristic speed and vt from the invariant A = h W vt.
fn fan_rate(gamma: f64, a: &State, big_a: f64, ln_p: f64, v: f64, side: Side) -> f64 {
    let p = ln_p.exp();
    let rho = a.n * (p / a.p).powf(1.0 / gamma);
    let h = enthalpy(gamma, rho, p);
    let c = sound_speed(gamma, rho, p);
    let vt = tangential(big_a, h, v);
    let w2 = 1.0 / (1.0 - v * v - vt * vt);
    let xi = characteristic(v, vt, c, side);
    let g = vt * vt * (xi * xi - 1.0) / ((1.0 - xi * v) * (1.0 - xi * v));
    side.sign() * p / (rho * h * w2 * c * (1.0 + g).sqrt())
}

/// Integrates the rarefaction ODE from (ln p0, v0) to ln p1 in `steps` RK4 steps.
fn fan_integrate(
    gamma: f64,
    a: &State,
    big_a: f64,
    (lp0, v0): (f64, f64),
    lp1: f64,
    steps: usize,
    side: Side,
) -> f64 {
    let dl = (lp1 - lp0) / steps as f64;
    let mut v = v0;
    for k in 0..steps {
        let l = lp0 + k as f64 * dl;
        let f = |l: f64, v: f64| fan_rate(gamma, a, big_a, l, v, side);
        let k1 = f(l, v);
        let k2 = f(l + 0.5 * dl, v + 0.5 * dl * k1);
        let k3 = f(l + 0.5 * dl, v + 0.5 * dl * k2);
        let k4 = f(l + dl, v + dl * k3);
        v += dl / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
    }
    v
}

/// The state behind a rarefaction connecting state `a` to pressure `p` along the isentrope
/// p = K rho^Gamma. Without tangential velocity (Martí & Müller 2003, eq. 4.11-4.12):
/// v = [(1 + v_a) A - (1 - v_a)] / [(1 + v_a) A + (1 - v_a)],
/// A = [((sqrt(G-1) - c)/(sqrt(G-1) + c)) ((sqrt(G-1) + c_a)/(sqrt(G-1) - c_a))]^(-+2/sqrt(G-1)),
/// with the upper exponent sign (+) for the left wave; with it, the ODE of [`fan_rate`].
fn rarefaction(gamma: f64, a: &State, p: f64, side: Side) -> State {
    let rho = a.n * (p / a.p).powf(1.0 / gamma);
    if a.vt == 0.0 {
        let c = sound_speed(gamma, rho, p);
        let ca = sound_speed(gamma, a.n, a.p);
        let sg = (gamma - 1.0).sqrt();
        let ratio = ((sg - c) / (sg + c)) * ((sg + ca) / (sg - ca));
        let exponent = -side.sign() * 2.0 / sg;
        let big_a = ratio.powf(exponent);
        let v = ((1.0 + a.v) * big_a - (1.0 - a.v)) / ((1.0 + a.v) * big_a + (1.0 - a.v));
        return State {
            n: rho,
            p,
            v,
            vt: 0.0,
        };
    }
    let big_a = enthalpy(gamma, a.n, a.p) * a.lorentz() * a.vt;
    let v = fan_integrate(gamma, a, big_a, (a.p.ln(), a.v), p.ln(), FAN_STEPS, side);
    let vt = tangential(big_a, enthalpy(gamma, rho, p), v);
    State { n: rho, p, v, vt }
}

/// The state and shock speed behind a shock into state `a` with post-shock pressure `p`
/// (Martí & Müller 2003, eqs. 4.3-4.9; Pons et al. 2000, section 4): the Taub adiabat for an
/// ideal gas gives h_b from
/// (1 + (G-1)(p_a - p)/(G p)) h_b^2 - ((G-1)(p_a - p)/(G p)) h_b + h_a (p_a - p)/rho_a - h_a^2 = 0,
/// rho_b = G p / ((G - 1)(h_b - 1)), mass flux j^2 = (p - p_a)/(h_a/rho_a - h_b/rho_b),
/// shock speed V_s = (rho_a^2 W_a^2 v_a +- |j| sqrt(j^2 + rho_a^2 W_a^2 (1 - v_a^2)))/(rho_a^2 W_a^2 + j^2),
/// v_b = (h_a W_a v_a + W_s (p - p_a)/j)/(h_a W_a + (p - p_a)(W_s v_a/j + 1/(rho_a W_a))),
/// with j > 0 for the right wave and j < 0 for the left one, W_a the full Lorentz factor and
/// v_a the normal velocity; the tangential velocity follows from h_b W_b vt_b = h_a W_a vt_a.
fn shock(gamma: f64, a: &State, p: f64, side: Side) -> (State, f64) {
    let ha = enthalpy(gamma, a.n, a.p);
    let k = (gamma - 1.0) * (a.p - p) / (gamma * p);
    let qa = 1.0 + k;
    let qb = -k;
    let qc = ha * (a.p - p) / a.n - ha * ha;
    let hb = (-qb + (qb * qb - 4.0 * qa * qc).sqrt()) / (2.0 * qa);
    let rho_b = gamma * p / ((gamma - 1.0) * (hb - 1.0));
    let j2 = (p - a.p) / (ha / a.n - hb / rho_b);
    let j = side.sign() * j2.sqrt();
    let wa = a.lorentz();
    let wa2 = wa * wa;
    let r2w2 = a.n * a.n * wa2;
    let vs = (r2w2 * a.v + j * (j2 + r2w2 * (1.0 - a.v * a.v)).sqrt()) / (r2w2 + j2);
    let ws = 1.0 / (1.0 - vs * vs).sqrt();
    let vb = (ha * wa * a.v + ws * (p - a.p) / j)
        / (ha * wa + (p - a.p) * (ws * a.v / j + 1.0 / (a.n * wa)));
    let vt = tangential(ha * wa * a.vt, hb, vb);
    (
        State {
            n: rho_b,
            p,
            v: vb,
            vt,
        },
        vs,
    )
}

/// The state behind the wave into `a` at intermediate pressure `p`.
fn behind(gamma: f64, a: &State, p: f64, side: Side) -> State {
    // At p = p_a both branches give state a; the shock's jump conditions are 0/0 there, so the
    // rarefaction (exact at its start) takes the equality. (With `<` the first bracket test of
    // two colliding streams at equal pressure was NaN and the solver returned p* = p_a.)
    if p <= a.p {
        rarefaction(gamma, a, p, side)
    } else {
        shock(gamma, a, p, side).0
    }
}

/// Solves the Riemann problem with ideal-gas exponent `gamma` in (1, 2].
pub fn solve(gamma: f64, left: State, right: State) -> Result<Solution, RiemannError> {
    if !(gamma > 1.0 && gamma <= 2.0) {
        return Err(RiemannError::InvalidInput("gamma", gamma));
    }
    for s in [&left, &right] {
        if !(s.n > 0.0 && s.n.is_finite()) {
            return Err(RiemannError::InvalidInput("n", s.n));
        }
        if !(s.p > 0.0 && s.p.is_finite()) {
            return Err(RiemannError::InvalidInput("p", s.p));
        }
        if !(s.v.abs() < 1.0) {
            return Err(RiemannError::InvalidInput("v", s.v));
        }
        if !(s.vt.is_finite() && s.v * s.v + s.vt * s.vt < 1.0) {
            return Err(RiemannError::InvalidInput(
                "vt (v^2 + vt^2 must be < 1)",
                s.vt,
            ));
        }
    }
    // f(p) = v_L*(p) - v_R*(p) decreases monotonically in p.
    let f =
        |p: f64| behind(gamma, &left, p, Side::Left).v - behind(gamma, &right, p, Side::Right).v;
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
    let l_star = behind(gamma, &left, p_star, Side::Left);
    let r_star = behind(gamma, &right, p_star, Side::Right);
    let v_star = 0.5 * (l_star.v + r_star.v);
    let wave = |a: &State, star: &State, side: Side| -> Wave {
        if p_star < a.p {
            let ca = sound_speed(gamma, a.n, a.p);
            let cs = sound_speed(gamma, star.n, p_star);
            Wave::Rarefaction {
                head: characteristic(a.v, a.vt, ca, side),
                tail: characteristic(v_star, star.vt, cs, side),
            }
        } else {
            Wave::Shock {
                speed: shock(gamma, a, p_star, side).1,
            }
        }
    };
    Ok(Solution {
        gamma,
        left,
        right,
        p_star,
        v_star,
        n_left_star: l_star.n,
        n_right_star: r_star.n,
        vt_left_star: l_star.vt,
        vt_right_star: r_star.vt,
        left_wave: wave(&left, &l_star, Side::Left),
        right_wave: wave(&right, &r_star, Side::Right),
    })
}

impl Solution {
    /// The state at similarity coordinate xi = (x - x0) / t.
    pub fn sample(&self, xi: f64) -> State {
        let side = if xi < self.v_star {
            Side::Left
        } else {
            Side::Right
        };
        self.sample_side(xi, side)
            .unwrap_or_else(|| self.sample_fan(xi, side))
    }

    /// Inside a rarefaction fan: the pressure at which the characteristic speed along the
    /// isentrope from the outer state equals xi (the speed is monotone in p). Without
    /// tangential velocity by bisection on the closed form; with it by marching the ODE from
    /// the outer state until the speed passes xi, then bisecting within that one step.
    fn sample_fan(&self, xi: f64, side: Side) -> State {
        let g = self.gamma;
        let a = match side {
            Side::Left => self.left,
            Side::Right => self.right,
        };
        let lam = |st: &State| characteristic(st.v, st.vt, sound_speed(g, st.n, st.p), side);
        // Going from the head (p = p_a) to the tail (p = p*), lambda moves monotonically
        // towards the contact and passes xi once: `reached` says it has.
        let reached = |st: &State| match side {
            Side::Left => lam(st) >= xi,
            Side::Right => lam(st) <= xi,
        };
        let at = |lp: f64, v: f64| {
            let p = lp.exp();
            let rho = a.n * (p / a.p).powf(1.0 / g);
            let big_a = enthalpy(g, a.n, a.p) * a.lorentz() * a.vt;
            State {
                n: rho,
                p,
                v,
                vt: tangential(big_a, enthalpy(g, rho, p), v),
            }
        };
        if a.vt == 0.0 {
            let (mut lo, mut hi) = (self.p_star, a.p);
            for _ in 0..200 {
                let mid = 0.5 * (lo + hi);
                if reached(&rarefaction(g, &a, mid, side)) {
                    lo = mid;
                } else {
                    hi = mid;
                }
                if hi - lo <= 1e-14 * hi {
                    break;
                }
            }
            return rarefaction(g, &a, 0.5 * (lo + hi), side);
        }
        let big_a = enthalpy(g, a.n, a.p) * a.lorentz() * a.vt;
        let (lp_a, lp_star) = (a.p.ln(), self.p_star.ln());
        let dl = (lp_star - lp_a) / FAN_STEPS as f64;
        let mut node = (lp_a, a.v);
        for _ in 0..FAN_STEPS {
            let next_v = fan_integrate(g, &a, big_a, node, node.0 + dl, 1, side);
            let next = (node.0 + dl, next_v);
            if !reached(&at(next.0, next.1)) {
                node = next;
                continue;
            }
            let (mut lo, mut hi) = (0.0, 1.0);
            for _ in 0..60 {
                let mid = 0.5 * (lo + hi);
                let lp = node.0 + mid * dl;
                let v = fan_integrate(g, &a, big_a, node, lp, 1, side);
                if reached(&at(lp, v)) {
                    hi = mid;
                } else {
                    lo = mid;
                }
            }
            let lp = node.0 + 0.5 * (lo + hi) * dl;
            return at(lp, fan_integrate(g, &a, big_a, node, lp, 1, side));
        }
        at(node.0, node.1)
    }

    /// The state on one side of the contact, or None inside a rarefaction fan.
    fn sample_side(&self, xi: f64, side: Side) -> Option<State> {
        let (outer, wave, star) = match side {
            Side::Left => (
                self.left,
                self.left_wave,
                State {
                    n: self.n_left_star,
                    p: self.p_star,
                    v: self.v_star,
                    vt: self.vt_left_star,
                },
            ),
            Side::Right => (
                self.right,
                self.right_wave,
                State {
                    n: self.n_right_star,
                    p: self.p_star,
                    v: self.v_star,
                    vt: self.vt_right_star,
                },
            ),
        };
        let s = side.sign();
        match wave {
            Wave::Shock { speed } => Some(if s * (xi - speed) > 0.0 { outer } else { star }),
            Wave::Rarefaction { head, tail } => {
                if s * (xi - head) >= 0.0 {
                    Some(outer)
                } else if s * (xi - tail) <= 0.0 {
                    Some(star)
                } else {
                    None
                }
            }
        }
    }
}
