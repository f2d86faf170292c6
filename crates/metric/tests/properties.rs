//! Property tests run over every spacetime by one macro: algebraic identities at round-off, the
//! 3+1 split, closed-form derivatives against finite differences, and the structural constants.
//!
//! Events are drawn outside horizons, log-uniformly in radius from 1.01 r_H to 50 r_H (so about
//! a tenth of them lie within 1.5 r_H), isotropically in angle; for Kerr a separate property
//! samples the ergosphere.

// Exact float comparisons here are deliberate: they assert bitwise-identical results.
#![allow(clippy::float_cmp)]

use grsph_metric::{
    Event, Flrw, KerrBoyerLindquist, KerrSchild, Mat4, Metric, Minkowski, SchwarzschildIsotropic,
};
use nalgebra::{Matrix3, Matrix4};
use proptest::prelude::*;

const EPS: f64 = f64::EPSILON;

/// How to draw events for one spacetime, and the local length and time scales over which its
/// components vary (used to choose finite-difference steps).
trait Sampler: Copy + core::fmt::Debug {
    /// Map four uniform numbers in [0, 1) to an event in the valid domain.
    fn event(&self, u: [f64; 4]) -> Event;
    /// Length over which g varies appreciably near `x` (distance to the nearest singularity of
    /// the coordinates, at most the radius).
    fn length_scale(&self, x: &Event) -> f64;
    /// Time over which g varies appreciably near `x`.
    fn time_scale(&self, x: &Event) -> f64;
}

/// Cube of half-width 10 around the origin, t in [0.1, 10] log-uniformly.
#[derive(Clone, Copy, Debug)]
struct Cube;

impl Sampler for Cube {
    fn event(&self, u: [f64; 4]) -> Event {
        [
            0.1 * 100f64.powf(u[0]),
            20.0 * u[1] - 10.0,
            20.0 * u[2] - 10.0,
            20.0 * u[3] - 10.0,
        ]
    }
    fn length_scale(&self, _x: &Event) -> f64 {
        1.0
    }
    fn time_scale(&self, x: &Event) -> f64 {
        x[0]
    }
}

/// Black-hole exterior: radius log-uniform in [1.01, 50] r_H. `spheroidal` places the point at
/// Boyer-Lindquist radius r via x = sqrt(r^2 + a^2) sin(theta) cos(phi), z = r cos(theta).
#[derive(Clone, Copy, Debug)]
struct Exterior {
    r_h: f64,
    spin: f64,
    /// Whether g is singular at the horizon in these coordinates (Boyer-Lindquist, isotropic).
    singular_horizon: bool,
}

impl Exterior {
    fn radius(&self, x: &Event) -> f64 {
        let (px, py, pz) = (x[1], x[2], x[3]);
        let a2 = self.spin * self.spin;
        let b = px * px + py * py + pz * pz - a2;
        (0.5 * (b + (b * b + 4.0 * a2 * pz * pz).sqrt())).sqrt()
    }
}

impl Sampler for Exterior {
    fn event(&self, u: [f64; 4]) -> Event {
        let r = self.r_h * 1.01 * (50.0f64 / 1.01).powf(u[1]);
        let cos_th = 1.0 - 2.0 * u[2];
        let sin_th = (1.0 - cos_th * cos_th).max(0.0).sqrt();
        let phi = std::f64::consts::TAU * u[3];
        let rho = (r * r + self.spin * self.spin).sqrt();
        [
            10.0 * u[0],
            rho * sin_th * phi.cos(),
            rho * sin_th * phi.sin(),
            r * cos_th,
        ]
    }
    fn length_scale(&self, x: &Event) -> f64 {
        let r = self.radius(x);
        if self.singular_horizon {
            // Distance to the horizon in Cartesian terms: |grad r| <= sqrt(r^2 + a^2) / r.
            let grad_max = (r * r + self.spin * self.spin).sqrt() / r;
            ((r - self.r_h) / grad_max).min(r)
        } else {
            // Kerr-Schild is regular at the horizon; the ring singularity at r = 0 sets the scale.
            0.5 * r
        }
    }
    fn time_scale(&self, _x: &Event) -> f64 {
        1.0
    }
}

fn mat4(g: &Mat4) -> Matrix4<f64> {
    Matrix4::from_fn(|i, j| g[i][j])
}

fn max_abs(g: &Mat4) -> f64 {
    g.iter().flatten().fold(0.0f64, |m, v| m.max(v.abs()))
}

/// Sixth-order central difference of g_{mu nu} along coordinate `dir` (0 = t) with step `step`:
/// f' = [-f(-3) + 9 f(-2) - 45 f(-1) + 45 f(1) - 9 f(2) + f(3)] / (60 step) + O(step^6).
/// Also returns the largest |g| seen on the stencil, which sets the round-off error.
fn fd_derivative<M: Metric>(metric: &M, x: &Event, dir: usize, step: f64) -> (Mat4, f64) {
    const W: [(f64, f64); 6] = [
        (-3.0, -1.0),
        (-2.0, 9.0),
        (-1.0, -45.0),
        (1.0, 45.0),
        (2.0, -9.0),
        (3.0, 1.0),
    ];
    let mut d = [[0.0; 4]; 4];
    let mut big = 0.0f64;
    for (off, w) in W {
        let mut y = *x;
        y[dir] += off * step;
        let g = metric.g_dn(&y);
        big = big.max(max_abs(&g));
        for mu in 0..4 {
            for nu in 0..4 {
                d[mu][nu] += w * g[mu][nu] / (60.0 * step);
            }
        }
    }
    (d, big)
}

/// Checks closed-form derivatives against `fd_derivative` with step 1e-3 of the local scale L.
/// Error budget: truncation (step^6 / 140) |g^(7)| <= 36 (step / L)^6 G / L for components
/// analytic within a radius L (Cauchy: |g^(7)| <= 7! G / L^7), about 4e-17 G / L here; round-off
/// about 2 eps G / step from the stencil weights times the few-ulp error of each evaluation.
/// Near a coordinate singularity each evaluation of g is itself ill-conditioned: its relative
/// error grows as the condition number kappa = |x| / L (e.g. Delta = (r - r_+)(r - r_-) inherits
/// the absolute error eps r of r). The tolerance, 100 eps kappa G / step + 36 (step / L)^6 G / L,
/// is therefore round-off dominated.
fn check_derivatives<M: Metric, S: Sampler>(metric: &M, sampler: &S, x: &Event) {
    let exact = metric.derivs(x);
    for dir in 0..4 {
        let scale = if dir == 0 {
            sampler.time_scale(x)
        } else {
            sampler.length_scale(x)
        };
        let step = 1e-3 * scale;
        let (fd, big) = fd_derivative(metric, x, dir, step);
        let g_scale = 1.0 + big;
        let extent = x.iter().skip(1).map(|c| c * c).sum::<f64>().sqrt();
        let kappa = if dir == 0 {
            1.0
        } else {
            (extent / scale).max(1.0)
        };
        let tol = 100.0 * EPS * kappa * g_scale / step + 36.0 * 1e-18 * g_scale / scale;
        let closed = if dir == 0 {
            exact.dg_dt
        } else {
            exact.dg_dx[dir - 1]
        };
        for mu in 0..4 {
            for nu in 0..4 {
                let err = (closed[mu][nu] - fd[mu][nu]).abs();
                assert!(
                    err <= tol,
                    "{}: d g_{mu}{nu} / d x^{dir} at {x:?}: closed form {} vs finite difference {} \
                     (error {err:e} > tolerance {tol:e})",
                    M::NAME,
                    closed[mu][nu],
                    fd[mu][nu]
                );
            }
        }
    }
}

fn check_identities<M: Metric>(metric: &M, x: &Event) {
    metric
        .check_event(x)
        .unwrap_or_else(|e| panic!("sampled event rejected: {e}"));
    let g = metric.g_dn(x);
    let gi = metric.g_up(x);
    let big = max_abs(&g) * max_abs(&gi);
    // g_dn g_up = 1: each entry is a sum of four products, so round-off is a few eps times
    // max|g| max|g^-1| (the condition number, large near a coordinate singularity).
    for mu in 0..4 {
        for nu in 0..4 {
            let s: f64 = (0..4).map(|k| g[mu][k] * gi[k][nu]).sum();
            let target = if mu == nu { 1.0 } else { 0.0 };
            assert!(
                (s - target).abs() <= 16.0 * EPS * big,
                "{}: (g g^-1)_{mu}{nu} = {s} at {x:?}",
                M::NAME
            );
            assert_eq!(g[mu][nu].to_bits(), g[nu][mu].to_bits(), "g_dn symmetric");
            assert_eq!(gi[mu][nu].to_bits(), gi[nu][mu].to_bits(), "g_up symmetric");
        }
    }
    // sqrt(-g) against nalgebra's LU determinant (relative round-off of a 4x4 determinant of
    // condition number kappa is a few eps kappa; kappa <= max|g| max|g^-1| times 4).
    let det = mat4(&g).determinant();
    let sg = metric.sqrt_minus_g(x);
    assert!(
        ((-det).sqrt() - sg).abs() <= 64.0 * EPS * big * sg,
        "{}: sqrt(-det g) = {} but sqrt_minus_g = {sg} at {x:?}",
        M::NAME,
        (-det).sqrt()
    );
    // 3+1 split.
    let s = metric.split(x);
    assert!(
        s.alpha > 0.0 && s.alpha.is_finite(),
        "alpha = {} at {x:?}",
        s.alpha
    );
    let gam = Matrix3::from_fn(|i, j| s.gamma_dn[i][j]);
    assert!(
        gam.cholesky().is_some(),
        "{}: gamma_ij not positive definite at {x:?}",
        M::NAME
    );
    assert!(
        (s.alpha * s.sqrt_gamma - sg).abs() <= 8.0 * EPS * sg,
        "sqrt(-g) = alpha sqrt(gamma)"
    );
    let det3 = gam.determinant();
    assert!(
        (det3.sqrt() - s.sqrt_gamma).abs() <= 64.0 * EPS * big * s.sqrt_gamma,
        "{}: sqrt(det gamma) = {} vs sqrt_gamma = {} at {x:?}",
        M::NAME,
        det3.sqrt(),
        s.sqrt_gamma
    );
    // g_00 = -alpha^2 + beta_k beta^k and g_0i = beta_i = gamma_ij beta^j; gamma^ij gamma_jk = 1.
    let beta_dn: Vec<f64> = (0..3)
        .map(|i| (0..3).map(|j| s.gamma_dn[i][j] * s.beta_up[j]).sum())
        .collect();
    let bb: f64 = (0..3).map(|i| beta_dn[i] * s.beta_up[i]).sum();
    let scale = 1.0 + big;
    assert!(
        (g[0][0] - (-s.alpha * s.alpha + bb)).abs() <= 16.0 * EPS * scale,
        "{}: g_00 vs split at {x:?}",
        M::NAME
    );
    for i in 0..3 {
        assert!(
            (g[0][i + 1] - beta_dn[i]).abs() <= 16.0 * EPS * scale,
            "g_0i = beta_i"
        );
        for k in 0..3 {
            let p: f64 = (0..3).map(|j| s.gamma_up[i][j] * s.gamma_dn[j][k]).sum();
            let target = if i == k { 1.0 } else { 0.0 };
            assert!(
                (p - target).abs() <= 16.0 * EPS * scale,
                "{}: (gamma^-1 gamma)_{i}{k} = {p} at {x:?}",
                M::NAME
            );
        }
    }
    // The combined evaluation is the same computation, bit for bit.
    let e = metric.evaluate(x);
    assert_eq!(e.g_dn, g);
    assert_eq!(e.g_up, gi);
    assert_eq!(e.split, s);
    assert_eq!(e.derivs, metric.derivs(x));
    assert_eq!(e.sqrt_minus_g.to_bits(), sg.to_bits());
}

/// The structural constants are true: static means d_t g = 0 exactly, flat means all derivatives
/// vanish, axisymmetric means the Lie derivative of g along xi = x d_y - y d_x vanishes:
/// (L_xi g)_{mu nu} = xi^k d_k g_{mu nu} + g_{k nu} d_mu xi^k + g_{mu k} d_nu xi^k, with
/// d_x xi^y = 1, d_y xi^x = -1 (round-off of the closed-form derivatives times |x|).
fn check_constants<M: Metric>(metric: &M, x: &Event) {
    let d = metric.derivs(x);
    if M::IS_STATIC {
        assert!(
            d.dg_dt.iter().flatten().all(|v| *v == 0.0),
            "static: d_t g = 0"
        );
    }
    if M::IS_FLAT {
        assert!(
            d.dg_dx.iter().flatten().flatten().all(|v| *v == 0.0),
            "flat: all derivatives vanish"
        );
    }
    if M::IS_AXISYMMETRIC {
        let g = metric.g_dn(x);
        let xi = [0.0, -x[2], x[1], 0.0];
        // d_mu xi^k as a matrix dxi[mu][k].
        let mut dxi = [[0.0; 4]; 4];
        dxi[1][2] = 1.0;
        dxi[2][1] = -1.0;
        let dscale = d.dg_dx.iter().map(max_abs).fold(0.0, f64::max);
        let r = (x[1] * x[1] + x[2] * x[2]).sqrt();
        let tol = 32.0 * EPS * (dscale * r + max_abs(&g));
        for mu in 0..4 {
            for nu in 0..4 {
                let mut lie = 0.0;
                for k in 1..4 {
                    lie += xi[k] * d.dg_dx[k - 1][mu][nu];
                }
                for k in 0..4 {
                    lie += g[k][nu] * dxi[mu][k] + g[mu][k] * dxi[nu][k];
                }
                assert!(
                    lie.abs() <= tol,
                    "{}: Lie derivative along x d_y - y d_x: ({mu},{nu}) = {lie:e} at {x:?}",
                    M::NAME
                );
            }
        }
    }
}

fn unit4() -> impl Strategy<Value = [f64; 4]> {
    [0.0..1.0f64, 0.0..1.0f64, 0.0..1.0f64, 0.0..1.0f64]
}

macro_rules! spacetime_suite {
    ($name:ident, $metric:expr, $sampler:expr) => {
        mod $name {
            use super::*;

            proptest! {
                #![proptest_config(ProptestConfig::with_cases(512))]

                #[test]
                fn identities_and_split(u in unit4()) {
                    let (m, s) = ($metric, $sampler);
                    check_identities(&m, &s.event(u));
                }

                #[test]
                fn derivatives_match_finite_differences(u in unit4()) {
                    let (m, s) = ($metric, $sampler);
                    check_derivatives(&m, &s, &s.event(u));
                }

                #[test]
                fn structural_constants_hold(u in unit4()) {
                    let (m, s) = ($metric, $sampler);
                    check_constants(&m, &s.event(u));
                }
            }
        }
    };
}

fn kerr_exterior(m: f64, a: f64, singular_horizon: bool) -> Exterior {
    Exterior {
        r_h: m + (m * m - a * a).sqrt(),
        spin: a,
        singular_horizon,
    }
}

spacetime_suite!(minkowski, Minkowski, Cube);
spacetime_suite!(
    schwarzschild_isotropic,
    SchwarzschildIsotropic::new(1.0).unwrap(),
    Exterior {
        r_h: 0.5,
        spin: 0.0,
        singular_horizon: true
    }
);
spacetime_suite!(
    schwarzschild_isotropic_m3,
    SchwarzschildIsotropic::new(3.0).unwrap(),
    Exterior {
        r_h: 1.5,
        spin: 0.0,
        singular_horizon: true
    }
);
spacetime_suite!(
    kerr_schild_a09,
    KerrSchild::new(1.0, 0.9).unwrap(),
    kerr_exterior(1.0, 0.9, false)
);
spacetime_suite!(
    kerr_schild_retro_m2,
    KerrSchild::new(2.0, -1.99).unwrap(),
    kerr_exterior(2.0, -1.99, false)
);
spacetime_suite!(
    kerr_schild_a0,
    KerrSchild::new(1.0, 0.0).unwrap(),
    kerr_exterior(1.0, 0.0, false)
);
spacetime_suite!(
    kerr_bl_a09,
    KerrBoyerLindquist::new(1.0, 0.9).unwrap(),
    kerr_exterior(1.0, 0.9, true)
);
spacetime_suite!(
    kerr_bl_retro_m2,
    KerrBoyerLindquist::new(2.0, -1.99).unwrap(),
    kerr_exterior(2.0, -1.99, true)
);
spacetime_suite!(
    kerr_bl_a0,
    KerrBoyerLindquist::new(1.0, 0.0).unwrap(),
    kerr_exterior(1.0, 0.0, true)
);
spacetime_suite!(flrw_matter, Flrw::new(1.0, 2.0 / 3.0).unwrap(), Cube);
spacetime_suite!(flrw_radiation, Flrw::new(2.0, 0.5).unwrap(), Cube);

/// Inside the ergosphere (r_+ < r < r_E(theta) = M + sqrt(M^2 - a^2 cos^2 theta)) d_t is
/// spacelike, g_tt > 0, yet the split stays valid: alpha > 0, gamma positive definite.
fn check_ergosphere<M: Metric>(metric: &M, m: f64, a: f64, u: [f64; 3]) {
    let r_plus = m + (m * m - a * a).sqrt();
    let cos_th = 0.9 * (1.0 - 2.0 * u[0]);
    let r_ergo = m + (m * m - a * a * cos_th * cos_th).sqrt();
    let r_lo = 1.01 * r_plus;
    let r = r_lo + (r_ergo - r_lo) * u[1];
    let sin_th = (1.0 - cos_th * cos_th).sqrt();
    let rho = (r * r + a * a).sqrt();
    let phi = std::f64::consts::TAU * u[2];
    let x = [
        0.0,
        rho * sin_th * phi.cos(),
        rho * sin_th * phi.sin(),
        r * cos_th,
    ];
    if r >= r_ergo {
        return;
    }
    let g = metric.g_dn(&x);
    assert!(
        g[0][0] > 0.0,
        "{}: g_tt = {} inside the ergosphere at {x:?}",
        M::NAME,
        g[0][0]
    );
    check_identities(metric, &x);
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(512))]

    #[test]
    fn kerr_schild_ergosphere(u in [0.0..1.0f64, 0.0..1.0f64, 0.0..1.0f64]) {
        check_ergosphere(&KerrSchild::new(1.0, 0.9).unwrap(), 1.0, 0.9, u);
        check_ergosphere(&KerrSchild::new(1.0, -0.99).unwrap(), 1.0, -0.99, u);
    }

    #[test]
    fn kerr_bl_ergosphere(u in [0.0..1.0f64, 0.0..1.0f64, 0.0..1.0f64]) {
        check_ergosphere(&KerrBoyerLindquist::new(1.0, 0.9).unwrap(), 1.0, 0.9, u);
        check_ergosphere(&KerrBoyerLindquist::new(1.0, -0.99).unwrap(), 1.0, -0.99, u);
    }
}
