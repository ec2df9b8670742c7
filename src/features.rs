//! What each learner sees of a navsim observation.
//!
//! The flat navsim observation is `[scan (B beams, m), goal distance (m), goal bearing (rad),
//! previous v (m/s), previous w (rad/s)]` — the paper's s_t plus a_{t−1} (Fig. 7).

use navsim::EnvConfig;

/// Scale used for the goal distance in the policy input (m): the maps are at most ~10 m across.
const DISTANCE_SCALE: f32 = 10.0;

/// The PPO input: the flat observation scaled to roughly [−1, 1] with constants fixed by the
/// robot and laser (scan / range_max, d / 10 m, bearing / π, v / v_max, w / w_max), so no running
/// statistics need saving and every run sees the same input for the same state.
pub fn policy_input(flat: &[f32], env: &EnvConfig, out: &mut [f32]) {
    let b = env.laser.beams;
    debug_assert_eq!(flat.len(), b + 4);
    let inv_range = 1.0 / env.laser.range_max;
    for (o, r) in out[..b].iter_mut().zip(&flat[..b]) {
        *o = r * inv_range;
    }
    out[b] = flat[b] / DISTANCE_SCALE;
    out[b + 1] = flat[b + 1] / std::f32::consts::PI;
    out[b + 2] = flat[b + 2] / env.robot.max_linear;
    out[b + 3] = flat[b + 3] / env.robot.max_angular;
}

/// The matching-network inputs of one observation: the raw scan (m) and the extras
/// `[goal distance (m), goal bearing (rad)]` (the network normalises them itself).
pub fn mn_inputs(flat: &[f32], beams: usize) -> (&[f32], [f32; 2]) {
    (&flat[..beams], [flat[beams], flat[beams + 1]])
}

/// Width of the policy input for `env`.
pub fn policy_input_len(env: &EnvConfig) -> usize {
    env.laser.beams + 4
}
