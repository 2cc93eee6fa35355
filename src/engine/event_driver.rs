//! A scene's run on the event-driven engine (`hard` and `hybrid` modes):
//! equilibrate, rescale to the target temperature, measure in blocks,
//! summarise into `summary.json`.
//!
//! Spans: seconds and free times are times; `collisions_per_particle = c`
//! is converted to c·t_f with the Enskog t_f (Eq. 25) of the start, since
//! the measurement is made over fixed simulated times.
//!
//! Measurement: the measured stretch is cut into [`BLOCKS`] blocks of equal
//! simulated time, each sampled [`SAMPLES_PER_BLOCK`] times. Per block:
//! ⟨T⟩ and ⟨U⟩ (elastic energy) from the samples, the pair virial from the
//! engine's exact running integral (impulses in hard mode, the kick-weighted
//! contact virial in hybrid), hence z_b = 1 + W_b/(3 N m ⟨T⟩_b Δt) and
//! ψ_b = 3/2 + ⟨U⟩_b/(N m ⟨T⟩_b); contacts that ended in the block give its
//! mean duration and t_f,b = N Δt/(2 contacts). Means and standard errors
//! are over blocks (each block lasts the measured time/20, many free times in
//! the default runs, so blocks are nearly independent).
//!
//! Rescale (`initial.rescale`, default on): after equilibration the peculiar
//! velocities are scaled to the target T; the system then re-equilibrates
//! for 2 t_f and is rescaled again, up to 5 times, until the measured T is
//! within 1 % of the target (part of each rescale turns into elastic energy).

use std::time::Instant;

use serde::Serialize;

use super::event_loop::{ContactModel, ContactRecord, EventEngine, EventStatistics};
use super::event_output::Outputs;
use crate::derived::Derived;
use crate::error::InputError;
use crate::scene::{Mode, Scene, Span};
use crate::system::System;
use crate::{Error, Result};

/// Blocks of the measured stretch [–].
pub const BLOCKS: usize = 20;
/// Samples of T and U per block [–].
pub const SAMPLES_PER_BLOCK: usize = 10;
/// Most rescale rounds after equilibration [–].
pub const MAX_RESCALES: usize = 5;

/// `summary.json` of a hard or hybrid run. SI units; reduced quantities named so.
#[derive(Debug, Clone, Serialize)]
pub struct EventSummary {
    /// "hard" or "hybrid".
    pub mode: &'static str,
    /// softgran version.
    pub version: &'static str,
    /// Seed of the initial state.
    pub seed: u64,
    /// N [–].
    pub n_particles: usize,
    /// ν [–].
    pub volume_fraction: f64,
    /// Measured ⟨T⟩* [–].
    pub t_star: f64,
    /// Measured ⟨T⟩ [m² s⁻²].
    pub temperature: f64,
    /// Target T*₀ of the scene [–].
    pub target_t_star: f64,
    /// Rescale rounds done after equilibration [–].
    pub rescales: usize,
    /// z = p/(n m T) [–] and its standard error over blocks.
    pub z: f64,
    /// Standard error of z [–].
    pub z_stderr: f64,
    /// ψ = (kinetic + elastic)/(N m T) [–].
    pub psi: f64,
    /// Standard error of ψ [–].
    pub psi_stderr: f64,
    /// Pair contacts (collisions in hard mode) that ended in the measured stretch [–].
    pub contacts: u64,
    /// Wall contacts that ended in the measured stretch [–].
    pub wall_contacts: u64,
    /// Mean pair-contact duration t_c [s] (0 in hard mode).
    pub mean_contact_duration: f64,
    /// Standard error of t_c [s].
    pub mean_contact_duration_stderr: f64,
    /// Measured mean free time t_f = N × time / (2 × pair contacts) [s].
    pub mean_free_time: f64,
    /// Standard error of t_f [s].
    pub mean_free_time_stderr: f64,
    /// Measured t_c / t_f [–].
    pub tc_over_tf: f64,
    /// Standard error of t_c / t_f over blocks [–].
    pub tc_over_tf_stderr: f64,
    /// Eq. 26 with the paper's 21.0 at the measured ν and T* [–].
    pub tc_over_tf_eq26: f64,
    /// Eq. 26 with the exact constant 21.094 [–].
    pub tc_over_tf_eq26_exact_constant: f64,
    /// Eq. 26 with the Maxwell–Boltzmann flux average of t_c (21.294) [–].
    pub tc_over_tf_flux_averaged: f64,
    /// Fraction of pair contacts that were ever part of a cluster of ≥ 3 [–].
    pub multibody_fraction: f64,
    /// Mean normal impact speed of pair contacts [m/s].
    pub mean_impact_speed: f64,
    /// Mean peak overlap of pair contacts over 2R [–].
    pub mean_peak_overlap_over_diameter: f64,
    /// Relative change of E (minus piston work) over the measured stretch [–].
    pub energy_relative_drift: f64,
    /// Simulated time, equilibration included [s].
    pub simulated_time: f64,
    /// Simulated time of the measured stretch [s].
    pub measured_time: f64,
    /// Wall-clock seconds of the whole run, equilibration included [s].
    pub wall_seconds: f64,
    /// Events processed, equilibration included [–].
    pub events: u64,
    /// Cluster sub-steps, equilibration included [–].
    pub substeps: u64,
    /// Engine counters.
    pub statistics: EventStatistics,
    /// Stale events the calendar dropped [–].
    pub stale_events: u64,
    /// Σ m v at the end [kg m/s].
    pub final_momentum: [f64; 3],
    /// Piston scenes: the fitted shock (`observe::shock`), flattened.
    #[serde(flatten, skip_serializing_if = "Option::is_none")]
    pub shock: Option<ShockSummary>,
}

/// Shock keys of `summary.json` for a piston scene into a gas at rest.
#[derive(Debug, Clone, Serialize)]
pub struct ShockSummary {
    /// ρ₁/ρ₀ [–].
    pub shock_density_ratio: f64,
    /// Its standard error [–].
    pub shock_density_ratio_stderr: f64,
    /// U_s/u_w [–].
    pub shock_speed_ratio: f64,
    /// Its standard error [–].
    pub shock_speed_ratio_stderr: f64,
    /// 3 T₁/u_w² [–].
    pub shock_temperature_ratio: f64,
    /// ν₁ [–].
    pub post_shock_volume_fraction: f64,
    /// Mean force per area on the piston over the fit window [Pa].
    pub piston_pressure: f64,
    /// [first, last] profile sample of the fit [s].
    pub shock_fit_window: [f64; 2],
    /// Profile samples in the fit [–].
    pub shock_fit_samples: usize,
}

/// One block's accumulators.
#[derive(Debug, Clone, Copy, Default)]
struct Block {
    temperature: f64,
    elastic: f64,
    samples: usize,
    virial: f64,
    duration: f64,
    pair_contacts: u64,
    duration_sum: f64,
}

fn mean_and_stderr(values: &[f64]) -> (f64, f64) {
    let n = values.len() as f64;
    if values.is_empty() {
        return (f64::NAN, f64::NAN);
    }
    let mean = values.iter().sum::<f64>() / n;
    if values.len() < 2 {
        return (mean, f64::NAN);
    }
    let var = values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0);
    (mean, (var / n).sqrt())
}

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
/// (`engine::event_output`); the summary is returned, not written.
pub fn run_event(
    scene: &Scene,
    derived: &Derived,
    system: System,
    file: &str,
    output: Option<&std::path::Path>,
) -> Result<EventSummary> {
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
    let mass = derived.mass;
    let n = derived.n_particles as f64;
    let mut engine: EventEngine = EventEngine::new(system, model)?;
    let mut outputs = Outputs::start(output, scene, derived, file, engine.time())?;
    let progress = progress_bar(
        ((equilibrate + duration) / derived.mean_free_time.max(f64::MIN_POSITIVE)).ceil() as u64,
        "free times",
    );
    let tick = |engine: &EventEngine| {
        progress.set_position((engine.time() / derived.mean_free_time) as u64);
    };

    // Equilibration, in steps of one free time for the progress bar.
    let t_eq = engine.time() + equilibrate;
    while engine.time() < t_eq {
        let next = (engine.time() + derived.mean_free_time).min(t_eq);
        outputs.run_to(&mut engine, next, 0)?;
        engine.check_finite()?;
        tick(&engine);
    }
    let mut rescales = 0;
    if scene.initial.rescale && derived.temperature > 0.0 {
        for _ in 0..MAX_RESCALES {
            let measured = engine.snapshot().temperature();
            if (measured / derived.temperature - 1.0).abs() <= 0.01 && rescales > 0 {
                break;
            }
            engine.rescale_temperature(derived.temperature)?;
            rescales += 1;
            let settle = engine.time() + 2.0 * derived.mean_free_time;
            outputs.run_to(&mut engine, settle, 0)?;
        }
    }
    outputs.flush()?;
    engine.take_records();

    // Measurement.
    let start = engine.time();
    let energy_start = total_energy(&engine) - piston_work(&engine);
    let block_time = duration / BLOCKS as f64;
    let mut blocks = vec![Block::default(); BLOCKS];
    let mut impact_sum = 0.0;
    let mut peak_sum = 0.0;
    let mut multibody = 0u64;
    let mut wall_contacts = 0u64;
    let mut all_pairs = 0u64;
    for (b, block) in blocks.iter_mut().enumerate() {
        let block_start = start + b as f64 * block_time;
        let virial_start = engine.virial();
        for k in 1..=SAMPLES_PER_BLOCK {
            let t = block_start + block_time * k as f64 / SAMPLES_PER_BLOCK as f64;
            outputs.run_to(&mut engine, t, 1)?;
            let s = engine.snapshot();
            block.temperature += s.temperature();
            block.elastic += engine.elastic_energy();
            block.samples += 1;
            for r in engine.take_records() {
                record(
                    r,
                    block,
                    &mut wall_contacts,
                    &mut all_pairs,
                    &mut multibody,
                    &mut impact_sum,
                    &mut peak_sum,
                );
            }
            tick(&engine);
        }
        engine.check_finite()?;
        outputs.flush()?;
        block.virial = engine.virial() - virial_start;
        block.duration = block_time;
    }
    progress.finish_and_clear();
    let end_system = engine.snapshot();
    let energy_end = total_energy(&engine) - piston_work(&engine);

    let temperatures: Vec<f64> = blocks
        .iter()
        .map(|b| b.temperature / b.samples as f64)
        .collect();
    let z: Vec<f64> = blocks
        .iter()
        .zip(&temperatures)
        .map(|(b, &t)| 1.0 + b.virial / (3.0 * n * mass * t * b.duration))
        .collect();
    let psi: Vec<f64> = blocks
        .iter()
        .zip(&temperatures)
        .map(|(b, &t)| 1.5 + b.elastic / b.samples as f64 / (n * mass * t))
        .collect();
    let durations: Vec<f64> = blocks
        .iter()
        .filter(|b| b.pair_contacts > 0)
        .map(|b| b.duration_sum / b.pair_contacts as f64)
        .collect();
    let free_times: Vec<f64> = blocks
        .iter()
        .filter(|b| b.pair_contacts > 0)
        .map(|b| n * b.duration / (2.0 * b.pair_contacts as f64))
        .collect();
    let ratios: Vec<f64> = durations
        .iter()
        .zip(&free_times)
        .map(|(c, f)| c / f)
        .collect();
    let (temperature, _) = mean_and_stderr(&temperatures);
    let (z, z_stderr) = mean_and_stderr(&z);
    let (psi, psi_stderr) = mean_and_stderr(&psi);
    let (tc, tc_stderr) = mean_and_stderr(&durations);
    let (tf, tf_stderr) = mean_and_stderr(&free_times);
    let (ratio, ratio_stderr) = mean_and_stderr(&ratios);
    let t_star = derived.constants.t_star(temperature);
    let nu = derived.volume_fraction;
    let eq26 = crate::theory::contact_time::ratios(nu, t_star);
    let stats = engine.statistics().clone();
    let momentum = end_system.momentum();
    let shock = scene.piston.and_then(|p| {
        let fit = crate::observe::shock::fit_shock(&outputs.profile_samples, nu, p.speed)?;
        let axis = p.axis.index();
        let area: f64 = (0..3)
            .filter(|&a| a != axis)
            .map(|a| derived.box_lengths[a])
            .product();
        let at = |t: f64| {
            outputs
                .piston_impulse
                .iter()
                .find(|(s, _)| *s >= t)
                .copied()
        };
        let pressure = match (at(fit.fit_window[0]), at(fit.fit_window[1])) {
            (Some((ta, ia)), Some((tb, ib))) if tb > ta => -(ib - ia) / (area * (tb - ta)),
            _ => f64::NAN,
        };
        Some(ShockSummary {
            shock_density_ratio: fit.density_ratio,
            shock_density_ratio_stderr: fit.density_ratio_stderr,
            shock_speed_ratio: fit.shock_speed_ratio,
            shock_speed_ratio_stderr: fit.shock_speed_ratio_stderr,
            shock_temperature_ratio: fit.temperature_ratio,
            post_shock_volume_fraction: fit.post_shock_volume_fraction,
            piston_pressure: pressure,
            shock_fit_window: fit.fit_window,
            shock_fit_samples: fit.samples,
        })
    });
    // Relative to the larger of the energies involved (a start at rest has
    // none until the piston works on it).
    let scale = energy_start
        .abs()
        .max((energy_end + piston_work(&engine)).abs())
        .max(f64::MIN_POSITIVE);
    Ok(EventSummary {
        mode: scene.engine.mode.name(),
        version: env!("CARGO_PKG_VERSION"),
        seed: scene.initial.seed,
        n_particles: derived.n_particles,
        volume_fraction: nu,
        t_star,
        temperature,
        target_t_star: derived.t_star,
        rescales,
        z,
        z_stderr,
        psi,
        psi_stderr,
        contacts: all_pairs,
        wall_contacts,
        mean_contact_duration: tc,
        mean_contact_duration_stderr: tc_stderr,
        mean_free_time: tf,
        mean_free_time_stderr: tf_stderr,
        tc_over_tf: ratio,
        tc_over_tf_stderr: ratio_stderr,
        tc_over_tf_eq26: eq26.paper,
        tc_over_tf_eq26_exact_constant: eq26.exact_constant,
        tc_over_tf_flux_averaged: eq26.flux_averaged,
        multibody_fraction: if all_pairs > 0 {
            multibody as f64 / all_pairs as f64
        } else {
            0.0
        },
        mean_impact_speed: if all_pairs > 0 {
            impact_sum / all_pairs as f64
        } else {
            0.0
        },
        mean_peak_overlap_over_diameter: if all_pairs > 0 {
            peak_sum / all_pairs as f64 / (2.0 * derived.constants.radius)
        } else {
            0.0
        },
        energy_relative_drift: (energy_end - energy_start) / scale,
        simulated_time: engine.time(),
        measured_time: duration,
        wall_seconds: clock.elapsed().as_secs_f64(),
        events: stats.events(),
        substeps: stats.substeps,
        statistics: stats,
        stale_events: engine.stale_dropped(),
        final_momentum: [momentum.x, momentum.y, momentum.z],
        shock,
    })
}

#[allow(clippy::too_many_arguments)]
fn record(
    r: ContactRecord,
    block: &mut Block,
    wall_contacts: &mut u64,
    all_pairs: &mut u64,
    multibody: &mut u64,
    impact_sum: &mut f64,
    peak_sum: &mut f64,
) {
    if r.wall {
        *wall_contacts += 1;
        return;
    }
    block.pair_contacts += 1;
    block.duration_sum += r.end - r.start;
    *all_pairs += 1;
    *impact_sum += r.impact_speed;
    *peak_sum += r.peak_overlap;
    if r.largest_cluster >= 3 {
        *multibody += 1;
    }
}

fn total_energy<C: crate::event::Calendar>(engine: &EventEngine<C>) -> f64 {
    engine.snapshot().kinetic_energy() + engine.elastic_energy()
}

/// Work done by the piston on the particles so far [J]: u_w × the momentum
/// it gave them (minus the momentum it received).
fn piston_work<C: crate::event::Calendar>(engine: &EventEngine<C>) -> f64 {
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
