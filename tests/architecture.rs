//! The shape of the source tree, as docs/ARCHITECTURE.md states it: no import cycle between
//! files of `src/`, `unsafe` only under `src/simd/` and each use of it with its contract, one
//! splitmix64 generator, and no document cited that the repository does not hold.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// Every file below `dir` whose name ends in `ext`, skipping `target` directories.
fn files(dir: &Path, ext: &str, out: &mut Vec<PathBuf>) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for entry in entries.flatten() {
        let path = entry.path();
        if path.is_dir() {
            if path
                .file_name()
                .is_some_and(|n| n != "target" && n != ".git")
            {
                files(&path, ext, out);
            }
        } else if path.to_string_lossy().ends_with(ext) {
            out.push(path);
        }
    }
}

/// The text with `//` and `/* */` comments blanked (string contents are kept; the tree has
/// no `//` inside strings that matters here).
fn strip_comments(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    let mut chars = text.chars().peekable();
    let (mut in_string, mut depth) = (false, 0usize);
    while let Some(c) = chars.next() {
        if depth > 0 {
            if c == '*' && chars.peek() == Some(&'/') {
                chars.next();
                depth -= 1;
            } else if c == '/' && chars.peek() == Some(&'*') {
                chars.next();
                depth += 1;
            } else if c == '\n' {
                out.push('\n');
            }
            continue;
        }
        if in_string {
            out.push(c);
            if c == '\\' {
                if let Some(n) = chars.next() {
                    out.push(n);
                }
            } else if c == '"' {
                in_string = false;
            }
            continue;
        }
        match c {
            '"' => {
                in_string = true;
                out.push(c);
            }
            '/' if chars.peek() == Some(&'/') => {
                for n in chars.by_ref() {
                    if n == '\n' {
                        out.push('\n');
                        break;
                    }
                }
            }
            '/' if chars.peek() == Some(&'*') => {
                chars.next();
                depth = 1;
            }
            _ => out.push(c),
        }
    }
    out
}

/// The module path of a file of `src/` (`src/simd/lanes/mod.rs` → `["simd", "lanes"]`).
fn module_of(src: &Path, file: &Path) -> Vec<String> {
    let rel = file.strip_prefix(src).unwrap().with_extension("");
    let mut parts: Vec<String> = rel
        .iter()
        .map(|p| p.to_string_lossy().into_owned())
        .collect();
    if matches!(
        parts.last().map(String::as_str),
        Some("mod" | "lib" | "main")
    ) {
        parts.pop();
    }
    parts
}

/// The paths a `use` tree names: `a::{b, c::{d, e}}` → `a::b`, `a::c::d`, `a::c::e`.
fn expand_use_tree(tree: &str) -> Vec<String> {
    let tree: String = tree.chars().filter(|c| !c.is_whitespace()).collect();
    let Some(open) = tree.find('{') else {
        return vec![tree];
    };
    let (prefix, rest) = (&tree[..open], &tree[open + 1..tree.len() - 1]);
    let mut items = Vec::new();
    let (mut depth, mut start) = (0, 0);
    for (i, c) in rest.char_indices() {
        match c {
            '{' => depth += 1,
            '}' => depth -= 1,
            ',' if depth == 0 => {
                items.push(&rest[start..i]);
                start = i + 1;
            }
            _ => {}
        }
    }
    items.push(&rest[start..]);
    items
        .into_iter()
        .filter(|item| !item.is_empty())
        .flat_map(|item| expand_use_tree(&format!("{prefix}{item}")))
        .collect()
}

/// The files of `src/` each file imports from (through `crate::`, `super::` and `self::`
/// paths in `use` items and in code; test modules at the end of a file, comments and a
/// parent's declarations and re-exports of its own children do not count).
fn import_graph() -> BTreeMap<Vec<String>, BTreeSet<Vec<String>>> {
    let src = repo().join("src");
    let mut paths = Vec::new();
    files(&src, ".rs", &mut paths);
    let modules: BTreeMap<Vec<String>, PathBuf> = paths
        .iter()
        .map(|p| (module_of(&src, p), p.clone()))
        .collect();
    let resolve = |path: &[String]| -> Option<Vec<String>> {
        (0..=path.len())
            .rev()
            .map(|n| path[..n].to_vec())
            .find(|m| modules.contains_key(m))
    };
    let mut graph = BTreeMap::new();
    for (module, file) in &modules {
        let text = strip_comments(&std::fs::read_to_string(file).unwrap());
        let text = match text.find("#[cfg(test)]\nmod ") {
            Some(i) => text[..i].to_string(),
            None => text,
        };
        let is_dir_module = file
            .file_name()
            .is_some_and(|n| n == "mod.rs" || n == "lib.rs" || n == "main.rs");
        let mut referenced = Vec::new();
        for statement in text.split(';') {
            if let Some(i) = statement.find("use ") {
                let is_item = i == 0 || !statement.as_bytes()[i - 1].is_ascii_alphanumeric();
                if is_item {
                    referenced.extend(expand_use_tree(&statement[i + 4..]));
                }
            }
        }
        let bytes = text.as_bytes();
        for key in ["crate::", "super::", "self::"] {
            let mut from = 0;
            while let Some(i) = text[from..].find(key) {
                let at = from + i;
                from = at + key.len();
                if at > 0 && (bytes[at - 1].is_ascii_alphanumeric() || bytes[at - 1] == b'_') {
                    continue;
                }
                let end = text[at..]
                    .find(|c: char| !(c.is_alphanumeric() || c == '_' || c == ':'))
                    .map_or(text.len(), |e| at + e);
                referenced.push(text[at..end].to_string());
            }
        }
        let mut targets = BTreeSet::new();
        for path in referenced {
            let segments: Vec<String> = path
                .split("::")
                .filter(|s| !s.is_empty())
                .map(str::to_string)
                .collect();
            let Some(first) = segments.first() else {
                continue;
            };
            // `super` of a file module is its directory's module; of `dir/mod.rs`, the parent.
            let base: Vec<String> = if is_dir_module {
                module.clone()
            } else {
                module[..module.len().saturating_sub(1)].to_vec()
            };
            let absolute = match first.as_str() {
                "crate" => segments[1..].to_vec(),
                "self" => module
                    .iter()
                    .cloned()
                    .chain(segments[1..].iter().cloned())
                    .collect(),
                "super" => {
                    let ups = segments.iter().take_while(|s| *s == "super").count();
                    let keep = (if is_dir_module {
                        base.len()
                    } else {
                        base.len() + 1
                    })
                    .saturating_sub(ups);
                    module[..keep.min(module.len())]
                        .iter()
                        .cloned()
                        .chain(segments[ups..].iter().cloned())
                        .collect()
                }
                _ => continue,
            };
            if let Some(target) = resolve(&absolute) {
                if &target != module {
                    targets.insert(target);
                }
            }
        }
        graph.insert(module.clone(), targets);
    }
    graph
}

#[test]
fn no_import_cycle_between_files() {
    let graph = import_graph();
    assert!(graph.len() > 50, "only {} files found", graph.len());
    // Depth-first search for a back edge; report the cycle it closes.
    fn visit(
        node: &Vec<String>,
        graph: &BTreeMap<Vec<String>, BTreeSet<Vec<String>>>,
        state: &mut BTreeMap<Vec<String>, u8>,
        stack: &mut Vec<Vec<String>>,
        cycles: &mut Vec<String>,
    ) {
        state.insert(node.clone(), 1);
        stack.push(node.clone());
        for next in &graph[node] {
            match state.get(next).copied().unwrap_or(0) {
                0 => visit(next, graph, state, stack, cycles),
                1 => {
                    let i = stack.iter().position(|m| m == next).unwrap();
                    let names: Vec<String> = stack[i..]
                        .iter()
                        .chain([next])
                        .map(|m| m.join("/"))
                        .collect();
                    cycles.push(names.join(" -> "));
                }
                _ => {}
            }
        }
        stack.pop();
        state.insert(node.clone(), 2);
    }
    let (mut state, mut cycles) = (BTreeMap::new(), Vec::new());
    for node in graph.keys() {
        if !state.contains_key(node) {
            visit(node, &graph, &mut state, &mut Vec::new(), &mut cycles);
        }
    }
    assert!(
        cycles.is_empty(),
        "import cycles between files: {cycles:#?}"
    );
}

#[test]
fn import_graph_sees_the_imports_it_must() {
    // The graph is not empty by accident: known edges are present.
    let graph = import_graph();
    let edge = |a: &str, b: &str| {
        let key = |s: &str| s.split('/').map(str::to_string).collect::<Vec<_>>();
        graph[&key(a)].contains(&key(b))
    };
    assert!(edge("render/packet", "render/reads"));
    assert!(edge("simd/lanes/slab", "simd/gather"));
    assert!(edge("simd/lanes/slab", "tables"));
    assert!(!edge("tables", "simd"), "tables knows nothing of SIMD");
}

/// Every `unsafe` token of `src/` is under `src/simd/`; each `unsafe fn` documents its
/// contract (`# Safety`) and each `unsafe` block is preceded by a `SAFETY:` comment.
#[test]
fn unsafe_only_under_simd_and_each_with_its_contract() {
    let src = repo().join("src");
    let mut paths = Vec::new();
    files(&src, ".rs", &mut paths);
    let mut found = 0;
    for path in paths {
        let raw = std::fs::read_to_string(&path).unwrap();
        let code = strip_comments(&raw);
        let raw_lines: Vec<&str> = raw.lines().collect();
        for (n, line) in code.lines().enumerate() {
            let Some(i) = line.find("unsafe") else {
                continue;
            };
            let word = |j: usize| {
                line.as_bytes()
                    .get(j)
                    .is_some_and(|b| b.is_ascii_alphanumeric() || *b == b'_')
            };
            if word(i + 6) || (i > 0 && word(i - 1)) || line.contains('"') {
                continue;
            }
            found += 1;
            let rel = path.strip_prefix(repo()).unwrap().display().to_string();
            assert!(
                rel.starts_with("src/simd/"),
                "{rel}:{}: unsafe outside src/simd/",
                n + 1
            );
            let before = &raw_lines[n.saturating_sub(8)..n];
            if line[i..].starts_with("unsafe fn") {
                assert!(
                    before.iter().any(|l| l.trim() == "/// # Safety"),
                    "{rel}:{}: unsafe fn without a # Safety section",
                    n + 1
                );
            } else if !line.contains("unsafe_op_in_unsafe_fn") {
                let here = raw_lines[n];
                assert!(
                    before.iter().chain([&here]).any(|l| l.contains("SAFETY:")),
                    "{rel}:{}: unsafe block without a SAFETY: comment",
                    n + 1
                );
            }
        }
    }
    assert!(found > 0, "no unsafe found at all: the scan is broken");
}

/// One splitmix64 generator in the repository (`src/reference/rng.rs`): tests, benches and
/// the fuzz targets use it through `skyscatter::testing`.
#[test]
fn one_splitmix64() {
    let mut paths = Vec::new();
    for dir in ["src", "tests", "benches", "fuzz"] {
        files(&repo().join(dir), ".rs", &mut paths);
    }
    let golden_gamma = "9e3779b97f4a7c15";
    let copies: Vec<String> = paths
        .iter()
        .filter(|p| {
            let text = strip_comments(&std::fs::read_to_string(p).unwrap()).to_lowercase();
            text.replace('_', "").contains(&format!("0x{golden_gamma}"))
        })
        .map(|p| p.strip_prefix(repo()).unwrap().display().to_string())
        .collect();
    assert_eq!(copies, ["src/reference/rng.rs"], "splitmix64 copies");
}

/// Every Markdown document the code and the documents name exists in the repository.
#[test]
fn no_document_cited_outside_the_repository() {
    let root = repo();
    let mut paths = Vec::new();
    for dir in ["src", "tests", "benches", "fuzz", "docs", ".ci"] {
        files(&root.join(dir), ".rs", &mut paths);
        files(&root.join(dir), ".md", &mut paths);
    }
    paths.push(root.join("README.md"));
    let mut docs = Vec::new();
    files(&root, ".md", &mut docs);
    let names: BTreeSet<String> = docs
        .iter()
        .filter_map(|p| p.file_name().map(|n| n.to_string_lossy().into_owned()))
        .collect();
    let mut missing = Vec::new();
    for path in &paths {
        let text = std::fs::read_to_string(path).unwrap_or_default();
        for (i, _) in text.match_indices(".md") {
            let start = text[..i]
                .rfind(|c: char| !(c.is_alphanumeric() || "_-./".contains(c)))
                .map_or(0, |s| s + 1);
            let cited = &text[start..i + 3];
            let name = cited.rsplit('/').next().unwrap_or(cited);
            let file_name_like =
                name.len() > 3 && name.chars().next().is_some_and(char::is_alphanumeric);
            if file_name_like && !names.contains(name) && !root.join(cited).exists() {
                missing.push(format!(
                    "{}: {cited}",
                    path.strip_prefix(&root).unwrap().display()
                ));
            }
        }
    }
    assert!(
        missing.is_empty(),
        "documents cited but not in the repository: {missing:#?}"
    );
}
