//! The Riemann-tube generator: two states either side of a plane interface normal to x, equal
//! baryon number per particle, cubic, close-packed or glass lattices, optional held end layers.

use super::*;
use rand::RngExt;

/// The seeds and the nominal spacing of this generator's scene.
pub(super) fn seeds(g: &mut Gen<'_>) -> Result<(Vec<Seed>, f64), RunError> {
    let (scene, d, frame, eta) = (g.scene, g.d, g.frame, g.eta);
    let dom = &scene.domain;
    let rng = &mut g.rng;
    let ParticlesSpec::Riemann {
        interface,
        count_left,
        left,
        right,
        lattice,
        perturbation,
        boundary_supports,
    } = &scene.particles
    else {
        return Err(not_this(scene, "Riemann"));
    };
    // Equal nu: the left spacing along x is (interface - lo) / count_left; each side's
    // transverse layer fits its periodic width and its x spacing then makes the
    // density exact: a_x = nu / (n * transverse area per particle).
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
    let lo_t = [dom.lo.get(1).copied(), dom.lo.get(2).copied()];
    let width = |k: usize| dom.hi[k] - dom.lo[k];
    let mut seeds = Vec::new();
    for (state, n_comp, x0, x1, forward) in [
        (left, n_comp_left, dom.lo[0], *interface, false),
        (right, n_comp_right, *interface, dom.hi[0], true),
    ] {
        let held_thickness = |a: f64| {
            let h = eta * a;
            boundary_supports * kernel_support(scene.kernel.kind) * h
        };
        if *lattice == RiemannLattice::Glass {
            // Copies of one relaxed periodic tile laid from the interface outwards; the
            // tile is as long along x as it is wide (at least the periodic minimum).
            let a = (nu / n_comp).powf(1.0 / d as f64);
            let reach = kernel_support(scene.kernel.kind) * eta;
            let mut lens = [0.0; 3];
            for k in 1..d {
                lens[k] = width(k) / a;
            }
            lens[0] = lens[1].max(2.0 * reach + 1.0);
            let tile = crate::glass::tile(d, lens, scene.kernel.kind, eta, rng)
                .map_err(|e| RunError::Setup(format!("particles.lattice = \"glass\": {e}")))?;
            eprintln!(
                "grsph: glass tile of the {} state: {} particles relaxed in {} steps, \
                 density rms {:.1e}",
                if forward { "right" } else { "left" },
                tile.points.len(),
                crate::glass::STEPS,
                tile.density_rms
            );
            let (side, thick) = (x1 - x0, held_thickness(a));
            let period = tile.lengths[0] * a;
            let copies = ((side + thick) / period).ceil() as usize;
            for i in 0..copies {
                for p in &tile.points {
                    let dist = (i as f64 * tile.lengths[0] + p[0]) * a;
                    if dist >= side + thick {
                        continue;
                    }
                    let x = if forward { x0 + dist } else { x1 - dist };
                    let mut lattice = [x, 0.0, 0.0];
                    for k in 1..d {
                        lattice[k] = dom.lo[k] + p[k] * a;
                    }
                    let mut q = lattice;
                    if *perturbation > 0.0 {
                        for c in q.iter_mut().take(d) {
                            *c += perturbation * a * (2.0 * rng.random::<f64>() - 1.0);
                        }
                    }
                    seeds.push(Seed {
                        x: q,
                        lattice,
                        nu,
                        state: *state,
                        held: dist >= side,
                    });
                }
            }
            continue;
        }
        let layer = TransverseLayer::fit(d, nu / n_comp, *lattice, width);
        let ax = nu / (n_comp * layer.area);
        let nx = ((x1 - x0) / ax).round() as usize;
        // Held layers continue the lattice beyond the end, at least as thick as asked
        // (whole layers).
        let n_held = if *boundary_supports > 0.0 {
            let thickness = held_thickness((nu / n_comp).powf(1.0 / d as f64));
            (thickness / ax).ceil() as usize
        } else {
            0
        };
        for i in 0..nx + n_held {
            let held = i >= nx;
            // Layers are laid from the interface outwards so both sides meet it at half
            // a spacing, and the stacking phase counts from the interface.
            let x = if forward {
                x0 + (i as f64 + 0.5) * ax
            } else {
                x1 - (i as f64 + 0.5) * ax
            };
            layer.for_each(i, lo_t, |yz| {
                let lattice = [x, yz[0], yz[1]];
                let mut p = lattice;
                if *perturbation > 0.0 {
                    let amp = perturbation * layer.min_step(ax);
                    for c in p.iter_mut().take(d) {
                        *c += amp * (2.0 * rng.random::<f64>() - 1.0);
                    }
                }
                seeds.push(Seed {
                    x: p,
                    lattice,
                    nu,
                    state: *state,
                    held,
                })
            });
        }
    }
    Ok((seeds, (interface - dom.lo[0]) / *count_left as f64))
}

/// One layer (normal to x) of a Riemann generator's lattice, fitted to the periodic transverse
/// box: `counts[k]` points at spacing `step[k]` along transverse axis k, `area` the transverse
/// area per particle (its product with the x spacing is the particle volume).
#[derive(Clone, Copy, Debug)]
pub(crate) struct TransverseLayer {
    lattice: RiemannLattice,
    dims: usize,
    counts: [usize; 2],
    step: [f64; 2],
    pub(crate) area: f64,
}

impl TransverseLayer {
    /// The layer for particle volume `vol` in dimension `d`, with box widths `width(k)` for the
    /// transverse axes k = 1, 2. The counts are whole, so the layer tiles the periodic box.
    pub(crate) fn fit(
        d: usize,
        vol: f64,
        lattice: RiemannLattice,
        width: impl Fn(usize) -> f64,
    ) -> Self {
        let dims = d - 1;
        let mut counts = [1, 1];
        let mut step = [1.0, 1.0];
        // Nominal lattice constant a of the particle volume, and the ideal transverse spacings
        // in units of a: cubic a^D = V; triangular (2D) a^2 sqrt(3)/2 = V with layers a apart
        // along the layer; fcc (3D) a^3 / sqrt(2) = V with triangular layers whose rows are
        // a sqrt(3)/2 apart (an even number of rows, since every other row is offset).
        let (a, rel, even) = match (lattice, d) {
            (RiemannLattice::ClosePacked, 2) => {
                ((vol * 2.0 / 3f64.sqrt()).sqrt(), [1.0, 1.0], [false, false])
            }
            (RiemannLattice::ClosePacked, 3) => (
                (vol * 2f64.sqrt()).cbrt(),
                [1.0, 0.5 * 3f64.sqrt()],
                [false, true],
            ),
            _ => (vol.powf(1.0 / d as f64), [1.0, 1.0], [false, false]),
        };
        for k in 0..dims {
            let len = width(k + 1);
            let ideal = len / (a * rel[k]);
            counts[k] = if even[k] {
                (2.0 * (0.5 * ideal).round()).max(2.0) as usize
            } else {
                ideal.round().max(1.0) as usize
            };
            step[k] = len / counts[k] as f64;
        }
        let area = step[..dims].iter().product();
        Self {
            lattice,
            dims,
            counts,
            step,
            area,
        }
    }

    /// The smallest spacing of the lattice with x spacing `ax`.
    fn min_step(&self, ax: f64) -> f64 {
        self.step[..self.dims].iter().fold(ax, |m, &s| m.min(s))
    }

    /// Calls `f` with the transverse coordinates of every point of layer `layer` (counted from
    /// the interface), `lo` the box's lower transverse corner.
    fn for_each(&self, layer: usize, lo: [Option<f64>; 2], mut f: impl FnMut([f64; 2])) {
        let lo = [lo[0].unwrap_or(0.0), lo[1].unwrap_or(0.0)];
        // `c` is measured from the lower corner; points shifted past the far side wrap round.
        let wrap = |k: usize, c: f64| {
            let len = self.step[k] * self.counts[k] as f64;
            lo[k] + (c - len * (c / len).floor())
        };
        // Offsets of this layer in units of the steps: triangular layers alternate by half a
        // spacing; fcc layers follow A, B, C with B = (1/2, 1/3) of a row step.
        let shift = match (self.lattice, self.dims) {
            (RiemannLattice::ClosePacked, 1) => [0.5 * (layer % 2) as f64, 0.0],
            (RiemannLattice::ClosePacked, 2) => {
                let p = (layer % 3) as f64;
                [0.5 * p, p / 3.0]
            }
            _ => [0.0, 0.0],
        };
        match self.dims {
            0 => f([0.0, 0.0]),
            1 => {
                for j in 0..self.counts[0] {
                    f([wrap(0, (j as f64 + 0.5 + shift[0]) * self.step[0]), 0.0]);
                }
            }
            _ => {
                for k in 0..self.counts[1] {
                    // In a triangular fcc layer every other row is offset by half a spacing.
                    let row = match self.lattice {
                        RiemannLattice::ClosePacked => 0.5 * (k % 2) as f64,
                        // A glass's sides are laid from relaxed tiles (`glass::tile`), never by
                        // layers; anything that asks a layer of it (an estimate) gets cubic rows.
                        RiemannLattice::Cubic | RiemannLattice::Glass => 0.0,
                    };
                    for j in 0..self.counts[0] {
                        f([
                            wrap(0, (j as f64 + 0.5 + row + shift[0]) * self.step[0]),
                            wrap(1, (k as f64 + 0.5 + shift[1]) * self.step[1]),
                        ]);
                    }
                }
            }
        }
    }
}

/// The exact solution of a Riemann-tube scene: the special-relativistic Riemann problem of its
/// two states (Martí & Müller 1994; with tangential velocity, Pons, Martí & Müller 2000), on
/// Minkowski with the ideal-gas EOS. It holds in the whole fluid domain while its outermost
/// waves are inside it and the ends are held; with open ends (`boundary_supports = 0`) each
/// end's state drains into vacuum, and the region excludes what that rarefaction has reached
/// (its head moves inwards at the end state's characteristic speed), its bounds open.
pub(super) fn exact(scene: &Scene) -> Result<Exact, String> {
    use grsph_exact::riemann;
    use grsph_io::scene::{EosSpec, SpacetimeSpec};
    let ParticlesSpec::Riemann {
        interface,
        left,
        right,
        boundary_supports,
        ..
    } = &scene.particles
    else {
        return Err(not_this(scene, "Riemann").to_string());
    };
    if !matches!(scene.spacetime, SpacetimeSpec::Minkowski) {
        return Err("the exact Riemann solution is for Minkowski spacetime only".into());
    }
    let EosSpec::IdealGas { gamma } = scene.eos else {
        return Err("the exact Riemann solution is for the ideal-gas EOS only".into());
    };
    if left.v[2] != 0.0 || right.v[2] != 0.0 {
        return Err(format!(
            "the exact Riemann solution takes its tangential velocity along y only (v_z = {} \
             left, {} right)",
            left.v[2], right.v[2]
        ));
    }
    let st = |f: &FluidState| riemann::State {
        n: f.n,
        p: f.p,
        v: f.v[0],
        vt: f.v[1],
    };
    let (l, r) = (st(left), st(right));
    let sol = riemann::solve(gamma, l, r).map_err(|e| format!("the Riemann solver: {e}"))?;
    let (t0, x0) = (scene.start_time(), *interface);
    let sample = move |t: f64, x: &[f64; 3]| {
        let dt = t - t0;
        let s = if dt > 0.0 {
            sol.sample((x[0] - x0) / dt)
        } else if x[0] < x0 {
            l
        } else {
            r
        };
        ExactState {
            n: s.n,
            v: [s.v, s.vt, 0.0],
            p: s.p,
        }
    };
    // The waves' extreme speeds: a rarefaction's head, or a shock.
    let outer = |w: riemann::Wave| match w {
        riemann::Wave::Rarefaction { head, .. } => head,
        riemann::Wave::Shock { speed } => speed,
    };
    let (s_min, s_max) = (outer(sol.left_wave), outer(sol.right_wave));
    let held = *boundary_supports > 0.0;
    // Each end state's characteristic speeds along x, c_s^2 from the EOS at u = P/((Gamma-1) n).
    let cs2 = |f: &FluidState| {
        use grsph_sph_gr::Eos;
        grsph_sph_gr::IdealGas { gamma }.sound_speed2(f.n, f.p / ((gamma - 1.0) * f.n))
    };
    let (lam_left_end, lam_right_end) = (
        super::flat_char_speeds(cs2(left), &left.v, 0).1,
        super::flat_char_speeds(cs2(right), &right.v, 0).0,
    );
    let d = scene.dimension;
    let dom = scene.domain.clone();
    let region = move |t: f64| {
        let dt = (t - t0).max(0.0);
        let (lo, hi) = (dom.lo[0], dom.hi[0]);
        if x0 + s_min * dt < lo || x0 + s_max * dt > hi {
            return Err(format!(
                "by t = {t} the Riemann waves have reached the tube's ends ({lo}, {hi}): the \
                 exact solution of the infinite tube no longer applies"
            ));
        }
        let mut bounds = [[f64::NEG_INFINITY, f64::INFINITY]; 3];
        bounds[0] = if held {
            [lo, hi]
        } else {
            [
                lo + lam_left_end.max(0.0) * dt,
                hi + lam_right_end.min(0.0) * dt,
            ]
        };
        for (k, side) in bounds.iter_mut().enumerate().take(d).skip(1) {
            *side = [dom.lo[k], dom.hi[k]];
        }
        if !(bounds[0][0] < bounds[0][1]) {
            return Err(format!(
                "by t = {t} the rarefactions from the tube's open ends have crossed it"
            ));
        }
        // Open ends are open bounds; the transverse axes are periodic.
        let mut open = [[false; 2]; 3];
        open[0] = [!held, !held];
        Ok(Region::Box { bounds, open })
    };
    Ok(Exact::new(
        format!(
            "the special-relativistic Riemann problem (Martí & Müller 1994; Pons, Martí & \
             Müller 2000): p* = {:.6}, v* = {:.6}, x0 = {x0}",
            sol.p_star, sol.v_star
        ),
        sample,
        region,
    ))
}
