//! The variables and rows of the sparse QP (C3), time-major, and its matrices in Clarabel's form
//! (minimise ½ xᵀPx + cᵀx subject to A x + s = b, s in the zero cone for the equalities and in
//! the nonnegative cone for the limits).

use clarabel::algebra::CscMatrix;
use clarabel::solver::SupportedConeT;

use super::spec::Expanded;
use super::{InvolvedLimit, LimitKind, PerLimit, CERTIFICATE_SHARE};
use crate::error::{try_with_capacity, Result};
use crate::plant::LiftedRealization;

/// Index maps of (C3) for one plant, horizon and pattern of finite limits.
#[derive(Debug, Clone)]
pub(super) struct Layout {
    dim: usize,
    /// States, inputs and outputs.
    n: usize,
    m: usize,
    p: usize,
    /// A (n×n), B (n×m), C = C_l (p×n), D = D_l (p×m), row-major.
    a: Vec<f64>,
    b: Vec<f64>,
    c: Vec<f64>,
    d: Vec<f64>,
    /// Number of equality rows: N p outputs and (N−1) n dynamics.
    equalities: usize,
    /// For each limit kind (in [`LimitKind::ALL`] order), the entries that have a finite limit,
    /// as flat time-major indices t·k + c (k = m for the input and rate limits, p for the output
    /// limits; the sample itself for one channel); their rows follow the equalities kind after
    /// kind.
    samples: [Vec<usize>; 6],
}

impl Layout {
    pub fn new(realization: &LiftedRealization, spec: &Expanded) -> Result<Self> {
        let (a, b, c, d) = realization.invariant_matrices("plant", "ConstrainedILC")?;
        let (n, m, p, dim) = (realization.order(), realization.inputs(), realization.outputs(), spec.dim);
        debug_assert_eq!((spec.inputs, spec.outputs), (m, p));
        let finite = |values: &[f64]| -> Result<Vec<usize>> {
            let mut out = try_with_capacity("n", values.iter().filter(|v| v.is_finite()).count())?;
            out.extend(values.iter().enumerate().filter(|(_, v)| v.is_finite()).map(|(t, _)| t));
            Ok(out)
        };
        let rate = finite(&spec.du_max)?;
        let samples = [
            finite(&spec.u_max)?,
            finite(&spec.u_min)?,
            rate.clone(),
            rate,
            finite(&spec.y_max)?,
            finite(&spec.y_min)?,
        ];
        Ok(Layout {
            dim,
            n,
            m,
            p,
            a: a.to_vec(),
            b: b.to_vec(),
            c: c.to_vec(),
            d: d.to_vec(),
            equalities: dim * p + (dim - 1) * n,
            samples,
        })
    }

    /// The channels per sample of a limit kind: m for the input and rate limits, p for the
    /// output limits.
    fn channels(&self, kind: LimitKind) -> usize {
        match kind {
            LimitKind::YMax | LimitKind::YMin => self.p,
            _ => self.m,
        }
    }

    /// Variables per block: Δ_t, z_t, s(t+1).
    fn block(&self) -> usize {
        self.m + self.p + self.n
    }

    /// Index of Δ_t (input i).
    fn delta(&self, t: usize, i: usize) -> usize {
        t * self.block() + i
    }

    /// Index of z_t = (G Δ)_t (output k).
    fn output(&self, t: usize, k: usize) -> usize {
        t * self.block() + self.m + k
    }

    /// Index of state r of s(t), t ≥ 1 (s(0) = 0 is not a variable).
    fn state(&self, t: usize, r: usize) -> usize {
        (t - 1) * self.block() + self.m + self.p + r
    }

    pub fn variables(&self) -> usize {
        self.dim * (self.m + self.p) + (self.dim - 1) * self.n
    }

    pub fn rows(&self) -> usize {
        self.equalities + self.samples.iter().map(Vec::len).sum::<usize>()
    }

    /// P (upper triangle of its m×m and p×p blocks R_t + q I and Q_t), the constraint matrix A
    /// and the cones of (C3). The weights enter P only; exact zeros are left out of the pattern.
    pub fn matrices_for(&self, spec: &Expanded) -> (CscMatrix<f64>, CscMatrix<f64>, Vec<SupportedConeT<f64>>) {
        let nv = self.variables();
        let (m, p_out) = (self.m, self.p);
        let (mut p_rows, mut p_cols, mut p_vals) = (Vec::new(), Vec::new(), Vec::new());
        let mut entry = |row: usize, col: usize, value: f64| {
            if value != 0.0 {
                p_rows.push(row);
                p_cols.push(col);
                p_vals.push(value);
            }
        };
        for t in 0..self.dim {
            let r_t = &spec.change_weight[t * m * m..(t + 1) * m * m];
            for r in 0..m {
                for c in r..m {
                    let shift = if r == c { spec.input_weight } else { 0.0 };
                    entry(self.delta(t, r), self.delta(t, c), r_t[r * m + c] + shift);
                }
            }
            let q_t = &spec.error_weight[t * p_out * p_out..(t + 1) * p_out * p_out];
            for r in 0..p_out {
                for c in r..p_out {
                    entry(self.output(t, r), self.output(t, c), q_t[r * p_out + c]);
                }
            }
        }
        let p = CscMatrix::new_from_triplets(nv, nv, p_rows, p_cols, p_vals);

        let (n, m, p_out) = (self.n, self.m, self.p);
        let capacity = self.dim * (p_out * (1 + m + n) + n * (1 + n + m)) + 2 * self.rows();
        let (mut rows, mut cols, mut vals) =
            (Vec::with_capacity(capacity), Vec::with_capacity(capacity), Vec::with_capacity(capacity));
        let mut push = |row: usize, col: usize, value: f64| {
            if value != 0.0 {
                rows.push(row);
                cols.push(col);
                vals.push(value);
            }
        };
        let mut row = 0;
        for t in 0..self.dim {
            // z_t − D Δ_t − C s(t) = 0
            for k in 0..p_out {
                push(row, self.output(t, k), 1.0);
                for i in 0..m {
                    push(row, self.delta(t, i), -self.d[k * m + i]);
                }
                if t > 0 {
                    for r in 0..n {
                        push(row, self.state(t, r), -self.c[k * n + r]);
                    }
                }
                row += 1;
            }
            // s(t+1) − A s(t) − B Δ_t = 0
            if t + 1 < self.dim {
                for r in 0..n {
                    push(row, self.state(t + 1, r), 1.0);
                    if t > 0 {
                        for j in 0..n {
                            push(row, self.state(t, j), -self.a[r * n + j]);
                        }
                    }
                    for i in 0..m {
                        push(row, self.delta(t, i), -self.b[r * m + i]);
                    }
                    row += 1;
                }
            }
        }
        debug_assert_eq!(row, self.equalities);
        for (kind, samples) in LimitKind::ALL.iter().zip(&self.samples) {
            let k = self.channels(*kind);
            for &i in samples {
                let (t, c) = (i / k, i % k);
                match kind {
                    LimitKind::UMax => push(row, self.delta(t, c), 1.0),
                    LimitKind::UMin => push(row, self.delta(t, c), -1.0),
                    LimitKind::DuUp => {
                        push(row, self.delta(t + 1, c), 1.0);
                        push(row, self.delta(t, c), -1.0);
                    }
                    LimitKind::DuDown => {
                        push(row, self.delta(t, c), 1.0);
                        push(row, self.delta(t + 1, c), -1.0);
                    }
                    LimitKind::YMax => push(row, self.output(t, c), 1.0),
                    LimitKind::YMin => push(row, self.output(t, c), -1.0),
                }
                row += 1;
            }
        }
        let a = CscMatrix::new_from_triplets(self.rows(), nv, rows, cols, vals);
        let cones = vec![
            SupportedConeT::ZeroConeT(self.equalities),
            SupportedConeT::NonnegativeConeT(self.rows() - self.equalities),
        ];
        (p, a, cones)
    }

    /// c of (C3): q u_j(t) on Δ_t, −Q_t e_j(t) on z_t, 0 on the states.
    pub fn linear_cost(&self, spec: &Expanded, u: &[f64], e: &[f64], c: &mut [f64]) {
        let (m, p) = (self.m, self.p);
        c.fill(0.0);
        for t in 0..self.dim {
            for i in 0..m {
                c[self.delta(t, i)] = spec.input_weight * u[t * m + i];
            }
            let e_t = &e[t * p..(t + 1) * p];
            for k in 0..p {
                // (Q_t e_t)_k, the first product alone for one output (as the SISO law had it).
                let row = &spec.error_weight[(t * p + k) * p..(t * p + k + 1) * p];
                let weighted = (1..p).fold(row[0] * e_t[0], |s, j| s + row[j] * e_t[j]);
                c[self.output(t, k)] = -weighted;
            }
        }
    }

    /// b of (C3): 0 for the equalities, the room each limit leaves to u_j and Y_j (flat
    /// time-major indices: entry i + m is the same input one sample later).
    pub fn right_hand_side(&self, spec: &Expanded, u: &[f64], y: &[f64], b: &mut [f64]) {
        let m = self.m;
        b[..self.equalities].fill(0.0);
        let mut row = self.equalities;
        for (kind, samples) in LimitKind::ALL.iter().zip(&self.samples) {
            for &i in samples {
                b[row] = match kind {
                    LimitKind::UMax => spec.u_max[i] - u[i],
                    LimitKind::UMin => u[i] - spec.u_min[i],
                    LimitKind::DuUp => spec.du_max[i] - (u[i + m] - u[i]),
                    LimitKind::DuDown => spec.du_max[i] + (u[i + m] - u[i]),
                    LimitKind::YMax => spec.y_max[i] - y[i],
                    LimitKind::YMin => y[i] - spec.y_min[i],
                };
                row += 1;
            }
        }
    }

    /// σ, the scale of the step: the largest |c_k| / P_kk (the size of the unconstrained
    /// minimiser of each term alone: |e_j(t)| where Q_t > 0, |q u_j(t)| / (R_t + q), with the
    /// diagonal entries of the blocks for several channels) and the largest violation −b_i of a
    /// limit by u_j or Y_j; 1 when all are 0.
    pub fn step_scale(&self, spec: &Expanded, c: &[f64], b: &[f64]) -> f64 {
        let (m, p) = (self.m, self.p);
        let mut sigma = 0.0f64;
        for t in 0..self.dim {
            for i in 0..m {
                let r = spec.change_weight[(t * m + i) * m + i];
                sigma = sigma.max(c[self.delta(t, i)].abs() / (r + spec.input_weight));
            }
            for k in 0..p {
                let q = spec.error_weight[(t * p + k) * p + k];
                if q > 0.0 {
                    sigma = sigma.max(c[self.output(t, k)].abs() / q);
                }
            }
        }
        sigma = b[self.equalities..].iter().fold(sigma, |s, v| s.max(-v));
        if sigma.is_normal() {
            sigma
        } else {
            1.0
        }
    }

    /// The number of equality rows (the limit rows follow them).
    pub fn equalities(&self) -> usize {
        self.equalities
    }

    /// The limit rows in row order: their kind and flat index (the sample for one channel).
    pub fn limit_rows(&self) -> impl Iterator<Item = (LimitKind, usize)> + '_ {
        LimitKind::ALL.iter().zip(&self.samples).flat_map(|(kind, samples)| samples.iter().map(|&t| (*kind, t)))
    }

    /// The entries of c of (C3) (from [`Layout::linear_cost`]) on Δ_t and on z_t (one input
    /// and output: the structured method's case).
    pub fn stage_linear(&self, c: &[f64], t: usize) -> (f64, f64) {
        (c[self.delta(t, 0)], c[self.output(t, 0)])
    }

    /// Δ (N·m, time-major) from a solution x of (C3).
    pub fn input_change(&self, x: &[f64]) -> Vec<f64> {
        (0..self.dim).flat_map(|t| (0..self.m).map(move |i| x[self.delta(t, i)])).collect()
    }

    /// The duals `z` of the limit rows (row order, no equalities) times `factor`, per kind and
    /// flat index (N·m for the input limits, (N−1)·m for the rate limits, N·p for the output
    /// limits).
    pub fn multipliers(&self, z: &[f64], factor: f64) -> PerLimit {
        let mut row = 0;
        let values = std::array::from_fn(|k| {
            let kind = LimitKind::ALL[k];
            let samples = if matches!(kind, LimitKind::DuUp | LimitKind::DuDown) { self.dim - 1 } else { self.dim };
            let mut out = vec![0.0; samples * self.channels(kind)];
            for &i in &self.samples[k] {
                out[i] = factor * z[row];
                row += 1;
            }
            out
        });
        PerLimit { values }
    }

    /// The limits a certificate of infeasibility z rests on (multiplier ≥ [`CERTIFICATE_SHARE`]
    /// of the largest), grouped by kind and channel (the channel named only when the kind has
    /// several).
    pub fn involved_limits(&self, z: &[f64]) -> Vec<InvolvedLimit> {
        let largest = z[self.equalities..].iter().fold(0.0f64, |m, v| m.max(*v));
        let mut involved = Vec::new();
        let mut row = self.equalities;
        for (kind, samples) in LimitKind::ALL.iter().zip(&self.samples) {
            let k = self.channels(*kind);
            let mut entries: Vec<Option<InvolvedLimit>> = vec![None; k];
            for &i in samples {
                let (t, c) = (i / k, i % k);
                if largest > 0.0 && z[row] >= CERTIFICATE_SHARE * largest {
                    let channel = (k > 1).then_some(c);
                    let e =
                        entries[c].get_or_insert(InvolvedLimit { kind: *kind, channel, first: t, last: t, count: 0 });
                    e.last = t;
                    e.count += 1;
                }
                row += 1;
            }
            involved.extend(entries.into_iter().flatten());
        }
        involved
    }
}
