//! Replays the committed fuzz corpora `fuzz/corpus/{map_ron,map_server}` (and any minimised
//! crashes kept in `fuzz/regressions/<target>`) through the targets' bodies (`fuzz/src/lib.rs`),
//! so CI keeps checking them without cargo-fuzz: parse + validate, and a map that validates
//! round-trips through `to_ron_string` and drives an env through resets and a few steps without
//! panicking.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use navsim::map_server::{self, MapTask, OccupancyImage};
use navsim::{Action, Env, EnvConfig, Map, Vec2};

/// The body of the `map_ron` fuzz target (`fuzz/src/lib.rs`); `true` when the map validated.
fn run_one(data: &[u8]) -> bool {
    let Ok(text) = std::str::from_utf8(data) else { return false };
    let Ok(map) = Map::from_ron_str(text, "fuzz.ron") else { return false };
    exercise_map(map);
    true
}

fn exercise_map(map: Map) {
    let again = map.to_ron_string();
    let back = Map::from_ron_str(&again, "fuzz-roundtrip.ron").unwrap_or_else(|e| panic!("re-parse failed: {e}\n{again}"));
    assert_eq!(back.spec(), map.spec(), "round trip changed the spec");
    let config = EnvConfig::for_map(&map).with_max_steps(8);
    let Ok(mut env) = Env::new(Arc::new(map), config) else { return };
    for seed in 0..2u64 {
        if env.reset(Some(seed)).is_err() {
            break;
        }
        for k in 0..10 {
            match env.step(Action::new(0.8, if k % 2 == 0 { 0.5 } else { -0.5 })) {
                Ok(step) => {
                    assert!(step.observation.scan.iter().all(|r| r.is_finite()), "non-finite scan");
                    if step.outcome.is_done() {
                        break;
                    }
                }
                Err(_) => break,
            }
        }
    }
}

const IMAGE_SEP: &[u8] = b"\n#IMAGE#\n";
const TASK_SEP: &[u8] = b"\n#TASK#\n";

/// The body of the `map_server` fuzz target: `[YAML][IMAGE_SEP][image][TASK_SEP][task RON]`
/// (the last task separator counts). `true` when all three parts parsed and the map validated.
fn run_one_map_server(data: &[u8]) -> bool {
    let (yaml, image, task) = match data.windows(IMAGE_SEP.len()).position(|w| w == IMAGE_SEP) {
        None => (data, &[][..], &[][..]),
        Some(i) => {
            let rest = &data[i + IMAGE_SEP.len()..];
            match rest.windows(TASK_SEP.len()).rposition(|w| w == TASK_SEP) {
                Some(j) => (&data[..i], &rest[..j], &rest[j + TASK_SEP.len()..]),
                None => (&data[..i], rest, &[][..]),
            }
        }
    };
    let yaml = std::str::from_utf8(yaml).ok().map(|t| map_server::parse_yaml(t, "fuzz.yaml"));
    let decoded = map_server::decode_image(image, "fuzz.pgm");
    if let Ok(img) = &decoded {
        let (x, r) = (img.width() - 1, img.height() - 1);
        for (x, r) in [(0, 0), (x, r)] {
            assert!((0.0..=1.0).contains(&img.shade(x, r)));
            let _ = img.is_opaque(x, r);
        }
    }
    let task = std::str::from_utf8(task).ok().map(|t| MapTask::from_ron_str(t, "fuzz.task.ron"));
    let (Some(Ok(meta)), Ok(img)) = (yaml, decoded) else { return false };
    let occupancy = OccupancyImage::from_image(&img, &meta);
    let (lo, hi) = occupancy.extent();
    for p in [lo, hi, Vec2::new(f32::NAN, 0.0), Vec2::new(f32::MAX, -f32::MAX), (lo + hi) * 0.5] {
        if let Some((x, y)) = occupancy.world_to_cell(p) {
            assert!(occupancy.get(x, y).is_some());
        }
    }
    let Some(Ok(task)) = task else { return false };
    let Ok(map) = map_server::build_map(&occupancy, &task, "fuzz.yaml", "fuzz.task.ron") else { return false };
    exercise_map(map);
    true
}

fn fuzz_dir(sub: &str, target: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fuzz").join(sub).join(target)
}

/// The files of a fuzz directory; `None` when the directory cannot be read.
fn files(dir: &Path) -> Option<Vec<PathBuf>> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir).ok()?.filter_map(|e| e.ok()).map(|e| e.path()).filter(|p| p.is_file()).collect();
    v.sort();
    Some(v)
}

fn replay(target: &str, run: fn(&[u8]) -> bool) {
    // A missing or empty corpus must fail: a replay of zero inputs checks nothing.
    let corpus_dir = fuzz_dir("corpus", target);
    let corpus = files(&corpus_dir).unwrap_or_else(|| panic!("the fuzz corpus {} is missing", corpus_dir.display()));
    assert!(!corpus.is_empty(), "the fuzz corpus {} holds no inputs", corpus_dir.display());
    // Minimised crashes are optional: a target may never have crashed.
    let regressions = files(&fuzz_dir("regressions", target)).unwrap_or_default();
    let inputs = [corpus, regressions].concat();
    let mut valid = 0;
    for path in &inputs {
        // A file may vanish while a fuzzer is running on the corpus (it replaces reduced inputs).
        let Ok(data) = std::fs::read(path) else { continue };
        match std::panic::catch_unwind(|| run(&data)) {
            Ok(ok) => {
                if std::env::var_os("FUZZ_CORPUS_VERBOSE").is_some() {
                    eprintln!("{}: {}", path.display(), if ok { "valid" } else { "rejected" });
                }
                valid += ok as usize
            }
            Err(_) => panic!("fuzz input {} panicked", path.display()),
        }
    }
    assert!(valid > 0, "the {target} corpus holds real maps, some must validate");
}

#[test]
fn committed_map_ron_corpus_never_panics() {
    replay("map_ron", run_one);
}

#[test]
fn committed_map_server_corpus_never_panics() {
    replay("map_server", run_one_map_server);
}
