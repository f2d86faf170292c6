//! The one-evaluation leapfrog (`grsph_integrate::leapfrog_kdk`) on the fluid: second order in
//! time on a smooth flow (flat and curved spacetime), one full right-hand side per step,
//! energy and momentum kept to round-off, results independent of the thread count, and
//! checkpoints that restart bit for bit (also across a Morton reordering, after which the
//! loop re-evaluates the rates itself).

use crate::common;

use common::{Prim, build, opts, read, tmp};
use grsph::integrate::{LeapfrogParams, Workspace, leapfrog_kdk};
use grsph::io::Scene;
use grsph::kernel::CubicSpline;
use grsph::metric::{Metric, Minkowski, SchwarzschildIsotropic};
use grsph::run::run;
use grsph::sph::passes::counts;
use grsph::sph::{Ideal, IdealGas, Sph, SphParams, State};

/// A 1D row of 80 particles over [x0, x0 + 1] with v^x = 0.2 sin(2 pi (x - x0)), u = 1,
/// no dissipation (the flow stays smooth over the run), integrated to t = 0.1 at fixed `dt`.
fn smooth_run<M: Metric>(metric: M, x0: f64, dt: f64) -> State {
    let n = 80;
    let dx = 1.0 / n as f64;
    let pos: Vec<[f64; 3]> = (0..n)
        .map(|a| [x0 + (a as f64 + 0.5) * dx, 0.0, 0.0])
        .collect();
    let prim: Vec<Prim> = pos
        .iter()
        .map(|p| {
            let v: f64 = 0.2 * (std::f64::consts::TAU * (p[0] - x0)).sin();
            Prim {
                dir: [v.signum(), 0.0, 0.0],
                w: 1.0 / (1.0 - v * v).sqrt(),
                u: 1.0,
            }
        })
        .collect();
    let params = SphParams::default();
    let (mut sys, mut st): (Sph<M, _, _, Ideal, 1>, State) = build(
        metric,
        CubicSpline,
        IdealGas { gamma: 5.0 / 3.0 },
        params,
        &pos,
        vec![dx; n],
        &prim,
        params.eta * dx,
    );
    let mut k = State::zeros(n);
    sys.rhs(0.0, &st, &mut k).unwrap();
    let mut ws = Workspace::new(&st);
    let steps = (0.1 / dt).round() as usize;
    for s in 0..steps {
        leapfrog_kdk(
            &mut sys,
            s as f64 * dt,
            dt,
            &mut st,
            &mut ws,
            &mut k,
            &LeapfrogParams::default(),
        )
        .unwrap();
    }
    st
}

/// Largest difference of positions and momenta between two runs.
fn diff(a: &State, b: &State) -> f64 {
    let mut d = 0.0f64;
    for i in 0..a.len() {
        d = d.max((a.x[0][i] - b.x[0][i]).abs());
        d = d.max((a.s_dn[0][i] - b.s_dn[0][i]).abs());
        d = d.max((a.e[i] - b.e[i]).abs());
    }
    d
}

fn time_order<M: Metric + Copy>(metric: M, x0: f64) -> (f64, f64) {
    let reference = smooth_run(metric, x0, 0.005 / 16.0);
    let errs: Vec<f64> = [0.005, 0.0025, 0.00125]
        .iter()
        .map(|&dt| diff(&smooth_run(metric, x0, dt), &reference))
        .collect();
    eprintln!("errors {errs:?}");
    ((errs[0] / errs[1]).log2(), (errs[1] / errs[2]).log2())
}

// Order 2 in time: the error ratios per halving of dt are 4 (log2 = 2) up to the
// higher-order terms and the reference's own error (dt / 16: 1/256 of the coarsest's), so
// within 0.25 of 2 at these steps; a first-order scheme would give 1.
#[test]
fn the_leapfrog_is_second_order_in_time_on_flat_and_curved_spacetime() {
    let (o1, o2) = time_order(Minkowski, 0.0);
    assert!(
        (o1 - 2.0).abs() < 0.25 && (o2 - 2.0).abs() < 0.25,
        "Minkowski: orders {o1}, {o2}"
    );
    // Along the x axis at 20-21 M from a Schwarzschild hole: the velocity depends on the
    // position through the metric (the drift's iteration) and gravity acts.
    let (o1, o2) = time_order(SchwarzschildIsotropic::new(1.0).unwrap(), 20.0);
    assert!(
        (o1 - 2.0).abs() < 0.25 && (o2 - 2.0).abs() < 0.25,
        "Schwarzschild: orders {o1}, {o2}"
    );
}

/// A small 1D shock tube with the leapfrog.
fn tube() -> String {
    r#"
name = "tube"
dimension = 1
end_time = 1.0
[spacetime]
kind = "minkowski"
[domain]
lo = [-0.5]
hi = [1.5]
[eos]
kind = "ideal_gas"
gamma = 1.4
[integrator]
kind = "leapfrog"
[particles]
kind = "riemann"
interface = 0.5
count_left = 100
left = { n = 1.0, p = 1.0 }
right = { n = 0.5, p = 0.2 }
"#
    .to_owned()
}

/// Runs `f` on a worker of a fresh rayon pool of `threads` threads.
fn own_pool<T: Send>(threads: usize, f: impl FnOnce() -> T + Send) -> T {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .expect("a rayon pool")
        .install(f)
}

#[test]
fn the_leapfrog_makes_one_evaluation_per_step() {
    let text = tube();
    let scene = Scene::from_toml(&text, "tube").unwrap();
    let steps = 70;
    let (before, c) = own_pool(2, || {
        let before = counts();
        let scratch = tmp("lf-count");
        run(&scene, &opts(&scratch, &text, Some(steps), true)).unwrap();
        (before, counts())
    });
    // One evaluation per step, plus the loop's own at the start and after each Morton
    // reordering (before steps 32 and 64); the final checkpoint reuses the last step's.
    let reorders = steps / 32;
    assert_eq!(c.pair_loop - before.pair_loop, steps + 1 + reorders);
}

#[test]
fn the_leapfrog_keeps_energy_and_momentum_and_ignores_the_thread_count() {
    let text = tube();
    let scene = Scene::from_toml(&text, "tube").unwrap();
    let one = tmp("lf-one");
    let two = tmp("lf-two");
    own_pool(1, || run(&scene, &opts(&one, &text, Some(60), true))).unwrap();
    own_pool(2, || run(&scene, &opts(&two, &text, Some(60), true))).unwrap();
    let (a, b) = (
        read(&one.join("checkpoint.h5")),
        read(&two.join("checkpoint.h5")),
    );
    assert_eq!(
        (a.x.clone(), a.s.clone(), a.e.clone()),
        (b.x, b.s, b.e),
        "one and two threads differ"
    );
    // Each kick adds dt/2 times rates whose nu-weighted sums vanish (the pair terms are
    // antisymmetric), so the totals change by round-off only: 1e-13 relative over 60 steps
    // of sums of about 1,300 terms of order 1.
    let csv = std::fs::read_to_string(one.join("diagnostics.csv")).unwrap();
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let (ie, ip) = (col("energy"), col("momentum_x"));
    let rows: Vec<Vec<f64>> = lines
        .map(|l| {
            l.split(',')
                .map(|v| v.parse().unwrap_or(f64::NAN))
                .collect()
        })
        .collect();
    let (first, last) = (&rows[0], &rows[rows.len() - 1]);
    assert!(
        ((last[ie] - first[ie]) / first[ie]).abs() < 1e-13,
        "energy {} -> {}",
        first[ie],
        last[ie]
    );
    assert!(
        (last[ip] - first[ip]).abs() < 1e-13 * first[ie],
        "momentum {} -> {}",
        first[ip],
        last[ip]
    );
}

#[test]
fn a_leapfrog_checkpoint_restarts_bit_for_bit() {
    let text = tube();
    let scene = Scene::from_toml(&text, "tube").unwrap();
    let straight = tmp("lf-straight");
    run(&scene, &opts(&straight, &text, Some(45), true)).unwrap();
    let a = read(&straight.join("checkpoint.h5"));
    // Stops at 20 (mid-run: the checkpoint carries the last evaluation) and 32 (the step
    // after a reordering, where the loop evaluates itself).
    for stop in [20, 32] {
        let half = tmp(&format!("lf-half-{stop}"));
        run(&scene, &opts(&half, &text, Some(stop), true)).unwrap();
        let cp = half.join("checkpoint.h5");
        assert_eq!(
            read(&cp).leapfrog.is_some(),
            stop != 32,
            "the checkpoint at step {stop} carries the last evaluation only if it is reused"
        );
        let restart_text = text.replace(
            "[particles]\nkind = \"riemann\"\ninterface = 0.5\ncount_left = 100\nleft = { n = 1.0, p = 1.0 }\nright = { n = 0.5, p = 0.2 }",
            &format!("[particles]\nkind = \"from_snapshot\"\npath = \"{}\"", cp.display()),
        );
        assert_ne!(
            restart_text, text,
            "the restart scene replaces the generator"
        );
        let restart = Scene::from_toml(&restart_text, "restart").unwrap();
        let resumed = tmp(&format!("lf-resumed-{stop}"));
        run(&restart, &opts(&resumed, &restart_text, Some(45), true)).unwrap();
        let b = read(&resumed.join("checkpoint.h5"));
        assert_eq!(b.step, 45);
        assert_eq!(a.time.to_bits(), b.time.to_bits(), "restart at {stop}");
        assert_eq!(
            (a.x.clone(), a.s.clone(), a.e.clone(), a.alpha_av.clone()),
            (b.x, b.s, b.e, b.alpha_av),
            "state differs after the restart at step {stop}"
        );
        assert_eq!(a.leapfrog, b.leapfrog, "restart at {stop}");
    }
}
