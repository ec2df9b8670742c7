//! The planners on a ROS map_server map: the grid built from the image cells equals the one
//! rasterised from the map's boxes, and the A* + DWA expert solves the sample office task.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use navsim::map_server::{self, MapServerMap};
use navsim::{Env, EnvConfig, Outcome};
use planners::{run_episode, Agent, Cell, Expert, ExpertConfig, GridConfig, OccupancyGrid};

fn assets() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets/map_server")
}

fn office(yaml: &str) -> MapServerMap {
    map_server::load_full(assets().join(yaml), assets().join("office.task.ron")).unwrap()
}

#[test]
fn image_grid_equals_the_rasterised_map() {
    let loaded = office("office.yaml");
    let config = GridConfig::default();
    let robot = EnvConfig::for_map(&loaded.map).robot;
    let from_image = OccupancyGrid::from_map_server(&loaded.occupancy, &robot, &config).unwrap();
    let from_map = OccupancyGrid::from_map(&loaded.map, &config).unwrap();
    assert_eq!((from_image.width(), from_image.height()), (160, 160));
    assert_eq!((from_map.width(), from_map.height(), from_map.origin()), (160, 160, from_image.origin()));
    assert_eq!(from_image.resolution(), from_map.resolution());
    let mismatches: Vec<(usize, usize)> = (0..160)
        .flat_map(|y| (0..160).map(move |x| (x, y)))
        .filter(|&(x, y)| from_image.is_occupied(Cell::new(x, y)) != from_map.is_occupied(Cell::new(x, y)))
        .collect();
    assert!(mismatches.is_empty(), "{} cells differ, e.g. {:?}", mismatches.len(), &mismatches[..mismatches.len().min(5)]);
    // Every blocked image cell is occupied, and inflation closes a band of 0.3 m around it.
    let blocked = loaded.occupancy.cells().iter().filter(|c| c.is_blocked()).count();
    let occupied = from_image.cells().iter().filter(|&&o| o).count();
    assert!(occupied > blocked + 5000, "{occupied} occupied cells for {blocked} blocked ones");
    for y in 0..160 {
        for x in 0..160 {
            let c = Cell::new(x, y);
            if loaded.occupancy.is_blocked(x, y) {
                assert!(from_image.is_occupied(c));
                continue;
            }
            let p = from_image.cell_center(c);
            let (a, b) = (from_image.static_clearance(p).unwrap(), from_map.static_clearance(p).unwrap());
            assert!((a - b).abs() < 1e-4, "({x}, {y}): {a} vs {b}");
        }
    }
    // The resolution of the config is not used; the inflation is.
    let coarse = GridConfig { resolution: 0.2, margin: 0.0 };
    let thin = OccupancyGrid::from_map_server(&loaded.occupancy, &robot, &coarse).unwrap();
    assert_eq!(thin.resolution(), 0.05);
    assert!(thin.cells().iter().filter(|&&o| o).count() < occupied);
    assert!(OccupancyGrid::from_map_server(&loaded.occupancy, &robot, &GridConfig { margin: -1.0, ..GridConfig::default() }).is_err());
}

#[test]
fn the_expert_solves_the_office_task() {
    for yaml in ["office.yaml", "office_png.yaml"] {
        let loaded = office(yaml);
        let config = ExpertConfig::default();
        let env_config = EnvConfig::for_map(&loaded.map);
        let grid = Arc::new(OccupancyGrid::from_map_server(&loaded.occupancy, &env_config.robot, &config.grid).unwrap());
        let mut expert = Expert::new(grid, config, &env_config).unwrap();
        let mut env = Env::for_map(loaded.map.clone()).unwrap();
        env.reset(Some(0)).unwrap();
        // The route goes round through three doors: far longer than the straight line.
        let straight = env.start().position().distance(env.goal());
        expert.plan_episode(env.start().position(), env.goal()).unwrap();
        let planned: f32 = expert.path().windows(2).map(|w| w[0].distance(w[1])).sum();
        assert!(planned > 1.8 * straight, "planned {planned} m for {straight} m straight");
        let result = run_episode(&mut expert, &mut env).unwrap();
        println!("{yaml}: {:?} after {} steps, {:?}, planned {planned:.2} m", result.outcome, result.steps, expert.stats());
        assert_eq!(result.outcome, Outcome::Arrived, "{yaml}: {result:?}");
        // Driven step by step: the robot covers about the planned length.
        env.reset(Some(0)).unwrap();
        expert.begin(&env).unwrap();
        let mut driven = 0.0;
        loop {
            let before = env.pose().position();
            let action = expert.act(&env).unwrap();
            let step = env.step(action).unwrap();
            driven += before.distance(step.info.pose.position());
            if step.outcome.is_done() {
                assert_eq!(step.outcome, Outcome::Arrived);
                break;
            }
        }
        assert!(driven > 0.8 * (planned - 0.5), "drove {driven} m of a {planned} m plan");
    }
}

#[test]
fn the_expert_solves_random_office_tasks() {
    let loaded = office("office.yaml");
    let mut spec = loaded.map.spec().clone();
    spec.task = navsim::map::TaskSpec::Random { min_distance: 3.0, clearance: 0.4 };
    let map = navsim::Map::from_spec(spec, "office random").unwrap();
    let config = ExpertConfig::default();
    let env_config = EnvConfig::for_map(&map);
    let grid = Arc::new(OccupancyGrid::from_map_server(&loaded.occupancy, &env_config.robot, &config.grid).unwrap());
    let mut expert = Expert::new(grid, config, &env_config).unwrap();
    let mut env = Env::for_map(map).unwrap();
    let mut arrived = 0;
    for seed in 0..20 {
        env.reset(Some(seed)).unwrap();
        if run_episode(&mut expert, &mut env).unwrap().outcome == Outcome::Arrived {
            arrived += 1;
        }
    }
    println!("random office tasks: {arrived}/20 arrived");
    assert!(arrived >= 17, "{arrived}/20");
}
