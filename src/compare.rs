//! A snapshot against the exact solution of its own scene, where its problem family has one
//! (`grsph info` prints it): volume-weighted L1 errors over the fluid particles in the region
//! where the solution holds (with their kernels inside its open bounds), computed as
//! `cargo xtask validate` computes them.
//!
//! L1(q) = sum_a V_a |q_a - q_exact(x_a)| / sum_a V_a with V_a = nu_a / N_a, over the fluid
//! particles (held boundary particles are never counted) inside the region; the relative L1
//! divides by sum_a V_a |q_exact(x_a)| / sum_a V_a instead of sum_a V_a alone, and is NaN where
//! that mean is zero. Velocities are the coordinate components v^i, one figure per axis of the
//! scene.

use crate::setup::{Region, exact_solution};
use grsph_io::{Scene, Snapshot};

/// One snapshot's errors against its scene's exact solution.
#[derive(Clone, Debug, PartialEq)]
pub struct Comparison {
    /// The exact solution, with its citation.
    pub exact: String,
    /// Where it was compared.
    pub region: Region,
    /// The fluid particles counted.
    pub particles: usize,
    /// The scene's dimension (the number of velocity components reported).
    pub dimension: usize,
    /// L1 of the rest density n.
    pub l1_n: f64,
    /// L1 of each coordinate velocity component v^i.
    pub l1_v: [f64; 3],
    /// L1 of the pressure P.
    pub l1_p: f64,
    /// The volume-weighted means of |n_exact|, |v^i_exact| and |P_exact| (the relative L1 is
    /// the L1 over these).
    pub mean_exact: [f64; 5],
}

impl Comparison {
    /// The relative L1 of n, v^x, v^y, v^z and P (NaN where the exact mean is zero).
    pub fn relative(&self) -> [f64; 5] {
        let q = [
            self.l1_n,
            self.l1_v[0],
            self.l1_v[1],
            self.l1_v[2],
            self.l1_p,
        ];
        core::array::from_fn(|i| {
            if self.mean_exact[i] > 0.0 {
                q[i] / self.mean_exact[i]
            } else {
                f64::NAN
            }
        })
    }
}

/// Compares `snap` with the exact solution of the scene it records. An error says why it
/// cannot: the scene has no exact solution (and why), it holds nowhere at the snapshot's time,
/// or no fluid particle lies where it holds.
pub fn against_exact(snap: &Snapshot) -> Result<Comparison, String> {
    let scene = Scene::from_toml(&snap.scene, "the snapshot's scene").map_err(|e| e.to_string())?;
    let exact = exact_solution(&scene)?;
    let held = |a: usize| snap.held.get(a).copied().unwrap_or(false);
    let region = exact.region(snap.time)?;
    let (mut vol, mut err, mut mean) = (0.0, [0.0f64; 5], [0.0f64; 5]);
    let mut counted = 0;
    for a in 0..snap.len() {
        if held(a) || !region.contains(&snap.x[a], snap.kernel_support * snap.h[a]) {
            continue;
        }
        let v_a = snap.nu[a] / snap.n_comp[a];
        let e = exact.at(snap.time, &snap.x[a]);
        let q = [
            snap.n[a],
            snap.v[a][0],
            snap.v[a][1],
            snap.v[a][2],
            snap.p[a],
        ];
        let w = [e.n, e.v[0], e.v[1], e.v[2], e.p];
        for i in 0..5 {
            err[i] += v_a * (q[i] - w[i]).abs();
            mean[i] += v_a * w[i].abs();
        }
        vol += v_a;
        counted += 1;
    }
    if counted == 0 {
        return Err(format!(
            "no fluid particle lies where the exact solution holds ({region})"
        ));
    }
    Ok(Comparison {
        exact: exact.name,
        region,
        particles: counted,
        dimension: scene.dimension,
        l1_n: err[0] / vol,
        l1_v: [err[1] / vol, err[2] / vol, err[3] / vol],
        l1_p: err[4] / vol,
        mean_exact: mean.map(|m| m / vol),
    })
}
