//! Checks of the non-Riemann reference solutions against independent results.

use grsph_exact::michel::Michel;
use grsph_exact::orbits::{EquatorialOrbit, circular_omega, isco};
use grsph_exact::wall::WallShock;
use std::f64::consts::PI;

/// Complete elliptic integral of the first kind K(m), m = k^2, by the arithmetic-geometric mean.
fn ellip_k(m: f64) -> f64 {
    let (mut a, mut b) = (1.0, (1.0 - m).sqrt());
    for _ in 0..40 {
        (a, b) = (0.5 * (a + b), (a * b).sqrt());
    }
    PI / (2.0 * a)
}

#[test]
fn schwarzschild_periastron_advance_matches_the_elliptic_integral() {
    // Cutler, Kennefick & Poisson (1994, Phys. Rev. D 50, 3816, eq. 2.9): over one radial
    // period Delta phi = 4 sqrt(p / (p - 6 + 2e)) K(4e / (p - 6 + 2e)) (M = 1).
    for (r0, f) in [(10.0, 0.95), (20.0, 0.8), (12.0, 0.97)] {
        let o = EquatorialOrbit::from_turning_point(1.0, 0.0, r0, f * circular_omega(1.0, 0.0, r0))
            .unwrap();
        let grsph_exact::orbits::OrbitShape { p, e } = o.shape();
        let exact = 4.0 * (p / (p - 6.0 + 2.0 * e)).sqrt() * ellip_k(4.0 * e / (p - 6.0 + 2.0 * e));
        let got = o.period_integrals(512).delta_phi;
        // Both are accurate to round-off (spectral trapezoid, AGM).
        assert!(
            (got - exact).abs() < 1e-11 * exact,
            "r0 = {r0}: {got} vs {exact}"
        );
    }
}

#[test]
fn nearly_circular_kerr_orbits_precess_at_the_epicyclic_rate() {
    // For e -> 0, Delta phi -> 2 pi Omega / kappa with the radial epicyclic frequency
    // kappa^2 = Omega^2 (1 - 6M/r + 8 a M^(1/2) / r^(3/2) - 3 a^2 / r^2) (Kato 1990; Okazaki et
    // al. 1987). Starting omega a fraction d below circular, Delta phi = exact + c d + O(d^2)
    // (the orbit's mean radius moves by O(d)); Richardson extrapolation from d = 1e-5 and
    // 5e-6 leaves O(1e-9) (the cubic-root cancellation costs about 1e-16 / d = 1e-11).
    for (a, r) in [(0.9, 10.0), (-0.9, 12.0), (0.5, 8.0)] {
        let om = circular_omega(1.0, a, r);
        let dphi = |d: f64| {
            EquatorialOrbit::from_turning_point(1.0, a, r, om * (1.0 - d))
                .unwrap()
                .period_integrals(512)
                .delta_phi
        };
        let got = 2.0 * dphi(5e-6) - dphi(1e-5);
        let kappa2 = om * om * (1.0 - 6.0 / r + 8.0 * a / r.powf(1.5) - 3.0 * a * a / (r * r));
        let want = 2.0 * PI * om / kappa2.sqrt();
        assert!(
            (got / want - 1.0).abs() < 1e-7,
            "a = {a}, r = {r}: {got} vs {want}"
        );
    }
}

#[test]
fn isco_matches_bardeen_press_teukolsky() {
    // Values quoted in docs/equations.md, section 1.8 (BPT 1972), to their four decimals.
    for (a, want) in [(0.0, 6.0), (0.9, 2.3209), (-0.9, 8.7174)] {
        assert!(
            (isco(1.0, a) - want).abs() < 5e-5,
            "a = {a}: {}",
            isco(1.0, a)
        );
    }
}

#[test]
fn orbits_that_are_not_bound_and_eccentric_are_rejected() {
    // Faster than circular at r0: r0 is a periastron, not an apoastron.
    assert!(
        EquatorialOrbit::from_turning_point(1.0, 0.0, 10.0, 1.1 * circular_omega(1.0, 0.0, 10.0))
            .is_err()
    );
}

#[test]
fn michel_sonic_point_is_a_double_root() {
    // The sonic conditions (U_c^2 = M/2r_c, c_s^2 = U_c^2/(1 - 3U_c^2)) are what makes the
    // flux and Bernoulli relations touch at r_c: the solution on either side must approach
    // U_c continuously, and a slightly wrong c_s^2 would leave a gap of O(sqrt(error)).
    let m = Michel::new(1.0, 5.0 / 3.0, 8.0, 1.0).unwrap();
    for dr in [1e-3, 1e-4, 1e-5] {
        let (a, b) = (m.at(8.0 - dr), m.at(8.0 + dr));
        // Across r_c, U is smooth with slope O(1): the two sides differ by O(dr).
        assert!(
            (a.u_r - b.u_r).abs() < 20.0 * dr,
            "dr = {dr}: {} vs {}",
            a.u_r,
            b.u_r
        );
        assert!(a.u_r < b.u_r, "inflow accelerates inward");
    }
    // Far out the flow is subsonic and slow; near the horizon supersonic.
    let far = m.at(1000.0);
    assert!(far.u_r.abs() < 0.01 && far.n < m.n_c);
    let near = m.at(2.1);
    assert!(near.u_r.abs() > m.u_c && near.n > m.n_c);
    // Flux and Bernoulli hold at every radius (the root-find's tolerance).
    for r in [2.5, 3.0, 5.0, 20.0, 100.0] {
        let s = m.at(r);
        assert!((s.n * s.u_r.abs() * r * r / m.flux - 1.0).abs() < 1e-12);
    }
}

#[test]
fn wall_shock_satisfies_the_jump_conditions() {
    // Baryon and energy-momentum flux through the shock (rest frame of the wall, cold inflow):
    // n1 W v + n2 * 0 moves into the shocked region at the rate the shock sweeps it:
    // W n1 (v + V_s) = n2 V_s.
    for w in [2.3, 10.0, 1e3, 1e5] {
        let s = WallShock::new(5.0 / 3.0, w, 1.0).unwrap();
        let v = s.inflow_speed();
        let lhs = w * s.n1 * (v + s.shock_speed);
        let rhs = s.n2 * s.shock_speed;
        assert!((lhs / rhs - 1.0).abs() < 1e-12, "W = {w}: {lhs} vs {rhs}");
        // Energy: W^2 n1 (v + V_s) = (n2 h2 - P2) V_s with h2 = 1 + Gamma u2, cold inflow h1 = 1.
        let h2 = 1.0 + s.gamma * s.u2;
        let lhs_e = w * w * s.n1 * (v + s.shock_speed);
        let rhs_e = (s.n2 * h2 - s.p2) * s.shock_speed;
        assert!(
            (lhs_e / rhs_e - 1.0).abs() < 1e-10,
            "W = {w}: {lhs_e} vs {rhs_e}"
        );
    }
}

/// Two cold streams colliding at equal pressure are a two-shock Riemann problem whose star state
/// is the wall shock's post-shock state (the symmetry plane is the wall). This case once returned
/// p* = p_L with two "rarefactions": the jump conditions are 0/0 at p = p_L, where the solver's
/// first bracket test evaluated them.
#[test]
fn colliding_streams_give_the_wall_shock_state() {
    use grsph_exact::riemann::{State, Wave, solve};
    for w in [10.0, 1e3] {
        let gamma = 5.0 / 3.0;
        let v = (1.0f64 - 1.0 / (w * w)).sqrt();
        let p1 = 1e-10;
        let left = State::normal(1.0, p1, v);
        let right = State::normal(1.0, p1, -v);
        let s = solve(gamma, left, right).unwrap();
        let wall = WallShock::new(gamma, w, 1.0).unwrap();
        // The wall solution is for cold inflow (p1 = 0): the streams' enthalpy h1 - 1 =
        // Gamma p1 / ((Gamma - 1) n1) = 2.5e-10 changes the post-shock state by about that much.
        let rel = |a: f64, b: f64| (a - b).abs() / b.abs();
        let tol = 1e-8;
        assert!(
            rel(s.p_star, wall.p2) < tol,
            "W = {w}: p* {} against {}",
            s.p_star,
            wall.p2
        );
        assert!(
            rel(s.n_left_star, wall.n2) < tol,
            "W = {w}: n* {}",
            s.n_left_star
        );
        assert!(rel(s.n_right_star, wall.n2) < tol);
        assert!(s.v_star.abs() < 1e-12, "W = {w}: v* = {}", s.v_star);
        match (s.left_wave, s.right_wave) {
            (Wave::Shock { speed: l }, Wave::Shock { speed: r }) => {
                assert!(rel(r, wall.shock_speed) < tol && rel(-l, wall.shock_speed) < tol);
            }
            other => panic!("W = {w}: expected two shocks, got {other:?}"),
        }
    }
}

/// Inputs outside a solution's range are errors naming the argument, not NaN or negative
/// entries (a wall shock at gamma = 0.5 had a NaN speed; Michel at r_c = 3M a negative K).
#[test]
fn out_of_range_inputs_are_named_errors() {
    use grsph_exact::michel::Michel;
    use grsph_exact::wall::WallShock;
    for (e, what) in [
        (WallShock::new(0.5, 2.0, 1.0).unwrap_err(), "gamma"),
        (WallShock::new(5.0 / 3.0, 0.5, 1.0).unwrap_err(), "w"),
        (WallShock::new(5.0 / 3.0, 2.0, -1.0).unwrap_err(), "n1"),
        (Michel::new(1.0, 5.0 / 3.0, 3.0, 1.0).unwrap_err(), "r_c"),
        (Michel::new(1.0, 2.5, 8.0, 1.0).unwrap_err(), "gamma"),
        (Michel::new(1.0, 5.0 / 3.0, 8.0, 0.0).unwrap_err(), "n_c"),
        (Michel::new(-1.0, 5.0 / 3.0, 8.0, 1.0).unwrap_err(), "m"),
    ] {
        assert_eq!(e.what, what, "{e}");
        assert!(e.to_string().starts_with(what), "{e}");
    }
}

/// The preset is the validation suite's wall shock: cold gas of n = 1 at Gamma = 5/3.
#[test]
fn the_standard_wall_shock_is_cold_unit_density_gas_at_five_thirds() {
    for w in [2.3, 10.0, 1e5] {
        assert_eq!(
            WallShock::standard(w).unwrap(),
            WallShock::new(5.0 / 3.0, w, 1.0).unwrap()
        );
    }
}
