//! How many runs a comparison needs: the sample size for a ratio of (log-normal) iteration counts.

use crate::normal::normal_quantile;
use crate::{validate, Error, Result};

/// Runs per group to detect that one method needs `ratio` times the iterations of another, two-sided at level
/// `alpha` with probability `power`, when log-iterations have standard deviation `sigma_log` in each group.
///
/// n = ⌈2 (z₁₋α/₂ + z_power)² σ² / ln(ratio)²⌉, the normal-approximation sample size of a two-sample comparison
/// of means of log-iterations (so the ratio is of geometric means). It is rough: a t-test needs one or two runs
/// more for small n, and a rank test about 5 % more. Never fewer than 2, since one run has no spread to compare.
///
/// ```
/// // A 1.5× speed-up with σ_log = 0.4 at α = 0.05 and 80 % power:
/// assert_eq!(rlstats::runs_per_group(1.5, 0.4, 0.05, 0.8)?, 16);
/// # Ok::<(), rlstats::Error>(())
/// ```
pub fn runs_per_group(ratio: f64, sigma_log: f64, alpha: f64, power: f64) -> Result<usize> {
    if !(ratio.is_finite() && ratio > 0.0 && ratio != 1.0) {
        return Err(Error::OutOfRange { name: "ratio", value: ratio, range: "(0, ∞) without 1" });
    }
    if !(sigma_log.is_finite() && sigma_log > 0.0) {
        return Err(Error::OutOfRange { name: "sigma_log", value: sigma_log, range: "(0, ∞)" });
    }
    validate::open_unit("alpha", alpha)?;
    validate::open_unit("power", power)?;

    let z_sum = normal_quantile(1.0 - alpha / 2.0)? + normal_quantile(power)?;
    let runs = (2.0 * z_sum * z_sum * sigma_log * sigma_log / ratio.ln().powi(2)).ceil();
    // A ratio within rounding of 1 makes ln(ratio) 0 or the count too large for any experiment.
    if !runs.is_finite() || runs > u32::MAX as f64 {
        return Err(Error::OutOfRange { name: "ratio", value: ratio, range: "a ratio distinguishable from 1" });
    }
    Ok((runs as usize).max(2))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn notes_example_needs_sixteen_runs() {
        // 2·(1.959964 + 0.841621)²·0.16 / ln(1.5)² = 2·7.848880·0.16 / 0.164402 = 15.277 → 16.
        assert_eq!(runs_per_group(1.5, 0.4, 0.05, 0.8).unwrap(), 16);
        // A slow-down is as detectable as the matching speed-up.
        assert_eq!(runs_per_group(1.0 / 1.5, 0.4, 0.05, 0.8).unwrap(), 16);
    }

    #[test]
    fn other_settings() {
        // Unrounded values (scipy norm.ppf): 5.2277, 42.5015, 61.1098, 28.9620.
        assert_eq!(runs_per_group(2.0, 0.4, 0.05, 0.8).unwrap(), 6);
        assert_eq!(runs_per_group(1.2, 0.3, 0.05, 0.8).unwrap(), 43);
        assert_eq!(runs_per_group(1.5, 0.8, 0.05, 0.8).unwrap(), 62);
        assert_eq!(runs_per_group(1.5, 0.4, 0.01, 0.9).unwrap(), 29);
        // 3.25 → 4; a huge effect still needs 2.
        assert_eq!(runs_per_group(3.0, 0.5, 0.05, 0.8).unwrap(), 4);
        assert_eq!(runs_per_group(100.0, 0.1, 0.05, 0.8).unwrap(), 2);
    }

    #[test]
    fn bad_input_is_an_error() {
        for (ratio, sigma, alpha, power, name) in [
            (1.0, 0.4, 0.05, 0.8, "ratio"),
            (0.0, 0.4, 0.05, 0.8, "ratio"),
            (f64::NAN, 0.4, 0.05, 0.8, "ratio"),
            (1.0 + 1e-15, 0.4, 0.05, 0.8, "ratio"),
            (1.5, 0.0, 0.05, 0.8, "sigma_log"),
            (1.5, f64::INFINITY, 0.05, 0.8, "sigma_log"),
            (1.5, 0.4, 0.0, 0.8, "alpha"),
            (1.5, 0.4, 0.05, 1.0, "power"),
        ] {
            assert!(
                matches!(runs_per_group(ratio, sigma, alpha, power), Err(Error::OutOfRange { name: n, .. }) if n == name),
                "{ratio} {sigma} {alpha} {power}"
            );
        }
    }
}
