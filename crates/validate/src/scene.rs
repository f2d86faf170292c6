//! Running a scene through the same path as `grsph run`, and reading back what it wrote.

use grsph::run::{RunOptions, RunSummary, run};
use grsph_io::scene::{
    DomainSpec, EffectsSpec, EosSpec, IntegratorSpec, KernelSpec, OutputSpec, ParticlesSpec,
    SpacetimeSpec,
};
use grsph_io::{Scene, Snapshot};
use std::path::Path;
use std::time::Instant;

/// What one run produced.
pub(crate) struct Output {
    /// The run's summary (steps, particles, snapshots).
    pub(crate) summary: RunSummary,
    /// The last snapshot.
    pub(crate) last: Snapshot,
    /// Wall time of the run, seconds.
    pub(crate) wall: f64,
    /// CPU time (user + system, all threads) of the run, seconds; NaN for a run read back
    /// that did not record it.
    pub(crate) cpu: f64,
}

/// The file beside a run's snapshots recording its wall and CPU time ("wall cpu", seconds).
const USAGE_FILE: &str = "validate_usage.txt";

/// This process's CPU time (user + system over all its threads, seconds), from Linux's
/// /proc/self/stat (NaN elsewhere). Its times are in clock ticks of 1/100 s (USER_HZ, fixed by
/// the Linux ABI).
pub(crate) fn process_cpu_seconds() -> f64 {
    std::fs::read_to_string("/proc/self/stat")
        .ok()
        .and_then(|s| {
            // Fields after the command name (which may hold spaces) in parentheses.
            let rest = s.rsplit_once(')')?.1;
            let f: Vec<&str> = rest.split_whitespace().collect();
            // utime and stime are fields 14 and 15 of the full line, 12 and 13 of the rest.
            let ut: f64 = f.get(11)?.parse().ok()?;
            let st: f64 = f.get(12)?.parse().ok()?;
            Some((ut + st) / 100.0)
        })
        .unwrap_or(f64::NAN)
}

/// Sum of the wall times of the runs since the last [`take_wall`] (bits of an f64).
static WALL_SUM: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);

fn add_wall(w: f64) {
    let old = f64::from_bits(WALL_SUM.load(std::sync::atomic::Ordering::Relaxed));
    WALL_SUM.store((old + w).to_bits(), std::sync::atomic::Ordering::Relaxed);
}

/// The summed wall time of the runs since the last call (runs read back count with the wall
/// time they recorded).
pub(crate) fn take_wall() -> f64 {
    f64::from_bits(WALL_SUM.swap(0, std::sync::atomic::Ordering::Relaxed))
}

/// Whether earlier complete runs of the same scene text are read back instead of re-run
/// (`--reuse`; set once at start-up).
pub(crate) static REUSE: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

/// The snapshot files a run wrote into `dir`, in order.
pub(crate) fn snapshot_paths(dir: &Path) -> Result<Vec<std::path::PathBuf>, String> {
    let mut snapshots: Vec<_> = std::fs::read_dir(dir)
        .map_err(|e| format!("{}: {e}", dir.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            p.file_name()
                .and_then(|f| f.to_str())
                .is_some_and(|f| f.starts_with("snapshot_") && f.ends_with(".h5"))
        })
        .collect();
    snapshots.sort();
    Ok(snapshots)
}

/// Reads back a complete earlier run of exactly `text` in `dir`, if there is one: its
/// snapshots in order, the last one at the scene's end time and holding the same scene text,
/// and the wall time from the diagnostics table's last row.
fn reuse(dir: &Path, text: &str, scene: &Scene) -> Option<Output> {
    let snapshots = snapshot_paths(dir).ok()?;
    let last = Snapshot::read(snapshots.last()?).ok()?;
    if last.scene != text || (last.time - scene.end_time).abs() > 1e-9 * scene.end_time.max(1.0) {
        return None;
    }
    let diag = std::fs::read_to_string(dir.join("diagnostics.csv")).ok()?;
    let wall = diag.lines().last()?.rsplit(',').next()?.parse().ok()?;
    let cpu = std::fs::read_to_string(dir.join(USAGE_FILE))
        .ok()
        .and_then(|u| u.split_whitespace().nth(1)?.parse().ok())
        .unwrap_or(f64::NAN);
    Some(Output {
        summary: RunSummary {
            steps: last.step,
            time: last.time,
            passes: grsph::run::resolve_passes(scene),
            snapshots,
            // Validation scenes do not draw their snapshots.
            renders: Vec::new(),
            checkpoint: dir.join("checkpoint.h5"),
            interrupted: false,
            particles: last.len(),
            // Repeated steps are reported on stderr, not kept in the run's files.
            retried_steps: 0,
        },
        last,
        wall,
        cpu,
    })
}

/// A scene with the tables a validation scene leaves at their defaults: no seed, no box,
/// the default kernel, effects, integrator and output (the problems set what they vary).
pub(crate) fn base_scene(
    name: &str,
    dimension: usize,
    end_time: f64,
    spacetime: SpacetimeSpec,
    eos: EosSpec,
    particles: ParticlesSpec,
) -> Scene {
    Scene {
        name: name.to_owned(),
        description: String::new(),
        dimension,
        end_time,
        seed: 0,
        spacetime,
        domain: DomainSpec::default(),
        eos,
        kernel: KernelSpec::default(),
        particles,
        effects: EffectsSpec::default(),
        integrator: IntegratorSpec::default(),
        output: OutputSpec::default(),
    }
}

/// The scene's text as the run stores it: the scene written as TOML and read back (so that
/// what runs is exactly what the snapshots record).
pub(crate) fn scene_text(scene: &Scene) -> Result<String, String> {
    scene.to_toml().map_err(|e| e.to_string())
}

/// The run folders this invocation has run: a later section asking for the same name and
/// text reads the run back instead of repeating it (its wall time is counted once).
static RAN: std::sync::Mutex<Vec<std::path::PathBuf>> = std::sync::Mutex::new(Vec::new());

/// Runs a scene into `root/<name>`, replacing an earlier validation run there (or, with
/// `--reuse`, reading that run back if it ran the same text to the end; a run this
/// invocation already made is always read back).
pub(crate) fn run_scene(root: &Path, name: &str, scene: &Scene) -> Result<Output, String> {
    let text = &scene_text(scene)?;
    let scene = Scene::from_toml(text, name).map_err(|e| e.to_string())?;
    let dir = root.join(name);
    let ran = RAN.lock().is_ok_and(|r| r.contains(&dir));
    if ran && let Some(out) = reuse(&dir, text, &scene) {
        return Ok(out);
    }
    if REUSE.load(std::sync::atomic::Ordering::Relaxed)
        && let Some(out) = reuse(&dir, text, &scene)
    {
        add_wall(out.wall);
        return Ok(out);
    }
    let opts = RunOptions {
        out_dir: dir.clone(),
        scene_text: text.to_owned(),
        progress: false,
        overwrite: true,
        ..RunOptions::default()
    };
    // A usage record left by an earlier run in this folder is not this run's.
    let _ = std::fs::remove_file(dir.join(USAGE_FILE));
    let start = Instant::now();
    let cpu_start = process_cpu_seconds();
    let summary = run(&scene, &opts).map_err(|e| format!("{name}: {e}"))?;
    let wall = start.elapsed().as_secs_f64();
    // The runs of one invocation are serial, so the process's CPU time between these two
    // readings is this run's.
    let cpu = process_cpu_seconds() - cpu_start;
    add_wall(wall);
    std::fs::write(dir.join(USAGE_FILE), format!("{wall} {cpu}\n"))
        .map_err(|e| format!("{name}: {}: {e}", dir.join(USAGE_FILE).display()))?;
    if let Ok(mut r) = RAN.lock() {
        r.push(dir.clone());
    }
    let path = summary
        .snapshots
        .last()
        .ok_or_else(|| format!("{name}: the run wrote no snapshot"))?;
    let last = Snapshot::read(path).map_err(|e| e.to_string())?;
    Ok(Output {
        summary,
        last,
        wall,
        cpu,
    })
}

/// Reads every snapshot a run wrote, in order.
pub(crate) fn all_snapshots(out: &Output) -> Result<Vec<Snapshot>, String> {
    out.summary
        .snapshots
        .iter()
        .map(|p| Snapshot::read(p).map_err(|e| e.to_string()))
        .collect()
}
