//! # mnreward — matching-network reward (potential) for mapless navigation
//!
//! Implements §4 and §5.1 of *Learning Reward Function with Matching Network for Mapless Navigation*:
//! an encoder (1-D CNN over the laser scan + goal branch → LSTM of 128 units, see [`encoder`]), a matching
//! network giving φ = P(success | history) by cosine attention over a 2-way 20-shot support set ([`mn`]),
//! episodic pre-training ([`pretrain`]), an online batched scorer with cached support embeddings and carried
//! per-env state plus fine-tuning on the growing labelled set ([`MnScorer`]), the CAML baseline
//! ([`caml`]), and safetensors + RON checkpoints.
//!
//! Inputs are plain per-step feature vectors ([`Trajectory`]): laser ranges (m) and `[goal distance (m),
//! goal bearing (rad)]`; the model normalises them itself.
//!
//! φ(s_t) is defined on the history selected by [`HistoryMode`]: by default the last 25 states (left-padded at
//! the episode start by repeating the first state), or, with [`HistoryMode::Episode`], the whole prefix with the
//! LSTM state carried. Either way the online scorer computes exactly that definition incrementally (tested
//! against full recomputation); window mode costs 25 LSTM recurrences per step, episode mode one. See the
//! README for the measured costs.
//!
//! ```
//! use mnreward::*;
//! # fn main() -> Result<()> {
//! let mut cfg = PretrainConfig::default();
//! cfg.model.encoder = EncoderConfig { n_beams: 16, window: 4, lstm_hidden: 8, scan_features: 8,
//!     goal_features: 4, conv: vec![ConvLayer { channels: 2, kernel: 4, stride: 2 }], ..Default::default() };
//! cfg.model.n_shot = 3;
//! (cfg.iterations, cfg.episodes_per_batch, cfg.queries_per_class, cfg.lr) = (2, 2, 1, 1e-3);
//! let data = synthetic_dataset(2, 6, (5, 10), 16, 7);
//! let (model, history) = pretrain(&data, &cfg, |_| {})?;
//! assert_eq!(history.entries.len(), 1);
//!
//! let mut scorer = MnScorer::new(model, data.clone(), 2, ScorerConfig::default())?;
//! let t = &data.trajectories[0];
//! let scans = [&t.scans[..16], &t.scans[..16]].concat();
//! let extras = [&t.extras[..2], &t.extras[..2]].concat();
//! let phi = scorer.step(&scans, &extras)?; // one φ per env
//! assert!(phi.iter().all(|p| *p > 0.0 && *p < 1.0));
//! # Ok(()) }
//! ```
#![warn(missing_docs)]

pub mod caml;
pub mod checkpoint;
pub mod config;
pub mod data;
pub mod encoder;
pub mod error;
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
pub use error::{Error, Result};
pub use mn::MatchingNetwork;
pub use nn::{seeded_var_builder, tune_allocator, VarAdam};
pub use scorer::{MnScorer, OnlinePotential};
pub use train::{episodes_loss, evaluate, pretrain, sample_episode, sample_pooled_episodes, Episode, History, LogEntry, MnTrainer};
