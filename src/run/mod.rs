//! Running experiments (the [`cache`] of the Pre-data set and the pre-trained networks, then every
//! run): building each run's potential network, training, evaluating, writing the
//! run directory atomically, skipping runs that already finished, and running independent runs
//! in parallel with progress bars.
//!
//! A run directory holds `config.ron` (the run and its settings, seed included), `metrics.csv`
//! (the recorded success-rate curve), `iterations.csv` (one row per episode), `policy/` (the PPO
//! checkpoint), `potential.safetensors` (the fine-tuned MN or adapted CAML, if any), `eval.ron`
//! and, written last, `summary.ron`: a directory with `summary.ron` is finished and is skipped
//! when the experiment is run again.

pub mod cache;

use std::path::Path;
use std::sync::Arc;

use indicatif::{MultiProgress, ProgressBar, ProgressDrawTarget, ProgressStyle};
use mnreward::Dataset;
use serde::{Deserialize, Serialize};

use crate::config::{ExperimentConfig, RunSpec, TrainConfig};
use crate::error::{io_err, Error, Result};
use crate::train::{
    build_potential, evaluate_on_maps_with, train_run_checkpointed, Checkpoints, Evaluation, IterationLog, ReferencePaths, TrainedRun,
};

/// The command line the paper's experiment examples share (`static_maps`, `dynamic_map`). The
/// defaults are the examples' protocol of docs/PROTOCOL.md: the v2 maps, the gazebo world, 20 seeds
/// (10 for MNR), [`PROTOCOL_ENV_STEPS`] env steps per run; `--budget episodes` is protocol v2 as
/// it was run, and `--maps v1 --world ideal --seeds 5 --budget episodes` the original set-up of
/// docs/studies/earlier.md.
#[derive(Debug, Clone, clap::Args)]
pub struct ExampleArgs {
    /// A demonstration in about 3 minutes on 2 cores: T-MAP 1 only, 3 seeds (MNR 2), up to
    /// 1000 iterations, with the full pre-trained networks; ER and ER+MNR reach a visible success rate.
    #[arg(long)]
    pub quick: bool,
    /// One seed and 40 iterations with tiny pre-trained networks: checks that every table and
    /// figure is written, and learns nothing (what the tests run).
    #[arg(long, conflicts_with = "quick")]
    pub smoke: bool,
    /// Output directory [default: results/EXAMPLE, with _v1, _ideal and _quick after the
    /// non-default choices].
    #[arg(long, value_name = "DIR")]
    pub out: Option<std::path::PathBuf>,
    /// Also copy the figures and tables to DIR.
    #[arg(long, value_name = "DIR")]
    pub publish: Option<std::path::PathBuf>,
    /// Training runs at once.
    #[arg(long, value_name = "N", default_value_t = 2)]
    pub jobs: usize,
    /// The map set: the reconstructed maps of v1, or the v2 maps built from the paper's criteria
    /// (docs/PROTOCOL.md).
    #[arg(long, value_parser = ["v1", "v2"], default_value = "v2")]
    pub maps: String,
    /// The world profile of training and evaluation; see docs/world.md.
    #[arg(long, value_parser = ["ideal", "gazebo"], default_value = "gazebo")]
    pub world: String,
    /// Training seeds per method (0..N), from the power analysis of docs/PROTOCOL.md; MNR, the
    /// negative control, uses at most half as many.
    #[arg(long, value_name = "N", default_value_t = 20)]
    pub seeds: u64,
    /// The budget of each training run: `env-steps`, the examples' protocol ([`PROTOCOL_ENV_STEPS`]
    /// env steps, docs/PROTOCOL.md, "The examples' budget in env steps"), or `episodes`, protocol
    /// v2 as it was run (1500 iterations). `--quick` and `--smoke` keep their own budgets.
    #[arg(long, value_parser = ["env-steps", "episodes"], default_value = "env-steps")]
    pub budget: String,
}

/// The env-step budget of each run in the examples' protocol (docs/PROTOCOL.md, "The examples'
/// budget in env steps"): the largest multiple of 5000 whose predicted wall time for both
/// examples, from protocol v2's logged runs, was at most 30 minutes on 2 cores.
pub const PROTOCOL_ENV_STEPS: u64 = 35_000;

impl ExampleArgs {
    /// `--out`, or [`ExampleArgs::default_out`].
    pub fn out_dir(&self, name: &str) -> std::path::PathBuf {
        self.out.clone().unwrap_or_else(|| self.default_out(name))
    }

    /// `results/NAME`, with `_v1` after `--maps v1`, `_ideal` after `--world ideal`, and `_quick`,
    /// `_smoke` or (`--budget episodes`) `_episodes` after those: where the example NAME writes
    /// with these choices.
    pub fn default_out(&self, name: &str) -> std::path::PathBuf {
        let maps = if self.maps == "v1" { "_v1" } else { "" };
        let world = if self.world == "ideal" { "_ideal" } else { "" };
        let scale = match self.scale() {
            Scale::Full if self.budget == "episodes" => "_episodes",
            Scale::Full => "",
            Scale::Quick => "_quick",
            Scale::Smoke => "_smoke",
        };
        std::path::PathBuf::from("results").join(format!("{name}{maps}{world}{scale}"))
    }

    /// Which of the three sizes was asked for.
    pub fn scale(&self) -> Scale {
        if self.smoke {
            Scale::Smoke
        } else if self.quick {
            Scale::Quick
        } else {
            Scale::Full
        }
    }

    /// The pre-training plan and where its networks are cached: the full plan in
    /// `results/pretrain`, shared by the examples and `pretrain_mn`, except with `--smoke`, whose
    /// tiny networks stay in `OUT/pretrain`.
    pub fn pretraining(&self, out: &std::path::Path) -> (cache::PretrainPlan, std::path::PathBuf) {
        match self.scale() {
            Scale::Smoke => (cache::PretrainPlan { mn_iterations: 20, caml_iterations: 10, ..Default::default() }, out.join("pretrain")),
            Scale::Quick | Scale::Full => (cache::PretrainPlan::default(), std::path::PathBuf::from("results/pretrain")),
        }
    }

    /// Applies the size to the training settings (budget, evaluation episodes, CAML positives),
    /// and returns the episodes of each transfer evaluation (Tables 3 and 4).
    pub fn apply_scale(&self, train: &mut TrainConfig) -> usize {
        match self.scale() {
            Scale::Smoke => {
                train.max_iterations = 40;
                train.eval.episodes = 3;
                train.caml.expert_positives = 2;
                10
            }
            Scale::Quick => {
                train.max_iterations = 1000;
                train.eval.episodes = 50;
                50
            }
            Scale::Full => {
                if self.budget == "env-steps" {
                    train.max_env_steps = Some(PROTOCOL_ENV_STEPS);
                    // Every episode takes at least one step, so only the env-step budget binds.
                    train.max_iterations = PROTOCOL_ENV_STEPS as usize;
                }
                100
            }
        }
    }

    /// The `--world` as a `train.world` section.
    pub fn world_section(&self) -> Option<navsim::world::WorldSection> {
        let preset = if self.world == "gazebo" { navsim::WorldPreset::Gazebo } else { navsim::WorldPreset::Ideal };
        Some(navsim::world::WorldSection { preset, ..Default::default() })
    }

    /// The built-in map of the chosen set standing for the paper's map `base` (`t_map_1`, …,
    /// `dynamic_map`): `base` itself in v1, `base_v2` in v2.
    pub fn map(&self, base: &str) -> String {
        if self.maps == "v1" {
            base.to_string()
        } else {
            format!("{base}_v2")
        }
    }

    /// The training seeds of a method: `0..--seeds` (3 with `--quick`, 1 with `--smoke`); MNR,
    /// the negative control, half as many, at least 1.
    pub fn seeds_for(&self, method: shaping::RewardKind) -> Vec<u64> {
        let n = match self.scale() {
            Scale::Smoke => 1,
            Scale::Quick => 3,
            Scale::Full => self.seeds,
        };
        let n = if method == shaping::RewardKind::Mnr { n.div_ceil(2) } else { n };
        (0..n.max(1)).collect()
    }
}

/// A run's budget as the examples' logs state it.
pub fn budget_text(train: &TrainConfig) -> String {
    match train.max_env_steps {
        Some(steps) => format!("{steps} env steps (training stops earlier at 100 %)"),
        None => format!("{} iterations (training stops earlier at 100 %)", train.max_iterations),
    }
}

/// The three sizes of an experiment example.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Scale {
    /// The protocol (docs/PROTOCOL.md).
    Full,
    /// `--quick`: a few minutes, a visible effect.
    Quick,
    /// `--smoke`: seconds; every output written, nothing learnt.
    Smoke,
}

/// What a finished run reports (`summary.ron`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunSummary {
    /// The run.
    pub spec: RunSpec,
    /// Maximum recorded success rate.
    pub max_success_rate: f64,
    /// Iteration of the first maximum (None: never succeeded).
    pub training_iterations: Option<usize>,
    /// Iterations run.
    pub iterations: usize,
    /// Whether it reached 100 %.
    pub solved: bool,
    /// Environment steps.
    pub env_steps: u64,
    /// Wall time of training (s).
    pub wall_seconds: f64,
    /// The recorded curve: (iteration, success rate).
    pub curve: Vec<(usize, f64)>,
    /// Evaluation after training (the policy mean unless `train.eval.stochastic`).
    pub eval: Evaluation,
    /// Evaluation after training with sampled actions, over the same episode seeds (`None` in runs
    /// finished before issue 15).
    #[serde(default)]
    pub eval_stochastic: Option<Evaluation>,
}

fn write_text(path: &Path, text: &str) -> Result<()> {
    crate::output::write(path, text.as_bytes()).map_err(io_err(path))
}

/// Removes what a run killed in the middle of a write left in its directory: the temporary files of
/// the atomic writes, which a kill stops before their rename. Without this a run killed and trained
/// again keeps a half-made file beside the whole ones.
fn remove_interrupted_writes(dir: &Path) -> Result<()> {
    for entry in std::fs::read_dir(dir).map_err(io_err(dir))? {
        let entry = entry.map_err(io_err(dir))?;
        let path = entry.path();
        let kind = entry.file_type().map_err(io_err(&path))?; // a symlink is neither: never followed
        if kind.is_dir() {
            remove_interrupted_writes(&path)?;
        } else if kind.is_file() && is_interrupted_write(&entry.file_name()) {
            std::fs::remove_file(&path).map_err(io_err(&path))?;
        }
    }
    Ok(())
}

/// Whether `name` is a temporary file of an atomic write: `atomic_output`'s names, or the `.tmp` and
/// six letters or digits of `tempfile::NamedTempFile::new_in`, which the writers used before it (a
/// protocol's runs are resumed by later binaries).
fn is_interrupted_write(name: &std::ffi::OsStr) -> bool {
    let old = name.to_str().and_then(|n| n.strip_prefix(".tmp"));
    atomic_output::is_temp_file_name(name) || old.is_some_and(|r| r.len() == 6 && r.bytes().all(|b| b.is_ascii_alphanumeric()))
}

fn to_ron<T: Serialize>(value: &T) -> String {
    ron::ser::to_string_pretty(value, ron::ser::PrettyConfig::default()).expect("plain data serialises")
}

/// CSV of the recorded success-rate curve: `iteration,success_rate`.
pub fn metrics_csv(run: &TrainedRun) -> String {
    crate::output::csv_rows(run.tracker.curve())
}

/// One row of `iterations.csv`.
#[derive(Serialize)]
struct IterationRow {
    iteration: usize,
    outcome: navsim::Outcome,
    steps: usize,
    #[serde(rename = "return")]
    episode_return: f32,
    arrival: f32,
    collision: f32,
    euclidean: f32,
    potential: f32,
    phi_first: f32,
    phi_mean: f32,
    phi_last: f32,
    success_rate: Option<f64>,
    policy_loss: f32,
    value_loss: f32,
    entropy: f32,
    approx_kl: f32,
    clip_fraction: f32,
    grad_norm: f32,
    explained_variance: f32,
    log_std_v: f32,
    log_std_w: f32,
    kl_stopped: bool,
    potential_updated: bool,
}

/// CSV with one row per iteration.
pub fn iterations_csv(logs: &[IterationLog]) -> String {
    let rows = logs.iter().map(|l| IterationRow {
        iteration: l.iteration,
        outcome: l.outcome,
        steps: l.steps,
        episode_return: l.episode_return,
        arrival: l.terms.arrival,
        collision: l.terms.collision,
        euclidean: l.terms.euclidean,
        potential: l.terms.potential,
        phi_first: l.phi_first,
        phi_mean: l.phi_mean,
        phi_last: l.phi_last,
        success_rate: l.success_rate,
        policy_loss: l.policy_loss,
        value_loss: l.value_loss,
        entropy: l.entropy,
        approx_kl: l.approx_kl,
        clip_fraction: l.clip_fraction,
        grad_norm: l.grad_norm,
        explained_variance: l.explained_variance,
        log_std_v: l.log_std[0],
        log_std_w: l.log_std[1],
        kl_stopped: l.kl_stopped,
        potential_updated: l.potential_updated,
    });
    crate::output::csv_rows(rows)
}

/// One row of `marks.csv`: a policy saved at an env-step mark, evaluated as the final policy is.
#[derive(Serialize)]
struct MarkRow {
    mark: u64,
    env_steps: u64,
    episodes: usize,
    success_rate: f64,
    collision_rate: f64,
    timeout_rate: f64,
    eval_episodes: usize,
    eval_seed: u64,
}

/// Evaluates every policy saved at a mark (`train.eval`'s episodes, seed and mode) on `maps`.
fn marks_csv(
    marks: &[crate::train::PolicyMark],
    maps: &[String],
    settings: &TrainConfig,
    references: &mut ReferencePaths,
) -> Result<String> {
    let mut rows = Vec::with_capacity(marks.len());
    for m in marks {
        let agent = ppo::PpoAgent::load(&m.dir)?;
        let (world, eval) = (settings.world.as_ref(), &settings.eval);
        let e = evaluate_on_maps_with(&agent, maps, world, eval.episodes, eval.stochastic, eval.seed, references)?;
        rows.push(MarkRow {
            mark: m.mark,
            env_steps: m.env_steps,
            episodes: m.episodes,
            success_rate: e.success_rate,
            collision_rate: e.collision_rate,
            timeout_rate: e.timeout_rate,
            eval_episodes: e.episodes,
            eval_seed: e.seed,
        });
    }
    Ok(crate::output::csv_rows(rows))
}

/// The summary of a finished run directory, if it has one.
pub fn finished_run(dir: &Path) -> Result<Option<RunSummary>> {
    let path = dir.join("summary.ron");
    if !path.exists() {
        return Ok(None);
    }
    let text = std::fs::read_to_string(&path).map_err(io_err(&path))?;
    ron::from_str(&text).map(Some).map_err(|e| Error::Config { file: path.display().to_string(), message: e.to_string() })
}

/// The checkpoints of a run directory.
pub fn run_checkpoints(spec: &RunSpec, settings: &TrainConfig, resume: bool) -> Checkpoints {
    Checkpoints { dir: spec.dir.join("checkpoint"), every: settings.checkpoint_every, resume }
}

/// Directory, inside a finished run, of its potential's final state (see
/// [`crate::train::SavablePotential::save_state`]).
pub const POTENTIAL_STATE: &str = "potential_state";

/// An error naming `config_path` with `message` unless the run it describes has the settings
/// `config_text`.
fn same_settings(config_path: &Path, config_text: &str, message: &str) -> Result<()> {
    let saved = std::fs::read_to_string(config_path).map_err(io_err(config_path))?;
    if saved == config_text {
        Ok(())
    } else {
        Err(Error::Config { file: config_path.display().to_string(), message: message.into() })
    }
}

/// Trains, evaluates and writes one run (or returns its summary if it already finished). The run
/// saves its whole state every `settings.checkpoint_every` iterations into `<dir>/checkpoint`;
/// with `resume` an unfinished run continues from its latest checkpoint (which must have been
/// made with the same settings), without it an unfinished run starts again from scratch.
pub fn run_one(
    spec: &RunSpec,
    settings: &TrainConfig,
    pre_data: Option<&Dataset>,
    resume: bool,
    observer: &mut dyn FnMut(&IterationLog),
) -> Result<RunSummary> {
    let config_path = spec.dir.join("config.ron");
    let config_text = to_ron(&(spec, settings.as_run()));
    if let Some(done) = finished_run(&spec.dir)? {
        // A finished run of other settings (another budget, say) must not stand in for this one.
        if config_path.exists() {
            same_settings(&config_path, &config_text, "this finished run was made with other settings than the experiment's now; use the same config, another output directory, or delete the run directory to train it again")?;
        }
        return Ok(done);
    }
    std::fs::create_dir_all(&spec.dir).map_err(io_err(&spec.dir))?;
    remove_interrupted_writes(&spec.dir)?;
    let checkpoints = run_checkpoints(spec, settings, resume);
    if checkpoints.latest()?.is_some() {
        if resume {
            // A checkpoint of other settings would silently splice two different runs.
            same_settings(&config_path, &config_text, "the run's checkpoint was made with other settings than the experiment's now; use the same config, or delete the run directory to start over")?;
        } else {
            tracing::warn!(dir = %checkpoints.dir.display(), "unfinished run: starting over (pass --resume to continue it)");
            std::fs::remove_dir_all(&checkpoints.dir).map_err(io_err(&checkpoints.dir))?;
        }
    }
    tracing::info!(map = %spec.map, method = %spec.method, seed = spec.seed, dir = %spec.dir.display(), resume, "run starts");
    write_text(&config_path, &config_text)?;
    let potential = build_potential(spec, settings, pre_data)?;
    let run = train_run_checkpointed(spec, settings, potential, observer, Some(&checkpoints))?;
    write_text(&spec.dir.join("metrics.csv"), &metrics_csv(&run))?;
    write_text(&spec.dir.join("iterations.csv"), &iterations_csv(&run.iterations))?;
    write_text(&spec.dir.join("updates.csv"), &crate::output::csv_rows(&run.updates))?;
    run.agent.save(spec.dir.join("policy"))?;
    if let Some(p) = &run.potential {
        p.save(&spec.dir.join("potential.safetensors"))?;
        // Everything the run changed in it (weights, support set, L′, RNG), so that figures can
        // score with the very φ the agent was shaped with at the end.
        p.save_state(&spec.dir.join(POTENTIAL_STATE))?;
    }
    // A run trained on a map pool is evaluated on its pool, one map after another.
    let eval_maps = if settings.train_maps.is_empty() { std::slice::from_ref(&spec.map) } else { &settings.train_maps[..] };
    // Every evaluation of the run uses the same resets: A* plans each start once.
    let mut references = ReferencePaths::default();
    let evaluate_with = |stochastic: bool, references: &mut ReferencePaths| {
        let (world, eval) = (settings.world.as_ref(), &settings.eval);
        evaluate_on_maps_with(&run.agent, eval_maps, world, eval.episodes, stochastic, eval.seed, references)
    };
    let eval = evaluate_with(settings.eval.stochastic, &mut references)?;
    if !run.marks.is_empty() {
        write_text(&spec.dir.join("marks.csv"), &marks_csv(&run.marks, eval_maps, settings, &mut references)?)?;
    }
    let eval_stochastic = if settings.eval.stochastic { eval.clone() } else { evaluate_with(true, &mut references)? };
    write_text(&spec.dir.join("eval.ron"), &to_ron(&eval))?;
    write_text(&spec.dir.join("eval_stochastic.ron"), &to_ron(&eval_stochastic))?;
    let summary = RunSummary {
        spec: spec.clone(),
        max_success_rate: run.tracker.max_success_rate(),
        training_iterations: run.tracker.training_iterations(),
        iterations: run.tracker.iterations(),
        solved: run.tracker.solved(),
        env_steps: run.env_steps,
        wall_seconds: run.wall_seconds,
        curve: run.tracker.curve().iter().map(|p| (p.iteration, p.success_rate)).collect(),
        eval,
        eval_stochastic: Some(eval_stochastic),
    };
    // Finished: policy/, potential.safetensors and the CSVs hold the final state. The checkpoints go
    // before summary.ron marks the run finished: a kill between the two then leaves an unfinished run
    // that is trained again, never a finished one with its checkpoints beside it.
    if checkpoints.dir.exists() {
        std::fs::remove_dir_all(&checkpoints.dir).map_err(io_err(&checkpoints.dir))?;
    }
    write_text(&spec.dir.join("summary.ron"), &to_ron(&summary))?;
    tracing::info!(
        map = %spec.map, method = %spec.method, seed = spec.seed,
        max_success_rate = summary.max_success_rate, training_iterations = ?summary.training_iterations,
        wall_s = summary.wall_seconds, "run finished"
    );
    Ok(summary)
}

/// Runs every run of an experiment (skipping finished ones) on `config.jobs` threads, with
/// progress bars on a terminal. Returns the summaries in [`ExperimentConfig::runs`] order.
/// Unfinished runs resume from their checkpoints.
pub fn run_experiment(config: &ExperimentConfig) -> Result<Vec<RunSummary>> {
    run_experiment_shard(config, None, true)
}

/// Parses a shard `i/n` (0-based `i < n`).
pub fn parse_shard(text: &str) -> std::result::Result<(usize, usize), String> {
    let (i, n) = text.split_once('/').ok_or_else(|| format!("shard `{text}` is not of the form i/n"))?;
    let (i, n): (usize, usize) = (
        i.trim().parse().map_err(|_| format!("shard index `{i}` is not a number"))?,
        n.trim().parse().map_err(|_| format!("shard count `{n}` is not a number"))?,
    );
    if n == 0 || i >= n {
        return Err(format!("shard {i}/{n}: need 0 ≤ i < n"));
    }
    Ok((i, n))
}

/// The runs of shard `i` of `n` (all runs for `None`).
pub fn shard_runs(config: &ExperimentConfig, shard: Option<(usize, usize)>) -> Vec<RunSpec> {
    config.runs().into_iter().enumerate().filter(|(k, _)| shard.is_none_or(|(i, n)| k % n == i)).map(|(_, r)| r).collect()
}

/// Like [`run_experiment`], but only the runs of shard `i` of `n` (run `k` of
/// [`ExperimentConfig::runs`] belongs to shard `k mod n`), so that `n` machines (a Slurm array,
/// GNU parallel) can share an experiment; `mapless report` merges what they wrote. With `resume`,
/// unfinished runs continue from their latest checkpoints (see [`run_one`]).
pub fn run_experiment_shard(config: &ExperimentConfig, shard: Option<(usize, usize)>, resume: bool) -> Result<Vec<RunSummary>> {
    run_experiment_specs(config, &shard_runs(config, shard), resume)
}

/// Trains the runs `runs` of `config` (a subset of [`ExperimentConfig::runs`], e.g. those a
/// ledger of finished runs does not hold), `config.jobs` at a time, as
/// [`run_experiment_shard`] does.
pub fn run_experiment_specs(config: &ExperimentConfig, runs: &[RunSpec], resume: bool) -> Result<Vec<RunSummary>> {
    let needs_data = config.methods.iter().any(|m| m.needs_network());
    let pre_data = if needs_data { Some(Arc::new(cache::load_mn_data(&config.data.pre_dataset)?)) } else { None };
    let out = config.output_dir();
    std::fs::create_dir_all(&out).map_err(io_err(&out))?;
    write_text(&out.join("experiment.ron"), &to_ron(&config.as_run()))?;

    let multi = MultiProgress::with_draw_target(ProgressDrawTarget::stderr_with_hz(4));
    let overall = multi.add(ProgressBar::new(runs.len() as u64));
    overall.set_style(
        ProgressStyle::with_template("{prefix:>12} [{bar:30}] {pos}/{len} runs, {elapsed} elapsed").unwrap().progress_chars("=> "),
    );
    overall.set_prefix(config.name.clone());
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(config.jobs)
        .build()
        .map_err(|e| Error::Config { file: config.name.clone(), message: format!("cannot start {} worker threads: {e}", config.jobs) })?;
    let style = ProgressStyle::with_template("{prefix:>28} [{bar:30}] {pos}/{len} it {msg}").unwrap().progress_chars("=> ");
    let train_one = |spec: &RunSpec| {
        let bar = multi.add(ProgressBar::new(config.train.max_iterations as u64));
        bar.set_style(style.clone());
        bar.set_prefix(format!("{} {} s{}", crate::config::map_label(&spec.map), spec.method, spec.seed));
        let result = run_one(spec, &config.train, pre_data.as_deref(), resume, &mut |log| {
            bar.set_position(log.iteration as u64);
            if let Some(rate) = log.success_rate {
                bar.set_message(format!("success {:.0} %", rate * 100.0));
            }
        });
        bar.finish_and_clear();
        overall.inc(1);
        result
    };
    // A queue, longest first: a plain `par_iter` hands each worker chunks it stops splitting, so a
    // sweep could end with one core training its chunk's last CAML runs while the other idled.
    let results = pool.install(|| on_workers(runs, &start_order(runs), config.jobs, train_one));
    overall.finish();
    results.into_iter().collect()
}

/// The order [`run_experiment`] starts runs in: those with a network the run fine-tunes
/// (CAML, then the MN) first, then the other potentials, then ER; ties keep `runs`' order. Longest
/// first, so that the sweep does not end on one core with a long run while the other idles.
pub fn start_order(runs: &[RunSpec]) -> Vec<usize> {
    let cost_rank = |spec: &RunSpec| match spec.method {
        shaping::RewardKind::ErCaml => 0,
        m if m.needs_network() => 1,
        m if m.needs_potential() => 2,
        _ => 3,
    };
    let mut order: Vec<usize> = (0..runs.len()).collect();
    order.sort_by_key(|&i| cost_rank(&runs[i]));
    order
}

/// `f` of every item, on `jobs` workers of the current rayon pool that each take the next item of
/// `order` (indices into `items`) when they finish one; the results in `items`' order. For
/// independent jobs seeded by their own items (training runs, evaluations), where which worker
/// takes which item changes no number.
pub fn on_workers<I: Sync, T: Send>(items: &[I], order: &[usize], jobs: usize, f: impl Fn(&I) -> T + Sync) -> Vec<T> {
    let next = std::sync::atomic::AtomicUsize::new(0);
    let done: std::sync::Mutex<Vec<(usize, T)>> = std::sync::Mutex::new(Vec::with_capacity(order.len()));
    rayon::scope(|scope| {
        for _ in 0..jobs.clamp(1, order.len().max(1)) {
            scope.spawn(|_| loop {
                let k = next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                let Some(&i) = order.get(k) else { break };
                let result = f(&items[i]);
                done.lock().unwrap_or_else(std::sync::PoisonError::into_inner).push((i, result));
            });
        }
    });
    let mut done = done.into_inner().unwrap_or_else(std::sync::PoisonError::into_inner);
    done.sort_by_key(|&(i, _)| i);
    done.into_iter().map(|(_, result)| result).collect()
}

/// The finished runs of an experiment (whichever machines or shards wrote them), and the number
/// of runs still missing.
pub fn collect_finished(config: &ExperimentConfig) -> Result<(Vec<RunSummary>, usize)> {
    let mut done = Vec::new();
    let mut missing = 0;
    for spec in config.runs() {
        match finished_run(&spec.dir)? {
            Some(s) => done.push(s),
            None => missing += 1,
        }
    }
    Ok((done, missing))
}

#[cfg(test)]
mod tests {
    use super::*;
    use shaping::RewardKind;

    #[test]
    fn the_queue_starts_long_runs_first_and_returns_every_result_in_run_order() {
        let config = ExperimentConfig::from_ron_str(
            r#"(name: "q", maps: ["t_map_1", "t_map_2"], methods: [Er, ErMnr, ErOracle, ErCaml, Mnr], seeds: [0, 1, 2])"#,
            "t",
        )
        .unwrap();
        let runs = config.runs();
        let order = start_order(&runs);
        let methods: Vec<RewardKind> = order.iter().map(|&i| runs[i].method).collect();
        let first_er = methods.iter().position(|&m| m == RewardKind::Er).unwrap();
        assert!(methods[..first_er].iter().all(|&m| m != RewardKind::Er) && methods[first_er..].iter().all(|&m| m == RewardKind::Er));
        assert!(methods[..6].iter().all(|&m| m == RewardKind::ErCaml), "CAML first: {methods:?}");
        assert!(methods[6..18].iter().all(|m| m.needs_network()) && methods[18..24].iter().all(|&m| m == RewardKind::ErOracle));
        // ties keep the config's order
        let cam: Vec<usize> = order[..6].to_vec();
        assert!(cam.windows(2).all(|w| w[0] < w[1]));
        for jobs in [1, 2, 3, 50] {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(jobs.min(4)).build().unwrap();
            let started = std::sync::Mutex::new(Vec::new());
            let out = pool.install(|| {
                on_workers(&runs, &start_order(&runs), jobs, |spec| {
                    started.lock().unwrap().push(spec.dir.clone());
                    spec.dir.clone()
                })
            });
            assert_eq!(out, runs.iter().map(|r| r.dir.clone()).collect::<Vec<_>>(), "jobs {jobs}: results not in run order");
            let mut started = started.into_inner().unwrap();
            if jobs == 1 {
                assert_eq!(started, order.iter().map(|&i| runs[i].dir.clone()).collect::<Vec<_>>(), "one worker follows start_order");
            }
            started.sort();
            started.dedup();
            assert_eq!(started.len(), runs.len(), "jobs {jobs}: every run exactly once");
        }
        assert!(on_workers(&[], &start_order(&[]), 2, |spec: &RunSpec| spec.seed).is_empty());
    }

    #[test]
    fn shards_partition_the_runs() {
        let config =
            ExperimentConfig::from_ron_str(r#"(name: "s", maps: ["t_map_1", "t_map_2"], methods: [Er, ErMnr], seeds: [0, 1, 2])"#, "t")
                .unwrap();
        let all = config.runs();
        for n in 1..=5 {
            let mut union: Vec<RunSpec> = (0..n).flat_map(|i| shard_runs(&config, Some((i, n)))).collect();
            assert_eq!(union.len(), all.len(), "shards of {n} overlap or miss runs");
            union.sort_by(|a, b| a.dir.cmp(&b.dir));
            let mut sorted = all.clone();
            sorted.sort_by(|a, b| a.dir.cmp(&b.dir));
            assert_eq!(union, sorted);
        }
        assert_eq!(parse_shard("1/4"), Ok((1, 4)));
        assert!(parse_shard("4/4").is_err() && parse_shard("1-4").is_err() && parse_shard("x/2").is_err() && parse_shard("0/0").is_err());
    }
}
