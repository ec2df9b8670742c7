//! How a step ended, in the crate's own terms (no simulator types).

use serde::{Deserialize, Serialize};

/// How one environment step ended.
///
/// Arrival and collision are *terminal*: the episode's MDP ends there, the terminal state's potential is 0 and the
/// critic must not bootstrap. A step-limit timeout is *truncation*: the MDP did not end, so the real φ(s_T) is used
/// and the trainer bootstraps V(s_T).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum StepOutcome {
    /// The episode goes on.
    Running,
    /// The robot reached the target (the simulator's d_t < 0.5 m test). Terminal.
    Arrived,
    /// The robot hit an obstacle. Terminal.
    Collided,
    /// The step limit was reached without arrival or collision. Truncation, not terminal.
    TimedOut,
}

impl StepOutcome {
    /// Builds an outcome from a simulator's flags.
    ///
    /// Terminal events win over the step limit, because the MDP really ended on that step. A step that reports
    /// both a collision and an arrival counts as a collision: eq. 7 lists the collision case first, and the
    /// conservative reading does not pay +100 for touching an obstacle.
    pub fn from_flags(arrived: bool, collided: bool, step_limit_reached: bool) -> Self {
        if collided {
            Self::Collided
        } else if arrived {
            Self::Arrived
        } else if step_limit_reached {
            Self::TimedOut
        } else {
            Self::Running
        }
    }

    /// True for arrival and collision: φ(s′) is taken as 0 and the critic must not bootstrap.
    pub fn is_terminal(self) -> bool {
        matches!(self, Self::Arrived | Self::Collided)
    }

    /// True for a step-limit timeout: the real φ(s_T) is used and the critic bootstraps V(s_T).
    pub fn is_truncated(self) -> bool {
        matches!(self, Self::TimedOut)
    }

    /// True when the episode stops after this step, for either reason.
    pub fn ends_episode(self) -> bool {
        self.is_terminal() || self.is_truncated()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn flags_give_terminal_events_precedence() {
        assert_eq!(StepOutcome::from_flags(false, false, false), StepOutcome::Running);
        assert_eq!(StepOutcome::from_flags(true, false, true), StepOutcome::Arrived);
        assert_eq!(StepOutcome::from_flags(false, true, true), StepOutcome::Collided);
        assert_eq!(StepOutcome::from_flags(true, true, false), StepOutcome::Collided);
        assert_eq!(StepOutcome::from_flags(false, false, true), StepOutcome::TimedOut);
    }

    #[test]
    fn terminal_and_truncated_are_disjoint() {
        for o in [StepOutcome::Running, StepOutcome::Arrived, StepOutcome::Collided, StepOutcome::TimedOut] {
            assert!(!(o.is_terminal() && o.is_truncated()));
            assert_eq!(o.ends_episode(), o != StepOutcome::Running);
        }
        assert!(StepOutcome::TimedOut.is_truncated() && !StepOutcome::TimedOut.is_terminal());
    }
}
