//! The right-hand side of the semi-discrete equations: density with grad-h (eqs. 14, 15, 18),
//! con2prim, and the momentum and energy equations (30), (39) with artificial dissipation.

use crate::SphError;
use crate::con2prim::{Conserved, con2prim};
use crate::eos::Eos;
use crate::params::{DissipationModel, SphParams};
use crate::state::{Derived, State};
use grsph_kernel::Kernel;
use grsph_metric::Metric;
use grsph_neighbors::{BoxDomain, NeighborList};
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
    /// Candidate neighbour lists (CSR, rows sorted): for each a, a superset of the b with
    /// |r_ab| < max(R h_a, R h_b), reused across evaluations (see [`Sph::density`]).
    pub neighbors: NeighborList,
    /// Held (boundary) particles: empty, or one flag per particle (see [`Sph::set_held`]).
    held: Vec<bool>,
    pub(crate) points: Vec<[f64; D]>,
    cache: CandidateCache<D>,
    h_work: Work<HSolution>,
    prim_work: Work<Result<PrimOut, SphError>>,
    order: Work<(u64, u32)>,
    perm: Work<u32>,
    permute_tmp: Work<f64>,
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
            held: Vec::new(),
            points: Vec::new(),
            cache: CandidateCache::default(),
            h_work: Work::default(),
            prim_work: Work::default(),
            order: Work::default(),
            perm: Work::default(),
            permute_tmp: Work::default(),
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

    /// Marks boundary particles: a held particle keeps its evolved state (S_i, e and the
    /// viscosity parameter have zero rates) and moves with its own velocity, while it takes
    /// part in every density sum and exerts pressure, viscous and conductive forces on its
    /// neighbours (which are not returned to it, so the fluid's totals change by the
    /// boundary's forces). An empty mask holds nothing. `held` has one entry per particle or
    /// none; the mask follows the particles through [`Sph::reorder_morton`] and
    /// [`Sph::edit_particles`] (added particles are not held).
    pub fn set_held(&mut self, held: Vec<bool>) -> Result<(), SphError> {
        if !(held.is_empty() || held.len() == self.len()) {
            return Err(SphError::Param {
                name: "held",
                value: held.len() as f64,
                requirement: "the held mask needs one entry per particle (or none)",
            });
        }
        self.held = if held.iter().any(|&h| h) {
            held
        } else {
            Vec::new()
        };
        Ok(())
    }

    /// The held-particle mask: empty if no particle is held, else one flag per particle.
    pub fn held(&self) -> &[bool] {
        &self.held
    }

    /// True if particle `a` is held (a boundary particle).
    #[inline]
    pub fn is_held(&self, a: usize) -> bool {
        self.held.get(a).copied().unwrap_or(false)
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
        if self.reconstructing() {
            self.gradients(state);
        }
        self.pair_forces(state, out);
        self.finish_rates(state, out);
        Ok(())
    }

    /// Solves eqs. (14) and (15) together for each particle's h and N and computes Omega (18).
    ///
    /// The sums run over cached candidate lists (`self.neighbors`): for each a, every b with
    /// |r_ab| < max(C_a, C_b) at the positions of the last rebuild, where the reach is
    /// C_a = (1 + skin) R h_a. They stay complete (every b with |r_ab| < max(R h_a, R h_b) is
    /// listed) while R h_a + 2 d_max <= C_a for every a, d_max being the largest displacement
    /// since the rebuild; the lists are rebuilt from a k-d tree when that fails. Kernel terms of
    /// listed pairs beyond both supports are exactly zero and the lists are sorted, so every sum
    /// is bitwise the one over the exact neighbours, whenever the lists were built.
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
        let mut work = std::mem::take(&mut self.h_work.0);
        work.resize(n, HSolution::default());
        let result = self.density_into(&mut work);
        self.h_work.0 = work;
        result
    }

    fn density_into(&mut self, work: &mut [HSolution]) -> Result<(), SphError> {
        let n = self.len();
        let support = K::SUPPORT;
        let mut rebuilt = 0;
        for attempt in 0..16 {
            let mut fresh = false;
            if !self.cache.valid_for(n) {
                // Each further rebuild within one call widens the reach by 1.25: a root far
                // above the previous h (start-up guesses, skin 0) is then reached in a few.
                self.rebuild_candidates(1.25f64.powi(rebuilt))?;
                rebuilt += 1;
                fresh = true;
            }
            let d_max = self.cache.max_displacement(&self.points, &self.domain);
            let this = &*self;
            work.par_iter_mut()
                .enumerate()
                .for_each(|(a, slot)| *slot = this.solve_h(a, d_max));
            // Grow the reach of the particles whose iteration left their lists, or whose lists
            // no longer cover R h_a after the displacement.
            let mut grow = false;
            for (a, sol) in work.iter().enumerate() {
                match sol.status {
                    HStatus::Converged => {}
                    HStatus::NeedReach => grow = true,
                    HStatus::NoRoot => {
                        return Err(SphError::Density {
                            particle: a,
                            h: sol.h,
                            reason: "no smoothing length satisfies h = eta (nu / N)^(1/D)",
                        });
                    }
                }
            }
            if grow {
                if fresh && self.cache.capped {
                    let a = work
                        .iter()
                        .position(|s| s.status == HStatus::NeedReach)
                        .unwrap_or(0);
                    return Err(SphError::Density {
                        particle: a,
                        h: work[a].h,
                        reason: "the smoothing length would exceed half the periodic box",
                    });
                }
                if attempt == 15 {
                    break;
                }
                // Rebuild around the best h known for every particle: the roots found and,
                // for the others, where their iteration left the lists.
                for (a, sol) in work.iter().enumerate() {
                    self.derived.h[a] = sol.h;
                }
                self.cache.invalidate();
                continue;
            }
            for (a, sol) in work.iter().enumerate() {
                self.derived.h[a] = sol.h;
                self.derived.n_comp[a] = sol.n_comp;
                self.derived.omega[a] = sol.omega;
            }
            let _ = support;
            return Ok(());
        }
        Err(SphError::Density {
            particle: 0,
            h: self.derived.h.first().copied().unwrap_or(0.0),
            reason: "the candidate lists could not be made to cover the smoothing lengths",
        })
    }

    /// Forgets the candidate neighbour lists: the next evaluation rebuilds them from a k-d
    /// tree. Never needed for correctness (the lists check their own validity); for tests and
    /// for measuring the cost of a rebuild.
    pub fn invalidate_neighbour_lists(&mut self) {
        self.cache.invalidate();
    }

    /// Rebuilds the candidate lists with reach C_a = (1 + skin) R h_a times `widen` (capped
    /// below half a periodic box), from a k-d tree over the current positions.
    fn rebuild_candidates(&mut self, widen: f64) -> Result<(), SphError> {
        let support = K::SUPPORT;
        let cap = self.cap_radius(f64::INFINITY);
        let grow = (1.0 + self.params.skin) * widen;
        let mut capped = false;
        self.cache.reach.clear();
        for &h in &self.derived.h {
            let mut c = grow * support * h;
            if c > cap {
                c = cap;
                capped = true;
            }
            self.cache.reach.push(c);
        }
        self.neighbors = grsph_neighbors::build_neighbor_list(
            &self.points,
            &self.cache.reach,
            1.0,
            self.domain,
        )?;
        // Size every worker's scratch for the longest list now, so that evaluations between
        // rebuilds allocate nothing (whichever worker a particle lands on).
        let longest = (0..self.len())
            .map(|a| self.neighbors.neighbors(a).len())
            .max()
            .unwrap_or(0)
            + 1;
        rayon::broadcast(|_| SCRATCH.with_borrow_mut(|sc| sc.reserve(longest)));
        self.cache.origin.clear();
        self.cache.origin.extend_from_slice(&self.points);
        self.cache.capped = capped;
        self.cache.rebuilds += 1;
        crate::passes::bump(|c| c.neighbour_rebuilds += 1);
        Ok(())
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
    /// The sums run over the cached candidates; a root beyond their reach
    /// (R h + 2 d_max > C_a) asks for a rebuild.
    fn solve_h(&self, a: usize, d_max: f64) -> HSolution {
        SCRATCH.with_borrow_mut(|scratch| self.solve_h_with(a, d_max, scratch))
    }

    fn solve_h_with(&self, a: usize, d_max: f64, sc: &mut HScratch) -> HSolution {
        let support = K::SUPPORT;
        let nu_a = self.nu[a];
        let eta_d = self.params.eta.powi(D as i32);
        let mut h = self.derived.h[a];
        // h may reach h_limit before the lists stop covering its support.
        let h_limit = (self.cache.reach[a] - 2.0 * d_max) / support;
        if !(h <= h_limit) {
            return HSolution::need_reach(h);
        }
        // Distances to the candidates, in list order, for those that can matter: the self term
        // and b within the reach that remains valid.
        sc.r.clear();
        sc.nu.clear();
        let xa = &self.points[a];
        let r_keep = support * h_limit;
        // The self term goes where a falls in the sorted list.
        let mut self_pending = true;
        for &b in self.neighbors.neighbors(a) {
            let b = b as usize;
            if self_pending && b > a {
                sc.r.push(0.0);
                sc.nu.push(nu_a);
                self_pending = false;
            }
            let d = self.domain.separation(xa, &self.points[b]);
            let r2: f64 = d.iter().map(|c| c * c).sum();
            if r2 < r_keep * r_keep {
                sc.r.push(r2.sqrt());
                sc.nu.push(self.nu[b]);
            }
        }
        if self_pending {
            sc.r.push(0.0);
            sc.nu.push(nu_a);
        }
        let (mut lo, mut hi) = (0.0f64, f64::INFINITY);
        for _ in 0..500 {
            let (nsum, dnsum) = self.kernel_sums(sc, h);
            let target = nu_a * eta_d / h.powi(D as i32);
            let f = nsum - target;
            let df = dnsum + D as f64 * target / h;
            if f < 0.0 {
                lo = lo.max(h);
            } else {
                hi = hi.min(h);
            }
            // Converged when the Newton step is below the tolerance; tested before the
            // bracket, which at the root itself can no longer hold the (round-off) step.
            let converged = (f / df).abs() <= self.params.h_tol * h;
            let mut next = h - f / df;
            if !(converged || (next > lo && next < hi && next.is_finite())) {
                // Outside the bracket: bisect, or, with no upper bound yet, grow h gently
                // (doubling overshot at open boundaries of narrow periodic boxes, where the
                // search radius cannot follow).
                next = if hi.is_finite() {
                    0.5 * (lo + hi)
                } else {
                    1.25 * h
                };
            }
            if converged || (next - h).abs() <= self.params.h_tol * h {
                // eq. (18) with dh/dN = -h / (D N).
                let omega = if self.params.grad_h {
                    1.0 + h / (D as f64 * nsum) * dnsum
                } else {
                    1.0
                };
                return HSolution {
                    h,
                    n_comp: nsum,
                    omega,
                    status: HStatus::Converged,
                };
            }
            h = next;
            // Every iterate's sums must be complete, or the path (and so the root found)
            // would depend on the lists.
            if h > h_limit {
                return HSolution::need_reach(h);
            }
        }
        HSolution {
            h,
            status: HStatus::NoRoot,
            ..HSolution::default()
        }
    }

    /// sum_b nu_b W(r_b, h) and sum_b nu_b dW/dh(r_b, h) over the candidates inside the
    /// support, r_b < R h. Those are first gathered, in list order, into `sc.rs`/`sc.nus`: the
    /// summed set and its order are then the same whatever superset the lists hold, so the
    /// four-lane sums below (term i in lane i mod 4) do not depend on when the lists were
    /// rebuilt, nor on the number of threads.
    #[inline]
    fn kernel_sums(&self, sc: &mut HScratch, h: f64) -> (f64, f64) {
        let r_max = K::SUPPORT * h;
        sc.rs.clear();
        sc.nus.clear();
        for (&r, &nu) in sc.r.iter().zip(&sc.nu) {
            if r < r_max {
                sc.rs.push(r);
                sc.nus.push(nu);
            }
        }
        let inv_h = 1.0 / h;
        let norm = self.kernel.sigma::<D>() * inv_h.powi(D as i32);
        let norm1 = norm * inv_h;
        let mut s = [0.0f64; 4];
        let mut ds = [0.0f64; 4];
        let rc = sc.rs.chunks_exact(4);
        let nc = sc.nus.chunks_exact(4);
        let (r_tail, nu_tail) = (rc.remainder(), nc.remainder());
        for (r4, nu4) in rc.zip(nc) {
            for l in 0..4 {
                let q = r4[l] * inv_h;
                let (f, df) = self.kernel.shape::<D>(q);
                s[l] += nu4[l] * f;
                ds[l] += nu4[l] * (D as f64 * f + q * df);
            }
        }
        for (l, (&r, &nu)) in r_tail.iter().zip(nu_tail).enumerate() {
            let q = r * inv_h;
            let (f, df) = self.kernel.shape::<D>(q);
            s[l] += nu * f;
            ds[l] += nu * (D as f64 * f + q * df);
        }
        // W = norm f and dW/dh = -norm1 (D f + q f'), as in Kernel::eval.
        (
            norm * ((s[0] + s[1]) + (s[2] + s[3])),
            -norm1 * ((ds[0] + ds[1]) + (ds[2] + ds[3])),
        )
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
        let mut results = std::mem::take(&mut self.prim_work.0);
        results.resize_with(n, || {
            Err(SphError::SizeMismatch {
                state: 0,
                particles: 0,
            })
        });
        let this = &*self;
        results.par_iter_mut().enumerate().for_each(|(a, slot)| {
            *slot = (|| {
                let s = this;
                let m = evaluate_at(&s.metric, t, state, a)?;
                let cons = Conserved {
                    n_comp: s.derived.n_comp[a],
                    s_dn: [state.s_dn[0][a], state.s_dn[1][a], state.s_dn[2][a]],
                    e: state.e[a],
                };
                let guess = s.derived.p_guess[a];
                let guess = if guess > 0.0 { Some(guess) } else { None };
                let prim = con2prim(&s.eos, &cons, &m.split, guess, &params).map_err(|source| {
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
                let cs = s.eos.sound_speed2(prim.n, prim.u).sqrt();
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
            })();
        });
        let d = &mut self.derived;
        d.cold_limit_count = 0;
        d.con2prim_iterations = 0;
        for a in 0..n {
            let o = match &results[a] {
                Ok(o) => *o,
                Err(_) => {
                    let placeholder = Err(SphError::SizeMismatch {
                        state: 0,
                        particles: 0,
                    });
                    let e = std::mem::replace(&mut results[a], placeholder);
                    self.prim_work.0 = results;
                    return Err(e.expect_err("matched Err above"));
                }
            };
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
            d.inv_h[a] = 1.0 / d.h[a];
            d.p_tilde[a] = o.prim.p * o.sqrt_g / (d.omega[a] * d.n_comp[a] * d.n_comp[a]);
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
        self.prim_work.0 = results;
        Ok(())
    }

    /// Changes the particle set between steps (accretion, excision, injection): removes the
    /// particles with `keep[a] == false` from `state` and from this system (baryon numbers and
    /// the h and pressure guesses and the held mask), keeping the order of the others, then appends the particles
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
        if !self.held.is_empty() {
            let mut w = 0;
            for a in 0..n {
                if keep[a] {
                    self.held[w] = self.held[a];
                    w += 1;
                }
            }
            self.held.truncate(w);
            self.held.extend(std::iter::repeat_n(false, add.len()));
        }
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
        self.cache.invalidate();
        Ok(m)
    }

    /// Sorts the particles along a Morton (Z-order) curve of their wrapped positions, so that
    /// particles close in space are close in memory (the k-d tree queries and the pair loops
    /// then walk memory nearly in order). Permutes `state`, the baryon numbers and the h and
    /// pressure guesses and the held mask, and invalidates the candidate lists. Returns the permutation: new
    /// index i holds the particle that had index `perm[i]`; apply it to per-particle data kept
    /// elsewhere (ids) with [`permute`]. Deterministic: equal codes are ordered by index.
    pub fn reorder_morton(&mut self, state: &mut State) -> &[u32] {
        let n = self.len();
        assert_eq!(
            state.len(),
            n,
            "state and system must have the same particles"
        );
        let mut pts = std::mem::take(&mut self.points);
        pts.clear();
        for a in 0..n {
            let mut p: [f64; D] = core::array::from_fn(|k| state.x[k][a]);
            self.domain.wrap(&mut p);
            pts.push(p);
        }
        // The box per axis: the domain where it is finite, else the particles' extent.
        let mut lo = [f64::INFINITY; D];
        let mut hi = [f64::NEG_INFINITY; D];
        for p in &pts {
            for k in 0..D {
                lo[k] = lo[k].min(p[k]);
                hi[k] = hi[k].max(p[k]);
            }
        }
        for k in 0..D {
            if self.domain.lo[k].is_finite() && self.domain.hi[k].is_finite() {
                lo[k] = lo[k].min(self.domain.lo[k]);
                hi[k] = hi[k].max(self.domain.hi[k]);
            }
        }
        let bits = (63 / D as u32).min(52);
        let scale = (1u64 << bits) as f64;
        let keys = &mut self.order.0;
        keys.clear();
        for (a, p) in pts.iter().enumerate() {
            let mut cells = [0u64; D];
            for k in 0..D {
                let len = hi[k] - lo[k];
                let s = if len > 0.0 { (p[k] - lo[k]) / len } else { 0.0 };
                cells[k] = ((s * scale) as u64).min((1u64 << bits) - 1);
            }
            keys.push((morton_code(&cells, bits), a as u32));
        }
        keys.sort_unstable();
        let perm = &mut self.perm.0;
        perm.clear();
        perm.extend(keys.iter().map(|&(_, a)| a));
        let tmp = &mut self.permute_tmp.0;
        for arr in state.arrays_mut() {
            permute_with(perm, arr, tmp);
        }
        permute_with(perm, &mut self.nu, tmp);
        permute_with(perm, &mut self.derived.h, tmp);
        permute_with(perm, &mut self.derived.p_guess, tmp);
        if !self.held.is_empty() {
            permute(perm, &mut self.held);
        }
        self.points = pts;
        self.points.clear();
        self.cache.invalidate();
        &self.perm.0
    }

    /// The time step allowed by `control` after a right-hand-side evaluation that produced
    /// `rates`: Courant with each particle's largest characteristic speed, and the acceleration
    /// criterion with |dv/dt| estimated as |dS/dt| / (h Theta) (S_i = h Theta g_{i mu} v^mu,
    /// eq. 26, differentiated at fixed h Theta and metric; Euclidean norm of the coordinate
    /// components).
    pub fn timestep(&self, rates: &State, control: &grsph_integrate::TimestepControl) -> f64 {
        let d = &self.derived;
        control.dt_by(self.len(), |a| {
            let s2: f64 = (0..3).map(|k| rates.s_dn[k][a] * rates.s_dn[k][a]).sum();
            (
                d.h[a],
                d.v_char[a],
                s2.sqrt() / (d.enthalpy[a] * d.theta[a]),
            )
        })
    }

    /// The pair interaction of a with neighbour b: eqs. (30), (39) and (19), plus the
    /// dissipation compiled in by `Dm` (docs/equations.md, section 3.5), on reconstructed jumps
    /// if the parameters ask for them (then [`Sph::gradients`] must have run for this particle
    /// set: it panics, saying so, if the slopes are missing).
    #[inline]
    pub fn pair(&self, state: &State, a: usize, b: usize) -> PairTerms {
        if self.reconstructing() {
            self.assert_slopes();
            self.pair_with::<true>(state, a, b)
        } else {
            self.pair_with::<false>(state, a, b)
        }
    }

    /// The reconstructed pair terms read every particle's slopes: a clear message instead of an
    /// index out of bounds when [`Sph::gradients`] was not run (`rhs` always runs it).
    fn assert_slopes(&self) {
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
    fn reconstructing(&self) -> bool {
        (Dm::VISCOSITY || Dm::CONDUCTIVITY)
            && self.params.dissipation.reconstruction != crate::Reconstruction::Off
    }

    /// [`Sph::pair`] with the reconstruction compiled in (`R`) or out.
    #[inline]
    fn pair_with<const R: bool>(&self, state: &State, a: usize, b: usize) -> PairTerms {
        let limiter = match self.params.dissipation.reconstruction {
            crate::Reconstruction::Linear { limiter, .. } => limiter,
            crate::Reconstruction::Off => crate::Limiter::VanLeer,
        };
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
            let n_bar = 0.5 * (d.n_comp[a] + d.n_comp[b]);
            if Dm::VISCOSITY && va_e - vb_e < 0.0 {
                let ds_e = (0..3)
                    .map(|k| (state.s_dn[k][a] - state.s_dn[k][b]) * e_ab[k])
                    .sum::<f64>();
                if ds_e < 0.0 {
                    let ds_e = if R {
                        let (ga, gb) = (d.slopes[a].along_s(&e_ab), d.slopes[b].along_s(&e_ab));
                        limiter.jump(ds_e, r, ga, gb)
                    } else {
                        ds_e
                    };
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
                let du = d.u[a] - d.u[b];
                let du = if R {
                    let (ga, gb) = (d.slopes[a].along_u(&e_ab), d.slopes[b].along_u(&e_ab));
                    limiter.jump(du, r, ga, gb)
                } else {
                    du
                };
                y += self.params.dissipation.alpha_u * v_u * du / (n_bar * theta_bar) * f_bar;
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
        if self.reconstructing() {
            self.pair_forces_with::<true>(state, out);
        } else {
            self.pair_forces_with::<false>(state, out);
        }
    }

    fn pair_forces_with<const R: bool>(&mut self, state: &State, out: &mut State) {
        if R {
            self.assert_slopes();
        }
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
                if this.is_held(a) {
                    // A held particle's S and e do not change (the gravity sources that
                    // `primitives` wrote are dropped too); nothing to sum.
                    (*s0, *s1, *s2, *e, *dn_a) = (0.0, 0.0, 0.0, 0.0, 0.0);
                    return;
                }
                let (mut ds, mut de, mut dn) = ([0.0; 3], 0.0, 0.0);
                for &b in this.neighbors.neighbors(a) {
                    let b = b as usize;
                    let t = this.pair_with::<R>(state, a, b);
                    let nu_b = this.nu[b];
                    for k in 0..3 {
                        ds[k] += nu_b * t.x * t.e_ab[k];
                    }
                    de += nu_b * t.y;
                    dn += nu_b * t.dn_a;
                }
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
    /// their own velocity).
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
            out.alpha_av[a] = if self.is_held(a) { 0.0 } else { source - decay };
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

/// Interleaves the low `bits` bits of each cell coordinate: bit j of axis k goes to bit
/// j D + k of the code.
fn morton_code<const D: usize>(cells: &[u64; D], bits: u32) -> u64 {
    let mut code = 0u64;
    for j in 0..bits {
        for (k, &c) in cells.iter().enumerate() {
            code |= ((c >> j) & 1) << (j as usize * D + k);
        }
    }
    code
}

/// Reorders `v` so that `v_new[i] = v_old[perm[i]]`, using `tmp` as scratch.
fn permute_with<T: Copy>(perm: &[u32], v: &mut Vec<T>, tmp: &mut Vec<T>) {
    tmp.clear();
    tmp.extend(perm.iter().map(|&p| v[p as usize]));
    std::mem::swap(v, tmp);
}

/// Applies a permutation returned by [`Sph::reorder_morton`] to other per-particle data:
/// afterwards `v[i]` is the old `v[perm[i]]`.
pub fn permute<T: Copy>(perm: &[u32], v: &mut Vec<T>) {
    let mut tmp = Vec::with_capacity(v.len());
    permute_with(perm, v, &mut tmp);
}

/// A reused work buffer: kept between evaluations so that the passes do not allocate; a clone
/// starts empty (its contents are scratch).
#[derive(Debug)]
struct Work<T>(Vec<T>);

impl<T> Default for Work<T> {
    fn default() -> Self {
        Self(Vec::new())
    }
}

impl<T> Clone for Work<T> {
    fn clone(&self) -> Self {
        Self::default()
    }
}

/// One particle's h-N iteration.
#[derive(Clone, Copy, Debug, Default)]
struct HSolution {
    h: f64,
    n_comp: f64,
    omega: f64,
    status: HStatus,
}

impl HSolution {
    fn need_reach(h: f64) -> Self {
        Self {
            h,
            status: HStatus::NeedReach,
            ..Self::default()
        }
    }
}

/// How one particle's h-N iteration ended.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
enum HStatus {
    #[default]
    Converged,
    /// h left the reach of the candidate lists: rebuild them (with this h).
    NeedReach,
    /// No root was bracketed.
    NoRoot,
}

/// Per-thread scratch of the h-N iteration: distances and baryon numbers of the candidates.
#[derive(Default)]
struct HScratch {
    /// All candidates within the valid reach.
    r: Vec<f64>,
    nu: Vec<f64>,
    /// Those inside the current iterate's support.
    rs: Vec<f64>,
    nus: Vec<f64>,
}

impl HScratch {
    fn reserve(&mut self, len: usize) {
        for v in [&mut self.r, &mut self.nu, &mut self.rs, &mut self.nus] {
            v.reserve(len.saturating_sub(v.len()));
        }
    }
}

thread_local! {
    // Rayon's worker threads live as long as the pool, so after the first evaluation these
    // buffers have their final capacity and the density pass allocates nothing.
    static SCRATCH: std::cell::RefCell<HScratch> = std::cell::RefCell::new(HScratch::default());
}

/// The candidate lists' bookkeeping: the positions and reaches at the last rebuild.
#[derive(Clone, Debug, Default)]
pub(crate) struct CandidateCache<const D: usize> {
    /// Wrapped positions at the rebuild.
    origin: Vec<[f64; D]>,
    /// Reach C_a of each particle's list.
    reach: Vec<f64>,
    /// Some reach was capped below half a periodic box.
    capped: bool,
    /// Number of rebuilds so far.
    rebuilds: u64,
}

impl<const D: usize> CandidateCache<D> {
    fn valid_for(&self, n: usize) -> bool {
        self.origin.len() == n && self.reach.len() == n && n > 0
    }

    fn invalidate(&mut self) {
        self.origin.clear();
    }

    /// The largest (minimum-image) displacement since the rebuild.
    fn max_displacement(&self, points: &[[f64; D]], domain: &BoxDomain<D>) -> f64 {
        points
            .par_iter()
            .zip(self.origin.par_iter())
            .map(|(x, x0)| {
                let d = domain.separation(x, x0);
                d.iter().map(|c| c * c).sum::<f64>()
            })
            .reduce(|| 0.0, f64::max)
            .sqrt()
    }
}

/// Per-particle output of the con2prim pass.
#[derive(Clone, Copy, Debug)]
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
