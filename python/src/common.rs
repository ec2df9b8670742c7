//! What the classes share: the env config of a map, errors as Python `ValueError`s, the ER
//! reward, outcome codes and observation bounds.

use std::sync::Arc;

use navsim::{Action, EnvConfig, Map, ObservationConfig, Outcome, Step, WorldConfig, WorldPreset};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use shaping::{RewardConfig, RewardFunction, RewardKind, Transition};

/// Largest vector env.
pub(crate) const MAX_ENVS: usize = 65_536;

pub(crate) fn value_error(e: impl std::fmt::Display) -> PyErr {
    PyValueError::new_err(e.to_string())
}

/// The world preset a Python `world` argument names (`None`: the map's own).
pub(crate) fn world_preset(world: Option<&str>) -> PyResult<Option<WorldPreset>> {
    match world {
        None => Ok(None),
        Some("ideal") => Ok(Some(WorldPreset::Ideal)),
        Some("gazebo") => Ok(Some(WorldPreset::Gazebo)),
        Some(other) => Err(value_error(format!("world must be \"ideal\" or \"gazebo\", got {other:?}"))),
    }
}

/// The observation options a Python `observation` argument gives: `(past_scans, scan_difference,
/// movers)` (`mapless.NavEnv` turns its dict into this), `None` for the paper's observation.
pub(crate) type ObservationArg = Option<(usize, bool, usize)>;

/// The env config of `map` in `world` (`None`: the map's own), with optional beams, step limit and
/// observation options.
pub(crate) fn env_config(
    map: &Map,
    world: Option<&str>,
    beams: Option<usize>,
    max_steps: Option<u32>,
    observation: ObservationArg,
) -> PyResult<EnvConfig> {
    let mut config = EnvConfig::for_map(map);
    if let Some((past_scans, scan_difference, movers)) = observation {
        config = config.with_observation(ObservationConfig { past_scans, scan_difference, movers });
    }
    if let Some(preset) = world_preset(world)? {
        config = config.with_world(WorldConfig::preset(preset));
    }
    if let Some(b) = beams {
        config = config.with_beams(b);
    }
    if let Some(s) = max_steps {
        config = config.with_max_steps(s);
    }
    config.validate().map_err(value_error)?;
    Ok(config)
}

pub(crate) fn load_map(map: &str) -> PyResult<Arc<Map>> {
    Ok(Arc::new(navsim::load_map(map).map_err(value_error)?))
}

/// The ER reward of the paper (arrival, collision and Euclidean progress terms).
pub(crate) fn er_reward() -> PyResult<RewardFunction> {
    RewardFunction::new(RewardConfig { kind: RewardKind::Er, ..RewardConfig::default() }, 0.96).map_err(value_error)
}

pub(crate) fn outcome_code(o: Outcome) -> u8 {
    match o {
        Outcome::Running => 0,
        Outcome::Arrived => 1,
        Outcome::Collided => 2,
        Outcome::TimedOut => 3,
    }
}

pub(crate) fn step_reward(reward: &RewardFunction, step: &Step) -> Result<f32, shaping::Error> {
    let outcome = mapless::rollout::step_outcome(step.outcome);
    Ok(reward.reward(&Transition::new(outcome, step.info.prev_goal_distance, step.info.goal_distance))?.total)
}

/// Observation bounds: scan in [0, range_max], goal distance in [0, the map's diagonal + 1 m],
/// bearing in [−π, π], the previous action in the robot's box; then the observation options'
/// (`navsim::observation`): earlier scans as the scan, the scan difference in ±range_max, and per
/// mover slot presence in [0, 1], the position within ± the diagonal and the relative velocity
/// within ± (the fastest mover's speed + twice the robot's top speed, a margin for actuation noise).
pub(crate) fn observation_bounds(map: &Map, config: &EnvConfig) -> (Vec<f32>, Vec<f32>) {
    let beams = config.laser.beams;
    let (lo, hi) = map.bounds();
    let diagonal = lo.distance(hi) + 1.0;
    let pi = std::f32::consts::PI;
    let r = &config.robot;
    let mut low = vec![0.0; beams];
    let mut high = vec![config.laser.range_max; beams];
    low.extend([0.0, -pi, 0.0, -r.max_angular]);
    high.extend([diagonal, pi, r.max_linear, r.max_angular]);
    let o = &config.observation;
    let range = config.laser.range_max;
    for _ in 0..o.past_scans {
        low.extend(std::iter::repeat_n(0.0, beams));
        high.extend(std::iter::repeat_n(range, beams));
    }
    if o.scan_difference {
        low.extend(std::iter::repeat_n(-range, beams));
        high.extend(std::iter::repeat_n(range, beams));
    }
    let fastest = map.spec().moving_obstacles.iter().map(|m| m.mover().speed()).fold(0.0f32, f32::max);
    let speed = fastest + 2.0 * r.max_linear;
    for _ in 0..o.movers {
        low.extend([0.0, -diagonal, -diagonal, -speed, -speed]);
        high.extend([1.0, diagonal, diagonal, speed, speed]);
    }
    (low, high)
}

pub(crate) fn check_action(v: f32, w: f32) -> PyResult<Action> {
    if !(v.is_finite() && w.is_finite()) {
        return Err(value_error(format!("action ({v}, {w}) is not finite")));
    }
    Ok(Action::new(v, w))
}
