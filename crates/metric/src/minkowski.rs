//! Minkowski spacetime in Cartesian coordinates.

use crate::{ETA, Event, Mat4, Metric, MetricDerivs, MetricEval, Split3p1};

/// Flat spacetime, ds^2 = -dt^2 + dx^2 + dy^2 + dz^2.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Minkowski;

const SPLIT: Split3p1 = Split3p1 {
    alpha: 1.0,
    beta_up: [0.0; 3],
    gamma_dn: [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
    gamma_up: [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
    sqrt_gamma: 1.0,
};

impl Metric for Minkowski {
    const NAME: &'static str = "minkowski";
    const IS_STATIC: bool = true;
    const IS_FLAT: bool = true;
    const IS_AXISYMMETRIC: bool = true;

    fn g_dn(&self, _x: &Event) -> Mat4 {
        ETA
    }
    fn g_up(&self, _x: &Event) -> Mat4 {
        ETA
    }
    fn sqrt_minus_g(&self, _x: &Event) -> f64 {
        1.0
    }
    fn derivs(&self, _x: &Event) -> MetricDerivs {
        MetricDerivs::ZERO
    }
    fn split(&self, _x: &Event) -> Split3p1 {
        SPLIT
    }
    fn evaluate(&self, _x: &Event) -> MetricEval {
        MetricEval {
            g_dn: ETA,
            g_up: ETA,
            sqrt_minus_g: 1.0,
            split: SPLIT,
            derivs: MetricDerivs::ZERO,
        }
    }
}
