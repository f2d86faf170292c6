//! The spacetimes agree where physics says they must, computed from each metric's own components
//! and closed-form derivatives: equatorial circular geodesics, the ISCO and the horizon.

// Exact float comparisons here are deliberate: they assert bitwise-identical results.
#![allow(clippy::float_cmp)]

use grsph_metric::{
    Event, KerrBoyerLindquist, KerrSchild, Metric, OrbitSense, SchwarzschildIsotropic,
    kerr_circular_omega, kerr_isco, kerr_outer_horizon,
};

/// Both angular velocities d phi / dt of circular equatorial geodesics through the point
/// (x0, 0, 0), from the metric alone.
///
/// By axisymmetry the orbit's state at angle phi is the state at phi = 0 rotated, so along it
/// du_x/dtau = -(d phi/dtau) u_y. With u^mu = u^t (1, 0, Omega x0, 0) the x geodesic equation
/// du_x/dtau = (1/2) d_x g_{ab} u^a u^b becomes c2 Omega^2 + c1 Omega + c0 = 0 with
/// c2 = x0 g_yy + (x0^2 / 2) d_x g_yy, c1 = g_ty + x0 d_x g_ty, c0 = (1/2) d_x g_tt.
/// Returns the roots (smaller, larger).
fn circular_omegas<M: Metric>(metric: &M, x0: f64) -> (f64, f64) {
    let x: Event = [0.0, x0, 0.0, 0.0];
    let g = metric.g_dn(&x);
    let dgx = metric.derivs(&x).dg_dx[0];
    let c2 = x0 * g[2][2] + 0.5 * x0 * x0 * dgx[2][2];
    let c1 = g[0][2] + x0 * dgx[0][2];
    let c0 = 0.5 * dgx[0][0];
    let disc = (c1 * c1 - 4.0 * c2 * c0).sqrt();
    // Stable quadratic formula: no cancellation between -c1 and disc.
    let qq = -0.5 * (c1 + c1.signum() * disc);
    let (w1, w2) = (qq / c2, c0 / qq);
    (w1.min(w2), w1.max(w2))
}

/// Specific energy E = -u_t of the circular orbit of angular velocity `omega` through (x0, 0, 0):
/// u^t = 1 / sqrt(-(g_tt + 2 Omega x0 g_ty + Omega^2 x0^2 g_yy)), u_t = u^t (g_tt + Omega x0 g_ty).
fn circular_energy<M: Metric>(metric: &M, x0: f64, omega: f64) -> f64 {
    let g = metric.g_dn(&[0.0, x0, 0.0, 0.0]);
    let v = omega * x0;
    let ut = 1.0 / (-(g[0][0] + 2.0 * v * g[0][2] + v * v * g[2][2])).sqrt();
    -ut * (g[0][0] + v * g[0][2])
}

fn pick(omegas: (f64, f64), sign: f64) -> f64 {
    if sign > 0.0 { omegas.1 } else { omegas.0 }
}

/// x0 of the equatorial point of Boyer-Lindquist radius r in either Kerr form.
fn kerr_x0(a: f64, r: f64) -> f64 {
    (r * r + a * a).sqrt()
}

/// Golden-section minimisation of a unimodal function on [lo, hi]. The location of a smooth
/// minimum is only determined to about sqrt(eps) relative, whatever the method.
fn golden_min(mut lo: f64, mut hi: f64, f: impl Fn(f64) -> f64) -> f64 {
    let phi = 0.5 * (5f64.sqrt() - 1.0);
    let (mut c, mut d) = (hi - phi * (hi - lo), lo + phi * (hi - lo));
    let (mut fc, mut fd) = (f(c), f(d));
    while hi - lo > 1e-12 * hi {
        if fc < fd {
            hi = d;
            d = c;
            fd = fc;
            c = hi - phi * (hi - lo);
            fc = f(c);
        } else {
            lo = c;
            c = d;
            fc = fd;
            d = lo + phi * (hi - lo);
            fd = f(d);
        }
    }
    0.5 * (lo + hi)
}

/// The ISCO is the minimum of E(r) along circular orbits (Bardeen, Press & Teukolsky 1972).
fn isco_from_metric<M: Metric>(
    metric: &M,
    x0_of_r: impl Fn(f64) -> f64,
    sign: f64,
    guess: f64,
) -> f64 {
    golden_min(0.8 * guess, 1.5 * guess, |r| {
        let x0 = x0_of_r(r);
        circular_energy(metric, x0, pick(circular_omegas(metric, x0), sign))
    })
}

const SPINS: [f64; 4] = [0.0, 0.5, 0.9, -0.9];

#[test]
fn kerr_circular_orbits_match_bardeen_press_teukolsky_in_both_forms() {
    for a in SPINS {
        let ks = KerrSchild::new(1.0, a).unwrap();
        let bl = KerrBoyerLindquist::new(1.0, a).unwrap();
        for sense in [OrbitSense::Prograde, OrbitSense::Retrograde] {
            let sign = sense.omega_sign(a);
            // Outside the photon orbit of either sense (at most 4M for |a| <= 0.9).
            for r in [4.5, 6.0, 10.0, 20.0, 100.0] {
                let exact = kerr_circular_omega(1.0, a, r, sense);
                let x0 = kerr_x0(a, r);
                let w_ks = pick(circular_omegas(&ks, x0), sign);
                let w_bl = pick(circular_omegas(&bl, x0), sign);
                // A well-separated root of a quadratic with round-off-accurate coefficients.
                for (form, w) in [("Kerr-Schild", w_ks), ("Boyer-Lindquist", w_bl)] {
                    assert!(
                        (w - exact).abs() <= 1e-12 * exact.abs(),
                        "{form} a = {a} {sense:?} r = {r}: Omega = {w}, exact {exact}"
                    );
                }
            }
        }
    }
}

#[test]
fn isotropic_schwarzschild_circular_orbits_are_keplerian_in_areal_radius() {
    let m = 1.0;
    let iso = SchwarzschildIsotropic::new(m).unwrap();
    for r in [4.0, 6.0, 10.0, 20.0, 100.0] {
        let big_r = iso.isotropic_radius(r);
        assert!((iso.areal_radius(big_r) - r).abs() < 1e-13 * r);
        let (lo, hi) = circular_omegas(&iso, big_r);
        let exact = kerr_circular_omega(m, 0.0, r, OrbitSense::Prograde);
        assert!(
            (hi - exact).abs() <= 1e-12 * exact,
            "r = {r}: {hi} vs {exact}"
        );
        assert!(
            (lo + exact).abs() <= 1e-12 * exact,
            "r = {r}: {lo} vs {}",
            -exact
        );
    }
}

#[test]
fn isco_agrees_between_forms_and_with_bardeen_press_teukolsky() {
    // The minimum of E(r) is located to ~sqrt(eps) ~ 1.5e-8 relative (E is quadratic there);
    // 1e-6 leaves room for the curvature of E, well below any physical difference.
    let tol = 1e-6;
    for a in SPINS {
        let ks = KerrSchild::new(1.0, a).unwrap();
        let bl = KerrBoyerLindquist::new(1.0, a).unwrap();
        for sense in [OrbitSense::Prograde, OrbitSense::Retrograde] {
            let sign = sense.omega_sign(a);
            let exact = kerr_isco(1.0, a, sense);
            let r_ks = isco_from_metric(&ks, |r| kerr_x0(a, r), sign, exact);
            let r_bl = isco_from_metric(&bl, |r| kerr_x0(a, r), sign, exact);
            assert!(
                (r_ks - exact).abs() < tol * exact,
                "KS a = {a} {sense:?}: {r_ks} vs {exact}"
            );
            assert!(
                (r_bl - exact).abs() < tol * exact,
                "BL a = {a} {sense:?}: {r_bl} vs {exact}"
            );
        }
    }
    let iso = SchwarzschildIsotropic::new(1.0).unwrap();
    let big_r = isco_from_metric(&iso, |r| r, 1.0, iso.isotropic_radius(6.0));
    let r_areal = iso.areal_radius(big_r);
    assert!(
        (r_areal - 6.0).abs() < tol * 6.0,
        "isotropic ISCO at areal r = {r_areal}"
    );
    // The literature values quoted by Bardeen, Press & Teukolsky (1972) to four decimals.
    assert!((kerr_isco(1.0, 0.9, OrbitSense::Prograde) - 2.3209).abs() < 5e-5);
    assert!((kerr_isco(1.0, 0.9, OrbitSense::Retrograde) - 8.7174).abs() < 5e-5);
}

/// Bisection for a sign change of `f` on [lo, hi].
fn bisect(mut lo: f64, mut hi: f64, f: impl Fn(f64) -> f64) -> f64 {
    let flo = f(lo);
    assert!(flo * f(hi) < 0.0, "no sign change on [{lo}, {hi}]");
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if (f(mid) > 0.0) == (flo > 0.0) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

#[test]
fn horizons_agree_between_forms() {
    for a in SPINS {
        let ks = KerrSchild::new(1.0, a).unwrap();
        let bl = KerrBoyerLindquist::new(1.0, a).unwrap();
        let r_plus = kerr_outer_horizon(1.0, a);
        assert_eq!(ks.horizon().unwrap().radius, r_plus);
        assert_eq!(bl.horizon().unwrap().radius, r_plus);
        let r_minus = 1.0 - (1.0 - a * a).sqrt();
        let lo = 0.5 * (r_plus + r_minus) + 1e-3;
        // On the polar axis (x = y = 0, z = r) the gradient of r is (0, 0, 1), so the surface
        // r = const is null where g^{mu nu} d_mu r d_nu r = g^zz vanishes. In Kerr-Schild this is
        // read off a metric that is regular across the horizon.
        let r_ks = bisect(lo, 2.0 * r_plus, |r| ks.g_up(&[0.0, 0.0, 0.0, r])[3][3]);
        // Boyer-Lindquist: alpha^2 = -1 / g^tt changes sign at Delta = 0, probed in the
        // equatorial plane where the lapse formula is evaluated across the horizon.
        let r_bl = bisect(lo, 2.0 * r_plus, |r| {
            -1.0 / bl.g_up(&[0.0, kerr_x0(a, r), 0.0, 0.0])[0][0]
        });
        // Bisection to machine precision of a simple root: a few ulp of r_+ (round-off of Delta
        // near its root is eps r^2, i.e. an r error of eps r^2 / |Delta'(r_+)|).
        for (form, r) in [("Kerr-Schild", r_ks), ("Boyer-Lindquist", r_bl)] {
            assert!(
                (r - r_plus).abs() < 1e-12,
                "{form} a = {a}: horizon at {r}, expected {r_plus}"
            );
        }
    }
    let iso = SchwarzschildIsotropic::new(1.0).unwrap();
    let big_r = iso.horizon().unwrap().radius;
    assert_eq!(iso.areal_radius(big_r), 2.0);
    // The lapse vanishes at the isotropic horizon.
    assert!(iso.g_dn(&[0.0, big_r, 0.0, 0.0])[0][0].abs() < 1e-15);
    assert!(iso.split(&[0.0, 1.001 * big_r, 0.0, 0.0]).alpha > 0.0);
}

#[test]
fn invalid_parameters_and_events_are_errors_that_name_the_value() {
    let e = KerrSchild::new(1.0, 1.0).unwrap_err().to_string();
    assert!(e.contains("spin") && e.contains('1'), "{e}");
    let e = KerrBoyerLindquist::new(-1.0, 0.0).unwrap_err().to_string();
    assert!(e.contains("mass") && e.contains("-1"), "{e}");
    let e = SchwarzschildIsotropic::new(f64::NAN)
        .unwrap_err()
        .to_string();
    assert!(e.contains("NaN"), "{e}");
    let bl = KerrBoyerLindquist::new(1.0, 0.9).unwrap();
    let e = bl
        .check_event(&[0.0, 1.2, 0.0, 0.0])
        .unwrap_err()
        .to_string();
    assert!(e.contains("horizon"), "{e}");
    let ks = KerrSchild::new(1.0, 0.9).unwrap();
    assert!(
        ks.check_event(&[0.0, 1.2, 0.0, 0.0]).is_ok(),
        "Kerr-Schild covers the horizon"
    );
    assert!(ks.is_inside_horizon(&[1.2, 0.0, 0.0], 1.0));
    let e = ks
        .check_event(&[0.0, f64::INFINITY, 0.0, 0.0])
        .unwrap_err()
        .to_string();
    assert!(e.contains("x = inf"), "{e}");
    let flrw = grsph_metric::Flrw::new(1.0, 0.5).unwrap();
    let e = flrw
        .check_event(&[-1.0, 0.0, 0.0, 0.0])
        .unwrap_err()
        .to_string();
    assert!(e.contains("t = -1"), "{e}");
}
