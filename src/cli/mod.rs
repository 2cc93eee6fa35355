//! Command-line interface: `softgran check`, `softgran run`, `softgran theory`.
//!
//! Exit codes: 0 success, 2 bad input (scene, override or argument), 1 an
//! internal failure. Nothing is written before the whole input is validated.

pub mod check;
pub mod run;
pub mod theory;

use std::path::PathBuf;

use clap::Parser;

/// softgran: soft granular gases by event-driven dynamics with resolved Hertz contacts.
#[derive(Debug, Parser)]
#[command(name = "softgran", version, about)]
pub struct Cli {
    #[command(subcommand)]
    command: Command,
}

/// Scene file plus `--set` overrides, shared by `check` and `run`.
#[derive(Debug, clap::Args)]
pub struct SceneArgs {
    /// Scene file (TOML, `version = 1`; keys in README.md).
    pub scene: PathBuf,
    /// Override a scene key before validation, e.g. `--set box.volume_fraction=0.2`
    /// (value in TOML syntax; bare words are strings). Repeatable.
    #[arg(long = "set", value_name = "KEY.PATH=VALUE")]
    pub overrides: Vec<String>,
}

#[derive(Debug, clap::Subcommand)]
enum Command {
    /// Validate a scene and print its derived constants.
    Check(check::CheckArgs),
    /// Run a scene.
    Run(run::RunArgs),
    /// The paper's theory: equation of state, shocks, sound, contact time (JSON on stdout).
    Theory(theory::TheoryArgs),
}

/// Parses the command line, runs it and returns the process exit code.
pub fn main() -> i32 {
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) => {
            let _ = e.print();
            return e.exit_code();
        }
    };
    let result = match cli.command {
        Command::Check(args) => check::run(args),
        Command::Run(args) => run::run(args),
        Command::Theory(args) => theory::run(args),
    };
    match result {
        Ok(()) => 0,
        Err(e) => {
            eprintln!("softgran: {e}");
            e.exit_code()
        }
    }
}
