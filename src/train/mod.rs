//! Algorithm 2: PPO on navsim with the ER, MNR, ER+CAML or ER+MNR reward, and online
//! fine-tuning of the potential network on the agent's own labelled trajectories.
//!
//! One *iteration* is one episode. With [`Rollout::Episodes`], `episodes_per_update` envs each run
//! one whole episode in lockstep, then PPO updates on all of them (1 = the paper's update after
//! every episode); with [`Rollout::Steps`] ([`steps`](mod@steps)), envs run on and PPO updates every
//! `n_steps` steps per env, while each episode keeps the potential snapshot it began with. After
//! each episode its trajectory, labelled by its outcome, joins the new map's set L′; every
//! `update_every` iterations the potential network learns from L′ (MN fine-tuning, CAML
//! adaptation). All of a transition's φ values come from the network snapshot that collected it:
//! updates happen only between episodes, and φ is stored with the step, never recomputed.
//!
//! * [`Trainer`] — the loop, which reads top to bottom in [`Trainer::run`];
//! * `collect` — the learning controller that navsim's episode driver steps;
//! * [`potential`] — building the run's MN or CAML scorer;
//! * [`checkpoint`] — the checkpoint format and the resume protocol;
//! * [`evaluate`](mod@evaluate) — episodes of a trained policy without learning.

pub mod checkpoint;
mod collect;
pub mod cost_to_go;
pub mod evaluate;
pub mod oracle;
pub mod potential;
pub mod state_potential;
pub mod steps;

use std::path::PathBuf;
use std::sync::Arc;
use std::time::Instant;

use navsim::rollout::{drive, EpisodeRecord};
use navsim::{Env, EnvConfig, Map, Outcome};
use ppo::{ActionSpace, PpoAgent, RolloutBuffer, UpdateStats};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use shaping::{RewardFunction, RewardKind, RewardTerms};

pub use checkpoint::{Checkpoints, TrainerState, LATEST, TRAINER_STATE};
pub use cost_to_go::{labelled_states, CostToGoEpisode, CostToGoPlan, CostToGoPotential};
pub use evaluate::{
    evaluate, evaluate_both, evaluate_expert_on_maps, evaluate_in, evaluate_on_maps, evaluate_on_maps_with, Evaluation, ReferencePaths,
};
pub use oracle::{GeodesicOracle, OracleEpisode};
pub use potential::{build_potential, demonstrations_map, BoxedPotential, SavablePotential};
pub use state_potential::{StateEpisode, StatePotential};

use crate::config::{env_config, load_map, Rollout, RunSpec, TrainConfig};
use crate::error::{Error, Result};
use crate::metrics::SuccessTracker;
use crate::rollout::{check_policy_fits, env_units_gain, mn_trajectory, policy_input_len, PolicyInput};
use collect::{Collector, CollectorParts, EpisodeExtras};

/// One step as the trainer saw it (kept only with `record_steps`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct StepRecord {
    /// φ(s_{t−1}) as stored with the transition.
    pub phi_prev: f32,
    /// φ(s_t) from the same network snapshot (the network's value; the shaping term uses 0 on
    /// terminal steps).
    pub phi_next: f32,
    /// Version of the potential network that produced both.
    pub potential_version: u64,
    /// The decomposed reward, in the paper's units.
    pub terms: RewardTerms,
    /// What PPO was given: `terms.total × reward_scale`.
    pub learner_reward: f32,
}

/// What happened in one iteration (episode).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct IterationLog {
    /// 1-based iteration number.
    pub iteration: usize,
    /// How the episode ended.
    pub outcome: Outcome,
    /// Steps in the episode.
    pub steps: usize,
    /// Undiscounted return in the paper's units.
    pub episode_return: f32,
    /// Sums of each reward term over the episode.
    pub terms: RewardTerms,
    /// φ at the first state, the mean over the episode and at the last state (NaN without a potential).
    pub phi_first: f32,
    /// Mean φ over the episode's states.
    pub phi_mean: f32,
    /// φ at the last state.
    pub phi_last: f32,
    /// Success rate over the last 25 iterations when this iteration is a recording one (30, 40, …).
    pub success_rate: Option<f64>,
    /// Statistics of the PPO update this episode fed.
    pub policy_loss: f32,
    /// Value loss of that update.
    pub value_loss: f32,
    /// Policy entropy after that update.
    pub entropy: f32,
    /// Approximate KL of that update.
    pub approx_kl: f32,
    /// Fraction of that update's samples whose ratio was clipped.
    #[serde(default)]
    pub clip_fraction: f32,
    /// Mean gradient norm (before clipping) of that update's minibatches.
    #[serde(default)]
    pub grad_norm: f32,
    /// Explained variance of the values that update was computed from.
    #[serde(default)]
    pub explained_variance: f32,
    /// log σ of v and of w after that update.
    #[serde(default)]
    pub log_std: [f32; 2],
    /// Whether `target_kl` stopped that update early.
    #[serde(default)]
    pub kl_stopped: bool,
    /// Whether the potential network was updated after this iteration.
    pub potential_updated: bool,
    /// Poses of the episode (start included), for figures.
    #[serde(skip)]
    pub poses: Vec<navsim::Pose>,
    /// Every step, with `record_steps`.
    #[serde(skip)]
    pub step_records: Vec<StepRecord>,
}

/// One PPO update (a row of `updates.csv`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct UpdateLog {
    /// 1-based update number.
    pub update: usize,
    /// Env steps taken when the update ran.
    pub env_steps: u64,
    /// Episodes finished when the update ran.
    pub episodes: usize,
    /// Transitions the update learnt from.
    pub samples: usize,
    /// Clipped-surrogate policy loss.
    pub policy_loss: f32,
    /// Value loss.
    pub value_loss: f32,
    /// Policy entropy after the update.
    pub entropy: f32,
    /// Approximate KL of the update.
    pub approx_kl: f32,
    /// Fraction of samples whose ratio was clipped.
    pub clip_fraction: f32,
    /// Mean gradient norm before clipping.
    pub grad_norm: f32,
    /// Explained variance of the values the update was computed from.
    pub explained_variance: f32,
    /// log σ of v after the update.
    pub log_std_v: f32,
    /// log σ of w after the update.
    pub log_std_w: f32,
    /// Epochs run.
    pub epochs: usize,
    /// Whether `target_kl` stopped the update early.
    pub kl_stopped: bool,
    /// Wall time of the run when the update finished (s).
    pub wall_seconds: f64,
}

/// A policy saved when the run's env steps first reached a mark (`policy_marks`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PolicyMark {
    /// The mark.
    pub mark: u64,
    /// Env steps when it was saved (the end of the update that crossed the mark).
    pub env_steps: u64,
    /// Episodes finished by then.
    pub episodes: usize,
    /// Where the policy is.
    pub dir: PathBuf,
}

/// Where a run's wall time went (seconds).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Timings {
    /// navsim resets and steps.
    pub sim: f64,
    /// Policy inference (act, and V(s_T) on truncation).
    pub policy: f64,
    /// Online potential: φ of every state.
    pub potential: f64,
    /// Reward terms and buffer pushes.
    pub bookkeeping: f64,
    /// PPO updates.
    pub ppo_update: f64,
    /// Potential-network fine-tuning / adaptation.
    pub potential_update: f64,
    /// Writing checkpoints.
    #[serde(default)]
    pub checkpoint: f64,
}

/// The result of a training run.
pub struct TrainedRun {
    /// The success-rate curve and outcomes.
    pub tracker: SuccessTracker,
    /// One log per iteration.
    pub iterations: Vec<IterationLog>,
    /// One log per PPO update.
    pub updates: Vec<UpdateLog>,
    /// The policies saved at `policy_marks`.
    pub marks: Vec<PolicyMark>,
    /// The trained policy.
    pub agent: PpoAgent,
    /// The potential network as fine-tuned by the run.
    pub potential: Option<BoxedPotential>,
    /// Environment steps taken.
    pub env_steps: u64,
    /// Wall time of the run (s).
    pub wall_seconds: f64,
    /// How the wall time splits.
    pub timings: Timings,
}

/// Trains one run. `potential` must be given when the run's method uses one (see
/// [`build_potential`]); `observer` sees every iteration.
pub fn train_run(
    spec: &RunSpec,
    settings: &TrainConfig,
    potential: Option<BoxedPotential>,
    observer: &mut dyn FnMut(&IterationLog),
) -> Result<TrainedRun> {
    train_run_checkpointed(spec, settings, potential, observer, None)
}

/// [`train_run`] that saves its whole state into `checkpoints` every `checkpoints.every`
/// iterations and, with `checkpoints.resume`, first continues from the latest one there. A resumed
/// run gives exactly the iterations, metrics and weights of an uninterrupted one (the observer
/// sees only the iterations run after the resume; `poses` and `step_records` of the iterations
/// before it are not kept).
pub fn train_run_checkpointed(
    spec: &RunSpec,
    settings: &TrainConfig,
    potential: Option<BoxedPotential>,
    observer: &mut dyn FnMut(&IterationLog),
    checkpoints: Option<&Checkpoints>,
) -> Result<TrainedRun> {
    let mut trainer = Trainer::new(spec, settings, potential)?;
    if let Some(c) = checkpoints.filter(|c| c.resume) {
        trainer.resume(c)?;
    }
    trainer.run(observer, checkpoints)
}

/// The state of one training run between iterations.
pub struct Trainer<'a> {
    settings: &'a TrainConfig,
    started: Instant,
    /// The maps episodes are drawn from: the run's map, or `settings.train_maps`.
    maps: Vec<Arc<Map>>,
    env_config: EnvConfig,
    envs: Vec<Env>,
    reward: RewardFunction,
    agent: PpoAgent,
    buffer: RolloutBuffer,
    potential: Option<BoxedPotential>,
    /// ER+Oracle's privileged geodesic potential or ER+CostToGo's learned one.
    state_potential: Option<StatePotential>,
    /// Potential updates every this many iterations.
    update_every: usize,
    /// Action sampling; episode seeds come from their own counter, both from the run's seed.
    action_rng: ChaCha8Rng,
    next_episode_seed: u64,
    tracker: SuccessTracker,
    logs: Vec<IterationLog>,
    updates: Vec<UpdateLog>,
    marks: Vec<PolicyMark>,
    /// The run's directory (policies at `policy_marks` go under `policy_at/`).
    run_dir: PathBuf,
    env_steps: u64,
    timings: Timings,
    /// Wall time of the run before a resume (s).
    wall_before: f64,
}

impl<'a> Trainer<'a> {
    /// Builds the envs, the reward, the policy (fresh, or `settings.init_policy` for transfer) and
    /// the buffer, and checks that `potential` is what the run's method needs.
    pub fn new(spec: &'a RunSpec, settings: &'a TrainConfig, potential: Option<BoxedPotential>) -> Result<Trainer<'a>> {
        let started = Instant::now();
        let bad = |message: String| Error::Config { file: spec.dir.display().to_string(), message };
        let maps = training_maps(spec, settings)?;
        let map = maps[0].clone();
        let env_config = env_config(&map, settings.world.as_ref()).with_observation(settings.observation);
        if let Some(other) =
            maps.iter().find(|m| crate::config::env_config(m, settings.world.as_ref()).with_observation(settings.observation) != env_config)
        {
            return Err(bad(format!(
                "training map {} has another robot, laser or world than {}: one policy needs one observation and action space",
                other.origin(),
                map.origin()
            )));
        }
        let num_envs = match settings.rollout {
            Rollout::Episodes => settings.episodes_per_update,
            Rollout::Steps { num_envs, .. } => num_envs,
        };
        // The oracle and the cost-to-go are built here; only a network (MN, CAML) comes from the caller.
        let needs_potential = spec.method.needs_network();
        if needs_potential != potential.is_some() {
            let what = if needs_potential { "needs a" } else { "takes no" };
            return Err(bad(format!("method {} {what} potential network", spec.method)));
        }
        if let Some(p) = potential.as_ref().filter(|p| p.num_envs() != settings.potential_envs()) {
            return Err(bad(format!("the potential scores {} envs, the run needs {}", p.num_envs(), settings.potential_envs())));
        }
        let envs = (0..num_envs).map(|_| Env::new(map.clone(), env_config.clone())).collect::<navsim::Result<_>>()?;
        let reward = RewardFunction::new(settings.reward.for_kind(spec.method), settings.gamma)?;
        let obs_len = policy_input_len(&env_config);
        let agent = match &settings.init_policy {
            // Transfer: the trained weights (and optimiser state) of another run.
            Some(dir) => PpoAgent::load(dir)?,
            // The action box is the map's robot's, not the default robot's.
            None => {
                let mut ppo = settings.ppo_for(spec.seed);
                if settings.policy_input == PolicyInput::EnvUnits {
                    ppo.input_gain = Some(env_units_gain(&env_config));
                }
                let mut agent = PpoAgent::new(obs_len, action_space(&env_config)?, ppo)?;
                agent.set_input_layout(crate::rollout::input_layout(&settings.observation));
                agent
            }
        };
        check_policy_fits(&agent, &env_config, &spec.dir.display().to_string())?;
        let state_potential = StatePotential::for_method(spec.method, settings, &env_config)?;
        let update_every = if spec.method == RewardKind::ErCaml { settings.caml.update_every } else { settings.mn.update_every };
        Ok(Trainer {
            settings,
            started,
            maps,
            buffer: RolloutBuffer::new(num_envs, obs_len, 2)?,
            env_config,
            envs,
            reward,
            agent,
            potential,
            state_potential,
            update_every,
            action_rng: action_rng(spec.seed),
            next_episode_seed: spec.seed.wrapping_mul(1_000_003),
            tracker: SuccessTracker::new(),
            logs: Vec::new(),
            updates: Vec::new(),
            marks: Vec::new(),
            run_dir: spec.dir.clone(),
            env_steps: 0,
            timings: Timings::default(),
            wall_before: 0.0,
        })
    }

    /// Continues from the latest checkpoint in `checkpoints`, if there is one.
    pub fn resume(&mut self, checkpoints: &Checkpoints) -> Result<()> {
        let Some(saved) = checkpoints.latest()? else { return Ok(()) };
        let state = TrainerState::load(&saved)?;
        self.agent = PpoAgent::load(saved.join("policy"))?;
        if let Some(p) = self.potential.as_mut() {
            p.restore_state(&saved.join("potential"))?;
        }
        self.action_rng = state.action_rng;
        self.next_episode_seed = state.next_episode_seed;
        self.env_steps = state.env_steps;
        self.tracker = state.tracker;
        self.logs = state.logs;
        self.updates = state.updates;
        self.marks = state.marks;
        self.timings = state.timings;
        self.wall_before = state.wall_seconds;
        tracing::info!(dir = %saved.display(), iteration = self.tracker.iterations(), "resumed from checkpoint");
        Ok(())
    }

    /// Algorithm 2, until the episode or env-step budget is spent or (with `stop_when_solved`)
    /// the run records 100 %.
    pub fn run(mut self, observer: &mut dyn FnMut(&IterationLog), checkpoints: Option<&Checkpoints>) -> Result<TrainedRun> {
        match self.settings.rollout {
            Rollout::Episodes => {
                while !self.finished() {
                    // Collect one whole episode in each env (lockstep).
                    let episodes = self.collect_episodes(None)?;
                    // PPO update on the collected episodes.
                    let stats = self.update_policy()?;
                    // Label the episodes, grow L′, update the potential network every `update_every`.
                    self.learn_from_episodes(episodes, &stats, observer)?;
                    // Save the whole state when due (between updates: nothing is in flight).
                    if let Some(c) = checkpoints {
                        self.checkpoint_if_due(c)?;
                    }
                }
            }
            Rollout::Steps { n_steps, .. } => {
                if checkpoints.is_some_and(|c| c.every != 0) {
                    return Err(Error::Config {
                        file: self.run_dir.display().to_string(),
                        message: "step-based rollouts take no checkpoints (train.checkpoint_every must be 0)".into(),
                    });
                }
                steps::run(&mut self, n_steps, observer)?;
            }
        }
        let wall_seconds = self.wall_seconds();
        Ok(TrainedRun {
            tracker: self.tracker,
            iterations: self.logs,
            updates: self.updates,
            marks: self.marks,
            agent: self.agent,
            potential: self.potential,
            env_steps: self.env_steps,
            wall_seconds,
            timings: self.timings,
        })
    }

    fn finished(&self) -> bool {
        self.tracker.iterations() >= self.settings.max_iterations
            || self.settings.max_env_steps.is_some_and(|budget| self.env_steps >= budget)
            || (self.settings.stop_when_solved && self.tracker.solved())
    }

    /// One PPO update on the buffer, which it then clears; logs it and saves the policy at any
    /// `policy_marks` the run has now reached.
    fn update_policy(&mut self) -> Result<UpdateStats> {
        let clock = Instant::now();
        let samples = self.buffer.len();
        let stats = self.agent.update(&self.buffer)?;
        self.buffer.clear();
        self.timings.ppo_update += clock.elapsed().as_secs_f64();
        let [log_std_v, log_std_w] = log_std_vw(&stats);
        self.updates.push(UpdateLog {
            update: self.updates.len() + 1,
            env_steps: self.env_steps,
            episodes: self.tracker.iterations(),
            samples,
            policy_loss: stats.policy_loss,
            value_loss: stats.value_loss,
            entropy: stats.entropy,
            approx_kl: stats.approx_kl,
            clip_fraction: stats.clip_fraction,
            grad_norm: stats.grad_norm,
            explained_variance: stats.explained_variance,
            log_std_v,
            log_std_w,
            epochs: stats.epochs,
            kl_stopped: stats.stopped_early,
            wall_seconds: self.wall_seconds(),
        });
        for &mark in &self.settings.policy_marks {
            if self.env_steps >= mark && !self.marks.iter().any(|m| m.mark == mark) {
                let dir = self.run_dir.join("policy_at").join(mark.to_string());
                self.agent.save(&dir)?;
                self.marks.push(PolicyMark { mark, env_steps: self.env_steps, episodes: self.tracker.iterations(), dir });
            }
        }
        Ok(stats)
    }

    /// Resets `env` for the next episode with the next episode seed, on the pool map that seed
    /// draws.
    fn next_episode(&mut self, env: &mut Env) -> Result<()> {
        let seed = self.next_episode_seed;
        // A map pool: a new map per episode, chosen by the episode seed (so a resume replays it).
        let map = &self.maps[pool_index(seed, self.maps.len())];
        if !Arc::ptr_eq(env.map(), map) {
            *env = Env::new(map.clone(), self.env_config.clone())?;
        }
        env.reset(Some(seed))?;
        self.next_episode_seed = seed.wrapping_add(1);
        Ok(())
    }

    fn wall_seconds(&self) -> f64 {
        self.wall_before + self.started.elapsed().as_secs_f64()
    }

    /// Resets every env with the next episode seeds and drives them to the end of their episodes,
    /// filling the rollout buffer; the envs follow `script` when one is given.
    fn collect_episodes(&mut self, script: Option<&[navsim::Action]>) -> Result<Vec<(EpisodeRecord, EpisodeExtras)>> {
        let clock = Instant::now();
        let mut envs = std::mem::take(&mut self.envs);
        let reset = envs.iter_mut().try_for_each(|env| self.next_episode(env));
        self.envs = envs;
        reset?;
        self.timings.sim += clock.elapsed().as_secs_f64();
        let parts = CollectorParts {
            agent: &self.agent,
            rng: &mut self.action_rng,
            buffer: &mut self.buffer,
            reward: &self.reward,
            potential: self.potential.as_mut(),
            state_potential: self.state_potential.as_mut(),
            env_config: &self.env_config,
            settings: self.settings,
            timings: &mut self.timings,
            script,
        };
        let mut collector = Collector::start(&self.envs, parts)?;
        let rollout = drive(&mut self.envs, &mut collector)?;
        collector.finish()?;
        let extras = std::mem::take(&mut collector.extras);
        drop(collector);
        self.timings.sim += rollout.sim_seconds;
        self.env_steps += rollout.episodes.iter().map(|e| e.steps() as u64).sum::<u64>();
        Ok(rollout.episodes.into_iter().zip(extras).collect())
    }

    /// Drives the next batch of episodes along `actions` (every env the same; `(0, 0)` once they
    /// run out) through the collection path of [`Trainer::run`]: the same resets, potential
    /// snapshots and reward terms, recorded per step. Returns each env's episode seed and
    /// records. Nothing is learnt (the buffer is cleared, L′ is not grown), but the episode seeds
    /// and the action stream move on: this is for checking the trainer's rewards against another
    /// implementation (`python/tests/test_reward_paths.py`), on a fresh trainer.
    pub fn score_actions(&mut self, actions: &[navsim::Action]) -> Result<Vec<(u64, Vec<StepRecord>)>> {
        let first_seed = self.next_episode_seed;
        let episodes = self.collect_episodes(Some(actions))?;
        self.buffer.clear();
        Ok(episodes.into_iter().enumerate().map(|(i, (_, e))| (first_seed.wrapping_add(i as u64), e.records)).collect())
    }

    /// [`Trainer::score_actions`], then Algorithm 2's step on the potential: the episodes join L′
    /// and the potential network is fine-tuned when due, exactly as in [`Trainer::run`] (the policy
    /// learns nothing). Called again, the next batch is scored by the fine-tuned network: this is
    /// for checking another implementation's fine-tuning (`python/tests/test_vector_rewards.py`).
    pub fn score_actions_and_learn(&mut self, actions: &[navsim::Action]) -> Result<Vec<(u64, Vec<StepRecord>)>> {
        let first_seed = self.next_episode_seed;
        let episodes = self.collect_episodes(Some(actions))?;
        self.buffer.clear();
        let scored = episodes.iter().enumerate().map(|(i, (_, e))| (first_seed.wrapping_add(i as u64), e.records.clone())).collect();
        self.learn_from_episodes(episodes, &UpdateStats::default(), &mut |_| {})?;
        Ok(scored)
    }

    /// Counts each episode as an iteration, adds it to L′ and updates the potential network when
    /// due; logs it.
    fn learn_from_episodes(
        &mut self,
        episodes: Vec<(EpisodeRecord, EpisodeExtras)>,
        stats: &UpdateStats,
        observer: &mut dyn FnMut(&IterationLog),
    ) -> Result<()> {
        let beams = self.env_config.laser.beams;
        for (i, (episode, extras)) in episodes.into_iter().enumerate() {
            let success = episode.arrived();
            let point = self.tracker.push(success);
            let iteration = self.tracker.iterations();
            let mut potential_updated = false;
            if let Some(p) = self.potential.as_mut() {
                let clock = Instant::now();
                p.add_trajectory(mn_trajectory(&episode.observations, beams, success, self.envs[i].map().name()))?;
                if iteration.is_multiple_of(self.update_every) {
                    // Only between episodes: no transition mixes two snapshots.
                    p.update()?;
                    potential_updated = true;
                }
                self.timings.potential_update += clock.elapsed().as_secs_f64();
            }
            let log = IterationLog::new(iteration, &episode, extras, point.map(|p| p.success_rate), stats, potential_updated);
            observer(&log);
            self.logs.push(log);
            if self.finished() {
                break;
            }
        }
        Ok(())
    }

    /// Saves the whole state when the last batch crossed a multiple of `checkpoints.every` and the
    /// run goes on.
    fn checkpoint_if_due(&mut self, checkpoints: &Checkpoints) -> Result<()> {
        let done = self.tracker.iterations();
        let batch = self.envs.len().min(done);
        if checkpoints.every == 0 || self.finished() || done / checkpoints.every <= (done - batch) / checkpoints.every {
            return Ok(());
        }
        let clock = Instant::now();
        let state = TrainerState {
            format_version: checkpoint::TRAINER_STATE_VERSION,
            iterations: done,
            action_rng: self.action_rng.clone(),
            next_episode_seed: self.next_episode_seed,
            env_steps: self.env_steps,
            tracker: self.tracker.clone(),
            logs: self.logs.clone(),
            updates: self.updates.clone(),
            marks: self.marks.clone(),
            timings: self.timings,
            wall_seconds: self.wall_seconds(),
        };
        checkpoints.save(&state, &self.agent, self.potential.as_deref())?;
        self.timings.checkpoint += clock.elapsed().as_secs_f64();
        Ok(())
    }
}

/// The maps a run trains on: `settings.train_maps` when given, else the run's map.
pub fn training_maps(spec: &RunSpec, settings: &TrainConfig) -> Result<Vec<Arc<Map>>> {
    if settings.train_maps.is_empty() {
        return Ok(vec![Arc::new(load_map(&spec.map)?)]);
    }
    settings.train_maps.iter().map(|m| Ok(Arc::new(load_map(m)?))).collect()
}

/// The pool map of the episode reset with `seed` (splitmix64, so consecutive seeds spread out).
pub fn pool_index(seed: u64, pool: usize) -> usize {
    if pool <= 1 {
        return 0;
    }
    let mut z = seed.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    ((z ^ (z >> 31)) % pool as u64) as usize
}

/// The ChaCha stream of the action-sampling RNG. PPO initialises its weights from stream 0 of the
/// same seed (and shuffles minibatches on stream 1); sharing stream 0 made the first action noise
/// replay the numbers the initial weights were drawn from.
pub const ACTION_STREAM: u64 = 2;

/// The action-sampling RNG of a run with this seed.
pub fn action_rng(seed: u64) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(ACTION_STREAM);
    rng
}

/// The PPO action box of the env's robot: v ∈ [0, max_linear], w ∈ [−max_angular, max_angular].
pub fn action_space(config: &EnvConfig) -> Result<ActionSpace> {
    let robot = &config.robot;
    Ok(ActionSpace::new(vec![0.0, -robot.max_angular], vec![robot.max_linear, robot.max_angular])?)
}

/// log σ of v and of w after an update (NaN before the first one).
fn log_std_vw(stats: &UpdateStats) -> [f32; 2] {
    [0, 1].map(|k| stats.log_std.get(k).copied().unwrap_or(f32::NAN))
}

impl IterationLog {
    fn new(
        iteration: usize,
        episode: &EpisodeRecord,
        extras: EpisodeExtras,
        success_rate: Option<f64>,
        stats: &UpdateStats,
        potential_updated: bool,
    ) -> IterationLog {
        let phis = &extras.phis;
        IterationLog {
            iteration,
            outcome: episode.outcome,
            steps: episode.steps(),
            episode_return: extras.terms.total,
            terms: extras.terms,
            phi_first: phis[0],
            phi_mean: phis.iter().sum::<f32>() / phis.len() as f32,
            phi_last: phis[phis.len() - 1],
            success_rate,
            policy_loss: stats.policy_loss,
            value_loss: stats.value_loss,
            entropy: stats.entropy,
            approx_kl: stats.approx_kl,
            clip_fraction: stats.clip_fraction,
            grad_norm: stats.grad_norm,
            explained_variance: stats.explained_variance,
            log_std: log_std_vw(stats),
            kl_stopped: stats.stopped_early,
            potential_updated,
            poses: episode.poses.clone(),
            step_records: extras.records,
        }
    }
}
