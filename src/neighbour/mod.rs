//! Neighbour search: a cell grid ([`CellGrid`]) and Verlet lists with a skin
//! built from it ([`verlet`]), plus the fast minimum image ([`Image`]) the
//! force loops use.
//!
//! A Verlet list holds, for each particle, every other particle closer than
//! the cut-off 2R + skin when the list was built. It stays valid while no
//! particle has moved more than skin/2 since then (two particles closing in
//! head-on together cover at most the skin). A skin of 0 rebuilds at every
//! step: the plain cell-grid search, materialised as a list.

pub mod cells;
pub mod verlet;

pub use cells::CellGrid;

use crate::system::Boundaries;

/// Minimum image for separations shorter than 1.5 box lengths, by compare
/// and shift (no division or rounding in the hot loop).
///
/// Exactly antisymmetric: separation(a, b) = −separation(b, a) bit for bit,
/// since x − y = −(y − x) in IEEE arithmetic and the shift is symmetric, so
/// the forces a gather computes twice cancel exactly.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Image {
    periodic: [bool; 3],
    length: [f64; 3],
    half: [f64; 3],
}

impl Image {
    /// The image convention of a box.
    pub fn new(boundaries: &Boundaries) -> Self {
        Self {
            periodic: boundaries.periodic,
            length: boundaries.lengths,
            half: boundaries.lengths.map(|l| 0.5 * l),
        }
    }

    /// Separation `to − from` \[m], shortest image on the periodic axes.
    /// Valid when |to − from| < 1.5 L on each periodic axis.
    #[inline(always)]
    pub fn separation(&self, from: &[f64; 3], to: &[f64; 3]) -> [f64; 3] {
        let mut d = [to[0] - from[0], to[1] - from[1], to[2] - from[2]];
        for (a, da) in d.iter_mut().enumerate() {
            if self.periodic[a] {
                if *da > self.half[a] {
                    *da -= self.length[a];
                } else if *da < -self.half[a] {
                    *da += self.length[a];
                }
            }
        }
        d
    }
}

impl Image {
    /// The periodic image code of the shortest separation `to − from`
    /// (valid like [`Self::separation`]): 9 (s_x + 1) + 3 (s_y + 1) + (s_z + 1),
    /// with s_a ∈ {−1, 0, 1} the box lengths added on axis a, so that
    /// `separation = (to − from) + shifts()[code]` bit for bit (x − L and
    /// x + (−L) round alike). The code of (b, a) is 26 − the code of (a, b).
    #[inline]
    pub fn shift_code(&self, from: &[f64; 3], to: &[f64; 3]) -> u32 {
        let mut code = 0;
        for a in 0..3 {
            let d = to[a] - from[a];
            let s = if !self.periodic[a] {
                1
            } else if d > self.half[a] {
                0
            } else if d < -self.half[a] {
                2
            } else {
                1
            };
            code = 3 * code + s;
        }
        code
    }

    /// The shift vectors \[m] of the codes of [`Self::shift_code`] (32
    /// entries so that a 5-bit code indexes without a bounds check; 27..31 unused).
    pub fn shifts(&self) -> [[f64; 3]; 32] {
        std::array::from_fn(|code| {
            let s = [code / 9, (code / 3) % 3, code % 3];
            std::array::from_fn(|a| {
                if code < 27 && self.periodic[a] {
                    (s[a] as f64 - 1.0) * self.length[a]
                } else {
                    0.0
                }
            })
        })
    }
}

/// |d|² \[m²].
#[inline(always)]
pub fn norm2(d: &[f64; 3]) -> f64 {
    d[0] * d[0] + d[1] * d[1] + d[2] * d[2]
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        #[test]
        fn separation_is_antisymmetric_and_shortest(
            a in proptest::array::uniform3(-0.2f64..1.2),
            b in proptest::array::uniform3(-0.2f64..1.2),
        ) {
            let boundaries = Boundaries {
                lengths: [1.0, 1.0, 1.0],
                periodic: [true, false, true],
                piston: None,
            };
            let image = Image::new(&boundaries);
            let ab = image.separation(&a, &b);
            let ba = image.separation(&b, &a);
            for k in 0..3 {
                prop_assert_eq!(ab[k].to_bits(), (-ba[k]).to_bits());
            }
            prop_assert!(ab[0].abs() <= 0.5 && ab[2].abs() <= 0.5);
            prop_assert_eq!(ab[1], b[1] - a[1]);
            let shifts = image.shifts();
            let (cab, cba) = (image.shift_code(&a, &b), image.shift_code(&b, &a));
            prop_assert_eq!(cab, 26 - cba);
            for k in 0..3 {
                let shifted = (b[k] - a[k]) + shifts[cab as usize][k];
                // Equal as numbers (a zero may change sign).
                prop_assert_eq!(shifted, ab[k]);
            }
        }
    }
}
