#![doc = include_str!("../README.md")]
#![warn(missing_docs)]

pub mod caml;
pub mod checkpoint;
pub mod config;
pub mod data;
pub mod encoder;
pub mod episode;
pub mod error;
pub mod kernels;
pub mod limits;
pub mod mn;
pub mod nn;
pub mod scorer;
pub mod state;
pub mod train;

pub use caml::{meta_train, Caml, CamlScorer};
pub use config::{CamlConfig, CamlTrainConfig, ConvLayer, EncoderConfig, HistoryMode, MnConfig, PretrainConfig, ScorerConfig};
pub use data::{synthetic_dataset, Dataset, Sample, Trajectory};
pub use encoder::{Encoder, EncoderWeights, OnlineEncoder};
pub use episode::EpisodePotential;
pub use error::{Error, Result};
pub use mn::MatchingNetwork;
pub use nn::{seeded_var_builder, tune_allocator, VarAdam};
pub use scorer::{MnScorer, OnlinePotential};
pub use train::{episodes_loss, evaluate, pretrain, sample_episode, sample_pooled_episodes, Episode, History, LogEntry, MnTrainer};
