//! The exact wall-shock (reflection) solution: cold gas of rest density n1 streams with Lorentz
//! factor W onto a wall (or, equivalently, onto the symmetry plane of two colliding streams)
//! and is brought to rest behind a shock moving away from the wall. For an ideal gas of
//! exponent Gamma and cold inflow (P1 -> 0) the jump conditions give (Blandford & McKee 1976;
//! Martí & Müller 2003, Living Rev. Relativ. 6, 7, section 4; docs/equations.md, section 5.3):
//! n2 = n1 (Gamma W + 1)/(Gamma - 1), u2 = W - 1, P2 = (Gamma - 1) n2 u2, and the shock moves
//! away from the wall with V_s = (Gamma - 1) W v / (W + 1), v = sqrt(1 - 1/W^2).

/// The post-shock state of a cold wall shock.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WallShock {
    /// Adiabatic exponent.
    pub gamma: f64,
    /// Inflow Lorentz factor.
    pub w: f64,
    /// Inflow rest density.
    pub n1: f64,
    /// Post-shock rest density.
    pub n2: f64,
    /// Post-shock specific internal energy.
    pub u2: f64,
    /// Post-shock pressure.
    pub p2: f64,
    /// Shock speed relative to the wall (positive: away from it).
    pub shock_speed: f64,
}

/// The flow at one point of a wall shock.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WallState {
    /// Rest-frame baryon number density.
    pub n: f64,
    /// Speed toward the wall (0 behind the shock).
    pub v: f64,
    /// Pressure.
    pub p: f64,
}

impl WallShock {
    /// The solution for inflow Lorentz factor `w` > 1 onto a wall, rest density `n1` > 0,
    /// adiabatic exponent 1 < `gamma` <= 2; an error names the argument out of range.
    ///
    /// ```
    /// use grsph_exact::wall::WallShock;
    /// let s = WallShock::new(5.0 / 3.0, 10.0, 1.0).unwrap();
    /// assert!((s.n2 - (5.0 / 3.0 * 10.0 + 1.0) / (2.0 / 3.0)).abs() < 1e-12);
    /// assert!(WallShock::new(0.5, 0.5, -1.0).is_err());
    /// ```
    pub fn new(gamma: f64, w: f64, n1: f64) -> Result<Self, crate::InputError> {
        crate::require(
            gamma > 1.0 && gamma <= 2.0,
            "gamma",
            gamma,
            "must lie in (1, 2]",
        )?;
        crate::require(
            w > 1.0 && w.is_finite(),
            "w",
            w,
            "the inflow Lorentz factor must be finite and above 1",
        )?;
        crate::require(
            n1 > 0.0 && n1.is_finite(),
            "n1",
            n1,
            "the inflow density must be positive and finite",
        )?;
        let v = (1.0 - 1.0 / (w * w)).sqrt();
        let n2 = n1 * (gamma * w + 1.0) / (gamma - 1.0);
        let u2 = w - 1.0;
        Ok(Self {
            gamma,
            w,
            n1,
            n2,
            u2,
            p2: (gamma - 1.0) * n2 * u2,
            shock_speed: (gamma - 1.0) * w * v / (w + 1.0),
        })
    }

    /// Inflow speed v = sqrt(1 - 1/W^2).
    pub fn inflow_speed(&self) -> f64 {
        (1.0 - 1.0 / (self.w * self.w)).sqrt()
    }

    /// The flow at distance `d` >= 0 from the wall at time `t` (inflow pressure taken as
    /// zero).
    pub fn sample(&self, d: f64, t: f64) -> WallState {
        if d < self.shock_speed * t {
            WallState {
                n: self.n2,
                v: 0.0,
                p: self.p2,
            }
        } else {
            WallState {
                n: self.n1,
                v: self.inflow_speed(),
                p: 0.0,
            }
        }
    }

    /// The wall shocks of Rosswog (2010, J. Comput. Phys. 229, 8591) and of the validation
    /// suite: cold gas of rest density 1, Gamma = 5/3, flowing in at Lorentz factor `w`.
    pub fn standard(w: f64) -> Result<Self, crate::InputError> {
        Self::new(5.0 / 3.0, w, 1.0)
    }
}
