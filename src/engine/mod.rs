//! Engines. Each advances a [`crate::system::System`] and reports through
//! the shared observers of [`crate::observe`].
//!
//! * [`dem`]: fixed-step velocity Verlet with Hertz forces (DESIGN.md §4),
//!   the reference the hybrid is measured against;
//! * [`driver`]: a scene's run (equilibrate, rescale, measure) on an
//!   engine, its observers and its `summary.json`.

pub mod dem;
pub mod driver;
