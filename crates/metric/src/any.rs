//! A spacetime chosen at run time.

use crate::{
    DomainError, Event, Flrw, Horizon, KerrBoyerLindquist, KerrSchild, Mat4, Metric, MetricDerivs,
    MetricEval, Minkowski, SchwarzschildIsotropic, Split3p1,
};

/// Any of the five spacetimes, chosen at run time (a ray tracer reading its scene, say): every
/// [`Metric`] method forwards to the one inside, so results are bitwise those of that type.
/// The structural constants are the ones true of all five: axisymmetric, but not declared static
/// or flat (generic code then keeps the terms those properties would drop, which vanish for the
/// spacetimes that have them; use the concrete type to drop them at compile time).
///
/// ```
/// use grsph_metric::{AnyMetric, KerrSchild, Metric};
///
/// let bh = KerrSchild::new(1.0, 0.5).unwrap();
/// let any = AnyMetric::from(bh);
/// let x = [0.0, 4.0, 1.0, -2.0];
/// assert_eq!(any.g_dn(&x), bh.g_dn(&x));
/// assert_eq!(any.name(), "kerr_schild");
/// ```
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum AnyMetric {
    /// Flat space, Cartesian coordinates.
    Minkowski(Minkowski),
    /// Schwarzschild in isotropic Cartesian coordinates.
    SchwarzschildIsotropic(SchwarzschildIsotropic),
    /// Kerr in Cartesian Kerr-Schild coordinates.
    KerrSchild(KerrSchild),
    /// Kerr in Boyer-Lindquist coordinates, Cartesian-like form.
    KerrBoyerLindquist(KerrBoyerLindquist),
    /// Flat FLRW in comoving Cartesian coordinates.
    Flrw(Flrw),
}

macro_rules! forward {
    ($self:ident, $m:ident => $e:expr) => {
        match $self {
            AnyMetric::Minkowski($m) => $e,
            AnyMetric::SchwarzschildIsotropic($m) => $e,
            AnyMetric::KerrSchild($m) => $e,
            AnyMetric::KerrBoyerLindquist($m) => $e,
            AnyMetric::Flrw($m) => $e,
        }
    };
}

impl AnyMetric {
    /// The inner spacetime's [`Metric::NAME`].
    pub fn name(&self) -> &'static str {
        fn of<M: Metric>(_: &M) -> &'static str {
            M::NAME
        }
        forward!(self, m => of(m))
    }
}

impl Metric for AnyMetric {
    const NAME: &'static str = "any";
    const IS_STATIC: bool = false;
    const IS_FLAT: bool = false;
    const IS_AXISYMMETRIC: bool = true;

    fn g_dn(&self, x: &Event) -> Mat4 {
        forward!(self, m => m.g_dn(x))
    }
    fn g_up(&self, x: &Event) -> Mat4 {
        forward!(self, m => m.g_up(x))
    }
    fn sqrt_minus_g(&self, x: &Event) -> f64 {
        forward!(self, m => m.sqrt_minus_g(x))
    }
    fn derivs(&self, x: &Event) -> MetricDerivs {
        forward!(self, m => m.derivs(x))
    }
    fn radial_coordinate(&self, xyz: &crate::Point) -> f64 {
        forward!(self, m => m.radial_coordinate(xyz))
    }
    fn horizon(&self) -> Option<Horizon> {
        forward!(self, m => m.horizon())
    }
    fn check_event(&self, x: &Event) -> Result<(), DomainError> {
        forward!(self, m => m.check_event(x))
    }
    fn is_inside_horizon(&self, xyz: &crate::Point, factor: f64) -> bool {
        forward!(self, m => m.is_inside_horizon(xyz, factor))
    }
    fn split(&self, x: &Event) -> Split3p1 {
        forward!(self, m => m.split(x))
    }
    fn christoffel(&self, x: &Event) -> [Mat4; 4] {
        forward!(self, m => m.christoffel(x))
    }
    fn evaluate(&self, x: &Event) -> MetricEval {
        forward!(self, m => m.evaluate(x))
    }
}

macro_rules! from_concrete {
    ($($t:ident),*) => {
        $(impl From<$t> for AnyMetric {
            fn from(m: $t) -> Self {
                AnyMetric::$t(m)
            }
        })*
    };
}

from_concrete!(
    Minkowski,
    SchwarzschildIsotropic,
    KerrSchild,
    KerrBoyerLindquist,
    Flrw
);
