//! Speed against error, side by side (DESIGN.md §6): the same scene in two
//! modes in one process, each mode's cost per particle per mean free time
//! and its error.
//!
//! Errors: per-contact restitution |e − 1| and duration error of an
//! isolated head-on binary contact at the scene's mean impact speed (Eq. 23)
//! against the exact Hertz solution (`hertz`), for the mode's accuracy knob
//! (DEM: dt = t_c(v_ref)/n; hybrid: n_sub); and the bulk observables of a
//! run (z, ψ, t_c, t_f, energy drift per t_f) against a converged reference
//! run, with their statistical errors.
//!
//! DEM contacts start at a random phase inside a step, so its binary errors
//! are averaged over [`DEM_PHASES`] evenly spread starting phases.

use std::time::Instant;

use serde::Serialize;

use crate::Result;
use crate::Vec3;
use crate::derived::Derived;
use crate::engine::dem::{Dem, DemConfig};
use crate::engine::driver::{RunOptions, run_dem};
use crate::engine::event_driver::{MELT_COLLISIONS, melt, run_event};
use crate::engine::{ContactModel, EventEngine};
use crate::material::MaterialConstants;
use crate::scene::{Mode, Scene};
use crate::system::{Boundaries, System};

/// Starting phases averaged for a DEM binary contact [–].
pub const DEM_PHASES: usize = 8;

/// Error of one isolated head-on binary contact [–].
#[derive(Debug, Clone, Copy, Serialize)]
pub struct BinaryError {
    /// |e − 1|, e = outgoing / incoming normal speed.
    pub restitution_error: f64,
    /// |duration / t_c − 1| (DEM: first step with overlap to first without).
    pub duration_error: f64,
}

fn pair(constants: MaterialConstants, speed: f64, gap: f64) -> System {
    let d = 2.0 * constants.radius;
    let length = 12.0 * d;
    let c = 0.5 * length;
    System {
        constants,
        boundaries: Boundaries {
            lengths: [length; 3],
            periodic: [true; 3],
            piston: None,
        },
        positions: vec![
            Vec3::new(c - 0.5 * (d + gap), c, c),
            Vec3::new(c + 0.5 * (d + gap), c, c),
        ],
        velocities: vec![
            Vec3::new(0.5 * speed, 0.0, 0.0),
            Vec3::new(-0.5 * speed, 0.0, 0.0),
        ],
        time: 0.0,
    }
}

/// Head-on binary contact at relative speed `speed` [m/s] in hybrid mode
/// with `substeps` sub-steps.
pub fn hybrid_binary(
    constants: MaterialConstants,
    speed: f64,
    substeps: u32,
) -> Result<BinaryError> {
    let t_c = constants.pair.duration(speed);
    let gap = 0.1 * constants.radius;
    let mut engine: EventEngine = EventEngine::new(
        pair(constants, speed, gap),
        ContactModel::Hybrid { substeps },
    )?;
    engine.run_until(gap / speed + 2.0 * t_c)?;
    let records = engine.take_records();
    let s = engine.snapshot();
    let v = s.velocities[1].x - s.velocities[0].x;
    let duration = records.first().map_or(f64::NAN, |r| r.end - r.start);
    Ok(BinaryError {
        restitution_error: (v / speed - 1.0).abs(),
        duration_error: (duration / t_c - 1.0).abs(),
    })
}

/// Head-on binary contact in DEM with dt = t_c(speed)/`steps_per_contact`,
/// averaged over [`DEM_PHASES`] starting phases.
pub fn dem_binary(
    constants: MaterialConstants,
    speed: f64,
    steps_per_contact: u32,
) -> Result<BinaryError> {
    let t_c = constants.pair.duration(speed);
    let dt = t_c / f64::from(steps_per_contact);
    let (mut e_sum, mut d_sum) = (0.0, 0.0);
    for k in 0..DEM_PHASES {
        let phase = (k as f64 + 0.5) / DEM_PHASES as f64;
        let gap = (3.0 + phase) * speed * dt;
        let mut dem = Dem::new(
            pair(constants, speed, gap),
            DemConfig::new(dt, constants.radius),
        )?;
        let total = ((gap / speed + 2.0 * t_c) / dt).ceil() as u64;
        let mut duration = f64::NAN;
        for _ in 0..total {
            dem.step()?;
            if let Some(r) = dem.ended_contacts().first() {
                duration = r.duration;
            }
        }
        let v = dem.velocities();
        let outgoing = v[1][0] - v[0][0];
        e_sum += (outgoing / speed - 1.0).abs();
        d_sum += (duration / t_c - 1.0).abs();
    }
    let n = DEM_PHASES as f64;
    Ok(BinaryError {
        restitution_error: e_sum / n,
        duration_error: d_sum / n,
    })
}

/// One mode's run of a scene: cost and observables.
#[derive(Debug, Clone, Serialize)]
pub struct ModeRun {
    /// "dem" or "hybrid".
    pub mode: &'static str,
    /// DEM n or hybrid n_sub [–].
    pub knob: u32,
    /// Wall seconds per particle per Enskog mean free time [s].
    pub cost: f64,
    /// Binary-contact errors at the scene's mean impact speed.
    pub binary: BinaryError,
    /// z and its standard error [–].
    pub z: (f64, f64),
    /// ψ and its standard error [–].
    pub psi: (f64, f64),
    /// Mean contact duration [s].
    pub contact_time: f64,
    /// Relative energy drift per mean free time [–].
    pub drift_per_free_time: f64,
}

/// Runs `scene` in `mode` with accuracy knob `knob` (DEM steps per contact
/// or hybrid sub-steps): cost per particle per t_f and errors.
pub fn run_mode(scene: &Scene, mode: Mode, knob: u32) -> Result<ModeRun> {
    let mut scene = scene.clone();
    scene.engine.mode = mode;
    match mode {
        Mode::Dem => scene.engine.dem_steps_per_contact = knob,
        _ => scene.engine.substeps = knob,
    }
    let file = "<compare>";
    let derived = Derived::new(&scene);
    let system = crate::init::initial_state(&scene, &derived, file)?;
    let speed = crate::units::mean_impact_speed(derived.reference_temperature);
    let clock = Instant::now();
    let s = match mode {
        Mode::Dem => run_dem(
            &scene,
            &derived,
            system,
            file,
            RunOptions {
                threads: Some(1),
                ..RunOptions::default()
            },
        )?,
        _ => {
            let system = if crate::init::needs_melting(&scene) {
                melt(system, MELT_COLLISIONS)?
            } else {
                system
            };
            run_event(&scene, &derived, system, file, None)?
        }
    };
    let (z, psi, contact_time, drift, simulated) = (
        (s.z, s.z_stderr),
        (s.psi, s.psi_stderr),
        s.contact.mean_contact_duration,
        s.energy_relative_drift,
        s.simulated_time,
    );
    let wall = clock.elapsed().as_secs_f64();
    let free_times = simulated / derived.mean_free_time;
    let binary = match mode {
        Mode::Dem => dem_binary(derived.constants, speed, knob)?,
        _ => hybrid_binary(derived.constants, speed, knob)?,
    };
    Ok(ModeRun {
        mode: mode.name(),
        knob,
        cost: wall / (derived.n_particles as f64 * free_times),
        binary,
        z,
        psi,
        contact_time,
        drift_per_free_time: drift / free_times.max(f64::MIN_POSITIVE),
    })
}

/// Cost at which a mode reaches the per-contact error `target` |e − 1|,
/// interpolated log-log along its (error, cost) points; None outside their range.
pub fn cost_at_error(runs: &[ModeRun], target: f64) -> Option<f64> {
    let mut points: Vec<(f64, f64)> = runs
        .iter()
        .filter(|r| r.binary.restitution_error > 0.0)
        .map(|r| (r.binary.restitution_error.ln(), r.cost.ln()))
        .collect();
    points.sort_by(|a, b| a.0.total_cmp(&b.0));
    let x = target.ln();
    points.windows(2).find_map(|w| {
        let ((x0, y0), (x1, y1)) = (w[0], w[1]);
        (x0 <= x && x <= x1 && x1 > x0).then(|| (y0 + (y1 - y0) * (x - x0) / (x1 - x0)).exp())
    })
}
