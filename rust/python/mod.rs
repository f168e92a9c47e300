//! The Python binding, `poilc_rs._core`: the only place that knows about Python.
//!
//! It converts types, maps [`crate::Error`] to Python exceptions and releases the GIL around
//! every computation. The public, validated API is the Python package `poilc_rs`; these
//! functions expect float64 arrays but still check everything (the core validates again).
//! Arrays a computation keeps (a reference, a model's coefficients) are copied into Rust vectors
//! before the GIL is released. The per-call products (`matvec`, `rmatvec`) borrow their operand
//! and write their result straight into a new NumPy array, as NumPy's own functions do while
//! they release the GIL: no copy and no second allocation, so the operand must not be written
//! by another thread during the call.

use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray1, PyArray2, PyArrayMethods, PyReadonlyArray1};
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

/// Borrows a 1-D float64 array's entries, naming `argument` when it is not contiguous.
pub(crate) fn as_slice<'a>(array: &'a PyReadonlyArray1<'_, f64>, argument: &str) -> PyResult<&'a [f64]> {
    array.as_slice().map_err(|_| PyTypeError::new_err(format!("{argument}: must be a contiguous float64 array")))
}

/// Copies a 1-D float64 array into a vector, naming `argument` when it is not contiguous.
pub(crate) fn to_vec(array: &PyReadonlyArray1<'_, f64>, argument: &str) -> PyResult<Vec<f64>> {
    as_slice(array, argument).map(<[f64]>::to_vec)
}

/// A new 1-D array of `len` entries, zeroed and then written by `fill` with the GIL released
/// (the result is built in place: no vector to hand over).
pub(crate) fn new_py_with<'py>(
    py: Python<'py>,
    len: usize,
    fill: impl FnOnce(&mut [f64]) -> crate::Result<()> + Send,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let array = PyArray1::<f64>::zeros(py, len, false);
    {
        let mut written = array.readwrite();
        let out = written.as_slice_mut().expect("a new array is contiguous");
        py.detach(|| fill(out)).map_err(to_py_err)?;
    }
    Ok(array)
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
