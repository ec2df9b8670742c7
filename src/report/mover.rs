//! Issue 40's registered comparison, "Mover v1" (docs/studies/mover.md): arms that differ only in
//! what the policy observes (the paper's single scan, past scans, the scan difference, the
//! privileged mover slot), their runs' S, and their final evaluation's end states (collisions with
//! the mover and with the walls, time-outs, SPL) beside the A* + DWA expert on the same resets.
//!
//! The claims are the registration's: M1–M3, each motion observation beats the paper's on the
//! dynamic map (one-sided Mann–Whitney on S, Holm over the three); N1–N3, none loses more than
//! [`MARGIN`] of mean S on T-MAP 1 v2 (a bootstrap CI of the difference, Bonferroni over the three).

use std::path::{Path, PathBuf};

use rlstats::{Alternative, Interval};
use serde::{Deserialize, Serialize};

use crate::config::{map_label, ExperimentConfig, RunSpec};
use crate::error::{Error, Result};
use crate::report::ceiling::{stats_err, MarkedRun, Settings};
use crate::report::stats::RESAMPLES;

/// The non-inferiority margin of N1–N3, in mean S (5 points).
pub const MARGIN: f64 = 0.05;
/// The family-wise error rate of M1–M3 and of N1–N3.
pub const ALPHA: f64 = 0.05;
/// The success the issue asks of a motion observation on the dynamic map at 200k env steps.
pub const TARGET_SUCCESS: f64 = 0.85;

/// The map of each map key in an arm's config name.
pub const MAP_KEYS: [(&str, &str); 3] = [("dyn", "dynamic_map_v2"), ("t1", "t_map_1_v2"), ("t2", "t_map_2_v2")];

/// The name of an observation as arm names spell it: `paper`, or its options joined by `+`
/// (`past_scans_3`, `scan_difference`, `movers_1`).
pub fn observation_slug(o: &navsim::ObservationConfig) -> String {
    // navsim's own name of the layout (`past_scans 3 + movers 1`), without spaces
    o.describe().replace(" + ", "+").replace(' ', "_")
}

/// One arm: an ER experiment config on one map with one observation, named
/// `{prefix}{map key}_{observation}` (registered) or `{prefix}explore_{map key}_{observation}_{variant}`
/// (exploratory: what else changes is the variant, and no claim reads it).
#[derive(Clone, Debug)]
pub struct MoverArm {
    /// The config's name without the prefix (`dyn_paper`, `explore_dyn_movers_1_gamma_0_99`).
    pub label: String,
    /// The map's label.
    pub map: String,
    /// The observation's slug.
    pub observation: String,
    /// The exploratory variant, if any.
    pub variant: Option<String>,
    /// The config.
    pub config: ExperimentConfig,
    /// Where it was read from.
    pub path: PathBuf,
}

impl MoverArm {
    /// Reads an arm and checks that its name says what it does: ER only, one map (the name's map
    /// key), and the name's observation.
    pub fn from_config(path: &Path, prefix: &str, config: ExperimentConfig) -> Result<MoverArm> {
        let bad = |message: String| Error::Config { file: path.display().to_string(), message };
        let rest = config.name.strip_prefix(prefix).ok_or_else(|| bad(format!("field `name` does not start with `{prefix}`")))?;
        let (explore, rest) = match rest.strip_prefix("explore_") {
            Some(r) => (true, r),
            None => (false, rest),
        };
        let (key, map) = MAP_KEYS
            .iter()
            .find(|(k, _)| rest.starts_with(&format!("{k}_")))
            .ok_or_else(|| bad(format!("field `name`: `{rest}` does not start with a map key (dyn_, t1_, t2_)")))?;
        if config.maps.len() != 1 || map_label(&config.maps[0]) != *map {
            return Err(bad(format!("field `maps` must be [\"{map}\"], as the name's `{key}` says, got {:?}", config.maps)));
        }
        if config.methods != [shaping::RewardKind::Er] {
            return Err(bad(format!(
                "field `methods` must be [Er]: the arms differ only in what the policy sees, got {:?}",
                config.methods
            )));
        }
        let slug = observation_slug(&config.train.observation);
        let after = &rest[key.len() + 1..];
        let variant = match after.strip_prefix(slug.as_str()) {
            Some("") if !explore => None,
            Some(v) if explore && v.len() > 1 && v.starts_with('_') => Some(v[1..].to_string()),
            _ => {
                return Err(bad(format!(
                    "field `name`: `{after}` does not match the observation `{slug}` of `train.observation`{}",
                    if explore { " followed by `_VARIANT`" } else { "" }
                )))
            }
        };
        Ok(MoverArm {
            label: rest_label(explore, rest),
            map: map.to_string(),
            observation: slug,
            variant,
            config,
            path: path.to_path_buf(),
        })
    }

    /// Whether a claim may read it.
    pub fn registered(&self) -> bool {
        self.variant.is_none()
    }

    /// The tables' order within a map: registered arms first, the paper's observation, then past
    /// scans, the scan difference and the mover slot.
    fn rank(&self) -> (bool, usize, &str) {
        let kind = ["paper", "past_scans", "scan_difference", "movers"].iter().position(|k| self.observation.starts_with(k)).unwrap_or(4);
        (!self.registered(), kind, &self.label)
    }
}

fn rest_label(explore: bool, rest: &str) -> String {
    if explore {
        format!("explore_{rest}")
    } else {
        rest.to_string()
    }
}

/// The arms in `dir` whose file names start with `prefix`, sorted by name. The gen-v1 benchmark
/// definitions of the same study (`{prefix}gen_*`) are run by `mapless benchmark` and skipped.
pub fn load_arms(dir: &Path, prefix: &str) -> Result<Vec<MoverArm>> {
    let benchmark = format!("{prefix}gen_");
    let paths = crate::report::weight::config_paths(dir, prefix)?;
    let arms = paths.into_iter().filter(|p| !p.file_stem().and_then(|s| s.to_str()).is_some_and(|s| s.starts_with(&benchmark)));
    arms.map(|p| MoverArm::from_config(&p, prefix, ExperimentConfig::load(&p)?)).collect()
}

/// How one run's final evaluation ended (its `eval.ron`: the policy mean on the fixed resets),
/// a row of the end-state ledger `ends.csv`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RunEnd {
    /// The arm's label.
    pub arm: String,
    /// The map's label.
    pub map: String,
    /// The training seed.
    pub seed: u64,
    /// Fraction of the episodes that arrived.
    pub success: f64,
    /// … that collided with a mover.
    pub mover_collision: f64,
    /// … that collided with the static geometry.
    pub wall_collision: f64,
    /// … that timed out.
    pub timeout: f64,
    /// Mean SPL over the episodes.
    pub spl: f64,
    /// The sha256 of the final policy weights (as in `runs.csv`).
    pub policy_sha256: String,
}

impl RunEnd {
    fn check(&self, origin: &str, row: usize) -> Result<()> {
        let bad = |message: String| Err(Error::Config { file: origin.to_string(), message: format!("row {row}: {message}") });
        for (name, x) in [
            ("success", self.success),
            ("mover_collision", self.mover_collision),
            ("wall_collision", self.wall_collision),
            ("timeout", self.timeout),
            ("spl", self.spl),
        ] {
            if !(0.0..=1.0).contains(&x) {
                return bad(format!("field `{name}` is {x}, not in [0, 1]"));
            }
        }
        if self.policy_sha256.len() != 64 || !self.policy_sha256.bytes().all(|b| b.is_ascii_hexdigit()) {
            return bad(format!("field `policy_sha256` is `{}`, not a sha256", self.policy_sha256));
        }
        Ok(())
    }
}

/// The end state of a finished run, from its `eval.ron` (which must have SPL: evaluations made
/// before SPL existed are refused, naming the file).
pub fn read_run_end(arm: &str, spec: &RunSpec) -> Result<RunEnd> {
    let path = spec.dir.join("eval.ron");
    let text = std::fs::read_to_string(&path).map_err(|e| Error::Config { file: path.display().to_string(), message: e.to_string() })?;
    let eval: crate::train::Evaluation = crate::config::parse_ron(&text, &path.display().to_string())?;
    let spl = eval.spl.ok_or_else(|| Error::Config {
        file: path.display().to_string(),
        message: "no field `spl`: the evaluation predates SPL; evaluate the run again".into(),
    })?;
    let end = RunEnd {
        arm: arm.to_string(),
        map: map_label(&spec.map),
        seed: spec.seed,
        success: eval.success_rate,
        mover_collision: eval.mover_collision_rate,
        wall_collision: (eval.collision_rate - eval.mover_collision_rate).max(0.0),
        timeout: eval.timeout_rate,
        spl,
        policy_sha256: crate::provenance::sha256_file(&spec.dir.join("policy").join("weights.safetensors"))?,
    };
    end.check(&path.display().to_string(), 1)?;
    Ok(end)
}

/// The end states of `arm`'s finished runs on disk.
pub fn local_ends(arm: &MoverArm) -> Result<Vec<RunEnd>> {
    let mut out = Vec::new();
    for spec in arm.config.runs() {
        if crate::run::finished_run(&spec.dir)?.is_some() {
            out.push(read_run_end(&arm.label, &spec)?);
        }
    }
    Ok(out)
}

/// `ends.csv`: one row per run.
pub fn ends_csv(ends: &[RunEnd]) -> Result<String> {
    let mut w = csv::Writer::from_writer(Vec::new());
    let err = |e: csv::Error| Error::Config { file: "ends.csv".into(), message: e.to_string() };
    for e in ends {
        w.serialize(e).map_err(err)?;
    }
    let bytes = w.into_inner().map_err(|e| Error::Config { file: "ends.csv".into(), message: e.to_string() })?;
    Ok(String::from_utf8(bytes).expect("CSV of UTF-8 fields"))
}

/// Reads an end-state ledger that [`ends_csv`] wrote; every field is checked, and an error names
/// the file, the row and the field.
pub fn read_ends(path: &Path, labels: &[&str]) -> Result<Vec<RunEnd>> {
    let origin = path.display().to_string();
    let mut reader = csv::Reader::from_path(path).map_err(|e| Error::Config { file: origin.clone(), message: e.to_string() })?;
    let mut out = Vec::new();
    for (i, row) in reader.deserialize::<RunEnd>().enumerate() {
        let row = row.map_err(|e| Error::Config { file: origin.clone(), message: format!("row {}: {e}", i + 1) })?;
        row.check(&origin, i + 1)?;
        if !labels.contains(&row.arm.as_str()) {
            return Err(Error::Config {
                file: origin,
                message: format!("row {}: field `arm` is `{}`, not an arm of these configs", i + 1, row.arm),
            });
        }
        out.push(row);
    }
    Ok(out)
}

/// `local` and `ledger`'s rows, each (arm, map, seed) once; a run in both must agree exactly.
pub fn merge_ends(local: Vec<RunEnd>, ledger: &[RunEnd], origin: &Path) -> Result<Vec<RunEnd>> {
    let mut out = local;
    for row in ledger {
        match out.iter().find(|r| r.arm == row.arm && r.map == row.map && r.seed == row.seed) {
            Some(r) if r != row => {
                return Err(Error::Config {
                    file: origin.display().to_string(),
                    message: format!(
                        "{} on {} seed {}: the run on disk does not reproduce the ledger's row ({r:?} against {row:?})",
                        row.arm, row.map, row.seed
                    ),
                })
            }
            Some(_) => {}
            None => out.push(row.clone()),
        }
    }
    Ok(out)
}

/// A registered claim.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MoverClaim {
    /// Its id.
    pub id: &'static str,
    /// The map key of its arms.
    pub map: &'static str,
    /// The motion observation.
    pub observation: &'static str,
    /// Superiority (M) or non-inferiority (N).
    pub kind: ClaimKind,
}

/// What a claim asserts about the motion arm against the paper's observation.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ClaimKind {
    /// Higher S (one-sided Mann–Whitney, Holm over the family).
    Beats,
    /// Mean S no more than [`MARGIN`] lower (the CI of the difference, Bonferroni over the family).
    LosesNothing,
}

/// The registration's six claims.
pub const CLAIMS: [MoverClaim; 6] = [
    MoverClaim { id: "M1", map: "dyn", observation: "past_scans_3", kind: ClaimKind::Beats },
    MoverClaim { id: "M2", map: "dyn", observation: "scan_difference", kind: ClaimKind::Beats },
    MoverClaim { id: "M3", map: "dyn", observation: "movers_1", kind: ClaimKind::Beats },
    MoverClaim { id: "N1", map: "t1", observation: "past_scans_3", kind: ClaimKind::LosesNothing },
    MoverClaim { id: "N2", map: "t1", observation: "scan_difference", kind: ClaimKind::LosesNothing },
    MoverClaim { id: "N3", map: "t1", observation: "movers_1", kind: ClaimKind::LosesNothing },
];

/// A claim's outcome.
#[derive(Clone, Debug, PartialEq)]
pub struct MoverDecision {
    /// The claim.
    pub claim: MoverClaim,
    /// Runs of the motion arm and of the paper's.
    pub n: (usize, usize),
    /// Mean S − the paper arm's mean S, with its CI (95 % for M, 1 − 0.05/3 for N).
    pub difference: Option<Interval>,
    /// M: the one-sided p and its Holm-adjusted value.
    pub p: Option<(f64, f64)>,
    /// `supported`, `contradicted`, `not supported` (M) or `not shown` (N).
    pub verdict: &'static str,
}

fn s_of(runs: &[MarkedRun], label: &str, settings: &Settings) -> Result<Vec<f64>> {
    runs.iter().filter(|r| r.arm == label).map(|r| r.statistic(&settings.statistic_marks)).collect()
}

/// mean(a) − mean(b) with its percentile bootstrap CI (runs resampled within each arm).
pub fn difference_ci(a: &[f64], b: &[f64], confidence: f64, seed: u64) -> Result<Interval> {
    let rows = |x: &[f64]| x.iter().map(|&v| vec![v]).collect::<Vec<_>>();
    rlstats::crossed_bootstrap_ci(&rows(a), Some(&rows(b)), RESAMPLES, confidence, seed).map_err(|e| stats_err("difference of mean S", e))
}

/// Decides the six claims on `runs` (`MarkedRun::arm` is the arm's label, `dyn_paper` …). A claim
/// whose arms have fewer than two runs each is `not supported` (M, p = 1) or `not shown` (N).
pub fn decide_claims(runs: &[MarkedRun], settings: &Settings) -> Result<Vec<MoverDecision>> {
    let mut out = Vec::new();
    for claim in CLAIMS {
        let a = s_of(runs, &format!("{}_{}", claim.map, claim.observation), settings)?;
        let b = s_of(runs, &format!("{}_paper", claim.map), settings)?;
        let ready = a.len() >= 2 && b.len() >= 2;
        let (difference, p, verdict) = match (claim.kind, ready) {
            (_, false) => (None, None, if claim.kind == ClaimKind::Beats { "not supported" } else { "not shown" }),
            (ClaimKind::Beats, true) => {
                let p = rlstats::mann_whitney(&a, &b, Alternative::Greater).map_err(|e| stats_err(claim.id, e))?.p_value;
                let q = rlstats::mann_whitney(&a, &b, Alternative::Less).map_err(|e| stats_err(claim.id, e))?.p_value;
                // the verdict waits for Holm over the family, below; `q` decides `contradicted`
                let d = difference_ci(&a, &b, 0.95, settings.bootstrap_seed)?;
                (Some(d), Some((p, q)), "")
            }
            (ClaimKind::LosesNothing, true) => {
                let d = difference_ci(&a, &b, 1.0 - ALPHA / 3.0, settings.bootstrap_seed)?;
                let verdict = if d.lo > -MARGIN {
                    "supported"
                } else if d.hi < -MARGIN {
                    "contradicted"
                } else {
                    "not shown"
                };
                (Some(d), None, verdict)
            }
        };
        out.push(MoverDecision { claim, n: (a.len(), b.len()), difference, p, verdict });
    }
    // Holm over M1–M3 (a claim without runs counts p = 1).
    let family: Vec<usize> = (0..out.len()).filter(|&i| out[i].claim.kind == ClaimKind::Beats).collect();
    let ps: Vec<f64> = family.iter().map(|&i| out[i].p.map_or(1.0, |p| p.0)).collect();
    let holm = rlstats::holm(&ps, ALPHA).map_err(|e| stats_err("Holm over M1-M3", e))?;
    for (&i, h) in family.iter().zip(&holm) {
        if let Some((p, q)) = out[i].p {
            out[i].verdict = if h.reject {
                "supported"
            } else if q < ALPHA {
                "contradicted"
            } else {
                "not supported"
            };
            out[i].p = Some((p, h.adjusted_p));
        }
    }
    Ok(out)
}

fn pct(i: &Interval) -> String {
    format!("{:.1} [{:.1}, {:.1}]", 100.0 * i.point, 100.0 * i.lo, 100.0 * i.hi)
}

fn mean_ci(x: &[f64], seed: u64) -> Result<Option<Interval>> {
    if x.is_empty() {
        return Ok(None);
    }
    crate::report::stats::rate_ci(x, seed).map(Some)
}

fn cell(x: &[f64], seed: u64) -> Result<String> {
    Ok(mean_ci(x, seed)?.map_or("–".to_string(), |i| pct(&i)))
}

/// The claims' table.
pub fn claims_markdown(decisions: &[MoverDecision]) -> String {
    let mut md = String::from(
        "\n**Claims** (S in points; M: one-sided Mann–Whitney, Holm over M1–M3 at 0.05, the difference's 95 % CI; \
         N: mean S no more than 5 points below the paper's, the difference's 98.3 % CI (Bonferroni over N1–N3))\n\n\
         | claim | map | observation vs the paper's | runs | mean S difference [CI] | p (Holm) | verdict |\n|---|---|---|---|---|---|---|\n",
    );
    for d in decisions {
        let map = MAP_KEYS.iter().find(|(k, _)| *k == d.claim.map).map_or(d.claim.map, |(_, m)| m);
        let what = match d.claim.kind {
            ClaimKind::Beats => format!("{} > paper", d.claim.observation),
            ClaimKind::LosesNothing => format!("{} ≥ paper − 5", d.claim.observation),
        };
        md.push_str(&format!(
            "| {} | {map} | {what} | {} / {} | {} | {} | **{}** |\n",
            d.claim.id,
            d.n.0,
            d.n.1,
            d.difference.as_ref().map_or("–".into(), pct),
            d.p.map_or("–".into(), |(p, adj)| format!("{p:.2e} ({adj:.2e})")),
            d.verdict
        ));
    }
    md
}

/// Per map, per arm: runs, S, success at the budget (200k; and at the arm's last mark past it), and the final
/// evaluation's end states, means over runs with 95 % bootstrap CIs; the expert's row (`expert`,
/// the same resets) under each map's arms.
pub fn arms_markdown(
    arms: &[MoverArm],
    runs: &[MarkedRun],
    ends: &[RunEnd],
    experts: &[(String, crate::train::Evaluation)],
    settings: &Settings,
) -> Result<String> {
    let seed = settings.bootstrap_seed;
    let mut md = String::new();
    let mut maps: Vec<&str> = Vec::new();
    for a in arms {
        if !maps.contains(&a.map.as_str()) {
            maps.push(&a.map);
        }
    }
    for map in maps {
        md.push_str(&format!(
            "\n**{map}** (percent; S over the marks {:?}; end states of the final evaluation, the policy mean on the fixed resets)\n\n\
             | arm | runs | S | success at {}k | at the last mark | with the mover | with walls | time-outs | SPL ×100 |\n|---|---|---|---|---|---|---|---|---|\n",
            settings.statistic_marks,
            settings.budget / 1000
        ));
        let mut these_arms: Vec<&MoverArm> = arms.iter().filter(|a| a.map == map).collect();
        these_arms.sort_by(|a, b| a.rank().cmp(&b.rank()));
        for arm in these_arms {
            let these: Vec<&MarkedRun> = runs.iter().filter(|r| r.arm == arm.label).collect();
            let s: Vec<f64> = these.iter().map(|r| r.statistic(&settings.statistic_marks)).collect::<Result<_>>()?;
            let at = |mark: u64| these.iter().filter_map(|r| r.success.get(&mark).copied()).collect::<Vec<f64>>();
            let last_mark = arm.config.train.policy_marks.iter().copied().max().unwrap_or(settings.budget);
            let last =
                if last_mark > settings.budget { format!("{} at {}k", cell(&at(last_mark), seed)?, last_mark / 1000) } else { "=".into() };
            let e: Vec<&RunEnd> = ends.iter().filter(|e| e.arm == arm.label).collect();
            let col = |f: fn(&RunEnd) -> f64| cell(&e.iter().map(|x| f(x)).collect::<Vec<_>>(), seed);
            md.push_str(&format!(
                "| {} | {} | {} | {} | {last} | {} | {} | {} | {} |\n",
                arm.label,
                these.len(),
                cell(&s, seed)?,
                cell(&at(settings.budget), seed)?,
                col(|x| x.mover_collision)?,
                col(|x| x.wall_collision)?,
                col(|x| x.timeout)?,
                col(|x| x.spl)?
            ));
        }
        if let Some((_, x)) = experts.iter().find(|(m, _)| m == map) {
            let wall = (x.collision_rate - x.mover_collision_rate).max(0.0);
            md.push_str(&format!(
                "| the A* + DWA expert (same {} resets) | – | – | {:.1} | – | {:.1} | {:.1} | {:.1} | {:.1} |\n",
                x.episodes,
                100.0 * x.success_rate,
                100.0 * x.mover_collision_rate,
                100.0 * wall,
                100.0 * x.timeout_rate,
                100.0 * x.spl.unwrap_or(f64::NAN)
            ));
        }
    }
    Ok(md)
}

/// The issue's target on the dynamic map: each registered arm's mean success at 200k against
/// [`TARGET_SUCCESS`], with its CI; met when the mean reaches it.
pub fn target_markdown(arms: &[MoverArm], runs: &[MarkedRun], settings: &Settings) -> Result<String> {
    let mut md = format!(
        "\n**The target** (mean success ≥ {:.0} % on dynamic_map_v2 at {}k env steps)\n\n",
        100.0 * TARGET_SUCCESS,
        settings.budget / 1000
    );
    let mut dynamic: Vec<&MoverArm> = arms.iter().filter(|a| a.registered() && a.map == "dynamic_map_v2").collect();
    dynamic.sort_by(|a, b| a.rank().cmp(&b.rank()));
    for arm in dynamic {
        let x: Vec<f64> = runs.iter().filter(|r| r.arm == arm.label).filter_map(|r| r.success.get(&settings.budget).copied()).collect();
        match mean_ci(&x, settings.bootstrap_seed)? {
            Some(i) => md.push_str(&format!(
                "- {}: {} % → {}\n",
                arm.observation,
                pct(&i),
                if i.point >= TARGET_SUCCESS { "met" } else { "not met" }
            )),
            None => md.push_str(&format!("- {}: no runs yet\n", arm.observation)),
        }
    }
    Ok(md)
}

/// T-MAP 2 v2, reported only: each motion arm's mean S minus the paper's, with its 95 % CI.
pub fn reported_differences_markdown(runs: &[MarkedRun], settings: &Settings) -> Result<String> {
    let mut md = String::from(
        "\n**t_map_2_v2, reported without a verdict** (mean S difference against the paper's observation, 95 % CI, points)\n\n",
    );
    let b = s_of(runs, "t2_paper", settings)?;
    for obs in ["past_scans_3", "scan_difference", "movers_1"] {
        let a = s_of(runs, &format!("t2_{obs}"), settings)?;
        if a.len() >= 2 && b.len() >= 2 {
            md.push_str(&format!("- {obs}: {}\n", pct(&difference_ci(&a, &b, 0.95, settings.bootstrap_seed)?)));
        } else {
            md.push_str(&format!("- {obs}: too few runs yet\n"));
        }
    }
    Ok(md)
}

#[cfg(test)]
mod tests {
    use std::collections::BTreeMap;

    use super::*;

    fn run(arm: &str, seed: u64, s: f64) -> MarkedRun {
        let success: BTreeMap<u64, f64> = Settings::protocol().marks.iter().map(|&m| (m, s)).collect();
        MarkedRun {
            arm: arm.into(),
            map: "m".into(),
            seed,
            success,
            wall_seconds: 1.0,
            env_steps: 200_704,
            end_state: None,
            policy_sha256: "0".repeat(64),
            source: PathBuf::from(format!("/runs/{arm}/{seed}")),
        }
    }

    fn arm_config(name: &str, map: &str, observation: navsim::ObservationConfig) -> ExperimentConfig {
        let mut c: ExperimentConfig = ron::from_str(&format!(r#"(name: "{name}", maps: ["{map}"], methods: [Er], seeds: [1])"#)).unwrap();
        c.train.observation = observation;
        c
    }

    #[test]
    fn an_arm_name_must_say_its_map_and_observation() {
        let scans = navsim::ObservationConfig { past_scans: 3, ..Default::default() };
        let p = Path::new("/x.ron");
        let arm = MoverArm::from_config(p, "mover_v1_", arm_config("mover_v1_dyn_past_scans_3", "dynamic_map_v2", scans)).unwrap();
        assert_eq!((arm.label.as_str(), arm.observation.as_str(), arm.registered()), ("dyn_past_scans_3", "past_scans_3", true));
        let explore =
            MoverArm::from_config(p, "mover_v1_", arm_config("mover_v1_explore_dyn_past_scans_3_gamma_0_99", "dynamic_map_v2", scans))
                .unwrap();
        assert_eq!((explore.label.as_str(), explore.variant.as_deref()), ("explore_dyn_past_scans_3_gamma_0_99", Some("gamma_0_99")));
        for (name, map, obs, field) in [
            ("mover_v1_dyn_paper", "dynamic_map_v2", scans, "train.observation"),
            ("mover_v1_t1_past_scans_3", "dynamic_map_v2", scans, "maps"),
            ("mover_v1_x_paper", "dynamic_map_v2", Default::default(), "map key"),
            ("mover_v1_explore_dyn_past_scans_3", "dynamic_map_v2", scans, "_VARIANT"),
        ] {
            let err = MoverArm::from_config(p, "mover_v1_", arm_config(name, map, obs)).unwrap_err().to_string();
            assert!(err.contains("/x.ron") && err.contains(field), "{name}: {err}");
        }
        assert_eq!(
            observation_slug(&navsim::ObservationConfig { scan_difference: true, movers: 1, ..Default::default() }),
            "scan_difference+movers_1"
        );
    }

    #[test]
    fn the_claims_follow_their_rules() {
        let settings = Settings::protocol();
        let mut runs = Vec::new();
        for seed in 0..12 {
            let jitter = seed as f64 * 0.001;
            runs.push(run("dyn_paper", seed, 0.56 + jitter));
            runs.push(run("dyn_past_scans_3", seed, 0.56 + jitter)); // the same: not supported
            runs.push(run("dyn_scan_difference", seed, 0.66 + jitter)); // clearly higher: supported
            runs.push(run("dyn_movers_1", seed, 0.46 + jitter)); // clearly lower: contradicted
            runs.push(run("t1_paper", seed, 0.90 + jitter));
            runs.push(run("t1_past_scans_3", seed, 0.90 + jitter)); // level: loses nothing
            runs.push(run("t1_scan_difference", seed, 0.70 + jitter)); // 20 points lower: contradicted
        }
        let d = decide_claims(&runs, &settings).unwrap();
        let verdict = |id: &str| d.iter().find(|x| x.claim.id == id).unwrap().verdict;
        assert_eq!(
            [verdict("M1"), verdict("M2"), verdict("M3"), verdict("N1"), verdict("N2"), verdict("N3")],
            ["not supported", "supported", "contradicted", "supported", "contradicted", "not shown"]
        );
        let n2 = d.iter().find(|x| x.claim.id == "N2").unwrap().difference.unwrap();
        assert!((n2.point + 0.2).abs() < 1e-9 && n2.hi < -MARGIN, "{n2:?}");
        let md = claims_markdown(&d);
        assert!(md.contains("| M2 | dynamic_map_v2 | scan_difference > paper | 12 / 12 |"), "{md}");
    }

    #[test]
    fn the_end_state_ledger_round_trips_and_names_a_bad_field() {
        let end = RunEnd {
            arm: "dyn_paper".into(),
            map: "dynamic_map_v2".into(),
            seed: 7100,
            success: 0.57,
            mover_collision: 0.41,
            wall_collision: 0.02,
            timeout: 0.0,
            spl: 0.55,
            policy_sha256: "ab".repeat(32),
        };
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("ends.csv");
        std::fs::write(&path, ends_csv(std::slice::from_ref(&end)).unwrap()).unwrap();
        assert_eq!(read_ends(&path, &["dyn_paper"]).unwrap(), vec![end.clone()]);
        assert!(read_ends(&path, &["t1_paper"]).unwrap_err().to_string().contains("field `arm`"));
        let bad = ends_csv(&[RunEnd { spl: 1.5, ..end.clone() }]).unwrap();
        std::fs::write(&path, bad).unwrap();
        let err = read_ends(&path, &["dyn_paper"]).unwrap_err().to_string();
        assert!(err.contains("ends.csv") && err.contains("row 1") && err.contains("`spl`"), "{err}");
        let other = RunEnd { success: 0.58, ..end.clone() };
        assert!(merge_ends(vec![other], &[end], &path).unwrap_err().to_string().contains("does not reproduce"));
    }
}
