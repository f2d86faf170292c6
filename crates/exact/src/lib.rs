//! Exact reference solutions for validating grsph.
//!
//! - [`riemann`]: the special-relativistic Riemann problem for an ideal gas (Martí & Müller 1994,
//!   J. Fluid Mech. 258, 317; Martí & Müller 2003, Living Rev. Relativ. 6, 7, section 4), with
//!   tangential velocities (Pons, Martí & Müller 2000, J. Fluid Mech. 422, 125).
//! - [`wall`]: the cold wall shock (reflection of a stream of Lorentz factor W).
//! - [`orbits`]: equatorial Kerr geodesics: circular-orbit frequency, ISCO, periastron advance
//!   and radial period of eccentric orbits from the orbit integrals.
//! - [`flrw`]: a homogeneous gas on the expanding flat FLRW background.
//! - [`michel`]: Michel's (1972) steady spherical accretion onto a Schwarzschild black hole.
//! - [`lane_emden`]: the Lane-Emden equation and Newtonian polytropes (stars for tidal
//!   disruption runs).
//!
//! Conventions: c = 1, rest-frame baryon (rest-mass) density rho, pressure p, specific enthalpy
//! h = 1 + Gamma p / ((Gamma - 1) rho), velocity v along x.
//!
//! # Example
//!
//! Marti & Mueller (2003) problem 1: the intermediate state agrees with their published figures
//! (p* = 1.448, v* = 0.714, shocked density 5.07, shock speed 0.828).
//!
//! ```
//! use grsph_exact::riemann::{solve, State, Wave};
//!
//! let left = State::normal(10.0, 40.0 / 3.0, 0.0);
//! let right = State::normal(1.0, 1e-6, 0.0);
//! let sol = solve(5.0 / 3.0, left, right).unwrap();
//! // The same problem from its preset.
//! let preset = grsph_exact::riemann::Preset::marti_mueller_1();
//! assert_eq!(preset.solve().unwrap().p_star.to_bits(), sol.p_star.to_bits());
//! assert!((sol.p_star - 1.448).abs() < 1e-3);
//! assert!((sol.v_star - 0.714).abs() < 1e-3);
//! assert!((sol.n_right_star - 5.07).abs() < 1e-2);
//! let Wave::Shock { speed } = sol.right_wave else { panic!("a shock moves right") };
//! assert!((speed - 0.828).abs() < 1e-3);
//! // The state at x = x0 lies in the left rarefaction fan, between the left and L* states.
//! let s = sol.sample(0.0);
//! assert!(s.n < 10.0 && s.n > sol.n_left_star);
//! ```

pub mod flrw;
pub mod lane_emden;
pub mod michel;
pub mod orbits;
pub mod riemann;
pub mod wall;

/// An input outside the range where a solution is defined (the constructors of [`wall`] and
/// [`michel`] return it instead of a solution with NaN or negative entries).
#[derive(Clone, Debug, PartialEq)]
pub struct InputError {
    /// The argument.
    pub what: &'static str,
    /// Its value.
    pub value: f64,
    /// What it must satisfy.
    pub requirement: &'static str,
}

impl core::fmt::Display for InputError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        write!(f, "{} = {}: {}", self.what, self.value, self.requirement)
    }
}

impl std::error::Error for InputError {}

/// `Ok(())` when `ok`, else the error naming the argument.
pub(crate) fn require(
    ok: bool,
    what: &'static str,
    value: f64,
    requirement: &'static str,
) -> Result<(), InputError> {
    if ok {
        Ok(())
    } else {
        Err(InputError {
            what,
            value,
            requirement,
        })
    }
}
