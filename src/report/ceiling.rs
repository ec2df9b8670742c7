//! Protocol v3 (docs/PROTOCOL.md, "Protocol v3"): its arms, the per-run statistic S, the claims
//! V1–V6 with Holm's correction within each family, the recovery ratio R with its bootstrap CI, and
//! what every arm reports without a verdict (success per mark, stuck runs, end states, the
//! Kaplan–Meier curve of the first mark at ≥ 90 %, wall time).
//!
//! The runs are read from the experiment configs' output directories (`marks.csv`, `summary.ron`,
//! `iterations.csv` of each finished run), so the analysis can be re-done from the files alone.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use rlstats::{Aggregate, Alternative, Interval, Observation};
use serde::Deserialize;
use shaping::RewardKind;

use crate::config::{map_label, ExperimentConfig};
use crate::error::{Error, Result};
use crate::metrics::{EndState, EndStateRule};
use crate::report::claims::Verdict;
use crate::report::end_states::{end_state_label, run_end_state, END_STATES};
use crate::report::figures::{self, LineChart, Points, Series};
use crate::report::stats::RESAMPLES;
use crate::report::{fmt_bound, fmt_degenerate};
use crate::run::collect_finished;

/// One arm: the runs of `method` in the experiment config `config` (a file stem under
/// `assets/experiments/`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Arm {
    /// How the tables name it: the learner (S or E), then the potential.
    pub label: &'static str,
    /// The experiment config's file stem.
    pub config: &'static str,
    /// The method of that config the arm takes.
    pub method: RewardKind,
    /// The maps of that config: the arm's runs are those on these maps. The T-MAP and the dynamic
    /// map arms share their labels, and (label, map, seed) names a run.
    pub maps: &'static [&'static str],
}

/// The arms protocol v3 runs: every potential under learner S, ER and the fine-tuned MN under E.
/// (Issue 27's arm, [`COST_TO_GO_ARM`], is in [`ARMS_WITH_EXTENSIONS`].)
pub const ARMS: [Arm; 7] = [
    t_map_arm("S: ER", "protocol_v3_s_er_oracle", RewardKind::Er),
    t_map_arm("S: oracle", "protocol_v3_s_er_oracle", RewardKind::ErOracle),
    t_map_arm("S: frozen MN", "protocol_v3_s_frozen_mn", RewardKind::ErMnr),
    t_map_arm("S: fine-tuned MN", "protocol_v3_s_fine_tuned_mn", RewardKind::ErMnr),
    t_map_arm("S: random MN", "protocol_v3_s_random_mn", RewardKind::ErMnr),
    t_map_arm("E: ER", "protocol_v3_e_er", RewardKind::Er),
    t_map_arm("E: fine-tuned MN", "protocol_v3_e_fine_tuned_mn", RewardKind::ErMnr),
];

const fn t_map_arm(label: &'static str, config: &'static str, method: RewardKind) -> Arm {
    Arm { label, config, method, maps: &[T1, T2] }
}

const fn dynamic_arm(label: &'static str, config: &'static str, method: RewardKind) -> Arm {
    Arm { label, config, method, maps: &[DYNAMIC] }
}

/// Issue 27's arm (docs/PROTOCOL.md, "Issue 27"): the learned cost-to-go under learner S. Its runs
/// join v3's ledger; they are outside v3's families and do not count as v3's missing runs.
pub const COST_TO_GO_ARM: Arm = t_map_arm("S: cost-to-go", "protocol_v3_s_cost_to_go", RewardKind::ErCostToGo);

/// v3 on the dynamic map under learner S (docs/PROTOCOL.md, "v3 on the dynamic map under learner
/// S"): the T-MAP arms' labels, from the configs `protocol_v3_dyn_*`, on `dynamic_map_v2`.
pub const DYNAMIC_ARMS: [Arm; 5] = [
    dynamic_arm("S: ER", "protocol_v3_dyn_er_oracle_cost_to_go", RewardKind::Er),
    dynamic_arm("S: oracle", "protocol_v3_dyn_er_oracle_cost_to_go", RewardKind::ErOracle),
    dynamic_arm("S: frozen MN", "protocol_v3_dyn_frozen_mn", RewardKind::ErMnr),
    dynamic_arm("S: fine-tuned MN", "protocol_v3_dyn_fine_tuned_mn", RewardKind::ErMnr),
    dynamic_arm("S: cost-to-go", "protocol_v3_dyn_er_oracle_cost_to_go", RewardKind::ErCostToGo),
];

/// v3's arms and the arms added after it, in ledger order.
pub const ARMS_WITH_EXTENSIONS: [Arm; 8] = [ARMS[0], ARMS[1], ARMS[2], ARMS[3], ARMS[4], ARMS[5], ARMS[6], COST_TO_GO_ARM];

/// The arms the primary family compares (the `--quick` set of `examples/shaping_ceiling.rs`).
pub const PRIMARY_ARMS: [&str; 6] = ["S: ER", "S: oracle", "S: frozen MN", "S: fine-tuned MN", "E: ER", "E: fine-tuned MN"];

/// Holm's families.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Family {
    /// Does a potential help the learner? (V1, V2, V3, V6; 8 tests.)
    Primary,
    /// Pre-training and the learner (V4, V5; 4 tests).
    Secondary,
    /// Issue 27: does the learned cost-to-go help, and more than the MN? (W1, W2; 4 tests.)
    CostToGo,
    /// The dynamic map under learner S (D1–D4; 4 tests).
    Dynamic,
}

impl Family {
    /// Every family, in the tables' order.
    pub const ALL: [Family; 4] = [Family::Primary, Family::Secondary, Family::CostToGo, Family::Dynamic];

    /// How the tables name it.
    pub fn label(self) -> &'static str {
        match self {
            Family::Primary => "primary",
            Family::Secondary => "secondary",
            Family::CostToGo => "issue 27",
            Family::Dynamic => "dynamic map",
        }
    }
}

/// One claim: the arm `better` has a larger S than the arm `worse` on `map` (one-sided Mann–Whitney).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Claim {
    /// `V1a` … `V6b`.
    pub id: &'static str,
    /// Its Holm family.
    pub family: Family,
    /// The map.
    pub map: &'static str,
    /// The arm claimed better.
    pub better: &'static str,
    /// The arm it is compared with.
    pub worse: &'static str,
    /// What a supported verdict says.
    pub statement: &'static str,
}

const fn claim(
    id: &'static str,
    family: Family,
    map: &'static str,
    better: &'static str,
    worse: &'static str,
    statement: &'static str,
) -> Claim {
    Claim { id, family, map, better, worse, statement }
}

const T1: &str = "t_map_1_v2";
const T2: &str = "t_map_2_v2";
/// The dynamic map of "v3 on the dynamic map under learner S".
pub const DYNAMIC: &str = "dynamic_map_v2";
/// Every map of the analysis, in the tables' order.
pub const MAPS: [&str; 3] = [T1, T2, DYNAMIC];

/// The claims of docs/PROTOCOL.md, "Protocol v3", in its order, then those of "Issue 27" and of
/// "v3 on the dynamic map under learner S".
pub const CLAIMS: [Claim; 20] = [
    claim("V1a", Family::Primary, T1, "S: fine-tuned MN", "S: ER", "ER+MNR > ER (learner S): C1 at equal env steps"),
    claim("V1b", Family::Primary, T2, "S: fine-tuned MN", "S: ER", "ER+MNR > ER (learner S): C1 at equal env steps"),
    claim("V2a", Family::Primary, T1, "S: oracle", "S: ER", "ER+Oracle > ER (learner S): there is a ceiling"),
    claim("V2b", Family::Primary, T2, "S: oracle", "S: ER", "ER+Oracle > ER (learner S): there is a ceiling"),
    claim("V3a", Family::Primary, T1, "S: fine-tuned MN", "S: frozen MN", "fine-tuning helps (learner S)"),
    claim("V3b", Family::Primary, T2, "S: fine-tuned MN", "S: frozen MN", "fine-tuning helps (learner S)"),
    claim("V6a", Family::Primary, T1, "E: fine-tuned MN", "E: ER", "ER+MNR > ER (learner E, the paper's regime)"),
    claim("V6b", Family::Primary, T2, "E: fine-tuned MN", "E: ER", "ER+MNR > ER (learner E, the paper's regime)"),
    claim("V4a", Family::Secondary, T1, "S: frozen MN", "S: random MN", "pre-training matters (frozen MNs, learner S)"),
    claim("V4b", Family::Secondary, T2, "S: frozen MN", "S: random MN", "pre-training matters (frozen MNs, learner S)"),
    claim("V5a", Family::Secondary, T1, "S: ER", "E: ER", "learner S > learner E (ER)"),
    claim("V5b", Family::Secondary, T2, "S: ER", "E: ER", "learner S > learner E (ER)"),
    claim("W1a", Family::CostToGo, T1, "S: cost-to-go", "S: ER", "ER+CostToGo > ER (learner S)"),
    claim("W1b", Family::CostToGo, T2, "S: cost-to-go", "S: ER", "ER+CostToGo > ER (learner S)"),
    claim("W2a", Family::CostToGo, T1, "S: cost-to-go", "S: frozen MN", "the cost-to-go beats the frozen MN (learner S)"),
    claim("W2b", Family::CostToGo, T2, "S: cost-to-go", "S: frozen MN", "the cost-to-go beats the frozen MN (learner S)"),
    claim("D1", Family::Dynamic, DYNAMIC, "S: fine-tuned MN", "S: ER", "ER+MNR > ER (learner S): C6 at equal env steps"),
    claim("D2", Family::Dynamic, DYNAMIC, "S: oracle", "S: ER", "ER+Oracle > ER (learner S): there is a ceiling"),
    claim("D3", Family::Dynamic, DYNAMIC, "S: cost-to-go", "S: ER", "ER+CostToGo > ER (learner S)"),
    claim("D4", Family::Dynamic, DYNAMIC, "S: cost-to-go", "S: frozen MN", "the cost-to-go beats the frozen MN (learner S)"),
];

/// The family-wise error rate of each family.
pub const ALPHA: f64 = 0.05;

/// The settings the analysis applies: the protocol's, or a shorter budget's (`--quick`).
#[derive(Clone, Debug, PartialEq)]
pub struct Settings {
    /// The marks whose mean success is S, the verdicts' statistic.
    pub statistic_marks: Vec<u64>,
    /// The marks of the statistic committed with the power pilots, reported beside S.
    pub committed_marks: Vec<u64>,
    /// Every mark a run is evaluated at (the tables' columns).
    pub marks: Vec<u64>,
    /// The env-step budget: a run that never reaches `solve_threshold` is censored here.
    pub budget: u64,
    /// The deterministic success that counts as solved in the Kaplan–Meier curve.
    pub solve_threshold: f64,
    /// Seed of every bootstrap.
    pub bootstrap_seed: u64,
}

impl Settings {
    /// A short budget's settings: two marks, at half the budget and at it; S and the committed
    /// statistic are their mean and the last (the examples' `--quick` at 50k, `--smoke` at 4096).
    pub fn reduced(budget: u64) -> Settings {
        Settings {
            statistic_marks: vec![budget / 2, budget],
            committed_marks: vec![budget],
            marks: vec![budget / 2, budget],
            budget,
            ..Settings::protocol()
        }
    }

    /// The settings of an example's run: `--smoke` (4096 env steps), `--quick` (50k) or the protocol.
    pub fn for_example(smoke: bool, quick: bool) -> Settings {
        if smoke {
            Settings::reduced(4096)
        } else if quick {
            Settings::reduced(50_000)
        } else {
            Settings::protocol()
        }
    }

    /// Protocol v3's settings.
    pub fn protocol() -> Settings {
        Settings {
            statistic_marks: vec![25_000, 50_000, 100_000, 200_000],
            committed_marks: vec![50_000, 100_000, 200_000],
            marks: vec![25_000, 50_000, 75_000, 100_000, 150_000, 200_000],
            budget: 200_000,
            solve_threshold: 0.9,
            bootstrap_seed: 0,
        }
    }
}

/// One finished run of an arm, as v3 reads it.
#[derive(Clone, Debug, PartialEq)]
pub struct MarkedRun {
    /// The arm's label.
    pub arm: String,
    /// The map's label.
    pub map: String,
    /// The training seed.
    pub seed: u64,
    /// The deterministic success rate of the policy at each mark (`marks.csv`).
    pub success: BTreeMap<u64, f64>,
    /// Training wall time (s).
    pub wall_seconds: f64,
    /// Env steps run.
    pub env_steps: u64,
    /// How its training ended (`None`: no episodes logged).
    pub end_state: Option<EndState>,
    /// The sha256 of its final policy weights (`policy/weights.safetensors`).
    pub policy_sha256: String,
    /// Where it was read from: its `marks.csv`, or the ledger that holds its row.
    pub source: PathBuf,
}

impl MarkedRun {
    /// The mean success over `marks`: an error naming the run's `marks.csv` when one is missing.
    pub fn statistic(&self, marks: &[u64]) -> Result<f64> {
        let mut sum = 0.0;
        for mark in marks {
            sum += self.success.get(mark).ok_or_else(|| Error::Config {
                file: self.source.display().to_string(),
                message: format!("no row for mark {mark} (the statistic needs marks {marks:?})"),
            })?;
        }
        Ok(sum / marks.len().max(1) as f64)
    }

    /// The first mark at which the success is ≥ `threshold`.
    pub fn first_mark_at(&self, threshold: f64) -> Option<u64> {
        self.success.iter().find(|(_, &s)| s >= threshold).map(|(&m, _)| m)
    }
}

#[derive(Deserialize)]
struct MarkRow {
    mark: u64,
    success_rate: f64,
}

/// A run's `marks.csv`: the success rate at each mark, checked to lie in [0, 1].
pub fn read_marks(dir: &Path) -> Result<BTreeMap<u64, f64>> {
    let path = dir.join("marks.csv");
    let bad = |message: String| Error::Config { file: path.display().to_string(), message };
    let mut reader = csv::Reader::from_path(&path).map_err(|e| bad(e.to_string()))?;
    let mut out = BTreeMap::new();
    for (i, row) in reader.deserialize::<MarkRow>().enumerate() {
        let row = row.map_err(|e| bad(format!("row {}: {e}", i + 1)))?;
        if !(0.0..=1.0).contains(&row.success_rate) {
            return Err(bad(format!("row {}: field `success_rate` is {}, not in [0, 1]", i + 1, row.success_rate)));
        }
        out.insert(row.mark, row.success_rate);
    }
    Ok(out)
}

/// The finished runs of `arm` in `config`, and how many of its runs are not finished.
pub fn arm_runs(arm: &Arm, config: &ExperimentConfig) -> Result<(Vec<MarkedRun>, usize)> {
    labelled_runs(arm.label, arm.method, config)
}

/// The finished runs of `config`'s `method`, labelled `label`, and how many are still missing:
/// [`arm_runs`] for an arm that is not one of v3's constants (protocol v4's arms are read from
/// their config files).
pub fn labelled_runs(label: &str, method: RewardKind, config: &ExperimentConfig) -> Result<(Vec<MarkedRun>, usize)> {
    let (done, _) = collect_finished(config)?;
    let expected = config.runs().iter().filter(|r| r.method == method).count();
    let rule = EndStateRule::default();
    let mut runs = Vec::new();
    for s in done.iter().filter(|s| s.spec.method == method) {
        runs.push(MarkedRun {
            arm: label.to_string(),
            map: map_label(&s.spec.map).to_string(),
            seed: s.spec.seed,
            success: read_marks(&s.spec.dir)?,
            wall_seconds: s.wall_seconds,
            env_steps: s.env_steps,
            end_state: run_end_state(&s.spec.dir, &rule)?,
            policy_sha256: crate::provenance::sha256_file(&s.spec.dir.join("policy").join("weights.safetensors"))?,
            source: s.spec.dir.join("marks.csv"),
        });
    }
    let missing = expected - runs.len();
    Ok((runs, missing))
}

/// Reads a ledger: a `runs.csv` that [`runs_csv`] wrote, one row per finished run, so that runs
/// finished on another machine or in an earlier session count without their directories (which
/// hold megabytes of logs and checkpoints each). Every field is checked; an error names the file,
/// the row and the field.
pub fn read_ledger(path: &Path, settings: &Settings) -> Result<Vec<MarkedRun>> {
    let labels: Vec<&str> = ARMS_WITH_EXTENSIONS.iter().map(|a| a.label).collect();
    read_ledger_of(path, settings, &labels, "an arm of protocol v3 or its extensions")
}

/// [`read_ledger`] for a ledger whose arms are `labels` (`what` says what they are, in the error
/// for a row of another arm).
pub fn read_ledger_of(path: &Path, settings: &Settings, labels: &[&str], what: &str) -> Result<Vec<MarkedRun>> {
    let bad = |message: String| Error::Config { file: path.display().to_string(), message };
    let mut reader = csv::Reader::from_path(path).map_err(|e| bad(e.to_string()))?;
    let headers = reader.headers().map_err(|e| bad(e.to_string()))?.clone();
    let column = |name: &str| headers.iter().position(|h| h == name).ok_or_else(|| bad(format!("no column `{name}`")));
    let (arm, map, seed, end, wall, steps, sha) = (
        column("arm")?,
        column("map")?,
        column("seed")?,
        column("end_state")?,
        column("wall_seconds")?,
        column("env_steps")?,
        column("policy_sha256")?,
    );
    let mark_columns: Vec<(u64, usize)> =
        settings.marks.iter().map(|&m| Ok((m, column(&format!("success_{m}"))?))).collect::<Result<_>>()?;
    let mut runs = Vec::new();
    for (i, record) in reader.records().enumerate() {
        let record = record.map_err(|e| bad(format!("row {}: {e}", i + 1)))?;
        let field =
            |k: usize, name: &str| -> Result<&str> { record.get(k).ok_or_else(|| bad(format!("row {}: no field `{name}`", i + 1))) };
        let number = |k: usize, name: &str| -> Result<f64> {
            let text = field(k, name)?;
            text.parse::<f64>()
                .ok()
                .filter(|x| x.is_finite())
                .ok_or_else(|| bad(format!("row {}: field `{name}` is `{text}`, not a finite number", i + 1)))
        };
        let label = field(arm, "arm")?;
        let arm_label =
            labels.iter().find(|&&a| a == label).ok_or_else(|| bad(format!("row {}: field `arm` is `{label}`, not {what}", i + 1)))?;
        let mut success = BTreeMap::new();
        for &(mark, k) in &mark_columns {
            let name = format!("success_{mark}");
            if field(k, &name)?.is_empty() {
                continue;
            }
            let s = number(k, &name)?;
            if !(0.0..=1.0).contains(&s) {
                return Err(bad(format!("row {}: field `{name}` is {s}, not in [0, 1]", i + 1)));
            }
            success.insert(mark, s);
        }
        let end_text = field(end, "end_state")?;
        let end_state = match end_text {
            "none" => None,
            text => Some(
                *END_STATES
                    .iter()
                    .find(|s| end_state_label(**s) == text)
                    .ok_or_else(|| bad(format!("row {}: field `end_state` is `{text}`, not an end state", i + 1)))?,
            ),
        };
        let seed_text = field(seed, "seed")?;
        let seed = seed_text.parse::<u64>().map_err(|_| bad(format!("row {}: field `seed` is `{seed_text}`, not a seed", i + 1)))?;
        let steps_text = field(steps, "env_steps")?;
        let env_steps = steps_text.parse::<u64>().map_err(|_| bad(format!("row {}: field `env_steps` is `{steps_text}`", i + 1)))?;
        let policy_sha256 = field(sha, "policy_sha256")?.to_string();
        if policy_sha256.len() != 64 || !policy_sha256.bytes().all(|b| b.is_ascii_hexdigit()) {
            return Err(bad(format!("row {}: field `policy_sha256` is `{policy_sha256}`, not a sha256", i + 1)));
        }
        runs.push(MarkedRun {
            arm: arm_label.to_string(),
            map: field(map, "map")?.to_string(),
            seed,
            success,
            wall_seconds: number(wall, "wall_seconds")?,
            env_steps,
            end_state,
            policy_sha256,
            source: path.to_path_buf(),
        });
    }
    Ok(runs)
}

/// The runs of `local` (read from their directories) and of `ledger`, each (arm, map, seed) once.
/// A run in both must agree: its policy sha256 and every mark (a re-run of the same seed on the
/// same code reproduces it), else an error names the ledger and the run.
pub fn merge_ledger(local: Vec<MarkedRun>, ledger: &[MarkedRun]) -> Result<Vec<MarkedRun>> {
    let mut runs = local;
    for row in ledger {
        match runs.iter().find(|r| r.arm == row.arm && r.map == row.map && r.seed == row.seed) {
            Some(r) if r.policy_sha256 != row.policy_sha256 || r.success != row.success => {
                return Err(Error::Config {
                    file: row.source.display().to_string(),
                    message: format!(
                        "{} on {} seed {}: the run in {} does not reproduce the ledger's row (policy sha256 {} against {}, marks {:?} against {:?})",
                        row.arm,
                        row.map,
                        row.seed,
                        r.source.display(),
                        r.policy_sha256,
                        row.policy_sha256,
                        r.success,
                        row.success
                    ),
                })
            }
            Some(_) => {}
            None => runs.push(row.clone()),
        }
    }
    Ok(runs)
}

/// Each run of `config` as (map label, seed), in [`ExperimentConfig::runs`]' order: the order
/// [`in_run_order`] puts an arm's runs in.
pub fn run_order(config: &ExperimentConfig) -> Vec<(String, u64)> {
    config.runs().iter().map(|r| (map_label(&r.map).to_string(), r.seed)).collect()
}

/// Puts one arm's `runs` in its config's run order (`order`, from [`run_order`]), runs `order`
/// lacks after them in their own order (stable). [`merge_ledger`] lists local runs first and then
/// the ledger's rows in the ledger's order, so without this the runs that happen to be on disk
/// would set the order the bootstrap resamples, and a CI's last digit with it: a clean checkout,
/// which has only the ledger, must reproduce the published tables.
pub fn in_run_order(runs: &mut [MarkedRun], order: &[(String, u64)]) {
    in_run_order_by(runs, order, |r| (r.map.as_str(), r.seed));
}

/// [`in_run_order`] for any per-run record, `key` giving its map label and seed.
pub fn in_run_order_by<T: Clone>(runs: &mut [T], order: &[(String, u64)], key: impl Fn(&T) -> (&str, u64)) {
    let mut position: std::collections::HashMap<(&str, u64), usize> = std::collections::HashMap::new();
    for (k, (map, seed)) in order.iter().enumerate() {
        position.entry((map.as_str(), *seed)).or_insert(k);
    }
    let keys: Vec<usize> = runs.iter().map(|r| position.get(&key(r)).copied().unwrap_or(usize::MAX)).collect();
    let mut idx: Vec<usize> = (0..runs.len()).collect();
    idx.sort_by_key(|&k| keys[k]);
    let sorted: Vec<T> = idx.iter().map(|&k| runs[k].clone()).collect();
    runs.clone_from_slice(&sorted);
}

/// Puts `runs` in the ledger's row order, runs the ledger lacks after them in their own order
/// (stable), so that writing a ledger back adds rows at its end instead of reshuffling it.
pub fn in_ledger_order(runs: &mut [MarkedRun], ledger: &[MarkedRun]) {
    let position: std::collections::HashMap<(&str, &str, u64), usize> =
        ledger.iter().enumerate().map(|(k, r)| ((r.arm.as_str(), r.map.as_str(), r.seed), k)).collect();
    let keys: Vec<usize> =
        runs.iter().map(|r| position.get(&(r.arm.as_str(), r.map.as_str(), r.seed)).copied().unwrap_or(usize::MAX)).collect();
    let mut order: Vec<usize> = (0..runs.len()).collect();
    order.sort_by_key(|&k| keys[k]);
    let sorted: Vec<MarkedRun> = order.iter().map(|&k| runs[k].clone()).collect();
    runs.clone_from_slice(&sorted);
}

fn arm_of<'a>(runs: &'a [MarkedRun], arm: &str, map: &str) -> Vec<&'a MarkedRun> {
    runs.iter().filter(|r| r.arm == arm && r.map == map).collect()
}

fn statistics(runs: &[&MarkedRun], marks: &[u64]) -> Result<Vec<f64>> {
    runs.iter().map(|r| r.statistic(marks)).collect()
}

pub(crate) fn stats_err(what: &str, e: rlstats::Error) -> Error {
    Error::Config { file: "protocol v3".into(), message: format!("{what}: {e}") }
}

/// One statistic's test of a claim.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Test {
    /// Mean statistic of the better and the worse arm (NaN without runs).
    pub means: (f64, f64),
    /// One-sided p in the claim's direction (1 while an arm has no runs).
    pub p: f64,
    /// One-sided p of the opposite direction.
    pub p_opposite: f64,
    /// Holm-adjusted p within the claim's family.
    pub p_holm: f64,
    /// The verdict.
    pub verdict: Verdict,
}

/// A claim with its tests under S and under the committed statistic.
#[derive(Clone, Debug, PartialEq)]
pub struct ClaimOutcome {
    /// The claim.
    pub claim: Claim,
    /// Runs of the better and of the worse arm.
    pub n: (usize, usize),
    /// Under S (the verdict's statistic).
    pub s: Test,
    /// Under the statistic committed with the pilots.
    pub committed: Test,
}

impl ClaimOutcome {
    /// Whether the two statistics disagree on the verdict (the protocol flags such claims).
    pub fn flagged(&self) -> bool {
        self.s.verdict != self.committed.verdict
    }
}

fn mean(x: &[f64]) -> f64 {
    if x.is_empty() {
        f64::NAN
    } else {
        x.iter().sum::<f64>() / x.len() as f64
    }
}

/// The one-sided tests of `claim` on `marks`' statistic, before Holm.
fn test(claim: &Claim, runs: &[MarkedRun], marks: &[u64]) -> Result<Test> {
    let better = statistics(&arm_of(runs, claim.better, claim.map), marks)?;
    let worse = statistics(&arm_of(runs, claim.worse, claim.map), marks)?;
    let (p, p_opposite) = if better.is_empty() || worse.is_empty() {
        // A claim without runs counts with p = 1, which can only make the others harder to reject.
        (1.0, 1.0)
    } else {
        let mw = |alt| rlstats::mann_whitney(&better, &worse, alt).map(|t| t.p_value).map_err(|e| stats_err(claim.id, e));
        (mw(Alternative::Greater)?, mw(Alternative::Less)?)
    };
    Ok(Test { means: (mean(&better), mean(&worse)), p, p_opposite, p_holm: 1.0, verdict: Verdict::NotSupported })
}

/// Holm within each family, then the verdict rule: supported if Holm rejects; contradicted if the
/// opposite one-sided test rejects at α without correction; else not supported.
pub(crate) fn decide_family(tests: &mut [&mut Test]) -> Result<()> {
    let p: Vec<f64> = tests.iter().map(|t| t.p).collect();
    let decisions = rlstats::holm(&p, ALPHA).map_err(|e| stats_err("Holm", e))?;
    for (t, d) in tests.iter_mut().zip(decisions) {
        t.p_holm = d.adjusted_p;
        t.verdict = if d.reject {
            Verdict::Supported
        } else if t.p_opposite <= ALPHA {
            Verdict::Contradicted
        } else {
            Verdict::NotSupported
        };
    }
    Ok(())
}

/// Every claim of [`CLAIMS`], tested and decided under both statistics.
pub fn decide_claims(runs: &[MarkedRun], settings: &Settings) -> Result<Vec<ClaimOutcome>> {
    let mut out = Vec::new();
    for c in &CLAIMS {
        let n = (arm_of(runs, c.better, c.map).len(), arm_of(runs, c.worse, c.map).len());
        out.push(ClaimOutcome {
            claim: *c,
            n,
            s: test(c, runs, &settings.statistic_marks)?,
            committed: test(c, runs, &settings.committed_marks)?,
        });
    }
    for family in Family::ALL {
        let mut s: Vec<&mut Test> = Vec::new();
        let mut committed: Vec<&mut Test> = Vec::new();
        for o in out.iter_mut().filter(|o| o.claim.family == family) {
            s.push(&mut o.s);
            committed.push(&mut o.committed);
        }
        decide_family(&mut s)?;
        decide_family(&mut committed)?;
    }
    Ok(out)
}

/// The recovery ratio of one MN on one map.
#[derive(Clone, Debug, PartialEq)]
pub struct RecoveryRow {
    /// The map.
    pub map: String,
    /// The MN's arm.
    pub arm: &'static str,
    /// R with its CI, when the protocol reports it (V2 supported on the map).
    pub recovery: Option<rlstats::Recovery>,
    /// Why R is not reported, when it is not.
    pub note: Option<String>,
}

/// R = (S_MN − S_ER) / (S_oracle − S_ER) under learner S for the frozen and the fine-tuned MN, on
/// each map where V2 is supported (docs/PROTOCOL.md); each arm's runs resampled on their own.
pub fn recovery_ratios(runs: &[MarkedRun], outcomes: &[ClaimOutcome], settings: &Settings) -> Result<Vec<RecoveryRow>> {
    let mut rows = Vec::new();
    for map in [T1, T2] {
        let v2 = outcomes.iter().find(|o| o.claim.map == map && o.claim.better == "S: oracle" && o.claim.worse == "S: ER");
        for arm in ["S: frozen MN", "S: fine-tuned MN"] {
            let shaped = statistics(&arm_of(runs, arm, map), &settings.statistic_marks)?;
            let row = |recovery, note: Option<String>| RecoveryRow { map: map.to_string(), arm, recovery, note };
            match v2 {
                Some(v2) if v2.s.verdict == Verdict::Supported && !shaped.is_empty() => {
                    let er = statistics(&arm_of(runs, "S: ER", map), &settings.statistic_marks)?;
                    let oracle = statistics(&arm_of(runs, "S: oracle", map), &settings.statistic_marks)?;
                    let r = rlstats::recovery_ratio_ci(&shaped, &er, &oracle, RESAMPLES, 0.95, settings.bootstrap_seed)
                        .map_err(|e| stats_err("recovery ratio", e))?;
                    rows.push(row(Some(r), None));
                }
                Some(v2) if v2.s.verdict != Verdict::Supported => {
                    rows.push(row(None, Some(format!("not reported: {} is {}", v2.claim.id, v2.s.verdict.label()))))
                }
                _ => rows.push(row(None, Some("not reported: no runs".into()))),
            }
        }
    }
    Ok(rows)
}

/// The arms whose R issue 27 reports whether or not V2 is supported.
pub const EXPLORATORY_RECOVERY_ARMS: [&str; 4] = ["S: frozen MN", "S: fine-tuned MN", "S: random MN", "S: cost-to-go"];

/// The same on the dynamic map, which has no random MN arm (docs/PROTOCOL.md, "v3 on the dynamic map").
pub const DYNAMIC_RECOVERY_ARMS: [&str; 3] = ["S: frozen MN", "S: fine-tuned MN", "S: cost-to-go"];

/// R with its CI for every arm of [`EXPLORATORY_RECOVERY_ARMS`] on each T-MAP, whatever V2's
/// verdict (docs/PROTOCOL.md, "Issue 27"), and for the MNs and the cost-to-go on the dynamic map
/// once it has runs, whatever D2's: exploratory where the oracle's gain is not established, which
/// the CI and the share of resamples without an oracle gain show.
pub fn exploratory_recovery_ratios(runs: &[MarkedRun], settings: &Settings) -> Result<Vec<RecoveryRow>> {
    let mut rows = Vec::new();
    for (map, arms) in [(T1, &EXPLORATORY_RECOVERY_ARMS[..]), (T2, &EXPLORATORY_RECOVERY_ARMS[..]), (DYNAMIC, &DYNAMIC_RECOVERY_ARMS[..])] {
        let er = statistics(&arm_of(runs, "S: ER", map), &settings.statistic_marks)?;
        let oracle = statistics(&arm_of(runs, "S: oracle", map), &settings.statistic_marks)?;
        if map == DYNAMIC && er.is_empty() && oracle.is_empty() {
            continue;
        }
        for &arm in arms {
            let shaped = statistics(&arm_of(runs, arm, map), &settings.statistic_marks)?;
            let row = if shaped.is_empty() || er.is_empty() || oracle.is_empty() {
                RecoveryRow { map: map.to_string(), arm, recovery: None, note: Some("no runs".into()) }
            } else if mean(&oracle) <= mean(&er) {
                // R's denominator is not positive: there is no gain to recover.
                let note = format!("not defined: the oracle's mean S ({}) is not above ER's ({})", pct(mean(&oracle)), pct(mean(&er)));
                RecoveryRow { map: map.to_string(), arm, recovery: None, note: Some(note) }
            } else {
                let r = rlstats::recovery_ratio_ci(&shaped, &er, &oracle, RESAMPLES, 0.95, settings.bootstrap_seed)
                    .map_err(|e| stats_err("recovery ratio", e))?;
                RecoveryRow { map: map.to_string(), arm, recovery: Some(r), note: None }
            };
            rows.push(row);
        }
    }
    Ok(rows)
}

/// The exploratory R table of issue 27 (Markdown).
pub fn exploratory_recovery_markdown(rows: &[RecoveryRow]) -> String {
    let mut md = String::from(
        "\n**Recovery ratio, exploratory** (docs/PROTOCOL.md, \"Issue 27\"): the same R and CI for every potential, \
         reported whether or not V2 (D2 on the dynamic map) is supported. Where the oracle's gain over ER is not established, the ratio's \
         denominator is uncertain: read the CI and the share of resamples without an oracle gain.\n\n\
         | map | potential | R | 95 % CI | resamples without an oracle gain |\n|---|---|---|---|---|\n",
    );
    for r in rows {
        md.push_str(&recovery_row_markdown(r));
    }
    md
}

/// One row of an R table: R, its CI and the share of degenerate resamples, or why it is missing.
fn recovery_row_markdown(r: &RecoveryRow) -> String {
    match &r.recovery {
        Some(x) => format!(
            "| {} | {} | {:.2} | [{}, {}] | {} |\n",
            r.map,
            r.arm,
            x.interval.point,
            fmt_bound(x.interval.lo),
            fmt_bound(x.interval.hi),
            fmt_degenerate(x)
        ),
        None => format!("| {} | {} | – | – | {} |\n", r.map, r.arm, r.note.as_deref().unwrap_or("")),
    }
}

fn pct(x: f64) -> String {
    if x.is_nan() {
        "–".into()
    } else {
        format!("{:.1} %", 100.0 * x)
    }
}

pub(crate) fn pct_ci(i: &Interval) -> String {
    format!("{:.1} % [{:.1}, {:.1}]", 100.0 * i.point, 100.0 * i.lo, 100.0 * i.hi)
}

fn p_text(p: f64) -> String {
    if p < 0.001 {
        format!("{p:.1e}")
    } else {
        format!("{p:.3}")
    }
}

/// The verdicts table, both statistics, and R (Markdown).
pub fn verdicts_markdown(outcomes: &[ClaimOutcome], recovery: &[RecoveryRow], settings: &Settings, missing: usize) -> String {
    let k = |m: &[u64]| m.iter().map(|x| format!("{}k", x / 1000)).collect::<Vec<_>>().join(", ");
    let mut md = String::new();
    if missing > 0 {
        md.push_str(&format!(
            "**Not final: {missing} runs of the protocol are not finished.** A claim whose arms have no runs counts with \
             p = 1; the verdicts below are computed on the runs in.\n\n"
        ));
    }
    md.push_str(&format!(
        "S is each run's mean deterministic success at {}; the committed statistic averages {}. One-sided \
         Mann–Whitney, Holm within each family (α = {ALPHA}); contradicted: the opposite test rejects at α without correction.\n\n",
        k(&settings.statistic_marks),
        k(&settings.committed_marks)
    ));
    md.push_str(
        "| claim | family | map | statement | n | mean S (better / worse) | p | Holm p | verdict | committed statistic: means, p, Holm p, verdict |\n\
         |---|---|---|---|---|---|---|---|---|---|\n",
    );
    for o in outcomes {
        let c = &o.claim;
        let flag = if o.flagged() { " ⚑" } else { "" };
        md.push_str(&format!(
            "| {} | {} | {} | {}: {} vs {} | {} + {} | {} / {} | {} | {} | **{}**{flag} | {} / {}, {}, {}, {} |\n",
            c.id,
            c.family.label(),
            c.map,
            c.statement,
            c.better,
            c.worse,
            o.n.0,
            o.n.1,
            pct(o.s.means.0),
            pct(o.s.means.1),
            p_text(o.s.p),
            p_text(o.s.p_holm),
            o.s.verdict.label(),
            pct(o.committed.means.0),
            pct(o.committed.means.1),
            p_text(o.committed.p),
            p_text(o.committed.p_holm),
            o.committed.verdict.label()
        ));
    }
    if outcomes.iter().any(ClaimOutcome::flagged) {
        md.push_str("\n⚑: the two statistics give different verdicts.\n");
    }
    md.push_str(
        "\n**Recovery ratio** R = (S_MN − S_ER) / (S_oracle − S_ER), learner S, 95 % percentile bootstrap \
         (10 000 resamples of each arm on its own, seed 0); reported only where V2 is supported. A resample where the \
         oracle gains nothing counts as ±∞; with 2.5 % of them or more the CI is (−∞, +∞) (PROTOCOL.md, protocol v4).\n\n\
         | map | MN | R | 95 % CI | resamples without an oracle gain |\n|---|---|---|---|---|\n",
    );
    for r in recovery {
        md.push_str(&recovery_row_markdown(r));
    }
    md
}

pub(crate) fn bootstrap_mean(x: &[f64], seed: u64) -> Result<Interval> {
    rlstats::stratified_bootstrap_ci(&[x.to_vec()], Aggregate::Mean.statistic(), RESAMPLES, 0.95, seed)
        .map_err(|e| stats_err("bootstrap", e))
}

/// Every arm's success at each mark (mean with its CI, and IQM), S, and how its runs end: the runs
/// stuck at 0 % at the budget, each end state with a Wilson CI, the median first mark at ≥ the solve
/// threshold, and the median wall time (Markdown).
pub fn arms_markdown(runs: &[MarkedRun], arms: &[Arm], settings: &Settings) -> Result<String> {
    let mut md =
        String::from("**Success per mark** (mean over runs with a 95 % bootstrap CI; IQM after the slash)\n\n| map | arm | runs | S |");
    for m in &settings.marks {
        md.push_str(&format!(" {}k |", m / 1000));
    }
    md.push_str(&format!("\n|---|---|---|---|{}\n", "---|".repeat(settings.marks.len())));
    let mut ends = format!("**How runs end**\n\n| map | arm | runs |{}\n|---|---|---|{}\n", ends_header(settings), ends_separator());
    for map in MAPS {
        for arm in arms.iter().filter(|a| a.maps.contains(&map)) {
            let these = arm_of(runs, arm.label, map);
            if these.is_empty() {
                continue;
            }
            let n = these.len();
            let s = statistics(&these, &settings.statistic_marks)?;
            md.push_str(&format!("| {map} | {} | {n} | {} |", arm.label, pct_ci(&bootstrap_mean(&s, settings.bootstrap_seed)?)));
            for m in &settings.marks {
                let at: Vec<f64> = these.iter().filter_map(|r| r.success.get(m).copied()).collect();
                if at.len() < n {
                    md.push_str(" – |");
                    continue;
                }
                let iqm = rlstats::iqm(&at).map_err(|e| stats_err("IQM", e))?;
                md.push_str(&format!(" {} / {:.0} % |", pct_ci(&bootstrap_mean(&at, settings.bootstrap_seed)?), 100.0 * iqm));
            }
            md.push('\n');
            ends.push_str(&format!("| {map} | {} | {n} |{}\n", arm.label, ends_cells(&these, settings)?));
        }
    }
    md.push('\n');
    md.push_str(&ends);
    md.push_str(&ends_footnote(settings));
    Ok(md)
}

/// The columns of a "How runs end" table after its leading ones (stuck, each end state, the
/// Kaplan–Meier median, the median wall time), as `| … |` cells.
pub fn ends_header(settings: &Settings) -> String {
    let mut h = String::from(" at 0 % at the budget |");
    for s in END_STATES {
        h.push_str(&format!(" {} |", end_state_label(s)));
    }
    h.push_str(&format!(" median first mark ≥ {:.0} % (KM) | median wall time |", 100.0 * settings.solve_threshold));
    h
}

/// The separator cells under [`ends_header`].
pub fn ends_separator() -> String {
    format!("---|{}---|---|", "---|".repeat(END_STATES.len()))
}

/// One arm's cells under [`ends_header`]: the runs at 0 % at the last mark and each end state, as
/// counts with Wilson 95 % CIs, the Kaplan–Meier median of the first mark at the solve threshold,
/// and the median wall time.
pub fn ends_cells(these: &[&MarkedRun], settings: &Settings) -> Result<String> {
    let n = these.len();
    let wilson = |k: usize| -> Result<String> {
        let ci = rlstats::wilson_interval(k, n, 0.95).map_err(|e| stats_err("Wilson", e))?;
        Ok(format!("{k} / {n} ({:.0} %, {:.0}–{:.0})", 100.0 * ci.point, 100.0 * ci.lo, 100.0 * ci.hi))
    };
    let last = settings.marks.last().copied().unwrap_or(settings.budget);
    let stuck = these.iter().filter(|r| r.success.get(&last).is_some_and(|&s| s == 0.0)).count();
    let mut cells = format!(" {} |", wilson(stuck)?);
    for state in END_STATES {
        let k = these.iter().filter(|r| r.end_state == Some(state)).count();
        cells.push_str(&format!(" {} |", wilson(k)?));
    }
    let km = kaplan_meier(these, settings)?;
    let median = km.iter().find(|p| p.1 >= 0.5).map_or("not reached".to_string(), |p| format!("{}k", p.0 as u64 / 1000));
    let walls: Vec<f64> = these.iter().map(|r| r.wall_seconds).collect();
    let wall = rlstats::median(&walls).map_err(|e| stats_err("wall time", e))?;
    cells.push_str(&format!(" {median} | {wall:.0} s |"));
    Ok(cells)
}

/// What the columns of [`ends_header`] mean.
pub fn ends_footnote(settings: &Settings) -> String {
    format!(
        "\nAt 0 %: deterministic success 0 at the last mark. End states from each run's last {} training episodes \
         (`EndStateRule::default()`); Wilson 95 % CIs. Kaplan–Meier: the first mark at which a run's success is ≥ {:.0} %, \
         censored at {}k env steps.\n",
        EndStateRule::default().window,
        100.0 * settings.solve_threshold,
        settings.budget / 1000
    )
}

/// The Kaplan–Meier fraction of `runs` at ≥ the solve threshold by each mark: (mark, fraction).
fn kaplan_meier(runs: &[&MarkedRun], settings: &Settings) -> Result<Vec<(f64, f64)>> {
    let obs: Vec<Observation> = runs
        .iter()
        .map(|r| match r.first_mark_at(settings.solve_threshold) {
            Some(m) => Observation::solved_at(m as f64),
            None => Observation::censored_at(settings.budget as f64),
        })
        .collect();
    Ok(rlstats::kaplan_meier(&obs).map_err(|e| stats_err("Kaplan–Meier", e))?.iter().map(|p| (p.time, p.fraction_solved)).collect())
}

/// The Kaplan–Meier curve of `runs` as a step line from 0 to the budget, for plotting.
pub fn kaplan_meier_steps(runs: &[&MarkedRun], settings: &Settings) -> Result<Points> {
    let mut steps = vec![(0.0, 0.0)];
    let mut last = 0.0;
    for (t, f) in kaplan_meier(runs, settings)? {
        steps.push((t, last));
        steps.push((t, f));
        last = f;
    }
    steps.push((settings.budget as f64, last));
    Ok(steps)
}

/// Two rows of panels, one per map: the mean success against env steps with its 95 % bootstrap
/// band, and the Kaplan–Meier fraction of runs at ≥ the solve threshold.
pub fn panels(runs: &[MarkedRun], arms: &[Arm], settings: &Settings) -> Result<Vec<LineChart>> {
    let mut curves = Vec::new();
    let mut km = Vec::new();
    for map in MAPS {
        let mut chart =
            LineChart::new(format!("{map}: deterministic success"), "env steps", "success (100 fixed resets)").y_range(0.0, 1.05);
        let mut km_chart = LineChart::new(
            format!("{map}: runs at ≥ {:.0} %", 100.0 * settings.solve_threshold),
            "env steps",
            "fraction of runs (Kaplan–Meier)",
        )
        .y_range(0.0, 1.05);
        let mut any = false;
        for arm in arms.iter().filter(|a| a.maps.contains(&map)) {
            let these = arm_of(runs, arm.label, map);
            if these.is_empty() {
                continue;
            }
            any = true;
            let points: Vec<Points> = these.iter().map(|r| r.success.iter().map(|(&m, &s)| (m as f64, s)).collect()).collect();
            let (mean, band) = figures::mean_and_ci_band(&points, settings.bootstrap_seed);
            chart = chart.series(Series { label: format!("{} ({} runs)", arm.label, these.len()), points: mean, band: Some(band) });
            km_chart = km_chart.series(Series::new(arm.label.to_string(), kaplan_meier_steps(&these, settings)?));
        }
        if any {
            curves.push(chart);
            km.push(km_chart);
        }
    }
    curves.extend(km);
    Ok(curves)
}

/// One row per run: arm, map, seed, S, the committed statistic, the success at every mark, the end
/// state, wall time, env steps, and the sha256 of its final policy weights (CSV).
pub fn runs_csv(runs: &[MarkedRun], settings: &Settings) -> Result<String> {
    let mut w = csv::Writer::from_writer(Vec::new());
    let mut header: Vec<String> = ["arm", "map", "seed", "s", "s_committed"].iter().map(|s| s.to_string()).collect();
    header.extend(settings.marks.iter().map(|m| format!("success_{m}")));
    header.extend(["end_state", "wall_seconds", "env_steps", "policy_sha256"].iter().map(|s| s.to_string()));
    let csv_err = |e: csv::Error| Error::Config { file: "runs.csv".into(), message: e.to_string() };
    w.write_record(&header).map_err(csv_err)?;
    for r in runs {
        let mut row = vec![
            r.arm.clone(),
            r.map.clone(),
            r.seed.to_string(),
            format!("{:.4}", r.statistic(&settings.statistic_marks)?),
            format!("{:.4}", r.statistic(&settings.committed_marks)?),
        ];
        row.extend(settings.marks.iter().map(|m| r.success.get(m).map_or(String::new(), |s| format!("{s}"))));
        row.push(r.end_state.map_or("none", end_state_label).to_string());
        row.push(format!("{:.1}", r.wall_seconds));
        row.push(r.env_steps.to_string());
        row.push(r.policy_sha256.clone());
        w.write_record(&row).map_err(csv_err)?;
    }
    let bytes = w.into_inner().map_err(|e| Error::Config { file: "runs.csv".into(), message: e.to_string() })?;
    Ok(String::from_utf8(bytes).expect("CSV of UTF-8 fields"))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn run(arm: &str, map: &str, seed: u64, success: &[(u64, f64)]) -> MarkedRun {
        MarkedRun {
            arm: arm.into(),
            map: map.into(),
            seed,
            success: success.iter().copied().collect(),
            wall_seconds: 10.0 + seed as f64,
            env_steps: 200_000,
            end_state: Some(EndState::Solved),
            policy_sha256: format!("{seed:064}"),
            source: PathBuf::from(format!("/runs/{arm}/{seed}/marks.csv")),
        }
    }

    fn flat(arm: &str, map: &str, seed: u64, s: f64) -> MarkedRun {
        run(arm, map, seed, &Settings::protocol().marks.iter().map(|&m| (m, s)).collect::<Vec<_>>())
    }

    #[test]
    fn the_statistic_averages_its_marks_and_names_a_missing_one() {
        let r = run("S: ER", T1, 1, &[(25_000, 0.2), (50_000, 0.4), (100_000, 0.6), (200_000, 1.0)]);
        assert!((r.statistic(&[25_000, 50_000, 100_000, 200_000]).unwrap() - 0.55).abs() < 1e-12);
        assert!((r.statistic(&[50_000, 100_000, 200_000]).unwrap() - 2.0 / 3.0).abs() < 1e-12);
        let err = r.statistic(&[75_000]).unwrap_err().to_string();
        assert!(err.contains("/runs/S: ER/1/marks.csv") && err.contains("75000"), "{err}");
        assert_eq!(r.first_mark_at(0.5), Some(100_000));
        assert_eq!(r.first_mark_at(1.1), None);
    }

    #[test]
    fn claims_are_decided_with_holm_within_each_family() {
        let mut runs = Vec::new();
        for seed in 0..8 {
            // The oracle beats ER on both maps by a wide margin; every other arm equals ER.
            for map in [T1, T2] {
                runs.push(flat("S: ER", map, seed, 0.1 + 0.01 * seed as f64));
                runs.push(flat("S: oracle", map, seed, 0.9 + 0.01 * seed as f64));
                runs.push(flat("S: frozen MN", map, seed, 0.1 + 0.01 * seed as f64 + 0.005));
                runs.push(flat("S: fine-tuned MN", map, seed, 0.02 + 0.001 * seed as f64));
                // Issue 27's arm matches the oracle.
                runs.push(flat("S: cost-to-go", map, seed, 0.9 + 0.01 * seed as f64));
            }
        }
        let out = decide_claims(&runs, &Settings::protocol()).unwrap();
        assert_eq!(out.len(), 20);
        let get = |id: &str| out.iter().find(|o| o.claim.id == id).unwrap();
        // Complete separation of 8 against 8: exact one-sided p = 1 / C(16, 8) = 1/12870; Holm over 8 tests.
        let v2a = get("V2a");
        assert!((v2a.s.p - 1.0 / 12870.0).abs() < 1e-12, "{v2a:?}");
        assert_eq!(v2a.s.verdict, Verdict::Supported);
        assert!((v2a.s.p_holm - 8.0 / 12870.0).abs() < 1e-12, "{v2a:?}");
        assert_eq!(get("V2b").s.verdict, Verdict::Supported);
        // The E arms have no runs: p = 1, not supported, and counted in Holm.
        let v6a = get("V6a");
        assert_eq!((v6a.n, v6a.s.p, v6a.s.verdict), ((0, 0), 1.0, Verdict::NotSupported));
        // The fine-tuned MN sits below every frozen-MN run: V3 is contradicted.
        assert_eq!(get("V3a").s.verdict, Verdict::Contradicted);
        assert!(!get("V1a").flagged());
        // R needs V2: the frozen MN recovers 0.005 of the oracle's 0.8.
        let rec = recovery_ratios(&runs, &out, &Settings::protocol()).unwrap();
        assert_eq!(rec.len(), 4);
        let r = rec[0].recovery.as_ref().unwrap();
        assert_eq!(rec[0].arm, "S: frozen MN");
        assert!((r.interval.point - 0.005 / 0.8).abs() < 1e-9, "{r:?}");
        let md = verdicts_markdown(&out, &rec, &Settings::protocol(), 3);
        assert!(md.contains("Not final: 3 runs") && md.contains("| V2a | primary | t_map_1_v2 |"), "{md}");
        // Issue 27's family of 4 is corrected on its own: it leaves V2a's Holm p as it was.
        let w1a = get("W1a");
        assert_eq!(w1a.s.verdict, Verdict::Supported);
        assert!((w1a.s.p_holm - 4.0 / 12870.0).abs() < 1e-12, "{w1a:?}");
        assert_eq!(get("W2b").s.verdict, Verdict::Supported);
        assert!(md.contains("| W1a | issue 27 |"), "{md}");
        // The exploratory R is reported for every potential; the cost-to-go recovers all of the gain.
        let exploratory = exploratory_recovery_ratios(&runs, &Settings::protocol()).unwrap();
        assert_eq!(exploratory.len(), 8);
        let ctg = exploratory.iter().find(|r| r.arm == "S: cost-to-go" && r.map == T2).unwrap();
        assert!((ctg.recovery.as_ref().unwrap().interval.point - 1.0).abs() < 1e-9, "{ctg:?}");
        let random = exploratory.iter().find(|r| r.arm == "S: random MN").unwrap();
        assert!(random.recovery.is_none() && random.note.as_deref() == Some("no runs"));
        assert!(exploratory_recovery_markdown(&exploratory).contains("| t_map_2_v2 | S: cost-to-go | 1.00 |"));
    }

    #[test]
    fn the_dynamic_map_shares_the_labels_but_not_the_runs_of_the_t_maps() {
        let settings = Settings::protocol();
        let mut runs = Vec::new();
        for seed in 0..8 {
            let x = 0.01 * seed as f64;
            // On the T-MAPs every arm ties; on the dynamic map the oracle and the cost-to-go win.
            for map in [T1, T2] {
                for arm in ["S: ER", "S: oracle", "S: frozen MN", "S: cost-to-go"] {
                    runs.push(flat(arm, map, seed, 0.5 + x));
                }
            }
            runs.push(flat("S: ER", DYNAMIC, seed, 0.1 + x));
            runs.push(flat("S: oracle", DYNAMIC, seed, 0.9 + x));
            runs.push(flat("S: frozen MN", DYNAMIC, seed, 0.1 + x + 0.001));
            runs.push(flat("S: fine-tuned MN", DYNAMIC, seed, 0.5 + x));
            runs.push(flat("S: cost-to-go", DYNAMIC, seed, 0.9 + x));
        }
        let out = decide_claims(&runs, &settings).unwrap();
        let get = |id: &str| out.iter().find(|o| o.claim.id == id).unwrap();
        // Complete separation of 8 against 8 in a family of 4: Holm p = 4 / 12870.
        for id in ["D1", "D2", "D3", "D4"] {
            let d = get(id);
            assert_eq!((d.n, d.s.verdict), ((8, 8), Verdict::Supported), "{d:?}");
            assert!(d.s.p_holm <= 4.0 / 12870.0 + 1e-12, "{d:?}");
        }
        // The T-MAPs' claims see only their own runs.
        assert_eq!(get("W1b").s.verdict, Verdict::NotSupported);
        assert!((get("W1b").s.means.0 - get("W1b").s.means.1).abs() < 1e-12);
        // One row per arm and map: the dynamic arms appear once, under their own map.
        let arms: Vec<Arm> = ARMS_WITH_EXTENSIONS.iter().chain(&DYNAMIC_ARMS).copied().collect();
        let md = arms_markdown(&runs, &arms, &settings).unwrap();
        assert_eq!(md.matches("| dynamic_map_v2 | S: ER | 8 |").count(), 2, "{md}");
        assert_eq!(md.matches("| t_map_1_v2 | S: ER | 8 |").count(), 2, "{md}");
        assert_eq!(panels(&runs, &arms, &settings).unwrap().len(), 6);
        // The dynamic map's exploratory R: the frozen MN, the fine-tuned MN and the cost-to-go.
        let r = exploratory_recovery_ratios(&runs, &settings).unwrap();
        let dynamic: Vec<&RecoveryRow> = r.iter().filter(|r| r.map == DYNAMIC).collect();
        assert_eq!(dynamic.iter().map(|r| r.arm).collect::<Vec<_>>(), ["S: frozen MN", "S: fine-tuned MN", "S: cost-to-go"]);
        let half = dynamic[1].recovery.as_ref().unwrap().interval.point;
        assert!((half - 0.5).abs() < 1e-9, "{half}");
        let tied = r.iter().find(|r| r.map == T1).unwrap();
        assert!(tied.note.as_deref().unwrap().starts_with("not defined: the oracle's mean S (53.5 %)"), "{tied:?}");
        assert_eq!(DYNAMIC_ARMS.iter().map(|a| a.label).filter(|l| ARMS_WITH_EXTENSIONS.iter().any(|a| a.label == *l)).count(), 5);
    }

    #[test]
    fn recovery_is_not_reported_where_the_oracle_is_not_supported() {
        let runs: Vec<MarkedRun> = (0..6)
            .flat_map(|seed| {
                let s = 0.5 + 0.01 * seed as f64;
                [flat("S: ER", T1, seed, s), flat("S: oracle", T1, seed, s), flat("S: frozen MN", T1, seed, s)]
            })
            .collect();
        let out = decide_claims(&runs, &Settings::protocol()).unwrap();
        let rec = recovery_ratios(&runs, &out, &Settings::protocol()).unwrap();
        assert!(rec[0].recovery.is_none() && rec[0].note.as_deref().unwrap().contains("V2a is not supported"), "{rec:?}");
        assert!(rec[2].note.as_deref().unwrap().contains("no runs") || rec[2].note.as_deref().unwrap().contains("V2b"), "{rec:?}");
    }

    #[test]
    fn the_arm_table_counts_stuck_runs_and_the_km_median() {
        let settings = Settings::protocol();
        let mut runs = vec![
            run("S: ER", T1, 1, &settings.marks.iter().map(|&m| (m, 0.0)).collect::<Vec<_>>()),
            run("S: ER", T1, 2, &settings.marks.iter().map(|&m| (m, if m >= 50_000 { 0.95 } else { 0.3 })).collect::<Vec<_>>()),
            run("S: ER", T1, 3, &settings.marks.iter().map(|&m| (m, if m >= 100_000 { 0.92 } else { 0.0 })).collect::<Vec<_>>()),
        ];
        runs[0].end_state = Some(EndState::SurvivesWithoutArriving);
        let md = arms_markdown(&runs, &ARMS, &settings).unwrap();
        // 1 of 3 stuck: Wilson [0.0615, 0.7923]; the KM curve reaches 2/3 at 100k, so its median is 100k.
        assert!(md.contains("| t_map_1_v2 | S: ER | 3 | 1 / 3 (33 %, 6–79) |"), "{md}");
        assert!(md.contains("| 100k | 12 s |"), "{md}");
        let panels = panels(&runs, &ARMS, &settings).unwrap();
        assert_eq!(panels.len(), 2);
    }

    #[test]
    fn a_ledger_round_trips_merges_without_duplicates_and_rejects_a_run_that_does_not_reproduce() {
        let settings = Settings::protocol();
        let mut runs = vec![flat("S: ER", T1, 1, 0.5), flat("S: oracle", T2, 2, 1.0)];
        runs[1].end_state = None;
        runs[1].success.remove(&200_000);
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("runs.csv");
        // A run without its 200k mark has no S: only complete rows go into a ledger.
        assert!(runs_csv(&runs, &settings).is_err());
        runs[1].success.insert(200_000, 1.0);
        std::fs::write(&path, runs_csv(&runs, &settings).unwrap()).unwrap();
        let back = read_ledger(&path, &settings).unwrap();
        assert_eq!(back.len(), 2);
        for (a, b) in runs.iter().zip(&back) {
            assert_eq!(
                (&a.arm, &a.map, a.seed, &a.success, a.wall_seconds, a.env_steps, a.end_state),
                (&b.arm, &b.map, b.seed, &b.success, b.wall_seconds, b.env_steps, b.end_state)
            );
            assert_eq!((&a.policy_sha256, &b.source), (&b.policy_sha256, &path));
        }
        // A local run that equals its ledger row counts once; a ledger-only row is added.
        let merged = merge_ledger(vec![runs[0].clone()], &back).unwrap();
        assert_eq!(merged.len(), 2);
        // Whichever runs are local, the config's run order comes back.
        let order = vec![(runs[1].map.clone(), runs[1].seed), (runs[0].map.clone(), runs[0].seed)];
        for local in [vec![], vec![runs[0].clone()], vec![runs[1].clone()], runs.clone()] {
            let mut merged = merge_ledger(local, &back).unwrap();
            in_run_order(&mut merged, &order);
            let got: Vec<(&str, u64)> = merged.iter().map(|r| (r.map.as_str(), r.seed)).collect();
            assert_eq!(got, order.iter().map(|(m, s)| (m.as_str(), *s)).collect::<Vec<_>>());
        }
        // A local run that does not reproduce its row is an error naming the ledger and the run.
        let mut other = runs[0].clone();
        other.policy_sha256 = format!("{:064}", 7);
        let err = merge_ledger(vec![other], &back).unwrap_err().to_string();
        assert!(err.contains("runs.csv") && err.contains("S: ER on t_map_1_v2 seed 1") && err.contains("does not reproduce"), "{err}");
        // A corrupt field names the file, the row and the field.
        let text = std::fs::read_to_string(&path).unwrap().replace("S: oracle", "S: best");
        std::fs::write(&path, text).unwrap();
        let err = read_ledger(&path, &settings).unwrap_err().to_string();
        assert!(err.contains("runs.csv") && err.contains("row 2") && err.contains("`arm`"), "{err}");
        std::fs::write(&path, "arm,map\n").unwrap();
        assert!(read_ledger(&path, &settings).unwrap_err().to_string().contains("no column `seed`"));
    }

    #[test]
    fn a_bad_marks_csv_names_the_file_and_the_field() {
        let dir = tempfile::tempdir().unwrap();
        std::fs::write(dir.path().join("marks.csv"), "mark,env_steps,episodes,success_rate\n25000,26624,10,1.5\n").unwrap();
        let err = read_marks(dir.path()).unwrap_err().to_string();
        assert!(err.contains("marks.csv") && err.contains("success_rate"), "{err}");
        std::fs::write(dir.path().join("marks.csv"), "mark,success_rate\nx,0.5\n").unwrap();
        assert!(read_marks(dir.path()).unwrap_err().to_string().contains("row 1"));
        std::fs::write(dir.path().join("marks.csv"), "mark,env_steps,success_rate\n25000,26624,0.5\n50000,51200,1\n").unwrap();
        assert_eq!(read_marks(dir.path()).unwrap(), [(25_000, 0.5), (50_000, 1.0)].into_iter().collect());
    }

    #[test]
    fn a_ledger_written_back_keeps_its_row_order_and_appends_new_rows() {
        let ledger = vec![run("B", "m", 2, &[]), run("A", "m", 1, &[]), run("B", "m", 1, &[])];
        // The analysis lists its runs in config order, with one run the ledger lacks in between.
        let mut runs =
            vec![run("A", "m", 1, &[]), run("A", "m", 9, &[]), run("B", "m", 1, &[]), run("B", "m", 2, &[]), run("C", "m", 0, &[])];
        in_ledger_order(&mut runs, &ledger);
        let keys: Vec<(&str, u64)> = runs.iter().map(|r| (r.arm.as_str(), r.seed)).collect();
        assert_eq!(keys, [("B", 2), ("A", 1), ("B", 1), ("A", 9), ("C", 0)]);
    }
}
