//! Neighbour-list construction in 3D for 1e5 particles uniformly in a periodic unit box, at about
//! 60, 173 and 250 neighbours per particle (h set from the number density:
//! N_ngb = (4 pi / 3) (R h)^3 n; 173 is what the SPH code lists for M6 at 113 neighbours with its
//! 15% skin), the points in Morton order as the SPH runner keeps them, through the default
//! search (linked cells for these uniform radii) and through the k-d tree. Reports the time for
//! the whole list; divide by 1e5 for the time per particle.

use criterion::{Criterion, criterion_group, criterion_main};
use grsph_neighbors::{BoxDomain, build_neighbor_list, build_neighbor_list_tree};
use rand::{RngExt, SeedableRng};
use std::hint::black_box;

/// Interleaves the top 10 bits of each coordinate in [0, 1).
fn morton(p: &[f64; 3]) -> u64 {
    let mut key = 0u64;
    for bit in (0..10).rev() {
        for c in p {
            key = (key << 1) | (((c * 1024.0) as u64 >> bit) & 1);
        }
    }
    key
}

fn benches(c: &mut Criterion) {
    let n = 100_000;
    let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(1);
    let mut pts: Vec<[f64; 3]> = (0..n)
        .map(|_| [rng.random(), rng.random(), rng.random()])
        .collect();
    pts.sort_by_key(morton);
    let dom = BoxDomain::new([0.0; 3], [1.0; 3], [true; 3]);
    let mut group = c.benchmark_group("neighbor_list_3d_1e5");
    group.sample_size(10);
    for ngb in [60.0f64, 173.0, 250.0] {
        let support = 2.0;
        let h = (ngb / (4.0 / 3.0 * std::f64::consts::PI * n as f64)).cbrt() / support;
        let hs = vec![h; n];
        group.bench_function(format!("{ngb}_neighbours"), |b| {
            b.iter(|| black_box(build_neighbor_list(&pts, &hs, support, dom).unwrap()))
        });
        group.bench_function(format!("{ngb}_neighbours_tree"), |b| {
            b.iter(|| black_box(build_neighbor_list_tree(&pts, &hs, support, dom).unwrap()))
        });
    }
    group.finish();
}

criterion_group!(neighbor_benches, benches);
criterion_main!(neighbor_benches);
