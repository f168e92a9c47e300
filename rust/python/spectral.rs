//! Binding of [`crate::spectral`] and [`crate::uncertainty`]: the options and the results
//! cross as frozen classes (`SpectralOptions`, `Bracket`, `SpectralBounds`).

use numpy::{PyArray1, PyReadonlyArray1};
use pyo3::prelude::*;

use super::convert::Wrap;
use super::lifted::PyLiftedOperator;
use super::plant::PyPlant;
use super::{to_py, to_py_err, to_vec};
use crate::spectral::{
    s2_bounds, singular_values_above, spectral_bounds, symmetric_part_inertia, toeplitz_inertia, Bracket, Definiteness,
    InertiaMethod, NormBounds, SpectralBounds, SpectralMethod, SpectralOptions, DEFAULT_INERTIA_MAX_DIM,
    DEFAULT_MAX_ITERATIONS, DEFAULT_TOL,
};
use crate::uncertainty::{uncertainty_column_from_markov, uncertainty_column_from_plants, uncertainty_measure};

/// The options of `spectral_bounds` and `uncertainty_measure`, checked when made (tol in
/// (0, 1), max_iterations > 0, an even symbol_grid) and against N when used (symbol_grid ≥ N).
#[pyclass(module = "poilc_rs._core", name = "SpectralOptions", frozen)]
pub struct PySpectralOptions {
    pub(crate) inner: SpectralOptions,
}

#[pymethods]
impl PySpectralOptions {
    #[new]
    #[pyo3(signature = (method=Wrap(SpectralMethod::Auto), tol=DEFAULT_TOL, max_iterations=DEFAULT_MAX_ITERATIONS, inertia_max_dim=DEFAULT_INERTIA_MAX_DIM, symbol_grid=None))]
    fn new(
        method: Wrap<SpectralMethod>,
        tol: f64,
        max_iterations: usize,
        inertia_max_dim: usize,
        symbol_grid: Option<usize>,
    ) -> PyResult<Self> {
        let inner = SpectralOptions { method: method.0, tol, max_iterations, inertia_max_dim, symbol_grid };
        inner.check(0).map_err(to_py_err)?;
        Ok(PySpectralOptions { inner })
    }

    /// Checks the options against an operator of dimension `n`.
    fn check(&self, n: usize) -> PyResult<()> {
        self.inner.check(n).map_err(to_py_err)
    }

    /// The method used at dimension `n` ("auto" resolved).
    fn method_for(&self, n: usize) -> Wrap<SpectralMethod> {
        Wrap(self.inner.method_for(n))
    }

    #[getter]
    fn method(&self) -> Wrap<SpectralMethod> {
        Wrap(self.inner.method)
    }
    #[getter]
    fn tol(&self) -> f64 {
        self.inner.tol
    }
    #[getter]
    fn max_iterations(&self) -> usize {
        self.inner.max_iterations
    }
    #[getter]
    fn inertia_max_dim(&self) -> usize {
        self.inner.inertia_max_dim
    }
    #[getter]
    fn symbol_grid(&self) -> Option<usize> {
        self.inner.symbol_grid
    }
}

/// An estimate with a bracket ``[lower, upper]`` that contains the exact value.
#[pyclass(module = "poilc_rs._core", name = "Bracket", frozen, eq, from_py_object)]
#[derive(Clone, Copy, PartialEq)]
pub struct PyBracket {
    inner: Bracket,
}

#[pymethods]
impl PyBracket {
    #[new]
    fn new(estimate: f64, lower: f64, upper: f64) -> Self {
        PyBracket { inner: Bracket { estimate, lower, upper } }
    }
    #[getter]
    fn estimate(&self) -> f64 {
        self.inner.estimate
    }
    #[getter]
    fn lower(&self) -> f64 {
        self.inner.lower
    }
    #[getter]
    fn upper(&self) -> f64 {
        self.inner.upper
    }
    /// ``upper − lower``.
    #[getter]
    fn width(&self) -> f64 {
        self.inner.width()
    }
    fn __contains__(&self, value: f64) -> bool {
        self.inner.contains(value)
    }
    fn __repr__(&self) -> String {
        let b = self.inner;
        format!("Bracket(estimate={:?}, lower={:?}, upper={:?})", b.estimate, b.lower, b.upper)
    }
}

pub(crate) fn bracket(inner: Bracket) -> PyBracket {
    PyBracket { inner }
}

/// Spectral bounds of the lifted plant G (eq. 14).
///
/// ``s2`` is S² = σ_max(G)² = λ_max(GᵀG) of eq. 28; ``lambda_max`` and ``lambda_min`` are the
/// extreme eigenvalues of G + Gᵀ (for F_j of eq. 28); ``definiteness`` is the sign-definiteness
/// of G + Gᵀ that decides whether the Owens–Feng POILC reaches zero error (after eq. 25):
/// "positive", "negative", "indefinite", or "undetermined" when the brackets straddle zero and
/// no exact inertia count was run. ``method`` is the method used ("dense" or "matrix-free"),
/// ``operator_applications`` the applications of G or Gᵀ, ``inertia_method`` the exact
/// inertia counts that certified the brackets ("state-space": O(N) counts on the realisation,
/// for λ_min, λ_max and S²; "levinson": O(N²) (block) Levinson counts on the Markov parameters,
/// for λ_min, λ_max and S²; "none"), ``inertia_counts`` how many ran,
/// ``negative_eigenvalues`` the number of negative eigenvalues of G + Gᵀ when counted (at the
/// shift ``zero_shift``: 0, or nudged below 0 after a near-zero pivot).
#[pyclass(module = "poilc_rs._core", name = "SpectralBounds", frozen, eq)]
#[derive(PartialEq)]
pub struct PySpectralBounds {
    inner: SpectralBounds,
}

#[pymethods]
impl PySpectralBounds {
    #[new]
    #[pyo3(signature = (*, s2, lambda_max, lambda_min, definiteness, method, operator_applications, inertia_method, inertia_counts, negative_eigenvalues, zero_shift=0.0))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        s2: PyBracket,
        lambda_max: PyBracket,
        lambda_min: PyBracket,
        definiteness: Wrap<Definiteness>,
        method: Wrap<SpectralMethod>,
        operator_applications: usize,
        inertia_method: Wrap<InertiaMethod>,
        inertia_counts: usize,
        negative_eigenvalues: Option<usize>,
        zero_shift: f64,
    ) -> Self {
        PySpectralBounds {
            inner: SpectralBounds {
                s2: s2.inner,
                lambda_max: lambda_max.inner,
                lambda_min: lambda_min.inner,
                definiteness: definiteness.0,
                method: method.0,
                operator_applications,
                inertia: inertia_method.0,
                inertia_counts,
                negative_eigenvalues,
                zero_shift,
            },
        }
    }
    #[getter]
    fn s2(&self) -> PyBracket {
        bracket(self.inner.s2)
    }
    #[getter]
    fn lambda_max(&self) -> PyBracket {
        bracket(self.inner.lambda_max)
    }
    #[getter]
    fn lambda_min(&self) -> PyBracket {
        bracket(self.inner.lambda_min)
    }
    #[getter]
    fn definiteness(&self) -> Wrap<Definiteness> {
        Wrap(self.inner.definiteness)
    }
    #[getter]
    fn method(&self) -> Wrap<SpectralMethod> {
        Wrap(self.inner.method)
    }
    #[getter]
    fn operator_applications(&self) -> usize {
        self.inner.operator_applications
    }
    #[getter]
    fn inertia_method(&self) -> Wrap<InertiaMethod> {
        Wrap(self.inner.inertia)
    }
    #[getter]
    fn inertia_counts(&self) -> usize {
        self.inner.inertia_counts
    }
    #[getter]
    fn negative_eigenvalues(&self) -> Option<usize> {
        self.inner.negative_eigenvalues
    }
    #[getter]
    fn zero_shift(&self) -> f64 {
        self.inner.zero_shift
    }
    fn __repr__(&self) -> String {
        let r = &self.inner;
        format!(
            "SpectralBounds(s2={}, lambda_max={}, lambda_min={}, definiteness={:?}, method={:?}, \
             operator_applications={}, inertia_method={:?}, inertia_counts={}, negative_eigenvalues={}, \
             zero_shift={:?})",
            bracket(r.s2).__repr__(),
            bracket(r.lambda_max).__repr__(),
            bracket(r.lambda_min).__repr__(),
            r.definiteness.name(),
            r.method.name(),
            r.operator_applications,
            r.inertia.name(),
            r.inertia_counts,
            r.negative_eigenvalues.map_or("None".to_string(), |k| k.to_string()),
            r.zero_shift,
        )
    }
}

/// S², λ_max and λ_min of G + Gᵀ with their brackets (GIL released).
#[pyfunction(name = "spectral_bounds")]
fn py_spectral_bounds(
    py: Python<'_>,
    op: &PyLiftedOperator,
    options: &PySpectralOptions,
) -> PyResult<PySpectralBounds> {
    let options = options.inner;
    let inner = py.detach(|| spectral_bounds(&op.inner, &options)).map_err(to_py_err)?;
    Ok(PySpectralBounds { inner })
}

/// S² = σ_max(G)² of any lifted G (m ≠ p allowed, time-varying too), with how it was
/// computed: ``s2`` (a Bracket), ``method``, ``operator_applications``, ``inertia_method``,
/// ``inertia_counts`` (as in ``SpectralBounds``).
#[pyclass(module = "poilc_rs._core", name = "NormBounds", frozen, eq)]
#[derive(PartialEq)]
pub struct PyNormBounds {
    inner: NormBounds,
}

#[pymethods]
impl PyNormBounds {
    #[getter]
    fn s2(&self) -> PyBracket {
        bracket(self.inner.s2)
    }
    #[getter]
    fn method(&self) -> Wrap<SpectralMethod> {
        Wrap(self.inner.method)
    }
    #[getter]
    fn operator_applications(&self) -> usize {
        self.inner.operator_applications
    }
    #[getter]
    fn inertia_method(&self) -> Wrap<InertiaMethod> {
        Wrap(self.inner.inertia)
    }
    #[getter]
    fn inertia_counts(&self) -> usize {
        self.inner.inertia_counts
    }
    fn __repr__(&self) -> String {
        let r = &self.inner;
        format!(
            "NormBounds(s2={}, method={:?}, operator_applications={}, inertia_method={:?}, inertia_counts={})",
            bracket(r.s2).__repr__(),
            r.method.name(),
            r.operator_applications,
            r.inertia.name(),
            r.inertia_counts,
        )
    }
}

/// S² alone with its bracket, for any G (GIL released).
#[pyfunction(name = "s2_bounds")]
fn py_s2_bounds(py: Python<'_>, op: &PyLiftedOperator, options: &PySpectralOptions) -> PyResult<PyNormBounds> {
    let options = options.inner;
    let inner = py.detach(|| s2_bounds(&op.inner, &options)).map_err(to_py_err)?;
    Ok(PyNormBounds { inner })
}

/// (number of eigenvalues below the shift, the shift used) of the symmetric Toeplitz matrix
/// with first column `t`.
#[pyfunction(name = "toeplitz_inertia")]
fn py_toeplitz_inertia(py: Python<'_>, t: PyReadonlyArray1<'_, f64>, sigma: f64) -> PyResult<(usize, f64)> {
    let t = to_vec(&t, "t")?;
    let r = py.detach(|| toeplitz_inertia(&t, sigma)).map_err(to_py_err)?;
    Ok((r.negative, r.shift))
}

/// (eigenvalues of G + Gᵀ below the shift, the shift used, the count used).
#[pyfunction(name = "symmetric_part_inertia")]
fn py_symmetric_part_inertia(
    py: Python<'_>,
    op: &PyLiftedOperator,
    sigma: f64,
) -> PyResult<(usize, f64, Wrap<InertiaMethod>)> {
    let (r, method) = py.detach(|| symmetric_part_inertia(&op.inner, sigma)).map_err(to_py_err)?;
    Ok((r.negative, r.shift, Wrap(method)))
}

/// (singular values of G above γ, the γ used).
#[pyfunction(name = "singular_values_above")]
fn py_singular_values_above(py: Python<'_>, op: &PyLiftedOperator, gamma: f64) -> PyResult<(usize, f64)> {
    py.detach(|| singular_values_above(&op.inner, gamma)).map_err(to_py_err)
}

/// First column of P = ΔG G⁻¹ from two plants (inverse recursion).
#[pyfunction(name = "uncertainty_column_from_plants")]
fn py_uncertainty_column_from_plants<'py>(
    py: Python<'py>,
    nominal: &PyPlant,
    perturbed: &PyPlant,
    n: usize,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let p = py.detach(|| uncertainty_column_from_plants(&nominal.inner, &perturbed.inner, n)).map_err(to_py_err)?;
    Ok(to_py(py, p))
}

/// First column of P = ΔG G⁻¹ from two first columns (forward substitution).
#[pyfunction(name = "uncertainty_column_from_markov")]
fn py_uncertainty_column_from_markov<'py>(
    py: Python<'py>,
    g: PyReadonlyArray1<'_, f64>,
    g_perturbed: PyReadonlyArray1<'_, f64>,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let g = to_vec(&g, "g")?;
    let gp = to_vec(&g_perturbed, "g_perturbed")?;
    let p = py.detach(|| uncertainty_column_from_markov(&g, &gp)).map_err(to_py_err)?;
    Ok(to_py(py, p))
}

/// (‖P‖² with its bracket, operator applications, the method used).
#[pyfunction(name = "uncertainty_measure")]
fn py_uncertainty_measure(
    py: Python<'_>,
    p: PyReadonlyArray1<'_, f64>,
    options: &PySpectralOptions,
) -> PyResult<(PyBracket, usize, Wrap<SpectralMethod>)> {
    let p = to_vec(&p, "p")?;
    let options = options.inner;
    let (mu, applications) = py.detach(|| uncertainty_measure(&p, &options)).map_err(to_py_err)?;
    Ok((bracket(mu), applications, Wrap(options.method_for(p.len()))))
}

pub(super) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("AUTO_DENSE_MAX_DIM", crate::spectral::AUTO_DENSE_MAX_DIM)?;
    m.add("DEFAULT_INERTIA_MAX_DIM", crate::spectral::DEFAULT_INERTIA_MAX_DIM)?;
    m.add("DEFAULT_MAX_ITERATIONS", crate::spectral::DEFAULT_MAX_ITERATIONS)?;
    m.add("DEFAULT_SPECTRAL_TOL", crate::spectral::DEFAULT_TOL)?;
    m.add_class::<PySpectralOptions>()?;
    m.add_class::<PyBracket>()?;
    m.add_class::<PySpectralBounds>()?;
    m.add_class::<PyNormBounds>()?;
    m.add_function(wrap_pyfunction!(py_spectral_bounds, m)?)?;
    m.add_function(wrap_pyfunction!(py_s2_bounds, m)?)?;
    m.add_function(wrap_pyfunction!(py_toeplitz_inertia, m)?)?;
    m.add_function(wrap_pyfunction!(py_symmetric_part_inertia, m)?)?;
    m.add_function(wrap_pyfunction!(py_singular_values_above, m)?)?;
    m.add_function(wrap_pyfunction!(py_uncertainty_column_from_plants, m)?)?;
    m.add_function(wrap_pyfunction!(py_uncertainty_column_from_markov, m)?)?;
    m.add_function(wrap_pyfunction!(py_uncertainty_measure, m)?)?;
    Ok(())
}
