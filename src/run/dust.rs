//! Dust (test particles on geodesics): the start from explicit particles and orbits, and the run.

use super::*;

/// The initial state of listed geodesics and circular/eccentric orbits, each checked against
/// the spacetime (inside a horizon, not timelike, no finite energy); errors name the scene
/// entry (`particles.list[i]`, `particles.orbits[i]`).
pub(super) fn geodesic_start<M: Metric>(
    metric: &M,
    scene: &Scene,
    list: &[grsph_io::scene::GeodesicSpec],
    orbits: &[grsph_io::scene::OrbitSpec],
) -> Result<Start, RunError> {
    let mut xs: Vec<([f64; 3], [f64; 3])> = list.iter().map(|g| (g.x, g.u)).collect();
    for (i, o) in orbits.iter().enumerate() {
        xs.push(
            orbit_initial(&scene.spacetime, metric, o.radius, o.sense, o.omega_factor)
                .map_err(|e| RunError::Setup(format!("particles.orbits[{i}]: {e}")))?,
        );
    }
    let n = xs.len();
    let mut state = State::zeros(n);
    for (a, (x, u)) in xs.iter().enumerate() {
        // Errors name the scene entry the particle comes from.
        let key = if a < list.len() {
            format!("particles.list[{a}]")
        } else {
            format!("particles.orbits[{}]", a - list.len())
        };
        let ev = [0.0, x[0], x[1], x[2]];
        check_particle(metric, &ev, a).map_err(|e| RunError::Setup(format!("{key}: {e}")))?;
        for k in 0..3 {
            state.x[k][a] = x[k];
            state.s_dn[k][a] = u[k];
        }
        state.e[a] = dust_energy(metric, &ev, u);
        if !state.e[a].is_finite() {
            return Err(RunError::Setup(format!(
                "{key}: u = {u:?} gives no finite energy at x = {x:?} (e = {})",
                state.e[a]
            )));
        }
    }
    Ok(Start {
        t: 0.0,
        step: 0,
        state,
        nu: vec![1.0; n],
        ids: (0..n as u64).collect(),
        held: Vec::new(),
        budget: None,
        original: None,
        guesses: None,
        leapfrog: None,
        entropy_given: false,
    })
}

/// Checks a dust scene's listed particles and orbits against its spacetime without running
/// it (`grsph check`): the same errors as the run's set-up.
pub fn check_geodesics(scene: &Scene) -> Result<(), RunError> {
    let ParticlesSpec::Geodesics { list, orbits } = &scene.particles else {
        return Ok(());
    };
    match scene.spacetime {
        SpacetimeSpec::Minkowski => geodesic_start(&Minkowski, scene, list, orbits),
        SpacetimeSpec::Flrw { t0, exponent } => geodesic_start(
            &Flrw::new(t0, exponent).map_err(param)?,
            scene,
            list,
            orbits,
        ),
        SpacetimeSpec::SchwarzschildIsotropic { mass } => geodesic_start(
            &SchwarzschildIsotropic::new(mass).map_err(param)?,
            scene,
            list,
            orbits,
        ),
        SpacetimeSpec::KerrSchild { mass, spin } => geodesic_start(
            &KerrSchild::new(mass, spin).map_err(param)?,
            scene,
            list,
            orbits,
        ),
        SpacetimeSpec::KerrBoyerLindquist { mass, spin } => geodesic_start(
            &KerrBoyerLindquist::new(mass, spin).map_err(param)?,
            scene,
            list,
            orbits,
        ),
    }
    .map(|_| ())
}

/// Dust: geodesic motion only, no neighbour search and no pair loop.
pub(super) fn run_dust<M: Metric>(
    metric: M,
    scene: &Scene,
    opts: &RunOptions,
) -> Result<RunSummary, RunError> {
    let passes = ActivePasses {
        gravity: !M::IS_FLAT,
        dtg: !M::IS_STATIC,
        ..ActivePasses::default()
    };
    let start = match &scene.particles {
        ParticlesSpec::FromSnapshot { path } => from_snapshot(scene, path)?,
        ParticlesSpec::Geodesics { list, orbits } => geodesic_start(&metric, scene, list, orbits)?,
        _ => unreachable!("validated: dust needs geodesics or a snapshot"),
    };
    let mut st = start.state;
    let from = LoopStart {
        t: start.t,
        step: start.step,
        ids: start.ids,
        nu: start.nu,
    };
    let mut sim = DustSim {
        sys: Geodesics { metric },
        scene,
        count: st.len(),
    };
    time_loop(scene, opts, passes, from, &mut sim, &mut st)
}

/// Dust as the time loop drives it: geodesics of the scene's spacetime.
struct DustSim<'s, M> {
    sys: Geodesics<M>,
    scene: &'s Scene,
    /// The particle count (dust particles are never added or removed).
    count: usize,
}

impl<M: Metric> Simulation for DustSim<'_, M> {
    fn rhs(&mut self, t: f64, st: &State, rates: &mut State) -> Result<(), grsph_sph_gr::SphError> {
        self.sys.rhs(t, st, rates)
    }

    fn time_step(&self, _rates: &State) -> f64 {
        let it = &self.scene.integrator;
        it.fixed_dt.unwrap_or(it.max_dt)
    }

    fn step(
        &mut self,
        t: f64,
        dt: f64,
        st: &mut State,
        ws: &mut Workspace<State>,
        k0: &mut State,
    ) -> Result<bool, StepError<grsph_sph_gr::SphError>> {
        // Geodesic forces are smooth in the momenta: the implicit, symmetric leapfrog applies.
        let kind = self.scene.integrator.kind;
        integrate_step(kind, true, &mut self.sys, t, dt, st, ws, k0)?;
        Ok(false)
    }

    fn guesses(&self, _t: f64) -> (Vec<f64>, Vec<f64>) {
        // Dust has no solver guesses; checkpoints carry zeros so that they stay restartable.
        (vec![0.0; self.count], vec![0.0; self.count])
    }

    fn snapshot(&self, st: &State, nu: &[f64], _ids: &[u64]) -> Snapshot {
        let n = st.len();
        Snapshot {
            x: (0..n)
                .map(|a| [st.x[0][a], st.x[1][a], st.x[2][a]])
                .collect(),
            v: vec![[0.0; 3]; n],
            s: (0..n)
                .map(|a| [st.s_dn[0][a], st.s_dn[1][a], st.s_dn[2][a]])
                .collect(),
            nu: nu.to_vec(),
            n_comp: vec![0.0; n],
            n: vec![0.0; n],
            u: vec![0.0; n],
            p: vec![0.0; n],
            h: vec![0.0; n],
            e: st.e.clone(),
            theta: vec![0.0; n],
            alpha_av: vec![0.0; n],
            ..Snapshot::default()
        }
    }

    fn stats(&self, t: f64, st: &State) -> (f64, f64, u64) {
        let (mut lo, mut hi) = (f64::INFINITY, 0.0f64);
        for a in 0..st.len() {
            let split = self
                .sys
                .metric
                .split(&[t, st.x[0][a], st.x[1][a], st.x[2][a]]);
            let s = [st.s_dn[0][a], st.s_dn[1][a], st.s_dn[2][a]];
            let (w, _) = grsph_sph_gr::dust_lorentz(&split.gamma_up, &s);
            lo = lo.min(w);
            hi = hi.max(w);
        }
        (lo, hi, 0)
    }

    fn held(&self) -> &[bool] {
        &[]
    }

    fn boundary(
        &mut self,
        _t: f64,
        _step_no: u64,
        _st: &mut State,
        _ids: &mut Vec<u64>,
        _nu: &mut Vec<f64>,
    ) -> Result<Changed, RunError> {
        // Test particles are never added or removed.
        Ok(Changed::Nothing)
    }
}

/// e = v^i S_i + alpha / W for dust (eq. 32 with u = 0, h = 1), W = sqrt(1 + gamma^ij S_i S_j).
pub(super) fn dust_energy<M: Metric>(metric: &M, ev: &[f64; 4], s: &[f64; 3]) -> f64 {
    let split = metric.split(ev);
    let (w, s_up) = grsph_sph_gr::dust_lorentz(&split.gamma_up, s);
    let vs: f64 = (0..3)
        .map(|i| (split.alpha * s_up[i] / w - split.beta_up[i]) * s[i])
        .sum();
    vs + split.alpha / w
}

/// Position on +x and covariant velocity U_i of an equatorial orbit of Boyer-Lindquist (areal)
/// radius r with angular velocity omega_factor times the circular one (Bardeen, Press &
/// Teukolsky 1972, eq. 2.16): u^mu = u^t (1, 0, Omega x0, 0), U_i = g_{i mu} u^mu.
pub(super) fn orbit_initial<M: Metric>(
    spec: &SpacetimeSpec,
    metric: &M,
    r: f64,
    sense: Sense,
    factor: f64,
) -> Result<([f64; 3], [f64; 3]), RunError> {
    let (m, a, x0) = match *spec {
        SpacetimeSpec::KerrSchild { mass, spin }
        | SpacetimeSpec::KerrBoyerLindquist { mass, spin } => {
            (mass, spin, (r * r + spin * spin).sqrt())
        }
        SpacetimeSpec::SchwarzschildIsotropic { mass } => {
            let iso = SchwarzschildIsotropic::new(mass).map_err(param)?;
            (mass, 0.0, iso.isotropic_radius(r))
        }
        _ => return Err(RunError::Setup("orbits need a black-hole spacetime".into())),
    };
    let sense = match sense {
        Sense::Prograde => OrbitSense::Prograde,
        Sense::Retrograde => OrbitSense::Retrograde,
    };
    let omega = factor * kerr_circular_omega(m, a, r, sense);
    let ev = [0.0, x0, 0.0, 0.0];
    let g = metric.g_dn(&ev);
    let vy = omega * x0;
    let norm = -(g[0][0] + 2.0 * vy * g[0][2] + vy * vy * g[2][2]);
    if !(norm > 0.0) {
        return Err(RunError::Setup(format!(
            "orbit at r = {r}: Omega = {omega} is not timelike there"
        )));
    }
    let ut = 1.0 / norm.sqrt();
    let u_up = [ut, 0.0, ut * vy, 0.0];
    let u_dn: [f64; 3] = core::array::from_fn(|i| (0..4).map(|mu| g[i + 1][mu] * u_up[mu]).sum());
    Ok(([x0, 0.0, 0.0], u_dn))
}
