//! A reactive test controller shared by the tests: it slows down near obstacles and turns toward
//! the goal (the controller the recorded episode digests were made with).

use navsim::rollout::Agent;
use navsim::{Action, Env};

/// Slows down near obstacles and turns toward the goal.
pub struct Reactive;

impl Agent for Reactive {
    type Error = navsim::Error;
    fn act(&mut self, env: &Env) -> navsim::Result<Action> {
        let obs = env.observation();
        let w = (obs.goal_bearing * 1.5).clamp(-0.5, 0.5);
        let v = if obs.scan.iter().copied().fold(f32::INFINITY, f32::min) < 0.5 { 0.2 } else { 0.7 };
        Ok(Action::new(v, w))
    }
}
