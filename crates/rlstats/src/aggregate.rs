//! Point aggregates of per-run scores: mean, median, interquartile mean (IQM) and percentiles.

use serde::{Deserialize, Serialize};

use crate::{validate, Error, Result};

/// The arithmetic mean.
pub fn mean(sample: &[f64]) -> Result<f64> {
    validate::sample("sample", sample)?;
    Ok(mean_of_valid(sample))
}

/// The median: the 50th [`percentile`] (the mean of the two middle values for an even count).
pub fn median(sample: &[f64]) -> Result<f64> {
    percentile(sample, 50.0)
}

/// The interquartile mean: the mean after cutting ⌊n/4⌋ values from each end of the sorted sample.
///
/// This is exactly scipy's `trim_mean(x, 0.25)`, which rliable uses: for n < 4 nothing is cut (the IQM is the
/// mean), for n = 5 one value is cut at each end.
pub fn iqm(sample: &[f64]) -> Result<f64> {
    validate::sample("sample", sample)?;
    Ok(iqm_of_sorted(&validate::sorted(sample)))
}

/// The `q`-th percentile (`q` in [0, 100]) with linear interpolation between order statistics, as numpy's
/// default (`method="linear"`): position q/100·(n − 1) in the sorted sample.
pub fn percentile(sample: &[f64], q: f64) -> Result<f64> {
    validate::sample("sample", sample)?;
    if !(0.0..=100.0).contains(&q) {
        return Err(Error::OutOfRange { name: "q", value: q, range: "[0, 100]" });
    }
    Ok(percentile_of_sorted(&validate::sorted(sample), q))
}

/// An aggregate to compute on a sample: what a bootstrap or a permutation test recomputes on every resample.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Aggregate {
    /// [`mean`].
    Mean,
    /// [`median`].
    Median,
    /// [`iqm`], the interquartile mean.
    Iqm,
}

impl Aggregate {
    /// The aggregate of `sample`, with the same checks as the free functions.
    pub fn of(self, sample: &[f64]) -> Result<f64> {
        validate::sample("sample", sample)?;
        Ok(self.of_valid(sample))
    }

    /// This aggregate as a plain function, for [`stratified_bootstrap_ci`](crate::stratified_bootstrap_ci).
    ///
    /// It skips the checks (the bootstrap has already checked the data); on an empty sample it returns NaN,
    /// which the bootstrap reports as [`Error::NonFiniteStatistic`].
    pub fn statistic(self) -> impl Fn(&[f64]) -> f64 + Copy {
        move |sample: &[f64]| self.of_valid(sample)
    }

    /// The aggregate of a sample already known to be finite; NaN when empty.
    pub(crate) fn of_valid(self, sample: &[f64]) -> f64 {
        if sample.is_empty() {
            return f64::NAN;
        }
        match self {
            Aggregate::Mean => mean_of_valid(sample),
            Aggregate::Median => percentile_of_sorted(&validate::sorted(sample), 50.0),
            Aggregate::Iqm => iqm_of_sorted(&validate::sorted(sample)),
        }
    }
}

fn mean_of_valid(sample: &[f64]) -> f64 {
    sample.iter().sum::<f64>() / sample.len() as f64
}

fn iqm_of_sorted(sorted: &[f64]) -> f64 {
    let cut = sorted.len() / 4;
    mean_of_valid(&sorted[cut..sorted.len() - cut])
}

/// numpy's linear percentile of a non-empty ascending slice, `q` in [0, 100]. An infinite
/// neighbour is taken as it is, not interpolated (∞ − ∞ would be NaN); finite values are
/// numpy's to the bit.
pub(crate) fn percentile_of_sorted(sorted: &[f64], q: f64) -> f64 {
    let last = sorted.len() - 1;
    let position = q / 100.0 * last as f64;
    let below = (position.floor() as usize).min(last);
    let above = (below + 1).min(last);
    let fraction = position - below as f64;
    let (a, b) = (sorted[below], sorted[above]);
    if fraction == 0.0 || a == b || !a.is_finite() {
        a
    } else if !b.is_finite() {
        b
    // numpy's `_lerp`: interpolating from the nearer end keeps the result exact at fraction 0 and 1.
    } else if fraction < 0.5 {
        a + (b - a) * fraction
    } else {
        b - (b - a) * (1.0 - fraction)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mean_and_median() {
        assert_eq!(mean(&[1.0, 2.0, 6.0]).unwrap(), 3.0);
        assert_eq!(median(&[7.0, 1.0, 3.0]).unwrap(), 3.0);
        assert_eq!(median(&[4.0, 1.0, 3.0, 10.0]).unwrap(), 3.5);
        assert_eq!(median(&[5.0]).unwrap(), 5.0);
    }

    #[test]
    fn percentile_matches_numpy_linear() {
        // np.percentile([7, 1, 3, 9, 4, 10, 2], q) for q = 0, 10, 25, 50, 62.5, 90, 100.
        let data = [7.0, 1.0, 3.0, 9.0, 4.0, 10.0, 2.0];
        for (q, expected) in [(0.0, 1.0), (10.0, 1.6), (25.0, 2.5), (50.0, 4.0), (62.5, 6.25), (90.0, 9.4), (100.0, 10.0)] {
            let actual = percentile(&data, q).unwrap();
            assert!((actual - expected).abs() < 1e-12, "q = {q}: {actual} vs {expected}");
        }
    }

    #[test]
    fn iqm_matches_scipy_trim_mean() {
        // scipy.stats.trim_mean(s, 0.25) for s = [(7i mod 11) + i/2 for i < n].
        let expected = [0.0, 3.75, 3.8333333333333335, 5.75, 6.5, 6.0, 7.1, 7.125, 6.7];
        for (n, expected) in (1..=9_u32).zip(expected) {
            let sample: Vec<f64> = (0..n).map(|i| f64::from((i * 7) % 11) + 0.5 * f64::from(i)).collect();
            let actual = iqm(&sample).unwrap();
            assert!((actual - expected).abs() < 1e-12, "n = {n}: {actual} vs {expected}");
        }
        // n = 8 cuts 2 from each end: the mean of the middle four.
        assert_eq!(iqm(&[100.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, -100.0]).unwrap(), 3.5);
    }

    #[test]
    fn aggregate_enum_agrees_with_the_functions() {
        let data = [3.0, 8.0, 1.0, 4.0, 4.0, 9.0];
        assert_eq!(Aggregate::Mean.of(&data).unwrap(), mean(&data).unwrap());
        assert_eq!(Aggregate::Median.of(&data).unwrap(), median(&data).unwrap());
        assert_eq!(Aggregate::Iqm.of(&data).unwrap(), iqm(&data).unwrap());
        assert_eq!(Aggregate::Iqm.statistic()(&data), iqm(&data).unwrap());
        assert!(Aggregate::Mean.statistic()(&[]).is_nan());
    }

    #[test]
    fn bad_samples_are_errors() {
        assert!(matches!(mean(&[]), Err(Error::Empty { .. })));
        assert!(matches!(iqm(&[]), Err(Error::Empty { .. })));
        assert!(matches!(median(&[1.0, f64::NAN]), Err(Error::NotFinite { index: 1, .. })));
        assert!(matches!(Aggregate::Iqm.of(&[f64::INFINITY]), Err(Error::NotFinite { index: 0, .. })));
        assert!(matches!(percentile(&[1.0], 100.5), Err(Error::OutOfRange { name: "q", .. })));
        assert!(matches!(percentile(&[1.0], f64::NAN), Err(Error::OutOfRange { name: "q", .. })));
    }
}
