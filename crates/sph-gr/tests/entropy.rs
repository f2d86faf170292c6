//! The entropy form's con2prim (`con2prim::con2prim_entropy`, `SphParams::thermal =
//! Thermal::Entropy`) inverts prim2con on flat and Kerr-Schild spacetimes from W = 1 to 100
//! and u = 1e-12 to 1e3, to round-off.

use grsph_metric::{KerrSchild, Metric, Minkowski};
use grsph_sph_gr::con2prim::{Con2PrimParams, con2prim_entropy, prim2con_w};
use grsph_sph_gr::{Eos, IdealGas};

const EPS: f64 = f64::EPSILON;

/// prim2con, then con2prim from (N, S, A) with A = P / n^Gamma: W, n, u and e come back.
fn roundtrip<M: Metric>(metric: &M, x: [f64; 4], w: f64, u: f64, dir: [f64; 3]) {
    let eos = IdealGas { gamma: 5.0 / 3.0 };
    let split = metric.split(&x);
    let mut norm2 = 0.0;
    for i in 0..3 {
        for j in 0..3 {
            norm2 += split.gamma_dn[i][j] * dir[i] * dir[j];
        }
    }
    let vmag = (1.0 - 1.0 / (w * w)).sqrt() / norm2.sqrt();
    let vel = dir.map(|d| d * vmag);
    let n = 0.7;
    let c = prim2con_w(&eos, &split, vel, w, n, u);
    let a = eos.entropy(n, u).unwrap();
    let (p, e) = con2prim_entropy(
        &eos,
        c.n_comp,
        c.s_dn,
        a,
        &split,
        &Con2PrimParams::default(),
    )
    .unwrap_or_else(|err| panic!("{} at {x:?}, W = {w}, u = {u}: {err}", M::NAME));
    // Round-off: S^2 = gamma^ij S_i S_j carries eps kappa_g relative (S_i was formed through
    // gamma_ij, con2prim_roundtrip.rs), and z = W^2 - 1 = S^2 / h^2 inherits it, so W does to
    // eps kappa_g (W^2 - 1) / W^2 and n as W; e = alpha (hW - cP) - beta.S adds the
    // cancellation of its terms.
    let big = |m: &[[f64; 3]; 3]| m.iter().flatten().fold(0.0f64, |s, v| s.max(v.abs()));
    let kappa = big(&split.gamma_dn) * big(&split.gamma_up);
    let tol = 64.0 * EPS * (kappa + 1.0);
    assert!((p.lorentz / w - 1.0).abs() < tol, "W {} vs {w}", p.lorentz);
    assert!((p.n / n - 1.0).abs() < tol, "n {} vs {n}", p.n);
    // u = A n^(Gamma - 1) / (Gamma - 1): (Gamma - 1) times n's error, plus powf's.
    assert!((p.u / u - 1.0).abs() < tol, "u {} vs {u}", p.u);
    let beta_s: f64 = (0..3).map(|i| (split.beta_up[i] * c.s_dn[i]).abs()).sum();
    let scale = c.e.abs() + beta_s + split.alpha * w * (1.0 + u);
    assert!(
        (e - c.e).abs() < tol * w * w * scale,
        "e {e} vs {} at W = {w}",
        c.e
    );
}

#[test]
fn entropy_con2prim_inverts_prim2con() {
    let ks = KerrSchild::new(1.0, 0.9).unwrap();
    for &w in &[1.0, 1.0 + 1e-6, 1.005, 1.5, 10.0, 100.0] {
        for &u in &[1e-12, 1e-7, 1e-3, 1.0, 1e3] {
            for (k, dir) in [[1.0, 0.0, 0.0], [0.3, -0.8, 0.5], [0.0, 0.0, -1.0]]
                .into_iter()
                .enumerate()
            {
                roundtrip(&Minkowski, [0.0, 0.3, -0.2, 0.1], w, u, dir);
                // From 1.3 M (outside the horizon at 1.44 M on the pole only for the last) to
                // 40 M.
                let r = [1.6, 5.0, 40.0][k];
                roundtrip(&ks, [0.0, r * 0.6, r * 0.8, 0.1], w, u, dir);
            }
        }
    }
    // A negative or non-finite entropy is refused, naming it.
    let split = Minkowski.split(&[0.0; 4]);
    let err = con2prim_entropy(
        &IdealGas { gamma: 5.0 / 3.0 },
        1.0,
        [0.1, 0.0, 0.0],
        -1e-3,
        &split,
        &Con2PrimParams::default(),
    )
    .unwrap_err()
    .to_string();
    assert!(err.contains("entropy A = -0.001"), "{err}");
}
