//! Map validation on hostile maps at the caps (`tests/support/adversarial.rs`): the median of 5
//! runs of parsing the map's RON and of validating it (`Map::from_spec`), with the verdict.
//! The criterion of issue 23 is under 1 s for each at the caps, in release mode.
//!
//! ```text
//! cargo bench -p navsim --bench validate
//! ```

use std::time::Instant;

use navsim::map::MapSpec;
use navsim::Map;

#[path = "../tests/support/adversarial.rs"]
mod adversarial;

fn median(mut runs: Vec<f64>) -> f64 {
    runs.sort_by(f64::total_cmp);
    runs[runs.len() / 2]
}

fn main() {
    const RUNS: usize = 5;
    println!("| map | vertices | RON | parse (s) | validate (s) | verdict |");
    println!("|---|---|---|---|---|---|");
    for case in adversarial::all() {
        let spec = case.spec;
        let vertices = spec.boundary.len()
            + spec.obstacles.iter().map(|o| o.vertex_count()).sum::<usize>()
            + spec.moving_obstacles.iter().map(|m| m.path.len()).sum::<usize>();
        let text = ron::ser::to_string(&spec).expect("a spec serialises");
        let parse = median(
            (0..RUNS)
                .map(|_| {
                    let t = Instant::now();
                    let parsed: MapSpec = ron::from_str(&text).expect("its own RON parses");
                    std::hint::black_box(parsed);
                    t.elapsed().as_secs_f64()
                })
                .collect(),
        );
        let mut verdict = String::new();
        let validate = median(
            (0..RUNS)
                .map(|_| {
                    let spec = spec.clone();
                    let t = Instant::now();
                    let result = Map::from_spec(spec, "hostile.ron");
                    let elapsed = t.elapsed().as_secs_f64();
                    verdict = match result {
                        Ok(_) => "valid".into(),
                        Err(e) => e.to_string().replace("hostile.ron: ", "").chars().take(90).collect(),
                    };
                    elapsed
                })
                .collect(),
        );
        println!("| `{}` | {vertices} | {:.1} MB | {parse:.3} | {validate:.3} | {verdict} |", case.name, text.len() as f64 / 1e6);
    }
}
