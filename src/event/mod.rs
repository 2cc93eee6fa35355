//! The event core of the event-driven engine: the event record, exact
//! predictions, and the calendar. Pure and engine-independent: the engine
//! loop (hard and hybrid modes, DESIGN §3) is written against this API.
//!
//! The three concerns live apart, as in DynamO (STYLE habit 7):
//! * [`record`]: what an event is: time \[s], kind named by its source,
//!   the ids involved, the validity stamps captured at prediction, and a
//!   total order for ties;
//! * [`predict`]: *when* things happen on straight lines, as pure
//!   functions returning `Option<f64>` delays \[s] (`None` = no event), with
//!   the round-off rules of Bannerman, Lue & Lue 2014;
//! * [`calendar`]: *in what order*: one time-ordered queue with lazy
//!   invalidation by per-particle counters, and time re-basing for long
//!   runs.
//!
//! A typical cycle of the engine: pop the earliest current event, re-check
//! it against the physics, advance the particles involved to its time and
//! apply it, [`Calendar::invalidate`] them, then predict their new events
//! (stamped with [`Calendar::stamp`]) and push them. Design and measured
//! costs: `notes/event_core.md`.

pub mod calendar;
pub mod predict;
pub mod record;

pub use calendar::{Calendar, CalendarError, LazyHeap, ParticleMinima};
pub use predict::Side;
pub use record::{ClusterId, Event, EventKind, ParticleId, Stamp, WallId};
