//! The right-hand side of the semi-discrete equations: density with grad-h (eqs. 14, 15, 18),
//! con2prim, and the momentum and energy equations (30), (39) with artificial dissipation.

use crate::SphError;
use crate::con2prim::{Conserved, con2prim};
use crate::eos::Eos;
use crate::params::{DissipationModel, SphParams};
use crate::state::{Derived, State};
use grsph_kernel::Kernel;
use grsph_metric::Metric;
use grsph_neighbors::{BoxDomain, NeighborList};
use rayon::prelude::*;
use std::marker::PhantomData;

/// The metric's data at one particle ([`Sph::metric_at`]).
#[derive(Clone, Copy, Debug)]
pub(super) struct AtParticle {
    lapse: f64,
    shift: [f64; 3],
    gamma_up: Sym3,
    vel_up: [f64; 3],
    sqrt_g: f64,
}

mod block;
mod density;
mod entropy;
mod forces;
mod lanes;
mod layout;
mod primitives;

use density::*;
use primitives::*;

pub use block::BlockSystem;
pub use lanes::{LANES, PairLoop};
pub use layout::permute;
pub(crate) use primitives::evaluate_at;
pub use primitives::{Sym3, char_speeds};

/// A fluid of SPH particles on a fixed background spacetime: metric `M`, kernel `K`, equation of
/// state `E`, dissipation terms `Dm` and dimension `D` are compile-time choices; parameters
/// (mass, spin, Gamma, eta, ...) are fields.
#[derive(Clone, Debug)]
pub struct Sph<M, K, E, Dm, const D: usize> {
    /// The background spacetime.
    pub metric: M,
    /// The smoothing kernel.
    pub kernel: K,
    /// The equation of state.
    pub eos: E,
    /// Discretisation and dissipation parameters.
    pub params: SphParams,
    /// The simulation box.
    pub domain: BoxDomain<D>,
    /// Baryon number nu of each particle (constant).
    pub nu: Vec<f64>,
    /// Quantities derived in the last right-hand-side evaluation.
    pub derived: Derived,
    /// Candidate neighbour lists (CSR, rows sorted): for each a, a superset of the b with
    /// |r_ab| < max(R h_a, R h_b), reused across evaluations (see [`Sph::density`]).
    pub neighbors: NeighborList,
    /// Held (boundary) particles: empty, or one flag per particle (see [`Sph::set_held`]).
    held: Vec<bool>,
    pub(crate) points: Vec<[f64; D]>,
    cache: CandidateCache<D>,
    h_work: Work<HSolution>,
    prim_work: Work<Result<PrimOut, SphError>>,
    /// Scratch of [`Sph::drift_rates_where`]: the masked particles, and their velocities or
    /// failures.
    drift_rows: Vec<u32>,
    drift_res: Work<Result<[f64; 3], SphError>>,
    /// Scratch rates for the primitives pass that ends a leapfrog step.
    finish_work: State,
    /// The time of the last density pass of [`Sph::rhs`]: `derived.n_comp` and
    /// `derived.dn_dt` belong to it ([`Sph::drift_rates`] extrapolates from it).
    pub density_time: f64,
    /// With individual time steps ([`Sph::rhs_active`]): the time of each particle's last
    /// density pass (empty after a full [`Sph::rhs`], when `density_time` is every particle's).
    density_times: Vec<f64>,
    /// The particles whose rates the evaluation in progress computes (empty: all).
    active: Vec<bool>,
    /// The particles the evaluation in progress reads: the active ones and every inactive one
    /// within an active one's support (empty: all; see `Sph::mark_touched`).
    touched: Vec<bool>,
    /// The touched inactive particles' own h and N, put back after the evaluation (it reads
    /// them carried to its time).
    carried: Vec<(u32, f64, f64)>,
    /// With individual time steps, during an evaluation: the h each inactive particle's list
    /// must cover (the larger of its own and the one it is carried to; see
    /// `Sph::covered_h`). Empty otherwise.
    list_h: Vec<f64>,
    /// Whether a rebuild may search only the rows whose lists no longer hold
    /// ([`Sph::set_partial_rebuilds`]).
    partial_rebuilds: bool,
    /// The rates d ln N / dt of the last [`Sph::rhs`] and its time, from which the next one
    /// predicts its smoothing-length guesses (see [`Sph::predicted_h`]).
    h_rates: HRates,
    /// The pair loop's packed neighbour records (`system/lanes.rs`).
    pack: Work<f64>,
    pack_xh: Work<[f64; 4]>,
    order: Work<(u64, u32)>,
    perm: Work<u32>,
    permute_tmp: Work<f64>,
    /// Newtonian self-gravity of the fluid (`Sph::set_self_gravity`), off when `None`.
    pub(crate) gravity: Option<Box<crate::self_gravity::SelfGravity>>,
    /// The Courant condition's signal speed relative to the particles (`set_relative_courant`).
    pub(crate) relative_courant: bool,
    _dissipation: PhantomData<Dm>,
}

/// Contribution of neighbour b to particle a in the pair loop: with e_ab = (x_a - x_b)/r_ab,
/// dS_a += nu_b x e_ab, de_a += nu_b y, dN_a/dt += nu_b dn (the b side follows by antisymmetry:
/// x_ba = x_ab, y_ba = -y_ab).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PairTerms {
    /// Unit separation vector e_ab.
    pub e_ab: [f64; 3],
    /// Scalar momentum exchange (symmetric in a, b).
    pub x: f64,
    /// Energy exchange (antisymmetric in a, b).
    pub y: f64,
    /// This pair's term of eq. (19) for a, divided by nu_b.
    pub dn_a: f64,
    /// This pair's term of eq. (19) for b, divided by nu_a.
    pub dn_b: f64,
}

impl<M: Metric, K: Kernel, E: Eos, Dm: DissipationModel, const D: usize> Sph<M, K, E, Dm, D> {
    /// A new system. `h_guess` starts the first h-N iteration (any positive value near the
    /// answer, e.g. eta times the particle spacing).
    pub fn new(
        metric: M,
        kernel: K,
        eos: E,
        params: SphParams,
        domain: BoxDomain<D>,
        nu: Vec<f64>,
        h_guess: f64,
    ) -> Result<Self, SphError> {
        const { assert!(D >= 1 && D <= 3, "D must be 1, 2 or 3") };
        let self_only = kernel.sigma::<D>() * kernel.shape::<D>(0.0).0;
        if !(params.eta.is_finite() && params.eta.powi(D as i32) > self_only) {
            return Err(SphError::Param {
                name: "eta",
                value: params.eta,
                requirement: "eta^D must exceed the kernel's self-contribution sigma_D f(0)",
            });
        }
        if !(h_guess.is_finite() && h_guess > 0.0) {
            return Err(SphError::Param {
                name: "h_guess",
                value: h_guess,
                requirement: "must be finite and > 0",
            });
        }
        for (a, &v) in nu.iter().enumerate() {
            if !(v.is_finite() && v > 0.0) {
                return Err(SphError::BadParticle {
                    particle: a,
                    field: "nu",
                    value: v,
                });
            }
        }
        let n = nu.len();
        let mut derived = Derived::default();
        derived.resize(n, !M::IS_FLAT, params.thermal == crate::Thermal::Entropy);
        derived.h.fill(h_guess);
        Ok(Self {
            metric,
            kernel,
            eos,
            params,
            domain,
            nu,
            derived,
            neighbors: NeighborList::default(),
            held: Vec::new(),
            points: Vec::new(),
            cache: CandidateCache::default(),
            h_work: Work::default(),
            prim_work: Work::default(),
            drift_rows: Vec::new(),
            drift_res: Work::default(),
            finish_work: State::default(),
            density_time: 0.0,
            density_times: Vec::new(),
            active: Vec::new(),
            touched: Vec::new(),
            carried: Vec::new(),
            list_h: Vec::new(),
            partial_rebuilds: true,
            h_rates: HRates::default(),
            pack: Work::default(),
            pack_xh: Work::default(),
            order: Work::default(),
            perm: Work::default(),
            permute_tmp: Work::default(),
            gravity: None,
            relative_courant: false,
            _dissipation: PhantomData,
        })
    }

    /// Number of particles.
    pub fn len(&self) -> usize {
        self.nu.len()
    }

    /// True if there are no particles.
    pub fn is_empty(&self) -> bool {
        self.nu.is_empty()
    }

    /// Marks boundary particles: a held particle keeps its evolved state (S_i, e and the
    /// viscosity parameter have zero rates) and moves with its own velocity, while it takes
    /// part in every density sum and exerts pressure, viscous and conductive forces on its
    /// neighbours (which are not returned to it, so the fluid's totals change by the
    /// boundary's forces). An empty mask holds nothing. `held` has one entry per particle or
    /// none; the mask follows the particles through [`Sph::reorder_morton`] and
    /// [`Sph::edit_particles`] (added particles are not held).
    pub fn set_held(&mut self, held: Vec<bool>) -> Result<(), SphError> {
        if !(held.is_empty() || held.len() == self.len()) {
            return Err(SphError::Param {
                name: "held",
                value: held.len() as f64,
                requirement: "the held mask needs one entry per particle (or none)",
            });
        }
        self.held = if held.iter().any(|&h| h) {
            held
        } else {
            Vec::new()
        };
        Ok(())
    }

    /// [`Derived::resize`] to `n` particles, with the arrays this system's metric and thermal
    /// form read.
    pub(super) fn resize_derived(&mut self, n: usize) {
        let entropy = self.params.thermal == crate::Thermal::Entropy;
        self.derived.resize(n, !M::IS_FLAT, entropy);
    }

    /// The metric's 3+1 data at particle `a`, and its Eulerian velocity: as con2prim stored them
    /// on a curved metric; on a flat one (constant components, whose per-particle arrays stay
    /// empty) the metric's own split, the same at every event, with V^i = (v^i + beta^i) / alpha
    /// from v^i = alpha V^i - beta^i (Rosswog 2010 eq. 3 with the 3+1 split, docs/equations.md;
    /// V = v exactly in Minkowski's Cartesian coordinates).
    #[inline(always)]
    pub(super) fn metric_at(&self, a: usize) -> AtParticle {
        let d = &self.derived;
        if M::IS_FLAT {
            let ev = [0.0; 4];
            let s = self.metric.split(&ev);
            AtParticle {
                lapse: s.alpha,
                shift: s.beta_up,
                gamma_up: Sym3::from_matrix(&s.gamma_up),
                vel_up: core::array::from_fn(|k| (d.v_up[k][a] + s.beta_up[k]) / s.alpha),
                sqrt_g: self.metric.sqrt_minus_g(&ev),
            }
        } else {
            AtParticle {
                lapse: d.lapse[a],
                shift: [d.shift[0][a], d.shift[1][a], d.shift[2][a]],
                gamma_up: Sym3(core::array::from_fn(|k| d.gamma_up[k][a])),
                vel_up: [d.vel_up[0][a], d.vel_up[1][a], d.vel_up[2][a]],
                sqrt_g: d.sqrt_g[a],
            }
        }
    }

    /// True unless an evaluation of some particles is in progress that does not read `a`.
    #[inline]
    pub(crate) fn is_touched(&self, a: usize) -> bool {
        self.touched.get(a).copied().unwrap_or(true)
    }

    /// The held-particle mask: empty if no particle is held, else one flag per particle.
    pub fn held(&self) -> &[bool] {
        &self.held
    }

    /// True if particle `a` is held (a boundary particle).
    #[inline]
    pub fn is_held(&self, a: usize) -> bool {
        self.held.get(a).copied().unwrap_or(false)
    }

    /// Maps positions back into the box along periodic axes.
    pub fn wrap_positions(&self, state: &mut State) {
        for a in 0..state.len() {
            let mut p: [f64; D] = core::array::from_fn(|k| state.x[k][a]);
            self.domain.wrap(&mut p);
            for k in 0..D {
                state.x[k][a] = p[k];
            }
        }
    }

    /// The full right-hand side at time `t`: fills `out` with dx^i/dt, dS_i/dt, de/dt,
    /// d alpha/dt and (with `Thermal::Entropy`) dA/dt, and `self.derived` with everything derived on the way.
    ///
    /// The passes must run in this order, each reading what the one before wrote:
    /// 1. [`Sph::density`] (`system/density.rs`): h and N, Omega, the candidate lists;
    /// 2. [`Sph::primitives`] (`system/primitives.rs`): con2prim, speeds, and the gravity
    ///    sources, which it *writes* into `out` (overwriting it);
    /// 3. the slopes of the reconstructed dissipation, when that is on (`reconstruct.rs`), and
    ///    the matrices of the matrix-corrected gradients, when those are on (`corrected.rs`);
    /// 4. [`Sph::pair_forces`] (`system/forces.rs`), which *adds* the pair terms to `out`,
    ///    and the self-gravity force when it is on (`self_gravity.rs`), which adds its own;
    /// 5. [`Sph::finish_rates`]: dx/dt, the viscosity switch's d alpha/dt, and the entropy's
    ///    dA/dt (from what the passes before left in `out`).
    ///
    /// A caller composing the passes itself must keep the order: run in another, they give
    /// wrong rates without an error (the pair loop panics only for a missing slope pass).
    ///
    /// The h-N iteration starts from the smoothing lengths predicted from the last call
    /// ([`Sph::predict_h`]); results depend on that guess only within `h_tol`.
    pub fn rhs(&mut self, t: f64, state: &State, out: &mut State) -> Result<(), SphError> {
        if self.params.thermal == crate::Thermal::Entropy {
            self.check_entropy_form()?;
        }
        self.predict_h(t);
        self.density(state)?;
        self.density_time = t;
        self.density_times.clear();
        self.primitives(t, state, out)?;
        if self.reconstructing() {
            self.gradients(state);
        }
        self.force_matrices();
        self.pair_forces(state, out);
        self.self_gravity_forces(state, out)?;
        self.finish_rates(state, out);
        self.record_h_rates(t);
        Ok(())
    }

    /// The smoothing lengths the next [`Sph::rhs`], at time `t`, will start its h-N iteration
    /// from: `derived.h` carried to `t` along the last evaluation's density rate,
    /// h exp(-(t - t_N) (dN/dt) / (D N)) (eq. 15, h proportional to N^(-1/D), at a constant
    /// d ln N / dt, with dN/dt the pair loop's eq. 19; the exponent bounded by 0.2 either
    /// way). Without a last evaluation (a new system, a
    /// restart, guesses set by hand after [`Sph::forget_h_rates`]) they are `derived.h`
    /// itself. A checkpoint stores these, so that a restart starts from the same guesses.
    pub fn predicted_h(&self, t: f64) -> Vec<f64> {
        let mut h = self.derived.h.clone();
        self.h_rates.apply::<D>(t, &mut h);
        h
    }

    /// Replaces `derived.h` by [`Sph::predicted_h`] for `t` and forgets the rates, so that a
    /// second call (or the [`Sph::rhs`] that follows) changes nothing.
    pub fn predict_h(&mut self, t: f64) {
        let rates = std::mem::take(&mut self.h_rates);
        rates.apply::<D>(t, &mut self.derived.h);
        self.h_rates = HRates {
            rate: rates.rate,
            time: None,
        };
    }

    /// Forgets the last evaluation's density rates: the next [`Sph::rhs`] starts from
    /// `derived.h` as it stands. For callers that set the guesses themselves (restarts).
    pub fn forget_h_rates(&mut self) {
        self.h_rates.time = None;
    }

    fn record_h_rates(&mut self, t: f64) {
        let d = &self.derived;
        let r = &mut self.h_rates;
        r.rate.clear();
        r.rate
            .extend(d.dn_dt.iter().zip(&d.n_comp).map(|(&dn, &nc)| dn / nc));
        r.time = (r.rate.len() == self.nu.len()).then_some(t);
    }

    /// The time step allowed by `control` after a right-hand-side evaluation that produced
    /// `rates`: Courant with each particle's largest characteristic speed, and the acceleration
    /// criterion with |dv/dt| estimated as |dS/dt| / (h Theta) (S_i = h Theta g_{i mu} v^mu,
    /// eq. 26, differentiated at fixed h Theta and metric; Euclidean norm of the coordinate
    /// components).
    pub fn timestep(&self, rates: &State, control: &grsph_integrate::TimestepControl) -> f64 {
        let d = &self.derived;
        if self.relative_courant {
            let speed: Vec<f64> = (0..self.len())
                .into_par_iter()
                .map(|a| self.courant_signal_speed(a))
                .collect();
            return control.dt_by(self.len(), |a| {
                let s2: f64 = (0..3).map(|k| rates.s_dn[k][a] * rates.s_dn[k][a]).sum();
                (d.h[a], speed[a], s2.sqrt() / (d.enthalpy[a] * d.theta[a]))
            });
        }
        control.dt_by(self.len(), |a| {
            let s2: f64 = (0..3).map(|k| rates.s_dn[k][a] * rates.s_dn[k][a]).sum();
            (
                d.h[a],
                d.v_char[a],
                s2.sqrt() / (d.enthalpy[a] * d.theta[a]),
            )
        })
    }

    /// Chooses the signal speed of the Courant condition: each particle's largest
    /// characteristic coordinate speed |lambda_+-| (false, the default), or the relative one
    /// (true): max over b in {a} and a's neighbours of (max_k |lambda_+-,b - v_b^k| +
    /// |v_a - v_b|), the speed at which a signal from b can close on a (the characteristic
    /// speeds relative to the emitting particle, plus the particles' own relative speed). It
    /// does not shrink the step for matter in bulk motion (a star on its orbit moves at 0.1 c
    /// with a sound speed of 1e-3 c); at rest the two agree to round-off.
    pub fn set_relative_courant(&mut self, on: bool) {
        self.relative_courant = on;
    }

    /// The relative Courant condition's signal speed of particle a (see
    /// [`Sph::set_relative_courant`]), after an evaluation.
    pub fn courant_signal_speed(&self, a: usize) -> f64 {
        let d = &self.derived;
        let va = [d.v_up[0][a], d.v_up[1][a], d.v_up[2][a]];
        let mut s = d.v_rel[a];
        self.for_each_neighbour(a, &mut |b| {
            let dv2: f64 = (0..3).map(|k| (va[k] - d.v_up[k][b]).powi(2)).sum();
            s = s.max(d.v_rel[b] + dv2.sqrt());
        });
        s
    }
}

impl<M: Metric, K: Kernel, E: Eos, Dm: DissipationModel, const D: usize> grsph_integrate::Rhs<State>
    for Sph<M, K, E, Dm, D>
{
    type Error = SphError;
    fn eval(&mut self, t: f64, y: &State, dydt: &mut State) -> Result<(), SphError> {
        self.rhs(t, y, dydt)
    }
}

/// The fluid as the one-evaluation leapfrog (`grsph_integrate::leapfrog_kdk`) needs it: the
/// velocities alone from [`Sph::drift_rates`] (iterated in the drift only on a curved or
/// time-dependent metric), periodic wrapping after the drift, and at the step's end the
/// primitives pass on the final momenta, so that `derived` (what snapshots, the time step and
/// the diagnostics read) belongs to the state and not to the predicted momenta the rates
/// were evaluated at.
impl<M: Metric, K: Kernel, E: Eos, Dm: DissipationModel, const D: usize>
    grsph_integrate::DriftRhs<State> for Sph<M, K, E, Dm, D>
{
    fn drift_rates(&mut self, t: f64, y: &State, dydt: &mut State) -> Result<(), SphError> {
        Sph::drift_rates(self, t, y, dydt)
    }
    fn velocity_depends_on_position(&self) -> bool {
        !M::IS_FLAT
    }
    fn after_drift(&mut self, y: &mut State) {
        self.wrap_positions(y);
    }
    fn finish_step(&mut self, t: f64, y: &State) -> Result<(), SphError> {
        let mut scratch = std::mem::take(&mut self.finish_work);
        let r = self.primitives(t, y, &mut scratch);
        self.finish_work = scratch;
        r
    }
}

/// The largest change of ln h a prediction makes (a guess's bound, not a result's).
const MAX_LN_GUESS_STEP: f64 = 0.2;

/// The density rates of the last evaluation, for the next one's smoothing-length guesses.
#[derive(Clone, Debug, Default)]
struct HRates {
    /// d ln N / dt per particle (zero for held particles).
    rate: Vec<f64>,
    /// The time they belong to; None once used or forgotten.
    time: Option<f64>,
}

impl HRates {
    /// h -> h exp(-(t - t_N) d ln N / dt / D) for every particle, if the rates are current and
    /// belong to these particles.
    fn apply<const D: usize>(&self, t: f64, h: &mut [f64]) {
        let Some(t_n) = self.time else { return };
        // At t = t_N the factor is exactly 1.
        if self.rate.len() != h.len() {
            return;
        }
        let c = -(t - t_n) / D as f64;
        for (h, &r) in h.iter_mut().zip(&self.rate) {
            predict_one(h, c, r);
        }
    }
}

/// One smoothing-length guess carried along its density rate r = d ln N / dt:
/// h exp(c r) with c = -(t - t_N) / D.
#[inline]
fn predict_one(h: &mut f64, c: f64, r: f64) {
    // A guess far from the last h would start the iteration far from its root (and one far
    // above would ask for lists of a needless reach): the guess moves by at most a factor
    // exp(0.2) = 1.22 either way, several times what one step changes.
    let g = *h * (c * r).clamp(-MAX_LN_GUESS_STEP, MAX_LN_GUESS_STEP).exp();
    // A guess only: one that is not a positive number is not used.
    if g.is_finite() && g > 0.0 {
        *h = g;
    }
}

/// A reused work buffer: kept between evaluations so that the passes do not allocate; a clone
/// starts empty (its contents are scratch).
#[derive(Debug)]
struct Work<T>(Vec<T>);

impl<T> Default for Work<T> {
    fn default() -> Self {
        Self(Vec::new())
    }
}

impl<T> Clone for Work<T> {
    fn clone(&self) -> Self {
        Self::default()
    }
}
