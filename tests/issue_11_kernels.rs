//! Issue 11, "M6 and Wendland kernels everywhere": every kernel runs on every spacetime and EOS.
//! The three Wendland kernels share one compiled simulation (`grsph_kernel::Wendland`, order
//! chosen at run time); these tests check that a black-hole scene with each of them runs, and
//! that its densities are the kernel sums of the order the scene asked for.

use crate::common;

use common::{first_snapshot, opts, tmp};
use grsph::io::Snapshot;
use grsph::kernel::{Kernel, QuinticSpline, WendlandC2, WendlandC4, WendlandC6};

/// A uniform cloud at r = 14-18 M of a Kerr-Schild hole with spin 0.9 (512 particles).
fn cloud(kernel: &str, eos: &str) -> String {
    format!(
        r#"name = "kernel_cloud"
dimension = 3
end_time = 0.5

[spacetime]
kind = "kerr_schild"
mass = 1.0
spin = 0.9

[domain]
lo = [14.0, -2.0, -2.0]
hi = [18.0, 2.0, 2.0]

[eos]
{eos}

[kernel]
kind = "{kernel}"

[particles]
kind = "uniform"
lattice = "cubic"
spacing = 0.5
state = {{ n = 1.0, p = 0.01, v = [0.0, 0.25, 0.0] }}

[integrator]
kind = "ssp_rk3"
fixed_dt = 0.1
"#
    )
}

const IDEAL: &str = "kind = \"ideal_gas\"\ngamma = 1.6666666666666667";
const POLY: &str = "kind = \"polytrope\"\nk = 0.01\ngamma = 1.6666666666666667";

/// Largest relative difference between the snapshot's N and the kernel sum
/// N_a = sum_b nu_b W(|x_a - x_b|, h_a) (Rosswog 2010, eq. 14) through kernel `k`.
fn density_mismatch<K: Kernel>(s: &Snapshot, k: K) -> f64 {
    (0..s.len())
        .map(|a| {
            let sum: f64 = (0..s.len())
                .map(|b| {
                    let r = (0..3)
                        .map(|i| (s.x[a][i] - s.x[b][i]).powi(2))
                        .sum::<f64>()
                        .sqrt();
                    s.nu[b] * k.w::<3>(r, s.h[a])
                })
                .sum();
            (sum / s.n_comp[a] - 1.0).abs()
        })
        .fold(0.0, f64::max)
}

#[test]
fn every_wendland_order_is_the_kernel_of_the_density_sum_on_kerr_schild() {
    let mut mismatch = Vec::new();
    for (name, eos) in [
        ("wendland_c2", IDEAL),
        ("wendland_c4", POLY),
        ("wendland_c6", IDEAL),
    ] {
        let s = first_snapshot(&cloud(name, eos), &format!("kernels-{name}"));
        assert_eq!(s.kernel_support.to_bits(), 2.0f64.to_bits(), "{name}");
        mismatch.push([
            density_mismatch(&s, WendlandC2),
            density_mismatch(&s, WendlandC4),
            density_mismatch(&s, WendlandC6),
        ]);
    }
    for (i, row) in mismatch.iter().enumerate() {
        for (j, m) in row.iter().enumerate() {
            // The same kernel: the sums differ only in summation order (about 100 terms of one
            // sign), so round-off; another order's kernel changes N by far more than 1e-3.
            if i == j {
                assert!(*m < 1e-12, "order {i} against itself: {m:e}");
            } else {
                assert!(
                    *m > 1e-3,
                    "order {i} against order {j}: {m:e} (not told apart)"
                );
            }
        }
    }
}

#[test]
fn m6_and_the_wendland_kernels_run_on_kerr_schild_with_both_equations_of_state() {
    for kernel in ["M6", "wendland_c2", "wendland_c4", "wendland_c6"] {
        for eos in [IDEAL, POLY] {
            let text = cloud(kernel, eos);
            let dir = tmp(&format!("kernels-run-{kernel}-{}", eos.len()));
            let scene = common::scene(&text);
            let summary = grsph::run::run(&scene, &opts(&dir, &text, Some(3), false))
                .unwrap_or_else(|e| panic!("{kernel}: {e}"));
            assert_eq!(summary.steps, 3, "{kernel}");
            let s = common::read(&summary.checkpoint);
            assert!(
                s.n.iter().chain(&s.p).all(|q| q.is_finite() && *q > 0.0),
                "{kernel}: non-physical state"
            );
            let _ = std::fs::remove_dir_all(&dir);
        }
    }
    // The quintic spline's density is its own kernel sum too (not a Wendland one).
    let s = first_snapshot(&cloud("M6", IDEAL), "kernels-m6");
    assert!(density_mismatch(&s, QuinticSpline) < 1e-12);
    assert_eq!(s.kernel_support.to_bits(), QuinticSpline::SUPPORT.to_bits());
}

#[test]
fn dust_scenes_refuse_a_kernel_they_would_not_use() {
    let dust = |kernel: &str| {
        format!(
            "name = \"orbit\"\ndimension = 3\nend_time = 10.0\n[spacetime]\nkind = \
             \"kerr_schild\"\nmass = 1.0\nspin = 0.5\n[eos]\nkind = \"dust\"\n[kernel]\n\
             {kernel}\n[particles]\nkind = \"geodesics\"\nlist = [{{ x = [10.0, 0.0, 0.0], \
             u = [0.0, 0.3, 0.0] }}]\n"
        )
    };
    let e = grsph::io::Scene::from_toml(&dust("kind = \"wendland_c4\""), "dust.toml")
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("kernel.kind") && e.contains("wendland_c4") && e.contains("no kernel"),
        "{e}"
    );
    let e = grsph::io::Scene::from_toml(&dust("eta = 1.4"), "dust.toml")
        .unwrap_err()
        .to_string();
    assert!(e.contains("kernel.eta") && e.contains("1.4"), "{e}");
    // Without a [kernel] table (or with the default one) the scene is accepted.
    grsph::io::Scene::from_toml(&dust(""), "dust.toml").unwrap();
}
