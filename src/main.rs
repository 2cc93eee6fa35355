//! The `softgran` command line; all logic lives in `softgran::cli`.

fn main() {
    std::process::exit(softgran::cli::main());
}
