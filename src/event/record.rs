//! The event record: when, what, who, and the validity stamps captured at
//! prediction.
//!
//! Events are named by their source, as in DynamO (pair interaction, local
//! or wall, global such as cell crossings, system such as sampling). An event
//! is only a claim made at prediction time; the calendar drops it lazily when
//! one of the stamps it carries no longer matches the per-particle counter,
//! and the engine re-checks every event it pops (STYLE habit 7).
//!
//! Ties are broken by a total order on (time, kind, particle, kind payload,
//! stamps) so that every run is deterministic, whatever the insertion order
//! (STYLE habit 10).

use std::cmp::Ordering;

use crate::event::predict::Side;

/// Index of a particle in the system [–].
pub type ParticleId = u32;
/// Index of a wall (fixed plane or piston) in the boundary list [–].
pub type WallId = u32;
/// Index of a contact cluster [–].
pub type ClusterId = u32;
/// Value of a per-particle event counter [–]. The counter is bumped every
/// time the particle's state changes (its predictions are invalidated); an
/// event is valid only while the stamps it carries equal the counters. The
/// counter wraps after 2³² bumps, far more than any event can outlive.
pub type Stamp = u32;

/// What happens, named by its source, with the ids of everything involved
/// besides the owner particle ([`Event::particle`]).
///
/// The declaration order is the tie-break order at equal times: contacts
/// end first (freeing their members), then touches start, then bookkeeping
/// (cell crossings), then cluster steps (so that a touch found exactly at the
/// end of a drift is joined before the next kick, DESIGN §3), then sampling,
/// then the stop.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum EventKind {
    /// A resolved pair contact returns to zero overlap while receding.
    ContactEnd {
        /// The other particle of the contact.
        partner: ParticleId,
        /// The partner's counter at prediction.
        partner_stamp: Stamp,
    },
    /// A resolved sphere–wall (or sphere–piston) contact returns to zero
    /// overlap while receding.
    WallContactEnd {
        /// The wall of the contact.
        wall: WallId,
    },
    /// Two particles reach the touch distance while approaching.
    PairTouch {
        /// The other particle.
        partner: ParticleId,
        /// The partner's counter at prediction.
        partner_stamp: Stamp,
    },
    /// A particle reaches the touch distance from a fixed wall.
    WallTouch {
        /// The wall.
        wall: WallId,
    },
    /// A particle reaches the touch distance from a moving piston.
    PistonTouch {
        /// The piston (a wall with prescribed velocity).
        wall: WallId,
    },
    /// A particle leaves its neighbour-grid cell.
    CellCrossing {
        /// The axis (0, 1, 2) along which it leaves.
        axis: u8,
        /// The face through which it leaves: [`Side::Low`] for the lower
        /// face, [`Side::High`] for the upper one.
        side: Side,
    },
    /// A particle reaches the shell around its neighbour-list centre
    /// (hard mode with shells, `engine::shells`).
    ShellExit,
    /// A contact cluster takes one kick-drift-kick sub-step (DESIGN §3).
    ClusterStep {
        /// The cluster.
        cluster: ClusterId,
    },
    /// An observer samples the system (system event, no owner particle).
    Sample,
    /// The run ends (system event, no owner particle).
    Stop,
}

impl EventKind {
    /// The partner particle and its stamp, for the kinds that involve two
    /// particles.
    #[inline]
    pub fn partner(&self) -> Option<(ParticleId, Stamp)> {
        match *self {
            EventKind::PairTouch {
                partner,
                partner_stamp,
            }
            | EventKind::ContactEnd {
                partner,
                partner_stamp,
            } => Some((partner, partner_stamp)),
            _ => None,
        }
    }

    /// Rank of the kind in the tie-break order (its declaration order).
    #[inline]
    fn rank(&self) -> u8 {
        match self {
            EventKind::ContactEnd { .. } => 0,
            EventKind::WallContactEnd { .. } => 1,
            EventKind::PairTouch { .. } => 2,
            EventKind::WallTouch { .. } => 3,
            EventKind::PistonTouch { .. } => 4,
            EventKind::CellCrossing { .. } => 5,
            EventKind::ShellExit => 6,
            EventKind::ClusterStep { .. } => 7,
            EventKind::Sample => 8,
            EventKind::Stop => 9,
        }
    }
}

/// One predicted event.
///
/// Ordered by the total order (time by [`f64::total_cmp`], kind rank, owner
/// particle with system events last, kind payload, owner stamp); two events
/// compare equal only if every field is equal, so the order is the same
/// whatever the insertion order. The calendar refuses non-finite times, so
/// the NaN and infinity corners of `total_cmp` never matter.
#[derive(Debug, Clone, Copy)]
pub struct Event {
    /// When it happens \[s], on the calendar's current time origin (see
    /// [`crate::event::calendar`] for re-basing).
    pub time: f64,
    /// What happens, with the ids of the other bodies involved.
    pub kind: EventKind,
    /// The owner particle, `None` for system events (sample, stop).
    pub particle: Option<ParticleId>,
    /// The owner's counter at prediction (0 and unused for system events).
    pub stamp: Stamp,
}

impl Event {
    /// An event owned by `particle`, predicted when its counter was `stamp`.
    pub fn new(time: f64, kind: EventKind, particle: ParticleId, stamp: Stamp) -> Self {
        Self {
            time,
            kind,
            particle: Some(particle),
            stamp,
        }
    }

    /// A pair touch of `particle` and `partner` at `time` \[s], with both
    /// counters as captured at prediction.
    pub fn pair_touch(
        time: f64,
        particle: ParticleId,
        stamp: Stamp,
        partner: ParticleId,
        partner_stamp: Stamp,
    ) -> Self {
        Self::new(
            time,
            EventKind::PairTouch {
                partner,
                partner_stamp,
            },
            particle,
            stamp,
        )
    }

    /// A system event (sample, stop) at `time` \[s]; it has no owner and is
    /// never invalidated by counters.
    pub fn system(time: f64, kind: EventKind) -> Self {
        Self {
            time,
            kind,
            particle: None,
            stamp: 0,
        }
    }

    /// [`Self::is_current`], or with `owner_only` only the owner's stamp
    /// (a calendar that hands partner-stale events back to their owner,
    /// [`crate::event::Calendar::set_owner_only`]).
    #[inline]
    pub fn is_live(&self, counters: &[Stamp], owner_only: bool) -> bool {
        if owner_only {
            match self.particle {
                Some(particle) => counters.get(particle as usize) == Some(&self.stamp),
                None => true,
            }
        } else {
            self.is_current(counters)
        }
    }

    /// Whether every stamp the event carries still equals the current
    /// counter in `counters` (indexed by particle). An id out of range makes
    /// the event invalid rather than panicking.
    #[inline]
    pub fn is_current(&self, counters: &[Stamp]) -> bool {
        let owner_current = match self.particle {
            Some(particle) => counters.get(particle as usize) == Some(&self.stamp),
            None => true,
        };
        owner_current
            && match self.kind.partner() {
                Some((partner, partner_stamp)) => {
                    counters.get(partner as usize) == Some(&partner_stamp)
                }
                None => true,
            }
    }
}

impl Ord for Event {
    #[inline]
    fn cmp(&self, other: &Self) -> Ordering {
        // `None < Some` for Option; system events must come after particle
        // events of the same kind rank, which never happens (their ranks are
        // unique), so the plain Option order is enough.
        self.time
            .total_cmp(&other.time)
            .then_with(|| self.kind.rank().cmp(&other.kind.rank()))
            .then_with(|| self.particle.cmp(&other.particle))
            .then_with(|| self.kind.cmp(&other.kind))
            .then_with(|| self.stamp.cmp(&other.stamp))
    }
}

impl PartialOrd for Event {
    #[inline]
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}

impl PartialEq for Event {
    #[inline]
    fn eq(&self, other: &Self) -> bool {
        self.cmp(other) == Ordering::Equal
    }
}

impl Eq for Event {}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ties_are_broken_by_kind_then_particle_then_partner() {
        let wall = Event::new(1.0, EventKind::WallTouch { wall: 0 }, 0, 0);
        let pair_late_owner = Event::pair_touch(1.0, 5, 0, 1, 0);
        let pair_early_owner = Event::pair_touch(1.0, 2, 0, 9, 0);
        let pair_early_partner = Event::pair_touch(1.0, 2, 0, 3, 0);
        let stop = Event::system(1.0, EventKind::Stop);
        let earlier = Event::system(0.5, EventKind::Stop);
        let mut events = [
            stop,
            wall,
            pair_late_owner,
            pair_early_owner,
            earlier,
            pair_early_partner,
        ];
        events.sort();
        assert_eq!(
            events,
            [
                earlier,
                pair_early_partner,
                pair_early_owner,
                pair_late_owner,
                wall,
                stop
            ]
        );
    }

    #[test]
    fn equality_needs_every_field() {
        let a = Event::pair_touch(1.0, 2, 0, 3, 0);
        let b = Event::pair_touch(1.0, 2, 0, 3, 1);
        let c = Event::pair_touch(1.0, 2, 1, 3, 0);
        assert_ne!(a, b);
        assert_ne!(a, c);
        assert_eq!(a, Event::pair_touch(1.0, 2, 0, 3, 0));
    }

    #[test]
    fn stamps_decide_validity() {
        let counters = [3, 7];
        assert!(Event::pair_touch(0.0, 0, 3, 1, 7).is_current(&counters));
        assert!(!Event::pair_touch(0.0, 0, 3, 1, 6).is_current(&counters));
        assert!(!Event::pair_touch(0.0, 0, 2, 1, 7).is_current(&counters));
        assert!(!Event::pair_touch(0.0, 0, 3, 9, 7).is_current(&counters));
        assert!(Event::system(0.0, EventKind::Sample).is_current(&counters));
    }
}
