//! The paper's ten maps (v1) and the five v2 rebuilds of its test maps (issue 13, `*_v2`),
//! embedded in the crate (sources in the workspace's `assets/maps/`).

use crate::error::{Error, Result};
use crate::map::Map;

macro_rules! builtin_maps {
    ($($name:literal),* $(,)?) => {
        /// Names of the built-in maps: the ten v1 maps in the paper's order, then the five v2 maps.
        pub const NAMES: &[&str] = &[$($name),*];
        fn source(name: &str) -> Option<&'static str> {
            match name {
                $($name => Some(include_str!(concat!("../../../assets/maps/", $name, ".ron"))),)*
                _ => None,
            }
        }
    };
}

builtin_maps!(
    "pre_map_1",
    "pre_map_2",
    "pre_map_3",
    "pre_map_4",
    "pre_map_5",
    "t_map_1",
    "t_map_2",
    "gt_map_1",
    "gt_map_2",
    "dynamic_map",
    "t_map_1_v2",
    "t_map_2_v2",
    "gt_map_1_v2",
    "gt_map_2_v2",
    "dynamic_map_v2",
);

/// The five Pre-MAPs the matching network is pre-trained on.
pub const PRE_MAPS: &[&str] = &["pre_map_1", "pre_map_2", "pre_map_3", "pre_map_4", "pre_map_5"];

/// The RON source of a built-in map.
pub fn map_source(name: &str) -> Result<&'static str> {
    source(name).ok_or_else(|| Error::UnknownMap { name: name.to_string(), known: NAMES.join(", ") })
}

/// A built-in map by name, parsed and validated.
pub fn map(name: &str) -> Result<Map> {
    Map::from_ron_str(map_source(name)?, &format!("assets/maps/{name}.ron"))
}

/// All built-in maps.
pub fn all() -> Result<Vec<Map>> {
    NAMES.iter().map(|n| map(n)).collect()
}
