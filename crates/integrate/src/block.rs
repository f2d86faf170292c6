//! Individual (block) time steps for the one-evaluation kick-drift-kick leapfrog: particles in
//! power-of-two time bins, each kicked with its own step, all drifted together.
//!
//! A big step of length Δ is cut into ticks of Δ / 2^L (L = [`BlockParams::levels`]); a
//! particle in bin k steps by Δ / 2^k = 2^(L-k) ticks, from a tick that is a multiple of its
//! step (so every bin's steps end together at the big step's end). Per particle a, each of its
//! steps is the kick-drift-kick of [`crate::leapfrog_kdk`] with its own dt_a: the opening kick
//! p_a += dt_a/2 F_a, drifts of all particles from one active time to the next with each
//! particle's own half-step momenta, and at the end of a's step the evaluation of the rates of
//! the particles whose steps end there (the *active* ones) at their predicted momenta, then
//! their closing kick. The particles not active at an evaluation enter it as neighbours, with
//! their momenta predicted to that time, p_half + (t - t_mid) F (t_mid the middle of their
//! step); what else they carry (the SPH density) is the system's business
//! ([`BlockRhs::eval_active`]).
//!
//! Bins follow each particle's own step ([`BlockRhs::particle_steps`]), chosen at the end of its
//! step: finer at once, coarser only where the new, longer step starts on a multiple of its
//! length. The limiter of Saitoh & Makino (2009, ApJ 697, L99) keeps every particle within one
//! bin of its neighbours ([`BlockRhs::for_each_neighbour`]): a particle whose neighbour moves
//! to a bin two or more finer is woken, its current step cut short to end at the first tick of
//! the finer bin's grid after the present one, and its half-step momenta corrected to the
//! shortened step (p_half += (dt_new - dt_old)/2 F_start; its drift so far used the old half-step
//! momenta, an O(dt^2) error in its position, as in the codes this follows: Phantom, Price et al.
//! 2018, PASA 35, e031, section 2.3.4; SWIFT).
//!
//! With every particle in one bin the big step is [`crate::leapfrog_kdk`]'s step, bit for bit
//! (tested). Exact conservation is lost with several bins: a pair's forces are applied at
//! different times to its two members.

use crate::{DriftRhs, LeapfrogParams, SplitState, StepError, Workspace, fixed_point};

/// A state made of particles, each with positions and momenta, for [`block_leapfrog`].
pub trait ParticleState: SplitState {
    /// Number of particles.
    fn particles(&self) -> usize;
    /// Particle a's momenta += w[a] times rate's momenta of a, for every a with w[a] != 0
    /// (positions unchanged; a particle with w[a] = 0 is left exactly as it is).
    fn kick_each(&mut self, w: &[f64], rate: &Self);
    /// Copies every field of the particles with mask[a] from `src`.
    fn copy_where(&mut self, mask: &[bool], src: &Self);
}

/// A right-hand side that can evaluate the rates of some particles only, for
/// [`block_leapfrog`].
pub trait BlockRhs<S: ParticleState>: DriftRhs<S> {
    /// Writes into `dydt` the rates of the particles with active[a] at (t, y) (every row of
    /// `dydt` may be overwritten; only the active rows are used). `y` holds every particle's
    /// positions at t and momenta predicted to t.
    fn eval_active(
        &mut self,
        t: f64,
        y: &S,
        active: &[bool],
        dydt: &mut S,
    ) -> Result<(), Self::Error>;
    /// The step each particle with mask[a] allows, from its `rates` and what the last
    /// evaluation derived, into dt[a] (others untouched).
    fn particle_steps(&self, rates: &S, mask: &[bool], dt: &mut [f64]);
    /// Calls `f(b)` for every neighbour b of particle a (the particles whose forces on a, or
    /// a's on them, the last evaluation included; a itself may be among them).
    fn for_each_neighbour(&self, a: usize, f: &mut dyn FnMut(usize));
}

/// Settings of [`block_leapfrog`].
#[derive(Clone, Copy, Debug, PartialEq)]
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
    /// Working copies: the half-step state, the predicted state, the rates of an evaluation
    /// and every particle's current rates.
    yh: Option<S>,
    pred: Option<S>,
    fresh: Option<S>,
    k: Option<S>,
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
            yh: None,
            pred: None,
            fresh: None,
            k: None,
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
        yh,
        pred,
        fresh,
        k: kk,
    } = work;
    let yh = yh.get_or_insert_with(|| y.clone());
    let pred = pred.get_or_insert_with(|| y.clone());
    let fresh = fresh.get_or_insert_with(|| y.clone());
    let kk = kk.get_or_insert_with(|| k.clone());
    kk.clone_from(k);
    bins.clear();
    bins.resize(n, 0);
    start.clear();
    start.resize(n, 0);
    len.clear();
    active.clear();
    active.resize(n, true);
    w.clear();
    w.resize(n, 0.0);
    dt.clear();
    dt.resize(n, big);
    need.clear();
    need.resize(n, 0);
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
        len.push(len_of(bins[a]));
        w[a] = 0.5 * len[a] as f64 * unit;
    }
    // Opening kicks.
    yh.clone_from(y);
    yh.kick_each(w, kk);
    let mut tick = 0u64;
    let iterate = f.velocity_depends_on_position();
    loop {
        let next = (0..n).map(|a| start[a] + len[a]).min().unwrap_or(ticks);
        let (t0, t1) = (t + tick as f64 * unit, t + next as f64 * unit);
        let h = 0.5 * (next - tick) as f64 * unit;
        // The drift of every particle, as leapfrog_kdk's: trapezoidal with its half-step momenta.
        f.drift_rates(t0, yh, &mut ws.k).map_err(StepError::Rhs)?;
        ws.y1.clone_from(yh);
        ws.y1.drift(h, &ws.k);
        ws.y2.clone_from(&ws.y1);
        ws.y2.drift(h, &ws.k);
        let nextq = ws.y3.get_or_insert_with(|| y.clone());
        fixed_point("drift", &params.leapfrog, || {
            f.drift_rates(t1, &ws.y2, &mut ws.k)
                .map_err(StepError::Rhs)?;
            nextq.clone_from(&ws.y1);
            nextq.drift(h, &ws.k);
            let change = nextq.position_diff(&ws.y2);
            core::mem::swap(nextq, &mut ws.y2);
            Ok(if iterate { change } else { 0.0 })
        })?;
        f.after_drift(&mut ws.y2);
        core::mem::swap(yh, &mut ws.y2);
        // Every particle's momenta predicted to t1; the active ones' rates there.
        let mut count = 0;
        for a in 0..n {
            active[a] = start[a] + len[a] == next;
            count += u64::from(active[a]);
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
        // Opening kicks of the active particles, with the woken ones' corrections.
        for a in 0..n {
            if active[a] {
                start[a] = tick;
                len[a] = len_of(bins[a]);
                w[a] = 0.5 * len[a] as f64 * unit;
            }
        }
        yh.kick_each(w, kk);
    }
    stats.finest = bins.iter().copied().max().unwrap_or(0);
    f.finish_step(t + big, yh).map_err(StepError::Rhs)?;
    y.clone_from(yh);
    core::mem::swap(k, kk);
    Ok(stats)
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
