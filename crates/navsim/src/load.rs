//! One entry point for every kind of map argument: a built-in name, a RON map file, or a ROS
//! map_server YAML file with its task file.

use std::path::Path;

use crate::error::Result;
use crate::map::Map;
use crate::{builtin, map_server};

/// Loads a map: a built-in name ([`builtin::NAMES`]), else a map_server YAML file (`.yaml`,
/// `.yml`, see [`is_map_server_yaml`]) with the task file [`map_server::task_path`] finds, else a
/// RON map file. Errors name the file (for a YAML without a task file, the path it expected).
///
/// ```
/// let map = navsim::load_map("t_map_1")?;
/// assert_eq!(map.name(), "t_map_1");
/// let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/../../assets");
/// let office = navsim::load_map(&format!("{dir}/map_server/office.yaml"))?;
/// assert_eq!(office.name(), "office");
/// # Ok::<(), navsim::Error>(())
/// ```
pub fn load_map(name_or_path: &str) -> Result<Map> {
    if builtin::NAMES.contains(&name_or_path) {
        builtin::map(name_or_path)
    } else if is_map_server_yaml(name_or_path) {
        let yaml = Path::new(name_or_path);
        map_server::load(yaml, map_server::task_path(yaml)?)
    } else {
        Map::load(name_or_path)
    }
}

/// Whether a map argument names a map_server YAML file (extension `.yaml` or `.yml`).
pub fn is_map_server_yaml(path: &str) -> bool {
    matches!(Path::new(path).extension().and_then(|e| e.to_str()), Some("yaml" | "yml"))
}
