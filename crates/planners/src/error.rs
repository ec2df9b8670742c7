//! The one error type of the crate.

/// Everything that can go wrong while planning: bad configuration, points outside the grid,
/// blocked or unreachable tasks, and errors of the simulator the expert drives.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A configuration field is out of range.
    #[error("invalid planner config field `{field}`: {reason}")]
    InvalidConfig {
        /// The offending field, e.g. `grid.resolution`.
        field: &'static str,
        /// Why it is invalid.
        reason: String,
    },
    /// A point (or cell) lies outside the occupancy grid.
    #[error("{what} ({x:.3}, {y:.3}) lies outside the occupancy grid")]
    OutOfGrid {
        /// `"start"` or `"goal"`.
        what: &'static str,
        /// x (m, or cell column for grid-level calls).
        x: f32,
        /// y (m, or cell row for grid-level calls).
        y: f32,
    },
    /// The start lies inside an (inflated) obstacle.
    #[error("start ({x:.3}, {y:.3}) is inside an inflated obstacle")]
    StartBlocked {
        /// x (m, or cell column for grid-level calls).
        x: f32,
        /// y (m, or cell row for grid-level calls).
        y: f32,
    },
    /// The goal lies inside an (inflated) obstacle.
    #[error("goal ({x:.3}, {y:.3}) is inside an inflated obstacle")]
    GoalBlocked {
        /// x (m, or cell column for grid-level calls).
        x: f32,
        /// y (m, or cell row for grid-level calls).
        y: f32,
    },
    /// No collision-free path joins start and goal on the inflated grid.
    #[error("goal ({goal_x:.3}, {goal_y:.3}) is unreachable from ({start_x:.3}, {start_y:.3}): no path on the inflated grid ({expanded} cells expanded)")]
    Unreachable {
        /// Start x.
        start_x: f32,
        /// Start y.
        start_y: f32,
        /// Goal x.
        goal_x: f32,
        /// Goal y.
        goal_y: f32,
        /// Cells A* expanded before giving up (the size of the start's free component).
        expanded: usize,
    },
    /// The env an agent is asked to drive has another robot, control period or collision
    /// range than the one the agent was built for.
    #[error("the expert was built for a robot with {built_for}, but the env's has {env}: build the expert for this env's config")]
    RobotMismatch {
        /// The robot the agent was built for, in words.
        built_for: String,
        /// The env's robot, in words.
        env: String,
    },
    /// The simulator failed (bad action, episode over, …).
    #[error(transparent)]
    Sim(#[from] navsim::Error),
}

/// Result alias of the crate.
pub type Result<T, E = Error> = std::result::Result<T, E>;
