//! The size limits every configuration is checked against, fresh or read from a checkpoint, before
//! anything is allocated: `hidden: [100000000, 100000000]` is a [`Config`](crate::Error::Config) error
//! naming the field instead of an aborted allocation. Each limit is far beyond any sensible size.

/// The widest layer, observation or action vector (`hidden[i]`, `obs_dim`, `act_dim`).
pub const MAX_WIDTH: usize = 1 << 20;

/// The most scalar parameters of the actor and critic together (a `[64, 64]` pair on a 94-wide
/// observation has about 21 000): 256 MiB as f32, times four with the gradient and Adam's moments.
pub const MAX_PARAMETERS: usize = 1 << 26;

/// The most environment streams a rollout buffer may hold.
pub const MAX_NUM_ENVS: usize = 1 << 16;

/// The most hidden layers (`hidden.len()`).
pub const MAX_LAYERS: usize = 256;
