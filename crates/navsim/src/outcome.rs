//! How a step ends: plain data that the env reports and errors name.

use serde::{Deserialize, Serialize};

/// How a step ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Outcome {
    /// The episode goes on.
    Running,
    /// Goal distance below the goal radius: terminated.
    Arrived,
    /// Contact with an obstacle, or a laser reading below the collision range: terminated.
    Collided,
    /// Step limit reached: truncated, not terminated.
    TimedOut,
}

impl Outcome {
    /// Arrived or Collided.
    pub fn is_terminal(self) -> bool {
        matches!(self, Outcome::Arrived | Outcome::Collided)
    }
    /// Anything but Running.
    pub fn is_done(self) -> bool {
        self != Outcome::Running
    }
}

/// Why a collision was declared.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum CollisionKind {
    /// The robot's disc touched an obstacle during a substep.
    Contact,
    /// The smallest laser reading fell below the collision range (the paper's rule).
    Laser,
}

/// What a collision was with.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Obstacle {
    /// A wall or a static obstacle of the map.
    Static,
    /// A moving obstacle.
    Mover,
}
