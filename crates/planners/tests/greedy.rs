//! The greedy goal-seeking controller: it reaches a goal in the open, and a U-shaped obstacle
//! facing the start traps it while the A* + DWA expert goes around.

use navsim::{Env, Map, Outcome};
use planners::{run_episode, Expert, ExpertConfig, GreedyAgent, GreedyConfig};

const ROOM: &str = r#"(
    name: "room",
    boundary: [(0.0, 0.0), (10.0, 0.0), (10.0, 6.0), (0.0, 6.0)],
    obstacles: [OBSTACLES],
    task: Fixed(start: (x: 1.0, y: 3.0, heading_deg: 0.0), goal: (x: 9.0, y: 3.0)),
)"#;

/// A U open toward the start: greedy progress toward the goal leads into it.
const U_TRAP: &str = "Wall(from: (4.0, 1.5), to: (6.0, 1.5), thickness: 0.1), \
                      Wall(from: (6.0, 1.5), to: (6.0, 4.5), thickness: 0.1), \
                      Wall(from: (6.0, 4.5), to: (4.0, 4.5), thickness: 0.1)";

fn outcome(obstacles: &str, expert: bool) -> Outcome {
    let map = Map::from_ron_str(&ROOM.replace("OBSTACLES", obstacles), "room.ron").unwrap();
    let mut env = Env::for_map(map.clone()).unwrap();
    env.reset(Some(0)).unwrap();
    if expert {
        run_episode(&mut Expert::for_map(&map, ExpertConfig::default()).unwrap(), &mut env).unwrap().outcome
    } else {
        run_episode(&mut GreedyAgent::new(GreedyConfig::default()).unwrap(), &mut env).unwrap().outcome
    }
}

#[test]
fn greedy_reaches_an_open_goal() {
    assert_eq!(outcome("", false), Outcome::Arrived);
}

#[test]
fn a_u_facing_the_start_traps_greedy_but_not_the_expert() {
    assert_ne!(outcome(U_TRAP, false), Outcome::Arrived, "greedy progress should lead into the U");
    assert_eq!(outcome(U_TRAP, true), Outcome::Arrived);
}

#[test]
fn bad_configs_name_the_field() {
    let err = GreedyAgent::new(GreedyConfig { cruise_fraction: 1.5, ..GreedyConfig::default() }).unwrap_err();
    assert!(err.to_string().contains("greedy.cruise_fraction"), "{err}");
    let err = GreedyAgent::new(GreedyConfig { avoid_range: f32::NAN, ..GreedyConfig::default() }).unwrap_err();
    assert!(err.to_string().contains("greedy.avoid_range"), "{err}");
}
