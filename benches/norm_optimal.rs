//! The norm-optimal update on the 2-state HSSV model at N = 5000 and 10⁶: the Riccati sweep
//! (`new`, once per model and weights), one trial's update (`update_with_scratch`: a backward
//! and a forward sweep) and, for scale, one bare `LiftedRealization::apply` (G u) and the n = 2
//! latency floor of `benches/floor.rs` (`floor_latency_n2`) at the same N, in the same run: an
//! update is two recursions, so its floor is twice that row. Run: `cargo bench --bench norm_optimal`.

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use poilc_rs::norm_optimal::NormOptimalUpdate;

mod common;

fn norm_optimal(c: &mut Criterion) {
    let realization = common::hssv(true).lifted_realization().unwrap();
    let (w, input_weight) = (1.0, 1e-3);
    let mut group = c.benchmark_group("norm_optimal");
    group.sample_size(20);
    for n in [5_000usize, 1_000_000] {
        let e: Vec<f64> = (0..n).map(|i| (i as f64 * 1e-3).sin()).collect();
        let u0: Vec<f64> = (0..n).map(|i| (i as f64 * 7e-4).cos()).collect();
        let mut y = vec![0.0; n];
        group.bench_with_input(BenchmarkId::new("new", n), &n, |b, _| {
            b.iter(|| NormOptimalUpdate::new(&realization, n, w, input_weight).unwrap())
        });
        let update = NormOptimalUpdate::new(&realization, n, w, input_weight).unwrap();
        let mut u = u0.clone();
        let mut scratch = Vec::with_capacity(n);
        group.bench_with_input(BenchmarkId::new("update", n), &n, |b, _| {
            b.iter(|| {
                u.copy_from_slice(&u0);
                update.update_with_scratch(&mut u, &e, &mut scratch)
            })
        });
        group.bench_with_input(BenchmarkId::new("apply_G", n), &n, |b, _| b.iter(|| realization.apply(&u0, &mut y)));
        common::floor::bench_latency_n2(&mut group, n);
        eprintln!("N = {n}: {} of {n} Riccati steps stored", update.stored_gains());
    }
    group.finish();
}

criterion_group!(benches, norm_optimal);
criterion_main!(benches);
