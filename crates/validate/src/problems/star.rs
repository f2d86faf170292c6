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

/// One tidal-disruption run of the validation: label, particles, spin, beta, sense.
type TdeCase = (&'static str, usize, f64, f64, Sense);

/// The runs: beta = 1 at two resolutions on a = 0.9 and at the coarser on Schwarzschild, and
/// beta = 5 prograde and retrograde on a = 0.9.
const TDE_CASES: [TdeCase; 5] = [
    ("beta 1, a = 0.9", 2_000, 0.9, 1.0, Sense::Prograde),
    ("beta 1, a = 0.9", 10_000, 0.9, 1.0, Sense::Prograde),
    ("beta 1, a = 0", 2_000, 0.0, 1.0, Sense::Prograde),
    ("beta 5, a = 0.9 prograde", 2_000, 0.9, 5.0, Sense::Prograde),
    (
        "beta 5, a = 0.9 retrograde",
        2_000,
        0.9,
        5.0,
        Sense::Retrograde,
    ),
];

pub(super) fn tde(ctx: &Ctx) -> Result<Section, String> {
    let text = grsph::scenes::builtin("tde").ok_or("no built-in tde scene")?;
    let base = Scene::from_toml(text, "tde.toml")
        .map_err(|e| e.to_string())?
        .into_scene();
    let mut sec = Section {
        title: "Tidal disruption of a polytrope by a 1e6 M_sun black hole: debris energies and \
                fallback rate"
            .into(),
        ..Section::default()
    };
    let _ = writeln!(
        sec.body,
        "`scenes/tde.toml` (1 M_sun, 1 R_sun, n = 1.5, Gamma = 5/3; hole 1e6 M_sun; parabolic \
         equatorial orbit from 3 r_t, r_t = 47.1 M; M6, SSP-RK3 at the relative Courant step, \
         self-gravity at theta 0.5, viscosity with the switch at the relative signal speed, \
         the entropy form of the thermal variable) to t = 1450 M, about one stellar dynamical \
         time after the beta = 1 pericentre (t_p = 1116 M on a = 0.9). The debris's specific \
         orbital energy is -u_t - 1 of each particle at the end; Delta E = M R_* / r_t^2 = \
         2.12e-4; spread = sqrt(3) sigma_E / Delta E (1 for a flat dM/dE over +-Delta E); the \
         fallback rate follows from dM/dE in bins of 0.1 Delta E by Kepler's third law \
         (src/tde.rs), its peak is the largest bin's (so peak times are quantised by the \
         bins), the late slope a least-squares fit beyond three peak times. Energy drift: the \
         change of energy + gravitational_energy over the run in units of M Delta E. Wall and \
         CPU time on 2 threads.\n\n| run | particles | steps | bound fraction | spread | \
         peak (M_sun/yr) | peak (days after t_p) | late slope | energy drift / M Delta E | \
         wall (s) | CPU (s) |\n|---|---|---|---|---|---|---|---|---|---|---|"
    );
    let mut results = Vec::new();
    for (k, &(label, count, spin, beta, sense)) in TDE_CASES.iter().enumerate() {
        let mut scene = base.clone();
        let SpacetimeSpec::KerrSchild { mass, spin: s } = &mut scene.spacetime else {
            return Err("the built-in tde scene is not on Kerr-Schild".into());
        };
        *s = spin;
        let mass = *mass;
        let ParticlesSpec::Star {
            count: c,
            orbit: Some(o),
            ..
        } = &mut scene.particles
        else {
            return Err("the built-in tde scene is not a star on an orbit".into());
        };
        *c = count;
        o.beta = beta;
        o.sense = sense;
        let name = format!("tde_{k}");
        let out = run_scene(&ctx.runs, &name, &scene)?;
        sec.wall += out.wall;
        let spec = grsph::star::StarSpec::of(&scene)
            .ok_or("not a star")?
            .map_err(|e| e.to_string())?;
        let orbit = spec.orbit.ok_or("no orbit")?;
        let place =
            grsph::star::Placement::new(&spec, &orbit, mass, spin).map_err(|e| e.to_string())?;
        let metric = grsph_metric::KerrSchild::new(mass, spin).map_err(|e| e.to_string())?;
        let s = &out.last;
        let d = grsph::tde::Debris::of(
            &metric,
            s.time,
            &s.x,
            &s.v,
            &s.nu,
            mass,
            spec.star.radius(),
            place.tidal_radius,
        );
        let days = grsph::star::SECONDS_PER_SOLAR_MASS * spec.mass_unit / 86_400.0;
        let per_year = 365.25 / days * spec.mass_unit;
        let ((tp, rp), slope) = d.peak.unwrap_or(((f64::NAN, f64::NAN), f64::NAN));
        let drift = energy_drift(&ctx.runs.join(&name).join("diagnostics.csv"))?
            / (spec.star.mass() * d.delta_e);
        let _ = writeln!(
            sec.body,
            "| {label} | {} | {} | {:.4} | {:.4} | {:.3} | {:.1} | {slope:.3} | {drift:.1e} | \
             {:.0} | {:.0} |",
            out.summary.particles,
            out.summary.steps,
            d.bound_fraction(),
            d.spread,
            rp * per_year,
            tp * days,
            out.wall,
            out.cpu
        );
        results.push((d.spread, rp * per_year, slope));
    }
    let (fine, coarse, schw) = (results[1], results[0], results[2]);
    let _ = writeln!(
        sec.body,
        "\nBetween 2,000 and 10,000 particles (a = 0.9, beta = 1) the spread changes by {:+.1}%, \
         the peak rate by {:+.1}%, the slope by {:+.3}. Spin: at 2,000 particles the a = 0.9 \
         run's spread is {:+.2}% and its peak rate {:+.1}% off the Schwarzschild run's \
         (pericentre 47 M: relativistic corrections of order M / r_p = 2%). Not done yet: the \
         issue's finer resolution of 1e5 particles, and the comparison of peak time and rate \
         with Guillochon & Ramirez-Ruiz (2013), whose fitting formulae are not checked here.",
        100.0 * (fine.0 / coarse.0 - 1.0),
        100.0 * (fine.1 / coarse.1 - 1.0),
        fine.2 - coarse.2,
        100.0 * (coarse.0 / schw.0 - 1.0),
        100.0 * (coarse.1 / schw.1 - 1.0),
    );
    sec.checks.push(Check::new(
        "abs(spread - 1) at 10,000 particles, beta 1, a = 0.9",
        (fine.0 - 1.0).abs(),
        Cmp::AtMost,
        0.2,
        "issue 16: the energy spread against the frozen-in estimate Delta E within 20%",
    ));
    sec.checks.push(Check::new(
        "abs(late slope + 5/3) at 10,000 particles, beta 1, a = 0.9",
        (fine.2 + 5.0 / 3.0).abs(),
        Cmp::AtMost,
        0.1,
        "issue 16: a flat dM/dE near E = 0 gives t^(-5/3) (Rees 1988; Phinney 1989)",
    ));
    Ok(sec)
}

/// The change of energy + gravitational_energy between the first and last rows of a run's
/// diagnostics.csv.
fn energy_drift(path: &std::path::Path) -> Result<f64, String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let mut lines = text.lines().filter(|l| !l.starts_with('#'));
    let header: Vec<&str> = lines
        .next()
        .ok_or("empty diagnostics")?
        .split(',')
        .collect();
    let col = |name: &str| {
        header
            .iter()
            .position(|c| *c == name)
            .ok_or(format!("no column {name}"))
    };
    let (e, g) = (col("energy")?, col("gravitational_energy")?);
    let total = |l: &str| -> Result<f64, String> {
        let f: Vec<&str> = l.split(',').collect();
        let num = |i: usize| {
            f.get(i)
                .and_then(|v| v.parse::<f64>().ok())
                .ok_or("bad row")
        };
        Ok(num(e)? + num(g)?)
    };
    let rows: Vec<&str> = lines.collect();
    let (first, last) = (
        rows.first().ok_or("no rows")?,
        rows.last().ok_or("no rows")?,
    );
    Ok(total(last)? - total(first)?)
}
