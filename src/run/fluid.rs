//! The fluid run: the start state (generated, or restarted from a snapshot, shared with dust),
//! the step, and the time step control.

use super::*;

/// Where a run starts: time, step, state, baryon numbers, ids and (for restarts) the solver's
/// starting guesses.
pub(super) struct Start {
    pub(super) t: f64,
    pub(super) step: u64,
    pub(super) state: State,
    pub(super) nu: Vec<f64>,
    pub(super) ids: Vec<u64>,
    /// Held (boundary) particles, or empty.
    pub(super) held: Vec<bool>,
    pub(super) guesses: Option<(Vec<f64>, Vec<f64>)>,
    /// The one-evaluation leapfrog's last evaluation (restarts of such runs).
    pub(super) leapfrog: Option<grsph_io::LeapfrogReplay>,
    /// The open boundaries' running account (restarts of runs with open boundaries).
    pub(super) budget: Option<grsph_io::BoundaryBudget>,
    /// The scene the snapshot was written by (restarts), to rebuild its boundaries.
    pub(super) original: Option<Scene>,
    /// Whether `state.entropy` holds the entropy form's A from the snapshot (restarts of runs
    /// in that form), to be continued rather than recomputed from the primitives.
    pub(super) entropy_given: bool,
}

impl Start {
    /// A fresh start at time `t` from generated seeds (ids 0..n; the state is filled by
    /// `init_fluid`).
    fn from_seeds(t: f64, seeds: &[Seed]) -> Self {
        let n = seeds.len();
        Self {
            t,
            step: 0,
            state: State::zeros(n),
            nu: seeds.iter().map(|s| s.nu).collect(),
            ids: (0..n as u64).collect(),
            held: seeds.iter().map(|s| s.held).collect(),
            guesses: None,
            leapfrog: None,
            budget: None,
            original: None,
            entropy_given: false,
        }
    }
}

pub(super) fn from_snapshot(scene: &Scene, path: &str) -> Result<Start, RunError> {
    let snap = Snapshot::read(Path::new(path)).map_err(|e| RunError::Input(e.to_string()))?;
    crate::preflight::check_snapshot(scene, path, &snap)?;
    let n = snap.len();
    let mut state = State::zeros(n);
    for a in 0..n {
        for k in 0..3 {
            state.x[k][a] = snap.x[a][k];
            state.s_dn[k][a] = snap.s[a][k];
        }
        state.e[a] = snap.e[a];
        state.alpha_av[a] = snap.alpha_av[a];
    }
    let entropy_given = snap.entropy.is_some();
    if let Some(a) = snap.entropy {
        // The reader has checked the length and that every value is finite.
        if let Some(i) = a.iter().position(|&v| v <= 0.0) {
            return Err(RunError::Input(format!(
                "{path}: dataset entropy: particle {i} (id {}) has A = {:e}: the entropy \
                 variable P / n^Gamma must be positive",
                snap.id.get(i).copied().unwrap_or(i as u64),
                a[i]
            )));
        }
        state.entropy = a;
    }
    let guesses = match (snap.h_guess, snap.p_guess) {
        (Some(h), Some(p)) => (h, p),
        _ => (snap.h.clone(), snap.p.clone()),
    };
    Ok(Start {
        t: snap.time,
        step: snap.step,
        state,
        nu: snap.nu,
        ids: snap.id,
        held: snap.held,
        guesses: Some(guesses),
        leapfrog: snap.leapfrog,
        budget: snap.budget,
        original: Scene::from_toml(&snap.scene, path)
            .ok()
            .map(grsph_io::ValidScene::into_scene),
        entropy_given,
    })
}

pub(super) fn run_fluid<M: Metric, K: Kernel, E: Eos, Dm: DissipationModel, const D: usize>(
    metric: M,
    kernel: K,
    eos: E,
    scene: &Scene,
    opts: &RunOptions,
) -> Result<RunSummary, RunError> {
    let params = sph_params(scene, scene.kernel.kind, D);
    let dom = domain::<D>(scene);
    let passes = fluid_passes::<M, Dm>(scene);
    let mut inflow = None;
    let michel = |spec: &crate::michel::MichelSpec, of: &Scene| {
        let SpacetimeSpec::KerrSchild { mass, .. } = of.spacetime else {
            unreachable!("validated: a radial inflow needs Kerr-Schild")
        };
        crate::michel::MichelInflow::new(
            &metric,
            spec.inflow(&of.eos, mass)?,
            spec,
            params.eta,
            crate::setup::kernel_support(of.kernel.kind),
            of.effects.alpha_max,
            of.seed,
            of.start_time(),
        )
    };
    let (start, spacing, seeds) = match &scene.particles {
        ParticlesSpec::FromSnapshot { path } => {
            let mut start = from_snapshot(scene, path)?;
            // A Michel run continues with its boundaries, rebuilt from the scene it was
            // started with and the checkpoint's ids and account.
            if let Some(original) = &start.original
                && let Some(spec) = crate::michel::MichelSpec::of(original)
            {
                let (mut b, _, _) = michel(&spec, original)?;
                b.resume(
                    &start.ids,
                    start.nu.first().copied().unwrap_or(0.0),
                    start.budget,
                );
                // The snapshot marks the held shells for analysis; the inflow holds them
                // itself, not through the system's held mask.
                start.held.clear();
                inflow = Some(b);
            }
            (start, None, None)
        }
        ParticlesSpec::Michel { .. } | ParticlesSpec::GeodesicInflow { .. } => {
            let spec = crate::michel::MichelSpec::of(scene)
                .unwrap_or_else(|| unreachable!("matched: a radial inflow"));
            let (b, seeds, spacing) = michel(&spec, scene)?;
            let (per_shell, dt_s, held) = b.layout();
            if opts.progress {
                eprintln!(
                    "grsph: Michel inflow: {} particles in shells of {per_shell}, one shell \
                     every {dt_s:.4} M, the outermost {held} held on the exact solution",
                    seeds.len()
                );
            }
            // Said whether or not progress is shown: the run does not start as the scene's
            // count suggests.
            if b.prefill_stopped() {
                eprintln!(
                    "grsph: radial inflow: the shells start from r = {:.4} M inwards to \
                     {:.4} M only (inside, the horizon or a state the radial flow cannot have); \
                     the flow fills the rest",
                    spec.outer_radius,
                    b.filled_to()
                );
            }
            if let Some(ratio) = b.pressure_ratio(spec.outer_radius) {
                eprintln!(
                    "grsph: geodesic inflow: the neglected pressure has c_s^2 / (u^r)^2 up to \
                     {ratio:.2e} on the particles"
                );
            }
            inflow = Some(b);
            (
                Start::from_seeds(scene.start_time(), &seeds),
                Some(spacing),
                Some(seeds),
            )
        }
        ParticlesSpec::Star { .. } => {
            let spec = crate::setup::star::StarSpec::of(scene)
                .unwrap_or_else(|| unreachable!("matched: a star"))?;
            eprintln!("grsph: {}", spec.describe());
            let theta = scene
                .effects
                .opening_angle
                .unwrap_or(grsph_io::scene::DEFAULT_OPENING_ANGLE);
            let relaxed =
                crate::setup::star::build(&spec, kernel, params.eta, theta, opts.progress)?;
            let r = &relaxed.relaxation;
            eprintln!(
                "grsph: star: {} particles, relaxed for {} dynamical times in {} steps: central \
                 density {:.4} -> {:.4} of Lane-Emden's, r_90 {:.4} -> {:.4}, rms deviation \
                 inside 0.8 R {:.2e} -> {:.2e} of rho_c, residual speed {:.1e} sqrt(GM/R)",
                relaxed.x.len(),
                spec.relax,
                r.steps,
                r.before.central,
                r.after.central,
                r.before.r90,
                r.after.r90,
                r.before.rms,
                r.after.rms,
                r.speed
            );
            let hole = match scene.spacetime {
                SpacetimeSpec::KerrSchild { mass, spin } => Some((mass, spin)),
                _ => None,
            };
            let t0 = scene.start_time();
            let (seeds, placement) = crate::setup::star::place(&spec, &relaxed, &metric, hole, t0)?;
            if let Some(p) = placement {
                eprintln!(
                    "grsph: star orbit: tidal radius {:.4} M, pericentre {:.4} M reached at t = \
                     {:.2} (the centre of mass's geodesic), start at {:?} with u_i = {:?} \
                     (E = -u_t = {:.9}, L_z = u_phi = {:.6}, Carter's Q = {:.6})",
                    p.tidal_radius,
                    p.pericentre,
                    t0 + p.time_to_pericentre,
                    p.x,
                    p.u_dn,
                    p.energy,
                    p.angular_momentum,
                    p.carter
                );
            }
            let spacing = (relaxed.nu / spec.star.central_density()).cbrt();
            (Start::from_seeds(t0, &seeds), Some(spacing), Some(seeds))
        }
        _ => {
            let t0 = scene.start_time();
            // Seeds carry the rest-frame density n; their baryon numbers follow from the
            // computing-frame density N = sqrt(gamma) W n at the start event.
            let frame = |x: &[f64; 3], s: &grsph_io::scene::FluidState| -> Result<f64, RunError> {
                let ev = [t0, x[0], x[1], x[2]];
                metric
                    .check_event(&ev)
                    .map_err(|e| RunError::Setup(format!("particles: lattice point {x:?}: {e}")))?;
                let (_, w) = eulerian(&metric, &ev, s.v, 0)?;
                Ok(metric.split(&ev).sqrt_gamma * w)
            };
            let (seeds, spacing) = generate(scene, D, &frame)?;
            (Start::from_seeds(t0, &seeds), Some(spacing), Some(seeds))
        }
    };
    let h0 = params.eta * spacing.unwrap_or(1.0);
    let mut sys =
        Sph::<M, K, E, Dm, D>::new(metric, kernel, eos, params, dom, start.nu.clone(), h0)
            .map_err(|e| RunError::Setup(e.to_string()))?;
    sys.set_held(start.held.clone())
        .map_err(|e| RunError::Setup(e.to_string()))?;
    let e = &scene.effects;
    sys.set_self_gravity(e.self_gravity.then(|| {
        e.opening_angle
            .unwrap_or(grsph_io::scene::DEFAULT_OPENING_ANGLE)
    }))
    .map_err(|e| RunError::Setup(e.to_string()))?;
    sys.set_relative_courant(
        scene.integrator.courant_speed == grsph_io::scene::CourantSpeed::Relative,
    );
    let mut st = start.state;
    if let (Some(b), Some(seeds)) = (&inflow, &seeds) {
        for (a, s) in seeds.iter().enumerate() {
            sys.derived.h[a] = b.h_guess(&sys.metric, &s.x);
        }
    }
    if let Some(seeds) = seeds {
        init_fluid(&mut sys, &mut st, &seeds, start.t, scene)?;
    }
    if let (Some(b), Some(&nu0)) = (&mut inflow, sys.nu.first()) {
        b.set_nu(nu0);
    }
    // The entropy form's A: a restart's own (as the snapshot carries it), or else from the
    // primitives (the loop writes e from A at every step's start). Before a restart's guesses
    // are put back, since the latter runs a density pass.
    if start.entropy_given && sys.params.thermal == grsph_sph_gr::Thermal::Entropy {
        sys.check_entropy_form()
    } else {
        sys.init_entropy(start.t, &mut st)
    }
    .map_err(|e| RunError::Setup(e.to_string()))?;
    if let Some((h, p)) = start.guesses {
        sys.derived.h = h;
        sys.derived.p_guess = p;
        sys.forget_h_rates();
    }
    let first_step = start.step;
    let original = start.original.clone();
    let from = LoopStart {
        t: start.t,
        step: start.step,
        ids: start.ids,
        nu: sys.nu.clone(),
    };
    let block = (scene.integrator.time_bins > 0).then(|| BlockMemory {
        params: BlockParams {
            levels: scene.integrator.time_bins,
            leapfrog: LeapfrogParams::default(),
        },
        ..BlockMemory::default()
    });
    // A star's accretion radius, from the scene it was started with on a restart (whose
    // account the checkpoint carries).
    let star_scene = match &scene.particles {
        ParticlesSpec::FromSnapshot { .. } => original.as_ref(),
        _ => Some(scene),
    };
    let accretion = star_scene
        .and_then(|s| match &s.particles {
            ParticlesSpec::Star { orbit: Some(o), .. } => o.accretion_radius,
            _ => None,
        })
        .map(|radius| Accretion {
            radius,
            budget: start.budget.unwrap_or_default(),
        });
    let mut sim = FluidSim {
        sys,
        scene,
        inflow,
        leapfrog: LeapfrogMemory::default(),
        replay_from: start.leapfrog,
        block,
        accretion,
    };
    let summary = time_loop(scene, opts, passes, from, &mut sim, &mut st);
    // A star on an orbit: the debris's energies and fallback rate at the end.
    let tde_scene = match &scene.particles {
        ParticlesSpec::FromSnapshot { .. } => original.as_ref(),
        _ => Some(scene),
    };
    if let (Ok(s), Some(Ok(tde))) = (&summary, tde_scene.and_then(crate::tde::TdeRun::of)) {
        let d = &sim.sys.derived;
        let x: Vec<[f64; 3]> = (0..st.len())
            .map(|a| [st.x[0][a], st.x[1][a], st.x[2][a]])
            .collect();
        let v: Vec<[f64; 3]> = (0..st.len())
            .map(|a| [d.v_up[0][a], d.v_up[1][a], d.v_up[2][a]])
            .collect();
        let line = tde.write(&sim.sys.metric, s.time, &x, &v, &sim.sys.nu, &opts.out_dir)?;
        eprintln!("grsph: {line}");
    }
    if let (Some(b), Ok(s)) = (&sim.block, &summary) {
        // What individual steps did, against every particle stepping at the finest bin's pace
        // (the global step those bins stand in for, up to the bins' rounding).
        let t = &b.totals;
        eprintln!(
            "grsph: individual time steps: {} big steps, {} evaluations, {} particle updates \
             ({:.3} of one step for all at the finest bin's rate), {} woken by the limiter, \
             finest bin {} of {}",
            s.steps - first_step,
            t.evaluations,
            t.updates,
            t.updates as f64 / b.global_updates.max(1.0),
            t.woken,
            b.finest,
            b.params.levels
        );
    }
    summary
}

/// Individual time steps' memory between big steps.
#[derive(Default)]
struct BlockMemory {
    params: BlockParams,
    work: BlockWork<State>,
    /// The start time of the big step whose start-of-step h, N, Omega and dN/dt are kept
    /// below (a step repeated with halved dt starts from them again: the failed attempt
    /// overwrote some).
    start_t: Option<f64>,
    h: Vec<f64>,
    n_comp: Vec<f64>,
    omega: Vec<f64>,
    dn_dt: Vec<f64>,
    /// Totals over the run's big steps.
    totals: BlockStats,
    finest: u32,
    /// The particle updates one step for all at each big step's finest bin would have made.
    global_updates: f64,
}

/// The fluid as [`block_leapfrog`] sees it: [`BlockSystem`], recording its evaluations with
/// every particle active (a big step's last) for checkpoints, as [`Kdk`] does.
struct Blocked<'a, M: Metric, K: Kernel, E: Eos, Dm: DissipationModel, const D: usize> {
    inner: BlockSystem<'a, M, K, E, Dm, D>,
    mem: &'a mut LeapfrogMemory,
}

impl<M: Metric, K: Kernel, E: Eos, Dm: DissipationModel, const D: usize> grsph_integrate::Rhs<State>
    for Blocked<'_, M, K, E, Dm, D>
{
    type Error = grsph_sph_gr::SphError;
    fn eval(&mut self, t: f64, y: &State, dydt: &mut State) -> Result<(), Self::Error> {
        self.inner.eval(t, y, dydt)
    }
}

impl<M: Metric, K: Kernel, E: Eos, Dm: DissipationModel, const D: usize>
    grsph_integrate::DriftRhs<State> for Blocked<'_, M, K, E, Dm, D>
{
    fn drift_rates(&mut self, t: f64, y: &State, dydt: &mut State) -> Result<(), Self::Error> {
        self.inner.drift_rates(t, y, dydt)
    }
    fn velocity_depends_on_position(&self) -> bool {
        self.inner.velocity_depends_on_position()
    }
    fn after_drift(&mut self, y: &mut State) {
        self.inner.after_drift(y);
    }
    fn finish_step(&mut self, t: f64, y: &State) -> Result<(), Self::Error> {
        self.inner.finish_step(t, y)
    }
}

impl<M: Metric, K: Kernel, E: Eos, Dm: DissipationModel, const D: usize>
    grsph_integrate::BlockRhs<State> for Blocked<'_, M, K, E, Dm, D>
{
    fn eval_active(
        &mut self,
        t: f64,
        y: &State,
        active: &[bool],
        dydt: &mut State,
    ) -> Result<(), Self::Error> {
        if active.iter().all(|&a| a) {
            // A checkpoint after this big step repeats this evaluation from these guesses.
            let sys = &*self.inner.sys;
            self.mem.h_before = sys.predicted_h_active(t, active);
            self.mem.p_before.clone_from(&sys.derived.p_guess);
            self.mem.evaluated.clone_from(y);
        }
        self.inner.eval_active(t, y, active, dydt)
    }
    fn drift_rates_where(
        &mut self,
        t: f64,
        y: &State,
        mask: &[bool],
        dydt: &mut State,
    ) -> Result<(), Self::Error> {
        self.inner.drift_rates_where(t, y, mask, dydt)
    }
    fn particle_steps(&self, rates: &State, mask: &[bool], dt: &mut [f64]) {
        self.inner.particle_steps(rates, mask, dt);
    }
    fn for_each_neighbour(&self, a: usize, f: &mut dyn FnMut(usize)) {
        self.inner.for_each_neighbour(a, f);
    }
}

/// The fluid as the time loop drives it: the SPH system, its scene, and Michel's inflow
/// boundary where the scene has one.
struct FluidSim<'s, M: Metric, K: Kernel, E: Eos, Dm: DissipationModel, const D: usize> {
    sys: Sph<M, K, E, Dm, D>,
    scene: &'s Scene,
    inflow: Option<crate::michel::MichelInflow>,
    leapfrog: LeapfrogMemory,
    /// A checkpoint's record of the leapfrog's last evaluation, used once at the restart.
    replay_from: Option<grsph_io::LeapfrogReplay>,
    /// Individual time steps (`integrator.time_bins` > 0).
    block: Option<BlockMemory>,
    /// A star's accretion radius (`particles.orbit.accretion_radius`) and what crossed it.
    accretion: Option<Accretion>,
}

/// Particles inside a Boyer-Lindquist radius are removed between steps, their baryon number,
/// energy and angular momentum recorded.
struct Accretion {
    radius: f64,
    budget: grsph_io::BoundaryBudget,
}

impl Accretion {
    /// Removes the particles inside the radius; true if there were any.
    fn apply<M: Metric, K: Kernel, E: Eos, Dm: DissipationModel, const D: usize>(
        &mut self,
        sys: &mut Sph<M, K, E, Dm, D>,
        st: &mut State,
        ids: &mut Vec<u64>,
        nu: &mut Vec<f64>,
    ) -> Result<bool, RunError> {
        let n = st.len();
        let pos = |a: usize| [st.x[0][a], st.x[1][a], st.x[2][a]];
        let keep: Vec<bool> = (0..n)
            .map(|a| sys.metric.radial_coordinate(&pos(a)) >= self.radius)
            .collect();
        if keep.iter().all(|&k| k) {
            return Ok(false);
        }
        for a in (0..n).filter(|&a| !keep[a]) {
            let s = [st.s_dn[0][a], st.s_dn[1][a], st.s_dn[2][a]];
            self.budget.accreted.add(nu[a], st.e[a], pos(a), s);
        }
        sys.edit_particles(st, &keep, &State::zeros(0), &[], &[])
            .map_err(|e| RunError::Setup(e.to_string()))?;
        crate::michel::keep_rows(&keep, ids, nu);
        Ok(true)
    }
}

/// The one-evaluation leapfrog's memory between steps.
#[derive(Default)]
struct LeapfrogMemory {
    /// The start time of the step whose start-of-step density is kept below (a step repeated
    /// with halved dt starts from it again).
    start_t: Option<f64>,
    n_comp: Vec<f64>,
    dn_dt: Vec<f64>,
    density_time: f64,
    /// The state of the last full evaluation, (q_{n+1}, p*), and the h and pressure guesses
    /// it started from: a checkpoint stores them, so that a restart repeats that evaluation.
    evaluated: State,
    h_before: Vec<f64>,
    p_before: Vec<f64>,
}

/// The fluid as [`leapfrog_kdk`] sees it: [`Sph`]'s own [`DriftRhs`], with a full
/// right-hand side that records what it was evaluated at (for checkpoints).
struct Kdk<'a, M: Metric, K: Kernel, E: Eos, Dm: DissipationModel, const D: usize> {
    sys: &'a mut Sph<M, K, E, Dm, D>,
    mem: &'a mut LeapfrogMemory,
}

impl<M: Metric, K: Kernel, E: Eos, Dm: DissipationModel, const D: usize> grsph_integrate::Rhs<State>
    for Kdk<'_, M, K, E, Dm, D>
{
    type Error = grsph_sph_gr::SphError;
    fn eval(&mut self, t: f64, y: &State, dydt: &mut State) -> Result<(), Self::Error> {
        // The guesses recorded are the ones the evaluation starts from, after the prediction.
        self.sys.predict_h(t);
        self.mem.h_before.clone_from(&self.sys.derived.h);
        self.mem.p_before.clone_from(&self.sys.derived.p_guess);
        self.mem.evaluated.clone_from(y);
        self.sys.rhs(t, y, dydt)
    }
}

impl<M: Metric, K: Kernel, E: Eos, Dm: DissipationModel, const D: usize>
    grsph_integrate::DriftRhs<State> for Kdk<'_, M, K, E, Dm, D>
{
    fn drift_rates(&mut self, t: f64, y: &State, dydt: &mut State) -> Result<(), Self::Error> {
        self.sys.drift_rates(t, y, dydt)
    }
    fn velocity_depends_on_position(&self) -> bool {
        DriftRhs::velocity_depends_on_position(&*self.sys)
    }
    fn after_drift(&mut self, y: &mut State) {
        DriftRhs::after_drift(&mut *self.sys, y);
    }
    fn finish_step(&mut self, t: f64, y: &State) -> Result<(), Self::Error> {
        DriftRhs::finish_step(&mut *self.sys, t, y)
    }
}

impl<M: Metric, K: Kernel, E: Eos, Dm: DissipationModel, const D: usize> Simulation
    for FluidSim<'_, M, K, E, Dm, D>
{
    fn rhs(&mut self, t: f64, st: &State, rates: &mut State) -> Result<(), grsph_sph_gr::SphError> {
        self.sys.rhs(t, st, rates)
    }

    fn sync_energy(&self, t: f64, st: &mut State) -> Result<(), grsph_sph_gr::SphError> {
        self.sys.energy_from_entropy(t, st)
    }

    fn time_step(&self, rates: &State) -> f64 {
        let c = control(self.scene);
        match &self.block {
            // The fastest particle's own step, less a margin, times the largest power of two
            // (at most 2^levels) that the slowest particle's step and max_dt allow: the finest
            // bin is then a little below the fastest particle's own step. Without the margin,
            // a particle whose step falls by a per cent during the big step needs a bin twice
            // as fine, which doubles the evaluations for the rest of it.
            Some(b) => {
                let sys = &self.sys;
                let (lo, hi) = (0..sys.len())
                    .into_par_iter()
                    .map(|a| {
                        let dt = sys.particle_timestep(rates, &c, a);
                        (dt, dt)
                    })
                    .reduce(|| (f64::INFINITY, 0.0), |x, y| (x.0.min(y.0), x.1.max(y.1)));
                // (No margin where max_dt, not a particle, sets the fastest step.)
                let mut big = if lo < c.max_dt() { BIN_MARGIN * lo } else { lo };
                for _ in 0..b.params.levels {
                    if 2.0 * big > hi || 2.0 * big > c.max_dt() {
                        break;
                    }
                    big *= 2.0;
                }
                big
            }
            None => self.sys.timestep(rates, &c),
        }
    }

    fn step(
        &mut self,
        t: f64,
        dt: f64,
        st: &mut State,
        ws: &mut Workspace<State>,
        k0: &mut State,
    ) -> Result<bool, StepError<grsph_sph_gr::SphError>> {
        let kind = self.scene.integrator.kind;
        if let Some(b) = &mut self.block {
            let d = &mut self.sys.derived;
            if b.start_t == Some(t) {
                d.h.clone_from(&b.h);
                d.n_comp.clone_from(&b.n_comp);
                d.omega.clone_from(&b.omega);
                d.dn_dt.clone_from(&b.dn_dt);
                self.sys.synchronised_at(t);
            } else {
                b.h.clone_from(&d.h);
                b.n_comp.clone_from(&d.n_comp);
                b.omega.clone_from(&d.omega);
                b.dn_dt.clone_from(&d.dn_dt);
                b.start_t = Some(t);
            }
            let mut f = Blocked {
                inner: BlockSystem {
                    sys: &mut self.sys,
                    control: control(self.scene),
                },
                mem: &mut self.leapfrog,
            };
            let s = block_leapfrog(&mut f, t, dt, st, ws, &mut b.work, k0, &b.params)?;
            let tot = &mut b.totals;
            tot.evaluations += s.evaluations;
            tot.updates += s.updates;
            tot.woken += s.woken;
            b.finest = b.finest.max(s.finest);
            b.global_updates += st.len() as f64 * f64::from(s.finest).exp2();
            return Ok(true);
        }
        if kind == IntegratorKind::Leapfrog {
            // A repeated step (dt halved after a failure) must start from the density of the
            // step's start, which the failed attempt's evaluation overwrote.
            let lf = &mut self.leapfrog;
            let d = &mut self.sys.derived;
            if lf.start_t == Some(t) {
                d.n_comp.clone_from(&lf.n_comp);
                d.dn_dt.clone_from(&lf.dn_dt);
                self.sys.density_time = lf.density_time;
            } else {
                lf.n_comp.clone_from(&d.n_comp);
                lf.dn_dt.clone_from(&d.dn_dt);
                lf.density_time = self.sys.density_time;
                lf.start_t = Some(t);
            }
            let mut f = Kdk {
                sys: &mut self.sys,
                mem: &mut self.leapfrog,
            };
            leapfrog_kdk(&mut f, t, dt, st, ws, k0, &LeapfrogParams::default())?;
            return Ok(true);
        }
        // Viscosity acts only between approaching pairs, which defeats the implicit leapfrog
        // iteration: fluids use the explicit methods.
        integrate_step(kind, false, &mut self.sys, t, dt, st, ws, k0)?;
        self.sys.wrap_positions(st);
        Ok(false)
    }

    fn release_scratch(&mut self) {
        self.sys.release_scratch();
    }

    fn step_keeps_state_on_error(&self) -> bool {
        // SSP-RK2, SSP-RK3 and the one-evaluation leapfrog write `st` only after their last
        // evaluation (their docs; crates/integrate/tests/failure.rs); the individual steps
        // kick and drift it in place.
        self.block.is_none()
    }

    fn resume(
        &mut self,
        t: f64,
        st: &State,
        rates: &mut State,
    ) -> Result<bool, grsph_sph_gr::SphError> {
        let Some(r) = self.replay_from.take() else {
            return Ok(false);
        };
        let mut at = st.clone();
        for a in 0..st.len() {
            for k in 0..3 {
                at.s_dn[k][a] = r.s[a][k];
            }
            at.e[a] = r.e[a];
            at.alpha_av[a] = r.alpha_av[a];
        }
        if !r.entropy.is_empty() {
            at.entropy = r.entropy;
        }
        self.sys.derived.h = r.h_guess;
        self.sys.derived.p_guess = r.p_guess;
        // The recorded guesses were already predicted: no second prediction on top.
        self.sys.forget_h_rates();
        let mut f = Kdk {
            sys: &mut self.sys,
            mem: &mut self.leapfrog,
        };
        f.eval(t, &at, rates)?;
        f.finish_step(t, st)?;
        Ok(true)
    }

    fn replay(&self) -> Option<grsph_io::LeapfrogReplay> {
        let m = &self.leapfrog;
        let ev = &m.evaluated;
        (ev.len() == self.sys.len()).then(|| grsph_io::LeapfrogReplay {
            s: (0..ev.len())
                .map(|a| [ev.s_dn[0][a], ev.s_dn[1][a], ev.s_dn[2][a]])
                .collect(),
            e: ev.e.clone(),
            alpha_av: ev.alpha_av.clone(),
            h_guess: m.h_before.clone(),
            p_guess: m.p_before.clone(),
            entropy: if self.sys.params.thermal == grsph_sph_gr::Thermal::Entropy {
                ev.entropy.clone()
            } else {
                Vec::new()
            },
        })
    }

    fn guesses(&self, t: f64) -> (Vec<f64>, Vec<f64>) {
        // The h guesses as the evaluation at t will predict them: a restart then starts
        // its first evaluation from these, with no rates to predict from.
        (self.sys.predicted_h(t), self.sys.derived.p_guess.clone())
    }

    fn snapshot(&self, st: &State, _nu: &[f64], ids: &[u64]) -> Snapshot {
        let mut snap = fluid_snapshot(&self.sys, st);
        // A radial inflow's held shells and inner layer are boundary particles: marked so
        // that an analysis can leave them out (they are set to the exact solution). The
        // dynamics do not use this mask (the inflow overwrites them between steps), and a
        // restart rebuilds it from the ids.
        if let Some(b) = &self.inflow {
            snap.held = b.held_mask(st, ids);
        }
        snap
    }

    fn stats(&self, _t: f64, _st: &State) -> (f64, f64, u64) {
        let d = &self.sys.derived;
        let (lo, hi) = d
            .lorentz
            .iter()
            .fold((f64::INFINITY, 0.0f64), |(a, b), &w| (a.min(w), b.max(w)));
        (lo, hi, d.con2prim_iterations)
    }

    fn held(&self) -> &[bool] {
        self.sys.held()
    }

    fn gravitational_energy(&self) -> f64 {
        self.sys.gravitational_energy()
    }

    fn budget(&self) -> Option<grsph_io::BoundaryBudget> {
        match (&self.inflow, &self.accretion) {
            (Some(b), _) => Some(b.budget()),
            (None, Some(acc)) => Some(acc.budget),
            (None, None) => None,
        }
    }

    fn boundary(
        &mut self,
        t: f64,
        step_no: u64,
        st: &mut State,
        ids: &mut Vec<u64>,
        nu: &mut Vec<f64>,
    ) -> Result<Changed, RunError> {
        let mut changed = match &mut self.inflow {
            Some(b) => {
                if b.apply(&mut self.sys, t, st, ids, nu)? {
                    Changed::Count
                } else {
                    // The inflow overwrites its held shells every step: rates left by the
                    // step no longer belong to them.
                    Changed::Particles
                }
            }
            None => Changed::Nothing,
        };
        if let Some(acc) = &mut self.accretion
            && acc.apply(&mut self.sys, st, ids, nu)?
        {
            changed = Changed::Count;
        }
        // Keyed on the step number (not on the lists' history) so that a run restarted
        // from a checkpoint reorders on the same steps and stays bitwise identical.
        if step_no.is_multiple_of(REORDER_EVERY) {
            let perm = self.sys.reorder_morton(st);
            grsph_sph_gr::permute(perm, ids);
            grsph_sph_gr::permute(perm, nu);
            if changed == Changed::Nothing {
                changed = Changed::Particles;
            }
        }
        Ok(changed)
    }
}

/// Fluid particles are re-sorted along a Morton curve every this many steps (and the
/// candidate neighbour lists rebuilt): often enough that the memory order follows the flow,
/// rarely enough that the extra rebuild costs little.
pub(super) const REORDER_EVERY: u64 = 32;

/// The finest time bin's step as a fraction of the fastest particle's own step at a big step's
/// start (individual time steps).
const BIN_MARGIN: f64 = 0.8;

/// One step of the scene's integrator.
#[allow(clippy::too_many_arguments)]
pub(super) fn integrate_step<F: grsph_integrate::Rhs<State>>(
    kind: IntegratorKind,
    implicit_leapfrog: bool,
    f: &mut F,
    t: f64,
    dt: f64,
    st: &mut State,
    ws: &mut Workspace<State>,
    k0: &State,
) -> Result<(), StepError<F::Error>> {
    // k0 = f(t, st) was evaluated by the time loop (for dt and output): the first stage
    // reuses it instead of evaluating the same right-hand side again.
    match kind {
        IntegratorKind::SspRk2 => ssp_rk2_from(f, t, dt, st, ws, Some(k0)),
        IntegratorKind::SspRk3 => ssp_rk3_from(f, t, dt, st, ws, Some(k0)),
        IntegratorKind::Leapfrog => leapfrog_from(
            f,
            t,
            dt,
            st,
            ws,
            &LeapfrogParams {
                implicit: implicit_leapfrog,
                ..LeapfrogParams::default()
            },
            Some(k0),
        ),
    }
}

pub(super) fn control(scene: &Scene) -> TimestepControl {
    match scene.integrator.fixed_dt {
        Some(dt) => TimestepControl::Fixed(dt),
        None => TimestepControl::Adaptive {
            courant: scene.integrator.courant,
            accel: scene.integrator.accel,
            max: scene.integrator.max_dt,
        },
    }
}
