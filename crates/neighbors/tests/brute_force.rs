//! The neighbour lists equal an O(N^2) brute-force search, with open and periodic axes, random
//! smoothing lengths, in D = 1, 2, 3, through both search paths (linked cells for nearly
//! uniform radii, the k-d tree otherwise); and do not depend on the number of threads.

use grsph_neighbors::{
    BoxDomain, NeighborError, build_neighbor_list, build_neighbor_list_grid,
    build_neighbor_list_tree,
};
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

/// Through the cells, which must apply (nearly uniform radii), and through the tree: both equal
/// the brute force.
fn check_both<const D: usize>(raw: &[(f64, [f64; 3])], periodic: [bool; D], support: f64) {
    let dom = BoxDomain::new([0.0; D], [1.0; D], periodic);
    let pts: Vec<[f64; D]> = raw
        .iter()
        .map(|(_, x)| core::array::from_fn(|k| x[k]))
        .collect();
    let h: Vec<f64> = raw.iter().map(|(h, _)| *h).collect();
    let expect = brute(&pts, &h, support, &dom);
    let grid = build_neighbor_list_grid(&pts, &h, support, dom)
        .expect("valid input")
        .expect("nearly uniform radii take the cells");
    let tree = build_neighbor_list_tree(&pts, &h, support, dom).expect("valid input");
    for (a, row) in expect.iter().enumerate() {
        assert_eq!(grid.neighbors(a), row.as_slice(), "cells, particle {a}");
        assert_eq!(tree.neighbors(a), row.as_slice(), "tree, particle {a}");
    }
}

/// `n` points with h in [h0, 1.15 h0] (the spread of smoothing lengths in a smooth flow), a few
/// of them on the box's faces (0 and the largest double below 1).
fn uniform_cloud(
    n: std::ops::Range<usize>,
    h0: f64,
) -> impl Strategy<Value = Vec<(f64, [f64; 3])>> {
    let coord = prop_oneof![
        8 => 0.0..1.0f64,
        1 => Just(0.0),
        1 => Just(1.0 - f64::EPSILON / 2.0),
    ];
    prop::collection::vec((h0..1.15 * h0, [coord.clone(), coord.clone(), coord]), n)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    // Cells of half the largest radius (five per radius span along each axis) where the box
    // has room for them: 1D with 20 cells, 2D with 400.
    #[test]
    fn cells_equal_brute_force_1d(c in uniform_cloud(30..200, 0.04), p in any::<bool>()) {
        check_both::<1>(&c, [p], 2.0);
    }

    #[test]
    fn cells_equal_brute_force_2d(c in uniform_cloud(60..400, 0.04), p in [any::<bool>(), any::<bool>()]) {
        check_both::<2>(&c, p, 2.0);
    }

    // Cells of the largest radius where an axis is periodic (four per axis: radii 0.21-0.24 in
    // the unit box, too wide for five half-radius cells); half-radius cells where all are open.
    #[test]
    fn cells_equal_brute_force_3d_wide(c in uniform_cloud(200..400, 0.105), p in [any::<bool>(), any::<bool>(), any::<bool>()]) {
        check_both::<3>(&c, p, 2.0);
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(8))]

    // Cells of half the largest radius in 3D (21^3 cells: at least 1150 points).
    #[test]
    fn cells_equal_brute_force_3d(c in uniform_cloud(1200..1600, 0.04), p in [any::<bool>(), any::<bool>(), any::<bool>()]) {
        check_both::<3>(&c, p, 2.0);
    }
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
    // And through the cells (nearly uniform radii: the search takes them).
    let h: Vec<f64> = (0..3000)
        .map(|_| 0.035 + 0.004 * rng.random::<f64>())
        .collect();
    let run = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| build_neighbor_list_grid(&pts, &h, 2.0, dom).unwrap())
    };
    let one = run(1);
    assert!(one.is_some(), "nearly uniform radii take the cells");
    assert_eq!(one, run(2));
}

/// Both paths assemble their rows a wave at a time (the cells 64 x 512 rows, the tree's merge
/// 32768): with 70,000 points the waves' seams fall inside the set, and the two paths, which
/// share no assembly code, must still agree row for row (a brute force is too slow at this size).
#[test]
fn cells_equal_tree_across_assembly_waves() {
    use rand::{RngExt, SeedableRng};
    let n = 70_000;
    let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(11);
    let pts: Vec<[f64; 3]> = (0..n)
        .map(|_| [rng.random(), rng.random(), rng.random()])
        .collect();
    let h: Vec<f64> = (0..n)
        .map(|_| 0.024 + 0.002 * rng.random::<f64>())
        .collect();
    let dom = BoxDomain::new([0.0; 3], [1.0; 3], [true, true, false]);
    let cells = build_neighbor_list_grid(&pts, &h, 2.0, dom)
        .unwrap()
        .expect("nearly uniform radii take the cells");
    let tree = build_neighbor_list_tree(&pts, &h, 2.0, dom).unwrap();
    assert_eq!(cells.len(), n);
    assert!(cells.total() > 20 * n, "about 30 entries per row");
    assert_eq!(cells, tree);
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
