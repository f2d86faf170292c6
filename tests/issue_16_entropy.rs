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
