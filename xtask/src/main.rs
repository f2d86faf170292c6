//! Project automation, run as `cargo xtask <command>` (alias in `.cargo/config.toml`).
//!
//! - `ci`: what CI runs: `cargo fmt --check`, `cargo clippy --workspace --all-targets -D warnings`,
//!   `deny`, `cargo package` of the published crates (the libraries verified: each builds from its
//!   package; the `grsph` binary package checked without a rebuild),
//!   then `test`.
//! - `test`: the whole test suite: unit, integration and property tests of every crate, benches
//!   compiled and run once in test mode, doc tests, and the quick validation subset and accuracy
//!   sweep (`crates/validate/tests/quick.rs` runs `grsph-validate --quick` and `accuracy
//!   --quick` in the test build, which spares CI a second, release, build of the workspace). Installs the Python h5py and yt packages
//!   first if they are missing (the snapshot tests open snapshots with them).
//! - `deny`: `cargo deny check bans licenses sources` (the checks that work offline), installing
//!   cargo-deny first if it is missing.
//! - `bench [--summary]`: every criterion benchmark of the workspace on one thread
//!   (`RAYON_NUM_THREADS=1 cargo bench --workspace`), the SPH passes again on two threads, then
//!   `docs/benchmarks.md`: the mean times criterion recorded in `target/criterion`, per
//!   particle for the SPH passes, with the two-thread speedup (`--summary` writes the table
//!   from the recorded results only).
//! - `accuracy [--quick]`: the accuracy-against-cost sweep (`grsph-validate accuracy`,
//!   release build): `docs/accuracy.md` and `docs/accuracy/*.png`, or
//!   `target/accuracy/quick/` (`--quick`, a subset of about a minute that CI runs).
//! - `validate [--quick]`: the validation suite (`crates/validate`, release build): scenes
//!   against exact solutions, a table on stdout, `docs/validation.md` and plots (the full suite)
//!   or `target/validate/quick/` (`--quick`, the subset CI runs). Fails when a threshold fails.
//!
//! Each step prints what it runs and stops at the first failure with that step's exit code.

use std::process::{Command, ExitCode};
use std::time::Instant;

const USAGE: &str = "usage: cargo xtask <ci | test | deny | bench [--summary] | validate [--quick] | accuracy [--quick]>";

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let steps: Vec<Step> = match args.first().map(String::as_str) {
        Some("ci") => [fmt_check(), clippy()]
            .into_iter()
            .chain(deny())
            .chain(package())
            .chain(tests())
            .collect(),
        Some("test") => tests(),
        Some("deny") => deny(),
        Some("bench") => {
            let summary_only = match args.get(1).map(String::as_str) {
                None => false,
                Some("--summary") if args.len() == 2 => true,
                _ => {
                    eprintln!("{USAGE}");
                    return ExitCode::from(2);
                }
            };
            if !summary_only {
                let mut one = cargo(&["bench", "--workspace", "--locked"]);
                one.env = Some(("RAYON_NUM_THREADS", "1"));
                let mut two = cargo(&[
                    "bench",
                    "-p",
                    "grsph-sph-gr",
                    "--bench",
                    "passes",
                    "--locked",
                ]);
                two.env = Some(("RAYON_NUM_THREADS", "2"));
                let code = run_all(&[one, two]);
                if code != ExitCode::SUCCESS {
                    return code;
                }
            }
            return bench_summary();
        }
        Some(task @ ("validate" | "accuracy")) => {
            let quick = match args.get(1).map(String::as_str) {
                None => false,
                Some("--quick") if args.len() == 2 => true,
                _ => {
                    eprintln!("{USAGE}");
                    return ExitCode::from(2);
                }
            };
            vec![if task == "validate" {
                validate(quick)
            } else {
                accuracy(quick)
            }]
        }
        _ => {
            eprintln!("{USAGE}");
            return ExitCode::from(2);
        }
    };
    if args.len() > 1 && !matches!(args[0].as_str(), "validate" | "accuracy" | "bench") {
        eprintln!("unexpected arguments {:?}\n{USAGE}", &args[1..]);
        return ExitCode::from(2);
    }
    run_all(&steps)
}

/// One command of a task: the program and its arguments.
struct Step {
    program: String,
    args: Vec<&'static str>,
    /// One environment variable to set for the command.
    env: Option<(&'static str, &'static str)>,
}

fn cargo(args: &[&'static str]) -> Step {
    Step {
        program: std::env::var("CARGO").unwrap_or_else(|_| "cargo".to_owned()),
        args: args.to_vec(),
        env: None,
    }
}

fn fmt_check() -> Step {
    cargo(&["fmt", "--all", "--check"])
}

fn clippy() -> Step {
    cargo(&[
        "clippy",
        "--workspace",
        "--all-targets",
        "--locked",
        "--",
        "-D",
        "warnings",
    ])
}

/// `cargo package` of every published crate. The eight libraries are verified: each is built
/// from its packaged files alone against the others' packages, so a file a crate needs but does
/// not ship, or a manifest that crates.io would refuse, fails here. The `grsph` binary package
/// is packaged with the libraries (it resolves against their packages, not crates.io) but
/// without the verification build (its file list and manifest are still checked): verifying it
/// rebuilds plotters and the whole dispatch from scratch, about five of CI's thirty minutes,
/// for sources the test step compiles anyway.
fn package() -> Vec<Step> {
    clear_packaged_sources();
    let mut libs = vec!["package", "--workspace", "--locked", "--allow-dirty"];
    for excluded in ["grsph-validate", "xtask", "grsph"] {
        libs.extend(["--exclude", excluded]);
    }
    let mut all = vec![
        "package",
        "--workspace",
        "--no-verify",
        "--locked",
        "--allow-dirty",
    ];
    for excluded in ["grsph-validate", "xtask"] {
        all.extend(["--exclude", excluded]);
    }
    vec![cargo(&libs), cargo(&all)]
}

/// Removes the sources of this workspace's own crates that an earlier `cargo package` extracted
/// from its temporary local registry into `$CARGO_HOME/registry/src/-<hash>/grsph-*`. Cargo
/// reuses such a folder when name and version match, so on a machine that packaged an older
/// state of the same version the verification would build against the old sources (seen here:
/// a trait signature changed, and the package check built the dependent crate against the
/// previous one). Folders of registries with a URL (crates.io) are not touched.
fn clear_packaged_sources() {
    let home = std::env::var_os("CARGO_HOME")
        .map(std::path::PathBuf::from)
        .or_else(|| std::env::var_os("HOME").map(|h| std::path::Path::new(&h).join(".cargo")));
    let Some(src) = home.map(|h| h.join("registry/src")) else {
        return;
    };
    let Ok(registries) = std::fs::read_dir(&src) else {
        return;
    };
    for reg in registries.flatten() {
        if !reg.file_name().to_string_lossy().starts_with('-') {
            continue;
        }
        let Ok(crates) = std::fs::read_dir(reg.path()) else {
            continue;
        };
        for c in crates.flatten() {
            if c.file_name().to_string_lossy().starts_with("grsph-") {
                let _ = std::fs::remove_dir_all(c.path());
            }
        }
    }
}

fn tests() -> Vec<Step> {
    let mut steps = Vec::new();
    // The snapshot tests open files with h5py and yt (the GADGET-HDF5 layout); both are
    // installed here when missing.
    for module in ["h5py", "yt"] {
        let have = Command::new("python3")
            .args(["-c", &format!("import {module}")])
            .output()
            .is_ok_and(|o| o.status.success());
        if !have {
            steps.push(Step {
                program: "python3".to_owned(),
                args: vec!["-m", "pip", "install", "--quiet", module],
                env: None,
            });
        }
    }
    steps.extend([
        cargo(&["test", "--workspace", "--all-targets", "--locked"]),
        cargo(&["test", "--workspace", "--doc", "--locked"]),
    ]);
    steps
}

fn validate(quick: bool) -> Step {
    let mut args = vec!["run", "--release", "--locked", "-p", "grsph-validate", "--"];
    if quick {
        args.push("--quick");
    }
    cargo(&args)
}

fn accuracy(quick: bool) -> Step {
    let mut args = vec![
        "run",
        "--release",
        "--locked",
        "-p",
        "grsph-validate",
        "--",
        "accuracy",
    ];
    if quick {
        args.push("--quick");
    }
    cargo(&args)
}

fn deny() -> Vec<Step> {
    let mut steps = Vec::new();
    let have_deny = Command::new("cargo")
        .args(["deny", "--version"])
        .output()
        .is_ok_and(|o| o.status.success());
    if !have_deny {
        steps.push(cargo(&["install", "cargo-deny", "--locked"]));
    }
    steps.push(cargo(&["deny", "check", "bans", "licenses", "sources"]));
    steps
}

fn run_all(steps: &[Step]) -> ExitCode {
    for step in steps {
        let shown = match step.env {
            Some((k, v)) => format!("{k}={v} {} {}", step.program, step.args.join(" ")),
            None => format!("{} {}", step.program, step.args.join(" ")),
        };
        eprintln!("xtask: running `{shown}`");
        let start = Instant::now();
        let mut cmd = Command::new(&step.program);
        cmd.args(&step.args);
        if let Some((k, v)) = step.env {
            cmd.env(k, v);
        }
        let status = cmd.status();
        match status {
            Ok(s) if s.success() => {
                eprintln!(
                    "xtask: `{shown}` passed in {:.1} s",
                    start.elapsed().as_secs_f64()
                );
            }
            Ok(s) => {
                eprintln!("xtask: `{shown}` failed ({s})");
                return ExitCode::from(u8::try_from(s.code().unwrap_or(1)).unwrap_or(1));
            }
            Err(e) => {
                eprintln!("xtask: could not start `{shown}`: {e}");
                return ExitCode::from(1);
            }
        }
    }
    ExitCode::SUCCESS
}

/// Writes `docs/benchmarks.md` from criterion's `target/criterion/<id>/new/estimates.json`.
fn bench_summary() -> ExitCode {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let dir = root.join("target/criterion");
    if !dir.is_dir() {
        eprintln!(
            "xtask: {} not found: run `cargo xtask bench` first",
            dir.display()
        );
        return ExitCode::from(1);
    }
    // Benchmark ids may be nested (group/function/parameter): every folder holding
    // new/estimates.json is one benchmark, named by its path below target/criterion.
    let mut rows = Vec::new();
    let mut stack = vec![dir.clone()];
    while let Some(d) = stack.pop() {
        let Ok(entries) = std::fs::read_dir(&d) else {
            continue;
        };
        for e in entries.flatten() {
            let p = e.path();
            if !p.is_dir()
                || p.file_name()
                    .is_some_and(|f| f == "new" || f == "base" || f == "report")
            {
                continue;
            }
            let est = p.join("new/estimates.json");
            if let Ok(text) = std::fs::read_to_string(&est) {
                let Some((mean, se)) = mean_ns(&text) else {
                    eprintln!("xtask: {}: no mean estimate found", est.display());
                    return ExitCode::from(1);
                };
                let id = p
                    .strip_prefix(&dir)
                    .map_or_else(|_| p.display().to_string(), |r| r.display().to_string());
                rows.push((id, mean, se));
            }
            stack.push(p);
        }
    }
    rows.sort_by(|a, b| a.0.cmp(&b.0));
    let mut md = String::from(
        "<!-- Generated by `cargo xtask bench`; do not edit by hand. -->\n\n# Benchmarks\n\n\
         Mean time per iteration as criterion recorded it in `target/criterion` on the machine \
         that ran `cargo xtask bench` (what each bench measures: `benches/README.md`). Every \
         bench runs on one thread (`RAYON_NUM_THREADS=1`); the SPH passes \
         (`sph_passes_3d_1e5_<threads>t`, 97,336 particles) run on one and on two threads, \
         with the time per particle (per particle-step for `rk3_step`) and the two-thread \
         speedup.\n\n\
         | benchmark | mean | standard error | per particle | speedup on 2 threads |\n\
         |---|---|---|---|---|\n",
    );
    const PASS_PARTICLES: f64 = 97_336.0;
    for (id, mean, se) in &rows {
        let per = if id.starts_with("sph_passes_3d_1e5") {
            human(mean / PASS_PARTICLES)
        } else {
            String::new()
        };
        let speedup = id
            .strip_prefix("sph_passes_3d_1e5_1t")
            .and_then(|rest| {
                let two = format!("sph_passes_3d_1e5_2t{rest}");
                rows.iter()
                    .find(|r| r.0 == two)
                    .map(|r| format!("{:.2}", mean / r.1))
            })
            .unwrap_or_default();
        md.push_str(&format!(
            "| {id} | {} | {} | {per} | {speedup} |\n",
            human(*mean),
            human(*se)
        ));
    }
    let out = root.join("docs/benchmarks.md");
    if let Err(e) = std::fs::write(&out, md) {
        eprintln!("xtask: {}: {e}", out.display());
        return ExitCode::from(1);
    }
    eprintln!("xtask: wrote {} ({} benchmarks)", out.display(), rows.len());
    ExitCode::SUCCESS
}

/// The mean's point estimate and standard error (ns) from criterion's estimates.json, whose
/// layout is {"mean":{"confidence_interval":{...},"point_estimate":X,"standard_error":Y},...}.
fn mean_ns(json: &str) -> Option<(f64, f64)> {
    let mean = &json[json.find("\"mean\"")?..];
    let number = |key: &str| -> Option<f64> {
        let at = mean.find(key)? + key.len();
        let rest = mean[at..].trim_start_matches([':', ' ']);
        let end = rest.find([',', '}'])?;
        rest[..end].trim().parse().ok()
    };
    Some((number("\"point_estimate\"")?, number("\"standard_error\"")?))
}

fn human(ns: f64) -> String {
    if ns >= 1e9 {
        format!("{:.3} s", ns / 1e9)
    } else if ns >= 1e6 {
        format!("{:.3} ms", ns / 1e6)
    } else if ns >= 1e3 {
        format!("{:.3} us", ns / 1e3)
    } else {
        format!("{ns:.2} ns")
    }
}
