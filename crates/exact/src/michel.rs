//! Michel (1972) steady spherical accretion of a polytropic gas, P = K n^Gamma, onto a
//! Schwarzschild black hole of mass M (areal radius r; the solution holds in Schwarzschild and
//! in Kerr-Schild coordinates with a = 0, which share r, n and u^r). With U = -u^r > 0:
//!
//! - baryon flux:  n U r^2 = const,
//! - Bernoulli:    h^2 (1 - 2M/r + U^2) = const,  h = 1 + Gamma K n^(Gamma-1) / (Gamma - 1),
//! - sonic point r_c:  U_c^2 = M / (2 r_c),  c_s^2 = U_c^2 / (1 - 3 U_c^2),
//!
//! (Michel 1972, Astrophys. Space Sci. 15, 153; Shapiro & Teukolsky 1983, appendix G). The
//! transonic solution is subsonic outside r_c and supersonic inside. At each r it is the root
//! of F(U) = h^2 (1 - 2M/r + U^2) - C on the branch selected by U below or above the
//! minimiser of F (the local sonic value).

/// The transonic Michel solution.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Michel {
    /// Black-hole mass.
    pub m: f64,
    /// Adiabatic exponent.
    pub gamma: f64,
    /// Sonic radius.
    pub r_c: f64,
    /// Rest density at the sonic point.
    pub n_c: f64,
    /// Polytropic constant.
    pub k: f64,
    /// U = -u^r at the sonic point.
    pub u_c: f64,
    /// n U r^2.
    pub flux: f64,
    /// h^2 (1 - 2M/r + U^2).
    pub bernoulli: f64,
}

/// The flow at one radius.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MichelState {
    /// Rest-frame density.
    pub n: f64,
    /// Radial 4-velocity u^r (negative: inflow).
    pub u_r: f64,
    /// Pressure.
    pub p: f64,
    /// Specific internal energy P / ((Gamma - 1) n).
    pub u: f64,
}

impl Michel {
    /// The solution with sonic radius `r_c` > 6M (the sonic point of a transonic flow lies
    /// outside 6M for c_s^2 < 1/3) and density `n_c` > 0 there, for 1 < `gamma` <= 5/3 and
    /// `m` > 0; an error names the argument out of range.
    ///
    /// ```
    /// use grsph_exact::michel::Michel;
    /// let sol = Michel::new(1.0, 5.0 / 3.0, 8.0, 1.0).unwrap();
    /// assert!((sol.at(8.0).n - 1.0).abs() < 1e-6);
    /// assert!(Michel::new(1.0, 5.0 / 3.0, 3.0, 1.0).is_err());
    /// ```
    pub fn new(m: f64, gamma: f64, r_c: f64, n_c: f64) -> Result<Self, crate::InputError> {
        crate::require(
            m > 0.0 && m.is_finite(),
            "m",
            m,
            "the mass must be positive",
        )?;
        crate::require(
            gamma > 1.0 && gamma <= 5.0 / 3.0,
            "gamma",
            gamma,
            "must lie in (1, 5/3]",
        )?;
        crate::require(
            r_c > 6.0 * m && r_c.is_finite(),
            "r_c",
            r_c,
            "the sonic radius must lie beyond 6 M",
        )?;
        crate::require(
            n_c > 0.0 && n_c.is_finite(),
            "n_c",
            n_c,
            "the sonic density must be positive",
        )?;
        let u_c2 = m / (2.0 * r_c);
        let c2 = u_c2 / (1.0 - 3.0 * u_c2);
        // c_s^2 = Gamma theta / h with theta = K n^(Gamma-1), h = 1 + Gamma theta/(Gamma-1).
        let theta = c2 / (gamma * (1.0 - c2 / (gamma - 1.0)));
        let k = theta / n_c.powf(gamma - 1.0);
        let h = 1.0 + gamma * theta / (gamma - 1.0);
        let u_c = u_c2.sqrt();
        Ok(Self {
            m,
            gamma,
            r_c,
            n_c,
            k,
            u_c,
            flux: n_c * u_c * r_c * r_c,
            bernoulli: h * h * (1.0 - 2.0 * m / r_c + u_c2),
        })
    }

    fn residual(&self, r: f64, big_u: f64) -> f64 {
        let n = self.flux / (big_u * r * r);
        let h = 1.0 + self.gamma * self.k * n.powf(self.gamma - 1.0) / (self.gamma - 1.0);
        h * h * (1.0 - 2.0 * self.m / r + big_u * big_u) - self.bernoulli
    }

    /// The flow at radius `r` > 2M.
    pub fn at(&self, r: f64) -> MichelState {
        // Minimiser of F in ln U by golden section (F -> infinity at both ends).
        let (mut lo, mut hi) = ((1e-12f64).ln(), (1e3f64).ln());
        let g = 0.5 * (5f64.sqrt() - 1.0);
        let f = |l: f64| self.residual(r, l.exp());
        // 0.618^90 of the 34.5-wide bracket is below 1e-17: round-off.
        for _ in 0..90 {
            let (a, b) = (hi - g * (hi - lo), lo + g * (hi - lo));
            if f(a) < f(b) {
                hi = b;
            } else {
                lo = a;
            }
        }
        let l_min = 0.5 * (lo + hi);
        let big_u = if (r - self.r_c).abs() <= 1e-12 * self.r_c {
            self.u_c
        } else {
            // Subsonic branch outside r_c, supersonic inside; F changes sign once on each.
            let (mut a, mut b) = if r > self.r_c {
                ((1e-12f64).ln(), l_min)
            } else {
                (l_min, (1e3f64).ln())
            };
            let fa_pos = f(a) > 0.0;
            // 2^-64 of the bracket: round-off in ln U.
            for _ in 0..64 {
                let mid = 0.5 * (a + b);
                if (f(mid) > 0.0) == fa_pos {
                    a = mid;
                } else {
                    b = mid;
                }
            }
            (0.5 * (a + b)).exp()
        };
        let n = self.flux / (big_u * r * r);
        let p = self.k * n.powf(self.gamma);
        MichelState {
            n,
            u_r: -big_u,
            p,
            u: p / ((self.gamma - 1.0) * n),
        }
    }
}

/// Cold radial inflow: gas falling freely from rest at infinity along radial geodesics of a
/// Schwarzschild hole (marginally bound, E = -u_t = 1; Misner, Thorne & Wheeler 1973, section
/// 25.5, radial geodesics), with u^r = -sqrt(2M/r) from the
/// normalisation -(1 - 2M/r)(u^t)^2 + (u^r)^2 / (1 - 2M/r) = -1 and u_t = -1, and the density
/// from the baryon flux n u^r r^2 = const: n = n_ref (r_ref / r)^(3/2). It holds in
/// Schwarzschild and in Kerr-Schild coordinates with a = 0 (they share r, n and u^r). It is the
/// pressureless limit of [`Michel`]'s flow; [`FreeFall::at`] adds the pressure of a polytrope
/// P = K n^Gamma on that density, which the flow neglects: the exact solution of a fluid only
/// while the pressure's acceleration is negligible against gravity, which
/// [`FreeFall::pressure_ratio`] measures.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FreeFall {
    /// Black-hole mass.
    pub m: f64,
    /// Rest density at `r_ref`.
    pub n_ref: f64,
    /// The radius where the density is `n_ref`.
    pub r_ref: f64,
    /// Polytropic constant of the (negligible) pressure.
    pub k: f64,
    /// Adiabatic exponent of the (negligible) pressure.
    pub gamma: f64,
}

impl FreeFall {
    /// The inflow with density `n_ref` > 0 at `r_ref` > 2M, for `m` > 0, `k` >= 0 and
    /// 1 < `gamma` <= 2; an error names the argument out of range.
    ///
    /// ```
    /// use grsph_exact::michel::FreeFall;
    /// let f = FreeFall::new(1.0, 2.0, 10.0, 1e-12, 5.0 / 3.0).unwrap();
    /// let s = f.at(10.0);
    /// assert!((s.n - 2.0).abs() < 1e-15 && (s.u_r + 0.2f64.sqrt()).abs() < 1e-15);
    /// // A marginally bound geodesic: (u^r)^2 = 2M/r.
    /// assert!((f.at(3.0).u_r.powi(2) - 2.0 / 3.0).abs() < 1e-15);
    /// assert!(FreeFall::new(1.0, 2.0, 1.5, 0.0, 5.0 / 3.0).is_err());
    /// ```
    pub fn new(
        m: f64,
        n_ref: f64,
        r_ref: f64,
        k: f64,
        gamma: f64,
    ) -> Result<Self, crate::InputError> {
        crate::require(
            m > 0.0 && m.is_finite(),
            "m",
            m,
            "must be positive and finite",
        )?;
        crate::require(
            n_ref > 0.0 && n_ref.is_finite(),
            "n_ref",
            n_ref,
            "must be positive and finite",
        )?;
        crate::require(
            r_ref > 2.0 * m && r_ref.is_finite(),
            "r_ref",
            r_ref,
            "must lie outside the horizon, r > 2M",
        )?;
        crate::require(
            k >= 0.0 && k.is_finite(),
            "k",
            k,
            "must be non-negative and finite",
        )?;
        crate::require(
            gamma > 1.0 && gamma <= 2.0,
            "gamma",
            gamma,
            "must lie in (1, 2]",
        )?;
        Ok(Self {
            m,
            n_ref,
            r_ref,
            k,
            gamma,
        })
    }

    /// The flow at radius r (> 2M).
    pub fn at(&self, r: f64) -> MichelState {
        let n = self.n_ref * (self.r_ref / r).powf(1.5);
        let p = self.k * n.powf(self.gamma);
        MichelState {
            n,
            u_r: -(2.0 * self.m / r).sqrt(),
            p,
            u: p / ((self.gamma - 1.0) * n),
        }
    }

    /// The pressure's neglect at radius r: the sound speed squared over the infall speed
    /// squared, c_s^2 / (u^r)^2 with c_s^2 = Gamma P / (n h), the ratio of the pressure's
    /// acceleration to gravity's, up to a factor of order one.
    pub fn pressure_ratio(&self, r: f64) -> f64 {
        let s = self.at(r);
        let h = 1.0 + s.u + s.p / s.n;
        self.gamma * s.p / (s.n * h) / (s.u_r * s.u_r)
    }
}
