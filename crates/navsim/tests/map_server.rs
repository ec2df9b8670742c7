//! ROS map_server maps: the sample office map loads, its boxes cover exactly the blocked cells,
//! the laser sees the image's walls, every image format gives the same grid, and bad input is an
//! error naming the file and the key, never a panic.

use std::path::{Path, PathBuf};
use std::time::Instant;

use navsim::map::{Obstacle, TaskSpec};
use navsim::map_server::{self, CellState, DecodedImage, ImageFormat, MapYaml, OccupancyImage, MAX_SIDE};
use navsim::{Env, Error, Laser, LaserConfig, Pose, Vec2};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn assets() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets/map_server")
}

fn office() -> (MapYaml, OccupancyImage) {
    map_server::load_occupancy(assets().join("office.yaml")).unwrap()
}

const YAML: &str = "image: test.pgm\nresolution: 0.05\norigin: [0.0, 0.0, 0.0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n";
const TASK: &str = "(task: Random(min_distance: 1.0))";

/// A binary PGM of `rows` (row 0 at the top).
fn p5(rows: &[Vec<u8>]) -> Vec<u8> {
    let mut out = format!("P5\n{} {}\n255\n", rows[0].len(), rows.len()).into_bytes();
    for r in rows {
        out.extend_from_slice(r);
    }
    out
}

/// The same as an ASCII PGM, with comments and irregular whitespace.
fn p2(rows: &[Vec<u8>]) -> Vec<u8> {
    let mut out = format!("P2\n# written by the test\n{} {}\n# maxval next\n255\n", rows[0].len(), rows.len());
    for r in rows {
        let line: Vec<String> = r.iter().map(|v| v.to_string()).collect();
        out.push_str(&line.join("  "));
        out.push('\n');
    }
    out.into_bytes()
}

fn png_bytes(width: u32, height: u32, color: png::ColorType, depth: png::BitDepth, data: &[u8], palette: Option<Vec<u8>>) -> Vec<u8> {
    let mut out = Vec::new();
    {
        let mut enc = png::Encoder::new(&mut out, width, height);
        enc.set_color(color);
        enc.set_depth(depth);
        if let Some(p) = palette {
            enc.set_palette(p);
        }
        let mut writer = enc.write_header().unwrap();
        writer.write_image_data(data).unwrap();
    }
    out
}

/// The office image's 8-bit gray values, row 0 at the top.
fn office_rows() -> Vec<Vec<u8>> {
    let img = map_server::decode_image(&std::fs::read(assets().join("office.pgm")).unwrap(), "office.pgm").unwrap();
    (0..img.height()).map(|r| (0..img.width()).map(|x| (img.shade(x, r) * 255.0).round() as u8).collect()).collect()
}

fn classify(bytes: &[u8], yaml: &str) -> OccupancyImage {
    let meta = map_server::parse_yaml(yaml, "test.yaml").unwrap();
    OccupancyImage::from_image(&map_server::decode_image(bytes, "test.img").unwrap(), &meta)
}

fn boxes(obstacles: &[Obstacle]) -> Vec<(Vec2, Vec2)> {
    obstacles
        .iter()
        .map(|o| match o {
            Obstacle::Box { center, half_extents, rotation_deg } => {
                assert_eq!(*rotation_deg, 0.0);
                (
                    Vec2::new(center.0 - half_extents.0, center.1 - half_extents.1),
                    Vec2::new(center.0 + half_extents.0, center.1 + half_extents.1),
                )
            }
            other => panic!("map_server maps have only boxes, got {other:?}"),
        })
        .collect()
}

/// Every cell centre lies in exactly one box when the cell is blocked, and in none when free.
fn assert_boxes_cover_blocked_cells(occ: &OccupancyImage, obstacles: &[Obstacle]) {
    let boxes = boxes(obstacles);
    for y in 0..occ.height() {
        for x in 0..occ.width() {
            let c = occ.cell_center(x, y);
            let n = boxes.iter().filter(|(lo, hi)| c.x > lo.x && c.x < hi.x && c.y > lo.y && c.y < hi.y).count();
            let want = usize::from(occ.is_blocked(x, y));
            assert_eq!(n, want, "cell ({x}, {y}) {:?} is in {n} boxes", occ.get(x, y));
        }
    }
}

#[test]
fn the_office_map_loads() {
    let t0 = Instant::now();
    let loaded = map_server::load_full(assets().join("office.yaml"), assets().join("office.task.ron")).unwrap();
    let elapsed = t0.elapsed();
    let map = &loaded.map;
    assert_eq!(map.name(), "office");
    assert!(map.origin().ends_with("office.yaml"), "{}", map.origin());
    let (lo, hi) = map.bounds();
    assert_eq!((lo, hi), (Vec2::new(-2.0, -1.0), Vec2::new(6.0, 7.0)));
    let occ = &loaded.occupancy;
    assert_eq!((occ.width(), occ.height(), occ.resolution()), (160, 160, 0.05));
    let (free, occupied, unknown) = (occ.count(CellState::Free), occ.count(CellState::Occupied), occ.count(CellState::Unknown));
    assert_eq!(free + occupied + unknown, 160 * 160);
    assert!(unknown > 4000 && occupied > 2000 && free > 15_000, "{free} free, {occupied} occupied, {unknown} unknown");
    let n = map.spec().obstacles.len();
    println!("office: {n} boxes for {} blocked cells, loaded in {elapsed:?}", occupied + unknown);
    assert!(n <= 60, "{n} boxes: the merge should keep walls in few pieces");
    // The lower-left pixel's corner is the origin: the image's bottom-left pixel (unknown) is cell (0, 0).
    assert_eq!(occ.get(0, 0), Some(CellState::Unknown));
    assert_eq!(occ.world_to_cell(Vec2::new(-1.99, -0.99)), Some((0, 0)));
    // The cabinet is in the top-left corner of the image, i.e. at high y in the map frame.
    let cabinet = occ.world_to_cell(Vec2::new(-2.0 + 0.75, -1.0 + 7.2)).unwrap();
    assert_eq!(occ.get(cabinet.0, cabinet.1), Some(CellState::Occupied));
    let below = occ.world_to_cell(Vec2::new(-2.0 + 0.75, -1.0 + 0.8)).unwrap();
    assert_eq!(occ.get(below.0, below.1), Some(CellState::Free));
    // The env runs on it.
    let mut env = Env::for_map(map.clone()).unwrap();
    env.reset(Some(0)).unwrap();
    assert_eq!(env.start().position(), Vec2::new(-0.5, 5.3));
}

#[test]
fn boxes_cover_exactly_the_blocked_cells() {
    let (_, occ) = office();
    assert_boxes_cover_blocked_cells(&occ, &occ.obstacles());
    // Random images: noise, and noise with long runs.
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    for case in 0..40 {
        let (w, h) = (rng.random_range(1..40), rng.random_range(1..40));
        let density = rng.random_range(0.0..1.0);
        let cells: Vec<CellState> = (0..w * h)
            .map(|i| {
                let streak = case % 2 == 1 && (i / 7) % 3 == 0;
                match (streak || rng.random_bool(density), rng.random_bool(0.3)) {
                    (false, _) => CellState::Free,
                    (true, false) => CellState::Occupied,
                    (true, true) => CellState::Unknown,
                }
            })
            .collect();
        let occ = OccupancyImage::from_cells(w, h, 0.1, Vec2::new(-1.3, 2.7), cells).unwrap();
        assert_boxes_cover_blocked_cells(&occ, &occ.obstacles());
    }
}

#[test]
fn merging_makes_few_boxes() {
    // A solid block is one box, a ring four, a checkerboard one per blocked cell.
    let solid = OccupancyImage::from_cells(30, 20, 0.05, Vec2::default(), vec![CellState::Occupied; 600]).unwrap();
    assert_eq!(solid.blocked_rects().len(), 1);
    let ring: Vec<CellState> = (0..400)
        .map(|i| if i % 20 == 0 || i % 20 == 19 || i / 20 == 0 || i / 20 == 19 { CellState::Occupied } else { CellState::Free })
        .collect();
    let ring = OccupancyImage::from_cells(20, 20, 0.05, Vec2::default(), ring).unwrap();
    assert_eq!(ring.blocked_rects().len(), 4);
    let checker: Vec<CellState> = (0..100).map(|i| if (i % 10 + i / 10) % 2 == 0 { CellState::Unknown } else { CellState::Free }).collect();
    let checker = OccupancyImage::from_cells(10, 10, 0.05, Vec2::default(), checker).unwrap();
    assert_eq!(checker.blocked_rects().len(), 50);
}

#[test]
fn clearance_field_is_exact() {
    // Against the compiled geometry of the map built from the image (free cells: exactly the
    // distance to the nearest box edge or the boundary), and against brute force.
    let loaded = map_server::load_full(assets().join("office.yaml"), assets().join("office.task.ron")).unwrap();
    let occ = &loaded.occupancy;
    let field = occ.clearance_field();
    let geometry = loaded.map.static_geometry();
    for y in 0..occ.height() {
        for x in 0..occ.width() {
            let c = field[y * occ.width() + x];
            let g = geometry.clearance(occ.cell_center(x, y));
            if occ.is_blocked(x, y) {
                assert!(c < 0.0 && g < 0.0, "({x}, {y}): {c} / {g}");
            } else {
                assert!((c - g).abs() < 1e-4, "({x}, {y}): field {c}, geometry {g}");
            }
        }
    }
    let mut rng = ChaCha8Rng::seed_from_u64(9);
    for _ in 0..30 {
        let (w, h) = (rng.random_range(1..25), rng.random_range(1..25));
        let density = rng.random_range(0.0..0.5);
        let cells: Vec<CellState> =
            (0..w * h).map(|_| if rng.random_bool(density) { CellState::Occupied } else { CellState::Free }).collect();
        let occ = OccupancyImage::from_cells(w, h, 0.1, Vec2::default(), cells).unwrap();
        let field = occ.clearance_field();
        for y in 0..h {
            for x in 0..w {
                let (px, py) = (x as f64 + 0.5, y as f64 + 0.5);
                let mut best = px.min(w as f64 - px).min(py).min(h as f64 - py);
                let me = occ.is_blocked(x, y);
                for by in 0..h {
                    for bx in 0..w {
                        if occ.is_blocked(bx, by) != me {
                            let dx = (px - (bx as f64 + 0.5)).abs() - 0.5;
                            let dy = (py - (by as f64 + 0.5)).abs() - 0.5;
                            best = best.min(dx.max(0.0).hypot(dy.max(0.0)));
                        }
                    }
                }
                let want = if me { -best * 0.1 } else { best * 0.1 };
                assert!((field[y * w + x] as f64 - want).abs() < 1e-5, "({x}, {y}) of {w}×{h}: {} vs {want}", field[y * w + x]);
            }
        }
    }
}

/// The distance along a ray to the first blocked cell or the image's edge, by walking the cells.
fn ray_to_blocked(occ: &OccupancyImage, p: Vec2, angle: f64) -> f64 {
    let res = occ.resolution() as f64;
    let (ox, oy) = (occ.origin().x as f64, occ.origin().y as f64);
    let (px, py) = ((p.x as f64 - ox) / res, (p.y as f64 - oy) / res);
    let (dx, dy) = (angle.cos(), angle.sin());
    let (mut cx, mut cy) = (px.floor() as i64, py.floor() as i64);
    let step_x = if dx > 0.0 { 1 } else { -1 };
    let step_y = if dy > 0.0 { 1 } else { -1 };
    let next = |c: i64, p: f64, d: f64| {
        if d > 0.0 {
            (c as f64 + 1.0 - p) / d
        } else if d < 0.0 {
            (c as f64 - p) / d
        } else {
            f64::INFINITY
        }
    };
    let (mut tx, mut ty) = (next(cx, px, dx), next(cy, py, dy));
    loop {
        let t = tx.min(ty);
        if tx < ty {
            cx += step_x;
            tx += 1.0 / dx.abs();
        } else {
            cy += step_y;
            ty += 1.0 / dy.abs();
        }
        if cx < 0 || cy < 0 || occ.is_blocked(cx as usize, cy as usize) {
            return t * res;
        }
    }
}

#[test]
fn the_laser_sees_the_walls_of_the_image() {
    let loaded = map_server::load_full(assets().join("office.yaml"), assets().join("office.task.ron")).unwrap();
    let occ = &loaded.occupancy;
    let geometry = loaded.map.static_geometry();
    let config = LaserConfig { beams: 720, fov_deg: 360.0, range_min: 0.01, range_max: 20.0, noise_std: 0.0 };
    let mut laser = Laser::new(config).unwrap();
    let angles = laser.angles();
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let mut poses = 0;
    let mut worst: f64 = 0.0;
    while poses < 25 {
        let p = Vec2::new(rng.random_range(-1.5..5.5), rng.random_range(-0.5..6.5));
        if geometry.clearance(p) < 0.1 {
            continue;
        }
        poses += 1;
        let theta = rng.random_range(-3.0..3.0);
        let mut out = vec![0.0; angles.len()];
        laser.scan(Pose::new(p.x, p.y, theta), &[&geometry.primitives], &mut out);
        for (&r, &a) in out.iter().zip(&angles) {
            let want = ray_to_blocked(occ, p, (theta + a) as f64);
            worst = worst.max((r as f64 - want).abs());
            assert!((r as f64 - want).abs() < 2e-3, "from ({:.3}, {:.3}) at {:.3} rad: laser {r}, image {want}", p.x, p.y, theta + a);
        }
    }
    println!("worst laser/image difference: {worst:.2e} m");
}

#[test]
fn pgm_p2_p5_and_png_give_the_same_grid() {
    let (_, reference) = office();
    let (_, from_png) = map_server::load_occupancy(assets().join("office_png.yaml")).unwrap();
    assert_eq!(from_png, reference, "the committed PNG and PGM differ");

    let rows = office_rows();
    let (w, h) = (rows[0].len() as u32, rows.len() as u32);
    let flat: Vec<u8> = rows.concat();
    let yaml = YAML.replace("origin: [0.0, 0.0, 0.0]", "origin: [-2.0, -1.0, 0.0]");
    let same = |bytes: Vec<u8>, what: &str| {
        let occ = classify(&bytes, &yaml);
        assert_eq!(occ.cells(), reference.cells(), "{what}");
    };
    let binary = p5(&rows);
    let img = map_server::decode_image(&binary, "x").unwrap();
    assert_eq!(img.format(), ImageFormat::PgmBinary);
    same(binary, "P5");
    let ascii = p2(&rows);
    assert_eq!(map_server::decode_image(&ascii, "x").unwrap().format(), ImageFormat::PgmAscii);
    same(ascii, "P2");
    // 16-bit PGM: v · 257 over maxval 65535 is the same shade.
    let mut deep = format!("P5 {w} {h} 65535\n").into_bytes();
    for &v in &flat {
        deep.extend_from_slice(&(u16::from(v) * 257).to_be_bytes());
    }
    same(deep, "16-bit P5");
    let mut deep_ascii = format!("P2 {w} {h} 65535\n").into_bytes();
    for &v in &flat {
        deep_ascii.extend_from_slice(format!("{}\n", u32::from(v) * 257).as_bytes());
    }
    same(deep_ascii, "16-bit P2");
    use png::{BitDepth, ColorType};
    same(png_bytes(w, h, ColorType::Grayscale, BitDepth::Eight, &flat, None), "gray PNG");
    let gray16: Vec<u8> = flat.iter().flat_map(|&v| (u16::from(v) * 257).to_be_bytes()).collect();
    same(png_bytes(w, h, ColorType::Grayscale, BitDepth::Sixteen, &gray16, None), "gray16 PNG");
    let gray_alpha: Vec<u8> = flat.iter().flat_map(|&v| [v, 255]).collect();
    same(png_bytes(w, h, ColorType::GrayscaleAlpha, BitDepth::Eight, &gray_alpha, None), "gray+alpha PNG");
    // RGB whose channels differ but average to the gray value: ROS averages them.
    let rgb: Vec<u8> = flat.iter().flat_map(|&v| if v == 0 { [0, 0, 0] } else { [v - 1, v, v + 1] }).collect();
    same(png_bytes(w, h, ColorType::Rgb, BitDepth::Eight, &rgb, None), "RGB PNG");
    let rgba16: Vec<u8> = flat.iter().flat_map(|&v| [v, v, v, 255]).flat_map(|c| (u16::from(c) * 257).to_be_bytes()).collect();
    same(png_bytes(w, h, ColorType::Rgba, BitDepth::Sixteen, &rgba16, None), "RGBA16 PNG");
    // A palette image.
    let palette_values: Vec<u8> = {
        let mut v = flat.clone();
        v.sort_unstable();
        v.dedup();
        v
    };
    let palette: Vec<u8> = palette_values.iter().flat_map(|&v| [v, v, v]).collect();
    let indices: Vec<u8> = flat.iter().map(|v| palette_values.binary_search(v).unwrap() as u8).collect();
    same(png_bytes(w, h, ColorType::Indexed, BitDepth::Eight, &indices, Some(palette)), "palette PNG");
}

#[test]
fn negate_inverts_the_image() {
    let (_, reference) = office();
    let inverted: Vec<Vec<u8>> = office_rows().iter().map(|r| r.iter().map(|v| 255 - v).collect()).collect();
    let yaml = YAML.replace("negate: 0", "negate: 1").replace("origin: [0.0, 0.0, 0.0]", "origin: [-2.0, -1.0, 0.0]");
    assert_eq!(classify(&p5(&inverted), &yaml), reference);
    let yaml = yaml.replace("negate: 1", "negate: true");
    assert_eq!(classify(&p5(&inverted), &yaml), reference);
    // Without negate the inverted image is a different world.
    assert_ne!(classify(&p5(&inverted), &YAML.replace("origin: [0.0, 0.0, 0.0]", "origin: [-2.0, -1.0, 0.0]")), reference);
}

#[test]
fn thresholds_are_strict_and_row_zero_is_the_top() {
    // maxval 10: p = (10 − v) / 10. With occupied 0.6 and free 0.2: v ≤ 3 occupied, v = 4 is
    // p = 0.6 exactly (not above: unknown), v = 8 is p = 0.2 (not below: unknown), v ≥ 9 free.
    let image = b"P2 11 2 10\n0 1 2 3 4 5 6 7 8 9 10\n10 10 10 10 10 10 10 10 10 10 0\n";
    let yaml = "image: x\nresolution: 0.1\norigin: [0, 0, 0]\nnegate: 0\noccupied_thresh: 0.6\nfree_thresh: 0.2\n";
    let occ = classify(image, yaml);
    use CellState::*;
    let top: Vec<CellState> = (0..11).map(|x| occ.get(x, 1).unwrap()).collect();
    assert_eq!(top, [Occupied, Occupied, Occupied, Occupied, Unknown, Unknown, Unknown, Unknown, Unknown, Free, Free]);
    let bottom: Vec<CellState> = (0..11).map(|x| occ.get(x, 0).unwrap()).collect();
    assert_eq!(&bottom[..10], &[Free; 10]);
    assert_eq!(bottom[10], Occupied);
    // Negated: p = v / 10.
    let occ = classify(image, &yaml.replace("negate: 0", "negate: 1"));
    let top: Vec<CellState> = (0..11).map(|x| occ.get(x, 1).unwrap()).collect();
    assert_eq!(top, [Free, Free, Unknown, Unknown, Unknown, Unknown, Unknown, Occupied, Occupied, Occupied, Occupied]);
    // Looser thresholds change the answer.
    let occ =
        classify(image, &yaml.replace("occupied_thresh: 0.6", "occupied_thresh: 0.95").replace("free_thresh: 0.2", "free_thresh: 0.05"));
    let top: Vec<CellState> = (0..11).map(|x| occ.get(x, 1).unwrap()).collect();
    assert_eq!(top, [Occupied, Unknown, Unknown, Unknown, Unknown, Unknown, Unknown, Unknown, Unknown, Unknown, Free]);
}

#[test]
fn scale_and_raw_modes() {
    use png::{BitDepth, ColorType};
    use CellState::*;
    // Gray + alpha: white opaque, white transparent, black opaque, black half-transparent.
    let data = [255, 255, 255, 0, 0, 255, 0, 128];
    let bytes = png_bytes(4, 1, ColorType::GrayscaleAlpha, BitDepth::Eight, &data, None);
    let yaml = "image: x.png\nresolution: 0.1\norigin: [0, 0, 0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n";
    let cells = |mode: &str| classify(&bytes, &format!("{yaml}mode: {mode}\n")).cells().to_vec();
    assert_eq!(cells("trinary"), [Free, Free, Occupied, Occupied], "trinary ignores alpha");
    assert_eq!(classify(&bytes, yaml).cells(), cells("trinary"), "trinary is the default");
    assert_eq!(cells("scale"), [Free, Unknown, Occupied, Unknown], "scale: not opaque is unknown");
    // Raw: the value is the occupancy in percent; above 100 unknown.
    let raw = b"P2 5 1 255\n0 10 50 100 255\n";
    let occ = classify(raw, &format!("{yaml}mode: raw\n"));
    assert_eq!(occ.cells(), [Free, Free, Unknown, Occupied, Unknown]);
}

#[test]
fn yaml_reader_handles_real_world_files() {
    let text = "\u{feff}%YAML 1.2\n---\n# map_saver output, hand-edited\nimage: 'my map''s.pgm'   # quoted, with an escaped quote\n\
                resolution: !!float 5e-2\norigin: [ -10.5, # x\n          +3, 0.0 ]\nnegate: false\n\
                occupied_thresh: \"0.65\"\nfree_thresh: .196\nmode: Scale\nextra: {a: 1, b: [2, 3]}\nnested:\n  key: value\n  other: [1,\n 2]\nsamples:\n  - 1\n  - 2\n...\nignored: [\n";
    let y = map_server::parse_yaml(text, "real.yaml").unwrap();
    assert_eq!(y.image, "my map's.pgm");
    assert_eq!(y.resolution, 0.05);
    assert_eq!(y.origin, [-10.5, 3.0, 0.0]);
    assert!(!y.negate);
    assert_eq!((y.occupied_thresh, y.free_thresh), (0.65, 0.196));
    assert_eq!(y.mode, map_server::MapMode::Scale);
    // Block lists, double quotes with escapes, CRLF, a value on the next line.
    let text = "image:\r\n  \"dir/a\\u00e9 #1.pgm\"\r\nresolution: 0.1\r\norigin:\r\n  - 1\r\n  - 2\r\n  - 0\r\nnegate: 1\r\noccupied_thresh: 1\r\nfree_thresh: 0\r\n";
    let y = map_server::parse_yaml(text, "crlf.yaml").unwrap();
    assert_eq!(y.image, "dir/aé #1.pgm");
    assert_eq!(y.origin, [1.0, 2.0, 0.0]);
    assert!(y.negate);
    // Relative images are relative to the YAML's directory.
    assert_eq!(y.image_path(Path::new("/maps/site/crlf.yaml")), Path::new("/maps/site/dir/aé #1.pgm"));
    let abs = MapYaml { image: "/abs/x.pgm".into(), ..y };
    assert_eq!(abs.image_path(Path::new("/maps/crlf.yaml")), Path::new("/abs/x.pgm"));
    // A plain scalar may contain brackets and `#` without a space before it.
    let y = map_server::parse_yaml(&YAML.replace("image: test.pgm", "image: map[1]#2.pgm"), "x.yaml").unwrap();
    assert_eq!(y.image, "map[1]#2.pgm");
}

/// Asserts a `MapYaml` error on `key` whose message names the file, the key and `needle`.
fn yaml_error(text: &str, key: &str, needle: &str) {
    match map_server::parse_yaml(text, "maps/bad.yaml") {
        Err(e @ Error::MapYaml { .. }) => {
            let msg = e.to_string();
            let Error::MapYaml { file, key: k, .. } = &e else { unreachable!() };
            assert_eq!(file, "maps/bad.yaml");
            assert_eq!(k, key, "{msg}");
            assert!(msg.contains("maps/bad.yaml") && msg.contains(key) && msg.contains(needle), "{msg}");
        }
        other => panic!("expected MapYaml on `{key}`, got {other:?}"),
    }
}

#[test]
fn malformed_yaml_names_the_file_and_the_key() {
    for key in ["image", "resolution", "origin", "negate", "occupied_thresh", "free_thresh"] {
        let text: String = YAML.lines().filter(|l| !l.starts_with(key)).map(|l| format!("{l}\n")).collect();
        yaml_error(&text, key, "missing");
    }
    let with = |from: &str, to: &str| {
        assert!(YAML.contains(from));
        YAML.replace(from, to)
    };
    // Bad numbers.
    yaml_error(&with("resolution: 0.05", "resolution: 0.05m"), "resolution", "expected a number, got `0.05m`");
    yaml_error(&with("resolution: 0.05", "resolution: .inf"), "resolution", "expected a number");
    yaml_error(&with("resolution: 0.05", "resolution: nan"), "resolution", "expected a number");
    yaml_error(&with("resolution: 0.05", "resolution: 0"), "resolution", "between");
    yaml_error(&with("resolution: 0.05", "resolution: -0.05"), "resolution", "between");
    yaml_error(&with("occupied_thresh: 0.65", "occupied_thresh: 1.5"), "occupied_thresh", "between 0 and 1");
    yaml_error(&with("free_thresh: 0.196", "free_thresh: 0.7"), "free_thresh", "above occupied_thresh");
    yaml_error(&with("resolution: 0.05", "resolution: 1e400"), "resolution", "finite");
    // Bad lists.
    yaml_error(&with("[0.0, 0.0, 0.0]", "[0.0, 0.0]"), "origin", "3 numbers, got 2");
    yaml_error(&with("[0.0, 0.0, 0.0]", "[0.0, 0.0, 0.0, 1.0]"), "origin", "3 numbers, got 4");
    yaml_error(&with("[0.0, 0.0, 0.0]", "[0.0, zero, 0.0]"), "origin[1]", "`zero`");
    yaml_error(&with("[0.0, 0.0, 0.0]", "[0.0, 0.0 0.0]"), "origin[1]", "`0.0 0.0`");
    yaml_error(&with("[0.0, 0.0, 0.0]", "[0.0, , 0.0]"), "origin", "empty list item");
    yaml_error(&with("[0.0, 0.0, 0.0]", "[0.0, 0.0, 0.0"), "origin", "unclosed");
    yaml_error(&with("[0.0, 0.0, 0.0]", "[0.0, 0.0, 0.0] 5"), "origin", "after the list");
    yaml_error(&with("[0.0, 0.0, 0.0]", "[0.0, [0.0], 0.0]"), "origin", "got a nested list");
    yaml_error(&with("[0.0, 0.0, 0.0]", "[0.0, 0.0, 0.5]"), "origin", "yaw 0.5 rad is not supported");
    yaml_error(&with("[0.0, 0.0, 0.0]", "[1e7, 0.0, 0.0]"), "origin", "too far");
    // Wrong types.
    yaml_error(&with("[0.0, 0.0, 0.0]", "0.0"), "origin", "expected a list [x, y, yaw], got a scalar");
    yaml_error(&with("[0.0, 0.0, 0.0]", "{x: 0, y: 0}"), "origin", "got a mapping");
    yaml_error(&with("resolution: 0.05", "resolution: [0.05]"), "resolution", "expected a number, got a list");
    yaml_error(&with("image: test.pgm", "image: [a.pgm]"), "image", "expected a file name, got a list");
    yaml_error(&with("image: test.pgm", "image: ''"), "image", "must not be empty");
    yaml_error(&with("image: test.pgm", "image:"), "image", "an empty value");
    yaml_error(&with("negate: 0", "negate: 2"), "negate", "expected 0, 1, true or false, got `2`");
    yaml_error(&with("negate: 0", "negate:\n  a: 1"), "negate", "got a mapping");
    yaml_error(&format!("{YAML}mode: fancy\n"), "mode", "trinary, scale or raw");
    // Syntax.
    yaml_error(&with("image: test.pgm", "image: \"test.pgm"), "image", "unterminated quoted string");
    yaml_error(&with("image: test.pgm", "image: \"te\\qst.pgm\""), "image", "unknown escape");
    yaml_error(&with("image: test.pgm", "image: \"a\" b"), "image", "after the quoted string");
    yaml_error(&with("negate: 0", "negate 0"), "line 4", "expected `key: value`, got `negate 0`");
    yaml_error(&with("negate: 0", "- negate"), "line 4", "got a list item");
    yaml_error(&with("negate: 0", "negate: 0\nnegate: 1"), "negate", "duplicate key");
    yaml_error(&format!("  {YAML}"), "line 2", "indented by 0");
    yaml_error(&format!("{YAML}---\nimage: b.pgm\n"), "line 7", "second YAML document");
}

#[test]
fn missing_files_are_named() {
    let dir = std::env::temp_dir().join(format!("navsim-map-server-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let yaml = dir.join("lost.yaml");
    std::fs::write(&yaml, YAML.replace("test.pgm", "nowhere.pgm")).unwrap();
    let err = map_server::load(&yaml, assets().join("office.task.ron")).unwrap_err();
    let msg = err.to_string();
    assert!(matches!(&err, Error::MapYaml { key, .. } if key == "image"), "{err:?}");
    assert!(msg.contains("lost.yaml") && msg.contains("nowhere.pgm"), "{msg}");
    // A missing YAML or task file is an I/O error naming it.
    let err = map_server::load(dir.join("absent.yaml"), assets().join("office.task.ron")).unwrap_err();
    assert!(matches!(err, Error::Io { .. }) && err.to_string().contains("absent.yaml"), "{err}");
    let err = map_server::load(assets().join("office.yaml"), dir.join("absent.task.ron")).unwrap_err();
    assert!(matches!(err, Error::Io { .. }) && err.to_string().contains("absent.task.ron"), "{err}");
    std::fs::remove_dir_all(dir).unwrap();
}

/// Asserts a `MapImage` error on `field` whose message names the file and `needle`.
fn image_error(bytes: &[u8], field: &str, needle: &str) {
    match map_server::decode_image(bytes, "maps/bad.img") {
        Err(e @ Error::MapImage { .. }) => {
            let msg = e.to_string();
            let Error::MapImage { file, field: f, .. } = &e else { unreachable!() };
            assert_eq!(file, "maps/bad.img");
            assert_eq!(*f, field, "{msg}");
            assert!(msg.contains("maps/bad.img") && msg.contains(needle), "{msg}");
        }
        other => panic!("expected MapImage on `{field}`, got {other:?}"),
    }
}

#[test]
fn bad_images_are_errors() {
    let good = p5(&[vec![0, 254, 205], vec![254, 254, 254]]);
    assert!(map_server::decode_image(&good, "x").is_ok());
    // Truncated rasters and headers.
    image_error(&good[..good.len() - 1], "raster", "truncated: 3×2 pixels need 6 bytes, the file has 5");
    image_error(b"P5\n3 2\n255", "raster", "truncated");
    image_error(b"P5\n3 2\n", "maxval", "truncated");
    image_error(b"P5\n3", "height", "truncated");
    image_error(b"P2\n3 2\n255\n0 1 2\n3 4", "raster", "need 6 samples, the file has 5");
    image_error(b"P5 3 2 65535\n\x00\x01\x00\x02", "raster", "need 12 bytes");
    // Bad headers and samples.
    image_error(b"GIF89a...", "magic", "not a PGM (P2/P5) or PNG");
    image_error(b"", "magic", "not a PGM");
    image_error(b"P6\n3 2\n255\n", "magic", "PBM/PPM/PAM");
    image_error(b"P5x3 2 255\n", "magic", "whitespace");
    image_error(b"P5\n3 2\n0\n", "maxval", "between 1 and 65535, got 0");
    image_error(b"P5\n3 2\n70000\n", "maxval", "got 70000");
    image_error(b"P5\nthree 2\n255\n", "width", "expected a decimal number");
    image_error(b"P5\n3 2\n255\n", "raster", "truncated");
    image_error(b"P2\n2 1\n10\n5 11\n", "raster", "pixel (1, 0) is 11, above maxval 10");
    image_error(b"P5 2 1 10\n\x05\x0b", "raster", "above maxval 10");
    image_error(b"P2\n2 1\n10\n5 x\n", "raster", "expected a decimal number");
    image_error(b"P5\n99999999999 2\n255\n", "width", "too large");
    // Huge or empty images are refused before allocation.
    image_error(b"P5\n5000 5000\n255\n", "width", &format!("5000 pixels exceeds the limit of {MAX_SIDE}"));
    image_error(b"P2\n10 4097\n255\n", "height", "exceeds the limit");
    image_error(b"P5\n0 10\n255\n", "width", "at least 1 pixel");
    let wide = png_bytes(MAX_SIDE as u32 + 1, 1, png::ColorType::Grayscale, png::BitDepth::Eight, &vec![0; MAX_SIDE + 1], None);
    image_error(&wide, "width", "exceeds the limit");
    // Corrupt PNGs.
    let png = png_bytes(3, 2, png::ColorType::Grayscale, png::BitDepth::Eight, &[0, 254, 205, 254, 254, 254], None);
    assert!(map_server::decode_image(&png, "x").is_ok());
    image_error(&png[..png.len() / 2], "png", "");
    image_error(&png[..10], "png", "");
    let mut flipped = png.clone();
    let idat = flipped.windows(4).position(|w| w == b"IDAT").unwrap();
    flipped[idat + 6] ^= 0xff;
    image_error(&flipped, "png", "");
}

#[test]
fn image_errors_through_load_name_the_image_file() {
    let dir = std::env::temp_dir().join(format!("navsim-map-server-img-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("m.yaml"), YAML).unwrap();
    std::fs::write(dir.join("test.pgm"), b"P5\n3 2\n255\n\x00").unwrap();
    let err = map_server::load(dir.join("m.yaml"), assets().join("office.task.ron")).unwrap_err();
    assert!(matches!(&err, Error::MapImage { file, field: "raster", .. } if file.ends_with("test.pgm")), "{err:?}");
    std::fs::remove_dir_all(dir).unwrap();
}

/// A 3 m × 2 m room as a 60 × 40 image (5 cm/px), walls at the edges, plus `extra` drawing.
fn room(extra: impl Fn(usize, usize) -> Option<u8>) -> Vec<u8> {
    let rows: Vec<Vec<u8>> = (0..40)
        .map(|r| (0..60).map(|x| extra(x, 39 - r).unwrap_or(if (2..58).contains(&x) && (2..38).contains(&r) { 254 } else { 0 })).collect())
        .collect();
    p5(&rows)
}

fn build(image: &[u8], task: &str) -> navsim::Result<navsim::map_server::MapServerMap> {
    map_server::from_memory(YAML, "maps/room.yaml", image, "maps/room.pgm", task, "maps/room.task.ron")
}

#[test]
fn tasks_are_validated_like_ron_maps() {
    let plain = room(|_, _| None);
    let fixed = |sx: f32, sy: f32, gx: f32, gy: f32| format!("(task: Fixed(start: (x: {sx}, y: {sy}), goal: (x: {gx}, y: {gy})))");
    let ok = build(&plain, &fixed(0.5, 0.5, 2.5, 1.5)).unwrap();
    assert_eq!(ok.map.name(), "room", "the name defaults to the YAML's stem");
    assert_eq!(ok.map.origin(), "maps/room.yaml");
    assert_eq!(ok.map.spec().obstacles.len(), 4);
    // A start in a wall: the existing validation error, naming the task file.
    let err = build(&plain, &fixed(0.05, 0.5, 2.5, 1.5)).unwrap_err();
    assert!(matches!(&err, Error::InvalidMap { file, field, .. } if file == "maps/room.task.ron" && field == "task.start"), "{err:?}");
    let err = build(&plain, &fixed(0.5, 0.5, 9.0, 1.5)).unwrap_err();
    assert!(err.to_string().contains("task.goal") && err.to_string().contains("outside the boundary"), "{err}");
    // Unknown cells are obstacles: a goal in an unknown patch is inside an obstacle.
    let patch = room(|x, y| ((40..56).contains(&x) && (20..36).contains(&y)).then_some(205));
    let err = build(&patch, &fixed(0.5, 0.5, 2.4, 1.4)).unwrap_err();
    assert!(err.to_string().contains("inside an obstacle"), "{err}");
    // A wall across the room: the goal cannot be reached.
    let wall = room(|x, _| (x == 30 || x == 31).then_some(0));
    let err = build(&wall, &fixed(0.5, 0.5, 2.5, 1.5)).unwrap_err();
    let msg = err.to_string();
    assert!(matches!(&err, Error::InvalidMap { file, field, .. } if file == "maps/room.task.ron" && field == "task.goal"), "{err:?}");
    assert!(msg.contains("cannot be reached"), "{msg}");
    // A gap narrower than the robot: still unreachable; a wide one is fine.
    let gap = |cells: usize| room(move |x, y| ((x == 30 || x == 31) && !(10..10 + cells).contains(&y)).then_some(0));
    assert!(build(&gap(4), &fixed(0.5, 0.5, 2.5, 1.5)).unwrap_err().to_string().contains("cannot be reached"));
    assert!(build(&gap(12), &fixed(0.5, 0.5, 2.5, 1.5)).is_ok());
    let bigger = "(task: Fixed(start: (x: 0.5, y: 0.5), goal: (x: 2.5, y: 1.5), clearance: 0.35), robot: (radius: 0.35))";
    let err = build(&gap(12), bigger).unwrap_err().to_string();
    assert!(err.contains("cannot be reached") && err.contains("radius 0.35 m"), "{err}");
    // Task file errors: unknown fields, bad values of moving obstacles and overrides.
    let err = build(&plain, "(task: Random(min_distance: 1.0), colour: \"red\")").unwrap_err();
    assert!(matches!(&err, Error::Parse { file, .. } if file == "maps/room.task.ron") && err.to_string().contains("colour"), "{err}");
    let mover = "(task: Random(min_distance: 1.0), moving_obstacles: [(shape: Circle(radius: 0.2), path: [(1.0, 1.0), (2.0, 1.0)], speed: 0.0, mode: Loop)])";
    let err = build(&plain, mover).unwrap_err();
    assert!(
        matches!(&err, Error::InvalidMap { file, field, .. } if file == "maps/room.task.ron" && field == "moving_obstacles[0].speed"),
        "{err:?}"
    );
    let err = build(&plain, "(task: Random(min_distance: 1.0), laser: (beams: 0))").unwrap_err();
    assert!(matches!(&err, Error::InvalidMap { file, field, .. } if file == "maps/room.task.ron" && field == "laser.beams"), "{err:?}");
    // Name and description are taken from the task.
    let named = build(&plain, "(name: \"lab\", description: \"a lab\", task: Random(min_distance: 1.0), robot: (radius: 0.1))").unwrap();
    assert_eq!((named.map.name(), named.map.spec().description.as_str()), ("lab", "a lab"));
    assert_eq!(named.map.spec().robot.as_ref().unwrap().radius, Some(0.1));
}

#[test]
fn random_tasks_sample_free_cells() {
    let loaded = map_server::load_full(assets().join("office.yaml"), assets().join("office.task.ron")).unwrap();
    let random = map_server::MapTask {
        task: TaskSpec::Random { min_distance: 3.0, clearance: 0.3 },
        ..map_server::MapTask::from_ron_str(TASK, "t").unwrap()
    };
    let map = map_server::build_map(&loaded.occupancy, &random, "office.yaml", "random.ron").unwrap();
    let mut env = Env::for_map(map).unwrap();
    for seed in 0..50 {
        env.reset(Some(seed)).unwrap();
        for p in [env.start().position(), env.goal()] {
            let (x, y) = loaded.occupancy.world_to_cell(p).unwrap();
            assert_eq!(loaded.occupancy.get(x, y), Some(CellState::Free), "seed {seed}: {p:?}");
        }
    }
}

#[test]
fn mutated_inputs_never_panic() {
    // A poor man's fuzzer over the three inputs (cargo-fuzz targets can reuse `from_memory`).
    let yaml = std::fs::read_to_string(assets().join("office.yaml")).unwrap();
    let pgm = std::fs::read(assets().join("office.pgm")).unwrap();
    let png = std::fs::read(assets().join("office.png")).unwrap();
    let task = std::fs::read_to_string(assets().join("office.task.ron")).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(77);
    let mutate = |bytes: &[u8], rng: &mut ChaCha8Rng, header: usize| -> Vec<u8> {
        let mut b = bytes.to_vec();
        for _ in 0..rng.random_range(1..4) {
            match rng.random_range(0..3) {
                0 if !b.is_empty() => {
                    let i = rng.random_range(0..b.len().min(header));
                    b[i] = rng.random();
                }
                1 => {
                    let n = rng.random_range(0..=b.len());
                    b.truncate(n);
                }
                _ => {
                    let i = rng.random_range(0..=b.len().min(header));
                    const SPICE: &[u8] = b"[]:#'\"-\n 0.9e{";
                    b.insert(i, SPICE[rng.random_range(0..SPICE.len())]);
                }
            }
        }
        b
    };
    let mut ok = 0;
    for _ in 0..300 {
        let y = String::from_utf8_lossy(&mutate(yaml.as_bytes(), &mut rng, usize::MAX)).into_owned();
        if map_server::from_memory(&y, "y", &pgm, "i", &task, "t").is_ok() {
            ok += 1;
        }
        let image = if rng.random_bool(0.5) { mutate(&pgm, &mut rng, 64) } else { mutate(&png, &mut rng, png.len()) };
        if let Err(e) = map_server::from_memory(&yaml, "maps/y.yaml", &image, "maps/i.img", &task, "maps/t.ron") {
            let msg = e.to_string();
            assert!(msg.contains("maps/i.img") || msg.contains("maps/t.ron") || msg.contains("maps/y.yaml"), "{msg}");
        }
        let decoded: navsim::Result<DecodedImage> = map_server::decode_image(&image, "maps/i.img");
        if let Err(e) = decoded {
            assert!(matches!(e, Error::MapImage { .. }) && e.to_string().contains("maps/i.img"), "{e}");
        }
    }
    assert!(ok > 0, "some YAML mutations (in comments, trailing space) still load");
}

#[test]
fn the_documented_task_file_loads() {
    // docs/maps.md's example task file, on the office map.
    let docs = std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("../../docs/maps.md")).unwrap();
    let section = &docs[docs.find("## ROS map_server maps").expect("the docs have the section")..];
    let start = section.find("```ron\n").unwrap() + "```ron\n".len();
    let ron = &section[start..start + section[start..].find("```").unwrap()];
    let task = map_server::MapTask::from_ron_str(ron, "docs/maps.md").unwrap();
    assert_eq!(task.moving_obstacles.len(), 1);
    let (_, occ) = office();
    let map = map_server::build_map(&occ, &task, "office.yaml", "docs/maps.md").unwrap();
    let mut env = Env::for_map(map).unwrap();
    env.reset(Some(0)).unwrap();
    assert_eq!(env.start().position(), Vec2::new(-0.5, 5.3));
    // The documented YAML is the sample's.
    let yaml_start = section.find("```yaml\n").unwrap() + "```yaml\n".len();
    let yaml = &section[yaml_start..yaml_start + section[yaml_start..].find("```").unwrap()];
    let documented = map_server::parse_yaml(yaml, "docs/maps.md").unwrap();
    assert_eq!(documented, office().0);
}
