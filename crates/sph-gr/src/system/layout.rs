//! Particle editing (removal, injection) and the Morton reordering of the particle set.

use super::*;

impl<M: Metric, K: Kernel, E: Eos, Dm: DissipationModel, const D: usize> Sph<M, K, E, Dm, D> {
    /// Changes the particle set between steps (accretion, excision, injection): removes the
    /// particles with `keep[a] == false` from `state` and from this system (baryon numbers and
    /// the h and pressure guesses and the held mask), keeping the order of the others, then appends the particles
    /// of `add` with baryon numbers `add_nu` and smoothing-length guesses `add_h`. Returns the
    /// new particle count. The next right-hand side rebuilds the neighbour lists.
    pub fn edit_particles(
        &mut self,
        state: &mut State,
        keep: &[bool],
        add: &State,
        add_nu: &[f64],
        add_h: &[f64],
    ) -> Result<usize, SphError> {
        let n = self.len();
        assert_eq!(keep.len(), n, "keep must have one entry per particle");
        // The last potential belongs to the old particle set (the next evaluation makes a new
        // one).
        if let Some(g) = self.gravity.as_deref_mut() {
            g.potential.clear();
        }
        assert!(
            add_nu.len() == add.len() && add_h.len() == add.len(),
            "add, add_nu and add_h must have the same length"
        );
        for (a, &v) in add_nu.iter().enumerate() {
            if !(v.is_finite() && v > 0.0) {
                return Err(SphError::BadParticle {
                    particle: n + a,
                    field: "nu",
                    value: v,
                });
            }
        }
        let compact = |v: &mut Vec<f64>| {
            let mut w = 0;
            for a in 0..n {
                if keep[a] {
                    v[w] = v[a];
                    w += 1;
                }
            }
            v.truncate(w);
        };
        for arr in state.arrays_mut() {
            compact(arr);
        }
        compact(&mut self.nu);
        compact(&mut self.derived.h);
        compact(&mut self.derived.p_guess);
        // The density rates that predict the next guesses follow their particles; the new
        // ones start from their own guess.
        let rates = &mut self.h_rates;
        if rates.rate.len() == n {
            compact(&mut rates.rate);
            rates.rate.extend(std::iter::repeat_n(0.0, add.len()));
        } else {
            rates.time = None;
        }
        if !self.held.is_empty() {
            let mut w = 0;
            for a in 0..n {
                if keep[a] {
                    self.held[w] = self.held[a];
                    w += 1;
                }
            }
            self.held.truncate(w);
            self.held.extend(std::iter::repeat_n(false, add.len()));
        }
        for (dst, src) in state.arrays_mut().into_iter().zip(add.arrays()) {
            dst.extend_from_slice(src);
        }
        self.nu.extend_from_slice(add_nu);
        self.derived.h.extend_from_slice(add_h);
        // No pressure guess: con2prim brackets from scratch for the new particles.
        self.derived
            .p_guess
            .extend(std::iter::repeat_n(0.0, add.len()));
        let m = self.nu.len();
        let (h, p_guess) = (
            std::mem::take(&mut self.derived.h),
            std::mem::take(&mut self.derived.p_guess),
        );
        self.resize_derived(m);
        self.derived.h = h;
        self.derived.p_guess = p_guess;
        // Per-particle density times (individual time steps) no longer match the particles:
        // the next evaluation is a full one.
        self.density_times.clear();
        self.cache.invalidate();
        Ok(m)
    }

    /// Sorts the particles along a Morton (Z-order) curve of their wrapped positions, so that
    /// particles close in space are close in memory (the k-d tree queries and the pair loops
    /// then walk memory nearly in order). Permutes `state`, the baryon numbers and the h and
    /// pressure guesses and the held mask, and invalidates the candidate lists. Returns the permutation: new
    /// index i holds the particle that had index `perm[i]`; apply it to per-particle data kept
    /// elsewhere (ids) with [`permute`]. Deterministic: equal codes are ordered by index.
    pub fn reorder_morton(&mut self, state: &mut State) -> &[u32] {
        let n = self.len();
        assert_eq!(
            state.len(),
            n,
            "state and system must have the same particles"
        );
        let mut pts = std::mem::take(&mut self.points);
        pts.clear();
        for a in 0..n {
            let mut p: [f64; D] = core::array::from_fn(|k| state.x[k][a]);
            self.domain.wrap(&mut p);
            pts.push(p);
        }
        // The box per axis: the domain where it is finite, else the particles' extent.
        let mut lo = [f64::INFINITY; D];
        let mut hi = [f64::NEG_INFINITY; D];
        for p in &pts {
            for k in 0..D {
                lo[k] = lo[k].min(p[k]);
                hi[k] = hi[k].max(p[k]);
            }
        }
        for k in 0..D {
            if self.domain.lo[k].is_finite() && self.domain.hi[k].is_finite() {
                lo[k] = lo[k].min(self.domain.lo[k]);
                hi[k] = hi[k].max(self.domain.hi[k]);
            }
        }
        let bits = (63 / D as u32).min(52);
        let scale = (1u64 << bits) as f64;
        let keys = &mut self.order.0;
        keys.clear();
        for (a, p) in pts.iter().enumerate() {
            let mut cells = [0u64; D];
            for k in 0..D {
                let len = hi[k] - lo[k];
                let s = if len > 0.0 { (p[k] - lo[k]) / len } else { 0.0 };
                cells[k] = ((s * scale) as u64).min((1u64 << bits) - 1);
            }
            keys.push((morton_code(&cells, bits), a as u32));
        }
        keys.sort_unstable();
        let perm = &mut self.perm.0;
        perm.clear();
        perm.extend(keys.iter().map(|&(_, a)| a));
        let tmp = &mut self.permute_tmp.0;
        for arr in state.arrays_mut() {
            permute_with(perm, arr, tmp);
        }
        permute_with(perm, &mut self.nu, tmp);
        permute_with(perm, &mut self.derived.h, tmp);
        permute_with(perm, &mut self.derived.p_guess, tmp);
        if self.h_rates.rate.len() == n {
            permute_with(perm, &mut self.h_rates.rate, tmp);
        } else {
            self.h_rates.time = None;
        }
        if !self.held.is_empty() {
            permute(perm, &mut self.held);
        }
        self.cache.permute_row_skins(perm);
        if let Some(g) = self.gravity.as_deref_mut() {
            if g.potential.len() == n {
                permute_with(perm, &mut g.potential, tmp);
            } else {
                g.potential.clear();
            }
        }
        self.density_times.clear();
        self.points = pts;
        self.points.clear();
        self.cache.invalidate();
        &self.perm.0
    }
}

/// Interleaves the low `bits` bits of each cell coordinate: bit j of axis k goes to bit
/// j D + k of the code.
pub(super) fn morton_code<const D: usize>(cells: &[u64; D], bits: u32) -> u64 {
    let mut code = 0u64;
    for j in 0..bits {
        for (k, &c) in cells.iter().enumerate() {
            code |= ((c >> j) & 1) << (j as usize * D + k);
        }
    }
    code
}

/// Reorders `v` so that `v_new[i] = v_old[perm[i]]`, using `tmp` as scratch.
pub(super) fn permute_with<T: Copy>(perm: &[u32], v: &mut Vec<T>, tmp: &mut Vec<T>) {
    tmp.clear();
    tmp.extend(perm.iter().map(|&p| v[p as usize]));
    std::mem::swap(v, tmp);
}

/// Applies a permutation returned by [`Sph::reorder_morton`] to other per-particle data:
/// afterwards `v[i]` is the old `v[perm[i]]`.
pub fn permute<T: Copy>(perm: &[u32], v: &mut Vec<T>) {
    let mut tmp = Vec::with_capacity(v.len());
    permute_with(perm, v, &mut tmp);
}
