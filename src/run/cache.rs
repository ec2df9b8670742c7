//! The steps every experiment shares, cached on disk: the Pre-data set and the pre-trained MN
//! and CAML.

use std::path::{Path, PathBuf};
use std::time::Instant;

use mnreward::{meta_train, pretrain, CamlTrainConfig, Dataset, History, PretrainConfig};

use crate::error::{io_err, Result};
use crate::rollout::to_mn_dataset;
use planners::dataset::{self, CollectConfig, PreDataset};

/// The Pre-MAP that `pretrain_mn`'s diagnostic networks hold out for leave-one-map-out validation
/// (Figs. 5 and 6). The networks the experiments use see every Pre-MAP, as the paper's do.
pub const HELD_OUT_MAP: &str = "pre_map_5";

/// Loads the Pre-data set at `prefix`, collecting (with the default config, seed 2020) and saving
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

/// How much pre-training to do, and on what. Saved beside the networks (`plan.ron`): a cache made
/// with another plan is trained again, never silently reused.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct PretrainPlan {
    /// MN Adam steps (Algorithm 1).
    pub mn_iterations: usize,
    /// CAML meta steps.
    pub caml_iterations: usize,
    /// Seed of both.
    pub seed: u64,
    /// A Pre-MAP held out for validation (`None`: train on all of them, as the paper does).
    pub hold_out: Option<String>,
    /// What history both encoders see (the window-vs-episode ablation of docs/PROTOCOL.md).
    #[serde(default)]
    pub history: mnreward::HistoryMode,
}

impl Default for PretrainPlan {
    fn default() -> Self {
        PretrainPlan { mn_iterations: 600, caml_iterations: 200, seed: 0, hold_out: None, history: mnreward::HistoryMode::Window }
    }
}

/// File name of the saved plan in a pre-training directory.
pub const PLAN_FILE: &str = "plan.ron";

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
    let plan_path = dir.join(PLAN_FILE);
    let same_plan = std::fs::read_to_string(&plan_path).ok().and_then(|t| ron::from_str::<PretrainPlan>(&t).ok()).as_ref() == Some(&plan);
    if !same_plan {
        tracing::info!(dir = %dir.display(), "no pre-training of this plan cached: training both networks");
    }
    let mut trained = false;
    if !same_plan || mnreward::MatchingNetwork::load(&mn).is_err() {
        trained = true;
        let mut cfg =
            PretrainConfig { val_map: plan.hold_out.clone(), seed: plan.seed, iterations: plan.mn_iterations, ..PretrainConfig::default() };
        cfg.model.seed = plan.seed;
        cfg.model.encoder.history = plan.history;
        let (model, history) = pretrain(
            data,
            &cfg,
            |e| tracing::info!(iteration = e.iteration, loss = e.loss, accuracy = e.accuracy, val_accuracy = ?e.val_accuracy, "MN pre-training"),
        )?;
        model.save(&mn)?;
        let csv = dir.join("mn_history.csv");
        crate::output::write(&csv, history.to_csv().as_bytes()).map_err(io_err(&csv))?;
        out.mn_history = history;
    }
    if !same_plan || mnreward::Caml::load(&caml).is_err() {
        trained = true;
        let mut cfg = CamlTrainConfig {
            val_map: plan.hold_out.clone(),
            seed: plan.seed,
            iterations: plan.caml_iterations,
            ..CamlTrainConfig::default()
        };
        cfg.model.encoder.history = plan.history;
        let (model, history) = meta_train(
            data,
            &cfg,
            |e| tracing::info!(iteration = e.iteration, loss = e.loss, accuracy = e.accuracy, val_accuracy = ?e.val_accuracy, "CAML meta-training"),
        )?;
        model.save(&caml)?;
        let csv = dir.join("caml_history.csv");
        crate::output::write(&csv, history.to_csv().as_bytes()).map_err(io_err(&csv))?;
        out.caml_history = history;
    }
    // Written last: a crash before this leaves no plan, so the next call trains again.
    crate::output::write(&plan_path, crate::output::to_ron(&plan).as_bytes()).map_err(io_err(&plan_path))?;
    out.seconds = if trained { t0.elapsed().as_secs_f64() } else { 0.0 };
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
    /// One row of `History::to_csv`; empty validation cells are `None`.
    #[derive(serde::Deserialize)]
    struct Row {
        iteration: usize,
        loss: f32,
        accuracy: f32,
        val_loss: Option<f32>,
        val_accuracy: Option<f32>,
        grad_norm: f32,
        elapsed_s: f64,
    }
    let mut reader = csv::Reader::from_path(path).map_err(|e| csv_error(path, e))?;
    let mut entries = Vec::new();
    for row in reader.deserialize::<Row>() {
        let r = row.map_err(|e| csv_error(path, e))?;
        entries.push(mnreward::LogEntry {
            iteration: r.iteration,
            loss: r.loss,
            accuracy: r.accuracy,
            val_loss: r.val_loss,
            val_accuracy: r.val_accuracy,
            grad_norm: r.grad_norm,
            elapsed_s: r.elapsed_s,
        });
    }
    Ok(History { entries })
}

fn csv_error(path: &Path, e: csv::Error) -> crate::Error {
    let line = e.position().map_or(String::new(), |p| format!("line {}: ", p.line()));
    crate::Error::Config { file: path.display().to_string(), message: format!("{line}{e}") }
}

/// The Pre-data set at `prefix` as matching-network trajectories (it must exist).
pub fn load_mn_data(prefix: &Path) -> Result<Dataset> {
    Ok(to_mn_dataset(&PreDataset::load(prefix)?))
}

/// The Pre-data set as matching-network trajectories, collected first if needed.
pub fn ensure_mn_data(prefix: &Path) -> Result<Dataset> {
    Ok(to_mn_dataset(&ensure_pre_data(prefix)?))
}

/// The networks the protocols' configs name: the Pre-data set (`data/pre_dataset`), the
/// pre-trained MN (`results/pretrain`) and the random-weight MN (`results/pretrain_random`), each
/// made if missing; with `smoke`, tiny pre-trained networks under `out` instead (the tests).
#[derive(Debug, Clone)]
pub struct ProtocolNetworks {
    /// The Pre-data set's path prefix.
    pub data_prefix: PathBuf,
    /// The pre-trained MN and CAML.
    pub pretrained: Pretrained,
    /// The random-weight MN and CAML (0 iterations).
    pub random: Pretrained,
}

impl ProtocolNetworks {
    /// Makes (or finds) the networks; see [`ProtocolNetworks`].
    pub fn ensure(smoke: bool, out: &Path) -> Result<ProtocolNetworks> {
        let data_prefix = PathBuf::from("data/pre_dataset");
        let data = ensure_mn_data(&data_prefix)?;
        let (plan, mn_dir, random_dir) = if smoke {
            (
                PretrainPlan { mn_iterations: 20, caml_iterations: 10, ..Default::default() },
                out.join("pretrain"),
                out.join("pretrain_random"),
            )
        } else {
            (PretrainPlan::default(), PathBuf::from("results/pretrain"), PathBuf::from("results/pretrain_random"))
        };
        let pretrained = ensure_pretrained(&mn_dir, &data, plan)?;
        let random = ensure_pretrained(&random_dir, &data, PretrainPlan { mn_iterations: 0, caml_iterations: 0, ..Default::default() })?;
        Ok(ProtocolNetworks { data_prefix, pretrained, random })
    }

    /// Points `config`'s MN at these networks where it names the protocol's (a smoke run's tiny
    /// networks stand in for them).
    pub fn substitute(&self, config: &mut crate::config::ExperimentConfig) {
        if config.train.mn.checkpoint == Path::new("results/pretrain/mn.safetensors") {
            config.train.mn.checkpoint = self.pretrained.mn.clone();
        } else if config.train.mn.checkpoint == Path::new("results/pretrain_random/mn.safetensors") {
            config.train.mn.checkpoint = self.random.mn.clone();
        }
    }
}
