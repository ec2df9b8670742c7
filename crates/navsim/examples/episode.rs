//! Drives one episode with a simple reactive controller (steer to the goal, veer away from the
//! nearest laser return) and writes a PNG of the path and an animated GIF of the episode.
//!
//! ```text
//! cargo run --release -p navsim --example episode -- [MAP] [SEED] [OUT_DIR]
//! cargo run --release -p navsim --example episode -- dynamic_map 0 results/episode
//! ```

use navsim::render::{episode_gif, Frame, MapFigure};
use navsim::{builtin, Action, Env, Observation, Outcome};

/// Goal seeking plus a repulsive turn from close returns on either side.
fn reactive(obs: &Observation, angles: &[f32]) -> Action {
    let mut turn = obs.goal_bearing.clamp(-0.5, 0.5);
    let mut front = f32::INFINITY;
    for (&r, &a) in obs.scan.iter().zip(angles) {
        if a.abs() < 0.6 {
            front = front.min(r);
        }
        if r < 0.8 && a.abs() < 1.6 {
            turn -= a.signum() * (0.8 - r) * 0.8;
        }
    }
    let v = if front < 0.5 { 0.1 } else { 0.6 };
    Action::new(v, turn.clamp(-0.5, 0.5))
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let name = args.get(1).map(String::as_str).unwrap_or("dynamic_map");
    let seed: u64 = args.get(2).map(|s| s.parse()).transpose()?.unwrap_or(0);
    let out = args.get(3).cloned().unwrap_or_else(|| "results/episode".into());
    let map = builtin::map(name)?;
    let mut env = Env::for_map(map.clone())?;
    let angles = env.laser().angles();
    let mut obs = env.reset(Some(seed))?;
    let mut frames = vec![Frame { pose: env.pose(), scan: obs.scan.clone(), time: 0.0, obstacle_clock: env.obstacle_clock() }];
    let outcome = loop {
        let step = env.step(reactive(&obs, &angles))?;
        frames.push(Frame {
            pose: step.info.pose,
            scan: step.observation.scan.clone(),
            time: step.info.time,
            obstacle_clock: env.obstacle_clock(),
        });
        obs = step.observation;
        if step.outcome != Outcome::Running {
            break step.outcome;
        }
    };
    println!("map {name}, seed {seed}: {outcome:?} after {} steps ({:.1} s simulated)", frames.len() - 1, env.time());
    let poses: Vec<_> = frames.iter().map(|f| f.pose).collect();
    MapFigure::new(&map)
        .title(format!("{name}, seed {seed}: {outcome:?}"))
        .start(env.start())
        .goal(env.goal())
        .trajectory(&poses, "reactive controller")
        .movers_at(Some(env.obstacle_clock()))
        .save(format!("{out}/{name}.png"))?;
    episode_gif(format!("{out}/{name}.gif"), &map, &env.config().laser, &frames, 100, &format!("{name}, seed {seed}"))?;
    println!("wrote {out}/{name}.png and {out}/{name}.gif");
    Ok(())
}
