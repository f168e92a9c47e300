//! Constrained ILC: each trial's input update is the solution of a quadratic program with input,
//! rate and output limits, solved exactly by an interior-point method on the state-space form of
//! the plant (issue 16).
//!
//! # The per-trial QP
//!
//! With the lifted plant Y = G U + d (eqs. 12–14; the output samples are y(l) … y(l+N−1), l the
//! relative degree of eq. 6), trial j measured Y_j and e_j = r − Y_j for the input u_j. The next
//! input is u_{j+1} = u_j + Δ with Δ the minimiser of
//!
//! ```text
//! J(Δ) = ‖e_{j+1}‖²_Q + ‖Δ‖²_R + q ‖u_{j+1}‖²,      e_{j+1} = e_j − G Δ,               (C1)
//!
//! subject to   u_min ≤ u_{j+1} ≤ u_max                                      (input limits)
//!              −du_max ≤ u_{j+1}(t+1) − u_{j+1}(t) ≤ du_max,  t = 0 … N−2      (rate limits)
//!              y_min ≤ ŷ_{j+1} = Y_j + G Δ ≤ y_max                  (predicted output limits)
//! ```
//!
//! where ‖v‖²_W = Σ_t v_tᵀ W_t v_t. With m inputs and p outputs the signals are stacked
//! time-major (sample t's channels contiguous: u(t) ∈ ℝᵐ is entries t·m … t·m + m − 1 of u, and
//! e(t), y(t) ∈ ℝᵖ likewise, the convention of [`crate::lifted`] and [`crate::plant`]); Q_t is a
//! symmetric positive semidefinite p×p block (zeros allowed, e.g. for a run-in window whose
//! error is not weighed), R_t a symmetric positive semidefinite m×m block and q ≥ 0
//! (`input_weight`), R_t + q I positive definite for every t so that J is strictly convex in Δ
//! and the minimiser unique. For one input and output they are the numbers Q_t ≥ 0, R_t ≥ 0 with
//! R_t + q > 0. The weights are given as a number (times I), one number per sample (times I),
//! one entry per sample and channel (a diagonal block), a constant matrix or one matrix per sample
//! (the forms of [`crate::norm_optimal::Weight`]). Every limit is per sample and channel and
//! holds entry by entry (the rate limit channel by channel: |u_{j+1}(t+1)_i − u_{j+1}(t)_i| ≤
//! du_max(t)_i); an infinite entry (or an absent limit) is no constraint. With every limit
//! inactive, (C1) is the norm-optimal update of [`crate::norm_optimal`] with the same Q, R and
//! ρ = q (eq. N2 there; Q = 1 and R = w for the scalar law), whose minimiser solves
//!
//! ```text
//! (Gᵀ Q G + R + q I) Δ = Gᵀ Q e_j − q u_j.                                          (C2)
//! ```
//!
//! # The sparse state-space form
//!
//! G Δ is the output of the realisation of [`LiftedRealization`] driven by Δ from the zero
//! state: s(0) = 0, s(t+1) = A s(t) + B Δ_t, (GΔ)_t = C s(t) + D Δ_t (C = C_l (p×n), D = D_l
//! (p×m), = g_l for one input and output; the plant must be time-invariant).
//! Instead of the dense N×N matrix G, the states and the output changes are variables of the QP,
//! the recursion its equality constraints. The variables are stacked time-major, one block per
//! sample t,
//!
//! ```text
//! x = [ Δ_0, z_0, s(1) │ Δ_1, z_1, s(2) │ … │ Δ_{N−1}, z_{N−1} ]     (z_t = (G Δ)_t; no s(N))
//! ```
//!
//! with a block [Δ_t ∈ ℝᵐ, z_t ∈ ℝᵖ, s(t+1) ∈ ℝⁿ], and the QP is
//!
//! ```text
//! minimise   ½ xᵀ P x + cᵀ x,     P = blockdiag(R_t + q I on Δ_t, Q_t on z_t, 0 on s),
//!                                 c = (q u_j(t) on Δ_t, −Q_t e_j(t) on z_t, 0 on s)     (C3)
//! subject to z_t − D Δ_t − C s(t) = 0,   s(t+1) − A s(t) − B Δ_t = 0      (s(0) = 0)
//!            Δ_t ≤ u_max(t) − u_j(t),             −Δ_t ≤ u_j(t) − u_min(t)
//!            Δ_{t+1} − Δ_t ≤ du_max(t) − (u_j(t+1) − u_j(t)),
//!            Δ_t − Δ_{t+1} ≤ du_max(t) + (u_j(t+1) − u_j(t))
//!            z_t ≤ y_max(t) − Y_j(t),             −z_t ≤ Y_j(t) − y_min(t),
//! ```
//!
//! the limit rows entry by entry (one row per finite entry of a limit, each on one channel), ½ J(Δ)
//! up to a constant once the equalities hold. P's blocks are full m×m and p×p (a matrix weight
//! couples the channels); Clarabel takes their upper triangles. Each row touches one or two blocks, so the
//! KKT matrix of (C3) has O(N (n + m + p)²) nonzeros and, in time order, a bandwidth of about
//! one block: its LDLᵀ factorisation (Clarabel's QDLDL after an AMD ordering) costs O(N) per
//! interior-point iteration and the memory is O(N). Only rows with a finite limit are formed.
//!
//! # Solver, scaling and warm start
//!
//! For one input and one output, (C3) is solved by the structured primal-dual interior-point
//! method of `riccati.rs` ([`Solver::Riccati`], the default): Mehrotra's predictor–corrector whose Newton steps are
//! equality-constrained LQ problems on the plant's recursion, solved by a Riccati recursion in
//! O(N (n+1)³) time and O(N n) memory (its maths is stated at the top of that module). When it
//! gives up ([`GaveUp`]: an iteration limit, a stall, divergence of the multipliers, a
//! non-finite number) the trial is handed to the [Clarabel](https://docs.rs/clarabel)
//! interior-point method on the sparse KKT system of (C3) ([`Solver::Clarabel`], also
//! selectable with [`ConstrainedUpdate::with_solver`]), which certifies infeasibility or solves
//! it; [`ConstrainedUpdate::last_solver`] says which answered. The structured method is
//! written for one input and one output; with several (m > 1 or p > 1) every trial goes to
//! Clarabel on the sparse KKT system of (C3), whatever [`Solver`] is set, and `last_solver`
//! says Clarabel (with no [`GaveUp`]).
//!
//! Warm start: everything that does not depend on the trial's data is built once per
//! (plant, N, weights, limits) and reused — the row map of the limits and the O(N) work space
//! of the structured method, and, once built, Clarabel's solver (equilibration, AMD ordering,
//! symbolic factorisation; later trials only overwrite c and b). The interior-point iterates
//! themselves start afresh each trial (v = 0, slacks max(b_i, 1)): the previous trial's
//! solution has slacks near zero on its active limits, the worst start for a primal-dual
//! interior-point method, and the cold start takes 10–20 iterations.
//!
//! The termination tests of an interior-point method are relative to max(1, ‖data‖), so a
//! problem whose whole scale is far below 1 (late trials, ‖e_j‖ small) would stop early. Each
//! trial is therefore solved in the variables x̃ = x / σ with σ the scale of the step (see
//! [`ConstrainedUpdate`]'s `step_scale`): the rows are homogeneous in x except their right-hand
//! sides, so that is b̃ = b / σ and c̃ = c / σ with P and the matrix unchanged, the same
//! minimiser scaled. After the solve, G Δ is recomputed by the plant recursion and every limit
//! is checked on u_{j+1} and ŷ_{j+1} themselves; [`SolvedStep::max_violation`] reports the
//! largest excess.
//!
//! # Cost (measured, and what is left)
//!
//! `benches/constrained.rs` (HSSV, n = 2, input, rate and output limits all binding, 458 active
//! at N = 5000), medians of two runs on this shared 2-core machine under a load of 4.4–5.5:
//!
//! ```text
//!                          N = 5000          N = 10⁵
//! structured (default)     41, 48 ms/trial   1.36, 1.00 s/trial     18 iterations at both N
//! Clarabel (sparse KKT)    538, 553 ms/trial —                      (1.4–2.5 s at load ≈ 15)
//! ```
//!
//! (`first`, which also allocates the work space: 46, 59 ms and 1.11, 1.09 s.) The cost is
//! linear in N and the memory O(N n). A multi-input multi-output plant is solved by Clarabel
//! alone (O(N (n + m + p)²) nonzeros, linear in N too, with Clarabel's constant). What is left:
//! the structured method for several inputs and outputs (the stages become blocks, Q_uu an m×m
//! Cholesky, the limit rows of a stage several), so MIMO trials get its speed; and the Schur complement of (R6) splits off only the
//! larger of the rate and output barrier terms at a stage, so a stage with both limits active
//! still loses digits near the solution (the acceptable-iterate rule of `riccati.rs` covers it,
//! and Clarabel answers when even that fails).
//!
//! # Infeasible limits
//!
//! Input and rate limits alone are always feasible (a constant input inside [u_min, u_max]),
//! given u_min ≤ u_max and du_max ≥ 0, which [`ConstrainedSpec`] checks. Output limits can make
//! the QP infeasible (a y_max below what the input limits can reach, a limit on the first
//! samples that the free response already violates). The structured method then fails to
//! converge (its multipliers diverge along the Farkas ray, or it stalls) and hands the trial to
//! Clarabel, which returns a certificate of
//! primal infeasibility (Farkas multipliers z ≥ 0 of the inequality rows with Aᵀz = 0 and
//! bᵀz < 0); [`ConstrainedUpdate::update`] reports [`Outcome::Infeasible`] naming the limits,
//! channels (with several inputs or outputs) and samples that certificate involves, and leaves
//! the input unchanged. Nothing is clipped.

mod layout;
mod riccati;
mod spec;
#[cfg(test)]
mod tests;

pub use riccati::{GaveUp, DIVERGENCE, IPM_MAX_ITERATIONS, STALL_STEP, STEP_FRACTION};
pub use spec::{ConstrainedSpec, Limit, QpWeight};

use clarabel::solver::{DefaultSettings, DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus};

use crate::error::{ensure_finite, ensure_len, Error, Result};
use crate::plant::LiftedRealization;
use layout::Layout;
use riccati::StructuredIpm;
use spec::Expanded;

/// The method that solves (C3) in [`ConstrainedUpdate::update`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Solver {
    /// The structured interior-point method of `riccati.rs` (the default), handing the trial
    /// to Clarabel when it gives up (see [`GaveUp`]).
    Riccati,
    /// Clarabel on the sparse KKT system of (C3) only.
    Clarabel,
}

/// Clarabel's duality-gap tolerances (absolute and relative) for (C3) in the scaled variables x̃
/// (its defaults are 1e−8). The gap bounds the excess cost J(Δ) − J(Δ*), and a change of Δ along
/// a direction of small curvature (R small) costs little: at 1e−10 the update differed from a
/// dense solve by 2e−6 relative with R = 0.01 at N = 300, at this tolerance by about 1e−9.
pub const GAP_TOLERANCE: f64 = 1e-13;

/// Clarabel's primal and dual feasibility tolerance for (C3) in the scaled variables x̃.
pub const FEASIBILITY_TOLERANCE: f64 = 1e-10;

/// Interior-point iterations allowed per trial (Clarabel's default is 200; the QPs here take
/// 10–30).
pub const MAX_ITERATIONS: u32 = 200;

/// The limit kinds of (C1), as they are named in messages and in the Python API.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum LimitKind {
    /// u_{j+1}(t) ≤ u_max(t).
    UMax,
    /// u_{j+1}(t) ≥ u_min(t).
    UMin,
    /// u_{j+1}(t+1) − u_{j+1}(t) ≤ du_max(t).
    DuUp,
    /// u_{j+1}(t) − u_{j+1}(t+1) ≤ du_max(t).
    DuDown,
    /// ŷ_{j+1}(t) ≤ y_max(t).
    YMax,
    /// ŷ_{j+1}(t) ≥ y_min(t).
    YMin,
}

impl LimitKind {
    /// The six kinds in row order.
    pub const ALL: [LimitKind; 6] =
        [LimitKind::UMax, LimitKind::UMin, LimitKind::DuUp, LimitKind::DuDown, LimitKind::YMax, LimitKind::YMin];

    /// The name of the limit argument and the side it bounds.
    pub fn name(self) -> &'static str {
        match self {
            LimitKind::UMax => "u_max",
            LimitKind::UMin => "u_min",
            LimitKind::DuUp => "du_max (rising)",
            LimitKind::DuDown => "du_max (falling)",
            LimitKind::YMax => "y_max",
            LimitKind::YMin => "y_min",
        }
    }
}

/// Per-sample values of one limit kind, time-major per channel (N·k entries, (N−1)·m for the rate
/// limits; k = m for the input limits, p for the output limits).
#[derive(Debug, Clone, PartialEq)]
pub struct PerLimit {
    /// Indexed by [`LimitKind`] in the order of [`LimitKind::ALL`].
    pub values: [Vec<f64>; 6],
}

impl PerLimit {
    /// The values of one kind.
    pub fn get(&self, kind: LimitKind) -> &[f64] {
        &self.values[kind as usize]
    }
}

/// The result of a trial whose QP was solved.
#[derive(Debug, Clone, PartialEq)]
pub struct SolvedStep {
    /// J(Δ) of (C1) at the new input, evaluated with G Δ from the plant recursion.
    pub cost: f64,
    /// ‖Δ‖∞, the largest change of the input.
    pub max_change: f64,
    /// The largest excess of any limit by u_{j+1} or ŷ_{j+1} = Y_j + G Δ (0 when all hold).
    pub max_violation: f64,
    /// The multipliers λ ≥ 0 of the limits for J (not ½J): ∇J(Δ) + Σ λ_i ∇g_i(Δ) = 0 over the
    /// limits g_i ≤ 0. Zero for an absent limit; positive only where the limit is active.
    pub multipliers: PerLimit,
    /// Interior-point iterations.
    pub iterations: u32,
    /// Whether the structured method's answer was polished on its active set (`riccati.rs`,
    /// eq. R8); `false` when Clarabel answered or the polish was not kept.
    pub polished: bool,
}

/// One limit kind with the samples at which the infeasibility certificate involves it.
#[derive(Debug, Clone, PartialEq)]
pub struct InvolvedLimit {
    /// Which limit.
    pub kind: LimitKind,
    /// The input (u_min, u_max, du_max) or output (y_min, y_max) channel, when the plant has
    /// several; `None` for one.
    pub channel: Option<usize>,
    /// The first and last sample involved, and how many.
    pub first: usize,
    /// See `first`.
    pub last: usize,
    /// See `first`.
    pub count: usize,
}

/// Why a trial stopped without an update: the limits cannot all be met.
#[derive(Debug, Clone, PartialEq)]
pub struct Infeasibility {
    /// The limits the certificate of infeasibility rests on (those with a multiplier above
    /// [`CERTIFICATE_SHARE`] of its largest).
    pub involved: Vec<InvolvedLimit>,
    /// Clarabel's status: `true` for PrimalInfeasible, `false` for its reduced-accuracy form.
    pub certified: bool,
    /// Interior-point iterations.
    pub iterations: u32,
}

/// A limit counts as involved in an infeasibility certificate when its Farkas multiplier is at
/// least this share of the largest one.
pub const CERTIFICATE_SHARE: f64 = 1e-6;

impl Infeasibility {
    /// The stop reason's name, as the trial loop reports it.
    pub const NAME: &'static str = "infeasible";

    /// A sentence naming the limits and samples involved.
    pub fn message(&self) -> String {
        let parts: Vec<String> = self
            .involved
            .iter()
            .map(|l| {
                let name = match (l.channel, l.kind) {
                    (None, kind) => kind.name().to_string(),
                    (Some(c), LimitKind::YMax | LimitKind::YMin) => format!("{} of output {c}", l.kind.name()),
                    (Some(c), _) => format!("{} of input {c}", l.kind.name()),
                };
                if l.count == 1 {
                    format!("{name} at sample {}", l.first)
                } else {
                    format!("{name} at {} samples in {}–{}", l.count, l.first, l.last)
                }
            })
            .collect();
        format!(
            "the limits cannot all be met: no input satisfies them together ({}certificate of primal \
             infeasibility after {} interior-point iterations, involving {}); the input is left unchanged",
            if self.certified { "" } else { "reduced-accuracy " },
            self.iterations,
            if parts.is_empty() { "no single limit".to_string() } else { parts.join(", ") }
        )
    }
}

/// What one constrained trial produced.
#[derive(Debug, Clone, PartialEq)]
pub enum Outcome {
    /// The QP was solved and the input updated.
    Solved(SolvedStep),
    /// The limits are infeasible; the input is unchanged.
    Infeasible(Infeasibility),
}

/// The constrained ILC update (C1) for one (plant, N, weights, limits), holding the structured
/// interior-point method's work space and (once needed) the Clarabel solver of (C3) between
/// trials.
pub struct ConstrainedUpdate {
    realization: LiftedRealization,
    spec: Expanded,
    layout: Layout,
    method: Solver,
    /// The structured method's work space; `None` for several inputs or outputs (Clarabel only).
    ipm: Option<StructuredIpm>,
    /// The method that answered the last trial, and why the structured method gave up if it did.
    answered: Option<(Solver, Option<GaveUp>)>,
    solver: Option<DefaultSolver<f64>>,
    /// Scratch for the linear cost, the right-hand sides and G Δ.
    linear: Vec<f64>,
    rhs: Vec<f64>,
    output_change: Vec<f64>,
}

impl std::fmt::Debug for ConstrainedUpdate {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ConstrainedUpdate")
            .field("dim", &self.spec.dim)
            .field("variables", &self.layout.variables())
            .field("rows", &self.layout.rows())
            .field("built", &self.solver.is_some())
            .finish()
    }
}

impl ConstrainedUpdate {
    /// Checks `spec` against the horizon `dim`, lays out (C3) and allocates the structured
    /// method's O(N) work space. The Clarabel solver is built at the first trial that needs it
    /// (its equilibration uses that trial's data).
    /// `dim` is the number of samples N (signals have N·m and N·p entries).
    pub fn new(realization: &LiftedRealization, dim: usize, spec: &ConstrainedSpec) -> Result<Self> {
        let spec = spec.expand(dim, realization.inputs(), realization.outputs())?;
        let layout = Layout::new(realization, &spec)?;
        let ipm =
            if realization.is_siso_invariant() { Some(StructuredIpm::new(realization, &spec, &layout)?) } else { None };
        Ok(ConstrainedUpdate {
            realization: realization.clone(),
            method: Solver::Riccati,
            ipm,
            answered: None,
            linear: vec![0.0; layout.variables()],
            rhs: vec![0.0; layout.rows()],
            output_change: vec![0.0; dim * realization.outputs()],
            spec,
            layout,
            solver: None,
        })
    }

    /// The same update solved by `method` ([`Solver::Riccati`] unless set; with several inputs
    /// or outputs Clarabel solves it whatever is set, the structured method being SISO).
    pub fn with_solver(mut self, method: Solver) -> Self {
        self.method = method;
        self
    }

    /// Which method answered the last trial (`None` before the first), and why the structured
    /// method gave up when Clarabel answered in its stead.
    pub fn last_solver(&self) -> Option<(Solver, Option<GaveUp>)> {
        self.answered
    }

    /// The horizon N (samples; u has N·m entries).
    pub fn dim(&self) -> usize {
        self.spec.dim
    }

    /// The number of variables and of constraint rows of (C3).
    pub fn size(&self) -> (usize, usize) {
        (self.layout.variables(), self.layout.rows())
    }

    /// One trial: solves (C1) for u_j = `u`, e_j = `e` and Y_j = `y` (the measured output, used
    /// by the output limits; e_j = r − Y_j; time-major, N·m, N·p and N·p entries) and, when
    /// solved, overwrites `u` with u_{j+1}. When
    /// the limits are infeasible `u` is left unchanged and [`Outcome::Infeasible`] says why.
    /// Errors: wrong lengths or non-finite data (naming the argument), and a solver that stopped
    /// without an answer (iteration limit, numerical trouble), as [`Error::Numerical`].
    pub fn update(&mut self, u: &mut [f64], e: &[f64], y: &[f64]) -> Result<Outcome> {
        let (dim, m, p) = (self.spec.dim, self.spec.inputs, self.spec.outputs);
        for (name, v, k) in [("u", &*u, m), ("e", e, p), ("y", y, p)] {
            ensure_len(name, v, dim * k)?;
            ensure_finite(name, v)?;
        }
        self.layout.linear_cost(&self.spec, u, e, &mut self.linear);
        self.layout.right_hand_side(&self.spec, u, y, &mut self.rhs);
        let sigma = self.layout.step_scale(&self.spec, &self.linear, &self.rhs);
        self.linear.iter_mut().for_each(|v| *v /= sigma);
        self.rhs.iter_mut().for_each(|v| *v /= sigma);
        let structured = match (self.method, self.ipm.as_mut()) {
            (Solver::Riccati, Some(ipm)) => {
                Some(ipm.solve(&self.realization, &self.layout, &self.linear, &self.rhs).map(|c| (c, ipm)))
            }
            _ => None,
        };
        let (mut delta, z, iterations, polished) = match structured {
            Some(Ok((converged, ipm))) => {
                self.answered = Some((Solver::Riccati, None));
                (ipm.v.clone(), ipm.lambda.clone(), converged.iterations, converged.polished)
            }
            other => {
                let gave_up = other.and_then(|result| result.err());
                self.answered = Some((Solver::Clarabel, gave_up.map(|(why, _)| why)));
                let earlier = gave_up.map_or(0, |(_, iterations)| iterations);
                match self.solve_clarabel()? {
                    Ok((x, z, iterations)) => (self.layout.input_change(&x), z, earlier + iterations, false),
                    Err(infeasible) => return Ok(Outcome::Infeasible(infeasible)),
                }
            }
        };
        delta.iter_mut().for_each(|d| *d *= sigma);
        if !delta.iter().all(|d| d.is_finite()) {
            return Err(Error::Numerical("constrained ILC: the solver returned a non-finite input change".into()));
        }
        let multipliers = self.layout.multipliers(&z, 2.0 * sigma);
        self.realization.apply(&delta, &mut self.output_change);
        let max_violation = self.spec.max_violation(u, &delta, y, &self.output_change);
        let cost = self.spec.cost(u, &delta, e, &self.output_change);
        let max_change = delta.iter().fold(0.0f64, |m, d| m.max(d.abs()));
        u.iter_mut().zip(&delta).for_each(|(ui, di)| *ui += di);
        Ok(Outcome::Solved(SolvedStep { cost, max_change, max_violation, multipliers, iterations, polished }))
    }
}

/// Clarabel's solution x of (C3), the duals of the limit rows and its iterations, or the
/// infeasibility it certified.
type ClarabelAnswer = std::result::Result<(Vec<f64>, Vec<f64>, u32), Infeasibility>;

impl ConstrainedUpdate {
    /// (C3) with the scaled data in `linear` and `rhs` by Clarabel: its solution x, the duals of
    /// the limit rows and the iterations, or the infeasibility it certified.
    fn solve_clarabel(&mut self) -> Result<ClarabelAnswer> {
        let dim = self.spec.dim;
        let solver = match self.solver.as_mut() {
            Some(solver) => {
                solver.update_q(&self.linear).and_then(|_| solver.update_b(&self.rhs)).map_err(|err| {
                    Error::Numerical(format!("constrained ILC: Clarabel refused the data update: {err}"))
                })?;
                solver
            }
            None => {
                let (p, a, cones) = self.layout.matrices_for(&self.spec);
                let solver = DefaultSolver::new(&p, &self.linear, &a, &self.rhs, &cones, settings()?)
                    .map_err(|err| Error::Numerical(format!("constrained ILC: Clarabel refused the QP: {err}")))?;
                self.solver.insert(solver)
            }
        };
        solver.solve();
        let solution = &solver.solution;
        let iterations = solution.iterations;
        let limits = &solution.z[self.layout.equalities()..];
        match solution.status {
            SolverStatus::Solved => Ok(Ok((solution.x.clone(), limits.to_vec(), iterations))),
            SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => Ok(Err(Infeasibility {
                involved: self.layout.involved_limits(&solution.z),
                certified: solution.status == SolverStatus::PrimalInfeasible,
                iterations,
            })),
            status => Err(Error::Numerical(format!(
                "constrained ILC: the interior-point solver stopped with status {status:?} after \
                 {iterations} iterations (N = {dim}); the input is left unchanged"
            ))),
        }
    }
}

/// Clarabel's settings for (C3): quiet, tolerances [`GAP_TOLERANCE`] and
/// [`FEASIBILITY_TOLERANCE`], no presolve (it would
/// forbid the per-trial data updates).
fn settings() -> Result<DefaultSettings<f64>> {
    DefaultSettingsBuilder::default()
        .verbose(false)
        .presolve_enable(false)
        .max_iter(MAX_ITERATIONS)
        .tol_gap_abs(GAP_TOLERANCE)
        .tol_gap_rel(GAP_TOLERANCE)
        .tol_feas(FEASIBILITY_TOLERANCE)
        .build()
        .map_err(|err| Error::Numerical(format!("constrained ILC: Clarabel refused its settings: {err}")))
}
