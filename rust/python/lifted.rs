//! Binding of [`crate::lifted::LiftedOperator`].

use numpy::{PyArray1, PyArray2, PyReadonlyArray1};
use pyo3::prelude::*;

use super::convert::{MarkovMethod, OperatorMethod, Wrap};
use super::plant::{PyPlant, PyTimeVaryingPlant};
use super::{as_slice, mat_to_py, new_py_with, to_py, to_py_err, to_vec};
use crate::lifted::{LiftedOperator, LinearOperator, Method};

/// The lifted operator G of eq. 14 held by the core. Built by `poilc_rs.LiftedOperator`.
#[pyclass(module = "poilc_rs._core", name = "LiftedOperator", frozen)]
pub struct PyLiftedOperator {
    pub(crate) inner: LiftedOperator,
}

#[pymethods]
impl PyLiftedOperator {
    /// The state-space recursion form over `n` samples.
    #[staticmethod]
    fn from_plant(py: Python<'_>, plant: &PyPlant, n: usize) -> PyResult<Self> {
        let inner = py.detach(|| LiftedOperator::from_plant(&plant.inner, n)).map_err(to_py_err)?;
        Ok(PyLiftedOperator { inner })
    }

    /// A time-varying plant's G over its lifted horizon, `method` "recursion" or "dense".
    #[staticmethod]
    fn from_time_varying(py: Python<'_>, plant: &PyTimeVaryingPlant, method: Wrap<OperatorMethod>) -> PyResult<Self> {
        let inner = py.detach(|| LiftedOperator::from_time_varying(&plant.inner, method.0 .0)).map_err(to_py_err)?;
        Ok(PyLiftedOperator { inner })
    }

    /// From the first block column (flat, N·p·m entries) with `method` "fft" or "dense".
    #[staticmethod]
    #[pyo3(signature = (g, method, outputs=1, inputs=1))]
    fn from_markov(
        py: Python<'_>,
        g: PyReadonlyArray1<'_, f64>,
        method: Wrap<MarkovMethod>,
        outputs: usize,
        inputs: usize,
    ) -> PyResult<Self> {
        let g = to_vec(&g, "g")?;
        let inner =
            py.detach(|| LiftedOperator::from_markov_blocks(&g, outputs, inputs, method.0 .0)).map_err(to_py_err)?;
        Ok(PyLiftedOperator { inner })
    }

    /// The number of samples N.
    #[getter]
    fn horizon(&self) -> usize {
        self.inner.horizon()
    }

    /// The number of inputs m.
    #[getter]
    fn inputs(&self) -> usize {
        self.inner.inputs()
    }

    /// The number of outputs p.
    #[getter]
    fn outputs(&self) -> usize {
        self.inner.outputs()
    }

    /// True for a time-varying plant's operator (no Markov parameters).
    #[getter]
    fn time_varying(&self) -> bool {
        self.inner.markov_blocks().is_none()
    }

    #[getter]
    fn method(&self) -> Wrap<Method> {
        Wrap(self.inner.method())
    }

    /// The first block column, flat (N·p·m entries); None for a time-varying plant.
    fn markov_parameters<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyArray1<f64>>> {
        self.inner.markov_blocks().map(|g| to_py(py, g.to_vec()))
    }

    /// G x (x flat, N·m entries).
    fn matvec<'py>(&self, py: Python<'py>, x: PyReadonlyArray1<'_, f64>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let x = as_slice(&x, "x")?;
        new_py_with(py, self.inner.rows(), |y| self.inner.matvec_into(x, y))
    }

    /// Gᵀ x (x flat, N·p entries).
    fn rmatvec<'py>(&self, py: Python<'py>, x: PyReadonlyArray1<'_, f64>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let x = as_slice(&x, "x")?;
        new_py_with(py, self.inner.cols(), |y| self.inner.rmatvec_into(x, y))
    }

    fn to_dense<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let m = py.detach(|| self.inner.to_dense()).map_err(to_py_err)?;
        Ok(mat_to_py(py, &m))
    }
}

pub(super) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyLiftedOperator>()
}
