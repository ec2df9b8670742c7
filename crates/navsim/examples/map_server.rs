//! Loads a ROS map_server map (YAML + PGM/PNG) with its RON task file, prints what it became and
//! renders it; with no arguments, the sample office map to `docs/maps/office.png`.
//!
//! ```text
//! cargo run --release -p navsim --example map_server -- [MAP.yaml TASK.ron [OUT.png]]
//! ```

use std::path::{Path, PathBuf};
use std::time::Instant;

use clap::Parser;
use navsim::map_server::{self, CellState};
use navsim::render::MapFigure;

/// Loads a ROS map_server map with its RON task file, prints what it became and renders it.
#[derive(Parser)]
struct Args {
    /// The map_server YAML [default: assets/map_server/office.yaml, with its task file].
    #[arg(value_name = "MAP.yaml", requires = "task")]
    yaml: Option<PathBuf>,
    /// The RON task file (start and goal) of the map.
    #[arg(value_name = "TASK.ron")]
    task: Option<PathBuf>,
    /// Where the figure goes [default: MAP.png beside MAP.yaml; docs/maps/office.png for the sample map].
    #[arg(value_name = "OUT.png")]
    out: Option<PathBuf>,
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let (yaml, task, out) = match Args::parse() {
        Args { yaml: Some(yaml), task: Some(task), out } => {
            let out = out.unwrap_or_else(|| PathBuf::from(format!("{}.png", yaml.to_string_lossy().trim_end_matches(".yaml"))));
            (yaml, task, out)
        }
        // clap only lets TASK.ron (and OUT.png) through after MAP.yaml, and MAP.yaml only with TASK.ron.
        _ => {
            (root.join("assets/map_server/office.yaml"), root.join("assets/map_server/office.task.ron"), root.join("docs/maps/office.png"))
        }
    };
    let t0 = Instant::now();
    let loaded = map_server::load_full(&yaml, &task)?;
    let elapsed = t0.elapsed();
    let occ = &loaded.occupancy;
    println!(
        "{}: {} × {} cells at {} m ({} free, {} occupied, {} unknown) → {} boxes, loaded in {elapsed:.2?}",
        yaml.display(),
        occ.width(),
        occ.height(),
        occ.resolution(),
        occ.count(CellState::Free),
        occ.count(CellState::Occupied),
        occ.count(CellState::Unknown),
        loaded.map.spec().obstacles.len(),
    );
    let title = format!("{} (map_server, {} boxes)", loaded.map.name(), loaded.map.spec().obstacles.len());
    MapFigure::new(&loaded.map).title(title).save(&out)?;
    println!("{}", out.display());
    Ok(())
}
