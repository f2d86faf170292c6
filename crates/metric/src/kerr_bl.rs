//! Kerr spacetime in Boyer-Lindquist coordinates written in Cartesian-like form.
//!
//! The Cartesian-like coordinates are x = sqrt(r^2 + a^2) sin(theta) cos(phi),
//! y = sqrt(r^2 + a^2) sin(theta) sin(phi), z = r cos(theta) with Boyer-Lindquist (t, r, theta, phi)
//! (the form Phantom's GR mode uses; Liptai & Price 2019). Derived in `docs/equations.md`: with
//! Sigma = r^2 + a^2 z^2 / r^2, Delta = r^2 - 2 M r + a^2, q = r^2 + a^2, the flat metric in these
//! oblate-spheroidal coordinates is (Sigma / q) dr^2 + Sigma dtheta^2 + q sin^2(theta) dphi^2, so the
//! Boyer-Lindquist line element becomes
//!   g_{mu nu} = eta_{mu nu} + A n_mu n_nu + B k_mu k_nu,
//!   n_mu = (0, d_i r),  k_mu = (1, a y / q, -a x / q, 0)  (k = dt - a sin^2(theta) dphi),
//!   A = 2 M r Sigma / (Delta q),  B = 2 M r / Sigma.
//! n and k are orthogonal with respect to eta, eta(n, n) = q / Sigma and 1 + B eta(k, k) = Delta / q,
//! so (Sherman-Morrison twice) g^{mu nu} = eta^{mu nu} - c_A N^mu N^nu - c_B K^mu K^nu with
//! N = (0, d_i r), K = (-1, k_1, k_2, 0), c_A = 2 M r Sigma / q^2, c_B = 2 M r q / (Sigma Delta),
//! and det g = -1 (sqrt(-g) = 1). These coordinates are singular at the horizon (Delta = 0).

use crate::error::positive;
use crate::kerr_schild::check_spin;
use crate::spheroidal::Spheroidal;
use crate::{
    DomainError, ETA, Event, Horizon, Mat4, Metric, MetricDerivs, MetricEval, ParamError, Split3p1,
    check_finite, kerr_outer_horizon,
};

/// Kerr black hole of mass `m` and spin `a` (|a| < m) in Cartesian Boyer-Lindquist coordinates.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct KerrBoyerLindquist {
    m: f64,
    a: f64,
    /// Outer and inner horizon radii r_+- = M +- sqrt(M^2 - a^2); Delta = (r - r_+)(r - r_-).
    r_plus: f64,
    r_minus: f64,
}

/// The scalars and covectors every output is built from.
struct Geometry {
    s: Spheroidal,
    sigma: f64,
    delta: f64,
    q: f64,
    a_coef: f64,
    b_coef: f64,
    /// n_mu = (0, d_i r).
    n: [f64; 4],
    /// k_mu.
    k: [f64; 4],
}

impl KerrBoyerLindquist {
    /// A black hole of mass `m` > 0 and spin `a` with |a| < m (a = J / M in length units).
    pub fn new(m: f64, a: f64) -> Result<Self, ParamError> {
        let m = positive("kerr_boyer_lindquist", "mass", m)?;
        check_spin("kerr_boyer_lindquist", m, a)?;
        let r_plus = kerr_outer_horizon(m, a);
        // r_- = a^2 / r_+ avoids the cancellation of M - sqrt(M^2 - a^2) at small spin.
        Ok(Self {
            m,
            a,
            r_plus,
            r_minus: a * a / r_plus,
        })
    }

    /// The mass M.
    pub fn mass(&self) -> f64 {
        self.m
    }

    /// The spin parameter a = J / M (length units).
    pub fn spin(&self) -> f64 {
        self.a
    }

    fn geometry(&self, x: &Event) -> Geometry {
        let (m, a) = (self.m, self.a);
        let s = Spheroidal::new(a, x[1], x[2], x[3]);
        let r = s.r;
        let r2 = r * r;
        let q = r2 + a * a;
        let sigma = r2 + a * a * x[3] * x[3] / r2;
        // Factored form: near the horizon Delta is small and r^2 - 2 M r + a^2 would cancel.
        let delta = (r - self.r_plus) * (r - self.r_minus);
        Geometry {
            sigma,
            delta,
            q,
            a_coef: 2.0 * m * r * sigma / (delta * q),
            b_coef: 2.0 * m * r / sigma,
            n: [0.0, s.dr[0], s.dr[1], s.dr[2]],
            k: [1.0, a * x[2] / q, -a * x[1] / q, 0.0],
            s,
        }
    }

    fn g_dn_of(geo: &Geometry) -> Mat4 {
        let mut g = ETA;
        for mu in 0..4 {
            for nu in mu..4 {
                g[mu][nu] +=
                    geo.a_coef * geo.n[mu] * geo.n[nu] + geo.b_coef * geo.k[mu] * geo.k[nu];
                g[nu][mu] = g[mu][nu];
            }
        }
        g
    }

    /// c_A and c_B of the inverse (module docs).
    fn inverse_coefs(&self, geo: &Geometry) -> (f64, f64) {
        let two_mr = 2.0 * self.m * geo.s.r;
        (
            two_mr * geo.sigma / (geo.q * geo.q),
            two_mr * geo.q / (geo.sigma * geo.delta),
        )
    }

    fn g_up_of(&self, geo: &Geometry) -> Mat4 {
        let (ca, cb) = self.inverse_coefs(geo);
        let k_up = [-1.0, geo.k[1], geo.k[2], 0.0];
        let mut g = ETA;
        for mu in 0..4 {
            for nu in mu..4 {
                g[mu][nu] -= ca * geo.n[mu] * geo.n[nu] + cb * k_up[mu] * k_up[nu];
                g[nu][mu] = g[mu][nu];
            }
        }
        g
    }

    /// alpha^2 = Sigma Delta / (Sigma Delta + 2 M r q), beta^i = c_B k_i / (1 + c_B),
    /// gamma^ij = delta^ij - c_A d_i r d_j r - c_B / (1 + c_B) k_i k_j; each written without
    /// the cancellation that the generic split suffers near the horizon.
    fn split_of(&self, geo: &Geometry) -> Split3p1 {
        let (ca, _) = self.inverse_coefs(geo);
        let sd = geo.sigma * geo.delta;
        let two_mrq = 2.0 * self.m * geo.s.r * geo.q;
        let cb_over = two_mrq / (sd + two_mrq);
        let alpha = (sd / (sd + two_mrq)).sqrt();
        let mut gamma_dn = [[0.0; 3]; 3];
        let mut gamma_up = [[0.0; 3]; 3];
        for i in 0..3 {
            for j in 0..3 {
                let delta = if i == j { 1.0 } else { 0.0 };
                let nn = geo.n[i + 1] * geo.n[j + 1];
                let kk = geo.k[i + 1] * geo.k[j + 1];
                gamma_dn[i][j] = delta + geo.a_coef * nn + geo.b_coef * kk;
                gamma_up[i][j] = delta - ca * nn - cb_over * kk;
            }
        }
        Split3p1 {
            alpha,
            beta_up: [cb_over * geo.k[1], cb_over * geo.k[2], 0.0],
            gamma_dn,
            gamma_up,
            sqrt_gamma: 1.0 / alpha,
        }
    }

    /// d_i g = (d_i A) n n + A (d_i n n + n d_i n) + (d_i B) k k + B (d_i k k + k d_i k) with
    ///   d_i A = A (d_i r / r + d_i Sigma / Sigma - d_i Delta / Delta - d_i q / q),
    ///   d_i B = B (d_i r / r - d_i Sigma / Sigma),
    ///   d_i Sigma = 2 r d_i r + 2 a^2 z delta_iz / r^2 - 2 a^2 z^2 d_i r / r^3,
    ///   d_i Delta = 2 (r - M) d_i r,  d_i q = 2 r d_i r,  d_i n_j = d_i d_j r,
    ///   d_i k_1 = a delta_iy / q - 2 a y r d_i r / q^2,  d_i k_2 = -a delta_ix / q + 2 a x r d_i r / q^2.
    fn derivs_of(&self, x: &Event, geo: &Geometry) -> MetricDerivs {
        let (m, a) = (self.m, self.a);
        let (px, py, pz) = (x[1], x[2], x[3]);
        let r = geo.s.r;
        let dr = geo.s.dr;
        let hess = geo.s.hessian(a, [px, py, pz]);
        let (r2, r3) = (r * r, r * r * r);
        let q = geo.q;
        let mut d = MetricDerivs::ZERO;
        for k in 0..3 {
            let dz = if k == 2 { 1.0 } else { 0.0 };
            let dx = if k == 0 { 1.0 } else { 0.0 };
            let dy = if k == 1 { 1.0 } else { 0.0 };
            let dsigma =
                2.0 * r * dr[k] + 2.0 * a * a * pz * dz / r2 - 2.0 * a * a * pz * pz * dr[k] / r3;
            let ddelta = 2.0 * (r - m) * dr[k];
            let dq = 2.0 * r * dr[k];
            let da = geo.a_coef * (dr[k] / r + dsigma / geo.sigma - ddelta / geo.delta - dq / q);
            let db = geo.b_coef * (dr[k] / r - dsigma / geo.sigma);
            let dn = [0.0, hess[k][0], hess[k][1], hess[k][2]];
            let dkv = [
                0.0,
                a * dy / q - 2.0 * a * py * r * dr[k] / (q * q),
                -a * dx / q + 2.0 * a * px * r * dr[k] / (q * q),
                0.0,
            ];
            let (n, kv) = (&geo.n, &geo.k);
            for mu in 0..4 {
                for nu in mu..4 {
                    let v = da * n[mu] * n[nu]
                        + geo.a_coef * (dn[mu] * n[nu] + n[mu] * dn[nu])
                        + db * kv[mu] * kv[nu]
                        + geo.b_coef * (dkv[mu] * kv[nu] + kv[mu] * dkv[nu]);
                    d.dg_dx[k][mu][nu] = v;
                    d.dg_dx[k][nu][mu] = v;
                }
            }
        }
        d
    }
}

impl Metric for KerrBoyerLindquist {
    const NAME: &'static str = "kerr_boyer_lindquist";
    const IS_STATIC: bool = true;
    const IS_FLAT: bool = false;
    const IS_AXISYMMETRIC: bool = true;

    fn g_dn(&self, x: &Event) -> Mat4 {
        Self::g_dn_of(&self.geometry(x))
    }
    fn g_up(&self, x: &Event) -> Mat4 {
        self.g_up_of(&self.geometry(x))
    }
    fn sqrt_minus_g(&self, _x: &Event) -> f64 {
        1.0
    }
    fn derivs(&self, x: &Event) -> MetricDerivs {
        self.derivs_of(x, &self.geometry(x))
    }
    fn split(&self, x: &Event) -> Split3p1 {
        self.split_of(&self.geometry(x))
    }
    fn evaluate(&self, x: &Event) -> MetricEval {
        let geo = self.geometry(x);
        MetricEval {
            g_dn: Self::g_dn_of(&geo),
            g_up: self.g_up_of(&geo),
            sqrt_minus_g: 1.0,
            split: self.split_of(&geo),
            derivs: self.derivs_of(x, &geo),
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
    fn check_event(&self, x: &Event) -> Result<(), DomainError> {
        check_finite(x)?;
        let radius = self.radial_coordinate(&[x[1], x[2], x[3]]);
        let horizon = kerr_outer_horizon(self.m, self.a);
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
