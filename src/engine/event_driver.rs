//! A scene's run on the event-driven engine (`hard` and `hybrid` modes):
//! equilibrate, rescale to the target temperature, measure, summarise into
//! `summary.json`, through the same observers as DEM (`crate::observe`).
//!
//! Spans: seconds and free times are times; `collisions_per_particle = c`
//! is converted to c·t_f with the Enskog t_f (Eq. 25) of the start, since
//! the measurement is made over fixed simulated times.
//!
//! Sampling: the engine has no steps, so the driver stops it exactly at the
//! due times of the observers' triggers (`Schedule::next_due`). The thermo
//! and contact observers sample the measured stretch at [`SAMPLES`] equally
//! spaced intervals (each one fine block of the blocking analysis,
//! `observe::blocks`); z comes from the engine's exact virial integral
//! (impulses in hard mode, the kick-weighted contact virial in hybrid), ψ
//! from the sampled elastic energy. Files (`timeseries.csv`, profiles, XYZ
//! frames) sample every `output.sample_every` and are checkpointed at the
//! end of equilibration and after each of [`CHECKPOINTS`] equal parts of the
//! measured stretch.
//!
//! Rescale (`initial.rescale`, default on): after equilibration the peculiar
//! velocities are scaled to the target T; the system then re-equilibrates
//! for 2 t_f and is rescaled again, up to 5 times, until the measured T is
//! within 1 % of the target (part of each rescale turns into elastic energy).

use std::time::Instant;

use super::event_loop::{ContactModel, EventEngine};
use super::summary::{EventDetails, Parts, RunSummary};
use crate::derived::Derived;
use crate::error::InputError;
use crate::event::Calendar;
use crate::observe::contacts::ContactStatistics;
use crate::observe::output::{RunFiles, run_info};
use crate::observe::{
    ContactRecord, Observer, Phase, Sample, Schedule, Thermo, ThermoAverages, Trigger,
};
use crate::scene::{Mode, Scene, Span};
use crate::system::System;
use crate::{Error, Result};

/// Sample intervals of the measured stretch for the thermo and contact
/// observers [–] (20 blocks of 16 at the coarsest level the errors use).
pub const SAMPLES: usize = 320;
/// Checkpoints of the measured stretch [–].
pub const CHECKPOINTS: usize = 20;
/// Most rescale rounds after equilibration [–].
pub const MAX_RESCALES: usize = 5;

/// `summary.json` of a hard or hybrid run (the one summary type of every mode).
pub type EventSummary = RunSummary;
pub use super::summary::ShockSummary;

/// Seconds of a span (collisions per particle through the Enskog t_f).
fn span_seconds(span: Span, derived: &Derived) -> f64 {
    match span {
        Span::CollisionsPerParticle(c) => c * derived.mean_free_time,
        _ => derived.span_seconds(span).unwrap_or(0.0),
    }
}

/// Collisions per particle of the hard-sphere run that melts a lattice start [–].
pub const MELT_COLLISIONS: f64 = 5.0;

/// Melts an ordered start by a hard-sphere run of `collisions_per_particle`
/// collisions per particle (DESIGN.md §8); velocities keep their magnitude
/// distribution's temperature exactly (elastic collisions), positions
/// become disordered. The clock is reset to the start time. A start at rest
/// (nothing can move) is returned unchanged.
pub fn melt(system: System, collisions_per_particle: f64) -> Result<System> {
    if system.temperature() == 0.0 {
        return Ok(system);
    }
    let start = system.time;
    let touches = (collisions_per_particle * system.len() as f64 / 2.0).ceil() as u64;
    let mut engine: EventEngine = EventEngine::new(system, ContactModel::Hard)?;
    engine.run_pair_touches(touches)?;
    engine.check_finite()?;
    let mut melted = engine.snapshot();
    melted.time = start;
    Ok(melted)
}

/// Runs a validated scene in `hard` or `hybrid` mode from `system`.
///
/// With `output` = Some(dir), `manifest.json`, `timeseries.csv`,
/// `profiles.csv` and trajectory frames are written there while it runs
/// (`observe::output`); the summary is returned, not written.
pub fn run_event(
    scene: &Scene,
    derived: &Derived,
    system: System,
    file: &str,
    output: Option<&std::path::Path>,
) -> Result<RunSummary> {
    let model = match scene.engine.mode {
        Mode::Hard => ContactModel::Hard,
        Mode::Hybrid => ContactModel::Hybrid {
            substeps: scene.engine.substeps,
        },
        Mode::Dem => return Err(Error::Internal("run_event called for DEM".into())),
    };
    let equilibrate = span_seconds(scene.run.equilibrate, derived);
    let duration = span_seconds(scene.run.duration, derived);
    if let Some(piston) = scene.piston {
        let length = derived.box_lengths[piston.axis.index()];
        let end = equilibrate + duration;
        if piston.speed * end > length - 2.0 * derived.constants.radius {
            return Err(InputError::new(
                file,
                "run.duration",
                format!(
                    "the piston at {} m/s would come within one diameter of the far wall; the \
                     run must end before t = {:.4e} s, it asks for {end:.4e} s",
                    piston.speed,
                    (length - 2.0 * derived.constants.radius) / piston.speed
                ),
            )
            .into());
        }
    }
    let clock = Instant::now();
    let boundaries = system.boundaries.clone();
    let mut engine: EventEngine = EventEngine::new(system, model)?;
    engine.set_binary(scene.engine.binary)?;
    let mut files = RunFiles::open(scene, derived, file, &boundaries, output)?;
    let mut thermo = ThermoAverages::new(1);
    let mut contacts = ContactStatistics::new(1);
    let info = run_info(derived, scene.engine.mode.name(), None, None, 1);
    files.setup(&info)?;
    let every = files.every;
    thermo.setup(&info)?;
    contacts.setup(&info)?;
    let progress = progress_bar(
        ((equilibrate + duration) / derived.mean_free_time.max(f64::MIN_POSITIVE)).ceil() as u64,
        "free times",
    );
    let tick = |time: f64| {
        progress.set_position((time / derived.mean_free_time) as u64);
    };
    let mut now = engine.time();
    let ids: Vec<u32> = (0..derived.n_particles as u32).collect();

    // Equilibration (and rescale rounds): files and the contact bookkeeping.
    let mut rescales = 0;
    {
        let mut schedule = Schedule::new();
        files.add_to(&mut schedule, now);
        schedule.add(Trigger::every_seconds_from(now, every), &mut contacts);
        let t_eq = now + equilibrate;
        while now < t_eq {
            let next = (now + derived.mean_free_time).min(t_eq);
            advance(
                &mut engine,
                &mut schedule,
                &ids,
                &mut now,
                next,
                Phase::Equilibration,
            )?;
            engine.check_finite()?;
            tick(now);
        }
        if scene.initial.rescale && derived.temperature > 0.0 {
            for _ in 0..MAX_RESCALES {
                let measured = engine.snapshot().temperature();
                if (measured / derived.temperature - 1.0).abs() <= 0.01 && rescales > 0 {
                    break;
                }
                engine.rescale_temperature(derived.temperature)?;
                rescales += 1;
                let settle = now + 2.0 * derived.mean_free_time;
                advance(
                    &mut engine,
                    &mut schedule,
                    &ids,
                    &mut now,
                    settle,
                    Phase::Equilibration,
                )?;
            }
        }
        schedule.checkpoint()?;
    }

    // Measurement: SAMPLES equal intervals from `start` to `end` exactly.
    let start = now;
    let end = start + duration;
    let energy_start = energy_minus_work(&engine);
    let times: Vec<f64> = (0..=SAMPLES)
        .map(|k| {
            if k == SAMPLES {
                end
            } else {
                start + duration * k as f64 / SAMPLES as f64
            }
        })
        .collect();
    {
        let mut schedule = Schedule::new();
        files.add_to(&mut schedule, start);
        schedule.add(Trigger::at_times(times.clone()), &mut thermo);
        schedule.add(Trigger::at_times(times), &mut contacts);
        for c in 1..=CHECKPOINTS {
            let until = if c == CHECKPOINTS {
                end
            } else {
                start + duration * c as f64 / CHECKPOINTS as f64
            };
            advance(
                &mut engine,
                &mut schedule,
                &ids,
                &mut now,
                until,
                Phase::Measurement,
            )?;
            engine.check_finite()?;
            schedule.checkpoint()?;
            tick(now);
        }
        let snapshot = engine.snapshot();
        let (positions, velocities) = arrays(&snapshot);
        let thermo_now = thermo_of(&engine, &snapshot);
        schedule.finish(&sample_of(
            &engine,
            &thermo_now,
            &ids,
            &positions,
            &velocities,
            now,
            Phase::Measurement,
        ))?;
    }
    progress.finish_and_clear();
    let energy_end = energy_minus_work(&engine);
    // Relative to the larger of the energies involved (a start at rest has
    // none until the piston works on it).
    let scale = energy_start
        .abs()
        .max((energy_end + piston_work(&engine)).abs())
        .max(f64::MIN_POSITIVE);
    let stats = engine.statistics().clone();
    let momentum = engine.snapshot().momentum();
    let mut summary = RunSummary::new(Parts {
        scene,
        derived,
        eos: thermo.result(),
        contact: contacts.result(),
        profiles: files.profiles.as_ref(),
        rescales,
        energy_relative_drift: (energy_end - energy_start) / scale,
        simulated_time: engine.time(),
        wall_seconds: clock.elapsed().as_secs_f64(),
        events: stats.events(),
        substeps: stats.substeps,
        final_momentum: [momentum.x, momentum.y, momentum.z],
    });
    summary.event = Some(EventDetails {
        statistics: stats,
        stale_events: engine.stale_dropped(),
    });
    Ok(summary)
}

/// Runs the engine to `until` [s], stopping at every due time of the
/// schedule's triggers and handing each stop's state and ended contacts to
/// the observers; `now` follows the driver's clock (the requested times, so
/// that due times are met exactly).
fn advance<C: Calendar>(
    engine: &mut EventEngine<C>,
    schedule: &mut Schedule<'_>,
    ids: &[u32],
    now: &mut f64,
    until: f64,
    phase: Phase,
) -> Result<()> {
    loop {
        let target = schedule
            .next_due(*now)
            .map_or(until, |t| t.min(until))
            .max(*now);
        engine.run_until(target)?;
        *now = target;
        let ended: Vec<ContactRecord> = engine.take_records().into_iter().map(convert).collect();
        if schedule.due(target) {
            let snapshot = engine.snapshot();
            let (positions, velocities) = arrays(&snapshot);
            let thermo = thermo_of(engine, &snapshot);
            let sample = sample_of(engine, &thermo, ids, &positions, &velocities, target, phase);
            schedule.after_step(&sample, &ended)?;
        } else {
            schedule.contacts(phase, &ended)?;
        }
        if target >= until {
            return Ok(());
        }
    }
}

/// An engine record as the observers see it.
fn convert(r: super::event_loop::ContactRecord) -> ContactRecord {
    ContactRecord {
        particle: r.particle,
        partner: r.partner,
        start_time: r.start,
        end_time: r.end,
        duration: r.end - r.start,
        impact_speed: r.impact_speed,
        peak_overlap: r.peak_overlap,
        largest_cluster: r.largest_cluster,
    }
}

/// Positions and velocities of a snapshot as arrays [m], [m/s].
fn arrays(s: &System) -> (Vec<[f64; 3]>, Vec<[f64; 3]>) {
    (
        s.positions.iter().map(|p| [p.x, p.y, p.z]).collect(),
        s.velocities.iter().map(|v| [v.x, v.y, v.z]).collect(),
    )
}

/// The global reduction of the engine's state ([`Thermo`]; the
/// instantaneous virial is NaN, its integral is exact).
fn thermo_of<C: Calendar>(engine: &EventEngine<C>, s: &System) -> Thermo {
    let kinetic = s.kinetic_energy();
    let temperature = s.temperature();
    let p = s.momentum();
    Thermo {
        n_particles: s.len(),
        mass: s.constants.mass,
        kinetic,
        peculiar_kinetic: 1.5 * s.len() as f64 * s.constants.mass * temperature,
        elastic: engine.elastic_energy(),
        temperature,
        virial: f64::NAN,
        virial_integral: engine.virial(),
        volume: s.boundaries.volume(s.time),
        momentum: [p.x, p.y, p.z],
        piston_work: piston_work(engine),
    }
}

fn sample_of<'a, C: Calendar>(
    engine: &EventEngine<C>,
    thermo: &'a Thermo,
    ids: &'a [u32],
    positions: &'a [[f64; 3]],
    velocities: &'a [[f64; 3]],
    time: f64,
    phase: Phase,
) -> Sample<'a> {
    Sample {
        step: engine.statistics().events(),
        time,
        phase,
        thermo,
        ids,
        positions,
        velocities,
        open_since: engine.earliest_open_contact(),
    }
}

/// E − W_piston [J]: conserved by the dynamics.
fn energy_minus_work<C: Calendar>(engine: &EventEngine<C>) -> f64 {
    engine.snapshot().kinetic_energy() + engine.elastic_energy() - piston_work(engine)
}

/// Work done by the piston on the particles so far [J]: u_w × the momentum
/// it gave them (minus the momentum it received).
fn piston_work<C: Calendar>(engine: &EventEngine<C>) -> f64 {
    match engine.boundaries().piston {
        Some(p) => -p.speed * engine.wall_impulse()[2 * p.axis],
        None => 0.0,
    }
}

/// A progress bar of `len` steps counted in `unit` (e.g. "free times"),
/// drawn only when stderr is a terminal.
pub fn progress_bar(len: u64, unit: &str) -> indicatif::ProgressBar {
    use std::io::IsTerminal;
    if std::io::stderr().is_terminal() {
        let bar = indicatif::ProgressBar::new(len);
        let template = format!(
            "{{spinner}} [{{elapsed_precise}}] {{bar:40}} {{pos}}/{{len}} {unit} (eta {{eta}})"
        );
        if let Ok(style) = indicatif::ProgressStyle::with_template(&template) {
            bar.set_style(style);
        }
        bar
    } else {
        indicatif::ProgressBar::hidden()
    }
}
