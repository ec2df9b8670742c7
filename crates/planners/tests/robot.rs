//! The planners take the robot from the map (navsim's `RobotConfig` with the map's `robot:`
//! overrides): the grid is inflated for its radius, the DWA and the random agent use its speed
//! limits and the env's control period. For the default robot every derived value is exactly
//! what the hard-coded one was.

use navsim::{Action, Env, EnvConfig, Map, Outcome, RobotConfig, Vec2};
use planners::{run_episode, Agent, Cell, Dwa, DwaConfig, Error, Expert, ExpertConfig, RandomAgent, RandomAgentConfig};

/// A 14 m × 3 m open corridor with one pillar, for a robot with a 0.25 m radius and 1.0 m/s.
const BIG_FAST_ROBOT: &str = r#"(
    name: "corridor",
    description: "open corridor, big fast robot",
    boundary: [(0.0, 0.0), (14.0, 0.0), (14.0, 3.0), (0.0, 3.0)],
    obstacles: [Circle(center: (12.5, 2.4), radius: 0.2)],
    task: Fixed(start: (x: 1.0, y: 1.5, heading_deg: 0.0), goal: (x: 11.0, y: 1.5)),
    robot: (max_linear: 1.0, radius: 0.25),
)"#;

fn corridor(robot: bool) -> Map {
    let text = if robot { BIG_FAST_ROBOT.to_string() } else { BIG_FAST_ROBOT.replace("robot: (max_linear: 1.0, radius: 0.25),", "") };
    Map::from_ron_str(&text, "corridor.ron").unwrap()
}

#[test]
fn the_map_sets_the_robot() {
    let config = EnvConfig::for_map(&corridor(true));
    assert_eq!((config.robot.radius, config.robot.max_linear, config.robot.max_angular), (0.25, 1.0, 0.5));
    assert_eq!(EnvConfig::for_map(&corridor(false)).robot, RobotConfig::default());
}

#[test]
fn the_expert_plans_for_the_maps_robot_disc() {
    let map = corridor(true);
    let expert = Expert::for_map(&map, ExpertConfig::default()).unwrap();
    assert_eq!(expert.inflation(), 0.25 + ExpertConfig::default().grid.margin);
    let default_robot = Expert::for_map(&corridor(false), ExpertConfig::default()).unwrap();
    assert_eq!(default_robot.inflation(), 0.15 + 0.15);
    // Every free cell keeps 0.25 m + margin from every surface, and the band between the
    // default robot's inflation and the big robot's is occupied: the plan is for a 0.25 m disc.
    let geometry = map.static_geometry();
    let (grid, small) = (expert.grid(), default_robot.grid());
    let mut band = 0;
    for y in 0..grid.height() {
        for x in 0..grid.width() {
            let c = Cell::new(x, y);
            let clearance = geometry.clearance(grid.cell_center(c));
            if !grid.is_occupied(c) {
                assert!(clearance >= expert.inflation() - 1e-4, "{c:?}: {clearance}");
            }
            if (0.31..0.39).contains(&clearance) {
                assert!(grid.is_occupied(c) && !small.is_occupied(c), "{c:?}: {clearance}");
                band += 1;
            }
        }
    }
    assert!(band > 100, "only {band} cells in the band");
    // A start 0.35 m from the wall is fine for the 0.15 m robot, blocked for the 0.25 m one.
    let (start, goal) = (Vec2::new(1.0, 0.35), Vec2::new(11.0, 1.5));
    let mut big = expert;
    assert!(matches!(big.plan_episode(start, goal), Err(Error::StartBlocked { .. })));
    let mut small = default_robot;
    small.plan_episode(start, goal).unwrap();
}

/// The DWA alone driving the corridor's straight open run towards the goal, 10 m ahead: the
/// largest linear speed it commands, and the outcome.
fn dwa_top_speed(map: Map) -> (f32, Outcome) {
    let mut env = Env::for_map(map).unwrap();
    env.reset(Some(0)).unwrap();
    let dwa = Dwa::new(DwaConfig::default(), env.config()).unwrap();
    let mut last = Action::default();
    let mut top = 0.0f32;
    loop {
        let clearance = |p: Vec2, _tau: f32| env.geometry().distance(p);
        let choice = dwa.choose(env.pose(), last, env.goal(), &clearance).expect("an open corridor has admissible commands");
        top = top.max(choice.action.v);
        let step = env.step(choice.action).unwrap();
        assert_eq!(step.info.applied_action, choice.action, "navsim clipped a DWA command: the limits are not the robot's");
        last = choice.action;
        if step.outcome.is_done() {
            return (top, step.outcome);
        }
    }
}

#[test]
fn the_dwa_drives_at_the_maps_top_speed() {
    let (fast, outcome) = dwa_top_speed(corridor(true));
    assert_eq!(outcome, Outcome::Arrived);
    assert_eq!(fast, 1.0, "the 1.0 m/s robot must reach 1.0 m/s on a 10 m straight run");
    let (default, outcome) = dwa_top_speed(corridor(false));
    assert_eq!(outcome, Outcome::Arrived);
    assert_eq!(default, 0.8);
    let expert = Expert::for_map(&corridor(true), ExpertConfig::default()).unwrap();
    assert_eq!((expert.dwa().max_v(), expert.dwa().max_w(), expert.dwa().dt()), (1.0, 0.5, 0.5));
    // Contact at 0.25 m comes before the laser's 0.2 m rule.
    assert_eq!(expert.dwa().collision_distance(), 0.25);
    // The expert drives the big robot down the corridor too. Its cruising speed is set by its
    // look-ahead point (1 m ahead over a 1.5 s horizon: about 0.67 m/s for either robot).
    let mut expert = expert;
    let mut env = Env::for_map(corridor(true)).unwrap();
    env.reset(Some(0)).unwrap();
    assert_eq!(run_episode(&mut expert, &mut env).unwrap().outcome, Outcome::Arrived);
}

#[test]
fn the_random_agent_uses_the_envs_limits() {
    let mut env = Env::for_map(corridor(true)).unwrap();
    env.reset(Some(0)).unwrap();
    let uniform = RandomAgentConfig { mode: planners::RandomMode::Uniform, ..RandomAgentConfig::default() };
    // Built for the default robot, it takes the env's robot when the episode begins.
    let mut agent = RandomAgent::new(uniform, &RobotConfig::default(), 3).unwrap();
    assert_eq!(agent.limits(), (0.8, 0.5));
    agent.begin(&env).unwrap();
    assert_eq!(agent.limits(), (1.0, 0.5));
    let top = (0..2000).map(|_| agent.next_action().v).fold(0.0f32, f32::max);
    assert!(top > 0.99 && top <= 1.0, "{top}");
    let bad = RobotConfig { max_linear: f32::NAN, ..RobotConfig::default() };
    let err = RandomAgent::new(RandomAgentConfig::default(), &bad, 0).unwrap_err();
    assert!(matches!(err, Error::InvalidConfig { field: "robot.max_linear", .. }), "{err}");
}

#[test]
fn an_expert_refuses_an_env_with_another_robot() {
    let mut expert = Expert::for_map(&corridor(false), ExpertConfig::default()).unwrap();
    let mut env = Env::for_map(corridor(true)).unwrap();
    env.reset(Some(0)).unwrap();
    let err = run_episode(&mut expert, &mut env).unwrap_err();
    assert!(matches!(err, Error::RobotMismatch { .. }), "{err}");
    let msg = err.to_string();
    assert!(msg.contains("radius 0.15 m") && msg.contains("radius 0.25 m"), "{msg}");
}

#[test]
fn a_robot_the_dwa_cannot_follow_is_an_error() {
    let slow = EnvConfig { robot: RobotConfig { max_linear: 0.0, ..RobotConfig::default() }, ..EnvConfig::default() };
    let err = Dwa::new(DwaConfig::default(), &slow).unwrap_err();
    assert!(matches!(err, Error::InvalidConfig { field: "robot.max_linear", .. }), "{err}");
    // A robot so large that the DWA's collision distance reaches the grid inflation.
    let mut config = ExpertConfig::default();
    config.grid.margin = 0.02;
    let err = Expert::for_map(&corridor(true), config).unwrap_err();
    assert!(matches!(err, Error::InvalidConfig { field: "expert.dwa.safety_margin", .. }), "{err}");
}

/// For navsim's default robot the derived limits are bit for bit the constants the planners
/// had before they were derived: DWA window ±1.2 m/s² · 0.5 s and ±2 rad/s² · 0.5 s inside
/// [0, 0.8] × [−0.5, 0.5], the escape window ±max(1.2, 0.8 / 0.5) · 0.5, heading after 0.5 s,
/// collision distance 0.2 m, grid inflation 0.15 + 0.15.
#[test]
fn the_default_robot_gives_the_former_constants() {
    let env = EnvConfig::default();
    let dwa = Dwa::new(DwaConfig::default(), &env).unwrap();
    let escape = Dwa::new(DwaConfig { v_window_fraction: 1.0, ..DwaConfig::default() }, &env).unwrap();
    let former = |v0: f32, w0: f32, acc_v: f32| {
        let (v0, w0) = (v0.clamp(0.0, 0.8), w0.clamp(-0.5, 0.5));
        (((v0 - acc_v * 0.5).max(0.0), (v0 + acc_v * 0.5).min(0.8)), ((w0 - 2.0 * 0.5).max(-0.5), (w0 + 2.0 * 0.5).min(0.5)))
    };
    for i in 0..=200 {
        for j in 0..=20 {
            let a = Action::new(-0.1 + i as f32 * 0.005, -0.6 + j as f32 * 0.06);
            let bits = |((a, b), (c, d)): ((f32, f32), (f32, f32))| [a.to_bits(), b.to_bits(), c.to_bits(), d.to_bits()];
            assert_eq!(bits(dwa.window(a)), bits(former(a.v, a.w, 1.2)), "{a:?}");
            assert_eq!(bits(escape.window(a)), bits(former(a.v, a.w, 1.2f32.max(0.8 / 0.5))), "{a:?}");
        }
    }
    assert_eq!(DwaConfig::default().heading_periods * env.dt, 0.5);
    assert_eq!((dwa.max_v(), dwa.max_w(), dwa.dt(), dwa.collision_distance()), (0.8, 0.5, 0.5, 0.2));
    assert_eq!(planners::GridConfig::default().inflation(&env.robot).to_bits(), (0.15f32 + 0.15f32).to_bits());
    // The random agent clips to the same limits as before.
    let mut agent = RandomAgent::new(RandomAgentConfig::default(), &env.robot, 1).unwrap();
    assert_eq!(agent.limits(), (0.8, 0.5));
    for _ in 0..500 {
        let a = agent.next_action();
        assert!((0.0..=0.8).contains(&a.v) && (-0.5..=0.5).contains(&a.w), "{a:?}");
    }
}
