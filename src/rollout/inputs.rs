//! What each learner sees of a navsim observation: the PPO input, and the matching network's
//! per-step inputs and labelled trajectories (the one place an observation becomes MN input).
//!
//! The flat navsim observation is `[scan (B beams, m), goal distance (m), goal bearing (rad),
//! previous v (m/s), previous w (rad/s)]` — the paper's s_t plus a_{t−1} (Fig. 7) — then what
//! the env's observation options append ([`navsim::observation`]): the policy sees all of it, the
//! matching network, CAML and the cost-to-go only the first scan and the goal, as they were
//! trained.

use mnreward::{Dataset, Trajectory};
use navsim::{Env, EnvConfig};

/// Scale used for the goal distance in the policy input (m): the maps are at most ~10 m across.
const DISTANCE_SCALE: f32 = 10.0;
/// Scale of a mover's relative velocity (m/s): the dynamic map's 1.3 m/s box against the robot's 0.8.
const RELATIVE_SPEED_SCALE: f32 = 2.0;

/// The divisors that scale what the observation options append (see [`policy_input`]).
fn motion_gains(env: &EnvConfig) -> Vec<f32> {
    let (b, o) = (env.laser.beams, &env.observation);
    let mut gain = vec![env.laser.range_max; o.past_scans * b];
    if o.scan_difference {
        gain.extend(std::iter::repeat_n(env.laser.range_max, b));
    }
    for _ in 0..o.movers {
        gain.extend([1.0, DISTANCE_SCALE, DISTANCE_SCALE, RELATIVE_SPEED_SCALE, RELATIVE_SPEED_SCALE]);
    }
    gain
}

/// The PPO input: the flat observation scaled to roughly [−1, 1] with constants fixed by the
/// robot and laser (scan / range_max, d / 10 m, bearing / π, v / v_max, w / w_max), so no running
/// statistics need saving and every run sees the same input for the same state. What the
/// observation options append is scaled alike: scans by range_max, mover positions by 10 m,
/// relative velocities by 2 m/s.
pub fn policy_input(flat: &[f32], env: &EnvConfig, out: &mut [f32]) {
    let b = env.laser.beams;
    debug_assert_eq!(flat.len(), env.observation_len());
    let inv_range = 1.0 / env.laser.range_max;
    for (o, r) in out[..b].iter_mut().zip(&flat[..b]) {
        *o = r * inv_range;
    }
    out[b] = flat[b] / DISTANCE_SCALE;
    out[b + 1] = flat[b + 1] / std::f32::consts::PI;
    out[b + 2] = flat[b + 2] / env.robot.max_linear;
    out[b + 3] = flat[b + 3] / env.robot.max_angular;
    scale_motion(&flat[b + 4..], env, &mut out[b + 4..]);
}

/// `out = motion / gain` for the options' values (nothing for the paper's observation).
fn scale_motion(motion: &[f32], env: &EnvConfig, out: &mut [f32]) {
    if env.observation.is_paper() {
        return;
    }
    for ((o, &m), g) in out.iter_mut().zip(motion).zip(motion_gains(env)) {
        *o = m / g;
    }
}

/// The per-feature gain that turns [`policy_input`] back into the env's units (up to rounding).
pub fn env_units_gain(env: &EnvConfig) -> Vec<f32> {
    let mut gain = vec![env.laser.range_max; env.laser.beams];
    gain.extend([DISTANCE_SCALE, std::f32::consts::PI, env.robot.max_linear, env.robot.max_angular]);
    gain.extend(motion_gains(env));
    gain
}

/// The matching-network inputs of one observation: the raw scan (m) and the extras
/// `[goal distance (m), goal bearing (rad)]` (the network normalises them itself).
pub fn mn_inputs(flat: &[f32], beams: usize) -> (&[f32], [f32; 2]) {
    (&flat[..beams], [flat[beams], flat[beams + 1]])
}

/// Width of the policy input for `env`.
pub fn policy_input_len(env: &EnvConfig) -> usize {
    env.observation_len()
}

/// [`policy_input`] of the env's current observation, without an intermediate vector.
pub fn env_policy_input(env: &Env, config: &EnvConfig, out: &mut [f32]) {
    env.write_flat_observation(out);
    let flat: &mut [f32] = out;
    let b = config.laser.beams;
    let inv_range = 1.0 / config.laser.range_max;
    for r in &mut flat[..b] {
        *r *= inv_range;
    }
    flat[b] /= DISTANCE_SCALE;
    flat[b + 1] /= std::f32::consts::PI;
    flat[b + 2] /= config.robot.max_linear;
    flat[b + 3] /= config.robot.max_angular;
    if !config.observation.is_paper() {
        let motion = flat[b + 4..].to_vec();
        scale_motion(&motion, config, &mut flat[b + 4..]);
    }
}

/// The potential networks' inputs of several flat observations: `(scans, extras)`, row-major.
pub fn split_inputs(flats: &[Vec<f32>], beams: usize) -> (Vec<f32>, Vec<f32>) {
    let mut scans = Vec::with_capacity(flats.len() * beams);
    let mut extras = Vec::with_capacity(flats.len() * 2);
    for f in flats {
        let (scan, extra) = mn_inputs(f, beams);
        scans.extend_from_slice(scan);
        extras.extend_from_slice(&extra);
    }
    (scans, extras)
}

/// A labelled trajectory of navsim flat observations as the potential networks take it.
pub fn mn_trajectory(flats: &[Vec<f32>], beams: usize, success: bool, map: &str) -> Trajectory {
    let (scans, extras) = split_inputs(flats, beams);
    Trajectory { scans, extras, len: flats.len(), success, map: map.to_string() }
}

/// The Pre-data set as the matching network's trajectories: every observation `s_0 … s_T`,
/// the final one included, exactly as the trainer adds the agent's own episodes to L′.
pub fn to_mn_dataset(data: &planners::dataset::PreDataset) -> Dataset {
    let trajectories = data
        .trajectories
        .iter()
        .map(|t| {
            let (scans, extras, len) = t.features(true);
            Trajectory { scans, extras, len, success: t.success(), map: t.meta.map.clone() }
        })
        .collect();
    Dataset::new(trajectories)
}
