//! Issue 11: the generators of the 2D problems: shear layers (the relativistic Kelvin-Helmholtz
//! test) and glass lattices for the uniform and blast generators. These check the generated
//! initial data and the refusals; the evolution is the validation suite's (`kelvin_helmholtz_2d`,
//! `blast_2d`).

use crate::common;

use common::{blast, first_snapshot};
use grsph::io::Scene;

fn shear(extra: &str, periodic: &str) -> String {
    format!(
        r#"name = "kh"
dimension = 2
end_time = 0.1
[spacetime]
kind = "minkowski"
[domain]
lo = [0.0, -0.5]
hi = [2.0, 0.5]
periodic = [{periodic}]
[eos]
kind = "ideal_gas"
gamma = 1.3333333333333333
[kernel]
kind = "M6"
[particles]
kind = "shear_layers"
spacing = 0.03125
n = 1.0
p = 1.0
velocity = 0.5
width = 0.05
amplitude = 0.01
sigma = 0.1
mode = 2
{extra}
"#
    )
}

/// The snapshot at t = 0 holds the velocity field the generator was asked for: the tanh
/// profile between the streams and the seeded mode (wavelength L_x / mode), particle by
/// particle. The primitives at t = 0 are recovered from (N, S, e) by con2prim, so they agree to
/// its round-off, not bitwise.
#[test]
fn shear_layers_start_on_the_requested_velocity_field() {
    let s = first_snapshot(&shear("", "true, true"), "kh_start");
    // Box [0, 2] x [-0.5, 0.5] at spacing 1/32: 64 x 32 points.
    assert_eq!(s.len(), 64 * 32);
    let (y1, y2) = (-0.5 + 0.25, -0.5 + 0.75);
    let k = std::f64::consts::TAU * 2.0 / 2.0;
    let mut worst = 0.0f64;
    for a in 0..s.len() {
        let [x, y, _] = s.x[a];
        let vx = 0.5 * (((y - y1) / 0.05).tanh() - ((y - y2) / 0.05).tanh() - 1.0);
        let bump = (-((y - y1) / 0.1f64).powi(2)).exp() + (-((y - y2) / 0.1f64).powi(2)).exp();
        let vy = 0.01 * (k * x).sin() * bump;
        worst = worst
            .max((s.v[a][0] - vx).abs())
            .max((s.v[a][1] - vy).abs());
        // Each particle starts at the scene state's entropy at its summed density
        // (src/run/init.rs): P = P_s (n / n_s)^Gamma = n^(4/3) here, to round-off.
        assert!(
            (s.p[a] - s.n[a].powf(4.0 / 3.0)).abs() < 1e-12,
            "P = {} at n = {}",
            s.p[a],
            s.n[a]
        );
        // Each particle's baryon number is calibrated to its own target N = W n (W varies
        // across the layers), so n is the scene's everywhere, to the calibration's stopping
        // tolerance (1e-6 relative; its last pass leaves less than that).
        assert!(
            (s.n[a] - 1.0).abs() < 1e-6,
            "n = {} at {:?}",
            s.n[a],
            s.x[a]
        );
    }
    // con2prim stops at 4 ulp in P: the recovered velocities carry round-off of order 1e-15,
    // amplified by at most W^2 ~ 1.3 and the sums; 1e-10 leaves room and catches any formula
    // slip (the seed itself is 1e-2).
    assert!(worst < 1e-10, "largest velocity error {worst:e}");
}

#[test]
fn bad_shear_layer_scenes_are_refused_with_their_key() {
    let cases = [
        (shear("", "false, true"), "domain.periodic"),
        (
            shear("", "true, true").replace("amplitude = 0.01", "amplitude = 0.6"),
            "particles.amplitude",
        ),
        (
            shear("", "true, true").replace("velocity = 0.5", "velocity = 1.0"),
            "particles.velocity",
        ),
        (
            shear("", "true, true").replace("width = 0.05", "width = 0.0"),
            "particles.width",
        ),
        (
            shear("", "true, true").replace("mode = 2", "mode = 0"),
            "particles.mode",
        ),
        (
            shear("", "true, true").replace(
                "kind = \"ideal_gas\"\ngamma = 1.3333333333333333",
                "kind = \"dust\"",
            ),
            "particles.kind",
        ),
        (shear("colour = 1", "true, true"), "colour"),
    ];
    for (text, key) in cases {
        let e = Scene::from_toml(&text, "kh.toml").unwrap_err().to_string();
        assert!(e.contains(key), "expected an error naming {key}, got: {e}");
    }
}

/// A glass blast start: copies of one tile fill the periodic box (100 x 100 spacings, more
/// than the 64-spacing tile cap, so 2 x 2 copies) with the box's baryon content exactly, a flat
/// density, no two particles stacked, and the hot disc where it was asked for.
#[test]
fn a_glass_blast_start_is_flat_and_carries_the_box_baryon_number() {
    let s = first_snapshot(&blast("glass"), "blast_glass");
    assert_eq!(s.len() % 4, 0, "whole tile copies");
    assert!(
        (s.len() as f64 - 1e4).abs() <= 4.0,
        "one particle per spacing^2: {}",
        s.len()
    );
    let mean = s.n.iter().sum::<f64>() / s.len() as f64;
    let rms = (s.n.iter().map(|n| (n / mean - 1.0).powi(2)).sum::<f64>() / s.len() as f64).sqrt();
    // The relaxed tile's flatness (below 0.5% for M6 in 2D, src/glass.rs) survives tiling.
    assert!(rms < 5e-3, "density rms {rms}");
    assert!((mean / 2.0 - 1.0).abs() < 2e-3, "mean density {mean}");
    // Each particle carries its cell's baryons, n * area / count, times the start-up
    // calibration (src/run/init.rs: all nu scaled by the median ratio of target to summed density, which
    // on a glass differs from 1 by less than the density noise): sum nu = n * area within it.
    let total: f64 = s.nu.iter().sum();
    assert!((total / 2.0 - 1.0).abs() < rms, "sum nu = {total}");
    let nu0 = s.nu[0];
    assert!(
        s.nu.iter().all(|&nu| (nu - nu0).abs() <= 1e-15 * nu0),
        "equal nu at rest"
    );
    let mut pts: Vec<(i64, i64)> =
        s.x.iter()
            .map(|x| ((x[0] * 1e6).round() as i64, (x[1] * 1e6).round() as i64))
            .collect();
    pts.sort_unstable();
    pts.dedup();
    assert_eq!(pts.len(), s.len(), "two particles stacked");
    for a in 0..s.len() {
        let r = s.x[a][0].hypot(s.x[a][1]);
        // Each particle starts at its state's entropy at its summed density
        // (src/run/init.rs), so P = P_scene (n / n_scene)^Gamma (to round-off).
        let p = if r < 0.1 { 10.0 } else { 0.01 };
        let expect = p * (s.n[a] / 2.0).powf(5.0 / 3.0);
        assert!(
            (s.p[a] / expect - 1.0).abs() < 1e-12,
            "P = {} at r = {r}",
            s.p[a]
        );
    }
}

#[test]
fn a_glass_needs_two_or_three_dimensions() {
    let one_d = r#"name = "u"
dimension = 1
end_time = 0.1
[spacetime]
kind = "minkowski"
[domain]
lo = [0.0]
hi = [1.0]
[eos]
kind = "ideal_gas"
gamma = 1.6666666666666667
[particles]
kind = "uniform"
lattice = "glass"
spacing = 0.01
state = { n = 1.0, p = 1.0 }
"#;
    let e = Scene::from_toml(one_d, "u.toml").unwrap_err().to_string();
    assert!(
        e.contains("particles.lattice") && e.contains("glass"),
        "{e}"
    );
}
