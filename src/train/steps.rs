//! Step-based rollouts (SB3's and CleanRL's regime): `num_envs` envs step `n_steps` times each,
//! resetting as their episodes end, then PPO updates once; the episodes still running are
//! bootstrapped from V(s_t) and go on in the next rollout.
//!
//! Algorithm 2 still runs per episode: a finished episode is labelled, joins L′ and, every
//! `update_every` episodes, the potential network learns from L′ at once, in the middle of a
//! rollout. Each env's episode is scored by the snapshot the network had when that episode began
//! ([`mnreward::EpisodePotential`]), so no episode's shaping mixes two networks.

use std::time::Instant;

use mnreward::EpisodePotential;
use navsim::rollout::{Continuing, ContinuingDriver, Controller, EpisodeRecord};
use navsim::{Action, Env, Step};
use ppo::UpdateStats;

use super::collect::{EpisodeExtras, Learner, PolicyStep};
use super::state_potential::StateEpisode;
use super::{IterationLog, Trainer};
use crate::error::{Error, Result};
use crate::rollout::inputs::mn_inputs;
use crate::rollout::mn_trajectory;

/// One env's episode in flight.
#[derive(Default)]
struct InFlight {
    /// The potential snapshot scoring it (None without a potential).
    potential: Option<EpisodePotential>,
    /// ER+Oracle's or ER+CostToGo's potential of this episode.
    state: Option<StateEpisode>,
    /// φ of its latest state (NaN without a potential).
    phi: f32,
    extras: EpisodeExtras,
}

/// The learning controller of step-based rollouts: the trainer, with every env's episode in flight.
struct StepLoop<'t, 'a> {
    trainer: &'t mut Trainer<'a>,
    observer: &'t mut dyn FnMut(&IterationLog),
    in_flight: Vec<InFlight>,
    /// Each env's latest flat observation.
    flats: Vec<Vec<f32>>,
    /// The statistics of the latest PPO update (logged with the episodes that end after it).
    last_stats: UpdateStats,
    /// The policy's inputs and outputs of the step in flight.
    policy: PolicyStep,
}

/// Runs step-based rollouts of `n_steps` per env until the trainer's budget is spent.
pub(super) fn run(trainer: &mut Trainer<'_>, n_steps: usize, observer: &mut dyn FnMut(&IterationLog)) -> Result<()> {
    // The envs leave the trainer for the loop (the driver steps them while the controller, which
    // holds the trainer, resets them); they come back at the end.
    let mut envs = std::mem::take(&mut trainer.envs);
    for env in envs.iter_mut() {
        trainer.next_episode(env)?;
    }
    let width = crate::rollout::policy_input_len(&trainer.env_config);
    let mut lp = StepLoop {
        in_flight: envs.iter().map(|_| InFlight::default()).collect(),
        flats: envs.iter().map(|e| e.observation().to_flat()).collect(),
        trainer,
        observer,
        last_stats: UpdateStats::default(),
        policy: PolicyStep::new(width),
    };
    let result = (|| {
        let mut driver = ContinuingDriver::start(&envs, &mut lp)?;
        while !lp.trainer.finished() {
            // Collect n_steps per env; episodes that end are learnt from and restart on the spot.
            let sim = driver.run(&mut envs, &mut lp, n_steps)?;
            lp.trainer.timings.sim += sim;
            lp.trainer.env_steps += (n_steps * envs.len()) as u64;
            // The episodes still running continue after the rollout: bootstrap them from V(s_t).
            let clock = Instant::now();
            let inputs = lp.policy.inputs(&lp.trainer.env_config, lp.flats.iter().map(Vec::as_slice));
            let values = lp.trainer.agent.value(inputs)?;
            lp.trainer.timings.policy += clock.elapsed().as_secs_f64();
            lp.trainer.buffer.finish(&values)?;
            lp.last_stats = lp.trainer.update_policy()?;
        }
        Ok(())
    })();
    trainer.envs = envs;
    result
}

impl StepLoop<'_, '_> {
    /// φ of env `i`'s latest state (at `env`'s pose) under its episode's snapshot.
    fn score(&mut self, i: usize, env: &Env) -> Result<f32> {
        if let Some(state) = &self.in_flight[i].state {
            // The flat observation is already at hand: the cost-to-go need not build it again.
            return state.phi_at(env.pose().position(), &self.flats[i]);
        }
        let (Some(p), Some(episode)) = (self.trainer.potential.as_deref(), self.in_flight[i].potential.as_mut()) else {
            return Ok(f32::NAN);
        };
        let (scan, extra) = mn_inputs(&self.flats[i], self.trainer.env_config.laser.beams);
        Ok(p.step_episode(episode, scan, &extra)?)
    }
}

impl StepLoop<'_, '_> {
    /// [`StepLoop::score`] of every env in `steps` (their flats already updated), in their order.
    /// The MN's episodes go to the potential together: those begun under one version of its
    /// weights share one read of them (the same bits as one at a time).
    fn score_stepped(&mut self, envs: &[Env], steps: &[(usize, &Step)]) -> Result<Vec<f32>> {
        // the oracle's and the cost-to-go's φ (which `score` puts first) are per state
        let per_state = self.in_flight.iter().any(|f| f.state.is_some());
        let (Some(p), false) = (self.trainer.potential.as_deref(), per_state) else {
            return steps.iter().map(|(i, _)| self.score(*i, &envs[*i])).collect();
        };
        let beams = self.trainer.env_config.laser.beams;
        let mut slots: Vec<Option<&mut EpisodePotential>> = self.in_flight.iter_mut().map(|f| f.potential.as_mut()).collect();
        let (mut episodes, mut scans, mut extras, mut at) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
        for (k, (i, _)) in steps.iter().enumerate() {
            // an env without an episode snapshot scores NaN, as `score` does
            let Some(episode) = slots[*i].take() else { continue };
            let (scan, extra) = mn_inputs(&self.flats[*i], beams);
            scans.extend_from_slice(scan);
            extras.extend_from_slice(&extra);
            episodes.push(episode);
            at.push(k);
        }
        let mut phis = vec![f32::NAN; steps.len()];
        for (k, phi) in at.into_iter().zip(p.step_episodes(&mut episodes, &scans, &extras)?) {
            phis[k] = phi;
        }
        Ok(phis)
    }
}

impl Controller for StepLoop<'_, '_> {
    type Error = Error;

    /// A new episode in env `i`: it takes the potential's current snapshot and scores φ(s_0).
    fn begin(&mut self, i: usize, env: &Env) -> Result<()> {
        let clock = Instant::now();
        self.flats[i] = env.observation().to_flat();
        let potential = self.trainer.potential.as_deref().map(|p| p.begin_episode()).transpose()?;
        let state = self.trainer.state_potential.as_mut().map(|o| o.begin(env)).transpose()?;
        let episode_scale = Some(super::collect::episode_scale(env, state.as_ref()));
        self.in_flight[i] = InFlight { potential, state, ..InFlight::default() };
        self.in_flight[i].extras.episode_scale = episode_scale;
        let phi = self.score(i, env)?;
        self.in_flight[i].phi = phi;
        self.in_flight[i].extras.phis.push(phi);
        self.trainer.timings.potential += clock.elapsed().as_secs_f64();
        Ok(())
    }

    fn act(&mut self, _envs: &[Env], running: &[usize]) -> Result<Vec<Action>> {
        let clock = Instant::now();
        let t = &mut *self.trainer;
        let actions = self.policy.sample(&t.agent, &mut t.action_rng, &t.env_config, running.iter().map(|&i| &self.flats[i][..]))?;
        self.trainer.timings.policy += clock.elapsed().as_secs_f64();
        Ok(actions)
    }

    fn observe(&mut self, envs: &[Env], steps: &[(usize, &Step)]) -> Result<()> {
        let clock = Instant::now();
        for (i, step) in steps {
            self.flats[*i] = step.observation.to_flat();
        }
        // φ(s_t) of every env from the snapshot that scored its φ(s_{t−1}).
        let phis_next = self.score_stepped(envs, steps)?;
        self.trainer.timings.potential += clock.elapsed().as_secs_f64();
        for (k, ((i, step), phi_next)) in steps.iter().zip(phis_next).enumerate() {
            let scored = Instant::now();
            let sampled = self.policy.sampled(k);
            let ep = &mut self.in_flight[*i];
            let version = match (&ep.potential, &ep.state) {
                (Some(p), _) => Some(p.version()),
                (None, Some(_)) => Some(0),
                (None, None) => None,
            };
            let phi = version.map(|v| (ep.phi, phi_next, v));
            let t = &mut *self.trainer;
            let learner = Learner {
                agent: &t.agent,
                reward: &t.reward,
                env_config: &t.env_config,
                reward_scale: t.settings.reward_scale,
                record_steps: t.settings.record_steps,
            };
            learner.store(&mut t.buffer, *i, step, &self.flats[*i], sampled, phi, &mut ep.extras)?;
            ep.phi = phi_next;
            t.timings.bookkeeping += scored.elapsed().as_secs_f64();
        }
        Ok(())
    }
}

impl Continuing for StepLoop<'_, '_> {
    /// Counts the episode as an iteration, adds it to L′, updates the potential when due (the
    /// other envs keep their snapshots), logs it, and resets the env with the next episode seed.
    fn episode_ended(&mut self, i: usize, record: EpisodeRecord, env: &mut Env) -> Result<()> {
        let extras = std::mem::take(&mut self.in_flight[i].extras);
        let t = &mut *self.trainer;
        let success = record.arrived();
        let point = t.tracker.push(success);
        let iteration = t.tracker.iterations();
        let mut potential_updated = false;
        if let Some(p) = t.potential.as_mut() {
            let clock = Instant::now();
            p.add_trajectory(mn_trajectory(&record.observations, t.env_config.laser.beams, success, env.map().name()))?;
            if iteration.is_multiple_of(t.update_every) {
                p.update()?;
                potential_updated = true;
            }
            t.timings.potential_update += clock.elapsed().as_secs_f64();
        }
        let log = IterationLog::new(iteration, &record, extras, point.map(|p| p.success_rate), &self.last_stats, potential_updated);
        (self.observer)(&log);
        t.logs.push(log);
        let clock = Instant::now();
        t.next_episode(env)?;
        t.timings.sim += clock.elapsed().as_secs_f64();
        Ok(())
    }
}
