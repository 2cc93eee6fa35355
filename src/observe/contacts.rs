//! Contact statistics: counts, durations, impact speeds and peak overlaps.

use super::{ContactRecord, Observer, Phase, Sample};
use crate::Result;

/// Sums over the contacts that ended during the measured stretch, pairs and
/// walls apart.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct ContactStatistics {
    /// Pair contacts ended [–].
    pub pair_contacts: u64,
    /// Σ duration over pair contacts [s].
    pub pair_duration_sum: f64,
    /// Σ impact speed over pair contacts [m/s].
    pub pair_impact_speed_sum: f64,
    /// Σ peak overlap over pair contacts [m].
    pub pair_peak_overlap_sum: f64,
    /// Wall contacts ended [–].
    pub wall_contacts: u64,
    /// Σ duration over wall contacts [s].
    pub wall_duration_sum: f64,
}

impl ContactStatistics {
    /// Mean pair-contact duration [s] (NaN without contacts).
    pub fn mean_pair_duration(&self) -> f64 {
        self.pair_duration_sum / self.pair_contacts as f64
    }

    /// Mean normal impact speed of pair contacts [m/s].
    pub fn mean_pair_impact_speed(&self) -> f64 {
        self.pair_impact_speed_sum / self.pair_contacts as f64
    }

    /// Mean peak overlap of pair contacts [m].
    pub fn mean_pair_peak_overlap(&self) -> f64 {
        self.pair_peak_overlap_sum / self.pair_contacts as f64
    }

    /// Mean wall-contact duration [s].
    pub fn mean_wall_duration(&self) -> f64 {
        self.wall_duration_sum / self.wall_contacts as f64
    }
}

impl Observer for ContactStatistics {
    fn sample(&mut self, _sample: &Sample<'_>) -> Result<()> {
        Ok(())
    }

    fn contacts(&mut self, phase: Phase, ended: &[ContactRecord]) -> Result<()> {
        if phase != Phase::Measurement {
            return Ok(());
        }
        for c in ended {
            if c.is_pair() {
                self.pair_contacts += 1;
                self.pair_duration_sum += c.duration;
                self.pair_impact_speed_sum += c.impact_speed;
                self.pair_peak_overlap_sum += c.peak_overlap;
            } else {
                self.wall_contacts += 1;
                self.wall_duration_sum += c.duration;
            }
        }
        Ok(())
    }
}
