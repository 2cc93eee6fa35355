//! Everything derived from a validated scene before a run: material
//! constants, box, reduced state, time scales and the DEM step. This is what
//! `softgran check` prints, and what every engine starts from.

use serde::Serialize;

use crate::material::MaterialConstants;
use crate::scene::{InitialTemperature, Scene};
use crate::units;

/// Why the DEM time step has the value it has.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum DtRule {
    /// `engine.dt` was given.
    Explicit,
    /// t_c(engine.reference_speed) / n.
    ReferenceSpeed,
    /// t_c(v_c) / n with v_c the Eq. 23 mean impact speed at the initial T.
    MeanImpactSpeed,
    /// t_c(2 u_w) / n: a start at rest, the largest impact the piston can cause.
    TwicePistonSpeed,
}

/// Constants derived from a scene, all SI unless named reduced.
#[derive(Debug, Clone, Serialize)]
pub struct Derived {
    /// m \[kg].
    pub mass: f64,
    /// k [N m^-3/2], pair stiffness.
    pub stiffness: f64,
    /// k_wall [N m^-3/2].
    pub wall_stiffness: f64,
    /// Γ \[J].
    pub gamma: f64,
    /// N [–].
    pub n_particles: usize,
    /// [Lx, Ly, Lz] \[m].
    pub box_lengths: [f64; 3],
    /// n [m⁻³].
    pub number_density: f64,
    /// ν [–].
    pub volume_fraction: f64,
    /// n* = 8 n R³ [–].
    pub reduced_density: f64,
    /// T₀ [m² s⁻²] of the start (0 at rest).
    pub temperature: f64,
    /// T*₀ = m T₀ / Γ [–].
    pub t_star: f64,
    /// Temperature [m² s⁻²] that sets the time unit t_f: T₀, or the
    /// strong-shock value u_w²/3 (Eq. 47) for a start at rest.
    pub reference_temperature: f64,
    /// v_c = (2/3)√2⟨c⟩ [m/s] at the reference temperature (Eq. 23).
    pub mean_impact_speed: f64,
    /// δ_m / 2R [–] at v_c.
    pub peak_overlap_over_diameter: f64,
    /// t_c(v_c) \[s] (Eqs. 22-23).
    pub contact_time: f64,
    /// t_f \[s] (Eq. 25) at ν and the reference temperature.
    pub mean_free_time: f64,
    /// t_c / t_f from the two lines above [–] (Eq. 26 with its exact constant 21.094).
    pub tc_over_tf: f64,
    /// 21.0 ν g(ν) T*^{2/5} [–] (Eq. 26 as printed).
    pub tc_over_tf_eq26: f64,
    /// λ₀ = R/(3√2ν) \[m] (Eq. 25).
    pub mean_free_path: f64,
    /// DEM time step \[s].
    pub dem_dt: f64,
    /// How `dem_dt` was chosen.
    pub dem_dt_rule: DtRule,
    /// v_ref [m/s] behind `dem_dt` (NaN for an explicit dt).
    pub dem_reference_speed: f64,
    /// Π = m u_w²/Γ [–] (piston scenes).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub piston_parameter: Option<f64>,
    /// M_p0 = u_w / sqrt(5T₀/3) [–] (piston scenes; infinite at rest, written as null).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub piston_mach_number: Option<f64>,
    /// Estimated memory \[bytes].
    pub estimated_memory_bytes: u64,
    #[serde(skip)]
    /// Material constants, for the engines.
    pub constants: MaterialConstants,
}

impl Derived {
    /// Derives the constants of a validated scene.
    pub fn new(scene: &Scene) -> Self {
        let constants = scene.material.constants();
        let radius = constants.radius;
        let lengths = scene.box_lengths();
        let n = scene.domain.n_particles;
        let volume = lengths[0] * lengths[1] * lengths[2];
        let number_density = n as f64 / volume;
        let nu = units::volume_fraction(number_density, radius);
        let temperature = match scene.initial_temperature() {
            InitialTemperature::Reduced(t) => constants.temperature(t),
            InitialTemperature::Si(t) => t,
            InitialTemperature::AtRest => 0.0,
        };
        let piston_speed = scene.piston.map(|p| p.speed);
        let reference_temperature = if temperature > 0.0 {
            temperature
        } else {
            piston_speed.map_or(0.0, |u| u * u / 3.0)
        };
        let mean_impact_speed = units::mean_impact_speed(reference_temperature);
        let contact_time =
            units::contact_time_at_mean_impact(&constants.pair, reference_temperature);
        let mean_free_time = units::mean_free_time(radius, nu, reference_temperature);
        let t_star_ref = constants.t_star(reference_temperature);

        let steps = f64::from(scene.engine.dem_steps_per_contact);
        let (dem_dt, dem_dt_rule, dem_reference_speed) = if let Some(dt) = scene.engine.dt {
            (dt, DtRule::Explicit, f64::NAN)
        } else if let Some(v) = scene.engine.reference_speed {
            (
                constants.pair.duration(v) / steps,
                DtRule::ReferenceSpeed,
                v,
            )
        } else if temperature > 0.0 {
            (
                contact_time / steps,
                DtRule::MeanImpactSpeed,
                mean_impact_speed,
            )
        } else {
            let v = 2.0 * piston_speed.unwrap_or(0.0);
            (
                constants.pair.duration(v) / steps,
                DtRule::TwicePistonSpeed,
                v,
            )
        };

        Self {
            mass: constants.mass,
            stiffness: constants.pair.stiffness,
            wall_stiffness: constants.wall.stiffness,
            gamma: constants.gamma,
            n_particles: n,
            box_lengths: lengths,
            number_density,
            volume_fraction: nu,
            reduced_density: units::reduced_density(number_density, radius),
            temperature,
            t_star: constants.t_star(temperature),
            reference_temperature,
            mean_impact_speed,
            peak_overlap_over_diameter: constants.pair.peak_overlap(mean_impact_speed)
                / (2.0 * radius),
            contact_time,
            mean_free_time,
            tc_over_tf: contact_time / mean_free_time,
            tc_over_tf_eq26: crate::theory::contact_time::ratios(nu, t_star_ref).paper,
            mean_free_path: units::mean_free_path(radius, nu),
            dem_dt,
            dem_dt_rule,
            dem_reference_speed,
            piston_parameter: piston_speed.map(|u| constants.piston_parameter(u)),
            piston_mach_number: piston_speed.map(|u| units::piston_mach_number(u, temperature)),
            estimated_memory_bytes: scene.estimated_memory(),
            constants,
        }
    }

    /// Converts a run span into seconds \[s] (`collisions_per_particle` gives None:
    /// it is counted by the engine, not timed).
    pub fn span_seconds(&self, span: crate::scene::Span) -> Option<f64> {
        match span {
            crate::scene::Span::FreeTimes(k) => Some(k * self.mean_free_time),
            crate::scene::Span::Seconds(s) => Some(s),
            crate::scene::Span::CollisionsPerParticle(_) => None,
        }
    }
}
