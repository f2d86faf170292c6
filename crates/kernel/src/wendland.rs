//! Wendland kernels C2, C4, C6 with support 2h (Wendland 1995; Dehnen & Aly 2012, table 1).
//!
//! With s = q / 2 and t = max(1 - s, 0):
//!
//! | kernel | D = 1 (psi_{2,k}) | D = 2, 3 (psi_{3,k}) |
//! |---|---|---|
//! | C2 | t^3 (1 + 3s) | t^4 (1 + 4s) |
//! | C4 | t^5 (1 + 5s + 8s^2) | t^6 (1 + 6s + 35/3 s^2) |
//! | C6 | t^7 (1 + 7s + 19s^2 + 21s^3) | t^8 (1 + 8s + 25s^2 + 32s^3) |
//!
//! The derivatives f'(q) = (1/2) df/ds are factored by hand (see each `shape`); the
//! normalisations are the exact integrals of these shapes.

use crate::{Kernel, by_dim, pos};
use core::f64::consts::PI;

/// Wendland C2, support 2h. With s = q / 2 and t = max(1 - s, 0): f = t^3 (1 + 3s) in 1D
/// (psi_{2,1}), t^4 (1 + 4s) in 2D and 3D (psi_{3,1}); Wendland (1995), Dehnen & Aly (2012,
/// table 1). sigma = 5/8, 7/(4 pi), 21/(16 pi) in 1, 2, 3D.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct WendlandC2;

/// Wendland C4, support 2h. With s = q / 2 and t = max(1 - s, 0): f = t^5 (1 + 5s + 8s^2) in
/// 1D (psi_{2,2}), t^6 (1 + 6s + 35/3 s^2) in 2D and 3D (psi_{3,2}). sigma = 3/4, 9/(4 pi),
/// 495/(256 pi) in 1, 2, 3D.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct WendlandC4;

/// Wendland C6, support 2h. With s = q / 2 and t = max(1 - s, 0): f = t^7 (1 + 7s + 19s^2 +
/// 21s^3) in 1D (psi_{2,3}), t^8 (1 + 8s + 25s^2 + 32s^3) in 2D and 3D (psi_{3,3}). sigma =
/// 55/64, 39/(14 pi), 1365/(512 pi) in 1, 2, 3D.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct WendlandC6;

impl Kernel for WendlandC2 {
    const NAME: &'static str = "WendlandC2";
    const SUPPORT: f64 = 2.0;

    /// D = 1: f' = -6 s t^2. D >= 2: f' = -10 s t^3.
    #[inline]
    fn shape<const D: usize>(&self, q: f64) -> (f64, f64) {
        let s = 0.5 * q;
        let t = pos(1.0 - s);
        let t2 = t * t;
        if D == 1 {
            (t2 * t * (1.0 + 3.0 * s), -6.0 * s * t2)
        } else {
            let t3 = t2 * t;
            (t3 * t * (1.0 + 4.0 * s), -10.0 * s * t3)
        }
    }

    #[inline]
    fn sigma<const D: usize>(&self) -> f64 {
        by_dim::<D>([5.0 / 8.0, 7.0 / (4.0 * PI), 21.0 / (16.0 * PI)])
    }
}

impl Kernel for WendlandC4 {
    const NAME: &'static str = "WendlandC4";
    const SUPPORT: f64 = 2.0;

    /// D = 1: f' = -7 s (1 + 4s) t^4. D >= 2: f' = -(28/3) s (1 + 5s) t^5.
    #[inline]
    fn shape<const D: usize>(&self, q: f64) -> (f64, f64) {
        let s = 0.5 * q;
        let t = pos(1.0 - s);
        let t2 = t * t;
        let t4 = t2 * t2;
        if D == 1 {
            (
                t4 * t * (1.0 + 5.0 * s + 8.0 * s * s),
                -7.0 * s * (1.0 + 4.0 * s) * t4,
            )
        } else {
            let t5 = t4 * t;
            (
                t5 * t * (1.0 + 6.0 * s + 35.0 / 3.0 * s * s),
                -28.0 / 3.0 * s * (1.0 + 5.0 * s) * t5,
            )
        }
    }

    #[inline]
    fn sigma<const D: usize>(&self) -> f64 {
        by_dim::<D>([3.0 / 4.0, 9.0 / (4.0 * PI), 495.0 / (256.0 * PI)])
    }
}

impl Kernel for WendlandC6 {
    const NAME: &'static str = "WendlandC6";
    const SUPPORT: f64 = 2.0;

    /// D = 1: f' = -3 s (3 + 18s + 35s^2) t^6. D >= 2: f' = -11 s (1 + 7s + 16s^2) t^7.
    #[inline]
    fn shape<const D: usize>(&self, q: f64) -> (f64, f64) {
        let s = 0.5 * q;
        let t = pos(1.0 - s);
        let t2 = t * t;
        let t6 = t2 * t2 * t2;
        if D == 1 {
            (
                t6 * t * (1.0 + s * (7.0 + s * (19.0 + 21.0 * s))),
                -3.0 * s * (3.0 + s * (18.0 + 35.0 * s)) * t6,
            )
        } else {
            let t7 = t6 * t;
            (
                t7 * t * (1.0 + s * (8.0 + s * (25.0 + 32.0 * s))),
                -11.0 * s * (1.0 + s * (7.0 + 16.0 * s)) * t7,
            )
        }
    }

    #[inline]
    fn sigma<const D: usize>(&self) -> f64 {
        by_dim::<D>([55.0 / 64.0, 39.0 / (14.0 * PI), 1365.0 / (512.0 * PI)])
    }
}

/// The smoothness of a [`Wendland`] kernel.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum WendlandOrder {
    /// C2 ([`WendlandC2`]).
    #[default]
    C2,
    /// C4 ([`WendlandC4`]).
    C4,
    /// C6 ([`WendlandC6`]).
    C6,
}

/// A Wendland kernel whose order is chosen at run time.
///
/// The three Wendland kernels share the support 2h, so one type can stand for all of them:
/// code generic over the kernel (a whole simulation, in `grsph`) is then compiled once for the
/// three orders instead of three times, for one well-predicted branch per evaluation. Every
/// evaluation is the same arithmetic as the fixed type of that order ([`WendlandC2`],
/// [`WendlandC4`], [`WendlandC6`]), so results agree bit for bit.
///
/// ```
/// use grsph_kernel::{Kernel, Wendland, WendlandC4, WendlandOrder};
///
/// let k = Wendland::new(WendlandOrder::C4);
/// assert_eq!(k.eval::<3>(0.7, 0.5), WendlandC4.eval::<3>(0.7, 0.5));
/// ```
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Wendland {
    /// The order.
    pub order: WendlandOrder,
}

impl Wendland {
    /// The kernel of this order.
    pub const fn new(order: WendlandOrder) -> Self {
        Self { order }
    }
}

impl Kernel for Wendland {
    const NAME: &'static str = "Wendland";
    const SUPPORT: f64 = 2.0;

    #[inline]
    fn shape<const D: usize>(&self, q: f64) -> (f64, f64) {
        match self.order {
            WendlandOrder::C2 => WendlandC2.shape::<D>(q),
            WendlandOrder::C4 => WendlandC4.shape::<D>(q),
            WendlandOrder::C6 => WendlandC6.shape::<D>(q),
        }
    }

    #[inline]
    fn sigma<const D: usize>(&self) -> f64 {
        match self.order {
            WendlandOrder::C2 => WendlandC2.sigma::<D>(),
            WendlandOrder::C4 => WendlandC4.sigma::<D>(),
            WendlandOrder::C6 => WendlandC6.sigma::<D>(),
        }
    }
}
