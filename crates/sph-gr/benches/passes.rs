//! The SPH passes in 3D: 97,336 particles on a jittered cubic lattice in a periodic box, ideal
//! gas with random velocities (W up to about 1.2), full dissipation. Configurations: cubic
//! spline (M4) with about 60 neighbours on Minkowski, quintic spline (M6, eta = 1) with about
//! 113 neighbours on Minkowski and on Kerr-Schild (a = 0.9, the box centred 20 M from the hole;
//! the metric is evaluated once per particle). Each bench times one pass over all particles;
//! divide by the particle count for the per-particle cost. `rk3_step` is one whole SSP-RK3 step
//! (three right-hand sides, the Courant step, particles moving, candidate lists rebuilt when
//! their skin is used up), the figure the per-particle-step targets refer to. Run
//! single-threaded for per-particle figures: `RAYON_NUM_THREADS=1 cargo bench -p grsph-sph-gr`;
//! the group name carries the thread count. `rebuild_density` less `density` is the cost of one
//! candidate-list rebuild.

use criterion::{Criterion, criterion_group, criterion_main};
use grsph_integrate::{TimestepControl, Workspace, ssp_rk3_from};
use grsph_kernel::{CubicSpline, Kernel, QuinticSpline};
use grsph_metric::{KerrSchild, Metric, Minkowski};
use grsph_neighbors::BoxDomain;
use grsph_sph_gr::con2prim::prim2con;
use grsph_sph_gr::{FullDissipation, IdealGas, PairLoop, Sph, SphParams, State};
use rand::{RngExt, SeedableRng};
use std::hint::black_box;

fn setup<M: Metric, K: Kernel>(
    metric: M,
    kernel: K,
    side: usize,
    eta: f64,
    origin: f64,
) -> (Sph<M, K, IdealGas, FullDissipation, 3>, State) {
    let n = side * side * side;
    let dx = 1.0 / side as f64;
    let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(3);
    let mut st = State::zeros(n);
    let mut a = 0;
    for i in 0..side {
        for j in 0..side {
            for k in 0..side {
                for (c, idx) in [i, j, k].into_iter().enumerate() {
                    st.x[c][a] =
                        origin + (idx as f64 + 0.5 + 0.2 * (rng.random::<f64>() - 0.5)) * dx;
                }
                a += 1;
            }
        }
    }
    let params = SphParams {
        eta,
        ..SphParams::default()
    };
    let eos = IdealGas { gamma: 5.0 / 3.0 };
    let dom = BoxDomain::new([origin; 3], [origin + 1.0; 3], [true; 3]);
    let mut sys = Sph::new(
        metric,
        kernel,
        eos,
        params,
        dom,
        vec![1.0 / n as f64; n],
        eta * dx,
    )
    .unwrap();
    sys.density(&st).unwrap();
    for a in 0..n {
        let split = sys.metric.split(&[0.0, st.x[0][a], st.x[1][a], st.x[2][a]]);
        let vel = [
            0.5 * (rng.random::<f64>() - 0.5),
            0.5 * (rng.random::<f64>() - 0.5),
            0.3,
        ];
        let c = prim2con(&eos, &split, vel, sys.derived.n_comp[a], 1.0);
        for k in 0..3 {
            st.s_dn[k][a] = c.s_dn[k];
        }
        st.e[a] = c.e;
        st.alpha_av[a] = 1.0;
    }
    let mut out = State::zeros(n);
    sys.rhs(0.0, &st, &mut out).unwrap();
    (sys, st)
}

fn bench_config<M: Metric, K: Kernel>(
    c: &mut Criterion,
    label: &str,
    metric: M,
    kernel: K,
    eta: f64,
    origin: f64,
) {
    // The thread count is part of the group name: `cargo xtask bench` runs these on one and on
    // two threads and reports the speedup.
    let mut group = c.benchmark_group(format!(
        "sph_passes_3d_1e5_{}t",
        rayon::current_num_threads()
    ));
    group.sample_size(10);
    let (mut sys, mut st) = setup(metric, kernel, 46, eta, origin);
    let n = sys.len();
    let mut out = State::zeros(n);
    sys.rhs(0.0, &st, &mut out).unwrap();
    let listed = sys.neighbors.total() as f64 / n as f64;
    let (k, h) = (K::SUPPORT, &sys.derived.h);
    let exact = (0..n)
        .map(|a| {
            sys.neighbors
                .neighbors(a)
                .iter()
                .filter(|&b| {
                    let d: f64 = (0..3)
                        .map(|i| {
                            let mut x = st.x[i][a] - st.x[i][b as usize];
                            x -= x.round();
                            x * x
                        })
                        .sum();
                    d.sqrt() < k * h[a]
                })
                .count()
        })
        .sum::<usize>() as f64
        / n as f64;
    eprintln!("{label}: {n} particles, {exact:.1} neighbours within R h_a, {listed:.1} listed");
    group.bench_function(format!("density/{label}"), |b| {
        b.iter(|| sys.density(black_box(&st)).unwrap())
    });
    // A density pass that rebuilds the candidate lists first: the rebuild's cost is this less
    // `density` (the lists and the h iteration come out the same).
    group.bench_function(format!("rebuild_density/{label}"), |b| {
        b.iter(|| {
            sys.invalidate_neighbour_lists();
            sys.density(black_box(&st)).unwrap()
        })
    });
    group.bench_function(format!("con2prim/{label}"), |b| {
        b.iter(|| sys.primitives(0.0, black_box(&st), &mut out).unwrap())
    });
    group.bench_function(format!("force/{label}"), |b| {
        b.iter(|| sys.pair_forces(black_box(&st), &mut out))
    });
    // The pair loop one pair at a time, as the reconstructed dissipation runs it: the lanes'
    // gain over it.
    group.bench_function(format!("force_scalar/{label}"), |b| {
        b.iter(|| sys.pair_forces_using(PairLoop::Scalar, black_box(&st), &mut out))
    });
    group.bench_function(format!("full_rhs/{label}"), |b| {
        b.iter(|| sys.rhs(0.0, black_box(&st), &mut out).unwrap())
    });
    let control = TimestepControl::Adaptive {
        courant: 0.3,
        accel: 0.0,
        max: 1.0,
    };
    let mut ws = Workspace::new(&st);
    let mut t = 0.0;
    let rebuilds0 = grsph_sph_gr::passes::counts().neighbour_rebuilds;
    let mut steps = 0u64;
    group.bench_function(format!("rk3_step/{label}"), |b| {
        b.iter(|| {
            sys.rhs(t, &st, &mut out).unwrap();
            let dt = sys.timestep(&out, &control);
            // The first stage reuses the rates just evaluated, as the runner does.
            ssp_rk3_from(&mut sys, t, dt, &mut st, &mut ws, Some(&out)).unwrap();
            sys.wrap_positions(&mut st);
            t += dt;
            steps += 1;
        })
    });
    let rebuilds = grsph_sph_gr::passes::counts().neighbour_rebuilds - rebuilds0;
    eprintln!("{label}: {steps} RK3 steps (3 right-hand sides each), {rebuilds} list rebuilds");
    // The one-evaluation leapfrog, as the runner drives it: the closing kick's rates start
    // the next step (no evaluation of the loop's own).
    sys.rhs(t, &st, &mut out).unwrap();
    let rebuilds0 = grsph_sph_gr::passes::counts().neighbour_rebuilds;
    let mut steps = 0u64;
    let params = grsph_integrate::LeapfrogParams::default();
    group.bench_function(format!("leapfrog_step/{label}"), |b| {
        b.iter(|| {
            let dt = sys.timestep(&out, &control);
            grsph_integrate::leapfrog_kdk(&mut sys, t, dt, &mut st, &mut ws, &mut out, &params)
                .unwrap();
            t += dt;
            steps += 1;
        })
    });
    let rebuilds = grsph_sph_gr::passes::counts().neighbour_rebuilds - rebuilds0;
    eprintln!("{label}: {steps} leapfrog steps (1 right-hand side each), {rebuilds} list rebuilds");
    group.bench_function(format!("drift_rates/{label}"), |b| {
        b.iter(|| sys.drift_rates(t, black_box(&st), &mut out).unwrap())
    });
    group.finish();
}

fn benches(c: &mut Criterion) {
    // eta for N_ngb = (4 pi / 3) (R eta)^3: M4 (R = 2) eta 1.214 -> 60; M6 (R = 3) eta 1 -> 113.
    bench_config(c, "m4_60_ngb", Minkowski, CubicSpline, 1.214, 0.0);
    bench_config(c, "m6_113_ngb", Minkowski, QuinticSpline, 1.0, 0.0);
    let ks = KerrSchild::new(1.0, 0.9).unwrap();
    bench_config(c, "m6_113_ngb_kerr_schild", ks, QuinticSpline, 1.0, 19.5);
}

criterion_group!(sph_benches, benches);
criterion_main!(sph_benches);
