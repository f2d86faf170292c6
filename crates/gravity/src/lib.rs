//! Newtonian self-gravity of a particle set in 3D, softened by an SPH kernel.
//!
//! - [`Softening`]: the potential and field of a mass spread out as an SPH kernel (Price &
//!   Monaghan 2007, MNRAS 374, 1347), with the derivative with respect to h that the grad-h term
//!   of adaptive softening needs.
//! - [`Tree`]: a Barnes-Hut octree (Barnes & Hut 1986, Nature 324, 446) with monopole and
//!   quadrupole moments about each node's centre of mass; a node is used as a whole when its
//!   bounding radius b (from its centre of mass) is below `theta` times the distance d and
//!   none of its particles is within a kernel support of the target (then the softening has no
//!   effect on it); else it is opened. Leaves hold at most 8 particles.
//! - [`direct`]: the O(N^2) sum of the same softened pair terms, the reference the tree is
//!   measured against (and exact momentum conservation: the pair terms are antisymmetric).
//!
//! Conventions: positions, masses and smoothing lengths in any consistent units, G given by the
//! caller (1 in grsph's code units, G = c = M = 1). The potential is Phi_a = -G sum_b m_b
//! s_ab and the acceleration g_a = -G sum_b m_b s3_ab r_ab with r_ab = x_a - x_b, where s_ab and
//! s3_ab are the means of the softened 1/r and 1/r^3 at h_a and h_b (symmetric in a and b). A
//! particle does not act on itself. Beyond R max(h_a, h_b) (R the kernel's support) the pair
//! terms are exactly Newtonian.
//!
//! Results are independent of the number of threads: the tree is built serially and
//! deterministically, and each particle's sum runs in a fixed order.
//!
//! # Example
//!
//! Two particles far apart attract as point masses; the tree's answer equals the direct sum's.
//!
//! ```
//! use grsph_gravity::{Softening, Tree, direct};
//! use grsph_kernel::QuinticSpline;
//!
//! let x = [[0.0, 0.0, 0.0], [2.0, 0.0, 0.0]];
//! let (m, h) = ([1.0, 3.0], [0.1, 0.1]);
//! let soft = Softening::new(&QuinticSpline);
//! let field = direct(&x, &m, &h, &soft, 1.0).unwrap();
//! assert!((field.acc[0][0] - 3.0 / 4.0).abs() < 1e-15);
//! assert!((field.acc[1][0] + 1.0 / 4.0).abs() < 1e-15);
//! let tree = Tree::build(&x, &m, &h).unwrap();
//! let (t, _) = tree.field(&x, &m, &h, &soft, 1.0, 0.5).unwrap();
//! assert_eq!(t.acc, field.acc);
//! ```

mod softening;
mod tree;

pub use softening::Softening;
pub use tree::{Tree, WalkStats};

use rayon::prelude::*;

/// Acceleration and potential at each particle.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Field {
    /// Gravitational acceleration g_a.
    pub acc: Vec<[f64; 3]>,
    /// Gravitational potential Phi_a (without the particle's own contribution).
    pub potential: Vec<f64>,
}

impl Field {
    /// The total momentum rate sum_a m_a g_a (zero for exact pairwise forces).
    pub fn momentum_rate(&self, m: &[f64]) -> [f64; 3] {
        let mut p = [0.0; 3];
        for (a, g) in self.acc.iter().enumerate() {
            for k in 0..3 {
                p[k] += m[a] * g[k];
            }
        }
        p
    }

    /// The potential energy (1/2) sum_a m_a Phi_a.
    pub fn potential_energy(&self, m: &[f64]) -> f64 {
        0.5 * self
            .potential
            .iter()
            .zip(m)
            .map(|(phi, m)| phi * m)
            .sum::<f64>()
    }
}

/// Bad input to the tree or the direct sum.
#[derive(Clone, Debug, PartialEq)]
pub enum GravityError {
    /// A position coordinate is NaN or infinite.
    NotFinite {
        /// Particle index.
        particle: usize,
        /// Axis (0, 1, 2).
        axis: usize,
        /// The value.
        value: f64,
    },
    /// A mass is not positive and finite.
    BadMass {
        /// Particle index.
        particle: usize,
        /// The value.
        mass: f64,
    },
    /// A smoothing length is not positive and finite.
    BadSmoothingLength {
        /// Particle index.
        particle: usize,
        /// The value.
        h: f64,
    },
    /// The opening angle is not in (0, 1].
    BadOpeningAngle(f64),
    /// Arrays of different lengths.
    LengthMismatch {
        /// Which arrays.
        what: &'static str,
        /// The length expected.
        expected: usize,
        /// The length given.
        got: usize,
    },
}

impl core::fmt::Display for GravityError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            Self::NotFinite {
                particle,
                axis,
                value,
            } => write!(
                f,
                "particle {particle}: position x[{axis}] = {value} is not finite"
            ),
            Self::BadMass { particle, mass } => {
                write!(
                    f,
                    "particle {particle}: mass {mass} must be positive and finite"
                )
            }
            Self::BadSmoothingLength { particle, h } => write!(
                f,
                "particle {particle}: smoothing length {h} must be positive and finite"
            ),
            Self::BadOpeningAngle(t) => write!(f, "opening angle theta = {t} must lie in (0, 1]"),
            Self::LengthMismatch {
                what,
                expected,
                got,
            } => write!(f, "{what}: {got} given where {expected} are needed"),
        }
    }
}

impl std::error::Error for GravityError {}

pub(crate) fn check_inputs(x: &[[f64; 3]], m: &[f64], h: &[f64]) -> Result<(), GravityError> {
    for (what, len) in [("masses", m.len()), ("smoothing lengths", h.len())] {
        if len != x.len() {
            return Err(GravityError::LengthMismatch {
                what,
                expected: x.len(),
                got: len,
            });
        }
    }
    for (particle, p) in x.iter().enumerate() {
        for (axis, &value) in p.iter().enumerate() {
            if !value.is_finite() {
                return Err(GravityError::NotFinite {
                    particle,
                    axis,
                    value,
                });
            }
        }
    }
    if let Some((particle, &mass)) = m
        .iter()
        .enumerate()
        .find(|(_, v)| !(**v > 0.0 && v.is_finite()))
    {
        return Err(GravityError::BadMass { particle, mass });
    }
    if let Some((particle, &h)) = h
        .iter()
        .enumerate()
        .find(|(_, v)| !(**v > 0.0 && v.is_finite()))
    {
        return Err(GravityError::BadSmoothingLength { particle, h });
    }
    Ok(())
}

/// The field by direct summation over all pairs (O(N^2), parallel over particles): the same
/// softened pair terms as the tree's leaves.
pub fn direct(
    x: &[[f64; 3]],
    m: &[f64],
    h: &[f64],
    soft: &Softening,
    g: f64,
) -> Result<Field, GravityError> {
    check_inputs(x, m, h)?;
    let per: Vec<([f64; 3], f64)> = (0..x.len())
        .into_par_iter()
        .map(|a| {
            let (mut acc, mut pot) = ([0.0; 3], 0.0);
            for b in 0..x.len() {
                if b == a {
                    continue;
                }
                let (da, p) = tree::pair(soft, x[a], h[a], x[b], h[b]);
                for k in 0..3 {
                    acc[k] -= m[b] * da[k];
                }
                pot -= m[b] * p;
            }
            (acc, pot)
        })
        .collect();
    Ok(Field {
        acc: per.iter().map(|(a, _)| a.map(|c| g * c)).collect(),
        potential: per.iter().map(|(_, p)| g * p).collect(),
    })
}
