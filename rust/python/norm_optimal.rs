//! Binding of [`crate::norm_optimal::NormOptimalUpdate`] as one function.

use numpy::{PyArray1, PyReadonlyArray1};
use pyo3::prelude::*;

use super::plant::PyPlant;
use super::{to_py, to_py_err, to_vec};
use crate::norm_optimal::NormOptimalUpdate;

/// norm_optimal_update(plant, u, e, w, input_weight=0.0) -> u_next: the norm-optimal ILC
/// update ((w + ρ) I + GᵀG) u_next = (w I + GᵀG) u + Gᵀ e over N = len(u) samples, exact,
/// O(N n²) (Riccati sweeps on the plant's realisation).
#[pyfunction]
#[pyo3(signature = (plant, u, e, w, input_weight=0.0))]
fn norm_optimal_update<'py>(
    py: Python<'py>,
    plant: &PyPlant,
    u: PyReadonlyArray1<'_, f64>,
    e: PyReadonlyArray1<'_, f64>,
    w: f64,
    input_weight: f64,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let (mut u, e) = (to_vec(&u, "u")?, to_vec(&e, "e")?);
    py.detach(|| {
        if u.is_empty() {
            return Err(crate::Error::argument("u", "is empty"));
        }
        let realization = plant.inner.lifted_realization()?;
        let update = NormOptimalUpdate::new(&realization, u.len(), w, input_weight)?;
        update.checked_update(&mut u, &e)
    })
    .map_err(to_py_err)?;
    Ok(to_py(py, u))
}

pub(super) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(norm_optimal_update, m)?)
}
