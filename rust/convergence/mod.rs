//! Lifted convergence of the filter laws (F1): a certified bracket of
//!
//! ```text
//! ‖M‖₂,   M = Q (I − L G_p),                                                    (C1)
//! ```
//!
//! the input map of (F2) with the *plant* G_p in it and L (and Q) built from the *model*, so
//! that U_{j+1} − U_∞ = M (U_j − U_∞) on the true system. An upper side below 1 certifies
//! monotone convergence of the inputs in the 2-norm (Norrlöf & Gunnarsson, Int. J. Control
//! 75(14), 2002, Thm. 4). With Q = I and no lead, L and G_p are lower-triangular Toeplitz and
//! commute, so ‖I − L G_p‖ = ‖I − G_p L‖, the norm of the exact error map E_{j+1} = (I − G_p L) E_j.
//!
//! **How it is certified.** With L causal (a filter, P-type L = γ, or the inverse γ G_m⁻¹) and
//! advanced by k samples (L2), and signals on [0, N), the lifted products are exact compressions
//! of causal recursions: (L G_p x)(i) = (F G_p x)(i + k) for i < N − k needs only the samples
//! of G_p x before N, and the last k rows of I − L G_p are rows of I. Re-index the rows by
//! τ = i + k ∈ [0, N + k):
//!
//! ```text
//! z(τ) = x(τ − k) − (F G_p x)(τ)   for k ≤ τ < N,
//! z(τ) = x(τ − k)                  for N ≤ τ < N + k,     z(τ) = 0 for τ < k,       (C2)
//! (M x)(τ − k) = (Q z)(τ),
//! ```
//!
//! a causal time-varying single-input single-output recursion over N + k samples with
//! k + n_G + n_L + n_Q states (a delay line, the plant, L, causal Q) whose lifted matrix is M
//! up to k zero rows and k zero columns (so with the same singular values). Its S² = ‖M‖² is
//! bracketed by [`crate::spectral::s2_bounds`]: the state-space inertia counts of
//! [I M; Mᵀ γ² I] certify *both* sides ([`Certificate::Counted`]), for orders up to
//! [`MAX_COUNTED_ORDER`]. A zero-phase Q = Fᵀ F (L3) is not causal; then
//! ‖Fᵀ F (I − L G_p)‖ ≤ ‖T_F‖ ‖T_F (I − L G_p)‖, and for F Fᵀ (L3′) ‖·‖ ≤ ‖T_F‖² ‖I − L G_p‖,
//! each factor counted ([`Certificate::Product`]: the upper side is certified, the lower side
//! is the Lanczos Ritz value of the exact map, an inner bound). The fixed-step gradient law
//! L = β G_mᵀ is anti-causal: I − β G_mᵀ G_p = (I − β G_mᵀ G_m) − β G_mᵀ (G_p − G_m) gives
//! ‖M‖ ≤ ‖Q‖ (max(1, β S_m² − 1) + β S_m Σ|g_p,k − g_m,k|) ([`Certificate::Triangle`]); it is
//! never below 1, as it should not be: ‖I − β G_mᵀ G_m‖ = 1 − β σ_min(G_m)², and σ_min of a long
//! lifted horizon tends to the plant's minimum gain, zero for a strictly proper plant at ω = π
//! in the limit. Beyond [`MAX_COUNTED_ORDER`] states the same triangle inequality with the ℓ₁
//! norms of the impulse responses (Young: ‖T_h‖₂ ≤ Σ|h_k|) is the upper side.
//!
//! Every side named certified is certified up to rounding: the counted sides are widened by
//! [`COUNT_ROUNDING_MARGIN`] (a cascade whose modes cancel, plant ≈ model, puts clustered
//! singular values at the top), the Ritz lower sides carry [`RITZ_ROUNDING_FACTOR`]. A count
//! that fails to settle ([`Error::Numerical`]) leaves the triangle bound, never an error.
//!
//! Norm-optimal ILC has its own input map (C3), derived with its certified upper side (C6) in
//! [`noilc`].

mod noilc;

use crate::error::{Error, Result};
use crate::filters::{Filter, FilterMode, FilteredUpdate, InverseModel};
use crate::laws::{Law, LawKind, Learning};
use crate::lifted::{LiftedOperator, LinearOperator};
use crate::plant::{Dimensions, LiftedRealization, StateSpace};
use crate::spectral::{
    lanczos_extremes, s2_bounds, start_vector, Bracket, InertiaMethod, SpectralOptions, MAX_COUNTED_ORDER,
    RITZ_ROUNDING_FACTOR,
};

/// Which sides of a [`ConvergenceBound`] are certified, and how (module docs).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Certificate {
    /// Both sides, by the inertia counts of the exact realisation (C2).
    Counted,
    /// The upper side, as a product of counted norms (zero-phase Q); the lower side is a Ritz value.
    Product,
    /// The upper side, by the triangle inequality (gradient law, or too many states to count).
    Triangle,
}

impl Certificate {
    /// The name used by the Python API.
    pub fn name(self) -> &'static str {
        match self {
            Certificate::Counted => "counted",
            Certificate::Product => "product",
            Certificate::Triangle => "triangle",
        }
    }
}

/// ‖M‖₂ of (C1) with its bracket, and how it was obtained.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ConvergenceBound {
    /// The 2-norm ‖Q (I − L G_p)‖₂ (not squared): estimate, lower, upper.
    pub norm: Bracket,
    pub certificate: Certificate,
    /// States of the counted realisation (C2), 0 when none was counted.
    pub order: usize,
    pub inertia: InertiaMethod,
    pub inertia_counts: usize,
    pub operator_applications: usize,
}

impl ConvergenceBound {
    /// Whether monotone convergence in the 2-norm is certified (upper < 1).
    pub fn monotone(&self) -> bool {
        self.norm.upper < 1.0
    }
}

/// A causal single-input single-output block s' = A s + B x, y = C s + D x (A row-major).
#[derive(Debug, Clone)]
struct Block {
    n: usize,
    a: Vec<f64>,
    b: Vec<f64>,
    c: Vec<f64>,
    d: f64,
}

impl Block {
    fn gain(d: f64) -> Block {
        Block { n: 0, a: Vec::new(), b: Vec::new(), c: Vec::new(), d }
    }
    fn filter(f: &Filter) -> Block {
        let (a, b, c, d) = f.realization();
        Block { n: b.len(), a, b, c, d }
    }
    /// The plant in the lifted convention (A, B, C_l, D_l = g_l): row i of G is y(l + i).
    fn plant(plant: &StateSpace, argument: &str) -> Result<Block> {
        let r = plant.lifted_realization()?;
        let (a, b, c, d) = r.siso_matrices(argument, "convergence")?;
        Ok(Block { n: b.len(), a: a.to_vec(), b: b.to_vec(), c: c.to_vec(), d })
    }
    /// The model's lifted inverse γ G⁻¹ (I2): s' = (A − B C_l / g_l) s + B e / g_l,
    /// u = γ (e − C_l s) / g_l. Refuses a non-minimum-phase model, naming `model`.
    fn inverse(model: &StateSpace, gain: f64, dim: usize) -> Result<Block> {
        let realization = model.lifted_realization()?;
        InverseModel::new(&realization, dim)?;
        let g = Block::plant(model, "model")?;
        let n = g.n;
        let mut a = g.a.clone();
        for i in 0..n {
            for j in 0..n {
                a[i * n + j] -= g.b[i] * g.c[j] / g.d;
            }
        }
        Ok(Block {
            n,
            a,
            b: g.b.iter().map(|v| v / g.d).collect(),
            c: g.c.iter().map(|v| -gain * v / g.d).collect(),
            d: gain / g.d,
        })
    }
    /// h_0 … h_(count−1).
    fn impulse(&self, count: usize) -> Vec<f64> {
        let mut s = vec![0.0; self.n];
        let mut next = vec![0.0; self.n];
        (0..count)
            .map(|t| {
                let x = if t == 0 { 1.0 } else { 0.0 };
                let y = self.d * x + self.c.iter().zip(&s).map(|(c, v)| c * v).sum::<f64>();
                for (r, nr) in next.iter_mut().enumerate() {
                    *nr = (0..self.n).map(|j| self.a[r * self.n + j] * s[j]).sum::<f64>() + self.b[r] * x;
                }
                std::mem::swap(&mut s, &mut next);
                y
            })
            .collect()
    }
}

/// The realisation (C2) of Q (I − L G) with L advanced by `lead`, over `dim` inputs.
fn causal_map(l: &Block, lead: usize, g: &Block, q: Option<&Block>, dim: usize) -> LiftedRealization {
    let (k, ng, nf) = (lead, g.n, l.n);
    let nq = q.map_or(0, |q| q.n);
    let (o_g, o_f, o_q) = (k, k + ng, k + ng + nf);
    let used = k + ng + nf + nq;
    // A state-free map (a gain on a gain) still gets one idle state: the recursion needs n ≥ 1.
    let n = used.max(1);
    let horizon = dim + k;
    let (mut av, mut bv, mut cv, mut dv) = (
        Vec::with_capacity(horizon * n * n),
        Vec::with_capacity(horizon * n),
        Vec::with_capacity(horizon * n),
        Vec::with_capacity(horizon),
    );
    for tau in 0..horizon {
        let input = if tau < dim { 1.0 } else { 0.0 };
        let inside = if tau >= k && tau < dim { 1.0 } else { 0.0 };
        let tail = if tau >= dim { 1.0 } else { 0.0 };
        // w = x(τ − k) − (F G x)(τ) = Cw s + Dw x.
        let mut cw = vec![0.0; n];
        let mut dw = -l.d * g.d;
        if k > 0 {
            cw[k - 1] = 1.0;
        } else {
            dw += 1.0;
        }
        for j in 0..nf {
            cw[o_f + j] -= l.c[j];
        }
        for j in 0..ng {
            cw[o_g + j] -= l.d * g.c[j];
        }
        // z = inside·w + tail·x(τ − k).
        let mut cz: Vec<f64> = cw.iter().map(|v| inside * v).collect();
        if k > 0 {
            cz[k - 1] += tail;
        }
        let dz = inside * dw * input;
        let mut a = vec![0.0; n * n];
        let mut b = vec![0.0; n];
        if k > 0 {
            b[0] = input;
            for j in 1..k {
                a[j * n + j - 1] = 1.0;
            }
        }
        for i in 0..ng {
            for j in 0..ng {
                a[(o_g + i) * n + o_g + j] = g.a[i * ng + j];
            }
            b[o_g + i] = g.b[i] * input;
        }
        for i in 0..nf {
            for j in 0..nf {
                a[(o_f + i) * n + o_f + j] = l.a[i * nf + j];
            }
            for j in 0..ng {
                a[(o_f + i) * n + o_g + j] = l.b[i] * g.c[j];
            }
            b[o_f + i] = l.b[i] * g.d * input;
        }
        let (c, d) = match q {
            None => (cz, dz),
            Some(q) => {
                for i in 0..nq {
                    for j in 0..nq {
                        a[(o_q + i) * n + o_q + j] = q.a[i * nq + j];
                    }
                    for j in 0..n {
                        a[(o_q + i) * n + j] += q.b[i] * cz[j];
                    }
                    b[o_q + i] = q.b[i] * dz;
                }
                let mut c: Vec<f64> = cz.iter().map(|v| q.d * v).collect();
                for j in 0..nq {
                    c[o_q + j] += q.c[j];
                }
                (c, q.d * dz)
            }
        };
        av.extend(a);
        bv.extend(b);
        cv.extend(c);
        dv.push(d);
    }
    LiftedRealization::varying(Dimensions { states: n, inputs: 1, outputs: 1 }, 0, horizon, av, bv, cv, dv)
}

/// Relative allowance added to both counted sides of ‖M‖. The counts' pivots are exact for the
/// realisation as rounded, but (C2) is a cascade whose modes cancel when the plant is (near)
/// the model: with the exact inverse model M = (1 − γ) I, N equal singular values, and the
/// counts placed them 1.6e−8 (relative) above 0.7 at N = 500 (the dense SVD: 0.7 to 15 digits).
pub const COUNT_ROUNDING_MARGIN: f64 = 1e-7;

/// The norm bracket of a counted realisation (C2): the square root of its S² bracket, widened
/// by [`COUNT_ROUNDING_MARGIN`].
fn counted_norm(r: LiftedRealization, options: &SpectralOptions) -> Result<(Bracket, InertiaMethod, usize, usize)> {
    let op = LiftedOperator::from_varying_realization(r);
    let b = s2_bounds(&op, options)?;
    let s = b.s2;
    let margin = COUNT_ROUNDING_MARGIN * s.upper.max(0.0).sqrt();
    let norm = Bracket {
        estimate: s.estimate.max(0.0).sqrt(),
        lower: (s.lower.max(0.0).sqrt() - margin).max(0.0),
        upper: s.upper.sqrt() + margin,
    };
    Ok((norm, b.inertia, b.inertia_counts, b.operator_applications))
}

/// ‖T_F‖₂ of a causal filter over `dim` samples, counted.
fn filter_norm(f: &Block, dim: usize, options: &SpectralOptions) -> Result<(Bracket, usize)> {
    let zero = Block::gain(0.0);
    let (b, _, counts, _) = counted_norm(causal_map(&zero, 0, &zero, Some(f), dim), options)?;
    Ok((b, counts))
}

/// The learning operator of a supported law, and its Q.
enum Learner {
    Causal { l: Block, lead: usize },
    Gradient { step: f64 },
}

/// A law's L (as the analysis needs it), Q and Q's mode, checked against the model.
fn law_parts(law: &Law, model: &StateSpace, dim: usize) -> Result<(Learner, Option<Filter>, FilterMode)> {
    match &law.kind {
        LawKind::PType { gain } => Ok((Learner::Causal { l: Block::gain(*gain), lead: 0 }, None, FilterMode::Lead(0))),
        LawKind::Filtered { learning, q, q_mode } => {
            let learner = match learning {
                Learning::Filter { filter, lead } => {
                    if *lead >= dim {
                        return Err(Error::argument(
                            "lead",
                            format!("is {lead} samples, but the horizon has only N = {dim}; the lead must be < N"),
                        ));
                    }
                    Learner::Causal { l: Block::filter(filter), lead: *lead }
                }
                Learning::Inverse { gain } => Learner::Causal { l: Block::inverse(model, *gain, dim)?, lead: 0 },
                Learning::Gradient { step } => Learner::Gradient { step: *step },
            };
            Ok((learner, q.clone(), *q_mode))
        }
        other => Err(Error::argument(
            "law",
            format!(
                "{} is not one of the laws convergence() analyses: PTypeILC with a scalar gain, FilteredILC, \
                 InverseModelILC, GradientILC and NormOptimalILC",
                other.name()
            ),
        )),
    }
}

/// The exact map (C1) as an operator, for the Lanczos estimate.
fn exact_update(
    law: &Law,
    learner: &Learner,
    model: &StateSpace,
    q: Option<Filter>,
    q_mode: FilterMode,
    dim: usize,
) -> Result<FilteredUpdate> {
    match (&law.kind, learner) {
        (LawKind::Filtered { learning: Learning::Filter { filter, lead }, .. }, _) => {
            FilteredUpdate::filtered(filter.clone(), *lead, q, q_mode, dim)
        }
        (LawKind::Filtered { learning: Learning::Inverse { gain }, .. }, _) => {
            FilteredUpdate::inverse_model(&model.lifted_realization()?, *gain, q, q_mode, dim)
        }
        (_, Learner::Gradient { step }) => {
            FilteredUpdate::gradient(LiftedOperator::from_plant(model, dim)?, *step, q, q_mode)
        }
        (LawKind::PType { gain }, _) => FilteredUpdate::filtered(Filter::gain("gain", *gain)?, 0, None, q_mode, dim),
        _ => unreachable!("law_parts accepts only the laws above"),
    }
}

/// Lanczos steps for the Ritz value of an uncounted map (zero-phase Q, gradient law): the
/// value is an inner bound at any step, so a cap costs tightness of the lower side only.
pub const RITZ_STEPS: usize = 100;

/// The Lanczos Ritz value of ‖M‖ (an inner bound) on the exact operator.
fn ritz_norm(m: &dyn LinearOperator, options: &SpectralOptions) -> Result<(Bracket, usize)> {
    let n = m.cols();
    let mut applications = 0usize;
    let mut tmp = vec![0.0; n];
    let gram = lanczos_extremes(
        n,
        &start_vector(n, &[]),
        &mut |x, y| {
            m.apply(x, &mut tmp);
            m.apply_transpose(&tmp, y);
            applications += 2;
        },
        options.max_iterations.min(RITZ_STEPS),
        0.01 * options.tol,
        false,
        0,
    )?;
    let ritz = gram.max.max(0.0);
    let margin = RITZ_ROUNDING_FACTOR * f64::EPSILON * (n as f64).sqrt() * ritz;
    let estimate = ritz.sqrt();
    Ok((Bracket { estimate, lower: (ritz - margin).max(0.0).sqrt(), upper: f64::INFINITY }, applications))
}

fn l1(h: &[f64]) -> f64 {
    h.iter().map(|v| v.abs()).sum()
}

fn check_siso(argument: &str, p: &StateSpace) -> Result<()> {
    if p.inputs() == 1 && p.outputs() == 1 {
        Ok(())
    } else {
        Err(Error::argument(
            argument,
            format!(
                "has {} inputs and {} outputs; convergence() analyses single-input single-output plants",
                p.inputs(),
                p.outputs()
            ),
        ))
    }
}

/// The bracket of ‖Q (I − L G_p)‖₂ (C1) for `law` built from `model`, run on `plant`, over
/// N = `dim` samples; for norm-optimal ILC the bracket of ‖M‖₂ of (C3) ([`noilc`]). Errors
/// name `model`, `plant`, `law`, `lead`, `n` (or the norm-optimal weights `Q`, `R`).
pub fn lifted_convergence(
    law: &Law,
    model: &StateSpace,
    plant: &StateSpace,
    dim: usize,
    options: &SpectralOptions,
) -> Result<ConvergenceBound> {
    if dim == 0 {
        return Err(Error::argument("n", "is 0; the horizon needs at least one sample"));
    }
    check_siso("model", model)?;
    check_siso("plant", plant)?;
    if let Some(weights) = noilc::weights_of(&law.kind) {
        return noilc::noilc_convergence(&weights, model, plant, dim, options);
    }
    let (learner, q, q_mode) = law_parts(law, model, dim)?;
    let gp = Block::plant(plant, "plant")?;
    let qb = q.as_ref().map(Block::filter);
    let result = |norm, certificate, order, inertia, inertia_counts, operator_applications| ConvergenceBound {
        norm,
        certificate,
        order,
        inertia,
        inertia_counts,
        operator_applications,
    };
    if let Learner::Causal { l, lead } = &learner {
        let order = lead + gp.n + l.n + qb.as_ref().map_or(0, |q| q.n);
        if order <= MAX_COUNTED_ORDER {
            match (qb.as_ref(), q_mode) {
                (None, _) | (Some(_), FilterMode::Lead(_)) => {
                    match counted_norm(causal_map(l, *lead, &gp, qb.as_ref(), dim), options) {
                        Ok((norm, inertia, counts, apps)) => {
                            return Ok(result(norm, Certificate::Counted, order, inertia, counts, apps))
                        }
                        // A count that cannot settle (a tight cluster at the top) leaves the
                        // triangle inequality below.
                        Err(Error::Numerical(_)) => {}
                        Err(other) => return Err(other),
                    }
                }
                (Some(f), _) => {
                    let counted = || -> Result<(f64, InertiaMethod, usize)> {
                        let (tf, c1) = filter_norm(f, dim, options)?;
                        let (rest, inertia, c2, _) = if q_mode == FilterMode::ZeroPhase {
                            counted_norm(causal_map(l, *lead, &gp, Some(f), dim), options)?
                        } else {
                            let (b, i, c, a) = counted_norm(causal_map(l, *lead, &gp, None, dim), options)?;
                            (Bracket { upper: b.upper * tf.upper, ..b }, i, c, a)
                        };
                        Ok((tf.upper * rest.upper, inertia, c1 + c2))
                    };
                    match counted() {
                        Ok((upper, inertia, counts)) => {
                            let update = exact_update(law, &learner, model, q.clone(), q_mode, dim)?;
                            let g = LiftedOperator::from_plant(plant, dim)?;
                            let (mut norm, apps) = ritz_norm(&update.input_map(&g)?, options)?;
                            norm.upper = upper.max(norm.estimate);
                            return Ok(result(norm, Certificate::Product, order, inertia, counts, apps));
                        }
                        Err(Error::Numerical(_)) => {}
                        Err(other) => return Err(other),
                    }
                }
            }
        }
    }
    // The triangle inequality (module docs).
    let q_norm = match (&qb, q_mode) {
        (None, _) => 1.0,
        (Some(f), FilterMode::Lead(_)) => l1(&f.impulse(dim)),
        (Some(f), _) => l1(&f.impulse(dim)).powi(2),
    };
    let g_markov = plant.lifted_realization()?.markov_parameters(dim)?;
    let upper = match &learner {
        Learner::Causal { l, .. } => q_norm * (1.0 + l1(&l.impulse(dim)) * l1(&g_markov)),
        Learner::Gradient { step } => {
            let m_markov = model.lifted_realization()?.markov_parameters(dim)?;
            let s_m = s2_bounds(&LiftedOperator::from_plant(model, dim)?, options)?.s2.upper.sqrt();
            let diff: f64 = g_markov.iter().zip(&m_markov).map(|(a, b)| (a - b).abs()).sum();
            q_norm * ((step * s_m * s_m - 1.0).max(1.0) + step * s_m * diff)
        }
    };
    let update = exact_update(law, &learner, model, q, q_mode, dim)?;
    let g = LiftedOperator::from_plant(plant, dim)?;
    let (mut norm, apps) = ritz_norm(&update.input_map(&g)?, options)?;
    norm.upper = upper.max(norm.estimate);
    Ok(result(norm, Certificate::Triangle, 0, InertiaMethod::None, 0, apps))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::filters::filter::tests::random_filter;
    use crate::laws::Law;
    use crate::plant::random_stable_plant;
    use faer::Mat;
    use rand::rngs::StdRng;
    use rand::{Rng, SeedableRng};

    fn dense_norm(m: &Mat<f64>) -> f64 {
        m.singular_values().unwrap().iter().cloned().fold(0.0, f64::max)
    }

    fn dense_map(update: &FilteredUpdate, g: &LiftedOperator) -> Mat<f64> {
        let map = update.input_map(g).unwrap();
        let n = g.cols();
        let mut m = Mat::<f64>::zeros(n, n);
        let mut e = vec![0.0; n];
        let mut y = vec![0.0; n];
        for j in 0..n {
            e.iter_mut().for_each(|v| *v = 0.0);
            e[j] = 1.0;
            map.apply(&e, &mut y);
            for i in 0..n {
                m[(i, j)] = y[i];
            }
        }
        m
    }

    #[test]
    fn filter_realization_is_its_impulse_response() {
        let mut rng = StdRng::seed_from_u64(6);
        for _ in 0..30 {
            let (num, den) = random_filter(&mut rng);
            let f = Filter::transfer_function("L", &num, &den).unwrap();
            let h = f.impulse_response(25).unwrap();
            let got = Block::filter(&f).impulse(25);
            h.iter().zip(&got).for_each(|(a, b)| assert!((a - b).abs() <= 1e-12 * (1.0 + a.abs()), "{a} vs {b}"));
        }
    }

    #[test]
    fn brackets_contain_the_dense_norm() {
        let mut rng = StdRng::seed_from_u64(15);
        let mut counted = 0;
        for trial in 0..40 {
            let n = rng.random_range(3..40usize);
            let model = random_stable_plant(rng.random_range(1..3), trial, 0.0);
            let plant = random_stable_plant(rng.random_range(1..3), trial + 1000, 0.0);
            let (ln, ld) = random_filter(&mut rng);
            let (qn, qd) = random_filter(&mut rng);
            let lead = rng.random_range(0..n.min(3));
            let q_mode =
                [FilterMode::Lead(0), FilterMode::ZeroPhase, FilterMode::ZeroPhaseReversed][trial as usize % 3];
            let q = (trial % 4 != 0).then(|| Filter::transfer_function("Q", &qn, &qd).unwrap());
            let learning = match trial % 5 {
                3 => Learning::Gradient { step: 0.5 },
                _ => Learning::Filter { filter: Filter::transfer_function("L", &ln, &ld).unwrap(), lead },
            };
            let law = Law::new(LawKind::Filtered { learning, q, q_mode }, None).unwrap();
            let options = SpectralOptions { method: crate::spectral::SpectralMethod::MatrixFree, ..Default::default() };
            let b = lifted_convergence(&law, &model, &plant, n, &options).unwrap();
            let (learner, q, q_mode) = law_parts(&law, &model, n).unwrap();
            let update = exact_update(&law, &learner, &model, q, q_mode, n).unwrap();
            let want = dense_norm(&dense_map(&update, &LiftedOperator::from_plant(&plant, n).unwrap()));
            let slack = 1e-9 * (1.0 + want);
            assert!(
                b.norm.lower <= want + slack && want <= b.norm.upper + slack,
                "trial {trial}: {want} not in {:?} ({:?})",
                b.norm,
                b.certificate
            );
            if b.certificate == Certificate::Counted {
                counted += 1;
                assert!(b.norm.width() <= 1e-6 * (1.0 + want), "trial {trial}: counted bracket {:?}", b.norm);
            }
        }
        assert!(counted >= 10, "only {counted} counted cases");
    }

    #[test]
    fn the_exact_inverse_model_is_one_minus_gain() {
        // M = (1 − γ) I up to rounding: N equal singular values, where the counts either
        // settle within the margin or fail and leave the triangle bound.
        let a = [0.17764935, 0.74802323, -0.88451535, 0.83513937];
        let p = StateSpace::new(&a, &[-0.04731721, -0.79997858], &[-0.80295672, -1.08281652], &[0.0], 1, None).unwrap();
        let law = Law::new(
            LawKind::Filtered { learning: Learning::Inverse { gain: 0.3 }, q: None, q_mode: FilterMode::Lead(0) },
            None,
        )
        .unwrap();
        let options = SpectralOptions { method: crate::spectral::SpectralMethod::MatrixFree, ..Default::default() };
        for n in [50, 500] {
            let b = lifted_convergence(&law, &p, &p, n, &options).unwrap();
            assert!(b.norm.contains(0.7), "N = {n}: {:?} ({:?})", b.norm, b.certificate);
            assert!(b.monotone() || b.certificate == Certificate::Triangle);
        }
    }
}
