//! Binding of [`crate::sweep`]: a validated `Sweep` whose row ranges run with the GIL released,
//! returning a dict of columns (the generators of perturbation sets are in `uncertainty.rs`).

use numpy::{IntoPyArray, PyReadonlyArray1};
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

use super::convert::Wrap;
use super::laws::{PyLaw, PyNoise};
use super::plant::PyPlant;
use super::{to_py_err, to_vec};
use crate::spectral::{SpectralMethod, SpectralOptions};
use crate::sweep::{
    Perturbation, Sweep, SweepSpec, SweepTable, MU_COMPUTED, MU_FAILED, MU_NOT_REQUESTED, MU_STATUS_NAMES, STOP_NAMES,
};
use crate::uncertainty::{PerturbationDomain, RelativePerturbation};

/// The columns of a sweep table, in order, with their NumPy dtypes: the one list of them
/// (`poilc_rs.sweeps.table.COLUMNS` reads it as `_core.SWEEP_COLUMNS`). Each name is a field
/// of [`SweepTable`]; `put_columns` moves those fields into the dict `run` returns.
macro_rules! sweep_columns {
    ($($name:ident: $dtype:literal),* $(,)?) => {
        const SWEEP_COLUMNS: &[(&str, &str)] = &[$((stringify!($name), $dtype)),*];

        fn put_columns<'py>(py: Python<'py>, out: &Bound<'py, PyDict>, t: &mut SweepTable) -> PyResult<()> {
            $(out.set_item(stringify!($name), std::mem::take(&mut t.$name).into_pyarray(py))?;)*
            Ok(())
        }
    };
}

sweep_columns! {
    row: "uint64",
    perturbation: "uint64",
    law: "uint32",
    seed: "uint64",
    delta_a: "float64",
    delta_b: "float64",
    delta_c: "float64",
    continuous: "bool",
    mu: "float64",
    mu_status: "uint8",
    initial_error: "float64",
    final_error: "float64",
    final_relative_error: "float64",
    updates: "uint32",
    trials_to_tol: "int64",
    max_abs_input: "float64",
    monotone: "bool",
    theorem_violations: "uint32",
    lemma_violations: "int64",
    stop: "uint8",
}

/// A validated sweep (see `rust/sweep.rs`). Built by `poilc_rs.sweep`.
#[pyclass(module = "poilc_rs._core", name = "Sweep", frozen)]
pub struct PySweep {
    inner: Sweep,
}

fn perturbations(deltas: &[f64], continuous: &[bool], dt: Option<f64>) -> PyResult<Vec<Perturbation>> {
    if deltas.len() != 3 * continuous.len() {
        return Err(PyValueError::new_err(format!(
            "perturbations: {} deltas for {} domains (expected 3 a perturbation)",
            deltas.len(),
            continuous.len()
        )));
    }
    Ok(deltas
        .chunks_exact(3)
        .zip(continuous)
        .map(|(d, &c)| Perturbation {
            delta: RelativePerturbation { delta_a: d[0], delta_b: d[1], delta_c: d[2] },
            // A continuous entry without a model dt is refused by Sweep::new (dt NaN ≠ any dt).
            domain: if c {
                PerturbationDomain::Continuous { dt: dt.unwrap_or(f64::NAN) }
            } else {
                PerturbationDomain::Discrete
            },
        })
        .collect())
}

#[pymethods]
impl PySweep {
    /// Sweep(model, continuous, reference, x0, laws, deltas (flat, 3 a perturbation),
    /// continuous_domain, noise, seeds, trials, tol, disturbance, mu, mu_method, mu_tol,
    /// mu_max_iterations): validates everything (every perturbed plant) without running.
    #[new]
    #[pyo3(signature = (model, continuous, reference, x0, laws, deltas, continuous_domain, noise, seeds, trials, tol=None, disturbance=None, mu=false, mu_method=Wrap(SpectralMethod::Auto), mu_tol=crate::spectral::DEFAULT_TOL, mu_max_iterations=crate::spectral::DEFAULT_MAX_ITERATIONS, run_in=0))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        py: Python<'_>,
        model: &PyPlant,
        continuous: Option<&PyPlant>,
        reference: PyReadonlyArray1<'_, f64>,
        x0: Option<PyReadonlyArray1<'_, f64>>,
        laws: &Bound<'_, PyList>,
        deltas: PyReadonlyArray1<'_, f64>,
        continuous_domain: PyReadonlyArray1<'_, bool>,
        noise: &PyNoise,
        seeds: Vec<u64>,
        trials: usize,
        tol: Option<f64>,
        disturbance: Option<PyReadonlyArray1<'_, f64>>,
        mu: bool,
        mu_method: Wrap<SpectralMethod>,
        mu_tol: f64,
        mu_max_iterations: usize,
        run_in: usize,
    ) -> PyResult<Self> {
        let laws = laws
            .iter()
            .enumerate()
            .map(|(i, law)| {
                law.cast::<PyLaw>()
                    .map(|l| l.get().inner.clone())
                    .map_err(|_| PyTypeError::new_err(format!("laws: entry {i} is not a poilc_rs._core.Law")))
            })
            .collect::<PyResult<Vec<_>>>()?;
        let deltas = to_vec(&deltas, "perturbations")?;
        let domains = continuous_domain
            .as_slice()
            .map(|s| s.to_vec())
            .map_err(|_| PyTypeError::new_err("continuous_domain: must be a contiguous bool array"))?;
        let perturbations = perturbations(&deltas, &domains, model.inner.dt())?;
        let mu = if mu {
            Some(SpectralOptions {
                method: mu_method.0,
                tol: mu_tol,
                max_iterations: mu_max_iterations,
                ..Default::default()
            })
        } else {
            None
        };
        let spec = SweepSpec {
            model: model.inner.clone(),
            continuous: continuous.map(|c| c.inner.clone()),
            reference: to_vec(&reference, "reference")?,
            x0: x0.map(|x| to_vec(&x, "x0")).transpose()?,
            disturbance: disturbance.map(|d| to_vec(&d, "disturbance")).transpose()?,
            laws,
            perturbations,
            noise: noise.inner.clone(),
            seeds,
            trials,
            tol,
            mu,
            run_in,
        };
        let inner = py.detach(|| Sweep::new(spec)).map_err(to_py_err)?;
        Ok(PySweep { inner })
    }

    /// P·L·S.
    #[getter]
    fn rows(&self) -> usize {
        self.inner.rows()
    }

    /// Runs rows start..stop (GIL released) on `threads` threads (None: rayon's global pool);
    /// returns a dict of 1-D arrays, plus "errors" [(row, message)] and "mu_evaluations".
    #[pyo3(signature = (start, stop, threads=None))]
    fn run<'py>(
        &self,
        py: Python<'py>,
        start: usize,
        stop: usize,
        threads: Option<usize>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let mut t = py.detach(|| self.inner.run(start..stop, threads)).map_err(to_py_err)?;
        let out = PyDict::new(py);
        put_columns(py, &out, &mut t)?;
        out.set_item("errors", t.errors)?;
        out.set_item("mu_evaluations", t.mu_evaluations)?;
        Ok(out)
    }
}

pub(super) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PySweep>()?;
    m.add("SWEEP_STOP_NAMES", pyo3::types::PyTuple::new(m.py(), STOP_NAMES)?)?;
    m.add("SWEEP_COLUMNS", SWEEP_COLUMNS.to_vec())?;
    m.add("SWEEP_BATCH_RUNS", crate::sweep::BATCH_RUNS)?;
    m.add("MU_COMPUTED", MU_COMPUTED)?;
    m.add("MU_NOT_REQUESTED", MU_NOT_REQUESTED)?;
    m.add("MU_FAILED", MU_FAILED)?;
    m.add("MU_STATUS_NAMES", pyo3::types::PyTuple::new(m.py(), MU_STATUS_NAMES)?)?;
    Ok(())
}
