//! v3's Table 3 transfer under learner S (docs/PROTOCOL.md, "v3's Table 3 transfer"): the final
//! T-MAP 1 v2 policies of the S arms evaluated on the GT-MAPs, the claims X1–X3, and every arm's
//! success with its CI. The evaluation itself is the example's (`shaping_ceiling --transfer`);
//! this module only reads its rows.

use rlstats::{Aggregate, Alternative, Interval};

use crate::error::{Error, Result};
use crate::report::claims::Verdict;
use crate::report::stats::RESAMPLES;

/// The arms whose T-MAP 1 v2 policies are evaluated.
pub const TRANSFER_ARMS: [&str; 6] = ["S: ER", "S: oracle", "S: frozen MN", "S: fine-tuned MN", "S: random MN", "S: cost-to-go"];
/// The maps they are evaluated on.
pub const GT_MAPS: [&str; 2] = ["gt_map_1_v2", "gt_map_2_v2"];
/// The resets of every evaluation: seeds `RESET_SEED + k`, k < `EPISODES` (v3's marks' resets).
pub const RESET_SEED: u64 = 10_000;
/// Episodes per evaluation.
pub const EPISODES: usize = 100;

/// One run's final policy on one GT-MAP.
#[derive(Clone, Debug, PartialEq)]
pub struct TransferRow {
    /// The arm's label.
    pub arm: String,
    /// The GT-MAP.
    pub map: String,
    /// The training seed.
    pub seed: u64,
    /// Deterministic success over the resets.
    pub success: f64,
    /// The sha256 of the policy evaluated (its ledger row's).
    pub policy_sha256: String,
}

/// One claim's outcome.
#[derive(Clone, Debug, PartialEq)]
pub struct TransferOutcome {
    /// `X1` … `X3b`.
    pub id: &'static str,
    /// What it states.
    pub statement: &'static str,
    /// Runs on each side.
    pub n: (usize, usize),
    /// Means on each side (X1: the mean and its CI bounds are in `ci`).
    pub means: (f64, f64),
    /// X1's CI of the mean.
    pub ci: Option<Interval>,
    /// One-sided p (NaN for X1).
    pub p: f64,
    /// Holm-adjusted p over X2, X3a, X3b (NaN for X1).
    pub p_holm: f64,
    /// The verdict.
    pub verdict: Verdict,
}

fn success(rows: &[TransferRow], arm: &str, map: &str) -> Vec<f64> {
    rows.iter().filter(|r| r.arm == arm && r.map == map).map(|r| r.success).collect()
}

fn mean(x: &[f64]) -> f64 {
    if x.is_empty() {
        f64::NAN
    } else {
        x.iter().sum::<f64>() / x.len() as f64
    }
}

fn stats_err(what: &str, e: rlstats::Error) -> Error {
    Error::Config { file: format!("transfer: {what}"), message: e.to_string() }
}

/// The 95 % percentile bootstrap CI of the mean (10 000 resamples, seed 0).
fn mean_ci(x: &[f64]) -> Result<Interval> {
    rlstats::stratified_bootstrap_ci(&[x.to_vec()], Aggregate::Mean.statistic(), RESAMPLES, 0.95, 0).map_err(|e| stats_err("bootstrap", e))
}

/// X1–X3 as registered. A claim whose sample is empty counts with p = 1 (not supported).
pub fn transfer_claims(rows: &[TransferRow]) -> Result<Vec<TransferOutcome>> {
    let (g1, g2) = (GT_MAPS[0], GT_MAPS[1]);
    let tuned1 = success(rows, "S: fine-tuned MN", g1);
    let x1 = if tuned1.is_empty() {
        TransferOutcome {
            id: "X1",
            statement: "S: fine-tuned MN's T-MAP 1 v2 policies succeed on GT-MAP 1 v2 (CI lower bound ≥ 0.5)",
            n: (0, 0),
            means: (f64::NAN, f64::NAN),
            ci: None,
            p: f64::NAN,
            p_holm: f64::NAN,
            verdict: Verdict::NotSupported,
        }
    } else {
        let ci = mean_ci(&tuned1)?;
        let verdict = if ci.lo >= 0.5 {
            Verdict::Supported
        } else if ci.hi < 0.5 {
            Verdict::Contradicted
        } else {
            Verdict::NotSupported
        };
        TransferOutcome {
            id: "X1",
            statement: "S: fine-tuned MN's T-MAP 1 v2 policies succeed on GT-MAP 1 v2 (CI lower bound ≥ 0.5)",
            n: (tuned1.len(), 0),
            means: (ci.point, f64::NAN),
            ci: Some(ci),
            p: f64::NAN,
            p_holm: f64::NAN,
            verdict,
        }
    };
    let tests: [(&'static str, &'static str, Vec<f64>, Vec<f64>); 3] = [
        ("X2", "they succeed less on GT-MAP 2 v2 than on GT-MAP 1 v2", tuned1.clone(), success(rows, "S: fine-tuned MN", g2)),
        ("X3a", "S: fine-tuned MN > S: ER on GT-MAP 1 v2", tuned1, success(rows, "S: ER", g1)),
        ("X3b", "S: fine-tuned MN > S: ER on GT-MAP 2 v2", success(rows, "S: fine-tuned MN", g2), success(rows, "S: ER", g2)),
    ];
    let mut p = Vec::new();
    let mut p_opposite = Vec::new();
    for (id, _, better, worse) in &tests {
        if better.is_empty() || worse.is_empty() {
            p.push(1.0);
            p_opposite.push(1.0);
        } else {
            let mw = |alt| rlstats::mann_whitney(better, worse, alt).map(|t| t.p_value).map_err(|e| stats_err(id, e));
            p.push(mw(Alternative::Greater)?);
            p_opposite.push(mw(Alternative::Less)?);
        }
    }
    let holm = rlstats::holm(&p, crate::report::ceiling::ALPHA).map_err(|e| stats_err("Holm", e))?;
    let mut out = vec![x1];
    for (k, (id, statement, better, worse)) in tests.into_iter().enumerate() {
        let verdict = if holm[k].reject {
            Verdict::Supported
        } else if p_opposite[k] <= crate::report::ceiling::ALPHA {
            Verdict::Contradicted
        } else {
            Verdict::NotSupported
        };
        out.push(TransferOutcome {
            id,
            statement,
            n: (better.len(), worse.len()),
            means: (mean(&better), mean(&worse)),
            ci: None,
            p: p[k],
            p_holm: holm[k].adjusted_p,
            verdict,
        });
    }
    Ok(out)
}

/// The per-run table (CSV): arm, map, seed, success, policy sha256.
pub fn transfer_csv(rows: &[TransferRow]) -> String {
    crate::output::csv_text(
        &["arm", "map", "seed", "success", "policy_sha256"],
        rows.iter().map(|r| vec![r.arm.clone(), r.map.clone(), r.seed.to_string(), r.success.to_string(), r.policy_sha256.clone()]),
    )
}

fn pct(x: f64) -> String {
    if x.is_nan() {
        "–".into()
    } else {
        format!("{:.1} %", 100.0 * x)
    }
}

/// Every arm's success on each GT-MAP (the mean with its CI, and the IQM), then the claims (Markdown).
pub fn transfer_markdown(rows: &[TransferRow], outcomes: &[TransferOutcome]) -> Result<String> {
    let mut md = format!(
        "**Table 3 under learner S**: the final T-MAP 1 v2 policies on the GT-MAPs (gazebo, policy mean, {EPISODES} resets from seed {RESET_SEED}, no updates); mean over runs with a 95 % bootstrap CI, IQM after the slash.\n\n| arm | runs | GT-MAP 1 v2 | GT-MAP 2 v2 |\n|---|---|---|---|\n"
    );
    for arm in TRANSFER_ARMS {
        let mut cells = Vec::new();
        let mut n = 0;
        for map in GT_MAPS {
            let x = success(rows, arm, map);
            n = n.max(x.len());
            cells.push(if x.is_empty() {
                "–".to_string()
            } else {
                let ci = mean_ci(&x)?;
                let iqm = rlstats::iqm(&x).map_err(|e| stats_err("IQM", e))?;
                format!("{} [{:.1}, {:.1}] / {:.0} %", pct(ci.point), 100.0 * ci.lo, 100.0 * ci.hi, 100.0 * iqm)
            });
        }
        md.push_str(&format!("| {arm} | {n} | {} | {} |\n", cells[0], cells[1]));
    }
    md.push_str("\n| claim | statement | n | means | p | Holm p (X2, X3a, X3b) | verdict |\n|---|---|---|---|---|---|---|\n");
    for o in outcomes {
        let means = match &o.ci {
            Some(ci) => format!("{} [{:.1}, {:.1}]", pct(ci.point), 100.0 * ci.lo, 100.0 * ci.hi),
            None => format!("{} / {}", pct(o.means.0), pct(o.means.1)),
        };
        let p = |x: f64| match x {
            x if x.is_nan() => "–".to_string(),
            x if x < 0.001 => format!("{x:.1e}"),
            x => format!("{x:.3}"),
        };
        md.push_str(&format!(
            "| {} | {} | {} + {} | {means} | {} | {} | **{}** |\n",
            o.id,
            o.statement,
            o.n.0,
            o.n.1,
            p(o.p),
            p(o.p_holm),
            o.verdict.label()
        ));
    }
    Ok(md)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(arm: &str, map: &str, seed: u64, success: f64) -> TransferRow {
        TransferRow { arm: arm.into(), map: map.into(), seed, success, policy_sha256: "0".repeat(64) }
    }

    #[test]
    fn the_claims_follow_the_registered_rules() {
        let mut rows = Vec::new();
        for seed in 0..8 {
            let s = seed as f64 * 0.01;
            rows.push(row("S: fine-tuned MN", GT_MAPS[0], seed, 0.8 + s));
            rows.push(row("S: fine-tuned MN", GT_MAPS[1], seed, 0.2 + s));
            rows.push(row("S: ER", GT_MAPS[0], seed, 0.85 + s));
            rows.push(row("S: ER", GT_MAPS[1], seed, 0.1 + s));
        }
        let out = transfer_claims(&rows).unwrap();
        let get = |id: &str| out.iter().find(|o| o.id == id).unwrap();
        // X1: every run at 80–87 %: the CI's lower bound is above 0.5.
        assert_eq!(get("X1").verdict, Verdict::Supported);
        // X2: complete separation of 8 and 8, p = 1/12870, Holm over 3.
        let x2 = get("X2");
        assert!((x2.p - 1.0 / 12870.0).abs() < 1e-12 && x2.verdict == Verdict::Supported, "{x2:?}");
        // X3a: ER is ahead on GT-MAP 1 by the same separation: contradicted.
        assert_eq!(get("X3a").verdict, Verdict::Contradicted);
        assert_eq!(get("X3b").verdict, Verdict::Supported);
        let md = transfer_markdown(&rows, &out).unwrap();
        assert!(md.contains("| S: oracle | 0 | – | – |") && md.contains("| X3a |"), "{md}");
        assert!(transfer_csv(&rows).lines().count() == 33);
        // Without runs, a claim is not supported and takes p = 1 in Holm.
        let none = transfer_claims(&[]).unwrap();
        assert!(none.iter().all(|o| o.verdict == Verdict::NotSupported));
    }
}
