//! Binding of [`crate::constrained::ConstrainedUpdate`] as one function (one trial), and the
//! conversion of its weights and limits that the law `ConstrainedILC` (rust/python/laws.rs)
//! shares.

use numpy::{PyArray1, PyReadonlyArray1, PyReadonlyArrayDyn, PyUntypedArrayMethods};
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use super::norm_optimal::weight_from_array;
use super::plant::PyPlant;
use super::{to_py, to_py_err, to_vec};
use crate::constrained::{ConstrainedSpec, ConstrainedUpdate, Limit, Outcome, QpWeight};

/// A per-sample weight of the gradient laws from Python: a float (every sample) or a 1-D float64
/// array (per sample); [`channel_limit`] without its 2-D form.
fn limit(value: &Bound<'_, PyAny>, argument: &str) -> PyResult<Limit> {
    match channel_limit(value, argument) {
        Ok(Limit::Table { .. }) | Err(_) => {
            Err(PyTypeError::new_err(format!("{argument}: must be a float or a 1-D float64 array")))
        }
        single => single,
    }
}

pub(super) fn optional_limit(value: Option<&Bound<'_, PyAny>>, argument: &str) -> PyResult<Option<Limit>> {
    value.map(|v| limit(v, argument)).transpose()
}

/// A limit of the constrained law from Python: a float, a 1-D float64 array (per sample for one
/// channel, per channel for several) or a 2-D (samples, channels) array.
fn channel_limit(value: &Bound<'_, PyAny>, argument: &str) -> PyResult<Limit> {
    if let Ok(v) = value.extract::<f64>() {
        return Ok(Limit::Constant(v));
    }
    let Ok(array) = value.extract::<PyReadonlyArrayDyn<'_, f64>>() else {
        return Err(PyTypeError::new_err(format!("{argument}: must be a float or a 1-D or 2-D float64 array")));
    };
    let shape = array.shape().to_vec();
    let values: Vec<f64> = array.as_array().iter().copied().collect(); // C order
    match shape.len() {
        0 => Ok(Limit::Constant(values[0])),
        1 => Ok(Limit::PerSample(values)),
        2 => Ok(Limit::Table { channels: shape[1], values }),
        _ => Err(PyValueError::new_err(format!(
            "{argument}: expected a number, one value per sample or channel (1-D) or per sample and channel \
             (2-D), got shape {shape:?}"
        ))),
    }
}

fn optional_channel_limit(value: Option<&Bound<'_, PyAny>>, argument: &str) -> PyResult<Option<Limit>> {
    value.map(|v| channel_limit(v, argument)).transpose()
}

/// A weight Q or R from Python: a float, or an array in the forms of `NormOptimalILC`
/// ([`weight_from_array`]: 1-D per sample, a square (k, k) matrix, (N, k, k) per sample) or a
/// non-square 2-D (N, k) array, one entry per sample and channel (a (k, k) array with N = k is
/// read as the matrix).
fn qp_weight(value: &Bound<'_, PyAny>, argument: &str) -> PyResult<QpWeight> {
    if let Ok(v) = value.extract::<f64>() {
        return Ok(QpWeight::from(v));
    }
    let Ok(array) = value.extract::<PyReadonlyArrayDyn<'_, f64>>() else {
        return Err(PyTypeError::new_err(format!("{argument}: must be a float or a float64 array")));
    };
    let shape = array.shape().to_vec();
    if shape.len() == 2 && shape[0] != shape[1] {
        let values: Vec<f64> = array.as_array().iter().copied().collect(); // C order
        return Ok(QpWeight::PerChannel { channels: shape[1], values });
    }
    Ok(QpWeight::Weight(weight_from_array(&array, argument)?))
}

/// The weights and limits of (C1) from Python ([`qp_weight`], [`channel_limit`]; a limit may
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
        error_weight: qp_weight(Q, "Q")?,
        change_weight: qp_weight(R, "R")?,
        input_weight,
        u_min: optional_channel_limit(u_min, "u_min")?,
        u_max: optional_channel_limit(u_max, "u_max")?,
        du_max: optional_channel_limit(du_max, "du_max")?,
        y_min: optional_channel_limit(y_min, "y_min")?,
        y_max: optional_channel_limit(y_max, "y_max")?,
    })
}

/// constrained_update(plant, u, e, y, Q, R, input_weight=0.0, u_min=None, u_max=None,
/// du_max=None, y_min=None, y_max=None) -> dict: one trial of constrained ILC (rust/constrained/,
/// eq. C1): u_next = u + Δ, Δ minimising ‖e − GΔ‖²_Q + ‖Δ‖²_R + q‖u + Δ‖² within the input, rate
/// and predicted-output (y + GΔ) limits. u, e and y are flat, time-major (N·m, N·p, N·p
/// entries); weights and limits as `ConstrainedILC` takes them.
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
            let dim = realization.samples_in("u", u.len(), realization.inputs())?;
            let mut update = ConstrainedUpdate::new(&realization, dim, &spec)?;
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
