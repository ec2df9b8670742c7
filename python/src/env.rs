//! `NativeEnv`: one navsim env, stepped from Python (the Gymnasium `NavEnv` wraps it).

use navsim::Env;
use numpy::{PyArray1, PyArray3, PyArrayMethods, PyReadonlyArray1, PyUntypedArrayMethods};
use pyo3::prelude::*;
use shaping::RewardFunction;

use crate::common::{
    check_action, env_config, er_reward, load_map, observation_bounds, outcome_code, step_reward, value_error, ObservationArg,
};

/// One navsim env.
#[pyclass(module = "mapless._native")]
pub(crate) struct NativeEnv {
    pub(crate) env: Env,
    pub(crate) reward: RewardFunction,
    pub(crate) flat: Vec<f32>,
    pub(crate) poses: Vec<navsim::Pose>,
}

#[pymethods]
impl NativeEnv {
    #[new]
    #[pyo3(signature = (map, world=None, beams=None, max_steps=None, observation=None))]
    fn new(map: &str, world: Option<&str>, beams: Option<usize>, max_steps: Option<u32>, observation: ObservationArg) -> PyResult<Self> {
        let map = load_map(map)?;
        let config = env_config(&map, world, beams, max_steps, observation)?;
        let env = Env::new(map, config).map_err(value_error)?;
        let flat = vec![0.0; env.observation_len()];
        Ok(NativeEnv { env, reward: er_reward()?, flat, poses: Vec::new() })
    }

    /// Resets (with `seed`, or continuing the env's own random stream) and returns the observation.
    #[pyo3(signature = (seed=None))]
    fn reset<'py>(&mut self, py: Python<'py>, seed: Option<u64>) -> PyResult<Bound<'py, PyArray1<f32>>> {
        self.env.reset(seed).map_err(value_error)?;
        self.poses.clear();
        self.poses.push(self.env.pose());
        self.env.write_flat_observation(&mut self.flat);
        Ok(PyArray1::from_slice(py, &self.flat))
    }

    /// Steps with `(v, w)`: `(obs, reward, terminated, truncated, outcome code, d_t, d_{t−1})`.
    #[allow(clippy::type_complexity)]
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        action: PyReadonlyArray1<'py, f32>,
    ) -> PyResult<(Bound<'py, PyArray1<f32>>, f64, bool, bool, u8, f32, f32)> {
        let a = action.as_slice().map_err(value_error)?;
        if a.len() != 2 {
            return Err(value_error(format!("action must have shape (2,) = (v, w), got {:?}", action.shape())));
        }
        let step = self.env.step(check_action(a[0], a[1])?).map_err(value_error)?;
        self.poses.push(step.info.pose);
        let reward = step_reward(&self.reward, &step).map_err(value_error)?;
        step.observation.write_flat(&mut self.flat);
        let obs = PyArray1::from_slice(py, &self.flat);
        Ok((
            obs,
            f64::from(reward),
            step.terminated,
            step.truncated,
            outcome_code(step.outcome),
            step.info.goal_distance,
            step.info.prev_goal_distance,
        ))
    }

    /// The map, the episode's path, the robot and its scan as an `(H, W, 3)` uint8 array.
    #[pyo3(signature = (width=480))]
    fn render<'py>(&self, py: Python<'py>, width: u32) -> PyResult<Bound<'py, PyArray3<u8>>> {
        if !(160..=4096).contains(&width) {
            return Err(value_error(format!("render width must be in 160..=4096, got {width}")));
        }
        let map = self.env.map();
        let figure = navsim::render::MapFigure::new(map)
            .goal(self.env.goal())
            .trajectory(&self.poses, "path")
            .robot(self.env.pose())
            .scan(self.env.pose(), self.env.scan(), &self.env.config().laser)
            .movers_at(Some(self.env.obstacle_clock()))
            .width(width);
        let (w, h, pixels) = figure.to_rgb().map_err(value_error)?;
        let flat = PyArray1::from_vec(py, pixels);
        flat.reshape([h as usize, w as usize, 3]).map_err(value_error)
    }

    /// Lower observation bounds.
    fn observation_low<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f32>> {
        PyArray1::from_vec(py, observation_bounds(self.env.map(), self.env.config()).0)
    }

    /// Upper observation bounds.
    fn observation_high<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f32>> {
        PyArray1::from_vec(py, observation_bounds(self.env.map(), self.env.config()).1)
    }

    /// `[0, −max_angular]` and `[max_linear, max_angular]`.
    fn action_bounds(&self) -> ((f32, f32), (f32, f32)) {
        let r = &self.env.config().robot;
        ((0.0, -r.max_angular), (r.max_linear, r.max_angular))
    }

    /// Laser beams (the first `beams` observation entries).
    #[getter]
    fn beams(&self) -> usize {
        self.env.config().laser.beams
    }

    /// The map's name.
    #[getter]
    fn map_name(&self) -> String {
        self.env.map().name().to_string()
    }

    /// The robot's pose `(x, y, θ)`.
    #[getter]
    fn pose(&self) -> (f32, f32, f32) {
        let p = self.env.pose();
        (p.x, p.y, p.theta)
    }

    /// The goal `(x, y)`.
    #[getter]
    fn goal(&self) -> (f32, f32) {
        let g = self.env.goal();
        (g.x, g.y)
    }

    /// Steps so far in the episode.
    #[getter]
    fn steps(&self) -> u32 {
        self.env.steps()
    }
}
