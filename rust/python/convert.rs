//! The conversions of the binding, in one place: every enum that crosses to Python, in the
//! manner of polars' `Wrap<T>`. A [`Choice`] names its argument and its values once; `Wrap<T>`
//! turns a Python string into `T` (a `ValueError` naming the argument and listing the allowed
//! values otherwise) and `T` back into its name. `_core` exports each list of names
//! (`PSI_NAMES`, `STOP_REASONS`, …), so Python never spells them.

use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyFloat, PyInt, PyString, PyTuple};

use crate::convergence::Certificate;
use crate::filters::{FilterMode, ModelFreeMethod};
use crate::laws::{FSign, InitialF, Psi};
use crate::lifted::Method;
use crate::plant::Simulation;
use crate::spectral::{Definiteness, InertiaMethod, SpectralMethod};
use crate::trials::StopReason;

/// An enum with a name for each value, as the Python API spells it.
pub(crate) trait Choice: Sized + Copy + PartialEq + 'static {
    /// The argument it is given as (named in errors).
    const ARGUMENT: &'static str;
    /// Every value, in the order of their names.
    const ALL: &'static [Self];
    /// The name of a value.
    fn name(self) -> &'static str;
}

/// The names of every value of `T`, in order (exported as `_core` constants).
pub(crate) fn names<T: Choice>() -> Vec<&'static str> {
    T::ALL.iter().map(|v| v.name()).collect()
}

/// A core value converted from or to Python.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Wrap<T>(pub T);

fn unknown<T: Choice>(got: &str) -> PyErr {
    let allowed: Vec<String> = T::ALL.iter().map(|v| format!("{:?}", v.name())).collect();
    PyValueError::new_err(format!("{}: expected one of {}, got {got}", T::ARGUMENT, allowed.join(", ")))
}

impl<'a, 'py, T: Choice> FromPyObject<'a, 'py> for Wrap<T> {
    type Error = PyErr;

    fn extract(obj: Borrowed<'a, 'py, PyAny>) -> PyResult<Self> {
        let Ok(text) = obj.cast::<PyString>() else {
            let kind = obj.get_type().name()?;
            return Err(PyTypeError::new_err(format!("{}: expected a string, got {kind}", T::ARGUMENT)));
        };
        let text = text.to_cow()?;
        T::ALL.iter().find(|v| v.name() == text).map(|&v| Wrap(v)).ok_or_else(|| unknown::<T>(&format!("{text:?}")))
    }
}

impl<'py, T: Choice> IntoPyObject<'py> for Wrap<T> {
    type Target = PyString;
    type Output = Bound<'py, PyString>;
    type Error = std::convert::Infallible;

    fn into_pyobject(self, py: Python<'py>) -> Result<Self::Output, Self::Error> {
        Ok(PyString::new(py, self.0.name()))
    }
}

impl Choice for Psi {
    const ARGUMENT: &'static str = "psi";
    const ALL: &'static [Self] = &[Psi::Norm, Psi::Model];
    fn name(self) -> &'static str {
        match self {
            Psi::Norm => "norm",
            Psi::Model => "model",
        }
    }
}

impl Choice for FSign {
    const ARGUMENT: &'static str = "f_sign";
    const ALL: &'static [Self] = &[FSign::Printed, FSign::Flipped];
    fn name(self) -> &'static str {
        match self {
            FSign::Printed => "printed",
            FSign::Flipped => "flipped",
        }
    }
}

impl Choice for Simulation {
    const ARGUMENT: &'static str = "simulation";
    const ALL: &'static [Self] = &[Simulation::Auto, Simulation::Sequential, Simulation::Chunked];
    fn name(self) -> &'static str {
        match self {
            Simulation::Auto => "auto",
            Simulation::Sequential => "sequential",
            Simulation::Chunked => "chunked",
        }
    }
}

/// How a filter law applies its Q filter, as the Python API names it (`q_mode`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum QMode {
    /// Eq. L1.
    Causal,
    /// Eq. L3: forward then backward, Fᵀ F.
    ForwardBackward,
    /// Eq. L3′: backward then forward, F Fᵀ.
    BackwardForward,
}

impl QMode {
    pub(crate) fn filter_mode(self) -> FilterMode {
        match self {
            QMode::Causal => FilterMode::Lead(0),
            QMode::ForwardBackward => FilterMode::ZeroPhase,
            QMode::BackwardForward => FilterMode::ZeroPhaseReversed,
        }
    }
}

impl Choice for QMode {
    const ARGUMENT: &'static str = "q_zero_phase";
    const ALL: &'static [Self] = &[QMode::Causal, QMode::ForwardBackward, QMode::BackwardForward];
    fn name(self) -> &'static str {
        match self {
            QMode::Causal => "causal",
            QMode::ForwardBackward => "forward-backward",
            QMode::BackwardForward => "backward-forward",
        }
    }
}

impl Choice for ModelFreeMethod {
    const ARGUMENT: &'static str = "method";
    const ALL: &'static [Self] = &[ModelFreeMethod::Gradient, ModelFreeMethod::ConjugateGradient];
    fn name(self) -> &'static str {
        match self {
            ModelFreeMethod::Gradient => "gradient",
            ModelFreeMethod::ConjugateGradient => "conjugate-gradient",
        }
    }
}

/// The named rules for F_0 (a number is the third kind of [`InitialF`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum F0Rule {
    MinusLambdaMax,
    MinusLambdaMin,
}

impl Choice for F0Rule {
    const ARGUMENT: &'static str = "f0";
    const ALL: &'static [Self] = &[F0Rule::MinusLambdaMax, F0Rule::MinusLambdaMin];
    fn name(self) -> &'static str {
        match self {
            F0Rule::MinusLambdaMax => "-lambda_max",
            F0Rule::MinusLambdaMin => "-lambda_min",
        }
    }
}

/// F_0 from Python: a rule's name or a number (a bool is refused).
impl<'a, 'py> FromPyObject<'a, 'py> for Wrap<InitialF> {
    type Error = PyErr;

    fn extract(obj: Borrowed<'a, 'py, PyAny>) -> PyResult<Self> {
        if obj.is_instance_of::<PyString>() {
            let Wrap(rule) = obj.extract::<Wrap<F0Rule>>()?;
            return Ok(Wrap(match rule {
                F0Rule::MinusLambdaMax => InitialF::MinusLambdaMax,
                F0Rule::MinusLambdaMin => InitialF::MinusLambdaMin,
            }));
        }
        if obj.is_instance_of::<PyFloat>() || (obj.is_instance_of::<PyInt>() && !obj.is_instance_of::<PyBool>()) {
            return Ok(Wrap(InitialF::Value(obj.extract::<f64>()?)));
        }
        let kind = obj.get_type().name()?;
        Err(PyTypeError::new_err(format!("f0: expected a rule name or a number, got {kind}")))
    }
}

impl Choice for SpectralMethod {
    const ARGUMENT: &'static str = "method";
    const ALL: &'static [Self] = &[SpectralMethod::Auto, SpectralMethod::Dense, SpectralMethod::MatrixFree];
    fn name(self) -> &'static str {
        SpectralMethod::name(self)
    }
}

/// The methods an operator built from Markov parameters may be asked for ("recursion" needs a
/// plant: it is only ever reported, by [`Method`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct MarkovMethod(pub Method);

impl Choice for MarkovMethod {
    const ARGUMENT: &'static str = "method";
    const ALL: &'static [Self] = &[MarkovMethod(Method::Fft), MarkovMethod(Method::Dense)];
    fn name(self) -> &'static str {
        self.0.name()
    }
}

/// The methods a time-varying plant's operator may be asked for (no Toeplitz structure, so no
/// FFT).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct OperatorMethod(pub Method);

impl Choice for OperatorMethod {
    const ARGUMENT: &'static str = "method";
    const ALL: &'static [Self] = &[OperatorMethod(Method::Recursion), OperatorMethod(Method::Dense)];
    fn name(self) -> &'static str {
        self.0.name()
    }
}

impl Choice for Method {
    const ARGUMENT: &'static str = "method";
    const ALL: &'static [Self] = &[Method::Recursion, Method::Fft, Method::Dense];
    fn name(self) -> &'static str {
        Method::name(self)
    }
}

impl Choice for Definiteness {
    const ARGUMENT: &'static str = "definiteness";
    const ALL: &'static [Self] =
        &[Definiteness::Positive, Definiteness::Negative, Definiteness::Indefinite, Definiteness::Undetermined];
    fn name(self) -> &'static str {
        Definiteness::name(self)
    }
}

impl Choice for InertiaMethod {
    const ARGUMENT: &'static str = "inertia_method";
    const ALL: &'static [Self] = &[InertiaMethod::StateSpace, InertiaMethod::Levinson, InertiaMethod::None];
    fn name(self) -> &'static str {
        InertiaMethod::name(self)
    }
}

impl Choice for Certificate {
    const ARGUMENT: &'static str = "certificate";
    const ALL: &'static [Self] = &[Certificate::Counted, Certificate::Product, Certificate::Triangle];
    fn name(self) -> &'static str {
        Certificate::name(self)
    }
}

impl Choice for StopReason {
    const ARGUMENT: &'static str = "stop_reason";
    const ALL: &'static [Self] = &StopReason::ALL;
    fn name(self) -> &'static str {
        StopReason::name(self)
    }
}

/// Which matrices eq. 65 scales (the data of [`crate::uncertainty::PerturbationDomain`] aside).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum Domain {
    Continuous,
    Discrete,
}

impl Choice for Domain {
    const ARGUMENT: &'static str = "domain";
    const ALL: &'static [Self] = &[Domain::Continuous, Domain::Discrete];
    fn name(self) -> &'static str {
        match self {
            Domain::Continuous => "continuous",
            Domain::Discrete => "discrete",
        }
    }
}

fn add_names<T: Choice>(m: &Bound<'_, PyModule>, constant: &str) -> PyResult<()> {
    m.add(constant, PyTuple::new(m.py(), names::<T>())?)
}

/// Adds the name lists to the module, as tuples of strings.
pub(super) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    add_names::<Psi>(m, "PSI_NAMES")?;
    add_names::<FSign>(m, "F_SIGN_NAMES")?;
    add_names::<F0Rule>(m, "F0_RULES")?;
    add_names::<QMode>(m, "Q_MODES")?;
    add_names::<ModelFreeMethod>(m, "MODEL_FREE_METHODS")?;
    add_names::<SpectralMethod>(m, "SPECTRAL_METHODS")?;
    add_names::<MarkovMethod>(m, "MARKOV_METHODS")?;
    add_names::<Method>(m, "OPERATOR_METHODS")?;
    add_names::<OperatorMethod>(m, "TIME_VARYING_METHODS")?;
    add_names::<Definiteness>(m, "DEFINITENESS_NAMES")?;
    add_names::<InertiaMethod>(m, "INERTIA_METHODS")?;
    add_names::<StopReason>(m, "STOP_REASONS")?;
    add_names::<Simulation>(m, "SIMULATIONS")?;
    add_names::<Certificate>(m, "CERTIFICATES")?;
    add_names::<Domain>(m, "PERTURBATION_DOMAINS")?;
    Ok(())
}
