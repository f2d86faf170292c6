//! Recovery of the primitive variables (v^i, n, u, P) from the evolved (N, S_i, e).
//!
//! With the 3+1 split (alpha, beta^i, gamma_ij), S^2 = gamma^ij S_i S_j and
//! e_hat = (e + beta^i S_i) / alpha, eqs. (11), (26) and (32) of Rosswog (2010) give
//! (derived in `docs/equations.md`, section 3.3):
//!
//!   e_hat = h W - P sqrt(gamma) / N,   S^2 = h^2 (W^2 - 1),   n = N / (sqrt(gamma) W),
//!
//! so for a trial pressure P, A = e_hat + c P = h W with c = sqrt(gamma) / N,
//! h^2 = A^2 - S^2, W = A / h, n = 1 / (c W), u = h - 1 - P / n, and the residual is
//! f(P) = P_eos(n, u) - P, monotone decreasing in P. The root is found by Newton-Raphson with the
//! analytic derivative, safeguarded by bisection on a bracket.
//!
//! Conditioning: h^2 is formed as (A - S)(A + S) with A - S = (e_hat - S) + c P, where
//! e_hat - S is computed once from the evolved variables. At large W the evolved (e, S) hold h
//! only to about eps W^2 relative accuracy (eps = 2.2e-16), so u is intrinsically uncertain by
//! about eps W^2 (1 + u) in cold ultra-relativistic flow; the solver adds no loss beyond that.
//! A state whose cold limit (P = 0) has u below zero by no more than the round-off of forming
//! e_hat - S from the inputs, the spatial metric's conditioning included (docs/equations.md
//! 3.3), is returned as cold (P = u = 0) and flagged in [`Primitive::cold_limit`]; anything
//! further below is an error.

use crate::eos::Eos;
use grsph_metric::Split3p1;

/// Evolved variables of one particle.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Conserved {
    /// Computing-frame baryon number density N (eq. 11).
    pub n_comp: f64,
    /// Canonical momentum per baryon S_i (eq. 26).
    pub s_dn: [f64; 3],
    /// Canonical energy per baryon e (eq. 32).
    pub e: f64,
}

/// Primitive variables of one particle.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Primitive {
    /// Coordinate velocity v^i = dx^i / dt = alpha V^i - beta^i (eq. 3).
    pub v_up: [f64; 3],
    /// Eulerian velocity V^i measured by normal observers.
    pub vel_up: [f64; 3],
    /// Lorentz factor W = 1 / sqrt(1 - V^2) with respect to normal observers.
    pub lorentz: f64,
    /// Generalised Lorentz factor Theta = U^0 = W / alpha (eq. 2).
    pub theta: f64,
    /// Rest-frame baryon number density n.
    pub n: f64,
    /// Specific internal energy u.
    pub u: f64,
    /// Pressure P.
    pub p: f64,
    /// Specific enthalpy 1 + u + P / n.
    pub enthalpy: f64,
    /// True if the state was within round-off of the cold limit and returned as P = u = 0.
    pub cold_limit: bool,
    /// Newton-bisection iterations used.
    pub iterations: u32,
}

/// Solver settings.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Con2PrimParams {
    /// Relative tolerance on P (the iteration stops once a step or the bracket is below
    /// `tol * P`).
    pub tol: f64,
    /// Maximum iterations before [`Con2PrimError::NotConverged`].
    pub max_iter: u32,
}

impl Default for Con2PrimParams {
    fn default() -> Self {
        Self {
            tol: 4.0 * f64::EPSILON,
            max_iter: 200,
        }
    }
}

/// Why the primitive variables could not be recovered. Each variant carries the state.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
pub enum Con2PrimError {
    /// An input is NaN, infinite, or N <= 0.
    #[error("invalid conserved state N = {n_comp}, S = {s_dn:?}, e = {e} (must be finite, N > 0)")]
    InvalidInput {
        /// N.
        n_comp: f64,
        /// S_i.
        s_dn: [f64; 3],
        /// e.
        e: f64,
    },
    /// No pressure P >= 0 gives u >= 0: the energy is too small for the momentum.
    #[error(
        "no physical solution for N = {n_comp}, S = {s_dn:?}, e = {e}: the cold limit has u = {u_cold} < 0"
    )]
    NoPhysicalSolution {
        /// N.
        n_comp: f64,
        /// S_i.
        s_dn: [f64; 3],
        /// e.
        e: f64,
        /// u at P = 0 (or -inf if even P = 0 gives h^2 <= 0).
        u_cold: f64,
    },
    /// The entropy variable is negative or not finite, or the EOS has none
    /// ([`con2prim_entropy`]; then `entropy` is NaN).
    #[error(
        "invalid state N = {n_comp}, S = {s_dn:?}, entropy A = {entropy} (must be finite and \
         >= 0, N > 0, with an EOS that has an entropy variable)"
    )]
    InvalidEntropy {
        /// N.
        n_comp: f64,
        /// S_i.
        s_dn: [f64; 3],
        /// A.
        entropy: f64,
    },
    /// The iteration did not converge.
    #[error("con2prim did not converge for N = {n_comp}, S = {s_dn:?}, e = {e} (last P = {p})")]
    NotConverged {
        /// N.
        n_comp: f64,
        /// S_i.
        s_dn: [f64; 3],
        /// e.
        e: f64,
        /// Last pressure iterate.
        p: f64,
    },
}

/// Quantities along the one-dimensional search, at trial pressure P.
struct Trial {
    h: f64,
    w: f64,
    n: f64,
    u: f64,
}

/// Recovers the primitives from `cons` at an event with 3+1 split `split`. `p_guess` (e.g. the
/// previous step's pressure) speeds up the search but does not change the root.
pub fn con2prim<E: Eos>(
    eos: &E,
    cons: &Conserved,
    split: &Split3p1,
    p_guess: Option<f64>,
    params: &Con2PrimParams,
) -> Result<Primitive, Con2PrimError> {
    let Conserved { n_comp, s_dn, e } = *cons;
    let invalid = Con2PrimError::InvalidInput { n_comp, s_dn, e };
    if !(n_comp > 0.0 && n_comp.is_finite() && e.is_finite() && s_dn.iter().all(|v| v.is_finite()))
    {
        return Err(invalid);
    }
    let g = &split.gamma_up;
    let (mut s2, mut s2_mag) = (0.0, 0.0);
    for i in 0..3 {
        for j in 0..3 {
            let term = g[i][j] * s_dn[i] * s_dn[j];
            s2 += term;
            s2_mag += term.abs();
        }
    }
    let s = s2.sqrt();
    let beta_s: f64 = (0..3).map(|i| split.beta_up[i] * s_dn[i]).sum();
    let beta_s_mag: f64 = (0..3).map(|i| (split.beta_up[i] * s_dn[i]).abs()).sum();
    let e_hat = (e + beta_s) / split.alpha;
    let c = split.sqrt_gamma / n_comp;
    let d = e_hat - s;
    let sum = e_hat + s;
    let trial = |p: f64| -> Trial {
        let h2 = (d + c * p) * (sum + c * p);
        let h = h2.sqrt();
        let w = (e_hat + c * p) / h;
        let n = 1.0 / (c * w);
        // u = h - 1 - P / n with P / n = c P W.
        Trial {
            h,
            w,
            n,
            u: h - 1.0 - c * p * w,
        }
    };
    let resid = |t: &Trial, p: f64| eos.pressure(t.n, t.u) - p;

    // Lower end of the physical range: A > S requires P > -d / c.
    let p_min = if d > 0.0 { 0.0 } else { -d / c };
    if p_min == 0.0 {
        let t0 = trial(0.0);
        if resid(&t0, 0.0) <= 0.0 {
            // Cold limit: f(0) <= 0 means u(P = 0) <= 0. Within the round-off of forming
            // d = e_hat - S from the inputs this is a cold flow; below it, unphysical. The
            // absolute error of d is a few eps times the magnitudes summed into e_hat and S
            // (|e| + sum|beta^i S_i|)/alpha and kappa_g sum|gamma^ij S_i S_j| / S; it enters
            // h^2 = d (e_hat + S) and so u = h - 1 with the factor (e_hat + S) / (2h). At W >> 1
            // in flat space this is ~16 eps W^2. kappa_g = max|gamma_ij| max|gamma^ij| >= 1: the
            // closed-form gamma^ij is the inverse of gamma_ij only to ~eps kappa_g, and S_i was
            // formed through gamma_ij (S_i = h W gamma_ij V^j), so S^2 carries that error too
            // (kappa_g ~ 17 at 1.01 r_H in Boyer-Lindquist, a = 0.9; 1 on Minkowski).
            let big = |m: &[[f64; 3]; 3]| m.iter().flatten().fold(0.0f64, |a, v| a.max(v.abs()));
            let kappa_g = (big(&split.gamma_dn) * big(&split.gamma_up)).max(1.0);
            let delta_d = 4.0
                * f64::EPSILON
                * ((e.abs() + beta_s_mag) / split.alpha
                    + e_hat.abs()
                    + kappa_g * s2_mag / s.max(f64::MIN_POSITIVE)
                    + s);
            let uncertainty = delta_d * sum.abs() / (2.0 * t0.h.max(f64::MIN_POSITIVE));
            if t0.u >= -uncertainty {
                return Ok(finish(s_dn, split, &Trial { u: 0.0, ..t0 }, 0.0, true, 0));
            }
            return Err(Con2PrimError::NoPhysicalSolution {
                n_comp,
                s_dn,
                e,
                u_cold: t0.u,
            });
        }
    } else {
        // Just above P_min, h -> 0 and u -> -1: f must still be positive for a root to exist
        // (it is for any EOS with P(n, u) >= 0 only if the state is physical).
        let p_in = p_min * (1.0 + 1e-15) + f64::MIN_POSITIVE;
        if resid(&trial(p_in), p_in) <= 0.0 {
            return Err(Con2PrimError::NoPhysicalSolution {
                n_comp,
                s_dn,
                e,
                u_cold: f64::NEG_INFINITY,
            });
        }
    }
    // Newton-Raphson from the guess, safeguarded by a bracket [lo, hi] with f(lo) > 0 >= f(hi):
    // lo starts at P_min, and hi is unknown until a trial gives f <= 0. A step that leaves the
    // bracket bisects it, or doubles P while no upper end is known. Starting at the guess (the
    // last pressure) rather than at a bracket's midpoint takes about three trials in a smooth
    // flow instead of seven.
    let mut lo = p_min;
    let mut hi = f64::INFINITY;
    let mut p = match p_guess {
        Some(pg) if pg.is_finite() && pg > p_min => pg,
        _ => (p_min * 2.0).max(1e-30 / c).max(e_hat.abs() / c),
    };
    let (mut it, mut expand) = (0u32, 0u32);
    loop {
        let t = trial(p);
        let f = resid(&t, p);
        if !f.is_finite() {
            // An EOS that gives no finite pressure at a trial leaves no bracket to trust.
            return Err(Con2PrimError::NotConverged { n_comp, s_dn, e, p });
        }
        if f > 0.0 {
            lo = p;
        } else {
            hi = p;
        }
        // Analytic derivative: dh/dP = c W, dW/dP = c (1 - W^2) / h,
        // dn/dP = (W^2 - 1) / (W^2 h), du/dP = c^2 P (W^2 - 1) / h.
        let w2m1 = (t.w - 1.0) * (t.w + 1.0);
        let dn = w2m1 / (t.w * t.w * t.h);
        let du = c * c * p * w2m1 / t.h;
        let (pn, pu) = eos.dp(t.n, t.u);
        let df = pn * dn + pu * du - 1.0;
        // Round-off of f itself: u = h - 1 - c P W carries a few eps (h + 1 + c P W) absolute
        // and n a few eps relative, so f is known only to about `noise`; a residual below it
        // makes P a root to working precision (at u << 1, far coarser than tol P, which a
        // Newton step could then never reach but by chance).
        let noise = 4.0
            * f64::EPSILON
            * (pu.abs() * (t.h + 1.0 + c * p * t.w) + pn.abs() * t.n + (f + p).abs() + p);
        if f.abs() <= noise {
            return Ok(finish(s_dn, split, &t, p, false, it + expand + 1));
        }
        let mut next = p - f / df;
        if next > lo && next < hi && next.is_finite() {
            it += 1;
        } else if hi.is_finite() {
            next = 0.5 * (lo + hi);
            it += 1;
        } else {
            // f > 0 everywhere tried: no upper end yet (the expansion has its own cap, as
            // a far guess may need many doublings).
            next = 2.0 * p;
            expand += 1;
            if expand > 2000 || !next.is_finite() {
                return Err(Con2PrimError::NotConverged {
                    n_comp,
                    s_dn,
                    e,
                    p: next,
                });
            }
        }
        let step = (next - p).abs();
        p = next;
        // (hi - lo <= tol hi needs a finite hi: inf <= inf holds.)
        if step <= params.tol * p || (hi.is_finite() && hi - lo <= params.tol * hi) {
            let t = trial(p);
            return Ok(finish(s_dn, split, &t, p, false, it + expand));
        }
        if it >= params.max_iter {
            break;
        }
    }
    Err(Con2PrimError::NotConverged { n_comp, s_dn, e, p })
}

/// Recovers the primitives from (N, S_i) and the entropy variable A of the EOS
/// ([`Eos::entropy`]) instead of e, and returns them with the e they imply
/// (`SphParams::thermal = Thermal::Entropy`).
///
/// With u = u(n, A), h = 1 + u + P / n and n = N / (sqrt(gamma) W), the unknown is
/// z = W^2 - 1 and the residual g(z) = z h^2 - S^2. At fixed entropy dh/dn = h c_s^2 / n (the
/// first law dh = T ds + dP / n), so dg/dz = h^2 (1 - c_s^2 V^2) > 0: g is increasing, with
/// g(0) = -S^2 <= 0 and g(S^2) = S^2 (h^2 - 1) >= 0, and Newton-Raphson with the analytic
/// derivative is safeguarded by bisection on [0, S^2]. Then
/// e = alpha (h W - P sqrt(gamma) / N) - beta^i S_i. Any A >= 0 gives u >= 0: the internal energy is never the small difference of
/// e and the cold energy, which is what makes this form robust in cold, fast flow (u << v^2).
pub fn con2prim_entropy<E: Eos>(
    eos: &E,
    n_comp: f64,
    s_dn: [f64; 3],
    a: f64,
    split: &Split3p1,
    params: &Con2PrimParams,
) -> Result<(Primitive, f64), Con2PrimError> {
    let invalid = Con2PrimError::InvalidEntropy {
        n_comp,
        s_dn,
        entropy: a,
    };
    if !(n_comp > 0.0
        && n_comp.is_finite()
        && a >= 0.0
        && a.is_finite()
        && s_dn.iter().all(|v| v.is_finite()))
    {
        return Err(invalid);
    }
    let g = &split.gamma_up;
    let mut s2 = 0.0;
    for i in 0..3 {
        for j in 0..3 {
            s2 += g[i][j] * s_dn[i] * s_dn[j];
        }
    }
    let s2 = s2.max(0.0);
    let c = split.sqrt_gamma / n_comp;
    let trial = |z: f64| -> Option<(Trial, f64, f64)> {
        let w = (1.0 + z).sqrt();
        let n = 1.0 / (c * w);
        let u = eos.u_at_entropy(n, a)?;
        let p = eos.pressure(n, u);
        let h = 1.0 + u + p / n;
        Some((Trial { h, w, n, u }, p, eos.sound_speed2(n, u)))
    };
    let no_entropy = || Con2PrimError::InvalidEntropy {
        n_comp,
        s_dn,
        entropy: f64::NAN,
    };
    let (mut lo, mut hi) = (0.0f64, s2);
    let (t0, _, _) = trial(0.0).ok_or_else(no_entropy)?;
    // h is largest at z = 0, so S^2 / h(0)^2 is a lower bound of the root.
    let mut z = s2 / (t0.h * t0.h);
    lo = lo.max(z.min(hi));
    let mut it = 0;
    let (t, p) = loop {
        let (t, p, cs2) = trial(z).ok_or_else(no_entropy)?;
        let f = z * t.h * t.h - s2;
        if s2 == 0.0 || f == 0.0 {
            break (t, p);
        }
        if f > 0.0 {
            hi = hi.min(z);
        } else {
            lo = lo.max(z);
        }
        let v2 = z / (1.0 + z);
        let df = t.h * t.h * (1.0 - cs2 * v2);
        let mut next = z - f / df;
        if !(next >= lo && next <= hi && next.is_finite()) {
            next = 0.5 * (lo + hi);
        }
        it += 1;
        let step = (next - z).abs();
        z = next;
        // g is known only to a few eps of S^2, so z only to a few eps / (1 - c_s^2 V^2)
        // relative (up to ~10 eps in hot ultra-relativistic flow): Newton then alternates
        // between the two sides of the root; a bracket that narrow is converged.
        if step <= params.tol * z || hi - lo <= params.tol.max(32.0 * f64::EPSILON) * hi {
            let (t, p, _) = trial(z).ok_or_else(no_entropy)?;
            break (t, p);
        }
        if it >= params.max_iter {
            return Err(Con2PrimError::NotConverged {
                n_comp,
                s_dn,
                e: f64::NAN,
                p,
            });
        }
    };
    let beta_s: f64 = (0..3).map(|i| split.beta_up[i] * s_dn[i]).sum();
    let e = split.alpha * (t.h * t.w - c * p) - beta_s;
    Ok((finish(s_dn, split, &t, p, false, it), e))
}

/// Velocities from the converged state: V_i = S_i / (h W), V^i = gamma^ij V_j,
/// v^i = alpha V^i - beta^i, Theta = W / alpha.
fn finish(
    s_dn: [f64; 3],
    split: &Split3p1,
    t: &Trial,
    p: f64,
    cold_limit: bool,
    iterations: u32,
) -> Primitive {
    let hw = t.h * t.w;
    let mut vel_up = [0.0; 3];
    let mut v_up = [0.0; 3];
    for i in 0..3 {
        let mut vi = 0.0;
        for j in 0..3 {
            vi += split.gamma_up[i][j] * s_dn[j];
        }
        vel_up[i] = vi / hw;
        v_up[i] = split.alpha * vel_up[i] - split.beta_up[i];
    }
    Primitive {
        v_up,
        vel_up,
        lorentz: t.w,
        theta: t.w / split.alpha,
        n: t.n,
        u: t.u,
        p,
        enthalpy: t.h,
        cold_limit,
        iterations,
    }
}

/// The evolved variables of a primitive state (the inverse map, eqs. 11, 26, 32): given the
/// Eulerian velocity V^i (gamma_ij V^i V^j < 1), n and u,
/// N = sqrt(gamma) W n, S_i = h W gamma_ij V^j, e = v^i S_i + alpha (1 + u) / W.
pub fn prim2con<E: Eos>(eos: &E, split: &Split3p1, vel_up: [f64; 3], n: f64, u: f64) -> Conserved {
    let g = &split.gamma_dn;
    let mut vel_dn = [0.0; 3];
    let mut v2 = 0.0;
    for i in 0..3 {
        for j in 0..3 {
            vel_dn[i] += g[i][j] * vel_up[j];
        }
        v2 += vel_dn[i] * vel_up[i];
    }
    let w = 1.0 / (1.0 - v2).sqrt();
    prim2con_w(eos, split, vel_up, w, n, u)
}

/// As [`prim2con`] with the Lorentz factor W given (accurate at W >> 1, where 1 - V^2 loses
/// digits): V^i must have gamma_ij V^i V^j = 1 - 1 / W^2.
pub fn prim2con_w<E: Eos>(
    eos: &E,
    split: &Split3p1,
    vel_up: [f64; 3],
    w: f64,
    n: f64,
    u: f64,
) -> Conserved {
    let p = eos.pressure(n, u);
    let h = 1.0 + u + p / n;
    let g = &split.gamma_dn;
    let mut s_dn = [0.0; 3];
    let mut vs = 0.0;
    for i in 0..3 {
        for j in 0..3 {
            s_dn[i] += h * w * g[i][j] * vel_up[j];
        }
    }
    for i in 0..3 {
        vs += (split.alpha * vel_up[i] - split.beta_up[i]) * s_dn[i];
    }
    Conserved {
        n_comp: split.sqrt_gamma * w * n,
        s_dn,
        e: vs + split.alpha * (1.0 + u) / w,
    }
}
