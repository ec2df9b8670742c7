//! Experiment configs (RON, under `assets/experiments/`) and the runs they expand to.
//!
//! An experiment is a grid of runs: every map × every reward method × every seed, with one set of
//! training settings. Unknown fields are rejected; every field but `name`, `maps`, `methods` and
//! `seeds` has a default (the paper's value where it gives one).

use std::path::{Path, PathBuf};

use mnreward::{CamlTrainConfig, ScorerConfig};
use navsim::world::WorldSection;
use ppo::PpoConfig;
use serde::{Deserialize, Serialize};
use shaping::{PotentialUnits, RewardConfig, RewardKind};

use crate::error::{io_err, Error, Result};

/// Largest iteration budget a config may ask for (the paper's is 1500).
pub const MAX_ITERATIONS: usize = 10_000_000;
/// Most envs stepped in lockstep per PPO update.
pub const MAX_ENVS: usize = 4096;
/// Most transitions in one step-based rollout (`num_envs × n_steps`; SB3's default is 2048).
pub const MAX_ROLLOUT_STEPS: usize = 1 << 20;
/// Most evaluation episodes after training.
pub const MAX_EVAL_EPISODES: usize = 1_000_000;
/// Most expert demonstrations given to CAML.
pub const MAX_EXPERT_POSITIVES: usize = 10_000;
/// Most parallel runs.
pub const MAX_JOBS: usize = 1024;
/// Largest `train.train_maps` pool.
pub const MAX_TRAIN_MAPS: usize = 100_000;

/// The reward terms of eq. 7 and their scales (the method is chosen per run).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RewardTermsConfig {
    /// r_arrival (+100).
    pub arrival_reward: f32,
    /// r_collision (−50).
    pub collision_reward: f32,
    /// α of r_ER = α·(d_{t−1} − d_t) (100).
    pub euclidean_scale: f32,
    /// Factor on the shaping term r_MN or r_CAML (100): per unit of φ, or per metre under
    /// `potential_units: Metres`, where 100 (= `euclidean_scale`) is weight 1, ER's pay per metre.
    pub potential_scale: f32,
    /// The unit φ is paid in: `Source` (the paper's, the default) or `Metres` (φ times the episode's
    /// start distance to the goal; the oracle's own geodesic one) — [`shaping::PotentialUnits`].
    pub potential_units: PotentialUnits,
}

impl Default for RewardTermsConfig {
    fn default() -> Self {
        let d = RewardConfig::default();
        RewardTermsConfig {
            arrival_reward: d.arrival_reward,
            collision_reward: d.collision_reward,
            euclidean_scale: d.euclidean_scale,
            potential_scale: d.potential_scale,
            potential_units: d.potential_units,
        }
    }
}

impl RewardTermsConfig {
    /// The shaping crate's config for `kind`.
    pub fn for_kind(&self, kind: RewardKind) -> RewardConfig {
        RewardConfig {
            kind,
            arrival_reward: self.arrival_reward,
            collision_reward: self.collision_reward,
            euclidean_scale: self.euclidean_scale,
            potential_scale: self.potential_scale,
            potential_units: self.potential_units,
        }
    }
}

/// One fine-tuning update = one Adam step on one 2-way 20-shot episode whose 10 queries are
/// drawn from L′. Algorithm 2 says "a few epochs" over L′; a full epoch over L′ grows to 150
/// episodes by iteration 1500 and would make fine-tuning cost grow with the run.
fn fine_tune_defaults() -> ScorerConfig {
    ScorerConfig { epochs: 1, queries_per_class: 5, episodes_per_batch: 1, max_queries_per_epoch: 10, ..ScorerConfig::default() }
}

/// The matching network used by MNR and ER+MNR.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MnRewardConfig {
    /// Pre-trained weights (safetensors; the RON config beside them), from `pretrain_mn`.
    pub checkpoint: PathBuf,
    /// Fine-tune every this many iterations (3 in Algorithm 2).
    pub update_every: usize,
    /// Online scorer and fine-tuning settings (its `seed` is replaced, see `support_seed`).
    pub scorer: ScorerConfig,
    /// Seed of the support-set draw and of fine-tuning: `None` (the default) is the run's seed,
    /// so each run draws its own support set; a number gives every run the same one (as
    /// `mapless.MnPotential` does with its `seed`).
    pub support_seed: Option<u64>,
}

impl Default for MnRewardConfig {
    fn default() -> Self {
        MnRewardConfig {
            checkpoint: PathBuf::from("results/pretrain/mn.safetensors"),
            update_every: 3,
            scorer: fine_tune_defaults(),
            support_seed: None,
        }
    }
}

/// The privileged geodesic potential of ER+Oracle ([`crate::train::oracle`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct OracleConfig {
    /// Cell side of the grid the geodesic distance is computed on (m).
    pub resolution: f32,
    /// How near the robot's centre may come to a static surface on the grid's paths (m): navsim
    /// ends an episode as a collision when a laser reading from the centre drops below 0.2 m.
    pub clearance: f32,
}

impl Default for OracleConfig {
    fn default() -> Self {
        OracleConfig { resolution: 0.05, clearance: 0.2 }
    }
}

/// The learned cost-to-go of ER+CostToGo ([`crate::train::cost_to_go`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CostToGoRewardConfig {
    /// Trained weights (safetensors; the RON config beside them), from `mapless cost-to-go`.
    pub checkpoint: PathBuf,
}

impl Default for CostToGoRewardConfig {
    fn default() -> Self {
        CostToGoRewardConfig { checkpoint: PathBuf::from("results/cost_to_go/cost_to_go.safetensors") }
    }
}

/// The CAML classifier used by ER+CAML.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CamlRewardConfig {
    /// Meta-trained weights (safetensors; the RON config beside them), from `pretrain_mn`.
    pub checkpoint: PathBuf,
    /// Adapt every this many iterations.
    pub update_every: usize,
    /// Expert (A* + DWA) successes given to CAML before training: the paper "artificially provided
    /// positive samples" to CAML; the MN gets none.
    pub expert_positives: usize,
    /// The map those expert successes are recorded on; `None` is the training map. The paper gives
    /// CAML "positive samples of static maps" on the dynamic map, so `dynamic_map` names a T-MAP.
    pub demonstrations_map: Option<String>,
    /// Adaptation settings (`k_shot`, `support_negatives`, `adapt_steps`, `inner_lr`, `seed`).
    pub adapt: CamlTrainConfig,
}

impl Default for CamlRewardConfig {
    fn default() -> Self {
        CamlRewardConfig {
            checkpoint: PathBuf::from("results/pretrain/caml.safetensors"),
            update_every: 3,
            expert_positives: 5,
            demonstrations_map: None,
            adapt: CamlTrainConfig::default(),
        }
    }
}

/// How a trained policy is evaluated after training.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct EvalConfig {
    /// Number of episodes, each reset with its own seed (the world's start-pose initialisation).
    pub episodes: usize,
    /// Sample actions for a run's `eval` instead of taking the policy mean. Either way every run is
    /// also evaluated with sampled actions (`eval_stochastic`), so both are always reported.
    pub stochastic: bool,
    /// Seed of the first evaluation episode (episode i uses `seed + i`).
    pub seed: u64,
}

impl Default for EvalConfig {
    fn default() -> Self {
        EvalConfig { episodes: 100, stochastic: false, seed: 1_000_000 }
    }
}

/// How experience is collected for each PPO update.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Rollout {
    /// `episodes_per_update` envs each run one whole episode in lockstep, then PPO updates.
    Episodes,
    /// `num_envs` envs step `n_steps` times each (SB3's `n_envs` × `n_steps`), resetting as their
    /// episodes end, then PPO updates and bootstraps the unfinished episodes from V. Episodes run
    /// across updates; each is scored by the potential snapshot it began with (Algorithm 2).
    Steps {
        /// Envs stepped in lockstep.
        num_envs: usize,
        /// Steps per env per update.
        n_steps: usize,
    },
}

/// What the policy network sees ([`TrainConfig::policy_input`]).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum PolicyInput {
    /// [`crate::rollout::policy_input`]: every feature scaled to about [−1, 1] by the robot's and
    /// laser's constants.
    #[default]
    Scaled,
    /// The env's own units (m, rad, m/s, rad/s), as Stable-Baselines3 sees `mapless.NavEnv`: the
    /// scaled input times [`crate::rollout::env_units_gain`], a gain the policy's checkpoint keeps
    /// (`ppo.input_gain`), so evaluation sees what training saw.
    EnvUnits,
}

/// Settings shared by every run of an experiment.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TrainConfig {
    /// Iteration (episode) budget: 1500 in the paper.
    pub max_iterations: usize,
    /// Stop a run once it records a 100 % success rate, as the paper does.
    pub stop_when_solved: bool,
    /// Episodes collected in parallel per PPO update in [`Rollout::Episodes`] mode. 1 is the
    /// paper's "update after every episode"; with more, every episode still counts as one iteration.
    pub episodes_per_update: usize,
    /// How each PPO update's experience is collected: whole episodes (the paper's regime, the
    /// default) or a fixed number of env steps per env with autoreset (SB3's and CleanRL's).
    pub rollout: Rollout,
    /// Env-step budget: the run stops at the first update that reaches it (a rollout is not cut
    /// short). `None`: only `max_iterations`, the episode budget, applies. Runs report both counts.
    pub max_env_steps: Option<u64>,
    /// Save the policy when the run's env steps first reach each of these counts (the learner
    /// benchmark's marks), as `policy_at/STEPS`; the update that crosses a mark is included.
    pub policy_marks: Vec<u64>,
    /// The discount: PPO's γ *and* the shaping γ, so that they cannot disagree (0.96 in the paper).
    pub gamma: f32,
    /// Multiplies the reward PPO learns from (the logged terms stay in the paper's units). A positive
    /// constant factor leaves the optimal policy unchanged; it keeps value targets near ±1.
    pub reward_scale: f32,
    /// PPO hyper-parameters (`gamma` comes from the field above).
    pub ppo: PpoConfig,
    /// Reward terms.
    pub reward: RewardTermsConfig,
    /// Matching network (MNR, ER+MNR).
    pub mn: MnRewardConfig,
    /// CAML (ER+CAML).
    pub caml: CamlRewardConfig,
    /// The geodesic oracle (ER+Oracle, privileged).
    pub oracle: OracleConfig,
    /// The learned cost-to-go (ER+CostToGo).
    pub cost_to_go: CostToGoRewardConfig,
    /// What a fresh policy sees: `Scaled` (the default) or `EnvUnits`, SB3's view of NavEnv. It
    /// becomes the policy's `ppo.input_gain`, so it is saved with the policy.
    pub policy_input: PolicyInput,
    /// Evaluation after training.
    pub eval: EvalConfig,
    /// Record every step's φ and reward terms in memory (tests and figures; costs memory).
    pub record_steps: bool,
    /// Start from this PPO checkpoint directory instead of a fresh policy (transfer, Fig. 13).
    pub init_policy: Option<PathBuf>,
    /// Save the run's whole state (policy, optimisers, potential network, RNGs, metrics) every
    /// this many iterations, so that `mapless train --resume` continues a killed run exactly
    /// (0: never).
    pub checkpoint_every: usize,
    /// The world profile of training and evaluation (laser noise, acceleration limits, step
    /// jitter, start-pose noise; see `docs/world.md`), e.g. `world: (preset: Gazebo)`. It replaces
    /// the map's own `world:` section; absent, the map's (ideal unless the map says otherwise).
    pub world: Option<WorldSection>,
    /// What the policy observes beyond the paper's observation (issue 40): earlier scans, the scan
    /// difference, or, privileged, the movers' relative positions and velocities; e.g.
    /// `observation: (past_scans: 3)`. Default: the paper's. The potentials keep reading the one
    /// scan they were trained on; the policy's checkpoint records the layout.
    #[serde(skip_serializing_if = "navsim::ObservationConfig::is_paper")]
    pub observation: navsim::ObservationConfig,
    /// Train on these maps (built-in names or RON files) instead of the run's map: each episode
    /// draws one by its reset seed, a new map per episode (the benchmark's training split). The
    /// run's `maps` entry is then only the pool's label. Empty: the run's map.
    pub train_maps: Vec<String>,
}

impl Default for TrainConfig {
    fn default() -> Self {
        TrainConfig {
            max_iterations: 1500,
            stop_when_solved: true,
            episodes_per_update: 1,
            rollout: Rollout::Episodes,
            max_env_steps: None,
            policy_marks: Vec::new(),
            gamma: 0.96,
            reward_scale: 0.01,
            ppo: PpoConfig::default().hidden(vec![64, 64]).learning_rate(3e-4).epochs(10).minibatch_size(64).ent_coef(0.0),
            reward: RewardTermsConfig::default(),
            mn: MnRewardConfig::default(),
            caml: CamlRewardConfig::default(),
            oracle: OracleConfig::default(),
            cost_to_go: CostToGoRewardConfig::default(),
            policy_input: PolicyInput::Scaled,
            eval: EvalConfig::default(),
            record_steps: false,
            init_policy: None,
            checkpoint_every: 50,
            world: None,
            observation: navsim::ObservationConfig::default(),
            train_maps: Vec::new(),
        }
    }
}

/// Where the Pre-data set lives.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DataConfig {
    /// Path prefix of the Pre-data set (`PREFIX.safetensors` + `PREFIX.ron`).
    pub pre_dataset: PathBuf,
}

impl Default for DataConfig {
    fn default() -> Self {
        DataConfig { pre_dataset: PathBuf::from("data/pre_dataset") }
    }
}

/// An experiment: maps × methods × seeds with shared settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ExperimentConfig {
    /// Name; runs are written under `output/`.
    pub name: String,
    /// Built-in map names or paths to RON map files.
    pub maps: Vec<String>,
    /// Reward methods (`Er`, `Mnr`, `ErCaml`, `ErMnr`).
    pub methods: Vec<RewardKind>,
    /// One run per seed.
    pub seeds: Vec<u64>,
    /// Output directory (default `results/NAME`).
    #[serde(default)]
    pub output: Option<PathBuf>,
    /// Runs in parallel (default: 2, one per core of the reference machine).
    #[serde(default = "default_jobs")]
    pub jobs: usize,
    /// Data paths.
    #[serde(default)]
    pub data: DataConfig,
    /// Training settings.
    #[serde(default)]
    pub train: TrainConfig,
}

fn default_jobs() -> usize {
    2
}

/// One run of an experiment.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunSpec {
    /// Map name or path.
    pub map: String,
    /// Reward method.
    pub method: RewardKind,
    /// Seed of everything in the run.
    pub seed: u64,
    /// Where the run writes.
    pub dir: PathBuf,
}

/// Directory-safe name of a method (`er`, `mnr`, `er_caml`, `er_mnr`, `er_oracle`, `er_cost_to_go`).
pub fn method_slug(kind: RewardKind) -> &'static str {
    match kind {
        RewardKind::Er => "er",
        RewardKind::Mnr => "mnr",
        RewardKind::ErCaml => "er_caml",
        RewardKind::ErMnr => "er_mnr",
        RewardKind::ErOracle => "er_oracle",
        RewardKind::ErCostToGo => "er_cost_to_go",
    }
}

/// Loads a navsim map: a built-in name, a RON map file, or a ROS map_server YAML file with its
/// task file ([`navsim::load_map`]).
pub fn load_map(name_or_path: &str) -> Result<navsim::Map> {
    Ok(navsim::load_map(name_or_path)?)
}

/// The env config of `map` in `world` (the map's own world profile when `None`).
pub fn env_config(map: &navsim::Map, world: Option<&WorldSection>) -> navsim::EnvConfig {
    let config = navsim::EnvConfig::for_map(map);
    match world {
        Some(w) => config.with_world(w.resolve()),
        None => config,
    }
}

/// Short name of a map argument (file stem for paths).
pub fn map_label(name_or_path: &str) -> String {
    Path::new(name_or_path).file_stem().and_then(|s| s.to_str()).unwrap_or(name_or_path).to_string()
}

/// Parses a RON config (`implicit_some`: `world: (preset: Gazebo)` needs no `Some`); a syntax or
/// schema error names `origin`, the line and the column.
pub fn parse_ron<T: serde::de::DeserializeOwned>(text: &str, origin: &str) -> Result<T> {
    ron::Options::default()
        .with_default_extension(ron::extensions::Extensions::IMPLICIT_SOME)
        .from_str(text)
        .map_err(|e| Error::Config { file: origin.to_string(), message: format!("{}:{}: {}", e.position.line, e.position.col, e.code) })
}

impl ExperimentConfig {
    /// Reads and validates an experiment file.
    pub fn load(path: impl AsRef<Path>) -> Result<ExperimentConfig> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(io_err(path))?;
        ExperimentConfig::from_ron_str(&text, &path.display().to_string())
    }

    /// Parses and validates RON; `origin` names the source in errors.
    pub fn from_ron_str(text: &str, origin: &str) -> Result<ExperimentConfig> {
        let config: ExperimentConfig = parse_ron(text, origin)?;
        config.validate(origin)?;
        Ok(config)
    }

    /// Checks the fields that serde cannot.
    pub fn validate(&self, origin: &str) -> Result<()> {
        let bad = |message: String| Err(Error::Config { file: origin.to_string(), message });
        if self.name.trim().is_empty() {
            return bad("field `name` must not be empty".into());
        }
        if self.maps.is_empty() || self.methods.is_empty() || self.seeds.is_empty() {
            return bad("fields `maps`, `methods` and `seeds` must each list at least one entry".into());
        }
        if self.train.train_maps.is_empty() {
            for (i, m) in self.maps.iter().enumerate() {
                if let Err(e) = load_map(m) {
                    return bad(format!("field `maps[{i}]`: {e}"));
                }
            }
        } else {
            if self.maps.len() != 1 {
                return bad(format!("with `train.train_maps`, field `maps` is the pool's one label, got {} entries", self.maps.len()));
            }
            if self.train.train_maps.len() > MAX_TRAIN_MAPS {
                return bad(format!("field `train.train_maps` lists {} maps, at most {MAX_TRAIN_MAPS}", self.train.train_maps.len()));
            }
            for (i, m) in self.train.train_maps.iter().enumerate() {
                if let Err(e) = load_map(m) {
                    return bad(format!("field `train.train_maps[{i}]`: {e}"));
                }
            }
        }
        if self.jobs == 0 || self.jobs > MAX_JOBS {
            return bad(format!("field `jobs` must be in 1..={MAX_JOBS}, got {}", self.jobs));
        }
        self.train.validate().or_else(bad)
    }

    /// The experiment as it runs ([`TrainConfig::as_run`]), for `experiment.ron`.
    pub fn as_run(&self) -> ExperimentConfig {
        ExperimentConfig { train: self.train.as_run(), ..self.clone() }
    }

    /// The output directory.
    pub fn output_dir(&self) -> PathBuf {
        self.output.clone().unwrap_or_else(|| PathBuf::from("results").join(&self.name))
    }

    /// Every run, in a fixed order: map, then method, then seed.
    pub fn runs(&self) -> Vec<RunSpec> {
        let out = self.output_dir();
        let mut runs = Vec::new();
        for map in &self.maps {
            for &method in &self.methods {
                for &seed in &self.seeds {
                    let dir = out.join(map_label(map)).join(method_slug(method)).join(format!("seed_{seed}"));
                    runs.push(RunSpec { map: map.clone(), method, seed, dir });
                }
            }
        }
        runs
    }
}

impl TrainConfig {
    /// The settings as they run, for the files a run writes: PPO's discount is `gamma` (the
    /// field `ppo.gamma` is overridden by it, see [`TrainConfig::ppo_for`]).
    pub fn as_run(&self) -> TrainConfig {
        let mut settings = self.clone();
        settings.ppo.gamma = self.gamma;
        settings
    }

    /// Checks ranges and the one-discount rule; the message names the field.
    pub fn validate(&self) -> std::result::Result<(), String> {
        if !(self.gamma > 0.0 && self.gamma <= 1.0) {
            return Err(format!("field `train.gamma` must be in (0, 1], got {}", self.gamma));
        }
        let default_gamma = PpoConfig::default().gamma;
        if self.ppo.gamma != default_gamma && self.ppo.gamma != self.gamma {
            return Err(format!(
                "field `train.ppo.gamma` ({}) disagrees with `train.gamma` ({}): set the discount once, in `train.gamma`, \
                 which feeds both PPO and the shaping term",
                self.ppo.gamma, self.gamma
            ));
        }
        // Sizes are checked before anything is allocated: an absurd one is an error, not an abort.
        let sized = [
            ("train.max_iterations", self.max_iterations, MAX_ITERATIONS),
            ("train.episodes_per_update", self.episodes_per_update, MAX_ENVS),
            ("train.eval.episodes", self.eval.episodes.max(1), MAX_EVAL_EPISODES),
            ("train.caml.expert_positives", self.caml.expert_positives.max(1), MAX_EXPERT_POSITIVES),
        ];
        for (field, value, max) in sized {
            if value == 0 || value > max {
                return Err(format!("field `{field}` must be in 1..={max}, got {value}"));
            }
        }
        if let Rollout::Steps { num_envs, n_steps } = self.rollout {
            if num_envs == 0 || num_envs > MAX_ENVS {
                return Err(format!("field `train.rollout.num_envs` must be in 1..={MAX_ENVS}, got {num_envs}"));
            }
            if n_steps == 0 || num_envs.saturating_mul(n_steps) > MAX_ROLLOUT_STEPS {
                return Err(format!(
                    "field `train.rollout.n_steps` must be at least 1, with num_envs × n_steps ≤ {MAX_ROLLOUT_STEPS}, got {num_envs} × {n_steps}"
                ));
            }
            if self.checkpoint_every != 0 {
                return Err(
                    "field `train.checkpoint_every` must be 0 with `rollout: Steps(..)`: a resume would need the episodes in flight, \
                     which checkpoints do not hold"
                        .into(),
                );
            }
        }
        if self.max_env_steps == Some(0) {
            return Err("field `train.max_env_steps` must be at least 1 (or absent)".into());
        }
        if !(self.reward_scale.is_finite() && self.reward_scale > 0.0) {
            return Err(format!("field `train.reward_scale` must be > 0, got {}", self.reward_scale));
        }
        if self.policy_input != PolicyInput::Scaled && self.ppo.input_gain.is_some() {
            return Err("fields `train.policy_input` and `train.ppo.input_gain` both rescale the policy's input: set one".into());
        }
        let oracle = &self.oracle;
        if !(oracle.resolution.is_finite() && (0.005..=1.0).contains(&oracle.resolution)) {
            return Err(format!("field `train.oracle.resolution` must be in [0.005, 1] m, got {}", oracle.resolution));
        }
        if !(oracle.clearance.is_finite() && (0.0..=5.0).contains(&oracle.clearance)) {
            return Err(format!("field `train.oracle.clearance` must be in [0, 5] m, got {}", oracle.clearance));
        }
        if self.mn.update_every == 0 || self.caml.update_every == 0 {
            return Err("fields `train.mn.update_every` and `train.caml.update_every` must be at least 1".into());
        }
        self.ppo.clone().gamma(self.gamma).validate().map_err(|e| format!("field `train.ppo`: {e}"))?;
        self.mn.scorer.validate().map_err(|e| format!("field `train.mn.scorer`: {e}"))?;
        if let Some(world) = &self.world {
            world.resolve().validate().map_err(|e| format!("field `train.world`: {e}"))?;
        }
        self.caml.adapt.validate().map_err(|e| format!("field `train.caml.adapt`: {e}"))?;
        RewardTermsConfig::for_kind(&self.reward, RewardKind::ErMnr).validate().map_err(|e| format!("field `train.reward`: {e}"))
    }

    /// The envs the run's potential network scores at once: `episodes_per_update` in episode
    /// mode; 1 with step-based rollouts, where every episode is scored by its own snapshot
    /// ([`mnreward::EpisodePotential`]) and the network itself only learns.
    pub fn potential_envs(&self) -> usize {
        match self.rollout {
            Rollout::Episodes => self.episodes_per_update,
            Rollout::Steps { .. } => 1,
        }
    }

    /// The PPO config of a run: the shared discount and the run's seed filled in.
    pub fn ppo_for(&self, seed: u64) -> PpoConfig {
        self.ppo.clone().gamma(self.gamma).seed(seed)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const MIN: &str = r#"(name: "x", maps: ["t_map_1"], methods: [Er, ErMnr], seeds: [0, 1])"#;

    #[test]
    fn minimal_config_uses_the_papers_defaults() {
        let c = ExperimentConfig::from_ron_str(MIN, "test").unwrap();
        assert_eq!(c.train.gamma, 0.96);
        assert_eq!(c.train.max_iterations, 1500);
        assert_eq!(c.train.mn.update_every, 3);
        assert_eq!(c.train.ppo_for(7).gamma, 0.96);
        let runs = c.runs();
        assert_eq!(runs.len(), 4);
        assert_eq!(runs[3].dir, PathBuf::from("results/x/t_map_1/er_mnr/seed_1"));
    }

    #[test]
    fn a_config_chooses_the_world_of_its_runs() {
        let text = r#"(name: "x", maps: ["t_map_1"], methods: [Er], seeds: [0], train: (world: (preset: Gazebo)))"#;
        let c = ExperimentConfig::from_ron_str(text, "w.ron").unwrap();
        let map = load_map("t_map_1").unwrap();
        assert_eq!(env_config(&map, c.train.world.as_ref()).world, navsim::WorldConfig::gazebo());
        assert_eq!(env_config(&map, None).world, navsim::WorldConfig::ideal());
    }

    #[test]
    fn absurd_sizes_are_errors_naming_the_field() {
        for (fields, named) in [
            ("train: (episodes_per_update: 1000000000)", "train.episodes_per_update"),
            ("train: (max_iterations: 100000000000)", "train.max_iterations"),
            ("train: (eval: (episodes: 1000000000))", "train.eval.episodes"),
            ("train: (caml: (expert_positives: 1000000000))", "train.caml.expert_positives"),
            ("jobs: 1000000", "jobs"),
            ("train: (ppo: (hidden: [100000000, 100000000]))", "train.ppo"),
            ("train: (mn: (scorer: (queries_per_class: 1000000000)))", "train.mn.scorer"),
            ("train: (caml: (adapt: (meta_batch: 1000000000)))", "train.caml.adapt"),
            ("train: (world: (preset: Gazebo, laser: (dropout_probability: 2.0)))", "train.world"),
        ] {
            let text = format!(r#"(name: "x", maps: ["t_map_1"], methods: [Er], seeds: [0], {fields})"#);
            let err = ExperimentConfig::from_ron_str(&text, "big.ron").unwrap_err().to_string();
            assert!(err.contains("big.ron") && err.contains(named), "{fields}: {err}");
        }
    }

    #[test]
    fn unknown_fields_and_conflicting_discounts_are_rejected() {
        let err =
            ExperimentConfig::from_ron_str(r#"(name: "x", maps: ["t_map_1"], methods: [Er], seeds: [0], colour: 1)"#, "e.ron").unwrap_err();
        assert!(err.to_string().contains("e.ron") && err.to_string().contains("colour"), "{err}");
        let err = ExperimentConfig::from_ron_str(
            r#"(name: "x", maps: ["t_map_1"], methods: [Er], seeds: [0], train: (ppo: (gamma: 0.9)))"#,
            "e.ron",
        )
        .unwrap_err();
        assert!(err.to_string().contains("train.ppo.gamma"), "{err}");
        let err = ExperimentConfig::from_ron_str(r#"(name: "x", maps: ["no_such_map"], methods: [Er], seeds: [0])"#, "e.ron").unwrap_err();
        assert!(err.to_string().contains("maps[0]"), "{err}");
        let err = ExperimentConfig::from_ron_str(r#"(name: "x", maps: ["t_map_1"], methods: [], seeds: [0])"#, "e.ron").unwrap_err();
        assert!(err.to_string().contains("methods"), "{err}");
    }
}
