//! The neighbour lists equal an O(N^2) brute-force search, with open and periodic axes, random
//! smoothing lengths, in D = 1, 2, 3; and do not depend on the number of threads.

use grsph_neighbors::{BoxDomain, NeighborError, build_neighbor_list};
use proptest::prelude::*;

/// Brute force: b != a with minimum-image |r_ab| < R max(h_a, h_b).
fn brute<const D: usize>(
    pts: &[[f64; D]],
    h: &[f64],
    support: f64,
    dom: &BoxDomain<D>,
) -> Vec<Vec<u32>> {
    (0..pts.len())
        .map(|a| {
            (0..pts.len())
                .filter(|&b| {
                    let d = dom.separation(&pts[a], &pts[b]);
                    let r2: f64 = d.iter().map(|c| c * c).sum();
                    b != a && r2 < (support * h[a].max(h[b])).powi(2)
                })
                .map(|b| b as u32)
                .collect()
        })
        .collect()
}

fn check<const D: usize>(raw: &[(f64, [f64; 3])], periodic: [bool; D], support: f64) {
    let lo = [0.0; D];
    let hi = [1.0; D];
    let dom = BoxDomain::new(lo, hi, periodic);
    let pts: Vec<[f64; D]> = raw
        .iter()
        .map(|(_, x)| core::array::from_fn(|k| x[k]))
        .collect();
    let h: Vec<f64> = raw.iter().map(|(h, _)| *h).collect();
    let list = build_neighbor_list(&pts, &h, support, dom).expect("valid input");
    let expect = brute(&pts, &h, support, &dom);
    for (a, row) in expect.iter().enumerate() {
        assert_eq!(list.neighbors(a), row.as_slice(), "particle {a}");
    }
}

fn cloud() -> impl Strategy<Value = Vec<(f64, [f64; 3])>> {
    // h up to 0.12 with support 2: radii up to 0.24 < half the unit box.
    prop::collection::vec(
        (0.01..0.12f64, [0.0..1.0f64, 0.0..1.0f64, 0.0..1.0f64]),
        1..120,
    )
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    #[test]
    fn equals_brute_force_1d(c in cloud(), p in any::<bool>()) {
        check::<1>(&c, [p], 2.0);
    }

    #[test]
    fn equals_brute_force_2d(c in cloud(), p in [any::<bool>(), any::<bool>()]) {
        check::<2>(&c, p, 2.0);
    }

    #[test]
    fn equals_brute_force_3d(c in cloud(), p in [any::<bool>(), any::<bool>(), any::<bool>()]) {
        check::<3>(&c, p, 2.0);
    }
}

#[test]
fn identical_for_one_and_two_threads() {
    use rand::{RngExt, SeedableRng};
    let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(7);
    let pts: Vec<[f64; 3]> = (0..3000)
        .map(|_| [rng.random(), rng.random(), rng.random()])
        .collect();
    let h: Vec<f64> = (0..3000)
        .map(|_| 0.03 + 0.04 * rng.random::<f64>())
        .collect();
    let dom = BoxDomain::new([0.0; 3], [1.0; 3], [true, false, true]);
    let run = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| build_neighbor_list(&pts, &h, 2.0, dom).unwrap())
    };
    assert_eq!(run(1), run(2));
}

#[test]
fn bad_input_is_an_error_naming_the_value() {
    let dom = BoxDomain::new([0.0], [1.0], [true]);
    let e = build_neighbor_list(&[[0.5], [1.5]], &[0.1, 0.1], 2.0, dom).unwrap_err();
    assert!(
        matches!(e, NeighborError::OutsidePeriodicBox { particle: 1, .. }),
        "{e}"
    );
    let e = build_neighbor_list(&[[0.5], [0.6]], &[0.1, -1.0], 2.0, dom).unwrap_err();
    assert!(e.to_string().contains("h = -1"), "{e}");
    let e = build_neighbor_list(&[[0.5], [0.6]], &[0.3, 0.1], 2.0, dom).unwrap_err();
    assert!(matches!(e, NeighborError::RadiusTooLarge { .. }), "{e}");
    let e = build_neighbor_list(&[[f64::NAN]], &[0.1], 2.0, BoxDomain::open()).unwrap_err();
    assert!(e.to_string().contains("NaN"), "{e}");
}
