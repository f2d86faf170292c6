//! Kerr spacetime in Cartesian Kerr-Schild coordinates (ingoing, horizon-penetrating).
//!
//! (The formulas are documented on [`KerrSchild`], which is public.)

use crate::error::positive;
use crate::spheroidal::Spheroidal;
use crate::{
    DomainError, ETA, Event, Horizon, Mat4, Metric, MetricDerivs, MetricEval, ParamError, Split3p1,
    check_finite, kerr_outer_horizon,
};

/// Kerr black hole of mass `m` and spin `a` (|a| < m) in Cartesian Kerr-Schild coordinates.
///
/// g_{mu nu} = eta_{mu nu} + f l_mu l_nu (Kerr & Schild 1965; e.g. Visser 2007, eq. 40), with
/// r the Boyer-Lindquist radius, the positive root of (x^2 + y^2) / (r^2 + a^2) + z^2 / r^2 = 1:
///
/// - f = 2 M r^3 / (r^4 + a^2 z^2),
/// - l_mu = (1, (r x + a y) / (r^2 + a^2), (r y - a x) / (r^2 + a^2), z / r).
///
/// l is null for both eta and g, so g^{mu nu} = eta^{mu nu} - f l^mu l^nu with
/// l^mu = eta^{mu nu} l_nu = (-1, l_1, l_2, l_3), and det g = det eta: sqrt(-g) = 1.
/// The spin points along +z for a > 0. At a = 0 this is Schwarzschild in ingoing
/// Eddington-Finkelstein form. The 3+1 split is alpha = 1 / sqrt(1 + f),
/// beta^i = f l_i / (1 + f), gamma_ij = delta_ij + f l_i l_j, gamma^ij = delta_ij - f l_i l_j / (1 + f).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct KerrSchild {
    m: f64,
    a: f64,
}

/// f, l_mu and their derivatives at one point: everything the outputs are built from.
struct Geometry {
    f: f64,
    /// l_mu, mu = 0..3 (l_0 = 1).
    l: [f64; 4],
}

impl KerrSchild {
    /// A black hole of mass `m` > 0 and spin `a` with |a| < m (a = J / M in length units).
    pub fn new(m: f64, a: f64) -> Result<Self, ParamError> {
        let m = positive("kerr_schild", "mass", m)?;
        check_spin("kerr_schild", m, a)?;
        Ok(Self { m, a })
    }

    /// The mass M.
    pub fn mass(&self) -> f64 {
        self.m
    }

    /// The spin parameter a = J / M (length units).
    pub fn spin(&self) -> f64 {
        self.a
    }

    fn geometry(&self, x: &Event) -> (Spheroidal, Geometry) {
        let (a, px, py, pz) = (self.a, x[1], x[2], x[3]);
        let s = Spheroidal::new(a, px, py, pz);
        let r = s.r;
        let r2 = r * r;
        let q = r2 + a * a;
        let f = 2.0 * self.m * r2 * r / (r2 * r2 + a * a * pz * pz);
        let l = [1.0, (r * px + a * py) / q, (r * py - a * px) / q, pz / r];
        (s, Geometry { f, l })
    }

    fn g_dn_of(geo: &Geometry) -> Mat4 {
        let mut g = ETA;
        for mu in 0..4 {
            for nu in mu..4 {
                g[mu][nu] += geo.f * geo.l[mu] * geo.l[nu];
                g[nu][mu] = g[mu][nu];
            }
        }
        g
    }

    fn g_up_of(geo: &Geometry) -> Mat4 {
        let l_up = [-1.0, geo.l[1], geo.l[2], geo.l[3]];
        let mut g = ETA;
        for mu in 0..4 {
            for nu in mu..4 {
                g[mu][nu] -= geo.f * l_up[mu] * l_up[nu];
                g[nu][mu] = g[mu][nu];
            }
        }
        g
    }

    fn split_of(geo: &Geometry) -> Split3p1 {
        let f = geo.f;
        let c = f / (1.0 + f);
        let mut gamma_dn = [[0.0; 3]; 3];
        let mut gamma_up = [[0.0; 3]; 3];
        for i in 0..3 {
            for j in 0..3 {
                let ll = geo.l[i + 1] * geo.l[j + 1];
                let delta = if i == j { 1.0 } else { 0.0 };
                gamma_dn[i][j] = delta + f * ll;
                gamma_up[i][j] = delta - c * ll;
            }
        }
        let alpha = 1.0 / (1.0 + f).sqrt();
        Split3p1 {
            alpha,
            beta_up: [c * geo.l[1], c * geo.l[2], c * geo.l[3]],
            gamma_dn,
            gamma_up,
            // sqrt(-g) = 1 = alpha sqrt(gamma).
            sqrt_gamma: 1.0 / alpha,
        }
    }

    /// d_i g_{mu nu} = (d_i f) l_mu l_nu + f (d_i l_mu l_nu + l_mu d_i l_nu), with q = r^2 + a^2,
    ///   d_i f   = 2 M r^2 [(3 a^2 z^2 - r^4) d_i r - 2 a^2 r z delta_iz] / (r^4 + a^2 z^2)^2,
    ///   d_i l_1 = (x d_i r + r delta_ix + a delta_iy - 2 r l_1 d_i r) / q,
    ///   d_i l_2 = (y d_i r + r delta_iy - a delta_ix - 2 r l_2 d_i r) / q,
    ///   d_i l_3 = delta_iz / r - z d_i r / r^2.
    fn derivs_of(&self, x: &Event, s: &Spheroidal, geo: &Geometry) -> MetricDerivs {
        let (a, px, py, pz) = (self.a, x[1], x[2], x[3]);
        let (r, dr) = (s.r, s.dr);
        let r2 = r * r;
        let q = r2 + a * a;
        let den = r2 * r2 + a * a * pz * pz;
        let l = &geo.l;
        let mut d = MetricDerivs::ZERO;
        for k in 0..3 {
            let (dx, dy, dz) = (
                f64::from(u8::from(k == 0)),
                f64::from(u8::from(k == 1)),
                f64::from(u8::from(k == 2)),
            );
            let df = 2.0
                * self.m
                * r2
                * ((3.0 * a * a * pz * pz - r2 * r2) * dr[k] - 2.0 * a * a * r * pz * dz)
                / (den * den);
            let dl = [
                0.0,
                (px * dr[k] + r * dx + a * dy - 2.0 * r * l[1] * dr[k]) / q,
                (py * dr[k] + r * dy - a * dx - 2.0 * r * l[2] * dr[k]) / q,
                dz / r - pz * dr[k] / r2,
            ];
            for mu in 0..4 {
                for nu in mu..4 {
                    let v = df * l[mu] * l[nu] + geo.f * (dl[mu] * l[nu] + l[mu] * dl[nu]);
                    d.dg_dx[k][mu][nu] = v;
                    d.dg_dx[k][nu][mu] = v;
                }
            }
        }
        d
    }
}

/// Checks |a| < m (strictly: an extremal hole has a degenerate horizon).
pub(crate) fn check_spin(metric: &'static str, m: f64, a: f64) -> Result<(), ParamError> {
    if a.is_finite() && a.abs() < m {
        Ok(())
    } else {
        Err(ParamError {
            metric,
            parameter: "spin",
            value: a,
            requirement: "must satisfy |a| < mass",
        })
    }
}

impl Metric for KerrSchild {
    const NAME: &'static str = "kerr_schild";
    const IS_STATIC: bool = true;
    const IS_FLAT: bool = false;
    const IS_AXISYMMETRIC: bool = true;

    fn g_dn(&self, x: &Event) -> Mat4 {
        Self::g_dn_of(&self.geometry(x).1)
    }
    fn g_up(&self, x: &Event) -> Mat4 {
        Self::g_up_of(&self.geometry(x).1)
    }
    fn sqrt_minus_g(&self, _x: &Event) -> f64 {
        1.0
    }
    fn derivs(&self, x: &Event) -> MetricDerivs {
        let (s, geo) = self.geometry(x);
        self.derivs_of(x, &s, &geo)
    }
    fn split(&self, x: &Event) -> Split3p1 {
        Self::split_of(&self.geometry(x).1)
    }
    fn evaluate(&self, x: &Event) -> MetricEval {
        let (s, geo) = self.geometry(x);
        MetricEval {
            g_dn: Self::g_dn_of(&geo),
            g_up: Self::g_up_of(&geo),
            sqrt_minus_g: 1.0,
            split: Self::split_of(&geo),
            derivs: self.derivs_of(x, &s, &geo),
        }
    }
    fn radial_coordinate(&self, xyz: &crate::Point) -> f64 {
        Spheroidal::new(self.a, xyz[0], xyz[1], xyz[2]).r
    }
    fn horizon(&self) -> Option<Horizon> {
        Some(Horizon {
            radius: kerr_outer_horizon(self.m, self.a),
        })
    }
    /// Kerr-Schild coordinates are regular on and inside the horizon; only the ring
    /// singularity (r = 0, where f diverges) is excluded. Particles inside the horizon are the
    /// excision code's business, see [`Metric::is_inside_horizon`].
    fn check_event(&self, x: &Event) -> Result<(), DomainError> {
        check_finite(x)?;
        let radius = self.radial_coordinate(&[x[1], x[2], x[3]]);
        // Below 1e-6 M the terms of f lose all digits; the region is deep inside any horizon.
        if radius <= 1e-6 * self.m {
            return Err(DomainError::Singular {
                metric: Self::NAME,
                radius,
            });
        }
        Ok(())
    }
}
