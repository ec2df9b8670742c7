//! Reports: the paper's tables of finished runs (Table 2 and the like, in Markdown and CSV),
//! the [`figures`], and publishing them into `docs/`.

pub mod ceiling;
pub mod claims;
pub mod end_states;
pub mod figures;
pub mod mover;
pub mod stats;
pub mod transfer;
pub mod weight;

use std::path::Path;

use shaping::RewardKind;

use crate::config::{map_label, ExperimentConfig};
use crate::error::{io_err, Result};
use crate::metrics::{RunsSummary, SuccessTracker};
use crate::run::{collect_finished, RunSummary};

/// One panel per map: the recorded success-rate curve of every method, the mean over its runs
/// with a 95 % bootstrap CI band of that mean (Fig. 10 of the paper). `title` prefixes each panel's map name.
pub fn success_rate_panels(summaries: &[RunSummary], maps: &[String], methods: &[RewardKind], title: &str) -> Vec<figures::LineChart> {
    let mut panels = Vec::new();
    for map in maps {
        let label = map_label(map);
        let mut chart = figures::LineChart::new(format!("{title}{label}"), "iteration", "success rate (last 25)").y_range(0.0, 1.05);
        for &method in methods {
            let curves: Vec<figures::Points> = summaries
                .iter()
                .filter(|s| map_label(&s.spec.map) == label && s.spec.method == method)
                .map(|s| s.curve.iter().map(|&(i, r)| (i as f64, r)).collect())
                .collect();
            if curves.iter().all(|c| c.is_empty()) {
                continue;
            }
            let (mean, band) = figures::mean_and_ci_band(&curves, 0);
            let series_label = format!("{} (mean of {}, band = 95 % CI)", method.label(), curves.len());
            chart = chart.series(figures::Series { label: series_label, points: mean, band: Some(band) });
        }
        panels.push(chart);
    }
    panels
}

/// A Table-2 style report of an experiment's finished runs (whichever shards wrote them):
/// Markdown, CSV, and the number of runs not finished yet.
pub fn experiment_report(config: &ExperimentConfig) -> Result<(String, String, usize)> {
    let (done, missing) = collect_finished(config)?;
    let rows = table_rows(&done, &config.maps, &config.methods);
    let (md, csv) = format_table(&rows);
    Ok((md, csv, missing))
}

/// The success-rate curves of an experiment's finished runs, one panel per map, as PNG at `path`
/// (with the curve data as CSV beside it, same stem).
pub fn experiment_curves(config: &ExperimentConfig, path: &Path) -> Result<()> {
    let (done, _) = collect_finished(config)?;
    let panels = success_rate_panels(&done, &config.maps, &config.methods, &format!("{}: ", config.name));
    figures::save_panels(path, &panels, 620, 420)
}

/// The statistics of an experiment's finished runs (docs/PROTOCOL.md): Markdown, and the
/// Kaplan–Meier panels of the fraction of runs solved by time t (iterations, or env steps where
/// the budget is in env steps).
pub fn experiment_statistics(config: &ExperimentConfig) -> Result<(String, Vec<figures::LineChart>)> {
    let (done, _) = collect_finished(config)?;
    let unit = stats::TimeUnit::of(&config.train);
    let runs: Vec<stats::RunOutcome> = done.iter().map(|s| stats::RunOutcome::new(s, unit)).collect();
    let maps: Vec<String> = config.maps.iter().map(|m| map_label(m).to_string()).collect();
    Ok((stats::statistics_markdown(&runs, &maps, &config.methods)?, stats::km_panels(&runs, &maps, &config.methods)))
}

/// An ablation's comparison of the experiment `changed` with the experiment `baseline` on the
/// seeds both ran (docs/PROTOCOL.md): Markdown, and Kaplan–Meier panels with both arms per method.
pub fn ablation_statistics(changed: &ExperimentConfig, baseline: &ExperimentConfig) -> Result<(String, Vec<figures::LineChart>)> {
    let outcomes = |config: &ExperimentConfig| -> Result<Vec<stats::RunOutcome>> {
        let unit = stats::TimeUnit::of(&config.train);
        Ok(collect_finished(config)?.0.iter().map(|s| stats::RunOutcome::new(s, unit)).collect())
    };
    let (a, b) = (outcomes(changed)?, outcomes(baseline)?);
    let seeds: Vec<u64> = a.iter().map(|r| r.seed).collect();
    let b: Vec<stats::RunOutcome> = b.into_iter().filter(|r| seeds.contains(&r.seed)).collect();
    let maps: Vec<String> = changed.maps.iter().map(|m| map_label(m).to_string()).collect();
    let md = stats::ablation_markdown(&a, &b, &maps, &changed.methods)?;
    // one panel per method, both arms on it
    let mut panels = Vec::new();
    for &method in &changed.methods {
        let mut chart = figures::LineChart::new(format!("{}: time to solve", method.label()), "iteration", "fraction of runs solved")
            .y_range(0.0, 1.05);
        for (arm, name) in [(&a, &changed.name), (&b, &baseline.name)] {
            let runs: Vec<&stats::RunOutcome> = arm.iter().filter(|r| r.method == method).collect();
            if let Some(series) = stats::km_series(name, &runs) {
                chart = chart.series(series);
            }
        }
        panels.push(chart);
    }
    Ok((md, panels))
}

/// Table-2 rows: per map and method, the mean maximum success rate and training iterations.
pub fn table_rows(summaries: &[RunSummary], maps: &[String], methods: &[RewardKind]) -> Vec<(String, RewardKind, RunsSummary)> {
    let mut rows = Vec::new();
    for map in maps {
        for &method in methods {
            let runs: Vec<SuccessTracker> = summaries
                .iter()
                .filter(|s| &s.spec.map == map && s.spec.method == method)
                .map(|s| {
                    let mut t = SuccessTracker::new();
                    // Rebuild the tracker's curve from the summary (outcomes are not needed here).
                    t.set_curve(s.curve.clone());
                    t
                })
                .collect();
            if !runs.is_empty() {
                rows.push((map_label(map), method, RunsSummary::of(&runs)));
            }
        }
    }
    rows
}

/// The columns of [`runs_csv`], after any the caller puts first.
pub const RUNS_CSV_HEADER: [&str; 10] = [
    "map",
    "method",
    "seed",
    "max_success_rate",
    "training_iterations",
    "iterations",
    "eval_success_rate",
    "eval_stochastic_success_rate",
    "wall_seconds",
    "env_steps",
];

/// One row per run (the per-run table behind every claim, which `stats::read_runs_csv` reads
/// back): `lead` gives each run's leading cells under `lead_header` (e.g. which start a transfer
/// run had), then the columns of [`RUNS_CSV_HEADER`].
pub fn runs_csv(summaries: &[RunSummary], lead_header: &[&str], lead: impl Fn(&RunSummary) -> Vec<String>) -> String {
    let rows = summaries.iter().map(|s| {
        let mut row = lead(s);
        row.extend([
            map_label(&s.spec.map).to_string(),
            s.spec.method.label().to_string(),
            s.spec.seed.to_string(),
            s.max_success_rate.to_string(),
            s.training_iterations.map(|v| v.to_string()).unwrap_or_default(),
            s.iterations.to_string(),
            s.eval.success_rate.to_string(),
            s.eval_stochastic.as_ref().map(|e| e.success_rate.to_string()).unwrap_or_default(),
            format!("{:.1}", s.wall_seconds),
            s.env_steps.to_string(),
        ]);
        row
    });
    let header: Vec<&str> = lead_header.iter().copied().chain(RUNS_CSV_HEADER).collect();
    crate::output::csv_text(&header, rows)
}

/// Table-2 rows as Markdown and CSV (one row per map and method).
pub fn format_table(rows: &[(String, RewardKind, RunsSummary)]) -> (String, String) {
    let mut md = String::from(
        "| map | method | runs | average maximum success rate | average training iterations | runs reaching 100 % |\n|---|---|---|---|---|---|\n",
    );
    let mut cells = Vec::with_capacity(rows.len());
    for (map, method, s) in rows {
        md.push_str(&format!(
            "| {map} | {} | {} | {} | {} | {} |\n",
            method.label(),
            s.runs,
            fmt_rate(s.mean_max_success_rate),
            fmt_iterations(s.mean_training_iterations),
            s.solved_runs
        ));
        let iterations = s.mean_training_iterations.map(|v| v.to_string()).unwrap_or_default();
        let row = vec![
            map.clone(),
            method.label().to_string(),
            s.runs.to_string(),
            s.mean_max_success_rate.to_string(),
            iterations,
            s.solved_runs.to_string(),
        ];
        cells.push(row);
    }
    let header = ["map", "method", "runs", "mean_max_success_rate", "mean_training_iterations", "solved_runs"];
    (md, crate::output::csv_text(&header, cells))
}

/// Formats a rate as a percentage, and training iterations as the paper does ("/" for none).
pub fn fmt_rate(r: f64) -> String {
    format!("{:.0} %", 100.0 * r)
}

/// A bound of a ratio's CI, which may be infinite (a resample without a ceiling gain).
pub fn fmt_bound(x: f64) -> String {
    if x.is_finite() {
        format!("{x:.2}")
    } else if x > 0.0 {
        "+∞".into()
    } else {
        "−∞".into()
    }
}

/// The resamples of an R without a ceiling gain, exactly: "255 of 10000 (2.55 %)". The share decides whether
/// R's CI is bounded (2.5 % or more unbounds it), so it is never rounded into the threshold.
pub fn fmt_degenerate(r: &rlstats::Recovery) -> String {
    format!("{} of {} ({} %)", r.degenerate_resamples, r.resamples, 100.0 * r.degenerate_fraction)
}

/// "/" when no run succeeded, else the mean rounded.
pub fn fmt_iterations(i: Option<f64>) -> String {
    i.map_or("/".to_string(), |v| format!("{v:.0}"))
}

/// Copies `out/figures` and `out/tables` into `dir/figures` and `dir/tables` (atomically per file).
pub fn publish(out: &Path, dir: &Path) -> Result<()> {
    for sub in ["figures", "tables"] {
        let (from, to) = (out.join(sub), dir.join(sub));
        std::fs::create_dir_all(&to).map_err(io_err(&to))?;
        for entry in std::fs::read_dir(&from).map_err(io_err(&from))? {
            let path = entry.map_err(io_err(&from))?.path();
            let bytes = std::fs::read(&path).map_err(io_err(&path))?;
            let target = to.join(path.file_name().unwrap_or_default());
            crate::output::write(&target, &bytes).map_err(io_err(&target))?;
        }
    }
    Ok(())
}
