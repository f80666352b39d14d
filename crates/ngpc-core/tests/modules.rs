//! The core crate's module graph, read from its source: which top-level module (a file or
//! folder directly under `src/`) names which other one through a `crate::X` path (a `use
//! crate::X`, a `use crate::{X, …}`, a `crate::X::…` or `$crate::X::…` in code; comments are
//! not code and are skipped). Two checks: no cycle among the top-level modules, and the layer
//! table in `src/lib.rs`'s docs is that graph (each module's row lists exactly what it uses,
//! and everything it uses sits in a lower layer).

use std::collections::{BTreeMap, BTreeSet};
use std::fs;
use std::path::{Path, PathBuf};

/// One reference: the module it goes to, and where it is written.
#[derive(Clone, Debug)]
struct Edge {
    to: String,
    at: String,
}

fn src() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("src")
}

/// Every `.rs` file under `dir`, sorted.
fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    let mut entries: Vec<_> = fs::read_dir(dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|e| e.expect("a directory entry").path())
        .collect();
    entries.sort();
    for p in entries {
        if p.is_dir() {
            rust_files(&p, out);
        } else if p.extension().is_some_and(|e| e == "rs") {
            out.push(p);
        }
    }
}

/// The top-level modules: `src/X.rs` and `src/X/` (lib.rs is the root, not a module).
fn top_level_modules() -> BTreeSet<String> {
    fs::read_dir(src())
        .expect("src/")
        .map(|e| e.expect("a directory entry").path())
        .filter_map(|p| {
            let stem = p.file_stem()?.to_str()?.to_string();
            (p.is_dir() || p.extension().is_some_and(|e| e == "rs")).then_some(stem)
        })
        .filter(|m| m != "lib")
        .collect()
}

/// The line with its comment cut off (a `//` outside a string literal; good enough for this
/// crate, whose strings hold no `crate::`).
fn code_of(line: &str) -> &str {
    let mut in_str = false;
    let b = line.as_bytes();
    let mut i = 0;
    while i < b.len() {
        match b[i] {
            b'\\' if in_str => i += 1,
            b'"' => in_str = !in_str,
            b'/' if !in_str && b.get(i + 1) == Some(&b'/') => return &line[..i],
            _ => {}
        }
        i += 1;
    }
    line
}

/// The top-level names a line's `crate::` paths start with (`crate::{a, b::c}` gives a and b).
fn crate_paths(code: &str) -> Vec<String> {
    let mut names = Vec::new();
    let mut rest = code;
    while let Some(i) = rest.find("crate::") {
        // `$crate::` counts, `ngpc_core_crate::` or `mycrate::` would not.
        let before = rest[..i].chars().next_back();
        let after = &rest[i + "crate::".len()..];
        rest = after;
        if before.is_some_and(|c| c.is_alphanumeric() || c == '_') {
            continue;
        }
        let ident = |s: &str| -> String {
            s.trim_start()
                .chars()
                .take_while(|c| c.is_alphanumeric() || *c == '_')
                .collect()
        };
        if let Some(group) = after.strip_prefix('{') {
            // The first name of each top-level item of the group.
            let mut depth = 0;
            let mut item_start = true;
            for (j, c) in group.char_indices() {
                match c {
                    '{' => depth += 1,
                    '}' if depth == 0 => break,
                    '}' => depth -= 1,
                    ',' if depth == 0 => item_start = true,
                    c if item_start && !c.is_whitespace() => {
                        names.push(ident(&group[j..]));
                        item_start = false;
                    }
                    _ => {}
                }
            }
        } else {
            names.push(ident(after));
        }
    }
    names
}

/// Module → the modules it names, with where.
fn graph() -> BTreeMap<String, Vec<Edge>> {
    let modules = top_level_modules();
    let mut files = Vec::new();
    rust_files(&src(), &mut files);
    let mut g: BTreeMap<String, Vec<Edge>> = modules.iter().map(|m| (m.clone(), vec![])).collect();
    for file in files {
        let rel = file.strip_prefix(src()).expect("under src/");
        let from = rel
            .components()
            .next()
            .and_then(|c| Path::new(c.as_os_str()).file_stem())
            .and_then(|s| s.to_str())
            .expect("a file name")
            .to_string();
        if from == "lib" {
            continue;
        }
        let text = fs::read_to_string(&file).expect("a source file");
        for (n, line) in text.lines().enumerate() {
            for to in crate_paths(code_of(line)) {
                if to != from && modules.contains(&to) {
                    g.get_mut(&from).expect("a module").push(Edge {
                        to,
                        at: format!("src/{}:{}", rel.display(), n + 1),
                    });
                }
            }
        }
    }
    g
}

/// A cycle through the graph, as the edges that make it, if there is one.
fn find_cycle(g: &BTreeMap<String, Vec<Edge>>) -> Option<Vec<(String, Edge)>> {
    fn visit(
        m: &str,
        g: &BTreeMap<String, Vec<Edge>>,
        path: &mut Vec<(String, Edge)>,
        done: &mut BTreeSet<String>,
    ) -> Option<Vec<(String, Edge)>> {
        for e in &g[m] {
            if let Some(start) = path.iter().position(|(from, _)| *from == e.to) {
                let mut cycle = path[start..].to_vec();
                cycle.push((m.to_string(), e.clone()));
                return Some(cycle);
            }
            if e.to == m || done.contains(&e.to) {
                continue;
            }
            path.push((m.to_string(), e.clone()));
            if let Some(c) = visit(&e.to, g, path, done) {
                return Some(c);
            }
            path.pop();
        }
        done.insert(m.to_string());
        None
    }
    let mut done = BTreeSet::new();
    for m in g.keys() {
        if !done.contains(m)
            && let Some(c) = visit(m, g, &mut Vec::new(), &mut done)
        {
            return Some(c);
        }
    }
    None
}

/// The modules that reach each other (the strongly connected components with more than one
/// module), each with the edges among its members (the first place each is written).
fn tangles(g: &BTreeMap<String, Vec<Edge>>) -> Vec<Vec<(String, Edge)>> {
    let reach = |from: &str| -> BTreeSet<String> {
        let mut seen = BTreeSet::new();
        let mut todo = vec![from.to_string()];
        while let Some(m) = todo.pop() {
            for e in &g[&m] {
                if seen.insert(e.to.clone()) {
                    todo.push(e.to.clone());
                }
            }
        }
        seen
    };
    let reaches: BTreeMap<&String, BTreeSet<String>> = g.keys().map(|m| (m, reach(m))).collect();
    let mut placed = BTreeSet::new();
    let mut out = Vec::new();
    for m in g.keys() {
        if placed.contains(m) || !reaches[m].contains(m) {
            continue;
        }
        let members: BTreeSet<&String> = g
            .keys()
            .filter(|o| reaches[m].contains(*o) && reaches[*o].contains(m))
            .collect();
        let mut edges: Vec<(String, Edge)> = Vec::new();
        for from in &members {
            for e in &g[*from] {
                let seen = edges.iter().any(|(f, x)| f == *from && x.to == e.to);
                if members.contains(&e.to) && !seen {
                    edges.push(((*from).clone(), e.clone()));
                }
            }
        }
        placed.extend(members.into_iter().cloned());
        out.push(edges);
    }
    out
}

#[test]
fn the_top_level_modules_form_no_cycle() {
    let g = graph();
    if let Some(cycle) = find_cycle(&g) {
        let line = |(from, e): &(String, Edge)| format!("\n  {from} -> {} ({})", e.to, e.at);
        let mut text: String = cycle.iter().map(line).collect();
        for (i, tangle) in tangles(&g).iter().enumerate() {
            text.push_str(&format!("\nmodules that reach each other ({}):", i + 1));
            text.extend(tangle.iter().map(line));
        }
        panic!("the core crate's modules import each other in a circle:{text}");
    }
}

#[test]
fn the_scanner_sees_every_kind_of_reference() {
    // Cases the graph is read from, and what is not a reference.
    assert_eq!(crate_paths("use crate::ad::Scalar;"), ["ad"]);
    assert_eq!(
        crate_paths("use crate::{dims::MAX_STATE, math, model::{A, B}};"),
        ["dims", "math", "model"]
    );
    assert_eq!(crate_paths("$crate::ad::derivatives::<Self, 2, 2>"), ["ad"]);
    assert_eq!(
        crate_paths("x: &[crate::ad::Dual], y: crate::echo::Num(v)"),
        ["ad", "echo"]
    );
    assert!(crate_paths("use ngpc_testbed_crate::x; mycrate::y").is_empty());
    assert_eq!(code_of("let a = 1; // crate::model"), "let a = 1; ");
    assert_eq!(code_of("/// [`crate::model`]"), "");
    assert_eq!(
        code_of(r#"let s = "a // b"; crate::ad"#),
        r#"let s = "a // b"; crate::ad"#
    );
    // A cycle is found and printed edge by edge; a chain is not a cycle.
    let edge = |to: &str| Edge {
        to: to.to_string(),
        at: String::new(),
    };
    let mut g: BTreeMap<String, Vec<Edge>> = BTreeMap::new();
    g.insert("a".into(), vec![edge("b")]);
    g.insert("b".into(), vec![edge("c")]);
    g.insert("c".into(), vec![]);
    assert!(find_cycle(&g).is_none());
    g.get_mut("c").unwrap().push(edge("a"));
    let names: Vec<_> = find_cycle(&g)
        .expect("a -> b -> c -> a")
        .into_iter()
        .map(|(f, e)| format!("{f}->{}", e.to))
        .collect();
    assert_eq!(names, ["a->b", "b->c", "c->a"]);
    // d reaches the circle but is not in it.
    g.insert("d".into(), vec![edge("a")]);
    let tangle: Vec<_> = tangles(&g)[0]
        .iter()
        .map(|(f, e)| format!("{f}->{}", e.to))
        .collect();
    assert_eq!(tangle, ["a->b", "b->c", "c->a"]);
    assert_eq!(tangles(&g).len(), 1);
}

/// The layer table of lib.rs's docs: rows `//! | layer | `module`, … | uses |`, the uses a
/// comma-separated list of module names (or `—`).
fn layer_table() -> Vec<(usize, String, BTreeSet<String>)> {
    let lib = fs::read_to_string(src().join("lib.rs")).expect("src/lib.rs");
    let mut rows = Vec::new();
    for line in lib.lines() {
        let Some(row) = line.strip_prefix("//! |") else {
            continue;
        };
        let cells: Vec<&str> = row.split('|').map(str::trim).collect();
        let Ok(layer) = cells[0].parse::<usize>() else {
            continue;
        };
        let names = |cell: &str| -> Vec<String> {
            cell.split(',')
                .map(|s| s.trim().trim_matches('`').to_string())
                .filter(|s| !s.is_empty() && s != "—")
                .collect()
        };
        let uses: BTreeSet<String> = names(cells[2]).into_iter().collect();
        for m in names(cells[1]) {
            rows.push((layer, m, uses.clone()));
        }
    }
    rows
}

#[test]
fn the_layer_table_in_lib_rs_is_the_module_graph() {
    let g = graph();
    let rows = layer_table();
    let layer_of: BTreeMap<&str, usize> = rows.iter().map(|(l, m, _)| (m.as_str(), *l)).collect();
    let mut wrong = Vec::new();
    for m in g.keys() {
        if !layer_of.contains_key(m.as_str()) {
            wrong.push(format!("module `{m}` is not in the table"));
        }
    }
    for (layer, m, uses) in &rows {
        let Some(edges) = g.get(m) else {
            wrong.push(format!("the table's `{m}` is not a module under src/"));
            continue;
        };
        let actual: BTreeSet<String> = edges.iter().map(|e| e.to.clone()).collect();
        if &actual != uses {
            wrong.push(format!("`{m}` uses {actual:?}, the table says {uses:?}"));
        }
        for e in edges {
            if layer_of.get(e.to.as_str()).is_some_and(|l| l >= layer) {
                wrong.push(format!(
                    "`{m}` (layer {layer}) uses `{}` (layer {}) at {}",
                    e.to,
                    layer_of[e.to.as_str()],
                    e.at
                ));
            }
        }
    }
    assert!(
        wrong.is_empty(),
        "lib.rs's layer table is not true:\n  {}",
        wrong.join("\n  ")
    );
}
