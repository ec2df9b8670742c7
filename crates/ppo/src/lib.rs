//! # ppo — CleanRL-grade PPO for continuous actions, in candle
//!
//! The policy learner of the paper (§5.1, Fig. 7, Algorithm 2): separate actor and critic ReLU MLPs
//! with orthogonal init, a state-independent log σ, Gaussian actions clipped on the environment side
//! and mapped affinely to any box (e.g. the robot's v ∈ [0, 0.8], ω ∈ [−0.5, 0.5]), GAE(λ) that
//! bootstraps truncated but not terminated episodes, and the clipped-surrogate update with
//! per-minibatch advantage normalisation, optional value clipping, entropy bonus, global grad-norm
//! clipping and Adam (ε = 1e-5). It knows no simulator: callers either drive rollouts themselves
//! ([`PpoAgent::act`] → [`RolloutBuffer::push_batch`] / [`RolloutBuffer::push`] → [`PpoAgent::update`]),
//! or implement the small [`BatchEnv`] trait and call [`train`]. [`pendulum`] holds Gymnasium's
//! Pendulum-v1, the validation task.
//!
//! ```
//! use ppo::{ActionSpace, PpoAgent, PpoConfig, RolloutBuffer, BufferStep};
//! use rand::SeedableRng;
//!
//! let space = ActionSpace::diff_drive(); // v ∈ [0, 0.8], ω ∈ [−0.5, 0.5]
//! let cfg = PpoConfig::default().hidden(vec![8]).epochs(1).seed(7);
//! let mut agent = PpoAgent::new(3, space, cfg)?;
//! let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
//! let mut buf = RolloutBuffer::new(1, 3, 2)?;
//! for t in 0..5 {
//!     let obs = [0.1 * t as f32, 0.0, 1.0];
//!     let out = agent.act(&obs, &mut rng)?;
//!     assert!((0.0..=0.8).contains(&out.actions[0]));
//!     buf.push(0, BufferStep {
//!         obs: &obs, raw_action: &out.raw_actions, log_prob: out.log_probs[0], value: out.values[0],
//!         reward: 1.0, terminated: t == 4, truncated: false, final_value: None,
//!     })?;
//! }
//! let stats = agent.update(&buf)?; // one whole episode, as the paper does
//! assert!(stats.value_loss.is_finite());
//! # Ok::<(), ppo::Error>(())
//! ```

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

pub use agent::{ActOutput, PpoAgent, UpdateStats};
pub use buffer::{Batch, BufferStep, RolloutBuffer};
pub use config::{LrSchedule, PpoConfig};
pub use env::{train, BatchEnv, BatchStep, TrainConfig, TrainProgress, TrainSummary, WithPrevAction};
pub use error::{Error, Result};
pub use model::{ActorCritic, ModelDims};
pub use space::ActionSpace;
