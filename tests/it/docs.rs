//! The documents tell the truth about the code: the outputs page's signal table is the one the
//! code logs, ARCHITECTURE.md's layout names the files that exist, the scenarios page lists
//! every shipped scenario, the command-line page every flag, and every citation and link
//! resolves.

use crate::common::root;

/// The text of the document at `path`, from the checkout's root.
fn doc(path: &str) -> String {
    std::fs::read_to_string(root().join(path)).unwrap()
}

#[test]
fn the_outputs_page_s_entity_table_is_the_signal_table() {
    let table = ngpc_testbed::sim::signals::markdown_table();
    assert!(
        doc("docs/outputs.md").contains(&table),
        "docs/outputs.md's entity table differs from the signal table; replace it with:\n{table}"
    );
}

#[test]
fn the_architecture_layout_names_the_tree() {
    let text = doc("ARCHITECTURE.md");
    let start = text.find("## Layout").expect("a layout section");
    let block = &text[start..];
    let block = &block[block.find("```text").unwrap() + 7..];
    let block = &block[..block.find("```").unwrap()];
    let root = root();
    let root = root.as_path();
    let mut named = Vec::new();
    for line in block.lines() {
        // A line that starts with a space continues the one above.
        if line.starts_with(' ') {
            continue;
        }
        let Some(path) = line.split_whitespace().next() else {
            continue;
        };
        assert!(
            root.join(path).exists(),
            "ARCHITECTURE.md's layout names {path}, which does not exist"
        );
        named.push(path.trim_end_matches('/').to_owned());
    }
    // Every source file and folder, and every crate, is named (a folder covers what is inside
    // it).
    let crates = std::fs::read_dir(root.join("crates")).unwrap();
    for entry in std::fs::read_dir(root.join("src")).unwrap().chain(crates) {
        let p = entry.unwrap().path();
        let rel = p.strip_prefix(root).unwrap().display().to_string();
        assert!(
            named.contains(&rel),
            "ARCHITECTURE.md's layout does not name {rel}"
        );
    }
}

#[test]
fn the_scenarios_page_lists_every_shipped_scenario() {
    let text = doc("docs/scenarios.md");
    for entry in std::fs::read_dir(root().join("models/scenarios")).unwrap() {
        let name = entry.unwrap().file_name().to_string_lossy().into_owned();
        assert!(
            text.contains(&format!("`{name}`")),
            "docs/scenarios.md does not list {name}"
        );
    }
}

#[test]
fn the_command_line_synopsis_lists_every_flag_of_every_subcommand() {
    // The synopsis is docs/cli.md's "Command line" block; each subcommand's flags are what its
    // own --help lists (clap's, so the synopsis cannot drift from the parser).
    let page = doc("docs/cli.md");
    let start = page.find("## Command line").unwrap();
    let block = &page[start..];
    let block = &block[block.find("```text").unwrap()..];
    let block = &block[..block[7..].find("```").unwrap() + 7];
    let dir = tempfile::tempdir().unwrap();
    let flags_of = |cmd: &str| -> Vec<String> {
        let help = crate::common::ngpc_ok(dir.path(), &[cmd, "--help"]);
        let options = &help[help.find("Options:").unwrap_or(0)..];
        options
            .split(|c: char| c.is_whitespace() || c == ',' || c == '[' || c == '=' || c == '<')
            .filter(|w| w.starts_with("--") && w.len() > 2 && *w != "--help" && *w != "--version")
            .map(|f| f.trim_end_matches(['.', ']', ')', ':']).to_owned())
            .collect()
    };
    let run_flags = flags_of("run");
    let mut checked = 0;
    for cmd in [
        "run", "compare", "gains", "tune", "sweep", "plot", "check", "bench", "model", "analyze",
        "scenario",
    ] {
        for f in flags_of(cmd) {
            let said = block.contains(&format!("{f} "))
                || block.contains(&format!("{f}]"))
                || block.contains(&format!("{f}\n"))
                || block.contains(&format!("{f}|"))
                || block.contains(&format!("{f}="));
            // compare's line says "[same outputs]": its flags run's synopsis lists count.
            let same =
                cmd == "compare" && block.contains("[same outputs]") && run_flags.contains(&f);
            assert!(
                said || same,
                "docs/cli.md's synopsis lacks `ngpc {cmd} {f}`"
            );
            checked += 1;
        }
    }
    assert!(
        checked > 50,
        "only {checked} flags found in the --help texts"
    );
}

/// The files the project tracks, below the root, that can cite an erratum or a document.
fn cited_texts() -> Vec<(std::path::PathBuf, String)> {
    let root = root();
    let mut out = Vec::new();
    for top in [
        "src", "crates", "tests", "docs", "python", "benches", "examples", ".ci",
    ] {
        for p in crate::common::walk(&root.join(top)) {
            let ext = p.extension().and_then(|e| e.to_str()).unwrap_or("");
            if ["rs", "md", "toml", "py", "sh"].contains(&ext) || p.ends_with(".ci/run") {
                out.push((p.clone(), std::fs::read_to_string(&p).unwrap_or_default()));
            }
        }
    }
    for f in [
        "README.md",
        "ARCHITECTURE.md",
        "CONTRIBUTING.md",
        "Cargo.toml",
    ] {
        out.push((root.join(f), std::fs::read_to_string(root.join(f)).unwrap()));
    }
    out
}

/// Every erratum the code, the tests, the README or the docs cite (`ERRATA E3`, `E3, E4`) has
/// its row in docs/errata.md, every `docs/….md` they name exists, and nothing cites a file the
/// repository does not hold (the paper's errata sheet, the engine notes of another tree).
#[test]
fn every_cited_erratum_and_document_is_in_the_repository() {
    let root = root();
    let errata = std::fs::read_to_string(root.join("docs/errata.md")).unwrap();
    let mut ids = 0;
    for (path, text) in cited_texts() {
        let shown = path.strip_prefix(&root).unwrap().display().to_string();
        for (at, _) in text.match_indices("ERRATA ") {
            // The ids after it: `E1`, `E3, E4`, `E5, E6, E8`.
            let rest = &text[at + 7..];
            let list: String = rest
                .chars()
                .take_while(|c| c.is_ascii_alphanumeric() || *c == ',' || *c == ' ')
                .collect();
            for id in list
                .split([',', ' '])
                .filter(|w| w.starts_with('E') && w.len() > 1)
            {
                let id = id.trim_end_matches(|c: char| !c.is_ascii_digit());
                assert!(
                    errata.contains(&format!("| {id} |")),
                    "{shown} cites ERRATA {id}, which docs/errata.md does not have"
                );
                ids += 1;
            }
        }
        // Written in two pieces so that this file does not cite them itself.
        let outside = [
            concat!("ENGINE", "-NOTES"),
            concat!("ERRATA", ".md"),
            concat!("shared", "/paper"),
            concat!("shared", "/design"),
        ];
        for bad in outside {
            assert!(
                !text.contains(bad),
                "{shown} cites `{bad}`, which is not in the repository"
            );
        }
        for (at, _) in text.match_indices("docs/") {
            let name: String = text[at..]
                .chars()
                .take_while(|c| c.is_ascii_alphanumeric() || matches!(c, '/' | '-' | '_' | '.'))
                .collect();
            let name = name.trim_end_matches('.');
            if name.ends_with(".md") {
                assert!(
                    root.join(name).is_file(),
                    "{shown} names {name}, which does not exist"
                );
            }
        }
    }
    assert!(ids >= 10, "only {ids} erratum citations found");
}

/// GitHub's anchor for a heading: lower case, punctuation but `-` and `_` dropped, spaces as `-`.
fn anchor_of(heading: &str) -> String {
    heading
        .trim()
        .to_lowercase()
        .chars()
        .filter(|c| c.is_alphanumeric() || matches!(c, ' ' | '-' | '_'))
        .map(|c| if c == ' ' { '-' } else { c })
        .collect()
}

/// Every relative link in the README and the docs resolves: its file exists, and its anchor is
/// one of that file's headings.
#[test]
fn every_relative_link_and_anchor_in_the_readme_and_the_docs_resolves() {
    let root = root();
    let mut pages = vec![
        root.join("README.md"),
        root.join("ARCHITECTURE.md"),
        root.join("CONTRIBUTING.md"),
    ];
    pages.extend(crate::common::walk(&root.join("docs")));
    let mut links = 0;
    for page in pages
        .iter()
        .filter(|p| p.extension().is_some_and(|e| e == "md"))
    {
        let text = std::fs::read_to_string(page).unwrap();
        let shown = page.strip_prefix(&root).unwrap().display().to_string();
        for (at, _) in text.match_indices("](") {
            let target: String = text[at + 2..].chars().take_while(|c| *c != ')').collect();
            // A link's target is a path or an anchor; `e^[i](0)` in a formula is neither.
            let is_link = target.starts_with('#') || target.contains('.');
            if !is_link || target.contains("://") || target.contains(char::is_whitespace) {
                continue;
            }
            let (file, anchor) = target.split_once('#').unwrap_or((&target, ""));
            let file_path = if file.is_empty() {
                page.clone()
            } else {
                page.parent().unwrap().join(file)
            };
            assert!(
                file_path.exists(),
                "{shown}: link ({target}) to a missing file"
            );
            if !anchor.is_empty() {
                let body = std::fs::read_to_string(&file_path).unwrap();
                let found = body
                    .lines()
                    .filter_map(|l| l.strip_prefix('#'))
                    .map(|h| anchor_of(h.trim_start_matches('#')))
                    .any(|a| a == anchor);
                assert!(
                    found,
                    "{shown}: link ({target}): no heading with that anchor"
                );
            }
            links += 1;
        }
    }
    assert!(links >= 20, "only {links} links found");
}

/// "Adding a model" is a complete checklist: every shipped family sits in every place it names
/// (so a new family that follows it passes, and one that misses a place fails here or in the
/// test the place feeds), and the checklist names each of those places.
#[test]
fn every_shipped_family_sits_in_every_place_the_model_checklist_names() {
    use ngpc_testbed::model::ModelSpec;
    use ngpc_testbed::scenario::Scenario;
    let section_page = doc("docs/models.md");
    let section = section_of(&section_page, "## Adding a model");
    let text = doc("docs/scenarios.md");
    for place in [
        "crates/ngpc-core/src/model/my_model.rs",
        "Fields for MyModel",
        "control_affine_by_ad!",
        "SliderDynamics for MyModel",
        "ModelFamily for MyModel",
        "common_params",
        "crates/ngpc-core/src/model/mod.rs",
        "pub use my_model::MyModel;",
        "model_registry!",
        "models/scenarios/my-model.toml",
        "model kinds table",
        "`[model] kind = …` line",
        "shipped scenarios table",
        "tests/it/model_families.rs",
        "models/baselines/my-model.json",
    ] {
        assert!(
            section.contains(place),
            "the checklist does not name {place}"
        );
    }
    let model_dir = root().join("crates/ngpc-core/src/model");
    let mod_rs = std::fs::read_to_string(model_dir.join("mod.rs")).unwrap();
    let shipped: Vec<Scenario> = std::fs::read_dir(root().join("models/scenarios"))
        .unwrap()
        .map(|e| Scenario::load(&e.unwrap().path()).unwrap())
        .collect();
    let kind_line = text
        .lines()
        .find(|l| l.starts_with("kind = \"duffing\""))
        .expect("the scenario keys' [model] kind line");
    for kind in ModelSpec::KINDS {
        let file = kind.replace('-', "_");
        assert!(
            model_dir.join(format!("{file}.rs")).is_file(),
            "{kind}: no {file}.rs"
        );
        assert!(
            mod_rs.contains(&format!("\nmod {file};")),
            "{kind}: no `mod {file};`"
        );
        assert!(
            mod_rs.contains(&format!("\npub use {file}::")),
            "{kind}: no `pub use`"
        );
        assert!(
            text.contains(&format!("\n| `{kind}`")),
            "{kind}: no row in the kinds table"
        );
        assert!(kind_line.contains(kind), "{kind}: not in `{kind_line}`");
        // A shipped scenario of the kind, with a baseline.
        let blessed = shipped
            .iter()
            .filter(|s| s.nominal.kind() == *kind)
            .any(|s| {
                root()
                    .join(format!("models/baselines/{}.json", s.name))
                    .is_file()
            });
        assert!(blessed, "{kind}: no shipped scenario with a baseline");
        // families() in tests/it/model_families.rs: its own test holds it to ModelSpec::KINDS.
    }
}

/// A page's text from the heading `head` to the next heading of the same level.
fn section_of<'a>(text: &'a str, head: &str) -> &'a str {
    let start = text.find(&format!("\n{head}\n")).expect(head) + 1;
    let rest = &text[start + head.len()..];
    let end = rest.find("\n## ").map_or(rest.len(), |i| i + 1);
    &rest[..end]
}
