//! Neighbour shells of the hard-sphere mode: each particle keeps a list of
//! the particles it can touch, valid while it stays inside a sphere of
//! radius `skin` around the point where the list was built (its *centre*).
//!
//! Invariant: `j` is in `i`'s list exactly when the two centres are closer
//! than 2R + 2 skin (+ 1e-9 of 2R against round-off), under the minimum
//! image. While both particles are within `skin` of their centres, a pair
//! not listed is more than 2R apart, so it cannot touch; a particle that
//! reaches its shell (a `ShellExit` event) gets a new centre at its current
//! position and a new list, and is added to or removed from its neighbours'
//! lists, so the lists stay symmetric. The centres are binned in the
//! engine's cell grid (cells at least 2R + 2 skin wide), which is only
//! walked at such rebuilds.
//!
//! Why: with a 27-cell block every collision tests every particle of 27
//! cells at least 2R wide (about 23 at ν = 0.45), with shells only those
//! within 2R + 2 skin (about 6 at ν = 0.45, skin 0.1 σ), and free flight
//! needs no cell-crossing events. Smallenburg (2022, Eur. Phys. J. E 45, 22)
//! reports neighbour lists of this kind as the fastest of his variants at
//! liquid densities; the skin here is tuned per density
//! (`notes/event_speed.md`, session 3).
//!
//! Lists are stored flat, `stride` slots per particle; a list that would
//! overflow doubles the stride for everyone (rare: only under strong
//! compression).

use super::grid::Grid;
use super::prefetch::prefetch;
use crate::Vec3;
use crate::system::Boundaries;

/// Shell thickness [units of 2R] the hard mode uses at volume fraction
/// `nu`, or `None` for the 27-cell block: the fastest measured at
/// N = 32 000 (`notes/event_speed.md`, session 3). Shells pay at liquid
/// densities, where a particle rattles in its cage and rarely reaches its
/// shell; in the gas the rebuilds cost more than the pair tests they save.
pub fn default_skin(nu: f64) -> Option<f64> {
    (nu >= 0.4).then_some(0.2)
}

/// The neighbour shells (see the module docs).
#[derive(Debug, Clone)]
pub struct Shells {
    /// Shell thickness \[m]: every particle stays within it of its centre.
    pub skin: f64,
    /// Squared centre distance below which two particles are neighbours [m²].
    reach2: f64,
    /// Centre of each particle's shell \[m], wrapped into the box.
    pub centre: Vec<Vec3>,
    stride: usize,
    count: Vec<u32>,
    list: Vec<u32>,
    /// Gathering buffers of `rebuild`.
    found: Vec<u32>,
    old: Vec<u32>,
}

impl Shells {
    /// Whether shells of thickness `skin` \[m] work in `boundaries` with a grid
    /// whose cells are `grid.width` wide: every periodic axis needs at least
    /// 3 cells (so the 27-cell block holds every centre within reach) and a
    /// length above 2 (2R + 4 skin), so that a listed pair has one image that
    /// can touch before either particle reaches its shell.
    pub fn fit(boundaries: &Boundaries, grid: &Grid, sigma: f64, skin: f64) -> bool {
        (0..3).all(|a| {
            !boundaries.periodic[a]
                || (grid.cells[a] >= 3
                    && grid.width[a] >= Self::reach(sigma, skin)
                    && boundaries.lengths[a] > 2.0 * (sigma + 4.0 * skin))
        })
    }

    /// Shells centred on `positions` (wrapped, binned in `grid`).
    pub fn new(
        boundaries: &Boundaries,
        grid: &Grid,
        positions: &[Vec3],
        sigma: f64,
        skin: f64,
    ) -> Self {
        let n = positions.len();
        let reach = Self::reach(sigma, skin);
        let mut shells = Self {
            skin,
            reach2: reach * reach,
            centre: positions.to_vec(),
            stride: 16,
            count: vec![0; n],
            list: vec![0; 16 * n],
            found: Vec::new(),
            old: Vec::new(),
        };
        let mut found = Vec::new();
        for i in 0..n as u32 {
            found.clear();
            grid.for_each_neighbour_cell(grid.cell_of[i as usize], |c| {
                grid.for_each_in_cell(c, |j| {
                    if j > i {
                        found.push(j);
                    }
                });
            });
            for &j in &found {
                if shells.near(boundaries, i, j) {
                    shells.push(i, j);
                    shells.push(j, i);
                }
            }
        }
        shells
    }

    /// Centre distance \[m] below which two particles are neighbours: 2R +
    /// 2 skin, plus 1e-9 of 2R against round-off. The grid's cells must be
    /// at least this wide ([`Self::fit`]).
    pub fn reach(sigma: f64, skin: f64) -> f64 {
        sigma + 2.0 * skin + 1e-9 * sigma
    }

    /// The particles in `i`'s list.
    #[inline]
    pub fn neighbours(&self, i: u32) -> &[u32] {
        let start = i as usize * self.stride;
        &self.list[start..start + self.count[i as usize] as usize]
    }

    /// The first line of `i`'s list (a prefetch target).
    #[inline]
    pub(crate) fn list_head(&self, i: u32) -> &u32 {
        &self.list[i as usize * self.stride]
    }

    /// Whether the centres of `i` and `j` are within reach.
    #[inline]
    fn near(&self, boundaries: &Boundaries, i: u32, j: u32) -> bool {
        let d = boundaries.minimum_image(self.centre[j as usize] - self.centre[i as usize]);
        d.norm_squared() < self.reach2
    }

    fn push(&mut self, i: u32, j: u32) {
        let k = self.count[i as usize] as usize;
        if k == self.stride {
            self.grow();
        }
        self.list[i as usize * self.stride + k] = j;
        self.count[i as usize] += 1;
    }

    /// Doubles the stride, keeping every list.
    fn grow(&mut self) {
        let old = self.stride;
        let new = 2 * old;
        let n = self.count.len();
        let mut list = vec![0; new * n];
        for i in 0..n {
            let k = self.count[i] as usize;
            list[i * new..i * new + k].copy_from_slice(&self.list[i * old..i * old + k]);
        }
        self.list = list;
        self.stride = new;
    }

    /// Removes `j` from `i`'s list (if there).
    fn remove(&mut self, i: u32, j: u32) {
        let start = i as usize * self.stride;
        let k = self.count[i as usize] as usize;
        let slots = &mut self.list[start..start + k];
        if let Some(p) = slots.iter().position(|&x| x == j) {
            slots[p] = slots[k - 1];
            self.count[i as usize] -= 1;
        }
    }

    /// Moves `i`'s centre to `position` (wrapped; `i` already re-binned at
    /// it in `grid`) and rebuilds its list, updating the lists of the
    /// neighbours it lost and gained (those it keeps are not touched: most
    /// of them, and each is a cache line elsewhere in memory); `added`
    /// receives the gained ones.
    pub fn rebuild(
        &mut self,
        boundaries: &Boundaries,
        grid: &Grid,
        i: u32,
        position: Vec3,
        added: &mut Vec<u32>,
    ) {
        let mut old = std::mem::take(&mut self.old);
        old.clear();
        old.extend_from_slice(self.neighbours(i));
        self.centre[i as usize] = position;
        // Gathered first: the grid is borrowed while the lists change.
        let mut found = std::mem::take(&mut self.found);
        found.clear();
        let reach2 = self.reach2;
        let interior =
            grid.for_each_in_block_within(grid.cell_of[i as usize], &position, reach2, |j| {
                if j != i {
                    found.push(j);
                }
            });
        for &j in &found {
            prefetch(&self.centre[j as usize]);
        }
        // The new list first (kept in `found`), then the differences. In an
        // interior block of a grid with unwrapped blocks the plain
        // separation is the minimum image (which would return it unchanged).
        let plain = interior && grid.unwrapped_blocks();
        let mut kept = 0;
        for k in 0..found.len() {
            let j = found[k];
            let near = if plain {
                (self.centre[j as usize] - position).norm_squared() < reach2
            } else {
                self.near(boundaries, i, j)
            };
            if near {
                found[kept] = j;
                kept += 1;
            }
        }
        found.truncate(kept);
        for &j in &old {
            if !found.contains(&j) {
                self.remove(j, i);
            }
        }
        self.count[i as usize] = 0;
        for &j in &found {
            self.push(i, j);
            if !old.contains(&j) {
                self.push(j, i);
                added.push(j);
            }
        }
        self.found = found;
        self.old = old;
    }

    /// Delay \[s] until a particle at `offset` \[m] from its centre, moving at
    /// `velocity` [m/s], reaches its shell; `None` if it does not move or
    /// its line is not finite (such a particle never gets an event).
    /// Numerically stable root of |offset + v t|² = skin² (the particle is
    /// inside, so the constant term is ≤ 0 and the root is ≥ 0).
    #[inline]
    pub fn exit_delay(&self, offset: &Vec3, velocity: &Vec3) -> Option<f64> {
        let a = velocity.norm_squared();
        if !(a > 0.0 && a.is_finite() && offset.norm_squared().is_finite()) {
            return None;
        }
        let b = offset.dot(velocity);
        let c = (offset.norm_squared() - self.skin * self.skin).min(0.0);
        let root = (b * b - a * c).sqrt();
        let t = if b <= 0.0 {
            (root - b) / a
        } else {
            -c / (b + root)
        };
        Some(t.max(0.0))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn periodic(l: f64) -> Boundaries {
        Boundaries {
            lengths: [l; 3],
            periodic: [true; 3],
            piston: None,
        }
    }

    /// Lists equal the brute-force relation after random rebuilds.
    #[test]
    fn lists_match_brute_force_after_rebuilds() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        let l = 10.0;
        let b = periodic(l);
        let n = 300;
        let sigma = 1.0;
        let skin = 0.3;
        let mut grid = Grid::new(&b, n, Shells::reach(sigma, skin));
        let mut pos: Vec<Vec3> = (0..n)
            .map(|_| {
                Vec3::new(
                    rng.random::<f64>() * l,
                    rng.random::<f64>() * l,
                    rng.random::<f64>() * l,
                )
            })
            .collect();
        for (i, p) in pos.iter().enumerate() {
            grid.insert(i as u32, grid.index(grid.coords_of(p)));
        }
        assert!(Shells::fit(&b, &grid, sigma, skin));
        let mut shells = Shells::new(&b, &grid, &pos, sigma, skin);
        for round in 0..2000 {
            let i = rng.random_range(0..n) as u32;
            let mut p = pos[i as usize]
                + Vec3::new(
                    rng.random::<f64>() - 0.5,
                    rng.random::<f64>() - 0.5,
                    rng.random::<f64>() - 0.5,
                );
            b.wrap(&mut p);
            pos[i as usize] = p;
            grid.relocate(i, grid.index(grid.coords_of(&p)));
            shells.rebuild(&b, &grid, i, p, &mut Vec::new());
            if round % 250 == 0 || round == 1999 {
                for a in 0..n as u32 {
                    let mut listed: Vec<u32> = shells.neighbours(a).to_vec();
                    listed.sort_unstable();
                    let mut expected: Vec<u32> = (0..n as u32)
                        .filter(|&c| c != a && shells.near(&b, a, c))
                        .collect();
                    expected.sort_unstable();
                    assert_eq!(listed, expected, "particle {a} after {round} rebuilds");
                }
            }
        }
    }

    /// The exit delay lands on the shell, from inside, either direction.
    #[test]
    fn exit_delay_reaches_the_shell() {
        let b = periodic(10.0);
        let mut grid = Grid::new(&b, 1, 1.6);
        grid.insert(0, grid.index(grid.coords_of(&Vec3::zeros())));
        let shells = Shells::new(&b, &grid, &[Vec3::zeros()], 1.0, 0.3);
        for (offset, v) in [
            (Vec3::zeros(), Vec3::new(1.0, 2.0, -0.5)),
            (Vec3::new(0.2, 0.0, 0.1), Vec3::new(3.0, 0.0, 0.0)),
            (Vec3::new(0.2, 0.0, 0.1), Vec3::new(-3.0, 0.1, 0.0)),
            (Vec3::new(0.0, 0.3, 0.0), Vec3::new(0.0, -1e-3, 0.0)),
        ] {
            let t = shells.exit_delay(&offset, &v).expect("moving");
            let r = (offset + v * t).norm();
            assert!((r - 0.3).abs() < 1e-14, "{offset:?} {v:?}: {r}");
        }
        assert!(shells.exit_delay(&Vec3::zeros(), &Vec3::zeros()).is_none());
        let nan = Vec3::new(f64::NAN, 0.0, 0.0);
        assert!(shells.exit_delay(&Vec3::zeros(), &nan).is_none());
        let inf = Vec3::new(0.0, f64::INFINITY, 0.0);
        assert!(shells.exit_delay(&Vec3::zeros(), &inf).is_none());
    }
}
