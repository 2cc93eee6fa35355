//! Pair queries: touch time and separation time of two spheres moving on
//! straight lines.
//!
//! With the relative position r = r₂ − r₁ \[m] and relative velocity
//! v = v₂ − v₁ [m/s] at a common reference time (minimum-imaged by the
//! caller, see [`super::minimum_image`]), the squared distance after a delay
//! t is the quadratic
//!
//! ```text
//! |r + v t|² − σ² = a t² + 2 b t + c,   a = v·v,  b = r·v,  c = r·r − σ²,
//! ```
//!
//! with σ the touch distance (2R for a touch, 2R + margin for a margin
//! search, DESIGN §3). Its roots are t± = (−b ± sqrt(b² − a c)) / a. Both
//! queries use, for each root, the one of the two algebraically equal forms
//! t = (−b ± √Δ) / a = c / (−b ∓ √Δ) (Δ = b² − a c) whose denominator or
//! numerator adds two numbers of the same sign, so that no digits cancel
//! (Press et al., Numerical Recipes §5.6; Bannerman, Lue & Lue 2014).
//!
//! a, b and c are unchanged bit for bit when (r, v) → (−r, −v), so swapping
//! the particles of a pair gives the same time bit for bit.

use crate::Vec3;

/// Delay t ≥ 0 \[s] until two spheres first reach the centre distance
/// `touch_distance` σ \[m] while approaching, or `None` if they never do.
///
/// `relative_position` r \[m] and `relative_velocity` v [m/s] are particle 2
/// relative to particle 1 at the reference time. The earlier root
/// t₋ = c / (−b + √(b² − a c)) (free of cancellation since b < 0).
///
/// Round-off rules (module [`super`] docs, after Bannerman et al. 2014):
/// * b = r·v ≥ 0 (receding or tangential, including b = 0 with no relative
///   motion): `None`, whatever c. In particular a pair at or inside σ with
///   b = 0 is not a touch, and a receding overlap (c < 0, b > 0) is ignored.
/// * b < 0 and c ≤ 0 (approaching at or inside σ): `Some(0.0)`, resolve now.
/// * b < 0, c > 0 and b² − a c < 0: the lines miss, `None`.
/// * a non-finite input, σ not finite and positive, or a non-finite root
///   (vanishing approach speed): `None`.
#[inline]
pub fn pair_touch_time(
    relative_position: &Vec3,
    relative_velocity: &Vec3,
    touch_distance: f64,
) -> Option<f64> {
    if !(touch_distance.is_finite() && touch_distance > 0.0) {
        return None;
    }
    touch_time_squared(
        relative_position,
        relative_velocity,
        touch_distance * touch_distance,
    )
}

/// [`pair_touch_time`] with the squared touch distance σ² \[m²] given and
/// not checked (the caller's constant), for the engine's hot loop; the
/// same result bit for bit.
#[inline(always)]
pub fn touch_time_squared(
    relative_position: &Vec3,
    relative_velocity: &Vec3,
    touch_distance_squared: f64,
) -> Option<f64> {
    // Everything is computed and the cases are told apart by one combined
    // test at the end, without a branch per case: whether a neighbour
    // approaches, and whether the lines meet, is data the branch predictor
    // cannot guess (half the candidates recede). The cases are those of
    // `pair_touch_time`'s docs: an approaching pair at or inside σ (gap ≤ 0)
    // has a non-negative discriminant and resolves now.
    let approach = relative_position.dot(relative_velocity);
    let gap = relative_position.dot(relative_position) - touch_distance_squared;
    let speed_squared = relative_velocity.dot(relative_velocity);
    // At gap = 0 the product is dropped (∞ · 0 would be NaN); elsewhere the
    // same discriminant, and for finite input b² − a·0 = b² anyway.
    let product = if gap == 0.0 { 0.0 } else { speed_squared * gap };
    let discriminant = approach * approach - product;
    let time = gap / (-approach + discriminant.max(0.0).sqrt());
    let time = if gap <= 0.0 { 0.0 } else { time };
    let touch = (approach < 0.0) & gap.is_finite() & (discriminant >= 0.0) & time.is_finite();
    touch.then_some(time)
}

/// Delay t ≥ 0 \[s] after which two spheres on straight lines stay at
/// centre distance ≥ `touch_distance` σ \[m] for good: the later root
/// t₊ of |r + v t| = σ (the moment they come apart while receding), clamped
/// at 0. `None` only if they never separate (no relative motion while
/// overlapping) or on non-finite input.
///
/// The hybrid scheme uses it to end a contact exactly inside the last drift
/// (DESIGN §3): the caller compares t with the drift length.
///
/// Stable forms: for b < 0 (still approaching) t₊ = (−b + √Δ) / a, a sum of
/// two positives; for b ≥ 0 (receding) t₊ = −c / (b + √Δ), its equal
/// through t₊ t₋ = c / a, again without cancellation.
///
/// Cases:
/// * c < 0 (overlapping), a > 0: Δ > 0 and t₊ > 0, returned.
/// * c ≥ 0, b ≥ 0 (at or outside σ and receding or tangential): t₊ ≤ 0,
///   `Some(0.0)` (they are apart now).
/// * c ≥ 0, b < 0, Δ ≥ 0 (outside σ but heading into an overlap on this
///   line): t₊ > 0, the end of that future overlap.
/// * Δ < 0 (the lines never come within σ): `Some(0.0)`.
/// * a = 0: `None` if c < 0 (overlapping for ever), else `Some(0.0)`.
#[inline]
pub fn separation_time(
    relative_position: &Vec3,
    relative_velocity: &Vec3,
    touch_distance: f64,
) -> Option<f64> {
    if !(touch_distance.is_finite() && touch_distance > 0.0) {
        return None;
    }
    let speed_squared = relative_velocity.dot(relative_velocity);
    let approach = relative_position.dot(relative_velocity);
    let gap = relative_position.dot(relative_position) - touch_distance * touch_distance;
    if !(speed_squared.is_finite() && approach.is_finite() && gap.is_finite()) {
        return None;
    }
    if speed_squared == 0.0 {
        return if gap < 0.0 { None } else { Some(0.0) };
    }
    let discriminant = approach * approach - speed_squared * gap;
    if !discriminant.is_finite() {
        return None;
    }
    if discriminant < 0.0 {
        return Some(0.0);
    }
    let root = discriminant.sqrt();
    let time = if approach < 0.0 {
        (-approach + root) / speed_squared
    } else {
        let denominator = approach + root;
        if denominator == 0.0 {
            // b = 0 and Δ = 0, hence c = 0: a double root at t = 0.
            0.0
        } else {
            -gap / denominator
        }
    };
    if !time.is_finite() {
        return None;
    }
    Some(time.max(0.0))
}

#[cfg(test)]
mod tests {
    use super::*;

    const SIGMA: f64 = 1.0;

    #[test]
    fn head_on() {
        // Centres 3 apart closing at 2: touch after (3 - 1) / 2 = 1.
        let r = Vec3::new(3.0, 0.0, 0.0);
        let v = Vec3::new(-2.0, 0.0, 0.0);
        assert_eq!(pair_touch_time(&r, &v, SIGMA), Some(1.0));
    }

    #[test]
    fn oblique_hit_at_known_time() {
        // r = (4, 0.6, 0), v = (-1, 0, 0): touch when x² + 0.36 = 1, x = 0.8,
        // after 3.2.
        let r = Vec3::new(4.0, 0.6, 0.0);
        let v = Vec3::new(-1.0, 0.0, 0.0);
        let t = pair_touch_time(&r, &v, SIGMA).unwrap();
        assert!((t - 3.2).abs() < 1e-15);
    }

    #[test]
    fn grazing_and_miss() {
        let v = Vec3::new(-1.0, 0.0, 0.0);
        // Impact parameter exactly σ: Δ = 0, the double root t = 4.
        let grazing = pair_touch_time(&Vec3::new(4.0, 1.0, 0.0), &v, SIGMA).unwrap();
        assert!((grazing - 4.0).abs() < 1e-15);
        // Impact parameter above σ: miss.
        assert_eq!(
            pair_touch_time(&Vec3::new(4.0, 1.0 + 1e-9, 0.0), &v, SIGMA),
            None
        );
    }

    #[test]
    fn receding_and_tangential() {
        let r = Vec3::new(3.0, 0.0, 0.0);
        assert_eq!(pair_touch_time(&r, &Vec3::new(1.0, 0.0, 0.0), SIGMA), None);
        assert_eq!(pair_touch_time(&r, &Vec3::new(0.0, 1.0, 0.0), SIGMA), None);
        assert_eq!(pair_touch_time(&r, &Vec3::zeros(), SIGMA), None);
    }

    #[test]
    fn overlapping_pairs() {
        let r = Vec3::new(0.9, 0.0, 0.0);
        // Approaching inside σ: resolve now.
        assert_eq!(
            pair_touch_time(&r, &Vec3::new(-1.0, 0.0, 0.0), SIGMA),
            Some(0.0)
        );
        // Receding inside σ: ignored.
        assert_eq!(pair_touch_time(&r, &Vec3::new(1.0, 0.0, 0.0), SIGMA), None);
        // Tangential inside σ (b = 0): ignored.
        assert_eq!(pair_touch_time(&r, &Vec3::new(0.0, 1.0, 0.0), SIGMA), None);
        // Exactly at σ approaching: now; receding: none.
        let touching = Vec3::new(1.0, 0.0, 0.0);
        assert_eq!(
            pair_touch_time(&touching, &Vec3::new(-1.0, 0.0, 0.0), SIGMA),
            Some(0.0)
        );
        assert_eq!(
            pair_touch_time(&touching, &Vec3::new(1.0, 0.0, 0.0), SIGMA),
            None
        );
    }

    #[test]
    fn bad_input_is_none() {
        let r = Vec3::new(3.0, 0.0, 0.0);
        let v = Vec3::new(-1.0, 0.0, 0.0);
        assert_eq!(pair_touch_time(&r, &v, 0.0), None);
        assert_eq!(pair_touch_time(&r, &v, f64::NAN), None);
        assert_eq!(
            pair_touch_time(&Vec3::new(f64::NAN, 0.0, 0.0), &v, SIGMA),
            None
        );
        assert_eq!(
            pair_touch_time(&r, &Vec3::new(f64::NEG_INFINITY, 0.0, 0.0), SIGMA),
            None
        );
        assert_eq!(
            separation_time(&r, &Vec3::new(f64::NAN, 0.0, 0.0), SIGMA),
            None
        );
    }

    #[test]
    fn separation_of_a_head_on_overlap() {
        // Centres 0.5 apart: receding at 1 they part after 0.5; approaching at
        // 1 they pass through and part at x = -1, after 1.5.
        let r = Vec3::new(0.5, 0.0, 0.0);
        assert_eq!(
            separation_time(&r, &Vec3::new(1.0, 0.0, 0.0), SIGMA),
            Some(0.5)
        );
        assert_eq!(
            separation_time(&r, &Vec3::new(-1.0, 0.0, 0.0), SIGMA),
            Some(1.5)
        );
    }

    #[test]
    fn separation_corner_cases() {
        let outside = Vec3::new(2.0, 0.0, 0.0);
        // Outside and receding: apart now.
        assert_eq!(
            separation_time(&outside, &Vec3::new(1.0, 0.0, 0.0), SIGMA),
            Some(0.0)
        );
        // Outside, missing: apart now.
        assert_eq!(
            separation_time(&outside, &Vec3::new(0.0, 1.0, 0.0), SIGMA),
            Some(0.0)
        );
        // Outside, heading through: the end of the future overlap, x = -1.
        assert_eq!(
            separation_time(&outside, &Vec3::new(-1.0, 0.0, 0.0), SIGMA),
            Some(3.0)
        );
        // Exactly touching, tangential: the double root 0.
        let touching = Vec3::new(1.0, 0.0, 0.0);
        assert_eq!(
            separation_time(&touching, &Vec3::new(0.0, 1.0, 0.0), SIGMA),
            Some(0.0)
        );
        // Overlapping without relative motion: never.
        assert_eq!(
            separation_time(&Vec3::new(0.5, 0.0, 0.0), &Vec3::zeros(), SIGMA),
            None
        );
        assert_eq!(separation_time(&outside, &Vec3::zeros(), SIGMA), Some(0.0));
    }

    #[test]
    fn swapping_the_pair_changes_nothing() {
        let r = Vec3::new(0.3, -2.1, 1.7);
        let v = Vec3::new(-0.2, 1.3, -0.9);
        assert_eq!(
            pair_touch_time(&r, &v, SIGMA).map(f64::to_bits),
            pair_touch_time(&-r, &-v, SIGMA).map(f64::to_bits)
        );
    }

    /// At the touch distance, approaching with a speed whose square
    /// overflows: the touch is now (the discriminant is ∞ · 0 = NaN, which
    /// must not matter), as `pair_touch_time` always said.
    #[test]
    fn touching_with_an_overflowing_speed_resolves_now() {
        let d = Vec3::new(1.0, 0.0, 0.0);
        for v in [
            Vec3::new(-1e155, 1e155, 0.0),
            Vec3::new(f64::NEG_INFINITY, 0.0, 0.0),
        ] {
            assert_eq!(pair_touch_time(&d, &v, 1.0), Some(0.0), "{v:?}");
        }
    }
}
