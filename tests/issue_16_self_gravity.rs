//! Newtonian self-gravity of the fluid (`Sph::set_self_gravity`, crates/sph-gr/src/self_gravity.rs):
//! the cold collapse of a uniform sphere against the exact free-fall solution, momentum and
//! energy, and the pass running only when asked for.

use crate::common::{Prim, build};
use grsph::integrate::{Workspace, ssp_rk3};
use grsph::kernel::CubicSpline;
use grsph::metric::Minkowski;
use grsph::sph::{Ideal, IdealGas, Sph, SphParams, State};

type System = Sph<Minkowski, CubicSpline, IdealGas, Ideal, 3>;

/// A cold (u = 2e-8: pressure forces at the surface 1e-3 of gravity), resting uniform sphere of radius 1 and mass `mass` on a cubic lattice of
/// spacing `a` (G = 1), with self-gravity at opening angle `theta`.
fn sphere(a: f64, mass: f64, theta: f64) -> (System, State) {
    let k = (1.0 / a).ceil() as i64;
    let mut pos = Vec::new();
    for i in -k..=k {
        for j in -k..=k {
            for l in -k..=k {
                let p = [
                    (i as f64 + 0.5) * a,
                    (j as f64 + 0.5) * a,
                    (l as f64 + 0.5) * a,
                ];
                if p[0] * p[0] + p[1] * p[1] + p[2] * p[2] < 1.0 {
                    pos.push(p);
                }
            }
        }
    }
    let n = pos.len();
    let prim = vec![
        Prim {
            dir: [1.0, 0.0, 0.0],
            w: 1.0,
            // The first stage of each step from rest adds the momentum F dt but no work (its
            // velocity is the stage's start's), so its state lacks (F dt)^2 / 2 of kinetic
            // energy (docs/multid-shocks.md, the cold start): u must stay well above it (at
            // 280 steps to 0.7 t_ff at most 4e-9, while u grows to 7e-8 by compression).
            u: 2e-8,
        };
        n
    ];
    let params = SphParams::default();
    let (mut sys, st) = build::<_, _, _, Ideal, 3>(
        Minkowski,
        CubicSpline,
        IdealGas { gamma: 5.0 / 3.0 },
        params,
        &pos,
        vec![mass / n as f64; n],
        &prim,
        params.eta * a,
    );
    sys.set_self_gravity(Some(theta)).unwrap();
    (sys, st)
}

/// Mass-weighted rms distance from the centre of mass.
fn rms_radius(sys: &System, st: &State) -> f64 {
    let m: f64 = sys.nu.iter().sum();
    let c: [f64; 3] =
        core::array::from_fn(|k| (0..st.len()).map(|a| sys.nu[a] * st.x[k][a]).sum::<f64>() / m);
    let r2: f64 = (0..st.len())
        .map(|a| sys.nu[a] * (0..3).map(|k| (st.x[k][a] - c[k]).powi(2)).sum::<f64>())
        .sum();
    (r2 / m).sqrt()
}

/// R(t) / R(0) of a pressureless uniform sphere: R = R0 cos^2(eta) with
/// t = t_ff (eta + sin eta cos eta) / (pi / 2) (every shell falls in the same time
/// t_ff = (pi / 2) sqrt(R0^3 / (2 G M))).
fn free_fall_ratio(t_over_tff: f64) -> f64 {
    let target = t_over_tff * std::f64::consts::FRAC_PI_2;
    let (mut lo, mut hi) = (0.0f64, std::f64::consts::FRAC_PI_2);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if mid + mid.sin() * mid.cos() < target {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    (0.5 * (lo + hi)).cos().powi(2)
}

#[test]
fn a_cold_uniform_sphere_collapses_on_the_free_fall_curve() {
    // M = 1e-4 in units of R: G M / R = 1e-4, a Newtonian collapse (v at most 0.02 by
    // 0.7 t_ff), so the relativistic corrections are of order v^2 = 4e-4 of the motion.
    let mass: f64 = 1e-4;
    let t_ff = std::f64::consts::FRAC_PI_2 * (1.0 / (2.0 * mass)).sqrt();
    let mut errs = Vec::new();
    for a in [0.2, 0.1] {
        let (mut sys, mut st) = sphere(a, mass, 0.5);
        let r0 = rms_radius(&sys, &st);
        let steps = 280u32;
        let dt = 0.7 * t_ff / f64::from(steps);
        let mut ws = Workspace::new(&st);
        for k in 0..steps {
            ssp_rk3(&mut sys, f64::from(k) * dt, dt, &mut st, &mut ws).unwrap();
        }
        let ratio = rms_radius(&sys, &st) / r0;
        let exact = free_fall_ratio(0.7);
        eprintln!(
            "a = {a} ({} particles): R_rms(0.7 t_ff) / R_rms(0) = {ratio:.5}, exact {exact:.5}",
            st.len()
        );
        errs.push((ratio - exact).abs() / (1.0 - exact));
    }
    // Relative to the distance fallen (1 - R/R0 = 0.34 at 0.7 t_ff): the softened field near
    // the surface is weaker than the point masses' and the lattice's staircase surface
    // perturbs it, both vanishing with a / R. Measured: 0.092 at a = 0.2, 0.019 at 0.1 (order
    // 2.3). At least first order, and below a / R at the finer.
    eprintln!("errors relative to the fall: {errs:?}");
    assert!(errs[1] < errs[0] / 2.0, "{errs:?}");
    assert!(errs[1] < 0.1, "{errs:?}");
}

#[test]
fn direct_summation_conserves_momentum_and_energy_follows_the_work() {
    // A resting sphere that starts to fall, with direct summation (theta = 0): pairwise
    // antisymmetric forces keep sum nu S_i at round-off, and the total sum nu e + W_grav
    // changes only by the integrator's error.
    let mass: f64 = 1e-4;
    let t_ff = std::f64::consts::FRAC_PI_2 * (1.0 / (2.0 * mass)).sqrt();
    let (mut sys, mut st) = sphere(0.2, mass, 0.0);
    let mut rates = State::zeros(st.len());
    sys.rhs(0.0, &st, &mut rates).unwrap();
    let total = |sys: &System, st: &State| -> (f64, [f64; 3], f64) {
        let e: f64 = (0..st.len()).map(|a| sys.nu[a] * st.e[a]).sum();
        let p: [f64; 3] =
            core::array::from_fn(|k| (0..st.len()).map(|a| sys.nu[a] * st.s_dn[k][a]).sum());
        (e, p, sys.gravitational_energy())
    };
    let (e0, _, w0) = total(&sys, &st);
    let steps = 120u32;
    let dt = 0.3 * t_ff / f64::from(steps);
    let mut ws = Workspace::new(&st);
    let mut p_scale = 0.0f64;
    for k in 0..steps {
        ssp_rk3(&mut sys, f64::from(k) * dt, dt, &mut st, &mut ws).unwrap();
        p_scale = p_scale.max(
            (0..st.len())
                .map(|a| sys.nu[a] * st.s_dn[0][a].abs())
                .sum::<f64>(),
        );
    }
    sys.rhs(0.3 * t_ff, &st, &mut rates).unwrap();
    let (e1, p1, w1) = total(&sys, &st);
    let kinetic = e1 - e0;
    eprintln!(
        "kinetic gain {kinetic:.4e}, potential change {:.4e}, total change {:.3e}; momentum {p1:?} \
         against sum nu |S_x| {p_scale:.3e}",
        w1 - w0,
        kinetic + w1 - w0
    );
    // Round-off of e (about 1) at 1e-16 per particle, summed: far below the gain (1e-9).
    for k in 0..3 {
        assert!(
            p1[k].abs() < 1e-12 * p_scale,
            "momentum {p1:?} of {p_scale:e}"
        );
    }
    assert!(
        kinetic > 0.0 && w1 < w0,
        "the sphere falls: {kinetic:e}, {w0:e} -> {w1:e}"
    );
    // With the grad-h (zeta) term the force is minus the gradient of the potential energy at
    // h = h(N(x)), so the work balances it to SSP-RK3's time error: measured 1.4e-8 of the
    // change at 120 steps; 1e-6 bounds it. (Without the term the balance was off by 3.1%.)
    assert!(
        (kinetic + w1 - w0).abs() < 1e-6 * (w1 - w0).abs(),
        "{kinetic:e} against {:e}",
        w1 - w0
    );
}

#[test]
fn the_pass_runs_only_when_asked_for() {
    let (mut sys, st) = sphere(0.3, 1e-4, 0.5);
    let mut rates = State::zeros(st.len());
    let before = grsph::sph::passes::counts().self_gravity;
    sys.rhs(0.0, &st, &mut rates).unwrap();
    assert_eq!(grsph::sph::passes::counts().self_gravity, before + 1);
    sys.set_self_gravity(None).unwrap();
    sys.rhs(0.0, &st, &mut rates).unwrap();
    assert_eq!(grsph::sph::passes::counts().self_gravity, before + 1);
    assert_eq!(sys.gravitational_energy().to_bits(), 0f64.to_bits());
    // Refused: an opening angle outside [0, 1].
    let e = sys.set_self_gravity(Some(1.5)).unwrap_err();
    assert!(e.to_string().contains("opening_angle = 1.5"), "{e}");
}
