//! The general-relativistic SPH equations of Rosswog (2010), "Relativistic smooth particle
//! hydrodynamics on a given background spacetime", Class. Quantum Grav. 27, 114108.
//!
//! # Conventions
//! Signature (-, +, +, +), G = c = 1, energies per baryon in units of m_0 c^2; coordinates and
//! index names as in `docs/conventions.md`. Equation numbers (n) refer to Rosswog (2010); every
//! formula is written out in `docs/equations.md`, section 3.
//!
//! # What is here
//! - [`Sph`]: a particle system on metric `M` with kernel `K`, equation of state `E`,
//!   dissipation model `Dm` and dimension `D`, all compile-time choices. [`Sph::rhs`] evaluates
//!   the semi-discrete equations: the h-N iteration (14), (15) with grad-h factors (18),
//!   con2prim, the momentum equation (30) and the energy equation (39), artificial viscosity
//!   and conductivity, and the viscosity switch.
//! - [`con2prim`](con2prim::con2prim): recovery of (v^i, n, u, P) from (N, S_i, e).
//! - [`Geodesics`]: pressureless dust, which needs no neighbours: eq. (30) reduces to the
//!   geodesic equation.
//! - Struct-of-arrays particle data: [`State`] (evolved) and [`Derived`].
//!
//! # Example
//!
//! Primitives to the evolved variables of Rosswog (2010) eqs. (26), (32) and back (con2prim), for
//! a hot gas moving at 0.9 c on Minkowski.
//!
//! ```
//! use grsph_metric::{Metric, Minkowski};
//! use grsph_sph_gr::IdealGas;
//! use grsph_sph_gr::con2prim::{Con2PrimParams, con2prim, prim2con};
//!
//! let eos = IdealGas { gamma: 5.0 / 3.0 };
//! let split = Minkowski.split(&[0.0; 4]);
//! let cons = prim2con(&eos, &split, [0.9, 0.0, 0.0], 2.0, 0.5);
//! let prim = con2prim(&eos, &cons, &split, None, &Con2PrimParams::default()).unwrap();
//! assert!((prim.n - 2.0).abs() < 1e-12 && (prim.u - 0.5).abs() < 1e-12);
//! assert!((prim.lorentz - 1.0 / (1.0f64 - 0.81).sqrt()).abs() < 1e-12);
//! ```

pub mod con2prim;
pub mod corrected;
mod dust;
pub mod eos;
mod params;
pub mod passes;
pub mod reconstruct;
mod self_gravity;
mod state;
mod system;

pub use dust::{Geodesics, dust_lorentz};
pub use eos::{Eos, IdealGas, Polytrope};
pub use params::{
    Dissipation, DissipationModel, DissipationParams, ForceGradient, FullDissipation,
    GradientEstimate, Ideal, Limiter, Reconstruction, SphParams, Thermal,
};
pub use self_gravity::SelfGravity;
pub use state::{Derived, State};
pub use system::{BlockSystem, LANES, PairLoop, PairTerms, Sph, Sym3, char_speeds, permute};

use grsph_metric::DomainError;
use grsph_neighbors::NeighborError;

/// Errors of the SPH evaluation; each names the particle and the offending value.
#[derive(Debug, thiserror::Error)]
pub enum SphError {
    /// A parameter is out of range.
    #[error("parameter {name} = {value} is invalid: {requirement}")]
    Param {
        /// Parameter name.
        name: &'static str,
        /// Its value.
        value: f64,
        /// What it must satisfy.
        requirement: &'static str,
    },
    /// A particle's field is out of range.
    #[error("particle {particle}: {field} = {value} is invalid")]
    BadParticle {
        /// Particle index.
        particle: usize,
        /// Field name.
        field: &'static str,
        /// Its value.
        value: f64,
    },
    /// State and particle set differ in size.
    #[error("state has {state} particles but the system has {particles}")]
    SizeMismatch {
        /// Particles in the state.
        state: usize,
        /// Particles in the system.
        particles: usize,
    },
    /// The h-N iteration failed for a particle.
    #[error("particle {particle}: density iteration failed at h = {h}: {reason}")]
    Density {
        /// Particle index.
        particle: usize,
        /// Last smoothing length.
        h: f64,
        /// Why.
        reason: &'static str,
    },
    /// con2prim failed for a particle.
    #[error("particle {particle}: {source}")]
    Con2Prim {
        /// Particle index.
        particle: usize,
        /// The solver's error, with the state.
        source: con2prim::Con2PrimError,
    },
    /// A particle is outside the spacetime's valid region (e.g. inside a Boyer-Lindquist
    /// horizon).
    #[error("particle {particle}: {source}")]
    Metric {
        /// Particle index.
        particle: usize,
        /// The metric's error.
        source: DomainError,
    },
    /// The neighbour search failed.
    #[error(transparent)]
    Neighbors(#[from] NeighborError),
    /// A combination of settings the solver does not support, said in words.
    #[error("unsupported: {0}")]
    Unsupported(&'static str),
    /// The self-gravity tree refused its input (a non-finite position, names the particle).
    #[error("self-gravity: {0}")]
    Gravity(#[from] grsph_gravity::GravityError),
}
