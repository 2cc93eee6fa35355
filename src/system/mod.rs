//! The particle system: state of every particle and the box it lives in.

pub mod boundaries;

pub use boundaries::{Boundaries, PistonWall};

use crate::Vec3;
use crate::material::MaterialConstants;

/// Identical spheres in a box. Positions and velocities are stored at the
/// common time `time` (event-driven engines keep their own lazy local times
/// and synchronise into this before handing the state out).
#[derive(Debug, Clone, PartialEq)]
pub struct System {
    /// Derived material constants (mass, Γ, contact laws).
    pub constants: MaterialConstants,
    /// The box.
    pub boundaries: Boundaries,
    /// Centre positions \[m], wrapped into the box on periodic axes.
    pub positions: Vec<Vec3>,
    /// Velocities [m/s].
    pub velocities: Vec<Vec3>,
    /// Simulated time \[s] of this state.
    pub time: f64,
}

impl System {
    /// Number of particles.
    pub fn len(&self) -> usize {
        self.positions.len()
    }

    /// Whether there are no particles.
    pub fn is_empty(&self) -> bool {
        self.positions.is_empty()
    }

    /// Total momentum Σ m v [kg m/s].
    pub fn momentum(&self) -> Vec3 {
        self.velocities.iter().sum::<Vec3>() * self.constants.mass
    }

    /// Kinetic energy Σ ½ m |v|² \[J].
    pub fn kinetic_energy(&self) -> f64 {
        0.5 * self.constants.mass
            * self
                .velocities
                .iter()
                .map(|v| v.norm_squared())
                .sum::<f64>()
    }

    /// Granular temperature T = ⟨|v − u|²⟩/3 [m² s⁻²].
    pub fn temperature(&self) -> f64 {
        crate::units::granular_temperature(&self.velocities)
    }

    /// Smallest centre distance over all pairs divided by 2R [–] (O(N²):
    /// for tests and checks on small systems).
    pub fn min_pair_distance_ratio(&self) -> f64 {
        let sigma = 2.0 * self.constants.radius;
        let mut best = f64::INFINITY;
        self.for_each_pair_distance(|d| best = best.min(d / sigma));
        best
    }

    /// Hertz energy of every overlap \[J], pairs and walls (the piston at
    /// this state's time), from the positions alone (O(N²), for tests and
    /// checks): equals the engines' elastic energy of their open contacts
    /// when every overlap is a contact.
    pub fn overlap_energy(&self) -> f64 {
        let (radius, sigma) = (self.constants.radius, 2.0 * self.constants.radius);
        let mut total = 0.0;
        self.for_each_pair_distance(|d| total += self.constants.pair.energy(sigma - d));
        for axis in (0..3).filter(|&a| !self.boundaries.periodic[a]) {
            let lower = self.boundaries.lower_wall(axis, self.time);
            let upper = self.boundaries.upper_wall(axis);
            for p in &self.positions {
                total += self.constants.wall.energy(radius - (p[axis] - lower));
                total += self.constants.wall.energy(radius - (upper - p[axis]));
            }
        }
        total
    }

    /// Calls `f` with the centre distance \[m] of every pair (minimum image).
    fn for_each_pair_distance(&self, mut f: impl FnMut(f64)) {
        for i in 0..self.len() {
            for j in i + 1..self.len() {
                let d = self
                    .boundaries
                    .minimum_image(self.positions[j] - self.positions[i])
                    .norm();
                f(d);
            }
        }
    }
}
