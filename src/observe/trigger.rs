//! Triggers: when an observer samples, kept apart from what it measures.
//!
//! A fixed-step engine asks [`Trigger::fires`] after every step, so a timed
//! trigger fires at the first step at or after its due time. An event-driven
//! engine has no steps: it asks [`Trigger::next_due`] and stops exactly there
//! (`observe::Schedule::next_due`), so its samples fall on the due times.

/// When an observer's `sample` hook runs.
#[derive(Debug, Clone, PartialEq)]
pub enum Trigger {
    /// After every engine step.
    EveryStep,
    /// After every k-th step (k ≥ 1; steps counted from 0, so step k, 2k, …).
    EverySteps(u64),
    /// At the first step at or after each multiple of this interval \[s] (> 0).
    EverySeconds {
        /// Interval \[s].
        interval: f64,
        /// Next due time \[s] (start at 0 to fire at the first step).
        next: f64,
    },
    /// At each of these times \[s] (ascending), once.
    AtTimes {
        /// Due times \[s], ascending.
        times: Vec<f64>,
        /// Index of the next due time.
        next: usize,
    },
    /// Never (the observer only sees contacts and `finish`).
    Never,
}

impl Trigger {
    /// A time trigger firing first at the first step, then every `interval` \[s].
    pub fn every_seconds(interval: f64) -> Self {
        Trigger::EverySeconds {
            interval,
            next: 0.0,
        }
    }

    /// A time trigger firing first at `start` \[s], then every `interval` \[s].
    pub fn every_seconds_from(start: f64, interval: f64) -> Self {
        Trigger::EverySeconds {
            interval,
            next: start,
        }
    }

    /// Every `k` mean free times `t_f` \[s], from the first step on.
    pub fn every_free_times(k: f64, mean_free_time: f64) -> Self {
        Self::every_seconds(k * mean_free_time)
    }

    /// At the given times \[s] (sorted here; NaN times are dropped).
    pub fn at_times(mut times: Vec<f64>) -> Self {
        times.retain(|t| !t.is_nan());
        times.sort_by(f64::total_cmp);
        Trigger::AtTimes { times, next: 0 }
    }

    /// The next due time of a timed trigger at or after `now` \[s] (None for
    /// step triggers, `Never`, and used-up time lists).
    pub fn next_due(&self, now: f64) -> Option<f64> {
        match self {
            Trigger::EverySeconds { interval, next } if *interval > 0.0 => Some(next.max(now)),
            Trigger::AtTimes { times, next } => times.get(*next).map(|t| t.max(now)),
            _ => None,
        }
    }

    /// Whether the trigger fires at `step` [–] and `time` \[s]; advances its state.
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
            Trigger::AtTimes { times, next } => {
                let mut fired = false;
                while times.get(*next).is_some_and(|&t| time >= t) {
                    *next += 1;
                    fired = true;
                }
                fired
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
        let mut t = Trigger::at_times(vec![2.0, 0.5, f64::NAN, 1.0]);
        assert_eq!(t.next_due(0.0), Some(0.5));
        let fired: Vec<f64> = [0.4, 0.5, 0.7, 2.5, 3.0]
            .into_iter()
            .filter(|&x| t.fires(0, x))
            .collect();
        // 2.5 is past both 1.0 and 2.0: one firing for both.
        assert_eq!(fired, vec![0.5, 2.5]);
        assert_eq!(t.next_due(3.0), None);
        let mut t = Trigger::every_seconds_from(10.0, 2.0);
        assert_eq!(t.next_due(3.0), Some(10.0));
        assert!(!t.fires(0, 9.0) && t.fires(0, 10.0));
        assert_eq!(t.next_due(10.0), Some(12.0));
        assert_eq!(Trigger::EverySteps(3).next_due(1.0), None);
        assert_eq!(
            Trigger::every_free_times(2.0, 0.5),
            Trigger::every_seconds(1.0)
        );
    }
}
