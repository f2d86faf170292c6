//! Time integrators, generic over a state vector and a right-hand side: this crate knows no
//! physics.
//!
//! - [`ssp_rk2`]: the two-stage strong-stability-preserving Runge-Kutta method (Heun), order 2.
//! - [`ssp_rk3`]: the three-stage SSP Runge-Kutta method of Shu & Osher (1988), order 3.
//! - [`leapfrog`]: the generalised Stoermer-Verlet (kick-drift-kick) method for a state split
//!   into positions q and momenta p with q' = v(q, p), p' = F(q, p), order 2, symmetric;
//!   its implicit stages are solved by fixed-point iteration (Hairer, Lubich & Wanner 2006,
//!   Geometric Numerical Integration, eq. II.2.6 family).
//! - [`leapfrog_kdk`]: kick-drift-kick at one full right-hand side per step, for systems whose
//!   velocities are cheap to get from the state ([`DriftRhs`]): the closing kick's rates are
//!   the next step's opening kick, evaluated at predicted momenta; order 2 also when the rates
//!   depend on the momenta and the velocities on the positions.
//! - [`block_leapfrog`]: [`leapfrog_kdk`] with individual time steps, particles in
//!   power-of-two bins (module `block`).
//! - [`TimestepControl`]: dt from a Courant condition, an acceleration criterion, or fixed.
//!
//! # Example
//!
//! y' = -y with SSP-RK3: after 100 steps to t = 1 the error is O(dt^3).
//!
//! ```
//! use grsph_integrate::{OdeState, Rhs, Workspace, ssp_rk3};
//!
//! #[derive(Clone)]
//! struct Y(f64);
//! impl OdeState for Y {
//!     fn axpy(&mut self, a: f64, x: &Self) {
//!         self.0 += a * x.0;
//!     }
//!     fn lincomb(&mut self, a: f64, b: f64, x: &Self) {
//!         self.0 = a * self.0 + b * x.0;
//!     }
//! }
//! struct Decay;
//! impl Rhs<Y> for Decay {
//!     type Error = ();
//!     fn eval(&mut self, _t: f64, y: &Y, dydt: &mut Y) -> Result<(), ()> {
//!         dydt.0 = -y.0;
//!         Ok(())
//!     }
//! }
//! let mut y = Y(1.0);
//! let mut ws = Workspace::new(&y);
//! let dt = 0.01;
//! for i in 0..100 {
//!     ssp_rk3(&mut Decay, i as f64 * dt, dt, &mut y, &mut ws).unwrap();
//! }
//! assert!((y.0 - (-1.0f64).exp()).abs() < 1e-7);
//! ```

mod block;
pub use block::{
    BlockParams, BlockRhs, BlockStats, BlockWork, MAX_LEVELS, ParticleState, block_leapfrog,
};

/// A state vector: what the integrators need to form linear combinations.
pub trait OdeState: Clone {
    /// self += a * x.
    fn axpy(&mut self, a: f64, x: &Self);
    /// self = a * self + b * x.
    fn lincomb(&mut self, a: f64, b: f64, x: &Self);
}

/// A right-hand side y' = f(t, y).
pub trait Rhs<S: OdeState> {
    /// The error type of an evaluation.
    type Error;
    /// Writes f(t, y) into `dydt`.
    fn eval(&mut self, t: f64, y: &S, dydt: &mut S) -> Result<(), Self::Error>;
}

/// A state split into positions and momenta for the leapfrog: the rate of the positions is the
/// "drift" part of `Rhs::eval`, the rate of the momenta the "kick" part.
pub trait SplitState: OdeState {
    /// self.positions += a * rate.positions (momenta unchanged).
    fn drift(&mut self, a: f64, rate: &Self);
    /// self.momenta += a * rate.momenta (positions unchanged).
    fn kick(&mut self, a: f64, rate: &Self);
    /// Largest absolute difference of the positions.
    fn position_diff(&self, other: &Self) -> f64;
    /// Largest absolute difference of the momenta.
    fn momentum_diff(&self, other: &Self) -> f64;
}

/// A right-hand side whose position rates (the velocities) can be had without the full
/// evaluation, for [`leapfrog_kdk`]: in SPH the velocities follow from each particle's own
/// momenta, position and density (con2prim), while the momenta's rates need the neighbour sums.
pub trait DriftRhs<S: SplitState>: Rhs<S> {
    /// Writes the position rates at (t, y) into the positions of `dydt` (its momenta are left
    /// unspecified). `t` may lie after the time of the last [`Rhs::eval`]: quantities that the
    /// velocities need and only a full evaluation gives (the SPH density) are then
    /// extrapolated to `t` at first order, which keeps the step's order 2.
    fn drift_rates(&mut self, t: f64, y: &S, dydt: &mut S) -> Result<(), Self::Error>;
    /// Whether the velocities depend on the positions at fixed momenta and fixed time (a
    /// curved metric). If not, the drift's trapezoidal rule needs no iteration.
    fn velocity_depends_on_position(&self) -> bool {
        true
    }
    /// Called on (q_{n+1}, p_{1/2}) after the drift, before the closing evaluation (for
    /// example to wrap periodic positions).
    fn after_drift(&mut self, _y: &mut S) {}
    /// Called on the final state of the step before it is accepted (for example to bring
    /// derived quantities in line with the final momenta); an error fails the step.
    fn finish_step(&mut self, _t: f64, _y: &S) -> Result<(), Self::Error> {
        Ok(())
    }
}

/// Errors of an integration step.
#[derive(Debug)]
pub enum StepError<E> {
    /// The right-hand side failed.
    Rhs(E),
    /// A fixed-point iteration of an implicit stage did not converge.
    NotConverged {
        /// Which stage.
        stage: &'static str,
        /// Iterations tried.
        iterations: u32,
        /// Last change.
        change: f64,
    },
    /// A particle's own time step is below the finest bin of [`block_leapfrog`].
    StepTooShort {
        /// The particle.
        particle: usize,
        /// The step it allows.
        dt: f64,
        /// The finest bin's step.
        shortest: f64,
    },
}

impl<E: core::fmt::Display> core::fmt::Display for StepError<E> {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            StepError::Rhs(e) => write!(f, "{e}"),
            StepError::NotConverged {
                stage,
                iterations,
                change,
            } => write!(
                f,
                "leapfrog {stage} did not converge in {iterations} iterations (last change {change:e})"
            ),
            StepError::StepTooShort {
                particle,
                dt,
                shortest,
            } => write!(
                f,
                "particle {particle} allows a time step of {dt:e}, below the finest time bin's \
                 {shortest:e} (a shorter big step, or more bins, would hold it)"
            ),
        }
    }
}

impl<E: core::fmt::Debug + core::fmt::Display> std::error::Error for StepError<E> {}

/// Scratch vectors for the integrators, reused across steps (no allocation per step). Each
/// method holds what it needs: SSP-RK2 and SSP-RK3 two vectors (`k`, `y1`), the leapfrogs
/// three or four (`y2`, `y3` are made on their first use), so a run pays only for its own
/// integrator's scratch (at 1e6 particles a state vector is about 72 MB).
pub struct Workspace<S> {
    k: S,
    y1: S,
    y2: Option<S>,
    y3: Option<S>,
}

impl<S: OdeState> Workspace<S> {
    /// Scratch shaped like `y`.
    pub fn new(y: &S) -> Self {
        Self {
            k: y.clone(),
            y1: y.clone(),
            y2: None,
            y3: None,
        }
    }
}

/// SSP-RK2: y1 = y + dt f(y); y <- (y + y1 + dt f(y1)) / 2. On error `y` is unchanged (it is
/// written only after the last evaluation).
pub fn ssp_rk2<S: OdeState, F: Rhs<S>>(
    f: &mut F,
    t: f64,
    dt: f64,
    y: &mut S,
    ws: &mut Workspace<S>,
) -> Result<(), StepError<F::Error>> {
    ssp_rk2_from(f, t, dt, y, ws, None)
}

/// As [`ssp_rk2`], reusing `k0` = f(t, y) when the caller has it (saves one evaluation).
pub fn ssp_rk2_from<S: OdeState, F: Rhs<S>>(
    f: &mut F,
    t: f64,
    dt: f64,
    y: &mut S,
    ws: &mut Workspace<S>,
    k0: Option<&S>,
) -> Result<(), StepError<F::Error>> {
    first_stage(f, t, dt, y, ws, k0)?;
    f.eval(t + dt, &ws.y1, &mut ws.k).map_err(StepError::Rhs)?;
    ws.y1.axpy(dt, &ws.k);
    y.lincomb(0.5, 0.5, &ws.y1);
    Ok(())
}

/// The forward-Euler stage y1 = y + dt f(y) shared by both SSP methods.
fn first_stage<S: OdeState, F: Rhs<S>>(
    f: &mut F,
    t: f64,
    dt: f64,
    y: &S,
    ws: &mut Workspace<S>,
    k0: Option<&S>,
) -> Result<(), StepError<F::Error>> {
    ws.y1.clone_from(y);
    match k0 {
        Some(k) => ws.y1.axpy(dt, k),
        None => {
            f.eval(t, y, &mut ws.k).map_err(StepError::Rhs)?;
            ws.y1.axpy(dt, &ws.k);
        }
    }
    Ok(())
}

/// SSP-RK3 (Shu & Osher 1988): y1 = y + dt f(y); y2 = 3/4 y + 1/4 (y1 + dt f(y1));
/// y <- 1/3 y + 2/3 (y2 + dt f(y2)). y2 takes y1's storage (two scratch vectors). On error `y`
/// is unchanged (it is written only after the last evaluation).
pub fn ssp_rk3<S: OdeState, F: Rhs<S>>(
    f: &mut F,
    t: f64,
    dt: f64,
    y: &mut S,
    ws: &mut Workspace<S>,
) -> Result<(), StepError<F::Error>> {
    ssp_rk3_from(f, t, dt, y, ws, None)
}

/// As [`ssp_rk3`], reusing `k0` = f(t, y) when the caller has it (saves one evaluation).
pub fn ssp_rk3_from<S: OdeState, F: Rhs<S>>(
    f: &mut F,
    t: f64,
    dt: f64,
    y: &mut S,
    ws: &mut Workspace<S>,
    k0: Option<&S>,
) -> Result<(), StepError<F::Error>> {
    first_stage(f, t, dt, y, ws, k0)?;
    f.eval(t + dt, &ws.y1, &mut ws.k).map_err(StepError::Rhs)?;
    ws.y1.axpy(dt, &ws.k);
    // y2 = 1/4 (y1 + dt k1) + 3/4 y, in y1's storage: each element a * y1 + b * y, the same
    // two products and one sum as 3/4 y + 1/4 y1 (the sum commutes), so bit for bit the same.
    ws.y1.lincomb(0.25, 0.75, y);
    f.eval(t + 0.5 * dt, &ws.y1, &mut ws.k)
        .map_err(StepError::Rhs)?;
    ws.y1.axpy(dt, &ws.k);
    y.lincomb(1.0 / 3.0, 2.0 / 3.0, &ws.y1);
    Ok(())
}

/// Settings of the leapfrog.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LeapfrogParams {
    /// Solve the implicit stages (second order and symmetric for non-separable systems). If
    /// false, the explicit kick-drift-kick p_half = p + dt/2 F(q_n, p_n),
    /// q_new = q + dt v(q_n, p_half), p_new = p_half + dt/2 F(q_new, p_half) is used: second
    /// order when v depends on p only and F on q only, first order in the cross dependences.
    /// Use it where F is not smooth in p (artificial viscosity acts only between approaching
    /// particles, which defeats the fixed-point iteration).
    pub implicit: bool,
    /// Stop when the largest change of an iterate is below `tol` (absolute, in the state's
    /// units).
    pub tol: f64,
    /// Maximum iterations per implicit stage.
    pub max_iter: u32,
}

impl Default for LeapfrogParams {
    fn default() -> Self {
        Self {
            implicit: true,
            tol: 1e-12,
            max_iter: 50,
        }
    }
}

/// Repeats `iteration` (which returns the change it made) until the change is at most
/// `params.tol`, at most `params.max_iter` times.
fn fixed_point<E>(
    stage: &'static str,
    params: &LeapfrogParams,
    mut iteration: impl FnMut() -> Result<f64, StepError<E>>,
) -> Result<(), StepError<E>> {
    let mut change = f64::INFINITY;
    for _ in 0..params.max_iter {
        change = iteration()?;
        if change <= params.tol {
            return Ok(());
        }
    }
    Err(StepError::NotConverged {
        stage,
        iterations: params.max_iter,
        change,
    })
}

/// Generalised Stoermer-Verlet for q' = v(q, p), p' = F(q, p):
///   p_{1/2}  = p_n + dt/2 F(q_n, p_{1/2})                        (implicit kick)
///   q_{n+1}  = q_n + dt/2 [v(q_n, p_{1/2}) + v(q_{n+1}, p_{1/2})]  (implicit drift)
///   p_{n+1}  = p_{1/2} + dt/2 F(q_{n+1}, p_{1/2})                (explicit kick)
/// Second order and time-symmetric also when F depends on p and v on q (as in relativity,
/// where the velocity follows from the momentum through the metric). When F does not depend on
/// p and v not on q, the implicit stages converge in one iteration and this is the ordinary
/// kick-drift-kick leapfrog.
pub fn leapfrog<S: SplitState, F: Rhs<S>>(
    f: &mut F,
    t: f64,
    dt: f64,
    y: &mut S,
    ws: &mut Workspace<S>,
    params: &LeapfrogParams,
) -> Result<(), StepError<F::Error>> {
    leapfrog_from(f, t, dt, y, ws, params, None)
}

/// As [`leapfrog`]; the explicit variant reuses `k0` = f(t, y) when given (the implicit one
/// iterates from scratch and ignores it).
pub fn leapfrog_from<S: SplitState, F: Rhs<S>>(
    f: &mut F,
    t: f64,
    dt: f64,
    y: &mut S,
    ws: &mut Workspace<S>,
    params: &LeapfrogParams,
    k0: Option<&S>,
) -> Result<(), StepError<F::Error>> {
    let h = 0.5 * dt;
    if !params.implicit {
        match k0 {
            Some(k) => y.kick(h, k),
            None => {
                f.eval(t, y, &mut ws.k).map_err(StepError::Rhs)?;
                y.kick(h, &ws.k);
            }
        }
        f.eval(t, y, &mut ws.k).map_err(StepError::Rhs)?;
        y.drift(dt, &ws.k);
        f.eval(t + dt, y, &mut ws.k).map_err(StepError::Rhs)?;
        y.kick(h, &ws.k);
        return Ok(());
    }
    // Implicit kick: iterate p_half = p_n + h F(q_n, p_half).
    ws.y1.clone_from(y);
    let y2 = ws.y2.get_or_insert_with(|| y.clone());
    fixed_point("first kick", params, || {
        f.eval(t, &ws.y1, &mut ws.k).map_err(StepError::Rhs)?;
        y2.clone_from(y);
        y2.kick(h, &ws.k);
        let change = y2.momentum_diff(&ws.y1);
        core::mem::swap(&mut ws.y1, y2);
        Ok(change)
    })?;
    // ws.y1 = (q_n, p_half); ws.k holds the rate at (q_n, p_half) up to the last iteration's
    // change, so evaluate once more for the drift's first term.
    f.eval(t, &ws.y1, &mut ws.k).map_err(StepError::Rhs)?;
    let v_start = ws.k.clone();
    // Implicit drift: q_{n+1} = q_n + h [v(q_n, p_half) + v(q_{n+1}, p_half)].
    let mut q_next = ws.y1.clone();
    q_next.drift(dt, &v_start);
    fixed_point("drift", params, || {
        f.eval(t + dt, &q_next, &mut ws.k).map_err(StepError::Rhs)?;
        y2.clone_from(&ws.y1);
        y2.drift(h, &v_start);
        y2.drift(h, &ws.k);
        let change = y2.position_diff(&q_next);
        core::mem::swap(&mut q_next, y2);
        Ok(change)
    })?;
    // Explicit kick at (q_{n+1}, p_half).
    f.eval(t + dt, &q_next, &mut ws.k).map_err(StepError::Rhs)?;
    q_next.kick(h, &ws.k);
    *y = q_next;
    Ok(())
}

/// Kick-drift-kick at one evaluation of the full right-hand side per step. `k` holds, on entry,
/// the rates F_n at the step's start (from the previous step's closing evaluation, or from
/// `f.eval` at a fresh start), and on success the rates at the step's end, to be passed to the
/// next step; on error neither `y` nor `k` is changed.
///
/// With h = dt / 2, for q' = v(q, p), p' = F(q, p):
///   p_{1/2}  = p_n + h F_n                                           (opening kick)
///   q_{n+1}  = q_n + h [v(q_n, p_{1/2}) + v(q_{n+1}, p_{1/2})]        (trapezoidal drift)
///   p*       = p_{1/2} + h F_n                                        (predicted momenta)
///   F_{n+1}  = F(q_{n+1}, p*)                                         (the one evaluation)
///   p_{n+1}  = p_{1/2} + h F_{n+1}                                    (closing kick)
/// The drift is solved by fixed-point iteration on [`DriftRhs::drift_rates`] (cheap: no full
/// evaluation) to `params.tol` in the positions, or taken in one pass when the velocities do
/// not depend on the positions. The momenta follow the trapezoidal rule with F at predicted
/// arguments (p* and the previous step's F_n differ from p_{n+1} and F(q_n, p_n) by O(dt^2)),
/// so the method is of order 2 also when F depends on p and v on q; when F depends on q only
/// and v on p only it is the ordinary symplectic kick-drift-kick leapfrog, exactly (the
/// predictor is then unused). The predictor is the approach of Phantom's leapfrog for
/// velocity-dependent forces (Price et al. 2018, PASA 35, e031, its time-stepping section),
/// without its corrector iteration.
pub fn leapfrog_kdk<S: SplitState, F: DriftRhs<S>>(
    f: &mut F,
    t: f64,
    dt: f64,
    y: &mut S,
    ws: &mut Workspace<S>,
    k: &mut S,
    params: &LeapfrogParams,
) -> Result<(), StepError<F::Error>> {
    let h = 0.5 * dt;
    // ws.y1 = (q_n, p_1/2); ws.k = v(q_n, p_1/2).
    ws.y1.clone_from(y);
    ws.y1.kick(h, k);
    f.drift_rates(t, &ws.y1, &mut ws.k)
        .map_err(StepError::Rhs)?;
    // ws.y1 = (q_n + h v_0, p_1/2), the fixed part of the trapezoidal rule; ws.y2 the first
    // iterate q_n + dt v_0.
    ws.y1.drift(h, &ws.k);
    let y2 = ws.y2.get_or_insert_with(|| y.clone());
    y2.clone_from(&ws.y1);
    y2.drift(h, &ws.k);
    if f.velocity_depends_on_position() {
        let next = ws.y3.get_or_insert_with(|| y.clone());
        fixed_point("drift", params, || {
            f.drift_rates(t + dt, y2, &mut ws.k)
                .map_err(StepError::Rhs)?;
            next.clone_from(&ws.y1);
            next.drift(h, &ws.k);
            let change = next.position_diff(y2);
            core::mem::swap(next, y2);
            Ok(change)
        })?;
    } else {
        // Without a dependence on the positions the first pass is the answer (and no fourth
        // vector is needed to measure its change).
        f.drift_rates(t + dt, y2, &mut ws.k)
            .map_err(StepError::Rhs)?;
        y2.clone_from(&ws.y1);
        y2.drift(h, &ws.k);
    }
    // y2 = (q_{n+1}, p_1/2); ws.y1 = (q_{n+1}, p*).
    f.after_drift(y2);
    ws.y1.clone_from(y2);
    ws.y1.kick(h, k);
    f.eval(t + dt, &ws.y1, &mut ws.k).map_err(StepError::Rhs)?;
    y2.kick(h, &ws.k);
    f.finish_step(t + dt, y2).map_err(StepError::Rhs)?;
    y.clone_from(y2);
    core::mem::swap(k, &mut ws.k);
    Ok(())
}

/// How the step size is chosen.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum TimestepControl {
    /// A fixed dt (for convergence studies).
    Fixed(f64),
    /// dt = min(courant * min_a h_a / v_sig_a, accel * min_a sqrt(h_a / |a_a|)), capped at
    /// `max`.
    Adaptive {
        /// Courant number (e.g. 0.3).
        courant: f64,
        /// Coefficient of the acceleration criterion (e.g. 0.3); 0 disables it.
        accel: f64,
        /// Largest allowed dt.
        max: f64,
    },
}

impl TimestepControl {
    /// The largest step this control gives (the fixed dt, or the adaptive `max`).
    pub fn max_dt(&self) -> f64 {
        match *self {
            TimestepControl::Fixed(dt) => dt,
            TimestepControl::Adaptive { max, .. } => max,
        }
    }

    /// The step for per-particle length scales `h`, signal speeds `v_sig` and accelerations
    /// `acc` (magnitudes). Returns `max` (or the fixed dt) when no particle constrains it.
    pub fn dt(&self, h: &[f64], v_sig: &[f64], acc: &[f64]) -> f64 {
        // `acc` may be empty when the acceleration criterion is off.
        self.dt_by(h.len(), |a| {
            (h[a], v_sig[a], acc.get(a).copied().unwrap_or(0.0))
        })
    }

    /// As [`TimestepControl::dt`], with particle a's (h, v_sig, |acceleration|) from `f(a)`
    /// (so that callers need not build arrays).
    pub fn dt_by(&self, n: usize, f: impl Fn(usize) -> (f64, f64, f64)) -> f64 {
        match *self {
            TimestepControl::Fixed(dt) => dt,
            TimestepControl::Adaptive {
                courant,
                accel,
                max,
            } => {
                let mut dt = max;
                for a in 0..n {
                    let (h, v_sig, acc) = f(a);
                    if v_sig > 0.0 {
                        dt = dt.min(courant * h / v_sig);
                    }
                    if accel > 0.0 && acc > 0.0 {
                        dt = dt.min(accel * (h / acc).sqrt());
                    }
                }
                dt
            }
        }
    }
}
