//! Probability of improvement P(X > Y), rliable's pairwise comparison of two methods.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use crate::bootstrap::{percentile_interval, resample_into};
use crate::mann_whitney::Ranks;
use crate::{validate, Error, Interval, Result};

/// The probability that a random run of `x` beats a random run of `y`, ties counted ½: U/(n·m).
///
/// 0.5 means no difference; rliable calls an improvement meaningful when the CI's lower bound is above 0.5.
pub fn probability_of_improvement(x: &[f64], y: &[f64]) -> Result<f64> {
    validate::sample("x", x)?;
    validate::sample("y", y)?;
    Ok(of_valid(x, y))
}

/// The probability of improvement averaged over tasks, with a stratified bootstrap CI (rliable's
/// `probability_of_improvement` with `StratifiedIndependentBootstrap`).
///
/// `x_tasks[t]` and `y_tasks[t]` are the runs of the two methods on task t (their counts may differ). Each
/// resample draws, within every task, the runs of `x` and of `y` with replacement and independently, then averages
/// the per-task probabilities; the interval is the central `confidence` percentile interval of `resamples` such
/// averages, deterministic for a `seed`. `point` is the average on the original runs.
pub fn probability_of_improvement_ci(
    x_tasks: &[Vec<f64>],
    y_tasks: &[Vec<f64>],
    resamples: usize,
    confidence: f64,
    seed: u64,
) -> Result<Interval> {
    validate::tasks("x_tasks", x_tasks)?;
    validate::tasks("y_tasks", y_tasks)?;
    if x_tasks.len() != y_tasks.len() {
        return Err(Error::LengthMismatch { what: "x_tasks vs y_tasks (number of tasks)", left: x_tasks.len(), right: y_tasks.len() });
    }
    validate::resamples(resamples)?;
    validate::open_unit("confidence", confidence)?;

    let tasks = x_tasks.len() as f64;
    let point = x_tasks.iter().zip(y_tasks).map(|(x, y)| of_valid(x, y)).sum::<f64>() / tasks;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let (mut x_resample, mut y_resample) = (Vec::new(), Vec::new());
    let replicates = (0..resamples)
        .map(|_| {
            let mut sum = 0.0;
            for (x, y) in x_tasks.iter().zip(y_tasks) {
                x_resample.clear();
                y_resample.clear();
                resample_into(&mut rng, x, &mut x_resample);
                resample_into(&mut rng, y, &mut y_resample);
                sum += of_valid(&x_resample, &y_resample);
            }
            sum / tasks
        })
        .collect();
    Ok(percentile_interval(point, replicates, confidence))
}

pub(crate) fn of_valid(x: &[f64], y: &[f64]) -> f64 {
    Ranks::of(x, y).u_x / (x.len() * y.len()) as f64
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn probability_of_improvement_is_u_over_pairs() {
        let er_mnr = [340.0, 500.0, 230.0, 260.0, 330.0];
        let er = [600.0, 380.0, 300.0, 910.0, 730.0];
        // U = 4 of 25 pairs.
        assert!((probability_of_improvement(&er_mnr, &er).unwrap() - 0.16).abs() < 1e-12);
        assert!((probability_of_improvement(&er, &er_mnr).unwrap() - 0.84).abs() < 1e-12);
        assert_eq!(probability_of_improvement(&[1.0, 2.0], &[1.0, 2.0]).unwrap(), 0.5);
        // Pairs: 3 > 1, 3 > 2, 3 = 3 (½) out of 3.
        assert!((probability_of_improvement(&[3.0], &[1.0, 2.0, 3.0]).unwrap() - 2.5 / 3.0).abs() < 1e-12);
    }

    #[test]
    fn ci_point_is_the_task_average_and_is_deterministic() {
        // Task 0: x always wins (1.0); task 1: pairs of {1, 3} vs {2, 2, 2}: 3 of 6 wins (0.5). Average 0.75.
        let x = vec![vec![5.0, 6.0, 7.0], vec![1.0, 3.0]];
        let y = vec![vec![1.0, 2.0], vec![2.0, 2.0, 2.0]];
        let ci = probability_of_improvement_ci(&x, &y, 2000, 0.95, 11).unwrap();
        assert!((ci.point - 0.75).abs() < 1e-12);
        // Task 0 stays at 1 in every resample; task 1 resamples to 0, ½ or 1: averages 0.5, 0.75 or 1.
        assert!((ci.lo - 0.5).abs() < 1e-12 && (ci.hi - 1.0).abs() < 1e-12, "{ci:?}");
        assert_eq!(ci, probability_of_improvement_ci(&x, &y, 2000, 0.95, 11).unwrap());
    }

    #[test]
    fn bad_input_is_an_error() {
        let two = vec![vec![1.0], vec![2.0]];
        let one = vec![vec![1.0]];
        assert!(matches!(probability_of_improvement_ci(&two, &one, 10, 0.95, 0), Err(Error::LengthMismatch { left: 2, right: 1, .. })));
        assert!(matches!(probability_of_improvement_ci(&two, &two, 0, 0.95, 0), Err(Error::ZeroResamples)));
        assert!(matches!(probability_of_improvement_ci(&two, &two, 10, 1.0, 0), Err(Error::OutOfRange { .. })));
        assert!(matches!(probability_of_improvement_ci(&[], &[], 10, 0.95, 0), Err(Error::Empty { .. })));
        assert!(matches!(probability_of_improvement(&[f64::NAN], &[1.0]), Err(Error::NotFinite { .. })));
    }
}
