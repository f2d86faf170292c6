//! Dust limit: with P = 0 and no pair forces, eq. (30) must move particles on geodesics.
//! Compared against an independent geodesic integrator: the Hamiltonian form
//! H = g^{mu nu} p_mu p_nu / 2 in coordinate time, with p_0 from the mass shell and
//! d_i g^{mu nu} by central differences of the closed-form inverse metric (so neither the
//! library's d g_{mu nu} nor eq. (30)'s form is used), integrated by classical RK4.

use grsph::integrate::{Workspace, ssp_rk3};
use grsph::metric::{Event, KerrBoyerLindquist, KerrSchild, Metric, SchwarzschildIsotropic};
use grsph::sph::{Geodesics, State};

/// Hamiltonian right-hand side in coordinate time for (x^i, p_i):
/// p_0 solves g^00 p_0^2 + 2 g^0i p_i p_0 + g^ij p_i p_j = -1 (future-directed root),
/// dx^i/dt = g^{i nu} p_nu / (g^{0 nu} p_nu), dp_i/dt = -(1/2) d_i g^{ab} p_a p_b / (g^{0 nu} p_nu).
fn hamiltonian_rhs<M: Metric>(m: &M, y: &[f64; 6]) -> [f64; 6] {
    let x: Event = [0.0, y[0], y[1], y[2]];
    let p = [y[3], y[4], y[5]];
    let gi = m.g_up(&x);
    let a = gi[0][0];
    let b: f64 = (0..3).map(|i| gi[0][i + 1] * p[i]).sum();
    let c: f64 = (0..3)
        .map(|i| (0..3).map(|j| gi[i + 1][j + 1] * p[i] * p[j]).sum::<f64>())
        .sum::<f64>()
        + 1.0;
    // a p0^2 + 2 b p0 + c = 0 with a < 0; the future-directed root has
    // dt/dlambda = a p0 + b = +sqrt(b^2 - a c) > 0.
    let p0 = (-b + (b * b - a * c).sqrt()) / a;
    let pf = [p0, p[0], p[1], p[2]];
    let up = |mu: usize| (0..4).map(|nu| gi[mu][nu] * pf[nu]).sum::<f64>();
    let dt = up(0);
    let mut out = [0.0; 6];
    for i in 0..3 {
        out[i] = up(i + 1) / dt;
        // Fourth-order central difference of g^{ab}; step 1e-4 r: truncation ~1e-16 r^-1 scale.
        let hstep = 1e-4 * (y[0] * y[0] + y[1] * y[1] + y[2] * y[2]).sqrt();
        let g_at = |s: f64| {
            let mut xx = x;
            xx[i + 1] += s;
            let g = m.g_up(&xx);
            let mut acc = 0.0;
            for al in 0..4 {
                for be in 0..4 {
                    acc += g[al][be] * pf[al] * pf[be];
                }
            }
            acc
        };
        let d = (g_at(-2.0 * hstep) - 8.0 * g_at(-hstep) + 8.0 * g_at(hstep) - g_at(2.0 * hstep))
            / (12.0 * hstep);
        out[i + 3] = -0.5 * d / dt;
    }
    out
}

fn rk4<M: Metric>(m: &M, y: &mut [f64; 6], dt: f64) {
    let add = |a: &[f64; 6], k: &[f64; 6], s: f64| -> [f64; 6] {
        core::array::from_fn(|i| a[i] + s * k[i])
    };
    let k1 = hamiltonian_rhs(m, y);
    let k2 = hamiltonian_rhs(m, &add(y, &k1, 0.5 * dt));
    let k3 = hamiltonian_rhs(m, &add(y, &k2, 0.5 * dt));
    let k4 = hamiltonian_rhs(m, &add(y, &k3, dt));
    for i in 0..6 {
        y[i] += dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
    }
}

/// Evolves the same initial data with both integrators to t_end and returns the largest
/// position difference relative to the radius.
fn compare<M: Metric>(m: M, inits: &[([f64; 3], [f64; 3])], t_end: f64, dt: f64) -> f64 {
    let n = inits.len();
    let mut st = State::zeros(n);
    for (a, (x, s)) in inits.iter().enumerate() {
        for k in 0..3 {
            st.x[k][a] = x[k];
            st.s_dn[k][a] = s[k];
        }
    }
    let mut dust = Geodesics { metric: m };
    let mut ws = Workspace::new(&st);
    let steps = (t_end / dt).round() as usize;
    for k in 0..steps {
        ssp_rk3(&mut dust, k as f64 * dt, dt, &mut st, &mut ws).unwrap();
    }
    let mut worst = 0.0f64;
    for (a, (x, s)) in inits.iter().enumerate() {
        let mut y = [x[0], x[1], x[2], s[0], s[1], s[2]];
        // The reference uses a 4x finer step of a 4th-order method: its error is negligible.
        let fine = dt / 4.0;
        for _ in 0..steps * 4 {
            rk4(&m, &mut y, fine);
        }
        let r = (y[0] * y[0] + y[1] * y[1] + y[2] * y[2]).sqrt();
        for k in 0..3 {
            worst = worst.max((st.x[k][a] - y[k]).abs() / r);
        }
    }
    worst
}

/// Bound, eccentric, inclined orbits at r = 10-12 M with angular momenta U_phi ~ 3.6-3.7 M,
/// below the circular values (3.8-4.0 M) but above the ISCO's 3.46 M: about three orbits in
/// t = 600 M.
const INITS: [([f64; 3], [f64; 3]); 3] = [
    ([10.0, 0.0, 0.0], [0.0, 0.36, 0.03]),
    ([0.0, 12.0, 1.0], [-0.31, 0.0, 0.05]),
    ([-9.0, -6.0, -2.0], [0.186, -0.28, 0.03]),
];

fn check<M: Metric>(m: M) {
    // SSP-RK3's global error is O(dt^3), so the difference from the reference must fall by 8
    // per halving of dt, and Richardson extrapolation must leave no dt-independent floor (a
    // wrong gravity term would show as one). Measured: differences of about 5e-3, 6e-4, 8e-5 of
    // the radius for dt = 0.5, 0.25, 0.125 M on isotropic Schwarzschild (orbits pass within
    // ~6 M), ten times smaller on Kerr.
    let e1 = compare(m, &INITS, 600.0, 0.5);
    let e2 = compare(m, &INITS, 600.0, 0.25);
    let e3 = compare(m, &INITS, 600.0, 0.125);
    for (coarse, fine) in [(e1, e2), (e2, e3)] {
        let ratio = coarse / fine;
        assert!(
            ratio > 7.0 && ratio < 9.0,
            "{}: error ratio {ratio} for dt halved (expect 8)",
            M::NAME
        );
    }
    let floor = (e3 - (e2 - e3) / 7.0).abs();
    assert!(
        floor < 0.1 * e3,
        "{}: dt-independent difference {floor:e} (finest difference {e3:e})",
        M::NAME
    );
}

#[test]
fn dust_follows_geodesics_on_isotropic_schwarzschild() {
    check(SchwarzschildIsotropic::new(1.0).unwrap());
}

#[test]
fn dust_follows_geodesics_on_kerr_schild() {
    check(KerrSchild::new(1.0, 0.9).unwrap());
}

#[test]
fn dust_follows_geodesics_on_boyer_lindquist_kerr() {
    check(KerrBoyerLindquist::new(1.0, 0.6).unwrap());
}
