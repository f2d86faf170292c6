//! Neighbour search for SPH with variable smoothing lengths: linked cells where the search radii
//! are nearly uniform, kiddo's k-d trees otherwise (both give the same lists).
//!
//! # Conventions
//! - Points are `[f64; D]` in the coordinates the SPH code uses (Cartesian-type, no metric: the
//!   SPH kernels are flat-space kernels, Rosswog 2010 after eq. 14).
//! - A [`BoxDomain`] is open or periodic per axis. Periodic axes use the minimum-image
//!   convention, which requires every search radius to be below half the box length (checked).
//! - [`NeighborList`] is compressed sparse row (CSR): for particle a, `neighbors(a)` is the
//!   sorted list of all b != a with |r_ab| < max(R h_a, R h_b), so both the h_a and the h_b terms
//!   of Rosswog (2010) eqs. (30) and (39) are complete. Each row is stored as the gaps between
//!   its indices, one byte for a gap below 128 ([`Row`]): about 1.04 bytes per entry over a
//!   Morton-ordered 3D set, where `u32` indices take four. Rows are read in order.
//! - Results do not depend on the number of threads: every list is sorted by index, and the
//!   order of work never reaches the output.
//! - [`NeighborList::update_rows`] searches again, in place, the rows of some particles (those
//!   whose lists a moving set has outrun) and adds them to their neighbours' rows; rows are
//!   then supersets of the lists above.
//!
//! # Example
//!
//! Ten points on a line with h = 0.06 and support 2h: each sees its two lattice neighbours;
//! in a periodic box the ends see each other.
//!
//! ```
//! use grsph_neighbors::{BoxDomain, build_neighbor_list};
//!
//! let points: Vec<[f64; 1]> = (0..10).map(|i| [i as f64 * 0.1]).collect();
//! let h = vec![0.06; 10];
//! let open = build_neighbor_list(&points, &h, 2.0, BoxDomain::open()).unwrap();
//! assert_eq!(open.neighbors(5).to_vec(), [4, 6]);
//! assert_eq!(open.neighbors(0).to_vec(), [1]);
//! let periodic = BoxDomain::new([0.0], [1.0], [true]);
//! let wrapped = build_neighbor_list(&points, &h, 2.0, periodic).unwrap();
//! assert_eq!(wrapped.neighbors(0).to_vec(), [1, 9]);
//! ```

use kiddo::{ImmutableKdTree, QueryScratch, SquaredEuclidean};
use rayon::prelude::*;

mod domain;
mod grid;
mod row;
mod update;
pub use domain::BoxDomain;
pub use row::{Row, RowIter};
pub use update::RowUpdate;

/// Errors of the neighbour search; each names the particle, axis and value at fault.
#[derive(Debug, Clone, PartialEq)]
pub enum NeighborError {
    /// A coordinate is NaN or infinite.
    NotFinite {
        /// Particle index.
        particle: usize,
        /// Axis (0 = x).
        axis: usize,
        /// The value.
        value: f64,
    },
    /// A point lies outside the box along a periodic axis (wrap positions first).
    OutsidePeriodicBox {
        /// Particle index.
        particle: usize,
        /// Axis (0 = x).
        axis: usize,
        /// The coordinate.
        value: f64,
        /// The box's lower edge.
        lo: f64,
        /// The box's upper edge.
        hi: f64,
    },
    /// A search radius is not below half of a periodic box length (minimum image breaks).
    RadiusTooLarge {
        /// Axis (0 = x).
        axis: usize,
        /// The radius.
        radius: f64,
        /// The box length along that axis.
        length: f64,
    },
    /// A smoothing length is not finite and positive.
    BadSmoothingLength {
        /// Particle index.
        particle: usize,
        /// The value.
        h: f64,
    },
    /// A search radius exceeds the radius the tree was built for.
    TreeRadiusExceeded {
        /// Particle index.
        particle: usize,
        /// The radius asked for.
        radius: f64,
        /// The tree's largest radius.
        max_radius: f64,
    },
    /// More particles (with periodic images) than the tree's u32 items can index.
    TooManyPoints(usize),
    /// The k-d tree could not be built.
    Tree(String),
}

impl core::fmt::Display for NeighborError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            NeighborError::NotFinite {
                particle,
                axis,
                value,
            } => write!(
                f,
                "particle {particle}: coordinate {axis} = {value} is not finite"
            ),
            NeighborError::OutsidePeriodicBox {
                particle,
                axis,
                value,
                lo,
                hi,
            } => write!(
                f,
                "particle {particle}: coordinate {axis} = {value} is outside the periodic box [{lo}, {hi})"
            ),
            NeighborError::RadiusTooLarge {
                axis,
                radius,
                length,
            } => write!(
                f,
                "search radius {radius} is not below half the periodic box length {length} along axis {axis}"
            ),
            NeighborError::BadSmoothingLength { particle, h } => {
                write!(
                    f,
                    "particle {particle}: smoothing length h = {h} must be finite and > 0"
                )
            }
            NeighborError::TreeRadiusExceeded {
                particle,
                radius,
                max_radius,
            } => write!(
                f,
                "particle {particle}: search radius {radius} exceeds the tree's radius {max_radius}"
            ),
            NeighborError::TooManyPoints(n) => write!(f, "{n} points exceed the u32 index range"),
            NeighborError::Tree(e) => write!(f, "k-d tree construction failed: {e}"),
        }
    }
}

impl std::error::Error for NeighborError {}

/// Neighbour lists in compressed sparse row form, each row gap-encoded ([`Row`]; about one
/// byte per entry over a Morton-ordered set, against four for `u32` indices).
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct NeighborList {
    /// `offsets[a]..offsets[a + 1]` is particle a's row in `bytes`.
    offsets: Vec<usize>,
    /// The rows, each as the gaps between its sorted indices (see [`Row`]).
    bytes: Vec<u8>,
    /// The entries of all rows.
    entries: usize,
}

impl NeighborList {
    /// An empty list (no particles) to which rows are appended in particle order with
    /// [`NeighborList::push_row`], with room reserved for `bytes` bytes of rows.
    pub(crate) fn with_capacity(rows: usize, bytes: usize) -> Self {
        let mut offsets = Vec::with_capacity(rows + 1);
        offsets.push(0);
        Self {
            offsets,
            bytes: Vec::with_capacity(bytes),
            entries: 0,
        }
    }

    /// Appends the next particle's row (sorted ascending, no repeats).
    pub(crate) fn push_row(&mut self, row: &[u32]) {
        row::encode(row, &mut self.bytes);
        self.offsets.push(self.bytes.len());
        self.entries += row.len();
    }

    /// Appends rows already encoded: `bytes` holds them one after another, `lens[k]` is the
    /// k-th row's length in bytes and `entries` the entries of them all.
    pub(crate) fn push_encoded(&mut self, bytes: &[u8], lens: &[u32], entries: usize) {
        let mut end = self.bytes.len();
        for &l in lens {
            end += l as usize;
            self.offsets.push(end);
        }
        self.bytes.extend_from_slice(bytes);
        debug_assert_eq!(self.bytes.len(), end);
        self.entries += entries;
    }

    /// Room for `additional` more bytes of rows, reserved exactly (a large block grows in
    /// place).
    pub(crate) fn reserve_bytes(&mut self, additional: usize) {
        self.bytes.reserve_exact(additional);
    }

    /// The bytes of rows held, and the bytes reserved for them.
    pub fn encoded_bytes(&self) -> (usize, usize) {
        (self.bytes.len(), self.bytes.capacity())
    }

    /// A freshly built list without the reservation it did not use. A full build reserves
    /// from an estimate of its entries; the unused part is returned here, so that the lists a
    /// run keeps hold what they list. Large blocks shrink in place (no copy).
    fn trimmed(mut self) -> Self {
        if self.bytes.capacity() - self.bytes.len() > self.bytes.len() / 64 {
            self.bytes.shrink_to_fit();
        }
        self
    }

    /// The neighbours of particle `a` (excluding a itself), sorted.
    #[inline]
    pub fn neighbors(&self, a: usize) -> Row<'_> {
        Row {
            bytes: &self.bytes[self.offsets[a]..self.offsets[a + 1]],
        }
    }

    /// Number of particles.
    pub fn len(&self) -> usize {
        self.offsets.len().saturating_sub(1)
    }

    /// True if there are no particles.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Total number of (directed) neighbour entries.
    pub fn total(&self) -> usize {
        self.entries
    }
}

/// Checks that every coordinate is finite and inside the box along periodic axes.
fn check_points<const D: usize>(
    points: &[[f64; D]],
    domain: &BoxDomain<D>,
) -> Result<(), NeighborError> {
    for (p, x) in points.iter().enumerate() {
        for axis in 0..D {
            if !x[axis].is_finite() {
                return Err(NeighborError::NotFinite {
                    particle: p,
                    axis,
                    value: x[axis],
                });
            }
            if domain.periodic[axis] && !(x[axis] >= domain.lo[axis] && x[axis] < domain.hi[axis]) {
                return Err(NeighborError::OutsidePeriodicBox {
                    particle: p,
                    axis,
                    value: x[axis],
                    lo: domain.lo[axis],
                    hi: domain.hi[axis],
                });
            }
        }
    }
    Ok(())
}

/// A k-d tree over points in a [`BoxDomain`], with periodic images of the points near periodic
/// faces so that a plain radius query finds minimum-image neighbours.
pub struct Search<const D: usize> {
    tree: ImmutableKdTree<f64, D>,
    /// Tree item -> original particle index.
    origin: Vec<u32>,
    domain: BoxDomain<D>,
    max_radius: f64,
}

/// Reusable scratch space for queries (avoids allocation per query): kiddo's traversal stack.
pub struct Scratch<const D: usize> {
    stack: QueryScratch<kiddo::stem_strategy::Eytzinger, f64, D>,
}

impl<const D: usize> Default for Scratch<D> {
    fn default() -> Self {
        Self {
            stack: QueryScratch::new(),
        }
    }
}

impl<const D: usize> Search<D> {
    /// Builds the tree. Queries may use radii up to `max_radius`; along periodic axes it must be
    /// below half the box length, and points must lie in [lo, hi).
    pub fn new(
        points: &[[f64; D]],
        domain: BoxDomain<D>,
        max_radius: f64,
    ) -> Result<Self, NeighborError> {
        check_points(points, &domain)?;
        domain.check_radius(max_radius)?;
        let mut pts: Vec<[f64; D]> = points.to_vec();
        let mut origin: Vec<u32> = (0..points.len())
            .map(|i| u32::try_from(i).map_err(|_| NeighborError::TooManyPoints(points.len())))
            .collect::<Result<_, _>>()?;
        // Images: for each periodic axis in turn, copy every point (including images made for
        // earlier axes, which covers edges and corners) that lies within max_radius of a face.
        for axis in 0..D {
            if !domain.periodic[axis] {
                continue;
            }
            let len = domain.hi[axis] - domain.lo[axis];
            let n = pts.len();
            for k in 0..n {
                let x = pts[k];
                if x[axis] - domain.lo[axis] < max_radius {
                    let mut y = x;
                    y[axis] += len;
                    pts.push(y);
                    origin.push(origin[k]);
                }
                if domain.hi[axis] - x[axis] <= max_radius {
                    let mut y = x;
                    y[axis] -= len;
                    pts.push(y);
                    origin.push(origin[k]);
                }
            }
        }
        if u32::try_from(pts.len()).is_err() {
            return Err(NeighborError::TooManyPoints(pts.len()));
        }
        let tree = ImmutableKdTree::new_from_slice(&pts)
            .map_err(|e| NeighborError::Tree(format!("{e:?}")))?;
        Ok(Self {
            tree,
            origin,
            domain,
            max_radius,
        })
    }

    /// The domain the tree was built for.
    pub fn domain(&self) -> &BoxDomain<D> {
        &self.domain
    }

    /// The largest radius this tree answers correctly.
    pub fn max_radius(&self) -> f64 {
        self.max_radius
    }

    /// Appends to `out` the original indices of all points with minimum-image distance from `q`
    /// strictly below `radius` (which must not exceed `max_radius`), in the tree's visiting
    /// order (deterministic for a given tree). `points` is unused and kept for the API's
    /// symmetry with the tree's construction.
    pub fn within(
        &self,
        points: &[[f64; D]],
        q: &[f64; D],
        radius: f64,
        scratch: &mut Scratch<D>,
        out: &mut Vec<u32>,
    ) {
        debug_assert!(radius <= self.max_radius * (1.0 + 1e-12));
        let _ = points;
        let rr = radius * radius;
        // kiddo reports the squared distance to the stored point, which for an image is the
        // minimum-image distance; membership is decided here with a strict inequality.
        let origin = &self.origin;
        self.tree
            .query(q)
            .within::<SquaredEuclidean<f64>>(rr)
            .unsorted()
            .with_scratch(&mut scratch.stack)
            .visit(|r| {
                if r.distance < rr {
                    out.push(origin[r.item as usize]);
                }
            });
    }
}

/// Checks the points (finite, inside periodic boxes), the smoothing lengths (finite, positive)
/// and the largest radius (below half a periodic box); returns the largest h.
fn check_inputs<const D: usize>(
    points: &[[f64; D]],
    h: &[f64],
    support: f64,
    domain: &BoxDomain<D>,
) -> Result<f64, NeighborError> {
    assert_eq!(points.len(), h.len(), "one smoothing length per point");
    let mut h_max = 0.0f64;
    for (p, &hp) in h.iter().enumerate() {
        if !(hp.is_finite() && hp > 0.0) {
            return Err(NeighborError::BadSmoothingLength { particle: p, h: hp });
        }
        h_max = h_max.max(hp);
    }
    check_points(points, domain)?;
    domain.check_radius(support * h_max)?;
    Ok(h_max)
}

/// Builds, for every particle a, the sorted list of b != a with |r_ab| < max(R h_a, R h_b),
/// where `support` is R (the kernel's support in units of h). Parallel over particles; the
/// result is identical for any number of threads.
pub fn build_neighbor_list<const D: usize>(
    points: &[[f64; D]],
    h: &[f64],
    support: f64,
    domain: BoxDomain<D>,
) -> Result<NeighborList, NeighborError> {
    let h_max = check_inputs(points, h, support, &domain)?;
    // Nearly uniform radii: linked cells give the symmetric rows in one pass. Otherwise (or
    // where the cells would waste too many tests) the k-d tree. Both give the same lists.
    let reach: Vec<f64> = h.iter().map(|&hp| support * hp).collect();
    if let Some(list) = grid::build(points, &reach, &domain, Some(grid::GRID_MAX_WASTE)) {
        return Ok(list);
    }
    let search = Search::new(points, domain, support * h_max)?;
    build_neighbor_list_with(&search, points, h, support)
}

/// As [`build_neighbor_list`], through linked cells wherever they apply, however many distance
/// tests they waste: `Ok(None)` only where they do not apply (a periodic axis shorter than three
/// cells of the largest radius, a grid far larger than the particle count).
/// [`build_neighbor_list`] takes them only where they waste at most a set factor of tests per
/// list entry. For tests and benchmarks; the lists are the same.
pub fn build_neighbor_list_grid<const D: usize>(
    points: &[[f64; D]],
    h: &[f64],
    support: f64,
    domain: BoxDomain<D>,
) -> Result<Option<NeighborList>, NeighborError> {
    check_inputs(points, h, support, &domain)?;
    let reach: Vec<f64> = h.iter().map(|&hp| support * hp).collect();
    Ok(grid::build(points, &reach, &domain, None))
}

/// As [`build_neighbor_list`], always through the k-d tree (for comparisons and benchmarks;
/// the lists are the same).
pub fn build_neighbor_list_tree<const D: usize>(
    points: &[[f64; D]],
    h: &[f64],
    support: f64,
    domain: BoxDomain<D>,
) -> Result<NeighborList, NeighborError> {
    let h_max = check_inputs(points, h, support, &domain)?;
    let search = Search::new(points, domain, support * h_max)?;
    build_neighbor_list_with(&search, points, h, support)
}

/// As [`build_neighbor_list`], reusing a tree built over the same `points` whose
/// `max_radius` is at least `support * max(h)`.
pub fn build_neighbor_list_with<const D: usize>(
    search: &Search<D>,
    points: &[[f64; D]],
    h: &[f64],
    support: f64,
) -> Result<NeighborList, NeighborError> {
    assert_eq!(points.len(), h.len(), "one smoothing length per point");
    for (p, &hp) in h.iter().enumerate() {
        if !(hp.is_finite() && hp > 0.0) {
            return Err(NeighborError::BadSmoothingLength { particle: p, h: hp });
        }
        if support * hp > search.max_radius() * (1.0 + 1e-12) {
            return Err(NeighborError::TreeRadiusExceeded {
                particle: p,
                radius: support * hp,
                max_radius: search.max_radius(),
            });
        }
    }
    // Gather: b within R h_a of a.
    let gather: Vec<Vec<u32>> = (0..points.len())
        .into_par_iter()
        .map_init(Scratch::default, |scratch, a| {
            let mut out = Vec::new();
            search.within(points, &points[a], support * h[a], scratch, &mut out);
            out.retain(|&b| b as usize != a);
            out.sort_unstable();
            out
        })
        .collect();
    Ok(symmetrise(&gather))
}

impl NeighborList {
    /// The symmetric lists from gather lists: `gather[a]` holds, sorted, the b != a with
    /// |r_ab| < R h_a; the result adds every a to the list of each such b (the scatter half),
    /// so that row a holds all b with |r_ab| < max(R h_a, R h_b).
    pub fn from_gather(gather: &[Vec<u32>]) -> Self {
        symmetrise(gather)
    }
}

/// The union of each gather list with its transpose, as CSR with sorted rows.
fn symmetrise(gather: &[Vec<u32>]) -> NeighborList {
    let n = gather.len();
    // Transpose by counting sort: deterministic, independent of threads.
    let mut counts = vec![0usize; n + 1];
    for row in gather {
        for &b in row {
            counts[b as usize + 1] += 1;
        }
    }
    for i in 0..n {
        counts[i + 1] += counts[i];
    }
    let mut fill = counts.clone();
    let mut transposed = vec![0u32; counts[n]];
    for (a, row) in gather.iter().enumerate() {
        for &b in row {
            transposed[fill[b as usize]] = a as u32;
            fill[b as usize] += 1;
        }
    }
    // Rows of the transpose are sorted because a increases monotonically above. Merged a wave
    // of rows at a time, so that the merged rows in flight stay bounded. Each row holds at least
    // its gather entries, so the list is reserved for their total plus an eighth (near-uniform
    // radii need little more), growing as a Vec does beyond that.
    // A byte per entry is what a Morton-ordered set takes (rows of other orders grow the list
    // as a Vec does).
    let mut list = NeighborList::with_capacity(n, counts[n] + counts[n] / 8);
    const ROWS_PER_WAVE: usize = 1 << 15;
    for first in (0..n).step_by(ROWS_PER_WAVE) {
        let rows: Vec<Vec<u32>> = (first..(first + ROWS_PER_WAVE).min(n))
            .into_par_iter()
            .map(|a| merge_sorted(&gather[a], &transposed[counts[a]..counts[a + 1]]))
            .collect();
        for row in rows {
            list.push_row(&row);
        }
    }
    list.trimmed()
}

/// Sorted union without duplicates of two sorted slices.
fn merge_sorted(x: &[u32], y: &[u32]) -> Vec<u32> {
    let mut out = Vec::with_capacity(x.len() + y.len());
    let (mut i, mut j) = (0, 0);
    while i < x.len() && j < y.len() {
        match x[i].cmp(&y[j]) {
            core::cmp::Ordering::Less => {
                out.push(x[i]);
                i += 1;
            }
            core::cmp::Ordering::Greater => {
                out.push(y[j]);
                j += 1;
            }
            core::cmp::Ordering::Equal => {
                out.push(x[i]);
                i += 1;
                j += 1;
            }
        }
    }
    out.extend_from_slice(&x[i..]);
    out.extend_from_slice(&y[j..]);
    out
}
