//! Spatially flat Friedmann-Lemaitre-Robertson-Walker spacetime in comoving Cartesian
//! coordinates with a power-law scale factor.
//!
//! ds^2 = -dt^2 + a(t)^2 (dx^2 + dy^2 + dz^2), a(t) = (t / t0)^p, so
//! d_t g_ij = 2 a da/dt delta_ij = (2 p a^2 / t) delta_ij. p = 2/3 is matter-dominated
//! (Einstein-de Sitter), p = 1/2 radiation-dominated. Defined for t > 0 (big bang at t = 0).

use crate::error::positive;
use crate::{
    DomainError, Event, Mat4, Metric, MetricDerivs, MetricEval, ParamError, Split3p1, check_finite,
};

/// Flat FLRW with a(t) = (t / t0)^p.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Flrw {
    t0: f64,
    p: f64,
}

impl Flrw {
    /// Scale factor normalised to 1 at `t0` > 0, growing as t^`p` (p finite).
    pub fn new(t0: f64, p: f64) -> Result<Self, ParamError> {
        let t0 = positive("flrw", "t0", t0)?;
        if !p.is_finite() {
            return Err(ParamError {
                metric: "flrw",
                parameter: "p",
                value: p,
                requirement: "must be finite",
            });
        }
        Ok(Self { t0, p })
    }

    /// The scale factor a(t) = (t / t0)^p.
    pub fn scale_factor(&self, t: f64) -> f64 {
        (t / self.t0).powf(self.p)
    }

    /// The Hubble rate H = (da/dt) / a = p / t.
    pub fn hubble(&self, t: f64) -> f64 {
        self.p / t
    }

    /// The time at which a(t) = 1.
    pub fn t0(&self) -> f64 {
        self.t0
    }

    /// The power-law exponent p.
    pub fn exponent(&self) -> f64 {
        self.p
    }

    fn diag(g00: f64, gii: f64) -> Mat4 {
        let mut g = [[0.0; 4]; 4];
        g[0][0] = g00;
        for i in 1..4 {
            g[i][i] = gii;
        }
        g
    }
}

impl Metric for Flrw {
    const NAME: &'static str = "flrw";
    const IS_STATIC: bool = false;
    const IS_FLAT: bool = false;
    const IS_AXISYMMETRIC: bool = true;

    fn g_dn(&self, x: &Event) -> Mat4 {
        let a = self.scale_factor(x[0]);
        Self::diag(-1.0, a * a)
    }
    fn g_up(&self, x: &Event) -> Mat4 {
        let a = self.scale_factor(x[0]);
        Self::diag(-1.0, 1.0 / (a * a))
    }
    /// sqrt(-g) = a^3.
    fn sqrt_minus_g(&self, x: &Event) -> f64 {
        self.scale_factor(x[0]).powi(3)
    }
    fn derivs(&self, x: &Event) -> MetricDerivs {
        let a = self.scale_factor(x[0]);
        MetricDerivs {
            dg_dx: [[[0.0; 4]; 4]; 3],
            dg_dt: Self::diag(0.0, 2.0 * self.p * a * a / x[0]),
        }
    }
    fn split(&self, x: &Event) -> Split3p1 {
        let a2 = self.scale_factor(x[0]).powi(2);
        let mut gamma_dn = [[0.0; 3]; 3];
        let mut gamma_up = [[0.0; 3]; 3];
        for i in 0..3 {
            gamma_dn[i][i] = a2;
            gamma_up[i][i] = 1.0 / a2;
        }
        Split3p1 {
            alpha: 1.0,
            beta_up: [0.0; 3],
            gamma_dn,
            gamma_up,
            sqrt_gamma: a2 * a2.sqrt(),
        }
    }
    fn evaluate(&self, x: &Event) -> MetricEval {
        let split = self.split(x);
        MetricEval {
            g_dn: self.g_dn(x),
            g_up: self.g_up(x),
            sqrt_minus_g: split.sqrt_gamma,
            split,
            derivs: self.derivs(x),
        }
    }
    fn check_event(&self, x: &Event) -> Result<(), DomainError> {
        check_finite(x)?;
        if x[0] <= 0.0 {
            return Err(DomainError::TimeOutOfRange {
                metric: Self::NAME,
                t: x[0],
            });
        }
        Ok(())
    }
}
