//! Wall shocks: a cold flow stopped by a held wall, up to Lorentz factor 1e5.

use super::*;

struct WallRun {
    w: f64,
    per_side: usize,
    out: Output,
    plateau: f64,
    oscillation: f64,
    speed: f64,
    l1n: f64,
    unphysical: f64,
}

fn wall_scene(w: f64, per_side: usize) -> Scene {
    let v = (1.0 - 1.0 / (w * w)).sqrt();
    let stream = |v: f64| FluidState {
        n: 1.0,
        p: 1e-6,
        v: [v, 0.0, 0.0],
    };
    let particles = ParticlesSpec::Riemann {
        interface: 0.0,
        count_left: per_side,
        left: stream(v),
        right: stream(-v),
        lattice: RiemannLattice::Cubic,
        perturbation: 0.0,
        boundary_supports: 0.0,
    };
    let mut s = base_scene(
        &format!("wall_{w:e}_{per_side}"),
        1,
        0.5,
        SpacetimeSpec::Minkowski,
        EosSpec::IdealGas { gamma: GAMMA },
        particles,
    );
    s.domain = DomainSpec {
        lo: vec![-1.0],
        hi: vec![1.0],
        periodic: Vec::new(),
    };
    s.integrator.max_dt = 0.01;
    s.output.every = 0.5;
    s
}

fn wall_run(ctx: &Ctx, w: f64, per_side: usize) -> Result<WallRun, String> {
    let out = run_scene(
        &ctx.runs,
        &format!("wall_{w:e}_{per_side}"),
        &wall_scene(w, per_side),
    )?;
    let s = &out.last;
    let t = s.time;
    let ex = grsph_exact::wall::WallShock::standard(w).map_err(|e| e.to_string())?;
    // Shock position on each side: the first particle outward from x = 0 whose density is below
    // the mean of the two states.
    let mid = 0.5 * (ex.n1 + ex.n2);
    let mut order_idx: Vec<usize> = (0..s.len()).collect();
    order_idx.sort_by(|&a, &b| s.x[a][0].total_cmp(&s.x[b][0]));
    let right = order_idx
        .iter()
        .copied()
        .filter(|&a| s.x[a][0] > 0.0)
        .find(|&a| s.n[a] < mid);
    let left = order_idx
        .iter()
        .rev()
        .copied()
        .filter(|&a| s.x[a][0] < 0.0)
        .find(|&a| s.n[a] < mid);
    let (Some(r), Some(l)) = (right, left) else {
        return Err(format!("W = {w}: no shock found"));
    };
    let speed = 0.5 * (s.x[r][0] - s.x[l][0]) / t;
    // The plateau between the wall-heating layer and the shock.
    let xs = ex.shock_speed * t;
    let plat: Vec<f64> = (0..s.len())
        .filter(|&a| s.x[a][0].abs() > 0.25 * xs && s.x[a][0].abs() < 0.75 * xs)
        .map(|a| s.n[a] / ex.n2)
        .collect();
    let plateau = plat.iter().sum::<f64>() / plat.len().max(1) as f64;
    let (mn, mx) = plat
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| {
            (a.min(x), b.max(x))
        });
    // Inside |x| < 0.4 the streams are still present at t = 0.5 (their tails reach |x| = 0.5).
    let l1n = l1(s, &|a| s.x[a][0].abs() < 0.4, &|a| s.n[a], &|a| {
        ex.sample(s.x[a][0].abs(), t).n
    });
    Ok(WallRun {
        w,
        per_side,
        plateau,
        oscillation: 0.5 * (mx - mn),
        speed,
        l1n,
        unphysical: physical(s),
        out,
    })
}

pub(super) fn wall_shocks(ctx: &Ctx) -> Result<Section, String> {
    let ws: &[f64] = if ctx.quick {
        &[2.3, 1e3, 1e5]
    } else {
        &[2.3, 10.0, 100.0, 1e3, 1e4, 1e5]
    };
    let res = [150, 300, 600];
    let mut runs = Vec::new();
    for &w in ws {
        for &n in &res {
            runs.push(wall_run(ctx, w, n)?);
        }
    }
    let mut sec = Section {
        title: "Wall shocks, 1D, W = 2.3 to 1e5".into(),
        ..Section::default()
    };
    let _ = writeln!(
        sec.body,
        "Cold gas (n = 1, P = 1e-6) streams at Lorentz factor W onto the plane x = 0 from both \
         sides (the symmetry plane acts as the wall); t = 0.5, domain [-1, 1], M4, SSP-RK3 at \
         Courant 0.3, full dissipation. Exact: n2 = (Gamma W + 1)/(Gamma - 1), V_s = (Gamma - 1) W v \
         /(W + 1). The plateau is the mean n/n2 over 0.25 x_s < |x| < 0.75 x_s (outside the \
         wall-heating layer and the shock); the oscillation is half its peak-to-peak range there. \
         L1(n) over |x| < 0.4 (the streams' tails reach |x| = 0.5 at t = 0.5). Rosswog (2010, J. \
         Comput. Phys. 229, 8591) reached W = 5e4.\n"
    );
    let _ = writeln!(
        sec.body,
        "| W | particles/side | steps | plateau n/n2 | oscillation | V_s / exact | L1(n) | wall (s) |"
    );
    let _ = writeln!(sec.body, "|---|---|---|---|---|---|---|---|");
    for r in &runs {
        let ex = grsph_exact::wall::WallShock::standard(r.w).map_err(|e| e.to_string())?;
        let _ = writeln!(
            sec.body,
            "| {:e} | {} | {} | {:.4} | {:.2e} | {:.4} | {:.4} | {:.1} |",
            r.w,
            r.per_side,
            r.out.summary.steps,
            r.plateau,
            r.oscillation,
            r.speed / ex.shock_speed,
            r.l1n,
            r.out.wall
        );
    }
    for &w in ws {
        let set: Vec<&WallRun> = runs
            .iter()
            .filter(|r| r.w.to_bits() == w.to_bits())
            .collect();
        let fine = set.last().ok_or("no runs")?;
        let ex = grsph_exact::wall::WallShock::standard(w).map_err(|e| e.to_string())?;
        sec.checks.push(Check::new(
            &format!("W = {w:e}: |plateau n/n2 - 1|"),
            (fine.plateau - 1.0).abs(),
            Cmp::AtMost,
            0.02,
            "the scheme conserves baryon number, momentum and energy, so the plateau must satisfy the jump conditions; 2% allows the viscous start-up transient that SPH wall shocks carry",
        ));
        // The shock is located to within about two pre-shock particle spacings (1/per_side each).
        let pos_tol = 2.0 / fine.per_side as f64 / (ex.shock_speed * fine.out.last.time);
        sec.checks.push(Check::new(
            &format!("W = {w:e}: |V_s / exact - 1|"),
            (fine.speed / ex.shock_speed - 1.0).abs(),
            Cmp::AtMost,
            pos_tol,
            "the shock position is resolved to about two pre-shock particle spacings over the distance it travelled",
        ));
        sec.checks.push(Check::new(
            &format!("W = {w:e}: unphysical particles"),
            set.iter().map(|r| r.unphysical).sum(),
            Cmp::AtMost,
            0.0,
            "no NaN, non-positive density or negative pressure",
        ));
        let n: Vec<f64> = set.iter().map(|r| r.per_side as f64).collect();
        let e: Vec<f64> = set.iter().map(|r| r.l1n).collect();
        sec.checks.push(Check::new(
            &format!("W = {w:e}: order L1(n)"),
            order(&n, &e),
            Cmp::AtLeast,
            0.5,
            "a single shock converges at first order in L1; the wall-heating layer (a fixed number of particles) allows no better than about 1; 0.5 is the floor for a discontinuous solution",
        ));
    }
    // Plots: density and pressure profiles at 300 particles per side, normalised by the exact
    // post-shock values, against x / x_s.
    let mut dens = Vec::new();
    let mut pres = Vec::new();
    for r in runs.iter().filter(|r| r.per_side == 300) {
        let ex = grsph_exact::wall::WallShock::standard(r.w).map_err(|e| e.to_string())?;
        let s = &r.out.last;
        let xs = ex.shock_speed * s.time;
        let mut pts: Vec<(f64, f64, f64)> = (0..s.len())
            .filter(|&a| s.x[a][0] > 0.0 && s.x[a][0] < 2.0 * xs)
            .map(|a| (s.x[a][0] / xs, s.n[a] / ex.n2, s.p[a] / ex.p2))
            .collect();
        pts.sort_by(|a, b| a.0.total_cmp(&b.0));
        dens.push(Series {
            label: format!("W = {:e}", r.w),
            points: pts.iter().map(|p| (p.0, p.1)).collect(),
            style: Style::Line,
        });
        pres.push(Series {
            label: format!("W = {:e}", r.w),
            points: pts.iter().map(|p| (p.0, p.2)).collect(),
            style: Style::Line,
        });
    }
    let exact_step = Series {
        label: "exact".into(),
        points: vec![(0.0, 1.0), (1.0, 1.0), (1.0, 0.0), (2.0, 0.0)],
        style: Style::Line,
    };
    let mut d_series = vec![Series {
        label: exact_step.label.clone(),
        points: exact_step.points.clone(),
        style: Style::Line,
    }];
    d_series.extend(dens);
    let mut p_series = vec![exact_step];
    p_series.extend(pres);
    let file = "wall_shocks.png".to_owned();
    figure(
        &ctx.plots.join(&file),
        &[
            Panel {
                title: "wall shocks: n / n2 (300 particles per side)".into(),
                x_label: "x / x_shock".into(),
                y_label: "n / n2".into(),
                log_y: false,
                log_x: false,
                series: d_series,
            },
            Panel {
                title: "wall shocks: P / P2".into(),
                x_label: "x / x_shock".into(),
                y_label: "P / P2".into(),
                log_y: false,
                log_x: false,
                series: p_series,
            },
        ],
    )?;
    sec.plots.push(file);
    Ok(sec)
}
