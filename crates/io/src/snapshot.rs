//! HDF5 snapshots and checkpoints (layout in `docs/scenes.md`, section "Snapshots").
//!
//! One dataset per field at the root of the file, particle index first: `x`, `v`, `s` are
//! n x 3, the others length n; attributes describe the run. The same file also carries the
//! GADGET-HDF5 layout that yt's Gadget frontend reads (`/Header`, `/PartType0`), so
//! `yt.load(path)` opens a snapshot as SPH data unmodified (`docs/scenes.md`, "Opening
//! snapshots"). A checkpoint is a snapshot that
//! also carries the solver's starting guesses (`h_guess`, `p_guess`), so a restart repeats the
//! interrupted run bit for bit. Runs in the entropy form (`effects.thermal = "entropy"`) also
//! write their evolved entropy variable (`entropy`), so that a restart continues from it rather
//! than from one recomputed from the primitives. Files are written to `<name>.tmp` and renamed, so a crash never
//! leaves a half-written snapshot under the final name.

use crate::BoundaryBudget;
use hdf5_pure::{AttrValue, File, FileBuilder};
use std::path::Path;

/// Everything a snapshot holds.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Snapshot {
    /// Simulation time.
    pub time: f64,
    /// Step number.
    pub step: u64,
    /// Spatial dimension of the run.
    pub dimension: u64,
    /// The scene file's text.
    pub scene: String,
    /// The spacetime's name.
    pub spacetime: String,
    /// The active passes, comma-separated.
    pub passes: String,
    /// Particle ids.
    pub id: Vec<u64>,
    /// Positions x^i (n x 3, row-major).
    pub x: Vec<[f64; 3]>,
    /// Coordinate velocities v^i.
    pub v: Vec<[f64; 3]>,
    /// Canonical momenta S_i.
    pub s: Vec<[f64; 3]>,
    /// Baryon numbers nu.
    pub nu: Vec<f64>,
    /// Computing-frame densities N.
    pub n_comp: Vec<f64>,
    /// Rest-frame densities n.
    pub n: Vec<f64>,
    /// The kernel's support radius in units of h (2 for M4, 3 for M6; 0 for dust, which has no
    /// kernel): `/PartType0/SmoothingLength` is this times h, the radius yt's kernels expect.
    pub kernel_support: f64,
    /// Specific internal energies u.
    pub u: Vec<f64>,
    /// Pressures P.
    pub p: Vec<f64>,
    /// Smoothing lengths h.
    pub h: Vec<f64>,
    /// Canonical energies e.
    pub e: Vec<f64>,
    /// Generalised Lorentz factors Theta.
    pub theta: Vec<f64>,
    /// Viscosity parameters.
    pub alpha_av: Vec<f64>,
    /// The entropy form's evolved entropy variable A (A = P / n^Gamma for the ideal gas;
    /// dataset `entropy`), or `None` for runs in the energy form, which do not evolve it.
    pub entropy: Option<Vec<f64>>,
    /// Held (boundary) particles, one flag per particle, or empty if none is held (dataset
    /// `held`, 1 for held, written only when some particle is held).
    pub held: Vec<bool>,
    /// Checkpoint only: the open boundaries' running account (dataset `boundary_budget`,
    /// nine values in [`BoundaryBudget::to_array`]'s order), so that a restarted run's
    /// diagnostics continue the same totals. `None` in snapshots, and in checkpoints of runs
    /// without open boundaries.
    pub budget: Option<BoundaryBudget>,
    /// Checkpoint only: the h-iteration's starting guesses.
    pub h_guess: Option<Vec<f64>>,
    /// Checkpoint only: con2prim's starting pressures.
    pub p_guess: Option<Vec<f64>>,
    /// Checkpoint only, of runs with the one-evaluation leapfrog: what its last full
    /// evaluation was made from, so that a restart repeats it (datasets `leapfrog_s`,
    /// `leapfrog_e`, `leapfrog_alpha_av`, `leapfrog_h_guess`, `leapfrog_p_guess`).
    pub leapfrog: Option<LeapfrogReplay>,
}

/// The one-evaluation leapfrog's last full evaluation (see `grsph_integrate::leapfrog_kdk`):
/// its rates were taken at the positions of the checkpoint and these predicted momenta, from
/// these starting guesses. A restart evaluates there again and continues bit for bit.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct LeapfrogReplay {
    /// Predicted canonical momenta S_i.
    pub s: Vec<[f64; 3]>,
    /// Predicted canonical energies e.
    pub e: Vec<f64>,
    /// Predicted viscosity parameters.
    pub alpha_av: Vec<f64>,
    /// The h-iteration's starting guesses of that evaluation.
    pub h_guess: Vec<f64>,
    /// con2prim's starting pressures of that evaluation.
    pub p_guess: Vec<f64>,
    /// Predicted entropy variables A (dataset `leapfrog_entropy`), or empty for runs in the
    /// energy form.
    pub entropy: Vec<f64>,
}

/// What the GADGET-HDF5 datasets hold, in the file (`/Header` attribute `grsph_units`).
pub const GADGET_UNITS: &str = "code units G = c = 1 (lengths and times in units of the black-hole mass M where there is one): Coordinates x^i, Velocities coordinate v^i = dx^i/dt (c = 1), Masses baryon number nu, Density computing-frame baryon density N = sqrt(gamma) W n (baryons per coordinate volume), InternalEnergy specific internal energy u in the rest frame (c^2 = 1), SmoothingLength the kernel's support radius (kernel_support h); yt's Gadget unit defaults do not apply: pass unit_base";

/// Units written into every snapshot.
pub const UNITS: &str = "G = c = 1; lengths and times in units of the black-hole mass M where there is one; energies per baryon in m0 c^2";

/// Snapshot I/O errors, naming the file and the field.
#[derive(Debug, thiserror::Error)]
pub enum SnapshotError {
    /// The file could not be written.
    #[error("{file}: cannot write snapshot: {message}")]
    Write {
        /// The file.
        file: String,
        /// Why.
        message: String,
    },
    /// The file is not a readable HDF5 snapshot (missing, truncated or corrupt).
    #[error("{file}: not a readable HDF5 snapshot: {message}")]
    Read {
        /// The file.
        file: String,
        /// Why.
        message: String,
    },
    /// A field is missing or has the wrong size or type.
    #[error("{file}: field {field}: {message}")]
    Field {
        /// The file.
        file: String,
        /// The dataset or attribute.
        field: String,
        /// What is wrong.
        message: String,
    },
}

fn flat3(v: &[[f64; 3]]) -> Vec<f64> {
    v.iter().flat_map(|r| r.iter().copied()).collect()
}

impl Snapshot {
    /// Number of particles.
    pub fn len(&self) -> usize {
        self.nu.len()
    }

    /// True if there are no particles.
    pub fn is_empty(&self) -> bool {
        self.nu.is_empty()
    }

    /// Writes the snapshot to `path` (via `path.tmp` and a rename).
    pub fn write(&self, path: &Path) -> Result<(), SnapshotError> {
        let file = path.display().to_string();
        let werr = |message: String| SnapshotError::Write {
            file: file.clone(),
            message,
        };
        let n = self.len() as u64;
        let mut b = FileBuilder::new();
        b.set_attr("time", AttrValue::F64(self.time));
        b.set_attr("step", AttrValue::U64(self.step));
        b.set_attr("dimension", AttrValue::U64(self.dimension));
        b.set_attr("n_particles", AttrValue::U64(n));
        b.set_attr("scene", AttrValue::String(self.scene.clone()));
        b.set_attr("spacetime", AttrValue::String(self.spacetime.clone()));
        b.set_attr("passes", AttrValue::String(self.passes.clone()));
        b.set_attr(
            "code_version",
            AttrValue::String(format!("grsph {}", env!("CARGO_PKG_VERSION"))),
        );
        b.set_attr("units", AttrValue::String(UNITS.to_owned()));
        b.set_attr(
            "checkpoint",
            AttrValue::U64(u64::from(self.h_guess.is_some())),
        );
        b.set_attr("kernel_support", AttrValue::F64(self.kernel_support));
        self.gadget_groups(&mut b);
        b.create_dataset("id")
            .with_u64_data(&self.id)
            .with_shape(&[n]);
        for (name, v) in [("x", &self.x), ("v", &self.v), ("s", &self.s)] {
            b.create_dataset(name)
                .with_f64_data(&flat3(v))
                .with_shape(&[n, 3]);
        }
        let scalars: [(&str, &Vec<f64>); 9] = [
            ("nu", &self.nu),
            ("n_comp", &self.n_comp),
            ("n", &self.n),
            ("u", &self.u),
            ("p", &self.p),
            ("h", &self.h),
            ("e", &self.e),
            ("theta", &self.theta),
            ("alpha_av", &self.alpha_av),
        ];
        for (name, v) in scalars {
            b.create_dataset(name).with_f64_data(v).with_shape(&[n]);
        }
        if self.held.iter().any(|&h| h) {
            let flags: Vec<u64> = self.held.iter().map(|&h| u64::from(h)).collect();
            b.create_dataset("held")
                .with_u64_data(&flags)
                .with_shape(&[n]);
        }
        if let Some(budget) = &self.budget {
            b.create_dataset("boundary_budget")
                .with_f64_data(&budget.to_array())
                .with_shape(&[9]);
        }
        if let Some(a) = &self.entropy {
            b.create_dataset("entropy")
                .with_f64_data(a)
                .with_shape(&[n]);
        }
        if let (Some(hg), Some(pg)) = (&self.h_guess, &self.p_guess) {
            b.create_dataset("h_guess")
                .with_f64_data(hg)
                .with_shape(&[n]);
            b.create_dataset("p_guess")
                .with_f64_data(pg)
                .with_shape(&[n]);
        }
        if let Some(lf) = &self.leapfrog {
            b.create_dataset("leapfrog_s")
                .with_f64_data(&flat3(&lf.s))
                .with_shape(&[n, 3]);
            for (name, v) in [
                ("leapfrog_e", &lf.e),
                ("leapfrog_alpha_av", &lf.alpha_av),
                ("leapfrog_h_guess", &lf.h_guess),
                ("leapfrog_p_guess", &lf.p_guess),
            ] {
                b.create_dataset(name).with_f64_data(v).with_shape(&[n]);
            }
            if !lf.entropy.is_empty() {
                b.create_dataset("leapfrog_entropy")
                    .with_f64_data(&lf.entropy)
                    .with_shape(&[n]);
            }
        }
        let mut tmp = path.as_os_str().to_owned();
        tmp.push(".tmp");
        let tmp = std::path::PathBuf::from(tmp);
        // Streamed to the file as it is laid out (the whole file is never held in memory:
        // at 1e6 particles that saved about 240 bytes per particle of the run's peak). A write
        // that fails part way removes its temporary file; the final name is only ever
        // replaced by a complete file.
        let streamed = std::fs::File::create(&tmp)
            .map_err(hdf5_pure::Error::Io)
            .and_then(|f| b.finish_to(f));
        if let Err(e) = streamed {
            let _ = std::fs::remove_file(&tmp);
            return Err(werr(e.to_string()));
        }
        std::fs::rename(&tmp, path).map_err(|e| werr(e.to_string()))?;
        Ok(())
    }

    /// The GADGET-HDF5 groups yt's Gadget frontend reads: gas only (type 0), per-particle masses
    /// (MassTable zero), one file. No `Code` attribute, so yt does not pick another frontend.
    /// Masses are baryon numbers nu and Density the computing-frame density N, so that
    /// Masses / Density is the particle's coordinate volume, as SPH interpolation needs.
    fn gadget_groups(&self, b: &mut FileBuilder) {
        let n = self.len() as u64;
        // yt places a Gadget box at [0, BoxSize]^3; grsph's coordinates are not shifted, so the
        // particles' extent (padded by the largest support radius) is recorded for yt's
        // `bounding_box` argument, and BoxSize is its largest side.
        let support: Vec<f64> = self.h.iter().map(|h| self.kernel_support * h).collect();
        let pad = support.iter().copied().fold(0.0, f64::max);
        let mut lo = [f64::INFINITY; 3];
        let mut hi = [f64::NEG_INFINITY; 3];
        for x in &self.x {
            for k in 0..3 {
                lo[k] = lo[k].min(x[k] - pad);
                hi[k] = hi[k].max(x[k] + pad);
            }
        }
        if self.x.is_empty() {
            (lo, hi) = ([0.0; 3], [1.0; 3]);
        }
        let side = (0..3).map(|k| hi[k] - lo[k]).fold(0.0, f64::max);
        let count = u32::try_from(n).unwrap_or(u32::MAX);
        let high = u32::try_from(n >> 32).unwrap_or(u32::MAX);
        let mut header = b.create_group("Header");
        header.set_attr(
            "NumPart_ThisFile",
            AttrValue::U32Array(vec![count, 0, 0, 0, 0, 0]),
        );
        header.set_attr(
            "NumPart_Total",
            AttrValue::U32Array(vec![count, 0, 0, 0, 0, 0]),
        );
        header.set_attr(
            "NumPart_Total_HighWord",
            AttrValue::U32Array(vec![high, 0, 0, 0, 0, 0]),
        );
        header.set_attr("MassTable", AttrValue::F64Array(vec![0.0; 6]));
        header.set_attr("NumFilesPerSnapshot", AttrValue::I32(1));
        header.set_attr("Time", AttrValue::F64(self.time));
        header.set_attr("Redshift", AttrValue::F64(0.0));
        header.set_attr("BoxSize", AttrValue::F64(side));
        header.set_attr("Omega0", AttrValue::F64(0.0));
        header.set_attr("OmegaLambda", AttrValue::F64(0.0));
        header.set_attr("HubbleParam", AttrValue::F64(1.0));
        header.set_attr("grsph_bounding_box_lo", AttrValue::F64Array(lo.to_vec()));
        header.set_attr("grsph_bounding_box_hi", AttrValue::F64Array(hi.to_vec()));
        header.set_attr("grsph_units", AttrValue::String(GADGET_UNITS.to_owned()));
        b.add_group(header.finish());
        let mut gas = b.create_group("PartType0");
        for (name, v) in [("Coordinates", &self.x), ("Velocities", &self.v)] {
            gas.create_dataset(name)
                .with_f64_data(&flat3(v))
                .with_shape(&[n, 3]);
        }
        for (name, v) in [
            ("Masses", &self.nu),
            ("Density", &self.n_comp),
            ("InternalEnergy", &self.u),
        ] {
            gas.create_dataset(name).with_f64_data(v).with_shape(&[n]);
        }
        gas.create_dataset("SmoothingLength")
            .with_f64_data(&support)
            .with_shape(&[n]);
        gas.create_dataset("ParticleIDs")
            .with_u64_data(&self.id)
            .with_shape(&[n]);
        b.add_group(gas.finish());
    }

    /// Reads and checks a snapshot: every field present with n (or n x 3) entries, finite.
    pub fn read(path: &Path) -> Result<Self, SnapshotError> {
        let file = path.display().to_string();
        let bytes = std::fs::read(path).map_err(|e| SnapshotError::Read {
            file: file.clone(),
            message: e.to_string(),
        })?;
        let h5 = File::from_bytes(bytes).map_err(|e| SnapshotError::Read {
            file: file.clone(),
            message: e.to_string(),
        })?;
        let ferr = |field: &str, message: String| SnapshotError::Field {
            file: file.clone(),
            field: field.to_owned(),
            message,
        };
        let attrs = h5.root().attrs().map_err(|e| ferr("/", e.to_string()))?;
        let num = |name: &str| -> Result<f64, SnapshotError> {
            match attrs.get(name) {
                Some(AttrValue::F64(v)) => Ok(*v),
                Some(AttrValue::U64(v)) => Ok(*v as f64),
                Some(AttrValue::I64(v)) => Ok(*v as f64),
                Some(other) => Err(ferr(name, format!("has type {other:?}, expected a number"))),
                None => Err(ferr(name, "attribute missing".into())),
            }
        };
        let text = |name: &str| -> Result<String, SnapshotError> {
            match attrs.get(name) {
                Some(AttrValue::String(s)) | Some(AttrValue::AsciiString(s)) => Ok(s.clone()),
                Some(other) => Err(ferr(name, format!("has type {other:?}, expected a string"))),
                None => Err(ferr(name, "attribute missing".into())),
            }
        };
        let n = num("n_particles")? as usize;
        let read_f64 = |name: &str, len: usize| -> Result<Vec<f64>, SnapshotError> {
            let ds = h5
                .dataset(name)
                .map_err(|e| ferr(name, format!("dataset missing or unreadable: {e}")))?;
            let v = ds
                .read_f64()
                .map_err(|e| ferr(name, format!("cannot read: {e}")))?;
            if v.len() != len {
                return Err(ferr(
                    name,
                    format!("has {} values, expected {len}", v.len()),
                ));
            }
            if let Some(i) = v.iter().position(|x| !x.is_finite()) {
                return Err(ferr(
                    name,
                    format!("value {} at index {i} is not finite", v[i]),
                ));
            }
            Ok(v)
        };
        let rows = |name: &str| -> Result<Vec<[f64; 3]>, SnapshotError> {
            let v = read_f64(name, 3 * n)?;
            Ok(v.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect())
        };
        let ids = h5
            .dataset("id")
            .map_err(|e| ferr("id", format!("dataset missing or unreadable: {e}")))?
            .read_u64()
            .map_err(|e| ferr("id", format!("cannot read: {e}")))?;
        if ids.len() != n {
            return Err(ferr(
                "id",
                format!("has {} values, expected {n}", ids.len()),
            ));
        }
        // Optional: absent when no particle is held (and in snapshots written before held
        // particles existed).
        let held = match h5.dataset("held") {
            Err(_) => Vec::new(),
            Ok(ds) => {
                let v = ds
                    .read_u64()
                    .map_err(|e| ferr("held", format!("cannot read: {e}")))?;
                if v.len() != n {
                    return Err(ferr(
                        "held",
                        format!("has {} values, expected {n}", v.len()),
                    ));
                }
                if let Some(i) = v.iter().position(|&f| f > 1) {
                    return Err(ferr(
                        "held",
                        format!("value {} at index {i} is not 0 or 1", v[i]),
                    ));
                }
                v.iter().map(|&f| f == 1).collect()
            }
        };
        let checkpoint = num("checkpoint")? != 0.0;
        // Optional: only checkpoints of runs with open boundaries carry it.
        let budget = match h5.dataset("boundary_budget") {
            Err(_) => None,
            Ok(ds) => {
                let v = ds
                    .read_f64()
                    .map_err(|e| ferr("boundary_budget", format!("cannot read: {e}")))?;
                let arr: [f64; 9] = v.as_slice().try_into().map_err(|_| {
                    ferr(
                        "boundary_budget",
                        format!("has {} values, expected 9", v.len()),
                    )
                })?;
                if let Some(i) = arr.iter().position(|x| !x.is_finite()) {
                    return Err(ferr(
                        "boundary_budget",
                        format!("value {} at index {i} is not finite", arr[i]),
                    ));
                }
                Some(BoundaryBudget::from_array(&arr))
            }
        };
        // Optional: only checkpoints of one-evaluation leapfrog runs carry it.
        let leapfrog = if checkpoint && h5.dataset("leapfrog_e").is_ok() {
            Some(LeapfrogReplay {
                s: rows("leapfrog_s")?,
                e: read_f64("leapfrog_e", n)?,
                alpha_av: read_f64("leapfrog_alpha_av", n)?,
                h_guess: read_f64("leapfrog_h_guess", n)?,
                p_guess: read_f64("leapfrog_p_guess", n)?,
                entropy: if h5.dataset("leapfrog_entropy").is_ok() {
                    read_f64("leapfrog_entropy", n)?
                } else {
                    Vec::new()
                },
            })
        } else {
            None
        };
        // Written since the GADGET layout was added; 0 (unknown) for older snapshots.
        let kernel_support = match attrs.get("kernel_support") {
            None => 0.0,
            Some(_) => num("kernel_support")?,
        };
        Ok(Snapshot {
            time: num("time")?,
            step: num("step")? as u64,
            dimension: num("dimension")? as u64,
            scene: text("scene")?,
            spacetime: text("spacetime")?,
            passes: text("passes")?,
            id: ids,
            x: rows("x")?,
            v: rows("v")?,
            s: rows("s")?,
            nu: read_f64("nu", n)?,
            n_comp: read_f64("n_comp", n)?,
            n: read_f64("n", n)?,
            kernel_support,
            u: read_f64("u", n)?,
            p: read_f64("p", n)?,
            h: read_f64("h", n)?,
            e: read_f64("e", n)?,
            theta: read_f64("theta", n)?,
            alpha_av: read_f64("alpha_av", n)?,
            // Optional: only runs in the entropy form write it.
            entropy: if h5.dataset("entropy").is_ok() {
                Some(read_f64("entropy", n)?)
            } else {
                None
            },
            held,
            budget,
            h_guess: if checkpoint {
                Some(read_f64("h_guess", n)?)
            } else {
                None
            },
            p_guess: if checkpoint {
                Some(read_f64("p_guess", n)?)
            } else {
                None
            },
            leapfrog,
        })
    }
}
