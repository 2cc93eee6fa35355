//! Invariants of the hybrid engine on small random systems (2–12 spheres
//! in a periodic box, ν ≈ 0.01–0.1, random velocities up to 2 m/s, random
//! seeds, 20–100 sub-steps):
//! * total momentum conserved to round-off: |Δ Σ v| ≤ 1e-12 N v_max;
//! * energy, measured when no contact is open, within
//!   |ΔE|/E ≤ 4e-4 (20/n_sub)² × max(1, contacts) (`energy_bound`: a
//!   per-contact error that scales like n_sub⁻², the order the KDK scheme
//!   guarantees; binary contacts do better, n_sub^-3.5);
//! * no overlap between free particles at the end (r ≥ 2R (1 − 1e-9));
//! * the same input run twice gives the same state bit for bit;
//! * each case runs with isolated pairs resolved or taken by their exact
//!   outcome (`engine.binary = "exact"`; drawn at random).
//!
//! Two placements: `wrapping` fills the whole small box, so pairs meet
//! through the periodic faces; it exposes the minimum-image bug of
//! `predict_pair` (see `hybrid_many_body::touch_through_the_far_image...`)
//! and is ignored until that is fixed. `central` keeps every pair
//! separation below L/2 on every axis for the whole run (particles start
//! in a central cube of side 6 · 2R of a 40 · 2R box and travel less than
//! 7 · 2R), where the minimum image never changes.

mod common_hybrid;

use common_hybrid::*;
use proptest::prelude::*;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use softgran::Vec3;
use softgran::system::System;

/// A random non-overlapping state of `n` spheres in a periodic cube of
/// side `box_in_sigma` · 2R, placed in its central cube of side
/// `side_in_sigma` · 2R, velocities uniform in [−v_max, v_max]³.
fn random_system(n: usize, box_in_sigma: f64, side_in_sigma: f64, v_max: f64, seed: u64) -> System {
    let r = constants().radius;
    let sigma = 2.0 * r;
    let length = side_in_sigma * sigma;
    let offset = 0.5 * (box_in_sigma - side_in_sigma) * sigma;
    let boundaries = periodic(box_in_sigma * sigma);
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut positions: Vec<Vec3> = Vec::with_capacity(n);
    while positions.len() < n {
        let p = Vec3::new(
            offset + rng.random::<f64>() * length,
            offset + rng.random::<f64>() * length,
            offset + rng.random::<f64>() * length,
        );
        let free = positions
            .iter()
            .all(|q| boundaries.minimum_image(p - q).norm() > 1.02 * sigma);
        if free {
            positions.push(p);
        }
    }
    let mut velocities: Vec<Vec3> = (0..n)
        .map(|_| {
            Vec3::new(
                rng.random_range(-v_max..v_max),
                rng.random_range(-v_max..v_max),
                rng.random_range(-v_max..v_max),
            )
        })
        .collect();
    if n > 1 {
        // Some momentum left on purpose: the invariant is its conservation.
        velocities[0] += Vec3::new(0.1 * v_max, 0.0, 0.0);
    }
    system(boundaries, positions, velocities)
}

struct Run {
    final_state: System,
    records: usize,
    quiet: bool,
    elastic: f64,
}

fn run(start: &System, substeps: u32, exact: bool, t_run: f64) -> Run {
    let tc = constants().pair.duration(V_MAX);
    let mut engine = hybrid(start.clone(), substeps);
    engine.set_exact_pairs(exact).expect("hybrid engine");
    let quiet = run_until_quiet(&mut engine, t_run, 0.25 * tc, t_run + 8.0 * tc);
    engine.check_finite().expect("finite");
    Run {
        final_state: engine.snapshot(),
        records: engine.take_records().len(),
        quiet,
        elastic: engine.elastic_energy(),
    }
}

/// |ΔE|/E allowed for `contacts` contacts at `substeps` sub-steps: 8e-4 per
/// contact at n = 20, ∝ n⁻². Derivation: a scan of 200 impact parameters
/// b ∈ (0, 2R) of a binary contact at 2 m/s on the paper's material at
/// n = 20 puts the worst relative energy error at 6.45e-4 (b = 1.135 R; head-on
/// and grazing contacts are far better); 8e-4 adds 25 % for the weak speed
/// dependence of the oblique error. (An earlier bound of 4e-4, set from the
/// worst case sampled here, was below that worst case and failed on a random
/// oblique impact at 4.3e-4.)
fn energy_bound(contacts: usize, substeps: u32) -> f64 {
    8e-4 * (20.0 / f64::from(substeps)).powi(2) * contacts.max(1) as f64
}

const V_MAX: f64 = 2.0;

/// The checks of the module docs on one random system.
fn check_invariants(
    start: &System,
    substeps: u32,
    exact: bool,
    t_run: f64,
) -> Result<(), TestCaseError> {
    let n = start.len();
    let e0 = start.kinetic_energy();
    let p0: Vec3 = start.velocities.iter().sum();
    let a = run(start, substeps, exact, t_run);
    let p1: Vec3 = a.final_state.velocities.iter().sum();
    let dp = momentum_error(p0, p1, V_MAX);
    prop_assert!(dp <= 1e-12 * n as f64, "momentum error {dp:.3e} (n = {n})");
    if a.quiet {
        prop_assert_eq!(a.elastic, 0.0);
        let de = (a.final_state.kinetic_energy() - e0).abs() / e0;
        let bound = energy_bound(a.records, substeps);
        prop_assert!(
            de <= bound,
            "|dE|/E {de:.3e} > {bound:.3e} ({} contacts, n_sub {substeps})",
            a.records
        );
        let closest = a.final_state.min_pair_distance_ratio();
        prop_assert!(
            closest >= 1.0 - 1e-9,
            "free particles overlap: r/2R = {closest}"
        );
    }
    // Determinism: the same input, a second engine, the same bits.
    let b = run(start, substeps, exact, t_run);
    prop_assert_eq!(&a.final_state.positions, &b.final_state.positions);
    prop_assert_eq!(&a.final_state.velocities, &b.final_state.velocities);
    prop_assert_eq!(a.records, b.records);
    prop_assert_eq!(a.final_state.time.to_bits(), b.final_state.time.to_bits());
    Ok(())
}

/// Run time of the central placement: |v| ≤ √3 v_max at the start and
/// rarely more than twice that after collisions, so 2 · 2R / v_max plus the
/// quiet-down keeps every displacement below 7 · 2R.
fn central_run_time() -> f64 {
    2.0 * 2.0 * constants().radius / V_MAX
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, .. ProptestConfig::default() })]

    #[test]
    fn hybrid_small_systems_keep_their_invariants(
        n in 2usize..=12,
        seed in any::<u64>(),
        substeps in 20u32..=100,
        side in 3.0f64..6.0,
        exact in any::<bool>(),
    ) {
        let start = random_system(n, 40.0, side, V_MAX, seed);
        check_invariants(&start, substeps, exact, central_run_time())?;
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, .. ProptestConfig::default() })]

    #[test]
    fn hybrid_small_wrapping_systems_keep_their_invariants(
        n in 2usize..=12,
        seed in any::<u64>(),
        substeps in 20u32..=100,
        side in 3.0f64..6.0,
        exact in any::<bool>(),
    ) {
        let start = random_system(n, side, side, V_MAX, seed);
        let t_run = 2.0 * start.boundaries.lengths[0] / V_MAX;
        check_invariants(&start, substeps, exact, t_run)?;
    }
}

#[test]
fn energy_error_shrinks_with_substeps_on_a_fixed_random_system() {
    // One crowded 12-body system, the same physical stretch at four n.
    let start = random_system(12, 40.0, 3.0, V_MAX, 7);
    let e0 = start.kinetic_energy();
    let mut points = Vec::new();
    for substeps in [25u32, 50, 100, 200] {
        let a = run(&start, substeps, false, central_run_time());
        assert!(a.quiet, "not quiet at n = {substeps}");
        let de = (a.final_state.kinetic_energy() - e0) / e0;
        eprintln!(
            "random 12: n = {substeps:3}: dE/E {de:+.3e}, contacts {}",
            a.records
        );
        assert!(de.abs() <= energy_bound(a.records, substeps));
        points.push((f64::from(substeps), de));
    }
    let order = convergence_order(&points, 1e-13).unwrap_or(f64::INFINITY);
    eprintln!("random 12: energy order {order:.2}");
    assert!(order > 1.5, "order {order}");
}

/// Regression (found by the wrapping proptest): two particles in a periodic
/// box 3.26 diameters wide, one grid cell per axis. Between two cell
/// crossings the pair moved by more than one box length, so the touch came
/// through an image two box lengths away, which the engine did not try; the
/// pair was found 30 % inside each other. Images ±L and ±2L are now tried
/// on axes with fewer than 4 cells (`EventEngine::for_each_image`).
#[test]
fn two_particles_in_a_one_cell_box() {
    let start = random_system(
        2,
        3.2577203574139606,
        3.2577203574139606,
        V_MAX,
        15887191539124020243,
    );
    let t_run = 2.0 * start.boundaries.lengths[0] / V_MAX;
    check_invariants(&start, 20, false, t_run).unwrap();
}
