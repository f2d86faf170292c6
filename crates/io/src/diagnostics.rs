//! The per-run diagnostics table (CSV), one row per step.

use std::io::Write;
use std::path::Path;

/// One row of the diagnostics table. The totals count fluid particles only: held (boundary)
/// particles keep their state and are left out, so with a boundary the totals change by the
/// forces the boundary exerts on the fluid.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct DiagnosticsRow {
    /// Simulation time.
    pub time: f64,
    /// Time step taken from here.
    pub dt: f64,
    /// Total baryon number sum nu.
    pub baryons: f64,
    /// Total canonical energy sum nu e (eq. 31).
    pub energy: f64,
    /// Total canonical momentum sum nu S_i.
    pub momentum: [f64; 3],
    /// sum nu (x S_y - y S_x).
    pub angular_momentum_z: f64,
    /// Smallest Lorentz factor W.
    pub w_min: f64,
    /// Largest Lorentz factor W.
    pub w_max: f64,
    /// con2prim iterations summed over particles in the step's first evaluation.
    pub con2prim_iterations: u64,
    /// Wall time since the start of the run, seconds.
    pub wall: f64,
}

/// A CSV diagnostics file, flushed after every row so that an interrupted run keeps its table.
pub struct Diagnostics {
    out: std::io::BufWriter<std::fs::File>,
}

/// The CSV header.
pub const HEADER: &str = "time,dt,baryons,energy,momentum_x,momentum_y,momentum_z,angular_momentum_z,w_min,w_max,con2prim_iterations,wall_s";

impl Diagnostics {
    /// Creates (or truncates) the table at `path` and writes the header.
    pub fn create(path: &Path) -> std::io::Result<Self> {
        let mut out = std::io::BufWriter::new(std::fs::File::create(path)?);
        writeln!(out, "{HEADER}")?;
        Ok(Self { out })
    }

    /// Opens an existing table for appending (restart).
    pub fn append(path: &Path) -> std::io::Result<Self> {
        let file = std::fs::OpenOptions::new().append(true).open(path)?;
        Ok(Self {
            out: std::io::BufWriter::new(file),
        })
    }

    /// Appends a row.
    pub fn row(&mut self, r: &DiagnosticsRow) -> std::io::Result<()> {
        writeln!(
            self.out,
            "{:.17e},{:.17e},{:.17e},{:.17e},{:.17e},{:.17e},{:.17e},{:.17e},{:.17e},{:.17e},{},{:.3}",
            r.time,
            r.dt,
            r.baryons,
            r.energy,
            r.momentum[0],
            r.momentum[1],
            r.momentum[2],
            r.angular_momentum_z,
            r.w_min,
            r.w_max,
            r.con2prim_iterations,
            r.wall
        )?;
        self.out.flush()
    }
}
