//! Renders every built-in map to `docs/maps/NAME.png` (start, goal, obstacles, moving-obstacle
//! paths), and prints a one-line summary of each.
//!
//! ```text
//! cargo run --release --example maps [-- OUT_DIR]
//! ```

use navsim::{builtin, render::MapFigure, Env, EnvConfig};
use std::sync::Arc;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let out = std::env::args().nth(1).unwrap_or_else(|| "docs/maps".to_string());
    for name in builtin::NAMES {
        let map = builtin::map(name)?;
        let mut fig = MapFigure::new(&map).title(name.to_string());
        if matches!(map.task(), navsim::map::TaskSpec::Random { .. }) {
            // Random-task maps: show one sampled task (seed 0) so the figure has a start and goal.
            let env = Env::new(Arc::new(map.clone()), EnvConfig::for_map(&map))?;
            fig = fig.start(env.start()).goal(env.goal());
        }
        let path = format!("{out}/{name}.png");
        fig.save(&path)?;
        println!("{path}: {} obstacles, {} moving", map.spec().obstacles.len(), map.spec().moving_obstacles.len());
    }
    Ok(())
}
