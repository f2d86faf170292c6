//! B-spline kernels M4, M5, M6 (Schoenberg 1946; Monaghan & Lattanzio 1985; Price 2012, eqs. 6-8).
//! Normalisations sigma_D for D = 1, 2, 3 are the exact integrals of the shapes below (they agree
//! with Price 2012, table 1).

use crate::{Kernel, by_dim, pos};
use core::f64::consts::PI;

/// Cubic B-spline M4, support 2h: f = (2-q)^3 / 4 - (1-q)^3.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct CubicSpline;

/// Quartic B-spline M5, support 2.5h: f = (5/2-q)^4 - 5 (3/2-q)^4 + 10 (1/2-q)^4.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct QuarticSpline;

/// Quintic B-spline M6, support 3h: f = (3-q)^5 - 6 (2-q)^5 + 15 (1-q)^5.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct QuinticSpline;

impl Kernel for CubicSpline {
    const NAME: &'static str = "M4";
    const SUPPORT: f64 = 2.0;

    #[inline]
    fn shape<const D: usize>(&self, q: f64) -> (f64, f64) {
        let (t2, t1) = (pos(2.0 - q), pos(1.0 - q));
        (
            0.25 * t2 * t2 * t2 - t1 * t1 * t1,
            -0.75 * t2 * t2 + 3.0 * t1 * t1,
        )
    }

    #[inline]
    fn sigma<const D: usize>(&self) -> f64 {
        by_dim::<D>([2.0 / 3.0, 10.0 / (7.0 * PI), 1.0 / PI])
    }
}

impl Kernel for QuarticSpline {
    const NAME: &'static str = "M5";
    const SUPPORT: f64 = 2.5;

    #[inline]
    fn shape<const D: usize>(&self, q: f64) -> (f64, f64) {
        let (t3, t2, t1) = (pos(2.5 - q), pos(1.5 - q), pos(0.5 - q));
        let (c3, c2, c1) = (t3 * t3 * t3, t2 * t2 * t2, t1 * t1 * t1);
        (
            c3 * t3 - 5.0 * c2 * t2 + 10.0 * c1 * t1,
            -4.0 * c3 + 20.0 * c2 - 40.0 * c1,
        )
    }

    #[inline]
    fn sigma<const D: usize>(&self) -> f64 {
        by_dim::<D>([1.0 / 24.0, 96.0 / (1199.0 * PI), 1.0 / (20.0 * PI)])
    }
}

impl Kernel for QuinticSpline {
    const NAME: &'static str = "M6";
    const SUPPORT: f64 = 3.0;

    #[inline]
    fn shape<const D: usize>(&self, q: f64) -> (f64, f64) {
        let (t3, t2, t1) = (pos(3.0 - q), pos(2.0 - q), pos(1.0 - q));
        let (q3, q2, q1) = (t3 * t3 * t3 * t3, t2 * t2 * t2 * t2, t1 * t1 * t1 * t1);
        (
            q3 * t3 - 6.0 * q2 * t2 + 15.0 * q1 * t1,
            -5.0 * q3 + 30.0 * q2 - 75.0 * q1,
        )
    }

    #[inline]
    fn sigma<const D: usize>(&self) -> f64 {
        by_dim::<D>([1.0 / 120.0, 7.0 / (478.0 * PI), 1.0 / (120.0 * PI)])
    }
}
