//! The primitives pass: con2prim per particle, the gravity sources of eqs. (30) and (39), sound
//! and characteristic speeds. It writes the rates' gravity terms, which the pair forces then add
//! to (see `Sph::rhs` for the order).

use super::*;

impl<M: Metric, K: Kernel, E: Eos, Dm: DissipationModel, const D: usize> Sph<M, K, E, Dm, D> {
    /// con2prim for every particle, with the metric evaluated once per particle; stores the
    /// primitives, metric data for signal speeds, and writes the gravitational source terms of
    /// eqs. (30) and (39) into `out.s_dn` and `out.e` (zero on a flat spacetime).
    pub fn primitives(&mut self, t: f64, state: &State, out: &mut State) -> Result<(), SphError> {
        let n = self.len();
        out.resize(n);
        if !M::IS_FLAT {
            crate::passes::bump(|c| c.gravity += 1);
        }
        if !M::IS_STATIC {
            crate::passes::bump(|c| c.dtg += 1);
        }
        // In blocks of PRIM_BLOCK particles: con2prim in parallel into a block-sized buffer,
        // then copied into the derived arrays in order (the first failure in index order is
        // reported, whatever the threads), so the buffer does not grow with the particle count.
        let mut results = std::mem::take(&mut self.prim_work.0);
        results.resize_with(n.min(PRIM_BLOCK), || {
            Err(SphError::SizeMismatch {
                state: 0,
                particles: 0,
            })
        });
        self.derived.cold_limit_count = 0;
        self.derived.con2prim_iterations = 0;
        for first in (0..n).step_by(PRIM_BLOCK) {
            let last = (first + PRIM_BLOCK).min(n);
            let block = &mut results[..last - first];
            self.primitives_block(t, state, first, block);
            if let Err(e) = self.store_primitives(first, block, out) {
                self.prim_work.0 = results;
                return Err(e);
            }
        }
        self.prim_work.0 = results;
        Ok(())
    }

    /// con2prim and the metric data of particles `first..first + block.len()`, into `block`.
    fn primitives_block(
        &self,
        t: f64,
        state: &State,
        first: usize,
        block: &mut [Result<PrimOut, SphError>],
    ) {
        let this = self;
        block.par_iter_mut().enumerate().for_each(|(i, slot)| {
            let a = first + i;
            if !this.is_touched(a) {
                return;
            }
            *slot = (|| {
                let s = this;
                let m = evaluate_at(&s.metric, t, state, a)?;
                let cons = Conserved {
                    n_comp: s.derived.n_comp[a],
                    s_dn: [state.s_dn[0][a], state.s_dn[1][a], state.s_dn[2][a]],
                    e: state.e[a],
                };
                let (prim, e_cons) = s
                    .recover(&cons, state.entropy[a], &m.split, s.derived.p_guess[a])
                    .map_err(|source| SphError::Con2Prim {
                        particle: a,
                        source,
                    })?;
                // Gravity: (sqrt(-g) / 2N) T^{mu nu} d g_{mu nu} with
                // T^{mu nu} = n h U^mu U^nu + P g^{mu nu}, U^mu = Theta (1, v^i), and
                // sqrt(-g) n h Theta^2 / (2N) = h Theta / 2 since N = sqrt(-g) Theta n (eq. 11).
                let mut grav = [0.0; 3];
                let mut grav_t = 0.0;
                if !M::IS_FLAT {
                    let vv = [1.0, prim.v_up[0], prim.v_up[1], prim.v_up[2]];
                    let c_u = 0.5 * prim.enthalpy * prim.theta;
                    let c_p = 0.5 * m.sqrt_minus_g * prim.p / cons.n_comp;
                    let contract = |dg: &[[f64; 4]; 4]| {
                        let mut s = 0.0;
                        for mu in 0..4 {
                            for nu in 0..4 {
                                s += (c_u * vv[mu] * vv[nu] + c_p * m.g_up[mu][nu]) * dg[mu][nu];
                            }
                        }
                        s
                    };
                    for i in 0..3 {
                        grav[i] = contract(&m.derivs.dg_dx[i]);
                    }
                    if !M::IS_STATIC {
                        grav_t = contract(&m.derivs.dg_dt);
                    }
                }
                let cs = s.eos.sound_speed2(prim.n, prim.u).sqrt();
                let g = &m.split.gamma_up;
                let mut v_char = 0.0f64;
                let mut v_rel = 0.0f64;
                for k in 0..D {
                    let mut xi = [0.0; 3];
                    xi[k] = 1.0;
                    let (lp, lm) = char_speeds(
                        m.split.alpha,
                        &m.split.beta_up,
                        &Sym3::from_matrix(g),
                        &prim.vel_up,
                        prim.lorentz,
                        cs,
                        &xi,
                    );
                    v_char = v_char.max(lp.abs()).max(lm.abs());
                    let vk = prim.v_up[k];
                    v_rel = v_rel.max((lp - vk).abs()).max((lm - vk).abs());
                }
                Ok(PrimOut {
                    prim,
                    sqrt_g: m.sqrt_minus_g,
                    alpha: m.split.alpha,
                    beta: m.split.beta_up,
                    gamma_up: Sym3::from_matrix(g),
                    grav,
                    grav_t,
                    cs,
                    v_char,
                    v_rel,
                    e_cons,
                })
            })();
        });
    }

    /// Copies a block of [`Sph::primitives_block`] results into the derived arrays and the
    /// gravity rates of `out`; stops at the first failure.
    fn store_primitives(
        &mut self,
        first: usize,
        block: &mut [Result<PrimOut, SphError>],
        out: &mut State,
    ) -> Result<(), SphError> {
        for (i, slot) in block.iter_mut().enumerate() {
            let a = first + i;
            // With individual time steps, a particle no evaluated one reads keeps what it had.
            if !self.is_touched(a) {
                continue;
            }
            let d = &mut self.derived;
            let o = match slot {
                Ok(o) => *o,
                Err(_) => {
                    let placeholder = Err(SphError::SizeMismatch {
                        state: 0,
                        particles: 0,
                    });
                    return Err(
                        std::mem::replace(slot, placeholder).expect_err("matched Err above")
                    );
                }
            };
            d.n[a] = o.prim.n;
            d.u[a] = o.prim.u;
            d.p[a] = o.prim.p;
            d.p_guess[a] = o.prim.p;
            // Kept only in the entropy form (`Derived::resize`); zero in the energy form.
            if let Some(slot) = d.e_cons.get_mut(a) {
                *slot = o.e_cons;
            }
            d.enthalpy[a] = o.prim.enthalpy;
            d.theta[a] = o.prim.theta;
            d.cs[a] = o.cs;
            d.lorentz[a] = o.prim.lorentz;
            d.v_char[a] = o.v_char;
            d.v_rel[a] = o.v_rel;
            d.inv_h[a] = 1.0 / d.h[a];
            d.p_tilde[a] = o.prim.p * o.sqrt_g / (d.omega[a] * d.n_comp[a] * d.n_comp[a]);
            d.cold_limit_count += usize::from(o.prim.cold_limit);
            d.con2prim_iterations += u64::from(o.prim.iterations);
            for k in 0..3 {
                d.v_up[k][a] = o.prim.v_up[k];
                out.s_dn[k][a] = o.grav[k];
            }
            // A flat metric's are constants (`Sph::metric_at`), not kept per particle.
            if !M::IS_FLAT {
                d.sqrt_g[a] = o.sqrt_g;
                d.lapse[a] = o.alpha;
                for k in 0..3 {
                    d.vel_up[k][a] = o.prim.vel_up[k];
                    d.shift[k][a] = o.beta[k];
                }
                for k in 0..6 {
                    d.gamma_up[k][a] = o.gamma_up.0[k];
                }
            }
            // eq. (39): de/dt gets -(sqrt(-g) / 2N) T^{mu nu} d_t g_{mu nu}.
            out.e[a] = -o.grav_t;
            // The gravity sources' de/dt - v^i dS_i/dt (the explicit x and t dependence of e),
            // which `finish_rates` takes out of the entropy's heating.
            out.entropy[a] = if self.params.thermal == crate::Thermal::Entropy {
                out.e[a] - (0..3).map(|k| o.prim.v_up[k] * o.grav[k]).sum::<f64>()
            } else {
                0.0
            };
        }
        Ok(())
    }
}

impl<M: Metric, K: Kernel, E: Eos, Dm: DissipationModel, const D: usize> Sph<M, K, E, Dm, D> {
    /// con2prim in the parameters' thermal form: from (N, S_i, e), or from (N, S_i, A) with
    /// `entropy` = A (then also the e the state implies; zero in the energy form). `p_guess`
    /// is the last pressure (ignored unless positive).
    #[inline]
    pub(super) fn recover(
        &self,
        cons: &Conserved,
        entropy: f64,
        split: &grsph_metric::Split3p1,
        p_guess: f64,
    ) -> Result<(crate::con2prim::Primitive, f64), crate::con2prim::Con2PrimError> {
        let params = &self.params.con2prim;
        match self.params.thermal {
            crate::Thermal::Energy => {
                let guess = if p_guess > 0.0 { Some(p_guess) } else { None };
                con2prim(&self.eos, cons, split, guess, params).map(|p| (p, 0.0))
            }
            crate::Thermal::Entropy => crate::con2prim::con2prim_entropy(
                &self.eos,
                cons.n_comp,
                cons.s_dn,
                entropy,
                split,
                params,
            ),
        }
    }
}

/// Particles per block of the primitives pass: large enough that the fork-join per block is
/// negligible, small enough that the block's results (about 250 bytes each) stay a fixed ~1 MB.
const PRIM_BLOCK: usize = 4096;

impl<M: Metric, K: Kernel, E: Eos, Dm: DissipationModel, const D: usize> Sph<M, K, E, Dm, D> {
    /// The coordinate velocities v^i at (t, `state`) alone, written into `out.x` (the other
    /// rates of `out` are not touched): con2prim per particle with the metric at its position
    /// and the computing-frame density of the last [`Sph::rhs`] extrapolated to `t` at first
    /// order, N + (t - t_N) dN/dt (eq. 19's rate, from the same evaluation), since N needs
    /// the neighbour sums (with individual time steps, from each particle's own last density
    /// pass). Nothing in `self.derived` changes (con2prim starts from the last
    /// evaluation's pressures), so the call can be repeated. For the one-evaluation
    /// leapfrog's drift (`grsph_integrate::leapfrog_kdk`).
    pub fn drift_rates(&mut self, t: f64, state: &State, out: &mut State) -> Result<(), SphError> {
        self.drift_rates_masked(t, state, None, out)
    }

    /// As [`Sph::drift_rates`] for the particles with `mask[a]` alone (the other rows of `out.x`
    /// are not touched).
    pub fn drift_rates_where(
        &mut self,
        t: f64,
        state: &State,
        mask: &[bool],
        out: &mut State,
    ) -> Result<(), SphError> {
        if mask.len() != self.len() {
            return Err(SphError::SizeMismatch {
                state: mask.len(),
                particles: self.len(),
            });
        }
        self.drift_rates_masked(t, state, Some(mask), out)
    }

    fn drift_rates_masked(
        &mut self,
        t: f64,
        state: &State,
        mask: Option<&[bool]>,
        out: &mut State,
    ) -> Result<(), SphError> {
        let n = self.len();
        if state.len() != n || self.derived.dn_dt.len() != n {
            return Err(SphError::SizeMismatch {
                state: state.len(),
                particles: n,
            });
        }
        out.resize(n);
        let (mut rows, mut res) = (
            std::mem::take(&mut self.drift_rows),
            std::mem::take(&mut self.drift_res.0),
        );
        let this = &*self;
        let times = &this.density_times;
        let one = |a: usize| -> Result<[f64; 3], SphError> {
            let d = &this.derived;
            let ev = [t, state.x[0][a], state.x[1][a], state.x[2][a]];
            this.metric
                .check_event(&ev)
                .map_err(|source| SphError::Metric {
                    particle: a,
                    source,
                })?;
            let split = this.metric.split(&ev);
            let t_n = times.get(a).copied().unwrap_or(this.density_time);
            let cons = Conserved {
                n_comp: d.n_comp[a] + (t - t_n) * d.dn_dt[a],
                s_dn: [state.s_dn[0][a], state.s_dn[1][a], state.s_dn[2][a]],
                e: state.e[a],
            };
            match this.recover(&cons, state.entropy[a], &split, d.p_guess[a]) {
                Ok((prim, _)) => Ok(prim.v_up),
                Err(source) => Err(SphError::Con2Prim {
                    particle: a,
                    source,
                }),
            }
        };
        let Some(mask) = mask else {
            let [x0, x1, x2] = &mut out.x;
            // Written straight into the rates (no per-particle buffer); of several failures
            // the first in index order is reported, whatever the threads.
            let failed = x0
                .par_iter_mut()
                .zip(x1.par_iter_mut().zip(x2.par_iter_mut()))
                .enumerate()
                .filter_map(|(a, (v0, (v1, v2)))| match one(a) {
                    Ok(v) => {
                        (*v0, *v1, *v2) = (v[0], v[1], v[2]);
                        None
                    }
                    Err(e) => Some(e),
                })
                .min_by_key(failed_particle);
            (self.drift_rows, self.drift_res.0) = (rows, res);
            return failed.map_or(Ok(()), Err);
        };
        // Some particles (individual time steps: those starting or ending a drift, often a few
        // of many): the work runs over their indices, not over every particle.
        rows.clear();
        rows.extend((0..n as u32).filter(|&a| mask[a as usize]));
        rows.par_iter()
            .map(|&a| one(a as usize))
            .collect_into_vec(&mut res);
        let mut failed = None;
        for (&a, r) in rows.iter().zip(&mut res) {
            match std::mem::replace(r, Ok([0.0; 3])) {
                Ok(v) => {
                    for k in 0..3 {
                        out.x[k][a as usize] = v[k];
                    }
                }
                // Rows ascend: the first failure is the lowest-numbered one.
                Err(e) => {
                    failed.get_or_insert(e);
                }
            }
        }
        (self.drift_rows, self.drift_res.0) = (rows, res);
        failed.map_or(Ok(()), Err)
    }
}

/// The particle a per-particle error names (usize::MAX for others): of several failures in a
/// parallel pass the lowest-numbered one is reported, whatever the threads.
pub(super) fn failed_particle(e: &SphError) -> usize {
    match e {
        SphError::Metric { particle, .. } | SphError::Con2Prim { particle, .. } => *particle,
        _ => usize::MAX,
    }
}

/// The metric at particle `a` of `state` at time `t`, after checking that the event lies in the
/// spacetime's valid region.
pub(crate) fn evaluate_at<M: Metric>(
    metric: &M,
    t: f64,
    state: &State,
    a: usize,
) -> Result<grsph_metric::MetricEval, SphError> {
    let ev = [t, state.x[0][a], state.x[1][a], state.x[2][a]];
    metric.check_event(&ev).map_err(|source| SphError::Metric {
        particle: a,
        source,
    })?;
    Ok(metric.evaluate(&ev))
}

/// A symmetric 3x3 matrix (gamma^ij) as its six independent entries in the order xx, xy, xz,
/// yy, yz, zz: the one place that order is written (`Derived::gamma_up` stores the same six
/// per particle).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sym3(pub [f64; 6]);

impl Sym3 {
    /// The six entries of a symmetric matrix (its upper triangle is read).
    #[inline]
    pub fn from_matrix(m: &[[f64; 3]; 3]) -> Self {
        Self([m[0][0], m[0][1], m[0][2], m[1][1], m[1][2], m[2][2]])
    }

    /// The full matrix.
    #[inline]
    pub fn to_matrix(&self) -> [[f64; 3]; 3] {
        let g = &self.0;
        [[g[0], g[1], g[2]], [g[1], g[3], g[4]], [g[2], g[4], g[5]]]
    }

    /// The quadratic form M^ij xi_i xi_j.
    #[inline(always)]
    pub fn quad(&self, xi: &[f64; 3]) -> f64 {
        let g = &self.0;
        g[0] * xi[0] * xi[0]
            + g[3] * xi[1] * xi[1]
            + g[5] * xi[2] * xi[2]
            + 2.0 * (g[1] * xi[0] * xi[1] + g[2] * xi[0] * xi[2] + g[4] * xi[1] * xi[2])
    }
}

/// Per-particle output of the con2prim pass.
#[derive(Clone, Copy, Debug)]
pub(super) struct PrimOut {
    prim: crate::con2prim::Primitive,
    sqrt_g: f64,
    alpha: f64,
    beta: [f64; 3],
    gamma_up: Sym3,
    grav: [f64; 3],
    grav_t: f64,
    cs: f64,
    v_char: f64,
    v_rel: f64,
    e_cons: f64,
}

/// Characteristic coordinate speeds along direction xi (Banyuls et al. 1997; Font 2008,
/// Living Rev. Relativ. 11, 7, eq. 42 generalised to any direction), with V^2 = 1 - 1/W^2
/// taken from the Lorentz factor W (exact at W >> 1):
/// lambda_+- = alpha / (1 - V^2 c^2) (V_xi (1 - c^2) +- c sqrt((1 - V^2)(gamma^xixi (1 - V^2 c^2)
///             - V_xi^2 (1 - c^2)))) - beta_xi.
#[inline(always)]
pub fn char_speeds(
    alpha: f64,
    beta_up: &[f64; 3],
    gamma_up: &Sym3,
    vel_up: &[f64; 3],
    lorentz: f64,
    cs: f64,
    xi: &[f64; 3],
) -> (f64, f64) {
    let gxx = gamma_up.quad(xi);
    let one_minus_v2 = 1.0 / (lorentz * lorentz);
    let v2 = 1.0 - one_minus_v2;
    let v_xi = vel_up[0] * xi[0] + vel_up[1] * xi[1] + vel_up[2] * xi[2];
    let b_xi = beta_up[0] * xi[0] + beta_up[1] * xi[1] + beta_up[2] * xi[2];
    let c2 = cs * cs;
    let den = 1.0 - v2 * c2;
    let root = ((one_minus_v2 * (gxx * den - v_xi * v_xi * (1.0 - c2))).max(0.0)).sqrt();
    let lp = alpha / den * (v_xi * (1.0 - c2) + cs * root) - b_xi;
    let lm = alpha / den * (v_xi * (1.0 - c2) - cs * root) - b_xi;
    (lp, lm)
}
