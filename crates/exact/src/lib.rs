//! Exact reference solutions for validating grsph.
//!
//! - [`riemann`]: the special-relativistic Riemann problem for an ideal gas with velocities normal
//!   to the initial discontinuity (Martí & Müller 1994, J. Fluid Mech. 258, 317; Martí & Müller
//!   2003, Living Rev. Relativ. 6, 7, section 4).
//!
//! Conventions: c = 1, rest-frame baryon (rest-mass) density rho, pressure p, specific enthalpy
//! h = 1 + Gamma p / ((Gamma - 1) rho), velocity v along x.

pub mod riemann;
