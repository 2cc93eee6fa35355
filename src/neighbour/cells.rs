//! Cell grid: particles binned into cubes at least one cut-off wide, so that
//! every neighbour within the cut-off lies in the 27 cells around a particle.

use crate::system::Boundaries;

/// A uniform grid over the box with counting-sort binning (O(N + cells), no
/// allocation once sized).
#[derive(Debug, Clone)]
pub struct CellGrid {
    dims: [usize; 3],
    inv_width: [f64; 3],
    periodic: [bool; 3],
    /// First member of each cell in `members`; length cells + 1.
    start: Vec<u32>,
    /// Particle indices sorted by cell, by index inside a cell.
    members: Vec<u32>,
    /// Cell of each particle.
    cell_of: Vec<u32>,
}

impl CellGrid {
    /// A grid over `boundaries` whose cells are at least `min_width` \[m] wide.
    pub fn new(boundaries: &Boundaries, min_width: f64) -> Self {
        let dims: [usize; 3] = std::array::from_fn(|a| {
            ((boundaries.lengths[a] / min_width).floor() as usize).clamp(1, 1 << 10)
        });
        let n_cells = dims[0] * dims[1] * dims[2];
        Self {
            dims,
            inv_width: std::array::from_fn(|a| dims[a] as f64 / boundaries.lengths[a]),
            periodic: boundaries.periodic,
            start: vec![0; n_cells + 1],
            members: Vec::new(),
            cell_of: Vec::new(),
        }
    }

    /// Cells per axis.
    pub fn dims(&self) -> [usize; 3] {
        self.dims
    }

    /// Bins `positions` \[m] (wrapped into the box on periodic axes; on walled
    /// axes a centre slightly outside goes to the edge cell).
    pub fn bin(&mut self, positions: &[[f64; 3]]) {
        let n = positions.len();
        self.cell_of.resize(n, 0);
        self.members.resize(n, 0);
        self.start.iter_mut().for_each(|s| *s = 0);
        for (i, p) in positions.iter().enumerate() {
            let c = self.cell_at(p);
            self.cell_of[i] = c as u32;
            self.start[c + 1] += 1;
        }
        for c in 0..self.start.len() - 1 {
            self.start[c + 1] += self.start[c];
        }
        // Fill in index order, so each cell's members are sorted by index:
        // `start[c]` is used as the cursor, then shifted back.
        for i in 0..n {
            let c = self.cell_of[i] as usize;
            self.members[self.start[c] as usize] = i as u32;
            self.start[c] += 1;
        }
        for c in (1..self.start.len()).rev() {
            self.start[c] = self.start[c - 1];
        }
        self.start[0] = 0;
    }

    #[inline]
    fn cell_at(&self, p: &[f64; 3]) -> usize {
        let mut c = [0usize; 3];
        for a in 0..3 {
            let k = (p[a] * self.inv_width[a]).floor();
            // Clamp: NaN and out-of-box centres land in an edge cell (a NaN
            // is reported by the engine's finiteness check, not here).
            c[a] = if k >= 0.0 {
                (k as usize).min(self.dims[a] - 1)
            } else {
                0
            };
        }
        (c[0] * self.dims[1] + c[1]) * self.dims[2] + c[2]
    }

    /// Cell index of particle `i` (as last binned).
    #[inline]
    pub fn cell_of(&self, i: usize) -> usize {
        self.cell_of[i] as usize
    }

    /// Members of `cell`, by increasing particle index.
    #[inline]
    pub fn members(&self, cell: usize) -> &[u32] {
        &self.members[self.start[cell] as usize..self.start[cell + 1] as usize]
    }

    /// All particles ordered by cell (the locality order used for sorting).
    pub fn order(&self) -> &[u32] {
        &self.members
    }

    /// Whether no member of the stencil of `cell` can be nearer through a
    /// periodic image than directly, for centres wrapped into the box: on
    /// every periodic axis the cell is at least one cell from both ends and
    /// the axis has 7 cells or more (stencil members then lie within 3 of
    /// them, less than half a box length).
    pub fn image_free(&self, cell: usize) -> bool {
        let d = self.dims;
        let c = [cell / (d[1] * d[2]), (cell / d[2]) % d[1], cell % d[2]];
        (0..3).all(|a| !self.periodic[a] || (d[a] >= 7 && c[a] >= 1 && c[a] + 2 <= d[a]))
    }

    /// Writes the members of the distinct cells adjacent to `cell` (itself
    /// included) into `out` as ranges of [`Self::order`], in the order of
    /// [`Self::stencil`], and returns how many ranges there are (≤ 18).
    /// Cells adjacent along the last axis are contiguous in the order, so
    /// each (x, y) column of the stencil is one range unless it wraps: a
    /// list build loops over 9 ranges instead of 27 mostly empty cells.
    pub fn stencil_runs(&self, cell: usize, out: &mut [(u32, u32); 18]) -> usize {
        let d = self.dims;
        let c = [cell / (d[1] * d[2]), (cell / d[2]) % d[1], cell % d[2]];
        if (0..3).all(|a| c[a] >= 1 && c[a] + 1 < d[a]) {
            // Interior cell (the common case): nine columns, no wrap.
            let mut runs = 0;
            for dx in [-1isize, 0, 1] {
                for dy in [-1isize, 0, 1] {
                    let middle = cell as isize + (dx * d[1] as isize + dy) * d[2] as isize;
                    let range = (
                        self.start[middle as usize - 1],
                        self.start[middle as usize + 2],
                    );
                    if range.0 < range.1 {
                        out[runs] = range;
                        runs += 1;
                    }
                }
            }
            return runs;
        }
        let mut cells = [0u32; 27];
        let n = self.stencil(cell, &mut cells);
        let mut runs = 0;
        let mut k = 0;
        while k < n {
            let first = cells[k] as usize;
            let mut last = first;
            // Only along the last axis: the next cell of a column is last + 1
            // (never across columns, whose cells differ by at least d[2]).
            while k + 1 < n && cells[k + 1] as usize == last + 1 && (last + 1) % self.dims[2] != 0 {
                last += 1;
                k += 1;
            }
            let range = (self.start[first], self.start[last + 1]);
            if range.0 < range.1 {
                out[runs] = range;
                runs += 1;
            }
            k += 1;
        }
        runs
    }

    /// Writes the distinct cells adjacent to `cell` (itself included) into
    /// `out` in a fixed order and returns how many there are (≤ 27; fewer on
    /// walled edges or when a periodic axis has fewer than 3 cells).
    pub fn stencil(&self, cell: usize, out: &mut [u32; 27]) -> usize {
        let d = self.dims;
        let c = [cell / (d[1] * d[2]), (cell / d[2]) % d[1], cell % d[2]];
        let mut axis = [[0usize; 3]; 3];
        let mut count = [0usize; 3];
        for a in 0..3 {
            for off in [-1i64, 0, 1] {
                let k = c[a] as i64 + off;
                let m = d[a] as i64;
                let k = if self.periodic[a] {
                    k.rem_euclid(m)
                } else if k < 0 || k >= m {
                    continue;
                } else {
                    k
                } as usize;
                if !axis[a][..count[a]].contains(&k) {
                    axis[a][count[a]] = k;
                    count[a] += 1;
                }
            }
        }
        let mut n = 0;
        for &x in &axis[0][..count[0]] {
            for &y in &axis[1][..count[1]] {
                for &z in &axis[2][..count[2]] {
                    out[n] = ((x * d[1] + y) * d[2] + z) as u32;
                    n += 1;
                }
            }
        }
        n
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn binning_sorts_by_cell_and_stencils_are_distinct() {
        let boundaries = Boundaries {
            lengths: [3.0, 2.0, 4.0],
            periodic: [true, true, false],
            piston: None,
        };
        let mut grid = CellGrid::new(&boundaries, 1.0);
        assert_eq!(grid.dims(), [3, 2, 4]);
        let positions = vec![
            [2.5, 0.5, 3.9],
            [0.1, 1.5, 0.0],
            [2.9, 0.1, 3.5],
            [0.0, 0.0, -0.1],
        ];
        grid.bin(&positions);
        assert_eq!(grid.members(grid.cell_of(0)), &[0, 2]);
        let total: usize = (0..24).map(|c| grid.members(c).len()).sum();
        assert_eq!(total, 4);
        let mut out = [0u32; 27];
        // Corner cell: 3 (periodic x) × 2 (periodic y, only 2 cells) × 2 (walled z edge).
        let n = grid.stencil(grid.cell_of(3), &mut out);
        assert_eq!(n, 12);
        let mut cells = out[..n].to_vec();
        cells.sort_unstable();
        cells.dedup();
        assert_eq!(cells.len(), 12);
        // The runs list the same members in the same order as the cells,
        // on this grid and on one with interior cells.
        let big = Boundaries {
            lengths: [5.0, 4.0, 6.0],
            periodic: [true, false, true],
            piston: None,
        };
        let mut rng_grid = CellGrid::new(&big, 1.0);
        let scattered: Vec<[f64; 3]> = (0..200)
            .map(|k| {
                let t = k as f64 * 0.618_034;
                [
                    (t * 7.0).fract() * 5.0,
                    (t * 3.0).fract() * 4.0,
                    t.fract() * 6.0,
                ]
            })
            .collect();
        rng_grid.bin(&scattered);
        for (grid, cells) in [(&grid, 24), (&rng_grid, 120)] {
            check_runs(grid, cells);
        }
    }

    fn check_runs(grid: &CellGrid, cells: usize) {
        let mut out = [0u32; 27];
        for cell in 0..cells {
            let n = grid.stencil(cell, &mut out);
            let by_cell: Vec<u32> = out[..n]
                .iter()
                .flat_map(|&c| grid.members(c as usize).to_vec())
                .collect();
            let mut runs = [(0, 0); 18];
            let r = grid.stencil_runs(cell, &mut runs);
            let by_run: Vec<u32> = runs[..r]
                .iter()
                .flat_map(|&(a, b)| grid.order()[a as usize..b as usize].to_vec())
                .collect();
            assert_eq!(by_cell, by_run, "cell {cell}");
        }
    }
}
