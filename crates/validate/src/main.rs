//! The grsph validation suite (`cargo xtask validate [--quick]`): each problem runs through the
//! scene machinery a user runs (`grsph::run::run` on scene text), is compared with an exact
//! solution from `grsph-exact`, and reports errors, convergence orders and pass/fail against
//! thresholds stated with their reasons. Writes a table to stdout, a markdown report and PNG
//! plots; the full suite writes `docs/validation.md` and `docs/validation/*.png`, `--quick`
//! writes `target/validate/quick/`. Exits non-zero when a threshold fails. `--reuse` reads back
//! runs whose folder already holds a complete run of the same scene text (to regenerate the
//! report after changing the analysis); `--only NAME[,NAME...]` runs the named problems into the quick folder.

mod accuracy;
mod plot;
mod problems;
mod scene;

use std::fmt::Write as _;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

/// Comparison of a measured value with its threshold.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Cmp {
    /// Must be at most the threshold.
    AtMost,
    /// Must be at least the threshold.
    AtLeast,
}

/// One pass/fail criterion.
pub(crate) struct Check {
    pub(crate) what: String,
    pub(crate) value: f64,
    pub(crate) cmp: Cmp,
    pub(crate) threshold: f64,
    pub(crate) why: String,
}

impl Check {
    pub(crate) fn new(what: &str, value: f64, cmp: Cmp, threshold: f64, why: &str) -> Self {
        Self {
            what: what.to_owned(),
            value,
            cmp,
            threshold,
            why: why.to_owned(),
        }
    }

    pub(crate) fn pass(&self) -> bool {
        match self.cmp {
            Cmp::AtMost => self.value <= self.threshold,
            Cmp::AtLeast => self.value >= self.threshold,
        }
    }
}

/// What one problem reports.
#[derive(Default)]
pub(crate) struct Section {
    pub(crate) title: String,
    /// Markdown: a description and a table of the runs.
    pub(crate) body: String,
    pub(crate) checks: Vec<Check>,
    /// PNG file names in the plot folder.
    pub(crate) plots: Vec<String>,
    /// Wall time of all its runs, seconds.
    pub(crate) wall: f64,
}

/// Where runs and plots go, and which subset runs.
pub(crate) struct Ctx {
    pub(crate) runs: PathBuf,
    pub(crate) plots: PathBuf,
    /// The `--quick` subset: fewer resolutions where a problem is costly.
    pub(crate) quick: bool,
}

fn fmt_value(v: f64) -> String {
    if v == 0.0 {
        "0".to_owned()
    } else if v.abs() >= 1e-3 && v.abs() < 1e4 {
        format!("{v:.4}")
    } else {
        format!("{v:.3e}")
    }
}

#[allow(clippy::print_stdout)]
fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    // `accuracy [--quick | --only PROBLEM]`: the accuracy-against-cost sweep (`--only`: one
    // problem of the full sweep, reported under target/accuracy/only); `--run-one DIR [MAX_STEPS]`: one
    // of its runs, in a child process.
    match args.first().map(String::as_str) {
        Some("accuracy") => {
            let (quick, only) = match (args.get(1).map(String::as_str), args.get(2)) {
                (None, None) => (false, None),
                (Some("--quick"), None) => (true, None),
                (Some("--only"), Some(key)) if args.len() == 3 => (false, Some(key.clone())),
                _ => {
                    eprintln!("usage: grsph-validate accuracy [--quick | --only PROBLEM]");
                    return ExitCode::from(2);
                }
            };
            return accuracy::main(quick, only.as_deref());
        }
        Some("riemann-l1") => {
            let window = match (args.get(2), args.get(3)) {
                (Some(lo), Some(hi)) => match (lo.parse(), hi.parse()) {
                    (Ok(lo), Ok(hi)) => Some((lo, hi)),
                    _ => None,
                },
                _ => None,
            };
            let Some(path) = args.get(1).filter(|_| args.len() == 2 || window.is_some()) else {
                eprintln!("usage: grsph-validate riemann-l1 SNAPSHOT [LO HI]");
                return ExitCode::from(2);
            };
            return match problems::riemann_l1(std::path::Path::new(path), window) {
                Ok(line) => {
                    println!("{line}");
                    ExitCode::SUCCESS
                }
                Err(e) => {
                    eprintln!("riemann-l1: {e}");
                    ExitCode::FAILURE
                }
            };
        }
        Some("riemann-profile") => {
            let parsed = match (args.get(2), args.get(3), args.get(4)) {
                (Some(lo), Some(hi), Some(bins)) if args.len() == 5 => {
                    match (lo.parse(), hi.parse(), bins.parse()) {
                        (Ok(lo), Ok(hi), Ok(bins)) => Some(((lo, hi), bins)),
                        _ => None,
                    }
                }
                _ => None,
            };
            let (Some(path), Some((window, bins))) = (args.get(1), parsed) else {
                eprintln!("usage: grsph-validate riemann-profile SNAPSHOT LO HI BINS");
                return ExitCode::from(2);
            };
            return match problems::riemann_profile(std::path::Path::new(path), window, bins) {
                Ok(csv) => {
                    print!("{csv}");
                    ExitCode::SUCCESS
                }
                Err(e) => {
                    eprintln!("riemann-profile: {e}");
                    ExitCode::FAILURE
                }
            };
        }
        Some("--run-one") => {
            let Some(dir) = args.get(1) else {
                eprintln!("usage: grsph-validate --run-one DIR [MAX_STEPS]");
                return ExitCode::from(2);
            };
            let max = args.get(2).and_then(|m| m.parse().ok());
            return accuracy::run_one(std::path::Path::new(dir), max);
        }
        _ => {}
    }
    // `--only NAME[,NAME...]` runs the named problems (the report then holds only them).
    let (mut quick, mut only) = (false, None);
    let mut it = args.iter();
    while let Some(a) = it.next() {
        match a.as_str() {
            "--quick" => quick = true,
            "--only" => only = it.next().cloned(),
            "--reuse" => scene::REUSE.store(true, std::sync::atomic::Ordering::Relaxed),
            _ => {
                eprintln!(
                    "usage: grsph-validate [--quick] [--only PROBLEM[,PROBLEM...]] [--reuse]"
                );
                return ExitCode::from(2);
            }
        }
    }
    // The workspace root (this crate lives in crates/validate).
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..");
    let (report_path, plots) = if quick || only.is_some() {
        let d = root.join("target/validate/quick");
        (d.join("validation.md"), d.join("plots"))
    } else {
        (
            root.join("docs/validation.md"),
            root.join("docs/validation"),
        )
    };
    let ctx = Ctx {
        runs: root.join("target/validate/runs"),
        plots,
        quick,
    };
    for d in [&ctx.runs, &ctx.plots] {
        if let Err(e) = std::fs::create_dir_all(d) {
            eprintln!("{}: cannot create: {e}", d.display());
            return ExitCode::FAILURE;
        }
    }
    plot::init_fonts();
    let threads = std::thread::available_parallelism().map_or(1, |n| n.get());
    let start = Instant::now();
    let mut sections = Vec::new();
    for problems::Problem {
        name,
        quick: in_quick,
        run: problem,
    } in problems::all()
    {
        if (quick && !in_quick)
            || only
                .as_deref()
                .is_some_and(|o| !o.split(',').any(|k| k == name))
        {
            continue;
        }
        eprintln!("validate: {name} ...");
        let t = Instant::now();
        let _ = scene::take_wall();
        let mut s = match problem(&ctx) {
            Ok(s) => s,
            Err(e) => Section {
                title: name.to_owned(),
                body: format!("The problem did not complete: {e}\n"),
                checks: vec![Check::new(
                    "completed",
                    0.0,
                    Cmp::AtLeast,
                    1.0,
                    "every problem must run",
                )],
                ..Section::default()
            },
        };
        // The simulations' own wall time (runs read back with --reuse count with the time
        // they recorded); the analysis adds little.
        s.wall = scene::take_wall();
        let analysis = t.elapsed().as_secs_f64();
        let failed = s.checks.iter().filter(|c| !c.pass()).count();
        eprintln!(
            "validate: {name}: {} checks, {failed} failed, runs {:.1} s (this invocation {analysis:.1} s)",
            s.checks.len(),
            s.wall
        );
        sections.push(s);
    }
    let total: f64 = sections.iter().map(|s| s.wall).sum();
    let invocation = start.elapsed().as_secs_f64();

    // Summary table (stdout and report).
    let mut table = String::new();
    let _ = writeln!(
        table,
        "| problem | check | value | threshold | result | wall (s) |"
    );
    let _ = writeln!(table, "|---|---|---|---|---|---|");
    let mut failures = 0;
    for s in &sections {
        for (k, c) in s.checks.iter().enumerate() {
            let op = match c.cmp {
                Cmp::AtMost => "<=",
                Cmp::AtLeast => ">=",
            };
            if !c.pass() {
                failures += 1;
            }
            let _ = writeln!(
                table,
                "| {} | {} | {} | {op} {} | {} | {} |",
                if k == 0 { s.title.as_str() } else { "" },
                c.what,
                fmt_value(c.value),
                fmt_value(c.threshold),
                if c.pass() { "pass" } else { "**FAIL**" },
                if k == 0 {
                    format!("{:.1}", s.wall)
                } else {
                    String::new()
                }
            );
        }
    }
    println!("{table}");
    println!(
        "{} checks, {failures} failed; runs {total:.0} s, this invocation {invocation:.0} s, {threads} threads",
        sections.iter().map(|s| s.checks.len()).sum::<usize>()
    );

    let mut md = String::new();
    let _ = writeln!(
        md,
        "<!-- Generated by `cargo xtask validate{}`; do not edit by hand. -->\n",
        if quick { " --quick" } else { "" }
    );
    let _ = writeln!(md, "# Validation report\n");
    // CI runs the quick subset in the test profile (debug assertions on); same figures, slower.
    let build = if cfg!(debug_assertions) {
        "in a build with debug assertions (the test profile)"
    } else {
        "in release mode"
    };
    let _ = writeln!(
        md,
        "Every problem below runs through the scene machinery (`grsph::run::run` on a scene \
         file's text, exactly as `grsph run` does), {build} on {threads} threads, and \
         is compared with the exact solutions of the `grsph-exact` crate. L1 errors are \
         volume-weighted means over the stated window, sum_a V_a |q_a - q_exact(x_a)| / sum_a V_a \
         with V_a = nu_a / N_a; orders are least-squares slopes of ln L1 against ln(linear \
         resolution) (or against ln(1/dt) for the time-integration problems). Each threshold's \
         reason is given with it; a failed threshold is reported, never loosened. The wall \
         times are the simulations' own (total {total:.0} s); `--quick` (what CI runs) is the \
         subset of cheap problems that pass.\n"
    );
    let _ = writeln!(md, "## Summary\n\n{table}");
    for s in &sections {
        let _ = writeln!(md, "## {}\n\n{}", s.title, s.body);
        if !s.checks.is_empty() {
            let _ = writeln!(md, "Thresholds:\n");
            for c in &s.checks {
                let _ = writeln!(
                    md,
                    "- {}: {} ({}). {}",
                    c.what,
                    fmt_value(c.value),
                    if c.pass() { "pass" } else { "**FAIL**" },
                    c.why
                );
            }
            let _ = writeln!(md);
        }
        for p in &s.plots {
            let rel = if quick {
                format!("plots/{p}")
            } else {
                format!("validation/{p}")
            };
            let _ = writeln!(md, "![{p}]({rel})\n");
        }
    }
    if let Err(e) = std::fs::write(&report_path, md) {
        eprintln!("{}: cannot write: {e}", report_path.display());
        return ExitCode::FAILURE;
    }
    eprintln!("validate: report written to {}", report_path.display());
    if failures > 0 {
        ExitCode::FAILURE
    } else {
        ExitCode::SUCCESS
    }
}
