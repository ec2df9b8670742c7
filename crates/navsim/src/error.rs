//! The one error type of the crate.

use std::path::PathBuf;

/// Everything that can go wrong in navsim: bad map files, bad configuration, bad actions,
/// failed task sampling and failed rendering. Each variant names the file (or the map's
/// origin, for maps parsed from strings) and the field at fault.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// The map file could not be read.
    #[error("{file}: cannot read map file: {source}")]
    Io {
        /// The file that could not be read.
        file: PathBuf,
        /// The underlying I/O error.
        #[source]
        source: std::io::Error,
    },
    /// The map file is not valid RON for the map schema (syntax error, unknown or missing field).
    #[error("{file}:{line}:{column}: malformed map: {message}")]
    Parse {
        /// The file (or origin label) being parsed.
        file: String,
        /// 1-based line of the error.
        line: usize,
        /// 1-based column of the error.
        column: usize,
        /// What the parser said.
        message: String,
    },
    /// The map parsed but describes an impossible world.
    #[error("{file}: invalid map field `{field}`: {reason}")]
    InvalidMap {
        /// The file (or origin label) of the map.
        file: String,
        /// Path of the offending field, e.g. `obstacles[2].points`.
        field: String,
        /// Why it is invalid.
        reason: String,
    },
    /// An [`EnvConfig`](crate::EnvConfig) field is out of range.
    #[error("invalid environment config field `{field}`: {reason}")]
    InvalidConfig {
        /// The offending field, e.g. `laser.beams`.
        field: &'static str,
        /// Why it is invalid.
        reason: String,
    },
    /// An action component is NaN or infinite.
    #[error("invalid action: `{field}` = {value} is not finite")]
    InvalidAction {
        /// `"v"` or `"w"`.
        field: &'static str,
        /// The offending value.
        value: f32,
    },
    /// `step` was called on an episode that already ended; call `reset` first.
    #[error("step called after the episode ended ({outcome:?}); call reset first")]
    EpisodeOver {
        /// How the episode ended.
        outcome: crate::outcome::Outcome,
    },
    /// Random task sampling found no valid start/goal pair.
    #[error("map `{map}`: no valid random task found in {attempts} attempts (min_distance {min_distance} m, clearance {clearance} m)")]
    TaskSampling {
        /// Map name.
        map: String,
        /// How many start/goal pairs were tried.
        attempts: usize,
        /// Required start-goal distance.
        min_distance: f32,
        /// Required clearance.
        clearance: f32,
    },
    /// An input file is larger than navsim reads (see [`crate::read`]).
    #[error("{}: the file is larger than the limit of {limit} bytes", file.display())]
    FileTooLarge {
        /// The file.
        file: PathBuf,
        /// The limit it exceeds.
        limit: u64,
    },
    /// No built-in map has this name.
    #[error("no built-in map named `{name}` (known: {known})")]
    UnknownMap {
        /// The name asked for.
        name: String,
        /// The built-in names, comma-separated.
        known: String,
    },
    /// A vector-environment call got the wrong number of actions.
    #[error("expected {expected} actions (one per env), got {got}")]
    ActionCount {
        /// Number of envs.
        expected: usize,
        /// Number of actions given.
        got: usize,
    },
    /// A ROS map_server YAML file is malformed: a line that is not `key: value`, a required key
    /// missing, a value of the wrong type or out of range, or an image file that cannot be read.
    #[error("{file}: invalid map_server YAML at `{key}`: {reason}")]
    MapYaml {
        /// The YAML file (or origin label).
        file: String,
        /// The key at fault (`origin`, `origin[1]`, `image`, …), or `line N` for a line that is
        /// not `key: value`.
        key: String,
        /// Why it is invalid.
        reason: String,
    },
    /// A map_server YAML file has no task file beside it (see `map_server::task_path`).
    #[error("{}: no task file: expected {} (start, goal, moving obstacles; see docs/maps.md)", yaml.display(), expected.display())]
    MissingTaskFile {
        /// The YAML file.
        yaml: PathBuf,
        /// The task file it should have: `STEM.task.ron` beside it.
        expected: PathBuf,
    },
    /// The occupancy image (PGM or PNG) of a map_server map cannot be decoded.
    #[error("{file}: invalid occupancy image ({field}): {reason}")]
    MapImage {
        /// The image file (or origin label).
        file: String,
        /// The part at fault: `magic`, `width`, `height`, `maxval`, `raster` or `png`.
        field: &'static str,
        /// What is wrong.
        reason: String,
    },
    /// Rendering or writing an image failed.
    #[error("{file}: cannot render: {message}")]
    Render {
        /// The output file.
        file: PathBuf,
        /// What failed.
        message: String,
    },
}

/// Result alias of the crate.
pub type Result<T, E = Error> = std::result::Result<T, E>;
