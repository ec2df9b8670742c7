//! Conversions between the Pre-data set, the simulator and the potential networks' inputs.

use std::sync::Arc;

use mnreward::{Dataset, Trajectory};
use navsim::{Env, EnvConfig, Outcome};
use planners::{Agent, Expert, ExpertConfig};

use crate::dataset::PreDataset;
use crate::error::{Error, Result};
use crate::experiment::load_map;
use crate::trainer::mn_trajectory;

/// The Pre-data set as the matching network's trajectories: every observation `s_0 … s_T`,
/// the final one included, exactly as the trainer adds the agent's own episodes to L′.
pub fn to_mn_dataset(data: &PreDataset) -> Dataset {
    let trajectories = data
        .trajectories
        .iter()
        .map(|t| {
            let (scans, extras, len) = t.features(true);
            Trajectory { scans, extras, len, success: t.success(), map: t.meta.map.clone() }
        })
        .collect();
    Dataset::new(trajectories)
}

/// Up to `count` successful A* + DWA expert episodes on a map (reset seeds `seed`, `seed + 1`, …;
/// at most `20 × count` attempts), as labelled trajectories: the "positive samples provided
/// manually" that the paper gives CAML on a new map.
pub fn expert_demonstrations(map: &str, count: usize, seed: u64) -> Result<Vec<Trajectory>> {
    if count == 0 {
        return Ok(Vec::new());
    }
    let map = Arc::new(load_map(map)?);
    let config = EnvConfig::for_map(&map);
    let beams = config.laser.beams;
    let mut env = Env::new(map.clone(), config)?;
    let mut expert = Expert::for_map(&map, ExpertConfig::default())?;
    let mut out = Vec::with_capacity(count);
    for attempt in 0..(20 * count as u64) {
        let mut flats = vec![env.reset(Some(seed.wrapping_add(attempt)))?.to_flat()];
        expert.begin(&env)?;
        let outcome = loop {
            let step = env.step(expert.act(&env)?)?;
            flats.push(step.observation.to_flat());
            if step.outcome != Outcome::Running {
                break step.outcome;
            }
        };
        if outcome == Outcome::Arrived {
            out.push(mn_trajectory(&flats, beams, true, map.name()));
            if out.len() == count {
                return Ok(out);
            }
        }
    }
    Err(Error::Config {
        file: map.origin().to_string(),
        message: format!("the expert succeeded only {} times in {} attempts; {count} demonstrations were asked for", out.len(), 20 * count),
    })
}
