//! The training loop of Algorithm 2: PPO on navsim with the ER, MNR, ER+CAML or ER+MNR reward,
//! and online fine-tuning of the potential network on the agent's own labelled trajectories.
//!
//! One *iteration* is one episode. `episodes_per_update` envs each run one whole episode in
//! lockstep, then PPO updates on all of them (1 = the paper's update after every episode). After
//! each episode its trajectory, labelled by its outcome, joins the new map's set L′; every
//! `update_every` iterations the potential network learns from L′ (MN fine-tuning, CAML
//! adaptation). All of a transition's φ values come from the network snapshot that collected it:
//! updates happen only between episodes, and φ is stored with the step, never recomputed.

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Instant;

use mnreward::state::RngState;
use mnreward::{OnlinePotential, Trajectory};
use navsim::{Action, Env, EnvConfig, Outcome};
use ppo::{ActionSpace, PpoAgent, RolloutBuffer, Transition as PpoTransition, UpdateStats};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use shaping::{RewardFunction, RewardKind, RewardTerms, StepOutcome, Transition};

use crate::error::{io_err, Error, Result};
use crate::experiment::{load_map, RunSpec, TrainSettings};
use crate::features::{mn_inputs, policy_input, policy_input_len};
use crate::metrics::SuccessTracker;

/// An online potential that can also save its weights (the MN and CAML scorers).
pub trait SavablePotential: OnlinePotential {
    /// Writes the network's weights (safetensors, its config RON beside them).
    fn save(&self, path: &std::path::Path) -> mnreward::Result<()>;
    /// Writes everything the run changed (weights, optimiser, L′, RNG) into directory `dir`.
    fn save_state(&self, dir: &std::path::Path) -> mnreward::Result<()>;
    /// Restores what [`SavablePotential::save_state`] wrote onto a potential built the same way.
    fn restore_state(&mut self, dir: &std::path::Path) -> mnreward::Result<()>;
}

impl SavablePotential for mnreward::MnScorer {
    fn save(&self, path: &std::path::Path) -> mnreward::Result<()> {
        self.model().save(path)
    }
    fn save_state(&self, dir: &std::path::Path) -> mnreward::Result<()> {
        mnreward::MnScorer::save_state(self, dir)
    }
    fn restore_state(&mut self, dir: &std::path::Path) -> mnreward::Result<()> {
        mnreward::MnScorer::restore_state(self, dir)
    }
}

impl SavablePotential for mnreward::CamlScorer {
    fn save(&self, path: &std::path::Path) -> mnreward::Result<()> {
        self.adapted().save(path)
    }
    fn save_state(&self, dir: &std::path::Path) -> mnreward::Result<()> {
        mnreward::CamlScorer::save_state(self, dir)
    }
    fn restore_state(&mut self, dir: &std::path::Path) -> mnreward::Result<()> {
        mnreward::CamlScorer::restore_state(self, dir)
    }
}

/// The potential network of a run, if its method uses one.
pub type BoxedPotential = Box<dyn SavablePotential + Send>;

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
    /// Whether the potential network was updated after this iteration.
    pub potential_updated: bool,
    /// Poses of the episode (start included), for figures.
    #[serde(skip)]
    pub poses: Vec<navsim::Pose>,
    /// Every step, with `record_steps`.
    #[serde(skip)]
    pub step_records: Vec<StepRecord>,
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

fn step_outcome(o: Outcome) -> StepOutcome {
    match o {
        Outcome::Running => StepOutcome::Running,
        Outcome::Arrived => StepOutcome::Arrived,
        Outcome::Collided => StepOutcome::Collided,
        Outcome::TimedOut => StepOutcome::TimedOut,
    }
}

/// The potential networks' inputs of several flat observations: `(scans, extras)`, row-major.
fn split_inputs(flats: &[Vec<f32>], beams: usize) -> (Vec<f32>, Vec<f32>) {
    let mut scans = Vec::with_capacity(flats.len() * beams);
    let mut extras = Vec::with_capacity(flats.len() * 2);
    for f in flats {
        let (scan, extra) = mn_inputs(f, beams);
        scans.extend_from_slice(scan);
        extras.extend_from_slice(&extra);
    }
    (scans, extras)
}

/// A labelled trajectory of navsim flat observations as the potential networks take it.
pub fn mn_trajectory(flats: &[Vec<f32>], beams: usize, success: bool, map: &str) -> Trajectory {
    let (scans, extras) = split_inputs(flats, beams);
    Trajectory { scans, extras, len: flats.len(), success, map: map.to_string() }
}

/// Feeds every env's current observation to the potential and returns φ per env.
fn potential_step(potential: &mut BoxedPotential, flats: &[Vec<f32>], beams: usize) -> Result<Vec<f32>> {
    let (scans, extras) = split_inputs(flats, beams);
    Ok(potential.step(&scans, &extras)?)
}

/// An episode in progress in one of the lockstep envs.
struct EpisodeInProgress {
    flats: Vec<Vec<f32>>,
    poses: Vec<navsim::Pose>,
    phis: Vec<f32>,
    terms: RewardTerms,
    records: Vec<StepRecord>,
    outcome: Outcome,
}

/// Trains one run. `potential` must be given when the run's method uses one (see
/// [`crate::sweep::build_potential`] to build it from checkpoints); `observer` sees every iteration.
pub fn train_run(
    spec: &RunSpec,
    settings: &TrainSettings,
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
    settings: &TrainSettings,
    mut potential: Option<BoxedPotential>,
    observer: &mut dyn FnMut(&IterationLog),
    checkpoints: Option<&Checkpoints>,
) -> Result<TrainedRun> {
    let started = Instant::now();
    let map = Arc::new(load_map(&spec.map)?);
    let map_name = map.name().to_string();
    let env_config = EnvConfig::for_map(&map);
    let beams = env_config.laser.beams;
    let n_envs = settings.episodes_per_update;
    let needs_potential = spec.method.needs_potential();
    if needs_potential != potential.is_some() {
        return Err(Error::Config {
            file: spec.dir.display().to_string(),
            message: format!("method {} {} a potential network", spec.method, if needs_potential { "needs" } else { "takes no" }),
        });
    }
    if let Some(p) = &potential {
        if p.n_envs() != n_envs {
            return Err(Error::Config {
                file: spec.dir.display().to_string(),
                message: format!("the potential scores {} envs, episodes_per_update is {n_envs}", p.n_envs()),
            });
        }
    }
    let update_every = match spec.method {
        RewardKind::ErCaml => settings.caml.update_every,
        _ => settings.mn.update_every,
    };

    let mut envs: Vec<Env> = (0..n_envs).map(|_| Env::new(map.clone(), env_config.clone())).collect::<navsim::Result<_>>()?;
    let reward = RewardFunction::new(settings.reward.for_kind(spec.method), settings.gamma)?;
    let obs_len = policy_input_len(&env_config);
    let mut agent = match &settings.init_policy {
        // Transfer: the trained weights (and optimiser state) of another run.
        Some(dir) => PpoAgent::load(dir)?,
        None => PpoAgent::new(obs_len, ActionSpace::diff_drive(), settings.ppo_for(spec.seed))?,
    };
    if agent.dims().obs_dim != obs_len {
        return Err(Error::Config {
            file: spec.dir.display().to_string(),
            message: format!("the initial policy takes {} inputs, this map's observation has {obs_len}", agent.dims().obs_dim),
        });
    }
    let mut buffer = RolloutBuffer::new(n_envs, obs_len, 2)?;
    // Separate streams for action sampling and for episode seeds, both from the run's seed.
    let mut action_rng = ChaCha8Rng::seed_from_u64(spec.seed);
    let mut next_episode_seed = spec.seed.wrapping_mul(1_000_003);

    let mut tracker = SuccessTracker::new();
    let mut logs: Vec<IterationLog> = Vec::new();
    let mut env_steps = 0u64;
    let mut timings = Timings::default();
    let mut wall_before = 0.0;
    if let Some(saved) = checkpoints.filter(|c| c.resume).map(|c| c.latest()).transpose()?.flatten() {
        let state = TrainerState::load(&saved)?;
        agent = PpoAgent::load(saved.join("policy"))?;
        if let Some(p) = potential.as_mut() {
            p.restore_state(&saved.join("potential"))?;
        }
        action_rng = state.action_rng.to_rng().ok_or_else(|| Error::Config {
            file: saved.join(TRAINER_STATE).display().to_string(),
            message: "field `action_rng.seed` is not 32 bytes".into(),
        })?;
        next_episode_seed = state.next_episode_seed;
        env_steps = state.env_steps;
        tracker = state.tracker;
        logs = state.logs;
        timings = state.timings;
        wall_before = state.wall_seconds;
        tracing::info!(dir = %saved.display(), iteration = tracker.iterations(), "resumed from checkpoint");
    }
    let mut input = vec![0.0f32; obs_len];
    let mut clock = Instant::now();
    // Adds the time since the last lap to one bucket.
    let mut lap = |bucket: &mut f64| {
        let now = Instant::now();
        *bucket += (now - clock).as_secs_f64();
        clock = now;
    };

    while tracker.iterations() < settings.max_iterations && !(settings.stop_when_solved && tracker.solved()) {
        // --- Collect one whole episode in each env (lockstep) ---
        let mut flats: Vec<Vec<f32>> = Vec::with_capacity(n_envs);
        for env in envs.iter_mut() {
            flats.push(env.reset(Some(next_episode_seed))?.to_flat());
            next_episode_seed = next_episode_seed.wrapping_add(1);
        }
        lap(&mut timings.sim);
        let mut phi = match potential.as_mut() {
            Some(p) => {
                (0..n_envs).try_for_each(|i| p.reset_env(i))?;
                potential_step(p, &flats, beams)?
            }
            None => vec![f32::NAN; n_envs],
        };
        lap(&mut timings.potential);
        let version = potential.as_ref().map_or(0, |p| p.version());
        let mut episodes: Vec<EpisodeInProgress> = (0..n_envs)
            .map(|i| EpisodeInProgress {
                flats: vec![flats[i].clone()],
                poses: vec![envs[i].pose()],
                phis: vec![phi[i]],
                terms: RewardTerms::default(),
                records: Vec::new(),
                outcome: Outcome::Running,
            })
            .collect();

        while episodes.iter().any(|e| e.outcome == Outcome::Running) {
            let active: Vec<usize> = (0..n_envs).filter(|&i| episodes[i].outcome == Outcome::Running).collect();
            let mut batch = Vec::with_capacity(active.len() * obs_len);
            for &i in &active {
                policy_input(&flats[i], &env_config, &mut input);
                batch.extend_from_slice(&input);
            }
            let act = agent.act(&batch, &mut action_rng)?;
            lap(&mut timings.policy);
            let mut steps = Vec::with_capacity(active.len());
            for (k, &i) in active.iter().enumerate() {
                let step = envs[i].step(Action::new(act.actions[2 * k], act.actions[2 * k + 1]))?;
                flats[i] = step.observation.to_flat();
                steps.push(step);
            }
            env_steps += active.len() as u64;
            lap(&mut timings.sim);
            // φ(s_t) from the same snapshot as φ(s_{t−1}); finished envs just repeat their last state.
            let phi_next = match potential.as_mut() {
                Some(p) => potential_step(p, &flats, beams)?,
                None => vec![f32::NAN; n_envs],
            };
            lap(&mut timings.potential);
            for (k, (&i, step)) in active.iter().zip(&steps).enumerate() {
                let mut transition = Transition::new(step_outcome(step.outcome), step.info.prev_goal_distance, step.info.goal_distance);
                if needs_potential {
                    transition = transition.with_potential(phi[i], phi_next[i]);
                }
                let terms = reward.reward(&transition)?;
                let learner_reward = terms.total * settings.reward_scale;
                // Truncation is not termination: bootstrap from V of the real last state.
                let final_value = if step.truncated {
                    policy_input(&flats[i], &env_config, &mut input);
                    Some(agent.value(&input)?[0])
                } else {
                    None
                };
                buffer.push(
                    i,
                    PpoTransition {
                        obs: &batch[k * obs_len..(k + 1) * obs_len],
                        raw_action: &act.raw_actions[2 * k..2 * k + 2],
                        log_prob: act.log_probs[k],
                        value: act.values[k],
                        reward: learner_reward,
                        terminated: step.terminated,
                        truncated: step.truncated,
                        final_value,
                    },
                )?;
                let ep = &mut episodes[i];
                ep.flats.push(flats[i].clone());
                ep.poses.push(step.info.pose);
                ep.phis.push(phi_next[i]);
                add_terms(&mut ep.terms, &terms);
                if settings.record_steps {
                    ep.records.push(StepRecord {
                        phi_prev: phi[i],
                        phi_next: phi_next[i],
                        potential_version: version,
                        terms,
                        learner_reward,
                    });
                }
                ep.outcome = step.outcome;
            }
            phi = phi_next;
            lap(&mut timings.bookkeeping);
        }

        // --- PPO update on the collected episodes ---
        let stats: UpdateStats = agent.update(&buffer)?;
        buffer.clear();
        lap(&mut timings.ppo_update);

        // --- Label the episodes, grow L′, update the potential network every `update_every` ---
        for ep in episodes {
            let success = ep.outcome == Outcome::Arrived;
            let point = tracker.push(success);
            let iteration = tracker.iterations();
            let mut potential_updated = false;
            if let Some(p) = potential.as_mut() {
                p.add_trajectory(mn_trajectory(&ep.flats, beams, success, &map_name))?;
                if iteration % update_every == 0 {
                    // Only between episodes: no transition mixes two snapshots.
                    p.update()?;
                    potential_updated = true;
                }
                lap(&mut timings.potential_update);
            }
            let phis: Vec<f32> = ep.phis.clone();
            let log = IterationLog {
                iteration,
                outcome: ep.outcome,
                steps: ep.flats.len() - 1,
                episode_return: ep.terms.total,
                terms: ep.terms,
                phi_first: phis[0],
                phi_mean: phis.iter().sum::<f32>() / phis.len() as f32,
                phi_last: *phis.last().unwrap(),
                success_rate: point.map(|p| p.success_rate),
                policy_loss: stats.policy_loss,
                value_loss: stats.value_loss,
                entropy: stats.entropy,
                approx_kl: stats.approx_kl,
                potential_updated,
                poses: ep.poses,
                step_records: ep.records,
            };
            observer(&log);
            logs.push(log);
            if tracker.iterations() >= settings.max_iterations || (settings.stop_when_solved && tracker.solved()) {
                break;
            }
        }

        // --- Save the whole state every `every` iterations (between updates: nothing in flight) ---
        if let Some(c) = checkpoints.filter(|c| c.every > 0) {
            let done = tracker.iterations();
            let finished = done >= settings.max_iterations || (settings.stop_when_solved && tracker.solved());
            if !finished && done / c.every > (done - n_envs.min(done)) / c.every {
                let state = TrainerState {
                    format_version: TRAINER_STATE_VERSION,
                    iterations: done,
                    action_rng: RngState::of(&action_rng),
                    next_episode_seed,
                    env_steps,
                    tracker: tracker.clone(),
                    logs: logs.clone(),
                    timings,
                    wall_seconds: wall_before + started.elapsed().as_secs_f64(),
                };
                c.save(&state, &agent, potential.as_deref())?;
                lap(&mut timings.checkpoint);
            }
        }
    }
    Ok(TrainedRun {
        tracker,
        iterations: logs,
        agent,
        potential,
        env_steps,
        wall_seconds: wall_before + started.elapsed().as_secs_f64(),
        timings,
    })
}

/// Version of the `trainer.ron` format.
const TRAINER_STATE_VERSION: u32 = 1;
/// File name of the trainer's part of a checkpoint.
pub const TRAINER_STATE: &str = "trainer.ron";
/// File in the checkpoints directory naming the latest complete checkpoint.
pub const LATEST: &str = "latest";

/// The trainer's own state at an iteration boundary (the policy and the potential save theirs).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrainerState {
    /// Format version.
    pub format_version: u32,
    /// Iterations done.
    pub iterations: usize,
    /// Position of the action-sampling RNG.
    pub action_rng: RngState,
    /// Seed of the next episode.
    pub next_episode_seed: u64,
    /// Environment steps so far.
    pub env_steps: u64,
    /// Outcomes and the recorded success-rate curve.
    pub tracker: SuccessTracker,
    /// Every iteration so far (without poses and step records).
    pub logs: Vec<IterationLog>,
    /// Wall-time split so far.
    pub timings: Timings,
    /// Wall time so far (s).
    pub wall_seconds: f64,
}

impl TrainerState {
    /// Reads `dir/trainer.ron`.
    pub fn load(dir: &Path) -> Result<TrainerState> {
        let path = dir.join(TRAINER_STATE);
        let text = std::fs::read_to_string(&path).map_err(io_err(&path))?;
        let state: TrainerState =
            ron::from_str(&text).map_err(|e| Error::Config { file: path.display().to_string(), message: e.to_string() })?;
        let bad = |message: String| Error::Config { file: path.display().to_string(), message };
        if state.format_version != TRAINER_STATE_VERSION {
            return Err(bad(format!("field `format_version`: {} (expected {TRAINER_STATE_VERSION})", state.format_version)));
        }
        if state.tracker.iterations() != state.iterations || state.logs.len() != state.iterations {
            return Err(bad(format!(
                "field `iterations` ({}) disagrees with `tracker` ({}) or `logs` ({})",
                state.iterations,
                state.tracker.iterations(),
                state.logs.len()
            )));
        }
        Ok(state)
    }
}

/// Where a run keeps its checkpoints, how often it writes one, and whether it resumes.
///
/// Each checkpoint is a directory `iter_NNNNNN/` holding `trainer.ron`, `policy/` (the PPO
/// agent with its optimiser and RNG) and `potential/` (the MN/CAML state). It is written
/// completely before the file `latest` is atomically switched to name it, and only then is
/// the previous one deleted: a `kill -9` at any moment leaves the last complete checkpoint.
#[derive(Debug, Clone, PartialEq)]
pub struct Checkpoints {
    /// The checkpoints directory (e.g. `<run>/checkpoint`).
    pub dir: PathBuf,
    /// Save every this many iterations (0: never).
    pub every: usize,
    /// Continue from the latest checkpoint if there is one.
    pub resume: bool,
}

impl Checkpoints {
    /// The latest complete checkpoint directory, if any.
    pub fn latest(&self) -> Result<Option<PathBuf>> {
        let pointer = self.dir.join(LATEST);
        match std::fs::read_to_string(&pointer) {
            Ok(name) => {
                let name = name.trim();
                if name.is_empty() || name.contains(['/', '\\']) || name.starts_with('.') {
                    return Err(Error::Config {
                        file: pointer.display().to_string(),
                        message: format!("names `{name}`, not a checkpoint directory"),
                    });
                }
                Ok(Some(self.dir.join(name)))
            }
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
            Err(e) => Err(io_err(&pointer)(e)),
        }
    }

    /// The iteration of the latest complete checkpoint, if any.
    pub fn latest_iteration(&self) -> Result<Option<usize>> {
        self.latest()?.map(|d| TrainerState::load(&d).map(|s| s.iterations)).transpose()
    }

    fn save(&self, state: &TrainerState, agent: &PpoAgent, potential: Option<&(dyn SavablePotential + Send)>) -> Result<()> {
        let name = format!("iter_{:06}", state.iterations);
        let dir = self.dir.join(&name);
        if dir.exists() {
            std::fs::remove_dir_all(&dir).map_err(io_err(&dir))?;
        }
        std::fs::create_dir_all(&dir).map_err(io_err(&dir))?;
        agent.save(dir.join("policy"))?;
        if let Some(p) = potential {
            p.save_state(&dir.join("potential"))?;
        }
        let path = dir.join(TRAINER_STATE);
        let text = ron::ser::to_string_pretty(state, ron::ser::PrettyConfig::default())
            .map_err(|e| Error::Config { file: path.display().to_string(), message: e.to_string() })?;
        crate::atomic::write(&path, text.as_bytes()).map_err(io_err(&path))?;
        let previous = self.latest()?;
        crate::atomic::write(self.dir.join(LATEST), name.as_bytes()).map_err(io_err(self.dir.join(LATEST)))?;
        if let Some(old) = previous.filter(|p| *p != dir) {
            let _ = std::fs::remove_dir_all(old); // best effort: a leftover old checkpoint is harmless
        }
        Ok(())
    }
}

fn add_terms(sum: &mut RewardTerms, t: &RewardTerms) {
    sum.arrival += t.arrival;
    sum.collision += t.collision;
    sum.euclidean += t.euclidean;
    sum.potential += t.potential;
    sum.total += t.total;
}

/// The outcome of evaluation episodes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Evaluation {
    /// Map evaluated on.
    pub map: String,
    /// Episodes run.
    pub episodes: usize,
    /// Fraction that arrived.
    pub success_rate: f64,
    /// Fraction that collided.
    pub collision_rate: f64,
    /// Fraction that timed out.
    pub timeout_rate: f64,
    /// Mean steps of the successful episodes (NaN if none).
    pub mean_success_steps: f64,
    /// Whether actions were sampled (else the policy mean).
    pub stochastic: bool,
    /// Seed of the first episode.
    pub seed: u64,
    /// Per-episode outcomes.
    pub outcomes: Vec<Outcome>,
    /// Poses of each episode, for figures.
    #[serde(skip)]
    pub paths: Vec<Vec<navsim::Pose>>,
}

/// Runs `episodes` episodes of `agent` on `map` without learning. Episode i is reset with
/// `seed + i` (random tasks, laser noise and obstacle phase follow it).
pub fn evaluate(agent: &PpoAgent, map_name_or_path: &str, episodes: usize, stochastic: bool, seed: u64) -> Result<Evaluation> {
    let map = Arc::new(load_map(map_name_or_path)?);
    let config = EnvConfig::for_map(&map);
    let mut env = Env::new(map.clone(), config.clone())?;
    let mut input = vec![0.0f32; policy_input_len(&config)];
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut outcomes = Vec::with_capacity(episodes);
    let mut paths = Vec::with_capacity(episodes);
    let mut success_steps = Vec::new();
    for e in 0..episodes {
        let mut flat = env.reset(Some(seed.wrapping_add(e as u64)))?.to_flat();
        let mut path = vec![env.pose()];
        let outcome = loop {
            policy_input(&flat, &config, &mut input);
            let a = if stochastic { agent.act(&input, &mut rng)?.actions } else { agent.act_deterministic(&input)? };
            let step = env.step(Action::new(a[0], a[1]))?;
            flat = step.observation.to_flat();
            path.push(step.info.pose);
            if step.outcome != Outcome::Running {
                if step.outcome == Outcome::Arrived {
                    success_steps.push(step.info.steps as f64);
                }
                break step.outcome;
            }
        };
        outcomes.push(outcome);
        paths.push(path);
    }
    let rate = |o: Outcome| outcomes.iter().filter(|&&x| x == o).count() as f64 / episodes.max(1) as f64;
    Ok(Evaluation {
        map: map.name().to_string(),
        episodes,
        success_rate: rate(Outcome::Arrived),
        collision_rate: rate(Outcome::Collided),
        timeout_rate: rate(Outcome::TimedOut),
        mean_success_steps: if success_steps.is_empty() {
            f64::NAN
        } else {
            success_steps.iter().sum::<f64>() / success_steps.len() as f64
        },
        stochastic,
        seed,
        outcomes,
        paths,
    })
}
