//! Sphere–plane queries: fixed walls and moving pistons.
//!
//! A wall is the plane x_k = w normal to one axis k; the particle is on a
//! given [`Side`] of it. With s = +1 on the high side (x > w) and −1 on the
//! low side, the centre-to-plane distance is h = s (x − w) and it changes at
//! the rate s v. The touch is h = d (d = R for a touch, R + margin for a
//! margin search) while approaching (s v < 0): t = (h − d) / (−s v). A
//! piston whose plane moves as w(t) = w₀ + u_w t is the same query in the
//! piston frame, v → v − u_w.

use super::Side;

/// Delay t ≥ 0 \[s] until a particle at coordinate `position` x \[m] moving at
/// `velocity` v [m/s] along the wall normal reaches the distance
/// `touch_distance` d \[m] from a fixed plane at `wall_position` w \[m], being
/// on `side` of it; `None` if it never does.
///
/// Round-off rules (module [`super`] docs, after Bannerman et al. 2014):
/// * rate s v ≥ 0 (receding, or v = 0): `None`, even when the particle is at
///   or inside the touch distance (or on the wrong side of the plane).
/// * approaching with gap h − d ≤ 0: `Some(0.0)`, resolve now.
/// * non-finite input, d not finite and positive, or a non-finite delay:
///   `None`.
#[inline]
pub fn wall_touch_time(
    position: f64,
    velocity: f64,
    wall_position: f64,
    side: Side,
    touch_distance: f64,
) -> Option<f64> {
    if !(touch_distance.is_finite() && touch_distance > 0.0) {
        return None;
    }
    let sign = side.sign();
    let rate = sign * velocity;
    if rate.is_nan() || rate >= 0.0 {
        return None;
    }
    let gap = sign * (position - wall_position) - touch_distance;
    if !gap.is_finite() {
        return None;
    }
    if gap <= 0.0 {
        return Some(0.0);
    }
    let time = gap / -rate;
    time.is_finite().then_some(time)
}

/// Delay t ≥ 0 \[s] until a particle touches a piston, a plane moving at the
/// constant `piston_velocity` u_w [m/s] along its normal, whose position at
/// the reference time is `piston_position` w₀ \[m]; the particle (at
/// `position` x \[m] with `velocity` v [m/s] along the normal, at that same
/// reference time) is on `side` of it. The caller evaluates w₀ at the
/// particle's local time (w₀ = w(τ_i)), so that both are at one time.
///
/// This is [`wall_touch_time`] in the piston frame (v − u_w) and follows the
/// same rules: a piston moving away from a particle at rest, or a particle
/// keeping pace with it, is never touched; one found inside the touch
/// distance while the piston closes in is touched now.
#[inline]
pub fn piston_touch_time(
    position: f64,
    velocity: f64,
    piston_position: f64,
    piston_velocity: f64,
    side: Side,
    touch_distance: f64,
) -> Option<f64> {
    wall_touch_time(
        position,
        velocity - piston_velocity,
        piston_position,
        side,
        touch_distance,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fixed_wall_from_both_sides() {
        // Wall at 10, radius 1. From below at 5 moving up at 2: h = 5, t = 2.
        assert_eq!(wall_touch_time(5.0, 2.0, 10.0, Side::Low, 1.0), Some(2.0));
        // From above at 15 moving down at 2: t = 2.
        assert_eq!(
            wall_touch_time(15.0, -2.0, 10.0, Side::High, 1.0),
            Some(2.0)
        );
        // Moving away, or at rest: never.
        assert_eq!(wall_touch_time(5.0, -2.0, 10.0, Side::Low, 1.0), None);
        assert_eq!(wall_touch_time(5.0, 0.0, 10.0, Side::Low, 1.0), None);
    }

    #[test]
    fn overlapping_the_wall() {
        // Inside the touch distance approaching: now; receding: never.
        assert_eq!(wall_touch_time(9.5, 1.0, 10.0, Side::Low, 1.0), Some(0.0));
        assert_eq!(wall_touch_time(9.5, -1.0, 10.0, Side::Low, 1.0), None);
        // Exactly at the touch distance approaching: now.
        assert_eq!(wall_touch_time(9.0, 1.0, 10.0, Side::Low, 1.0), Some(0.0));
        // Tunnelled past the plane by round-off, still approaching: now.
        assert_eq!(wall_touch_time(10.5, 1.0, 10.0, Side::Low, 1.0), Some(0.0));
    }

    #[test]
    fn piston_toward_and_away() {
        // Piston at 0 moving up at 2.5 into a particle at rest at 6, R = 1:
        // gap 5 closes at 2.5, t = 2.
        assert_eq!(
            piston_touch_time(6.0, 0.0, 0.0, 2.5, Side::High, 1.0),
            Some(2.0)
        );
        // Piston moving away from the particle at rest: never.
        assert_eq!(
            piston_touch_time(6.0, 0.0, 0.0, -2.5, Side::High, 1.0),
            None
        );
        // Particle outrunning the piston: never; keeping pace: never.
        assert_eq!(piston_touch_time(6.0, 3.0, 0.0, 2.5, Side::High, 1.0), None);
        assert_eq!(piston_touch_time(6.0, 2.5, 0.0, 2.5, Side::High, 1.0), None);
        // Particle falling onto a receding piston faster than it recedes.
        assert_eq!(
            piston_touch_time(6.0, -3.5, 0.0, -1.0, Side::High, 1.0),
            Some(2.0)
        );
    }

    #[test]
    fn bad_input_is_none() {
        assert_eq!(wall_touch_time(f64::NAN, 1.0, 10.0, Side::Low, 1.0), None);
        assert_eq!(wall_touch_time(5.0, f64::NAN, 10.0, Side::Low, 1.0), None);
        assert_eq!(wall_touch_time(5.0, 1.0, 10.0, Side::Low, -1.0), None);
        assert_eq!(wall_touch_time(5.0, 1e-320, 10.0, Side::Low, 1.0), None);
    }
}
