//! Generates the maps of seeds `0..N` (default 20) at every difficulty and prints the figures
//! of the crate README: greedy failure rate, path ratio, attempts and generation time.
//!
//! `cargo run --release -p mapgen --example difficulty_stats -- [N]`

use std::time::Instant;

use mapgen::{generate, Difficulty};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let seeds: u64 = std::env::args().nth(1).map(|s| s.parse()).transpose()?.unwrap_or(20);
    println!("| difficulty | knobs | greedy failure | shortest / straight (mean, max) | expert path / straight | attempts (mean, max) | time per map (mean, max) |");
    println!("|---|---|---|---|---|---|---|");
    for difficulty in Difficulty::ALL {
        // `MAPGEN_KNOBS_<LEVEL>=(…)` tries other knobs for a level (for tuning the presets).
        let knobs = match std::env::var(format!("MAPGEN_KNOBS_{}", difficulty.name().to_uppercase())) {
            Ok(text) => ron::from_str(&text)?,
            Err(_) => difficulty.knobs(),
        };
        let (mut failures, mut episodes) = (0, 0);
        let (mut ratios, mut expert, mut attempts, mut times) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
        for seed in 0..seeds {
            let t = Instant::now();
            let g = generate(seed, &knobs, &format!("{}_{seed}", difficulty.name()))?;
            times.push(t.elapsed().as_secs_f64());
            failures += g.stats.greedy_failures;
            episodes += g.stats.greedy_episodes;
            ratios.push(f64::from(g.stats.shortest_path / g.stats.straight_distance));
            expert.push(f64::from(g.stats.expert_path / g.stats.straight_distance));
            attempts.push(f64::from(g.attempts));
            if std::env::var_os("MAPGEN_VERBOSE").is_some() {
                eprintln!("{} {seed}: {:?} attempts {} — {}", difficulty.name(), g.stats, g.attempts, g.map.spec().description);
            }
        }
        let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
        let max = |v: &[f64]| v.iter().copied().fold(f64::MIN, f64::max);
        println!(
            "| {} | `{}` | {failures}/{episodes} = {:.0} % | {:.3}, {:.3} | {:.3} | {:.1}, {} | {:.0} ms, {:.0} ms |",
            difficulty.name(),
            knobs.to_ron(),
            100.0 * failures as f64 / episodes as f64,
            mean(&ratios),
            max(&ratios),
            mean(&expert),
            mean(&attempts),
            max(&attempts),
            1e3 * mean(&times),
            1e3 * max(&times),
        );
    }
    Ok(())
}
