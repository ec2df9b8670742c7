//! The potentials computed afresh from each state, with nothing to fine-tune: the privileged
//! geodesic oracle (ER+Oracle) and the learned cost-to-go (ER+CostToGo). Both paths of the
//! trainer (per-episode and step-based) and the Python vector env score them through this one
//! type, so they cannot disagree.

use navsim::Env;
use shaping::{PotentialSource, RewardKind};

use super::cost_to_go::{CostToGoEpisode, CostToGoPotential};
use super::oracle::{GeodesicOracle, OracleEpisode};
use crate::config::TrainConfig;
use crate::error::Result;

/// A state potential of a run.
#[derive(Debug)]
pub enum StatePotential {
    /// ER+Oracle's geodesic progress (privileged).
    Oracle(GeodesicOracle),
    /// ER+CostToGo's learned progress.
    CostToGo(CostToGoPotential),
}

impl StatePotential {
    /// The state potential `method` uses (None for ER and the network rewards), with `env`'s laser.
    pub fn for_method(method: RewardKind, settings: &TrainConfig, env: &navsim::EnvConfig) -> Result<Option<StatePotential>> {
        Ok(match method.potential_source() {
            Some(PotentialSource::Oracle) => Some(StatePotential::Oracle(GeodesicOracle::new(settings.oracle))),
            Some(PotentialSource::CostToGo) => {
                Some(StatePotential::CostToGo(CostToGoPotential::load(&settings.cost_to_go.checkpoint, env)?))
            }
            _ => None,
        })
    }

    /// The potential of the episode `env` has just been reset to (φ(s₀) = 0).
    pub fn begin(&mut self, env: &Env) -> Result<StateEpisode> {
        Ok(match self {
            StatePotential::Oracle(o) => StateEpisode::Oracle(o.begin(env)?),
            StatePotential::CostToGo(c) => StateEpisode::CostToGo(c.begin(env)?),
        })
    }
}

/// One episode's state potential.
#[derive(Debug, Clone)]
pub enum StateEpisode {
    /// The oracle's field and d_geo(s₀).
    Oracle(OracleEpisode),
    /// The network and d̂(s₀).
    CostToGo(CostToGoEpisode),
}

impl StateEpisode {
    /// φ of `env`'s current state.
    pub fn phi(&self, env: &Env) -> Result<f32> {
        match self {
            StateEpisode::Oracle(o) => o.phi(env.pose().position()),
            StateEpisode::CostToGo(c) => c.phi(env),
        }
    }

    /// φ of a state given by the robot's `position` (the oracle reads it) and its flat navsim
    /// observation (the cost-to-go reads it), for callers whose env has already moved on (an
    /// autoreset vector env).
    pub fn phi_at(&self, position: navsim::Vec2, flat: &[f32]) -> Result<f32> {
        match self {
            StateEpisode::Oracle(o) => o.phi(position),
            StateEpisode::CostToGo(c) => c.phi_from_flat(flat),
        }
    }
}
