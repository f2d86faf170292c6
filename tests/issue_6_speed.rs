//! Issue 6, the fast hot loop: what the speed work must not change.
//! - Reused candidate lists, with any skin, give rates bitwise equal to freshly built lists:
//!   the listed candidates beyond the support add exact zeros and the summed sets are sorted.
//! - Runs through the runner (with its Morton reordering every 32 steps) are bitwise
//!   identical on 1 and 2 threads.
//!
//! The allocation test is `tests/issue_6_no_alloc.rs`, alone in its binary: it counts every
//! thread's allocations.

use crate::common;

use common::{build, random_cloud};
use grsph::integrate::{TimestepControl, Workspace, ssp_rk3_from};
use grsph::kernel::QuinticSpline;
use grsph::metric::KerrSchild;
use grsph::sph::{FullDissipation, IdealGas, SphParams, State};
type System3 = grsph::sph::Sph<KerrSchild, QuinticSpline, IdealGas, FullDissipation, 3>;

/// A random cloud near a Kerr hole; with `fast`, one particle in 150 moves at W = 4.
fn cloud(skin: f64, n: usize, w_max: f64, fast: bool) -> (System3, State) {
    let seed = if fast { 11 } else { 5 };
    let (pos, nu, mut prim) = random_cloud::<3>(seed, n, [8.0, 0.0, 0.0], 2.0, w_max);
    if fast {
        for p in prim.iter_mut().step_by(150) {
            p.w = 4.0;
        }
    }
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

/// `steps` SSP-RK3 steps with the first stage's rates from the loop's own evaluation (lists
/// forgotten before each when `fresh`): each evaluation's rates, the final state and h, bitwise.
fn rk3_steps(
    sys: &mut System3,
    st: &mut State,
    steps: usize,
    fresh: bool,
) -> (Vec<Vec<u64>>, Vec<u64>, Vec<f64>) {
    let control = TimestepControl::Adaptive {
        courant: 0.3,
        accel: 0.0,
        max: 1.0,
    };
    let mut out = State::zeros(st.len());
    let mut ws = Workspace::new(st);
    let mut t = 0.0;
    let mut rates = Vec::new();
    for _ in 0..steps {
        if fresh {
            sys.invalidate_neighbour_lists();
        }
        sys.rhs(t, st, &mut out).unwrap();
        rates.push(bits(&out));
        let dt = sys.timestep(&out, &control);
        ssp_rk3_from(sys, t, dt, st, &mut ws, Some(&out)).unwrap();
        t += dt;
    }
    (rates, bits(st), sys.derived.h.clone())
}

fn bits(s: &State) -> Vec<u64> {
    s.arrays()
        .iter()
        .flat_map(|v| v.iter().map(|x| x.to_bits()))
        .collect()
}

#[test]
fn reused_lists_and_any_skin_give_bitwise_the_rates_of_fresh_lists() {
    // Three steps with the lists reused where valid; the same steps with the lists rebuilt
    // before every evaluation; and with skins of 0 (rebuilt almost always) and 0.6.
    let run = |skin: f64, fresh: bool| {
        let (mut sys, mut st) = cloud(skin, 1500, 3.0, false);
        rk3_steps(&mut sys, &mut st, 3, fresh)
    };
    let reference = run(0.15, true);
    for (skin, fresh) in [(0.15, false), (0.0, false), (0.6, false)] {
        let r = run(skin, fresh);
        assert!(
            r.0 == reference.0 && r.1 == reference.1 && r.2 == reference.2,
            "skin {skin}, reused lists: results differ from freshly built lists"
        );
    }
}

/// A few fast particles in a slow cloud rebuild only their own lists (and patch their
/// neighbours'), and the rates and states stay bitwise those of lists built afresh before
/// every evaluation.
#[test]
fn a_few_fast_particles_rebuild_their_own_rows_and_change_no_result() {
    let n = 1500;
    let run = |fresh: bool| {
        let (mut sys, mut st) = cloud(0.15, n, 1.02, true);
        let c0 = grsph::sph::passes::counts();
        let r = rk3_steps(&mut sys, &mut st, 6, fresh);
        let c1 = grsph::sph::passes::counts();
        let rebuilds = c1.neighbour_rebuilds - c0.neighbour_rebuilds;
        let rows = c1.neighbour_rows_rebuilt - c0.neighbour_rows_rebuilt;
        (r, rebuilds, rows)
    };
    let (reference, _, _) = run(true);
    let (reused, rebuilds, rows) = run(false);
    assert!(
        reused == reference,
        "lists with rows rebuilt: results differ from freshly built lists"
    );
    // The start-up build is one full rebuild; the fast tenth of a percent must not have made
    // every later one a full rebuild (each of those would add n rows).
    assert!(rebuilds >= 2, "the fast particles made {rebuilds} rebuilds");
    assert!(
        rows < n as u64 * rebuilds / 2,
        "{rebuilds} rebuilds searched {rows} rows of {n}: the fast particles rebuilt everyone's"
    );
}

/// A 3D shock tube through the runner, long enough for two Morton reorderings.
const SCENE: &str = r#"
name = "threads"
dimension = 3
end_time = 1.0

[spacetime]
kind = "minkowski"

[domain]
lo = [-0.5, 0.0, 0.0]
hi = [0.5, 0.25, 0.25]
periodic = [false, true, true]

[eos]
kind = "ideal_gas"
gamma = 1.6666666666666667

[particles]
kind = "riemann"
interface = 0.0
count_left = 24
left = { n = 4.0, p = 4.0, v = [0.0, 0.0, 0.0] }
right = { n = 1.0, p = 0.1, v = [0.0, 0.0, 0.0] }

[output]
every = 1.0
"#;

#[test]
fn runs_with_reordering_are_bitwise_identical_on_one_and_two_threads() {
    let scene = grsph::io::Scene::from_toml(SCENE, "threads.toml").unwrap();
    let run = |threads: usize| {
        let dir = std::env::temp_dir().join(format!("grsph_issue6_threads_{threads}"));
        let opts = grsph::run::RunOptions {
            out_dir: dir.clone(),
            scene_text: SCENE.to_owned(),
            progress: false,
            overwrite: true,
            max_steps: Some(70),
            ..grsph::run::RunOptions::default()
        };
        let summary = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| grsph::run::run(&scene, &opts))
            .unwrap();
        assert_eq!(
            summary.steps, 70,
            "the run must pass two reorderings (every 32 steps)"
        );
        let snap = grsph::io::Snapshot::read(&summary.checkpoint).unwrap();
        std::fs::remove_dir_all(&dir).ok();
        snap
    };
    let (a, b) = (run(1), run(2));
    assert_eq!(a.id, b.id, "particle order differs");
    let flat = |s: &grsph::io::Snapshot| -> Vec<u64> {
        (s.x.iter().flatten())
            .chain(s.n.iter())
            .chain(s.p.iter())
            .chain(s.h.iter())
            .map(|v| v.to_bits())
            .collect()
    };
    assert!(
        flat(&a) == flat(&b),
        "results differ between 1 and 2 threads"
    );
    // The reordering did happen: the particles are no longer in generator (id) order.
    assert!(
        a.id.windows(2).any(|w| w[0] > w[1]),
        "no reordering took place"
    );
}
