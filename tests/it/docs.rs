//! The README tells the truth about the code: its signal table is the one the code logs, its
//! layout section names the files that exist, and it lists every shipped scenario.

use crate::common::root;

fn readme() -> String {
    std::fs::read_to_string(root().join("README.md")).unwrap()
}

#[test]
fn the_readme_entity_table_is_the_signal_table() {
    let table = ngpc_testbed::sim::signals::markdown_table();
    assert!(
        readme().contains(&table),
        "README.md's entity table differs from the signal table; replace it with:\n{table}"
    );
}

#[test]
fn the_readme_layout_names_the_tree() {
    let text = readme();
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
            "README layout names {path}, which does not exist"
        );
        named.push(path.trim_end_matches('/').to_owned());
    }
    // Every source file and folder is named (a folder covers what is inside it).
    for entry in std::fs::read_dir(root.join("src")).unwrap() {
        let p = entry.unwrap().path();
        let rel = p.strip_prefix(root).unwrap().display().to_string();
        assert!(named.contains(&rel), "README layout does not name {rel}");
    }
}

#[test]
fn the_readme_lists_every_shipped_scenario() {
    let text = readme();
    for entry in std::fs::read_dir(root().join("models/scenarios")).unwrap() {
        let name = entry.unwrap().file_name().to_string_lossy().into_owned();
        assert!(
            text.contains(&format!("`{name}`")),
            "README does not list {name}"
        );
    }
}

#[test]
fn the_readme_synopsis_lists_every_flag_of_every_subcommand() {
    // The synopsis is the README's "Command line" block; each subcommand's flags are what its
    // own --help lists (clap's, so the synopsis cannot drift from the parser).
    let readme = readme();
    let start = readme.find("## Command line").unwrap();
    let block = &readme[start..];
    let block = &block[block.find("```text").unwrap()..];
    let block = &block[..block[7..].find("```").unwrap() + 7];
    let dir = tempfile::tempdir().unwrap();
    for cmd in [
        "run", "compare", "gains", "tune", "sweep", "plot", "check", "bench", "model", "analyze",
        "scenario",
    ] {
        let help = crate::common::ngpc_ok(dir.path(), &[cmd, "--help"]);
        let options = &help[help.find("Options:").unwrap_or(0)..];
        let flags: Vec<&str> = options
            .split(|c: char| c.is_whitespace() || c == ',' || c == '[' || c == '=' || c == '<')
            .filter(|w| w.starts_with("--") && w.len() > 2 && *w != "--help" && *w != "--version")
            .collect();
        for f in flags {
            let f = f.trim_end_matches(['.', ']', ')', ':']);
            let said = block.contains(&format!("{f} "))
                || block.contains(&format!("{f}]"))
                || block.contains(&format!("{f}\n"))
                || block.contains(&format!("{f}|"))
                || block.contains(&format!("{f}="));
            let same = cmd == "compare"; // "[same outputs]" as run's
            assert!(said || same, "the README's synopsis lacks `ngpc {cmd} {f}`");
        }
    }
}

/// "Adding a model" is a complete checklist: every shipped family sits in every place it names
/// (so a new family that follows it passes, and one that misses a place fails here or in the
/// test the place feeds), and the checklist names each of those places.
#[test]
fn every_shipped_family_sits_in_every_place_the_model_checklist_names() {
    use ngpc_testbed::model::ModelSpec;
    use ngpc_testbed::scenario::Scenario;
    let text = readme();
    let section = section_of(&text, "## Adding a model");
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

/// The README's text from the heading `head` to the next heading of the same level.
fn section_of<'a>(text: &'a str, head: &str) -> &'a str {
    let start = text.find(&format!("\n{head}\n")).expect(head) + 1;
    let rest = &text[start + head.len()..];
    let end = rest.find("\n## ").map_or(rest.len(), |i| i + 1);
    &rest[..end]
}
