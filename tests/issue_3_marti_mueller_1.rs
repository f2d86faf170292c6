//! Martí & Müller (2003, Living Rev. Relativ. 6, 7) problem 1 in 1D on Minkowski, through the
//! general-relativistic equations: left n = 10, P = 40/3; right n = 1, P = 1e-6; Gamma = 5/3;
//! run to t = 0.4. It must finish without NaN, negative pressure or negative internal energy,
//! and conserve sum nu S_x and sum nu e to round-off (SSP-RK3 preserves linear invariants of a
//! right-hand side whose sums vanish). The run is deterministic (thread-count independent), so
//! its L1 errors against the exact solution and its shell density are asserted at today's
//! figures plus a margin: 10% on L1, the change that 10% fewer particles would make at the
//! first-order convergence shocks allow, so a change to the method that costs more accuracy
//! than that fails here. The validation suite measures convergence; this guards the figures.

use grsph::integrate::{LeapfrogParams, TimestepControl, Workspace, leapfrog, ssp_rk2, ssp_rk3};
use grsph::kernel::CubicSpline;
use grsph::metric::Minkowski;
use grsph::neighbors::BoxDomain;
use grsph::sph::{FullDissipation, IdealGas, Sph, SphParams, State};

#[derive(Clone, Copy, Debug)]
enum Integrator {
    Rk2,
    Rk3,
    Leapfrog,
}

/// Today's figures (550 particles, particle-mean L1 over x in [0.1, 1]): n 0.1121, v 0.0115,
/// P 0.0942 at t = 0.4; shell peak 5.216 against the exact 5.07 (an overshoot of 2.9%).
#[test]
fn marti_mueller_problem_1_runs_to_the_end_and_conserves() {
    let r = run(Integrator::Rk3, 0.4);
    guard(r, [0.1121, 0.0115, 0.0942]);
    // The shell's peak: within twice today's overshoot of the exact 5.07 (a lower peak means
    // a more smeared shell, a higher one a worse post-shock oscillation).
    assert!((r[3] / 5.07 - 1.0).abs() < 0.06, "shell peak {}", r[3]);
}

/// Asserts L1 errors (n, v, P) within 10% of the figures given (see the module doc).
fn guard(r: [f64; 4], today: [f64; 3]) {
    for (k, name) in ["n", "v", "P"].iter().enumerate() {
        assert!(
            r[k] <= 1.1 * today[k],
            "L1({name}) = {:.4} is more than 10% above today's {}",
            r[k],
            today[k]
        );
    }
}

/// The other integrators drive the same system through the start of the problem (the
/// strongest gradients) and keep the linear invariants too: each of their stages adds
/// dt * (rates whose nu-weighted sums vanish).
///
/// Today's L1 figures at t = 0.05 (n, v, P): RK2 0.0599, 0.0085, 0.0723; leapfrog 0.0597,
/// 0.0084, 0.0728.
#[test]
fn marti_mueller_problem_1_start_with_rk2_and_leapfrog() {
    guard(run(Integrator::Rk2, 0.05), [0.0599, 0.0085, 0.0723]);
    guard(run(Integrator::Leapfrog, 0.05), [0.0597, 0.0084, 0.0728]);
}

/// Runs to `t_end`; returns the L1 errors of n, v, P over [0.1, 1] and the shell's peak n.
fn run(integrator: Integrator, t_end: f64) -> [f64; 4] {
    let gamma = 5.0 / 3.0;
    let (n_l, p_l, n_r, p_r) = (10.0, 40.0 / 3.0, 1.0, 1e-6);
    // Equal baryon number: spacing nu / n on each side; the flow region is [0.2, 0.85] at
    // t = 0.4, so particles fill [-0.2, 1.2] and the open edges stay out of it.
    let nu = 0.7 * n_l / 500.0;
    let mut xs = Vec::new();
    let mut x = 0.5 - 0.5 * nu / n_l;
    while x > -0.2 {
        xs.push(x);
        x -= nu / n_l;
    }
    x = 0.5 + 0.5 * nu / n_r;
    while x < 1.2 {
        xs.push(x);
        x += nu / n_r;
    }
    xs.sort_by(f64::total_cmp);
    let n = xs.len();
    let eos = IdealGas { gamma };
    let params = SphParams::default();
    let mut sys = Sph::<_, _, _, FullDissipation, 1>::new(
        Minkowski,
        CubicSpline,
        eos,
        params,
        BoxDomain::open(),
        vec![nu; n],
        params.eta * nu / n_l,
    )
    .unwrap();
    let mut st = State::zeros(n);
    for (a, &xa) in xs.iter().enumerate() {
        st.x[0][a] = xa;
        let (nn, p) = if xa < 0.5 { (n_l, p_l) } else { (n_r, p_r) };
        // At rest: S = 0 and e = 1 + u (eq. 32 with Theta = 1); u from the nominal state.
        st.e[a] = 1.0 + p / ((gamma - 1.0) * nn);
        st.alpha_av[a] = params.dissipation.alpha_max;
    }
    let total = |st: &State, nu: &[f64]| -> (f64, f64) {
        let mut s = (0.0, 0.0);
        for a in 0..st.len() {
            s.0 += nu[a] * st.s_dn[0][a];
            s.1 += nu[a] * st.e[a];
        }
        s
    };
    let (s0, e0) = total(&st, &sys.nu);
    let mut ws = Workspace::new(&st);
    let mut rates = State::zeros(n);
    let control = TimestepControl::Adaptive {
        courant: 0.3,
        accel: 0.0,
        max: 0.01,
    };
    let mut t = 0.0;
    // Viscosity acts only between approaching pairs, so F is not smooth in p and the implicit
    // kick's fixed-point iteration need not converge: use the explicit kick-drift-kick.
    let lp = LeapfrogParams {
        implicit: false,
        ..LeapfrogParams::default()
    };
    let mut steps = 0;
    while t < t_end {
        sys.rhs(t, &st, &mut rates).unwrap();
        let dt = control
            .dt(&sys.derived.h, &sys.derived.v_char, &[])
            .min(t_end - t);
        let res = match integrator {
            Integrator::Rk2 => ssp_rk2(&mut sys, t, dt, &mut st, &mut ws),
            Integrator::Rk3 => ssp_rk3(&mut sys, t, dt, &mut st, &mut ws),
            Integrator::Leapfrog => leapfrog(&mut sys, t, dt, &mut st, &mut ws, &lp),
        };
        res.unwrap_or_else(|e| panic!("{integrator:?} step {steps} at t = {t}: {e}"));
        t += dt;
        steps += 1;
        assert!(steps < 100_000, "time step collapsed at t = {t}");
    }
    sys.rhs(t, &st, &mut rates).unwrap();
    let d = &sys.derived;
    for a in 0..n {
        assert!(
            d.p[a].is_finite() && d.p[a] >= 0.0,
            "particle {a}: P = {}",
            d.p[a]
        );
        assert!(
            d.u[a].is_finite() && d.u[a] >= 0.0,
            "particle {a}: u = {}",
            d.u[a]
        );
        assert!(
            st.x[0][a].is_finite() && d.v_up[0][a].abs() < 1.0,
            "particle {a}: v = {}",
            d.v_up[0][a]
        );
    }
    let (s1, e1) = total(&st, &sys.nu);
    let scale_s: f64 = (0..n).map(|a| sys.nu[a] * st.s_dn[0][a].abs()).sum();
    let drift_s = (s1 - s0).abs() / scale_s;
    let drift_e = (e1 - e0).abs() / e0;
    // Shell between contact and shock: the largest rest density right of the interface.
    let shell = (0..n)
        .filter(|&a| st.x[0][a] > 0.55)
        .map(|a| d.n[a])
        .fold(0.0f64, f64::max);
    eprintln!(
        "Marti & Mueller 1 ({integrator:?}, t = {t_end}): {n} particles, {steps} steps, momentum drift {drift_s:e} (of sum nu |S|), \
         energy drift {drift_e:e}, max shell density {shell:.3} (exact 5.07), cold-limit recoveries {}",
        d.cold_limit_count
    );
    // L1 errors against the exact solution (Marti & Mueller 1994) over the particles in [0.1, 1]
    // (the open left edge at -0.2 disturbs x < 0.09 by t = 0.4): particle means.
    let exact = grsph::exact::riemann::solve(
        gamma,
        grsph::exact::riemann::State::normal(n_l, p_l, 0.0),
        grsph::exact::riemann::State::normal(n_r, p_r, 0.0),
    )
    .unwrap();
    let (mut l1n, mut l1v, mut l1p, mut count) = (0.0, 0.0, 0.0, 0.0);
    for a in 0..n {
        let x = st.x[0][a];
        if (0.1..=1.0).contains(&x) {
            let ex = exact.sample((x - 0.5) / t_end);
            l1n += (d.n[a] - ex.n).abs();
            l1v += (d.v_up[0][a] - ex.v).abs();
            l1p += (d.p[a] - ex.p).abs();
            count += 1.0;
        }
    }
    eprintln!(
        "  L1 errors in [0.1, 1]: n {:.4}, v {:.4}, P {:.4}",
        l1n / count,
        l1v / count,
        l1p / count
    );
    // Round-off per step ~ n eps, accumulated over the steps at random: far below 1e-11.
    assert!(
        drift_s < 1e-11 && drift_e < 1e-11,
        "drift S {drift_s:e}, e {drift_e:e}"
    );
    [l1n / count, l1v / count, l1p / count, shell]
}
