//! The size limits every configuration is checked against, fresh or read from a checkpoint, before
//! anything is allocated: a typo such as `lstm_hidden: 1000000000` is a [`Config`](crate::Error::Config)
//! error naming the field instead of an aborted allocation. Each limit is far beyond the paper's sizes.

/// The longest [`HistoryMode::Window`](crate::HistoryMode::Window) window (the paper's is 25 states); the
/// online scorer keeps `window` projected states per env.
pub const MAX_WINDOW: usize = 10_000;

/// The most gather-table entries (output width × kernel, summed over the convolutions) an encoder may
/// need: far beyond any laser, and small enough to allocate.
pub const MAX_CONV_GATHER: usize = 1 << 24;

/// The most scalar parameters a model may have (the default matching network has 128 320): 256 MiB as
/// f32, before gradients and optimiser moments.
pub const MAX_PARAMETERS: usize = 1 << 26;

/// The most windows per class an episode, pool or task may ask for (`n_shot`, `queries_per_class`,
/// `pool_per_class`, `k_shot`, `support_negatives`; the paper's support is 20 per class).
pub const MAX_SAMPLES_PER_CLASS: usize = 100_000;

/// The most episodes or tasks one step or one validation set may hold (`episodes_per_batch`,
/// `val_episodes`, `meta_batch`, `val_tasks`).
pub const MAX_EPISODES: usize = 100_000;

/// The most environments an online scorer may serve (each keeps its own history).
pub const MAX_NUM_ENVS: usize = 1 << 16;
