//! One-way imports: inside every crate of the workspace (and the Python package's), the top-level
//! modules import each other without a cycle, and mnreward's kernels import none of the model
//! modules. Imports through the crate root's re-exports (`use crate::{Error, PpoAgent}`) count as
//! imports of the module that defines the name. Test code (`tests.rs` files and whatever follows a
//! `#[cfg(test)]`) is left out: a test may reach anything.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// Module → the modules of the same crate it imports.
type Graph = BTreeMap<String, BTreeSet<String>>;

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in std::fs::read_dir(dir).unwrap_or_else(|e| panic!("{}: {e}", dir.display())) {
        let path = entry.unwrap().path();
        if path.is_dir() {
            rust_files(&path, out);
        } else if path.extension().is_some_and(|e| e == "rs") {
            out.push(path);
        }
    }
}

/// The code of a file without comments and without its test modules.
fn code(text: &str) -> String {
    let text = text.split("#[cfg(test)]").next().unwrap_or_default();
    text.lines().map(|l| l.split("//").next().unwrap_or_default()).collect::<Vec<_>>().join("\n")
}

fn identifiers(s: &str) -> impl Iterator<Item = &str> {
    s.split(|c: char| !(c.is_ascii_alphanumeric() || c == '_')).filter(|w| !w.is_empty())
}

/// The names each `crate::` path of `code` starts with; in `crate::{a::B, C}`, every identifier in
/// the braces (a module name or a re-exported item, never a false module).
fn crate_path_heads(code: &str) -> Vec<&str> {
    let mut heads = Vec::new();
    let mut rest = code;
    while let Some(i) = rest.find("crate::") {
        let glued = rest[..i].chars().last().is_some_and(|c| c.is_ascii_alphanumeric() || c == '_');
        rest = &rest[i + "crate::".len()..];
        if glued {
            continue;
        }
        if let Some(inner) = rest.strip_prefix('{') {
            let end = inner.find('}').unwrap_or(inner.len());
            heads.extend(identifiers(&inner[..end]));
        } else if let Some(first) = identifiers(rest).next() {
            if rest.starts_with(first) {
                heads.push(first);
            }
        }
    }
    heads
}

/// The module graph of the crate whose sources are in `src`.
fn module_graph(src: &Path) -> Graph {
    let root_file = ["lib.rs", "main.rs"].iter().map(|f| src.join(f)).find(|p| p.exists()).expect("a crate root");
    let root = code(&std::fs::read_to_string(&root_file).unwrap());
    let words: Vec<&str> = identifiers(&root).collect();
    let modules: BTreeSet<String> = words.windows(2).filter(|w| w[0] == "mod").map(|w| w[1].to_string()).collect();
    // `pub use module::{A, B};` in the root: A and B live in `module`.
    let mut defined_in = BTreeMap::new();
    for stmt in root.split(';') {
        let Some(tail) = stmt.trim().strip_prefix("pub use ") else { continue };
        let Some((module, items)) = tail.split_once("::") else { continue };
        if modules.contains(module.trim()) {
            for item in identifiers(items) {
                defined_in.entry(item.to_string()).or_insert_with(|| module.trim().to_string());
            }
        }
    }
    let mut files = Vec::new();
    rust_files(src, &mut files);
    let mut graph = Graph::new();
    for file in files {
        let rel = file.strip_prefix(src).unwrap();
        let first = rel.components().next().unwrap().as_os_str().to_str().unwrap();
        let module = first.strip_suffix(".rs").unwrap_or(first).to_string();
        if !modules.contains(&module) || file.file_name().is_some_and(|f| f == "tests.rs") {
            continue;
        }
        let text = code(&std::fs::read_to_string(&file).unwrap());
        let deps = graph.entry(module.clone()).or_default();
        for head in crate_path_heads(&text) {
            let target = if modules.contains(head) { Some(head.to_string()) } else { defined_in.get(head).cloned() };
            if let Some(t) = target.filter(|t| *t != module) {
                deps.insert(t);
            }
        }
    }
    graph
}

/// A cycle of `graph`, as the path `a → b → … → a`, if there is one.
fn find_cycle(graph: &Graph) -> Option<Vec<String>> {
    fn visit(v: &str, graph: &Graph, done: &mut BTreeSet<String>, path: &mut Vec<String>) -> Option<Vec<String>> {
        if let Some(i) = path.iter().position(|p| p == v) {
            let mut cycle = path[i..].to_vec();
            cycle.push(v.to_string());
            return Some(cycle);
        }
        if done.contains(v) {
            return None;
        }
        path.push(v.to_string());
        for w in graph.get(v).into_iter().flatten() {
            if let Some(c) = visit(w, graph, done, path) {
                return Some(c);
            }
        }
        path.pop();
        done.insert(v.to_string());
        None
    }
    let mut done = BTreeSet::new();
    graph.keys().find_map(|v| visit(v, graph, &mut done, &mut Vec::new()))
}

fn workspace_crates() -> Vec<PathBuf> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut srcs = vec![root.join("src"), root.join("fuzz/src"), root.join("python/src")];
    for entry in std::fs::read_dir(root.join("crates")).unwrap() {
        srcs.push(entry.unwrap().path().join("src"));
    }
    srcs.retain(|s| s.is_dir());
    srcs.sort();
    srcs
}

#[test]
fn no_crate_has_an_import_cycle_between_its_modules() {
    let crates = workspace_crates();
    assert!(crates.len() >= 9, "found only {crates:?}");
    for src in crates {
        let graph = module_graph(&src);
        if let Some(cycle) = find_cycle(&graph) {
            panic!("{}: its modules import each other: {}", src.display(), cycle.join(" → "));
        }
    }
}

/// The kernels run on plain slices (issue 26, item 4): the models convert themselves into the
/// kernels' flat types, never the other way round.
#[test]
fn mnreward_kernels_import_no_model_module() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("crates/mnreward/src");
    let graph = module_graph(&src);
    let kernels = &graph["kernels"];
    for model in ["caml", "encoder", "episode", "mn", "nn", "scorer", "state", "train"] {
        assert!(graph.contains_key(model), "mnreward has no module {model} any more; update this test");
        assert!(!kernels.contains(model), "mnreward's kernels import the model module {model}: {kernels:?}");
    }
    // The models do use them, so the graph was read at all.
    assert!(graph["encoder"].contains("kernels") && graph["train"].contains("kernels"), "{graph:?}");
}

/// The checker itself finds what it must: a cycle through a root re-export, a braced import, and
/// none in comments or test modules.
#[test]
fn the_checker_sees_cycles_through_reexports_and_ignores_comments_and_tests() {
    let dir = tempfile::tempdir().unwrap();
    let src = dir.path();
    std::fs::write(src.join("lib.rs"), "mod a;\nmod b;\nmod c;\npub use b::{Thing, Other};\n").unwrap();
    std::fs::write(src.join("a.rs"), "use crate::{Thing, c::X};\n// use crate::b::Gone;\n").unwrap();
    std::fs::write(src.join("b.rs"), "pub struct Thing;\npub struct Other;\nfn f() -> crate::a::Y { todo!() }\n").unwrap();
    std::fs::write(src.join("c.rs"), "pub struct X;\n#[cfg(test)]\nmod tests { use crate::a::Y; }\n").unwrap();
    let graph = module_graph(src);
    assert_eq!(graph["a"], BTreeSet::from(["b".to_string(), "c".to_string()]));
    assert!(graph["c"].is_empty(), "{graph:?}");
    let cycle = find_cycle(&graph).expect("a → b → a");
    assert_eq!(cycle.first(), cycle.last());
    assert!(cycle.contains(&"a".to_string()) && cycle.contains(&"b".to_string()), "{cycle:?}");
    std::fs::write(src.join("b.rs"), "pub struct Thing;\npub struct Other;\n").unwrap();
    assert_eq!(find_cycle(&module_graph(src)), None);
}
