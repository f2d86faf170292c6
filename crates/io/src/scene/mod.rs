//! Scene files: a TOML description of one simulation (spacetime, domain, equation of state,
//! kernel, initial particles, effects, integrator, output). Every key is documented in
//! `docs/scenes.md`; unknown keys are rejected, and [`Scene::validate`] checks every value
//! against its physical range, naming the key and the value.

use serde::{Deserialize, Serialize};

mod validate;

/// The most snapshots one run may be scheduled to write (`output.every` against the run's
/// length): 1e5 files is far beyond any analysis and keeps a mistyped `every` from filling a
/// disk or stalling a run on output times closer than the time's rounding.
pub const MAX_SNAPSHOTS: u64 = 100_000;

/// Largest Euclidean norm of a dust particle's covariant U_i (see `Scene::validate`).
pub const MAX_DUST_U: f64 = 1e8;

/// The default radial over on-shell spacing of Michel shells at injection
/// (`particles.spacing_ratio`).
pub const MICHEL_SPACING_RATIO: f64 = 0.1;

/// A whole scene.
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Scene {
    /// Short name (used for the default output folder).
    pub name: String,
    /// Free text shown by `grsph scenes`.
    #[serde(default)]
    pub description: String,
    /// Number of spatial dimensions: 1, 2 or 3.
    pub dimension: usize,
    /// Simulation end time (G = c = 1 units).
    pub end_time: f64,
    /// Random seed for generators that perturb positions.
    #[serde(default)]
    pub seed: u64,
    /// The background spacetime.
    pub spacetime: SpacetimeSpec,
    /// The simulation box.
    #[serde(default)]
    pub domain: DomainSpec,
    /// Equation of state.
    pub eos: EosSpec,
    /// Smoothing kernel.
    #[serde(default)]
    pub kernel: KernelSpec,
    /// Initial conditions.
    pub particles: ParticlesSpec,
    /// Optional physics.
    #[serde(default)]
    pub effects: EffectsSpec,
    /// Time integration.
    #[serde(default)]
    pub integrator: IntegratorSpec,
    /// Output cadence.
    #[serde(default)]
    pub output: OutputSpec,
}

/// The background spacetime and its parameters.
#[derive(Clone, Copy, Debug, Deserialize, Serialize, PartialEq)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum SpacetimeSpec {
    /// Flat spacetime, Cartesian coordinates.
    Minkowski,
    /// Schwarzschild in isotropic Cartesian coordinates.
    SchwarzschildIsotropic {
        /// Black-hole mass M.
        mass: f64,
    },
    /// Kerr in Cartesian Kerr-Schild coordinates.
    KerrSchild {
        /// Black-hole mass M.
        mass: f64,
        /// Spin a = J / M (|a| < M).
        spin: f64,
    },
    /// Kerr in Cartesian Boyer-Lindquist coordinates.
    KerrBoyerLindquist {
        /// Black-hole mass M.
        mass: f64,
        /// Spin a = J / M (|a| < M).
        spin: f64,
    },
    /// Flat FLRW with a(t) = (t / t0)^exponent.
    Flrw {
        /// Time at which a = 1.
        t0: f64,
        /// Power-law exponent.
        exponent: f64,
    },
}

impl SpacetimeSpec {
    /// The scene key name of the spacetime.
    pub fn name(&self) -> &'static str {
        match self {
            SpacetimeSpec::Minkowski => "minkowski",
            SpacetimeSpec::SchwarzschildIsotropic { .. } => "schwarzschild_isotropic",
            SpacetimeSpec::KerrSchild { .. } => "kerr_schild",
            SpacetimeSpec::KerrBoyerLindquist { .. } => "kerr_boyer_lindquist",
            SpacetimeSpec::Flrw { .. } => "flrw",
        }
    }
}

/// The box: corners and periodicity per axis (only the first `dimension` entries are used).
#[derive(Clone, Debug, Default, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct DomainSpec {
    /// Lower corner.
    #[serde(default)]
    pub lo: Vec<f64>,
    /// Upper corner.
    #[serde(default)]
    pub hi: Vec<f64>,
    /// Periodic axes.
    #[serde(default)]
    pub periodic: Vec<bool>,
}

/// Equation of state.
#[derive(Clone, Copy, Debug, Deserialize, Serialize, PartialEq)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum EosSpec {
    /// P = (Gamma - 1) n u.
    IdealGas {
        /// Adiabatic exponent in (1, 2].
        gamma: f64,
    },
    /// P = K n^Gamma.
    Polytrope {
        /// Polytropic constant.
        k: f64,
        /// Exponent in (1, 2].
        gamma: f64,
    },
    /// Pressureless test particles on geodesics (no neighbour search, no pair loop).
    Dust,
}

/// The smoothing kernel and the neighbour-number parameter eta of h = eta (nu / N)^(1/D).
#[derive(Clone, Copy, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct KernelSpec {
    /// Kernel name.
    pub kind: KernelKind,
    /// eta; if absent, the kernel's usual value for D.
    pub eta: Option<f64>,
}

impl Default for KernelSpec {
    fn default() -> Self {
        Self {
            kind: KernelKind::M4,
            eta: None,
        }
    }
}

/// Kernels selectable from a scene, each on every spacetime and EOS (dust has no kernel).
#[derive(Clone, Copy, Debug, Deserialize, Serialize, PartialEq, Eq)]
pub enum KernelKind {
    /// Cubic B-spline, support 2h.
    M4,
    /// Quintic B-spline, support 3h.
    M6,
    /// Wendland C2, support 2h.
    #[serde(rename = "wendland_c2")]
    WendlandC2,
    /// Wendland C4, support 2h.
    #[serde(rename = "wendland_c4")]
    WendlandC4,
    /// Wendland C6, support 2h.
    #[serde(rename = "wendland_c6")]
    WendlandC6,
}

impl KernelKind {
    /// The usual eta: 1.2 for M4 (about 5, 30 and 58 neighbours in 1, 2, 3D) and 1.0 for M6
    /// (6, 28 and 113 neighbours). For the Wendland kernels (support 2h), which are free of
    /// the pairing instability at any neighbour number (Dehnen & Aly 2012), eta grows with the
    /// order so that the smoother kernels get the larger neighbour numbers they need for a
    /// small density error: C2 1.3 (about 74 neighbours in 3D), C4 1.5 (113), C6 1.7 (165).
    pub fn default_eta(self, _d: usize) -> f64 {
        match self {
            KernelKind::M4 => 1.2,
            KernelKind::M6 => 1.0,
            KernelKind::WendlandC2 => 1.3,
            KernelKind::WendlandC4 => 1.5,
            KernelKind::WendlandC6 => 1.7,
        }
    }

    /// The name used in scene files.
    pub fn name(self) -> &'static str {
        match self {
            KernelKind::M4 => "M4",
            KernelKind::M6 => "M6",
            KernelKind::WendlandC2 => "wendland_c2",
            KernelKind::WendlandC4 => "wendland_c4",
            KernelKind::WendlandC6 => "wendland_c6",
        }
    }
}

/// A fluid state in a generator: rest-frame density, pressure and Eulerian velocity.
#[derive(Clone, Copy, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct FluidState {
    /// Rest-frame baryon number density n > 0.
    pub n: f64,
    /// Pressure P > 0 (for dust: ignored).
    pub p: f64,
    /// Velocity (vx, vy, vz), |v| < 1.
    #[serde(default)]
    pub v: [f64; 3],
}

/// Initial-condition generators.
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum ParticlesSpec {
    /// A planar Riemann problem along x with equal baryon number per particle.
    Riemann {
        /// Interface position.
        interface: f64,
        /// Number of particles left of the interface (the right count follows from equal nu).
        count_left: usize,
        /// Left state.
        left: FluidState,
        /// Right state.
        right: FluidState,
        /// Arrangement of each side's particles in 2D and 3D: `cubic` (default) or
        /// `close_packed` (triangular layers in 2D, fcc layers stacked along x in 3D). A cubic
        /// lattice compressed along x stacks every layer onto the same transverse points, so a
        /// shocked shell is sampled transversally at the uncompressed spacing; close-packed
        /// layers interleave (two or three sub-lattices in projection).
        #[serde(default)]
        lattice: RiemannLattice,
        /// Random displacement of every particle along every axis, in units of its side's
        /// smallest lattice spacing, in [0, 0.5) (0 = none; seeded by `seed`).
        #[serde(default)]
        perturbation: f64,
        /// Held boundary layers beyond each x-end of the domain, continuing that side's
        /// lattice, as thick as this many kernel supports (R h) of that side's particles: they
        /// keep their state, take part in the density sums and push on the fluid (a wall of the
        /// side's own state, at rest or moving with it). 0 (the default) leaves the ends open,
        /// so that each state drains into vacuum; otherwise at least 1 (the fluid next to the
        /// end then sees a full kernel of wall); 2 also gives the held particles that touch
        /// the fluid a full kernel sum of their own.
        #[serde(default)]
        boundary_supports: f64,
    },
    /// A uniform state on a lattice filling the domain.
    Uniform {
        /// "cubic" or "hexagonal" (close-packed rows offset by half a spacing).
        lattice: Lattice,
        /// Lattice spacing.
        spacing: f64,
        /// The state.
        state: FluidState,
        /// Random displacement amplitude in units of the spacing (0 = none).
        #[serde(default)]
        perturbation: f64,
    },
    /// A hot sphere (disc, slab) in a cold uniform medium.
    Blast {
        /// Lattice spacing.
        spacing: f64,
        /// "cubic" (default), "hexagonal" or "glass".
        #[serde(default)]
        lattice: Lattice,
        /// Ambient state.
        ambient: FluidState,
        /// Pressure inside the hot region.
        p_blast: f64,
        /// Radius of the hot region.
        radius: f64,
        /// Its centre.
        center: [f64; 3],
    },
    /// Two shear layers in a box periodic along x and y: the relativistic Kelvin-Helmholtz
    /// test. Uniform rest density `n` and pressure `p`; v^x = +`velocity` in the middle half of
    /// the y range and -`velocity` in the outer quarters, joined by tanh profiles of
    /// half-width `width` centred at y1 = lo_y + L_y / 4 and y2 = lo_y + 3 L_y / 4:
    ///   v^x(y) = velocity [tanh((y - y1)/width) - tanh((y - y2)/width) - 1];
    /// seeded by one transverse mode of `mode` wavelengths across the box:
    ///   v^y = amplitude sin(2 pi mode (x - lo_x) / L_x) [exp(-((y - y1)/sigma)^2) + exp(-((y - y2)/sigma)^2)].
    /// Equal-volume particles on the lattice, each carrying the baryon number of its cell.
    ShearLayers {
        /// Lattice spacing.
        spacing: f64,
        /// "cubic", "hexagonal" (default) or "glass".
        #[serde(default = "hexagonal")]
        lattice: Lattice,
        /// Rest-frame baryon number density (uniform).
        n: f64,
        /// Pressure (uniform).
        p: f64,
        /// Shear speed: the two streams move at +velocity and -velocity along x, |velocity| < 1.
        velocity: f64,
        /// Half-width of each layer's tanh profile (> 0).
        width: f64,
        /// Amplitude of the v^y seed (|amplitude| + |velocity| < 1).
        amplitude: f64,
        /// Gaussian half-width of the seed about each layer (> 0).
        sigma: f64,
        /// Wavelengths of the seed across the box along x (>= 1).
        #[serde(default = "one_mode")]
        mode: u32,
    },
    /// Test particles with given positions and covariant 4-velocity components U_i, and
    /// helper-built equatorial orbits.
    Geodesics {
        /// Explicit particles.
        #[serde(default)]
        list: Vec<GeodesicSpec>,
        /// Equatorial orbits.
        #[serde(default)]
        orbits: Vec<OrbitSpec>,
    },
    /// Michel's (1972) steady accretion onto a Schwarzschild black hole (Kerr-Schild, spin 0,
    /// ideal gas), with open boundaries. Particles of one baryon number on spherical shells
    /// (Fibonacci spheres, each turned by its own seeded random rotation) of `N_s` particles
    /// each, one shell launched from `outer_radius` every `dt_s = nu N_s / Mdot`, so that the
    /// radial spacing is v dt_s (continuity; Liptai & Price 2019 build Phantom's test so).
    /// At the start the domain is filled with the shells launched earlier, placed along the
    /// exact solution's dr/dt, as far in as they can start (outside the static limit, g_tt < 0:
    /// the horizon at spin 0, the ergosurface on a spinning hole). During the run particles inside `accretion_radius` are removed
    /// and recorded, and the outermost `held_shells` shells are set to the exact solution
    /// (positions, S_i and e) every step.
    Michel {
        /// Sonic radius r_c (> 6 M).
        sonic_radius: f64,
        /// Rest density at the sonic point.
        sonic_density: f64,
        /// Particles inside this radius (|x|) are accreted (removed). It may lie inside the
        /// horizon (Kerr-Schild coordinates are regular there) but must keep clear of the
        /// singularity: |x| > sqrt(r_+^2 / 4 + a^2).
        accretion_radius: f64,
        /// Particles between `accretion_radius` and this radius are held on the exact solution
        /// (S_i and e; an inner boundary layer giving the free flow outside it a full kernel
        /// support; the flow there is supersonic, so nothing propagates out of it
        /// physically). Default: `accretion_radius` (no inner layer).
        #[serde(default)]
        inner_boundary_radius: Option<f64>,
        /// Where shells are injected: the outer edge of the particle set.
        outer_radius: f64,
        /// Approximate number of particles at the start (sets nu, and with `spacing_ratio`
        /// the particles per shell N_s).
        count: usize,
        /// Radial spacing of the shells over their on-shell spacing, at `outer_radius`. The
        /// radial spacing then grows inwards like v(r) while the mean spacing grows like
        /// (r^2 v)^(1/3), so a ratio below one at injection balances the stretching over the
        /// radial range. Default: [`MICHEL_SPACING_RATIO`].
        #[serde(default)]
        spacing_ratio: Option<f64>,
        /// How many of the outermost shells are held on the exact solution. Default: enough
        /// to span one kernel support at `outer_radius`, and at least three.
        #[serde(default)]
        held_shells: Option<usize>,
    },
    /// Cold radial inflow onto a black hole (Kerr-Schild): gas falling freely from rest at
    /// infinity (`grsph_exact::michel::FreeFall`: u^r = -sqrt(2M/r), n = `density`
    /// (`reference_radius` / r)^(3/2)), with the shells, injection, held shells and accretion
    /// of `michel`. Needs a polytrope whose pressure is negligible (the exact solution has
    /// none; `grsph run` prints the largest c_s^2 / (u^r)^2 on the particles).
    GeodesicInflow {
        /// Rest density at `reference_radius`.
        density: f64,
        /// The radius where the rest density is `density` (> 2 M).
        reference_radius: f64,
        /// Particles inside this radius are accreted (removed); as for `michel`.
        accretion_radius: f64,
        /// As for `michel`.
        #[serde(default)]
        inner_boundary_radius: Option<f64>,
        /// Where shells are injected: the outer edge of the particle set.
        outer_radius: f64,
        /// Approximate number of particles at the start.
        count: usize,
        /// As for `michel`.
        #[serde(default)]
        spacing_ratio: Option<f64>,
        /// As for `michel`.
        #[serde(default)]
        held_shells: Option<usize>,
    },
    /// A self-gravitating polytropic star (3D, `eos.kind = "ideal_gas"`, with
    /// `effects.self_gravity`): the Lane-Emden profile of index `index` (P = K rho^(1 + 1/n)),
    /// equal-mass particles on a face-centred cubic lattice in the unit ball stretched radially
    /// so that each keeps its enclosed-mass fraction, relaxed at set-up in isolation (on flat
    /// space, damped, with self-gravity and each particle's Lane-Emden entropy held fixed)
    /// and then placed at `center`, at rest, or on `orbit` about the black hole. Masses and
    /// radii are in solar units; inside the code G = c = 1 with `mass_unit` solar masses as
    /// the unit of mass (the run prints the conversion).
    Star {
        /// Mass of the star, in solar masses.
        mass: f64,
        /// Radius of the star, in solar radii.
        radius: f64,
        /// Polytropic index n, 0 < n < 5 (1.5: a fully convective star, Gamma = 5/3; 3: the
        /// Eddington standard model).
        index: f64,
        /// Approximate number of particles.
        count: usize,
        /// The code unit of mass in solar masses: on a black-hole spacetime the hole weighs
        /// `spacetime.mass` times this.
        mass_unit: f64,
        /// Where the star's centre is when there is no orbit (default: the origin).
        #[serde(default)]
        center: [f64; 3],
        /// How long the star is relaxed at set-up, in its dynamical times sqrt(R^3 / (G M))
        /// (0: placed on the stretched lattice unrelaxed). Default [`STAR_RELAX_TIMES`].
        #[serde(default)]
        relax: Option<f64>,
        /// The orbit about the black hole (needs `spacetime.kind = "kerr_schild"`); without it
        /// the star is at rest at `center`.
        #[serde(default)]
        orbit: Option<StarOrbitSpec>,
    },
    /// Continue from a snapshot or checkpoint.
    FromSnapshot {
        /// Path to the HDF5 file.
        path: String,
    },
}

/// A star's orbit about the black hole, its centre of mass started on the geodesic of a test
/// particle: parabolic (default) or eccentric, in the hole's equatorial plane (default) or
/// inclined to it, prograde or retrograde.
#[derive(Clone, Copy, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct StarOrbitSpec {
    /// Penetration factor beta = r_t / r_p, with the tidal radius
    /// r_t = R_* (M_hole / M_*)^(1/3) and the pericentre r_p a Boyer-Lindquist radius.
    pub beta: f64,
    /// Initial distance of the centre of mass, in tidal radii (> 1; default
    /// [`STAR_START_RADII`]), on the incoming branch.
    #[serde(default = "star_start")]
    pub start: f64,
    /// Orientation to the hole's spin: "prograde" (default; L_z > 0) or "retrograde".
    #[serde(default)]
    pub sense: Sense,
    /// Tilt of the orbital plane to the hole's equatorial plane, in degrees, 0 <= i <= 90
    /// (default 0): cos i = |L_z| / sqrt(L_z^2 + Q) with Q Carter's constant. An inclined
    /// orbit has its pericentre on the equatorial plane, the star moving towards +z there.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub inclination: f64,
    /// Orbital eccentricity, 0 < e <= 1 (default 1, parabolic): a bound orbit has its
    /// apocentre at the Boyer-Lindquist radius r_p (1 + e) / (1 - e), and the start must lie
    /// inside it.
    #[serde(default = "one", skip_serializing_if = "is_one")]
    pub eccentricity: f64,
    /// Boyer-Lindquist radius inside which particles are accreted: removed from the run,
    /// their baryon number, energy and angular momentum recorded in the diagnostics' boundary
    /// columns (default: none). Must lie outside the outer horizon.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub accretion_radius: Option<f64>,
}

// Defaults are left out of a written scene, so that a scene without these keys reads and
// writes as before they existed.
#[allow(clippy::trivially_copy_pass_by_ref)] // serde's skip_serializing_if passes a reference
fn is_zero(v: &f64) -> bool {
    *v == 0.0
}

// The default exactly: a scene that gives 1.0 writes nothing, one that gives anything else
// writes it.
#[allow(clippy::trivially_copy_pass_by_ref, clippy::float_cmp)]
fn is_one(v: &f64) -> bool {
    *v == 1.0
}

/// `particles.relax` of a star when the scene gives none, in dynamical times.
pub const STAR_RELAX_TIMES: f64 = 5.0;

/// `particles.orbit.start` when the scene gives none, in tidal radii.
pub const STAR_START_RADII: f64 = 3.0;

fn star_start() -> f64 {
    STAR_START_RADII
}

/// Lattice type of the uniform, blast and shear-layer generators.
#[derive(Clone, Copy, Debug, Default, Deserialize, Serialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum Lattice {
    /// Simple cubic.
    #[default]
    Cubic,
    /// Hexagonal close-packed rows (every other row offset by half a spacing).
    Hexagonal,
    /// A relaxed disordered arrangement (2D and 3D): copies of one periodic tile relaxed from
    /// random points by a damped SPH pressure force (`src/glass.rs`), tiling the box along
    /// each axis with whole copies. No preferred directions for a blast to imprint on.
    Glass,
}

impl Lattice {
    /// The name as written in a scene.
    pub fn name(self) -> &'static str {
        match self {
            Self::Cubic => "cubic",
            Self::Hexagonal => "hexagonal",
            Self::Glass => "glass",
        }
    }
}

fn hexagonal() -> Lattice {
    Lattice::Hexagonal
}

fn one_mode() -> u32 {
    1
}

/// Lattice of the Riemann generator (the rows along x are laid from the interface outwards).
#[derive(Clone, Copy, Debug, Default, Deserialize, Serialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum RiemannLattice {
    /// Rows of a rectangular lattice fitted to the transverse box.
    #[default]
    Cubic,
    /// Close-packed layers normal to x: a triangular lattice in 2D (every other layer offset
    /// by half a transverse spacing), fcc in 3D (triangular layers in ABC stacking).
    ClosePacked,
    /// A relaxed disordered arrangement (2D and 3D): copies of one periodic tile per side,
    /// relaxed from random points by a damped SPH pressure force until the density sum is flat
    /// (`src/glass.rs`). No flat layers, and no lattice noise for the flow to ring with.
    Glass,
}

/// One explicit geodesic particle.
#[derive(Clone, Copy, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct GeodesicSpec {
    /// Position.
    pub x: [f64; 3],
    /// Covariant spatial 4-velocity U_i (= S_i for dust).
    pub u: [f64; 3],
}

/// An equatorial orbit around the black hole, started on the +x axis.
#[derive(Clone, Copy, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct OrbitSpec {
    /// Boyer-Lindquist (areal) radius of the starting point.
    pub radius: f64,
    /// "prograde" or "retrograde".
    #[serde(default = "default_sense")]
    pub sense: Sense,
    /// Angular velocity in units of the circular orbit's: 1 is circular, < 1 starts at
    /// apoastron of an eccentric orbit.
    #[serde(default = "one")]
    pub omega_factor: f64,
}

fn one() -> f64 {
    1.0
}

fn default_sense() -> Sense {
    Sense::Prograde
}

/// Orbit sense relative to the hole's spin.
#[derive(Clone, Copy, Debug, Default, Deserialize, Serialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum Sense {
    /// Co-rotating.
    #[default]
    Prograde,
    /// Counter-rotating.
    Retrograde,
}

/// Optional physics, decided once per run.
#[derive(Clone, Copy, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct EffectsSpec {
    /// Artificial viscosity.
    pub viscosity: bool,
    /// Artificial conductivity (needs viscosity).
    pub conductivity: bool,
    /// grad-h terms (Omega of eq. 18).
    pub grad_h: bool,
    /// Time-dependent viscosity parameter (Morris & Monaghan 1997).
    pub switch: bool,
    /// Minimum viscosity parameter.
    pub alpha_min: f64,
    /// Maximum (and initial) viscosity parameter.
    pub alpha_max: f64,
    /// Decay coefficient of the switch.
    pub decay: f64,
    /// Conductivity coefficient.
    pub alpha_u: f64,
    /// Dissipation on jumps reconstructed linearly to each pair's midpoint, with this slope
    /// limiter ("none": raw particle differences).
    pub reconstruction: ReconstructionKind,
    /// Gradient estimate for the reconstruction's slopes (default "kernel"; only with a
    /// reconstruction).
    pub gradient: Option<GradientKind>,
    /// The gradient the momentum and energy equations exchange along: "kernel" (eqs. 30, 39,
    /// the default) or "matrix" (matrix-corrected, linearly exact).
    pub force_gradient: GradientKind,
    /// The fluid's Newtonian self-gravity on top of the background metric (3D, open boxes,
    /// global time steps): softened by the SPH kernel with its grad-h term, summed by a
    /// Barnes-Hut tree (`grsph_sph_gr::self_gravity` states the approximation and where it
    /// breaks down). Off by default; when off the pass is skipped entirely.
    pub self_gravity: bool,
    /// The tree's opening angle theta in [0, 1], measured against a node's bounding radius
    /// about its centre of mass (0: direct summation, O(N^2)). Only with `self_gravity`;
    /// default [`DEFAULT_OPENING_ANGLE`].
    pub opening_angle: Option<f64>,
    /// What con2prim takes the internal energy from: "energy" (the canonical energy e of
    /// eq. 39, the default; total energy conserved to round-off on static metrics) or
    /// "entropy" (an entropy variable A = P / n^Gamma evolved beside e, heated by the
    /// dissipation alone; u stays positive in cold, fast flow such as a star on its orbit,
    /// where u is far below the integrator's error in e). Ideal gas, kernel-gradient forces,
    /// no radial inflow.
    pub thermal: ThermalKind,
    /// The viscosity's signal speed: "coordinate" (the default, as in the paper: max
    /// |lambda_+-| in the coordinate frame) or "relative" (max |lambda_+- - v.e| relative to
    /// each particle's own velocity along the pair's direction): the two agree at rest; in
    /// bulk motion the first is the bulk speed and overheats smooth flow by about v / c_s.
    /// Only with viscosity.
    pub signal_speed: CourantSpeed,
}

/// `effects.thermal`: the variable the internal energy is recovered from.
#[derive(Clone, Copy, Debug, Default, Deserialize, Serialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum ThermalKind {
    /// The canonical energy e.
    #[default]
    Energy,
    /// An evolved entropy variable.
    Entropy,
}

impl ThermalKind {
    /// The name as written in a scene.
    pub fn name(self) -> &'static str {
        match self {
            Self::Energy => "energy",
            Self::Entropy => "entropy",
        }
    }
}

/// `effects.opening_angle` when the scene gives none: rms force errors of about 1e-3
/// (`crates/gravity/tests/tree.rs` measures 1.8e-3 at 0.4 and 2.8e-2 at 0.8 on a Plummer
/// sphere).
pub const DEFAULT_OPENING_ANGLE: f64 = 0.5;

/// `effects.reconstruction`: off, or the slope limiter of the reconstructed dissipation.
#[derive(Clone, Copy, Debug, Default, Deserialize, Serialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum ReconstructionKind {
    /// Raw particle differences.
    #[default]
    None,
    /// van Leer's harmonic-mean limiter.
    VanLeer,
    /// minmod.
    Minmod,
}

impl ReconstructionKind {
    /// The name as written in a scene.
    pub fn name(self) -> &'static str {
        match self {
            Self::None => "none",
            Self::VanLeer => "van_leer",
            Self::Minmod => "minmod",
        }
    }
}

/// `effects.gradient` (how the reconstruction's slopes are estimated) and
/// `effects.force_gradient` (which gradient the pair forces use).
#[derive(Clone, Copy, Debug, Default, Deserialize, Serialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum GradientKind {
    /// The SPH kernel-gradient difference estimate.
    #[default]
    Kernel,
    /// The matrix-corrected (linearly exact) estimate.
    Matrix,
}

impl GradientKind {
    /// The name as written in a scene.
    pub fn name(self) -> &'static str {
        match self {
            Self::Kernel => "kernel",
            Self::Matrix => "matrix",
        }
    }
}

impl Default for EffectsSpec {
    fn default() -> Self {
        Self {
            viscosity: true,
            conductivity: true,
            grad_h: true,
            switch: true,
            alpha_min: 0.1,
            alpha_max: 1.0,
            decay: 0.2,
            alpha_u: 1.0,
            reconstruction: ReconstructionKind::None,
            gradient: None,
            force_gradient: GradientKind::Kernel,
            self_gravity: false,
            opening_angle: None,
            thermal: ThermalKind::Energy,
            signal_speed: CourantSpeed::Coordinate,
        }
    }
}

/// Time integration.
#[derive(Clone, Copy, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct IntegratorSpec {
    /// Method.
    pub kind: IntegratorKind,
    /// Courant number.
    pub courant: f64,
    /// Acceleration-criterion coefficient (0 disables it).
    pub accel: f64,
    /// Largest time step.
    pub max_dt: f64,
    /// Fixed time step (overrides the adaptive control).
    pub fixed_dt: Option<f64>,
    /// Individual time steps: 0 (the default) steps every particle together; L > 0 lets each
    /// particle step by max_dt-sized big steps divided by 2^k, k = 0..=L, in power-of-two bins
    /// (`grsph_integrate::block_leapfrog`; fluids with the leapfrog and the adaptive control
    /// only; at most [`MAX_TIME_BINS`]).
    pub time_bins: u32,
    /// The Courant condition's signal speed: "coordinate" (the default: each particle's
    /// largest characteristic coordinate speed |lambda_+-|) or "relative" (the characteristic
    /// speeds relative to the emitting particle plus the particles' relative speed, over each
    /// particle and its neighbours: bulk motion does not shrink the step; fluids only).
    pub courant_speed: CourantSpeed,
}

/// `integrator.courant_speed`.
#[derive(Clone, Copy, Debug, Default, Deserialize, Serialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum CourantSpeed {
    /// max |lambda_+-| in the coordinate frame.
    #[default]
    Coordinate,
    /// Relative to the particles.
    Relative,
}

/// The most bins `integrator.time_bins` may ask for (`grsph_integrate::MAX_LEVELS`).
pub const MAX_TIME_BINS: u32 = 40;

impl Default for IntegratorSpec {
    fn default() -> Self {
        Self {
            kind: IntegratorKind::SspRk3,
            courant: 0.3,
            accel: 0.3,
            max_dt: 0.1,
            fixed_dt: None,
            time_bins: 0,
            courant_speed: CourantSpeed::Coordinate,
        }
    }
}

/// Integrators selectable from a scene.
#[derive(Clone, Copy, Debug, Deserialize, Serialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum IntegratorKind {
    /// SSP-RK2.
    SspRk2,
    /// SSP-RK3.
    SspRk3,
    /// Kick-drift-kick leapfrog: for fluids at one right-hand side per step
    /// (`grsph_integrate::leapfrog_kdk`), for dust the implicit, time-symmetric form.
    Leapfrog,
}

/// Output cadence.
#[derive(Clone, Copy, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct OutputSpec {
    /// Simulation time between snapshots (the first at t = 0, the last at end_time).
    pub every: f64,
    /// Draw every snapshot as a PNG beside it (`snapshot_NNNNN.png`): a profile of n, v, P in
    /// 1D, a map of N in 2D, the column density along z in 3D (`grsph render` draws others).
    pub render: bool,
}

impl Default for OutputSpec {
    fn default() -> Self {
        Self {
            every: f64::INFINITY,
            render: false,
        }
    }
}

/// A scene that passed [`Scene::validate`]. Only [`Scene::from_toml`], [`Scene::from_file`]
/// and [`Scene::into_valid`] make one, and a run takes nothing else, so a run never meets a
/// combination that validation refuses. It reads as a [`Scene`] (through `Deref`) but cannot
/// be changed in place: take the scene out with [`ValidScene::into_scene`], edit it and
/// validate it again.
///
/// ```compile_fail
/// # let text = "name = \"x\"\ndimension = 1\nend_time = 1.0\n[spacetime]\nkind = \"minkowski\"\n";
/// let mut scene = grsph_io::Scene::from_toml(text, "x.toml").unwrap();
/// scene.end_time = 2.0; // error: a validated scene is read-only
/// ```
///
/// ```
/// # let text = r#"
/// # name = "tube"
/// # dimension = 1
/// # end_time = 0.4
/// # [spacetime]
/// # kind = "minkowski"
/// # [domain]
/// # lo = [-0.5]
/// # hi = [1.5]
/// # [eos]
/// # kind = "ideal_gas"
/// # gamma = 1.6666666666666667
/// # [particles]
/// # kind = "riemann"
/// # interface = 0.5
/// # count_left = 200
/// # left = { n = 10.0, p = 13.333333333333334 }
/// # right = { n = 1.0, p = 1e-6 }
/// # "#;
/// let mut scene = grsph_io::Scene::from_toml(text, "tube.toml").unwrap().into_scene();
/// scene.end_time = -1.0;
/// let err = scene.into_valid("edited tube").unwrap_err();
/// assert!(err.to_string().contains("end_time = -1"));
/// ```
#[derive(Clone, Debug, PartialEq)]
pub struct ValidScene(Scene);

impl ValidScene {
    /// The scene, to edit (and validate again before a run).
    pub fn into_scene(self) -> Scene {
        self.0
    }
}

impl std::ops::Deref for ValidScene {
    type Target = Scene;
    fn deref(&self) -> &Scene {
        &self.0
    }
}

/// A scene that could not be read or is invalid: names the file, the key and the value.
#[derive(Debug, thiserror::Error)]
pub enum SceneError {
    /// The file could not be read.
    #[error("{file}: cannot read: {source}")]
    Read {
        /// The file.
        file: String,
        /// The I/O error.
        source: std::io::Error,
    },
    /// TOML syntax, an unknown key or a wrong type (the parser's message names the key and
    /// its line).
    #[error("{file}: {message}")]
    Parse {
        /// The file.
        file: String,
        /// The parser's message.
        message: String,
    },
    /// A value outside its physical range.
    #[error("{file}: {key} = {value} is invalid: {requirement}")]
    Invalid {
        /// The file.
        file: String,
        /// The dotted key.
        key: String,
        /// The value as written.
        value: String,
        /// What it must satisfy.
        requirement: String,
    },
    /// The scene could not be written as TOML.
    #[error("scene {scene}: cannot write as TOML: {message}")]
    Write {
        /// The scene's name.
        scene: String,
        /// The serialiser's message.
        message: String,
    },
    /// More than one invalid value: each as an [`SceneError::Invalid`], in the order of the
    /// file's sections.
    #[error("{file}: {} invalid values:{}", errors.len(), list(errors))]
    Several {
        /// The file.
        file: String,
        /// One error per invalid value.
        errors: Vec<SceneError>,
    },
}

/// The errors one per line, without the file name that the heading already gives.
fn list(errors: &[SceneError]) -> String {
    errors
        .iter()
        .map(|e| match e {
            SceneError::Invalid {
                key,
                value,
                requirement,
                ..
            } => format!("\n  {key} = {value} is invalid: {requirement}"),
            other => format!("\n  {other}"),
        })
        .collect()
}

impl Scene {
    /// The time at which the scene's clock starts: FLRW's t0, else 0. `end_time` is absolute,
    /// and output times are counted from here (also in a restart).
    pub fn start_time(&self) -> f64 {
        match self.spacetime {
            SpacetimeSpec::Flrw { t0, .. } => t0,
            _ => 0.0,
        }
    }

    /// Parses and validates scene text; `file` names it in errors.
    pub fn from_toml(text: &str, file: &str) -> Result<ValidScene, SceneError> {
        let scene: Scene = toml::from_str(text).map_err(|e| SceneError::Parse {
            file: file.to_owned(),
            message: e.to_string().trim_end().to_owned(),
        })?;
        scene.into_valid(file)
    }

    /// The scene as TOML text that [`Scene::from_toml`] reads back to an equal scene (every
    /// field written, defaults included; unset options left out).
    pub fn to_toml(&self) -> Result<String, SceneError> {
        toml::to_string(self).map_err(|e| SceneError::Write {
            scene: self.name.clone(),
            message: e.to_string(),
        })
    }

    /// Validates a scene built or edited in code; `file` names it in errors.
    pub fn into_valid(self, file: &str) -> Result<ValidScene, SceneError> {
        self.validate(file)?;
        Ok(ValidScene(self))
    }

    /// Reads, parses and validates a scene file.
    pub fn from_file(path: &std::path::Path) -> Result<(ValidScene, String), SceneError> {
        let file = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|source| SceneError::Read {
            file: file.clone(),
            source,
        })?;
        Ok((Self::from_toml(&text, &file)?, text))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const TUBE: &str = r#"
name = "tube"
dimension = 1
end_time = 0.4
[spacetime]
kind = "minkowski"
[domain]
lo = [-0.5]
hi = [1.5]
[eos]
kind = "ideal_gas"
gamma = 1.6666666666666667
[particles]
kind = "riemann"
interface = 0.5
count_left = 200
left = { n = 10.0, p = 13.333333333333334 }
right = { n = 1.0, p = 1e-6 }
"#;

    /// Each optional table's defaults have one source, its `Default`: an empty table reads as
    /// the default value, as an absent one does.
    #[test]
    fn an_empty_table_reads_as_its_default() {
        let absent = Scene::from_toml(TUBE, "tube").unwrap();
        assert_eq!(absent.kernel, KernelSpec::default());
        assert_eq!(absent.effects, EffectsSpec::default());
        assert_eq!(absent.integrator, IntegratorSpec::default());
        assert_eq!(absent.output, OutputSpec::default());
        let empty = format!("{TUBE}[kernel]\n[effects]\n[integrator]\n[output]\n");
        assert_eq!(Scene::from_toml(&empty, "tube").unwrap(), absent);
    }

    /// A scene written by `to_toml` reads back equal, bit for bit in every float (the
    /// validation suite builds its scenes as values and runs their text).
    #[test]
    fn to_toml_reads_back_equal() {
        let scene = Scene::from_toml(TUBE, "tube").unwrap().into_scene();
        let text = scene.to_toml().unwrap();
        let back = Scene::from_toml(&text, "written").unwrap().into_scene();
        assert_eq!(back, scene, "{text}");
        let ParticlesSpec::Riemann { left, .. } = &back.particles else {
            panic!("{text}")
        };
        assert_eq!(left.p.to_bits(), 13.333333333333334f64.to_bits());
    }
}
