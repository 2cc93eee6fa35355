//! Engines: the event-driven engine of `hard` and `hybrid` modes.

pub mod cluster;
pub mod event_loop;
pub mod grid;

pub use event_loop::{ContactModel, ContactRecord, EventEngine, EventStatistics};
