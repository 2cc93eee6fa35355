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
    let order = grid.order();
    for i in range {
        let xi = positions[i];
        let cell = grid.cell_of(i);
        if cell != stencil_of {
            n = grid.stencil_runs(cell, &mut runs);
            stencil_of = cell;
        }
        for &(start, end) in &runs[..n] {
            for &j in &order[start as usize..end as usize] {
                let d = image.separation(&xi, &positions[j as usize]);
                if norm2(&d) < cutoff2 && j as usize != i {
                    let code = image.shift_code(&xi, &positions[j as usize]);
                    neighbours.push(j | code << SHIFT_AT);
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
        let boundaries = Boundaries {
            lengths: [5.0, 4.0, 6.0],
            periodic: [true, false, true],
            piston: None,
        };
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let positions: Vec<[f64; 3]> = (0..300)
            .map(|_| std::array::from_fn(|a| rng.random_range(0.0..boundaries.lengths[a])))
            .collect();
        let cutoff = 1.2;
        let mut grid = CellGrid::new(&boundaries, cutoff);
        grid.bin(&positions);
        let image = Image::new(&boundaries);
        let (mut offsets, mut neighbours) = (Vec::new(), Vec::new());
        build(
            0..300,
            &positions,
            &grid,
            &image,
            cutoff,
            &mut offsets,
            &mut neighbours,
        );
        for i in 0..300 {
            let mut got: Vec<u32> = neighbours[offsets[i] as usize..offsets[i + 1] as usize]
                .iter()
                .map(|&e| e & INDEX)
                .collect();
            got.sort_unstable();
            let want: Vec<u32> = (0..300u32)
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
