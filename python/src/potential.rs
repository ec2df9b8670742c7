//! The potential a vector env shapes its reward with: none (ER), a state potential (the oracle,
//! the cost-to-go) or the matching network, each env's episode under its own snapshot.

use mapless::train::{BoxedPotential, CostToGoPotential, GeodesicOracle, StateEpisode, StatePotential};
use mnreward::EpisodePotential;
use navsim::Env;
use pyo3::prelude::*;
use shaping::RewardKind;

use crate::common::value_error;

/// The potential a [`NativeVecEnv`] shapes its reward with, and each env's episode under it.
pub(crate) enum VecPotential {
    /// ER: no potential.
    None,
    /// ER+Oracle (the privileged geodesic potential) or ER+CostToGo (the learned one): the
    /// trainer's own state potentials (`mapless::train::state_potential`).
    State { potential: StatePotential, episodes: Vec<Option<StateEpisode>> },
    /// ER+MNR: the matching network, each env's episode scored by the snapshot it began with.
    Network(Box<NetworkPotential>),
}

/// The matching network of ER+MNR in a vector env: Algorithm 2 as the Rust trainer's step-based
/// rollouts run it (`mapless::train::steps`). Each env's episode is scored by the network's
/// snapshot from the moment the env's previous episode ended (or the first reset); with
/// fine-tuning, every finished episode joins L′ labelled by its arrival and every `update_every`
/// finished episodes the network learns from L′, in env order within a step.
pub(crate) struct NetworkPotential {
    /// In a mutex only so that the vector env is `Sync`, as a Python class must be; every use but
    /// `save` has the env mutably and does not lock.
    pub(crate) potential: std::sync::Mutex<BoxedPotential>,
    pub(crate) episodes: Vec<Option<EpisodePotential>>,
    /// The snapshot an env's next episode is scored by, taken when its last one ended.
    pub(crate) next: Vec<Option<EpisodePotential>>,
    /// `Some(update_every)` when the network is fine-tuned.
    pub(crate) update_every: Option<usize>,
    /// Every env's flat observations `s_0 … s_t` of its episode so far (fine-tuning only).
    pub(crate) observations: Vec<Vec<Vec<f32>>>,
    pub(crate) finished: usize,
    pub(crate) updates: usize,
}

impl VecPotential {
    /// Forgets every episode in flight (an explicit reset): the next ones are scored by the network
    /// as it is now.
    pub(crate) fn restart(&mut self) {
        if let VecPotential::Network(net) = self {
            net.next.iter_mut().for_each(|n| *n = None);
            net.observations.iter_mut().for_each(Vec::clear);
        }
    }

    /// φ(s_0) of env `i`'s new episode.
    pub(crate) fn begin(&mut self, i: usize, env: &Env, flat: &[f32]) -> Result<f32, String> {
        let err = |e: &dyn std::fmt::Display| e.to_string();
        match self {
            VecPotential::None => Ok(f32::NAN),
            VecPotential::State { potential, episodes } => {
                let episode = potential.begin(env).map_err(|e| err(&e))?;
                let phi = episode.phi(env).map_err(|e| err(&e))?;
                episodes[i] = Some(episode);
                Ok(phi)
            }
            VecPotential::Network(net) => {
                let potential = net.potential.get_mut().map_err(|e| err(&e))?;
                let mut episode = match net.next[i].take() {
                    Some(snapshot) => snapshot,
                    None => potential.begin_episode().map_err(|e| err(&e))?,
                };
                let beams = env.config().laser.beams;
                let phi = potential.step_episode(&mut episode, &flat[..beams], &flat[beams..beams + 2]).map_err(|e| err(&e))?;
                net.episodes[i] = Some(episode);
                if net.update_every.is_some() {
                    net.observations[i] = vec![flat.to_vec()];
                }
                Ok(phi)
            }
        }
    }

    /// φ(s_t) of env `i`'s episode after a step to `flat` (the robot at `position` on map
    /// `map`); when the episode ended (`arrived` or not), the episode joins L′ and the network may
    /// learn, as in Algorithm 2.
    pub(crate) fn step(
        &mut self,
        i: usize,
        flat: &[f32],
        beams: usize,
        position: navsim::Vec2,
        map: &str,
        ended: Option<bool>,
    ) -> Result<f32, String> {
        let err = |e: &dyn std::fmt::Display| e.to_string();
        match self {
            VecPotential::None => Ok(f32::NAN),
            VecPotential::State { episodes, .. } => {
                let episode = episodes[i].as_ref().ok_or("the state potential scored a step before its episode began")?;
                episode.phi_at(position, flat).map_err(|e| err(&e))
            }
            VecPotential::Network(net) => {
                let potential = net.potential.get_mut().map_err(|e| err(&e))?;
                let episode = net.episodes[i].as_mut().ok_or("the network scored a step before its episode began")?;
                let phi = potential.step_episode(episode, &flat[..beams], &flat[beams..beams + 2]).map_err(|e| err(&e))?;
                if let Some(update_every) = net.update_every {
                    net.observations[i].push(flat.to_vec());
                    if let Some(arrived) = ended {
                        let observations = std::mem::take(&mut net.observations[i]);
                        let trajectory = mapless::rollout::mn_trajectory(&observations, beams, arrived, map);
                        potential.add_trajectory(trajectory).map_err(|e| err(&e))?;
                        net.finished += 1;
                        if net.finished.is_multiple_of(update_every) {
                            potential.update().map_err(|e| err(&e))?;
                            net.updates += 1;
                        }
                    }
                }
                if ended.is_some() {
                    // The next episode is scored by the network as it is now, after this episode's
                    // update and before any later env's, as in the trainer.
                    net.next[i] = Some(potential.begin_episode().map_err(|e| err(&e))?);
                }
                Ok(phi)
            }
        }
    }
}

/// The potential of reward kind `kind` for a vector env, from the trainer's own builders.
pub(crate) fn vec_potential(kind: RewardKind, num_envs: usize, network: &NetworkArgs, env: &navsim::EnvConfig) -> PyResult<VecPotential> {
    use mapless::config::{Rollout, RunSpec, TrainConfig};
    match kind {
        RewardKind::Er => Ok(VecPotential::None),
        RewardKind::ErOracle => Ok(VecPotential::State {
            potential: StatePotential::Oracle(GeodesicOracle::new(TrainConfig::default().oracle)),
            episodes: (0..num_envs).map(|_| None).collect(),
        }),
        RewardKind::ErCostToGo => {
            let checkpoint = network.cost_to_go.ok_or_else(|| value_error("reward \"ER+CostToGo\" needs cost_to_go_checkpoint"))?;
            Ok(VecPotential::State {
                potential: StatePotential::CostToGo(CostToGoPotential::load(std::path::Path::new(checkpoint), env).map_err(value_error)?),
                episodes: (0..num_envs).map(|_| None).collect(),
            })
        }
        RewardKind::ErMnr => {
            let checkpoint = network.checkpoint.ok_or_else(|| value_error("reward \"ER+MNR\" needs mn_checkpoint"))?;
            // The trainer's step-based settings: one scorer slot, every episode on a snapshot.
            let mut settings =
                TrainConfig { rollout: Rollout::Steps { num_envs, n_steps: 1 }, checkpoint_every: 0, ..TrainConfig::default() };
            settings.mn.checkpoint = checkpoint.into();
            settings.mn.support_seed = Some(network.support_seed);
            if let Some(n) = network.update_every {
                settings.mn.update_every = n;
            }
            settings.validate().map_err(value_error)?;
            let spec = RunSpec { map: String::new(), method: kind, seed: network.support_seed, dir: std::env::temp_dir() };
            let data = mapless::run::cache::load_mn_data(std::path::Path::new(network.pre_dataset)).map_err(value_error)?;
            let potential = mapless::train::build_potential(&spec, &settings, Some(&data))
                .map_err(value_error)?
                .ok_or_else(|| value_error("ER+MNR built no network"))?;
            Ok(VecPotential::Network(Box::new(NetworkPotential {
                potential: std::sync::Mutex::new(potential),
                episodes: (0..num_envs).map(|_| None).collect(),
                next: (0..num_envs).map(|_| None).collect(),
                update_every: network.fine_tune.then_some(settings.mn.update_every),
                observations: vec![Vec::new(); num_envs],
                finished: 0,
                updates: 0,
            })))
        }
        other => {
            Err(value_error(format!("reward must be \"ER\", \"ER+Oracle\", \"ER+CostToGo\" or \"ER+MNR\" in a vector env, got {other}")))
        }
    }
}

/// ER+MNR's network arguments of a vector env.
pub(crate) struct NetworkArgs<'a> {
    pub(crate) checkpoint: Option<&'a str>,
    /// ER+CostToGo's network.
    pub(crate) cost_to_go: Option<&'a str>,
    pub(crate) pre_dataset: &'a str,
    pub(crate) support_seed: u64,
    pub(crate) fine_tune: bool,
    pub(crate) update_every: Option<usize>,
}
