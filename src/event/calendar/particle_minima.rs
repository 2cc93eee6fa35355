//! Calendar design (b): per-particle minima, DynamO-like.

use std::cmp::Reverse;
use std::collections::BinaryHeap;

use super::{Calendar, CalendarError, check};
use crate::event::record::{Event, ParticleId, Stamp};

/// Each particle keeps its own predictions in a small list sorted latest
/// first (its earliest at the end); an index-addressed binary heap of the
/// particles' earliest entries (`ParticleHeap`) orders the particles.
/// System events (no owner) sit in a small separate heap.
///
/// An event is stored once, in its owner's list. [`Calendar::invalidate`]
/// bumps the counter and clears the owner's own list at once (capacity
/// kept, so no allocation once warm); events of other owners that name the
/// invalidated particle as partner go stale and are dropped lazily when they
/// reach the front of their list. Pushes only touch the owner's list; the
/// heap is updated once per touched particle, at the next pop or peek (a
/// dirty list), so a re-prediction of k events costs one heap update, not k
/// (DynamO's "full update" does the same). Only each particle's earliest
/// event is ever compared in the heap, which holds at most one entry per
/// particle (a few hundred kB at N = 32 000, inside the L2 cache), so a
/// pop sifts through a heap of N entries, not of every prediction.
#[derive(Debug, Clone)]
pub struct ParticleMinima {
    counters: Vec<Stamp>,
    lists: Vec<Vec<Event>>,
    queue: ParticleHeap,
    dirty: Vec<ParticleId>,
    is_dirty: Vec<bool>,
    system: BinaryHeap<Reverse<Event>>,
    stored: usize,
    stale_dropped: u64,
}

const ABSENT: u32 = u32::MAX;

/// Owner of an event stored per particle (never a system event).
#[inline]
fn owner(event: &Event) -> usize {
    event.particle.map_or(usize::MAX, |p| p as usize)
}

/// Binary min-heap of at most one event per particle (its earliest), with
/// the heap slot of each particle kept in an array, so that a particle's
/// key is replaced or removed in O(log N) without hashing (the design of
/// DynamO's complete binary tree, as a heap).
#[derive(Debug, Clone)]
struct ParticleHeap {
    /// Heap of the owners' earliest events, least first (every event here
    /// has an owner).
    nodes: Vec<Event>,
    /// Slot of each particle in `nodes`, `ABSENT` if it has none.
    slot: Vec<u32>,
}

impl ParticleHeap {
    fn with_particles(n: usize) -> Self {
        Self {
            nodes: Vec::with_capacity(n),
            slot: vec![ABSENT; n],
        }
    }

    #[inline]
    fn peek(&self) -> Option<&Event> {
        self.nodes.first()
    }

    fn clear(&mut self) {
        for event in &self.nodes {
            self.slot[owner(event)] = ABSENT;
        }
        self.nodes.clear();
    }

    #[inline]
    fn place(&mut self, k: usize, node: Event) {
        self.slot[owner(&node)] = k as u32;
        self.nodes[k] = node;
    }

    #[inline]
    fn sift_up(&mut self, mut k: usize) {
        let node = self.nodes[k];
        while k > 0 {
            let parent = (k - 1) / 2;
            if self.nodes[parent] <= node {
                break;
            }
            let moved = self.nodes[parent];
            self.place(k, moved);
            k = parent;
        }
        self.place(k, node);
    }

    #[inline]
    fn sift_down(&mut self, mut k: usize) {
        let node = self.nodes[k];
        let n = self.nodes.len();
        loop {
            let left = 2 * k + 1;
            if left >= n {
                break;
            }
            let right = left + 1;
            let child = if right < n && self.nodes[right] < self.nodes[left] {
                right
            } else {
                left
            };
            if node <= self.nodes[child] {
                break;
            }
            let moved = self.nodes[child];
            self.place(k, moved);
            k = child;
        }
        self.place(k, node);
    }

    /// Sets (`Some`) or removes (`None`) the key of `particle`.
    #[inline]
    fn set(&mut self, particle: ParticleId, key: Option<Event>) {
        let k = self.slot[particle as usize];
        match (key, k) {
            (Some(event), ABSENT) => {
                self.nodes.push(event);
                self.sift_up(self.nodes.len() - 1);
            }
            (Some(event), k) => {
                let k = k as usize;
                let old = self.nodes[k];
                self.nodes[k] = event;
                if event < old {
                    self.sift_up(k);
                } else {
                    self.sift_down(k);
                }
            }
            (None, ABSENT) => {}
            (None, k) => {
                let k = k as usize;
                self.slot[particle as usize] = ABSENT;
                let last = self.nodes.pop().expect("a heap slot implies a node");
                if k < self.nodes.len() {
                    let old = self.nodes[k];
                    self.place(k, last);
                    if last < old {
                        self.sift_up(k);
                    } else {
                        self.sift_down(k);
                    }
                }
            }
        }
    }
}

impl ParticleMinima {
    /// Brings the heap up to date with every list touched since the last
    /// pop or peek.
    fn flush(&mut self) {
        for &particle in &self.dirty {
            self.is_dirty[particle as usize] = false;
            let earliest = self.lists[particle as usize].last().copied();
            self.queue.set(particle, earliest);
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
            (Some(particle), Some(Reverse(system))) => particle < system,
        };
        self.stored -= 1;
        if !particle_first {
            let Reverse(event) = self.system.pop()?;
            return Some((event, true));
        }
        let first = owner(self.queue.peek()?);
        let list = &mut self.lists[first];
        let event = list.pop()?;
        let next = list.last().copied();
        self.queue.set(first as ParticleId, next);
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
            queue: ParticleHeap::with_particles(particle_count),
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
            let particle = self.queue.peek().copied();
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
                self.queue.set(owner as ParticleId, Some(earliest));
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
