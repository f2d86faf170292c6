//! Project automation, run as `cargo xtask <command>` (alias in `.cargo/config.toml`).
//!
//! - `ci`: what CI runs: `cargo fmt --check`, `cargo clippy --workspace --all-targets -D warnings`,
//!   `deny`, then `test`.
//! - `test`: the whole test suite: unit, integration and property tests of every crate, benches
//!   compiled and run once in test mode, and doc tests. Installs the Python h5py package first
//!   if it is missing (the snapshot test opens a snapshot with it).
//! - `deny`: `cargo deny check bans licenses sources` (the checks that work offline), installing
//!   cargo-deny first if it is missing.
//! - `validate [--quick]`: the validation suite (`crates/validate`, release build): scenes
//!   against exact solutions, a table on stdout, `docs/validation.md` and plots (the full suite)
//!   or `target/validate/quick/` (`--quick`, the subset CI runs). Fails when a threshold fails.
//!
//! Each step prints what it runs and stops at the first failure with that step's exit code.

use std::process::{Command, ExitCode};
use std::time::Instant;

const USAGE: &str = "usage: cargo xtask <ci | test | deny | validate [--quick]>";

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let steps: Vec<Step> = match args.first().map(String::as_str) {
        Some("ci") => [fmt_check(), clippy()]
            .into_iter()
            .chain(deny())
            .chain(tests())
            .chain([validate(true)])
            .collect(),
        Some("test") => tests(),
        Some("deny") => deny(),
        Some("validate") => match args.get(1).map(String::as_str) {
            None => vec![validate(false)],
            Some("--quick") if args.len() == 2 => vec![validate(true)],
            _ => {
                eprintln!("{USAGE}");
                return ExitCode::from(2);
            }
        },
        _ => {
            eprintln!("{USAGE}");
            return ExitCode::from(2);
        }
    };
    if args.len() > 1 && args[0] != "validate" {
        eprintln!("unexpected arguments {:?}\n{USAGE}", &args[1..]);
        return ExitCode::from(2);
    }
    run_all(&steps)
}

/// One command of a task: the program and its arguments.
struct Step {
    program: String,
    args: Vec<&'static str>,
}

fn cargo(args: &[&'static str]) -> Step {
    Step {
        program: std::env::var("CARGO").unwrap_or_else(|_| "cargo".to_owned()),
        args: args.to_vec(),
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

fn tests() -> Vec<Step> {
    let mut steps = Vec::new();
    let have_h5py = Command::new("python3")
        .args(["-c", "import h5py"])
        .output()
        .is_ok_and(|o| o.status.success());
    if !have_h5py {
        steps.push(Step {
            program: "python3".to_owned(),
            args: vec!["-m", "pip", "install", "--quiet", "h5py"],
        });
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
        let shown = format!("{} {}", step.program, step.args.join(" "));
        eprintln!("xtask: running `{shown}`");
        let start = Instant::now();
        let status = Command::new(&step.program).args(&step.args).status();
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
