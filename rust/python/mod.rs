//! The Python binding, `poilc_rs._core`: the only place that knows about Python.
//!
//! It converts types, maps [`crate::Error`] to Python exceptions and releases the GIL around
//! every computation. The public, validated API is the Python package `poilc_rs`; these
//! functions expect float64 arrays but still check everything (the core validates again).
//! Inputs are copied into Rust vectors before the GIL is released, so another Python thread
//! mutating an array cannot race with the computation.

use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray1, PyArray2, PyReadonlyArray1};
use pyo3::exceptions::{PyFloatingPointError, PyMemoryError, PyTypeError, PyValueError};
use pyo3::prelude::*;

use crate::error::Error;

mod constrained;
mod convergence;
mod convert;
mod laws;
mod lifted;
mod norm_optimal;
mod plant;
mod spectral;
mod sweep;
mod uncertainty;

/// Maps a core error to the Python exception the public API documents.
pub(crate) fn to_py_err(error: Error) -> PyErr {
    match error {
        Error::Argument { .. } => PyValueError::new_err(error.to_string()),
        Error::TooLarge(message) => PyMemoryError::new_err(message),
        Error::Numerical(message) => PyFloatingPointError::new_err(message),
    }
}

/// Copies a 1-D float64 array into a vector, naming `argument` when it is not contiguous.
pub(crate) fn to_vec(array: &PyReadonlyArray1<'_, f64>, argument: &str) -> PyResult<Vec<f64>> {
    array
        .as_slice()
        .map(|s| s.to_vec())
        .map_err(|_| PyTypeError::new_err(format!("{argument}: must be a contiguous float64 array")))
}

/// Hands a vector to Python as a 1-D array without copying.
pub(crate) fn to_py<'py>(py: Python<'py>, values: Vec<f64>) -> Bound<'py, PyArray1<f64>> {
    values.into_pyarray(py)
}

/// Hands a faer matrix to Python as a C-ordered 2-D array.
pub(crate) fn mat_to_py<'py>(py: Python<'py>, m: &faer::Mat<f64>) -> Bound<'py, PyArray2<f64>> {
    let (rows, cols) = (m.nrows(), m.ncols());
    Array2::from_shape_fn((rows, cols), |(i, j)| m[(i, j)]).into_pyarray(py)
}

#[pymodule]
#[pyo3(name = "_core")]
fn core_module(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("DENSE_MAX_DIM", crate::lifted::DENSE_MAX_DIM)?;
    m.add("RELATIVE_DEGREE_RTOL", crate::plant::RELATIVE_DEGREE_RTOL)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    convert::register(m)?;
    plant::register(m)?;
    lifted::register(m)?;
    spectral::register(m)?;
    norm_optimal::register(m)?;
    laws::register(m)?;
    sweep::register(m)?;
    uncertainty::register(m)?;
    constrained::register(m)?;
    convergence::register(m)?;
    Ok(())
}
