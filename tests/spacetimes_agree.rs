//! Whole-system check through the facade: quantities that are coordinate invariants agree across
//! the spacetime forms at the same physical point.
//!
//! The static Killing vector d_t is the same vector field in isotropic Schwarzschild, Kerr-Schild
//! and Boyer-Lindquist coordinates (their time coordinates differ by functions of r only), so
//! its norm g_tt = g(d_t, d_t) must agree at equal Boyer-Lindquist (areal) r and theta:
//! g_tt = -(1 - 2 M r / Sigma) (Boyer & Lindquist 1967), and likewise
//! g_tphi = g(d_t, d_phi) with d_phi = x d_y - y d_x.

use grsph::metric::{KerrBoyerLindquist, KerrSchild, Metric, SchwarzschildIsotropic};

fn on_sphere(r: f64, a: f64, cos_th: f64, phi: f64) -> [f64; 4] {
    let rho = (r * r + a * a).sqrt();
    let sin_th = (1.0 - cos_th * cos_th).sqrt();
    [
        0.0,
        rho * sin_th * phi.cos(),
        rho * sin_th * phi.sin(),
        r * cos_th,
    ]
}

/// g(d_t, d_phi) with d_phi = (0, -y, x, 0).
fn g_t_phi(g: &[[f64; 4]; 4], x: &[f64; 4]) -> f64 {
    -x[2] * g[0][1] + x[1] * g[0][2]
}

#[test]
fn killing_norms_agree_across_forms() {
    let m = 1.0;
    for a in [0.0, 0.6, -0.95] {
        let ks = KerrSchild::new(m, a).unwrap();
        let bl = KerrBoyerLindquist::new(m, a).unwrap();
        for r in [2.5, 4.0, 10.0, 40.0] {
            for cos_th in [0.0, 0.3, -0.8] {
                let x = on_sphere(r, a, cos_th, 0.7);
                let sigma = r * r + a * a * cos_th * cos_th;
                let exact_tt = -(1.0 - 2.0 * m * r / sigma);
                let sin2 = 1.0 - cos_th * cos_th;
                let exact_tphi = -2.0 * m * a * r * sin2 / sigma;
                let (gks, gbl) = (ks.g_dn(&x), bl.g_dn(&x));
                // Algebraic identities evaluated in floating point: a few ulp of O(1) terms.
                let tol = 1e-14;
                assert!((gks[0][0] - exact_tt).abs() < tol, "KS g_tt a={a} r={r}");
                assert!((gbl[0][0] - exact_tt).abs() < tol, "BL g_tt a={a} r={r}");
                assert!(
                    (g_t_phi(&gks, &x) - exact_tphi).abs() < tol * r,
                    "KS g_tphi a={a} r={r}"
                );
                assert!(
                    (g_t_phi(&gbl, &x) - exact_tphi).abs() < tol * r,
                    "BL g_tphi a={a} r={r}"
                );
            }
        }
    }
    let iso = SchwarzschildIsotropic::new(m).unwrap();
    for r in [2.5, 4.0, 10.0, 40.0] {
        let big_r = iso.isotropic_radius(r);
        let g = iso.g_dn(&[0.0, 0.0, big_r, 0.0]);
        assert!(
            (g[0][0] + 1.0 - 2.0 * m / r).abs() < 1e-14,
            "isotropic g_tt at r = {r}"
        );
    }
}
