//! Binding of [`crate::laws`], [`crate::noise`] and [`crate::trials`]: the typed law and noise
//! constructors, `run_trials`, the hardware `Learner` and `adaptive_f` (eq. 28).

use numpy::{PyArray1, PyReadonlyArray1, PyReadonlyArray2, PyReadonlyArrayDyn, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use super::constrained::{constrained_spec, optional_limit};
use super::convert::{QMode, Wrap};
use super::lifted::PyLiftedOperator;
use super::norm_optimal::weights_from_arrays;
use super::{to_py, to_py_err, to_vec};
use crate::filters::{pd_coefficients, Filter, ModelFreeMethod, SampleWeights};
use crate::laws::{
    adaptive_f, check_adaptive, check_input_limit, FSign, InitialF, Law, LawKind, Learning, PlantConstants, Psi, Step,
    StepRecord,
};
use crate::noise::MeasurementNoise;
use crate::plant::Simulation;
use crate::trials::{run_trials, Experiment, Learner, ModelFreeSnapshot, Plant, TrialOptions};

/// The plant constants of the adaptive law, checked: S² = λ_max(GᵀG) > 0 and λ_min ≤ λ_max of
/// G + Gᵀ (eq. 28), all finite.
#[pyclass(module = "poilc_rs._core", name = "PlantConstants", frozen)]
pub struct PyPlantConstants {
    inner: PlantConstants,
}

#[pymethods]
impl PyPlantConstants {
    #[new]
    fn new(s2: f64, lambda_max: f64, lambda_min: f64) -> PyResult<Self> {
        Ok(PyPlantConstants { inner: PlantConstants::new(s2, lambda_max, lambda_min).map_err(to_py_err)? })
    }
    #[getter]
    fn s2(&self) -> f64 {
        self.inner.s2
    }
    #[getter]
    fn lambda_max(&self) -> f64 {
        self.inner.lambda_max
    }
    #[getter]
    fn lambda_min(&self) -> f64 {
        self.inner.lambda_min
    }
}

/// A validated learning law (rust/laws.rs), built by one constructor a law. The classes of
/// `poilc_rs.laws` build it.
#[pyclass(module = "poilc_rs._core", name = "Law", frozen)]
pub struct PyLaw {
    pub(crate) inner: Law,
}

fn law(kind: LawKind, u_max: Option<f64>) -> PyResult<PyLaw> {
    Ok(PyLaw { inner: Law::new(kind, u_max).map_err(to_py_err)? })
}

/// `law` with the error and change weights of (W1)–(W6) of rust/filters/weights.rs (each None,
/// a float or a 1-D float64 array of one value per sample).
fn weighted(
    law: PyLaw,
    error_weight: Option<&Bound<'_, PyAny>>,
    change_weight: Option<&Bound<'_, PyAny>>,
) -> PyResult<PyLaw> {
    let weights = SampleWeights {
        error: optional_limit(error_weight, "error_weight")?,
        change: optional_limit(change_weight, "change_weight")?,
    };
    Ok(PyLaw { inner: law.inner.with_weights(weights).map_err(to_py_err)? })
}

/// Transfer-function coefficients (num, den), descending powers of z (eq. L4), as a filter
/// named `name` in errors.
type Coefficients<'py> = (PyReadonlyArray1<'py, f64>, PyReadonlyArray1<'py, f64>);

fn filter(name: &str, (num, den): &Coefficients<'_>) -> PyResult<Filter> {
    Filter::transfer_function(name, &to_vec(num, name)?, &to_vec(den, name)?).map_err(to_py_err)
}

/// A filter law (eq. F1) with the optional Q filter applied in `q_mode`.
fn filter_law(
    learning: Learning,
    q: Option<Coefficients<'_>>,
    q_mode: Wrap<QMode>,
    u_max: Option<f64>,
) -> PyResult<PyLaw> {
    let q = q.as_ref().map(|c| filter("Q", c)).transpose()?;
    law(LawKind::Filtered { learning, q, q_mode: q_mode.0.filter_mode() }, u_max)
}

#[pymethods]
impl PyLaw {
    /// Arimoto P-type ILC with the fixed gain `gain`.
    #[staticmethod]
    #[pyo3(signature = (gain, u_max=None))]
    fn ptype(gain: f64, u_max: Option<f64>) -> PyResult<Self> {
        law(LawKind::PType { gain }, u_max)
    }

    /// P-type ILC with a gain matrix Γ (m×p): u_{j+1}(i) = u_j(i) + Γ e_j(i).
    #[staticmethod]
    #[pyo3(signature = (gain, u_max=None))]
    fn ptype_matrix(gain: PyReadonlyArray2<'_, f64>, u_max: Option<f64>) -> PyResult<Self> {
        let shape = gain.shape();
        let (inputs, outputs) = (shape[0], shape[1]);
        let gain: Vec<f64> = gain.as_array().iter().copied().collect(); // C order
        law(LawKind::PTypeMatrix { gain, inputs, outputs }, u_max)
    }

    /// Owens–Feng POILC (eq. 23) with weight `w` ≥ 0.
    #[staticmethod]
    #[pyo3(signature = (w, u_max=None))]
    fn owens_feng(w: f64, u_max: Option<f64>) -> PyResult<Self> {
        law(LawKind::OwensFeng { w }, u_max)
    }

    /// Gradient POILC with weight `w` ≥ 0 and the optional error and change weights (W4).
    #[staticmethod]
    #[pyo3(signature = (w, u_max=None, error_weight=None, change_weight=None))]
    fn gradient(
        w: f64,
        u_max: Option<f64>,
        error_weight: Option<&Bound<'_, PyAny>>,
        change_weight: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        weighted(law(LawKind::Gradient { w }, u_max)?, error_weight, change_weight)
    }

    /// Norm-optimal ILC with weights `w`, `input_weight` ≥ 0, not both 0.
    #[staticmethod]
    #[pyo3(signature = (w, input_weight, u_max=None))]
    fn norm_optimal(w: f64, input_weight: f64, u_max: Option<f64>) -> PyResult<Self> {
        law(LawKind::NormOptimal { w, input_weight }, u_max)
    }

    /// Norm-optimal ILC with weights Q (error) and R (change of input): arrays of 0 (scalar),
    /// 1 (per sample), 2 ((k, k) matrix) or 3 ((N, k, k)) dimensions; None means Q = I, R = w I.
    #[staticmethod]
    #[pyo3(signature = (w, input_weight, q=None, r=None, u_max=None))]
    fn norm_optimal_weighted(
        w: f64,
        input_weight: f64,
        q: Option<PyReadonlyArrayDyn<'_, f64>>,
        r: Option<PyReadonlyArrayDyn<'_, f64>>,
        u_max: Option<f64>,
    ) -> PyResult<Self> {
        let weights = weights_from_arrays(w, input_weight, q, r)?;
        law(LawKind::NormOptimalWeighted { weights }, u_max)
    }

    /// Constrained ILC (rust/constrained/, eq. C1): weights Q, R (floats or per-sample arrays),
    /// q = `input_weight`, and input, rate and predicted-output limits (None for none).
    #[staticmethod]
    #[pyo3(signature = (Q, R, input_weight=0.0, u_min=None, u_max=None, du_max=None, y_min=None, y_max=None))]
    #[allow(non_snake_case, clippy::too_many_arguments)]
    fn constrained(
        Q: &Bound<'_, PyAny>,
        R: &Bound<'_, PyAny>,
        input_weight: f64,
        u_min: Option<&Bound<'_, PyAny>>,
        u_max: Option<&Bound<'_, PyAny>>,
        du_max: Option<&Bound<'_, PyAny>>,
        y_min: Option<&Bound<'_, PyAny>>,
        y_max: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        let spec = constrained_spec(Q, R, input_weight, u_min, u_max, du_max, y_min, y_max)?;
        law(LawKind::Constrained { spec }, None)
    }

    /// The adaptive-weight POILC (eqs. 26–30, 48) for a model with the given constants.
    #[staticmethod]
    #[pyo3(signature = (w, psi, f0, f_sign, constants, u_max=None))]
    fn adaptive(
        w: f64,
        psi: Wrap<Psi>,
        f0: Wrap<InitialF>,
        f_sign: Wrap<FSign>,
        constants: &PyPlantConstants,
        u_max: Option<f64>,
    ) -> PyResult<Self> {
        law(LawKind::Adaptive { w, psi: psi.0, f0: f0.0, f_sign: f_sign.0, constants: constants.inner }, u_max)
    }

    /// FilteredILC: U_{j+1} = Q (U_j + L E_j) with L = num/den advanced by `lead` samples and
    /// Q = q (coefficients, or None) applied in `q_mode` (eqs. F1, L1–L4).
    #[staticmethod]
    #[pyo3(signature = (l, lead, q, q_mode, u_max=None))]
    fn filtered(
        l: Coefficients<'_>,
        lead: usize,
        q: Option<Coefficients<'_>>,
        q_mode: Wrap<QMode>,
        u_max: Option<f64>,
    ) -> PyResult<Self> {
        filter_law(Learning::Filter { filter: filter("L", &l)?, lead }, q, q_mode, u_max)
    }

    /// InverseModelILC: U_{j+1} = Q (U_j + γ G⁻¹ E_j) (eq. I1), γ = `gain` > 0.
    #[staticmethod]
    #[pyo3(signature = (gain, q, q_mode, u_max=None))]
    fn inverse_model(
        gain: f64,
        q: Option<Coefficients<'_>>,
        q_mode: Wrap<QMode>,
        u_max: Option<f64>,
    ) -> PyResult<Self> {
        filter_law(Learning::Inverse { gain }, q, q_mode, u_max)
    }

    /// GradientILC: U_{j+1} = Q (U_j + β G* E_j) with a fixed step β = `step` > 0 (eqs. G1,
    /// W3), G* = R⁻¹ Gᵀ Q of the optional error and change weights.
    #[staticmethod]
    #[pyo3(signature = (step, q, q_mode, u_max=None, error_weight=None, change_weight=None))]
    fn gradient_fixed(
        step: f64,
        q: Option<Coefficients<'_>>,
        q_mode: Wrap<QMode>,
        u_max: Option<f64>,
        error_weight: Option<&Bound<'_, PyAny>>,
        change_weight: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        weighted(filter_law(Learning::Gradient { step }, q, q_mode, u_max)?, error_weight, change_weight)
    }

    /// ModelFreeILC: G* E_j (and G p for the optimal step) measured on the plant (eqs. M1–M3,
    /// W5–W6).
    #[staticmethod]
    #[pyo3(signature = (step, method, u_max=None, error_weight=None, change_weight=None))]
    fn model_free(
        step: Option<f64>,
        method: Wrap<ModelFreeMethod>,
        u_max: Option<f64>,
        error_weight: Option<&Bound<'_, PyAny>>,
        change_weight: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        weighted(law(LawKind::ModelFree { step, method: method.0 }, u_max)?, error_weight, change_weight)
    }

    /// Checks the adaptive law's own parameters, before a model gives its constants.
    #[staticmethod]
    #[pyo3(signature = (w, psi, f0, f_sign, u_max=None))]
    fn check_adaptive(
        w: f64,
        psi: Wrap<Psi>,
        f0: Wrap<InitialF>,
        f_sign: Wrap<FSign>,
        u_max: Option<f64>,
    ) -> PyResult<()> {
        let _ = (psi, f_sign); // checked by their conversion
        check_adaptive(w, f0.0).and_then(|()| check_input_limit(u_max)).map_err(to_py_err)
    }
}

/// Measurement noise (rust/noise.rs), built by one constructor a kind; its values are checked
/// when it is made, its shapes when it is used. The classes of `poilc_rs.noise` build it.
#[pyclass(module = "poilc_rs._core", name = "Noise", frozen)]
pub struct PyNoise {
    pub(crate) inner: MeasurementNoise,
}

fn noise(inner: MeasurementNoise) -> PyResult<PyNoise> {
    inner.check_values().map_err(to_py_err)?;
    Ok(PyNoise { inner })
}

#[pymethods]
impl PyNoise {
    /// No noise.
    #[staticmethod]
    fn none() -> Self {
        PyNoise { inner: MeasurementNoise::None }
    }

    /// Situation 1: the same vector every trial.
    #[staticmethod]
    fn fixed(values: PyReadonlyArray1<'_, f64>) -> PyResult<Self> {
        noise(MeasurementNoise::Fixed(to_vec(&values, "noise")?))
    }

    /// Situation 2: row j of a row-major (rows, N) array, flattened, in trial j.
    #[staticmethod]
    fn per_trial(values: PyReadonlyArray1<'_, f64>, rows: usize) -> PyResult<Self> {
        noise(MeasurementNoise::PerTrial { values: to_vec(&values, "noise")?, rows })
    }

    /// Situation 2: Q_j(i) = amplitude · sin(2π frequency i + phase + j phase_step).
    #[staticmethod]
    fn sinusoid(amplitude: f64, frequency: f64, phase: f64, phase_step: f64) -> PyResult<Self> {
        noise(MeasurementNoise::Sinusoid { amplitude, frequency, phase, phase_step })
    }

    /// Situation 3 (or 1 with `same_every_trial`): seeded Gaussian noise of `variance`.
    #[staticmethod]
    fn gaussian(variance: f64, seed: u64, same_every_trial: bool) -> PyResult<Self> {
        noise(MeasurementNoise::Gaussian { variance, seed, same_every_trial })
    }

    /// Gaussian noise with one variance per output channel (flat entry i = t·p + r gets
    /// variance `variances[r]`).
    #[staticmethod]
    fn gaussian_channels(variances: PyReadonlyArray1<'_, f64>, seed: u64, same_every_trial: bool) -> PyResult<Self> {
        noise(MeasurementNoise::GaussianChannels {
            variances: to_vec(&variances, "noise.variance")?,
            seed,
            same_every_trial,
        })
    }

    /// Checks the noise against `n` flat output entries (N·p, `channels` = p) and `trials`
    /// updates.
    #[pyo3(signature = (n, trials, channels=1))]
    fn check(&self, n: usize, trials: usize, channels: usize) -> PyResult<()> {
        self.inner.validate_channels(n, channels, trials).map_err(to_py_err)
    }
}

fn opt_array<'py>(py: Python<'py>, v: Option<Vec<f64>>) -> Option<Bound<'py, PyArray1<f64>>> {
    v.map(|v| to_py(py, v))
}

/// Runs the trial loop with the GIL released; returns a dict of arrays (None where undefined).
#[pyfunction]
#[pyo3(signature = (model, plant, free_response, reference, law, trials, u0=None, noise=None, tol=None, record_outputs=false, run_in=0, simulation=Wrap(Simulation::Auto)))]
#[allow(clippy::too_many_arguments)]
fn run_trials_core<'py>(
    py: Python<'py>,
    model: &PyLiftedOperator,
    plant: &PyLiftedOperator,
    free_response: PyReadonlyArray1<'_, f64>,
    reference: PyReadonlyArray1<'_, f64>,
    law: &PyLaw,
    trials: usize,
    u0: Option<PyReadonlyArray1<'_, f64>>,
    noise: Option<&PyNoise>,
    tol: Option<f64>,
    record_outputs: bool,
    run_in: usize,
    simulation: Wrap<Simulation>,
) -> PyResult<Bound<'py, PyDict>> {
    let d = to_vec(&free_response, "x0")?;
    let r = to_vec(&reference, "reference")?;
    let u0 = u0.map(|u| to_vec(&u, "u0")).transpose()?;
    let none = MeasurementNoise::None;
    let noise = noise.map_or(&none, |n| &n.inner);
    let options = TrialOptions { trials, tol, record_outputs, run_in, simulation: simulation.0 };
    let history = py
        .detach(|| {
            let p = Plant { operator: &plant.inner, free_response: &d };
            run_trials(&model.inner, &p, &r, &law.inner, u0.as_deref(), noise, &options)
        })
        .map_err(to_py_err)?;
    let out = PyDict::new(py);
    out.set_item("error_norm", to_py(py, history.error_norm))?;
    out.set_item("beta", opt_array(py, history.beta))?;
    out.set_item("rho_squared", opt_array(py, history.rho_squared))?;
    out.set_item("cost", opt_array(py, history.cost))?;
    out.set_item("f", opt_array(py, history.f))?;
    out.set_item("psi", opt_array(py, history.psi))?;
    out.set_item("phi", opt_array(py, history.phi))?;
    out.set_item("ratio", to_py(py, history.ratio))?;
    out.set_item("lemma_held", history.lemma_held)?;
    out.set_item("theorem_held", history.theorem_held)?;
    out.set_item("stop", Wrap(history.stop))?;
    out.set_item("final_input", to_py(py, history.final_input))?;
    out.set_item("final_output", to_py(py, history.final_output))?;
    out.set_item("final_error", to_py(py, history.final_error))?;
    out.set_item("outputs", opt_array(py, history.outputs))?;
    out.set_item("experiments", history.experiments)?;
    out.set_item("message", history.message)?;
    Ok(out)
}

/// F_{j+1} of eq. 28 from λ_max, λ_min (of G + Gᵀ) and Φ_j.
#[pyfunction]
fn adaptive_f_core(lambda_max: f64, lambda_min: f64, phi: f64) -> PyResult<f64> {
    adaptive_f(lambda_max, lambda_min, phi).map_err(to_py_err)
}

/// Trial-by-trial learner for hardware. Built by `poilc_rs.Learner`.
#[pyclass(module = "poilc_rs._core", name = "Learner")]
pub struct PyLearner {
    model: Py<PyLiftedOperator>,
    inner: Learner,
}

fn record_dict<'py>(py: Python<'py>, norm: f64, step: Step, message: Option<&str>) -> PyResult<Bound<'py, PyDict>> {
    let out = PyDict::new(py);
    out.set_item("error_norm", norm)?;
    let (record, f_zero, infeasible) = match step {
        Step::Updated(r) => (r, false, false),
        Step::FZero => (StepRecord::default(), true, false),
        Step::Infeasible => (StepRecord::default(), false, true),
        Step::NonFinite(_) | Step::Failed => unreachable!("Learner::update turns these steps into errors"),
    };
    out.set_item("f_zero", f_zero)?;
    out.set_item("limits_infeasible", infeasible)?;
    out.set_item("message", if infeasible { message } else { None })?;
    out.set_item("beta", record.beta)?;
    out.set_item("rho_squared", record.rho_squared)?;
    out.set_item("cost", record.cost)?;
    out.set_item("f", record.f)?;
    out.set_item("psi", record.psi)?;
    out.set_item("phi", record.phi)?;
    Ok(out)
}

#[pymethods]
impl PyLearner {
    #[new]
    #[pyo3(signature = (model, reference, law, u0=None))]
    fn new(
        model: Py<PyLiftedOperator>,
        reference: PyReadonlyArray1<'_, f64>,
        law: &PyLaw,
        u0: Option<PyReadonlyArray1<'_, f64>>,
    ) -> PyResult<Self> {
        let r = to_vec(&reference, "reference")?;
        let u0 = u0.map(|u| to_vec(&u, "u0")).transpose()?;
        let inner = Learner::new(&model.get().inner, &r, &law.inner, u0.as_deref()).map_err(to_py_err)?;
        Ok(PyLearner { model, inner })
    }

    fn next_input<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        to_py(py, self.inner.next_input().to_vec())
    }

    #[getter]
    fn trial(&self) -> usize {
        self.inner.trial()
    }

    #[getter]
    fn f_current(&self) -> f64 {
        self.inner.f_current()
    }

    fn update<'py>(
        &mut self,
        py: Python<'py>,
        measured_output: PyReadonlyArray1<'_, f64>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let y = to_vec(&measured_output, "measured_output")?;
        let model = self.model.clone_ref(py);
        let inner = &mut self.inner;
        let measured = inner.next_experiment();
        let (norm, step) = py.detach(|| inner.update(&model.get().inner, &y)).map_err(to_py_err)?;
        let out = record_dict(py, norm, step, self.inner.message())?;
        out.set_item("experiment", measured.name())?;
        out.set_item("experiments", self.inner.completed_experiments())?;
        Ok(out)
    }

    /// The kind of the coming measurement: "trial", "adjoint" or "step".
    #[getter]
    fn next_experiment(&self) -> &'static str {
        self.inner.next_experiment().name()
    }

    /// Plant experiments (besides trials) measured so far.
    #[getter]
    fn experiments(&self) -> u64 {
        self.inner.experiments()
    }

    /// U_j, the input of the current trial (`next_input` is U_j + δ during an experiment).
    fn trial_input<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        to_py(py, self.inner.trial_input().to_vec())
    }

    /// The mid-update state of a model-free learner as a dict (None for the other laws).
    fn saved_model_free<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyDict>>> {
        let Some(saved) = self.inner.saved_model_free() else { return Ok(None) };
        let out = PyDict::new(py);
        out.set_item("experiment", saved.next.name())?;
        out.set_item("trial_output", to_py(py, saved.trial_output))?;
        out.set_item("gradient", to_py(py, saved.gradient))?;
        out.set_item("direction", to_py(py, saved.direction))?;
        out.set_item("previous_g2", saved.previous_g2)?;
        out.set_item("experiments", saved.experiments)?;
        Ok(Some(out))
    }

    #[pyo3(signature = (experiment, trial_output, gradient, direction, previous_g2, experiments))]
    fn restore_model_free(
        &mut self,
        experiment: &str,
        trial_output: PyReadonlyArray1<'_, f64>,
        gradient: PyReadonlyArray1<'_, f64>,
        direction: PyReadonlyArray1<'_, f64>,
        previous_g2: Option<f64>,
        experiments: u64,
    ) -> PyResult<()> {
        let saved = ModelFreeSnapshot {
            next: Experiment::from_name("state.mf_experiment", experiment).map_err(to_py_err)?,
            trial_output: to_vec(&trial_output, "state.mf_trial_output")?,
            gradient: to_vec(&gradient, "state.mf_gradient")?,
            direction: to_vec(&direction, "state.mf_direction")?,
            previous_g2,
            experiments,
        };
        self.inner.restore_model_free(&saved).map_err(to_py_err)
    }

    fn restore(&mut self, trial: usize, input: PyReadonlyArray1<'_, f64>, f_current: f64) -> PyResult<()> {
        let input = to_vec(&input, "input")?;
        self.inner.restore(trial, &input, f_current).map_err(to_py_err)
    }
}

/// pd_filter(kp, kd) -> (num, den): L(z) = ((k_p + k_d) z − k_d) / z of the PD-type law (eq. P1
/// of rust/filters/update.rs), in descending powers of z.
#[pyfunction]
fn pd_filter(kp: f64, kd: f64) -> PyResult<(Vec<f64>, Vec<f64>)> {
    let (num, den) = pd_coefficients(kp, kd).map_err(to_py_err)?;
    Ok((num.to_vec(), den.to_vec()))
}

pub(super) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyPlantConstants>()?;
    m.add_class::<PyLaw>()?;
    m.add_class::<PyNoise>()?;
    m.add_class::<PyLearner>()?;
    m.add_function(wrap_pyfunction!(run_trials_core, m)?)?;
    m.add_function(wrap_pyfunction!(adaptive_f_core, m)?)?;
    m.add_function(wrap_pyfunction!(pd_filter, m)?)?;
    m.add("DIVERGENCE_FACTOR", crate::trials::DIVERGENCE_FACTOR)?;
    m.add("CERTIFICATE_RTOL", crate::trials::CERTIFICATE_RTOL)?;
    m.add("CHUNKED_MIN_SAMPLES", crate::plant::CHUNKED_MIN_SAMPLES)?;
    Ok(())
}
