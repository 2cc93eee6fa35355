//! Calendar design (b): per-particle minima, DynamO-like.

use std::cmp::Reverse;
use std::collections::BinaryHeap;
use std::hash::{BuildHasherDefault, Hasher};

use priority_queue::PriorityQueue;

use super::{Calendar, CalendarError, check};
use crate::event::record::{Event, ParticleId, Stamp};

/// Each particle keeps its own predictions in a small list sorted latest
/// first (its earliest at the end); a `PriorityQueue<ParticleId,
/// Reverse<Event>>` orders the particles by their earliest entry. System
/// events (no owner) sit in a small separate heap.
///
/// An event is stored once, in its owner's list. [`Calendar::invalidate`]
/// bumps the counter and clears the owner's own list at once (capacity
/// kept, so no allocation once warm); events of other owners that name the
/// invalidated particle as partner go stale and are dropped lazily when they
/// reach the front of their list. Pushes only touch the owner's list; the
/// queue is updated once per touched particle, at the next pop or peek (a
/// dirty list), so a re-prediction of k events costs one queue update, not k
/// (DynamO's "full update" does the same).
#[derive(Debug, Clone)]
pub struct ParticleMinima {
    counters: Vec<Stamp>,
    lists: Vec<Vec<Event>>,
    queue: PriorityQueue<ParticleId, Reverse<Event>, BuildHasherDefault<ParticleIdHasher>>,
    dirty: Vec<ParticleId>,
    is_dirty: Vec<bool>,
    system: BinaryHeap<Reverse<Event>>,
    stored: usize,
    stale_dropped: u64,
}

/// Multiplicative (Fibonacci) hash for particle ids: the queue's index map
/// needs a hash, and SipHash would cost more than the heap operation.
#[derive(Debug, Clone, Copy, Default)]
pub struct ParticleIdHasher(u64);

impl Hasher for ParticleIdHasher {
    fn finish(&self) -> u64 {
        self.0
    }

    fn write(&mut self, bytes: &[u8]) {
        for &byte in bytes {
            self.0 = (self.0.rotate_left(8) ^ u64::from(byte)).wrapping_mul(0x9E37_79B9_7F4A_7C15);
        }
    }

    fn write_u32(&mut self, value: u32) {
        self.0 = (self.0 ^ u64::from(value)).wrapping_mul(0x9E37_79B9_7F4A_7C15);
    }
}

impl ParticleMinima {
    /// Brings the queue up to date with every list touched since the last
    /// pop or peek.
    fn flush(&mut self) {
        for &particle in &self.dirty {
            self.is_dirty[particle as usize] = false;
            match self.lists[particle as usize].last() {
                Some(&earliest) => {
                    self.queue.push(particle, Reverse(earliest));
                }
                None => {
                    self.queue.remove(&particle);
                }
            }
        }
        self.dirty.clear();
    }

    fn mark_dirty(&mut self, particle: ParticleId) {
        let flag = &mut self.is_dirty[particle as usize];
        if !*flag {
            *flag = true;
            self.dirty.push(particle);
        }
    }

    /// Removes the earliest entry, stale or not, and returns it with whether
    /// it is current. `None` when nothing is stored.
    fn pop_entry(&mut self) -> Option<(Event, bool)> {
        self.flush();
        let particle_first = match (self.queue.peek(), self.system.peek()) {
            (None, None) => return None,
            (Some(_), None) => true,
            (None, Some(_)) => false,
            (Some((_, Reverse(particle))), Some(Reverse(system))) => particle < system,
        };
        self.stored -= 1;
        if !particle_first {
            let Reverse(event) = self.system.pop()?;
            return Some((event, true));
        }
        let (&owner, _) = self.queue.peek()?;
        let list = &mut self.lists[owner as usize];
        let event = list.pop()?;
        match list.last() {
            Some(&next) => {
                self.queue.push(owner, Reverse(next));
            }
            None => {
                self.queue.pop();
            }
        }
        // The owner's stamp is current by construction (its list is cleared
        // when it is invalidated); only a partner can have moved on.
        Some((event, event.is_current(&self.counters)))
    }
}

impl Calendar for ParticleMinima {
    fn with_particles(particle_count: usize) -> Self {
        Self {
            counters: vec![0; particle_count],
            lists: vec![Vec::new(); particle_count],
            queue: PriorityQueue::with_capacity_and_default_hasher(particle_count),
            dirty: Vec::new(),
            is_dirty: vec![false; particle_count],
            system: BinaryHeap::new(),
            stored: 0,
            stale_dropped: 0,
        }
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
        self.stored += 1;
        let Some(owner) = event.particle else {
            self.system.push(Reverse(event));
            return Ok(());
        };
        let list = &mut self.lists[owner as usize];
        // Sorted latest first: insert after every entry later than `event`.
        let position = list.partition_point(|stored| *stored > event);
        list.insert(position, event);
        self.mark_dirty(owner);
        Ok(())
    }

    #[inline]
    fn invalidate(&mut self, particle: ParticleId) {
        let counter = &mut self.counters[particle as usize];
        *counter = counter.wrapping_add(1);
        let list = &mut self.lists[particle as usize];
        self.stored -= list.len();
        list.clear();
        self.mark_dirty(particle);
    }

    #[inline]
    fn pop(&mut self) -> Option<Event> {
        loop {
            let (event, current) = self.pop_entry()?;
            if current {
                return Some(event);
            }
            self.stale_dropped += 1;
        }
    }

    fn peek(&mut self) -> Option<Event> {
        loop {
            self.flush();
            let particle = self.queue.peek().map(|(_, Reverse(event))| *event);
            let system = self.system.peek().map(|Reverse(event)| *event);
            let earliest = match (particle, system) {
                (None, None) => return None,
                (Some(event), None) | (None, Some(event)) => event,
                (Some(a), Some(b)) => a.min(b),
            };
            if earliest.is_current(&self.counters) {
                return Some(earliest);
            }
            self.pop_entry();
            self.stale_dropped += 1;
        }
    }

    fn stored(&self) -> usize {
        self.stored
    }

    fn stale_dropped(&self) -> u64 {
        self.stale_dropped
    }

    fn rebase(&mut self, offset: f64) -> Result<(), CalendarError> {
        if !offset.is_finite() {
            return Err(CalendarError::NonFiniteTime { time: offset });
        }
        self.flush();
        self.queue.clear();
        for (owner, list) in self.lists.iter_mut().enumerate() {
            let before = list.len();
            list.retain_mut(|event| {
                event.time -= offset;
                event.is_current(&self.counters)
            });
            self.stored -= before - list.len();
            self.stale_dropped += (before - list.len()) as u64;
            // Re-sorted: rounding may have created ties whose tie-break
            // order differs from the old one.
            list.sort_unstable_by(|a, b| b.cmp(a));
            if let Some(&earliest) = list.last() {
                self.queue.push(owner as ParticleId, Reverse(earliest));
            }
        }
        let mut system = std::mem::take(&mut self.system).into_vec();
        for Reverse(event) in &mut system {
            event.time -= offset;
        }
        self.system = BinaryHeap::from(system);
        Ok(())
    }
}
