//! Evaluations for individual time steps (`grsph_integrate::block_leapfrog`): the rates of the
//! active particles only, each particle's own time step, and its neighbours for the bin
//! limiter.

use super::*;
use grsph_integrate::TimestepControl;

impl<M: Metric, K: Kernel, E: Eos, Dm: DissipationModel, const D: usize> Sph<M, K, E, Dm, D> {
    /// The rates of the particles with `active[a]` at time `t`, written into their rows of `out`
    /// (the other rows are overwritten with values not to be used). `state` holds every
    /// particle's position at t and its momenta predicted to t.
    ///
    /// The passes are those of [`Sph::rhs`], with these differences:
    /// - the density pass solves the h-N iteration of the active particles only; an inactive
    ///   one keeps h, N and Omega from its own last evaluation (as Phantom's individual steps
    ///   keep an inactive neighbour's density, Price et al. 2018, PASA 35, e031);
    /// - con2prim and the speeds run for every particle, so that an inactive neighbour enters
    ///   the pair terms with its pressure and velocity at its predicted momenta;
    /// - the pair loop sums over the active particles' neighbours only; an inactive particle
    ///   keeps its dN/dt;
    /// - an active particle's h iteration starts from its h carried along its own last density
    ///   rate from its own last evaluation ([`Sph::predicted_h`] per particle).
    ///
    /// With every particle active the rates are those of [`Sph::rhs`] from the same starting
    /// guesses. After [`Sph::reorder_morton`] or [`Sph::edit_particles`] the next evaluation
    /// must be [`Sph::rhs`] (the per-particle records do not follow the particles).
    pub fn rhs_active(
        &mut self,
        t: f64,
        state: &State,
        active: &[bool],
        out: &mut State,
    ) -> Result<(), SphError> {
        let n = self.len();
        if self.gravity.is_some() {
            return Err(SphError::Param {
                name: "self_gravity",
                value: 1.0,
                requirement: "individual time steps do not support self-gravity yet",
            });
        }
        if active.len() != n || state.len() != n {
            return Err(SphError::SizeMismatch {
                state: state.len().min(active.len()),
                particles: n,
            });
        }
        if self.density_times.len() != n {
            self.density_times.clear();
            self.density_times.resize(n, self.density_time);
        }
        self.predict_h_active(t, active);
        self.active.clear();
        self.active.extend_from_slice(active);
        let r = self.active_passes(t, state, out);
        self.active.clear();
        r
    }

    fn active_passes(&mut self, t: f64, state: &State, out: &mut State) -> Result<(), SphError> {
        if self.params.thermal == crate::Thermal::Entropy {
            self.check_entropy_form()?;
        }
        self.set_list_h(t);
        let r = self.density(state);
        self.list_h.clear();
        r?;
        for (ta, &on) in self.density_times.iter_mut().zip(&self.active) {
            if on {
                *ta = t;
            }
        }
        self.carry_inactive(t);
        self.mark_touched();
        let r = self.primitives(t, state, out);
        if r.is_ok() {
            if self.reconstructing() {
                self.gradients(state);
            }
            self.force_matrices();
            self.pair_forces(state, out);
            self.finish_rates(state, out);
        }
        self.put_back_inactive();
        self.touched.clear();
        r?;
        self.record_h_rates(t);
        Ok(())
    }

    /// The particles this evaluation reads: the active ones and every inactive one within
    /// the support of an active one, R max(h_a, h_b) at the carried h (with a margin of 1e-9
    /// of it, so that every pair the lane loop's own test finds inside is among them). The set
    /// depends on the positions and smoothing lengths alone, not on the candidate lists: a
    /// touched particle's con2prim results are stored (its pressure guess among them), so a
    /// set that followed the lists would make results depend on when they were rebuilt.
    fn mark_touched(&mut self) {
        let n = self.len();
        let mut touched = std::mem::take(&mut self.touched);
        touched.clear();
        touched.extend_from_slice(&self.active);
        if touched.iter().all(|&a| a) {
            touched.clear();
        } else {
            let h = &self.derived.h;
            for a in 0..n {
                if !self.active[a] {
                    continue;
                }
                let xa = &self.points[a];
                for b in self.neighbors.neighbors(a) {
                    let b = b as usize;
                    if touched[b] {
                        continue;
                    }
                    let sep = self.domain.separation(xa, &self.points[b]);
                    let r2: f64 = sep.iter().map(|c| c * c).sum();
                    let reach = (1.0 + 1e-9) * K::SUPPORT * h[a].max(h[b]);
                    if r2 < reach * reach {
                        touched[b] = true;
                    }
                }
            }
        }
        self.touched = touched;
    }

    /// Carries each inactive particle's h and N from its last density pass to `t` along its
    /// own density rate (N + (t - t_b) dN/dt, as the drift does, and h by
    /// [`Sph::predicted_h`]'s rule), so that the active particles' pair terms see them at t;
    /// their own values are kept to be put back.
    fn carry_inactive(&mut self, t: f64) {
        self.carried.clear();
        if self.active.iter().all(|&a| a) {
            return;
        }
        let rates_valid = self.h_rates.time.is_some() && self.h_rates.rate.len() == self.len();
        for a in 0..self.len() {
            if !self.active[a] {
                let d = &mut self.derived;
                self.carried.push((a as u32, d.h[a], d.n_comp[a]));
                let dt = t - self.density_times[a];
                d.n_comp[a] += dt * d.dn_dt[a];
                if rates_valid {
                    d.h[a] = carried_h::<D>(d.h[a], dt, self.h_rates.rate[a]);
                }
            }
        }
    }

    /// The h each inactive particle's list must cover at `t`: the larger of its own and the
    /// one [`Sph::carry_inactive`] will give it (so that the density pass checks, and a
    /// rebuild covers, the support the pair loop will test).
    fn set_list_h(&mut self, t: f64) {
        let mut list_h = std::mem::take(&mut self.list_h);
        list_h.clear();
        let rates_valid = self.h_rates.time.is_some() && self.h_rates.rate.len() == self.len();
        for (a, &h) in self.derived.h.iter().enumerate() {
            let c = if rates_valid && !self.active[a] {
                carried_h::<D>(h, t - self.density_times[a], self.h_rates.rate[a])
            } else {
                h
            };
            list_h.push(c.max(h));
        }
        self.list_h = list_h;
    }

    fn put_back_inactive(&mut self) {
        for &(a, h, n) in &self.carried {
            self.derived.h[a as usize] = h;
            self.derived.n_comp[a as usize] = n;
        }
        self.carried.clear();
    }

    /// The smoothing lengths the next [`Sph::rhs_active`] at `t` starts the active particles'
    /// h-N iterations from (the others' h as they are): each carried from its own last
    /// evaluation along its own density rate, as [`Sph::predicted_h`] does for all at once.
    pub fn predicted_h_active(&self, t: f64, active: &[bool]) -> Vec<f64> {
        let mut h = self.derived.h.clone();
        self.apply_active_prediction(t, active, &mut h);
        h
    }

    fn predict_h_active(&mut self, t: f64, active: &[bool]) {
        let mut h = std::mem::take(&mut self.derived.h);
        self.apply_active_prediction(t, active, &mut h);
        self.derived.h = h;
    }

    fn apply_active_prediction(&self, t: f64, active: &[bool], h: &mut [f64]) {
        let r = &self.h_rates;
        if r.time.is_none() || r.rate.len() != h.len() || active.len() != h.len() {
            return;
        }
        for a in 0..h.len() {
            if active[a] {
                let t_a = self
                    .density_times
                    .get(a)
                    .copied()
                    .unwrap_or(self.density_time);
                predict_one(&mut h[a], -(t - t_a) / D as f64, r.rate[a]);
            }
        }
    }

    /// Declares every particle's last density pass to be at `t` (per-particle times dropped,
    /// the density rates recorded again from `derived`): for a caller that has put back h, N,
    /// Omega and dN/dt as a synchronised evaluation at t left them (a big step of individual
    /// time steps repeated after a failure).
    pub fn synchronised_at(&mut self, t: f64) {
        self.density_times.clear();
        self.density_time = t;
        self.record_h_rates(t);
    }

    /// Particle a's own time step under `control` after an evaluation that gave it `rates`:
    /// [`Sph::timestep`]'s criteria for this particle alone (so the smallest of them over the
    /// particles is the global step). A cold particle ahead of a shock is kept in step by the
    /// bin limiter, within one bin of its neighbours, not by this.
    pub fn particle_timestep(&self, rates: &State, control: &TimestepControl, a: usize) -> f64 {
        let d = &self.derived;
        let s2: f64 = (0..3).map(|k| rates.s_dn[k][a] * rates.s_dn[k][a]).sum();
        let speed = if self.relative_courant {
            self.courant_signal_speed(a)
        } else {
            d.v_char[a]
        };
        control.dt_by(1, |_| {
            (d.h[a], speed, s2.sqrt() / (d.enthalpy[a] * d.theta[a]))
        })
    }

    /// Calls `f(b)` for each b != a within the kernel support of a or of b,
    /// |r_ab| < R max(h_a, h_b), at the positions of the last density pass: the pairs the last
    /// evaluation's sums could include.
    pub fn for_each_neighbour(&self, a: usize, f: &mut dyn FnMut(usize)) {
        let d = &self.derived;
        let (Some(xa), true) = (self.points.get(a), a < self.neighbors.len()) else {
            return;
        };
        for b in self.neighbors.neighbors(a) {
            let b = b as usize;
            if b == a {
                continue;
            }
            let sep = self.domain.separation(xa, &self.points[b]);
            let r2: f64 = sep.iter().map(|c| c * c).sum();
            let reach = K::SUPPORT * d.h[a].max(d.h[b]);
            if r2 < reach * reach {
                f(b);
            }
        }
    }
}

/// The fluid as `grsph_integrate::block_leapfrog` sees it: [`Sph`]'s evaluations for some
/// particles, each particle's step under `control`, and its neighbours for the limiter.
pub struct BlockSystem<'a, M, K, E, Dm, const D: usize> {
    /// The system.
    pub sys: &'a mut Sph<M, K, E, Dm, D>,
    /// The time-step control each particle's step follows.
    pub control: TimestepControl,
}

impl<M: Metric, K: Kernel, E: Eos, Dm: DissipationModel, const D: usize> grsph_integrate::Rhs<State>
    for BlockSystem<'_, M, K, E, Dm, D>
{
    type Error = SphError;
    fn eval(&mut self, t: f64, y: &State, dydt: &mut State) -> Result<(), SphError> {
        self.sys.rhs(t, y, dydt)
    }
}

impl<M: Metric, K: Kernel, E: Eos, Dm: DissipationModel, const D: usize>
    grsph_integrate::DriftRhs<State> for BlockSystem<'_, M, K, E, Dm, D>
{
    fn drift_rates(&mut self, t: f64, y: &State, dydt: &mut State) -> Result<(), SphError> {
        self.sys.drift_rates(t, y, dydt)
    }
    fn velocity_depends_on_position(&self) -> bool {
        grsph_integrate::DriftRhs::velocity_depends_on_position(&*self.sys)
    }
    fn after_drift(&mut self, y: &mut State) {
        self.sys.wrap_positions(y);
    }
    fn finish_step(&mut self, t: f64, y: &State) -> Result<(), SphError> {
        grsph_integrate::DriftRhs::finish_step(&mut *self.sys, t, y)
    }
}

impl<M: Metric, K: Kernel, E: Eos, Dm: DissipationModel, const D: usize>
    grsph_integrate::BlockRhs<State> for BlockSystem<'_, M, K, E, Dm, D>
{
    fn eval_active(
        &mut self,
        t: f64,
        y: &State,
        active: &[bool],
        dydt: &mut State,
    ) -> Result<(), SphError> {
        self.sys.rhs_active(t, y, active, dydt)
    }
    fn drift_rates_where(
        &mut self,
        t: f64,
        y: &State,
        mask: &[bool],
        dydt: &mut State,
    ) -> Result<(), SphError> {
        self.sys.drift_rates_where(t, y, mask, dydt)
    }
    fn particle_steps(&self, rates: &State, mask: &[bool], dt: &mut [f64]) {
        let (sys, control) = (&*self.sys, &self.control);
        dt.par_iter_mut().enumerate().for_each(|(a, dt)| {
            if mask[a] {
                *dt = sys.particle_timestep(rates, control, a);
            }
        });
    }
    fn for_each_neighbour(&self, a: usize, f: &mut dyn FnMut(usize)) {
        self.sys.for_each_neighbour(a, f);
    }
}

/// An inactive particle's h carried over `dt` along its density rate `rate` = d ln N / dt
/// ([`Sph::predicted_h`]'s rule, h ~ N^(-1/D)): the h its list must cover and the pair loop
/// reads.
fn carried_h<const D: usize>(h: f64, dt: f64, rate: f64) -> f64 {
    let mut c = h;
    predict_one(&mut c, -dt / D as f64, rate);
    c
}
