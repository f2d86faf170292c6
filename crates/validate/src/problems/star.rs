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

/// One tidal-disruption run of the validation: label, particles, spin, beta, sense,
/// inclination (degrees out of the equatorial plane), integrator.
type TdeCase = (&'static str, usize, f64, f64, Sense, f64, IntegratorKind);

/// The runs (each its folder `tde_<index>`): beta = 1 on a = 0.9 at 2,000 particles with the
/// scene's SSP-RK3 and at 2,000, 10,000 and 100,000 with the one-evaluation leapfrog (the
/// resolution study: 2.2 times cheaper per step than SSP-RK3); beta = 1 on Schwarzschild;
/// beta = 5 on a = 0.9 prograde, retrograde and 60 degrees out of the equatorial plane.
// One row per run, as a table.
#[rustfmt::skip]
const TDE_CASES: [TdeCase; 8] = [
    ("beta 1, a = 0.9", 2_000, 0.9, 1.0, Sense::Prograde, 0.0, IntegratorKind::SspRk3),
    ("beta 1, a = 0", 2_000, 0.0, 1.0, Sense::Prograde, 0.0, IntegratorKind::SspRk3),
    ("beta 5, a = 0.9 prograde", 2_000, 0.9, 5.0, Sense::Prograde, 0.0, IntegratorKind::SspRk3),
    ("beta 5, a = 0.9 retrograde", 2_000, 0.9, 5.0, Sense::Retrograde, 0.0, IntegratorKind::SspRk3),
    ("beta 1, a = 0.9", 2_000, 0.9, 1.0, Sense::Prograde, 0.0, IntegratorKind::Leapfrog),
    ("beta 1, a = 0.9", 10_000, 0.9, 1.0, Sense::Prograde, 0.0, IntegratorKind::Leapfrog),
    ("beta 5, a = 0.9, inclined 60 degrees", 2_000, 0.9, 5.0, Sense::Prograde, 60.0, IntegratorKind::SspRk3),
    ("beta 1, a = 0.9", 100_000, 0.9, 1.0, Sense::Prograde, 0.0, IntegratorKind::Leapfrog),
];

/// Guillochon & Ramirez-Ruiz (2013), beta = 1, Gamma = 5/3 (1 M_sun, 1 R_sun, 1e6 M_sun, a
/// Newtonian grid code): the peak of the fallback rate their dM/dE implies, computed here
/// the same way as ours (the same Delta E, bins edged at multiples of the width from
/// -3 Delta E, bin centres, Kepler's third law), from their dM/dE as distributed with
/// MOSFiT (Guillochon et al. 2018; `models/tde/data/5-3/1.000.dat`, converted there from
/// their published dM/dt): (bins per Delta E, peak rate in M_sun/yr, peak time in days after
/// pericentre). On their own grid (spacing 0.005 Delta E at the peak): 1.329 M_sun/yr at
/// 58.9 days; bound mass 0.502 M_sun; beyond three peak times on 0.1 Delta E bins the slope
/// is -1.51.
const GRR13: [(f64, f64, f64); 2] = [(10.0, 1.279, 63.0), (40.0, 1.329, 58.6)];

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
         orbit from 3 r_t, r_t = 47.1 M; M6, SSP-RK3 or the one-evaluation leapfrog at the \
         relative Courant step, self-gravity at theta 0.5, viscosity with the switch at the \
         relative signal speed, the entropy form of the thermal variable) to t = 1450 M, about \
         one stellar dynamical time after the beta = 1 pericentre (t_p = 1116 M on a = 0.9). \
         The debris's specific orbital energy is -u_t - 1 of each particle at the end; \
         Delta E = M R_* / r_t^2 = 2.12e-4; spread = sqrt(3) sigma_E / Delta E (1 for a flat \
         dM/dE over +-Delta E); the fallback rate follows from dM/dE binned in energy by \
         Kepler's third law (src/tde.rs), its peak is the largest bin's (so peak times are \
         quantised by the bins: on 0.1 Delta E bins the times of the bins about the peak are 52, 63 \
         and 78 days), the late slope a least-squares fit beyond three peak times on 0.1 Delta E bins. \
         Energy drift: the change of energy + gravitational_energy over the run in units of \
         M Delta E. Wall and CPU time on 2 threads.\n\n| run | integrator | particles | steps | \
         bound fraction | spread | peak, 0.1 Delta E bins (M_sun/yr at days after t_p) | \
         peak, 0.025 Delta E bins | late slope | energy drift / M Delta E | wall (s) | CPU (s) \
         |\n|---|---|---|---|---|---|---|---|---|---|---|---|"
    );
    // (spread, peak rate and time on each binning, slope) per case.
    let mut results = Vec::new();
    let mut notes = Vec::new();
    for (k, &(label, count, spin, beta, sense, inclination, integrator)) in
        TDE_CASES.iter().enumerate()
    {
        let mut scene = base.clone();
        let SpacetimeSpec::KerrSchild { mass, spin: s } = &mut scene.spacetime else {
            return Err("the built-in tde scene is not on Kerr-Schild".into());
        };
        *s = spin;
        let mass = *mass;
        let ParticlesSpec::Star {
            count: n,
            orbit: Some(o),
            ..
        } = &mut scene.particles
        else {
            return Err("the built-in tde scene is not a star on an orbit".into());
        };
        *n = count;
        o.beta = beta;
        o.sense = sense;
        o.inclination = inclination;
        scene.integrator.kind = integrator;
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
        let days = grsph::star::SECONDS_PER_SOLAR_MASS * spec.mass_unit / 86_400.0;
        let per_year = 365.25 / days * spec.mass_unit;
        let debris = |bins: f64| {
            grsph::tde::Debris::binned(
                &metric,
                s.time,
                &s.x,
                &s.v,
                &s.nu,
                mass,
                spec.star.radius(),
                place.tidal_radius,
                bins,
            )
        };
        let (d, fine) = (debris(GRR13[0].0), debris(GRR13[1].0));
        let peak = |d: &grsph::tde::Debris| {
            d.peak
                .map_or((f64::NAN, f64::NAN, f64::NAN), |((tp, rp), slope)| {
                    (rp * per_year, tp * days, slope)
                })
        };
        let (coarse_peak, fine_peak) = (peak(&d), peak(&fine));
        let drift = energy_drift(&ctx.runs.join(&name).join("diagnostics.csv"))?
            / (spec.star.mass() * d.delta_e);
        let integrator = match integrator {
            IntegratorKind::Leapfrog => "leapfrog",
            IntegratorKind::SspRk3 => "SSP-RK3",
            IntegratorKind::SspRk2 => "SSP-RK2",
        };
        let _ = writeln!(
            sec.body,
            "| {} | {integrator} | {} | {} | {:.4} | {:.4} | {:.3} at {:.1} | {:.3} at {:.1} | \
             {:.3} | {drift:.1e} | {:.0} | {:.0} |",
            label,
            out.summary.particles,
            out.summary.steps,
            d.bound_fraction(),
            d.spread,
            coarse_peak.0,
            coarse_peak.1,
            fine_peak.0,
            fine_peak.1,
            coarse_peak.2,
            out.wall,
            out.cpu
        );
        results.push((d.spread, coarse_peak, fine_peak));
        if inclination > 0.0 {
            // The orbital plane's orientation, from the coordinate vector x x S (per baryon):
            // at the start the centre of mass's (x0 x u_i), at the end the debris's sum.
            let cross = |x: &[f64; 3], u: &[f64; 3]| {
                [
                    x[1] * u[2] - x[2] * u[1],
                    x[2] * u[0] - x[0] * u[2],
                    x[0] * u[1] - x[1] * u[0],
                ]
            };
            let orient = |l: [f64; 3]| {
                let norm = l.iter().map(|v| v * v).sum::<f64>().sqrt();
                (
                    (l[2] / norm).acos().to_degrees(),
                    l[0].atan2(-l[1]).to_degrees(),
                )
            };
            let l0 = cross(&place.x, &place.u_dn);
            let mut l1 = [0.0; 3];
            for a in 0..s.len() {
                let l = cross(&s.x[a], &s.s[a]);
                for (t, v) in l1.iter_mut().zip(l) {
                    *t += s.nu[a] * v;
                }
            }
            let ((i0, n0), (i1, n1)) = (orient(l0), orient(l1));
            notes.push(format!(
                "{}: the orbital plane (the direction of x x S) at the start is inclined {i0:.2} \
                 degrees to the equatorial plane with its ascending node at {n0:.2} degrees; \
                 the debris's at the end {i1:.2} and {n1:.2} degrees: the node has moved by \
                 {:+.2} degrees (positive: in the sense of the hole's rotation), the \
                 inclination by {:+.2} degrees.",
                label,
                n1 - n0,
                i1 - i0
            ));
        }
    }
    for n in &notes {
        let _ = writeln!(sec.body, "\n{n}");
    }
    let (rk2k, schw) = (&results[0], &results[1]);
    let (lf2k, lf10k, lf100k) = (&results[4], &results[5], &results[7]);
    let _ = writeln!(
        sec.body,
        "\nResolution (leapfrog, a = 0.9, beta = 1): from 2,000 to 10,000 to 100,000 particles \
         the spread goes {:.4}, {:.4}, {:.4}; the peak on 0.025 Delta E bins {:.3}, {:.3}, \
         {:.3} M_sun/yr at {:.1}, {:.1}, {:.1} days. Integrator: SSP-RK3 against the leapfrog \
         at 2,000 particles, spread {:+.2}%, peak rate (0.025 Delta E bins) {:+.1}%. Spin: at 2,000 particles the a = 0.9 run's spread is {:+.2}% and \
         its peak rate (0.1 Delta E bins) {:+.1}% off the Schwarzschild run's (pericentre \
         47 M: relativistic corrections of order M / r_p = 2%).\n\nAgainst Guillochon & \
         Ramirez-Ruiz (2013), beta = 1, Gamma = 5/3, computed from their dM/dE the same way \
         (same Delta E, bins and Kepler conversion): on 0.1 Delta E bins {:.3} M_sun/yr at \
         {:.1} days, on 0.025 Delta E bins {:.3} at {:.1} (on their own grid 1.329 at 58.9). \
         Their dM/dE is Newtonian (a grid code, the star's own gravity by a multigrid \
         solver) and taken at their run's end; ours is -u_t - 1 one dynamical time after \
         pericentre.",
        lf2k.0,
        lf10k.0,
        lf100k.0,
        lf2k.2.0,
        lf10k.2.0,
        lf100k.2.0,
        lf2k.2.1,
        lf10k.2.1,
        lf100k.2.1,
        100.0 * (rk2k.0 / lf2k.0 - 1.0),
        100.0 * (rk2k.2.0 / lf2k.2.0 - 1.0),
        100.0 * (rk2k.0 / schw.0 - 1.0),
        100.0 * (rk2k.1.0 / schw.1.0 - 1.0),
        GRR13[0].1,
        GRR13[0].2,
        GRR13[1].1,
        GRR13[1].2,
    );
    sec.checks.push(Check::new(
        "abs(spread - 1) at 100,000 particles, beta 1, a = 0.9",
        (lf100k.0 - 1.0).abs(),
        Cmp::AtMost,
        0.2,
        "issue 16: the energy spread against the frozen-in estimate Delta E within 20%",
    ));
    sec.checks.push(Check::new(
        "abs(late slope + 5/3) at 100,000 particles, beta 1, a = 0.9",
        (lf100k.1.2 + 5.0 / 3.0).abs(),
        Cmp::AtMost,
        0.1,
        "issue 16: a flat dM/dE near E = 0 gives t^(-5/3) (Rees 1988; Phinney 1989)",
    ));
    sec.checks.push(Check::new(
        "abs(peak rate / Guillochon & Ramirez-Ruiz's - 1), 0.025 Delta E bins, 100,000 particles",
        (lf100k.2.0 / GRR13[1].1 - 1.0).abs(),
        Cmp::AtMost,
        0.2,
        "the issue's 20% for the spread; relativistic corrections at r_p = 47 M are a few per \
         cent (the spin's effect measured here 2%)",
    ));
    sec.checks.push(Check::new(
        "abs(peak time / Guillochon & Ramirez-Ruiz's - 1), 0.025 Delta E bins, 100,000 particles",
        (lf100k.2.1 / GRR13[1].2 - 1.0).abs(),
        Cmp::AtMost,
        0.2,
        "as for the rate; neighbouring bins' times near the peak are 5% apart on 0.025 \
         Delta E bins",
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
