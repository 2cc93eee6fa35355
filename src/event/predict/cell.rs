//! Cell crossing: when a particle leaves its axis-aligned neighbour-grid
//! cell.

use super::Side;
use crate::Vec3;

/// The first face through which a particle leaves its cell.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CellExit {
    /// Delay from the reference time \[s], ≥ 0.
    pub time: f64,
    /// Axis (0, 1, 2) normal to the face.
    pub axis: u8,
    /// [`Side::High`] for the upper face `hi`, [`Side::Low`] for the lower
    /// face `lo`.
    pub side: Side,
}

/// The earliest exit of a particle at `position` \[m] moving at `velocity`
/// [m/s] from the cell [`lower`, `upper`) \[m] (per axis), or `None` if it
/// never leaves (zero velocity) or on bad input (non-finite values, or
/// `lower >= upper` on some axis).
///
/// On each axis with v > 0 the exit is through `hi` after (hi − x) / v, with
/// v < 0 through `lo` after (lo − x) / v; v = 0 never exits on that axis.
/// Ties between axes go to the lowest axis, so the result is deterministic.
///
/// Round-off at the faces: only the face *ahead* of the motion is
/// considered, and a delay that comes out negative or −0 (the particle
/// already on or just past that face, e.g. x = lo moving down) is clamped to
/// exactly 0, so it leaves now. After a crossing, `x + v t` may land an ulp
/// short of the face; the engine must therefore take the new cell from the
/// event (axis, side), never recompute it from the position, or the
/// particle would be put back in the old cell and cross again at t = 0 for
/// ever. In the new cell the face ahead is a whole cell away, so the next
/// crossing is at a positive delay; a particle reflected right at the face
/// leaves back through it at t = 0, once, which is also correct.
#[inline(always)]
pub fn cell_exit(position: &Vec3, velocity: &Vec3, lower: &Vec3, upper: &Vec3) -> Option<CellExit> {
    // Unrolled over the axes with plain values: this runs at every crossing
    // and every collision of hard mode.
    let ok = |a: usize| {
        position[a].is_finite()
            & velocity[a].is_finite()
            & lower[a].is_finite()
            & upper[a].is_finite()
            & (lower[a] < upper[a])
    };
    if !(ok(0) & ok(1) & ok(2)) {
        return None;
    }
    // Delay through the face ahead on axis `a` (∞ at rest or for a
    // non-finite quotient), clamped at 0.
    let ahead = |a: usize| -> (f64, Side) {
        let (x, v) = (position[a], velocity[a]);
        let (face, side) = if v > 0.0 {
            (upper[a], Side::High)
        } else {
            (lower[a], Side::Low)
        };
        let delay = (face - x) / v;
        if v == 0.0 || !delay.is_finite() {
            (f64::INFINITY, side)
        } else if delay > 0.0 {
            (delay, side)
        } else {
            (0.0, side)
        }
    };
    let (mut time, mut side) = ahead(0);
    let mut axis = 0u8;
    for a in 1..3 {
        let (t, s) = ahead(a);
        if t < time {
            (time, side, axis) = (t, s, a as u8);
        }
    }
    time.is_finite().then_some(CellExit { time, axis, side })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn unit_cell() -> (Vec3, Vec3) {
        (Vec3::zeros(), Vec3::new(1.0, 1.0, 1.0))
    }

    #[test]
    fn earliest_axis_and_direction() {
        let (lo, hi) = unit_cell();
        let exit = cell_exit(
            &Vec3::new(0.5, 0.5, 0.5),
            &Vec3::new(1.0, -4.0, 0.0),
            &lo,
            &hi,
        )
        .unwrap();
        assert_eq!(
            exit,
            CellExit {
                time: 0.125,
                axis: 1,
                side: Side::Low
            }
        );
    }

    #[test]
    fn at_rest_never_leaves() {
        let (lo, hi) = unit_cell();
        assert_eq!(
            cell_exit(&Vec3::new(0.5, 0.5, 0.5), &Vec3::zeros(), &lo, &hi),
            None
        );
    }

    #[test]
    fn exactly_on_a_face() {
        let (lo, hi) = unit_cell();
        // On the lower face moving out: leaves now, and the time is +0.
        let exit = cell_exit(
            &Vec3::new(0.0, 0.5, 0.5),
            &Vec3::new(-1.0, 0.0, 0.0),
            &lo,
            &hi,
        )
        .unwrap();
        assert_eq!(exit.time.to_bits(), 0.0f64.to_bits());
        assert_eq!((exit.axis, exit.side), (0, Side::Low));
        // On the lower face moving in: leaves through the upper face later.
        let exit = cell_exit(
            &Vec3::new(0.0, 0.5, 0.5),
            &Vec3::new(1.0, 0.0, 0.0),
            &lo,
            &hi,
        )
        .unwrap();
        assert_eq!((exit.time, exit.axis, exit.side), (1.0, 0, Side::High));
        // An ulp past the upper face (round-off) moving out: now.
        let beyond = 1.0 + f64::EPSILON;
        let exit = cell_exit(
            &Vec3::new(beyond, 0.5, 0.5),
            &Vec3::new(1.0, 0.0, 0.0),
            &lo,
            &hi,
        )
        .unwrap();
        assert_eq!((exit.time, exit.axis, exit.side), (0.0, 0, Side::High));
    }

    #[test]
    fn ties_go_to_the_lowest_axis() {
        let (lo, hi) = unit_cell();
        let exit = cell_exit(
            &Vec3::new(0.5, 0.5, 0.5),
            &Vec3::new(0.0, 1.0, -1.0),
            &lo,
            &hi,
        )
        .unwrap();
        assert_eq!((exit.time, exit.axis, exit.side), (0.5, 1, Side::High));
    }

    #[test]
    fn bad_input_is_none() {
        let (lo, hi) = unit_cell();
        let v = Vec3::new(1.0, 0.0, 0.0);
        assert_eq!(
            cell_exit(&Vec3::new(f64::NAN, 0.5, 0.5), &v, &lo, &hi),
            None
        );
        assert_eq!(cell_exit(&Vec3::new(0.5, 0.5, 0.5), &v, &hi, &lo), None);
    }
}
