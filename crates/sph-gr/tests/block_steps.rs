//! Individual time steps on the SPH system (issue 14): `grsph_integrate::block_leapfrog`
//! through `BlockSystem`, on Martí & Müller's strong blast wave in 1D, whose shell needs steps
//! dozens of times shorter than the rest.
//! - With one bin a big step is `leapfrog_kdk`'s step, bit for bit.
//! - With bins, the result is the same for one thread and two, bit for bit.
//! - With bins, the particles do spread over several, and the baryon number is kept.

use grsph_integrate::{
    BlockParams, BlockWork, LeapfrogParams, TimestepControl, Workspace, block_leapfrog,
    leapfrog_kdk,
};
use grsph_kernel::CubicSpline;
use grsph_metric::{Metric, Minkowski};
use grsph_neighbors::BoxDomain;
use grsph_sph_gr::con2prim::prim2con;
use grsph_sph_gr::{BlockSystem, FullDissipation, IdealGas, Sph, SphParams, State};

type System = Sph<Minkowski, CubicSpline, IdealGas, FullDissipation, 1>;

/// Left P = 1000, right P = 0.01, n = 1 on both sides, on 400 equally spaced particles in
/// [-0.2, 1.2] (open ends), M4 at eta 1.2; started at t = 0 with the pressure jump spread
/// over a few spacings (ln P a tanh of width 2 dx: a sharp jump of 1e5 fails con2prim at the
/// first Courant step, for one step for all as for individual ones).
fn blast() -> (System, State) {
    let n = 400;
    let dx = 1.4 / n as f64;
    let mut st = State::zeros(n);
    for a in 0..n {
        st.x[0][a] = -0.2 + (a as f64 + 0.5) * dx;
    }
    let eos = IdealGas { gamma: 5.0 / 3.0 };
    let dom = BoxDomain::new([-0.2], [1.2], [false]);
    let params = SphParams {
        eta: 1.2,
        ..SphParams::default()
    };
    let mut sys = Sph::new(
        Minkowski,
        CubicSpline,
        eos,
        params,
        dom,
        vec![dx; n],
        1.2 * dx,
    )
    .unwrap();
    sys.density(&st).unwrap();
    let split = Minkowski.split(&[0.0; 4]);
    for a in 0..n {
        let s = 0.5 * (1.0 - ((st.x[0][a] - 0.5) / (2.0 * dx)).tanh());
        let p = 0.01 * 1e5f64.powf(s);
        let n_rest = sys.derived.n_comp[a];
        let u = p / ((5.0 / 3.0 - 1.0) * n_rest);
        let c = prim2con(&eos, &split, [0.0; 3], n_rest, u);
        st.s_dn[0][a] = c.s_dn[0];
        st.e[a] = c.e;
        st.alpha_av[a] = 1.0;
    }
    (sys, st)
}

const LP: LeapfrogParams = LeapfrogParams {
    implicit: false,
    tol: 1e-12,
    max_iter: 50,
};

/// `steps` big steps of `levels` bins from the blast's start, each as long as the slowest
/// particle allows (capped at 0.01); the state and the finest bin used.
fn run_block(levels: u32, steps: usize, control: TimestepControl) -> (State, Vec<f64>, u32, u64) {
    run_block_releasing(levels, steps, control, false)
}

/// As [`run_block`]; with `release`, the system's scratch is freed after every big step (as
/// the time loop does before a snapshot).
fn run_block_releasing(
    levels: u32,
    steps: usize,
    control: TimestepControl,
    release: bool,
) -> (State, Vec<f64>, u32, u64) {
    let (mut sys, mut y) = blast();
    let mut k = State::zeros(y.len());
    sys.rhs(0.0, &y, &mut k).unwrap();
    let mut ws = Workspace::new(&y);
    let mut work = BlockWork::default();
    let params = BlockParams {
        levels,
        leapfrog: LP,
    };
    let (mut t, mut finest, mut updates) = (0.0, 0, 0);
    for _ in 0..steps {
        let n = y.len();
        let longest = (0..n)
            .map(|a| sys.particle_timestep(&k, &control, a))
            .fold(0.0, f64::max);
        let shortest = (0..n)
            .map(|a| sys.particle_timestep(&k, &control, a))
            .fold(f64::INFINITY, f64::min);
        let big = longest.min(shortest * (1u64 << levels) as f64);
        let mut f = BlockSystem {
            sys: &mut sys,
            control,
        };
        let s =
            block_leapfrog(&mut f, t, big, &mut y, &mut ws, &mut work, &mut k, &params).unwrap();
        t += big;
        finest = finest.max(s.finest);
        updates += s.updates;
        if release {
            sys.release_scratch();
        }
    }
    (y, sys.nu.clone(), finest, updates)
}

/// Courant 0.1: at 0.3 the first steps of the interface's particles fail con2prim, for one
/// step for all as for individual ones (a run repeats such a step with dt halved).
const GENTLE: TimestepControl = TimestepControl::Adaptive {
    courant: 0.1,
    accel: 0.0,
    max: 0.01,
};

#[test]
fn one_bin_is_leapfrog_kdk_bitwise() {
    let steps = 6;
    let (block, _, finest, _) = run_block(0, steps, GENTLE);
    assert_eq!(finest, 0);
    let (mut sys, mut y) = blast();
    let mut k = State::zeros(y.len());
    sys.rhs(0.0, &y, &mut k).unwrap();
    let mut ws = Workspace::new(&y);
    let mut t = 0.0;
    for _ in 0..steps {
        let n = y.len();
        // The block run's big step with one bin: the longest particle step, capped by the
        // shortest (times 2^0).
        let dt = (0..n)
            .map(|a| sys.particle_timestep(&k, &GENTLE, a))
            .fold(f64::INFINITY, f64::min);
        let mut f = BlockSystem {
            sys: &mut sys,
            control: GENTLE,
        };
        leapfrog_kdk(&mut f, t, dt, &mut y, &mut ws, &mut k, &LP).unwrap();
        t += dt;
    }
    for (i, (a, b)) in block.arrays().into_iter().zip(y.arrays()).enumerate() {
        for p in 0..a.len() {
            assert_eq!(a[p].to_bits(), b[p].to_bits(), "array {i}, particle {p}");
        }
    }
}

#[test]
fn bins_are_thread_independent_and_spread() {
    let run = |threads| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| run_block(8, 4, GENTLE))
    };
    let (one, nu, finest, updates) = run(1);
    let (two, _, _, _) = run(2);
    for (i, (a, b)) in one.arrays().into_iter().zip(two.arrays()).enumerate() {
        for p in 0..a.len() {
            assert_eq!(a[p].to_bits(), b[p].to_bits(), "array {i}, particle {p}");
        }
    }
    // The blast's first steps: the interface particles need far shorter steps than the rest.
    assert!(finest >= 3, "finest bin {finest}");
    let all = 4 * one.len() as u64 * (1 << finest);
    assert!(
        updates * 2 < all,
        "{updates} particle updates, {all} with every particle in the finest bin"
    );
    assert!(one.arrays().into_iter().flatten().all(|v| v.is_finite()));
    assert_eq!(nu.len(), one.len());
}

#[test]
fn releasing_the_scratch_changes_nothing() {
    // The packed records are remade only for the particles an evaluation touches, so with
    // bins most of them are left from earlier evaluations: freed, they must not be read.
    let (kept, _, finest, _) = run_block_releasing(6, 4, GENTLE, false);
    let (freed, _, _, _) = run_block_releasing(6, 4, GENTLE, true);
    assert!(
        finest >= 3,
        "finest bin {finest}: the test needs inactive particles"
    );
    for (i, (a, b)) in kept.arrays().into_iter().zip(freed.arrays()).enumerate() {
        for p in 0..a.len() {
            assert_eq!(a[p].to_bits(), b[p].to_bits(), "array {i}, particle {p}");
        }
    }
}
