//! Properties: the right-hand side respects the symmetries of the discrete Lagrangian, and its
//! implementation does not depend on how the work is split:
//! - relabelling the particles permutes the rates;
//! - translating (Minkowski) and rotating (Minkowski; Kerr about the spin axis) the particle
//!   set translates / rotates the rates;
//! - the symmetric pair loop (each pair once, applied to both) equals the one-sided loop;
//! - the rates are bitwise identical on 1 and 2 threads.
//!
//! Tolerance: the h-N iteration is converged to h_tol = 1e-14 (Newton, quadratically, so in
//! practice to round-off) and the sums reorder under the transformations; agreement to 1e-11 of
//! the largest rate allows for the ~1e-13 relative round-off of h propagated through kernel
//! derivatives, and con2prim's conditioning at W = 10 (W^2 eps ~ 2e-14).

use crate::common;

use common::{build, random_cloud};
use grsph::kernel::{CubicSpline, QuinticSpline};
use grsph::metric::{KerrSchild, Metric, Minkowski};
use grsph::sph::{DissipationModel, FullDissipation, Ideal, IdealGas, Sph, SphParams, State};
use proptest::prelude::*;

const TOL: f64 = 1e-11;

fn params() -> SphParams {
    SphParams {
        h_tol: 1e-14,
        ..SphParams::default()
    }
}

type Sys<M, Dm, const D: usize> = Sph<M, CubicSpline, IdealGas, Dm, D>;

fn rates<M: Metric, Dm: DissipationModel, const D: usize>(
    metric: M,
    pos: &[[f64; 3]],
    nu: &[f64],
    prim: &[common::Prim],
) -> (Sys<M, Dm, D>, State, State) {
    let n = pos.len();
    let (mut sys, st) = build::<_, _, _, Dm, D>(
        metric,
        CubicSpline,
        IdealGas { gamma: 5.0 / 3.0 },
        params(),
        pos,
        nu.to_vec(),
        prim,
        0.3,
    );
    let mut out = State::zeros(n);
    sys.rhs(0.0, &st, &mut out).unwrap();
    (sys, st, out)
}

fn scale(out: &State) -> (f64, f64) {
    let s = out
        .s_dn
        .iter()
        .flatten()
        .fold(0.0f64, |m, v| m.max(v.abs()));
    let e = out.e.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    (s, e)
}

fn close(a: f64, b: f64, scale: f64, what: &str) {
    assert!(
        (a - b).abs() <= TOL * scale,
        "{what}: {a} vs {b} (scale {scale:e})"
    );
}

/// Rotation by angle `phi` about z applied to a vector (and, in Cartesian-type coordinates with
/// an axisymmetric metric, to the covector S_i, whose components rotate the same way).
fn rot(v: [f64; 3], phi: f64) -> [f64; 3] {
    let (c, s) = (phi.cos(), phi.sin());
    [c * v[0] - s * v[1], s * v[0] + c * v[1], v[2]]
}

/// A rotation about an arbitrary axis for the Minkowski test (Rodrigues).
fn rot_axis(v: [f64; 3], axis: [f64; 3], phi: f64) -> [f64; 3] {
    let (c, s) = (phi.cos(), phi.sin());
    let k = axis;
    let kv = k[0] * v[0] + k[1] * v[1] + k[2] * v[2];
    let cross = [
        k[1] * v[2] - k[2] * v[1],
        k[2] * v[0] - k[0] * v[2],
        k[0] * v[1] - k[1] * v[0],
    ];
    core::array::from_fn(|i| v[i] * c + cross[i] * s + k[i] * kv * (1.0 - c))
}

proptest! {
    // 64 random transformations of each kind: under a second in the test profile.
    #![proptest_config(ProptestConfig::with_cases(64))]

    #[test]
    fn permutation_permutes_the_rates(seed in any::<u64>(), n in 30usize..90) {
        let (pos, nu, prim) = random_cloud::<3>(seed, n, [0.0; 3], 1.0, 10.0);
        let perm: Vec<usize> = (0..n).map(|i| (i * 7 + 3) % n).filter(|_| true).collect();
        // (7 i + 3) mod n is a bijection when gcd(7, n) = 1; otherwise reverse.
        let perm: Vec<usize> = if n % 7 == 0 { (0..n).rev().collect() } else { perm };
        let (_, _, out) = rates::<_, FullDissipation, 3>(Minkowski, &pos, &nu, &prim);
        let p_pos: Vec<_> = perm.iter().map(|&i| pos[i]).collect();
        let p_nu: Vec<_> = perm.iter().map(|&i| nu[i]).collect();
        let p_prim: Vec<_> = perm.iter().map(|&i| prim[i]).collect();
        let (_, _, out2) = rates::<_, FullDissipation, 3>(Minkowski, &p_pos, &p_nu, &p_prim);
        let (ss, se) = scale(&out);
        for (new, &old) in perm.iter().enumerate() {
            for k in 0..3 {
                close(out2.s_dn[k][new], out.s_dn[k][old], ss, "dS/dt");
            }
            close(out2.e[new], out.e[old], se, "de/dt");
        }
    }

    #[test]
    fn translation_and_rotation_on_minkowski(seed in any::<u64>(), n in 30usize..90, phi in 0.0..std::f64::consts::TAU) {
        let (pos, nu, prim) = random_cloud::<3>(seed, n, [0.0; 3], 1.0, 10.0);
        let (_, _, out) = rates::<_, FullDissipation, 3>(Minkowski, &pos, &nu, &prim);
        let (ss, se) = scale(&out);
        let shift = [0.37, -1.1, 2.5];
        let t_pos: Vec<_> = pos.iter().map(|x| [x[0] + shift[0], x[1] + shift[1], x[2] + shift[2]]).collect();
        let (_, _, out_t) = rates::<_, FullDissipation, 3>(Minkowski, &t_pos, &nu, &prim);
        let axis = {
            let a: [f64; 3] = [0.3, -0.5, 0.8];
            let l = (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt();
            [a[0] / l, a[1] / l, a[2] / l]
        };
        let r_pos: Vec<_> = pos.iter().map(|x| rot_axis(*x, axis, phi)).collect();
        let r_prim: Vec<_> = prim.iter().map(|p| common::Prim { dir: rot_axis(p.dir, axis, phi), ..*p }).collect();
        let (_, _, out_r) = rates::<_, FullDissipation, 3>(Minkowski, &r_pos, &nu, &r_prim);
        for a in 0..n {
            let ds = [out.s_dn[0][a], out.s_dn[1][a], out.s_dn[2][a]];
            let ds_rot = rot_axis(ds, axis, phi);
            for k in 0..3 {
                close(out_t.s_dn[k][a], ds[k], ss, "translated dS/dt");
                close(out_r.s_dn[k][a], ds_rot[k], ss, "rotated dS/dt");
            }
            close(out_t.e[a], out.e[a], se, "translated de/dt");
            close(out_r.e[a], out.e[a], se, "rotated de/dt");
        }
    }

    #[test]
    fn rotation_about_the_spin_axis_on_kerr(seed in any::<u64>(), n in 40usize..100, phi in 0.0..std::f64::consts::TAU) {
        let ks = KerrSchild::new(1.0, 0.9).unwrap();
        let (pos, nu, prim) = random_cloud::<3>(seed, n, [6.0, 2.0, 1.0], 1.5, 10.0);
        let (_, _, out) = rates::<_, FullDissipation, 3>(ks, &pos, &nu, &prim);
        let (ss, se) = scale(&out);
        let r_pos: Vec<_> = pos.iter().map(|x| rot(*x, phi)).collect();
        let r_prim: Vec<_> = prim.iter().map(|p| common::Prim { dir: rot(p.dir, phi), ..*p }).collect();
        let (_, _, out_r) = rates::<_, FullDissipation, 3>(ks, &r_pos, &nu, &r_prim);
        for a in 0..n {
            let ds = rot([out.s_dn[0][a], out.s_dn[1][a], out.s_dn[2][a]], phi);
            for k in 0..3 {
                close(out_r.s_dn[k][a], ds[k], ss, "rotated dS/dt on Kerr");
            }
            close(out_r.e[a], out.e[a], se, "rotated de/dt on Kerr");
        }
    }

    #[test]
    fn symmetric_pair_loop_equals_one_sided(seed in any::<u64>(), n in 30usize..120) {
        let (pos, nu, prim) = random_cloud::<3>(seed, n, [0.0; 3], 1.0, 10.0);
        let (mut sys, st, one_sided) = rates::<_, FullDissipation, 3>(Minkowski, &pos, &nu, &prim);
        let dn_one = sys.derived.dn_dt.clone();
        let mut sym = State::zeros(n);
        sys.pair_forces_symmetric(&st, &mut sym);
        let (ss, se) = scale(&one_sided);
        for a in 0..n {
            for k in 0..3 {
                close(sym.s_dn[k][a], one_sided.s_dn[k][a], ss, "symmetric dS/dt");
            }
            close(sym.e[a], one_sided.e[a], se, "symmetric de/dt");
            close(sys.derived.dn_dt[a], dn_one[a], dn_one.iter().fold(0.0f64, |m, v| m.max(v.abs())), "dN/dt");
        }
    }
}

#[test]
fn rates_are_bitwise_identical_on_one_and_two_threads() {
    let (pos, nu, prim) = random_cloud::<3>(11, 2000, [7.0, 0.0, 0.0], 2.0, 5.0);
    let ks = KerrSchild::new(1.0, 0.9).unwrap();
    let run = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| {
                let (mut sys, st) = build::<_, _, _, FullDissipation, 3>(
                    ks,
                    QuinticSpline,
                    IdealGas { gamma: 5.0 / 3.0 },
                    SphParams {
                        eta: 1.0,
                        ..SphParams::default()
                    },
                    &pos,
                    nu.clone(),
                    &prim,
                    0.2,
                );
                let mut out = State::zeros(pos.len());
                sys.rhs(0.0, &st, &mut out).unwrap();
                (out, sys.derived.h.clone())
            })
    };
    let (a, ha) = run(1);
    let (b, hb) = run(2);
    assert!(a == b && ha == hb, "results differ between 1 and 2 threads");
    let _ = Ideal::default();
}
