//! How well a score tells outcomes apart and follows a reference: ROC AUC and Spearman's ρ, the
//! quality measures of a shaping potential (does φ(s_t) rank the states of arriving episodes above
//! the others; does it fall as the geodesic distance grows).

use crate::improvement::of_valid;
use crate::{validate, Error, Result};

/// The ROC AUC of `scores` for `labels` (true = positive): the probability that a random
/// positive scores above a random negative, ties counted ½ (the Mann–Whitney U over n₊·n₋).
/// 0.5 is chance, 1 a perfect ranking. Errors when either class is empty.
pub fn roc_auc(scores: &[f64], labels: &[bool]) -> Result<f64> {
    validate::sample("scores", scores)?;
    if scores.len() != labels.len() {
        return Err(Error::LengthMismatch { what: "scores vs labels", left: scores.len(), right: labels.len() });
    }
    let pick = |class: bool| -> Vec<f64> { scores.iter().zip(labels).filter(|(_, &l)| l == class).map(|(&s, _)| s).collect() };
    let (positives, negatives) = (pick(true), pick(false));
    validate::sample("positive scores", &positives)?;
    validate::sample("negative scores", &negatives)?;
    Ok(of_valid(&positives, &negatives))
}

/// Midranks (1-based, ties sharing their mean rank) of finite values.
fn midranks(values: &[f64]) -> Vec<f64> {
    let mut order: Vec<usize> = (0..values.len()).collect();
    order.sort_unstable_by(|&a, &b| values[a].total_cmp(&values[b]));
    let mut ranks = vec![0.0; values.len()];
    let mut start = 0;
    while start < order.len() {
        let mut end = start + 1;
        while end < order.len() && values[order[end]] == values[order[start]] {
            end += 1;
        }
        let rank = (start + end + 1) as f64 / 2.0;
        order[start..end].iter().for_each(|&i| ranks[i] = rank);
        start = end;
    }
    ranks
}

/// Spearman's rank correlation of paired samples: Pearson's r of their midranks (scipy's
/// `spearmanr`). Errors on unequal lengths, fewer than two pairs, or a constant sample (no ranking
/// to correlate).
pub fn spearman(x: &[f64], y: &[f64]) -> Result<f64> {
    validate::sample("x", x)?;
    validate::sample("y", y)?;
    if x.len() != y.len() {
        return Err(Error::LengthMismatch { what: "x vs y", left: x.len(), right: y.len() });
    }
    if x.len() < 2 {
        return Err(Error::ZeroVariance { test: "Spearman's ρ", reason: "fewer than two pairs" });
    }
    let (rx, ry) = (midranks(x), midranks(y));
    let mean = (x.len() as f64 + 1.0) / 2.0;
    let (mut sxy, mut sxx, mut syy) = (0.0, 0.0, 0.0);
    for (a, b) in rx.iter().zip(&ry) {
        let (da, db) = (a - mean, b - mean);
        sxy += da * db;
        sxx += da * da;
        syy += db * db;
    }
    if sxx == 0.0 || syy == 0.0 {
        return Err(Error::ZeroVariance { test: "Spearman's ρ", reason: "a sample is constant" });
    }
    Ok(sxy / (sxx * syy).sqrt())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn auc_by_hand() {
        // Positives 0.9, 0.8, 0.4 against negatives 0.7, 0.4, 0.1: 3 + 3 + (0 + ½ + 1) = 7.5 of 9.
        let scores = [0.9, 0.7, 0.8, 0.4, 0.4, 0.1];
        let labels = [true, false, true, false, true, false];
        assert!((roc_auc(&scores, &labels).unwrap() - 7.5 / 9.0).abs() < 1e-12);
        let flipped: Vec<bool> = labels.iter().map(|l| !l).collect();
        assert!((roc_auc(&scores, &flipped).unwrap() - 1.5 / 9.0).abs() < 1e-12);
        assert!(matches!(roc_auc(&scores, &[true; 6]), Err(Error::Empty { .. })));
        assert!(matches!(roc_auc(&scores, &labels[..5]), Err(Error::LengthMismatch { .. })));
        assert!(matches!(roc_auc(&[0.1, f64::NAN], &[true, false]), Err(Error::NotFinite { .. })));
    }

    #[test]
    fn spearman_by_hand_and_as_scipy() {
        // Ranks of y = [5, 6, 7, 8, 7] are [1, 2, 3.5, 5, 3.5]: ρ = 8 / √(10 · 9.5).
        let rho = spearman(&[1.0, 2.0, 3.0, 4.0, 5.0], &[5.0, 6.0, 7.0, 8.0, 7.0]).unwrap();
        assert!((rho - 8.0 / 95f64.sqrt()).abs() < 1e-12);
        // scipy.stats.spearmanr([1, 2, 3, 4, 5], [5, 6, 7, 8, 7]).statistic
        assert!((rho - 0.8207826816681233).abs() < 1e-12);
        assert!((spearman(&[1.0, 2.0, 3.0], &[30.0, 20.0, 10.0]).unwrap() + 1.0).abs() < 1e-12);
        assert!(matches!(spearman(&[1.0, 1.0], &[1.0, 2.0]), Err(Error::ZeroVariance { .. })));
        assert!(matches!(spearman(&[1.0], &[1.0]), Err(Error::ZeroVariance { .. })));
        assert!(matches!(spearman(&[1.0, 2.0], &[1.0]), Err(Error::LengthMismatch { .. })));
    }
}
