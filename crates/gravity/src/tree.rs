//! The octree: build, moments and the walk.

use crate::{Field, GravityError, Softening, check_inputs};
use rayon::prelude::*;

/// Most particles a leaf holds.
const LEAF_MAX: usize = 8;
/// Deepest level: coincident particles stop the splitting there (a leaf then holds more).
const MAX_DEPTH: u32 = 60;
/// Marks a leaf's `first_child`.
const NO_CHILD: u32 = u32::MAX;

#[derive(Clone, Debug)]
struct Node {
    /// Centre of mass.
    com: [f64; 3],
    mass: f64,
    /// Traceless quadrupole about the centre of mass, sum m (3 d_i d_j - d^2 delta_ij):
    /// xx, yy, zz, xy, xz, yz.
    quad: [f64; 6],
    /// Upper bound of the distance from the centre of mass to any particle of the node.
    bmax: f64,
    /// Largest smoothing length in the node.
    hmax: f64,
    /// The node's particles: `order[start..start + count]`.
    start: u32,
    count: u32,
    /// Children `first_child..first_child + n_children` (contiguous), or `NO_CHILD`.
    first_child: u32,
    n_children: u32,
}

/// A Barnes-Hut octree over a particle set, with monopole and quadrupole moments.
///
/// Built once per set of positions; [`Tree::field`] then walks it for every particle. The build
/// and the walk are deterministic, and each particle's sum runs in a fixed order, so the field
/// does not depend on the number of threads.
#[derive(Clone, Debug)]
pub struct Tree {
    nodes: Vec<Node>,
    order: Vec<u32>,
}

/// Cost of one walk: interactions evaluated.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct WalkStats {
    /// Particle-node interactions through the multipole expansion.
    pub multipole: u64,
    /// Particle-particle interactions (softened, direct).
    pub direct: u64,
}

impl Tree {
    /// Builds the tree over positions `x`, masses `m` and smoothing lengths `h` (all checked:
    /// finite positions, positive finite masses and smoothing lengths, equal lengths).
    pub fn build(x: &[[f64; 3]], m: &[f64], h: &[f64]) -> Result<Self, GravityError> {
        check_inputs(x, m, h)?;
        let n = x.len();
        let mut order: Vec<u32> = (0..n as u32).collect();
        let mut nodes = Vec::with_capacity(2 * n / LEAF_MAX + 1);
        if n == 0 {
            return Ok(Self { nodes, order });
        }
        let (mut lo, mut hi) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
        for p in x {
            for k in 0..3 {
                lo[k] = lo[k].min(p[k]);
                hi[k] = hi[k].max(p[k]);
            }
        }
        let centre: [f64; 3] = core::array::from_fn(|k| 0.5 * (lo[k] + hi[k]));
        let half = (0..3)
            .map(|k| 0.5 * (hi[k] - lo[k]))
            .fold(0.0f64, f64::max)
            .max(f64::MIN_POSITIVE);
        nodes.push(empty_node(0, n as u32));
        let mut scratch = vec![0u32; n];
        split(&mut nodes, 0, &mut order, &mut scratch, x, centre, half, 0);
        moments(&mut nodes, 0, &order, x, m, h);
        Ok(Self { nodes, order })
    }

    /// Number of nodes.
    pub fn node_count(&self) -> usize {
        self.nodes.len()
    }

    /// The gravitational field of the particle set at each of its own particles: the
    /// acceleration and the potential (G times the softened sums; a particle's own mass does
    /// not act on it). `x`, `m`, `h` must be those the tree was built from; `theta` is the
    /// opening angle (a node of bounding radius b at distance d from the particle is used as
    /// a whole when b < theta d and no particle of it is within a kernel support R max(h_a,
    /// h_node) of the particle; else it is opened), in (0, 1].
    pub fn field(
        &self,
        x: &[[f64; 3]],
        m: &[f64],
        h: &[f64],
        soft: &Softening,
        g: f64,
        theta: f64,
    ) -> Result<(Field, WalkStats), GravityError> {
        check_inputs(x, m, h)?;
        if x.len() != self.order.len() {
            return Err(GravityError::LengthMismatch {
                what: "positions against the tree's particles",
                expected: self.order.len(),
                got: x.len(),
            });
        }
        if !(theta > 0.0 && theta <= 1.0) {
            return Err(GravityError::BadOpeningAngle(theta));
        }
        let per: Vec<([f64; 3], f64, WalkStats)> = (0..x.len())
            .into_par_iter()
            .map_init(Vec::new, |stack, a| {
                self.walk(a, x, m, h, soft, theta, stack)
            })
            .collect();
        let mut stats = WalkStats::default();
        let mut field = Field {
            acc: Vec::with_capacity(per.len()),
            potential: Vec::with_capacity(per.len()),
        };
        for (acc, pot, s) in per {
            field.acc.push(acc.map(|c| g * c));
            field.potential.push(g * pot);
            stats.multipole += s.multipole;
            stats.direct += s.direct;
        }
        Ok((field, stats))
    }

    /// One particle's walk: the field (per unit G) at particle a.
    fn walk(
        &self,
        a: usize,
        x: &[[f64; 3]],
        m: &[f64],
        h: &[f64],
        soft: &Softening,
        theta: f64,
        stack: &mut Vec<u32>,
    ) -> ([f64; 3], f64, WalkStats) {
        let xa = x[a];
        let ha = h[a];
        let reach = soft.support();
        let mut acc = [0.0; 3];
        let mut pot = 0.0;
        let mut stats = WalkStats::default();
        stack.clear();
        stack.push(0);
        while let Some(i) = stack.pop() {
            let node = &self.nodes[i as usize];
            let d = [
                xa[0] - node.com[0],
                xa[1] - node.com[1],
                xa[2] - node.com[2],
            ];
            let r2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
            let r = r2.sqrt();
            if node.bmax < theta * r && r - node.bmax >= reach * ha.max(node.hmax) {
                // Monopole and quadrupole: phi = -(M / r + d.Q.d / (2 r^5)),
                // a = -M d / r^3 + Q d / r^5 - 5/2 (d.Q.d) d / r^7.
                let q = &node.quad;
                let qd = [
                    q[0] * d[0] + q[3] * d[1] + q[4] * d[2],
                    q[3] * d[0] + q[1] * d[1] + q[5] * d[2],
                    q[4] * d[0] + q[5] * d[1] + q[2] * d[2],
                ];
                let dqd = d[0] * qd[0] + d[1] * qd[1] + d[2] * qd[2];
                let inv_r = 1.0 / r;
                let inv_r2 = inv_r * inv_r;
                let inv_r3 = inv_r2 * inv_r;
                let inv_r5 = inv_r3 * inv_r2;
                let inv_r7 = inv_r5 * inv_r2;
                for k in 0..3 {
                    acc[k] +=
                        -node.mass * d[k] * inv_r3 + qd[k] * inv_r5 - 2.5 * dqd * d[k] * inv_r7;
                }
                pot -= node.mass * inv_r + 0.5 * dqd * inv_r5;
                stats.multipole += 1;
            } else if node.first_child == NO_CHILD {
                let s = node.start as usize;
                for &b in &self.order[s..s + node.count as usize] {
                    let b = b as usize;
                    if b == a {
                        continue;
                    }
                    let (da, p) = pair(soft, xa, ha, x[b], h[b]);
                    for k in 0..3 {
                        acc[k] -= m[b] * da[k];
                    }
                    pot -= m[b] * p;
                    stats.direct += 1;
                }
            } else {
                // Children pushed last-first, so that they are visited in order.
                for c in (node.first_child..node.first_child + node.n_children).rev() {
                    stack.push(c);
                }
            }
        }
        (acc, pot, stats)
    }
}

/// The softened pair terms of b on a, per unit G m_b: (s3 r_ab, s) with s3 and s the means of
/// the two particles' softenings (symmetric in a and b, so the pair's forces are equal and
/// opposite).
#[inline]
pub(crate) fn pair(
    soft: &Softening,
    xa: [f64; 3],
    ha: f64,
    xb: [f64; 3],
    hb: f64,
) -> ([f64; 3], f64) {
    let d = [xa[0] - xb[0], xa[1] - xb[1], xa[2] - xb[2]];
    let r = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
    let s3 = 0.5 * (soft.inv_r3(r, ha) + soft.inv_r3(r, hb));
    let s = 0.5 * (soft.inv_r(r, ha) + soft.inv_r(r, hb));
    ([s3 * d[0], s3 * d[1], s3 * d[2]], s)
}

fn empty_node(start: u32, count: u32) -> Node {
    Node {
        com: [0.0; 3],
        mass: 0.0,
        quad: [0.0; 6],
        bmax: 0.0,
        hmax: 0.0,
        start,
        count,
        first_child: NO_CHILD,
        n_children: 0,
    }
}

/// Splits node `i` (a cube of half-side `half` about `centre`) into its non-empty octants,
/// recursively, reordering `order` so that each node's particles are contiguous. A stable
/// counting sort per level: deterministic.
fn split(
    nodes: &mut Vec<Node>,
    i: usize,
    order: &mut [u32],
    scratch: &mut [u32],
    x: &[[f64; 3]],
    centre: [f64; 3],
    half: f64,
    depth: u32,
) {
    let (start, count) = (nodes[i].start as usize, nodes[i].count as usize);
    if count <= LEAF_MAX || depth >= MAX_DEPTH {
        return;
    }
    let octant = |p: &[f64; 3]| -> usize {
        usize::from(p[0] >= centre[0])
            | usize::from(p[1] >= centre[1]) << 1
            | usize::from(p[2] >= centre[2]) << 2
    };
    let mut counts = [0usize; 8];
    for &b in &order[start..start + count] {
        counts[octant(&x[b as usize])] += 1;
    }
    let mut offs = [0usize; 8];
    for o in 1..8 {
        offs[o] = offs[o - 1] + counts[o - 1];
    }
    let mut fill = offs;
    for &b in &order[start..start + count] {
        let o = octant(&x[b as usize]);
        scratch[start + fill[o]] = b;
        fill[o] += 1;
    }
    order[start..start + count].copy_from_slice(&scratch[start..start + count]);
    let first = nodes.len() as u32;
    let mut children = Vec::with_capacity(8);
    for o in 0..8 {
        if counts[o] > 0 {
            children.push((o, nodes.len()));
            nodes.push(empty_node((start + offs[o]) as u32, counts[o] as u32));
        }
    }
    nodes[i].first_child = first;
    nodes[i].n_children = children.len() as u32;
    let q = 0.5 * half;
    for (o, c) in children {
        let cc = [
            centre[0] + if o & 1 != 0 { q } else { -q },
            centre[1] + if o & 2 != 0 { q } else { -q },
            centre[2] + if o & 4 != 0 { q } else { -q },
        ];
        split(nodes, c, order, scratch, x, cc, q, depth + 1);
    }
}

/// Fills mass, centre of mass, quadrupole, bounding radius and largest h bottom-up.
fn moments(nodes: &mut [Node], i: usize, order: &[u32], x: &[[f64; 3]], m: &[f64], h: &[f64]) {
    let node = nodes[i].clone();
    if node.first_child == NO_CHILD {
        let s = node.start as usize;
        let idx = &order[s..s + node.count as usize];
        let mass: f64 = idx.iter().map(|&b| m[b as usize]).sum();
        let mut com = [0.0; 3];
        for &b in idx {
            for k in 0..3 {
                com[k] += m[b as usize] * x[b as usize][k];
            }
        }
        for c in &mut com {
            *c /= mass;
        }
        let mut quad = [0.0; 6];
        let (mut bmax, mut hmax) = (0.0f64, 0.0f64);
        for &b in idx {
            let b = b as usize;
            let d = [x[b][0] - com[0], x[b][1] - com[1], x[b][2] - com[2]];
            add_quad(&mut quad, m[b], d);
            bmax = bmax.max((d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt());
            hmax = hmax.max(h[b]);
        }
        let n = &mut nodes[i];
        (n.mass, n.com, n.quad, n.bmax, n.hmax) = (mass, com, quad, bmax, hmax);
        return;
    }
    let children = node.first_child as usize..(node.first_child + node.n_children) as usize;
    for c in children.clone() {
        moments(nodes, c, order, x, m, h);
    }
    let mass: f64 = children.clone().map(|c| nodes[c].mass).sum();
    let mut com = [0.0; 3];
    for c in children.clone() {
        for k in 0..3 {
            com[k] += nodes[c].mass * nodes[c].com[k];
        }
    }
    for c in &mut com {
        *c /= mass;
    }
    let mut quad = [0.0; 6];
    let (mut bmax, mut hmax) = (0.0f64, 0.0f64);
    for c in children {
        let ch = &nodes[c];
        let d = [ch.com[0] - com[0], ch.com[1] - com[1], ch.com[2] - com[2]];
        for k in 0..6 {
            quad[k] += ch.quad[k];
        }
        // Parallel axes: the child's mass at its centre, moved to this node's.
        add_quad(&mut quad, ch.mass, d);
        bmax = bmax.max((d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt() + ch.bmax);
        hmax = hmax.max(ch.hmax);
    }
    let n = &mut nodes[i];
    (n.mass, n.com, n.quad, n.bmax, n.hmax) = (mass, com, quad, bmax, hmax);
}

/// Adds m (3 d_i d_j - d^2 delta_ij) to a quadrupole.
fn add_quad(q: &mut [f64; 6], m: f64, d: [f64; 3]) {
    let d2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
    q[0] += m * (3.0 * d[0] * d[0] - d2);
    q[1] += m * (3.0 * d[1] * d[1] - d2);
    q[2] += m * (3.0 * d[2] * d[2] - d2);
    q[3] += m * 3.0 * d[0] * d[1];
    q[4] += m * 3.0 * d[0] * d[2];
    q[5] += m * 3.0 * d[1] * d[2];
}
