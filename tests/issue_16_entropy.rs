//! The entropy form of the thermal variable (`effects.thermal = "entropy"`, issue 16) carries
//! a star through pericentre at the Courant step, where the energy form's recovery of the
//! internal energy fails. Its con2prim is tested in `crates/sph-gr/tests/entropy.rs`, its
//! entropy rate against the dissipation's heating in `crates/sph-gr/tests/lanes.rs`.

use crate::common;

#[test]
fn the_entropy_form_carries_a_star_through_pericentre() {
    use crate::issue_16_stars::{csv, opts, placement, star_text};
    use grsph::io::Scene;
    use grsph::run::run;
    // 500 particles from 1.5 r_t (71 M) through pericentre (47 M) and 60 M beyond, SSP-RK3 at
    // the relative Courant step, no dissipation. The energy form fails here at the Courant
    // step (u at the surface, 1e-7 of e, is below RK3's first-stage error in e from r of
    // about 72 M on) and repeats nearly every step at dt / 2.
    let ks = "kind = \"kerr_schild\"\nmass = 1.0\nspin = 0.9";
    let orbit = "orbit = { beta = 1.0, start = 1.5 }";
    let (spec, place) = placement(&star_text(500, 0.5, 1.0, 1.0, ks, orbit));
    let end = place.time_to_pericentre + 60.0;
    let text = star_text(500, 0.5, end, end, ks, orbit)
        .replace(
            "kind = \"leapfrog\"",
            "kind = \"ssp_rk3\"\ncourant_speed = \"relative\"",
        )
        .replace(
            "conductivity = false",
            "conductivity = false\nviscosity = false\nswitch = false\nthermal = \"entropy\"",
        );
    let scene = Scene::from_toml(&text, "tde16.toml").unwrap();
    let dir = common::tmp("entropy16-pericentre");
    let summary = run(&scene, &opts(&dir, &text)).unwrap();
    assert_eq!(summary.retried_steps, 0, "steps repeated at a smaller dt");
    let (h, rows) = csv(&dir.join("diagnostics.csv"));
    let col = |name: &str| h.iter().position(|c| c == name).unwrap();
    let (e, g) = (col("energy"), col("gravitational_energy"));
    let total = |r: &Vec<f64>| r[e] + r[g];
    let (first, last) = (&rows[0], &rows[rows.len() - 1]);
    // The energy the state implies, held to 1% of the debris's spread M Delta E: the
    // fallback rate bins the energies in 0.1 Delta E.
    let delta_e = grsph::tde::frozen_in_spread(1.0, spec.star.radius(), place.tidal_radius);
    let drift = (total(last) - total(first)).abs() / (spec.star.mass() * delta_e);
    eprintln!(
        "entropy form through pericentre: {} steps, energy drift {drift:.2e} of M Delta E",
        summary.steps
    );
    assert!(drift < 1e-2, "energy drift {drift:.3e} of M Delta E");
}

#[test]
fn the_entropy_form_captures_a_relativistic_shock_as_the_energy_form_does() {
    use grsph::io::{Scene, Snapshot};
    use grsph::run::run;
    // A Sod-like SR tube (Gamma 1.4, 400 + 200 particles, viscosity and conductivity with
    // the switch) to t = 0.4, once per form. The shock's heating enters A through the same
    // dissipation terms that heat e, so the two differ by the integrators' errors only:
    // L1 against the exact Riemann solution agree within 1% (measured 0.03%). The entropy form
    // conserves the total energy only to the integrator's error: within 1e-4 relative
    // (measured 3e-6), where the energy form holds it to round-off.
    let tube = |thermal: &str| {
        format!(
            r#"name = "tube16"
dimension = 1
end_time = 0.4
[spacetime]
kind = "minkowski"
[domain]
lo = [-0.5]
hi = [1.5]
[eos]
kind = "ideal_gas"
gamma = 1.4
[particles]
kind = "riemann"
interface = 0.5
count_left = 400
left = {{ n = 1.0, p = 1.0 }}
right = {{ n = 0.5, p = 0.2 }}
[effects]
thermal = "{thermal}"
[output]
every = 0.4
"#
        )
    };
    let mut l1 = Vec::new();
    for thermal in ["energy", "entropy"] {
        let text = tube(thermal);
        let scene = Scene::from_toml(&text, "tube16.toml").unwrap();
        let dir = common::tmp(&format!("entropy16-tube-{thermal}"));
        run(&scene, &crate::issue_16_stars::opts(&dir, &text)).unwrap();
        let first = Snapshot::read(&dir.join("snapshot_00000.h5")).unwrap();
        let last = Snapshot::read(&dir.join("snapshot_00001.h5")).unwrap();
        let energy = |s: &Snapshot| s.nu.iter().zip(&s.e).map(|(n, e)| n * e).sum::<f64>();
        let drift = (energy(&last) / energy(&first) - 1.0).abs();
        let c = grsph::compare::against_exact(&last).unwrap();
        eprintln!(
            "{thermal}: L1 n {:.4e}, P {:.4e}, energy drift {drift:.1e}",
            c.l1_n, c.l1_p
        );
        let bound = if thermal == "energy" { 1e-12 } else { 1e-4 };
        assert!(drift < bound, "{thermal}: energy drift {drift:e}");
        l1.push((c.l1_n, c.l1_p));
    }
    for (k, (a, b)) in [(l1[0].0, l1[1].0), (l1[0].1, l1[1].1)].iter().enumerate() {
        assert!(
            (b / a - 1.0).abs() < 0.01,
            "L1 {k}: energy {a:e}, entropy {b:e}"
        );
    }
}
