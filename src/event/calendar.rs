//! The event calendar: one queue of predicted events, ordered by time, with
//! lazy invalidation by per-particle counters.
//!
//! The calendar only orders; it predicts nothing and knows no physics
//! (STYLE habit 7). Each particle has an event counter ([`Stamp`]); an event
//! carries the counters of the particles it involves as they were at
//! prediction. [`Calendar::invalidate`] bumps a particle's counter in O(1),
//! which makes every event stamped with the old value stale at once; stale
//! events are dropped lazily when they reach the front, never searched for.
//! [`Calendar::pop`] returns the earliest *current* event under the total
//! order of [`Event`], so runs are deterministic, ties included. The engine
//! still re-checks every popped event against the physics (round-off can
//! make a predicted touch obsolete without any counter changing).
//!
//! Two designs implement [`Calendar`] with identical results (tested against
//! a sorted-list model in `tests/calendar.rs`):
//! * [`LazyHeap`]: one `BinaryHeap` of every event, stale entries included.
//! * [`ParticleMinima`]: DynamO-like; each particle keeps its own small
//!   sorted list of events and an index-addressed binary heap orders the
//!   particles by their earliest entry.
//!
//! Their cost per event is measured by `benches/calendar.rs` and reported
//! in `notes/event_core.md`.
//!
//! # Time re-basing and precision
//!
//! An f64 time T carries 53 significant bits, so its resolution is
//! ulp(T) ≈ 2.2e-16 T. After 1e8 events of a system of N = 32 000 hard
//! spheres, T ≈ 2 × 1e8 / N ≈ 6 000 mean free times t_f, and ulp(T) ≈
//! 1.4e-12 t_f; a contact sub-step of a very hard system (T* = 1e-12,
//! t_c/t_f ~ 1e-4, dt = t_c/50 ~ 3e-6 t_f) would then be resolved only to
//! a few parts in 1e7, and an event time computed as "now + delay" loses the
//! low bits of every delay. [`Calendar::rebase`] subtracts a common offset
//! from every stored time so that the clock stays near zero; the engine
//! re-bases the particles' local times by the same offset at the same
//! moment and keeps the accumulated offset (ideally as a compensated sum) to
//! report absolute times.
//!
//! Why nothing is lost: choose the offset `o` = the time of the event being
//! processed (every stored time t ≥ o). For o ≤ t ≤ 2o the difference
//! t − o is exact (Sterbenz's lemma), which covers every event within one
//! elapsed run time of now, i.e. all of them in practice. A time t > 2o is
//! rounded to within ½ ulp(t − o) ≤ ½ ulp(t), no worse than the resolution it
//! already had. Rounding is monotone, so a < b still gives a − o ≤ b − o:
//! the order of events is kept except that two nearly equal times may
//! become equal, and those ties are then broken by the same total order in
//! every design (the stores are rebuilt after re-basing). Re-basing every
//! time the clock doubles (or every fixed number of events) keeps the clock
//! below a bounded value, so the resolution of the clock stays that of the
//! first stretch of the run however long it lasts.

mod lazy_heap;
mod particle_minima;

pub use lazy_heap::LazyHeap;
pub use particle_minima::ParticleMinima;

use crate::event::record::{Event, ParticleId, Stamp};

/// Why the calendar refused an event or a re-basing.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum CalendarError {
    /// The event time (or re-basing offset) is NaN or infinite \[s].
    #[error("event time {time} s is not finite")]
    NonFiniteTime {
        /// The offending time \[s].
        time: f64,
    },
    /// The event names a particle the calendar was not built for.
    #[error("particle {particle} is out of range")]
    UnknownParticle {
        /// The offending id.
        particle: ParticleId,
    },
    /// The event carries a stamp that is already stale for this particle:
    /// it was predicted before the particle's last invalidation.
    #[error("stale stamp for particle {particle}")]
    StaleStamp {
        /// The particle whose counter has moved on.
        particle: ParticleId,
    },
}

/// One calendar of predicted events with lazy invalidation.
pub trait Calendar {
    /// An empty calendar for `particle_count` particles, all counters 0.
    fn with_particles(particle_count: usize) -> Self
    where
        Self: Sized;

    /// Number of particles the calendar was built for.
    fn particle_count(&self) -> usize;

    /// Current event counter of every particle, indexed by id.
    fn counters(&self) -> &[Stamp];

    /// Current event counter of `particle`, to stamp a new prediction.
    ///
    /// Panics if `particle` is out of range (an engine bug, not user data).
    fn stamp(&self, particle: ParticleId) -> Stamp {
        self.counters()[particle as usize]
    }

    /// Schedules `event`. Refuses (and stores nothing) a non-finite time, an
    /// unknown particle, or a stamp that is no longer current.
    fn push(&mut self, event: Event) -> Result<(), CalendarError>;

    /// Bumps the counter of `particle`: every stored event that carries its
    /// previous stamp (as owner or partner) becomes stale. O(1) for the
    /// counter; stale entries are dropped later, lazily.
    ///
    /// Panics if `particle` is out of range (an engine bug, not user data).
    fn invalidate(&mut self, particle: ParticleId);

    /// Removes and returns the earliest current event (total order of
    /// [`Event`]), dropping the stale ones met on the way.
    fn pop(&mut self) -> Option<Event>;

    /// The earliest current event without removing it (stale entries met on
    /// the way are dropped, hence `&mut`).
    fn peek(&mut self) -> Option<Event>;

    /// A guess at the next event, for prefetching only: the front entry as
    /// things stand, possibly stale, possibly to be preceded by a later
    /// push; `None` if there is none or the design cannot tell cheaply.
    /// Changes nothing.
    fn front_hint(&self) -> Option<&Event> {
        None
    }

    /// Number of stored entries, stale ones included [–].
    fn stored(&self) -> usize;

    /// Number of stale entries dropped so far [–] (a run statistic).
    fn stale_dropped(&self) -> u64;

    /// Switches to owner-only invalidation if the design supports it
    /// (returns whether it does): an event then stays live while its
    /// *owner's* stamp is current, and `pop`/`peek` also return events
    /// whose partner went stale, for the engine to hand back to the owner
    /// (DynamO's one-event-per-particle scheme, `notes/event_speed.md`).
    /// Switch it only on an empty calendar.
    fn set_owner_only(&mut self, on: bool) -> bool {
        let _ = on;
        false
    }

    /// Subtracts `offset` \[s] from every stored time (see the module docs
    /// for the precision argument). Stale entries may be dropped on the way.
    /// A non-finite offset is refused and changes nothing.
    fn rebase(&mut self, offset: f64) -> Result<(), CalendarError>;
}

/// Checks `event` against `counters` before it is stored: finite time,
/// known particles, current stamps.
#[inline]
pub(crate) fn check(event: &Event, counters: &[Stamp]) -> Result<(), CalendarError> {
    if !event.time.is_finite() {
        return Err(CalendarError::NonFiniteTime { time: event.time });
    }
    // Straight-line code for the (at most two) stamps: this runs at every
    // push of the engine's hot loop.
    #[inline(always)]
    fn current(
        counters: &[Stamp],
        particle: ParticleId,
        stamp: Stamp,
    ) -> Result<(), CalendarError> {
        match counters.get(particle as usize) {
            None => Err(CalendarError::UnknownParticle { particle }),
            Some(&now) if now != stamp => Err(CalendarError::StaleStamp { particle }),
            Some(_) => Ok(()),
        }
    }
    if let Some(particle) = event.particle {
        current(counters, particle, event.stamp)?;
    }
    if let Some((partner, stamp)) = event.kind.partner() {
        current(counters, partner, stamp)?;
    }
    Ok(())
}
