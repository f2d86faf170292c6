//! Neighbour lists from a uniform grid of cells (linked cells), for particle sets whose search
//! radii are all within a small factor of each other.
//!
//! The cells are at least as wide as the largest radius C_max, so every pair closer than
//! max(C_a, C_b) lies in the same or adjacent cells (3^D of them). Each particle tests the
//! particles of those cells directly against max(C_a, C_b): the symmetric rows come out in one
//! pass, without the k-d tree's gather, transpose and merge. The grid pays for the volume of
//! its cells, 3^D cells of width >= C_max against the ball of radius C_a, so it is chosen only
//! where that waste is bounded (see [`GRID_MAX_WASTE`]); the k-d tree serves the rest
//! (smoothing lengths spread over decades: accretion, blast waves, stars).

use crate::BoxDomain;
use rayon::prelude::*;

/// The grid is used when the candidates in the (2 span + 1)^D cells around each particle (an
/// upper bound on its distance tests) number at most this many times the expected list
/// entries. Uniform radii give 125 / 8 / (4 pi / 3) = 3.7 in 3D. Measured on 1e5 Morton-ordered
/// points in a periodic cube, one thread, 173 candidates per row: at a ratio of 3.7 the grid
/// takes 6-7 us per particle against the tree's 13-14; at 8.9 (radii spread by 2 at random)
/// 9-10 against 13-14; at 12.7 (spread by 3) 21-23 against 17-20. The break-even is near 11.
pub(crate) const GRID_MAX_WASTE: f64 = 10.0;

/// Particles per parallel work unit: fixed, so that the assembly order (and so the result)
/// does not depend on the number of threads.
const CHUNK: usize = 512;

/// Chunks per wave of the assembly (see `build`): 64 x 512 rows, about 6 MB of rows in flight
/// at 173 entries per row, whatever the particle count.
const WAVE: usize = 64;

/// The cells: counts sorted by cell, particle indices and positions in cell order.
struct Grid<const D: usize> {
    /// Cells per axis.
    cells: [usize; D],
    /// Cells per largest radius: every pair in reach lies within `span` cells along each axis.
    span: usize,
    /// Periodic axes (their cells wrap) and the box lengths along them.
    periodic: [bool; D],
    length: [f64; D],
    /// Lower corner and cell width per axis.
    lo: [f64; D],
    width: [f64; D],
    /// `start[c]..start[c + 1]` indexes cell c's particles in `order` / `pos` / `reach`.
    start: Vec<u32>,
    order: Vec<u32>,
    /// Coordinates in cell order, one array per axis.
    pos: [Vec<f64>; D],
    reach: Vec<f64>,
}

impl<const D: usize> Grid<D> {
    /// The cell coordinates of a point.
    #[inline]
    fn coords(&self, x: &[f64; D]) -> [usize; D] {
        core::array::from_fn(|k| {
            let c = ((x[k] - self.lo[k]) / self.width[k]).floor();
            // Clamped to the grid: a point on the upper edge (or rounded past it) belongs to
            // the last cell; the cells' widths carry a margin for this.
            if c <= 0.0 {
                0
            } else {
                (c as usize).min(self.cells[k] - 1)
            }
        })
    }

    #[inline]
    fn linear(&self, c: &[usize; D]) -> usize {
        let mut id = 0;
        for k in 0..D {
            id = id * self.cells[k] + c[k];
        }
        id
    }
}

/// Builds the symmetric lists {b != a : |r_ab| < max(C_a, C_b)} on a grid, or returns None when
/// the grid does not apply (a periodic axis shorter than three cells of the largest radius, a
/// grid far larger than the particle count) or, with `max_waste` given (the search uses
/// [`GRID_MAX_WASTE`]), would test more than that many candidates per expected list entry. Inputs are
/// validated by the caller (finite points inside periodic boxes, finite positive radii below
/// half a periodic box).
pub(crate) fn build<const D: usize>(
    points: &[[f64; D]],
    reach: &[f64],
    domain: &BoxDomain<D>,
    max_waste: Option<f64>,
) -> Option<crate::NeighborList> {
    let n = points.len();
    // Cell contents are indexed by u32; the tree path reports a set too large for that.
    if n == 0 || u32::try_from(n).is_err() {
        return None;
    }
    let c_max = reach.iter().copied().fold(0.0f64, f64::max);
    // Two cells per largest radius where every periodic axis has room for five (the scanned
    // volume is then 2.5 C_max per axis instead of 3), else one.
    let span = if (0..D).all(|k| !domain.periodic[k] || domain.length(k) >= 5.5 * c_max) {
        2
    } else {
        1
    };
    // The margin keeps a pair closer than C_max within `span` cells despite the rounding of
    // (x - lo) / width (relative 1e-9 against eps times the cell count).
    let w_min = c_max * (1.0 + 1e-9) / span as f64;
    let mut cells = [1usize; D];
    let mut lo = [0.0; D];
    let mut width = [0.0; D];
    for k in 0..D {
        if domain.periodic[k] {
            let len = domain.length(k);
            let m = (len / w_min).floor();
            if m < (2 * span + 1) as f64 {
                return None;
            }
            cells[k] = m as usize;
            lo[k] = domain.lo[k];
            width[k] = len / m;
        } else {
            let (a, b) = points
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
                    (a.min(x[k]), b.max(x[k]))
                });
            let m = ((b - a) / w_min).floor().max(1.0);
            // A grid far larger than the particle count (sparse, spread-out sets) is the
            // tree's case.
            if m > 8.0 * n as f64 + 64.0 {
                return None;
            }
            cells[k] = m as usize;
            lo[k] = a;
            width[k] = ((b - a) / m).max(w_min);
        }
    }
    let total_cells = cells
        .iter()
        .try_fold(1usize, |acc, &m| acc.checked_mul(m))?;
    if total_cells > 8 * n + 64 {
        return None;
    }
    let mut grid = Grid {
        cells,
        span,
        periodic: domain.periodic,
        length: core::array::from_fn(|k| domain.length(k)),
        lo,
        width,
        start: Vec::new(),
        order: Vec::new(),
        pos: core::array::from_fn(|_| Vec::new()),
        reach: Vec::new(),
    };
    // Counting sort by cell; within a cell, particles stay in index order.
    let cell_of: Vec<u32> = points
        .iter()
        .map(|x| grid.linear(&grid.coords(x)) as u32)
        .collect();
    let mut start = vec![0u32; total_cells + 1];
    for &c in &cell_of {
        start[c as usize + 1] += 1;
    }
    for c in 0..total_cells {
        start[c + 1] += start[c];
    }
    let mut fill = start.clone();
    let mut order = vec![0u32; n];
    for (a, &c) in cell_of.iter().enumerate() {
        order[fill[c as usize] as usize] = a as u32;
        fill[c as usize] += 1;
    }
    grid.pos = core::array::from_fn(|k| order.iter().map(|&a| points[a as usize][k]).collect());
    grid.reach = order.iter().map(|&a| reach[a as usize]).collect();
    grid.start = start;
    grid.order = order;

    // The waste test: candidates in the (2 span + 1)^D cells around each particle's cell (an
    // upper bound on the distance tests) against the expected entries,
    // sum_a (particles per volume in a's cell) x (ball of radius C_a).
    let ball = match D {
        1 => 2.0,
        2 => core::f64::consts::PI,
        _ => 4.0 / 3.0 * core::f64::consts::PI,
    };
    let cell_volume: f64 = width.iter().product();
    // Per cell in parallel, summed in cell order (the decision does not depend on threads).
    let per_cell: Vec<(f64, f64)> = (0..total_cells)
        .into_par_iter()
        .map(|c| {
            let count = (grid.start[c + 1] - grid.start[c]) as usize;
            if count == 0 {
                return (0.0, 0.0);
            }
            let coord = grid.decode(c);
            let mut around = 0usize;
            grid.for_each_near(&coord, |c2, _, _| {
                around += (grid.start[c2 + 1] - grid.start[c2]) as usize;
            });
            let density = count as f64 / cell_volume;
            let balls: f64 = (grid.start[c]..grid.start[c + 1])
                .map(|j| ball * grid.reach[j as usize].powi(D as i32))
                .sum();
            ((count * around) as f64, density * balls)
        })
        .collect();
    let (tests, expected) = per_cell
        .iter()
        .fold((0.0, 0.0), |acc, x| (acc.0 + x.0, acc.1 + x.1));
    if max_waste.is_some_and(|w| tests > w * expected.max(1.0)) {
        return None;
    }

    // Rows in fixed chunks of particles, assembled in order, a wave of chunks at a time: the
    // rows in flight are bounded by the wave, not by the particle count, so a rebuild holds
    // little more than the finished list. The expected entries overestimate the list by 6-19%
    // in a perturbed 3D lattice (measured), so the list is first reserved for 90% of them (no
    // more than the candidates tested). Where that runs out, it is grown to the total the rows
    // done so far project, plus 2% (a large block grows in place, without a copy), never by
    // doubling; what is left unused is returned at the end (`NeighborList::trimmed`). The
    // rebuild's peak is then within a few per cent of the finished list.
    // Rows are encoded at about a byte per entry over a Morton-ordered set (`row.rs`), so the
    // bytes are reserved as the entries would be.
    let mut list = crate::NeighborList::with_capacity(n, (0.9 * expected).min(tests) as usize);
    // Each chunk's rows, encoded: their lengths in bytes, the bytes, and their entries.
    let chunk_rows = |chunk: usize| -> (Vec<u32>, Vec<u8>, usize) {
        let range = chunk * CHUNK..((chunk + 1) * CHUNK).min(n);
        let mut lens = Vec::with_capacity(range.len());
        let mut flat = Vec::new();
        let mut entries = 0;
        let mut row: Vec<u32> = Vec::new();
        let mut runs: Vec<(usize, usize, [f64; D])> = Vec::new();
        let mut r2 = [0.0f64; 64];
        let mut keep = [false; 64];
        for a in range {
            let xa = points[a];
            let ca = reach[a];
            let home = grid.coords(&xa);
            runs.clear();
            let mut around = 0;
            let cut = ca.max(c_max);
            grid.for_each_run(&home, &xa, cut, |s, e, xs| {
                around += e - s;
                runs.push((s, e, xs));
            });
            row.resize(around, 0);
            let mut len = 0;
            for &(s, e, xs) in &runs {
                // Distance tests in lanes (no branch), then a branch-free compaction.
                for base in (s..e).step_by(64) {
                    let m = (e - base).min(64);
                    let (r2, keep) = (&mut r2[..m], &mut keep[..m]);
                    let d0 = &grid.pos[0][base..base + m];
                    for (acc, &xb) in r2.iter_mut().zip(d0) {
                        let d = xs[0] - xb;
                        *acc = d * d;
                    }
                    for k in 1..D {
                        let xk = &grid.pos[k][base..base + m];
                        for (acc, &xb) in r2.iter_mut().zip(xk) {
                            let d = xs[k] - xb;
                            *acc += d * d;
                        }
                    }
                    for ((kp, &q), &cb) in
                        keep.iter_mut().zip(&*r2).zip(&grid.reach[base..base + m])
                    {
                        let cm = ca.max(cb);
                        *kp = q < cm * cm;
                    }
                    for (&kp, &b) in keep.iter().zip(&grid.order[base..base + m]) {
                        row[len] = b;
                        len += usize::from(kp & (b as usize != a));
                    }
                }
            }
            let kept = &mut row[..len];
            kept.sort_unstable();
            let start = flat.len();
            crate::row::encode(kept, &mut flat);
            lens.push((flat.len() - start) as u32);
            entries += len;
        }
        (lens, flat, entries)
    };
    let chunks = n.div_ceil(CHUNK);
    for wave in (0..chunks).step_by(WAVE) {
        let rows: Vec<(Vec<u32>, Vec<u8>, usize)> = (wave..(wave + WAVE).min(chunks))
            .into_par_iter()
            .map(chunk_rows)
            .collect();
        let wave_bytes: usize = rows.iter().map(|(_, flat, _)| flat.len()).sum();
        let (held, reserved) = list.encoded_bytes();
        let after = held + wave_bytes;
        if after > reserved {
            let rows_done = (((wave + WAVE) * CHUNK).min(n)).max(1);
            let projected = (after as f64 * n as f64 / rows_done as f64 * 1.02) as usize;
            list.reserve_bytes(projected.max(after) - held);
        }
        for (lens, flat, entries) in &rows {
            list.push_encoded(flat, lens, *entries);
        }
    }
    Some(list.trimmed())
}

impl<const D: usize> Grid<D> {
    /// Cell coordinates of a linear cell id.
    #[inline]
    fn decode(&self, c: usize) -> [usize; D] {
        let mut coord = [0usize; D];
        let mut rem = c;
        for k in (0..D).rev() {
            coord[k] = rem % self.cells[k];
            rem /= self.cells[k];
        }
        coord
    }

    /// Calls `f(start, end, image)` for each run of particles (in cell order) whose cells lie
    /// within `span` cells of `coord` along every axis and whose boxes come within `cut` of the
    /// point `x` on the first D - 1 axes. Along the last axis the 2 span + 1 cells are adjacent
    /// in the row-major order, so each run is one slice (two where a periodic axis wraps).
    /// `image` is x shifted by the periodic offset of the run's cells (minimum image for every
    /// pair in reach: at least 2 span + 1 cells per periodic axis, each radius below the span).
    /// The offsets advance as an odometer: no divisions.
    #[inline]
    fn for_each_run(
        &self,
        coord: &[usize; D],
        x: &[f64; D],
        cut: f64,
        mut f: impl FnMut(usize, usize, [f64; D]),
    ) {
        let side = 2 * self.span + 1;
        let last = D - 1;
        let mut digits = [0usize; D];
        'odometer: loop {
            let mut id = 0usize;
            let mut image = *x;
            let mut d2 = 0.0;
            let mut valid = true;
            for k in 0..last {
                let m_k = self.cells[k];
                let shifted = coord[k] + digits[k];
                let outside = shifted < self.span || shifted - self.span >= m_k;
                if outside && !self.periodic[k] {
                    valid = false;
                    break;
                }
                let (ck, sh) = if shifted < self.span {
                    (shifted + m_k - self.span, -self.length[k])
                } else if shifted - self.span >= m_k {
                    (shifted - self.span - m_k, self.length[k])
                } else {
                    (shifted - self.span, 0.0)
                };
                image[k] = x[k] - sh;
                let lo = self.lo[k] + ck as f64 * self.width[k];
                let dk = (lo - image[k]).max(image[k] - lo - self.width[k]).max(0.0);
                d2 += dk * dk;
                id = id * m_k + ck;
            }
            if valid && d2 < cut * cut {
                let m = self.cells[last];
                let base = id * m;
                let c = coord[last];
                let span = self.span as isize;
                // Only the cells along the last axis that meet the chord of the ball through
                // this run: |x_last - x_b,last| < sqrt(cut^2 - d2). A millionth of a cell of
                // margin covers the rounding of the cell indices (of the images too).
                let half = (cut * cut - d2).sqrt();
                let t = |y: f64| (y - self.lo[last]) / self.width[last];
                let first = (t(x[last] - half) - 1e-6).floor();
                let end = (t(x[last] + half) + 1e-6).floor();
                let ci = c as isize;
                let lo = if first > (ci - span) as f64 {
                    (first as isize).min(ci)
                } else {
                    ci - span
                };
                let hi = if end < (ci + span) as f64 {
                    (end as isize).max(ci)
                } else {
                    ci + span
                };
                let run = |from: usize, to: usize| {
                    (
                        self.start[base + from] as usize,
                        self.start[base + to + 1] as usize,
                    )
                };
                if self.periodic[last] {
                    if lo < 0 {
                        let (s, e) = run((lo + m as isize) as usize, m - 1);
                        let mut img = image;
                        img[last] = x[last] + self.length[last];
                        f(s, e, img);
                    }
                    let (s, e) = run(lo.max(0) as usize, (hi as usize).min(m - 1));
                    f(s, e, image);
                    if hi >= m as isize {
                        let (s, e) = run(0, hi as usize - m);
                        let mut img = image;
                        img[last] = x[last] - self.length[last];
                        f(s, e, img);
                    }
                } else {
                    let (s, e) = run(lo.max(0) as usize, (hi as usize).min(m - 1));
                    f(s, e, image);
                }
            }
            for k in (0..last).rev() {
                digits[k] += 1;
                if digits[k] < side {
                    continue 'odometer;
                }
                digits[k] = 0;
            }
            break;
        }
    }

    #[inline]
    fn for_each_near(&self, coord: &[usize; D], mut f: impl FnMut(usize, [f64; D], [usize; D])) {
        let side = 2 * self.span + 1;
        // Per axis, the candidate cells (or none past an open edge) and their shifts.
        let mut axis_cells = [[(usize::MAX, 0.0f64); 5]; D];
        for k in 0..D {
            let m_k = self.cells[k];
            for (d, slot) in axis_cells[k].iter_mut().enumerate().take(side) {
                // coord - span + d, shifted by span to stay unsigned.
                let shifted = coord[k] + d;
                *slot = if shifted < self.span {
                    if self.periodic[k] {
                        (shifted + m_k - self.span, -self.length[k])
                    } else {
                        (usize::MAX, 0.0)
                    }
                } else if shifted - self.span >= m_k {
                    if self.periodic[k] {
                        (shifted - self.span - m_k, self.length[k])
                    } else {
                        (usize::MAX, 0.0)
                    }
                } else {
                    (shifted - self.span, 0.0)
                };
            }
        }
        let mut digits = [0usize; D];
        'odometer: loop {
            let mut id = 0usize;
            let mut shift = [0.0; D];
            let mut cc = [0usize; D];
            let mut valid = true;
            for k in 0..D {
                let (ck, sh) = axis_cells[k][digits[k]];
                valid &= ck != usize::MAX;
                cc[k] = ck;
                shift[k] = sh;
                id = id.wrapping_mul(self.cells[k]).wrapping_add(ck);
            }
            if valid {
                f(id, shift, cc);
            }
            // Advance the last axis fastest (row-major ids increase along it).
            for k in (0..D).rev() {
                digits[k] += 1;
                if digits[k] < side {
                    continue 'odometer;
                }
                digits[k] = 0;
            }
            break;
        }
    }
}
