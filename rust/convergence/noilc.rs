//! Lifted convergence of norm-optimal ILC ((N1)–(N2) of [`crate::norm_optimal`]) designed on
//! the model G_m and run on the plant G_p (single input and output, so Q = diag(q_i) and
//! R = diag(r_i); ρ = `input_weight`).
//!
//! # The input map
//!
//! On the plant E_j = r − d − G_p U_j, so (N2) reads H U_{j+1} = (G_mᵀ Q G_m + R − G_mᵀ Q G_p) U_j
//! + const with H = G_mᵀ Q G_m + R + ρ I, and U_{j+1} − U_∞ = M (U_j − U_∞) with
//!
//! ```text
//! M = I − H⁻¹ (ρ I + G_mᵀ Q G_p),   H = G_mᵀ Q G_m + R + ρ I;
//!     for ρ = 0:  M = I − L G_p,    L = (G_mᵀ Q G_m + R)⁻¹ G_mᵀ Q,                        (C3)
//! Mᵀ = I − (ρ I + G_pᵀ Q G_m) H⁻¹.                                                        (C4)
//! ```
//!
//! (C3) is the *input* map. For ρ = 0 the error obeys E_{j+1} = (I − G_p L) E_j, the classical
//! monotone-convergence map; I − G_p L and I − L G_p share their non-zero eigenvalues, not
//! their norms, except for the model itself with Q = q I (both are then r (q G Gᵀ + r)⁻¹ and
//! r (q GᵀG + r)⁻¹ for R = r I, of one norm). The bound below is of (C3).
//!
//! Products cost O(N): M x is the update (N2) from U_j = x with E_j = −G_p x (one plant
//! simulation and the Riccati sweeps of [`NormOptimalUpdate`]); Mᵀ y is z = H⁻¹ y (the same
//! sweeps with r = 0, β = y: [`NormOptimalUpdate::solve_shifted_normal`]), then
//! y − ρ z − G_pᵀ (Q (G_m z)) (a simulation and an adjoint recursion). Lanczos on Mᵀ M gives
//! the Ritz value, an inner (lower) bound of ‖M‖₂.
//!
//! # The certified upper side
//!
//! L is anti-causal (it holds G_mᵀ), so no causal realisation of M exists to count. With
//! ΔG = G_p − G_m, H − ρ I − G_mᵀ Q G_p = R − G_mᵀ Q ΔG, so
//!
//! ```text
//! M = H⁻¹ R − L ΔG,   L = H⁻¹ G_mᵀ Q.                                                     (C5)
//! ```
//!
//! Let c₋ = min r_i + ρ, c₊ = max r_i + ρ, q₋ = min q_i, q₊ = max q_i, σ̲ ≤ σ_min(G_m) and
//! S̄ ≥ ‖G_m‖, and B = Q^{1/2} G_m. Then H = BᵀB + R_ρ with c₋ I ⪯ R_ρ ⪯ c₊ I and
//! q₋ G_mᵀG_m ⪯ BᵀB ⪯ q₊ G_mᵀG_m, so every eigenvalue of H lies in [λ₋, λ₊] with
//! λ₋ = c₋ + q₋ σ̲², λ₊ = c₊ + q₊ S̄². First, ‖H⁻¹ R‖ ≤ ‖H⁻¹‖ ‖R‖ ≤ max r_i / λ₋. Second,
//! BᵀB ⪯ H − c₋ I gives H⁻¹ BᵀB H⁻¹ ⪯ H⁻¹ − c₋ H⁻², whose eigenvalues are g(λ) = (λ − c₋)/λ²
//! over the eigenvalues λ of H; g rises on [c₋, 2c₋] and falls after, so
//! ‖H⁻¹ Bᵀ‖² ≤ φ² = g(clamp(2c₋, λ₋, λ₊)) ≤ 1/(4c₋), and ‖L ΔG‖ ≤ ‖H⁻¹Bᵀ‖ ‖Q^{1/2}‖ ‖ΔG‖. So
//!
//! ```text
//! ‖M‖₂ ≤ max r_i / (c₋ + q₋ σ̲²) + φ √q₊ ‖G_p − G_m‖₂,     φ ≤ 1/(2√c₋).                   (C6)
//! ```
//!
//! For R = r I, Q = q I, ρ = 0 and the model itself (ΔG = 0) M = r H⁻¹ and (C6) is
//! r/(r + q σ̲²) against the exact r/(r + q σ_min²): tight when σ̲ is. σ̲ = 1/‖G_m⁻¹‖ is counted
//! on the inverse system's realisation ([`super::Block::inverse`]) for a minimum-phase model
//! with at most [`MAX_COUNTED_ORDER`] states, else σ̲ = 0 (a non-minimum-phase G_m has σ_min
//! decaying exponentially in N, and then ‖M‖ → 1 from below: nothing below 1 can be certified
//! honestly). ‖G_p − G_m‖₂ is the smaller of Young's Σ|g_p,k − g_m,k| and, when the parallel
//! realisation of G_p − G_m has at most [`MAX_COUNTED_ORDER`] states, its counted norm (widened
//! by [`super::COUNT_ROUNDING_MARGIN`]); S̄ is counted by [`s2_bounds`] (without it φ = 1/(2√c₋)).
//!
//! φ √q₊ ‖G_p − G_m‖ is an absolute gap, large for a plant of large gain. For a minimum-phase
//! model the gap can be taken relative instead: lower-triangular Toeplitz matrices are the
//! lifted causal systems, so ΔG = G_m Δ with Δ = G_m⁻¹ G_p − I (the cascade of G_p and the
//! inverse system, n_p + n_m states), and L ΔG = H⁻¹ BᵀB Δ. For a constant R = r I (so
//! R_ρ = c I) H⁻¹ BᵀB = BᵀB (BᵀB + c I)⁻¹ has norm ≤ κ = μ/(μ + c), μ = q₊ S̄² (κ = 1 without
//! S̄); for a per-sample R, κ = min(1 + c₊/λ₋, φ √q₊ S̄) (H⁻¹BᵀB = I − H⁻¹R_ρ). So also
//!
//! ```text
//! ‖M‖₂ ≤ max r_i / (c₋ + q₋ σ̲²) + κ ‖G_m⁻¹ G_p − I‖₂,                                     (C7)
//! ```
//!
//! ‖G_m⁻¹ G_p − I‖₂ counted (or Young's bound on its impulse response), and the upper side is
//! the smaller of (C6) and (C7). For ρ = 0 the first term is ≥ max r_i / (min r_i + q₋ σ̲²), at
//! least 1 without a certified σ̲ > 0: (C6) and (C7) certify monotone convergence only with a
//! definite margin in σ_min(G_m) and a small enough plant–model gap. The certificate is
//! [`Certificate::Triangle`].

use super::{l1, ritz_norm, Block, Certificate, ConvergenceBound, COUNT_ROUNDING_MARGIN};
use crate::error::Result;
use crate::lifted::{LiftedOperator, LinearOperator};
use crate::norm_optimal::{Blocks, NormOptimalUpdate, NormOptimalWeights};
use crate::plant::{Dimensions, LiftedRealization, StateSpace};
use crate::spectral::{s2_bounds_of, InertiaMethod, SpectralOptions, MAX_COUNTED_ORDER};

/// The relative tolerance of the counts behind the upper side (C6)–(C7): S̄, σ̲ and the two
/// gaps. That side is a triangle inequality whose terms are widened by
/// [`COUNT_ROUNDING_MARGIN`] (1e−7) anyway, and what is read from it is whether ‖M‖₂ < 1, so
/// brackets of relative width 1e−6 are plenty; the spectral default (1e−10) costs about twice
/// the counts for digits the verdict never reads. A looser `tol` of the caller is kept.
pub const NOILC_COUNT_RTOL: f64 = 1e-6;

/// The options of the counts of (C6)–(C7): `options` with `tol` at least [`NOILC_COUNT_RTOL`].
fn count_options(options: &SpectralOptions) -> SpectralOptions {
    SpectralOptions { tol: options.tol.max(NOILC_COUNT_RTOL), ..*options }
}

/// The map (C3) as an operator: products by (C3) and (C4), O(N) each.
pub(crate) struct NoilcInputMap {
    update: NormOptimalUpdate,
    plant: LiftedRealization,
    /// q_i, one a sample.
    q: Vec<f64>,
    rho: f64,
    dim: usize,
}

impl NoilcInputMap {
    /// (C3) for the weights designed on `model` and run on `plant`, over `dim` samples.
    pub(crate) fn new(
        weights: &NormOptimalWeights,
        model: &StateSpace,
        plant: &StateSpace,
        dim: usize,
    ) -> Result<NoilcInputMap> {
        let update = NormOptimalUpdate::with_weights(&model.lifted_realization()?, dim, weights)?;
        let q = Blocks::new(&weights.q, "Q", 1, "outputs", dim, 0.0)?;
        Ok(NoilcInputMap {
            update,
            plant: plant.lifted_realization()?,
            q: (0..dim).map(|i| q.at(i)[0]).collect(),
            rho: weights.input_weight,
            dim,
        })
    }
}

impl LinearOperator for NoilcInputMap {
    fn rows(&self) -> usize {
        self.dim
    }
    fn cols(&self) -> usize {
        self.dim
    }
    /// M x of (C3): the update (N2) from U_j = x with E_j = −G_p x.
    fn apply(&self, x: &[f64], y: &mut [f64]) {
        let mut e = vec![0.0; self.dim];
        self.plant.apply(x, &mut e);
        e.iter_mut().for_each(|v| *v = -*v);
        let mut scratch = Vec::new();
        self.update.update_into(x, &e, y, &mut scratch);
    }
    /// Mᵀ y of (C4): z = H⁻¹ y, then y − ρ z − G_pᵀ Q G_m z.
    fn apply_transpose(&self, x: &[f64], y: &mut [f64]) {
        let mut z = vec![0.0; self.dim];
        self.update.solve_shifted_normal_into(x, &mut z);
        let mut gz = vec![0.0; self.dim];
        self.update.realization().apply(&z, &mut gz);
        gz.iter_mut().zip(&self.q).for_each(|(v, q)| *v *= q);
        self.plant.apply_transpose(&gz, y);
        for ((yi, xi), zi) in y.iter_mut().zip(x).zip(&z) {
            *yi = xi - self.rho * zi - *yi;
        }
    }
}

/// The norm-optimal weights of a law, if it is one.
pub(crate) fn weights_of(kind: &crate::laws::LawKind) -> Option<NormOptimalWeights> {
    use crate::laws::LawKind;
    match kind {
        LawKind::NormOptimal { w, input_weight } => Some(NormOptimalWeights::scalar(*w, *input_weight)),
        LawKind::NormOptimalWeighted { weights } => Some(weights.clone()),
        _ => None,
    }
}

/// min and max of the diagonal of a SISO weight over `dim` samples.
fn extremes(blocks: &Blocks, dim: usize) -> (f64, f64) {
    (0..dim).map(|i| blocks.at(i)[0]).fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| (lo.min(v), hi.max(v)))
}

/// The lifted realisation of a causal block, time-invariant.
fn invariant(block: &Block) -> LiftedRealization {
    LiftedRealization::invariant(
        Dimensions { states: block.n, inputs: 1, outputs: 1 },
        0,
        block.a.clone(),
        block.b.clone(),
        block.c.clone(),
        vec![block.d],
    )
}

/// x → `first` → `second`.
fn cascade(first: &Block, second: &Block) -> Block {
    let (n1, n2) = (first.n, second.n);
    let n = n1 + n2;
    let mut a = vec![0.0; n * n];
    for i in 0..n1 {
        a[i * n..i * n + n1].copy_from_slice(&first.a[i * n1..(i + 1) * n1]);
    }
    for i in 0..n2 {
        let r = (n1 + i) * n;
        for j in 0..n1 {
            a[r + j] = second.b[i] * first.c[j];
        }
        a[r + n1..r + n].copy_from_slice(&second.a[i * n2..(i + 1) * n2]);
    }
    let b = [first.b.clone(), second.b.iter().map(|v| v * first.d).collect()].concat();
    let c = [first.c.iter().map(|v| second.d * v).collect(), second.c.clone()].concat();
    Block { n, a, b, c, d: second.d * first.d }
}

/// `p` − `m` (in parallel).
fn difference(p: &Block, m: &Block) -> Block {
    let n = p.n + m.n;
    let mut a = vec![0.0; n * n];
    for i in 0..p.n {
        a[i * n..i * n + p.n].copy_from_slice(&p.a[i * p.n..(i + 1) * p.n]);
    }
    for i in 0..m.n {
        let r = (p.n + i) * n + p.n;
        a[r..r + m.n].copy_from_slice(&m.a[i * m.n..(i + 1) * m.n]);
    }
    let b = [p.b.clone(), m.b.clone()].concat();
    let c = [p.c.clone(), m.c.iter().map(|v| -v).collect()].concat();
    Block { n, a, b, c, d: p.d - m.d }
}

/// A lifted operator given by a time-invariant realisation (for the counts).
struct Realized(LiftedRealization, usize);

impl LinearOperator for Realized {
    fn rows(&self) -> usize {
        self.1
    }
    fn cols(&self) -> usize {
        self.1
    }
    fn apply(&self, x: &[f64], y: &mut [f64]) {
        self.0.apply(x, y)
    }
    fn apply_transpose(&self, x: &[f64], y: &mut [f64]) {
        self.0.apply_transpose(x, y)
    }
}

/// ‖T‖₂ ≤ this for the lifted matrix T of a causal block over `dim` samples, with the counts
/// run: the smaller of Young's Σ|h_k| and the counted norm of its realisation (at most
/// [`MAX_COUNTED_ORDER`] states, widened by [`COUNT_ROUNDING_MARGIN`]); +∞ when the impulse
/// response overflows.
fn block_norm(block: &Block, dim: usize, options: &SpectralOptions) -> (f64, usize) {
    let h = block.impulse(dim);
    let young = l1(&h);
    if !young.is_finite() {
        return (f64::INFINITY, 0);
    }
    if young == 0.0 || block.n == 0 || block.n > MAX_COUNTED_ORDER {
        return (young, 0);
    }
    let op = Realized(invariant(block), dim);
    match s2_bounds_of(&op, &h, Some(&op.0), options) {
        Ok(b) if b.s2.upper.is_finite() => {
            (young.min(b.s2.upper.max(0.0).sqrt() * (1.0 + COUNT_ROUNDING_MARGIN)), b.inertia_counts)
        }
        // A count that cannot settle (G_p ≈ G_m puts a cluster at the top) leaves Young's bound.
        _ => (young, 0),
    }
}

/// The bracket of ‖M‖₂ (C3) by (C6) and the Ritz value, for norm-optimal `weights` designed
/// on `model` and run on `plant` over `dim` samples (both checked SISO by the caller).
pub(crate) fn noilc_convergence(
    weights: &NormOptimalWeights,
    model: &StateSpace,
    plant: &StateSpace,
    dim: usize,
    options: &SpectralOptions,
) -> Result<ConvergenceBound> {
    let map = NoilcInputMap::new(weights, model, plant, dim)?;
    let counted = count_options(options);
    let rho = weights.input_weight;
    let (q_min, q_max) = extremes(&Blocks::new(&weights.q, "Q", 1, "outputs", dim, 0.0)?, dim);
    let (r_min, r_max) = extremes(&Blocks::new(&weights.r, "R", 1, "inputs", dim, 0.0)?, dim);
    let (c_min, c_max) = (r_min + rho, r_max + rho);
    let mut counts = 0usize;
    let mut inertia = InertiaMethod::None;
    let (gp, gm) = (Block::plant(plant, "plant")?, Block::plant(model, "model")?);
    // The inverse system of a minimum-phase model (None otherwise, or when it is too large).
    let inverse = Block::inverse(model, 1.0, dim).ok().filter(|b| b.n <= MAX_COUNTED_ORDER);
    // σ̲ ≤ σ_min(G_m) = 1/‖G_m⁻¹‖, counted on the inverse's realisation; 0 when it cannot be.
    let mut sigma_low = 0.0;
    if let Some(inv) = &inverse {
        let (norm, c) = block_norm(inv, dim, &counted);
        if norm.is_finite() && norm > 0.0 {
            counts += c;
            if c > 0 {
                inertia = InertiaMethod::StateSpace;
            }
            sigma_low = 1.0 / norm;
        }
    }
    // S̄ ≥ ‖G_m‖; +∞ when it cannot be counted (then φ = 1/(2√c₋)).
    let model_operator = LiftedOperator::from_plant(model, dim)?;
    let markov = model_operator.markov_blocks().expect("a single-input single-output model has them");
    let s_high = match s2_bounds_of(&model_operator, markov, model_operator.realization(), &counted) {
        Ok(b) if b.s2.upper.is_finite() => {
            counts += b.inertia_counts;
            if inertia == InertiaMethod::None {
                inertia = b.inertia;
            }
            b.s2.upper.max(0.0).sqrt()
        }
        _ => f64::INFINITY,
    };
    let (gap, c) = block_norm(&difference(&gp, &gm), dim, &counted);
    counts += c;
    let lambda_low = c_min + q_min * sigma_low * sigma_low;
    let lambda_high = (c_max + q_max * s_high * s_high).max(lambda_low);
    let peak = (2.0 * c_min).clamp(lambda_low, lambda_high);
    let phi = ((peak - c_min) / (peak * peak)).max(0.0).sqrt().min(0.5 / c_min.sqrt());
    let first = r_max / lambda_low;
    let mut upper = first + phi * q_max.sqrt() * gap; // (C6)
    if let Some(inv) = inverse.as_ref().filter(|_| gap > 0.0) {
        let mut relative = cascade(&gp, inv);
        relative.d -= 1.0;
        let (delta, c) = block_norm(&relative, dim, &counted);
        counts += c;
        let kappa = if r_min == r_max {
            let mu = q_max * s_high * s_high;
            if mu.is_finite() {
                mu / (mu + c_min)
            } else {
                1.0
            }
        } else {
            (1.0 + c_max / lambda_low).min(phi * q_max.sqrt() * s_high)
        };
        upper = upper.min(first + kappa * delta); // (C7)
    }
    let (mut norm, applications) = ritz_norm(&map, options)?;
    if !norm.estimate.is_finite() {
        return Err(crate::error::Error::Numerical("the norm-optimal input map produced a non-finite value".into()));
    }
    norm.upper = upper.max(norm.estimate);
    Ok(ConvergenceBound {
        norm,
        certificate: Certificate::Triangle,
        order: 0,
        inertia,
        inertia_counts: counts,
        operator_applications: applications,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::norm_optimal::Weight;
    use crate::plant::random_stable_plant;
    use faer::linalg::solvers::Solve;
    use faer::Mat;
    use rand::rngs::StdRng;
    use rand::{Rng, SeedableRng};

    fn dense(op: &dyn LinearOperator, transpose: bool) -> Mat<f64> {
        let n = op.cols();
        let mut m = Mat::<f64>::zeros(n, n);
        let mut e = vec![0.0; n];
        let mut y = vec![0.0; n];
        for j in 0..n {
            e.fill(0.0);
            e[j] = 1.0;
            if transpose {
                op.apply_transpose(&e, &mut y);
            } else {
                op.apply(&e, &mut y);
            }
            for i in 0..n {
                m[(i, j)] = y[i];
            }
        }
        m
    }

    fn lower_toeplitz(g: &[f64]) -> Mat<f64> {
        let n = g.len();
        Mat::from_fn(n, n, |i, j| if i >= j { g[i - j] } else { 0.0 })
    }

    /// (C3) formed densely from the Markov parameters and the weights' diagonals.
    fn dense_c3(model: &StateSpace, plant: &StateSpace, q: &[f64], r: &[f64], rho: f64) -> Mat<f64> {
        let n = q.len();
        let gm = lower_toeplitz(&model.lifted_realization().unwrap().markov_parameters(n).unwrap());
        let gp = lower_toeplitz(&plant.lifted_realization().unwrap().markov_parameters(n).unwrap());
        let qd = Mat::from_fn(n, n, |i, j| if i == j { q[i] } else { 0.0 });
        let h = gm.transpose() * &qd * &gm + Mat::from_fn(n, n, |i, j| if i == j { r[i] + rho } else { 0.0 });
        let rhs = Mat::from_fn(n, n, |i, j| if i == j { rho } else { 0.0 }) + gm.transpose() * &qd * &gp;
        let x = h.partial_piv_lu().solve(&rhs);
        Mat::from_fn(n, n, |i, j| if i == j { 1.0 } else { 0.0 }) - x
    }

    fn max_abs_diff(a: &Mat<f64>, b: &Mat<f64>) -> f64 {
        let mut m = 0.0f64;
        for i in 0..a.nrows() {
            for j in 0..a.ncols() {
                m = m.max((a[(i, j)] - b[(i, j)]).abs());
            }
        }
        m
    }

    fn norm2(m: &Mat<f64>) -> f64 {
        m.singular_values().unwrap().iter().cloned().fold(0.0, f64::max)
    }

    #[test]
    fn products_are_the_dense_map_and_its_transpose_and_the_bracket_holds() {
        let mut rng = StdRng::seed_from_u64(31);
        let options = SpectralOptions { method: crate::spectral::SpectralMethod::MatrixFree, ..Default::default() };
        for trial in 0..30u64 {
            let n = rng.random_range(3..35usize);
            let model = random_stable_plant(rng.random_range(1..3), trial, 0.0);
            let plant = random_stable_plant(rng.random_range(1..3), trial + 500, 0.0);
            let rho = if trial % 3 == 0 { 0.1 } else { 0.0 };
            let (weights, q, r) = if trial % 2 == 0 {
                let w = 10f64.powf(rng.random_range(-2.0..1.0));
                (NormOptimalWeights::scalar(w, rho), vec![1.0; n], vec![w; n])
            } else {
                let q: Vec<f64> = (0..n).map(|_| rng.random_range(0.0..2.0)).collect();
                let r: Vec<f64> = (0..n).map(|_| rng.random_range(0.05..1.0)).collect();
                let weights = NormOptimalWeights {
                    q: Weight::ScalarPerSample(q.clone()),
                    r: Weight::ScalarPerSample(r.clone()),
                    input_weight: rho,
                };
                (weights, q, r)
            };
            let map = NoilcInputMap::new(&weights, &model, &plant, n).unwrap();
            let want = dense_c3(&model, &plant, &q, &r, rho);
            let scale = 1e-9 * (1.0 + norm2(&want));
            assert!(max_abs_diff(&dense(&map, false), &want) <= scale, "trial {trial}: M x");
            assert!(max_abs_diff(&dense(&map, true), &want.transpose().to_owned()) <= scale, "trial {trial}: Mᵀ y");
            let b = noilc_convergence(&weights, &model, &plant, n, &options).unwrap();
            let exact = norm2(&want);
            let slack = 1e-9 * (1.0 + exact);
            assert!(
                b.norm.lower <= exact + slack && exact <= b.norm.upper + slack,
                "trial {trial}: {exact} ∉ {:?}",
                b.norm
            );
        }
    }

    #[test]
    fn cascade_and_difference_are_the_convolution_and_the_difference() {
        for seed in 0..10u64 {
            let (p, m) =
                (random_stable_plant(2, seed, 0.3), random_stable_plant(1 + seed as usize % 3, seed + 50, 0.0));
            let (bp, bm) = (Block::plant(&p, "plant").unwrap(), Block::plant(&m, "model").unwrap());
            let (hp, hm) = (bp.impulse(30), bm.impulse(30));
            let conv: Vec<f64> = (0..30).map(|k| (0..=k).map(|j| hp[j] * hm[k - j]).sum()).collect();
            let got = cascade(&bp, &bm).impulse(30);
            conv.iter().zip(&got).for_each(|(a, b)| assert!((a - b).abs() <= 1e-12 * (1.0 + a.abs()), "{a} vs {b}"));
            let diff = difference(&bp, &bm).impulse(30);
            for k in 0..30 {
                assert!((diff[k] - (hp[k] - hm[k])).abs() <= 1e-12 * (1.0 + hp[k].abs() + hm[k].abs()));
            }
        }
    }

    #[test]
    fn the_model_itself_is_certified_below_one_at_the_closed_form() {
        // M = r (GᵀG + r)⁻¹: ‖M‖ = r/(σ_min² + r), certified through σ̲ = 1/‖G⁻¹‖ (C6).
        let a = [0.5, 0.2, -0.1, 0.3];
        let p = StateSpace::new(&a, &[1.0, 0.5], &[1.0, -0.4], &[0.0], 1, None).unwrap();
        let options = SpectralOptions { method: crate::spectral::SpectralMethod::MatrixFree, ..Default::default() };
        for (n, w) in [(40, 0.1), (300, 1.0)] {
            let g = lower_toeplitz(&p.lifted_realization().unwrap().markov_parameters(n).unwrap());
            let s = g.singular_values().unwrap();
            let s_min = s.iter().cloned().fold(f64::INFINITY, f64::min);
            let closed = w / (s_min * s_min + w);
            let b = noilc_convergence(&NormOptimalWeights::scalar(w, 0.0), &p, &p, n, &options).unwrap();
            assert!(b.norm.contains(closed), "N = {n}: {closed} ∉ {:?}", b.norm);
            assert!(b.monotone(), "N = {n}: {:?}", b.norm);
            assert!(b.norm.upper - closed <= 1e-5 * closed, "N = {n}: upper {} vs {closed}", b.norm.upper);
        }
    }
}
