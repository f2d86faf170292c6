//! The cost of the same particle set with the minimal and with the full set of passes: a 3D
//! periodic box of 32^3 = 32768 particles (ideal gas, random velocities up to 0.3), M4 kernel,
//! one right-hand-side evaluation. Minimal: Minkowski, no dissipation (neighbours, density,
//! con2prim, pair loop). Full: flat FLRW (gravity and d_t g terms computed) with viscosity,
//! conductivity and the switch. Divide by 32768 for the per-particle cost.

use criterion::{Criterion, criterion_group, criterion_main};
use grsph::kernel::CubicSpline;
use grsph::metric::{Flrw, Metric, Minkowski};
use grsph::neighbors::BoxDomain;
use grsph::sph::con2prim::prim2con;
use grsph::sph::{DissipationModel, FullDissipation, Ideal, IdealGas, Sph, SphParams, State};
use rand::{RngExt, SeedableRng};
use std::hint::black_box;

fn setup<M: Metric, Dm: DissipationModel>(
    metric: M,
    t: f64,
) -> (Sph<M, CubicSpline, IdealGas, Dm, 3>, State) {
    let side = 32;
    let n = side * side * side;
    let dx = 1.0 / side as f64;
    let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(5);
    let mut st = State::zeros(n);
    for a in 0..n {
        let idx = [a % side, (a / side) % side, a / (side * side)];
        for k in 0..3 {
            st.x[k][a] = (idx[k] as f64 + 0.5 + 0.1 * (rng.random::<f64>() - 0.5)) * dx;
        }
        st.alpha_av[a] = 1.0;
    }
    let eos = IdealGas { gamma: 5.0 / 3.0 };
    let dom = BoxDomain::new([0.0; 3], [1.0; 3], [true; 3]);
    let mut sys = Sph::<M, CubicSpline, IdealGas, Dm, 3>::new(
        metric,
        CubicSpline,
        eos,
        SphParams::default(),
        dom,
        vec![1.0 / n as f64; n],
        1.2 * dx,
    )
    .unwrap();
    sys.density(&st).unwrap();
    for a in 0..n {
        let split = metric.split(&[t, st.x[0][a], st.x[1][a], st.x[2][a]]);
        let vel: [f64; 3] = core::array::from_fn(|_| {
            0.3 * (rng.random::<f64>() - 0.5) / split.gamma_dn[0][0].sqrt()
        });
        let nrest = sys.derived.n_comp[a] / split.sqrt_gamma;
        let c = prim2con(&eos, &split, vel, nrest, 1.0);
        for k in 0..3 {
            st.s_dn[k][a] = c.s_dn[k];
        }
        st.e[a] = c.e;
    }
    (sys, st)
}

fn benches(c: &mut Criterion) {
    let mut g = c.benchmark_group("passes_32k");
    g.sample_size(10);
    let (mut minimal, st_min) = setup::<_, Ideal>(Minkowski, 0.0);
    let mut out = State::zeros(st_min.len());
    g.bench_function("minimal_minkowski_ideal", |b| {
        b.iter(|| minimal.rhs(0.0, black_box(&st_min), &mut out).unwrap())
    });
    let flrw = Flrw::new(1.0, 0.5).unwrap();
    let (mut full, st_full) = setup::<_, FullDissipation>(flrw, 1.0);
    g.bench_function("full_flrw_dissipation", |b| {
        b.iter(|| full.rhs(1.0, black_box(&st_full), &mut out).unwrap())
    });
    g.finish();
}

criterion_group!(pass_benches, benches);
criterion_main!(pass_benches);
