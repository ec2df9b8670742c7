//! The bootstrap of a crossed design: every run (training seed) is scored on the same items (test
//! maps), so a benchmark score has two sources of variance, the runs and the items.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::bootstrap::{percentile_interval, Interval};
use crate::{validate, Error, Result};

/// A percentile bootstrap CI of the grand mean of a runs × items score matrix, or of the
/// difference of two such means over the same items.
///
/// `a[r][i]` is run `r`'s score on item `i` (a 0/1 success, an SPL). Each resample draws the items
/// with replacement once, and the runs of each method with replacement, independently: a
/// benchmark's result should hold for other training seeds *and* other maps of the same
/// generator, and resampling only one of the two understates the interval. With `b`, the
/// statistic is mean(a) − mean(b) over the same drawn items (the maps are shared, so their
/// difficulty cancels); a single run (a scripted controller) keeps its row in every resample.
///
/// ```
/// // Two seeds of a method on four maps.
/// let a = vec![vec![1.0, 1.0, 0.0, 1.0], vec![1.0, 0.0, 0.0, 1.0]];
/// let ci = rlstats::crossed_bootstrap_ci(&a, None, 2000, 0.95, 0)?;
/// assert_eq!(ci.point, 0.625);
/// assert!(ci.lo < 0.625 && 0.625 < ci.hi);
/// # Ok::<(), rlstats::Error>(())
/// ```
pub fn crossed_bootstrap_ci(a: &[Vec<f64>], b: Option<&[Vec<f64>]>, resamples: usize, confidence: f64, seed: u64) -> Result<Interval> {
    let items = matrix("a", a)?;
    if let Some(b) = b {
        let other = matrix("b", b)?;
        if other != items {
            return Err(Error::LengthMismatch { what: "items of a vs items of b", left: items, right: other });
        }
    }
    validate::resamples(resamples)?;
    validate::open_unit("confidence", confidence)?;
    let point = grand_mean(a, None, None) - b.map_or(0.0, |b| grand_mean(b, None, None));
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let (mut item_draw, mut run_draw) = (vec![0; items], Vec::new());
    let mut replicates = Vec::with_capacity(resamples);
    for _ in 0..resamples {
        item_draw.iter_mut().for_each(|i| *i = rng.random_range(0..items));
        let mut mean_of = |m: &[Vec<f64>]| {
            run_draw.clear();
            run_draw.extend((0..m.len()).map(|_| rng.random_range(0..m.len())));
            grand_mean(m, Some(&run_draw), Some(&item_draw))
        };
        let value = mean_of(a) - b.map_or(0.0, &mut mean_of);
        replicates.push(value);
    }
    Ok(percentile_interval(point, replicates, confidence))
}

/// Checks a non-empty, rectangular, finite matrix and returns its number of columns.
fn matrix(what: &str, m: &[Vec<f64>]) -> Result<usize> {
    validate::tasks(what, m)?;
    let items = m[0].len();
    match m.iter().position(|row| row.len() != items) {
        Some(r) => Err(Error::LengthMismatch { what: "rows of a score matrix", left: items, right: m[r].len() }),
        None => Ok(items),
    }
}

/// The mean of the chosen rows and columns (all when `None`).
fn grand_mean(m: &[Vec<f64>], rows: Option<&[usize]>, cols: Option<&[usize]>) -> f64 {
    let all_rows: Vec<usize> = (0..m.len()).collect();
    let all_cols: Vec<usize> = (0..m[0].len()).collect();
    let (rows, cols) = (rows.unwrap_or(&all_rows), cols.unwrap_or(&all_cols));
    let sum: f64 = rows.iter().map(|&r| cols.iter().map(|&c| m[r][c]).sum::<f64>()).sum();
    sum / (rows.len() * cols.len()) as f64
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn constant_scores_give_a_zero_width_interval() {
        let a = vec![vec![0.5; 6]; 3];
        let ci = crossed_bootstrap_ci(&a, None, 200, 0.95, 1).unwrap();
        assert_eq!((ci.point, ci.lo, ci.hi), (0.5, 0.5, 0.5));
    }

    #[test]
    fn run_variance_widens_the_interval_beyond_item_resampling_alone() {
        // Two runs that disagree completely: one solves every map, the other none. Resampling
        // maps alone would give a zero-width interval around 0.5; the runs' draw does not.
        let a = vec![vec![1.0; 10], vec![0.0; 10]];
        let ci = crossed_bootstrap_ci(&a, None, 2000, 0.95, 3).unwrap();
        assert_eq!(ci.point, 0.5);
        assert!(ci.lo == 0.0 && ci.hi == 1.0, "{ci:?}");
    }

    #[test]
    fn shared_items_cancel_in_a_difference() {
        // b is a shifted by 0.25 on every map: map difficulty varies a lot, the difference not at all.
        let a = vec![vec![1.0, 0.25, 0.75, 0.5], vec![1.0, 0.25, 0.75, 0.5]];
        let b: Vec<Vec<f64>> = a.iter().map(|r| r.iter().map(|x| x - 0.25).collect()).collect();
        let ci = crossed_bootstrap_ci(&a, Some(&b), 500, 0.95, 0).unwrap();
        assert!((ci.point - 0.25).abs() < 1e-12 && (ci.lo - 0.25).abs() < 1e-12 && (ci.hi - 0.25).abs() < 1e-12, "{ci:?}");
    }

    #[test]
    fn the_interval_covers_the_true_mean_about_as_often_as_stated() {
        // 5 runs × 40 maps of Bernoulli(p_map) successes with run effects; the true grand mean is known.
        let mut rng = ChaCha8Rng::seed_from_u64(9);
        let mut covered = 0;
        let trials = 200;
        for t in 0..trials {
            let maps: Vec<f64> = (0..40).map(|_| rng.random_range(0.1..0.9)).collect();
            let runs: Vec<f64> = (0..5).map(|_| rng.random_range(-0.1..0.1)).collect();
            let truth = 0.5; // E[p_map] = 0.5 and E[run effect] = 0
            let a: Vec<Vec<f64>> =
                runs.iter().map(|e| maps.iter().map(|p| f64::from(rng.random_bool((p + e).clamp(0.0, 1.0)))).collect()).collect();
            if crossed_bootstrap_ci(&a, None, 400, 0.95, t).unwrap().contains(truth) {
                covered += 1;
            }
        }
        let coverage = covered as f64 / trials as f64;
        assert!((0.85..=0.995).contains(&coverage), "coverage {coverage}");
    }

    #[test]
    fn bad_shapes_are_errors() {
        assert!(crossed_bootstrap_ci(&[], None, 10, 0.95, 0).is_err());
        assert!(crossed_bootstrap_ci(&[vec![1.0, 0.0], vec![1.0]], None, 10, 0.95, 0).is_err());
        assert!(crossed_bootstrap_ci(&[vec![1.0, f64::NAN]], None, 10, 0.95, 0).is_err());
        let err = crossed_bootstrap_ci(&[vec![1.0, 0.0]], Some(&[vec![1.0]]), 10, 0.95, 0).unwrap_err();
        assert!(err.to_string().contains("items"), "{err}");
        assert!(crossed_bootstrap_ci(&[vec![1.0]], None, 0, 0.95, 0).is_err());
    }
}
