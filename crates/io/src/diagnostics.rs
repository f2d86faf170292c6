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
    /// What open boundaries have exchanged with the particle set up to this row (all zero
    /// for a run without them).
    pub boundary: BoundaryBudget,
    /// The fluid's Newtonian gravitational self-energy (1/2) sum nu Phi (G = 1; 0 without
    /// `effects.self_gravity`), from the evaluation at this row's state: with self-gravity the
    /// conserved total on Minkowski is `energy + gravitational_energy`.
    pub gravitational_energy: f64,
    /// Wall time since the start of the run, seconds.
    pub wall: f64,
}

/// Baryon number, canonical energy and angular momentum about z of a set of particles:
/// sum nu, sum nu e, sum nu (x S_y - y S_x).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Ledger {
    /// sum nu.
    pub baryons: f64,
    /// sum nu e.
    pub energy: f64,
    /// sum nu (x S_y - y S_x).
    pub angular_momentum_z: f64,
}

impl Ledger {
    /// Adds one particle of baryon number `nu`, energy per baryon `e`, position `x` and
    /// canonical momentum per baryon `s_dn`.
    pub fn add(&mut self, nu: f64, e: f64, x: [f64; 3], s_dn: [f64; 3]) {
        self.baryons += nu;
        self.energy += nu * e;
        self.angular_momentum_z += nu * (x[0] * s_dn[1] - x[1] * s_dn[0]);
    }
}

/// The running account of open boundaries (Michel inflow), cumulative from the start of the
/// run: what entered through injection, what left through the accretion radius, and what the
/// held zones changed by setting their particles to the exact solution (their energy and
/// angular momentum after the overwrite minus before; baryon numbers are never changed, so
/// `held.baryons` stays 0). With these, the particles' totals at time t obey
/// `totals(t) + accreted = totals(0) + injected + held + (what the scheme itself does not
/// conserve)`; for the baryon number the last term is zero.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct BoundaryBudget {
    /// Particles added (at their state when added).
    pub injected: Ledger,
    /// Particles removed (at their state when removed).
    pub accreted: Ledger,
    /// Net change made by holding particles on the exact solution.
    pub held: Ledger,
}

impl BoundaryBudget {
    /// The nine numbers in the order injected, accreted, held, each (baryons, energy,
    /// angular_momentum_z): the checkpoint's `boundary_budget` dataset.
    pub fn to_array(&self) -> [f64; 9] {
        let l = |l: &Ledger| [l.baryons, l.energy, l.angular_momentum_z];
        let (i, a, h) = (l(&self.injected), l(&self.accreted), l(&self.held));
        [i[0], i[1], i[2], a[0], a[1], a[2], h[0], h[1], h[2]]
    }

    /// The inverse of [`BoundaryBudget::to_array`].
    pub fn from_array(v: &[f64; 9]) -> Self {
        let l = |k: usize| Ledger {
            baryons: v[k],
            energy: v[k + 1],
            angular_momentum_z: v[k + 2],
        };
        Self {
            injected: l(0),
            accreted: l(3),
            held: l(6),
        }
    }
}

/// A CSV diagnostics file, flushed after every row so that an interrupted run keeps its table.
pub struct Diagnostics {
    out: std::io::BufWriter<std::fs::File>,
}

/// The CSV header.
/// The columns `injected_*`, `accreted_*` and `held_*` are the cumulative [`BoundaryBudget`]
/// (`held_baryons` is always 0 and not written); `gravitational_energy` is
/// [`DiagnosticsRow::gravitational_energy`]; the wall time stays the last column.
pub const HEADER: &str = "time,dt,baryons,energy,momentum_x,momentum_y,momentum_z,angular_momentum_z,w_min,w_max,con2prim_iterations,injected_baryons,injected_energy,injected_angular_momentum_z,accreted_baryons,accreted_energy,accreted_angular_momentum_z,held_energy,held_angular_momentum_z,gravitational_energy,wall_s";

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
            "{:.17e},{:.17e},{:.17e},{:.17e},{:.17e},{:.17e},{:.17e},{:.17e},{:.17e},{:.17e},{},\
             {:.17e},{:.17e},{:.17e},{:.17e},{:.17e},{:.17e},{:.17e},{:.17e},{:.17e},{:.3}",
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
            r.boundary.injected.baryons,
            r.boundary.injected.energy,
            r.boundary.injected.angular_momentum_z,
            r.boundary.accreted.baryons,
            r.boundary.accreted.energy,
            r.boundary.accreted.angular_momentum_z,
            r.boundary.held.energy,
            r.boundary.held.angular_momentum_z,
            r.gravitational_energy,
            r.wall
        )?;
        self.out.flush()
    }
}
