//! grsph: general-relativistic smoothed particle hydrodynamics on a given, analytic background
//! spacetime, after Rosswog (2010), "Relativistic smooth particle hydrodynamics on a given
//! background spacetime", Class. Quantum Grav. 27, 114108.
//!
//! This facade re-exports the workspace's crates (each can also be used on its own) and glues a
//! scene to a simulation: [`run::run`] resolves, once, the passes a scene calls for and runs the
//! matching monomorphised code path. Conventions: signature (-, +, +, +), G = c = 1; see
//! `docs/conventions.md`.

pub use grsph_exact as exact;
pub use grsph_integrate as integrate;
pub use grsph_io as io;
pub use grsph_kernel as kernel;
pub use grsph_metric as metric;
pub use grsph_neighbors as neighbors;
pub use grsph_sph_gr as sph;

pub mod compare;
mod glass;
mod michel;
pub mod preflight;
pub mod render;
pub mod run;
pub mod scenes;
mod setup;
pub mod tde;
pub use setup::{Exact, ExactState, Region, exact_solution, star};

/// The passes a run executes, resolved once from the scene (and recorded in every snapshot).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct ActivePasses {
    /// Neighbour search and the h-N iteration (off for dust).
    pub neighbour_search: bool,
    /// Hydrodynamic pair loop, eqs. (30) and (39) (off for dust).
    pub pair_loop: bool,
    /// Gravitational source terms (off on a flat spacetime).
    pub gravity: bool,
    /// The d_t g term of eq. (39) (off on a static spacetime).
    pub dtg: bool,
    /// Artificial viscosity.
    pub viscosity: bool,
    /// Artificial conductivity.
    pub conductivity: bool,
    /// Time-dependent viscosity parameter.
    pub viscosity_switch: bool,
    /// grad-h factors.
    pub grad_h: bool,
    /// Reconstructed dissipation: the gradient pass and the limited jumps in the pair loop.
    pub reconstruction: bool,
    /// Matrix-corrected gradients in the pair forces: the matrix pass and the corrected pairs.
    pub matrix_forces: bool,
    /// The fluid's Newtonian self-gravity (tree walk and softening's grad-h term).
    pub self_gravity: bool,
    /// The entropy form of the thermal variable: A evolved, and e recovered from (N, S_i, A)
    /// at every step's start (`effects.thermal = "entropy"`).
    pub entropy: bool,
}

impl core::fmt::Display for ActivePasses {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        let names = [
            (self.neighbour_search, "neighbour_search"),
            (self.pair_loop, "pair_loop"),
            (self.gravity, "gravity"),
            (self.dtg, "dtg"),
            (self.viscosity, "viscosity"),
            (self.conductivity, "conductivity"),
            (self.viscosity_switch, "viscosity_switch"),
            (self.grad_h, "grad_h"),
            (self.reconstruction, "reconstruction"),
            (self.matrix_forces, "matrix_forces"),
            (self.self_gravity, "self_gravity"),
            (self.entropy, "entropy"),
        ];
        let on: Vec<&str> = names.iter().filter(|(b, _)| *b).map(|(_, n)| *n).collect();
        if on.is_empty() {
            write!(f, "geodesic")
        } else {
            write!(f, "{}", on.join(","))
        }
    }
}

/// Errors of a run, each naming what was wrong.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// The scene file is unreadable or invalid.
    #[error(transparent)]
    Scene(#[from] grsph_io::SceneError),
    /// An input file (snapshot) is unreadable or inconsistent with the scene.
    #[error("{0}")]
    Input(String),
    /// The initial conditions are invalid (e.g. a particle inside a horizon).
    #[error("{0}")]
    Setup(String),
    /// The evolution failed.
    #[error("at t = {t}, step {step}: {message}")]
    Physics {
        /// Simulation time.
        t: f64,
        /// Step.
        step: u64,
        /// What failed.
        message: String,
    },
    /// An output could not be written.
    #[error("{0}")]
    Output(String),
}
