//! The time loop shared by fluid and dust runs: steps with retries, output schedule,
//! diagnostics rows, checkpoints and progress.

use super::*;
use grsph_sph_gr::SphError;

/// A simulation as the time loop drives it: the fluid ([`Sph`], in `fluid.rs`) or dust
/// ([`Geodesics`], in `dust.rs`). The loop calls, per step: [`Simulation::rhs`] at the
/// step's start (unless the last step left its rates); on output steps [`Simulation::snapshot`] (and on the last
/// [`Simulation::guesses`], taken before that `rhs`); [`Simulation::time_step`];
/// [`Simulation::stats`] and [`Simulation::held`] for the diagnostics row; [`Simulation::step`]
/// (repeated from a backup with halved dt while [`retryable`] failures last); then
/// [`Simulation::boundary`].
pub(super) trait Simulation {
    /// The rates of the evolved variables at (t, st).
    fn rhs(&mut self, t: f64, st: &State, rates: &mut State) -> Result<(), SphError>;
    /// The time step that the rates of this state allow (the scene's control).
    fn time_step(&self, rates: &State) -> f64;
    /// After the step's start evaluation: make `st`'s e the state's own where it is not the
    /// evolved variable (the entropy form); nothing otherwise.
    fn sync_energy(&self, _t: f64, _st: &mut State) -> Result<(), SphError> {
        Ok(())
    }
    /// One step of the scene's integrator over dt; `k0` holds the rates at its start. Returns
    /// true if the step left in `k0` the rates to start the next step from (the
    /// one-evaluation leapfrog), so that the loop makes no evaluation of its own; on error
    /// `k0` is unchanged.
    fn step(
        &mut self,
        t: f64,
        dt: f64,
        st: &mut State,
        ws: &mut Workspace<State>,
        k0: &mut State,
    ) -> Result<bool, StepError<SphError>>;
    /// Whether a failed [`Simulation::step`] leaves `st` as it found it, so that the loop
    /// repeats a failed step from `st` itself and keeps no copy of it (one state vector less:
    /// about 72 MB at 1e6 particles). False unless the simulation's integrator guarantees it.
    fn step_keeps_state_on_error(&self) -> bool {
        false
    }
    /// Frees scratch kept between evaluations, before a snapshot is gathered (the next
    /// evaluation remakes it; results do not change).
    fn release_scratch(&mut self) {}
    /// At a restart, before the first step: rebuilds the rates a checkpoint's
    /// [`Simulation::replay`] describes into `rates`; true if it did (the loop then makes no
    /// evaluation of its own at the first step).
    fn resume(&mut self, _t: f64, _st: &State, _rates: &mut State) -> Result<bool, SphError> {
        Ok(false)
    }
    /// What a checkpoint needs to rebuild the rates that the last [`Simulation::step`] left
    /// (when it returned true).
    fn replay(&self) -> Option<grsph_io::LeapfrogReplay> {
        None
    }
    /// The solvers' starting guesses (h, pressure) for an evaluation at `t`, which a
    /// checkpoint stores so that a restart continues bit for bit.
    fn guesses(&self, t: f64) -> (Vec<f64>, Vec<f64>);
    /// The particle fields of a snapshot of `st` (the loop adds time, step, ids and the
    /// scene); `nu` holds the baryon numbers and `ids` the particle ids.
    fn snapshot(&self, st: &State, nu: &[f64], ids: &[u64]) -> Snapshot;
    /// The smallest and largest Lorentz factor and the con2prim iterations of the last
    /// right-hand side, for the diagnostics.
    fn stats(&self, t: f64, st: &State) -> (f64, f64, u64);
    /// Which particles are held (boundary layers, left out of the totals); empty if none.
    fn held(&self) -> &[bool];
    /// The fluid's gravitational self-energy (1/2) sum nu Phi at the last evaluation, 0 without
    /// self-gravity.
    fn gravitational_energy(&self) -> f64 {
        0.0
    }
    /// The running account of open boundaries (injection, accretion, held zones), or None
    /// for a run without them.
    fn budget(&self) -> Option<grsph_io::BoundaryBudget> {
        None
    }
    /// Boundaries that add, remove or reorder particles, between steps (`step_no` is the
    /// number of the step about to start).
    fn boundary(
        &mut self,
        t: f64,
        step_no: u64,
        st: &mut State,
        ids: &mut Vec<u64>,
        nu: &mut Vec<f64>,
    ) -> Result<Changed, RunError>;
}

/// What [`Simulation::boundary`] did to the particles.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum Changed {
    /// Nothing: rates left by the step still belong to the state.
    Nothing,
    /// Reordered or overwritten some particles: rates left by the step no longer do.
    Particles,
    /// Added or removed particles.
    Count,
}

/// Where the time loop starts: time, step number, particle ids and baryon numbers.
pub(super) struct LoopStart {
    pub(super) t: f64,
    pub(super) step: u64,
    pub(super) ids: Vec<u64>,
    pub(super) nu: Vec<f64>,
}

/// The time loop shared by fluid and dust runs.
pub(super) fn time_loop(
    scene: &Scene,
    opts: &RunOptions,
    passes: ActivePasses,
    from: LoopStart,
    sim: &mut impl Simulation,
    st: &mut State,
) -> Result<RunSummary, RunError> {
    let LoopStart {
        t: t_start,
        step: step_start,
        mut ids,
        mut nu,
    } = from;
    // The output folder is created only once the initial conditions are valid, so a rejected
    // scene leaves nothing behind.
    prepare_out_dir(&opts.out_dir, opts.overwrite)?;
    let out = &opts.out_dir;
    let diag_path = out.join("diagnostics.csv");
    let mut diag = if step_start > 0 && diag_path.exists() && !opts.overwrite {
        Diagnostics::append(&diag_path)
    } else {
        Diagnostics::create(&diag_path)
    }
    .map_err(|e| RunError::Output(format!("{}: {e}", diag_path.display())))?;
    let finish_snapshot = |mut snap: Snapshot, t: f64, step_no: u64, ids: &[u64]| -> Snapshot {
        snap.time = t;
        snap.step = step_no;
        snap.dimension = scene.dimension as u64;
        snap.scene = opts.scene_text.clone();
        snap.spacetime = scene.spacetime.name().to_owned();
        snap.passes = passes.to_string();
        snap.id = ids.to_vec();
        snap
    };
    let t_end = scene.end_time;
    let mut t = t_start;
    let mut step_no = step_start;
    let mut schedule = OutputSchedule::new(scene.start_time(), scene.output.every, t_start);
    let mut next_out = schedule.next();
    let mut snapshots = Vec::new();
    let mut renders = Vec::new();
    let mut rates = State::zeros(st.len());
    let mut ws = Workspace::new(st);
    // The state a failed step is repeated from, where the step may have overwritten `st`.
    let keeps = sim.step_keeps_state_on_error();
    let mut backup = (!keeps).then(|| st.clone());
    let mut retried_steps = 0;
    // True while `rates` hold the rates of `st` left by the last step (one-evaluation
    // leapfrog), so that no evaluation is needed at the step's start.
    let mut cached = sim
        .resume(t, st, &mut rates)
        .map_err(|e| RunError::Physics {
            t,
            step: step_no,
            message: format!("restarting from the checkpoint's last evaluation: {e}"),
        })?;
    let wall = Instant::now();
    let bar = progress_bar(opts.progress, t_start, t_end);
    let checkpoint = out.join("checkpoint.h5");
    let interrupted;
    loop {
        let stop_requested = opts.stop.as_ref().is_some_and(|f| f.load(Ordering::SeqCst));
        let max_reached = opts.max_steps.is_some_and(|m| step_no >= m);
        let done = t >= t_end * (1.0 - 1e-14);
        let checkpoint_now = done || stop_requested || max_reached;
        // The solver's starting guesses are needed only for a checkpoint, and must be taken
        // before this step's right-hand side changes them.
        let saved_guesses = if checkpoint_now {
            Some(sim.guesses(t))
        } else {
            None
        };
        if !cached {
            sim.rhs(t, st, &mut rates).map_err(|e| RunError::Physics {
                t,
                step: step_no,
                message: e.to_string(),
            })?;
        }
        sim.sync_energy(t, st).map_err(|e| RunError::Physics {
            t,
            step: step_no,
            message: format!("the energy from the entropy: {e}"),
        })?;
        let snapshot_now =
            t >= next_out * (1.0 - 1e-12) || done || step_no == step_start && step_start == 0;
        // Snapshot data are gathered only on the steps that write them.
        let snap = if snapshot_now || checkpoint_now {
            // The snapshot's copies then take the room of the pair loop's scratch, instead of
            // setting the run's peak on top of it.
            sim.release_scratch();
            Some(finish_snapshot(
                sim.snapshot(st, &nu, &ids),
                t,
                step_no,
                &ids,
            ))
        } else {
            None
        };
        if let (true, Some(snap)) = (snapshot_now, &snap) {
            let path = out.join(format!(
                "snapshot_{:05}.h5",
                snapshots.len() + usize::from(step_start > 0) * 100_000
            ));
            snap.write(&path)
                .map_err(|e| RunError::Output(e.to_string()))?;
            if scene.output.render {
                // A picture that cannot be drawn does not stop the physics; it is reported.
                match crate::render::render_beside(snap, &path) {
                    Ok(r) => renders.push(r.path),
                    Err(e) => {
                        let line = format!("grsph: warning: no picture of {}: {e}", path.display());
                        match &bar {
                            Some(b) => b.suspend(|| eprintln!("{line}")),
                            None => eprintln!("{line}"),
                        }
                    }
                }
            }
            snapshots.push(path);
            schedule.pass(t);
            next_out = schedule.next();
        }
        if let (Some(mut cp), Some((h_guess, p_guess))) = (snap, saved_guesses) {
            cp.h_guess = Some(h_guess);
            cp.p_guess = Some(p_guess);
            cp.budget = sim.budget();
            if cached {
                cp.leapfrog = sim.replay();
            }
            cp.write(&checkpoint)
                .map_err(|e| RunError::Output(e.to_string()))?;
            interrupted = !done;
            break;
        }
        let dt_chosen = sim.time_step(&rates).min(t_end - t).min(next_out - t);
        let mut row = diagnostics_row(
            st,
            &nu,
            sim.held(),
            t,
            dt_chosen,
            wall.elapsed().as_secs_f64(),
        );
        (row.w_min, row.w_max, row.con2prim_iterations) = sim.stats(t, st);
        row.boundary = sim.budget().unwrap_or_default();
        row.gravitational_energy = sim.gravitational_energy();
        // The step is repeated from this state if it fails (the integrators' stages may have
        // overwritten `st`).
        if let Some(b) = &mut backup {
            b.clone_from(st);
        }
        let mut dt = dt_chosen;
        let mut halvings = 0;
        let mut first_error = None;
        loop {
            match sim.step(t, dt, st, &mut ws, &mut rates) {
                Ok(c) => {
                    cached = c;
                    break;
                }
                Err(e) if halvings < MAX_STEP_HALVINGS && retryable(&e) => {
                    first_error.get_or_insert_with(|| e.to_string());
                    if let Some(b) = &backup {
                        st.clone_from(b);
                    }
                    dt *= 0.5;
                    halvings += 1;
                }
                Err(e) => {
                    let message = match &first_error {
                        Some(first) => format!(
                            "{e} (the step failed at dt = {dt_chosen:e} with: {first}; repeated \
                             with dt halved {halvings} times)"
                        ),
                        None => e.to_string(),
                    };
                    return Err(RunError::Physics {
                        t,
                        step: step_no,
                        message,
                    });
                }
            }
        }
        if let Some(first) = first_error {
            retried_steps += 1;
            // The first few are listed in full; the summary counts them all.
            let line = match retried_steps {
                ..=LISTED_RETRIES => Some(format!(
                    "grsph: step {step_no} at t = {t:e} failed at dt = {dt_chosen:e} ({first}); \
                     repeated with dt = {dt:e}"
                )),
                LISTED_RETRIES_PLUS_ONE => Some(
                    "grsph: more steps are being repeated with halved dt (not listed; counted in \
                     the summary, dt in diagnostics.csv)"
                        .to_owned(),
                ),
                _ => None,
            };
            if let Some(line) = line {
                match &bar {
                    Some(b) => b.suspend(|| eprintln!("{line}")),
                    None => eprintln!("{line}"),
                }
            }
        }
        row.dt = dt;
        diag.row(&row)
            .map_err(|e| RunError::Output(format!("{}: {e}", diag_path.display())))?;
        t += dt;
        step_no += 1;
        // Boundaries that add or remove particles act between steps.
        match sim.boundary(t, step_no, st, &mut ids, &mut nu)? {
            Changed::Nothing => {}
            Changed::Particles => cached = false,
            Changed::Count => {
                cached = false;
                rates = State::zeros(st.len());
                ws = Workspace::new(st);
                backup = (!keeps).then(|| st.clone());
            }
        }
        if let Some(b) = &bar {
            let rate = (step_no - step_start) as f64 / wall.elapsed().as_secs_f64().max(1e-9);
            b.set_position((((t - t_start) / (t_end - t_start)) * 1000.0) as u64);
            b.set_message(format!("t = {t:.4e}, dt = {dt:.3e}, {rate:.1} steps/s"));
        }
    }
    if let Some(b) = bar {
        b.finish_and_clear();
    }
    Ok(RunSummary {
        steps: step_no,
        time: t,
        passes,
        snapshots,
        renders,
        checkpoint,
        interrupted,
        particles: st.len(),
        retried_steps,
    })
}

/// Failures that a smaller time step can cure: a state out of con2prim's physical region or a
/// density iteration that does not converge, as produced by a too-long explicit stage; an
/// implicit stage that does not converge; a particle whose own step is below the finest time
/// bin. A particle leaving the spacetime's valid region is not retried: it is reported at
/// once.
pub(super) fn retryable(e: &StepError<grsph_sph_gr::SphError>) -> bool {
    use grsph_sph_gr::SphError;
    match e {
        StepError::Rhs(SphError::Con2Prim { .. } | SphError::Density { .. }) => true,
        StepError::Rhs(_) => false,
        StepError::NotConverged { .. } => true,
        // A shorter big step puts the finest bin within the particle's own step.
        StepError::StepTooShort { .. } => true,
    }
}

/// Output times origin + k every (k = 0, 1, ...), each computed from k rather than by adding
/// `every` up, so a restart that starts at any time recomputes the same values bit for bit,
/// and an `every` below the spacing of floating-point times cannot stall the schedule (it is
/// also bounded by `Scene::validate`, at most `grsph_io::scene::MAX_SNAPSHOTS` outputs).
pub(super) struct OutputSchedule {
    origin: f64,
    every: f64,
    k: u64,
}

impl OutputSchedule {
    /// The schedule of a run starting at `t`: at a fresh start (t = origin) the first output
    /// is t itself; at a restart it is the first output time after `t` (the one at `t`, if
    /// any, was written by the interrupted run).
    fn new(origin: f64, every: f64, t: f64) -> Self {
        let mut s = Self {
            origin,
            every,
            k: 0,
        };
        if every.is_finite() && t > origin {
            // A close first guess, corrected to the exact rule below.
            s.k = (((t - origin) / every).floor().max(0.0) as u64).saturating_sub(1);
            s.pass(t);
        }
        s
    }

    /// The next output time (infinite without `every`).
    fn next(&self) -> f64 {
        if self.every.is_finite() {
            self.origin + self.k as f64 * self.every
        } else {
            f64::INFINITY
        }
    }

    /// Moves past every output time up to `t` (within the relative 1e-12 used to decide that
    /// a step has reached an output time).
    fn pass(&mut self, t: f64) {
        while self.next() <= t * (1.0 + 1e-12) {
            self.k += 1;
        }
    }
}

/// Totals over the particles: baryon number, canonical energy (eq. 31), momentum, L_z.
/// The totals over fluid particles (`held` empty, or true for the held particles left out).
pub(super) fn diagnostics_row(
    st: &State,
    nu: &[f64],
    held: &[bool],
    t: f64,
    dt: f64,
    wall: f64,
) -> DiagnosticsRow {
    let mut row = DiagnosticsRow {
        time: t,
        dt,
        wall,
        ..DiagnosticsRow::default()
    };
    for a in 0..st.len() {
        if held.get(a).copied().unwrap_or(false) {
            continue;
        }
        let w = nu[a];
        row.baryons += w;
        row.energy += w * st.e[a];
        for k in 0..3 {
            row.momentum[k] += w * st.s_dn[k][a];
        }
        row.angular_momentum_z += w * (st.x[0][a] * st.s_dn[1][a] - st.x[1][a] * st.s_dn[0][a]);
    }
    row
}

pub(super) fn progress_bar(enabled: bool, t0: f64, t1: f64) -> Option<indicatif::ProgressBar> {
    if !enabled || t1 <= t0 {
        return None;
    }
    let bar = indicatif::ProgressBar::with_draw_target(
        Some(1000),
        indicatif::ProgressDrawTarget::stderr(),
    );
    bar.set_style(
        indicatif::ProgressStyle::with_template("{bar:30} {percent:>3}% {msg} (eta {eta})")
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    Some(bar)
}
