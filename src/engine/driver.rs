//! A scene's run on the DEM engine: equilibrate, rescale once, measure,
//! summarise. Observers plug in through [`crate::observe::Schedule`].
//!
//! Spans (`run.equilibrate`, then `run.duration`) are counted in steps when
//! given in seconds or free times (Derived::span_seconds, rounded to whole
//! steps), or in pair contacts started when given in collisions per particle
//! (c × N / 2 contacts: each involves two particles).
//!
//! Rescale (`initial.rescale`, scenes with a temperature): once, at the end
//! of equilibration, the peculiar velocities are scaled so that T equals the
//! initial target T₀ exactly; the measured stretch then runs at fixed energy.
//! Energy drift is measured over the measured stretch only (after the
//! rescale), as (E − W_piston) at the end against its value at the start.

use std::time::Instant;

use serde::Serialize;

use super::dem::{Dem, DemConfig};
use crate::derived::Derived;
use crate::error::InputError;
use crate::observe::{
    ContactStatistics, Observer, Phase, RunInfo, Sample, Schedule, ThermoAverages, Trigger,
    progress::Progress,
};
use crate::scene::{Scene, Span};
use crate::system::System;
use crate::{Error, Result};

/// Blocks the measured stretch is cut into for error bars [–].
pub const TARGET_BLOCKS: u64 = 20;

/// Options of a run that are not part of the scene.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct RunOptions {
    /// Worker threads (None: one per core). Results do not depend on it.
    pub threads: Option<usize>,
    /// Show a progress bar (drawn only when stderr is a terminal).
    pub progress: bool,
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

/// `summary.json`: what a DEM run measured. SI units; reduced quantities named so.
#[derive(Debug, Clone, Serialize)]
pub struct Summary {
    /// Engine mode ("dem").
    pub mode: &'static str,
    /// softgran version.
    pub version: &'static str,
    /// Seed of the initial state.
    pub seed: u64,
    /// N [–].
    pub n_particles: usize,
    /// ν [–] of the initial box.
    pub volume_fraction: f64,
    /// ⟨T⟩* = m ⟨T⟩ / Γ over the measured stretch [–].
    pub t_star: f64,
    /// ⟨T⟩ over the measured stretch [m² s⁻²].
    pub temperature: f64,
    /// T*₀ of the start [–].
    pub initial_t_star: f64,
    /// dt [s].
    pub dt: f64,
    /// How dt was chosen.
    pub dt_rule: crate::derived::DtRule,
    /// t_c(v_c) / dt [–], steps per mean contact.
    pub steps_per_contact_time: f64,
    /// Steps done, equilibration included [–].
    pub steps: u64,
    /// Steps of the equilibration [–].
    pub equilibration_steps: u64,
    /// Simulated time, equilibration included [s].
    pub simulated_time: f64,
    /// Simulated time of the measured stretch [s].
    pub measured_time: f64,
    /// Wall-clock time of all steps [s].
    pub wall_seconds: f64,
    /// N × steps / wall_seconds [particle-steps s⁻¹].
    pub particle_steps_per_second: f64,
    /// Worker threads [–].
    pub threads: usize,
    /// Whether velocities were rescaled to T₀ at the end of equilibration.
    pub rescaled: bool,
    /// (E − W_piston)(end) / (E − W_piston)(start of measurement) − 1 [–].
    pub energy_relative_drift: f64,
    /// max over steps of |E − W_piston − start value| / the same scale [–].
    pub energy_max_relative_deviation: f64,
    /// z = 1 + ⟨W⟩/(3 N m ⟨T⟩) [–].
    pub z: f64,
    /// Standard error of z from block averages [–].
    pub z_stderr: f64,
    /// ψ = (⟨K_pec⟩ + ⟨U⟩)/(N m ⟨T⟩) [–].
    pub psi: f64,
    /// Standard error of ψ [–].
    pub psi_stderr: f64,
    /// Steps per block of the error bars [–].
    pub block_steps: u64,
    /// Complete blocks [–].
    pub blocks: usize,
    /// Pair contacts that ended in the measured stretch [–].
    pub contacts: u64,
    /// Wall contacts that ended in the measured stretch [–].
    pub wall_contacts: u64,
    /// Mean pair-contact duration, whole steps [s].
    pub mean_contact_duration: f64,
    /// Mean normal impact speed of pair contacts [m/s].
    pub mean_impact_speed: f64,
    /// Mean peak overlap of pair contacts [m].
    pub mean_peak_overlap: f64,
    /// 2 × contacts / N over the measured stretch [–].
    pub collisions_per_particle: f64,
    /// Measured mean free time N × measured_time / (2 × contacts) [s].
    pub measured_mean_free_time: f64,
    /// Enskog t_f at T₀ (Eq. 25) [s].
    pub mean_free_time: f64,
    /// t_c(v_c) at T₀ (Eqs. 22–23) [s].
    pub contact_time: f64,
    /// Measured mean duration / measured mean free time [–] (compare Eq. 26).
    pub tc_over_tf: f64,
    /// Verlet skin used [m].
    pub skin: f64,
    /// Verlet list builds [–].
    pub neighbour_rebuilds: u64,
    /// Σ m v at the end [kg m/s].
    pub final_momentum: [f64; 3],
}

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
/// scene in input errors. Nothing is written here.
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
    let planned = match stops {
        [Stop::Steps(a), Stop::Steps(b)] => Some(a + b),
        _ => None,
    };
    let block_steps = (estimated_steps(stops[1], derived, dt) / TARGET_BLOCKS).max(1);

    let mut config = DemConfig::new(dt, derived.constants.radius);
    config.threads = options.threads;
    let threads = options
        .threads
        .unwrap_or_else(rayon::current_num_threads)
        .max(1);
    let mut dem = Dem::new(system, config)?;

    let mut thermo = ThermoAverages::new(block_steps);
    let mut contacts = ContactStatistics::default();
    let mut progress = options.progress.then(Progress::new);
    let info = RunInfo {
        mode: "dem",
        n_particles: derived.n_particles,
        mass: derived.mass,
        radius: derived.constants.radius,
        dt: Some(dt),
        planned_steps: planned,
    };
    let clock = Instant::now();
    let rescaled;
    let energy;
    {
        let mut schedule = Schedule::new();
        schedule.add(Trigger::EveryStep, &mut thermo);
        schedule.add(Trigger::Never, &mut contacts);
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
        rescaled = scene.initial.rescale && derived.temperature > 0.0;
        if rescaled {
            dem.rescale_temperature(derived.temperature)?;
        }
        let mut watch = EnergyWatch::new(&dem);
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
    let eos = thermo.result();
    let counters = dem.counters();
    let steps = dem.steps();
    let equilibration_steps = steps - eos.samples;
    let measured_time = eos.samples as f64 * dt;
    let n = derived.n_particles as f64;
    let measured_tf = n * measured_time / (2.0 * contacts.pair_contacts as f64);
    let mean_duration = contacts.mean_pair_duration();
    Ok(Summary {
        mode: "dem",
        version: env!("CARGO_PKG_VERSION"),
        seed: scene.initial.seed,
        n_particles: derived.n_particles,
        volume_fraction: derived.volume_fraction,
        t_star: derived.constants.t_star(eos.temperature),
        temperature: eos.temperature,
        initial_t_star: derived.t_star,
        dt,
        dt_rule: derived.dem_dt_rule,
        steps_per_contact_time: derived.contact_time / dt,
        steps,
        equilibration_steps,
        simulated_time: dem.time(),
        measured_time,
        wall_seconds,
        particle_steps_per_second: n * steps as f64 / wall_seconds,
        threads,
        rescaled,
        energy_relative_drift: energy.0,
        energy_max_relative_deviation: energy.1,
        z: eos.z,
        z_stderr: eos.z_stderr,
        psi: eos.psi,
        psi_stderr: eos.psi_stderr,
        block_steps: eos.block_samples,
        blocks: eos.blocks,
        contacts: contacts.pair_contacts,
        wall_contacts: contacts.wall_contacts,
        mean_contact_duration: mean_duration,
        mean_impact_speed: contacts.mean_pair_impact_speed(),
        mean_peak_overlap: contacts.mean_pair_peak_overlap(),
        collisions_per_particle: 2.0 * contacts.pair_contacts as f64 / n,
        measured_mean_free_time: measured_tf,
        mean_free_time: derived.mean_free_time,
        contact_time: derived.contact_time,
        tc_over_tf: mean_duration / measured_tf,
        skin: dem.config().skin,
        neighbour_rebuilds: counters.rebuilds,
        final_momentum: dem.thermo().momentum,
    })
}

fn sample(dem: &Dem, phase: Phase) -> Sample<'_> {
    Sample {
        step: dem.steps(),
        time: dem.time(),
        phase,
        thermo: dem.thermo(),
        ids: dem.ids(),
        positions: dem.positions(),
        velocities: dem.velocities(),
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
        schedule.after_step(&sample(dem, phase), dem.ended_contacts())?;
    }
}
