//! Error and change weights of the gradient-type laws (`GradientILC`, `GradientPOILC`,
//! `ModelFreeILC`): the steepest-descent direction in weighted norms.
//!
//! A time-varying error weight Q_t ≥ 0 and change weight R_t > 0, one number per sample t
//! (the same on every channel of the sample), define the norms of the lifted outputs and inputs
//!
//! ```text
//! ‖E‖²_Q = Σ_t Q_t |e(t)|²,     ‖Δ‖²_R = Σ_t R_t |δ(t)|²,                                 (W1)
//! ```
//!
//! Q_t = 0 marks a sample whose error does not count (a run-in window). The adjoint of G from
//! the inputs with ⟨·,·⟩_R to the outputs with ⟨·,·⟩_Q, ⟨G Δ, E⟩_Q = ⟨Δ, G* E⟩_R, is (Owens,
//! "Iterative Learning Control", Springer 2016, ch. 7; Q and R the diagonal lifted weights)
//!
//! ```text
//! G* = R⁻¹ Gᵀ Q,                                                                           (W2)
//! ```
//!
//! and g = G* E_j is the steepest-descent direction of ½‖E_j − G Δ‖²_Q at Δ = 0 in the
//! R-norm. With it the three laws are:
//!
//! ```text
//! fixed step (GradientILC):      U_{j+1} = Q_f (U_j + β G* E_j)                             (W3)
//! parameter-optimal (POILC):     U_{j+1} = U_j + β g,  g = G* E_j,
//!                                β = ‖g‖²_R / (w + ‖G g‖²_Q)                                 (W4)
//! model-free:                    g = R⁻¹ · rev(G · rev(Q E_j))   (measured, eq. G2)          (W5)
//!                                (M2): α = ‖g‖²_R / ‖G g‖²_Q
//!                                (M3): γ_j = ‖g_j‖²_R / ‖g_{j−1}‖²_R,  p_j = g_j + γ_j p_{j−1},
//!                                      α = ⟨g_j, p_j⟩_R / ‖G p_j‖²_Q                        (W6)
//! ```
//!
//! Q_f in (W3) is the law's Q *filter*, not the error weight. **Derivation of (W4).** With
//! E_{j+1} = E_j − β G g (the model's prediction), J(β) = ‖E_{j+1}‖²_Q + w β² has
//! dJ/dβ = −2 ⟨G g, E_j⟩_Q + 2 β (w + ‖G g‖²_Q), and ⟨G g, E_j⟩_Q = ⟨g, G* E_j⟩_R = ‖g‖²_R by
//! (W2), so the minimiser (J is convex when w + ‖G g‖²_Q > 0; β = 0 when it is 0) is (W4), with
//! J(β) = ‖E_j‖²_Q − β ‖g‖²_R ≤ ‖E_j‖²_Q: monotone in the Q-norm for the plant it models. The
//! penalty is w β², not w ‖β g‖²_R, so that Q = R = I is the unweighted law of
//! [`crate::laws`] (β = ‖GᵀE‖² / (w + ‖GGᵀE‖²)) and w keeps its meaning. (W5) is (W2) measured
//! by (G2) of [`super::gradient`], the time reversal of the plant's response to the reversed,
//! weighted error; (W6) is the conjugate-gradient method on GᵀQG U = GᵀQ (r − d) in the
//! R-inner product (CGLS preconditioned by R⁻¹), (M2)/(M3) of [`super::model_free`] when Q = R = I.
//!
//! Without weights every quantity is computed exactly as the unweighted law computes it (the
//! same operations in the same order: bit-identical results).

use crate::constrained::Limit;
use crate::error::{try_zeros, Error, Result};
use crate::lifted::LinearOperator;
use crate::plant::dot;

/// The error weight Q_t (`error_weight`) and change weight R_t (`change_weight`) of a
/// gradient-type law, one number or one per sample; `None` is the identity.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct SampleWeights {
    /// Q_t ≥ 0 (zeros allowed: samples whose error does not count).
    pub error: Option<Limit>,
    /// R_t > 0.
    pub change: Option<Limit>,
}

/// The Python argument names of the two weights.
pub const ERROR_WEIGHT: &str = "error_weight";
/// See [`ERROR_WEIGHT`].
pub const CHANGE_WEIGHT: &str = "change_weight";

fn values(limit: &Limit) -> &[f64] {
    match limit {
        Limit::Constant(v) => std::slice::from_ref(v),
        Limit::PerSample(values) | Limit::Table { values, .. } => values,
    }
}

impl SampleWeights {
    /// True when neither weight is given (Q = R = I).
    pub fn is_identity(&self) -> bool {
        self.error.is_none() && self.change.is_none()
    }

    /// Checks the values, before any horizon is known: Q_t finite and ≥ 0, R_t finite and > 0,
    /// per-sample arrays non-empty (errors name `error_weight` or `change_weight`).
    pub fn check(&self) -> Result<()> {
        for (name, weight, strict) in [(ERROR_WEIGHT, &self.error, false), (CHANGE_WEIGHT, &self.change, true)] {
            let Some(weight) = weight else { continue };
            let v = values(weight);
            if v.is_empty() {
                return Err(Error::argument(name, "is empty; give a number or one value per sample"));
            }
            let bad = |x: f64| !x.is_finite() || x < 0.0 || (strict && x == 0.0);
            if let Some(t) = v.iter().position(|&x| bad(x)) {
                let rule =
                    if strict { "finite and > 0 (R⁻¹ enters G* = R⁻¹ Gᵀ Q)" } else { "finite and ≥ 0" };
                return Err(Error::argument(name, format!("entry {t} is {}; each weight must be {rule}", v[t])));
            }
        }
        Ok(())
    }

    /// The weights over `samples` samples of `outputs` output and `inputs` input channels
    /// (lengths named on a mismatch).
    pub fn expand(&self, samples: usize, outputs: usize, inputs: usize) -> Result<WeightedNorms> {
        self.check()?;
        let expand = |name: &str, weight: &Option<Limit>| -> Result<Option<Vec<f64>>> {
            match weight {
                None => Ok(None),
                Some(Limit::Constant(v)) => {
                    let mut out = try_zeros(name, samples)?;
                    out.fill(*v);
                    Ok(Some(out))
                }
                Some(Limit::PerSample(v)) if v.len() == samples => Ok(Some(v.clone())),
                Some(Limit::PerSample(v)) => Err(Error::argument(
                    name,
                    format!(
                        "has {} entries, but the horizon has N = {samples} samples (give one per sample or a number)",
                        v.len()
                    ),
                )),
                Some(Limit::Table { .. }) => {
                    Err(Error::argument(name, "must be a number or one value per sample (a 1-D array), not a table"))
                }
            }
        };
        Ok(WeightedNorms {
            error: expand(ERROR_WEIGHT, &self.error)?,
            change: expand(CHANGE_WEIGHT, &self.change)?,
            outputs,
            inputs,
        })
    }
}

/// [`SampleWeights`] expanded for one horizon: the norms (W1), the adjoint (W2).
#[derive(Debug, Clone, PartialEq)]
pub struct WeightedNorms {
    error: Option<Vec<f64>>,
    change: Option<Vec<f64>>,
    outputs: usize,
    inputs: usize,
}

impl WeightedNorms {
    /// Q = R = I for signals of `outputs` and `inputs` channels.
    pub fn identity(outputs: usize, inputs: usize) -> Self {
        WeightedNorms { error: None, change: None, outputs, inputs }
    }

    /// True when an error weight is given (Q ≠ I).
    pub fn has_error_weight(&self) -> bool {
        self.error.is_some()
    }

    /// Q E into `out` (flat, time-major, `outputs` channels a sample); `E` itself is returned
    /// when Q = I (nothing is written).
    pub fn weigh_error<'a>(&self, e: &'a [f64], out: &'a mut [f64]) -> &'a [f64] {
        match &self.error {
            None => e,
            Some(q) => {
                for ((o, ei), qt) in out.chunks_exact_mut(self.outputs).zip(e.chunks_exact(self.outputs)).zip(q) {
                    o.iter_mut().zip(ei).for_each(|(o, v)| *o = qt * v);
                }
                out
            }
        }
    }

    /// x ← R⁻¹ x (nothing when R = I).
    pub fn unweigh_change(&self, x: &mut [f64]) {
        if let Some(r) = &self.change {
            for (xt, rt) in x.chunks_exact_mut(self.inputs).zip(r) {
                xt.iter_mut().for_each(|v| *v /= rt);
            }
        }
    }

    /// ‖e‖²_Q of (W1) (‖e‖² when Q = I).
    pub fn error_norm2(&self, e: &[f64]) -> f64 {
        weighted_dot(&self.error, self.outputs, e, e)
    }

    /// ⟨a, b⟩_R of (W1) (aᵀ b when R = I).
    pub fn change_dot(&self, a: &[f64], b: &[f64]) -> f64 {
        weighted_dot(&self.change, self.inputs, a, b)
    }

    /// `out` = G* E = R⁻¹ Gᵀ Q E (W2), with `scratch` (N·p entries, unused when Q = I) for Q E.
    pub fn adjoint(&self, model: &dyn LinearOperator, e: &[f64], scratch: &mut [f64], out: &mut [f64]) {
        let qe = self.weigh_error(e, scratch);
        model.apply_transpose(qe, out);
        self.unweigh_change(out);
    }
}

/// Σ_t w_t Σ_c a(t, c) b(t, c) (`channels` entries a sample), or aᵀ b without weights.
fn weighted_dot(weights: &Option<Vec<f64>>, channels: usize, a: &[f64], b: &[f64]) -> f64 {
    match weights {
        None => dot(a, b),
        Some(w) => {
            a.chunks_exact(channels).zip(b.chunks_exact(channels)).zip(w).map(|((at, bt), wt)| wt * dot(at, bt)).sum()
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::filters::filter::tests::assert_close;
    use crate::lifted::LiftedOperator;
    use crate::plant::random_stable_plant;

    fn per_sample(v: Vec<f64>) -> Option<Limit> {
        Some(Limit::PerSample(v))
    }

    /// ⟨G Δ, E⟩_Q = ⟨Δ, G* E⟩_R: (W2) is the adjoint in the weighted inner products.
    #[test]
    fn adjoint_is_the_weighted_transpose() {
        let n = 30;
        let plant = random_stable_plant(3, 5, 0.2);
        let g = LiftedOperator::from_plant(&plant, n).unwrap();
        let q: Vec<f64> = (0..n).map(|t| if t < 7 { 0.0 } else { 1.0 + (t as f64 * 0.3).sin() }).collect();
        let r: Vec<f64> = (0..n).map(|t| 0.5 + (t as f64 * 0.2).cos().abs()).collect();
        let weights = SampleWeights { error: per_sample(q), change: per_sample(r) }.expand(n, 1, 1).unwrap();
        let e: Vec<f64> = (0..n).map(|t| (t as f64 * 0.7).cos()).collect();
        let delta: Vec<f64> = (0..n).map(|t| (t as f64 * 0.4).sin()).collect();
        let (mut gd, mut star, mut scratch) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
        g.apply(&delta, &mut gd);
        weights.adjoint(&g, &e, &mut scratch, &mut star);
        let left = weighted_dot(&weights.error, 1, &gd, &e);
        let right = weights.change_dot(&delta, &star);
        assert_close(&[left], &[right], 1e-12, "⟨GΔ, E⟩_Q = ⟨Δ, G*E⟩_R");
        // The error of the first 7 samples (Q = 0) does not move G* E.
        let mut bumped = e.clone();
        bumped[..7].iter_mut().for_each(|v| *v += 5.0);
        let mut star2 = vec![0.0; n];
        weights.adjoint(&g, &bumped, &mut scratch, &mut star2);
        assert_eq!(star, star2);
    }

    #[test]
    fn identity_is_the_plain_transpose_bit_for_bit() {
        let n = 25;
        let g = LiftedOperator::from_plant(&random_stable_plant(2, 9, 0.0), n).unwrap();
        let e: Vec<f64> = (0..n).map(|t| (t as f64 * 1.3).sin()).collect();
        let weights = SampleWeights::default().expand(n, 1, 1).unwrap();
        let (mut want, mut got) = (vec![0.0; n], vec![0.0; n]);
        g.apply_transpose(&e, &mut want);
        weights.adjoint(&g, &e, &mut [], &mut got);
        assert_eq!(want, got);
        assert_eq!(weights.error_norm2(&e).to_bits(), dot(&e, &e).to_bits());
    }

    #[test]
    fn bad_weights_are_named() {
        let cases = [
            (SampleWeights { error: Some(Limit::Constant(-1.0)), change: None }, ERROR_WEIGHT),
            (SampleWeights { error: per_sample(vec![1.0, f64::NAN]), change: None }, ERROR_WEIGHT),
            (SampleWeights { error: None, change: Some(Limit::Constant(0.0)) }, CHANGE_WEIGHT),
            (SampleWeights { error: None, change: per_sample(vec![]) }, CHANGE_WEIGHT),
        ];
        for (weights, name) in cases {
            let err = weights.check().unwrap_err().to_string();
            assert!(err.starts_with(&format!("{name}:")), "{err}");
        }
        let short = SampleWeights { error: per_sample(vec![1.0; 3]), change: None };
        let err = short.expand(4, 1, 1).unwrap_err().to_string();
        assert!(err.starts_with("error_weight: has 3 entries"), "{err}");
        // Zeros are allowed in the error weight.
        assert!(SampleWeights { error: per_sample(vec![0.0; 3]), change: None }.expand(3, 1, 1).is_ok());
    }
}
