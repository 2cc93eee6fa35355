//! Particle material: the four user parameters and the constants derived from
//! them once (LAMMPS's `coeffs_to_local` habit: convert, then report both).

use serde::{Deserialize, Serialize};

use crate::hertz::{self, ContactLaw};

/// Material of the (identical) particles, as the user gives it. SI units.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Material {
    /// R \[m], particle radius. Default 0.5e-3 (the paper's 1 mm spheres).
    pub radius: f64,
    /// ρ_p [kg m^-3], material density. Default 2500.
    pub density: f64,
    /// E \[Pa], Young's modulus. Default 1e7.
    pub youngs_modulus: f64,
    /// σ [–], Poisson ratio, in (−1, 0.5). Default 0.3.
    pub poisson_ratio: f64,
}

impl Default for Material {
    fn default() -> Self {
        Self {
            radius: 0.5e-3,
            density: 2500.0,
            youngs_modulus: 1.0e7,
            poisson_ratio: 0.3,
        }
    }
}

/// Constants derived from a [`Material`], computed once.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MaterialConstants {
    /// R \[m].
    pub radius: f64,
    /// m = (4/3) π R³ ρ_p \[kg].
    pub mass: f64,
    /// Γ = 16 R³ E / (15 (1 − σ²)) \[J] (Eq. 3).
    pub gamma: f64,
    /// Sphere–sphere law, k = sqrt(2R) E / (3 (1 − σ²)), μ = m/2.
    pub pair: ContactLaw,
    /// Sphere–wall law, k_wall = 2 sqrt(R) E / (3 (1 − σ²)), μ = m.
    pub wall: ContactLaw,
}

impl Material {
    /// Derived constants of this material.
    pub fn constants(&self) -> MaterialConstants {
        let mass = crate::units::particle_mass(self.radius, self.density);
        MaterialConstants {
            radius: self.radius,
            mass,
            gamma: hertz::potential_amplitude(self.radius, self.youngs_modulus, self.poisson_ratio),
            pair: ContactLaw::pair(self.radius, mass, self.youngs_modulus, self.poisson_ratio),
            wall: ContactLaw::wall(self.radius, mass, self.youngs_modulus, self.poisson_ratio),
        }
    }
}

impl MaterialConstants {
    /// T* = m T / Γ [–] for a granular temperature `temperature` [m² s⁻²].
    pub fn t_star(&self, temperature: f64) -> f64 {
        self.mass * temperature / self.gamma
    }

    /// T = Γ T* / m [m² s⁻²] for a reduced temperature `t_star` [–].
    pub fn temperature(&self, t_star: f64) -> f64 {
        self.gamma * t_star / self.mass
    }

    /// Π = m u_w² / Γ [–], the strong-shock parameter of a piston at `speed` [m/s].
    pub fn piston_parameter(&self, speed: f64) -> f64 {
        self.mass * speed * speed / self.gamma
    }
}
