//! Analytic background spacetimes for relativistic SPH, with closed-form derivatives.
//!
//! # Conventions
//! - Signature (-, +, +, +); units G = c = 1. Where a black hole sets the scale, lengths and times
//!   are in units of its mass M (the mass is still a field, so any unit system with G = c = 1 works).
//! - An event is `[t, x, y, z]`; index 0 is time, indices 1..=3 are the Cartesian-type spatial
//!   coordinates. Matrices are `[[f64; 4]; 4]` indexed `[mu][nu]`.
//! - Names carry index positions: `g_dn` is g_{mu nu}, `g_up` is g^{mu nu}, `beta_up` is beta^i,
//!   `gamma_dn` is gamma_{ij}, `gamma_up` is gamma^{ij}; `dg_dx[k][mu][nu]` is
//!   d g_{mu nu} / d x^(k+1) (k = 0, 1, 2 for x, y, z) and `dg_dt[mu][nu]` is d g_{mu nu} / d t.
//! - 3+1 split: g_00 = -alpha^2 + beta_k beta^k, g_0i = beta_i, g_ij = gamma_ij, and
//!   sqrt(-g) = alpha sqrt(gamma) (see `docs/conventions.md`).
//!
//! Every derivative in this crate is written out in closed form: there is no automatic
//! differentiation and no finite differencing in the library. The test suite checks each
//! closed form against a high-order finite difference. From them every metric also gives its
//! Christoffel symbols ([`Metric::christoffel`]) and the right-hand side of the geodesic
//! equation ([`Metric::geodesic_acceleration`]), for orbit integrators and ray tracers.
//!
//! # Spacetimes
//! | type | coordinates | static | flat | axisymmetric |
//! |---|---|---|---|---|
//! | [`Minkowski`] | Cartesian | yes | yes | yes |
//! | [`SchwarzschildIsotropic`] | Cartesian isotropic | yes | no | yes |
//! | [`KerrSchild`] | Cartesian Kerr-Schild (ingoing, horizon-penetrating) | yes | no | yes |
//! | [`KerrBoyerLindquist`] | Boyer-Lindquist in Cartesian-like form | yes | no | yes |
//! | [`Flrw`] | comoving Cartesian, a(t) = (t/t0)^p | no | no | yes |
//!
//! [`AnyMetric`] holds any of the five, chosen at run time.
//!
//! "Static" here means what the SPH equations need: d_t g_{mu nu} = 0 in these coordinates
//! (Kerr is stationary rather than static in the strict GR sense).
//!
//! # Example
//!
//! A Kerr-Schild black hole: the metric and its inverse, the horizon and the 3+1 split.
//!
//! ```
//! use grsph_metric::{KerrSchild, Metric};
//!
//! let (m, a) = (1.0, 0.9);
//! let bh = KerrSchild::new(m, a).unwrap();
//! let x = [0.0, 6.0, 1.0, 0.5]; // the event [t, x, y, z]
//! let (g, g_inv) = (bh.g_dn(&x), bh.g_up(&x));
//! // g_{mu nu} g^{nu lambda} is the identity to round-off.
//! for mu in 0..4 {
//!     for l in 0..4 {
//!         let s: f64 = (0..4).map(|nu| g[mu][nu] * g_inv[nu][l]).sum();
//!         assert!((s - if mu == l { 1.0 } else { 0.0 }).abs() < 1e-13);
//!     }
//! }
//! // The outer horizon r_+ = M + sqrt(M^2 - a^2), in Boyer-Lindquist r.
//! let r_plus = bh.horizon().unwrap().radius;
//! assert!((r_plus - (m + (m * m - a * a).sqrt())).abs() < 1e-15);
//! // On the spin axis r = |z|: inside at z = 1.2, outside at z = 1.5.
//! assert!(bh.is_inside_horizon(&[0.0, 0.0, 1.2], 1.0));
//! assert!(!bh.is_inside_horizon(&[0.0, 0.0, 1.5], 1.0));
//! // The lapse at the event is between 0 and 1.
//! let split = bh.split(&x);
//! assert!(split.alpha > 0.0 && split.alpha < 1.0);
//! ```

mod any;
mod error;
mod flrw;
mod kerr_bl;
mod kerr_schild;
mod minkowski;
mod schwarzschild;
mod spheroidal;

pub use any::AnyMetric;
pub use error::{DomainError, ParamError};
pub use flrw::Flrw;
pub use kerr_bl::KerrBoyerLindquist;
pub use kerr_schild::KerrSchild;
pub use minkowski::Minkowski;
pub use schwarzschild::SchwarzschildIsotropic;

/// An event `[t, x, y, z]`: what every function of the metric at a time and place takes.
pub type Event = [f64; 4];
/// A spatial point `[x, y, z]`: what the time-independent functions take
/// ([`Metric::radial_coordinate`], [`Metric::is_inside_horizon`]; the horizon exists only for
/// the stationary spacetimes, so neither depends on t), and the particle positions of grsph.
pub type Point = [f64; 3];
/// A 4x4 matrix indexed `[mu][nu]`.
pub type Mat4 = [[f64; 4]; 4];
/// A 3x3 matrix indexed `[i][j]` over spatial indices (0 = x, 1 = y, 2 = z).
pub type Mat3 = [[f64; 3]; 3];

/// The Minkowski metric eta_{mu nu} = diag(-1, 1, 1, 1) (its own inverse).
pub const ETA: Mat4 = [
    [-1.0, 0.0, 0.0, 0.0],
    [0.0, 1.0, 0.0, 0.0],
    [0.0, 0.0, 1.0, 0.0],
    [0.0, 0.0, 0.0, 1.0],
];

/// The 3+1 (ADM) split of the metric at one event.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Split3p1 {
    /// Lapse alpha > 0.
    pub alpha: f64,
    /// Shift beta^i.
    pub beta_up: [f64; 3],
    /// Spatial metric gamma_{ij} = g_{ij}.
    pub gamma_dn: Mat3,
    /// Inverse spatial metric gamma^{ij} = g^{ij} + beta^i beta^j / alpha^2.
    pub gamma_up: Mat3,
    /// sqrt(gamma) = sqrt(det gamma_{ij}) = sqrt(-g) / alpha.
    pub sqrt_gamma: f64,
}

/// Closed-form first derivatives of g_{mu nu} at one event.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MetricDerivs {
    /// `dg_dx[k][mu][nu]` = d g_{mu nu} / d x^(k+1), k = 0, 1, 2 for x, y, z.
    pub dg_dx: [Mat4; 3],
    /// `dg_dt[mu][nu]` = d g_{mu nu} / d t.
    pub dg_dt: Mat4,
}

impl MetricDerivs {
    /// All derivatives zero (a metric with constant components).
    pub const ZERO: Self = Self {
        dg_dx: [[[0.0; 4]; 4]; 3],
        dg_dt: [[0.0; 4]; 4],
    };
}

/// Everything the SPH equations need from the metric at one event, evaluated together so that
/// shared intermediate quantities are computed once. SPH code caches one of these per particle
/// per right-hand-side evaluation; pair loops never call the metric.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MetricEval {
    /// g_{mu nu}.
    pub g_dn: Mat4,
    /// g^{mu nu}.
    pub g_up: Mat4,
    /// sqrt(-det g_{mu nu}).
    pub sqrt_minus_g: f64,
    /// The 3+1 split.
    pub split: Split3p1,
    /// First derivatives of g_{mu nu}.
    pub derivs: MetricDerivs,
}

/// Where a black hole's (outer) event horizon is, in the metric's own radial coordinate
/// (see [`Metric::radial_coordinate`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Horizon {
    /// Radius of the outer horizon in the metric's radial coordinate.
    pub radius: f64,
}

/// An analytic spacetime in Cartesian-type coordinates.
///
/// Physical parameters (mass, spin, expansion exponent) are fields of the implementing struct;
/// structural properties are associated constants that generic code branches on at compile
/// time (the branch on a `const` is folded away after monomorphisation).
pub trait Metric: Copy + Send + Sync + core::fmt::Debug {
    /// Human-readable name, e.g. for snapshots and logs.
    const NAME: &'static str;
    /// d_t g_{mu nu} = 0 everywhere: the d_t g term of Rosswog (2010) eq. (39) vanishes and the
    /// canonical energy sum_a nu_a e_a (eq. 31) is conserved.
    const IS_STATIC: bool;
    /// The components are constant (Minkowski in Cartesian coordinates): every derivative is
    /// zero, so the gravitational source terms of eqs. (30) and (39) vanish identically.
    const IS_FLAT: bool;
    /// x d_y - y d_x is a Killing vector (symmetry about the z axis), so
    /// sum_a nu_a (x S_y - y S_x) is conserved.
    const IS_AXISYMMETRIC: bool;

    /// g_{mu nu} at event `x`.
    fn g_dn(&self, x: &Event) -> Mat4;
    /// g^{mu nu} at event `x`, in closed form.
    fn g_up(&self, x: &Event) -> Mat4;
    /// sqrt(-det g_{mu nu}) at event `x`, in closed form.
    fn sqrt_minus_g(&self, x: &Event) -> f64;
    /// Closed-form first derivatives of g_{mu nu} at event `x`.
    fn derivs(&self, x: &Event) -> MetricDerivs;

    /// The metric's natural radial coordinate of a spatial point (Boyer-Lindquist r for both
    /// Kerr forms, isotropic radius for isotropic Schwarzschild, Euclidean radius otherwise).
    fn radial_coordinate(&self, xyz: &Point) -> f64 {
        (xyz[0] * xyz[0] + xyz[1] * xyz[1] + xyz[2] * xyz[2]).sqrt()
    }

    /// The outer event horizon, if the spacetime has one.
    fn horizon(&self) -> Option<Horizon> {
        None
    }

    /// Whether the metric, its inverse and its 3+1 split are valid (finite, alpha > 0,
    /// gamma_ij positive definite) at event `x`. Events outside this domain give an error that
    /// names the coordinate and its value.
    fn check_event(&self, x: &Event) -> Result<(), DomainError> {
        check_finite(x)
    }

    /// True if the spatial point lies inside `factor` times the horizon radius (factor 1: inside
    /// the horizon itself). Always false for a spacetime without a horizon. Used for excision.
    fn is_inside_horizon(&self, xyz: &Point, factor: f64) -> bool {
        match self.horizon() {
            Some(h) => self.radial_coordinate(xyz) < factor * h.radius,
            None => false,
        }
    }

    /// The 3+1 split at event `x`. The default derives it algebraically from g_{mu nu}, g^{mu nu}
    /// and sqrt(-g); spacetimes override it where a closed form avoids cancellation.
    fn split(&self, x: &Event) -> Split3p1 {
        split_from(&self.g_dn(x), &self.g_up(x), self.sqrt_minus_g(x))
    }

    /// The Christoffel symbols of the second kind at event `x`, `c[mu][a][b]` =
    /// Gamma^mu_{a b} = 1/2 g^{mu nu} (d_a g_{nu b} + d_b g_{nu a} - d_nu g_{a b}), from the
    /// closed-form first derivatives (symmetric in a, b).
    fn christoffel(&self, x: &Event) -> [Mat4; 4] {
        let g_up = self.g_up(x);
        let d = self.derivs(x);
        // dg[c][mu][nu] = d g_{mu nu} / d x^c, c = 0 (t), 1, 2, 3.
        let dg = [d.dg_dt, d.dg_dx[0], d.dg_dx[1], d.dg_dx[2]];
        let mut c = [[[0.0; 4]; 4]; 4];
        for a in 0..4 {
            for b in a..4 {
                // The lowered symbol Gamma_{nu a b}.
                let low: [f64; 4] =
                    core::array::from_fn(|nu| 0.5 * (dg[a][nu][b] + dg[b][nu][a] - dg[nu][a][b]));
                for mu in 0..4 {
                    let v: f64 = (0..4).map(|nu| g_up[mu][nu] * low[nu]).sum();
                    c[mu][a][b] = v;
                    c[mu][b][a] = v;
                }
            }
        }
        c
    }

    /// The geodesic equation at event `x` for the tangent `u` = dx^mu / d lambda of an
    /// affinely parametrised geodesic (proper time for a massive particle, any affine
    /// parameter for light): d u^mu / d lambda = -Gamma^mu_{a b} u^a u^b. With dx^mu / d lambda
    /// = u^mu this is the first-order system a ray tracer or orbit integrator steps.
    fn geodesic_acceleration(&self, x: &Event, u: &[f64; 4]) -> [f64; 4] {
        let c = self.christoffel(x);
        core::array::from_fn(|mu| {
            let mut s = 0.0;
            for a in 0..4 {
                for b in 0..4 {
                    s -= c[mu][a][b] * u[a] * u[b];
                }
            }
            s
        })
    }

    /// Everything at once. Spacetimes override this to share intermediate quantities.
    fn evaluate(&self, x: &Event) -> MetricEval {
        MetricEval {
            g_dn: self.g_dn(x),
            g_up: self.g_up(x),
            sqrt_minus_g: self.sqrt_minus_g(x),
            split: self.split(x),
            derivs: self.derivs(x),
        }
    }
}

/// The 3+1 split from the metric, its inverse and sqrt(-g):
/// alpha = 1 / sqrt(-g^00), beta^i = -g^{0i} / g^{00}, gamma_ij = g_ij,
/// gamma^ij = g^ij - g^{0i} g^{0j} / g^{00}, sqrt(gamma) = sqrt(-g) / alpha.
pub fn split_from(g_dn: &Mat4, g_up: &Mat4, sqrt_minus_g: f64) -> Split3p1 {
    let alpha = 1.0 / (-g_up[0][0]).sqrt();
    let mut beta_up = [0.0; 3];
    let mut gamma_dn = [[0.0; 3]; 3];
    let mut gamma_up = [[0.0; 3]; 3];
    for i in 0..3 {
        beta_up[i] = -g_up[0][i + 1] / g_up[0][0];
        for j in 0..3 {
            gamma_dn[i][j] = g_dn[i + 1][j + 1];
            gamma_up[i][j] = g_up[i + 1][j + 1] - g_up[0][i + 1] * g_up[0][j + 1] / g_up[0][0];
        }
    }
    Split3p1 {
        alpha,
        beta_up,
        gamma_dn,
        gamma_up,
        sqrt_gamma: sqrt_minus_g / alpha,
    }
}

/// Rejects events with a non-finite coordinate.
pub(crate) fn check_finite(x: &Event) -> Result<(), DomainError> {
    const NAMES: [&str; 4] = ["t", "x", "y", "z"];
    for (k, v) in x.iter().enumerate() {
        if !v.is_finite() {
            return Err(DomainError::NotFinite {
                coordinate: NAMES[k],
                value: *v,
            });
        }
    }
    Ok(())
}

/// Sense of an equatorial circular orbit relative to the black hole's spin.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum OrbitSense {
    /// Co-rotating with the hole (for a = 0: d phi / dt > 0, counter-clockwise about +z).
    Prograde,
    /// Counter-rotating with the hole (for a = 0: d phi / dt < 0).
    Retrograde,
}

impl OrbitSense {
    /// The sign of d phi / dt (phi measured counter-clockwise about +z) for spin `a`.
    pub fn omega_sign(self, a: f64) -> f64 {
        let spin_sign = if a < 0.0 { -1.0 } else { 1.0 };
        match self {
            OrbitSense::Prograde => spin_sign,
            OrbitSense::Retrograde => -spin_sign,
        }
    }
}

/// Orbital angular velocity d phi / dt of equatorial circular geodesics at Boyer-Lindquist
/// radius `r` around a Kerr black hole of mass `m` and spin `a` (length units, a = J / M, spin
/// along +z for a > 0): Omega = s M^(1/2) / (r^(3/2) + s a M^(1/2)) with s the sign of Omega
/// (Bardeen, Press & Teukolsky 1972, eq. 2.16).
pub fn kerr_circular_omega(m: f64, a: f64, r: f64, sense: OrbitSense) -> f64 {
    let s = sense.omega_sign(a);
    let sm = m.sqrt();
    s * sm / (r.powf(1.5) + s * a * sm)
}

/// Boyer-Lindquist radius of the innermost stable circular orbit of a Kerr black hole
/// (Bardeen, Press & Teukolsky 1972, eq. 2.21): with chi = |a| / M,
/// Z1 = 1 + (1 - chi^2)^(1/3) ((1 + chi)^(1/3) + (1 - chi)^(1/3)), Z2 = sqrt(3 chi^2 + Z1^2),
/// r_isco = M (3 + Z2 -+ sqrt((3 - Z1)(3 + Z1 + 2 Z2))), upper sign prograde.
pub fn kerr_isco(m: f64, a: f64, sense: OrbitSense) -> f64 {
    let chi = a.abs() / m;
    let z1 = 1.0 + (1.0 - chi * chi).cbrt() * ((1.0 + chi).cbrt() + (1.0 - chi).cbrt());
    let z2 = (3.0 * chi * chi + z1 * z1).sqrt();
    let root = ((3.0 - z1) * (3.0 + z1 + 2.0 * z2)).sqrt();
    m * match sense {
        OrbitSense::Prograde => 3.0 + z2 - root,
        OrbitSense::Retrograde => 3.0 + z2 + root,
    }
}

/// Outer horizon radius r_+ = M + sqrt(M^2 - a^2) of a Kerr black hole (Boyer-Lindquist r).
pub fn kerr_outer_horizon(m: f64, a: f64) -> f64 {
    m + (m * m - a * a).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn isco_matches_bardeen_press_teukolsky_values() {
        // Reference values quoted to 4 decimals (Bardeen, Press & Teukolsky 1972).
        use OrbitSense::{Prograde, Retrograde};
        assert!((kerr_isco(1.0, 0.0, Prograde) - 6.0).abs() < 1e-12);
        assert!((kerr_isco(1.0, 0.0, Retrograde) - 6.0).abs() < 1e-12);
        assert!((kerr_isco(1.0, 0.9, Prograde) - 2.3209).abs() < 5e-5);
        assert!((kerr_isco(1.0, 0.9, Retrograde) - 8.7174).abs() < 5e-5);
        // Mirror symmetry: flipping the spin flips which sense is prograde, not the radius.
        assert!((kerr_isco(1.0, -0.9, Prograde) - kerr_isco(1.0, 0.9, Prograde)).abs() < 1e-14);
    }

    #[test]
    fn omega_reduces_to_kepler_without_spin() {
        let r: f64 = 10.0;
        let kepler = r.powf(-1.5);
        assert!((kerr_circular_omega(1.0, 0.0, r, OrbitSense::Prograde) - kepler).abs() < 1e-15);
        assert!((kerr_circular_omega(1.0, 0.0, r, OrbitSense::Retrograde) + kepler).abs() < 1e-15);
    }
}
