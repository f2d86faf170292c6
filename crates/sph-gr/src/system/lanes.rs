//! The pair loop in explicit lanes (issue 14). Per particle a:
//!
//! 1. **Pack**: once per pass, every particle's side of a pair as its neighbours read it (h, P~,
//!    nu, velocity, and what the compiled dissipation reads) is written into one contiguous
//!    record, so that a neighbour is gathered from a few cache lines instead of one line in each
//!    of some thirty arrays; positions and h are also kept apart, 32 bytes a particle, for step
//!    2. The record holds only the fields a neighbour's side reads ([`Sph::PACKED`]: 19 doubles
//!    on a flat metric with the full dissipation, 31 on a curved one); particle a's own side,
//!    with its Omega and, on a flat metric, the constant metric, is made afresh for each a.
//! 2. **Compact**: the candidates that interact (0 < r < R max(h_a, h_b), the scalar loop's
//!    test) are collected in list order into blocks of [`LANES`], without a branch on the test:
//!    the k-th interacting neighbour always goes to lane k mod LANES. The sum is therefore the
//!    same whatever superset the candidate lists hold (whenever they were rebuilt, and after a
//!    restart), and no lane is spent on the 30-40% of candidates beyond both supports.
//! 3. **Block**: the block's records are gathered into lane arrays, and one loop over the lanes
//!    computes the pair terms of [`Sph::pair_with`] with the viscosity's approach test and the
//!    last block's padding as masks, not branches, which the compiler turns into vector
//!    instructions. `pulp` picks the widest instruction set of the machine at run time
//!    (AVX-512, AVX2, or the portable baseline) and compiles the same code for each.
//!
//! The arithmetic is the scalar pair's except for three rearrangements that save divisions:
//! 1 / r, 1 / N_bar and 1 / Omega_a are taken once and multiplied, and the signal speed
//! max |lambda_+-| = |A (1 - c^2) V_e - beta_e| + A c sqrt(k1 gamma^ee - k2 V_e^2) (see
//! [`Signal`]) uses per-particle factors. No fused multiply-add is written and the compiler
//! does not contract without being told, so every instruction set does the same IEEE
//! operations in the same order: the result is bitwise the same on each, and for any number of
//! threads; it equals the scalar loop's to round-off (each sum is reordered into eight partial
//! sums). Tests: `crates/sph-gr/tests/lanes.rs`.
//!
//! The reconstructed dissipation keeps the scalar loop.

use super::*;

/// Neighbours per block: eight f64 fill one AVX-512 register (two AVX2 registers).
pub const LANES: usize = 8;

type Lanes = [f64; LANES];

/// Which implementation of the one-sided pair loop [`Sph::pair_forces_using`] runs.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum PairLoop {
    /// The lanes on the widest instruction set of this machine (the default of
    /// [`Sph::pair_forces`] without reconstruction).
    #[default]
    Lanes,
    /// The lanes compiled for the baseline instruction set only (for comparisons).
    LanesPortable,
    /// One pair at a time (`Sph::pair_with`; what the reconstruction uses).
    Scalar,
}

// The packed record of a particle (step 1 of the module doc).
const X: usize = 0; // position, 3
const H: usize = 3;
const INV_H: usize = 4;
const P_TILDE: usize = 5;
const NU: usize = 6;
const V: usize = 7; // coordinate velocity, 3
const N_COMP: usize = 10;
const S: usize = 11; // S_i, 3
const ALPHA: usize = 14;
const SIG_AK3: usize = 15; // the signal speed's per-particle factors, see `Signal`
const SIG_ACS: usize = 16;
const SIG_K1: usize = 17;
const SIG_K2: usize = 18;
const RHO: usize = 19; // n (1 + u + P / n)
const P: usize = 20;
const THETA: usize = 21;
const U: usize = 22;
// Last, so that a flat metric gathers none of them: on Minkowski in Cartesian coordinates the
// Eulerian velocity is the coordinate velocity, and every particle has particle a's gamma^ij and
// shift.
const VEL: usize = 23; // Eulerian velocity, 3
const GAMMA: usize = 26; // gamma^ij, 6
const BETA: usize = 32; // shift, 3
const OMEGA: usize = 35;
/// Doubles in particle a's own record (the fields from `INV_H` on, up to the compiled
/// dissipation's last, are also a neighbour's packed record).
const RECORD: usize = 36;

/// The characteristic speeds of [`char_speeds`] (Banyuls et al. 1997; Font 2008, eq. 42;
/// docs/equations.md section 3.6) along a unit vector e, rearranged so that all
/// that depends on the particle alone is computed once per particle: with
/// A = alpha / (1 - V^2 c^2), k1 = (1 - V^2)(1 - V^2 c^2), k2 = (1 - V^2)(1 - c^2),
/// lambda_+- = A ((1 - c^2) V_e +- c sqrt(k1 gamma^ee - k2 V_e^2)) - beta_e, and since the
/// root is not negative, max |lambda_+-| = |A (1 - c^2) V_e - beta_e| + A c sqrt(...).
#[derive(Clone, Copy)]
struct Signal {
    ak3: f64,
    acs: f64,
    k1: f64,
    k2: f64,
}

/// Per-lane partial sums of dS_i, de and dN/dt.
#[derive(Default)]
struct Acc {
    s: [Lanes; 3],
    e: Lanes,
    n: Lanes,
}

impl Signal {
    #[inline(always)]
    fn of(d: &Derived, a: usize, lapse: f64) -> Self {
        let omv2 = 1.0 / (d.lorentz[a] * d.lorentz[a]);
        let c2 = d.cs[a] * d.cs[a];
        let den = 1.0 - (1.0 - omv2) * c2;
        let big_a = lapse / den;
        Self {
            ak3: big_a * (1.0 - c2),
            acs: big_a * d.cs[a],
            k1: omv2 * den,
            k2: omv2 * (1.0 - c2),
        }
    }

    /// max |lambda_+-| along e, given gamma^ee, V.e and beta.e.
    #[inline(always)]
    /// (With b_e + v.e, v the coordinate velocity, in place of b_e: max |lambda_+- - v.e|, the
    /// speed relative to the particle, `DissipationParams::relative_signal`.)
    fn speed(ak3: f64, acs: f64, k1: f64, k2: f64, g_ee: f64, v_e: f64, b_e: f64) -> f64 {
        (ak3 * v_e - b_e).abs() + acs * (k1 * g_ee - k2 * v_e * v_e).max(0.0).sqrt()
    }
}

impl<M: Metric, K: Kernel, E: Eos, Dm: DissipationModel, const D: usize> Sph<M, K, E, Dm, D> {
    /// The end of the record fields a neighbour's side of a pair reads: the metric's only on a
    /// curved metric with viscosity (a flat metric's are every particle's own), the
    /// conductivity's only where it is compiled.
    const FIELDS: usize = if !M::IS_FLAT && Dm::VISCOSITY {
        BETA + 3
    } else if Dm::CONDUCTIVITY {
        U + 1
    } else if Dm::VISCOSITY {
        SIG_K2 + 1
    } else {
        N_COMP + 1
    };

    /// Doubles per packed neighbour record: the fields `INV_H..FIELDS` (the position is read
    /// from the separate positions and h, and Omega from particle a's side only).
    pub(super) const PACKED: usize = Self::FIELDS - INV_H;

    /// Particle `a`'s full record (only the fields the compiled dissipation reads are set).
    #[inline(always)]
    fn pack_one(&self, state: &State, a: usize, rec: &mut [f64; RECORD]) {
        let d = &self.derived;
        rec[X..X + D].copy_from_slice(&self.points[a]);
        rec[INV_H] = d.inv_h[a];
        rec[H] = d.h[a];
        rec[P_TILDE] = d.p_tilde[a];
        rec[NU] = self.nu[a];
        for k in 0..3 {
            rec[V + k] = d.v_up[k][a];
        }
        rec[N_COMP] = d.n_comp[a];
        rec[OMEGA] = d.omega[a];
        if Dm::VISCOSITY {
            let m = self.metric_at(a);
            debug_assert!(
                !M::IS_FLAT || trivial_split(&m, [d.v_up[0][a], d.v_up[1][a], d.v_up[2][a]]),
                "a flat metric with lapse {} and shift {:?}: the pair loop's flat shortcut needs \
                 lapse 1 and zero shift",
                m.lapse,
                m.shift
            );
            for k in 0..3 {
                rec[S + k] = state.s_dn[k][a];
                rec[VEL + k] = m.vel_up[k];
                rec[BETA + k] = m.shift[k];
            }
            rec[ALPHA] = state.alpha_av[a];
            let sig = Signal::of(d, a, m.lapse);
            (rec[SIG_AK3], rec[SIG_ACS], rec[SIG_K1], rec[SIG_K2]) =
                (sig.ak3, sig.acs, sig.k1, sig.k2);
            rec[GAMMA..GAMMA + 6].copy_from_slice(&m.gamma_up.0);
        }
        if Dm::CONDUCTIVITY {
            rec[RHO] = d.n[a] * d.enthalpy[a];
            rec[P] = d.p[a];
            rec[THETA] = d.theta[a];
            rec[U] = d.u[a];
        }
    }

    /// The sums of particle `a` over its candidate list, in lanes: dS_a (the pair terms only),
    /// de_a and dN_a/dt, the sums of the scalar loop up to rounding.
    #[inline(always)]
    fn pair_sums_lanes(
        &self,
        state: &State,
        pack: &[f64],
        xh: &[[f64; 4]],
        a: usize,
    ) -> ([f64; 3], f64, f64) {
        // Minimum image along periodic axes; an open axis never shifts (infinite length).
        let mut len = [f64::INFINITY; 3];
        for k in 0..D {
            if self.domain.periodic[k] {
                len[k] = self.domain.length(k);
            }
        }
        let half = [0.5 * len[0], 0.5 * len[1], 0.5 * len[2]];
        // Made here (the packed records hold the neighbours' sides only); nothing written in
        // the loops below can alias it. The fields the compiled dissipation does not read stay
        // zero.
        let mut ra = [0.0; RECORD];
        self.pack_one(state, a, &mut ra);
        let mut acc = Acc::default();
        // The block's neighbour records, transposed (field, lane); fields the compiled
        // dissipation does not read stay zero.
        let mut rb = [[0.0; LANES]; RECORD];
        // The interacting neighbours (r < R max(h_a, h_b)) are collected, in list order, into
        // blocks of LANES: the k-th of them always goes to lane k mod LANES, so the sums do not
        // depend on which superset the candidate lists hold (nor on when they were rebuilt),
        // and no lane is spent on a candidate beyond both supports.
        let mut idx = [a; LANES];
        let mut sep = [[0.0; LANES]; 3];
        let mut count = 0;
        for b in self.neighbors.neighbors(a) {
            let b = b as usize;
            let rec = &xh[b];
            let mut rv = [0.0; 3];
            for k in 0..D {
                let dk = ra[X + k] - rec[k];
                rv[k] = if dk > half[k] {
                    dk - len[k]
                } else if dk < -half[k] {
                    dk + len[k]
                } else {
                    dk
                };
            }
            let r2 = rv[0] * rv[0] + rv[1] * rv[1] + rv[2] * rv[2];
            let reach = K::SUPPORT * ra[H].max(rec[3]);
            let inside = (r2 > 0.0) & (r2 < reach * reach);
            // Written always, kept only if inside (no branch on the test).
            let slot = count % LANES;
            idx[slot] = b;
            for k in 0..3 {
                sep[k][slot] = rv[k];
            }
            count += usize::from(inside);
            if inside && count == LANES {
                self.pair_block(pack, &ra, &idx, &sep, &mut rb, &mut acc);
                count = 0;
            }
        }
        if count > 0 {
            // Padding lanes: particle a itself at zero separation, masked out.
            for l in count..LANES {
                idx[l] = a;
                for k in 0..3 {
                    sep[k][l] = 0.0;
                }
            }
            self.pair_block(pack, &ra, &idx, &sep, &mut rb, &mut acc);
        }
        let sum = |v: &Lanes| v.iter().fold(0.0, |s, &x| s + x);
        (
            [sum(&acc.s[0]), sum(&acc.s[1]), sum(&acc.s[2])],
            sum(&acc.e),
            sum(&acc.n),
        )
    }

    /// One block of LANES neighbours of the particle with record `ra`: indices `idx` and
    /// separations `sep` (x_a - x_b, minimum image; zero in padding lanes, which add nothing).
    #[inline(always)]
    fn pair_block(
        &self,
        pack: &[f64],
        ra: &[f64; RECORD],
        idx: &[usize; LANES],
        sep: &[Lanes; 3],
        rb: &mut [Lanes; RECORD],
        acc: &mut Acc,
    ) {
        let inv_omega_a = 1.0 / ra[OMEGA];
        let alpha_u = self.params.dissipation.alpha_u;
        // 1 with the relative signal speed (the coordinate velocity along e added to beta.e),
        // 0 without: the default path's values are unchanged bit for bit.
        let rel = if self.params.dissipation.relative_signal {
            1.0
        } else {
            0.0
        };
        // gamma^ij and beta^i of particle a, also the neighbours' on a flat metric (constant
        // components).
        let gamma_a: [f64; 6] = core::array::from_fn(|k| ra[GAMMA + k]);
        let beta_a = [ra[BETA], ra[BETA + 1], ra[BETA + 2]];
        {
            for l in 0..LANES {
                let rec = &pack[idx[l] * Self::PACKED..][..Self::PACKED];
                for f in INV_H..Self::FIELDS {
                    rb[f][l] = rec[f - INV_H];
                }
            }
            let mut x_out: Lanes = [0.0; LANES];
            let mut y_out: Lanes = [0.0; LANES];
            let mut dn_out: Lanes = [0.0; LANES];
            let mut e_out = [[0.0; LANES]; 3];
            for l in 0..LANES {
                let rv = [sep[0][l], sep[1][l], sep[2][l]];
                let r2 = rv[0] * rv[0] + rv[1] * rv[1] + rv[2] * rv[2];
                // Only padding lanes have r = 0.
                let inside = r2 > 0.0;
                let rr = if inside { r2 } else { 1.0 }.sqrt();
                let inv_r = 1.0 / rr;
                let e = [rv[0] * inv_r, rv[1] * inv_r, rv[2] * inv_r];
                let fa = self.kernel.dw_dr_inv::<D>(rr, ra[INV_H]);
                let fb = self.kernel.dw_dr_inv::<D>(rr, rb[INV_H][l]);
                let dot = |v: &[f64; 3]| v[0] * e[0] + v[1] * e[1] + v[2] * e[2];
                let va_e = dot(&[ra[V], ra[V + 1], ra[V + 2]]);
                let vb_e = dot(&[rb[V][l], rb[V + 1][l], rb[V + 2][l]]);
                let (pa, pb) = (ra[P_TILDE], rb[P_TILDE][l]);
                let mut x = -(pa * fa + pb * fb);
                let mut y = -(pa * fa * vb_e + pb * fb * va_e);
                if Dm::VISCOSITY || Dm::CONDUCTIVITY {
                    let f_bar = 0.5 * (fa + fb);
                    let inv_n_bar = 2.0 / (ra[N_COMP] + rb[N_COMP][l]);
                    if Dm::VISCOSITY {
                        let ds_e = dot(&[
                            ra[S] - rb[S][l],
                            ra[S + 1] - rb[S + 1][l],
                            ra[S + 2] - rb[S + 2][l],
                        ]);
                        let approaching = (va_e - vb_e < 0.0) & (ds_e < 0.0);
                        let g_ee_a = Sym3(gamma_a).quad(&e);
                        let b_e_a = dot(&beta_a);
                        let (g_ee_b, b_e_b) = if M::IS_FLAT {
                            (g_ee_a, b_e_a)
                        } else {
                            let g: [f64; 6] = core::array::from_fn(|k| rb[GAMMA + k][l]);
                            (
                                Sym3(g).quad(&e),
                                dot(&[rb[BETA][l], rb[BETA + 1][l], rb[BETA + 2][l]]),
                            )
                        };
                        let sig_a = Signal::speed(
                            ra[SIG_AK3],
                            ra[SIG_ACS],
                            ra[SIG_K1],
                            ra[SIG_K2],
                            g_ee_a,
                            if M::IS_FLAT {
                                va_e
                            } else {
                                dot(&[ra[VEL], ra[VEL + 1], ra[VEL + 2]])
                            },
                            b_e_a + rel * va_e,
                        );
                        let sig_b = Signal::speed(
                            rb[SIG_AK3][l],
                            rb[SIG_ACS][l],
                            rb[SIG_K1][l],
                            rb[SIG_K2][l],
                            g_ee_b,
                            if M::IS_FLAT {
                                vb_e
                            } else {
                                dot(&[rb[VEL][l], rb[VEL + 1][l], rb[VEL + 2][l]])
                            },
                            b_e_b + rel * vb_e,
                        );
                        let alpha = 0.5 * (ra[ALPHA] + rb[ALPHA][l]);
                        let pi = alpha * sig_a.max(sig_b) * ds_e * inv_n_bar;
                        let dx = pi * f_bar;
                        let dy = pi * f_bar * 0.5 * (va_e + vb_e);
                        x = if approaching { x + dx } else { x };
                        y = if approaching { y + dy } else { y };
                    }
                    if Dm::CONDUCTIVITY {
                        let rho_bar = 0.5 * (ra[RHO] + rb[RHO][l]);
                        let v_u = ((ra[P] - rb[P][l]).abs() / rho_bar).sqrt();
                        let theta_bar = 0.5 * (ra[THETA] + rb[THETA][l]);
                        let du = ra[U] - rb[U][l];
                        y += alpha_u * v_u * du * inv_n_bar / theta_bar * f_bar;
                    }
                }
                let dn = (va_e - vb_e) * fa * inv_omega_a;
                x_out[l] = if inside { x } else { 0.0 };
                y_out[l] = if inside { y } else { 0.0 };
                dn_out[l] = if inside { dn } else { 0.0 };
                for k in 0..3 {
                    e_out[k][l] = e[k];
                }
            }
            for l in 0..LANES {
                let nu_b = rb[NU][l];
                for k in 0..3 {
                    acc.s[k][l] += nu_b * x_out[l] * e_out[k][l];
                }
                acc.e[l] += nu_b * y_out[l];
                acc.n[l] += nu_b * dn_out[l];
            }
        }
    }

    /// The one-sided pair loop in lanes (no reconstruction): as
    /// the scalar one-sided loop (`pair_forces_with::<false>`), block by block.
    pub(super) fn pair_forces_lanes(&mut self, state: &State, out: &mut State, portable: bool) {
        let arch = if portable {
            pulp::Arch::Scalar
        } else {
            pulp::Arch::new()
        };
        let n = self.len();
        let mut pack = std::mem::take(&mut self.pack.0);
        pack.resize(n * Self::PACKED, 0.0);
        pack.par_chunks_mut(Self::PACKED)
            .enumerate()
            .for_each(|(a, packed)| {
                if self.is_touched(a) {
                    let mut rec = [0.0; RECORD];
                    self.pack_one(state, a, &mut rec);
                    packed.copy_from_slice(&rec[INV_H..Self::FIELDS]);
                }
            });
        // Positions and h alone, 32 bytes a particle, for the support test of every candidate:
        // of every particle, also those the evaluation does not read (with individual time
        // steps a list can hold particles outside every active support, whose tests must see
        // where they are now).
        let mut xh = std::mem::take(&mut self.pack_xh.0);
        xh.clear();
        xh.extend(self.points.iter().zip(&self.derived.h).map(|(p, &h)| {
            let mut r = [0.0; 4];
            r[..D].copy_from_slice(p);
            r[3] = h;
            r
        }));
        let (pack_ref, xh_ref) = (&pack[..], &xh[..]);
        self.one_sided(out, |this, a| {
            arch.dispatch(Block {
                sys: this,
                state,
                pack: pack_ref,
                xh: xh_ref,
                a,
            })
        });
        self.pack.0 = pack;
        self.pack_xh.0 = xh;
    }

    /// The one-sided pair loop by the chosen implementation (the reconstruction always runs
    /// the scalar one): for comparing them; [`Sph::pair_forces`] picks [`PairLoop::Lanes`]
    /// where it can.
    pub fn pair_forces_using(&mut self, kind: PairLoop, state: &State, out: &mut State) {
        match (self.reconstructing(), kind) {
            (r, _) if self.matrix_forces() => {
                if r {
                    self.pair_forces_matrix::<true>(state, out);
                } else {
                    self.pair_forces_matrix::<false>(state, out);
                }
            }
            (true, _) => self.pair_forces_with::<true>(state, out),
            (false, PairLoop::Scalar) => self.pair_forces_with::<false>(state, out),
            (false, PairLoop::Lanes) => self.pair_forces_lanes(state, out, false),
            (false, PairLoop::LanesPortable) => self.pair_forces_lanes(state, out, true),
        }
    }
}

/// One particle's sums as a `pulp` operation: `with_simd` is compiled once per instruction set,
/// with everything it calls inlined into it (a closure would be called, not inlined, and run
/// without the wide instructions).
struct Block<'a, M, K, E, Dm, const D: usize> {
    sys: &'a Sph<M, K, E, Dm, D>,
    state: &'a State,
    pack: &'a [f64],
    xh: &'a [[f64; 4]],
    a: usize,
}

impl<M: Metric, K: Kernel, E: Eos, Dm: DissipationModel, const D: usize> pulp::WithSimd
    for Block<'_, M, K, E, Dm, D>
{
    type Output = ([f64; 3], f64, f64);

    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _simd: S) -> Self::Output {
        self.sys
            .pair_sums_lanes(self.state, self.pack, self.xh, self.a)
    }
}

/// Lapse 1, zero shift and V = v at a particle: the flat-metric shortcut of `pair_block` (V = v,
/// every particle with a's gamma^ij and shift) holds for Minkowski in Cartesian coordinates, the
/// one flat metric. Exact comparisons: the components are constants.
#[allow(clippy::float_cmp)]
fn trivial_split(m: &super::AtParticle, v_up: [f64; 3]) -> bool {
    m.lapse == 1.0 && (0..3).all(|k| m.shift[k] == 0.0 && m.vel_up[k] == v_up[k])
}
