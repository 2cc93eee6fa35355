//! Calendar design (a): one heap of every prediction.

use super::{Calendar, CalendarError, check};
use crate::event::record::{Event, ParticleId, Stamp};

/// One 4-ary heap holding every prediction, stale ones included, plus the
/// per-particle counters.
///
/// push is O(log n), invalidate O(1), pop O(log n) per entry removed (stale
/// entries are removed when they reach the top). The heap holds every
/// prediction not yet reached by the clock, so it grows to about
/// (predictions per event) × (events per prediction horizon); when it
/// exceeds twice its size after the last compaction (and at least
/// 4 N + 1024 entries), it is compacted in place (O(n), amortised O(1) per
/// push), which bounds the memory by a constant factor of the live events.
///
/// Layout: the events sit in a slab (slots reused through a free list);
/// the heap itself holds 16-byte nodes (the time as an order-preserving
/// integer key and the slot), four children per node, so a sift walks a
/// fraction of the memory a binary heap of 32-byte events would, and
/// compares one integer per child. Only nodes
/// with equal times fall back to the full [`Event`] order through the slab,
/// so the pop order is exactly the total order of [`Event`].
#[derive(Debug, Clone)]
pub struct LazyHeap {
    nodes: Vec<Node>,
    slab: Vec<Event>,
    free: Vec<u32>,
    counters: Vec<Stamp>,
    stale_dropped: u64,
    compaction_limit: usize,
}

/// Children per heap node: four 16-byte nodes fill one 64-byte cache line,
/// so a sift touches about half the lines of a binary heap.
const ARITY: usize = 4;

/// A heap node: the event's time as an integer key ordered like
/// [`f64::total_cmp`], and its slot in the slab.
#[derive(Debug, Clone, Copy)]
struct Node {
    key: u64,
    slot: u32,
}

/// Integer key ordered like `f64::total_cmp` (flip every bit of a negative
/// number, the sign bit of a positive one).
#[inline]
fn time_key(time: f64) -> u64 {
    let bits = time.to_bits();
    if bits >> 63 == 1 {
        !bits
    } else {
        bits | (1 << 63)
    }
}

impl LazyHeap {
    fn floor_limit(&self) -> usize {
        4 * self.counters.len() + 1024
    }

    /// Whether node `a` comes before node `b` in the total order of events.
    #[inline]
    fn less(&self, a: Node, b: Node) -> bool {
        a.key < b.key || (a.key == b.key && self.slab[a.slot as usize] < self.slab[b.slot as usize])
    }

    /// The least child of node `k` among the first `n` nodes, if any.
    #[inline]
    fn least_child(&self, k: usize, n: usize) -> Option<usize> {
        let first = ARITY * k + 1;
        if first >= n {
            return None;
        }
        let end = (first + ARITY).min(n);
        let mut best = first;
        for c in first + 1..end {
            if self.less(self.nodes[c], self.nodes[best]) {
                best = c;
            }
        }
        Some(best)
    }

    #[inline]
    fn sift_up(&mut self, mut k: usize) {
        let node = self.nodes[k];
        while k > 0 {
            let parent = (k - 1) / ARITY;
            if !self.less(node, self.nodes[parent]) {
                break;
            }
            self.nodes[k] = self.nodes[parent];
            k = parent;
        }
        self.nodes[k] = node;
    }

    #[inline]
    fn sift_down(&mut self, mut k: usize) {
        let node = self.nodes[k];
        let n = self.nodes.len();
        while let Some(child) = self.least_child(k, n) {
            if !self.less(self.nodes[child], node) {
                break;
            }
            self.nodes[k] = self.nodes[child];
            k = child;
        }
        self.nodes[k] = node;
    }

    /// Moves the last node to the root and restores the heap by sifting it
    /// to the bottom, then up (it usually belongs near the bottom), as
    /// `std::collections::BinaryHeap::pop` does.
    #[inline]
    fn remove_top(&mut self) {
        let Some(last) = self.nodes.pop() else {
            return;
        };
        if self.nodes.is_empty() {
            return;
        }
        let n = self.nodes.len();
        let mut k = 0;
        while let Some(child) = self.least_child(k, n) {
            self.nodes[k] = self.nodes[child];
            k = child;
        }
        self.nodes[k] = last;
        self.sift_up(k);
    }

    fn heapify(&mut self) {
        for k in (0..self.nodes.len().div_ceil(ARITY)).rev() {
            self.sift_down(k);
        }
    }

    /// Drops every stale entry now, O(n) (also done automatically when the
    /// heap grows past its limit).
    pub fn compact(&mut self) {
        let before = self.nodes.len();
        let (slab, counters, free) = (&self.slab, &self.counters, &mut self.free);
        self.nodes.retain(|node| {
            let current = slab[node.slot as usize].is_current(counters);
            if !current {
                free.push(node.slot);
            }
            current
        });
        self.heapify();
        self.stale_dropped += (before - self.nodes.len()) as u64;
        self.compaction_limit = (2 * self.nodes.len()).max(self.floor_limit());
    }
}

impl Calendar for LazyHeap {
    fn with_particles(particle_count: usize) -> Self {
        let mut calendar = Self {
            nodes: Vec::new(),
            slab: Vec::new(),
            free: Vec::new(),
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
        let slot = match self.free.pop() {
            Some(slot) => {
                self.slab[slot as usize] = event;
                slot
            }
            None => {
                self.slab.push(event);
                (self.slab.len() - 1) as u32
            }
        };
        self.nodes.push(Node {
            key: time_key(event.time),
            slot,
        });
        self.sift_up(self.nodes.len() - 1);
        if self.nodes.len() > self.compaction_limit {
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
        while let Some(&top) = self.nodes.first() {
            let event = self.slab[top.slot as usize];
            self.free.push(top.slot);
            self.remove_top();
            if event.is_current(&self.counters) {
                return Some(event);
            }
            self.stale_dropped += 1;
        }
        None
    }

    fn peek(&mut self) -> Option<Event> {
        while let Some(&top) = self.nodes.first() {
            let event = self.slab[top.slot as usize];
            if event.is_current(&self.counters) {
                return Some(event);
            }
            self.free.push(top.slot);
            self.remove_top();
            self.stale_dropped += 1;
        }
        None
    }

    fn stored(&self) -> usize {
        self.nodes.len()
    }

    fn stale_dropped(&self) -> u64 {
        self.stale_dropped
    }

    fn rebase(&mut self, offset: f64) -> Result<(), CalendarError> {
        if !offset.is_finite() {
            return Err(CalendarError::NonFiniteTime { time: offset });
        }
        let before = self.nodes.len();
        let (slab, counters, free) = (&mut self.slab, &self.counters, &mut self.free);
        self.nodes.retain_mut(|node| {
            let event = &mut slab[node.slot as usize];
            event.time -= offset;
            node.key = time_key(event.time);
            let current = event.is_current(counters);
            if !current {
                free.push(node.slot);
            }
            current
        });
        self.stale_dropped += (before - self.nodes.len()) as u64;
        // Rebuilt, not patched: rounding may have created new ties whose
        // tie-break order differs from the old heap order.
        self.heapify();
        self.compaction_limit = (2 * self.nodes.len()).max(self.floor_limit());
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::time_key;

    #[test]
    fn time_key_orders_like_total_cmp() {
        let times = [
            f64::NEG_INFINITY,
            -1e300,
            -1.0,
            -1e-300,
            -0.0,
            0.0,
            1e-300,
            1.0,
            1.0 + f64::EPSILON,
            1e300,
            f64::INFINITY,
        ];
        for a in times {
            for b in times {
                assert_eq!(time_key(a).cmp(&time_key(b)), a.total_cmp(&b), "{a} vs {b}");
            }
        }
    }
}
