//! Neighbour grid of the event-driven engine: axis-aligned cells at least
//! one interaction range wide, each holding a doubly linked list of its
//! particles, so that membership changes in O(1) at a cell crossing and a
//! prediction visits the 27 cells around a particle.
//!
//! Cells span [0, L) on every axis (on a walled axis the piston only empties
//! the low cells). Cell width: at least `min_width` (the touch distance 2R
//! plus the margin the hybrid needs, see `engine::event_loop`) and at least
//! the width that gives `CELLS_PER_PARTICLE` cells per particle, so that a
//! very dilute box does not allocate an astronomically large grid.

use crate::Vec3;
use crate::system::Boundaries;

/// Upper bound on the number of cells per particle [–]. 8 keeps cells at
/// `min_width` down to ν ≈ 0.065 in hard mode (σ-wide cells need V/N ≤ 8 σ³);
/// measured 1.3–1.4× faster than 2 in hard mode at ν = 0.1, neutral in
/// hybrid mode (`notes/event_speed.md`, "After").
pub const CELLS_PER_PARTICLE: f64 = 8.0;

const NONE: u32 = u32::MAX;

/// The grid and its linked lists.
#[derive(Debug, Clone)]
pub struct Grid {
    /// Cells per axis.
    pub cells: [usize; 3],
    /// Cell width per axis \[m].
    pub width: [f64; 3],
    periodic: [bool; 3],
    head: Vec<u32>,
    next: Vec<u32>,
    prev: Vec<u32>,
    /// Cell of each particle.
    pub cell_of: Vec<u32>,
    /// Index offsets of the 27 cells of the block around a cell that is at
    /// least one cell away from every grid face (no wrapping, no walls), in
    /// the order of [`Self::for_each_neighbour_cell`].
    block_offsets: [i64; 27],
    /// Index offsets of the new 3×3 layer after a move along axis a in
    /// direction ±1 (entry 2a for −1, 2a + 1 for +1), for such a cell.
    layer_offsets: [[i64; 9]; 6],
}

impl Grid {
    /// A grid for `n` particles in `boundaries`, cells at least `min_width` \[m] wide.
    pub fn new(boundaries: &Boundaries, n: usize, min_width: f64) -> Self {
        let l = boundaries.lengths;
        let volume = l[0] * l[1] * l[2];
        let width_floor = min_width.max((volume / (CELLS_PER_PARTICLE * n.max(1) as f64)).cbrt());
        let cells: [usize; 3] =
            std::array::from_fn(|a| ((l[a] / width_floor).floor() as usize).max(1));
        let width = std::array::from_fn(|a| l[a] / cells[a] as f64);
        let stride = [(cells[1] * cells[2]) as i64, cells[2] as i64, 1];
        let offset = |d: [i64; 3]| d[0] * stride[0] + d[1] * stride[1] + d[2] * stride[2];
        let mut block_offsets = [0; 27];
        let mut k = 0;
        for dx in -1..=1 {
            for dy in -1..=1 {
                for dz in -1..=1 {
                    block_offsets[k] = offset([dx, dy, dz]);
                    k += 1;
                }
            }
        }
        let mut layer_offsets = [[0; 9]; 6];
        for axis in 0..3 {
            let (a1, a2) = match axis {
                0 => (1, 2),
                1 => (0, 2),
                _ => (0, 1),
            };
            for (s, step) in [-1i64, 1].into_iter().enumerate() {
                let mut k = 0;
                for d1 in -1..=1 {
                    for d2 in -1..=1 {
                        let mut d = [0; 3];
                        d[axis] = step;
                        d[a1] = d1;
                        d[a2] = d2;
                        layer_offsets[2 * axis + s][k] = offset(d);
                        k += 1;
                    }
                }
            }
        }
        Self {
            cells,
            width,
            periodic: boundaries.periodic,
            head: vec![NONE; cells[0] * cells[1] * cells[2]],
            next: vec![NONE; n],
            prev: vec![NONE; n],
            cell_of: vec![NONE; n],
            block_offsets,
            layer_offsets,
        }
    }

    /// Whether cell coordinates `c` are at least one cell away from every
    /// grid face (the fixed offsets then address the block).
    #[inline]
    fn interior(&self, c: [usize; 3]) -> bool {
        (0..3).all(|a| c[a] >= 1 && c[a] + 2 <= self.cells[a])
    }

    /// Calls `f` for every particle in the 3×3×3 block of cells around
    /// `index` (cells in the order of [`Self::for_each_neighbour_cell`]).
    #[inline]
    pub fn for_each_in_block(&self, index: u32, mut f: impl FnMut(u32)) {
        self.for_each_in_block_split(index, |_| {}, |j, _| f(j));
    }

    /// [`Self::for_each_in_block`] telling `f` whether the block is one
    /// cell inside every face (no cell of it wraps, see
    /// [`Self::unwrapped_blocks`]); the flag is a constant in each of the
    /// two loops, so an inlined `f` can branch on it for free. In that
    /// interior case `ahead` is first called with the first particle of
    /// every occupied cell (to prefetch what `f` will read).
    #[inline]
    pub fn for_each_in_block_split(
        &self,
        index: u32,
        ahead: impl FnMut(u32),
        mut f: impl FnMut(u32, bool),
    ) {
        let c = self.coords(index);
        if self.interior(c) {
            self.walk_cells(index, &self.block_offsets, !0, ahead, |j| f(j, true));
        } else {
            self.for_each_neighbour_cell(index, |cell| {
                self.for_each_in_cell(cell, |j| f(j, false))
            });
        }
    }

    /// [`Self::for_each_in_block`] for a point `position` \[m] inside cell
    /// `index`, leaving out the cells of an interior block (one cell inside
    /// every face) whose nearest point is farther than √`reach2` \[m] from
    /// it: with cells about as wide as the reach, 6 of the 27 on average
    /// (edge and corner cells), so every particle within reach is visited,
    /// in the same order, with about a quarter fewer candidates. A
    /// relative slack of 1e-6 on the squared distance keeps cells that
    /// round-off could put a particle's centre beyond. Blocks that wrap
    /// are walked whole. Returns whether the block was interior (see
    /// [`Self::unwrapped_blocks`] for what that allows).
    #[inline]
    pub fn for_each_in_block_within(
        &self,
        index: u32,
        position: &Vec3,
        reach2: f64,
        mut f: impl FnMut(u32),
    ) -> bool {
        let c = self.coords(index);
        if !self.interior(c) {
            self.for_each_neighbour_cell(index, |cell| self.for_each_in_cell(cell, &mut f));
            return false;
        }
        // Squared distance from `position` to the cell before, at and
        // after its own along each axis.
        let gaps: [[f64; 3]; 3] = std::array::from_fn(|a| {
            let lo = position[a] - c[a] as f64 * self.width[a];
            let hi = (c[a] + 1) as f64 * self.width[a] - position[a];
            [lo * lo, 0.0, hi * hi]
        });
        let limit = reach2 * (1.0 + 1e-6);
        let mut near = 0u32;
        let mut k = 0;
        for gx in gaps[0] {
            for gy in gaps[1] {
                let xy = gx + gy;
                for gz in gaps[2] {
                    near |= u32::from(xy + gz <= limit) << k;
                    k += 1;
                }
            }
        }
        self.walk_cells(index, &self.block_offsets, near, |_| {}, f);
        true
    }

    /// Calls `ahead` with the first particle of every occupied cell of the
    /// block around `index` if that block is one cell inside every face
    /// (nothing otherwise): a prefetch hint for a walk that comes later.
    #[inline]
    pub fn block_heads(&self, index: u32, mut ahead: impl FnMut(u32)) {
        if self.interior(self.coords(index)) {
            let base = i64::from(index);
            for &o in &self.block_offsets {
                let h = self.head[(base + o) as usize];
                if h != NONE {
                    ahead(h);
                }
            }
        }
    }

    /// Calls `f` for every particle of the cells `index + offsets[k]` whose
    /// bit k is set in `allowed`, in the order of `offsets`. The heads are
    /// read first into a bit mask of the occupied cells (a fixed-count loop
    /// without branches), so that only occupied cells cost a data-dependent
    /// branch: in a gas most cells are empty (81 % at ν = 0.1), and a
    /// branch per cell on its head was the engine's most mispredicted one.
    /// `ahead` gets the head of every occupied cell before `f` gets any
    /// particle.
    #[inline(always)]
    fn walk_cells<const K: usize>(
        &self,
        index: u32,
        offsets: &[i64; K],
        allowed: u32,
        mut ahead: impl FnMut(u32),
        mut f: impl FnMut(u32),
    ) {
        const { assert!(K <= 32, "one bit per cell in a u32") };
        let base = i64::from(index);
        let mut heads = [NONE; K];
        let mut occupied = 0u32;
        for (k, &o) in offsets.iter().enumerate() {
            let h = self.head[(base + o) as usize];
            heads[k] = h;
            occupied |= u32::from(h != NONE) << k;
        }
        occupied &= allowed;
        let mut rest = occupied;
        while rest != 0 {
            ahead(heads[rest.trailing_zeros() as usize]);
            rest &= rest - 1;
        }
        while occupied != 0 {
            let k = occupied.trailing_zeros() as usize;
            occupied &= occupied - 1;
            let mut j = heads[k];
            loop {
                f(j);
                j = self.next[j as usize];
                if j == NONE {
                    break;
                }
            }
        }
    }

    /// Whether two particles in one interior block (`Self::interior`) are
    /// always closer than half the box length along every periodic axis,
    /// so that their plain separation is the minimum image: true with at
    /// least 5 cells on every periodic axis (they are at most 2 cell widths
    /// ≤ 0.4 L apart, counting positions up to their cell faces).
    pub fn unwrapped_blocks(&self) -> bool {
        (0..3).all(|a| !self.periodic[a] || self.cells[a] >= 5)
    }

    /// Calls `f` for every particle in the new layer of cells after a move
    /// into cell `to` along `axis` in direction `step` (±1), the cells of
    /// [`Self::for_each_new_neighbour_cell`].
    #[inline]
    pub fn for_each_in_new_layer(&self, to: u32, axis: usize, step: i64, mut f: impl FnMut(u32)) {
        self.for_each_in_new_layer_split(to, axis, step, |_| {}, |j, _| f(j));
    }

    /// [`Self::for_each_in_new_layer`] telling `f` whether `to` is one cell
    /// inside every face (its block, the layer included, does not wrap);
    /// `ahead` as in [`Self::for_each_in_block_split`].
    #[inline]
    pub fn for_each_in_new_layer_split(
        &self,
        to: u32,
        axis: usize,
        step: i64,
        ahead: impl FnMut(u32),
        mut f: impl FnMut(u32, bool),
    ) {
        let c = self.coords(to);
        if self.cells[axis] >= 4 && self.interior(c) {
            // `to` is one cell inside every face, so the layer one cell
            // further along `axis` needs no wrapping either.
            let offsets = &self.layer_offsets[2 * axis + usize::from(step > 0)];
            self.walk_cells(to, offsets, !0, ahead, |j| f(j, true));
        } else {
            self.for_each_new_neighbour_cell(to, axis, step, |cell| {
                self.for_each_in_cell(cell, |j| f(j, false))
            });
        }
    }

    /// Number of cells.
    pub fn len(&self) -> usize {
        self.head.len()
    }

    /// Whether the grid has no cells (never, by construction).
    pub fn is_empty(&self) -> bool {
        self.head.is_empty()
    }

    /// Integer coordinates of the cell holding `position` \[m] (clamped into the grid).
    #[inline]
    pub fn coords_of(&self, position: &Vec3) -> [usize; 3] {
        // For y ≥ 0 truncation is floor, and y in (−1, 0) or NaN gives 0
        // either way, so no libm `floor` call is needed.
        std::array::from_fn(|a| {
            let c = position[a] / self.width[a];
            if c < 0.0 {
                0
            } else {
                (c as usize).min(self.cells[a] - 1)
            }
        })
    }

    /// Linear index of cell coordinates.
    #[inline]
    pub fn index(&self, c: [usize; 3]) -> u32 {
        ((c[0] * self.cells[1] + c[1]) * self.cells[2] + c[2]) as u32
    }

    /// Cell coordinates of a linear index.
    #[inline]
    pub fn coords(&self, index: u32) -> [usize; 3] {
        // In u32: the grid has at most u32::MAX cells (indices are u32), and
        // a 32-bit division is several times cheaper than a 64-bit one.
        let (ny, nz) = (self.cells[1] as u32, self.cells[2] as u32);
        let z = index % nz;
        let yz = index / nz;
        let y = yz % ny;
        let x = yz / ny;
        [x as usize, y as usize, z as usize]
    }

    /// Lower and upper corner \[m] of a cell.
    #[inline]
    pub fn bounds(&self, index: u32) -> (Vec3, Vec3) {
        let c = self.coords(index);
        let lo = Vec3::new(
            c[0] as f64 * self.width[0],
            c[1] as f64 * self.width[1],
            c[2] as f64 * self.width[2],
        );
        let hi = Vec3::new(
            (c[0] + 1) as f64 * self.width[0],
            (c[1] + 1) as f64 * self.width[1],
            (c[2] + 1) as f64 * self.width[2],
        );
        (lo, hi)
    }

    /// Puts `particle` into cell `index`.
    #[inline]
    pub fn insert(&mut self, particle: u32, index: u32) {
        let p = particle as usize;
        let h = self.head[index as usize];
        self.next[p] = h;
        self.prev[p] = NONE;
        if h != NONE {
            self.prev[h as usize] = particle;
        }
        self.head[index as usize] = particle;
        self.cell_of[p] = index;
    }

    /// Takes `particle` out of its cell.
    #[inline]
    pub fn remove(&mut self, particle: u32) {
        let p = particle as usize;
        let (n, pr) = (self.next[p], self.prev[p]);
        if pr != NONE {
            self.next[pr as usize] = n;
        } else {
            self.head[self.cell_of[p] as usize] = n;
        }
        if n != NONE {
            self.prev[n as usize] = pr;
        }
        self.next[p] = NONE;
        self.prev[p] = NONE;
    }

    /// Moves `particle` to cell `index`.
    #[inline]
    pub fn relocate(&mut self, particle: u32, index: u32) {
        if self.cell_of[particle as usize] != index {
            self.remove(particle);
            self.insert(particle, index);
        }
    }

    /// The neighbour of cell `c` shifted by `d` on `axis`, or None past a
    /// wall. Periodic axes wrap.
    #[inline]
    pub fn shifted(&self, c: [usize; 3], axis: usize, d: i64) -> Option<[usize; 3]> {
        let m = self.cells[axis] as i64;
        let k = c[axis] as i64 + d;
        let k = if self.periodic[axis] {
            // One compare instead of a 64-bit division for the shifts by at
            // most one box length that every caller makes.
            if (0..m).contains(&k) {
                k
            } else if (-m..0).contains(&k) {
                k + m
            } else if (m..2 * m).contains(&k) {
                k - m
            } else {
                k.rem_euclid(m)
            }
        } else if k < 0 || k >= m {
            return None;
        } else {
            k
        };
        let mut out = c;
        out[axis] = k as usize;
        Some(out)
    }

    /// The distinct coordinates within one cell of coordinate `c` along
    /// `axis`, in the order c − 1, c, c + 1 (wrapped on a periodic axis,
    /// dropped past a wall; a periodic axis of 2 cells gives c, then the
    /// other one; an axis of 1 cell gives c alone).
    #[inline]
    fn axis_neighbours(&self, axis: usize, c: usize) -> ([usize; 3], usize) {
        let m = self.cells[axis];
        debug_assert!(c < m, "cell coordinate {c} outside {m} cells");
        let periodic = self.periodic[axis];
        match m {
            1 => ([0; 3], 1),
            2 if periodic => ([c, 1 - c, 0], 2),
            _ => {
                let mut out = [0; 3];
                let mut n = 0;
                if c > 0 {
                    out[0] = c - 1;
                    n = 1;
                } else if periodic {
                    out[0] = m - 1;
                    n = 1;
                }
                out[n] = c;
                n += 1;
                if c + 1 < m {
                    out[n] = c + 1;
                    n += 1;
                } else if periodic {
                    out[n] = 0;
                    n += 1;
                }
                (out, n)
            }
        }
    }

    /// Calls `f` for every distinct cell in the 3×3×3 block around `index`
    /// (a valid cell index: `index < self.len()`, else a panic or nonsense)
    /// (each once, also when a periodic axis has fewer than 3 cells), x
    /// outermost, z innermost, each axis in the order of
    /// `Self::axis_neighbours`.
    #[inline]
    pub fn for_each_neighbour_cell(&self, index: u32, mut f: impl FnMut(u32)) {
        let c = self.coords(index);
        let (xs, nx) = self.axis_neighbours(0, c[0]);
        let (ys, ny) = self.axis_neighbours(1, c[1]);
        let (zs, nz) = self.axis_neighbours(2, c[2]);
        let (sy, sz) = (self.cells[1], self.cells[2]);
        for &x in &xs[..nx] {
            let bx = x * sy;
            for &y in &ys[..ny] {
                let by = (bx + y) * sz;
                for &z in &zs[..nz] {
                    f((by + z) as u32);
                }
            }
        }
    }

    /// Calls `f` for the cells that become neighbours when a particle moves
    /// from cell `from` one cell along `axis` in direction `step` (±1): the
    /// new 3×3 layer. Falls back to the whole block when the axis has fewer
    /// than 4 cells (the layer would overlap the old block).
    #[inline]
    pub fn for_each_new_neighbour_cell(
        &self,
        to: u32,
        axis: usize,
        step: i64,
        mut f: impl FnMut(u32),
    ) {
        if self.cells[axis] < 4 {
            self.for_each_neighbour_cell(to, f);
            return;
        }
        let c = self.coords(to);
        let Some(layer) = self.shifted(c, axis, step) else {
            return;
        };
        let (a1, a2) = match axis {
            0 => (1, 2),
            1 => (0, 2),
            _ => (0, 1),
        };
        let (r1, n1) = self.axis_neighbours(a1, layer[a1]);
        let (r2, n2) = self.axis_neighbours(a2, layer[a2]);
        let mut cell = layer;
        for &k1 in &r1[..n1] {
            cell[a1] = k1;
            for &k2 in &r2[..n2] {
                cell[a2] = k2;
                f(self.index(cell));
            }
        }
    }

    /// Calls `f` for every particle in cell `index`.
    #[inline(always)]
    pub fn for_each_in_cell(&self, index: u32, mut f: impl FnMut(u32)) {
        let mut j = self.head[index as usize];
        while j != NONE {
            f(j);
            j = self.next[j as usize];
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn boundaries(l: [f64; 3], periodic: [bool; 3]) -> Boundaries {
        Boundaries {
            lengths: l,
            periodic,
            piston: None,
        }
    }

    #[test]
    fn neighbour_cells_are_distinct_and_complete() {
        for (cells, periodic) in [
            (1.0, [true; 3]),
            (2.5, [true; 3]),
            (3.5, [true; 3]),
            (5.5, [false, true, false]),
        ] {
            let b = boundaries([cells; 3], periodic);
            let g = Grid::new(&b, 100_000, 1.0);
            for index in 0..g.len() as u32 {
                let mut seen = Vec::new();
                g.for_each_neighbour_cell(index, |c| seen.push(c));
                let mut sorted = seen.clone();
                sorted.sort();
                sorted.dedup();
                assert_eq!(sorted.len(), seen.len(), "duplicates around {index}");
                assert!(seen.contains(&index));
            }
        }
    }

    /// Brute force: every cell whose coordinates are each within one cell
    /// (periodic distance on periodic axes), in x-major, then y, then z
    /// order of the shifts −1, 0, +1.
    fn block_by_brute_force(g: &Grid, index: u32) -> Vec<u32> {
        let c = g.coords(index);
        let mut out = Vec::new();
        let shifts = |a: usize| -> Vec<usize> {
            let m = g.cells[a] as i64;
            let mut v: Vec<usize> = Vec::new();
            for d in -1i64..=1 {
                let k = c[a] as i64 + d;
                let k = if g.periodic[a] {
                    k.rem_euclid(m)
                } else if (0..m).contains(&k) {
                    k
                } else {
                    continue;
                };
                if !v.contains(&(k as usize)) {
                    v.push(k as usize);
                }
            }
            v
        };
        for x in shifts(0) {
            for y in shifts(1) {
                for z in shifts(2) {
                    out.push(g.index([x, y, z]));
                }
            }
        }
        out
    }

    #[test]
    fn neighbour_block_matches_brute_force() {
        for (l, periodic) in [
            ([1.5, 2.5, 3.5], [true; 3]),
            ([2.5, 1.5, 6.5], [true, false, true]),
            ([5.5, 4.5, 2.5], [false; 3]),
            ([7.5, 3.5, 1.5], [false, true, true]),
        ] {
            let g = Grid::new(&boundaries(l, periodic), 100_000, 1.0);
            for index in 0..g.len() as u32 {
                let mut block = Vec::new();
                g.for_each_neighbour_cell(index, |c| block.push(c));
                let mut expected = block_by_brute_force(&g, index);
                // The 2-cell periodic axis lists c first, then the other.
                let mut sorted_block = block.clone();
                sorted_block.sort_unstable();
                expected.sort_unstable();
                assert_eq!(sorted_block, expected, "block of {index} in {l:?}");
            }
        }
    }

    #[test]
    fn new_layer_is_the_block_difference() {
        for periodic in [[true; 3], [false, true, false]] {
            let g = Grid::new(&boundaries([6.5, 5.5, 4.5], periodic), 100_000, 1.0);
            for from in 0..g.len() as u32 {
                for axis in 0..3 {
                    for step in [-1i64, 1] {
                        let Some(to) = g.shifted(g.coords(from), axis, step) else {
                            continue;
                        };
                        let to = g.index(to);
                        let mut old = Vec::new();
                        g.for_each_neighbour_cell(from, |c| old.push(c));
                        let mut layer = Vec::new();
                        g.for_each_new_neighbour_cell(to, axis, step, |c| layer.push(c));
                        let mut expected = Vec::new();
                        g.for_each_neighbour_cell(to, |c| {
                            if !old.contains(&c) {
                                expected.push(c);
                            }
                        });
                        layer.sort_unstable();
                        expected.sort_unstable();
                        assert_eq!(layer, expected, "{from} -> {to} along {axis}");
                    }
                }
            }
        }
    }

    #[test]
    fn walks_within_reach_keep_every_particle_in_reach_in_order() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        for (reach, periodic) in [
            (1.0, [true; 3]),
            (0.8, [false, true, true]),
            (0.55, [true; 3]),
        ] {
            let l = [7.3, 6.1, 5.2];
            let b = boundaries(l, periodic);
            let n = 2000;
            let mut g = Grid::new(&b, n, 1.0);
            let pos: Vec<Vec3> = (0..n)
                .map(|_| Vec3::from_fn(|a, _| rng.random::<f64>() * l[a]))
                .collect();
            for (i, p) in pos.iter().enumerate() {
                g.insert(i as u32, g.index(g.coords_of(p)));
            }
            let (mut skipped, mut total) = (0, 0);
            for i in 0..n {
                let index = g.cell_of[i];
                let mut whole = Vec::new();
                g.for_each_in_block(index, |j| whole.push(j));
                let mut within = Vec::new();
                g.for_each_in_block_within(index, &pos[i], reach * reach, |j| within.push(j));
                // A subsequence of the whole block's walk ...
                let mut rest = whole.iter();
                assert!(
                    within.iter().all(|j| rest.any(|k| k == j)),
                    "order, particle {i}"
                );
                // ... holding every particle within reach.
                for &j in &whole {
                    let d = b.minimum_image(pos[j as usize] - pos[i]);
                    if d.norm_squared() < reach * reach {
                        assert!(within.contains(&j), "particle {j} in reach of {i}");
                    }
                }
                if g.interior(g.coords(index)) {
                    skipped += whole.len() - within.len();
                    total += whole.len();
                } else {
                    assert_eq!(within, whole, "a block that wraps is walked whole");
                }
            }
            // Cells as wide as the reach or wider: corners and edges drop
            // (about a quarter of the candidates at equal widths).
            assert!(
                skipped * 6 > total,
                "{skipped} of {total} skipped at reach {reach}"
            );
        }
    }

    #[test]
    fn walks_within_reach_keep_particles_on_and_beside_cell_faces() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(9);
        // Centres on cell faces, one ulp either side, and one reach (and
        // one ulp more) from a face, with cells about one reach wide: where
        // the round-off of binning and of the face coordinates decides.
        // Without the slack in `for_each_in_block_within` this misses pairs
        // (checked when it was written).
        let mut missed = 0;
        for (scale, periodic) in [
            (1.0, [true; 3]),
            (1e-7, [true; 3]),
            (1e6, [true, false, true]),
            (3.0, [false; 3]),
        ] {
            for cells in [3usize, 5, 7] {
                let l = [1.37, 1.29, 1.41].map(|f| cells as f64 * f * scale);
                let b = boundaries(l, periodic);
                let n = 2000;
                let mut g = Grid::new(&b, n, 1.29 * scale);
                let narrowest = g.width.iter().copied().fold(f64::INFINITY, f64::min);
                for reach in [narrowest, narrowest * (1.0 - 1e-7), narrowest.next_down()] {
                    let coordinate = |rng: &mut rand_chacha::ChaCha8Rng, a: usize| {
                        let face = rng.random_range(0..g.cells[a]) as f64 * g.width[a];
                        let x = match rng.random_range(0..8) {
                            0 => face,
                            1 => face.next_up(),
                            2 => face.next_down(),
                            3 => face + reach,
                            4 => face - reach,
                            5 => (face + reach).next_up(),
                            6 => (face - reach).next_down(),
                            _ => rng.random::<f64>() * l[a],
                        };
                        if (0.0..l[a]).contains(&x) {
                            x
                        } else {
                            0.5 * l[a]
                        }
                    };
                    let pos: Vec<Vec3> = (0..n)
                        .map(|_| Vec3::from_fn(|a, _| coordinate(&mut rng, a)))
                        .collect();
                    for (i, p) in pos.iter().enumerate() {
                        g.insert(i as u32, g.index(g.coords_of(p)));
                    }
                    for i in 0..n {
                        let mut within = Vec::new();
                        g.for_each_in_block_within(g.cell_of[i], &pos[i], reach * reach, |j| {
                            within.push(j)
                        });
                        g.for_each_in_block(g.cell_of[i], |j| {
                            let d = b.minimum_image(pos[j as usize] - pos[i]);
                            if d.norm_squared() < reach * reach && !within.contains(&j) {
                                missed += 1;
                            }
                        });
                    }
                    for i in 0..n as u32 {
                        g.remove(i);
                    }
                }
            }
        }
        assert_eq!(missed, 0, "pairs in reach left out");
    }

    #[test]
    fn fast_walks_visit_the_cells_of_the_general_ones() {
        // One particle in every cell, so a walk's particles name its cells.
        for periodic in [[true; 3], [false, true, false]] {
            let b = boundaries([6.5, 5.5, 4.5], periodic);
            // Cells with none, one or two particles (ids tell the cells
            // apart: particle p sits in cell p mod 120), so that the
            // walks must skip empty cells and follow the lists.
            let mut g = Grid::new(&b, 2 * 6 * 5 * 4, 1.0);
            for p in 0..g.len() as u32 * 2 {
                let cell = p % g.len() as u32;
                if cell % 3 != 0 && !(p >= g.len() as u32 && cell % 2 == 0) {
                    g.insert(p, cell);
                }
            }
            for index in 0..g.len() as u32 {
                let mut fast = Vec::new();
                g.for_each_in_block(index, |p| fast.push(p));
                let mut general = Vec::new();
                g.for_each_neighbour_cell(index, |c| g.for_each_in_cell(c, |p| general.push(p)));
                assert!(!general.is_empty());
                assert_eq!(fast, general, "block of {index}");
                for axis in 0..3 {
                    for step in [-1i64, 1] {
                        let mut fast = Vec::new();
                        g.for_each_in_new_layer(index, axis, step, |p| fast.push(p));
                        let mut general = Vec::new();
                        g.for_each_new_neighbour_cell(index, axis, step, |c| {
                            g.for_each_in_cell(c, |p| general.push(p))
                        });
                        assert_eq!(fast, general, "layer of {index}, axis {axis}, step {step}");
                    }
                }
            }
        }
    }

    #[test]
    fn linked_lists_follow_moves() {
        let b = boundaries([4.0; 3], [true; 3]);
        let mut g = Grid::new(&b, 1000, 1.0);
        g.insert(0, 5);
        g.insert(1, 5);
        g.insert(2, 7);
        g.relocate(1, 7);
        let mut in5 = Vec::new();
        g.for_each_in_cell(5, |p| in5.push(p));
        let mut in7 = Vec::new();
        g.for_each_in_cell(7, |p| in7.push(p));
        assert_eq!(in5, vec![0]);
        in7.sort();
        assert_eq!(in7, vec![1, 2]);
    }

    #[test]
    fn new_layer_plus_old_block_covers_new_block() {
        let b = boundaries([6.0; 3], [true; 3]);
        let g = Grid::new(&b, 100_000, 1.0);
        let from = g.index([2, 2, 2]);
        let to = g.index([3, 2, 2]);
        let mut old = Vec::new();
        g.for_each_neighbour_cell(from, |c| old.push(c));
        let mut layer = Vec::new();
        g.for_each_new_neighbour_cell(to, 0, 1, |c| layer.push(c));
        let mut new = Vec::new();
        g.for_each_neighbour_cell(to, |c| new.push(c));
        for c in new {
            assert!(old.contains(&c) || layer.contains(&c));
        }
        assert_eq!(layer.len(), 9);
    }
}
