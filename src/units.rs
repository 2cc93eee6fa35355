//! Units and the paper's reduced quantities.
//!
//! Everything inside softgran is SI (m, kg, s; temperatures are granular
//! temperatures per unit mass, m² s⁻²). This module converts to and from the
//! reduced quantities of the paper (symbols of `notes/notation.md`):
//!
//! | quantity | definition | source |
//! |---|---|---|
//! | ν | (4/3) π R³ n, solid fraction | §0 |
//! | n* | 8 n R³ = n (2R)³ = 6ν/π | §0 |
//! | T | ⟨\|v − u\|²⟩ / 3 [m² s⁻²] | §0 |
//! | T* | m T / Γ | §0 |
//! | Π | m u_w² / Γ | Eqs. 39–40 |
//! | M_p0 | u_w / sqrt(5 T₀ / 3) | Eq. 27 |
//! | λ₀ | R / (3 √2 ν) | Eq. 25 |
//! | t_f | R / (3 √2 ν ⟨c⟩ g(ν)) | Eq. 25 |
//! | v_c | (2/3) √2 ⟨c⟩, ⟨c⟩ = sqrt(8T/π) | Eq. 23 |

use std::f64::consts::PI;

use crate::hertz::ContactLaw;
use crate::theory::hard_sphere;

/// Volume of one sphere (4/3) π R³ \[m³] for `radius` \[m].
pub fn particle_volume(radius: f64) -> f64 {
    4.0 / 3.0 * PI * radius.powi(3)
}

/// m = (4/3) π R³ ρ_p \[kg] for `radius` \[m] and `density` [kg m⁻³].
pub fn particle_mass(radius: f64, density: f64) -> f64 {
    particle_volume(radius) * density
}

/// ν = (4/3) π R³ n [–] for `number_density` [m⁻³].
pub fn volume_fraction(number_density: f64, radius: f64) -> f64 {
    particle_volume(radius) * number_density
}

/// n = ν / ((4/3) π R³) [m⁻³].
pub fn number_density(volume_fraction: f64, radius: f64) -> f64 {
    volume_fraction / particle_volume(radius)
}

/// n* = 8 n R³ [–] for `number_density` [m⁻³].
pub fn reduced_density(number_density: f64, radius: f64) -> f64 {
    8.0 * number_density * radius.powi(3)
}

/// n* = 6 ν / π [–].
pub fn reduced_density_from_volume_fraction(volume_fraction: f64) -> f64 {
    6.0 * volume_fraction / PI
}

/// ν = π n* / 6 [–].
pub fn volume_fraction_from_reduced_density(reduced_density: f64) -> f64 {
    PI * reduced_density / 6.0
}

/// Granular temperature T = Σ |v − u|² / (3 N) [m² s⁻²] of `velocities`
/// [m/s], u their mean. Zero for an empty slice.
pub fn granular_temperature(velocities: &[nalgebra::Vector3<f64>]) -> f64 {
    if velocities.is_empty() {
        return 0.0;
    }
    let n = velocities.len() as f64;
    let mean = velocities.iter().sum::<nalgebra::Vector3<f64>>() / n;
    velocities
        .iter()
        .map(|v| (v - mean).norm_squared())
        .sum::<f64>()
        / (3.0 * n)
}

/// Piston Mach number M_p0 = u_w / sqrt(5 T₀ / 3) [–] (Eq. 27); infinite for T₀ = 0.
pub fn piston_mach_number(piston_speed: f64, temperature: f64) -> f64 {
    piston_speed / (5.0 * temperature / 3.0).sqrt()
}

/// Dilute mean free path λ₀ = R / (3 √2 ν) \[m] (Eq. 25).
pub fn mean_free_path(radius: f64, volume_fraction: f64) -> f64 {
    radius / (3.0 * 2f64.sqrt() * volume_fraction)
}

/// Maxwell–Boltzmann mean speed ⟨c⟩ = sqrt(8 T / π) [m/s].
pub fn mean_speed(temperature: f64) -> f64 {
    (8.0 * temperature / PI).sqrt()
}

/// The paper's mean normal impact speed v_c = (2/3) √2 ⟨c⟩ [m/s] (Eq. 23).
pub fn mean_impact_speed(temperature: f64) -> f64 {
    2.0 / 3.0 * 2f64.sqrt() * mean_speed(temperature)
}

/// Enskog mean free time t_f = R / (3 √2 ν ⟨c⟩ g(ν)) \[s] (Eq. 25), with g
/// the Percus–Yevick contact value at ν (Eq. 24).
pub fn mean_free_time(radius: f64, volume_fraction: f64, temperature: f64) -> f64 {
    mean_free_path(radius, volume_fraction)
        / (mean_speed(temperature) * hard_sphere::contact_value_py(volume_fraction))
}

/// Hertz contact duration at the paper's mean impact speed (Eq. 23) \[s].
pub fn contact_time_at_mean_impact(pair: &ContactLaw, temperature: f64) -> f64 {
    pair.duration(mean_impact_speed(temperature))
}
