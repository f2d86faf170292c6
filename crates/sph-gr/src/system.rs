//! The right-hand side of the semi-discrete equations: density with grad-h (eqs. 14, 15, 18),
//! con2prim, and the momentum and energy equations (30), (39) with artificial dissipation.

use crate::SphError;
use crate::con2prim::{Conserved, con2prim};
use crate::eos::Eos;
use crate::params::{DissipationModel, SphParams};
use crate::state::{Derived, State};
use grsph_kernel::Kernel;
use grsph_metric::Metric;
use grsph_neighbors::{BoxDomain, NeighborList, Scratch, Search};
use rayon::prelude::*;
use std::marker::PhantomData;

/// A fluid of SPH particles on a fixed background spacetime: metric `M`, kernel `K`, equation of
/// state `E`, dissipation terms `Dm` and dimension `D` are compile-time choices; parameters
/// (mass, spin, Gamma, eta, ...) are fields.
#[derive(Clone, Debug)]
pub struct Sph<M, K, E, Dm, const D: usize> {
    /// The background spacetime.
    pub metric: M,
    /// The smoothing kernel.
    pub kernel: K,
    /// The equation of state.
    pub eos: E,
    /// Discretisation and dissipation parameters.
    pub params: SphParams,
    /// The simulation box.
    pub domain: BoxDomain<D>,
    /// Baryon number nu of each particle (constant).
    pub nu: Vec<f64>,
    /// Quantities derived in the last right-hand-side evaluation.
    pub derived: Derived,
    /// Neighbour lists of the last evaluation.
    pub neighbors: NeighborList,
    points: Vec<[f64; D]>,
    _dissipation: PhantomData<Dm>,
}

/// Contribution of neighbour b to particle a in the pair loop: with e_ab = (x_a - x_b)/r_ab,
/// dS_a += nu_b x e_ab, de_a += nu_b y, dN_a/dt += nu_b dn (the b side follows by antisymmetry:
/// x_ba = x_ab, y_ba = -y_ab).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PairTerms {
    /// Unit separation vector e_ab.
    pub e_ab: [f64; 3],
    /// Scalar momentum exchange (symmetric in a, b).
    pub x: f64,
    /// Energy exchange (antisymmetric in a, b).
    pub y: f64,
    /// This pair's term of eq. (19) for a, divided by nu_b.
    pub dn_a: f64,
    /// This pair's term of eq. (19) for b, divided by nu_a.
    pub dn_b: f64,
}

impl<M: Metric, K: Kernel, E: Eos, Dm: DissipationModel, const D: usize> Sph<M, K, E, Dm, D> {
    /// A new system. `h_guess` starts the first h-N iteration (any positive value near the
    /// answer, e.g. eta times the particle spacing).
    pub fn new(
        metric: M,
        kernel: K,
        eos: E,
        params: SphParams,
        domain: BoxDomain<D>,
        nu: Vec<f64>,
        h_guess: f64,
    ) -> Result<Self, SphError> {
        const { assert!(D >= 1 && D <= 3, "D must be 1, 2 or 3") };
        let self_only = kernel.sigma::<D>() * kernel.shape::<D>(0.0).0;
        if !(params.eta.is_finite() && params.eta.powi(D as i32) > self_only) {
            return Err(SphError::Param {
                name: "eta",
                value: params.eta,
                requirement: "eta^D must exceed the kernel's self-contribution sigma_D f(0)",
            });
        }
        if !(h_guess.is_finite() && h_guess > 0.0) {
            return Err(SphError::Param {
                name: "h_guess",
                value: h_guess,
                requirement: "must be finite and > 0",
            });
        }
        for (a, &v) in nu.iter().enumerate() {
            if !(v.is_finite() && v > 0.0) {
                return Err(SphError::BadParticle {
                    particle: a,
                    field: "nu",
                    value: v,
                });
            }
        }
        let n = nu.len();
        let mut derived = Derived::default();
        derived.resize(n);
        derived.h.fill(h_guess);
        Ok(Self {
            metric,
            kernel,
            eos,
            params,
            domain,
            nu,
            derived,
            neighbors: NeighborList::default(),
            points: Vec::new(),
            _dissipation: PhantomData,
        })
    }

    /// Number of particles.
    pub fn len(&self) -> usize {
        self.nu.len()
    }

    /// True if there are no particles.
    pub fn is_empty(&self) -> bool {
        self.nu.is_empty()
    }

    /// Maps positions back into the box along periodic axes.
    pub fn wrap_positions(&self, state: &mut State) {
        for a in 0..state.len() {
            let mut p: [f64; D] = core::array::from_fn(|k| state.x[k][a]);
            self.domain.wrap(&mut p);
            for k in 0..D {
                state.x[k][a] = p[k];
            }
        }
    }

    /// The full right-hand side at time `t`: fills `out` with dx^i/dt, dS_i/dt, de/dt and
    /// d alpha/dt, and `self.derived` with everything derived on the way.
    pub fn rhs(&mut self, t: f64, state: &State, out: &mut State) -> Result<(), SphError> {
        self.density(state)?;
        self.primitives(t, state, out)?;
        self.pair_forces(state, out);
        self.finish_rates(state, out);
        Ok(())
    }

    /// Solves eqs. (14) and (15) together for each particle's h and N, computes Omega (18), and
    /// rebuilds the neighbour lists with the new h.
    pub fn density(&mut self, state: &State) -> Result<(), SphError> {
        let n = self.len();
        if state.len() != n {
            return Err(SphError::SizeMismatch {
                state: state.len(),
                particles: n,
            });
        }
        self.derived.resize(n);
        self.points.clear();
        for a in 0..n {
            let mut p: [f64; D] = core::array::from_fn(|k| state.x[k][a]);
            self.domain.wrap(&mut p);
            self.points.push(p);
        }
        crate::passes::bump(|c| c.density += 1);
        let support = K::SUPPORT;
        let h_max = self.derived.h.iter().fold(0.0f64, |m, &h| m.max(h));
        let mut radius = support * 2.0 * h_max;
        for attempt in 0..8 {
            let capped = self.cap_radius(radius);
            let search = Search::new(&self.points, self.domain, capped)?;
            let results: Vec<Result<HSolution, DensityFail>> = (0..n)
                .into_par_iter()
                .map_init(
                    || (Scratch::default(), Vec::new(), Vec::new()),
                    |(scratch, cand, dist), a| self.solve_h(&search, a, scratch, cand, dist),
                )
                .collect();
            let mut grow = false;
            for (a, r) in results.iter().enumerate() {
                match r {
                    Ok(_) => {}
                    Err(DensityFail::NeedRadius) => grow = true,
                    Err(DensityFail::NoRoot { h }) => {
                        return Err(SphError::Density {
                            particle: a,
                            h: *h,
                            reason: "no smoothing length satisfies h = eta (nu / N)^(1/D)",
                        });
                    }
                }
            }
            if grow {
                if capped < radius || attempt == 7 {
                    return Err(SphError::Density {
                        particle: results.iter().position(Result::is_err).unwrap_or(0),
                        h: radius / support,
                        reason: "the smoothing length would exceed half the periodic box",
                    });
                }
                radius *= 2.0;
                continue;
            }
            let mut gather = Vec::with_capacity(n);
            for (a, r) in results.into_iter().enumerate() {
                let Ok(sol) = r else {
                    unreachable!("errors were returned above")
                };
                self.derived.h[a] = sol.h;
                self.derived.n_comp[a] = sol.n_comp;
                self.derived.omega[a] = sol.omega;
                gather.push(sol.gather);
            }
            // The candidates within R h_a are the gather half of the neighbour lists; adding
            // the scatter half (b with |r_ab| < R h_b) completes them.
            self.neighbors = NeighborList::from_gather(&gather);
            return Ok(());
        }
        unreachable!("the loop returns within 8 attempts")
    }

    fn cap_radius(&self, r: f64) -> f64 {
        let mut cap = r;
        for k in 0..D {
            if self.domain.periodic[k] {
                cap = cap.min(0.499 * self.domain.length(k));
            }
        }
        cap
    }

    /// One particle's h-N iteration: F(h) = sum_b nu_b W(r_ab, h) - nu_a (eta / h)^D = 0 by
    /// Newton-Raphson from the previous h with F'(h) = sum_b nu_b dW/dh + D nu_a eta^D / h^(D+1),
    /// safeguarded by bisection once the root is bracketed. F < 0 as h -> 0 (only the
    /// self-contribution, checked in `new`) and F > 0 for h large enough, so a root exists.
    fn solve_h(
        &self,
        search: &Search<D>,
        a: usize,
        scratch: &mut Scratch<D>,
        cand: &mut Vec<u32>,
        dist: &mut Vec<f64>,
    ) -> Result<HSolution, DensityFail> {
        let support = K::SUPPORT;
        let nu_a = self.nu[a];
        let eta_d = self.params.eta.powi(D as i32);
        let mut h = self.derived.h[a];
        // Candidates within 1.15 R h_prev cover the usual change of h in one step; a larger
        // change triggers a wider query.
        let mut h_search = 1.15 * h;
        let (mut lo, mut hi) = (0.0f64, f64::INFINITY);
        let mut queried_for = 0.0;
        for _ in 0..500 {
            if h_search > queried_for {
                if support * h_search > search.max_radius() {
                    return Err(DensityFail::NeedRadius);
                }
                cand.clear();
                dist.clear();
                search.within(
                    &self.points,
                    &self.points[a],
                    support * h_search,
                    scratch,
                    cand,
                );
                // Sorting makes the sums independent of the tree's visiting order.
                cand.sort_unstable();
                for &b in cand.iter() {
                    let d = self
                        .domain
                        .separation(&self.points[a], &self.points[b as usize]);
                    dist.push(d.iter().map(|c| c * c).sum::<f64>().sqrt());
                }
                queried_for = h_search;
            }
            let (mut nsum, mut dnsum) = (0.0, 0.0);
            for (&b, &r) in cand.iter().zip(dist.iter()) {
                let k = self.kernel.eval::<D>(r, h);
                nsum += self.nu[b as usize] * k.w;
                dnsum += self.nu[b as usize] * k.dw_dh;
            }
            let target = nu_a * eta_d / h.powi(D as i32);
            let f = nsum - target;
            let df = dnsum + D as f64 * target / h;
            if f < 0.0 {
                lo = lo.max(h);
            } else {
                hi = hi.min(h);
            }
            let mut next = h - f / df;
            if !(next > lo && next < hi && next.is_finite()) {
                // Outside the bracket: bisect, or, with no upper bound yet, grow h gently
                // (doubling overshot at open boundaries of narrow periodic boxes, where the
                // search radius cannot follow).
                next = if hi.is_finite() {
                    0.5 * (lo + hi)
                } else {
                    1.25 * h
                };
            }
            let converged = (next - h).abs() <= self.params.h_tol * h;
            if converged {
                // eq. (18) with dh/dN = -h / (D N).
                let omega = if self.params.grad_h {
                    1.0 + h / (D as f64 * nsum) * dnsum
                } else {
                    1.0
                };
                let r_max = support * h;
                let gather = cand
                    .iter()
                    .zip(dist.iter())
                    .filter(|&(&b, &r)| r < r_max && b as usize != a)
                    .map(|(&b, _)| b)
                    .collect();
                return Ok(HSolution {
                    h,
                    n_comp: nsum,
                    omega,
                    gather,
                });
            }
            h = next;
            if h > h_search {
                h_search = 1.2 * h;
            }
        }
        Err(DensityFail::NoRoot { h })
    }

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
        let params = self.params.con2prim;
        let results: Vec<Result<PrimOut, SphError>> = (0..n)
            .into_par_iter()
            .map(|a| {
                let m = evaluate_at(&self.metric, t, state, a)?;
                let cons = Conserved {
                    n_comp: self.derived.n_comp[a],
                    s_dn: [state.s_dn[0][a], state.s_dn[1][a], state.s_dn[2][a]],
                    e: state.e[a],
                };
                let guess = self.derived.p_guess[a];
                let guess = if guess > 0.0 { Some(guess) } else { None };
                let prim =
                    con2prim(&self.eos, &cons, &m.split, guess, &params).map_err(|source| {
                        SphError::Con2Prim {
                            particle: a,
                            source,
                        }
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
                let cs = self.eos.sound_speed2(prim.n, prim.u).sqrt();
                let g = &m.split.gamma_up;
                let mut v_char = 0.0f64;
                for k in 0..D {
                    let mut xi = [0.0; 3];
                    xi[k] = 1.0;
                    let (lp, lm) = char_speeds(
                        m.split.alpha,
                        &m.split.beta_up,
                        &[g[0][0], g[0][1], g[0][2], g[1][1], g[1][2], g[2][2]],
                        &prim.vel_up,
                        prim.lorentz,
                        cs,
                        &xi,
                    );
                    v_char = v_char.max(lp.abs()).max(lm.abs());
                }
                Ok(PrimOut {
                    prim,
                    sqrt_g: m.sqrt_minus_g,
                    alpha: m.split.alpha,
                    beta: m.split.beta_up,
                    gamma_up: [g[0][0], g[0][1], g[0][2], g[1][1], g[1][2], g[2][2]],
                    grav,
                    grav_t,
                    cs,
                    v_char,
                })
            })
            .collect();
        let d = &mut self.derived;
        d.cold_limit_count = 0;
        d.con2prim_iterations = 0;
        for (a, r) in results.into_iter().enumerate() {
            let o = r?;
            d.n[a] = o.prim.n;
            d.u[a] = o.prim.u;
            d.p[a] = o.prim.p;
            d.p_guess[a] = o.prim.p;
            d.enthalpy[a] = o.prim.enthalpy;
            d.theta[a] = o.prim.theta;
            d.cs[a] = o.cs;
            d.sqrt_g[a] = o.sqrt_g;
            d.lapse[a] = o.alpha;
            d.lorentz[a] = o.prim.lorentz;
            d.v_char[a] = o.v_char;
            d.cold_limit_count += usize::from(o.prim.cold_limit);
            d.con2prim_iterations += u64::from(o.prim.iterations);
            for k in 0..3 {
                d.v_up[k][a] = o.prim.v_up[k];
                d.vel_up[k][a] = o.prim.vel_up[k];
                d.shift[k][a] = o.beta[k];
                out.s_dn[k][a] = o.grav[k];
            }
            for k in 0..6 {
                d.gamma_up[k][a] = o.gamma_up[k];
            }
            // eq. (39): de/dt gets -(sqrt(-g) / 2N) T^{mu nu} d_t g_{mu nu}.
            out.e[a] = -o.grav_t;
        }
        Ok(())
    }

    /// Changes the particle set between steps (accretion, excision, injection): removes the
    /// particles with `keep[a] == false` from `state` and from this system (baryon numbers and
    /// the h and pressure guesses), keeping the order of the others, then appends the particles
    /// of `add` with baryon numbers `add_nu` and smoothing-length guesses `add_h`. Returns the
    /// new particle count. The next right-hand side rebuilds the neighbour lists.
    pub fn edit_particles(
        &mut self,
        state: &mut State,
        keep: &[bool],
        add: &State,
        add_nu: &[f64],
        add_h: &[f64],
    ) -> Result<usize, SphError> {
        let n = self.len();
        assert_eq!(keep.len(), n, "keep must have one entry per particle");
        assert!(
            add_nu.len() == add.len() && add_h.len() == add.len(),
            "add, add_nu and add_h must have the same length"
        );
        for (a, &v) in add_nu.iter().enumerate() {
            if !(v.is_finite() && v > 0.0) {
                return Err(SphError::BadParticle {
                    particle: n + a,
                    field: "nu",
                    value: v,
                });
            }
        }
        let compact = |v: &mut Vec<f64>| {
            let mut w = 0;
            for a in 0..n {
                if keep[a] {
                    v[w] = v[a];
                    w += 1;
                }
            }
            v.truncate(w);
        };
        for arr in state.arrays_mut() {
            compact(arr);
        }
        compact(&mut self.nu);
        compact(&mut self.derived.h);
        compact(&mut self.derived.p_guess);
        for (dst, src) in state.arrays_mut().into_iter().zip(add.arrays()) {
            dst.extend_from_slice(src);
        }
        self.nu.extend_from_slice(add_nu);
        self.derived.h.extend_from_slice(add_h);
        // No pressure guess: con2prim brackets from scratch for the new particles.
        self.derived
            .p_guess
            .extend(std::iter::repeat_n(0.0, add.len()));
        let m = self.nu.len();
        let (h, p_guess) = (
            std::mem::take(&mut self.derived.h),
            std::mem::take(&mut self.derived.p_guess),
        );
        self.derived.resize(m);
        self.derived.h = h;
        self.derived.p_guess = p_guess;
        Ok(m)
    }

    /// The time step allowed by `control` after a right-hand-side evaluation that produced
    /// `rates`: Courant with each particle's largest characteristic speed, and the acceleration
    /// criterion with |dv/dt| estimated as |dS/dt| / (h Theta) (S_i = h Theta g_{i mu} v^mu,
    /// eq. 26, differentiated at fixed h Theta and metric; Euclidean norm of the coordinate
    /// components).
    pub fn timestep(&self, rates: &State, control: &grsph_integrate::TimestepControl) -> f64 {
        let d = &self.derived;
        let acc: Vec<f64> = (0..self.len())
            .map(|a| {
                let s2: f64 = (0..3).map(|k| rates.s_dn[k][a] * rates.s_dn[k][a]).sum();
                s2.sqrt() / (d.enthalpy[a] * d.theta[a])
            })
            .collect();
        control.dt(&d.h, &d.v_char, &acc)
    }

    /// The pair interaction of a with neighbour b: eqs. (30), (39) and (19), plus the
    /// dissipation compiled in by `Dm` (docs/equations.md, section 3.5).
    #[inline]
    pub fn pair(&self, state: &State, a: usize, b: usize) -> PairTerms {
        let d = &self.derived;
        let sep = self.domain.separation(&self.points[a], &self.points[b]);
        let mut r_vec = [0.0; 3];
        r_vec[..D].copy_from_slice(&sep);
        let r = (r_vec[0] * r_vec[0] + r_vec[1] * r_vec[1] + r_vec[2] * r_vec[2]).sqrt();
        if r == 0.0 {
            return PairTerms::default();
        }
        let e_ab = [r_vec[0] / r, r_vec[1] / r, r_vec[2] / r];
        let fa = self.kernel.eval::<D>(r, d.h[a]).dw_dr;
        let fb = self.kernel.eval::<D>(r, d.h[b]).dw_dr;
        let pa = d.p[a] * d.sqrt_g[a] / (d.omega[a] * d.n_comp[a] * d.n_comp[a]);
        let pb = d.p[b] * d.sqrt_g[b] / (d.omega[b] * d.n_comp[b] * d.n_comp[b]);
        let va_e = d.v_up[0][a] * e_ab[0] + d.v_up[1][a] * e_ab[1] + d.v_up[2][a] * e_ab[2];
        let vb_e = d.v_up[0][b] * e_ab[0] + d.v_up[1][b] * e_ab[1] + d.v_up[2][b] * e_ab[2];
        // eq. (30): dS_a = -sum nu_b (Pa~ dW(h_a) + Pb~ dW(h_b)) e_ab;
        // eq. (39): de_a = -sum nu_b (Pa~ v_b.e dW(h_a) + Pb~ v_a.e dW(h_b)).
        let mut x = -(pa * fa + pb * fb);
        let mut y = -(pa * fa * vb_e + pb * fb * va_e);
        if Dm::VISCOSITY || Dm::CONDUCTIVITY {
            let f_bar = 0.5 * (fa + fb);
            let n_bar = 0.5 * (d.n_comp[a] + d.n_comp[b]);
            if Dm::VISCOSITY && va_e - vb_e < 0.0 {
                let ds_e = (0..3)
                    .map(|k| (state.s_dn[k][a] - state.s_dn[k][b]) * e_ab[k])
                    .sum::<f64>();
                if ds_e < 0.0 {
                    let v_sig = self.signal_speed(a, &e_ab).max(self.signal_speed(b, &e_ab));
                    let alpha = 0.5 * (state.alpha_av[a] + state.alpha_av[b]);
                    let pi = alpha * v_sig * ds_e / n_bar;
                    x += pi * f_bar;
                    y += pi * f_bar * 0.5 * (va_e + vb_e);
                }
            }
            if Dm::CONDUCTIVITY {
                // Conduction moves rest-frame internal energy. At fixed S, e changes by
                // du / Theta (eq. 32: e = v^i S_i + (1 + u) / Theta), so the exchange in e
                // carries 1 / Theta_bar; without it a fast particle would lose W times the
                // internal energy it is meant to give up.
                let rho_bar = 0.5 * (d.n[a] * d.enthalpy[a] + d.n[b] * d.enthalpy[b]);
                let v_u = ((d.p[a] - d.p[b]).abs() / rho_bar).sqrt();
                let theta_bar = 0.5 * (d.theta[a] + d.theta[b]);
                y += self.params.dissipation.alpha_u * v_u * (d.u[a] - d.u[b])
                    / (n_bar * theta_bar)
                    * f_bar;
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

    /// Largest |characteristic speed| of particle `a` along direction `e`.
    #[inline]
    fn signal_speed(&self, a: usize, e: &[f64; 3]) -> f64 {
        let d = &self.derived;
        let g: [f64; 6] = core::array::from_fn(|k| d.gamma_up[k][a]);
        let (lp, lm) = char_speeds(
            d.lapse[a],
            &[d.shift[0][a], d.shift[1][a], d.shift[2][a]],
            &g,
            &[d.vel_up[0][a], d.vel_up[1][a], d.vel_up[2][a]],
            d.lorentz[a],
            d.cs[a],
            e,
        );
        lp.abs().max(lm.abs())
    }

    /// The pair loop in one-sided form: each particle sums over its own neighbours and writes
    /// only its own rates (parallel, no locks, the same for any thread count).
    pub fn pair_forces(&mut self, state: &State, out: &mut State) {
        count_pair_loop::<Dm>();
        let n = self.len();
        let sums: Vec<([f64; 3], f64, f64)> = (0..n)
            .into_par_iter()
            .map(|a| {
                let (mut ds, mut de, mut dn) = ([0.0; 3], 0.0, 0.0);
                for &b in self.neighbors.neighbors(a) {
                    let b = b as usize;
                    let t = self.pair(state, a, b);
                    let nu_b = self.nu[b];
                    for k in 0..3 {
                        ds[k] += nu_b * t.x * t.e_ab[k];
                    }
                    de += nu_b * t.y;
                    dn += nu_b * t.dn_a;
                }
                (ds, de, dn)
            })
            .collect();
        for (a, (ds, de, dn)) in sums.into_iter().enumerate() {
            for k in 0..3 {
                out.s_dn[k][a] += ds[k];
            }
            out.e[a] += de;
            self.derived.dn_dt[a] = dn;
        }
    }

    /// The same sums as [`Sph::pair_forces`] in symmetric form: each unordered pair is computed
    /// once and applied to both particles (serial; for testing the one-sided form).
    pub fn pair_forces_symmetric(&mut self, state: &State, out: &mut State) {
        count_pair_loop::<Dm>();
        let n = self.len();
        let mut dn = vec![0.0; n];
        for a in 0..n {
            for &b in self.neighbors.neighbors(a) {
                let b = b as usize;
                if b <= a {
                    continue;
                }
                let t = self.pair(state, a, b);
                let (nu_a, nu_b) = (self.nu[a], self.nu[b]);
                for k in 0..3 {
                    out.s_dn[k][a] += nu_b * t.x * t.e_ab[k];
                    out.s_dn[k][b] -= nu_a * t.x * t.e_ab[k];
                }
                out.e[a] += nu_b * t.y;
                out.e[b] -= nu_a * t.y;
                dn[a] += nu_b * t.dn_a;
                dn[b] += nu_a * t.dn_b;
            }
        }
        self.derived.dn_dt = dn;
    }

    /// dx^i/dt = v^i and the viscosity switch (Morris & Monaghan 1997):
    /// d alpha/dt = max(dN/dt / N, 0) (alpha_max - alpha) - (alpha - alpha_min) decay c_s / h,
    /// zero when the switch (or viscosity) is off.
    pub fn finish_rates(&self, state: &State, out: &mut State) {
        let d = &self.derived;
        for k in 0..3 {
            out.x[k].copy_from_slice(&d.v_up[k]);
        }
        let p = &self.params.dissipation;
        if !(Dm::VISCOSITY && p.switch) {
            out.alpha_av.fill(0.0);
            return;
        }
        for a in 0..self.len() {
            let alpha = state.alpha_av[a];
            let source = (d.dn_dt[a] / d.n_comp[a]).max(0.0) * (p.alpha_max - alpha);
            let decay = (alpha - p.alpha_min) * p.decay * d.cs[a] / d.h[a];
            out.alpha_av[a] = source - decay;
        }
    }
}

impl<M: Metric, K: Kernel, E: Eos, Dm: DissipationModel, const D: usize> grsph_integrate::Rhs<State>
    for Sph<M, K, E, Dm, D>
{
    type Error = SphError;
    fn eval(&mut self, t: f64, y: &State, dydt: &mut State) -> Result<(), SphError> {
        self.rhs(t, y, dydt)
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

fn count_pair_loop<Dm: DissipationModel>() {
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

/// One particle's converged h-N iteration.
struct HSolution {
    h: f64,
    n_comp: f64,
    omega: f64,
    /// Sorted b != a with |r_ab| < R h.
    gather: Vec<u32>,
}

/// Why one particle's h-N iteration stopped.
enum DensityFail {
    /// The search radius must grow beyond the tree's.
    NeedRadius,
    /// No root was bracketed.
    NoRoot { h: f64 },
}

/// Per-particle output of the con2prim pass.
struct PrimOut {
    prim: crate::con2prim::Primitive,
    sqrt_g: f64,
    alpha: f64,
    beta: [f64; 3],
    gamma_up: [f64; 6],
    grav: [f64; 3],
    grav_t: f64,
    cs: f64,
    v_char: f64,
}

/// Characteristic coordinate speeds along direction xi (Banyuls et al. 1997; Font 2008,
/// Living Rev. Relativ. 11, 7, eq. 42 generalised to any direction), with V^2 = 1 - 1/W^2
/// taken from the Lorentz factor W (exact at W >> 1):
/// lambda_+- = alpha / (1 - V^2 c^2) (V_xi (1 - c^2) +- c sqrt((1 - V^2)(gamma^xixi (1 - V^2 c^2)
///             - V_xi^2 (1 - c^2)))) - beta_xi.
pub fn char_speeds(
    alpha: f64,
    beta_up: &[f64; 3],
    gamma_up: &[f64; 6],
    vel_up: &[f64; 3],
    lorentz: f64,
    cs: f64,
    xi: &[f64; 3],
) -> (f64, f64) {
    let g = gamma_up;
    let gxx = g[0] * xi[0] * xi[0]
        + g[3] * xi[1] * xi[1]
        + g[5] * xi[2] * xi[2]
        + 2.0 * (g[1] * xi[0] * xi[1] + g[2] * xi[0] * xi[2] + g[4] * xi[1] * xi[2]);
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
