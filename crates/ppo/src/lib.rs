#![doc = include_str!("../README.md")]
#![warn(missing_docs)]

pub mod agent;
pub mod buffer;
pub mod checkpoint;
pub mod config;
pub mod env;
pub mod error;
pub mod fast;
mod grad;
pub mod limits;
pub mod model;
pub mod normalize;
pub mod optim;
pub mod pendulum;
pub mod space;
/// tanh bit for bit glibc's `tanhf`, in lanes: the hidden layers' activation.
pub use exact_tanh as tanh;

pub use agent::{ActOutput, PpoAgent, UpdateStats};
pub use buffer::{Batch, BufferStep, RolloutBuffer};
pub use config::{KlStop, LogStdInit, LrSchedule, PpoConfig};
pub use env::{train, BatchEnv, BatchStep, TrainConfig, TrainProgress, TrainSummary, WithPrevAction};
pub use error::{Error, Result};
pub use grad::matmul;
pub use model::{Activation, ActorCritic, ModelDims};
pub use space::{ActionSpace, ActionUnits};
