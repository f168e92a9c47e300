//! The one error type of the core. Every fallible function returns [`Result`]; nothing in the
//! core panics on bad input. The Python binding maps [`Error::Argument`] to `ValueError`,
//! [`Error::TooLarge`] to `MemoryError` and [`Error::Numerical`] to `ArithmeticError`.

/// Errors of the core library.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum Error {
    /// An argument was wrong; `argument` names it as the public API spells it.
    #[error("{argument}: {message}")]
    Argument { argument: String, message: String },
    /// A request whose memory would be out of proportion (a dense N×N beyond its limit).
    #[error("{0}")]
    TooLarge(String),
    /// A computation that could not produce a finite, trustworthy answer.
    #[error("{0}")]
    Numerical(String),
}

impl Error {
    /// Shorthand for [`Error::Argument`].
    pub fn argument(argument: &str, message: impl Into<String>) -> Self {
        Error::Argument { argument: argument.to_string(), message: message.into() }
    }
}

/// Result alias of the core library.
pub type Result<T> = std::result::Result<T, Error>;

/// Checks that every entry is finite, naming `argument` otherwise.
pub fn ensure_finite(argument: &str, values: &[f64]) -> Result<()> {
    match values.iter().position(|v| !v.is_finite()) {
        None => Ok(()),
        Some(i) => Err(Error::argument(
            argument,
            format!("entry {i} is {}; every entry must be finite", values[i]),
        )),
    }
}

/// Checks that a vector has the length the operator needs.
pub fn ensure_len(argument: &str, values: &[f64], expected: usize) -> Result<()> {
    if values.len() == expected {
        Ok(())
    } else {
        Err(Error::argument(
            argument,
            format!("has length {}, expected {expected}", values.len()),
        ))
    }
}
