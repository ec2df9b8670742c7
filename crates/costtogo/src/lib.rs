#![doc = include_str!("../README.md")]
#![warn(missing_docs)]

mod config;
mod data;
mod error;
mod fit;
mod net;

pub use config::{CostToGoConfig, FitConfig, MAX_LAYERS, MAX_WIDTH};
pub use data::{write_features, Sample, MIN_DISTANCE};
pub use error::{Error, Result};
pub use fit::{fit, fit_split, EpochLog};
pub use net::{config_path, CostToGo, CostToGoNet};
