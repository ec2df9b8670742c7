//! The crate's single error type.

use std::path::PathBuf;

/// Every fallible operation of this crate returns this error; no public function panics on bad input.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A buffer or tensor has the wrong size (scan width ≠ `n_beams`, ragged trajectory, wrong batch size…).
    #[error("shape mismatch in {what}: expected {expected}, got {got}")]
    Shape {
        /// What was being checked.
        what: String,
        /// The expected size.
        expected: String,
        /// The size found.
        got: String,
    },
    /// An input contained NaN or ±∞.
    #[error("non-finite value in {what} at flat index {index}")]
    NonFinite {
        /// Which input.
        what: String,
        /// Flat index of the first bad value.
        index: usize,
    },
    /// A support set (or a training pool) has no example of a class.
    #[error("empty class: {0}")]
    EmptyClass(String),
    /// A configuration value is invalid.
    #[error("invalid config field `{field}`: {msg}")]
    Config {
        /// The offending field.
        field: String,
        /// Why it is invalid.
        msg: String,
    },
    /// A checkpoint (weights or config file) is missing, corrupt, or does not match the model.
    #[error("checkpoint {file}: {msg}")]
    Checkpoint {
        /// The file concerned.
        file: PathBuf,
        /// What is wrong (names the tensor or the field).
        msg: String,
    },
    /// An I/O error on a file.
    #[error("I/O error on {file}: {source}")]
    Io {
        /// The file concerned.
        file: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// Any other invalid argument (out-of-range env index, too few trajectories…).
    #[error("invalid argument: {0}")]
    Invalid(String),
    /// An error from candle (should not happen with validated inputs).
    #[error("candle: {0}")]
    Candle(#[from] candle_core::Error),
}

/// `Result` with [`Error`].
pub type Result<T> = std::result::Result<T, Error>;

pub(crate) fn shape_err(what: impl Into<String>, expected: impl ToString, got: impl ToString) -> Error {
    Error::Shape { what: what.into(), expected: expected.to_string(), got: got.to_string() }
}

pub(crate) fn check_finite(what: &str, xs: &[f32]) -> Result<()> {
    match xs.iter().position(|x| !x.is_finite()) {
        Some(index) => Err(Error::NonFinite { what: what.to_string(), index }),
        None => Ok(()),
    }
}
