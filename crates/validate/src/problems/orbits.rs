//! Dust on geodesics: circular and eccentric orbits on Schwarzschild and Kerr.

use super::*;

/// Areal (Boyer-Lindquist) radius and azimuth of a snapshot particle.
fn orbit_r_phi(metric: &str, s: &Snapshot, a: usize) -> (f64, f64) {
    use grsph_metric::Metric as _;
    let x = s.x[a];
    let phi = x[1].atan2(x[0]);
    let r = match metric {
        "schwarzschild" => {
            let ri = (x[0] * x[0] + x[1] * x[1] + x[2] * x[2]).sqrt();
            ri * (1.0 + 0.5 / ri).powi(2)
        }
        _ => grsph_metric::KerrBoyerLindquist::new(1.0, KERR_SPIN)
            .map(|m| m.radial_coordinate(&x))
            .unwrap_or(f64::NAN),
    };
    (r, phi)
}

pub(crate) const KERR_SPIN: f64 = 0.9;

/// Steps per radial period of the eccentric orbits.
const ECC_STEPS: [f64; 3] = [400.0, 800.0, 1600.0];

pub(crate) fn orbit_scene(
    metric: &str,
    radius: f64,
    sense: Sense,
    factor: f64,
    t_end: f64,
    dt: f64,
    every: f64,
) -> Scene {
    orbit_scene_with(
        metric,
        radius,
        sense,
        factor,
        t_end,
        dt,
        every,
        IntegratorKind::SspRk3,
    )
}

/// As [`orbit_scene`] with the scene integrator `integrator`.
pub(crate) fn orbit_scene_with(
    metric: &str,
    radius: f64,
    sense: Sense,
    factor: f64,
    t_end: f64,
    dt: f64,
    every: f64,
    integrator: IntegratorKind,
) -> Scene {
    let spacetime = if metric == "schwarzschild" {
        SpacetimeSpec::SchwarzschildIsotropic { mass: 1.0 }
    } else {
        SpacetimeSpec::KerrBoyerLindquist {
            mass: 1.0,
            spin: KERR_SPIN,
        }
    };
    let particles = ParticlesSpec::Geodesics {
        list: Vec::new(),
        orbits: vec![OrbitSpec {
            radius,
            sense,
            omega_factor: factor,
        }],
    };
    let mut s = base_scene("orbit", 3, t_end, spacetime, EosSpec::Dust, particles);
    s.integrator.kind = integrator;
    s.integrator.fixed_dt = Some(dt);
    s.output.every = every;
    s
}

/// Unwrapped azimuth and areal radius over all snapshots: (t, phi, r).
pub(crate) fn orbit_track(metric: &str, out: &Output) -> Result<Vec<(f64, f64, f64)>, String> {
    Ok(orbit_track_of(metric, &all_snapshots(out)?))
}

/// As [`orbit_track`], from the snapshots in order.
pub(crate) fn orbit_track_of(metric: &str, snaps: &[Snapshot]) -> Vec<(f64, f64, f64)> {
    let mut track: Vec<(f64, f64, f64)> = Vec::new();
    for s in snaps {
        let (r, phi) = orbit_r_phi(metric, s, 0);
        let phi = match track.last() {
            Some(&(_, prev, _)) => {
                let mut p = phi;
                while p - prev > std::f64::consts::PI {
                    p -= 2.0 * std::f64::consts::PI;
                }
                while p - prev < -std::f64::consts::PI {
                    p += 2.0 * std::f64::consts::PI;
                }
                p
            }
            None => phi,
        };
        track.push((s.time, phi, r));
    }
    track
}

pub(super) fn orbits(ctx: &Ctx) -> Result<Section, String> {
    use grsph_exact::orbits::{EquatorialOrbit, circular_omega, isco};
    let mut sec = Section {
        title: "Dust on geodesics: circular and eccentric orbits".into(),
        ..Section::default()
    };
    let _ = writeln!(
        sec.body,
        "Single test particles (dust: no neighbour search, no pair loop) on equatorial orbits, \
         SSP-RK3 with fixed steps of T/N (T the orbital or radial period). Schwarzschild in \
         isotropic coordinates, Kerr (a = 0.9) in Boyer-Lindquist Cartesian form. Circular orbits \
         run 100 orbits: radius drift max |r/r0 - 1| and phase error phi - Omega t at the end \
         (Omega from Bardeen, Press & Teukolsky 1972). Eccentric orbits start at apoastron r_a = \
         10 M and run 10 radial periods; the measured periastron advance per radial period is \
         phi(10 T_r)/10 - 2 pi, against the orbit integral (grsph-exact::orbits).\n"
    );
    let _ = writeln!(
        sec.body,
        "| orbit | N = T/dt | steps | max drift r/r0 - 1 | final phase error | wall (s) |"
    );
    let _ = writeln!(sec.body, "|---|---|---|---|---|---|");
    // SSP-RK3 is not symplectic: at 200 steps per orbit it drifts by ~1% in radius over 100
    // orbits (as it does on a Newtonian Kepler orbit), so the sweep starts at 400.
    let steps_per = [400.0, 800.0, 1600.0];
    let mut phase_plot = Vec::new();
    let mut radius_plot = Vec::new();
    // (label, spacetime, radius, sense, marginally stable: the ISCO's looser checks).
    let circular: Vec<(&str, &str, f64, Sense, bool)> = vec![
        (
            "Schwarzschild r = 10M",
            "schwarzschild",
            10.0,
            Sense::Prograde,
            false,
        ),
        (
            "Schwarzschild ISCO 6M",
            "schwarzschild",
            6.0,
            Sense::Prograde,
            true,
        ),
        (
            "Kerr prograde r = 10M",
            "kerr",
            10.0,
            Sense::Prograde,
            false,
        ),
        (
            "Kerr retrograde r = 10M",
            "kerr",
            10.0,
            Sense::Retrograde,
            false,
        ),
        (
            "Kerr prograde ISCO",
            "kerr",
            isco(1.0, KERR_SPIN),
            Sense::Prograde,
            true,
        ),
        (
            "Kerr retrograde ISCO",
            "kerr",
            isco(1.0, -KERR_SPIN),
            Sense::Retrograde,
            true,
        ),
    ];
    for (label, metric, r0, sense, marginal) in circular {
        let a = match (metric, sense) {
            ("schwarzschild", _) => 0.0,
            (_, Sense::Prograde) => KERR_SPIN,
            (_, Sense::Retrograde) => -KERR_SPIN,
        };
        let omega = circular_omega(1.0, a, r0);
        let period = 2.0 * std::f64::consts::PI / omega;
        let t_end = 100.0 * period;
        let mut errs = Vec::new();
        for (k, &n) in steps_per.iter().enumerate() {
            let sense_name = match sense {
                Sense::Prograde => "prograde",
                Sense::Retrograde => "retrograde",
            };
            let name = format!("orbit_{metric}_{sense_name}_{r0:.3}_{n}");
            let out = run_scene(
                &ctx.runs,
                &name,
                &orbit_scene(metric, r0, sense, 1.0, t_end, period / n, period / 4.0),
            )?;
            // Retrograde orbits run clockwise (phi decreases); omega is the magnitude.
            let sign = match sense {
                Sense::Prograde => 1.0,
                Sense::Retrograde => -1.0,
            };
            let track: Vec<(f64, f64, f64)> = orbit_track(metric, &out)?
                .into_iter()
                .map(|(t, phi, r)| (t, sign * phi, r))
                .collect();
            let drift = track
                .iter()
                .map(|p| (p.2 / r0 - 1.0).abs())
                .fold(0.0, f64::max);
            let &(t, phi, _) = track.last().ok_or("no snapshots")?;
            let phase = phi - omega * t;
            errs.push(phase.abs());
            let _ = writeln!(
                sec.body,
                "| {label} | {n} | {} | {drift:.2e} | {phase:.2e} | {:.1} |",
                out.summary.steps, out.wall
            );
            if k == steps_per.len() - 1 {
                phase_plot.push(Series {
                    label: label.to_owned(),
                    points: track
                        .iter()
                        .map(|p| (p.0 / period, (p.1 - omega * p.0).abs()))
                        .collect(),
                    style: Style::Line,
                });
                radius_plot.push(Series {
                    label: label.to_owned(),
                    points: track
                        .iter()
                        .map(|p| (p.0 / period, (p.2 / r0 - 1.0).abs()))
                        .collect(),
                    style: Style::Line,
                });
                if marginal {
                    sec.checks.push(Check::new(
                        &format!("{label}: radius drift over 100 orbits (N = {n})"),
                        drift,
                        Cmp::AtMost,
                        0.05,
                        "at the ISCO the effective potential has an inflection point: an energy error dE moves the orbit by O(sqrt(dE)) and nothing pulls it back, so the check is only that it neither plunged nor escaped (within 5%)",
                    ));
                } else {
                    sec.checks.push(Check::new(
                        &format!("{label}: radius drift over 100 orbits (N = {n})"),
                        drift,
                        Cmp::AtMost,
                        1e-3,
                        "a stable circular orbit must stay circular: a drift above 0.1% over 100 orbits at 1600 steps per orbit would show an inconsistent force (RK3's own drift is about 3e-5 here, as on a Newtonian Kepler orbit)",
                    ));
                }
            }
        }
        if marginal {
            sec.checks.push(Check::new(
                &format!("{label}: order of the phase error in dt"),
                order(&steps_per, &errs),
                Cmp::AtLeast,
                1.3,
                "marginal stability: the radius (and so the frequency) error goes like sqrt(dE) with dE ~ dt^3, i.e. order 3/2",
            ));
        } else {
            sec.checks.push(Check::new(
                &format!("{label}: order of the phase error in dt"),
                order(&steps_per, &errs),
                Cmp::AtLeast,
                2.5,
                "SSP-RK3 is third order; the phase error must converge at about 3",
            ));
        }
    }
    let _ = writeln!(
        sec.body,
        "\n| eccentric orbit | N = T_r/dt | steps | advance (exact) | advance (grsph) | relative error | r(10 T_r)/r_a - 1 |"
    );
    let _ = writeln!(sec.body, "|---|---|---|---|---|---|---|");
    for (label, metric, a, factor) in [
        (
            "Schwarzschild, r_a = 10M, Omega = 0.95 circular",
            "schwarzschild",
            0.0,
            0.95,
        ),
        (
            "Kerr prograde, r_a = 10M, Omega = 0.9 circular",
            "kerr",
            KERR_SPIN,
            0.9,
        ),
    ] {
        let omega = factor * circular_omega(1.0, a, 10.0);
        let orbit =
            EquatorialOrbit::from_turning_point(1.0, a, 10.0, omega).map_err(|e| e.to_string())?;
        let exact = orbit.periastron_advance();
        let t_r = orbit.radial_period();
        let mut errs = Vec::new();
        for &n in &ECC_STEPS {
            let name = format!("eccentric_{metric}_{n}");
            let out = run_scene(
                &ctx.runs,
                &name,
                &orbit_scene(
                    metric,
                    10.0,
                    Sense::Prograde,
                    factor,
                    10.0 * t_r,
                    t_r / n,
                    t_r / 8.0,
                ),
            )?;
            let track = orbit_track(metric, &out)?;
            let &(t, phi, r) = track.last().ok_or("no snapshots")?;
            if (t - 10.0 * t_r).abs() > 1e-9 * t_r {
                return Err(format!(
                    "{label}: run ended at t = {t}, not 10 T_r = {}",
                    10.0 * t_r
                ));
            }
            let advance = phi / 10.0 - 2.0 * std::f64::consts::PI;
            let rel = (advance - exact).abs() / exact;
            errs.push(rel);
            let _ = writeln!(
                sec.body,
                "| {label} | {n} | {} | {exact:.8} | {advance:.8} | {rel:.2e} | {:.2e} |",
                out.summary.steps,
                r / 10.0 - 1.0
            );
        }
        sec.checks.push(Check::new(
            &format!("{label}: order of the periastron-advance error in dt"),
            order(&ECC_STEPS, &errs),
            Cmp::AtLeast,
            2.5,
            "SSP-RK3 is third order",
        ));
        sec.checks.push(Check::new(
            &format!("{label}: relative advance error, N = {}", ECC_STEPS[2]),
            errs[2],
            Cmp::AtMost,
            1e-3,
            "a wrong force term (a missing shift or d_i g component) changes the advance at O(1) or O(a/r); 0.1% at the finest step separates that from integration error",
        ));
    }
    let file = "orbits.png".to_owned();
    figure(
        &ctx.plots.join(&file),
        &[
            Panel {
                title: "circular orbits: |phase error| (N = 1600)".into(),
                x_label: "orbits".into(),
                y_label: "|phi - Omega t| (rad)".into(),
                log_y: true,
                log_x: false,
                series: phase_plot,
            },
            Panel {
                title: "circular orbits: radius drift (N = 1600)".into(),
                x_label: "orbits".into(),
                y_label: "|r / r0 - 1|".into(),
                log_y: true,
                log_x: false,
                series: radius_plot,
            },
        ],
    )?;
    sec.plots.push(file);
    Ok(sec)
}
