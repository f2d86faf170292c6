//! Property: con2prim inverts prim2con on every spacetime, for Lorentz factors 1 to 1e5 and
//! specific internal energies 1e-10 to 1e4, at events down to 1.01 r_H, to the accuracy the
//! evolved variables carry. A report test prints the worst round-trip error per decade of W
//! (`cargo test --test suite con2prim_roundtrip -- --nocapture`).
//!
//! Error bound: at W >> 1 the evolved (e, S) fix A - S ~ h / (2W) only to eps h W absolute, so h,
//! W and n are recovered to about eps W^2 relative, and u to eps W^2 h absolute
//! (docs/equations.md 3.3). The transformation of the inputs adds two condition numbers:
//! forming e_hat = (e + beta^i S_i) / alpha has kappa_e = (|e| + |beta^i S_i|) / |e + beta^i S_i|,
//! and forming S^2 = gamma^ij S_i S_j from S_i = h W gamma_ij V^j has kappa_g =
//! max|gamma_ij| max|gamma^ij| (large near a Boyer-Lindquist horizon, where gamma_rr ~ 1/Delta).
//! The test asserts errors below 64 eps (W^2 (kappa_e + kappa_g) + 1) in those units.

use grsph::metric::{
    Event, Flrw, KerrBoyerLindquist, KerrSchild, Metric, Minkowski, SchwarzschildIsotropic,
};
use grsph::sph::con2prim::{Con2PrimParams, con2prim, prim2con_w};
use grsph::sph::{Eos, IdealGas, Polytrope};
use proptest::prelude::*;

const EPS: f64 = f64::EPSILON;

/// Event at radius log-uniform in [1.01, 30] r_H (or in a cube without a horizon).
fn event<M: Metric>(metric: &M, spin: f64, u: [f64; 3]) -> Event {
    match metric.horizon() {
        Some(hz) => {
            let r = hz.radius * 1.01 * (30.0f64 / 1.01).powf(u[0]);
            let c = 1.0 - 2.0 * u[1];
            let s = (1.0 - c * c).sqrt();
            let ph = std::f64::consts::TAU * u[2];
            let rho = (r * r + spin * spin).sqrt();
            [0.0, rho * s * ph.cos(), rho * s * ph.sin(), r * c]
        }
        None => [0.5 + 2.0 * u[0], 3.0 * u[1], -2.0 * u[2], 1.0],
    }
}

/// Round trip at one state, with no pressure guess or with the true pressure times
/// `guess_factor`; returns (relative error of W, of n, absolute error of u in units of h, and the
/// bound's W^2 kappa).
#[allow(clippy::too_many_arguments)]
fn roundtrip<M: Metric, E: Eos>(
    metric: &M,
    eos: &E,
    x: &Event,
    w: f64,
    u: f64,
    n: f64,
    dir: [f64; 3],
    guess_factor: Option<f64>,
) -> (f64, f64, f64, f64) {
    let split = metric.split(x);
    let mut norm2 = 0.0;
    for i in 0..3 {
        for j in 0..3 {
            norm2 += split.gamma_dn[i][j] * dir[i] * dir[j];
        }
    }
    let vmag = (1.0 - 1.0 / (w * w)).sqrt() / norm2.sqrt();
    let vel = [dir[0] * vmag, dir[1] * vmag, dir[2] * vmag];
    let cons = prim2con_w(eos, &split, vel, w, n, u);
    let guess = guess_factor.map(|g| g * eos.pressure(n, u));
    let prim =
        con2prim(eos, &cons, &split, guess, &Con2PrimParams::default()).unwrap_or_else(|e| {
            panic!(
                "{} at {x:?}, W = {w}, u = {u}, guess {guess:?}: {e}",
                M::NAME
            )
        });
    let bs: f64 = (0..3).map(|i| split.beta_up[i] * cons.s_dn[i]).sum();
    let kappa_e = (cons.e.abs() + bs.abs()) / (cons.e + bs).abs();
    let big = |m: &[[f64; 3]; 3]| m.iter().flatten().fold(0.0f64, |a, v| a.max(v.abs()));
    let kappa = kappa_e + big(&split.gamma_dn) * big(&split.gamma_up);
    let h = 1.0 + u + eos.pressure(n, u) / n;
    (
        (prim.lorentz - w).abs() / w,
        (prim.n - n).abs() / n,
        (prim.u - u).abs() / h,
        w * w * kappa,
    )
}

#[allow(clippy::too_many_arguments)]
fn check<M: Metric, E: Eos>(
    metric: &M,
    eos: &E,
    spin: f64,
    pos: [f64; 3],
    lw: f64,
    lu: f64,
    dir: [f64; 3],
    lg: f64,
) {
    let x = event(metric, spin, pos);
    let w = 10f64.powf(lw);
    let u = 10f64.powf(lu);
    // The guess only speeds up the search: the same bound holds without one and with one that
    // is off by any factor.
    for guess in [None, Some(10f64.powf(lg))] {
        let (ew, en, eu, w2k) = roundtrip(metric, eos, &x, w, u, 0.7, dir, guess);
        let bound = 64.0 * EPS * (w2k + 1.0);
        assert!(
            ew <= bound && en <= bound && eu <= bound,
            "{} at {x:?}, W = {w:e}, u = {u:e}, guess factor {guess:?}: errors W {ew:e}, \
             n {en:e}, u/h {eu:e} > {bound:e}",
            M::NAME
        );
    }
}

fn dir3() -> impl Strategy<Value = [f64; 3]> {
    [-1.0..1.0f64, -1.0..1.0f64, -1.0..1.0f64]
        .prop_filter("nonzero", |d| d.iter().map(|c| c * c).sum::<f64>() > 1e-4)
}

fn unit3() -> impl Strategy<Value = [f64; 3]> {
    [0.0..1.0f64, 0.0..1.0f64, 0.0..1.0f64]
}

macro_rules! roundtrip_suite {
    ($name:ident, $metric:expr, $spin:expr) => {
        proptest! {
            #![proptest_config(ProptestConfig::with_cases(512))]
            #[test]
            fn $name(
                pos in unit3(),
                lw in 0.0..5.0f64,
                lu in -10.0..4.0f64,
                dir in dir3(),
                lg in -12.0..12.0f64,
            ) {
                let m = $metric;
                check(&m, &IdealGas { gamma: 5.0 / 3.0 }, $spin, pos, lw, lu, dir, lg);
                check(&m, &IdealGas { gamma: 4.0 / 3.0 }, $spin, pos, lw, lu, dir, lg);
                check(&m, &Polytrope { k: 0.3, gamma: 2.0 }, $spin, pos, lw, lu, dir, lg);
            }
        }
    };
}

roundtrip_suite!(minkowski, Minkowski, 0.0);
roundtrip_suite!(
    schwarzschild_isotropic,
    SchwarzschildIsotropic::new(1.0).unwrap(),
    0.0
);
roundtrip_suite!(kerr_schild, KerrSchild::new(1.0, 0.9).unwrap(), 0.9);
roundtrip_suite!(
    kerr_boyer_lindquist,
    KerrBoyerLindquist::new(1.0, -0.9).unwrap(),
    -0.9
);
roundtrip_suite!(flrw, Flrw::new(1.0, 2.0 / 3.0).unwrap(), 0.0);

/// Prints the worst errors per decade of W over a deterministic sweep (Kerr-Schild, a = 0.9, at
/// 1.01 r_H and at 10 r_H, u from 1e-10 to 1e4), asserting the same bound.
#[test]
fn report_roundtrip_error_against_lorentz_factor() {
    let ks = KerrSchild::new(1.0, 0.9).unwrap();
    let eos = IdealGas { gamma: 5.0 / 3.0 };
    eprintln!(
        "con2prim round trip, Kerr-Schild a = 0.9, ideal gas 5/3 (worst over u in 1e-10..1e4):"
    );
    eprintln!(
        "{:>8} {:>12} {:>12} {:>12} {:>12}",
        "W", "dW/W", "dn/n", "du/h", "64 eps W^2 kappa"
    );
    for decade in 0..=5 {
        let w = 10f64.powi(decade);
        let (mut mw, mut mn, mut mu, mut mb) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
        for r_frac in [0.0, 0.7] {
            for lu in -10..=4 {
                for dir in [[1.0, 0.0, 0.0], [0.3, -0.8, 0.5], [0.0, 0.0, -1.0]] {
                    let x = event(&ks, 0.9, [r_frac, 0.4, 0.1]);
                    let (ew, en, eu, w2k) =
                        roundtrip(&ks, &eos, &x, w, 10f64.powi(lu), 0.7, dir, None);
                    let bound = 64.0 * EPS * (w2k + 1.0);
                    assert!(ew <= bound && en <= bound && eu <= bound);
                    mw = mw.max(ew);
                    mn = mn.max(en);
                    mu = mu.max(eu);
                    mb = mb.max(bound);
                }
            }
        }
        eprintln!("{w:>8.0e} {mw:>12.2e} {mn:>12.2e} {mu:>12.2e} {mb:>12.2e}");
    }
}

/// A draw of the Boyer-Lindquist suite that once failed (W = 4641, u = 5.4e-10, n = 0.7, at
/// r ~ 1.01 r_H for a = -0.9): prim2con forms S_i through gamma_ij and con2prim forms S^2 through
/// the closed-form gamma^ij, which inverts gamma_ij only to ~1e-14 there (kappa_g ~ 17), so the
/// cold limit came out at u = -1.1e-7 (23 eps W^2), beyond a threshold that left kappa_g out.
/// The state is within its round-off of cold and must come back as cold, not as an error.
#[test]
fn near_horizon_cold_state_within_metric_round_off_is_cold() {
    let m = KerrBoyerLindquist::new(1.0, -0.9).unwrap();
    let x = [
        0.0,
        0.17669458401838622,
        -0.054798855448448446,
        -1.6196957208103602,
    ];
    let split = m.split(&x);
    let cons = grsph::sph::con2prim::Conserved {
        n_comp: 13390.070777582094,
        s_dn: [-2218.1764662960854, 378.6036049406777, 18793.753864949187],
        e: 1139.3668158015555,
    };
    for eos in [IdealGas { gamma: 5.0 / 3.0 }, IdealGas { gamma: 4.0 / 3.0 }] {
        let prim = con2prim(&eos, &cons, &split, None, &Con2PrimParams::default())
            .unwrap_or_else(|e| panic!("gamma {}: {e}", eos.gamma));
        assert!(prim.cold_limit && prim.u == 0.0 && prim.p == 0.0);
        // W and n as the round trip set them: W = 4640.970096875926, n = 0.7, to the
        // eps W^2 kappa the inputs carry (about 1e-7).
        assert!((prim.lorentz - 4640.970096875926).abs() / 4640.970096875926 < 1e-6);
        assert!((prim.n - 0.7).abs() / 0.7 < 1e-6);
    }
}

/// A guess near the root (as the last step's pressure is in a smooth flow) is where Newton's
/// iteration starts: from a guess within 1e-6 of the root it needs at most four trials (the
/// steps shrink as 1e-6, 1e-12, then below the 4 eps tolerance), against the seven or so it
/// takes from no guess, and it ends at the same root to working precision. Iteration counts are deterministic, so this is not a timing test.
#[test]
fn a_close_guess_converges_in_a_few_newton_steps() {
    let ks = KerrSchild::new(1.0, 0.9).unwrap();
    let eos = IdealGas { gamma: 5.0 / 3.0 };
    let x = event(&ks, 0.9, [0.3, 0.4, 0.1]);
    let split = ks.split(&x);
    for (w, u) in [(1.0f64, 1e-3), (1.5, 0.2), (10.0, 3.0), (100.0, 1e-2)] {
        let vmag = (1.0 - 1.0 / (w * w)).sqrt() / split.gamma_dn[0][0].sqrt();
        let cons = prim2con_w(&eos, &split, [vmag, 0.0, 0.0], w, 0.7, u);
        let p = eos.pressure(0.7, u);
        let params = Con2PrimParams::default();
        let cold = con2prim(&eos, &cons, &split, None, &params).unwrap();
        for g in [1.0 - 1e-6, 1.0 + 1e-6] {
            let warm = con2prim(&eos, &cons, &split, Some(g * p), &params).unwrap();
            assert!(
                warm.iterations <= 4,
                "W = {w}, u = {u}: {} iterations from a guess within 1e-6 (none: {})",
                warm.iterations,
                cold.iterations
            );
            // Both stop at a root of the same f to working precision: f is known to a few eps
            // of P_u (h + ...) ~ P h / u for an ideal gas (u = h - 1 - P / n carries eps h
            // absolute), so P is fixed to about eps h / u relative; allow 16 eps (h / u + 1).
            let h = 1.0 + u + p / 0.7;
            let tol = 16.0 * EPS * (h / u + 1.0) * p;
            assert!(
                (warm.p - cold.p).abs() <= tol,
                "W = {w}, u = {u}: P {} against {} ({} and {} iterations)",
                warm.p,
                cold.p,
                warm.iterations,
                cold.iterations
            );
        }
    }
}
