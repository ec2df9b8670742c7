#![doc = include_str!("../README.md")]
#![warn(missing_docs)]

mod aggregate;
mod association;
mod bootstrap;
mod crossed;
mod error;
mod holm;
mod hypothesis;
mod improvement;
mod mann_whitney;
mod normal;
mod permutation;
mod power;
mod proportion;
mod recovery;
mod survival;
#[cfg(test)]
mod test_support;
mod validate;

pub use aggregate::{iqm, mean, median, percentile, Aggregate};
pub use association::{roc_auc, spearman};
pub use bootstrap::{stratified_bootstrap_ci, Interval};
pub use crossed::crossed_bootstrap_ci;
pub use error::{Error, Result};
pub use holm::{holm, HolmDecision};
pub use hypothesis::{Alternative, Method, TestResult};
pub use improvement::{probability_of_improvement, probability_of_improvement_ci};
pub use mann_whitney::{mann_whitney, mann_whitney_u, EXACT_MAX_SAMPLE_SIZE};
pub use normal::{erfc, normal_cdf, normal_quantile, normal_sf};
pub use permutation::permutation_test;
pub use power::runs_per_group;
pub use proportion::wilson_interval;
pub use recovery::{recovery_ratio_ci, Recovery};
pub use survival::{kaplan_meier, logrank_test, KmPoint, Observation};
