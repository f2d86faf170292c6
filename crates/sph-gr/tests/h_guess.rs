//! The h-N iteration's starting guesses (issue 14): each right-hand side starts from the
//! smoothing lengths of the last one carried along its density rate (`Sph::predicted_h`).
//! - The root found does not depend on the guess beyond the iteration's tolerance.
//! - The predicted guesses take fewer Newton iterations per particle in moving steps than the
//!   last evaluation's h as it stands.
//! - A prediction is used once, and `forget_h_rates` turns it off.

use grsph_integrate::{Rhs, TimestepControl, Workspace, ssp_rk3_from};
use grsph_kernel::QuinticSpline;
use grsph_metric::{Metric, Minkowski};
use grsph_neighbors::BoxDomain;
use grsph_sph_gr::con2prim::prim2con;
use grsph_sph_gr::{FullDissipation, IdealGas, Sph, SphError, SphParams, State, passes};
use rand::{RngExt, SeedableRng};

type System = Sph<Minkowski, QuinticSpline, IdealGas, FullDissipation, 3>;

/// A jittered 10^3 lattice in a periodic unit box, random velocities up to 0.3 c on top of a
/// converging flow v_x = -0.3 sin(2 pi x) (so that densities change at first order in dt),
/// M6 at eta = 1 (about 113 neighbours).
fn cloud() -> (System, State) {
    let side = 10;
    let n = side * side * side;
    let dx = 1.0 / side as f64;
    let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(11);
    let mut st = State::zeros(n);
    for a in 0..n {
        let idx = [a % side, (a / side) % side, a / (side * side)];
        for (c, i) in idx.into_iter().enumerate() {
            st.x[c][a] = (i as f64 + 0.5 + 0.2 * (rng.random::<f64>() - 0.5)) * dx;
        }
    }
    let eos = IdealGas { gamma: 5.0 / 3.0 };
    let dom = BoxDomain::new([0.0; 3], [1.0; 3], [true; 3]);
    let params = SphParams {
        eta: 1.0,
        ..SphParams::default()
    };
    let mut sys = Sph::new(
        Minkowski,
        QuinticSpline,
        eos,
        params,
        dom,
        vec![1.0 / n as f64; n],
        dx,
    )
    .unwrap();
    sys.density(&st).unwrap();
    let split = Minkowski.split(&[0.0; 4]);
    for a in 0..n {
        let converging = -0.3 * (2.0 * std::f64::consts::PI * st.x[0][a]).sin();
        let vel = [
            converging + 0.3 * (rng.random::<f64>() - 0.5),
            0.3 * (rng.random::<f64>() - 0.5),
            0.3 * (rng.random::<f64>() - 0.5),
        ];
        let c = prim2con(&eos, &split, vel, sys.derived.n_comp[a], 1.0);
        for k in 0..3 {
            st.s_dn[k][a] = c.s_dn[k];
        }
        st.e[a] = c.e;
        st.alpha_av[a] = 0.5;
    }
    (sys, st)
}

/// The system as an integrator sees it, optionally without the prediction (each evaluation
/// then starts from the last one's h as it stands, as before issue 14).
struct Guessing<'a> {
    sys: &'a mut System,
    predict: bool,
}

impl Rhs<State> for Guessing<'_> {
    type Error = SphError;
    fn eval(&mut self, t: f64, y: &State, dydt: &mut State) -> Result<(), SphError> {
        if !self.predict {
            self.sys.forget_h_rates();
        }
        self.sys.rhs(t, y, dydt)
    }
}

/// Four SSP-RK3 steps; the h-N iterations per solve, over the steps after the first.
fn iterations_per_solve(predict: bool) -> f64 {
    let (mut sys, mut st) = cloud();
    let control = TimestepControl::Adaptive {
        courant: 0.3,
        accel: 0.0,
        max: 1.0,
    };
    let mut out = State::zeros(st.len());
    let mut ws = Workspace::new(&st);
    let mut t = 0.0;
    let mut f = Guessing {
        sys: &mut sys,
        predict,
    };
    f.eval(t, &st, &mut out).unwrap();
    let mut before = passes::PassCounts::default();
    for step in 0..4 {
        if step == 1 {
            before = passes::counts();
        }
        let dt = f.sys.timestep(&out, &control);
        ssp_rk3_from(&mut f, t, dt, &mut st, &mut ws, Some(&out)).unwrap();
        f.sys.wrap_positions(&mut st);
        t += dt;
        f.eval(t, &st, &mut out).unwrap();
    }
    let after = passes::counts();
    (after.h_iterations - before.h_iterations) as f64 / (after.h_solves - before.h_solves) as f64
}

#[test]
fn predicted_guesses_take_fewer_newton_iterations_in_moving_steps() {
    // The counters are per thread: this test runs its passes on its own thread (rayon's
    // workers solve, the calling thread counts).
    let (with, without) = (iterations_per_solve(true), iterations_per_solve(false));
    eprintln!("h-N iterations per solve: {with:.3} predicted, {without:.3} from the last h");
    assert!(
        with < without - 0.2,
        "predicted guesses should save iterations: {with:.3} against {without:.3}"
    );
}

#[test]
fn the_root_does_not_depend_on_the_guess_beyond_the_tolerance() {
    let (mut sys, st) = cloud();
    let root = sys.derived.h.clone();
    let tol = sys.params.h_tol;
    for factor in [0.97, 1.03] {
        sys.derived.h = root.iter().map(|h| h * factor).collect();
        sys.density(&st).unwrap();
        for (a, (&h, &h0)) in sys.derived.h.iter().zip(&root).enumerate() {
            // Each solve stops once its Newton step is below h_tol h; near a simple root the
            // step is the error to first order, so two solves differ by at most 2 h_tol h
            // (3 allows the second-order term).
            assert!(
                (h - h0).abs() <= 3.0 * tol * h0,
                "particle {a}, guess x {factor}: h {h} against {h0}"
            );
        }
    }
}

#[test]
#[allow(clippy::float_cmp)] // the prediction is applied or not: exact comparisons
fn a_prediction_is_used_once_and_can_be_forgotten() {
    let (mut sys, st) = cloud();
    let mut out = State::zeros(st.len());
    sys.rhs(0.0, &st, &mut out).unwrap();
    let h = sys.derived.h.clone();
    // At the time of the evaluation itself the prediction is h.
    assert_eq!(sys.predicted_h(0.0), h);
    let later = sys.predicted_h(0.01);
    let moved = later.iter().zip(&h).filter(|(p, h)| p != h).count();
    assert!(
        moved > h.len() / 2,
        "the converging flow changes most densities"
    );
    // A compressed particle (dN/dt > 0) gets a smaller guess, as eq. 15 says (where the
    // change is above round-off).
    for a in 0..h.len() {
        let dn = sys.derived.dn_dt[a];
        if (0.01 * dn / sys.derived.n_comp[a]).abs() < 1e-12 {
            continue;
        }
        if dn > 0.0 {
            assert!(
                later[a] < h[a],
                "particle {a}: dN/dt {dn} > 0, guess not smaller"
            );
        } else if dn < 0.0 {
            assert!(
                later[a] > h[a],
                "particle {a}: dN/dt {dn} < 0, guess not larger"
            );
        }
    }
    sys.predict_h(0.01);
    assert_eq!(sys.derived.h, later);
    // Used: a second prediction changes nothing.
    sys.predict_h(0.02);
    assert_eq!(sys.derived.h, later);
    // Forgotten: the next evaluation starts from derived.h as it stands.
    sys.rhs(0.0, &st, &mut out).unwrap();
    sys.forget_h_rates();
    let h = sys.derived.h.clone();
    assert_eq!(sys.predicted_h(0.01), h);
}

#[test]
fn too_few_particles_to_fill_a_kernel_are_an_error_saying_so() {
    // Five particles in all (what an accretion radius can leave of a star): M6 in 3D at
    // eta = 1.2 needs more than eta^3 / (h^3 W(0, h)) = 9.9 particles within a kernel for
    // h = eta (nu / N)^(1/D) to have a root, and five have none however far h grows. (A few
    // lone particles beside a larger group do have one: their h grows until it reaches the
    // group.)
    let n = 5;
    let mut st = State::zeros(n);
    for a in 0..n {
        st.x[0][a] = a as f64;
    }
    let dom = BoxDomain::new([-1e4; 3], [1e4; 3], [false; 3]);
    let params = SphParams {
        eta: 1.2,
        ..SphParams::default()
    };
    let mut sys: System = Sph::new(
        Minkowski,
        QuinticSpline,
        IdealGas { gamma: 5.0 / 3.0 },
        params,
        dom,
        vec![1.0; n],
        1.0,
    )
    .unwrap();
    let e = sys.density(&st).unwrap_err();
    let msg = e.to_string();
    assert!(matches!(e, SphError::Density { .. }), "{msg}");
    assert!(msg.contains("h = eta (nu / N)^(1/D)"), "{msg}");
    eprintln!("{msg}");
}
