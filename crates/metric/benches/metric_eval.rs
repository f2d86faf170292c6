//! Cost of one event's full evaluation (metric, inverse, 3+1 split, first derivatives) per
//! spacetime. Events cycle over a fixed set at r = 3..20 M so that branch prediction and caches
//! see a realistic mix rather than one repeated point.

use criterion::{Criterion, criterion_group, criterion_main};
use grsph_metric::{
    Event, Flrw, KerrBoyerLindquist, KerrSchild, Metric, Minkowski, SchwarzschildIsotropic,
};
use std::hint::black_box;

fn events() -> Vec<Event> {
    (0..64)
        .map(|k| {
            let k = f64::from(k);
            let r = 3.0 + 17.0 * (k / 64.0);
            let th = 0.3 + 2.5 * ((k * 0.618_034) % 1.0);
            let ph = 6.2 * ((k * 0.414_214) % 1.0);
            [
                1.0 + k * 0.01,
                r * th.sin() * ph.cos(),
                r * th.sin() * ph.sin(),
                r * th.cos(),
            ]
        })
        .collect()
}

fn bench_one<M: Metric>(c: &mut Criterion, metric: M) {
    let evs = events();
    c.bench_function(&format!("metric_evaluate/{}", M::NAME), |b| {
        let mut k = 0;
        b.iter(|| {
            k = (k + 1) & 63;
            black_box(metric.evaluate(black_box(&evs[k])))
        });
    });
}

fn benches(c: &mut Criterion) {
    bench_one(c, Minkowski);
    bench_one(c, SchwarzschildIsotropic::new(1.0).expect("valid mass"));
    bench_one(c, KerrSchild::new(1.0, 0.9).expect("valid spin"));
    bench_one(c, KerrBoyerLindquist::new(1.0, 0.9).expect("valid spin"));
    bench_one(c, Flrw::new(1.0, 2.0 / 3.0).expect("valid parameters"));
}

criterion_group!(metric_benches, benches);
criterion_main!(metric_benches);
