//! The floors every other row is judged against ([`common::floor`]): the plain dependent
//! state-space recursion (`latency/…`, the floor of any single product G u) and
//! [`common::floor::LANES`] independent chains of it (`throughput/…`, what batching runs or
//! chunks could reach), for n = 2, 4, 8 (single input, single output) and a 2-input 2-output
//! plant of order 4, at N = 5000, and the crate's own recursion on the same systems
//! (`chunked/…`: `LiftedRealization::stream_chunked`, the chain broken into 16 chunks run side
//! by side). Criterion reports elements = samples (× chains), so its
//! throughput line reads as samples a second. Run: `cargo bench --bench floor`
//! (`benches/compare.py --rows floor` runs it and prints ns a sample beside its own rows).

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use std::hint::black_box;

#[allow(dead_code)] // the HSSV plant is for the other benches
mod common;

use common::floor::{lcg, System, LANES};

const SAMPLES: usize = 5000;

fn bench_system<const N: usize, const M: usize, const P: usize>(c: &mut Criterion, name: &str) {
    let system = System::<N, M, P>::new(7 + N as u64);
    let mut s = 1u64;
    let u: Vec<f64> = (0..SAMPLES * M * LANES).map(|_| lcg(&mut s)).collect();
    let mut y = vec![0.0; SAMPLES * P * LANES];

    // The two forms compute the same thing: lane 3 of the batch is one recursion on its input.
    let lane = 3;
    let u_lane: Vec<f64> = (0..SAMPLES * M).map(|k| u[(k / M) * M * LANES + (k % M) * LANES + lane]).collect();
    let mut y_lane = vec![0.0; SAMPLES * P];
    system.latency(&u_lane, &mut y_lane);
    system.throughput(&u, &mut y);
    for (k, v) in y_lane.iter().enumerate() {
        let batched = y[(k / P) * P * LANES + (k % P) * LANES + lane];
        assert!(v == &batched && v.is_finite(), "floor/{name}: the batched recursion disagrees at {k}");
    }

    let mut group = c.benchmark_group("floor/latency");
    group.throughput(Throughput::Elements(SAMPLES as u64));
    group.bench_function(BenchmarkId::new(name, SAMPLES), |bch| {
        bch.iter(|| system.latency(black_box(&u[..SAMPLES * M]), black_box(&mut y[..SAMPLES * P])))
    });
    group.finish();

    // The crate's chunked recursion on the same system (`LiftedRealization::stream_chunked`: the
    // chunks side by side, eq. C1–C3 of the crate's plant::chunked), to read against both floors.
    let realization = system.state_space().lifted_realization().unwrap();
    let mut state = vec![0.0; N];
    let mut y_stream = vec![0.0; SAMPLES * P];
    let mut group = c.benchmark_group("floor/chunked");
    group.throughput(Throughput::Elements(SAMPLES as u64));
    group.bench_function(BenchmarkId::new(name, SAMPLES), |bch| {
        bch.iter(|| {
            state.fill(0.0);
            let u = black_box(&u_lane);
            realization.stream_chunked(&mut state, SAMPLES, |k| u[k], |k, v| y_stream[k] = v);
            black_box(&mut y_stream);
        })
    });
    group.finish();

    let mut group = c.benchmark_group("floor/throughput");
    group.throughput(Throughput::Elements((SAMPLES * LANES) as u64));
    group.bench_function(BenchmarkId::new(format!("{name}x{LANES}"), SAMPLES), |bch| {
        bch.iter(|| system.throughput(black_box(&u), black_box(&mut y)))
    });
    group.finish();
}

fn floors(c: &mut Criterion) {
    bench_system::<2, 1, 1>(c, "n2");
    bench_system::<4, 1, 1>(c, "n4");
    bench_system::<8, 1, 1>(c, "n8");
    bench_system::<4, 2, 2>(c, "n4_mimo2x2");
}

criterion_group!(benches, floors);
criterion_main!(benches);
