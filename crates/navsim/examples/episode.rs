//! Drives one episode with a simple reactive controller (steer to the goal, veer away from the
//! nearest laser return) and writes a PNG of the path and an animated GIF of the episode.
//!
//! ```text
//! cargo run --release -p navsim --example episode -- [MAP] [SEED] [OUT_DIR]
//! cargo run --release -p navsim --example episode -- dynamic_map 0 results/episode
//! ```

use clap::Parser;
use navsim::render::{episode_gif, MapFigure};
use navsim::rollout::{drive_agent, Agent};
use navsim::{builtin, Action, Env};

/// Goal seeking plus a repulsive turn from close returns on either side.
struct Reactive;

impl Agent for Reactive {
    type Error = navsim::Error;

    fn act(&mut self, env: &Env) -> navsim::Result<Action> {
        let obs = env.observation();
        let mut turn = obs.goal_bearing.clamp(-0.5, 0.5);
        let mut front = f32::INFINITY;
        for (&r, &a) in obs.scan.iter().zip(&env.laser().angles()) {
            if a.abs() < 0.6 {
                front = front.min(r);
            }
            if r < 0.8 && a.abs() < 1.6 {
                turn -= a.signum() * (0.8 - r) * 0.8;
            }
        }
        let v = if front < 0.5 { 0.1 } else { 0.6 };
        Ok(Action::new(v, turn.clamp(-0.5, 0.5)))
    }
}

/// `episode [MAP] [SEED] [OUT_DIR]`
#[derive(Parser)]
struct Args {
    /// Built-in map name.
    #[arg(default_value = "dynamic_map")]
    map: String,
    /// Reset seed.
    #[arg(default_value_t = 0)]
    seed: u64,
    /// Output directory.
    #[arg(default_value = "results/episode")]
    out: String,
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let Args { map: name, seed, out } = Args::parse();
    let name = name.as_str();
    let map = builtin::map(name)?;
    let mut env = Env::for_map(map.clone())?;
    env.reset(Some(seed))?;
    let episode = drive_agent(&mut env, &mut Reactive)?;
    let outcome = episode.outcome;
    let frames = episode.frames();
    println!("map {name}, seed {seed}: {outcome:?} after {} steps ({:.1} s simulated)", frames.len() - 1, env.time());
    let poses = &episode.poses;
    MapFigure::new(&map)
        .title(format!("{name}, seed {seed}: {outcome:?}"))
        .start(env.start())
        .goal(env.goal())
        .trajectory(poses, "reactive controller")
        .movers_at(Some(env.obstacle_clock()))
        .save(format!("{out}/{name}.png"))?;
    episode_gif(format!("{out}/{name}.gif"), &map, &env.config().laser, &frames, 100, &format!("{name}, seed {seed}"))?;
    println!("wrote {out}/{name}.png and {out}/{name}.gif");
    Ok(())
}
