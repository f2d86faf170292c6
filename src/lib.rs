//! grsph: general-relativistic smoothed particle hydrodynamics on a given, analytic background
//! spacetime, after Rosswog (2010), "Relativistic smooth particle hydrodynamics on a given
//! background spacetime", Class. Quantum Grav. 27, 114108.
//!
//! This facade re-exports the workspace's crates; each can also be used on its own.
//! Conventions: signature (-, +, +, +), G = c = 1; see `docs/conventions.md`.

pub use grsph_exact as exact;
pub use grsph_integrate as integrate;
pub use grsph_kernel as kernel;
pub use grsph_metric as metric;
pub use grsph_neighbors as neighbors;
pub use grsph_sph_gr as sph;
