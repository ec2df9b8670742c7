//! Holm–Bonferroni: deciding k claims at once with a family-wise error rate of at most α.

use serde::{Deserialize, Serialize};

use crate::{validate, Error, Result};

/// Holm's decision on one hypothesis.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct HolmDecision {
    /// The raw p-value, as given.
    pub p: f64,
    /// The Holm-adjusted p-value: reject at level α exactly when it is at most α.
    pub adjusted_p: f64,
    /// Whether the hypothesis is rejected at the `alpha` given to [`holm`].
    pub reject: bool,
}

/// The Holm–Bonferroni step-down procedure over `p_values`; the decisions come back in input order.
///
/// Sort the k p-values ascending, p₍₁₎ ≤ … ≤ p₍ₖ₎, and reject H₍ᵢ₎ while p₍ᵢ₎ ≤ α/(k − i + 1), stopping at the
/// first failure. The adjusted p-value of H₍ᵢ₎ is maxⱼ≤ᵢ min(1, (k − j + 1)·p₍ⱼ₎), the running maximum that makes
/// the adjusted values monotone. Equal p-values keep their input order.
pub fn holm(p_values: &[f64], alpha: f64) -> Result<Vec<HolmDecision>> {
    validate::sample("p_values", p_values)?;
    if let Some(index) = p_values.iter().position(|p| !(0.0..=1.0).contains(p)) {
        return Err(Error::OutOfRange { name: "p_values", value: p_values[index], range: "[0, 1]" });
    }
    validate::open_unit("alpha", alpha)?;

    let k = p_values.len();
    let mut order: Vec<usize> = (0..k).collect();
    order.sort_by(|&a, &b| p_values[a].total_cmp(&p_values[b]));
    let mut decisions = vec![HolmDecision { p: 0.0, adjusted_p: 0.0, reject: false }; k];
    let mut running_max: f64 = 0.0;
    let mut still_rejecting = true;
    for (rank, &index) in order.iter().enumerate() {
        let p = p_values[index];
        let hypotheses_left = (k - rank) as f64;
        running_max = running_max.max((hypotheses_left * p).min(1.0));
        // The threshold form of the definition, α/(k − i + 1), rather than `adjusted_p ≤ α`, so that a p-value on
        // the boundary is decided as the definition (and statsmodels) decides it.
        still_rejecting = still_rejecting && p <= alpha / hypotheses_left;
        decisions[index] = HolmDecision { p, adjusted_p: running_max, reject: still_rejecting };
    }
    Ok(decisions)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn assert_decisions(actual: &[HolmDecision], expected: &[(f64, f64, bool)]) {
        assert_eq!(actual.len(), expected.len());
        for (a, &(p, adjusted_p, reject)) in actual.iter().zip(expected) {
            assert_eq!((a.p, a.reject), (p, reject), "{a:?}");
            assert!((a.adjusted_p - adjusted_p).abs() < 1e-12, "{a:?} vs {adjusted_p}");
        }
    }

    #[test]
    fn hand_example() {
        // Sorted: 0.005 ≤ 0.05/4 reject, 0.01 ≤ 0.05/3 reject, 0.03 > 0.05/2 stop (0.04 is kept too).
        // Adjusted: 4·0.005 = 0.02, 3·0.01 = 0.03, 2·0.03 = 0.06, max(0.06, 1·0.04) = 0.06.
        let decisions = holm(&[0.01, 0.04, 0.03, 0.005], 0.05).unwrap();
        assert_decisions(&decisions, &[(0.01, 0.03, true), (0.04, 0.06, false), (0.03, 0.06, false), (0.005, 0.02, true)]);
    }

    #[test]
    fn step_down_stops_at_the_first_failure() {
        // 0.02 fails 0.05/3, so 0.021 and 0.022 are kept though each would pass its own threshold alone.
        let decisions = holm(&[0.022, 0.02, 0.021], 0.05).unwrap();
        assert!(decisions.iter().all(|d| !d.reject));
        assert_decisions(&decisions, &[(0.022, 0.06, false), (0.02, 0.06, false), (0.021, 0.06, false)]);
    }

    #[test]
    fn adjusted_p_values_are_capped_at_one() {
        assert_decisions(&holm(&[0.3, 0.9, 0.6], 0.05).unwrap(), &[(0.3, 0.9, false), (0.9, 1.0, false), (0.6, 1.0, false)]);
        // One hypothesis: Holm is the plain test.
        assert_decisions(&holm(&[0.04], 0.05).unwrap(), &[(0.04, 0.04, true)]);
    }

    #[test]
    fn bad_input_is_an_error() {
        assert!(matches!(holm(&[], 0.05), Err(Error::Empty { .. })));
        assert!(matches!(holm(&[0.1, f64::NAN], 0.05), Err(Error::NotFinite { index: 1, .. })));
        assert!(matches!(holm(&[0.1, 1.5], 0.05), Err(Error::OutOfRange { value, .. }) if value == 1.5));
        assert!(matches!(holm(&[0.1], 0.0), Err(Error::OutOfRange { name: "alpha", .. })));
        assert!(matches!(holm(&[0.1], 1.0), Err(Error::OutOfRange { name: "alpha", .. })));
    }
}
