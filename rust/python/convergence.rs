//! Binding of [`crate::convergence`]: the certified bracket of ‖Q (I − L G_p)‖₂ (eq. C1), or of
//! the norm-optimal input map (eq. C3), for one plant, computed with the GIL released (the
//! Python package runs many plants on threads).

use pyo3::prelude::*;

use super::convert::Wrap;
use super::laws::PyLaw;
use super::plant::PyPlant;
use super::spectral::{bracket, PyBracket, PySpectralOptions};
use super::to_py_err;
use crate::convergence::{lifted_convergence, Certificate};
use crate::spectral::InertiaMethod;

/// (bracket of the norm, certificate, counted order, inertia method, counts, applications).
type Convergence = (PyBracket, Wrap<Certificate>, usize, Wrap<InertiaMethod>, usize, usize);

/// The bracket of ‖Q (I − L G_p)‖₂ (eq. C1; eq. C3 for norm-optimal ILC) for `law` built from
/// `model` and run on `plant` over `n` samples.
#[pyfunction(name = "lifted_convergence")]
fn py_lifted_convergence(
    py: Python<'_>,
    law: &PyLaw,
    model: &PyPlant,
    plant: &PyPlant,
    n: usize,
    options: &PySpectralOptions,
) -> PyResult<Convergence> {
    let options = options.inner;
    let b = py.detach(|| lifted_convergence(&law.inner, &model.inner, &plant.inner, n, &options)).map_err(to_py_err)?;
    Ok((bracket(b.norm), Wrap(b.certificate), b.order, Wrap(b.inertia), b.inertia_counts, b.operator_applications))
}

pub(super) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(py_lifted_convergence, m)?)?;
    Ok(())
}
