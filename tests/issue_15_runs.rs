//! Runs that never hang, never lie and restart exactly (issue 15): each test below failed before
//! its fix (the output schedule restarted from the checkpoint's time, `every = 1e-17` spun
//! forever, impossible sizes reached the allocator, only the t = 0 snapshot was written by
//! default, `--overwrite` and killed runs left stale files, `check` did not open a restart's
//! snapshot, a restart ending before its snapshot exited 0 silently, setup errors named no key,
//! U_i = 1e300 and Wendland dust on Kerr were accepted, `--threads 3000` ran without a word).

use crate::common;

use common::{opts, read, scene, tmp};
use grsph::io::Scene;
use grsph::preflight::{Estimate, check_size, preflight};
use grsph::run::run;
use std::path::{Path, PathBuf};
use std::process::Command;

const GENERATOR: &str = "[particles]\nkind = \"riemann\"\ninterface = 0.5\ncount_left = 100\n\
                         left = { n = 1.0, p = 1.0 }\nright = { n = 0.5, p = 0.2 }\n";

/// A 150-particle 1D shock tube; `extra` is appended (tables after `[particles]`).
fn tube(end_time: f64, extra: &str) -> String {
    format!(
        "name = \"tube\"\ndimension = 1\nend_time = {end_time}\n[spacetime]\nkind = \
         \"minkowski\"\n[domain]\nlo = [-0.5]\nhi = [1.5]\n[eos]\nkind = \"ideal_gas\"\ngamma \
         = 1.4\n{GENERATOR}{extra}"
    )
}

fn restart_of(text: &str, checkpoint: &Path) -> String {
    let r = text.replace(
        GENERATOR,
        &format!(
            "[particles]\nkind = \"from_snapshot\"\npath = \"{}\"\n",
            checkpoint.display()
        ),
    );
    assert_ne!(r, text, "the restart scene replaces the generator");
    r
}

#[test]
fn restart_with_output_every_is_bitwise_and_keeps_the_output_times() {
    // every = 0.0123 is not commensurate with the steps, so output times clip steps; the
    // checkpoint (after 17 steps) lies between two output times.
    let text = tube(1.0, "[output]\nevery = 0.0123\n");
    let s = scene(&text);
    let straight = tmp("straight");
    let a = run(&s, &opts(&straight, &text, Some(40), true)).unwrap();
    let half = tmp("half");
    run(&s, &opts(&half, &text, Some(17), true)).unwrap();
    let cp = half.join("checkpoint.h5");
    let t_cp = read(&cp).time;
    let restart_text = restart_of(&text, &cp);
    let resumed = tmp("resumed");
    let b = run(
        &scene(&restart_text),
        &opts(&resumed, &restart_text, Some(40), true),
    )
    .unwrap();
    let (fa, fb) = (
        read(&straight.join("checkpoint.h5")),
        read(&resumed.join("checkpoint.h5")),
    );
    assert_eq!(fa.step, 40);
    assert_eq!(fa.time.to_bits(), fb.time.to_bits(), "end times differ");
    assert_eq!(
        (fa.x, fa.s, fa.e, fa.alpha_av),
        (fb.x, fb.s, fb.e, fb.alpha_av),
        "state differs after the restart"
    );
    // The restart writes exactly the straight run's output times after the checkpoint.
    let times =
        |paths: &[PathBuf]| -> Vec<u64> { paths.iter().map(|p| read(p).time.to_bits()).collect() };
    let after: Vec<u64> = times(&a.snapshots)
        .into_iter()
        .filter(|&t| f64::from_bits(t) > t_cp)
        .collect();
    assert!(after.len() >= 2, "the test spans output times");
    assert_eq!(times(&b.snapshots), after);
}

#[test]
fn restarts_in_the_entropy_form_are_bitwise_with_either_integrator() {
    // The entropy form evolves A = P / n^Gamma, not e: a restart continues the checkpoint's A
    // (and, for the one-evaluation leapfrog, its last evaluation's predicted A) instead of
    // recomputing A from the primitives, which reproduces the evolved A to round-off only.
    for integrator in ["ssp_rk3", "leapfrog"] {
        let text = tube(
            1.0,
            &format!("[effects]\nthermal = \"entropy\"\n[integrator]\nkind = \"{integrator}\"\n"),
        );
        let s = scene(&text);
        let straight = tmp(&format!("entropy-straight-{integrator}"));
        run(&s, &opts(&straight, &text, Some(30), true)).unwrap();
        let half = tmp(&format!("entropy-half-{integrator}"));
        run(&s, &opts(&half, &text, Some(13), true)).unwrap();
        let cp = read(&half.join("checkpoint.h5"));
        assert!(
            cp.entropy.is_some(),
            "{integrator}: the checkpoint carries A"
        );
        if integrator == "leapfrog" {
            let lf = cp
                .leapfrog
                .as_ref()
                .expect("the leapfrog's last evaluation");
            assert_eq!(lf.entropy.len(), cp.len(), "and its predicted A");
        }
        let restart_text = restart_of(&text, &half.join("checkpoint.h5"));
        let resumed = tmp(&format!("entropy-resumed-{integrator}"));
        run(
            &scene(&restart_text),
            &opts(&resumed, &restart_text, Some(30), true),
        )
        .unwrap();
        let (fa, fb) = (
            read(&straight.join("checkpoint.h5")),
            read(&resumed.join("checkpoint.h5")),
        );
        assert_eq!(fa.step, 30);
        assert_eq!(
            fa.time.to_bits(),
            fb.time.to_bits(),
            "{integrator}: end times differ"
        );
        assert_eq!(
            (fa.x, fa.s, fa.e, fa.alpha_av, fa.entropy),
            (fb.x, fb.s, fb.e, fb.alpha_av, fb.entropy),
            "{integrator}: state differs after the restart"
        );
    }
}

#[test]
fn a_restart_refuses_a_non_positive_entropy_naming_the_dataset() {
    let text = tube(1.0, "[effects]\nthermal = \"entropy\"\n");
    let half = tmp("entropy-bad");
    run(&scene(&text), &opts(&half, &text, Some(3), true)).unwrap();
    let path = half.join("checkpoint.h5");
    let mut cp = read(&path);
    let a = cp.entropy.as_mut().unwrap();
    a[7] = -a[7];
    cp.write(&path).unwrap();
    let restart_text = restart_of(&text, &path);
    let e = run(
        &scene(&restart_text),
        &opts(&tmp("entropy-bad-out"), &restart_text, Some(6), true),
    )
    .unwrap_err()
    .to_string();
    assert!(
        e.contains("entropy") && e.contains("particle 7") && e.contains("must be positive"),
        "{e}"
    );
}

#[test]
fn an_output_interval_below_the_time_resolution_is_refused() {
    // FLRW from t0 = 1: 1 + 1e-17 == 1, the case that spun at 100% CPU.
    let text = "name = \"f\"\ndimension = 1\nend_time = 2.0\n[spacetime]\nkind = \"flrw\"\nt0 = \
                1.0\nexponent = 0.5\n[domain]\nlo = [0.0]\nhi = [1.0]\nperiodic = [true]\n\
                [eos]\nkind = \"ideal_gas\"\ngamma = 1.4\n[particles]\nkind = \"uniform\"\n\
                lattice = \"cubic\"\nspacing = 0.01\nstate = { n = 1.0, p = 1.0 }\n[output]\n\
                every = 1e-17\n";
    let e = Scene::from_toml(text, "flrw.toml").unwrap_err().to_string();
    assert!(
        e.contains("output.every") && e.contains("1.000e17"),
        "error names the key and the count: {e}"
    );
    // 1e-300 (75,512 snapshots in 60 s before) likewise.
    let e = Scene::from_toml(&text.replace("1e-17", "1e-300"), "flrw.toml")
        .unwrap_err()
        .to_string();
    assert!(e.contains("output.every"), "{e}");
    // A fine but sane cadence passes: 1e5 outputs at most.
    assert!(Scene::from_toml(&text.replace("1e-17", "1e-5"), "flrw.toml").is_ok());
}

#[test]
fn impossible_sizes_are_refused_before_allocation_with_the_figure() {
    let text = tube(0.05, "").replace("count_left = 100", "count_left = 1000000000000");
    let s = scene(&text);
    let dir = tmp("huge");
    let e = run(&s, &opts(&dir, &text, None, false))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("particles.count_left") && e.contains("1.500e12"),
        "{e}"
    );
    assert!(!dir.exists(), "nothing is written for a refused scene");
    let e = preflight(&s, "huge.toml").unwrap_err().to_string();
    assert!(
        e.contains("huge.toml") && e.contains("particles.count_left"),
        "{e}"
    );
    // Memory: 1e6 fluid particles in 3D with M6 at eta = 1 (173 listed) need about 2.9 GiB
    // by the model; on a machine with 1 GiB free the run is refused, naming both figures.
    let per = grsph::preflight::fluid_bytes_per_particle(3, 3.0, 1.0);
    let est = Estimate {
        particles: 1e6,
        bytes: 1e6 * per,
        key: "particles.spacing",
    };
    let e = check_size("box.toml", &est, Some(1 << 30))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("particles.spacing") && e.contains("2.9 GiB") && e.contains("1.0 GiB"),
        "{e}"
    );
    assert!(check_size("box.toml", &est, Some(4 << 30)).is_ok());
}

/// The estimate counts the per-particle arrays of the effects a scene switches on: the
/// reconstruction's slopes (twelve f64) and the force matrices (nine f64), nothing otherwise.
#[test]
fn the_memory_estimate_counts_the_effects_arrays() {
    use grsph::preflight::{FORCE_MATRIX_BYTES, SLOPE_BYTES, estimate};
    let per = |extra: &str| {
        let s = Scene::from_toml(&tube(0.1, extra), "tube.toml").unwrap();
        let e = estimate(&s);
        e.bytes / e.particles
    };
    let plain = per("");
    let slopes = per("[effects]\nreconstruction = \"van_leer\"\n");
    let both = per("[effects]\nreconstruction = \"minmod\"\nforce_gradient = \"matrix\"\n");
    // Sums of a few hundred bytes: exact in f64 but for the estimate's own rounding, far below 1e-9.
    assert!(
        (slopes - plain - SLOPE_BYTES).abs() < 1e-9,
        "{plain} {slopes}"
    );
    assert!(
        (both - plain - SLOPE_BYTES - FORCE_MATRIX_BYTES).abs() < 1e-9,
        "{plain} {both}"
    );
}

#[test]
fn without_every_the_first_and_last_states_are_written() {
    let text = tube(0.05, "");
    let dir = tmp("default-output");
    let s = run(&scene(&text), &opts(&dir, &text, None, false)).unwrap();
    assert_eq!(s.snapshots.len(), 2, "{:?}", s.snapshots);
    assert_eq!(read(&s.snapshots[0]).time.to_bits(), 0.0f64.to_bits());
    let last = read(&s.snapshots[1]);
    assert_eq!(last.time.to_bits(), s.time.to_bits());
    assert!((last.time - 0.05).abs() < 1e-15);
}

#[test]
fn overwrite_removes_the_previous_run_and_killed_runs_leave_no_temporaries() {
    let text = tube(0.05, "");
    let dir = tmp("stale");
    std::fs::create_dir_all(&dir).unwrap();
    for f in [
        "snapshot_00007.h5",
        "snapshot_00003.h5.tmp",
        "checkpoint.h5.tmp",
        "diagnostics.csv",
        "notes.txt",
    ] {
        std::fs::write(dir.join(f), b"old").unwrap();
    }
    run(&scene(&text), &opts(&dir, &text, None, true)).unwrap();
    let mut names: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .collect();
    names.sort();
    assert_eq!(
        names,
        [
            "checkpoint.h5",
            "diagnostics.csv",
            "notes.txt",
            "snapshot_00000.h5",
            "snapshot_00001.h5"
        ],
        "only this run's files and the user's own are left"
    );
    // A killed run leaves a temporary but no diagnostics: the next run removes it without
    // --overwrite.
    let dir = tmp("killed");
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("snapshot_00000.h5.tmp"), b"half").unwrap();
    run(&scene(&text), &opts(&dir, &text, None, false)).unwrap();
    assert!(!dir.join("snapshot_00000.h5.tmp").exists());
}

#[test]
fn check_opens_a_restarts_snapshot_and_restarts_must_move_forward() {
    let text = tube(0.05, "");
    let missing = restart_of(&text, Path::new("/nonexistent/checkpoint.h5"));
    let e = preflight(&scene(&missing), "restart.toml")
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("restart.toml") && e.contains("particles.path") && e.contains("nonexistent"),
        "{e}"
    );
    let dir = tmp("check-restart");
    std::fs::create_dir_all(&dir).unwrap();
    let corrupt = dir.join("corrupt.h5");
    std::fs::write(&corrupt, b"not an HDF5 file").unwrap();
    let e = preflight(&scene(&restart_of(&text, &corrupt)), "restart.toml")
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("particles.path") && e.contains("corrupt.h5"),
        "{e}"
    );
    // A checkpoint at t = 0.05; a restart to end_time 0.03 has nothing to run.
    let out = dir.join("run");
    run(&scene(&text), &opts(&out, &text, None, false)).unwrap();
    let cp = out.join("checkpoint.h5");
    let back = restart_of(&text, &cp).replace("end_time = 0.05", "end_time = 0.03");
    let e = preflight(&scene(&back), "restart.toml")
        .unwrap_err()
        .to_string();
    assert!(e.contains("end_time = 0.03"), "{e}");
    let e = run(&scene(&back), &opts(&dir.join("back"), &back, None, false))
        .unwrap_err()
        .to_string();
    assert!(e.contains("end_time = 0.03"), "run refuses too: {e}");
    // The same spacetime kind with another mass is another run.
    let kerr = |m: f64| {
        format!(
            "name = \"g\"\ndimension = 3\nend_time = {{T}}\n[spacetime]\nkind = \
             \"kerr_schild\"\nmass = {m}\nspin = 0.5\n[eos]\nkind = \"dust\"\n[particles]\nkind = \
             \"geodesics\"\nlist = [ {{ x = [10.0, 0.0, 0.0], u = [0.0, 0.3, 0.0] }} ]\n"
        )
    };
    let first = kerr(1.0).replace("{T}", "1.0");
    let gout = dir.join("geo");
    run(&scene(&first), &opts(&gout, &first, None, false)).unwrap();
    let other = kerr(2.0).replace("{T}", "2.0").replace(
        "[particles]\nkind = \"geodesics\"\nlist = [ { x = [10.0, 0.0, 0.0], u = [0.0, 0.3, 0.0] } ]\n",
        &format!(
            "[particles]\nkind = \"from_snapshot\"\npath = \"{}\"\n",
            gout.join("checkpoint.h5").display()
        ),
    );
    let e = preflight(&scene(&other), "other.toml")
        .unwrap_err()
        .to_string();
    assert!(e.contains("mass: 1.0") && e.contains("mass: 2.0"), "{e}");
}

/// A Kerr-Schild dust scene with one listed particle and one orbit.
fn dust(list: &str, orbit_radius: f64, kernel: &str) -> String {
    format!(
        "name = \"g\"\ndimension = 3\nend_time = 1.0\n[spacetime]\nkind = \"kerr_schild\"\nmass \
         = 1.0\nspin = 0.5\n[eos]\nkind = \"dust\"\n{kernel}[particles]\nkind = \"geodesics\"\n\
         list = [ {list} ]\norbits = [ {{ radius = {orbit_radius} }} ]\n"
    )
}

#[test]
fn dust_set_up_errors_name_the_scene_entry() {
    let ok = "{ x = [10.0, 0.0, 0.0], u = [0.0, 0.3, 0.0] }";
    let inside = "{ x = [1.0, 0.0, 0.0], u = [0.0, 0.3, 0.0] }";
    let dir = tmp("dust-keys");
    let text = dust(inside, 6.0, "");
    let e = run(&scene(&text), &opts(&dir, &text, None, false))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("particles.list[0]") && e.contains("horizon"),
        "{e}"
    );
    // `grsph check` (preflight) finds the same before anything is written.
    let e = preflight(&scene(&text), "g.toml").unwrap_err().to_string();
    assert!(
        e.contains("g.toml") && e.contains("particles.list[0]") && e.contains("horizon"),
        "{e}"
    );
    let bad_orbit = dust(ok, 2.0, "");
    let e = preflight(&scene(&bad_orbit), "g.toml")
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("particles.orbits[0]") && e.contains("not timelike"),
        "{e}"
    );
    assert!(preflight(&scene(&dust(ok, 6.0, "")), "g.toml").is_ok());
    // Inside the photon orbit (r = 2.35 M for a = 0.5) no circular orbit is timelike.
    let text = dust(ok, 2.0, "");
    let e = run(&scene(&text), &opts(&dir, &text, None, false))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("particles.orbits[0]") && e.contains("not timelike"),
        "{e}"
    );
    let huge = "{ x = [10.0, 0.0, 0.0], u = [0.0, 1e300, 0.0] }";
    let e = Scene::from_toml(&dust(huge, 6.0, ""), "g.toml")
        .unwrap_err()
        .to_string();
    assert!(e.contains("particles.list[0].u"), "{e}");
    let e = Scene::from_toml(
        &dust(ok, 6.0, "[kernel]\nkind = \"wendland_c2\"\n"),
        "g.toml",
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("kernel.kind"), "as docs/scenes.md says: {e}");
}

#[test]
fn more_threads_than_cores_are_capped_with_a_warning() {
    let dir = tmp("threads");
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("tube.toml");
    std::fs::write(&file, tube(0.01, "")).unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_grsph"))
        .args(["run", file.to_str().unwrap(), "--threads", "3000", "--out"])
        .arg(dir.join("out"))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    assert!(err.contains("--threads 3000 is more than the"), "{err}");
}

/// A scene edited after parsing cannot reach `run` unvalidated: `run` takes a `ValidScene`,
/// which reads as a `Scene` but cannot be changed in place (editing one does not compile), so
/// an edit goes through `into_scene` and `into_valid` again. Marti & Mueller 1 switched to
/// dust is refused there naming the keys, where the dispatch used to reach an `unreachable!`
/// and panic (issue 12).
#[test]
fn a_scene_edited_after_parsing_is_validated_again() {
    let text = grsph::scenes::builtin("marti_mueller_1").unwrap();
    let mut s = scene(text).into_scene();
    s.eos = grsph::io::scene::EosSpec::Dust;
    let e = s.into_valid("edited").unwrap_err().to_string();
    assert!(e.contains("particles.kind") && e.contains("dust"), "{e}");
}
