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
//!
//! The head-on contact is the hybrid's best case: its duration is exactly
//! the n_sub sub-steps it is cut into, so it ends on a sub-step boundary.
//! A gas's contacts are oblique and end inside a sub-step, with larger
//! errors (up to 4.5× at n_sub = 50, T* = 1e-4; `notes/speed_vs_error.md`).
//! So both modes also report the error averaged over the collision flux:
//! [`IMPACT_PARAMETERS`] impact parameters with b² evenly spread over
//! [0, (2R)²) (the flux weighting of a gas), DEM also over its phases;
//! the equal-accuracy comparison uses that one.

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

/// Impact parameters of the flux-averaged binary error [–]: b_k = 2R
/// sqrt((k + ½)/K), k < K.
pub const IMPACT_PARAMETERS: usize = 8;

/// Impact parameter number `k` of [`IMPACT_PARAMETERS`] [m].
fn impact_parameter(constants: &MaterialConstants, k: usize) -> f64 {
    2.0 * constants.radius * ((k as f64 + 0.5) / IMPACT_PARAMETERS as f64).sqrt()
}

/// Error of one isolated head-on binary contact [–].
#[derive(Debug, Clone, Copy, Serialize)]
pub struct BinaryError {
    /// |e − 1|, e = outgoing / incoming normal speed.
    pub restitution_error: f64,
    /// |duration / t_c − 1| (DEM: first step with overlap to first without).
    pub duration_error: f64,
    /// | |v'| / |v| − 1 | (relative speed after over before, exactly 1 for
    /// an elastic frictionless contact; |e − 1| head-on) averaged over the
    /// collision flux ([`IMPACT_PARAMETERS`]; DEM also over its phases).
    pub flux_speed_error: f64,
}

/// Two spheres approaching along x at relative speed `speed` [m/s],
/// impact parameter `b` [m] along y, `gap` [m] from touching.
fn pair_at(constants: MaterialConstants, speed: f64, gap: f64, b: f64) -> System {
    let d = 2.0 * constants.radius;
    let length = 12.0 * d;
    let c = 0.5 * length;
    let x = (d * d - b * b).sqrt() + gap;
    System {
        constants,
        boundaries: Boundaries {
            lengths: [length; 3],
            periodic: [true; 3],
            piston: None,
        },
        positions: vec![
            Vec3::new(c - 0.5 * x, c - 0.5 * b, c),
            Vec3::new(c + 0.5 * x, c + 0.5 * b, c),
        ],
        velocities: vec![
            Vec3::new(0.5 * speed, 0.0, 0.0),
            Vec3::new(-0.5 * speed, 0.0, 0.0),
        ],
        time: 0.0,
    }
}

/// Head-on binary contact at relative speed `speed` [m/s] in hybrid mode
/// with `substeps` sub-steps, and the flux average over impact parameters.
pub fn hybrid_binary(
    constants: MaterialConstants,
    speed: f64,
    substeps: u32,
) -> Result<BinaryError> {
    let t_c = constants.pair.duration(speed);
    let gap = 0.1 * constants.radius;
    let mut restitution_error = f64::NAN;
    let mut duration_error = f64::NAN;
    let mut flux_sum = 0.0;
    for k in 0..=IMPACT_PARAMETERS {
        // k = 0: head-on; then the flux-weighted impact parameters.
        let b = if k == 0 {
            0.0
        } else {
            impact_parameter(&constants, k - 1)
        };
        let mut engine: EventEngine = EventEngine::new(
            pair_at(constants, speed, gap, b),
            ContactModel::Hybrid { substeps },
        )?;
        // Oblique contacts last longer than t_c(v) along x: room for 2R/v.
        let d = 2.0 * constants.radius;
        engine.run_until(gap / speed + 2.0 * t_c + 0.5 * d / speed)?;
        let records = engine.take_records();
        let s = engine.snapshot();
        let relative = s.velocities[1] - s.velocities[0];
        if k == 0 {
            restitution_error = (relative.x / speed - 1.0).abs();
            let duration = records.first().map_or(f64::NAN, |r| r.end - r.start);
            duration_error = (duration / t_c - 1.0).abs();
        } else {
            flux_sum += (relative.norm() / speed - 1.0).abs();
        }
    }
    Ok(BinaryError {
        restitution_error,
        duration_error,
        flux_speed_error: flux_sum / IMPACT_PARAMETERS as f64,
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
    let (mut e_sum, mut d_sum, mut flux_sum) = (0.0, 0.0, 0.0);
    let d = 2.0 * constants.radius;
    for k in 0..DEM_PHASES {
        let phase = (k as f64 + 0.5) / DEM_PHASES as f64;
        let gap = (3.0 + phase) * speed * dt;
        // j = 0: head-on; then the flux-weighted impact parameters.
        for j in 0..=IMPACT_PARAMETERS {
            let b = if j == 0 {
                0.0
            } else {
                impact_parameter(&constants, j - 1)
            };
            let mut dem = Dem::new(
                pair_at(constants, speed, gap, b),
                DemConfig::new(dt, constants.radius),
            )?;
            // A bound only: the loop stops when the contact ends.
            let total = ((gap / speed + 2.0 * t_c + 0.5 * d / speed) / dt).ceil() as u64;
            let mut duration = f64::NAN;
            for _ in 0..total {
                dem.step()?;
                if let Some(r) = dem.ended_contacts().first() {
                    duration = r.duration;
                    // Free flight from here: the velocities are final.
                    break;
                }
            }
            let v = dem.velocities();
            let relative = Vec3::from(v[1]) - Vec3::from(v[0]);
            if j == 0 {
                e_sum += (relative.x / speed - 1.0).abs();
                d_sum += (duration / t_c - 1.0).abs();
            } else {
                flux_sum += (relative.norm() / speed - 1.0).abs();
            }
        }
    }
    let n = DEM_PHASES as f64;
    Ok(BinaryError {
        restitution_error: e_sum / n,
        duration_error: d_sum / n,
        flux_speed_error: flux_sum / (n * IMPACT_PARAMETERS as f64),
    })
}

/// One mode's run of a scene: cost and observables.
#[derive(Debug, Clone, Serialize)]
pub struct ModeRun {
    /// "dem" or "hybrid".
    pub mode: &'static str,
    /// DEM n or hybrid n_sub [–].
    pub knob: u32,
    /// Wall seconds per particle per Enskog mean free time \[s].
    pub cost: f64,
    /// Binary-contact errors at the scene's mean impact speed.
    pub binary: BinaryError,
    /// z and its standard error [–].
    pub z: (f64, f64),
    /// ψ and its standard error [–].
    pub psi: (f64, f64),
    /// Mean contact duration \[s].
    pub contact_time: f64,
    /// Relative energy drift per mean free time [–].
    pub drift_per_free_time: f64,
}

/// Runs `scene` in `mode` with accuracy knob `knob` (DEM steps per contact
/// or hybrid sub-steps): cost per particle per t_f and errors. The hybrid
/// takes the scene's `engine.binary`; DEM ignores it.
pub fn run_mode(scene: &Scene, mode: Mode, knob: u32) -> Result<ModeRun> {
    let mut scene = scene.clone();
    scene.engine.mode = mode;
    match mode {
        Mode::Dem => {
            scene.engine.dem_steps_per_contact = knob;
            scene.engine.binary = crate::scene::Binary::Resolved;
        }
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
        .filter(|r| r.binary.flux_speed_error > 0.0)
        .map(|r| (r.binary.flux_speed_error.ln(), r.cost.ln()))
        .collect();
    points.sort_by(|a, b| a.0.total_cmp(&b.0));
    let x = target.ln();
    points.windows(2).find_map(|w| {
        let ((x0, y0), (x1, y1)) = (w[0], w[1]);
        (x0 <= x && x <= x1 && x1 > x0).then(|| (y0 + (y1 - y0) * (x - x0) / (x1 - x0)).exp())
    })
}
