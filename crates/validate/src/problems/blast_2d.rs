//! A cylindrical relativistic blast wave in 2D: does the shock stay round?

use super::*;

/// Ambient pressure, blast pressure and blast radius (n = 1 everywhere, Gamma = 5/3).
const P_AMBIENT: f64 = 0.01;
const P_BLAST: f64 = 10.0;
const R_BLAST: f64 = 0.1;
const T_END: f64 = 0.3;
/// Angular bins of the shock-radius measurement.
const BINS: usize = 64;

fn blast_scene(per_length: usize, lattice: Lattice) -> Scene {
    let particles = ParticlesSpec::Blast {
        spacing: 1.0 / per_length as f64,
        lattice,
        ambient: FluidState {
            n: 1.0,
            p: P_AMBIENT,
            v: [0.0; 3],
        },
        p_blast: P_BLAST,
        radius: R_BLAST,
        center: [0.0; 3],
    };
    let eos = EosSpec::IdealGas { gamma: GAMMA };
    let name = format!("blast_2d_{}_{per_length}", lattice.name());
    let mut s = base_scene(&name, 2, T_END, SpacetimeSpec::Minkowski, eos, particles);
    s.description = format!(
        "cylindrical relativistic blast wave, {per_length} particles per unit length, {} lattice",
        lattice.name()
    );
    s.domain = DomainSpec {
        lo: vec![-0.5, -0.5],
        hi: vec![0.5, 0.5],
        periodic: vec![true, true],
    };
    s.kernel.kind = KernelKind::M6;
    s.output.every = T_END;
    s
}

/// The shock radius in each of `BINS` equal angular bins about the centre: the largest radius
/// at which n exceeds half-way from the ambient 1 to the bin's peak (the outer half-maximum
/// of the shell, which sits at the front), and the bin's peak density.
pub(super) fn shock_radii(s: &Snapshot) -> Vec<(f64, f64)> {
    let mut bins = vec![(0.0f64, 0.0f64); BINS];
    let mut peak = vec![0.0f64; BINS];
    let bin = |a: usize| {
        let th = s.x[a][1].atan2(s.x[a][0]);
        (((th + std::f64::consts::PI) / std::f64::consts::TAU * BINS as f64) as usize) % BINS
    };
    for a in 0..s.len() {
        peak[bin(a)] = peak[bin(a)].max(s.n[a]);
    }
    for a in 0..s.len() {
        let b = bin(a);
        if s.n[a] > 1.0 + 0.5 * (peak[b] - 1.0) {
            let r = s.x[a][0].hypot(s.x[a][1]);
            bins[b].0 = bins[b].0.max(r);
        }
        bins[b].1 = peak[b];
    }
    bins
}

struct BlastRun {
    per_length: usize,
    lattice: Lattice,
    particles: usize,
    mean: f64,
    spread: f64,
    rms: f64,
    peak_spread: f64,
    unphysical: f64,
    wall: f64,
}

pub(super) fn blast_2d(ctx: &Ctx) -> Result<Section, String> {
    let mut sec = Section {
        title: "Cylindrical relativistic blast wave, 2D: roundness".into(),
        ..Section::default()
    };
    let _ = writeln!(
        sec.body,
        "A disc of radius {R_BLAST} at P = {P_BLAST} in gas at P = {P_AMBIENT} (n = 1 everywhere, \
         Gamma = 5/3), in the periodic box [-0.5, 0.5]^2, M6 kernel, run to t = {T_END} (the \
         front moves at about 0.8c and stays inside the box). There is no closed-form solution \
         in 2D; the test is symmetry: the exact solution is a circle, and the lattice the \
         particles start on is what can break it. The shock radius is measured in {BINS} equal \
         angular bins as the outermost radius where n exceeds half-way from the ambient value to \
         the bin's peak; its spread (max - min) and rms over the bins, relative to the mean, are \
         the anisotropy. Glass starts at three resolutions, and a cubic lattice at the middle \
         one for contrast (a cubic lattice has preferred directions: its front develops \
         eight-fold corners along the lattice axes and diagonals).\n\n\
         | lattice | particles per length | particles | mean shock radius | spread / mean | spread / spacing | rms / mean | peak-n spread / mean | wall (s) |\n\
         |---|---|---|---|---|---|---|---|---|"
    );
    let mut runs = Vec::new();
    let mut last = Vec::new();
    for (per_length, lattice) in [
        (64, Lattice::Glass),
        (128, Lattice::Glass),
        (256, Lattice::Glass),
        (128, Lattice::Cubic),
    ] {
        let scene = blast_scene(per_length, lattice);
        let out = run_scene(
            &ctx.runs,
            &format!("blast_2d_{}_{per_length}", lattice.name()),
            &scene,
        )?;
        if (out.last.time - T_END).abs() > 1e-9 {
            return Err(format!("the blast run ended at t = {}", out.last.time));
        }
        let r = shock_radii(&out.last);
        let radii: Vec<f64> = r.iter().map(|b| b.0).collect();
        let peaks: Vec<f64> = r.iter().map(|b| b.1).collect();
        let mean = radii.iter().sum::<f64>() / BINS as f64;
        let (lo, hi) = radii.iter().fold((f64::INFINITY, 0.0f64), |(lo, hi), &x| {
            (lo.min(x), hi.max(x))
        });
        let rms =
            (radii.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / BINS as f64).sqrt() / mean;
        let pmean = peaks.iter().sum::<f64>() / BINS as f64;
        let (plo, phi) = peaks.iter().fold((f64::INFINITY, 0.0f64), |(lo, hi), &x| {
            (lo.min(x), hi.max(x))
        });
        let run = BlastRun {
            per_length,
            lattice,
            particles: out.last.len(),
            mean,
            spread: (hi - lo) / mean,
            rms,
            peak_spread: (phi - plo) / pmean,
            unphysical: physical(&out.last),
            wall: out.wall,
        };
        let _ = writeln!(
            sec.body,
            "| {} | {} | {} | {:.4} | {:.4} | {:.2} | {:.4} | {:.3} | {:.1} |",
            run.lattice.name(),
            run.per_length,
            run.particles,
            run.mean,
            run.spread,
            run.spread * run.mean * run.per_length as f64,
            run.rms,
            run.peak_spread,
            run.wall
        );
        last.push((lattice, per_length, r));
        runs.push(run);
    }
    let glass: Vec<&BlastRun> = runs
        .iter()
        .filter(|r| r.lattice == Lattice::Glass)
        .collect();
    let _ = writeln!(
        sec.body,
        "\nThe mean radius converges: {:.4}, {:.4}, {:.4} (successive differences {:.1e}, {:.1e}).",
        glass[0].mean,
        glass[1].mean,
        glass[2].mean,
        (glass[1].mean - glass[0].mean).abs(),
        (glass[2].mean - glass[1].mean).abs()
    );
    for g in &glass {
        sec.checks.push(Check::new(
            &format!(
                "shock-radius spread over {BINS} bins / spacing, glass, {} per length",
                g.per_length
            ),
            g.spread * g.mean * g.per_length as f64,
            Cmp::AtMost,
            1.0,
            "the front is located by particles, so its radius is known to about one particle \
             spacing in each bin: a spread within one spacing is the measurement's own \
             resolution, a larger one a real departure from the circle",
        ));
    }
    let fine = glass[2];
    sec.checks.push(Check::new(
        &format!(
            "shock-radius rms / mean, glass, {} per length",
            fine.per_length
        ),
        fine.rms,
        Cmp::AtMost,
        0.25 / (fine.mean * fine.per_length as f64),
        "a quarter spacing: the rms of a location error spread evenly over one spacing is \
         0.29 spacing, so an rms below a quarter spacing leaves no room for a systematic \
         lattice imprint",
    ));
    sec.checks.push(Check::new(
        "mean-radius convergence: |R(256) - R(128)| / |R(128) - R(64)|",
        (glass[2].mean - glass[1].mean).abs() / (glass[1].mean - glass[0].mean).abs(),
        Cmp::AtMost,
        0.71,
        "the front converges at least at order 0.5 in the spacing (first order is expected \
         at a shock; 2^-0.5 = 0.71)",
    ));
    sec.checks.push(Check::new(
        "unphysical particles (any run)",
        runs.iter().map(|r| r.unphysical).sum(),
        Cmp::AtMost,
        0.0,
        "every particle must keep n > 0, P >= 0 and a finite u",
    ));
    // The shock radius against angle for the finest glass run and the cubic run.
    let series: Vec<Series> = last
        .iter()
        .filter(|(l, p, _)| *p == 128 || (*l == Lattice::Glass && *p == 256))
        .map(|(l, p, r)| Series {
            label: format!("{}, {p} per length", l.name()),
            points: r
                .iter()
                .enumerate()
                .map(|(i, b)| ((i as f64 + 0.5) * 360.0 / BINS as f64 - 180.0, b.0))
                .collect(),
            style: Style::LineDots,
        })
        .collect();
    let file = "blast_2d.png".to_owned();
    figure(
        &ctx.plots.join(&file),
        &[Panel {
            title: format!("2D blast: shock radius against angle, t = {T_END}"),
            x_label: "angle (degrees)".into(),
            y_label: "shock radius".into(),
            log_y: false,
            log_x: false,
            series,
        }],
    )?;
    sec.plots.push(file);
    Ok(sec)
}
