//! The one episode driver: it steps one or several [`Env`]s in lockstep from their current
//! (just reset) state to the end of their episodes, asking a [`Controller`] for the actions,
//! and records every episode as an [`EpisodeRecord`].
//!
//! Everything that runs episodes in this workspace goes through [`drive`]: training (a batch of
//! envs and a learning policy), evaluation, replays, figures, the Pre-data set (the A* + DWA
//! expert and the random agent) and the examples. A controller sees all running envs at once, so
//! a neural policy can batch its forward pass; a controller of one env at a time, such as a
//! planner, implements [`Agent`] instead and is driven through [`drive_agent`].
//!
//! ```
//! use navsim::rollout::{drive_agent, Agent};
//! use navsim::{builtin, Action, Env};
//!
//! /// Drives straight ahead at half speed.
//! struct Ahead;
//! impl Agent for Ahead {
//!     type Error = navsim::Error;
//!     fn act(&mut self, _env: &Env) -> navsim::Result<Action> {
//!         Ok(Action::new(0.4, 0.0))
//!     }
//! }
//!
//! let mut env = Env::for_map(builtin::map("t_map_1")?)?;
//! env.reset(Some(0))?;
//! let episode = drive_agent(&mut env, &mut Ahead)?;
//! assert!(episode.outcome.is_done());
//! assert_eq!(episode.observations.len(), episode.steps() + 1); // s_0 … s_T
//! # Ok::<(), navsim::Error>(())
//! ```

use std::time::Instant;

use crate::{Action, Env, Outcome, Pose, Step};

/// Chooses the actions of a batch of envs stepped in lockstep.
pub trait Controller {
    /// The controller's error type; the driver's own (navsim) errors convert into it.
    type Error: From<crate::Error>;

    /// Prepares for the episode env `index` has just been reset to (plans, clears state).
    fn begin(&mut self, _index: usize, _env: &Env) -> Result<(), Self::Error> {
        Ok(())
    }

    /// The actions of the envs `running` (indices into `envs`, ascending), in that order.
    fn act(&mut self, envs: &[Env], running: &[usize]) -> Result<Vec<Action>, Self::Error>;

    /// Sees the steps just taken, `(index, step)` for every env that was running, after all of
    /// them have stepped (a learner computes rewards and stores transitions here).
    fn observe(&mut self, _envs: &[Env], _steps: &[(usize, &Step)]) -> Result<(), Self::Error> {
        Ok(())
    }
}

/// Drives one env at a time: a planner, a scripted controller.
pub trait Agent {
    /// The agent's error type.
    type Error: From<crate::Error>;

    /// Prepares for the episode the env has just been reset to.
    fn begin(&mut self, _env: &Env) -> Result<(), Self::Error> {
        Ok(())
    }

    /// The command for the env's current state.
    fn act(&mut self, env: &Env) -> Result<Action, Self::Error>;
}

/// One agent per env as a [`Controller`] (agent `i` drives env `i`).
pub struct PerEnv<'a, A>(pub &'a mut [A]);

impl<A: Agent> Controller for PerEnv<'_, A> {
    type Error = A::Error;

    fn begin(&mut self, index: usize, env: &Env) -> Result<(), A::Error> {
        self.0[index].begin(env)
    }

    fn act(&mut self, envs: &[Env], running: &[usize]) -> Result<Vec<Action>, A::Error> {
        running.iter().map(|&i| self.0[i].act(&envs[i])).collect()
    }
}

/// One whole episode as the driver recorded it.
#[derive(Debug, Clone, PartialEq)]
pub struct EpisodeRecord {
    /// Flat observations `s_0 … s_T` (see [`crate::Observation::write_flat`]): `s_t` is what the
    /// robot saw before action `a_t`, `s_T` the final observation.
    pub observations: Vec<Vec<f32>>,
    /// Poses at each observation (start included).
    pub poses: Vec<Pose>,
    /// Simulated time at each observation (s).
    pub times: Vec<f32>,
    /// The moving obstacles' clock at each observation (s; for rendering).
    pub obstacle_clocks: Vec<f32>,
    /// The applied (clipped) actions `a_0 … a_{T−1}`.
    pub actions: Vec<Action>,
    /// How the episode ended.
    pub outcome: Outcome,
    /// The last step ended the episode at the goal or in a collision.
    pub terminated: bool,
    /// The last step hit the step limit.
    pub truncated: bool,
    /// What the episode's collision was with, if it ended in one ([`crate::StepInfo::collided_with`]).
    pub collided_with: Option<crate::Obstacle>,
}

impl EpisodeRecord {
    fn start(env: &Env) -> EpisodeRecord {
        let mut flat = vec![0.0; env.observation_len()];
        env.write_flat_observation(&mut flat);
        EpisodeRecord {
            observations: vec![flat],
            poses: vec![env.pose()],
            times: vec![env.time()],
            obstacle_clocks: vec![env.obstacle_clock()],
            actions: Vec::new(),
            outcome: Outcome::Running,
            terminated: false,
            truncated: false,
            collided_with: None,
        }
    }

    fn push(&mut self, env: &Env, step: &Step) {
        let mut flat = vec![0.0; env.observation_len()];
        step.observation.write_flat(&mut flat);
        self.observations.push(flat);
        self.poses.push(step.info.pose);
        self.times.push(step.info.time);
        self.obstacle_clocks.push(env.obstacle_clock());
        self.actions.push(step.info.applied_action);
        self.outcome = step.outcome;
        self.terminated = step.terminated;
        self.truncated = step.truncated;
        self.collided_with = step.info.collided_with;
    }

    /// Number of actions `T`.
    pub fn steps(&self) -> usize {
        self.actions.len()
    }

    /// Length (m) of the path the robot drove: the sum of its pose-to-pose distances.
    pub fn path_length(&self) -> f32 {
        self.poses.windows(2).map(|w| w[0].position().distance(w[1].position())).sum()
    }

    /// Whether the robot reached the goal.
    pub fn arrived(&self) -> bool {
        self.outcome == Outcome::Arrived
    }

    /// The episode as frames for [`crate::render::episode_gif`].
    #[cfg(feature = "render")]
    pub fn frames(&self) -> Vec<crate::render::Frame> {
        let beams = self.observations[0].len() - 4;
        (0..self.poses.len())
            .map(|t| crate::render::Frame {
                pose: self.poses[t],
                scan: self.observations[t][..beams].to_vec(),
                time: self.times[t],
                obstacle_clock: self.obstacle_clocks[t],
            })
            .collect()
    }
}

/// What [`drive`] returns: one record per env, and the time spent inside [`Env::step`].
#[derive(Debug, Clone, PartialEq)]
pub struct Rollout {
    /// Env `i`'s episode.
    pub episodes: Vec<EpisodeRecord>,
    /// Wall time spent stepping the envs (s).
    pub sim_seconds: f64,
}

/// Drives every env from its current state (call it right after `reset`) until each episode
/// ends. Per lockstep step: the controller acts for the running envs, each of them steps, then the
/// controller observes all of those steps. An env whose episode ended waits for the others.
pub fn drive<C: Controller>(envs: &mut [Env], controller: &mut C) -> Result<Rollout, C::Error> {
    let mut episodes: Vec<EpisodeRecord> = envs.iter().map(EpisodeRecord::start).collect();
    for (i, env) in envs.iter().enumerate() {
        controller.begin(i, env)?;
    }
    let mut sim_seconds = 0.0;
    let mut running: Vec<usize> = (0..envs.len()).filter(|&i| envs[i].ended().is_none()).collect();
    while !running.is_empty() {
        sim_seconds += lockstep(envs, controller, &running, &mut episodes)?;
        running.retain(|&i| envs[i].ended().is_none());
    }
    Ok(Rollout { episodes, sim_seconds })
}

/// One lockstep step of the envs `running`: the controller acts for them, each steps and its
/// record grows, then the controller observes all of those steps. Returns the time spent inside
/// [`Env::step`] (s).
fn lockstep<C: Controller>(
    envs: &mut [Env],
    controller: &mut C,
    running: &[usize],
    records: &mut [EpisodeRecord],
) -> Result<f64, C::Error> {
    let actions = controller.act(envs, running)?;
    if actions.len() != running.len() {
        return Err(crate::Error::InvalidConfig {
            field: "actions",
            reason: format!("the controller gave {} actions for {} running envs", actions.len(), running.len()),
        }
        .into());
    }
    let clock = Instant::now();
    let mut steps = Vec::with_capacity(running.len());
    for (&i, &action) in running.iter().zip(&actions) {
        steps.push((i, envs[i].step(action)?));
    }
    let sim_seconds = clock.elapsed().as_secs_f64();
    for (i, step) in &steps {
        records[*i].push(&envs[*i], step);
    }
    let views: Vec<(usize, &Step)> = steps.iter().map(|(i, s)| (*i, s)).collect();
    controller.observe(envs, &views)?;
    Ok(sim_seconds)
}

/// A [`Controller`] of envs that run on (step-based rollouts, as in SB3 and CleanRL): it is told
/// when an episode ends and resets that env for the next one (autoreset).
pub trait Continuing: Controller {
    /// Env `index`'s episode ended with `record` (after [`Controller::observe`] saw its last step);
    /// reset `env` for the next episode (replacing it for another map is allowed). The driver then
    /// starts a new record and calls [`Controller::begin`].
    fn episode_ended(&mut self, index: usize, record: EpisodeRecord, env: &mut Env) -> Result<(), Self::Error>;
}

/// Drives envs that never stop for a fixed number of lockstep steps at a time, keeping the
/// records of the episodes in flight between calls (one PPO rollout per call).
pub struct ContinuingDriver {
    records: Vec<EpisodeRecord>,
}

impl ContinuingDriver {
    /// Starts recording envs that were just reset, and calls [`Controller::begin`] for each.
    pub fn start<C: Controller>(envs: &[Env], controller: &mut C) -> Result<ContinuingDriver, C::Error> {
        for (i, env) in envs.iter().enumerate() {
            controller.begin(i, env)?;
        }
        Ok(ContinuingDriver { records: envs.iter().map(EpisodeRecord::start).collect() })
    }

    /// The records of the episodes in flight, env by env.
    pub fn in_flight(&self) -> &[EpisodeRecord] {
        &self.records
    }

    /// Steps every env `steps` times: per lockstep step the controller acts for all envs, each
    /// steps, the controller observes all steps, then every env whose episode ended is handed to
    /// [`Continuing::episode_ended`] (ascending index) and begins again. Returns the wall time
    /// spent inside [`Env::step`] (s).
    pub fn run<C: Continuing>(&mut self, envs: &mut [Env], controller: &mut C, steps: usize) -> Result<f64, C::Error> {
        if self.records.len() != envs.len() {
            return Err(crate::Error::InvalidConfig {
                field: "envs",
                reason: format!("the driver records {} envs, {} were given", self.records.len(), envs.len()),
            }
            .into());
        }
        let all: Vec<usize> = (0..envs.len()).collect();
        let mut sim_seconds = 0.0;
        for _ in 0..steps {
            sim_seconds += lockstep(envs, controller, &all, &mut self.records)?;
            for (i, env) in envs.iter_mut().enumerate() {
                if env.ended().is_some() {
                    let record = std::mem::replace(&mut self.records[i], EpisodeRecord::start(env));
                    controller.episode_ended(i, record, env)?;
                    if env.ended().is_some() {
                        return Err(crate::Error::InvalidConfig {
                            field: "episode_ended",
                            reason: format!("env {i} was not reset after its episode ended"),
                        }
                        .into());
                    }
                    self.records[i] = EpisodeRecord::start(env);
                    controller.begin(i, env)?;
                }
            }
        }
        Ok(sim_seconds)
    }
}

/// Drives one env's episode (from its current state) with a one-env [`Agent`].
pub fn drive_agent<A: Agent>(env: &mut Env, agent: &mut A) -> Result<EpisodeRecord, A::Error> {
    let rollout = drive(std::slice::from_mut(env), &mut PerEnv(std::slice::from_mut(agent)))?;
    Ok(rollout.episodes.into_iter().next().expect("one env, one episode"))
}

/// Drives one env's episode (from its current state) with a batch [`Controller`].
pub fn drive_one<C: Controller>(env: &mut Env, controller: &mut C) -> Result<EpisodeRecord, C::Error> {
    let rollout = drive(std::slice::from_mut(env), controller)?;
    Ok(rollout.episodes.into_iter().next().expect("one env, one episode"))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::builtin;
    use std::sync::Arc;

    struct Turn(f32);
    impl Agent for Turn {
        type Error = crate::Error;
        fn act(&mut self, _env: &Env) -> crate::Result<Action> {
            Ok(Action::new(0.5, self.0))
        }
    }

    #[test]
    fn lockstep_equals_one_env_at_a_time() {
        let map = Arc::new(builtin::map("t_map_2").unwrap());
        let config = crate::EnvConfig::for_map(&map);
        let mut envs: Vec<Env> = (0..3).map(|_| Env::new(map.clone(), config.clone()).unwrap()).collect();
        for (i, env) in envs.iter_mut().enumerate() {
            env.reset(Some(i as u64)).unwrap();
        }
        let mut agents = [Turn(0.0), Turn(0.3), Turn(-0.4)];
        let batch = drive(&mut envs, &mut PerEnv(&mut agents)).unwrap();
        for (i, agent) in agents.iter_mut().enumerate() {
            let mut env = Env::new(map.clone(), config.clone()).unwrap();
            env.reset(Some(i as u64)).unwrap();
            let one = drive_agent(&mut env, agent).unwrap();
            assert_eq!(one, batch.episodes[i], "env {i}");
            assert!(one.outcome.is_done());
            assert_eq!((one.observations.len(), one.poses.len(), one.times.len()), (one.steps() + 1, one.steps() + 1, one.steps() + 1));
            assert_eq!(one.terminated, one.outcome.is_terminal());
            assert_eq!(one.truncated, one.outcome == Outcome::TimedOut);
        }
    }

    /// Resets each finished env with the next seed and keeps the finished records.
    struct Resetting {
        agents: Vec<Turn>,
        next_seed: u64,
        finished: Vec<(usize, EpisodeRecord)>,
    }
    impl Controller for Resetting {
        type Error = crate::Error;
        fn act(&mut self, envs: &[Env], running: &[usize]) -> crate::Result<Vec<Action>> {
            running.iter().map(|&i| self.agents[i].act(&envs[i])).collect()
        }
    }
    impl Continuing for Resetting {
        fn episode_ended(&mut self, index: usize, record: EpisodeRecord, env: &mut Env) -> crate::Result<()> {
            self.finished.push((index, record));
            env.reset(Some(self.next_seed))?;
            self.next_seed += 1;
            Ok(())
        }
    }

    #[test]
    fn continuing_episodes_equal_whole_episodes_and_split_anywhere() {
        let map = Arc::new(builtin::map("t_map_2").unwrap());
        let config = crate::EnvConfig::for_map(&map);
        let fresh = |seed: u64| {
            let mut env = Env::new(map.clone(), config.clone()).unwrap();
            env.reset(Some(seed)).unwrap();
            env
        };
        let turns = [0.0, 0.3, -0.4];
        let run = |chunks: &[usize]| {
            let mut envs: Vec<Env> = (0..3).map(|i| fresh(i as u64)).collect();
            let mut c = Resetting { agents: turns.iter().map(|&w| Turn(w)).collect(), next_seed: 100, finished: vec![] };
            let mut driver = ContinuingDriver::start(&envs, &mut c).unwrap();
            for &n in chunks {
                driver.run(&mut envs, &mut c, n).unwrap();
            }
            let in_flight: Vec<usize> = driver.in_flight().iter().map(EpisodeRecord::steps).collect();
            (c.finished, in_flight)
        };
        let (one_call, flight) = run(&[300]);
        assert_eq!(run(&[1, 7, 150, 142]), (one_call.clone(), flight.clone()), "rollout boundaries change nothing");
        assert!(one_call.len() > 3, "episodes must end and restart within 300 steps");
        // Every finished episode is the whole episode its env would drive on its own.
        let mut seed_of = [0u64, 1, 2];
        for (next, (i, record)) in (100..).zip(&one_call) {
            let mut env = fresh(seed_of[*i]);
            let mut agent = Turn(turns[*i]);
            assert_eq!(&drive_agent(&mut env, &mut agent).unwrap(), record, "env {i}, seed {}", seed_of[*i]);
            seed_of[*i] = next;
        }
        assert_eq!(one_call.iter().map(|(_, r)| r.steps()).sum::<usize>() + flight.iter().sum::<usize>(), 900);
    }

    #[test]
    fn a_controller_giving_too_few_actions_is_an_error() {
        struct Silent;
        impl Controller for Silent {
            type Error = crate::Error;
            fn act(&mut self, _envs: &[Env], _running: &[usize]) -> crate::Result<Vec<Action>> {
                Ok(Vec::new())
            }
        }
        let mut env = Env::for_map(builtin::map("t_map_1").unwrap()).unwrap();
        env.reset(Some(0)).unwrap();
        let err = drive_one(&mut env, &mut Silent).unwrap_err();
        assert!(err.to_string().contains("actions"), "{err}");
    }
}
