//! Initial conditions from a scene's `particles` table: positions, baryon numbers and primitive
//! states, turned into evolved variables once the densities are known.

use crate::RunError;
use grsph_io::scene::{FluidState, Lattice, ParticlesSpec, RiemannLattice, Scene};
use grsph_metric::Metric;
use rand::SeedableRng;

/// One particle before its evolved variables are known.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Seed {
    pub(crate) x: [f64; 3],
    /// The lattice point before any random displacement (equal to `x` when there is none):
    /// baryon numbers are calibrated on the undisplaced lattice.
    pub(crate) lattice: [f64; 3],
    pub(crate) nu: f64,
    pub(crate) state: FluidState,
    /// A held (boundary) particle.
    pub(crate) held: bool,
}

/// The support radius, in units of h, of a scene's kernel.
pub(crate) fn kernel_support(kind: grsph_io::scene::KernelKind) -> f64 {
    use grsph_io::scene::KernelKind;
    use grsph_kernel::{CubicSpline, Kernel, QuinticSpline, WendlandC2, WendlandC4, WendlandC6};
    match kind {
        KernelKind::M4 => CubicSpline::SUPPORT,
        KernelKind::M6 => QuinticSpline::SUPPORT,
        KernelKind::WendlandC2 => WendlandC2::SUPPORT,
        KernelKind::WendlandC4 => WendlandC4::SUPPORT,
        KernelKind::WendlandC6 => WendlandC6::SUPPORT,
    }
}

/// The run-time Wendland kernel of a scene's kernel choice (C2 for the B-splines, which never
/// ask: callers match M4 and M6 first).
pub(crate) fn wendland_kernel(kind: grsph_io::scene::KernelKind) -> grsph_kernel::Wendland {
    use grsph_io::scene::KernelKind;
    use grsph_kernel::WendlandOrder;
    grsph_kernel::Wendland::new(match kind {
        KernelKind::WendlandC4 => WendlandOrder::C4,
        KernelKind::WendlandC6 => WendlandOrder::C6,
        KernelKind::WendlandC2 | KernelKind::M4 | KernelKind::M6 => WendlandOrder::C2,
    })
}

/// Whether the start-up calibrates each particle's baryon number to its own target density
/// (a smooth target: the shear layers, where W and so N = W n vary across each layer), rather
/// than all of them by one common factor (uniform states and jumps, where a per-particle
/// calibration would deconvolve the kernel across the jump).
pub(crate) fn calibrates_each_particle(scene: &Scene) -> bool {
    matches!(scene.particles, ParticlesSpec::ShearLayers { .. })
}

/// Lattice positions and particle volume for a generator, in dimension `d`.
/// sqrt(gamma) W at a point for a state: the factor from rest-frame to computing-frame density.
pub(crate) type FrameFactor<'a> = &'a dyn Fn(&[f64; 3], &FluidState) -> Result<f64, RunError>;

mod blast;
mod lattice;
mod riemann;
mod shear;

/// What every generator reads: the scene, its dimension, the frame factor, the kernel's eta
/// and the scene-seeded random stream (drawn in a fixed order, so a scene always generates the
/// same particles).
pub(crate) struct Gen<'a> {
    pub(crate) scene: &'a Scene,
    pub(crate) d: usize,
    pub(crate) frame: FrameFactor<'a>,
    pub(crate) eta: f64,
    pub(crate) rng: rand_xoshiro::Xoshiro256PlusPlus,
}

/// The error of a generator called on another generator's scene (a dispatch slip, never a
/// user's input).
fn not_this(scene: &Scene, wanted: &str) -> RunError {
    RunError::Setup(format!(
        "internal error: the {wanted} generator was called on a scene with another \
         particles.kind ({:?})",
        std::mem::discriminant(&scene.particles)
    ))
}

/// The seeds of a fluid scene's lattice generator, and its nominal spacing. Each generator is
/// one module of one shape, `seeds(&mut Gen) -> (seeds, spacing)`: `riemann`, `lattice`
/// (uniform, and the lattices the others share), `blast`, `shear`. Michel accretion, with its
/// boundary treatment during the run, is `crate::michel`; the dust and restart paths are in
/// `crate::run`.
pub(crate) fn generate(
    scene: &Scene,
    d: usize,
    frame: FrameFactor<'_>,
) -> Result<(Vec<Seed>, f64), RunError> {
    let mut g = Gen {
        scene,
        d,
        frame,
        eta: scene
            .kernel
            .eta
            .unwrap_or_else(|| scene.kernel.kind.default_eta(d)),
        rng: rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(scene.seed),
    };
    let (seeds, spacing) = match &scene.particles {
        ParticlesSpec::Riemann { .. } => riemann::seeds(&mut g)?,
        ParticlesSpec::Uniform { .. } => lattice::seeds(&mut g)?,
        ParticlesSpec::Blast { .. } => blast::seeds(&mut g)?,
        ParticlesSpec::ShearLayers { .. } => shear::seeds(&mut g)?,
        ParticlesSpec::Geodesics { .. }
        | ParticlesSpec::FromSnapshot { .. }
        | ParticlesSpec::Michel { .. }
        | ParticlesSpec::GeodesicInflow { .. } => return Err(not_this(scene, "fluid-lattice")),
    };
    if seeds.is_empty() {
        return Err(RunError::Setup(
            "the particle generator produced no particles (empty particle set)".into(),
        ));
    }
    Ok((seeds, spacing))
}

/// The Eulerian velocity V^i of a scene velocity at event `x`, with its Lorentz factor, or an
/// error if gamma_ij V^i V^j >= 1 there.
pub(crate) fn eulerian<M: Metric>(
    metric: &M,
    x: &[f64; 4],
    v: [f64; 3],
    particle: usize,
) -> Result<([f64; 3], f64), RunError> {
    let split = metric.split(x);
    let mut v2 = 0.0;
    for i in 0..3 {
        for j in 0..3 {
            v2 += split.gamma_dn[i][j] * v[i] * v[j];
        }
    }
    if !(v2 < 1.0) {
        return Err(RunError::Setup(format!(
            "particle {particle} at {:?}: velocity {v:?} has gamma_ij V^i V^j = {v2} >= 1 (not timelike)",
            &x[1..]
        )));
    }
    Ok((v, 1.0 / (1.0 - v2).sqrt()))
}
