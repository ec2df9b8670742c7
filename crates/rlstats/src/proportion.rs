//! A confidence interval for a fraction of runs (the stuck fraction, an end-state class): Wilson's
//! score interval, which stays inside [0, 1] and is not degenerate at 0 of n or n of n, where a
//! percentile bootstrap of 8 runs gives [0, 0].

use crate::bootstrap::Interval;
use crate::normal::normal_quantile;
use crate::{validate, Error, Result};

/// Wilson's score interval for `successes` of `trials` at `confidence` (0.95 for a 95 % CI);
/// `point` is the observed fraction. Errors when `trials` is 0 or `successes` exceeds it.
pub fn wilson_interval(successes: usize, trials: usize, confidence: f64) -> Result<Interval> {
    validate::open_unit("confidence", confidence)?;
    if trials == 0 {
        return Err(Error::Empty { what: "trials".to_owned() });
    }
    if successes > trials {
        return Err(Error::OutOfRange { name: "successes", value: successes as f64, range: "0 ..= trials" });
    }
    let z = normal_quantile(0.5 + confidence / 2.0)?;
    let (n, p) = (trials as f64, successes as f64 / trials as f64);
    let z2 = z * z;
    let centre = (p + z2 / (2.0 * n)) / (1.0 + z2 / n);
    let half = z * (p * (1.0 - p) / n + z2 / (4.0 * n * n)).sqrt() / (1.0 + z2 / n);
    Ok(Interval { point: p, lo: (centre - half).max(0.0), hi: (centre + half).min(1.0) })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn matches_hand_computed_intervals() {
        // z = 1.959964: 0 of 8 gives [0, z²/(n + z²)] = [0, 0.32441]; 4 of 8 gives 0.5 ± 0.28478.
        let none = wilson_interval(0, 8, 0.95).unwrap();
        assert_eq!((none.point, none.lo), (0.0, 0.0));
        assert!((none.hi - 0.324_41).abs() < 1e-5, "{none:?}");
        let all = wilson_interval(8, 8, 0.95).unwrap();
        assert!((all.lo - 0.675_59).abs() < 1e-5 && all.hi == 1.0, "{all:?}");
        let half = wilson_interval(4, 8, 0.95).unwrap();
        assert!((half.lo - 0.215_22).abs() < 1e-5 && (half.hi - 0.784_78).abs() < 1e-5, "{half:?}");
        // 3 of 20 at 90 % (z = 1.644854), from the formula by hand: [0.06158, 0.32183].
        let ninety = wilson_interval(3, 20, 0.90).unwrap();
        assert!((ninety.lo - 0.061_58).abs() < 1e-5 && (ninety.hi - 0.321_83).abs() < 1e-5, "{ninety:?}");
    }

    #[test]
    fn rejects_bad_input() {
        assert!(matches!(wilson_interval(1, 0, 0.95), Err(Error::Empty { .. })));
        assert!(matches!(wilson_interval(3, 2, 0.95), Err(Error::OutOfRange { name: "successes", .. })));
        assert!(matches!(wilson_interval(1, 2, 1.0), Err(Error::OutOfRange { name: "confidence", .. })));
    }
}
