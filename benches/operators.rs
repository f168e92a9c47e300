//! G v and Gᵀ v by recursion, FFT and dense at N = 1000 … 10⁶ (dense only where it fits), beside
//! the n = 2 latency floor of `benches/floor.rs` (`floor_latency_n2`) at the same N, in the same
//! run. Run: `cargo bench --bench operators`.

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use poilc_rs::lifted::{LiftedOperator, LinearOperator, Method};

mod common;

fn operators(c: &mut Criterion) {
    let plant = common::hssv(true);
    let mut group = c.benchmark_group("lifted");
    group.sample_size(20);
    for n in [1_000usize, 5_000, 20_000, 100_000, 1_000_000] {
        let x: Vec<f64> = (0..n).map(|i| (i as f64 * 1e-3).sin()).collect();
        let mut y = vec![0.0; n];
        let rec = LiftedOperator::from_plant(&plant, n).unwrap();
        group.bench_with_input(BenchmarkId::new("recursion/G", n), &n, |b, _| b.iter(|| rec.apply(&x, &mut y)));
        group.bench_with_input(BenchmarkId::new("recursion/GT", n), &n, |b, _| {
            b.iter(|| rec.apply_transpose(&x, &mut y))
        });
        common::floor::bench_latency_n2(&mut group, n);
        let fft = LiftedOperator::from_markov(rec.markov_blocks().unwrap(), Method::Fft).unwrap();
        group.bench_with_input(BenchmarkId::new("fft/G", n), &n, |b, _| b.iter(|| fft.apply(&x, &mut y)));
        if n <= 5_000 {
            let dense = LiftedOperator::from_markov(rec.markov_blocks().unwrap(), Method::Dense).unwrap();
            group.bench_with_input(BenchmarkId::new("dense/G", n), &n, |b, _| b.iter(|| dense.apply(&x, &mut y)));
        }
    }
    group.finish();
}

criterion_group!(benches, operators);
criterion_main!(benches);
