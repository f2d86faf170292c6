//! Individual (block) time steps for the one-evaluation kick-drift-kick leapfrog: particles in
//! power-of-two time bins, each kicked with its own step, all drifted together.
//!
//! A big step of length Δ is cut into ticks of Δ / 2^L (L = [`BlockParams::levels`]); a
//! particle in bin k steps by Δ / 2^k = 2^(L-k) ticks, from a tick that is a multiple of its
//! step (so every bin's steps end together at the big step's end). Per particle a, each of its
//! steps is the kick-drift-kick of [`crate::leapfrog_kdk`] with its own dt_a: the opening kick
//! p_a += dt_a/2 F_a; the trapezoidal drift x_end = x_start + dt_a/2 (v(x_start) + v(x_end))
//! with its half-step momenta, solved at the step's start for this particle alone (its velocity
//! depends on its own position, momenta and, in SPH, its density carried along its own rate:
//! [`BlockRhs::drift_rates_where`]); at the end of a's step the evaluation of the rates of the
//! particles whose steps end there (the *active* ones) at their predicted momenta, then their
//! closing kick. Between its step's ends a particle sits, for its neighbours' evaluations, on
//! the quadratic through x_start with slope v(x_start) at the start and v(x_end) at the end
//! (so at x_end at the end), an O(dt^3) position; its momenta are predicted,
//! p_half + (t - t_mid) F (t_mid the middle of its step); what else an inactive particle
//! carries (the SPH density) is the system's business ([`BlockRhs::eval_active`]). Each
//! particle's velocities are thus computed twice per own step (plus the drift's iterations on
//! a curved metric), never for the inactive ones.
//!
//! Bins follow each particle's own step ([`BlockRhs::particle_steps`]), chosen at the end of its
//! step: finer at once, coarser only where the new, longer step starts on a multiple of its
//! length. The limiter of Saitoh & Makino (2009, ApJ 697, L99) keeps every particle within one
//! bin of its neighbours ([`BlockRhs::for_each_neighbour`]): a particle whose neighbour moves
//! to a bin two or more finer is woken, its current step cut short to end at the first tick of
//! the finer bin's grid after the present one, and its half-step momenta corrected to the
//! shortened step (p_half += (dt_new - dt_old)/2 F_start; its drift so far used the old
//! half-step momenta, an O(dt^2) error in its position, as in the codes this follows: Phantom,
//! Price et al. 2018, PASA 35, e031, section 2.3.4; SWIFT); its drift starts again from where it
//! is, to the new end.
//!
//! With every particle in one bin the big step is [`crate::leapfrog_kdk`]'s step, bit for bit
//! (tested). Exact conservation is lost with several bins: a pair's forces are applied at
//! different times to its two members.

use crate::{DriftRhs, LeapfrogParams, SplitState, StepError, Workspace, fixed_point};

/// A state made of particles, each with positions and momenta, for [`block_leapfrog`].
pub trait ParticleState: SplitState {
    /// Number of particles.
    fn particles(&self) -> usize;
    /// Particle a's momenta += `w[a]` times rate's momenta of a, for every a with `w[a]` != 0
    /// (positions unchanged; a particle with `w[a]` = 0 is left exactly as it is).
    fn kick_each(&mut self, w: &[f64], rate: &Self);
    /// Copies every field of the particles with `mask[a]` from `src`.
    fn copy_where(&mut self, mask: &[bool], src: &Self);
    /// Particle a's positions += `w[a]` times rate's positions of a, for every a with `w[a]` != 0.
    fn drift_each(&mut self, w: &[f64], rate: &Self);
    /// Copies the positions of the particles with `mask[a]` from `src`.
    fn copy_positions_where(&mut self, mask: &[bool], src: &Self);
    /// For the particles with `mask[a]`: positions = base + `w1[a]` r1 + `w2[a]` r2 (each the
    /// positions of particle a; the rates' positions are velocities).
    #[allow(clippy::too_many_arguments)]
    fn set_positions_each(
        &mut self,
        mask: &[bool],
        base: &Self,
        w1: &[f64],
        r1: &Self,
        w2: &[f64],
        r2: &Self,
    );
    /// Largest absolute difference of the positions of the particles with `mask[a]`.
    fn position_diff_where(&self, mask: &[bool], other: &Self) -> f64;
}

/// A right-hand side that can evaluate the rates of some particles only, for
/// [`block_leapfrog`].
pub trait BlockRhs<S: ParticleState>: DriftRhs<S> {
    /// Writes into `dydt` the rates of the particles with `active[a]` at (t, y) (every row of
    /// `dydt` may be overwritten; only the active rows are used). `y` holds every particle's
    /// positions at t and momenta predicted to t.
    fn eval_active(
        &mut self,
        t: f64,
        y: &S,
        active: &[bool],
        dydt: &mut S,
    ) -> Result<(), Self::Error>;
    /// The position rates (velocities) of the particles with `mask[a]` at (t, y), into their
    /// rows of `dydt`'s positions (as [`DriftRhs::drift_rates`] for these particles alone).
    fn drift_rates_where(
        &mut self,
        t: f64,
        y: &S,
        mask: &[bool],
        dydt: &mut S,
    ) -> Result<(), Self::Error>;
    /// The step each particle with `mask[a]` allows, from its `rates` and what the last
    /// evaluation derived, into `dt[a]` (others untouched).
    fn particle_steps(&self, rates: &S, mask: &[bool], dt: &mut [f64]);
    /// Calls `f(b)` for every neighbour b of particle a (the particles whose forces on a, or
    /// a's on them, the last evaluation included; a itself may be among them).
    fn for_each_neighbour(&self, a: usize, f: &mut dyn FnMut(usize));
}

/// Settings of [`block_leapfrog`] (the default: one bin, the plain [`crate::leapfrog_kdk`]).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct BlockParams {
    /// Bins 0..=levels: the finest step is Δ / 2^levels (at most [`MAX_LEVELS`]).
    pub levels: u32,
    /// The drift's fixed-point iteration (as in [`crate::leapfrog_kdk`]).
    pub leapfrog: LeapfrogParams,
}

/// The most bins [`block_leapfrog`] takes: ticks are counted in 64-bit integers.
pub const MAX_LEVELS: u32 = 40;

/// What one big step did.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct BlockStats {
    /// Evaluations (one per active time).
    pub evaluations: u64,
    /// Particle updates: the active particles summed over the evaluations.
    pub updates: u64,
    /// Particles woken by the limiter.
    pub woken: u64,
    /// The finest bin used.
    pub finest: u32,
}

/// The bookkeeping of [`block_leapfrog`], reused across big steps.
pub struct BlockWork<S> {
    bins: Vec<u32>,
    start: Vec<u64>,
    len: Vec<u64>,
    active: Vec<bool>,
    w: Vec<f64>,
    dt: Vec<f64>,
    need: Vec<u32>,
    changed: Vec<usize>,
    /// Each particle's present drift: from tick `dstart`, `dlen` ticks long (its step, or
    /// what is left of it after a wake).
    dstart: Vec<u64>,
    dlen: Vec<u64>,
    /// Particles starting a drift, and one group of them (one end time).
    starting: Vec<bool>,
    group: Vec<bool>,
    ends: Vec<u64>,
    /// Weights: the drift groups' half steps, and the two of the positions between a drift's
    /// ends.
    wd: Vec<f64>,
    w1: Vec<f64>,
    w2: Vec<f64>,
    /// Working copies: the half-step state, the predicted state, the rates of an evaluation,
    /// every particle's current rates, and its drift's start positions, end positions and
    /// velocities at both ends.
    yh: Option<S>,
    pred: Option<S>,
    fresh: Option<S>,
    k: Option<S>,
    xs: Option<S>,
    xe: Option<S>,
    v0: Option<S>,
    v1: Option<S>,
    ya: Option<S>,
}

impl<S> Default for BlockWork<S> {
    fn default() -> Self {
        Self {
            bins: Vec::new(),
            start: Vec::new(),
            len: Vec::new(),
            active: Vec::new(),
            w: Vec::new(),
            dt: Vec::new(),
            need: Vec::new(),
            changed: Vec::new(),
            dstart: Vec::new(),
            dlen: Vec::new(),
            starting: Vec::new(),
            group: Vec::new(),
            ends: Vec::new(),
            wd: Vec::new(),
            w1: Vec::new(),
            w2: Vec::new(),
            yh: None,
            pred: None,
            fresh: None,
            k: None,
            xs: None,
            xe: None,
            v0: None,
            v1: None,
            ya: None,
        }
    }
}

impl<S> BlockWork<S> {
    /// Each particle's bin at the end of the last big step (its last step's, or the one the
    /// limiter woke it to).
    pub fn bins(&self) -> &[u32] {
        &self.bins
    }
}

/// The bin whose step Δ / 2^bin is the longest not above `dt` (0 if dt >= Δ), or None if even
/// bin `levels` is too long.
fn bin_for(dt: f64, big: f64, levels: u32) -> Option<u32> {
    let mut step = big;
    for b in 0..=levels {
        if step <= dt {
            return Some(b);
        }
        step *= 0.5;
    }
    None
}

/// One big step t -> t + big of the kick-drift-kick leapfrog with individual time steps (module
/// docs). `k` holds, on entry, the rates of every particle at (t, y) and on success the rates
/// at t + big, to be passed to the next big step; on error neither `y` nor `k` is changed.
/// A particle whose own step is below big / 2^levels fails the step with
/// [`StepError::StepTooShort`] (a shorter big step cures it).
#[allow(clippy::too_many_arguments)]
pub fn block_leapfrog<S: ParticleState, F: BlockRhs<S>>(
    f: &mut F,
    t: f64,
    big: f64,
    y: &mut S,
    ws: &mut Workspace<S>,
    work: &mut BlockWork<S>,
    k: &mut S,
    params: &BlockParams,
) -> Result<BlockStats, StepError<F::Error>> {
    let levels = params.levels.min(MAX_LEVELS);
    let n = y.particles();
    let ticks: u64 = 1 << levels;
    let unit = big / ticks as f64;
    let len_of = |b: u32| ticks >> b;
    let mut stats = BlockStats::default();
    let BlockWork {
        bins,
        start,
        len,
        active,
        w,
        dt,
        need,
        changed,
        dstart,
        dlen,
        starting,
        group,
        ends,
        wd,
        w1,
        w2,
        yh,
        pred,
        fresh,
        k: kk,
        xs,
        xe,
        v0,
        v1,
        ya,
    } = work;
    // Scratch shaped like y, made on first use and made again when the particle count has
    // changed since (boundaries that inject or accrete particles act between big steps).
    for s in [
        &mut *yh,
        &mut *pred,
        &mut *fresh,
        &mut *xs,
        &mut *xe,
        &mut *v0,
        &mut *v1,
        &mut *ya,
    ] {
        if s.as_ref().is_some_and(|s| s.particles() != n) {
            *s = None;
        }
    }
    if kk.as_ref().is_some_and(|s| s.particles() != k.particles()) {
        *kk = None;
    }
    let yh = yh.get_or_insert_with(|| y.clone());
    let pred = pred.get_or_insert_with(|| y.clone());
    let fresh = fresh.get_or_insert_with(|| y.clone());
    let kk = kk.get_or_insert_with(|| k.clone());
    let xs = xs.get_or_insert_with(|| y.clone());
    let xe = xe.get_or_insert_with(|| y.clone());
    let v0 = v0.get_or_insert_with(|| y.clone());
    let v1 = v1.get_or_insert_with(|| y.clone());
    let ya = ya.get_or_insert_with(|| y.clone());
    kk.clone_from(k);
    for v in [&mut *bins, &mut *need] {
        v.clear();
        v.resize(n, 0);
    }
    for v in [&mut *start, &mut *len, &mut *dstart, &mut *dlen] {
        v.clear();
        v.resize(n, 0);
    }
    for v in [&mut *active, &mut *starting, &mut *group] {
        v.clear();
        v.resize(n, true);
    }
    for v in [&mut *w, &mut *wd, &mut *w1, &mut *w2] {
        v.clear();
        v.resize(n, 0.0);
    }
    dt.clear();
    dt.resize(n, big);
    // The first bins: each particle's own, then the limiter.
    f.particle_steps(kk, active, dt);
    for a in 0..n {
        bins[a] = bin_for(dt[a], big, levels).ok_or(StepError::StepTooShort {
            particle: a,
            dt: dt[a],
            shortest: unit,
        })?;
    }
    limit(f, bins, active, need, changed, None);
    for a in 0..n {
        len[a] = len_of(bins[a]);
        dlen[a] = len[a];
        w[a] = 0.5 * len[a] as f64 * unit;
    }
    // Opening kicks, and every particle's drift.
    yh.clone_from(y);
    yh.kick_each(w, kk);
    let mut tick = 0u64;
    let iterate = f.velocity_depends_on_position();
    let mut dr = Drifts {
        ws,
        ya,
        xs,
        xe,
        v0,
        v1,
        starting,
        group,
        ends,
        w: wd,
        iterate,
        params: &params.leapfrog,
    };
    dr.start(f, t, unit, tick, yh, dstart, dlen)?;
    loop {
        let next = (0..n).map(|a| start[a] + len[a]).min().unwrap_or(ticks);
        let t1 = t + next as f64 * unit;
        // Every particle's position at t1: the end of its drift, or on the way there.
        let mut count = 0;
        for a in 0..n {
            active[a] = start[a] + len[a] == next;
            count += u64::from(active[a]);
            let s = (next - dstart[a]) as f64 * unit;
            let tau = dlen[a] as f64 * unit;
            let q = s * s / (2.0 * tau);
            w1[a] = s - q;
            w2[a] = q;
            dr.group[a] = dstart[a] + dlen[a] != next;
        }
        yh.set_positions_each(dr.group, dr.xs, w1, dr.v0, w2, dr.v1);
        for a in 0..n {
            dr.group[a] = !dr.group[a];
        }
        yh.copy_positions_where(dr.group, dr.xe);
        f.after_drift(yh);
        // Every particle's momenta predicted to t1; the active ones' rates there.
        for a in 0..n {
            w[a] = (next - start[a]) as f64 * unit - 0.5 * len[a] as f64 * unit;
        }
        pred.clone_from(yh);
        pred.kick_each(w, kk);
        f.eval_active(t1, pred, active, fresh)
            .map_err(StepError::Rhs)?;
        kk.copy_where(active, fresh);
        for a in 0..n {
            w[a] = if active[a] {
                0.5 * len[a] as f64 * unit
            } else {
                0.0
            };
        }
        yh.kick_each(w, kk);
        stats.evaluations += 1;
        stats.updates += count;
        tick = next;
        if tick == ticks {
            break;
        }
        // New bins for the active particles: their own step, no coarser than the present tick
        // allows (a step must start on a multiple of its length), then the limiter, which may
        // wake inactive ones (their corrections go into `w`).
        f.particle_steps(kk, active, dt);
        for a in 0..n {
            w[a] = 0.0;
            if !active[a] {
                continue;
            }
            let mut b = bin_for(dt[a], big, levels).ok_or(StepError::StepTooShort {
                particle: a,
                dt: dt[a],
                shortest: unit,
            })?;
            while !tick.is_multiple_of(len_of(b)) {
                b += 1;
            }
            bins[a] = b;
        }
        let wake = Wake {
            tick,
            ticks,
            unit,
            start,
            len,
            w,
        };
        stats.woken += limit(f, bins, active, need, changed, Some(wake));
        // Opening kicks of the active particles, with the woken ones' corrections; new drifts
        // for both (a woken particle's from where it is to its new end).
        for a in 0..n {
            let woken = !active[a] && start[a] + len[a] < dstart[a] + dlen[a];
            if active[a] {
                start[a] = tick;
                len[a] = len_of(bins[a]);
                w[a] = 0.5 * len[a] as f64 * unit;
            }
            if active[a] || woken {
                dstart[a] = tick;
                dlen[a] = start[a] + len[a] - tick;
            }
        }
        yh.kick_each(w, kk);
        dr.start(f, t, unit, tick, yh, dstart, dlen)?;
    }
    stats.finest = bins.iter().copied().max().unwrap_or(0);
    f.finish_step(t + big, yh).map_err(StepError::Rhs)?;
    y.clone_from(yh);
    core::mem::swap(k, kk);
    Ok(stats)
}

/// The drifts' working data: where each particle's drift starts and ends, its velocities
/// there, and scratch.
struct Drifts<'a, S> {
    ws: &'a mut Workspace<S>,
    ya: &'a mut S,
    xs: &'a mut S,
    xe: &'a mut S,
    v0: &'a mut S,
    v1: &'a mut S,
    starting: &'a mut Vec<bool>,
    group: &'a mut Vec<bool>,
    ends: &'a mut Vec<u64>,
    w: &'a mut Vec<f64>,
    iterate: bool,
    params: &'a LeapfrogParams,
}

impl<S: ParticleState> Drifts<'_, S> {
    /// Starts the drifts of the particles whose drift starts at `tick` (dstart == tick): from
    /// their positions in `yh` with its (half-step) momenta, to the end dstart + dlen, by the
    /// trapezoidal rule of `leapfrog_kdk` (iterated where the velocities depend on the
    /// positions), one group of equal end times at a time.
    #[allow(clippy::too_many_arguments)]
    fn start<F: BlockRhs<S>>(
        &mut self,
        f: &mut F,
        t: f64,
        unit: f64,
        tick: u64,
        yh: &S,
        dstart: &[u64],
        dlen: &[u64],
    ) -> Result<(), StepError<F::Error>> {
        let n = dstart.len();
        self.ends.clear();
        for a in 0..n {
            self.starting[a] = dstart[a] == tick;
            if self.starting[a] {
                self.ends.push(dstart[a] + dlen[a]);
            }
        }
        if self.ends.is_empty() {
            return Ok(());
        }
        self.ends.sort_unstable();
        self.ends.dedup();
        self.xs.copy_positions_where(self.starting, yh);
        f.drift_rates_where(t + tick as f64 * unit, yh, self.starting, &mut self.ws.k)
            .map_err(StepError::Rhs)?;
        self.v0.copy_positions_where(self.starting, &self.ws.k);
        for gi in 0..self.ends.len() {
            let end = self.ends[gi];
            let h = 0.5 * (end - tick) as f64 * unit;
            for a in 0..n {
                let on = self.starting[a] && dstart[a] + dlen[a] == end;
                self.group[a] = on;
                self.w[a] = if on { h } else { 0.0 };
            }
            let (g, w) = (&*self.group, &*self.w);
            // ya = (x + h v0, p_half), the fixed part; y2 the first iterate x + dt v0.
            self.ya.copy_where(g, yh);
            self.ya.drift_each(w, self.v0);
            let ws = &mut *self.ws;
            let y2 = ws.y2.get_or_insert_with(|| yh.clone());
            y2.copy_where(g, self.ya);
            y2.drift_each(w, self.v0);
            let (ya, next) = (&*self.ya, &mut ws.y1);
            let t_end = t + end as f64 * unit;
            let iterate = self.iterate;
            fixed_point("drift", self.params, || {
                f.drift_rates_where(t_end, y2, g, &mut ws.k)
                    .map_err(StepError::Rhs)?;
                next.copy_where(g, ya);
                next.drift_each(w, &ws.k);
                let change = next.position_diff_where(g, y2);
                core::mem::swap(next, y2);
                Ok(if iterate { change } else { 0.0 })
            })?;
            self.xe.copy_positions_where(g, y2);
            self.v1.copy_positions_where(g, &ws.k);
        }
        Ok(())
    }
}

/// The present tick, the step bookkeeping and the kick weights, for waking inactive particles.
struct Wake<'a> {
    tick: u64,
    /// Ticks per big step.
    ticks: u64,
    unit: f64,
    start: &'a [u64],
    len: &'a mut [u64],
    /// The woken particles' corrections of their half-step momenta are added here.
    w: &'a mut [f64],
}

/// The limiter: raises bins until no particle is more than one bin coarser than a neighbour.
/// Without `wake` (a big step's start, every particle synchronised) any particle may be raised.
/// With it, the active particles (whose new steps start now) are raised freely and an inactive
/// one is woken: its present step is cut to end at the first multiple of the new bin's length
/// after the present tick, and `wake.w` gets the correction (dt_new - dt_old) / 2 of its
/// half-step momenta. Rounds read the bins as the round before left them, so the result does
/// not depend on the order of the particles. Returns the number woken.
fn limit<S: ParticleState, F: BlockRhs<S>>(
    f: &F,
    bins: &mut [u32],
    active: &[bool],
    need: &mut [u32],
    changed: &mut Vec<usize>,
    mut wake: Option<Wake<'_>>,
) -> u64 {
    let n = bins.len();
    need.fill(0);
    changed.clear();
    // The active particles' bins are new: each takes its neighbours' into account, and passes
    // its own on to them.
    for a in 0..n {
        if active[a] {
            let mut m = 0;
            f.for_each_neighbour(a, &mut |b| m = m.max(bins[b].saturating_sub(1)));
            need[a] = need[a].max(m);
            changed.push(a);
        }
    }
    let mut woken = 0;
    while !changed.is_empty() {
        for &a in changed.iter() {
            let m = bins[a].saturating_sub(1);
            f.for_each_neighbour(a, &mut |c| need[c] = need[c].max(m));
        }
        changed.clear();
        for c in 0..n {
            if need[c] <= bins[c] {
                continue;
            }
            let b = need[c];
            match &mut wake {
                Some(wk) if !active[c] => {
                    let step = wk.ticks >> b;
                    let elapsed = wk.tick - wk.start[c];
                    let new_len = (elapsed / step + 1) * step;
                    if new_len < wk.len[c] {
                        wk.w[c] += 0.5 * (new_len as f64 - wk.len[c] as f64) * wk.unit;
                        wk.len[c] = new_len;
                    }
                    woken += 1;
                }
                _ => {}
            }
            bins[c] = b;
            changed.push(c);
        }
    }
    woken
}
