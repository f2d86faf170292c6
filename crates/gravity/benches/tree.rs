//! Cost of self-gravity on a Plummer sphere of 1e5 particles with SPH smoothing lengths (M6 at
//! eta 1.2, about 200 neighbours): the tree's build, and its walk at theta = 0.5 (field and
//! potential at every particle). Per particle: divide by 1e5.

use criterion::{Criterion, criterion_group, criterion_main};
use grsph_gravity::{Softening, Tree};
use grsph_kernel::QuinticSpline;
use rand::{RngExt, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;
use std::hint::black_box;

const N: usize = 100_000;

fn plummer() -> (Vec<[f64; 3]>, Vec<f64>, Vec<f64>) {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(1);
    let mut x = Vec::with_capacity(N);
    while x.len() < N {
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
    let spacing = (4.0 * std::f64::consts::PI / (3.0 * N as f64)).cbrt();
    let h = x
        .iter()
        .map(|p| {
            let r2 = p[0] * p[0] + p[1] * p[1] + p[2] * p[2];
            1.2 * spacing * (1.0 + r2).powf(5.0 / 6.0)
        })
        .collect();
    (x, vec![1.0 / N as f64; N], h)
}

fn benches(c: &mut Criterion) {
    let (x, m, h) = plummer();
    let soft = Softening::new(&QuinticSpline);
    let threads = rayon::current_num_threads();
    let mut g = c.benchmark_group(format!("gravity_plummer_1e5_t{threads}"));
    g.sample_size(10);
    g.bench_function("build", |b| {
        b.iter(|| black_box(Tree::build(&x, &m, &h).unwrap()));
    });
    let tree = Tree::build(&x, &m, &h).unwrap();
    g.bench_function("walk_theta_0.5", |b| {
        b.iter(|| black_box(tree.field(&x, &m, &h, &soft, 1.0, 0.5).unwrap()));
    });
    g.finish();
}

criterion_group!(gravity_benches, benches);
criterion_main!(gravity_benches);
