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
    let star = std::env::var_os("STAR").is_some();
    let boundary: Vec<(f32, f32)> = (0..n)
        .map(|i| {
            let a = i as f64 / n as f64 * std::f64::consts::TAU;
            // A wavy circle (short edges, like a traced contour); STAR=1 gives 1 m radial spikes
            // 3 mm apart, the worst case for any bounding-box sweep.
            let r = if star {
                if i % 2 == 0 {
                    10.0
                } else {
                    9.0
                }
            } else {
                10.0 + 0.3 * (40.0 * a).sin()
            };
            ((r * a.cos()) as f32, (r * a.sin()) as f32)
        })
        .collect();
    let spec = MapSpec::new("big", boundary, TaskSpec::Random { min_distance: 1.0, clearance: 0.3 });
    let mut times: Vec<Duration> = (0..11)
        .map(|_| {
            let t0 = Instant::now();
            Map::from_spec(spec.clone(), "big.ron").map(|_| t0.elapsed())
        })
        .collect::<Result<_, _>>()?;
    times.sort();
    let shape = if star { "star" } else { "wavy circle" };
    println!("{n}-vertex {shape} boundary: median validation time {:?} (min {:?}, max {:?})", times[5], times[0], times[10]);
    Ok(())
}
