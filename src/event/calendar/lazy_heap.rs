//! Calendar design (a): one binary heap of every prediction.

use std::cmp::Reverse;
use std::collections::BinaryHeap;

use super::{Calendar, CalendarError, check};
use crate::event::record::{Event, ParticleId, Stamp};

/// One `BinaryHeap<Reverse<Event>>` holding every prediction, stale ones
/// included, plus the per-particle counters.
///
/// push is O(log n), invalidate O(1), pop O(log n) per entry removed (stale
/// entries are removed when they reach the top). The heap holds every
/// prediction not yet reached by the clock, so it grows to about
/// (predictions per event) × (events per prediction horizon); when it
/// exceeds twice its size after the last compaction (and at least
/// 4 N + 1024 entries), it is compacted in place (O(n), amortised O(1) per
/// push), which bounds the memory by a constant factor of the live events.
#[derive(Debug, Clone)]
pub struct LazyHeap {
    heap: BinaryHeap<Reverse<Event>>,
    counters: Vec<Stamp>,
    stale_dropped: u64,
    compaction_limit: usize,
}

impl LazyHeap {
    fn floor_limit(&self) -> usize {
        4 * self.counters.len() + 1024
    }

    /// Drops every stale entry now, O(n) (also done automatically when the
    /// heap grows past its limit).
    pub fn compact(&mut self) {
        let before = self.heap.len();
        let counters = &self.counters;
        self.heap
            .retain(|Reverse(event)| event.is_current(counters));
        self.stale_dropped += (before - self.heap.len()) as u64;
        self.compaction_limit = (2 * self.heap.len()).max(self.floor_limit());
    }
}

impl Calendar for LazyHeap {
    fn with_particles(particle_count: usize) -> Self {
        let mut calendar = Self {
            heap: BinaryHeap::new(),
            counters: vec![0; particle_count],
            stale_dropped: 0,
            compaction_limit: 0,
        };
        calendar.compaction_limit = calendar.floor_limit();
        calendar
    }

    fn particle_count(&self) -> usize {
        self.counters.len()
    }

    fn counters(&self) -> &[Stamp] {
        &self.counters
    }

    #[inline]
    fn push(&mut self, event: Event) -> Result<(), CalendarError> {
        check(&event, &self.counters)?;
        self.heap.push(Reverse(event));
        if self.heap.len() > self.compaction_limit {
            self.compact();
        }
        Ok(())
    }

    #[inline]
    fn invalidate(&mut self, particle: ParticleId) {
        let counter = &mut self.counters[particle as usize];
        *counter = counter.wrapping_add(1);
    }

    #[inline]
    fn pop(&mut self) -> Option<Event> {
        while let Some(Reverse(event)) = self.heap.pop() {
            if event.is_current(&self.counters) {
                return Some(event);
            }
            self.stale_dropped += 1;
        }
        None
    }

    fn peek(&mut self) -> Option<Event> {
        while let Some(Reverse(event)) = self.heap.peek() {
            if event.is_current(&self.counters) {
                return Some(*event);
            }
            self.heap.pop();
            self.stale_dropped += 1;
        }
        None
    }

    fn stored(&self) -> usize {
        self.heap.len()
    }

    fn stale_dropped(&self) -> u64 {
        self.stale_dropped
    }

    fn rebase(&mut self, offset: f64) -> Result<(), CalendarError> {
        if !offset.is_finite() {
            return Err(CalendarError::NonFiniteTime { time: offset });
        }
        let mut events = std::mem::take(&mut self.heap).into_vec();
        let before = events.len();
        events.retain_mut(|Reverse(event)| {
            event.time -= offset;
            event.is_current(&self.counters)
        });
        self.stale_dropped += (before - events.len()) as u64;
        // Rebuilt, not patched: rounding may have created new ties whose
        // tie-break order differs from the old heap order.
        self.heap = BinaryHeap::from(events);
        self.compaction_limit = (2 * self.heap.len()).max(self.floor_limit());
        Ok(())
    }
}
