//! Rebuilding some rows of a candidate list, in place, for the particles whose lists no longer
//! hold (so that a few fast particles do not rebuild everyone's lists).

use crate::row::{self, Row};
use crate::{BoxDomain, NeighborError, NeighborList, Scratch, Search, check_points};
use rayon::prelude::*;

/// Up to this many rows, [`NeighborList::update_rows`] tests every point against each row
/// instead of building k-d trees over all points (see `docs/performance.md` for the measurement).
const BRUTE_ROWS: usize = 32;

/// What [`NeighborList::update_rows`] did.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct RowUpdate {
    /// Rows searched afresh (those asked for).
    pub rows_searched: usize,
    /// Entries added to the rows (to the searched rows and to the others).
    pub entries_added: usize,
}

impl NeighborList {
    /// Searches again the rows of the particles with `redo[a]`, at the current `points`, and
    /// adds them to the rows of their neighbours. Afterwards:
    /// - each row holds every entry it held before (so it stays a superset of whatever it
    ///   covered);
    /// - each row a with `redo[a]` also holds every b != a with |r_ab| < max(C_a, C_b);
    /// - each row b holds every a with `redo[a]` and |r_ab| < max(C_a, C_b);
    /// - rows stay sorted by index, without repeats.
    ///
    /// `reach[a]` is C_a, the search radius of particle a (not a smoothing length). Rows are
    /// then supersets of the symmetric lists [`crate::build_neighbor_list`] gives (entries of
    /// earlier searches are kept), and need not be symmetric any more: a caller that reads each
    /// row as "at least every pair within reach" (and tests the distance) is unaffected. The
    /// result does not depend on the number of threads. The rows are updated in place: beyond
    /// the lists themselves, the call holds the new rows' entries and, for more than
    /// `BRUTE_ROWS` rows, k-d trees over the points (one per class of reaches within a
    /// factor 2, each queried at max(C_a, its largest reach)); fewer rows test every point.
    pub fn update_rows<const D: usize>(
        &mut self,
        points: &[[f64; D]],
        reach: &[f64],
        redo: &[bool],
        domain: BoxDomain<D>,
    ) -> Result<RowUpdate, NeighborError> {
        let n = points.len();
        assert_eq!(reach.len(), n, "one reach per point");
        assert_eq!(redo.len(), n, "one flag per point");
        assert_eq!(self.len(), n, "the list has one row per point");
        let mut c_max = 0.0f64;
        for (p, &c) in reach.iter().enumerate() {
            if !(c.is_finite() && c > 0.0) {
                return Err(NeighborError::BadSmoothingLength { particle: p, h: c });
            }
            c_max = c_max.max(c);
        }
        check_points(points, &domain)?;
        let searched: Vec<u32> = (0..n).filter(|&a| redo[a]).map(|a| a as u32).collect();
        if searched.is_empty() {
            return Ok(RowUpdate::default());
        }
        let fresh: Vec<Vec<u32>> = if searched.len() <= BRUTE_ROWS {
            // A few rows: every point tested, no tree built (the trees' construction, over all
            // points, would cost more than the rows' own tests).
            searched
                .par_iter()
                .map(|&a| {
                    (0..n as u32)
                        .filter(|&b| in_reach(points, reach, &domain, a as usize, b as usize))
                        .collect()
                })
                .collect()
        } else {
            search_rows(points, reach, &searched, domain, c_max)?
        };
        // What each row gains: a searched row its fresh entries; another row b the searched a
        // that found it (the fresh rows are symmetric among the searched ones already).
        let mut slot = vec![u32::MAX; n];
        for (k, &a) in searched.iter().enumerate() {
            slot[a as usize] = k as u32;
        }
        let mut add_count = vec![0usize; n + 1];
        for row in &fresh {
            for &b in row {
                if !redo[b as usize] {
                    add_count[b as usize + 1] += 1;
                }
            }
        }
        for i in 0..n {
            add_count[i + 1] += add_count[i];
        }
        let mut fill = add_count.clone();
        let mut added = vec![0u32; add_count[n]];
        // Ascending a, so every row's additions come out sorted.
        for (k, &a) in searched.iter().enumerate() {
            for &b in &fresh[k] {
                let b = b as usize;
                if !redo[b] {
                    added[fill[b]] = a;
                    fill[b] += 1;
                }
            }
        }
        drop(fill);
        let gain = |a: usize| -> &[u32] {
            if redo[a] {
                &fresh[slot[a] as usize]
            } else {
                &added[add_count[a]..add_count[a + 1]]
            }
        };
        // New offsets: a row without gains keeps its bytes, the others take the encoded sizes
        // of the unions. Only the rows with gains are read (entries are counted from what they
        // add). Their unions are merged again below rather than kept: the rows with gains can
        // be a large part of the list, and holding their encodings would raise the peak.
        let old_offsets = std::mem::take(&mut self.offsets);
        let mut offsets = Vec::with_capacity(n + 1);
        offsets.push(0usize);
        let mut union = Vec::new();
        let mut added = 0;
        for a in 0..n {
            let old = Row {
                bytes: &self.bytes[old_offsets[a]..old_offsets[a + 1]],
            };
            let g = gain(a);
            let l = if g.is_empty() {
                old.encoded_bytes()
            } else {
                union_into(old, g, &mut union);
                added += union.len() - old.len();
                row::encoded_len(&union)
            };
            offsets.push(offsets[a] + l);
        }
        let total = offsets[n];
        // Room for a few more updates beyond this one (an eighth more), so that a run that
        // updates rows at every evaluation does not reallocate at every one.
        if total > self.bytes.capacity() {
            self.bytes
                .reserve_exact(total - self.bytes.len() + total / 8);
        }
        self.bytes.resize(total, 0);
        // Every row grows or keeps its bytes (a gap split in two takes at least its own
        // bytes: ceil(bits(x + y) / 7) <= ceil(bits(x) / 7) + ceil(bits(y) / 7)), so each new
        // range starts at or after its old one: rewriting rows from the last to the first
        // never overwrites a byte not yet read. A row with gains is read whole before it is
        // written. A run of rows without gains moves as one block; below the first row with a
        // gain nothing moves.
        let mut a = n;
        let mut encoded = Vec::new();
        while a > 0 && offsets[a] != old_offsets[a] {
            if gain(a - 1).is_empty() {
                let hi = a;
                while a > 0 && gain(a - 1).is_empty() && offsets[a] != old_offsets[a] {
                    a -= 1;
                }
                self.bytes
                    .copy_within(old_offsets[a]..old_offsets[hi], offsets[a]);
            } else {
                a -= 1;
                let old = Row {
                    bytes: &self.bytes[old_offsets[a]..old_offsets[a + 1]],
                };
                union_into(old, gain(a), &mut union);
                encoded.clear();
                row::encode(&union, &mut encoded);
                debug_assert!(offsets[a] >= old_offsets[a] && offsets[a + 1] >= old_offsets[a + 1]);
                self.bytes[offsets[a]..offsets[a + 1]].copy_from_slice(&encoded);
            }
        }
        self.offsets = offsets;
        self.entries += added;
        Ok(RowUpdate {
            rows_searched: searched.len(),
            entries_added: added,
        })
    }
}

/// The rows of the particles `searched` (sorted, without repeats: every b != a within
/// max(C_a, C_b) of a), from k-d trees over the points, one per class of reaches.
fn search_rows<const D: usize>(
    points: &[[f64; D]],
    reach: &[f64],
    searched: &[u32],
    domain: BoxDomain<D>,
    c_max: f64,
) -> Result<Vec<Vec<u32>>, NeighborError> {
    // b can be within max(C_a, C_b) of a only within max(C_a, C_b). The points are split
    // into classes of reach within a factor 2, each with its own tree queried at
    // max(C_a, the class's largest reach): where reaches spread over decades (a blast
    // wave's shell and the cold gas ahead of it), a short row does not wade through every
    // point within the longest reach.
    let c_min = reach.iter().copied().fold(f64::INFINITY, f64::min);
    let c_redo = searched
        .iter()
        .map(|&a| reach[a as usize])
        .fold(0.0f64, f64::max);
    let class_of = |c: f64| ((c / c_min).log2().floor().max(0.0) as usize).min(63);
    let n_classes = class_of(c_max) + 1;
    let mut members: Vec<Vec<u32>> = vec![Vec::new(); n_classes];
    for (b, &c) in reach.iter().enumerate() {
        members[class_of(c)].push(b as u32);
    }
    let mut classes = Vec::new();
    for m in members.into_iter().filter(|m| !m.is_empty()) {
        let r_class = m.iter().map(|&b| reach[b as usize]).fold(0.0f64, f64::max);
        let pts: Vec<[f64; D]> = m.iter().map(|&b| points[b as usize]).collect();
        let search = Search::new(&pts, domain, r_class.max(c_redo))?;
        classes.push((search, pts, m, r_class));
    }
    let fresh: Vec<Vec<u32>> = searched
        .par_iter()
        .map_init(
            || (Scratch::default(), Vec::new()),
            |(scratch, found), &a| {
                let a = a as usize;
                let mut out = Vec::new();
                for (search, pts, index, r_class) in &classes {
                    found.clear();
                    search.within(pts, &points[a], reach[a].max(*r_class), scratch, found);
                    out.extend(
                        found
                            .iter()
                            .map(|&k| index[k as usize])
                            .filter(|&b| in_reach(points, reach, &domain, a, b as usize)),
                    );
                }
                out.sort_unstable();
                out.dedup();
                out
            },
        )
        .collect();
    Ok(fresh)
}

/// Whether b != a lies within max(C_a, C_b) of a (minimum image on periodic axes).
fn in_reach<const D: usize>(
    points: &[[f64; D]],
    reach: &[f64],
    domain: &BoxDomain<D>,
    a: usize,
    b: usize,
) -> bool {
    if b == a {
        return false;
    }
    let s = domain.separation(&points[a], &points[b]);
    let r2: f64 = s.iter().map(|x| x * x).sum();
    let c = reach[a].max(reach[b]);
    r2 < c * c
}

/// Writes into `out` the sorted union, without repeats, of `old` and the sorted `add`.
fn union_into(old: Row<'_>, add: &[u32], out: &mut Vec<u32>) {
    out.clear();
    let mut j = 0;
    for x in old {
        while j < add.len() && add[j] < x {
            out.push(add[j]);
            j += 1;
        }
        if j < add.len() && add[j] == x {
            j += 1;
        }
        out.push(x);
    }
    out.extend_from_slice(&add[j..]);
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::build_neighbor_list;

    fn brute<const D: usize>(
        points: &[[f64; D]],
        reach: &[f64],
        domain: &BoxDomain<D>,
        a: usize,
    ) -> Vec<u32> {
        // Every pair tested: the search's result without the search.
        (0..points.len())
            .filter(|&b| in_reach(points, reach, domain, a, b))
            .map(|b| b as u32)
            .collect()
    }

    fn lcg(seed: &mut u64) -> f64 {
        *seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (*seed >> 11) as f64 / (1u64 << 53) as f64
    }

    /// Random points in a periodic cube, moved, with a few rows searched again: every row keeps
    /// its old entries, the searched rows hold their exact neighbours at the new positions, the
    /// other rows the searched particles within reach; sorted, no repeats, no self.
    #[test]
    fn searched_rows_are_complete_and_others_gain_them() {
        // Many rows (the k-d trees), a few scattered ones and a few at the ends (every point
        // tested; rows moved as blocks).
        check_update(|a| a % 7 == 3);
        const { assert!(600 / 7 > BRUTE_ROWS) };
        check_update(|a| a % 50 == 3);
        check_update(|a| !(3..597).contains(&a));
    }

    fn check_update(pick: impl Fn(usize) -> bool) {
        let domain = BoxDomain::new([0.0; 3], [1.0; 3], [true; 3]);
        let mut seed = 7u64;
        let n = 600;
        let mut points: Vec<[f64; 3]> = (0..n)
            .map(|_| [lcg(&mut seed), lcg(&mut seed), lcg(&mut seed)])
            .collect();
        let h: Vec<f64> = (0..n).map(|_| 0.06 + 0.06 * lcg(&mut seed)).collect();
        let mut list = build_neighbor_list(&points, &h, 1.0, domain).unwrap();
        let old = list.clone();
        for p in &mut points {
            for x in p.iter_mut() {
                *x = (*x + 0.05 * (lcg(&mut seed) - 0.5)).rem_euclid(1.0);
            }
        }
        let redo: Vec<bool> = (0..n).map(pick).collect();
        let mut reach = h.clone();
        for a in 0..n {
            if redo[a] {
                reach[a] *= 1.2;
            } else {
                reach[a] *= 0.9;
            }
        }
        let update = list.update_rows(&points, &reach, &redo, domain).unwrap();
        assert_eq!(update.rows_searched, redo.iter().filter(|&&r| r).count());
        for a in 0..n {
            let row = list.neighbors(a).to_vec();
            assert!(
                row.windows(2).all(|w| w[0] < w[1]),
                "row {a} sorted, no repeats"
            );
            assert!(!row.contains(&(a as u32)), "row {a} without itself");
            for b in old.neighbors(a) {
                assert!(row.contains(&b), "row {a} keeps {b}");
            }
            let exact = brute(&points, &reach, &domain, a);
            for &b in &exact {
                if redo[a] || redo[b as usize] {
                    assert!(row.contains(&b), "row {a} holds {b}");
                }
            }
            // Nothing beyond the old row and the searched rows' pairs.
            for &b in &row {
                let fresh = (redo[a] || redo[b as usize]) && exact.contains(&b);
                assert!(
                    fresh || old.neighbors(a).contains(b),
                    "row {a}: {b} from nowhere"
                );
            }
        }
        let total: usize = (0..n).map(|a| list.neighbors(a).len()).sum();
        assert_eq!(total, list.total());
        assert_eq!(update.entries_added, list.total() - old.total());
    }

    /// Reaches spread over five factors of two (several reach classes, open box): the
    /// searched rows hold exactly their pairs within max(C_a, C_b), in the short rows and
    /// the long ones, and the other rows gain the searched particles within reach.
    #[test]
    fn rows_are_complete_where_the_reaches_spread_over_decades() {
        let domain = BoxDomain::<2>::open();
        let mut seed = 19u64;
        let n = 800;
        let points: Vec<[f64; 2]> = (0..n).map(|_| [lcg(&mut seed), lcg(&mut seed)]).collect();
        let reach: Vec<f64> = (0..n).map(|_| 0.005 * 32f64.powf(lcg(&mut seed))).collect();
        let mut list = build_neighbor_list(&points, &reach, 1.0, domain).unwrap();
        let old = list.clone();
        // Every third row searched, on the same points: nothing may be lost or invented.
        let redo: Vec<bool> = (0..n).map(|a| a % 3 == 0).collect();
        list.update_rows(&points, &reach, &redo, domain).unwrap();
        assert_eq!(list, old, "the lists were exact already");
        // With the searched rows' reaches doubled, they hold their exact pairs.
        let mut wider = reach.clone();
        for a in 0..n {
            if redo[a] {
                wider[a] *= 2.0;
            }
        }
        list.update_rows(&points, &wider, &redo, domain).unwrap();
        for a in 0..n {
            let exact = brute(&points, &wider, &domain, a);
            let row = list.neighbors(a).to_vec();
            for &b in &exact {
                if redo[a] || redo[b as usize] {
                    assert!(row.contains(&b), "row {a} holds {b}");
                }
            }
            if redo[a] {
                let mut want: Vec<u32> = exact.clone();
                want.extend(old.neighbors(a));
                want.sort_unstable();
                want.dedup();
                assert_eq!(row, want, "row {a}: its exact pairs and its old entries");
            }
        }
    }

    /// With every row searched on unmoved points, the update adds nothing to a full build.
    #[test]
    fn all_rows_on_the_same_points_change_nothing() {
        let domain = BoxDomain::new([0.0; 2], [1.0; 2], [true, false]);
        let mut seed = 3u64;
        let n = 400;
        let points: Vec<[f64; 2]> = (0..n).map(|_| [lcg(&mut seed), lcg(&mut seed)]).collect();
        let h: Vec<f64> = (0..n).map(|_| 0.03 + 0.05 * lcg(&mut seed)).collect();
        let mut list = build_neighbor_list(&points, &h, 1.0, domain).unwrap();
        let old = list.clone();
        let update = list
            .update_rows(&points, &h, &vec![true; n], domain)
            .unwrap();
        assert_eq!(list, old);
        assert_eq!(update.entries_added, 0);
    }

    /// A bad reach is named.
    #[test]
    fn a_bad_reach_is_an_error_naming_the_particle() {
        let points = vec![[0.0], [0.1], [0.2]];
        let mut list = build_neighbor_list(&points, &[0.15; 3], 1.0, BoxDomain::open()).unwrap();
        let e = list
            .update_rows(
                &points,
                &[0.15, f64::NAN, 0.15],
                &[true, false, false],
                BoxDomain::open(),
            )
            .unwrap_err();
        assert!(matches!(
            e,
            NeighborError::BadSmoothingLength { particle: 1, .. }
        ));
    }
}
