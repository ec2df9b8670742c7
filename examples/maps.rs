//! Renders every built-in map to `docs/maps/NAME.png` (start, goal, obstacles, moving-obstacle
//! paths), and prints a one-line summary of each.
//!
//! ```text
//! cargo run --release --example maps [-- OUT_DIR]
//! ```

use clap::Parser;
use navsim::{builtin, render::MapFigure, Env, EnvConfig};
use std::sync::Arc;

/// Renders every built-in map to OUT_DIR/NAME.png and prints a one-line summary of each.
#[derive(Parser)]
struct Args {
    /// Directory the figures are written to.
    #[arg(value_name = "OUT_DIR", default_value = "docs/maps")]
    out: String,
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let out = Args::parse().out;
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
