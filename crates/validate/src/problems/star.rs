//! An isolated polytrope (issue 16): the relaxed star against Lane-Emden, and its central
//! density and radius held over ten dynamical times.

use super::*;

/// Particles of the validation's star.
const COUNT: usize = 20_000;

pub(super) fn star_isolated(ctx: &Ctx) -> Result<Section, String> {
    let text = grsph::scenes::builtin("star").ok_or("no built-in star scene")?;
    let mut scene = Scene::from_toml(text, "star.toml")
        .map_err(|e| e.to_string())?
        .into_scene();
    let ParticlesSpec::Star { count, .. } = &mut scene.particles else {
        return Err("the built-in star scene is not a star".into());
    };
    *count = COUNT;
    let spec = grsph::star::StarSpec::of(&scene)
        .ok_or("not a star")?
        .map_err(|e| e.to_string())?;
    let t_dyn = spec.star.dynamical_time();
    let out = run_scene(&ctx.runs, "star_isolated", &scene)?;
    let snaps = all_snapshots(&out)?;
    let m: Vec<(f64, grsph::star::ProfileMatch)> = snaps
        .iter()
        .map(|s| {
            (
                s.time,
                grsph::star::profile_match(&spec.star, &s.x, &s.nu, &s.n),
            )
        })
        .collect();
    let first = m.first().ok_or("no snapshot")?.1;
    let mut sec = Section {
        title:
            "Isolated polytrope n = 1.5 with self-gravity: relaxed profile and ten dynamical times"
                .into(),
        wall: out.wall,
        ..Section::default()
    };
    let _ = writeln!(
        sec.body,
        "`scenes/star.toml` at {} particles: a 1 M_sun, 1 R_sun polytrope of index 1.5 (Gamma = \
         5/3 gas) in code units of 1e6 M_sun (M = 1e-6, R = {:.4}, dynamical time sqrt(R^3 / M) \
         = {t_dyn:.1}), on a stretched fcc lattice relaxed for 5 dynamical times at set-up, then \
         evolved on Minkowski with self-gravity (theta 0.5), M6, the leapfrog, viscosity with the \
         switch and no conductivity, for 10 dynamical times: {} steps, {:.0} s wall, {:.0} s CPU. \
         Central density: the mean rest density of the innermost 1% of the particles over the \
         Lane-Emden density at their radii; r_90: the radius enclosing 90% of the mass; both \
         about the centre of mass.\n\n| t / t_dyn | central / Lane-Emden | r_90 / Lane-Emden | rms (n - rho_LE) / rho_c inside 0.8 R |\n|---|---|---|---|",
        out.summary.particles,
        spec.star.radius(),
        out.summary.steps,
        out.wall,
        out.cpu
    );
    for (t, p) in &m {
        let _ = writeln!(
            sec.body,
            "| {:.1} | {:.4} | {:.4} | {:.2e} |",
            t / t_dyn,
            p.central,
            p.r90,
            p.rms
        );
    }
    let drift = |f: &dyn Fn(&grsph::star::ProfileMatch) -> f64| {
        m.iter()
            .map(|(_, p)| (f(p) / f(&first) - 1.0).abs())
            .fold(0.0, f64::max)
    };
    sec.checks.push(Check::new(
        "largest change of the central density over 10 dynamical times",
        drift(&|p| p.central),
        Cmp::AtMost,
        0.01,
        "issue 16: a relaxed star in equilibrium stays within 1% of its central density",
    ));
    sec.checks.push(Check::new(
        "largest change of r_90 over 10 dynamical times",
        drift(&|p| p.r90),
        Cmp::AtMost,
        0.01,
        "issue 16: and of its radius (r_90: the outermost particles' radius is one particle's \
         noise)",
    ));
    sec.checks.push(Check::new(
        "relaxed central density over Lane-Emden's",
        first.central,
        Cmp::AtLeast,
        0.98,
        "the kernel smooths the central peak by O((h / R)^2), h / R = 0.03 at the centre: a \
         few per cent at most",
    ));
    Ok(sec)
}
