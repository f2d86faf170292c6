//! Initial conditions from a scene's `particles` table: positions, baryon numbers and primitive
//! states, turned into evolved variables once the densities are known.

use crate::RunError;
use grsph_io::scene::{FluidState, Lattice, ParticlesSpec, Scene};
use grsph_metric::Metric;
use rand::{RngExt, SeedableRng};

/// One particle before its evolved variables are known.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Seed {
    pub(crate) x: [f64; 3],
    pub(crate) nu: f64,
    pub(crate) state: FluidState,
}

/// Lattice positions and particle volume for a generator, in dimension `d`.
/// sqrt(gamma) W at a point for a state: the factor from rest-frame to computing-frame density.
pub(crate) type FrameFactor<'a> = &'a dyn Fn(&[f64; 3], &FluidState) -> Result<f64, RunError>;

pub(crate) fn generate(
    scene: &Scene,
    d: usize,
    frame: FrameFactor<'_>,
) -> Result<(Vec<Seed>, f64), RunError> {
    let dom = &scene.domain;
    let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(scene.seed);
    let seeds = match &scene.particles {
        ParticlesSpec::Riemann {
            interface,
            count_left,
            left,
            right,
        } => {
            // Equal nu: the left spacing along x is (interface - lo) / count_left; each side's
            // transverse spacing fits its periodic width and its x spacing then makes the
            // density exact: a_x = nu / (n prod a_t).
            let a_left = (interface - dom.lo[0]) / *count_left as f64;
            // Lattices of the computing-frame density N = sqrt(gamma) W n (eq. 11) of each
            // state, evaluated at the middle of its side (exact for the flat slabs the
            // generator is meant for).
            let centre = |x0: f64, x1: f64| {
                let mut c = [0.5 * (x0 + x1), 0.0, 0.0];
                for k in 1..d {
                    c[k] = 0.5 * (dom.lo[k] + dom.hi[k]);
                }
                c
            };
            let n_comp_left = left.n * frame(&centre(dom.lo[0], *interface), left)?;
            let n_comp_right = right.n * frame(&centre(*interface, dom.hi[0]), right)?;
            let nu = n_comp_left * a_left.powi(d as i32);
            let mut seeds = Vec::new();
            for (state, n_comp, x0, x1, forward) in [
                (left, n_comp_left, dom.lo[0], *interface, false),
                (right, n_comp_right, *interface, dom.hi[0], true),
            ] {
                let nominal = (nu / n_comp).powf(1.0 / d as f64);

                let mut trans: Vec<(f64, f64, usize)> = Vec::new();
                for k in 1..d {
                    let len = dom.hi[k] - dom.lo[k];
                    let count = (len / nominal).round().max(1.0) as usize;
                    trans.push((dom.lo[k], len / count as f64, count));
                }
                let cross: f64 = trans.iter().map(|t| t.1).product();
                let ax = nu / (n_comp * cross);
                let nx = ((x1 - x0) / ax).round() as usize;
                for i in 0..nx {
                    // Rows are laid from the interface outwards so both sides meet it at half a
                    // spacing.
                    let x = if forward {
                        x0 + (i as f64 + 0.5) * ax
                    } else {
                        x1 - (i as f64 + 0.5) * ax
                    };
                    for_each_transverse(&trans, |yz| {
                        seeds.push(Seed {
                            x: [x, yz[0], yz[1]],
                            nu,
                            state: *state,
                        })
                    });
                }
            }
            seeds
        }
        ParticlesSpec::Uniform {
            lattice,
            spacing,
            state,
            perturbation,
        } => {
            let mut seeds = Vec::new();
            for x in lattice_points(dom.lo.as_slice(), dom.hi.as_slice(), d, *spacing, *lattice) {
                // nu = N V with N = sqrt(gamma) W n at the lattice point (eq. 11).
                let nu = state.n * frame(&x, state)? * spacing.powi(d as i32);
                seeds.push(Seed {
                    x,
                    nu,
                    state: *state,
                });
            }
            for s in &mut seeds {
                for k in 0..d {
                    s.x[k] += perturbation * spacing * (2.0 * rng.random::<f64>() - 1.0);
                }
            }
            seeds
        }
        ParticlesSpec::Blast {
            spacing,
            ambient,
            p_blast,
            radius,
            center,
        } => {
            let mut seeds = Vec::new();
            for x in lattice_points(
                dom.lo.as_slice(),
                dom.hi.as_slice(),
                d,
                *spacing,
                Lattice::Cubic,
            ) {
                let r2: f64 = (0..d).map(|k| (x[k] - center[k]).powi(2)).sum();
                let p = if r2 < radius * radius {
                    *p_blast
                } else {
                    ambient.p
                };
                let nu = ambient.n * frame(&x, ambient)? * spacing.powi(d as i32);
                seeds.push(Seed {
                    x,
                    nu,
                    state: FluidState { p, ..*ambient },
                });
            }
            seeds
        }
        ParticlesSpec::Geodesics { .. }
        | ParticlesSpec::FromSnapshot { .. }
        | ParticlesSpec::Michel { .. } => {
            unreachable!("handled by the dust, restart and Michel paths")
        }
    };
    if seeds.is_empty() {
        return Err(RunError::Setup(
            "the particle generator produced no particles (empty particle set)".into(),
        ));
    }
    let spacing = match &scene.particles {
        ParticlesSpec::Riemann {
            interface,
            count_left,
            ..
        } => (interface - dom.lo[0]) / *count_left as f64,
        ParticlesSpec::Uniform { spacing, .. } | ParticlesSpec::Blast { spacing, .. } => *spacing,
        _ => 1.0,
    };
    Ok((seeds, spacing))
}

fn for_each_transverse(trans: &[(f64, f64, usize)], mut f: impl FnMut([f64; 2])) {
    match trans.len() {
        0 => f([0.0, 0.0]),
        1 => {
            for j in 0..trans[0].2 {
                f([trans[0].0 + (j as f64 + 0.5) * trans[0].1, 0.0]);
            }
        }
        _ => {
            for j in 0..trans[0].2 {
                for k in 0..trans[1].2 {
                    f([
                        trans[0].0 + (j as f64 + 0.5) * trans[0].1,
                        trans[1].0 + (k as f64 + 0.5) * trans[1].1,
                    ]);
                }
            }
        }
    }
}

/// Cell-centred lattice points filling [lo, hi) in the first `d` axes. Hexagonal: every other
/// row (along the second axis) and layer is shifted by half a spacing along x.
fn lattice_points(lo: &[f64], hi: &[f64], d: usize, a: f64, lattice: Lattice) -> Vec<[f64; 3]> {
    let counts: Vec<usize> = (0..d)
        .map(|k| ((hi[k] - lo[k]) / a).floor() as usize)
        .collect();
    let mut out = Vec::new();
    let ny = if d > 1 { counts[1] } else { 1 };
    let nz = if d > 2 { counts[2] } else { 1 };
    for kz in 0..nz {
        for ky in 0..ny {
            let shift = match lattice {
                Lattice::Hexagonal if (ky + kz) % 2 == 1 => 0.5 * a,
                _ => 0.0,
            };
            for kx in 0..counts[0] {
                let mut x = [0.0; 3];
                x[0] = lo[0] + (kx as f64 + 0.5) * a + shift;
                if x[0] >= hi[0] {
                    x[0] -= hi[0] - lo[0];
                }
                if d > 1 {
                    x[1] = lo[1] + (ky as f64 + 0.5) * a;
                }
                if d > 2 {
                    x[2] = lo[2] + (kz as f64 + 0.5) * a;
                }
                out.push(x);
            }
        }
    }
    out
}

/// The Eulerian velocity V^i of a scene velocity at event `x`, with its Lorentz factor, or an
/// error if gamma_ij V^i V^j >= 1 there.
pub(crate) fn eulerian<M: Metric>(
    metric: &M,
    x: &[f64; 4],
    v: [f64; 3],
    particle: usize,
) -> Result<([f64; 3], f64), RunError> {
    let split = metric.split(x);
    let mut v2 = 0.0;
    for i in 0..3 {
        for j in 0..3 {
            v2 += split.gamma_dn[i][j] * v[i] * v[j];
        }
    }
    if !(v2 < 1.0) {
        return Err(RunError::Setup(format!(
            "particle {particle} at {:?}: velocity {v:?} has gamma_ij V^i V^j = {v2} >= 1 (not timelike)",
            &x[1..]
        )));
    }
    Ok((v, 1.0 / (1.0 - v2).sqrt()))
}
