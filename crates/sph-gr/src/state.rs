//! Particle data as structs of arrays: the evolved state, and the quantities derived from it in
//! each right-hand-side evaluation.

/// The evolved variables of all particles (struct of arrays). Positions always have three
/// components; in D < 3 only the first D enter the kernel sums (planar or cylindrical symmetry),
/// the others are still advected so that transverse velocities are kept.
#[derive(Debug, Default, PartialEq)]
pub struct State {
    /// Coordinate positions x^i.
    pub x: [Vec<f64>; 3],
    /// Canonical momentum per baryon S_i (Rosswog 2010, eq. 26).
    pub s_dn: [Vec<f64>; 3],
    /// Canonical energy per baryon e (eq. 32).
    pub e: Vec<f64>,
    /// Artificial-viscosity parameter alpha of each particle (evolved by the shock switch).
    pub alpha_av: Vec<f64>,
    /// The EOS's entropy variable A (A = P / n^Gamma for the ideal gas), evolved by the
    /// dissipation's heating; con2prim reads it instead of e with
    /// `SphParams::thermal = Thermal::Entropy` ([`crate::Sph::init_entropy`] sets it from the
    /// primitives). Unused (and zero) otherwise.
    pub entropy: Vec<f64>,
}

impl Clone for State {
    fn clone(&self) -> Self {
        Self {
            x: self.x.clone(),
            s_dn: self.s_dn.clone(),
            e: self.e.clone(),
            alpha_av: self.alpha_av.clone(),
            entropy: self.entropy.clone(),
        }
    }

    /// Copies into the existing arrays (no allocation when the sizes match): the integrators'
    /// stages use this every step.
    fn clone_from(&mut self, source: &Self) {
        for (dst, src) in self.arrays_mut().into_iter().zip(source.arrays()) {
            dst.clone_from(src);
        }
    }
}

impl State {
    /// A state of `n` particles, all zero.
    pub fn zeros(n: usize) -> Self {
        Self {
            x: [vec![0.0; n], vec![0.0; n], vec![0.0; n]],
            s_dn: [vec![0.0; n], vec![0.0; n], vec![0.0; n]],
            e: vec![0.0; n],
            alpha_av: vec![0.0; n],
            entropy: vec![0.0; n],
        }
    }

    /// Number of particles.
    pub fn len(&self) -> usize {
        self.e.len()
    }

    /// True if there are no particles.
    pub fn is_empty(&self) -> bool {
        self.e.is_empty()
    }

    /// All arrays, mutably, in a fixed order (for element-wise arithmetic).
    pub fn arrays_mut(&mut self) -> [&mut Vec<f64>; 9] {
        let [x0, x1, x2] = &mut self.x;
        let [s0, s1, s2] = &mut self.s_dn;
        [
            x0,
            x1,
            x2,
            s0,
            s1,
            s2,
            &mut self.e,
            &mut self.alpha_av,
            &mut self.entropy,
        ]
    }

    /// All arrays in the same order as [`State::arrays_mut`].
    pub fn arrays(&self) -> [&Vec<f64>; 9] {
        let [x0, x1, x2] = &self.x;
        let [s0, s1, s2] = &self.s_dn;
        [
            x0,
            x1,
            x2,
            s0,
            s1,
            s2,
            &self.e,
            &self.alpha_av,
            &self.entropy,
        ]
    }

    /// Resizes every array to `n` particles (new entries zero).
    pub fn resize(&mut self, n: usize) {
        for a in self.arrays_mut() {
            a.resize(n, 0.0);
        }
    }
}

/// Quantities derived from the state in one right-hand-side evaluation (struct of arrays).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Derived {
    /// Smoothing length h (eq. 15, generalised to unequal nu).
    pub h: Vec<f64>,
    /// Computing-frame baryon number density N (eq. 14).
    pub n_comp: Vec<f64>,
    /// grad-h factor Omega (eq. 18).
    pub omega: Vec<f64>,
    /// Rest-frame baryon number density n.
    pub n: Vec<f64>,
    /// Specific internal energy u.
    pub u: Vec<f64>,
    /// Pressure P.
    pub p: Vec<f64>,
    /// Specific enthalpy 1 + u + P / n.
    pub enthalpy: Vec<f64>,
    /// Coordinate velocity v^i.
    pub v_up: [Vec<f64>; 3],
    /// Eulerian velocity V^i (empty on a flat metric, where V = v).
    pub vel_up: [Vec<f64>; 3],
    /// Generalised Lorentz factor Theta = U^0.
    pub theta: Vec<f64>,
    /// Lorentz factor W with respect to normal observers.
    pub lorentz: Vec<f64>,
    /// Relativistic sound speed c_s.
    pub cs: Vec<f64>,
    /// sqrt(-g) at the particle. Empty on a flat metric (`Metric::IS_FLAT`, where it is 1), as
    /// are `vel_up`, `lapse`, `shift` and `gamma_up`: see [`Derived::resize`].
    pub sqrt_g: Vec<f64>,
    /// Lapse alpha at the particle (empty on a flat metric, where it is 1).
    pub lapse: Vec<f64>,
    /// Shift beta^i at the particle (empty on a flat metric, where it is zero).
    pub shift: [Vec<f64>; 3],
    /// gamma^ij at the particle, in the order of [`crate::Sym3`] (xx, xy, xz, yy, yz, zz); empty
    /// on a flat metric, where it is the identity.
    pub gamma_up: [Vec<f64>; 6],
    /// Largest characteristic coordinate speed along the D coordinate axes (for the Courant
    /// condition).
    pub v_char: Vec<f64>,
    /// Largest characteristic speed relative to the particle's own coordinate velocity along
    /// the D axes, max |lambda_+- - v^k| (for the relative Courant condition).
    pub v_rel: Vec<f64>,
    /// 1 / h (for the pair loop).
    pub inv_h: Vec<f64>,
    /// P sqrt(-g) / (Omega N^2), the pressure factor of eqs. (30) and (39).
    pub p_tilde: Vec<f64>,
    /// dN/dt of eq. (19), the compression rate that drives the viscosity switch.
    pub dn_dt: Vec<f64>,
    /// Pressure of the previous evaluation (con2prim's starting guess).
    pub p_guess: Vec<f64>,
    /// The canonical energy e that (N, S_i, A) imply, with `Thermal::Entropy` (else empty).
    pub e_cons: Vec<f64>,
    /// Particles recovered in the cold limit in the last evaluation (see con2prim).
    pub cold_limit_count: usize,
    /// con2prim iterations summed over particles in the last evaluation.
    pub con2prim_iterations: u64,
    /// Gradients of S_i and u for the reconstructed dissipation (empty unless a scene asks for
    /// reconstruction; see [`crate::reconstruct`]).
    pub slopes: Vec<crate::reconstruct::Slopes>,
    /// Particles whose matrix-corrected gradient fell back to the kernel estimate in the last
    /// evaluation (an ill-conditioned matrix).
    pub gradient_fallbacks: usize,
    /// C_a = Omega_a M_a^-1 of the matrix-corrected force gradients, row-major (empty unless a
    /// scene asks for them; see [`crate::corrected`]).
    pub force_matrix: Vec<[[f64; 3]; 3]>,
    /// Particles whose force matrix was ill-conditioned in the last evaluation (they kept the
    /// kernel gradient).
    pub force_matrix_fallbacks: usize,
}

impl Derived {
    /// Resizes the arrays to `n` particles. The metric's arrays (`sqrt_g`, `lapse`, `shift`,
    /// `gamma_up`, and `vel_up`, which equals `v_up` where lapse is 1 and shift zero) are kept
    /// only where `metric` is true, and `e_cons` only where `e_cons` is: a system on a flat
    /// metric, whose components are constants, leaves them empty (112 bytes per particle), and
    /// one that evolves the energy leaves `e_cons` empty.
    pub fn resize(&mut self, n: usize, metric: bool, e_cons: bool) {
        let keep = |kept: bool| if kept { n } else { 0 };
        let Derived {
            h,
            n_comp,
            omega,
            n: nn,
            u,
            p,
            enthalpy,
            v_up,
            vel_up,
            theta,
            lorentz,
            cs,
            sqrt_g,
            lapse,
            shift,
            gamma_up,
            v_char,
            v_rel,
            inv_h,
            p_tilde,
            dn_dt,
            p_guess,
            e_cons: e_c,
            cold_limit_count: _,
            con2prim_iterations: _,
            slopes: _,
            gradient_fallbacks: _,
            force_matrix: _,
            force_matrix_fallbacks: _,
        } = self;
        for a in [
            h, n_comp, omega, nn, u, p, enthalpy, theta, lorentz, cs, v_char, v_rel, inv_h,
            p_tilde, dn_dt, p_guess,
        ] {
            a.resize(n, 0.0);
        }
        for a in v_up.iter_mut() {
            a.resize(n, 0.0);
        }
        for a in [sqrt_g, lapse]
            .into_iter()
            .chain(vel_up.iter_mut())
            .chain(shift.iter_mut())
            .chain(gamma_up.iter_mut())
        {
            a.resize(keep(metric), 0.0);
            if !metric {
                a.shrink_to_fit();
            }
        }
        e_c.resize(keep(e_cons), 0.0);
        if !e_cons {
            e_c.shrink_to_fit();
        }
    }
}

impl grsph_integrate::OdeState for State {
    fn axpy(&mut self, a: f64, x: &Self) {
        for (dst, src) in self.arrays_mut().into_iter().zip(x.arrays()) {
            for (d, s) in dst.iter_mut().zip(src) {
                *d += a * s;
            }
        }
    }

    fn lincomb(&mut self, a: f64, b: f64, x: &Self) {
        for (dst, src) in self.arrays_mut().into_iter().zip(x.arrays()) {
            for (d, s) in dst.iter_mut().zip(src) {
                *d = a * *d + b * s;
            }
        }
    }
}

/// Particle by particle, for individual time steps (`grsph_integrate::block_leapfrog`).
impl grsph_integrate::ParticleState for State {
    fn particles(&self) -> usize {
        self.len()
    }

    fn kick_each(&mut self, w: &[f64], rate: &Self) {
        // Runs of nonzero weights (often the active particles alone): w = 0 leaves d as it is.
        let mut dst = self.arrays_mut();
        let src = rate.arrays();
        for r in Runs::new(w.len(), |a| w[a] != 0.0) {
            for (d, s) in dst.iter_mut().zip(src).skip(3) {
                for ((d, s), w) in d[r.clone()]
                    .iter_mut()
                    .zip(&s[r.clone()])
                    .zip(&w[r.clone()])
                {
                    *d += w * s;
                }
            }
        }
    }

    fn copy_where(&mut self, mask: &[bool], src: &Self) {
        let (mut dst, src) = (self.arrays_mut(), src.arrays());
        for r in Runs::new(mask.len(), |a| mask[a]) {
            for (d, s) in dst.iter_mut().zip(src) {
                d[r.clone()].copy_from_slice(&s[r.clone()]);
            }
        }
    }

    fn drift_each(&mut self, w: &[f64], rate: &Self) {
        for r in Runs::new(w.len(), |a| w[a] != 0.0) {
            for (d, s) in self.x.iter_mut().zip(&rate.x) {
                for ((d, s), w) in d[r.clone()]
                    .iter_mut()
                    .zip(&s[r.clone()])
                    .zip(&w[r.clone()])
                {
                    *d += w * s;
                }
            }
        }
    }

    fn copy_positions_where(&mut self, mask: &[bool], src: &Self) {
        for r in Runs::new(mask.len(), |a| mask[a]) {
            for (d, s) in self.x.iter_mut().zip(&src.x) {
                d[r.clone()].copy_from_slice(&s[r.clone()]);
            }
        }
    }

    fn set_positions_each(
        &mut self,
        mask: &[bool],
        base: &Self,
        w1: &[f64],
        r1: &Self,
        w2: &[f64],
        r2: &Self,
    ) {
        for r in Runs::new(mask.len(), |a| mask[a]) {
            for k in 0..3 {
                let (x, b, v1, v2) = (&mut self.x[k], &base.x[k], &r1.x[k], &r2.x[k]);
                for a in r.clone() {
                    x[a] = b[a] + w1[a] * v1[a] + w2[a] * v2[a];
                }
            }
        }
    }

    fn position_diff_where(&self, mask: &[bool], other: &Self) -> f64 {
        let mut d = 0.0f64;
        for r in Runs::new(mask.len(), |a| mask[a]) {
            for k in 0..3 {
                for a in r.clone() {
                    d = d.max((self.x[k][a] - other.x[k][a]).abs());
                }
            }
        }
        d
    }
}

/// Positions are x; momenta are S_i, e, the viscosity parameter and the entropy variable.
impl grsph_integrate::SplitState for State {
    fn drift(&mut self, a: f64, rate: &Self) {
        for k in 0..3 {
            for (d, s) in self.x[k].iter_mut().zip(&rate.x[k]) {
                *d += a * s;
            }
        }
    }

    fn kick(&mut self, a: f64, rate: &Self) {
        for (dst, src) in self.arrays_mut().into_iter().zip(rate.arrays()).skip(3) {
            for (d, s) in dst.iter_mut().zip(src) {
                *d += a * s;
            }
        }
    }

    fn position_diff(&self, other: &Self) -> f64 {
        max_diff(
            self.arrays().into_iter().take(3),
            other.arrays().into_iter().take(3),
        )
    }

    fn momentum_diff(&self, other: &Self) -> f64 {
        max_diff(
            self.arrays().into_iter().skip(3),
            other.arrays().into_iter().skip(3),
        )
    }
}

/// The runs of consecutive particles a with `pick(a)`, as index ranges in increasing order
/// (the masked updates of [`grsph_integrate::ParticleState`] work on whole runs: the active
/// particles of a Morton-ordered set come in runs).
struct Runs<F> {
    len: usize,
    pick: F,
    at: usize,
}

impl<F: Fn(usize) -> bool> Runs<F> {
    fn new(len: usize, pick: F) -> Self {
        Self { len, pick, at: 0 }
    }
}

impl<F: Fn(usize) -> bool> Iterator for Runs<F> {
    type Item = core::ops::Range<usize>;
    fn next(&mut self) -> Option<Self::Item> {
        let lo = (self.at..self.len).find(|&a| (self.pick)(a))?;
        let hi = (lo..self.len)
            .find(|&a| !(self.pick)(a))
            .unwrap_or(self.len);
        self.at = hi;
        Some(lo..hi)
    }
}

fn max_diff<'a>(
    a: impl Iterator<Item = &'a Vec<f64>>,
    b: impl Iterator<Item = &'a Vec<f64>>,
) -> f64 {
    let mut m = 0.0f64;
    for (x, y) in a.zip(b) {
        for (u, v) in x.iter().zip(y) {
            m = m.max((u - v).abs());
        }
    }
    m
}

#[cfg(test)]
mod tests {
    use super::*;
    use grsph_integrate::ParticleState;

    fn filled(n: usize, seed: f64) -> State {
        let mut s = State::zeros(n);
        for (k, a) in s.arrays_mut().into_iter().enumerate() {
            for (i, x) in a.iter_mut().enumerate() {
                *x = seed + (k * 31 + i) as f64 * 0.37;
            }
        }
        s
    }

    /// The masked updates, which work on runs of particles, against the element-by-element
    /// definitions (exact: each element is the same single operation).
    #[test]
    fn masked_updates_are_those_of_each_particle() {
        let n = 23;
        let (base, src, r2) = (filled(n, 1.0), filled(n, -2.5), filled(n, 0.25));
        let mask: Vec<bool> = (0..n).map(|a| a % 5 < 2 || a == n - 1).collect();
        let w: Vec<f64> = (0..n)
            .map(|a| if mask[a] { 0.1 * a as f64 - 0.3 } else { 0.0 })
            .collect();
        let w2: Vec<f64> = (0..n).map(|a| 0.05 * a as f64).collect();
        let moved = |f: &dyn Fn(&mut State)| {
            let mut s = base.clone();
            f(&mut s);
            s
        };
        let each = |f: &dyn Fn(usize, usize, &mut f64)| {
            let mut s = base.clone();
            for (k, arr) in s.arrays_mut().into_iter().enumerate() {
                for (a, x) in arr.iter_mut().enumerate() {
                    f(k, a, x);
                }
            }
            s
        };
        let v = |s: &State, k: usize, a: usize| s.arrays()[k][a];
        assert_eq!(
            moved(&|s| s.copy_where(&mask, &src)),
            each(&|k, a, x| if mask[a] {
                *x = v(&src, k, a)
            })
        );
        assert_eq!(
            moved(&|s| s.copy_positions_where(&mask, &src)),
            each(&|k, a, x| if mask[a] && k < 3 {
                *x = v(&src, k, a)
            })
        );
        assert_eq!(
            moved(&|s| s.kick_each(&w, &src)),
            each(&|k, a, x| if w[a] != 0.0 && k >= 3 {
                *x += w[a] * v(&src, k, a)
            })
        );
        assert_eq!(
            moved(&|s| s.drift_each(&w, &src)),
            each(&|k, a, x| if w[a] != 0.0 && k < 3 {
                *x += w[a] * v(&src, k, a)
            })
        );
        assert_eq!(
            moved(&|s| s.set_positions_each(&mask, &src, &w, &r2, &w2, &base)),
            each(&|k, a, x| if mask[a] && k < 3 {
                *x = v(&src, k, a) + w[a] * v(&r2, k, a) + w2[a] * v(&base, k, a)
            })
        );
        let d = (0..n)
            .filter(|&a| mask[a])
            .flat_map(|a| (0..3).map(move |k| (k, a)))
            .map(|(k, a)| (v(&base, k, a) - v(&src, k, a)).abs())
            .fold(0.0f64, f64::max);
        assert_eq!(base.position_diff_where(&mask, &src).to_bits(), d.to_bits());
        let none = vec![false; n];
        assert_eq!(moved(&|s| s.copy_where(&none, &src)), base);
    }
}
