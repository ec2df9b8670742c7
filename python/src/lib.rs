//! `mapless._native`: the Rust side of the Python package. navsim's env and a vector env that
//! steps in Rust (rayon) into numpy buffers it owns, the matching network as a potential, and the
//! shaping term. The Gymnasium classes are in `mapless/__init__.py`; every error here is a Python
//! `ValueError` carrying the Rust message.

mod common;
mod env;
mod hooks;
mod mn_potential;
mod potential;
mod vec_env;

use pyo3::prelude::*;

use crate::env::NativeEnv;
use crate::hooks::{builtin_maps, map_geometry, pool_index, rust_rollout, shaping_term, trainer_rewards};
use crate::mn_potential::NativeMnPotential;
use crate::vec_env::NativeVecEnv;

#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<NativeEnv>()?;
    m.add_class::<NativeVecEnv>()?;
    m.add_class::<NativeMnPotential>()?;
    m.add_function(wrap_pyfunction!(shaping_term, m)?)?;
    m.add_function(wrap_pyfunction!(rust_rollout, m)?)?;
    m.add_function(wrap_pyfunction!(trainer_rewards, m)?)?;
    m.add_function(wrap_pyfunction!(builtin_maps, m)?)?;
    m.add_function(wrap_pyfunction!(pool_index, m)?)?;
    m.add_function(wrap_pyfunction!(map_geometry, m)?)?;
    Ok(())
}
