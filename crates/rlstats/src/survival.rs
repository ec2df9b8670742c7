//! Time to solve with censoring: the Kaplan–Meier "fraction solved by iteration t" and the log-rank test.
//!
//! A run that never solves the task within its budget is censored at the budget, not missing: dropping it biases
//! toward fast methods, and counting it as solved at the budget understates the true time.

use serde::{Deserialize, Serialize};

use crate::normal::erfc;
use crate::{Error, Method, Result, TestResult};

/// One run's time to solve: the iteration it solved the task at, or the last iteration it ran (censored).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Observation {
    /// When the run solved the task, or when it stopped unsolved.
    pub time: f64,
    /// Whether the run solved the task at `time` (false: censored at `time`).
    pub solved: bool,
}

impl Observation {
    /// A run that solved the task at `time`.
    pub fn solved_at(time: f64) -> Self {
        Observation { time, solved: true }
    }

    /// A run that stopped unsolved at `time`.
    pub fn censored_at(time: f64) -> Self {
        Observation { time, solved: false }
    }
}

/// The Kaplan–Meier estimate at one distinct observed time.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct KmPoint {
    /// The time.
    pub time: f64,
    /// Runs still unsolved just before `time` (nᵢ), censored ones at `time` included.
    pub at_risk: usize,
    /// Runs that solved the task at `time` (dᵢ).
    pub events: usize,
    /// Runs censored at `time`; they leave the risk set after it.
    pub censored: usize,
    /// F(t) = 1 − Πₜᵢ≤ₜ (1 − dᵢ/nᵢ): the estimated fraction of runs solved by `time`.
    pub fraction_solved: f64,
    /// Greenwood's standard error of S(t) = 1 − F(t) (and so of F(t)): S(t)·√(Σₜᵢ≤ₜ dᵢ/(nᵢ(nᵢ − dᵢ))).
    /// It is 0 once every remaining run has solved (S = 0), where the formula is 0·∞.
    pub greenwood_se: f64,
}

/// The Kaplan–Meier estimate of the fraction solved, one point per distinct time (solve or censoring), ascending.
///
/// A run censored at the same time as a solve is counted at risk at that time (solves come first), the usual
/// convention.
pub fn kaplan_meier(observations: &[Observation]) -> Result<Vec<KmPoint>> {
    let groups = grouped_by_time(&[("observations", observations)])?;
    let mut at_risk = observations.len();
    let mut survival = 1.0;
    let mut greenwood_sum = 0.0;
    let mut points = Vec::with_capacity(groups.len());
    for group in groups {
        let (events, censored) = (group.events[0], group.censored[0]);
        if events > 0 {
            survival *= 1.0 - events as f64 / at_risk as f64;
            if events < at_risk {
                greenwood_sum += events as f64 / (at_risk as f64 * (at_risk - events) as f64);
            }
        }
        let greenwood_se = if survival > 0.0 { survival * greenwood_sum.sqrt() } else { 0.0 };
        points.push(KmPoint { time: group.time, at_risk, events, censored, fraction_solved: 1.0 - survival, greenwood_se });
        at_risk -= events + censored;
    }
    Ok(points)
}

/// The log-rank test of whether `a` and `b` solve at the same rate over time (lifelines' and scipy's
/// `logrank`, two-sided).
///
/// At each distinct solve time with nₐ, n_b runs at risk and d solves in all, group `a` expects d·nₐ/n solves with
/// hypergeometric variance d·(nₐ/n)(n_b/n)(n − d)/(n − 1). `statistic` is χ² = (Oₐ − Eₐ)²/V, chi-square with one
/// degree of freedom under the null, and the p-value is P(χ²₁ ≥ χ²) = erfc(√(χ²/2)) ([`Method::Normal`]).
/// If no run solves while both groups still have runs at risk, the statistic has no variance and the result is
/// [`Error::ZeroVariance`].
pub fn logrank_test(a: &[Observation], b: &[Observation]) -> Result<TestResult> {
    let groups = grouped_by_time(&[("a", a), ("b", b)])?;
    let (mut at_risk_a, mut at_risk_b) = (a.len() as f64, b.len() as f64);
    let (mut observed_a, mut expected_a, mut variance) = (0.0, 0.0, 0.0);
    for group in groups {
        let events = (group.events[0] + group.events[1]) as f64;
        let at_risk = at_risk_a + at_risk_b;
        if events > 0.0 {
            observed_a += group.events[0] as f64;
            expected_a += events * at_risk_a / at_risk;
            if at_risk > 1.0 {
                variance += events * (at_risk_a / at_risk) * (at_risk_b / at_risk) * (at_risk - events) / (at_risk - 1.0);
            }
        }
        at_risk_a -= (group.events[0] + group.censored[0]) as f64;
        at_risk_b -= (group.events[1] + group.censored[1]) as f64;
    }
    if variance <= 0.0 {
        return Err(Error::ZeroVariance { test: "log-rank test", reason: "no solve happened while both groups had runs at risk" });
    }
    let chi_square = (observed_a - expected_a).powi(2) / variance;
    Ok(TestResult { statistic: chi_square, p_value: erfc((chi_square / 2.0).sqrt()), method: Method::Normal })
}

/// Solves and censorings per group at one distinct time.
struct TimeGroup {
    time: f64,
    events: [usize; 2],
    censored: [usize; 2],
}

/// The observations of one or two named samples, pooled and grouped by distinct time, ascending. Every sample
/// must be non-empty with finite times.
fn grouped_by_time(samples: &[(&str, &[Observation])]) -> Result<Vec<TimeGroup>> {
    let mut pooled = Vec::new();
    for (sample, &(name, observations)) in samples.iter().enumerate() {
        if observations.is_empty() {
            return Err(Error::Empty { what: name.to_owned() });
        }
        if let Some(index) = observations.iter().position(|o| !o.time.is_finite()) {
            return Err(Error::NotFinite { what: name.to_owned(), index, value: observations[index].time });
        }
        pooled.extend(observations.iter().map(|o| (o.time, sample, o.solved)));
    }
    pooled.sort_unstable_by(|a, b| a.0.total_cmp(&b.0));
    // `==` so that −0.0 and 0.0 are one time.
    let groups = pooled.chunk_by(|a, b| a.0 == b.0).map(|same_time| {
        let mut group = TimeGroup { time: same_time[0].0, events: [0; 2], censored: [0; 2] };
        for &(_, sample, solved) in same_time {
            if solved {
                group.events[sample] += 1;
            } else {
                group.censored[sample] += 1;
            }
        }
        group
    });
    Ok(groups.collect())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_support::assert_close;

    fn observations(times: &[f64], solved: &[bool]) -> Vec<Observation> {
        times.iter().zip(solved).map(|(&time, &solved)| Observation { time, solved }).collect()
    }

    #[test]
    fn kaplan_meier_hand_example() {
        // Solved at 1, 2, 2 and 4; censored at 3.
        // t = 1: n = 5, d = 1: S = 4/5; Greenwood Σ = 1/(5·4) = 0.05, Var = 0.64·0.05 = 0.032.
        // t = 2: n = 4, d = 2: S = 0.8·2/4 = 0.4; Σ = 0.05 + 2/(4·2) = 0.3, Var = 0.16·0.3 = 0.048.
        // t = 3: n = 2, one censored: S unchanged.
        // t = 4: n = 1, d = 1: S = 0, F = 1, se 0 by convention.
        let runs = observations(&[2.0, 1.0, 3.0, 4.0, 2.0], &[true, true, false, true, true]);
        let points = kaplan_meier(&runs).unwrap();
        let table: Vec<_> = points.iter().map(|p| (p.time, p.at_risk, p.events, p.censored)).collect();
        assert_eq!(table, vec![(1.0, 5, 1, 0), (2.0, 4, 2, 0), (3.0, 2, 0, 1), (4.0, 1, 1, 0)]);
        for (point, (fraction, variance)) in points.iter().zip([(0.2, 0.032), (0.6, 0.048), (0.6, 0.048), (1.0, 0.0)]) {
            assert_close(point.fraction_solved, fraction, 1e-12);
            assert_close(point.greenwood_se, f64::sqrt(variance), 1e-12);
        }
    }

    #[test]
    fn kaplan_meier_without_censoring_is_the_empirical_cdf() {
        let runs: Vec<_> = [30.0, 10.0, 20.0, 40.0].into_iter().map(Observation::solved_at).collect();
        let points = kaplan_meier(&runs).unwrap();
        assert_eq!(points.iter().map(|p| p.time).collect::<Vec<_>>(), [10.0, 20.0, 30.0, 40.0]);
        for (point, expected) in points.iter().zip([0.25, 0.5, 0.75, 1.0]) {
            assert_close(point.fraction_solved, expected, 1e-12);
        }
    }

    #[test]
    fn nothing_solved_stays_at_zero() {
        let runs = [Observation::censored_at(1500.0), Observation::censored_at(1500.0)];
        let points = kaplan_meier(&runs).unwrap();
        assert_eq!(points, vec![KmPoint { time: 1500.0, at_risk: 2, events: 0, censored: 2, fraction_solved: 0.0, greenwood_se: 0.0 }]);
    }

    #[test]
    fn logrank_matches_a_hand_computation_and_scipy() {
        // a: solved 1, 2, 2, 4, censored 3; b: solved 2, 3, 5, 7, censored 6.
        // Oₐ = 4, Eₐ = 1/2 + 3·4/9 + 2/6 + 1/4 = 29/12, V = 1/4 + 5/9 + 2/9 + 3/16 = 175/144:
        // χ² = (19/12)²/(175/144) = 361/175; scipy.stats.logrank gives z² = 2.062857142857143, p = 0.15092695006671622.
        let a = observations(&[1.0, 2.0, 2.0, 3.0, 4.0], &[true, true, true, false, true]);
        let b = observations(&[2.0, 3.0, 5.0, 6.0, 7.0], &[true, true, true, false, true]);
        let result = logrank_test(&a, &b).unwrap();
        assert_close(result.statistic, 361.0 / 175.0, 1e-12);
        assert_close(result.p_value, 0.15092695006671622, 1e-9);
        assert_eq!(result.method, Method::Normal);
        // Symmetric in the groups.
        assert_close(logrank_test(&b, &a).unwrap().statistic, result.statistic, 1e-12);
    }

    #[test]
    fn logrank_matches_scipy_on_a_larger_example() {
        let a = observations(
            &[3.0, 5.0, 7.0, 9.0, 11.0, 13.0, 15.0, 15.0, 20.0, 20.0],
            &[true, true, true, true, false, true, true, false, false, false],
        );
        let b = observations(
            &[1.0, 2.0, 2.0, 4.0, 5.0, 6.0, 6.0, 8.0, 10.0, 12.0],
            &[true, true, true, true, true, false, true, true, true, false],
        );
        let result = logrank_test(&a, &b).unwrap();
        // scipy.stats.logrank: z = −2.12980067851821.
        assert_close(result.statistic, 4.536050930216628, 1e-9);
        assert_close(result.p_value, 0.033188072655132635, 1e-9);
    }

    #[test]
    fn bad_input_is_an_error() {
        assert!(matches!(kaplan_meier(&[]), Err(Error::Empty { .. })));
        assert!(matches!(kaplan_meier(&[Observation::solved_at(f64::NAN)]), Err(Error::NotFinite { index: 0, .. })));
        let one = [Observation::solved_at(1.0)];
        assert!(matches!(logrank_test(&one, &[]), Err(Error::Empty { what }) if what == "b"));
        let censored = [Observation::censored_at(5.0)];
        assert!(matches!(logrank_test(&censored, &censored), Err(Error::ZeroVariance { .. })));
    }
}
