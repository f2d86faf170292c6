//! Newtonian self-gravity of the fluid, as a force on top of the background spacetime
//! ([`Sph::set_self_gravity`]; no scene key switches it on yet: it is the groundwork of the
//! tidal-disruption scenes).
//!
//! The fluid's own potential Phi (`grsph_gravity`: softened by the system's kernel, a
//! Barnes-Hut tree or, at opening angle 0, direct summation; the baryon number nu is the mass,
//! G = 1) adds to the momentum and energy equations (30) and (39)
//!
//!   dS_i/dt += g_i = -d_i Phi,   de/dt += v^i g_i,
//!
//! with v^i = dx^i/dt. The second is the work of the first: at fixed computing-frame density N
//! (fixed positions) and fixed specific entropy, de/dS_i = dx^i/dt (e is the Hamiltonian of
//! the canonical momenta; on Minkowski e = h W - P / N and S = h W v, and the identity follows
//! with dh = dP / n along an adiabat), so con2prim recovers the same entropy: the force does no
//! heating. With pairwise antisymmetric forces (direct summation) sum nu S_i stays conserved on
//! Minkowski, and sum nu e + (1/2) sum nu Phi (Phi without a particle's own term) is conserved.
//!
//! The approximation: Newtonian gravity between coordinate positions, on top of the metric.
//! It holds where the self-gravitating matter is itself Newtonian (G M_self / (R c^2) << 1: a
//! star's 1e-6 to 1e-4), its internal motions are slow (v << c relative to its centre of mass),
//! and the metric is close to flat across it, so that coordinate separations are close to
//! proper ones (the relative error of the self-force is of the order of the metric's deviation
//! from flat, M_hole / r: a few per cent at 50 M). It breaks down for compact self-gravitating
//! objects and for debris moving relativistically relative to itself. The softening lengths
//! are the SPH smoothing lengths, with the grad-h (zeta) term of adaptive softening (Price &
//! Monaghan 2007), so that the energy is conserved while h follows the density.

use crate::SphError;
use crate::eos::Eos;
use crate::params::DissipationModel;
use crate::state::State;
use crate::system::Sph;
use grsph_gravity::{Field, Softening, Tree};
use grsph_kernel::Kernel;
use grsph_metric::Metric;
use rayon::prelude::*;

fn dist(a: &[f64; 3], b: &[f64; 3]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

/// The self-gravity settings and the last evaluation's potential.
#[derive(Clone, Debug)]
pub struct SelfGravity {
    theta: f64,
    softening: Softening,
    /// Phi at each particle from the last evaluation (G = 1).
    pub potential: Vec<f64>,
    /// Interactions of the last evaluation's walk (multipole, direct).
    pub interactions: (u64, u64),
}

impl SelfGravity {
    /// The opening angle (0: direct summation).
    pub fn opening_angle(&self) -> f64 {
        self.theta
    }
}

impl<M: Metric, K: Kernel, E: Eos, Dm: DissipationModel, const D: usize> Sph<M, K, E, Dm, D> {
    /// Switches the fluid's Newtonian self-gravity on, with opening angle `theta` in [0, 1]
    /// (0: direct summation over all pairs, O(N^2)), or off (`None`). 3D only, open boxes only
    /// (no periodic images of the potential), and not with individual time steps.
    pub fn set_self_gravity(&mut self, theta: Option<f64>) -> Result<(), SphError> {
        let Some(theta) = theta else {
            self.gravity = None;
            return Ok(());
        };
        if D != 3 {
            return Err(SphError::Param {
                name: "dimension",
                value: D as f64,
                requirement: "self-gravity needs dimension 3",
            });
        }
        if !(0.0..=1.0).contains(&theta) {
            return Err(SphError::Param {
                name: "opening_angle",
                value: theta,
                requirement: "must lie in [0, 1] (0: direct summation)",
            });
        }
        if self.domain.periodic.iter().any(|&p| p) {
            return Err(SphError::Param {
                name: "periodic",
                value: 1.0,
                requirement: "self-gravity needs an open box (periodic images are not summed)",
            });
        }
        self.gravity = Some(Box::new(SelfGravity {
            theta,
            softening: Softening::new(&self.kernel),
            potential: Vec::new(),
            interactions: (0, 0),
        }));
        Ok(())
    }

    /// The self-gravity settings and last potential, if self-gravity is on.
    pub fn self_gravity(&self) -> Option<&SelfGravity> {
        self.gravity.as_deref()
    }

    /// (1/2) sum_a nu_a Phi_a from the last evaluation (0 without self-gravity).
    pub fn gravitational_energy(&self) -> f64 {
        self.gravity.as_ref().map_or(0.0, |g| {
            0.5 * g
                .potential
                .iter()
                .zip(&self.nu)
                .map(|(p, n)| p * n)
                .sum::<f64>()
        })
    }

    /// Adds the self-gravity force and its work to `out` (a no-op without self-gravity). Needs
    /// the density pass's h and the primitives' velocities of this evaluation.
    pub(crate) fn self_gravity_forces(
        &mut self,
        state: &State,
        out: &mut State,
    ) -> Result<(), SphError> {
        let Some(mut g) = self.gravity.take() else {
            return Ok(());
        };
        crate::passes::bump(|c| c.self_gravity += 1);
        let r = self.self_gravity_with(&mut g, state, out);
        self.gravity = Some(g);
        r
    }

    fn self_gravity_with(
        &self,
        g: &mut SelfGravity,
        state: &State,
        out: &mut State,
    ) -> Result<(), SphError> {
        let n = state.len();
        let x: Vec<[f64; 3]> = (0..n)
            .map(|a| [state.x[0][a], state.x[1][a], state.x[2][a]])
            .collect();
        let h = &self.derived.h;
        let field: Field = if g.theta == 0.0 {
            g.interactions = (0, (n * n.saturating_sub(1)) as u64);
            grsph_gravity::direct(&x, &self.nu, h, &g.softening, 1.0)?
        } else {
            let tree = Tree::build(&x, &self.nu, h)?;
            let (f, stats) = tree.field(&x, &self.nu, h, &g.softening, 1.0, g.theta)?;
            g.interactions = (stats.multipole, stats.direct);
            f
        };
        // The grad-h term of adaptive softening (the term of Price & Monaghan 2007, derived
        // here for the potential energy without self-terms, with N for rho and eq. 18's
        // Omega): zeta_a = (dh_a/dN_a) sum_b nu_b dPhi_ab/dh_a = -(h_a / (3 N_a)) sum_b nu_b
        // chi(q_ab) / h_a^2, and g_a += -(1/2) sum_b nu_b (zeta_a / Omega_a grad_a W_ab(h_a)
        // + zeta_b / Omega_b grad_a W_ab(h_b)). With it the force is minus the gradient of
        // (1/2) sum nu Phi with h = h(N(x)), so the total energy is conserved.
        let d = &self.derived;
        let lists = &self.neighbors;
        let f: Vec<f64> = (0..n)
            .into_par_iter()
            .map(|a| {
                let ha = d.h[a];
                let z: f64 = lists
                    .neighbors(a)
                    .iter()
                    .map(|b| {
                        let b = b as usize;
                        let r = dist(&x[a], &x[b]);
                        -self.nu[b] * g.softening.d_inv_r_dh(r, ha)
                    })
                    .sum();
                let zeta = -ha / (3.0 * d.n_comp[a]) * z;
                zeta / d.omega[a]
            })
            .collect();
        let corr: Vec<[f64; 3]> = (0..n)
            .into_par_iter()
            .map(|a| {
                let mut acc = [0.0; 3];
                for b in lists.neighbors(a) {
                    let b = b as usize;
                    let r = dist(&x[a], &x[b]);
                    if !(r > 0.0) {
                        continue;
                    }
                    let wa = self.kernel.eval::<3>(r, d.h[a]).dw_dr;
                    let wb = self.kernel.eval::<3>(r, d.h[b]).dw_dr;
                    let c = -0.5 * self.nu[b] * (f[a] * wa + f[b] * wb) / r;
                    for k in 0..3 {
                        acc[k] += c * (x[a][k] - x[b][k]);
                    }
                }
                acc
            })
            .collect();
        let v = &self.derived.v_up;
        for a in 0..n {
            if self.is_held(a) {
                continue;
            }
            let acc: [f64; 3] = core::array::from_fn(|k| field.acc[a][k] + corr[a][k]);
            for k in 0..3 {
                out.s_dn[k][a] += acc[k];
            }
            out.e[a] += v[0][a] * acc[0] + v[1][a] * acc[1] + v[2][a] * acc[2];
        }
        g.potential = field.potential;
        Ok(())
    }
}
