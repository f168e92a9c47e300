//! The forward recursion of [`super::realization`] for a time-invariant plant, with its
//! dependency chain broken (multi-chain recursion): a segment of S samples is cut into
//! [`CHUNKS`] chunks of L = ⌈S / CHUNKS⌉ samples (the last ones padded with zero inputs), and
//!
//! ```text
//! (C1)  z_c = Σ_(t < L) A^(L−1−t) B u_(cL+t)       chunk c's end state from the zero state
//!                                                  (chunk 0 from the segment's start state s_0),
//! (C2)  s_1 = z_0,   s_(c+1) = A^L s_c + z_c       the true start states, in sequence,
//! (C3)  s(cL+t+1) = A s(cL+t) + B u_(cL+t),        every chunk rerun from s_c, with the outputs
//!       Y_(cL+t) = D_l u_(cL+t) + C_l s(cL+t)      of eq. 12.
//! ```
//!
//! (C1) and (C3) run the chunks side by side, one chunk a SIMD lane, so that a sample costs
//! the machine's throughput instead of the latency of the dependent chain; (C2) is CHUNKS
//! small matrix-vector products. Each lane performs the recursion's own arithmetic (separate
//! multiply and add in the same order, [`flush_tiny`] on every state component, no fused
//! multiply-add on any dispatch path), so chunk 0 is bit for bit the sequential recursion and
//! the others differ from it by the rounding of A^L and of (C2): relative to Σ_k |g_(i−k)| |u_k|
//! a few hundred ulps at most for a well-conditioned A (the tests' bound). The result depends on
//! the horizon only (not on threads or the CPU). The closures see the inputs and the outputs in
//! increasing index order, as in the sequential recursion: the inputs are read into a buffer
//! first and the outputs handed over from one after (C3).
//!
//! Long horizons run as consecutive segments of at most `CHUNKS · CHUNK_MAX` samples (the
//! buffers stay in L1), each started from the previous one's final state.
//!
//! # Vectorisation
//!
//! The lane loops of (C1) and (C3) are compiled once a target by `multiversion` (AVX-512F,
//! AVX2, baseline x86-64 or any other architecture), picked at run time, as in
//! `crate::noise`. Each is written lane-outermost around the recursion's scalar body
//! (`lane_step`): LLVM vectorises that loop into one packed multiply or add a term of the
//! body, two zmm registers for the 16 lanes under AVX-512 (four ymm under AVX2), the state in
//! registers across samples, the coefficients broadcast once. Written lane-innermost, one loop
//! a term (the first version), the loops were unrolled first and SLP-vectorised across the
//! state rows instead: xmm registers of two rows, each lane's state broadcast from memory and
//! shuffles to transpose back, slower than the sequential recursion. No fused multiply-add:
//! it would shorten each lane's chain from mul–add–add to mul–fma–fma but make chunk 0 differ
//! from the sequential recursion and the result depend on the CPU (the AVX2 and baseline
//! paths perform the same operations in the same order, so all three agree bit for bit).
//! Chunks hold at most 64 samples so that the input and output buffers (16 KiB) stay in L1
//! (32 KiB here): at 128 (32 KiB) `perf` put the transposition of the inputs into lanes, a
//! strided store each, above (C1) and (C3) together. In the trial loop (session 15, the two
//! builds in one process, HSSV, N = 5000, 300 trials) 128 against 64 was the same: 8.93
//! against 8.98 ms for the adaptive law, 22.4 against 22.5 for Owens–Feng, 29.8 against 30.1
//! for the gradient law, so 64 stays.
//!
//! Run by [`super::LiftedRealization::stream_chunked`]: the trial loop's simulation of the
//! plant ([`Simulation`], `crate::trials`), the inverse model's G⁻¹ E_j there, the laws'
//! model products and a model-free law's experiments there, and the products called from
//! Python (`apply_chunked`, `apply_transpose_chunked`, through `crate::lifted::Products`); not
//! `apply`, whose bits the bounds' Lanczos runs depend on.
//!
//! # Measured
//!
//! `cargo bench --profile release --bench floor` (one run, medians, ns a sample; the machine
//! shared by other jobs, load 4.3–6.5 on 2 cores, so every row is 3–4× its idle time (the
//! n = 2 latency floor measured 2.8–3.9 ns on an idle day) and single rows vary by up to
//! ±50 %: read the ratios within a column of N). `stream` is the
//! sequential recursion of the products, `throughput` the floor's 8 chains a sample a chain:
//!
//! ```text
//!                    N = 300     1000     5000      10⁶
//! n = 2   latency      13.0     12.7     13.0     12.6
//!         stream       13.4     13.8     13.9     13.8
//!         chunked      14.8      8.1     10.1      8.7
//!         throughput    4.9      5.3      5.7      6.4
//! n = 4   latency      18.8     20.9     19.1     18.3
//!         stream       21.9     24.9     24.0     20.5
//!         chunked      18.5     12.3     14.4     14.9
//!         throughput   21.5     13.3     13.3     14.9
//! HSSV    stream       13.9     14.1     14.0     13.8
//! (n = 2) chunked      18.6     11.1      9.7      9.2
//! n = 4, m = p = 2 at N = 5000: latency 23.9, stream 30.6, chunked 24.0.
//! ```
//!
//! From N = 1000 on the chunked recursion is 1.3–2.0× faster than the sequential one and
//! 1.2–1.7× faster than the latency floor (which has no [`flush_tiny`]); at N = 300 the fixed
//! cost (A^L, the buffers, (C2)) makes it slower for n = 2. The first version (lane-innermost
//! loops, chunks of 256) was 1.2–2.4× slower than the latency floor at N = 5000. The
//! throughput floor's own loop (`benches/common/floor.rs`) is written lane-innermost as well,
//! and is no faster than the chunked recursion at n = 4: it is not yet the machine's floor.
//!
//! In the trial loop (session 15): trial 0 and every later trial simulate the plant with the
//! same recursion, chosen by [`Simulation`]; chunked, the update runs as the inputs are read
//! (C1's pass), and the measurement (d, the noise, r − y, ‖e‖²) in a pass of its own after
//! (C3). 300 adaptive-law trials on the HSSV at N = 5000: 14.2 → 6.7 ms (4.4 ns a sample a
//! trial), within rounding of the sequential run.

use super::realization::{dot, flush_tiny, Fixed, Input, Output};

/// Which recursion the trial loop simulates the plant with (eq. 12 of `crate::plant`).
///
/// The two agree within rounding (chunk 0 bit for bit; the other chunks, relative to
/// Σ_k |g_(i−k)| |u_k|, a few hundred ulps at most for a well-conditioned A: the tests of this
/// module). Whichever is chosen, a run's results depend on the horizon and the plant only,
/// never on the thread count or the CPU.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Simulation {
    /// Chunked from [`CHUNKED_MIN_SAMPLES`] samples on when the inputs are [`Inputs::Cheap`];
    /// sequential below (where the chunked recursion's fixed cost makes it slower) and for
    /// [`Inputs::Recursive`] inputs.
    #[default]
    Auto,
    /// The sequential recursion, at any horizon: the arithmetic the batched sweep's lanes
    /// compute, so a sweep row is its run with this recursion bit for bit.
    Sequential,
    /// The chunked recursion (C1)–(C3) at any horizon.
    Chunked,
}

/// What computes a simulation's inputs, for [`Simulation::Auto`]'s choice.
///
/// The sequential loop runs a recursion that computes the inputs side by side with the
/// plant's, and the chunked recursion separates the two (it reads a segment's inputs first).
/// Where that recursion is of the model's own order, the separation costs what the chunks
/// save: 300 trials on the HSSV at N = 5000, chunked against sequential, took 1.07× less
/// time for norm-optimal ILC's pulled forward sweep and 1.19× more for the inverse model's
/// recursion, against 2.2× less for the adaptive law's update and 1.3× less for a PD filter
/// law with a first-order Q. Those recursions are therefore chunked themselves wherever the
/// plant's simulation is, the law then writing its input ([`Inputs::Cheap`]): norm-optimal
/// ILC's two sweeps (`crate::norm_optimal::chunked`) and the inverse model's G⁻¹ E_j (eq. I3
/// of `crate::filters::inverse`); they stay pulled only where they cannot be chunked.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Inputs {
    /// Each entry computed on its own (an update U_j + β D, an input already written) or by
    /// a short filter (a filter law's L and Q).
    Cheap,
    /// Computed by a recursion of the model's order as they are read, where it cannot be
    /// chunked (norm-optimal ILC's pulled forward sweep for a time-varying model or Q D; the
    /// inverse model's streamed update under the sequential simulation).
    Recursive,
}

/// The horizon from which [`Simulation::Auto`] runs chunked. Measured on the HSSV model
/// (n = 2), 300 adaptive-law trials, ns a sample a trial (sequential against chunked): 14.3
/// against 15.1 at N = 300, 12.5 against 12.4 at 500, 10.6 against 9.5 at 1000, 10.3 against
/// 8.5 at 2000; so the crossover lies near 500 and 1000 leaves a margin for larger plants.
pub const CHUNKED_MIN_SAMPLES: usize = 1000;

impl Simulation {
    /// Whether a simulation over `samples` samples of `inputs` runs chunked (the plant
    /// permitting: a time-varying plant, n > 4, m > 2 or p > 2, or an A^L that overflows runs
    /// sequentially whatever is chosen).
    pub fn chunks(self, samples: usize, inputs: Inputs) -> bool {
        match self {
            Simulation::Auto => inputs == Inputs::Cheap && samples >= CHUNKED_MIN_SAMPLES,
            Simulation::Sequential => false,
            Simulation::Chunked => true,
        }
    }
}

/// Chunks a segment runs side by side: two AVX-512 vectors of f64 (four AVX2 ones), so that
/// two independent multiply-add chains hide each other's latency.
pub(crate) const CHUNKS: usize = 16;

/// The longest chunk of a segment (the input and output buffers then hold at most
/// CHUNKS · CHUNK_MAX · (m + p) values: 16 KiB for one input and one output, which stay in L1).
const CHUNK_MAX: usize = 64;

/// One value a lane.
pub(crate) type Lanes = [f64; CHUNKS];

/// A^e (K×K) by repeated squaring, the recursion's `dot` and [`flush_tiny`] on every entry.
fn power<const K: usize>(a: &[[f64; K]; K], mut e: usize) -> [[f64; K]; K] {
    let product = |x: &[[f64; K]; K], y: &[[f64; K]; K]| -> [[f64; K]; K] {
        std::array::from_fn(|r| {
            std::array::from_fn(|j| flush_tiny(dot(&x[r], &std::array::from_fn::<f64, K, _>(|k| y[k][j]))))
        })
    };
    let mut result: [[f64; K]; K] = std::array::from_fn(|r| std::array::from_fn(|j| f64::from(u8::from(r == j))));
    let mut base = *a;
    while e > 0 {
        if e & 1 == 1 {
            result = product(&result, &base);
        }
        e >>= 1;
        if e > 0 {
            base = product(&base, &base);
        }
    }
    result
}

/// One sample of every lane: the outputs into `y` (when given), then the state update, with
/// the arithmetic of the sequential recursion lane by lane. Written lane-outermost with the
/// recursion's scalar body inside: LLVM's loop vectoriser then turns the lane loop into one
/// packed operation a term (two zmm registers for 16 lanes under AVX-512, four ymm under
/// AVX2) and keeps the state in registers across samples. Lane-innermost loops a term (one
/// loop a product) were SLP-vectorised across the state rows instead, two lanes an xmm
/// register plus shuffles.
#[inline(always)]
#[allow(clippy::needless_range_loop)] // the lane and row index loops are the vectorised body
fn lane_step<const K: usize, const M: usize, const P: usize>(
    f: &Fixed<K, M, P>,
    x: &mut [Lanes; K],
    u: &[Lanes; M],
    y: Option<&mut [Lanes; P]>,
) {
    // Lane l's state and input, then its state update (the sequential recursion's own).
    let load = |x: &[Lanes; K], l: usize| -> ([f64; K], [f64; M]) {
        (std::array::from_fn(|r| x[r][l]), std::array::from_fn(|j| u[j][l]))
    };
    let update = |x: &mut [Lanes; K], l: usize, (xl, ul): ([f64; K], [f64; M])| {
        for r in 0..K {
            x[r][l] = flush_tiny(dot(&f.a[r], &xl) + dot(&f.b[r], &ul));
        }
    };
    match y {
        Some(y) => {
            for l in 0..CHUNKS {
                let (xl, ul) = load(x, l);
                for r in 0..P {
                    y[r][l] = dot(&f.d[r], &ul) + dot(&f.c[r], &xl);
                }
                update(x, l, (xl, ul));
            }
        }
        None => {
            for l in 0..CHUNKS {
                let v = load(x, l);
                update(x, l, v);
            }
        }
    }
}

/// (C1): the lanes' states after the samples of `u`.
#[multiversion::multiversion(targets("x86_64+avx512f+avx512dq+avx512vl", "x86_64+avx2"))]
fn end_states<const K: usize, const M: usize, const P: usize>(
    f: &Fixed<K, M, P>,
    x: &mut [Lanes; K],
    u: &[[Lanes; M]],
) {
    let mut s = *x;
    for ut in u {
        lane_step(f, &mut s, ut, None);
    }
    *x = s;
}

/// (C3): the lanes rerun over `u`, their outputs into `y`.
#[multiversion::multiversion(targets("x86_64+avx512f+avx512dq+avx512vl", "x86_64+avx2"))]
fn outputs<const K: usize, const M: usize, const P: usize>(
    f: &Fixed<K, M, P>,
    x: &mut [Lanes; K],
    u: &[[Lanes; M]],
    y: &mut [[Lanes; P]],
) {
    let mut s = *x;
    for (ut, yt) in u.iter().zip(y) {
        lane_step(f, &mut s, ut, Some(yt));
    }
    *x = s;
}

/// The A^L of a horizon's chunk lengths L ([`powers`]): segment sizes differ by at most one
/// sample, so chunk lengths take at most two values.
pub(crate) struct Powers<const K: usize>(Vec<(usize, [[f64; K]; K])>);

/// The segments of `len` samples: how many, and the longest one's samples.
fn segments(len: usize) -> (usize, usize) {
    let segments = len.div_ceil(CHUNKS * CHUNK_MAX);
    (segments, len.div_ceil(segments))
}

/// The samples of each segment of `len` samples, in order: ⌈len/segments⌉ first, then
/// ⌊len/segments⌋, adding up to `len`.
pub(crate) fn segment_lengths(len: usize) -> impl Iterator<Item = usize> {
    let (segments, _) = segments(len);
    (0..segments).map(move |segment| len / segments + usize::from(segment < len % segments))
}

/// The chunk length L of a segment of `samples` samples.
pub(crate) fn chunk(samples: usize) -> usize {
    samples.div_ceil(CHUNKS)
}

/// The powers A^L that (C2) needs over `len` ≥ 1 samples; `None` when one overflows (a plant
/// growing that fast runs sequentially: (C2) would turn 0 · ∞ into NaN).
pub(crate) fn powers<const K: usize, const M: usize, const P: usize>(
    f: &Fixed<K, M, P>,
    len: usize,
) -> Option<Powers<K>> {
    let (segments, longest) = segments(len);
    let mut powers: Vec<(usize, [[f64; K]; K])> = Vec::with_capacity(2);
    for samples in [longest, len / segments] {
        let l = chunk(samples);
        if samples > 0 && !powers.iter().any(|(e, _)| *e == l) {
            let p = power(&f.a, l);
            if !p.iter().flatten().all(|v| v.is_finite()) {
                return None;
            }
            powers.push((l, p));
        }
    }
    Some(Powers(powers))
}

/// The chunked forward recursion over `len` ≥ 1 samples from state `s` (left at the final
/// state) with the `powers` of `len`, same contract as [`super::LiftedRealization::stream`].
/// The closures are taken by value, so that what they capture stays in registers: behind a
/// reference that a fallback call also received, LLVM reloaded every captured value after
/// each store to the lane buffers.
#[inline(always)]
#[allow(clippy::needless_range_loop)] // index loops over chunks and samples read as (C1)–(C3)
pub(crate) fn forward<const K: usize, const M: usize, const P: usize>(
    f: &Fixed<K, M, P>,
    powers: &Powers<K>,
    s: &mut [f64; K],
    len: usize,
    mut input: impl Input,
    mut output: impl Output,
) {
    let capacity = chunk(segments(len).1);
    let mut u: Vec<[Lanes; M]> = vec![[[0.0; CHUNKS]; M]; capacity];
    let mut y: Vec<[Lanes; P]> = vec![[[0.0; CHUNKS]; P]; capacity];
    let mut start = 0usize;
    for samples in segment_lengths(len) {
        let l = chunk(samples);
        let a_l = &powers.0.iter().find(|(e, _)| *e == l).expect("computed by `powers`").1;
        let (u, y) = (&mut u[..l], &mut y[..l]);
        // The inputs in index order, into lane c = i / L, row t = i mod L (zero past the end).
        let mut k = start * M;
        for c in 0..CHUNKS {
            let (taken, padded) = u.split_at_mut(l.min(samples.saturating_sub(c * l)));
            for ut in taken {
                for uj in ut.iter_mut() {
                    uj[c] = input.input(k);
                    k += 1;
                }
            }
            padded.iter_mut().flatten().for_each(|uj| uj[c] = 0.0);
        }
        // (C1)
        let mut x: [Lanes; K] = std::array::from_fn(|r| std::array::from_fn(|c| if c == 0 { s[r] } else { 0.0 }));
        end_states(f, &mut x, u);
        // (C2)
        let mut starts = [[0.0; K]; CHUNKS];
        starts[0] = *s;
        for c in 1..CHUNKS {
            let z: [f64; K] = std::array::from_fn(|r| x[r][c - 1]);
            starts[c] =
                if c == 1 { z } else { std::array::from_fn(|r| flush_tiny(dot(&a_l[r], &starts[c - 1]) + z[r])) };
        }
        // (C3), stopping where the segment's last sample is to keep its final state.
        let mut x: [Lanes; K] = std::array::from_fn(|r| std::array::from_fn(|c| starts[c][r]));
        let last = (samples - 1) / l;
        let steps = samples - last * l;
        outputs(f, &mut x, &u[..steps], &mut y[..steps]);
        *s = std::array::from_fn(|r| x[r][last]);
        outputs(f, &mut x, &u[steps..], &mut y[steps..]);
        // The outputs in index order.
        let mut k = start * P;
        for c in 0..=last {
            for yt in &y[..l.min(samples - c * l)] {
                for yr in yt {
                    output.output(k, yr[c]);
                    k += 1;
                }
            }
        }
        start += samples;
    }
}

#[cfg(test)]
#[allow(clippy::needless_range_loop)] // index loops over samples and states read as the bounds
mod tests {
    use super::super::realization::forward_run;
    use super::super::{random_stable_mimo, StateSpace};
    use super::*;

    fn fixed<const K: usize, const M: usize, const P: usize>(plant: &StateSpace) -> Fixed<K, M, P> {
        Fixed::load(plant.lifted_realization().unwrap().at(0))
    }

    /// The sequential recursion's outputs and final state.
    fn sequential<const K: usize, const M: usize, const P: usize>(
        f: &Fixed<K, M, P>,
        s0: [f64; K],
        u: &[f64],
    ) -> (Vec<f64>, [f64; K]) {
        let (mut s, mut y) = (s0, vec![0.0; u.len() / M * P]);
        forward_run(&mut s, u.len() / M, |_| *f, |k| u[k], |k, v| y[k] = v);
        (y, s)
    }

    /// The chunked recursion's outputs and final state, checking that the closures see the
    /// indices in increasing order, each once.
    fn chunked<const K: usize, const M: usize, const P: usize>(
        f: &Fixed<K, M, P>,
        s0: [f64; K],
        u: &[f64],
    ) -> Option<(Vec<f64>, [f64; K])> {
        let (mut s, mut y) = (s0, Vec::new());
        let mut next_input = 0;
        let powers = powers(f, u.len() / M)?;
        forward(
            f,
            &powers,
            &mut s,
            u.len() / M,
            |k| {
                assert_eq!(k, next_input, "inputs out of order");
                next_input += 1;
                u[k]
            },
            |k, v| {
                assert_eq!(k, y.len(), "outputs out of order");
                y.push(v);
            },
        );
        assert_eq!((next_input, y.len()), (u.len(), u.len() / M * P));
        Some((y, s))
    }

    /// |y|'s scale entry by entry: Σ_k |g_(i−k)| |u_k| + Σ_j |C_l A^i e_j| |s0_j| (the
    /// magnitudes the rounding errors of any evaluation of y are relative to), and the final
    /// state's: max_r (Σ_k |A^(N−1−k) B| |u_k| + |A^N| |s0|)_r.
    fn scale<const K: usize, const M: usize, const P: usize>(
        f: &Fixed<K, M, P>,
        s0: [f64; K],
        u: &[f64],
    ) -> (Vec<f64>, f64) {
        let n = u.len() / M;
        let mut scale = vec![0.0; n * P];
        for c in 0..M {
            let mut impulse = vec![0.0; n * M];
            impulse[c] = 1.0;
            let (g, _) = sequential(f, [0.0; K], &impulse);
            for k in 0..n {
                for i in k..n {
                    for r in 0..P {
                        scale[i * P + r] += g[(i - k) * P + r].abs() * u[k * M + c].abs();
                    }
                }
            }
        }
        for j in 0..K {
            let mut e = [0.0; K];
            e[j] = 1.0;
            let (h, _) = sequential(f, e, &vec![0.0; n * M]);
            scale.iter_mut().zip(&h).for_each(|(s, h)| *s += h.abs() * s0[j].abs());
        }
        // w = A^k [B | s0], k = 0 … N: the state's terms.
        let mut w: Vec<[f64; K]> = (0..M).map(|c| std::array::from_fn(|r| f.b[r][c])).collect();
        w.push(s0);
        let mut state = [0.0; K];
        for k in (0..n).rev() {
            for (c, wc) in w[..M].iter().enumerate() {
                state.iter_mut().zip(wc).for_each(|(s, v)| *s += v.abs() * u[k * M + c].abs());
            }
            w.iter_mut().for_each(|v| *v = std::array::from_fn(|r| dot(&f.a[r], v)));
        }
        state.iter_mut().zip(&w[M]).for_each(|(s, v)| *s += v.abs());
        (scale, state.iter().fold(0.0, |a: f64, b| a.max(*b)))
    }

    /// Chunked against sequential: chunk 0 bit for bit, every entry within `ulps` · ε of its
    /// scale, the final state likewise; returns the largest error in units of ε · scale.
    fn compare<const K: usize, const M: usize, const P: usize>(
        plant: &StateSpace,
        s0: [f64; K],
        samples: usize,
        seed: u64,
        ulps: f64,
    ) -> f64 {
        let f = fixed::<K, M, P>(plant);
        let mut next = super::super::test_rng(seed);
        let u: Vec<f64> = (0..samples * M).map(|_| next()).collect();
        let (want, want_s) = sequential(&f, s0, &u);
        let (got, got_s) = chunked(&f, s0, &u).expect("A^L is finite");
        let (mut scale, mut state_scale) = scale(&f, s0, &u);
        // The rounding each evaluation commits in the states, propagated by the free response
        // h_j(t) = C_l A^t e_j: the sequential recursion's |A| |s(k)| + |B| |u_k| at every step
        // k, and (C2)'s, whose A^L rounds each entry by ε relative to |A^⌈L/2⌉| |A^⌊L/2⌋| at
        // each of its log₂ L squarings, at every chunk start s(cL) (taken from |s(cL − L)|).
        let mut states = vec![s0];
        for k in 0..samples {
            let x = states[k];
            let ut: [f64; M] = std::array::from_fn(|j| u[k * M + j]);
            states.push(std::array::from_fn(|r| dot(&f.a[r], &x) + dot(&f.b[r], &ut)));
        }
        let free: Vec<Vec<f64>> = (0..K)
            .map(|j| {
                let mut e = [0.0; K];
                e[j] = 1.0;
                sequential(&f, e, &vec![0.0; samples * M]).0
            })
            .collect();
        let propagate = |scale: &mut [f64], from: usize, w: [f64; K], end: usize| {
            for i in from..end {
                for r in 0..P {
                    scale[i * P + r] += (0..K).map(|j| free[j][(i - from) * P + r].abs() * w[j]).sum::<f64>();
                }
            }
        };
        for k in 0..samples {
            let w = std::array::from_fn(|r| {
                (0..K).map(|j| f.a[r][j].abs() * states[k][j].abs()).sum::<f64>()
                    + (0..M).map(|j| f.b[r][j].abs() * u[k * M + j].abs()).sum::<f64>()
            });
            propagate(&mut scale, k + 1, w, samples);
        }
        let abs = |x: [[f64; K]; K]| x.map(|row| row.map(f64::abs));
        let segments = samples.div_ceil(CHUNKS * CHUNK_MAX);
        let mut first = 0;
        for segment in 0..segments {
            let size = samples / segments + usize::from(segment < samples % segments);
            let l = size.div_ceil(CHUNKS);
            let (high, low) = (abs(power(&f.a, l.div_ceil(2))), abs(power(&f.a, l / 2)));
            let squarings = (usize::BITS - l.leading_zeros()) as f64;
            for c in 2..CHUNKS {
                let start = first + c * l;
                if start >= first + size {
                    break;
                }
                let previous = states[start - l].map(f64::abs);
                let q: [f64; K] = std::array::from_fn(|r| {
                    squarings
                        * (0..K).map(|j| high[r][j] * (0..K).map(|k| low[j][k] * previous[k]).sum::<f64>()).sum::<f64>()
                });
                propagate(&mut scale, start, q, first + size);
                state_scale += q.iter().fold(0.0, |a: f64, b| a.max(*b));
            }
            first += size;
        }
        state_scale += states.iter().flatten().fold(0.0, |a: f64, b| a.max(b.abs()));
        let first_chunk = samples.div_ceil(samples.div_ceil(CHUNKS * CHUNK_MAX)).div_ceil(CHUNKS);
        assert_eq!(got[..first_chunk * P], want[..first_chunk * P], "chunk 0 is the sequential recursion");
        let mut worst = 0.0f64;
        for (i, ((g, w), s)) in got.iter().zip(&want).zip(&scale).enumerate() {
            let err = (g - w).abs() / (f64::EPSILON * s.max(f64::MIN_POSITIVE));
            assert!(err <= ulps, "N = {samples}, entry {i}: {g} vs {w}, {err:.1} ε of its scale {s:e}");
            worst = worst.max(err);
        }
        for (g, w) in got_s.iter().zip(&want_s) {
            let err = (g - w).abs() / (f64::EPSILON * state_scale);
            assert!(err <= ulps, "N = {samples}, final state: {g} vs {w}, {err:.1} ε of {state_scale:e}");
        }
        worst
    }

    /// A lightly damped resonance sampled fast, as the HSSV model: poles 0.9995 e^(±0.02i)
    /// (stable, g_k decays over ~2000 samples).
    fn resonance() -> StateSpace {
        let (r, w) = (0.9995f64, 0.02f64);
        let a = [2.0 * r * w.cos(), -r * r, 1.0, 0.0];
        StateSpace::siso(&a, &[1.0, 0.0], &[0.0, 1e-3], 0.0, None).unwrap()
    }

    /// Unstable but bounded over the horizons tested: poles 1.0003 e^(±0.05i) (|A^N| ≈ 20 at
    /// N = 10⁴), and an undamped oscillator (|λ| = 1).
    fn growing(radius: f64) -> StateSpace {
        let w = 0.05f64;
        let a = [2.0 * radius * w.cos(), -radius * radius, 1.0, 0.0];
        StateSpace::siso(&a, &[1.0, 0.0], &[0.5, 0.25], 0.1, None).unwrap()
    }

    // The bound, in ε of the scale of `compare` (the magnitudes each evaluation's rounding
    // errors are made of, propagated to the outputs): a K-term dot product rounds by K ε, and
    // the two evaluations' errors add; 64 ε leaves room for the products' accumulation over
    // chunks; the measured worst is printed (`--nocapture`).
    const ULPS: f64 = 64.0;

    #[test]
    fn chunked_recursion_matches_the_sequential_one_within_rounding() {
        let cases: [(&str, StateSpace); 4] = [
            ("random n = 2", random_stable_mimo(2, 1, 1, 3, false)),
            ("resonance", resonance()),
            ("growing", growing(1.0003)),
            ("oscillator", growing(1.0)),
        ];
        for (name, plant) in &cases {
            // Not multiples of the chunk count, one segment (1024 = 16 · 64) and several.
            for (samples, seed) in [(1024, 1), (1037, 2), (4096, 3), (5000, 4), (10_007, 5)] {
                let worst = compare::<2, 1, 1>(plant, [0.0; 2], samples, seed, ULPS);
                let from_x0 = compare::<2, 1, 1>(plant, [0.3, -0.7], samples, seed, ULPS);
                println!("{name}, N = {samples}: worst {worst:.2} ε, from x0 {from_x0:.2} ε");
            }
        }
        for (k, plant) in [(1, random_stable_mimo(1, 1, 1, 7, true)), (3, random_stable_mimo(3, 1, 1, 8, false))] {
            let worst = match k {
                1 => compare::<1, 1, 1>(&plant, [0.5], 3001, 9, ULPS),
                _ => compare::<3, 1, 1>(&plant, [0.5, 0.1, -0.2], 3001, 9, ULPS),
            };
            println!("n = {k}: worst {worst:.2} ε");
        }
        let worst = compare::<4, 1, 1>(&random_stable_mimo(4, 1, 1, 11, true), [0.0; 4], 4099, 12, ULPS);
        println!("n = 4: worst {worst:.2} ε");
        for (seed, samples) in [(13, 2048), (14, 5001)] {
            let worst = compare::<2, 2, 2>(&random_stable_mimo(2, 2, 2, seed, true), [0.1, 0.2], samples, seed, ULPS);
            let worst4 = compare::<4, 2, 2>(&random_stable_mimo(4, 2, 2, seed, false), [0.0; 4], samples, seed, ULPS);
            println!("MIMO 2×2, N = {samples}: n = 2 worst {worst:.2} ε, n = 4 worst {worst4:.2} ε");
        }
    }

    #[test]
    fn chunked_products_are_the_sequential_ones_within_rounding() {
        // G x and Gᵀ x (the reversed transposed system) against `apply` and `apply_transpose`,
        // entry by entry within ULPS ε of Σ_j |G_ij| |x_j| (|G| from the Markov parameters):
        // SISO, square and non-square MIMO (the last runs the dynamic kernel), one segment and
        // several; a time-varying plant runs the sequential products bit for bit.
        let mut differs = false;
        let cases = [(2, 1, 1, 21), (4, 1, 1, 22), (2, 2, 2, 23), (3, 1, 2, 24)];
        for (n, m, p, seed) in cases {
            let realization = random_stable_mimo(n, m, p, seed, true).lifted_realization().unwrap();
            for len in [700, 3001] {
                let g = realization.markov_parameters(len).unwrap(); // blocks p×m, lag-major
                let mut next = crate::plant::test_rng(seed + len as u64);
                for transpose in [false, true] {
                    let (rows, cols) = if transpose { (len * m, len * p) } else { (len * p, len * m) };
                    let x: Vec<f64> = (0..cols).map(|_| next()).collect();
                    let (mut sequential, mut chunked) = (vec![0.0; rows], vec![0.0; rows]);
                    if transpose {
                        realization.apply_transpose(&x, &mut sequential);
                        realization.apply_transpose_chunked(&x, &mut chunked);
                    } else {
                        realization.apply(&x, &mut sequential);
                        realization.apply_chunked(&x, &mut chunked);
                    }
                    // |G|_(i r),(j c) = |g_(i−j)|_(r c): row (sample i, channel r) of G or of Gᵀ.
                    let entry = |lag: usize, r: usize, c: usize| g[lag * p * m + r * m + c].abs();
                    for (row, (a, b)) in sequential.iter().zip(&chunked).enumerate() {
                        let scale: f64 = if transpose {
                            let (i, c) = (row / m, row % m);
                            (i..len).map(|j| (0..p).map(|r| entry(j - i, r, c) * x[j * p + r].abs()).sum::<f64>()).sum()
                        } else {
                            let (i, r) = (row / p, row % p);
                            (0..=i).map(|j| (0..m).map(|c| entry(i - j, r, c) * x[j * m + c].abs()).sum::<f64>()).sum()
                        };
                        let case = format!("n = {n}, {p}×{m}, N = {len}, transpose {transpose}, row {row}");
                        assert!((a - b).abs() <= ULPS * f64::EPSILON * scale, "{case}: {a} against {b}");
                    }
                    differs |= sequential != chunked;
                }
            }
        }
        assert!(differs, "the chunked products reproduced the sequential ones bit for bit everywhere");
        let varying = crate::plant::TimeVaryingStateSpace::random_stable(2, 1, 1, 1500, 25);
        let realization = varying.lifted_realization().unwrap();
        let len = realization.horizon().unwrap();
        let x: Vec<f64> = (0..len).map(|i| (i as f64 * 0.1).sin()).collect();
        let (mut sequential, mut chunked) = (vec![0.0; len], vec![0.0; len]);
        realization.apply_transpose(&x, &mut sequential);
        realization.apply_transpose_chunked(&x, &mut chunked);
        assert_eq!(sequential, chunked);
    }

    #[test]
    fn short_horizons_pad_the_last_chunks() {
        // Fewer samples than chunks, and lengths that leave whole chunks empty: the padding
        // must neither reach the outputs nor the final state.
        let plant = random_stable_mimo(2, 1, 1, 21, true);
        for samples in [1, 2, 15, 16, 17, 31, 33, 100, 255] {
            compare::<2, 1, 1>(&plant, [0.25, -0.5], samples, samples as u64, ULPS);
        }
    }

    #[test]
    fn a_plant_whose_power_overflows_runs_sequentially() {
        // A^L overflows (L = 63 here, two segments of 1000 samples; 1e6^63 > f64::MAX): (C2)
        // would make NaN of 0 · ∞ (a zero state before the input starts).
        let plant = StateSpace::siso(&[1e6], &[1.0], &[1.0], 0.0, None).unwrap();
        let f = fixed::<1, 1, 1>(&plant);
        let mut u = vec![0.0; 2000];
        u[1990] = 1.0;
        assert!(chunked(&f, [0.0], &u).is_none());
        let r = plant.lifted_realization().unwrap();
        let (mut y, mut s) = (vec![0.0; 2000], vec![0.0]);
        r.stream_chunked(&mut s, 2000, |k| u[k], |k, v| y[k] = v);
        assert_eq!(y, sequential(&f, [0.0], &u).0);
        assert!(y[..1990].iter().all(|v| *v == 0.0) && y[1990] == 1.0 && y[1999].is_finite());
    }

    #[test]
    fn stream_chunked_runs_the_chunked_recursion() {
        let plant = resonance();
        let (r, f) = (plant.lifted_realization().unwrap(), fixed::<2, 1, 1>(&plant));
        let u: Vec<f64> = (0..5000).map(|i| (i as f64 * 0.01).sin()).collect();
        let (mut y, mut s) = (vec![0.0; 5000], vec![0.0; 2]);
        r.stream_chunked(&mut s, 5000, |k| u[k], |k, v| y[k] = v);
        let want = chunked(&f, [0.0; 2], &u).unwrap();
        assert_eq!((y, s), (want.0, want.1.to_vec()));
        // The default stream stays the sequential recursion, bit for bit.
        let mut y = vec![0.0; 5000];
        r.apply(&u, &mut y);
        assert_eq!(y, sequential(&f, [0.0; 2], &u).0);
    }

    #[test]
    fn decaying_chunks_flush_to_zero() {
        // g_k = 0.5^k: the start states of (C2) pass below STATE_FLUSH and must be zero, never
        // subnormal, as in the sequential recursion.
        let plant = StateSpace::siso(&[0.5], &[1.0], &[1.0], 0.0, None).unwrap();
        let f = fixed::<1, 1, 1>(&plant);
        let mut u = vec![0.0; 40_000];
        u[0] = 1.0;
        let (y, s) = chunked(&f, [0.0], &u).unwrap();
        assert!(y.iter().all(|v| *v == 0.0 || v.is_normal()) && s == [0.0]);
        assert_eq!(y[..1100], sequential(&f, [0.0], &u).0[..1100]);
    }

    #[test]
    fn powers_are_repeated_products() {
        let a = [[0.9, 0.1], [-0.2, 0.8]];
        let mut want = [[1.0, 0.0], [0.0, 1.0]];
        for e in 0..40 {
            let got = power(&a, e);
            for (g, w) in got.iter().flatten().zip(want.iter().flatten()) {
                assert!((g - w).abs() <= 8.0 * f64::EPSILON, "A^{e}: {g} vs {w}");
            }
            want = std::array::from_fn(|r| std::array::from_fn(|j| a[r][0] * want[0][j] + a[r][1] * want[1][j]));
        }
    }
}
