//! Pressureless dust: with P = 0 and u = 0 (h = 1, no pair forces), eq. (30) becomes the
//! geodesic equation in coordinate time, dS_i/dt = U^mu U^nu d_i g_{mu nu} / (2 U^0) with
//! S_i = U_i, and eq. (39) gives de/dt = -U^mu U^nu d_t g_{mu nu} / (2 U^0). No density, no
//! neighbour search: the cost is one metric evaluation per particle.

use crate::SphError;
use crate::state::State;
use grsph_metric::Metric;
use rayon::prelude::*;

/// (dx/dt, dS/dt, de/dt) of one particle.
type Rates = ([f64; 3], [f64; 3], f64);

/// The Lorentz factor W = sqrt(1 + gamma^ij S_i S_j) (docs/equations.md, section 3.8) of a
/// dust particle (S_i = U_i, the
/// covariant spatial 4-velocity) and S^i = gamma^ij S_j: the one place both are computed (the
/// right-hand side, the run's initial energy and its diagnostics all call this).
#[inline]
pub fn dust_lorentz(gamma_up: &[[f64; 3]; 3], s: &[f64; 3]) -> (f64, [f64; 3]) {
    let mut s_up = [0.0; 3];
    for i in 0..3 {
        for j in 0..3 {
            s_up[i] += gamma_up[i][j] * s[j];
        }
    }
    let w = (1.0 + s_up[0] * s[0] + s_up[1] * s[1] + s_up[2] * s[2]).sqrt();
    (w, s_up)
}

/// Test particles on geodesics of metric `M`.
#[derive(Clone, Copy, Debug)]
pub struct Geodesics<M> {
    /// The background spacetime.
    pub metric: M,
}

impl<M: Metric> Geodesics<M> {
    /// dx^i/dt, dS_i/dt and de/dt for all particles (alpha_av rates are zero).
    ///
    /// From S_i = U_i: W = sqrt(1 + gamma^ij S_i S_j), V^i = gamma^ij S_j / W,
    /// v^i = alpha V^i - beta^i, U^0 = W / alpha.
    pub fn rhs(&self, t: f64, state: &State, out: &mut State) -> Result<(), SphError> {
        let n = state.len();
        out.resize(n);
        crate::passes::bump(|c| c.geodesic += 1);
        if !M::IS_FLAT {
            crate::passes::bump(|c| c.gravity += 1);
        }
        if !M::IS_STATIC {
            crate::passes::bump(|c| c.dtg += 1);
        }
        let rates: Vec<Result<Rates, SphError>> = (0..n)
            .into_par_iter()
            .map(|a| {
                let m = crate::system::evaluate_at(&self.metric, t, state, a)?;
                let s = [state.s_dn[0][a], state.s_dn[1][a], state.s_dn[2][a]];
                let (w, s_up) = dust_lorentz(&m.split.gamma_up, &s);
                let alpha = m.split.alpha;
                let v: [f64; 3] =
                    core::array::from_fn(|i| alpha * s_up[i] / w - m.split.beta_up[i]);
                let theta = w / alpha;
                let vv = [1.0, v[0], v[1], v[2]];
                let contract = |dg: &[[f64; 4]; 4]| {
                    let mut acc = 0.0;
                    for mu in 0..4 {
                        for nu in 0..4 {
                            acc += vv[mu] * vv[nu] * dg[mu][nu];
                        }
                    }
                    0.5 * theta * acc
                };
                let mut ds = [0.0; 3];
                if !M::IS_FLAT {
                    for i in 0..3 {
                        ds[i] = contract(&m.derivs.dg_dx[i]);
                    }
                }
                let de = if M::IS_STATIC {
                    0.0
                } else {
                    -contract(&m.derivs.dg_dt)
                };
                Ok((v, ds, de))
            })
            .collect();
        for (a, r) in rates.into_iter().enumerate() {
            let (v, ds, de) = r?;
            for k in 0..3 {
                out.x[k][a] = v[k];
                out.s_dn[k][a] = ds[k];
            }
            out.e[a] = de;
            out.alpha_av[a] = 0.0;
        }
        Ok(())
    }
}

impl<M: Metric> grsph_integrate::Rhs<State> for Geodesics<M> {
    type Error = SphError;
    fn eval(&mut self, t: f64, y: &State, dydt: &mut State) -> Result<(), SphError> {
        self.rhs(t, y, dydt)
    }
}
