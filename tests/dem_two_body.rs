//! Two-body validation of the DEM integrator against the exact Hertz
//! solution (`hertz::ContactLaw::duration`, restitution 1): head-on and
//! oblique pair impacts, a sphere on a fixed wall, and a sphere hit by the
//! piston (outgoing 2 u_w − v in the lab frame).
//!
//! Each impact is run at several start phases φ (the contact starting at a
//! fraction φ of a step), since a fixed-step code's error depends on it; the
//! tests compare phase-averaged errors between step counts n = t_c / dt.
//! The measured tables for `notes/dem.md` come from the ignored test
//! `convergence_tables` (`cargo test --release --test dem_two_body -- --ignored --nocapture`).

use softgran::Vec3;
use softgran::engine::dem::{Dem, DemConfig};
use softgran::material::{Material, MaterialConstants};
use softgran::system::{Boundaries, PistonWall, System};

const PHASES: usize = 8;

fn constants() -> MaterialConstants {
    Material::default().constants()
}

/// What one impact produced.
#[derive(Debug, Clone, Copy)]
struct Impact {
    /// Fixed-step duration / exact − 1 (whole steps).
    step_duration_error: f64,
    /// Duration from interpolated crossings / exact − 1.
    crossing_duration_error: f64,
    /// Outgoing / incoming normal speed − 1.
    restitution_error: f64,
}

fn mean_abs(values: impl Iterator<Item = f64>) -> f64 {
    let v: Vec<f64> = values.map(f64::abs).collect();
    v.iter().sum::<f64>() / v.len() as f64
}

/// Time at which a linearly interpolated overlap crosses zero between two steps.
fn crossing(t0: f64, o0: f64, t1: f64, o1: f64) -> f64 {
    t0 + (t1 - t0) * o0 / (o0 - o1)
}

/// Exact contact duration [s] of two smooth Hertz spheres meeting at
/// relative speed `speed` [m/s] with impact parameter `b` [m]: twice the
/// time the radial motion μ ṙ²/2 + φ(r) + μ v² b² / (2 r²) = μ v²/2 spends
/// between r = 2R and its turning point (for b = 0 this is
/// `ContactLaw::duration`). For b > 0 it is *shorter* than the head-on
/// duration t_c(v_n) at the normal speed v_n = v sqrt(1 − b²/(2R)²): inside
/// the contact 1 − b²/r² < 1 − b²/(2R)², so the centrifugal term acts as an
/// extra repulsion growing with the overlap (see
/// `oblique_duration_is_shorter_than_at_the_normal_speed`).
/// Quadrature with r = r_min + (2R − r_min) s², which removes the
/// turning-point singularity; midpoint rule on 2·10^5 points.
fn exact_pair_duration(speed: f64, b: f64) -> f64 {
    let c = constants();
    let d = 2.0 * c.radius;
    let k = c.pair.stiffness;
    let mu = c.pair.reduced_mass;
    let rdot2 = |r: f64| {
        let overlap = (d - r).max(0.0);
        speed * speed * (1.0 - b * b / (r * r)) - 2.0 / mu * 0.4 * k * overlap.powf(2.5)
    };
    // Turning point by bisection between the centre distance of a head-on
    // peak overlap (rdot2 < 0) and 2R (rdot2 ≥ 0).
    let (mut lo, mut hi) = (d - 2.0 * c.pair.peak_overlap(speed), d);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if rdot2(mid) < 0.0 { lo = mid } else { hi = mid }
    }
    let r_min = hi;
    let span = d - r_min;
    let points = 200_000;
    let h = 1.0 / points as f64;
    let mut sum = 0.0;
    for i in 0..points {
        let s = (i as f64 + 0.5) * h;
        let r = r_min + span * s * s;
        sum += 2.0 * span * s / rdot2(r).sqrt() * h;
    }
    2.0 * sum
}

/// Pair impact at relative speed `speed` [m/s], impact parameter `offset`
/// (in diameters), time step dt [s], start phase `phase` ∈ [0, 1).
fn pair_impact(speed: f64, offset: f64, dt: f64, phase: f64) -> Impact {
    let c = constants();
    let d = 2.0 * c.radius;
    let exact = exact_pair_duration(speed, offset * d);
    let length = 12.0 * d;
    // Surface gap along x such that the touch falls `phase` into a step a few steps in.
    let b = offset * d;
    let touch_x = (d * d - b * b).sqrt();
    let gap = (3.0 + phase) * speed * dt;
    let centre = 0.5 * length;
    let x1 = centre - 0.5 * (touch_x + gap);
    let x2 = centre + 0.5 * (touch_x + gap);
    let system = System {
        constants: c,
        boundaries: Boundaries {
            lengths: [length; 3],
            periodic: [true; 3],
            piston: None,
        },
        positions: vec![
            Vec3::new(x1, centre - 0.5 * b, centre),
            Vec3::new(x2, centre + 0.5 * b, centre),
        ],
        velocities: vec![
            Vec3::new(0.5 * speed, 0.0, 0.0),
            Vec3::new(-0.5 * speed, 0.0, 0.0),
        ],
        time: 0.0,
    };
    let mut dem = Dem::new(system, DemConfig::new(dt, c.radius)).unwrap();
    let overlap = |dem: &Dem| {
        let s = dem.system();
        d - dem
            .boundaries()
            .minimum_image(s.positions[1] - s.positions[0])
            .norm()
    };
    let mut previous = (dem.time(), overlap(&dem));
    let mut start = None;
    let (contact, end) = loop {
        dem.step().unwrap();
        let now = (dem.time(), overlap(&dem));
        if previous.1 <= 0.0 && now.1 > 0.0 {
            start = Some(crossing(previous.0, previous.1, now.0, now.1));
        }
        if let Some(r) = dem.ended_contacts().first() {
            break (*r, crossing(previous.0, previous.1, now.0, now.1));
        }
        previous = now;
        assert!(dem.time() < 100.0 * exact, "no contact ended");
    };
    // Smooth spheres, central force: the relative speed after the contact
    // equals the one before (restitution 1).
    let s = dem.system();
    let rel = s.velocities[1] - s.velocities[0];
    Impact {
        step_duration_error: contact.duration / exact - 1.0,
        crossing_duration_error: (end - start.unwrap()) / exact - 1.0,
        restitution_error: rel.norm() / speed - 1.0,
    }
}

/// Phase-averaged |errors| of pair impacts with dt = t_c(v_ref)/n, v_ref =
/// 0.5 m/s. As in a real run, the impacts do not come at v_ref: impact k of
/// the set comes at v_ref (1 + 0.2 (k + ½)/PHASES), so that t_c/dt is not a
/// whole number, and at a start phase spread over the step.
fn pair_errors(offset: f64, n: f64) -> [f64; 3] {
    let v_ref = 0.5;
    let dt = constants().pair.duration(v_ref) / n;
    let impacts: Vec<Impact> = (0..PHASES)
        .map(|k| {
            let f = (k as f64 + 0.5) / PHASES as f64;
            // Phase decorrelated from the speed by a golden-ratio shift.
            let phase = (f * 0.618_034 * PHASES as f64).fract();
            pair_impact(v_ref * (1.0 + 0.2 * f), offset, dt, phase)
        })
        .collect();
    [
        mean_abs(impacts.iter().map(|i| i.step_duration_error)),
        mean_abs(impacts.iter().map(|i| i.crossing_duration_error)),
        mean_abs(impacts.iter().map(|i| i.restitution_error)),
    ]
}

/// A single sphere moving along z at `velocity` [m/s] towards a wall: the
/// upper fixed wall (velocity > 0) or the piston moving at `piston` [m/s].
/// Returns (|duration error| from whole steps, outgoing velocity error
/// relative to the expected 2 u_w − v).
fn wall_impact(velocity: f64, piston: Option<f64>, dt: f64, phase: f64) -> (f64, f64) {
    let c = constants();
    let d = 2.0 * c.radius;
    let length = 40.0 * d;
    let u = piston.unwrap_or(0.0);
    let approach = if piston.is_some() {
        u - velocity
    } else {
        velocity
    };
    let exact = c.wall.duration(approach);
    let gap = (3.0 + phase) * approach * dt;
    let z = if piston.is_some() {
        c.radius + gap
    } else {
        length - c.radius - gap
    };
    let system = System {
        constants: c,
        boundaries: Boundaries {
            lengths: [6.0 * d, 6.0 * d, length],
            periodic: [true, true, false],
            piston: piston.map(|speed| PistonWall { axis: 2, speed }),
        },
        positions: vec![
            Vec3::new(1.0 * d, 1.0 * d, z),
            // A spectator far from everything (the engine needs N ≥ 1; two keeps it honest).
            Vec3::new(4.0 * d, 4.0 * d, 0.5 * length),
        ],
        velocities: vec![Vec3::new(0.0, 0.0, velocity), Vec3::zeros()],
        time: 0.0,
    };
    let mut dem = Dem::new(system, DemConfig::new(dt, c.radius)).unwrap();
    let contact = loop {
        dem.step().unwrap();
        if let Some(r) = dem.ended_contacts().first() {
            break *r;
        }
        assert!(dem.time() < 100.0 * exact, "no wall contact ended");
    };
    let v_out = dem.system().velocities[0][2];
    let expected = 2.0 * u - velocity;
    (
        (contact.duration / exact - 1.0).abs(),
        ((v_out - expected) / expected).abs(),
    )
}

/// Phase- and speed-spread |errors| as in [`pair_errors`]: dt = t_c(v_ref)/n
/// with v_ref the approach speed of `velocity`, impacts at approach speeds
/// v_ref (1 + 0.2 (k + ½)/PHASES).
fn wall_errors(velocity: f64, piston: Option<f64>, n: f64) -> [f64; 2] {
    let u = piston.unwrap_or(0.0);
    let v_ref = if piston.is_some() {
        u - velocity
    } else {
        velocity
    };
    let dt = constants().wall.duration(v_ref) / n;
    let runs: Vec<(f64, f64)> = (0..PHASES)
        .map(|k| {
            let f = (k as f64 + 0.5) / PHASES as f64;
            let phase = (f * 0.618_034 * PHASES as f64).fract();
            let approach = v_ref * (1.0 + 0.2 * f);
            let v = if piston.is_some() {
                u - approach
            } else {
                approach
            };
            wall_impact(v, piston, dt, phase)
        })
        .collect();
    [
        mean_abs(runs.iter().map(|r| r.0)),
        mean_abs(runs.iter().map(|r| r.1)),
    ]
}

/// log(e(n1)/e(n2)) / log(n2/n1).
fn order(e1: f64, e2: f64, n1: f64, n2: f64) -> f64 {
    (e1 / e2).ln() / (n2 / n1).ln()
}

#[test]
fn head_on_impact_converges_to_the_exact_solution() {
    let coarse = pair_errors(0.0, 25.0);
    let fine = pair_errors(0.0, 100.0);
    // Whole-step duration: first order (random start phase).
    let p_step = order(coarse[0], fine[0], 25.0, 100.0);
    assert!((0.7..1.5).contains(&p_step), "step duration order {p_step}");
    // Trajectory (interpolated crossings) and restitution: second order.
    let p_cross = order(coarse[1], fine[1], 25.0, 100.0);
    assert!(p_cross > 1.7, "crossing duration order {p_cross}");
    let p_e = order(coarse[2], fine[2], 25.0, 100.0);
    assert!(p_e > 1.7, "restitution order {p_e}: {coarse:?} {fine:?}");
    // Magnitudes at n = 50 within a factor of a few of the design figures
    // (duration 1.0e-3, |e − 1| 2.7e-5, DESIGN.md §3).
    let at50 = pair_errors(0.0, 50.0);
    assert!(at50[0] < 2e-2, "{at50:?}");
    assert!(at50[2] < 1e-4, "{at50:?}");
}

#[test]
fn oblique_impact_converges_to_the_exact_solution() {
    let coarse = pair_errors(0.6, 25.0);
    let fine = pair_errors(0.6, 100.0);
    let p_cross = order(coarse[1], fine[1], 25.0, 100.0);
    assert!(p_cross > 1.7, "crossing duration order {p_cross}");
    let p_e = order(coarse[2], fine[2], 25.0, 100.0);
    assert!(p_e > 1.7, "restitution order {p_e}: {coarse:?} {fine:?}");
}

/// Regression of a sign slip in `notes/dem.md` (which said "3.7e-3
/// longer"): the exact oblique duration is shorter than t_c(v_n). Reference
/// values from an independent integration of μ r̈ = k (2R − r)^{3/2} r̂ in
/// the plane (RK4 from the touch, t_c(v_n)/20000 per step, exit crossing
/// interpolated), which agrees with this quadrature to 1e-7; the 2 m/s
/// rows also match a third integration (−0.17 %, −0.79 %, −3.1 %).
#[test]
fn oblique_duration_is_shorter_than_at_the_normal_speed() {
    let c = constants();
    let d = 2.0 * c.radius;
    // (relative speed [m/s], b / R, exact / t_c(v_n) − 1 from the integration)
    for (speed, b_over_r, reference) in [
        (0.5, 1.2, -3.6920e-3),
        (2.0, 0.5, -1.7343e-3),
        (2.0, 1.0, -7.8625e-3),
        (2.0, 1.6, -3.0774e-2),
    ] {
        let b = b_over_r * c.radius;
        let normal = speed * (1.0 - b * b / (d * d)).sqrt();
        let ratio = exact_pair_duration(speed, b) / c.pair.duration(normal) - 1.0;
        assert!(
            (ratio - reference).abs() < 2e-6,
            "v = {speed}, b = {b_over_r} R: {ratio:e} vs {reference:e}"
        );
    }
}

#[test]
fn wall_impact_reflects_the_velocity() {
    let coarse = wall_errors(0.5, None, 25.0);
    let fine = wall_errors(0.5, None, 100.0);
    let p_v = order(coarse[1], fine[1], 25.0, 100.0);
    assert!(
        p_v > 1.7,
        "wall restitution order {p_v}: {coarse:?} {fine:?}"
    );
    assert!(fine[0] < 2e-2, "{fine:?}");
}

#[test]
fn piston_impact_leaves_at_twice_the_piston_speed() {
    // Particle at rest hit by the piston, and one moving towards it.
    for v in [0.0, -0.3] {
        let coarse = wall_errors(v, Some(2.5), 25.0);
        let fine = wall_errors(v, Some(2.5), 100.0);
        let p_v = order(coarse[1], fine[1], 25.0, 100.0);
        assert!(
            p_v > 1.7,
            "piston order {p_v} (v = {v}): {coarse:?} {fine:?}"
        );
        assert!(fine[1] < 1e-4, "{fine:?}");
    }
}

/// The convergence tables of `notes/dem.md`.
#[test]
#[ignore = "prints tables; run with --ignored --nocapture"]
fn convergence_tables() {
    let ns = [10.0, 20.0, 50.0, 100.0, 200.0, 500.0, 1000.0];
    for (name, offset) in [("head-on", 0.0), ("oblique b = 0.6 d", 0.6)] {
        println!("\n{name} pair impact, v = 0.5 m/s, mean |error| over {PHASES} start phases");
        println!("| n | duration (whole steps) | duration (crossings) | abs(e - 1) |");
        println!("|---|---|---|---|");
        for &n in &ns {
            let e = pair_errors(offset, n);
            println!("| {n} | {:.3e} | {:.3e} | {:.3e} |", e[0], e[1], e[2]);
        }
    }
    for (name, v, piston) in [
        ("fixed wall, v = 0.5 m/s", 0.5, None),
        ("piston u_w = 2.5 m/s, particle at rest", 0.0, Some(2.5)),
        ("piston u_w = 2.5 m/s, v = -0.3 m/s", -0.3, Some(2.5)),
    ] {
        println!("\n{name}, mean |error| over {PHASES} start phases");
        println!("| n | duration (whole steps) | outgoing velocity vs 2u_w - v |");
        println!("|---|---|---|");
        for &n in &ns {
            let e = wall_errors(v, piston, n);
            println!("| {n} | {:.3e} | {:.3e} |", e[0], e[1]);
        }
    }
}
