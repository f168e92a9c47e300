//! A structured primal-dual interior-point method for (C3): Mehrotra's predictor–corrector with
//! every Newton step solved by a Riccati recursion in O(N (n+1)³), after Rao, Wright & Rawlings,
//! "Application of interior-point methods to model predictive control", JOTA 99(3), 1998.
//!
//! # Stage-wise form
//!
//! The rate limits couple Δ_t and Δ_{t−1}, so the state is augmented by the previous change:
//! x_t = [s(t); Δ_{t−1}] ∈ ℝⁿ⁺¹, x_0 = 0 (s(0) = 0, Δ_{−1} = 0, and no rate limit at t = 0),
//! and the stage variable is w_t = [x_t; v_t] with v_t = Δ_t:
//!
//! ```text
//! x_{t+1} = Ā x_t + B̄ v_t,    Ā = [A 0; 0 0],  B̄ = [B; 1],    z_t = c̄ᵀ w_t,  c̄ = [C_l; 0; D_l]   (R1)
//! ```
//!
//! Every limit row of (C3) is ± one of three stage functions, a_iᵀ w = ±ē_kᵀ w_t:
//!
//! ```text
//! ē_v = e_v (the input: u_min, u_max),  ē_r = e_v − e_{x,n} (the rate at stage t = k+1 of
//! du_max(k): v_t − x_t[n] = Δ_{k+1} − Δ_k),  ē_y = c̄ (the output: y_min, y_max).          (R2)
//! ```
//!
//! With slacks s_i ≥ 0 and multipliers λ_i ≥ 0 of the rows a_iᵀ w + s_i = b_i (b of (C3)),
//! the stage cost of ½ J is ½ (R_t + q) v_t² + ½ Q_t z_t² + c_{Δ,t} v_t + c_{z,t} z_t (c of (C3)), and
//! the Lagrangian's gradient in w_t, the dynamics (R1) aside, is Σ_k γ_{k,t} ē_k with
//!
//! ```text
//! γ_{v,t} = (R_t + q) v_t + c_{Δ,t} + Σ_{i→(v,t)} ±λ_i,   γ_{r,t} = Σ_{i→(r,t)} ±λ_i,
//! γ_{y,t} = Q_t z_t + c_{z,t} + Σ_{i→(y,t)} ±λ_i.                                           (R3)
//! ```
//!
//! The iterates keep (R1) exactly (v is the only primal unknown; x and z follow from it), so
//! the dual residual is the gradient in Δ through the dynamics, computed with the adjoint Gᵀ of
//! [`LiftedRealization::apply_transpose`], and the primal residual is that of the rows:
//!
//! ```text
//! r_d,t = γ_{v,t} + γ_{r,t} − γ_{r,t+1} + (Gᵀ γ_y)_t,      r_p,i = a_iᵀ w + s_i − b_i.     (R4)
//! ```
//!
//! # The Newton step is an LQ problem
//!
//! Newton's method on r_d = 0, r_p = 0, s_i λ_i = μ_i gives Δs_i = −r_p,i − a_iᵀ Δw and
//! Δλ_i = (−r_c,i − λ_i Δs_i) / s_i, with r_c,i = s_i λ_i − μ_i, and leaves for Δw the
//! equality-constrained LQ problem (Δx_0 = 0, Δx_{t+1} = Ā Δx_t + B̄ Δv_t)
//!
//! ```text
//! minimise Σ_t ½ Δw_tᵀ H_t Δw_t + g_tᵀ Δw_t,
//! H_t = (R_t + q + δ_{v,t}) ē_v ē_vᵀ + δ_{r,t} ē_r ē_rᵀ + (Q_t + δ_{y,t}) c̄ c̄ᵀ,
//! g_t = Σ_k (γ_{k,t} + Σ_{i→(k,t)} ±(λ_i r_p,i − r_c,i) / s_i) ē_k,
//! δ_{k,t} = Σ_{i→(k,t)} λ_i / s_i                                                         (R5)
//! ```
//!
//! (the barrier Hessian diag(λ/s) of the rows mapped through (R2)). With H_t split as
//! [H_xx H_xv; H_vx H_vv] and g_t as [g_x; g_v], its solution is the Riccati recursion,
//! P_N = 0, p_N = 0, backwards
//!
//! ```text
//! Q_uu = H_vv + B̄ᵀ P_{t+1} B̄,   Q_ux = H_vx + B̄ᵀ P_{t+1} Ā,   K_t = −Q_uu⁻¹ Q_ux,
//! P_t = H_xx + Āᵀ P_{t+1} Ā + Q_uxᵀ K_t,                                                   (R6)
//! q_u = g_v + B̄ᵀ p_{t+1},   k_t = −Q_uu⁻¹ q_u,   p_t = g_x + Āᵀ p_{t+1} + K_tᵀ q_u,            (R7)
//! ```
//!
//! then forwards Δv_t = K_t Δx_t + k_t, Δz_t = c̄ᵀ Δw_t, Δx_{t+1} = Ā Δx_t + B̄ Δv_t. As Q_uu is at
//! least R_t + q, which is positive, every step is defined. (R6) depends on the iterate only through δ, so the predictor
//! and the corrector share it; each costs one pass of (R7) and the forward pass.
//!
//! # Mehrotra's predictor–corrector
//!
//! Each iteration solves (R5) twice: the affine step (μ_i = 0), its step length α_aff to the
//! boundary of s, λ ≥ 0 and μ_aff = (s + α_aff Δs)ᵀ(λ + α_aff Δλ) / m, then the corrected step
//! with μ_i = σ μ − Δs_aff,i Δλ_aff,i, σ = (μ_aff / μ)³, μ = sᵀλ / m (m limit rows). One step
//! length α = min(1, τ α_max), τ = [`STEP_FRACTION`], moves v, z, s and λ. Start: v = 0 (so
//! x = z = 0), s_i = max(b_i, 1), λ_i = 1 / s_i: an infeasible start where u_j or Y_j violates a
//! limit (b_i < 0), with r_p,i = s_i − b_i. Stop when ‖r_p‖∞ ≤ ε_f, ‖r_d‖∞ ≤ ε_d · scale
//! and sᵀλ ≤ ε_g max(1, |½ J / σ²|) (ε_f = [`super::FEASIBILITY_TOLERANCE`], ε_d =
//! [`IPM_DUAL_TOLERANCE`], ε_g = [`IPM_GAP_TOLERANCE`], in the scaled variables of the module
//! docs; the scale is that of the terms of r_d), or return the best iterate that met the looser
//! [`ACCEPTABLE_DUAL`] / [`ACCEPTABLE_GAP`] when rounding stops the progress first.
//!
//! # Polishing on the active set
//!
//! An interior-point answer is accurate only to its tolerances: a direction of small curvature
//! (R_t small, an error weight Q_t = 0 on a run-in window) moves Δ by much more than the gap.
//! The answer is therefore polished, after Osqp's solution polishing: the rows with λ_i > s_i
//! are taken as the active set 𝒜, and the QP with those rows as equalities is solved by the
//! method of multipliers, ρ = [`POLISH_PENALTY`] times the largest stage weight,
//!
//! ```text
//! v ← argmin ½ J(v) + Σ_{i∈𝒜} (y_i r_i(v) + ½ ρ r_i(v)²),   y_i ← y_i + ρ r_i(v),
//! r_i(v) = a_iᵀ w − b_i,   y_i = λ_i at the start, y_i = 0 off 𝒜                      (R8)
//! ```
//!
//! The minimiser is one step (R5)–(R7) with δ = ρ on the rows of 𝒜 and the gradient of the
//! augmented Lagrangian for g, the gains (R6) factored once. The polished point replaces the
//! interior-point answer when it meets the KKT conditions of (C3): the dual residual (R4)
//! within the interior-point method's own [`IPM_DUAL_TOLERANCE`] of its scale, every row
//! within its limit (to [`super::FEASIBILITY_TOLERANCE`]), every y_i ≥ 0 (complementarity then
//! holds exactly). When the guess of 𝒜 was wrong, the rows with y_i < 0 leave it and the rows
//! the polished point violates join it, and the polish runs again from the interior-point
//! answer, up to [`POLISH_ROUNDS`] rounds; if none is accepted the interior-point answer stands.
//!
//! # When it does not converge
//!
//! The method has no certificate of infeasibility. It gives up — and [`super::ConstrainedUpdate`]
//! hands the trial to Clarabel, which certifies infeasibility or solves it — when any of:
//! [`IPM_MAX_ITERATIONS`] iterations pass; a step length falls below [`STALL_STEP`]; a multiplier
//! exceeds [`DIVERGENCE`] (an infeasible problem drives λ to infinity along its Farkas ray);
//! a number is not finite.

use super::spec::Expanded;
use super::{Layout, LimitKind};
use crate::error::{try_zeros, Result};
use crate::plant::LiftedRealization;

/// Iterations before the method gives up (the QPs of the tests and benchmarks take 10–40).
pub const IPM_MAX_ITERATIONS: u32 = 80;

/// ε_g of the stopping test: the total complementarity sᵀλ relative to max(1, |½ J / σ²|).
/// Tighter than this the slacks of the active limits approach the rounding of b − a_iᵀ w, and
/// the multipliers' steps (which divide by the slacks) lose their accuracy.
pub const IPM_GAP_TOLERANCE: f64 = 1e-12;

/// ε_d of the stopping test: ‖r_d‖∞ relative to the scale of its terms (see `dual_scale`).
pub const IPM_DUAL_TOLERANCE: f64 = 1e-9;

/// The acceptable tolerances: an iterate with ‖r_p‖∞ ≤ ε_f, ‖r_d‖∞ ≤ this times its scale and
/// sᵀλ ≤ [`ACCEPTABLE_GAP`] max(1, |½ J / σ²|) is kept, and returned when the full tolerances
/// are not reached (the dual residual grows [`DUAL_GROWTH`]-fold over it, or the method gives
/// up). Near the solution the barrier curvature λ_i / s_i of the active limits reaches
/// 1e10–1e14 and the Riccati recursion (R6) loses digits to cancellation (P_t = H_xx + … −
/// Q_uu K_tᵀK_t), which shows as a dual residual that grows again.
pub const ACCEPTABLE_DUAL: f64 = 1e-8;

/// See [`ACCEPTABLE_DUAL`].
pub const ACCEPTABLE_GAP: f64 = 1e-10;

/// See [`ACCEPTABLE_DUAL`].
pub const DUAL_GROWTH: f64 = 100.0;

/// τ: the share of the step to the boundary of s, λ ≥ 0 that is taken.
pub const STEP_FRACTION: f64 = 0.99;

/// A primal residual r_p,i within this many units of rounding of |a_iᵀ w| + s_i + |b_i| is
/// taken as 0. It is the rounding of the sum, not an infeasibility, and the step would divide
/// it by the slack (Δλ_i ∋ λ_i r_p,i / s_i): near the solution, where the slacks of the active
/// limits are ~1e−14, that noise swamped the multipliers.
pub const ROUNDING_UNITS: f64 = 16.0;

/// ρ of the polish (R8), relative to the largest stage weight (R_t + q, Q_t): the multipliers'
/// error shrinks by about the ratio of the weights to ρ per iteration, while the update
/// y ← y + ρ r_i turns the rounding of r_i (~1e−16) into a floor of about ρ · 1e−16 on the
/// dual residual (at 1e6 that floor, 1e−10, was above the stopping test's).
pub const POLISH_PENALTY: f64 = 1e4;

/// Iterations of the polish (R8) at most: each is one solve (R7) and one adjoint pass; it
/// stops early at the rounding floor or once the residuals no longer halve (1–4 on the
/// problems of the tests).
pub const POLISH_ITERATIONS: usize = 6;

/// Rounds of the polish (R8): the first on the guess λ_i > s_i, each further one on the active
/// set corrected by the previous round's result.
pub const POLISH_ROUNDS: usize = 3;

/// The polish (R8) stops early once the dual residual (R4) relative to its scale plus the
/// largest relative residual of an active row is within this many units of rounding.
pub const POLISH_ROUNDING: f64 = 64.0;

/// A step length below this is a stall.
pub const STALL_STEP: f64 = 1e-8;

/// A multiplier (scaled variables) above this is taken as divergence.
pub const DIVERGENCE: f64 = 1e13;

/// Which stage function ē_k of (R2) a limit row uses, at which stage, with which sign.
fn stage_row(kind: LimitKind, sample: usize) -> (usize, usize, f64) {
    const V: usize = 0;
    const RATE: usize = 1;
    const Y: usize = 2;
    match kind {
        LimitKind::UMax => (V, sample, 1.0),
        LimitKind::UMin => (V, sample, -1.0),
        LimitKind::DuUp => (RATE, sample + 1, 1.0),
        LimitKind::DuDown => (RATE, sample + 1, -1.0),
        LimitKind::YMax => (Y, sample, 1.0),
        LimitKind::YMin => (Y, sample, -1.0),
    }
}

/// Why the method gave up.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum GaveUp {
    Iterations,
    Stall,
    Divergence,
    NonFinite,
}

/// A converged solve, in the scaled variables.
#[derive(Debug)]
pub struct Converged {
    pub iterations: u32,
    /// Whether the polish (R8) replaced the interior-point answer.
    pub polished: bool,
}

/// The best iterate that met the acceptable tolerances.
#[derive(Debug)]
struct Snapshot {
    relative_dual: f64,
    v: Vec<f64>,
    z: Vec<f64>,
    lambda: Vec<f64>,
}

/// The method's matrices, its row map and its O(N) work space, kept between trials.
#[derive(Debug)]
pub(super) struct StructuredIpm {
    dim: usize,
    /// The dynamics (R1) and the gains (R6).
    lq: Riccati,
    /// Per limit row (in [`Layout`]'s order): its stage function k, stage t and sign of (R2).
    basis: Vec<u8>,
    stage: Vec<u32>,
    sign: Vec<f64>,
    /// Per row: b, s, λ, r_p, and the affine and final steps of s and λ.
    b: Vec<f64>,
    pub s: Vec<f64>,
    pub lambda: Vec<f64>,
    rp: Vec<f64>,
    ds_aff: Vec<f64>,
    dl_aff: Vec<f64>,
    ds: Vec<f64>,
    dl: Vec<f64>,
    /// Per stage: v = Δ and z = G Δ (scaled), the linear cost of (C3), the weights, δ and γ of
    /// (R3)/(R5) (three per stage, k = v, r, y), the steps Δv, Δz.
    pub v: Vec<f64>,
    z: Vec<f64>,
    c_v: Vec<f64>,
    c_z: Vec<f64>,
    weight_v: Vec<f64>,
    weight_y: Vec<f64>,
    delta: Vec<f64>,
    gamma: Vec<f64>,
    g: Vec<f64>,
    dv: Vec<f64>,
    dz: Vec<f64>,
    /// k_t of (R7).
    feed: Vec<f64>,
    /// The best acceptable iterate of the current solve.
    best: Option<Snapshot>,
    /// Scratch for (R4): γ_y and Gᵀ γ_y.
    adjoint_in: Vec<f64>,
    adjoint_out: Vec<f64>,
    /// ‖c̃‖∞ of the current solve (the dual residual's scale).
    c_norm: f64,
    /// The polish (R8): its active set, multipliers y, and the interior-point answer it may
    /// replace (v, z, λ).
    active: Vec<bool>,
    y: Vec<f64>,
    kept_v: Vec<f64>,
    kept_z: Vec<f64>,
    kept_lambda: Vec<f64>,
}

impl StructuredIpm {
    pub fn new(realization: &LiftedRealization, spec: &Expanded, layout: &Layout) -> Result<Self> {
        let (a, b, c, d) = realization.siso_matrices("plant", "ConstrainedILC")?;
        let (n, dim) = (realization.order(), spec.dim);
        let nx = n + 1;
        let mut a_bar = vec![0.0; nx * nx];
        for i in 0..n {
            a_bar[i * nx..i * nx + n].copy_from_slice(&a[i * n..(i + 1) * n]);
        }
        let mut b_bar = b.to_vec();
        b_bar.push(1.0);
        let mut c_bar = c.to_vec();
        c_bar.push(0.0);
        let rows = layout.limit_rows().count();
        let (mut basis, mut stage, mut sign) =
            (Vec::with_capacity(rows), Vec::with_capacity(rows), Vec::with_capacity(rows));
        for (kind, sample) in layout.limit_rows() {
            let (k, t, sg) = stage_row(kind, sample);
            basis.push(k as u8);
            stage.push(t as u32);
            sign.push(sg);
        }
        let zeros = |len: usize| try_zeros("n", len);
        let weight_v = spec.change_weight.iter().map(|r| r + spec.input_weight).collect();
        Ok(StructuredIpm {
            dim,
            lq: Riccati { nx, a_bar, b_bar, c_bar, d, gain: zeros(dim * nx)?, quu: zeros(dim)? },
            basis,
            stage,
            sign,
            b: zeros(rows)?,
            s: zeros(rows)?,
            lambda: zeros(rows)?,
            rp: zeros(rows)?,
            ds_aff: zeros(rows)?,
            dl_aff: zeros(rows)?,
            ds: zeros(rows)?,
            dl: zeros(rows)?,
            v: zeros(dim)?,
            z: zeros(dim)?,
            c_v: zeros(dim)?,
            c_z: zeros(dim)?,
            weight_v,
            weight_y: spec.error_weight.clone(),
            delta: zeros(3 * dim)?,
            gamma: zeros(3 * dim)?,
            g: zeros(3 * dim)?,
            dv: zeros(dim)?,
            dz: zeros(dim)?,
            feed: zeros(dim)?,
            best: None,
            adjoint_in: zeros(dim)?,
            adjoint_out: zeros(dim)?,
            c_norm: 0.0,
            active: vec![false; rows],
            y: zeros(rows)?,
            kept_v: zeros(dim)?,
            kept_z: zeros(dim)?,
            kept_lambda: zeros(rows)?,
        })
    }

    /// ±ē_kᵀ w of row i for the stage values (v, z) of (R2).
    #[inline]
    fn row_value(&self, i: usize, v: &[f64], z: &[f64]) -> f64 {
        let t = self.stage[i] as usize;
        let value = match self.basis[i] {
            0 => v[t],
            1 => v[t] - v[t - 1],
            _ => z[t],
        };
        self.sign[i] * value
    }

    /// Solves (C3) (scaled: c̃ on Δ and z from `layout`'s vector `c`, the limits' b̃ from `b`)
    /// from the start of the module docs, then polishes the answer on its active set (R8);
    /// Δ is left in `self.v`, λ in `self.lambda`.
    pub fn solve(
        &mut self,
        realization: &LiftedRealization,
        layout: &Layout,
        c: &[f64],
        b: &[f64],
    ) -> std::result::Result<Converged, (GaveUp, u32)> {
        let mut converged = self.interior_point(realization, layout, c, b)?;
        converged.polished = self.polish(realization);
        Ok(converged)
    }

    /// The interior-point iterations of [`StructuredIpm::solve`].
    fn interior_point(
        &mut self,
        realization: &LiftedRealization,
        layout: &Layout,
        c: &[f64],
        b: &[f64],
    ) -> std::result::Result<Converged, (GaveUp, u32)> {
        let dim = self.dim;
        for t in 0..dim {
            let (cv, cz) = layout.stage_linear(c, t);
            self.c_v[t] = cv;
            self.c_z[t] = cz;
        }
        self.b.copy_from_slice(&b[layout.equalities()..]);
        let c_norm = self.c_v.iter().chain(&self.c_z).fold(0.0f64, |m, x| m.max(x.abs()));
        self.c_norm = c_norm;
        self.v.fill(0.0);
        self.z.fill(0.0);
        for i in 0..self.b.len() {
            self.s[i] = self.b[i].max(1.0);
            self.lambda[i] = 1.0 / self.s[i];
        }
        let rows = self.b.len();
        self.best = None;
        let mut iterations = 0u32;
        let mut stalls = 0u32;
        loop {
            // Residuals (R3), (R4) at the current iterate.
            self.stage_terms();
            for i in 0..rows {
                let value = self.row_value(i, &self.v, &self.z);
                let residual = value + self.s[i] - self.b[i];
                let rounding = ROUNDING_UNITS * f64::EPSILON * (value.abs() + self.s[i] + self.b[i].abs());
                self.rp[i] = if residual.abs() <= rounding { 0.0 } else { residual };
            }
            let rp_norm = self.rp.iter().fold(0.0f64, |m, x| m.max(x.abs()));
            let rd_norm = self.dual_residual(realization);
            let gap: f64 = self.s.iter().zip(&self.lambda).map(|(s, l)| s * l).sum();
            let objective = self.objective();
            let rd_scale = self.dual_scale(c_norm);
            if !(rp_norm.is_finite() && rd_norm.is_finite() && gap.is_finite()) {
                return self.give_up(GaveUp::NonFinite, iterations);
            }
            if rp_norm <= super::FEASIBILITY_TOLERANCE
                && rd_norm <= IPM_DUAL_TOLERANCE * rd_scale
                && gap <= IPM_GAP_TOLERANCE * objective.abs().max(1.0)
            {
                return Ok(Converged { iterations, polished: false });
            }
            let relative_dual = rd_norm / rd_scale;
            if rp_norm <= super::FEASIBILITY_TOLERANCE
                && relative_dual <= ACCEPTABLE_DUAL
                && gap <= ACCEPTABLE_GAP * objective.abs().max(1.0)
                && self.best.as_ref().map_or(true, |best| relative_dual <= best.relative_dual)
            {
                let best = self.best.get_or_insert_with(|| Snapshot {
                    relative_dual,
                    v: Vec::with_capacity(dim),
                    z: Vec::with_capacity(dim),
                    lambda: Vec::with_capacity(rows),
                });
                best.relative_dual = relative_dual;
                best.v.clone_from(&self.v);
                best.z.clone_from(&self.z);
                best.lambda.clone_from(&self.lambda);
            }
            if self.best.as_ref().is_some_and(|best| relative_dual > DUAL_GROWTH * best.relative_dual.max(f64::EPSILON))
            {
                return self.give_up(GaveUp::Divergence, iterations);
            }
            if iterations >= IPM_MAX_ITERATIONS {
                return self.give_up(GaveUp::Iterations, iterations);
            }
            iterations += 1;
            // (R5)/(R6): the barrier Hessian and the Riccati gains, shared by both steps.
            self.delta.fill(0.0);
            for i in 0..rows {
                let t = self.stage[i] as usize;
                self.delta[3 * t + self.basis[i] as usize] += self.lambda[i] / self.s[i];
            }
            self.factor();
            // Predictor: μ_i = 0.
            let mu = if rows > 0 { gap / rows as f64 } else { 0.0 };
            self.newton_step(|s, l, _| s * l);
            std::mem::swap(&mut self.ds, &mut self.ds_aff);
            std::mem::swap(&mut self.dl, &mut self.dl_aff);
            let alpha_aff = self.step_to_boundary(&self.ds_aff, &self.dl_aff).min(1.0);
            if rows == 0 {
                // No limits: (C3) is the LQ problem itself, solved by the one step.
                self.v.iter_mut().zip(&self.dv).for_each(|(v, d)| *v += d);
                self.z.iter_mut().zip(&self.dz).for_each(|(z, d)| *z += d);
                continue;
            }
            let mu_aff: f64 = (0..rows)
                .map(|i| (self.s[i] + alpha_aff * self.ds_aff[i]) * (self.lambda[i] + alpha_aff * self.dl_aff[i]))
                .sum::<f64>()
                / rows as f64;
            let centring = (mu_aff / mu).powi(3).min(1.0);
            // Corrector: μ_i = σ μ − Δs_aff,i Δλ_aff,i.
            let (ds_aff, dl_aff) = (std::mem::take(&mut self.ds_aff), std::mem::take(&mut self.dl_aff));
            self.newton_step(|s, l, i| s * l + ds_aff[i] * dl_aff[i] - centring * mu);
            self.ds_aff = ds_aff;
            self.dl_aff = dl_aff;
            let alpha = (STEP_FRACTION * self.step_to_boundary(&self.ds, &self.dl)).min(1.0);
            if !alpha.is_finite() {
                return self.give_up(GaveUp::NonFinite, iterations);
            }
            stalls = if alpha < STALL_STEP { stalls + 1 } else { 0 };
            if stalls >= 3 {
                return self.give_up(GaveUp::Stall, iterations);
            }
            self.v.iter_mut().zip(&self.dv).for_each(|(v, d)| *v += alpha * d);
            self.z.iter_mut().zip(&self.dz).for_each(|(z, d)| *z += alpha * d);
            let mut largest = 0.0f64;
            for i in 0..rows {
                self.s[i] += alpha * self.ds[i];
                self.lambda[i] += alpha * self.dl[i];
                largest = largest.max(self.lambda[i]);
            }
            if largest > DIVERGENCE {
                return self.give_up(GaveUp::Divergence, iterations);
            }
        }
    }

    /// The polish (R8) of the interior-point answer in `v`, `z`, `λ`: returns whether it
    /// replaced it (the polished point meets the KKT conditions of (C3) on every row).
    fn polish(&mut self, realization: &LiftedRealization) -> bool {
        let rows = self.b.len();
        if rows == 0 {
            return false;
        }
        self.kept_v.copy_from_slice(&self.v);
        self.kept_z.copy_from_slice(&self.z);
        self.kept_lambda.copy_from_slice(&self.lambda);
        for i in 0..rows {
            self.active[i] = self.lambda[i] > self.s[i];
        }
        for _ in 0..POLISH_ROUNDS {
            let (accepted, changed) = self.polish_on_active_set(realization);
            if accepted {
                self.lambda.iter_mut().for_each(|l| *l = l.max(0.0));
                return true;
            }
            self.v.copy_from_slice(&self.kept_v);
            self.z.copy_from_slice(&self.kept_z);
            self.lambda.copy_from_slice(&self.kept_lambda);
            if !changed {
                break;
            }
        }
        false
    }

    /// One round of (R8) on `self.active`, from the interior-point answer: whether the result
    /// meets the KKT conditions and, when it does not, whether the active set was corrected
    /// (rows with y_i < 0 leave it, rows the result violates join it) for another round.
    fn polish_on_active_set(&mut self, realization: &LiftedRealization) -> (bool, bool) {
        let rows = self.b.len();
        let mut scale = 1.0f64;
        for t in 0..self.dim {
            scale = scale.max(self.weight_v[t]).max(self.weight_y[t]);
        }
        let rho = POLISH_PENALTY * scale;
        self.delta.fill(0.0);
        for i in 0..rows {
            self.y[i] = if self.active[i] { self.kept_lambda[i] } else { 0.0 };
            if self.active[i] {
                let t = self.stage[i] as usize;
                self.delta[3 * t + self.basis[i] as usize] += rho;
            }
        }
        self.factor();
        let (mut rd_norm, mut progress) = (f64::INFINITY, f64::INFINITY);
        for _ in 0..POLISH_ITERATIONS {
            // The exact minimiser of the augmented Lagrangian at y: one Newton step from v.
            self.lambda.copy_from_slice(&self.y);
            self.stage_terms();
            self.g.copy_from_slice(&self.gamma);
            for i in (0..rows).filter(|&i| self.active[i]) {
                let t = self.stage[i] as usize;
                let residual = self.row_value(i, &self.v, &self.z) - self.b[i];
                self.g[3 * t + self.basis[i] as usize] += self.sign[i] * rho * residual;
            }
            self.lq.solve(&self.g, &mut self.feed, &mut self.dv, &mut self.dz);
            self.v.iter_mut().zip(&self.dv).for_each(|(v, d)| *v += d);
            self.z.iter_mut().zip(&self.dz).for_each(|(z, d)| *z += d);
            let mut primal = 0.0f64;
            for i in (0..rows).filter(|&i| self.active[i]) {
                let residual = self.row_value(i, &self.v, &self.z) - self.b[i];
                self.y[i] += rho * residual;
                primal = primal.max(residual.abs() / (1.0 + self.b[i].abs()));
            }
            self.lambda.copy_from_slice(&self.y);
            self.stage_terms();
            rd_norm = self.dual_residual(realization);
            // Stop at the rounding floor of both residuals, or once their sum no longer halves.
            let previous = progress;
            progress = rd_norm / self.dual_scale(self.c_norm) + primal;
            if progress <= POLISH_ROUNDING * f64::EPSILON || progress > 0.5 * previous {
                break;
            }
        }
        // The KKT conditions of (C3) at (v, y): stationarity (R4), every row within its limit,
        // y ≥ 0 (y = 0 off the active set, so complementarity holds exactly).
        let rd_scale = self.dual_scale(self.c_norm);
        let mut accepted = rd_norm.is_finite() && rd_norm <= IPM_DUAL_TOLERANCE * rd_scale;
        let mut changed = false;
        for i in 0..rows {
            let excess = self.row_value(i, &self.v, &self.z) - self.b[i];
            let violated = excess > super::FEASIBILITY_TOLERANCE * (1.0 + self.b[i].abs());
            let negative = self.y[i] < -IPM_DUAL_TOLERANCE * rd_scale;
            accepted &= !violated && !negative;
            if (self.active[i] && negative) || (!self.active[i] && violated) {
                self.active[i] = !self.active[i];
                changed = true;
            }
            self.s[i] = (-excess).max(0.0);
        }
        (accepted, changed)
    }

    /// Ends a solve that did not meet the full tolerances: at the best acceptable iterate if
    /// there was one, else as a failure.
    fn give_up(&mut self, why: GaveUp, iterations: u32) -> std::result::Result<Converged, (GaveUp, u32)> {
        match self.best.take() {
            Some(best) => {
                self.v.copy_from_slice(&best.v);
                self.lambda.copy_from_slice(&best.lambda);
                self.z.copy_from_slice(&best.z);
                Ok(Converged { iterations, polished: false })
            }
            None => Err((why, iterations)),
        }
    }

    /// γ of (R3) at the current iterate.
    fn stage_terms(&mut self) {
        for t in 0..self.dim {
            self.gamma[3 * t] = self.weight_v[t] * self.v[t] + self.c_v[t];
            self.gamma[3 * t + 1] = 0.0;
            self.gamma[3 * t + 2] = self.weight_y[t] * self.z[t] + self.c_z[t];
        }
        for i in 0..self.b.len() {
            let t = self.stage[i] as usize;
            self.gamma[3 * t + self.basis[i] as usize] += self.sign[i] * self.lambda[i];
        }
    }

    /// ‖r_d‖∞ of (R4).
    fn dual_residual(&mut self, realization: &LiftedRealization) -> f64 {
        reduced_gradient(realization, &self.gamma, &mut self.adjoint_out, &mut self.adjoint_in)
    }

    /// The scale of the dual residual's terms: max(1, ‖c‖∞, ‖(R + q) v‖∞, ‖Q z‖∞, ‖λ‖∞).
    fn dual_scale(&self, c_norm: f64) -> f64 {
        let mut scale = c_norm.max(1.0);
        for t in 0..self.dim {
            scale = scale.max((self.weight_v[t] * self.v[t]).abs()).max((self.weight_y[t] * self.z[t]).abs());
        }
        self.lambda.iter().fold(scale, |m, l| m.max(*l))
    }

    /// ½ J / σ² (up to its constant) at the current iterate.
    fn objective(&self) -> f64 {
        (0..self.dim)
            .map(|t| {
                let (v, z) = (self.v[t], self.z[t]);
                0.5 * (self.weight_v[t] * v * v + self.weight_y[t] * z * z) + self.c_v[t] * v + self.c_z[t] * z
            })
            .sum()
    }

    /// The curvatures of H_t in (R5) along ē_v, ē_r, ē_y.
    #[inline]
    fn curvature(&self, t: usize) -> [f64; 3] {
        [self.weight_v[t] + self.delta[3 * t], self.delta[3 * t + 1], self.weight_y[t] + self.delta[3 * t + 2]]
    }

    /// The Riccati gains (R6) of the current δ.
    fn factor(&mut self) {
        let curvature: Vec<[f64; 3]> = (0..self.dim).map(|t| self.curvature(t)).collect();
        self.lq.factor(&curvature);
    }

    /// One Newton step (R5)–(R7) with r_c,i = `rc(s_i, λ_i, i)`: Δv, Δz into `dv`, `dz` and
    /// Δs, Δλ into `ds`, `dl`. Needs `gamma`, `delta`, `rp` and the gains of the iterate.
    fn newton_step(&mut self, rc: impl Fn(f64, f64, usize) -> f64) {
        self.g.copy_from_slice(&self.gamma);
        for i in 0..self.b.len() {
            let t = self.stage[i] as usize;
            let (s, l) = (self.s[i], self.lambda[i]);
            self.g[3 * t + self.basis[i] as usize] += self.sign[i] * (l * self.rp[i] - rc(s, l, i)) / s;
        }
        self.lq.solve(&self.g, &mut self.feed, &mut self.dv, &mut self.dz);
        for i in 0..self.b.len() {
            let (s, l) = (self.s[i], self.lambda[i]);
            let ds = -self.rp[i] - self.row_value(i, &self.dv, &self.dz);
            self.ds[i] = ds;
            self.dl[i] = (-rc(s, l, i) - l * ds) / s;
        }
    }

    /// The largest α with s + α Δs ≥ 0 and λ + α Δλ ≥ 0, capped at 1 / τ (so that τ α ≤ 1).
    fn step_to_boundary(&self, ds: &[f64], dl: &[f64]) -> f64 {
        let mut alpha = 1.0 / STEP_FRACTION;
        for i in 0..self.s.len() {
            if ds[i] < 0.0 {
                alpha = alpha.min(-self.s[i] / ds[i]);
            }
            if dl[i] < 0.0 {
                alpha = alpha.min(-self.lambda[i] / dl[i]);
            }
        }
        alpha
    }
}

/// ‖·‖∞ of the reduced gradient (R4) of stage coefficients `coef` (three per stage, along ē_v,
/// ē_r, ē_y), written into `out`; `scratch` holds the ē_y part for the adjoint.
fn reduced_gradient(realization: &LiftedRealization, coef: &[f64], out: &mut [f64], scratch: &mut [f64]) -> f64 {
    let dim = out.len();
    for t in 0..dim {
        scratch[t] = coef[3 * t + 2];
    }
    realization.apply_transpose(scratch, out);
    let mut norm = 0.0f64;
    for t in 0..dim {
        let next = if t + 1 < dim { coef[3 * (t + 1) + 1] } else { 0.0 };
        out[t] += coef[3 * t] + coef[3 * t + 1] - next;
        norm = norm.max(out[t].abs());
    }
    norm
}

/// The LQ problem of (R5) on the dynamics (R1): its Riccati gains (R6) and solves (R7).
#[derive(Debug)]
struct Riccati {
    /// n + 1, the augmented state.
    nx: usize,
    /// Ā (row-major), B̄, C̃ = [C_l; 0] and D_l of (R1).
    a_bar: Vec<f64>,
    b_bar: Vec<f64>,
    c_bar: Vec<f64>,
    d: f64,
    /// K_t (nx per stage) and Q_uu of (R6).
    gain: Vec<f64>,
    quu: Vec<f64>,
}

/// Runs `$body::<NX>` with the augmented state size as a constant for the small sizes (the
/// loops over it unroll: 2–3× faster for the HSSV's n + 1 = 3), and with NX = 0 (the size read
/// at run time) otherwise. The arithmetic, and so every result, is the same either way.
macro_rules! with_state_size {
    ($self:ident . $body:ident ( $($arg:expr),* )) => {
        match $self.nx {
            2 => $self.$body::<2>($($arg),*),
            3 => $self.$body::<3>($($arg),*),
            4 => $self.$body::<4>($($arg),*),
            5 => $self.$body::<5>($($arg),*),
            _ => $self.$body::<0>($($arg),*),
        }
    };
}

impl Riccati {
    /// The augmented state size: `NX`, or `self.nx` for NX = 0 (see [`with_state_size`]).
    #[inline(always)]
    fn size<const NX: usize>(&self) -> usize {
        if NX == 0 {
            self.nx
        } else {
            NX
        }
    }

    /// (R6) backwards for the stage curvatures [along ē_v, ē_r, ē_y] of H_t in (R5).
    fn factor(&mut self, curvature: &[[f64; 3]]) {
        with_state_size!(self.factor_sized(curvature))
    }

    /// [`Riccati::factor`] for the state size `NX` (0: read at run time).
    fn factor_sized<const NX: usize>(&mut self, curvature: &[[f64; 3]]) {
        let nx = self.size::<NX>();
        let n = nx - 1;
        let mut p = vec![0.0; nx * nx];
        let mut pa = vec![0.0; nx * nx];
        let mut pb = vec![0.0; nx];
        let mut r = vec![0.0; nx];
        for t in (0..curvature.len()).rev() {
            let [av, ar, ay] = curvature[t];
            for i in 0..nx {
                for j in 0..nx {
                    pa[i * nx + j] = (0..nx).map(|k| p[i * nx + k] * self.a_bar[k * nx + j]).sum();
                }
                pb[i] = (0..nx).map(|k| p[i * nx + k] * self.b_bar[k]).sum();
            }
            // H_t = av ē_v ē_vᵀ + ar ē_r ē_rᵀ + ay c̄ c̄ᵀ; the larger of the two terms that mix x
            // and v (α ē ēᵀ, ē = [e_x; e_u]) is split off, R is the rest of the stage matrix
            // [H_xx + ĀᵀPĀ, H_xv + ĀᵀPB̄; ·, H_vv + B̄ᵀPB̄] = [R_xx, r; rᵀ, ρ].
            let rate_big = ar >= ay * self.d * self.d;
            let (alpha, e_u) = if rate_big { (ar, 1.0) } else { (ay, self.d) };
            let e_x = |j: usize| {
                if rate_big {
                    if j == n {
                        -1.0
                    } else {
                        0.0
                    }
                } else {
                    self.c_bar[j]
                }
            };
            let (ar_rest, ay_rest) = if rate_big { (0.0, ay) } else { (ar, 0.0) };
            let rho = av + ar_rest + ay_rest * self.d * self.d + (0..nx).map(|k| self.b_bar[k] * pb[k]).sum::<f64>();
            for (j, rj) in r.iter_mut().enumerate() {
                let hxv = ay_rest * self.d * self.c_bar[j] - if j == n { ar_rest } else { 0.0 };
                *rj = hxv + (0..nx).map(|k| self.a_bar[k * nx + j] * pb[k]).sum::<f64>();
            }
            let quu = alpha * e_u * e_u + rho;
            let gain = &mut self.gain[t * nx..(t + 1) * nx];
            for j in 0..nx {
                gain[j] = -(alpha * e_u * e_x(j) + r[j]) / quu;
            }
            // P_t = Q_xx − Q_ux Q_uxᵀ / Q_uu of (R6), written without the cancellation of the
            // O(α) terms (1 − α e_u² / Q_uu = ρ / Q_uu):
            // P_t = R_xx + (α ρ / Q_uu) e_x e_xᵀ − (α e_u / Q_uu)(e_x rᵀ + r e_xᵀ) − r rᵀ / Q_uu.
            let (mix, cross) = (alpha * rho / quu, alpha * e_u / quu);
            for i in 0..nx {
                for j in i..nx {
                    let hxx = ay_rest * self.c_bar[i] * self.c_bar[j] + if i == n && j == n { ar_rest } else { 0.0 };
                    let ata: f64 = (0..nx).map(|k| self.a_bar[k * nx + i] * pa[k * nx + j]).sum();
                    let value =
                        hxx + ata + mix * e_x(i) * e_x(j) - cross * (e_x(i) * r[j] + r[i] * e_x(j)) - r[i] * r[j] / quu;
                    p[i * nx + j] = value;
                    p[j * nx + i] = value;
                }
            }
            self.quu[t] = quu;
        }
    }

    /// (R7) backwards for the stage gradients g (three per stage, along ē_v, ē_r, ē_y; g_x =
    /// −g_r e_n + g_y c̃, g_v = g_v + g_r + g_y D), then forwards: Δv into `dv`, Δz into `dz`;
    /// `feed` holds k_t.
    fn solve(&self, g: &[f64], feed: &mut [f64], dv: &mut [f64], dz: &mut [f64]) {
        with_state_size!(self.solve_sized(g, feed, dv, dz))
    }

    /// [`Riccati::solve`] for the state size `NX` (0: read at run time).
    fn solve_sized<const NX: usize>(&self, g: &[f64], feed: &mut [f64], dv: &mut [f64], dz: &mut [f64]) {
        let nx = self.size::<NX>();
        let n = nx - 1;
        let dim = dv.len();
        let mut p = vec![0.0; nx];
        let mut next = vec![0.0; nx];
        for t in (0..dim).rev() {
            let (gv, gr, gy) = (g[3 * t], g[3 * t + 1], g[3 * t + 2]);
            let qu = gv + gr + gy * self.d + (0..nx).map(|k| self.b_bar[k] * p[k]).sum::<f64>();
            let gain = &self.gain[t * nx..(t + 1) * nx];
            for j in 0..nx {
                next[j] =
                    gy * self.c_bar[j] + (0..nx).map(|k| self.a_bar[k * nx + j] * p[k]).sum::<f64>() + gain[j] * qu;
            }
            next[n] -= gr;
            std::mem::swap(&mut p, &mut next);
            feed[t] = -qu / self.quu[t];
        }
        let mut x = vec![0.0; nx];
        for t in 0..dim {
            let gain = &self.gain[t * nx..(t + 1) * nx];
            let v = (0..nx).map(|k| gain[k] * x[k]).sum::<f64>() + feed[t];
            dv[t] = v;
            dz[t] = (0..nx).map(|k| self.c_bar[k] * x[k]).sum::<f64>() + self.d * v;
            for (i, ni) in next.iter_mut().enumerate() {
                *ni = (0..nx).map(|k| self.a_bar[i * nx + k] * x[k]).sum::<f64>() + self.b_bar[i] * v;
            }
            std::mem::swap(&mut x, &mut next);
        }
    }
}
