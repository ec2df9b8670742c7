//! The crate's single error type.

use std::path::PathBuf;

/// Every fallible operation of this crate returns this error; no public function panics on bad input.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A configuration value is out of range.
    #[error("invalid config field `{field}`: {msg}")]
    Config {
        /// The offending field.
        field: &'static str,
        /// Why it is invalid.
        msg: String,
    },
    /// An input has the wrong width, or a data set is empty.
    #[error("shape mismatch in {what}: expected {expected}, got {got}")]
    Shape {
        /// What was checked.
        what: &'static str,
        /// The expected size.
        expected: usize,
        /// The size found.
        got: usize,
    },
    /// An input holds NaN or ±∞.
    #[error("non-finite value in {what} (sample {index})")]
    NonFinite {
        /// Which input.
        what: &'static str,
        /// Index of the first bad sample.
        index: usize,
    },
    /// A checkpoint is missing, corrupt, or does not match its config.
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
    /// Training diverged (a non-finite loss).
    #[error("training diverged: non-finite loss at epoch {epoch}")]
    Diverged {
        /// The epoch whose loss was not finite.
        epoch: usize,
    },
    /// An error from candle (not expected with validated inputs).
    #[error("candle: {0}")]
    Candle(#[from] candle_core::Error),
}

/// The crate's result type.
pub type Result<T> = std::result::Result<T, Error>;
