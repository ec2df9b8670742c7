//! Potential-based reward shaping for the mapless-navigation experiments.
//!
//! The paper shapes PPO's reward with a potential φ — the success probability of a matching network (MN) or of a
//! CAML classifier — as r_MN = γ·φ(s_t) − φ(s_{t−1}), and combines it with a Euclidean progress reward and
//! terminal rewards (eq. 7) in four configurations: ER, MNR, ER+CAML and ER+MNR (§5.2). This crate computes
//! those rewards from plain numbers, without any network or simulator:
//!
//! * [`Shaper`] computes F = γ·φ(s′) − φ(s), with γ taken from the learner ([`Shaper::from_learner_discount`]),
//!   φ = 0 at terminal states and the real φ(s_T) on truncation. [`Potential`] is the generic interface to φ.
//! * [`StoredPotential`] / [`Transition`] keep the φ values computed when a step was collected, so fine-tuning
//!   the potential network later never rewrites the shaping of old transitions.
//! * [`RewardConfig`] (serde, paper defaults) and [`RewardFunction`] produce a decomposed [`RewardTerms`].
//!
//! How eq. 7 is read on arrival and collision steps (terminal reward replaces the Euclidean term, the shaping
//! term −φ(s_{T−1}) is still paid) is explained in the [`reward`] module.
//!
//! ```
//! use shaping::{RewardConfig, RewardFunction, RewardKind, StepOutcome, Transition};
//!
//! let ppo_gamma = 0.96; // one configured discount feeds PPO and the shaping
//! let rewards = RewardFunction::new(RewardConfig::default(), ppo_gamma)?; // ER+MNR, paper values
//! assert_eq!(rewards.config().kind.potential_source(), Some(shaping::PotentialSource::MatchingNetwork));
//!
//! // A running step: 10 cm closer to the target, MN output rose from 0.5 to 0.6.
//! let step = Transition::new(StepOutcome::Running, 3.0, 2.9).with_potential(0.5, 0.6);
//! let terms = rewards.reward(&step)?;
//! assert!((terms.euclidean - 10.0).abs() < 1e-3);
//! assert!((terms.potential - 100.0 * (0.96 * 0.6 - 0.5)).abs() < 1e-3);
//! assert_eq!(terms.total, terms.arrival + terms.collision + terms.euclidean + terms.potential);
//!
//! // The arrival step: +100 replaces the Euclidean term; shaping into the terminal state is −100·φ(s_{T−1}).
//! let last = Transition::new(StepOutcome::Arrived, 0.6, 0.4).with_potential(0.7, 0.9);
//! let terms = rewards.reward(&last)?;
//! assert_eq!((terms.arrival, terms.euclidean), (100.0, 0.0));
//! assert!((terms.potential + 70.0).abs() < 1e-3);
//! # Ok::<(), shaping::Error>(())
//! ```

#![warn(missing_docs)]

mod error;
mod outcome;
mod potential;
pub mod reward;

pub use error::{Error, Result};
pub use outcome::StepOutcome;
pub use potential::{Potential, Shaper, StoredPotential};
pub use reward::{PotentialSource, RewardConfig, RewardFunction, RewardKind, RewardTerms, Transition};
