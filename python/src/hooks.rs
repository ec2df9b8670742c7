//! Functions the tests and benchmarks call to compare Python with Rust: the shaping term, the
//! trainer's own rewards along fixed actions, a Rust-only rollout, a map's geometry.

use navsim::rollout::{drive_agent, Agent};
use navsim::{Action, Env};
use numpy::{PyArray2, PyReadonlyArray2, PyUntypedArrayMethods};
use pyo3::prelude::*;
use shaping::{RewardKind, Shaper};

use crate::common::{check_action, env_config, load_map, value_error, world_preset};

/// γ·φ(s′) − φ(s), with φ(s′) = 0 when the transition terminated (shaping::Shaper).
pub(crate) fn shaping_term_impl(phi_prev: f32, phi_next: f32, terminated: bool, gamma: f32) -> PyResult<f32> {
    Shaper::from_learner_discount(gamma).and_then(|s| s.term(phi_prev, phi_next, terminated)).map_err(value_error)
}

/// The shaping term of one transition, as the Rust trainer computes it.
#[pyfunction]
#[pyo3(signature = (phi_prev, phi_next, terminated, gamma=0.96))]
pub(crate) fn shaping_term(phi_prev: f32, phi_next: f32, terminated: bool, gamma: f32) -> PyResult<f32> {
    shaping_term_impl(phi_prev, phi_next, terminated, gamma)
}

/// The Rust trainer's rewards of `method` (ER+MNR by default; ER+Oracle and ER ignore the
/// checkpoint) along a fixed action sequence: a `mapless::train::Trainer` on `map` (in `world`),
/// the MN of `checkpoint` with its support set drawn with `seed`, `num_envs` envs at once
/// (`episodes_per_update`), each episode driven by `actions` (`(n, 2)`; `(0, 0)` once they run
/// out) through `Trainer::score_actions`, `batches` times over. The MN is frozen, unless
/// `update_every` is given: then each batch's episodes join L′ and the MN is fine-tuned as
/// Algorithm 2 does (`Trainer::score_actions_and_learn`). Returns `(reward_scale, [(episode seed,
/// learner rewards, φ(s_0..s_T))] per episode)`: each learner reward is the paper-unit reward
/// times `reward_scale`, and divided by it is what `MnShaping` over a `NavEnv` reset with that
/// episode seed must give (`tests/test_reward_paths.py`).
#[pyfunction]
#[pyo3(signature = (map, checkpoint, pre_dataset, actions, seed=0, world=None, num_envs=1, method="ER+MNR", batches=1, update_every=None,
                    cost_to_go_checkpoint=None))]
// Python keyword arguments, each with a default: a struct would only move them.
#[allow(clippy::type_complexity, clippy::too_many_arguments)]
pub(crate) fn trainer_rewards(
    map: &str,
    checkpoint: &str,
    pre_dataset: &str,
    actions: PyReadonlyArray2<'_, f32>,
    seed: u64,
    world: Option<&str>,
    num_envs: usize,
    method: &str,
    batches: usize,
    update_every: Option<usize>,
    cost_to_go_checkpoint: Option<&str>,
) -> PyResult<(f32, Vec<(u64, Vec<f32>, Vec<f32>)>)> {
    use mapless::config::{RunSpec, TrainConfig};
    use navsim::world::WorldSection;
    if actions.shape()[1] != 2 {
        return Err(value_error(format!("actions must have shape (n, 2), got {:?}", actions.shape())));
    }
    let a = actions.as_slice().map_err(value_error)?;
    let script = a.chunks_exact(2).map(|p| check_action(p[0], p[1])).collect::<PyResult<Vec<Action>>>()?;
    let preset = world_preset(world)?;
    let mut settings = TrainConfig {
        episodes_per_update: num_envs,
        world: preset.map(|preset| WorldSection { preset, ..WorldSection::default() }),
        ..TrainConfig::default()
    };
    settings.mn.checkpoint = checkpoint.into();
    if let Some(path) = cost_to_go_checkpoint {
        settings.cost_to_go.checkpoint = path.into();
    }
    // Frozen unless `update_every` is given: then the batches learn, as Algorithm 2 does.
    settings.mn.update_every = update_every.unwrap_or(usize::MAX);
    let method: RewardKind = method.parse().map_err(value_error)?;
    let spec = RunSpec { map: map.to_string(), method, seed, dir: std::env::temp_dir() };
    let data = mapless::run::cache::load_mn_data(std::path::Path::new(pre_dataset)).map_err(value_error)?;
    let potential = mapless::train::build_potential(&spec, &settings, Some(&data)).map_err(value_error)?;
    let mut trainer = mapless::train::Trainer::new(&spec, &settings, potential).map_err(value_error)?;
    let mut episodes = Vec::new();
    for _ in 0..batches {
        episodes.extend(
            match update_every {
                Some(_) => trainer.score_actions_and_learn(&script),
                None => trainer.score_actions(&script),
            }
            .map_err(value_error)?,
        );
    }
    let per_env = episodes
        .into_iter()
        .map(|(episode_seed, records)| {
            let rewards = records.iter().map(|r| r.learner_reward).collect();
            let phis = records.first().map(|r| r.phi_prev).into_iter().chain(records.iter().map(|r| r.phi_next)).collect();
            (episode_seed, rewards, phis)
        })
        .collect();
    Ok((settings.reward_scale, per_env))
}

/// Replays actions in a plain Rust env through navsim's episode driver.
pub(crate) struct Replay {
    pub(crate) actions: Vec<Action>,
    pub(crate) next: usize,
}

impl Agent for Replay {
    type Error = navsim::Error;
    fn act(&mut self, _env: &Env) -> navsim::Result<Action> {
        let a = self.actions.get(self.next).copied().unwrap_or_default();
        self.next += 1;
        Ok(a)
    }
}

/// The observations `(T + 1, obs_len)` of an episode of `actions` `(T, 2)` from reset `seed`, run
/// by navsim's Rust driver alone: what the Python env must reproduce. The episode stops early if
/// it ends.
#[pyfunction]
#[pyo3(signature = (map, seed, actions, world=None, beams=None))]
pub(crate) fn rust_rollout<'py>(
    py: Python<'py>,
    map: &str,
    seed: u64,
    actions: PyReadonlyArray2<'py, f32>,
    world: Option<&str>,
    beams: Option<usize>,
) -> PyResult<Bound<'py, PyArray2<f32>>> {
    let map = load_map(map)?;
    let config = env_config(&map, world, beams, Some(actions.shape()[0].max(1) as u32), None)?;
    let mut env = Env::new(map, config).map_err(value_error)?;
    env.reset(Some(seed)).map_err(value_error)?;
    let a = actions.as_slice().map_err(value_error)?;
    let mut replay = Replay { actions: a.chunks_exact(2).map(|p| Action::new(p[0], p[1])).collect(), next: 0 };
    let episode = drive_agent(&mut env, &mut replay).map_err(value_error)?;
    PyArray2::from_vec2(py, &episode.observations).map_err(value_error)
}

/// A map's static geometry as navsim's laser sees it: segments `(N, 4)` = `ax, ay, bx, by` and
/// discs `(M, 3)` = `cx, cy, r` (for the pure-numpy reference env of the benchmark).
#[pyfunction]
#[allow(clippy::type_complexity)]
pub(crate) fn map_geometry<'py>(py: Python<'py>, map: &str) -> PyResult<(Bound<'py, PyArray2<f32>>, Bound<'py, PyArray2<f32>>)> {
    let map = load_map(map)?;
    let g = map.static_geometry();
    let s = &g.primitives.segments;
    let segments: Vec<Vec<f32>> = (0..s.ax.len()).map(|i| vec![s.ax[i], s.ay[i], s.bx[i], s.by[i]]).collect();
    let c = &g.primitives.circles;
    let circles: Vec<Vec<f32>> = (0..c.r.len()).map(|i| vec![c.cx[i], c.cy[i], c.r[i]]).collect();
    let to_array = |rows: Vec<Vec<f32>>, width: usize| -> PyResult<Bound<'py, PyArray2<f32>>> {
        if rows.is_empty() {
            Ok(PyArray2::zeros(py, [0, width], false))
        } else {
            PyArray2::from_vec2(py, &rows).map_err(value_error)
        }
    };
    Ok((to_array(segments, 4)?, to_array(circles, 3)?))
}

/// The pool map (an index into a pool of `pool` maps) of the episode reset with `seed`, as the Rust
/// trainer's map pools and `NavVectorEnv`'s choose it.
#[pyfunction]
pub(crate) fn pool_index(seed: u64, pool: usize) -> usize {
    mapless::train::pool_index(seed, pool)
}

/// The names of the built-in maps.
#[pyfunction]
pub(crate) fn builtin_maps() -> Vec<&'static str> {
    navsim::builtin::NAMES.to_vec()
}
