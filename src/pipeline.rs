//! The steps every experiment shares: the cached Pre-data set, the cached pre-trained MN and
//! CAML, and the tables of finished runs.

use std::path::{Path, PathBuf};
use std::time::Instant;

use mnreward::{meta_train, pretrain, CamlTrainConfig, Dataset, History, PretrainConfig};
use shaping::RewardKind;

use crate::bridge::to_mn_dataset;
use crate::dataset::{self, CollectConfig, PreDataset};
use crate::error::{io_err, Result};
use crate::metrics::RunsSummary;
use crate::sweep::RunSummary;

/// The Pre-MAP held out of pre-training for leave-one-map-out validation.
pub const HELD_OUT_MAP: &str = "pre_map_5";

/// Loads the Pre-data set at `prefix`, collecting (with the default config, seed 0) and saving
/// it first if it is not there.
pub fn ensure_pre_data(prefix: &Path) -> Result<PreDataset> {
    match PreDataset::load(prefix) {
        Ok(d) => Ok(d),
        Err(e) => {
            tracing::info!(prefix = %prefix.display(), reason = %e, "collecting the Pre-data set");
            let mut d = dataset::collect(&CollectConfig::default(), &|_| {})?;
            d.save(prefix)?;
            Ok(d)
        }
    }
}

/// How much pre-training to do.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PretrainPlan {
    /// MN Adam steps (Algorithm 1).
    pub mn_iterations: usize,
    /// CAML meta steps.
    pub caml_iterations: usize,
    /// Seed of both.
    pub seed: u64,
}

impl Default for PretrainPlan {
    fn default() -> Self {
        PretrainPlan { mn_iterations: 600, caml_iterations: 200, seed: 0 }
    }
}

/// The pre-trained networks of an experiment: their paths and training curves.
#[derive(Debug, Clone)]
pub struct Pretrained {
    /// MN weights (config RON beside).
    pub mn: PathBuf,
    /// CAML weights (config RON beside).
    pub caml: PathBuf,
    /// MN curve (empty if loaded from cache).
    pub mn_history: History,
    /// CAML curve (empty if loaded from cache).
    pub caml_history: History,
    /// Seconds spent training (0 if cached).
    pub seconds: f64,
}

/// Returns the MN and CAML in `dir`, pre-training (and saving) whichever is missing.
pub fn ensure_pretrained(dir: &Path, data: &Dataset, plan: PretrainPlan) -> Result<Pretrained> {
    std::fs::create_dir_all(dir).map_err(io_err(dir))?;
    let (mn, caml) = (dir.join("mn.safetensors"), dir.join("caml.safetensors"));
    let t0 = Instant::now();
    let mut out =
        Pretrained { mn: mn.clone(), caml: caml.clone(), mn_history: History::default(), caml_history: History::default(), seconds: 0.0 };
    if mnreward::MatchingNetwork::load(&mn).is_err() {
        let mut cfg = PretrainConfig {
            val_map: Some(HELD_OUT_MAP.into()),
            seed: plan.seed,
            iterations: plan.mn_iterations,
            ..PretrainConfig::default()
        };
        cfg.model.seed = plan.seed;
        let (model, history) = pretrain(
            data,
            &cfg,
            |e| tracing::info!(iteration = e.iteration, loss = e.loss, accuracy = e.accuracy, val_accuracy = ?e.val_accuracy, "MN pre-training"),
        )?;
        model.save(&mn)?;
        let csv = dir.join("mn_history.csv");
        crate::atomic::write(&csv, history.to_csv().as_bytes()).map_err(io_err(&csv))?;
        out.mn_history = history;
    }
    if mnreward::Caml::load(&caml).is_err() {
        let cfg = CamlTrainConfig {
            val_map: Some(HELD_OUT_MAP.into()),
            seed: plan.seed,
            iterations: plan.caml_iterations,
            ..CamlTrainConfig::default()
        };
        let (model, history) = meta_train(
            data,
            &cfg,
            |e| tracing::info!(iteration = e.iteration, loss = e.loss, accuracy = e.accuracy, val_accuracy = ?e.val_accuracy, "CAML meta-training"),
        )?;
        model.save(&caml)?;
        let csv = dir.join("caml_history.csv");
        crate::atomic::write(&csv, history.to_csv().as_bytes()).map_err(io_err(&csv))?;
        out.caml_history = history;
    }
    out.seconds = t0.elapsed().as_secs_f64();
    // Cached networks: their curves come from the CSVs written beside them.
    if out.mn_history.entries.is_empty() {
        out.mn_history = read_history_csv(&dir.join("mn_history.csv")).unwrap_or_default();
    }
    if out.caml_history.entries.is_empty() {
        out.caml_history = read_history_csv(&dir.join("caml_history.csv")).unwrap_or_default();
    }
    Ok(out)
}

/// Reads a training curve written by [`History::to_csv`] (the pre-training caches keep them).
pub fn read_history_csv(path: &Path) -> Result<History> {
    let text = std::fs::read_to_string(path).map_err(io_err(path))?;
    let bad = |line: usize, what: &str| crate::Error::Config { file: path.display().to_string(), message: format!("line {line}: {what}") };
    let mut entries = Vec::new();
    for (i, line) in text.lines().enumerate().skip(1) {
        let f: Vec<&str> = line.split(',').collect();
        if f.len() != 7 {
            return Err(bad(i + 1, "expected 7 columns"));
        }
        let num = |k: usize| f[k].parse::<f64>().map_err(|_| bad(i + 1, "not a number"));
        let opt = |k: usize| if f[k].is_empty() { Ok(None) } else { num(k).map(|v| Some(v as f32)) };
        entries.push(mnreward::LogEntry {
            iteration: num(0)? as usize,
            loss: num(1)? as f32,
            accuracy: num(2)? as f32,
            val_loss: opt(3)?,
            val_accuracy: opt(4)?,
            grad_norm: num(5)? as f32,
            elapsed_s: num(6)?,
        });
    }
    Ok(History { entries })
}

/// The Pre-data set as matching-network trajectories, collected first if needed.
pub fn ensure_mn_data(prefix: &Path) -> Result<Dataset> {
    Ok(to_mn_dataset(&ensure_pre_data(prefix)?))
}

/// Table-2 rows: per map and method, the mean maximum success rate and training iterations.
pub fn table_rows(summaries: &[RunSummary], maps: &[String], methods: &[RewardKind]) -> Vec<(String, RewardKind, RunsSummary)> {
    let mut rows = Vec::new();
    for map in maps {
        for &method in methods {
            let runs: Vec<crate::metrics::SuccessTracker> = summaries
                .iter()
                .filter(|s| &s.spec.map == map && s.spec.method == method)
                .map(|s| {
                    let mut t = crate::metrics::SuccessTracker::new();
                    // Rebuild the tracker's curve from the summary (outcomes are not needed here).
                    t.set_curve(s.curve.clone());
                    t
                })
                .collect();
            if !runs.is_empty() {
                rows.push((crate::experiment::map_label(map), method, RunsSummary::of(&runs)));
            }
        }
    }
    rows
}

/// Table-2 rows as Markdown and CSV (one row per map and method).
pub fn format_table(rows: &[(String, RewardKind, RunsSummary)]) -> (String, String) {
    let mut md = String::from("| map | method | runs | average maximum success rate | average training iterations | runs reaching 100 % |\n|---|---|---|---|---|---|\n");
    let mut csv = String::from("map,method,runs,mean_max_success_rate,mean_training_iterations,solved_runs\n");
    for (map, method, s) in rows {
        md.push_str(&format!(
            "| {map} | {} | {} | {} | {} | {} |\n",
            method.label(),
            s.runs,
            fmt_rate(s.mean_max_success_rate),
            fmt_iterations(s.mean_training_iterations),
            s.solved_runs
        ));
        csv.push_str(&format!(
            "{map},{},{},{},{},{}\n",
            method.label(),
            s.runs,
            s.mean_max_success_rate,
            s.mean_training_iterations.map(|v| v.to_string()).unwrap_or_default(),
            s.solved_runs
        ));
    }
    (md, csv)
}

/// Formats a rate as a percentage, and training iterations as the paper does ("/" for none).
pub fn fmt_rate(r: f64) -> String {
    format!("{:.0} %", 100.0 * r)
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
            crate::atomic::write(&target, &bytes).map_err(io_err(&target))?;
        }
    }
    Ok(())
}
