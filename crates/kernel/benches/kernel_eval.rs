//! Cost of one kernel evaluation (W, dW/dr, dW/dh together) in 3D, per kernel, over a sweep of
//! separations covering the whole support.

use criterion::{Criterion, criterion_group, criterion_main};
use grsph_kernel::{
    CubicSpline, Kernel, QuarticSpline, QuinticSpline, WendlandC2, WendlandC4, WendlandC6,
};
use std::hint::black_box;

fn bench_one<K: Kernel>(c: &mut Criterion, kernel: K) {
    let rs: Vec<f64> = (0..256)
        .map(|i| f64::from(i) / 256.0 * K::SUPPORT)
        .collect();
    c.bench_function(&format!("kernel_eval_3d/{}", K::NAME), |b| {
        b.iter(|| {
            let mut acc = 0.0;
            for &r in &rs {
                let e = kernel.eval::<3>(black_box(r), 1.0);
                acc += e.w + e.dw_dr + e.dw_dh;
            }
            black_box(acc)
        });
    });
}

fn benches(c: &mut Criterion) {
    bench_one(c, CubicSpline);
    bench_one(c, QuarticSpline);
    bench_one(c, QuinticSpline);
    bench_one(c, WendlandC2);
    bench_one(c, WendlandC4);
    bench_one(c, WendlandC6);
}

criterion_group!(kernel_benches, benches);
criterion_main!(kernel_benches);
