//! What a hypothesis test returns, and which alternative it tests.

use serde::{Deserialize, Serialize};

/// The alternative hypothesis, about the first sample `x` relative to the second `y` (scipy's convention).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Alternative {
    /// `x` tends to be smaller than `y` (e.g. fewer iterations to solve).
    Less,
    /// `x` tends to be larger than `y` (e.g. a higher success rate).
    Greater,
    /// `x` and `y` differ in either direction.
    TwoSided,
}

/// How a p-value was obtained.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Method {
    /// From the exact null distribution (every arrangement counted).
    Exact,
    /// From a normal (or, for the log-rank test, chi-square) approximation of the null distribution.
    Normal,
    /// From random resamples of the null distribution.
    MonteCarlo,
}

/// The outcome of a hypothesis test.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TestResult {
    /// The test statistic; each test's documentation says which (U for `x`, a difference, a chi-square).
    pub statistic: f64,
    /// The p-value for the requested alternative, in [0, 1].
    pub p_value: f64,
    /// How the p-value was obtained.
    pub method: Method,
}
