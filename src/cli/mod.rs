//! Command-line interface: `softgran check`, `softgran run`, `softgran theory`.

pub mod theory;

use clap::Parser;

/// softgran: soft granular gases by event-driven dynamics with resolved Hertz contacts.
#[derive(Debug, Parser)]
#[command(name = "softgran", version, about)]
pub struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, clap::Subcommand)]
enum Command {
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
