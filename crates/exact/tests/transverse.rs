//! The Riemann solver with tangential velocities (Pons, Martí & Müller 2000), checked by
//! the integral form of the conservation laws: at t = 1 the totals of D, S_x, S_y and
//! tau + D over [-L, L] must equal the initial totals plus the net flux F(L) - F(R) through
//! the ends. Every wave speed, intermediate state and the fan profile enter this sum, so a
//! wrong invariant or ODE shows up as a mismatch.

use grsph_exact::riemann::{Solution, State, Wave, solve};

const G: f64 = 5.0 / 3.0;

fn conserved(s: &State) -> [f64; 4] {
    let w = s.lorentz();
    let h = 1.0 + G * s.p / ((G - 1.0) * s.n);
    let rhw2 = s.n * h * w * w;
    [s.n * w, rhw2 * s.v, rhw2 * s.vt, rhw2 - s.p]
}

fn flux(s: &State) -> [f64; 4] {
    let u = conserved(s);
    [u[0] * s.v, u[1] * s.v + s.p, u[2] * s.v, u[1]]
}

/// Integral of the conserved variables over [-1, 1] at t = 1, composite Simpson between the
/// solution's break points (the integrand is smooth between them).
fn totals(sol: &Solution) -> [f64; 4] {
    let mut cuts = vec![-1.0, 1.0, sol.v_star];
    for w in [sol.left_wave, sol.right_wave] {
        match w {
            Wave::Shock { speed } => cuts.push(speed),
            Wave::Rarefaction { head, tail } => cuts.extend([head, tail]),
        }
    }
    cuts.sort_by(f64::total_cmp);
    let mut sum = [0.0; 4];
    for pair in cuts.windows(2) {
        let (a, b) = (pair[0], pair[1]);
        let m: usize = 400;
        let hstep = (b - a) / m as f64;
        for k in 0..=m {
            // Sample just inside the interval at its ends.
            let x = (a + k as f64 * hstep).clamp(a + 1e-12, b - 1e-12);
            let wgt = if k == 0 || k == m {
                1.0
            } else if k % 2 == 1 {
                4.0
            } else {
                2.0
            };
            let u = conserved(&sol.sample(x));
            for c in 0..4 {
                sum[c] += wgt * hstep / 3.0 * u[c];
            }
        }
    }
    sum
}

fn check(left: State, right: State) {
    let sol = solve(G, left, right).unwrap();
    let got = totals(&sol);
    let (ul, ur, fl, fr) = (
        conserved(&left),
        conserved(&right),
        flux(&left),
        flux(&right),
    );
    for c in 0..4 {
        let want = ul[c] + ur[c] + fl[c] - fr[c];
        let scale = ul[c].abs() + ur[c].abs() + fl[c].abs() + fr[c].abs();
        // Simpson with 400 panels per smooth piece and the RK4 fan integration: errors well
        // below 1e-7 of the totals; a wrong invariant or wave speed gives O(1e-2) or more.
        assert!(
            (got[c] - want).abs() <= 1e-7 * scale,
            "component {c}: {} vs {} (left {left:?}, right {right:?})",
            got[c],
            want
        );
    }
}

#[test]
fn conservation_holds_without_tangential_velocity() {
    check(
        State::normal(10.0, 40.0 / 3.0, 0.0),
        State::normal(1.0, 1e-6, 0.0),
    );
    check(
        State::normal(1.0, 1000.0, 0.0),
        State::normal(1.0, 0.01, 0.0),
    );
}

#[test]
fn conservation_holds_with_tangential_velocity() {
    let t = |n, p, v, vt| State { n, p, v, vt };
    // Pons et al. (2000): the strong blast wave with tangential velocity on either side.
    check(t(1.0, 1000.0, 0.0, 0.0), t(1.0, 0.01, 0.0, 0.9));
    check(t(1.0, 1000.0, 0.0, 0.9), t(1.0, 0.01, 0.0, 0.0));
    check(t(1.0, 1000.0, 0.0, 0.9), t(1.0, 0.01, 0.0, 0.9));
    // Martí & Müller problem 1 with tangential velocities, and a two-shock case.
    check(t(10.0, 40.0 / 3.0, 0.0, 0.5), t(1.0, 1e-6, 0.0, 0.5));
    check(t(1.0, 10.0, 0.5, -0.3), t(0.5, 1.0, -0.3, 0.6));
}

#[test]
fn tangential_ode_reduces_to_the_closed_form_rarefaction() {
    // A tangential velocity of 1e-9 changes the normal-velocity profile only at O(vt^2):
    // the ODE path must agree with the closed form to the RK4 error.
    let s0 = solve(
        G,
        State::normal(10.0, 40.0 / 3.0, 0.0),
        State::normal(1.0, 1e-6, 0.0),
    )
    .unwrap();
    let s1 = solve(
        G,
        State {
            vt: 1e-9,
            ..State::normal(10.0, 40.0 / 3.0, 0.0)
        },
        State::normal(1.0, 1e-6, 0.0),
    )
    .unwrap();
    assert!((s0.p_star - s1.p_star).abs() < 1e-10 * s0.p_star);
    for xi in [-0.5, -0.3, 0.0, 0.3, 0.6] {
        let (a, b) = (s0.sample(xi), s1.sample(xi));
        assert!((a.v - b.v).abs() < 1e-10, "xi = {xi}: v {} vs {}", a.v, b.v);
        assert!(
            (a.p - b.p).abs() < 1e-9 * a.p,
            "xi = {xi}: p {} vs {}",
            a.p,
            b.p
        );
    }
}

#[test]
fn tangential_velocity_slows_the_blast_wave() {
    // Pons et al. (2000): tangential velocity in the left state raises its inertia
    // (h W^2), so the blast wave becomes slower and the shell moves with smaller v*.
    let s0 = solve(
        G,
        State::normal(1.0, 1000.0, 0.0),
        State::normal(1.0, 0.01, 0.0),
    )
    .unwrap();
    let s9 = solve(
        G,
        State {
            vt: 0.9,
            ..State::normal(1.0, 1000.0, 0.0)
        },
        State::normal(1.0, 0.01, 0.0),
    )
    .unwrap();
    assert!(s9.v_star < s0.v_star, "{} vs {}", s9.v_star, s0.v_star);
    eprintln!(
        "v* = {} (vt_L = 0) vs {} (vt_L = 0.9); p* {} vs {}",
        s0.v_star, s9.v_star, s0.p_star, s9.p_star
    );
}
