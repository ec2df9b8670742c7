//! The error type of the root package.

use std::path::PathBuf;

/// Everything that can go wrong in an experiment: bad configs, failing crates, I/O.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A file could not be read or written.
    #[error("{file}: {source}")]
    Io {
        /// The file.
        file: PathBuf,
        /// The I/O error.
        #[source]
        source: std::io::Error,
    },
    /// An experiment config is malformed or inconsistent.
    #[error("{file}: {message}")]
    Config {
        /// The config file (or a label).
        file: String,
        /// What is wrong, naming the field.
        message: String,
    },
    /// The simulator failed.
    #[error(transparent)]
    Sim(#[from] navsim::Error),
    /// The learner failed.
    #[error(transparent)]
    Ppo(#[from] ppo::Error),
    /// The matching network or CAML failed.
    #[error(transparent)]
    Reward(#[from] mnreward::Error),
    /// The learned cost-to-go failed (fitting, scoring, its checkpoint).
    #[error(transparent)]
    CostToGo(#[from] costtogo::Error),
    /// The reward terms failed.
    #[error(transparent)]
    Shaping(#[from] shaping::Error),
    /// The expert planner failed, or the Pre-data set failed to collect, save or load.
    #[error(transparent)]
    Planner(#[from] planners::Error),
    /// A figure could not be drawn.
    #[error("{file}: cannot draw figure: {message}")]
    Figure {
        /// The output file.
        file: PathBuf,
        /// What failed.
        message: String,
    },
}

/// Result alias of the root package.
pub type Result<T, E = Error> = std::result::Result<T, E>;

pub(crate) fn io_err(file: impl Into<PathBuf>) -> impl FnOnce(std::io::Error) -> Error {
    let file = file.into();
    move |source| Error::Io { file, source }
}
