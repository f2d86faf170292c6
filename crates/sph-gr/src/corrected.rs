//! Matrix-corrected kernel gradients in the momentum and energy equations (a scene choice,
//! `effects.force_gradient = "matrix"`; docs/equations.md, section 3.5b).
//!
//! Eqs. (30) and (39) of Rosswog (2010) exchange momentum and energy along the kernel
//! gradients grad_a W_ab(h_a) and grad_a W_ab(h_b). On a disordered particle distribution the
//! kernel-gradient estimate of a gradient is wrong even for a linear field: sum_b V_b
//! (f_b - f_a) grad_a W_ab gives M_a^T grad f instead of grad f, with M_a below, an error of
//! zeroth order in h that does not shrink with resolution at a fixed neighbour number. The
//! correction replaces every kernel gradient of particle a's smoothing length by
//!
//! ```text
//! G_a = M_a^-1 grad_a W_ab(h_a),    M_a^ij = sum_b V_b (x_b - x_a)^i d_j W_ab(h_a),
//! ```
//!
//! with V_b = nu_b / N_b: the matrix of the slopes' matrix estimate ([`crate::reconstruct`]),
//! symmetric and positive definite (d_j W_ab(h_a) = (dW/dr / r) (x_a - x_b)^j with dW/dr < 0).
//! It makes sum_b V_b (f_b - f_a) G_a exactly grad f for a linear f on any particle set (the
//! linear exactness of the "integral approximation" of Garcia-Senz, Cabezon & Escartin 2012,
//! A&A 538, A9, there with W in place of d_j W; used for relativistic SPH by Rosswog 2015,
//! MNRAS 448, 3628). In eq. (30) P_a / (Omega_a N_a^2) grad_a W_ab(h_a) becomes
//! P_a / N_a^2 G_a: the matrix normalises the gradient, so the grad-h factor Omega, which does
//! the same for the kernel gradient, is dropped (M_a = Omega_a I to first order on a regular
//! lattice). The pair keeps its form: the gradient of a's smoothing length changes sign when a
//! and b swap, so every exchanged quantity stays antisymmetric and total momentum and energy are
//! conserved exactly, as with the kernel gradient. The equations are no longer derived from a
//! Lagrangian, and the density and its rate (eqs. 14, 19) keep the plain kernel.
//!
//! What is stored per particle is C_a = Omega_a M_a^-1, so that the pair loop multiplies the
//! pressure factor P_a sqrt(-g) / (Omega_a N_a^2) it already has by C_a grad_a W_ab(h_a). A
//! matrix worse conditioned than [`crate::reconstruct::MATRIX_MIN_RELATIVE_DET`] (too few
//! neighbours on one side, a particle at the edge of the fluid) gives C_a = I: that particle
//! keeps eq. (30)'s kernel gradient, counted in [`crate::Derived::force_matrix_fallbacks`].

use crate::eos::Eos;
use crate::params::DissipationModel;
use crate::system::Sph;
use grsph_kernel::Kernel;
use grsph_metric::Metric;
use nalgebra::SMatrix;
use rayon::prelude::*;

/// Which gradient the momentum and energy equations exchange along.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum ForceGradient {
    /// The kernel gradients of eqs. (30) and (39), with the grad-h factors (eq. 18).
    #[default]
    Kernel,
    /// The matrix-corrected gradients above: one D x D inverse per particle and a 3 x 3 product
    /// per pair side.
    Matrix,
}

/// The identity, C_a of a particle whose matrix fell back to the kernel gradient.
pub const IDENTITY: [[f64; 3]; 3] = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];

/// C v for a row-major 3 x 3 matrix.
#[inline]
pub fn apply(c: &[[f64; 3]; 3], v: &[f64; 3]) -> [f64; 3] {
    core::array::from_fn(|i| c[i][0] * v[0] + c[i][1] * v[1] + c[i][2] * v[2])
}

impl<M: Metric, K: Kernel, E: Eos, Dm: DissipationModel, const D: usize> Sph<M, K, E, Dm, D> {
    /// Whether the pair loop uses the matrix-corrected gradients.
    #[inline]
    pub(crate) fn matrix_forces(&self) -> bool {
        self.params.force_gradient == ForceGradient::Matrix
    }

    /// C_a = Omega_a M_a^-1 for every particle the pair loop reads (all of them, or with
    /// individual time steps the active ones and their candidates), into
    /// `derived.force_matrix`; a no-op unless the parameters ask for the matrix-corrected
    /// gradients. Needs this evaluation's h, N and Omega ([`Sph::density`]); each particle sums
    /// its own list in order, so the result does not depend on the thread count.
    pub fn force_matrices(&mut self) {
        if !self.matrix_forces() {
            return;
        }
        crate::passes::bump(|c| c.force_matrices += 1);
        let n = self.len();
        let mut out = std::mem::take(&mut self.derived.force_matrix);
        out.resize(n, IDENTITY);
        let this = &*self;
        let fallbacks: usize = out
            .par_iter_mut()
            .enumerate()
            .map(|(a, c)| {
                if !this.is_touched(a) {
                    return 0;
                }
                match this.force_matrix_of(a) {
                    Some(m) => {
                        *c = m;
                        0
                    }
                    None => {
                        *c = IDENTITY;
                        1
                    }
                }
            })
            .sum();
        self.derived.force_matrix = out;
        self.derived.force_matrix_fallbacks = fallbacks;
    }

    /// Omega_a M_a^-1 of particle a, or `None` for an ill-conditioned M_a.
    fn force_matrix_of(&self, a: usize) -> Option<[[f64; 3]; 3]> {
        let d = &self.derived;
        let mut m = [[0.0; 3]; 3];
        self.for_each_in_own_support(a, |b, sep, r| {
            // V_b (x_b - x_a)^i d_j W_ab(h_a) = -V_b (dW/dr / r) sep^i sep^j.
            let f = self.nu[b] / d.n_comp[b] * self.kernel.dw_dr_inv::<D>(r, d.inv_h[a]) / r;
            for i in 0..D {
                for j in 0..D {
                    m[i][j] -= f * sep[i] * sep[j];
                }
            }
        });
        if !crate::reconstruct::well_conditioned::<D>(&m) {
            return None;
        }
        let inv = SMatrix::<f64, D, D>::from_fn(|i, j| m[i][j]);
        let inv = inv.try_inverse()?;
        let omega = d.omega[a];
        let mut c = IDENTITY;
        for i in 0..D {
            for j in 0..D {
                c[i][j] = omega * inv[(i, j)];
            }
        }
        Some(c)
    }
}
