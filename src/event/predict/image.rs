//! Minimum-image convention for periodic axes.

use crate::Vec3;

/// The minimum image of `separation` \[m] (a difference of two positions):
/// on each periodic axis `k` the component `d` becomes `d − L_k round(d / L_k)`,
/// so that `|d| <= L_k / 2`; other axes are left unchanged.
///
/// `box_lengths` \[m] are the box edge lengths and `periodic` says which axes
/// wrap. An axis whose length is not finite and positive is left unchanged
/// (no panic on bad data).
///
/// The map is odd bit for bit: `minimum_image(-d) == -minimum_image(d)`,
/// because negation is exact and `f64::round` rounds half away from zero
/// (symmetric). So the pair (j, i) sees exactly the negated separation of
/// the pair (i, j), and the touch times of both orders agree bit for bit.
/// At exactly half a box the two images are equally near; the one returned
/// has the sign opposite to `d`, still odd.
pub fn minimum_image(separation: &Vec3, box_lengths: &Vec3, periodic: [bool; 3]) -> Vec3 {
    let mut image = *separation;
    for axis in 0..3 {
        let length = box_lengths[axis];
        if periodic[axis] && length.is_finite() && length > 0.0 {
            let component = image[axis];
            image[axis] = component - length * (component / length).round();
        }
    }
    image
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wraps_only_periodic_axes() {
        let lengths = Vec3::new(10.0, 10.0, 10.0);
        let image = minimum_image(&Vec3::new(9.0, -6.0, 9.0), &lengths, [true, true, false]);
        assert_eq!(image, Vec3::new(-1.0, 4.0, 9.0));
    }

    #[test]
    fn is_odd_at_half_box() {
        let lengths = Vec3::new(2.0, 2.0, 2.0);
        let d = Vec3::new(1.0, -1.0, 0.3);
        let forward = minimum_image(&d, &lengths, [true; 3]);
        let backward = minimum_image(&-d, &lengths, [true; 3]);
        assert_eq!(forward, -backward);
    }

    #[test]
    fn bad_lengths_leave_the_axis_alone() {
        let lengths = Vec3::new(0.0, f64::NAN, -1.0);
        let d = Vec3::new(5.0, 5.0, 5.0);
        assert_eq!(minimum_image(&d, &lengths, [true; 3]), d);
    }
}
