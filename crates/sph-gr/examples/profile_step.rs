//! A profiling harness (not a benchmark): SSP-RK3 steps of 97,336 particles in a periodic 3D
//! box on Minkowski, M6 kernel (about 113 neighbours), full dissipation, random velocities.
//! Prints the time per particle-step, the candidate-list rebuilds and the h-N iterations. Profile with e.g.
//! `cargo build --profile bench -p grsph-sph-gr --example profile_step` and
//! `RAYON_NUM_THREADS=1 perf record -g target/release/examples/profile_step`.

use grsph_integrate::{TimestepControl, Workspace, ssp_rk3_from};
use grsph_kernel::QuinticSpline;
use grsph_metric::{Metric, Minkowski};
use grsph_neighbors::BoxDomain;
use grsph_sph_gr::con2prim::prim2con;
use grsph_sph_gr::{FullDissipation, IdealGas, Sph, SphParams, State};
use std::time::Instant;

fn main() {
    let side: usize = std::env::var("SIDE")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(46);
    let steps: usize = std::env::var("STEPS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(5);
    let n = side * side * side;
    let dx = 1.0 / side as f64;
    // A fixed linear congruential sequence: reproducible without extra dependencies.
    let mut seed = 1u64;
    let mut rnd = move || {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (seed >> 11) as f64 / (1u64 << 53) as f64
    };
    let mut st = State::zeros(n);
    let mut a = 0;
    for i in 0..side {
        for j in 0..side {
            for k in 0..side {
                for (c, idx) in [i, j, k].into_iter().enumerate() {
                    st.x[c][a] = (idx as f64 + 0.5 + 0.2 * (rnd() - 0.5)) * dx;
                }
                a += 1;
            }
        }
    }
    let eta = 1.0;
    let mut params = SphParams {
        eta,
        ..SphParams::default()
    };
    if let Some(tol) = std::env::var("H_TOL").ok().and_then(|s| s.parse().ok()) {
        params.h_tol = tol;
    }
    if let Some(skin) = std::env::var("SKIN").ok().and_then(|s| s.parse().ok()) {
        params.skin = skin;
    }
    let eos = IdealGas { gamma: 5.0 / 3.0 };
    let dom = BoxDomain::new([0.0; 3], [1.0; 3], [true; 3]);
    let mut sys = Sph::<_, _, _, FullDissipation, 3>::new(
        Minkowski,
        QuinticSpline,
        eos,
        params,
        dom,
        vec![1.0 / n as f64; n],
        eta * dx,
    )
    .expect("valid set-up");
    // PARTIAL=0: every rebuild rebuilds all lists (for comparison).
    if std::env::var("PARTIAL").is_ok_and(|s| s == "0") {
        sys.set_partial_rebuilds(false);
    }
    sys.density(&st).expect("density");
    let split = Minkowski.split(&[0.0; 4]);
    for a in 0..n {
        let vel = [0.5 * (rnd() - 0.5), 0.5 * (rnd() - 0.5), 0.3];
        let c = prim2con(&eos, &split, vel, sys.derived.n_comp[a], 1.0);
        for k in 0..3 {
            st.s_dn[k][a] = c.s_dn[k];
        }
        st.e[a] = c.e;
        st.alpha_av[a] = 1.0;
    }
    let control = TimestepControl::Adaptive {
        courant: 0.3,
        accel: 0.0,
        max: 1.0,
    };
    let mut out = State::zeros(n);
    let mut ws = Workspace::new(&st);
    let mut t = 0.0;
    sys.rhs(t, &st, &mut out).expect("rhs");
    let c0 = grsph_sph_gr::passes::counts();
    let start = Instant::now();
    for _ in 0..steps {
        sys.rhs(t, &st, &mut out).expect("rhs");
        let dt = sys.timestep(&out, &control);
        ssp_rk3_from(&mut sys, t, dt, &mut st, &mut ws, Some(&out)).expect("step");
        sys.wrap_positions(&mut st);
        t += dt;
    }
    let el = start.elapsed().as_secs_f64();
    let c1 = grsph_sph_gr::passes::counts();
    let rebuilds = c1.neighbour_rebuilds - c0.neighbour_rebuilds;
    let rows = c1.neighbour_rows_rebuilt - c0.neighbour_rows_rebuilt;
    let solves = c1.h_solves - c0.h_solves;
    eprintln!(
        "{n} particles, {steps} steps: {:.2} us per particle-step, {rebuilds} rebuilds \
         ({:.2} of the rows each), {:.2} h-N solves per particle-step, {:.2} iterations per solve",
        el / (n * steps) as f64 * 1e6,
        rows as f64 / (rebuilds.max(1) * n as u64) as f64,
        solves as f64 / (n * steps) as f64,
        (c1.h_iterations - c0.h_iterations) as f64 / solves as f64
    );
}
