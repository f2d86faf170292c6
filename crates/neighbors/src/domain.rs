//! The simulation box: open or periodic per axis.

use crate::NeighborError;

/// An axis-aligned box, periodic or open per axis. Along open axes `lo` and `hi` are only
/// informative (particles may leave); along periodic axes points live in [lo, hi).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BoxDomain<const D: usize> {
    /// Lower corner.
    pub lo: [f64; D],
    /// Upper corner.
    pub hi: [f64; D],
    /// Which axes are periodic.
    pub periodic: [bool; D],
}

impl<const D: usize> BoxDomain<D> {
    /// Open along every axis (no box).
    pub fn open() -> Self {
        Self {
            lo: [f64::NEG_INFINITY; D],
            hi: [f64::INFINITY; D],
            periodic: [false; D],
        }
    }

    /// A box with the given corners, periodic along the axes flagged in `periodic`.
    pub fn new(lo: [f64; D], hi: [f64; D], periodic: [bool; D]) -> Self {
        Self { lo, hi, periodic }
    }

    /// Box length along `axis`.
    #[inline]
    pub fn length(&self, axis: usize) -> f64 {
        self.hi[axis] - self.lo[axis]
    }

    /// The minimum-image separation x_a - x_b.
    #[inline]
    pub fn separation(&self, xa: &[f64; D], xb: &[f64; D]) -> [f64; D] {
        let mut d = [0.0; D];
        for k in 0..D {
            let mut dk = xa[k] - xb[k];
            if self.periodic[k] {
                let len = self.length(k);
                if dk > 0.5 * len {
                    dk -= len;
                } else if dk < -0.5 * len {
                    dk += len;
                }
            }
            d[k] = dk;
        }
        d
    }

    /// Maps a point back into [lo, hi) along periodic axes.
    #[inline]
    pub fn wrap(&self, x: &mut [f64; D]) {
        for k in 0..D {
            if self.periodic[k] {
                let len = self.length(k);
                let mut v = x[k];
                if v < self.lo[k] || v >= self.hi[k] {
                    v = self.lo[k] + (v - self.lo[k]).rem_euclid(len);
                    // rem_euclid can round up to exactly len.
                    if v >= self.hi[k] {
                        v = self.lo[k];
                    }
                }
                x[k] = v;
            }
        }
    }

    /// Checks that `radius` is below half of every periodic box length.
    pub fn check_radius(&self, radius: f64) -> Result<(), NeighborError> {
        for axis in 0..D {
            if self.periodic[axis] && !(radius < 0.5 * self.length(axis)) {
                return Err(NeighborError::RadiusTooLarge {
                    axis,
                    radius,
                    length: self.length(axis),
                });
            }
        }
        Ok(())
    }
}
