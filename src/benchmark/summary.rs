//! The benchmark's report: success, collision and timeout rates and SPL per level and controller,
//! each with a 95 % crossed-bootstrap CI (training seeds × test items, [`rlstats::crossed_bootstrap_ci`]);
//! the levels as measured; the generalisation gap; the comparisons pre-registered in
//! docs/BENCHMARK.md (Mann–Whitney over seeds, Holm); figures.

use std::collections::BTreeSet;
use std::fmt::Write as _;
use std::path::Path;

use navsim::rollout::drive_agent;
use navsim::Env;
use rlstats::{crossed_bootstrap_ci, holm, mann_whitney, Alternative, Interval};
use serde::Serialize;
use shaping::RewardKind;

use super::maps::Split;
use super::score::{ItemOutcome, ScoreRow, TestItem, EXPERT, GREEDY, PAPER_LEVEL};
use super::BenchmarkDef;
use crate::config::{env_config, method_slug};
use crate::error::{io_err, Error, Result};
use crate::report::figures::{save_panels, LineChart, Series};
use crate::report::stats::RESAMPLES;
use crate::report::{fmt_bound, fmt_degenerate};
use crate::run::RunSummary;

/// Seed of every bootstrap in the report.
pub const BOOTSTRAP_SEED: u64 = 0;

/// One metric of a scored episode.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Metric {
    /// 1 if it arrived.
    Success,
    /// 1 if it collided.
    Collision,
    /// 1 if it timed out (or could not start).
    Timeout,
    /// SPL.
    Spl,
}

impl Metric {
    fn of(self, row: &ScoreRow) -> f64 {
        let is = |o: ItemOutcome| f64::from(u8::from(row.outcome == o));
        match self {
            Metric::Success => is(ItemOutcome::Arrived),
            Metric::Collision => is(ItemOutcome::Collided),
            Metric::Timeout => is(ItemOutcome::TimedOut) + is(ItemOutcome::Infeasible),
            Metric::Spl => f64::from(row.spl),
        }
    }
}

/// The controllers of a report, in order: the methods, then the baselines.
pub fn controllers(def: &BenchmarkDef) -> Vec<String> {
    let mut out: Vec<String> = def.methods.iter().map(|&m| method_slug(m).to_string()).collect();
    out.extend([EXPERT.to_string(), GREEDY.to_string()]);
    out
}

/// The levels of a report, in order: the generated ones, then `paper` if there are paper maps.
pub fn levels(def: &BenchmarkDef) -> Vec<String> {
    let mut out: Vec<String> = def.levels.iter().map(|l| l.name.clone()).collect();
    if !def.paper_maps.is_empty() {
        out.push(PAPER_LEVEL.into());
    }
    out
}

/// The runs × items matrix of `metric` for `controller` over `levels` (a baseline has one row).
pub fn matrix(scores: &[ScoreRow], controller: &str, levels: &[&str], metric: Metric) -> Vec<Vec<f64>> {
    let seeds: BTreeSet<Option<u64>> = scores.iter().filter(|r| r.controller == controller).map(|r| r.train_seed).collect();
    seeds
        .into_iter()
        .map(|seed| {
            scores
                .iter()
                .filter(|r| r.controller == controller && r.train_seed == seed && levels.contains(&r.level.as_str()))
                .map(|r| metric.of(r))
                .collect()
        })
        .filter(|row: &Vec<f64>| !row.is_empty())
        .collect()
}

/// One cell of the main table.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Cell {
    /// Level.
    pub level: String,
    /// Controller.
    pub controller: String,
    /// Training seeds (1 for a baseline).
    pub runs: usize,
    /// Test items.
    pub items: usize,
    /// Success rate.
    pub success: Interval,
    /// Collision rate (terminated).
    pub collision: Interval,
    /// Timeout rate (truncated), with episodes the expert could not start.
    pub timeout: Interval,
    /// SPL.
    pub spl: Interval,
}

/// Every (level, controller) cell with its CIs.
pub fn cells(def: &BenchmarkDef, scores: &[ScoreRow]) -> Result<Vec<Cell>> {
    let mut out = Vec::new();
    for level in levels(def) {
        for controller in controllers(def) {
            let ci = |metric: Metric| -> Result<Option<(Interval, usize, usize)>> {
                let m = matrix(scores, &controller, &[level.as_str()], metric);
                if m.is_empty() {
                    return Ok(None);
                }
                let ci = crossed_bootstrap_ci(&m, None, def.score.resamples, 0.95, BOOTSTRAP_SEED).map_err(stats_err)?;
                Ok(Some((ci, m.len(), m[0].len())))
            };
            let Some((success, runs, items)) = ci(Metric::Success)? else { continue };
            let get = |m| ci(m).map(|c| c.expect("same rows as success").0);
            out.push(Cell {
                level: level.clone(),
                controller: controller.clone(),
                runs,
                items,
                success,
                collision: get(Metric::Collision)?,
                timeout: get(Metric::Timeout)?,
                spl: get(Metric::Spl)?,
            });
        }
    }
    Ok(out)
}

fn stats_err(e: rlstats::Error) -> Error {
    Error::Config { file: "benchmark statistics".into(), message: e.to_string() }
}

/// A pre-registered comparison: method `a` succeeds more often than `b` on the generated test maps.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Comparison {
    /// Its id in docs/BENCHMARK.md (G1, G2).
    pub id: String,
    /// The method claimed better.
    pub a: String,
    /// The other.
    pub b: String,
    /// a's per-seed test success rates (all generated levels pooled).
    pub a_rates: Vec<f64>,
    /// b's.
    pub b_rates: Vec<f64>,
    /// mean(a) − mean(b) with its crossed-bootstrap CI (same maps).
    pub difference: Interval,
    /// One-sided Mann–Whitney p (a > b) over the per-seed rates.
    pub p: f64,
    /// The opposite one-sided p (a < b), uncorrected.
    pub p_opposite: f64,
    /// Holm-adjusted over the comparisons made.
    pub holm_p: f64,
    /// `supported` (Holm p < 0.05 and the CI above 0), `contradicted` (the opposite one-sided
    /// p < 0.05 uncorrected and the CI below 0: a warning sign, as in docs/PROTOCOL.md), or `not supported`.
    pub verdict: String,
}

/// Each training seed of `method` with its successes on the generated test maps (all levels
/// pooled), in seed order: the rows of [`matrix`], with their seeds.
fn seed_outcomes(def: &BenchmarkDef, scores: &[ScoreRow], method: RewardKind) -> Vec<(u64, Vec<f64>)> {
    let generated: Vec<&str> = def.levels.iter().map(|l| l.name.as_str()).collect();
    let slug = method_slug(method);
    let seeds: BTreeSet<u64> = scores.iter().filter(|r| r.controller == slug).filter_map(|r| r.train_seed).collect();
    let outcomes = |seed: u64| -> Vec<f64> {
        scores
            .iter()
            .filter(|r| r.controller == slug && r.train_seed == Some(seed) && generated.contains(&r.level.as_str()))
            .map(|r| Metric::Success.of(r))
            .collect()
    };
    seeds.into_iter().map(|seed| (seed, outcomes(seed))).filter(|(_, x)| !x.is_empty()).collect()
}

/// Each training seed's success rate on the generated test maps for `method`, with the seeds ×
/// items matrix behind it.
fn seed_rates(def: &BenchmarkDef, scores: &[ScoreRow], method: RewardKind) -> (Vec<f64>, Vec<Vec<f64>>) {
    let m: Vec<Vec<f64>> = seed_outcomes(def, scores, method).into_iter().map(|(_, x)| x).collect();
    (m.iter().map(|r| r.iter().sum::<f64>() / r.len() as f64).collect(), m)
}

/// One controller's successes on the generated levels of one `mapless benchmark` run, with the
/// items they were scored on: for a study that runs the benchmark once per arm (the arms differ in
/// what the policy observes) over the same generated maps, and compares the runs.
#[derive(Debug, Clone, PartialEq)]
pub struct SuccessMatrix {
    /// The scores file it was read from (named in errors).
    pub file: String,
    /// The items, (level, reset seed), in the columns' order.
    pub items: Vec<(String, u64)>,
    /// One row per training seed (one for a baseline), one 0/1 column per item.
    pub rows: Vec<Vec<f64>>,
}

impl SuccessMatrix {
    /// `controller`'s rows of `scores` on `levels`, one row per training seed, the columns sorted
    /// by (level, reset seed); every seed must have been scored on the same items.
    pub fn read(file: &str, scores: &[ScoreRow], controller: &str, levels: &[&str]) -> Result<SuccessMatrix> {
        let bad = |message: String| Error::Config { file: file.into(), message };
        let mut these: Vec<&ScoreRow> =
            scores.iter().filter(|r| r.controller == controller && levels.contains(&r.level.as_str())).collect();
        these.sort_by(|a, b| (a.train_seed, &a.level, a.episode_seed).cmp(&(b.train_seed, &b.level, b.episode_seed)));
        let mut items: Option<Vec<(String, u64)>> = None;
        let mut rows = Vec::new();
        for same_seed in these.chunk_by(|a, b| a.train_seed == b.train_seed) {
            let keys: Vec<(String, u64)> = same_seed.iter().map(|r| (r.level.clone(), r.episode_seed)).collect();
            if items.as_ref().is_some_and(|first| *first != keys) {
                let seed = same_seed[0].train_seed;
                return Err(bad(format!("training seed {seed:?} of `{controller}` was scored on other test items than the first seed")));
            }
            items = Some(keys);
            rows.push(same_seed.iter().map(|r| Metric::Success.of(r)).collect());
        }
        let items = items.ok_or_else(|| bad(format!("no `{controller}` rows on the levels {levels:?}")))?;
        Ok(SuccessMatrix { file: file.into(), items, rows })
    }

    /// The mean success with its crossed-bootstrap CI (training seeds × items), as the report's cells.
    pub fn ci(&self, resamples: usize) -> Result<Interval> {
        crossed_bootstrap_ci(&self.rows, None, resamples, 0.95, BOOTSTRAP_SEED).map_err(stats_err)
    }

    /// This run's mean success minus `baseline`'s over the same items, with the crossed-bootstrap
    /// CI of the difference, as [`comparisons`] computes it within one run.
    pub fn minus(&self, baseline: &SuccessMatrix, resamples: usize) -> Result<Interval> {
        if self.items != baseline.items {
            return Err(Error::Config {
                file: self.file.clone(),
                message: format!("its test items (level, reset seed) differ from those of {}: not the same maps", baseline.file),
            });
        }
        crossed_bootstrap_ci(&self.rows, Some(&baseline.rows), resamples, 0.95, BOOTSTRAP_SEED).map_err(stats_err)
    }
}

/// The benchmark's pre-registered comparisons ([`BenchmarkDef::comparisons`]; gen-v1's are G1
/// ER+MNR > ER and G2 ER+MNR > ER+CAML) whose methods were both run.
pub fn comparisons(def: &BenchmarkDef, scores: &[ScoreRow]) -> Result<Vec<Comparison>> {
    let mut out = Vec::new();
    for planned in &def.comparisons {
        let (a_rates, ma) = seed_rates(def, scores, planned.better);
        let (b_rates, mb) = seed_rates(def, scores, planned.worse);
        let (id, a, b) = (planned.id.as_str(), method_slug(planned.better), method_slug(planned.worse));
        if ma.is_empty() || mb.is_empty() {
            continue;
        }
        let difference = crossed_bootstrap_ci(&ma, Some(&mb), def.score.resamples, 0.95, BOOTSTRAP_SEED).map_err(stats_err)?;
        // Identical samples have no rank information: p = 1 rather than an error.
        let p = mann_whitney(&a_rates, &b_rates, Alternative::Greater).map_or(1.0, |t| t.p_value);
        let p_opposite = mann_whitney(&a_rates, &b_rates, Alternative::Less).map_or(1.0, |t| t.p_value);
        out.push(Comparison {
            id: id.into(),
            a: a.into(),
            b: b.into(),
            a_rates,
            b_rates,
            difference,
            p,
            p_opposite,
            holm_p: f64::NAN,
            verdict: String::new(),
        });
    }
    if !out.is_empty() {
        let decisions = holm(&out.iter().map(|c| c.p).collect::<Vec<_>>(), 0.05).map_err(stats_err)?;
        for (c, d) in out.iter_mut().zip(decisions) {
            c.holm_p = d.adjusted_p;
            c.verdict = if d.reject && c.difference.lo > 0.0 {
                "supported"
            } else if c.p_opposite < 0.05 && c.difference.hi < 0.0 {
                "contradicted"
            } else {
                "not supported"
            }
            .into();
        }
    }
    Ok(out)
}

/// One potential's recovery ratio on the generated test maps.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RecoveryRow {
    /// The potential's method.
    pub method: String,
    /// Mean per-seed success of the potential, the base and the ceiling.
    pub means: (f64, f64, f64),
    /// R with its CI, when the ceiling's mean is above the base's.
    pub recovery: Option<rlstats::Recovery>,
}

/// R = (S_p − S_base) / (S_ceiling − S_base) for each potential of [`BenchmarkDef::recovery`],
/// S a seed's success on the generated test maps, each method's seeds resampled on their own.
pub fn recovery_ratios(def: &BenchmarkDef, scores: &[ScoreRow]) -> Result<Vec<RecoveryRow>> {
    let Some(plan) = &def.recovery else { return Ok(Vec::new()) };
    let mean = |x: &[f64]| x.iter().sum::<f64>() / x.len().max(1) as f64;
    let (base, _) = seed_rates(def, scores, plan.base);
    let (ceiling, _) = seed_rates(def, scores, plan.ceiling);
    let mut rows = Vec::new();
    for &p in &plan.potentials {
        let (shaped, _) = seed_rates(def, scores, p);
        if shaped.is_empty() || base.is_empty() || ceiling.is_empty() {
            continue;
        }
        // With no gain of the ceiling over the base there is nothing to recover: no R.
        let recovery = if mean(&ceiling) > mean(&base) {
            Some(rlstats::recovery_ratio_ci(&shaped, &base, &ceiling, RESAMPLES, 0.95, BOOTSTRAP_SEED).map_err(stats_err)?)
        } else {
            None
        };
        rows.push(RecoveryRow { method: method_slug(p).into(), means: (mean(&shaped), mean(&base), mean(&ceiling)), recovery });
    }
    Ok(rows)
}

fn recovery_markdown(def: &BenchmarkDef, rows: &[RecoveryRow]) -> String {
    let Some(plan) = &def.recovery else { return String::new() };
    let mut md = format!(
        "\n## Recovery ratio on the generated test maps\n\nR = (S_p − S_{base}) / (S_{ceiling} − S_{base}), S a training seed's success on the generated test maps \
         (levels pooled); 95 % percentile bootstrap, each method's seeds resampled on their own ({RESAMPLES} resamples, seed \
         {BOOTSTRAP_SEED}). A resample where the ceiling gains nothing counts as ±∞; with 2.5 % of them or more the CI is (−∞, +∞) (PROTOCOL.md, protocol v4).\n\n\
         | potential | mean S | {base} | {ceiling} | R | 95 % CI | resamples without a ceiling gain |\n|---|---|---|---|---|---|---|\n",
        base = plan.base.label(),
        ceiling = plan.ceiling.label(),
    );
    for r in rows {
        let (p, b, c) = r.means;
        let cells = match &r.recovery {
            Some(x) => {
                format!("{:.2} | [{}, {}] | {}", x.interval.point, fmt_bound(x.interval.lo), fmt_bound(x.interval.hi), fmt_degenerate(x))
            }
            None => "– | – | not defined: the ceiling's mean is not above the base's".into(),
        };
        let _ =
            writeln!(md, "| {} | {:.1} % | {:.1} % | {:.1} % | {cells} |", controller_label(&r.method), 100.0 * p, 100.0 * b, 100.0 * c);
    }
    md
}

fn pct(i: &Interval) -> String {
    format!("{:.0} % [{:.0}, {:.0}]", 100.0 * i.point, 100.0 * i.lo, 100.0 * i.hi)
}

fn frac(i: &Interval) -> String {
    format!("{:.2} [{:.2}, {:.2}]", i.point, i.lo, i.hi)
}

/// The label of a controller in tables.
pub fn controller_label(controller: &str) -> String {
    match controller {
        EXPERT => "A* + DWA expert".into(),
        GREEDY => "greedy".into(),
        c => RewardKind::EVERY.into_iter().find(|&m| method_slug(m) == c).map_or_else(|| c.to_string(), |m| m.label().to_string()),
    }
}

/// Writes `report.md`, `tables/*.csv` and `figures/*.png` into `out` and returns the report.
pub fn write_report(
    def: &BenchmarkDef,
    split: &Split,
    items: &[TestItem],
    scores: &[ScoreRow],
    runs: &[RunSummary],
    out: &Path,
) -> Result<String> {
    let cells = cells(def, scores)?;
    let comparisons = comparisons(def, scores)?;
    let mut md = String::new();
    let _ = writeln!(md, "# Benchmark {}\n", def.name);
    let _ = writeln!(
        md,
        "{} training maps and {} test items ({} generated test maps, {} paper-map episodes); methods {} with training seeds {:?}. \
         One episode per controller and item, every controller from the same reset; policies act with their mean. \
         CIs: 95 % crossed bootstrap over training seeds and test items ({} resamples, seed {BOOTSTRAP_SEED}).\n",
        split.train.len(),
        items.len(),
        split.test.len(),
        items.len() - split.test.len(),
        def.methods.iter().map(|m| m.label()).collect::<Vec<_>>().join(", "),
        def.seeds,
        def.score.resamples
    );
    let _ = writeln!(md, "## Success, collision, timeout and SPL per level\n");
    let _ = writeln!(md, "| level | controller | seeds × items | success | collision | timeout | SPL |");
    let _ = writeln!(md, "|---|---|---|---|---|---|---|");
    for c in &cells {
        let _ = writeln!(
            md,
            "| {} | {} | {} × {} | {} | {} | {} | {} |",
            c.level,
            controller_label(&c.controller),
            c.runs,
            c.items,
            pct(&c.success),
            pct(&c.collision),
            pct(&c.timeout),
            frac(&c.spl)
        );
    }
    let _ = writeln!(md, "\n## Pre-registered comparisons (docs/BENCHMARK.md), generated test maps pooled\n");
    let _ = writeln!(
        md,
        "| id | claim | per-seed success a (%) | per-seed success b (%) | a − b [95 % CI] | one-sided p | Holm p | opposite p | verdict |"
    );
    let _ = writeln!(md, "|---|---|---|---|---|---|---|---|---|");
    for c in &comparisons {
        let list = |v: &[f64]| v.iter().map(|x| format!("{:.0}", 100.0 * x)).collect::<Vec<_>>().join(", ");
        let _ = writeln!(
            md,
            "| {} | {} > {} | {} | {} | {:+.1} pp [{:+.1}, {:+.1}] | {:.3} | {:.3} | {:.3} | **{}** |",
            c.id,
            controller_label(&c.a),
            controller_label(&c.b),
            list(&c.a_rates),
            list(&c.b_rates),
            100.0 * c.difference.point,
            100.0 * c.difference.lo,
            100.0 * c.difference.hi,
            c.p,
            c.holm_p,
            c.p_opposite,
            c.verdict
        );
    }
    let recovery = recovery_ratios(def, scores)?;
    md.push_str(&recovery_markdown(def, &recovery));
    md.push_str(&generalisation_gap(def, scores, runs));
    md.push_str(&levels_as_measured(def, split, scores));
    let tables = out.join("tables");
    let write = |name: &str, text: &str| -> Result<()> {
        let path = tables.join(name);
        crate::output::write(&path, text.as_bytes()).map_err(io_err(&path))
    };
    write("cells.csv", &crate::output::csv_rows(cells.iter().map(CellRow::from)))?;
    write("comparisons.csv", &crate::output::csv_rows(comparisons.iter().map(ComparisonRow::from)))?;
    write("seed_success.csv", &crate::output::csv_rows(seed_success_rows(def, scores)))?;
    if def.recovery.is_some() {
        write("recovery.csv", &crate::output::csv_rows(recovery.iter().map(RecoveryCsvRow::from)))?;
    }
    write("report.md", &md)?;
    figures(def, &cells, runs, split, &out.join("figures"))?;
    crate::output::write(out.join("report.md"), md.as_bytes()).map_err(io_err(out.join("report.md")))?;
    Ok(md)
}

/// Training-split success (the runs' own evaluation on their pool) beside test success.
fn generalisation_gap(def: &BenchmarkDef, scores: &[ScoreRow], runs: &[RunSummary]) -> String {
    let generated: Vec<&str> = def.levels.iter().map(|l| l.name.as_str()).collect();
    let mut md = String::from("\n## Generalisation gap: training maps vs unseen test maps\n\n");
    md.push_str("| method | success on training maps (runs' evaluation, mean over seeds) | success on generated test maps | gap |\n|---|---|---|---|\n");
    for &method in &def.methods {
        let evals: Vec<f64> = runs.iter().filter(|r| r.spec.method == method).map(|r| r.eval.success_rate).collect();
        let m = matrix(scores, method_slug(method), &generated, Metric::Success);
        if evals.is_empty() || m.is_empty() {
            continue;
        }
        let train = evals.iter().sum::<f64>() / evals.len() as f64;
        let test = m.iter().flatten().sum::<f64>() / (m.len() * m[0].len()) as f64;
        let _ = writeln!(md, "| {} | {:.0} % | {:.0} % | {:+.0} pp |", method.label(), 100.0 * train, 100.0 * test, 100.0 * (test - train));
    }
    md
}

/// The difficulty levels as measured on the test split: greedy failure, expert success, path ratio.
fn levels_as_measured(def: &BenchmarkDef, split: &Split, scores: &[ScoreRow]) -> String {
    let mut md = String::from("\n## The levels as measured on the test maps\n\n");
    md.push_str("| level | knobs (clutter /m², narrowest gap m, traps, mover m/s) | maps | greedy failure | expert success | A* path / straight line | generation attempts (mean) |\n|---|---|---|---|---|---|---|\n");
    for level in &def.levels {
        let maps: Vec<_> = split.test.iter().filter(|e| e.level == level.name).collect();
        let rate = |controller: &str| {
            let m = matrix(scores, controller, &[level.name.as_str()], Metric::Success);
            m.first().map_or(f64::NAN, |r| r.iter().sum::<f64>() / r.len().max(1) as f64)
        };
        let n = maps.len().max(1) as f64;
        let ratio = maps.iter().map(|e| f64::from(e.shortest_path / e.straight_distance)).sum::<f64>() / n;
        let attempts = maps.iter().map(|e| f64::from(e.attempts)).sum::<f64>() / n;
        let k = &level.knobs;
        let _ = writeln!(
            md,
            "| {} | {}, {}, {}, {} | {} | {:.0} % | {:.0} % | {:.2} | {:.1} |",
            level.name,
            k.clutter_density,
            k.narrowest_gap,
            k.traps,
            k.mover_speed,
            maps.len(),
            100.0 * (1.0 - rate(GREEDY)),
            100.0 * rate(EXPERT),
            ratio,
            attempts
        );
    }
    md
}

#[derive(Serialize)]
struct CellRow {
    level: String,
    controller: String,
    runs: usize,
    items: usize,
    success: f64,
    success_lo: f64,
    success_hi: f64,
    collision: f64,
    collision_lo: f64,
    collision_hi: f64,
    timeout: f64,
    timeout_lo: f64,
    timeout_hi: f64,
    spl: f64,
    spl_lo: f64,
    spl_hi: f64,
}

impl From<&Cell> for CellRow {
    fn from(c: &Cell) -> CellRow {
        CellRow {
            level: c.level.clone(),
            controller: c.controller.clone(),
            runs: c.runs,
            items: c.items,
            success: c.success.point,
            success_lo: c.success.lo,
            success_hi: c.success.hi,
            collision: c.collision.point,
            collision_lo: c.collision.lo,
            collision_hi: c.collision.hi,
            timeout: c.timeout.point,
            timeout_lo: c.timeout.lo,
            timeout_hi: c.timeout.hi,
            spl: c.spl.point,
            spl_lo: c.spl.lo,
            spl_hi: c.spl.hi,
        }
    }
}

/// One training run's success on the generated test maps (levels pooled): the per-run table
/// behind the comparisons and R.
#[derive(Serialize)]
struct SeedSuccessRow {
    method: &'static str,
    train_seed: u64,
    items: usize,
    success: f64,
}

fn seed_success_rows(def: &BenchmarkDef, scores: &[ScoreRow]) -> Vec<SeedSuccessRow> {
    let mut rows = Vec::new();
    for &method in &def.methods {
        for (train_seed, x) in seed_outcomes(def, scores, method) {
            let success = x.iter().sum::<f64>() / x.len() as f64;
            rows.push(SeedSuccessRow { method: method_slug(method), train_seed, items: x.len(), success });
        }
    }
    rows
}

#[derive(Serialize)]
struct RecoveryCsvRow {
    method: String,
    mean_potential: f64,
    mean_base: f64,
    mean_ceiling: f64,
    r: Option<f64>,
    r_lo: Option<f64>,
    r_hi: Option<f64>,
    degenerate_fraction: Option<f64>,
}

impl From<&RecoveryRow> for RecoveryCsvRow {
    fn from(r: &RecoveryRow) -> RecoveryCsvRow {
        RecoveryCsvRow {
            method: r.method.clone(),
            mean_potential: r.means.0,
            mean_base: r.means.1,
            mean_ceiling: r.means.2,
            r: r.recovery.as_ref().map(|x| x.interval.point),
            r_lo: r.recovery.as_ref().map(|x| x.interval.lo),
            r_hi: r.recovery.as_ref().map(|x| x.interval.hi),
            degenerate_fraction: r.recovery.as_ref().map(|x| x.degenerate_fraction),
        }
    }
}

#[derive(Serialize)]
struct ComparisonRow {
    id: String,
    a: String,
    b: String,
    difference: f64,
    difference_lo: f64,
    difference_hi: f64,
    p: f64,
    holm_p: f64,
    p_opposite: f64,
    verdict: String,
}

impl From<&Comparison> for ComparisonRow {
    fn from(c: &Comparison) -> ComparisonRow {
        ComparisonRow {
            id: c.id.clone(),
            a: c.a.clone(),
            b: c.b.clone(),
            difference: c.difference.point,
            difference_lo: c.difference.lo,
            difference_hi: c.difference.hi,
            p: c.p,
            holm_p: c.holm_p,
            p_opposite: c.p_opposite,
            verdict: c.verdict.clone(),
        }
    }
}

/// `by_level.png` (success, SPL and collision against the level, CI bands), `training.png` (the
/// training curves) and `test_map_<level>.png` (the first test map of each level with the
/// expert's and the greedy controller's paths).
fn figures(def: &BenchmarkDef, cells: &[Cell], runs: &[RunSummary], split: &Split, dir: &Path) -> Result<()> {
    let panel = |title: &str, y: &str, pick: fn(&Cell) -> Interval| {
        let mut chart = LineChart::new(format!("{}: {title}", def.name), "level (1 = easiest)", y).y_range(0.0, 1.0);
        for controller in controllers(def) {
            let ours: Vec<(f64, Interval)> = def
                .levels
                .iter()
                .enumerate()
                .filter_map(|(k, l)| {
                    cells.iter().find(|c| c.level == l.name && c.controller == controller).map(|c| ((k + 1) as f64, pick(c)))
                })
                .collect();
            if ours.is_empty() {
                continue;
            }
            chart = chart.series(Series {
                label: controller_label(&controller),
                points: ours.iter().map(|(x, i)| (*x, i.point)).collect(),
                band: Some(ours.iter().map(|(_, i)| (i.lo, i.hi)).collect()),
            });
        }
        chart
    };
    let panels = [
        panel("success rate", "success rate (95 % CI)", |c| c.success),
        panel("SPL", "SPL (95 % CI)", |c| c.spl),
        panel("collision rate", "collision rate (95 % CI)", |c| c.collision),
    ];
    save_panels(dir.join("by_level.png"), &panels, 520, 420)?;
    let training = crate::report::success_rate_panels(runs, &[def.train_label()], &def.methods, &format!("{} training: ", def.name));
    save_panels(dir.join("training.png"), &training, 720, 420)?;
    for level in &def.levels {
        let Some(entry) = split.test.iter().find(|e| e.level == level.name) else { continue };
        let map = std::sync::Arc::new(crate::config::load_map(&entry.path.display().to_string())?);
        let config = env_config(&map, def.world.as_ref());
        let seed = def.score.seed.wrapping_add(entry.seed);
        type Poses = Vec<navsim::Pose>;
        let episode = |agent: &mut dyn FnMut(&mut Env) -> Result<Poses>| -> Result<(navsim::Pose, navsim::Vec2, Poses)> {
            let mut env = Env::new(map.clone(), config.clone())?;
            env.reset(Some(seed))?;
            let (start, goal) = (env.pose(), env.goal());
            Ok((start, goal, agent(&mut env)?))
        };
        let (start, goal, expert) = episode(&mut |env| {
            let mut expert = crate::rollout::expert_for(env.map())?;
            Ok(drive_agent(env, &mut expert).map(|e| e.poses).unwrap_or_default())
        })?;
        let (_, _, greedy) = episode(&mut |env| {
            let mut greedy = planners::GreedyAgent::new(planners::GreedyConfig::default())?;
            Ok(drive_agent(env, &mut greedy)?.poses)
        })?;
        navsim::render::MapFigure::new(&map)
            .title(format!("{} (test seed {}, level {})", map.name(), entry.seed, level.name))
            .start(start)
            .goal(goal)
            .trajectory(&expert, "A* + DWA expert")
            .trajectory(&greedy, "greedy")
            .width(640)
            .save(dir.join(format!("test_map_{}.png", level.name)))?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `k` of 10 items of level `easy` arrive for `controller`'s training `seed`.
    fn rows(controller: &str, seed: u64, k: usize) -> Vec<ScoreRow> {
        (0..10)
            .map(|i| ScoreRow {
                controller: controller.into(),
                train_seed: Some(seed),
                level: "easy".into(),
                map: format!("m{i}"),
                episode_seed: i as u64,
                outcome: if i < k { ItemOutcome::Arrived } else { ItemOutcome::Collided },
                steps: 50,
                path_length: 5.0,
                shortest_path: 5.0,
                shortest_is_straight: false,
                spl: if i < k { 1.0 } else { 0.0 },
            })
            .collect()
    }

    #[test]
    fn two_runs_of_one_benchmark_are_compared_over_the_same_items() {
        // The arm: 9 and 10 of 10 for two seeds; the baseline: 1 and 2. Shuffled rows pair alike.
        let arm: Vec<ScoreRow> = [(0, 9), (1, 10)].iter().flat_map(|&(s, k)| rows("er", s, k)).rev().collect();
        let baseline: Vec<ScoreRow> = [(0, 1), (1, 2)].iter().flat_map(|&(s, k)| rows("er", s, k)).collect();
        let (a, b) = (
            SuccessMatrix::read("a.csv", &arm, "er", &["easy"]).unwrap(),
            SuccessMatrix::read("b.csv", &baseline, "er", &["easy"]).unwrap(),
        );
        let (ci_a, ci_b, d) = (a.ci(2000).unwrap(), b.ci(2000).unwrap(), a.minus(&b, 2000).unwrap());
        assert!(
            (ci_a.point - 0.95).abs() < 1e-12 && (ci_b.point - 0.15).abs() < 1e-12 && (d.point - 0.8).abs() < 1e-12,
            "{ci_a:?} {ci_b:?} {d:?}"
        );
        // Paired by map, the difference's CI stays above 0 although each arm's own CI is wide.
        assert!(d.lo > 0.0 && d.lo < 0.8 && 0.8 < d.hi, "{d:?}");
        // Other maps (reset seeds) are refused, naming the file; so is a missing controller.
        let mut other = baseline.clone();
        other.iter_mut().for_each(|r| r.episode_seed += 100);
        let e = a.minus(&SuccessMatrix::read("b.csv", &other, "er", &["easy"]).unwrap(), 2000).unwrap_err().to_string();
        assert!(e.contains("a.csv") && e.contains("b.csv"), "{e}");
        let e = SuccessMatrix::read("a.csv", &arm, "er_mnr", &["easy"]).unwrap_err().to_string();
        assert!(e.contains("a.csv") && e.contains("er_mnr"), "{e}");
    }

    #[test]
    fn the_recovery_ratio_and_the_comparisons_come_from_the_per_seed_rates() {
        let def = BenchmarkDef::load("gen-v1-s").unwrap();
        let mut scores = Vec::new();
        for seed in 0..4 {
            // ER 2–3 of 10, the oracle 8–9, the cost-to-go 5–6 (half way), the MN as ER.
            let j = (seed % 2) as usize;
            scores.extend(rows("er", seed, 2 + j));
            scores.extend(rows("er_oracle", seed, 8 + j));
            scores.extend(rows("er_cost_to_go", seed, 5 + j));
            scores.extend(rows("er_mnr", seed, 2 + j));
        }
        let r = recovery_ratios(&def, &scores).unwrap();
        assert_eq!(r.iter().map(|r| r.method.as_str()).collect::<Vec<_>>(), ["er_cost_to_go", "er_mnr"]);
        // (0.55 − 0.25) / (0.85 − 0.25) = 0.5 and (0.25 − 0.25) / 0.6 = 0.
        let point = |i: usize| r[i].recovery.as_ref().unwrap().interval.point;
        assert!((point(0) - 0.5).abs() < 1e-12 && point(1).abs() < 1e-12, "{r:?}");
        assert!((r[0].means.0 - 0.55).abs() < 1e-12 && (r[0].means.2 - 0.85).abs() < 1e-12);
        let c = comparisons(&def, &scores).unwrap();
        let gs1 = c.iter().find(|c| c.id == "GS1").unwrap();
        // 4 against 4, completely separated but tied within: the normal approximation, p < 0.02,
        // and Holm over the three comparisons.
        assert!(gs1.p < 0.02 && (gs1.holm_p - 3.0 * gs1.p).abs() < 1e-12 && gs1.verdict == "supported", "{gs1:?}");
        assert!((gs1.difference.point - 0.6).abs() < 1e-12, "{gs1:?}");
        // Without an oracle gain there is no R.
        let flat: Vec<ScoreRow> = ["er", "er_oracle", "er_cost_to_go", "er_mnr"].iter().flat_map(|c| rows(c, 0, 3)).collect();
        assert!(recovery_ratios(&def, &flat).unwrap().iter().all(|r| r.recovery.is_none()));
    }
}
