//! `summary.json`: one type for every mode, so that scripts read the same
//! keys whatever produced them. The contract keys (README, issue: observers)
//! are top level; what only one kind of engine has sits in `dem` or `event`
//! extras, flattened into the same JSON object.
//!
//! Units: SI; reduced quantities are named so.

use serde::Serialize;

use super::event_loop::EventStatistics;
use crate::derived::{Derived, DtRule};
use crate::observe::contacts::ContactSummary;
use crate::observe::profile::ProfileObserver;
use crate::observe::thermo::EquationOfState;
use crate::scene::Scene;

/// `summary.json` of a run in any mode.
#[derive(Debug, Clone, Serialize)]
pub struct RunSummary {
    /// "dem", "hard" or "hybrid".
    pub mode: &'static str,
    /// softgran version.
    pub version: &'static str,
    /// Seed of the initial state.
    pub seed: u64,
    /// N [–].
    pub n_particles: usize,
    /// ν [–] of the initial box.
    pub volume_fraction: f64,
    /// Measured ⟨T⟩* = m ⟨T⟩/Γ over the measured stretch [–].
    pub t_star: f64,
    /// Measured ⟨T⟩ [m² s⁻²].
    pub temperature: f64,
    /// Target T*₀ of the scene [–].
    pub target_t_star: f64,
    /// Rescale rounds done after equilibration [–].
    pub rescales: usize,
    /// z = p/(n m T) [–] from the kinetic part and the time-integrated
    /// contact virial.
    pub z: f64,
    /// Standard error of z (blocking analysis) [–].
    pub z_stderr: f64,
    /// ψ = (kinetic + elastic)/(N m T) [–].
    pub psi: f64,
    /// Standard error of ψ [–].
    pub psi_stderr: f64,
    /// Contact statistics (`observe::contacts`), flattened.
    #[serde(flatten)]
    pub contact: ContactSummary,
    /// Eq. 26 with the paper's 21.0 at the measured ν and T* [–].
    pub tc_over_tf_eq26: f64,
    /// Eq. 26 with the exact constant 21.094 [–].
    pub tc_over_tf_eq26_exact_constant: f64,
    /// Eq. 26 with the Maxwell–Boltzmann flux average of t_c (21.294) [–].
    pub tc_over_tf_flux_averaged: f64,
    /// Mean peak overlap of pair contacts over 2R [–].
    pub mean_peak_overlap_over_diameter: f64,
    /// Relative change of E − W_piston over the measured stretch [–].
    pub energy_relative_drift: f64,
    /// Simulated time, equilibration included \[s].
    pub simulated_time: f64,
    /// Simulated time of the measured stretch \[s].
    pub measured_time: f64,
    /// Wall-clock seconds of the whole run, equilibration included \[s].
    pub wall_seconds: f64,
    /// Events processed, equilibration included [–] (0 in DEM).
    pub events: u64,
    /// Cluster sub-steps (DEM: steps), equilibration included [–].
    pub substeps: u64,
    /// Sample intervals per fine block of the error analysis [–].
    pub block_samples: u64,
    /// Fine blocks of the measured stretch [–].
    pub blocks: usize,
    /// Blocks at the blocking level that gave z's error [–].
    pub error_blocks: usize,
    /// Σ m v at the end [kg m/s].
    pub final_momentum: [f64; 3],
    /// Piston scenes: the fitted shock (`observe::shock`), flattened.
    #[serde(flatten, skip_serializing_if = "Option::is_none")]
    pub shock: Option<ShockSummary>,
    /// DEM runs: step and neighbour-list details, flattened.
    #[serde(flatten, skip_serializing_if = "Option::is_none")]
    pub dem: Option<DemDetails>,
    /// Hard and hybrid runs: engine counters, flattened.
    #[serde(flatten, skip_serializing_if = "Option::is_none")]
    pub event: Option<EventDetails>,
}

/// Shock keys of `summary.json` for a piston scene.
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
    /// Its standard error [–].
    pub shock_temperature_ratio_stderr: f64,
    /// ν₁ [–].
    pub post_shock_volume_fraction: f64,
    /// Mean force per area on the piston over the fit window \[Pa].
    pub piston_pressure: f64,
    /// [first, last] profile sample of the fit \[s].
    pub shock_fit_window: [f64; 2],
    /// Profile samples in the fit [–].
    pub shock_fit_samples: usize,
}

impl ShockSummary {
    /// The shock fitted from a run's profiles (None without a piston or
    /// when no sample shows a shock).
    pub fn fit(scene: &Scene, derived: &Derived, profiles: &ProfileObserver) -> Option<Self> {
        let piston = scene.piston?;
        let fit = crate::observe::shock::fit_shock(
            &profiles.samples,
            derived.volume_fraction,
            piston.speed,
        )?;
        Some(Self {
            shock_density_ratio: fit.density_ratio,
            shock_density_ratio_stderr: fit.density_ratio_stderr,
            shock_speed_ratio: fit.shock_speed_ratio,
            shock_speed_ratio_stderr: fit.shock_speed_ratio_stderr,
            shock_temperature_ratio: fit.temperature_ratio,
            shock_temperature_ratio_stderr: fit.temperature_ratio_stderr,
            post_shock_volume_fraction: fit.post_shock_volume_fraction,
            piston_pressure: profiles.piston_pressure(fit.fit_window[0], fit.fit_window[1]),
            shock_fit_window: fit.fit_window,
            shock_fit_samples: fit.samples,
        })
    }
}

/// What only a DEM run reports.
#[derive(Debug, Clone, Serialize)]
pub struct DemDetails {
    /// dt \[s].
    pub dt: f64,
    /// How dt was chosen.
    pub dt_rule: DtRule,
    /// t_c(v_c) / dt [–], steps per mean contact.
    pub steps_per_contact_time: f64,
    /// Steps done, equilibration included [–].
    pub steps: u64,
    /// Steps of the equilibration (and rescale rounds) [–].
    pub equilibration_steps: u64,
    /// N × steps / wall_seconds [particle-steps s⁻¹].
    pub particle_steps_per_second: f64,
    /// Worker threads [–].
    pub threads: usize,
    /// max over steps of |E − W_piston − start value| / the drift's scale [–].
    pub energy_max_relative_deviation: f64,
    /// Enskog t_f at T₀ (Eq. 25) \[s].
    pub enskog_mean_free_time: f64,
    /// t_c(v_c) at T₀ (Eqs. 22–23) \[s].
    pub contact_time: f64,
    /// Verlet skin used \[m].
    pub skin: f64,
    /// Verlet list builds [–].
    pub neighbour_rebuilds: u64,
}

/// What only a hard or hybrid run reports.
#[derive(Debug, Clone, Serialize)]
pub struct EventDetails {
    /// Engine counters.
    pub statistics: EventStatistics,
    /// Stale events the calendar dropped [–].
    pub stale_events: u64,
}

/// The parts every driver hands over to build a [`RunSummary`].
pub struct Parts<'a> {
    /// The scene.
    pub scene: &'a Scene,
    /// Its derived constants.
    pub derived: &'a Derived,
    /// Thermo averages of the measured stretch.
    pub eos: EquationOfState,
    /// Contact statistics of the measured stretch.
    pub contact: ContactSummary,
    /// Profiles, when sampled.
    pub profiles: Option<&'a ProfileObserver>,
    /// Rescale rounds [–].
    pub rescales: usize,
    /// Relative energy drift over the measured stretch [–].
    pub energy_relative_drift: f64,
    /// Simulated time, equilibration included \[s].
    pub simulated_time: f64,
    /// Wall-clock seconds \[s].
    pub wall_seconds: f64,
    /// Events [–].
    pub events: u64,
    /// Sub-steps (DEM: steps) [–].
    pub substeps: u64,
    /// Σ m v at the end [kg m/s].
    pub final_momentum: [f64; 3],
}

impl RunSummary {
    /// Assembles the summary (without mode extras).
    pub fn new(p: Parts<'_>) -> Self {
        let derived = p.derived;
        let t_star = derived.constants.t_star(p.eos.temperature);
        let nu = derived.volume_fraction;
        let eq26 = crate::theory::contact_time::ratios(nu, t_star);
        let shock = p
            .profiles
            .and_then(|prof| ShockSummary::fit(p.scene, derived, prof));
        let peak = if p.contact.contacts > 0 {
            p.contact.mean_peak_overlap / (2.0 * derived.constants.radius)
        } else {
            0.0
        };
        Self {
            mode: p.scene.engine.mode.name(),
            version: env!("CARGO_PKG_VERSION"),
            seed: p.scene.initial.seed,
            n_particles: derived.n_particles,
            volume_fraction: nu,
            t_star,
            temperature: p.eos.temperature,
            target_t_star: derived.t_star,
            rescales: p.rescales,
            z: p.eos.z,
            z_stderr: p.eos.z_stderr,
            psi: p.eos.psi,
            psi_stderr: p.eos.psi_stderr,
            contact: p.contact,
            tc_over_tf_eq26: eq26.paper,
            tc_over_tf_eq26_exact_constant: eq26.exact_constant,
            tc_over_tf_flux_averaged: eq26.flux_averaged,
            mean_peak_overlap_over_diameter: peak,
            energy_relative_drift: p.energy_relative_drift,
            simulated_time: p.simulated_time,
            measured_time: p.eos.time,
            wall_seconds: p.wall_seconds,
            events: p.events,
            substeps: p.substeps,
            block_samples: p.eos.block_samples,
            blocks: p.eos.blocks,
            error_blocks: p.eos.error_blocks,
            final_momentum: p.final_momentum,
            shock,
            dem: None,
            event: None,
        }
    }
}
