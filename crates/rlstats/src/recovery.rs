//! How much of a ceiling a method recovers: R = (mean(shaped) − mean(base)) / (mean(ceiling) − mean(base)),
//! with a percentile bootstrap CI that resamples each of the three samples on its own.
//!
//! **Why this estimator.** The three arms are run on their own seeds, so runs are not paired and a ratio
//! per seed has no meaning: R is a ratio of arm means. Its percentile bootstrap CI is bounded exactly when fewer
//! than the tail's share (α/2, 2.5 % for a 95 % CI) of resamples show no ceiling gain, which is a one-sided bootstrap
//! test at α/2 that the ceiling's gain is positive: Fieller's condition for a ratio, under which a ratio's
//! confidence set is a finite interval. A ceiling that beats the base by many standard errors has almost no
//! such resamples, so its R has a bounded CI; a ceiling within noise of the base gives an unbounded one, which is
//! the honest answer (the ratio's denominator may be 0).

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::aggregate::percentile_of_sorted;
use crate::bootstrap::resample_into;
use crate::{validate, Error, Interval, Result};

/// A recovery ratio with its bootstrap CI.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Recovery {
    /// R on the samples, and the percentile bounds: (−∞, +∞) when the tail's share of resamples or more had no
    /// ceiling gain (see [`recovery_ratio_ci`]).
    pub interval: Interval,
    /// The fraction of resamples in which the ceiling's gain over the base was ≤ 0.
    pub degenerate_fraction: f64,
    /// How many resamples had no ceiling gain: with [`Recovery::resamples`], the share exactly.
    pub degenerate_resamples: usize,
    /// How many resamples were drawn.
    pub resamples: usize,
}

impl Recovery {
    /// Whether both bounds are finite: no more than the tail's share of resamples was degenerate.
    pub fn is_bounded(&self) -> bool {
        self.interval.lo.is_finite() && self.interval.hi.is_finite()
    }
}

/// R = (mean(`shaped`) − mean(`base`)) / (mean(`ceiling`) − mean(`base`)) and its percentile bootstrap CI.
///
/// Each of the `resamples` draws every sample's runs with replacement, independently of the other two (the runs of
/// three arms are independent), and recomputes R. R is 0 when the shaped arm gains nothing over the base and 1
/// when it gains as much as the ceiling. A resample whose ceiling gain is ≤ 0 has no ratio; it counts as R = +∞
/// when the shaped arm's gain in it is positive and −∞ otherwise, so that such resamples can only widen the
/// interval, and their share is returned. The interval is the (1 − confidence)/2 and (1 + confidence)/2
/// percentiles of the resampled R (numpy's linear interpolation; a bound next to an infinite resample is
/// infinite), except that **when (1 − confidence)/2 or more of the resamples have no ceiling gain, the whole
/// interval is (−∞, +∞)**: the ceiling is then not shown to gain at all, and no ratio to it is bounded (the
/// module documentation says why). At exactly that share the percentile already interpolates into an infinite
/// resample on one side, so "at or above" is the only reading under which the interval is either finite or
/// (−∞, +∞), never half-open. The same `seed` gives the same interval (ChaCha8 stream).
///
/// The point estimate needs a positive ceiling gain: otherwise the ratio means nothing and this is an error.
///
/// ```
/// // base 0.2, ceiling 0.8, shaped 0.5: half of the ceiling's gain.
/// let r = rlstats::recovery_ratio_ci(&[0.5, 0.5], &[0.2, 0.2], &[0.8, 0.8], 1000, 0.95, 0).unwrap();
/// assert!((r.interval.point - 0.5).abs() < 1e-12);
/// assert_eq!(r.degenerate_fraction, 0.0);
/// ```
pub fn recovery_ratio_ci(shaped: &[f64], base: &[f64], ceiling: &[f64], resamples: usize, confidence: f64, seed: u64) -> Result<Recovery> {
    validate::sample("shaped", shaped)?;
    validate::sample("base", base)?;
    validate::sample("ceiling", ceiling)?;
    validate::resamples(resamples)?;
    validate::open_unit("confidence", confidence)?;

    let mean = |x: &[f64]| x.iter().sum::<f64>() / x.len() as f64;
    let ceiling_gain = mean(ceiling) - mean(base);
    if ceiling_gain <= 0.0 {
        return Err(Error::OutOfRange {
            name: "mean(ceiling) - mean(base)", value: ceiling_gain, range: "(0, ∞): no ceiling to recover"
        });
    }
    let point = (mean(shaped) - mean(base)) / ceiling_gain;

    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let (mut s, mut b, mut c) = (Vec::new(), Vec::new(), Vec::new());
    let mut replicates = Vec::with_capacity(resamples);
    let mut degenerate = 0usize;
    for _ in 0..resamples {
        s.clear();
        b.clear();
        c.clear();
        resample_into(&mut rng, shaped, &mut s);
        resample_into(&mut rng, base, &mut b);
        resample_into(&mut rng, ceiling, &mut c);
        let gain = mean(&s) - mean(&b);
        let room = mean(&c) - mean(&b);
        replicates.push(if room > 0.0 {
            gain / room
        } else {
            degenerate += 1;
            if gain > 0.0 {
                f64::INFINITY
            } else {
                f64::NEG_INFINITY
            }
        });
    }
    Ok(recovery_from_replicates(point, replicates, degenerate, confidence))
}

/// The interval of [`recovery_ratio_ci`] from its resampled ratios (`degenerate` of them without a ceiling gain),
/// applying the rule on their share.
fn recovery_from_replicates(point: f64, mut replicates: Vec<f64>, degenerate: usize, confidence: f64) -> Recovery {
    let resamples = replicates.len();
    replicates.sort_unstable_by(f64::total_cmp);
    let tail = 50.0 * (1.0 - confidence);
    // Compared in counts, with a relative slack far below one resample, so that "exactly the tail's share"
    // is not lost to the rounding of (1 − confidence)/2.
    let tail_count = (1.0 - confidence) / 2.0 * resamples as f64;
    let interval = if degenerate as f64 >= tail_count * (1.0 - 1e-9) {
        Interval { point, lo: f64::NEG_INFINITY, hi: f64::INFINITY }
    } else {
        Interval { point, lo: percentile_of_sorted(&replicates, tail), hi: percentile_of_sorted(&replicates, 100.0 - tail) }
    };
    Recovery { interval, degenerate_fraction: degenerate as f64 / resamples as f64, degenerate_resamples: degenerate, resamples }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn constant_samples_give_the_exact_ratio_with_a_point_interval() {
        let r = recovery_ratio_ci(&[0.35; 5], &[0.2; 4], &[0.8; 6], 200, 0.95, 1).unwrap();
        assert!((r.interval.point - 0.25).abs() < 1e-12);
        assert!((r.interval.lo - 0.25).abs() < 1e-12 && (r.interval.hi - 0.25).abs() < 1e-12);
        assert!(r.is_bounded());
    }

    #[test]
    fn the_interval_covers_the_point_and_is_reproducible() {
        let shaped = [0.9, 0.0, 0.95, 0.8, 1.0, 0.7, 0.0, 0.85];
        let base = [0.7, 0.0, 0.0, 0.9, 0.6, 0.8, 0.0, 0.75];
        let ceiling = [1.0, 0.98, 0.99, 1.0, 0.97, 1.0, 0.95, 1.0];
        let a = recovery_ratio_ci(&shaped, &base, &ceiling, 2000, 0.95, 7).unwrap();
        let b = recovery_ratio_ci(&shaped, &base, &ceiling, 2000, 0.95, 7).unwrap();
        assert_eq!(a, b);
        // means 0.65, 0.46875, 0.98625: R = 0.18125 / 0.5175
        assert!((a.interval.point - 0.18125 / 0.5175).abs() < 1e-12);
        assert!(a.interval.lo < a.interval.point && a.interval.point < a.interval.hi, "{a:?}");
        assert_eq!(a.degenerate_fraction, 0.0);
    }

    #[test]
    fn resamples_without_a_ceiling_gain_are_counted_and_unbound_the_interval() {
        // The ceiling is barely above the base: many resamples have no room, and the shaped arm's gain is positive.
        let shaped = [0.6, 0.5, 0.7];
        let base = [0.0, 1.0, 0.0, 1.0];
        let ceiling = [0.0, 1.0, 1.0, 0.1];
        let r = recovery_ratio_ci(&shaped, &base, &ceiling, 2000, 0.95, 3).unwrap();
        assert!(r.degenerate_fraction > 0.025, "{r:?}");
        assert!(!r.is_bounded());
        assert!(r.interval.hi.is_infinite() || r.interval.lo.is_infinite());
    }

    /// The rule on synthetic replicates: 1000 resamples at 95 %, so 25 without a ceiling gain is exactly the
    /// tail's share and 26 is above it (both unbounded on both sides, although the +∞ replicates sit in the upper
    /// tail only), 24 below it (bounded).
    #[test]
    fn the_interval_is_unbounded_exactly_when_more_than_the_tails_share_has_no_ceiling_gain() {
        let replicates = |degenerate: usize| -> Vec<f64> {
            (0..1000).map(|i| if i < degenerate { f64::INFINITY } else { 0.5 + (i as f64) * 1e-4 }).collect()
        };
        for (degenerate, bounded) in [(24, true), (25, false), (26, false), (500, false), (0, true)] {
            let r = recovery_from_replicates(0.6, replicates(degenerate), degenerate, 0.95);
            assert_eq!(r.is_bounded(), bounded, "{degenerate} of 1000: {r:?}");
            assert_eq!((r.degenerate_resamples, r.resamples), (degenerate, 1000));
            if bounded {
                assert!(r.interval.lo.is_finite() && r.interval.hi.is_finite(), "{degenerate}: {r:?}");
            } else {
                assert_eq!((r.interval.lo, r.interval.hi), (f64::NEG_INFINITY, f64::INFINITY));
            }
            assert_eq!(r.interval.point, 0.6);
        }
        // At 90 % the tail is 5 %: 49 of 1000 is bounded, 50 is not.
        assert!(recovery_from_replicates(0.6, replicates(49), 49, 0.90).is_bounded());
        assert!(!recovery_from_replicates(0.6, replicates(50), 50, 0.90).is_bounded());
    }

    /// End to end: a ceiling far above the base gives no degenerate resample and a bounded CI; one just above it
    /// gives many, and an unbounded one, whichever side they fall on.
    #[test]
    fn a_large_ceiling_is_bounded_and_a_marginal_one_is_not() {
        let base = [0.0, 0.0, 0.98, 0.0, 0.0, 0.99, 0.0, 0.1];
        let large = [1.0, 0.99, 1.0, 0.98, 1.0, 1.0, 0.99, 1.0];
        let shaped = [0.9, 0.0, 0.95, 0.8, 1.0, 0.7, 0.0, 0.85];
        let r = recovery_ratio_ci(&shaped, &base, &large, 4000, 0.95, 11).unwrap();
        assert_eq!(r.degenerate_resamples, 0);
        assert!(r.is_bounded() && r.interval.lo < r.interval.point && r.interval.point < r.interval.hi, "{r:?}");
        let marginal = [0.0, 0.1, 0.98, 0.0, 0.2, 0.99, 0.0, 0.1];
        let shaped_low = [0.0, 0.0, 0.0, 0.0, 0.1, 0.0, 0.0, 0.0];
        let r = recovery_ratio_ci(&shaped_low, &base, &marginal, 4000, 0.95, 11).unwrap();
        assert!(r.degenerate_fraction > 0.025, "{r:?}");
        assert_eq!((r.interval.lo, r.interval.hi), (f64::NEG_INFINITY, f64::INFINITY));
    }

    #[test]
    fn no_ceiling_and_bad_input_are_errors() {
        assert!(matches!(recovery_ratio_ci(&[0.5], &[0.5], &[0.4], 10, 0.95, 0), Err(Error::OutOfRange { .. })));
        assert!(matches!(recovery_ratio_ci(&[], &[0.5], &[0.9], 10, 0.95, 0), Err(Error::Empty { .. })));
        assert!(matches!(recovery_ratio_ci(&[f64::NAN], &[0.5], &[0.9], 10, 0.95, 0), Err(Error::NotFinite { .. })));
        assert!(recovery_ratio_ci(&[0.5], &[0.2], &[0.9], 0, 0.95, 0).is_err());
    }

    #[test]
    fn percentiles_next_to_infinities_are_infinite_not_nan() {
        let v = [1.0, 2.0, f64::INFINITY];
        assert_eq!(percentile_of_sorted(&v, 0.0), 1.0);
        assert_eq!(percentile_of_sorted(&v, 25.0), 1.5);
        assert_eq!(percentile_of_sorted(&v, 50.0), 2.0);
        assert_eq!(percentile_of_sorted(&v, 75.0), f64::INFINITY);
        assert_eq!(percentile_of_sorted(&[f64::NEG_INFINITY, 0.0], 50.0), f64::NEG_INFINITY);
    }
}
