//! A progress bar on stderr (indicatif), hidden when stderr is not a terminal.

use std::io::IsTerminal;

use indicatif::{ProgressBar, ProgressStyle};

use super::{Observer, RunInfo, Sample};
use crate::Result;

/// Shows steps done out of the planned total (a spinner when the total is
/// not known in advance, e.g. for `collisions_per_particle` spans).
#[derive(Debug)]
pub struct Progress {
    bar: ProgressBar,
}

impl Default for Progress {
    fn default() -> Self {
        Self::new()
    }
}

impl Progress {
    /// A bar drawn only when stderr is a terminal.
    pub fn new() -> Self {
        let bar = if std::io::stderr().is_terminal() {
            ProgressBar::new(0)
        } else {
            ProgressBar::hidden()
        };
        Self { bar }
    }
}

impl Observer for Progress {
    fn setup(&mut self, info: &RunInfo) -> Result<()> {
        match info.planned_steps {
            Some(total) => {
                self.bar.set_length(total);
                if let Ok(style) = ProgressStyle::with_template(
                    "{spinner} {msg} [{elapsed_precise}] {wide_bar} {pos}/{len} steps (eta {eta})",
                ) {
                    self.bar.set_style(style);
                }
            }
            None => {
                if let Ok(style) =
                    ProgressStyle::with_template("{spinner} {msg} [{elapsed_precise}] {pos} steps")
                {
                    self.bar.set_style(style);
                }
            }
        }
        self.bar.set_message(info.mode);
        Ok(())
    }

    fn sample(&mut self, sample: &Sample<'_>) -> Result<()> {
        self.bar.set_position(sample.step);
        Ok(())
    }

    fn finish(&mut self, sample: &Sample<'_>) -> Result<()> {
        self.bar.set_position(sample.step);
        self.bar.finish_and_clear();
        Ok(())
    }
}
