//! The norm-optimal ILC update, matrix-free and exact, in O(N n (n + m + p)) per trial, for
//! every realisation of [`crate::plant`]: SISO or MIMO (m inputs, p outputs), time-invariant or
//! time-varying.
//!
//! # The update
//!
//! With the lifted plant Y = G U + d (eqs. 12–14; U has N·m entries, Y N·p, time-major) and
//! e_j = r − y_j, trial j+1 chooses
//!
//! ```text
//! u_{j+1} = argmin ‖e_{j+1}‖²_Q + ‖u_{j+1} − u_j‖²_R + ρ ‖u_{j+1}‖²,   e_{j+1} = e_j − G (u_{j+1} − u_j)   (N1)
//! ```
//!
//! with ‖x‖²_M = xᵀ M x, Q = blockdiag(Q_0 … Q_{N−1}) (p×p blocks, symmetric positive
//! semidefinite), R = blockdiag(R_0 … R_{N−1}) (m×m, symmetric positive semidefinite with every
//! R_i + ρ I positive definite) and ρ = `input_weight` ≥ 0. The scalar law of the paper's
//! baselines is Q = I, R = w I ([`NormOptimalWeights::scalar`]). Setting the gradient to zero,
//! with Δ = u_{j+1} − u_j and R_ρ = R + ρ I:
//!
//! ```text
//! (GᵀQG + R_ρ) Δ = GᵀQ e_j − ρ u_j,   i.e.   (GᵀQG + R_ρ) u_{j+1} = (GᵀQG + R) u_j + GᵀQ e_j.     (N2)
//! ```
//!
//! # How it is solved: a finite-horizon LQ problem
//!
//! (N2) is the normal equation of the strictly convex quadratic
//!
//! ```text
//! J(Δ) = ½ ‖G Δ − r‖²_Q + ½ ‖Δ‖²_{R_ρ} − βᵀ Δ     with  r = e_j,  β = −ρ u_j                        (N3)
//! ```
//!
//! (∇J = (GᵀQG + R_ρ) Δ − GᵀQ r − β). [`NormOptimalUpdate::solve_shifted_normal`] uses the same
//! machinery with r = 0, β = b. G Δ is the output of the recursion of [`LiftedRealization`]:
//! s(0) = 0, y_i = D_i Δ_i + C_i s(i), s(i+1) = A_i s(i) + B_i Δ_i (C_i = C_l(i), D_i = D_l(i),
//! the coefficients of sample i, [`LiftedRealization::at`]; the same every i when time-invariant),
//! so J is the cost of a discrete LQ problem with a feed-through term and linear terms over the
//! N steps i = 0 … N−1,
//!
//! ```text
//! J = Σ_i [ ½ (D_i Δ_i + C_i s(i) − r_i)ᵀ Q_i (D_i Δ_i + C_i s(i) − r_i) + ½ Δ_iᵀ R_ρ,i Δ_i − β_iᵀ Δ_i ],
//! ```
//!
//! solved exactly by dynamic programming. The cost-to-go from step i is
//! V_i(s) = ½ sᵀ P_i s − p_iᵀ s + const, V_N = 0 (P_N = 0, p_N = 0). Minimising the stage cost
//! plus V_{i+1}(A_i s + B_i Δ_i) over Δ_i ∈ ℝᵐ gives (A, B, C, D, Q, R_ρ of sample i, P = P_{i+1},
//! p = p_{i+1}):
//!
//! ```text
//! H_i = DᵀQD + R_ρ + BᵀPB                       (curvature, m×m, ⪰ R_ρ ≻ 0: Cholesky)       (N4)
//! K_i = H_i⁻¹ (DᵀQC + BᵀPA)                      (feedback gain, m×n)                        (N5)
//! P_i = (A − BK_i)ᵀ P (A − BK_i) + (C − DK_i)ᵀ Q (C − DK_i) + K_iᵀ R_ρ K_i
//!                                                (Riccati, Joseph form: a sum of PSD terms) (N6)
//! h_i = DᵀQ r_i + β_i + Bᵀ p,   f_i = H_i⁻¹ h_i  (feed-forward)                             (N7)
//! p_i = Aᵀ p + CᵀQ r_i − K_iᵀ h_i                (= (A − BK_i)ᵀ p + (C − DK_i)ᵀ Q r_i − K_iᵀ β_i) (N8)
//! Δ_i = f_i − K_i s(i),   s(i+1) = A s(i) + B Δ_i,  s(0) = 0.                               (N9)
//! ```
//!
//! The sweeps run (N8) and (N9) in their closed-loop form, with A_cl,i = A − B K_i and
//! C_cl,i = C − D K_i stored beside K_i (substitute h_i into (N8) and Δ_i into (N9)):
//!
//! ```text
//! p_i = A_cl,iᵀ p + (Q C_cl,i)ᵀ r_i − K_iᵀ β_i,    s(i+1) = A_cl,i s(i) + B f_i.              (N10)
//! ```
//!
//! The same numbers in exact arithmetic, but each sweep's dependency chain from one step to the
//! next is one n×n product (A_clᵀ p, A_cl s) instead of two products and the gain's (p → h → p,
//! s → Δ → s): h_i and Δ_i branch off the chain. In a run of trials the forward sweep is pulled
//! by the next trial's simulation ([`NormOptimalUpdate::forward_pulled`]), so that the sweep's
//! chain and the plant's run side by side in one loop; a trial is then two passes over the
//! horizon, the backward sweep and the fused forward one. Where the trial loop simulates the
//! plant chunked, both sweeps run chunked instead (`chunked.rs` beside this file, eqs. S1–S6),
//! within rounding.
//!
//! (Completing the square in Δ_i: the stage cost plus V_{i+1} is ½ Δᵀ H Δ + Δᵀ (M s − h) + …,
//! M = DᵀQC + BᵀPA, minimised at Δ = H⁻¹(h − M s) with value −½ (Ms − h)ᵀ H⁻¹ (Ms − h); its
//! quadratic part in s gives (N6) — rearranged into Joseph form — and its linear part (N8).)
//! The cross terms come from the feed-through: ½ (DΔ + Cs)ᵀQ(DΔ + Cs) contributes DᵀQD to H_i,
//! DᵀQC to the cross term and DᵀQ r_i to h_i. For one input (m = 1) H_i is a number and the
//! Cholesky solve is a division; with Q = 1, R = w the gains are, operation for operation, those
//! of the SISO sweep this module had before MIMO plants, and the updates agree with it within
//! the residual bound (a unit test compares them).
//! (H_i, K_i, P_i, A_cl,i, Q C_cl,i) do not depend on the trial and are computed once in
//! [`NormOptimalUpdate::new`] (O(N n²(n + m)) time, O(N n (n + m + p)) storage); each trial is one backward
//! sweep for (f_i, p_i) and one forward sweep for (Δ_i, s(i)), O(N n (n + m + p)) each. Q_i C_i
//! and Q_i D_i are formed once too (once in all for a time-invariant plant with a constant Q).
//!
//! # Why it is exact
//!
//! Dynamic programming on a strictly convex quadratic with linear dynamics is not an
//! approximation: eliminating Δ_{N−1}, then Δ_{N−2}, … is block Gaussian elimination of the KKT
//! system of J (equivalently a structured factorisation of GᵀQG + R_ρ), and the forward sweep is
//! the back substitution. There is no iteration and no truncation; in exact arithmetic Δ solves
//! (N2) exactly. H_i ⪰ R_ρ,i ≻ 0, so every Cholesky factorisation exists. The Joseph form keeps
//! every P_i positive semidefinite in floating point (no subtraction of nearly equal matrices);
//! the sweeps run the closed loop A − BK_i, which is stable for the stationary gain, so rounding
//! errors are not amplified.
//!
//! Storage: for a time-invariant plant with constant Q and R the Riccati map is the same at every
//! step, so as soon as P_i equals P_{i+1} bit for bit every earlier P, K, H repeats exactly; the
//! gains are then stored only for the steps after that point (the HSSV model at w = 1: about
//! 12 000 steps, so N = 10⁶ stores 1.2 %), which changes no bit of the result. Time-varying
//! plants or weights store every step.
//!
//! # R_ρ singular (w = ρ = 0)
//!
//! Refused: for R = ρ = 0 that is the inverse-model update u_{j+1} = u_j + G⁻¹ e_j. The recursion
//! above could still run when DᵀQD ≻ 0 but would solve it through GᵀQG, whose condition number
//! grows like cond(G)², without bound in N for non-minimum-phase plants (G⁻¹ is the unstable
//! inverse system run over N samples); the result would not be trustworthy. Use a small w > 0.

mod chunked;

pub(crate) use chunked::ChunkedSweeps;

use crate::error::{all_finite, ensure_finite, ensure_len, Error, Result};
use crate::plant::{
    dispatch, dot, dot_real, fixed_rows, flush_tiny, positive, reals, sum_real, Dimensions, Fixed, Input,
    LiftedRealization, Real,
};

/// A weight of the cost (N1): Q (k = p, the outputs) or R (k = m, the inputs), at every sample
/// or one per sample. Matrices are row-major and symmetric.
#[derive(Debug, Clone, PartialEq)]
pub enum Weight {
    /// q I at every sample.
    Scalar(f64),
    /// q_i I at sample i (N values).
    ScalarPerSample(Vec<f64>),
    /// One k×k matrix at every sample.
    Matrix { size: usize, values: Vec<f64> },
    /// One k×k matrix per sample (N·k² values, sample-major).
    MatrixPerSample { size: usize, values: Vec<f64> },
}

impl Weight {
    /// True when the weight changes with the sample.
    pub fn is_per_sample(&self) -> bool {
        matches!(self, Weight::ScalarPerSample(_) | Weight::MatrixPerSample { .. })
    }

    /// A short description of the weight's shape, for messages.
    fn shape(&self) -> String {
        match self {
            Weight::Scalar(_) => "a scalar".into(),
            Weight::ScalarPerSample(v) => format!("{} per-sample scalars", v.len()),
            Weight::Matrix { size, .. } => format!("a {size}×{size} matrix"),
            Weight::MatrixPerSample { size, values } => {
                format!("{} per-sample {size}×{size} matrices", values.len() / (size * size).max(1))
            }
        }
    }

    /// The blocks as k×k matrices: (block size, values, number of blocks).
    fn blocks(&self) -> (usize, std::borrow::Cow<'_, [f64]>, usize) {
        use std::borrow::Cow;
        match self {
            Weight::Scalar(q) => (1, Cow::Owned(vec![*q]), 1),
            Weight::ScalarPerSample(v) => (1, Cow::Borrowed(&v[..]), v.len()),
            Weight::Matrix { size, values } => (*size, Cow::Borrowed(&values[..]), 1),
            Weight::MatrixPerSample { size, values } => {
                (*size, Cow::Borrowed(&values[..]), values.len() / (size * size).max(1))
            }
        }
    }

    /// Checks the values alone: finite; matrices k×k (k ≥ 1, whole blocks), symmetric (to
    /// 1e−12 of their largest entry) and positive semidefinite (smallest eigenvalue ≥ −1e−12 of
    /// the largest magnitude); scalars ≥ 0.
    pub(crate) fn check(&self, name: &str) -> Result<()> {
        let (k, values, count) = self.blocks();
        if let Weight::Matrix { size, values } | Weight::MatrixPerSample { size, values } = self {
            let whole = *size > 0 && values.len() % (size * size) == 0 && !values.is_empty();
            let single = !matches!(self, Weight::Matrix { .. }) || values.len() == size * size;
            if !whole || !single {
                return Err(Error::argument(name, format!("has {} values, not {}×{size} blocks", values.len(), size)));
            }
        }
        if count == 0 {
            return Err(Error::argument(name, "is empty"));
        }
        ensure_finite(name, &values)?;
        for (t, block) in values.chunks_exact(k * k).enumerate() {
            let at = if self.is_per_sample() { format!(" at sample {t}") } else { String::new() };
            if k == 1 {
                if block[0] < 0.0 {
                    return Err(Error::argument(name, format!("must be ≥ 0, got {}{at}", block[0])));
                }
                continue;
            }
            let scale = block.iter().fold(0.0f64, |s, v| s.max(v.abs()));
            for r in 0..k {
                for c in 0..r {
                    if (block[r * k + c] - block[c * k + r]).abs() > 1e-12 * scale {
                        return Err(Error::argument(
                            name,
                            format!(
                                "must be symmetric{at}: entry ({r}, {c}) is {} but ({c}, {r}) is {}",
                                block[r * k + c],
                                block[c * k + r]
                            ),
                        ));
                    }
                }
            }
            let lowest = smallest_eigenvalue(block, k, 0.0);
            if lowest < -1e-12 * scale {
                return Err(Error::argument(
                    name,
                    format!("must be positive semidefinite{at}: its smallest eigenvalue is {lowest:e}"),
                ));
            }
        }
        Ok(())
    }
}

/// λ_min(M + shift I) of a symmetric k×k block.
pub(crate) fn smallest_eigenvalue(block: &[f64], k: usize, shift: f64) -> f64 {
    let m = nalgebra::DMatrix::from_fn(k, k, |r, c| {
        0.5 * (block[r * k + c] + block[c * k + r]) + if r == c { shift } else { 0.0 }
    });
    m.symmetric_eigenvalues().iter().copied().fold(f64::INFINITY, f64::min)
}

/// The weights Q, R and ρ of (N1).
#[derive(Debug, Clone, PartialEq)]
pub struct NormOptimalWeights {
    /// Q, on the error (p×p blocks).
    pub q: Weight,
    /// R, on the change of input (m×m blocks).
    pub r: Weight,
    /// ρ, on the input itself (ρ I).
    pub input_weight: f64,
}

impl NormOptimalWeights {
    /// Q = I, R = w I: the scalar law ‖e‖² + w ‖Δ‖² + ρ ‖u‖².
    pub fn scalar(w: f64, input_weight: f64) -> Self {
        NormOptimalWeights { q: Weight::Scalar(1.0), r: Weight::Scalar(w), input_weight }
    }

    /// The scalar (w, ρ) when Q = I and R = w I.
    pub fn as_scalar(&self) -> Option<(f64, f64)> {
        match (&self.q, &self.r) {
            (Weight::Scalar(q), Weight::Scalar(w)) if *q == 1.0 => Some((*w, self.input_weight)),
            _ => None,
        }
    }

    /// Checks the weights without a plant: ρ finite and ≥ 0; Q and R finite, symmetric and
    /// positive semidefinite ([`Weight`]); every R_i + ρ I positive definite (see the module docs
    /// for why R = ρ = 0 is refused). A scalar R is named `w`. The one place these rules are
    /// written.
    pub fn check(&self) -> Result<()> {
        if let Weight::Scalar(w) = self.r {
            check_weights(w, self.input_weight)?;
        } else {
            check_weights(1.0, self.input_weight)?;
            self.r.check("R")?;
            let (k, values, _) = self.r.blocks();
            for (t, block) in values.chunks_exact(k * k).enumerate() {
                let lowest = smallest_eigenvalue(block, k, self.input_weight);
                if lowest.is_nan() || lowest <= 0.0 {
                    let at = if self.r.is_per_sample() { format!(" at sample {t}") } else { String::new() };
                    return Err(Error::argument(
                        "R",
                        format!(
                            "R + input_weight·I must be positive definite{at} (its smallest eigenvalue is {lowest:e}): \
                             R = input_weight = 0 is the inverse-model update, refused (see NormOptimalILC)"
                        ),
                    ));
                }
            }
        }
        self.q.check("Q")
    }
}

/// The scalar weights of the norm-optimal update: w and input_weight finite and ≥ 0, and not
/// both 0 (see the module docs for why w = ρ = 0 is refused).
pub fn check_weights(w: f64, input_weight: f64) -> Result<()> {
    for (name, value) in [("w", w), ("input_weight", input_weight)] {
        if !(value.is_finite() && value >= 0.0) {
            return Err(Error::argument(name, format!("must be finite and ≥ 0, got {value}")));
        }
    }
    if w + input_weight <= 0.0 {
        return Err(Error::argument(
            "w",
            "w = input_weight = 0 is the inverse-model update u + G⁻¹ e; solving it through \
             GᵀG squares the condition number of G, which grows without bound in N for \
             non-minimum-phase plants, so it is refused: use w > 0 (a small w is fine)",
        ));
    }
    Ok(())
}

/// A weight resolved against the plant and N: k×k blocks, one (constant) or N of them.
#[derive(Debug, Clone)]
pub(crate) struct Blocks {
    k: usize,
    pub(crate) values: Vec<f64>,
    varying: bool,
}

impl Blocks {
    /// `weight` as k×k blocks (scalars times I; matrices symmetrised), checking its size against
    /// `k` (`what`, e.g. "outputs") and a per-sample weight's length against N = `dim`; `shift`
    /// is added to the diagonal (ρ for R_ρ).
    pub(crate) fn new(weight: &Weight, name: &str, k: usize, what: &str, dim: usize, shift: f64) -> Result<Self> {
        let (size, values, count) = weight.blocks();
        if size != 1 && size != k {
            return Err(Error::argument(
                name,
                format!("is {}, expected {k}×{k} (the plant has {k} {what}) or a scalar", weight.shape()),
            ));
        }
        if weight.is_per_sample() && count != dim {
            return Err(Error::argument(
                name,
                format!("is {}, expected N = {dim} (one per lifted sample)", weight.shape()),
            ));
        }
        let mut out = Vec::with_capacity(count * k * k);
        for block in values.chunks_exact(size * size) {
            for r in 0..k {
                for c in 0..k {
                    let v = if size == 1 {
                        if r == c {
                            block[0]
                        } else {
                            0.0
                        }
                    } else {
                        0.5 * (block[r * k + c] + block[c * k + r])
                    };
                    out.push(if r == c { v + shift } else { v });
                }
            }
        }
        Ok(Blocks { k, values: out, varying: weight.is_per_sample() })
    }

    #[inline]
    pub(crate) fn at(&self, i: usize) -> &[f64] {
        let kk = self.k * self.k;
        let t = if self.varying { i } else { 0 };
        &self.values[t * kk..(t + 1) * kk]
    }

    /// True for 1·I at every sample.
    fn is_identity(&self) -> bool {
        !self.varying
            && (0..self.k).all(|r| (0..self.k).all(|c| self.values[r * self.k + c] == if r == c { 1.0 } else { 0.0 }))
    }
}

/// x ← H⁻¹ x for the factor of [`factor_curvature`] (m = 1: x · (1/H)). Forced inline: it runs
/// in the batched kernel's SIMD lanes too.
#[inline(always)]
fn solve_curvature<T: Real>(factor: &[f64], m: usize, x: &mut [T]) {
    if m == 1 {
        x[0] = x[0].scale(factor[0]);
        return;
    }
    // L y = x (forward), Lᵀ z = y (backward); the diagonal of L is stored inverted.
    for r in 0..m {
        let s = sum_real(r, |c| x[c].scale(factor[r * m + c]));
        x[r] = x[r].sub(s).scale(factor[r * m + r]);
    }
    for r in (0..m).rev() {
        let s = sum_real(m - r - 1, |t| x[r + 1 + t].scale(factor[(r + 1 + t) * m + r]));
        x[r] = x[r].sub(s).scale(factor[r * m + r]);
    }
}

/// The factor of the curvature H (m×m, symmetric positive definite) that [`solve_curvature`]
/// uses: 1/H for m = 1, else the Cholesky factor L (H = L Lᵀ, lower) with its diagonal
/// inverted; `None` when H is not positive definite in floating point.
fn factor_curvature(h: &[f64], m: usize, factor: &mut [f64]) -> Option<()> {
    if m == 1 {
        factor[0] = 1.0 / h[0];
        return (h[0] > 0.0).then_some(());
    }
    factor.fill(0.0);
    for r in 0..m {
        for c in 0..=r {
            let s: f64 = (0..c).map(|k| factor[r * m + k] * factor[c * m + k]).sum();
            let v = h[r * m + c] - s;
            if r == c {
                if v.is_nan() || v <= 0.0 {
                    return None;
                }
                factor[r * m + r] = v.sqrt();
            } else {
                factor[r * m + c] = v / factor[c * m + c];
            }
        }
    }
    for r in 0..m {
        factor[r * m + r] = 1.0 / factor[r * m + r];
    }
    Some(())
}

/// The precomputed norm-optimal update for one (plant, N, Q, R, ρ).
#[derive(Debug, Clone)]
pub struct NormOptimalUpdate {
    realization: LiftedRealization,
    /// N, the number of lifted samples.
    dim: usize,
    weights: NormOptimalWeights,
    /// c = w + ρ when Q = I and R = w I.
    shift: Option<f64>,
    n: usize,
    m: usize,
    p: usize,
    /// Q_i (p×p), for the residual checks.
    q: Blocks,
    /// R_ρ,i = R_i + ρ I (m×m).
    curvature_shift: Blocks,
    /// Q_i D_i (p×m): one block, or one per sample when the plant or Q vary.
    qd: Vec<f64>,
    weighted_varying: bool,
    /// For steps i < `first_varying` the gains equal those of `first_varying` exactly.
    first_varying: usize,
    /// One block a step for i = first_varying … N−1 ([`Self::stride`] entries each, row-major):
    /// K_i (m×n), the factor of H_i ([`factor_curvature`], m×m), and the closed loop of (N10),
    /// A − B K_i (n×n) and Q_i (C − D K_i) (p×n).
    steps: Vec<f64>,
}

/// The stored block of one step as fixed-size arrays (the layout of `NormOptimalUpdate::steps`).
#[derive(Clone, Copy)]
pub(crate) struct StepFixed<const K: usize, const M: usize, const P: usize> {
    k: [[f64; K]; M],
    factor: [[f64; M]; M],
    a_cl: [[f64; K]; K],
    qc_cl: [[f64; K]; P],
}

impl<const K: usize, const M: usize, const P: usize> StepFixed<K, M, P> {
    /// Entries of a block.
    const STRIDE: usize = M * K + M * M + (K + P) * K;

    #[inline(always)]
    fn load(block: &[f64]) -> Self {
        let block = &block[..Self::STRIDE];
        let (k, rest) = block.split_at(M * K);
        let (factor, rest) = rest.split_at(M * M);
        let (a_cl, qc_cl) = rest.split_at(K * K);
        StepFixed { k: fixed_rows(k), factor: fixed_rows(factor), a_cl: fixed_rows(a_cl), qc_cl: fixed_rows(qc_cl) }
    }
}

impl NormOptimalUpdate {
    /// The scalar law (Q = I, R = w I) for horizon `dim`: w, `input_weight` finite, ≥ 0, with
    /// w + input_weight > 0 (see the module docs for why w = ρ = 0 is refused).
    pub fn new(realization: &LiftedRealization, dim: usize, w: f64, input_weight: f64) -> Result<Self> {
        Self::build(realization, dim, &NormOptimalWeights::scalar(w, input_weight), true)
    }

    /// Runs the Riccati sweep (N4)–(N6) for horizon `dim` (a time-varying plant's own lifted
    /// horizon) and the weights Q, R, ρ ([`NormOptimalWeights::check`]).
    pub fn with_weights(realization: &LiftedRealization, dim: usize, weights: &NormOptimalWeights) -> Result<Self> {
        Self::build(realization, dim, weights, true)
    }

    /// `with_weights`, with the storage of the repeated stationary gains optional (tests check
    /// that it changes nothing).
    fn build(
        realization: &LiftedRealization,
        dim: usize,
        weights: &NormOptimalWeights,
        stop_at_fixed_point: bool,
    ) -> Result<Self> {
        positive("n", dim)?;
        weights.check()?;
        if let Some(h) = realization.horizon() {
            if h != dim {
                return Err(Error::argument(
                    "n",
                    format!("is {dim}, but the time-varying plant's lifted horizon is N = {h}"),
                ));
            }
        }
        let (n, m, p) = (realization.order(), realization.inputs(), realization.outputs());
        let q = Blocks::new(&weights.q, "Q", p, "outputs", dim, 0.0)?;
        let curvature_shift = if let Weight::Scalar(w) = weights.r {
            // c = w + ρ, as one sum (the scalar law's shift).
            Blocks { k: 1, values: vec![w + weights.input_weight], varying: false }
        } else {
            Blocks::new(&weights.r, "R", m, "inputs", dim, weights.input_weight)?
        };
        let curvature_shift = if m > 1 && curvature_shift.k == 1 {
            let c = curvature_shift.values[0];
            Blocks {
                k: m,
                values: (0..m * m).map(|t| if t % (m + 1) == 0 { c } else { 0.0 }).collect(),
                varying: false,
            }
        } else {
            curvature_shift
        };
        let shift = weights.as_scalar().map(|(w, rho)| w + rho);

        // Q_i C_i and Q_i D_i.
        let weighted_varying = realization.horizon().is_some() || q.varying;
        let count = if weighted_varying { dim } else { 1 };
        let mut qc: Vec<f64> = Vec::with_capacity(count * p * n);
        let mut qd = Vec::with_capacity(count * p * m);
        for i in 0..count {
            let (s, qi) = (realization.at(i), q.at(i));
            for r in 0..p {
                for j in 0..n {
                    qc.push((0..p).map(|t| qi[r * p + t] * s.c_l[t * n + j]).sum());
                }
            }
            for r in 0..p {
                for j in 0..m {
                    qd.push((0..p).map(|t| qi[r * p + t] * s.d_l[t * m + j]).sum());
                }
            }
        }
        let invariant = !weighted_varying && !curvature_shift.varying;

        let mut pm = vec![0.0; n * n]; // P_{i+1}, row-major, symmetric
        let mut p_next = vec![0.0; n * n];
        let mut pb = vec![0.0; n * m];
        let mut h = vec![0.0; m * m];
        let mut k = vec![0.0; m * n];
        let mut factor = vec![0.0; m * m];
        let mut a_cl = vec![0.0; n * n];
        let mut c_cl = vec![0.0; p * n];
        let mut qc_cl = vec![0.0; p * n];
        let mut rk = vec![0.0; m * n];
        let mut tmp = vec![0.0; n * n];
        let mut column = vec![0.0; m];
        // Step blocks in backward order (i = N−1, N−2, …), reversed at the end.
        let mut steps_rev: Vec<f64> = Vec::new();
        for i in (0..dim).rev() {
            let s = realization.at(i);
            let (a, b, c, d) = (s.a, s.b, s.c_l, s.d_l);
            let w_i = if weighted_varying { i } else { 0 };
            let (qc_i, qd_i) = (&qc[w_i * p * n..(w_i + 1) * p * n], &qd[w_i * p * m..(w_i + 1) * p * m]);
            let (q_i, rc_i) = (q.at(i), curvature_shift.at(i));
            // PB (n×m); H = DᵀQD + R_ρ + BᵀPB (N4); M = DᵀQC + BᵀPA, K = H⁻¹ M (N5).
            for r in 0..n {
                for col in 0..m {
                    pb[r * m + col] = (0..n).map(|t| pm[r * n + t] * b[t * m + col]).sum();
                }
            }
            for r in 0..m {
                for col in 0..m {
                    h[r * m + col] = (0..p).map(|t| d[t * m + r] * qd_i[t * m + col]).sum::<f64>()
                        + rc_i[r * m + col]
                        + (0..n).map(|t| b[t * m + r] * pb[t * m + col]).sum::<f64>();
                }
            }
            let factored = factor_curvature(&h, m, &mut factor);
            for j in 0..n {
                for r in 0..m {
                    column[r] = (0..p).map(|t| d[t * m + r] * qc_i[t * n + j]).sum::<f64>()
                        + (0..n).map(|t| a[t * n + j] * pb[t * m + r]).sum::<f64>();
                }
                if m == 1 {
                    k[j] = column[0] / h[0];
                } else {
                    solve_curvature(&factor, m, &mut column);
                    for r in 0..m {
                        k[r * n + j] = column[r];
                    }
                }
            }
            if factored.is_none() || !(h.iter().all(|v| v.is_finite()) && k.iter().all(|v| v.is_finite())) {
                return Err(Error::Numerical(format!(
                    "the Riccati sweep of the norm-optimal update overflowed at step {i} of {dim}"
                )));
            }
            // A_cl = A − B K, C_cl = C − D K and Q C_cl: the closed loop of (N6) and (N10).
            for r in 0..n {
                for j in 0..n {
                    a_cl[r * n + j] = a[r * n + j] - (0..m).map(|t| b[r * m + t] * k[t * n + j]).sum::<f64>();
                }
            }
            for r in 0..p {
                for j in 0..n {
                    c_cl[r * n + j] = c[r * n + j] - (0..m).map(|t| d[r * m + t] * k[t * n + j]).sum::<f64>();
                }
            }
            for r in 0..p {
                for j in 0..n {
                    qc_cl[r * n + j] = (0..p).map(|t| q_i[t * p + r] * c_cl[t * n + j]).sum();
                }
            }
            for block in [&k, &factor, &a_cl, &qc_cl] {
                steps_rev.extend_from_slice(block);
            }
            if i == 0 {
                break;
            }
            // P_i = A_clᵀ P A_cl + C_clᵀ Q C_cl + Kᵀ R_ρ K (N6).
            for r in 0..m {
                for j in 0..n {
                    rk[r * n + j] = (0..m).map(|t| rc_i[t * m + r] * k[t * n + j]).sum();
                }
            }
            for r in 0..n {
                for j in 0..n {
                    tmp[r * n + j] = (0..n).map(|t| pm[r * n + t] * a_cl[t * n + j]).sum();
                }
            }
            for r in 0..n {
                for j in r..n {
                    let v: f64 = (0..n).map(|t| a_cl[t * n + r] * tmp[t * n + j]).sum::<f64>()
                        + (0..p).map(|t| qc_cl[t * n + r] * c_cl[t * n + j]).sum::<f64>()
                        + (0..m).map(|t| rk[t * n + r] * k[t * n + j]).sum::<f64>();
                    p_next[r * n + j] = v;
                    p_next[j * n + r] = v;
                }
            }
            if stop_at_fixed_point && invariant && p_next == pm {
                // P_i = P_{i+1} bit for bit: K_{i−1}, H_{i−1}, P_{i−1} are the same function of
                // the same P, so every step ≤ i repeats K_i and H_i exactly. Stop storing.
                break;
            }
            std::mem::swap(&mut pm, &mut p_next);
        }
        // Stored steps are first … N−1; steps before `first` repeat step `first` exactly.
        let stride = Self::stride_of(n, m, p);
        let stored = steps_rev.len() / stride;
        let first = dim - stored;
        let steps: Vec<f64> = steps_rev.chunks_exact(stride).rev().flatten().copied().collect();
        Ok(NormOptimalUpdate {
            realization: realization.clone(),
            dim,
            weights: weights.clone(),
            shift,
            n,
            m,
            p,
            q,
            curvature_shift,
            qd,
            weighted_varying,
            first_varying: first,
            steps,
        })
    }

    /// The horizon N (lifted samples).
    pub fn dim(&self) -> usize {
        self.dim
    }

    /// The weights Q, R, ρ.
    pub fn weights(&self) -> &NormOptimalWeights {
        &self.weights
    }

    /// ρ, the weight on the input itself.
    pub fn input_weight(&self) -> f64 {
        self.weights.input_weight
    }

    /// c = w + ρ, the shift of the normal matrix c I + GᵀG, for the scalar law (Q = I, R = w I).
    pub fn shift(&self) -> Option<f64> {
        self.shift
    }

    /// The number of steps whose Riccati gains are stored (the rest repeat the first stored one
    /// exactly, see the module docs).
    pub fn stored_gains(&self) -> usize {
        self.steps.len() / Self::stride_of(self.n, self.m, self.p)
    }

    /// The realisation of G this update was built for.
    pub fn realization(&self) -> &LiftedRealization {
        &self.realization
    }

    /// In place: u ← u_{j+1} solving (N2), (GᵀQG + R_ρ) u_{j+1} = (GᵀQG + R) u_j + GᵀQ e_j.
    ///
    /// `u` must have N·m entries and `e` N·p (this is the unchecked kernel of the trial loop and
    /// panics otherwise; see [`NormOptimalUpdate::checked_update`]). Allocates one N·m-vector;
    /// use [`NormOptimalUpdate::update_with_scratch`] in a loop to avoid that.
    pub fn update(&self, u: &mut [f64], e: &[f64]) {
        let mut scratch = Vec::new();
        self.update_with_scratch(u, e, &mut scratch);
    }

    /// [`NormOptimalUpdate::update`] with a caller-held scratch vector (resized to N·m).
    pub fn update_with_scratch(&self, u: &mut [f64], e: &[f64], scratch: &mut Vec<f64>) {
        assert_eq!(u.len(), self.dim * self.m, "norm-optimal update: u has the wrong length");
        assert_eq!(e.len(), self.dim * self.p, "norm-optimal update: e has the wrong length");
        scratch.resize(self.dim * self.m, 0.0);
        let rho = self.weights.input_weight;
        // Δ solves (N2): r = e, β = −ρ u (N3).
        self.backward_sweep(|k| e[k], |k| -rho * u[k], scratch);
        self.forward_sweep(scratch, |k, delta| u[k] += delta);
    }

    /// `u_next` ← u_{j+1} from u_j = `u`: [`NormOptimalUpdate::update_with_scratch`] without
    /// the copy of u_j, u_{j+1,k} = u_{j,k} + Δ_k (the same bits). Lengths as there.
    pub fn update_into(&self, u: &[f64], e: &[f64], u_next: &mut [f64], scratch: &mut Vec<f64>) {
        self.backward_into(u, e, scratch);
        self.forward_into(u, scratch, u_next);
    }

    /// The first half of [`Self::update_into`]: f of the backward sweep (N7, N10) for u_j = `u`
    /// and e_j = `e` into `f` (resized to N·m), for [`Self::forward_into`] or
    /// [`Self::forward_pulled`]. Lengths as in [`Self::update`].
    pub(crate) fn backward_into(&self, u: &[f64], e: &[f64], f: &mut Vec<f64>) {
        assert_eq!(u.len(), self.dim * self.m, "norm-optimal update: u has the wrong length");
        assert_eq!(e.len(), self.dim * self.p, "norm-optimal update: e has the wrong length");
        f.resize(self.dim * self.m, 0.0);
        let rho = self.weights.input_weight;
        // Δ solves (N2): r = e, β = −ρ u (N3).
        self.backward_sweep(|k| e[k], |k| -rho * u[k], f);
    }

    /// The second half of [`Self::update_into`]: `u_next` ← u + Δ from the f of
    /// [`Self::backward_into`] (overwritten with Δ).
    pub(crate) fn forward_into(&self, u: &[f64], f: &mut [f64], u_next: &mut [f64]) {
        assert_eq!(u_next.len(), self.dim * self.m, "norm-optimal update: u_next has the wrong length");
        self.forward_sweep(f, |k, delta| u_next[k] = u[k] + delta);
    }

    /// The second half of [`Self::update_into`] pulled by the plant's recursion: `consumer` is
    /// handed `input(k)` = u_k + Δ_k (the same bits as [`Self::forward_into`]), which it must
    /// call once for each k in increasing order, with the fixed-size dimensions (n, m, p) of this
    /// update's model; so the forward sweep (N9, N10) and the next trial's simulation run in one
    /// loop, their dependency chains side by side. `Err(consumer)`, not called, when the model
    /// has no fixed-size kernel or `plant` has other dimensions.
    pub(crate) fn forward_pulled<C: PulledInput>(
        &self,
        u: &[f64],
        f: &[f64],
        plant: Dimensions,
        consumer: C,
    ) -> std::result::Result<C::Output, C> {
        assert!(u.len() == self.dim * self.m && f.len() >= self.dim * self.m);
        if plant != self.realization.dimensions() {
            return Err(consumer);
        }
        let pull = Pull { update: self, consumer, u, f };
        dispatch!(self.realization.dimensions(), pull, fixed, refuse())
    }

    /// [`NormOptimalUpdate::update`] with the lengths and finiteness checked, and the result too.
    pub fn checked_update(&self, u: &mut [f64], e: &[f64]) -> Result<()> {
        ensure_len("u", u, self.dim * self.m)?;
        ensure_len("e", e, self.dim * self.p)?;
        ensure_finite("u", u)?;
        ensure_finite("e", e)?;
        let mut next = u.to_vec();
        self.update(&mut next, e);
        ensure_solution_finite(&next)?;
        u.copy_from_slice(&next);
        Ok(())
    }

    /// x solving (GᵀQG + R_ρ) x = b (exact, O(N n (n + m + p))); b and x have N·m entries.
    pub fn solve_shifted_normal(&self, b: &[f64]) -> Result<Vec<f64>> {
        ensure_len("b", b, self.dim * self.m)?;
        ensure_finite("b", b)?;
        let mut f = vec![0.0; self.dim * self.m];
        self.solve_shifted_normal_into(b, &mut f);
        ensure_solution_finite(&f)?;
        Ok(f)
    }

    /// `f` ← x solving (GᵀQG + R_ρ) x = b, unchecked (lengths N·m; the kernel of
    /// [`NormOptimalUpdate::solve_shifted_normal`], for operators built on it).
    pub(crate) fn solve_shifted_normal_into(&self, b: &[f64], f: &mut [f64]) {
        self.backward_sweep(|_| 0.0, |k| b[k], f);
        self.forward_sweep(f, |_, _| ());
    }

    /// y = (GᵀQG + R_ρ) x by the recursions (for residual checks).
    pub fn apply_shifted_normal(&self, x: &[f64]) -> Result<Vec<f64>> {
        ensure_len("x", x, self.dim * self.m)?;
        ensure_finite("x", x)?;
        let mut gx = vec![0.0; self.dim * self.p];
        let mut y = vec![0.0; self.dim * self.m];
        self.realization.apply(x, &mut gx);
        if !self.q.is_identity() {
            let p = self.p;
            let mut qgx = vec![0.0; gx.len()];
            for i in 0..self.dim {
                let qi = self.q.at(i);
                for r in 0..p {
                    qgx[i * p + r] = (0..p).map(|t| qi[r * p + t] * gx[i * p + t]).sum();
                }
            }
            gx = qgx;
        }
        self.realization.apply_transpose(&gx, &mut y);
        if let Some(shift) = self.shift {
            y.iter_mut().zip(x).for_each(|(yi, xi)| *yi += shift * xi);
        } else {
            let m = self.m;
            for i in 0..self.dim {
                let ri = self.curvature_shift.at(i);
                for r in 0..m {
                    y[i * m + r] += (0..m).map(|t| ri[r * m + t] * x[i * m + t]).sum::<f64>();
                }
            }
        }
        ensure_solution_finite(&y)?;
        Ok(y)
    }

    /// Entries of a step block (K, the factor of H, A_cl, Q C_cl; `steps`).
    fn stride_of(n: usize, m: usize, p: usize) -> usize {
        m * n + m * m + (n + p) * n
    }

    /// The step block of sample i (steps before `first_varying` repeat the first stored one),
    /// split into (K_i, factor of H_i, A_cl,i, Q_i C_cl,i).
    #[inline]
    fn step(&self, i: usize) -> (&[f64], &[f64], &[f64], &[f64]) {
        let (n, m) = (self.n, self.m);
        let stride = Self::stride_of(n, m, self.p);
        let t = i.saturating_sub(self.first_varying);
        let block = &self.steps[t * stride..(t + 1) * stride];
        let (k, rest) = block.split_at(m * n);
        let (factor, rest) = rest.split_at(m * m);
        let (a_cl, qc_cl) = rest.split_at(n * n);
        (k, factor, a_cl, qc_cl)
    }

    /// [`Self::step`] as fixed-size arrays, for (n, m, p) = (K, M, P).
    #[inline(always)]
    fn step_fixed<const K: usize, const M: usize, const P: usize>(&self, i: usize) -> StepFixed<K, M, P> {
        let t = i.saturating_sub(self.first_varying) * StepFixed::<K, M, P>::STRIDE;
        StepFixed::load(&self.steps[t..])
    }

    /// Calls `step(i, f_i, block of step i)` for i = end−1 … 0 (`backward`) or 0 … end−1
    /// (`end` ≤ N): the blocks stored for i ≥ `first_varying` in turn, and the first one,
    /// loaded once, for the steps that repeat it. One call site, so that `step` is inlined into
    /// the loop.
    #[inline(always)]
    fn for_each_step<const K: usize, const M: usize, const P: usize>(
        &self,
        f: &mut [f64],
        end: usize,
        backward: bool,
        mut step: impl FnMut(usize, &mut [f64], &StepFixed<K, M, P>),
    ) {
        let first = self.first_varying.min(end);
        let (head, tail) = f[..end * M].split_at_mut(first * M);
        let blocks = self.steps.chunks_exact(StepFixed::<K, M, P>::STRIDE);
        let repeated = StepFixed::<K, M, P>::load(&self.steps);
        let head = head.chunks_exact_mut(M).map(|fi| (fi, None));
        let steps = head.chain(tail.chunks_exact_mut(M).zip(blocks).map(|(fi, block)| (fi, Some(block))));
        let mut visit = |i: usize, (fi, block): (&mut [f64], Option<&[f64]>)| {
            let g = block.map_or(repeated, StepFixed::load);
            step(i, fi, &g);
        };
        if backward {
            steps.rev().zip((0..end).rev()).for_each(|(at, i)| visit(i, at));
        } else {
            steps.zip(0..end).for_each(|(at, i)| visit(i, at));
        }
    }

    /// f_i = H_i⁻¹ h_i with h_i = DᵀQ r_i + β_i + Bᵀ p_{i+1} (N7) and p_i of (N8) in its
    /// closed-loop form (N10), backwards from p_N = 0; writes f into `f` (N·m). `r(k)`,
    /// `beta(k)` are the flat entries of r (N·p) and β (N·m). Plants with n ≤ 4 and m, p ≤ 2
    /// run the fixed-size kernel ([`Self::backward_fixed`]), every other the dynamic one; both
    /// do the same arithmetic in the same order (a unit test compares them bit for bit).
    fn backward_sweep(&self, r: impl Fn(usize) -> f64, beta: impl Fn(usize) -> f64, f: &mut [f64]) {
        dispatch!(self.realization.dimensions(), self, backward_fixed, backward_dynamic(r, beta, f))
    }

    /// [`Self::backward_sweep`] of the fixed-size kernel: the whole horizon from p_N = 0.
    #[inline(always)]
    fn backward_fixed<const K: usize, const M: usize, const P: usize>(
        &self,
        r: impl Fn(usize) -> f64,
        beta: impl Fn(usize) -> f64,
        f: &mut [f64],
    ) {
        self.backward_fixed_until::<K, M, P>(&r, &beta, f, self.dim, [0.0; K]);
    }

    /// Q_i D_i (p×m) of sample i, as a fixed-size array.
    #[inline(always)]
    fn weighted_fixed<const M: usize, const P: usize>(&self, i: usize) -> [[f64; M]; P] {
        let w = if self.weighted_varying { i } else { 0 };
        fixed_rows(&self.qd[w * P * M..])
    }

    /// [`Self::backward_sweep`] with the costate, the coefficients and the gains in registers
    /// (the dynamic kernel's arithmetic, expression for expression), over the samples before
    /// `end` from p_end = `costate`.
    #[inline(always)]
    pub(crate) fn backward_fixed_until<const K: usize, const M: usize, const P: usize>(
        &self,
        r: impl Fn(usize) -> f64,
        beta: impl Fn(usize) -> f64,
        f: &mut [f64],
        end: usize,
        mut costate: [f64; K],
    ) {
        let invariant = self.realization.horizon().is_none();
        let first = Fixed::<K, M, P>::load(self.realization.at(0));
        let qd_first = self.weighted_fixed::<M, P>(0);
        self.for_each_step::<K, M, P>(f, end, true, |i, fi, g| {
            let s = if invariant { first } else { Fixed::<K, M, P>::load(self.realization.at(i)) };
            let qd = if self.weighted_varying { self.weighted_fixed::<M, P>(i) } else { qd_first };
            let ri: [f64; P] = std::array::from_fn(|c| r(i * P + c));
            let bi: [f64; M] = std::array::from_fn(|a| beta(i * M + a));
            fi.copy_from_slice(&backward_step(g, &s, &qd, &mut costate, ri, bi));
        });
    }

    /// The backward sweep for any size (see [`Self::backward_sweep`]).
    fn backward_dynamic(&self, r: impl Fn(usize) -> f64, beta: impl Fn(usize) -> f64, f: &mut [f64]) {
        let (n, m, p) = (self.n, self.m, self.p);
        let mut costate = vec![0.0; n];
        let mut next = vec![0.0; n];
        let mut ri = vec![0.0; p];
        let mut bi = vec![0.0; m];
        for i in (0..self.dim).rev() {
            let (k, factor, a_cl, qc_cl) = self.step(i);
            let s = self.realization.at(i);
            let w = if self.weighted_varying { i } else { 0 };
            let qd = &self.qd[w * p * m..(w + 1) * p * m];
            ri.iter_mut().enumerate().for_each(|(c, v)| *v = r(i * p + c));
            bi.iter_mut().enumerate().for_each(|(a, v)| *v = beta(i * m + a));
            let h = &mut f[i * m..(i + 1) * m];
            for (a, ha) in h.iter_mut().enumerate() {
                *ha = (0..p).map(|c| qd[c * m + a] * ri[c]).sum::<f64>()
                    + bi[a]
                    + (0..n).map(|c| s.b[c * m + a] * costate[c]).sum::<f64>();
            }
            for (j, x) in next.iter_mut().enumerate() {
                *x = (0..p).map(|c| qc_cl[c * n + j] * ri[c]).sum::<f64>()
                    - (0..m).map(|c| k[c * n + j] * bi[c]).sum::<f64>();
            }
            solve_curvature(factor, m, h);
            for (row, pr) in costate.iter().enumerate() {
                let a_row = &a_cl[row * n..(row + 1) * n];
                next.iter_mut().zip(a_row).for_each(|(x, a)| *x += a * pr);
            }
            next.iter_mut().for_each(|x| *x = flush_tiny(*x)); // no subnormal costates
            std::mem::swap(&mut costate, &mut next);
        }
    }

    /// Δ_i = f_i − K_i s(i) (N9), s(i+1) = A_cl,i s(i) + B f_i (N10) from s(0) = 0; overwrites
    /// `f` with Δ and hands each entry Δ_k (k = i·m + channel) to `out`. Fixed-size or dynamic
    /// kernel as in [`Self::backward_sweep`].
    fn forward_sweep(&self, f: &mut [f64], out: impl FnMut(usize, f64)) {
        dispatch!(self.realization.dimensions(), self, forward_fixed, forward_dynamic(f, out))
    }

    /// [`Self::forward_sweep`] of the fixed-size kernel: the whole horizon from s(0) = 0.
    #[inline(always)]
    fn forward_fixed<const K: usize, const M: usize, const P: usize>(
        &self,
        f: &mut [f64],
        out: impl FnMut(usize, f64),
    ) {
        self.forward_fixed_until::<K, M, P>(f, out, self.dim);
    }

    /// [`Self::forward_sweep`] with the state, the coefficients and the gains in registers,
    /// over the samples before `end` from s(0) = 0; returns s(end).
    #[inline(always)]
    pub(crate) fn forward_fixed_until<const K: usize, const M: usize, const P: usize>(
        &self,
        f: &mut [f64],
        mut out: impl FnMut(usize, f64),
        end: usize,
    ) -> [f64; K] {
        let invariant = self.realization.horizon().is_none();
        let first = Fixed::<K, M, P>::load(self.realization.at(0));
        let mut state = [0.0; K];
        self.for_each_step::<K, M, P>(f, end, false, |i, fi, g| {
            let s = if invariant { first } else { Fixed::<K, M, P>::load(self.realization.at(i)) };
            let delta = forward_step(g, &s, &mut state, std::array::from_fn(|j| fi[j]));
            for (a, (fa, da)) in fi.iter_mut().zip(delta).enumerate() {
                *fa = da;
                out(i * M + a, da);
            }
        });
        state
    }

    /// The forward sweep for any size (see [`Self::forward_sweep`]).
    fn forward_dynamic(&self, f: &mut [f64], mut out: impl FnMut(usize, f64)) {
        let (n, m) = (self.n, self.m);
        let mut state = vec![0.0; n];
        let mut next = vec![0.0; n];
        let mut feed = vec![0.0; m];
        for (i, fi) in f[..self.dim * m].chunks_exact_mut(m).enumerate() {
            let (k, _, a_cl, _) = self.step(i);
            let s = self.realization.at(i);
            feed.copy_from_slice(fi);
            for (a, delta) in fi.iter_mut().enumerate() {
                *delta -= dot(&k[a * n..(a + 1) * n], &state);
                out(i * m + a, *delta);
            }
            for (row, nr) in next.iter_mut().enumerate() {
                *nr = flush_tiny(dot(&s.b[row * m..(row + 1) * m], &feed) + dot(&a_cl[row * n..(row + 1) * n], &state));
            }
            std::mem::swap(&mut state, &mut next);
        }
    }
}

/// One step of the backward sweep with fixed sizes: f_i = H_i⁻¹ h_i (N7) returned, with
/// h_i = (Q_i D_i)ᵀ r_i + β_i + Bᵀ p_{i+1}, and p_i of (N10) left in `costate` (which holds
/// p_{i+1} on entry; flushed: no subnormal costates). `qd` is Q_i D_i.
#[inline(always)]
fn backward_step<const K: usize, const M: usize, const P: usize, T: Real>(
    g: &StepFixed<K, M, P>,
    s: &Fixed<K, M, P>,
    qd: &[[f64; M]; P],
    costate: &mut [T; K],
    ri: [T; P],
    bi: [T; M],
) -> [T; M] {
    let mut h: [T; M] =
        reals(|a| sum_real(P, |c| ri[c].scale(qd[c][a])).add(bi[a]).add(sum_real(K, |c| costate[c].scale(s.b[c][a]))));
    let mut next: [T; K] =
        reals(|j| sum_real(P, |c| ri[c].scale(g.qc_cl[c][j])).sub(sum_real(M, |c| bi[c].scale(g.k[c][j]))));
    solve_curvature(g.factor.as_flattened(), M, &mut h);
    for (row, pr) in g.a_cl.iter().zip(&*costate) {
        next.iter_mut().zip(row).for_each(|(x, a)| *x = x.add(pr.scale(*a)));
    }
    *costate = reals(|k| next[k].flush());
    h
}

/// The two sweeps of a time-invariant single-input single-output model of order K one sample
/// at a time, for the lanes of a batched sweep ([`crate::batch`]): [`Self::step`] loads the
/// gains of sample i (shared by the lanes), [`Self::backward`] and [`Self::forward`] are the
/// steps of [`NormOptimalUpdate::backward_into`] and of the pulled forward sweep, the same
/// functions, so a lane's update is the single run's bit for bit.
#[derive(Clone, Copy)]
pub(crate) struct SisoSweeps<'a, const K: usize> {
    update: &'a NormOptimalUpdate,
    model: Fixed<K, 1, 1>,
    qd: [[f64; 1]; 1],
}

/// The gains of one sample of [`SisoSweeps`] (K_i, 1/H_i, A_cl,i, Q_i C_cl,i).
pub(crate) type SisoStep<const K: usize> = StepFixed<K, 1, 1>;

impl<'a, const K: usize> SisoSweeps<'a, K> {
    /// `update`'s sweeps when its model is time-invariant, single-input single-output, of order
    /// K; `None` otherwise.
    pub(crate) fn new(update: &'a NormOptimalUpdate) -> Option<Self> {
        let realization = &update.realization;
        let siso = Dimensions { states: K, inputs: 1, outputs: 1 };
        (realization.is_siso_invariant() && realization.dimensions() == siso).then(|| SisoSweeps {
            update,
            model: Fixed::load(realization.at(0)),
            qd: update.weighted_fixed::<1, 1>(0),
        })
    }

    /// The gains of sample i.
    #[inline(always)]
    pub(crate) fn step(&self, i: usize) -> SisoStep<K> {
        self.update.step_fixed(i)
    }

    /// Sample i of the backward sweep (gains `g` of sample i) for r_i = e_i and β_i = −ρ u_i
    /// ([`NormOptimalUpdate::backward_into`]): f_i returned, p_i left in `costate`.
    #[inline(always)]
    pub(crate) fn backward<T: Real>(&self, g: &SisoStep<K>, i: usize, costate: &mut [T; K], e: T, u: T) -> T {
        let qd = if self.update.weighted_varying { self.update.weighted_fixed::<1, 1>(i) } else { self.qd };
        let rho = self.update.weights.input_weight;
        backward_step(g, &self.model, &qd, costate, [e], [u.scale(-rho)])[0]
    }

    /// A sample of the forward sweep (gains `g`) from its f: Δ_i returned, s(i+1) left in
    /// `state`.
    #[inline(always)]
    pub(crate) fn forward<T: Real>(&self, g: &SisoStep<K>, state: &mut [T; K], f: T) -> T {
        forward_step(g, &self.model, state, [f])[0]
    }
}

/// One step of the forward sweep with fixed sizes: Δ_i = f_i − K_i s(i) (N9) returned, and
/// s(i+1) = A_cl,i s(i) + B f_i (N10) left in `state` (flushed: no subnormal states).
#[inline(always)]
fn forward_step<const K: usize, const M: usize, const P: usize, T: Real>(
    g: &StepFixed<K, M, P>,
    s: &Fixed<K, M, P>,
    state: &mut [T; K],
    feed: [T; M],
) -> [T; M] {
    let delta = reals(|a| feed[a].sub(dot_real(&g.k[a], state)));
    *state = reals(|row| dot_real(&s.b[row], &feed).add(dot_real(&g.a_cl[row], state)).flush());
    delta
}

/// [`NormOptimalUpdate::forward_pulled`]'s arguments, dispatched on the model's dimensions.
struct Pull<'a, C> {
    update: &'a NormOptimalUpdate,
    consumer: C,
    u: &'a [f64],
    f: &'a [f64],
}

impl<C: PulledInput> Pull<'_, C> {
    /// A dynamic-size model: not pulled.
    fn refuse(self) -> std::result::Result<C::Output, C> {
        Err(self.consumer)
    }

    /// (n, m, p) = (K, M, P): the forward sweep's steps (the arithmetic of
    /// `NormOptimalUpdate::forward_fixed`) computed as the consumer pulls ([`Pulled::input`]).
    #[inline(always)]
    fn fixed<const K: usize, const M: usize, const P: usize>(self) -> std::result::Result<C::Output, C> {
        let Pull { update, consumer, u, f } = self;
        let first = Fixed::<K, M, P>::load(update.realization.at(0));
        Ok(consumer.run::<K, M, P>(Pulled { update, u, f, first, state: [0.0; K], delta: [0.0; M] }))
    }
}

/// The state of a pulled forward sweep ([`Pull::fixed`]).
struct Pulled<'a, const K: usize, const M: usize, const P: usize> {
    update: &'a NormOptimalUpdate,
    u: &'a [f64],
    f: &'a [f64],
    /// The plant's coefficients at sample 0 (every sample's when time-invariant).
    first: Fixed<K, M, P>,
    state: [f64; K],
    delta: [f64; M],
}

impl<const K: usize, const M: usize, const P: usize> Input for Pulled<'_, K, M, P> {
    /// Entry k of U_j + Δ: sample i = k / m's step is taken at its first entry. Forced inline,
    /// so that it sits in the plant's loop, not behind a call.
    #[inline(always)]
    fn input(&mut self, k: usize) -> f64 {
        let (i, channel) = (k / M, k % M);
        if channel == 0 {
            let update = self.update;
            let g = update.step_fixed::<K, M, P>(i);
            let s = match update.realization.horizon() {
                None => self.first,
                Some(_) => Fixed::<K, M, P>::load(update.realization.at(i)),
            };
            let feed = std::array::from_fn(|j| self.f[i * M + j]);
            self.delta = forward_step(&g, &s, &mut self.state, feed);
        }
        self.u[k] + self.delta[channel]
    }
}

/// What runs with an input pulled entry by entry ([`NormOptimalUpdate::forward_pulled`]): the
/// next trial's simulation, given the fixed-size dimensions of the recursion that pulls.
pub(crate) trait PulledInput {
    type Output;
    /// Runs, calling `input.input(k)` once for each k = 0 … N·m − 1 in increasing order.
    fn run<const K: usize, const M: usize, const P: usize>(self, input: impl Input) -> Self::Output;
}

fn ensure_solution_finite(x: &[f64]) -> Result<()> {
    if all_finite(x) {
        Ok(())
    } else {
        Err(Error::Numerical("the norm-optimal solve produced a non-finite value".into()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lifted::lower_toeplitz;
    use crate::plant::{random_stable_mimo, test_rng, StateSpace, TimeVaryingStateSpace};
    use faer::linalg::solvers::Solve;
    use faer::{Mat, Side};
    use rand::rngs::StdRng;
    use rand::{Rng, SeedableRng};

    mod legacy {
        use super::super::ensure_solution_finite;
        use crate::error::{ensure_finite, ensure_len, Error, Result};
        use crate::plant::{dot, flush_tiny, positive, LiftedRealization};

        /// The SISO implementation of this module before MIMO plants, verbatim: the oracle of the
        /// bit-for-bit test.
        #[derive(Debug, Clone)]
        #[allow(dead_code)]
        pub struct Legacy {
            realization: LiftedRealization,
            dim: usize,
            w: f64,
            input_weight: f64,
            /// c = w + ρ.
            shift: f64,
            n: usize,
            a: Vec<f64>,
            b: Vec<f64>,
            c: Vec<f64>,
            d: f64,
            /// For steps i < `first_varying` the gains equal those of `first_varying` exactly.
            first_varying: usize,
            /// k_i for i = first_varying … N−1, row i − first_varying, n entries each.
            gains: Vec<f64>,
            /// 1 / R_i for the same steps.
            pub(super) inverse_curvature: Vec<f64>,
        }

        impl Legacy {
            /// Runs the Riccati sweep for horizon `dim` and weights `w`, `input_weight` (both finite,
            /// ≥ 0, with w + input_weight > 0; see the module docs for why w = ρ = 0 is refused).
            pub fn new(realization: &LiftedRealization, dim: usize, w: f64, input_weight: f64) -> Result<Self> {
                Self::build(realization, dim, w, input_weight, true)
            }

            /// `new`, with the storage of the repeated stationary gains optional (tests check that it
            /// changes nothing).
            fn build(
                realization: &LiftedRealization,
                dim: usize,
                w: f64,
                input_weight: f64,
                stop_at_fixed_point: bool,
            ) -> Result<Self> {
                positive("n", dim)?;
                super::check_weights(w, input_weight)?;
                let shift = w + input_weight;
                assert!(realization.is_siso_invariant());
                let s = realization.at(0);
                let (a, b, c, d) = (s.a, s.b, s.c_l, s.d_l[0]);
                let n = realization.order();
                let (a, b, c) = (a.to_vec(), b.to_vec(), c.to_vec());

                let mut p = vec![0.0; n * n]; // P_{i+1}, row-major, symmetric
                let mut p_next = vec![0.0; n * n];
                let mut pb = vec![0.0; n];
                let mut k = vec![0.0; n];
                let mut a_cl = vec![0.0; n * n];
                let mut c_cl = vec![0.0; n];
                let mut tmp = vec![0.0; n * n];
                // Gains in backward order (i = N−1, N−2, …), reversed at the end.
                let mut gains_rev: Vec<f64> = Vec::new();
                let mut inv_rev: Vec<f64> = Vec::new();
                for i in (0..dim).rev() {
                    // pb = P B, R = D² + c + Bᵀ P B, k = (D Cᵀ + Aᵀ P B) / R.
                    for r in 0..n {
                        pb[r] = dot(&p[r * n..(r + 1) * n], &b);
                    }
                    let curvature = d * d + shift + dot(&b, &pb);
                    for (j, kj) in k.iter_mut().enumerate() {
                        let atpb: f64 = (0..n).map(|r| a[r * n + j] * pb[r]).sum();
                        *kj = (d * c[j] + atpb) / curvature;
                    }
                    if !(curvature.is_finite() && k.iter().all(|v| v.is_finite())) {
                        return Err(Error::Numerical(format!(
                            "the Riccati sweep of the norm-optimal update overflowed at step {i} of {dim}"
                        )));
                    }
                    gains_rev.extend_from_slice(&k);
                    inv_rev.push(1.0 / curvature);
                    if i == 0 {
                        break;
                    }
                    // P_i = A_clᵀ P A_cl + C_clᵀ C_cl + c k kᵀ, A_cl = A − B kᵀ, C_cl = C − D kᵀ.
                    for r in 0..n {
                        for j in 0..n {
                            a_cl[r * n + j] = a[r * n + j] - b[r] * k[j];
                        }
                        c_cl[r] = c[r] - d * k[r];
                    }
                    for r in 0..n {
                        for j in 0..n {
                            tmp[r * n + j] = (0..n).map(|m| p[r * n + m] * a_cl[m * n + j]).sum();
                        }
                    }
                    for r in 0..n {
                        for j in r..n {
                            let v: f64 = (0..n).map(|m| a_cl[m * n + r] * tmp[m * n + j]).sum::<f64>()
                                + c_cl[r] * c_cl[j]
                                + shift * k[r] * k[j];
                            p_next[r * n + j] = v;
                            p_next[j * n + r] = v;
                        }
                    }
                    if stop_at_fixed_point && p_next == p {
                        // P_i = P_{i+1} bit for bit: k_{i−1}, R_{i−1}, P_{i−1} are the same function of
                        // the same P, so every step ≤ i repeats k_i and R_i exactly. Stop storing.
                        break;
                    }
                    std::mem::swap(&mut p, &mut p_next);
                }
                // Stored steps are first … N−1; steps before `first` repeat step `first` exactly.
                let stored = inv_rev.len();
                let first = dim - stored;
                let mut gains = vec![0.0; stored * n];
                for (t, chunk) in gains_rev.chunks_exact(n.max(1)).enumerate() {
                    let row = stored - 1 - t;
                    gains[row * n..(row + 1) * n].copy_from_slice(chunk);
                }
                let inverse_curvature: Vec<f64> = inv_rev.into_iter().rev().collect();
                Ok(Legacy {
                    realization: realization.clone(),
                    dim,
                    w,
                    input_weight,
                    shift,
                    n,
                    a,
                    b,
                    c,
                    d,
                    first_varying: first,
                    gains,
                    inverse_curvature,
                })
            }

            /// In place: u ← u_{j+1} solving ((w + ρ) I + GᵀG) u_{j+1} = (w I + GᵀG) u_j + Gᵀ e_j.
            ///
            /// `u` and `e` must have length N (this is the unchecked kernel of the trial loop and panics
            /// otherwise; see [`Legacy::checked_update`]). Allocates one N-vector; use
            /// [`Legacy::update_with_scratch`] in a loop to avoid that.
            pub fn update(&self, u: &mut [f64], e: &[f64]) {
                let mut scratch = Vec::new();
                self.update_with_scratch(u, e, &mut scratch);
            }

            /// [`Legacy::update`] with a caller-held scratch vector (resized to N).
            pub fn update_with_scratch(&self, u: &mut [f64], e: &[f64], scratch: &mut Vec<f64>) {
                assert_eq!(u.len(), self.dim, "norm-optimal update: u has the wrong length");
                assert_eq!(e.len(), self.dim, "norm-optimal update: e has the wrong length");
                scratch.resize(self.dim, 0.0);
                let rho = self.input_weight;
                // Δ solves (c I + GᵀG) Δ = Gᵀ e − ρ u: r = e, β = −ρ u.
                self.backward_sweep(|i| e[i], |i| -rho * u[i], scratch);
                self.forward_sweep(scratch, |i, delta| u[i] += delta);
            }

            /// x solving (c I + GᵀG) x = b with c = [`Legacy::shift`] (exact, O(N n²)).
            pub fn solve_shifted_normal(&self, b: &[f64]) -> Result<Vec<f64>> {
                ensure_len("b", b, self.dim)?;
                ensure_finite("b", b)?;
                let mut f = vec![0.0; self.dim];
                self.backward_sweep(|_| 0.0, |i| b[i], &mut f);
                self.forward_sweep(&mut f, |_, _| ());
                ensure_solution_finite(&f)?;
                Ok(f)
            }

            #[inline]
            fn step_index(&self, i: usize) -> usize {
                i.saturating_sub(self.first_varying)
            }

            /// f_i = h_i / R_i with h_i = D r_i + β_i + Bᵀ p_{i+1}, p_i = Aᵀ p_{i+1} + Cᵀ r_i − k_i h_i,
            /// backwards from p_N = 0; writes f into `f`.
            fn backward_sweep(&self, r: impl Fn(usize) -> f64, beta: impl Fn(usize) -> f64, f: &mut [f64]) {
                let n = self.n;
                let mut p = vec![0.0; n];
                let mut next = vec![0.0; n];
                for i in (0..self.dim).rev() {
                    let t = self.step_index(i);
                    let k = &self.gains[t * n..(t + 1) * n];
                    let ri = r(i);
                    let h = self.d * ri + beta(i) + dot(&self.b, &p);
                    f[i] = h * self.inverse_curvature[t];
                    for j in 0..n {
                        next[j] = self.c[j] * ri - k[j] * h;
                    }
                    for (row, pr) in p.iter().enumerate() {
                        let a_row = &self.a[row * n..(row + 1) * n];
                        next.iter_mut().zip(a_row).for_each(|(x, a)| *x += a * pr);
                    }
                    next.iter_mut().for_each(|x| *x = flush_tiny(*x)); // no subnormal costates
                    std::mem::swap(&mut p, &mut next);
                }
            }

            /// Δ_i = f_i − k_iᵀ s(i), s(i+1) = A s(i) + B Δ_i from s(0) = 0; overwrites `f` with Δ and
            /// hands each Δ_i to `out`.
            fn forward_sweep(&self, f: &mut [f64], mut out: impl FnMut(usize, f64)) {
                let n = self.n;
                let mut s = vec![0.0; n];
                let mut next = vec![0.0; n];
                for (i, fi) in f[..self.dim].iter_mut().enumerate() {
                    let t = self.step_index(i);
                    let k = &self.gains[t * n..(t + 1) * n];
                    let delta = *fi - dot(k, &s);
                    *fi = delta;
                    out(i, delta);
                    for (row, nr) in next.iter_mut().enumerate() {
                        *nr = flush_tiny(dot(&self.a[row * n..(row + 1) * n], &s) + self.b[row] * delta);
                    }
                    std::mem::swap(&mut s, &mut next);
                }
            }
        }
    }

    fn norm(x: &[f64]) -> f64 {
        dot(x, x).sqrt()
    }

    fn diff_norm(x: &[f64], y: &[f64]) -> f64 {
        x.iter().zip(y).map(|(a, b)| (a - b) * (a - b)).sum::<f64>().sqrt()
    }

    fn random_vec(rng: &mut StdRng, n: usize) -> Vec<f64> {
        (0..n).map(|_| rng.random_range(-1.0..1.0)).collect()
    }

    /// A random stable plant of order `n` with the given relative degree (0, 1 or 2; 2 needs
    /// n ≥ 2), spectral radius `radius`.
    fn random_plant(rng: &mut StdRng, n: usize, relative_degree: usize, radius: f64) -> StateSpace {
        let mut a = nalgebra::DMatrix::<f64>::from_fn(n, n, |_, _| rng.random_range(-1.0..1.0));
        let rho = a.complex_eigenvalues().iter().map(|z| z.norm()).fold(0.0, f64::max);
        a *= radius / rho;
        let b = random_vec(rng, n);
        let mut c = random_vec(rng, n);
        let d = if relative_degree == 0 { rng.random_range(0.2..1.5) } else { 0.0 };
        if relative_degree == 2 {
            // C ⟂ B makes C B = 0; C A B is then generically nonzero.
            let proj = dot(&c, &b) / dot(&b, &b);
            c.iter_mut().zip(&b).for_each(|(ci, bi)| *ci -= proj * bi);
        }
        let a_rows: Vec<f64> = (0..n).flat_map(|i| (0..n).map(move |j| (i, j))).map(|(i, j)| a[(i, j)]).collect();
        let plant = StateSpace::siso(&a_rows, &b, &c, d, None).unwrap();
        assert_eq!(plant.relative_degree().unwrap(), relative_degree);
        plant
    }

    /// The two HSSV models of the notes (continuous A, B; C = [0 1]), ZOH at 1 ms.
    fn hssv(paper_consistent: bool) -> StateSpace {
        let (a, b) = if paper_consistent {
            ([0.84546, 1.00776, -195.340, -1.79393], [1.69092, 603.777])
        } else {
            ([-0.84546, 0.99224, -195.340, -1.79393], [-1.69092, 603.777])
        };
        StateSpace::siso_from_continuous(&a, &b, &[0.0, 1.0], 0.0, 1e-3).unwrap()
    }

    struct Dense {
        gtg: Mat<f64>,
    }

    impl Dense {
        fn new(r: &LiftedRealization, dim: usize) -> Self {
            let g = lower_toeplitz(&r.markov_parameters(dim).unwrap()).unwrap();
            Dense { gtg: g.transpose() * &g }
        }
        /// Solves (c I + GᵀG) x = b for each b by Cholesky of the explicit matrix.
        fn solve_many(&self, c: f64, bs: &[&[f64]]) -> Vec<Vec<f64>> {
            let n = self.gtg.nrows();
            let mut m = self.gtg.clone();
            for i in 0..n {
                m[(i, i)] += c;
            }
            let rhs = Mat::from_fn(n, bs.len(), |i, j| bs[j][i]);
            let x = m.llt(Side::Lower).unwrap().solve(&rhs);
            (0..bs.len()).map(|j| (0..n).map(|i| x[(i, j)]).collect()).collect()
        }
        fn solve(&self, c: f64, b: &[f64]) -> Vec<f64> {
            self.solve_many(c, &[b]).pop().unwrap()
        }
    }

    /// Two approximate solutions x, y of M z = b (M = c I + GᵀG ⪰ c I) differ by at most
    /// ‖M⁻¹‖ (‖M x − b‖ + ‖M y − b‖) ≤ (‖M x − b‖ + ‖M y − b‖) / c: the bound their agreement
    /// is checked against, relative to ‖y‖, with a factor 2 for the rounding of the residuals.
    fn agreement_bound(update: &NormOptimalUpdate, x: &[f64], y: &[f64], b: &[f64]) -> f64 {
        let rx = relative_residual(update, x, b) * norm(b);
        let ry = relative_residual(update, y, b) * norm(b);
        2.0 * (rx + ry) / (update.shift().unwrap() * norm(y)) + 1e-14
    }

    /// ‖(c I + GᵀG) x − b‖ / ‖b‖ by the O(N) recursions.
    fn relative_residual(update: &NormOptimalUpdate, x: &[f64], b: &[f64]) -> f64 {
        diff_norm(&update.apply_shifted_normal(x).unwrap(), b) / norm(b)
    }

    /// b = (w I + GᵀG) u + Gᵀ e + ... : the right side of the update's equation for u_{j+1}.
    fn update_rhs(update: &NormOptimalUpdate, u: &[f64], e: &[f64]) -> Vec<f64> {
        let r = update.realization();
        let n = u.len();
        let (mut gu, mut gtgu, mut gte) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
        r.apply(u, &mut gu);
        r.apply_transpose(&gu, &mut gtgu);
        r.apply_transpose(e, &mut gte);
        let w = update.weights().as_scalar().unwrap().0;
        (0..n).map(|i| w * u[i] + gtgu[i] + gte[i]).collect()
    }

    const WEIGHTS: [(f64, f64); 6] = [(1.0, 0.0), (0.1, 0.01), (0.0, 0.5), (10.0, 1.0), (1e-3, 0.0), (1e3, 0.0)];

    #[test]
    fn matches_dense_solve_on_random_plants() {
        let mut rng = StdRng::seed_from_u64(20260613);
        let mut worst_residual = 0.0f64;
        let mut worst_error_ratio = 0.0f64;
        for order in 1..=6 {
            for relative_degree in 0..=2 {
                if relative_degree == 2 && order < 2 {
                    continue;
                }
                // N = 500 once per order (dense checks are slow in an unoptimised test build).
                let largest = if relative_degree == order % 3 { (500, 0.99) } else { (300, 0.99) };
                for (dim, radius) in [(1usize, 0.8), (2, 0.5), (7, 0.9), (120, 0.95), largest] {
                    let plant = random_plant(&mut rng, order, relative_degree, radius);
                    let r = plant.lifted_realization().unwrap();
                    let dense = Dense::new(&r, dim);
                    for (w, rho) in WEIGHTS {
                        let update = NormOptimalUpdate::new(&r, dim, w, rho).unwrap();
                        let c = update.shift().unwrap();
                        // solve_shifted_normal against the dense Cholesky solve.
                        let b = random_vec(&mut rng, dim);
                        let x = update.solve_shifted_normal(&b).unwrap();
                        let u = random_vec(&mut rng, dim);
                        let e = random_vec(&mut rng, dim);
                        let rhs = update_rhs(&update, &u, &e);
                        let [x_dense, next_dense]: [Vec<f64>; 2] = dense.solve_many(c, &[&b, &rhs]).try_into().unwrap();
                        let error = diff_norm(&x, &x_dense) / norm(&x_dense);
                        let tolerance = agreement_bound(&update, &x, &x_dense, &b);
                        let residual = relative_residual(&update, &x, &b);
                        let case = format!("n={order} l={relative_degree} N={dim} w={w} rho={rho}");
                        assert!(residual <= 1e-10, "{case}: residual {residual:e}");
                        assert!(error <= tolerance, "{case}: error {error:e} > {tolerance:e}");
                        worst_residual = worst_residual.max(residual);
                        worst_error_ratio = worst_error_ratio.max(error / tolerance);
                        // The update against its defining equation, dense.
                        let mut next = u.clone();
                        update.update(&mut next, &e);
                        let error = diff_norm(&next, &next_dense) / norm(&next_dense);
                        let tolerance = agreement_bound(&update, &next, &next_dense, &rhs);
                        let residual = relative_residual(&update, &next, &rhs);
                        assert!(residual <= 1e-10, "{case}: update residual {residual:e}");
                        assert!(error <= tolerance, "{case}: update error {error:e} > {tolerance:e}");
                        worst_residual = worst_residual.max(residual);
                    }
                }
            }
        }
        eprintln!(
            "random plants: worst relative residual {worst_residual:.2e}, worst error/bound {worst_error_ratio:.2e}"
        );
    }

    #[test]
    fn update_minimises_the_norm_optimal_cost() {
        // The cost ‖e_{j+1}‖² + w‖Δ‖² + ρ‖u_{j+1}‖² is larger at any perturbation of the result.
        let mut rng = StdRng::seed_from_u64(7);
        let plant = random_plant(&mut rng, 3, 1, 0.9);
        let r = plant.lifted_realization().unwrap();
        let dim = 200;
        let (w, rho) = (0.3, 0.05);
        let update = NormOptimalUpdate::new(&r, dim, w, rho).unwrap();
        let u = random_vec(&mut rng, dim);
        let e = random_vec(&mut rng, dim);
        let cost = |next: &[f64]| {
            let delta: Vec<f64> = next.iter().zip(&u).map(|(a, b)| a - b).collect();
            let mut gd = vec![0.0; dim];
            r.apply(&delta, &mut gd);
            let e_next: Vec<f64> = e.iter().zip(&gd).map(|(a, b)| a - b).collect();
            dot(&e_next, &e_next) + w * dot(&delta, &delta) + rho * dot(next, next)
        };
        let mut next = u.clone();
        update.update(&mut next, &e);
        let best = cost(&next);
        for _ in 0..20 {
            let direction = random_vec(&mut rng, dim);
            for step in [1e-3, -1e-3, 1e-1] {
                let moved: Vec<f64> = next.iter().zip(&direction).map(|(a, d)| a + step * d).collect();
                assert!(cost(&moved) > best);
            }
        }
    }

    #[test]
    fn stopping_at_the_riccati_fixed_point_changes_no_bit() {
        let mut rng = StdRng::seed_from_u64(11);
        for (plant, dim) in [(random_plant(&mut rng, 2, 1, 0.6), 3000), (hssv(true), 20000)] {
            let r = plant.lifted_realization().unwrap();
            let weights = NormOptimalWeights::scalar(0.5, 0.01);
            let short = NormOptimalUpdate::build(&r, dim, &weights, true).unwrap();
            let full = NormOptimalUpdate::build(&r, dim, &weights, false).unwrap();
            assert!(short.stored_gains() < dim, "no fixed point reached in {dim} steps");
            assert_eq!(full.stored_gains(), dim);
            let u = random_vec(&mut rng, dim);
            let e = random_vec(&mut rng, dim);
            let (mut a, mut b) = (u.clone(), u.clone());
            short.update(&mut a, &e);
            full.update(&mut b, &e);
            assert_eq!(a, b);
        }
    }

    #[test]
    fn hssv_models_solve_accurately() {
        let mut rng = StdRng::seed_from_u64(5);
        for paper_consistent in [false, true] {
            let r = hssv(paper_consistent).lifted_realization().unwrap();
            assert_eq!(r.relative_degree(), 1);
            // Dense reference at N = 2000, residual only (O(N)) at N = 5000.
            let dense = Dense::new(&r, 2000);
            for dim in [2000usize, 5000] {
                for (w, rho) in [(1e-2, 0.0), (1.0, 0.0), (100.0, 0.0), (1.0, 1e-3), (0.0, 0.1)] {
                    let update = NormOptimalUpdate::new(&r, dim, w, rho).unwrap();
                    let case = format!("paper_consistent={paper_consistent} N={dim} w={w} rho={rho}");
                    let b = random_vec(&mut rng, dim);
                    let x = update.solve_shifted_normal(&b).unwrap();
                    let residual = relative_residual(&update, &x, &b);
                    let u = random_vec(&mut rng, dim);
                    let e = random_vec(&mut rng, dim);
                    let rhs = update_rhs(&update, &u, &e);
                    let mut next = u.clone();
                    update.update(&mut next, &e);
                    let update_residual = relative_residual(&update, &next, &rhs);
                    let mut report = format!(
                        "{case}: residual {residual:.2e}, update residual {update_residual:.2e}, stored gains {}",
                        update.stored_gains()
                    );
                    assert!(residual <= 1e-10, "{report}");
                    assert!(update_residual <= 1e-10, "{report}");
                    if dim == 2000 {
                        let x_dense = dense.solve(update.shift().unwrap(), &b);
                        let error = diff_norm(&x, &x_dense) / norm(&x_dense);
                        let dense_residual = relative_residual(&update, &x_dense, &b);
                        report += &format!(", vs dense {error:.2e} (dense residual {dense_residual:.2e})");
                        assert!(residual <= 10.0 * dense_residual.max(1e-15), "{report}");
                        assert!(error <= agreement_bound(&update, &x, &x_dense, &b), "{report}");
                    }
                    eprintln!("{report}");
                }
            }
        }
    }

    #[test]
    fn bad_arguments_are_named() {
        let r = hssv(false).lifted_realization().unwrap();
        let name = |res: Result<NormOptimalUpdate>| match res {
            Err(Error::Argument { argument, .. }) => argument,
            other => panic!("expected an argument error, got {other:?}"),
        };
        assert_eq!(name(NormOptimalUpdate::new(&r, 0, 1.0, 0.0)), "n");
        assert_eq!(name(NormOptimalUpdate::new(&r, 10, -1.0, 0.0)), "w");
        assert_eq!(name(NormOptimalUpdate::new(&r, 10, f64::NAN, 0.0)), "w");
        assert_eq!(name(NormOptimalUpdate::new(&r, 10, 1.0, -0.1)), "input_weight");
        assert_eq!(name(NormOptimalUpdate::new(&r, 10, 1.0, f64::INFINITY)), "input_weight");
        assert_eq!(name(NormOptimalUpdate::new(&r, 10, 0.0, 0.0)), "w");
        let update = NormOptimalUpdate::new(&r, 10, 1.0, 0.0).unwrap();
        assert!(matches!(update.solve_shifted_normal(&[1.0; 9]), Err(Error::Argument { .. })));
        let mut u = vec![0.0; 10];
        assert!(matches!(update.checked_update(&mut u, &[f64::NAN; 10]), Err(Error::Argument { .. })));
        assert!(matches!(update.checked_update(&mut u, &[1.0; 11]), Err(Error::Argument { .. })));
    }

    #[test]
    fn siso_scalar_weights_agree_with_the_siso_sweep() {
        // The general sweep with Q = 1, R = w against the SISO implementation it replaced
        // (module `legacy`, verbatim, which runs (N8), (N9) as printed rather than in the
        // closed-loop form (N10)): every order kernel, relative degree and weight, with the same
        // gains stored, within the bound that the residuals of both solutions give.
        let mut rng = StdRng::seed_from_u64(99);
        let mut cases: Vec<(StateSpace, usize)> = Vec::new();
        for order in 1..=6 {
            for relative_degree in 0..=2 {
                if relative_degree < 2 || order >= 2 {
                    cases.push((random_plant(&mut rng, order, relative_degree, 0.9), 400));
                }
            }
        }
        cases.push((hssv(true), 20000));
        cases.push((hssv(false), 3000));
        for (plant, dim) in &cases {
            let r = plant.lifted_realization().unwrap();
            for (w, rho) in WEIGHTS {
                let new = NormOptimalUpdate::new(&r, *dim, w, rho).unwrap();
                let old = legacy::Legacy::new(&r, *dim, w, rho).unwrap();
                assert_eq!(new.stored_gains(), old.inverse_curvature.len());
                let u = random_vec(&mut rng, *dim);
                let e = random_vec(&mut rng, *dim);
                let (mut a, mut b) = (u.clone(), u.clone());
                new.update(&mut a, &e);
                old.update(&mut b, &e);
                let case = format!("order {} N={dim} w={w} rho={rho}", plant.order());
                let rhs = update_rhs(&new, &u, &e);
                let bound = agreement_bound(&new, &a, &b, &rhs);
                assert!(diff_norm(&a, &b) <= bound * norm(&b), "{case}: update {:.2e}", diff_norm(&a, &b) / norm(&b));
                let x = new.solve_shifted_normal(&e).unwrap();
                let y = old.solve_shifted_normal(&e).unwrap();
                let bound = agreement_bound(&new, &x, &y, &e);
                assert!(diff_norm(&x, &y) <= bound * norm(&y), "{case}: solve {:.2e}", diff_norm(&x, &y) / norm(&y));
            }
        }
    }

    /// A random symmetric positive definite k×k matrix (row-major), or semidefinite of rank 1.
    fn random_spd(next: &mut impl FnMut() -> f64, k: usize, definite: bool) -> Vec<f64> {
        let a: Vec<f64> = (0..k * k).map(|_| next()).collect();
        let mut m = vec![0.0; k * k];
        for r in 0..k {
            for c in 0..k {
                m[r * k + c] = if definite {
                    (0..k).map(|t| a[r * k + t] * a[c * k + t]).sum::<f64>() + if r == c { 0.2 } else { 0.0 }
                } else {
                    a[r] * a[c]
                };
            }
        }
        m
    }

    /// The dense G (N·p × N·m) of a realisation, column by column.
    fn dense_g(r: &LiftedRealization, dim: usize) -> Mat<f64> {
        let (m, p) = (r.inputs(), r.outputs());
        let mut g = Mat::zeros(dim * p, dim * m);
        for col in 0..dim * m {
            let mut x = vec![0.0; dim * m];
            x[col] = 1.0;
            let mut y = vec![0.0; dim * p];
            r.apply(&x, &mut y);
            for (row, v) in y.iter().enumerate() {
                g[(row, col)] = *v;
            }
        }
        g
    }

    /// blockdiag of a weight's k×k blocks over N samples (+ shift on the diagonal).
    fn dense_blocks(weight: &Weight, k: usize, dim: usize, shift: f64) -> Mat<f64> {
        let blocks = Blocks::new(weight, "W", k, "channels", dim, shift).unwrap();
        let mut out = Mat::zeros(dim * k, dim * k);
        for i in 0..dim {
            let b = blocks.at(i);
            for r in 0..k {
                for c in 0..k {
                    out[(i * k + r, i * k + c)] = b[r * k + c];
                }
            }
        }
        out
    }

    fn column(x: &[f64]) -> Mat<f64> {
        Mat::from_fn(x.len(), 1, |i, _| x[i])
    }

    /// Checks the update and the shifted solve against the dense normal equation (N2):
    /// (GᵀQG + R_ρ) u_{j+1} = (GᵀQG + R) u_j + GᵀQ e_j, to 1e−10 relative.
    fn check_against_dense(
        r: &LiftedRealization,
        dim: usize,
        weights: &NormOptimalWeights,
        next: &mut impl FnMut() -> f64,
    ) -> f64 {
        let (m, p) = (r.inputs(), r.outputs());
        let update = NormOptimalUpdate::with_weights(r, dim, weights).unwrap();
        let g = dense_g(r, dim);
        let q = dense_blocks(&weights.q, p, dim, 0.0);
        let r_plain = dense_blocks(&weights.r, m, dim, 0.0);
        let r_rho = dense_blocks(&weights.r, m, dim, weights.input_weight);
        let gtqg = g.transpose() * &q * &g;
        let lhs = &gtqg + &r_rho;
        let u: Vec<f64> = (0..dim * m).map(|_| next()).collect();
        let e: Vec<f64> = (0..dim * p).map(|_| next()).collect();
        let rhs = (&gtqg + &r_plain) * column(&u) + g.transpose() * &q * column(&e);
        let llt = lhs.llt(Side::Lower).unwrap();
        let expected = llt.solve(&rhs);
        let mut got = u.clone();
        update.checked_update(&mut got, &e).unwrap();
        let expected: Vec<f64> = (0..dim * m).map(|i| expected[(i, 0)]).collect();
        let error = diff_norm(&got, &expected) / norm(&expected);
        let b: Vec<f64> = (0..dim * m).map(|_| next()).collect();
        let x_dense = llt.solve(column(&b));
        let x_dense: Vec<f64> = (0..dim * m).map(|i| x_dense[(i, 0)]).collect();
        let x = update.solve_shifted_normal(&b).unwrap();
        let solve_error = diff_norm(&x, &x_dense) / norm(&x_dense);
        // The recursions' normal matrix agrees with the dense one.
        let applied = update.apply_shifted_normal(&x_dense).unwrap();
        let residual = diff_norm(&applied, &b) / norm(&b);
        let case = format!("{:?} N={dim} {weights:?}", r.dimensions());
        assert!(error <= 1e-10, "{case}: update error {error:e}");
        assert!(solve_error <= 1e-10, "{case}: solve error {solve_error:e}");
        assert!(residual <= 1e-10, "{case}: residual {residual:e}");
        error.max(solve_error)
    }

    /// The weights tried on each MIMO/LTV plant: scalar, constant matrices (R definite, or
    /// semidefinite with ρ making R + ρI definite), per-sample scalars and per-sample matrices.
    fn weight_cases(next: &mut impl FnMut() -> f64, m: usize, p: usize, dim: usize) -> Vec<NormOptimalWeights> {
        let positive = |next: &mut dyn FnMut() -> f64| 0.05 + next().abs();
        let mut cases = vec![NormOptimalWeights::scalar(0.3, 0.0), NormOptimalWeights::scalar(0.0, 0.2)];
        cases.push(NormOptimalWeights {
            q: Weight::Matrix { size: p, values: random_spd(next, p, true) },
            r: Weight::Matrix { size: m, values: random_spd(next, m, true) },
            input_weight: 0.0,
        });
        cases.push(NormOptimalWeights {
            q: Weight::Matrix { size: p, values: random_spd(next, p, false) },
            r: Weight::Matrix { size: m, values: random_spd(next, m, false) },
            input_weight: 0.5,
        });
        cases.push(NormOptimalWeights {
            q: Weight::ScalarPerSample((0..dim).map(|_| positive(next)).collect()),
            r: Weight::ScalarPerSample((0..dim).map(|_| positive(next)).collect()),
            input_weight: 0.1,
        });
        cases.push(NormOptimalWeights {
            q: Weight::MatrixPerSample { size: p, values: (0..dim).flat_map(|_| random_spd(next, p, true)).collect() },
            r: Weight::MatrixPerSample { size: m, values: (0..dim).flat_map(|_| random_spd(next, m, true)).collect() },
            input_weight: 0.0,
        });
        cases.push(NormOptimalWeights {
            q: Weight::Scalar(2.5),
            r: Weight::MatrixPerSample { size: m, values: (0..dim).flat_map(|_| random_spd(next, m, true)).collect() },
            input_weight: 0.01,
        });
        cases
    }

    #[test]
    fn mimo_and_time_varying_updates_solve_the_dense_normal_equation() {
        let mut next = test_rng(314);
        let mut worst = 0.0f64;
        let mut seed = 0u64;
        for n in 1..=6 {
            for (m, p) in [(1, 2), (2, 1), (2, 2), (3, 2), (2, 3), (3, 3)] {
                seed += 1;
                let dim = 6 + (seed as usize % 3) * 5;
                let feedthrough = seed % 2 == 0;
                let lti = random_stable_mimo(n, m, p, seed, feedthrough).lifted_realization().unwrap();
                let ltv =
                    TimeVaryingStateSpace::random_stable(n, m, p, dim + 3, seed + 1000).lifted_realization().unwrap();
                let ltv_dim = ltv.horizon().unwrap();
                for weights in weight_cases(&mut next, m, p, dim) {
                    worst = worst.max(check_against_dense(&lti, dim, &weights, &mut next));
                }
                for weights in weight_cases(&mut next, m, p, ltv_dim) {
                    worst = worst.max(check_against_dense(&ltv, ltv_dim, &weights, &mut next));
                }
            }
        }
        eprintln!("MIMO/LTV norm-optimal vs dense: worst relative error {worst:.2e}");
    }

    #[test]
    fn mimo_fixed_point_storage_changes_no_bit() {
        let r = random_stable_mimo(3, 2, 2, 4, true).lifted_realization().unwrap();
        let mut next = test_rng(8);
        let weights = NormOptimalWeights {
            q: Weight::Matrix { size: 2, values: random_spd(&mut next, 2, true) },
            r: Weight::Matrix { size: 2, values: random_spd(&mut next, 2, true) },
            input_weight: 0.01,
        };
        let dim = 3000;
        let short = NormOptimalUpdate::build(&r, dim, &weights, true).unwrap();
        let full = NormOptimalUpdate::build(&r, dim, &weights, false).unwrap();
        assert!(short.stored_gains() < dim, "no fixed point reached in {dim} steps");
        let u: Vec<f64> = (0..dim * 2).map(|_| next()).collect();
        let e: Vec<f64> = (0..dim * 2).map(|_| next()).collect();
        let (mut a, mut b) = (u.clone(), u);
        short.update(&mut a, &e);
        full.update(&mut b, &e);
        assert_eq!(a, b);
        // Per-sample weights store every step.
        let varying = NormOptimalWeights { q: Weight::ScalarPerSample(vec![1.0; dim]), ..weights };
        assert_eq!(NormOptimalUpdate::with_weights(&r, dim, &varying).unwrap().stored_gains(), dim);
    }

    #[test]
    fn fixed_size_sweeps_are_bit_for_bit_the_dynamic_ones() {
        // Every size the fixed kernels serve (n ≤ 4, m = p ∈ {1, 2}), time-invariant and
        // time-varying, with every kind of weight: the same bits (signs of zeros included).
        let bits = |x: &[f64]| x.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
        let mut next = test_rng(2612);
        let mut seed = 700u64;
        for n in 1..=4 {
            for channels in [1, 2] {
                seed += 1;
                let lti = random_stable_mimo(n, channels, channels, seed, seed % 2 == 0).lifted_realization().unwrap();
                let ltv = TimeVaryingStateSpace::random_stable(n, channels, channels, 43, seed + 1000)
                    .lifted_realization()
                    .unwrap();
                for r in [lti, ltv] {
                    let dim = r.horizon().unwrap_or(40);
                    for weights in weight_cases(&mut next, channels, channels, dim) {
                        let update = NormOptimalUpdate::with_weights(&r, dim, &weights).unwrap();
                        let u: Vec<f64> = (0..dim * channels).map(|_| next()).collect();
                        let e: Vec<f64> = (0..dim * channels).map(|_| next()).collect();
                        let rho = weights.input_weight;
                        let (mut fixed, mut dynamic) = (vec![0.0; dim * channels], vec![0.0; dim * channels]);
                        update.backward_sweep(|k| e[k], |k| -rho * u[k], &mut fixed);
                        update.backward_dynamic(|k| e[k], |k| -rho * u[k], &mut dynamic);
                        let case = format!("n={n} m=p={channels} N={dim} {weights:?}");
                        assert_eq!(bits(&fixed), bits(&dynamic), "backward sweep, {case}");
                        let (mut a, mut b) = (u.clone(), u.clone());
                        update.forward_sweep(&mut fixed, |k, delta| a[k] += delta);
                        update.forward_dynamic(&mut dynamic, |k, delta| b[k] += delta);
                        assert_eq!(bits(&fixed), bits(&dynamic), "forward sweep, {case}");
                        assert_eq!(bits(&a), bits(&b), "update, {case}");
                        let (mut into, mut scratch) = (vec![0.0; dim * channels], Vec::new());
                        update.update_into(&u, &e, &mut into, &mut scratch);
                        assert_eq!(bits(&into), bits(&a), "update_into, {case}");
                    }
                }
            }
        }
    }

    #[test]
    fn bad_weights_are_named_with_their_shapes() {
        let r = random_stable_mimo(2, 2, 3, 1, false).lifted_realization().unwrap();
        let message = |weights: NormOptimalWeights, dim: usize| match NormOptimalUpdate::with_weights(&r, dim, &weights)
        {
            Err(Error::Argument { argument, message }) => format!("{argument}: {message}"),
            other => panic!("expected an argument error, got {other:?}"),
        };
        let ok = NormOptimalWeights::scalar(1.0, 0.0);
        let eye = |k: usize| (0..k * k).map(|t| if t % (k + 1) == 0 { 1.0 } else { 0.0 }).collect::<Vec<f64>>();
        let q2 = NormOptimalWeights { q: Weight::Matrix { size: 2, values: eye(2) }, ..ok.clone() };
        assert!(message(q2, 5).starts_with("Q: is a 2×2 matrix, expected 3×3 (the plant has 3 outputs)"));
        let r3 = NormOptimalWeights { r: Weight::Matrix { size: 3, values: eye(3) }, ..ok.clone() };
        assert!(message(r3, 5).starts_with("R: is a 3×3 matrix, expected 2×2 (the plant has 2 inputs)"));
        let short = NormOptimalWeights { r: Weight::ScalarPerSample(vec![1.0; 4]), ..ok.clone() };
        assert!(message(short, 5).starts_with("R: is 4 per-sample scalars, expected N = 5"));
        let asymmetric = NormOptimalWeights {
            q: Weight::Matrix { size: 3, values: vec![1.0, 0.5, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0] },
            ..ok.clone()
        };
        assert!(message(asymmetric, 5).starts_with("Q: must be symmetric"));
        let indefinite =
            NormOptimalWeights { r: Weight::Matrix { size: 2, values: vec![1.0, 2.0, 2.0, 1.0] }, ..ok.clone() };
        assert!(message(indefinite, 5).starts_with("R: must be positive semidefinite"));
        let singular =
            NormOptimalWeights { r: Weight::Matrix { size: 2, values: vec![1.0, 1.0, 1.0, 1.0] }, ..ok.clone() };
        assert!(message(singular, 5).starts_with("R: R + input_weight·I must be positive definite"));
        let negative = NormOptimalWeights { q: Weight::ScalarPerSample(vec![1.0, -1.0, 1.0, 1.0, 1.0]), ..ok.clone() };
        assert!(message(negative, 5).starts_with("Q: must be ≥ 0, got -1 at sample 1"));
        let ragged = NormOptimalWeights { q: Weight::MatrixPerSample { size: 3, values: vec![1.0; 10] }, ..ok.clone() };
        assert!(message(ragged, 5).starts_with("Q: has 10 values, not 3×3 blocks"));
        let ltv = TimeVaryingStateSpace::random_stable(2, 1, 1, 12, 3).lifted_realization().unwrap();
        let err = NormOptimalUpdate::with_weights(&ltv, 5, &ok).unwrap_err();
        assert!(err.to_string().starts_with("n: is 5, but the time-varying plant's lifted horizon is N = 11"), "{err}");
        // u has N·m entries, e N·p.
        let update = NormOptimalUpdate::with_weights(&r, 5, &ok).unwrap();
        let mut u = vec![0.0; 10];
        assert!(update.checked_update(&mut u, &[0.0; 15]).is_ok());
        assert!(
            matches!(update.checked_update(&mut u, &[0.0; 10]), Err(Error::Argument { argument, .. }) if argument == "e")
        );
    }
}
