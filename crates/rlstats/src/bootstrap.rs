//! Stratified bootstrap confidence intervals: resample runs within each task, recompute the aggregate.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::aggregate::percentile_of_sorted;
use crate::{validate, Error, Result};

/// A point estimate with a confidence interval around it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Interval {
    /// The statistic on the original data.
    pub point: f64,
    /// The lower bound.
    pub lo: f64,
    /// The upper bound.
    pub hi: f64,
}

impl Interval {
    /// Whether `value` lies in [lo, hi].
    pub fn contains(&self, value: f64) -> bool {
        self.lo <= value && value <= self.hi
    }

    /// hi − lo.
    pub fn width(&self) -> f64 {
        self.hi - self.lo
    }
}

/// A percentile bootstrap CI of `statistic` over runs grouped by task (rliable's stratified bootstrap).
///
/// Each resample draws, for every task separately, as many runs as the task has, with replacement; the draws of
/// all tasks are flattened (task order kept) and passed to `statistic`. Resampling within tasks keeps every task's
/// weight fixed, so a hard map cannot drop out of a resample. The interval is the (1 − confidence)/2 and
/// (1 + confidence)/2 percentiles of the `resamples` statistics (2.5 % and 97.5 % for 0.95), with numpy's linear
/// interpolation; `point` is `statistic` of the original runs. The same `seed` gives the same interval
/// (ChaCha8 stream).
///
/// Use [`Aggregate::statistic`](crate::Aggregate::statistic) for the mean, median or IQM, or any closure.
pub fn stratified_bootstrap_ci(
    tasks: &[Vec<f64>],
    statistic: impl Fn(&[f64]) -> f64,
    resamples: usize,
    confidence: f64,
    seed: u64,
) -> Result<Interval> {
    validate::tasks("tasks", tasks)?;
    validate::resamples(resamples)?;
    validate::open_unit("confidence", confidence)?;

    let point = finite(statistic(&tasks.concat()))?;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut resample = Vec::with_capacity(tasks.iter().map(Vec::len).sum());
    let mut replicates = Vec::with_capacity(resamples);
    for _ in 0..resamples {
        resample.clear();
        for runs in tasks {
            resample_into(&mut rng, runs, &mut resample);
        }
        replicates.push(finite(statistic(&resample))?);
    }
    Ok(percentile_interval(point, replicates, confidence))
}

/// Appends `runs.len()` draws with replacement from `runs` (non-empty).
pub(crate) fn resample_into(rng: &mut ChaCha8Rng, runs: &[f64], out: &mut Vec<f64>) {
    out.extend((0..runs.len()).map(|_| runs[rng.random_range(0..runs.len())]));
}

/// The central `confidence` percentile interval of the bootstrap `replicates` (non-empty, finite).
pub(crate) fn percentile_interval(point: f64, mut replicates: Vec<f64>, confidence: f64) -> Interval {
    replicates.sort_unstable_by(f64::total_cmp);
    let tail = 50.0 * (1.0 - confidence);
    Interval { point, lo: percentile_of_sorted(&replicates, tail), hi: percentile_of_sorted(&replicates, 100.0 - tail) }
}

fn finite(value: f64) -> Result<f64> {
    if value.is_finite() {
        Ok(value)
    } else {
        Err(Error::NonFiniteStatistic { value })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Aggregate;

    fn tasks() -> Vec<Vec<f64>> {
        vec![vec![0.9, 0.8, 1.0, 0.7, 0.95], vec![0.2, 0.4, 0.1, 0.3, 0.35]]
    }

    #[test]
    fn point_is_the_statistic_of_the_flattened_runs_and_lies_inside() {
        let ci = stratified_bootstrap_ci(&tasks(), Aggregate::Mean.statistic(), 2000, 0.95, 1).unwrap();
        assert!((ci.point - 0.57).abs() < 1e-12);
        assert!(ci.lo < ci.point && ci.point < ci.hi, "{ci:?}");
        assert!(ci.contains(ci.point) && ci.width() > 0.0);
    }

    #[test]
    fn same_seed_same_interval_other_seed_other_interval() {
        let a = stratified_bootstrap_ci(&tasks(), Aggregate::Iqm.statistic(), 500, 0.95, 42).unwrap();
        let b = stratified_bootstrap_ci(&tasks(), Aggregate::Iqm.statistic(), 500, 0.95, 42).unwrap();
        let c = stratified_bootstrap_ci(&tasks(), Aggregate::Iqm.statistic(), 500, 0.95, 43).unwrap();
        assert_eq!(a, b);
        assert_ne!(a, c);
    }

    #[test]
    fn stratification_keeps_each_task_in_every_resample() {
        // Task means are 10 and 0 with no spread inside a task: every stratified resample has mean exactly 5.
        // An unstratified bootstrap of the 6 pooled runs would not.
        let tasks = vec![vec![10.0, 10.0, 10.0], vec![0.0, 0.0, 0.0]];
        let ci = stratified_bootstrap_ci(&tasks, Aggregate::Mean.statistic(), 300, 0.9, 7).unwrap();
        assert_eq!(ci, Interval { point: 5.0, lo: 5.0, hi: 5.0 });
    }

    #[test]
    fn a_constant_statistic_gives_a_degenerate_interval() {
        let ci = stratified_bootstrap_ci(&tasks(), |_| 3.0, 10, 0.5, 0).unwrap();
        assert_eq!(ci, Interval { point: 3.0, lo: 3.0, hi: 3.0 });
    }

    #[test]
    fn the_interval_is_the_percentiles_of_the_replicates() {
        // 0..=100 as replicates: the 2.5 % and 97.5 % percentiles are 2.5 and 97.5.
        let ci = percentile_interval(50.0, (0..=100_u32).rev().map(f64::from).collect(), 0.95);
        assert!((ci.lo - 2.5).abs() < 1e-9 && (ci.hi - 97.5).abs() < 1e-9, "{ci:?}");
    }

    #[test]
    fn bad_input_is_an_error() {
        let mean = Aggregate::Mean.statistic();
        assert!(matches!(stratified_bootstrap_ci(&[], mean, 10, 0.95, 0), Err(Error::Empty { .. })));
        let with_empty = vec![vec![1.0], vec![]];
        assert!(matches!(stratified_bootstrap_ci(&with_empty, mean, 10, 0.95, 0), Err(Error::Empty { what, .. }) if what == "tasks[1]"));
        let with_nan = vec![vec![1.0, f64::NAN]];
        assert!(matches!(stratified_bootstrap_ci(&with_nan, mean, 10, 0.95, 0), Err(Error::NotFinite { index: 1, .. })));
        assert_eq!(stratified_bootstrap_ci(&tasks(), mean, 0, 0.95, 0), Err(Error::ZeroResamples));
        for confidence in [0.0, 1.0, 1.2, f64::NAN] {
            assert!(matches!(
                stratified_bootstrap_ci(&tasks(), mean, 10, confidence, 0),
                Err(Error::OutOfRange { name: "confidence", .. })
            ));
        }
        assert!(matches!(stratified_bootstrap_ci(&tasks(), |_| f64::NAN, 10, 0.95, 0), Err(Error::NonFiniteStatistic { .. })));
    }
}
