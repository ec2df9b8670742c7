//! Times the validation of a 20,000-vertex boundary (issue 12: ≤ 0.1 s; the all-pairs
//! simple-polygon check took 1.5 s) and prints the median of 11 runs.
//!
//! ```text
//! cargo run --release -p navsim --example validate_timing
//! ```

use std::time::{Duration, Instant};

use navsim::map::{MapSpec, TaskSpec};
use navsim::Map;

fn main() -> Result<(), navsim::Error> {
    let n = 20_000;
    let boundary: Vec<(f32, f32)> = (0..n)
        .map(|i| {
            let a = i as f64 / n as f64 * std::f64::consts::TAU;
            let r = if i % 2 == 0 { 10.0 } else { 9.0 };
            ((r * a.cos()) as f32, (r * a.sin()) as f32)
        })
        .collect();
    let spec = MapSpec {
        name: "big".into(),
        description: String::new(),
        boundary,
        obstacles: vec![],
        moving_obstacles: vec![],
        task: TaskSpec::Random { min_distance: 1.0, clearance: 0.3 },
        random_obstacle_phase: false,
        robot: None,
        laser: None,
    };
    let mut times: Vec<Duration> = (0..11)
        .map(|_| {
            let t0 = Instant::now();
            Map::from_spec(spec.clone(), "big.ron").map(|_| t0.elapsed())
        })
        .collect::<Result<_, _>>()?;
    times.sort();
    println!("{n}-vertex boundary: median validation time {:?} (min {:?}, max {:?})", times[5], times[0], times[10]);
    Ok(())
}
