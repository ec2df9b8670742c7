//! Property tests of the map parser: arbitrary text and mutated real maps give an `Ok` or an
//! `Err`, never a panic (and a map that validates builds an env that resets and steps); maps
//! built from random valid specs validate and round-trip through `to_ron_string`.
//!
//! A short pass (a few hundred cases, well under a second in release) that runs with the suite;
//! the long search is the `map_ron` fuzz target (`fuzz/README.md`).

use std::sync::Arc;

use navsim::map::{GoalPoint, LaserOverrides, MovingObstacle, MovingShape, Obstacle, PathMode, RobotOverrides, StartPose, TaskSpec};
use navsim::{builtin, Action, Env, EnvConfig, Map, MapSpec};
use proptest::prelude::*;

/// Tokens of the map language, to build text that gets past the lexer.
const TOKENS: &[&str] = &[
    "(",
    ")",
    "[",
    "]",
    ",",
    ":",
    " ",
    "\n",
    "\"",
    "name",
    "boundary",
    "obstacles",
    "moving_obstacles",
    "task",
    "robot",
    "laser",
    "Fixed",
    "Random",
    "Box",
    "Circle",
    "Polygon",
    "Wall",
    "center",
    "radius",
    "half_extents",
    "points",
    "from",
    "to",
    "thickness",
    "start",
    "goal",
    "x",
    "y",
    "clearance",
    "min_distance",
    "beams",
    "fov_deg",
    "range_min",
    "range_max",
    "noise_std",
    "shape",
    "path",
    "speed",
    "mode",
    "Loop",
    "PingPong",
    "phase",
    "random_obstacle_phase",
    "true",
    "Some",
    "None",
    "0.0",
    "1.0",
    "-1.0",
    "5",
    "1e38",
    "-1e38",
    "inf",
    "NaN",
    "0",
    "18446744073709551615",
    "1e-45",
    "//",
    "/*",
    "*/",
];

/// Replacement numbers for mutations: ordinary, extreme and non-finite values.
const NUMBERS: &[&str] = &[
    "0",
    "0.0",
    "-0.0",
    "1",
    "-1.0",
    "0.5",
    "1e-7",
    "1e-45",
    "3.4e38",
    "-3.4e38",
    "1e39",
    "inf",
    "-inf",
    "NaN",
    "4294967295",
    "18446744073709551615",
    "99999999999999999999",
    "1000000",
    "1e6",
    "1000001",
    "100001",
    "0.1",
    "360.0",
    "361",
    "-5",
];

/// Whatever `text` is: an `Ok` map must round-trip and drive an env; nothing may panic.
fn check_text(text: &str) {
    let Ok(map) = Map::from_ron_str(text, "prop.ron") else { return };
    let again = map.to_ron_string();
    let back = Map::from_ron_str(&again, "prop-roundtrip.ron").unwrap_or_else(|e| panic!("re-parse failed: {e}\n{again}"));
    assert_eq!(back.spec(), map.spec());
    let config = EnvConfig::for_map(&map).with_max_steps(5);
    let Ok(mut env) = Env::new(Arc::new(map), config) else { return };
    for k in 0..5 {
        match env.step(Action::new(0.8, if k % 2 == 0 { 0.5 } else { -0.5 })) {
            Ok(s) if s.outcome.is_done() => break,
            Ok(s) => assert!(s.observation.scan.iter().all(|r| r.is_finite())),
            Err(_) => break,
        }
    }
}

#[derive(Debug, Clone)]
enum Mutation {
    Truncate(usize),
    Delete(usize, usize),
    Insert(usize, &'static str),
    ReplaceNumber(usize, String),
    SetByte(usize, u8),
}

fn mutation() -> impl Strategy<Value = Mutation> {
    let number = prop_oneof![prop::sample::select(NUMBERS).prop_map(str::to_string), any::<f32>().prop_map(|x| format!("{x:?}"))];
    prop_oneof![
        1 => any::<usize>().prop_map(Mutation::Truncate),
        1 => (any::<usize>(), 1usize..40).prop_map(|(a, n)| Mutation::Delete(a, n)),
        1 => (any::<usize>(), prop::sample::select(TOKENS)).prop_map(|(a, t)| Mutation::Insert(a, t)),
        4 => (any::<usize>(), number).prop_map(|(k, s)| Mutation::ReplaceNumber(k, s)),
        1 => (any::<usize>(), 0x20u8..0x7f).prop_map(|(a, b)| Mutation::SetByte(a, b)),
    ]
}

/// Byte spans of the numeric literals in `s`.
fn number_spans(s: &[u8]) -> Vec<(usize, usize)> {
    let mut spans = Vec::new();
    let mut i = 0;
    while i < s.len() {
        let starts = s[i].is_ascii_digit() || (s[i] == b'-' && s.get(i + 1).is_some_and(u8::is_ascii_digit));
        if starts && (i == 0 || !(s[i - 1].is_ascii_alphanumeric() || s[i - 1] == b'_')) {
            let mut j = i + 1;
            while j < s.len() && (s[j].is_ascii_digit() || matches!(s[j], b'.' | b'e' | b'E' | b'+' | b'-')) {
                j += 1;
            }
            spans.push((i, j));
            i = j;
        } else {
            i += 1;
        }
    }
    spans
}

fn apply(text: &str, mutations: &[Mutation]) -> String {
    let mut b = text.as_bytes().to_vec();
    for m in mutations {
        let len = b.len().max(1);
        match m {
            Mutation::Truncate(at) => b.truncate(at % len),
            Mutation::Delete(at, n) => {
                let a = at % len;
                let e = (a + n).min(b.len());
                if a < e {
                    b.drain(a..e);
                }
            }
            Mutation::Insert(at, t) => {
                let a = (at % len).min(b.len());
                b.splice(a..a, t.bytes());
            }
            Mutation::ReplaceNumber(k, s) => {
                let spans = number_spans(&b);
                if !spans.is_empty() {
                    let (a, e) = spans[k % spans.len()];
                    b.splice(a..e, s.bytes());
                }
            }
            Mutation::SetByte(at, v) => {
                if !b.is_empty() {
                    let a = at % b.len();
                    b[a] = *v;
                }
            }
        }
    }
    String::from_utf8_lossy(&b).into_owned()
}

/// A random spec that is valid by construction: a `w × h` room, start and goal in opposite
/// corners, obstacles and moving obstacles in the middle band (clear of both).
fn valid_spec() -> impl Strategy<Value = MapSpec> {
    let obstacle = |w: f32, h: f32| {
        let cx = (0.4 * w)..(0.6 * w);
        let cy = (0.3 * h)..(0.7 * h);
        prop_oneof![
            (cx.clone(), cy.clone(), 0.05f32..0.5, 0.05f32..0.5, -180.0f32..180.0).prop_map(|(x, y, a, b, r)| Obstacle::Box {
                center: (x, y),
                half_extents: (a, b),
                rotation_deg: r,
            }),
            (cx.clone(), cy.clone(), 0.05f32..0.5).prop_map(|(x, y, r)| Obstacle::Circle { center: (x, y), radius: r }),
            (cx.clone(), cy.clone(), 0.1f32..0.5, 3usize..9, 0.0f32..std::f32::consts::TAU).prop_map(|(x, y, r, n, a0)| {
                Obstacle::Polygon {
                    points: (0..n)
                        .map(|k| {
                            let a = a0 + k as f32 * std::f32::consts::TAU / n as f32;
                            (x + r * a.cos(), y + r * a.sin())
                        })
                        .collect(),
                }
            }),
            (cx.clone(), cy.clone(), cx, cy, 0.01f32..0.2)
                .prop_filter("non-zero wall", |(x0, y0, x1, y1, _)| (x0 - x1).hypot(y0 - y1) > 1e-3)
                .prop_map(|(x0, y0, x1, y1, t)| Obstacle::Wall { from: (x0, y0), to: (x1, y1), thickness: t }),
        ]
    };
    let mover = |w: f32, h: f32| {
        let shape = prop_oneof![
            (0.05f32..0.4).prop_map(|r| MovingShape::Circle { radius: r }),
            (0.05f32..0.3, 0.05f32..0.3, -90.0f32..90.0).prop_map(|(a, b, r)| MovingShape::Box { half_extents: (a, b), rotation_deg: r }),
        ];
        let point = ((0.45 * w)..(0.55 * w), (0.3 * h)..(0.7 * h));
        (shape, prop::collection::vec(point, 2..5), 0.1f32..2.0, any::<bool>(), 0.0f32..10.0)
            .prop_filter("non-zero path", |(_, p, ..)| p.windows(2).any(|w| (w[0].0 - w[1].0).hypot(w[0].1 - w[1].1) > 1e-3))
            .prop_map(|(shape, path, speed, ping, phase)| MovingObstacle {
                shape,
                path,
                speed,
                mode: if ping { PathMode::PingPong } else { PathMode::Loop },
                phase,
            })
    };
    (6.0f32..20.0, 6.0f32..20.0).prop_flat_map(move |(w, h)| {
        let task = prop_oneof![
            (-180.0f32..180.0, 0.3f32..0.6).prop_map(move |(heading, clearance)| TaskSpec::Fixed {
                start: StartPose { x: 1.0, y: 1.0, heading_deg: heading },
                goal: GoalPoint { x: w - 1.0, y: h - 1.0 },
                clearance,
            }),
            (0.5f32..3.0, 0.3f32..0.5).prop_map(|(d, c)| TaskSpec::Random { min_distance: d, clearance: c }),
        ];
        let robot = prop::option::of((prop::option::of(0.05f32..0.3), prop::option::of(0.1f32..2.0), prop::option::of(0.1f32..2.0)))
            .prop_map(|o| o.map(|(radius, max_linear, max_angular)| RobotOverrides { radius, max_linear, max_angular }));
        let laser = prop::option::of((
            prop::option::of(1usize..200),
            prop::option::of(1.0f32..=360.0),
            prop::option::of(0.01f32..0.5),
            prop::option::of(0.0f32..0.1),
        ))
        .prop_map(|o| {
            o.map(|(beams, fov_deg, range_min, noise_std)| LaserOverrides {
                beams,
                fov_deg,
                range_min,
                range_max: range_min.map(|m| m + 5.0),
                noise_std,
            })
        });
        (
            "[a-z][a-z0-9_]{0,12}",
            ".{0,30}",
            prop::collection::vec(obstacle(w, h), 0..6),
            prop::collection::vec(mover(w, h), 0..3),
            task,
            any::<bool>(),
            robot,
            laser,
        )
            .prop_map(move |(name, description, obstacles, moving_obstacles, task, random_obstacle_phase, robot, laser)| MapSpec {
                name,
                description,
                boundary: vec![(0.0, 0.0), (w, 0.0), (w, h), (0.0, h)],
                obstacles,
                moving_obstacles,
                task,
                random_obstacle_phase,
                robot,
                laser,
                world: None,
            })
    })
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn random_bytes_never_panic(bytes in prop::collection::vec(any::<u8>(), 0..600)) {
        check_text(&String::from_utf8_lossy(&bytes));
    }

    #[test]
    fn random_token_soup_never_panics(tokens in prop::collection::vec(prop::sample::select(TOKENS), 0..80)) {
        check_text(&tokens.concat());
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 1024, failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn mutated_real_maps_never_panic(
        which in 0..builtin::NAMES.len(),
        mutations in prop::collection::vec(mutation(), 1..5),
    ) {
        let text = apply(builtin::map_source(builtin::NAMES[which]).unwrap(), &mutations);
        check_text(&text);
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn valid_specs_validate_and_round_trip(spec in valid_spec()) {
        let map = Map::from_spec(spec.clone(), "generated").map_err(|e| TestCaseError::fail(e.to_string()))?;
        let text = map.to_ron_string();
        let back = Map::from_ron_str(&text, "generated.ron").map_err(|e| TestCaseError::fail(format!("{e}\n{text}")))?;
        prop_assert_eq!(back.spec(), &spec);
        prop_assert_eq!(back.to_ron_string(), text);
        check_text(&map.to_ron_string());
    }
}
