//! The two sweeps of the norm-optimal update (N10) with their dependency chains broken, as
//! `crate::plant`'s chunked recursion breaks the plant's: the steps whose gains are stored
//! (i ≥ `first_varying`, every step of a horizon shorter than the Riccati map's fixed point)
//! are cut into the segments and chunks of that recursion, the chunks of a segment run side
//! by side, one a SIMD lane, each from a zero costate or state, and each chunk's result is
//! then corrected by the true value at its boundary. The gains differ from step to step, so
//! the corrections are precomputed from them once per run ([`ChunkedSweeps::new`]), not per
//! trial.
//!
//! # The backward sweep
//!
//! p_i = A_cl,iᵀ p_(i+1) + c_i with c_i = (Q C_cl,i)ᵀ r_i − K_iᵀ β_i and
//! f_i = H_i⁻¹ (h⁰_i + Bᵀ p_(i+1)), h⁰_i = (Q D)ᵀ r_i + β_i (N7, N10). A chunk of samples
//! [a, b), run from p̃_b = 0, gives p̃_i and f̃_i; with the true p_b,
//!
//! ```text
//! (S1)  p_i = p̃_i + Φ_i p_b,         Φ_i = A_cl,iᵀ A_cl,(i+1)ᵀ ⋯ A_cl,(b−1)ᵀ,  Φ_b = I,
//! (S2)  f_i = f̃_i + W_i p_b,         W_i = H_i⁻¹ Bᵀ Φ_(i+1)   (m×n),
//! (S3)  p_a = p̃_a + Φ_a p_b          the chunks' boundaries in sequence, from p_N = 0.
//! ```
//!
//! # The forward sweep
//!
//! s(i+1) = A_cl,i s(i) + B f_i, Δ_i = f_i − K_i s(i) (N9, N10). A chunk [a, b) run from
//! s̃(a) = 0 gives s̃ and Δ̃; with the true s(a),
//!
//! ```text
//! (S4)  s(i) = s̃(i) + Ψ_i s(a),      Ψ_i = A_cl,(i−1) ⋯ A_cl,a,  Ψ_a = I,
//! (S5)  Δ_i = Δ̃_i − V_i s(a),        V_i = K_i Ψ_i   (m×n),
//! (S6)  s(b) = s̃(b) + Ψ_b s(a)       in sequence, from s(0) = 0 (or the state the
//!                                   sequential sweep over the steps before the region left).
//! ```
//!
//! Exact in exact arithmetic; in floating point the result differs from the sequential sweeps
//! by the rounding of the corrections (A_cl is the closed loop, stable for the stationary
//! gain, so Φ and Ψ decay along a chunk). Each lane runs the sequential sweep's own step
//! ([`super::backward_step`], [`super::forward_step`]) with its own sample's gains, so the
//! result depends on the horizon only, never on the thread count or the CPU (no fused
//! multiply-add on any path, as in `crate::plant`'s chunked recursion).
//!
//! The steps before `first_varying` (long horizons only: those that repeat the stationary
//! gain) run sequentially, after the region in the backward sweep and before it in the
//! forward one. The gains of the region are stored a second time, interleaved a lane a
//! sample, beside the corrections W_i and V_i and f in the lanes' layout: (stride + 2 m n + m)
//! values a stored step, 1.6× the gains' own storage for the HSSV model (n = 2, m = 1: 14
//! values against 9).
//!
//! Built for time-invariant plants with a constant Q D and fixed-size dimensions (n ≤ 4,
//! m = p ≤ 2, as the plant's chunked recursion); every other update sweeps sequentially.
//!
//! Measured (session 16, HSSV physical, N = 5000, 300 trials, one process): 23.6 ms with the
//! sequential sweeps (the forward one pulled by the plant's simulation), 14.0 ms chunked.
//! Written back to index order between the two sweeps (f, then Δ), it took 19.4 ms in a
//! script where the version kept took 15.3; not vectorised (the lanes' gains built by
//! `std::array::from_fn`, left out of line), 23.2 ms.

use super::{backward_step, forward_step, NormOptimalUpdate, StepFixed};
use crate::plant::{chunk, dispatch, dot, flush_tiny, reals, segment_lengths, Fixed, Lanes, CHUNKS};

/// The precomputed chunked sweeps of one [`NormOptimalUpdate`] ([`Self::new`]), with the
/// buffers of [`Self::update`].
#[derive(Debug, Clone)]
pub(crate) struct ChunkedSweeps {
    /// The region's segments, in increasing sample order.
    segments: Vec<Segment>,
    /// The gains of each segment's steps t = 0 … L−1, [`StepFixed`]'s layout with a lane a
    /// value: entry q of step t of lane c (sample start + cL + t) at `[(steps + t)·stride + q][c]`;
    /// padded past a segment's end with the gains of its last sample.
    gains: Vec<Lanes>,
    /// W_i of (S2), m×n row-major, in the lanes' layout (`[(steps + t)·m·n + a·n + j][c]`);
    /// zero on the padding.
    backward_corrections: Vec<Lanes>,
    /// V_i of (S5), likewise.
    forward_corrections: Vec<Lanes>,
    /// Φ_a of (S3) for each chunk of each segment (n×n row-major, CHUNKS a segment).
    backward_transitions: Vec<f64>,
    /// Ψ_b of (S6), likewise.
    forward_transitions: Vec<f64>,
    /// f, then Δ, of the region in the lanes' layout (`[(steps + t)·m + a][c]`).
    values: Vec<Lanes>,
    /// A segment's error and input in the lanes' layout (`[t·p + x][c]`, `[t·m + a][c]`).
    errors: Vec<Lanes>,
    inputs: Vec<Lanes>,
}

/// One segment of the region: its first sample, its samples, its chunk length L, and the
/// lane steps of the segments before it (where its values begin in [`ChunkedSweeps`]).
#[derive(Debug, Clone, Copy)]
struct Segment {
    start: usize,
    samples: usize,
    chunk: usize,
    steps: usize,
}

impl Segment {
    /// Chunk c's samples [start, end) (empty for the lanes past the segment's end).
    fn chunk_range(&self, c: usize) -> (usize, usize) {
        let a = (self.start + c * self.chunk).min(self.start + self.samples);
        (a, (a + self.chunk).min(self.start + self.samples))
    }

    /// The index of the segment's last non-empty chunk.
    fn last_chunk(&self) -> usize {
        (self.samples - 1) / self.chunk
    }
}

impl<const K: usize, const M: usize, const P: usize> StepFixed<K, M, P> {
    /// Lane `l`'s gains of one step of [`ChunkedSweeps::gains`] (`step`: the stride's values).
    #[inline(always)]
    fn from_lanes(step: &[Lanes], l: usize) -> Self {
        let at = |q: usize| step[q][l];
        let (k0, f0, a0) = (0, M * K, M * K + M * M);
        let q0 = a0 + K * K;
        // `reals`, not `std::array::from_fn`, whose closure may be left out of line, compiled
        // without the lane loop's target features.
        StepFixed {
            k: reals(|a| reals(|j| at(k0 + a * K + j))),
            factor: reals(|a| reals(|b| at(f0 + a * M + b))),
            a_cl: reals(|r| reals(|j| at(a0 + r * K + j))),
            qc_cl: reals(|r| reals(|j| at(q0 + r * K + j))),
        }
    }
}

/// [`ChunkedSweeps::new`]'s dispatch on the update's dimensions.
struct Build<'a>(&'a NormOptimalUpdate);

impl Build<'_> {
    fn fixed<const K: usize, const M: usize, const P: usize>(self) -> Option<ChunkedSweeps> {
        ChunkedSweeps::build::<K, M, P>(self.0)
    }

    fn refuse(self) -> Option<ChunkedSweeps> {
        None
    }
}

/// n×n product x y, flushed as the sweeps' states are.
fn product<const K: usize>(x: &[[f64; K]; K], y: &[[f64; K]; K]) -> [[f64; K]; K] {
    std::array::from_fn(|r| std::array::from_fn(|j| flush_tiny((0..K).map(|t| x[r][t] * y[t][j]).sum())))
}

fn transpose<const K: usize>(x: &[[f64; K]; K]) -> [[f64; K]; K] {
    std::array::from_fn(|r| std::array::from_fn(|j| x[j][r]))
}

fn identity<const K: usize>() -> [[f64; K]; K] {
    std::array::from_fn(|r| std::array::from_fn(|j| f64::from(u8::from(r == j))))
}

/// x + T v (T n×n row-major), flushed: a boundary of (S3) or (S6).
fn boundary<const K: usize>(x: [f64; K], t: &[f64], v: &[f64; K]) -> [f64; K] {
    std::array::from_fn(|r| flush_tiny(x[r] + dot(&t[r * K..(r + 1) * K], v)))
}

/// The lanes' layout's (t, row) entries of a segment's samples: `value(i, row)` for sample i of
/// chunk c at `[t·rows + row][c]`, zero on the padding.
fn fill_lanes(segment: &Segment, rows: usize, lanes: &mut [Lanes], value: impl Fn(usize) -> f64) {
    for c in 0..CHUNKS {
        let (a, b) = segment.chunk_range(c);
        let (taken, padded) = lanes[..segment.chunk * rows].split_at_mut((b - a) * rows);
        for (k, v) in taken.iter_mut().enumerate() {
            v[c] = value(a * rows + k);
        }
        padded.iter_mut().for_each(|v| v[c] = 0.0);
    }
}

impl ChunkedSweeps {
    /// The chunked sweeps of `update`; `None` when they do not apply (a time-varying plant or
    /// Q D, dimensions without a fixed-size kernel, no stored step) or a correction overflows.
    pub(crate) fn new(update: &NormOptimalUpdate) -> Option<Self> {
        let applies = update.realization.horizon().is_none() && !update.weighted_varying;
        let build = Build(update);
        (applies && update.first_varying < update.dim)
            .then(|| dispatch!(update.realization.dimensions(), build, fixed, refuse()))
            .flatten()
    }

    #[allow(clippy::needless_range_loop)] // index loops over rows and columns read as (S1)–(S5)
    fn build<const K: usize, const M: usize, const P: usize>(update: &NormOptimalUpdate) -> Option<Self> {
        let stride = StepFixed::<K, M, P>::STRIDE;
        let first = update.first_varying;
        let model = Fixed::<K, M, P>::load(update.realization.at(0));
        let block = |i: usize| &update.steps[(i - first) * stride..(i - first + 1) * stride];
        let mut segments = Vec::new();
        let (mut start, mut steps) = (first, 0);
        for samples in segment_lengths(update.dim - first) {
            let segment = Segment { start, samples, chunk: chunk(samples), steps };
            segments.push(segment);
            start += samples;
            steps += segment.chunk;
        }
        let capacity = segments.first().map_or(0, |s| s.chunk);
        let zero = [0.0; CHUNKS];
        let mut sweeps = ChunkedSweeps {
            gains: Vec::with_capacity(steps * stride),
            backward_corrections: vec![zero; steps * M * K],
            forward_corrections: vec![zero; steps * M * K],
            backward_transitions: Vec::with_capacity(segments.len() * CHUNKS * K * K),
            forward_transitions: Vec::with_capacity(segments.len() * CHUNKS * K * K),
            values: vec![zero; steps * M],
            errors: vec![zero; capacity * P],
            inputs: vec![zero; capacity * M],
            segments,
        };
        for segment in &sweeps.segments {
            let last = segment.start + segment.samples - 1;
            for t in 0..segment.chunk {
                for q in 0..stride {
                    let lanes = std::array::from_fn(|c| block((segment.start + c * segment.chunk + t).min(last))[q]);
                    sweeps.gains.push(lanes);
                }
            }
            for c in 0..CHUNKS {
                let (a, b) = segment.chunk_range(c);
                let at = |i: usize, x: usize, j: usize| ((segment.steps + i - a) * M + x) * K + j;
                // (S1), (S2): Φ from the chunk's end backwards, W_i = H_i⁻¹ Bᵀ Φ_(i+1).
                let mut phi = identity::<K>();
                for i in (a..b).rev() {
                    let g = StepFixed::<K, M, P>::load(block(i));
                    for j in 0..K {
                        let mut column: [f64; M] =
                            std::array::from_fn(|x| (0..K).map(|r| model.b[r][x] * phi[r][j]).sum());
                        super::solve_curvature(g.factor.as_flattened(), M, &mut column);
                        (0..M).for_each(|x| sweeps.backward_corrections[at(i, x, j)][c] = flush_tiny(column[x]));
                    }
                    phi = product(&transpose(&g.a_cl), &phi);
                }
                sweeps.backward_transitions.extend(phi.iter().flatten());
                // (S4), (S5): Ψ from the chunk's start forwards, V_i = K_i Ψ_i.
                let mut psi = identity::<K>();
                for i in a..b {
                    let g = StepFixed::<K, M, P>::load(block(i));
                    for x in 0..M {
                        for j in 0..K {
                            let v = (0..K).map(|r| g.k[x][r] * psi[r][j]).sum();
                            sweeps.forward_corrections[at(i, x, j)][c] = flush_tiny(v);
                        }
                    }
                    psi = product(&g.a_cl, &psi);
                }
                sweeps.forward_transitions.extend(psi.iter().flatten());
            }
        }
        let finite = |v: &[f64]| v.iter().all(|x| x.is_finite());
        (finite(sweeps.backward_corrections.as_flattened())
            && finite(sweeps.forward_corrections.as_flattened())
            && finite(&sweeps.backward_transitions)
            && finite(&sweeps.forward_transitions))
        .then_some(sweeps)
    }

    /// `u_next` ← u_{j+1} = u + Δ of `update` ([`NormOptimalUpdate::update_into`], within
    /// rounding) for u_j = `u`, e_j = `e`: both sweeps, chunked over the stored steps and
    /// sequential over the steps before them (`f`: scratch, resized to N·m).
    pub(crate) fn update(
        &mut self,
        update: &NormOptimalUpdate,
        u: &[f64],
        e: &[f64],
        f: &mut Vec<f64>,
        u_next: &mut [f64],
    ) {
        assert!(u.len() == update.dim * update.m && e.len() == update.dim * update.p && u_next.len() == u.len());
        f.resize(update.dim * update.m, 0.0);
        dispatch!(update.realization.dimensions(), self, update_fixed, update_sequential(update, u, e, f, u_next))
    }

    /// The sequential update (sizes without a fixed-size kernel, for which [`Self::new`]
    /// builds no chunked sweeps).
    fn update_sequential(
        &mut self,
        update: &NormOptimalUpdate,
        u: &[f64],
        e: &[f64],
        f: &mut Vec<f64>,
        u_next: &mut [f64],
    ) {
        update.update_into(u, e, u_next, f);
    }

    fn update_fixed<const K: usize, const M: usize, const P: usize>(
        &mut self,
        update: &NormOptimalUpdate,
        u: &[f64],
        e: &[f64],
        f: &mut [f64],
        u_next: &mut [f64],
    ) {
        let stride = StepFixed::<K, M, P>::STRIDE;
        let model = Fixed::<K, M, P>::load(update.realization.at(0));
        let qd = update.weighted_fixed::<M, P>(0);
        let rho = update.weights.input_weight;
        let first = update.first_varying;
        // The backward sweep over the region, from p_N = 0.
        let mut carry = [0.0; K];
        for (s, segment) in self.segments.iter().enumerate().rev() {
            let (l, steps) = (segment.chunk, segment.steps);
            fill_lanes(segment, P, &mut self.errors, |k| e[k]);
            fill_lanes(segment, M, &mut self.inputs, |k| u[k]);
            let gains = &self.gains[steps * stride..(steps + l) * stride];
            let values = &mut self.values[steps * M..(steps + l) * M];
            let mut x = [[0.0; CHUNKS]; K];
            backward_lanes(&model, &qd, rho, gains, &self.errors[..l * P], &self.inputs[..l * M], values, &mut x);
            // (S3) from the segment's last chunk, the chunks' p_b a lane each, then (S2).
            let transitions = &self.backward_transitions[s * CHUNKS * K * K..];
            let mut ends = [[0.0; CHUNKS]; K];
            for c in (0..CHUNKS).rev() {
                (0..K).for_each(|j| ends[j][c] = carry[j]);
                let start: [f64; K] = std::array::from_fn(|j| x[j][c]);
                carry = boundary(start, &transitions[c * K * K..(c + 1) * K * K], &carry);
            }
            let corrections = &self.backward_corrections[steps * M * K..(steps + l) * M * K];
            correct_lanes::<K>(corrections, &ends, 1.0, values);
        }
        // The steps before the region: sequential, backward then forward.
        let beta = |k: usize| -rho * u[k]; // β = −ρ u (N3), as in the lanes
        update.backward_fixed_until::<K, M, P>(|k| e[k], beta, f, first, carry);
        let mut carry = update.forward_fixed_until::<K, M, P>(f, |k, d| u_next[k] = u[k] + d, first);
        // The forward sweep over the region.
        for (s, segment) in self.segments.iter().enumerate() {
            let (l, steps) = (segment.chunk, segment.steps);
            let gains = &self.gains[steps * stride..(steps + l) * stride];
            let values = &mut self.values[steps * M..(steps + l) * M];
            // The chunks' end states s̃(b): the full chunks' after L steps, the last one's
            // (which ends the segment) after its own samples.
            let last = segment.last_chunk();
            let taken = segment.samples - last * l;
            let mut x = [[0.0; CHUNKS]; K];
            let (before, after) = values.split_at_mut(taken * M);
            forward_lanes(&model, &gains[..taken * stride], before, &mut x);
            let last_end: [f64; K] = std::array::from_fn(|j| x[j][last]);
            forward_lanes(&model, &gains[taken * stride..], after, &mut x);
            // (S6) chunk by chunk, the chunks' s(a) a lane each, then (S5).
            let transitions = &self.forward_transitions[s * CHUNKS * K * K..];
            let mut starts = [[0.0; CHUNKS]; K];
            for c in 0..=last {
                (0..K).for_each(|j| starts[j][c] = carry[j]);
                let end = if c == last { last_end } else { std::array::from_fn(|j| x[j][c]) };
                carry = boundary(end, &transitions[c * K * K..(c + 1) * K * K], &carry);
            }
            let corrections = &self.forward_corrections[steps * M * K..(steps + l) * M * K];
            correct_lanes::<K>(corrections, &starts, -1.0, values);
            // u_{j+1} = u_j + Δ in index order.
            for c in 0..=last {
                let (a, b) = segment.chunk_range(c);
                let rows = u_next[a * M..b * M].iter_mut().zip(&u[a * M..b * M]);
                for ((next, ui), delta) in rows.zip(&values[..(b - a) * M]) {
                    *next = ui + delta[c];
                }
            }
        }
    }
}

/// `step` on lane `l` of `state` as an array, written back; its result.
#[inline(always)]
fn in_lane<const K: usize, R>(state: &mut [Lanes; K], l: usize, step: impl FnOnce(&mut [f64; K]) -> R) -> R {
    let mut lane: [f64; K] = reals(|j| state[j][l]);
    let result = step(&mut lane);
    (0..K).for_each(|j| state[j][l] = lane[j]);
    result
}

/// The backward sweep's steps t = L−1 … 0 of every lane from the costates `x` (left at each
/// chunk's p̃_a), for r = `errors` and β = −ρ `inputs`: the sequential step
/// ([`backward_step`]) lane by lane with the lane's own gains, f̃ into `f`; written
/// lane-outermost so that the lane loop vectorises (as `crate::plant`'s chunked recursion).
#[multiversion::multiversion(targets("x86_64+avx512f+avx512dq+avx512vl", "x86_64+avx2"))]
#[allow(clippy::too_many_arguments, clippy::needless_range_loop)] // the lane loop is the vectorised body
fn backward_lanes<const K: usize, const M: usize, const P: usize>(
    model: &Fixed<K, M, P>,
    qd: &[[f64; M]; P],
    rho: f64,
    gains: &[Lanes],
    errors: &[Lanes],
    inputs: &[Lanes],
    f: &mut [Lanes],
    x: &mut [Lanes; K],
) {
    let stride = StepFixed::<K, M, P>::STRIDE;
    let mut state = *x;
    for t in (0..f.len() / M).rev() {
        let step = &gains[t * stride..(t + 1) * stride];
        for l in 0..CHUNKS {
            let g = StepFixed::<K, M, P>::from_lanes(step, l);
            let ri = reals(|c| errors[t * P + c][l]);
            let bi = reals(|a| -rho * inputs[t * M + a][l]);
            let fi = in_lane(&mut state, l, |costate| backward_step(&g, model, qd, costate, ri, bi));
            (0..M).for_each(|a| f[t * M + a][l] = fi[a]);
        }
    }
    *x = state;
}

/// The forward sweep's steps over `values` (f in, Δ̃ out) of every lane from the states `x`
/// (left at the lanes' states after them): [`forward_step`] lane by lane, as
/// [`backward_lanes`].
#[multiversion::multiversion(targets("x86_64+avx512f+avx512dq+avx512vl", "x86_64+avx2"))]
#[allow(clippy::needless_range_loop)] // the lane loop is the vectorised body
fn forward_lanes<const K: usize, const M: usize, const P: usize>(
    model: &Fixed<K, M, P>,
    gains: &[Lanes],
    values: &mut [Lanes],
    x: &mut [Lanes; K],
) {
    let stride = StepFixed::<K, M, P>::STRIDE;
    let mut state = *x;
    for t in 0..values.len() / M {
        let step = &gains[t * stride..(t + 1) * stride];
        for l in 0..CHUNKS {
            let g = StepFixed::<K, M, P>::from_lanes(step, l);
            let feed = reals(|a| values[t * M + a][l]);
            let d = in_lane(&mut state, l, |s| forward_step(&g, model, s, feed));
            (0..M).for_each(|a| values[t * M + a][l] = d[a]);
        }
    }
    *x = state;
}

/// (S2) or (S5) over a segment in the lanes' layout: values[t·m + a] += sign · Σ_j
/// corrections[(t·m + a)·n + j] · boundary_j, lane by lane (each lane its chunk's boundary).
#[multiversion::multiversion(targets("x86_64+avx512f+avx512dq+avx512vl", "x86_64+avx2"))]
#[allow(clippy::needless_range_loop)] // the lane loop is the vectorised body
fn correct_lanes<const K: usize>(corrections: &[Lanes], boundary: &[Lanes; K], sign: f64, values: &mut [Lanes]) {
    for (v, w) in values.iter_mut().zip(corrections.chunks_exact(K)) {
        for l in 0..CHUNKS {
            let mut sum = -0.0;
            for j in 0..K {
                sum += w[j][l] * boundary[j][l];
            }
            v[l] += sign * sum;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::norm_optimal::NormOptimalWeights;
    use crate::plant::random_stable_mimo;

    fn wave(len: usize, k: f64) -> Vec<f64> {
        (0..len).map(|i| (i as f64 * k).sin() + 0.3 * (i as f64 * 0.013 * k).cos()).collect()
    }

    fn largest(x: &[f64]) -> f64 {
        x.iter().fold(0.0, |a: f64, v| a.max(v.abs()))
    }

    #[test]
    fn chunked_sweeps_are_the_sequential_ones_within_rounding() {
        // Random stable plants of every fixed size, horizons with one short segment and with
        // several, with and without the stationary head (stop at the fixed point or not).
        let mut differs = false;
        for (seed, (n, m)) in [(1, 1), (2, 1), (3, 1), (4, 1), (1, 2), (2, 2), (4, 2)].into_iter().enumerate() {
            let plant = random_stable_mimo(n, m, m, seed as u64 + 7, seed % 2 == 0);
            let realization = plant.lifted_realization().unwrap();
            for dim in [37, 203, 1500, 4000] {
                let weights = NormOptimalWeights::scalar(0.3, 0.05);
                for stop in [true, false] {
                    let update = NormOptimalUpdate::build(&realization, dim, &weights, stop).unwrap();
                    let case = format!("n={n} m={m} N={dim} stop={stop} stored {}", update.stored_gains());
                    let mut sweeps = ChunkedSweeps::new(&update).expect("fixed-size, time-invariant");
                    let (u, e) = (wave(dim * m, 0.07), wave(dim * m, 0.31));
                    let (mut sequential, mut chunked) = (vec![0.0; dim * m], vec![0.0; dim * m]);
                    update.update_into(&u, &e, &mut sequential, &mut Vec::new());
                    sweeps.update(&update, &u, &e, &mut Vec::new(), &mut chunked);
                    // Δ's scale: relative to it, the two agree within rounding.
                    let scale = largest(&sequential.iter().zip(&u).map(|(x, y)| x - y).collect::<Vec<f64>>());
                    let error = largest(&sequential.iter().zip(&chunked).map(|(x, y)| x - y).collect::<Vec<f64>>());
                    assert!(error <= 1e-12 * scale, "{case}: {error:.2e} of {scale:.2e}");
                    if dim > 16 * 64 {
                        differs |= sequential != chunked;
                    }
                }
            }
        }
        // Not the sequential sweeps run again: the corrections' rounding shows somewhere.
        assert!(differs, "every chunked update equals the sequential one bit for bit");
    }
}
