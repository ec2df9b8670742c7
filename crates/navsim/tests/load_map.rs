//! `navsim::load_map`: built-in names, RON files, map_server YAML files with their task file
//! (own or named after the image), and a YAML without a task file.

use std::path::{Path, PathBuf};

use navsim::{load_map, map_server, Error};

fn assets() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets")
}

fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("navsim-load-map-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

#[test]
fn a_built_in_name() {
    let map = load_map("gt_map_2").unwrap();
    assert_eq!(map.name(), "gt_map_2");
    assert_eq!(map.spec(), navsim::builtin::map("gt_map_2").unwrap().spec());
}

#[test]
fn a_ron_file() {
    let path = assets().join("maps/t_map_2.ron");
    let map = load_map(path.to_str().unwrap()).unwrap();
    assert_eq!(map.name(), "t_map_2");
    assert_eq!(map.origin(), path.display().to_string());
    let err = load_map("no/such/map.ron").unwrap_err();
    assert!(matches!(err, Error::Io { .. }) && err.to_string().contains("no/such/map.ron"), "{err}");
}

#[test]
fn a_yaml_with_its_own_task_file() {
    let yaml = assets().join("map_server/office.yaml");
    assert_eq!(map_server::task_path(&yaml).unwrap(), assets().join("map_server/office.task.ron"));
    let map = load_map(yaml.to_str().unwrap()).unwrap();
    assert_eq!(map.name(), "office");
    assert!(map.origin().ends_with("office.yaml"));
}

#[test]
#[cfg(feature = "png")]
fn a_yaml_with_the_task_of_its_image() {
    // office_png.yaml has `image: office.png` and no office_png.task.ron.
    let yaml = assets().join("map_server/office_png.yaml");
    assert!(!assets().join("map_server/office_png.task.ron").exists());
    assert_eq!(map_server::task_path(&yaml).unwrap(), assets().join("map_server/office.task.ron"));
    let map = load_map(yaml.to_str().unwrap()).unwrap();
    assert!(map.origin().ends_with("office_png.yaml"));
    assert_eq!(map.spec().obstacles, load_map(assets().join("map_server/office.yaml").to_str().unwrap()).unwrap().spec().obstacles);
}

#[test]
fn a_yaml_without_a_task_file_names_the_expected_path() {
    let dir = temp_dir("no-task");
    std::fs::copy(assets().join("map_server/office.pgm"), dir.join("lab.pgm")).unwrap();
    let text = std::fs::read_to_string(assets().join("map_server/office.yaml")).unwrap().replace("office.pgm", "lab.pgm");
    let yaml = dir.join("lab.yml");
    std::fs::write(&yaml, text).unwrap();
    assert!(navsim::is_map_server_yaml(yaml.to_str().unwrap()));
    let err = load_map(yaml.to_str().unwrap()).unwrap_err();
    let expected = dir.join("lab.task.ron");
    assert!(matches!(&err, Error::MissingTaskFile { yaml: y, expected: e } if *y == yaml && *e == expected), "{err:?}");
    let msg = err.to_string();
    assert!(msg.contains("lab.yml") && msg.contains(&expected.display().to_string()), "{msg}");
    // With the task file it loads.
    std::fs::copy(assets().join("map_server/office.task.ron"), &expected).unwrap();
    let office = load_map(assets().join("map_server/office.yaml").to_str().unwrap()).unwrap();
    assert_eq!(load_map(yaml.to_str().unwrap()).unwrap().spec().task, office.spec().task);
    std::fs::remove_dir_all(dir).unwrap();
}
