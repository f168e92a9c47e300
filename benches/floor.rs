//! The floors every other row is judged against ([`common::floor`]): the plain dependent
//! state-space recursion (`latency/…`, the floor of any single product G u) and
//! [`common::floor::LANES`] independent chains of it (`throughput/…`, what batching runs or
//! chunks could reach), for n = 2, 4, 8 (single input, single output) and a 2-input 2-output
//! plant of order 4, at N = 5000 (n = 2 and 4 also at N = 300, 1000 and 10⁶), beside the crate's own
//! recursions on the same systems and on the HSSV model: `stream/…` (the sequential
//! `LiftedRealization::stream`, what the products run) and `chunked/…`
//! (`LiftedRealization::stream_chunked`, the chain broken into 16 chunks run side by side, eq.
//! C1–C3 of the crate's plant::chunked). Criterion reports elements = samples (× chains), so
//! its throughput line reads as samples a second. Run: `cargo bench --bench floor`
//! (`benches/compare.py --rows floor` runs it and prints ns a sample beside its own rows).

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use std::hint::black_box;

#[allow(dead_code)] // the other benches' helpers
mod common;

use common::floor::{lcg, System, LANES};

/// The crate's sequential (`stream/…`) and chunked (`chunked/…`) recursions on `plant` over
/// `u` (one input channel a sample), from the zero state, each into its own output.
fn bench_crate(c: &mut Criterion, name: &str, plant: &poilc_rs::plant::StateSpace, u: &[f64]) {
    let realization = plant.lifted_realization().unwrap();
    let (n, m, p) = (plant.order(), plant.inputs(), plant.outputs());
    let samples = u.len() / m;
    let mut state = vec![0.0; n];
    let mut y = vec![0.0; samples * p];
    for (kind, chunked) in [("stream", false), ("chunked", true)] {
        let mut group = c.benchmark_group(format!("floor/{kind}"));
        group.throughput(Throughput::Elements(samples as u64));
        group.bench_function(BenchmarkId::new(name, samples), |bch| {
            bch.iter(|| {
                state.fill(0.0);
                let (u, y) = (black_box(u), black_box(&mut y));
                if chunked {
                    realization.stream_chunked(&mut state, samples, |k| u[k], |k, v| y[k] = v);
                } else {
                    realization.stream(&mut state, samples, |k| u[k], |k, v| y[k] = v);
                }
            })
        });
        group.finish();
    }
}

fn bench_system<const N: usize, const M: usize, const P: usize>(c: &mut Criterion, name: &str, samples: usize) {
    let system = System::<N, M, P>::new(7 + N as u64);
    let mut s = 1u64;
    let u: Vec<f64> = (0..samples * M * LANES).map(|_| lcg(&mut s)).collect();
    let mut y = vec![0.0; samples * P * LANES];

    // The two forms compute the same thing: lane 3 of the batch is one recursion on its input.
    let lane = 3;
    let u_lane: Vec<f64> = (0..samples * M).map(|k| u[(k / M) * M * LANES + (k % M) * LANES + lane]).collect();
    let mut y_lane = vec![0.0; samples * P];
    system.latency(&u_lane, &mut y_lane);
    system.throughput(&u, &mut y);
    for (k, v) in y_lane.iter().enumerate() {
        let batched = y[(k / P) * P * LANES + (k % P) * LANES + lane];
        assert!(v == &batched && v.is_finite(), "floor/{name}: the batched recursion disagrees at {k}");
    }

    let mut group = c.benchmark_group("floor/latency");
    group.throughput(Throughput::Elements(samples as u64));
    group.bench_function(BenchmarkId::new(name, samples), |bch| {
        bch.iter(|| system.latency(black_box(&u[..samples * M]), black_box(&mut y[..samples * P])))
    });
    group.finish();

    // The crate's recursions on the same system, to read against both floors.
    bench_crate(c, name, &system.state_space(), &u_lane);

    let mut group = c.benchmark_group("floor/throughput");
    group.throughput(Throughput::Elements((samples * LANES) as u64));
    group.bench_function(BenchmarkId::new(format!("{name}x{LANES}"), samples), |bch| {
        bch.iter(|| system.throughput(black_box(&u), black_box(&mut y)))
    });
    group.finish();
}

fn floors(c: &mut Criterion) {
    for samples in [300, 1000, 5000, 1_000_000] {
        bench_system::<2, 1, 1>(c, "n2", samples);
        bench_system::<4, 1, 1>(c, "n4", samples);
        // The HSSV model (n = 2) in the crate's recursions: the row the products run.
        bench_crate(c, "hssv", &common::hssv(false), &common::floor::inputs(samples));
        if samples == 5000 {
            bench_system::<8, 1, 1>(c, "n8", samples);
            bench_system::<4, 2, 2>(c, "n4_mimo2x2", samples);
        }
    }
}

criterion_group!(benches, floors);
criterion_main!(benches);
