//! Schwarzschild spacetime in Cartesian isotropic coordinates.
//!
//! ds^2 = -alpha^2 dt^2 + psi^4 (dx^2 + dy^2 + dz^2) with R = |x|, psi = 1 + M / (2R) and
//! alpha = (1 - M / (2R)) / (1 + M / (2R)); the areal (Schwarzschild) radius is r = R psi^2.
//! The horizon is at R = M / 2 (r = 2M), where alpha = 0: these coordinates are singular there
//! and are used outside it only.

use crate::error::positive;
use crate::{
    DomainError, Event, Horizon, Mat4, Metric, MetricDerivs, MetricEval, ParamError, Split3p1,
    check_finite,
};

/// Schwarzschild black hole of mass `m` in isotropic Cartesian coordinates.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SchwarzschildIsotropic {
    m: f64,
}

/// Radial quantities shared by all outputs.
struct Radial {
    /// Unit radial vector x^i / R.
    n: [f64; 3],
    r_iso: f64,
    psi: f64,
    alpha: f64,
}

impl SchwarzschildIsotropic {
    /// A black hole of mass `m` > 0.
    pub fn new(m: f64) -> Result<Self, ParamError> {
        Ok(Self {
            m: positive("schwarzschild_isotropic", "mass", m)?,
        })
    }

    /// The mass M.
    pub fn mass(&self) -> f64 {
        self.m
    }

    /// Areal (Schwarzschild) radius r = R (1 + M / 2R)^2 of isotropic radius R.
    pub fn areal_radius(&self, r_iso: f64) -> f64 {
        let psi = 1.0 + 0.5 * self.m / r_iso;
        r_iso * psi * psi
    }

    /// Isotropic radius R of areal radius r >= 2M (outer branch):
    /// R = (r - M + sqrt(r^2 - 2 M r)) / 2.
    pub fn isotropic_radius(&self, r_areal: f64) -> f64 {
        0.5 * (r_areal - self.m + (r_areal * r_areal - 2.0 * self.m * r_areal).sqrt())
    }

    fn radial(&self, x: &Event) -> Radial {
        let r_iso = (x[1] * x[1] + x[2] * x[2] + x[3] * x[3]).sqrt();
        let inv = 1.0 / r_iso;
        let h = 0.5 * self.m * inv;
        let psi = 1.0 + h;
        Radial {
            n: [x[1] * inv, x[2] * inv, x[3] * inv],
            r_iso,
            psi,
            alpha: (1.0 - h) / psi,
        }
    }

    fn g_dn_of(rad: &Radial) -> Mat4 {
        let psi4 = rad.psi.powi(4);
        let mut g = [[0.0; 4]; 4];
        g[0][0] = -rad.alpha * rad.alpha;
        for i in 1..4 {
            g[i][i] = psi4;
        }
        g
    }

    fn g_up_of(rad: &Radial) -> Mat4 {
        let ipsi4 = rad.psi.powi(-4);
        let mut g = [[0.0; 4]; 4];
        g[0][0] = -1.0 / (rad.alpha * rad.alpha);
        for i in 1..4 {
            g[i][i] = ipsi4;
        }
        g
    }

    /// d_R alpha = M / (R^2 psi^2) and d_R psi = -M / (2 R^2); d_i = (x^i / R) d_R.
    fn derivs_of(&self, rad: &Radial) -> MetricDerivs {
        let r2 = rad.r_iso * rad.r_iso;
        let dalpha = self.m / (r2 * rad.psi * rad.psi);
        let dpsi = -0.5 * self.m / r2;
        let dg00 = -2.0 * rad.alpha * dalpha;
        let dgii = 4.0 * rad.psi.powi(3) * dpsi;
        let mut d = MetricDerivs::ZERO;
        for k in 0..3 {
            d.dg_dx[k][0][0] = dg00 * rad.n[k];
            for i in 1..4 {
                d.dg_dx[k][i][i] = dgii * rad.n[k];
            }
        }
        d
    }

    fn split_of(rad: &Radial) -> Split3p1 {
        let psi2 = rad.psi * rad.psi;
        let psi4 = psi2 * psi2;
        let mut gamma_dn = [[0.0; 3]; 3];
        let mut gamma_up = [[0.0; 3]; 3];
        for i in 0..3 {
            gamma_dn[i][i] = psi4;
            gamma_up[i][i] = 1.0 / psi4;
        }
        Split3p1 {
            alpha: rad.alpha,
            beta_up: [0.0; 3],
            gamma_dn,
            gamma_up,
            sqrt_gamma: psi4 * psi2,
        }
    }
}

impl Metric for SchwarzschildIsotropic {
    const NAME: &'static str = "schwarzschild_isotropic";
    const IS_STATIC: bool = true;
    const IS_FLAT: bool = false;
    const IS_AXISYMMETRIC: bool = true;

    fn g_dn(&self, x: &Event) -> Mat4 {
        Self::g_dn_of(&self.radial(x))
    }
    fn g_up(&self, x: &Event) -> Mat4 {
        Self::g_up_of(&self.radial(x))
    }
    /// sqrt(-g) = alpha psi^6.
    fn sqrt_minus_g(&self, x: &Event) -> f64 {
        let rad = self.radial(x);
        rad.alpha * rad.psi.powi(6)
    }
    fn derivs(&self, x: &Event) -> MetricDerivs {
        self.derivs_of(&self.radial(x))
    }
    fn split(&self, x: &Event) -> Split3p1 {
        Self::split_of(&self.radial(x))
    }
    fn evaluate(&self, x: &Event) -> MetricEval {
        let rad = self.radial(x);
        let split = Self::split_of(&rad);
        MetricEval {
            g_dn: Self::g_dn_of(&rad),
            g_up: Self::g_up_of(&rad),
            sqrt_minus_g: split.alpha * split.sqrt_gamma,
            split,
            derivs: self.derivs_of(&rad),
        }
    }
    fn horizon(&self) -> Option<Horizon> {
        Some(Horizon {
            radius: 0.5 * self.m,
        })
    }
    fn check_event(&self, x: &Event) -> Result<(), DomainError> {
        check_finite(x)?;
        let radius = self.radial_coordinate(&[x[1], x[2], x[3]]);
        let horizon = 0.5 * self.m;
        if radius <= horizon {
            return Err(DomainError::InsideHorizon {
                metric: Self::NAME,
                radius,
                horizon,
            });
        }
        Ok(())
    }
}
