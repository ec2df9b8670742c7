//! The paper's claims as docs/PROTOCOL.md states them: each claim's test or CI rule on per-run
//! outcomes, and the verdicts after Holm's correction across the family of nine tests.
//!
//! The examples compute the claims they have data for (`static_maps` C1–C5, `dynamic_map` C6–C7)
//! and save them as `tables/claims.csv`. [`decide`] applies Holm over the whole family; a claim of
//! the family that has not run yet counts with p = 1, which can only make the others harder to
//! reject, so a verdict given before the family is complete never has to be withdrawn.

use std::path::Path;

use rlstats::{Alternative, Interval};
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::report::stats::{fmt_rate_ci, ranked_times, rate_ci, RunOutcome, TimeUnit, CENSORED_RANK};

/// The claims in Holm's family (docs/PROTOCOL.md, marked (H)).
pub const FAMILY: [&str; 9] = ["C1a", "C1b", "C2a", "C2b", "C4b", "C5", "C6a", "C6b", "C7"];
/// The family-wise error rate.
pub const ALPHA: f64 = 0.05;
/// C2's non-inferiority margin: ER+MNR may need up to 1.25× ER+CAML's iterations.
pub const C2_MARGIN: f64 = 1.25;
/// C3's and C4a's thresholds on a mean success rate.
pub const C3_CEILING: f64 = 0.10;
/// See [`C3_CEILING`].
pub const C4A_FLOOR: f64 = 0.5;

/// A claim's verdict (docs/PROTOCOL.md, "Verdicts").
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Verdict {
    /// The test rejects after Holm (or the CI rule holds).
    Supported,
    /// Neither supported nor contradicted.
    NotSupported,
    /// The opposite one-sided test rejects at α without correction (or the CI rule's opposite holds).
    Contradicted,
}

impl Verdict {
    /// The word the reports use.
    pub fn label(self) -> &'static str {
        match self {
            Verdict::Supported => "supported",
            Verdict::NotSupported => "not supported",
            Verdict::Contradicted => "contradicted",
        }
    }
}

/// One claim, measured: what a report row and `claims.csv` hold.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ClaimResult {
    /// `C1a` … `C7`.
    pub claim: String,
    /// The statement tested, with the map.
    pub statement: String,
    /// The numbers behind it (medians, solved runs, CIs), for the reader.
    pub evidence: String,
    /// Runs (or seeds) in the first and the second sample (the second is 0 for a CI rule).
    pub n_first: usize,
    /// See `n_first`.
    pub n_second: usize,
    /// The one-sided p of the claim's test; empty for a claim decided by a CI rule.
    pub p_value: Option<f64>,
    /// The one-sided p of the opposite direction (the "contradicted" test).
    pub p_opposite: Option<f64>,
    /// The verdict of a CI-rule claim; empty for a tested claim, which [`decide`] decides.
    pub rule_verdict: Option<Verdict>,
}

/// A claim with its Holm-adjusted p and verdict.
#[derive(Clone, Debug, PartialEq)]
pub struct Decided {
    /// The measurement.
    pub result: ClaimResult,
    /// The Holm-adjusted p over the family (tested claims only).
    pub p_holm: Option<f64>,
    /// The verdict.
    pub verdict: Verdict,
}

fn stats_err(claim: &str, e: rlstats::Error) -> Error {
    Error::Config { file: "claims".into(), message: format!("{claim}: {e}") }
}

fn median(x: &[f64]) -> f64 {
    rlstats::median(x).unwrap_or(f64::NAN)
}

/// The one-sided Mann–Whitney p of `x` against `y` in the claim's direction (`x` smaller when
/// `x_smaller`, else larger), and of the opposite direction.
fn both_ways(claim: &str, x: &[f64], y: &[f64], x_smaller: bool) -> Result<(f64, f64)> {
    let (claimed, opposite) = if x_smaller { (Alternative::Less, Alternative::Greater) } else { (Alternative::Greater, Alternative::Less) };
    let p = rlstats::mann_whitney(x, y, claimed).map_err(|e| stats_err(claim, e))?.p_value;
    let q = rlstats::mann_whitney(x, y, opposite).map_err(|e| stats_err(claim, e))?.p_value;
    Ok((p, q))
}

fn solved_count(runs: &[&RunOutcome]) -> usize {
    runs.iter().filter(|r| r.solved).count()
}

fn times(runs: &[&RunOutcome]) -> Vec<f64> {
    runs.iter().map(|r| r.time_to_solve).collect()
}

/// C1 and C5: runs `a` need fewer iterations than runs `b` (time to solve, censored runs at their
/// censoring time, one-sided Mann–Whitney).
pub fn fewer_iterations_claim(
    claim: &str,
    statement: String,
    (a_label, a): (&str, &[&RunOutcome]),
    (b_label, b): (&str, &[&RunOutcome]),
) -> Result<ClaimResult> {
    let (x, y) = (times(a), times(b));
    let (p, q) = both_ways(claim, &ranked_times(a), &ranked_times(b), true)?;
    let p_later = rlstats::probability_of_improvement(&ranked_times(a), &ranked_times(b)).map_err(|e| stats_err(claim, e))?;
    Ok(ClaimResult {
        claim: claim.into(),
        statement,
        evidence: format!(
            "median time to solve {a_label} {:.0} ({}/{} solved) vs {b_label} {:.0} ({}/{} solved); P({a_label} run solves later) = {p_later:.2}",
            median(&x),
            solved_count(a),
            a.len(),
            median(&y),
            solved_count(b),
            b.len()
        ),
        n_first: a.len(),
        n_second: b.len(),
        p_value: Some(p),
        p_opposite: Some(q),
        rule_verdict: None,
    })
}

/// C2: ER+MNR needs no more than [`C2_MARGIN`] × ER+CAML's iterations (non-inferiority). The test
/// compares ER+MNR's times with ER+CAML's solved times × the margin; censored runs of both rank
/// last, tied. Its opposite: ER+MNR needs more iterations than ER+CAML (unscaled).
pub fn non_inferior_claim(claim: &str, map: &str, mnr: &[&RunOutcome], caml: &[&RunOutcome]) -> Result<ClaimResult> {
    let scaled = |runs: &[&RunOutcome], factor: f64| -> Vec<f64> {
        runs.iter().map(|r| if r.solved { r.time_to_solve * factor } else { CENSORED_RANK }).collect()
    };
    let p = rlstats::mann_whitney(&scaled(mnr, 1.0), &scaled(caml, C2_MARGIN), Alternative::Less).map_err(|e| stats_err(claim, e))?;
    let q = rlstats::mann_whitney(&ranked_times(mnr), &ranked_times(caml), Alternative::Greater).map_err(|e| stats_err(claim, e))?;
    Ok(ClaimResult {
        claim: claim.into(),
        statement: format!(
            "ER+MNR needs no more {} than ER+CAML on {map} (margin {C2_MARGIN}×)",
            TimeUnit::of_runs(mnr.iter().copied()).label()
        ),
        evidence: format!(
            "median time to solve ER+MNR {:.0} ({}/{} solved) vs ER+CAML {:.0} ({}/{} solved)",
            median(&times(mnr)),
            solved_count(mnr),
            mnr.len(),
            median(&times(caml)),
            solved_count(caml),
            caml.len()
        ),
        n_first: mnr.len(),
        n_second: caml.len(),
        p_value: Some(p.p_value),
        p_opposite: Some(q.p_value),
        rule_verdict: None,
    })
}

/// C4b, C6 and C7: per-seed success rates `a` are higher than `b` (one-sided Mann–Whitney).
pub fn higher_success_claim(
    claim: &str,
    statement: String,
    (a_label, a): (&str, &[f64]),
    (b_label, b): (&str, &[f64]),
    seed: u64,
) -> Result<ClaimResult> {
    let (p, q) = both_ways(claim, a, b, false)?;
    let (ca, cb) = (rate_ci(a, seed)?, rate_ci(b, seed)?);
    Ok(ClaimResult {
        claim: claim.into(),
        statement,
        evidence: format!("mean success {a_label} {} vs {b_label} {}", fmt_rate_ci(&ca), fmt_rate_ci(&cb)),
        n_first: a.len(),
        n_second: b.len(),
        p_value: Some(p),
        p_opposite: Some(q),
        rule_verdict: None,
    })
}

/// C3: MNR's per-run maximum success rate stays near 0 on every map given: supported if each map's
/// CI upper bound of the mean is ≤ [`C3_CEILING`], contradicted if any lower bound exceeds it.
pub fn negative_control_claim(per_map: &[(String, Vec<f64>)], seed: u64) -> Result<ClaimResult> {
    let mut cis: Vec<(String, Interval)> = Vec::new();
    for (map, rates) in per_map {
        cis.push((map.clone(), rate_ci(rates, seed)?));
    }
    let verdict = if cis.iter().any(|(_, ci)| ci.lo > C3_CEILING) {
        Verdict::Contradicted
    } else if !cis.is_empty() && cis.iter().all(|(_, ci)| ci.hi <= C3_CEILING) {
        Verdict::Supported
    } else {
        Verdict::NotSupported
    };
    let evidence: Vec<String> = cis.iter().map(|(m, ci)| format!("{m}: mean max success {}", fmt_rate_ci(ci))).collect();
    Ok(ClaimResult {
        claim: "C3".into(),
        statement: format!("MNR alone stays at 0 % (CI upper bound ≤ {:.0} % on each map)", 100.0 * C3_CEILING),
        evidence: evidence.join("; "),
        n_first: per_map.iter().map(|(_, r)| r.len()).min().unwrap_or(0),
        n_second: 0,
        p_value: None,
        p_opposite: None,
        rule_verdict: Some(verdict),
    })
}

/// C4a: T-MAP 1 policies succeed on GT-MAP 1: supported if the CI lower bound of the per-seed mean
/// is ≥ [`C4A_FLOOR`], contradicted if its upper bound is below it.
pub fn transfer_success_claim(map: &str, rates: &[f64], seed: u64) -> Result<ClaimResult> {
    let ci = rate_ci(rates, seed)?;
    let verdict = if ci.lo >= C4A_FLOOR {
        Verdict::Supported
    } else if ci.hi < C4A_FLOOR {
        Verdict::Contradicted
    } else {
        Verdict::NotSupported
    };
    Ok(ClaimResult {
        claim: "C4a".into(),
        statement: format!("T-MAP 1 ER+MNR policies succeed on {map} (paper 85 %; CI lower bound ≥ {:.0} %)", 100.0 * C4A_FLOOR),
        evidence: format!("mean success, stochastic policy {}", fmt_rate_ci(&ci)),
        n_first: rates.len(),
        n_second: 0,
        p_value: None,
        p_opposite: None,
        rule_verdict: Some(verdict),
    })
}

/// Holm's correction over [`FAMILY`] and each claim's verdict. Family members missing from
/// `results` count as p = 1 (conservative); a claim outside the family keeps its CI-rule verdict.
pub fn decide(results: &[ClaimResult]) -> Result<Vec<Decided>> {
    let family_p: Vec<f64> =
        FAMILY.iter().map(|id| results.iter().find(|r| r.claim == *id).and_then(|r| r.p_value).unwrap_or(1.0)).collect();
    let holm = rlstats::holm(&family_p, ALPHA).map_err(|e| stats_err("Holm", e))?;
    results
        .iter()
        .map(|r| {
            let position = FAMILY.iter().position(|id| *id == r.claim);
            let (p_holm, verdict) = match (position, r.p_value, r.rule_verdict) {
                (Some(i), Some(_), _) => {
                    let contradicted = r.p_opposite.is_some_and(|q| q <= ALPHA);
                    let verdict = if holm[i].reject {
                        Verdict::Supported
                    } else if contradicted {
                        Verdict::Contradicted
                    } else {
                        Verdict::NotSupported
                    };
                    (Some(holm[i].adjusted_p), verdict)
                }
                (None, None, Some(v)) => (None, v),
                _ => {
                    return Err(Error::Config {
                        file: "claims".into(),
                        message: format!("{}: a family claim needs a p-value and any other claim a CI-rule verdict", r.claim),
                    })
                }
            };
            Ok(Decided { result: r.clone(), p_holm, verdict })
        })
        .collect()
}

/// The claims of the family not among `results` (a report says so beside its verdicts).
pub fn missing_from_family(results: &[ClaimResult]) -> Vec<&'static str> {
    FAMILY.iter().copied().filter(|id| !results.iter().any(|r| r.claim == *id)).collect()
}

/// The verdicts as a Markdown table, with a note on the family's completeness.
pub fn verdicts_markdown(results: &[ClaimResult]) -> Result<String> {
    let decided = decide(results)?;
    let p = |v: Option<f64>| v.map_or("/".into(), |p| format!("{p:.4}"));
    let mut md = String::from(
        "| claim | statement | evidence | n | one-sided p | Holm-adjusted p | opposite p | verdict |\n|---|---|---|---|---|---|---|---|\n",
    );
    for d in &decided {
        let r = &d.result;
        let n = if r.n_second > 0 { format!("{} + {}", r.n_first, r.n_second) } else { r.n_first.to_string() };
        md.push_str(&format!(
            "| {} | {} | {} | {n} | {} | {} | {} | **{}** |\n",
            r.claim,
            r.statement,
            r.evidence,
            p(r.p_value),
            p(d.p_holm),
            p(r.p_opposite),
            d.verdict.label()
        ));
    }
    let missing = missing_from_family(results);
    md.push_str(&format!(
        "\nHolm over the family of {} tests at α = {ALPHA} ({}). C3 and C4a are decided by their CI rules (docs/PROTOCOL.md).\n",
        FAMILY.len(),
        if missing.is_empty() {
            "complete".to_string()
        } else {
            format!("{} not run here and counted as p = 1, which only makes rejection harder", missing.join(", "))
        }
    ));
    Ok(md)
}

#[derive(Serialize, Deserialize)]
struct ClaimRow {
    claim: String,
    statement: String,
    evidence: String,
    n_first: usize,
    n_second: usize,
    p_value: Option<f64>,
    p_opposite: Option<f64>,
    rule_verdict: Option<String>,
}

/// `claims.csv`: one row per claim (what [`read_claims_csv`] reads back).
pub fn claims_csv(results: &[ClaimResult]) -> Result<String> {
    let mut w = csv::Writer::from_writer(Vec::new());
    for r in results {
        let row = ClaimRow {
            claim: r.claim.clone(),
            statement: r.statement.clone(),
            evidence: r.evidence.clone(),
            n_first: r.n_first,
            n_second: r.n_second,
            p_value: r.p_value,
            p_opposite: r.p_opposite,
            rule_verdict: r.rule_verdict.map(|v| format!("{v:?}")),
        };
        w.serialize(row).map_err(|e| Error::Config { file: "claims.csv".into(), message: e.to_string() })?;
    }
    let bytes = w.into_inner().map_err(|e| Error::Config { file: "claims.csv".into(), message: e.to_string() })?;
    String::from_utf8(bytes).map_err(|e| Error::Config { file: "claims.csv".into(), message: e.to_string() })
}

/// Reads a `claims.csv` written by [`claims_csv`]; a bad row names the file, the row and the field.
pub fn read_claims_csv(path: &Path) -> Result<Vec<ClaimResult>> {
    let file = path.display().to_string();
    let bad = |message: String| Error::Config { file: file.clone(), message };
    let mut reader = csv::Reader::from_path(path).map_err(|e| bad(e.to_string()))?;
    let mut out = Vec::new();
    for (i, row) in reader.deserialize::<ClaimRow>().enumerate() {
        let row = row.map_err(|e| bad(format!("row {}: {e}", i + 1)))?;
        for (name, p) in [("p_value", row.p_value), ("p_opposite", row.p_opposite)] {
            if let Some(p) = p {
                if !(0.0..=1.0).contains(&p) {
                    return Err(bad(format!("row {}: field `{name}` is {p}, not in [0, 1]", i + 1)));
                }
            }
        }
        let rule_verdict = match row.rule_verdict.as_deref() {
            None | Some("") => None,
            Some("Supported") => Some(Verdict::Supported),
            Some("NotSupported") => Some(Verdict::NotSupported),
            Some("Contradicted") => Some(Verdict::Contradicted),
            Some(other) => return Err(bad(format!("row {}: field `rule_verdict`: unknown verdict `{other}`", i + 1))),
        };
        out.push(ClaimResult {
            claim: row.claim,
            statement: row.statement,
            evidence: row.evidence,
            n_first: row.n_first,
            n_second: row.n_second,
            p_value: row.p_value,
            p_opposite: row.p_opposite,
            rule_verdict,
        });
    }
    Ok(out)
}

/// Merges claim lists, a later list's claim replacing an earlier one with the same id.
pub fn merge(lists: &[Vec<ClaimResult>]) -> Vec<ClaimResult> {
    let mut out: Vec<ClaimResult> = Vec::new();
    for r in lists.iter().flatten() {
        match out.iter_mut().find(|o| o.claim == r.claim) {
            Some(slot) => *slot = r.clone(),
            None => out.push(r.clone()),
        }
    }
    let order = |id: &str| ["C1a", "C1b", "C2a", "C2b", "C3", "C4a", "C4b", "C5", "C6a", "C6b", "C7"].iter().position(|c| *c == id);
    out.sort_by_key(|r| order(&r.claim).unwrap_or(usize::MAX));
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use shaping::RewardKind;

    fn run(method: RewardKind, t: f64, solved: bool) -> RunOutcome {
        RunOutcome {
            map: "t_map_1".into(),
            method,
            seed: 0,
            max_success_rate: if solved { 1.0 } else { 0.4 },
            time_to_solve: t,
            time_unit: TimeUnit::Iterations,
            solved,
            eval_stochastic: None,
            eval_mean: None,
        }
    }

    fn family_result(claim: &str, p: f64, q: f64) -> ClaimResult {
        ClaimResult {
            claim: claim.into(),
            statement: String::new(),
            evidence: String::new(),
            n_first: 5,
            n_second: 5,
            p_value: Some(p),
            p_opposite: Some(q),
            rule_verdict: None,
        }
    }

    #[test]
    fn c1_on_the_v1_sample_has_the_exact_p_and_fails_holm_over_nine() {
        let mnr: Vec<RunOutcome> = [340.0, 500.0, 230.0, 260.0, 330.0].map(|t| run(RewardKind::ErMnr, t, true)).to_vec();
        let er: Vec<RunOutcome> = [600.0, 380.0, 300.0, 910.0, 730.0].map(|t| run(RewardKind::Er, t, true)).to_vec();
        let (a, b): (Vec<&RunOutcome>, Vec<&RunOutcome>) = (mnr.iter().collect(), er.iter().collect());
        let c = fewer_iterations_claim("C1a", "s".into(), ("ER+MNR", &a), ("ER", &b)).unwrap();
        assert!((c.p_value.unwrap() - 12.0 / 252.0).abs() < 1e-12);
        let decided = decide(std::slice::from_ref(&c)).unwrap();
        // 12/252 = 0.048 rejects alone at 0.05 but not as one of nine (adjusted 9 × 0.048 = 0.43).
        assert_eq!(decided[0].verdict, Verdict::NotSupported);
        assert!((decided[0].p_holm.unwrap() - 9.0 * 12.0 / 252.0).abs() < 1e-12);
        // Swapping the samples makes the opposite test reject: contradicted.
        let swapped = fewer_iterations_claim("C1a", "s".into(), ("ER", &b), ("ER+MNR", &a)).unwrap();
        assert_eq!(decide(&[swapped]).unwrap()[0].verdict, Verdict::Contradicted);
    }

    #[test]
    fn a_run_that_solves_at_the_budget_ranks_ahead_of_censored_runs_in_every_test() {
        // Three runs solve exactly at the budget, three never solve (censored there): the same time.
        let at_budget: Vec<RunOutcome> = (0..3).map(|_| run(RewardKind::ErMnr, 1500.0, true)).collect();
        let censored: Vec<RunOutcome> = (0..3).map(|_| run(RewardKind::ErCaml, 1500.0, false)).collect();
        let (a, b): (Vec<&RunOutcome>, Vec<&RunOutcome>) = (at_budget.iter().collect(), censored.iter().collect());
        // Ranked apart, 3 against 3 separate completely: U = 9, and with the ties inside each sample the
        // normal approximation gives p = 0.023 (tied with each other, as before, p would be 0.5 or more).
        let c1 = fewer_iterations_claim("C1a", "s".into(), ("ER+MNR", &a), ("ER+CAML", &b)).unwrap();
        let p = c1.p_value.unwrap();
        assert!((p - 0.0234).abs() < 1e-3, "{c1:?}");
        // C2 and its opposite test rank them the same way, so they give the same p.
        let c2 = non_inferior_claim("C2a", "m", &a, &b).unwrap();
        assert_eq!(c2.p_value.unwrap(), p, "{c2:?}");
        let c2_swapped = non_inferior_claim("C2a", "m", &b, &a).unwrap();
        assert_eq!(c2_swapped.p_opposite.unwrap(), p, "{c2_swapped:?}");
    }

    #[test]
    fn holm_over_the_family_supports_only_what_survives_the_step_down() {
        let results: Vec<ClaimResult> =
            FAMILY.iter().zip([0.001, 0.004, 0.2, 0.99, 0.5, 0.6, 0.7, 0.8, 0.3]).map(|(id, p)| family_result(id, p, 1.0 - p)).collect();
        let d = decide(&results).unwrap();
        // 0.001 ≤ 0.05/9 and 0.004 ≤ 0.05/8: both rejected; 0.2 > 0.05/7 stops the step-down.
        let supported: Vec<&str> = d.iter().filter(|x| x.verdict == Verdict::Supported).map(|x| x.result.claim.as_str()).collect();
        assert_eq!(supported, ["C1a", "C1b"]);
        assert_eq!(d[2].verdict, Verdict::NotSupported);
        assert_eq!(d[3].verdict, Verdict::Contradicted, "C2b's opposite p is 0.01, uncorrected");
    }

    #[test]
    fn a_missing_family_member_counts_as_p_one() {
        // Alone, p = 0.006 would pass 0.05/1; among nine (eight missing at p = 1) it needs ≤ 0.05/9.
        let d = decide(&[family_result("C5", 0.006, 0.9)]).unwrap();
        assert_eq!(d[0].verdict, Verdict::NotSupported);
        let d = decide(&[family_result("C5", 0.005, 0.9)]).unwrap();
        assert_eq!(d[0].verdict, Verdict::Supported);
        assert_eq!(missing_from_family(&[family_result("C5", 0.005, 0.9)]).len(), 8);
    }

    #[test]
    fn c2_ranks_censored_runs_last_and_applies_the_margin_to_solved_times() {
        // The same times as ER+CAML (tightly spread): equal is within the 1.25× margin, so
        // non-inferior, though not faster (the unscaled one-sided p is 1/2 or more).
        let caml: Vec<RunOutcome> = (0..8).map(|i| run(RewardKind::ErCaml, 400.0 + 10.0 * i as f64, true)).collect();
        let same: Vec<RunOutcome> = caml.iter().map(|r| run(RewardKind::ErMnr, r.time_to_solve, true)).collect();
        let (a, b): (Vec<&RunOutcome>, Vec<&RunOutcome>) = (same.iter().collect(), caml.iter().collect());
        let c = non_inferior_claim("C2a", "t_map_1", &a, &b).unwrap();
        assert!(c.p_value.unwrap() < 0.001, "{c:?}");
        let unscaled = fewer_iterations_claim("C2a", "s".into(), ("ER+MNR", &a), ("ER+CAML", &b)).unwrap();
        assert!(unscaled.p_value.unwrap() >= 0.5, "{unscaled:?}");
        // 1.3× slower is outside the margin: not non-inferior, and the opposite test rejects.
        let slower: Vec<RunOutcome> = caml.iter().map(|r| run(RewardKind::ErMnr, r.time_to_solve * 1.3, true)).collect();
        let a: Vec<&RunOutcome> = slower.iter().collect();
        let c = non_inferior_claim("C2a", "t_map_1", &a, &b).unwrap();
        assert!(c.p_value.unwrap() > 0.5 && c.p_opposite.unwrap() < 0.001, "{c:?}");
        assert_eq!(decide(&[c]).unwrap()[0].verdict, Verdict::Contradicted);
        // Censored at 1500 on both sides: ties, not an ER+MNR win through the scaled 1875.
        let caml_c: Vec<RunOutcome> = (0..8).map(|_| run(RewardKind::ErCaml, 1500.0, false)).collect();
        let mnr_c: Vec<RunOutcome> = (0..8).map(|_| run(RewardKind::ErMnr, 1500.0, false)).collect();
        let (a, b): (Vec<&RunOutcome>, Vec<&RunOutcome>) = (mnr_c.iter().collect(), caml_c.iter().collect());
        assert_eq!(non_inferior_claim("C2a", "t_map_1", &a, &b).unwrap().p_value, Some(1.0));
    }

    #[test]
    fn ci_rule_claims_decide_on_the_bounds() {
        let zero = vec![0.0; 10];
        let c3 = negative_control_claim(&[("a".into(), zero.clone()), ("b".into(), zero)], 0).unwrap();
        assert_eq!(c3.rule_verdict, Some(Verdict::Supported));
        let c3 = negative_control_claim(&[("a".into(), vec![0.0; 10]), ("b".into(), vec![0.6; 10])], 0).unwrap();
        assert_eq!(c3.rule_verdict, Some(Verdict::Contradicted));
        assert_eq!(transfer_success_claim("gt", &[0.9, 0.8, 0.95, 0.85], 0).unwrap().rule_verdict, Some(Verdict::Supported));
        assert_eq!(transfer_success_claim("gt", &[0.1, 0.2, 0.0, 0.15], 0).unwrap().rule_verdict, Some(Verdict::Contradicted));
        assert_eq!(transfer_success_claim("gt", &[0.0, 1.0, 0.0, 1.0], 0).unwrap().rule_verdict, Some(Verdict::NotSupported));
        let d = decide(&[c3]).unwrap();
        assert_eq!((d[0].verdict, d[0].p_holm), (Verdict::Contradicted, None));
    }

    #[test]
    fn claims_round_trip_through_csv_and_bad_rows_name_the_field() {
        let rows = vec![
            family_result("C6a", 0.01, 0.99),
            transfer_success_claim("gt_map_1_v2", &[0.5, 0.7], 0).unwrap(),
            family_result("C1a", 0.2, 0.8),
        ];
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("claims.csv");
        std::fs::write(&path, claims_csv(&rows).unwrap()).unwrap();
        let back = read_claims_csv(&path).unwrap();
        assert_eq!(back, rows);
        let merged = merge(&[back, vec![family_result("C1a", 0.3, 0.7)]]);
        assert_eq!(merged.iter().map(|r| r.claim.as_str()).collect::<Vec<_>>(), ["C1a", "C4a", "C6a"]);
        assert_eq!(merged[0].p_value, Some(0.3), "the later list wins");
        let text = claims_csv(&rows).unwrap().replace("0.01", "1.5");
        std::fs::write(&path, text).unwrap();
        let e = read_claims_csv(&path).unwrap_err().to_string();
        assert!(e.contains("claims.csv") && e.contains("p_value"), "{e}");
        assert!(verdicts_markdown(&rows).unwrap().contains("not run here"));
    }
}
