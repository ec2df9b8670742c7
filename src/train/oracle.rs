//! ER+Oracle's potential: the geodesic progress φ(s) = 1 − d_geo(s) / d_geo(s₀), where d_geo is
//! the grid distance to the goal around the map's static obstacles ([`planners::DistanceField`],
//! 8-connected Dijkstra on a 5 cm grid whose cells keep the robot's centre 0.2 m from every
//! surface).
//!
//! It is **privileged**: it reads the map and the robot's pose, which neither the policy nor the
//! matching network sees. It is the ceiling a learned potential is measured against (the ceiling
//! issue's recovery ratio), not a method a robot could run. φ is 0 at the start and 1 at the goal,
//! on the MN's scale, and goes through the same shaping form, scale and terminal convention
//! (100·(γφ′ − φ), φ = 0 at termination; [`shaping::RewardFunction`]). On maps with moving
//! obstacles only the static geometry counts.

use std::collections::HashMap;
use std::sync::Arc;

use navsim::{Env, Vec2};
use planners::{DistanceField, GridConfig, OccupancyGrid};

use crate::config::OracleConfig;
use crate::error::{Error, Result};

/// The distance fields kept per map before the oldest are dropped (the T-MAPs have one goal).
const MAX_CACHED_FIELDS: usize = 64;

/// One episode's potential: the field of its goal and the distance from its start.
#[derive(Debug, Clone)]
pub struct OracleEpisode {
    grid: Arc<OccupancyGrid>,
    field: Arc<DistanceField>,
    start_distance: f32,
    map: String,
}

impl OracleEpisode {
    /// d_geo(s₀) (m).
    pub fn start_distance(&self) -> f32 {
        self.start_distance
    }

    /// d_geo from `position` (m), or an error naming the map and the point when the goal cannot be
    /// reached from there on the grid.
    pub fn distance(&self, position: Vec2) -> Result<f32> {
        self.field.distance(&self.grid, position).ok_or_else(|| Error::Config {
            file: self.map.clone(),
            message: format!(
                "the oracle's grid has no path to the goal ({:.2}, {:.2}) from ({:.2}, {:.2}); \
                 lower train.oracle.clearance or move the task",
                self.field.goal().x,
                self.field.goal().y,
                position.x,
                position.y
            ),
        })
    }

    /// φ = 1 − d_geo(position) / d_geo(s₀).
    pub fn phi(&self, position: Vec2) -> Result<f32> {
        Ok(1.0 - self.distance(position)? / self.start_distance)
    }
}

/// Builds each episode's [`OracleEpisode`], caching the grid of every map and the field of every
/// goal cell it has seen.
#[derive(Debug)]
pub struct GeodesicOracle {
    config: OracleConfig,
    grids: HashMap<String, Arc<OccupancyGrid>>,
    fields: HashMap<(String, usize, usize), Arc<DistanceField>>,
}

impl GeodesicOracle {
    /// An oracle with `config`'s grid.
    pub fn new(config: OracleConfig) -> Self {
        GeodesicOracle { config, grids: HashMap::new(), fields: HashMap::new() }
    }

    /// The potential of the episode `env` has just been reset to (φ(s₀) = 0).
    pub fn begin(&mut self, env: &Env) -> Result<OracleEpisode> {
        let map = env.map();
        let key = map.origin().to_string();
        let grid = match self.grids.get(&key) {
            Some(g) => g.clone(),
            None => {
                // A point robot whose radius is the clearance: cells nearer than that to a surface are occupied.
                let mut robot = env.config().robot.clone();
                robot.radius = self.config.clearance;
                let grid_config = GridConfig { resolution: self.config.resolution, margin: 0.0 };
                let grid = Arc::new(OccupancyGrid::from_geometry(env.geometry(), map.bounds(), &robot, &grid_config)?);
                self.grids.insert(key.clone(), grid.clone());
                grid
            }
        };
        let goal = env.goal();
        let cell = grid.world_to_cell(goal).ok_or_else(|| Error::Config {
            file: key.clone(),
            message: format!("the goal ({:.2}, {:.2}) lies outside the map's bounds", goal.x, goal.y),
        })?;
        let field_key = (key.clone(), cell.x, cell.y);
        let field = match self.fields.get(&field_key) {
            // The same goal cell gives the same field only for the same goal point: keep exact goals.
            Some(f) if f.goal() == goal => f.clone(),
            _ => {
                if self.fields.len() >= MAX_CACHED_FIELDS {
                    self.fields.clear();
                }
                let f = Arc::new(DistanceField::from_goal(&grid, goal)?);
                self.fields.insert(field_key, f.clone());
                f
            }
        };
        let mut episode = OracleEpisode { grid, field, start_distance: f32::NAN, map: key };
        let d0 = episode.distance(env.pose().position())?;
        // A start within a cell of the goal would make φ explode; such tasks end at once anyway.
        episode.start_distance = d0.max(self.config.resolution);
        Ok(episode)
    }
}
