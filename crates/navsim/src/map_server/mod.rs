//! ROS `map_server` maps: a YAML file of metadata beside an occupancy image (PGM or PNG), plus a
//! small RON task file, loaded as a validated [`Map`].
//!
//! The YAML file is the one `map_saver` writes (ROS 1 and ROS 2):
//!
//! ```yaml
//! image: office.pgm            # relative to the YAML file's directory, or absolute
//! resolution: 0.05             # metres per pixel
//! origin: [-2.0, -1.0, 0.0]    # map-frame pose (x, y, yaw) of the lower-left pixel's corner
//! negate: 0                    # 0/1 or false/true
//! occupied_thresh: 0.65
//! free_thresh: 0.196
//! mode: trinary                # optional: trinary (default), scale or raw
//! ```
//!
//! Every key but `mode` is required; unknown keys are ignored. The YAML is read by
//! [yaml-rust2](https://docs.rs/yaml-rust2) (YAML 1.2), one top-level entry at a time so that
//! errors name the key and a value under an unknown key cannot fail the file; anchors, aliases,
//! block scalars and collections under known keys are type errors, type tags (`!!float`) are
//! ignored, and quoted numbers are numbers (as yaml-cpp, which ROS uses, reads them). The image
//! is a PGM (`P5` binary or `P2` ASCII, `maxval` up to 65535) or, with the `png` feature (on by
//! default), a PNG (gray, gray + alpha, RGB, RGBA, palette; 1 to 16
//! bits), at most [`MAX_SIDE`] pixels a side.
//!
//! # Semantics
//!
//! As ROS's `map_server`: a pixel's value `v` is the mean of its colour channels (alpha
//! excluded) scaled to `[0, 1]`, its occupancy probability is `p = 1 − v` (`p = v` when `negate`),
//! and the cell is [`CellState::Occupied`] if `p > occupied_thresh`, [`CellState::Free`] if
//! `p < free_thresh`, and [`CellState::Unknown`] otherwise. `mode: scale` is the same except that a
//! pixel that is not fully opaque is unknown (ROS 2); the 1–99 costs ROS derives for pixels
//! between the thresholds have no meaning in navsim's binary world, so they stay unknown.
//! `mode: raw` reads the (negated, if asked) 8-bit value as the occupancy in percent: values
//! above 100 (255 is ROS's −1) are unknown, the others are classified as `p = v / 100`.
//!
//! Image row 0 is the *top* row; cell `(x, y)` of an [`OccupancyImage`] has `y = 0` at the bottom
//! (image row `height − 1 − y`), like the planners' grid, and its lower-left corner at
//! `origin + (x, y) · resolution`. A yaw other than 0 is rejected: ROS's own consumers (costmaps,
//! AMCL) ignore it, and a rotated map would make every wall a rotated box.
//!
//! **Unknown cells are obstacles.** The simulator must not let the robot drive into space the map
//! never saw: it may be a wall the SLAM run never scanned, and a policy that learns to cut through
//! unknown space would crash on the real robot.
//!
//! # The Map
//!
//! The boundary is the image's extent; occupied and unknown cells are merged into axis-aligned
//! [`Obstacle::Box`](crate::map::Obstacle::Box)es, greedily, as large as possible (fewer boxes make a faster laser). The
//! task file ([`MapTask`]) adds the task, moving obstacles, robot and laser overrides, a name and
//! a description. The result goes through [`Map::from_spec`]'s validation; errors about fields
//! the task file holds (`task.*`, `moving_obstacles[…]`, `robot.*`, `laser.*`) name the task
//! file, all others the YAML file, which is also the map's [`Map::origin`]. A fixed task is also
//! checked to be reachable by the robot disc through the image's cells, which RON maps are not
//! (their obstacles are few and drawn by hand; a map_server map's rooms are easily closed off).
//!
//! ```
//! let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets/map_server");
//! let map = navsim::map_server::load(dir.join("office.yaml"), dir.join("office.task.ron"))?;
//! assert_eq!(map.name(), "office");
//! assert!(map.origin().ends_with("office.yaml"));
//! let env = navsim::Env::for_map(map)?;
//! assert_eq!(env.scan().len(), 90);
//! # Ok::<(), navsim::Error>(())
//! ```

pub(crate) mod grid;
mod image;
mod task;
mod yaml;

use std::path::{Path, PathBuf};

use crate::error::{Error, Result};
use crate::map::Map;

pub(crate) use grid::grid_path_exists;
pub use grid::{CellRect, CellState, OccupancyImage};
pub use image::{decode_image, DecodedImage, ImageFormat};
pub use task::{build_map, MapServerMap, MapTask};
pub use yaml::{parse_yaml, MapMode, MapYaml};

/// Largest accepted image side, in pixels (ROS's default 4000 × 4000 gmapping map fits).
pub const MAX_SIDE: usize = 4096;

/// Largest number of obstacle boxes a map may merge into. Beyond it the laser (linear in the
/// number of edges) would crawl; such maps are noise, or need downsampling first.
pub const MAX_BOXES: usize = 50_000;

fn yaml_err(file: &str, key: impl Into<String>, reason: impl Into<String>) -> Error {
    Error::MapYaml { file: file.to_string(), key: key.into(), reason: reason.into() }
}

fn image_err(file: &str, field: &'static str, reason: impl Into<String>) -> Error {
    Error::MapImage { file: file.to_string(), field, reason: reason.into() }
}

/// Builds a map_server map from text and bytes already in memory (tests, fuzzing); the origins
/// name the three sources in errors. Never panics.
pub fn from_memory(yaml: &str, yaml_origin: &str, image: &[u8], image_origin: &str, task: &str, task_origin: &str) -> Result<MapServerMap> {
    let meta = parse_yaml(yaml, yaml_origin)?;
    let decoded = decode_image(image, image_origin)?;
    let occupancy = OccupancyImage::from_image(&decoded, &meta);
    let task = MapTask::from_ron_str(task, task_origin)?;
    let map = build_map(&occupancy, &task, yaml_origin, task_origin)?;
    Ok(MapServerMap { map, occupancy, yaml: meta })
}

/// Reads a map_server YAML file and its image, and classifies the cells.
pub fn load_occupancy(yaml: impl AsRef<Path>) -> Result<(MapYaml, OccupancyImage)> {
    let yaml_path = yaml.as_ref();
    let yaml_origin = yaml_path.display().to_string();
    let text = crate::read::read_text(yaml_path)?;
    let meta = parse_yaml(&text, &yaml_origin)?;
    let image_path = meta.image_path(yaml_path);
    let bytes = crate::read::read_bounded(&image_path, crate::read::MAX_IMAGE_FILE_BYTES).map_err(|e| match e {
        Error::Io { source, .. } => yaml_err(&yaml_origin, "image", format!("cannot read `{}`: {source}", image_path.display())),
        other => other,
    })?;
    let decoded = decode_image(&bytes, &image_path.display().to_string())?;
    let occupancy = OccupancyImage::from_image(&decoded, &meta);
    Ok((meta, occupancy))
}

/// Loads a map_server map (YAML + image) with its task file, keeping the grid and metadata.
pub fn load_full(yaml: impl AsRef<Path>, task: impl AsRef<Path>) -> Result<MapServerMap> {
    let yaml_path = yaml.as_ref();
    let (meta, occupancy) = load_occupancy(yaml_path)?;
    let task_path = task.as_ref();
    let task = MapTask::load(task_path)?;
    let map = build_map(&occupancy, &task, &yaml_path.display().to_string(), &task_path.display().to_string())?;
    Ok(MapServerMap { map, occupancy, yaml: meta })
}

/// Loads a map_server map (YAML + image) with its task file as a validated [`Map`] whose
/// [`Map::origin`] is the YAML file.
pub fn load(yaml: impl AsRef<Path>, task: impl AsRef<Path>) -> Result<Map> {
    load_full(yaml, task).map(|m| m.map)
}

/// The task file of a map_server map: `STEM.task.ron` beside `STEM.yaml`, or else, beside it,
/// the one named after the image (`office_png.yaml` with `image: office.png` →
/// `office.task.ron`), so that several encodings of one map share a task. Reads the YAML only
/// when the first is missing; [`Error::MissingTaskFile`] names the YAML and the expected path.
pub fn task_path(yaml: impl AsRef<Path>) -> Result<PathBuf> {
    let yaml = yaml.as_ref();
    let beside = |stem: &std::ffi::OsStr| yaml.with_file_name(format!("{}.task.ron", stem.to_string_lossy()));
    let own = beside(yaml.file_stem().unwrap_or_default());
    if own.exists() {
        return Ok(own);
    }
    let text = crate::read::read_text(yaml)?;
    let parsed = parse_yaml(&text, &yaml.display().to_string())?;
    if let Some(stem) = Path::new(&parsed.image).file_stem() {
        let by_image = beside(stem);
        if by_image.exists() {
            return Ok(by_image);
        }
    }
    Err(Error::MissingTaskFile { yaml: yaml.to_path_buf(), expected: own })
}
