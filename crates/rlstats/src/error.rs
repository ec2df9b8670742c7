//! The crate's single error type.

/// Everything that can go wrong when aggregating or comparing runs.
///
/// Every check happens before any arithmetic, so bad input (an empty sample, a NaN score, a confidence of 1.5)
/// comes back as one of these instead of a panic or a silently wrong number.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum Error {
    /// A sample, a task or a list of p-values has no elements.
    #[error("{what} is empty")]
    Empty {
        /// What was empty, e.g. `"x"` or `"tasks[2]"`.
        what: String,
    },

    /// A value is NaN or infinite.
    #[error("{what}[{index}] = {value} is not a finite number")]
    NotFinite {
        /// The sample it belongs to, e.g. `"y"` or `"tasks[0]"`.
        what: String,
        /// Its position in that sample.
        index: usize,
        /// The offending value.
        value: f64,
    },

    /// Two inputs that must pair up have different lengths.
    #[error("{what}: lengths differ ({left} vs {right})")]
    LengthMismatch {
        /// Which pair, e.g. `"x_tasks vs y_tasks"`.
        what: &'static str,
        /// Length of the first input.
        left: usize,
        /// Length of the second input.
        right: usize,
    },

    /// A parameter is outside its domain (a confidence of 1, α = 0, a percentile of 120, a ratio of 1).
    #[error("{name} = {value} is outside {range}")]
    OutOfRange {
        /// The parameter's name as the function spells it.
        name: &'static str,
        /// The offending value.
        value: f64,
        /// The allowed range, in words.
        range: &'static str,
    },

    /// A resampling method was asked for zero resamples.
    #[error("resamples must be at least 1")]
    ZeroResamples,

    /// The caller's statistic returned NaN or ±∞ on a (re)sample.
    #[error("the statistic returned {value}, not a finite number")]
    NonFiniteStatistic {
        /// What the statistic returned.
        value: f64,
    },

    /// A test statistic has zero variance under the null, so it carries no information.
    #[error("{test}: the statistic has zero variance ({reason})")]
    ZeroVariance {
        /// The test, e.g. `"log-rank test"`.
        test: &'static str,
        /// Why, in words.
        reason: &'static str,
    },
}

/// `Result` with the crate's [`Error`].
pub type Result<T, E = Error> = std::result::Result<T, E>;
