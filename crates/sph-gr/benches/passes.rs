//! The SPH passes in 3D on Minkowski: 1e5 particles on a jittered cubic lattice in a periodic
//! box, ideal gas at rest plus random velocities (W up to about 2), cubic spline with eta set for
//! about 60 and about 120 neighbours. Each bench times one full pass over all particles; divide
//! by 1e5 for the per-particle cost. Run single-threaded for per-particle figures:
//! `RAYON_NUM_THREADS=1 cargo bench -p grsph-sph-gr`.

use criterion::{Criterion, criterion_group, criterion_main};
use grsph_kernel::CubicSpline;
use grsph_metric::Minkowski;
use grsph_neighbors::BoxDomain;
use grsph_sph_gr::con2prim::prim2con;
use grsph_sph_gr::{FullDissipation, IdealGas, Sph, SphParams, State};
use rand::{RngExt, SeedableRng};
use std::hint::black_box;

type System = Sph<Minkowski, CubicSpline, IdealGas, FullDissipation, 3>;

fn setup(side: usize, eta: f64) -> (System, State) {
    let n = side * side * side;
    let dx = 1.0 / side as f64;
    let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(3);
    let mut st = State::zeros(n);
    let mut a = 0;
    for i in 0..side {
        for j in 0..side {
            for k in 0..side {
                for (c, idx) in [i, j, k].into_iter().enumerate() {
                    st.x[c][a] = (idx as f64 + 0.5 + 0.2 * (rng.random::<f64>() - 0.5)) * dx;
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
    let dom = BoxDomain::new([0.0; 3], [1.0; 3], [true; 3]);
    let mut sys = System::new(
        Minkowski,
        CubicSpline,
        eos,
        params,
        dom,
        vec![1.0 / n as f64; n],
        eta * dx,
    )
    .unwrap();
    sys.density(&st).unwrap();
    let split = grsph_metric::Metric::split(&Minkowski, &[0.0; 4]);
    for a in 0..n {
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

fn benches(c: &mut Criterion) {
    let mut group = c.benchmark_group("sph_passes_3d_1e5");
    group.sample_size(10);
    // eta for N_ngb = (4 pi / 3) (2 eta)^3 neighbours with the cubic spline (support 2h).
    for (label, eta) in [("60_ngb", 1.214), ("120_ngb", 1.530)] {
        let (mut sys, st) = setup(46, eta);
        let ngb = sys.neighbors.total() as f64 / sys.len() as f64;
        eprintln!(
            "{label}: {} particles, {ngb:.1} neighbours on average",
            sys.len()
        );
        let mut out = State::zeros(sys.len());
        group.bench_function(format!("density/{label}"), |b| {
            b.iter(|| sys.density(black_box(&st)).unwrap())
        });
        group.bench_function(format!("con2prim/{label}"), |b| {
            b.iter(|| sys.primitives(0.0, black_box(&st), &mut out).unwrap())
        });
        group.bench_function(format!("force/{label}"), |b| {
            b.iter(|| sys.pair_forces(black_box(&st), &mut out))
        });
        group.bench_function(format!("full_rhs/{label}"), |b| {
            b.iter(|| sys.rhs(0.0, black_box(&st), &mut out).unwrap())
        });
    }
    group.finish();
}

criterion_group!(sph_benches, benches);
criterion_main!(sph_benches);
