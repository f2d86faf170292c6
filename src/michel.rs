//! Michel accretion set-up and its open boundaries: shells of particles on the exact solution
//! (`grsph_exact::michel`), spaced by continuity, removal and recording inside the accretion
//! radius, the outermost shells held on the exact solution, and injection of new shells at the
//! outer radius.
//!
//! Shells (Liptai & Price 2019 build Phantom's injection test this way): every shell has the
//! same N_s particles on a Fibonacci sphere, turned by a random rotation seeded by the scene's
//! seed and the shell's number, so successive shells never line up radially. A shell is
//! launched from the outer radius r_out every dt_s = nu N_s / Mdot, with Mdot = 4 pi r^2 N |v^r|
//! the exact solution's baryon flux through a coordinate sphere (N = sqrt(gamma) W n the
//! computing-frame density, v^r = dr/dt the coordinate speed): in the steady flow a shell at
//! r then sits v^r(r) dt_s from the next, which is continuity, N(r) = nu N_s / (4 pi r^2
//! |v^r| dt_s). N_s is chosen from the radial over on-shell spacing q at r_out: with on-shell
//! spacing d_s = sqrt(4 pi r_out^2 / N_s) and radial spacing q d_s, d_s^2 q d_s = nu / N.
//! At the start the domain holds the shells launched at t0 - j dt_s (j = 0, 1, ...), each
//! placed where the exact solution's dr/dt = v^r(r) has carried it (RK4).
//!
//! Shell k (numbered from the innermost at the start, k = 0) is launched at
//! t0 + (k - top) dt_s, top being the outermost shell at the start, and its particles carry
//! the ids k N_s .. (k + 1) N_s: a particle's shell, and so its launch time, follows from its
//! id, which is why a restart from a checkpoint needs nothing beyond the ids, the time and the
//! running [`BoundaryBudget`].

use crate::RunError;
use crate::setup::Seed;
use grsph_exact::michel::{FreeFall, Michel, MichelState};
use grsph_io::scene::FluidState;
use grsph_io::{BoundaryBudget, Ledger};
use grsph_kernel::Kernel;
use grsph_metric::Metric;
use grsph_sph_gr::con2prim::prim2con_w;
use grsph_sph_gr::{DissipationModel, Eos, Sph, State};
use rand::{RngExt, SeedableRng};
use rayon::prelude::*;

/// The exact radial inflow a run holds its boundaries on.
#[derive(Clone, Copy, Debug)]
pub(crate) enum Inflow {
    /// Michel's transonic flow (ideal gas).
    Michel(Michel),
    /// Cold free fall (polytrope of negligible pressure).
    FreeFall(FreeFall),
}

impl Inflow {
    /// The flow at radius r.
    pub(crate) fn at(&self, r: f64) -> MichelState {
        match self {
            Self::Michel(m) => m.at(r),
            Self::FreeFall(f) => f.at(r),
        }
    }
}

/// The exact flow at a Cartesian point: Eulerian velocity V^i, Lorentz factor W w.r.t. normal
/// observers, rest density n, pressure P and specific internal energy u. With the spatial
/// 4-velocity w^i = u^r x^i / r, u^t solves g_tt (u^t)^2 + 2 g_ti w^i u^t + g_ij w^i w^j = -1
/// (the positive root outside the horizon); then v^i = w^i / u^t, V^i = (v^i + beta^i)/alpha and
/// W = alpha u^t.
pub(crate) fn exact_at<M: Metric>(
    metric: &M,
    sol: &Inflow,
    t: f64,
    x: &[f64; 3],
) -> ([f64; 3], f64, f64, f64, f64) {
    let r = (x[0] * x[0] + x[1] * x[1] + x[2] * x[2]).sqrt();
    exact_with(metric, sol.at(r), t, x)
}

/// [`exact_at`] with the solution's state at |x| given (a shell's particles share one radius,
/// so they share one solve of the solution).
fn exact_with<M: Metric>(
    metric: &M,
    s: MichelState,
    t: f64,
    x: &[f64; 3],
) -> ([f64; 3], f64, f64, f64, f64) {
    let ut = time_component_with(metric, s, t, x);
    let r = (x[0] * x[0] + x[1] * x[1] + x[2] * x[2]).sqrt();
    let w_sp = [s.u_r * x[0] / r, s.u_r * x[1] / r, s.u_r * x[2] / r];
    let split = metric.split(&[t, x[0], x[1], x[2]]);
    let vel: [f64; 3] = core::array::from_fn(|i| (w_sp[i] / ut + split.beta_up[i]) / split.alpha);
    (vel, split.alpha * ut, s.n, s.p, s.u)
}

/// u^t of the exact flow at `x`, with the solution's state at |x|.
fn time_component<M: Metric>(metric: &M, sol: &Inflow, t: f64, x: &[f64; 3]) -> (f64, MichelState) {
    let r = (x[0] * x[0] + x[1] * x[1] + x[2] * x[2]).sqrt();
    let s = sol.at(r);
    (time_component_with(metric, s, t, x), s)
}

/// u^t of the exact flow at `x`, given the solution's state `s` at |x|.
fn time_component_with<M: Metric>(metric: &M, s: MichelState, t: f64, x: &[f64; 3]) -> f64 {
    let r = (x[0] * x[0] + x[1] * x[1] + x[2] * x[2]).sqrt();
    let g = metric.g_dn(&[t, x[0], x[1], x[2]]);
    let w_sp = [s.u_r * x[0] / r, s.u_r * x[1] / r, s.u_r * x[2] / r];
    let a = g[0][0];
    let b = 2.0 * (0..3).map(|i| g[0][i + 1] * w_sp[i]).sum::<f64>();
    let mut c = 1.0;
    for i in 0..3 {
        for j in 0..3 {
            c += g[i + 1][j + 1] * w_sp[i] * w_sp[j];
        }
    }
    let disc = (b * b - 4.0 * a * c).max(0.0).sqrt();
    [(-b + disc) / (2.0 * a), (-b - disc) / (2.0 * a)]
        .into_iter()
        .fold(f64::NEG_INFINITY, f64::max)
}

/// The coordinate speed dr/dt = u^r / u^t of the exact flow at radius r (on the +x axis; the
/// flow is radial).
fn radial_speed<M: Metric>(metric: &M, sol: &Inflow, r: f64) -> f64 {
    let (ut, s) = time_component(metric, sol, 0.0, &[r, 0.0, 0.0]);
    s.u_r / ut
}

/// Computing-frame density N(r) = sqrt(gamma) W n on the +x axis.
fn n_comp<M: Metric>(metric: &M, sol: &Inflow, r: f64) -> f64 {
    let x = [r, 0.0, 0.0];
    let (_, w, n, _, _) = exact_at(metric, sol, 0.0, &x);
    metric.split(&[0.0, r, 0.0, 0.0]).sqrt_gamma * w * n
}

/// Points of one shell: `count` points on a Fibonacci sphere of radius `r`, randomly rotated.
fn shell(r: f64, count: usize, rng: &mut rand_xoshiro::Xoshiro256PlusPlus) -> Vec<[f64; 3]> {
    // A uniformly random rotation from a random unit quaternion (Shoemake 1992).
    let (u1, u2, u3): (f64, f64, f64) = (rng.random(), rng.random(), rng.random());
    let tau = 2.0 * std::f64::consts::PI;
    let q = [
        (1.0 - u1).sqrt() * (tau * u2).sin(),
        (1.0 - u1).sqrt() * (tau * u2).cos(),
        u1.sqrt() * (tau * u3).sin(),
        u1.sqrt() * (tau * u3).cos(),
    ];
    let (x, y, z, w) = (q[0], q[1], q[2], q[3]);
    let rot = [
        [
            1.0 - 2.0 * (y * y + z * z),
            2.0 * (x * y - z * w),
            2.0 * (x * z + y * w),
        ],
        [
            2.0 * (x * y + z * w),
            1.0 - 2.0 * (x * x + z * z),
            2.0 * (y * z - x * w),
        ],
        [
            2.0 * (x * z - y * w),
            2.0 * (y * z + x * w),
            1.0 - 2.0 * (x * x + y * y),
        ],
    ];
    let golden = std::f64::consts::PI * (3.0 - 5f64.sqrt());
    (0..count)
        .map(|i| {
            let zc = 1.0 - (2.0 * i as f64 + 1.0) / count as f64;
            let rho = (1.0 - zc * zc).sqrt();
            let phi = golden * i as f64;
            let p = [rho * phi.cos(), rho * phi.sin(), zc];
            core::array::from_fn(|k| r * (rot[k][0] * p[0] + rot[k][1] * p[1] + rot[k][2] * p[2]))
        })
        .collect()
}

/// Which exact flow, with its parameters.
#[derive(Clone, Copy, Debug)]
pub(crate) enum FlowSpec {
    /// Michel: sonic radius and density there.
    Transonic { r_c: f64, n_c: f64 },
    /// Free fall: density at a reference radius.
    FreeFall { n_ref: f64, r_ref: f64 },
}

/// The parameters of a scene's radial inflow (`ParticlesSpec::Michel` and
/// `ParticlesSpec::GeodesicInflow`).
#[derive(Clone, Copy, Debug)]
pub(crate) struct MichelSpec {
    pub(crate) flow: FlowSpec,
    pub(crate) accretion_radius: f64,
    pub(crate) inner_boundary_radius: f64,
    pub(crate) outer_radius: f64,
    pub(crate) count: usize,
    pub(crate) spacing_ratio: f64,
    pub(crate) held_shells: Option<usize>,
}

impl MichelSpec {
    /// The inflow parameters of a scene, or None if its particles are not a radial inflow.
    pub(crate) fn of(scene: &grsph_io::Scene) -> Option<Self> {
        use grsph_io::scene::ParticlesSpec;
        let (flow, r_acc, r_inner, r_out, count, q, held) = match scene.particles {
            ParticlesSpec::Michel {
                sonic_radius,
                sonic_density,
                accretion_radius,
                inner_boundary_radius,
                outer_radius,
                count,
                spacing_ratio,
                held_shells,
            } => (
                FlowSpec::Transonic {
                    r_c: sonic_radius,
                    n_c: sonic_density,
                },
                accretion_radius,
                inner_boundary_radius,
                outer_radius,
                count,
                spacing_ratio,
                held_shells,
            ),
            ParticlesSpec::GeodesicInflow {
                density,
                reference_radius,
                accretion_radius,
                inner_boundary_radius,
                outer_radius,
                count,
                spacing_ratio,
                held_shells,
            } => (
                FlowSpec::FreeFall {
                    n_ref: density,
                    r_ref: reference_radius,
                },
                accretion_radius,
                inner_boundary_radius,
                outer_radius,
                count,
                spacing_ratio,
                held_shells,
            ),
            _ => return None,
        };
        Some(Self {
            flow,
            accretion_radius: r_acc,
            inner_boundary_radius: r_inner.unwrap_or(r_acc),
            outer_radius: r_out,
            count,
            spacing_ratio: q.unwrap_or(grsph_io::scene::MICHEL_SPACING_RATIO),
            held_shells: held,
        })
    }

    /// The exact flow, for the scene's EOS (an ideal gas for Michel, a polytrope for free
    /// fall; validated) and the hole's mass.
    pub(crate) fn inflow(
        &self,
        eos: &grsph_io::scene::EosSpec,
        mass: f64,
    ) -> Result<Inflow, RunError> {
        use grsph_io::scene::EosSpec;
        let err = |e: grsph_exact::InputError| RunError::Setup(format!("radial inflow: {e}"));
        match (self.flow, *eos) {
            (FlowSpec::Transonic { r_c, n_c }, EosSpec::IdealGas { gamma }) => Ok(Inflow::Michel(
                Michel::new(mass, gamma, r_c, n_c).map_err(err)?,
            )),
            (FlowSpec::FreeFall { n_ref, r_ref }, EosSpec::Polytrope { k, gamma }) => Ok(
                Inflow::FreeFall(FreeFall::new(mass, n_ref, r_ref, k, gamma).map_err(err)?),
            ),
            _ => unreachable!("validated: Michel needs an ideal gas, free fall a polytrope"),
        }
    }
}

/// Sub-steps of RK4 per shell interval when a shell is carried along dr/dt = v^r(r): the
/// position error, O((dt_s / 8)^4) relative, is far below the spacing.
const RK4_PER_SHELL: u32 = 8;

/// The Michel set-up and boundary state.
pub(crate) struct MichelInflow {
    sol: Inflow,
    r_acc: f64,
    r_inner: f64,
    /// Baryon number of an injected particle (after the start-up calibration).
    nu: f64,
    eta: f64,
    /// Initial viscosity parameter of injected particles.
    alpha0: f64,
    /// Particles per shell, N_s.
    per_shell: u64,
    /// Time between shells, dt_s = nu N_s / Mdot (with the uncalibrated nu: the start-up
    /// calibration corrects the kernel sum's bias, not the particles' spacing).
    dt_s: f64,
    /// How many of the newest shells are held on the exact solution.
    held_shells: u64,
    /// The number of the outermost shell at the start (launched at t0).
    top: u64,
    t0: f64,
    /// The number of the next shell to launch.
    next_shell: u64,
    /// r(j dt_s): the radius of a shell j shell intervals after its launch, j = 0, 1, ...
    track: Vec<f64>,
    /// The radius of the innermost pre-filled shell.
    filled_to: f64,
    seed: u64,
    budget: BoundaryBudget,
}

impl MichelInflow {
    /// Builds the solution, the shell spacing and the shells at the start (innermost first,
    /// ids in that order); returns the seeds and the typical spacing. `support` is the kernel's
    /// support radius in units of h.
    pub(crate) fn new<M: Metric>(
        metric: &M,
        sol: Inflow,
        spec: &MichelSpec,
        eta: f64,
        support: f64,
        alpha0: f64,
        seed: u64,
        t0: f64,
    ) -> Result<(Self, Vec<Seed>, f64), RunError> {
        let (r_acc, r_out) = (spec.accretion_radius, spec.outer_radius);
        // nu from the total baryon number between r_acc and r_out (Simpson, 2000 panels).
        let k: u32 = 2000;
        let hstep = (r_out - r_acc) / f64::from(k);
        let mut total = 0.0;
        for i in 0..=k {
            let r = r_acc + f64::from(i) * hstep;
            let wgt = if i == 0 || i == k {
                1.0
            } else if i % 2 == 1 {
                4.0
            } else {
                2.0
            };
            total += wgt * 4.0 * std::f64::consts::PI * r * r * n_comp(metric, &sol, r);
        }
        total *= hstep / 3.0;
        let nu = total / spec.count as f64;
        // N_s from the spacing ratio q at r_out: d_s^3 q = nu / N.
        let n_out = n_comp(metric, &sol, r_out);
        let d_s = (nu / (n_out * spec.spacing_ratio)).cbrt();
        let area = 4.0 * std::f64::consts::PI * r_out * r_out;
        let per_shell = ((area / (d_s * d_s)).round() as u64).max(1);
        let v_out = radial_speed(metric, &sol, r_out);
        if !(v_out < 0.0) {
            return Err(RunError::Setup(format!(
                "Michel accretion: the exact flow at particles.outer_radius = {r_out} is not \
                 inflowing (dr/dt = {v_out})"
            )));
        }
        let mdot = area * n_out * v_out.abs();
        let dt_s = nu * per_shell as f64 / mdot;
        // Radial spacing at r_out is |v| dt_s, i.e. q' d_s with q' close to q (N_s rounded).
        let d_mean = (nu / n_out).cbrt();
        let held_shells = match spec.held_shells {
            Some(k) => k as u64,
            None => {
                let reach = support * eta * d_mean;
                ((reach / (v_out.abs() * dt_s)).ceil() as u64).max(3)
            }
        };
        let mut inflow = Self {
            sol,
            r_acc,
            r_inner: spec.inner_boundary_radius,
            nu,
            eta,
            alpha0,
            per_shell,
            dt_s,
            held_shells,
            top: 0,
            t0,
            next_shell: 0,
            track: vec![r_out],
            filled_to: r_out,
            seed,
            budget: BoundaryBudget::default(),
        };
        // The trajectory of a shell from r_out, sampled every dt_s, until it is accreted.
        loop {
            let r = *inflow.track.last().unwrap_or(&r_out);
            if r <= r_acc {
                break;
            }
            let next = inflow.advance(metric, r, dt_s);
            if !(next < r) {
                return Err(RunError::Setup(format!(
                    "Michel accretion: a shell at r = {r} does not move in (next {next})"
                )));
            }
            inflow.track.push(next);
        }
        // Shells of ages j dt_s, j = 0 .. P-1, all outside r_acc; shell number k = top - j.
        let p = inflow.track.iter().filter(|&&r| r > r_acc).count() as u64;
        if p == 0 {
            return Err(RunError::Setup(
                "Michel accretion: no shell fits between the radii".into(),
            ));
        }
        inflow.top = p - 1;
        inflow.next_shell = p;
        // The pre-fill reaches inwards as far as the shells can start on the exact flow:
        // outside the static limit (g_tt < 0), so not inside the horizon (particles may not
        // start there; they cross it during the run), and not inside a spinning hole's
        // ergoregion, where the radial state (no rotation) of the Schwarzschild solution has
        // no physical counterpart; and with a finite exact state. The shells inside start
        // unborn; the flow fills the region within a few M.
        let physical = |k: u64| {
            let r = inflow.track[(inflow.top - k) as usize];
            inflow.shell_points(k, r).into_iter().all(|x| {
                let (v, w, _, _, _) = exact_at(metric, &inflow.sol, t0, &x);
                w.is_finite()
                    && w >= 1.0
                    && v.iter().all(|c| c.is_finite())
                    && !metric.is_inside_horizon(&x, 1.0)
                    && metric.g_dn(&[t0, x[0], x[1], x[2]])[0][0] < 0.0
            })
        };
        let mut first = p;
        while first > 0 && physical(first - 1) {
            first -= 1;
        }
        if first == p {
            return Err(RunError::Setup(format!(
                "Michel accretion: the exact radial flow has no physical state outside the \
                 horizon at particles.outer_radius = {r_out}"
            )));
        }
        inflow.filled_to = inflow.track[(inflow.top - first) as usize];
        // The innermost shell that starts is shell 0 (a particle's id gives its shell).
        inflow.top -= first;
        inflow.next_shell -= first;
        let mut seeds = Vec::with_capacity((inflow.next_shell * per_shell) as usize);
        for k in 0..inflow.next_shell {
            let r = inflow.track[(inflow.top - k) as usize];
            for x in inflow.shell_points(k, r) {
                let (v, _, n, p_ex, _) = exact_at(metric, &inflow.sol, t0, &x);
                seeds.push(Seed {
                    x,
                    lattice: x,
                    nu,
                    state: FluidState { n, p: p_ex, v },
                    held: false,
                });
            }
        }
        let spacing = inflow.spacing(metric, 0.5 * (r_acc + r_out));
        Ok((inflow, seeds, spacing))
    }

    /// Continues a run from a checkpoint: the next shell follows the newest one among `ids`,
    /// and the running account is the checkpoint's.
    pub(crate) fn resume(&mut self, ids: &[u64], nu: f64, budget: Option<BoundaryBudget>) {
        self.nu = nu;
        if let Some(newest) = ids.iter().max() {
            self.next_shell = newest / self.per_shell + 1;
        }
        self.budget = budget.unwrap_or_default();
    }

    /// Sets the baryon number of injected particles (after the start-up calibration scaled
    /// all of them by a common factor).
    pub(crate) fn set_nu(&mut self, nu: f64) {
        self.nu = nu;
    }

    /// The running account of what the boundaries exchanged.
    pub(crate) fn budget(&self) -> BoundaryBudget {
        self.budget
    }

    /// Particles per shell, time between shells and held shells (for the run's report).
    pub(crate) fn layout(&self) -> (u64, f64, u64) {
        (self.per_shell, self.dt_s, self.held_shells)
    }

    /// The radius of the innermost shell at the start: the accretion radius's neighbourhood
    /// unless the horizon or an unphysical exact state stopped the pre-fill further out.
    pub(crate) fn filled_to(&self) -> f64 {
        self.filled_to
    }

    /// Whether shells that would lie outside the accretion radius were left out at the start.
    pub(crate) fn prefill_stopped(&self) -> bool {
        self.track
            .iter()
            .any(|&r| r > self.r_acc && r < self.filled_to)
    }

    /// For cold free fall, the largest c_s^2 / (u^r)^2 between the accretion and outer radii
    /// (a power law of r, so at one end): how far the neglected pressure matters.
    pub(crate) fn pressure_ratio(&self, r_out: f64) -> Option<f64> {
        match &self.sol {
            Inflow::FreeFall(f) => Some(f.pressure_ratio(self.r_acc).max(f.pressure_ratio(r_out))),
            Inflow::Michel(_) => None,
        }
    }

    /// The boundary particles: the held shells and the inner layer (as `apply` sets them).
    pub(crate) fn held_mask(&self, st: &State, ids: &[u64]) -> Vec<bool> {
        let oldest_held = self.next_shell.saturating_sub(self.held_shells);
        (0..st.len())
            .map(|a| {
                let r2 = (0..3).map(|k| st.x[k][a] * st.x[k][a]).sum::<f64>();
                ids[a] / self.per_shell >= oldest_held || r2 < self.r_inner * self.r_inner
            })
            .collect()
    }

    /// A smoothing-length guess for a particle at `x`: eta times the local spacing.
    pub(crate) fn h_guess<M: Metric>(&self, metric: &M, x: &[f64; 3]) -> f64 {
        let r = (x[0] * x[0] + x[1] * x[1] + x[2] * x[2]).sqrt();
        self.eta * self.spacing(metric, r)
    }

    fn spacing<M: Metric>(&self, metric: &M, r: f64) -> f64 {
        (self.nu / n_comp(metric, &self.sol, r)).cbrt()
    }

    /// Carries a shell from radius `r` along dr/dt = v^r(r) for a time `tau` (RK4).
    fn advance<M: Metric>(&self, metric: &M, r: f64, tau: f64) -> f64 {
        if tau <= 0.0 {
            return r;
        }
        let steps = ((tau / self.dt_s * f64::from(RK4_PER_SHELL)).ceil() as u32).max(1);
        let h = tau / f64::from(steps);
        let f = |r: f64| radial_speed(metric, &self.sol, r);
        let mut r = r;
        for _ in 0..steps {
            let k1 = f(r);
            let k2 = f(r + 0.5 * h * k1);
            let k3 = f(r + 0.5 * h * k2);
            let k4 = f(r + h * k3);
            r += h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
        }
        r
    }

    /// The radius of shell `k` at time `t` on the exact flow.
    fn shell_radius<M: Metric>(&self, metric: &M, k: u64, t: f64) -> f64 {
        let launch = self.t0 + (k as f64 - self.top as f64) * self.dt_s;
        let age = (t - launch).max(0.0);
        let j = ((age / self.dt_s).floor() as usize).min(self.track.len() - 1);
        self.advance(metric, self.track[j], age - j as f64 * self.dt_s)
    }

    /// The points of shell `k` at radius `r`: a Fibonacci sphere turned by the shell's own
    /// rotation (seeded by the scene's seed and `k`, so it does not depend on the history).
    fn shell_points(&self, k: u64, r: f64) -> Vec<[f64; 3]> {
        let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(
            self.seed ^ k.wrapping_add(1).wrapping_mul(0x9E37_79B9_7F4A_7C15),
        );
        shell(r, self.per_shell as usize, &mut rng)
    }

    /// Between steps: removes (and records) accreted particles, injects the shells launched
    /// since the last call at their exact positions, and sets the held shells (positions, S_i
    /// and e) and the inner layer (S_i and e) to the exact solution. Returns whether the
    /// particle set changed.
    pub(crate) fn apply<M: Metric, K: Kernel, E: Eos, Dm: DissipationModel, const D: usize>(
        &mut self,
        sys: &mut Sph<M, K, E, Dm, D>,
        t: f64,
        st: &mut State,
        ids: &mut Vec<u64>,
        nu: &mut Vec<f64>,
    ) -> Result<bool, RunError> {
        let n = st.len();
        let pos = |st: &State, a: usize| [st.x[0][a], st.x[1][a], st.x[2][a]];
        let mom = |st: &State, a: usize| [st.s_dn[0][a], st.s_dn[1][a], st.s_dn[2][a]];
        let radius = |x: [f64; 3]| (x[0] * x[0] + x[1] * x[1] + x[2] * x[2]).sqrt();
        let keep: Vec<bool> = (0..n).map(|a| radius(pos(st, a)) >= self.r_acc).collect();
        for a in (0..n).filter(|&a| !keep[a]) {
            self.budget
                .accreted
                .add(nu[a], st.e[a], pos(st, a), mom(st, a));
        }
        // The shells launched up to t, each at its exact position.
        let mut add = State::zeros(0);
        let mut add_h = Vec::new();
        let mut add_ids = Vec::new();
        while self.t0 + (self.next_shell as f64 - self.top as f64) * self.dt_s <= t {
            let k = self.next_shell;
            let r = self.shell_radius(&sys.metric, k, t);
            let pts = self.shell_points(k, r);
            let base = add.len();
            add.resize(base + pts.len());
            for (j, x) in pts.iter().enumerate() {
                let (v, w, n_ex, _, u) = exact_at(&sys.metric, &self.sol, t, x);
                let split = sys.metric.split(&[t, x[0], x[1], x[2]]);
                let c = prim2con_w(&sys.eos, &split, v, w, n_ex, u);
                for i in 0..3 {
                    add.x[i][base + j] = x[i];
                    add.s_dn[i][base + j] = c.s_dn[i];
                }
                add.e[base + j] = c.e;
                add.alpha_av[base + j] = self.alpha0;
                add_h.push(self.h_guess(&sys.metric, x));
                add_ids.push(k * self.per_shell + j as u64);
                self.budget.injected.add(self.nu, c.e, *x, c.s_dn);
            }
            self.next_shell += 1;
        }
        let changed = !(keep.iter().all(|&k| k) && add.is_empty());
        if changed {
            let add_nu = vec![self.nu; add.len()];
            sys.edit_particles(st, &keep, &add, &add_nu, &add_h)
                .map_err(|e| RunError::Setup(e.to_string()))?;
            keep_rows(&keep, ids, nu);
            ids.extend_from_slice(&add_ids);
            nu.extend_from_slice(&add_nu);
        }
        // The held shells and the inner layer on the exact solution (S_i and e per baryon; for
        // an ideal gas they depend on u and V only, not on n), the change recorded.
        let oldest_held = self.next_shell.saturating_sub(self.held_shells);
        // A held shell's particles all lie at the shell's radius r, so they share the
        // solution's state there (one solve of `Inflow::at` a shell: it was most of a Michel
        // run's time in this pass); an inner-layer particle takes the state at its own |x|.
        let mut shells = std::collections::BTreeMap::new();
        let mut targets: Vec<(usize, [f64; 3], Option<MichelState>)> = Vec::new();
        for a in 0..st.len() {
            let k = ids[a] / self.per_shell;
            let x_old = pos(st, a);
            let r_old = radius(x_old);
            let (x, state) = if k >= oldest_held {
                let (r, state) = *shells.entry(k).or_insert_with(|| {
                    let r = self.shell_radius(&sys.metric, k, t);
                    (r, self.sol.at(r))
                });
                (x_old.map(|c| c * r / r_old), Some(state))
            } else if r_old < self.r_inner {
                (x_old, None)
            } else {
                continue;
            };
            targets.push((a, x, state));
        }
        // The exact states, each particle's alone, in parallel (they were a fifth of a Michel
        // run's time on one core); the account below is summed in particle order, so the
        // result does not depend on the threads.
        let exact: Vec<_> = {
            let (metric, sol, eos) = (&sys.metric, &self.sol, &sys.eos);
            targets
                .par_iter()
                .map(|&(_, x, state)| {
                    let (v, w, n_ex, _, u) = match state {
                        Some(s) => exact_with(metric, s, t, &x),
                        None => exact_at(metric, sol, t, &x),
                    };
                    let split = metric.split(&[t, x[0], x[1], x[2]]);
                    prim2con_w(eos, &split, v, w, n_ex, u)
                })
                .collect()
        };
        for (&(a, x, _), c) in targets.iter().zip(&exact) {
            let x_old = pos(st, a);
            let mut before = Ledger::default();
            before.add(nu[a], st.e[a], x_old, mom(st, a));
            let mut after = Ledger::default();
            after.add(nu[a], c.e, x, c.s_dn);
            self.budget.held.energy += after.energy - before.energy;
            self.budget.held.angular_momentum_z +=
                after.angular_momentum_z - before.angular_momentum_z;
            for i in 0..3 {
                st.x[i][a] = x[i];
                st.s_dn[i][a] = c.s_dn[i];
            }
            st.e[a] = c.e;
        }
        Ok(changed)
    }
}

/// Keeps the ids and baryon numbers of the particles `keep` marks, in order (as
/// `Sph::edit_particles` keeps the particles themselves).
pub(crate) fn keep_rows(keep: &[bool], ids: &mut Vec<u64>, nu: &mut Vec<f64>) {
    let mut w = 0;
    for (a, &k) in keep.iter().enumerate() {
        if k {
            ids[w] = ids[a];
            nu[w] = nu[a];
            w += 1;
        }
    }
    ids.truncate(w);
    nu.truncate(w);
}

/// The exact solution of a radial-inflow scene: Michel's (1972) transonic flow, or cold free
/// fall, onto a Schwarzschild hole in Kerr-Schild coordinates (spin 0: on a spinning hole the
/// held shells carry the Schwarzschild flow but the interior has no closed form). It is steady;
/// it holds between the inner boundary (the accretion radius, or `inner_boundary_radius`: an
/// open bound) and the outer radius.
pub(crate) fn exact(scene: &grsph_io::Scene) -> Result<crate::setup::Exact, String> {
    use crate::setup::{Exact, ExactState, Region};
    use grsph_io::scene::SpacetimeSpec;
    let Some(spec) = MichelSpec::of(scene) else {
        return Err("the scene is not a radial inflow".into());
    };
    let SpacetimeSpec::KerrSchild { mass, spin } = scene.spacetime else {
        return Err("radial inflow runs on Kerr-Schild spacetime only".into());
    };
    if spin != 0.0 {
        return Err(format!(
            "on a spinning hole (spin = {spin}) radial inflow has no closed-form solution: \
             check the steady state instead (Mdot(r), as `cargo xtask validate` does)"
        ));
    }
    let sol = spec.inflow(&scene.eos, mass).map_err(|e| e.to_string())?;
    let metric = grsph_metric::KerrSchild::new(mass, 0.0).map_err(|e| e.to_string())?;
    let name = match sol {
        Inflow::Michel(_) => "Michel's (1972) transonic accretion onto a Schwarzschild hole",
        Inflow::FreeFall(_) => {
            "cold radial free fall from rest at infinity onto a Schwarzschild hole"
        }
    };
    // The coordinate velocity v^i = w^i / u^t with w^i = u^r x^i / r (as in `exact_at`).
    let sample = move |t: f64, x: &[f64; 3]| {
        let (ut, s) = time_component(&metric, &sol, t, x);
        let r = (x[0] * x[0] + x[1] * x[1] + x[2] * x[2]).sqrt();
        ExactState {
            n: s.n,
            v: core::array::from_fn(|i| s.u_r * x[i] / (r * ut)),
            p: s.p,
        }
    };
    let (r_in, r_out) = (spec.inner_boundary_radius, spec.outer_radius);
    // The inner bound is open (particles inside the accretion radius are removed); beyond the
    // outer one the held shells carry the kernel sums on.
    let region = move |_t: f64| {
        Ok(Region::Shell {
            r: [r_in, r_out],
            open: [true, false],
        })
    };
    Ok(Exact::new(name.into(), sample, region))
}
