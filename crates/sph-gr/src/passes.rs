//! Which passes ran: per-thread counters incremented once per call of each pass (not per
//! particle), so that tests can prove that a pass a scene did not ask for never runs. The
//! counters are thread-local: a pass is counted on the thread that called it (the rayon
//! workers it fans out to are not counted separately). `grsph::run::run` runs its time loop on
//! a rayon worker: read the counters around a run inside `rayon::scope` to see its passes.

use std::cell::Cell;

/// Counts of pass executions on the current thread.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct PassCounts {
    /// h-N iterations with neighbour search (`Sph::density`).
    pub density: u64,
    /// Pair loops (`Sph::pair_forces`, `Sph::pair_forces_symmetric`).
    pub pair_loop: u64,
    /// Gravitational source terms (d_i g) computed.
    pub gravity: u64,
    /// d_t g source terms computed.
    pub dtg: u64,
    /// Pair loops with viscosity compiled in.
    pub viscosity: u64,
    /// Pair loops with conductivity compiled in.
    pub conductivity: u64,
    /// Geodesic (dust) right-hand sides.
    pub geodesic: u64,
    /// Rebuilds of the candidate neighbour lists (within `Sph::density`): of all of them, or
    /// of the rows of the particles whose lists no longer held.
    pub neighbour_rebuilds: u64,
    /// Rows those rebuilds searched (the particle count for a rebuild of all of them).
    pub neighbour_rows_rebuilt: u64,
    /// Gradient passes for the reconstructed dissipation (`Sph::gradients`).
    pub gradients: u64,
    /// Matrix passes of the matrix-corrected force gradients (`Sph::force_matrices`).
    pub force_matrices: u64,
    /// Self-gravity passes (tree or direct sum; `effects.self_gravity`).
    pub self_gravity: u64,
    /// Recoveries of e from the entropy form's A (`Sph::energy_from_entropy` with
    /// `Thermal::Entropy`).
    pub entropy: u64,
    /// h-N solves that made at least one kernel sum (per particle, unlike the others): about
    /// one per particle per density pass, plus the re-solves after a rebuild the iteration
    /// asked for.
    pub h_solves: u64,
    /// Newton(-bisection) iterations of those solves, each one kernel sum.
    pub h_iterations: u64,
}

thread_local! {
    static COUNTS: Cell<PassCounts> = const { Cell::new(PassCounts {
        density: 0, pair_loop: 0, gravity: 0, dtg: 0, viscosity: 0, conductivity: 0, geodesic: 0,
        neighbour_rebuilds: 0, neighbour_rows_rebuilt: 0, gradients: 0, force_matrices: 0, self_gravity: 0, entropy: 0,
        h_solves: 0, h_iterations: 0,
    }) };
}

/// The counts on this thread so far.
pub fn counts() -> PassCounts {
    COUNTS.with(Cell::get)
}

pub(crate) fn bump(f: impl FnOnce(&mut PassCounts)) {
    COUNTS.with(|c| {
        let mut v = c.get();
        f(&mut v);
        c.set(v);
    });
}
