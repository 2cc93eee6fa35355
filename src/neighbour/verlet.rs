//! Verlet lists built from a [`CellGrid`]: for each particle of a contiguous
//! range, every other particle within the cut-off, in a fixed order (the
//! stencil's cell order, then particle index), so that a gather over the
//! list sums forces in an order independent of threads.

use std::ops::Range;

use super::{CellGrid, Image, norm2};

/// Index bits of a list entry.
pub const INDEX: u32 = (1 << SHIFT_AT) - 1;
/// First bit of the image code of a list entry.
pub const SHIFT_AT: u32 = 26;
/// Image code bits of a list entry (after `>> SHIFT_AT`).
pub const SHIFT: u32 = 31;
/// The largest particle count the entries can index.
pub const MAX_PARTICLES: usize = INDEX as usize;

/// Builds the lists of the particles in `range` into `offsets` (length
/// range.len() + 1, relative to the start of `neighbours`) and `neighbours`
/// (particle indices). Both vectors are cleared first and keep their
/// capacity, so rebuilding does not allocate once they have grown.
pub fn build(
    range: Range<usize>,
    positions: &[[f64; 3]],
    grid: &CellGrid,
    image: &Image,
    cutoff: f64,
    offsets: &mut Vec<u32>,
    neighbours: &mut Vec<u32>,
) {
    offsets.clear();
    neighbours.clear();
    offsets.push(0);
    let cutoff2 = cutoff * cutoff;
    let mut runs = [(0u32, 0u32); 18];
    // Particles sorted by cell come in runs of one cell: reuse its stencil.
    let mut stencil_of = usize::MAX;
    let mut n = 0;
    let mut image_free = false;
    // Code of the zero shift.
    let unshifted = 13 << SHIFT_AT;
    let order = grid.order();
    for i in range {
        let xi = positions[i];
        let cell = grid.cell_of(i);
        if cell != stencil_of {
            n = grid.stencil_runs(cell, &mut runs);
            image_free = grid.image_free(cell);
            stencil_of = cell;
        }
        for &(start, end) in &runs[..n] {
            let members = &order[start as usize..end as usize];
            if image_free {
                // No member can be nearer through a periodic image: the plain
                // difference is what `Image::separation` would return.
                for &j in members {
                    let xj = &positions[j as usize];
                    let d = [xj[0] - xi[0], xj[1] - xi[1], xj[2] - xi[2]];
                    if norm2(&d) < cutoff2 && j as usize != i {
                        neighbours.push(j | unshifted);
                    }
                }
            } else {
                for &j in members {
                    let d = image.separation(&xi, &positions[j as usize]);
                    if norm2(&d) < cutoff2 && j as usize != i {
                        let code = image.shift_code(&xi, &positions[j as usize]);
                        neighbours.push(j | code << SHIFT_AT);
                    }
                }
            }
        }
        offsets.push(neighbours.len() as u32);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::system::Boundaries;
    use rand::{Rng, SeedableRng};

    #[test]
    fn lists_match_brute_force() {
        // A small box (every cell needs the image test) and a larger one
        // (interior cells take the image-free path).
        for lengths in [[5.0, 4.0, 6.0], [9.0, 4.0, 10.0]] {
            check_lists(Boundaries {
                lengths,
                periodic: [true, false, true],
                piston: None,
            });
        }
    }

    fn check_lists(boundaries: Boundaries) {
        let n = 300;
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let positions: Vec<[f64; 3]> = (0..n)
            .map(|_| std::array::from_fn(|a| rng.random_range(0.0..boundaries.lengths[a])))
            .collect();
        let cutoff = 1.2;
        let mut grid = CellGrid::new(&boundaries, cutoff);
        grid.bin(&positions);
        let image = Image::new(&boundaries);
        let shifts = image.shifts();
        let (mut offsets, mut neighbours) = (Vec::new(), Vec::new());
        build(
            0..n,
            &positions,
            &grid,
            &image,
            cutoff,
            &mut offsets,
            &mut neighbours,
        );
        for i in 0..n {
            let entries = &neighbours[offsets[i] as usize..offsets[i + 1] as usize];
            for &e in entries {
                // The stored image code reproduces the minimum image.
                let (xi, xj) = (&positions[i], &positions[(e & INDEX) as usize]);
                let shift = shifts[(e >> SHIFT_AT & SHIFT) as usize];
                let want = image.separation(xi, xj);
                for a in 0..3 {
                    assert_eq!((xj[a] - xi[a]) + shift[a], want[a], "pair {i} {e}");
                }
            }
            let mut got: Vec<u32> = entries.iter().map(|&e| e & INDEX).collect();
            got.sort_unstable();
            let want: Vec<u32> = (0..n as u32)
                .filter(|&j| {
                    j as usize != i
                        && norm2(&image.separation(&positions[i], &positions[j as usize]))
                            < cutoff * cutoff
                })
                .collect();
            assert_eq!(got, want, "particle {i}");
        }
    }
}
