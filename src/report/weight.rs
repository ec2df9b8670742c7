//! The shaping weight as a factor (protocol v4, issue 37): arms read from their experiment configs,
//! each one potential at one weight on one map set, their tables and figures, and the pilots'
//! choices by the rules registered in docs/PROTOCOL.md ("Protocol v4, part 1").
//!
//! Runs are v3's [`MarkedRun`]s (the same marks, S and ledger format), so a v4 ledger is read and
//! merged by [`crate::report::ceiling`]'s functions.

use std::fmt::Write as _;
use std::path::Path;

use shaping::{PotentialUnits, RewardKind};

use crate::config::{map_label, ExperimentConfig};
use crate::error::{Error, Result};
use crate::report::ceiling::{bootstrap_mean, pct_ci, MarkedRun, Settings};
use crate::report::figures::{self, LineChart, Points, Series};

/// Which potential an arm shapes with (the random MN is the control for scale without information).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum PotentialArm {
    /// ER alone: no potential.
    None,
    /// The privileged geodesic oracle.
    Oracle,
    /// The learned cost-to-go.
    CostToGo,
    /// The pre-trained MN, never updated.
    FrozenMn,
    /// The pre-trained MN, fine-tuned online by Algorithm 2.
    FineTunedMn,
    /// An MN with random weights, never updated.
    RandomMn,
}

impl PotentialArm {
    /// Every potential, in the tables' order.
    pub const ALL: [PotentialArm; 6] = [
        PotentialArm::None,
        PotentialArm::Oracle,
        PotentialArm::CostToGo,
        PotentialArm::FrozenMn,
        PotentialArm::FineTunedMn,
        PotentialArm::RandomMn,
    ];

    /// The key a config's name carries (`…_oracle_w1`, `…_er`).
    pub fn key(self) -> &'static str {
        match self {
            PotentialArm::None => "er",
            PotentialArm::Oracle => "oracle",
            PotentialArm::CostToGo => "cost_to_go",
            PotentialArm::FrozenMn => "frozen_mn",
            PotentialArm::FineTunedMn => "fine_tuned_mn",
            PotentialArm::RandomMn => "random_mn",
        }
    }

    /// How the tables name it.
    pub fn label(self) -> &'static str {
        match self {
            PotentialArm::None => "ER",
            PotentialArm::Oracle => "oracle",
            PotentialArm::CostToGo => "cost-to-go",
            PotentialArm::FrozenMn => "frozen MN",
            PotentialArm::FineTunedMn => "fine-tuned MN",
            PotentialArm::RandomMn => "random MN",
        }
    }

    /// The reward kind its configs must use.
    fn method(self) -> RewardKind {
        match self {
            PotentialArm::None => RewardKind::Er,
            PotentialArm::Oracle => RewardKind::ErOracle,
            PotentialArm::CostToGo => RewardKind::ErCostToGo,
            PotentialArm::FrozenMn | PotentialArm::FineTunedMn | PotentialArm::RandomMn => RewardKind::ErMnr,
        }
    }
}

/// The shaping weight of an arm.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Weight {
    /// No potential (ER).
    None,
    /// The paper's form: `potential_scale` on φ as its source gives it.
    Paper(f32),
    /// w per metre of potential (`potential_units: Metres`, w = potential_scale / euclidean_scale).
    PerMetre(f32),
}

impl Weight {
    /// "–", "paper" (or "paper ×k" at another scale), "w 0.25".
    pub fn label(self) -> String {
        match self {
            Weight::None => "–".into(),
            Weight::Paper(100.0) => "paper".into(),
            Weight::Paper(scale) => format!("paper ×{}", scale / 100.0),
            Weight::PerMetre(w) => format!("w {w}"),
        }
    }
}

/// One arm of a weight study: a potential at a weight on a map set, from one experiment config.
#[derive(Clone, Debug)]
pub struct WeightArm {
    /// "oracle w 1", "frozen MN paper", "ER": the ledger's arm label (shared across map sets).
    pub label: String,
    /// The potential.
    pub potential: PotentialArm,
    /// The weight.
    pub weight: Weight,
    /// "trap_v1" (or another `trap_vN`) when every map is one of that family, else the map labels joined by "+".
    pub map_set: String,
    /// The config's maps, by label.
    pub maps: Vec<String>,
    /// The config.
    pub config: ExperimentConfig,
}

impl WeightArm {
    /// The arm of `config` (read from `path`): its name ends in `_{potential}` or
    /// `_{potential}_{weight}`, and the name must agree with what the config does (method, MN
    /// checkpoint and fine-tuning, weight), or the error names the file.
    pub fn from_config(path: &Path, config: ExperimentConfig) -> Result<WeightArm> {
        let bad = |message: String| Error::Config { file: path.display().to_string(), message };
        let name = config.name.clone();
        // The longest key that the name contains as `_key` followed by the end or `_`.
        let potential = PotentialArm::ALL
            .into_iter()
            .filter(|p| {
                let key = format!("_{}", p.key());
                name.ends_with(&key) || name.contains(&format!("{key}_"))
            })
            .max_by_key(|p| p.key().len())
            .ok_or_else(|| bad(format!("name `{name}` names no potential (…_er, …_oracle_w1, …_frozen_mn_paper, …)")))?;
        if config.methods != [potential.method()] {
            return Err(bad(format!("`methods` must be [{:?}] for a {} arm", potential.method(), potential.label())));
        }
        let mn = &config.train.mn;
        let frozen = mn.update_every >= 1_000_000;
        let random = mn.checkpoint.to_string_lossy().contains("pretrain_random");
        let consistent = match potential {
            PotentialArm::FrozenMn => frozen && !random,
            PotentialArm::FineTunedMn => !frozen && !random,
            PotentialArm::RandomMn => frozen && random,
            _ => true,
        };
        if !consistent {
            return Err(bad(format!(
                "train.mn (checkpoint {}, update_every {}) is not a {} arm",
                mn.checkpoint.display(),
                mn.update_every,
                potential.label()
            )));
        }
        let reward = &config.train.reward;
        let weight = match (potential, reward.potential_units) {
            (PotentialArm::None, _) => Weight::None,
            (_, PotentialUnits::Source) => Weight::Paper(reward.potential_scale),
            (_, PotentialUnits::Metres) => Weight::PerMetre(reward.potential_scale / reward.euclidean_scale),
        };
        let named = match weight {
            Weight::None => None,
            Weight::Paper(_) => Some("paper".to_string()),
            Weight::PerMetre(w) => Some(format!("w{}", format!("{w}").replace('.', "_"))),
        };
        if let Some(suffix) = &named {
            if !name.ends_with(&format!("_{suffix}")) {
                return Err(bad(format!("name `{name}` must end in `_{suffix}`, the weight its train.reward sets")));
            }
        }
        let maps: Vec<String> = config.maps.iter().map(|m| map_label(m)).collect();
        let map_set = family(&maps).unwrap_or_else(|| maps.join("+"));
        let label = match weight {
            Weight::None => potential.label().to_string(),
            w => format!("{} {}", potential.label(), w.label()),
        };
        Ok(WeightArm { label, potential, weight, map_set, maps, config })
    }

    /// This arm's runs among `runs`.
    pub fn runs<'a>(&self, runs: &'a [MarkedRun]) -> Vec<&'a MarkedRun> {
        runs.iter().filter(|r| r.arm == self.label && self.maps.contains(&r.map)).collect()
    }
}

/// The generated family every one of `maps` belongs to (`trap_v1` for `trap_v1_0`, `trap_v1_1`), if any.
fn family(maps: &[String]) -> Option<String> {
    let families: Vec<&str> = maps
        .iter()
        .map(|m| m.rsplit_once('_').filter(|(f, n)| f.starts_with("trap_v") && n.parse::<u32>().is_ok()).map(|(f, _)| f))
        .collect::<Option<_>>()?;
    families.windows(2).all(|w| w[0] == w[1]).then(|| families[0].to_string())
}

/// Every `*.ron` config in `dir` whose name starts with `prefix`, as arms, in name order.
pub fn load_arms(dir: &Path, prefix: &str) -> Result<Vec<WeightArm>> {
    let io = |e: std::io::Error| Error::Config { file: dir.display().to_string(), message: e.to_string() };
    let mut paths: Vec<_> = std::fs::read_dir(dir)
        .map_err(io)?
        .map(|e| e.map(|e| e.path()))
        .collect::<std::io::Result<Vec<_>>>()
        .map_err(io)?
        .into_iter()
        .filter(|p| {
            p.extension().is_some_and(|e| e == "ron") && p.file_stem().and_then(|s| s.to_str()).is_some_and(|s| s.starts_with(prefix))
        })
        .collect();
    paths.sort();
    if paths.is_empty() {
        return Err(Error::Config { file: dir.display().to_string(), message: format!("no config named {prefix}*.ron") });
    }
    paths.into_iter().map(|p| WeightArm::from_config(&p, ExperimentConfig::load(&p)?)).collect()
}

/// One arm's S on one map set: its runs' S values.
fn arm_s(arm: &WeightArm, runs: &[MarkedRun], settings: &Settings) -> Result<Vec<f64>> {
    arm.runs(runs).iter().map(|r| r.statistic(&settings.statistic_marks)).collect()
}

fn mean(x: &[f64]) -> f64 {
    x.iter().sum::<f64>() / x.len() as f64
}

/// The map sets of `arms`, in first-seen order.
pub fn map_sets(arms: &[WeightArm]) -> Vec<String> {
    let mut sets: Vec<String> = Vec::new();
    for a in arms {
        if !sets.contains(&a.map_set) {
            sets.push(a.map_set.clone());
        }
    }
    sets
}

/// Arms in the tables' order: by potential, then the paper's form, then by weight.
fn ordered<'a>(arms: &'a [WeightArm], map_set: &str) -> Vec<&'a WeightArm> {
    let mut these: Vec<&WeightArm> = arms.iter().filter(|a| a.map_set == map_set).collect();
    let key = |a: &WeightArm| match a.weight {
        Weight::None => (0, 0.0),
        Weight::Paper(s) => (1, s),
        Weight::PerMetre(w) => (2, w),
    };
    these.sort_by(|a, b| a.potential.cmp(&b.potential).then(key(a).0.cmp(&key(b).0)).then(key(a).1.total_cmp(&key(b).1)));
    these
}

/// Per map set: each arm's runs, mean S with its 95 % bootstrap CI, the mean success at every mark
/// (success against env steps, per weight), and the runs at 0 % at the budget (Markdown).
pub fn arms_markdown(runs: &[MarkedRun], arms: &[WeightArm], settings: &Settings) -> Result<String> {
    let mut md = String::new();
    for set in map_sets(arms) {
        let _ =
            write!(md, "\n**{set}**: mean deterministic success at each mark (env steps)\n\n| potential | weight | runs | S [95 % CI] |");
        for m in &settings.marks {
            let _ = write!(md, " {}k |", m / 1000);
        }
        let _ = writeln!(md, " at 0 % at {}k |\n|---|---|---|---|{}---|", settings.budget / 1000, "---|".repeat(settings.marks.len()));
        for arm in ordered(arms, &set) {
            let these = arm.runs(runs);
            if these.is_empty() {
                let _ = writeln!(
                    md,
                    "| {} | {} | 0 | – |{} – |",
                    arm.potential.label(),
                    arm.weight.label(),
                    " – |".repeat(settings.marks.len())
                );
                continue;
            }
            let s = arm_s(arm, runs, settings)?;
            let _ = write!(
                md,
                "| {} | {} | {} | {} |",
                arm.potential.label(),
                arm.weight.label(),
                these.len(),
                pct_ci(&bootstrap_mean(&s, settings.bootstrap_seed)?)
            );
            for m in &settings.marks {
                let at: Vec<f64> = these.iter().filter_map(|r| r.success.get(m).copied()).collect();
                if at.len() == these.len() {
                    let _ = write!(md, " {:.0} % |", 100.0 * mean(&at));
                } else {
                    md.push_str(" – |");
                }
            }
            let last = settings.marks.last().copied().unwrap_or(settings.budget);
            let stuck = these.iter().filter(|r| r.success.get(&last).is_some_and(|&s| s == 0.0)).count();
            let _ = writeln!(md, " {stuck} / {} |", these.len());
        }
    }
    Ok(md)
}

/// A potential's best weight by the pilots' rule: the per-metre weight with the highest mean S over
/// all its runs (the map sets pooled); a weight within `tie` of the best that is smaller wins.
#[derive(Clone, Debug, PartialEq)]
pub struct BestWeight {
    /// The potential.
    pub potential: PotentialArm,
    /// Each per-metre weight with its pooled mean S and runs, ascending in w.
    pub candidates: Vec<(f32, f64, usize)>,
    /// The chosen w (`None` when no per-metre arm has runs).
    pub best: Option<f32>,
}

/// [`BestWeight`] for every potential with per-metre arms, by the rule of docs/PROTOCOL.md.
pub fn best_weights(runs: &[MarkedRun], arms: &[WeightArm], settings: &Settings, tie: f64) -> Result<Vec<BestWeight>> {
    let mut out = Vec::new();
    for potential in PotentialArm::ALL.into_iter().filter(|&p| p != PotentialArm::None) {
        let mut weights: Vec<f32> = arms
            .iter()
            .filter(|a| a.potential == potential)
            .filter_map(|a| if let Weight::PerMetre(w) = a.weight { Some(w) } else { None })
            .collect();
        weights.sort_by(f32::total_cmp);
        weights.dedup();
        if weights.is_empty() {
            continue;
        }
        let mut candidates = Vec::new();
        for w in weights {
            let mut s = Vec::new();
            for arm in arms.iter().filter(|a| a.potential == potential && a.weight == Weight::PerMetre(w)) {
                s.extend(arm_s(arm, runs, settings)?);
            }
            if !s.is_empty() {
                candidates.push((w, mean(&s), s.len()));
            }
        }
        let top = candidates.iter().map(|c| c.1).fold(f64::NEG_INFINITY, f64::max);
        // Ascending in w, so the first within the tie is the smallest such weight.
        let best = candidates.iter().find(|c| c.1 >= top - tie).map(|c| c.0);
        out.push(BestWeight { potential, candidates, best });
    }
    Ok(out)
}

/// The best weights as a table, with the rule.
pub fn best_weights_markdown(best: &[BestWeight], tie: f64) -> String {
    let mut md = format!(
        "\n**Each potential's best weight** (the rule of docs/PROTOCOL.md, \"Protocol v4, part 1\": the highest mean S over \
         the map sets pooled; within {tie} of it the smaller w wins)\n\n| potential | mean S per weight (runs) | best w |\n|---|---|---|\n"
    );
    for b in best {
        let cells: Vec<String> = b.candidates.iter().map(|(w, s, n)| format!("w {w}: {:.1} % ({n})", 100.0 * s)).collect();
        let best = b.best.map_or("–".to_string(), |w| w.to_string());
        let _ = writeln!(md, "| {} | {} | {best} |", b.potential.label(), cells.join(", "));
    }
    md
}

/// The headroom of `map_set`: the mean S of the oracle at its best weight minus ER's, or `None`
/// when either has no runs there.
pub fn headroom(runs: &[MarkedRun], arms: &[WeightArm], settings: &Settings, map_set: &str, best: &[BestWeight]) -> Result<Option<f64>> {
    let Some(w) = best.iter().find(|b| b.potential == PotentialArm::Oracle).and_then(|b| b.best) else { return Ok(None) };
    let find = |p: PotentialArm, weight: Weight| arms.iter().find(|a| a.map_set == map_set && a.potential == p && a.weight == weight);
    let (Some(oracle), Some(er)) = (find(PotentialArm::Oracle, Weight::PerMetre(w)), find(PotentialArm::None, Weight::None)) else {
        return Ok(None);
    };
    let (o, e) = (arm_s(oracle, runs, settings)?, arm_s(er, runs, settings)?);
    Ok((!o.is_empty() && !e.is_empty()).then(|| mean(&o) - mean(&e)))
}

/// One panel per map set and potential: the mean success against env steps of each of its
/// weights, with ER's curve beside them and a 95 % bootstrap band.
pub fn panels(runs: &[MarkedRun], arms: &[WeightArm], settings: &Settings, map_set: &str) -> Vec<LineChart> {
    let curve = |arm: &WeightArm| -> Option<Series> {
        let these = arm.runs(runs);
        if these.is_empty() {
            return None;
        }
        let points: Vec<Points> = these.iter().map(|r| r.success.iter().map(|(&m, &s)| (m as f64, s)).collect()).collect();
        let (mean, band) = figures::mean_and_ci_band(&points, settings.bootstrap_seed);
        Some(Series { label: format!("{} ({} runs)", arm.weight.label(), these.len()), points: mean, band: Some(band) })
    };
    let er = arms.iter().find(|a| a.map_set == map_set && a.potential == PotentialArm::None);
    let mut charts = Vec::new();
    for potential in PotentialArm::ALL.into_iter().filter(|&p| p != PotentialArm::None) {
        let these: Vec<&WeightArm> = ordered(arms, map_set).into_iter().filter(|a| a.potential == potential).collect();
        if these.is_empty() {
            continue;
        }
        let mut chart = LineChart::new(format!("{map_set}: {} by weight", potential.label()), "env steps", "success (100 fixed resets)")
            .y_range(0.0, 1.05);
        if let Some(mut s) = er.and_then(&curve) {
            s.label = format!("ER {}", s.label.trim_start_matches("– "));
            chart = chart.series(s);
        }
        for arm in these {
            if let Some(s) = curve(arm) {
                chart = chart.series(s);
            }
        }
        charts.push(chart);
    }
    charts
}
