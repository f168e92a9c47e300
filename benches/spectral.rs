//! Spectral bounds of the two HSSV models ([`common::hssv`]) at N = 1000 … 10⁶, matrix-free,
//! and one inertia count of G + Gᵀ − σI each way (state space, O(N); Levinson, O(N²)), and the
//! state-space count's Laguerre sums (the same sweep in σ-derivative arithmetic, below the
//! spectrum so that it runs the whole horizon). Run: `cargo bench --bench spectral`.

use std::time::Instant;

use criterion::{criterion_group, criterion_main, Criterion};
use poilc_rs::spectral::inertia::InertiaCount;
use poilc_rs::spectral::{
    spectral_bounds, CountedMatrix, SpectralMethod, SpectralOptions, StateSpaceCount, ToeplitzCount,
};
use poilc_rs::{LiftedOperator, LinearOperator};

mod common;

fn counts(c: &mut Criterion) {
    let plant = common::hssv(false);
    for n in [1000usize, 5000, 20_000] {
        let op = LiftedOperator::from_plant(&plant, n).unwrap();
        let g = op.markov_blocks().unwrap();
        let t: Vec<f64> = std::iter::once(2.0 * g[0]).chain(g[1..].iter().copied()).collect();
        let realization = op.realization().unwrap();
        let mut group = c.benchmark_group(format!("inertia_count/N={n}"));
        group.sample_size(10);
        let mut sym = StateSpaceCount::new(realization, g, CountedMatrix::SymmetricPart).unwrap();
        group.bench_function("state_space_symmetric", |b| b.iter(|| sym.count(0.5).unwrap()));
        // λ_min(G + Gᵀ) = 0.60 and S² = 4.5e4 (N ≥ 1000): these shifts lie below the spectra.
        assert!(sym.laguerre_sums(0.5).is_some() && sym.count(0.5).unwrap().negative == 0);
        group.bench_function("state_space_symmetric_laguerre", |b| b.iter(|| sym.laguerre_sums(0.5).unwrap()));
        let mut gram = StateSpaceCount::new(realization, g, CountedMatrix::NegatedGram).unwrap();
        group.bench_function("state_space_singular_values", |b| b.iter(|| gram.count(-4.0e4).unwrap()));
        assert!(gram.laguerre_sums(-5.0e4).is_some());
        group
            .bench_function("state_space_singular_values_laguerre", |b| b.iter(|| gram.laguerre_sums(-5.0e4).unwrap()));
        let mut levinson = ToeplitzCount::new(&t).unwrap();
        group.bench_function("levinson", |b| b.iter(|| levinson.count(0.5).unwrap()));
        group.finish();
    }
}

fn bench(c: &mut Criterion) {
    for (name, pc) in [("physical", false), ("paper-consistent", true)] {
        let plant = common::hssv(pc);
        for n in [1000usize, 5000, 20_000, 100_000, 1_000_000] {
            let op = LiftedOperator::from_plant(&plant, n).unwrap();
            let options = SpectralOptions { method: SpectralMethod::MatrixFree, ..Default::default() };
            let t = Instant::now();
            let r = spectral_bounds(&op, &options).unwrap();
            eprintln!("{name} N={n}: {:.3} s, {r:?}", t.elapsed().as_secs_f64());
            if n > 10_000 {
                continue; // one timed run above: a criterion series would take minutes
            }
            let mut group = c.benchmark_group(format!("spectral_bounds/{name}"));
            group.sample_size(10);
            group.bench_function(format!("N={n}"), |bch| bch.iter(|| spectral_bounds(&op, &options).unwrap()));
            group.finish();
        }
    }
}

/// A certified MIMO 2×2 and a time-varying bound (S² and λ(G + Gᵀ)) at N = 5000 against the
/// SISO plant of the same order (4 states, state-space counts).
fn block(c: &mut Criterion) {
    use poilc_rs::plant::{Dimensions, StateSpace, TimeVaryingStateSpace};
    use poilc_rs::Method;
    let n = 5000;
    let a = [0.9, 0.2, 0.0, 0.0, -0.2, 0.9, 0.0, 0.0, 0.0, 0.0, 0.7, 0.3, 0.0, 0.0, -0.3, 0.7];
    let siso = StateSpace::siso(&a, &[0.0, 1.0, 0.0, 1.0], &[1.0, 0.0, 0.5, 0.0], 0.0, None).unwrap();
    let b2 = [0.0, 0.0, 1.0, 0.2, 0.0, 0.0, 0.3, 1.0];
    let c2 = [1.0, 0.0, 0.2, 0.0, 0.1, 0.0, 1.0, 0.0];
    let mimo = StateSpace::new(&a, &b2, &c2, &[0.0; 4], 2, None).unwrap();
    let samples = n + 1;
    let mut at = Vec::new();
    for t in 0..samples {
        let w = 1.0 + 0.05 * (t as f64 * 0.01).sin();
        at.extend(a.iter().map(|v| v * w.min(1.04)));
    }
    let bt: Vec<f64> = (0..samples).flat_map(|_| b2).collect();
    let ct: Vec<f64> = (0..samples).flat_map(|_| c2).collect();
    let dims = Dimensions { states: 4, inputs: 2, outputs: 2 };
    let ltv = TimeVaryingStateSpace::new(dims, &at, &bt, &ct, &vec![0.0; samples * 4], None).unwrap();
    let ops = [
        ("siso", LiftedOperator::from_plant(&siso, n).unwrap()),
        ("mimo_2x2", LiftedOperator::from_plant(&mimo, n).unwrap()),
        ("ltv_2x2", LiftedOperator::from_time_varying(&ltv, Method::Recursion).unwrap()),
    ];
    let options = SpectralOptions { method: SpectralMethod::MatrixFree, ..Default::default() };
    let mut group = c.benchmark_group("spectral_bounds/block/N=5000");
    group.sample_size(10);
    for (name, op) in &ops {
        let r = spectral_bounds(op, &options).unwrap();
        eprintln!("{name}: {r:?}");
        group.bench_function(*name, |bch| bch.iter(|| spectral_bounds(op, &options).unwrap()));
    }
    group.finish();
}

criterion_group!(benches, counts, bench, block);
criterion_main!(benches);
