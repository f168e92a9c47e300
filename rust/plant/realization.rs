//! The recursion behind every lifted product: a plant of relative degree l rewritten so that
//! its lifted map (eq. 12) comes out one sample a step,
//!
//! ```text
//! s(0) = 0,   Y_i = D_l(i) u_i + C_l(i) s(i),   s(i+1) = A_i s(i) + B_i u_i,
//! ```
//!
//! with `C_l(i) = C_(i+l) A_(i+l−1) ⋯ A_i` and `D_l(i) = C_(i+l) A_(i+l−1) ⋯ A_(i+1) B_i` for
//! l ≥ 1, `C_0(i) = C_i`, `D_0(i) = D_i` — for a time-invariant plant `C_l = C A^l` and
//! `D_l = g_l = C A^(l−1) B`, so that `Y_i = Σ_(k ≤ i) g_(l+i−k) u_k`: block row i of G U in
//! eq. 14. u_i has m entries and Y_i has p; the lifted signals stack them time-major. The
//! adjoint Gᵀ v runs the transposed system backwards in time:
//!
//! ```text
//! q(N) = 0,   (Gᵀ v)_k = D_l(k)ᵀ v_k + B_kᵀ q(k+1),   q(k) = A_kᵀ q(k+1) + C_l(k)ᵀ v_k.
//! ```
//!
//! Both cost O(N n (n + m + p)). Plants with n ≤ 4 states and m, p ≤ 2 channels run with
//! the state and the matrices in registers; one kernel serves every size, so a
//! single-input single-output plant performs exactly the arithmetic it always did.

use super::{chunked, ensure_output_finite, positive, Dimensions};
use crate::error::{all_finite, ensure_finite, try_with_capacity, try_zeros, Error, Result};

/// State components below this magnitude are set to zero in the recursions. A decaying state
/// (a free response, or a zero input after the command ends) would otherwise pass through the
/// subnormal range, where each flop costs ~100× a normal one: measured, 300 HSSV trials at
/// N = 10⁶ took 37 s instead of ~2 s. Values this small (2⁻⁹⁶⁰ ≈ 1e−289) are far below any
/// output the precision of f64 can resolve next to the signals that produced them.
pub const STATE_FLUSH: f64 = 1.0e-289;

/// `x`, or 0 when |x| < [`STATE_FLUSH`].
#[inline(always)]
pub(crate) fn flush_tiny(x: f64) -> f64 {
    if x.abs() < STATE_FLUSH {
        0.0
    } else {
        x
    }
}

#[inline]
pub(crate) fn dot(x: &[f64], y: &[f64]) -> f64 {
    x.iter().zip(y).map(|(a, b)| a * b).sum()
}

/// A value of a recursion: one f64 (a single run), or one f64 for each of L runs side by side
/// (`[f64; L]`, the lanes of a batched sweep, [`crate::batch`]), with the same IEEE operation
/// applied to every lane. Code written once over `Real` computes, lane by lane, the bits the
/// single run computes.
pub(crate) trait Real: Copy {
    /// `x` in every lane.
    fn splat(x: f64) -> Self;
    fn add(self, other: Self) -> Self;
    fn sub(self, other: Self) -> Self;
    /// c · self, for a coefficient c that every lane shares.
    fn scale(self, c: f64) -> Self;
    /// [`flush_tiny`] of every lane.
    fn flush(self) -> Self;
}

impl Real for f64 {
    #[inline(always)]
    fn splat(x: f64) -> Self {
        x
    }
    #[inline(always)]
    fn add(self, other: Self) -> Self {
        self + other
    }
    #[inline(always)]
    fn sub(self, other: Self) -> Self {
        self - other
    }
    #[inline(always)]
    fn scale(self, c: f64) -> Self {
        c * self
    }
    #[inline(always)]
    fn flush(self) -> Self {
        flush_tiny(self)
    }
}

impl<const L: usize> Real for [f64; L] {
    #[inline(always)]
    fn splat(x: f64) -> Self {
        [x; L]
    }
    #[inline(always)]
    fn add(self, other: Self) -> Self {
        reals(|l| self[l] + other[l])
    }
    #[inline(always)]
    fn sub(self, other: Self) -> Self {
        reals(|l| self[l] - other[l])
    }
    #[inline(always)]
    fn scale(self, c: f64) -> Self {
        reals(|l| c * self[l])
    }
    #[inline(always)]
    fn flush(self) -> Self {
        reals(|l| flush_tiny(self[l]))
    }
}

/// Σ_c coefficients[c] · x[c] over `Real`s, in the order (and with the start, −0) of the f64
/// sum that [`dot`] is: the same bits for `f64`.
#[inline(always)]
pub(crate) fn dot_real<T: Real>(coefficients: &[f64], x: &[T]) -> T {
    sum_real(coefficients.len().min(x.len()), |c| x[c].scale(coefficients[c]))
}

/// term(0) + … + term(n−1) over `Real`s, from −0 in increasing order: the f64 `Iterator::sum`
/// of the same terms, bit for bit.
#[inline(always)]
pub(crate) fn sum_real<T: Real>(n: usize, term: impl Fn(usize) -> T) -> T {
    (0..n).fold(T::splat(-0.0), |sum, c| sum.add(term(c)))
}

/// `[f(0), …, f(K−1)]` of `Real`s by a loop, inlined (`std::array::from_fn` may leave its
/// closure out of line, where a kernel compiled for wider SIMD would call code compiled without
/// it).
#[inline(always)]
pub(crate) fn reals<const K: usize, T: Real>(mut f: impl FnMut(usize) -> T) -> [T; K] {
    let mut out = [T::splat(0.0); K];
    for (k, o) in out.iter_mut().enumerate() {
        *o = f(k);
    }
    out
}

/// A (row-major n×n), B, C_l and the scalar D_l = g_l of a single-input single-output realisation.
pub type SisoMatrices<'a> = (&'a [f64], &'a [f64], &'a [f64], f64);

/// A (row-major n×n), B (n×m), C_l (p×n) and D_l (p×m) of a time-invariant realisation.
pub type InvariantMatrices<'a> = (&'a [f64], &'a [f64], &'a [f64], &'a [f64]);

/// The coefficients of the recursion at one sample, row-major: A_i (n×n), B_i (n×m),
/// C_l(i) (p×n), D_l(i) (p×m).
#[derive(Debug, Clone, Copy)]
pub struct Sample<'a> {
    pub a: &'a [f64],
    pub b: &'a [f64],
    pub c_l: &'a [f64],
    pub d_l: &'a [f64],
}

/// The recursion of the module docs, time-invariant (one set of coefficients) or
/// time-varying (one set per lifted sample, over a fixed horizon).
#[derive(Debug, Clone, PartialEq)]
pub struct LiftedRealization {
    dims: Dimensions,
    relative_degree: usize,
    /// `Some(N)` for a time-varying plant: then `a` holds N blocks [A_i | B_i | C_l(i) | D_l(i)]
    /// and `b`, `c_l`, `d_l` are empty.
    horizon: Option<usize>,
    a: Vec<f64>,
    b: Vec<f64>,
    c_l: Vec<f64>,
    d_l: Vec<f64>,
}

/// (A, B, C_l, D_l) of one sample as fixed-size arrays, for the unrolled kernels (here and
/// in the norm-optimal sweeps of [`crate::norm_optimal`]).
#[derive(Clone, Copy)]
pub(crate) struct Fixed<const K: usize, const M: usize, const P: usize> {
    pub(crate) a: [[f64; K]; K],
    pub(crate) b: [[f64; M]; K],
    pub(crate) c: [[f64; K]; P],
    pub(crate) d: [[f64; M]; P],
}

impl<const K: usize, const M: usize, const P: usize> Fixed<K, M, P> {
    /// Values in one time-varying block [A_i | B_i | C_l(i) | D_l(i)].
    const STRIDE: usize = K * K + K * M + P * K + P * M;

    /// Block i of a time-varying realisation's coefficients. The offsets are constants of
    /// (K, M, P), so the one slice below is the only bounds check a sample (through
    /// [`LiftedRealization::at`] every coefficient read was checked against run-time lengths).
    #[inline(always)]
    fn block(blocks: &[f64], i: usize) -> Self {
        let block = &blocks[i * Self::STRIDE..(i + 1) * Self::STRIDE];
        let (a, rest) = block.split_at(K * K);
        let (b, rest) = rest.split_at(K * M);
        let (c_l, d_l) = rest.split_at(P * K);
        Self::load(Sample { a, b, c_l, d_l })
    }

    #[inline(always)]
    pub(crate) fn load(s: Sample<'_>) -> Self {
        Fixed {
            a: std::array::from_fn(|r| std::array::from_fn(|j| s.a[r * K + j])),
            b: std::array::from_fn(|r| std::array::from_fn(|j| s.b[r * M + j])),
            c: std::array::from_fn(|r| std::array::from_fn(|j| s.c_l[r * K + j])),
            d: std::array::from_fn(|r| std::array::from_fn(|j| s.d_l[r * M + j])),
        }
    }
}

/// A row-major R×C block of `values` as a fixed-size array (one bounds check).
#[inline(always)]
pub(crate) fn fixed_rows<const R: usize, const C: usize>(values: &[f64]) -> [[f64; C]; R] {
    let values = &values[..R * C];
    std::array::from_fn(|r| std::array::from_fn(|j| values[r * C + j]))
}

/// Calls `$self.$fixed::<n, m, p>(args)`, the kernel instantiated for the dimensions `$dims`
/// (n, m, p) when n ≤ 4 and m, p ≤ 2, else `$self.$dynamic(args)`.
macro_rules! dispatch {
    ($dims:expr, $self:ident, $fixed:ident, $dynamic:ident ( $($arg:expr),* )) => {{
        let d: $crate::plant::Dimensions = $dims;
        match (d.states, d.inputs, d.outputs) {
            (1, 1, 1) => $self.$fixed::<1, 1, 1>($($arg),*),
            (2, 1, 1) => $self.$fixed::<2, 1, 1>($($arg),*),
            (3, 1, 1) => $self.$fixed::<3, 1, 1>($($arg),*),
            (4, 1, 1) => $self.$fixed::<4, 1, 1>($($arg),*),
            (1, 2, 2) => $self.$fixed::<1, 2, 2>($($arg),*),
            (2, 2, 2) => $self.$fixed::<2, 2, 2>($($arg),*),
            (3, 2, 2) => $self.$fixed::<3, 2, 2>($($arg),*),
            (4, 2, 2) => $self.$fixed::<4, 2, 2>($($arg),*),
            _ => $self.$dynamic($($arg),*),
        }
    }};
}
pub(crate) use dispatch;

/// Entry k of a streamed recursion's input ([`Kernel::stream`]), pulled once each in increasing
/// k. Closures are inputs; so are structs whose `input` is marked `#[inline(always)]` (a closure
/// cannot be), so that it lands in the recursion's loop however many loops instantiate it.
pub trait Input {
    fn input(&mut self, k: usize) -> f64;
}

impl<F: FnMut(usize) -> f64> Input for F {
    #[inline(always)]
    fn input(&mut self, k: usize) -> f64 {
        self(k)
    }
}

/// Where a streamed recursion's G-part goes ([`Kernel::stream`]): `output(k, Y_k)` once each, in
/// increasing k. Closures are outputs; so are structs whose `output` is marked
/// `#[inline(always)]`, as for [`Input`].
pub trait Output {
    fn output(&mut self, k: usize, value: f64);
}

impl<F: FnMut(usize, f64)> Output for F {
    #[inline(always)]
    fn output(&mut self, k: usize, value: f64) {
        self(k, value)
    }
}

/// Which kernel runs [`LiftedRealization::stream`]: the one for the realisation's dimensions,
/// chosen at run time ([`AnySize`]), or the fixed-size kernel of dimensions the caller already
/// knows ([`FixedSize`]), so that a caller generic over (n, m, p) (a law's own fixed-size
/// recursion pulled into the plant's) instantiates one plant kernel, not one for every size.
pub(crate) trait Kernel: Copy {
    fn stream(
        self,
        realization: &LiftedRealization,
        state: &mut [f64],
        len: usize,
        input: impl Input,
        output: impl Output,
    );
}

/// The kernel for the realisation's dimensions, chosen at run time.
#[derive(Debug, Clone, Copy)]
pub(crate) struct AnySize;

/// The fixed-size kernel for n = K states, m = M inputs, p = P outputs (the realisation must
/// have them).
#[derive(Debug, Clone, Copy)]
pub(crate) struct FixedSize<const K: usize, const M: usize, const P: usize>;

impl Kernel for AnySize {
    #[inline(always)]
    fn stream(
        self,
        realization: &LiftedRealization,
        state: &mut [f64],
        len: usize,
        input: impl Input,
        output: impl Output,
    ) {
        realization.check_stream(state, len);
        dispatch!(realization.dims, realization, forward_fixed, forward_dynamic(state, len, input, output))
    }
}

impl<const K: usize, const M: usize, const P: usize> Kernel for FixedSize<K, M, P> {
    #[inline(always)]
    fn stream(
        self,
        realization: &LiftedRealization,
        state: &mut [f64],
        len: usize,
        input: impl Input,
        output: impl Output,
    ) {
        let d = realization.dims;
        assert_eq!((d.states, d.inputs, d.outputs), (K, M, P), "stream: the kernel's dimensions differ");
        realization.check_stream(state, len);
        realization.forward_fixed::<K, M, P>(state, len, input, output)
    }
}

impl LiftedRealization {
    /// A time-invariant realisation; the coefficients are row-major and already checked.
    pub(crate) fn invariant(
        dims: Dimensions,
        relative_degree: usize,
        a: Vec<f64>,
        b: Vec<f64>,
        c_l: Vec<f64>,
        d_l: Vec<f64>,
    ) -> Self {
        LiftedRealization { dims, relative_degree, horizon: None, a, b, c_l, d_l }
    }

    /// A time-varying realisation over `horizon` samples (each coefficient vector holds
    /// `horizon` blocks).
    pub(crate) fn varying(
        dims: Dimensions,
        relative_degree: usize,
        horizon: usize,
        a: Vec<f64>,
        b: Vec<f64>,
        c_l: Vec<f64>,
        d_l: Vec<f64>,
    ) -> Self {
        let Dimensions { states: n, inputs: m, outputs: p } = dims;
        debug_assert_eq!(
            (a.len(), b.len(), c_l.len(), d_l.len()),
            (horizon * n * n, horizon * n * m, horizon * p * n, horizon * p * m)
        );
        // One block a sample, [A_i | B_i | C_l(i) | D_l(i)], so that the recursion reads its
        // coefficients as one contiguous stream (the time-varying recursion is bound by these
        // reads: 36 values a sample for n = 4, m = p = 2).
        let mut blocks = Vec::with_capacity(a.len() + b.len() + c_l.len() + d_l.len());
        for i in 0..horizon {
            blocks.extend_from_slice(&a[i * n * n..(i + 1) * n * n]);
            blocks.extend_from_slice(&b[i * n * m..(i + 1) * n * m]);
            blocks.extend_from_slice(&c_l[i * p * n..(i + 1) * p * n]);
            blocks.extend_from_slice(&d_l[i * p * m..(i + 1) * p * m]);
        }
        LiftedRealization {
            dims,
            relative_degree,
            horizon: Some(horizon),
            a: blocks,
            b: Vec::new(),
            c_l: Vec::new(),
            d_l: Vec::new(),
        }
    }

    /// Number of states n.
    pub fn order(&self) -> usize {
        self.dims.states
    }

    /// Number of inputs m.
    pub fn inputs(&self) -> usize {
        self.dims.inputs
    }

    /// Number of outputs p.
    pub fn outputs(&self) -> usize {
        self.dims.outputs
    }

    /// (n, m, p).
    pub fn dimensions(&self) -> Dimensions {
        self.dims
    }

    /// Relative degree l of eq. 6.
    pub fn relative_degree(&self) -> usize {
        self.relative_degree
    }

    /// The fixed horizon N of a time-varying realisation; `None` when time-invariant.
    pub fn horizon(&self) -> Option<usize> {
        self.horizon
    }

    /// True for a time-invariant single-input single-output realisation (the paper's case).
    pub fn is_siso_invariant(&self) -> bool {
        self.horizon.is_none() && self.dims.inputs == 1 && self.dims.outputs == 1
    }

    /// The coefficients at lifted sample `i` (the same for every i when time-invariant).
    #[inline]
    pub fn at(&self, i: usize) -> Sample<'_> {
        let Dimensions { states: n, inputs: m, outputs: p } = self.dims;
        if self.horizon.is_none() {
            return Sample { a: &self.a, b: &self.b, c_l: &self.c_l, d_l: &self.d_l };
        }
        let stride = n * n + n * m + p * n + p * m;
        let block = &self.a[i * stride..(i + 1) * stride];
        let (a, rest) = block.split_at(n * n);
        let (b, rest) = rest.split_at(n * m);
        let (c_l, d_l) = rest.split_at(p * n);
        Sample { a, b, c_l, d_l }
    }

    /// A (row-major n×n), B, C_l and D_l = g_l of a time-invariant single-input
    /// single-output realisation, for the solvers that are written for that case; any other
    /// realisation is an error naming `argument` and what `solver` supports.
    pub fn siso_matrices(&self, argument: &str, solver: &str) -> Result<SisoMatrices<'_>> {
        if self.is_siso_invariant() {
            Ok((&self.a, &self.b, &self.c_l, self.d_l[0]))
        } else {
            Err(Error::argument(
                argument,
                format!(
                    "{solver} supports time-invariant single-input single-output plants so far; got {} with {} \
                     input(s) and {} output(s)",
                    if self.horizon.is_some() { "a time-varying plant" } else { "a time-invariant plant" },
                    self.dims.inputs,
                    self.dims.outputs
                ),
            ))
        }
    }

    /// A (row-major n×n), B (n×m), C_l (p×n) and D_l (p×m) of a time-invariant realisation
    /// with any number of inputs and outputs, for the solvers written for that case; a
    /// time-varying realisation is an error naming `argument` and what `solver` supports.
    pub fn invariant_matrices(&self, argument: &str, solver: &str) -> Result<InvariantMatrices<'_>> {
        if self.horizon.is_none() {
            Ok((&self.a, &self.b, &self.c_l, &self.d_l))
        } else {
            Err(Error::argument(
                argument,
                format!(
                    "{solver} supports time-invariant plants so far; got a time-varying plant with {} input(s) \
                     and {} output(s)",
                    self.dims.inputs, self.dims.outputs
                ),
            ))
        }
    }

    /// The number of lifted samples in a signal of `len` entries with `channels` per sample,
    /// checking that it divides and, for a time-varying plant, that it is the horizon.
    pub fn samples_in(&self, argument: &str, len: usize, channels: usize) -> Result<usize> {
        if len % channels != 0 {
            return Err(Error::argument(
                argument,
                format!("has {len} entries, not a whole number of samples of {channels} channels"),
            ));
        }
        let samples = len / channels;
        match self.horizon {
            Some(h) if h != samples => Err(Error::argument(
                argument,
                format!("has {samples} samples, but the time-varying plant's lifted horizon is N = {h}"),
            )),
            _ => Ok(samples),
        }
    }

    /// `y += G u` (forward recursion from the zero state); u has N·m entries and y N·p.
    pub fn accumulate_forward(&self, u: &[f64], y: &mut [f64]) {
        let len = u.len() / self.dims.inputs;
        assert_eq!(len * self.dims.outputs, y.len(), "accumulate_forward: u and y differ in samples");
        let mut state = [0.0; 4];
        let mut long_state = Vec::new();
        let state = if self.dims.states <= 4 {
            &mut state[..self.dims.states]
        } else {
            long_state.resize(self.dims.states, 0.0);
            &mut long_state[..]
        };
        self.stream(state, len, |k| u[k], |k, v| y[k] += v);
    }

    /// The forward recursion from state s = `state` (length n) for `len` samples starting at
    /// sample 0, with input entry k (sample k / m, channel k mod m) from `input(k)` and output
    /// entry k of the G-part `Y_i = D_l(i) u_i + C_l(i) s(i)` handed to `output(k, Y_k)`, in
    /// increasing k; the final state is left in `state`. Both closures are inlined into the
    /// recursion, so per-sample work on the inputs and outputs (a learning update, the
    /// measured error) runs in the shadow of the recursion's dependency chain instead of in
    /// separate passes over memory.
    #[inline]
    pub fn stream(&self, state: &mut [f64], len: usize, input: impl Input, output: impl Output) {
        AnySize.stream(self, state, len, input, output)
    }

    /// The checks of [`Self::stream`] (the state's length, a time-varying horizon).
    fn check_stream(&self, state: &[f64], len: usize) {
        assert_eq!(state.len(), self.dims.states, "stream: the state has the wrong length");
        if let Some(h) = self.horizon {
            assert!(len <= h, "stream: {len} samples exceed the time-varying horizon {h}");
        }
    }

    /// `y = G u`.
    pub fn apply(&self, u: &[f64], y: &mut [f64]) {
        y.fill(0.0);
        self.accumulate_forward(u, y);
    }

    /// `y = Gᵀ v` (the adjoint recursion of the module docs); v has N·p entries and y N·m.
    pub fn apply_transpose(&self, v: &[f64], y: &mut [f64]) {
        let len = v.len() / self.dims.outputs;
        assert_eq!(len * self.dims.inputs, y.len(), "apply_transpose: v and y differ in samples");
        dispatch!(self.dims, self, adjoint_fixed, adjoint_dynamic(v, y, len))
    }

    /// The forward recursion with the state and the coefficients in registers.
    #[inline(always)]
    fn forward_fixed<const K: usize, const M: usize, const P: usize>(
        &self,
        state: &mut [f64],
        len: usize,
        input: impl Input,
        output: impl Output,
    ) {
        let mut s: [f64; K] = std::array::from_fn(|r| state[r]);
        if self.horizon.is_some() {
            forward_run::<K, M, P>(&mut s, len, |i| Fixed::block(&self.a, i), input, output);
        } else {
            let fixed = Fixed::<K, M, P>::load(self.at(0));
            forward_run(&mut s, len, |_| fixed, input, output);
        }
        state.copy_from_slice(&s);
    }

    /// [`Self::stream`] with the dependency chain broken (eq. C1–C3 of `plant::chunked`): for a
    /// time-invariant plant with n ≤ 4 and m, p ≤ 2 the chunks run side by side in SIMD lanes,
    /// within rounding of [`Self::stream`] (chunk 0 bit for bit); any other plant, or one whose
    /// A^L overflows, runs [`Self::stream`]. The closures see the indices in increasing order.
    /// The trial loop simulates the plant with it where its [`super::Simulation`] says so, and
    /// the products called from Python use it ([`Self::apply_chunked`]); [`Self::apply`] stays
    /// sequential. The measurements are in the module docs of `plant::chunked`
    /// (`benches/floor.rs`, `floor/chunked` against `floor/stream` and the floors).
    pub fn stream_chunked(&self, state: &mut [f64], len: usize, input: impl Input, output: impl Output) {
        assert_eq!(state.len(), self.dims.states, "stream_chunked: the state has the wrong length");
        if self.horizon.is_some() || len == 0 {
            return self.stream(state, len, input, output);
        }
        dispatch!(self.dims, self, chunked_fixed, forward_dynamic(state, len, input, output))
    }

    /// G x into `y` by [`Self::stream_chunked`] from the zero state: [`Self::apply`] within
    /// rounding (the products called from Python from `Simulation`'s 1000 samples on).
    pub(crate) fn apply_chunked(&self, x: &[f64], y: &mut [f64]) {
        let mut state = vec![0.0; self.dims.states];
        self.stream_chunked(&mut state, y.len() / self.dims.outputs, |k| x[k], |k, v| y[k] = v);
    }

    /// Gᵀ x into `y`, [`Self::apply_transpose`] within rounding, for a time-invariant plant by
    /// the chunked recursion: Gᵀ = R Ĝ R, with R the reversal of the samples and Ĝ the lifted
    /// map of the transposed system (Aᵀ, C_lᵀ, Bᵀ, D_lᵀ), whose Markov parameters are the
    /// g_kᵀ (block k of Gᵀ above its diagonal is g_kᵀ). A time-varying plant (or an empty x)
    /// runs [`Self::apply_transpose`].
    pub(crate) fn apply_transpose_chunked(&self, x: &[f64], y: &mut [f64]) {
        let Dimensions { states: n, inputs: m, outputs: p } = self.dims;
        let len = x.len() / p;
        if self.horizon.is_some() || len == 0 {
            return self.apply_transpose(x, y);
        }
        let transpose = |v: &[f64], rows: usize, cols: usize| -> Vec<f64> {
            (0..rows * cols).map(|k| v[(k % cols) * rows + k / cols]).collect()
        };
        let transposed = LiftedRealization::invariant(
            Dimensions { states: n, inputs: p, outputs: m },
            self.relative_degree,
            transpose(&self.a, n, n),
            transpose(&self.c_l, n, p),
            transpose(&self.b, m, n),
            transpose(&self.d_l, m, p),
        );
        let mut state = vec![0.0; n];
        // Ĝ's input is x reversed by samples (entry k: channel k mod p of sample
        // len − 1 − ⌊k/p⌋); its output is written in index order and reversed after, since
        // reversed writes in the recursion's output cost about 1.4 ns a sample at N = 5000 (the
        // reads do not: 5.6 → 4.2 ns a sample for Gᵀ x from Python, 5.4 → 4.5 at 10⁶).
        if (m, p) == (1, 1) {
            let last = len - 1;
            transposed.stream_chunked(&mut state, len, |k| x[last - k], |k, v| y[k] = v);
        } else {
            let reversed = move |k: usize| (len - 1 - k / p) * p + k % p;
            transposed.stream_chunked(&mut state, len, |k| x[reversed(k)], |k, v| y[k] = v);
        }
        y.reverse();
        if m > 1 {
            y.chunks_exact_mut(m).for_each(<[f64]>::reverse); // each sample's channels back in order
        }
    }

    /// The chunked recursion with the coefficients in registers (time-invariant only).
    fn chunked_fixed<const K: usize, const M: usize, const P: usize>(
        &self,
        state: &mut [f64],
        len: usize,
        input: impl Input,
        output: impl Output,
    ) {
        let mut s: [f64; K] = std::array::from_fn(|r| state[r]);
        let fixed = Fixed::<K, M, P>::load(self.at(0));
        match chunked::powers(&fixed, len) {
            Some(powers) => chunked::forward(&fixed, &powers, &mut s, len, input, output),
            None => forward_run(&mut s, len, |_| fixed, input, output),
        }
        state.copy_from_slice(&s);
    }

    /// The adjoint recursion with the state and the coefficients in registers.
    fn adjoint_fixed<const K: usize, const M: usize, const P: usize>(&self, v: &[f64], y: &mut [f64], len: usize) {
        if self.horizon.is_some() {
            adjoint_run::<K, M, P>(v, y, len, |i| Fixed::block(&self.a, i));
        } else {
            let fixed = Fixed::<K, M, P>::load(self.at(0));
            adjoint_run(v, y, len, |_| fixed);
        }
    }

    /// The forward recursion for any size; same arithmetic as the fixed kernel.
    fn forward_dynamic(&self, state: &mut [f64], len: usize, mut input: impl Input, mut output: impl Output) {
        let Dimensions { states: n, inputs: m, outputs: p } = self.dims;
        let mut s = state.to_vec();
        let mut next = vec![0.0; n];
        let mut u = vec![0.0; m];
        for i in 0..len {
            let c = self.at(i);
            u.iter_mut().enumerate().for_each(|(j, uj)| *uj = input.input(i * m + j));
            for r in 0..p {
                output.output(i * p + r, dot(&c.d_l[r * m..(r + 1) * m], &u) + dot(&c.c_l[r * n..(r + 1) * n], &s));
            }
            for (r, nr) in next.iter_mut().enumerate() {
                *nr = flush_tiny(dot(&c.a[r * n..(r + 1) * n], &s) + dot(&c.b[r * m..(r + 1) * m], &u));
            }
            std::mem::swap(&mut s, &mut next);
        }
        state.copy_from_slice(&s);
    }

    /// The adjoint recursion for any size; same arithmetic as the fixed kernel.
    fn adjoint_dynamic(&self, v: &[f64], y: &mut [f64], len: usize) {
        let Dimensions { states: n, inputs: m, outputs: p } = self.dims;
        let mut q = vec![0.0; n];
        let mut next = vec![0.0; n];
        for k in (0..len).rev() {
            let c = self.at(k);
            let vk = &v[k * p..(k + 1) * p];
            for (j, yj) in y[k * m..(k + 1) * m].iter_mut().enumerate() {
                *yj = (0..p).map(|r| c.d_l[r * m + j] * vk[r]).sum::<f64>()
                    + (0..n).map(|r| c.b[r * m + j] * q[r]).sum::<f64>();
            }
            for (j, x) in next.iter_mut().enumerate() {
                *x = (0..p).map(|r| c.c_l[r * n + j] * vk[r]).sum();
            }
            for (r, qr) in q.iter().enumerate() {
                let row = &c.a[r * n..(r + 1) * n];
                next.iter_mut().zip(row).for_each(|(x, a)| *x += a * qr);
            }
            next.iter_mut().for_each(|x| *x = flush_tiny(*x));
            std::mem::swap(&mut q, &mut next);
        }
    }

    /// g_l … g_(l+count−1): `count` Markov matrices, each p×m row-major (for one input and
    /// one output, the first column of G). Time-varying plants have no Markov parameters.
    pub fn markov_parameters(&self, count: usize) -> Result<Vec<f64>> {
        positive("n", count)?;
        if self.horizon.is_some() {
            return Err(Error::argument(
                "plant",
                "is time-varying: its lifted G is not Toeplitz and has no Markov parameters (use to_dense)",
            ));
        }
        let Dimensions { inputs: m, outputs: p, .. } = self.dims;
        let total = count.checked_mul(p * m).ok_or_else(|| Error::argument("n", format!("{count} is too large")))?;
        let mut g = try_zeros("n", total)?;
        let mut impulse = try_zeros("n", count * m)?;
        let mut response = if m == 1 { Vec::new() } else { try_zeros("n", count * p)? };
        for c in 0..m {
            impulse[c] = 1.0;
            if m == 1 {
                self.apply(&impulse, &mut g);
            } else {
                self.apply(&impulse, &mut response);
                for (k, block) in response.chunks_exact(p).enumerate() {
                    for (r, v) in block.iter().enumerate() {
                        g[(k * p + r) * m + c] = *v;
                    }
                }
            }
            impulse[c] = 0.0;
        }
        if all_finite(&g) {
            Ok(g)
        } else {
            Err(Error::Numerical(format!(
                "the Markov parameters overflow within {count} samples: the plant is unstable over this horizon"
            )))
        }
    }

    /// d of eq. 12: `d_i = C_l(i) x(i)` for i < count with x(i+1) = A_i x(i), x(0) = `x0`
    /// (C A^(l+i) x0 for a time-invariant plant): y(l) … y(l+count−1), count·p entries.
    pub fn free_response(&self, x0: &[f64], count: usize) -> Result<Vec<f64>> {
        let Dimensions { states: n, outputs: p, .. } = self.dims;
        if x0.len() != n {
            return Err(Error::argument("x0", format!("has length {}, expected the plant order {n}", x0.len())));
        }
        ensure_finite("x0", x0)?;
        if let Some(h) = self.horizon {
            if count != h {
                return Err(Error::argument(
                    "n",
                    format!("is {count}, but the time-varying plant's lifted horizon is N = {h}"),
                ));
            }
        }
        let mut s = x0.to_vec();
        let mut next = vec![0.0; n];
        let total = count.checked_mul(p).ok_or_else(|| Error::argument("n", format!("{count} is too large")))?;
        let mut d = try_with_capacity("n", total)?;
        for i in 0..count {
            let c = self.at(i);
            for r in 0..p {
                d.push(dot(&c.c_l[r * n..(r + 1) * n], &s));
            }
            for (r, nr) in next.iter_mut().enumerate() {
                *nr = flush_tiny(dot(&c.a[r * n..(r + 1) * n], &s));
            }
            std::mem::swap(&mut s, &mut next);
        }
        ensure_output_finite(&d)?;
        Ok(d)
    }

    /// Y = G U + d of eq. 12 for the time-major inputs `u` (N·m entries) from `x0`.
    pub fn simulate(&self, u: &[f64], x0: &[f64]) -> Result<Vec<f64>> {
        if u.is_empty() {
            return Err(Error::argument("u", "is empty"));
        }
        let samples = self.samples_in("u", u.len(), self.dims.inputs)?;
        ensure_finite("u", u)?;
        let mut y = self.free_response(x0, samples)?;
        self.accumulate_forward(u, &mut y);
        ensure_output_finite(&y)?;
        Ok(y)
    }
}

/// The forward recursion of the module docs over `len` samples with the coefficients of
/// sample i from `coefficients(i)`.
#[inline(always)]
pub(super) fn forward_run<const K: usize, const M: usize, const P: usize>(
    s: &mut [f64; K],
    len: usize,
    coefficients: impl Fn(usize) -> Fixed<K, M, P>,
    mut input: impl Input,
    mut output: impl Output,
) {
    for i in 0..len {
        let f = coefficients(i);
        // A plain loop, not `array::from_fn`, whose closure would stand between the loop and an
        // input forced inline.
        let mut u = [0.0; M];
        for (j, uj) in u.iter_mut().enumerate() {
            *uj = input.input(i * M + j);
        }
        for (r, (c, d)) in f.c.iter().zip(&f.d).enumerate() {
            output.output(i * P + r, dot(d, &u) + dot(c, s));
        }
        *s = std::array::from_fn(|r| flush_tiny(dot(&f.a[r], s) + dot(&f.b[r], &u)));
    }
}

/// The adjoint recursion of the module docs; same arithmetic as the dynamic one.
#[inline(always)]
fn adjoint_run<const K: usize, const M: usize, const P: usize>(
    v: &[f64],
    y: &mut [f64],
    len: usize,
    coefficients: impl Fn(usize) -> Fixed<K, M, P>,
) {
    let mut q = [0.0; K];
    for k in (0..len).rev() {
        let f = coefficients(k);
        let vk: [f64; P] = std::array::from_fn(|r| v[k * P + r]);
        for j in 0..M {
            y[k * M + j] =
                (0..P).map(|r| f.d[r][j] * vk[r]).sum::<f64>() + (0..K).map(|r| f.b[r][j] * q[r]).sum::<f64>();
        }
        let mut next: [f64; K] = std::array::from_fn(|j| (0..P).map(|r| f.c[r][j] * vk[r]).sum());
        for (row, qr) in f.a.iter().zip(&q) {
            next.iter_mut().zip(row).for_each(|(x, a)| *x += a * qr);
        }
        q = next.map(flush_tiny);
    }
}

#[cfg(test)]
mod tests {
    use super::super::{random_stable_mimo, StateSpace, TimeVaryingStateSpace};
    use super::*;

    fn second_order() -> StateSpace {
        StateSpace::siso(&[0.9, 0.1, -0.2, 0.8], &[0.0, 1.0], &[1.0, 0.0], 0.0, Some(0.01)).unwrap()
    }

    /// The dense block lower-triangular G from the definition Y = G U (columns = G e_k).
    fn dense_by_columns(r: &LiftedRealization, samples: usize) -> Vec<Vec<f64>> {
        let (m, p) = (r.inputs(), r.outputs());
        (0..samples * m)
            .map(|k| {
                let mut e = vec![0.0; samples * m];
                e[k] = 1.0;
                let mut y = vec![0.0; samples * p];
                r.apply(&e, &mut y);
                y
            })
            .collect()
    }

    #[test]
    fn decaying_states_never_turn_subnormal() {
        // g_k = 0.5^k passes 1e-308 at k ≈ 1023: every sample of the impulse response, the free
        // response and the adjoint is normal or exactly zero (STATE_FLUSH).
        let p = StateSpace::siso(&[0.5], &[1.0], &[1.0], 0.0, None).unwrap();
        let n = 5000;
        let normal_or_zero = |v: &[f64]| v.iter().all(|x| *x == 0.0 || x.is_normal());
        let g = p.markov_parameters(n).unwrap();
        assert!(normal_or_zero(&g) && g[2000] == 0.0 && g[100] == 0.5f64.powi(100));
        assert!(normal_or_zero(&p.free_response(&[1.0], n).unwrap()));
        let r = p.lifted_realization().unwrap();
        let mut v = vec![0.0; n];
        v[n - 1] = 1.0;
        let mut y = vec![0.0; n];
        r.apply_transpose(&v, &mut y);
        assert!(normal_or_zero(&y) && y[0] == 0.0);
    }

    #[test]
    fn adjoint_matches_inner_products() {
        let plants = [
            second_order().lifted_realization().unwrap(),
            random_stable_mimo(2, 2, 2, 1, false).lifted_realization().unwrap(), // fixed kernel
            random_stable_mimo(5, 3, 2, 2, true).lifted_realization().unwrap(),  // dynamic kernel
            TimeVaryingStateSpace::random_stable(3, 2, 2, 50, 3).lifted_realization().unwrap(),
            TimeVaryingStateSpace::random_stable(6, 1, 3, 50, 4).lifted_realization().unwrap(),
        ];
        for r in &plants {
            let samples = r.horizon().unwrap_or(50);
            let (m, p) = (r.inputs(), r.outputs());
            let u: Vec<f64> = (0..samples * m).map(|i| (i as f64 * 0.37).sin()).collect();
            let v: Vec<f64> = (0..samples * p).map(|i| (i as f64 * 0.11).cos()).collect();
            let (mut gu, mut gtv) = (vec![0.0; samples * p], vec![0.0; samples * m]);
            r.apply(&u, &mut gu);
            r.apply_transpose(&v, &mut gtv);
            let (lhs, rhs) = (dot(&gu, &v), dot(&u, &gtv));
            assert!((lhs - rhs).abs() < 1e-12 * lhs.abs().max(1.0), "{:?}: {lhs} vs {rhs}", r.dimensions());
        }
    }

    #[test]
    fn mimo_products_are_block_toeplitz_of_the_markov_matrices() {
        for (seed, (n, m, p, feedthrough)) in
            [(2, 2, 2, false), (3, 1, 2, true), (5, 3, 3, false), (4, 2, 2, true)].into_iter().enumerate()
        {
            let plant = random_stable_mimo(n, m, p, seed as u64 + 10, feedthrough);
            let r = plant.lifted_realization().unwrap();
            let samples = 9;
            let g = r.markov_parameters(samples).unwrap();
            let columns = dense_by_columns(&r, samples);
            for (col, y) in columns.iter().enumerate() {
                let (k, c) = (col / m, col % m);
                for (row, value) in y.iter().enumerate() {
                    let (i, rr) = (row / p, row % p);
                    let expected = if i >= k { g[((i - k) * p + rr) * m + c] } else { 0.0 };
                    assert!((value - expected).abs() < 1e-14, "({n},{m},{p}) G[{row},{col}] = {value} vs {expected}");
                }
            }
        }
    }

    #[test]
    fn constant_time_varying_plant_equals_the_invariant_one() {
        let plant = random_stable_mimo(3, 2, 2, 5, false);
        let (a, b, c, d) = plant.matrices();
        let samples = 40;
        let l = plant.relative_degree().unwrap();
        let repeat = |m: &nalgebra::DMatrix<f64>| -> Vec<f64> {
            (0..samples + l).flat_map(|_| super::super::row_major(m)).collect()
        };
        let dims = super::super::Dimensions { states: 3, inputs: 2, outputs: 2 };
        let ltv = TimeVaryingStateSpace::new(dims, &repeat(a), &repeat(b), &repeat(c), &repeat(d), None).unwrap();
        let (ri, rv) = (plant.lifted_realization().unwrap(), ltv.lifted_realization().unwrap());
        assert_eq!(rv.horizon(), Some(samples));
        let u: Vec<f64> = (0..samples * 2).map(|i| (i as f64 * 0.7).sin()).collect();
        let x0 = [0.3, -0.2, 0.5];
        let (yi, yv) = (ri.simulate(&u, &x0).unwrap(), rv.simulate(&u, &x0).unwrap());
        for (x, y) in yi.iter().zip(&yv) {
            assert!((x - y).abs() < 1e-13, "{x} vs {y}");
        }
    }
}
