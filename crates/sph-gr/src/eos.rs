//! Equations of state P(n, u), with n the rest-frame baryon number density and u the specific
//! internal energy per baryon (in units of m_0 c^2, Rosswog 2010 eq. 6).

/// An equation of state P = P(n, u) and its partial derivatives.
pub trait Eos: Copy + Send + Sync + core::fmt::Debug {
    /// Short name for logs and snapshots.
    const NAME: &'static str;
    /// Pressure P(n, u).
    fn pressure(&self, n: f64, u: f64) -> f64;
    /// (dP/dn at fixed u, dP/du at fixed n).
    fn dp(&self, n: f64, u: f64) -> (f64, f64);
    /// Relativistic sound speed squared, c_s^2 = (dP/dn + (P / n^2) dP/du) / h with
    /// h = 1 + u + P / n the specific enthalpy (for the ideal gas: Gamma P / (n h)).
    fn sound_speed2(&self, n: f64, u: f64) -> f64 {
        let p = self.pressure(n, u);
        let (pn, pu) = self.dp(n, u);
        let h = 1.0 + u + p / n;
        ((pn + p / (n * n) * pu) / h).max(0.0)
    }
    /// An entropy variable A(n, u), constant along an adiabat, if the EOS has one (the ideal
    /// gas: A = P / n^Gamma); `None` for an EOS that cannot be evolved in entropy
    /// (`SphParams::thermal`).
    fn entropy(&self, _n: f64, _u: f64) -> Option<f64> {
        None
    }
    /// u(n, A), the inverse of [`Eos::entropy`] at fixed n (`None` where `entropy` is `None`).
    fn u_at_entropy(&self, _n: f64, _a: f64) -> Option<f64> {
        None
    }
    /// dA/du at fixed n: the change of the entropy variable per unit of heat T ds = du at
    /// fixed n (`None` where `entropy` is `None`).
    fn entropy_per_heat(&self, _n: f64) -> Option<f64> {
        None
    }
}

/// Ideal gas P = (Gamma - 1) n u.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct IdealGas {
    /// Adiabatic exponent Gamma > 1.
    pub gamma: f64,
}

impl Eos for IdealGas {
    const NAME: &'static str = "ideal_gas";
    #[inline]
    fn pressure(&self, n: f64, u: f64) -> f64 {
        (self.gamma - 1.0) * n * u
    }
    #[inline]
    fn dp(&self, n: f64, u: f64) -> (f64, f64) {
        ((self.gamma - 1.0) * u, (self.gamma - 1.0) * n)
    }
    #[inline]
    fn sound_speed2(&self, n: f64, u: f64) -> f64 {
        let p = self.pressure(n, u);
        self.gamma * p / (n + n * u + p)
    }
    #[inline]
    fn entropy(&self, n: f64, u: f64) -> Option<f64> {
        Some((self.gamma - 1.0) * u * n.powf(1.0 - self.gamma))
    }
    #[inline]
    fn u_at_entropy(&self, n: f64, a: f64) -> Option<f64> {
        Some(a * n.powf(self.gamma - 1.0) / (self.gamma - 1.0))
    }
    #[inline]
    fn entropy_per_heat(&self, n: f64) -> Option<f64> {
        Some((self.gamma - 1.0) * n.powf(1.0 - self.gamma))
    }
}

/// Polytrope P = K n^Gamma (barotropic: the pressure ignores u).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Polytrope {
    /// Polytropic constant K > 0.
    pub k: f64,
    /// Polytropic exponent Gamma > 1.
    pub gamma: f64,
}

impl Eos for Polytrope {
    const NAME: &'static str = "polytrope";
    #[inline]
    fn pressure(&self, n: f64, _u: f64) -> f64 {
        self.k * n.powf(self.gamma)
    }
    #[inline]
    fn dp(&self, n: f64, _u: f64) -> (f64, f64) {
        (self.gamma * self.k * n.powf(self.gamma - 1.0), 0.0)
    }
}
