//! The crate's single error type.

use std::path::PathBuf;

/// Everything that can go wrong in this crate. Bad input is reported, never panicked on.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A batch of observations (or another per-sample slice) has the wrong width.
    #[error("{what}: expected a multiple of width {expected} (and at least one row), got {got} values")]
    BadWidth {
        /// What was being checked (e.g. "observations").
        what: &'static str,
        /// The expected row width.
        expected: usize,
        /// The number of values received.
        got: usize,
    },
    /// Two inputs that must have the same length do not.
    #[error("length mismatch in {what}: expected {expected}, got {got}")]
    LengthMismatch {
        /// What was being checked.
        what: &'static str,
        /// Expected length.
        expected: usize,
        /// Received length.
        got: usize,
    },
    /// A NaN or infinity where a finite number is required.
    #[error("non-finite value in {what} at index {index}: {value}")]
    NonFinite {
        /// Which input contained it.
        what: &'static str,
        /// Index of the first bad value.
        index: usize,
        /// The value itself.
        value: f32,
    },
    /// An invalid configuration or argument.
    #[error("invalid configuration: {0}")]
    Config(String),
    /// A buffer that cannot be used for an update (empty, not finished, ...).
    #[error("rollout buffer: {0}")]
    Buffer(String),
    /// An environment reported an error.
    #[error("environment: {0}")]
    Env(String),
    /// The loss or gradients became non-finite during an update.
    #[error("update diverged: {0}")]
    Diverged(String),
    /// A checkpoint file could not be read, written or parsed.
    #[error("checkpoint file {}: {msg}", file.display())]
    Checkpoint {
        /// The offending file.
        file: PathBuf,
        /// What went wrong.
        msg: String,
    },
    /// A tensor inside a checkpoint is missing or has the wrong shape/dtype.
    #[error("checkpoint file {}: tensor `{tensor}`: {msg}", file.display())]
    CheckpointTensor {
        /// The offending file.
        file: PathBuf,
        /// The tensor name.
        tensor: String,
        /// What went wrong.
        msg: String,
    },
    /// An error from candle.
    #[error("candle: {0}")]
    Candle(#[from] candle_core::Error),
}

/// `Result` with [`Error`].
pub type Result<T, E = Error> = std::result::Result<T, E>;

/// Checks that every value is finite.
pub(crate) fn check_finite(what: &'static str, xs: &[f32]) -> Result<()> {
    match xs.iter().position(|x| !x.is_finite()) {
        Some(index) => Err(Error::NonFinite { what, index, value: xs[index] }),
        None => Ok(()),
    }
}

/// Checks that `xs` is a non-empty whole number of rows of `width` and returns the number of rows.
pub(crate) fn check_rows(what: &'static str, xs: &[f32], width: usize) -> Result<usize> {
    if width == 0 || xs.is_empty() || xs.len() != xs.len() / width * width {
        return Err(Error::BadWidth { what, expected: width, got: xs.len() });
    }
    Ok(xs.len() / width)
}
