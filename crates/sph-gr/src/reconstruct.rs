//! Slope-limited linear reconstruction of the jumps that the artificial viscosity and
//! conductivity act on (docs/equations.md, section 3.6).
//!
//! Without reconstruction, the dissipation of a pair (a, b) is proportional to the raw
//! difference of the particles' values, (S_a - S_b).e_ab for the viscosity and u_a - u_b for the
//! conductivity. In a smooth flow that difference is of order r_ab |grad q|, so the dissipation
//! is first order everywhere. Here each particle's value is carried linearly to the pair's
//! midpoint with its own gradient, and the dissipation acts on the difference of the two
//! reconstructed values, which vanishes for a linear field and stays at a discontinuity (the idea
//! of Rosswog 2015, MNRAS 448, 3628, and of Price & Laibe 2020, MNRAS 495, 3929, in a form of our
//! own for the canonical momentum S_i and the internal energy u of Rosswog 2010).
//!
//! For a pair at separation r along e = (x_a - x_b) / r, with per-unit-length slopes
//! g_a = e.grad q_a and g_b = e.grad q_b (for the viscosity q = S.e and g = e_i e_j d_j S_i),
//! the reconstructed jump is
//!
//! ```text
//! q_a* - q_b* = (q_a - q_b) - r L(g_a, g_b, c),        c = (q_a - q_b) / r,
//! ```
//!
//! where the limiter L is van Leer's harmonic mean 2 g_a g_b / (g_a + g_b) or minmod of g_a, g_b
//! (zero when they differ in sign), further limited to the sign of the pair's own difference
//! quotient c and to |L| <= |c|. The reconstructed jump therefore has the sign of the raw jump
//! and is never larger: reconstruction can only remove dissipation, never reverse it, and the
//! exchanged quantities stay antisymmetric in (a, b), so total momentum and energy are conserved
//! exactly as without it.
//!
//! Gradients come from one extra pass over the neighbour lists after con2prim
//! ([`Sph::gradients`]), run only when a scene asks for reconstruction:
//! - [`GradientEstimate::Kernel`]: grad q_a = (1 / (Omega_a N_a)) sum_b nu_b (q_b - q_a)
//!   grad_a W_ab(h_a), the standard SPH difference estimate with the grad-h factor (Price 2012,
//!   JCP 231, 759, in our variables);
//! - [`GradientEstimate::Matrix`]: the same sum with weights V_b = nu_b / N_b, multiplied by the
//!   inverse of the matrix M^ij = sum_b V_b (x_b - x_a)^i d_j W_ab(h_a) (the linearly exact
//!   "integral approximation" correction of Garcia-Senz, Cabezon & Escartin 2012, A&A 538, A9,
//!   as used by Rosswog 2015): exact for linear fields on any particle distribution.

use crate::eos::Eos;
use crate::params::DissipationModel;
use crate::state::State;
use crate::system::Sph;
use grsph_kernel::Kernel;
use grsph_metric::Metric;
use nalgebra::{SMatrix, SVector};
use rayon::prelude::*;

/// How the viscosity and conductivity see a pair.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Reconstruction {
    /// Raw particle differences (Rosswog 2010, Chow & Monaghan 1997 form).
    #[default]
    Off,
    /// Linear reconstruction to the midpoint with a slope limiter.
    Linear {
        /// The slope limiter.
        limiter: Limiter,
        /// Where the slopes come from.
        gradient: GradientEstimate,
    },
}

/// Slope limiter of the reconstruction.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Limiter {
    /// van Leer's harmonic mean 2 g_a g_b / (g_a + g_b) (van Leer 1974, J. Comput. Phys. 14, 361;
    /// the limiter Phantom's relativistic shock capturing uses).
    #[default]
    VanLeer,
    /// minmod: the smaller slope in magnitude, zero if they differ in sign (Roe 1986, Annu. Rev.
    /// Fluid Mech. 18, 337; more dissipative).
    Minmod,
}

/// Gradient estimate for the slopes.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum GradientEstimate {
    /// The SPH difference estimate with the grad-h factor (first-order consistent only on
    /// regular distributions).
    #[default]
    Kernel,
    /// The matrix-corrected (linearly exact) estimate: a D x D solve per particle.
    Matrix,
}

impl Limiter {
    /// The limited slope of a pair: `ga`, `gb` are the particles' slopes along the pair, `c`
    /// the pair's difference quotient (q_a - q_b) / r. The result has the sign of `c` (or is
    /// zero) and |result| <= |c|.
    #[inline]
    pub fn limit(self, ga: f64, gb: f64, c: f64) -> f64 {
        let l = if ga * gb > 0.0 {
            match self {
                Limiter::VanLeer => 2.0 * ga * gb / (ga + gb),
                Limiter::Minmod => {
                    if ga > 0.0 {
                        ga.min(gb)
                    } else {
                        ga.max(gb)
                    }
                }
            }
        } else {
            0.0
        };
        if l * c > 0.0 {
            if c > 0.0 { l.min(c) } else { l.max(c) }
        } else {
            0.0
        }
    }

    /// The reconstructed jump q_a* - q_b* of a raw jump `delta` = q_a - q_b at separation
    /// `r` > 0, from the particles' slopes `ga`, `gb` along e_ab: same sign as `delta`, never
    /// larger in magnitude, zero for a linear field.
    #[inline]
    pub fn jump(self, delta: f64, r: f64, ga: f64, gb: f64) -> f64 {
        let j = delta - r * self.limit(ga, gb, delta / r);
        // r (delta / r) can exceed delta by an ulp: never let that flip the sign.
        if j * delta > 0.0 { j } else { 0.0 }
    }
}

/// Per-particle gradients for the reconstruction (coordinate derivatives; components beyond
/// the dimension are zero).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Slopes {
    /// d_j S_i as `s[i][j]`.
    pub s: [[f64; 3]; 3],
    /// d_j u.
    pub u: [f64; 3],
}

impl Slopes {
    /// e_i e_j d_j S_i: the slope of S.e along e.
    #[inline]
    pub fn along_s(&self, e: &[f64; 3]) -> f64 {
        let mut g = 0.0;
        for i in 0..3 {
            g += e[i] * (self.s[i][0] * e[0] + self.s[i][1] * e[1] + self.s[i][2] * e[2]);
        }
        g
    }

    /// e_j d_j u.
    #[inline]
    pub fn along_u(&self, e: &[f64; 3]) -> f64 {
        self.u[0] * e[0] + self.u[1] * e[1] + self.u[2] * e[2]
    }
}

/// A matrix-corrected gradient whose matrix is worse conditioned than this (|det M| against
/// (tr M / D)^D; M is the identity on a well-sampled distribution) falls back to the kernel
/// estimate for that particle, counted in [`crate::Derived::gradient_fallbacks`].
pub const MATRIX_MIN_RELATIVE_DET: f64 = 1e-4;

/// Whether a D x D moment matrix M (in the top-left of `m`) is well enough conditioned to invert:
/// |det M| at least [`MATRIX_MIN_RELATIVE_DET`] times (tr M / D)^D. Shared by the slopes' and
/// the forces' matrix corrections.
pub(crate) fn well_conditioned<const D: usize>(m: &[[f64; 3]; 3]) -> bool {
    // det M, with unit diagonal beyond the dimension.
    let mut m3 = *m;
    for k in D..3 {
        m3[k][k] = 1.0;
    }
    let det = m3[0][0] * (m3[1][1] * m3[2][2] - m3[1][2] * m3[2][1])
        - m3[0][1] * (m3[1][0] * m3[2][2] - m3[1][2] * m3[2][0])
        + m3[0][2] * (m3[1][0] * m3[2][1] - m3[1][1] * m3[2][0]);
    let trace = (0..D).map(|k| m[k][k]).sum::<f64>() / D as f64;
    det.abs() >= MATRIX_MIN_RELATIVE_DET * trace.abs().powi(D as i32)
}

impl<M: Metric, K: Kernel, E: Eos, Dm: DissipationModel, const D: usize> Sph<M, K, E, Dm, D> {
    /// Calls `f(b, x_a - x_b, |x_a - x_b|)` for every listed neighbour b of a inside a's own
    /// kernel support (K::SUPPORT h_a), in list order, a itself (zero separation) left out: the
    /// sums of the matrix-corrected gradients.
    #[inline]
    pub(crate) fn for_each_in_own_support(
        &self,
        a: usize,
        mut f: impl FnMut(usize, [f64; D], f64),
    ) {
        let reach = K::SUPPORT * self.derived.h[a];
        for b in self.neighbors.neighbors(a) {
            let b = b as usize;
            let sep = self.domain.separation(&self.points[a], &self.points[b]);
            let r2: f64 = sep.iter().map(|x| x * x).sum();
            if r2 == 0.0 || r2 >= reach * reach {
                continue;
            }
            f(b, sep, r2.sqrt());
        }
    }

    /// The gradients of S_i and u at every particle for the reconstruction (a no-op when the
    /// parameters ask for none). Needs the densities and primitives of this evaluation
    /// ([`Sph::density`], [`Sph::primitives`]); each particle sums its own list in order, so the
    /// result does not depend on the thread count.
    pub fn gradients(&mut self, state: &State) {
        let crate::Reconstruction::Linear { gradient, .. } = self.params.dissipation.reconstruction
        else {
            return;
        };
        crate::passes::bump(|c| c.gradients += 1);
        let n = self.len();
        let mut slopes = std::mem::take(&mut self.derived.slopes);
        slopes.resize(n, Slopes::default());
        let this = &*self;
        let fallbacks: usize = slopes
            .par_iter_mut()
            .enumerate()
            .map(|(a, out)| {
                let (s, fell_back) = this.slopes_of(a, state, gradient);
                *out = s;
                usize::from(fell_back)
            })
            .sum();
        self.derived.slopes = slopes;
        self.derived.gradient_fallbacks = fallbacks;
    }

    /// Particle a's slopes, and whether a matrix estimate fell back to the kernel estimate.
    fn slopes_of(&self, a: usize, state: &State, est: GradientEstimate) -> (Slopes, bool) {
        let matrix = est == GradientEstimate::Matrix;
        let (e, m) = self.gradient_sums(a, state, matrix);
        if matrix {
            match solve_transposed::<D>(&m, &e) {
                Some(s) => return (s, false),
                None => {
                    let (e, _) = self.gradient_sums(a, state, false);
                    return (self.kernel_estimate(a, e), true);
                }
            }
        }
        (self.kernel_estimate(a, e), false)
    }

    /// E = sum_b w_b (q_b - q_a) grad_a W_ab(h_a) for q = S_i and u, with w_b = nu_b (kernel
    /// estimate) or V_b = nu_b / N_b (matrix estimate, which also returns
    /// M^ij = sum_b V_b (x_b - x_a)^i d_j W_ab(h_a)).
    fn gradient_sums(&self, a: usize, state: &State, matrix: bool) -> (Slopes, [[f64; 3]; 3]) {
        let d = &self.derived;
        let mut m = [[0.0; 3]; 3];
        let mut e = Slopes::default();
        self.for_each_in_own_support(a, |b, sep, r| {
            let w = if matrix {
                self.nu[b] / d.n_comp[b]
            } else {
                self.nu[b]
            };
            // w grad_a W_ab = w (dW/dr / r) (x_a - x_b).
            let f = w * self.kernel.dw_dr_inv::<D>(r, d.inv_h[a]) / r;
            let du = d.u[b] - d.u[a];
            let ds: [f64; 3] = core::array::from_fn(|i| state.s_dn[i][b] - state.s_dn[i][a]);
            for j in 0..D {
                let gw = f * sep[j];
                e.u[j] += du * gw;
                for i in 0..3 {
                    e.s[i][j] += ds[i] * gw;
                }
                if matrix {
                    for i in 0..D {
                        m[i][j] -= sep[i] * gw;
                    }
                }
            }
        });
        (e, m)
    }

    /// The kernel estimate from its sums: E / (Omega_a N_a).
    fn kernel_estimate(&self, a: usize, mut e: Slopes) -> Slopes {
        let d = &self.derived;
        let c = 1.0 / (d.omega[a] * d.n_comp[a]);
        for j in 0..3 {
            e.u[j] *= c;
            for i in 0..3 {
                e.s[i][j] *= c;
            }
        }
        e
    }
}

/// Solves sum_i G_i M^ij = E^j (G = (M^T)^-1 E) for every field of `e`, or `None` if M is
/// singular or worse conditioned than [`MATRIX_MIN_RELATIVE_DET`].
fn solve_transposed<const D: usize>(m: &[[f64; 3]; 3], e: &Slopes) -> Option<Slopes> {
    // (det M equals det M^T.)
    if !well_conditioned::<D>(m) {
        return None;
    }
    let inv = SMatrix::<f64, D, D>::from_fn(|j, i| m[i][j]).try_inverse()?;
    let solve = |v: &[f64; 3]| -> [f64; 3] {
        let g = inv * SVector::<f64, D>::from_fn(|j, _| v[j]);
        core::array::from_fn(|j| if j < D { g[j] } else { 0.0 })
    };
    let mut s = Slopes {
        u: solve(&e.u),
        ..Slopes::default()
    };
    for i in 0..3 {
        s.s[i] = solve(&e.s[i]);
    }
    Some(s)
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        /// The reconstructed jump keeps the raw jump's sign and never exceeds it (an inequality
        /// that holds exactly in floating point: the limited slope is clamped to delta / r).
        #[test]
        fn jump_is_between_zero_and_the_raw_jump(
            delta in -10.0f64..10.0, r in 1e-3f64..1.0, ga in -50.0f64..50.0, gb in -50.0f64..50.0,
            minmod in any::<bool>(),
        ) {
            let lim = if minmod { Limiter::Minmod } else { Limiter::VanLeer };
            let j = lim.jump(delta, r, ga, gb);
            prop_assert!(j * delta >= 0.0, "sign flipped: {j} against {delta}");
            prop_assert!(j.abs() <= delta.abs() * (1.0 + 1e-15), "{j} larger than {delta}");
            // Symmetric under exchange of a and b (ga, gb swap; for an odd quantity all flip),
            // bit for bit up to the sign of a zero.
            let same = |x: f64, y: f64| x.to_bits() == y.to_bits() || (x.abs() + y.abs()) == 0.0;
            prop_assert!(same(lim.jump(delta, r, gb, ga), j));
            prop_assert!(same(-lim.jump(-delta, r, -ga, -gb), j));
        }
    }

    /// A linear field (equal slopes, jump = slope times separation) has no reconstructed jump.
    #[test]
    fn linear_field_has_no_jump() {
        for lim in [Limiter::VanLeer, Limiter::Minmod] {
            for g in [-3.0, 0.5, 7.0] {
                let r = 0.01;
                // Round-off: delta / r and the limiter's arithmetic are each within an ulp or two.
                assert!(lim.jump(g * r, r, g, g).abs() <= 4.0 * f64::EPSILON * (g * r).abs());
            }
        }
    }

    /// The matrix solve inverts M^T and refuses a degenerate neighbourhood (all neighbours on a
    /// line in 3D: M of rank one), so that the caller falls back to the kernel estimate.
    #[test]
    fn matrix_solve_and_its_refusal() {
        let e = Slopes {
            s: [[1.0, 2.0, 3.0], [0.0, -1.0, 0.5], [4.0, 0.0, 0.0]],
            u: [0.5, -0.25, 2.0],
        };
        // M = diag(2, 4, 1) plus an off-diagonal term: G M = E checked by multiplying back.
        let m = [[2.0, 0.3, 0.0], [0.0, 4.0, 0.0], [0.0, 0.0, 1.0]];
        let g = solve_transposed::<3>(&m, &e).expect("regular");
        for j in 0..3 {
            let back: f64 = (0..3).map(|i| g.u[i] * m[i][j]).sum();
            assert!((back - e.u[j]).abs() < 1e-15, "{back} against {}", e.u[j]);
        }
        let line = [[1.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]];
        assert!(solve_transposed::<3>(&line, &e).is_none());
        // In 1D the same matrix is regular (only m[0][0] counts).
        assert!(solve_transposed::<1>(&line, &e).is_some());
    }

    /// At a step (slopes on either side small against the pair's quotient) the jump is kept.
    #[test]
    fn a_discontinuity_keeps_its_jump() {
        let j = Limiter::VanLeer.jump(1.0, 0.01, 0.1, 0.1);
        assert!((j - (1.0 - 0.01 * 0.1)).abs() < 1e-15);
        // Slopes of opposite sign (an extremum): no reconstruction at all.
        assert_eq!(
            Limiter::VanLeer.jump(1.0, 0.01, 5.0, -5.0).to_bits(),
            1f64.to_bits()
        );
    }
}
