//! The library's folders are its layers (docs/ARCHITECTURE.md): numerics,
//! model, scenario, run, studies, each importing only those below it, and
//! no module circle inside a layer. This reads the `crate::` paths of every
//! source file (comments left out) and fails on an upward import or a
//! circle, naming the file and the path.
use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// The layers, bottom first.
const LAYERS: [&str; 5] = ["numerics", "model", "scenario", "run", "studies"];

fn layer(name: &str) -> Option<usize> {
    LAYERS.iter().position(|l| *l == name)
}

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            rust_files(&p, out);
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
}

/// The module a source file belongs to, as `layer::module` (a folder's
/// `mod.rs` is the layer itself; a file below a module is that module).
fn module_of(src: &Path, file: &Path) -> Vec<String> {
    let rel = file.strip_prefix(src).unwrap();
    let mut parts: Vec<String> = rel
        .iter()
        .map(|c| c.to_string_lossy().trim_end_matches(".rs").to_string())
        .collect();
    if parts.last().is_some_and(|p| p == "mod") {
        parts.pop();
    }
    parts.truncate(2);
    parts
}

/// Every `crate::a::b` path in the code of `text` (comments removed), as
/// `[a, b]` (b empty when the path stops at a); `use crate::{a, b::c}`
/// groups are expanded.
fn strip_comments(text: &str) -> String {
    text.lines()
        .map(|l| match l.find("//") {
            Some(i) => &l[..i],
            None => l,
        })
        .collect::<Vec<_>>()
        .join("\n")
}

fn crate_paths(text: &str) -> Vec<[String; 2]> {
    let code = strip_comments(text);
    let ident = |s: &str| -> String {
        s.chars()
            .take_while(|c| c.is_alphanumeric() || *c == '_')
            .collect()
    };
    let mut out = Vec::new();
    for (i, _) in code.match_indices("crate::") {
        let rest = &code[i + "crate::".len()..];
        if let Some(group) = rest.strip_prefix('{') {
            // top-level items of the group
            let mut depth = 0;
            let mut item = String::new();
            for c in group.chars() {
                match c {
                    '{' => depth += 1,
                    '}' if depth == 0 => break,
                    '}' => depth -= 1,
                    ',' if depth == 0 => {
                        out.push(split(item.trim()));
                        item.clear();
                        continue;
                    }
                    _ => {}
                }
                item.push(c);
            }
            if !item.trim().is_empty() {
                out.push(split(item.trim()));
            }
        } else {
            let a = ident(rest);
            let after = rest[a.len()..].strip_prefix("::").unwrap_or("");
            if let Some(group) = after.strip_prefix('{') {
                // `crate::a::{b, c::d}`: each item of the group
                let end = group.find('}').unwrap_or(group.len());
                for item in group[..end].split(',') {
                    let b = ident(item.trim());
                    if !b.is_empty() {
                        out.push([a.clone(), b]);
                    }
                }
            } else {
                out.push([a, ident(after)]);
            }
        }
    }
    out
}

fn split(item: &str) -> [String; 2] {
    let mut it = item.split("::").map(|s| {
        s.trim()
            .chars()
            .take_while(|c| c.is_alphanumeric() || *c == '_')
            .collect::<String>()
    });
    [it.next().unwrap_or_default(), it.next().unwrap_or_default()]
}

#[test]
fn layers_import_only_the_layers_below_and_no_module_circles() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut files = Vec::new();
    for l in LAYERS {
        rust_files(&src.join(l), &mut files);
    }
    assert!(files.len() > 20, "the layers' sources: {}", files.len());
    let mut problems = Vec::new();
    let mut edges: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    for f in &files {
        let from = module_of(&src, f);
        let from_layer = layer(&from[0]).unwrap();
        let text = std::fs::read_to_string(f).unwrap();
        // `super::` paths could climb out of a layer unseen: a layer's
        // mod.rs has no `super::`, and no file climbs two levels
        let code = strip_comments(&text);
        let is_root = f.file_name().is_some_and(|n| n == "mod.rs") && from.len() == 1;
        if code.contains("super::super::") || (is_root && code.contains("super::")) {
            problems.push(format!(
                "{}: a `super::` path that leaves the layer; name the layer with `crate::`",
                f.display()
            ));
        }
        for [a, b] in crate_paths(&text) {
            let Some(to_layer) = layer(&a) else {
                problems.push(format!(
                    "{}: `crate::{a}` is not inside a layer",
                    f.display()
                ));
                continue;
            };
            if to_layer > from_layer {
                problems.push(format!(
                    "{}: imports `crate::{a}::{b}`, a layer above {}",
                    f.display(),
                    from[0]
                ));
            }
            if to_layer == from_layer {
                // the module imported: a file or folder of the layer, or
                // else an item of the layer's own mod.rs
                let sub = !b.is_empty()
                    && (src.join(&a).join(format!("{b}.rs")).exists()
                        || src.join(&a).join(&b).is_dir());
                let to = if sub { format!("{a}::{b}") } else { a.clone() };
                let node = from.join("::");
                if to != node {
                    edges.entry(node).or_default().insert(to);
                }
            }
        }
    }
    // a layer's mod.rs depends on a module of its layer where its code
    // names it (`links::…`, `use links::…`), not merely declares it
    for l in LAYERS {
        let root = std::fs::read_to_string(src.join(l).join("mod.rs")).unwrap();
        let code = strip_comments(&root);
        for f in &files {
            let m = module_of(&src, f);
            if m.len() == 2 && m[0] == l {
                let used = code.match_indices(&format!("{}::", m[1])).any(|(i, _)| {
                    !code[..i].ends_with(|c: char| c.is_alphanumeric() || c == '_' || c == ':')
                });
                if used {
                    edges.entry(l.to_string()).or_default().insert(m.join("::"));
                }
            }
        }
    }
    // circles among the modules of one layer (depth-first search)
    fn visit(
        n: &str,
        edges: &BTreeMap<String, BTreeSet<String>>,
        state: &mut BTreeMap<String, u8>,
        stack: &mut Vec<String>,
        found: &mut Vec<String>,
    ) {
        state.insert(n.to_string(), 1);
        stack.push(n.to_string());
        for m in edges.get(n).into_iter().flatten() {
            match state.get(m.as_str()).copied().unwrap_or(0) {
                0 => visit(m, edges, state, stack, found),
                1 => {
                    let i = stack.iter().position(|s| s == m).unwrap();
                    found.push(format!("{} → {m}", stack[i..].join(" → ")));
                }
                _ => {}
            }
        }
        stack.pop();
        state.insert(n.to_string(), 2);
    }
    let mut state = BTreeMap::new();
    let mut found = Vec::new();
    for n in edges.keys() {
        if state.get(n.as_str()).copied().unwrap_or(0) == 0 {
            visit(n, &edges, &mut state, &mut Vec::new(), &mut found);
        }
    }
    problems.extend(found.into_iter().map(|c| format!("import circle: {c}")));
    assert!(problems.is_empty(), "{}", problems.join("\n"));
}

#[test]
fn the_crate_root_holds_only_the_layers() {
    let lib =
        std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("src/lib.rs")).unwrap();
    let mods: Vec<&str> = lib
        .lines()
        .filter_map(|l| l.trim().strip_prefix("pub mod "))
        .map(|m| m.trim_end_matches(';'))
        .collect();
    let mut mods = mods;
    mods.sort();
    let mut layers = LAYERS.to_vec();
    layers.sort();
    assert_eq!(
        mods, layers,
        "src/lib.rs declares the layers and nothing else"
    );
}
