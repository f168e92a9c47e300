//! A discrete LTI filter F applied to a signal of N samples from the zero state, in three
//! modes. With h_0, h_1, … the impulse response of F and T(h) the N×N lower-triangular Toeplitz
//! matrix with first column h (the lifted F, as G is the lifted plant in eq. 14):
//!
//! ```text
//! causal:      y = T(h) x,                 y(t) = Σ_{s ≤ t} h_{t−s} x(s)                (L1)
//! lead k:      y = S_k T(h) x,             y(t) = (F x)(t + k) for t < N − k,
//!                                          y(t) = 0            for N − k ≤ t < N         (L2)
//! zero-phase:  y = R F R F x = T(h)ᵀ T(h) x                                            (L3)
//! reversed:    y = F R F R x = T(h) T(h)ᵀ x                                            (L3′)
//! ```
//!
//! with (S_k z)(t) = z(t + k) for t + k < N and 0 otherwise, and R the time reversal
//! (R x)(t) = x(N − 1 − t).
//!
//! * **Lead (L2).** The last k samples, which would need the error beyond the horizon, are set
//!   to zero: the lifted matrix is T(h) with its first k rows removed and k zero rows appended.
//!   (The alternative, running the filter k samples past the end on a zero input, would keep
//!   the filter's memory in those samples; zeros are chosen so that no sample of the update
//!   rests on an error that was not measured — the usual convention of the lifted P-type law
//!   u(t) += γ e(t + k).) Its transpose is T(h)ᵀ S_kᵀ: delay by k (zeros in front), then Fᵀ.
//! * **Zero-phase (L3)** is forward–backward filtering with zero initial state at both passes:
//!   filter, reverse, filter, reverse. For any Toeplitz T, R T R = Tᵀ, so R F R F = Fᵀ F:
//!   symmetric positive semi-definite, with frequency response |F(e^{iω})|² away from the ends.
//!   Filtering from zero states (rather than matching initial conditions as in Gustafsson's
//!   method) is what makes the lifted operator exactly Fᵀ F, which the convergence analysis needs.
//!   (L3′) is the other order, backward then forward (IterativeLearningControl2.jl's zero-phase
//!   filter): also symmetric positive semi-definite with the same response away from the ends,
//!   but it differs at the ends (a Q with a one-sample delay pins the first sample of T Tᵀ x
//!   and the last of Tᵀ T x to zero), which can decide where a run ends.
//! * **Fᵀ** is R F R: the same recursion run backwards in time.
//!
//! A filter is given either as a transfer function in descending powers of z (the convention
//! of MATLAB `tf`, `scipy.signal.dlti` and python-control),
//!
//! ```text
//! F(z) = (b_0 z^m + b_1 z^(m−1) + … + b_m) / (a_0 z^n + a_1 z^(n−1) + … + a_n),   a_0 ≠ 0,  (L4)
//! ```
//!
//! proper (m ≤ n, counting m from the first non-zero b; an improper F would need future input
//! and is refused), run in direct form II transposed with the b padded on the left to n + 1
//! coefficients (so the arrays are also the `lfilter` coefficients of z⁻¹), or as a state-space
//! realisation y(t) = C s(t) + D x(t), s(t+1) = A s(t) + B x(t), s(0) = 0 (no relative-degree
//! shift: h_0 = D, h_k = C A^(k−1) B).

use faer::Mat;

use crate::error::{ensure_finite, try_zeros, Error, Result};
use crate::lifted::{lower_toeplitz, LinearOperator};
use crate::plant::{dot, flush_tiny, positive, Dimensions, LiftedRealization, StateSpace};

/// A discrete LTI filter (L4), causal, from the zero state.
#[derive(Debug, Clone, PartialEq)]
pub struct Filter {
    form: Form,
}

#[derive(Debug, Clone, PartialEq)]
enum Form {
    /// Direct form II transposed of (L4) normalised to a_0 = 1: `a` holds a_1 … a_n, `b` holds
    /// b_0 … b_n (padded on the left).
    TransferFunction { b: Vec<f64>, a: Vec<f64> },
    /// y = C s + D x, s' = A s + B x with A row-major n×n.
    StateSpace { a: Vec<f64>, b: Vec<f64>, c: Vec<f64>, d: f64 },
}

impl Filter {
    /// F(z) = num(z) / den(z) in descending powers of z (L4). `name` is the argument as the
    /// public API spells it (`"L"`, `"Q"`), used in every error.
    pub fn transfer_function(name: &str, num: &[f64], den: &[f64]) -> Result<Self> {
        if num.is_empty() {
            return Err(Error::argument(name, "the numerator is empty; give at least one coefficient"));
        }
        if den.is_empty() {
            return Err(Error::argument(name, "the denominator is empty; give at least one coefficient"));
        }
        ensure_finite(name, num).map_err(|e| rename(e, name, "numerator"))?;
        ensure_finite(name, den).map_err(|e| rename(e, name, "denominator"))?;
        if den[0] == 0.0 {
            return Err(Error::argument(
                name,
                "the leading denominator coefficient a_0 is 0; coefficients are in descending powers \
                 of z, so a_0 must be non-zero (drop leading zeros)",
            ));
        }
        let leading_zeros = num.iter().take_while(|v| **v == 0.0).count();
        let num = &num[leading_zeros.min(num.len() - 1)..];
        let (m, n) = (num.len() - 1, den.len() - 1);
        if m > n {
            return Err(Error::argument(
                name,
                format!(
                    "is improper: the numerator has degree {m} > the denominator's {n}, so the filter \
                     would need future input (use a lead for a non-causal advance)"
                ),
            ));
        }
        let a0 = den[0];
        let mut b = vec![0.0; n + 1];
        b[n - m..].iter_mut().zip(num).for_each(|(bi, v)| *bi = v / a0);
        let a: Vec<f64> = den[1..].iter().map(|v| v / a0).collect();
        if b.iter().chain(&a).any(|v| !v.is_finite()) {
            return Err(Error::argument(name, format!("dividing by a_0 = {a0:e} overflows the coefficients")));
        }
        Ok(Filter { form: Form::TransferFunction { b, a } })
    }

    /// The static gain F(z) = `gain`.
    pub fn gain(name: &str, gain: f64) -> Result<Self> {
        Filter::transfer_function(name, &[gain], &[1.0])
    }

    /// F from a state-space realisation (its D is h_0; no relative-degree shift).
    pub fn state_space(plant: &StateSpace) -> Self {
        let (a, b, c, d) = plant.matrices();
        let n = plant.order();
        Filter {
            form: Form::StateSpace {
                a: (0..n).flat_map(|i| (0..n).map(move |j| (i, j))).map(|(i, j)| a[(i, j)]).collect(),
                b: b.as_slice().to_vec(),
                c: c.as_slice().to_vec(),
                d: d[(0, 0)],
            },
        }
    }

    /// The number of states of the realisation (n of (L4), or of A).
    pub fn order(&self) -> usize {
        match &self.form {
            Form::TransferFunction { a, .. } => a.len(),
            Form::StateSpace { b, .. } => b.len(),
        }
    }

    /// A state-space realisation (A row-major n×n, B, C, D) of F from the zero state, with
    /// h_0 = D and h_k = C A^(k−1) B. The transfer-function form is its direct form II
    /// transposed: A = [−a | I; 0], B_i = b_(i+1) − a_(i+1) b_0, C = e_1ᵀ, D = b_0.
    pub fn realization(&self) -> (Vec<f64>, Vec<f64>, Vec<f64>, f64) {
        match &self.form {
            Form::TransferFunction { b, a } => {
                let n = a.len();
                let mut am = vec![0.0; n * n];
                for i in 0..n {
                    am[i * n] = -a[i];
                    if i + 1 < n {
                        am[i * n + i + 1] = 1.0;
                    }
                }
                let bm = (0..n).map(|i| b[i + 1] - a[i] * b[0]).collect();
                let cm = (0..n).map(|i| if i == 0 { 1.0 } else { 0.0 }).collect();
                (am, bm, cm, b[0])
            }
            Form::StateSpace { a, b, c, d } => (a.clone(), b.clone(), c.clone(), *d),
        }
    }

    /// h_0 … h_(count−1), the first column of T(h).
    pub fn impulse_response(&self, count: usize) -> Result<Vec<f64>> {
        positive("n", count)?;
        let mut h = try_zeros("n", count)?;
        h[0] = 1.0;
        self.dispatch(Forward(&mut h));
        if h.iter().all(|v| v.is_finite()) {
            Ok(h)
        } else {
            Err(Error::Numerical(format!("the filter's impulse response overflows within {count} samples")))
        }
    }
}

fn rename(err: Error, name: &str, part: &str) -> Error {
    match err {
        Error::Argument { message, .. } => Error::argument(name, format!("{part}: {message}")),
        other => other,
    }
}

/// One sample at a time of a filter from the zero state.
pub(crate) trait Step {
    fn step(&mut self, x: f64) -> f64;
}

/// One pass of a stepper over a signal, monomorphised for each stepper type.
pub(crate) trait Pass {
    fn run(self, stepper: impl Step);
}

/// Direct form II transposed with the K states in registers:
/// y = b_0 x + z_0,  z_i ← z_(i+1) + b_(i+1) x − a_(i+1) y  (z_K ≡ 0).
struct TransferFunctionStep<const K: usize> {
    b0: f64,
    b: [f64; K],
    a: [f64; K],
    z: [f64; K],
}

impl<const K: usize> Step for TransferFunctionStep<K> {
    #[inline(always)]
    fn step(&mut self, x: f64) -> f64 {
        let y = self.b0 * x + self.z.first().copied().unwrap_or(0.0);
        for i in 0..K {
            let carry = if i + 1 < K { self.z[i + 1] } else { 0.0 };
            self.z[i] = flush_tiny(carry + self.b[i] * x - self.a[i] * y);
        }
        y
    }
}

/// Direct form II transposed of any order.
struct TransferFunctionStepDynamic<'f> {
    b: &'f [f64],
    a: &'f [f64],
    z: Vec<f64>,
}

impl Step for TransferFunctionStepDynamic<'_> {
    #[inline]
    fn step(&mut self, x: f64) -> f64 {
        let n = self.a.len();
        let y = self.b[0] * x + self.z[0];
        for i in 0..n {
            let carry = if i + 1 < n { self.z[i + 1] } else { 0.0 };
            self.z[i] = flush_tiny(carry + self.b[i + 1] * x - self.a[i] * y);
        }
        y
    }
}

/// y = C s + D x, s ← A s + B x with the K states in registers.
struct StateSpaceStep<const K: usize> {
    a: [[f64; K]; K],
    b: [f64; K],
    c: [f64; K],
    d: f64,
    s: [f64; K],
}

impl<const K: usize> Step for StateSpaceStep<K> {
    #[inline(always)]
    fn step(&mut self, x: f64) -> f64 {
        let y = self.d * x + dot(&self.c, &self.s);
        self.s = std::array::from_fn(|r| flush_tiny(dot(&self.a[r], &self.s) + self.b[r] * x));
        y
    }
}

/// The state-space step of any order.
struct StateSpaceStepDynamic<'f> {
    a: &'f [f64],
    b: &'f [f64],
    c: &'f [f64],
    d: f64,
    s: Vec<f64>,
    next: Vec<f64>,
}

impl Step for StateSpaceStepDynamic<'_> {
    #[inline]
    fn step(&mut self, x: f64) -> f64 {
        let n = self.b.len();
        let y = self.d * x + dot(self.c, &self.s);
        for (r, nr) in self.next.iter_mut().enumerate() {
            *nr = flush_tiny(dot(&self.a[r * n..(r + 1) * n], &self.s) + self.b[r] * x);
        }
        std::mem::swap(&mut self.s, &mut self.next);
        y
    }
}

impl Filter {
    /// Runs `pass` with the stepper of this filter: the state in registers up to order 4.
    pub(crate) fn dispatch(&self, pass: impl Pass) {
        fn tf<const K: usize>(b: &[f64], a: &[f64]) -> TransferFunctionStep<K> {
            TransferFunctionStep {
                b0: b[0],
                b: std::array::from_fn(|i| b[i + 1]),
                a: std::array::from_fn(|i| a[i]),
                z: [0.0; K],
            }
        }
        fn ss<const K: usize>(a: &[f64], b: &[f64], c: &[f64], d: f64) -> StateSpaceStep<K> {
            StateSpaceStep {
                a: std::array::from_fn(|r| std::array::from_fn(|j| a[r * K + j])),
                b: std::array::from_fn(|r| b[r]),
                c: std::array::from_fn(|r| c[r]),
                d,
                s: [0.0; K],
            }
        }
        match &self.form {
            Form::TransferFunction { b, a } => match a.len() {
                0 => pass.run(tf::<0>(b, a)),
                1 => pass.run(tf::<1>(b, a)),
                2 => pass.run(tf::<2>(b, a)),
                3 => pass.run(tf::<3>(b, a)),
                4 => pass.run(tf::<4>(b, a)),
                n => pass.run(TransferFunctionStepDynamic { b, a, z: vec![0.0; n] }),
            },
            Form::StateSpace { a, b, c, d } => match b.len() {
                1 => pass.run(ss::<1>(a, b, c, *d)),
                2 => pass.run(ss::<2>(a, b, c, *d)),
                3 => pass.run(ss::<3>(a, b, c, *d)),
                4 => pass.run(ss::<4>(a, b, c, *d)),
                n => pass.run(StateSpaceStepDynamic { a, b, c, d: *d, s: vec![0.0; n], next: vec![0.0; n] }),
            },
        }
    }
}

impl Filter {
    /// [`Self::realization`] as a lifted realisation of relative degree 0 (`crate::plant`:
    /// Y_i = D x_i + C s(i), s(i+1) = A s(i) + B x_i), for the chunked recursion; `None` for a
    /// static gain (no state).
    fn lifted_realization(&self) -> Option<LiftedRealization> {
        let states = self.order();
        (states > 0).then(|| {
            let (a, b, c, d) = self.realization();
            LiftedRealization::invariant(Dimensions { states, inputs: 1, outputs: 1 }, 0, a, b, c, vec![d])
        })
    }
}

/// `buf ← T(h) buf`.
struct Forward<'b>(&'b mut [f64]);

impl Pass for Forward<'_> {
    fn run(self, mut stepper: impl Step) {
        self.0.iter_mut().for_each(|v| *v = stepper.step(*v));
    }
}

/// `buf ← T(h)ᵀ buf = R T(h) R buf`.
struct Backward<'b>(&'b mut [f64]);

impl Pass for Backward<'_> {
    fn run(self, mut stepper: impl Step) {
        self.0.iter_mut().rev().for_each(|v| *v = stepper.step(*v));
    }
}

/// [`Backward`] that also reports whether every value it wrote is finite (the check of a
/// learning update, in the same pass).
pub(crate) struct BackwardChecked<'b>(pub &'b mut [f64], pub &'b mut bool);

impl Pass for BackwardChecked<'_> {
    fn run(self, mut stepper: impl Step) {
        let mut finite = true;
        self.0.iter_mut().rev().for_each(|v| {
            *v = stepper.step(*v);
            finite &= v.is_finite();
        });
        *self.1 = finite;
    }
}

/// The identity as a stepper (no filter).
pub(crate) struct Identity;

impl Step for Identity {
    #[inline(always)]
    fn step(&mut self, x: f64) -> f64 {
        x
    }
}

/// `buf ← S_k T(h) buf` (L2): output i is written to i − k, after input i − k was read.
struct Advanced<'b>(&'b mut [f64], usize);

impl Pass for Advanced<'_> {
    fn run(self, mut stepper: impl Step) {
        let (buf, k) = (self.0, self.1);
        let len = buf.len();
        for &v in &buf[..k.min(len)] {
            stepper.step(v);
        }
        for i in k..len {
            buf[i - k] = stepper.step(buf[i]);
        }
        buf[len - k..].fill(0.0);
    }
}

/// How a [`FilterOperator`] applies its filter: (L1)–(L3).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FilterMode {
    /// (L2): y(t) = (F x)(t + k), the last k samples zero; `Lead(0)` is the causal (L1).
    Lead(usize),
    /// (L3): y = Fᵀ F x, forward–backward from zero states.
    ZeroPhase,
    /// (L3′): y = F Fᵀ x, backward–forward from zero states.
    ZeroPhaseReversed,
}

/// A [`Filter`] in a [`FilterMode`] over a horizon of `dim` samples: a lifted operator applied
/// by recursion in O(N n) (transfer function) or O(N n²) (state space), with its transpose.
#[derive(Debug, Clone, PartialEq)]
pub struct FilterOperator {
    filter: Filter,
    mode: FilterMode,
    dim: usize,
}

impl FilterOperator {
    /// Checks the horizon (`n` > 0) and the lead (< N, named `lead`).
    pub fn new(filter: Filter, mode: FilterMode, dim: usize) -> Result<Self> {
        positive("n", dim)?;
        if let FilterMode::Lead(k) = mode {
            if k >= dim {
                return Err(Error::argument(
                    "lead",
                    format!("is {k} samples, but the horizon has only N = {dim}; the lead must be < N"),
                ));
            }
        }
        Ok(FilterOperator { filter, mode, dim })
    }

    /// The filter.
    pub fn filter(&self) -> &Filter {
        &self.filter
    }

    /// The mode.
    pub fn mode(&self) -> FilterMode {
        self.mode
    }

    /// `buf ← M buf` for the lifted matrix M of the mode (no allocation beyond the n states).
    pub fn apply_in_place(&self, buf: &mut [f64]) {
        assert_eq!(buf.len(), self.dim, "FilterOperator: the signal has the wrong length");
        match self.mode {
            FilterMode::Lead(0) => self.filter.dispatch(Forward(buf)),
            FilterMode::Lead(k) => self.filter.dispatch(Advanced(buf, k)),
            FilterMode::ZeroPhase => {
                self.filter.dispatch(Forward(buf));
                self.filter.dispatch(Backward(buf));
            }
            FilterMode::ZeroPhaseReversed => {
                self.filter.dispatch(Backward(buf));
                self.filter.dispatch(Forward(buf));
            }
        }
    }

    /// `out ← M x` by the chunked recursion (`LiftedRealization::stream_chunked`, eqs. C1–C3
    /// of `crate::plant::chunked`), within rounding of [`Self::apply_in_place`], for the causal
    /// mode and both zero-phase orders (Tᵀ = R T R: the reversed signal read in index order);
    /// `x` is overwritten. `false`, with nothing written, for a lead or a static gain (the
    /// callers use [`Self::apply_into`]).
    fn apply_chunked(&self, x: &mut [f64], out: &mut [f64]) -> bool {
        assert!(x.len() == self.dim && out.len() == self.dim, "FilterOperator: the signal has the wrong length");
        let Some(system) =
            self.filter.lifted_realization().filter(|_| !matches!(self.mode, FilterMode::Lead(k) if k > 0))
        else {
            return false;
        };
        let (n, last) = (self.dim, self.dim - 1);
        let mut state = vec![0.0; system.order()];
        let mut pass = |from: &[f64], to: &mut [f64], reversed: bool| {
            state.fill(0.0);
            if reversed {
                system.stream_chunked(&mut state, n, |k| from[last - k], |k, v| to[k] = v);
            } else {
                system.stream_chunked(&mut state, n, |k| from[k], |k, v| to[k] = v);
            }
        };
        match self.mode {
            FilterMode::Lead(_) => pass(x, out, false),
            FilterMode::ZeroPhase => {
                pass(x, out, false); // T x
                pass(out, x, true); // T R (T x) = R Tᵀ T x
                out.iter_mut().zip(x.iter().rev()).for_each(|(o, v)| *o = *v);
            }
            FilterMode::ZeroPhaseReversed => {
                pass(x, out, true); // T R x = R Tᵀ x
                pass(out, x, true); // T Tᵀ x
                out.copy_from_slice(x);
            }
        }
        true
    }

    /// `out ← M x`: by [`Self::apply_chunked`] when `chunked` and it has a chunked pass, else
    /// by [`Self::apply_in_place`] on `out`; `x` is overwritten either way (scratch).
    pub(crate) fn apply_into(&self, x: &mut [f64], out: &mut [f64], chunked: bool) {
        if !(chunked && self.apply_chunked(x, out)) {
            out.copy_from_slice(x);
            self.apply_in_place(out);
        }
    }

    /// `buf ← Mᵀ buf`.
    pub fn apply_transpose_in_place(&self, buf: &mut [f64]) {
        assert_eq!(buf.len(), self.dim, "FilterOperator: the signal has the wrong length");
        match self.mode {
            FilterMode::Lead(k) => {
                buf.copy_within(..self.dim - k, k);
                buf[..k].fill(0.0);
                self.filter.dispatch(Backward(buf));
            }
            FilterMode::ZeroPhase | FilterMode::ZeroPhaseReversed => self.apply_in_place(buf),
        }
    }

    /// The lifted matrix of the mode from the impulse response (the test oracle of (L1)–(L3)),
    /// refused beyond [`crate::lifted::DENSE_MAX_DIM`].
    pub fn to_dense(&self) -> Result<Mat<f64>> {
        let n = self.dim;
        let t = lower_toeplitz(&self.filter.impulse_response(n)?)?;
        Ok(match self.mode {
            FilterMode::Lead(k) => Mat::from_fn(n, n, |i, j| if i + k < n { t[(i + k, j)] } else { 0.0 }),
            FilterMode::ZeroPhase => t.transpose() * &t,
            FilterMode::ZeroPhaseReversed => &t * t.transpose(),
        })
    }
}

impl LinearOperator for FilterOperator {
    fn rows(&self) -> usize {
        self.dim
    }
    fn cols(&self) -> usize {
        self.dim
    }
    fn apply(&self, x: &[f64], y: &mut [f64]) {
        y.copy_from_slice(x);
        self.apply_in_place(y);
    }
    fn apply_transpose(&self, x: &[f64], y: &mut [f64]) {
        y.copy_from_slice(x);
        self.apply_transpose_in_place(y);
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use rand::rngs::StdRng;
    use rand::{Rng, SeedableRng};

    /// The coefficients of Π (z − r_i) (descending powers), for real roots and conjugate pairs
    /// ρ e^{±iθ} given as (ρ, θ).
    pub(crate) fn poly_from_roots(real: &[f64], pairs: &[(f64, f64)]) -> Vec<f64> {
        let mut p = vec![1.0];
        let mul = |p: &[f64], q: &[f64]| {
            let mut r = vec![0.0; p.len() + q.len() - 1];
            for (i, pi) in p.iter().enumerate() {
                for (j, qj) in q.iter().enumerate() {
                    r[i + j] += pi * qj;
                }
            }
            r
        };
        for r in real {
            p = mul(&p, &[1.0, -r]);
        }
        for (rho, theta) in pairs {
            p = mul(&p, &[1.0, -2.0 * rho * theta.cos(), rho * rho]);
        }
        p
    }

    /// A random stable proper filter of order 0…6 (both sides of the register/vector split at 4;
    /// poles of modulus < 0.95) with a random
    /// numerator of degree ≤ the order, a_0 random (not 1) to exercise the normalisation.
    pub(crate) fn random_filter(rng: &mut StdRng) -> (Vec<f64>, Vec<f64>) {
        let order = rng.random_range(0..=6usize);
        let pairs: Vec<(f64, f64)> = (0..order / 2)
            .map(|_| (rng.random_range(0.1..0.95), rng.random_range(0.0..std::f64::consts::PI)))
            .collect();
        let real: Vec<f64> = (0..order % 2).map(|_| rng.random_range(-0.95..0.95)).collect();
        let a0 = rng.random_range(0.5..2.0);
        let den: Vec<f64> = poly_from_roots(&real, &pairs).iter().map(|v| v * a0).collect();
        let m = rng.random_range(0..=order);
        let num: Vec<f64> = (0..=m).map(|_| rng.random_range(-1.0..1.0)).collect();
        (num, den)
    }

    /// h by the power series of b(z⁻¹)/a(z⁻¹) (long division), independent of the recursion.
    fn series(num: &[f64], den: &[f64], count: usize) -> Vec<f64> {
        let n = den.len() - 1;
        let mut b = vec![0.0; n + 1];
        b[n + 1 - num.len()..].copy_from_slice(num);
        let mut h = vec![0.0; count];
        for k in 0..count {
            let bk = if k <= n { b[k] } else { 0.0 };
            let acc: f64 = (1..=n.min(k)).map(|i| den[i] * h[k - i]).sum();
            h[k] = (bk - acc) / den[0];
        }
        h
    }

    fn matvec(m: &Mat<f64>, x: &[f64]) -> Vec<f64> {
        (0..m.nrows()).map(|i| (0..m.ncols()).map(|j| m[(i, j)] * x[j]).sum()).collect()
    }

    fn matvec_t(m: &Mat<f64>, x: &[f64]) -> Vec<f64> {
        (0..m.ncols()).map(|j| (0..m.nrows()).map(|i| m[(i, j)] * x[i]).sum()).collect()
    }

    pub(crate) fn assert_close(got: &[f64], want: &[f64], rtol: f64, what: &str) {
        let scale = want.iter().fold(0.0f64, |m, v| m.max(v.abs())).max(f64::MIN_POSITIVE);
        for (i, (g, w)) in got.iter().zip(want).enumerate() {
            assert!((g - w).abs() <= rtol * scale, "{what}: entry {i}: {g} vs {w} (scale {scale})");
        }
        assert_eq!(got.len(), want.len(), "{what}: lengths");
    }

    #[test]
    fn the_chunked_pass_is_the_sequential_one_within_rounding() {
        // Random stable filters of order 0–6 (beyond 4 the chunked recursion runs sequentially)
        // and a state-space filter, N = 40 (one short segment) and 3001 (several), in the causal
        // mode and both zero-phase orders: every entry within 1e-12 of the largest; a lead or a
        // static gain has no chunked pass (nothing written); and the chunks do run somewhere
        // (some entry differs in its bits).
        let mut rng = StdRng::seed_from_u64(17);
        let plant = StateSpace::siso(&[0.9, 0.2, -0.1, 0.6], &[1.0, 0.5], &[0.3, -0.2], 0.1, None).unwrap();
        let mut filters: Vec<Filter> = (0..12)
            .map(|_| {
                let (num, den) = random_filter(&mut rng);
                Filter::transfer_function("Q", &num, &den).unwrap()
            })
            .collect();
        filters.push(Filter::state_space(&plant));
        let mut differs = 0;
        for filter in &filters {
            for n in [40usize, 3001] {
                let x: Vec<f64> = (0..n).map(|i| (i as f64 * 0.37).sin() + 0.1 * (i % 7) as f64).collect();
                for mode in
                    [FilterMode::Lead(0), FilterMode::ZeroPhase, FilterMode::ZeroPhaseReversed, FilterMode::Lead(2)]
                {
                    let op = FilterOperator::new(filter.clone(), mode, n).unwrap();
                    let mut want = x.clone();
                    op.apply_in_place(&mut want);
                    let (mut scratch, mut got) = (x.clone(), vec![f64::NAN; n]);
                    let chunked = op.apply_chunked(&mut scratch, &mut got);
                    let case = format!("order {} N = {n} {mode:?}", filter.order());
                    if matches!(mode, FilterMode::Lead(2)) || filter.order() == 0 {
                        assert!(!chunked && got.iter().all(|v| v.is_nan()), "{case}: a chunked pass ran");
                        continue;
                    }
                    assert!(chunked, "{case}");
                    assert_close(&got, &want, 1e-12, &case);
                    differs += usize::from(got != want);
                }
            }
        }
        assert!(differs > 0, "every chunked pass was the sequential one bit for bit");
    }

    #[test]
    fn impulse_response_is_the_power_series() {
        let mut rng = StdRng::seed_from_u64(15);
        for _ in 0..50 {
            let (num, den) = random_filter(&mut rng);
            let f = Filter::transfer_function("L", &num, &den).unwrap();
            let h = f.impulse_response(40).unwrap();
            assert_close(&h, &series(&num, &den, 40), 1e-12, "series");
        }
        // First-order low-pass (1 − α) z / (z − α): h_k = (1 − α) α^k.
        let alpha = 0.8;
        let h =
            Filter::transfer_function("Q", &[1.0 - alpha, 0.0], &[1.0, -alpha]).unwrap().impulse_response(30).unwrap();
        let closed: Vec<f64> = (0..30).map(|k| (1.0 - alpha) * alpha.powi(k)).collect();
        assert_close(&h, &closed, 1e-14, "low-pass");
    }

    #[test]
    fn state_space_filter_has_markov_impulse_response() {
        for seed in 0..10 {
            let p = crate::plant::random_stable_plant(1 + (seed as usize % 5), seed, 0.3 * seed as f64 - 1.0);
            let h = Filter::state_space(&p).impulse_response(25).unwrap();
            let (a, b, c, d) = p.matrices();
            let want: Vec<f64> =
                (0..25).map(|k| if k == 0 { d[(0, 0)] } else { (c * a.pow(k as u32 - 1) * b)[(0, 0)] }).collect();
            assert_close(&h, &want, 1e-12, "C A^(k-1) B");
        }
    }

    #[test]
    fn recursions_match_the_dense_lifted_matrices() {
        let mut rng = StdRng::seed_from_u64(1515);
        for trial in 0..120 {
            let (num, den) = random_filter(&mut rng);
            let filter = if trial % 4 == 3 {
                let p = crate::plant::random_stable_plant(rng.random_range(1..6), trial, rng.random_range(-1.0..1.0));
                Filter::state_space(&p)
            } else {
                Filter::transfer_function("L", &num, &den).unwrap()
            };
            let n = rng.random_range(1..60usize);
            let mode = match trial % 4 {
                0 => FilterMode::Lead(0),
                1 => FilterMode::Lead(rng.random_range(0..n)),
                2 => FilterMode::ZeroPhase,
                _ => FilterMode::ZeroPhaseReversed,
            };
            let op = FilterOperator::new(filter.clone(), mode, n).unwrap();
            // The oracle from the independent impulse response (series or C A^(k−1) B).
            let h = if trial % 4 == 3 { filter.impulse_response(n).unwrap() } else { series(&num, &den, n) };
            let t = lower_toeplitz(&h).unwrap();
            let dense = match mode {
                FilterMode::Lead(k) => Mat::from_fn(n, n, |i, j| if i + k < n { t[(i + k, j)] } else { 0.0 }),
                FilterMode::ZeroPhase => Mat::from_fn(n, n, |i, j| (0..n).map(|s| t[(s, i)] * t[(s, j)]).sum()),
                FilterMode::ZeroPhaseReversed => Mat::from_fn(n, n, |i, j| (0..n).map(|s| t[(i, s)] * t[(j, s)]).sum()),
            };
            let x: Vec<f64> = (0..n).map(|_| rng.random_range(-1.0..1.0)).collect();
            let mut y = vec![0.0; n];
            op.apply(&x, &mut y);
            assert_close(&y, &matvec(&dense, &x), 1e-12, &format!("{mode:?} n={n}"));
            op.apply_transpose(&x, &mut y);
            assert_close(&y, &matvec_t(&dense, &x), 1e-12, &format!("{mode:?}ᵀ n={n}"));
            let oracle = op.to_dense().unwrap();
            let diff =
                (0..n).flat_map(|i| (0..n).map(move |j| (i, j))).map(|(i, j)| (oracle[(i, j)] - dense[(i, j)]).abs());
            let scale = (0..n).map(|i| dense[(i, i)].abs()).fold(1e-300, f64::max).max(1.0);
            assert!(diff.fold(0.0, f64::max) <= 1e-12 * scale, "to_dense {mode:?}");
        }
    }

    #[test]
    fn zero_phase_is_symmetric_positive_semidefinite() {
        let f = Filter::transfer_function("Q", &[0.2, 0.0], &[1.0, -0.8]).unwrap();
        let op = FilterOperator::new(f, FilterMode::ZeroPhase, 30).unwrap();
        let m = op.to_dense().unwrap();
        for i in 0..30 {
            for j in 0..30 {
                assert!((m[(i, j)] - m[(j, i)]).abs() <= 1e-15, "symmetry at {i},{j}");
            }
        }
        let mut rng = StdRng::seed_from_u64(3);
        for _ in 0..20 {
            let x: Vec<f64> = (0..30).map(|_| rng.random_range(-1.0..1.0)).collect();
            let mut y = vec![0.0; 30];
            op.apply(&x, &mut y);
            assert!(dot(&x, &y) >= 0.0);
        }
    }

    #[test]
    fn lead_of_a_gain_is_a_shift_with_zeros_at_the_end() {
        let op = FilterOperator::new(Filter::gain("L", 2.0).unwrap(), FilterMode::Lead(2), 5).unwrap();
        let mut y = vec![0.0; 5];
        op.apply(&[1.0, 2.0, 3.0, 4.0, 5.0], &mut y);
        assert_eq!(y, vec![6.0, 8.0, 10.0, 0.0, 0.0]);
        op.apply_transpose(&[1.0, 2.0, 3.0, 4.0, 5.0], &mut y);
        assert_eq!(y, vec![0.0, 0.0, 2.0, 4.0, 6.0]);
    }

    #[test]
    fn bad_filters_are_named() {
        let msg = |r: Result<Filter>| r.unwrap_err().to_string();
        let improper = msg(Filter::transfer_function("Q", &[1.0, 0.0, 0.0], &[1.0, 0.5]));
        assert!(improper.starts_with("Q:") && improper.contains("improper"), "{improper}");
        // Leading zeros of the numerator lower its degree: (0 z² + z) / (z + 0.5) is proper.
        assert!(Filter::transfer_function("Q", &[0.0, 1.0, 0.0], &[1.0, 0.5]).is_ok());
        let a0 = msg(Filter::transfer_function("L", &[1.0], &[0.0, 1.0]));
        assert!(a0.starts_with("L:") && a0.contains("a_0"), "{a0}");
        let nan = msg(Filter::transfer_function("L", &[f64::NAN], &[1.0]));
        assert!(nan.starts_with("L: numerator"), "{nan}");
        let inf = msg(Filter::transfer_function("Q", &[1.0], &[1.0, f64::INFINITY]));
        assert!(inf.starts_with("Q: denominator"), "{inf}");
        assert!(msg(Filter::transfer_function("L", &[], &[1.0])).starts_with("L:"));
        assert!(msg(Filter::transfer_function("L", &[1.0], &[])).starts_with("L:"));
        let f = Filter::gain("L", 1.0).unwrap();
        let lead = FilterOperator::new(f.clone(), FilterMode::Lead(10), 10).unwrap_err().to_string();
        assert!(lead.starts_with("lead:"), "{lead}");
        assert!(FilterOperator::new(f.clone(), FilterMode::Lead(9), 10).is_ok());
        assert!(FilterOperator::new(f, FilterMode::ZeroPhase, 0).unwrap_err().to_string().starts_with("n:"));
    }
}
