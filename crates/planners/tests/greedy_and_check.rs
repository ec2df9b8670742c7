//! The greedy goal-seeking controller (it reaches a goal in the open; a U-shaped obstacle facing
//! the start traps it while the A* + DWA expert goes around), and the map design figures built on
//! it: the greedy failure rate, the expert success rate, the reachable free area and the path
//! change between two maps.

use navsim::{Env, EnvConfig, Map, Outcome};
use planners::{check_map, path_change, run_episode, Expert, ExpertConfig, GreedyAgent, GreedyConfig, MapCheckConfig};

const ROOM: &str = r#"(
    name: "room",
    boundary: [(0.0, 0.0), (10.0, 0.0), (10.0, 6.0), (0.0, 6.0)],
    obstacles: [OBSTACLES],
    task: Fixed(start: (x: 1.0, y: 3.0, heading_deg: 0.0), goal: (x: 9.0, y: 3.0)),
)"#;

fn room(obstacles: &str) -> Map {
    Map::from_ron_str(&ROOM.replace("OBSTACLES", obstacles), "room.ron").unwrap()
}

/// A U open toward the start: greedy progress toward the goal leads into it.
const U_TRAP: &str = "Wall(from: (4.0, 1.5), to: (6.0, 1.5), thickness: 0.1), \
                      Wall(from: (6.0, 1.5), to: (6.0, 4.5), thickness: 0.1), \
                      Wall(from: (6.0, 4.5), to: (4.0, 4.5), thickness: 0.1)";

#[test]
fn the_u_trap_room_fails_greedy_passes_the_expert_and_changes_the_path() {
    let config = MapCheckConfig { episodes: 3, ..MapCheckConfig::default() };
    let open = room("");
    let trap = room(U_TRAP);
    let open_check = check_map(&open, &EnvConfig::for_map(&open), &config).unwrap();
    let trap_check = check_map(&trap, &EnvConfig::for_map(&trap), &config).unwrap();
    assert_eq!((open_check.greedy_failure_rate(), open_check.expert.success_rate()), (0.0, 1.0));
    assert_eq!((trap_check.greedy_failure_rate(), trap_check.expert.success_rate()), (1.0, 1.0));
    assert_eq!(trap_check.greedy.total(), 3);
    // The open room's reachable area is the room less the inflated band along its walls.
    let inflation = 0.15 + 0.15;
    let expected = (10.0 - 2.0 * inflation) * (6.0 - 2.0 * inflation);
    assert!((open_check.free_area - expected).abs() / expected < 0.03, "{} vs {expected}", open_check.free_area);
    assert!(trap_check.free_area < open_check.free_area);
    // The straight path bends around the U: it deviates by more than the U's half-height.
    let change = path_change(&open_check.reference_path, &trap_check.reference_path);
    assert!(change.max_deviation > 1.5 && change.length_ratio > 1.05, "{change:?}");
}

#[test]
fn zero_episodes_is_an_error_naming_the_field() {
    let open = room("");
    let err = check_map(&open, &EnvConfig::for_map(&open), &MapCheckConfig { episodes: 0, ..MapCheckConfig::default() }).unwrap_err();
    assert!(err.to_string().contains("check.episodes"), "{err}");
}

fn outcome(obstacles: &str, expert: bool) -> Outcome {
    let map = room(obstacles);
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
fn bad_greedy_configs_name_the_field() {
    let err = GreedyAgent::new(GreedyConfig { cruise_fraction: 1.5, ..GreedyConfig::default() }).unwrap_err();
    assert!(err.to_string().contains("greedy.cruise_fraction"), "{err}");
    let err = GreedyAgent::new(GreedyConfig { avoid_range: f32::NAN, ..GreedyConfig::default() }).unwrap_err();
    assert!(err.to_string().contains("greedy.avoid_range"), "{err}");
}
