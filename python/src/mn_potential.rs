//! `NativeMnPotential`: the pre-trained matching network as a frozen online potential.

use mnreward::{MatchingNetwork, MnScorer, OnlinePotential, ScorerConfig};
use numpy::{PyArray1, PyReadonlyArray2, PyUntypedArrayMethods};
use pyo3::prelude::*;

use crate::common::value_error;

/// The pre-trained matching network as an online potential φ over `num_envs` envs (frozen: no
/// fine-tuning from Python).
#[pyclass(module = "mapless._native", unsendable)]
pub(crate) struct NativeMnPotential {
    pub(crate) scorer: MnScorer,
    pub(crate) num_envs: usize,
}

#[pymethods]
impl NativeMnPotential {
    #[new]
    #[pyo3(signature = (checkpoint, pre_dataset, num_envs=1, seed=0))]
    fn new(checkpoint: &str, pre_dataset: &str, num_envs: usize, seed: u64) -> PyResult<Self> {
        let model = MatchingNetwork::load(checkpoint).map_err(value_error)?;
        let data = mapless::run::cache::load_mn_data(std::path::Path::new(pre_dataset)).map_err(value_error)?;
        let scorer = MnScorer::new(model, data, num_envs, ScorerConfig { seed, ..ScorerConfig::default() }).map_err(value_error)?;
        Ok(NativeMnPotential { scorer, num_envs })
    }

    /// Starts a new episode in env `env`.
    fn reset_env(&mut self, env: usize) -> PyResult<()> {
        if env >= self.num_envs {
            return Err(value_error(format!("env {env} is out of range for {} envs", self.num_envs)));
        }
        self.scorer.reset_env(env).map_err(value_error)
    }

    /// φ of every env after feeding its current state: `scans` `(num_envs, beams)` in metres,
    /// `extras` `(num_envs, 2)` = goal distance (m) and bearing (rad).
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        scans: PyReadonlyArray2<'py, f32>,
        extras: PyReadonlyArray2<'py, f32>,
    ) -> PyResult<Bound<'py, PyArray1<f32>>> {
        let (s, e) = (scans.as_slice().map_err(value_error)?, extras.as_slice().map_err(value_error)?);
        if scans.shape()[0] != self.num_envs || extras.shape() != [self.num_envs, 2] {
            return Err(value_error(format!(
                "scans must be ({}, beams) and extras ({}, 2), got {:?} and {:?}",
                self.num_envs,
                self.num_envs,
                scans.shape(),
                extras.shape()
            )));
        }
        if let Some(bad) = s.iter().chain(e).find(|x| !x.is_finite()) {
            return Err(value_error(format!("the potential's input holds {bad}, not a finite number")));
        }
        let phi = self.scorer.step(s, e).map_err(value_error)?;
        Ok(PyArray1::from_vec(py, phi))
    }

    /// Envs scored.
    #[getter]
    fn num_envs(&self) -> usize {
        self.num_envs
    }
}
