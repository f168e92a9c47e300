//! The lifted operator G of eq. 14 — for a time-invariant plant the block lower-triangular
//! Toeplitz matrix of the Markov matrices g_l … g_(l+N−1) (each p×m), for a time-varying one
//! block lower-triangular without Toeplitz structure — acting on time-major stacked signals
//! (`U = [u(0); …; u(N−1)]`, N·m entries; `Y`, N·p entries: entry (i·p + r, k·m + c) of G is
//! the response of output r at sample i to input c at sample k). Its forms:
//!
//! * [`LiftedOperator::from_plant`] / [`LiftedOperator::from_time_varying`]: the state-space
//!   recursion forward for G v and the adjoint recursion backwards for Gᵀ v,
//!   O(N n (n + m + p)) — the default;
//! * [`LiftedOperator::from_markov_blocks`] with [`Method::Fft`]: block circulant embedding,
//!   O(p m N log N), for plants known only by (measured) Markov parameters;
//! * [`Method::Dense`]: the explicit matrix (faer), O(N² p m) time and memory, for checks and
//!   small N (also for a time-varying plant).

use std::sync::Arc;

use faer::Mat;
use realfft::num_complex::Complex;
use realfft::{ComplexToReal, RealFftPlanner, RealToComplex};

use crate::error::{all_finite, ensure_finite, ensure_len, Error, Result};
use crate::plant::{positive, Inputs, LiftedRealization, Simulation, StateSpace, TimeVaryingStateSpace};

/// Largest number of rows or columns for which a dense matrix is formed (8·N² bytes: 800 MB
/// at this limit).
pub const DENSE_MAX_DIM: usize = 10_000;

/// A real linear operator applied without forming its matrix.
pub trait LinearOperator: Send + Sync {
    /// Number of rows: the length of `G x`.
    fn rows(&self) -> usize;
    /// Number of columns: the length of `x`.
    fn cols(&self) -> usize;
    /// `y = G x`; `x` has [`LinearOperator::cols`] entries and `y` [`LinearOperator::rows`].
    fn apply(&self, x: &[f64], y: &mut [f64]);
    /// `y = Gᵀ x`; `x` has [`LinearOperator::rows`] entries and `y` [`LinearOperator::cols`].
    fn apply_transpose(&self, x: &[f64], y: &mut [f64]);
    /// The state-space realisation behind `apply`, if any (lets loops fuse per-sample work
    /// into the simulation).
    fn realization(&self) -> Option<&LiftedRealization> {
        None
    }
}

/// How an operator built from Markov parameters applies itself.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Method {
    /// State-space recursion (only from a plant).
    Recursion,
    /// Circulant embedding with real FFTs.
    Fft,
    /// Explicit dense matrix.
    Dense,
}

impl Method {
    /// Parses the names used by the Python API.
    pub fn parse(name: &str) -> Result<Self> {
        match name {
            "recursion" => Ok(Method::Recursion),
            "fft" => Ok(Method::Fft),
            "dense" => Ok(Method::Dense),
            other => Err(Error::argument(
                "method",
                format!("unknown method {other:?}; expected \"recursion\", \"fft\" or \"dense\""),
            )),
        }
    }

    /// The name used by the Python API.
    pub fn name(self) -> &'static str {
        match self {
            Method::Recursion => "recursion",
            Method::Fft => "fft",
            Method::Dense => "dense",
        }
    }
}

/// The shape of a lifted operator: N samples, m inputs, p outputs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shape {
    pub horizon: usize,
    pub inputs: usize,
    pub outputs: usize,
}

impl Shape {
    fn rows(self) -> usize {
        self.horizon * self.outputs
    }
    fn cols(self) -> usize {
        self.horizon * self.inputs
    }
}

/// G v by block circulant embedding: each p×m channel pair (r, c) of G is the leading N×N
/// block of the L×L circulant matrix of `[g_rc, 0 … 0]` with L ≥ 2N − 1, so output r of G v is
/// the first N entries of `ifft(Σ_c fft(g_rc) · fft(v_c))` and input c of Gᵀ v those of
/// `ifft(Σ_r conj(fft(g_rc)) · fft(v_r))` (circular correlations).
pub struct ToeplitzFft {
    shape: Shape,
    len: usize,
    /// One spectrum per channel pair, row-major over (r, c).
    spectra: Vec<Vec<Complex<f64>>>,
    forward: Arc<dyn RealToComplex<f64>>,
    inverse: Arc<dyn ComplexToReal<f64>>,
}

/// The smallest even 2^a 3^b 5^c ≥ `min` (fast sizes for rustfft).
pub(crate) fn fast_even_len(min: usize) -> usize {
    let mut len = min.max(2);
    loop {
        let mut m = len;
        for p in [2, 3, 5] {
            while m % p == 0 {
                m /= p;
            }
        }
        if m == 1 && len % 2 == 0 {
            return len;
        }
        len += 1;
    }
}

impl ToeplitzFft {
    /// Plans the transforms and stores the spectra of the zero-padded Markov sequences;
    /// `g` holds N blocks of p×m (row-major).
    pub fn new(g: &[f64], outputs: usize, inputs: usize) -> Self {
        let shape = Shape { horizon: g.len() / (outputs * inputs), inputs, outputs };
        let dim = shape.horizon;
        let len = fast_even_len(2 * dim - 1);
        let mut planner = RealFftPlanner::<f64>::new();
        let forward = planner.plan_fft_forward(len);
        let inverse = planner.plan_fft_inverse(len);
        let scale = 1.0 / len as f64;
        let spectra = (0..outputs * inputs)
            .map(|pair| {
                let mut padded = vec![0.0; len];
                padded.iter_mut().zip(g.iter().skip(pair).step_by(outputs * inputs)).for_each(|(x, v)| *x = *v);
                let mut spectrum = forward.make_output_vec();
                forward.process(&mut padded, &mut spectrum).expect("buffer sizes come from the plan");
                spectrum.iter_mut().for_each(|z| *z *= scale);
                spectrum
            })
            .collect();
        ToeplitzFft { shape, len, spectra, forward, inverse }
    }

    fn product(&self, x: &[f64], y: &mut [f64], conjugate: bool) {
        let Shape { horizon: dim, inputs: m, outputs: p } = self.shape;
        let (from, to) = if conjugate { (p, m) } else { (m, p) };
        let mut padded = vec![0.0; self.len];
        let transforms: Vec<Vec<Complex<f64>>> = (0..from)
            .map(|c| {
                padded[..dim].iter_mut().zip(x.iter().skip(c).step_by(from)).for_each(|(a, v)| *a = *v);
                padded[dim..].fill(0.0);
                let mut z = self.forward.make_output_vec();
                self.forward.process(&mut padded, &mut z).expect("buffer sizes come from the plan");
                z
            })
            .collect();
        for r in 0..to {
            let mut acc = self.forward.make_output_vec();
            for (c, z) in transforms.iter().enumerate() {
                let s = if conjugate { &self.spectra[c * m + r] } else { &self.spectra[r * m + c] };
                for ((a, zi), si) in acc.iter_mut().zip(z).zip(s) {
                    let term = zi * if conjugate { si.conj() } else { *si };
                    *a = if c == 0 { term } else { *a + term };
                }
            }
            // The imaginary parts of the DC and Nyquist bins are zero in exact arithmetic;
            // realfft refuses non-zero ones, so clear the rounding.
            acc[0].im = 0.0;
            if let Some(last) = acc.last_mut() {
                last.im = 0.0;
            }
            self.inverse.process(&mut acc, &mut padded).expect("buffer sizes come from the plan");
            y.iter_mut().skip(r).step_by(to).zip(&padded[..dim]).for_each(|(a, v)| *a = *v);
        }
    }
}

impl LinearOperator for ToeplitzFft {
    fn rows(&self) -> usize {
        self.shape.rows()
    }
    fn cols(&self) -> usize {
        self.shape.cols()
    }
    fn apply(&self, x: &[f64], y: &mut [f64]) {
        self.product(x, y, false);
    }
    fn apply_transpose(&self, x: &[f64], y: &mut [f64]) {
        self.product(x, y, true);
    }
}

/// An explicit block lower-triangular matrix (p×m blocks); products skip the zero blocks
/// above the diagonal.
pub struct DenseLifted {
    matrix: Mat<f64>,
    shape: Shape,
}

impl DenseLifted {
    /// The matrix.
    pub fn matrix(&self) -> &Mat<f64> {
        &self.matrix
    }
}

fn ensure_dense_size(rows: usize, cols: usize) -> Result<()> {
    if rows.max(cols) > DENSE_MAX_DIM {
        return Err(Error::TooLarge(format!(
            "a dense {rows}×{cols} matrix would take {:.1} GB; dense forms are limited to {DENSE_MAX_DIM} rows \
             and columns (use the matrix-free operator)",
            8.0 * rows as f64 * cols as f64 / 1e9
        )));
    }
    Ok(())
}

/// The lower-triangular Toeplitz matrix with first column `g`, refused beyond [`DENSE_MAX_DIM`].
pub fn lower_toeplitz(g: &[f64]) -> Result<Mat<f64>> {
    block_lower_toeplitz(g, 1, 1)
}

/// The block lower-triangular Toeplitz matrix of the p×m blocks in `g` (row-major, time-major),
/// entry (i·p + r, k·m + c) = g_(i−k)[r, c]; refused beyond [`DENSE_MAX_DIM`].
pub fn block_lower_toeplitz(g: &[f64], outputs: usize, inputs: usize) -> Result<Mat<f64>> {
    let (p, m) = (outputs, inputs);
    let n = g.len() / (p * m);
    ensure_dense_size(n * p, n * m)?;
    Ok(Mat::from_fn(n * p, n * m, |row, col| {
        let (i, r, k, c) = (row / p, row % p, col / m, col % m);
        if i >= k {
            g[((i - k) * p + r) * m + c]
        } else {
            0.0
        }
    }))
}

impl LinearOperator for DenseLifted {
    fn rows(&self) -> usize {
        self.matrix.nrows()
    }
    fn cols(&self) -> usize {
        self.matrix.ncols()
    }
    fn apply(&self, x: &[f64], y: &mut [f64]) {
        let Shape { inputs: m, outputs: p, .. } = self.shape;
        for (i, yi) in y.iter_mut().enumerate() {
            let row = self.matrix.row(i);
            *yi = (0..(i / p + 1) * m).map(|j| row[j] * x[j]).sum();
        }
    }
    fn apply_transpose(&self, x: &[f64], y: &mut [f64]) {
        let Shape { inputs: m, outputs: p, .. } = self.shape;
        let rows = self.matrix.nrows();
        for (j, yj) in y.iter_mut().enumerate() {
            let col = self.matrix.col(j);
            *yj = ((j / m) * p..rows).map(|i| col[i] * x[i]).sum();
        }
    }
}

/// The state-space recursion over a horizon of N samples.
pub struct Recursion {
    realization: LiftedRealization,
    shape: Shape,
}

impl LinearOperator for Recursion {
    fn rows(&self) -> usize {
        self.shape.rows()
    }
    fn cols(&self) -> usize {
        self.shape.cols()
    }
    fn apply(&self, x: &[f64], y: &mut [f64]) {
        self.realization.apply(x, y);
    }
    fn apply_transpose(&self, x: &[f64], y: &mut [f64]) {
        self.realization.apply_transpose(x, y);
    }
}

enum Form {
    Recursion(Recursion),
    Fft(ToeplitzFft),
    Dense(DenseLifted),
}

/// G of eq. 14 in one of its three forms, with its first block column kept (time-invariant
/// plants) for the spectral bounds.
pub struct LiftedOperator {
    form: Form,
    shape: Shape,
    markov: Option<Vec<f64>>,
}

impl LiftedOperator {
    /// The recursion form over `dim` samples (the default form).
    pub fn from_plant(plant: &StateSpace, dim: usize) -> Result<Self> {
        positive("n", dim)?;
        let realization = plant.lifted_realization()?;
        let markov = realization.markov_parameters(dim)?;
        let shape = Shape { horizon: dim, inputs: plant.inputs(), outputs: plant.outputs() };
        Ok(LiftedOperator { form: Form::Recursion(Recursion { realization, shape }), shape, markov: Some(markov) })
    }

    /// A time-varying plant's G over its lifted horizon N = T − l, as the recursion or, with
    /// [`Method::Dense`], the explicit matrix.
    pub fn from_time_varying(plant: &TimeVaryingStateSpace, method: Method) -> Result<Self> {
        let realization = plant.lifted_realization()?;
        let dims = realization.dimensions();
        let horizon = realization.horizon().expect("a time-varying realisation has a horizon");
        let shape = Shape { horizon, inputs: dims.inputs, outputs: dims.outputs };
        let recursion = Recursion { realization, shape };
        let form = match method {
            Method::Recursion => Form::Recursion(recursion),
            Method::Dense => Form::Dense(DenseLifted { matrix: dense_by_columns(&recursion)?, shape }),
            Method::Fft => {
                return Err(Error::argument(
                    "method",
                    "\"fft\" needs a Toeplitz G; a time-varying plant has none (use \"recursion\" or \"dense\")",
                ))
            }
        };
        Ok(LiftedOperator { form, shape, markov: None })
    }

    /// The recursion of a time-varying realisation built inside the crate (the convergence
    /// maps of [`crate::convergence`]), over its horizon.
    pub(crate) fn from_varying_realization(realization: LiftedRealization) -> Self {
        let dims = realization.dimensions();
        let horizon = realization.horizon().expect("a time-varying realisation has a horizon");
        let shape = Shape { horizon, inputs: dims.inputs, outputs: dims.outputs };
        LiftedOperator { form: Form::Recursion(Recursion { realization, shape }), shape, markov: None }
    }

    /// From the first column g_l … g_(l+N-1) of a single-input single-output G; `method` is
    /// [`Method::Fft`] or [`Method::Dense`].
    pub fn from_markov(g: &[f64], method: Method) -> Result<Self> {
        LiftedOperator::from_markov_blocks(g, 1, 1, method)
    }

    /// From the first block column: N Markov matrices of `outputs`×`inputs`, row-major and
    /// time-major; `method` is [`Method::Fft`] or [`Method::Dense`].
    pub fn from_markov_blocks(g: &[f64], outputs: usize, inputs: usize, method: Method) -> Result<Self> {
        if outputs == 0 || inputs == 0 {
            return Err(Error::argument("g", "needs at least one input and one output"));
        }
        if g.is_empty() {
            return Err(Error::argument("g", "is empty; need at least one Markov parameter"));
        }
        if g.len() % (outputs * inputs) != 0 {
            return Err(Error::argument(
                "g",
                format!("has {} entries, not a whole number of {outputs}×{inputs} Markov matrices", g.len()),
            ));
        }
        ensure_finite("g", g)?;
        let shape = Shape { horizon: g.len() / (outputs * inputs), inputs, outputs };
        let form = match method {
            Method::Fft => Form::Fft(ToeplitzFft::new(g, outputs, inputs)),
            Method::Dense => Form::Dense(DenseLifted { matrix: block_lower_toeplitz(g, outputs, inputs)?, shape }),
            Method::Recursion => {
                return Err(Error::argument(
                    "method",
                    "\"recursion\" needs a state-space plant; use from_plant, or \"fft\"/\"dense\"",
                ))
            }
        };
        Ok(LiftedOperator { form, shape, markov: Some(g.to_vec()) })
    }

    /// The form in use.
    pub fn method(&self) -> Method {
        match self.form {
            Form::Recursion(_) => Method::Recursion,
            Form::Fft(_) => Method::Fft,
            Form::Dense(_) => Method::Dense,
        }
    }

    /// N, m, p.
    pub fn shape(&self) -> Shape {
        self.shape
    }

    /// The number of samples N.
    pub fn horizon(&self) -> usize {
        self.shape.horizon
    }

    /// The number of inputs m.
    pub fn inputs(&self) -> usize {
        self.shape.inputs
    }

    /// The number of outputs p.
    pub fn outputs(&self) -> usize {
        self.shape.outputs
    }

    /// True for one input and one output.
    pub fn is_siso(&self) -> bool {
        self.shape.inputs == 1 && self.shape.outputs == 1
    }

    /// g_l … g_(l+N-1), the first block column of G (N blocks of p×m, row-major); `None` for a
    /// time-varying plant, whose G has no Toeplitz structure.
    pub fn markov_blocks(&self) -> Option<&[f64]> {
        self.markov.as_deref()
    }

    /// g_l … g_(l+N-1), the first column of a time-invariant single-input single-output G;
    /// any other operator is an error naming `argument` and what `what` needs.
    pub fn siso_markov(&self, argument: &str, what: &str) -> Result<&[f64]> {
        match &self.markov {
            Some(g) if self.is_siso() => Ok(g),
            _ => Err(Error::argument(
                argument,
                format!(
                    "{what} supports time-invariant single-input single-output operators so far; this one has {} \
                     input(s), {} output(s){}",
                    self.shape.inputs,
                    self.shape.outputs,
                    if self.markov.is_none() { " and is time-varying" } else { "" }
                ),
            )),
        }
    }

    fn operator(&self) -> &dyn LinearOperator {
        match &self.form {
            Form::Recursion(r) => r,
            Form::Fft(f) => f,
            Form::Dense(d) => d,
        }
    }

    /// `G x`, checking the argument.
    pub fn matvec(&self, x: &[f64]) -> Result<Vec<f64>> {
        self.checked(x, false)
    }

    /// `Gᵀ x`, checking the argument.
    pub fn rmatvec(&self, x: &[f64]) -> Result<Vec<f64>> {
        self.checked(x, true)
    }

    /// [`Self::matvec`] into the caller's `y` (N·p entries, overwritten): no allocation.
    pub fn matvec_into(&self, x: &[f64], y: &mut [f64]) -> Result<()> {
        self.checked_into(x, y, false)
    }

    /// [`Self::rmatvec`] into the caller's `y` (N·m entries, overwritten): no allocation.
    pub fn rmatvec_into(&self, x: &[f64], y: &mut [f64]) -> Result<()> {
        self.checked_into(x, y, true)
    }

    fn checked(&self, x: &[f64], transpose: bool) -> Result<Vec<f64>> {
        let mut y = vec![0.0; if transpose { self.cols() } else { self.rows() }];
        self.checked_into(x, &mut y, transpose)?;
        Ok(y)
    }

    fn checked_into(&self, x: &[f64], y: &mut [f64], transpose: bool) -> Result<()> {
        let (from, to) = if transpose { (self.rows(), self.cols()) } else { (self.cols(), self.rows()) };
        ensure_len("x", x, from)?;
        ensure_len("y", y, to)?;
        ensure_finite("x", x)?;
        // From 1000 samples on by the chunked recursion (`Simulation::Auto`).
        let products = Products::new(self, Simulation::Auto.chunks(self.horizon(), Inputs::Cheap));
        if transpose {
            products.apply_transpose(x, y);
        } else {
            products.apply(x, y);
        }
        if all_finite(y) {
            Ok(())
        } else {
            Err(Error::Numerical("the product overflowed to a non-finite value".into()))
        }
    }

    /// The dense matrix, refused beyond [`DENSE_MAX_DIM`] rows or columns.
    pub fn to_dense(&self) -> Result<Mat<f64>> {
        match (&self.markov, &self.form) {
            (Some(g), _) => block_lower_toeplitz(g, self.shape.outputs, self.shape.inputs),
            (None, Form::Dense(d)) => Ok(d.matrix.clone()),
            (None, _) => dense_by_columns(self.operator()),
        }
    }
}

/// The matrix of `op` column by column (`G e_k`), refused beyond [`DENSE_MAX_DIM`].
fn dense_by_columns(op: &dyn LinearOperator) -> Result<Mat<f64>> {
    let (rows, cols) = (op.rows(), op.cols());
    ensure_dense_size(rows, cols)?;
    let mut matrix = Mat::zeros(rows, cols);
    let (mut e, mut y) = (vec![0.0; cols], vec![0.0; rows]);
    for k in 0..cols {
        e[k] = 1.0;
        op.apply(&e, &mut y);
        e[k] = 0.0;
        for (i, v) in y.iter().enumerate() {
            matrix[(i, k)] = *v;
        }
    }
    Ok(matrix)
}

/// The products G x and Gᵀ x of an operator in one of two ways: its
/// [`LinearOperator::apply`] (the sequential recursion, whose bits the bounds' Lanczos runs and
/// `spectral::siso_records` depend on), or, for a realisation, the chunked recursion
/// (`LiftedRealization::apply_chunked`, `apply_transpose_chunked`; eqs. C1–C3 of
/// `plant::chunked`), within rounding of it: the products from Python from 1000 samples on, and
/// a run's model products and plant experiments where its simulation is chunked.
#[derive(Clone, Copy)]
pub struct Products<'a> {
    operator: &'a dyn LinearOperator,
    chunked: Option<&'a LiftedRealization>,
}

impl<'a> Products<'a> {
    /// `operator`'s products by the chunked recursion when `chunked` and it has a realisation,
    /// else by its [`LinearOperator::apply`].
    pub fn new(operator: &'a dyn LinearOperator, chunked: bool) -> Self {
        Products { operator, chunked: if chunked { operator.realization() } else { None } }
    }
}

impl LinearOperator for Products<'_> {
    fn rows(&self) -> usize {
        self.operator.rows()
    }
    fn cols(&self) -> usize {
        self.operator.cols()
    }
    fn apply(&self, x: &[f64], y: &mut [f64]) {
        match self.chunked {
            Some(r) => r.apply_chunked(x, y),
            None => self.operator.apply(x, y),
        }
    }
    fn apply_transpose(&self, x: &[f64], y: &mut [f64]) {
        match self.chunked {
            Some(r) => r.apply_transpose_chunked(x, y),
            None => self.operator.apply_transpose(x, y),
        }
    }
    fn realization(&self) -> Option<&LiftedRealization> {
        self.operator.realization()
    }
}

impl LinearOperator for LiftedOperator {
    fn rows(&self) -> usize {
        self.shape.rows()
    }
    fn cols(&self) -> usize {
        self.shape.cols()
    }
    fn apply(&self, x: &[f64], y: &mut [f64]) {
        self.operator().apply(x, y)
    }
    fn apply_transpose(&self, x: &[f64], y: &mut [f64]) {
        self.operator().apply_transpose(x, y)
    }
    /// The state-space realisation, when built from a plant.
    fn realization(&self) -> Option<&LiftedRealization> {
        match &self.form {
            Form::Recursion(r) => Some(&r.realization),
            _ => None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn plant() -> StateSpace {
        StateSpace::siso(&[0.95, 0.2, -0.3, 0.7], &[0.5, 1.0], &[1.0, -0.4], 0.0, None).unwrap()
    }

    #[test]
    fn three_forms_agree() {
        for n in [1usize, 2, 3, 7, 64, 301] {
            let rec = LiftedOperator::from_plant(&plant(), n).unwrap();
            let fft = LiftedOperator::from_markov(rec.markov_blocks().unwrap(), Method::Fft).unwrap();
            let dense = LiftedOperator::from_markov(rec.markov_blocks().unwrap(), Method::Dense).unwrap();
            let x: Vec<f64> = (0..n).map(|i| ((i * 7919) % 13) as f64 - 6.0).collect();
            for transpose in [false, true] {
                let product = |g: &LiftedOperator| if transpose { g.rmatvec(&x) } else { g.matvec(&x) }.unwrap();
                let (a, b, c) = (product(&rec), product(&fft), product(&dense));
                // the caller's buffer: the same bits, and its length checked
                let mut into = vec![f64::NAN; n];
                let written = if transpose { rec.rmatvec_into(&x, &mut into) } else { rec.matvec_into(&x, &mut into) };
                assert!(written.is_ok() && into == a);
                let mut short = vec![0.0; n + 1];
                let refused =
                    if transpose { rec.rmatvec_into(&x, &mut short) } else { rec.matvec_into(&x, &mut short) };
                assert!(matches!(refused, Err(Error::Argument { argument, .. }) if argument == "y"));
                let scale = c.iter().fold(1.0f64, |m, v| m.max(v.abs()));
                for i in 0..n {
                    assert!((a[i] - c[i]).abs() <= 1e-12 * scale, "rec n={n} i={i}");
                    assert!((b[i] - c[i]).abs() <= 1e-12 * scale, "fft n={n} i={i}");
                }
            }
        }
    }

    #[test]
    fn mimo_and_time_varying_forms_agree() {
        use crate::plant::{random_stable_mimo, TimeVaryingStateSpace};
        for (seed, (n, m, p)) in [(2, 2, 2), (3, 1, 3), (4, 3, 2)].into_iter().enumerate() {
            let plant = random_stable_mimo(n, m, p, seed as u64, seed == 1);
            for samples in [1usize, 5, 64] {
                let rec = LiftedOperator::from_plant(&plant, samples).unwrap();
                let g = rec.markov_blocks().unwrap();
                let fft = LiftedOperator::from_markov_blocks(g, p, m, Method::Fft).unwrap();
                let dense = LiftedOperator::from_markov_blocks(g, p, m, Method::Dense).unwrap();
                for transpose in [false, true] {
                    let len = if transpose { samples * p } else { samples * m };
                    let x: Vec<f64> = (0..len).map(|i| ((i * 7919) % 13) as f64 - 6.0).collect();
                    let c = dense.checked(&x, transpose).unwrap();
                    let scale = c.iter().fold(1.0f64, |m, v| m.max(v.abs()));
                    for other in [&rec, &fft] {
                        let a = other.checked(&x, transpose).unwrap();
                        assert!(a.iter().zip(&c).all(|(a, c)| (a - c).abs() <= 1e-12 * scale), "{:?}", other.method());
                    }
                }
            }
        }
        let ltv = TimeVaryingStateSpace::random_stable(3, 2, 3, 30, 4);
        let rec = LiftedOperator::from_time_varying(&ltv, Method::Recursion).unwrap();
        let dense = LiftedOperator::from_time_varying(&ltv, Method::Dense).unwrap();
        assert_eq!((rec.rows(), rec.cols()), (29 * 3, 29 * 2));
        let x: Vec<f64> = (0..rec.cols()).map(|i| (i as f64).cos()).collect();
        let (a, b) = (rec.matvec(&x).unwrap(), dense.matvec(&x).unwrap());
        assert!(a.iter().zip(&b).all(|(a, b)| (a - b).abs() < 1e-13));
        assert!(LiftedOperator::from_time_varying(&ltv, Method::Fft).is_err());
    }

    #[test]
    fn dense_is_refused_beyond_limit() {
        let g = vec![1.0; DENSE_MAX_DIM + 1];
        assert!(matches!(LiftedOperator::from_markov(&g, Method::Dense), Err(Error::TooLarge(_))));
    }

    #[test]
    fn fast_lengths_are_even_and_smooth() {
        assert_eq!(fast_even_len(1), 2);
        assert_eq!(fast_even_len(13), 16);
        assert_eq!(fast_even_len(9999), 10000);
    }
}
