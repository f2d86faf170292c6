//! Scenes, the runner and the command line: built-in scenes validate and run, only the passes a
//! scene calls for execute, checkpoints restart bit for bit, snapshots open in h5py, and bad
//! input gets a clear error naming the file, key and value, with no partial output.

use crate::common;

use common::{opts, tmp};
use grsph::io::{Scene, Snapshot};
use grsph::run::run;
use grsph::sph::passes::counts;
use std::path::Path;
use std::process::Command;

/// A small 1D shock tube; `extra` replaces the spacetime/effects tables.
fn tube(spacetime: &str, effects: &str) -> String {
    format!(
        r#"
name = "tube"
dimension = 1
end_time = 0.05
{spacetime}
[domain]
lo = [-0.5]
hi = [1.5]
[eos]
kind = "ideal_gas"
gamma = 1.4
[particles]
kind = "riemann"
interface = 0.5
count_left = 100
left = {{ n = 1.0, p = 1.0 }}
right = {{ n = 0.5, p = 0.2 }}
{effects}
"#
    )
}

#[test]
fn every_builtin_scene_validates_and_its_passes_resolve_as_compiled() {
    for (name, text) in grsph::scenes::BUILTIN {
        let s = Scene::from_toml(text, name).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_eq!(&s.name, name, "scene name matches its key");
        let scratch = tmp(name);
        let summary =
            run(&s, &opts(&scratch, text, Some(1), true)).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_eq!(summary.passes, grsph::run::resolve_passes(&s), "{name}");
    }
}

/// Runs `f` on a worker of a fresh two-thread rayon pool.
fn own_pool<T: Send>(f: impl FnOnce() -> T + Send) -> T {
    rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .expect("a rayon pool")
        .install(f)
}

#[test]
fn passes_that_are_off_never_run() {
    // Minimal: Minkowski, no dissipation.
    let text = tube(
        "[spacetime]\nkind = \"minkowski\"",
        "[effects]\nviscosity = false\nconductivity = false",
    );
    let scene = Scene::from_toml(&text, "tube").unwrap();
    // The runner counts on the rayon worker it runs on: read the counters there, on a pool
    // of this test's own (the global pool's workers also run other tests' jobs under
    // `cargo test`, which would add their passes).
    let (before, s, c) = own_pool(|| {
        let before = counts();
        let scratch = tmp("minimal");
        let s = run(&scene, &opts(&scratch, &text, Some(5), true)).unwrap();
        (before, s, counts())
    });
    assert!(
        c.density > before.density && c.pair_loop > before.pair_loop,
        "hydro ran"
    );
    assert_eq!(
        c.gravity, before.gravity,
        "no gravity source terms on Minkowski"
    );
    assert_eq!(c.dtg, before.dtg, "no d_t g term on a static spacetime");
    assert_eq!(
        c.viscosity, before.viscosity,
        "no viscosity when switched off"
    );
    assert_eq!(
        c.conductivity, before.conductivity,
        "no conductivity when switched off"
    );
    assert_eq!(
        c.entropy, before.entropy,
        "no entropy recovery in the energy form"
    );
    assert_eq!(s.passes.to_string(), "neighbour_search,pair_loop,grad_h");

    // The entropy form: its recovery of e runs, once per step at least.
    let text = tube(
        "[spacetime]\nkind = \"minkowski\"",
        "[effects]\nviscosity = false\nconductivity = false\nthermal = \"entropy\"",
    );
    let scene = Scene::from_toml(&text, "tube").unwrap();
    let (before, s, c) = own_pool(|| {
        let before = counts();
        let scratch = tmp("entropy-pass");
        let s = run(&scene, &opts(&scratch, &text, Some(5), true)).unwrap();
        (before, s, counts())
    });
    assert!(
        c.entropy >= before.entropy + 5,
        "the entropy form's recovery ran"
    );
    assert_eq!(
        s.passes.to_string(),
        "neighbour_search,pair_loop,grad_h,entropy"
    );
    assert_eq!(s.passes, grsph::run::resolve_passes(&scene));

    // FLRW with dissipation: every pass runs.
    // end_time is absolute: FLRW's clock starts at t0.
    let text = tube("[spacetime]\nkind = \"flrw\"\nt0 = 1.0\nexponent = 0.5", "")
        .replace("end_time = 0.05", "end_time = 1.05");
    let scene = Scene::from_toml(&text, "tube").unwrap();
    // The runner counts on the rayon worker it runs on: read the counters there, on a pool
    // of this test's own (the global pool's workers also run other tests' jobs under
    // `cargo test`, which would add their passes).
    let (before, c) = own_pool(|| {
        let before = counts();
        let scratch = tmp("full");
        run(&scene, &opts(&scratch, &text, Some(3), true)).unwrap();
        (before, counts())
    });
    assert!(
        c.gravity > before.gravity
            && c.dtg > before.dtg
            && c.viscosity > before.viscosity
            && c.conductivity > before.conductivity
    );

    // Dust: no neighbour search and no pair loop at all.
    let text = grsph::scenes::builtin("circular_orbit_kerr").unwrap();
    let scene = Scene::from_toml(text, "kerr").unwrap();
    // The runner counts on the rayon worker it runs on: read the counters there, on a pool
    // of this test's own (the global pool's workers also run other tests' jobs under
    // `cargo test`, which would add their passes).
    let (before, s, c) = own_pool(|| {
        let before = counts();
        let scratch = tmp("dust");
        let s = run(&scene, &opts(&scratch, text, Some(20), true)).unwrap();
        (before, s, counts())
    });
    assert!(c.geodesic > before.geodesic && c.gravity > before.gravity);
    assert_eq!(
        (c.density, c.pair_loop),
        (before.density, before.pair_loop),
        "dust needs no neighbours"
    );
    assert_eq!(s.passes.to_string(), "gravity");
}

fn read_all(path: &Path) -> Snapshot {
    Snapshot::read(path).unwrap_or_else(|e| panic!("{e}"))
}

#[test]
fn checkpoint_restart_is_bitwise_identical() {
    let text =
        tube("[spacetime]\nkind = \"minkowski\"", "").replace("end_time = 0.05", "end_time = 1.0");
    let scene = Scene::from_toml(&text, "tube").unwrap();
    let straight = tmp("straight");
    run(&scene, &opts(&straight, &text, Some(40), true)).unwrap();
    let half = tmp("half");
    run(&scene, &opts(&half, &text, Some(20), true)).unwrap();
    let cp = half.join("checkpoint.h5");
    let restart_text = text.replace(
        "[particles]\nkind = \"riemann\"\ninterface = 0.5\ncount_left = 100\nleft = { n = 1.0, p = 1.0 }\nright = { n = 0.5, p = 0.2 }",
        &format!("[particles]\nkind = \"from_snapshot\"\npath = \"{}\"", cp.display()),
    );
    assert_ne!(
        restart_text, text,
        "the restart scene replaces the generator"
    );
    let restart = Scene::from_toml(&restart_text, "restart").unwrap();
    let resumed = tmp("resumed");
    run(&restart, &opts(&resumed, &restart_text, Some(40), true)).unwrap();
    let (a, b) = (
        read_all(&straight.join("checkpoint.h5")),
        read_all(&resumed.join("checkpoint.h5")),
    );
    assert_eq!(a.step, 40);
    assert_eq!(a.time.to_bits(), b.time.to_bits());
    assert_eq!(
        (a.x.clone(), a.s.clone(), a.e.clone(), a.alpha_av.clone()),
        (b.x, b.s, b.e, b.alpha_av),
        "state differs after restart"
    );
    assert_eq!(a.h_guess, b.h_guess);
}

#[test]
fn snapshots_open_in_h5py_with_fields_and_attributes() {
    let text = tube("[spacetime]\nkind = \"minkowski\"", "");
    let scene = Scene::from_toml(&text, "tube").unwrap();
    let dir = tmp("h5py");
    let s = run(&scene, &opts(&dir, &text, Some(3), true)).unwrap();
    let snap = &s.snapshots[0];
    let script = format!(
        r#"
import h5py, sys
f = h5py.File(r"{}", "r")
n = int(f.attrs["n_particles"])
need = ["x", "v", "nu", "n_comp", "n", "u", "p", "h", "s", "e", "theta", "id"]
missing = [k for k in need if k not in f]
assert not missing, missing
assert f["x"].shape == (n, 3) and f["s"].shape == (n, 3) and f["nu"].shape == (n,)
for a in ["time", "step", "scene", "spacetime", "passes", "code_version", "units"]:
    assert a in f.attrs, a
assert f.attrs["spacetime"].decode() == "minkowski"
assert "pair_loop" in f.attrs["passes"].decode()
assert "name = \"tube\"" in f.attrs["scene"].decode()
assert abs(f["nu"][:].sum() - {}) < 1e-12
print("ok", n)
"#,
        snap.display(),
        read_all(snap).nu.iter().sum::<f64>()
    );
    let out = Command::new("python3")
        .arg("-c")
        .arg(&script)
        .output()
        .expect("python3 runs (installed by .ci/run)");
    assert!(
        out.status.success(),
        "h5py check failed: {}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
}

/// Runs the binary and returns (exit code, stderr).
fn grsph(args: &[&str]) -> (i32, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_grsph"))
        .args(args)
        .output()
        .unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stderr).into_owned() + &String::from_utf8_lossy(&out.stdout),
    )
}

/// Writes `text` to a scene file and checks that `grsph run` fails naming each of `needles`,
/// leaving no output folder behind.
fn rejects(tag: &str, text: &str, needles: &[&str]) {
    let dir = tmp(tag);
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join(format!("{tag}.toml"));
    std::fs::write(&file, text).unwrap();
    let out = dir.join("out");
    let (code, msg) = grsph(&[
        "run",
        file.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 2, "{tag}: exit code, message: {msg}");
    assert!(!msg.contains("panicked"), "{tag}: panicked: {msg}");
    for n in needles {
        assert!(msg.contains(n), "{tag}: message lacks {n:?}: {msg}");
    }
    assert!(
        !out.exists(),
        "{tag}: partial output left in {}",
        out.display()
    );
}

#[test]
fn bad_input_gets_a_clear_error_and_no_output() {
    let good = tube("[spacetime]\nkind = \"minkowski\"", "");
    rejects(
        "unknown_key",
        &good.replace("end_time = 0.05", "end_time = 0.05\nend_tme = 1.0"),
        &["unknown_key.toml", "end_tme"],
    );
    rejects(
        "wrong_type",
        &good.replace("end_time = 0.05", "end_time = \"soon\""),
        &["wrong_type.toml", "end_time"],
    );
    rejects(
        "negative_density",
        &good.replace("n = 0.5", "n = -0.5"),
        &["particles.right.n", "-0.5"],
    );
    rejects(
        "zero_pressure",
        &good.replace("p = 0.2", "p = 0.0"),
        &["particles.right.p", "0"],
    );
    rejects(
        "superluminal",
        &good.replace("p = 0.2 }", "p = 0.2, v = [1.0, 0.0, 0.0] }"),
        &["particles.right.v", "1.0"],
    );
    rejects(
        "gamma",
        &good.replace("gamma = 1.4", "gamma = 2.5"),
        &["eos.gamma", "2.5"],
    );
    rejects(
        "empty",
        &good.replace("count_left = 100", "count_left = 0"),
        &["particles.count_left", "empty"],
    );
    // Every invalid value in the file is named at once, not the first only (issue 12).
    rejects(
        "several",
        &(good
            .replace("n = 0.5", "n = -0.5")
            .replace("gamma = 1.4", "gamma = 2.5")
            .replace("count_left = 100", "count_left = 0")
            + "[integrator]\ncourant = -0.3\n"),
        &[
            "several.toml: 4 invalid values",
            "eos.gamma = 2.5",
            "particles.count_left = 0",
            "particles.right.n = -0.5",
            "integrator.courant = -0.3",
        ],
    );
    rejects(
        "unstable_courant",
        &(good.clone() + "[integrator]\ncourant = 2.5\n"),
        &["integrator.courant = 2.5", "at most 1"],
    );
    // Self-gravity is 3D only; an opening angle without it would be silently unused.
    rejects(
        "self_gravity_1d",
        &tube(
            "[spacetime]\nkind = \"minkowski\"",
            "[effects]\nself_gravity = true",
        ),
        &["effects.self_gravity = true", "dimension = 3"],
    );
    rejects(
        "opening_angle_alone",
        &tube(
            "[spacetime]\nkind = \"minkowski\"",
            "[effects]\nopening_angle = 0.3",
        ),
        &[
            "effects.opening_angle = 0.3",
            "without effects.self_gravity",
        ],
    );
    // The entropy form needs the ideal gas and the kernel-gradient forces; a relative
    // viscous signal speed needs a viscosity.
    rejects(
        "entropy_matrix",
        &tube(
            "[spacetime]\nkind = \"minkowski\"",
            "[effects]\nthermal = \"entropy\"\nforce_gradient = \"matrix\"",
        ),
        &["effects.thermal = entropy", "force_gradient"],
    );
    rejects(
        "signal_without_viscosity",
        &tube(
            "[spacetime]\nkind = \"minkowski\"",
            "[effects]\nviscosity = false\nconductivity = false\nsignal_speed = \"relative\"",
        ),
        &["effects.signal_speed = relative", "viscosity = false"],
    );
    rejects(
        "thermal_unknown",
        &tube(
            "[spacetime]\nkind = \"minkowski\"",
            "[effects]\nthermal = \"enthalpy\"",
        ),
        &["thermal", "enthalpy"],
    );
    // A star's orbit: the inclination in [0, 90] degrees (the sense is its own key), the
    // eccentricity in (0, 1].
    let star = |orbit: &str| {
        format!(
            "name = \"orbit\"\ndimension = 3\nend_time = 1.0\n[spacetime]\nkind = \"kerr_schild\"\n\
             mass = 1.0\nspin = 0.9\n[eos]\nkind = \"ideal_gas\"\ngamma = 1.6666666666666667\n\
             [particles]\nkind = \"star\"\nmass = 1.0\nradius = 1.0\nindex = 1.5\ncount = 100\n\
             mass_unit = 1e6\norbit = {orbit}\n[effects]\nself_gravity = true\n"
        )
    };
    rejects(
        "orbit_ranges",
        &star("{ beta = 1.0, inclination = 120.0, eccentricity = 1.5 }"),
        &[
            "particles.orbit.inclination = 120",
            "particles.orbit.eccentricity = 1.5",
        ],
    );
    rejects(
        "orbit_circular",
        &star("{ beta = 1.0, eccentricity = 0.0 }"),
        &["particles.orbit.eccentricity = 0", "(0, 1]"],
    );
    let horizon = r#"
name = "plunge"
dimension = 3
end_time = 1.0
[spacetime]
kind = "kerr_schild"
mass = 1.0
spin = 0.5
[eos]
kind = "dust"
[particles]
kind = "geodesics"
list = [{ x = [1.2, 0.0, 0.0], u = [0.0, 0.0, 0.0] }]
"#;
    rejects(
        "inside_horizon",
        horizon,
        &["particle 0", "inside the horizon", "1.2"],
    );
    let (code, msg) = grsph(&["run", "/nonexistent/scene.toml"]);
    assert_eq!(code, 2);
    assert!(
        msg.contains("/nonexistent/scene.toml") && msg.contains("cannot read"),
        "{msg}"
    );
}

/// A snapshot write that fails part way through (its temporary name leads to /dev/full, where
/// every write fails with "no space left") is an error naming the file; the file already at
/// that name is kept byte for byte and no temporary is left.
#[cfg(target_os = "linux")]
#[test]
fn a_snapshot_write_that_fails_part_way_keeps_the_earlier_file() {
    let text = tube("[spacetime]\nkind = \"minkowski\"", "");
    let scene = Scene::from_toml(&text, "tube").unwrap();
    let dir = tmp("full-disk");
    let s = run(&scene, &opts(&dir, &text, None, true)).unwrap();
    let earlier = std::fs::read(&s.snapshots[0]).unwrap();
    let snap = read_all(&s.snapshots[1]);
    let tmp_name = dir.join("snapshot_00000.h5.tmp");
    std::os::unix::fs::symlink("/dev/full", &tmp_name).unwrap();
    let e = snap.write(&s.snapshots[0]).unwrap_err().to_string();
    assert!(
        e.contains("snapshot_00000.h5") && e.contains("cannot write"),
        "{e}"
    );
    assert_eq!(std::fs::read(&s.snapshots[0]).unwrap(), earlier);
    assert!(
        std::fs::symlink_metadata(&tmp_name).is_err(),
        "the temporary is left"
    );
    // The same write to a name with room succeeds and reads back as written.
    snap.write(&s.snapshots[0]).unwrap();
    assert_eq!(
        read_all(&s.snapshots[0]).time.to_bits(),
        snap.time.to_bits()
    );
}

#[test]
fn corrupt_or_truncated_snapshots_are_errors() {
    let text = tube("[spacetime]\nkind = \"minkowski\"", "");
    let scene = Scene::from_toml(&text, "tube").unwrap();
    let dir = tmp("corrupt");
    let s = run(&scene, &opts(&dir, &text, Some(2), true)).unwrap();
    let bytes = std::fs::read(&s.checkpoint).unwrap();
    let truncated = dir.join("truncated.h5");
    std::fs::write(&truncated, &bytes[..bytes.len() / 2]).unwrap();
    let garbage = dir.join("garbage.h5");
    std::fs::write(&garbage, b"this is not an HDF5 file at all").unwrap();
    for bad in [&truncated, &garbage] {
        let (code, msg) = grsph(&["info", bad.to_str().unwrap()]);
        assert_eq!(code, 2, "{msg}");
        assert!(
            msg.contains(bad.to_str().unwrap()) && !msg.contains("panicked"),
            "{msg}"
        );
        let restart = text.replace(
            "[particles]\nkind = \"riemann\"\ninterface = 0.5\ncount_left = 100\nleft = { n = 1.0, p = 1.0 }\nright = { n = 0.5, p = 0.2 }",
            &format!("[particles]\nkind = \"from_snapshot\"\npath = \"{}\"", bad.display()),
        );
        let file = dir.join("restart.toml");
        std::fs::write(&file, &restart).unwrap();
        let out = dir.join("restart_out");
        let (code, msg) = grsph(&[
            "run",
            file.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ]);
        assert_eq!(code, 2, "{msg}");
        assert!(msg.contains(bad.to_str().unwrap()), "{msg}");
        assert!(!out.exists(), "no partial output");
    }
    let (code, msg) = grsph(&["info", s.checkpoint.to_str().unwrap()]);
    assert_eq!(code, 0, "{msg}");
    assert!(
        msg.contains("particles") && msg.contains("checkpoint true"),
        "{msg}"
    );
}

#[test]
fn command_line_lists_and_checks_scenes() {
    let (code, msg) = grsph(&["scenes"]);
    assert_eq!(code, 0);
    for (name, _) in grsph::scenes::BUILTIN {
        assert!(msg.contains(name), "{name} missing from: {msg}");
    }
    let (code, msg) = grsph(&["check", "marti_mueller_2"]);
    assert_eq!(code, 0, "{msg}");
    assert!(msg.contains("valid"));
}

#[test]
fn ctrl_c_writes_a_checkpoint_and_exits_cleanly() {
    let dir = tmp("ctrlc");
    std::fs::create_dir_all(&dir).unwrap();
    // A long run: many orbits of one dust particle with a small step.
    let text = grsph::scenes::builtin("circular_orbit_kerr")
        .unwrap()
        .replace("end_time = 1000.0", "end_time = 1.0e9")
        .replace("max_dt = 0.5", "max_dt = 0.01")
        // At most 1e5 scheduled snapshots per run (`MAX_SNAPSHOTS`).
        .replace("every = 100.0", "every = 1.0e5");
    let file = dir.join("long.toml");
    std::fs::write(&file, &text).unwrap();
    let out = dir.join("out");
    let mut child = Command::new(env!("CARGO_BIN_EXE_grsph"))
        .args([
            "run",
            file.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ])
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    // Wait until the run has started writing, then interrupt it.
    let start = std::time::Instant::now();
    while !out.join("diagnostics.csv").exists() {
        assert!(start.elapsed().as_secs() < 60, "run did not start");
        std::thread::sleep(std::time::Duration::from_millis(50));
    }
    std::thread::sleep(std::time::Duration::from_millis(300));
    let status = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(status.success());
    let code = child.wait().unwrap().code();
    assert_eq!(code, Some(130), "interrupted runs exit with 130");
    let cp = read_all(&out.join("checkpoint.h5"));
    assert!(
        cp.step > 0 && cp.h_guess.is_some(),
        "checkpoint written at step {}",
        cp.step
    );
}

/// The lattice generators fill the box at the requested density. On a periodic regular
/// lattice every particle has the same neighbourhood, so the kernel sum of eq. (14) is the
/// same at every particle, and the start-up's calibration (all nu scaled by the ratio of
/// target to summed N) makes it the requested n to round-off and the h iteration's tolerance.
#[test]
fn lattice_generators_reproduce_the_requested_density() {
    for (tag, lattice, d) in [
        ("cubic2d", "cubic", 2),
        ("hex2d", "hexagonal", 2),
        ("cubic3d", "cubic", 3),
    ] {
        let dims = |v: f64| vec![format!("{v}"); d].join(", ");
        let text = format!(
            r#"
name = "{tag}"
dimension = {d}
end_time = 0.01
[spacetime]
kind = "minkowski"
[domain]
lo = [{lo}]
hi = [{hi}]
periodic = [{per}]
[eos]
kind = "ideal_gas"
gamma = 1.6666666666666667
[particles]
kind = "uniform"
lattice = "{lattice}"
spacing = 0.0625
state = {{ n = 2.0, p = 1.0 }}
"#,
            lo = dims(0.0),
            hi = dims(1.0),
            per = vec!["true"; d].join(", ")
        );
        let scene = Scene::from_toml(&text, tag).unwrap();
        let dir = tmp(tag);
        let s = run(&scene, &opts(&dir, &text, Some(1), true)).unwrap();
        let snap = read_all(&s.snapshots[0]);
        assert_eq!(snap.len(), 16usize.pow(d as u32), "{tag}: particle count");
        for a in 0..snap.len() {
            assert!(
                (snap.n[a] / 2.0 - 1.0).abs() < 1e-12,
                "{tag}: n = {} at {a}",
                snap.n[a]
            );
        }
    }
    // A blast: hot inside the radius, cold outside.
    let text = r#"
name = "blast"
dimension = 2
end_time = 0.01
[spacetime]
kind = "minkowski"
[domain]
lo = [0.0, 0.0]
hi = [1.0, 1.0]
periodic = [true, true]
[eos]
kind = "ideal_gas"
gamma = 1.4
[particles]
kind = "blast"
spacing = 0.05
ambient = { n = 1.0, p = 0.01 }
p_blast = 10.0
radius = 0.2
center = [0.5, 0.5, 0.0]
"#;
    let scene = Scene::from_toml(text, "blast").unwrap();
    let scratch = tmp("blast");
    let s = run(&scene, &opts(&scratch, text, Some(1), true)).unwrap();
    let snap = read_all(&s.snapshots[0]);
    let hot = snap.p.iter().filter(|&&p| p > 1.0).count();
    // Lattice points within r = 0.2 of the centre: about pi 0.2^2 / 0.05^2 = 50.
    assert!((40..=60).contains(&hot), "{hot} hot particles");
}

/// A restart checks the spacetime's parameters, not only its name: a checkpoint written on
/// Kerr with M = 1, a = 0.9 restarted on a different mass or spin is refused naming both
/// (issue 12).
#[test]
fn a_restart_on_another_mass_or_spin_is_refused() {
    let text = grsph::scenes::builtin("circular_orbit_kerr").unwrap();
    let scene = Scene::from_toml(text, "orbit").unwrap();
    let first = tmp("kerr_first");
    let s = run(&scene, &opts(&first, text, Some(3), true)).unwrap();
    let mut ok = 0;
    for (key, from, to) in [
        ("mass", "mass = 1.0", "mass = 1.5"),
        ("spin", "spin = 0.9", "spin = 0.5"),
    ] {
        assert!(text.contains(from), "{key}: the built-in scene sets {from}");
        let start = text.find("[particles]").unwrap();
        let end = text[start + 1..]
            .find("\n[")
            .map_or(text.len(), |i| start + 1 + i);
        let restart = format!(
            "{}[particles]\nkind = \"from_snapshot\"\npath = \"{}\"\n{}",
            &text[..start],
            s.checkpoint.display(),
            &text[end..]
        )
        .replace(from, to);
        let scene = Scene::from_toml(&restart, key).unwrap_or_else(|e| panic!("{key}: {e}"));
        let e = run(
            &scene,
            &opts(&tmp(&format!("kerr_{key}")), &restart, Some(3), true),
        )
        .unwrap_err()
        .to_string();
        assert!(
            e.contains("the snapshot was run on") && e.contains(to.split(" = ").nth(1).unwrap()),
            "{key}: {e}"
        );
        ok += 1;
    }
    assert_eq!(ok, 2);
}
