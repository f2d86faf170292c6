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
//!
//! Conventions: c = 1, rest-frame baryon (rest-mass) density rho, pressure p, specific enthalpy
//! h = 1 + Gamma p / ((Gamma - 1) rho), velocity v along x.

pub mod flrw;
pub mod michel;
pub mod orbits;
pub mod riemann;
pub mod wall;
