//! The built-in maps: they load, every task is reachable, and the fixed tasks cannot be solved
//! by heading straight for the goal.

use std::collections::VecDeque;
use std::sync::Arc;

use navsim::geometry::{StaticGeometry, Vec2};
use navsim::map::TaskSpec;
use navsim::{builtin, Env, EnvConfig, Map};

/// Free-space grid: a cell is free when a robot disc centred there clears every static obstacle.
struct FreeGrid {
    lo: Vec2,
    cell: f32,
    w: usize,
    h: usize,
    free: Vec<bool>,
}

impl FreeGrid {
    fn new(geometry: &StaticGeometry, map: &Map, radius: f32, cell: f32) -> FreeGrid {
        let (lo, hi) = map.bounds();
        let w = ((hi.x - lo.x) / cell).ceil() as usize;
        let h = ((hi.y - lo.y) / cell).ceil() as usize;
        let mut free = vec![false; w * h];
        for j in 0..h {
            for i in 0..w {
                let p = Vec2::new(lo.x + (i as f32 + 0.5) * cell, lo.y + (j as f32 + 0.5) * cell);
                free[j * w + i] = geometry.clearance(p) > radius;
            }
        }
        FreeGrid { lo, cell, w, h, free }
    }

    fn cell_of(&self, p: Vec2) -> (usize, usize) {
        (((p.x - self.lo.x) / self.cell) as usize, ((p.y - self.lo.y) / self.cell) as usize)
    }

    /// 4-connected breadth-first search.
    fn connected(&self, a: Vec2, b: Vec2) -> bool {
        let (a, b) = (self.cell_of(a), self.cell_of(b));
        if !self.free[a.1 * self.w + a.0] || !self.free[b.1 * self.w + b.0] {
            return false;
        }
        let mut seen = vec![false; self.free.len()];
        let mut queue = VecDeque::from([a]);
        seen[a.1 * self.w + a.0] = true;
        while let Some((i, j)) = queue.pop_front() {
            if (i, j) == b {
                return true;
            }
            let n = [(i.wrapping_sub(1), j), (i + 1, j), (i, j.wrapping_sub(1)), (i, j + 1)];
            for (x, y) in n {
                if x < self.w && y < self.h && self.free[y * self.w + x] && !seen[y * self.w + x] {
                    seen[y * self.w + x] = true;
                    queue.push_back((x, y));
                }
            }
        }
        false
    }
}

#[test]
fn all_fifteen_maps_load_and_round_trip() {
    let maps = builtin::all().unwrap();
    assert_eq!(maps.len(), 15, "ten v1 maps and five v2 maps");
    for (map, name) in maps.iter().zip(builtin::NAMES) {
        assert_eq!(map.name(), *name);
        let again = Map::from_ron_str(&map.to_ron_string(), "round-trip").unwrap();
        assert_eq!(again.spec(), map.spec());
    }
    let t2 = builtin::map("t_map_2").unwrap();
    let (lo, hi) = t2.bounds();
    assert_eq!((hi.x - lo.x, hi.y - lo.y), (10.0, 4.0), "T-MAP 2 is 10 m wide and 4 m high");
    let dynamic = builtin::map("dynamic_map").unwrap();
    assert_eq!(dynamic.spec().moving_obstacles[0].speed, 1.3);
}

#[test]
fn every_task_is_reachable() {
    for map in builtin::all().unwrap() {
        let config = EnvConfig::for_map(&map);
        let radius = config.robot.radius;
        let mut env = Env::new(Arc::new(map.clone()), config).unwrap();
        let grid = FreeGrid::new(env.geometry(), &map, radius + 0.02, 0.05);
        let tasks = match map.task() {
            TaskSpec::Fixed { .. } => 1,
            TaskSpec::Random { .. } => 200,
        };
        for seed in 0..tasks {
            env.reset(Some(seed)).unwrap();
            assert!(
                grid.connected(env.start().position(), env.goal()),
                "{}: task of seed {seed} is unreachable ({:?} -> {:?})",
                map.name(),
                env.start(),
                env.goal()
            );
        }
    }
}

#[test]
fn fixed_tasks_block_the_straight_line() {
    for map in builtin::all().unwrap() {
        let TaskSpec::Fixed { start, goal, .. } = map.task() else { continue };
        let radius = EnvConfig::for_map(&map).robot.radius;
        let geometry = map.static_geometry();
        let (a, b) = (Vec2::new(start.x, start.y), Vec2::new(goal.x, goal.y));
        let blocked = (0..=1000).any(|k| {
            let p = a + (b - a) * (k as f32 / 1000.0);
            geometry.clearance(p) < radius
        });
        assert!(blocked, "{}: the straight line from start to goal is free", map.name());
    }
}

#[test]
fn random_tasks_respect_distance_and_clearance() {
    for name in builtin::PRE_MAPS {
        let map = builtin::map(name).unwrap();
        let TaskSpec::Random { min_distance, clearance } = map.task().clone() else { panic!("{name} has a fixed task") };
        let mut env = Env::for_map(map).unwrap();
        for seed in 0..100 {
            env.reset(Some(seed)).unwrap();
            assert!(env.start().position().distance(env.goal()) >= min_distance);
            assert!(env.geometry().clearance(env.start().position()) >= clearance);
            assert!(env.geometry().clearance(env.goal()) >= clearance);
        }
    }
}
