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

/// Whether the start-up keeps the generator's baryon numbers as they are (a star: equal
/// masses summing to the star's mass), rather than scaling them so that uniform regions start
/// at the scene's density.
pub(crate) fn keeps_baryon_numbers(scene: &Scene) -> bool {
    matches!(scene.particles, ParticlesSpec::Star { .. })
}

/// Lattice positions and particle volume for a generator, in dimension `d`.
/// sqrt(gamma) W at a point for a state: the factor from rest-frame to computing-frame density.
pub(crate) type FrameFactor<'a> = &'a dyn Fn(&[f64; 3], &FluidState) -> Result<f64, RunError>;

mod blast;
mod lattice;
mod riemann;
mod shear;
pub mod star;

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
        | ParticlesSpec::Star { .. }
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

/// The state of an exact solution at an event: rest-frame density n, coordinate velocity v^i
/// and pressure P (the snapshot's `n`, `v` and `p`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ExactState {
    /// Rest-frame baryon number density.
    pub n: f64,
    /// Coordinate velocity v^i = dx^i/dt.
    pub v: [f64; 3],
    /// Pressure.
    pub p: f64,
}

/// A problem family's exact solution for one scene: the state at (t, x), and the region in
/// which it holds at time t (outside it, waves from the domain's open ends have arrived).
pub struct Exact {
    /// What the solution is, with its citation.
    pub name: String,
    sample: Box<Sampler>,
    region: Box<RegionAt>,
}

/// The state of an exact solution at (t, x).
type Sampler = dyn Fn(f64, &[f64; 3]) -> ExactState + Send + Sync;
/// Where an exact solution holds at t.
type RegionAt = dyn Fn(f64) -> Result<Region, String> + Send + Sync;

/// Where an exact solution holds. At a bound marked open the fluid ends there (vacuum, an
/// accretion radius), so a particle counts only if its kernel's reach lies inside it; at the
/// others held particles or periodic images carry the kernel on.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Region {
    /// A box: `bounds[k]` = [lo, hi] along axis k (infinite along axes the scene does not
    /// have), `open[k]` whether each of the two bounds is open.
    Box {
        /// [lo, hi] per axis.
        bounds: [[f64; 2]; 3],
        /// Whether [lo, hi] of each axis is open.
        open: [[bool; 2]; 3],
    },
    /// A spherical shell about the origin, r_min <= |x| <= r_max.
    Shell {
        /// Inner and outer radius.
        r: [f64; 2],
        /// Whether the inner and the outer radius are open.
        open: [bool; 2],
    },
}

impl Region {
    /// Whether a particle at `x` whose kernel reaches `reach` (R h) counts: it lies inside,
    /// and its kernel lies inside every open bound.
    pub fn contains(&self, x: &[f64; 3], reach: f64) -> bool {
        let pad = |open: bool| if open { reach } else { 0.0 };
        match self {
            Region::Box { bounds, open } => (0..3).all(|k| {
                x[k] >= bounds[k][0] + pad(open[k][0]) && x[k] <= bounds[k][1] - pad(open[k][1])
            }),
            Region::Shell { r, open } => {
                let q = (x[0] * x[0] + x[1] * x[1] + x[2] * x[2]).sqrt();
                q >= r[0] + pad(open[0]) && q <= r[1] - pad(open[1])
            }
        }
    }
}

impl core::fmt::Display for Region {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        use crate::render::short;
        let any_open = match self {
            Region::Box { bounds, open } => {
                let axes: Vec<String> = ["x", "y", "z"]
                    .iter()
                    .zip(bounds)
                    .filter(|(_, s)| s[0].is_finite() || s[1].is_finite())
                    .map(|(n, s)| format!("{} <= {n} <= {}", short(s[0]), short(s[1])))
                    .collect();
                write!(f, "{}", axes.join(", "))?;
                open.iter()
                    .zip(bounds)
                    .any(|(o, b)| (o[0] && b[0].is_finite()) || (o[1] && b[1].is_finite()))
            }
            Region::Shell { r, open } => {
                write!(f, "{} <= r <= {}", short(r[0]), short(r[1]))?;
                open[0] || open[1]
            }
        };
        if any_open {
            write!(f, ", kernels inside the open bounds")?;
        }
        Ok(())
    }
}

impl Exact {
    /// A solution from its name, its state at (t, x) and its region at t.
    pub(crate) fn new(
        name: String,
        sample: impl Fn(f64, &[f64; 3]) -> ExactState + Send + Sync + 'static,
        region: impl Fn(f64) -> Result<Region, String> + Send + Sync + 'static,
    ) -> Self {
        Self {
            name,
            sample: Box::new(sample),
            region: Box::new(region),
        }
    }

    /// The exact state at time `t` (the scene's clock) and position `x`.
    pub fn at(&self, t: f64, x: &[f64; 3]) -> ExactState {
        (self.sample)(t, x)
    }

    /// Where the solution holds at time `t`: an error says why nowhere does (waves from the
    /// ends have crossed the domain).
    pub fn region(&self, t: f64) -> Result<Region, String> {
        (self.region)(t)
    }
}

/// The exact solution of a scene's problem, from its family's module (`riemann`, `lattice`;
/// Michel accretion and geodesic inflow in `crate::michel`), or why there is none: the family
/// has no closed-form solution (blast, shear layers, snapshots), or not on this spacetime or
/// EOS.
pub fn exact_solution(scene: &Scene) -> Result<Exact, String> {
    match &scene.particles {
        ParticlesSpec::Riemann { .. } => riemann::exact(scene),
        ParticlesSpec::Uniform { .. } => lattice::exact(scene),
        ParticlesSpec::Michel { .. } | ParticlesSpec::GeodesicInflow { .. } => {
            crate::michel::exact(scene)
        }
        ParticlesSpec::Blast { .. } => {
            Err("a blast wave in 2D or 3D has no closed-form solution".into())
        }
        ParticlesSpec::ShearLayers { .. } => {
            Err("shear layers have no closed-form solution beyond linear growth".into())
        }
        ParticlesSpec::Geodesics { .. } => Err(
            "dust on geodesics is checked against its own orbit integrals (grsph_exact::orbits), \
             not a fluid state"
                .into(),
        ),
        ParticlesSpec::Star { orbit: None, .. } => star::exact(scene),
        ParticlesSpec::Star { .. } => Err(
            "a star on an orbit has no closed-form state (its centre of mass follows a \
             geodesic: the validation compares it with the dust solver)"
                .into(),
        ),
        ParticlesSpec::FromSnapshot { .. } => {
            Err("a scene started from a snapshot has no exact solution of its own".into())
        }
    }
}

/// The characteristic speeds (lambda_-, lambda_+) along axis `axis` on Minkowski of a state
/// with velocity `v` and sound speed squared `cs2`: `grsph_sph_gr::char_speeds` (Banyuls et al.
/// 1997; Font 2008, eq. 42) with lapse 1, no shift and the unit spatial metric.
pub(crate) fn flat_char_speeds(cs2: f64, v: &[f64; 3], axis: usize) -> (f64, f64) {
    let unit =
        grsph_sph_gr::Sym3::from_matrix(&[[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]);
    let w = 1.0 / (1.0 - (v[0] * v[0] + v[1] * v[1] + v[2] * v[2])).sqrt();
    let mut xi = [0.0; 3];
    xi[axis] = 1.0;
    let (lp, lm) = grsph_sph_gr::char_speeds(1.0, &[0.0; 3], &unit, v, w, cs2.sqrt(), &xi);
    (lm, lp)
}
