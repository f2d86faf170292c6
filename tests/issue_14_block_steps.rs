//! Individual time steps from a scene (`integrator.time_bins`, issue 14): on a small strong
//! blast wave (Martí & Müller problem 2, whose shell needs steps dozens of times shorter than
//! the rest) the big steps are many times the global step, the result does not depend on the
//! thread count, a checkpoint restarts bit for bit, and the scene checks refuse what the
//! scheme does not support.

use crate::common;

use common::{opts, read, tmp};
use grsph::io::Scene;
use grsph::run::run;

/// The blast at 100 particles per unit length on the left, leapfrog, with `bins` time bins
/// (0: one step for all) and steps of at most `max_dt`.
fn blast(bins: u32, max_dt: f64) -> String {
    format!(
        r#"
name = "blast"
dimension = 1
end_time = 0.4
[spacetime]
kind = "minkowski"
[domain]
lo = [-0.2]
hi = [1.2]
[eos]
kind = "ideal_gas"
gamma = 1.6666666666666667
[particles]
kind = "riemann"
interface = 0.5
count_left = 100
left = {{ n = 1.0, p = 1000.0 }}
right = {{ n = 1.0, p = 0.01 }}
[kernel]
kind = "M4"
[integrator]
kind = "leapfrog"
courant = 0.3
accel = 0.0
max_dt = {max_dt}
time_bins = {bins}
"#
    )
}

/// The big steps' lengths from a run's diagnostics.
fn steps_taken(dir: &std::path::Path) -> Vec<f64> {
    let csv = std::fs::read_to_string(dir.join("diagnostics.csv")).unwrap();
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let i = header.iter().position(|h| *h == "dt").unwrap();
    lines
        .map(|l| l.split(',').nth(i).unwrap().parse().unwrap())
        .collect()
}

fn own_pool<T: Send>(threads: usize, f: impl FnOnce() -> T + Send) -> T {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .expect("a rayon pool")
        .install(f)
}

#[test]
fn bins_take_long_big_steps_and_ignore_the_thread_count() {
    let global = blast(0, 0.1);
    let binned = blast(10, 0.1);
    let (g, b1, b2) = (tmp("bs-global"), tmp("bs-one"), tmp("bs-two"));
    let steps = 40;
    let scene = |t: &str| Scene::from_toml(t, "blast").unwrap();
    own_pool(2, || {
        run(&scene(&global), &opts(&g, &global, Some(steps), true))
    })
    .unwrap();
    own_pool(1, || {
        run(&scene(&binned), &opts(&b1, &binned, Some(steps), true))
    })
    .unwrap();
    own_pool(2, || {
        run(&scene(&binned), &opts(&b2, &binned, Some(steps), true))
    })
    .unwrap();
    let (a, b) = (
        read(&b1.join("checkpoint.h5")),
        read(&b2.join("checkpoint.h5")),
    );
    assert_eq!(
        (a.x.clone(), a.s.clone(), a.e.clone(), a.alpha_av.clone()),
        (b.x, b.s, b.e, b.alpha_av),
        "one and two threads differ"
    );
    // The global step is set by the interface's particles (h shrinking, speeds near 1, about
    // 1.3e-3 at the start); the big step is the fastest particle's step times the largest
    // power of two below the slowest particles' steps (the cold right state's are long) and
    // max_dt = 0.1: 64 at the start. The fastest steps shrink as the shell compresses (to
    // N = 37 n) and the binned run reaches t = 0.4 within the 40 steps (its last lands on
    // it), so on average the ratio is lower (15 measured): 8 leaves a factor 2.
    let (dg, db) = (steps_taken(&g), steps_taken(&b1));
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    eprintln!("big steps {:e}, global steps {:e}", mean(&db), mean(&dg));
    assert!(
        mean(&db) > 8.0 * mean(&dg),
        "big steps {:e} against global steps {:e}",
        mean(&db),
        mean(&dg)
    );
}

#[test]
fn a_checkpoint_with_bins_restarts_bit_for_bit() {
    // Big steps of at most 0.01, so that 40 of them end before t = 0.4.
    let text = blast(10, 0.01);
    let scene = Scene::from_toml(&text, "blast").unwrap();
    let straight = tmp("bs-straight");
    run(&scene, &opts(&straight, &text, Some(40), true)).unwrap();
    let a = read(&straight.join("checkpoint.h5"));
    // Mid-run (the checkpoint carries the big step's last evaluation) and just after a Morton
    // reordering (the loop evaluates itself).
    for stop in [20, 32] {
        let half = tmp(&format!("bs-half-{stop}"));
        run(&scene, &opts(&half, &text, Some(stop), true)).unwrap();
        let cp = half.join("checkpoint.h5");
        let generator = "[particles]\nkind = \"riemann\"\ninterface = 0.5\ncount_left = 100\n\
                         left = { n = 1.0, p = 1000.0 }\nright = { n = 1.0, p = 0.01 }";
        let restart_text = text.replace(
            generator,
            &format!(
                "[particles]\nkind = \"from_snapshot\"\npath = \"{}\"",
                cp.display()
            ),
        );
        assert_ne!(
            restart_text, text,
            "the restart scene replaces the generator"
        );
        let restart = Scene::from_toml(&restart_text, "restart").unwrap();
        let resumed = tmp(&format!("bs-resumed-{stop}"));
        run(&restart, &opts(&resumed, &restart_text, Some(40), true)).unwrap();
        let b = read(&resumed.join("checkpoint.h5"));
        assert_eq!(b.step, 40);
        assert_eq!(a.time.to_bits(), b.time.to_bits(), "restart at {stop}");
        assert_eq!(
            (a.x.clone(), a.s.clone(), a.e.clone(), a.alpha_av.clone()),
            (b.x, b.s, b.e, b.alpha_av),
            "state differs after the restart at step {stop}"
        );
    }
}

#[test]
fn the_scene_checks_refuse_bins_where_they_do_not_apply() {
    let base = blast(10, 0.1);
    let cases = [
        (
            base.replace("kind = \"leapfrog\"", "kind = \"ssp_rk3\""),
            "leapfrog",
        ),
        (
            base.replace("time_bins = 10", "time_bins = 41"),
            "at most 40",
        ),
        (
            base.replace("max_dt = 0.1", "max_dt = 0.1\nfixed_dt = 0.001"),
            "adaptive control",
        ),
    ];
    for (text, why) in cases {
        let err = Scene::from_toml(&text, "blast").unwrap_err().to_string();
        assert!(
            err.contains("integrator.time_bins") && err.contains(why),
            "{err}"
        );
    }
    assert_eq!(
        grsph::io::scene::MAX_TIME_BINS,
        grsph::integrate::MAX_LEVELS,
        "the scene's bound is the integrator's"
    );
}
