//! Typed errors. A user mistake is an [`InputError`] naming the file, the key
//! path and the reason (exit code 2); anything else is an internal failure
//! (exit code 1). The library never panics on user input.

use std::path::PathBuf;

/// A problem with what the user gave: a scene file, a `--set` override or a
/// command-line argument.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{file}: {key}: {reason}")]
pub struct InputError {
    /// The scene file (or `<command line>`) the problem is in.
    pub file: String,
    /// Dotted key path, e.g. `box.volume_fraction` (`<file>` for the file as a whole).
    pub key: String,
    /// What is wrong and, where possible, what to do instead.
    pub reason: String,
}

impl InputError {
    /// Builds an input error.
    pub fn new(file: impl Into<String>, key: impl Into<String>, reason: impl Into<String>) -> Self {
        Self {
            file: file.into(),
            key: key.into(),
            reason: reason.into(),
        }
    }
}

/// Every failure softgran reports.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// Bad user input (exit code 2).
    #[error(transparent)]
    Input(#[from] InputError),
    /// An I/O failure while writing results (exit code 1).
    #[error("{}: {source}", path.display())]
    Io {
        /// The file or directory involved.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// A numerical or internal failure (exit code 1): a solver that did not
    /// converge, a non-finite state, a broken invariant.
    #[error("{0}")]
    Internal(String),
}

impl Error {
    /// Process exit code: 2 for bad input, 1 for everything else.
    pub fn exit_code(&self) -> i32 {
        match self {
            Error::Input(_) => 2,
            _ => 1,
        }
    }
}

/// Result alias used across the crate.
pub type Result<T, E = Error> = std::result::Result<T, E>;
