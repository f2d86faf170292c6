//! Relaxed ("glass") particle arrangements for the Riemann generator's `lattice = "glass"`.
//!
//! A glass is a disordered arrangement whose SPH density is nearly uniform: random points in a
//! periodic box, moved by a pressure force until the density sum is flat. This is a cheap
//! equivalent of relaxing with the solver's own equations, not the solver itself: equal-mass
//! particles, one fixed smoothing length h = eta a (a the volume spacing, 1 here), the density
//! N_a = sum_b W(r_ab, h) (self term included) through the scene's kernel, an isothermal
//! pressure P = N, and the Newtonian SPH pressure force
//!   dv_a/dt = -sum_b (P_a / N_a^2 + P_b / N_b^2) grad_a W(r_ab, h)
//! (Monaghan 1992, ARA&A 30, 543, section 3, for equal masses), integrated with damped dynamics
//! (each step's velocity multiplied by `DAMPING`). A uniform arrangement is the force's
//! equilibrium, so the relaxation removes exactly the density noise the real equations would
//! turn into sound waves; being disordered, a glass has no flat layers for a rarefaction to stall
//! on. The box is periodic on every axis, so copies of a tile placed side by side join without a
//! seam.
//!
//! Every step is a parallel loop over particles with each particle's sums taken in the sorted
//! order of its neighbour list, so the result does not depend on the number of threads.

use crate::setup::wendland_kernel;
use grsph_io::scene::KernelKind;
use grsph_kernel::{CubicSpline, Kernel, QuinticSpline, Wendland};
use grsph_neighbors::{BoxDomain, build_neighbor_list};
use rand::RngExt;
use rand_xoshiro::Xoshiro256PlusPlus;
use rayon::prelude::*;

/// Relaxation steps. The rms density deviation of a 2D tile falls from about 30% (random
/// points) to below 1% well within this many steps (the unit tests below measure it).
pub(crate) const STEPS: usize = 300;

/// Velocity damping per step (dynamic relaxation).
const DAMPING: f64 = 0.9;

/// Time step in units of h / c_s (c_s = 1 for P = N at N = 1).
const COURANT: f64 = 0.3;

/// A relaxed tile: points in [0, lengths[k]) on the first `d` axes (the others 0), in units of
/// the volume spacing a (one particle per unit volume). `lengths[0]` is adjusted so that the
/// tile holds a whole number of particles; the adjusted lengths are returned with the points,
/// and the rms relative deviation of the final density sums from their mean.
pub(crate) struct Tile {
    pub(crate) points: Vec<[f64; 3]>,
    pub(crate) lengths: [f64; 3],
    pub(crate) density_rms: f64,
}

/// Builds a relaxed tile of about lengths[0] x ... x lengths[d-1] particles in dimension `d`
/// (2 or 3) with the scene kernel `kind` at h = eta.
pub(crate) fn tile(
    d: usize,
    lengths: [f64; 3],
    kind: KernelKind,
    eta: f64,
    rng: &mut Xoshiro256PlusPlus,
) -> Result<Tile, String> {
    match (d, kind) {
        (2, KernelKind::M4) => relax::<CubicSpline, 2>(CubicSpline, lengths, eta, rng),
        (2, KernelKind::M6) => relax::<QuinticSpline, 2>(QuinticSpline, lengths, eta, rng),
        (2, k) => relax::<Wendland, 2>(wendland_kernel(k), lengths, eta, rng),
        (3, KernelKind::M4) => relax::<CubicSpline, 3>(CubicSpline, lengths, eta, rng),
        (3, KernelKind::M6) => relax::<QuinticSpline, 3>(QuinticSpline, lengths, eta, rng),
        (3, k) => relax::<Wendland, 3>(wendland_kernel(k), lengths, eta, rng),
        _ => Err(format!("a glass needs dimension 2 or 3, not {d}")),
    }
}

fn relax<K: Kernel, const D: usize>(
    kernel: K,
    lengths: [f64; 3],
    eta: f64,
    rng: &mut Xoshiro256PlusPlus,
) -> Result<Tile, String> {
    let h = eta;
    let reach = K::SUPPORT * h;
    // Periodic minimum images need every box length above two kernel radii.
    for (k, l) in lengths.iter().take(D).enumerate() {
        if !(*l > 2.0 * reach) {
            return Err(format!(
                "a glass tile {l:.3} spacings long on axis {k} is too short for the kernel's \
                 reach {reach:.3} spacings (it needs more than twice that)"
            ));
        }
    }
    let cross: f64 = lengths[1..D].iter().product();
    let count = (lengths[0] * cross).round();
    let mut len = lengths;
    len[0] = count / cross;
    let count = count as usize;
    let lo = [0.0; D];
    let hi: [f64; D] = core::array::from_fn(|k| len[k]);
    let domain = BoxDomain::new(lo, hi, [true; D]);
    let mut x: Vec<[f64; D]> = (0..count)
        .map(|_| core::array::from_fn(|k| len[k] * rng.random::<f64>()))
        .collect();
    let mut v = vec![[0.0; D]; count];
    let dt = COURANT * h;
    // Candidate lists within reach + skin, rebuilt once some particle has moved skin / 2.
    let skin = 0.3;
    let list_h = vec![(reach + skin) / K::SUPPORT; count];
    let mut lists = build_neighbor_list(&x, &list_h, K::SUPPORT, domain)
        .map_err(|e| format!("glass relaxation: {e}"))?;
    let mut moved = 0.0f64;
    let mut n = vec![0.0; count];
    let w0 = kernel.w::<D>(0.0, h);
    let density = |x: &[[f64; D]], lists: &grsph_neighbors::NeighborList, n: &mut [f64]| {
        n.par_iter_mut().enumerate().for_each(|(a, na)| {
            let mut s = w0;
            for b in lists.neighbors(a) {
                let r = norm(&domain.separation(&x[a], &x[b as usize]));
                s += kernel.w::<D>(r, h);
            }
            *na = s;
        });
    };
    for _ in 0..STEPS {
        density(&x, &lists, &mut n);
        let acc: Vec<[f64; D]> = (0..count)
            .into_par_iter()
            .map(|a| {
                let mut f = [0.0; D];
                for b in lists.neighbors(a) {
                    let b = b as usize;
                    let sep = domain.separation(&x[a], &x[b]);
                    let r = norm(&sep);
                    if r > 0.0 && r < reach {
                        let e = kernel.eval::<D>(r, h);
                        let c = -(1.0 / n[a] + 1.0 / n[b]) * e.dw_dr / r;
                        for k in 0..D {
                            f[k] += c * sep[k];
                        }
                    }
                }
                f
            })
            .collect();
        let mut step_max = 0.0f64;
        for a in 0..count {
            let mut d2 = 0.0;
            for k in 0..D {
                v[a][k] = DAMPING * (v[a][k] + acc[a][k] * dt);
                let dx = v[a][k] * dt;
                x[a][k] += dx;
                d2 += dx * dx;
            }
            domain.wrap(&mut x[a]);
            step_max = step_max.max(d2.sqrt());
        }
        moved += step_max;
        if moved > 0.5 * skin {
            lists = build_neighbor_list(&x, &list_h, K::SUPPORT, domain)
                .map_err(|e| format!("glass relaxation: {e}"))?;
            moved = 0.0;
        }
    }
    density(&x, &lists, &mut n);
    let mean = n.iter().sum::<f64>() / count as f64;
    let var = n.iter().map(|q| (q / mean - 1.0).powi(2)).sum::<f64>() / count as f64;
    let points = x
        .iter()
        .map(|p| {
            let mut q = [0.0; 3];
            q[..D].copy_from_slice(p);
            q
        })
        .collect();
    Ok(Tile {
        points,
        lengths: len,
        density_rms: var.sqrt(),
    })
}

fn norm<const D: usize>(s: &[f64; D]) -> f64 {
    s.iter().map(|c| c * c).sum::<f64>().sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    fn make(d: usize, lengths: [f64; 3], kind: KernelKind, eta: f64) -> Tile {
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(7);
        tile(d, lengths, kind, eta, &mut rng).unwrap()
    }

    /// Random points have a density noise of tens of percent; a lattice displaced at random by
    /// 0.2 spacings about 6% (2D M6, the shock tube's set-up before glasses). A relaxed tile
    /// must be an order of magnitude flatter than that: below 0.5% with M6 (28 neighbours in
    /// 2D), below 1% with M4 in 3D (58 neighbours; its kernel sum is the noisier on any
    /// disordered set: 0.63% measured here, against 0.04% for M6 in the 3D tube).
    #[test]
    fn relaxed_tiles_have_a_flat_density() {
        let t2 = make(2, [12.0, 12.0, 0.0], KernelKind::M6, 1.0);
        assert_eq!(t2.points.len(), 144);
        assert!(t2.density_rms < 5e-3, "2D M6: {}", t2.density_rms);
        let t3 = make(3, [7.0, 7.0, 7.0], KernelKind::M4, 1.2);
        assert_eq!(t3.points.len(), 343);
        assert!(t3.density_rms < 1e-2, "3D M4: {}", t3.density_rms);
        for p in t2.points.iter().chain(&t3.points) {
            assert!(p.iter().all(|c| c.is_finite() && *c >= 0.0));
        }
    }

    /// The lengths are adjusted to a whole number of particles, one per unit volume.
    #[test]
    fn a_tile_holds_one_particle_per_unit_volume() {
        let t = make(2, [10.3, 9.5, 0.0], KernelKind::M4, 1.2);
        let n = t.points.len() as f64;
        assert_eq!(t.points.len(), (10.3f64 * 9.5).round() as usize);
        assert!((t.lengths[0] * t.lengths[1] / n - 1.0).abs() < 1e-14);
        assert!(
            t.points
                .iter()
                .all(|p| p[0] < t.lengths[0] && p[1] < t.lengths[1])
        );
    }

    #[test]
    fn tiles_do_not_depend_on_the_thread_count() {
        let run = |threads: usize| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap()
                .install(|| make(2, [10.0, 10.0, 0.0], KernelKind::WendlandC4, 1.5))
        };
        let (a, b) = (run(1), run(2));
        assert!(
            a.points
                .iter()
                .zip(&b.points)
                .all(|(p, q)| p.iter().zip(q).all(|(x, y)| x.to_bits() == y.to_bits()))
        );
    }

    #[test]
    fn a_tile_shorter_than_two_kernel_radii_is_refused() {
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(1);
        let e = tile(2, [5.0, 12.0, 0.0], KernelKind::M6, 1.0, &mut rng)
            .err()
            .unwrap();
        assert!(e.contains("axis 0") && e.contains("too short"), "{e}");
        let e = tile(1, [20.0, 0.0, 0.0], KernelKind::M4, 1.2, &mut rng)
            .err()
            .unwrap();
        assert!(e.contains("dimension 2 or 3"), "{e}");
    }
}
