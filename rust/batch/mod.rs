//! Batched runs: [`LANES`] runs of a sweep advance together, one in each f64 lane of one core's
//! SIMD registers (struct of arrays over runs), so that one core's sweep throughput is several
//! times its single-run throughput.
//!
//! # Why
//!
//! A single run's fused trial (the update, the plant's recursion, d, the noise, e = r − y and
//! ‖E‖² in one pass, `measure_updated` of [`crate::trials`]) is bound by the latency of the
//! recursion's dependency chain s(i) → s(i+1) (a few multiply–add latencies a sample), not by
//! the arithmetic: the SIMD units sit mostly idle. L independent runs — each its own perturbed
//! plant, noise seed, β_j and ‖E_j‖² — fill the lanes: one vector instruction does the same step
//! of L runs, at about the latency one run needs.
//!
//! # Which runs
//!
//! The runs of a law whose update needs nothing of E_j but ‖E_j‖²
//! ([`LawRunner::plans_from_norm`]: the adaptive law with Ψ_j of eq. 30, the law of the
//! robustness sweeps), and of norm-optimal ILC ([`LawRunner::is_norm_optimal`]: its update
//! needs the lane's U_j and E_j and the Riccati gains of the nominal model, which every run of a
//! sweep shares), on a time-invariant single-input single-output plant and model of order ≤ 4
//! (HSSV: 2), with no noise or [`MeasurementNoise::Gaussian`] ([`batches`]). Every other law
//! keeps the single-run path ([`crate::trials::run_trials`]).
//!
//! # Lane layout
//!
//! Lane l of a batch holds one run. Per sample i the L runs' values are one `[f64; L]`
//! (struct of arrays over runs, sample-major, lane-minor): three N×L arrays U (`u[i][l]`),
//! E (`e[i][l]`) and d (`d[i][l]`, the run's free response plus the disturbance). The plants'
//! coefficients are coefficient-major, lane-minor (`a[r][k][l]`, `b[r][l]`, `c[k][l]`,
//! `d_l[l]`), and so are the states s(i) and the two sums of e² a trial carries. The noise of a
//! trial is drawn per lane a block of [`BLOCK`] samples at a time (lane-major, L×B, in L1):
//! entries `first …` of the table the single run draws ([`crate::noise::gaussian_block`]).
//!
//! # The maths
//!
//! Trial j + 1 of lane l, with β = β_{j+1} of lane l, for i = 0 … N−1 from s(0) = 0 (the plant
//! recursion of [`crate::plant::LiftedRealization`], the sensor of [`crate::trials`]):
//!
//! ```text
//! u_i ← clamp(u_i + β e_i, ±u_max)                  U_j → U_{j+1} (eq. 8), in place   (B1)
//! g_i = D_l u_i + C_l s(i)                          the G-part of y_i                  (B2)
//! y_i = (g_i + d_i) + Q_{j+1}(i),   e_i ← r_i − y_i  E_j → E_{j+1} (eqs. 12, 61)         (B3)
//! ‖E_{j+1}‖²: e_i² added to the run-in's or the command's sum (T1 of crate::trials)   (B4)
//! s(i+1) = flush(A s(i) + B u_i)                    (STATE_FLUSH)                      (B5)
//! ```
//!
//! For norm-optimal ILC, (B1) is the update of [`crate::norm_optimal`] in two sweeps over the
//! horizon, with the model's gains (shared) and each lane's own state: first the backward sweep
//! (N7, N10) of every lane, f(i) from E_j(i) and β_i = −ρ U_j(i), i = N−1 … 0 (B0); then, inside
//! the trial's loop, the forward sweep (N9, N10) from f(i) and the box, U_{j+1}(i) =
//! clamp(U_j(i) + Δ_i) (B1'). Both run [`crate::norm_optimal::SisoSweeps`]' steps, the single
//! run's functions written once over [`crate::plant::Real`] (an f64, or the L lanes).
//!
//! U and E are updated in place: (B1) reads E_j only at sample i, before (B3) overwrites it.
//! Each lane performs the single run's IEEE operations in its order (the very functions:
//! `updated_input`, `dot`, `flush_tiny`), so a lane's trial is the single run's bit for bit.
//!
//! Between trials each lane runs the single-run bookkeeping itself, not a copy: the run's
//! [`TrialBook`] (stopping rules, the certificate of eqs. 31 and 37, the history) and
//! [`LawRunner::plan_from_norm`] (β_{j+1}, ρ²_{j+1}, J, F_{j+1} of eqs. 26–30 from ‖E_j‖²).
//! Trial 0 of each run is measured by the single run's sensor.
//!
//! # Stopped lanes
//!
//! A run stops at its own trial (tol, divergence, F_j = 0, the last trial); its lane takes the
//! next run of the batch (refill), and when none is left it idles with zero coefficients and
//! β = 0 (masked: nothing of it is read; the norm-optimal sweeps of an idle lane run on the
//! stale U and E of its last run, finite or not, and are not read either). A run that cannot
//! finish bit for bit in a lane — its set-up or first trial fails, or its next trial overflows
//! (then the single run ends "diverged" with U_j as final input, which the in-place update has
//! overwritten) — is handed back (`None`) and run on the single-run path. Results depend on a
//! run's own inputs only, so a sweep's table is the same for any batching, thread count or
//! split.
//!
//! # Memory
//!
//! Per batch (one per worker thread at a time): the three N×L arrays (four for norm-optimal
//! ILC: f), L noise blocks, three N-vectors for trial 0, and each lane's run history (as
//! [`crate::trials::run_trials`]'s): for N = 5000 and L = 8 about 1 MB. Nothing is N².

mod kernel;

use std::borrow::Cow;

use kernel::{BlockSignals, CoefficientsAny, Lanes, SweepsAny, TrialConstants};

use crate::error::Result;
use crate::laws::{Law, LawRunner, Precomputed, StepRecord};
use crate::lifted::{LiftedOperator, LinearOperator};
use crate::noise::{gaussian_block, MeasurementNoise, TrialNoise};
use crate::plant::Simulation;
use crate::trials::{Sensor, StopReason, TrialBook, TrialHistory, TrialOptions};

/// Runs a batch advances together: the f64 lanes of an AVX-512 register.
pub const LANES: usize = 8;

/// Samples of a trial's noise drawn per lane at a time.
pub const BLOCK: usize = 256;

/// What the runs of a batch share: the nominal model, r, the law (with its precomputation) and
/// the options (trials, tol, run-in; outputs are not recorded).
pub(crate) struct Shared<'a> {
    pub(crate) model: &'a LiftedOperator,
    pub(crate) reference: &'a [f64],
    pub(crate) law: &'a Law,
    pub(crate) precomputed: &'a Precomputed,
    pub(crate) options: &'a TrialOptions,
}

/// One run's own inputs: the plant's G (from a state-space plant), d (free response plus
/// disturbance) and the noise (seeded).
pub(crate) struct RunInput<'a> {
    pub(crate) operator: LiftedOperator,
    pub(crate) free_response: Vec<f64>,
    pub(crate) noise: Cow<'a, MeasurementNoise>,
}

/// True when runs of `law` on plants like `model` with noise like `noise` run in lanes (see
/// "Which runs" in the module documentation).
pub(crate) fn batches(law: &Law, noise: &MeasurementNoise, model: &LiftedOperator) -> bool {
    (LawRunner::plans_from_norm(law) || LawRunner::is_norm_optimal(law))
        && matches!(noise, MeasurementNoise::None | MeasurementNoise::Gaussian { .. })
        && model.realization().is_some_and(|r| r.is_siso_invariant() && CoefficientsAny::zeros(r.order()).is_some())
}

/// A run in a lane.
struct Lane<'a> {
    /// Its index among the batch's runs.
    run: usize,
    book: TrialBook,
    runner: LawRunner,
    noise: Cow<'a, MeasurementNoise>,
    /// The update in flight (trial j → j + 1).
    record: StepRecord,
}

/// What planning a lane's next update gave.
enum Plan {
    /// β_{j+1}: the lane takes part in the next trial.
    Update(f64),
    /// The run is over.
    Stopped(StopReason),
    /// The run goes back to the single-run path.
    Handed,
}

/// The batch's signals and lanes.
struct Batch<'s, 'a> {
    shared: &'s Shared<'s>,
    skip: usize,
    u: Vec<Lanes>,
    e: Vec<Lanes>,
    d: Vec<Lanes>,
    noise: Vec<f64>,
    coefficients: CoefficientsAny,
    /// The norm-optimal law's sweeps (its gains, shared by the lanes), else `None`.
    sweeps: Option<SweepsAny<'s>>,
    /// f of the norm-optimal backward sweep, per sample (empty for the adaptive law).
    f: Vec<Lanes>,
    beta: Lanes,
    lanes: [Option<Lane<'a>>; LANES],
    /// U_0, Y_0 and E_0 of a run's first trial (single-run sensor).
    first: [Vec<f64>; 3],
}

/// Runs `count` runs of `shared.law` in lanes, run k from `input(k)`; entry k of the result is
/// run k's history (the single run's, bit for bit, but for `final_output`, which is not kept:
/// empty), or `None` for a run to be made on the single-run path (see "Stopped lanes").
/// Needs [`batches`] to hold for the law, the noise and the model.
pub(crate) fn run_batch<'a>(
    shared: &Shared<'_>,
    count: usize,
    input: impl Fn(usize) -> Result<RunInput<'a>>,
) -> Vec<Option<TrialHistory>> {
    let n = shared.reference.len();
    let order = shared.model.realization().map_or(0, |r| r.order());
    let coefficients = CoefficientsAny::zeros(order).expect("run_batch: a model `batches` accepts");
    // The norm-optimal gains, once for the batch (shared, as by every lane's runner).
    let noilc = LawRunner::is_norm_optimal(shared.law)
        .then(|| LawRunner::with_precomputed(shared.law, shared.model, shared.precomputed));
    let sweeps = match &noilc {
        None => None,
        Some(runner) => match runner.as_ref().ok().and_then(LawRunner::norm_optimal).and_then(SweepsAny::new) {
            Some(sweeps) => Some(sweeps),
            None => return (0..count).map(|_| None).collect(), // every run on the single-run path
        },
    };
    let mut batch = Batch {
        shared,
        skip: shared.options.run_in * shared.model.outputs(),
        u: vec![[0.0; LANES]; n],
        e: vec![[0.0; LANES]; n],
        d: vec![[0.0; LANES]; n],
        noise: vec![0.0; LANES * BLOCK],
        coefficients,
        sweeps,
        f: if sweeps.is_some() { vec![[0.0; LANES]; n] } else { Vec::new() },
        beta: [0.0; LANES],
        lanes: std::array::from_fn(|_| None),
        first: std::array::from_fn(|_| vec![0.0; n]),
    };
    let mut out: Vec<Option<TrialHistory>> = (0..count).map(|_| None).collect();
    let mut next = 0;
    loop {
        for l in 0..LANES {
            // Plan lane l's next update, refilling it while runs stop before one.
            loop {
                if batch.lanes[l].is_none() {
                    if next == count {
                        batch.idle(l);
                        break;
                    }
                    next += 1;
                    match input(next - 1) {
                        Ok(run) => batch.start(l, next - 1, run),
                        Err(_) => continue,
                    }
                    if batch.lanes[l].is_none() {
                        continue;
                    }
                }
                match batch.plan(l) {
                    Plan::Update(beta) => {
                        batch.beta[l] = beta;
                        break;
                    }
                    Plan::Stopped(stop) => {
                        let (run, history) = batch.finish(l, stop);
                        out[run] = Some(history);
                    }
                    Plan::Handed => batch.lanes[l] = None,
                }
            }
        }
        if batch.lanes.iter().all(Option::is_none) {
            return out;
        }
        batch.trial();
    }
}

impl<'a> Batch<'_, 'a> {
    /// Starts run `run` in lane `l`: its first trial (single-run sensor), its signals into the
    /// lane's columns, its plant into the lane's coefficients. The lane stays empty when the
    /// run must go the single-run way.
    fn start(&mut self, l: usize, run: usize, input: RunInput<'a>) {
        let Shared { model, reference, law, precomputed, options } = *self.shared;
        let RunInput { operator, free_response, noise } = input;
        let Some(realization) = operator.realization().filter(|r| r.is_siso_invariant()) else { return };
        let Ok((a, b, c, d)) = realization.invariant_matrices("plant", "a batched run") else { return };
        if realization.order() != model.realization().map_or(0, |r| r.order()) {
            return;
        }
        let (Ok(runner), Ok(mut book)) =
            (LawRunner::with_precomputed(law, model, precomputed), TrialBook::new(law, options))
        else {
            return;
        };
        let sensor = Sensor::new(&free_response, &noise, reference, self.skip, Simulation::Sequential);
        let [u0, y0, e0] = &mut self.first;
        u0.fill(0.0); // U_0 = 0, as run_trials without u0
        if book.start(sensor.measure(&operator, 0, u0, y0, e0)).is_err() {
            return;
        }
        for (i, (u, e)) in self.u.iter_mut().zip(self.e.iter_mut()).enumerate() {
            u[l] = u0[i];
            e[l] = e0[i];
            self.d[i][l] = free_response[i];
        }
        self.coefficients.set(l, Some((a, b, c, d[0])));
        self.lanes[l] = Some(Lane { run, book, runner, noise, record: StepRecord::default() });
    }

    /// Lane `l` idles: zero coefficients, β = 0.
    fn idle(&mut self, l: usize) {
        self.coefficients.set(l, None);
        self.beta[l] = 0.0;
    }

    /// The next update of lane `l`'s run, as the single-run loop plans it.
    fn plan(&mut self, l: usize) -> Plan {
        let lane = self.lanes[l].as_mut().expect("plan: an occupied lane");
        if let Some(stop) = lane.book.stop_before_update() {
            return Plan::Stopped(stop);
        }
        let e2_law = lane.book.e2_law;
        // The norm-optimal plan records nothing; its update is the sweeps of `trial`.
        let planned =
            if self.sweeps.is_some() { Ok((StepRecord::default(), 0.0)) } else { lane.runner.plan_from_norm(e2_law) };
        match lane.book.planned(planned, &lane.runner) {
            Ok(Ok((record, beta))) => {
                lane.record = record;
                Plan::Update(beta)
            }
            Ok(Err(stop)) => Plan::Stopped(stop),
            Err(_) => Plan::Handed,
        }
    }

    /// Lane `l`'s run stopped for `stop` with U_j and E_j in its columns: (run, history).
    fn finish(&mut self, l: usize, stop: StopReason) -> (usize, TrialHistory) {
        let lane = self.lanes[l].take().expect("finish: an occupied lane");
        let column = |signal: &[Lanes]| signal.iter().map(|v| v[l]).collect::<Vec<f64>>();
        let history = lane.book.into_history(stop, column(&self.u), Vec::new(), column(&self.e));
        (lane.run, history)
    }

    /// One trial of every occupied lane ((B1)–(B5), a block at a time), then each lane's
    /// bookkeeping; a lane whose trial overflowed is handed back.
    fn trial(&mut self) {
        let n = self.shared.reference.len();
        let constants = TrialConstants { beta: self.beta, limit: self.shared.law.input_limit, skip: self.skip };
        // Each lane's noise of its trial j + 1 (all lanes share the noise's kind).
        let noises: [TrialNoise<'_>; LANES] = std::array::from_fn(|l| match &self.lanes[l] {
            Some(lane) => lane.noise.for_trial(lane.book.updates() + 1, n),
            None => TrialNoise::None,
        });
        let noisy = noises.iter().any(|q| matches!(q, TrialNoise::Gaussian { .. }));
        if let Some(sweeps) = &self.sweeps {
            kernel::backward_dyn(sweeps, &self.u, &self.e, &mut self.f); // (B0)
        }
        let mut carry = self.coefficients.start();
        for first in (0..n).step_by(BLOCK) {
            let end = (first + BLOCK).min(n);
            for (l, q) in noises.iter().enumerate() {
                if let TrialNoise::Gaussian { sigma, key } = *q {
                    gaussian_block(sigma, key, first, &mut self.noise[l * BLOCK..l * BLOCK + end - first]);
                }
            }
            let signals = BlockSignals {
                first,
                r: &self.shared.reference[first..end],
                d: &self.d[first..end],
                noise: noisy.then_some((&self.noise[..], BLOCK)),
                u: &mut self.u[first..end],
                e: &mut self.e[first..end],
            };
            match &self.sweeps {
                None => kernel::block_dyn(&self.coefficients, &constants, &mut carry, signals),
                Some(sweeps) => {
                    kernel::norm_optimal_block_dyn(&self.coefficients, sweeps, &self.f, &constants, &mut carry, signals)
                }
            }
        }
        for (l, slot) in self.lanes.iter_mut().enumerate() {
            if let Some(lane) = slot {
                // The law's cost J is in its record (eq. 26): what run_trials records for it.
                match lane.book.record(&lane.record, lane.record.cost, carry.norms(l)) {
                    Ok(None) => {}
                    Ok(Some(_)) | Err(_) => *slot = None,
                }
            }
        }
    }
}
