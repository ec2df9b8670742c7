//! Figures are written (PNG, SVG, GIF), atomically, and bad paths are errors.

use navsim::render::{episode_gif, Frame, MapFigure};
use navsim::{builtin, Action, Env, Outcome};

fn temp_dir(name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("navsim-render-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

#[test]
fn png_svg_and_gif_of_an_episode() {
    let map = builtin::map("dynamic_map").unwrap();
    let mut env = Env::for_map(map.clone()).unwrap();
    let obs = env.reset(Some(0)).unwrap();
    let mut frames = vec![Frame { pose: env.pose(), scan: obs.scan.clone(), time: 0.0, obstacle_clock: env.obstacle_clock() }];
    for _ in 0..12 {
        let step = env.step(Action::new(0.6, 0.2)).unwrap();
        frames.push(Frame {
            pose: step.info.pose,
            scan: step.observation.scan.clone(),
            time: step.info.time,
            obstacle_clock: env.obstacle_clock(),
        });
        if step.outcome != Outcome::Running {
            break;
        }
    }
    let poses: Vec<_> = frames.iter().map(|f| f.pose).collect();
    let dir = temp_dir("all");
    let fig = MapFigure::new(&map).title("test").trajectory(&poses, "robot").scan(env.pose(), env.scan(), &env.config().laser);
    fig.save(dir.join("a.png")).unwrap();
    fig.save(dir.join("a.svg")).unwrap();
    episode_gif(dir.join("a.gif"), &map, &env.config().laser, &frames, 100, "episode").unwrap();
    let png = std::fs::read(dir.join("a.png")).unwrap();
    assert_eq!(&png[1..4], b"PNG");
    let svg = std::fs::read_to_string(dir.join("a.svg")).unwrap();
    assert!(svg.contains("<svg") && svg.contains("robot"));
    let gif = std::fs::read(dir.join("a.gif")).unwrap();
    assert_eq!(&gif[..3], b"GIF");
    // No temporary files are left behind.
    let leftovers: Vec<_> =
        std::fs::read_dir(&dir).unwrap().filter_map(|e| e.ok()).filter(|e| e.file_name().to_string_lossy().contains(".tmp-")).collect();
    assert!(leftovers.is_empty(), "{leftovers:?}");
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn unsupported_extension_and_unwritable_path_are_errors() {
    let map = builtin::map("t_map_1").unwrap();
    let dir = temp_dir("bad");
    let err = MapFigure::new(&map).save(dir.join("a.bmpx")).unwrap_err();
    assert!(err.to_string().contains("a.bmpx"), "{err}");
    let file = dir.join("file");
    std::fs::write(&file, b"x").unwrap();
    // A directory that cannot exist (its parent is a file).
    assert!(MapFigure::new(&map).save(file.join("sub/a.png")).is_err());
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn a_figure_renders_to_an_rgb_array_the_size_of_its_png() {
    let map = navsim::builtin::map("t_map_1").unwrap();
    let figure = navsim::render::MapFigure::new(&map).title("t_map_1").width(320);
    let (w, h, pixels) = figure.to_rgb().unwrap();
    assert_eq!(w, 320);
    assert_eq!(pixels.len(), (w * h * 3) as usize);
    // Mostly white background, some dark walls.
    let white = pixels.chunks_exact(3).filter(|p| p == &[255, 255, 255]).count();
    let dark = pixels.chunks_exact(3).filter(|p| p.iter().all(|&c| c < 120)).count();
    assert!(white > pixels.len() / 6 && dark > 50, "white {white}, dark {dark}");
    let dir = tempfile::tempdir().unwrap();
    let png = dir.path().join("f.png");
    figure.save(&png).unwrap();
    let decoder = png::Decoder::new(std::fs::File::open(&png).unwrap());
    let info = decoder.read_info().unwrap().info().clone();
    assert_eq!((info.width, info.height), (w, h));
}
