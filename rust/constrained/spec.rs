//! The weights and limits of (C1), as given and as checked per-sample, per-channel vectors
//! (time-major: sample t's channels contiguous, the library's MIMO convention).

use crate::error::{try_zeros, Error, Result};
use crate::norm_optimal::{smallest_eigenvalue, Blocks, Weight};

/// A per-sample quantity: one value for every sample, one per sample, or one per sample and
/// channel.
#[derive(Debug, Clone, PartialEq)]
pub enum Limit {
    /// The same value at every sample (and channel).
    Constant(f64),
    /// A 1-D array: for a single channel one value per sample (length N; N−1 for the rate
    /// limit `du_max`); for k > 1 channels (m inputs for `u_min`, `u_max`, `du_max`, p outputs
    /// for `y_min`, `y_max`) one value per channel (length k), the same at every sample.
    PerSample(Vec<f64>),
    /// A 2-D array (samples × `channels`, row-major: entry t·k + c is channel c at sample t):
    /// one value per sample and channel, N × k (N − 1 × m for `du_max`). The constrained law
    /// only; the error and change weights of the gradient laws refuse it.
    Table {
        /// k, the number of columns.
        channels: usize,
        /// The entries, sample-major.
        values: Vec<f64>,
    },
}

impl From<f64> for Limit {
    fn from(value: f64) -> Self {
        Limit::Constant(value)
    }
}

impl From<Vec<f64>> for Limit {
    fn from(values: Vec<f64>) -> Self {
        Limit::PerSample(values)
    }
}

/// A weight of (C1), Q (on the p outputs) or R (on the m inputs).
#[derive(Debug, Clone, PartialEq)]
pub enum QpWeight {
    /// One of the forms of `NormOptimalILC`'s weights ([`Weight`], converted at the Python
    /// boundary by the same function): a number times I, one number per sample times I, a
    /// constant symmetric positive semidefinite k×k matrix, or one such matrix per sample.
    Weight(Weight),
    /// A diagonal weight, one entry per sample and channel (N × k, row-major: entry t·k + c).
    PerChannel {
        /// k, the number of columns.
        channels: usize,
        /// The entries, sample-major.
        values: Vec<f64>,
    },
}

impl From<f64> for QpWeight {
    fn from(value: f64) -> Self {
        QpWeight::Weight(Weight::Scalar(value))
    }
}

impl From<Vec<f64>> for QpWeight {
    fn from(values: Vec<f64>) -> Self {
        QpWeight::Weight(Weight::ScalarPerSample(values))
    }
}

impl From<Weight> for QpWeight {
    fn from(weight: Weight) -> Self {
        QpWeight::Weight(weight)
    }
}

impl QpWeight {
    /// The channel count the weight fixes (a matrix's size, a per-channel table's columns).
    fn channels(&self) -> Option<usize> {
        match self {
            QpWeight::Weight(Weight::Matrix { size, .. } | Weight::MatrixPerSample { size, .. }) => Some(*size),
            QpWeight::PerChannel { channels, .. } => Some(*channels),
            QpWeight::Weight(_) => None,
        }
    }

    /// The horizon a per-sample weight implies.
    fn samples(&self) -> Option<usize> {
        match self {
            QpWeight::Weight(Weight::ScalarPerSample(v)) => Some(v.len()),
            QpWeight::Weight(Weight::MatrixPerSample { size, values }) => Some(values.len() / (size * size).max(1)),
            QpWeight::PerChannel { channels, values } => Some(values.len() / (*channels).max(1)),
            QpWeight::Weight(_) => None,
        }
    }
}

/// The weights and limits of (C1). Weights: `error_weight` Q ⪰ 0, `change_weight` R ⪰ 0 and
/// `input_weight` q ≥ 0 with every R_t + q I positive definite. Limits: `None` is no limit, and
/// so is an infinite entry (−∞ for a lower limit, +∞ for an upper one or for `du_max`).
#[derive(Debug, Clone, PartialEq)]
pub struct ConstrainedSpec {
    /// Q, the weight of the error e_{j+1} (p×p blocks).
    pub error_weight: QpWeight,
    /// R, the weight of the change Δ = u_{j+1} − u_j (m×m blocks).
    pub change_weight: QpWeight,
    /// q, the weight of the input u_{j+1}.
    pub input_weight: f64,
    /// Lower limit of u_{j+1}.
    pub u_min: Option<Limit>,
    /// Upper limit of u_{j+1}.
    pub u_max: Option<Limit>,
    /// Limit of |u_{j+1}(t+1) − u_{j+1}(t)|, t = 0 … N−2, channel by channel.
    pub du_max: Option<Limit>,
    /// Lower limit of the predicted output Y_j + G Δ.
    pub y_min: Option<Limit>,
    /// Upper limit of the predicted output.
    pub y_max: Option<Limit>,
}

impl ConstrainedSpec {
    /// Weights Q, R and no limits (q = 0).
    pub fn new(error_weight: impl Into<QpWeight>, change_weight: impl Into<QpWeight>) -> Self {
        ConstrainedSpec {
            error_weight: error_weight.into(),
            change_weight: change_weight.into(),
            input_weight: 0.0,
            u_min: None,
            u_max: None,
            du_max: None,
            y_min: None,
            y_max: None,
        }
    }

    /// Checks the weights and limits without a plant: expanded for some horizon and channel
    /// counts they imply (N from the first per-sample entry, else 2; m and p from a matrix
    /// weight or a 2-D limit, else 1 or the length of a 1-D limit, read per channel). `Ok` when
    /// one reading passes; otherwise the error of the first (the single-channel reading when
    /// nothing fixes the channels). The run checks them again against the model.
    pub fn check_without_plant(&self) -> Result<()> {
        let inputs = [&self.u_min, &self.u_max, &self.du_max];
        let outputs = [&self.y_min, &self.y_max];
        let candidates = |weight: &QpWeight, limits: &[&Option<Limit>]| -> Vec<usize> {
            let fixed = weight.channels().or_else(|| {
                limits.iter().find_map(|l| match l {
                    Some(Limit::Table { channels, .. }) => Some(*channels),
                    _ => None,
                })
            });
            if let Some(k) = fixed {
                return vec![k.max(1)];
            }
            let mut out = vec![1];
            for l in limits {
                if let Some(Limit::PerSample(v)) = l {
                    if v.len() > 1 && !out.contains(&v.len()) {
                        out.push(v.len());
                    }
                }
            }
            out
        };
        let mut first = None;
        for m in candidates(&self.change_weight, &inputs) {
            for p in candidates(&self.error_weight, &outputs) {
                let samples = |limit: &Option<Limit>, k: usize, extra: usize| match limit {
                    Some(Limit::PerSample(v)) if k == 1 => Some(v.len() + extra),
                    Some(Limit::Table { channels, values }) => Some(values.len() / (*channels).max(1) + extra),
                    _ => None,
                };
                let dim = self
                    .error_weight
                    .samples()
                    .or_else(|| self.change_weight.samples())
                    .or_else(|| samples(&self.u_min, m, 0))
                    .or_else(|| samples(&self.u_max, m, 0))
                    .or_else(|| samples(&self.y_min, p, 0))
                    .or_else(|| samples(&self.y_max, p, 0))
                    .or_else(|| samples(&self.du_max, m, 1))
                    .unwrap_or(2)
                    .max(1);
                match self.expand(dim, m, p) {
                    Ok(_) => return Ok(()),
                    Err(err) => {
                        first.get_or_insert(err);
                    }
                }
            }
        }
        Err(first.expect("at least one reading is tried"))
    }

    /// Checks every entry and expands to per-sample, per-channel vectors for horizon `dim`, m
    /// = `inputs` and p = `outputs`.
    pub(super) fn expand(&self, dim: usize, inputs: usize, outputs: usize) -> Result<Expanded> {
        crate::plant::positive("n", dim)?;
        let (m, p) = (inputs, outputs);
        let q = self.input_weight;
        if !(q.is_finite() && q >= 0.0) {
            return Err(Error::argument("input_weight", format!("must be finite and ≥ 0, got {q}")));
        }
        let error_weight = weight_blocks("Q", &self.error_weight, p, "outputs", dim)?;
        let change_weight = weight_blocks("R", &self.change_weight, m, "inputs", dim)?;
        let mut previous: Option<&[f64]> = None;
        for (t, block) in change_weight.chunks_exact(m * m).enumerate() {
            if m == 1 {
                if block[0] + q <= 0.0 {
                    return Err(Error::argument(
                        "R",
                        format!(
                            "R is 0 at sample {t} and input_weight is 0: J is then not strictly convex in the \
                             change Δ_{t} (its minimiser need not be unique); use R > 0 or input_weight > 0"
                        ),
                    ));
                }
                continue;
            }
            if previous == Some(block) {
                continue;
            }
            previous = Some(block);
            // Positive definite to rounding: an eigenvalue at the level of rounding of the block's
            // entries (a singular R computes as ±1e−16) is not.
            let lowest = smallest_eigenvalue(block, m, q);
            let scale = block.iter().fold(q, |s, v| s.max(v.abs() + q));
            if lowest.is_nan() || lowest <= 4.0 * f64::EPSILON * scale {
                return Err(Error::argument(
                    "R",
                    format!(
                        "R + input_weight·I is not positive definite at sample {t} (its smallest eigenvalue is \
                         {lowest:e}): J is then not strictly convex in the change Δ_{t} (its minimiser need not be \
                         unique); use R positive definite or input_weight > 0"
                    ),
                ));
            }
        }
        let limit = |name: &str, value: &Option<Limit>, samples: usize, k: usize, what: &str, absent: f64| {
            let values = match value {
                None => vec![absent; samples * k],
                Some(value) => per_channel(name, value, samples, k, what)?,
            };
            // The limit may be absent (±∞ on its own side) but never infinite on the other side.
            if let Some(i) = values.iter().position(|v| v.is_nan() || *v == -absent) {
                return Err(Error::argument(
                    name,
                    format!("entry {} is {}; a limit must be finite, or {absent} for none", entry(i, k), values[i]),
                ));
            }
            Ok(values)
        };
        let u_min = limit("u_min", &self.u_min, dim, m, "inputs", f64::NEG_INFINITY)?;
        let u_max = limit("u_max", &self.u_max, dim, m, "inputs", f64::INFINITY)?;
        let du_max = limit("du_max", &self.du_max, dim - 1, m, "inputs", f64::INFINITY)?;
        let y_min = limit("y_min", &self.y_min, dim, p, "outputs", f64::NEG_INFINITY)?;
        let y_max = limit("y_max", &self.y_max, dim, p, "outputs", f64::INFINITY)?;
        if let Some(i) = du_max.iter().position(|v| *v < 0.0) {
            return Err(Error::argument(
                "du_max",
                format!("entry {} is {}; a rate limit must be ≥ 0", entry(i, m), du_max[i]),
            ));
        }
        for (lower, upper, lo, hi, k) in [("u_min", "u_max", &u_min, &u_max, m), ("y_min", "y_max", &y_min, &y_max, p)]
        {
            if let Some(i) = lo.iter().zip(hi).position(|(a, b)| a > b) {
                let at = index(i, k);
                return Err(Error::argument(
                    lower,
                    format!("{lower}[{at}] = {} exceeds {upper}[{at}] = {}: no value lies between them", lo[i], hi[i]),
                ));
            }
        }
        Ok(Expanded {
            dim,
            inputs: m,
            outputs: p,
            error_weight,
            change_weight,
            input_weight: q,
            u_min,
            u_max,
            du_max,
            y_min,
            y_max,
        })
    }
}

/// Flat entry `i` of a per-sample, per-channel vector with `k` channels, as "t" (k = 1) or
/// "(t, c)", for messages.
fn entry(i: usize, k: usize) -> String {
    if k == 1 {
        i.to_string()
    } else {
        format!("({}, {})", i / k, i % k)
    }
}

/// Like [`entry`], as an index "t" or "t, c".
fn index(i: usize, k: usize) -> String {
    if k == 1 {
        i.to_string()
    } else {
        format!("{}, {}", i / k, i % k)
    }
}

/// `value` as `len` per-sample entries (a constant repeated), naming `name` on a wrong length.
fn per_sample(name: &str, value: &Limit, len: usize) -> Result<Vec<f64>> {
    match value {
        Limit::Constant(v) => {
            let mut out = try_zeros(name, len)?;
            out.fill(*v);
            Ok(out)
        }
        Limit::PerSample(values) if values.len() == len => Ok(values.clone()),
        Limit::PerSample(values) => Err(Error::argument(
            name,
            format!("has {} entries, expected one per sample ({len}) or a single value", values.len()),
        )),
        Limit::Table { channels, values } => Err(Error::argument(
            name,
            format!(
                "has {} rows of {channels}, expected one value per sample ({len}) or a single value",
                values.len() / (*channels).max(1)
            ),
        )),
    }
}

/// `value` as `samples` × `k` entries, time-major (sample t's `k` channels, the plant's `what`,
/// contiguous): a constant, per sample (k = 1), per channel (k > 1: k values, the same at every
/// sample) or a `samples` × k table; a wrong shape names `name`.
fn per_channel(name: &str, value: &Limit, samples: usize, k: usize, what: &str) -> Result<Vec<f64>> {
    match value {
        Limit::Table { channels, values } => {
            if *channels != k {
                return Err(Error::argument(
                    name,
                    format!("has {channels} columns, expected one per channel: the plant has {k} {what}"),
                ));
            }
            let rows = values.len() / k.max(1);
            if rows * k != values.len() || rows != samples {
                return Err(Error::argument(
                    name,
                    format!("has {rows} rows, expected one per sample ({samples}) of the {k} {what}"),
                ));
            }
            Ok(values.clone())
        }
        Limit::PerSample(values) if k > 1 => {
            if values.len() != k {
                return Err(Error::argument(
                    name,
                    format!(
                        "has {} entries, expected one per channel ({k}: the plant has {k} {what}), a ({samples}, {k}) \
                         array (one per sample and channel) or a single value",
                        values.len()
                    ),
                ));
            }
            let mut out = try_zeros(name, samples * k)?;
            out.chunks_exact_mut(k).for_each(|row| row.copy_from_slice(values));
            Ok(out)
        }
        _ if k == 1 => per_sample(name, value, samples),
        _ => {
            let single = per_sample(name, value, 1)?;
            let mut out = try_zeros(name, samples * k)?;
            out.fill(single[0]);
            Ok(out)
        }
    }
}

/// A weight as `dim` symmetric k×k blocks (N·k² values, sample-major; for k = 1 the per-sample
/// values themselves), checked: entries finite and ≥ 0 for the scalar and per-channel forms,
/// matrices symmetric positive semidefinite ([`Weight`]'s own checks, shared with
/// `NormOptimalILC`) and of the plant's size k (its `what`).
fn weight_blocks(name: &str, weight: &QpWeight, k: usize, what: &str, dim: usize) -> Result<Vec<f64>> {
    // Per-sample, per-channel diagonal entries (dim·k) to blocks, after the sign check.
    let diagonal = |values: Vec<f64>| -> Result<Vec<f64>> {
        if let Some(i) = values.iter().position(|v| !(v.is_finite() && *v >= 0.0)) {
            return Err(Error::argument(
                name,
                format!("entry {} is {}; weights must be finite and ≥ 0", entry(i, k), values[i]),
            ));
        }
        if k == 1 {
            return Ok(values);
        }
        let mut out = try_zeros(name, dim * k * k)?;
        for (i, v) in values.iter().enumerate() {
            let (t, c) = (i / k, i % k);
            out[t * k * k + c * k + c] = *v;
        }
        Ok(out)
    };
    let repeated =
        |values: Vec<f64>| -> Vec<f64> { values.iter().flat_map(|v| std::iter::repeat(*v).take(k)).collect() };
    match weight {
        QpWeight::Weight(Weight::Scalar(v)) => diagonal(repeated(per_sample(name, &Limit::Constant(*v), dim)?)),
        QpWeight::Weight(Weight::ScalarPerSample(v)) => {
            diagonal(repeated(per_sample(name, &Limit::PerSample(v.clone()), dim)?))
        }
        QpWeight::PerChannel { channels, values } => {
            diagonal(per_channel(name, &Limit::Table { channels: *channels, values: values.clone() }, dim, k, what)?)
        }
        QpWeight::Weight(matrix) => {
            matrix.check(name)?;
            let blocks = Blocks::new(matrix, name, k, what, dim, 0.0)?;
            let mut out = try_zeros(name, dim * k * k)?;
            for (t, block) in out.chunks_exact_mut(k * k).enumerate() {
                block.copy_from_slice(blocks.at(t));
            }
            Ok(out)
        }
    }
}

/// A checked [`ConstrainedSpec`] for one horizon and plant: every weight as one k×k block per
/// sample (N·p² for Q, N·m² for R; for one channel the per-sample values), every limit per
/// sample and channel, time-major (N·m, (N−1)·m, N·p), absent limits as ±∞.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct Expanded {
    pub dim: usize,
    pub inputs: usize,
    pub outputs: usize,
    pub error_weight: Vec<f64>,
    pub change_weight: Vec<f64>,
    pub input_weight: f64,
    pub u_min: Vec<f64>,
    pub u_max: Vec<f64>,
    pub du_max: Vec<f64>,
    pub y_min: Vec<f64>,
    pub y_max: Vec<f64>,
}

/// xᵀ W x for a k×k block W (k = 1: W x x, as the single-channel law computes it).
fn quadratic(w: &[f64], x: &[f64]) -> f64 {
    let k = x.len();
    if k == 1 {
        return w[0] * x[0] * x[0];
    }
    (0..k).map(|r| x[r] * (0..k).map(|c| w[r * k + c] * x[c]).sum::<f64>()).sum()
}

impl Expanded {
    /// J(Δ) of (C1) for u_j = `u`, e_j = `e` and G Δ = `g_delta` (time-major).
    pub fn cost(&self, u: &[f64], delta: &[f64], e: &[f64], g_delta: &[f64]) -> f64 {
        let (m, p, q) = (self.inputs, self.outputs, self.input_weight);
        if m == 1 && p == 1 {
            return (0..self.dim)
                .map(|t| {
                    let error = e[t] - g_delta[t];
                    let next = u[t] + delta[t];
                    self.error_weight[t] * error * error + self.change_weight[t] * delta[t] * delta[t] + q * next * next
                })
                .sum();
        }
        let (mut error, mut next) = (vec![0.0; p], vec![0.0; m]);
        (0..self.dim)
            .map(|t| {
                for k in 0..p {
                    error[k] = e[t * p + k] - g_delta[t * p + k];
                }
                for i in 0..m {
                    next[i] = u[t * m + i] + delta[t * m + i];
                }
                quadratic(&self.error_weight[t * p * p..(t + 1) * p * p], &error)
                    + quadratic(&self.change_weight[t * m * m..(t + 1) * m * m], &delta[t * m..(t + 1) * m])
                    + q * next.iter().map(|v| v * v).sum::<f64>()
            })
            .sum()
    }

    /// The largest excess of any limit by u_{j+1} = u + Δ and ŷ = y + G Δ (0 when all hold).
    pub fn max_violation(&self, u: &[f64], delta: &[f64], y: &[f64], g_delta: &[f64]) -> f64 {
        let (m, p) = (self.inputs, self.outputs);
        let mut worst = 0.0f64;
        for i in 0..self.dim * m {
            let next = u[i] + delta[i];
            worst = worst.max(next - self.u_max[i]).max(self.u_min[i] - next);
            if i + m < self.dim * m {
                let rate = (u[i + m] + delta[i + m]) - next;
                worst = worst.max(rate.abs() - self.du_max[i]);
            }
        }
        for k in 0..self.dim * p {
            let predicted = y[k] + g_delta[k];
            worst = worst.max(predicted - self.y_max[k]).max(self.y_min[k] - predicted);
        }
        worst
    }
}
