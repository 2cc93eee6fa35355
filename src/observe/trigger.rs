//! Triggers: when an observer samples, kept apart from what it measures.

/// When an observer's `sample` hook runs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Trigger {
    /// After every engine step.
    EveryStep,
    /// After every k-th step (k ≥ 1; steps counted from 0, so step k, 2k, …).
    EverySteps(u64),
    /// At the first step at or after each multiple of this interval [s] (> 0).
    EverySeconds {
        /// Interval [s].
        interval: f64,
        /// Next due time [s] (start at 0 to fire at the first step).
        next: f64,
    },
    /// Never (the observer only sees contacts and `finish`).
    Never,
}

impl Trigger {
    /// A time trigger firing first at the first step, then every `interval` [s].
    pub fn every_seconds(interval: f64) -> Self {
        Trigger::EverySeconds {
            interval,
            next: 0.0,
        }
    }

    /// Whether the trigger fires at `step` [–] and `time` [s]; advances its state.
    pub fn fires(&mut self, step: u64, time: f64) -> bool {
        match self {
            Trigger::EveryStep => true,
            Trigger::EverySteps(k) => *k > 0 && step % *k == 0,
            Trigger::EverySeconds { interval, next } => {
                if time >= *next && *interval > 0.0 {
                    // Skip whole intervals at once: one firing per step at most.
                    let periods = ((time - *next) / *interval).floor() + 1.0;
                    *next += periods * *interval;
                    true
                } else {
                    false
                }
            }
            Trigger::Never => false,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn triggers_fire_when_due() {
        let mut t = Trigger::EverySteps(3);
        let fired: Vec<u64> = (1..=10).filter(|&s| t.fires(s, 0.0)).collect();
        assert_eq!(fired, vec![3, 6, 9]);
        let mut t = Trigger::every_seconds(1.0);
        let times = [0.0, 0.4, 0.99, 1.0, 1.5, 3.2, 3.3, 4.0];
        let fired: Vec<f64> = times.into_iter().filter(|&x| t.fires(0, x)).collect();
        assert_eq!(fired, vec![0.0, 1.0, 3.2, 4.0]);
        assert!(!Trigger::Never.fires(1, 1.0));
    }
}
