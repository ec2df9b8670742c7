//! Gymnasium's Pendulum-v1, exactly: g = 10, m = l = 1, dt = 0.05, max speed 8, max torque 2,
//! 200-step truncation, reward −(θ² + 0.1 θ̇² + 0.001 u²), start θ ~ U(−π, π), θ̇ ~ U(−1, 1).

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::error::check_finite;
use crate::{ActionSpace, BatchEnv, BatchStep, Error, Result};

const G: f64 = 10.0;
const M: f64 = 1.0;
const L: f64 = 1.0;
const DT: f64 = 0.05;
const MAX_SPEED: f64 = 8.0;
const MAX_TORQUE: f64 = 2.0;
/// Episode length (Gymnasium's `TimeLimit`).
pub const MAX_STEPS: usize = 200;

fn angle_normalize(x: f64) -> f64 {
    (x + std::f64::consts::PI).rem_euclid(2.0 * std::f64::consts::PI) - std::f64::consts::PI
}

/// One pendulum.
#[derive(Clone, Debug)]
pub struct Pendulum {
    /// Angle θ (0 = upright).
    pub th: f64,
    /// Angular velocity θ̇.
    pub thdot: f64,
    /// Steps taken in this episode.
    pub steps: usize,
    rng: ChaCha8Rng,
}

impl Pendulum {
    /// A pendulum whose resets are drawn from a ChaCha RNG seeded with `seed`.
    pub fn new(seed: u64) -> Self {
        let mut p = Self { th: 0.0, thdot: 0.0, steps: 0, rng: ChaCha8Rng::seed_from_u64(seed) };
        p.reset();
        p
    }

    /// New random start; returns the observation.
    pub fn reset(&mut self) -> [f32; 3] {
        self.th = self.rng.random_range(-std::f64::consts::PI..std::f64::consts::PI);
        self.thdot = self.rng.random_range(-1.0..1.0);
        self.steps = 0;
        self.obs()
    }

    /// [cos θ, sin θ, θ̇].
    pub fn obs(&self) -> [f32; 3] {
        [self.th.cos() as f32, self.th.sin() as f32, self.thdot as f32]
    }

    /// Applies torque `u` (clipped to ±2); returns (obs, reward, truncated).
    pub fn step(&mut self, u: f32) -> ([f32; 3], f32, bool) {
        let u = (u as f64).clamp(-MAX_TORQUE, MAX_TORQUE);
        let (th, thdot) = (self.th, self.thdot);
        let cost = angle_normalize(th).powi(2) + 0.1 * thdot * thdot + 0.001 * u * u;
        let newthdot = (thdot + (3.0 * G / (2.0 * L) * th.sin() + 3.0 / (M * L * L) * u) * DT).clamp(-MAX_SPEED, MAX_SPEED);
        self.th = th + newthdot * DT;
        self.thdot = newthdot;
        self.steps += 1;
        (self.obs(), -cost as f32, self.steps >= MAX_STEPS)
    }
}

/// `n` pendulums with auto-reset, as a [`BatchEnv`].
#[derive(Clone, Debug)]
pub struct PendulumVec {
    envs: Vec<Pendulum>,
}

impl PendulumVec {
    /// `n` pendulums (seeded at [`BatchEnv::reset`]).
    pub fn new(n: usize) -> Self {
        Self { envs: (0..n).map(|i| Pendulum::new(i as u64)).collect() }
    }
}

impl BatchEnv for PendulumVec {
    fn num_envs(&self) -> usize {
        self.envs.len()
    }
    fn obs_dim(&self) -> usize {
        3
    }
    fn action_space(&self) -> ActionSpace {
        ActionSpace { low: vec![-MAX_TORQUE as f32], high: vec![MAX_TORQUE as f32] }
    }
    fn reset(&mut self, seed: u64) -> Result<Vec<f32>> {
        let n = self.envs.len() as u64;
        let mut obs = Vec::with_capacity(3 * self.envs.len());
        for (i, e) in self.envs.iter_mut().enumerate() {
            *e = Pendulum::new(seed.wrapping_mul(n.max(1)).wrapping_add(i as u64));
            obs.extend(e.obs());
        }
        Ok(obs)
    }
    fn step(&mut self, actions: &[f32]) -> Result<BatchStep> {
        if actions.len() != self.envs.len() {
            return Err(Error::LengthMismatch { what: "pendulum actions", expected: self.envs.len(), got: actions.len() });
        }
        check_finite("pendulum actions", actions)?;
        let n = self.envs.len();
        let mut s = BatchStep {
            obs: Vec::with_capacity(3 * n),
            rewards: Vec::with_capacity(n),
            terminated: vec![false; n],
            truncated: Vec::with_capacity(n),
            final_obs: vec![None; n],
        };
        for (i, (e, &u)) in self.envs.iter_mut().zip(actions).enumerate() {
            let (o, r, trunc) = e.step(u);
            s.rewards.push(r);
            s.truncated.push(trunc);
            if trunc {
                s.final_obs[i] = Some(o.to_vec());
                s.obs.extend(e.reset());
            } else {
                s.obs.extend(o);
            }
        }
        Ok(s)
    }
}
