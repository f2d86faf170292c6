//! Running a scene through the same path as `grsph run`, and reading back what it wrote.

use grsph::run::{RunOptions, RunSummary, run};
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
}

/// Runs scene text into `root/<name>`, replacing an earlier validation run there.
pub(crate) fn run_scene(root: &Path, name: &str, text: &str) -> Result<Output, String> {
    let scene = Scene::from_toml(text, name).map_err(|e| e.to_string())?;
    let dir = root.join(name);
    let opts = RunOptions {
        out_dir: dir.clone(),
        scene_text: text.to_owned(),
        progress: false,
        overwrite: true,
        ..RunOptions::default()
    };
    let start = Instant::now();
    let summary = run(&scene, &opts).map_err(|e| format!("{name}: {e}"))?;
    let wall = start.elapsed().as_secs_f64();
    let path = summary
        .snapshots
        .last()
        .ok_or_else(|| format!("{name}: the run wrote no snapshot"))?;
    let last = Snapshot::read(path).map_err(|e| e.to_string())?;
    Ok(Output {
        summary,
        last,
        wall,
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
