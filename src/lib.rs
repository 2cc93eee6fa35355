//! # softgran
//!
//! A research engine for gases and fluids of soft, elastic, frictionless
//! spheres interacting by Hertz contacts, built around the paper's theory of
//! wave propagation in soft granular gases (see `shared/physics/EQUATIONS.md`).
//!
//! Three interchangeable modes share one scene format and one set of
//! observables: `hybrid` (event-driven free flight with resolved Hertz
//! contacts, the default), `dem` (fixed-step velocity Verlet, the reference)
//! and `hard` (instantaneous elastic collisions, the T* → 0 limit).
//!
//! Units: SI throughout (m, kg, s, Pa, J); temperatures are granular
//! temperatures per unit mass, T = ⟨|v − u|²⟩/3 [m² s⁻²]. Reduced quantities
//! (ν, n*, T*, Π) are converted in [`units`] and named so.

pub mod alloc_stats;
pub mod cli;
pub mod compare;
pub mod derived;
pub mod engine;
pub mod error;
pub mod event;
pub mod hertz;
pub mod init;
pub mod material;
pub mod neighbour;
pub mod observe;
pub mod plot;
pub mod quadrature;
pub mod scatter;
pub mod scene;
pub mod system;
pub mod theory;
pub mod units;

pub use error::{Error, InputError, Result};

/// Three-vector of f64 used for positions \[m] and velocities [m/s].
pub type Vec3 = nalgebra::Vector3<f64>;
