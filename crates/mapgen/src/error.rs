//! The one error type of the crate.

/// Everything [`generate`](crate::generate) and the knob parsers can report. Messages name the
/// field at fault (`knobs.narrowest_gap`, `name`) or the seed and knobs that found no map.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A knob is NaN, infinite or out of its range.
    #[error("{field} {reason}")]
    InvalidKnob {
        /// The knob, e.g. `knobs.narrowest_gap`.
        field: &'static str,
        /// What is wrong, e.g. `must be in [0.4, 3], got NaN`.
        reason: String,
    },
    /// Another argument of [`generate`](crate::generate) is unusable.
    #[error("{field} {reason}")]
    InvalidArgument {
        /// The argument, e.g. `name`.
        field: &'static str,
        /// What is wrong.
        reason: String,
    },
    /// A string is not a difficulty name.
    #[error("unknown difficulty `{0}`: expected one of easy, medium, hard")]
    UnknownDifficulty(String),
    /// Every candidate of the attempt budget failed a check.
    #[error("no acceptable map for seed {seed} and knobs {knobs} after {attempts} attempts (last rejection: {last})")]
    GaveUp {
        /// The seed.
        seed: u64,
        /// The knobs, as RON.
        knobs: String,
        /// Candidates drawn.
        attempts: u32,
        /// Why the last candidate was rejected.
        last: String,
    },
    /// navsim rejected an accepted map's RON on the way back (a generator bug, reported rather
    /// than panicking).
    #[error(transparent)]
    Sim(#[from] navsim::Error),
    /// The planners failed outside the checks a candidate may fail.
    #[error(transparent)]
    Planner(#[from] planners::Error),
}

/// Result alias of the crate.
pub type Result<T, E = Error> = std::result::Result<T, E>;
