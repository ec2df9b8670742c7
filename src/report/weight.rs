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
    /// The family (`trap_v1`, `pocket_v1`) when every map is one of it, else the map labels joined by "+".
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

/// The family every one of `maps` belongs to (`trap_v1` for `trap_v1_0`, `trap_v1_1`; `pocket_v1` for
/// `pocket_v1_0`, …), if any: a family is named `STEM_vK` and its maps `STEM_vK_I`, so `t_map_2_v2` is a map.
fn family(maps: &[String]) -> Option<String> {
    let is_family =
        |f: &str| f.rsplit_once("_v").is_some_and(|(stem, k)| !stem.is_empty() && !k.is_empty() && k.bytes().all(|b| b.is_ascii_digit()));
    let families: Vec<&str> = maps
        .iter()
        .map(|m| m.rsplit_once('_').filter(|(f, n)| is_family(f) && n.parse::<u32>().is_ok()).map(|(f, _)| f))
        .collect::<Option<_>>()?;
    families.windows(2).all(|w| w[0] == w[1]).then(|| families[0].to_string())
}

/// Every `*.ron` config in `dir` whose name starts with `prefix`, as arms, in name order.
pub fn load_arms(dir: &Path, prefix: &str) -> Result<Vec<WeightArm>> {
    config_paths(dir, prefix)?.into_iter().map(|p| WeightArm::from_config(&p, ExperimentConfig::load(&p)?)).collect()
}

/// The `*.ron` files in `dir` whose names start with `prefix`, in name order; an error if none.
pub(crate) fn config_paths(dir: &Path, prefix: &str) -> Result<Vec<std::path::PathBuf>> {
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
    Ok(paths)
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

/// How each arm's runs end, per map set: runs stuck at 0 %, end states (Wilson CIs), the
/// Kaplan–Meier median of the first mark at the solve threshold and the median wall time, as v3
/// reports them (`report::ceiling::ends_cells`).
pub fn ends_markdown(runs: &[MarkedRun], arms: &[WeightArm], settings: &Settings) -> Result<String> {
    use crate::report::ceiling::{ends_cells, ends_footnote, ends_header, ends_separator};
    let mut md = format!(
        "\n**How runs end**\n\n| map set | potential | weight | runs |{}\n|---|---|---|---|{}\n",
        ends_header(settings),
        ends_separator()
    );
    for set in map_sets(arms) {
        for arm in ordered(arms, &set) {
            let these = arm.runs(runs);
            if these.is_empty() {
                continue;
            }
            let _ = writeln!(
                md,
                "| {set} | {} | {} | {} |{}",
                arm.potential.label(),
                arm.weight.label(),
                these.len(),
                ends_cells(&these, settings)?
            );
        }
    }
    md.push_str(&ends_footnote(settings));
    Ok(md)
}

/// Exploratory, without a verdict (PROTOCOL.md, v4 part 2): each arm at its weight against the
/// earlier protocol's arm of the same potential at the paper's weight on the same map (`earlier`:
/// v3's ledger rows, labelled `S: <potential>`), as P(A > B) with its 95 % bootstrap CI.
pub fn against_paper_markdown(runs: &[MarkedRun], arms: &[WeightArm], earlier: &[MarkedRun], settings: &Settings) -> Result<String> {
    let mut md = String::from(
        "\n**Against the paper's weight** (exploratory, no verdict): each arm here against v3's arm of the same potential \
         at the paper's weight on the same map (v3's seeds, learner and marks; another binary). P(A > B) over runs' S, \
         95 % bootstrap CI.\n\n| map | potential | here: weight, runs, mean S | v3: runs, mean S | P(here > v3) [95 % CI] |\n|---|---|---|---|---|\n",
    );
    for set in map_sets(arms) {
        for arm in ordered(arms, &set) {
            for map in &arm.maps {
                let label = format!("S: {}", arm.potential.label());
                let x: Vec<f64> = arm
                    .runs(runs)
                    .iter()
                    .filter(|r| &r.map == map)
                    .map(|r| r.statistic(&settings.statistic_marks))
                    .collect::<Result<_>>()?;
                let y: Vec<f64> = earlier
                    .iter()
                    .filter(|r| r.arm == label && &r.map == map)
                    .map(|r| r.statistic(&settings.statistic_marks))
                    .collect::<Result<_>>()?;
                if x.is_empty() || y.is_empty() {
                    continue;
                }
                let poi = rlstats::probability_of_improvement_ci(
                    std::slice::from_ref(&x),
                    std::slice::from_ref(&y),
                    crate::report::stats::RESAMPLES,
                    0.95,
                    settings.bootstrap_seed,
                )
                .map_err(|e| crate::report::ceiling::stats_err("P(A > B)", e))?;
                let _ = writeln!(
                    md,
                    "| {map} | {} | {}, {}, {:.1} % | {}, {:.1} % | {:.2} [{:.2}, {:.2}] |",
                    arm.potential.label(),
                    arm.weight.label(),
                    x.len(),
                    100.0 * mean(&x),
                    y.len(),
                    100.0 * mean(&y),
                    poi.point,
                    poi.lo,
                    poi.hi
                );
            }
        }
    }
    Ok(md)
}

/// Kaplan–Meier curves per map set: the fraction of each arm's runs at ≥ the solve threshold
/// against env steps (one panel per map set).
pub fn km_panels(runs: &[MarkedRun], arms: &[WeightArm], settings: &Settings) -> Result<Vec<LineChart>> {
    let mut charts = Vec::new();
    for set in map_sets(arms) {
        let mut chart = LineChart::new(
            format!("{set}: runs at ≥ {:.0} %", 100.0 * settings.solve_threshold),
            "env steps",
            "fraction of runs (Kaplan–Meier)",
        )
        .y_range(0.0, 1.05);
        let mut any = false;
        for arm in ordered(arms, &set) {
            let these = arm.runs(runs);
            if these.is_empty() {
                continue;
            }
            any = true;
            chart = chart.series(Series::new(arm.label.clone(), crate::report::ceiling::kaplan_meier_steps(&these, settings)?));
        }
        if any {
            charts.push(chart);
        }
    }
    Ok(charts)
}

/// A potential's best weight by the pilots' rule: the per-metre weight with the highest mean S over
/// its runs on the map sets where every one of its weights was run (pooled); a weight within `tie`
/// of the best that is smaller wins.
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
        if weights.is_empty() || !arms.iter().any(|a| a.potential == potential && !a.runs(runs).is_empty()) {
            continue;
        }
        // Only the map sets where every weight was piloted count, so that no weight is judged on
        // easier maps than the others (a later pilot of one weight elsewhere does not tilt it).
        let balanced: Vec<String> = map_sets(arms)
            .into_iter()
            .filter(|set| {
                weights
                    .iter()
                    .all(|&w| arms.iter().any(|a| &a.map_set == set && a.potential == potential && a.weight == Weight::PerMetre(w)))
            })
            .collect();
        let mut candidates = Vec::new();
        for w in weights {
            let mut s = Vec::new();
            for arm in arms.iter().filter(|a| a.potential == potential && a.weight == Weight::PerMetre(w) && balanced.contains(&a.map_set))
            {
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
         the map sets pooled where every weight was piloted; within {tie} of it the smaller w wins)\n\n| potential | mean S per weight (runs) | best w |\n|---|---|---|\n"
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
        if these.iter().all(|a| a.runs(runs).is_empty()) {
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

/// One claim of a weight study: on `map_set`, the arm of `better` beats the arm of `worse` (each
/// potential has one arm per map set, at its chosen weight), tested within `family` (Holm).
#[derive(Clone, Debug, PartialEq)]
pub struct WeightClaim {
    /// "A1", "T2", …
    pub id: String,
    /// The Holm family the claim is corrected in.
    pub family: String,
    /// The map set.
    pub map_set: String,
    /// The potential claimed to be ahead.
    pub better: PotentialArm,
    /// The potential it is claimed to beat.
    pub worse: PotentialArm,
}

/// A claim tested: v3's one-sided Mann–Whitney on S, Holm within its family, v3's verdict rule,
/// and the probability of improvement P(better > worse) with its 95 % bootstrap CI.
#[derive(Clone, Debug, PartialEq)]
pub struct WeightClaimOutcome {
    /// The claim.
    pub claim: WeightClaim,
    /// The arms' labels (what the ledger calls them), better first; "–" for an arm not in the study.
    pub labels: (String, String),
    /// Runs of each arm.
    pub n: (usize, usize),
    /// The test, Holm and the verdict.
    pub test: crate::report::ceiling::Test,
    /// P(a run of `better` beats a run of `worse`), ties ½, with its CI (None without runs).
    pub improvement: Option<rlstats::Interval>,
}

fn arm_on<'a>(arms: &'a [WeightArm], map_set: &str, potential: PotentialArm) -> Option<&'a WeightArm> {
    arms.iter().find(|a| a.map_set == map_set && a.potential == potential)
}

/// Every claim tested and decided. An arm without runs gives p = 1 (as in v3), which can only make
/// the family's other claims harder to reject.
pub fn decide_claims(
    runs: &[MarkedRun],
    arms: &[WeightArm],
    claims: &[WeightClaim],
    settings: &Settings,
) -> Result<Vec<WeightClaimOutcome>> {
    use crate::report::ceiling::{decide_family, stats_err, Test};
    use crate::report::claims::Verdict;
    for c in claims {
        for p in [c.better, c.worse] {
            let k = arms.iter().filter(|a| a.map_set == c.map_set && a.potential == p).count();
            if k > 1 {
                return Err(Error::Config {
                    file: c.map_set.clone(),
                    message: format!("claim {} needs one {} arm on {}, and there are {k} (one weight each)", c.id, p.label(), c.map_set),
                });
            }
        }
    }
    let mut out = Vec::new();
    for c in claims {
        let (a, b) = (arm_on(arms, &c.map_set, c.better), arm_on(arms, &c.map_set, c.worse));
        let s = |arm: Option<&WeightArm>| arm.map_or(Ok(Vec::new()), |arm| arm_s(arm, runs, settings));
        let (x, y) = (s(a)?, s(b)?);
        let (p, p_opposite, improvement) = if x.is_empty() || y.is_empty() {
            (1.0, 1.0, None)
        } else {
            let mw = |alt| rlstats::mann_whitney(&x, &y, alt).map(|t| t.p_value).map_err(|e| stats_err(&c.id, e));
            let poi = rlstats::probability_of_improvement_ci(
                std::slice::from_ref(&x),
                std::slice::from_ref(&y),
                crate::report::stats::RESAMPLES,
                0.95,
                settings.bootstrap_seed,
            )
            .map_err(|e| stats_err(&c.id, e))?;
            (mw(rlstats::Alternative::Greater)?, mw(rlstats::Alternative::Less)?, Some(poi))
        };
        let means = (if x.is_empty() { f64::NAN } else { mean(&x) }, if y.is_empty() { f64::NAN } else { mean(&y) });
        let label = |arm: Option<&WeightArm>| arm.map_or("–".to_string(), |a| a.label.clone());
        out.push(WeightClaimOutcome {
            claim: c.clone(),
            labels: (label(a), label(b)),
            n: (x.len(), y.len()),
            test: Test { means, p, p_opposite, p_holm: 1.0, verdict: Verdict::NotSupported },
            improvement,
        });
    }
    let mut families: Vec<String> = claims.iter().map(|c| c.family.clone()).collect();
    families.dedup();
    for family in families {
        let mut tests: Vec<&mut Test> = out.iter_mut().filter(|o| o.claim.family == family).map(|o| &mut o.test).collect();
        decide_family(&mut tests)?;
    }
    Ok(out)
}

/// The claims' table (Markdown).
pub fn claims_markdown(outcomes: &[WeightClaimOutcome]) -> String {
    let mut md = String::from(
        "\n**Claims** (one-sided Mann–Whitney on S, Holm within each family, α = 0.05; P(A > B) with its 95 % bootstrap CI)\n\n\
         | claim | family | map set | A > B | runs | mean S, A / B | P(A > B) | p | Holm p | verdict |\n|---|---|---|---|---|---|---|---|---|---|\n",
    );
    for o in outcomes {
        let poi = o.improvement.map_or("–".to_string(), |i| format!("{:.2} [{:.2}, {:.2}]", i.point, i.lo, i.hi));
        let _ = writeln!(
            md,
            "| {} | {} | {} | {} > {} | {} + {} | {:.1} % / {:.1} % | {poi} | {:.4} | {:.4} | {} |",
            o.claim.id,
            o.claim.family,
            o.claim.map_set,
            o.labels.0,
            o.labels.1,
            o.n.0,
            o.n.1,
            100.0 * o.test.means.0,
            100.0 * o.test.means.1,
            o.test.p,
            o.test.p_holm,
            o.test.verdict.label()
        );
    }
    md
}

/// R = (S_p − S_ER) / (S_oracle − S_ER) on `map_set` for `potential`, against the oracle's arm
/// there (at its chosen weight), with [`rlstats::recovery_ratio_ci`]'s CI and rule; `Err` text when
/// an arm has no runs or the oracle's mean is not above ER's.
pub fn recovery(
    runs: &[MarkedRun],
    arms: &[WeightArm],
    settings: &Settings,
    map_set: &str,
    potential: PotentialArm,
) -> Result<std::result::Result<rlstats::Recovery, String>> {
    let s = |p: PotentialArm| -> Result<Vec<f64>> { arm_on(arms, map_set, p).map_or(Ok(Vec::new()), |a| arm_s(a, runs, settings)) };
    let (shaped, base, ceiling) = (s(potential)?, s(PotentialArm::None)?, s(PotentialArm::Oracle)?);
    if shaped.is_empty() || base.is_empty() || ceiling.is_empty() {
        return Ok(Err("an arm has no runs".into()));
    }
    if mean(&ceiling) <= mean(&base) {
        return Ok(Err(format!("the oracle's mean S ({:.1} %) is not above ER's ({:.1} %)", 100.0 * mean(&ceiling), 100.0 * mean(&base))));
    }
    let r = rlstats::recovery_ratio_ci(&shaped, &base, &ceiling, crate::report::stats::RESAMPLES, 0.95, settings.bootstrap_seed)
        .map_err(|e| crate::report::ceiling::stats_err("recovery ratio", e))?;
    Ok(Ok(r))
}

/// Protocol v4's seven claims on one map set, one Holm family per map set (docs/PROTOCOL.md,
/// "Protocol v4"), ids `{prefix}1` … `{prefix}7`: the oracle, the cost-to-go, the frozen MN and the
/// fine-tuned MN each beat ER; the frozen MN beats the random MN (pre-training matters); the
/// fine-tuned MN beats the frozen MN (Algorithm 2 helps); the random MN beats ER (scale alone helps).
pub fn v4_claims(map_set: &str, prefix: &str) -> Vec<WeightClaim> {
    use PotentialArm::*;
    [
        (Oracle, None),
        (CostToGo, None),
        (FrozenMn, None),
        (FineTunedMn, None),
        (FrozenMn, RandomMn),
        (FineTunedMn, FrozenMn),
        (RandomMn, None),
    ]
    .into_iter()
    .enumerate()
    .map(|(k, (better, worse))| WeightClaim {
        id: format!("{prefix}{}", k + 1),
        family: map_set.to_string(),
        map_set: map_set.to_string(),
        better,
        worse,
    })
    .collect()
}

/// R of every learned potential against the oracle on each map set (Markdown).
pub fn recovery_markdown(runs: &[MarkedRun], arms: &[WeightArm], settings: &Settings) -> Result<String> {
    let mut md = String::from(
        "\n**Recovery ratio** R = (S_p − S_ER) / (S_oracle − S_ER) against the oracle at its weight, 95 % percentile bootstrap \
         (10 000 resamples of each arm on its own); with 2.5 % of resamples or more without an oracle gain the CI is (−∞, +∞).\n\n\
         | map set | potential | R | 95 % CI | resamples without an oracle gain |\n|---|---|---|---|---|\n",
    );
    for set in map_sets(arms) {
        for p in [PotentialArm::CostToGo, PotentialArm::FrozenMn, PotentialArm::FineTunedMn, PotentialArm::RandomMn] {
            if arm_on(arms, &set, p).is_none() {
                continue;
            }
            match recovery(runs, arms, settings, &set, p)? {
                Ok(r) => {
                    let _ = writeln!(
                        md,
                        "| {set} | {} | {:.2} | [{}, {}] | {} |",
                        p.label(),
                        r.interval.point,
                        crate::report::fmt_bound(r.interval.lo),
                        crate::report::fmt_bound(r.interval.hi),
                        crate::report::fmt_degenerate(&r)
                    );
                }
                Err(why) => {
                    let _ = writeln!(md, "| {set} | {} | – | – | not defined: {why} |", p.label());
                }
            }
        }
    }
    Ok(md)
}

#[cfg(test)]
mod tests {
    use std::collections::BTreeMap;
    use std::path::PathBuf;

    use super::*;

    fn arm(name: &str, method: &str, train: &str) -> Result<WeightArm> {
        let text = format!(r#"(name: "{name}", maps: ["t_map_2_v2"], methods: [{method}], seeds: [1], train: ({train}))"#);
        let config = ExperimentConfig::from_ron_str(&text, "w.ron")?;
        WeightArm::from_config(Path::new("w.ron"), config)
    }

    #[test]
    fn a_family_pools_its_maps_and_a_v2_map_is_not_a_family() {
        let f = |maps: &[&str]| family(&maps.iter().map(|m| m.to_string()).collect::<Vec<_>>());
        assert_eq!(f(&["trap_v1_0", "trap_v1_1"]).as_deref(), Some("trap_v1"));
        assert_eq!(f(&["pocket_v1_0", "pocket_v1_1", "pocket_v1_2"]).as_deref(), Some("pocket_v1"));
        assert_eq!(f(&["t_map_2_v2"]), None);
        assert_eq!(f(&["t_map_2"]), None);
        assert_eq!(f(&["trap_v1_0", "pocket_v1_1"]), None);
    }

    fn run(label: &str, seed: u64, s: f64) -> MarkedRun {
        let success: BTreeMap<u64, f64> = Settings::protocol().statistic_marks.iter().map(|&m| (m, s)).collect();
        MarkedRun {
            arm: label.into(),
            map: "t_map_2_v2".into(),
            seed,
            success,
            wall_seconds: 1.0,
            env_steps: 200_000,
            end_state: None,
            policy_sha256: "0".repeat(64),
            source: PathBuf::from("x"),
        }
    }

    const METRES: &str = "reward: (potential_units: Metres, potential_scale: 100.0)";

    #[test]
    fn an_arm_is_read_from_its_config_and_its_name_must_say_what_it_does() {
        let a = arm("x_t2_oracle_w1", "ErOracle", METRES).unwrap();
        assert_eq!(
            (a.label.as_str(), a.potential, a.weight, a.map_set.as_str()),
            ("oracle w 1", PotentialArm::Oracle, Weight::PerMetre(1.0), "t_map_2_v2")
        );
        let p = arm("x_t2_frozen_mn_paper", "ErMnr", "mn: (update_every: 10000000)").unwrap();
        assert_eq!((p.label.as_str(), p.weight), ("frozen MN paper", Weight::Paper(100.0)));
        assert_eq!(arm("x_t2_er", "Er", "").unwrap().label, "ER");
        assert_eq!(
            arm("x_t2_oracle_w0_25", "ErOracle", "reward: (potential_units: Metres, potential_scale: 25.0)").unwrap().label,
            "oracle w 0.25"
        );
        for (name, method, train, why) in [
            ("x_t2_oracle_w4", "ErOracle", METRES, "must end in `_w1`"),
            ("x_t2_oracle_w1", "ErMnr", METRES, "`methods` must be"),
            ("x_t2_frozen_mn_w1", "ErMnr", METRES, "is not a frozen MN arm"),
            ("x_t2_something", "Er", "", "names no potential"),
        ] {
            let err = arm(name, method, train).unwrap_err().to_string();
            assert!(err.contains("w.ron") && err.contains(why), "{name}: {err}");
        }
    }

    #[test]
    fn the_best_weight_is_the_highest_pooled_mean_and_a_near_tie_goes_to_the_smaller_weight() {
        let arms: Vec<WeightArm> = [("x_t2_oracle_w1", 100.0), ("x_t2_oracle_w4", 400.0)]
            .iter()
            .map(|(n, scale)| arm(n, "ErOracle", &format!("reward: (potential_units: Metres, potential_scale: {scale})")).unwrap())
            .collect();
        let settings = Settings::protocol();
        let runs =
            |w4: f64| vec![run("oracle w 1", 1, 0.80), run("oracle w 1", 2, 0.60), run("oracle w 4", 1, w4), run("oracle w 4", 2, w4)];
        let best = |w4| best_weights(&runs(w4), &arms, &settings, 0.02).unwrap()[0].best;
        assert_eq!(best(0.75), Some(4.0));
        assert_eq!(best(0.715), Some(1.0), "within 0.02 of the best, the smaller weight");
        assert_eq!(best(0.5), Some(1.0));
    }

    #[test]
    fn claims_are_tested_within_their_family_and_an_arm_without_runs_counts_p_1() {
        let arms = vec![
            arm("x_t2_er", "Er", "").unwrap(),
            arm("x_t2_oracle_w1", "ErOracle", METRES).unwrap(),
            arm("x_t2_random_mn_w1", "ErMnr", "reward: (potential_units: Metres, potential_scale: 100.0), mn: (checkpoint: \"results/pretrain_random/mn.safetensors\", update_every: 10000000)").unwrap(),
        ];
        let mut runs = Vec::new();
        for seed in 0..12 {
            runs.push(run("ER", seed, 0.05 * (seed % 3) as f64));
            runs.push(run("oracle w 1", seed, 0.7 + 0.02 * seed as f64));
            runs.push(run("random MN w 1", seed, 0.05 * (seed % 4) as f64));
        }
        let outcomes = decide_claims(&runs, &arms, &v4_claims("t_map_2_v2", "P"), &Settings::protocol()).unwrap();
        assert_eq!(outcomes.len(), 7);
        let p1 = &outcomes[0];
        assert_eq!((p1.claim.id.as_str(), p1.labels.0.as_str(), p1.n), ("P1", "oracle w 1", (12, 12)));
        assert_eq!(p1.test.verdict, crate::report::claims::Verdict::Supported, "{p1:?}");
        assert_eq!(p1.improvement.unwrap().point, 1.0);
        // The cost-to-go has no arm here: p = 1, not supported.
        assert_eq!((outcomes[1].n, outcomes[1].test.p, outcomes[1].labels.0.as_str()), ((0, 12), 1.0, "–"));
        assert_ne!(outcomes[6].test.verdict, crate::report::claims::Verdict::Supported, "random MN vs ER: {:?}", outcomes[6]);
        let md = claims_markdown(&outcomes);
        assert!(md.contains("| P1 | t_map_2_v2 | t_map_2_v2 | oracle w 1 > ER | 12 + 12 |"), "{md}");
        // Two weights of one potential on a map set make the claims ambiguous: an error.
        let mut two = arms.clone();
        two.push(arm("x_t2_oracle_w4", "ErOracle", "reward: (potential_units: Metres, potential_scale: 400.0)").unwrap());
        assert!(decide_claims(&runs, &two, &v4_claims("t_map_2_v2", "P"), &Settings::protocol())
            .unwrap_err()
            .to_string()
            .contains("one oracle arm"));
    }

    #[test]
    fn how_runs_end_counts_stuck_runs_and_the_paper_comparison_pairs_each_arm_with_v3s() {
        let arms = vec![arm("x_t2_er", "Er", "").unwrap(), arm("x_t2_oracle_w1", "ErOracle", METRES).unwrap()];
        let mut runs = Vec::new();
        for seed in 0..4 {
            runs.push(run("ER", seed, if seed < 3 { 0.0 } else { 1.0 }));
            runs.push(run("oracle w 1", seed, 1.0));
        }
        let md = ends_markdown(&runs, &arms, &Settings::protocol()).unwrap();
        // Three of four ER runs at 0 %; the oracle's are all solved at the first mark.
        assert!(md.contains("| t_map_2_v2 | ER | – | 4 | 3 / 4 (75 %"), "{md}");
        assert!(md.contains("| t_map_2_v2 | oracle | w 1 | 4 | 0 / 4 (0 %"), "{md}");
        assert!(md.contains("| 25k | 1 s |"), "{md}");
        // v3's oracle at the paper's weight: two runs at 0.5; every run here beats both.
        let earlier = vec![run("S: oracle", 1000, 0.5), run("S: oracle", 1001, 0.5), run("S: frozen MN", 1000, 0.9)];
        let md = against_paper_markdown(&runs, &arms, &earlier, &Settings::protocol()).unwrap();
        assert!(md.contains("| t_map_2_v2 | oracle | w 1, 4, 100.0 % | 2, 50.0 % | 1.00 [1.00, 1.00] |"), "{md}");
        assert!(!md.contains("frozen MN"), "no frozen MN arm here: {md}");
        assert!(!md.contains("| t_map_2_v2 | ER |"), "ER has no v3 row labelled `S: ER` here: {md}");
    }
}
