//! The test state shared by the integrators' tests: one (q, p) pair.

use grsph_integrate::{OdeState, SplitState};

/// (q, p) pairs.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Qp(pub(crate) f64, pub(crate) f64);

impl OdeState for Qp {
    fn axpy(&mut self, a: f64, x: &Self) {
        self.0 += a * x.0;
        self.1 += a * x.1;
    }
    fn lincomb(&mut self, a: f64, b: f64, x: &Self) {
        self.0 = a * self.0 + b * x.0;
        self.1 = a * self.1 + b * x.1;
    }
}

impl SplitState for Qp {
    fn drift(&mut self, a: f64, r: &Self) {
        self.0 += a * r.0;
    }
    fn kick(&mut self, a: f64, r: &Self) {
        self.1 += a * r.1;
    }
    fn position_diff(&self, o: &Self) -> f64 {
        (self.0 - o.0).abs()
    }
    fn momentum_diff(&self, o: &Self) -> f64 {
        (self.1 - o.1).abs()
    }
}
