//! Michel (1972) accretion onto a Schwarzschild black hole.

use super::*;

fn michel_scene(count: usize, t_end: f64) -> Scene {
    let particles = ParticlesSpec::Michel {
        sonic_radius: 8.0,
        sonic_density: 1.0,
        accretion_radius: 2.1,
        inner_boundary_radius: None,
        boundary_radius: 21.0,
        outer_radius: 27.0,
        count,
    };
    let spacetime = SpacetimeSpec::KerrSchild {
        mass: 1.0,
        spin: 0.0,
    };
    let eos = EosSpec::IdealGas { gamma: GAMMA };
    let mut s = base_scene(
        &format!("michel_{count}"),
        3,
        t_end,
        spacetime,
        eos,
        particles,
    );
    // A smooth, shock-free inflow: no shock dissipation is called for (the switch would see
    // the converging flow as compression and heat it).
    s.effects.viscosity = false;
    s.effects.conductivity = false;
    s.effects.switch = false;
    s.output.every = t_end;
    s
}

pub(super) fn michel(ctx: &Ctx) -> Result<Section, String> {
    use grsph_metric::Metric as _;
    let sol = grsph_exact::michel::Michel::new(1.0, GAMMA, 8.0, 1.0).map_err(|e| e.to_string())?;
    let t_end = 20.0;
    let counts: &[usize] = &[10_000, 20_000, 40_000];
    let mut sec = Section {
        title: "Michel accretion onto a Schwarzschild black hole (3D, Kerr-Schild)".into(),
        ..Section::default()
    };
    let _ = writeln!(
        sec.body,
        "Michel's (1972) transonic inflow with sonic radius r_c = 8M, Gamma = 5/3 and n = 1 at \
         r_c (grsph-exact::michel: K = {:.6}, u^r(r_c) = {:.6}), on Kerr-Schild coordinates with \
         a = 0 (horizon-penetrating). Equal-baryon-number particles on spherical shells one \
         local spacing apart; particles inside r = 2.1M are accreted (removed), those beyond \
         r = 21M are held on the exact solution, and a new shell is injected at 27M whenever the \
         outermost one has moved in by a spacing. No dissipation (a smooth flow). The run starts \
         on the exact solution and goes to t = {t_end}M (the supersonic region is flushed \
         several times, about one sound-crossing of the subsonic region); L1 are relative, \
         sum V |q - q_exact| / sum V |q_exact|, over 3M <= r <= 20M.\n\n\
         | particles (start) | particles (end) | steps | L1(n)/n | L1(u^r)/u^r | wall (s) |\n|---|---|---|---|---|---|",
        sol.k, -sol.u_c
    );
    let mut e_n = Vec::new();
    let mut e_u = Vec::new();
    let mut res = Vec::new();
    let mut last_out = None;
    for &count in counts {
        let out = run_scene(
            &ctx.runs,
            &format!("michel_{count}"),
            &michel_scene(count, t_end),
        )?;
        let s = &out.last;
        let first = Snapshot::read(out.summary.snapshots.first().ok_or("no snapshot")?)
            .map_err(|e| e.to_string())?;
        let metric = grsph_metric::KerrSchild::new(1.0, 0.0).map_err(|e| e.to_string())?;
        let rad = |a: usize| metric.radial_coordinate(&s.x[a]);
        let u_r = |a: usize| {
            let r = rad(a);
            s.theta[a] * (0..3).map(|k| s.v[a][k] * s.x[a][k]).sum::<f64>() / r
        };
        let keep = |a: usize| (3.0..=20.0).contains(&rad(a));
        let vol = volumes(s);
        let (mut num_n, mut den_n, mut num_u, mut den_u) = (0.0, 0.0, 0.0, 0.0);
        for a in (0..s.len()).filter(|&a| keep(a)) {
            let ex = sol.at(rad(a));
            num_n += vol[a] * (s.n[a] - ex.n).abs();
            den_n += vol[a] * ex.n;
            num_u += vol[a] * (u_r(a) - ex.u_r).abs();
            den_u += vol[a] * ex.u_r.abs();
        }
        let (ln, lu) = (num_n / den_n, num_u / den_u);
        let _ = writeln!(
            sec.body,
            "| {} | {} | {} | {ln:.4} | {lu:.4} | {:.1} |",
            first.len(),
            s.len(),
            out.summary.steps,
            out.wall
        );
        e_n.push(ln);
        e_u.push(lu);
        res.push((first.len() as f64).cbrt());
        last_out = Some(out);
    }
    let (on, ou) = (order(&res, &e_n), order(&res, &e_u));
    let _ = writeln!(
        sec.body,
        "\nOrders per linear resolution: n {on:.2}, u^r {ou:.2}.\n"
    );
    sec.checks.push(Check::new(
        "order of L1(n)",
        on,
        Cmp::AtLeast,
        1.0,
        "a smooth flow: SPH's kernel error is O(h^2) on ordered particles, reduced towards O(h) by the shell-to-shell disorder; 1 is the floor",
    ));
    sec.checks.push(Check::new(
        "order of L1(u^r)",
        ou,
        Cmp::AtLeast,
        1.0,
        "as for n",
    ));
    sec.checks.push(Check::new(
        &format!("L1(n)/n at {} particles", counts[counts.len() - 1]),
        *e_n.last().ok_or("no runs")?,
        Cmp::AtMost,
        0.05,
        "the settled flow must stay on the steady solution: 5% is about the density error of the kernel sum at the resolution of 3M (h/r ~ 0.15) and far below the O(1) departure of a flow that has not settled or lost its boundaries",
    ));
    // Profile plot of the finest run.
    let out = last_out.ok_or("no runs")?;
    let s = &out.last;
    let metric = grsph_metric::KerrSchild::new(1.0, 0.0).map_err(|e| e.to_string())?;
    let line: Vec<(f64, grsph_exact::michel::MichelState)> = (0..=400)
        .map(|k| {
            let r = 2.1 + (27.0 - 2.1) * f64::from(k) / 400.0;
            (r, sol.at(r))
        })
        .collect();
    let pts: Vec<(f64, f64, f64)> = (0..s.len())
        .step_by((s.len() / 5000).max(1))
        .map(|a| {
            let r = metric.radial_coordinate(&s.x[a]);
            let ur = s.theta[a] * (0..3).map(|k| s.v[a][k] * s.x[a][k]).sum::<f64>() / r;
            (r, s.n[a], ur)
        })
        .collect();
    let file = "michel.png".to_owned();
    figure(
        &ctx.plots.join(&file),
        &[
            Panel {
                title: format!("Michel: n at t = {t_end} ({} particles)", s.len()),
                x_label: "r / M".into(),
                y_label: "n".into(),
                log_y: true,
                log_x: false,
                series: vec![
                    Series {
                        label: "exact".into(),
                        points: line.iter().map(|(r, e)| (*r, e.n)).collect(),
                        style: Style::Line,
                    },
                    Series {
                        label: "grsph".into(),
                        points: pts.iter().map(|p| (p.0, p.1)).collect(),
                        style: Style::Dots,
                    },
                ],
            },
            Panel {
                title: "Michel: u^r".into(),
                x_label: "r / M".into(),
                y_label: "u^r".into(),
                log_y: false,
                log_x: false,
                series: vec![
                    Series {
                        label: "exact".into(),
                        points: line.iter().map(|(r, e)| (*r, e.u_r)).collect(),
                        style: Style::Line,
                    },
                    Series {
                        label: "grsph".into(),
                        points: pts.iter().map(|p| (p.0, p.2)).collect(),
                        style: Style::Dots,
                    },
                ],
            },
        ],
    )?;
    sec.plots.push(file);
    Ok(sec)
}
