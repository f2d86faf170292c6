//! A homogeneous ideal gas at rest in comoving coordinates of the flat FLRW spacetime
//! ds^2 = -dt^2 + a(t)^2 dx^2: baryon conservation gives n a^3 = const, and the first law
//! with no heat flux (adiabatic expansion) gives P n^-Gamma = const, so
//! n = n0 (a0/a)^3 and u = u0 (a0/a)^(3 (Gamma - 1)). The rest density depends on a alone in
//! any number of simulated dimensions (planar or cylindrical symmetry still expands in all
//! three directions).

/// The gas at one scale factor.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GasState {
    /// Rest-frame baryon number density.
    pub n: f64,
    /// Specific internal energy.
    pub u: f64,
    /// Pressure, (Gamma - 1) n u.
    pub p: f64,
}

/// The gas at scale factor `a`, starting from (n0, u0) at scale factor a0, for an ideal gas
/// of exponent `gamma`.
pub fn adiabatic(gamma: f64, n0: f64, u0: f64, a0: f64, a: f64) -> GasState {
    let ratio = a0 / a;
    let n = n0 * ratio.powi(3);
    let u = u0 * ratio.powf(3.0 * (gamma - 1.0));
    GasState {
        n,
        u,
        p: (gamma - 1.0) * n * u,
    }
}

/// The scale factor a(t) = (t / t0)^exponent of the power-law model.
pub fn scale_factor(t0: f64, exponent: f64, t: f64) -> f64 {
    (t / t0).powf(exponent)
}
