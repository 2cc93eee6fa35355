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
///
/// Time buckets in front of the heap: once the pop rate is known (after
/// `RATE_POPS` pops per particle), only the near future is kept in the
/// heap. Time is cut into buckets of `TARGET_PER_BUCKET` expected pops
/// each; an event whose bucket is already open goes into the heap, one in
/// the next `RING` buckets is appended to that bucket's list (O(1)), one
/// farther out to an overflow list, which is sorted into the ring once per
/// `RING` buckets. When the heap holds nothing current, the next bucket is
/// opened and its current events move into the heap. The bucket index
/// ⌊(t − origin)/width⌋ never decreases with t, so every event in the heap
/// precedes every event in a bucket, and events of equal time share a
/// bucket: the pop order is still exactly the total order of [`Event`]. The
/// heap stays small (cache-resident) instead of holding every prediction;
/// the width is re-estimated from the pops of each ring cycle.
#[derive(Debug, Clone)]
pub struct LazyHeap {
    nodes: Vec<Node>,
    slab: Vec<Event>,
    free: Vec<u32>,
    counters: Vec<Stamp>,
    stale_dropped: u64,
    compaction_limit: usize,
    tiers: Option<Tiers>,
    /// Pops counted for the rate estimate, and the times of the first and
    /// the last of them [s].
    rate_pops: u64,
    rate_start: f64,
    last_time: f64,
    /// Whether only the owner's stamp decides staleness
    /// ([`Calendar::set_owner_only`]).
    owner_only: bool,
}

/// Pops per particle before the bucket width is first estimated [–].
pub const RATE_POPS: u64 = 4;
/// Expected pops per bucket [–].
pub const TARGET_PER_BUCKET: f64 = 32.0;
/// Buckets in the ring [–]. Fewer buckets means fewer bucket tails being
/// written at once (each push writes to the tail of its bucket, a cache line
/// of its own) and more far-future events in the overflow list, where
/// stale ones are dropped each ring cycle instead of lying in a bucket.
/// 1024 against 4096: 7 % fewer last-level misses per collision at
/// ν = 0.45 (callgrind, 512 KiB last level), 0–4 % more instructions, and
/// 1.13–1.18× the collision rate at ν = 0.1, 0.3, 0.45 (N = 32 000, medians
/// of 20 alternated rounds; `notes/event_speed.md`, session 11).
pub const RING: u64 = 1024;

/// The buckets in front of the heap.
#[derive(Debug, Clone)]
struct Tiers {
    /// Start of bucket 0 [s].
    origin: f64,
    /// Bucket width [s].
    width: f64,
    /// 1 / width [s⁻¹] (a product by a positive constant is monotone too).
    inverse_width: f64,
    /// Buckets below this index are open (their events are in the heap).
    opened: u64,
    /// Bucket i (opened ≤ i < opened + RING) at position i mod RING.
    ring: Vec<Vec<Event>>,
    ring_count: usize,
    overflow: Vec<Event>,
    /// Pops since the ring cycle began, and the time of its first [s].
    cycle_pops: u64,
    cycle_start: f64,
}

impl Tiers {
    fn new(origin: f64, width: f64) -> Self {
        Self {
            origin,
            width,
            inverse_width: 1.0 / width,
            opened: 0,
            ring: vec![Vec::new(); RING as usize],
            ring_count: 0,
            overflow: Vec::new(),
            cycle_pops: 0,
            cycle_start: origin,
        }
    }

    /// Bucket of time `t`: monotone in t; times before the origin share bucket 0.
    #[inline]
    fn bucket(&self, t: f64) -> u64 {
        let x = (t - self.origin) * self.inverse_width;
        if x > 0.0 { x as u64 } else { 0 }
    }
}

/// Children per heap node: four 16-byte nodes fill one 64-byte cache line,
/// so a sift touches about half the lines of a binary heap.
const ARITY: usize = 4;
// `least_child`'s tournament is written for four children.
const _: () = assert!(ARITY == 4);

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
    /// Stores `event` in the heap itself.
    #[inline]
    fn heap_insert(&mut self, event: Event) {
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
    }

    /// Counts a pop at `time` for the rate estimate; the first estimate
    /// switches the buckets on.
    #[inline]
    fn count_pop(&mut self, time: f64) {
        self.last_time = time;
        match self.tiers.as_mut() {
            Some(tiers) => tiers.cycle_pops += 1,
            None => {
                if self.rate_pops == 0 {
                    self.rate_start = time;
                }
                self.rate_pops += 1;
                if self.rate_pops >= RATE_POPS * self.counters.len() as u64 + 1024 {
                    let span = time - self.rate_start;
                    self.rate_pops = 0;
                    if span > 0.0 {
                        let width = TARGET_PER_BUCKET * span
                            / (RATE_POPS * self.counters.len() as u64 + 1024) as f64;
                        self.retier(width);
                    }
                }
            }
        }
    }

    /// Puts every stored event (current ones) into a fresh set of buckets of
    /// `width` [s] starting at the last popped time; the heap is emptied.
    fn retier(&mut self, width: f64) {
        if !(width > 0.0 && width.is_finite()) {
            return;
        }
        let mut all = match self.tiers.take() {
            Some(mut tiers) => {
                let mut all = std::mem::take(&mut tiers.overflow);
                for bucket in &mut tiers.ring {
                    all.append(bucket);
                }
                all
            }
            None => Vec::new(),
        };
        for node in &self.nodes {
            all.push(self.slab[node.slot as usize]);
        }
        self.nodes.clear();
        self.slab.clear();
        self.free.clear();
        let before = all.len();
        let owner_only = self.owner_only;
        all.retain(|e| e.is_live(&self.counters, owner_only));
        self.stale_dropped += (before - all.len()) as u64;
        self.compaction_limit = self.floor_limit();
        let mut tiers = Tiers::new(self.last_time, width);
        tiers.overflow = all;
        self.tiers = Some(tiers);
    }

    /// Opens the next bucket that holds anything (its current events move
    /// into the heap); false if no event is left outside the heap.
    fn open_next(&mut self) -> bool {
        loop {
            let Some(tiers) = self.tiers.as_mut() else {
                return false;
            };
            if tiers.ring_count == 0 {
                // Nothing in the ring: jump to the block of the earliest
                // overflow event.
                let counters = &self.counters;
                let owner_only = self.owner_only;
                let before = tiers.overflow.len();
                tiers.overflow.retain(|e| e.is_live(counters, owner_only));
                self.stale_dropped += (before - tiers.overflow.len()) as u64;
                let Some(first) = tiers.overflow.iter().map(|e| tiers.bucket(e.time)).min() else {
                    return false;
                };
                tiers.opened = tiers.opened.max(first - first % RING);
            }
            let i = tiers.opened;
            if i % RING == 0 {
                // A new ring cycle: re-estimate the width if the rate drifted.
                if tiers.cycle_pops > 0 {
                    let expected = RING as f64 * TARGET_PER_BUCKET;
                    let ratio = tiers.cycle_pops as f64 / expected;
                    let span = self.last_time - tiers.cycle_start;
                    tiers.cycle_pops = 0;
                    tiers.cycle_start = self.last_time;
                    if !(0.25..=4.0).contains(&ratio) && span > 0.0 {
                        let width = tiers.width / ratio;
                        self.retier(width);
                        continue;
                    }
                }
                // Sort the overflow events of this cycle into the ring.
                let counters = &self.counters;
                let overflow = std::mem::take(&mut tiers.overflow);
                let mut kept = Vec::with_capacity(overflow.len());
                let mut dropped = 0u64;
                for e in overflow {
                    if !e.is_live(counters, self.owner_only) {
                        dropped += 1;
                        continue;
                    }
                    let b = tiers.bucket(e.time);
                    if b < i + RING {
                        // b ≥ i: everything below i was opened already.
                        tiers.ring[(b.max(i) % RING) as usize].push(e);
                        tiers.ring_count += 1;
                    } else {
                        kept.push(e);
                    }
                }
                tiers.overflow = kept;
                self.stale_dropped += dropped;
            }
            let mut bucket = std::mem::take(&mut tiers.ring[(i % RING) as usize]);
            tiers.ring_count -= bucket.len();
            tiers.opened = i + 1;
            let mut moved = false;
            for e in bucket.drain(..) {
                if e.is_live(&self.counters, self.owner_only) {
                    self.heap_insert(e);
                    moved = true;
                } else {
                    self.stale_dropped += 1;
                }
            }
            if let Some(tiers) = self.tiers.as_mut() {
                tiers.ring[(i % RING) as usize] = bucket;
            }
            if moved {
                return true;
            }
        }
    }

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
        if first + ARITY <= n {
            // A full node: a two-round tournament whose winners are picked
            // by index arithmetic, not branches (which child wins is data,
            // unpredictable); equal times fall back to the full order inside
            // `less`, a branch almost never taken. Same winner as the scan
            // below (the first least child).
            let nodes = &self.nodes[first..first + ARITY];
            let a = usize::from(self.less(nodes[1], nodes[0]));
            let b = 2 + usize::from(self.less(nodes[3], nodes[2]));
            let best = if self.less(nodes[b], nodes[a]) { b } else { a };
            return Some(first + best);
        }
        let mut best = first;
        for c in first + 1..n {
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
        let owner_only = self.owner_only;
        self.nodes.retain(|node| {
            let current = slab[node.slot as usize].is_live(counters, owner_only);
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
            tiers: None,
            rate_pops: 0,
            rate_start: 0.0,
            last_time: 0.0,
            owner_only: false,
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
        if let Some(tiers) = self.tiers.as_mut() {
            let b = tiers.bucket(event.time);
            if b >= tiers.opened {
                if b - tiers.opened < RING {
                    tiers.ring[(b % RING) as usize].push(event);
                    tiers.ring_count += 1;
                } else {
                    tiers.overflow.push(event);
                }
                return Ok(());
            }
        }
        self.heap_insert(event);
        Ok(())
    }

    #[inline]
    fn invalidate(&mut self, particle: ParticleId) {
        let counter = &mut self.counters[particle as usize];
        *counter = counter.wrapping_add(1);
    }

    #[inline]
    fn pop(&mut self) -> Option<Event> {
        loop {
            while let Some(&top) = self.nodes.first() {
                let event = self.slab[top.slot as usize];
                self.free.push(top.slot);
                self.remove_top();
                if event.is_live(&self.counters, self.owner_only) {
                    self.count_pop(event.time);
                    return Some(event);
                }
                self.stale_dropped += 1;
            }
            if !self.open_next() {
                return None;
            }
        }
    }

    fn peek(&mut self) -> Option<Event> {
        loop {
            while let Some(&top) = self.nodes.first() {
                let event = self.slab[top.slot as usize];
                if event.is_live(&self.counters, self.owner_only) {
                    return Some(event);
                }
                self.free.push(top.slot);
                self.remove_top();
                self.stale_dropped += 1;
            }
            if !self.open_next() {
                return None;
            }
        }
    }

    /// The heap's top.
    #[inline]
    fn front_hint(&self) -> Option<&Event> {
        self.nodes
            .first()
            .map(|node| &self.slab[node.slot as usize])
    }

    fn stored(&self) -> usize {
        self.nodes.len()
            + self
                .tiers
                .as_ref()
                .map_or(0, |t| t.ring_count + t.overflow.len())
    }

    fn stale_dropped(&self) -> u64 {
        self.stale_dropped
    }

    fn set_owner_only(&mut self, on: bool) -> bool {
        self.owner_only = on;
        true
    }

    fn rebase(&mut self, offset: f64) -> Result<(), CalendarError> {
        if !offset.is_finite() {
            return Err(CalendarError::NonFiniteTime { time: offset });
        }
        self.last_time -= offset;
        self.rate_start -= offset;
        if let Some(width) = self.tiers.as_ref().map(|t| t.width) {
            // Everything back into the heap's slab, shifted there, then new buckets.
            let mut all = Vec::new();
            if let Some(mut tiers) = self.tiers.take() {
                all = std::mem::take(&mut tiers.overflow);
                for bucket in &mut tiers.ring {
                    all.append(bucket);
                }
            }
            for e in all {
                self.heap_insert(e);
            }
            self.rebase_heap(offset);
            self.retier(width);
            return Ok(());
        }
        self.rebase_heap(offset);
        Ok(())
    }
}

impl LazyHeap {
    /// Shifts the heap's own events by `offset`, dropping stale ones.
    fn rebase_heap(&mut self, offset: f64) {
        let before = self.nodes.len();
        let (slab, counters, free) = (&mut self.slab, &self.counters, &mut self.free);
        let owner_only = self.owner_only;
        self.nodes.retain_mut(|node| {
            let event = &mut slab[node.slot as usize];
            event.time -= offset;
            node.key = time_key(event.time);
            let current = event.is_live(counters, owner_only);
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
