//! Invariants of the exact predictions (exact small cases are unit tests
//! beside each query in `src/event/predict/`).
//!
//! * a returned touch time lands on the touch distance to ~1e-12 relative,
//!   while approaching, and no earlier touch exists (checked on a fine
//!   grid); a `None` means the pair never comes within the touch distance;
//! * after an elastic collision resolved at the predicted time, the pair is
//!   not found touching again (the repeated-event trap of EDMD);
//! * the separation time is the later root, receding, with the pair inside
//!   the touch distance until then and outside afterwards;
//! * swapping the two particles (r, v) → (−r, −v), or mirroring a wall,
//!   changes no bit of the answer.

use proptest::prelude::*;
use softgran::Vec3;
use softgran::event::Side;
use softgran::event::predict::{
    cell_exit, minimum_image, pair_touch_time, piston_touch_time, separation_time, wall_touch_time,
};

const SIGMA: f64 = 1.0;
const RELATIVE: f64 = 1e-12;
const GRID: usize = 2000;

fn vector(range: f64) -> impl Strategy<Value = Vec3> {
    (-range..range, -range..range, -range..range).prop_map(|(x, y, z)| Vec3::new(x, y, z))
}

fn distance_at(r: &Vec3, v: &Vec3, time: f64) -> f64 {
    (r + v * time).norm()
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(2000))]

    #[test]
    fn touch_time_is_the_first_root(r in vector(5.0), v in vector(3.0)) {
        let gap = r.norm_squared() - SIGMA * SIGMA;
        let approach = r.dot(&v);
        match pair_touch_time(&r, &v, SIGMA) {
            Some(time) if gap <= 0.0 => {
                prop_assert_eq!(time, 0.0);
                prop_assert!(approach < 0.0);
            }
            Some(time) => {
                prop_assert!(time > 0.0);
                let at = r + v * time;
                prop_assert!((at.norm() - SIGMA).abs() <= RELATIVE * SIGMA, "{}", at.norm() - SIGMA);
                prop_assert!(at.dot(&v) <= RELATIVE * at.norm() * v.norm());
                for k in 0..GRID {
                    let s = time * k as f64 / GRID as f64;
                    prop_assert!(distance_at(&r, &v, s) >= SIGMA * (1.0 - RELATIVE));
                }
            }
            None if gap > 0.0 => {
                // Never within σ: the closest approach for t >= 0 stays out.
                let closest = if approach < 0.0 { -approach / v.norm_squared() } else { 0.0 };
                prop_assert!(distance_at(&r, &v, closest) >= SIGMA * (1.0 - RELATIVE));
            }
            None => prop_assert!(approach >= 0.0, "an approaching overlap must be resolved"),
        }
    }

    #[test]
    fn near_grazing_hits_and_misses(
        distance in 1.5f64..8.0,
        excess in 1e-10f64..1e-4,
        hits in any::<bool>(),
        speed in 0.01f64..10.0,
    ) {
        // Impact parameter σ (1 ∓ excess): the quadratic's discriminant is
        // u² (σ² − p²), a difference of nearly equal terms.
        let parameter = SIGMA * if hits { 1.0 - excess } else { 1.0 + excess };
        let r = Vec3::new(distance, parameter, 0.0);
        let v = Vec3::new(-speed, 0.0, 0.0);
        match pair_touch_time(&r, &v, SIGMA) {
            Some(time) => {
                prop_assert!(hits);
                prop_assert!((distance_at(&r, &v, time) - SIGMA).abs() <= RELATIVE * SIGMA);
            }
            None => prop_assert!(!hits),
        }
    }

    #[test]
    fn swapping_the_pair_changes_no_bit(r in vector(5.0), v in vector(3.0), sigma in 0.1f64..3.0) {
        prop_assert_eq!(
            pair_touch_time(&r, &v, sigma).map(f64::to_bits),
            pair_touch_time(&-r, &-v, sigma).map(f64::to_bits)
        );
        prop_assert_eq!(
            separation_time(&r, &v, sigma).map(f64::to_bits),
            separation_time(&-r, &-v, sigma).map(f64::to_bits)
        );
    }

    #[test]
    fn no_repeated_touch_after_a_collision(r in vector(5.0), v in vector(3.0)) {
        let Some(time) = pair_touch_time(&r, &v, SIGMA) else { return Ok(()) };
        let at = r + v * time;
        let normal = at / at.norm();
        let normal_speed = v.dot(&normal);
        // Grazing impacts (normal speed ~ round-off) are the engine's
        // bounded-retry business, not the predictor's.
        prop_assume!(normal_speed < -1e-6 * v.norm());
        let after = v - normal * (2.0 * normal_speed);
        prop_assert_eq!(pair_touch_time(&at, &after, SIGMA), None);
    }

    #[test]
    fn separation_is_the_later_root(
        direction in vector(1.0),
        depth in 0.001f64..0.999,
        v in vector(3.0),
    ) {
        prop_assume!(direction.norm() > 1e-3 && v.norm() > 1e-3);
        let r = direction / direction.norm() * (SIGMA * depth);
        let time = separation_time(&r, &v, SIGMA).expect("a moving overlap separates");
        prop_assert!(time > 0.0);
        let at = r + v * time;
        prop_assert!((at.norm() - SIGMA).abs() <= RELATIVE * SIGMA, "{}", at.norm() - SIGMA);
        prop_assert!(at.dot(&v) >= -RELATIVE * at.norm() * v.norm(), "receding at the root");
        for k in 0..GRID {
            let s = time * k as f64 / GRID as f64;
            prop_assert!(distance_at(&r, &v, s) <= SIGMA * (1.0 + RELATIVE));
            let later = time + 4.0 * SIGMA / v.norm() * (k + 1) as f64 / GRID as f64;
            prop_assert!(distance_at(&r, &v, later) >= SIGMA * (1.0 - RELATIVE));
        }
    }

    #[test]
    fn wall_touch_lands_on_the_touch_distance(
        x in -10.0f64..10.0,
        v in -3.0f64..3.0,
        wall in -10.0f64..10.0,
        radius in 0.1f64..2.0,
    ) {
        let side = if x < wall { Side::Low } else { Side::High };
        let sign = side.sign();
        let gap = sign * (x - wall) - radius;
        match wall_touch_time(x, v, wall, side, radius) {
            Some(time) => {
                prop_assert!(sign * v < 0.0);
                if gap > 0.0 {
                    let distance = sign * (x + v * time - wall);
                    prop_assert!((distance - radius).abs() <= 1e-14 * (x.abs() + wall.abs() + radius));
                } else {
                    prop_assert_eq!(time, 0.0);
                }
            }
            None => prop_assert!(sign * v >= 0.0),
        }
        // Mirror image: the same wall seen from the other side.
        prop_assert_eq!(
            wall_touch_time(x, v, wall, side, radius).map(f64::to_bits),
            wall_touch_time(-x, -v, -wall, if side == Side::Low { Side::High } else { Side::Low }, radius)
                .map(f64::to_bits)
        );
    }

    #[test]
    fn piston_touch_meets_the_moving_plane(
        x in 0.0f64..10.0,
        v in -3.0f64..3.0,
        piston in -5.0f64..0.0,
        speed in -3.0f64..3.0,
    ) {
        let radius = 0.5;
        match piston_touch_time(x, v, piston, speed, Side::High, radius) {
            Some(time) => {
                prop_assert!(v < speed);
                let distance = (x + v * time) - (piston + speed * time);
                if x - piston > radius {
                    // Lab-frame positions grow as |v| t; so does their round-off.
                    let scale = 1.0 + x.abs() + piston.abs() + (v.abs() + speed.abs()) * time;
                    prop_assert!((distance - radius).abs() <= 1e-14 * scale);
                }
            }
            None => prop_assert!(v >= speed),
        }
    }

    #[test]
    fn cell_exit_is_on_the_face_ahead(p in vector(1.0), v in vector(3.0)) {
        let (lower, upper) = (Vec3::new(-1.0, -1.0, -1.0), Vec3::new(1.0, 1.0, 1.0));
        let Some(exit) = cell_exit(&p, &v, &lower, &upper) else {
            prop_assert!(v == Vec3::zeros());
            return Ok(());
        };
        let axis = exit.axis as usize;
        let face = if exit.side == Side::High { upper[axis] } else { lower[axis] };
        prop_assert_eq!(exit.side == Side::High, v[axis] > 0.0);
        let at = p + v * exit.time;
        prop_assert!((at[axis] - face).abs() <= 1e-14 * 4.0);
        for other in 0..3 {
            prop_assert!(at[other] >= lower[other] - 1e-14 && at[other] <= upper[other] + 1e-14);
        }
    }

    #[test]
    fn minimum_image_is_nearest_and_odd(d in vector(30.0), lengths in vector(10.0)) {
        let lengths = lengths.map(f64::abs).add_scalar(0.5);
        let periodic = [true, false, true];
        let image = minimum_image(&d, &lengths, periodic);
        prop_assert_eq!(image, -minimum_image(&-d, &lengths, periodic));
        for axis in 0..3 {
            if periodic[axis] {
                prop_assert!(image[axis].abs() <= 0.5 * lengths[axis] * (1.0 + 1e-15));
                let shifts = (d[axis] - image[axis]) / lengths[axis];
                prop_assert!((shifts - shifts.round()).abs() < 1e-9);
            } else {
                prop_assert_eq!(image[axis], d[axis]);
            }
        }
    }
}

#[test]
fn periodic_image_pair_touches_across_the_boundary() {
    // Box 10, particles at x = 0.5 and 9.5: 1 apart through the boundary,
    // closing at 1 across it: touch after (1 - 0.6) / 1 with σ = 0.6.
    let lengths = Vec3::new(10.0, 10.0, 10.0);
    let separation = minimum_image(
        &(Vec3::new(9.5, 5.0, 5.0) - Vec3::new(0.5, 5.0, 5.0)),
        &lengths,
        [true; 3],
    );
    assert_eq!(separation, Vec3::new(-1.0, 0.0, 0.0));
    let relative_velocity = Vec3::new(1.0, 0.0, 0.0);
    let time = pair_touch_time(&separation, &relative_velocity, 0.6).unwrap();
    assert!((time - 0.4).abs() < 1e-15);
}
