//! Model-free (experiment-based) ILC: the gradient Gᵀ E_j and the plant's response G p to a
//! search direction are measured on the plant by extra experiments, never computed from a model.
//!
//! With g_j = Gᵀ E_j measured by (G2) of [`super::gradient`] (the time reversal of the plant's
//! zero-state response to the time-reversed error), each update is one of
//!
//! ```text
//! gradient, fixed step β:   U_{j+1} = U_j + β g_j                          1 experiment  (M1)
//! gradient, optimal step:   q = G g_j,  α = ‖g_j‖² / ‖q‖²,                                (M2)
//!                           U_{j+1} = U_j + α g_j                          2 experiments
//! conjugate gradient:       p_j = g_j + γ_j p_{j−1},  γ_j = ‖g_j‖² / ‖g_{j−1}‖²  (p_0 = g_0),
//!                           q = G p_j,  α = ⟨g_j, p_j⟩ / ‖q‖²,                          (M3)
//!                           U_{j+1} = U_j + α p_j                          2 experiments
//! ```
//!
//! (M2) is the exact line search of ½‖E‖² along g_j, so ‖E_{j+1}‖ ≤ ‖E_j‖ for the plant the
//! experiments run on; with a fixed step (M1) that holds for 0 < β < 2/‖G‖². (M3) is the
//! conjugate-gradient method on the normal equations GᵀG U = Gᵀ (r − d) (CGLS; Hestenes &
//! Stiefel 1952 with Fletcher–Reeves' γ), the conjugate-gradient ILC of Owens, Chu & Songjun,
//! "Parameter-optimal iterative learning control using polynomial representations of the
//! inverse plant" / Owens & Hätönen, "Iterative learning control — an optimization paradigm",
//! Annual Reviews in Control 29(1), 2005: on an LTI plant it reaches the least-squares input in
//! at most N updates in exact arithmetic, far sooner than the gradient law when G is
//! ill-conditioned. α uses ⟨g_j, p_j⟩ (equal to ‖g_j‖² in exact arithmetic) so that the step
//! stays a descent step when conjugacy is lost to rounding.
//!
//! # What the experiments assume
//!
//! Each experiment starts from the same initial state as the trials (repeatable initial state)
//! and its free response d (eq. 12) is removed by difference: the experiment applies U_j + δ
//! and its measured output minus the trial's Y_j is y(u_j + δ) − y(u_j) = G δ for a linear
//! plant, whatever d is. That zero-state response is what [`ModelFreeState::step`] asks
//! `experiment` for; the hardware [`crate::trials::Learner`] asks for U_j + δ and subtracts the
//! Y_j it was given. (G2) needs G lower-triangular Toeplitz, i.e. a time-invariant
//! single-input single-output plant. An update costs one trial and 1 (M1) or 2 (M2, M3)
//! experiments, in this order:
//!
//! ```text
//! trial      input U_j            measures Y_j,            E_j = r − Y_j
//! adjoint    input U_j + R Q E_j  measures Y_adj,          g_j = R⁻¹ · rev(Y_adj − Y_j)     (M4)
//! step       input U_j + p_j      measures Y_step,         q = Y_step − Y_j      (M2, M3 only)
//! ```
//!
//! # What noise does
//!
//! With a measurement noise Q_j on the trial and its own draw Q_{j,a}, Q_{j,s} on the adjoint
//! and step experiments of update j ([`crate::noise::MeasurementNoise::for_experiment`]), the
//! measured responses are
//!
//! ```text
//! g_j = R⁻¹ · rev(G R Q E_j + Q_{j,a} − Q_j)  = Gᵀ Q E_j + R⁻¹ rev(Q_{j,a} − Q_j),
//! q   = G p_j + Q_{j,s} − Q_j,                                                        (M5)
//! ```
//!
//! so the gradient carries the reversed, unfiltered noise difference, and for a zero-mean
//! noise of variance σ² per sample, independent between runs, E‖q‖² = ‖G p_j‖² + 2σ²N (the
//! difference of two independent draws has variance 2σ²): the optimal step's denominator is
//! biased upward by 2σ²N (with the Q weight: 2σ² Σ Q_t), α shrinks and the steps of (M2), (M3)
//! lose their guarantee of a monotone error. A noise that repeats every run (`FixedNoise`,
//! Gaussian with `same_every_trial`, a sinusoid with `phase_step = 0`) cancels exactly in both
//! differences.
//!
//! With experiments on the model instead of the plant the iterates are those of the model-based
//! twins: (M1) is `GradientILC(β)`, (M2) is `GradientPOILC(w = 0)`.
//!
//! With an error weight Q and a change weight R ([`super::weights`]) the measured direction is
//! g_j = R⁻¹ · rev(G · rev(Q E_j)) (W5) and the norms and inner products of (M2), (M3) are the
//! weighted ones (W6): ‖g‖²_R, ‖G p‖²_Q, ⟨g, p⟩_R.

use crate::error::{Error, Result};

use super::weights::WeightedNorms;

/// The search of a model-free update: (M1)/(M2) or (M3).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ModelFreeMethod {
    /// The gradient g_j = Gᵀ E_j, with a fixed or the optimal step.
    Gradient,
    /// The conjugate direction p_j of (M3).
    ConjugateGradient,
}

/// The state a model-free law carries between trials (the previous direction and ‖g‖² of
/// (M3)) and its scratch, for a horizon of `dim` samples. A step allocates nothing.
#[derive(Debug, Clone)]
pub struct ModelFreeState {
    step: Option<f64>,
    method: ModelFreeMethod,
    g: Vec<f64>,
    p: Vec<f64>,
    q: Vec<f64>,
    scratch: Vec<f64>,
    previous_g2: Option<f64>,
    /// The weights of (W5)–(W6) (identity by default).
    weights: WeightedNorms,
    /// Q E_j when an error weight is given.
    weighted_error: Vec<f64>,
}

/// What one model-free update did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ModelFreeStep {
    /// β of (M1) or α of (M2)/(M3).
    pub step: f64,
    /// Plant experiments the update cost (besides the trial itself): 1 or 2.
    pub experiments: u32,
}

impl ModelFreeState {
    /// Checks the parameters of [`ModelFreeState::new`] without building a state: a fixed step
    /// (M1, gradient only) finite and > 0, named `step`; the conjugate-gradient method computes
    /// its own step.
    pub fn check(step: Option<f64>, method: ModelFreeMethod) -> Result<()> {
        if let Some(s) = step {
            if !(s.is_finite() && s > 0.0) {
                return Err(Error::argument("step", format!("must be finite and > 0, got {s}")));
            }
            if method == ModelFreeMethod::ConjugateGradient {
                return Err(Error::argument(
                    "step",
                    "the conjugate-gradient method chooses its own step (α of its line search); give \
                     step=None",
                ));
            }
        }
        Ok(())
    }

    /// A fixed step (M1, gradient only) or `None` for the optimal step (M2/M3), checked by
    /// [`ModelFreeState::check`], over `dim` samples.
    pub fn new(step: Option<f64>, method: ModelFreeMethod, dim: usize) -> Result<Self> {
        Self::check(step, method)?;
        let q_len = if step.is_some() { 0 } else { dim };
        let p_len = if method == ModelFreeMethod::ConjugateGradient { dim } else { 0 };
        Ok(ModelFreeState {
            step,
            method,
            g: vec![0.0; dim],
            p: vec![0.0; p_len],
            q: vec![0.0; q_len],
            scratch: vec![0.0; dim],
            previous_g2: None,
            weights: WeightedNorms::identity(1, 1),
            weighted_error: Vec::new(),
        })
    }

    /// The state with the error and change weights of (W5)–(W6).
    pub fn with_weights(mut self, weights: WeightedNorms) -> Self {
        if weights.has_error_weight() {
            self.weighted_error = vec![0.0; self.g.len()];
        }
        self.weights = weights;
        self
    }

    /// Writes U_{j+1} into `u_next` from U_j = `u` and E_j = `e` by (M1)–(M3), with
    /// `experiment(δ, out)` writing the plant's measured zero-state response G δ. `None` when a
    /// quantity is not finite or the line search is undefined (‖q‖ = 0 with g ≠ 0 cannot happen
    /// for a nonsingular G; g = 0 gives a zero step). The experiments in turn:
    /// [`Self::adjoint_input`], [`Self::take_adjoint`], [`Self::take_step`], [`Self::finish`]
    /// (what the hardware [`crate::trials::Learner`] calls between measurements).
    pub fn step(
        &mut self,
        mut experiment: impl FnMut(&[f64], &mut [f64]),
        u: &[f64],
        e: &[f64],
        u_next: &mut [f64],
    ) -> Option<ModelFreeStep> {
        let mut response = std::mem::take(&mut self.g);
        experiment(self.adjoint_input(e), &mut response); // (G2), (W5)
        let after = self.take_adjoint_owned(response)?;
        let step = match after {
            AfterAdjoint::Done(beta) => beta,
            AfterAdjoint::StepExperiment => {
                let mut q = std::mem::take(&mut self.q);
                experiment(self.direction(), &mut q);
                self.q = q;
                self.take_step_response()?
            }
        };
        self.finish(u, step, u_next);
        Some(ModelFreeStep { step, experiments: self.experiments() })
    }

    /// Plant experiments an update costs besides the trial: 1 with a fixed step (M1), else 2.
    pub fn experiments(&self) -> u32 {
        if self.step.is_some() {
            1
        } else {
            2
        }
    }

    /// The adjoint experiment's δ = R (Q E_j) of (G2)/(W5) for E_j = `e` (in the state's
    /// scratch): the plant's zero-state response to it, reversed, is Gᵀ Q E_j.
    pub fn adjoint_input(&mut self, e: &[f64]) -> &[f64] {
        let weighted = self.weights.weigh_error(e, &mut self.weighted_error);
        self.scratch.iter_mut().zip(weighted.iter().rev()).for_each(|(s, v)| *s = *v);
        &self.scratch
    }

    /// Takes the measured zero-state response G δ of the adjoint experiment (δ from
    /// [`Self::adjoint_input`]): g_j = R⁻¹ · rev(response) (G2, W5). With a fixed step (M1) the
    /// update is then complete ([`AfterAdjoint::Done`]); else the step experiment on
    /// [`Self::direction`] follows (for (M3) p_j is formed here). `None` when ‖g_j‖ is not finite
    /// (the state is then unchanged).
    pub fn take_adjoint(&mut self, response: &[f64]) -> Option<AfterAdjoint> {
        let mut g = std::mem::take(&mut self.g);
        g.copy_from_slice(response);
        self.take_adjoint_owned(g)
    }

    fn take_adjoint_owned(&mut self, mut g: Vec<f64>) -> Option<AfterAdjoint> {
        g.reverse();
        self.weights.unweigh_change(&mut g);
        let g2 = self.weights.change_dot(&g, &g);
        self.g = g;
        if !g2.is_finite() {
            self.g.fill(0.0); // nothing non-finite kept (a saved learner holds g)
            return None;
        }
        if let Some(beta) = self.step {
            return Some(AfterAdjoint::Done(beta)); // (M1)
        }
        if self.method == ModelFreeMethod::ConjugateGradient {
            let gamma = match self.previous_g2 {
                Some(previous) if previous > 0.0 => g2 / previous,
                _ => 0.0,
            };
            self.p.iter_mut().zip(&self.g).for_each(|(p, g)| *p = g + gamma * *p); // (M3)
            self.previous_g2 = Some(g2);
        }
        Some(AfterAdjoint::StepExperiment)
    }

    /// The search direction of the coming step: g_j (M1, M2) or p_j (M3).
    pub fn direction(&self) -> &[f64] {
        match self.method {
            ModelFreeMethod::Gradient => &self.g,
            ModelFreeMethod::ConjugateGradient => &self.p,
        }
    }

    /// Takes the measured zero-state response q = G p of the step experiment (p =
    /// [`Self::direction`]) and returns α of (M2)/(M3); `None` when α is not finite (the state is
    /// then unchanged).
    pub fn take_step(&mut self, response: &[f64]) -> Option<f64> {
        self.q.copy_from_slice(response);
        self.take_step_response()
    }

    fn take_step_response(&mut self) -> Option<f64> {
        let q2 = self.weights.error_norm2(&self.q);
        let gp = self.weights.change_dot(&self.g, self.direction());
        let alpha = if q2 > 0.0 { gp / q2 } else { 0.0 };
        alpha.is_finite().then_some(alpha)
    }

    /// U_{j+1} = U_j + `step` · direction into `u_next` (M1–M3).
    pub fn finish(&self, u: &[f64], step: f64, u_next: &mut [f64]) {
        axpy(u, step, self.direction(), u_next);
    }

    /// What the state carries into the coming experiment, for a saved learner: g_j (the last
    /// measured gradient), p_j (M3; empty otherwise) and ‖g_{j−1}‖² (M3; `None` before the
    /// first update).
    pub fn saved(&self) -> (&[f64], &[f64], Option<f64>) {
        (&self.g, &self.p, self.previous_g2)
    }

    /// Restores what [`Self::saved`] returned (lengths checked, named `state.mf_gradient` and
    /// `state.mf_direction`).
    pub fn restore(&mut self, g: &[f64], p: &[f64], previous_g2: Option<f64>) -> Result<()> {
        for (name, saved, own) in [("state.mf_gradient", g, self.g.len()), ("state.mf_direction", p, self.p.len())] {
            if saved.len() != own {
                return Err(Error::argument(name, format!("has {} entries, expected {own}", saved.len())));
            }
            crate::error::ensure_finite(name, saved)?;
        }
        if let Some(v) = previous_g2 {
            if !(v.is_finite() && v >= 0.0) {
                return Err(Error::argument("state.mf_previous_g2", format!("must be finite and ≥ 0, got {v}")));
            }
        }
        self.g.copy_from_slice(g);
        self.p.copy_from_slice(p);
        self.previous_g2 = previous_g2;
        Ok(())
    }
}

/// What follows the adjoint experiment of a model-free update ([`ModelFreeState::take_adjoint`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum AfterAdjoint {
    /// The fixed step β of (M1): the update is complete ([`ModelFreeState::finish`]).
    Done(f64),
    /// The optimal step (M2, M3) needs the step experiment on [`ModelFreeState::direction`].
    StepExperiment,
}

fn axpy(u: &[f64], a: f64, d: &[f64], out: &mut [f64]) {
    out.iter_mut().zip(u).zip(d).for_each(|((o, ui), di)| *o = ui + a * di);
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lifted::{LiftedOperator, LinearOperator};
    use crate::plant::random_stable_plant;

    /// CG on an LTI plant with the plant as the experiment reaches the least-squares input of
    /// GᵀG U = Gᵀ r in at most N updates (exact arithmetic; here to rounding at small N).
    #[test]
    fn conjugate_gradient_solves_the_normal_equations_in_n_steps() {
        let plant = random_stable_plant(3, 11, 0.0);
        let n = 8;
        let g = LiftedOperator::from_plant(&plant, n).unwrap();
        let r: Vec<f64> = (0..n).map(|k| (k as f64 * 0.7).sin() + 0.3).collect();
        let mut state = ModelFreeState::new(None, ModelFreeMethod::ConjugateGradient, n).unwrap();
        let mut u = vec![0.0; n];
        let mut next = vec![0.0; n];
        let mut y = vec![0.0; n];
        for _ in 0..n {
            g.apply(&u, &mut y);
            let e: Vec<f64> = r.iter().zip(&y).map(|(a, b)| a - b).collect();
            let step = state.step(|x, out| g.apply(x, out), &u, &e, &mut next).unwrap();
            assert_eq!(step.experiments, 2);
            std::mem::swap(&mut u, &mut next);
        }
        g.apply(&u, &mut y);
        let e: Vec<f64> = r.iter().zip(&y).map(|(a, b)| a - b).collect();
        let mut gte = vec![0.0; n];
        g.apply_transpose(&e, &mut gte);
        let residual = gte.iter().map(|v| v * v).sum::<f64>().sqrt();
        let scale = r.iter().map(|v| v * v).sum::<f64>().sqrt();
        assert!(residual <= 1e-8 * scale, "Gᵀ e = {residual:e} after N steps");
    }

    #[test]
    fn bad_steps_are_named() {
        for step in [0.0, -1.0, f64::NAN] {
            let err = ModelFreeState::new(Some(step), ModelFreeMethod::Gradient, 4).unwrap_err();
            assert!(err.to_string().starts_with("step:"), "{err}");
        }
        let err = ModelFreeState::new(Some(0.1), ModelFreeMethod::ConjugateGradient, 4).unwrap_err();
        assert!(err.to_string().starts_with("step:"), "{err}");
    }
}
