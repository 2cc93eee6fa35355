//! Regression: a touch missed behind a quiet pair left over by a split.
//!
//! Root cause: `cluster::try_quiet` bounded how far a member of a quiet
//! pair can stray from its current line by its contact's *impact* speed
//! v_n (margin = 1.05 k v_n (W − t)). That bound holds only for a contact
//! that has been isolated since its touch. A pair left over when a cluster
//! splits can hold a contact opened very slowly (tiny v_n, long window W)
//! and then compressed by a third body that has since left: the pair
//! rebounds at a speed set by the elastic energy it holds, not by v_n, so
//! the margin was orders of magnitude too small, the pair went quiet, and a
//! bystander whose line passed just outside 2R + margin of a member's line
//! was touched by the member's true path without any event (an unseen
//! overlap; in the dense piston-driven shock it later surfaced as "pair i-j
//! touched at distance 0.999·2R / 0.915·2R"). Fix: the margin uses the
//! larger of v_n and the contact's current normal-energy speed
//! sqrt(w² + 2U(δ)/μ), which bounds the rest of an isolated contact.
//!
//! The scene (default material, E = 10 MPa, R = 0.5 mm), all moving at
//! 5 m/s along y except D, at rest:
//! - A at rest in x, B touching it at 1e-5 m/s (v_n = 1e-5 m/s: W ≈ 1.3 ms);
//! - C hits B at 1 m/s, compresses B into A and leaves (t ≈ 1.57e-4 s): the
//!   split leaves {A, B} with a deep overlap and v_n = 1e-5 m/s;
//! - D is placed so that A's straight line at that instant passes D at
//!   2R + 1.5 µm (closest 33 µs later), while A's true path, pushed by B,
//!   comes about 2 µm inside 2R (the line and D were computed from a run
//!   without D: A's line at t = 1.577e-4 s is (9.980316, 10.7885) mm +
//!   (−0.77154, 5) m/s · τ).
//!
//! Before the fix the pair went quiet with a margin of ~1e-8 m and A passed
//! through D (no A–D contact, D never moved, trajectories with and without
//! quiet pairs differed); now the A–D contact is found and quiet pairs
//! change nothing, as `tests/hybrid_quiet.rs` requires.

mod common_hybrid;

use common_hybrid::*;
use softgran::Vec3;
use softgran::observe::Partner;

const SIGMA: f64 = 1e-3;

/// Final state bits and contact records of the four-body scene.
fn run(quiet: bool) -> (Vec<u64>, Vec<softgran::engine::ContactRecord>, f64) {
    let a = Vec3::new(10e-3, 10e-3, 10e-3);
    let b = a + Vec3::new(SIGMA + 1e-11, 0.0, 0.0);
    let c = b + Vec3::new(SIGMA + 4e-5, 0.0, 0.0);
    let d = Vec3::new(0.008965069665878322, 0.010800767571562194, 10e-3);
    let velocities = vec![
        Vec3::new(0.0, 5.0, 0.0),
        Vec3::new(-1e-5, 5.0, 0.0),
        Vec3::new(-1.0, 5.0, 0.0),
        Vec3::zeros(),
    ];
    let mut engine = hybrid(system(periodic(20e-3), vec![a, b, c, d], velocities), 30);
    engine.set_quiet_pairs(quiet);
    let mut t = 0.0;
    while t < 6e-4 {
        t += 1e-5;
        engine.run_until(t).expect("run");
        engine.check_finite().expect("finite");
    }
    let s = engine.snapshot();
    let mut closest = f64::INFINITY;
    for i in 0..4 {
        for j in i + 1..4 {
            closest = closest.min(distance(&s, i, j));
        }
    }
    assert_eq!(engine.live_clusters(), 0, "every contact is over by 0.6 ms");
    let bits = s
        .positions
        .iter()
        .chain(&s.velocities)
        .flat_map(|v| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>())
        .collect();
    (bits, sorted_records(&mut engine), closest)
}

#[test]
fn quiet_pair_from_a_split_does_not_miss_a_bystander() {
    let (quiet, records, closest) = run(true);
    let touched_d = records.iter().any(|r| {
        (r.particle == 0 && r.partner == Partner::Particle(3))
            || (r.particle == 3 && r.partner == Partner::Particle(0))
    });
    assert!(touched_d, "A must touch D: {records:?}");
    assert!(
        closest >= SIGMA * (1.0 - 1e-9),
        "overlap left: {closest:e} m"
    );
    let (plain, plain_records, _) = run(false);
    assert_eq!(records.len(), plain_records.len());
    assert!(quiet == plain, "quiet pairs changed the trajectory");
}
