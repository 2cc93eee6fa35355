//! Contact statistics, the same for every engine: counts, the mean contact
//! time t_c and mean free time t_f with blocked errors, histograms of
//! duration, impact speed and of each particle's times between contacts,
//! and the multi-body fraction.
//!
//! Definitions (DESIGN.md §5, issue: observers):
//! - t_c = mean duration of the pair contacts that ended in the measured
//!   stretch; t_f = N τ / (2 C), τ the measured time and C those contacts;
//!   t_c / t_f = 2 Σ duration / (N τ). Errors from a blocking analysis over
//!   the sample intervals (`observe::blocks`).
//! - A particle's *time between contacts* is a stretch during which it
//!   touches nothing (pair or wall): from the end of the union of its contact
//!   intervals to the start of the next. Records arrive at contact ends, so a
//!   stretch stays provisional until no contact that started before its end
//!   can still be open (the engine's `open_since`); a later record that
//!   started inside it shortens or removes it. Stretches are counted when
//!   they *end* inside the measured stretch: every stretch has one end, so
//!   this picks them without regard to their length, where picking by start
//!   would lose the long ones still going on at the end of the run. If provisional stretches pile
//!   up past [`MAX_PENDING_PER_PARTICLE`] per particle (a contact that never
//!   ends, in a jammed cluster), the oldest are counted as they stand and
//!   `gaps_finalised_early` says how many.

use serde::Serialize;

use super::{BlockAverages, ContactRecord, Observer, Partner, Phase, RunInfo, Sample};
use crate::Result;

/// Provisional stretches kept per particle, on average, before the oldest
/// are counted anyway [–].
pub const MAX_PENDING_PER_PARTICLE: usize = 8;

/// A histogram of a positive quantity in units of a reference value.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Histogram {
    /// What the unit is (e.g. "t_c(v_c)").
    pub unit: &'static str,
    /// The unit in SI [s or m/s].
    pub unit_si: f64,
    /// Bin width in units of `unit` [–]; bin k covers [k w, (k + 1) w).
    pub bin_width: f64,
    /// Counts per bin.
    pub counts: Vec<u64>,
    /// Values at or beyond the last bin's upper edge.
    pub overflow: u64,
}

impl Histogram {
    /// `bins` bins of `bin_width` units of `unit_si`; None when the unit
    /// is not a positive finite number (e.g. a start at rest).
    pub fn new(unit: &'static str, unit_si: f64, bin_width: f64, bins: usize) -> Option<Self> {
        (unit_si.is_finite() && unit_si > 0.0).then(|| Self {
            unit,
            unit_si,
            bin_width,
            counts: vec![0; bins],
            overflow: 0,
        })
    }

    /// Adds one value \[SI].
    pub fn add(&mut self, value: f64) {
        let x = value / self.unit_si / self.bin_width;
        if x >= 0.0 && x < self.counts.len() as f64 {
            self.counts[x as usize] += 1;
        } else if x >= 0.0 {
            self.overflow += 1;
        }
    }

    /// Entries, overflow included [–].
    pub fn total(&self) -> u64 {
        self.counts.iter().sum::<u64>() + self.overflow
    }
}

/// What [`ContactStatistics`] measured (the contact keys of `summary.json`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ContactSummary {
    /// Pair contacts (collisions in hard mode) that ended in the measured stretch [–].
    pub contacts: u64,
    /// Wall contacts that ended in the measured stretch [–].
    pub wall_contacts: u64,
    /// Mean pair-contact duration t_c \[s] (0 in hard mode).
    pub mean_contact_duration: f64,
    /// Its standard error \[s].
    pub mean_contact_duration_stderr: f64,
    /// Measured mean free time t_f = N τ / (2 C) \[s].
    pub mean_free_time: f64,
    /// Its standard error \[s].
    pub mean_free_time_stderr: f64,
    /// Measured t_c / t_f [–].
    pub tc_over_tf: f64,
    /// Its standard error [–].
    pub tc_over_tf_stderr: f64,
    /// Blocks at the blocking level that gave t_c/t_f's error [–].
    pub contact_error_blocks: usize,
    /// Fraction of pair contacts that were ever part of a cluster of ≥ 3
    /// particles [–] (null when the engine does not track clusters: DEM).
    pub multibody_fraction: Option<f64>,
    /// Mean normal impact speed of pair contacts [m/s].
    pub mean_impact_speed: f64,
    /// Mean peak overlap of pair contacts \[m].
    pub mean_peak_overlap: f64,
    /// Mean wall-contact duration \[s] (NaN without wall contacts).
    pub mean_wall_contact_duration: f64,
    /// Mean time a particle spends between two contacts \[s].
    pub mean_time_between_contacts: f64,
    /// Times between contacts counted [–].
    pub times_between_contacts: u64,
    /// Provisional stretches counted before they were certain (see module docs) [–].
    pub gaps_finalised_early: u64,
    /// Durations of pair contacts, in units of t_c(v_c) at T₀.
    pub duration_histogram: Option<Histogram>,
    /// Normal impact speeds of pair contacts, in units of sqrt(T₀).
    pub impact_speed_histogram: Option<Histogram>,
    /// Times between contacts, in units of the Enskog t_f at T₀.
    pub time_between_contacts_histogram: Option<Histogram>,
}

/// Index of each interval quantity in the block sums.
const TIME: usize = 0;
const COUNT: usize = 1;
const DURATION: usize = 2;

/// Sums over the contacts that ended during the measured stretch, pairs and
/// walls apart; see the module docs.
#[derive(Debug, Clone)]
pub struct ContactStatistics {
    n_particles: f64,
    blocks: BlockAverages<3>,
    /// Pair contacts and duration sum since the last sample.
    interval: [f64; 3],
    last_time: Option<f64>,
    measure_start: f64,
    /// Pair contacts ended [–].
    pub pair_contacts: u64,
    /// Σ duration over pair contacts \[s].
    pub pair_duration_sum: f64,
    /// Σ impact speed over pair contacts [m/s].
    pub pair_impact_speed_sum: f64,
    /// Σ peak overlap over pair contacts \[m].
    pub pair_peak_overlap_sum: f64,
    /// Wall contacts ended [–].
    pub wall_contacts: u64,
    /// Σ duration over wall contacts \[s].
    pub wall_duration_sum: f64,
    multibody: u64,
    clusters_tracked: bool,
    durations: Option<Histogram>,
    impacts: Option<Histogram>,
    gaps: Option<Histogram>,
    gap_sum: f64,
    gap_count: u64,
    finalised_early: u64,
    /// Per particle id: end of the union of its contacts so far [s].
    last_end: Vec<f64>,
    /// Per particle id: provisional stretches (start, end) [s].
    pending: Vec<Vec<(f64, f64)>>,
    pending_total: usize,
    /// Ids with provisional stretches.
    dirty: Vec<u32>,
}

impl Default for ContactStatistics {
    fn default() -> Self {
        Self::new(1)
    }
}

impl ContactStatistics {
    /// Statistics with fine blocks of `block_samples` sample intervals.
    pub fn new(block_samples: u64) -> Self {
        Self {
            n_particles: 0.0,
            blocks: BlockAverages::new(block_samples),
            interval: [0.0; 3],
            last_time: None,
            measure_start: f64::INFINITY,
            pair_contacts: 0,
            pair_duration_sum: 0.0,
            pair_impact_speed_sum: 0.0,
            pair_peak_overlap_sum: 0.0,
            wall_contacts: 0,
            wall_duration_sum: 0.0,
            multibody: 0,
            clusters_tracked: false,
            durations: None,
            impacts: None,
            gaps: None,
            gap_sum: 0.0,
            gap_count: 0,
            finalised_early: 0,
            last_end: Vec::new(),
            pending: Vec::new(),
            pending_total: 0,
            dirty: Vec::new(),
        }
    }

    /// Mean pair-contact duration \[s] (NaN without contacts).
    pub fn mean_pair_duration(&self) -> f64 {
        self.pair_duration_sum / self.pair_contacts as f64
    }

    /// Mean normal impact speed of pair contacts [m/s].
    pub fn mean_pair_impact_speed(&self) -> f64 {
        self.pair_impact_speed_sum / self.pair_contacts as f64
    }

    /// Mean peak overlap of pair contacts \[m].
    pub fn mean_pair_peak_overlap(&self) -> f64 {
        self.pair_peak_overlap_sum / self.pair_contacts as f64
    }

    /// Mean wall-contact duration \[s].
    pub fn mean_wall_duration(&self) -> f64 {
        self.wall_duration_sum / self.wall_contacts as f64
    }

    /// The summary so far.
    pub fn result(&self) -> ContactSummary {
        let n = self.n_particles;
        let b = &self.blocks;
        let tc = b.ratio(|v| v[DURATION], |v| v[COUNT]);
        let tf = b.ratio(|v| n * v[TIME], |v| 2.0 * v[COUNT]);
        let ratio = b.ratio(|v| 2.0 * v[DURATION], |v| n * v[TIME]);
        let pairs = self.pair_contacts as f64;
        ContactSummary {
            contacts: self.pair_contacts,
            wall_contacts: self.wall_contacts,
            mean_contact_duration: tc.value,
            mean_contact_duration_stderr: tc.stderr,
            mean_free_time: tf.value,
            mean_free_time_stderr: tf.stderr,
            tc_over_tf: ratio.value,
            tc_over_tf_stderr: ratio.stderr,
            contact_error_blocks: ratio.blocks,
            multibody_fraction: self.clusters_tracked.then(|| {
                if self.pair_contacts > 0 {
                    self.multibody as f64 / pairs
                } else {
                    0.0
                }
            }),
            mean_impact_speed: self.mean_pair_impact_speed(),
            mean_peak_overlap: self.mean_pair_peak_overlap(),
            mean_wall_contact_duration: self.mean_wall_duration(),
            mean_time_between_contacts: self.gap_sum / self.gap_count as f64,
            times_between_contacts: self.gap_count,
            gaps_finalised_early: self.finalised_early,
            duration_histogram: self.durations.clone(),
            impact_speed_histogram: self.impacts.clone(),
            time_between_contacts_histogram: self.gaps.clone(),
        }
    }

    /// One body's contact [start, end]: updates its union and stretches.
    fn touch(&mut self, id: u32, start: f64, end: f64) {
        let p = id as usize;
        if p >= self.last_end.len() {
            self.last_end.resize(p + 1, f64::NEG_INFINITY);
            self.pending.resize(p + 1, Vec::new());
        }
        let last = self.last_end[p];
        let pending = &mut self.pending[p];
        let mut gap = (last.is_finite() && start > last).then_some((last, start));
        // A contact that started inside a provisional stretch cuts it short
        // (records come in end order, so only stretches after `start` go).
        while let Some(&(a, b)) = pending.last() {
            if b <= start {
                break;
            }
            pending.pop();
            self.pending_total -= 1;
            if a < start {
                gap = Some((a, start));
            }
        }
        if let Some(g) = gap {
            if pending.is_empty() {
                self.dirty.push(id);
            }
            pending.push(g);
            self.pending_total += 1;
        }
        self.last_end[p] = last.max(end);
    }

    /// Counts the provisional stretches that are certain: those ending at or
    /// before `open_since` (or every one when too many are pending).
    fn finalise(&mut self, open_since: f64) {
        let force =
            self.pending_total > MAX_PENDING_PER_PARTICLE * (self.n_particles as usize).max(1);
        let mut dirty = std::mem::take(&mut self.dirty);
        dirty.retain(|&id| {
            let pending = &mut self.pending[id as usize];
            let certain = if force {
                pending.len()
            } else {
                pending.iter().take_while(|g| g.1 <= open_since).count()
            };
            for &(a, b) in &pending[..certain] {
                if b >= self.measure_start {
                    self.gap_sum += b - a;
                    self.gap_count += 1;
                    if let Some(h) = self.gaps.as_mut() {
                        h.add(b - a);
                    }
                    if force && b > open_since {
                        self.finalised_early += 1;
                    }
                }
            }
            pending.drain(..certain);
            self.pending_total -= certain;
            !pending.is_empty()
        });
        self.dirty = dirty;
    }
}

impl Observer for ContactStatistics {
    fn setup(&mut self, info: &RunInfo) -> Result<()> {
        self.n_particles = info.n_particles as f64;
        self.blocks = BlockAverages::new(info.block_samples);
        self.last_end = vec![f64::NEG_INFINITY; info.n_particles];
        self.pending = vec![Vec::new(); info.n_particles];
        self.durations = Histogram::new("t_c(v_c)", info.contact_time, 0.025, 120);
        self.impacts = Histogram::new("sqrt(T0)", info.temperature.sqrt(), 0.1, 80);
        self.gaps = Histogram::new("t_f(T0)", info.mean_free_time, 0.1, 100);
        Ok(())
    }

    fn sample(&mut self, sample: &Sample<'_>) -> Result<()> {
        self.finalise(sample.open_since);
        if sample.phase != Phase::Measurement {
            return Ok(());
        }
        match self.last_time {
            None => self.measure_start = sample.time,
            Some(last) => {
                self.interval[TIME] = sample.time - last;
                self.blocks.push(self.interval);
            }
        }
        self.interval = [0.0; 3];
        self.last_time = Some(sample.time);
        Ok(())
    }

    fn contacts(&mut self, phase: Phase, ended: &[ContactRecord]) -> Result<()> {
        for c in ended {
            self.touch(c.particle, c.start_time, c.end_time);
            if let Partner::Particle(j) = c.partner {
                self.touch(j, c.start_time, c.end_time);
            }
            // A contact counts in the measured stretch when it ends there,
            // after the first measurement sample.
            if phase != Phase::Measurement || self.last_time.is_none() {
                continue;
            }
            if c.is_pair() {
                self.pair_contacts += 1;
                self.pair_duration_sum += c.duration;
                self.pair_impact_speed_sum += c.impact_speed;
                self.pair_peak_overlap_sum += c.peak_overlap;
                self.interval[COUNT] += 1.0;
                self.interval[DURATION] += c.duration;
                if c.largest_cluster > 0 {
                    self.clusters_tracked = true;
                }
                if c.largest_cluster >= 3 {
                    self.multibody += 1;
                }
                if let Some(h) = self.durations.as_mut() {
                    h.add(c.duration);
                }
                if let Some(h) = self.impacts.as_mut() {
                    h.add(c.impact_speed);
                }
            } else {
                self.wall_contacts += 1;
                self.wall_duration_sum += c.duration;
            }
        }
        Ok(())
    }

    fn finish(&mut self, sample: &Sample<'_>) -> Result<()> {
        self.finalise(sample.open_since);
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn record(a: u32, b: Option<u32>, start: f64, end: f64) -> ContactRecord {
        ContactRecord {
            particle: a,
            partner: match b {
                Some(b) => Partner::Particle(b),
                None => Partner::Wall {
                    axis: 2,
                    upper: false,
                },
            },
            start_time: start,
            end_time: end,
            duration: end - start,
            impact_speed: 1.0,
            peak_overlap: 0.0,
            largest_cluster: 2,
        }
    }

    fn stats(n: usize) -> ContactStatistics {
        let mut s = ContactStatistics::new(1);
        s.setup(&RunInfo {
            mode: "hybrid",
            n_particles: n,
            mass: 1.0,
            radius: 1.0,
            dt: None,
            planned_steps: None,
            temperature: 1.0,
            contact_time: 1.0,
            mean_free_time: 1.0,
            block_samples: 1,
        })
        .unwrap();
        s.measure_start = 0.0;
        s
    }

    #[test]
    fn times_between_contacts_follow_the_union_of_intervals() {
        let mut s = stats(3);
        // Particle 0: [0, 1] with 1, then [3, 4] with 2, then a long wall
        // contact [2.5, 6] that encloses [3, 4] and cuts the stretch
        // [1, 3] to [1, 2.5], then [8, 9] with 1.
        for r in [
            record(0, Some(1), 0.0, 1.0),
            record(0, Some(2), 3.0, 4.0),
            record(0, None, 2.5, 6.0),
            record(0, Some(1), 8.0, 9.0),
        ] {
            s.contacts(Phase::Equilibration, &[r]).unwrap();
        }
        s.finalise(f64::INFINITY);
        // Particle 0: 1.5 and 2; particle 1: 7; particle 2: none.
        assert_eq!(s.gap_count, 3);
        assert!((s.gap_sum - (1.5 + 2.0 + 7.0)).abs() < 1e-12);
    }

    #[test]
    fn stretches_wait_for_open_contacts() {
        let mut s = stats(2);
        s.contacts(Phase::Equilibration, &[record(0, None, 0.0, 1.0)])
            .unwrap();
        s.contacts(Phase::Equilibration, &[record(0, None, 3.0, 4.0)])
            .unwrap();
        // A contact of particle 0 opened at 2.0 is still going on: the
        // stretch [1, 3] is not certain yet.
        s.finalise(2.0);
        assert_eq!(s.gap_count, 0);
        s.contacts(Phase::Equilibration, &[record(0, None, 2.0, 5.0)])
            .unwrap();
        s.finalise(f64::INFINITY);
        assert_eq!(s.gap_count, 1);
        assert!((s.gap_sum - 1.0).abs() < 1e-12);
    }

    #[test]
    fn contact_time_and_free_time_from_intervals() {
        let mut s = stats(4);
        let thermo = crate::observe::Thermo::default();
        let mk = |time: f64| Sample {
            step: 0,
            time,
            phase: Phase::Measurement,
            thermo: &thermo,
            ids: &[],
            positions: &[],
            velocities: &[],
            open_since: f64::INFINITY,
        };
        s.sample(&mk(0.0)).unwrap();
        for k in 1..=10 {
            let t = k as f64;
            // Two contacts of duration 0.1 per unit time.
            s.contacts(
                Phase::Measurement,
                &[
                    record(0, Some(1), t - 0.5, t - 0.4),
                    record(2, Some(3), t - 0.3, t - 0.2),
                ],
            )
            .unwrap();
            s.sample(&mk(t)).unwrap();
        }
        let r = s.result();
        assert_eq!(r.contacts, 20);
        assert!((r.mean_contact_duration - 0.1).abs() < 1e-12);
        // t_f = N τ / (2 C) = 4 × 10 / 40 = 1.
        assert!((r.mean_free_time - 1.0).abs() < 1e-12);
        assert!((r.tc_over_tf - 0.1).abs() < 1e-12);
        assert!(r.tc_over_tf_stderr < 1e-12);
        assert_eq!(r.multibody_fraction, Some(0.0));
        let h = r.duration_histogram.unwrap();
        assert_eq!(h.counts[3] + h.counts[4], 20);
        assert_eq!(h.total(), 20);
    }
}
