//! The house keeps its rooms where crate walls cannot: no function over 120 lines outside plain
//! data tables, and inside each crate no import cycle between its modules. Which crate may use
//! which is each crate's manifest (a wrong dependency does not compile).

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// Longest function allowed, in lines from its `fn` line to its closing brace.
const MAX_FN_LINES: usize = 120;

/// A comment on the line before a function that exempts it: a plain table of data.
const TABLE_MARK: &str = "// A plain table";

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in std::fs::read_dir(dir).unwrap() {
        let p = entry.unwrap().path();
        if p.is_dir() {
            rust_files(&p, out);
        } else if p.extension().is_some_and(|e| e == "rs") {
            out.push(p);
        }
    }
}

/// The line with string and char literals and any `//` comment blanked, so braces inside
/// them do not count.
fn code_of(line: &str) -> String {
    let mut out = String::with_capacity(line.len());
    let mut chars = line.chars().peekable();
    let mut in_str = false;
    while let Some(c) = chars.next() {
        if in_str {
            match c {
                '\\' => {
                    chars.next();
                }
                '"' => in_str = false,
                _ => {}
            }
            out.push(' ');
            continue;
        }
        match c {
            '"' => {
                in_str = true;
                out.push(' ');
            }
            '/' if chars.peek() == Some(&'/') => break,
            // A char literal such as '{' (not a lifetime: those have no closing quote soon).
            '\'' => {
                let rest: String = chars.clone().take(3).collect();
                let close = if rest.starts_with('\\') {
                    rest.chars().nth(2) == Some('\'')
                } else {
                    rest.chars().nth(1) == Some('\'')
                };
                if close {
                    let n = if rest.starts_with('\\') { 3 } else { 2 };
                    for _ in 0..n {
                        chars.next();
                    }
                    out.push(' ');
                } else {
                    out.push(c);
                }
            }
            _ => out.push(c),
        }
    }
    out
}

fn fn_name(code: &str) -> Option<&str> {
    let t = code.trim_start();
    let pos = t.find("fn ")?;
    // Only qualifiers may stand before `fn`.
    let before = &t[..pos];
    let qualifiers_only = before.split_whitespace().all(|w| {
        w == "pub"
            || w.starts_with("pub(")
            || matches!(w, "const" | "async" | "unsafe" | "extern" | "\"C\"")
    });
    if !qualifiers_only {
        return None;
    }
    let rest = &t[pos + 3..];
    let end = rest
        .find(|c: char| !(c.is_alphanumeric() || c == '_'))
        .unwrap_or(rest.len());
    (end > 0).then(|| &rest[..end])
}

/// `(name, first line, length)` of every function of a file longer than `MAX_FN_LINES`,
/// unless marked as a table.
fn long_functions(text: &str) -> Vec<(String, usize, usize)> {
    let lines: Vec<String> = text.lines().map(code_of).collect();
    let raw: Vec<&str> = text.lines().collect();
    let mut found = Vec::new();
    for (i, code) in lines.iter().enumerate() {
        let Some(name) = fn_name(code) else { continue };
        let (mut depth, mut opened) = (0i64, false);
        let mut end = None;
        for (j, l) in lines.iter().enumerate().skip(i) {
            for c in l.chars() {
                match c {
                    '{' => {
                        depth += 1;
                        opened = true;
                    }
                    '}' => depth -= 1,
                    _ => {}
                }
            }
            if opened && depth <= 0 {
                end = Some(j);
                break;
            }
            if !opened && l.trim_end().ends_with(';') {
                break; // a declaration without a body
            }
        }
        let Some(end) = end else { continue };
        let len = end - i + 1;
        let marked = i > 0 && raw[i - 1].trim_start().starts_with(TABLE_MARK);
        if len > MAX_FN_LINES && !marked {
            found.push((name.to_owned(), i + 1, len));
        }
    }
    found
}

#[test]
fn the_function_scanner_measures_what_it_should() {
    let body: String = (0..130)
        .map(|i| format!("    let _x{i} = \"}}\";\n"))
        .collect();
    let long = format!("pub(crate) fn long() {{\n{body}}}\nfn short() {{}}\n");
    assert_eq!(long_functions(&long), vec![("long".into(), 1, 132)]);
    let marked = format!("{TABLE_MARK}: one row per signal.\n{long}");
    assert!(long_functions(&marked).is_empty());
    let trait_decl = "trait T {\n    fn f(&self);\n}\n";
    assert!(long_functions(trait_decl).is_empty());
}

#[test]
fn no_function_is_longer_than_120_lines_outside_tables() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut files = Vec::new();
    for dir in ["src", "crates", "tests", "examples", "benches"] {
        rust_files(&root.join(dir), &mut files);
    }
    let mut long = Vec::new();
    for f in &files {
        let text = std::fs::read_to_string(f).unwrap();
        for (name, line, len) in long_functions(&text) {
            let rel = f.strip_prefix(root).unwrap().display().to_string();
            long.push(format!("{rel}:{line} {name} ({len} lines)"));
        }
    }
    assert!(
        long.is_empty(),
        "functions over {MAX_FN_LINES} lines (split them, or mark a plain table with \
         `{TABLE_MARK} …` on the line before):\n{}",
        long.join("\n")
    );
}

/// The module path of a library file: `src/plant/urdf/tree.rs` → `plant::urdf::tree`,
/// `src/plant/mod.rs` → `plant`.
fn module_of(src: &Path, file: &Path) -> String {
    let rel = file.strip_prefix(src).unwrap().with_extension("");
    let mut parts: Vec<String> = rel
        .components()
        .map(|c| c.as_os_str().to_string_lossy().into_owned())
        .collect();
    if parts.last().is_some_and(|p| p == "mod" || p == "lib") {
        parts.pop();
    }
    parts.join("::")
}

/// Every `crate::a::b…` path a file names, as the longest known module it falls in.
fn uses_of(text: &str, modules: &BTreeSet<String>) -> BTreeSet<String> {
    let mut out = BTreeSet::new();
    for line in text.lines() {
        let code = code_of(line);
        let mut rest = code.as_str();
        while let Some(pos) = rest.find("crate::") {
            let tail = &rest[pos + 7..];
            let end = tail
                .find(|c: char| !(c.is_alphanumeric() || c == '_' || c == ':'))
                .unwrap_or(tail.len());
            let path = tail[..end].trim_end_matches(':');
            let mut best = String::new();
            let mut acc = String::new();
            for seg in path.split("::") {
                if !acc.is_empty() {
                    acc.push_str("::");
                }
                acc.push_str(seg);
                if modules.contains(&acc) {
                    best = acc.clone();
                }
            }
            if !best.is_empty() {
                out.insert(best);
            } else if !path.is_empty() {
                out.insert(ROOT.to_owned());
            }
            rest = &tail[end..];
        }
    }
    out
}

fn related(a: &str, b: &str) -> bool {
    let inside = |x: &str, y: &str| x == y || x.starts_with(&format!("{y}::"));
    inside(a, b) || inside(b, a)
}

/// A cycle in the graph, if there is one (depth-first search).
fn find_cycle(graph: &BTreeMap<String, BTreeSet<String>>) -> Option<Vec<String>> {
    fn visit(
        n: &str,
        graph: &BTreeMap<String, BTreeSet<String>>,
        state: &mut BTreeMap<String, u8>,
        stack: &mut Vec<String>,
    ) -> Option<Vec<String>> {
        state.insert(n.to_owned(), 1);
        stack.push(n.to_owned());
        for m in graph.get(n).into_iter().flatten() {
            match state.get(m.as_str()).copied().unwrap_or(0) {
                1 => {
                    let from = stack.iter().position(|s| s == m).unwrap();
                    let mut cycle = stack[from..].to_vec();
                    cycle.push(m.clone());
                    return Some(cycle);
                }
                0 => {
                    if let Some(c) = visit(m, graph, state, stack) {
                        return Some(c);
                    }
                }
                _ => {}
            }
        }
        stack.pop();
        state.insert(n.to_owned(), 2);
        None
    }
    let mut state = BTreeMap::new();
    for n in graph.keys() {
        if state.get(n.as_str()).copied().unwrap_or(0) == 0 {
            let mut stack = Vec::new();
            if let Some(c) = visit(n, graph, &mut state, &mut stack) {
                return Some(c);
            }
        }
    }
    None
}

#[test]
fn the_cycle_finder_finds_cycles() {
    let g = |edges: &[(&str, &str)]| {
        let mut m: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
        for (a, b) in edges {
            m.entry(a.to_string()).or_default().insert(b.to_string());
        }
        m
    };
    assert_eq!(
        find_cycle(&g(&[("a", "b"), ("b", "c"), ("c", "a")])),
        Some(vec!["a".into(), "b".into(), "c".into(), "a".into()])
    );
    assert_eq!(find_cycle(&g(&[("a", "b"), ("b", "c"), ("a", "c")])), None);
}

/// The name the graph gives a crate's root (`lib.rs` and what it defines itself).
const ROOT: &str = "(root)";

/// The graph of one crate's modules (`src` is its source folder), edges from a module to those
/// it names (a module and its own parent or children are one room: `mod.rs` re-exports what
/// its files define; a path to an item of the crate root is an edge to [`ROOT`]).
fn module_graph(src: &Path) -> BTreeMap<String, BTreeSet<String>> {
    let mut files = Vec::new();
    rust_files(src, &mut files);
    files.retain(|f| !f.starts_with(src.join("bin")));
    let mut modules: BTreeSet<String> = files.iter().map(|f| module_of(src, f)).collect();
    modules.remove("");
    let mut graph = BTreeMap::new();
    for f in &files {
        let m = module_of(src, f);
        let m = if m.is_empty() { ROOT.to_owned() } else { m };
        let text = std::fs::read_to_string(f).unwrap();
        // Unit tests may reach anywhere.
        let text = text.split("#[cfg(test)]").next().unwrap();
        let uses: BTreeSet<String> = uses_of(text, &modules)
            .into_iter()
            .filter(|u| !related(&m, u) && *u != m)
            .collect();
        graph.entry(m).or_insert_with(BTreeSet::new).extend(uses);
    }
    graph
}

/// The graph of a crate's top-level modules: each with the other top-level modules (and the
/// root) its files name.
fn top_level(graph: &BTreeMap<String, BTreeSet<String>>) -> BTreeMap<String, BTreeSet<String>> {
    let mut layers: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    let top = |m: &str| m.split("::").next().unwrap().to_owned();
    for (m, uses) in graph {
        let entry = layers.entry(top(m)).or_default();
        entry.extend(uses.iter().map(|u| top(u)).filter(|u| *u != top(m)));
    }
    layers
}

/// The core crate draws its layers in its lib.rs docs, a row `| layer | module | uses |` per
/// top-level module: each row lists exactly the modules its files name, each of them in a
/// lower layer, and every module has its row.
#[test]
fn the_core_crates_layer_table_is_its_module_graph() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("crates/ngpc-core/src");
    let mut graph = top_level(&module_graph(&src));
    graph.remove(ROOT);
    let lib = std::fs::read_to_string(src.join("lib.rs")).unwrap();
    let mut rows: BTreeMap<String, (usize, BTreeSet<String>)> = BTreeMap::new();
    for line in lib.lines() {
        let cells: Vec<&str> = line
            .trim_start_matches("//!")
            .split('|')
            .map(str::trim)
            .collect();
        let [_, layer, module, uses, _] = cells[..] else {
            continue;
        };
        let Ok(layer) = layer.parse::<usize>() else {
            continue;
        };
        let uses = uses
            .split(',')
            .map(|u| u.trim().trim_matches('`').to_owned())
            .filter(|u| !u.is_empty() && u != "—")
            .collect();
        rows.insert(module.trim_matches('`').to_owned(), (layer, uses));
    }
    assert_eq!(
        rows.keys().collect::<Vec<_>>(),
        graph.keys().collect::<Vec<_>>(),
        "the layer table's modules are not the crate's"
    );
    for (m, (layer, uses)) in &rows {
        assert_eq!(uses, &graph[m], "lib.rs's layer table: the row of `{m}`");
        for u in uses {
            assert!(
                rows[u].0 < *layer,
                "`{m}` (layer {layer}) uses `{u}`, not below it"
            );
        }
    }
}

/// Every library crate's source folder: the testbed's `src/` and each `crates/*/src`.
fn crate_sources() -> Vec<PathBuf> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut v = vec![root.join("src")];
    for e in std::fs::read_dir(root.join("crates")).unwrap() {
        let src = e.unwrap().path().join("src");
        if src.join("lib.rs").exists() {
            v.push(src);
        }
    }
    v.sort();
    v
}

/// Crate walls say which crate may use which (a wrong one does not compile); inside a crate,
/// this says it: no cycle among its modules, nor among its top-level modules.
#[test]
fn no_module_of_any_crate_imports_in_a_cycle() {
    let sources = crate_sources();
    assert!(sources.len() >= 7, "{sources:?}");
    for src in &sources {
        let graph = module_graph(src);
        let name = src.parent().unwrap().display();
        if let Some(cycle) = find_cycle(&graph) {
            panic!("{name}: import cycle: {}", cycle.join(" → "));
        }
        // Layers as well as files: the top-level modules form no cycle either.
        if let Some(cycle) = find_cycle(&top_level(&graph)) {
            panic!("{name}: layer cycle: {}", cycle.join(" → "));
        }
    }
}

#[test]
fn the_module_graph_sees_a_crates_modules_and_its_root() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let graph = module_graph(&root.join("crates/ngpc-sim/src"));
    assert!(graph.contains_key("signals") && graph.contains_key("plant::urdf"));
    assert!(graph[ROOT].contains("control"), "{:?}", graph[ROOT]);
}
