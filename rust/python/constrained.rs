//! Binding of [`crate::constrained::ConstrainedUpdate`] as one function (one trial), and the
//! conversion of its weights and limits that the law `ConstrainedILC` (rust/python/laws.rs)
//! shares.

use numpy::{PyArray1, PyReadonlyArray1};
use pyo3::exceptions::PyTypeError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use super::plant::PyPlant;
use super::{to_py, to_py_err, to_vec};
use crate::constrained::{ConstrainedSpec, ConstrainedUpdate, Limit, Outcome};

/// A weight or limit from Python: a float (every sample) or a 1-D float64 array (per sample).
fn limit(value: &Bound<'_, PyAny>, argument: &str) -> PyResult<Limit> {
    if let Ok(v) = value.extract::<f64>() {
        return Ok(Limit::Constant(v));
    }
    match value.extract::<PyReadonlyArray1<'_, f64>>() {
        Ok(array) => Ok(Limit::PerSample(to_vec(&array, argument)?)),
        Err(_) => Err(PyTypeError::new_err(format!("{argument}: must be a float or a 1-D float64 array"))),
    }
}

pub(super) fn optional_limit(value: Option<&Bound<'_, PyAny>>, argument: &str) -> PyResult<Option<Limit>> {
    value.map(|v| limit(v, argument)).transpose()
}

/// The weights and limits of (C1) from Python (each a float or a 1-D float64 array; a limit may
/// be None), unchecked: [`ConstrainedUpdate::new`] and [`crate::laws::check_constrained`] check
/// them.
#[allow(non_snake_case, clippy::too_many_arguments)]
pub(super) fn constrained_spec(
    Q: &Bound<'_, PyAny>,
    R: &Bound<'_, PyAny>,
    input_weight: f64,
    u_min: Option<&Bound<'_, PyAny>>,
    u_max: Option<&Bound<'_, PyAny>>,
    du_max: Option<&Bound<'_, PyAny>>,
    y_min: Option<&Bound<'_, PyAny>>,
    y_max: Option<&Bound<'_, PyAny>>,
) -> PyResult<ConstrainedSpec> {
    Ok(ConstrainedSpec {
        error_weight: limit(Q, "Q")?,
        change_weight: limit(R, "R")?,
        input_weight,
        u_min: optional_limit(u_min, "u_min")?,
        u_max: optional_limit(u_max, "u_max")?,
        du_max: optional_limit(du_max, "du_max")?,
        y_min: optional_limit(y_min, "y_min")?,
        y_max: optional_limit(y_max, "y_max")?,
    })
}

/// constrained_update(plant, u, e, y, Q, R, input_weight=0.0, u_min=None, u_max=None,
/// du_max=None, y_min=None, y_max=None) -> dict: one trial of constrained ILC (rust/constrained/,
/// eq. C1): u_next = u + Δ, Δ minimising ‖e − GΔ‖²_Q + ‖Δ‖²_R + q‖u + Δ‖² within the input, rate
/// and predicted-output (y + GΔ) limits. Weights and limits are floats or per-sample arrays.
/// Returns {"status": "solved" or "infeasible", "u": u_next (u itself when infeasible),
/// "iterations", "cost", "max_violation" (None when infeasible), "message" (None when solved)}.
#[pyfunction]
#[pyo3(name = "constrained_update")]
#[pyo3(signature = (plant, u, e, y, Q, R, input_weight=0.0, u_min=None, u_max=None, du_max=None, y_min=None, y_max=None))]
#[allow(non_snake_case, clippy::too_many_arguments)]
fn constrained_update<'py>(
    py: Python<'py>,
    plant: &PyPlant,
    u: PyReadonlyArray1<'_, f64>,
    e: PyReadonlyArray1<'_, f64>,
    y: PyReadonlyArray1<'_, f64>,
    Q: &Bound<'_, PyAny>,
    R: &Bound<'_, PyAny>,
    input_weight: f64,
    u_min: Option<&Bound<'_, PyAny>>,
    u_max: Option<&Bound<'_, PyAny>>,
    du_max: Option<&Bound<'_, PyAny>>,
    y_min: Option<&Bound<'_, PyAny>>,
    y_max: Option<&Bound<'_, PyAny>>,
) -> PyResult<Bound<'py, PyDict>> {
    let (mut u, e, y) = (to_vec(&u, "u")?, to_vec(&e, "e")?, to_vec(&y, "y")?);
    let spec = constrained_spec(Q, R, input_weight, u_min, u_max, du_max, y_min, y_max)?;
    let outcome = py
        .detach(|| {
            if u.is_empty() {
                return Err(crate::Error::argument("u", "is empty"));
            }
            let realization = plant.inner.lifted_realization()?;
            let mut update = ConstrainedUpdate::new(&realization, u.len(), &spec)?;
            update.update(&mut u, &e, &y)
        })
        .map_err(to_py_err)?;
    let result = PyDict::new(py);
    match outcome {
        Outcome::Solved(step) => {
            result.set_item("status", "solved")?;
            result.set_item("iterations", step.iterations)?;
            result.set_item("cost", step.cost)?;
            result.set_item("max_violation", step.max_violation)?;
            result.set_item("message", py.None())?;
        }
        Outcome::Infeasible(why) => {
            result.set_item("status", crate::constrained::Infeasibility::NAME)?;
            result.set_item("iterations", why.iterations)?;
            result.set_item("cost", py.None())?;
            result.set_item("max_violation", py.None())?;
            result.set_item("message", why.message())?;
        }
    }
    let u_next: Bound<'py, PyArray1<f64>> = to_py(py, u);
    result.set_item("u", u_next)?;
    Ok(result)
}

pub(super) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(constrained_update, m)?)
}
