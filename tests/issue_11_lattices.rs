//! Issue 11: close-packed lattices and glasses for the Riemann generator. A cubic lattice compressed along
//! x stacks every layer onto the same transverse points (a shocked shell is then sampled
//! transversally at the uncompressed spacing); close-packed layers interleave. These tests
//! check the generated geometry and the starting densities, not the evolution.

use crate::common;

use common::first_snapshot;
use grsph::io::{Scene, Snapshot};

/// A Riemann tube x in [-0.2, 1.2] with interface 0.5 and a periodic cross-section of side `w`.
fn tube(dim: usize, lattice: &str, w: f64) -> String {
    let (lo, hi, per) = if dim == 2 {
        ("-0.2, 0.0".to_owned(), format!("1.2, {w}"), "false, true")
    } else {
        (
            "-0.2, 0.0, 0.0".to_owned(),
            format!("1.2, {w}, {w}"),
            "false, true, true",
        )
    };
    format!(
        r#"name = "tube"
dimension = {dim}
end_time = 0.1
[spacetime]
kind = "minkowski"
[domain]
lo = [{lo}]
hi = [{hi}]
periodic = [{per}]
[eos]
kind = "ideal_gas"
gamma = 1.6666666666666667
[kernel]
kind = "M4"
[particles]
kind = "riemann"
interface = 0.5
count_left = 40
lattice = "{lattice}"
left = {{ n = 10.0, p = 13.333333333333334 }}
right = {{ n = 1.0, p = 1e-6 }}
"#
    )
}

/// The distinct transverse positions (rounded to 1e-9) of the particles in an x-slab.
fn transverse_points(s: &Snapshot, dim: usize, x0: f64, x1: f64) -> Vec<(i64, i64)> {
    let mut pts: Vec<(i64, i64)> =
        s.x.iter()
            .filter(|x| x[0] > x0 && x[0] < x1)
            .map(|x| {
                let z = if dim == 3 { x[2] } else { 0.0 };
                ((x[1] * 1e9).round() as i64, (z * 1e9).round() as i64)
            })
            .collect();
    pts.sort_unstable();
    pts.dedup();
    pts
}

/// Particles of the layer nearest the interface on the left.
fn interface_layer(s: &Snapshot) -> usize {
    let x_last =
        s.x.iter()
            .map(|x| x[0])
            .filter(|&x| x < 0.5)
            .fold(f64::MIN, f64::max);
    // A layer's particles share one x (laid by the generator from the same value).
    s.x.iter().filter(|x| (x[0] - x_last).abs() < 1e-12).count()
}

#[test]
fn close_packed_layers_interleave_and_cubic_layers_stack() {
    for dim in [2usize, 3] {
        for (lattice, phases) in [("cubic", 1), ("close_packed", dim)] {
            let s = first_snapshot(&tube(dim, lattice, 0.4), &format!("{lattice}{dim}"));
            // A left-interior slab about ten layers thick: a cubic lattice projects onto one
            // layer's points, triangular (2D) layers onto two sub-lattices, fcc onto three.
            let slab = transverse_points(&s, dim, 0.2, 0.45).len();
            assert_eq!(
                slab,
                phases * interface_layer(&s),
                "{dim}D {lattice}: distinct transverse points in the slab"
            );
        }
    }
}

#[test]
fn close_packed_neighbours_are_equidistant_across_the_periodic_seam() {
    for dim in [2usize, 3] {
        let w = 0.4;
        let s = first_snapshot(&tube(dim, "close_packed", w), &format!("nn{dim}"));
        // Lattice constant of the left state: a^2 sqrt(3)/2 = a_x^2 (2D), a^3 / sqrt(2) = a_x^3
        // (3D), where a_x = 0.7 / 40 is the scene's equal-volume spacing.
        let ax = 0.7 / 40.0;
        let a = if dim == 2 {
            (ax * ax * 2.0 / 3f64.sqrt()).sqrt()
        } else {
            (ax.powi(3) * 2f64.sqrt()).cbrt()
        };
        let pts: Vec<[f64; 3]> =
            s.x.iter()
                .copied()
                .filter(|x| x[0] > 0.1 && x[0] < 0.45)
                .collect();
        let inner: Vec<usize> = (0..pts.len())
            .filter(|&i| pts[i][0] > 0.15 && pts[i][0] < 0.4)
            .collect();
        let (mut lo, mut hi) = (f64::INFINITY, 0.0f64);
        for &i in &inner {
            let mut best = f64::INFINITY;
            for (j, q) in pts.iter().enumerate() {
                if j == i {
                    continue;
                }
                let mut r2 = (pts[i][0] - q[0]).powi(2);
                for k in 1..dim {
                    let d = (pts[i][k] - q[k]).abs();
                    r2 += d.min(w - d).powi(2);
                }
                best = best.min(r2);
            }
            lo = lo.min(best.sqrt());
            hi = hi.max(best.sqrt());
        }
        // Fitting whole cells into w = 0.4 (about 20 cells) changes a transverse spacing by at
        // most half a cell over the width (< 5%), and the layer spacing takes up the area
        // change (< 10%): every particle's nearest neighbour lies within 10% of a, including
        // across the periodic seam, where a mis-fitted lattice would put pairs too close.
        assert!(
            lo > 0.9 * a && hi < 1.1 * a,
            "{dim}D: nearest-neighbour distances in [{lo}, {hi}], lattice constant {a}"
        );
    }
}

#[test]
fn close_packed_sides_start_at_their_scene_densities() {
    for dim in [2usize, 3] {
        let s = first_snapshot(&tube(dim, "close_packed", 0.4), &format!("rho{dim}"));
        let (mut dl, mut dr) = (0.0f64, 0.0f64);
        for a in 0..s.len() {
            let x = s.x[a][0];
            // Interiors: more than a kernel support (2h of the right state, about 0.1) from
            // the interface and the open ends.
            if x > 0.0 && x < 0.3 {
                dl = dl.max((s.n[a] / 10.0 - 1.0).abs());
            } else if x > 0.7 && x < 1.0 {
                dr = dr.max((s.n[a] - 1.0).abs());
            }
        }
        // The calibration of the baryon numbers (the median particle's kernel sum) makes the
        // left interior exact to round-off; the right lattice's kernel-sum bias differs from
        // the left's only through the whole-cell fitting of its aspect ratio, and is itself
        // about 0.2% for M4 at eta = 1.2, so the right interior is within that.
        assert!(dl < 1e-12, "{dim}D: left interior n off by {dl:e}");
        assert!(dr < 2e-3, "{dim}D: right interior n off by {dr:e}");
    }
}

#[test]
fn bad_riemann_lattice_options_are_refused_with_their_key() {
    let base = tube(3, "close_packed", 0.4);
    for (from, to, key) in [
        (
            "lattice = \"close_packed\"",
            "lattice = \"close_packed\"\nperturbation = 0.5",
            "particles.perturbation",
        ),
        (
            "lattice = \"close_packed\"",
            "lattice = \"close_packed\"\nperturbation = -0.1",
            "particles.perturbation",
        ),
        // serde reports an unknown variant inside the internally tagged table by the table's
        // line, the value and the choices (not the key).
        (
            "lattice = \"close_packed\"",
            "lattice = \"honeycomb\"",
            "`honeycomb`, expected one of `cubic`, `close_packed`, `glass`",
        ),
    ] {
        let text = base.replace(from, to);
        let err = Scene::from_toml(&text, "bad.toml").unwrap_err().to_string();
        assert!(err.contains(key), "{to}: error {err:?} does not name {key}");
        assert!(
            err.contains("bad.toml"),
            "{to}: error {err:?} does not name the file"
        );
    }
}

#[test]
fn baryon_numbers_are_calibrated_on_the_undisplaced_lattice() {
    // A random displacement raises the kernel sums (clustering), a bias that goes as the
    // particles settle; the density they settle to is sum nu over the volume, which must not
    // depend on the displacement. So nu is calibrated on the undisplaced lattice: bitwise the
    // same with and without a perturbation.
    let plain = tube(3, "close_packed", 0.4);
    let jittered = plain.replace(
        "lattice = \"close_packed\"",
        "lattice = \"close_packed\"\nperturbation = 0.2",
    );
    assert_ne!(plain, jittered);
    let (a, b) = (
        first_snapshot(&plain, "calib-plain"),
        first_snapshot(&jittered, "calib-jitter"),
    );
    assert_eq!(a.nu.len(), b.nu.len());
    assert!(
        a.nu.iter()
            .zip(&b.nu)
            .all(|(p, q)| p.to_bits() == q.to_bits()),
        "nu differs: {} vs {}",
        a.nu[0],
        b.nu[0]
    );
    // The displaced particles' kernel sums are biased high on average (what a calibration on
    // them would have divided out).
    let mean = |s: &Snapshot| {
        let left: Vec<f64> = (0..s.len())
            .filter(|&k| s.x[k][0] > 0.0 && s.x[k][0] < 0.3)
            .map(|k| s.n[k])
            .collect();
        left.iter().sum::<f64>() / left.len() as f64
    };
    assert!(
        mean(&b) > mean(&a) * 1.002,
        "displaced mean n {} vs lattice {}",
        mean(&b),
        mean(&a)
    );
}

/// A glass side starts at its scene density with a noise far below a displaced lattice's: the
/// interior's rms deviation is set by the relaxation (about 1e-3 or less), its mean by the
/// calibration (the median particle's kernel sum, so the mean is off by the noise's asymmetry
/// only).
#[test]
fn glass_sides_start_flat_at_their_scene_densities() {
    for dim in [2usize, 3] {
        // M6, the kernel of the validation's tubes (with M4's 18 neighbours in 2D a relaxed
        // glass keeps about 0.7% of density noise: the kernel sum's own floor).
        // The 2D box is wider: M6's reach 3h at the open ends' thinned density must stay below
        // half the periodic width.
        let w = if dim == 2 { 0.6 } else { 0.4 };
        let text = tube(dim, "glass", w).replace("kind = \"M4\"", "kind = \"M6\"");
        let s = first_snapshot(&text, &format!("glass{dim}"));
        for (lo, hi, n0) in [(0.0, 0.3, 10.0), (0.75, 1.0, 1.0)] {
            let d: Vec<f64> = (0..s.len())
                .filter(|&a| s.x[a][0] > lo && s.x[a][0] < hi)
                .map(|a| s.n[a] / n0 - 1.0)
                .collect();
            let mean = d.iter().sum::<f64>() / d.len() as f64;
            let rms = (d.iter().map(|q| q * q).sum::<f64>() / d.len() as f64).sqrt();
            assert!(rms < 5e-3, "{dim}D, x in ({lo}, {hi}): rms {rms:e}");
            assert!(
                mean.abs() < 2e-3,
                "{dim}D, x in ({lo}, {hi}): mean {mean:e}"
            );
        }
        // Disordered: no two particles of the left interior share a transverse position.
        let pts = transverse_points(&s, dim, 0.0, 0.3);
        let count = s.x.iter().filter(|x| x[0] > 0.0 && x[0] < 0.3).count();
        assert_eq!(pts.len(), count, "{dim}D: glass points stack");
    }
}

#[test]
fn a_glass_needs_periodic_transverse_axes_and_two_or_three_dimensions() {
    let open =
        tube(2, "glass", 0.4).replace("periodic = [false, true]", "periodic = [false, false]");
    let e = Scene::from_toml(&open, "g.toml").unwrap_err().to_string();
    assert!(
        e.contains("particles.lattice") && e.contains("periodic"),
        "{e}"
    );
    let one = tube(2, "glass", 0.4)
        .replace("dimension = 2", "dimension = 1")
        .replace("lo = [-0.2, 0.0]", "lo = [-0.2]")
        .replace("hi = [1.2, 0.4]", "hi = [1.2]")
        .replace("periodic = [false, true]", "periodic = [false]");
    let e = Scene::from_toml(&one, "g.toml").unwrap_err().to_string();
    assert!(
        e.contains("particles.lattice") && e.contains("dimension 2 or 3"),
        "{e}"
    );
}

#[test]
fn particles_next_to_the_interface_start_on_their_sides_adiabat() {
    // The kernel sum smears the 10:1 density jump over the kernel's support, so the particles
    // next to the interface start well off their side's density; each must still start with its
    // side's specific entropy P / n^Gamma (at its side's u it would start on a higher adiabat,
    // by (n_s / n)^(Gamma - 1)).
    let gamma = 5.0f64 / 3.0;
    let (k_left, k_right) = (13.333333333333334 / 10f64.powf(gamma), 1e-6);
    for dim in [2usize, 3] {
        let s = first_snapshot(&tube(dim, "close_packed", 0.4), &format!("adiabat{dim}"));
        let (mut worst, mut smeared) = (0.0f64, 0usize);
        for a in 0..s.len() {
            let left = s.x[a][0] < 0.5;
            let k = if left { k_left } else { k_right };
            // The snapshot's P and n are recovered from the evolved variables (con2prim), so
            // the identity holds to that recovery's round-off: about 1e-16 of the rest mass in
            // u, which for the cold right state (u = 1.5e-6) is 1e-10 of P, below 1e-9.
            worst = worst.max((s.p[a] / s.n[a].powf(gamma) / k - 1.0).abs());
            if left && s.n[a] < 9.0 {
                smeared += 1;
            }
        }
        assert!(
            smeared > 0,
            "{dim}D: no left particle starts 10% below n_L: the test would not test the interface"
        );
        assert!(
            worst < 1e-9,
            "{dim}D: P / n^Gamma off its side's by {worst:e}"
        );
    }
}
