//! Robustness sweeps: every (law, perturbed plant, noise seed) combination of a study over the
//! uncertainty box of eq. 65, run in parallel with rayon, summarised one compact row a run.
//!
//! # What a run is
//!
//! The law knows only the nominal model G (its constants — S², λ(G+Gᵀ), the norm-optimal
//! Riccati gains — come with the [`Law`] or from the one nominal operator); the output is produced
//! by the perturbed plant of eq. 49 with ΔA = δ_a A, ΔB = δ_b B, ΔC = δ_c C (eq. 65, through
//! [`perturb_plant`]), started from the same x0 (so d of eq. 12 is the perturbed plant's free
//! response). Each run is exactly [`run_trials`](crate::trials::run_trials) with `model` = nominal and `plant` = perturbed.
//!
//! # Row order and determinism
//!
//! With P perturbations, L laws and S seeds there are P·L·S rows; row `i` is
//! `((p · L) + l) · S + s` (perturbation-major, then law, then seed). A row depends only on its
//! own (p, l, s) — nothing is shared between runs but read-only inputs — and the rows are
//! collected in this order, so the table is identical for any thread count and any split into
//! row ranges. The noise of row (p, l, s) is the noise template with its seed set to
//! `seeds[s]` ([`MeasurementNoise::Gaussian`]'s counter-based generator, see [`crate::noise`]):
//! the same realisation for every perturbation and law (common random numbers), on any machine.
//!
//! # μ (eq. 55)
//!
//! When asked, μ = ‖P‖² with P = ΔG G⁻¹ (eqs. 53–55, [`uncertainty_measure`]) is computed once
//! per perturbation touched by the requested rows (not per law or seed) and copied into its rows.
//! Where P overflows (G⁻¹ of a non-minimum-phase plant grows too fast) μ is NaN and
//! `mu_status` says so ([`MU_FAILED`]).
//!
//! # Bad input and failed runs
//!
//! [`Sweep::new`] validates everything — including building every perturbed plant and checking
//! that it keeps the nominal order and relative degree — before any run; bad input is an
//! [`Error::Argument`] naming the argument (and the perturbation's index). A run that still fails
//! numerically (an output that overflows in the first trial) does not stop the sweep: its row has
//! stop code [`STOP_ERROR`], NaN summaries, and the message is kept in [`SweepTable::errors`].
//!
//! # Batched runs
//!
//! The runs of a law that allows it (the adaptive law with Ψ of eq. 30, or norm-optimal ILC
//! with the model's gains shared, on a time-invariant single-input single-output plant, no
//! noise or Gaussian noise; see [`crate::batch`], which
//! states the lane layout and the maths) are made [`batch::LANES`] at a time in the SIMD lanes
//! of one core, in batches of up to `BATCH_RUNS` rows of one law (a lane whose run stops takes
//! the next); each row is still bit for bit its [`run_trials`](crate::trials::run_trials), and
//! the batching depends on the requested rows only, never on the thread count. Every other law
//! runs one row at a time.
//!
//! Memory: the table (about 100 bytes a row) plus, per worker thread, the buffers of one
//! [`run_trials`](crate::trials::run_trials) (a few N-vectors) or of one batch (three N×L arrays,
//! four for norm-optimal ILC, and L run histories, see [`crate::batch`]); no N-vector is kept
//! per finished run.

use std::borrow::Cow;
use std::ops::Range;
use std::sync::atomic::{AtomicUsize, Ordering};

use rayon::prelude::*;

use crate::batch::{self, RunInput};
use crate::error::{ensure_finite, ensure_len, Error, Result};
use crate::laws::{Law, LawRunner, Precomputed};
use crate::lifted::LiftedOperator;
use crate::noise::MeasurementNoise;
use crate::plant::{Simulation, StateSpace};
use crate::spectral::SpectralOptions;
use crate::trials::{run_trials_precomputed, Plant, StopReason, TrialHistory, TrialOptions};
#[cfg(test)]
use crate::uncertainty::{box_vertices, random_box};
use crate::uncertainty::{
    perturb_plant, uncertainty_column_from_plants, uncertainty_measure, PerturbationDomain, RelativePerturbation,
};

/// Stop codes of the `stop` column: the first five [`StopReason`]s, [`STOP_ERROR`], then
/// "infeasible" (added later, after "error", so that tables saved before keep their codes).
pub const STOP_NAMES: [&str; 7] = [
    StopReason::ALL[0].name(),
    StopReason::ALL[1].name(),
    StopReason::ALL[2].name(),
    StopReason::ALL[3].name(),
    StopReason::ALL[4].name(),
    "error",
    StopReason::ALL[5].name(),
];

/// Stop code of a run that could not be carried out (see the module documentation).
pub const STOP_ERROR: u8 = 5;

/// `mu_status`: μ was computed.
pub const MU_COMPUTED: u8 = 0;
/// `mu_status`: μ was not asked for.
pub const MU_NOT_REQUESTED: u8 = 1;
/// `mu_status`: P = ΔG G⁻¹ or ‖P‖² could not be computed (overflow); μ is NaN.
pub const MU_FAILED: u8 = 2;

/// The names of the `mu_status` codes, indexed by code.
pub const MU_STATUS_NAMES: [&str; 3] = {
    let mut names = [""; 3];
    names[MU_COMPUTED as usize] = "computed";
    names[MU_NOT_REQUESTED as usize] = "not_requested";
    names[MU_FAILED as usize] = "failed";
    names
};

/// Largest number of rows of one sweep (the table of 10⁸ rows is already ~10 GB).
pub const MAX_ROWS: usize = 100_000_000;

/// The code of a [`StopReason`] in [`STOP_NAMES`].
pub fn stop_code(reason: StopReason) -> u8 {
    match reason {
        StopReason::Trials => 0,
        StopReason::Tolerance => 1,
        StopReason::ZeroError => 2,
        StopReason::FZero => 3,
        StopReason::Diverged => 4,
        StopReason::Infeasible => 6,
    }
}

/// One perturbation of eq. 65: the signed relative changes and which matrices they scale.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Perturbation {
    pub delta: RelativePerturbation,
    pub domain: PerturbationDomain,
}

/// What a sweep runs. See the module documentation.
pub struct SweepSpec {
    /// The nominal discrete plant: what the laws know (model G) and the plant perturbed in
    /// [`PerturbationDomain::Discrete`].
    pub model: StateSpace,
    /// The continuous-time matrices whose ZOH at the model's dt is `model`; required when a
    /// perturbation is in [`PerturbationDomain::Continuous`] (whose dt must be the model's).
    pub continuous: Option<StateSpace>,
    /// r, of length N (the horizon).
    pub reference: Vec<f64>,
    /// x0 of every run (zeros when `None`).
    pub x0: Option<Vec<f64>>,
    /// A repeating output disturbance added to every plant's output in every trial (length N;
    /// none when `None`), as `disturbance` of `run_trials`.
    pub disturbance: Option<Vec<f64>>,
    pub laws: Vec<Law>,
    pub perturbations: Vec<Perturbation>,
    /// The noise of every run; a Gaussian template gets `seeds[s]` as its seed.
    pub noise: MeasurementNoise,
    /// The seeds; more than one needs Gaussian noise (other noise would repeat the same runs).
    pub seeds: Vec<u64>,
    /// Updates per run (as [`TrialOptions::trials`]).
    pub trials: usize,
    /// Stop a run when ‖E_j‖ ≤ tol (absolute, as [`TrialOptions::tol`]); also defines
    /// `trials_to_tol`.
    pub tol: Option<f64>,
    /// Compute μ of eq. 55 with these options (`None`: skip it).
    pub mu: Option<SpectralOptions>,
    /// Run-in samples at the start of the horizon, left out of every error norm of the table
    /// (as [`TrialOptions::run_in`], eq. T1 of [`crate::trials`]).
    pub run_in: usize,
}

/// The columnar result: entry k of every column belongs to row `row[k]`.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct SweepTable {
    /// Row index in the whole sweep (see the module documentation).
    pub row: Vec<u64>,
    pub perturbation: Vec<u64>,
    pub law: Vec<u32>,
    pub seed: Vec<u64>,
    pub delta_a: Vec<f64>,
    pub delta_b: Vec<f64>,
    pub delta_c: Vec<f64>,
    /// True when the continuous-time matrices were perturbed.
    pub continuous: Vec<bool>,
    /// μ = ‖ΔG G⁻¹‖² (eq. 55); NaN unless `mu_status` is [`MU_COMPUTED`].
    pub mu: Vec<f64>,
    pub mu_status: Vec<u8>,
    /// ‖E_0‖.
    pub initial_error: Vec<f64>,
    /// ‖E_K‖ of the last recorded trial.
    pub final_error: Vec<f64>,
    /// ‖E_K‖ / ‖E_0‖ (0 when ‖E_0‖ = 0).
    pub final_relative_error: Vec<f64>,
    /// K, the number of updates made.
    pub updates: Vec<u32>,
    /// The first j with ‖E_j‖ ≤ tol, or −1 (also −1 without tol).
    pub trials_to_tol: Vec<i64>,
    /// max_t |U_K(t)| of the final input.
    pub max_abs_input: Vec<f64>,
    /// Theorem 1 (eq. 37) held in every update.
    pub monotone: Vec<bool>,
    /// Updates in which ‖E_{j+1}‖ < ‖E_j‖ failed.
    pub theorem_violations: Vec<u32>,
    /// Updates in which the Lemma (eq. 31) failed; −1 for laws without ρ.
    pub lemma_violations: Vec<i64>,
    /// Index into [`STOP_NAMES`].
    pub stop: Vec<u8>,
    /// (row, message) of the runs with stop code [`STOP_ERROR`].
    pub errors: Vec<(u64, String)>,
    /// How many μ evaluations this call made (one per perturbation touched, when asked).
    pub mu_evaluations: usize,
}

/// Rows of one law a batch runs in the lanes of one core ([`crate::batch`]): several runs per
/// lane, so that lanes whose runs stop early take the next. A batch lasts as long as its
/// slowest lane, and norm-optimal runs differ widely in length: in the HSSV sweep with
/// `--rtol 1e-3` their updates have median 15, mean 22, and 0.7 % of the runs make all 300.
/// With 4 runs a lane (32 runs) the lanes idled through much of each batch's end; with 16
/// (128 runs) a 2000-run norm-optimal sweep in chunks of 1000 rows took 2.0–2.2 s against
/// 2.7–3.0 s on one thread, the same rows bit for bit (32 runs a lane: no faster again). The
/// adaptive law's runs all make 300 updates and are indifferent to it. Chunks of a sweep
/// should hold several batches of each law (`default_chunk_size` on the Python side).
pub const BATCH_RUNS: usize = 16 * batch::LANES;

/// A piece of a sweep's work for one worker.
enum Work {
    One(usize),
    Batch(Vec<usize>),
}

/// The summary of one run (one row minus the columns known from its key).
#[derive(Debug, Clone, PartialEq)]
struct RunSummary {
    initial_error: f64,
    final_error: f64,
    final_relative_error: f64,
    updates: u32,
    trials_to_tol: i64,
    max_abs_input: f64,
    monotone: bool,
    theorem_violations: u32,
    lemma_violations: i64,
    stop: u8,
    error: Option<String>,
}

impl RunSummary {
    fn failed(message: String) -> Self {
        RunSummary {
            initial_error: f64::NAN,
            final_error: f64::NAN,
            final_relative_error: f64::NAN,
            updates: 0,
            trials_to_tol: -1,
            max_abs_input: f64::NAN,
            monotone: false,
            theorem_violations: 0,
            lemma_violations: -1,
            stop: STOP_ERROR,
            error: Some(message),
        }
    }
}

/// A validated sweep, ready to run any range of its rows.
pub struct Sweep {
    spec: SweepSpec,
    model_operator: LiftedOperator,
    x0: Vec<f64>,
    relative_degree: usize,
    /// Each law's model-only precomputation, made once for every run of the law.
    precomputed: Vec<Precomputed>,
    /// Run the laws that allow it in lanes ([`crate::batch`]); off only to compare.
    batching: bool,
}

fn perturbation_error(index: usize, p: &Perturbation, error: Error) -> Error {
    let d = p.delta;
    let what = format!("entry {index} (δ_a = {}, δ_b = {}, δ_c = {}): {error}", d.delta_a, d.delta_b, d.delta_c);
    Error::argument("perturbations", what)
}

impl Sweep {
    /// Validates the whole sweep (every perturbed plant is built and checked) without running it.
    pub fn new(spec: SweepSpec) -> Result<Self> {
        let n = spec.reference.len();
        if n == 0 {
            return Err(Error::argument("reference", "is empty (N = 0)"));
        }
        ensure_finite("reference", &spec.reference)?;
        if spec.laws.is_empty() {
            return Err(Error::argument("laws", "is empty; give at least one law"));
        }
        if spec.perturbations.is_empty() {
            return Err(Error::argument("perturbations", "is empty; give at least one perturbation"));
        }
        if spec.seeds.is_empty() {
            return Err(Error::argument("seeds", "is empty; give at least one seed"));
        }
        let gaussian = spec.noise.seed().is_some();
        if spec.seeds.len() > 1 && !gaussian {
            return Err(Error::argument(
                "seeds",
                format!("has {} seeds, but only Gaussian noise uses a seed (the runs would repeat)", spec.seeds.len()),
            ));
        }
        let rows = spec.perturbations.len().checked_mul(spec.laws.len()).and_then(|r| r.checked_mul(spec.seeds.len()));
        if !rows.is_some_and(|r| r <= MAX_ROWS) {
            return Err(Error::TooLarge(format!(
                "a sweep is limited to {MAX_ROWS} rows (perturbations × laws × seeds)"
            )));
        }
        if let Some(tol) = spec.tol {
            if !(tol.is_finite() && tol >= 0.0) {
                return Err(Error::argument("tol", format!("must be finite and ≥ 0, got {tol}")));
            }
        }
        if let Some(options) = &spec.mu {
            if !(options.tol.is_finite() && options.tol > 0.0 && options.tol < 1.0) {
                return Err(Error::argument("mu_tol", format!("must be in (0, 1), got {}", options.tol)));
            }
            if options.max_iterations == 0 {
                return Err(Error::argument("mu_max_iterations", "must be positive"));
            }
        }
        spec.noise.validate(n, spec.trials)?;
        let order = spec.model.order();
        let x0 = match &spec.x0 {
            Some(x0) => {
                if x0.len() != order {
                    return Err(Error::argument(
                        "x0",
                        format!("has length {}, expected the plant order {order}", x0.len()),
                    ));
                }
                ensure_finite("x0", x0)?;
                x0.clone()
            }
            None => vec![0.0; order],
        };
        if spec.run_in >= n {
            return Err(Error::argument(
                "run_in",
                format!("{} run-in samples leave no command sample in a horizon of {n} samples", spec.run_in),
            ));
        }
        if let Some(d) = &spec.disturbance {
            ensure_len("disturbance", d, n)?;
            ensure_finite("disturbance", d)?;
        }
        let relative_degree = spec.model.relative_degree()?;
        let model_operator = LiftedOperator::from_plant(&spec.model, n)?;
        // Each law prepared once (e.g. the norm-optimal gains, which must exist), for every run.
        let precomputed = spec
            .laws
            .iter()
            .map(|law| LawRunner::new(law, &model_operator).map(|r| r.precomputed()))
            .collect::<Result<_>>()?;
        if spec.perturbations.iter().any(|p| matches!(p.domain, PerturbationDomain::Continuous { .. })) {
            check_continuous(&spec)?;
        }
        let sweep = Sweep { spec, model_operator, x0, relative_degree, precomputed, batching: true };
        // Every perturbed plant, before any run (cheap: a small matrix exponential at most).
        sweep
            .spec
            .perturbations
            .par_iter()
            .enumerate()
            .try_for_each(|(i, p)| sweep.perturbed_plant(p).map(|_| ()).map_err(|e| perturbation_error(i, p, e)))?;
        Ok(sweep)
    }

    /// P·L·S, the number of rows.
    pub fn rows(&self) -> usize {
        self.spec.perturbations.len() * self.spec.laws.len() * self.spec.seeds.len()
    }

    /// The spec.
    pub fn spec(&self) -> &SweepSpec {
        &self.spec
    }

    /// (perturbation, law, seed) indices of a row.
    pub fn key(&self, row: usize) -> (usize, usize, usize) {
        let (laws, seeds) = (self.spec.laws.len(), self.spec.seeds.len());
        (row / (laws * seeds), (row / seeds) % laws, row % seeds)
    }

    /// The perturbed plant of eq. 65 (discrete), checked to keep the nominal order and
    /// relative degree (eq. 49 indexes G and G′ by the same Markov parameters).
    fn perturbed_plant(&self, p: &Perturbation) -> Result<StateSpace> {
        let base = match p.domain {
            PerturbationDomain::Discrete => &self.spec.model,
            PerturbationDomain::Continuous { .. } => self.spec.continuous.as_ref().ok_or_else(|| {
                Error::argument("continuous", "a continuous-domain perturbation needs the continuous-time model")
            })?,
        };
        let plant = perturb_plant(base, &p.delta, p.domain)?;
        let l = plant.relative_degree()?;
        if l != self.relative_degree {
            return Err(Error::argument(
                "perturbations",
                format!("the perturbed plant has relative degree {l}, the nominal {}", self.relative_degree),
            ));
        }
        Ok(plant)
    }

    /// μ of one perturbation and its status.
    fn mu_of(&self, p: &Perturbation, options: &SpectralOptions) -> (f64, u8) {
        let n = self.spec.reference.len();
        let measured = self
            .perturbed_plant(p)
            .and_then(|plant| uncertainty_column_from_plants(&self.spec.model, &plant, n))
            .and_then(|column| uncertainty_measure(&column, options));
        match measured {
            Ok((mu, _)) if mu.estimate.is_finite() => (mu.estimate, MU_COMPUTED),
            _ => (f64::NAN, MU_FAILED),
        }
    }

    /// The trial options of every run.
    fn options(&self) -> TrialOptions {
        TrialOptions {
            trials: self.spec.trials,
            tol: self.spec.tol,
            record_outputs: false,
            run_in: self.spec.run_in,
            // The batched lanes run the sequential recursion: every row is its run's bits.
            simulation: Simulation::Sequential,
        }
    }

    /// Run (p, s)'s own inputs: the perturbed plant's G, d (its free response from x0 plus the
    /// disturbance) and the noise with seed `seeds[s]`.
    fn run_input(&self, p: usize, s: usize) -> Result<RunInput<'_>> {
        let n = self.spec.reference.len();
        let noise = match self.spec.noise.seed() {
            Some(_) => Cow::Owned(self.spec.noise.with_seed(self.spec.seeds[s])),
            None => Cow::Borrowed(&self.spec.noise),
        };
        let plant = self.perturbed_plant(&self.spec.perturbations[p])?;
        let operator = LiftedOperator::from_plant(&plant, n)?;
        let mut free_response = plant.free_response(&self.x0, n)?;
        if let Some(d) = &self.spec.disturbance {
            free_response.iter_mut().zip(d).for_each(|(f, d)| *f += d);
        }
        Ok(RunInput { operator, free_response, noise })
    }

    /// Row `row` on the single-run path ([`run_trials_precomputed`]).
    fn run_one(&self, row: usize) -> RunSummary {
        let (p, l, s) = self.key(row);
        let (law, precomputed) = (&self.spec.laws[l], &self.precomputed[l]);
        let history = self.run_input(p, s).and_then(|input| {
            let plant = Plant { operator: &input.operator, free_response: &input.free_response };
            let (model, reference) = (&self.model_operator, &self.spec.reference);
            run_trials_precomputed(model, &plant, reference, law, precomputed, None, &input.noise, &self.options())
        });
        match history {
            Ok(h) => self.summary(&h),
            Err(e) => RunSummary::failed(e.to_string()),
        }
    }

    /// Rows `rows` (all of one law that [`batch::batches`]) in the lanes of one core
    /// ([`crate::batch`]); a run the lanes hand back is made on the single-run path.
    fn run_batched(&self, rows: &[usize]) -> Vec<(usize, RunSummary)> {
        let l = self.key(rows[0]).1;
        let options = self.options();
        let shared = batch::Shared {
            model: &self.model_operator,
            reference: &self.spec.reference,
            law: &self.spec.laws[l],
            precomputed: &self.precomputed[l],
            options: &options,
        };
        let histories = batch::run_batch(&shared, rows.len(), |k| {
            let (p, _, s) = self.key(rows[k]);
            self.run_input(p, s)
        });
        let summary = |(&row, h): (&usize, Option<TrialHistory>)| {
            (row, h.map_or_else(|| self.run_one(row), |h| self.summary(&h)))
        };
        rows.iter().zip(histories).map(summary).collect()
    }

    /// A run's row from its history.
    fn summary(&self, h: &TrialHistory) -> RunSummary {
        let e0 = h.error_norm[0];
        let ek = *h.error_norm.last().unwrap_or(&e0);
        let trials_to_tol =
            self.spec.tol.and_then(|tol| h.error_norm.iter().position(|&e| e <= tol)).map_or(-1, |j| j as i64);
        let theorem_violations = h.theorem_held.iter().filter(|&&held| !held).count();
        RunSummary {
            initial_error: e0,
            final_error: ek,
            final_relative_error: if e0 > 0.0 { ek / e0 } else { 0.0 },
            updates: h.ratio.len() as u32,
            trials_to_tol,
            max_abs_input: h.final_input.iter().fold(0.0, |m: f64, v| m.max(v.abs())),
            monotone: theorem_violations == 0,
            theorem_violations: theorem_violations as u32,
            lemma_violations: h.lemma_held.as_ref().map_or(-1, |held| held.iter().filter(|&&x| !x).count() as i64),
            stop: stop_code(h.stop),
            error: None,
        }
    }

    /// Turns the batched path ([`crate::batch`]) off (`false`) or on (the default), for the
    /// benchmark that compares them; the table is the same either way.
    #[doc(hidden)]
    pub fn set_batching(&mut self, on: bool) {
        self.batching = on;
    }

    /// Runs rows `rows` (a sub-range of `0..self.rows()`), on `threads` threads (`None`: rayon's
    /// global pool, which honours `RAYON_NUM_THREADS`).
    pub fn run(&self, rows: Range<usize>, threads: Option<usize>) -> Result<SweepTable> {
        if rows.start > rows.end || rows.end > self.rows() {
            return Err(Error::argument(
                "rows",
                format!("{}..{} is not a range within 0..{}", rows.start, rows.end, self.rows()),
            ));
        }
        match threads {
            None => Ok(self.run_in_pool(rows)),
            Some(0) => Err(Error::argument("threads", "must be ≥ 1")),
            Some(t) => {
                let pool = rayon::ThreadPoolBuilder::new()
                    .num_threads(t)
                    .build()
                    .map_err(|e| Error::Numerical(format!("could not start {t} threads: {e}")))?;
                Ok(pool.install(|| self.run_in_pool(rows)))
            }
        }
    }

    fn run_in_pool(&self, rows: Range<usize>) -> SweepTable {
        let spec = &self.spec;
        let mut table = SweepTable::default();
        if rows.is_empty() {
            return table;
        }
        // μ once per perturbation touched.
        let first = self.key(rows.start).0;
        let last = self.key(rows.end - 1).0;
        let evaluations = AtomicUsize::new(0);
        let mu: Vec<(f64, u8)> = match &spec.mu {
            Some(options) => (first..=last)
                .into_par_iter()
                .map(|p| {
                    evaluations.fetch_add(1, Ordering::Relaxed);
                    self.mu_of(&spec.perturbations[p], options)
                })
                .collect(),
            None => vec![(f64::NAN, MU_NOT_REQUESTED); last - first + 1],
        };
        // The work: single rows, and batches of up to BATCH_RUNS rows of one batched law.
        let batched: Vec<bool> = spec
            .laws
            .iter()
            .map(|law| self.batching && batch::batches(law, &spec.noise, &self.model_operator))
            .collect();
        let mut work: Vec<Work> = Vec::new();
        let mut pending: Vec<Vec<usize>> = vec![Vec::new(); spec.laws.len()];
        for row in rows.clone() {
            let l = self.key(row).1;
            if !batched[l] {
                work.push(Work::One(row));
                continue;
            }
            pending[l].push(row);
            if pending[l].len() == BATCH_RUNS {
                work.push(Work::Batch(std::mem::take(&mut pending[l])));
            }
        }
        work.extend(pending.into_iter().filter(|p| !p.is_empty()).map(Work::Batch));
        let done: Vec<Vec<(usize, RunSummary)>> = work
            .into_par_iter()
            .map(|item| match item {
                Work::One(row) => vec![(row, self.run_one(row))],
                Work::Batch(rows) => self.run_batched(&rows),
            })
            .collect();
        let mut summaries: Vec<Option<RunSummary>> = vec![None; rows.len()];
        for (row, summary) in done.into_iter().flatten() {
            summaries[row - rows.start] = Some(summary);
        }
        let summaries = summaries.into_iter().map(|s| s.expect("every row is run once"));

        let count = rows.len();
        let t = &mut table;
        t.mu_evaluations = evaluations.into_inner();
        macro_rules! reserve {
            ($($c:ident),*) => { $( t.$c.reserve_exact(count); )* };
        }
        reserve!(
            row,
            perturbation,
            law,
            seed,
            delta_a,
            delta_b,
            delta_c,
            continuous,
            mu,
            mu_status,
            initial_error,
            final_error,
            final_relative_error,
            updates,
            trials_to_tol,
            max_abs_input,
            monotone,
            theorem_violations,
            lemma_violations,
            stop
        );
        for (row, summary) in rows.zip(summaries) {
            let (p, l, s) = self.key(row);
            let perturbation = &spec.perturbations[p];
            let (mu_value, mu_status) = mu[p - first];
            t.row.push(row as u64);
            t.perturbation.push(p as u64);
            t.law.push(l as u32);
            t.seed.push(spec.seeds[s]);
            t.delta_a.push(perturbation.delta.delta_a);
            t.delta_b.push(perturbation.delta.delta_b);
            t.delta_c.push(perturbation.delta.delta_c);
            t.continuous.push(matches!(perturbation.domain, PerturbationDomain::Continuous { .. }));
            t.mu.push(mu_value);
            t.mu_status.push(mu_status);
            t.initial_error.push(summary.initial_error);
            t.final_error.push(summary.final_error);
            t.final_relative_error.push(summary.final_relative_error);
            t.updates.push(summary.updates);
            t.trials_to_tol.push(summary.trials_to_tol);
            t.max_abs_input.push(summary.max_abs_input);
            t.monotone.push(summary.monotone);
            t.theorem_violations.push(summary.theorem_violations);
            t.lemma_violations.push(summary.lemma_violations);
            t.stop.push(summary.stop);
            if let Some(message) = summary.error {
                t.errors.push((row as u64, message));
            }
        }
        table
    }
}

/// The continuous model must exist and discretise (ZOH at the perturbations' dt, which must be
/// the model's) to the nominal model.
fn check_continuous(spec: &SweepSpec) -> Result<()> {
    let continuous = spec.continuous.as_ref().ok_or_else(|| {
        Error::argument(
            "continuous",
            "a perturbation is in the continuous domain, but no continuous-time model was given",
        )
    })?;
    let dt = spec.model.dt().ok_or_else(|| {
        Error::argument("model", "has no sampling time dt, needed to discretise continuous-domain perturbations")
    })?;
    for (i, p) in spec.perturbations.iter().enumerate() {
        if let PerturbationDomain::Continuous { dt: pdt } = p.domain {
            if pdt != dt {
                return Err(Error::argument(
                    "perturbations",
                    format!("entry {i} discretises at dt = {pdt}, the model's dt is {dt}"),
                ));
            }
        }
    }
    if continuous.order() != spec.model.order() {
        return Err(Error::argument("continuous", "has a different order than the model"));
    }
    let (a, b, c, d) = continuous.matrices();
    let n = continuous.order();
    let rows = |m: &nalgebra::DMatrix<f64>| -> Vec<f64> {
        (0..m.nrows()).flat_map(|i| (0..m.ncols()).map(move |j| (i, j))).map(|ij| m[ij]).collect()
    };
    let zoh = StateSpace::siso_from_continuous(&rows(a), b.as_slice(), c.as_slice(), d[(0, 0)], dt)?;
    let (za, zb, zc, zd) = zoh.matrices();
    let (ma, mb, mc, md) = spec.model.matrices();
    let close = |x: &nalgebra::DMatrix<f64>, y: &nalgebra::DMatrix<f64>| {
        let scale = y.iter().fold(0.0f64, |m, v| m.max(v.abs())).max(f64::MIN_POSITIVE);
        x.iter().zip(y.iter()).all(|(p, q)| (p - q).abs() <= CONTINUOUS_MATCH_RTOL * scale)
    };
    if !(close(za, ma) && close(zb, mb) && close(zc, mc) && close(zd, md)) {
        return Err(Error::argument(
            "continuous",
            format!("its zero-order hold at dt = {dt} is not the model (checked to {CONTINUOUS_MATCH_RTOL:e} relative); n = {n}"),
        ));
    }
    Ok(())
}

/// Relative agreement required between the ZOH of the continuous model and the nominal model.
pub const CONTINUOUS_MATCH_RTOL: f64 = 1e-10;

#[cfg(test)]
mod tests {
    use super::*;
    use crate::laws::{LawKind, PlantConstants};
    use crate::trials::run_trials;

    const DT: f64 = 0.01;

    fn continuous() -> StateSpace {
        StateSpace::siso(&[-1.0, 1.0, -10.0, -2.0], &[0.5, 5.0], &[0.0, 1.0], 0.0, None).unwrap()
    }

    fn model() -> StateSpace {
        let c = continuous();
        let (a, b, cc, d) = c.matrices();
        let a_rows: Vec<f64> = (0..2).flat_map(|i| (0..2).map(move |j| (i, j))).map(|ij| a[ij]).collect();
        StateSpace::siso_from_continuous(&a_rows, b.as_slice(), cc.as_slice(), d[(0, 0)], DT).unwrap()
    }

    fn laws(model: &StateSpace, n: usize) -> Vec<Law> {
        let op = LiftedOperator::from_plant(model, n).unwrap();
        let b = crate::spectral::spectral_bounds(&op, &SpectralOptions::default()).unwrap();
        let constants = PlantConstants::new(b.s2.estimate, b.lambda_max.estimate, b.lambda_min.estimate).unwrap();
        vec![
            Law::new(LawKind::OwensFeng { w: 0.1 }, None).unwrap(),
            Law::new(LawKind::adaptive_as_printed(1.0, constants), None).unwrap(),
            Law::new(LawKind::NormOptimal { w: 1.0, input_weight: 0.0 }, Some(5.0)).unwrap(),
        ]
    }

    fn spec(n: usize, perturbations: Vec<Perturbation>, seeds: Vec<u64>) -> SweepSpec {
        let model = model();
        let reference: Vec<f64> = (0..n).map(|i| (i as f64 * 0.05).sin()).collect();
        SweepSpec {
            laws: laws(&model, n),
            model,
            continuous: Some(continuous()),
            reference,
            x0: Some(vec![0.0, 0.1]),
            disturbance: Some((0..n).map(|i| 0.01 * (i as f64 * 0.3).cos()).collect()),
            perturbations,
            noise: MeasurementNoise::Gaussian { variance: 1e-4, seed: 0, same_every_trial: false },
            seeds,
            trials: 25,
            tol: Some(0.5),
            mu: Some(SpectralOptions::default()),
            run_in: 0,
        }
    }

    fn mixed(bounds: [f64; 3]) -> Vec<Perturbation> {
        let mut out: Vec<Perturbation> = box_vertices(bounds)
            .unwrap()
            .into_iter()
            .map(|delta| Perturbation { delta, domain: PerturbationDomain::Continuous { dt: DT } })
            .collect();
        out.extend(
            random_box(bounds, 3, 7)
                .unwrap()
                .into_iter()
                .map(|delta| Perturbation { delta, domain: PerturbationDomain::Discrete }),
        );
        out
    }

    #[test]
    fn stop_codes_name_their_reasons_and_error_keeps_code_5() {
        for reason in StopReason::ALL {
            assert_eq!(STOP_NAMES[stop_code(reason) as usize], reason.name());
        }
        assert_eq!(STOP_NAMES[STOP_ERROR as usize], "error");
        assert_eq!(STOP_ERROR, 5); // the code of tables saved before "infeasible" existed
    }

    #[test]
    fn rows_equal_run_trials_one_by_one() {
        let n = 120;
        let sweep = Sweep::new(spec(n, mixed([0.2, 0.1, 0.1]), vec![3, 11])).unwrap();
        let table = sweep.run(0..sweep.rows(), Some(2)).unwrap();
        assert_eq!(table.row.len(), 11 * 3 * 2);
        assert_eq!(table.mu_evaluations, 11);
        let s = sweep.spec();
        for k in 0..table.row.len() {
            let (p, l, si) = sweep.key(k);
            assert_eq!((table.perturbation[k], table.law[k] as usize, table.seed[k]), (p as u64, l, s.seeds[si]));
            let pert = &s.perturbations[p];
            let base = if matches!(pert.domain, PerturbationDomain::Continuous { .. }) {
                s.continuous.as_ref().unwrap()
            } else {
                &s.model
            };
            let plant = perturb_plant(base, &pert.delta, pert.domain).unwrap();
            let op = LiftedOperator::from_plant(&plant, n).unwrap();
            let mut d = plant.free_response(&[0.0, 0.1], n).unwrap();
            d.iter_mut().zip(s.disturbance.as_ref().unwrap()).for_each(|(f, d)| *f += d);
            let noise = MeasurementNoise::Gaussian { variance: 1e-4, seed: s.seeds[si], same_every_trial: false };
            let opts = TrialOptions {
                trials: 25,
                tol: Some(0.5),
                record_outputs: false,
                run_in: 0,
                simulation: Simulation::Auto,
            };
            let h = run_trials(
                &LiftedOperator::from_plant(&s.model, n).unwrap(),
                &Plant { operator: &op, free_response: &d },
                &s.reference,
                &s.laws[l],
                None,
                &noise,
                &opts,
            )
            .unwrap();
            assert_eq!(table.initial_error[k], h.error_norm[0]);
            assert_eq!(table.final_error[k], *h.error_norm.last().unwrap());
            assert_eq!(table.updates[k] as usize, h.ratio.len());
            assert_eq!(table.stop[k], stop_code(h.stop));
            assert_eq!(table.monotone[k], h.theorem_held.iter().all(|&t| t));
            assert_eq!(table.max_abs_input[k], h.final_input.iter().fold(0.0, |m: f64, v| m.max(v.abs())));
            let ttt = h.error_norm.iter().position(|&e| e <= 0.5).map_or(-1, |j| j as i64);
            assert_eq!(table.trials_to_tol[k], ttt);
            assert_eq!(
                table.lemma_violations[k],
                h.lemma_held.as_ref().map_or(-1, |v| v.iter().filter(|&&x| !x).count() as i64)
            );
            let column = uncertainty_column_from_plants(&s.model, &plant, n).unwrap();
            let (mu, _) = uncertainty_measure(&column, &SpectralOptions::default()).unwrap();
            assert_eq!(table.mu[k], mu.estimate);
            assert_eq!(table.mu_status[k], MU_COMPUTED);
        }
        assert!(table.errors.is_empty());
    }

    #[test]
    fn same_table_for_any_thread_count_and_split() {
        let sweep = Sweep::new(spec(80, mixed([0.2, 0.1, 0.0]), vec![1, 2])).unwrap();
        let rows = sweep.rows();
        let one = sweep.run(0..rows, Some(1)).unwrap();
        let three = sweep.run(0..rows, Some(3)).unwrap();
        assert_eq!(one, three);
        // Split into ranges that cut perturbations in the middle, then glued.
        let mut glued = SweepTable::default();
        for range in [0..5, 5..6, 6..17, 17..rows] {
            let part = sweep.run(range, Some(2)).unwrap();
            glued.row.extend(part.row);
            glued.final_error.extend(part.final_error);
            glued.mu.extend(part.mu);
            glued.stop.extend(part.stop);
        }
        assert_eq!(glued.row, one.row);
        assert_eq!(glued.final_error, one.final_error);
        assert_eq!(glued.stop, one.stop);
        assert!(glued.mu.iter().zip(&one.mu).all(|(a, b)| a == b));
        assert!(sweep.run(3..3, None).unwrap().row.is_empty());
    }

    /// The table's columns with every f64 as its bits (NaN rows compare too).
    fn bits(t: &SweepTable) -> (Vec<Vec<u64>>, SweepTable) {
        let floats = [&t.mu, &t.initial_error, &t.final_error, &t.final_relative_error, &t.max_abs_input];
        let bits = floats.iter().map(|c| c.iter().map(|v| v.to_bits()).collect()).collect();
        let rest = SweepTable {
            mu: vec![],
            initial_error: vec![],
            final_error: vec![],
            final_relative_error: vec![],
            max_abs_input: vec![],
            ..t.clone()
        };
        (bits, rest)
    }

    #[test]
    fn batched_rows_equal_the_single_run_rows_bit_for_bit() {
        // Both batched laws, the adaptive one and norm-optimal ILC (two weightings, ρ = 0 and
        // ρ > 0, with the input box when there is one).
        // 7 perturbations × 3 seeds = 21 adaptive runs (lanes of 8, refilled: not a multiple of
        // the batch), stopping at different trials (tol), one diverging (C flipped), one whose
        // second trial overflows (A unstable, x0 = 0: handed back to the single-run path), one
        // that cannot start (its Markov parameters overflow), on a plant where the law converges
        // (so that tol stops runs); with Gaussian noise, without
        // noise, with a run-in and an input box.
        let n = 1200;
        let discrete = |delta_a, delta_b, delta_c| Perturbation {
            delta: RelativePerturbation { delta_a, delta_b, delta_c },
            domain: PerturbationDomain::Discrete,
        };
        let mut perturbations: Vec<Perturbation> = random_box([0.2, 0.1, 0.1], 4, 3)
            .unwrap()
            .into_iter()
            .map(|delta| Perturbation { delta, domain: PerturbationDomain::Discrete })
            .collect();
        perturbations.extend([discrete(0.0, 0.0, -1.5), discrete(1.9, 0.0, 0.0), discrete(3.5, 0.0, 0.0)]);
        // A positive-real plant (G + Gᵀ > 0), on which the adaptive law converges.
        let positive = StateSpace::siso(&[0.5, 0.0, 0.0, 0.3], &[1.0, 1.0], &[0.5, 0.5], 0.0, Some(DT)).unwrap();
        let quiet = MeasurementNoise::None;
        let gaussian = MeasurementNoise::Gaussian { variance: 1e-3, seed: 0, same_every_trial: false };
        for (noise, seeds, run_in, limit) in [(gaussian, vec![5, 6, 7], 0, None), (quiet, vec![0], 7, Some(0.5))] {
            let make = |tol| {
                let mut s = spec(n, perturbations.clone(), seeds.clone());
                let own = laws(&positive, n);
                let limited = Law::new(own[1].kind.clone(), limit).unwrap();
                let noilc = Law::new(LawKind::NormOptimal { w: 1.0, input_weight: 0.0 }, limit).unwrap();
                let weighted = Law::new(LawKind::NormOptimal { w: 0.5, input_weight: 0.1 }, limit).unwrap();
                (s.model, s.continuous, s.laws) =
                    (positive.clone(), None, vec![own[0].clone(), limited, noilc, weighted]);
                (s.noise, s.x0, s.mu, s.tol, s.run_in, s.trials) = (noise.clone(), None, None, tol, run_in, 40);
                Sweep::new(s).unwrap()
            };
            // tol: the median over the batched runs of their least ‖E_j‖ (j ≥ 1) without tol,
            // so that about half of them stop at it, each at its own trial.
            let untilled = make(None);
            let mut least: Vec<f64> = (0..untilled.rows())
                .filter(|&row| untilled.key(row).1 >= 1)
                .filter_map(|row| {
                    let (p, l, s) = untilled.key(row);
                    let input = untilled.run_input(p, s).ok()?;
                    let plant = Plant { operator: &input.operator, free_response: &input.free_response };
                    let (model, law) = (&untilled.model_operator, &untilled.spec.laws[l]);
                    let (r, pre, options) = (&untilled.spec.reference, &untilled.precomputed[l], untilled.options());
                    let h = run_trials_precomputed(model, &plant, r, law, pre, None, &input.noise, &options).ok()?;
                    h.error_norm[1..].iter().copied().reduce(f64::min)
                })
                .collect();
            least.sort_by(f64::total_cmp);
            let mut sweep = make(Some(least[least.len() / 2]));
            for l in 1..4 {
                assert!(batch::batches(&sweep.spec.laws[l], &sweep.spec.noise, &sweep.model_operator));
            }
            let rows = sweep.rows();
            let batched = sweep.run(0..rows, Some(2)).unwrap();
            sweep.set_batching(false);
            let single = sweep.run(0..rows, Some(1)).unwrap();
            assert_eq!(bits(&batched), bits(&single));
            // The cases named above are there (adaptive rows).
            let adaptive_rows: Vec<usize> = (0..rows).filter(|&k| batched.law[k] == 1).collect();
            let stops: std::collections::BTreeSet<u8> = adaptive_rows.iter().map(|&k| batched.stop[k]).collect();
            let updates: std::collections::BTreeSet<u32> = adaptive_rows.iter().map(|&k| batched.updates[k]).collect();
            assert!(stops.contains(&stop_code(StopReason::Tolerance)), "{stops:?} {updates:?}");
            assert!(stops.contains(&stop_code(StopReason::Diverged)), "{stops:?} {updates:?}");
            assert!(stops.contains(&STOP_ERROR), "{stops:?} {updates:?}");
            assert!(updates.len() >= 4, "{updates:?}");
            // The norm-optimal rows (ρ > 0 has a higher error floor than tol: it runs every
            // trial) stop at tol at different trials, diverge, or cannot start.
            let noilc_rows: Vec<usize> = (0..rows).filter(|&k| batched.law[k] >= 2).collect();
            let stops: std::collections::BTreeSet<u8> = noilc_rows.iter().map(|&k| batched.stop[k]).collect();
            let updates: std::collections::BTreeSet<u32> = noilc_rows.iter().map(|&k| batched.updates[k]).collect();
            for stop in [StopReason::Tolerance, StopReason::Trials, StopReason::Diverged] {
                assert!(stops.contains(&stop_code(stop)), "{stops:?} {updates:?}");
            }
            assert!(stops.contains(&STOP_ERROR), "{stops:?} {updates:?}");
            assert!(updates.len() >= 4, "{updates:?}");
        }
    }

    #[test]
    fn bad_input_is_refused_before_any_run() {
        let ok = || spec(40, mixed([0.1, 0.1, 0.1]), vec![0]);
        let argument = |s: SweepSpec, name: &str| match Sweep::new(s) {
            Err(Error::Argument { argument, .. }) => assert_eq!(argument, name),
            Err(other) => panic!("{name}: {other:?}"),
            Ok(_) => panic!("{name}: accepted"),
        };
        argument(SweepSpec { perturbations: vec![], ..ok() }, "perturbations");
        argument(SweepSpec { laws: vec![], ..ok() }, "laws");
        argument(SweepSpec { seeds: vec![], ..ok() }, "seeds");
        argument(SweepSpec { noise: MeasurementNoise::None, seeds: vec![1, 2], ..ok() }, "seeds");
        argument(SweepSpec { reference: vec![], ..ok() }, "reference");
        argument(SweepSpec { reference: vec![f64::NAN; 40], ..ok() }, "reference");
        argument(SweepSpec { x0: Some(vec![0.0; 3]), ..ok() }, "x0");
        argument(SweepSpec { disturbance: Some(vec![0.0; 39]), ..ok() }, "disturbance");
        argument(SweepSpec { disturbance: Some(vec![f64::INFINITY; 40]), ..ok() }, "disturbance");
        argument(SweepSpec { tol: Some(-1.0), ..ok() }, "tol");
        argument(SweepSpec { continuous: None, ..ok() }, "continuous");
        argument(SweepSpec { noise: MeasurementNoise::Fixed(vec![0.0; 3]), ..ok() }, "noise");
        let wrong_continuous =
            StateSpace::siso(&[-2.0, 1.0, -10.0, -2.0], &[0.5, 5.0], &[0.0, 1.0], 0.0, None).unwrap();
        argument(SweepSpec { continuous: Some(wrong_continuous), ..ok() }, "continuous");
        // The last perturbation is bad: still refused before any run.
        let mut bad = ok();
        let last = Perturbation {
            delta: RelativePerturbation { delta_a: 0.0, delta_b: -1.0, delta_c: 0.0 },
            domain: PerturbationDomain::Discrete,
        };
        bad.perturbations.push(last);
        argument(bad, "perturbations");
        let mut bad = ok();
        bad.perturbations[0].domain = PerturbationDomain::Continuous { dt: 0.02 };
        argument(bad, "perturbations");
        let mut bad = ok();
        bad.perturbations[1].delta.delta_a = f64::INFINITY;
        argument(bad, "perturbations");
        let sweep = Sweep::new(ok()).unwrap();
        assert!(matches!(sweep.run(0..sweep.rows() + 1, None), Err(Error::Argument { .. })));
        assert!(matches!(sweep.run(0..1, Some(0)), Err(Error::Argument { .. })));
    }

    #[test]
    fn a_run_that_overflows_is_recorded_not_fatal() {
        // A perturbed A with spectral radius > 1 over a long horizon: the first output overflows.
        let mut s = spec(40, vec![], vec![0]);
        s.model = StateSpace::siso(&[0.9], &[1.0], &[1.0], 0.0, Some(DT)).unwrap();
        s.continuous = None;
        s.x0 = Some(vec![1.0]);
        s.reference = vec![0.0; 5000];
        s.disturbance = None;
        s.laws = vec![Law::new(LawKind::OwensFeng { w: 1.0 }, None).unwrap()];
        s.perturbations = vec![
            Perturbation {
                delta: RelativePerturbation { delta_a: 0.0, delta_b: 0.0, delta_c: 0.0 },
                domain: PerturbationDomain::Discrete,
            },
            Perturbation {
                delta: RelativePerturbation { delta_a: 1.5, delta_b: 0.0, delta_c: 0.0 },
                domain: PerturbationDomain::Discrete,
            },
        ];
        s.mu = Some(SpectralOptions::default());
        let sweep = Sweep::new(s).unwrap();
        let t = sweep.run(0..2, None).unwrap();
        assert_ne!(t.stop[0], STOP_ERROR);
        assert_eq!(t.stop[1], STOP_ERROR);
        assert!(t.final_error[1].is_nan());
        assert_eq!(t.errors.len(), 1);
        assert_eq!(t.errors[0].0, 1);
        assert_eq!(t.mu_status[1], MU_FAILED);
        assert!(t.mu[1].is_nan());
    }
}
