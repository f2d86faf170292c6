//! The Boyer-Lindquist radius r of a Cartesian-type point, shared by both Kerr forms.
//!
//! In Kerr-Schild and in Cartesian Boyer-Lindquist coordinates, r is the oblate-spheroidal
//! radius defined by (x^2 + y^2) / (r^2 + a^2) + z^2 / r^2 = 1, i.e. the positive root of
//! r^4 - (rho^2 - a^2) r^2 - a^2 z^2 = 0 with rho^2 = x^2 + y^2 + z^2. With b = rho^2 - a^2 and
//! D = sqrt(b^2 + 4 a^2 z^2) = 2 r^2 - b, implicit differentiation gives
//! d_i r = (r^2 x_i + a^2 z delta_iz) / (r D).

/// r and its gradient (and optionally Hessian) at a spatial point.
pub(crate) struct Spheroidal {
    pub r: f64,
    /// d r / d x^i.
    pub dr: [f64; 3],
    /// D = sqrt(b^2 + 4 a^2 z^2) = 2 r^2 - rho^2 + a^2 (the Jacobian of the defining quartic
    /// over 2r).
    pub d: f64,
}

impl Spheroidal {
    pub(crate) fn new(a: f64, x: f64, y: f64, z: f64) -> Self {
        let a2 = a * a;
        let b = x * x + y * y + z * z - a2;
        let d = (b * b + 4.0 * a2 * z * z).sqrt();
        // For b < 0 (inside the ring's disc) the textbook root (b + D) / 2 cancels; the
        // conjugate form 2 a^2 z^2 / (D - b) is exact there.
        let r2 = if b >= 0.0 {
            0.5 * (b + d)
        } else {
            2.0 * a2 * z * z / (d - b)
        };
        let r = r2.sqrt();
        let inv = 1.0 / (r * d);
        Self {
            r,
            dr: [r2 * x * inv, r2 * y * inv, (r2 + a2) * z * inv],
            d,
        }
    }

    /// The Hessian d_i d_j r, differentiating d_j r = N_j / (r D) with N_j = r^2 x_j + a^2 z
    /// delta_jz and d_i D = 4 r d_i r - 2 x_i:
    /// d_i d_j r = [2 r x_j d_i r + r^2 delta_ij + a^2 delta_iz delta_jz
    ///              - (D + 4 r^2) d_i r d_j r + 2 r x_i d_j r] / (r D).
    pub(crate) fn hessian(&self, a: f64, xyz: [f64; 3]) -> [[f64; 3]; 3] {
        let r = self.r;
        let inv = 1.0 / (r * self.d);
        let mut h = [[0.0; 3]; 3];
        for i in 0..3 {
            for j in 0..3 {
                let mut num = 2.0 * r * xyz[j] * self.dr[i] + 2.0 * r * xyz[i] * self.dr[j]
                    - (self.d + 4.0 * r * r) * self.dr[i] * self.dr[j];
                if i == j {
                    num += r * r;
                }
                if i == 2 && j == 2 {
                    num += a * a;
                }
                h[i][j] = num * inv;
            }
        }
        h
    }
}
