//! Collecting one batch of episodes for PPO: the learning controller that navsim's driver steps
//! in lockstep. Per step it samples actions for the running envs in one forward pass, then, once
//! every env has stepped, scores φ(s_t) for all envs with the same potential snapshot as
//! φ(s_{t−1}), computes the reward terms and stores the transitions.

use std::time::Instant;

use navsim::rollout::Controller;
use navsim::{Action, Env, EnvConfig, Step};
use ppo::{ActOutput, BufferStep, PpoAgent, RolloutBuffer};
use rand_chacha::ChaCha8Rng;
use shaping::{RewardFunction, RewardTerms, Transition};

use super::potential::BoxedPotential;
use super::state_potential::{StateEpisode, StatePotential};
use super::{StepRecord, Timings};
use crate::config::TrainConfig;
use crate::error::{Error, Result};
use crate::rollout::inputs::{policy_input, policy_input_len, split_inputs};
use crate::rollout::step_outcome;

/// What the trainer keeps of each env's episode besides navsim's record.
#[derive(Debug, Clone, Default)]
pub(crate) struct EpisodeExtras {
    /// φ at every observation (NaN without a potential).
    pub phis: Vec<f32>,
    /// Sums of the reward terms.
    pub terms: RewardTerms,
    /// Every step, with `record_steps`.
    pub records: Vec<StepRecord>,
    /// d₀, the episode's start scale for a potential paid in metres ([`episode_scale`]).
    pub episode_scale: Option<f32>,
}

/// d₀ of the episode `env` has just been reset to, for a potential paid in metres
/// ([`shaping::PotentialUnits::Metres`]): the oracle's own geodesic start distance, else the
/// straight-line distance to the goal in the robot's first observation, never privileged.
pub(crate) fn episode_scale(env: &Env, state: Option<&StateEpisode>) -> f32 {
    match state {
        Some(StateEpisode::Oracle(oracle)) => oracle.start_distance(),
        _ => env.observation().goal_distance,
    }
}

/// What a [`Collector`] borrows from the trainer for one batch.
pub(crate) struct CollectorParts<'a> {
    pub agent: &'a PpoAgent,
    pub rng: &'a mut ChaCha8Rng,
    pub buffer: &'a mut RolloutBuffer,
    pub reward: &'a RewardFunction,
    pub potential: Option<&'a mut BoxedPotential>,
    pub state_potential: Option<&'a mut StatePotential>,
    pub env_config: &'a EnvConfig,
    pub settings: &'a TrainConfig,
    pub timings: &'a mut Timings,
    /// Actions every env takes instead of the policy's samples (`(0, 0)` once they run out), so a
    /// test can drive the trainer's rewards along a trajectory it chose; the policy still samples
    /// (the buffer needs its outputs), so a scripted batch must not be learnt from.
    pub script: Option<&'a [Action]>,
}

/// The learning controller of one batch of episodes.
pub(crate) struct Collector<'a> {
    pub agent: &'a PpoAgent,
    pub rng: &'a mut ChaCha8Rng,
    pub buffer: &'a mut RolloutBuffer,
    pub reward: &'a RewardFunction,
    pub potential: Option<&'a mut BoxedPotential>,
    /// ER+Oracle, ER+CostToGo: each env's episode potential (None otherwise).
    pub state_episodes: Option<Vec<StateEpisode>>,
    pub env_config: &'a EnvConfig,
    pub reward_scale: f32,
    pub record_steps: bool,
    pub timings: &'a mut Timings,
    /// Each env's latest flat observation (finished envs keep their last one).
    pub flats: Vec<Vec<f32>>,
    /// φ of each env's latest observation.
    pub phi: Vec<f32>,
    /// Version of the potential network that scores this batch.
    pub version: u64,
    pub extras: Vec<EpisodeExtras>,
    /// One env whose scorer computes a whole episode's φ at once
    /// ([`mnreward::OnlinePotential::score_fresh_episode`]): its states and steps wait here, and
    /// φ and the rewards are computed when the episode ends (`None`: per step). The policy never
    /// sees a reward while it acts, and the network only changes between batches, so the rewards
    /// are the same bits.
    pending: Option<Vec<PendingEpisode>>,
    /// See [`CollectorParts::script`]; `steps` counts the lockstep steps taken.
    script: Option<&'a [Action]>,
    steps: usize,
    /// The policy's inputs and outputs of the step in flight.
    policy: PolicyStep,
}

impl<'a> Collector<'a> {
    /// Starts a batch on envs just reset: scores φ(s_0) of every env.
    pub fn start(envs: &[Env], parts: CollectorParts<'a>) -> Result<Collector<'a>> {
        let CollectorParts { agent, rng, buffer, reward, mut potential, state_potential, env_config, settings, timings, script } = parts;
        // A scripted batch exists to be inspected: it always records its steps.
        let (reward_scale, record_steps) = (settings.reward_scale, settings.record_steps || script.is_some());
        let clock = Instant::now();
        let flats: Vec<Vec<f32>> = envs.iter().map(|e| e.observation().to_flat()).collect();
        let state_episodes = state_potential.map(|o| envs.iter().map(|e| o.begin(e)).collect::<Result<Vec<_>>>()).transpose()?;
        let whole_episodes = match potential.as_deref_mut() {
            Some(p) if envs.len() == 1 && p.num_envs() == 1 => p.score_fresh_episode(&[], &[])?.is_some(),
            _ => false,
        };
        let pending = whole_episodes.then(|| vec![PendingEpisode { states: flats.clone(), steps: Vec::new() }]);
        let phi = match (potential.as_deref_mut(), &state_episodes) {
            (Some(_), _) if pending.is_some() => vec![f32::NAN; envs.len()],
            (Some(p), _) => {
                (0..envs.len()).try_for_each(|i| p.reset_env(i))?;
                potential_step(p, &flats, env_config.laser.beams)?
            }
            (None, Some(episodes)) => state_step(episodes, envs, &flats)?,
            (None, None) => vec![f32::NAN; envs.len()],
        };
        timings.potential += clock.elapsed().as_secs_f64();
        let version = potential.as_deref().map_or(0, |p| p.version());
        let extras = phi
            .iter()
            .enumerate()
            .map(|(i, &p)| {
                let scale = episode_scale(&envs[i], state_episodes.as_ref().map(|e| &e[i]));
                // a waiting episode's φ(s_0) comes with the rest of its φ
                let phis = if pending.is_some() { Vec::new() } else { vec![p] };
                EpisodeExtras { phis, episode_scale: Some(scale), ..EpisodeExtras::default() }
            })
            .collect();
        let width = policy_input_len(env_config);
        Ok(Collector {
            agent,
            rng,
            buffer,
            reward,
            potential,
            state_episodes,
            env_config,
            reward_scale,
            record_steps,
            timings,
            flats,
            phi,
            version,
            extras,
            pending,
            script,
            steps: 0,
            policy: PolicyStep::new(width),
        })
    }

    /// The reward terms, the transition and the episode bookkeeping of one env's step.
    fn store(&mut self, k: usize, i: usize, step: &Step, phi_next: f32) -> Result<()> {
        let sampled = self.policy.sampled(k);
        let shaped = self.potential.is_some() || self.state_episodes.is_some();
        let phi = shaped.then_some((self.phi[i], phi_next, self.version));
        self.learner().store(self.buffer, i, step, &self.flats[i], sampled, phi, &mut self.extras[i])
    }

    /// What turns this batch's steps into stored transitions.
    fn learner(&self) -> Learner<'a> {
        Learner {
            agent: self.agent,
            reward: self.reward,
            env_config: self.env_config,
            reward_scale: self.reward_scale,
            record_steps: self.record_steps,
        }
    }

    /// Scores waiting env `i`'s episode so far in one call and stores its steps, in order, as
    /// [`Collector::observe`] would have one at a time.
    fn store_pending(&mut self, i: usize) -> Result<()> {
        let Some(pending) = self.pending.as_mut() else { return Ok(()) };
        let episode = std::mem::take(&mut pending[i]);
        if episode.steps.is_empty() {
            return Ok(());
        }
        let clock = Instant::now();
        let (scans, extras) = split_inputs(&episode.states, self.env_config.laser.beams);
        let potential = self.potential.as_deref_mut().expect("a waiting episode has a potential");
        let phis = potential.score_fresh_episode(&scans, &extras)?.expect("checked when the batch started");
        let scored = Instant::now();
        self.timings.potential += (scored - clock).as_secs_f64();
        self.extras[i].phis.push(phis[0]);
        let learner = self.learner();
        for (k, waiting) in episode.steps.iter().enumerate() {
            let sampled = Sampled { obs: &waiting.obs, raw_action: &waiting.raw_action, log_prob: waiting.log_prob, value: waiting.value };
            let phi = Some((phis[k], phis[k + 1], self.version));
            learner.store(self.buffer, i, &waiting.step, &episode.states[k + 1], sampled, phi, &mut self.extras[i])?;
        }
        self.phi[i] = phis[phis.len() - 1];
        self.timings.bookkeeping += scored.elapsed().as_secs_f64();
        Ok(())
    }

    /// Stores what still waits (an episode cut off without ending); a no-op per step.
    pub fn finish(&mut self) -> Result<()> {
        let waiting = self.pending.as_ref().map_or(0, Vec::len);
        (0..waiting).try_for_each(|i| self.store_pending(i))
    }
}

/// One env's episode waiting for its φ: its states s_0, s_1, … (flat observations) and its steps.
#[derive(Default)]
struct PendingEpisode {
    states: Vec<Vec<f32>>,
    steps: Vec<PendingStep>,
}

/// A step and the policy's sample it was taken from, owned until the episode is scored.
struct PendingStep {
    step: Step,
    obs: Vec<f32>,
    raw_action: [f32; 2],
    log_prob: f32,
    value: f32,
}

/// The policy's inputs and samples of the lockstep step in flight (both collectors).
pub(crate) struct PolicyStep {
    batch: Vec<f32>,
    act: Option<ActOutput>,
    input: Vec<f32>,
}

impl PolicyStep {
    /// Buffers for policy inputs `width` wide.
    pub fn new(width: usize) -> Self {
        Self { batch: Vec::new(), act: None, input: vec![0.0; width] }
    }

    /// The policy inputs of `flats` (flat observations), one row each.
    pub fn inputs<'f>(&mut self, env_config: &EnvConfig, flats: impl Iterator<Item = &'f [f32]>) -> &[f32] {
        self.batch.clear();
        for flat in flats {
            policy_input(flat, env_config, &mut self.input);
            self.batch.extend_from_slice(&self.input);
        }
        &self.batch
    }

    /// Samples actions for the envs whose observations are `flats`, in one forward pass, and
    /// keeps the inputs and outputs for [`PolicyStep::sampled`].
    pub fn sample<'f>(
        &mut self,
        agent: &PpoAgent,
        rng: &mut ChaCha8Rng,
        env_config: &EnvConfig,
        flats: impl Iterator<Item = &'f [f32]>,
    ) -> Result<Vec<Action>> {
        self.inputs(env_config, flats);
        let act = agent.act(&self.batch, rng)?;
        let actions = act.actions.chunks_exact(2).map(|a| Action::new(a[0], a[1])).collect();
        self.act = Some(act);
        Ok(actions)
    }

    /// Row `k` of the last [`PolicyStep::sample`].
    pub fn sampled(&self, k: usize) -> Sampled<'_> {
        let act = self.act.as_ref().expect("observe follows act");
        let width = self.input.len();
        Sampled {
            obs: &self.batch[k * width..(k + 1) * width],
            raw_action: &act.raw_actions[2 * k..2 * k + 2],
            log_prob: act.log_probs[k],
            value: act.values[k],
        }
    }
}

/// The policy's sample of one env's step.
pub(crate) struct Sampled<'s> {
    /// The policy input the action was chosen from.
    pub obs: &'s [f32],
    /// The raw Gaussian sample.
    pub raw_action: &'s [f32],
    /// Its log-probability.
    pub log_prob: f32,
    /// V(s_t).
    pub value: f32,
}

/// What turns a step into a stored transition: the reward, the scale PPO sees, and V(s_T) for
/// truncated episodes. Shared by the episode and the step collectors.
pub(crate) struct Learner<'a> {
    pub agent: &'a PpoAgent,
    pub reward: &'a RewardFunction,
    pub env_config: &'a EnvConfig,
    pub reward_scale: f32,
    pub record_steps: bool,
}

impl Learner<'_> {
    /// Computes the reward terms of env `i`'s `step` (`flat`: its new observation; `phi`: φ(s_{t−1}),
    /// φ(s_t) and their network's version, with a potential), pushes the transition and adds the
    /// step to the episode's extras.
    #[allow(clippy::too_many_arguments)]
    pub fn store(
        &self,
        buffer: &mut RolloutBuffer,
        i: usize,
        step: &Step,
        flat: &[f32],
        sampled: Sampled<'_>,
        phi: Option<(f32, f32, u64)>,
        ep: &mut EpisodeExtras,
    ) -> Result<()> {
        let mut transition = Transition::new(step_outcome(step.outcome), step.info.prev_goal_distance, step.info.goal_distance);
        if let Some((prev, next, _)) = phi {
            transition = transition.with_potential(prev, next);
        }
        if let Some(d0) = ep.episode_scale {
            transition = transition.with_episode_scale(d0);
        }
        let terms = self.reward.reward(&transition)?;
        let learner_reward = terms.total * self.reward_scale;
        // Truncation is not termination: bootstrap from V of the real last state.
        let final_value = if step.truncated {
            let mut input = vec![0.0; policy_input_len(self.env_config)];
            policy_input(flat, self.env_config, &mut input);
            Some(self.agent.value(&input)?[0])
        } else {
            None
        };
        buffer.push(
            i,
            BufferStep {
                obs: sampled.obs,
                raw_action: sampled.raw_action,
                log_prob: sampled.log_prob,
                value: sampled.value,
                reward: learner_reward,
                terminated: step.terminated,
                truncated: step.truncated,
                final_value,
            },
        )?;
        let (phi_prev, phi_next, potential_version) = phi.unwrap_or((f32::NAN, f32::NAN, 0));
        ep.phis.push(phi_next);
        add_terms(&mut ep.terms, &terms);
        if self.record_steps {
            ep.records.push(StepRecord { phi_prev, phi_next, potential_version, terms, learner_reward });
        }
        Ok(())
    }
}

impl Controller for Collector<'_> {
    type Error = Error;

    fn act(&mut self, _envs: &[Env], running: &[usize]) -> Result<Vec<Action>> {
        let clock = Instant::now();
        let sampled = self.policy.sample(self.agent, self.rng, self.env_config, running.iter().map(|&i| &self.flats[i][..]))?;
        let actions = match self.script {
            Some(script) => vec![script.get(self.steps).copied().unwrap_or(Action::new(0.0, 0.0)); running.len()],
            None => sampled,
        };
        self.steps += 1;
        self.timings.policy += clock.elapsed().as_secs_f64();
        Ok(actions)
    }

    fn observe(&mut self, envs: &[Env], steps: &[(usize, &Step)]) -> Result<()> {
        let clock = Instant::now();
        for (i, step) in steps {
            self.flats[*i] = step.observation.to_flat();
        }
        if let Some(pending) = self.pending.as_mut() {
            let mut ended = Vec::new();
            for (k, (i, step)) in steps.iter().enumerate() {
                let sampled = self.policy.sampled(k);
                let raw_action = [sampled.raw_action[0], sampled.raw_action[1]];
                let waiting = PendingStep {
                    step: (*step).clone(),
                    obs: sampled.obs.to_vec(),
                    raw_action,
                    log_prob: sampled.log_prob,
                    value: sampled.value,
                };
                pending[*i].steps.push(waiting);
                pending[*i].states.push(self.flats[*i].clone());
                if step.terminated || step.truncated {
                    ended.push(*i);
                }
            }
            self.timings.bookkeeping += clock.elapsed().as_secs_f64();
            return ended.into_iter().try_for_each(|i| self.store_pending(i));
        }
        // φ(s_t) from the same snapshot as φ(s_{t−1}); finished envs just repeat their last state.
        let phi_next = match (self.potential.as_deref_mut(), &self.state_episodes) {
            (Some(p), _) => potential_step(p, &self.flats, self.env_config.laser.beams)?,
            (None, Some(episodes)) => {
                // Only the envs that stepped move: the others keep their last φ.
                let mut phi = self.phi.clone();
                for (i, _) in steps {
                    phi[*i] = episodes[*i].phi_at(envs[*i].pose().position(), &self.flats[*i])?;
                }
                phi
            }
            (None, None) => vec![f32::NAN; self.flats.len()],
        };
        let scored = Instant::now();
        self.timings.potential += (scored - clock).as_secs_f64();
        for (k, (i, step)) in steps.iter().enumerate() {
            self.store(k, *i, step, phi_next[*i])?;
        }
        self.phi = phi_next;
        self.timings.bookkeeping += scored.elapsed().as_secs_f64();
        Ok(())
    }
}

/// Feeds every env's current observation to the potential and returns φ per env.
fn potential_step(potential: &mut BoxedPotential, flats: &[Vec<f32>], beams: usize) -> Result<Vec<f32>> {
    let (scans, extras) = split_inputs(flats, beams);
    Ok(potential.step(&scans, &extras)?)
}

/// The state potential's φ at every env's current state (`flats`: their flat observations).
fn state_step(episodes: &[StateEpisode], envs: &[Env], flats: &[Vec<f32>]) -> Result<Vec<f32>> {
    episodes.iter().zip(envs).zip(flats).map(|((episode, env), flat)| episode.phi_at(env.pose().position(), flat)).collect()
}

fn add_terms(sum: &mut RewardTerms, t: &RewardTerms) {
    sum.arrival += t.arrival;
    sum.collision += t.collision;
    sum.euclidean += t.euclidean;
    sum.potential += t.potential;
    sum.total += t.total;
}
