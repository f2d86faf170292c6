//! Property: on Minkowski the general right-hand side equals an independent, direct O(N^2)
//! implementation of the special-relativistic equations (40) and (41) of Rosswog (2010), for
//! random particle sets in D = 1 and D = 3 with Lorentz factors up to 10.

use crate::common;

use common::{build, random_cloud};
use grsph::kernel::{CubicSpline, Kernel, WendlandC2};
use grsph::metric::Minkowski;
use grsph::sph::{Ideal, IdealGas, SphParams, State};
use proptest::prelude::*;

/// Independent SR con2prim by plain bisection on P (alpha = 1, beta = 0, gamma = identity):
/// h gamma = e + P / N, h^2 = (e + P/N)^2 - S^2, n = N / gamma, u = h - 1 - P / n.
fn sr_con2prim(gamma_ad: f64, n_comp: f64, s: [f64; 3], e: f64) -> (f64, [f64; 3]) {
    let s2 = s[0] * s[0] + s[1] * s[1] + s[2] * s[2];
    let resid = |p: f64| {
        let a = e + p / n_comp;
        let h = (a * a - s2).sqrt();
        let g = a / h;
        let n = n_comp / g;
        (gamma_ad - 1.0) * n * (h - 1.0 - p / n) - p
    };
    let (mut lo, mut hi) = (0.0, 1.0);
    while resid(hi) > 0.0 {
        lo = hi;
        hi *= 2.0;
    }
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if resid(mid) > 0.0 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    let p = 0.5 * (lo + hi);
    // v = S / (h gamma) with h gamma = e + P / N.
    let a = e + p / n_comp;
    (p, [s[0] / a, s[1] / a, s[2] / a])
}

/// Direct eqs. (40), (41), with N and Omega summed over all particles with the code's h
/// (eq. 14 and eq. 18 with dh/dN = -h / (D N)).
fn direct<K: Kernel, const D: usize>(
    kernel: K,
    nu: &[f64],
    h: &[f64],
    st: &State,
    gamma_ad: f64,
) -> (Vec<[f64; 3]>, Vec<f64>, Vec<f64>) {
    let n = nu.len();
    let dist = |a: usize, b: usize| -> ([f64; 3], f64) {
        let mut d = [0.0; 3];
        for k in 0..D {
            d[k] = st.x[k][a] - st.x[k][b];
        }
        let r = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
        (d, r)
    };
    let mut nc = vec![0.0; n];
    let mut om = vec![0.0; n];
    for a in 0..n {
        let (mut s, mut sh) = (0.0, 0.0);
        for b in 0..n {
            let k = kernel.eval::<D>(dist(a, b).1, h[a]);
            s += nu[b] * k.w;
            sh += nu[b] * k.dw_dh;
        }
        nc[a] = s;
        om[a] = 1.0 + h[a] / (D as f64 * s) * sh;
    }
    let prims: Vec<(f64, [f64; 3])> = (0..n)
        .map(|a| {
            sr_con2prim(
                gamma_ad,
                nc[a],
                [st.s_dn[0][a], st.s_dn[1][a], st.s_dn[2][a]],
                st.e[a],
            )
        })
        .collect();
    let mut ds = vec![[0.0; 3]; n];
    let mut de = vec![0.0; n];
    for a in 0..n {
        for b in 0..n {
            let (d, r) = dist(a, b);
            if b == a || r == 0.0 {
                continue;
            }
            let ga = kernel.eval::<D>(r, h[a]).dw_dr / r;
            let gb = kernel.eval::<D>(r, h[b]).dw_dr / r;
            let ca = prims[a].0 / (om[a] * nc[a] * nc[a]);
            let cb = prims[b].0 / (om[b] * nc[b] * nc[b]);
            let (va, vb) = (prims[a].1, prims[b].1);
            for k in 0..3 {
                ds[a][k] -= nu[b] * (ca * ga + cb * gb) * d[k];
                de[a] -= nu[b] * (ca * ga * vb[k] + cb * gb * va[k]) * d[k];
            }
        }
    }
    (ds, de, nc)
}

fn check<K: Kernel + Copy, const D: usize>(kernel: K, seed: u64, n: usize, eta: f64) {
    let (pos, nu, prim) = random_cloud::<D>(seed, n, [0.0; 3], 1.0, 10.0);
    let eos = IdealGas { gamma: 5.0 / 3.0 };
    let params = SphParams {
        eta,
        ..SphParams::default()
    };
    let h0 = 2.0 / (n as f64).powf(1.0 / D as f64);
    let (mut sys, st) =
        build::<_, _, _, Ideal, D>(Minkowski, kernel, eos, params, &pos, nu.clone(), &prim, h0);
    let mut out = State::zeros(n);
    sys.rhs(0.0, &st, &mut out).unwrap();
    let (ds, de, nc) = direct::<K, D>(kernel, &nu, &sys.derived.h, &st, eos.gamma);
    // Magnitude scale: the largest single rate. The two computations sum the same terms in a
    // different order and each con2prim is converged to ~eps, so agreement is at the 1e-12
    // level relative to that scale (round-off of a sum of ~100 terms, times the
    // condition number of con2prim at W = 10).
    let scale_s = ds.iter().flatten().fold(0.0f64, |m, v| m.max(v.abs()));
    let scale_e = de.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    for a in 0..n {
        assert!(
            (sys.derived.n_comp[a] - nc[a]).abs() <= 1e-13 * nc[a],
            "N at {a}"
        );
        // h and N satisfy eq. (15), h = eta (nu / N)^(1/D), to the iteration's tolerance.
        let h_expect = eta * (sys.nu[a] / nc[a]).powf(1.0 / D as f64);
        assert!(
            (sys.derived.h[a] - h_expect).abs() <= 1e-10 * h_expect,
            "h at {a}"
        );
        for k in 0..3 {
            assert!(
                (out.s_dn[k][a] - ds[a][k]).abs() <= 1e-12 * scale_s,
                "dS_{k}/dt at {a}: general {} vs eq. (40) {}",
                out.s_dn[k][a],
                ds[a][k]
            );
        }
        assert!(
            (out.e[a] - de[a]).abs() <= 1e-12 * scale_e,
            "de/dt at {a}: general {} vs eq. (41) {}",
            out.e[a],
            de[a]
        );
    }
}

proptest! {
    // 128 random states and clouds per dimension: under a second in the test profile.
    #![proptest_config(ProptestConfig::with_cases(128))]

    #[test]
    fn general_rhs_equals_sr_equations_1d(seed in any::<u64>(), n in 20usize..80) {
        check::<_, 1>(CubicSpline, seed, n, 1.2);
        check::<_, 1>(WendlandC2, seed, n, 1.5);
    }

    #[test]
    fn general_rhs_equals_sr_equations_3d(seed in any::<u64>(), n in 60usize..160) {
        check::<_, 3>(CubicSpline, seed, n, 1.2);
    }
}
