//! `ngpc completions SHELL` and `ngpc man`: the shell's completion script and the manual pages,
//! both generated from the command table itself (`clap_complete`, `clap_mangen`), so they list
//! every command and flag there is.

use std::path::PathBuf;

use clap::CommandFactory;

use crate::cli::{self, Failure};

pub const COMPLETIONS_EXAMPLES: &str = "Examples:\n  ngpc completions bash > ~/.local/share/bash-completion/completions/ngpc\n  ngpc completions zsh > \"${fpath[1]}/_ngpc\"\n  ngpc completions fish > ~/.config/fish/completions/ngpc.fish\n  ngpc completions powershell >> $PROFILE";

pub const MAN_EXAMPLES: &str = "Examples:\n  ngpc man | man -l -\n  ngpc man --out ~/.local/share/man/man1   # then: man ngpc, man ngpc-run";

#[derive(clap::Args, Debug)]
pub struct CompletionsArgs {
    /// The shell.
    #[arg(value_enum)]
    shell: clap_complete::Shell,
}

#[derive(clap::Args, Debug)]
pub struct ManArgs {
    /// Write `ngpc.1` and a page per command (`ngpc-run.1`, …) into this folder (made if
    /// missing) instead of printing `ngpc.1`.
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,
}

/// Prints the completion script for the shell.
pub fn completions(args: CompletionsArgs) -> Result<(), Failure> {
    let mut cmd = crate::Cli::command();
    let mut out = Vec::new();
    clap_complete::generate(args.shell, &mut cmd, "ngpc", &mut out);
    cli::emit(&String::from_utf8_lossy(&out))
}

/// Prints `ngpc.1`, or writes every page into `--out`.
pub fn man(args: ManArgs) -> Result<(), Failure> {
    let cmd = crate::Cli::command();
    match args.out {
        None => {
            let mut out = Vec::new();
            clap_mangen::Man::new(cmd)
                .render(&mut out)
                .map_err(cli::failed)?;
            cli::emit(&String::from_utf8_lossy(&out))
        }
        Some(dir) => {
            std::fs::create_dir_all(&dir).map_err(|e| {
                cli::failed(format!(
                    "--out {}: cannot make the folder: {e}",
                    dir.display()
                ))
            })?;
            clap_mangen::generate_to(cmd, &dir).map_err(|e| {
                cli::failed(format!(
                    "--out {}: cannot write the pages: {e}",
                    dir.display()
                ))
            })?;
            println!("man pages: {}", dir.display());
            Ok(())
        }
    }
}
