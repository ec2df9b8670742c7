//! The one error type of the crate.

use std::path::PathBuf;

/// Everything that can go wrong while planning — bad configuration, points outside the grid,
/// blocked or unreachable tasks, errors of the simulator the expert drives — and while
/// collecting, saving or loading the Pre-data set ([`crate::dataset`]). File errors name the
/// file, and the tensor or field at fault.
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
    /// A file could not be read or written.
    #[error("{file}: {source}")]
    Io {
        /// The file.
        file: PathBuf,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },
    /// The Pre-data set manifest is not valid RON for the manifest schema.
    #[error("{file}: malformed manifest: {message}")]
    Manifest {
        /// The manifest file.
        file: PathBuf,
        /// What the parser said (with line and column).
        message: String,
    },
    /// The Pre-data set manifest was written by another format version.
    #[error("{file}: format_version {found} is not supported (expected {expected})")]
    Version {
        /// The manifest file.
        file: PathBuf,
        /// Version in the file.
        found: u32,
        /// Version this code reads.
        expected: u32,
    },
    /// The tensor file's bytes do not match the checksum in the manifest.
    #[error("{file}: checksum {found} does not match the manifest's {expected} (corrupt or from another collection)")]
    Checksum {
        /// The tensor file.
        file: PathBuf,
        /// Checksum in the manifest.
        expected: String,
        /// Checksum of the file.
        found: String,
    },
    /// The tensor file is not a valid safetensors file.
    #[error("{file}: corrupt safetensors file: {message}")]
    Tensors {
        /// The tensor file.
        file: PathBuf,
        /// What the safetensors reader said.
        message: String,
    },
    /// A required tensor is absent.
    #[error("{file}: missing tensor `{tensor}`")]
    MissingTensor {
        /// The tensor file.
        file: PathBuf,
        /// The tensor's name.
        tensor: String,
    },
    /// A tensor has the wrong element type.
    #[error("{file}: tensor `{tensor}` has dtype {found}, expected {expected}")]
    Dtype {
        /// The tensor file.
        file: PathBuf,
        /// The tensor's name.
        tensor: String,
        /// Expected dtype.
        expected: String,
        /// Dtype in the file.
        found: String,
    },
    /// A tensor has the wrong shape.
    #[error("{file}: tensor `{tensor}` has shape {found}, expected {expected}")]
    Shape {
        /// The tensor file.
        file: PathBuf,
        /// The tensor's name.
        tensor: String,
        /// Expected shape.
        expected: String,
        /// Shape in the file.
        found: String,
    },
    /// Tensors and manifest disagree, or a value is impossible (offsets, NaN, counts).
    #[error("{file}: inconsistent `{field}`: {reason}")]
    Inconsistent {
        /// The file at fault.
        file: PathBuf,
        /// The tensor or manifest field.
        field: String,
        /// What is wrong.
        reason: String,
    },
    /// A map could not fill its Pre-data set quota within the attempt bound
    /// ([`CollectConfig::max_attempts_per_map`](crate::dataset::CollectConfig::max_attempts_per_map)).
    #[error("map `{map}`: only {positives}/{wanted_positives} positives and {negatives}/{wanted_negatives} negatives after {attempts} attempts (limit max_attempts_per_map)")]
    Quota {
        /// Map name.
        map: String,
        /// Positives collected.
        positives: usize,
        /// Negatives collected.
        negatives: usize,
        /// Positives wanted.
        wanted_positives: usize,
        /// Negatives wanted.
        wanted_negatives: usize,
        /// Attempts made (episodes plus skipped tasks).
        attempts: usize,
    },
    /// The simulator failed (bad action, episode over, unknown map, …).
    #[error(transparent)]
    Sim(#[from] navsim::Error),
}

/// Result alias of the crate.
pub type Result<T, E = Error> = std::result::Result<T, E>;
