//! Polytropic stars: the Lane-Emden equation and the Newtonian polytrope built on it.
//!
//! A polytrope P = K rho^(1 + 1/n) in hydrostatic equilibrium has rho = rho_c theta^n(xi),
//! r = alpha xi, with theta the solution of the Lane-Emden equation
//!
//!   (1 / xi^2) d/dxi (xi^2 dtheta/dxi) = -theta^n,  theta(0) = 1, theta'(0) = 0,
//!
//! and alpha^2 = (n + 1) K rho_c^(1/n - 1) / (4 pi G) (Chandrasekhar 1939, chapter IV). The
//! surface is the first zero xi_1 of theta; the mass is M = 4 pi alpha^3 rho_c omega_n with
//! omega_n = -xi_1^2 theta'(xi_1), so that rho_c = rho_mean xi_1^3 / (3 omega_n).
//!
//! [`LaneEmden::solve`] integrates from the series theta = 1 - xi^2/6 + n xi^4/120 at small xi
//! with the classical fourth-order Runge-Kutta method at a fixed step, and finds xi_1 on the
//! cubic Hermite interpolant of the last step. Index n in [0, 5): n = 5 has no finite
//! surface. Closed forms for checking: n = 0, theta = 1 - xi^2/6 (xi_1 = sqrt 6); n = 1,
//! theta = sin(xi)/xi (xi_1 = pi).
//!
//! # Example
//!
//! ```
//! use grsph_exact::lane_emden::{LaneEmden, Polytrope};
//!
//! // n = 3/2 (Gamma = 5/3): xi_1 = 3.65375, omega = 2.71406 (Chandrasekhar 1939, table 4).
//! let le = LaneEmden::solve(1.5).unwrap();
//! assert!((le.xi1() - 3.65375).abs() < 2e-5);
//! assert!((le.omega() - 2.71406).abs() < 2e-5);
//! // A star of unit mass and radius (G = 1): its central density is 5.99 times the mean.
//! let star = Polytrope::new(1.5, 1.0, 1.0, 1.0).unwrap();
//! let mean = 3.0 / (4.0 * std::f64::consts::PI);
//! assert!((star.central_density() / mean - 5.99071).abs() < 1e-4);
//! assert_eq!(star.density(1.5), 0.0);
//! ```

use crate::{InputError, require};

/// A tabulated solution theta(xi) of the Lane-Emden equation of index n, from the centre to the
/// surface.
#[derive(Clone, Debug)]
pub struct LaneEmden {
    n: f64,
    /// Step of the table in xi.
    step: f64,
    /// theta and dtheta/dxi at xi = k step, k = 0..; the last entry is at or past the surface.
    theta: Vec<(f64, f64)>,
    xi1: f64,
    dtheta1: f64,
}

/// Step of the table in xi: RK4's error goes as its fourth power (1e-16 for smooth theta);
/// near the surface theta^n is not smooth for non-integer n, which limits the error there to
/// about step^(n+1) (measured: xi_1 to 1e-9 or better for n >= 1).
const STEP: f64 = 1e-4;

impl LaneEmden {
    /// Integrates the equation of index `n` (0 <= n < 5) to its first zero.
    pub fn solve(n: f64) -> Result<Self, InputError> {
        require(
            n.is_finite() && (0.0..5.0).contains(&n),
            "n",
            n,
            "the polytropic index must lie in [0, 5) (n = 5 and above have no finite surface)",
        )?;
        let step = STEP;
        // The right-hand side: y = (theta, theta'). Past the surface (inside the last step
        // only) theta^n is continued by 0, its limit at theta = 0 for n > 0, and by 1 for
        // n = 0 (theta^0), so that the last step stays smooth.
        let f = |xi: f64, y: (f64, f64)| -> (f64, f64) {
            let src = if y.0 > 0.0 {
                y.0.powf(n)
            } else if n == 0.0 {
                1.0
            } else {
                0.0
            };
            (y.1, -src - 2.0 * y.1 / xi)
        };
        // Start from the series at xi = step (its next term, O(xi^6), is below 1e-24).
        let s = step;
        let start = (
            1.0 - s * s / 6.0 + n * s.powi(4) / 120.0,
            -s / 3.0 + n * s.powi(3) / 30.0,
        );
        let mut theta = vec![(1.0, 0.0), start];
        let mut y = start;
        let mut k = 1usize;
        loop {
            let xi = k as f64 * step;
            let k1 = f(xi, y);
            let k2 = f(
                xi + 0.5 * step,
                (y.0 + 0.5 * step * k1.0, y.1 + 0.5 * step * k1.1),
            );
            let k3 = f(
                xi + 0.5 * step,
                (y.0 + 0.5 * step * k2.0, y.1 + 0.5 * step * k2.1),
            );
            let k4 = f(xi + step, (y.0 + step * k3.0, y.1 + step * k3.1));
            let next = (
                y.0 + step / 6.0 * (k1.0 + 2.0 * k2.0 + 2.0 * k3.0 + k4.0),
                y.1 + step / 6.0 * (k1.1 + 2.0 * k2.1 + 2.0 * k3.1 + k4.1),
            );
            theta.push(next);
            k += 1;
            if next.0 <= 0.0 {
                break;
            }
            y = next;
            // xi_1 grows without bound as n -> 5 (15.0 at n = 4, 31.8 at 4.5); the bound keeps
            // the table (16 bytes per step) below 64 MB.
            if k as f64 * step > 400.0 {
                return Err(InputError {
                    what: "n",
                    value: n,
                    requirement: "no surface below xi = 400 (n too close to 5)",
                });
            }
        }
        // The zero inside the last step, on the cubic Hermite interpolant of (theta, theta').
        let (a, b) = (theta[k - 1], theta[k]);
        let x0 = (k - 1) as f64 * step;
        let at = |t: f64| hermite(a, b, step, t);
        let (mut lo, mut hi) = (0.0f64, 1.0f64);
        for _ in 0..80 {
            let mid = 0.5 * (lo + hi);
            if at(mid).0 > 0.0 {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        let t1 = 0.5 * (lo + hi);
        Ok(Self {
            n,
            step,
            theta,
            xi1: x0 + t1 * step,
            dtheta1: at(t1).1,
        })
    }

    /// The polytropic index.
    pub fn index(&self) -> f64 {
        self.n
    }

    /// The first zero xi_1 of theta (the surface).
    pub fn xi1(&self) -> f64 {
        self.xi1
    }

    /// dtheta/dxi at the surface.
    pub fn dtheta_surface(&self) -> f64 {
        self.dtheta1
    }

    /// omega_n = -xi_1^2 theta'(xi_1): the mass in units of 4 pi alpha^3 rho_c.
    pub fn omega(&self) -> f64 {
        -self.xi1 * self.xi1 * self.dtheta1
    }

    /// theta and dtheta/dxi at `xi` >= 0 (cubic Hermite interpolation in the table; 0 and the
    /// surface slope's continuation are not returned past xi_1: theta is 0 there, with slope 0).
    pub fn theta(&self, xi: f64) -> (f64, f64) {
        if !(xi < self.xi1) {
            return (0.0, 0.0);
        }
        let xi = xi.max(0.0);
        let k = ((xi / self.step) as usize).min(self.theta.len() - 2);
        let t = xi / self.step - k as f64;
        let (p, dp) = hermite(self.theta[k], self.theta[k + 1], self.step, t);
        (p.max(0.0), dp)
    }

    /// The mass within xi in units of 4 pi alpha^3 rho_c: -xi^2 theta'(xi) (from the equation
    /// itself, d/dxi (xi^2 theta') = -xi^2 theta^n); omega_n at and beyond the surface.
    pub fn mass_within(&self, xi: f64) -> f64 {
        if !(xi < self.xi1) {
            return self.omega();
        }
        -xi * xi * self.theta(xi).1
    }
}

/// The cubic Hermite interpolant through (theta, theta') at both ends of a step of length
/// `step`, and its derivative, at the fraction `t` of the step.
fn hermite(a: (f64, f64), b: (f64, f64), step: f64, t: f64) -> (f64, f64) {
    let (t2, t3) = (t * t, t * t * t);
    let p = (2.0 * t3 - 3.0 * t2 + 1.0) * a.0
        + (t3 - 2.0 * t2 + t) * step * a.1
        + (-2.0 * t3 + 3.0 * t2) * b.0
        + (t3 - t2) * step * b.1;
    let dp = ((6.0 * t2 - 6.0 * t) * a.0
        + (3.0 * t2 - 4.0 * t + 1.0) * step * a.1
        + (-6.0 * t2 + 6.0 * t) * b.0
        + (3.0 * t2 - 2.0 * t) * step * b.1)
        / step;
    (p, dp)
}

/// A Newtonian polytrope of given index, mass and radius: P = K rho^(1 + 1/n).
#[derive(Clone, Debug)]
pub struct Polytrope {
    le: LaneEmden,
    mass: f64,
    radius: f64,
    g: f64,
    rho_c: f64,
    k: f64,
}

impl Polytrope {
    /// The polytrope of index `n` with total mass `mass` and radius `radius`, for the
    /// gravitational constant `g` (1 in code units).
    pub fn new(n: f64, mass: f64, radius: f64, g: f64) -> Result<Self, InputError> {
        require(
            n > 0.0,
            "n",
            n,
            "a polytrope needs n > 0 (n = 0, the incompressible star, has no P = K rho^(1 + 1/n))",
        )?;
        require(
            mass > 0.0 && mass.is_finite(),
            "mass",
            mass,
            "must be positive and finite",
        )?;
        require(
            radius > 0.0 && radius.is_finite(),
            "radius",
            radius,
            "must be positive and finite",
        )?;
        require(
            g > 0.0 && g.is_finite(),
            "g",
            g,
            "must be positive and finite",
        )?;
        let le = LaneEmden::solve(n)?;
        let (xi1, omega) = (le.xi1(), le.omega());
        let mean = mass / (4.0 / 3.0 * std::f64::consts::PI * radius.powi(3));
        let rho_c = mean * xi1.powi(3) / (3.0 * omega);
        // alpha = R / xi_1 and alpha^2 = (n + 1) K rho_c^(1/n - 1) / (4 pi G).
        let alpha = radius / xi1;
        let k =
            4.0 * std::f64::consts::PI * g * alpha * alpha / (n + 1.0) * rho_c.powf(1.0 - 1.0 / n);
        Ok(Self {
            le,
            mass,
            radius,
            g,
            rho_c,
            k,
        })
    }

    /// The Lane-Emden solution behind the star.
    pub fn lane_emden(&self) -> &LaneEmden {
        &self.le
    }

    /// Total mass.
    pub fn mass(&self) -> f64 {
        self.mass
    }

    /// Radius.
    pub fn radius(&self) -> f64 {
        self.radius
    }

    /// Central density rho_c.
    pub fn central_density(&self) -> f64 {
        self.rho_c
    }

    /// The polytropic constant K of P = K rho^(1 + 1/n).
    pub fn polytropic_constant(&self) -> f64 {
        self.k
    }

    /// The gravitational constant the star was built for.
    pub fn g(&self) -> f64 {
        self.g
    }

    /// Density at radius r (0 outside the star).
    pub fn density(&self, r: f64) -> f64 {
        let xi = r.abs() / self.radius * self.le.xi1();
        self.rho_c * self.le.theta(xi).0.powf(self.le.index())
    }

    /// Pressure at radius r, K rho^(1 + 1/n) (0 outside the star).
    pub fn pressure(&self, r: f64) -> f64 {
        let rho = self.density(r);
        if rho > 0.0 {
            self.k * rho.powf(1.0 + 1.0 / self.le.index())
        } else {
            0.0
        }
    }

    /// Mass within radius r.
    pub fn mass_within(&self, r: f64) -> f64 {
        let xi = r.abs() / self.radius * self.le.xi1();
        self.mass * self.le.mass_within(xi) / self.le.omega()
    }

    /// The dynamical time sqrt(R^3 / (G M)).
    pub fn dynamical_time(&self) -> f64 {
        (self.radius.powi(3) / (self.g * self.mass)).sqrt()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn closed_forms_n0_and_n1() {
        // Smooth theta: RK4 at step 1e-4 is exact to round-off accumulated over 3e4 steps.
        let le = LaneEmden::solve(0.0).unwrap();
        assert!((le.xi1() - 6f64.sqrt()).abs() < 1e-10, "{}", le.xi1());
        assert!((le.omega() - 2.0 * 6f64.sqrt()).abs() < 1e-9);
        for xi in [0.0, 0.3, 1.0, 2.0] {
            assert!((le.theta(xi).0 - (1.0 - xi * xi / 6.0)).abs() < 1e-12);
        }
        let le = LaneEmden::solve(1.0).unwrap();
        assert!(
            (le.xi1() - std::f64::consts::PI).abs() < 1e-10,
            "{}",
            le.xi1()
        );
        assert!((le.omega() - std::f64::consts::PI).abs() < 1e-9);
        for xi in [0.2, 1.0, 2.5, 3.0] {
            assert!((le.theta(xi).0 - xi.sin() / xi).abs() < 1e-12);
        }
    }

    #[test]
    fn published_surfaces() {
        // Chandrasekhar (1939), table 4: xi_1 and -xi_1^2 theta'(xi_1) to the six figures
        // printed (rounding: half a unit in the last digit).
        for (n, xi1, omega) in [
            (1.5, 3.65375, 2.71406),
            (2.0, 4.35287, 2.41105),
            (3.0, 6.89685, 2.01824),
            (4.0, 14.97155, 1.79723),
        ] {
            let le = LaneEmden::solve(n).unwrap();
            assert!(
                (le.xi1() - xi1).abs() < 6e-6 * xi1.max(1.0),
                "n {n}: {}",
                le.xi1()
            );
            assert!((le.omega() - omega).abs() < 6e-6, "n {n}: {}", le.omega());
        }
    }

    #[test]
    fn the_profile_holds_the_mass() {
        // Midpoint rule over 20,000 shells: error O(dr^2) of about 1e-8 of M (and the density's
        // kink at the surface for n < 1, not tested here).
        for n in [1.5, 3.0] {
            let star = Polytrope::new(n, 2.0, 3.0, 1.0).unwrap();
            let m = 20_000u32;
            let dr = 3.0 / f64::from(m);
            let total: f64 = (0..m)
                .map(|i| {
                    let r = (f64::from(i) + 0.5) * dr;
                    4.0 * std::f64::consts::PI * r * r * star.density(r) * dr
                })
                .sum();
            assert!((total / 2.0 - 1.0).abs() < 1e-6, "n {n}: {total}");
            assert!((star.mass_within(3.0) - 2.0).abs() < 1e-12);
        }
    }

    #[test]
    fn hydrostatic_equilibrium() {
        // dP/dr = -G m(r) rho / r^2, by central differences (error O(dr^2) = 1e-8 relative).
        let star = Polytrope::new(1.5, 1.0, 1.0, 1.0).unwrap();
        for r in [0.2, 0.5, 0.8] {
            let d = 1e-4;
            let dp = (star.pressure(r + d) - star.pressure(r - d)) / (2.0 * d);
            let rhs = -star.mass_within(r) * star.density(r) / (r * r);
            assert!((dp / rhs - 1.0).abs() < 1e-6, "r {r}: {dp} against {rhs}");
        }
    }

    #[test]
    fn bad_indices_are_refused() {
        for n in [-0.5, 5.0, 7.0, f64::NAN] {
            let e = LaneEmden::solve(n).unwrap_err();
            assert_eq!(e.what, "n");
        }
        assert_eq!(
            Polytrope::new(1.5, -1.0, 1.0, 1.0).unwrap_err().what,
            "mass"
        );
        assert_eq!(Polytrope::new(0.0, 1.0, 1.0, 1.0).unwrap_err().what, "n");
        assert_eq!(
            Polytrope::new(1.5, 1.0, 0.0, 1.0).unwrap_err().what,
            "radius"
        );
    }
}
