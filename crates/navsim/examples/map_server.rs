//! Loads a ROS map_server map (YAML + PGM/PNG) with its RON task file, prints what it became and
//! renders it; with no arguments, the sample office map to `docs/maps/office.png`.
//!
//! ```text
//! cargo run --release -p navsim --example map_server -- [MAP.yaml TASK.ron [OUT.png]]
//! ```

use std::path::{Path, PathBuf};
use std::time::Instant;

use navsim::map_server::{self, CellState};
use navsim::render::MapFigure;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let args: Vec<String> = std::env::args().skip(1).collect();
    let (yaml, task, out) = match &args[..] {
        [] => {
            (root.join("assets/map_server/office.yaml"), root.join("assets/map_server/office.task.ron"), root.join("docs/maps/office.png"))
        }
        [yaml, task] => (PathBuf::from(yaml), PathBuf::from(task), PathBuf::from(format!("{}.png", yaml.trim_end_matches(".yaml")))),
        [yaml, task, out] => (PathBuf::from(yaml), PathBuf::from(task), PathBuf::from(out)),
        _ => return Err("usage: map_server [MAP.yaml TASK.ron [OUT.png]]".into()),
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
