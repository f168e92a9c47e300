//! The trial loop (eqs. 12, 19, 21, 31, 37, 61): trial j applies U_j to the plant,
//! measures Y_j = G_plant U_j + d + Q_j, forms E_j = r − Y_j, and the law (which knows only the
//! model G) makes U_{j+1}. The plant and the model differ in the uncertainty cases (eqs. 49–52).
//!
//! Indexing: `trials` is the number of updates; E_0 … E_K are measured (K ≤ trials). The
//! per-update arrays have one entry per transition E_j → E_{j+1}, j = 0 … K−1: β_{j+1},
//! ρ²_{j+1}, F_j, Ψ_j, Φ_j, J, ‖E_{j+1}‖/‖E_j‖ and the certificate.
//!
//! Certificate per transition: the Lemma (eq. 31) held iff ‖E_{j+1}‖² ≤ ρ²_{j+1}‖E_j‖² (1 +
//! [`CERTIFICATE_RTOL`]) (only for laws that define ρ); Theorem 1 (eq. 37) held iff
//! ‖E_{j+1}‖ < ‖E_j‖.
//!
//! J: for the adaptive law eq. 26 at β_{j+1} (computed at the update; equals eq. 43 when
//! Ψ = ‖E‖²S²); for Owens–Feng and gradient POILC eq. 10, ‖E_{j+1}‖² + w β²_{j+1}, from the
//! *measured* next error (so it includes plant mismatch and noise).
//!
//! Stopping ([`StopReason`]): after `trials` updates; when ‖E_j‖ ≤ tol; when ‖E_j‖ = 0; when the
//! adaptive law's F_j = 0; or when ‖E_j‖ > [`DIVERGENCE_FACTOR`]·‖E_0‖ or a measured output is
//! not finite ("diverged"; a non-finite trial is not recorded, and the final signals are those of
//! the last finite trial); or when the constrained law's limits cannot all be met ("infeasible":
//! the final signals are those of the last trial, whose input met every limit, and
//! [`TrialHistory::message`] names the limits involved).
//!
//! Run-in window ([`TrialOptions::run_in`] = s samples, the first s of the horizon, before the
//! command): every norm the history reports, and the ones the loop stops on (tol, divergence,
//! zero error, the ratio and Theorem 1), is over the command samples only,
//!
//! ```text
//! ‖E_j‖_cmd² = Σ_{t ≥ s} |e_j(t)|²,                                                      (T1)
//! ```
//!
//! while the law sees the whole error: its own weights (zero over the run-in when
//! `poilc_rs.with_run_in` made them) decide what counts. The quantities the law defines from
//! the whole error (Φ_j, Ψ_j of the adaptive law, the Lemma check of eq. 31, J of eq. 10 / (W4)
//! with ‖E_{j+1}‖²_Q) use the whole-horizon norm. s = 0 is the plain loop, bit for bit.
//! Buffers are allocated once; a trial does one plant product, the law's
//! model products and a few O(N) passes, with no copies (inputs, outputs and errors are
//! double-buffered and swapped).

use std::cell::RefCell;

use crate::error::{all_finite, ensure_finite, ensure_len, try_with_capacity, Error, Result};
use crate::filters::AfterAdjoint;
use crate::laws::{updated_input, InputUpdate, Law, LawRunner, Precomputed, Step, StepRecord, FILTERED_OVERFLOW};
use crate::lifted::{LiftedOperator, LinearOperator, Products};
use crate::noise::{MeasurementNoise, TrialNoise};
use crate::norm_optimal::PulledInput;
use crate::plant::{dot, AnySize, FixedSize, Input, Inputs, Kernel, LiftedRealization, Output, Simulation};

/// The run stops as "diverged" when ‖E_j‖ exceeds this factor times ‖E_0‖.
pub const DIVERGENCE_FACTOR: f64 = 1e6;

/// Relative slack of the Lemma check, for rounding when the bound is tight.
pub const CERTIFICATE_RTOL: f64 = 1e-12;

/// Why the loop stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StopReason {
    Trials,
    Tolerance,
    ZeroError,
    FZero,
    Diverged,
    /// The constrained law's QP (C1) has no feasible point (see [`crate::constrained`]).
    Infeasible,
}

impl StopReason {
    /// Every reason, in the order of their codes in a sweep's `stop` column.
    pub const ALL: [StopReason; 6] = [
        StopReason::Trials,
        StopReason::Tolerance,
        StopReason::ZeroError,
        StopReason::FZero,
        StopReason::Diverged,
        StopReason::Infeasible,
    ];

    /// The name used by the Python API (the one place each name is spelled).
    pub const fn name(self) -> &'static str {
        match self {
            StopReason::Trials => "trials",
            StopReason::Tolerance => "tol",
            StopReason::ZeroError => "zero_error",
            StopReason::FZero => "f_zero",
            StopReason::Diverged => "diverged",
            StopReason::Infeasible => "infeasible", // = crate::constrained::Infeasibility::NAME (tested)
        }
    }
}

/// Options of [`run_trials`].
#[derive(Debug, Clone, PartialEq)]
pub struct TrialOptions {
    /// Number of updates (trials + 1 measured trials at most).
    pub trials: usize,
    /// Stop when ‖E_j‖ ≤ tol.
    pub tol: Option<f64>,
    /// Keep every trial's output Y_j.
    pub record_outputs: bool,
    /// Samples of the run-in window at the start of the horizon, excluded from the reported
    /// norms (T1); 0 for none.
    pub run_in: usize,
    /// The recursion the plant is simulated with (each trial's Y = G_plant U + d). Where it
    /// is chunked, so are the law's model products and a model-free law's experiments
    /// ([`crate::lifted::Products`]).
    pub simulation: Simulation,
}

/// The history of a run; per-update vectors are `None` where the law does not define them.
#[derive(Debug, Clone, PartialEq)]
pub struct TrialHistory {
    /// ‖E_j‖, j = 0 … K.
    pub error_norm: Vec<f64>,
    pub beta: Option<Vec<f64>>,
    pub rho_squared: Option<Vec<f64>>,
    pub cost: Option<Vec<f64>>,
    pub f: Option<Vec<f64>>,
    pub psi: Option<Vec<f64>>,
    pub phi: Option<Vec<f64>>,
    /// ‖E_{j+1}‖ / ‖E_j‖.
    pub ratio: Vec<f64>,
    pub lemma_held: Option<Vec<bool>>,
    pub theorem_held: Vec<bool>,
    pub stop: StopReason,
    pub final_input: Vec<f64>,
    pub final_output: Vec<f64>,
    pub final_error: Vec<f64>,
    /// Row-major (K+1)×N outputs when asked.
    pub outputs: Option<Vec<f64>>,
    /// Plant experiments each update cost besides the trial itself (model-free laws only).
    pub experiments: Option<Vec<u32>>,
    /// Why the run stopped, in words, when the reason needs them ("infeasible": the limits
    /// the certificate of infeasibility involves).
    pub message: Option<String>,
}

/// The plant that produces the output: Y = G_plant U + d (+ noise).
pub struct Plant<'a> {
    pub operator: &'a dyn LinearOperator,
    /// d of eq. 12 (the free response from x0).
    pub free_response: &'a [f64],
}

struct Recorder {
    error_norm: Vec<f64>,
    beta: Vec<f64>,
    rho_squared: Vec<f64>,
    cost: Vec<f64>,
    f: Vec<f64>,
    psi: Vec<f64>,
    phi: Vec<f64>,
    ratio: Vec<f64>,
    lemma: Vec<bool>,
    theorem: Vec<bool>,
}

/// Runs the trial loop. `u0` is U_0 (zeros when `None`).
pub fn run_trials(
    model: &LiftedOperator,
    plant: &Plant<'_>,
    reference: &[f64],
    law: &Law,
    u0: Option<&[f64]>,
    noise: &MeasurementNoise,
    options: &TrialOptions,
) -> Result<TrialHistory> {
    run_trials_precomputed(model, plant, reference, law, &Precomputed::default(), u0, noise, options)
}

/// [`run_trials`] with the law's model-only precomputation (the norm-optimal gains) taken from
/// `precomputed` ([`LawRunner::with_precomputed`]) when it fits: the same history, bit for bit.
#[allow(clippy::too_many_arguments)]
pub fn run_trials_precomputed(
    model: &LiftedOperator,
    plant: &Plant<'_>,
    reference: &[f64],
    law: &Law,
    precomputed: &Precomputed,
    u0: Option<&[f64]>,
    noise: &MeasurementNoise,
    options: &TrialOptions,
) -> Result<TrialHistory> {
    // Outputs, errors and the reference have N·p entries, inputs N·m (time-major).
    let (n, cols) = (model.rows(), model.cols());
    ensure_len("reference", reference, n)?;
    ensure_finite("reference", reference)?;
    if (plant.operator.rows(), plant.operator.cols()) != (n, cols) {
        return Err(Error::argument(
            "plant",
            format!(
                "maps {} input entries to {} outputs, but the model maps {cols} to {n} (N·m and N·p must agree)",
                plant.operator.cols(),
                plant.operator.rows()
            ),
        ));
    }
    ensure_len("x0", plant.free_response, n)?; // d is computed from x0
    ensure_finite("x0", plant.free_response)?;
    if let Some(u0) = u0 {
        ensure_len("u0", u0, cols)?;
        ensure_finite("u0", u0)?;
    }
    if let Some(tol) = options.tol {
        if !(tol.is_finite() && tol >= 0.0) {
            return Err(Error::argument("tol", format!("must be finite and ≥ 0, got {tol}")));
        }
    }
    noise.validate_channels(n, model.outputs(), options.trials)?;
    let skip = options.run_in.checked_mul(model.outputs()).filter(|&k| k < n).ok_or_else(|| {
        Error::argument(
            "run_in",
            format!(
                "{} run-in samples leave no command sample in a horizon of {} samples",
                options.run_in,
                model.horizon()
            ),
        )
    })?;
    let model_free = law.is_model_free();
    if model_free {
        check_model_free(plant, noise)?;
    }
    let mut runner = LawRunner::with_precomputed(law, model, precomputed)?;
    let record_outputs = options.record_outputs;
    if record_outputs {
        let total = options.trials.checked_add(1).and_then(|t| t.checked_mul(n));
        if total.map_or(true, |t| t > 1usize << 31) {
            return Err(Error::TooLarge(format!(
                "record_outputs: recording every output needs (trials + 1)·N = {}·{n} values; ask \
                 for fewer",
                options.trials.saturating_add(1)
            )));
        }
    }

    let mut u = [u0.map_or_else(|| vec![0.0; cols], <[f64]>::to_vec), vec![0.0; cols]];
    let mut y = [vec![0.0; n], vec![0.0; n]];
    let mut e = [vec![0.0; n], vec![0.0; n]];
    let mut outputs = record_outputs.then(|| Vec::with_capacity((options.trials + 1) * n));
    let k = options.trials;
    let w = law.cost_weight().unwrap_or(0.0);
    let cost_after = law.cost_after_next_trial();
    let mut book = TrialBook::new(law, options)?;
    let mut experiments: Vec<u32> = try_with_capacity("trials", if model_free { k } else { 0 })?;
    // An experiment's Gaussian noise, drawn a block at a time (model-free laws).
    let mut experiment_noise = Vec::new();

    let sensor = Sensor::new(plant.free_response, noise, reference, skip, options.simulation);
    // Where the plant's simulation runs chunked, so do the law's own recursions of the model's
    // order where they can (norm-optimal ILC's sweeps, the inverse model): the law then writes
    // U_{j+1}, not pulled by the simulation, which reads a segment's inputs first.
    let chunked = options.simulation.chunks(model.horizon(), Inputs::Cheap);
    if chunked {
        runner.chunk();
    }
    // A model-free law's experiments are simulations of the plant too.
    let experiments_run = Products::new(plant.operator, chunked);
    // Measures trial j with input u into y, e; returns (‖E_j‖², ‖E_j‖²_cmd) (non-finite on
    // overflow).
    let measure =
        |j: usize, u: &[f64], y: &mut [f64], e: &mut [f64]| -> Norms { sensor.measure(plant.operator, j, u, y, e) };

    let mut cur = 0usize;
    book.start(measure(0, &u[0], &mut y[0], &mut e[0]))?;
    if let Some(o) = outputs.as_mut() {
        o.extend_from_slice(&y[0]);
    }
    let stop = loop {
        if let Some(stop) = book.stop_before_update() {
            break stop;
        }
        let j = book.updates();
        let nxt = 1 - cur;
        let (u_cur, u_next) = split_pair(&mut u, cur);
        // A filter or inverse law whose update runs forward in time only is not planned: it
        // runs inside the next trial's simulation (below), same arithmetic.
        let streamed = plant.operator.realization().and(runner.streamed_update()).map(|(_, record)| record);
        let planned = if let Some(record) = streamed {
            Ok((record, InputUpdate::Written))
        } else if model_free {
            // The experiments run on the plant: its zero-state response G_plant δ (eq. M1–M3),
            // with the noise difference Q_{j,e} − Q_j of (M5) when the noise changes between
            // runs (drawn by (N1) of crate::noise; none added when it repeats: bit for bit the
            // noise-free response).
            // Both as tables where Gaussian: the trial's draws are those its measurement made
            // (the sensor's buffer), each experiment's drawn a block at a time.
            let mut drawn = sensor.noise_buffer.borrow_mut();
            let trial_noise = sensor.trial_noise(j, n, &mut drawn);
            let mut count = 0u32;
            let experiment = |x: &[f64], out: &mut [f64]| {
                experiments_run.apply(x, out);
                count += 1;
                if let Some(q) = noise.for_experiment_in(j, count, out.len(), &mut experiment_noise) {
                    add_experiment_noise(out, q, trial_noise);
                }
            };
            runner.plan_model_free(experiment, u_cur, &e[cur], u_next).map(|(record, count)| {
                experiments.push(count);
                (record, InputUpdate::Written)
            })
        } else {
            runner.plan(model, u_cur, &y[cur], &e[cur], book.e2_law, u_next)
        };
        let (record, update) = match book.planned(planned, &runner)? {
            Ok(planned) => planned,
            Err(stop) => break stop,
        };
        let (e_cur, e_next) = split_pair(&mut e, cur);
        let y_next = &mut y[nxt];
        let (e2_law_next, e2_next) = match (plant.operator.realization(), update) {
            // The update streamed into the next trial's simulation, in one pass.
            (Some(realization), _) if streamed.is_some() => {
                let limit = law.input_limit;
                match sensor.measure_streamed_update(
                    realization,
                    j + 1,
                    &runner,
                    limit,
                    (u_cur, e_cur),
                    u_next,
                    y_next,
                    e_next,
                ) {
                    Some(norms) => norms,
                    None if j == 0 => return Err(first_update_not_finite(FILTERED_OVERFLOW, book.e2)),
                    None => break StopReason::Diverged,
                }
            }
            // The update and the simulation of the next trial in one pass (same arithmetic).
            (Some(realization), InputUpdate::Axpy { beta, .. }) => {
                let d = runner.direction(update, e_cur);
                let limit = law.input_limit;
                sensor.measure_updated(realization, j + 1, (u_cur, beta, d, limit), u_next, y_next, e_next)
            }
            // The law wrote U_{j+1}: its clamp and the next trial in one pass (same arithmetic).
            (Some(realization), InputUpdate::Written) => {
                sensor.measure_written(realization, j + 1, law.input_limit, u_next, y_next, e_next)
            }
            // The norm-optimal forward sweep pulled into the next trial's simulation (one loop),
            // or, when it cannot be, written by `apply` and then measured (the same bits).
            (Some(realization), InputUpdate::NormOptimal) => {
                let next = PulledTrial {
                    sensor: &sensor,
                    realization,
                    trial: j + 1,
                    limit: law.input_limit,
                    u_next,
                    y: y_next,
                    e: e_next,
                };
                match runner.pull_norm_optimal(u_cur, realization.dimensions(), next) {
                    Ok(norms) => norms,
                    Err(PulledTrial { u_next, y, e, .. }) => {
                        runner.apply(update, u_cur, e_cur, u_next); // with its clamp
                        sensor.measure_written(realization, j + 1, None, u_next, y, e)
                    }
                }
            }
            _ => {
                runner.apply(update, u_cur, e_cur, u_next);
                measure(j + 1, u_next, y_next, e_next)
            }
        };
        // eq. 10 (w = 0 contributes nothing, even when β² overflows)
        let cost = record.cost.or_else(|| {
            cost_after.then(|| {
                runner.error_norm2(e_next, e2_law_next)
                    + if w == 0.0 { 0.0 } else { w * record.beta.unwrap_or(0.0).powi(2) }
            })
        });
        if let Some(stop) = book.record(&record, cost, (e2_law_next, e2_next))? {
            break stop;
        }
        if let Some(o) = outputs.as_mut() {
            o.extend_from_slice(&y[nxt]);
        }
        cur = nxt;
    };

    let [u_a, u_b] = u;
    let [y_a, y_b] = y;
    let [e_a, e_b] = e;
    let (final_input, final_output, final_error) = if cur == 0 { (u_a, y_a, e_a) } else { (u_b, y_b, e_b) };
    let updates = book.updates();
    let mut history = book.into_history(stop, final_input, final_output, final_error);
    history.outputs = outputs;
    history.experiments = model_free.then(|| {
        experiments.truncate(updates); // an update whose trial diverged is not recorded
        experiments
    });
    Ok(history)
}

/// The bookkeeping of one run of the trial loop, the same for [`run_trials`] and for a lane of
/// the batched sweep ([`crate::batch`]): the history so far, ‖E_j‖² of the current trial, the
/// stopping rules of the module documentation and the certificate (eqs. 31, 37).
pub(crate) struct TrialBook {
    rec: Recorder,
    has_beta: bool,
    has_rho: bool,
    has_cost: bool,
    tol: Option<f64>,
    trials: usize,
    /// [`DIVERGENCE_FACTOR`]·‖E_0‖.
    limit: f64,
    /// ‖E_j‖² over the whole horizon (what the law sees) of the current trial j.
    pub(crate) e2_law: f64,
    /// ‖E_j‖²_cmd of (T1) of the current trial j.
    pub(crate) e2: f64,
    /// j, the updates made.
    j: usize,
    /// Why the run stopped, in words ("infeasible").
    message: Option<String>,
}

impl TrialBook {
    /// An empty book for `law` and `options`; the whole history is reserved up front, fallibly:
    /// an absurd `trials` is an error here, not an abort halfway through the run.
    pub(crate) fn new(law: &Law, options: &TrialOptions) -> Result<Self> {
        let k = options.trials;
        let (has_rho, has_beta, has_cost) = (law.has_rho(), law.has_beta(), law.records_cost());
        let history = |defined: bool| try_with_capacity::<f64>("trials", if defined { k } else { 0 });
        let rec = Recorder {
            error_norm: try_with_capacity("trials", k.saturating_add(1))?,
            beta: history(has_beta)?,
            rho_squared: history(has_rho)?,
            cost: history(has_cost)?,
            f: history(has_rho)?,
            psi: history(has_rho)?,
            phi: history(has_rho)?,
            ratio: history(true)?,
            lemma: try_with_capacity("trials", if has_rho { k } else { 0 })?,
            theorem: try_with_capacity("trials", k)?,
        };
        Ok(TrialBook {
            rec,
            has_beta,
            has_rho,
            has_cost,
            tol: options.tol,
            trials: k,
            limit: 0.0,
            e2_law: 0.0,
            e2: 0.0,
            j: 0,
            message: None,
        })
    }

    /// Records trial 0 with its norms; an error when they are not finite.
    pub(crate) fn start(&mut self, (e2_law, e2): Norms) -> Result<()> {
        if !e2_law.is_finite() {
            return Err(Error::Numerical(
                "the first trial's ‖r − y‖² is not finite: the reference, the noise or the plant's \
                 output (from x0 and u0) is too large for double precision; rescale the problem"
                    .into(),
            ));
        }
        self.rec.error_norm.push(e2.sqrt());
        self.limit = DIVERGENCE_FACTOR * e2.sqrt();
        (self.e2_law, self.e2) = (e2_law, e2);
        Ok(())
    }

    /// j, the number of updates made so far (the current trial's index).
    pub(crate) fn updates(&self) -> usize {
        self.j
    }

    /// The reason to stop before updating from the current trial, if any (zero error, tol,
    /// divergence, the last trial).
    pub(crate) fn stop_before_update(&self) -> Option<StopReason> {
        let norm = self.e2.sqrt();
        if norm == 0.0 {
            Some(StopReason::ZeroError)
        } else if self.tol.is_some_and(|tol| norm <= tol) {
            Some(StopReason::Tolerance)
        } else if self.j > 0 && norm > self.limit {
            Some(StopReason::Diverged)
        } else if self.j == self.trials {
            Some(StopReason::Trials)
        } else {
            None
        }
    }

    /// What the law's plan means for the run: `Ok(Ok(..))` the update to make, `Ok(Err(stop))`
    /// the run stops, `Err` the run fails (an overflow in the first update, a solver failure).
    #[allow(clippy::type_complexity)]
    pub(crate) fn planned<T>(
        &mut self,
        planned: std::result::Result<T, Step>,
        runner: &LawRunner,
    ) -> Result<std::result::Result<T, StopReason>> {
        match planned {
            Ok(planned) => Ok(Ok(planned)),
            Err(Step::FZero) => Ok(Err(StopReason::FZero)),
            // U_j met every limit; it stays the final input, and nothing is clipped.
            Err(Step::Infeasible) => {
                self.message = runner.message().map(str::to_string);
                Ok(Err(StopReason::Infeasible))
            }
            Err(Step::Failed) => Err(Error::Numerical(format!(
                "update {}: {}",
                self.j,
                runner.message().unwrap_or("the constrained law's solver failed")
            ))),
            // An overflow in the first update is a scale problem of the input, not a run that
            // diverged; later it ends the run like a non-finite output.
            Err(Step::NonFinite(what)) if self.j == 0 => Err(first_update_not_finite(what, self.e2)),
            Err(_) => Ok(Err(StopReason::Diverged)),
        }
    }

    /// Records the update `record` (with the cost J, when the law has one) and the next trial's
    /// norms, and moves on to it; `Some(stop)` (diverged: nothing recorded) when they are not
    /// finite, an error when J overflows in the first update.
    pub(crate) fn record(&mut self, record: &StepRecord, cost: Option<f64>, next: Norms) -> Result<Option<StopReason>> {
        let (e2_law_next, e2_next) = next;
        let (norm, next_norm) = (self.e2.sqrt(), e2_next.sqrt());
        let ratio = next_norm / norm;
        // An error that grew beyond double precision (‖E_{j+1}‖², or ‖E_{j+1}‖/‖E_j‖ — found
        // by fuzzing) ends the run as diverged, unrecorded: the history stays finite.
        if !(e2_law_next.is_finite() && ratio.is_finite()) {
            return Ok(Some(StopReason::Diverged));
        }
        // J of eq. 10 overflowing through w β² (found by fuzzing: β ≈ 1e200 on a plant with
        // g ≈ 1e-200) is a scale problem like an overflowing update.
        if cost.is_some_and(|c| !c.is_finite()) {
            if self.j == 0 {
                return Err(Error::Numerical(format!(
                    "J = ‖E_1‖² + w β_1² of eq. 10 overflows (β_1 = {:e}): the reference or the \
                     plant's gain is too large or too small for double precision; rescale the problem",
                    record.beta.unwrap_or(0.0)
                )));
            }
            return Ok(Some(StopReason::Diverged));
        }
        let rec = &mut self.rec;
        rec.error_norm.push(next_norm);
        if let Some(b) = record.beta {
            rec.beta.push(b);
        }
        if let Some(r2) = record.rho_squared {
            rec.rho_squared.push(r2);
            rec.lemma.push(e2_law_next <= r2 * self.e2_law * (1.0 + CERTIFICATE_RTOL));
            // eq. 31
        }
        if let Some(c) = cost {
            rec.cost.push(c);
        }
        if let Some(f) = record.f {
            rec.f.push(f);
        }
        if let Some(p) = record.psi {
            rec.psi.push(p);
        }
        if let Some(p) = record.phi {
            rec.phi.push(p);
        }
        rec.ratio.push(ratio);
        rec.theorem.push(next_norm < norm); // eq. 37
        (self.e2_law, self.e2) = next;
        self.j += 1;
        Ok(None)
    }

    /// The history of the run that stopped for `stop`, with its final signals (no recorded
    /// outputs or experiment counts: the caller adds them).
    pub(crate) fn into_history(
        self,
        stop: StopReason,
        final_input: Vec<f64>,
        final_output: Vec<f64>,
        final_error: Vec<f64>,
    ) -> TrialHistory {
        let some = |v: Vec<f64>, defined: bool| defined.then_some(v);
        let (rec, has_rho) = (self.rec, self.has_rho);
        TrialHistory {
            error_norm: rec.error_norm,
            beta: some(rec.beta, self.has_beta),
            rho_squared: some(rec.rho_squared, has_rho),
            cost: some(rec.cost, self.has_cost),
            f: some(rec.f, has_rho),
            psi: some(rec.psi, has_rho),
            phi: some(rec.phi, has_rho),
            ratio: rec.ratio,
            lemma_held: has_rho.then_some(rec.lemma),
            theorem_held: rec.theorem,
            stop,
            final_input,
            final_output,
            final_error,
            outputs: None,
            experiments: None,
            message: self.message,
        }
    }
}

/// The error of a first update that is not finite (`what` overflowed; ‖E_0‖² = `e2`): a scale
/// problem of the input, not a run that diverged.
fn first_update_not_finite(what: &str, e2: f64) -> Error {
    Error::Numerical(format!(
        "the first update is not finite: {what} (‖E_0‖ = {:e}); the reference, the noise or the \
         plant's gain (unstable over this horizon?) is too large for double precision; rescale the \
         problem",
        e2.sqrt()
    ))
}

/// What the model-free laws need of the plant and the noise: Gᵀ E = R G R E (eq. G2) holds for a
/// time-invariant plant, and each experiment needs a noise value: a noise that repeats every run
/// cancels in the experiment's difference y(u_j + δ) − y(u_j), a seeded Gaussian gets a draw of
/// its own per experiment ((N1) of [`crate::noise`], (M5)), and the kinds defined per trial only
/// (a per-trial table, a sinusoid whose phase moves between trials) are refused.
fn check_model_free(plant: &Plant<'_>, noise: &MeasurementNoise) -> Result<()> {
    if plant.operator.realization().is_some_and(|r| r.horizon().is_some()) {
        return Err(Error::argument(
            "plant",
            "is time-varying; ModelFreeILC measures Gᵀ E as the time reversal of the plant's response to \
             the reversed error, which holds for a time-invariant plant only",
        ));
    }
    match noise.repeats_every_run() {
        Some(_) => Ok(()),
        None => Err(Error::argument(
            "noise",
            "ModelFreeILC runs experiments between the trials, and a TrialNoise or a SinusoidNoise with \
             phase_step ≠ 0 defines the noise of the trials only; use a GaussianNoise (each experiment \
             gets its own draw), a FixedNoise or a SinusoidNoise with phase_step = 0 (which cancel in \
             each experiment's difference)",
        )),
    }
}

/// (‖E‖² over the whole horizon, ‖E‖²_cmd of (T1)): equal, bit for bit, without a run-in.
pub(crate) type Norms = (f64, f64);

/// What turns the plant's G U into the measured error: d, the noise and the reference; the
/// first `skip` entries (the run-in) are left out of the reported norm (T1).
pub(crate) struct Sensor<'a> {
    samples: Samples<'a>,
    noise: &'a MeasurementNoise,
    /// How the plant's G U is computed ([`Self::measure`], [`Self::fused`]).
    simulation: Simulation,
    /// A Gaussian trial's noise, drawn a block at a time ([`Self::trial_noise`]).
    noise_buffer: RefCell<NoiseTable>,
}

/// What a sample of the measurement reads: d, r and the run-in's length, copied into the
/// measurement's loops by value. They are kept apart from the [`Sensor`] because its `RefCell`
/// keeps a `&Sensor` from being a read-only pointer to LLVM, which then reloads every field
/// after each store to y and e (measured alone, the sequential loop was no faster for it; the
/// chunked pass needs no sensor at all).
#[derive(Clone, Copy)]
struct Samples<'a> {
    free_response: &'a [f64],
    reference: &'a [f64],
    skip: usize,
}

impl Samples<'_> {
    /// Sample i of a trial whose G U there is `g`: (y_i, e_i) with y_i = g + d_i + Q(i) and
    /// e_i = r_i − y_i, the noise as `noise.add(i, ·)`. Both measurement paths use it.
    #[inline(always)]
    fn sample(self, noise: impl AddNoise, i: usize, g: f64) -> (f64, f64) {
        let yi = noise.add(i, g + self.free_response[i]);
        (yi, self.reference[i] - yi)
    }

    /// With `y` = G U: y_i = g_i + d_i + Q(i), e_i = r_i − y_i in place, and the norms (T1):
    /// the run-in's and the command's sums each in index order, as [`Self::accumulate`] adds
    /// them, but over the two ranges in turn, so that each sum stays in a register (with one
    /// loop choosing between them a sample, both lived on the stack, a store-to-load
    /// forwarding on every addition's chain).
    #[inline(always)]
    fn measure(self, noise: impl AddNoise, y: &mut [f64], e: &mut [f64]) -> Norms {
        assert_eq!(y.len(), e.len());
        let split = self.skip.min(y.len());
        let (y_head, y_cmd) = y.split_at_mut(split);
        let (e_head, e_cmd) = e.split_at_mut(split);
        let sum = |offset: usize, y: &mut [f64], e: &mut [f64]| {
            let mut sum = 0.0;
            for (i, (yi, ei)) in y.iter_mut().zip(e.iter_mut()).enumerate() {
                (*yi, *ei) = self.sample(noise, offset + i, *yi);
                sum += *ei * *ei;
            }
            sum
        };
        let head = sum(0, y_head, e_head);
        let cmd = sum(split, y_cmd, e_cmd);
        (head + cmd, cmd)
    }

    /// Adds e_i² to the run-in's sum `head` or the command's `sum` (T1).
    #[inline(always)]
    fn accumulate(self, i: usize, ei: f64, head: &mut f64, sum: &mut f64) {
        if i < self.skip {
            *head += ei * ei;
        } else {
            *sum += ei * ei;
        }
    }
}

/// The Gaussian noise of the trial last measured, as a table ([`Sensor::trial_noise`]).
#[derive(Default)]
struct NoiseTable {
    /// The trial the values were drawn for (`None`: nothing drawn, or not a Gaussian noise).
    trial: Option<usize>,
    values: Vec<f64>,
}

/// An experiment's output `out` of a model-free update with the noise difference
/// Q_{j,e} − Q_j of (M5): `q` the experiment's noise, `trial` the trial's, sample by sample as
/// `q.add(i, y) − trial.add(i, 0)` whatever their kind (tables where Gaussian: the same values).
fn add_experiment_noise(out: &mut [f64], q: TrialNoise<'_>, trial: TrialNoise<'_>) {
    out.iter_mut().enumerate().for_each(|(i, v)| *v = q.add(i, *v) - trial.add(i, 0.0));
}

impl<'a> Sensor<'a> {
    /// The sensor of a run: d = `free_response`, the noise, r = `reference`, the run-in's
    /// `skip` entries and the `simulation` of the plant.
    pub(crate) fn new(
        free_response: &'a [f64],
        noise: &'a MeasurementNoise,
        reference: &'a [f64],
        skip: usize,
        simulation: Simulation,
    ) -> Self {
        let samples = Samples { free_response, reference, skip };
        Sensor { samples, noise, simulation, noise_buffer: RefCell::default() }
    }

    /// Trial `trial` with input `u` on the plant `operator`: y = G u + d + Q, e = r − y; returns
    /// the norms (non-finite on overflow). A realisation's G u as the fused loop computes it
    /// ([`Self::measure_streamed`]: chunked where the sensor's [`Simulation`] chooses it), any
    /// other operator's by `apply` and [`Self::finish`].
    pub(crate) fn measure(
        &self,
        operator: &dyn LinearOperator,
        trial: usize,
        u: &[f64],
        y: &mut [f64],
        e: &mut [f64],
    ) -> Norms {
        match operator.realization() {
            Some(realization) => self.measure_streamed(AnySize, realization, trial, Inputs::Cheap, |k| u[k], y, e),
            None => {
                operator.apply(u, y);
                self.finish(trial, y, e)
            }
        }
    }
}

impl Sensor<'_> {
    /// Q_trial over `dim` samples ([`MeasurementNoise::for_trial_in`]): a Gaussian as a table
    /// in `table`, drawn a block at a time unless `table` holds that trial's already (the
    /// experiments of a model-free update reuse the draws of the trial measured before them).
    fn trial_noise<'b>(&'b self, trial: usize, dim: usize, table: &'b mut NoiseTable) -> TrialNoise<'b> {
        let q = self.noise.for_trial(trial, dim);
        let gaussian = matches!(q, TrialNoise::Gaussian { .. } | TrialNoise::GaussianChannels { .. });
        if gaussian && table.trial == Some(trial) && table.values.len() == dim {
            return TrialNoise::Table(&table.values);
        }
        table.trial = gaussian.then_some(trial);
        q.tabulated(dim, &mut table.values)
    }

    /// With `y` = G U of trial `trial`: y += d + Q_trial, e = r − y; returns the norms.
    fn finish(&self, trial: usize, y: &mut [f64], e: &mut [f64]) -> Norms {
        let mut buffer = self.noise_buffer.borrow_mut();
        let q = self.trial_noise(trial, y.len(), &mut buffer);
        self.samples.measure(q, y, e)
    }

    /// U_{j+1} = clamp(U_j + β D) (`update` = (U_j, β, D, limit)) written into `u_next`, and
    /// trial `trial` measured with it, in one pass: the update, y = G U + d + Q, e = r − y and
    /// ‖e‖² run inside the plant's recursion ([`LiftedRealization::stream`]), with the same
    /// arithmetic in the same order as the update followed by [`Self::finish`] (bit-identical
    /// results), but each value read from memory once. Returns the norms.
    fn measure_updated(
        &self,
        realization: &LiftedRealization,
        trial: usize,
        update: (&[f64], f64, &[f64], Option<f64>),
        u_next: &mut [f64],
        y: &mut [f64],
        e: &mut [f64],
    ) -> Norms {
        let (u, beta, d, limit) = update;
        assert!(u.len() == u_next.len() && d.len() == u_next.len());
        let input = move |i: usize| {
            let v = updated_input(u[i], beta, d[i], limit);
            u_next[i] = v;
            v
        };
        self.measure_streamed(AnySize, realization, trial, Inputs::Cheap, input, y, e)
    }

    /// Trial `trial` measured with the input a law wrote into `u_next` ([`InputUpdate::Written`]),
    /// clamped to ±`limit` on the way, in one pass as [`Self::measure_updated`]: the clamp of
    /// [`LawRunner::apply`] followed by the plant's product and [`Self::finish`], same arithmetic.
    fn measure_written(
        &self,
        realization: &LiftedRealization,
        trial: usize,
        limit: Option<f64>,
        u_next: &mut [f64],
        y: &mut [f64],
        e: &mut [f64],
    ) -> Norms {
        let input = move |i: usize| {
            let v = limit.map_or(u_next[i], |m| u_next[i].clamp(-m, m));
            u_next[i] = v;
            v
        };
        self.measure_streamed(AnySize, realization, trial, Inputs::Cheap, input, y, e)
    }

    /// The filter or inverse law's forward-only update ([`LawRunner::streamed_update`]) from
    /// (U_j, E_j) = `previous`, clamped to ±`limit` into `u_next`, and trial `trial` measured
    /// with it, in one pass: the law's recursions run inside the plant's, with the arithmetic of
    /// the law's step followed by [`Self::measure_written`]. `None` when an update entry is not
    /// finite (the step's overflow).
    #[allow(clippy::too_many_arguments)]
    fn measure_streamed_update(
        &self,
        realization: &LiftedRealization,
        trial: usize,
        runner: &LawRunner,
        limit: Option<f64>,
        previous: (&[f64], &[f64]),
        u_next: &mut [f64],
        y: &mut [f64],
        e: &mut [f64],
    ) -> Option<Norms> {
        let (u, e_previous) = previous;
        let update = runner.streamed_update()?.0;
        assert!(u.len() == u_next.len() && e_previous.len() == u_next.len());
        let (mut finite, mut norms) = (true, None);
        update.stream(u, e_previous, &mut |value| {
            let input = |i: usize| {
                let v = value(i);
                finite &= v.is_finite();
                let v = limit.map_or(v, |m| v.clamp(-m, m));
                u_next[i] = v;
                v
            };
            norms = Some(self.measure_streamed(AnySize, realization, trial, update.streamed_inputs(), input, y, e));
        });
        norms.filter(|_| finite)
    }

    /// y = G U + d + Q, e = r − y and ‖e‖² of trial `trial`, U entry i from `input(i)` (called
    /// once each, in increasing i; `inputs` says whether a recursion of the law computes
    /// them), inside the plant's recursion, or after it when it runs chunked. Returns the
    /// norms (T1).
    #[allow(clippy::too_many_arguments)]
    fn measure_streamed(
        &self,
        kernel: impl Kernel,
        realization: &LiftedRealization,
        trial: usize,
        inputs: Inputs,
        input: impl Input,
        y: &mut [f64],
        e: &mut [f64],
    ) -> Norms {
        let chunked = self.simulation.chunks(y.len() / realization.outputs(), inputs);
        // Without noise, and with a Gaussian (a table drawn a block at a time, the values `add`
        // would add), the sample step is forced inline into the recursion ([`Measured`]).
        let mut buffer = self.noise_buffer.borrow_mut();
        match self.trial_noise(trial, y.len(), &mut buffer) {
            TrialNoise::None => self.fused(kernel, realization, chunked, input, y, e, NoNoise),
            TrialNoise::Table(q) => self.fused(kernel, realization, chunked, input, y, e, Tabled(q)),
            q => self.fused(kernel, realization, chunked, input, y, e, q),
        }
    }

    /// [`Self::measure_streamed`] with the noise of the trial as `noise.add(i, y_i)`.
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    fn fused(
        &self,
        kernel: impl Kernel,
        realization: &LiftedRealization,
        chunked: bool,
        input: impl Input,
        y: &mut [f64],
        e: &mut [f64],
        noise: impl AddNoise,
    ) -> Norms {
        let rows = y.len();
        let samples = self.samples;
        assert!(e.len() == rows && samples.reference.len() == rows && samples.free_response.len() == rows);
        let mut state = vec![0.0; realization.order()];
        let len = rows / realization.outputs();
        if chunked {
            // The chunked recursion reads a segment's inputs before any output: G U into y,
            // then the measurement in a pass of its own, the arithmetic of `finish`.
            realization.stream_chunked(&mut state, len, input, |k, v| y[k] = v);
            return samples.measure(noise, y, e);
        }
        let mut measured = Measured { samples, noise, y, e, head: 0.0, sum: 0.0 };
        kernel.stream(realization, &mut state, len, input, &mut measured);
        (measured.head + measured.sum, measured.sum)
    }
}

/// Q_trial(i) added to y ([`Samples::sample`]), as a method forced inline: a closure cannot be,
/// and one the fused loop's two dozen fixed-size kernels each call was left out of line.
trait AddNoise: Copy {
    fn add(self, i: usize, y: f64) -> f64;
}

/// No noise: y itself.
#[derive(Clone, Copy)]
struct NoNoise;

impl AddNoise for NoNoise {
    #[inline(always)]
    fn add(self, _: usize, y: f64) -> f64 {
        y
    }
}

/// A table of the trial's noise ([`TrialNoise::Table`]): y + q_i.
#[derive(Clone, Copy)]
struct Tabled<'a>(&'a [f64]);

impl AddNoise for Tabled<'_> {
    #[inline(always)]
    fn add(self, i: usize, y: f64) -> f64 {
        y + self.0[i]
    }
}

impl AddNoise for TrialNoise<'_> {
    #[inline(always)]
    fn add(self, i: usize, y: f64) -> f64 {
        TrialNoise::add(&self, i, y)
    }
}

/// The fused measurement's output step: y_i, e_i and the sums of (T1) for G-part `g` of sample
/// i ([`Samples::sample`], [`Samples::accumulate`]).
struct Measured<'a, 's, N> {
    samples: Samples<'s>,
    noise: N,
    y: &'a mut [f64],
    e: &'a mut [f64],
    head: f64,
    sum: f64,
}

impl<N: AddNoise> Output for &mut Measured<'_, '_, N> {
    #[inline(always)]
    fn output(&mut self, i: usize, g: f64) {
        let (yi, ei) = self.samples.sample(self.noise, i, g);
        self.y[i] = yi;
        self.e[i] = ei;
        self.samples.accumulate(i, ei, &mut self.head, &mut self.sum);
    }
}

/// Trial `trial` of [`Sensor::measure_written`], run with the input a norm-optimal forward sweep
/// pulls ([`LawRunner::pull_norm_optimal`]): the clamp, y = G U + d + Q, e = r − y and ‖e‖² in
/// the loop of the sweep, on the plant's fixed-size kernel for the dimensions of the model.
struct PulledTrial<'a, 's> {
    sensor: &'a Sensor<'s>,
    realization: &'a LiftedRealization,
    trial: usize,
    limit: Option<f64>,
    u_next: &'a mut [f64],
    y: &'a mut [f64],
    e: &'a mut [f64],
}

impl PulledInput for PulledTrial<'_, '_> {
    type Output = Norms;

    #[inline(always)]
    fn run<const K: usize, const M: usize, const P: usize>(self, input: impl Input) -> Norms {
        let PulledTrial { sensor, realization, trial, limit, u_next, y, e } = self;
        let clamped = Clamped { input, limit, u_next };
        sensor.measure_streamed(FixedSize::<K, M, P>, realization, trial, Inputs::Recursive, clamped, y, e)
    }
}

/// `input`'s entry k clamped to ±`limit` and kept in `u_next` (the clamp of
/// [`Sensor::measure_written`], the same bits), as an [`Input`] forced inline.
struct Clamped<'a, I> {
    input: I,
    limit: Option<f64>,
    u_next: &'a mut [f64],
}

impl<I: Input> Input for Clamped<'_, I> {
    #[inline(always)]
    fn input(&mut self, k: usize) -> f64 {
        let v = self.input.input(k);
        let v = self.limit.map_or(v, |m| v.clamp(-m, m));
        self.u_next[k] = v;
        v
    }
}

fn split_pair(pair: &mut [Vec<f64>; 2], cur: usize) -> (&[f64], &mut [f64]) {
    let (a, b) = pair.split_at_mut(1);
    if cur == 0 {
        (&a[0], &mut b[0])
    } else {
        (&b[0], &mut a[0])
    }
}

/// What the [`Learner`] asks the caller to run next: the trial proper, or one of the plant
/// experiments of a model-free update (eq. M4 of [`crate::filters::model_free`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Experiment {
    /// Trial j: apply U_j; its error E_j = r − Y_j is the one that counts.
    Trial,
    /// The adjoint experiment: apply U_j + R Q E_j (the reversed weighted error added to the
    /// trial's input); its output minus Y_j, reversed, is Gᵀ Q E_j (G2).
    Adjoint,
    /// The step experiment (optimal step only): apply U_j + p_j; its output minus Y_j is G p_j,
    /// the denominator of α in (M2)/(M3).
    Step,
}

impl Experiment {
    /// Every kind, in the order a model-free update asks for them.
    pub const ALL: [Experiment; 3] = [Experiment::Trial, Experiment::Adjoint, Experiment::Step];

    /// The name used by the Python API (the one place each name is spelled).
    pub const fn name(self) -> &'static str {
        match self {
            Experiment::Trial => "trial",
            Experiment::Adjoint => "adjoint",
            Experiment::Step => "step",
        }
    }

    /// The kind called `name`, or an error naming `argument`.
    pub fn from_name(argument: &str, name: &str) -> Result<Self> {
        Self::ALL.into_iter().find(|k| k.name() == name).ok_or_else(|| {
            Error::argument(argument, format!("is {name:?}, expected \"trial\", \"adjoint\" or \"step\""))
        })
    }
}

/// The mid-update state of a model-free [`Learner`], as [`Learner::saved_model_free`] gives it
/// and [`Learner::restore_model_free`] takes it.
#[derive(Debug, Clone, PartialEq)]
pub struct ModelFreeSnapshot {
    /// The kind of the coming measurement.
    pub next: Experiment,
    /// Y_j of the trial the update started from (empty when `next` is the trial).
    pub trial_output: Vec<f64>,
    /// g_j, the last measured gradient.
    pub gradient: Vec<f64>,
    /// p_j of (M3) (empty for the gradient method).
    pub direction: Vec<f64>,
    /// ‖g_{j−1}‖² of (M3), `None` before the first conjugate-gradient update.
    pub previous_g2: Option<f64>,
    /// Plant experiments (besides trials) measured so far.
    pub experiments: u64,
}

/// Trial-by-trial learning for hardware: the caller runs U_j on the real system and hands back
/// the measured Y_j. For a model-free law each update also asks for its experiments in turn
/// ([`Learner::next_experiment`]; eqs. M4, M5 of [`crate::filters::model_free`]).
pub struct Learner {
    reference: Vec<f64>,
    runner: LawRunner,
    input: Vec<f64>,
    next: Vec<f64>,
    error: Vec<f64>,
    trial: usize,
    /// The kind of the coming measurement (always `Trial` for model-based laws).
    kind: Experiment,
    /// Y_j of the current update's trial (model-free laws).
    trial_output: Vec<f64>,
    /// The input of the coming experiment, U_j + δ (model-free laws).
    experiment_input: Vec<f64>,
    /// Plant experiments measured so far (besides trials).
    experiments: u64,
    /// The experiments the last completed update cost (model-free laws), else `None`.
    completed: Option<u32>,
}

impl Learner {
    /// Starts at trial 0 with U_0 = `u0` (zeros when `None`).
    /// The model is not owned: pass the same one to [`Learner::update`].
    pub fn new(model: &LiftedOperator, reference: &[f64], law: &Law, u0: Option<&[f64]>) -> Result<Self> {
        let (n, cols) = (model.rows(), model.cols());
        ensure_len("reference", reference, n)?;
        ensure_finite("reference", reference)?;
        let input = match u0 {
            Some(u0) => {
                ensure_len("u0", u0, cols)?;
                ensure_finite("u0", u0)?;
                u0.to_vec()
            }
            None => vec![0.0; cols],
        };
        let runner = LawRunner::new(law, model)?;
        let model_free = law.is_model_free();
        Ok(Learner {
            reference: reference.to_vec(),
            runner,
            input,
            next: vec![0.0; cols],
            error: vec![0.0; n],
            trial: 0,
            kind: Experiment::Trial,
            trial_output: if model_free { vec![0.0; n] } else { Vec::new() },
            experiment_input: if model_free { vec![0.0; cols] } else { Vec::new() },
            experiments: 0,
            completed: None,
        })
    }

    /// The input to apply in the coming measurement: U_j for a trial, U_j + δ for an experiment
    /// ([`Learner::next_experiment`]).
    pub fn next_input(&self) -> &[f64] {
        match self.kind {
            Experiment::Trial => &self.input,
            _ => &self.experiment_input,
        }
    }

    /// U_j, the input of the coming (or current) trial.
    pub fn trial_input(&self) -> &[f64] {
        &self.input
    }

    /// The kind of the coming measurement.
    pub fn next_experiment(&self) -> Experiment {
        self.kind
    }

    /// Plant experiments (besides trials) measured so far.
    pub fn experiments(&self) -> u64 {
        self.experiments
    }

    /// The experiments the update completed by the last [`Learner::update`] cost (model-free
    /// laws; `None` when that call did not complete one).
    pub fn completed_experiments(&self) -> Option<u32> {
        self.completed
    }

    /// The trial index j of the coming trial.
    pub fn trial(&self) -> usize {
        self.trial
    }

    /// The law.
    pub fn law(&self) -> &Law {
        self.runner.law()
    }

    /// The reference r.
    pub fn reference(&self) -> &[f64] {
        &self.reference
    }

    /// F_j for the coming update (adaptive law).
    pub fn f_current(&self) -> f64 {
        self.runner.f_current()
    }

    /// Why the last update returned [`Step::Infeasible`].
    pub fn message(&self) -> Option<&str> {
        self.runner.message()
    }

    /// Restores a saved state (trial index, U_j, F_j); a model-free learner restarts at the
    /// trial (its mid-update state with [`Learner::restore_model_free`]).
    pub fn restore(&mut self, trial: usize, input: &[f64], f_current: f64) -> Result<()> {
        ensure_len("input", input, self.input.len())?;
        ensure_finite("input", input)?;
        ensure_finite("f", &[f_current])?;
        self.input.copy_from_slice(input);
        self.trial = trial;
        self.runner.set_f_current(f_current);
        self.kind = Experiment::Trial;
        Ok(())
    }

    /// The mid-update state of a model-free learner (`None` for the other laws).
    pub fn saved_model_free(&self) -> Option<ModelFreeSnapshot> {
        let state = self.runner.model_free()?;
        let (gradient, direction, previous_g2) = state.saved();
        let trial_output = if self.kind == Experiment::Trial { Vec::new() } else { self.trial_output.clone() };
        Some(ModelFreeSnapshot {
            next: self.kind,
            trial_output,
            gradient: gradient.to_vec(),
            direction: direction.to_vec(),
            previous_g2,
            experiments: self.experiments,
        })
    }

    /// Restores a model-free learner's mid-update state (after [`Learner::restore`], which set
    /// U_j): the experiment inputs are formed again from U_j, Y_j and the saved directions, so
    /// the continuation is the one the saved learner would have made. Errors name the field
    /// (`state.…`).
    pub fn restore_model_free(&mut self, saved: &ModelFreeSnapshot) -> Result<()> {
        let Some(state) = self.runner.model_free_mut() else {
            return Err(Error::argument("state", "holds a model-free update, but the law is not ModelFreeILC"));
        };
        state.restore(&saved.gradient, &saved.direction, saved.previous_g2)?;
        if saved.next == Experiment::Step && state.experiments() < 2 {
            return Err(Error::argument("state.mf_experiment", "is \"step\", but the law has a fixed step"));
        }
        self.experiments = saved.experiments;
        self.kind = Experiment::Trial;
        if saved.next == Experiment::Trial {
            return Ok(());
        }
        ensure_len("state.mf_trial_output", &saved.trial_output, self.trial_output.len())?;
        ensure_finite("state.mf_trial_output", &saved.trial_output)?;
        self.trial_output.copy_from_slice(&saved.trial_output);
        self.set_error_from_trial_output();
        let Learner { runner, input, error, experiment_input, .. } = self;
        let state = runner.model_free_mut().expect("checked above");
        let delta = match saved.next {
            Experiment::Adjoint => state.adjoint_input(error),
            _ => state.direction(),
        };
        if !offset_input(experiment_input, input, delta) {
            return Err(Error::argument("state", "the saved experiment's input U_j + δ overflows"));
        }
        self.kind = saved.next;
        Ok(())
    }

    /// E_j = r − Y_j from the stored trial output; returns ‖E_j‖².
    fn set_error_from_trial_output(&mut self) -> f64 {
        error_of(&self.reference, &self.trial_output, &mut self.error)
    }

    /// Takes the measured output of the input from [`Learner::next_input`]. For a trial: forms
    /// E_j and moves to U_{j+1} (a model-free law: to its adjoint experiment). Returns ‖E_j‖ and
    /// what the law computed; on F_j = 0, E_j = 0 or infeasible limits ([`Step::Infeasible`],
    /// [`Learner::message`] says which) the input stays. For an experiment of a model-free
    /// update ([`Learner::next_experiment`] not `Trial`): its measured output minus Y_j is the
    /// zero-state response (M4); after the last experiment the input moves to U_{j+1}, and the
    /// returned ‖E_j‖ is the trial's. An error leaves the learner where it was (the same
    /// measurement can be given again).
    pub fn update(&mut self, model: &LiftedOperator, measured_output: &[f64]) -> Result<(f64, Step)> {
        if (model.rows(), model.cols()) != (self.error.len(), self.input.len()) {
            return Err(Error::argument("model", "has a different N, m or p from the learner's"));
        }
        ensure_len("measured_output", measured_output, self.error.len())?;
        ensure_finite("measured_output", measured_output)?;
        self.completed = None;
        if self.runner.law().is_model_free() {
            return self.update_model_free(measured_output);
        }
        let e2 = error_of(&self.reference, measured_output, &mut self.error);
        if !e2.is_finite() {
            return Err(non_finite_error());
        }
        if e2 == 0.0 {
            return Ok((0.0, Step::Updated(Default::default())));
        }
        let step = self.runner.step(model, &self.input, measured_output, &self.error, e2, &mut self.next);
        if let Step::Failed = step {
            return Err(Error::Numerical(format!(
                "measured_output: {}; the input is left unchanged",
                self.runner.message().unwrap_or("the constrained law's solver failed")
            )));
        }
        if let Step::NonFinite(what) = step {
            return Err(Error::Numerical(format!(
                "measured_output: the update from this output is not finite: {what} (‖E_j‖ = {:e})",
                e2.sqrt()
            )));
        }
        if let Step::Updated(_) = step {
            if !all_finite(&self.next) {
                // Never hand a non-finite input to hardware.
                return Err(overflowed_input(e2));
            }
            std::mem::swap(&mut self.input, &mut self.next);
            self.trial += 1;
        }
        Ok((e2.sqrt(), step))
    }

    /// [`Learner::update`] of a model-free law: the measurement of the trial or of one of its
    /// experiments (M4).
    fn update_model_free(&mut self, measured_output: &[f64]) -> Result<(f64, Step)> {
        let Learner {
            reference,
            runner,
            input,
            next,
            error,
            trial,
            kind,
            trial_output,
            experiment_input,
            experiments,
            completed,
        } = self;
        let state = runner.model_free_mut().expect("LawRunner::new builds the model-free state");
        let pending = Step::Updated(StepRecord::default());
        match *kind {
            Experiment::Trial => {
                let e2 = error_of(reference, measured_output, error);
                if !e2.is_finite() {
                    return Err(non_finite_error());
                }
                if e2 == 0.0 {
                    return Ok((0.0, pending));
                }
                if !offset_input(experiment_input, input, state.adjoint_input(error)) {
                    return Err(overflowed_experiment(e2));
                }
                trial_output.copy_from_slice(measured_output);
                *kind = Experiment::Adjoint;
                Ok((e2.sqrt(), pending))
            }
            Experiment::Adjoint | Experiment::Step => {
                let e2: f64 = error.iter().map(|v| v * v).sum(); // as error_of summed it
                                                                 // The zero-state response: the experiment's output minus the trial's (M4).
                next.iter_mut()
                    .zip(measured_output)
                    .zip(trial_output.iter())
                    .for_each(|((r, y), y_trial)| *r = y - y_trial);
                let step = if *kind == Experiment::Adjoint {
                    match state.take_adjoint(next) {
                        None => {
                            return Err(Error::Numerical(format!(
                                "measured_output: the measured gradient Gᵀ E_j of this adjoint experiment is not \
                                 finite (‖E_j‖ = {:e}); the learner still waits for the adjoint experiment",
                                e2.sqrt()
                            )))
                        }
                        Some(AfterAdjoint::Done(beta)) => beta,
                        Some(AfterAdjoint::StepExperiment) => {
                            if !offset_input(experiment_input, input, state.direction()) {
                                return Err(overflowed_experiment(e2));
                            }
                            *experiments += 1;
                            *kind = Experiment::Step;
                            return Ok((e2.sqrt(), pending));
                        }
                    }
                } else {
                    state.take_step(next).ok_or_else(|| {
                        Error::Numerical(format!(
                            "measured_output: the optimal step α from this step experiment is not finite \
                             (‖E_j‖ = {:e}); the learner still waits for the step experiment",
                            e2.sqrt()
                        ))
                    })?
                };
                state.finish(input, step, next);
                runner.apply(InputUpdate::Written, input, error, next); // the clamp to ±u_max
                if !all_finite(next) {
                    return Err(overflowed_input(e2));
                }
                let count = runner.model_free().expect("model-free").experiments();
                std::mem::swap(input, next);
                *experiments += 1;
                *completed = Some(count);
                *kind = Experiment::Trial;
                *trial += 1;
                Ok((e2.sqrt(), Step::Updated(StepRecord { beta: Some(step), ..Default::default() })))
            }
        }
    }
}

/// An experiment's input U_j + δ (M4) into `out`; whether every entry is finite.
fn offset_input(out: &mut [f64], u: &[f64], delta: &[f64]) -> bool {
    let mut finite = true;
    out.iter_mut().zip(u).zip(delta).for_each(|((x, u), d)| {
        *x = u + d;
        finite &= x.is_finite();
    });
    finite
}

/// e = r − y; returns ‖e‖².
fn error_of(reference: &[f64], y: &[f64], e: &mut [f64]) -> f64 {
    let mut e2 = 0.0;
    for ((ei, ri), yi) in e.iter_mut().zip(reference).zip(y) {
        *ei = ri - yi;
        e2 += *ei * *ei;
    }
    e2
}

fn non_finite_error() -> Error {
    Error::Numerical("measured_output: ‖r − y‖² is not finite (the output or the reference is too large)".into())
}

fn overflowed_input(e2: f64) -> Error {
    Error::Numerical(format!(
        "measured_output: the next input overflowed (‖E_j‖ = {:e}); the law's gain is too large for this error",
        e2.sqrt()
    ))
}

fn overflowed_experiment(e2: f64) -> Error {
    Error::Numerical(format!(
        "measured_output: the next experiment's input U_j + δ overflowed (‖E_j‖ = {:e}); rescale the problem",
        e2.sqrt()
    ))
}

/// ‖x‖².
pub fn norm2(x: &[f64]) -> f64 {
    dot(x, x)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::filters::FilterMode;
    use crate::laws::{LawKind, Learning, PlantConstants};
    use crate::lifted::Method;

    fn dense(g: &[f64]) -> LiftedOperator {
        LiftedOperator::from_markov(g, Method::Dense).unwrap()
    }

    #[test]
    fn fused_update_and_measurement_equal_the_separate_passes() {
        // Bit for bit, for each order kernel (n = 1…4 fixed, 5 dynamic), noise kind, limit and
        // simulation of the plant (the chunked one forced at this short horizon).
        let n = 203;
        let wave = |k: f64| (0..n).map(|i| (i as f64 * k).sin()).collect::<Vec<f64>>();
        let (u, d, free, reference) = (wave(0.11), wave(0.37), wave(0.05), wave(0.023));
        for order in 1..=5usize {
            let a: Vec<f64> = (0..order * order).map(|k| if k % (order + 1) == 0 { 0.9 } else { 0.05 }).collect();
            let plant = crate::plant::StateSpace::siso(&a, &vec![1.0; order], &vec![0.5; order], 0.2, None).unwrap();
            let op = LiftedOperator::from_plant(&plant, n).unwrap();
            let realization = op.realization().unwrap();
            for noise in [
                MeasurementNoise::None,
                MeasurementNoise::Fixed(wave(0.7)),
                MeasurementNoise::Gaussian { variance: 0.01, seed: 3, same_every_trial: false },
                MeasurementNoise::Sinusoid { amplitude: 0.1, frequency: 0.01, phase: 0.3, phase_step: 0.2 },
            ] {
                for (limit, simulation) in [None, Some(0.8)]
                    .into_iter()
                    .flat_map(|limit| [Simulation::Sequential, Simulation::Chunked].map(|s| (limit, s)))
                {
                    let sensor = Sensor::new(&free, &noise, &reference, 0, simulation);
                    let (beta, trial) = (0.37, 4);
                    let mut separate = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
                    for i in 0..n {
                        separate.0[i] = updated_input(u[i], beta, d[i], limit);
                    }
                    let sum = sensor.measure(&op, trial, &separate.0, &mut separate.1, &mut separate.2);
                    let mut fused = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
                    let fused_sum = sensor.measure_updated(
                        realization,
                        trial,
                        (&u, beta, &d, limit),
                        &mut fused.0,
                        &mut fused.1,
                        &mut fused.2,
                    );
                    let case = format!("order {order} {noise:?} {limit:?} {simulation:?}");
                    assert_eq!(
                        (fused_sum.0.to_bits(), fused_sum.1.to_bits()),
                        (sum.0.to_bits(), sum.1.to_bits()),
                        "{case}"
                    );
                    assert_eq!(fused, separate, "{case}");
                    if simulation == Simulation::Sequential {
                        // The sequential measurement is `apply` followed by `finish`.
                        let mut plain = (vec![0.0; n], vec![0.0; n]);
                        op.apply(&separate.0, &mut plain.0);
                        let plain_sum = sensor.finish(trial, &mut plain.0, &mut plain.1);
                        assert_eq!(
                            (plain_sum.0.to_bits(), plain.0, plain.1),
                            (sum.0.to_bits(), separate.1, separate.2)
                        );
                    }
                }
            }
        }
    }

    #[test]
    fn the_chunked_simulation_is_the_sequential_run_within_rounding() {
        // Random stable SISO and 2×2 plants over two segments (N = 1500): Owens–Feng POILC
        // (its β uses G E, so the simulated errors feed back into every update), gradient
        // POILC (Gᵀ E and G Gᵀ E; both model products chunked as well), norm-optimal ILC (its
        // two sweeps chunked as well), on the SISO plants model-free ILC (its experiments
        // chunked) and, on the minimum-phase SISO plants, the
        // inverse model (its G⁻¹ E chunked, eq. I3): every ‖E_j‖ within 1e-12 ‖E_0‖ of the
        // sequential run's and the final input within 1e-12 of its largest entry (with and
        // without a Q filter for the inverse); "auto" is the chunked run here bit for bit, and
        // the sequential one at N = CHUNKED_MIN_SAMPLES − 1.
        let inverse = |q: Option<(f64, f64)>, q_mode| {
            let q =
                q.map(|(gain, pole)| crate::filters::Filter::transfer_function("Q", &[gain], &[1.0, -pole]).unwrap());
            Law::new(LawKind::Filtered { learning: Learning::Inverse { gain: 0.5 }, q, q_mode }, None).unwrap()
        };
        let laws = [
            Law::new(LawKind::OwensFeng { w: 1.0 }, None).unwrap(),
            Law::new(LawKind::Gradient { w: 0.5 }, None).unwrap(),
            Law::new(LawKind::ModelFree { step: None, method: crate::filters::ModelFreeMethod::Gradient }, None)
                .unwrap(),
            Law::new(LawKind::NormOptimal { w: 0.5, input_weight: 0.01 }, None).unwrap(),
            inverse(None, FilterMode::Lead(0)),
            // With a causal and a zero-phase Q, run after the chunked G⁻¹ E_j.
            inverse(Some((0.1, 0.9)), FilterMode::Lead(0)),
            inverse(Some((0.2, 0.8)), FilterMode::ZeroPhase),
        ];
        let (mut differs, mut inverse_cases) = (0, 0);
        for (seed, law) in (0..6u64).flat_map(|seed| laws.iter().map(move |law| (seed, law))) {
            let plant = if seed % 2 == 0 {
                crate::plant::random_stable_plant(1 + seed as usize % 4, seed, 0.3)
            } else {
                crate::plant::random_stable_mimo(2 + seed as usize % 3, 2, 2, seed, true)
            };
            if matches!(law.kind, LawKind::ModelFree { .. }) && plant.inputs() > 1 {
                continue; // its adjoint experiment (G2) needs one input and one output
            }
            if matches!(law.kind, LawKind::Filtered { .. }) {
                let g = LiftedOperator::from_plant(&plant, 100).unwrap();
                if LawRunner::new(law, &g).is_err() {
                    continue; // MIMO or non-minimum-phase: no inverse model
                }
                inverse_cases += 1;
            }
            for (n, auto_is) in
                [(1500, Simulation::Chunked), (crate::plant::CHUNKED_MIN_SAMPLES - 1, Simulation::Sequential)]
            {
                let g = LiftedOperator::from_plant(&plant, n).unwrap();
                let rows = n * plant.outputs();
                let r: Vec<f64> = (0..rows).map(|i| (i as f64 * 0.013).sin() + 0.2).collect();
                let d: Vec<f64> = (0..rows).map(|i| 0.1 * (i as f64 * 0.002).cos()).collect();
                let p = Plant { operator: &g, free_response: &d };
                let run = |simulation| {
                    let opts = TrialOptions { trials: 20, tol: None, record_outputs: false, run_in: 0, simulation };
                    run_trials(&g, &p, &r, law, None, &MeasurementNoise::None, &opts).unwrap()
                };
                let (sequential, chunked, auto) =
                    (run(Simulation::Sequential), run(Simulation::Chunked), run(Simulation::Auto));
                assert_eq!(auto, if auto_is == Simulation::Chunked { chunked.clone() } else { sequential.clone() });
                let e0 = sequential.error_norm[0];
                let case = format!("{} seed {seed} N = {n}", law.kind.name());
                for (a, b) in sequential.error_norm.iter().zip(&chunked.error_norm) {
                    assert!((a - b).abs() <= 1e-12 * e0, "{case}: {a} against {b}");
                }
                let scale = sequential.final_input.iter().fold(0.0f64, |m, v| m.max(v.abs()));
                for (a, b) in sequential.final_input.iter().zip(&chunked.final_input) {
                    assert!((a - b).abs() <= 1e-12 * scale, "{case}: {a} against {b}");
                }
                assert_eq!(sequential.error_norm.len(), chunked.error_norm.len());
                differs += usize::from(sequential.final_output != chunked.final_output);
            }
        }
        // The chunked recursion did run: its rounding shows somewhere (a fast-decaying plant's
        // A^L can vanish, and with it every difference); and the inverse law was run.
        assert!(differs > 0);
        assert!(inverse_cases > 0, "no minimum-phase plant among the seeds");
    }

    fn run(model: &LiftedOperator, plant: &LiftedOperator, r: &[f64], law: &Law, trials: usize) -> TrialHistory {
        let d = vec![0.0; r.len()];
        let p = Plant { operator: plant, free_response: &d };
        let opts = TrialOptions { trials, tol: None, record_outputs: false, run_in: 0, simulation: Simulation::Auto };
        run_trials(model, &p, r, law, None, &MeasurementNoise::None, &opts).unwrap()
    }

    #[test]
    fn scalar_plant_owens_feng_errors_are_closed_form() {
        // G = g I: E_{j+1} = (1 − β g) E_j with β = g‖E‖² / (w + g²‖E‖²).
        let (g, w) = (0.8, 0.3);
        let mut markov = vec![0.0; 5];
        markov[0] = g;
        let model = dense(&markov);
        let r = [1.0, 2.0, -1.0, 0.5, 0.0];
        let law = Law::new(LawKind::OwensFeng { w }, None).unwrap();
        let h = run(&model, &model, &r, &law, 6);
        let mut e2 = norm2(&r);
        for j in 0..6 {
            assert!((h.error_norm[j] - e2.sqrt()).abs() < 1e-13, "{j}");
            let beta = g * e2 / (w + g * g * e2);
            assert!((h.beta.as_ref().unwrap()[j] - beta).abs() < 1e-13);
            e2 *= (1.0 - beta * g).powi(2);
        }
        assert!(h.theorem_held.iter().all(|&t| t));
        assert_eq!(h.stop, StopReason::Trials);
    }

    #[test]
    fn lemma_violation_is_flagged_on_an_indefinite_plant() {
        // G = [[1, 0], [-3, 1]]: G + Gᵀ = [[2, -3], [-3, 2]], eigenvalues −1 and 5 (indefinite).
        // S² = λ_max(GᵀG) = (11 + √117)/2. E_0 = (1, 1) gives E_0ᵀ G E_0 = −1 < 0.
        // Default F_0 = −λ_max = −5 → β_1 > 0, but a valid bound for β > 0 needs F ≥ −λ_min = 1.
        let model = dense(&[1.0, -3.0]);
        let s2 = (11.0 + 117f64.sqrt()) / 2.0;
        let constants = PlantConstants::new(s2, 5.0, -1.0).unwrap();
        let law = Law::new(LawKind::adaptive_as_printed(1.0, constants), None).unwrap();
        let h = run(&model, &model, &[1.0, 1.0], &law, 1);
        let beta = h.beta.as_ref().unwrap()[0];
        // β = −‖E‖²F/(2(w + ‖E‖²S²)) = 10/(2(1 + 2 S²))
        assert!((beta - 10.0 / (2.0 * (1.0 + 2.0 * s2))).abs() < 1e-14);
        // E_1 = (I − βG) E_0 = (1 − β, 1 + 2β).
        let e1 = ((1.0 - beta).powi(2) + (1.0 + 2.0 * beta).powi(2)).sqrt();
        assert!((h.error_norm[1] - e1).abs() < 1e-14);
        let rho2 = h.rho_squared.as_ref().unwrap()[0];
        assert!(rho2 < 1.0);
        assert!(e1 > 2f64.sqrt()); // the error grew …
        assert_eq!(h.lemma_held.as_ref().unwrap(), &vec![false]); // … beyond ρ‖E_0‖
        assert_eq!(h.theorem_held, vec![false]);
        assert_eq!(h.f.as_ref().unwrap()[0], -5.0);
    }

    #[test]
    fn owens_feng_reaches_zero_on_a_positive_plant_and_gradient_is_monotone_on_an_indefinite_one() {
        let n = 40;
        let plant = crate::plant::StateSpace::siso(&[0.5], &[1.0], &[1.0], 1.0, None).unwrap();
        let model = LiftedOperator::from_plant(&plant, n).unwrap(); // g = 1, 0.5, 0.25, …: G+Gᵀ > 0
        let r: Vec<f64> = (0..n).map(|i| (i as f64 * 0.3).sin()).collect();
        let d = vec![0.0; n];
        let p = Plant { operator: &model, free_response: &d };
        let tol = 1e-10 * norm2(&r).sqrt();
        let opts = TrialOptions {
            trials: 400,
            tol: Some(tol),
            record_outputs: false,
            run_in: 0,
            simulation: Simulation::Auto,
        };
        let law = Law::new(LawKind::OwensFeng { w: 0.0 }, None).unwrap();
        let h = run_trials(&model, &p, &r, &law, None, &MeasurementNoise::None, &opts).unwrap();
        assert_eq!(h.stop, StopReason::Tolerance);
        assert!(h.theorem_held.iter().all(|&t| t));
        // with w > 0 still monotone (β → 0 as ‖E‖ → 0 slows it down)
        let h = run(&model, &model, &r, &Law::new(LawKind::OwensFeng { w: 0.1 }, None).unwrap(), 400);
        assert!(h.theorem_held.iter().all(|&t| t));

        let indefinite = dense(&[0.2, 1.0, 0.5, -0.3, 0.1]);
        let r = [1.0, -1.0, 0.5, 2.0, -0.2];
        let h = run(&indefinite, &indefinite, &r, &Law::new(LawKind::Gradient { w: 0.5 }, None).unwrap(), 200);
        assert!(h.theorem_held.iter().all(|&t| t));

        // norm-optimal on an indefinite state-space model: monotone above the rounding floor
        let hssv = crate::plant::StateSpace::siso_from_continuous(
            &[0.84546, 1.00776, -195.340, -1.79393],
            &[1.69092, 603.777],
            &[0.0, 1.0],
            0.0,
            1e-3,
        )
        .unwrap();
        let model = LiftedOperator::from_plant(&hssv, 400).unwrap();
        let r: Vec<f64> = (0..400).map(|i| (i as f64 * 0.01).sin()).collect();
        let d = vec![0.0; 400];
        let p = Plant { operator: &model, free_response: &d };
        let tol = 1e-9 * norm2(&r).sqrt();
        let opts = TrialOptions {
            trials: 300,
            tol: Some(tol),
            record_outputs: false,
            run_in: 0,
            simulation: Simulation::Auto,
        };
        let law = Law::new(LawKind::NormOptimal { w: 1.0, input_weight: 0.0 }, None).unwrap();
        let h = run_trials(&model, &p, &r, &law, None, &MeasurementNoise::None, &opts).unwrap();
        assert!(h.theorem_held.iter().all(|&t| t));
        assert!(h.beta.is_none() && h.cost.is_none());
    }

    #[test]
    fn a_run_in_is_left_out_of_the_reported_norms_only() {
        // (T1): the history's norms are over the samples after the run-in; the law (here with a
        // zero error weight over the run-in) and the signals span the whole horizon.
        use crate::constrained::Limit;
        use crate::filters::SampleWeights;
        let (n, s) = (60, 15);
        let plant =
            crate::plant::StateSpace::siso(&[0.6, 0.2, -0.1, 0.5], &[1.0, 0.0], &[1.0, -1.2], 0.0, None).unwrap();
        let model = LiftedOperator::from_plant(&plant, n).unwrap();
        let r: Vec<f64> = (0..n).map(|i| ((i.max(s) - s) as f64 * 0.1).sin()).collect();
        let q: Vec<f64> = (0..n).map(|i| if i < s { 0.0 } else { 1.0 }).collect();
        let weights = SampleWeights { error: Some(Limit::PerSample(q)), change: None };
        let law = Law::new(LawKind::Gradient { w: 0.0 }, None).unwrap().with_weights(weights).unwrap();
        let d = vec![0.0; n];
        let p = Plant { operator: &model, free_response: &d };
        let whole =
            TrialOptions { trials: 12, tol: None, record_outputs: true, run_in: 0, simulation: Simulation::Auto };
        let cut = TrialOptions { run_in: s, ..whole.clone() };
        let a = run_trials(&model, &p, &r, &law, None, &MeasurementNoise::None, &whole).unwrap();
        let b = run_trials(&model, &p, &r, &law, None, &MeasurementNoise::None, &cut).unwrap();
        assert_eq!(a.final_input, b.final_input); // the same law, the same iterates
        let outputs = b.outputs.as_ref().unwrap();
        for (j, norm) in b.error_norm.iter().enumerate() {
            let y = &outputs[j * n..(j + 1) * n];
            let tail: f64 = (s..n).map(|i| (r[i] - y[i]).powi(2)).sum();
            assert!((norm - tail.sqrt()).abs() <= 1e-14 * b.error_norm[0], "{j}");
            assert!(a.error_norm[j] >= *norm);
        }
        // J of (W4) is ‖E_{j+1}‖²_Q + w β²: the command's norm here, whatever the run-in.
        let cost = b.cost.as_ref().unwrap();
        for (c, next) in cost.iter().zip(&b.error_norm[1..]) {
            assert!((c - next.powi(2)).abs() <= 1e-12 * b.error_norm[0].powi(2));
        }
        let too_long = TrialOptions { run_in: n, ..whole };
        let err = run_trials(&model, &p, &r, &law, None, &MeasurementNoise::None, &too_long).unwrap_err();
        assert!(err.to_string().starts_with("run_in:"), "{err}");
    }

    #[test]
    fn divergence_ends_with_its_reason() {
        let model = dense(&[1.0, 0.5]);
        let law = Law::new(LawKind::PType { gain: 5.0 }, None).unwrap(); // |1 − 5| > 1
        let h = run(&model, &model, &[1.0, 1.0], &law, 100_000);
        assert_eq!(h.stop, StopReason::Diverged);
        assert!(h.error_norm.iter().all(|v| v.is_finite()));
        assert!(*h.error_norm.last().unwrap() > DIVERGENCE_FACTOR * h.error_norm[0]);
        assert_eq!(h.ratio.len(), h.error_norm.len() - 1);
    }

    #[test]
    fn constrained_law_is_its_qp_trial_by_trial_and_stops_when_infeasible() {
        use crate::constrained::{ConstrainedSpec, ConstrainedUpdate, Infeasibility, Limit, Outcome};
        assert_eq!(StopReason::Infeasible.name(), Infeasibility::NAME);
        let n = 40;
        let plant = crate::plant::StateSpace::siso(&[0.8], &[1.0], &[1.0], 0.0, None).unwrap();
        let model = LiftedOperator::from_plant(&plant, n).unwrap();
        let r: Vec<f64> = (0..n).map(|i| (i as f64 * 0.2).sin()).collect();
        let mut spec = ConstrainedSpec::new(1.0, 0.1);
        spec.u_max = Some(Limit::Constant(0.3));
        spec.u_min = Some(Limit::Constant(-0.3));
        spec.du_max = Some(Limit::Constant(0.1));
        let law = Law::new(LawKind::Constrained { spec: spec.clone() }, None).unwrap();
        let h = run(&model, &model, &r, &law, 4);
        assert_eq!(h.stop, StopReason::Trials);
        assert!(h.beta.is_none() && h.cost.as_ref().is_some_and(|c| c.len() == 4));
        // The same trials by hand with one ConstrainedUpdate (the loop's warm structure).
        let mut qp = ConstrainedUpdate::new(model.realization().unwrap(), n, &spec).unwrap();
        let mut u = vec![0.0; n];
        for j in 0..4 {
            let mut y = vec![0.0; n];
            model.apply(&u, &mut y);
            let e: Vec<f64> = r.iter().zip(&y).map(|(a, b)| a - b).collect();
            assert!((norm2(&e).sqrt() - h.error_norm[j]).abs() <= 1e-12 * h.error_norm[0]);
            let Outcome::Solved(step) = qp.update(&mut u, &e, &y).unwrap() else { panic!() };
            assert_eq!(step.cost, h.cost.as_ref().unwrap()[j]);
        }
        assert_eq!(u, h.final_input);
        assert!(h.final_input.iter().all(|v| v.abs() <= 0.3 + 1e-9));
        // An output limit the input limits cannot reach: stop at once, U_0 kept, a message.
        spec.y_min = Some(Limit::Constant(0.5 * 0.3 / (1.0 - 0.8) + 1.0));
        let law = Law::new(LawKind::Constrained { spec }, None).unwrap();
        let h = run(&model, &model, &r, &law, 4);
        assert_eq!(h.stop, StopReason::Infeasible);
        assert_eq!(h.final_input, vec![0.0; n]);
        assert!(h.message.as_deref().is_some_and(|m| m.contains("y_min")), "{:?}", h.message);
        // The law takes no clipping box.
        let clip = Law::new(LawKind::Constrained { spec: ConstrainedSpec::new(1.0, 1.0) }, Some(1.0));
        assert!(matches!(clip, Err(Error::Argument { argument, .. }) if argument == "u_max"));
    }

    #[test]
    fn model_free_learner_asks_for_each_experiment_and_matches_the_loop() {
        // (M4): trial, adjoint, (step); the experiment outputs are G(U_j + δ) + d, the learner
        // subtracts Y_j; the iterates are run_trials' to rounding; a mid-update snapshot continues
        // the same way.
        use crate::filters::ModelFreeMethod;
        let n = 30;
        let ss = crate::plant::StateSpace::siso(&[0.7, 0.2, -0.1, 0.4], &[1.0, 0.5], &[1.0, -0.3], 0.0, None).unwrap();
        let g = LiftedOperator::from_plant(&ss, n).unwrap();
        let r: Vec<f64> = (0..n).map(|i| (i as f64 * 0.2).sin() + 0.1).collect();
        let d: Vec<f64> = (0..n).map(|i| 0.3 * 0.8f64.powi(i as i32)).collect();
        let plant = Plant { operator: &g, free_response: &d };
        let opts =
            TrialOptions { trials: 6, tol: None, record_outputs: false, run_in: 0, simulation: Simulation::Auto };
        for (step, method) in [
            (Some(0.3), ModelFreeMethod::Gradient),
            (None, ModelFreeMethod::Gradient),
            (None, ModelFreeMethod::ConjugateGradient),
        ] {
            let law = Law::new(LawKind::ModelFree { step, method }, None).unwrap();
            let h = run_trials(&g, &plant, &r, &law, None, &MeasurementNoise::None, &opts).unwrap();
            let mut learner = Learner::new(&g, &r, &law, None).unwrap();
            let run = |learner: &mut Learner| {
                let mut y = vec![0.0; n];
                g.apply(learner.next_input(), &mut y);
                y.iter_mut().zip(&d).for_each(|(v, d)| *v += d);
                learner.update(&g, &y).unwrap()
            };
            let per_update = if step.is_some() { 1 } else { 2 };
            for j in 0..6 {
                assert_eq!(learner.next_experiment(), Experiment::Trial);
                let (norm, _) = run(&mut learner);
                assert!((norm - h.error_norm[j]).abs() <= 1e-12 * h.error_norm[0], "{j}");
                assert_eq!(learner.next_experiment(), Experiment::Adjoint);
                if j == 3 {
                    // A copy restored from the snapshot continues exactly like the learner.
                    let saved = learner.saved_model_free().unwrap();
                    let mut copy = Learner::new(&g, &r, &law, None).unwrap();
                    copy.restore(learner.trial(), learner.trial_input(), 0.0).unwrap();
                    copy.restore_model_free(&saved).unwrap();
                    assert_eq!(copy.next_input(), learner.next_input());
                    for _ in 0..per_update {
                        run(&mut copy);
                    }
                    for _ in 0..per_update {
                        run(&mut learner);
                    }
                    assert_eq!(copy.next_input(), learner.next_input());
                    assert_eq!(copy.experiments(), learner.experiments());
                    continue;
                }
                for k in 0..per_update {
                    let (_, step) = run(&mut learner);
                    assert_eq!(learner.completed_experiments(), (k + 1 == per_update).then_some(per_update as u32));
                    if k + 1 == per_update {
                        let Step::Updated(record) = step else { panic!() };
                        let beta = h.beta.as_ref().unwrap()[j];
                        assert!((record.beta.unwrap() - beta).abs() <= 1e-9 * beta.abs(), "{j}");
                    }
                }
            }
            assert_eq!(learner.experiments(), 6 * per_update as u64);
            let scale = h.final_input.iter().map(|v| v.abs()).fold(0.0, f64::max);
            for (a, b) in learner.next_input().iter().zip(&h.final_input) {
                assert!((a - b).abs() <= 1e-9 * scale, "{step:?} {method:?}");
            }
        }
    }

    #[test]
    fn model_free_experiment_noise_is_the_scalar_draws_bit_for_bit() {
        // The experiments' noise Q_{j,e} − Q_j of (M5), now tables drawn a block at a time (the
        // trial's reused from its measurement), against the scalar path it replaced: one draw
        // per TrialNoise::add for both, the trial's redrawn. Same iterates, norms and steps bit
        // for bit, for a scalar and a per-channel Gaussian (σ = 0 included: signed zeros).
        use crate::filters::ModelFreeMethod;
        let n = 57;
        let ss = crate::plant::StateSpace::siso(&[0.7, 0.2, -0.1, 0.4], &[1.0, 0.5], &[1.0, -0.3], 0.0, None).unwrap();
        let g = LiftedOperator::from_plant(&ss, n).unwrap();
        let r: Vec<f64> = (0..n).map(|i| (i as f64 * 0.2).sin() + 0.1).collect();
        let d: Vec<f64> = (0..n).map(|i| 0.3 * 0.8f64.powi(i as i32)).collect();
        let plant = Plant { operator: &g, free_response: &d };
        let trials = 6;
        let opts = TrialOptions { trials, tol: None, record_outputs: false, run_in: 0, simulation: Simulation::Auto };
        for noise in [
            MeasurementNoise::Gaussian { variance: 1e-3, seed: 7, same_every_trial: false },
            MeasurementNoise::GaussianChannels { variances: vec![0.0], seed: 8, same_every_trial: false },
        ] {
            for (step, method) in [(Some(0.3), ModelFreeMethod::Gradient), (None, ModelFreeMethod::ConjugateGradient)] {
                let law = Law::new(LawKind::ModelFree { step, method }, None).unwrap();
                let h = run_trials(&g, &plant, &r, &law, None, &noise, &opts).unwrap();
                assert_eq!(h.stop, StopReason::Trials);
                // The old loop: every draw one at a time.
                let mut runner = LawRunner::new(&law, &g).unwrap();
                let (mut u, mut u_next, mut y, mut e) = (vec![0.0; n], vec![0.0; n], vec![0.0; n], vec![0.0; n]);
                for j in 0..=trials {
                    g.apply(&u, &mut y);
                    let q = noise.for_trial(j, n);
                    let mut sum = 0.0;
                    for i in 0..n {
                        y[i] = q.add(i, y[i] + d[i]);
                        e[i] = r[i] - y[i];
                        sum += e[i] * e[i];
                    }
                    assert_eq!(sum.sqrt().to_bits(), h.error_norm[j].to_bits(), "{noise:?} {method:?} trial {j}");
                    if j == trials {
                        break;
                    }
                    let mut count = 0u32;
                    let experiment = |x: &[f64], out: &mut [f64]| {
                        g.apply(x, out);
                        count += 1;
                        if let Some(qe) = noise.for_experiment(j, count) {
                            out.iter_mut().enumerate().for_each(|(i, v)| *v = qe.add(i, *v) - q.add(i, 0.0));
                        }
                    };
                    let Ok((record, _)) = runner.plan_model_free(experiment, &u, &e, &mut u_next) else { panic!() };
                    assert_eq!(record.beta.unwrap().to_bits(), h.beta.as_ref().unwrap()[j].to_bits(), "{j}");
                    std::mem::swap(&mut u, &mut u_next);
                }
                assert!(u.iter().zip(&h.final_input).all(|(a, b)| a.to_bits() == b.to_bits()), "{noise:?}");
            }
        }
    }

    #[test]
    fn norm_optimal_loop_equals_the_learners_steps_bit_for_bit() {
        // The loop fuses norm-optimal ILC's clamp into the next trial's simulation; the Learner
        // clamps (LawRunner::apply) and measures separately. Same bits: SISO and 2×2 (fixed
        // kernels) and 5 states (dynamic kernel), with and without an input limit and an
        // input weight.
        use crate::plant::random_stable_mimo;
        let n = 60;
        for (order, channels, seed) in [(2, 1, 3u64), (3, 2, 5), (5, 1, 7), (5, 2, 9)] {
            let plant = random_stable_mimo(order, channels, channels, seed, true);
            let model = LiftedOperator::from_plant(&plant, n).unwrap();
            let r: Vec<f64> = (0..n * channels).map(|i| (0.2 * i as f64).sin()).collect();
            for (limit, rho) in [(None, 0.0), (Some(0.3), 0.01)] {
                let law = Law::new(LawKind::NormOptimal { w: 0.5, input_weight: rho }, limit).unwrap();
                let h = run(&model, &model, &r, &law, 6);
                assert_eq!(h.stop, StopReason::Trials);
                let mut learner = Learner::new(&model, &r, &law, None).unwrap();
                for j in 0..6 {
                    let mut y = vec![0.0; n * channels];
                    model.apply(learner.next_input(), &mut y);
                    let (norm, _) = learner.update(&model, &y).unwrap();
                    assert_eq!(norm.to_bits(), h.error_norm[j].to_bits(), "n={order} m={channels} trial {j}");
                }
                let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
                assert_eq!(bits(learner.next_input()), bits(&h.final_input), "n={order} m={channels} {limit:?}");
            }
        }
    }

    #[test]
    fn streamed_filter_updates_equal_the_learners_steps_bit_for_bit() {
        // The loop streams a forward-only filter or inverse update into the next trial's
        // simulation; the Learner plans it (fused step) and measures separately. Same bits,
        // for a lead (the tail of L2), a causal and a zero-phase Q, the inverse with and
        // without Q, and an input limit.
        use crate::filters::inverse::tests::plant_from_tf;
        use crate::filters::{Filter, FilterMode};
        use crate::laws::Learning;
        let plant = plant_from_tf(&[1.0, -0.4], &[1.0, -0.9, 0.2]);
        let n = 40;
        let model = LiftedOperator::from_plant(&plant, n).unwrap();
        let r: Vec<f64> = (0..n).map(|i| (0.2 * i as f64).sin()).collect();
        let q = || Some(Filter::transfer_function("Q", &[0.3], &[1.0, -0.7]).unwrap());
        let pd = || Filter::transfer_function("kd", &[0.5, -0.1], &[1.0, 0.0]).unwrap();
        let cases = [
            (Learning::Filter { filter: pd(), lead: 2 }, None, FilterMode::Lead(0), None),
            (Learning::Filter { filter: pd(), lead: 1 }, q(), FilterMode::Lead(0), Some(0.4)),
            (Learning::Filter { filter: pd(), lead: 0 }, q(), FilterMode::ZeroPhase, None),
            (Learning::Inverse { gain: 0.7 }, None, FilterMode::Lead(0), Some(0.5)),
            (Learning::Inverse { gain: 0.7 }, q(), FilterMode::Lead(0), None),
        ];
        for (learning, q, q_mode, limit) in cases {
            let law = Law::new(LawKind::Filtered { learning, q, q_mode }, limit).unwrap();
            let h = run(&model, &model, &r, &law, 6);
            assert_eq!(h.stop, StopReason::Trials);
            let mut learner = Learner::new(&model, &r, &law, None).unwrap();
            for j in 0..6 {
                let mut y = vec![0.0; n];
                model.apply(learner.next_input(), &mut y);
                let (norm, _) = learner.update(&model, &y).unwrap();
                assert_eq!(norm.to_bits(), h.error_norm[j].to_bits(), "{law:?} trial {j}");
            }
            let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(learner.next_input()), bits(&h.final_input), "{law:?}");
        }
    }

    #[test]
    fn learner_matches_the_loop() {
        let model = dense(&[1.0, 0.4, 0.1]);
        let r = [0.3, -0.2, 1.0];
        let law = Law::new(LawKind::OwensFeng { w: 0.2 }, None).unwrap();
        let h = run(&model, &model, &r, &law, 5);
        let mut learner = Learner::new(&model, &r, &law, None).unwrap();
        for j in 0..5 {
            let mut y = vec![0.0; 3];
            model.apply(learner.next_input(), &mut y);
            let (norm, _) = learner.update(&model, &y).unwrap();
            assert!((norm - h.error_norm[j]).abs() < 1e-15);
        }
        assert_eq!(learner.next_input(), &h.final_input[..]);
    }
}
