//! The density pass: the h-N iteration with grad-h terms (eqs. 14, 15, 18) and the candidate
//! neighbour lists it reads, rebuilt only when some particle has moved too far.

use super::*;

impl<M: Metric, K: Kernel, E: Eos, Dm: DissipationModel, const D: usize> Sph<M, K, E, Dm, D> {
    /// Solves eqs. (14) and (15) together for each particle's h and N and computes Omega (18).
    ///
    /// The sums run over cached candidate lists (`self.neighbors`): for each a, every b with
    /// |r_ab| < max(C_a, C_b) at the positions of the last rebuild, where the reach is
    /// C_a = (1 + 2^k_a skin) R h_a (k_a the particle's skin level, 0 to 3, raised where a
    /// particle's list fails before the others'). They stay complete (every b with
    /// |r_ab| < max(R h_a, R h_b) is listed) while R h_a + d_a + d_max <= C_a for every a, d_a being a's displacement since
    /// the rebuild and d_max the largest. Where that fails for a few particles (at most an
    /// eighth), only their rows are searched again and the others' reaches shrink to stay valid
    /// ([`Sph::rebuild_rows`]); otherwise all lists are rebuilt. Kernel terms of listed pairs
    /// beyond both supports are exactly zero and the lists are sorted, so every sum is bitwise
    /// the one over the exact neighbours, whichever lists were rebuilt when.
    pub fn density(&mut self, state: &State) -> Result<(), SphError> {
        let n = self.len();
        if state.len() != n {
            return Err(SphError::SizeMismatch {
                state: state.len(),
                particles: n,
            });
        }
        self.resize_derived(n);
        self.points.clear();
        for a in 0..n {
            let mut p: [f64; D] = core::array::from_fn(|k| state.x[k][a]);
            self.domain.wrap(&mut p);
            self.points.push(p);
        }
        crate::passes::bump(|c| c.density += 1);
        let mut work = std::mem::take(&mut self.h_work.0);
        work.clear();
        work.extend(self.derived.h.iter().map(|&h| HSolution::start(h)));
        // With individual time steps, the inactive particles keep their h, N and Omega (the
        // h iteration treats them as solved).
        if !self.active.is_empty() {
            let d = &self.derived;
            for (a, slot) in work.iter_mut().enumerate() {
                if !self.active[a] {
                    *slot = HSolution::kept(d.h[a], d.n_comp[a], d.omega[a]);
                }
            }
        }
        let result = self.density_into(&mut work);
        self.h_work.0 = work;
        result
    }

    pub(super) fn density_into(&mut self, work: &mut [HSolution]) -> Result<(), SphError> {
        let n = self.len();
        let support = K::SUPPORT;
        let mut rebuilt = 0;
        let mut rows_rebuilt = false;
        // After a full rebuild in this call (the start-up build, from guessed h), the lists of
        // the particles that converged may be left with almost no margin: partial rebuilds
        // would then follow one or two rows at a time in every later step. Such a call
        // rebuilds all lists again.
        let mut full_this_call = false;
        for attempt in 0..16 {
            let mut fresh = std::mem::take(&mut rows_rebuilt);
            if !self.cache.valid_for(n) {
                full_this_call = true;
                // Each further rebuild within one call widens the reach by 1.25: a root far
                // above the previous h (start-up guesses, skin 0) is then reached in a few.
                self.rebuild_candidates(1.25f64.powi(rebuilt))?;
                rebuilt += 1;
                fresh = true;
            }
            let d_max = self.cache.displacements(&self.points, &self.domain);
            let this = &*self;
            // After a rebuild that some particles asked for, the others keep their roots: a
            // converged iteration's sums ran over its exact support sets, so solving it again
            // on the new lists would only repeat it, bit for bit. The ones that asked start
            // again from their own first guess, so that every particle's iterates (and root)
            // are the same whenever the lists happen to be rebuilt.
            work.par_iter_mut().enumerate().for_each(|(a, slot)| {
                if slot.status == HStatus::Converged {
                    slot.iterations = 0;
                } else {
                    *slot = this.solve_h(a, d_max, slot.guess);
                }
            });
            let (solves, iterations) = work
                .iter()
                .filter(|s| s.iterations > 0)
                .fold((0, 0), |(s, i), sol| (s + 1, i + u64::from(sol.iterations)));
            crate::passes::bump(|c| {
                c.h_solves += solves;
                c.h_iterations += iterations;
            });
            // Grow the reach of the particles whose iteration left their lists, or whose lists
            // no longer cover R h_a after the displacement (with individual time steps, also
            // the inactive ones whose lists no longer cover the h they will be carried to).
            let mut grow = false;
            for (a, sol) in work.iter().enumerate() {
                match sol.status {
                    HStatus::Converged | HStatus::NeedReach | HStatus::Pending => {
                        grow |= self.list_fails(a, sol, d_max);
                    }
                    HStatus::NoRoot => {
                        return Err(SphError::Density {
                            particle: a,
                            h: sol.h,
                            reason: "no smoothing length satisfies h = eta (nu / N)^(1/D)",
                        });
                    }
                }
            }
            if grow {
                if fresh && self.cache.capped {
                    let a = work
                        .iter()
                        .position(|s| s.status == HStatus::NeedReach)
                        .unwrap_or(0);
                    return Err(SphError::Density {
                        particle: a,
                        h: work[a].h,
                        reason: "the smoothing length would exceed half the periodic box",
                    });
                }
                if attempt == 15 {
                    break;
                }
                // Rebuild around the best h known for every particle: the roots found and,
                // for the others, where their iteration left the lists.
                for (a, sol) in work.iter().enumerate() {
                    self.derived.h[a] = sol.h;
                }
                // Only the lists that no longer hold, where they are few; all of them
                // otherwise.
                let redo: Vec<bool> = work
                    .iter()
                    .enumerate()
                    .map(|(a, sol)| self.list_fails(a, sol, d_max))
                    .collect();
                if !full_this_call && self.rows_fit(&redo) {
                    self.rebuild_rows(&redo, 1.25f64.powi(rebuilt))?;
                    rebuilt += 1;
                    rows_rebuilt = true;
                } else {
                    // Skins adapt where some particles outrun the rest (a third or fewer
                    // fail); where most fail together (a box of random motion) the skin
                    // was simply spent by all, and raising the failed ones' only broke the
                    // next rebuild into costly partial ones (measured: 17.1 -> 23.4 us per
                    // particle-step in profile_step).
                    if !full_this_call && 3 * redo.iter().filter(|&&r| r).count() <= n {
                        self.cache.raise_row_skins(&redo);
                    }
                    self.cache.invalidate();
                }
                continue;
            }
            for (a, sol) in work.iter().enumerate() {
                self.derived.h[a] = sol.h;
                self.derived.n_comp[a] = sol.n_comp;
                self.derived.omega[a] = sol.omega;
            }
            let _ = support;
            return Ok(());
        }
        // The first particle still unsolved: typically one whose h kept growing because it
        // has too few others around it (an isolated particle's own contribution scales with h
        // exactly as eta^D nu / h^D does, so alone it has no root).
        let a = work
            .iter()
            .position(|s| s.status != HStatus::Converged)
            .unwrap_or(0);
        Err(SphError::Density {
            particle: a,
            h: work.get(a).map_or(0.0, |s| s.h),
            reason: "the candidate lists could not be made to cover the smoothing length in 16 \
                     rebuilds: h keeps growing, as for a particle with too few others nearby \
                     (an isolated particle has no root of h = eta (nu / N)^(1/D))",
        })
    }

    /// Whether a rebuild may search only the rows of the particles whose lists no longer
    /// hold (the default) or always rebuilds every list. Results are the same either way
    /// (tested); for measuring what the partial rebuilds save.
    pub fn set_partial_rebuilds(&mut self, on: bool) {
        self.partial_rebuilds = on;
    }

    /// Frees the scratch that the passes keep between evaluations (the pair loop's packed
    /// records and positions, 184 bytes per particle in 3D on a flat metric with the full
    /// dissipation, 280 on a curved one; the h-N iteration's solutions; the leapfrog's closing
    /// scratch state), to be remade by the next evaluation, and the candidate lists where they
    /// hold more than 64 entries per particle (in 3D at 113 neighbours
    /// about 170, 0.7 KiB per particle), which the next evaluation then rebuilds. Results do
    /// not change (each pass writes its scratch before reading it, and no sum depends on which
    /// superset the lists hold). For the moments a run needs memory for something else: the
    /// time loop calls it before gathering a snapshot, which would otherwise set the run's
    /// peak.
    pub fn release_scratch(&mut self) {
        self.pack = Default::default();
        self.pack_xh = Default::default();
        self.h_work = Default::default();
        self.finish_work = State::default();
        if self.neighbors.total() > RELEASED_LIST_ENTRIES * self.len() {
            self.cache.invalidate();
            self.neighbors = NeighborList::default();
        }
    }

    /// Forgets the candidate neighbour lists: the next evaluation rebuilds them. Never needed
    /// for correctness (the lists check their own validity); for tests and for measuring the
    /// cost of a rebuild.
    pub fn invalidate_neighbour_lists(&mut self) {
        self.cache.invalidate();
    }

    /// Rebuilds the candidate lists with reach C_a = (1 + 2^k_a skin) R h_a times `widen`
    /// (k_a the particle's skin level, see [`MAX_ROW_SKIN`]; capped
    /// below half a periodic box), over the current positions (linked cells or the k-d tree:
    /// `grsph_neighbors::build_neighbor_list`).
    pub(super) fn rebuild_candidates(&mut self, widen: f64) -> Result<(), SphError> {
        let support = K::SUPPORT;
        // The old lists go first (a rebuild then holds one set of lists, not two), and stay
        // invalid should the build fail.
        self.cache.invalidate();
        self.neighbors = NeighborList::default();
        let cap = self.cap_radius(f64::INFINITY);
        let mut capped = false;
        self.cache.reach.clear();
        if self.cache.row_skin.len() != self.len() {
            self.cache.row_skin.clear();
            self.cache.row_skin.resize(self.len(), 0);
        }
        for a in 0..self.len() {
            let skin = self.params.skin * f64::from(1u8 << self.cache.row_skin[a]);
            let mut c = (1.0 + skin) * widen * support * self.covered_h(a);
            if c > cap {
                c = cap;
                capped = true;
            }
            self.cache.reach.push(c);
        }
        self.neighbors = grsph_neighbors::build_neighbor_list(
            &self.points,
            &self.cache.reach,
            1.0,
            self.domain,
        )?;
        self.cache.full_total = self.neighbors.total();
        self.after_rebuild(capped);
        let rows = self.len() as u64;
        crate::passes::bump(|c| c.neighbour_rows_rebuilt += rows);
        Ok(())
    }

    /// Whether particle a's list must be rebuilt after its h-N iteration ended in `sol`: the
    /// iteration left the list, or (individual time steps) the list no longer covers the h an
    /// inactive particle is carried to.
    fn list_fails(&self, a: usize, sol: &HSolution, d_max: f64) -> bool {
        sol.status != HStatus::Converged
            || (!self.list_h.is_empty() && !self.covers(a, self.list_h[a], d_max))
    }

    /// Whether particle a's list covers a support of radius R h at the current positions:
    /// R h + d_a + d_max <= C_a (see [`Sph::density`]).
    fn covers(&self, a: usize, h: f64, d_max: f64) -> bool {
        K::SUPPORT * h + self.cache.moved[a] + d_max <= self.cache.reach[a]
    }

    /// The h a particle's list must cover: its own, or with individual time steps, for an
    /// inactive particle, the larger of its own and the one it is carried to.
    fn covered_h(&self, a: usize) -> f64 {
        let h = self.derived.h[a];
        self.list_h.get(a).map_or(h, |&c| c.max(h))
    }

    /// Whether rebuilding only the rows with `redo` pays, and keeps the others' lists valid:
    /// at most an eighth of the rows, the lists at most half again as long as after the last
    /// full rebuild (rows only gain entries between full rebuilds), and every kept row's
    /// reach still positive after [`Sph::rebuild_rows`] shrinks it.
    fn rows_fit(&self, redo: &[bool]) -> bool {
        let n = self.len();
        if !self.partial_rebuilds || !self.cache.valid_for(n) || self.cache.moved.len() != n {
            return false;
        }
        let count = redo.iter().filter(|&&r| r).count();
        if count == 0 || 8 * count > n || 2 * self.neighbors.total() > 3 * self.cache.full_total {
            return false;
        }
        let d_keep = self.kept_displacement(redo);
        (0..n).all(|a| redo[a] || self.cache.reach[a] - self.cache.moved[a] - d_keep > 0.0)
    }

    /// The largest displacement since the last rebuild among the particles whose rows are
    /// kept.
    fn kept_displacement(&self, redo: &[bool]) -> f64 {
        self.cache
            .moved
            .iter()
            .zip(redo)
            .filter(|(_, r)| !**r)
            .fold(0.0f64, |m, (&d, _)| m.max(d))
    }

    /// Rebuilds the rows of the particles with `redo` at the current positions, with reach
    /// C_a = (1 + 2^k skin) R h_a times `widen` (capped below half a periodic box; k counts
    /// the row's searches since the last full rebuild, up to [`MAX_ROW_SKIN`]), and adds them
    /// to their neighbours' rows (`NeighborList::update_rows`); every other row is kept and
    /// its reach shrunk to C_b - d_b - d_keep, d_keep the largest displacement among the
    /// kept rows. That keeps every list valid with the positions of now as the new origin:
    /// a pair of kept rows not listed was at least max(C_a, C_b) apart at the last rebuild,
    /// so at least max(C_a, C_b) - d_a - d_b >= max(C'_a, C'_b) apart now; a pair with a
    /// rebuilt row was searched now. Rows keep their old entries, so they are supersets of
    /// the symmetric lists; every sum reads them as such (kernel terms beyond both supports
    /// are exact zeros, rows stay sorted), so no result depends on which rows were rebuilt.
    pub(super) fn rebuild_rows(&mut self, redo: &[bool], widen: f64) -> Result<(), SphError> {
        let support = K::SUPPORT;
        let cap = self.cap_radius(f64::INFINITY);
        let d_keep = self.kept_displacement(redo);
        let mut capped = false;
        let mut rows = 0u64;
        self.cache.row_skin.resize(self.len(), 0);
        for (a, &r) in redo.iter().enumerate() {
            if r {
                let k = &mut self.cache.row_skin[a];
                *k = (*k + 1).min(MAX_ROW_SKIN);
                let grow = (1.0 + self.params.skin * f64::from(1u8 << *k)) * widen;
                let mut c = grow * support * self.covered_h(a);
                if c > cap {
                    c = cap;
                    capped = true;
                }
                self.cache.reach[a] = c;
                rows += 1;
            } else {
                self.cache.reach[a] -= self.cache.moved[a] + d_keep;
            }
        }
        // Invalid should the update fail.
        self.cache.invalidate();
        self.neighbors
            .update_rows(&self.points, &self.cache.reach, redo, self.domain)?;
        self.after_rebuild(capped);
        crate::passes::bump(|c| c.neighbour_rows_rebuilt += rows);
        Ok(())
    }

    /// The bookkeeping after the lists were built or some rows rebuilt at the current
    /// positions.
    fn after_rebuild(&mut self, capped: bool) {
        // Size every worker's scratch for the longest list now, so that evaluations between
        // rebuilds allocate nothing (whichever worker a particle lands on). A row's bytes
        // bound its entries (one byte or more per entry) and cost no decoding.
        let longest = (0..self.len())
            .map(|a| self.neighbors.neighbors(a).encoded_bytes())
            .max()
            .unwrap_or(0)
            + 1;
        rayon::broadcast(|_| SCRATCH.with_borrow_mut(|sc| sc.reserve(longest)));
        self.cache.origin.clear();
        self.cache.origin.extend_from_slice(&self.points);
        self.cache.capped = capped;
        self.cache.rebuilds += 1;
        crate::passes::bump(|c| c.neighbour_rebuilds += 1);
    }

    pub(super) fn cap_radius(&self, r: f64) -> f64 {
        let mut cap = r;
        for k in 0..D {
            if self.domain.periodic[k] {
                cap = cap.min(0.499 * self.domain.length(k));
            }
        }
        cap
    }

    /// One particle's h-N iteration: F(h) = sum_b nu_b W(r_ab, h) - nu_a (eta / h)^D = 0 by
    /// Newton-Raphson from `guess` (the predicted h, see [`Sph::predicted_h`]) with
    /// F'(h) = sum_b nu_b dW/dh + D nu_a eta^D / h^(D+1), safeguarded by bisection once the
    /// root is bracketed. F < 0 as h -> 0 (only the
    /// self-contribution, checked in `new`) and F > 0 for h large enough, so a root exists.
    /// The sums run over the cached candidates; a root beyond their reach
    /// (R h + d_a + d_max > C_a) asks for a rebuild.
    pub(super) fn solve_h(&self, a: usize, d_max: f64, guess: f64) -> HSolution {
        SCRATCH.with_borrow_mut(|sc| self.solve_h_with(a, d_max, guess, sc))
    }

    pub(super) fn solve_h_with(
        &self,
        a: usize,
        d_max: f64,
        guess: f64,
        sc: &mut HScratch,
    ) -> HSolution {
        let support = K::SUPPORT;
        let nu_a = self.nu[a];
        let eta_d = self.params.eta.powi(D as i32);
        let mut h = guess;
        // h may reach h_limit before the lists stop covering its support: every b that came
        // within R h_a moved at most d_max, a itself moved d_a, so b was within
        // R h_a + d_a + d_max <= C_a at the rebuild, and listed. (Pairs within R h_b are b's
        // own condition.) Per particle, so that a few fast particles use up only their own
        // margin and half of everyone else's, not all of it.
        let h_limit = (self.cache.reach[a] - self.cache.moved[a] - d_max) / support;
        if !(h <= h_limit) {
            return HSolution::need_reach(h, guess);
        }
        // Distances to the candidates that can matter (the self term and b within the reach
        // that remains valid), each in lane b mod 4, in list order within its lane.
        let xa = &self.points[a];
        let r_keep = support * h_limit;
        // Lanes are padded with a distance beyond every iterate's support (h <= h_limit):
        // finite, so that its kernel terms are exact zeros.
        sc.start(2.0 * r_keep);
        // The self term goes where a falls in the sorted list.
        let mut self_pending = true;
        for b in self.neighbors.neighbors(a) {
            let b = b as usize;
            if self_pending && b > a {
                sc.push(a, 0.0, nu_a);
                self_pending = false;
            }
            let d = self.domain.separation(xa, &self.points[b]);
            let r2: f64 = d.iter().map(|c| c * c).sum();
            if r2 < r_keep * r_keep {
                sc.push(b, r2.sqrt(), self.nu[b]);
            }
        }
        if self_pending {
            sc.push(a, 0.0, nu_a);
        }

        let (mut lo, mut hi) = (0.0f64, f64::INFINITY);
        for iteration in 1..=500 {
            let (nsum, dnsum) = self.kernel_sums(sc, h);
            let target = nu_a * eta_d / h.powi(D as i32);
            let f = nsum - target;
            let df = dnsum + D as f64 * target / h;
            if f < 0.0 {
                lo = lo.max(h);
            } else {
                hi = hi.min(h);
            }
            // Converged when the Newton step is below the tolerance; tested before the
            // bracket, which at the root itself can no longer hold the (round-off) step.
            let converged = (f / df).abs() <= self.params.h_tol * h;
            let mut next = h - f / df;
            if !(converged || (next > lo && next < hi && next.is_finite())) {
                // Outside the bracket: bisect, or, with no upper bound yet, grow h gently
                // (doubling overshot at open boundaries of narrow periodic boxes, where the
                // search radius cannot follow).
                next = if hi.is_finite() {
                    0.5 * (lo + hi)
                } else {
                    1.25 * h
                };
            }
            if converged || (next - h).abs() <= self.params.h_tol * h {
                // eq. (18) with dh/dN = -h / (D N).
                let omega = if self.params.grad_h {
                    1.0 + h / (D as f64 * nsum) * dnsum
                } else {
                    1.0
                };
                return HSolution {
                    h,
                    n_comp: nsum,
                    omega,
                    guess,
                    iterations: iteration,
                    status: HStatus::Converged,
                };
            }
            h = next;
            // Every iterate's sums must be complete, or the path (and so the root found)
            // would depend on the lists.
            if h > h_limit {
                return HSolution {
                    iterations: iteration,
                    ..HSolution::need_reach(h, guess)
                };
            }
        }
        HSolution {
            h,
            guess,
            iterations: 500,
            status: HStatus::NoRoot,
            ..HSolution::default()
        }
    }

    /// sum_b nu_b W(r_b, h) and sum_b nu_b dW/dh(r_b, h) over the candidates inside the
    /// support, r_b < R h. Term b is added in lane b mod 4, in list order within the lane;
    /// the candidates beyond the support, and the padding, add exact zeros (the kernel's
    /// shape vanishes there). So the four lane sums, and their total, are the same whatever
    /// superset the lists hold: they do not depend on when the lists were rebuilt, nor on the
    /// number of threads. No candidate is filtered per iteration: the lanes are fixed for
    /// the whole solve and every iteration is the same branch-free loop.
    #[inline]
    pub(super) fn kernel_sums(&self, sc: &HScratch, h: f64) -> (f64, f64) {
        let inv_h = 1.0 / h;
        let norm = self.kernel.sigma::<D>() * inv_h.powi(D as i32);
        let norm1 = norm * inv_h;
        let mut s = [0.0f64; 4];
        let mut ds = [0.0f64; 4];
        for (r4, nu4) in sc.r4.iter().zip(&sc.nu4) {
            for l in 0..4 {
                let q = r4[l] * inv_h;
                let (f, df) = self.kernel.shape::<D>(q);
                s[l] += nu4[l] * f;
                ds[l] += nu4[l] * (D as f64 * f + q * df);
            }
        }
        // W = norm f and dW/dh = -norm1 (D f + q f'), as in Kernel::eval.
        (
            norm * ((s[0] + s[1]) + (s[2] + s[3])),
            -norm1 * ((ds[0] + ds[1]) + (ds[2] + ds[3])),
        )
    }
}

/// One particle's h-N iteration.
#[derive(Clone, Copy, Debug, Default)]
pub(super) struct HSolution {
    /// The root, or where the iteration stopped.
    h: f64,
    n_comp: f64,
    omega: f64,
    /// The first guess the iteration started from.
    guess: f64,
    /// Iterations made (0 for a solution kept from an earlier attempt).
    iterations: u32,
    status: HStatus,
}

impl HSolution {
    /// Not solved yet: to start from `guess`.
    fn start(guess: f64) -> Self {
        Self {
            h: guess,
            guess,
            status: HStatus::Pending,
            ..Self::default()
        }
    }

    /// A solution carried over unchanged (an inactive particle's).
    fn kept(h: f64, n_comp: f64, omega: f64) -> Self {
        Self {
            h,
            n_comp,
            omega,
            guess: h,
            iterations: 0,
            status: HStatus::Converged,
        }
    }

    fn need_reach(h: f64, guess: f64) -> Self {
        Self {
            h,
            guess,
            status: HStatus::NeedReach,
            ..Self::default()
        }
    }
}

/// How one particle's h-N iteration ended.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub(super) enum HStatus {
    #[default]
    Converged,
    /// Not solved yet in this evaluation.
    Pending,
    /// h left the reach of the candidate lists: rebuild them (with this h).
    NeedReach,
    /// No root was bracketed.
    NoRoot,
}

/// Per-thread scratch of the h-N iteration: distances and baryon numbers of the candidates
/// within the valid reach, in four lanes (candidate b in lane b mod 4).
#[derive(Default)]
pub(super) struct HScratch {
    /// Row j holds the j-th distance of each lane; a lane shorter than the others is padded.
    r4: Vec<[f64; 4]>,
    /// The baryon numbers beside them (0 in the padding).
    nu4: Vec<[f64; 4]>,
    /// The number of candidates in each lane.
    len: [usize; 4],
    /// The padding distance of this solve.
    pad: f64,
}

impl HScratch {
    fn reserve(&mut self, len: usize) {
        // Lanes are about a quarter of the list each; a few more rows cover uneven lanes.
        let rows = len / 4 + 16;
        self.r4.reserve(rows.saturating_sub(self.r4.len()));
        self.nu4.reserve(rows.saturating_sub(self.nu4.len()));
    }

    /// Empties the lanes for a new solve, padding with distance `pad`.
    fn start(&mut self, pad: f64) {
        self.r4.clear();
        self.nu4.clear();
        self.len = [0; 4];
        self.pad = pad;
    }

    /// Appends candidate `b` (distance `r`, baryon number `nu`) to its lane.
    #[inline]
    fn push(&mut self, b: usize, r: f64, nu: f64) {
        let l = b % 4;
        let j = self.len[l];
        if j == self.r4.len() {
            self.r4.push([self.pad; 4]);
            self.nu4.push([0.0; 4]);
        }
        self.r4[j][l] = r;
        self.nu4[j][l] = nu;
        self.len[l] = j + 1;
    }
}

thread_local! {
    // Rayon's worker threads live as long as the pool, so after the first evaluation these
    // buffers have their final capacity and the density pass allocates nothing.
    static SCRATCH: std::cell::RefCell<HScratch> = std::cell::RefCell::new(HScratch::default());
}

/// The candidate lists' bookkeeping: the positions and reaches at the last rebuild.
#[derive(Clone, Debug, Default)]
pub(crate) struct CandidateCache<const D: usize> {
    /// Wrapped positions at the rebuild.
    origin: Vec<[f64; D]>,
    /// Reach C_a of each particle's list.
    reach: Vec<f64>,
    /// Some reach was capped below half a periodic box.
    capped: bool,
    /// Number of rebuilds so far.
    rebuilds: u64,
    /// Each particle's displacement since the rebuild (at the last density pass).
    moved: Vec<f64>,
    /// List entries after the last full rebuild.
    full_total: usize,
    /// Each particle's skin level k (up to [`MAX_ROW_SKIN`]): its reach is (1 + 2^k skin) R h.
    /// A row searched again in a partial rebuild goes up one level; at a full rebuild that
    /// some particles' failures forced, theirs go up one and every other one down one.
    row_skin: Vec<u8>,
}

/// A particle whose list fails gets twice the skin at its next search, up to 2^3 = 8 times the
/// base skin: one that outruns its margin step after step (a blast wave's shell) then fails
/// every few steps instead of every step. Lists are supersets, so no result depends on this.
const MAX_ROW_SKIN: u8 = 3;

/// Candidate lists of more entries per particle than this (256 bytes) are dropped by
/// [`Sph::release_scratch`] and rebuilt by the next evaluation: there they would add more to a
/// snapshot's peak than the snapshot's own copies (about 400 bytes per particle in 3D), and a
/// rebuild costs less than one step. Shorter lists (1D, and 2D at small kernels) are kept, as
/// their rebuild would cost more than the memory they hold is worth.
const RELEASED_LIST_ENTRIES: usize = 64;

impl<const D: usize> CandidateCache<D> {
    fn valid_for(&self, n: usize) -> bool {
        self.origin.len() == n && self.reach.len() == n && n > 0
    }

    pub(super) fn invalidate(&mut self) {
        self.origin.clear();
    }

    /// Before a full rebuild that the particles with `redo` (a third of them or fewer) forced:
    /// their skin levels go up one, every other one down one.
    fn raise_row_skins(&mut self, redo: &[bool]) {
        self.row_skin.resize(redo.len(), 0);
        for (k, &r) in self.row_skin.iter_mut().zip(redo) {
            *k = if r {
                (*k + 1).min(MAX_ROW_SKIN)
            } else {
                k.saturating_sub(1)
            };
        }
    }

    /// The skin levels follow a reordering: new particle i is old `perm[i]`.
    pub(super) fn permute_row_skins(&mut self, perm: &[u32]) {
        if self.row_skin.len() == perm.len() {
            let old = std::mem::take(&mut self.row_skin);
            self.row_skin.extend(perm.iter().map(|&a| old[a as usize]));
        } else {
            self.row_skin.clear();
        }
    }

    /// Each particle's (minimum-image) displacement since the rebuild, into `self.moved`, and
    /// the largest of them.
    fn displacements(&mut self, points: &[[f64; D]], domain: &BoxDomain<D>) -> f64 {
        self.moved.resize(points.len(), 0.0);
        self.moved
            .par_iter_mut()
            .zip(points.par_iter().zip(self.origin.par_iter()))
            .map(|(m, (x, x0))| {
                let d = domain.separation(x, x0);
                *m = d.iter().map(|c| c * c).sum::<f64>().sqrt();
                *m
            })
            .reduce(|| 0.0, f64::max)
    }
}
