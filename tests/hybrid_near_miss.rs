//! Near-miss tables (`EventEngine::set_near_misses`): a cluster member's
//! drift skips the neighbours that provably stay apart until the drift's
//! end, by the engine's bound on every particle's speed. They only skip
//! predictions that cannot find anything, so the trajectory with and
//! without them is the same bit for bit; and the speed bound is never
//! below a speed the engine has written, planned or taken exactly
//! (`EventEngine::set_audit`).

mod common_hybrid;

use common_hybrid::SameRun;
use softgran::engine::{ContactModel, EventEngine};

/// What a run exposes, for comparing two runs.
struct Outcome {
    same: SameRun,
    skipped: u64,
    checks: u64,
    /// The speed bound at the start and at the end [m/s].
    bound: (f64, f64),
}

/// A run in pieces (with a temperature rescale and a stretch of
/// `run_pair_touches`, whose re-basing is checked after every event), the
/// speed bound checked against every velocity at each piece's end.
fn run(text: &str, near_misses: bool, case: &Case) -> Outcome {
    let Case {
        exact,
        quiet,
        substeps,
        free_times,
        ..
    } = *case;
    let (d, system) = common_hybrid::scene_state(text);
    let mut engine: EventEngine =
        EventEngine::new(system, ContactModel::Hybrid { substeps }).unwrap();
    engine.set_near_misses(near_misses);
    engine.set_exact_pairs(exact).unwrap();
    engine.set_quiet_pairs(quiet);
    // Every skip, every stored speed, every quiet sub-step and every exact
    // orbit checked against the bound as the run goes.
    engine.set_audit(true);
    let first_bound = engine.speed_bound();
    let t_f = d.mean_free_time;
    let mut records = Vec::new();
    let pieces = 40;
    let check_bound = |engine: &EventEngine| {
        let s = engine.snapshot();
        let fastest = s.velocities.iter().map(|v| v.norm()).fold(0.0, f64::max);
        assert!(
            engine.speed_bound() >= fastest,
            "speed bound {} below a speed {fastest}",
            engine.speed_bound()
        );
    };
    for k in 1..=pieces {
        engine
            .run_until(free_times * t_f * k as f64 / pieces as f64)
            .unwrap();
        records.extend(engine.take_records());
        check_bound(&engine);
        if k == pieces / 2 {
            let t = engine.snapshot().temperature();
            engine.rescale_temperature(1.02 * t).unwrap();
            check_bound(&engine);
        }
    }
    engine.run_pair_touches(engine.len() as u64).unwrap();
    records.extend(engine.take_records());
    check_bound(&engine);
    let stats = engine.statistics();
    Outcome {
        same: SameRun::of(&engine, records),
        skipped: stats.pair_checks_skipped,
        checks: stats.pair_checks,
        bound: (first_bound, engine.speed_bound()),
    }
}

/// A scene and how to run it.
struct Case {
    text: String,
    exact: bool,
    quiet: bool,
    substeps: u32,
    free_times: f64,
}

/// Soft, dense gases (large clusters stepped drift by drift, where the
/// tables pay), with resolved and with exact binary contacts, a walled
/// box and a piston: the same bits, records and counts with and without
/// the tables, and the tables do skip most of the pair checks they see.
#[test]
fn near_misses_change_nothing_but_the_cost() {
    let periodic = |n: usize, nu: f64, t_star: f64, seed: u64| {
        format!(
            "version = 1\n[box]\nn_particles = {n}\nvolume_fraction = {nu}\n[initial]\ntemperature_star = {t_star}\nseed = {seed}"
        )
    };
    let walled = "version = 1\n[box]\nn_particles = 500\nvolume_fraction = 0.3\nboundary = [\"walls\", \"periodic\", \"walls\"]\n[initial]\ntemperature_star = 1e-4\nseed = 9".to_string();
    let piston = "version = 1\n[material]\nradius = 0.5e-3\ndensity = 2500.0\nyoungs_modulus = 1.0e9\npoisson_ratio = 0.3\n[box]\nn_particles = 300\nlengths = [0.006, 0.006, 0.060]\nboundary = [\"periodic\", \"periodic\", \"walls\"]\n[piston]\naxis = \"z\"\nspeed = 0.05\n[initial]\ntemperature_star = 1e-4\nseed = 3".to_string();
    // A strong shock: the piston keeps making particles faster than any
    // before them, so the bound keeps rising during the run (through the
    // quiet-window notes of the wall contacts, mostly; no exact orbit was
    // seen to set a new maximum in it).
    let shock = piston
        .replace("speed = 0.05", "speed = 0.5")
        .replace("temperature_star = 1e-4", "temperature_star = 1e-6");
    let case = |text: &str, exact, quiet, substeps, free_times| Case {
        text: text.to_string(),
        exact,
        quiet,
        substeps,
        free_times,
    };
    let cases = [
        case(&periodic(600, 0.3, 1e-4, 5), false, true, 20, 4.0),
        case(&periodic(600, 0.35, 1e-3, 6), false, true, 10, 3.0),
        case(&periodic(600, 0.3, 1e-6, 7), true, true, 30, 6.0),
        case(&periodic(600, 0.2, 1e-5, 8), true, true, 50, 6.0),
        // Without quiet windows every contact is kicked drift by drift, and
        // its kicks alone raise the bound when a collision makes a particle
        // faster than any before it.
        case(&periodic(600, 0.2, 1e-5, 10), false, false, 20, 6.0),
        case(&walled, false, true, 20, 4.0),
        case(&piston, true, true, 20, 4.0),
        case(&shock, true, true, 20, 4.0),
    ];
    for c in &cases {
        let what = format!(
            "{} (exact {}, quiet {}, n_sub {})",
            c.text, c.exact, c.quiet, c.substeps
        );
        let with = run(&c.text, true, c);
        let without = run(&c.text, false, c);
        with.same.assert_same(&without.same, 300, &what);
        assert_eq!(without.skipped, 0, "{what}");
        // Every pair a drift visits is either checked or skipped, and the
        // two runs visit the same pairs.
        assert_eq!(with.checks + with.skipped, without.checks, "{what}");
        eprintln!(
            "{what}: {} of {} pair checks skipped; speed bound {:.4} -> {:.4} m/s",
            with.skipped, without.checks, with.bound.0, with.bound.1
        );
        assert!(
            with.skipped > without.checks / 10,
            "{what}: only {} of {} pair checks skipped",
            with.skipped,
            without.checks
        );
    }
}

/// Along an exact contact's orbit a member moves no faster than at the
/// touch or at the end (its squared speed |V|² ∓ V·u + |u|²/4 is largest
/// at an end of the orbit for every impact parameter and every direction
/// of the centre-of-mass velocity V tried here, to round-off). So the
/// engine's note of |V| + |v₁₂|/2 for an exact window is a second cover of
/// what the notes of the written velocities already hold, which is why no
/// scene of the test above can catch its absence.
#[test]
fn an_exact_orbit_is_fastest_at_its_ends() {
    let c = common_hybrid::constants();
    let sigma = 2.0 * c.radius;
    let scatterer = softgran::scatter::Scatterer::new(c.pair, sigma);
    let mut worst = 0.0f64;
    let mut orbits = 0;
    for speed in [0.05, 1.0, 5.0] {
        for kb in 0..20 {
            let b = f64::from(kb) / 20.0;
            // r_b − r_a at the touch, and v_b − v_a approaching along −x.
            let d = softgran::Vec3::new((1.0f64 - b * b).sqrt(), b, 0.0) * sigma;
            let v = softgran::Vec3::new(-speed, 0.0, 0.0);
            let Some((orbit, _, v1)) = scatterer.collide(&d, &v) else {
                continue;
            };
            orbits += 1;
            for ka in 0..24 {
                let angle = f64::from(ka) * std::f64::consts::PI / 12.0;
                for scale in [0.5, 1.0, 2.0] {
                    let centre =
                        softgran::Vec3::new(angle.cos(), angle.sin(), 0.0) * (scale * speed);
                    let fastest = |u: &softgran::Vec3| {
                        (centre - u * 0.5).norm().max((centre + u * 0.5).norm())
                    };
                    let ends = fastest(&v).max(fastest(&v1));
                    for k in 1..100 {
                        let elapsed = orbit.duration * f64::from(k) / 100.0;
                        let point = scatterer.state_at(&orbit, &d, &v, elapsed);
                        worst = worst.max(fastest(&point.velocity) / ends - 1.0);
                    }
                }
            }
        }
    }
    assert!(orbits >= 50, "{orbits} orbits");
    assert!(
        worst <= 1e-12,
        "a member is faster inside its orbit by {worst:e}"
    );
}
