//! The statistics that decide the paper's claims (docs/PROTOCOL.md), on per-run outcomes: means and
//! IQMs with stratified-bootstrap CIs, time-to-solve censored at the budget, Kaplan–Meier curves,
//! one-sided Mann–Whitney tests and the probability of improvement. The arithmetic is `rlstats`'.

use rlstats::{Aggregate, Alternative, Interval, KmPoint, Observation, TestResult};
use serde::Deserialize;
use shaping::RewardKind;

use crate::config::TrainConfig;
use crate::error::{Error, Result};
use crate::run::RunSummary;

/// Bootstrap resamples behind every CI (rliable uses 50k–200k for papers; 10k is enough for a 95 % CI here).
pub const RESAMPLES: usize = 10_000;

/// What a time to solve counts: the paper's training iterations (episodes), or env steps where
/// the budget is in env steps (docs/PROTOCOL.md, "The examples' budget in env steps").
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum TimeUnit {
    /// Training iterations: one episode each in the per-episode regime.
    #[default]
    Iterations,
    /// Environment steps.
    EnvSteps,
}

impl TimeUnit {
    /// The unit of runs trained under `train`: env steps when its budget is in env steps.
    pub fn of(train: &TrainConfig) -> TimeUnit {
        if train.max_env_steps.is_some() {
            TimeUnit::EnvSteps
        } else {
            TimeUnit::Iterations
        }
    }

    /// The unit shared by `runs` (iterations when there are none).
    pub fn of_runs<'a>(mut runs: impl Iterator<Item = &'a RunOutcome>) -> TimeUnit {
        runs.next().map_or(TimeUnit::Iterations, |r| r.time_unit)
    }

    /// The plural, as the tables say it: `iterations`, `env steps`.
    pub fn label(self) -> &'static str {
        match self {
            TimeUnit::Iterations => "iterations",
            TimeUnit::EnvSteps => "env steps",
        }
    }

    /// A figure's x axis: `iteration`, `env steps`.
    pub fn axis(self) -> &'static str {
        match self {
            TimeUnit::Iterations => "iteration",
            TimeUnit::EnvSteps => "env steps",
        }
    }
}

/// One training run, as the statistics see it.
#[derive(Clone, Debug, PartialEq)]
pub struct RunOutcome {
    /// The map it trained on (its label, e.g. `t_map_1`).
    pub map: String,
    /// The reward method.
    pub method: RewardKind,
    /// The run's seed.
    pub seed: u64,
    /// Its maximum recorded success rate.
    pub max_success_rate: f64,
    /// Iterations (or env steps, see `time_unit`) until it reached 100 %, or those it ran when it
    /// never did (censored).
    pub time_to_solve: f64,
    /// What `time_to_solve` counts.
    pub time_unit: TimeUnit,
    /// Whether it reached 100 %.
    pub solved: bool,
    /// Success rate of the final policy's evaluation with sampled actions, and with the policy
    /// mean (`None` where the run or table has none).
    pub eval_stochastic: Option<f64>,
    /// See `eval_stochastic`.
    pub eval_mean: Option<f64>,
}

impl RunOutcome {
    /// A finished run, its time to solve counted in `unit`. Training stops at 100 % (the paper's
    /// rule), so a solved run's iterations and env steps are those it needed.
    pub fn new(s: &RunSummary, unit: TimeUnit) -> Self {
        Self {
            map: crate::config::map_label(&s.spec.map).to_string(),
            method: s.spec.method,
            seed: s.spec.seed,
            max_success_rate: s.max_success_rate,
            time_to_solve: match unit {
                TimeUnit::Iterations => s.iterations as f64,
                TimeUnit::EnvSteps => s.env_steps as f64,
            },
            time_unit: unit,
            solved: s.solved,
            eval_stochastic: s.eval_stochastic.as_ref().map(|e| e.success_rate),
            eval_mean: (!s.eval.stochastic).then_some(s.eval.success_rate),
        }
    }
}

/// A row of an example's `runs.csv` (the columns the statistics need).
#[derive(Deserialize)]
struct RunsCsvRow {
    map: String,
    method: String,
    seed: u64,
    max_success_rate: f64,
    iterations: usize,
    #[serde(default)]
    env_steps: Option<u64>,
    eval_success_rate: Option<f64>,
    eval_stochastic_success_rate: Option<f64>,
}

/// Reads the per-run table an example writes (`tables/runs.csv`). A run is solved when its maximum
/// success rate is 1 (training stops there), and its time to solve is the iterations (or, in
/// `unit` env steps, the `env_steps`) it ran.
pub fn read_runs_csv(path: &std::path::Path, unit: TimeUnit) -> Result<Vec<RunOutcome>> {
    let file = path.display().to_string();
    let bad = |message: String| Error::Config { file: file.clone(), message };
    let mut reader = csv::Reader::from_path(path).map_err(|e| bad(e.to_string()))?;
    let mut out = Vec::new();
    for (i, row) in reader.deserialize::<RunsCsvRow>().enumerate() {
        let row = row.map_err(|e| bad(format!("row {}: {e}", i + 1)))?;
        let method = row.method.parse::<RewardKind>().map_err(|e| bad(format!("row {}: field `method`: {e}", i + 1)))?;
        if !(0.0..=1.0).contains(&row.max_success_rate) {
            return Err(bad(format!("row {}: field `max_success_rate` is {}, not in [0, 1]", i + 1, row.max_success_rate)));
        }
        let time_to_solve = match unit {
            TimeUnit::Iterations => row.iterations as f64,
            TimeUnit::EnvSteps => row.env_steps.ok_or_else(|| bad(format!("row {}: field `env_steps` is missing", i + 1)))? as f64,
        };
        out.push(RunOutcome {
            map: row.map,
            method,
            seed: row.seed,
            max_success_rate: row.max_success_rate,
            time_to_solve,
            time_unit: unit,
            solved: row.max_success_rate >= 1.0,
            eval_stochastic: row.eval_stochastic_success_rate,
            eval_mean: row.eval_success_rate,
        });
    }
    Ok(out)
}

fn stats_err(what: &str, e: rlstats::Error) -> Error {
    Error::Config { file: "statistics".into(), message: format!("{what}: {e}") }
}

/// The runs of one method on one map.
pub fn select<'a>(runs: &'a [RunOutcome], map: &str, method: RewardKind) -> Vec<&'a RunOutcome> {
    runs.iter().filter(|r| r.map == map && r.method == method).collect()
}

/// What the report gives for one method on one map.
#[derive(Clone, Debug)]
pub struct MethodStats {
    /// Runs.
    pub runs: usize,
    /// Runs that reached 100 %.
    pub solved: usize,
    /// Mean and IQM of the maximum success rate, with 95 % bootstrap CIs.
    pub max_success_mean: Interval,
    /// See `max_success_mean`.
    pub max_success_iqm: Interval,
    /// Mean and IQM of the time to solve over the solved runs only (`None` when none solved).
    pub iterations_solved_mean: Option<Interval>,
    /// See `iterations_solved_mean`.
    pub iterations_solved_iqm: Option<Interval>,
    /// IQM of the time to solve with unsolved runs counted at their censoring time (a lower bound
    /// of the true IQM when any run is censored).
    pub time_to_solve_iqm: Interval,
    /// Kaplan–Meier fraction of runs solved by time t.
    pub km: Vec<KmPoint>,
}

/// Aggregates one method's runs (resampled within this one task).
pub fn method_stats(runs: &[&RunOutcome], seed: u64) -> Result<MethodStats> {
    let ci = |x: Vec<f64>, agg: Aggregate, what: &str| {
        rlstats::stratified_bootstrap_ci(&[x], agg.statistic(), RESAMPLES, 0.95, seed).map_err(|e| stats_err(what, e))
    };
    let success: Vec<f64> = runs.iter().map(|r| r.max_success_rate).collect();
    let solved: Vec<f64> = runs.iter().filter(|r| r.solved).map(|r| r.time_to_solve).collect();
    let times: Vec<f64> = runs.iter().map(|r| r.time_to_solve).collect();
    let obs: Vec<Observation> = runs
        .iter()
        .map(|r| if r.solved { Observation::solved_at(r.time_to_solve) } else { Observation::censored_at(r.time_to_solve) })
        .collect();
    Ok(MethodStats {
        runs: runs.len(),
        solved: solved.len(),
        max_success_mean: ci(success.clone(), Aggregate::Mean, "max success rate")?,
        max_success_iqm: ci(success, Aggregate::Iqm, "max success rate")?,
        iterations_solved_mean: if solved.is_empty() { None } else { Some(ci(solved.clone(), Aggregate::Mean, "iterations")?) },
        iterations_solved_iqm: if solved.is_empty() { None } else { Some(ci(solved, Aggregate::Iqm, "iterations")?) },
        time_to_solve_iqm: ci(times, Aggregate::Iqm, "time to solve")?,
        km: rlstats::kaplan_meier(&obs).map_err(|e| stats_err("Kaplan–Meier", e))?,
    })
}

/// Where a censored run ranks in every time-to-solve test: behind every solved run (scaled by a
/// margin or not), tied with the other censored runs.
pub const CENSORED_RANK: f64 = 1e12;

/// Times to solve as every test ranks them: a solved run at its time, a censored run at
/// [`CENSORED_RANK`]. So a run that solves at the budget itself ranks ahead of the runs that never
/// solve, in every test alike (at its censoring time it would tie with them).
pub fn ranked_times(runs: &[&RunOutcome]) -> Vec<f64> {
    runs.iter().map(|r| if r.solved { r.time_to_solve } else { CENSORED_RANK }).collect()
}

/// `a` needs less time to solve than `b`: a one-sided Mann–Whitney test on the time to solve, censored
/// runs behind every solved one ([`ranked_times`]), and the probability that a random run of `a`
/// solves later than one of `b` (rliable's P(X > Y) with X = a: small is good for `a`).
pub fn fewer_iterations(a: &[&RunOutcome], b: &[&RunOutcome]) -> Result<(TestResult, f64)> {
    let (x, y) = (ranked_times(a), ranked_times(b));
    let test = rlstats::mann_whitney(&x, &y, Alternative::Less).map_err(|e| stats_err("Mann–Whitney", e))?;
    let p_later = rlstats::probability_of_improvement(&x, &y).map_err(|e| stats_err("probability of improvement", e))?;
    Ok((test, p_later))
}

/// Markdown of the per-(map, method) statistics and of ER+MNR's comparisons with ER and ER+CAML
/// (where those methods ran): what `mapless report` and the examples print beside Table 2.
pub fn statistics_markdown(runs: &[RunOutcome], maps: &[String], methods: &[RewardKind]) -> Result<String> {
    let ci = |i: &Interval, pct: bool| {
        if pct {
            fmt_rate_ci(i)
        } else {
            format!("{:.0} [{:.0}, {:.0}]", i.point, i.lo, i.hi)
        }
    };
    let unit = TimeUnit::of_runs(runs.iter()).label();
    let mut md = format!(
        "| map | method | runs | solved | max success, mean [95 % CI] | max success, IQM [95 % CI] | {unit}, solved runs only: mean [CI] | IQM [CI] | time to solve, censored at the budget: IQM [CI] | evaluation, stochastic policy [CI] | evaluation, mean action [CI] |\n|---|---|---|---|---|---|---|---|---|---|---|\n",
    );
    for map in maps {
        for &method in methods {
            let group = select(runs, map, method);
            if group.is_empty() {
                continue;
            }
            let s = method_stats(&group, 0)?;
            let solved = |i: &Option<Interval>| i.as_ref().map_or("/".to_string(), |i| ci(i, false));
            let eval = |pick: fn(&RunOutcome) -> Option<f64>| -> Result<String> {
                let rates: Vec<f64> = group.iter().filter_map(|r| pick(r)).collect();
                Ok(if rates.is_empty() { "/".into() } else { fmt_rate_ci(&rate_ci(&rates, 0)?) })
            };
            md.push_str(&format!(
                "| {map} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |\n",
                method.label(),
                s.runs,
                s.solved,
                ci(&s.max_success_mean, true),
                ci(&s.max_success_iqm, true),
                solved(&s.iterations_solved_mean),
                solved(&s.iterations_solved_iqm),
                ci(&s.time_to_solve_iqm, false),
                eval(|r| r.eval_stochastic)?,
                eval(|r| r.eval_mean)?
            ));
        }
    }
    md.push_str("\n| map | comparison | Mann–Whitney U | one-sided p | P(a run of the first solves later) |\n|---|---|---|---|---|\n");
    for map in maps {
        for other in [RewardKind::Er, RewardKind::ErCaml] {
            let (a, b) = (select(runs, map, RewardKind::ErMnr), select(runs, map, other));
            if a.is_empty() || b.is_empty() {
                continue;
            }
            let (test, p_later) = fewer_iterations(&a, &b)?;
            md.push_str(&format!(
                "| {map} | ER+MNR needs fewer {unit} than {} | {} | {:.4} ({:?}) | {:.2} |\n",
                other.label(),
                test.statistic,
                test.p_value,
                test.method,
                p_later
            ));
        }
    }
    md.push_str(&format!(
        "\nTime to solve: {unit} until 100 %; a run that never got there counts at the {unit} it ran. CIs: 10 000 bootstrap resamples over runs.\n"
    ));
    Ok(md)
}

/// An ablation (docs/PROTOCOL.md): per map and method, the changed arm against the baseline arm
/// on the seeds both ran. Time to solve in each arm, the two-sided Mann–Whitney p between them and
/// the probability that a changed-arm run solves later than a baseline run.
pub fn ablation_markdown(changed: &[RunOutcome], baseline: &[RunOutcome], maps: &[String], methods: &[RewardKind]) -> Result<String> {
    let mut md = String::from(
        "| map | method | seeds | changed arm: solved; time to solve, median and IQM [CI]; max success [CI]; evaluation, stochastic policy [CI] | baseline arm: the same | two-sided Mann–Whitney p | P(a changed-arm run solves later) |\n|---|---|---|---|---|---|---|\n",
    );
    for map in maps {
        for &method in methods {
            let a = select(changed, map, method);
            let seeds: Vec<u64> = a.iter().map(|r| r.seed).collect();
            let b: Vec<&RunOutcome> = select(baseline, map, method).into_iter().filter(|r| seeds.contains(&r.seed)).collect();
            if a.is_empty() || b.is_empty() {
                continue;
            }
            let (x, y): (Vec<f64>, Vec<f64>) = (a.iter().map(|r| r.time_to_solve).collect(), b.iter().map(|r| r.time_to_solve).collect());
            let (rx, ry) = (ranked_times(&a), ranked_times(&b));
            let test = rlstats::mann_whitney(&rx, &ry, Alternative::TwoSided).map_err(|e| stats_err("Mann–Whitney", e))?;
            let p_later = rlstats::probability_of_improvement(&rx, &ry).map_err(|e| stats_err("probability of improvement", e))?;
            let arm = |runs: &[&RunOutcome], t: &[f64]| -> Result<String> {
                let s = method_stats(runs, 0)?;
                let median = rlstats::median(t).map_err(|e| stats_err("median", e))?;
                let iqm = &s.time_to_solve_iqm;
                let evals: Vec<f64> = runs.iter().filter_map(|r| r.eval_stochastic).collect();
                let eval = if evals.is_empty() { "/".to_string() } else { fmt_rate_ci(&rate_ci(&evals, 0)?) };
                Ok(format!(
                    "{}/{} solved; {median:.0}, {:.0} [{:.0}, {:.0}]; {}; {eval}",
                    s.solved,
                    s.runs,
                    iqm.point,
                    iqm.lo,
                    iqm.hi,
                    fmt_rate_ci(&s.max_success_mean)
                ))
            };
            md.push_str(&format!(
                "| {map} | {} | {} | {} | {} | {:.4} | {p_later:.2} |\n",
                method.label(),
                a.len(),
                arm(&a, &x)?,
                arm(&b, &y)?,
                test.p_value
            ));
        }
    }
    let unit = TimeUnit::of_runs(changed.iter()).label();
    md.push_str(&format!("\nTime to solve: {unit} until 100 %, censored at the {unit} run. Exploratory: no correction, no verdict.\n"));
    Ok(md)
}

/// One panel per map: the Kaplan–Meier fraction of each method's runs solved by time t.
pub fn km_panels(runs: &[RunOutcome], maps: &[String], methods: &[RewardKind]) -> Vec<crate::report::figures::LineChart> {
    use crate::report::figures::LineChart;
    let axis = TimeUnit::of_runs(runs.iter()).axis();
    maps.iter()
        .map(|map| {
            let mut chart = LineChart::new(format!("time to solve: {map}"), axis, "fraction of runs solved").y_range(0.0, 1.05);
            for &method in methods {
                if let Some(series) = km_series(method.label(), &select(runs, map, method)) {
                    chart = chart.series(series);
                }
            }
            chart
        })
        .collect()
}

/// The Kaplan–Meier fraction of `runs` solved by time t as a step curve labelled
/// `label (n runs)`; `None` without runs.
pub fn km_series(label: &str, runs: &[&RunOutcome]) -> Option<crate::report::figures::Series> {
    let s = method_stats(runs, 0).ok()?;
    // a step curve: flat until each event time, then up
    let mut points = vec![(0.0, 0.0)];
    let mut last = 0.0;
    for p in &s.km {
        points.push((p.time, last));
        points.push((p.time, p.fraction_solved));
        last = p.fraction_solved;
    }
    Some(crate::report::figures::Series::new(format!("{label} ({} runs)", s.runs), points))
}

/// The mean over seeds of per-seed rates (success rates of evaluations), with its 95 % bootstrap CI
/// over the seeds.
pub fn rate_ci(rates: &[f64], seed: u64) -> Result<Interval> {
    rlstats::stratified_bootstrap_ci(&[rates.to_vec()], Aggregate::Mean.statistic(), RESAMPLES, 0.95, seed)
        .map_err(|e| stats_err("success rate", e))
}

/// `63 % [48, 77]`: a rate and its CI in percent.
pub fn fmt_rate_ci(i: &Interval) -> String {
    format!("{:.0} % [{:.0}, {:.0}]", 100.0 * i.point, 100.0 * i.lo, 100.0 * i.hi)
}

/// The pooled within-group standard deviation of ln(iterations to solve), over the groups (map,
/// method) with at least two solved runs: the spread a power analysis needs. `None` without such a group.
pub fn pooled_log_sigma(runs: &[RunOutcome]) -> Option<(f64, usize)> {
    let mut groups: std::collections::BTreeMap<(String, String), Vec<f64>> = Default::default();
    for r in runs.iter().filter(|r| r.solved) {
        groups.entry((r.map.clone(), r.method.label().to_string())).or_default().push(r.time_to_solve.ln());
    }
    let (mut ss, mut dof) = (0.0, 0usize);
    for logs in groups.values().filter(|g| g.len() >= 2) {
        let m = logs.iter().sum::<f64>() / logs.len() as f64;
        ss += logs.iter().map(|v| (v - m) * (v - m)).sum::<f64>();
        dof += logs.len() - 1;
    }
    (dof > 0).then(|| ((ss / dof as f64).sqrt(), dof))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn run(method: RewardKind, t: f64, solved: bool) -> RunOutcome {
        RunOutcome {
            map: "m".into(),
            method,
            seed: 0,
            max_success_rate: if solved { 1.0 } else { 0.5 },
            time_to_solve: t,
            time_unit: TimeUnit::Iterations,
            solved,
            eval_stochastic: Some(0.5),
            eval_mean: None,
        }
    }

    #[test]
    fn the_v1_t_map_1_comparison_gives_the_exact_mann_whitney_p() {
        let mnr: Vec<RunOutcome> = [340.0, 500.0, 230.0, 260.0, 330.0].map(|t| run(RewardKind::ErMnr, t, true)).to_vec();
        let er: Vec<RunOutcome> = [600.0, 380.0, 300.0, 910.0, 730.0].map(|t| run(RewardKind::Er, t, true)).to_vec();
        let (a, b): (Vec<&RunOutcome>, Vec<&RunOutcome>) = (mnr.iter().collect(), er.iter().collect());
        let (test, p_later) = fewer_iterations(&a, &b).unwrap();
        assert!((test.p_value - 12.0 / 252.0).abs() < 1e-12, "{}", test.p_value);
        assert!((p_later - 4.0 / 25.0).abs() < 1e-12);
        let s = method_stats(&a, 0).unwrap();
        assert_eq!((s.runs, s.solved), (5, 5));
        assert_eq!(s.iterations_solved_iqm.unwrap().point, 310.0);
        assert!((s.max_success_mean.point - 1.0).abs() < 1e-12);
        assert_eq!(s.km.last().unwrap().fraction_solved, 1.0);
    }

    #[test]
    fn censored_runs_stay_in_the_time_to_solve_and_out_of_the_solved_mean() {
        let runs = [run(RewardKind::Er, 400.0, true), run(RewardKind::Er, 600.0, true), run(RewardKind::Er, 1500.0, false)];
        let refs: Vec<&RunOutcome> = runs.iter().collect();
        let s = method_stats(&refs, 1).unwrap();
        assert_eq!(s.iterations_solved_mean.unwrap().point, 500.0);
        assert_eq!(s.time_to_solve_iqm.point, (400.0 + 600.0 + 1500.0) / 3.0);
        assert!((s.km.last().unwrap().fraction_solved - 2.0 / 3.0).abs() < 1e-12, "the censored run is never counted as solved");
    }

    #[test]
    fn rates_get_a_ci_over_seeds() {
        let ci = rate_ci(&[0.2, 0.4, 0.6], 3).unwrap();
        assert!((ci.point - 0.4).abs() < 1e-12 && ci.lo >= 0.2 && ci.hi <= 0.6 && ci.lo < ci.point && ci.point < ci.hi, "{ci:?}");
        assert_eq!(fmt_rate_ci(&rlstats::Interval { point: 0.634, lo: 0.48, hi: 0.771 }), "63 % [48, 77]");
        assert!(rate_ci(&[], 0).is_err(), "no seeds is an error, not a panic");
    }

    #[test]
    fn pooled_sigma_uses_within_group_spread_only() {
        // Two groups whose logs differ by a constant: the pooled σ ignores the shift between them.
        let mut runs: Vec<RunOutcome> = [100.0, 200.0].map(|t| run(RewardKind::Er, t, true)).to_vec();
        runs.extend([1000.0, 2000.0].map(|t| run(RewardKind::ErMnr, t, true)));
        runs.push(run(RewardKind::Mnr, 1500.0, false));
        let (sigma, dof) = pooled_log_sigma(&runs).unwrap();
        assert_eq!(dof, 2);
        assert!((sigma - (2f64.ln() / 2f64.sqrt())).abs() < 1e-12, "{sigma}");
    }

    #[test]
    fn an_ablation_compares_the_arms_on_the_seeds_both_ran() {
        let arm = |times: &[f64]| -> Vec<RunOutcome> {
            times.iter().enumerate().map(|(i, &t)| RunOutcome { seed: i as u64, ..run(RewardKind::ErMnr, t, t < 1500.0) }).collect()
        };
        let changed = arm(&[100.0, 110.0, 120.0, 130.0]);
        // the baseline ran 6 seeds; seeds 4 and 5 (fast) must be left out
        let baseline = arm(&[500.0, 510.0, 520.0, 1500.0, 1.0, 2.0]);
        let md = ablation_markdown(&changed, &baseline, &["m".to_string()], &[RewardKind::ErMnr]).unwrap();
        // all 4 changed-arm runs beat all 4 baseline runs: exact two-sided p = 2/C(8,4) = 2/70
        assert!(md.contains(&format!("{:.4}", 2.0 / 70.0)), "{md}");
        assert!(md.contains("| 4 | 4/4 solved;") && md.contains("| 3/4 solved;"), "{md}");
        assert!(md.contains("| 0.00 |"), "P(a changed-arm run solves later) is 0:\n{md}");
    }

    #[test]
    fn a_malformed_runs_csv_names_the_file_and_the_field() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("runs.csv");
        std::fs::write(&path, "map,method,seed,max_success_rate,iterations\nt_map_1,ER,0,1.5,600\n").unwrap();
        let e = read_runs_csv(&path, TimeUnit::Iterations).unwrap_err().to_string();
        assert!(e.contains("runs.csv") && e.contains("max_success_rate"), "{e}");
        std::fs::write(&path, "map,method,seed,max_success_rate,iterations\nt_map_1,XX,0,1,600\n").unwrap();
        let e = read_runs_csv(&path, TimeUnit::Iterations).unwrap_err().to_string();
        assert!(e.contains("runs.csv") && e.contains("method"), "{e}");
        // A table without env steps cannot give times in env steps.
        std::fs::write(&path, "map,method,seed,max_success_rate,iterations\nt_map_1,ER,0,1,600\n").unwrap();
        let e = read_runs_csv(&path, TimeUnit::EnvSteps).unwrap_err().to_string();
        assert!(e.contains("runs.csv") && e.contains("env_steps"), "{e}");
        std::fs::write(&path, "map,method,seed,max_success_rate,iterations,env_steps\nt_map_1,ER,0,1,600,12345\n").unwrap();
        let runs = read_runs_csv(&path, TimeUnit::EnvSteps).unwrap();
        assert_eq!((runs[0].time_to_solve, runs[0].time_unit, runs[0].solved), (12345.0, TimeUnit::EnvSteps, true));
    }
}
