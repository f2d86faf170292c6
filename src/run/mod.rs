//! Running a scene: one `match` turns the scene into a monomorphised simulation
//! (`Sph<M, K, E, Dm, D>` or `Geodesics<M>`), so that passes a scene does not call for are not
//! in the compiled step at all; then the time loop with snapshots, diagnostics, checkpoints
//! and progress.

use crate::setup::{Seed, eulerian, generate};
use crate::{ActivePasses, RunError};
use grsph_integrate::{
    BlockParams, BlockStats, BlockWork, DriftRhs, LeapfrogParams, Rhs, StepError, TimestepControl,
    Workspace, block_leapfrog, leapfrog_from, leapfrog_kdk, ssp_rk2_from, ssp_rk3_from,
};
use grsph_io::scene::{
    EosSpec, GradientKind, IntegratorKind, KernelKind, ParticlesSpec, ReconstructionKind, Sense,
    SpacetimeSpec,
};
use grsph_io::{Diagnostics, DiagnosticsRow, Scene, Snapshot, ValidScene};
use grsph_kernel::{CubicSpline, Kernel, QuinticSpline, Wendland};
use grsph_metric::{
    Flrw, KerrBoyerLindquist, KerrSchild, Metric, Minkowski, OrbitSense, SchwarzschildIsotropic,
    kerr_circular_omega,
};
use grsph_neighbors::BoxDomain;
use grsph_sph_gr::con2prim::prim2con_w;
use grsph_sph_gr::{
    BlockSystem, Dissipation, DissipationModel, DissipationParams, Eos, ForceGradient, Geodesics,
    GradientEstimate, Ideal, IdealGas, Limiter, Polytrope, Reconstruction, Sph, SphParams, State,
};
use rayon::prelude::*;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

mod dispatch;
mod dust;
mod fluid;
mod init;
mod time_loop;

use dispatch::*;
pub use dust::check_geodesics;
use dust::*;
use fluid::*;
use init::*;
use time_loop::*;

/// How to run.
#[derive(Clone, Debug, Default)]
pub struct RunOptions {
    /// Output folder (created if missing).
    pub out_dir: PathBuf,
    /// The scene file's text, stored in every snapshot.
    pub scene_text: String,
    /// Show a progress bar (only drawn when stderr is a terminal).
    pub progress: bool,
    /// Set to request a clean stop: a checkpoint is written and the run returns.
    pub stop: Option<Arc<AtomicBool>>,
    /// Stop after this many steps (counted from step 0), writing a checkpoint.
    pub max_steps: Option<u64>,
    /// Replace an existing run's outputs in `out_dir`.
    pub overwrite: bool,
}

/// What a run did.
#[derive(Clone, Debug, PartialEq)]
pub struct RunSummary {
    /// Steps taken in total (including before a restart).
    pub steps: u64,
    /// Final simulation time.
    pub time: f64,
    /// The passes the run executed.
    pub passes: ActivePasses,
    /// Snapshots written.
    pub snapshots: Vec<PathBuf>,
    /// Pictures written beside them (`output.render = true`).
    pub renders: Vec<PathBuf>,
    /// The checkpoint written at the end or on interruption.
    pub checkpoint: PathBuf,
    /// True if stopped by the stop flag or `max_steps`.
    pub interrupted: bool,
    /// Particle count.
    pub particles: usize,
    /// Steps that failed at the chosen time step and were repeated from their start with
    /// halved steps (see [`MAX_STEP_HALVINGS`]).
    pub retried_steps: u64,
}

/// How often one step may be repeated with a halved time step after a con2prim or density
/// failure before the run stops: 10 halvings reach dt / 1024.
///
/// An explicit stage can take a state out of the physical region that the exact flow never
/// leaves. The canonical case: a cold particle at rest next to a hot one is kicked in the
/// first forward-Euler stage; its momentum grows by dt F while its energy (eq. 39, whose work
/// term carries the particle's own velocity, still zero) does not, so its kinetic energy,
/// O(dt^2), must come out of an internal energy that is too small. Halving dt shrinks that
/// demand by four while the heating from dissipation shrinks by two. Every retry is reported.
pub const MAX_STEP_HALVINGS: u32 = 10;

/// Repeated steps listed one by one on stderr.
const LISTED_RETRIES: u64 = 10;
const LISTED_RETRIES_PLUS_ONE: u64 = LISTED_RETRIES + 1;

/// The passes a scene calls for, resolved from the scene alone (what `run` will execute; the
/// runner's summary reports the same set from the compiled types, and a test checks they
/// agree).
pub fn resolve_passes(scene: &Scene) -> ActivePasses {
    let dust = matches!(scene.eos, EosSpec::Dust);
    let e = &scene.effects;
    ActivePasses {
        neighbour_search: !dust,
        pair_loop: !dust,
        gravity: !matches!(scene.spacetime, SpacetimeSpec::Minkowski),
        dtg: matches!(scene.spacetime, SpacetimeSpec::Flrw { .. }),
        viscosity: !dust && e.viscosity,
        conductivity: !dust && e.conductivity,
        viscosity_switch: !dust && e.viscosity && e.switch,
        grad_h: !dust && e.grad_h,
        reconstruction: !dust && e.viscosity && e.reconstruction != ReconstructionKind::None,
        matrix_forces: !dust && e.force_gradient == GradientKind::Matrix,
        self_gravity: !dust && e.self_gravity,
        entropy: !dust && e.thermal == grsph_io::scene::ThermalKind::Entropy,
    }
}

/// Runs a validated scene (a scene edited in code is validated again by
/// [`Scene::into_valid`] before it can run).
pub fn run(scene: &ValidScene, opts: &RunOptions) -> Result<RunSummary, RunError> {
    // The time loop runs on a worker of rayon's pool (the current one, or the global one):
    // parallel passes then start from a worker's own deque instead of the pool's injector
    // queue, which allocates, so that steps allocate nothing between neighbour-list rebuilds.
    rayon::scope(|_| run_on_worker(scene, opts))
}

fn run_on_worker(scene: &Scene, opts: &RunOptions) -> Result<RunSummary, RunError> {
    // The dispatch below relies on every combination it meets having passed validation,
    // which the `ValidScene` type guarantees.
    // Refused before anything is allocated (a restart's count is checked once its snapshot
    // is read).
    crate::preflight::check_size(
        &format!("scene {}", scene.name),
        &crate::preflight::estimate(scene),
        crate::preflight::available_memory(),
    )?;
    match scene.spacetime {
        SpacetimeSpec::Minkowski => by_dim_flat(Minkowski, scene, opts),
        SpacetimeSpec::Flrw { t0, exponent } => {
            by_dim_flat(Flrw::new(t0, exponent).map_err(param)?, scene, opts)
        }
        SpacetimeSpec::SchwarzschildIsotropic { mass } => by_eos::<_, 3>(
            SchwarzschildIsotropic::new(mass).map_err(param)?,
            scene,
            opts,
        ),
        SpacetimeSpec::KerrSchild { mass, spin } => {
            by_eos::<_, 3>(KerrSchild::new(mass, spin).map_err(param)?, scene, opts)
        }
        SpacetimeSpec::KerrBoyerLindquist { mass, spin } => by_eos::<_, 3>(
            KerrBoyerLindquist::new(mass, spin).map_err(param)?,
            scene,
            opts,
        ),
    }
}

fn param(e: grsph_metric::ParamError) -> RunError {
    RunError::Setup(e.to_string())
}

fn prepare_out_dir(dir: &Path, overwrite: bool) -> Result<(), RunError> {
    std::fs::create_dir_all(dir)
        .map_err(|e| RunError::Output(format!("{}: cannot create: {e}", dir.display())))?;
    let diag = dir.join("diagnostics.csv");
    if diag.exists() && !overwrite {
        return Err(RunError::Output(format!(
            "{} already holds a run (diagnostics.csv); choose another --out or pass --overwrite",
            dir.display()
        )));
    }
    // Half-written files of a killed run are never valid; with --overwrite the previous run's
    // own outputs go too, so the folder holds this run's files only. Other files are kept.
    let entries = std::fs::read_dir(dir)
        .map_err(|e| RunError::Output(format!("{}: cannot list: {e}", dir.display())))?;
    for entry in entries {
        let entry =
            entry.map_err(|e| RunError::Output(format!("{}: cannot list: {e}", dir.display())))?;
        let name = entry.file_name();
        let Some(name) = name.to_str() else { continue };
        let stale = is_run_temporary(name) || overwrite && is_run_output(name);
        if stale && entry.path().is_file() {
            std::fs::remove_file(entry.path()).map_err(|e| {
                RunError::Output(format!("{}: cannot remove: {e}", entry.path().display()))
            })?;
        }
    }
    Ok(())
}

/// A file the run writes: `snapshot_NNNNN.h5` (and its picture `snapshot_NNNNN.png`),
/// `checkpoint.h5`, `diagnostics.csv`, and for a star on an orbit `debris.csv`,
/// `fallback.csv` and `fallback.png`.
fn is_run_output(name: &str) -> bool {
    name == "checkpoint.h5"
        || name == "diagnostics.csv"
        || name == "debris.csv"
        || name == "fallback.csv"
        || name == "fallback.png"
        || name
            .strip_prefix("snapshot_")
            .and_then(|r| r.strip_suffix(".h5").or_else(|| r.strip_suffix(".png")))
            .is_some_and(|d| !d.is_empty() && d.bytes().all(|b| b.is_ascii_digit()))
}

/// A run output's temporary (written first, then renamed onto the output).
fn is_run_temporary(name: &str) -> bool {
    name.strip_suffix(".tmp").is_some_and(is_run_output)
}
