//! The uniform generator, and the lattices (cubic, hexagonal, glass) it shares with the blast
//! and shear-layer generators.

use super::*;
use rand::RngExt;

/// The seeds and the nominal spacing of this generator's scene.
pub(super) fn seeds(g: &mut Gen<'_>) -> Result<(Vec<Seed>, f64), RunError> {
    let (scene, d, frame, eta) = (g.scene, g.d, g.frame, g.eta);
    let rng = &mut g.rng;
    let ParticlesSpec::Uniform {
        lattice,
        spacing,
        state,
        perturbation,
    } = &scene.particles
    else {
        return Err(not_this(scene, "Uniform"));
    };
    let mut seeds = Vec::new();
    let (points, vol) = lattice_points(scene, d, *spacing, *lattice, eta, rng)?;
    for x in points {
        // nu = N V with N = sqrt(gamma) W n at the lattice point (eq. 11).
        let nu = state.n * frame(&x, state)? * vol;
        seeds.push(Seed {
            x,
            lattice: x,
            nu,
            state: *state,
            held: false,
        });
    }
    for s in &mut seeds {
        for k in 0..d {
            s.x[k] += perturbation * spacing * (2.0 * rng.random::<f64>() - 1.0);
        }
    }
    Ok((seeds, *spacing))
}

/// Longest glass tile, in spacings, per axis (2D, 3D): a box longer than this is tiled by
/// whole copies of a shorter tile. The relaxation costs 300 steps over the tile's particles
/// (4,096 in 2D, 13,824 in 3D at the cap: a few seconds).
const GLASS_TILE_CAP: [f64; 2] = [64.0, 24.0];

/// The points of a lattice filling the scene's box [lo, hi) at spacing `a`, and the volume of
/// each particle's cell (a^D for the regular lattices; for a glass the box volume over the
/// particle number, the tile being stretched by less than 1/(its particle number) along x so
/// that whole copies tile the box exactly).
pub(super) fn lattice_points(
    scene: &Scene,
    d: usize,
    a: f64,
    lattice: Lattice,
    eta: f64,
    rng: &mut rand_xoshiro::Xoshiro256PlusPlus,
) -> Result<(Vec<[f64; 3]>, f64), RunError> {
    let (lo, hi) = (scene.domain.lo.as_slice(), scene.domain.hi.as_slice());
    if lattice != Lattice::Glass {
        return Ok((regular_points(lo, hi, d, a, lattice), a.powi(d as i32)));
    }
    let cap = GLASS_TILE_CAP[d.clamp(2, 3) - 2];
    let mut copies = [1usize; 3];
    let mut lens = [0.0; 3];
    for k in 0..d {
        let l = (hi[k] - lo[k]) / a;
        copies[k] = (l / cap).ceil().max(1.0) as usize;
        lens[k] = l / copies[k] as f64;
    }
    let tile = crate::glass::tile(d, lens, scene.kernel.kind, eta, rng)
        .map_err(|e| RunError::Setup(format!("particles.lattice = \"glass\": {e}")))?;
    eprintln!(
        "grsph: glass tile of {} particles relaxed in {} steps, density rms {:.1e}, {} copies",
        tile.points.len(),
        crate::glass::STEPS,
        tile.density_rms,
        copies[..d].iter().product::<usize>()
    );
    let step: Vec<f64> = (0..d).map(|k| (hi[k] - lo[k]) / copies[k] as f64).collect();
    let mut out = Vec::with_capacity(tile.points.len() * copies[..d].iter().product::<usize>());
    for cz in 0..copies[2] {
        for cy in 0..copies[1] {
            for cx in 0..copies[0] {
                let c = [cx, cy, cz];
                for p in &tile.points {
                    let mut x = [0.0; 3];
                    for k in 0..d {
                        x[k] = lo[k] + (c[k] as f64 + p[k] / tile.lengths[k]) * step[k];
                    }
                    out.push(x);
                }
            }
        }
    }
    let volume: f64 = (0..d).map(|k| hi[k] - lo[k]).product::<f64>() / out.len() as f64;
    Ok((out, volume))
}

/// Cell-centred lattice points filling [lo, hi) in the first `d` axes. Hexagonal: every other
/// row (along the second axis) and layer is shifted by half a spacing along x.
fn regular_points(lo: &[f64], hi: &[f64], d: usize, a: f64, lattice: Lattice) -> Vec<[f64; 3]> {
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

/// The exact solution of a uniform scene on Minkowski: the state itself, unchanged for all
/// time, wherever no wave from an open face has arrived (a face not periodic drains into
/// vacuum; the rarefaction's head moves inwards at the state's characteristic speed); those
/// faces are open bounds.
/// Dust has no pressure waves and keeps the state everywhere.
pub(super) fn exact(scene: &Scene) -> Result<Exact, String> {
    use grsph_io::scene::{EosSpec, SpacetimeSpec};
    let ParticlesSpec::Uniform { state, .. } = &scene.particles else {
        return Err(not_this(scene, "Uniform").to_string());
    };
    if !matches!(scene.spacetime, SpacetimeSpec::Minkowski) {
        return Err(
            "a uniform state is an exact solution on Minkowski only (on FLRW it dilutes: \
             grsph_exact::flrw)"
                .into(),
        );
    }
    // Characteristic speeds along each axis, c_s^2 from the EOS (a polytrope on its adiabat,
    // u = K n^(Gamma - 1) / (Gamma - 1), as the start sets it).
    let cs2 = {
        use grsph_sph_gr::Eos;
        match scene.eos {
            EosSpec::IdealGas { gamma } => grsph_sph_gr::IdealGas { gamma }
                .sound_speed2(state.n, state.p / ((gamma - 1.0) * state.n)),
            EosSpec::Polytrope { gamma, k } => grsph_sph_gr::Polytrope { k, gamma }
                .sound_speed2(state.n, k * state.n.powf(gamma - 1.0) / (gamma - 1.0)),
            EosSpec::Dust => 0.0,
        }
    };
    let speeds = |k: usize| super::flat_char_speeds(cs2, &state.v, k);
    let st = ExactState {
        n: state.n,
        v: state.v,
        p: match scene.eos {
            EosSpec::Polytrope { gamma, k } => k * state.n.powf(gamma),
            EosSpec::Dust => 0.0,
            EosSpec::IdealGas { .. } => state.p,
        },
    };
    let (t0, d, dom) = (scene.start_time(), scene.dimension, scene.domain.clone());
    let lam: Vec<(f64, f64)> = (0..d).map(speeds).collect();
    let region = move |t: f64| {
        let dt = (t - t0).max(0.0);
        let mut bounds = [[f64::NEG_INFINITY, f64::INFINITY]; 3];
        let mut open = [[false; 2]; 3];
        for k in 0..d {
            if dom.periodic.get(k).copied().unwrap_or(false) {
                bounds[k] = [dom.lo[k], dom.hi[k]];
            } else {
                bounds[k] = [
                    dom.lo[k] + lam[k].1.max(0.0) * dt,
                    dom.hi[k] + lam[k].0.min(0.0) * dt,
                ];
                open[k] = [true, true];
            }
            if !(bounds[k][0] < bounds[k][1]) {
                return Err(format!(
                    "by t = {t} the rarefactions from the open faces along axis {k} have \
                     crossed the domain"
                ));
            }
        }
        Ok(Region::Box { bounds, open })
    };
    Ok(Exact::new(
        "the uniform initial state (a steady solution)".into(),
        move |_, _| st,
        region,
    ))
}
