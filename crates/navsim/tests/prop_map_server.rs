//! Property tests of the map_server loader: random grids survive every image format (P5, P2,
//! PNG) with the same cells; random bytes and YAML-like text give an `Ok` or an `Err`, never a
//! panic; random rooms build a map or fail cleanly, and a map that builds round-trips through RON
//! and drives an env.
//!
//! A short pass (well under a second in release) that runs with the suite; the long search is the
//! `map_server` fuzz target (`fuzz/README.md`).

use std::sync::Arc;

use navsim::map_server::{self, CellState, MapTask, OccupancyImage};
use navsim::{Action, Env, EnvConfig, Map};
use proptest::prelude::*;

const YAML: &str = "image: grid.pgm\nresolution: 0.25\norigin: [-1.0, 2.0, 0.0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n";

/// Pixel values of the three classes with [`YAML`]'s thresholds.
fn pixel(state: CellState) -> u8 {
    match state {
        CellState::Free => 254,
        CellState::Occupied => 0,
        CellState::Unknown => 205,
    }
}

fn cell_state() -> impl Strategy<Value = CellState> {
    prop_oneof![3 => Just(CellState::Free), 1 => Just(CellState::Occupied), 1 => Just(CellState::Unknown)]
}

/// A `w × h` grid of states, image row 0 first (the top).
fn grid(max: usize) -> impl Strategy<Value = (usize, usize, Vec<CellState>)> {
    (1..=max, 1..=max).prop_flat_map(|(w, h)| (Just(w), Just(h), prop::collection::vec(cell_state(), w * h)))
}

fn p5(w: usize, h: usize, px: &[u8]) -> Vec<u8> {
    [format!("P5\n# generated\n{w} {h}\n255\n").into_bytes(), px.to_vec()].concat()
}

fn p2(w: usize, h: usize, px: &[u8]) -> Vec<u8> {
    let mut s = format!("P2\n{w} {h}\n255\n");
    for row in px.chunks(w) {
        s += &row.iter().map(|v| v.to_string()).collect::<Vec<_>>().join(" ");
        s.push('\n');
    }
    s.into_bytes()
}

fn png_gray(w: usize, h: usize, px: &[u8]) -> Vec<u8> {
    let mut out = Vec::new();
    let mut enc = png::Encoder::new(&mut out, w as u32, h as u32);
    enc.set_color(png::ColorType::Grayscale);
    enc.set_depth(png::BitDepth::Eight);
    enc.write_header().unwrap().write_image_data(px).unwrap();
    out
}

fn occupancy(image: &[u8]) -> OccupancyImage {
    let yaml = map_server::parse_yaml(YAML, "grid.yaml").unwrap();
    let decoded = map_server::decode_image(image, "grid").unwrap();
    OccupancyImage::from_image(&decoded, &yaml)
}

/// A validated map must round-trip through RON and survive a few env steps.
fn exercise(map: Map) {
    let text = map.to_ron_string();
    let back = Map::from_ron_str(&text, "roundtrip.ron").unwrap_or_else(|e| panic!("re-parse failed: {e}"));
    assert_eq!(back.spec(), map.spec());
    let config = EnvConfig::for_map(&map).with_max_steps(4);
    let Ok(mut env) = Env::new(Arc::new(map), config) else { return };
    for k in 0..4 {
        match env.step(Action::new(0.8, if k % 2 == 0 { 0.5 } else { -0.5 })) {
            Ok(s) if s.outcome.is_done() => break,
            Ok(s) => assert!(s.observation.scan.iter().all(|r| r.is_finite())),
            Err(_) => break,
        }
    }
}

const YAML_TOKENS: &[&str] = &[
    "image",
    "resolution",
    "origin",
    "negate",
    "occupied_thresh",
    "free_thresh",
    "mode",
    ": ",
    ":",
    "\n",
    " ",
    "-",
    "[",
    "]",
    ",",
    "#",
    "'",
    "\"",
    "!!float ",
    "trinary",
    "scale",
    "raw",
    "true",
    "0",
    "1",
    "0.05",
    "-2.0",
    "1e309",
    ".inf",
    ".nan",
    "nan",
    "a.pgm",
    "{",
    "}",
    "&x",
    "*x",
    "---",
];

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn every_format_gives_the_same_cells((w, h, states) in grid(24)) {
        let px: Vec<u8> = states.iter().map(|&s| pixel(s)).collect();
        let a = occupancy(&p5(w, h, &px));
        prop_assert_eq!((a.width(), a.height()), (w, h));
        for (i, &s) in states.iter().enumerate() {
            let (x, row) = (i % w, i / w);
            prop_assert_eq!(a.get(x, h - 1 - row), Some(s), "cell ({}, {})", x, h - 1 - row);
        }
        prop_assert_eq!(&occupancy(&p2(w, h, &px)), &a);
        prop_assert_eq!(&occupancy(&png_gray(w, h, &px)), &a);
    }

    #[test]
    fn random_rooms_build_or_fail_cleanly((w, h, states) in grid(16), random in any::<bool>(), sx in 0.0f32..1.0, sy in 0.0f32..1.0) {
        // A closed room: border walls around the random cells.
        let (bw, bh) = (w + 2, h + 2);
        let px: Vec<u8> = (0..bw * bh)
            .map(|i| {
                let (x, r) = (i % bw, i / bw);
                if x == 0 || r == 0 || x == bw - 1 || r == bh - 1 { 0 } else { pixel(states[(r - 1) * w + (x - 1)]) }
            })
            .collect();
        let occ = occupancy(&p5(bw, bh, &px));
        let (lo, hi) = occ.extent();
        let task = if random {
            "(task: Random(min_distance: 0.3, clearance: 0.2), robot: (radius: 0.1))".to_string()
        } else {
            let (x, y) = (lo.x + sx * (hi.x - lo.x), lo.y + sy * (hi.y - lo.y));
            format!("(task: Fixed(start: (x: {x}, y: {y}), goal: (x: {}, y: {}), clearance: 0.1), robot: (radius: 0.1))", hi.x - 0.3, hi.y - 0.3)
        };
        let task = MapTask::from_ron_str(&task, "grid.task.ron").unwrap();
        match map_server::build_map(&occ, &task, "grid.yaml", "grid.task.ron") {
            Ok(map) => exercise(map),
            Err(e) => {
                let msg = e.to_string();
                prop_assert!(msg.contains("grid.yaml") || msg.contains("grid.task.ron") || msg.contains("map `"), "{}", msg);
            }
        }
    }
}

/// An `Ok`, or an error whose message names `file` (and so the field: every error names both).
fn assert_ok_or_names<T>(result: navsim::Result<T>, file: &str) -> Result<(), TestCaseError> {
    if let Err(e) = result {
        let msg = e.to_string();
        prop_assert!(msg.contains(file), "error does not name {}: {}", file, msg);
    }
    Ok(())
}

const MAGICS: &[&[u8]] = &[b"", b"P5 ", b"P2\n", b"\x89PNG\r\n\x1a\n", b"P5\n3 2\n255\n", b"P2 2 2 65535\n"];

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn yaml_soup_never_panics(tokens in prop::collection::vec(prop::sample::select(YAML_TOKENS), 0..60)) {
        assert_ok_or_names(map_server::parse_yaml(&tokens.concat(), "soup.yaml"), "soup.yaml")?;
    }

    #[test]
    fn random_bytes_never_panic(
        magic in prop::sample::select(MAGICS),
        body in prop::collection::vec(any::<u8>(), 0..300),
    ) {
        let bytes = [magic, &body[..]].concat();
        match map_server::decode_image(&bytes, "random.img") {
            Ok(img) => {
                prop_assert!(img.width() >= 1 && img.height() >= 1);
                prop_assert!((0.0..=1.0).contains(&img.shade(img.width() - 1, img.height() - 1)));
            }
            Err(e) => prop_assert!(e.to_string().contains("random.img"), "{}", e),
        }
        assert_ok_or_names(map_server::parse_yaml(&String::from_utf8_lossy(&body), "random.yaml"), "random.yaml")?;
        assert_ok_or_names(MapTask::from_ron_str(&String::from_utf8_lossy(&body), "random.task.ron"), "random.task.ron")?;
    }
}
