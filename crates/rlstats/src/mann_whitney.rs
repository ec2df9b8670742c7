//! The Mann–Whitney U test (Wilcoxon rank-sum), exact for small samples without ties.

use crate::normal::normal_sf;
use crate::{validate, Alternative, Method, Result, TestResult};

/// Largest sample size (of either sample) for which [`mann_whitney`] uses the exact null distribution.
///
/// scipy's `method="auto"` goes exact only up to 8; the exact distribution is cheap far beyond that (at 20 × 20 it
/// is a polynomial of 401 integer coefficients), and with 5–20 runs per method exactness is where it matters.
pub const EXACT_MAX_SAMPLE_SIZE: usize = 20;

/// U for `x`: the number of pairs (xᵢ, yⱼ) with xᵢ > yⱼ, ties counted ½.
///
/// U/(n·m) is the probability that a random run of `x` beats a random run of `y`
/// ([`probability_of_improvement`](crate::probability_of_improvement)).
pub fn mann_whitney_u(x: &[f64], y: &[f64]) -> Result<f64> {
    validate::sample("x", x)?;
    validate::sample("y", y)?;
    Ok(Ranks::of(x, y).u_x)
}

/// The Mann–Whitney U test of `x` against `y`, with scipy's definitions (`scipy.stats.mannwhitneyu`).
///
/// `statistic` is U for `x` (see [`mann_whitney_u`]) whatever the alternative. The p-value is
///
/// - [`Method::Exact`] when neither sample has more than [`EXACT_MAX_SAMPLE_SIZE`] runs and no value occurs twice
///   in the pooled sample: the exact null distribution of U (all C(n+m, n) rank arrangements equally likely);
/// - [`Method::Normal`] otherwise: the normal approximation with the tie correction of the variance and a
///   continuity correction of ½. If every value is the same the variance is 0 and the p-value is 1.
///
/// Two-sided p-values are twice the smaller tail, capped at 1.
pub fn mann_whitney(x: &[f64], y: &[f64], alternative: Alternative) -> Result<TestResult> {
    validate::sample("x", x)?;
    validate::sample("y", y)?;
    let ranks = Ranks::of(x, y);
    let (n, m) = (x.len(), y.len());
    let u_y = (n * m) as f64 - ranks.u_x;
    // Each alternative becomes an upper tail P(U ≥ u) of the (symmetric) null distribution.
    let (u, tails) = match alternative {
        Alternative::Greater => (ranks.u_x, 1.0),
        Alternative::Less => (u_y, 1.0),
        Alternative::TwoSided => (ranks.u_x.max(u_y), 2.0),
    };
    let exact = ranks.tie_term == 0.0 && n <= EXACT_MAX_SAMPLE_SIZE && m <= EXACT_MAX_SAMPLE_SIZE;
    let (upper_tail, method) = if exact {
        // Without ties every rank is an integer, so U is too.
        (exact_upper_tail(u.round() as usize, n, m), Method::Exact)
    } else {
        (normal_upper_tail(u, n, m, ranks.tie_term), Method::Normal)
    };
    Ok(TestResult { statistic: ranks.u_x, p_value: (tails * upper_tail).min(1.0), method })
}

/// What the test needs from the pooled ranking.
pub(crate) struct Ranks {
    /// U for `x`.
    pub(crate) u_x: f64,
    /// Σ (t³ − t) over groups of t equal values in the pooled sample; 0 without ties.
    tie_term: f64,
}

impl Ranks {
    /// Midranks of the pooled sample (finite values).
    pub(crate) fn of(x: &[f64], y: &[f64]) -> Self {
        let mut pooled: Vec<(f64, bool)> = x.iter().map(|&v| (v, true)).chain(y.iter().map(|&v| (v, false))).collect();
        pooled.sort_unstable_by(|a, b| a.0.total_cmp(&b.0));
        let mut rank_sum_x = 0.0;
        let mut tie_term = 0.0;
        let mut ranked = 0;
        // `==` (not total_cmp) so that −0.0 and 0.0 tie.
        for tied in pooled.chunk_by(|a, b| a.0 == b.0) {
            let size = tied.len() as f64;
            // Ranks ranked+1 ..= ranked+size share their mean, a multiple of ½, so the sums stay exact.
            let midrank = ranked as f64 + (size + 1.0) / 2.0;
            let from_x = tied.iter().filter(|(_, in_x)| *in_x).count() as f64;
            rank_sum_x += midrank * from_x;
            tie_term += size * size * size - size;
            ranked += tied.len();
        }
        let n = x.len() as f64;
        Ranks { u_x: rank_sum_x - n * (n + 1.0) / 2.0, tie_term }
    }
}

/// P(U ≥ u) under the null for sample sizes n and m, counted exactly.
fn exact_upper_tail(u: usize, n: usize, m: usize) -> f64 {
    let counts = u_counts(n, m);
    let total: u64 = counts.iter().sum();
    let tail: u64 = counts.iter().skip(u).sum();
    tail as f64 / total as f64
}

/// How many of the C(n+m, n) arrangements give U = 0, 1, …, n·m.
///
/// They are the coefficients of the Gaussian binomial [n+m choose n]_q, built up with
/// [m+i choose i] = [m+i−1 choose i−1] · (1 − q^(m+i)) / (1 − q^i); both steps are exact in integers.
/// For n, m ≤ 20 every coefficient is below C(40, 20) ≈ 1.4e11, far inside i64.
fn u_counts(n: usize, m: usize) -> Vec<u64> {
    let mut poly: Vec<i64> = vec![1];
    for i in 1..=n {
        // Multiply by (1 − q^(m+i)).
        let shift = m + i;
        poly.resize(poly.len() + shift, 0);
        for k in (shift..poly.len()).rev() {
            poly[k] -= poly[k - shift];
        }
        // Divide by (1 − q^i): b[k] = a[k] + b[k − i]; the division is exact, so the top i coefficients become 0.
        for k in i..poly.len() {
            poly[k] += poly[k - i];
        }
        poly.truncate(poly.len() - i);
    }
    poly.into_iter().map(|c| c.unsigned_abs()).collect()
}

/// P(U ≥ u) from the normal approximation, with scipy's tie and continuity corrections.
fn normal_upper_tail(u: f64, n: usize, m: usize, tie_term: f64) -> f64 {
    let (n, m) = (n as f64, m as f64);
    let total = n + m;
    let mean = n * m / 2.0;
    let sd = (n * m / 12.0 * ((total + 1.0) - tie_term / (total * (total - 1.0)))).sqrt();
    if sd.is_nan() || sd <= 0.0 {
        // All values equal: no evidence either way (scipy gets the same 1 from −0.5/0 = −∞).
        return 1.0;
    }
    normal_sf((u - mean - 0.5) / sd)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_support::{assert_close, ER, ER_MNR};
    use crate::Error;

    // ER+MNR vs ER from the statistics notes; scipy 1.17 `mannwhitneyu(x, y, method="exact")`.

    #[test]
    fn u_counts_pairs_with_half_ties() {
        assert_eq!(mann_whitney_u(&ER_MNR, &ER).unwrap(), 4.0);
        assert_eq!(mann_whitney_u(&ER, &ER_MNR).unwrap(), 21.0);
        // 2 > 1 (1), 2 = 2 (½), 3 > 1, 2 (2), 3 = 3 (½): 4.
        assert_eq!(mann_whitney_u(&[2.0, 3.0], &[1.0, 2.0, 3.0]).unwrap(), 4.0);
        assert_eq!(mann_whitney_u(&[-0.0], &[0.0]).unwrap(), 0.5);
    }

    #[test]
    fn exact_p_values_of_the_notes_example() {
        let less = mann_whitney(&ER_MNR, &ER, Alternative::Less).unwrap();
        assert_eq!((less.statistic, less.method), (4.0, Method::Exact));
        // P(U ≤ 4) = (1 + 1 + 2 + 3 + 5)/C(10, 5) = 12/252.
        assert_close(less.p_value, 12.0 / 252.0, 1e-12);
        assert_close(less.p_value, 0.047619047619047616, 1e-12);
        let two_sided = mann_whitney(&ER_MNR, &ER, Alternative::TwoSided).unwrap();
        assert_close(two_sided.p_value, 24.0 / 252.0, 1e-12);
        assert_close(two_sided.p_value, 0.0952, 1e-4);
        let greater = mann_whitney(&ER_MNR, &ER, Alternative::Greater).unwrap();
        assert_close(greater.p_value, 245.0 / 252.0, 1e-12);
    }

    #[test]
    fn exact_p_values_of_fully_separated_samples() {
        let low = [1.0, 2.0, 3.0, 4.0, 5.0];
        let high = [6.0, 7.0, 8.0, 9.0, 10.0];
        let greater = mann_whitney(&high, &low, Alternative::Greater).unwrap();
        assert_eq!(greater.statistic, 25.0);
        assert_close(greater.p_value, 1.0 / 252.0, 1e-12);
        assert_close(mann_whitney(&high, &low, Alternative::TwoSided).unwrap().p_value, 2.0 / 252.0, 1e-12);
        assert_close(mann_whitney(&low, &high, Alternative::Less).unwrap().p_value, 1.0 / 252.0, 1e-12);
        // One run each: U = 1 with probability ½.
        assert_close(mann_whitney(&[2.0], &[1.0], Alternative::Greater).unwrap().p_value, 0.5, 1e-12);
        assert_close(mann_whitney(&[2.0], &[1.0], Alternative::TwoSided).unwrap().p_value, 1.0, 1e-12);
    }

    #[test]
    fn exact_at_the_largest_exact_size() {
        // x = 0, 2, …, 38 and y = 7, 9, …, 45: scipy `method="exact"` gives U = 136, p = 0.0429570099928469.
        let x: Vec<f64> = (0..20_u32).map(|i| f64::from(2 * i)).collect();
        let y: Vec<f64> = (0..20_u32).map(|i| f64::from(2 * i + 7)).collect();
        let less = mann_whitney(&x, &y, Alternative::Less).unwrap();
        assert_eq!((less.statistic, less.method), (136.0, Method::Exact));
        assert_close(less.p_value, 0.0429570099928469, 1e-12);
        assert_close(mann_whitney(&x, &y, Alternative::TwoSided).unwrap().p_value, 0.0859140199856938, 1e-12);
        // One more run in x and the normal approximation takes over.
        let x21: Vec<f64> = (0..21_u32).map(|i| f64::from(2 * i)).collect();
        assert_eq!(mann_whitney(&x21, &y, Alternative::Less).unwrap().method, Method::Normal);
    }

    #[test]
    fn the_exact_distribution_counts_every_arrangement() {
        let counts = u_counts(5, 5);
        assert_eq!(&counts[..5], &[1, 1, 2, 3, 5]);
        assert_eq!(counts.iter().sum::<u64>(), 252);
        assert_eq!(counts.len(), 26);
        // Symmetric about n·m/2.
        assert!(counts.iter().eq(counts.iter().rev()));
        assert_eq!(u_counts(20, 20).iter().sum::<u64>(), 137_846_528_820);
        assert_eq!(u_counts(3, 1), vec![1, 1, 1, 1]);
    }

    #[test]
    fn ties_use_the_normal_approximation_with_tie_correction() {
        // scipy `mannwhitneyu(a, b)` (auto → asymptotic because of ties): U = 14.
        let a = [1.0, 2.0, 2.0, 3.0, 4.0, 5.0, 5.0, 6.0];
        let b = [3.0, 4.0, 4.0, 5.0, 6.0, 7.0, 8.0, 8.0, 9.0];
        for (alternative, expected) in [
            (Alternative::Less, 0.018570063117197645),
            (Alternative::Greater, 0.9854142395792239),
            (Alternative::TwoSided, 0.03714012623439529),
        ] {
            let result = mann_whitney(&a, &b, alternative).unwrap();
            assert_eq!((result.statistic, result.method), (14.0, Method::Normal));
            assert_close(result.p_value, expected, 1e-9);
        }
    }

    #[test]
    fn large_samples_use_the_normal_approximation() {
        // 25 and 22 distinct values; scipy `method="asymptotic"`: U = 297.
        let x: Vec<f64> = (0..25_u32).map(|i| f64::from(i) * 1.5 + 0.25).collect();
        let y: Vec<f64> = (0..22_u32).map(|i| f64::from(i) * 1.3 + 3.1).collect();
        for (alternative, expected) in [
            (Alternative::Less, 0.6842802091766051),
            (Alternative::Greater, 0.32333917579043214),
            (Alternative::TwoSided, 0.6466783515808643),
        ] {
            let result = mann_whitney(&x, &y, alternative).unwrap();
            assert_eq!((result.statistic, result.method), (297.0, Method::Normal));
            assert_close(result.p_value, expected, 1e-9);
        }
    }

    #[test]
    fn identical_values_give_p_one() {
        let result = mann_whitney(&[3.0; 4], &[3.0; 6], Alternative::TwoSided).unwrap();
        assert_eq!((result.statistic, result.p_value, result.method), (12.0, 1.0, Method::Normal));
    }

    #[test]
    fn bad_samples_are_errors() {
        assert!(matches!(mann_whitney(&[], &[1.0], Alternative::Less), Err(Error::Empty { what }) if what == "x"));
        assert!(matches!(mann_whitney_u(&[1.0], &[]), Err(Error::Empty { what }) if what == "y"));
        assert!(matches!(mann_whitney(&[1.0], &[2.0, f64::NAN], Alternative::Less), Err(Error::NotFinite { index: 1, .. })));
    }
}
