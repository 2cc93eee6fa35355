//! A scene's run on the DEM engine: equilibrate, rescale, measure,
//! summarise, through the same observers as the event-driven modes
//! ([`crate::observe::Schedule`]; thermo and contacts sampled every step,
//! files every `output.sample_every`).
//!
//! Spans (`run.equilibrate`, then `run.duration`) are counted in steps when
//! given in seconds or free times (Derived::span_seconds, rounded to whole
//! steps), or in pair contacts started when given in collisions per particle
//! (c × N / 2 contacts: each involves two particles).
//!
//! Rescale (`initial.rescale`, scenes with a temperature), as in the
//! event-driven modes: at the end of equilibration the peculiar velocities
//! are scaled to the target T₀, the system re-equilibrates for 2 Enskog t_f
//! and is rescaled again, up to [`MAX_RESCALES`] times, until the measured T
//! is within 1 % of T₀; the measured stretch then runs at fixed energy.
//! Energy drift is measured over the measured stretch only (after the
//! rescale), as (E − W_piston) at the end against its value at the start.

use std::time::Instant;

use super::dem::{Dem, DemConfig};
use super::summary::{DemDetails, Parts, RunSummary};
use crate::derived::Derived;
use crate::error::InputError;
use crate::observe::output::{RunFiles, run_info};
use crate::observe::{
    ContactStatistics, Observer, Phase, Sample, Schedule, ThermoAverages, Trigger,
    progress::Progress,
};
use crate::scene::{Scene, Span};
use crate::system::System;
use crate::{Error, Result};

/// Blocks the measured stretch is cut into for error bars [–].
pub const TARGET_BLOCKS: u64 = 20;

/// Options of a run that are not part of the scene.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct RunOptions {
    /// Worker threads (None: one per core). Results do not depend on it.
    pub threads: Option<usize>,
    /// Show a progress bar (drawn only when stderr is a terminal).
    pub progress: bool,
    /// Directory for the run files (manifest, time series, profiles,
    /// frames); None writes nothing.
    pub output: Option<std::path::PathBuf>,
}

/// When a phase stops.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Stop {
    /// After this many steps.
    Steps(u64),
    /// Once this many pair contacts have started in the phase.
    PairContacts(u64),
}

fn stop_rule(span: Span, derived: &Derived, dt: f64) -> Stop {
    match derived.span_seconds(span) {
        Some(seconds) => Stop::Steps((seconds / dt).round() as u64),
        None => {
            let Span::CollisionsPerParticle(c) = span else {
                unreachable!("span_seconds is None only for collisions_per_particle")
            };
            Stop::PairContacts((c * derived.n_particles as f64 / 2.0).ceil() as u64)
        }
    }
}

/// Estimated steps of a stop rule [–] (contacts from the Enskog t_f).
fn estimated_steps(stop: Stop, derived: &Derived, dt: f64) -> u64 {
    match stop {
        Stop::Steps(s) => s,
        Stop::PairContacts(c) => {
            let per_particle = 2.0 * c as f64 / derived.n_particles as f64;
            (per_particle * derived.mean_free_time / dt).ceil() as u64
        }
    }
}

/// `summary.json` of a DEM run (the one summary type of every mode).
pub type Summary = RunSummary;

/// Fine blocks the measured stretch is cut into for the blocking analysis
/// (`observe::blocks`) [–].
pub const FINE_BLOCKS: u64 = 320;
/// Most rescale rounds after equilibration [–].
pub const MAX_RESCALES: usize = 5;
/// Steps between scans of the contact slots for the oldest open contact
/// (`Sample::open_since`, a lower bound in between) [–].
const OPEN_SINCE_EVERY: u64 = 64;

/// Tracks E − W_piston over the measured stretch.
#[derive(Debug, Clone, Copy, Default)]
struct EnergyWatch {
    start: f64,
    start_total: f64,
    max_deviation: f64,
}

impl EnergyWatch {
    fn new(dem: &Dem) -> Self {
        let t = dem.thermo();
        Self {
            start: t.total_energy() - t.piston_work,
            start_total: t.total_energy(),
            max_deviation: 0.0,
        }
    }

    fn observe(&mut self, dem: &Dem) {
        let t = dem.thermo();
        let dev = (t.total_energy() - t.piston_work - self.start).abs();
        self.max_deviation = self.max_deviation.max(dev);
    }

    /// (final relative drift, max relative deviation).
    fn result(&self, dem: &Dem) -> (f64, f64) {
        let t = dem.thermo();
        let scale = self.start_total.abs().max(t.total_energy().abs());
        if scale == 0.0 {
            return (0.0, 0.0);
        }
        let drift = (t.total_energy() - t.piston_work - self.start) / scale;
        (drift, self.max_deviation / scale)
    }
}

/// Refuses, before any step, a timed run whose piston would come within one
/// diameter of the far wall.
fn check_piston_reach(
    scene: &Scene,
    derived: &Derived,
    file: &str,
    stops: [Stop; 2],
    dt: f64,
) -> Result<(), InputError> {
    let Some(piston) = scene.piston else {
        return Ok(());
    };
    let (Stop::Steps(a), Stop::Steps(b)) = (stops[0], stops[1]) else {
        return Ok(());
    };
    let length = derived.box_lengths[piston.axis.index()];
    let diameter = 2.0 * derived.constants.radius;
    let end = (a + b) as f64 * dt;
    let reach = piston.speed * end;
    if reach > length - diameter {
        return Err(InputError::new(
            file,
            "run.duration",
            format!(
                "the piston at {} m/s would travel {reach:.4e} m in {end:.4e} s, within one \
                 diameter of the far wall {length:.4e} m away; the run must end before t = \
                 {:.4e} s",
                piston.speed,
                (length - diameter) / piston.speed
            ),
        ));
    }
    Ok(())
}

/// Runs a validated scene from `system` on the DEM engine. `file` names the
/// scene in input errors. With `options.output`, the manifest, time series,
/// profiles and frames are written there while it runs; the summary is
/// returned, not written.
pub fn run_dem(
    scene: &Scene,
    derived: &Derived,
    system: System,
    file: &str,
    options: RunOptions,
) -> Result<Summary> {
    let dt = derived.dem_dt;
    let stops = [
        stop_rule(scene.run.equilibrate, derived, dt),
        stop_rule(scene.run.duration, derived, dt),
    ];
    check_piston_reach(scene, derived, file, stops, dt)?;
    let settle = Stop::Steps((2.0 * derived.mean_free_time / dt).ceil() as u64);
    let planned = match stops {
        [Stop::Steps(a), Stop::Steps(b)] => Some(a + b),
        _ => None,
    };
    let block_steps = (estimated_steps(stops[1], derived, dt) / FINE_BLOCKS).max(1);

    let mut config = DemConfig::new(dt, derived.constants.radius);
    config.threads = options.threads;
    let threads = options
        .threads
        .unwrap_or_else(rayon::current_num_threads)
        .max(1);
    let boundaries = system.boundaries.clone();
    let mut dem = Dem::new(system, config)?;
    let mut files = RunFiles::open(scene, derived, file, &boundaries, options.output.as_deref())?;
    let mut thermo = ThermoAverages::new(block_steps);
    let mut contacts = ContactStatistics::new(block_steps);
    let mut progress = options.progress.then(Progress::new);
    let info = run_info(derived, "dem", Some(dt), planned, block_steps);
    let clock = Instant::now();
    let mut rescales = 0;
    let energy;
    let equilibration_steps;
    {
        let mut schedule = Schedule::new();
        schedule.add(Trigger::EveryStep, &mut thermo);
        schedule.add(Trigger::EveryStep, &mut contacts);
        files.add_to(&mut schedule, dem.time());
        if let Some(p) = progress.as_mut() {
            schedule.add(Trigger::EverySteps(64), p as &mut dyn Observer);
        }
        schedule.setup(&info)?;
        let limits = [
            estimated_steps(stops[0], derived, dt),
            estimated_steps(stops[1], derived, dt),
        ];
        run_phase(
            &mut dem,
            &mut schedule,
            Phase::Equilibration,
            stops[0],
            limits[0],
            None,
        )?;
        if scene.initial.rescale && derived.temperature > 0.0 {
            for _ in 0..MAX_RESCALES {
                let measured = dem.thermo().temperature;
                if (measured / derived.temperature - 1.0).abs() <= 0.01 && rescales > 0 {
                    break;
                }
                dem.rescale_temperature(derived.temperature)?;
                rescales += 1;
                let steps = estimated_steps(settle, derived, dt);
                run_phase(
                    &mut dem,
                    &mut schedule,
                    Phase::Equilibration,
                    settle,
                    steps,
                    None,
                )?;
            }
        }
        schedule.checkpoint()?;
        equilibration_steps = dem.steps();
        let mut watch = EnergyWatch::new(&dem);
        // The first measured sample is the origin of the averages.
        schedule.after_step(&sample(&dem, Phase::Measurement), &[])?;
        run_phase(
            &mut dem,
            &mut schedule,
            Phase::Measurement,
            stops[1],
            limits[1],
            Some(&mut watch),
        )?;
        energy = watch.result(&dem);
        schedule.finish(&sample(&dem, Phase::Measurement))?;
    }
    let wall_seconds = clock.elapsed().as_secs_f64();
    let counters = dem.counters();
    let steps = dem.steps();
    let n = derived.n_particles as f64;
    let mut summary = RunSummary::new(Parts {
        scene,
        derived,
        eos: thermo.result(),
        contact: contacts.result(),
        profiles: files.profiles.as_ref(),
        rescales,
        energy_relative_drift: energy.0,
        simulated_time: dem.time(),
        wall_seconds,
        events: 0,
        substeps: steps,
        final_momentum: dem.thermo().momentum,
    });
    summary.dem = Some(DemDetails {
        dt,
        dt_rule: derived.dem_dt_rule,
        steps_per_contact_time: derived.contact_time / dt,
        steps,
        equilibration_steps,
        particle_steps_per_second: n * steps as f64 / wall_seconds,
        threads,
        energy_max_relative_deviation: energy.1,
        enskog_mean_free_time: derived.mean_free_time,
        contact_time: derived.contact_time,
        skin: dem.config().skin,
        neighbour_rebuilds: counters.rebuilds,
    });
    Ok(summary)
}

fn sample(dem: &Dem, phase: Phase) -> Sample<'_> {
    sample_with(dem, phase, dem.earliest_open_contact())
}

/// A sample whose `open_since` is given: a value found at an earlier step
/// is still a valid lower bound (a contact open now was open then, or
/// started after), so the step loop refreshes it only now and then instead
/// of scanning every contact slot at every step.
fn sample_with(dem: &Dem, phase: Phase, open_since: f64) -> Sample<'_> {
    Sample {
        step: dem.steps(),
        time: dem.time(),
        phase,
        thermo: dem.thermo(),
        ids: dem.ids(),
        positions: dem.positions(),
        velocities: dem.velocities(),
        open_since,
    }
}

/// Steps until `stop`; a contact-counted phase gives up (Internal) after
/// 100 × its estimated steps.
fn run_phase(
    dem: &mut Dem,
    schedule: &mut Schedule<'_>,
    phase: Phase,
    stop: Stop,
    estimate: u64,
    mut watch: Option<&mut EnergyWatch>,
) -> Result<()> {
    let first_step = dem.steps();
    let first_contacts = dem.counters().pair_contacts_started;
    let diameter = 2.0 * dem.constants().radius;
    let give_up = estimate.saturating_mul(100).max(1000);
    // Files are checkpointed twenty times a phase (and at its end).
    let checkpoint_every = (estimate / 20).max(1);
    // The oldest open contact is looked up every OPEN_SINCE_EVERY steps.
    let mut open_since = dem.earliest_open_contact();
    loop {
        let done = match stop {
            Stop::Steps(s) => dem.steps() - first_step >= s,
            Stop::PairContacts(c) => {
                let started = dem.counters().pair_contacts_started - first_contacts;
                if started < c && dem.steps() - first_step >= give_up {
                    return Err(Error::Internal(format!(
                        "only {started} of {c} pair contacts after {} steps (100 times the \
                         estimate): the span in collisions per particle cannot be reached",
                        dem.steps() - first_step
                    )));
                }
                started >= c
            }
        };
        if done {
            return Ok(());
        }
        dem.step()?;
        if let Some(gap) = dem.piston_gap() {
            if gap < diameter {
                return Err(Error::Internal(format!(
                    "the piston came within one diameter of the far wall at t = {:e} s \
                     (gap {gap:e} m); shorten the run",
                    dem.time()
                )));
            }
        }
        if let Some(w) = watch.as_deref_mut() {
            w.observe(dem);
        }
        if dem.steps() % OPEN_SINCE_EVERY == 0 {
            open_since = dem.earliest_open_contact();
        }
        schedule.after_step(&sample_with(dem, phase, open_since), dem.ended_contacts())?;
        if (dem.steps() - first_step) % checkpoint_every == 0 {
            schedule.checkpoint()?;
        }
    }
}
