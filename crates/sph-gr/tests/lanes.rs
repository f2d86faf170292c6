//! The pair loop in lanes (`system/lanes.rs`) against the scalar loop, one pair at a time:
//! equal to round-off on every kernel, metric and dissipation model; bitwise equal between the
//! machine's widest instruction set and the portable baseline; bitwise independent of the
//! thread count.

use grsph_kernel::{CubicSpline, Kernel, QuinticSpline, Wendland, WendlandOrder};
use grsph_metric::{AnyMetric, KerrSchild, Metric, Minkowski};
use grsph_neighbors::BoxDomain;
use grsph_sph_gr::con2prim::prim2con;
use grsph_sph_gr::{Dissipation, DissipationModel, IdealGas, PairLoop, Sph, SphParams, State};
use rand::{RngExt, SeedableRng};

/// A jittered cubic lattice of side^3 particles in a periodic unit box at `origin` (3D) or
/// its first row (1D), with random velocities up to about 0.4 c, a random viscosity
/// parameter and a pressure that varies by a factor of 2: every pair term is active
/// somewhere (approaching and receding pairs, conduction).
fn setup<M: Metric, K: Kernel, Dm: DissipationModel, const D: usize>(
    metric: M,
    kernel: K,
    side: usize,
    eta: f64,
    origin: f64,
    periodic: bool,
) -> (Sph<M, K, IdealGas, Dm, D>, State) {
    let n = side.pow(D as u32);
    let dx = 1.0 / side as f64;
    let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(7);
    let mut st = State::zeros(n);
    for a in 0..n {
        let mut rest = a;
        for c in 0..D {
            let idx = rest % side;
            rest /= side;
            st.x[c][a] = origin + (idx as f64 + 0.5 + 0.3 * (rng.random::<f64>() - 0.5)) * dx;
        }
    }
    let eos = IdealGas { gamma: 5.0 / 3.0 };
    let dom = BoxDomain::new([origin; D], [origin + 1.0; D], [periodic; D]);
    let nu = (0..n)
        .map(|_| (1.0 + 0.2 * rng.random::<f64>()) / n as f64)
        .collect();
    let params = SphParams {
        eta,
        ..SphParams::default()
    };
    let mut sys = Sph::new(metric, kernel, eos, params, dom, nu, eta * dx).unwrap();
    sys.density(&st).unwrap();
    for a in 0..n {
        let split = sys.metric.split(&[0.0, st.x[0][a], st.x[1][a], st.x[2][a]]);
        let mut vel = [0.0; 3];
        for v in vel.iter_mut().take(D) {
            *v = 0.45 * (rng.random::<f64>() - 0.5);
        }
        let u = 1.0 + rng.random::<f64>();
        let c = prim2con(&eos, &split, vel, sys.derived.n_comp[a], u);
        for k in 0..3 {
            st.s_dn[k][a] = c.s_dn[k];
        }
        st.e[a] = c.e;
        st.alpha_av[a] = 0.1 + rng.random::<f64>();
    }
    let mut out = State::zeros(n);
    sys.rhs(0.0, &st, &mut out).unwrap();
    (sys, st)
}

/// The pair terms alone (no gravity sources) by one implementation, with dN/dt.
fn pair_sums<M: Metric, K: Kernel, Dm: DissipationModel, const D: usize>(
    sys: &mut Sph<M, K, IdealGas, Dm, D>,
    st: &State,
    kind: PairLoop,
) -> (State, Vec<f64>) {
    let mut out = State::zeros(st.len());
    sys.pair_forces_using(kind, st, &mut out);
    (out, sys.derived.dn_dt.clone())
}

fn check<M: Metric, K: Kernel, Dm: DissipationModel, const D: usize>(
    label: &str,
    (mut sys, st): (Sph<M, K, IdealGas, Dm, D>, State),
) {
    let n = st.len();
    let (scalar, dn_scalar) = pair_sums(&mut sys, &st, PairLoop::Scalar);
    let (lanes, dn_lanes) = pair_sums(&mut sys, &st, PairLoop::Lanes);
    let (portable, dn_portable) = pair_sums(&mut sys, &st, PairLoop::LanesPortable);
    // The same IEEE operations in every lane and the same order of partial sums: bitwise.
    for (x, y) in lanes.arrays().into_iter().zip(portable.arrays()) {
        assert!(
            x.iter().zip(y).all(|(p, q)| p.to_bits() == q.to_bits()),
            "{label}: widest and portable lanes differ"
        );
    }
    assert!(
        dn_lanes
            .iter()
            .zip(&dn_portable)
            .all(|(p, q)| p.to_bits() == q.to_bits())
    );
    // Against the scalar loop: each pair's terms are the same, only the order of the sum over
    // the neighbours differs, so the difference is bounded by (terms) eps sum |terms|.
    let mut worst = 0.0f64;
    let mut nonzero = 0;
    for a in 0..n {
        let list = sys.neighbors.neighbors(a);
        let (mut abs_s, mut abs_e, mut abs_n) = ([0.0f64; 3], 0.0f64, 0.0f64);
        for b in list {
            let b = b as usize;
            let t = sys.pair(&st, a, b);
            for k in 0..3 {
                abs_s[k] += (sys.nu[b] * t.x * t.e_ab[k]).abs();
            }
            abs_e += (sys.nu[b] * t.y).abs();
            abs_n += (sys.nu[b] * t.dn_a).abs();
        }
        let bound = |abs: f64| list.len() as f64 * f64::EPSILON * abs;
        let mut pairs = vec![
            (lanes.e[a], scalar.e[a], abs_e),
            (dn_lanes[a], dn_scalar[a], abs_n),
        ];
        for k in 0..3 {
            pairs.push((lanes.s_dn[k][a], scalar.s_dn[k][a], abs_s[k]));
        }
        for (x, y, abs) in pairs {
            assert!(
                (x - y).abs() <= bound(abs),
                "{label}: particle {a}: lanes {x:e}, scalar {y:e}, sum of |terms| {abs:e}"
            );
            if abs > 0.0 {
                worst = worst.max((x - y).abs() / (f64::EPSILON * abs));
                nonzero += 1;
            }
        }
    }
    assert!(nonzero > n, "{label}: too few active sums to compare");
    eprintln!("{label}: {n} particles, largest difference {worst:.2} eps x sum |terms|");
}

#[test]
fn lanes_equal_the_scalar_loop_m6_3d_minkowski() {
    check(
        "M6 3D Minkowski full",
        setup::<_, _, Dissipation<true, true>, 3>(Minkowski, QuinticSpline, 12, 1.0, 0.0, true),
    );
    check(
        "M6 3D Minkowski ideal",
        setup::<_, _, Dissipation<false, false>, 3>(Minkowski, QuinticSpline, 12, 1.0, 0.0, true),
    );
}

#[test]
fn lanes_equal_the_scalar_loop_kerr_schild() {
    let ks = KerrSchild::new(1.0, 0.9).unwrap();
    check(
        "M4 3D Kerr-Schild viscosity",
        setup::<_, _, Dissipation<true, false>, 3>(ks, CubicSpline, 12, 1.2, 19.5, false),
    );
    check(
        "WendlandC4 3D Kerr-Schild conductivity",
        setup::<_, _, Dissipation<false, true>, 3>(
            ks,
            Wendland::new(WendlandOrder::C4),
            12,
            1.5,
            19.5,
            false,
        ),
    );
}

#[test]
fn lanes_equal_the_scalar_loop_1d_2d() {
    check(
        "M6 1D Minkowski full",
        setup::<_, _, Dissipation<true, true>, 1>(Minkowski, QuinticSpline, 200, 1.2, 0.0, true),
    );
    check(
        "M4 2D Minkowski full",
        setup::<_, _, Dissipation<true, true>, 2>(Minkowski, CubicSpline, 30, 1.2, 0.0, true),
    );
}

#[test]
fn lanes_do_not_depend_on_the_thread_count() {
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            let (mut sys, st) = setup::<_, _, Dissipation<true, true>, 3>(
                Minkowski,
                QuinticSpline,
                10,
                1.0,
                0.0,
                true,
            );
            pair_sums(&mut sys, &st, PairLoop::Lanes)
        })
    };
    let (one, dn_one) = run(1);
    let (two, dn_two) = run(2);
    for (x, y) in one.arrays().into_iter().zip(two.arrays()) {
        assert!(x.iter().zip(y).all(|(p, q)| p.to_bits() == q.to_bits()));
    }
    assert!(
        dn_one
            .iter()
            .zip(&dn_two)
            .all(|(p, q)| p.to_bits() == q.to_bits())
    );
}

#[test]
fn lanes_equal_the_scalar_loop_with_the_relative_signal_speed() {
    // The viscosity's signal speed relative to the particles (velocities up to 0.4 c here, so
    // it differs from the coordinate-frame one in most pairs): lanes and scalar agree as
    // before, and the rates differ from the coordinate-frame ones.
    let ks = KerrSchild::new(1.0, 0.9).unwrap();
    let (mut sys, st) =
        setup::<_, _, Dissipation<true, false>, 3>(ks, CubicSpline, 12, 1.2, 19.5, false);
    let (coordinate, _) = pair_sums(&mut sys, &st, PairLoop::Scalar);
    sys.params.dissipation.relative_signal = true;
    let (relative, _) = pair_sums(&mut sys, &st, PairLoop::Scalar);
    let changed = (0..st.len())
        .filter(|&a| relative.e[a].to_bits() != coordinate.e[a].to_bits())
        .count();
    assert!(
        changed > st.len() / 2,
        "{changed} of {} rates changed",
        st.len()
    );
    check("M4 3D Kerr-Schild viscosity, relative signal", (sys, st));
}

#[test]
fn the_entropy_rate_is_the_dissipations_heating() {
    // The jittered lattice on Kerr-Schild (a = 0.9, about 20 M out) with velocities up to
    // 0.4 c: the entropy form's dA/dt against the heating measured directly, the same state's
    // de/dt - v^i dS_i/dt with the dissipation compiled in minus without it, times
    // (dA/du)_n Theta. The ideal pair terms' share of de/dt - v^i dS_i/dt is
    // P sqrt(-g) / N^2 dN/dt exactly (docs/equations.md 3.9), which the solver subtracts.
    use grsph_sph_gr::{Eos, Thermal};
    let ks = KerrSchild::new(1.0, 0.9).unwrap();
    let (mut full, mut st) =
        setup::<_, _, Dissipation<true, true>, 3>(ks, CubicSpline, 10, 1.2, 19.5, false);
    let (mut ideal, _) =
        setup::<_, _, Dissipation<false, false>, 3>(ks, CubicSpline, 10, 1.2, 19.5, false);
    full.params.thermal = Thermal::Entropy;
    ideal.params.thermal = Thermal::Entropy;
    full.init_entropy(0.0, &mut st).unwrap();
    let n = st.len();
    let (mut rf, mut ri) = (State::zeros(n), State::zeros(n));
    full.rhs(0.0, &st, &mut rf).unwrap();
    ideal.rhs(0.0, &st, &mut ri).unwrap();
    // The ideal equations leave each particle's entropy alone, exactly.
    assert!(ri.entropy.iter().all(|&r| r.to_bits() == 0));
    let d = &full.derived;
    let eos = IdealGas { gamma: 5.0 / 3.0 };
    let (mut heated, mut worst) = (0, 0.0f64);
    for a in 0..n {
        let vds = |r: &State| (0..3).map(|k| d.v_up[k][a] * r.s_dn[k][a]).sum::<f64>();
        let per = eos.entropy_per_heat(d.n[a]).unwrap() * d.theta[a];
        let expected = per * ((rf.e[a] - vds(&rf)) - (ri.e[a] - vds(&ri)));
        // Round-off of the ~60-term pair sums in de/dt and v.dS/dt, bounded by the rates'
        // magnitudes.
        let mut scale = rf.e[a].abs() + ri.e[a].abs();
        for k in 0..3 {
            scale += (d.v_up[k][a] * rf.s_dn[k][a]).abs() + (d.v_up[k][a] * ri.s_dn[k][a]).abs();
        }
        scale *= per;
        let err = (rf.entropy[a] - expected).abs() / scale;
        worst = worst.max(err);
        assert!(
            err < 64.0 * f64::EPSILON,
            "particle {a}: dA/dt {} against {expected}",
            rf.entropy[a]
        );
        heated += usize::from(expected.abs() > 1e3 * f64::EPSILON * scale);
    }
    // Not an empty check: most particles have approaching neighbours, and the conductivity
    // acts on every u difference.
    assert!(heated > n / 2, "{heated} of {n} particles heated");
    eprintln!("entropy rate against the heating: worst {worst:.2e} of the rates' scale");
}

/// `Sph::release_scratch` frees the packed records and, in 3D at M6 (about 170 candidates per
/// particle), the candidate lists; the next right-hand side remakes both, after the particles
/// have moved, and is bitwise the one of a system that kept them (the sums do not depend on
/// which superset the lists hold). On Minkowski and on Kerr-Schild, whose packed records differ.
#[test]
fn releasing_the_scratch_and_the_lists_changes_no_bit() {
    fn moved_rhs<M: Metric, Dm: DissipationModel>(
        (mut sys, mut st): (Sph<M, QuinticSpline, IdealGas, Dm, 3>, State),
        release: bool,
    ) -> (State, usize) {
        if release {
            sys.release_scratch();
        }
        let listed = sys.neighbors.total();
        // A drift well inside the lists' skin, so that the kept lists stay valid.
        for a in 0..st.len() {
            for k in 0..3 {
                st.x[k][a] += 1e-3 * ((a * (k + 3)) % 7) as f64 / 7.0;
            }
        }
        let mut out = State::zeros(st.len());
        sys.rhs(0.0, &st, &mut out).unwrap();
        (out, listed)
    }
    // The same system twice (the set-up is seeded), one keeping its scratch, one releasing it.
    fn both<M: Metric>(metric: M, origin: f64, periodic: bool) -> [(State, usize); 2] {
        let make = || {
            setup::<_, _, Dissipation<true, true>, 3>(
                metric,
                QuinticSpline,
                10,
                1.0,
                origin,
                periodic,
            )
        };
        [moved_rhs(make(), false), moved_rhs(make(), true)]
    }
    let ks = KerrSchild::new(1.0, 0.9).unwrap();
    let cases = [both(Minkowski, 0.0, true), both(ks, 19.5, false)];
    for [(kept, listed), (released, after)] in cases {
        assert!(listed > 64 * kept.len(), "{listed} candidates listed");
        assert_eq!(after, 0, "the lists were not released");
        for (x, y) in kept.arrays().into_iter().zip(released.arrays()) {
            assert!(x.iter().zip(y).all(|(p, q)| p.to_bits() == q.to_bits()));
        }
    }
}

/// Minkowski keeps no per-particle metric arrays (its lapse, shift, gamma^ij and sqrt(-g) are
/// constants, and V = v); the same spacetime through the general path, which keeps and reads
/// them (`AnyMetric`, not flat to the compiler), gives the same rates to the last bit: the
/// constants are the values con2prim stores, and the flat shortcuts perform the same IEEE
/// operations on them.
#[test]
fn a_flat_metric_keeps_no_metric_arrays_and_changes_no_bit() {
    fn rates<M: Metric>(
        sys: &mut Sph<M, QuinticSpline, IdealGas, Dissipation<true, true>, 3>,
        st: &State,
    ) -> (State, Vec<f64>) {
        let mut out = State::zeros(st.len());
        sys.rhs(0.0, st, &mut out).unwrap();
        (out, sys.derived.dn_dt.clone())
    }
    let (mut flat, st_flat) =
        setup::<_, _, Dissipation<true, true>, 3>(Minkowski, QuinticSpline, 8, 1.0, 0.0, true);
    let (mut general, st_general) = setup::<_, _, Dissipation<true, true>, 3>(
        AnyMetric::Minkowski(Minkowski),
        QuinticSpline,
        8,
        1.0,
        0.0,
        true,
    );
    let n = st_flat.len();
    let d = &flat.derived;
    assert!(d.lapse.is_empty() && d.sqrt_g.is_empty());
    assert!(d.shift.iter().chain(&d.vel_up).all(Vec::is_empty));
    assert!(d.gamma_up.iter().all(Vec::is_empty));
    assert!(d.e_cons.is_empty(), "the energy form keeps no e_cons");
    let g = &general.derived;
    assert!(g.lapse.len() == n && g.gamma_up.iter().all(|c| c.len() == n));
    assert_eq!(st_flat, st_general, "the two set-ups differ");
    let (a, dn_a) = rates(&mut flat, &st_flat);
    let (b, dn_b) = rates(&mut general, &st_general);
    for (x, y) in a.arrays().into_iter().zip(b.arrays()) {
        assert!(x.iter().zip(y).all(|(p, q)| p.to_bits() == q.to_bits()));
    }
    assert!(
        dn_a.iter()
            .zip(&dn_b)
            .all(|(p, q)| p.to_bits() == q.to_bits())
    );
}
