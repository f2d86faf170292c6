//! Equatorial geodesics of the Kerr spacetime (Schwarzschild for a = 0) in Boyer-Lindquist
//! coordinates, from the orbit integrals (Bardeen, Press & Teukolsky 1972; Chandrasekhar 1983,
//! chapter 7). With conserved energy E and angular momentum L per unit rest mass, on the
//! equator (Sigma = r^2, Delta = r^2 - 2 M r + a^2, P = E (r^2 + a^2) - a L):
//!
//!   r^2 dr/dtau   = +- sqrt(R),  R = P^2 - Delta (r^2 + (L - a E)^2)
//!   r^2 dphi/dtau = (L - a E) + a P / Delta
//!   r^2 dt/dtau   = a (L - a E) + (r^2 + a^2) P / Delta
//!
//! R = r [(E^2 - 1) r^3 + 2 M r^2 + (a^2 (E^2 - 1) - L^2) r + 2 M (L - a E)^2], so a bound
//! orbit oscillates between the two largest roots r_p < r_a of the cubic. Writing
//! r = p / (1 + e cos chi) (r_p = p/(1+e), r_a = p/(1-e)) removes the square-root endpoint
//! singularities; the integrands are then smooth and periodic in chi, and the trapezoidal
//! rule converges exponentially.

/// The shape r = p / (1 + e cos chi) of a bound orbit.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OrbitShape {
    /// Semi-latus rectum.
    pub p: f64,
    /// Eccentricity.
    pub e: f64,
}

/// What one radial period of a bound orbit accumulates.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PeriodIntegrals {
    /// Azimuth swept, Delta phi (2 pi plus the periastron advance).
    pub delta_phi: f64,
    /// Coordinate time elapsed: the radial period.
    pub delta_t: f64,
}

/// A bound, eccentric equatorial orbit.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EquatorialOrbit {
    /// Black-hole mass.
    pub m: f64,
    /// Spin parameter a (positive: the orbit's angular momentum L > 0 is prograde).
    pub a: f64,
    /// Energy per unit rest mass, -u_t.
    pub energy: f64,
    /// Angular momentum per unit rest mass, u_phi.
    pub ang_mom: f64,
    /// Periastron radius.
    pub r_p: f64,
    /// Apoastron radius.
    pub r_a: f64,
    /// The cubic's third (smallest) root.
    pub r_3: f64,
}

/// Failure to build an orbit.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum OrbitError {
    /// The start is not a turning point of a bound, stable, eccentric orbit (it plunges, is
    /// unbound, or the start is the periastron).
    NotBoundEccentric {
        /// The energy found.
        energy: f64,
    },
}

impl core::fmt::Display for OrbitError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            OrbitError::NotBoundEccentric { energy } => write!(
                f,
                "the start is not the apoastron of a bound eccentric orbit (E = {energy})"
            ),
        }
    }
}

impl std::error::Error for OrbitError {}

/// Boyer-Lindquist metric components on the equator: (g_tt, g_tphi, g_phiphi).
fn equatorial_metric(m: f64, a: f64, r: f64) -> (f64, f64, f64) {
    let g_tt = -(1.0 - 2.0 * m / r);
    let g_tp = -2.0 * m * a / r;
    let g_pp = r * r + a * a + 2.0 * m * a * a / r;
    (g_tt, g_tp, g_pp)
}

/// Coordinate angular velocity of the prograde (a > 0 co-rotating; use a < 0 for retrograde)
/// circular equatorial orbit: Omega = M^(1/2) / (r^(3/2) + a M^(1/2)) (Bardeen et al. 1972,
/// eq. 2.16).
pub fn circular_omega(m: f64, a: f64, r: f64) -> f64 {
    m.sqrt() / (r.powf(1.5) + a * m.sqrt())
}

/// Radius of the innermost stable circular orbit (Bardeen et al. 1972, eq. 2.21); `a` > 0
/// for prograde, < 0 for retrograde orbits.
pub fn isco(m: f64, a: f64) -> f64 {
    let chi = a / m;
    let z1 = 1.0 + (1.0 - chi * chi).cbrt() * ((1.0 + chi).cbrt() + (1.0 - chi).cbrt());
    let z2 = (3.0 * chi * chi + z1 * z1).sqrt();
    m * (3.0 + z2 - chi.signum() * ((3.0 - z1) * (3.0 + z1 + 2.0 * z2)).sqrt())
}

impl EquatorialOrbit {
    /// The orbit through radius `r0` with no radial velocity and coordinate angular velocity
    /// `omega` = dphi/dt (> 0; for retrograde orbits pass a < 0). It is an apoastron if
    /// `omega` is below the circular value.
    pub fn from_turning_point(m: f64, a: f64, r0: f64, omega: f64) -> Result<Self, OrbitError> {
        let (g_tt, g_tp, g_pp) = equatorial_metric(m, a, r0);
        let ut = 1.0 / (-(g_tt + 2.0 * g_tp * omega + g_pp * omega * omega)).sqrt();
        let energy = -(g_tt + g_tp * omega) * ut;
        let ang_mom = (g_tp + g_pp * omega) * ut;
        // Cubic c3 r^3 + c2 r^2 + c1 r + c0 with root r0; deflate to a quadratic.
        let c3 = energy * energy - 1.0;
        let c2 = 2.0 * m;
        let c1 = a * a * c3 - ang_mom * ang_mom;
        // With c0 = 2 M (L - a E)^2 the cubic has the root r0; deflated:
        // (r - r0)(c3 r^2 + q1 r + q0), q1 = c2 + c3 r0, q0 = c1 + q1 r0 (and c0 + q0 r0 = 0).
        let q1 = c2 + c3 * r0;
        let q0 = c1 + q1 * r0;
        let disc = q1 * q1 - 4.0 * c3 * q0;
        if !(c3 < 0.0 && disc > 0.0 && energy.is_finite()) {
            return Err(OrbitError::NotBoundEccentric { energy });
        }
        let sq = disc.sqrt();
        let (ra, rb) = ((-q1 + sq) / (2.0 * c3), (-q1 - sq) / (2.0 * c3));
        let (r_p, r_3) = if ra > rb { (ra, rb) } else { (rb, ra) };
        if !(r_p < r0 && r_3 < r_p) {
            return Err(OrbitError::NotBoundEccentric { energy });
        }
        Ok(Self {
            m,
            a,
            energy,
            ang_mom,
            r_p,
            r_a: r0,
            r_3,
        })
    }

    /// Semi-latus rectum p and eccentricity e of r = p / (1 + e cos chi).
    pub fn shape(&self) -> OrbitShape {
        let e = (self.r_a - self.r_p) / (self.r_a + self.r_p);
        OrbitShape {
            p: self.r_p * (1.0 + e),
            e,
        }
    }

    /// Integrals over one radial period, by the trapezoidal rule in chi with `n` points on
    /// [0, 2 pi) (spectrally accurate; n = 512 reaches round-off here).
    pub fn period_integrals(&self, n: usize) -> PeriodIntegrals {
        let (m, a, en, l) = (self.m, self.a, self.energy, self.ang_mom);
        let OrbitShape { p, e } = self.shape();
        let (mut dphi, mut dt) = (0.0, 0.0);
        for k in 0..n {
            let chi = 2.0 * core::f64::consts::PI * k as f64 / n as f64;
            let one = 1.0 + e * chi.cos();
            let r = p / one;
            let delta = r * r - 2.0 * m * r + a * a;
            let big_p = en * (r * r + a * a) - a * l;
            // sqrt(R) = sqrt(r (1 - E^2)(r_a - r)(r - r_p)(r - r_3)) and
            // dr / sqrt((r_a - r)(r - r_p)) = sqrt(1 - e^2) dchi / (1 + e cos chi).
            let jac = (1.0 - e * e).sqrt() / one / (r * (1.0 - en * en) * (r - self.r_3)).sqrt();
            dphi += ((l - a * en) + a * big_p / delta) * jac;
            dt += (a * (l - a * en) + (r * r + a * a) * big_p / delta) * jac;
        }
        let w = 2.0 * core::f64::consts::PI / n as f64;
        PeriodIntegrals {
            delta_phi: dphi * w,
            delta_t: dt * w,
        }
    }

    /// Periastron advance per radial period, Delta phi - 2 pi.
    pub fn periastron_advance(&self) -> f64 {
        self.period_integrals(512).delta_phi - 2.0 * core::f64::consts::PI
    }

    /// Radial period in coordinate time.
    pub fn radial_period(&self) -> f64 {
        self.period_integrals(512).delta_t
    }
}
