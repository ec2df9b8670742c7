//! A* against the `pathfinding` crate on random grids, and the planner's error cases.

use navsim::Vec2;
use planners::astar::neighbours;
use planners::{astar, plan, Cell, Error, OccupancyGrid, PlanConfig};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// A total-ordered f64 cost for `pathfinding::astar` (which needs `Ord + Zero`).
#[derive(Clone, Copy, Debug, PartialEq)]
struct Cost(f64);
impl Eq for Cost {}
impl PartialOrd for Cost {
    fn partial_cmp(&self, o: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(o))
    }
}
impl Ord for Cost {
    fn cmp(&self, o: &Self) -> std::cmp::Ordering {
        self.0.total_cmp(&o.0)
    }
}
impl std::ops::Add for Cost {
    type Output = Cost;
    fn add(self, o: Cost) -> Cost {
        Cost(self.0 + o.0)
    }
}
impl pathfinding::num_traits::Zero for Cost {
    fn zero() -> Cost {
        Cost(0.0)
    }
    fn is_zero(&self) -> bool {
        self.0 == 0.0
    }
}

fn random_grid(rng: &mut ChaCha8Rng) -> OccupancyGrid {
    let (w, h) = (rng.random_range(2..40), rng.random_range(2..40));
    let density = rng.random_range(0.0..0.45);
    let cells = (0..w * h).map(|_| rng.random::<f64>() < density).collect();
    OccupancyGrid::from_cells(w, h, 0.05, Vec2::new(-1.0, 2.0), cells).unwrap()
}

fn random_free(grid: &OccupancyGrid, rng: &mut ChaCha8Rng) -> Option<Cell> {
    let free: Vec<Cell> =
        (0..grid.height()).flat_map(|y| (0..grid.width()).map(move |x| Cell::new(x, y))).filter(|&c| !grid.is_occupied(c)).collect();
    (!free.is_empty()).then(|| free[rng.random_range(0..free.len())])
}

#[test]
fn astar_matches_pathfinding_on_random_grids() {
    let mut rng = ChaCha8Rng::seed_from_u64(42);
    let (mut compared, mut reachable) = (0, 0);
    while compared < 1500 {
        let grid = random_grid(&mut rng);
        let (Some(s), Some(g)) = (random_free(&grid, &mut rng), random_free(&grid, &mut rng)) else { continue };
        compared += 1;
        // The reference explores the same move set (8-connected, no corner cutting) with a zero
        // heuristic: Dijkstra, so its cost is optimal whatever our heuristic does.
        let reference = pathfinding::directed::astar::astar(
            &s,
            |&c| neighbours(&grid, c).map(|(n, k)| (n, Cost(k))).collect::<Vec<_>>(),
            |_| Cost(0.0),
            |&c| c == g,
        );
        match (astar(&grid, s, g), reference) {
            (Ok(path), Some((ref_cells, Cost(ref_cost)))) => {
                reachable += 1;
                assert!((path.cost - ref_cost).abs() < 1e-9, "cost {} vs reference {ref_cost} on {s:?} -> {g:?}", path.cost);
                assert_eq!(path.cells.first(), Some(&s));
                assert_eq!(path.cells.last(), Some(&g));
                assert_eq!(ref_cells.first(), Some(&s));
                // Every cell free, every move a legal one, and the moves add up to the cost.
                let mut total = 0.0;
                for w in path.cells.windows(2) {
                    assert!(!grid.is_occupied(w[0]) && !grid.is_occupied(w[1]));
                    let step = neighbours(&grid, w[0]).find(|(n, _)| *n == w[1]);
                    let (_, k) = step.unwrap_or_else(|| panic!("illegal move {:?} -> {:?}", w[0], w[1]));
                    total += k;
                }
                assert!((total - path.cost).abs() < 1e-9);
            }
            (Err(Error::Unreachable { .. }), None) => {}
            (ours, theirs) => panic!("disagreement on {s:?} -> {g:?}: ours {ours:?}, reference {theirs:?}"),
        }
    }
    assert!(reachable > 500, "too few reachable pairs ({reachable}) to be a meaningful test");
}

#[test]
fn pruned_paths_stay_in_free_cells() {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let mut checked = 0;
    while checked < 300 {
        let grid = random_grid(&mut rng);
        let (Some(s), Some(g)) = (random_free(&grid, &mut rng), random_free(&grid, &mut rng)) else { continue };
        let (a, b) = (grid.cell_center(s), grid.cell_center(g));
        let Ok(path) = plan(&grid, a, b, &PlanConfig { line_of_sight: true }) else { continue };
        checked += 1;
        let full = plan(&grid, a, b, &PlanConfig { line_of_sight: false }).unwrap();
        assert!(path.waypoints.len() <= full.waypoints.len());
        assert!(path.length <= full.length + 1e-3, "pruning made the path longer");
        // Dense samples of every segment land in free cells.
        for w in path.waypoints.windows(2) {
            for i in 0..=200 {
                let p = w[0] + (w[1] - w[0]) * (i as f32 / 200.0);
                let c = grid.world_to_cell(p).expect("inside the grid");
                assert!(!grid.is_occupied(c), "segment {:?} -> {:?} touches occupied {c:?}", w[0], w[1]);
            }
        }
    }
}

#[test]
fn blocked_and_unreachable_tasks_are_errors() {
    // A wall across the middle column splits the grid.
    let (w, h) = (9, 5);
    let cells = (0..w * h).map(|i| i % w == 4).collect();
    let grid = OccupancyGrid::from_cells(w, h, 1.0, Vec2::new(0.0, 0.0), cells).unwrap();
    let cfg = PlanConfig::default();
    assert!(matches!(plan(&grid, Vec2::new(1.5, 1.5), Vec2::new(7.5, 1.5), &cfg), Err(Error::Unreachable { .. })));
    assert!(matches!(plan(&grid, Vec2::new(4.5, 1.5), Vec2::new(1.5, 1.5), &cfg), Err(Error::StartBlocked { .. })));
    assert!(matches!(plan(&grid, Vec2::new(1.5, 1.5), Vec2::new(4.5, 2.5), &cfg), Err(Error::GoalBlocked { .. })));
    assert!(matches!(plan(&grid, Vec2::new(-1.0, 1.5), Vec2::new(1.5, 1.5), &cfg), Err(Error::OutOfGrid { what: "start", .. })));
    assert!(matches!(plan(&grid, Vec2::new(1.5, 1.5), Vec2::new(f32::NAN, 1.5), &cfg), Err(Error::OutOfGrid { what: "goal", .. })));
    let ok = plan(&grid, Vec2::new(0.5, 0.5), Vec2::new(3.5, 4.5), &cfg).unwrap();
    assert_eq!(ok.waypoints.len(), 2, "an open line needs no intermediate waypoint");
    let msg = plan(&grid, Vec2::new(1.5, 1.5), Vec2::new(7.5, 1.5), &cfg).unwrap_err().to_string();
    assert!(msg.contains("unreachable"), "{msg}");
    assert!(OccupancyGrid::from_cells(3, 3, 1.0, Vec2::default(), vec![false; 8]).is_err());
}

#[test]
fn map_grid_is_inflated_and_expert_rejects_blocked_tasks() {
    let map = navsim::builtin::map("pre_map_3").unwrap();
    let config = planners::GridConfig::default();
    let grid = OccupancyGrid::from_map(&map, &config).unwrap();
    assert_eq!((grid.width(), grid.height()), (160, 100));
    // Every free cell centre keeps the inflation clearance; cells right next to a wall are occupied.
    let geometry = map.static_geometry();
    for y in 0..grid.height() {
        for x in 0..grid.width() {
            let c = Cell::new(x, y);
            if !grid.is_occupied(c) {
                assert!(geometry.clearance(grid.cell_center(c)) >= config.inflation(&navsim::EnvConfig::for_map(&map).robot) - 1e-4);
            }
        }
    }
    assert!(grid.is_occupied(grid.world_to_cell(Vec2::new(2.95, 1.0)).unwrap()));
    let mut expert = planners::Expert::for_map(&map, planners::ExpertConfig::default()).unwrap();
    let near_wall = expert.plan_episode(Vec2::new(2.9, 1.0), Vec2::new(7.0, 4.0));
    assert!(matches!(near_wall, Err(Error::StartBlocked { .. })), "{near_wall:?}");
    let in_wall = expert.plan_episode(Vec2::new(1.0, 1.0), Vec2::new(2.7, 1.0));
    assert!(matches!(in_wall, Err(Error::GoalBlocked { .. })), "{in_wall:?}");
}

#[test]
fn expert_and_random_agent_are_deterministic() {
    use navsim::{builtin, Env};
    use planners::{run_episode, Expert, ExpertConfig, RandomAgent, RandomAgentConfig};
    let map = builtin::map("pre_map_2").unwrap();
    let mut expert = Expert::for_map(&map, ExpertConfig::default()).unwrap();
    let mut env = Env::for_map(map).unwrap();
    let mut run = |seed| {
        env.reset(Some(seed)).unwrap();
        let e = run_episode(&mut expert, &mut env).unwrap();
        let p = env.pose();
        env.reset(Some(seed)).unwrap();
        let mut random = RandomAgent::new(RandomAgentConfig::default(), &env.config().robot, seed).unwrap();
        let r = run_episode(&mut random, &mut env).unwrap();
        (e, p, r, env.pose())
    };
    let first: Vec<_> = (0..5).map(&mut run).collect();
    let again: Vec<_> = (0..5).map(&mut run).collect();
    assert_eq!(first, again);
    assert!(first.iter().all(|(e, ..)| e.outcome == navsim::Outcome::Arrived), "{first:?}");
}

#[test]
fn inconsistent_expert_config_is_rejected() {
    let mut config = planners::ExpertConfig::default();
    config.dwa.safety_margin = 0.2; // 0.2 + 0.2 ≥ 0.3 inflation: the path would be inadmissible
    let map = navsim::builtin::map("pre_map_1").unwrap();
    let err = planners::Expert::for_map(&map, config).unwrap_err();
    assert!(matches!(err, Error::InvalidConfig { field: "expert.dwa.safety_margin", .. }), "{err}");
    let mut config = planners::ExpertConfig::default();
    config.grid.resolution = 0.0;
    assert!(matches!(planners::Expert::for_map(&map, config), Err(Error::InvalidConfig { field: "grid.resolution", .. })));
    let robot = navsim::RobotConfig::default();
    assert!(planners::RandomAgent::new(planners::RandomAgentConfig { reversion: 2.0, ..Default::default() }, &robot, 0).is_err());
}

#[test]
fn expert_replans_around_an_obstacle_missing_from_its_map() {
    use navsim::map::Obstacle;
    use navsim::{builtin, Env, EnvConfig, Map, Outcome, Pose};
    use planners::{run_episode, Expert, ExpertConfig};
    use std::sync::Arc;
    // The expert plans on an empty 8 m × 5 m room ...
    let mut spec = builtin::map("pre_map_2").unwrap().spec().clone();
    spec.obstacles.clear();
    let known = Map::from_spec(spec.clone(), "empty room").unwrap();
    let mut expert = Expert::for_map(&known, ExpertConfig::default()).unwrap();
    // ... but the room has a wall across the straight route that only the laser sees.
    spec.obstacles.push(Obstacle::Box { center: (4.0, 2.5), half_extents: (0.1, 0.8), rotation_deg: 0.0 });
    let world = Map::from_spec(spec, "room with a wall").unwrap();
    let config = EnvConfig::for_map(&world);
    let mut env = Env::new(Arc::new(world), config).unwrap();
    let (mut arrived, mut replans) = (0, 0);
    for k in 0..10 {
        let y = 2.1 + 0.08 * k as f32;
        env.reset_to(Pose::new(1.5, y, 0.0), Vec2::new(6.5, y)).unwrap();
        let r = run_episode(&mut expert, &mut env).unwrap();
        arrived += (r.outcome == Outcome::Arrived) as usize;
        replans += expert.stats().replans;
    }
    assert!(replans > 0, "the unknown wall must trigger replanning");
    assert!(arrived >= 8, "arrived {arrived}/10");
}
