//! Checks made before anything is allocated or written: the particle count and memory a scene
//! asks for, against the machine, and a restart's snapshot against its scene. `grsph check`
//! and `run` share them, so a scene that passes `check` does not fail these at the start of a
//! run.

use crate::RunError;
use grsph_io::Snapshot;
use grsph_io::scene::{EosSpec, GradientKind, ParticlesSpec, ReconstructionKind, Scene};
use std::path::Path;

/// Bytes per fluid particle that do not grow with the neighbour number: the state and the
/// integrator's stages, the derived quantities, the pair loop's packed records, snapshot
/// buffers. With [`BYTES_PER_LISTED`] this bounds the measured peaks of the 3D box (M6 at
/// 113 neighbours, 173 listed: 2.16 KiB per particle at 97,336 particles and 1.88 KiB at 1e6,
/// peak RSS, 2 threads; docs/performance.md, "Memory"), whose model figure is 3.0 KiB: the
/// bound is kept for the k-d tree's rebuild, which holds three lists at once.
pub const FLUID_FIXED_BYTES: f64 = 1024.0;

/// Bytes per listed candidate (the lists reach (1 + skin) R h), a bound set by a rebuild
/// through the k-d tree, where the gather rows and their transpose (4 bytes per entry each, u32
/// indices) and the merged, gap-encoded lists are alive together. The kept lists take about
/// 1.04 bytes per entry over a Morton-ordered 3D set and 2 over one in random order at 1e6
/// particles (`grsph_neighbors::Row`; a rebuild on linked cells holds about 1.1 lists).
pub const BYTES_PER_LISTED: f64 = 12.0;

/// Peak bytes per particle of a fluid run in `d` dimensions with smoothing lengths of `eta`
/// particle spacings and a kernel of support `support` (in units of h): [`FLUID_FIXED_BYTES`]
/// plus [`BYTES_PER_LISTED`] per candidate within (1 + skin) R eta spacings (the solver's
/// default skin, `SphParams::skin`).
pub fn fluid_bytes_per_particle(d: usize, support: f64, eta: f64) -> f64 {
    let reach = (1.0 + grsph_sph_gr::SphParams::default().skin) * support * eta;
    let listed = match d {
        1 => 2.0 * reach,
        2 => std::f64::consts::PI * reach * reach,
        _ => 4.0 / 3.0 * std::f64::consts::PI * reach.powi(3),
    };
    FLUID_FIXED_BYTES + BYTES_PER_LISTED * listed
}

/// Bytes per particle of the reconstruction's slopes (`effects.reconstruction`): d_j S_i and
/// d_j u, twelve f64.
pub const SLOPE_BYTES: f64 = std::mem::size_of::<grsph_sph_gr::reconstruct::Slopes>() as f64;

/// Bytes per particle of the matrix-corrected force gradients (`effects.force_gradient =
/// "matrix"`): one 3 x 3 matrix of f64.
pub const FORCE_MATRIX_BYTES: f64 = std::mem::size_of::<[[f64; 3]; 3]>() as f64;

/// [`fluid_bytes_per_particle`] for a scene's dimension and kernel, plus the per-particle
/// arrays of the effects it switches on ([`SLOPE_BYTES`], [`FORCE_MATRIX_BYTES`]).
pub fn scene_fluid_bytes_per_particle(scene: &Scene) -> f64 {
    let d = scene.dimension;
    let eta = scene
        .kernel
        .eta
        .unwrap_or_else(|| scene.kernel.kind.default_eta(d));
    let effects = &scene.effects;
    let slopes = if effects.reconstruction == ReconstructionKind::None {
        0.0
    } else {
        SLOPE_BYTES
    };
    let matrices = if effects.force_gradient == GradientKind::Matrix {
        FORCE_MATRIX_BYTES
    } else {
        0.0
    };
    fluid_bytes_per_particle(d, crate::setup::kernel_support(scene.kernel.kind), eta)
        + slopes
        + matrices
}

/// Bytes per dust particle (state, integrator stages, snapshot buffers; no neighbour lists).
pub const DUST_BYTES_PER_PARTICLE: u64 = 1024;

/// What a scene will allocate, estimated from its generator alone.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Estimate {
    /// Particles at the start (for Michel accretion, the scene's `count`).
    pub particles: f64,
    /// Peak memory in bytes.
    pub bytes: f64,
    /// The scene key that sets the count.
    pub key: &'static str,
}

/// Estimates the particle number and peak memory of a scene without generating it. Restarts
/// are counted from the snapshot's particle number (read by [`check_snapshot`]).
pub fn estimate(scene: &Scene) -> Estimate {
    let d = scene.dimension;
    let dom = &scene.domain;
    let extent = |k: usize| {
        dom.hi.get(k).copied().unwrap_or(f64::NAN) - dom.lo.get(k).copied().unwrap_or(f64::NAN)
    };
    let (particles, key) = match &scene.particles {
        ParticlesSpec::Riemann {
            interface,
            count_left,
            left,
            right,
            boundary_supports,
            ..
        } => {
            // Equal baryon number: each side's count is its baryon content over the left
            // particle's; the computing-frame density carries W (flat-space estimate).
            // (`Scene::validate` requires the domain; NaN here, and a refusal, if it is absent.)
            let (lo, hi) = (
                dom.lo.first().copied().unwrap_or(f64::NAN),
                dom.hi.first().copied().unwrap_or(f64::NAN),
            );
            let a = (interface - lo) / *count_left as f64;
            let w = |v: &[f64; 3]| 1.0 / (1.0 - v.iter().map(|c| c * c).sum::<f64>()).sqrt();
            let transverse: f64 = (1..d).map(|k| extent(k) / a).product();
            let left_count = *count_left as f64 * transverse;
            let right_share = (right.n * w(&right.v) * (hi - interface))
                / (left.n * w(&left.v) * (interface - lo));
            // Held end layers continue each side's lattice for boundary_supports kernel
            // supports (R eta times the spacing, taken as the left spacing a times (N_L/N)^(1/D)).
            let support = crate::setup::kernel_support(scene.kernel.kind)
                * scene
                    .kernel
                    .eta
                    .unwrap_or_else(|| scene.kernel.kind.default_eta(d));
            let ratio = (left.n * w(&left.v)) / (right.n * w(&right.v));
            let per_length_left = left_count / (interface - lo);
            let per_length_right = left_count * right_share / (hi - interface);
            let held = boundary_supports
                * support
                * a
                * (per_length_left + per_length_right * ratio.powf(1.0 / d as f64));
            (
                left_count * (1.0 + right_share) + held,
                "particles.count_left",
            )
        }
        ParticlesSpec::Uniform { spacing, .. }
        | ParticlesSpec::Blast { spacing, .. }
        | ParticlesSpec::ShearLayers { spacing, .. } => (
            (0..d).map(|k| extent(k) / spacing).product(),
            "particles.spacing",
        ),
        ParticlesSpec::Michel { count, .. }
        | ParticlesSpec::GeodesicInflow { count, .. }
        | ParticlesSpec::Star { count, .. } => (*count as f64, "particles.count"),
        ParticlesSpec::Geodesics { list, orbits } => {
            ((list.len() + orbits.len()) as f64, "particles.list")
        }
        ParticlesSpec::FromSnapshot { .. } => (0.0, "particles.path"),
    };
    let per = if matches!(scene.eos, EosSpec::Dust) {
        DUST_BYTES_PER_PARTICLE as f64
    } else {
        scene_fluid_bytes_per_particle(scene)
    };
    Estimate {
        particles,
        bytes: particles * per,
        key,
    }
}

/// The memory this process may still allocate: `MemAvailable` of `/proc/meminfo` (Linux), or
/// `None` where that is not known.
pub fn available_memory() -> Option<u64> {
    let text = std::fs::read_to_string("/proc/meminfo").ok()?;
    let line = text.lines().find(|l| l.starts_with("MemAvailable:"))?;
    let kib: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib * 1024)
}

/// Particle indices are 32-bit in the neighbour lists and orderings.
pub const MAX_PARTICLES: f64 = u32::MAX as f64;

/// Refuses a particle set that cannot be indexed or that would not fit in `available` bytes,
/// naming the key, the count and the memory.
pub fn check_size(file: &str, est: &Estimate, available: Option<u64>) -> Result<(), RunError> {
    let gib = |b: f64| b / (1u64 << 30) as f64;
    if !(est.particles <= MAX_PARTICLES) {
        return Err(RunError::Setup(format!(
            "{file}: {} gives about {:.3e} particles; at most {MAX_PARTICLES:.3e} are supported",
            est.key, est.particles
        )));
    }
    if let Some(avail) = available
        && est.bytes > avail as f64
    {
        return Err(RunError::Setup(format!(
            "{file}: {} gives about {:.3e} particles, needing about {:.1} GiB (about {} KiB \
                 per particle); this machine has {:.1} GiB available",
            est.key,
            est.particles,
            gib(est.bytes),
            (est.bytes / est.particles.max(1.0) / 1024.0).round(),
            gib(avail as f64)
        )));
    }
    Ok(())
}

/// Checks that a restart's snapshot belongs to `scene`: same dimension and the same spacetime
/// with the same parameters (mass, spin, t0 from the scene text the snapshot carries), and an
/// end time after the snapshot's time.
pub fn check_snapshot(scene: &Scene, path: &str, snap: &Snapshot) -> Result<(), RunError> {
    if snap.dimension != scene.dimension as u64 {
        return Err(RunError::Input(format!(
            "{path}: snapshot has dimension {} but the scene has {}",
            snap.dimension, scene.dimension
        )));
    }
    if snap.spacetime != scene.spacetime.name() {
        return Err(RunError::Input(format!(
            "{path}: snapshot spacetime {} differs from the scene's {}",
            snap.spacetime,
            scene.spacetime.name()
        )));
    }
    // The scene the snapshot was written by: its spacetime parameters must agree too.
    if let Ok(original) = Scene::from_toml(&snap.scene, path)
        && original.spacetime != scene.spacetime
    {
        return Err(RunError::Input(format!(
            "{path}: the snapshot was run on {:?} but the scene sets spacetime = {:?}",
            original.spacetime, scene.spacetime
        )));
    }
    if snap.is_empty() {
        return Err(RunError::Input(format!(
            "{path}: the snapshot holds no particles"
        )));
    }
    if !(scene.end_time > snap.time) {
        return Err(RunError::Input(format!(
            "{path}: end_time = {} does not lie after the snapshot's time {} (nothing to run)",
            scene.end_time, snap.time
        )));
    }
    Ok(())
}

/// Everything `grsph check` verifies beyond `Scene::validate`: the size against this machine
/// and, for a restart, that the snapshot opens and belongs to the scene. Returns the estimate.
pub fn preflight(scene: &Scene, file: &str) -> Result<Estimate, RunError> {
    let mut est = estimate(scene);
    if let ParticlesSpec::FromSnapshot { path } = &scene.particles {
        let named = |e: RunError| RunError::Input(format!("{file}: particles.path: {e}"));
        let snap =
            Snapshot::read(Path::new(path)).map_err(|e| named(RunError::Input(e.to_string())))?;
        check_snapshot(scene, path, &snap).map_err(named)?;
        est.particles = snap.len() as f64;
        est.bytes = est.particles * scene_fluid_bytes_per_particle(scene);
    }
    check_size(file, &est, available_memory())?;
    // Listed particles and orbits are checked against the spacetime as the run would.
    crate::run::check_geodesics(scene).map_err(|e| RunError::Input(format!("{file}: {e}")))?;
    Ok(est)
}
