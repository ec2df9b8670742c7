//! The two-sample permutation test for a difference of aggregates (means, medians or IQMs).

use rand::seq::SliceRandom;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use crate::{validate, Aggregate, Alternative, Method, Result, TestResult};

/// A permutation test of `statistic(x) − statistic(y)`, with scipy's conventions
/// (`scipy.stats.permutation_test(..., permutation_type="independent")`).
///
/// Under the null the labels are exchangeable, so every split of the pooled runs into groups of |x| and |y| is
/// equally likely. If there are at most `max_exact` such splits (C(n+m, n)), all are enumerated
/// ([`Method::Exact`]; the observed split is one of them); otherwise `resamples` random splits are drawn from a
/// ChaCha8 stream seeded with `seed` ([`Method::MonteCarlo`]), and the p-value counts the observed split once more,
/// (k + 1)/(resamples + 1), so it is never 0. Differences within 100 ulp of the observed one count as ties with
/// it, so rounding cannot flip a split from one tail to the other.
///
/// `statistic` of the result is the observed difference. [`Alternative::Greater`]: `x` has the larger aggregate.
/// Two-sided: twice the smaller one-sided p-value, capped at 1. `resamples` must be at least 1 even when the
/// enumeration is exact.
pub fn permutation_test(
    x: &[f64],
    y: &[f64],
    statistic: Aggregate,
    alternative: Alternative,
    max_exact: usize,
    resamples: usize,
    seed: u64,
) -> Result<TestResult> {
    validate::sample("x", x)?;
    validate::sample("y", y)?;
    validate::resamples(resamples)?;

    let observed = statistic.of_valid(x) - statistic.of_valid(y);
    let mut tails = Tails::new(observed);
    let pooled = [x, y].concat();
    let difference = |first: &[f64], second: &[f64]| statistic.of_valid(first) - statistic.of_valid(second);
    let exact = binomial(pooled.len(), x.len()).is_some_and(|splits| splits <= max_exact as u128);
    let method = if exact {
        for_each_split(&pooled, x.len(), |first, second| tails.add(difference(first, second)));
        Method::Exact
    } else {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut shuffled = pooled.clone();
        for _ in 0..resamples {
            shuffled.shuffle(&mut rng);
            let (first, second) = shuffled.split_at(x.len());
            tails.add(difference(first, second));
        }
        Method::MonteCarlo
    };
    // The observed split is counted once more for random splits (it is already among the enumerated ones).
    let observed_again = if exact { 0.0 } else { 1.0 };
    let p = |count: usize| (count as f64 + observed_again) / (tails.splits as f64 + observed_again);
    let (less, greater) = (p(tails.at_most), p(tails.at_least));
    let p_value = match alternative {
        Alternative::Less => less,
        Alternative::Greater => greater,
        Alternative::TwoSided => (2.0 * less.min(greater)).min(1.0),
    };
    Ok(TestResult { statistic: observed, p_value, method })
}

/// Counts of null differences in each tail of the observed one.
struct Tails {
    observed: f64,
    /// scipy's relative tolerance, 100 ε·|observed|.
    tolerance: f64,
    at_most: usize,
    at_least: usize,
    splits: usize,
}

impl Tails {
    fn new(observed: f64) -> Self {
        Tails { observed, tolerance: (100.0 * f64::EPSILON * observed).abs(), at_most: 0, at_least: 0, splits: 0 }
    }

    fn add(&mut self, difference: f64) {
        self.splits += 1;
        self.at_most += usize::from(difference <= self.observed + self.tolerance);
        self.at_least += usize::from(difference >= self.observed - self.tolerance);
    }
}

/// C(n, k), or `None` if it does not fit in a u128.
fn binomial(n: usize, k: usize) -> Option<u128> {
    let k = k.min(n - k);
    // C(n, i+1) = C(n, i)·(n − i)/(i + 1) is an integer at every step.
    (0..k).try_fold(1u128, |c, i| Some(c.checked_mul((n - i) as u128)? / (i as u128 + 1)))
}

/// Calls `visit(first, second)` for every way to choose `size` of `pooled` (by position) as the first group, in
/// lexicographic order of the chosen positions. `1 ≤ size ≤ pooled.len()`.
fn for_each_split(pooled: &[f64], size: usize, mut visit: impl FnMut(&[f64], &[f64])) {
    let total = pooled.len();
    let mut chosen: Vec<usize> = (0..size).collect();
    let mut first = Vec::with_capacity(size);
    let mut second = Vec::with_capacity(total - size);
    loop {
        first.clear();
        second.clear();
        let mut next = 0;
        for (position, &value) in pooled.iter().enumerate() {
            if next < size && chosen[next] == position {
                first.push(value);
                next += 1;
            } else {
                second.push(value);
            }
        }
        visit(&first, &second);
        // Advance the rightmost position that can still move, and pack the ones after it behind it.
        let Some(k) = (0..size).rev().find(|&k| chosen[k] < total - size + k) else { return };
        chosen[k] += 1;
        for j in k + 1..size {
            chosen[j] = chosen[j - 1] + 1;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_support::{assert_close, ER, ER_MNR};
    use crate::Error;

    #[test]
    fn exact_difference_of_means_matches_scipy() {
        // scipy `permutation_test((x, y), mean difference, n_resamples=np.inf)`: 9, 244 and 18 of the 252 splits.
        let less = permutation_test(&ER_MNR, &ER, Aggregate::Mean, Alternative::Less, 1000, 1, 0).unwrap();
        assert_eq!((less.statistic, less.method), (-252.0, Method::Exact));
        assert_close(less.p_value, 9.0 / 252.0, 1e-12);
        let greater = permutation_test(&ER_MNR, &ER, Aggregate::Mean, Alternative::Greater, 1000, 1, 0).unwrap();
        assert_close(greater.p_value, 244.0 / 252.0, 1e-12);
        let two_sided = permutation_test(&ER_MNR, &ER, Aggregate::Mean, Alternative::TwoSided, 1000, 1, 0).unwrap();
        assert_close(two_sided.p_value, 18.0 / 252.0, 1e-12);
    }

    #[test]
    fn exact_difference_of_iqms_matches_scipy() {
        // IQM of 5 runs = mean of the middle 3: 310 − 570 = −260; scipy with trim_mean(·, 0.25): 9/252, 18/252.
        let less = permutation_test(&ER_MNR, &ER, Aggregate::Iqm, Alternative::Less, 252, 1, 0).unwrap();
        assert_eq!((less.statistic, less.method), (-260.0, Method::Exact));
        assert_close(less.p_value, 9.0 / 252.0, 1e-12);
        let two_sided = permutation_test(&ER_MNR, &ER, Aggregate::Iqm, Alternative::TwoSided, 252, 1, 0).unwrap();
        assert_close(two_sided.p_value, 18.0 / 252.0, 1e-12);
    }

    #[test]
    fn random_splits_approach_the_exact_p_value() {
        let random = permutation_test(&ER_MNR, &ER, Aggregate::Mean, Alternative::Less, 251, 20_000, 3).unwrap();
        assert_eq!(random.method, Method::MonteCarlo);
        // Binomial sd of the estimate at 20k draws: ~0.0013.
        assert_close(random.p_value, 9.0 / 252.0, 0.006);
        let again = permutation_test(&ER_MNR, &ER, Aggregate::Mean, Alternative::Less, 251, 20_000, 3).unwrap();
        assert_eq!(random, again);
        // With a single draw the p-value is (k + 1)/2, never 0.
        let one = permutation_test(&ER_MNR, &ER, Aggregate::Mean, Alternative::Less, 0, 1, 3).unwrap();
        assert!(one.p_value == 0.5 || one.p_value == 1.0, "{one:?}");
    }

    #[test]
    fn every_split_is_visited_once() {
        let pooled: Vec<f64> = (0..7_u32).map(f64::from).collect();
        let mut seen = std::collections::HashSet::new();
        for_each_split(&pooled, 3, |first, second| {
            assert_eq!((first.len(), second.len()), (3, 4));
            assert!(seen.insert(first.iter().map(|&v| v as u8).collect::<Vec<_>>()));
        });
        assert_eq!(seen.len(), 35);
        assert_eq!(binomial(7, 3), Some(35));
        assert_eq!(binomial(40, 20), Some(137_846_528_820));
        assert_eq!(binomial(5, 5), Some(1));
        assert_eq!(binomial(300, 150), None);
    }

    #[test]
    fn identical_groups_have_p_one_two_sided() {
        let result = permutation_test(&[1.0, 2.0], &[1.0, 2.0], Aggregate::Mean, Alternative::TwoSided, 100, 1, 0).unwrap();
        assert_eq!((result.statistic, result.p_value), (0.0, 1.0));
    }

    #[test]
    fn bad_input_is_an_error() {
        assert!(matches!(permutation_test(&[], &[1.0], Aggregate::Mean, Alternative::Less, 10, 10, 0), Err(Error::Empty { .. })));
        assert!(matches!(
            permutation_test(&[1.0], &[f64::NAN], Aggregate::Mean, Alternative::Less, 10, 10, 0),
            Err(Error::NotFinite { .. })
        ));
        assert_eq!(permutation_test(&[1.0], &[2.0], Aggregate::Mean, Alternative::Less, 10, 0, 0), Err(Error::ZeroResamples));
    }
}
