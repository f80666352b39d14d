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
