//! The learning laws: how the next lifted input U_{j+1} is made from U_j and the measured error
//! E_j = r − Y_j (eqs. 8–10, 19–23, 26–30, 48 of the paper, plus the gradient, norm-optimal,
//! constrained and fixed-gain baselines). Each law is a variant of [`LawKind`]; [`LawRunner`]
//! holds the state a law carries between trials (F_j of the adaptive law; the norm-optimal gains;
//! the constrained law's QP, whose solver structure is built at the first trial and reused) and
//! its scratch buffers, so a step allocates nothing (the constrained law's interior-point solve
//! aside). The constrained law (C1 of [`crate::constrained`]) also reads the measured Y_j, which
//! its output limits bound as Y_j + G Δ.
//!
//! # The adaptive law (eqs. 26–30) as printed, and what it implies
//!
//! After trial j, with F_j known:
//!
//! ```text
//! Φ_j = ‖E_j‖² F_j                                  (eq. 30)
//! Ψ_j = ‖E_j‖² S²  ("norm", eq. 30)  or  E_jᵀGᵀG E_j  ("model", eq. 48)
//! β_{j+1} = −Φ_j / (2 (w + Ψ_j))                    (eq. 29)   ← uses F_j
//! ρ²_{j+1} = 1 + S² β²_{j+1} + F_j β_{j+1}          (eq. 27)   ← uses F_j
//! J_{j+1} = ρ²_{j+1} ‖E_j‖² + w β²_{j+1}            (eq. 26, evaluated at β_{j+1})
//! F_{j+1} = sign(−Φ_j) λ_max{−(G+Gᵀ) sign(−Φ_j)}     (eq. 28)
//! U_{j+1} = U_j + β_{j+1} E_j                       (eq. 8)
//! ```
//!
//! F_0 is not given by the paper: it is the argument [`InitialF`] (default −λ_max(G+Gᵀ), so that
//! β_1 > 0 like Owens–Feng's β when E_0ᵀ G E_0 > 0). The sign in eq. 28 is [`FSign`]
//! (default [`FSign::Printed`], sign(−Φ_j); [`FSign::Flipped`] uses sign(+Φ_j)).
//!
//! **Which F makes eq. 35 a valid bound.** With λ_max ≥ λ_min the extreme eigenvalues of G + Gᵀ,
//! Weyl's inequality gives
//! λ_max(I + β²GᵀG − β(G+Gᵀ)) ≤ 1 + β² S² + λ_max(−β(G+Gᵀ)), and
//! λ_max(−β(G+Gᵀ)) = β·(−λ_min) for β > 0 and β·(−λ_max) for β < 0. So the ρ² of eq. 27 bounds
//! ‖I − βG‖² for β > 0 iff (in the Weyl sense) F ≥ −λ_min, and for β < 0 iff F ≤ −λ_max.
//!
//! **What eq. 28 gives.** With s = sign(−Φ_j): s = +1 gives F_{j+1} = −λ_min, s = −1 gives
//! F_{j+1} = −λ_max. Because β_{j+1} = −‖E_j‖² F_j / (2(w+Ψ_j)), sign(β_{j+1}) = sign(−F_j) = s:
//! eq. 28 picks the F that would have been right for β_{j+1}, but it is used one trial later, in
//! β_{j+2} and ρ_{j+2}.
//!
//! * G + Gᵀ > 0: F_1 = −λ_min < 0, every β > 0 and F = −λ_min from j = 1 on: the bound is valid
//!   from trial 1 (trial 0 uses F_0).
//! * G + Gᵀ < 0: F_1 = −λ_max > 0, every β < 0, valid from trial 1.
//! * G + Gᵀ indefinite (λ_min < 0 < λ_max): F = −λ_min > 0 forces β < 0, whose valid F is
//!   −λ_max < 0, which forces β > 0: with the printed sign F alternates between −λ_min and −λ_max
//!   and β alternates in sign, and every ρ² is computed with the F of the *other* sign — the bound
//!   is not guaranteed in any trial. With the flipped sign F stays at −λ_max (β > 0) or at
//!   −λ_min (β < 0), again the invalid one. No sign-consistent choice exists: the valid F for a
//!   gain of one sign always makes eq. 29 choose the other sign. (Indeed for indefinite G + Gᵀ,
//!   ‖I − βG‖ ≥ 1 for every β, while eqs. 27 + 29 always give ρ² < 1.)
//!
//! The law is implemented as printed; the trial loop's certificate reports per trial whether the
//! Lemma (eq. 31) and Theorem 1 (eq. 37) held.

use crate::constrained::{ConstrainedSpec, ConstrainedUpdate, Outcome};
use crate::error::{all_finite, ensure_finite, Error, Result};
use crate::filters::weights::{CHANGE_WEIGHT, ERROR_WEIGHT};
use crate::filters::{
    q_operator, Filter, FilterMode, FilterOperator, FilteredUpdate, ModelFreeMethod, ModelFreeState, SampleWeights,
    WeightedNorms,
};
use crate::lifted::{LiftedOperator, LinearOperator, Products};
use crate::norm_optimal::{ChunkedSweeps, NormOptimalUpdate, NormOptimalWeights, PulledInput};
use crate::plant::{dot, Dimensions};
use std::sync::Arc;

/// The plant constants a law may need: S² = λ_max(GᵀG) and the extreme eigenvalues of G + Gᵀ.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlantConstants {
    /// S² = λ_max(GᵀG) (eq. 28).
    pub s2: f64,
    /// λ_max(G + Gᵀ).
    pub lambda_max: f64,
    /// λ_min(G + Gᵀ).
    pub lambda_min: f64,
}

impl PlantConstants {
    /// Checks: all finite, S² > 0, λ_min ≤ λ_max.
    pub fn new(s2: f64, lambda_max: f64, lambda_min: f64) -> Result<Self> {
        ensure_finite("bounds", &[s2, lambda_max, lambda_min])?;
        if s2 <= 0.0 {
            return Err(Error::argument("bounds", format!("S² = λ_max(GᵀG) must be > 0, got {s2}")));
        }
        if lambda_min > lambda_max {
            return Err(Error::argument(
                "bounds",
                format!("λ_min(G+Gᵀ) = {lambda_min} exceeds λ_max(G+Gᵀ) = {lambda_max}"),
            ));
        }
        Ok(PlantConstants { s2, lambda_max, lambda_min })
    }
}

/// Eq. 28 for a given sign s = ±1: s · λ_max{−(G+Gᵀ) s}, i.e. −λ_min for s = +1 and −λ_max for
/// s = −1. The one place eq. 28 is evaluated.
fn eq28(lambda_max: f64, lambda_min: f64, s: f64) -> f64 {
    if s > 0.0 {
        -lambda_min // +1 · λ_max(−(G+Gᵀ)) = −λ_min(G+Gᵀ)
    } else {
        -lambda_max // −1 · λ_max(+(G+Gᵀ))
    }
}

/// F_{j+1} of eq. 28 from Φ_j: sign(−Φ_j) λ_max{−(G+Gᵀ) sign(−Φ_j)}. Errors when Φ_j = 0 (sign
/// undefined) or when the result is 0 (the paper's F_j ≠ 0 condition).
pub fn adaptive_f(lambda_max: f64, lambda_min: f64, phi: f64) -> Result<f64> {
    ensure_finite("bounds", &[lambda_max, lambda_min])?;
    ensure_finite("phi", &[phi])?;
    if lambda_min > lambda_max {
        return Err(Error::argument("bounds", "λ_min(G+Gᵀ) exceeds λ_max(G+Gᵀ)"));
    }
    if phi == 0.0 {
        return Err(Error::argument("phi", "Φ_j = 0: sign(−Φ_j) in eq. 28 is undefined"));
    }
    let f = eq28(lambda_max, lambda_min, -phi.signum());
    if f == 0.0 {
        return Err(Error::Numerical(format!(
            "eq. 28 gives F = 0 (λ_{} (G+Gᵀ) = 0): the paper's condition F_j ≠ 0 fails",
            if phi < 0.0 { "min" } else { "max" }
        )));
    }
    Ok(f)
}

/// Ψ_j of the adaptive law.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Psi {
    /// Ψ_j = ‖E_j‖² S² (eq. 30).
    Norm,
    /// Ψ_j = E_jᵀ GᵀG E_j (eq. 48; one product G E_j per trial).
    Model,
}

/// F_0 of the adaptive law (left open by the paper).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum InitialF {
    /// F_0 = −λ_max(G+Gᵀ) (the default).
    MinusLambdaMax,
    /// F_0 = −λ_min(G+Gᵀ).
    MinusLambdaMin,
    /// A given non-zero value.
    Value(f64),
}

/// The sign used in eq. 28.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FSign {
    /// sign(−Φ_j), as printed (default).
    Printed,
    /// sign(+Φ_j).
    Flipped,
}

/// The learning operator L of a filter law U_{j+1} = Q (U_j + L E_j) (eq. F1 of
/// [`crate::filters`]).
#[derive(Debug, Clone, PartialEq)]
pub enum Learning {
    /// L a discrete LTI filter advanced by `lead` samples (eqs. L1–L2): `FilteredILC`.
    Filter { filter: Filter, lead: usize },
    /// L = γ G⁻¹, the model's lifted inverse by recursion (eq. I1): `InverseModelILC`.
    Inverse { gain: f64 },
    /// L = β Gᵀ with a fixed step β (eq. G1): `GradientILC`; β G* with [`Law::weights`] (W3).
    Gradient { step: f64 },
}

/// The learning laws.
#[derive(Debug, Clone, PartialEq)]
pub enum LawKind {
    /// Arimoto P-type: U_{j+1} = U_j + γ E_j with a fixed gain γ (needs m = p).
    PType { gain: f64 },
    /// P-type with a gain matrix: u_{j+1}(i) = u_j(i) + Γ e_j(i) at every sample i, Γ an
    /// `inputs`×`outputs` matrix (row-major), for any m, p.
    PTypeMatrix { gain: Vec<f64>, inputs: usize, outputs: usize },
    /// Owens–Feng POILC: U_{j+1} = U_j + β_{j+1} E_j (eq. 8), β of eq. 23 minimising eq. 10.
    OwensFeng { w: f64 },
    /// The paper's adaptive-weight POILC, eqs. 26–30 (and 48); see the module documentation.
    Adaptive { w: f64, psi: Psi, f0: InitialF, f_sign: FSign, constants: PlantConstants },
    /// Gradient POILC: U_{j+1} = U_j + β Gᵀ E_j, β = ‖GᵀE‖² / (w + ‖GGᵀE‖²) minimising
    /// ‖E_{j+1}‖² + w β² (monotone for any nonsingular G); with [`Law::weights`], g = G* E_j
    /// and β of (W4) of [`crate::filters::weights`].
    Gradient { w: f64 },
    /// Norm-optimal ILC: ((w + q) I + GᵀG) U_{j+1} = (w I + GᵀG) U_j + Gᵀ E_j, q = input_weight
    /// (Q = I, R = w I of [`LawKind::NormOptimalWeighted`]).
    NormOptimal { w: f64, input_weight: f64 },
    /// Norm-optimal ILC with weight matrices: (GᵀQG + R + ρI) U_{j+1} = (GᵀQG + R) U_j + GᵀQ E_j
    /// (eq. N2 of [`crate::norm_optimal`]), any m, p.
    NormOptimalWeighted { weights: NormOptimalWeights },
    /// The filter laws of industrial ILC, U_{j+1} = Q (U_j + L E_j) (eq. F1 of
    /// [`crate::filters`]) with Q = I or a filter applied in `q_mode`: causal (`Lead(0)`,
    /// eq. L1) or zero-phase in either order (eqs. L3, L3′).
    Filtered { learning: Learning, q: Option<Filter>, q_mode: FilterMode },
    /// Model-free ILC (eqs. M1–M3 of [`crate::filters::model_free`]): Gᵀ E_j and G p measured by
    /// experiments on the plant; a fixed step or `None` for the optimal one.
    ModelFree { step: Option<f64>, method: ModelFreeMethod },
    /// Constrained ILC: U_{j+1} = U_j + Δ with Δ the minimiser of the QP (C1) of
    /// [`crate::constrained`] (weights Q, R, q and input, rate and predicted-output limits), one
    /// [`ConstrainedUpdate`] per run (time-invariant state-space models, SISO or MIMO).
    Constrained { spec: ConstrainedSpec },
}

impl LawKind {
    /// The Python class that builds this law, for messages.
    pub fn name(&self) -> &'static str {
        match self {
            LawKind::PType { .. } | LawKind::PTypeMatrix { .. } => "PTypeILC",
            LawKind::OwensFeng { .. } => "OwensFengPOILC",
            LawKind::Adaptive { .. } => "AdaptiveWeightPOILC",
            LawKind::Gradient { .. } => "GradientPOILC",
            LawKind::NormOptimal { .. } | LawKind::NormOptimalWeighted { .. } => "NormOptimalILC",
            LawKind::Filtered { learning: Learning::Filter { .. }, .. } => "FilteredILC",
            LawKind::Filtered { learning: Learning::Inverse { .. }, .. } => "InverseModelILC",
            LawKind::Filtered { learning: Learning::Gradient { .. }, .. } => "GradientILC",
            LawKind::ModelFree { .. } => "ModelFreeILC",
            LawKind::Constrained { .. } => "ConstrainedILC",
        }
    }

    /// The adaptive-weight law with the paper's readings of its open choices, the defaults of
    /// `poilc_rs.AdaptiveWeightPOILC`: Ψ_j of eq. 30 (`Psi::Norm`), F_0 = −λ_max and the sign
    /// of eq. 28 as printed.
    pub fn adaptive_as_printed(w: f64, constants: PlantConstants) -> LawKind {
        LawKind::Adaptive { w, psi: Psi::Norm, f0: InitialF::MinusLambdaMax, f_sign: FSign::Printed, constants }
    }
}

/// A law with an optional input box |u(t)| ≤ u_max applied by projection after each update, and
/// the error and change weights of the gradient-type laws ((W1)–(W6) of
/// [`crate::filters::weights`]; the identity for every other law).
#[derive(Debug, Clone, PartialEq)]
pub struct Law {
    pub kind: LawKind,
    pub input_limit: Option<f64>,
    pub weights: SampleWeights,
}

fn check_weight(name: &str, w: f64) -> Result<()> {
    if !(w.is_finite() && w >= 0.0) {
        return Err(Error::argument(name, format!("must be finite and ≥ 0, got {w}")));
    }
    Ok(())
}

/// Checks a learning gain (γ of the inverse law, β of the fixed-step gradient law): finite, > 0.
fn check_positive(name: &str, value: f64) -> Result<()> {
    if !(value.is_finite() && value > 0.0) {
        return Err(Error::argument(name, format!("must be finite and > 0, got {value}")));
    }
    Ok(())
}

/// Checks the adaptive law's own parameters, which need no plant: w ≥ 0 and a given F_0
/// finite and non-zero (the paper's F_j ≠ 0). [`Law::new`] checks them with the constants.
pub fn check_adaptive(w: f64, f0: InitialF) -> Result<()> {
    check_weight("w", w)?;
    if let InitialF::Value(f) = f0 {
        if !f.is_finite() || f == 0.0 {
            return Err(Error::argument("f0", format!("must be finite and non-zero (F_j ≠ 0), got {f}")));
        }
    }
    Ok(())
}

/// Checks the input box |u(t)| ≤ u_max of a law: u_max finite and > 0.
pub fn check_input_limit(input_limit: Option<f64>) -> Result<()> {
    if let Some(m) = input_limit {
        if !(m.is_finite() && m > 0.0) {
            return Err(Error::argument("u_max", format!("must be finite and > 0, got {m}")));
        }
    }
    Ok(())
}

/// Checks a P-type gain matrix Γ: `inputs`×`outputs` (both ≥ 1), row-major, finite.
pub fn check_gain_matrix(gain: &[f64], inputs: usize, outputs: usize) -> Result<()> {
    if inputs == 0 || outputs == 0 || gain.len() != inputs * outputs {
        return Err(Error::argument(
            "gain",
            format!("has {} entries, expected inputs × outputs = {inputs}×{outputs}", gain.len()),
        ));
    }
    ensure_finite("gain", gain)
}

impl Law {
    /// Validates the parameters.
    pub fn new(kind: LawKind, input_limit: Option<f64>) -> Result<Self> {
        match &kind {
            LawKind::PType { gain } => ensure_finite("gain", &[*gain])?,
            LawKind::OwensFeng { w } | LawKind::Gradient { w } => check_weight("w", *w)?,
            LawKind::Adaptive { w, f0, constants, .. } => {
                check_adaptive(*w, *f0)?;
                PlantConstants::new(constants.s2, constants.lambda_max, constants.lambda_min)?;
            }
            LawKind::NormOptimal { w, input_weight } => crate::norm_optimal::check_weights(*w, *input_weight)?,
            LawKind::PTypeMatrix { gain, inputs, outputs } => check_gain_matrix(gain, *inputs, *outputs)?,
            LawKind::NormOptimalWeighted { weights } => weights.check()?,
            LawKind::Filtered { learning: Learning::Inverse { gain }, .. } => check_positive("gain", *gain)?,
            LawKind::Filtered { learning: Learning::Gradient { step }, .. } => check_positive("step", *step)?,
            LawKind::Filtered { learning: Learning::Filter { .. }, .. } => {}
            LawKind::ModelFree { step, method } => ModelFreeState::check(*step, *method)?,
            LawKind::Constrained { spec } => {
                check_constrained(spec)?;
                if input_limit.is_some() {
                    return Err(Error::argument(
                        "u_max",
                        "ConstrainedILC keeps its limits in the QP (its own u_min, u_max); it takes no \
                         clipping input box",
                    ));
                }
            }
        }
        check_input_limit(input_limit)?;
        Ok(Law { kind, input_limit, weights: SampleWeights::default() })
    }

    /// The law with the error and change weights of (W3)–(W6) of [`crate::filters::weights`]:
    /// for `GradientILC`, `GradientPOILC` and `ModelFreeILC` only (an error naming the weight
    /// for any other law), checked ([`SampleWeights::check`]); lengths are checked against the
    /// horizon when the law runs.
    pub fn with_weights(mut self, weights: SampleWeights) -> Result<Self> {
        weights.check()?;
        if !weights.is_identity() && !self.takes_weights() {
            let name = if weights.error.is_some() { ERROR_WEIGHT } else { CHANGE_WEIGHT };
            return Err(Error::argument(
                name,
                format!(
                    "{} takes no {ERROR_WEIGHT}/{CHANGE_WEIGHT} (GradientILC, GradientPOILC and ModelFreeILC do; \
                     NormOptimalILC and ConstrainedILC take Q and R)",
                    self.kind.name()
                ),
            ));
        }
        self.weights = weights;
        Ok(self)
    }

    /// True for the gradient-type laws, which take `error_weight` and `change_weight`.
    pub fn takes_weights(&self) -> bool {
        matches!(
            self.kind,
            LawKind::Gradient { .. }
                | LawKind::ModelFree { .. }
                | LawKind::Filtered { learning: Learning::Gradient { .. }, .. }
        )
    }

    /// The weight w of the cost J (eq. 10 / 26), when the law has one.
    pub fn cost_weight(&self) -> Option<f64> {
        match self.kind {
            LawKind::OwensFeng { w } | LawKind::Gradient { w } | LawKind::Adaptive { w, .. } => Some(w),
            _ => None,
        }
    }

    /// True when the history records a cost J per update (eq. 26, eq. 10 or (C1)).
    pub fn records_cost(&self) -> bool {
        self.has_rho() || self.cost_after_next_trial() || matches!(self.kind, LawKind::Constrained { .. })
    }

    /// True for the laws whose cost is eq. 10, ‖E_{j+1}‖² + w β², known only after the next trial.
    pub fn cost_after_next_trial(&self) -> bool {
        matches!(self.kind, LawKind::OwensFeng { .. } | LawKind::Gradient { .. })
    }

    /// True for the laws that measure on the plant instead of computing with the model.
    pub fn is_model_free(&self) -> bool {
        matches!(self.kind, LawKind::ModelFree { .. })
    }

    /// True when the law defines ρ_{j+1} (and so the Lemma of eq. 31 can be checked).
    pub fn has_rho(&self) -> bool {
        matches!(self.kind, LawKind::Adaptive { .. })
    }

    /// True when the law defines β (one scalar gain a trial; the fixed γ or step of the
    /// inverse-model and gradient laws).
    pub fn has_beta(&self) -> bool {
        !matches!(
            self.kind,
            LawKind::NormOptimal { .. }
                | LawKind::NormOptimalWeighted { .. }
                | LawKind::PTypeMatrix { .. }
                | LawKind::Filtered { learning: Learning::Filter { .. }, .. }
                | LawKind::Constrained { .. }
        )
    }
}

/// Checks a [`ConstrainedSpec`] before any model is known: the weights and limits as
/// [`ConstrainedUpdate::new`] checks them (signs, symmetric positive semidefinite matrices,
/// u_min ≤ u_max, y_min ≤ y_max, du_max ≥ 0, R + q I positive definite), at the horizon and
/// channel counts its entries imply ([`ConstrainedSpec::check_without_plant`]). The run checks
/// them again against the model.
pub fn check_constrained(spec: &ConstrainedSpec) -> Result<()> {
    spec.check_without_plant()
}

/// What one update computed; `None` where the law does not define the quantity.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct StepRecord {
    /// β_{j+1} (the fixed gain for P-type).
    pub beta: Option<f64>,
    /// ρ²_{j+1} of eq. 27.
    pub rho_squared: Option<f64>,
    /// J of eq. 26 at β_{j+1} (adaptive law only; the eq. 10 cost is completed by the loop).
    pub cost: Option<f64>,
    /// F_j (the F entering β_{j+1} and ρ_{j+1}).
    pub f: Option<f64>,
    /// Ψ_j.
    pub psi: Option<f64>,
    /// Φ_j.
    pub phi: Option<f64>,
}

/// The outcome of asking a law for the next input.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Step {
    /// The next input was written.
    Updated(StepRecord),
    /// The adaptive law's F_j is 0 (the paper's F_j ≠ 0 condition fails); nothing was written.
    FZero,
    /// A quantity of the update (EᵀGE, ‖GE‖², β, …) overflowed or is undefined (w + Ψ_j = 0 in
    /// eq. 29); the message says which. `u_next` must not be used.
    NonFinite(&'static str),
    /// The constrained law's limits cannot all be met (the QP is infeasible); `u_next` = U_j and
    /// [`LawRunner::message`] says which limits the certificate involves.
    Infeasible,
    /// The constrained law's solver stopped without an answer (iteration limit, numerical
    /// trouble); `u_next` = U_j and [`LawRunner::message`] says why.
    Failed,
}

/// How U_{j+1} follows from U_j (eq. 8 and its variants), as planned by
/// [`LawRunner::plan`]: the trial loop may fuse the update into the next trial's simulation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum InputUpdate {
    /// U_{j+1} = clamp(U_j + β D) with D = E_j (`along_error`) or, in the runner's scratch,
    /// Gᵀ E_j (the gradient law's direction) or Γ E_j (P-type with a gain matrix, β = 1); see
    /// [`LawRunner::direction`].
    Axpy { beta: f64, along_error: bool },
    /// U_{j+1} was written into `u_next` (constrained and filter laws), still to be clamped.
    Written,
    /// The norm-optimal backward sweep is done, its f in the runner's scratch: U_{j+1} = U_j + Δ
    /// is the forward sweep (N9, N10 of [`crate::norm_optimal`]), still to run and be clamped
    /// ([`LawRunner::apply`], or pulled into the next trial by [`LawRunner::pull_norm_optimal`]).
    NormOptimal,
}

/// U_j + β d_i, clamped to ±`limit`: one element of [`InputUpdate::Axpy`].
#[inline(always)]
pub fn updated_input(u: f64, beta: f64, d: f64, limit: Option<f64>) -> f64 {
    let v = u + beta * d;
    match limit {
        Some(m) => v.clamp(-m, m),
        None => v,
    }
}

/// What [`LawRunner::new`] computes from the law and the model alone and no run changes — the
/// norm-optimal Riccati gains (N4)–(N6) — shared between the runners of a sweep's runs (which
/// all have the same nominal model) instead of computed for each.
#[derive(Debug, Clone, Default)]
pub struct Precomputed {
    noilc: Option<Arc<NormOptimalUpdate>>,
}

/// A law with its state (F_j) and scratch buffers for a fixed N.
pub struct LawRunner {
    law: Law,
    /// N·m, the length of U.
    cols: usize,
    scratch: Vec<f64>,
    scratch2: Vec<f64>,
    /// F_j for the coming update (adaptive law).
    f_current: f64,
    /// The precomputed norm-optimal solver (NormOptimal only), shared with every runner made
    /// from the same [`Precomputed`].
    noilc: Option<Arc<NormOptimalUpdate>>,
    /// Its sweeps chunked ([`Self::chunk`]: the trial loop's chunked simulation).
    noilc_chunked: Option<ChunkedSweeps>,
    /// The law's recursions of the model's order run chunked ([`Self::chunk`]): the model's
    /// products, the inverse model and the Q passes (norm-optimal ILC's sweeps are
    /// `noilc_chunked`).
    chunked: bool,
    /// Q (U_j + L E_j) with L a filter or γ G⁻¹ (Filtered, but not the gradient law).
    filtered: Option<FilteredUpdate>,
    /// The Q filter of the fixed-step gradient law, whose L = β Gᵀ runs on the model.
    gradient_q: Option<FilterOperator>,
    /// The state of a model-free law (ModelFree only).
    model_free: Option<ModelFreeState>,
    /// The constrained QP with its solver kept between trials (Constrained only).
    constrained: Option<ConstrainedUpdate>,
    /// The error and change weights of the gradient-type laws, for this horizon (identity
    /// otherwise).
    norms: WeightedNorms,
    /// Q E_j of (W2) when an error weight is given.
    weighted_error: Vec<f64>,
    /// Why the last [`Self::plan`] returned [`Step::Infeasible`] or [`Step::Failed`].
    message: Option<String>,
}

impl LawRunner {
    /// Prepares `law` for the model G (N·p rows, N·m columns). Every law but the gradient and
    /// norm-optimal ones adds a multiple of E_j (p channels) to U_j (m channels), so needs a
    /// square plant, m = p.
    pub fn new(law: &Law, model: &LiftedOperator) -> Result<Self> {
        Self::with_precomputed(law, model, &Precomputed::default())
    }

    /// What this runner precomputed from the law and the model alone ([`Precomputed`]), for
    /// more runners of the same law and model ([`Self::with_precomputed`]).
    pub fn precomputed(&self) -> Precomputed {
        Precomputed { noilc: self.noilc.clone() }
    }

    /// [`Self::new`], reusing `precomputed` (from a runner of the same `law` and `model`, or
    /// empty) instead of computing it again: a runner in the same state as a new one, bit for
    /// bit.
    pub fn with_precomputed(law: &Law, model: &LiftedOperator, precomputed: &Precomputed) -> Result<Self> {
        let (rows, cols) = (model.rows(), model.cols());
        let any_shape = matches!(
            law.kind,
            LawKind::Gradient { .. }
                | LawKind::NormOptimal { .. }
                | LawKind::NormOptimalWeighted { .. }
                | LawKind::PTypeMatrix { .. }
                | LawKind::Filtered { learning: Learning::Gradient { .. }, q: None, .. }
                | LawKind::Constrained { .. }
        );
        if !any_shape && model.inputs() != model.outputs() {
            return Err(Error::argument(
                "model",
                format!(
                    "has {} inputs and {} outputs; {} adds a multiple of the error to the input (and uses \
                     G + Gᵀ), so it needs as many inputs as outputs (use GradientPOILC, NormOptimalILC \
                     or a PTypeILC with a gain matrix)",
                    model.inputs(),
                    model.outputs(),
                    law.kind.name()
                ),
            ));
        }
        let f_current = match &law.kind {
            LawKind::Adaptive { f0, constants, .. } => match f0 {
                InitialF::MinusLambdaMax => -constants.lambda_max,
                InitialF::MinusLambdaMin => -constants.lambda_min,
                InitialF::Value(f) => *f,
            },
            _ => 0.0,
        };
        if let LawKind::PTypeMatrix { inputs, outputs, .. } = law.kind {
            if (inputs, outputs) != (model.inputs(), model.outputs()) {
                return Err(Error::argument(
                    "gain",
                    format!(
                        "is {inputs}×{outputs}, but the model has {} inputs and {} outputs (Γ is inputs × outputs)",
                        model.inputs(),
                        model.outputs()
                    ),
                ));
            }
        }
        let (filtered, gradient_q) = match &law.kind {
            LawKind::Filtered { learning, q, q_mode } => filter_law(model, law, learning, q, *q_mode)?,
            _ => (None, None),
        };
        let norms = law.weights.expand(model.horizon(), model.outputs(), model.inputs())?;
        let model_free = match law.kind {
            LawKind::ModelFree { step, method } => {
                if model.inputs() != 1 || model.outputs() != 1 {
                    return Err(Error::argument(
                        "plant",
                        format!(
                            "has {} inputs and {} outputs; ModelFreeILC measures Gᵀ E as the time reversal \
                             of the plant's response to the reversed error, which holds for a \
                             single-input single-output plant",
                            model.inputs(),
                            model.outputs()
                        ),
                    ));
                }
                Some(ModelFreeState::new(step, method, cols)?.with_weights(norms.clone()))
            }
            _ => None,
        };
        let needs_scratch =
            !matches!(law.kind, LawKind::PType { .. } | LawKind::ModelFree { .. } | LawKind::Constrained { .. });
        let learns_through_g = !matches!(
            law.kind,
            LawKind::PType { .. }
                | LawKind::PTypeMatrix { .. }
                | LawKind::Filtered { learning: Learning::Filter { .. }, .. }
                | LawKind::ModelFree { .. }
        );
        if learns_through_g && model.markov_blocks().is_some_and(|g| g.iter().all(|&g| g == 0.0)) {
            // Every law but P-type learns through G: with G = 0 it would never change U.
            return Err(Error::argument(
                "model",
                "G is zero (all Markov parameters are 0): the law learns through G and would never \
                 change the input",
            ));
        }
        let needs_two = matches!(law.kind, LawKind::Gradient { .. });
        let model_free_law = law.is_model_free();
        let noilc_weights = match &law.kind {
            LawKind::NormOptimal { w, input_weight } => Some(NormOptimalWeights::scalar(*w, *input_weight)),
            LawKind::NormOptimalWeighted { weights } => Some(weights.clone()),
            _ => None,
        };
        let constrained = match &law.kind {
            LawKind::Constrained { spec } => {
                let realization = state_space(model, law)?;
                realization.invariant_matrices("model", "ConstrainedILC")?;
                // The structured method for one input and output (polished on its active set,
                // handing to Clarabel when it gives up), Clarabel for several: see
                // rust/constrained/mod.rs.
                Some(ConstrainedUpdate::new(realization, model.horizon(), spec)?)
            }
            _ => None,
        };
        let noilc = match noilc_weights {
            Some(weights) => {
                let realization = state_space(model, law)?;
                // Shared when it was built for the same G, N and weights (else built anew).
                let same = |u: &&Arc<NormOptimalUpdate>| {
                    u.weights() == &weights && u.dim() == model.horizon() && u.realization() == realization
                };
                match precomputed.noilc.as_ref().filter(same) {
                    Some(shared) => Some(Arc::clone(shared)),
                    None => Some(Arc::new(NormOptimalUpdate::with_weights(realization, model.horizon(), &weights)?)),
                }
            }
            None => None,
        };
        Ok(LawRunner {
            law: law.clone(),
            cols,
            // G E_j (Owens–Feng, Ψ of eq. 48) or Gᵀ E_j (gradient, norm-optimal).
            scratch: if needs_scratch { vec![0.0; rows.max(cols)] } else { Vec::new() },
            scratch2: if needs_two { vec![0.0; rows] } else { Vec::new() },
            f_current,
            noilc,
            noilc_chunked: None,
            chunked: false,
            filtered,
            gradient_q,
            model_free,
            constrained,
            weighted_error: if norms.has_error_weight() && !model_free_law { vec![0.0; rows] } else { Vec::new() },
            norms,
            message: None,
        })
    }

    /// ‖E‖²_Q of the law's error weight ((W1) of [`crate::filters::weights`]), or `e_norm2`
    /// (the caller's ‖E‖²) when it has none: the error term of the cost J of eq. 10 / (W4).
    pub fn error_norm2(&self, e: &[f64], e_norm2: f64) -> f64 {
        if self.norms.has_error_weight() {
            self.norms.error_norm2(e)
        } else {
            e_norm2
        }
    }

    /// The message of the last [`Step::Infeasible`] or [`Step::Failed`].
    pub fn message(&self) -> Option<&str> {
        self.message.as_deref()
    }

    /// The law.
    pub fn law(&self) -> &Law {
        &self.law
    }

    /// F_j for the coming update (adaptive law; 0 otherwise).
    pub fn f_current(&self) -> f64 {
        self.f_current
    }

    /// Restores F_j (saved learner state).
    pub fn set_f_current(&mut self, f: f64) {
        self.f_current = f;
    }

    /// Writes U_{j+1} into `u_next` from U_j = `u`, the measured Y_j = `y` and E_j = `e` (with
    /// ‖E_j‖² = `e_norm2`), using the model G. Slices have length N; `u` and `u_next` must not
    /// alias. Only the constrained law reads `y` (its output limits bound Y_j + G Δ).
    pub fn step(
        &mut self,
        model: &LiftedOperator,
        u: &[f64],
        y: &[f64],
        e: &[f64],
        e_norm2: f64,
        u_next: &mut [f64],
    ) -> Step {
        match self.plan(model, u, y, e, e_norm2, u_next) {
            Ok((record, update)) => {
                self.apply(update, u, e, u_next);
                Step::Updated(record)
            }
            Err(stop) => stop,
        }
    }

    /// The update direction D of [`InputUpdate::Axpy`]: `e` itself, or the runner's Gᵀ E_j
    /// (gradient law) or Γ E_j (P-type with a gain matrix).
    pub fn direction<'a>(&'a self, update: InputUpdate, e: &'a [f64]) -> &'a [f64] {
        match update {
            InputUpdate::Axpy { along_error: false, .. } => &self.scratch[..self.cols],
            _ => e,
        }
    }

    /// Completes a planned update into `u_next` (the axpy, the norm-optimal forward sweep, or the
    /// clamp of a written input).
    pub fn apply(&mut self, update: InputUpdate, u: &[f64], e: &[f64], u_next: &mut [f64]) {
        let limit = self.law.input_limit;
        if update == InputUpdate::NormOptimal {
            let noilc = self.noilc.as_ref().expect("planned by a norm-optimal runner");
            noilc.forward_into(u, &mut self.scratch, u_next);
        }
        match update {
            InputUpdate::Axpy { beta, .. } => {
                let d = self.direction(update, e);
                for ((o, ui), di) in u_next.iter_mut().zip(u).zip(d) {
                    *o = updated_input(*ui, beta, *di, limit);
                }
            }
            InputUpdate::Written | InputUpdate::NormOptimal => {
                if let Some(m) = limit {
                    u_next.iter_mut().for_each(|v| *v = v.clamp(-m, m));
                }
            }
        }
    }

    /// Runs the law's own recursions of the model's order chunked from now on, within rounding
    /// of the sequential ones, where they can be (the trial loop's chunked simulation, whose
    /// inputs are then written before it reads them): norm-optimal ILC's two sweeps
    /// (`crate::norm_optimal::chunked`) and the inverse model's G⁻¹ E_j (eq. I3 of
    /// `crate::filters::inverse`; Q, if any, in a pass after it). [`Self::plan`] then writes
    /// U_{j+1} itself ([`InputUpdate::Written`]), and [`Self::streamed_update`] streams no
    /// inverse update. The model's products (G E_j, Gᵀ E_j of the step-size and gradient laws)
    /// run chunked too ([`Products`]), and so do the Q passes of the inverse and gradient laws
    /// ([`FilterOperator::apply_into`]).
    pub(crate) fn chunk(&mut self) {
        if self.noilc_chunked.is_none() {
            self.noilc_chunked = self.noilc.as_deref().and_then(ChunkedSweeps::new);
        }
        self.chunked = true;
    }

    /// The forward sweep of a planned [`InputUpdate::NormOptimal`] pulled by `consumer` (the
    /// next trial on a plant with dimensions `plant`): input(k) = U_j,k + Δ_k, unclamped, the
    /// bits [`Self::apply`] writes before its clamp ([`NormOptimalUpdate::forward_pulled`]).
    /// `Err(consumer)` when it cannot be pulled; then use [`Self::apply`].
    pub(crate) fn pull_norm_optimal<C: PulledInput>(
        &self,
        u: &[f64],
        plant: Dimensions,
        consumer: C,
    ) -> std::result::Result<C::Output, C> {
        let noilc = self.noilc.as_ref().expect("planned by a norm-optimal runner");
        noilc.forward_pulled(u, &self.scratch, plant, consumer)
    }

    /// Computes the update from U_j = `u` and E_j = `e` (‖E_j‖² = `e_norm2`): its record and
    /// how U_{j+1} follows ([`Self::apply`] writes it). Only norm-optimal and constrained ILC
    /// write `u_next` here (`y` = Y_j is read by the constrained law only). `Err` carries
    /// [`Step::FZero`], [`Step::NonFinite`], [`Step::Infeasible`] or [`Step::Failed`] (the last
    /// two with [`Self::message`]).
    pub fn plan(
        &mut self,
        model: &LiftedOperator,
        u: &[f64],
        y: &[f64],
        e: &[f64],
        e_norm2: f64,
        u_next: &mut [f64],
    ) -> std::result::Result<(StepRecord, InputUpdate), Step> {
        debug_assert_eq!(u.len(), self.cols);
        let products = Products::new(model, self.chunked);
        let model = &products;
        let along_error = |beta| InputUpdate::Axpy { beta, along_error: true };
        let planned = match self.law.kind {
            LawKind::PType { gain } => (StepRecord { beta: Some(gain), ..Default::default() }, along_error(gain)),
            LawKind::PTypeMatrix { ref gain, inputs, outputs } => {
                // D = Γ E_j sample by sample; U_{j+1} = U_j + 1·D.
                let direction = &mut self.scratch[..self.cols];
                for (d, ei) in direction.chunks_exact_mut(inputs).zip(e.chunks_exact(outputs)) {
                    for (r, dr) in d.iter_mut().enumerate() {
                        *dr = dot(&gain[r * outputs..(r + 1) * outputs], ei);
                    }
                }
                (StepRecord::default(), InputUpdate::Axpy { beta: 1.0, along_error: false })
            }
            LawKind::OwensFeng { w } => {
                let ge = &mut self.scratch[..e.len()];
                model.apply(e, ge);
                let (e_g_e, ge_norm2) = (dot(e, ge), dot(ge, ge));
                if !(e_g_e.is_finite() && ge_norm2.is_finite()) {
                    return Err(Step::NonFinite("E_jᵀ G E_j or ‖G E_j‖² of eq. 23 overflowed"));
                }
                let beta = owens_feng_beta(w, e_g_e, ge_norm2);
                if !beta.is_finite() {
                    return Err(Step::NonFinite("β_{j+1} of eq. 23 overflowed (w + ‖G E_j‖² underflows)"));
                }
                (StepRecord { beta: Some(beta), ..Default::default() }, along_error(beta))
            }
            LawKind::Gradient { w } => {
                // g = G* E_j and β of (W4) (Gᵀ E_j and the unweighted β without weights).
                let gte = &mut self.scratch[..self.cols];
                self.norms.adjoint(model, e, &mut self.weighted_error, gte);
                let ggte = &mut self.scratch2;
                model.apply(gte, ggte);
                let (gte_norm2, ggte_norm2) = (self.norms.change_dot(gte, gte), self.norms.error_norm2(ggte));
                if !(gte_norm2.is_finite() && ggte_norm2.is_finite()) {
                    return Err(Step::NonFinite("‖Gᵀ E_j‖² or ‖G Gᵀ E_j‖² of the gradient step overflowed"));
                }
                let beta = gradient_beta(w, gte_norm2, ggte_norm2);
                if !beta.is_finite() {
                    return Err(Step::NonFinite("β of the gradient step overflowed (w + ‖G Gᵀ E_j‖² underflows)"));
                }
                (StepRecord { beta: Some(beta), ..Default::default() }, InputUpdate::Axpy { beta, along_error: false })
            }
            LawKind::Adaptive { w, psi, f_sign, constants, .. } => {
                let scratch = &mut self.scratch;
                let (record, f_next) = adaptive_step(w, f_sign, constants, self.f_current, e_norm2, || match psi {
                    Psi::Norm => e_norm2 * constants.s2, // eq. 30
                    Psi::Model => {
                        let ge = &mut scratch[..e.len()];
                        model.apply(e, ge);
                        dot(ge, ge) // eq. 48
                    }
                })?;
                self.f_current = f_next;
                (record, along_error(record.beta.expect("the adaptive law records β")))
                // eq. 8
            }
            LawKind::NormOptimal { .. } | LawKind::NormOptimalWeighted { .. } => {
                let noilc = self.noilc.as_ref().expect("LawRunner::new builds the solver");
                match self.noilc_chunked.as_mut() {
                    // Both sweeps at once, chunked: U_{j+1} written.
                    Some(sweeps) => {
                        sweeps.update(noilc, u, e, &mut self.scratch, u_next);
                        (StepRecord::default(), InputUpdate::Written)
                    }
                    None => {
                        noilc.backward_into(u, e, &mut self.scratch);
                        (StepRecord::default(), InputUpdate::NormOptimal)
                    }
                }
            }
            LawKind::Filtered { learning: Learning::Gradient { step }, .. } => {
                // U_{j+1} = Q (U_j + β G* E_j) (eqs. G1, W3); without Q the axpy may be fused.
                let gte = &mut self.scratch[..self.cols];
                self.norms.adjoint(model, e, &mut self.weighted_error, gte);
                let record = StepRecord { beta: Some(step), ..Default::default() };
                match &self.gradient_q {
                    None => (record, InputUpdate::Axpy { beta: step, along_error: false }),
                    Some(q) => {
                        // U_j + β G* E_j over G* E_j, then Q into U_{j+1}.
                        gte.iter_mut().zip(u).for_each(|(d, ui)| *d = ui + step * *d);
                        q.apply_into(gte, u_next, self.chunked);
                        if !all_finite(u_next) {
                            return Err(Step::NonFinite("the learning update Q (U_j + β Gᵀ E_j) overflowed"));
                        }
                        (record, InputUpdate::Written)
                    }
                }
            }
            // Its experiments need the plant: run_trials plans it with plan_model_free, and the
            // Learner refuses it; an error, not a panic, if a caller forgets.
            LawKind::ModelFree { .. } => {
                return Err(Step::NonFinite("ModelFreeILC is planned with LawRunner::plan_model_free"))
            }
            LawKind::Filtered { ref learning, .. } => {
                let update = self.filtered.as_ref().expect("LawRunner::new builds the filter law");
                let scratch = &mut self.scratch[..u.len()];
                let finite = match self.chunked.then(|| update.chunked_step(u, e, u_next, scratch)).flatten() {
                    Some(finite) => finite,
                    None => update.step(u, e, u_next).is_ok(),
                };
                if !finite {
                    return Err(Step::NonFinite(FILTERED_OVERFLOW));
                }
                (filtered_record(learning), InputUpdate::Written)
            }
            LawKind::Constrained { .. } => {
                u_next.copy_from_slice(u);
                let qp = self.constrained.as_mut().expect("LawRunner::new builds the QP");
                match qp.update(u_next, e, y) {
                    Ok(Outcome::Solved(step)) => {
                        self.message = None;
                        (StepRecord { cost: Some(step.cost), ..Default::default() }, InputUpdate::Written)
                    }
                    // The QP leaves its input (U_j) unchanged in both cases.
                    Ok(Outcome::Infeasible(why)) => {
                        self.message = Some(why.message());
                        return Err(Step::Infeasible);
                    }
                    Err(err) => {
                        self.message = Some(err.to_string());
                        return Err(Step::Failed);
                    }
                }
            }
        };
        Ok(planned)
    }
}

/// One update of the adaptive law (eqs. 26–30 of the module documentation) from F_j = `f`,
/// ‖E_j‖² = `e_norm2` and Ψ_j = `psi()` (evaluated after the F_j ≠ 0 check): the record and
/// F_{j+1} of eq. 28. The one place these equations are evaluated ([`LawRunner::plan`] and
/// [`LawRunner::plan_from_norm`]).
fn adaptive_step(
    w: f64,
    f_sign: FSign,
    constants: PlantConstants,
    f: f64,
    e_norm2: f64,
    psi: impl FnOnce() -> f64,
) -> std::result::Result<(StepRecord, f64), Step> {
    if f == 0.0 {
        return Err(Step::FZero);
    }
    let phi = e_norm2 * f; // eq. 30
    let psi_value = psi();
    let beta = -phi / (2.0 * (w + psi_value)); // eq. 29
    let rho_squared = 1.0 + constants.s2 * beta * beta + f * beta; // eq. 27
    let cost = rho_squared * e_norm2 + w * beta * beta; // eq. 26
    if !(phi.is_finite() && psi_value.is_finite() && beta.is_finite() && rho_squared.is_finite() && cost.is_finite()) {
        return Err(Step::NonFinite(
            "Φ_j, Ψ_j, β_{j+1}, ρ²_{j+1} or J of eqs. 26–30 is not finite (overflow, or w + Ψ_j = 0 in eq. 29)",
        ));
    }
    let s = match f_sign {
        FSign::Printed => -phi.signum(),
        FSign::Flipped => phi.signum(),
    };
    let f_next = eq28(constants.lambda_max, constants.lambda_min, s); // eq. 28
    let record = StepRecord {
        beta: Some(beta),
        rho_squared: Some(rho_squared),
        cost: Some(cost),
        f: Some(f),
        psi: Some(psi_value),
        phi: Some(phi),
    };
    Ok((record, f_next))
}

impl LawRunner {
    /// True when the law's update needs nothing of E_j but ‖E_j‖², so that
    /// [`Self::plan_from_norm`] plans it: the adaptive law with Ψ_j of eq. 30 (and no weights).
    pub(crate) fn plans_from_norm(law: &Law) -> bool {
        matches!(law.kind, LawKind::Adaptive { psi: Psi::Norm, .. }) && law.weights.is_identity()
    }

    /// True for norm-optimal ILC (scalar or weighted Q, R; no error weights of the law), whose
    /// update the batched sweep of [`crate::batch`] runs in its lanes from the shared gains
    /// ([`Self::norm_optimal`]): its plan needs nothing of the trial (the record is empty).
    pub(crate) fn is_norm_optimal(law: &Law) -> bool {
        matches!(law.kind, LawKind::NormOptimal { .. } | LawKind::NormOptimalWeighted { .. })
            && law.weights.is_identity()
    }

    /// The norm-optimal solver (its Riccati gains (N4)–(N6)) of a runner of
    /// [`Self::is_norm_optimal`]'s laws, else `None`.
    pub(crate) fn norm_optimal(&self) -> Option<&NormOptimalUpdate> {
        self.noilc.as_deref()
    }

    /// [`Self::plan`] for a law of [`Self::plans_from_norm`], from ‖E_j‖² = `e_norm2` alone: the
    /// same record, the same F_{j+1} and U_{j+1} = clamp(U_j + β_{j+1} E_j) (eq. 8), bit for bit,
    /// without the signals (the batched sweep of [`crate::batch`] runs the axpy in its lanes).
    pub(crate) fn plan_from_norm(&mut self, e_norm2: f64) -> std::result::Result<(StepRecord, f64), Step> {
        let LawKind::Adaptive { w, psi: Psi::Norm, f_sign, constants, .. } = self.law.kind else {
            panic!("plan_from_norm: {} does not plan from ‖E_j‖² alone", self.law.kind.name());
        };
        let (record, f_next) = adaptive_step(w, f_sign, constants, self.f_current, e_norm2, || e_norm2 * constants.s2)?; // eq. 30
        self.f_current = f_next;
        Ok((record, record.beta.expect("the adaptive law records β")))
    }
}

/// What [`Step::NonFinite`] says when the filter or inverse law's update overflows.
pub const FILTERED_OVERFLOW: &str = "the learning update Q (U_j + L E_j) overflowed";

/// The record of a filter or inverse law's update: β = γ for the inverse law.
fn filtered_record(learning: &Learning) -> StepRecord {
    let beta = match *learning {
        Learning::Inverse { gain } => Some(gain),
        _ => None,
    };
    StepRecord { beta, ..Default::default() }
}

impl LawRunner {
    /// The filter or inverse law's update with its record when the update runs forward in time
    /// only ([`FilteredUpdate::streams`]), so that the trial loop can run it inside the next
    /// trial's simulation ([`FilteredUpdate::stream`]) instead of planning it; `None` otherwise.
    pub fn streamed_update(&self) -> Option<(&FilteredUpdate, StepRecord)> {
        match &self.law.kind {
            LawKind::Filtered { learning: learning @ (Learning::Filter { .. } | Learning::Inverse { .. }), .. } => {
                // A chunked inverse update is planned instead.
                let streams = |f: &&FilteredUpdate| f.streams() && !(self.chunked && f.chunks());
                self.filtered.as_ref().filter(streams).map(|f| (f, filtered_record(learning)))
            }
            _ => None,
        }
    }
}

/// The operators of a filter law for `model`: the update (F1) for a filter or inverse L, the Q
/// filter alone for the gradient law (whose L = β Gᵀ is the model's adjoint). A filter acts on
/// one channel, so a Q filter, a filter L and the inverse need a single-input single-output
/// model (errors name `model` or `Q`).
fn filter_law(
    model: &LiftedOperator,
    law: &Law,
    learning: &Learning,
    q: &Option<Filter>,
    q_mode: FilterMode,
) -> Result<(Option<FilteredUpdate>, Option<FilterOperator>)> {
    let siso = model.inputs() == 1 && model.outputs() == 1;
    let dim = model.cols();
    match learning {
        Learning::Gradient { .. } => {
            if q.is_some() && !siso {
                return Err(Error::argument(
                    "Q",
                    format!(
                        "filters one channel, but the model has {} inputs and {} outputs; give no Q for a \
                         multi-channel plant",
                        model.inputs(),
                        model.outputs()
                    ),
                ));
            }
            Ok((None, q_operator(q.clone(), q_mode, dim)?))
        }
        _ if !siso => Err(Error::argument(
            "model",
            format!(
                "has {} inputs and {} outputs; {} filters one channel, so it needs a single-input \
                 single-output model (GradientILC, GradientPOILC and NormOptimalILC take any)",
                model.inputs(),
                model.outputs(),
                law.kind.name()
            ),
        )),
        Learning::Filter { filter, lead } => {
            Ok((Some(FilteredUpdate::filtered(filter.clone(), *lead, q.clone(), q_mode, dim)?), None))
        }
        Learning::Inverse { gain } => {
            let realization = state_space(model, law)?;
            let update = FilteredUpdate::inverse_model(realization, *gain, q.clone(), q_mode, dim)?;
            Ok((Some(update), None))
        }
    }
}

impl LawRunner {
    /// The state of a model-free law (`None` for the others).
    pub fn model_free(&self) -> Option<&ModelFreeState> {
        self.model_free.as_ref()
    }

    /// The state of a model-free law, mutable (the [`crate::trials::Learner`] steps it
    /// experiment by experiment).
    pub fn model_free_mut(&mut self) -> Option<&mut ModelFreeState> {
        self.model_free.as_mut()
    }

    /// The update of a model-free law (eqs. M1–M3): `experiment(δ, out)` writes the plant's
    /// measured zero-state response G_plant δ; the record's β is the step taken, and the second
    /// value the number of experiments the update cost. `u_next` is written
    /// ([`InputUpdate::Written`]: [`Self::apply`] clamps it).
    pub fn plan_model_free(
        &mut self,
        experiment: impl FnMut(&[f64], &mut [f64]),
        u: &[f64],
        e: &[f64],
        u_next: &mut [f64],
    ) -> std::result::Result<(StepRecord, u32), Step> {
        let state = self.model_free.as_mut().expect("LawRunner::new builds the model-free state");
        let done = state
            .step(experiment, u, e, u_next)
            .ok_or(Step::NonFinite("the measured gradient Gᵀ E_j or the model-free step overflowed"))?;
        Ok((StepRecord { beta: Some(done.step), ..Default::default() }, done.experiments))
    }
}

/// The model's realisation, for the laws solved on it (norm-optimal, constrained); an error
/// naming `model` when it was built from Markov parameters.
fn state_space<'a>(model: &'a LiftedOperator, law: &Law) -> Result<&'a crate::plant::LiftedRealization> {
    model.realization().ok_or_else(|| {
        Error::argument(
            "model",
            format!(
                "{} needs a state-space model (LiftedOperator.from_plant or a StateSpace); this one \
                 was built from Markov parameters",
                law.kind.name()
            ),
        )
    })
}

/// β_{j+1} of eq. 23: E_jᵀ G E_j / (w + E_jᵀ GᵀG E_j); 0 when the denominator is 0.
pub fn owens_feng_beta(w: f64, e_g_e: f64, ge_norm2: f64) -> f64 {
    let denominator = w + ge_norm2;
    if denominator > 0.0 {
        e_g_e / denominator
    } else {
        0.0
    }
}

/// The optimal gradient step: minimises ‖E − β G GᵀE‖² + w β², β = ‖GᵀE‖² / (w + ‖GGᵀE‖²).
pub fn gradient_beta(w: f64, gte_norm2: f64, ggte_norm2: f64) -> f64 {
    let denominator = w + ggte_norm2;
    if denominator > 0.0 {
        gte_norm2 / denominator
    } else {
        0.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::constrained::Limit;
    use crate::lifted::Method;

    #[test]
    fn eq28_picks_the_extreme_by_sign() {
        // sign(−Φ) = +1 → −λ_min; sign(−Φ) = −1 → −λ_max.
        assert_eq!(adaptive_f(3.0, -2.0, -1.0).unwrap(), 2.0);
        assert_eq!(adaptive_f(3.0, -2.0, 1.0).unwrap(), -3.0);
        assert!(adaptive_f(3.0, -2.0, 0.0).is_err());
        assert!(adaptive_f(3.0, 0.0, -1.0).is_err()); // F = −λ_min = 0
        assert!(adaptive_f(0.0, -1.0, 1.0).is_err()); // F = −λ_max = 0
        assert!(adaptive_f(-1.0, 1.0, 1.0).is_err()); // λ_min > λ_max
    }

    #[test]
    fn a_chunked_runner_plans_with_the_chunked_products_within_rounding() {
        // Owens–Feng (G E_j), gradient POILC (Gᵀ E_j, G Gᵀ E_j) and, on the SISO plants,
        // GradientILC with a zero-phase Q (Gᵀ E_j and Q's two passes chunked) at N = 1500 on
        // random stable SISO and 2×2 plants: after `chunk` the step and the next input agree
        // with the sequential runner's within rounding, and differ from them in their last bits
        // somewhere (the chunked products did run).
        let q = crate::filters::Filter::transfer_function("Q", &[0.1], &[1.0, -0.9]).unwrap();
        let gradient_q = LawKind::Filtered {
            learning: Learning::Gradient { step: 0.05 },
            q: Some(q),
            q_mode: crate::filters::FilterMode::ZeroPhase,
        };
        let laws = [
            Law::new(LawKind::OwensFeng { w: 0.3 }, None).unwrap(),
            Law::new(LawKind::Gradient { w: 0.3 }, None).unwrap(),
            Law::new(gradient_q, None).unwrap(),
        ];
        let mut differs = 0;
        for seed in 0..6u64 {
            let plant = if seed % 2 == 0 {
                crate::plant::random_stable_plant(1 + seed as usize % 4, seed, 0.3)
            } else {
                crate::plant::random_stable_mimo(2 + seed as usize % 3, 2, 2, seed, true)
            };
            let n = 1500;
            let model = LiftedOperator::from_plant(&plant, n).unwrap();
            let rows = model.rows();
            let e: Vec<f64> = (0..rows).map(|i| (i as f64 * 0.011).sin() + 0.3).collect();
            let u: Vec<f64> = (0..rows).map(|i| 0.2 * (i as f64 * 0.004).cos()).collect();
            let e2 = e.iter().map(|v| v * v).sum();
            for law in &laws {
                if LawRunner::new(law, &model).is_err() {
                    assert!(plant.inputs() > 1, "seed {seed}: refused on one input and one output");
                    continue; // a Q filter on several channels
                }
                let plan = |chunked: bool| {
                    let mut runner = LawRunner::new(law, &model).unwrap();
                    if chunked {
                        runner.chunk();
                    }
                    let mut next = vec![0.0; rows];
                    let Step::Updated(record) = runner.step(&model, &u, &e, &e, e2, &mut next) else { panic!() };
                    (record.beta.unwrap(), next)
                };
                let ((beta, next), (beta_c, next_c)) = (plan(false), plan(true));
                let case = format!("{} seed {seed}", law.kind.name());
                assert!((beta - beta_c).abs() <= 1e-12 * beta.abs(), "{case}: β {beta} against {beta_c}");
                let scale = next.iter().fold(0.0f64, |m, v| m.max(v.abs()));
                for (a, b) in next.iter().zip(&next_c) {
                    assert!((a - b).abs() <= 1e-12 * scale, "{case}: {a} against {b}");
                }
                differs += usize::from(beta.to_bits() != beta_c.to_bits());
            }
        }
        assert!(differs > 0, "the chunked runner's products were the sequential ones bit for bit");
    }

    #[test]
    fn scalar_plant_gains_are_closed_form() {
        // G = g I: E_jᵀ G E_j = g‖E‖², ‖GE‖² = g²‖E‖².
        let g = 0.5;
        let n = 4;
        let mut markov = vec![0.0; n];
        markov[0] = g;
        let model = LiftedOperator::from_markov(&markov, Method::Dense).unwrap();
        let e = [1.0, -2.0, 0.5, 3.0];
        let e2: f64 = e.iter().map(|v| v * v).sum();
        let u = [0.0; 4];
        let mut next = [0.0; 4];
        let w = 0.7;
        let law = Law::new(LawKind::OwensFeng { w }, None).unwrap();
        let mut r = LawRunner::new(&law, &model).unwrap();
        let Step::Updated(rec) = r.step(&model, &u, &e, &e, e2, &mut next) else { panic!() };
        let beta = g * e2 / (w + g * g * e2);
        assert!((rec.beta.unwrap() - beta).abs() < 1e-15);
        for i in 0..n {
            assert!((next[i] - beta * e[i]).abs() < 1e-15);
        }
        // Adaptive, default F_0 = −λ_max = −2g, S² = g².
        let constants = PlantConstants::new(g * g, 2.0 * g, 2.0 * g).unwrap();
        let law = Law::new(
            LawKind::Adaptive { w, psi: Psi::Norm, f0: InitialF::MinusLambdaMax, f_sign: FSign::Printed, constants },
            Some(0.1),
        )
        .unwrap();
        let mut r = LawRunner::new(&law, &model).unwrap();
        let Step::Updated(rec) = r.step(&model, &u, &e, &e, e2, &mut next) else { panic!() };
        let f0 = -2.0 * g;
        let beta = -(e2 * f0) / (2.0 * (w + e2 * g * g));
        assert!((rec.beta.unwrap() - beta).abs() < 1e-15);
        let rho2 = 1.0 + g * g * beta * beta + f0 * beta;
        assert!((rec.rho_squared.unwrap() - rho2).abs() < 1e-15);
        // For G = gI the bound of eq. 35 is exact: ρ² = (1 − βg)².
        assert!((rho2 - (1.0 - beta * g).powi(2)).abs() < 1e-15);
        // eq. 43 equals eq. 26 at the optimum for Ψ = ‖E‖²S².
        let j43 = e2 - f0 * f0 * e2 * e2 / (4.0 * (w + e2 * g * g));
        assert!((rec.cost.unwrap() - j43).abs() < 1e-12);
        assert_eq!(r.f_current(), -2.0 * g); // eq. 28 with sign(−Φ) = +1 → −λ_min
        assert!(next.iter().all(|v| v.abs() <= 0.1)); // projection
    }

    #[test]
    fn weighted_gradient_step_is_w4_on_a_scalar_plant() {
        // G = g I: g_t = R⁻¹ Gᵀ Q e = g q_t e_t / r_t, β = Σ r_t g_t² / (w + Σ q_t g² g_t²) (W4).
        let (g, w, n) = (0.5, 0.3, 4);
        let mut markov = vec![0.0; n];
        markov[0] = g;
        let model = LiftedOperator::from_markov(&markov, Method::Dense).unwrap();
        let (q, r) = (vec![0.0, 1.0, 2.0, 0.5], vec![1.0, 0.5, 2.0, 4.0]);
        let e = [1.0, -2.0, 0.5, 3.0];
        let weights =
            SampleWeights { error: Some(Limit::PerSample(q.clone())), change: Some(Limit::PerSample(r.clone())) };
        let law = Law::new(LawKind::Gradient { w }, None).unwrap().with_weights(weights.clone()).unwrap();
        let mut runner = LawRunner::new(&law, &model).unwrap();
        let mut next = [0.0; 4];
        let Step::Updated(rec) = runner.step(&model, &[0.0; 4], &e, &e, dot(&e, &e), &mut next) else { panic!() };
        let dir: Vec<f64> = (0..n).map(|t| g * q[t] * e[t] / r[t]).collect();
        let num: f64 = (0..n).map(|t| r[t] * dir[t] * dir[t]).sum();
        let den: f64 = w + (0..n).map(|t| q[t] * g * g * dir[t] * dir[t]).sum::<f64>();
        let beta = num / den;
        assert!((rec.beta.unwrap() - beta).abs() <= 1e-15 * beta);
        for t in 0..n {
            assert!((next[t] - beta * dir[t]).abs() <= 1e-15, "{t}");
        }
        assert_eq!(next[0], 0.0); // Q_0 = 0: the first error does not count
                                  // The fixed-step law: U_1 = β G* E_0.
        let fixed = Law::new(
            LawKind::Filtered { learning: Learning::Gradient { step: 0.7 }, q: None, q_mode: FilterMode::Lead(0) },
            None,
        )
        .unwrap()
        .with_weights(weights.clone())
        .unwrap();
        let mut runner = LawRunner::new(&fixed, &model).unwrap();
        runner.step(&model, &[0.0; 4], &e, &e, dot(&e, &e), &mut next);
        for t in 0..n {
            assert!((next[t] - 0.7 * dir[t]).abs() <= 1e-15, "{t}");
        }
        // Other laws refuse the weights, naming them; a wrong length is named when the law runs.
        let err = Law::new(LawKind::OwensFeng { w }, None).unwrap().with_weights(weights).unwrap_err();
        assert!(err.to_string().starts_with("error_weight:"), "{err}");
        let short = SampleWeights { error: None, change: Some(Limit::PerSample(vec![1.0; 3])) };
        let law = Law::new(LawKind::Gradient { w }, None).unwrap().with_weights(short).unwrap();
        let err = LawRunner::new(&law, &model).err().unwrap();
        assert!(err.to_string().starts_with("change_weight: has 3 entries"), "{err}");
    }

    #[test]
    fn bad_laws_are_refused() {
        assert!(Law::new(LawKind::OwensFeng { w: -1.0 }, None).is_err());
        assert!(Law::new(LawKind::Gradient { w: f64::NAN }, None).is_err());
        assert!(Law::new(LawKind::PType { gain: 1.0 }, Some(0.0)).is_err());
        let constants = PlantConstants { s2: 1.0, lambda_max: 1.0, lambda_min: 0.5 };
        let adaptive = |f0| LawKind::Adaptive { w: 1.0, psi: Psi::Norm, f0, f_sign: FSign::Printed, constants };
        assert!(Law::new(adaptive(InitialF::Value(0.0)), None).is_err());
        assert!(Law::new(adaptive(InitialF::Value(2.0)), None).is_ok());
        assert!(PlantConstants::new(0.0, 1.0, 0.0).is_err());
        assert!(PlantConstants::new(1.0, 0.0, 1.0).is_err());
        // w = input_weight = 0 is refused when the law is made, not only when it runs.
        let inverse_model = Law::new(LawKind::NormOptimal { w: 0.0, input_weight: 0.0 }, None);
        assert!(matches!(inverse_model, Err(Error::Argument { argument, .. }) if argument == "w"));
        assert!(Law::new(LawKind::NormOptimal { w: 0.0, input_weight: 0.1 }, None).is_ok());
    }

    #[test]
    fn ptype_gain_matrix_is_the_formula_on_a_non_square_plant() {
        // u_{j+1}(t) = u_j(t) + Γ e_j(t) for a 2-input, 3-output plant; the scalar laws that add
        // E to U refuse it, naming the model, and a Γ of the wrong shape is named too.
        let plant = crate::plant::random_stable_mimo(3, 2, 3, 6, true);
        let samples = 7;
        let model = LiftedOperator::from_plant(&plant, samples).unwrap();
        let gain: Vec<f64> = (0..6).map(|k| 0.1 * k as f64 - 0.2).collect();
        let law = Law::new(LawKind::PTypeMatrix { gain: gain.clone(), inputs: 2, outputs: 3 }, None).unwrap();
        let mut runner = LawRunner::new(&law, &model).unwrap();
        let u: Vec<f64> = (0..samples * 2).map(|k| (k as f64 * 0.3).sin()).collect();
        let e: Vec<f64> = (0..samples * 3).map(|k| (k as f64 * 0.7).cos()).collect();
        let mut next = vec![0.0; samples * 2];
        let Step::Updated(record) = runner.step(&model, &u, &e, &e, dot(&e, &e), &mut next) else { panic!() };
        assert_eq!(record.beta, None);
        for t in 0..samples {
            for r in 0..2 {
                let expected = u[t * 2 + r] + (0..3).map(|c| gain[r * 3 + c] * e[t * 3 + c]).sum::<f64>();
                assert!((next[t * 2 + r] - expected).abs() <= 1e-15, "({t}, {r})");
            }
        }
        for kind in [LawKind::PType { gain: 0.5 }, LawKind::OwensFeng { w: 1.0 }] {
            let err = LawRunner::new(&Law::new(kind, None).unwrap(), &model).err().unwrap();
            assert!(err.to_string().starts_with("model: has 2 inputs and 3 outputs"), "{err}");
        }
        let wrong = Law::new(LawKind::PTypeMatrix { gain: vec![1.0; 6], inputs: 3, outputs: 2 }, None).unwrap();
        let err = LawRunner::new(&wrong, &model).err().unwrap();
        assert!(err.to_string().starts_with("gain: is 3×2, but the model has 2 inputs and 3 outputs"), "{err}");
        assert!(Law::new(LawKind::PTypeMatrix { gain: vec![1.0; 5], inputs: 2, outputs: 3 }, None).is_err());
        // Norm-optimal ILC with weights through the runner is the update of rust/norm_optimal.rs.
        let weights = NormOptimalWeights {
            q: crate::norm_optimal::Weight::Matrix {
                size: 3,
                values: vec![2.0, 0.1, 0.0, 0.1, 1.0, 0.0, 0.0, 0.0, 0.5],
            },
            r: crate::norm_optimal::Weight::ScalarPerSample(vec![0.3; samples]),
            input_weight: 0.0,
        };
        let law = Law::new(LawKind::NormOptimalWeighted { weights: weights.clone() }, None).unwrap();
        let mut runner = LawRunner::new(&law, &model).unwrap();
        runner.step(&model, &u, &e, &e, dot(&e, &e), &mut next);
        let mut expected = u.clone();
        NormOptimalUpdate::with_weights(model.realization().unwrap(), samples, &weights)
            .unwrap()
            .update(&mut expected, &e);
        assert_eq!(next, expected);
    }
}
