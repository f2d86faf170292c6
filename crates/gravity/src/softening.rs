//! Gravitational softening by an SPH kernel: the potential of a mass spread out as the kernel.
//!
//! A particle of mass m and smoothing length h is taken to be the mass distribution
//! rho(r) = m W(r, h) in 3D (the idea of Price & Monaghan 2007, MNRAS 374, 1347; the formulas below
//! are derived here from Gauss's law for the spherical kernel). Its potential is
//! phi(r) = -G m s(r, h), with the softened inverse distance
//!
//!   s(r, h) = psi(q) / h,  psi(q) = m(q) / q + chi(q),  q = r / h,
//!   m(q) = 4 pi sigma int_0^q f(t) t^2 dt   (the mass fraction within r),
//!   chi(q) = 4 pi sigma int_q^R f(t) t dt,
//!
//! where W = sigma f(q) / h^3 and R is the kernel's support. Beyond the support m = 1, chi = 0 and
//! s = 1 / r exactly. The field is -G m s3(r, h) r_vec with s3 = m(q) / r^3, and
//! ds/dh = -chi(q) / h^2, the derivative the grad-h term of adaptive softening needs (Price &
//! Monaghan 2007, whose phi_ab is -s; their equation numbers were not checked here).
//!
//! The three functions are tabulated once per kernel: m(q) / q^3 and chi(q) at 512 R + 1 points
//! in q, integrated exactly (Gauss-Legendre, 8 points, on sub-intervals between multiples of 1/2,
//! where the B-splines change piece: the integrands are polynomials of degree at most 13), and
//! read back by cubic Hermite interpolation with the exact derivatives. Between nodes the
//! functions are smooth, so the interpolation error is of order dq^4 / 384 times their fourth
//! derivative: about 1e-12 relative (the unit tests check 1e-10 against the quadrature).

use grsph_kernel::Kernel;

/// Gauss-Legendre nodes and weights on [-1, 1], 8 points (exact for degree 15).
const GL8: [(f64, f64); 8] = [
    (-0.960_289_856_497_536_3, 0.101_228_536_290_376_26),
    (-0.796_666_477_413_626_7, 0.222_381_034_453_374_47),
    (-0.525_532_409_916_329, 0.313_706_645_877_887_3),
    (-0.183_434_642_495_649_8, 0.362_683_783_378_362),
    (0.183_434_642_495_649_8, 0.362_683_783_378_362),
    (0.525_532_409_916_329, 0.313_706_645_877_887_3),
    (0.796_666_477_413_626_7, 0.222_381_034_453_374_47),
    (0.960_289_856_497_536_3, 0.101_228_536_290_376_26),
];

/// Table nodes per unit of q.
const PER_UNIT: f64 = 512.0;

/// The softened potential and field of one kernel, tabulated in q = r / h.
#[derive(Clone, Debug)]
pub struct Softening {
    name: &'static str,
    support: f64,
    dq: f64,
    inv_dq: f64,
    /// Per node: mu = m(q) / q^3, dmu/dq, chi, dchi/dq.
    table: Vec<[f64; 4]>,
}

/// int_a^b g(t) dt by 8-point Gauss-Legendre on pieces split at multiples of 1/2.
fn integrate(g: &dyn Fn(f64) -> f64, a: f64, b: f64) -> f64 {
    if !(b > a) {
        return 0.0;
    }
    let mut total = 0.0;
    let mut lo = a;
    while lo < b {
        let hi = (((lo * 2.0).floor() + 1.0) * 0.5).min(b);
        let (mid, half) = (0.5 * (lo + hi), 0.5 * (hi - lo));
        total += half * GL8.iter().map(|&(x, w)| w * g(mid + half * x)).sum::<f64>();
        lo = hi;
    }
    total
}

impl Softening {
    /// Tabulates the softening of `kernel` (its 3D normalisation).
    pub fn new<K: Kernel>(kernel: &K) -> Self {
        let support = K::SUPPORT;
        let sigma = kernel.sigma::<3>();
        let four_pi_sigma = 4.0 * std::f64::consts::PI * sigma;
        let f = |q: f64| kernel.shape::<3>(q).0;
        let nodes = (support * PER_UNIT).ceil() as usize;
        let dq = support / nodes as f64;
        let mut table = Vec::with_capacity(nodes + 1);
        for k in 0..=nodes {
            let q = k as f64 * dq;
            let fq = f(q);
            let m = four_pi_sigma * integrate(&|t| f(t) * t * t, 0.0, q);
            let chi = four_pi_sigma * integrate(&|t| f(t) * t, q, support);
            let (mu, dmu) = if k == 0 {
                // m = (4 pi sigma f(0) / 3) q^3 + O(q^4) (f'(0) = 0 for every kernel here).
                (four_pi_sigma * fq / 3.0, 0.0)
            } else {
                let mu = m / (q * q * q);
                (mu, (four_pi_sigma * fq - 3.0 * mu) / q)
            };
            table.push([mu, dmu, chi, -four_pi_sigma * fq * q]);
        }
        Self {
            name: K::NAME,
            support,
            dq,
            inv_dq: 1.0 / dq,
            table,
        }
    }

    /// The kernel's name.
    pub fn kernel_name(&self) -> &'static str {
        self.name
    }

    /// The kernel's support R in units of h: beyond r = R h the softening has no effect.
    pub fn support(&self) -> f64 {
        self.support
    }

    /// (mu, chi) at q < R by cubic Hermite interpolation.
    #[inline]
    fn lookup(&self, q: f64) -> (f64, f64) {
        let x = q * self.inv_dq;
        let k = (x as usize).min(self.table.len() - 2);
        let t = x - k as f64;
        let (a, b) = (&self.table[k], &self.table[k + 1]);
        let (t2, t3) = (t * t, t * t * t);
        let (h00, h10, h01, h11) = (
            2.0 * t3 - 3.0 * t2 + 1.0,
            t3 - 2.0 * t2 + t,
            -2.0 * t3 + 3.0 * t2,
            t3 - t2,
        );
        let d = self.dq;
        (
            h00 * a[0] + h10 * d * a[1] + h01 * b[0] + h11 * d * b[1],
            h00 * a[2] + h10 * d * a[3] + h01 * b[2] + h11 * d * b[3],
        )
    }

    /// The mass fraction m(q) of the kernel within r = q h (1 at and beyond the support).
    pub fn mass_fraction(&self, q: f64) -> f64 {
        if !(q < self.support) {
            return 1.0;
        }
        let q = q.max(0.0);
        self.lookup(q).0 * q * q * q
    }

    /// The softened inverse distance s(r, h) (the potential is -G m s): 1 / r for r >= R h.
    #[inline]
    pub fn inv_r(&self, r: f64, h: f64) -> f64 {
        let q = r / h;
        if !(q < self.support) {
            return 1.0 / r;
        }
        let (mu, chi) = self.lookup(q);
        (mu * q * q + chi) / h
    }

    /// The softened 1 / r^3, s3(r, h) = m(q) / r^3 (the field is -G m s3 r_vec): 1 / r^3 for
    /// r >= R h, finite (mu(0) / h^3) at r = 0.
    #[inline]
    pub fn inv_r3(&self, r: f64, h: f64) -> f64 {
        let q = r / h;
        if !(q < self.support) {
            return 1.0 / (r * r * r);
        }
        self.lookup(q).0 / (h * h * h)
    }

    /// ds/dh = -chi(q) / h^2 (zero beyond the support).
    #[inline]
    pub fn d_inv_r_dh(&self, r: f64, h: f64) -> f64 {
        let q = r / h;
        if !(q < self.support) {
            return 0.0;
        }
        -self.lookup(q).1 / (h * h)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use grsph_kernel::{CubicSpline, QuarticSpline, QuinticSpline, WendlandC4};

    fn check<K: Kernel>(k: K) {
        let s = Softening::new(&k);
        let sigma = k.sigma::<3>();
        let fps = 4.0 * std::f64::consts::PI * sigma;
        let r_sup = K::SUPPORT;
        // The whole mass: exact quadrature of a normalised kernel, round-off only.
        assert!((s.mass_fraction(r_sup * (1.0 - 1e-15)) - 1.0).abs() < 1e-12);
        // Between nodes, against direct quadrature (interpolation error about 1e-12).
        for i in 0..997u32 {
            let q = (f64::from(i) + 0.37) * r_sup / 997.0;
            let m = fps * integrate(&|t| k.shape::<3>(t).0 * t * t, 0.0, q);
            let chi = fps * integrate(&|t| k.shape::<3>(t).0 * t, q, r_sup);
            assert!((s.mass_fraction(q) - m).abs() < 1e-10, "{} q {q}", K::NAME);
            let h = 0.7;
            let psi = if q > 0.0 { m / q + chi } else { chi };
            assert!(
                (s.inv_r(q * h, h) * h - psi).abs() < 1e-10,
                "{} q {q}",
                K::NAME
            );
            assert!((s.d_inv_r_dh(q * h, h) * h * h + chi).abs() < 1e-10);
        }
        // Continuity at the support, and the exact 1/r beyond.
        let h = 0.3;
        let r = r_sup * h;
        assert!((s.inv_r(r * (1.0 - 1e-12), h) - 1.0 / r).abs() < 1e-9 / r);
        assert!((s.inv_r3(r * (1.0 - 1e-12), h) * r.powi(3) - 1.0).abs() < 1e-9);
        assert_eq!(s.inv_r(2.0 * r, h).to_bits(), (1.0 / (2.0 * r)).to_bits());
        assert_eq!(s.d_inv_r_dh(2.0 * r, h).to_bits(), 0f64.to_bits());
        // The field is minus the gradient of the potential: d s / dr = -r s3, by central
        // differences (error O(dr^2) of about 1e-9).
        for q in [0.1, 0.6, 1.0, 1.4, 1.9] {
            let (r, d) = (q * h, 1e-5 * h);
            let ds = (s.inv_r(r + d, h) - s.inv_r(r - d, h)) / (2.0 * d);
            assert!(
                (ds + r * s.inv_r3(r, h)).abs() < 1e-6 * s.inv_r3(r, h) * r,
                "q {q}"
            );
        }
    }

    #[test]
    fn kernels_soften_consistently() {
        check(CubicSpline);
        check(QuarticSpline);
        check(QuinticSpline);
        check(WendlandC4);
    }

    #[test]
    fn m4_against_its_closed_form() {
        // The M4 softened potential in closed form (as tabulated for the cubic spline by Price &
        // Monaghan 2007; integrated independently of the table here), for
        // 0 <= q < 1: psi = 2/3 q^2 - 3/10 q^4 + 1/10 q^5 - 7/5 negated, i.e. -phi h.
        let s = Softening::new(&CubicSpline);
        for q in [0.0f64, 0.25, 0.5, 0.9] {
            let psi = -(2.0 / 3.0 * q * q - 0.3 * q.powi(4) + 0.1 * q.powi(5) - 1.4);
            assert!((s.inv_r(q, 1.0) - psi).abs() < 1e-12, "q {q}");
        }
        for q in [1.1f64, 1.5, 1.9] {
            let psi = -(4.0 / 3.0 * q * q - q.powi(3) + 0.3 * q.powi(4) - q.powi(5) / 30.0 - 1.6
                + 1.0 / (15.0 * q));
            assert!((s.inv_r(q, 1.0) - psi).abs() < 1e-12, "q {q}");
        }
    }
}
