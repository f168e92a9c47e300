//! The floor loops of `benches/floor.rs`, shared so that other benches can time the same loop
//! in their own run (every row then reads as a multiple of the floor measured beside it): the
//! plain state-space recursion
//!
//!     x(t+1) = A x(t) + B u(t),    y(t) = C x(t) + D u(t)
//!
//! written as tightly as Rust allows (fixed sizes, no bounds checks in the loop; separate multiply
//! and add, as the crate's kernels do: `f64::mul_add` without a compile-time FMA target is a
//! libm call), in two forms:
//!
//! * [`System::latency`]: one recursion; each sample waits for the previous state, so the time a
//!   sample is the latency of the dependent multiply-add chain (the floor of any single product G u);
//! * [`System::throughput`]: [`LANES`] independent recursions of the same system on different
//!   inputs, interleaved lane-innermost so that the compiler can keep them in SIMD registers; the
//!   time a sample a chain is the machine's throughput floor (what batching runs or chunks could
//!   reach).

// Not every bench that includes `common` uses every floor.
#![allow(dead_code)]
// Index loops over fixed-size matrices are the kernel being measured, written as the crate's are.
#![allow(clippy::needless_range_loop)]

use criterion::measurement::WallTime;
use criterion::{BenchmarkGroup, BenchmarkId};
use std::hint::black_box;

/// Independent recursions a throughput row runs side by side.
pub const LANES: usize = 8;

/// A stable system with fixed sizes: n states, m inputs, p outputs, entries from a small LCG.
pub struct System<const N: usize, const M: usize, const P: usize> {
    a: [[f64; N]; N],
    b: [[f64; M]; N],
    c: [[f64; N]; P],
    d: [[f64; M]; P],
}

pub fn lcg(state: &mut u64) -> f64 {
    *state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
    ((*state >> 11) as f64 / (1u64 << 53) as f64) - 0.5
}

impl<const N: usize, const M: usize, const P: usize> System<N, M, P> {
    pub fn new(seed: u64) -> Self {
        let mut s = seed;
        let mut a = [[0.0; N]; N];
        for (i, row) in a.iter_mut().enumerate() {
            for (j, v) in row.iter_mut().enumerate() {
                // Diagonally dominant with row sums below one: spectral radius < 1.
                *v = if i == j { 0.5 } else { 0.4 * lcg(&mut s) / N as f64 };
            }
        }
        let mut b = [[0.0; M]; N];
        b.iter_mut().flatten().for_each(|v| *v = lcg(&mut s));
        let mut c = [[0.0; N]; P];
        c.iter_mut().flatten().for_each(|v| *v = lcg(&mut s));
        let mut d = [[0.0; M]; P];
        d.iter_mut().flatten().for_each(|v| *v = lcg(&mut s));
        System { a, b, c, d }
    }

    /// The same system as the crate's plant (relative degree 0 when D ≠ 0), for the rows that
    /// time the crate's own recursion beside the floor.
    pub fn state_space(&self) -> poilc_rs::plant::StateSpace {
        let (a, b) = (self.a.concat(), self.b.concat());
        let (c, d) = (self.c.concat(), self.d.concat());
        poilc_rs::plant::StateSpace::new(&a, &b, &c, &d, M, None).unwrap()
    }

    /// One recursion over `u` (time-major, M a sample) into `y` (P a sample).
    #[inline(never)]
    pub fn latency(&self, u: &[f64], y: &mut [f64]) {
        let mut x = [0.0; N];
        for (ut, yt) in u.chunks_exact(M).zip(y.chunks_exact_mut(P)) {
            for (k, yk) in yt.iter_mut().enumerate() {
                let mut acc = 0.0;
                for i in 0..N {
                    acc += self.c[k][i] * x[i];
                }
                for j in 0..M {
                    acc += self.d[k][j] * ut[j];
                }
                *yk = acc;
            }
            let mut next = [0.0; N];
            for (i, ni) in next.iter_mut().enumerate() {
                let mut acc = 0.0;
                for j in 0..N {
                    acc += self.a[i][j] * x[j];
                }
                for j in 0..M {
                    acc += self.b[i][j] * ut[j];
                }
                *ni = acc;
            }
            x = next;
        }
    }

    /// `LANES` recursions side by side: `u` is sample-major then input then lane.
    #[inline(never)]
    pub fn throughput(&self, u: &[f64], y: &mut [f64]) {
        let mut x = [[0.0; LANES]; N];
        for (ut, yt) in u.chunks_exact(M * LANES).zip(y.chunks_exact_mut(P * LANES)) {
            for k in 0..P {
                let mut acc = [0.0; LANES];
                for i in 0..N {
                    for l in 0..LANES {
                        acc[l] += self.c[k][i] * x[i][l];
                    }
                }
                for j in 0..M {
                    for l in 0..LANES {
                        acc[l] += self.d[k][j] * ut[j * LANES + l];
                    }
                }
                yt[k * LANES..(k + 1) * LANES].copy_from_slice(&acc);
            }
            let mut next = [[0.0; LANES]; N];
            for (i, ni) in next.iter_mut().enumerate() {
                for j in 0..N {
                    for l in 0..LANES {
                        ni[l] += self.a[i][j] * x[j][l];
                    }
                }
                for j in 0..M {
                    for l in 0..LANES {
                        ni[l] += self.b[i][j] * ut[j * LANES + l];
                    }
                }
            }
            x = next;
        }
    }
}

/// `samples` inputs of one channel from the LCG, the floor rows' input.
pub fn inputs(samples: usize) -> Vec<f64> {
    let mut s = 1u64;
    (0..samples).map(|_| lcg(&mut s)).collect()
}

/// Adds `floor_latency_n2/{samples}` to `group`: one bare n = 2 recursion of `samples` samples (the
/// latency floor of `benches/floor.rs`, same system), to read the group's rows against.
pub fn bench_latency_n2(group: &mut BenchmarkGroup<'_, WallTime>, samples: usize) {
    let system = System::<2, 1, 1>::new(7 + 2);
    let u = inputs(samples);
    let mut y = vec![0.0; samples];
    group.bench_function(BenchmarkId::new("floor_latency_n2", samples), |bch| {
        bch.iter(|| system.latency(black_box(&u), black_box(&mut y)))
    });
}
