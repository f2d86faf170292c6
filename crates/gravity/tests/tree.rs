//! The tree against direct summation, momentum, a uniform sphere, threads and bad input.

use grsph_gravity::{Field, Softening, Tree, direct};
use grsph_kernel::{CubicSpline, QuinticSpline};
use rand::{RngExt, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;

/// A Plummer sphere of scale radius 1 (truncated at r = 10), equal masses summing to 1, h
/// growing outwards as the density falls: `eta` (m / rho)^(1/3).
fn plummer(n: usize, seed: u64, eta: f64) -> (Vec<[f64; 3]>, Vec<f64>, Vec<f64>) {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
    let mut x = Vec::with_capacity(n);
    while x.len() < n {
        let u: f64 = rng.random_range(1e-6..1.0);
        let r = 1.0 / (u.powf(-2.0 / 3.0) - 1.0).sqrt();
        if r > 10.0 {
            continue;
        }
        let z: f64 = rng.random_range(-1.0..1.0);
        let phi: f64 = rng.random_range(0.0..std::f64::consts::TAU);
        let s = (1.0 - z * z).sqrt();
        x.push([r * s * phi.cos(), r * s * phi.sin(), r * z]);
    }
    let h = x
        .iter()
        .map(|p: &[f64; 3]| {
            let r2 = p[0] * p[0] + p[1] * p[1] + p[2] * p[2];
            // (m / rho)^(1/3) for the Plummer density 3/(4 pi) (1 + r^2)^(-5/2) at m = 1/n.
            eta * (4.0 * std::f64::consts::PI / (3.0 * n as f64)).cbrt()
                * (1.0 + r2).powf(5.0 / 6.0)
        })
        .collect();
    (x, vec![1.0 / n as f64; n], h)
}

/// sqrt(sum |g_tree - g_direct|^2 / sum |g_direct|^2): per-particle ratios would be ruled by
/// the few particles near the centre, where the field itself vanishes.
fn rms_relative_error(t: &Field, d: &Field) -> f64 {
    let (mut e2, mut n2) = (0.0, 0.0);
    for (a, b) in t.acc.iter().zip(&d.acc) {
        e2 += (a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2);
        n2 += b[0] * b[0] + b[1] * b[1] + b[2] * b[2];
    }
    (e2 / n2).sqrt()
}

#[test]
fn tree_converges_to_the_direct_sum_with_the_opening_angle() {
    // Small softening lengths (0.01 of an SPH particle's), so that the opening angle, not the
    // softening, decides which nodes are opened: with SPH's h the outer particles' kernels
    // span most of the cluster and the walk is mostly direct sums.
    let (x, m, h) = plummer(4000, 7, 0.012);
    let soft = Softening::new(&QuinticSpline);
    let exact = direct(&x, &m, &h, &soft, 1.0).unwrap();
    let tree = Tree::build(&x, &m, &h).unwrap();
    let mut errs = Vec::new();
    for theta in [0.8, 0.4, 0.2] {
        let (f, stats) = tree.field(&x, &m, &h, &soft, 1.0, theta).unwrap();
        let e = rms_relative_error(&f, &exact);
        eprintln!(
            "theta {theta}: rms relative force error {e:.3e}, {} multipole and {} direct terms",
            stats.multipole, stats.direct
        );
        errs.push(e);
    }
    // The first neglected term of the expansion about the centre of mass is the octupole, of
    // relative size (b / d)^3: halving theta must cut the error at least four-fold (order 2,
    // a margin for the mix of node sizes in a walk). Measured: 2.8e-2, 1.8e-3, 1.3e-4 (order
    // 3.9), theta measured against the bounding radius from the centre of mass.
    assert!(errs[1] < errs[0] / 4.0, "{errs:?}");
    assert!(errs[2] < errs[1] / 4.0, "{errs:?}");
}

#[test]
fn momentum_is_conserved_to_round_off_by_the_direct_sum_and_to_the_tree_error_by_the_tree() {
    let (x, m, h) = plummer(3000, 11, 1.2);
    let soft = Softening::new(&CubicSpline);
    let d = direct(&x, &m, &h, &soft, 1.0).unwrap();
    let scale: f64 = d
        .acc
        .iter()
        .zip(&m)
        .map(|(g, m)| m * (g[0] * g[0] + g[1] * g[1] + g[2] * g[2]).sqrt())
        .sum();
    let p = d.momentum_rate(&m);
    let pn = (p[0] * p[0] + p[1] * p[1] + p[2] * p[2]).sqrt();
    // Antisymmetric pair terms: each cancels to round-off; 9e6 of them, summed per particle.
    assert!(pn < 1e-12 * scale, "direct: {pn:e} of {scale:e}");
    let tree = Tree::build(&x, &m, &h).unwrap();
    let (t, _) = tree.field(&x, &m, &h, &soft, 1.0, 0.5).unwrap();
    let e = rms_relative_error(&t, &d);
    let p = t.momentum_rate(&m);
    let pn = (p[0] * p[0] + p[1] * p[1] + p[2] * p[2]).sqrt();
    // The tree's forces are not pairwise: the net force is of the order of its force error.
    assert!(
        pn < e * scale,
        "tree: {pn:e} of {scale:e} (rms error {e:e})"
    );
}

/// Particles of a cubic lattice of spacing `a` inside the unit sphere, equal masses summing to
/// 1, h = a (M6 at eta 1).
fn lattice_sphere(a: f64) -> (Vec<[f64; 3]>, Vec<f64>, Vec<f64>) {
    let k = (1.0 / a).ceil() as i64;
    let mut x = Vec::new();
    for i in -k..=k {
        for j in -k..=k {
            for l in -k..=k {
                let p = [
                    (i as f64 + 0.5) * a,
                    (j as f64 + 0.5) * a,
                    (l as f64 + 0.5) * a,
                ];
                if p[0] * p[0] + p[1] * p[1] + p[2] * p[2] < 1.0 {
                    x.push(p);
                }
            }
        }
    }
    let n = x.len();
    (x, vec![1.0 / n as f64; n], vec![a; n])
}

/// rms over the particles with r < 0.6 of |g - g_exact| / (G M / R^2), with R the radius of the
/// sphere of the lattice's volume (N a^3), and of (Phi - Phi_exact) / (G M / R).
fn sphere_errors(a: f64) -> (f64, f64, usize) {
    let (x, m, h) = lattice_sphere(a);
    let n = x.len();
    let r_eff = (3.0 * n as f64 * a * a * a / (4.0 * std::f64::consts::PI)).cbrt();
    let soft = Softening::new(&QuinticSpline);
    let tree = Tree::build(&x, &m, &h).unwrap();
    let (f, _) = tree.field(&x, &m, &h, &soft, 1.0, 0.3).unwrap();
    let (mut eg, mut ep, mut count) = (0.0, 0.0, 0usize);
    for (a_, p) in x.iter().enumerate() {
        let r2 = p[0] * p[0] + p[1] * p[1] + p[2] * p[2];
        if r2 > 0.36 {
            continue;
        }
        let g: [f64; 3] = core::array::from_fn(|k| -p[k] / r_eff.powi(3));
        let phi = -(3.0 * r_eff * r_eff - r2) / (2.0 * r_eff.powi(3));
        let d2: f64 = (0..3).map(|k| (f.acc[a_][k] - g[k]).powi(2)).sum();
        eg += d2 * r_eff.powi(4);
        ep += ((f.potential[a_] - phi) * r_eff).powi(2);
        count += 1;
    }
    ((eg / count as f64).sqrt(), (ep / count as f64).sqrt(), n)
}

#[test]
fn a_uniform_sphere_has_the_interior_field_and_potential() {
    let (g1, p1, n1) = sphere_errors(0.1);
    let (g2, p2, n2) = sphere_errors(0.05);
    eprintln!("a = 0.1 ({n1} particles): field {g1:.3e}, potential {p1:.3e}");
    eprintln!("a = 0.05 ({n2} particles): field {g2:.3e}, potential {p2:.3e}");
    // The lattice's staircase surface is the error: its mass misplacement is of order a / R,
    // so the interior field and potential errors must fall at least linearly with a (1.2 for
    // the halving's factor 2 allows for the staircase's irregular pattern). Measured: field
    // 8.2e-4 -> 1.7e-4, potential 9.7e-3 -> 2.5e-3 (second order: the misplacements largely
    // cancel over the sphere).
    assert!(g2 < g1 / 1.2, "field: {g1:e} -> {g2:e}");
    assert!(p2 < p1 / 1.2, "potential: {p1:e} -> {p2:e}");
    // And are below the first-order bound a / R = 0.05 of the field scale GM/R^2.
    assert!(g2 < 0.05 && p2 < 0.05, "{g2:e} {p2:e}");
}

#[test]
fn the_field_does_not_depend_on_the_thread_count() {
    let (x, m, h) = plummer(5000, 3, 1.2);
    let soft = Softening::new(&QuinticSpline);
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            let tree = Tree::build(&x, &m, &h).unwrap();
            tree.field(&x, &m, &h, &soft, 1.0, 0.5).unwrap().0
        })
    };
    let (one, two) = (run(1), run(2));
    let bits = |f: &Field| -> Vec<u64> {
        f.acc
            .iter()
            .flat_map(|g| g.iter().map(|c| c.to_bits()))
            .chain(f.potential.iter().map(|p| p.to_bits()))
            .collect()
    };
    assert_eq!(bits(&one), bits(&two));
}

#[test]
fn bad_input_is_named() {
    let soft = Softening::new(&CubicSpline);
    let x = vec![[0.0, 0.0, 0.0], [1.0, f64::NAN, 0.0]];
    let e = Tree::build(&x, &[1.0, 1.0], &[0.1, 0.1]).unwrap_err();
    assert!(
        e.to_string().contains("particle 1: position x[1] = NaN"),
        "{e}"
    );
    let x = vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0]];
    let e = Tree::build(&x, &[1.0, -2.0], &[0.1, 0.1]).unwrap_err();
    assert!(e.to_string().contains("particle 1: mass -2"), "{e}");
    let e = direct(&x, &[1.0, 1.0], &[0.1, 0.0], &soft, 1.0).unwrap_err();
    assert!(
        e.to_string().contains("particle 1: smoothing length 0"),
        "{e}"
    );
    let e = Tree::build(&x, &[1.0], &[0.1, 0.1]).unwrap_err();
    assert!(e.to_string().contains("masses: 1 given where 2"), "{e}");
    let tree = Tree::build(&x, &[1.0, 1.0], &[0.1, 0.1]).unwrap();
    let e = tree
        .field(&x, &[1.0, 1.0], &[0.1, 0.1], &soft, 1.0, 1.5)
        .unwrap_err();
    assert!(e.to_string().contains("theta = 1.5"), "{e}");
    let e = tree
        .field(&x[..1], &[1.0], &[0.1], &soft, 1.0, 0.5)
        .unwrap_err();
    assert!(e.to_string().contains("1 given where 2"), "{e}");
}
