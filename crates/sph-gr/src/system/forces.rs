//! The pair loop: the SPH momentum and energy exchange of eqs. (30) and (39) with artificial
//! dissipation (raw or reconstructed jumps), and the viscosity switch's rates.

use super::*;

impl<M: Metric, K: Kernel, E: Eos, Dm: DissipationModel, const D: usize> Sph<M, K, E, Dm, D> {
    /// The pair interaction of a with neighbour b: eqs. (30), (39) and (19), plus the
    /// dissipation compiled in by `Dm` (docs/equations.md, section 3.5), on reconstructed jumps
    /// if the parameters ask for them (then [`Sph::gradients`] must have run for this particle
    /// set: it panics, saying so, if the slopes are missing). Always with the kernel gradients:
    /// the pair loops use the matrix-corrected ones where the parameters ask for them.
    #[inline]
    pub fn pair(&self, state: &State, a: usize, b: usize) -> PairTerms {
        if self.reconstructing() {
            self.assert_slopes();
            self.pair_with::<true>(state, a, b)
        } else {
            self.pair_with::<false>(state, a, b)
        }
    }

    /// The pair's dS_i and de (each to be multiplied by nu_b) as the pair loops compute them:
    /// with the matrix-corrected gradients where the parameters ask for them (then
    /// [`Sph::force_matrices`] must have run, as [`Sph::rhs`] does), else [`Sph::pair`]'s.
    pub fn pair_rates(&self, state: &State, a: usize, b: usize) -> ([f64; 3], f64) {
        if self.matrix_forces() {
            self.assert_force_matrices();
            let (ds, y, _, _) = if self.reconstructing() {
                self.assert_slopes();
                self.pair_matrix_with::<true>(state, a, b)
            } else {
                self.pair_matrix_with::<false>(state, a, b)
            };
            (ds, y)
        } else {
            let t = self.pair(state, a, b);
            (t.e_ab.map(|e| t.x * e), t.y)
        }
    }

    /// The reconstructed pair terms read every particle's slopes: a clear message instead of an
    /// index out of bounds when [`Sph::gradients`] was not run (`rhs` always runs it).
    pub(super) fn assert_slopes(&self) {
        assert!(
            self.derived.slopes.len() == self.len(),
            "reconstruction is on: call Sph::gradients after Sph::primitives and before the pair \
             loop (slopes for {} of {} particles)",
            self.derived.slopes.len(),
            self.len()
        );
    }

    /// Whether the dissipation acts on reconstructed jumps (and the gradient pass runs).
    #[inline]
    pub(super) fn reconstructing(&self) -> bool {
        (Dm::VISCOSITY || Dm::CONDUCTIVITY)
            && self.params.dissipation.reconstruction != crate::Reconstruction::Off
    }

    /// [`Sph::pair`] with the reconstruction compiled in (`R`) or out.
    #[inline]
    pub(super) fn pair_with<const R: bool>(&self, state: &State, a: usize, b: usize) -> PairTerms {
        let d = &self.derived;
        let sep = self.domain.separation(&self.points[a], &self.points[b]);
        let mut r_vec = [0.0; 3];
        r_vec[..D].copy_from_slice(&sep);
        let r2 = r_vec[0] * r_vec[0] + r_vec[1] * r_vec[1] + r_vec[2] * r_vec[2];
        // Candidates beyond both supports (the lists' skin) interact with exactly zero terms.
        let reach = K::SUPPORT * d.h[a].max(d.h[b]);
        if r2 == 0.0 || r2 >= reach * reach {
            return PairTerms::default();
        }
        let r = r2.sqrt();
        let e_ab = [r_vec[0] / r, r_vec[1] / r, r_vec[2] / r];
        let fa = self.kernel.dw_dr_inv::<D>(r, d.inv_h[a]);
        let fb = self.kernel.dw_dr_inv::<D>(r, d.inv_h[b]);
        let (pa, pb) = (d.p_tilde[a], d.p_tilde[b]);
        let va_e = d.v_up[0][a] * e_ab[0] + d.v_up[1][a] * e_ab[1] + d.v_up[2][a] * e_ab[2];
        let vb_e = d.v_up[0][b] * e_ab[0] + d.v_up[1][b] * e_ab[1] + d.v_up[2][b] * e_ab[2];
        // eq. (30): dS_a = -sum nu_b (Pa~ dW(h_a) + Pb~ dW(h_b)) e_ab;
        // eq. (39): de_a = -sum nu_b (Pa~ v_b.e dW(h_a) + Pb~ v_a.e dW(h_b)).
        let mut x = -(pa * fa + pb * fb);
        let mut y = -(pa * fa * vb_e + pb * fb * va_e);
        if Dm::VISCOSITY || Dm::CONDUCTIVITY {
            let f_bar = 0.5 * (fa + fb);
            let (pi, cond) = self.dissipation::<R>(state, a, b, &e_ab, r, va_e, vb_e);
            if let Some(pi) = pi {
                x += pi * f_bar;
                y += pi * f_bar * 0.5 * (va_e + vb_e);
            }
            if Dm::CONDUCTIVITY {
                y += cond * f_bar;
            }
        }
        PairTerms {
            e_ab,
            x,
            y,
            dn_a: (va_e - vb_e) * fa / d.omega[a],
            dn_b: (va_e - vb_e) * fb / d.omega[b],
        }
    }

    /// The dissipation of a pair along e_ab (docs/equations.md, section 3.5): the viscosity's
    /// Pi_ab (None where the pair does not approach or its momentum jump does not converge),
    /// multiplying the mean kernel gradient in dS and, times the mean velocity along e_ab, in
    /// de; and the conductivity's coefficient of the mean kernel gradient in de (zero without
    /// conductivity). Both on reconstructed jumps if `R`.
    #[inline]
    #[allow(clippy::too_many_arguments)]
    fn dissipation<const R: bool>(
        &self,
        state: &State,
        a: usize,
        b: usize,
        e_ab: &[f64; 3],
        r: f64,
        va_e: f64,
        vb_e: f64,
    ) -> (Option<f64>, f64) {
        let limiter = match self.params.dissipation.reconstruction {
            crate::Reconstruction::Linear { limiter, .. } => limiter,
            crate::Reconstruction::Off => crate::Limiter::VanLeer,
        };
        let d = &self.derived;
        let n_bar = 0.5 * (d.n_comp[a] + d.n_comp[b]);
        let mut pi = None;
        if Dm::VISCOSITY && va_e - vb_e < 0.0 {
            let ds_e = (0..3)
                .map(|k| (state.s_dn[k][a] - state.s_dn[k][b]) * e_ab[k])
                .sum::<f64>();
            if ds_e < 0.0 {
                let ds_e = if R {
                    let (ga, gb) = (d.slopes[a].along_s(e_ab), d.slopes[b].along_s(e_ab));
                    limiter.jump(ds_e, r, ga, gb)
                } else {
                    ds_e
                };
                let v_sig = self.signal_speed(a, e_ab).max(self.signal_speed(b, e_ab));
                let alpha = 0.5 * (state.alpha_av[a] + state.alpha_av[b]);
                pi = Some(alpha * v_sig * ds_e / n_bar);
            }
        }
        let mut cond = 0.0;
        if Dm::CONDUCTIVITY {
            // Conduction moves rest-frame internal energy. At fixed S, e changes by
            // du / Theta (eq. 32: e = v^i S_i + (1 + u) / Theta), so the exchange in e
            // carries 1 / Theta_bar; without it a fast particle would lose W times the
            // internal energy it is meant to give up.
            let rho_bar = 0.5 * (d.n[a] * d.enthalpy[a] + d.n[b] * d.enthalpy[b]);
            let v_u = ((d.p[a] - d.p[b]).abs() / rho_bar).sqrt();
            let theta_bar = 0.5 * (d.theta[a] + d.theta[b]);
            let du = d.u[a] - d.u[b];
            let du = if R {
                let (ga, gb) = (d.slopes[a].along_u(e_ab), d.slopes[b].along_u(e_ab));
                limiter.jump(du, r, ga, gb)
            } else {
                du
            };
            cond = self.params.dissipation.alpha_u * v_u * du / (n_bar * theta_bar);
        }
        (pi, cond)
    }

    /// [`Sph::pair_with`] with the matrix-corrected gradients (`crate::corrected`): every
    /// kernel gradient of a's smoothing length multiplied by C_a, of b's by C_b
    /// (`derived.force_matrix`, from [`Sph::force_matrices`]). Returns the pair's dS_i (to be
    /// multiplied by nu_b), de and the dN/dt terms (the latter with the plain kernel, eq. 19).
    #[inline]
    pub(super) fn pair_matrix_with<const R: bool>(
        &self,
        state: &State,
        a: usize,
        b: usize,
    ) -> ([f64; 3], f64, f64, f64) {
        let d = &self.derived;
        let sep = self.domain.separation(&self.points[a], &self.points[b]);
        let mut r_vec = [0.0; 3];
        r_vec[..D].copy_from_slice(&sep);
        let r2 = r_vec[0] * r_vec[0] + r_vec[1] * r_vec[1] + r_vec[2] * r_vec[2];
        let reach = K::SUPPORT * d.h[a].max(d.h[b]);
        if r2 == 0.0 || r2 >= reach * reach {
            return ([0.0; 3], 0.0, 0.0, 0.0);
        }
        let r = r2.sqrt();
        let e_ab = [r_vec[0] / r, r_vec[1] / r, r_vec[2] / r];
        let fa = self.kernel.dw_dr_inv::<D>(r, d.inv_h[a]);
        let fb = self.kernel.dw_dr_inv::<D>(r, d.inv_h[b]);
        let ga = crate::corrected::apply(&d.force_matrix[a], &e_ab.map(|e| fa * e));
        let gb = crate::corrected::apply(&d.force_matrix[b], &e_ab.map(|e| fb * e));
        let (pa, pb) = (d.p_tilde[a], d.p_tilde[b]);
        let va = [d.v_up[0][a], d.v_up[1][a], d.v_up[2][a]];
        let vb = [d.v_up[0][b], d.v_up[1][b], d.v_up[2][b]];
        let dot = |u: &[f64; 3], w: &[f64; 3]| u[0] * w[0] + u[1] * w[1] + u[2] * w[2];
        let (va_e, vb_e) = (dot(&va, &e_ab), dot(&vb, &e_ab));
        // eqs. (30), (39) with grad_a W_ab(h_a) -> G_a, grad_a W_ab(h_b) -> G_b.
        let mut ds: [f64; 3] = core::array::from_fn(|k| -(pa * ga[k] + pb * gb[k]));
        let mut y = -(pa * dot(&vb, &ga) + pb * dot(&va, &gb));
        if Dm::VISCOSITY || Dm::CONDUCTIVITY {
            let g_bar: [f64; 3] = core::array::from_fn(|k| 0.5 * (ga[k] + gb[k]));
            let (pi, cond) = self.dissipation::<R>(state, a, b, &e_ab, r, va_e, vb_e);
            if let Some(pi) = pi {
                for k in 0..3 {
                    ds[k] += pi * g_bar[k];
                }
                let v_mid: [f64; 3] = core::array::from_fn(|k| 0.5 * (va[k] + vb[k]));
                y += pi * dot(&v_mid, &g_bar);
            }
            if Dm::CONDUCTIVITY {
                y += cond * dot(&e_ab, &g_bar);
            }
        }
        (
            ds,
            y,
            (va_e - vb_e) * fa / d.omega[a],
            (va_e - vb_e) * fb / d.omega[b],
        )
    }

    /// Largest |characteristic speed| of particle `a` along direction `e`: in the coordinate
    /// frame, or relative to the particle's own coordinate velocity along `e` with
    /// `DissipationParams::relative_signal`.
    #[inline]
    pub(super) fn signal_speed(&self, a: usize, e: &[f64; 3]) -> f64 {
        let d = &self.derived;
        let m = self.metric_at(a);
        let (lp, lm) = char_speeds(
            m.lapse,
            &m.shift,
            &m.gamma_up,
            &m.vel_up,
            d.lorentz[a],
            d.cs[a],
            e,
        );
        if self.params.dissipation.relative_signal {
            let v_e = d.v_up[0][a] * e[0] + d.v_up[1][a] * e[1] + d.v_up[2][a] * e[2];
            (lp - v_e).abs().max((lm - v_e).abs())
        } else {
            lp.abs().max(lm.abs())
        }
    }

    /// The pair loop in one-sided form: each particle sums over its own neighbours and writes
    /// only its own rates (parallel, no locks, the same for any thread count).
    /// Without reconstruction it runs in lanes (`system/lanes.rs`), with it one pair at a time.
    pub fn pair_forces(&mut self, state: &State, out: &mut State) {
        self.pair_forces_using(PairLoop::Lanes, state, out);
    }

    pub(super) fn pair_forces_with<const R: bool>(&mut self, state: &State, out: &mut State) {
        if R {
            self.assert_slopes();
        }
        self.one_sided(out, |this, a| {
            let (mut ds, mut de, mut dn) = ([0.0; 3], 0.0, 0.0);
            for b in this.neighbors.neighbors(a) {
                let b = b as usize;
                let t = this.pair_with::<R>(state, a, b);
                let nu_b = this.nu[b];
                for k in 0..3 {
                    ds[k] += nu_b * t.x * t.e_ab[k];
                }
                de += nu_b * t.y;
                dn += nu_b * t.dn_a;
            }
            (ds, de, dn)
        });
    }

    /// The one-sided pair loop with the matrix-corrected gradients ([`Sph::pair_matrix_with`]).
    pub(super) fn pair_forces_matrix<const R: bool>(&mut self, state: &State, out: &mut State) {
        if R {
            self.assert_slopes();
        }
        self.assert_force_matrices();
        self.one_sided(out, |this, a| {
            let (mut ds, mut de, mut dn) = ([0.0; 3], 0.0, 0.0);
            for b in this.neighbors.neighbors(a) {
                let b = b as usize;
                let (s, y, dn_a, _) = this.pair_matrix_with::<R>(state, a, b);
                let nu_b = this.nu[b];
                for k in 0..3 {
                    ds[k] += nu_b * s[k];
                }
                de += nu_b * y;
                dn += nu_b * dn_a;
            }
            (ds, de, dn)
        });
    }

    /// The matrix-corrected pair terms read every particle's C: a clear message instead of an
    /// index out of bounds when [`Sph::force_matrices`] was not run (`rhs` always runs it).
    pub(super) fn assert_force_matrices(&self) {
        assert!(
            self.derived.force_matrix.len() == self.len(),
            "matrix-corrected forces are on: call Sph::force_matrices after Sph::density and \
             before the pair loop (matrices for {} of {} particles)",
            self.derived.force_matrix.len(),
            self.len()
        );
    }

    /// The frame of a one-sided pair loop: `sums(self, a)` gives particle a's pair sums
    /// (dS_i, de, dN/dt), which are added to `out` (dN/dt stored), in parallel over the
    /// particles that are not held (and, with individual time steps, active). A held
    /// particle's S and e do not change (the gravity sources that `primitives` wrote are
    /// dropped too), so it gets zero rates.
    pub(super) fn one_sided<F>(&mut self, out: &mut State, sums: F)
    where
        F: Fn(&Self, usize) -> ([f64; 3], f64, f64) + Sync,
    {
        count_pair_loop::<Dm>();
        let n = self.len();
        out.resize(n);
        let mut dn_dt = std::mem::take(&mut self.derived.dn_dt);
        dn_dt.resize(n, 0.0);
        let this = &*self;
        let [s0, s1, s2] = &mut out.s_dn;
        (
            s0.par_iter_mut(),
            s1.par_iter_mut(),
            s2.par_iter_mut(),
            out.e.par_iter_mut(),
            dn_dt.par_iter_mut(),
        )
            .into_par_iter()
            .enumerate()
            .for_each(|(a, (s0, s1, s2, e, dn_a))| {
                // With individual time steps only the active particles' rates are computed
                // (an inactive one keeps its dN/dt; its other rows are not used).
                if !this.active.is_empty() && !this.active[a] {
                    return;
                }
                if this.is_held(a) {
                    (*s0, *s1, *s2, *e, *dn_a) = (0.0, 0.0, 0.0, 0.0, 0.0);
                    return;
                }
                let (ds, de, dn) = sums(this, a);
                *s0 += ds[0];
                *s1 += ds[1];
                *s2 += ds[2];
                *e += de;
                *dn_a = dn;
            });
        self.derived.dn_dt = dn_dt;
    }

    /// The same sums as [`Sph::pair_forces`] in symmetric form: each unordered pair is computed
    /// once and applied to both particles (serial; for testing the one-sided form).
    pub fn pair_forces_symmetric(&mut self, state: &State, out: &mut State) {
        count_pair_loop::<Dm>();
        let n = self.len();
        let mut dn = vec![0.0; n];
        let matrix = self.matrix_forces();
        if matrix {
            self.assert_force_matrices();
        }
        if self.reconstructing() {
            self.assert_slopes();
        }
        for a in 0..n {
            for b in self.neighbors.neighbors(a) {
                let b = b as usize;
                if b <= a {
                    continue;
                }
                let (ds, y, dn_a, dn_b) = if matrix {
                    if self.reconstructing() {
                        self.pair_matrix_with::<true>(state, a, b)
                    } else {
                        self.pair_matrix_with::<false>(state, a, b)
                    }
                } else {
                    let t = self.pair(state, a, b);
                    (t.e_ab.map(|e| t.x * e), t.y, t.dn_a, t.dn_b)
                };
                let (nu_a, nu_b) = (self.nu[a], self.nu[b]);
                for k in 0..3 {
                    out.s_dn[k][a] += nu_b * ds[k];
                    out.s_dn[k][b] -= nu_a * ds[k];
                }
                out.e[a] += nu_b * y;
                out.e[b] -= nu_a * y;
                dn[a] += nu_b * dn_a;
                dn[b] += nu_a * dn_b;
            }
        }
        for a in 0..n {
            if self.is_held(a) {
                for k in 0..3 {
                    out.s_dn[k][a] = 0.0;
                }
                out.e[a] = 0.0;
                dn[a] = 0.0;
            }
        }
        self.derived.dn_dt = dn;
    }

    /// dx^i/dt = v^i and the viscosity switch (Morris & Monaghan 1997):
    /// d alpha/dt = max(dN/dt / N, 0) (alpha_max - alpha) - (alpha - alpha_min) decay c_s / h,
    /// zero when the switch (or viscosity) is off and for held particles (which move with
    /// their own velocity); and the entropy variable's rate (`Sph::entropy_rates`).
    pub fn finish_rates(&self, state: &State, out: &mut State) {
        let d = &self.derived;
        for k in 0..3 {
            out.x[k].copy_from_slice(&d.v_up[k]);
        }
        self.entropy_rates(out);
        let p = &self.params.dissipation;
        if !(Dm::VISCOSITY && p.switch) {
            out.alpha_av.fill(0.0);
            return;
        }
        for a in 0..self.len() {
            let alpha = state.alpha_av[a];
            let source = (d.dn_dt[a] / d.n_comp[a]).max(0.0) * (p.alpha_max - alpha);
            let decay = (alpha - p.alpha_min) * p.decay * d.cs[a] / d.h[a];
            out.alpha_av[a] = if self.is_held(a) { 0.0 } else { source - decay };
        }
    }
}

impl<M: Metric, K: Kernel, E: Eos, Dm: DissipationModel, const D: usize> Sph<M, K, E, Dm, D> {
    /// dA/dt of the entropy variable with `Thermal::Entropy` (zero otherwise, and zero without
    /// dissipation: the ideal equations conserve each particle's entropy). At fixed x, N and
    /// entropy de = v^i dS_i (v = de/dS), and at fixed x, S and N de = T ds / Theta
    /// (docs/equations.md, section 3.9), so with the ideal terms' share of de/dt - v^i dS_i/dt,
    /// the gravity sources' (written by `primitives` into `out.entropy`) and the pressure's
    /// P sqrt(-g) / N^2 dN/dt (eq. 19's dN/dt: the pair loop's pressure terms give exactly
    /// this), taken out, what is left is the dissipation's heating T ds/dt / Theta;
    /// dA/dt = (dA/du)_n T ds/dt. Self-gravity adds g_i to dS_i/dt and v^i g_i to de/dt, and
    /// nothing here. Held particles and, with individual time steps, inactive ones get zero.
    fn entropy_rates(&self, out: &mut State) {
        if self.params.thermal != crate::Thermal::Entropy || !(Dm::VISCOSITY || Dm::CONDUCTIVITY) {
            out.entropy.fill(0.0);
            return;
        }
        let d = &self.derived;
        for a in 0..self.len() {
            if self.is_held(a) || (!self.active.is_empty() && !self.active[a]) {
                out.entropy[a] = 0.0;
                continue;
            }
            let v_ds: f64 = (0..3).map(|k| d.v_up[k][a] * out.s_dn[k][a]).sum();
            let sqrt_g = self.metric_at(a).sqrt_g;
            let pressure = d.p[a] * sqrt_g / (d.n_comp[a] * d.n_comp[a]) * d.dn_dt[a];
            let heat = out.e[a] - v_ds - out.entropy[a] - pressure;
            let per_heat = self.eos.entropy_per_heat(d.n[a]).unwrap_or(0.0);
            out.entropy[a] = per_heat * d.theta[a] * heat;
        }
    }
}

pub(super) fn count_pair_loop<Dm: DissipationModel>() {
    crate::passes::bump(|c| {
        c.pair_loop += 1;
        if Dm::VISCOSITY {
            c.viscosity += 1;
        }
        if Dm::CONDUCTIVITY {
            c.conductivity += 1;
        }
    });
}
