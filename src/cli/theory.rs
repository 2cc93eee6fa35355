//! `softgran theory …`: the paper's theory on the command line, JSON on stdout.

/// Arguments of `softgran theory`.
#[derive(Debug, clap::Args)]
pub struct TheoryArgs {}

/// Runs `softgran theory`.
pub fn run(_args: TheoryArgs) -> crate::Result<()> {
    Err(crate::Error::Internal(
        "softgran theory has not landed yet".into(),
    ))
}
