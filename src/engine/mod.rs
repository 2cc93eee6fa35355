//! Engines. Each advances a [`crate::system::System`] and reports through
//! the shared observers of [`crate::observe`].
//!
//! * [`event_loop`], [`cluster`], [`grid`]: the event-driven engine of
//!   `hard` mode (instantaneous collisions) and `hybrid` mode (resolved
//!   Hertz contacts in clusters, DESIGN.md §3);
//! * [`dem`]: fixed-step velocity Verlet with Hertz forces (DESIGN.md §4),
//!   the reference the hybrid is measured against;
//! * [`driver`]: a scene's run (equilibrate, rescale, measure) on an
//!   engine, its observers and its `summary.json`.

pub mod cluster;
pub mod dem;
pub mod driver;
pub mod event_driver;
pub mod event_loop;
pub mod exact;
pub mod grid;
mod prefetch;
pub mod shells;
pub mod stepped;
pub mod summary;

pub use event_loop::{ContactModel, ContactRecord, EventEngine, EventStatistics, HardScheme};
pub use summary::RunSummary;
