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

/// True when every entry is finite: one pass without an early exit, in 8 independent sums that
/// vectorise (v − v is 0 for a finite v and NaN for ±∞ or NaN, and a NaN survives a sum), where
/// `iter().all(is_finite)` is a branch an entry. The check of every whole-signal result.
#[allow(clippy::eq_op)] // v − v is the point: 0 or NaN
pub fn all_finite(values: &[f64]) -> bool {
    const LANES: usize = 8;
    let mut sums = [0.0f64; LANES];
    let chunks = values.chunks_exact(LANES);
    let tail = chunks.remainder();
    for chunk in chunks {
        for (s, v) in sums.iter_mut().zip(chunk) {
            *s += v - v;
        }
    }
    let tail = tail.iter().fold(0.0, |s, v| s + (v - v));
    (sums.iter().sum::<f64>() + tail).is_finite()
}

/// Checks that every entry is finite, naming `argument` and the first entry that is not.
pub fn ensure_finite(argument: &str, values: &[f64]) -> Result<()> {
    if all_finite(values) {
        return Ok(());
    }
    let i = values.iter().position(|v| !v.is_finite()).expect("a non-finite entry");
    Err(Error::argument(argument, format!("entry {i} is {}; every entry must be finite", values[i])))
}

/// Checks that a vector has the length the operator needs.
pub fn ensure_len(argument: &str, values: &[f64], expected: usize) -> Result<()> {
    if values.len() == expected {
        Ok(())
    } else {
        Err(Error::argument(argument, format!("has length {}, expected {expected}", values.len())))
    }
}

/// A zero-filled vector of `len` values whose size comes from the caller (a horizon, a grid, a
/// number of trials): allocated fallibly, so that an absurd size is [`Error::TooLarge`] naming
/// `argument` instead of an abort of the whole process.
pub fn try_zeros(argument: &str, len: usize) -> Result<Vec<f64>> {
    let mut v = try_with_capacity(argument, len)?;
    v.resize(len, 0.0);
    Ok(v)
}

/// An empty vector with room for `len` values, allocated fallibly (see [`try_zeros`]).
pub fn try_with_capacity<T>(argument: &str, len: usize) -> Result<Vec<T>> {
    let mut v = Vec::new();
    v.try_reserve_exact(len).map_err(|_| too_large(argument, len, std::mem::size_of::<T>()))?;
    Ok(v)
}

/// Checks that `len` values of `size` bytes each could be allocated now, without keeping them
/// (for sizes handed to code that allocates infallibly, such as an FFT planner).
pub fn ensure_allocatable(argument: &str, len: usize, size: usize) -> Result<()> {
    let bytes = len.checked_mul(size).ok_or_else(|| too_large(argument, len, size))?;
    Vec::<u8>::new().try_reserve_exact(bytes).map_err(|_| too_large(argument, len, size))
}

fn too_large(argument: &str, len: usize, size: usize) -> Error {
    Error::TooLarge(format!(
        "{argument}: {len} values ({:.3e} bytes) cannot be allocated on this machine",
        len as f64 * size as f64
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn absurd_sizes_are_errors_not_aborts() {
        assert!(matches!(try_zeros("n", usize::MAX / 8), Err(Error::TooLarge(m)) if m.starts_with("n:")));
        assert!(matches!(try_with_capacity::<f64>("trials", 1 << 60), Err(Error::TooLarge(_))));
        assert!(ensure_allocatable("symbol_grid", usize::MAX, 24).is_err());
        assert_eq!(try_zeros("n", 3).unwrap(), vec![0.0; 3]);
        assert!(ensure_allocatable("n", 1000, 8).is_ok());
    }

    #[test]
    fn all_finite_is_the_entrywise_check_at_every_length_and_position() {
        for len in 0..40 {
            let clean: Vec<f64> = (0..len).map(|i| if i % 3 == 0 { f64::MAX } else { -(i as f64) * 1e300 }).collect();
            assert!(all_finite(&clean), "len {len}");
            assert!(ensure_finite("x", &clean).is_ok());
            for at in 0..len {
                for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
                    let mut values = clean.clone();
                    values[at] = bad;
                    assert!(!all_finite(&values), "len {len}, entry {at} = {bad}");
                    let message = ensure_finite("x", &values).unwrap_err().to_string();
                    assert_eq!(message, format!("x: entry {at} is {bad}; every entry must be finite"));
                }
            }
        }
    }
}
