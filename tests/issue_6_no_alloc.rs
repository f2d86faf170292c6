//! Issue 6: after the first steps, an SSP-RK3 step that does not rebuild the candidate
//! lists allocates nothing. Alone in its test binary because the counting allocator sees
//! every thread of the process (other tests running alongside would be counted).

mod common;

use common::{build, random_cloud};
use grsph::integrate::{TimestepControl, Workspace, ssp_rk3_from};
use grsph::kernel::QuinticSpline;
use grsph::metric::KerrSchild;
use grsph::sph::{FullDissipation, IdealGas, SphParams, State};
use stats_alloc::{INSTRUMENTED_SYSTEM, Region, StatsAlloc};
use std::alloc::System;

#[global_allocator]
static GLOBAL: &StatsAlloc<System> = &INSTRUMENTED_SYSTEM;

type System3 = grsph::sph::Sph<KerrSchild, QuinticSpline, IdealGas, FullDissipation, 3>;

fn cloud(skin: f64) -> (System3, State) {
    let (pos, nu, prim) = random_cloud::<3>(5, 1500, [8.0, 0.0, 0.0], 2.0, 3.0);
    build(
        KerrSchild::new(1.0, 0.9).unwrap(),
        QuinticSpline,
        IdealGas { gamma: 5.0 / 3.0 },
        SphParams {
            eta: 1.0,
            skin,
            ..SphParams::default()
        },
        &pos,
        nu,
        &prim,
        0.3,
    )
}

#[test]
fn a_step_without_a_list_rebuild_allocates_nothing() {
    // Skin 0.5 and short steps: the cloud (W up to 3) moves too little to use up the skin,
    // so the measured steps run on reused lists.
    let (mut sys, mut st) = cloud(0.5);
    let control = TimestepControl::Fixed(1e-3);
    let mut out = State::zeros(st.len());
    let mut ws = Workspace::new(&st);
    let mut t = 0.0;
    let mut step = |sys: &mut System3, st: &mut State, t: &mut f64| {
        sys.rhs(*t, st, &mut out).unwrap();
        let dt = sys.timestep(&out, &control);
        ssp_rk3_from(sys, *t, dt, st, &mut ws, Some(&out)).unwrap();
        *t += dt;
    };
    // The steps run on a worker of a rayon pool, as the runner's time loop does (parallel
    // calls from outside a pool go through its injector queue, which allocates a block every
    // few dozen calls).
    // One worker: with two, a worker's first steal (whenever it happens) makes rayon and
    // crossbeam register their thread-local state, a one-off allocation of theirs, not of the
    // step; our buffers are per worker and sized the same way for any number of workers.
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    let (change, rebuilt) = pool.install(|| {
        // Warm-up: buffers reach their sizes, the workers' deques and scratch theirs.
        for _ in 0..3 {
            step(&mut sys, &mut st, &mut t);
        }
        let rebuilds = grsph::sph::passes::counts().neighbour_rebuilds;
        let region = Region::new(GLOBAL);
        for _ in 0..3 {
            step(&mut sys, &mut st, &mut t);
        }
        let change = region.change();
        (
            change,
            grsph::sph::passes::counts().neighbour_rebuilds - rebuilds,
        )
    });
    assert_eq!(
        rebuilt, 0,
        "precondition: the measured steps must not rebuild the lists"
    );
    assert_eq!(
        (change.allocations, change.reallocations),
        (0, 0),
        "allocations in three steps"
    );
}
