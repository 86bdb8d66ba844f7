//! The house rules that no compiler checks (docs/ARCHITECTURE.md §2): no module of a crate
//! imports, directly or around a loop, a module that imports it back; the CPU crates link no
//! Vulkan. Both are read from the source, so a change that breaks them fails here with the loop
//! or the dependency named.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// Every crate of the workspace, by its folder.
const CRATES: [&str; 8] =
    ["render_graph", "scene", "htex", "uv", "engine", "bench", "viewer", "tools"];

/// The crates an asset pipeline or a build farm runs without a GPU: none may depend on Vulkan,
/// directly or through another workspace crate.
const CPU_CRATES: [&str; 3] = ["scene", "htex", "uv"];

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.is_dir() {
            rust_files(&path, out);
        } else if path.extension().is_some_and(|e| e == "rs") {
            out.push(path);
        }
    }
}

/// The module path of a file under `src` (`a/b.rs` and `a/b/mod.rs` are `a::b`; `lib.rs` is
/// the crate root, the empty path).
fn module_of(src: &Path, file: &Path) -> Vec<String> {
    let rel = file.strip_prefix(src).unwrap().with_extension("");
    let mut parts: Vec<String> = rel.iter().map(|p| p.to_string_lossy().into_owned()).collect();
    if matches!(parts.last().map(String::as_str), Some("mod" | "lib" | "main")) {
        parts.pop();
    }
    parts
}

/// The module a path inside the crate names: the longest prefix of `path` that is a module.
fn resolve(modules: &BTreeSet<Vec<String>>, path: &[String]) -> Option<Vec<String>> {
    (1..=path.len()).rev().map(|n| path[..n].to_vec()).find(|p| modules.contains(p))
}

/// Every `crate::a::b…` path a file names (in code or in a doc link), and every `super::x` path
/// resolved against the file's own module, braces expanded one level (`crate::{a, b::c}`).
fn named_paths(text: &str, module: &[String]) -> Vec<Vec<String>> {
    let mut out = Vec::new();
    // The module `super` names: the parent of the file's module (`a/b.rs` and `a/b/mod.rs` are
    // both module `a::b`, whose `super` is `a`).
    let parent: Vec<String> = module[..module.len().saturating_sub(1)].to_vec();
    for (prefix, base) in [("crate::", Vec::new()), ("super::", parent)] {
        let mut rest = text;
        while let Some(at) = rest.find(prefix) {
            let before = rest[..at].chars().last();
            rest = &rest[at + prefix.len()..];
            if before.is_some_and(|c| c.is_alphanumeric() || c == '_') {
                continue; // `$crate::`, `mycrate::`
            }
            let tail: String =
                rest.chars().take_while(|c| c.is_alphanumeric() || "_:{}, ".contains(*c)).collect();
            let tail = tail.trim_end_matches([',', ' ', ':']);
            let mut paths: Vec<String> = Vec::new();
            if let Some(open) = tail.find('{') {
                let head = tail[..open].trim_end_matches(':');
                let inner = tail[open + 1..].split('}').next().unwrap_or("");
                for item in inner.split(',') {
                    let item = item.trim();
                    if !item.is_empty() {
                        paths.push(if head.is_empty() {
                            item.to_string()
                        } else {
                            format!("{head}::{item}")
                        });
                    }
                }
            } else {
                paths.push(tail.split(' ').next().unwrap_or("").to_string());
            }
            for p in paths {
                let mut full = base.clone();
                full.extend(
                    p.split("::").filter(|s| !s.is_empty() && *s != "self").map(str::to_string),
                );
                out.push(full);
            }
        }
    }
    out
}

/// The module graph of one crate: module → the modules it names.
fn module_graph(crate_dir: &str) -> BTreeMap<Vec<String>, BTreeSet<Vec<String>>> {
    let src = root().join(crate_dir).join("src");
    let mut files = Vec::new();
    rust_files(&src, &mut files);
    let modules: BTreeSet<Vec<String>> = files.iter().map(|f| module_of(&src, f)).collect();
    let mut graph = BTreeMap::new();
    for f in &files {
        let module = module_of(&src, f);
        let text = std::fs::read_to_string(f).unwrap();
        // A file's unit tests see the file itself through `super::*`: not an edge.
        let text = text.split("#[cfg(test)]").next().unwrap_or(&text);
        let mut to = BTreeSet::new();
        for p in named_paths(text, &module) {
            if let Some(m) = resolve(&modules, &p) {
                // A module naming its own submodules or its parent's declarations (the crate
                // root declares every module) is the tree, not an import.
                if m != module && !m.is_empty() && !m.starts_with(&module[..]) {
                    to.insert(m);
                }
            }
        }
        graph.insert(module, to);
    }
    graph
}

/// A loop of modules, when there is one (depth-first search for a back edge).
fn find_cycle(graph: &BTreeMap<Vec<String>, BTreeSet<Vec<String>>>) -> Option<Vec<String>> {
    fn visit(
        n: &Vec<String>,
        g: &BTreeMap<Vec<String>, BTreeSet<Vec<String>>>,
        state: &mut BTreeMap<Vec<String>, u8>,
        stack: &mut Vec<Vec<String>>,
    ) -> Option<Vec<String>> {
        state.insert(n.clone(), 1);
        stack.push(n.clone());
        for m in g.get(n).into_iter().flatten() {
            match state.get(m).copied().unwrap_or(0) {
                1 => {
                    let from = stack.iter().position(|s| s == m).unwrap();
                    let mut names: Vec<String> =
                        stack[from..].iter().map(|p| p.join("::")).collect();
                    names.push(m.join("::"));
                    return Some(names);
                }
                0 => {
                    if let Some(c) = visit(m, g, state, stack) {
                        return Some(c);
                    }
                }
                _ => {}
            }
        }
        stack.pop();
        state.insert(n.clone(), 2);
        None
    }
    let mut state = BTreeMap::new();
    for n in graph.keys() {
        if state.get(n).copied().unwrap_or(0) == 0 {
            if let Some(c) = visit(n, graph, &mut state, &mut Vec::new()) {
                return Some(c);
            }
        }
    }
    None
}

#[test]
fn no_module_imports_a_module_that_imports_it_back() {
    for c in CRATES {
        let graph = module_graph(c);
        assert!(graph.len() > 1, "{c}: no modules read");
        if let Some(cycle) = find_cycle(&graph) {
            panic!("{c}: modules in a loop: {}", cycle.join(" → "));
        }
    }
}

#[test]
fn the_cycle_check_finds_a_loop() {
    // The same reading on a made-up pair that name each other (and a doc link): a loop.
    let modules: BTreeSet<Vec<String>> = [vec!["a".to_string()], vec!["b".to_string()]].into();
    let a = named_paths("use crate::b::Thing;", &["a".into()]);
    let b = named_paths("/// see [`crate::a::f`]\nfn g() {}", &["b".into()]);
    let mut graph = BTreeMap::new();
    graph.insert(
        vec!["a".to_string()],
        a.iter().filter_map(|p| resolve(&modules, p)).collect::<BTreeSet<_>>(),
    );
    graph.insert(
        vec!["b".to_string()],
        b.iter().filter_map(|p| resolve(&modules, p)).collect::<BTreeSet<_>>(),
    );
    assert_eq!(find_cycle(&graph), Some(vec!["a".to_string(), "b".to_string(), "a".to_string()]));
    graph.get_mut(&vec!["b".to_string()]).unwrap().clear();
    assert_eq!(find_cycle(&graph), None);
    // Braces and `super::` resolve too.
    assert_eq!(
        named_paths("use crate::{x, y::z};", &[]),
        [vec!["x".to_string()], vec!["y".to_string(), "z".to_string()]]
    );
    assert_eq!(
        named_paths("use super::mesh::HalfedgeMesh;", &["gpu".into(), "pipeline".into()]),
        [vec!["gpu".to_string(), "mesh".into(), "HalfedgeMesh".into()]]
    );
}

/// The workspace crates `crate_dir` depends on, and whether it names a Vulkan crate itself.
fn manifest_deps(crate_dir: &str) -> (Vec<String>, Vec<String>) {
    let text = std::fs::read_to_string(root().join(crate_dir).join("Cargo.toml")).unwrap();
    let deps = text.split("[dependencies]").nth(1).unwrap_or("").split("\n[").next().unwrap_or("");
    let names: Vec<String> = deps
        .lines()
        .filter_map(|l| l.split(['=', '.']).next())
        .map(|n| n.trim().to_string())
        .filter(|n| !n.is_empty() && !n.starts_with('#'))
        .collect();
    let vulkan = names
        .iter()
        .filter(|n| {
            ["ash", "ash-window", "gpu-allocator", "shadel-rg", "shadel-engine"]
                .contains(&n.as_str())
        })
        .cloned()
        .collect();
    let workspace = names.into_iter().filter(|n| n.starts_with("shadel-")).collect();
    (workspace, vulkan)
}

#[test]
fn cpu_crates_link_no_vulkan() {
    let dir_of = |name: &str| name.trim_start_matches("shadel-").to_string();
    for c in CPU_CRATES {
        let mut todo = vec![c.to_string()];
        let mut seen = BTreeSet::new();
        while let Some(d) = todo.pop() {
            if !seen.insert(d.clone()) {
                continue;
            }
            let (workspace, vulkan) = manifest_deps(&d);
            assert!(vulkan.is_empty(), "{c} depends on Vulkan through {d}: {vulkan:?}");
            todo.extend(workspace.iter().map(|w| dir_of(w)));
        }
    }
    // The check reads what it should: the engine does name ash.
    assert!(manifest_deps("engine").1.contains(&"ash".to_string()));
}

/// A shader's comments name their Rust twins by module path (`shadel_engine::reference::path`);
/// each path's modules must exist, so a moved module cannot leave its shader pointing nowhere.
#[test]
fn shaders_name_twins_that_exist() {
    let crates = [
        ("shadel_engine", "engine"),
        ("shadel_htex", "htex"),
        ("shadel_scene", "scene"),
        ("shadel_uv", "uv"),
        ("shadel_rg", "render_graph"),
    ];
    let mut shaders = Vec::new();
    let mut dirs = vec![root().join("shaders_glsl")];
    while let Some(dir) = dirs.pop() {
        for entry in std::fs::read_dir(dir).unwrap() {
            let path = entry.unwrap().path();
            if path.is_dir() {
                dirs.push(path);
            } else {
                shaders.push(path);
            }
        }
    }
    let mut checked = 0;
    for shader in shaders {
        let text = std::fs::read_to_string(&shader).unwrap();
        for (name, dir) in crates {
            let modules: BTreeSet<Vec<String>> = {
                let src = root().join(dir).join("src");
                let mut files = Vec::new();
                rust_files(&src, &mut files);
                files.iter().map(|f| module_of(&src, f)).collect()
            };
            for (at, _) in text.match_indices(&format!("{name}::")) {
                let rest = &text[at + name.len() + 2..];
                let first: String =
                    rest.chars().take_while(|c| c.is_ascii_lowercase() || *c == '_').collect();
                // The first segment is a module (items of the crate root start upper-case).
                if first.is_empty() {
                    continue;
                }
                checked += 1;
                assert!(
                    modules.contains(&vec![first.clone()]),
                    "{} names `{name}::{first}`, which is no module of {dir}/",
                    shader.display()
                );
            }
        }
    }
    assert!(checked > 10, "only {checked} twin paths found in the shaders' comments");
}
