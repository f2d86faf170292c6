//! Input and output for grsph: scene files (TOML, serde), HDF5 snapshots and checkpoints
//! (pure-Rust writer and reader, no system library), and CSV diagnostics.
//!
//! Conventions: G = c = 1; every snapshot records its units and the scene it came from.

mod diagnostics;
pub mod scene;
mod snapshot;

pub use diagnostics::{Diagnostics, DiagnosticsRow, HEADER};
pub use scene::{Scene, SceneError};
pub use snapshot::{GADGET_UNITS, Snapshot, SnapshotError, UNITS};
