//! Hybrid mode on the hard cases of DESIGN.md §7 that involve more than two
//! bodies: simultaneous three- and four-body impacts, a particle squeezed
//! between the piston and a neighbour, a percolating dense cluster, and
//! grazing contacts.
//!
//! Energies are compared when no contact is open (`live_clusters() == 0`),
//! where every velocity is an exact ballistic one; only the dense-cluster
//! test, which never gets quiet, measures mid-drift and so carries the O(dt)
//! half-kick bias of the kinetic energy (stated there).

mod common_hybrid;

use common_hybrid::*;
use softgran::Vec3;
use softgran::derived::Derived;
use softgran::engine::{ContactModel, ContactRecord, EventEngine};
use softgran::scene::Scene;

/// Impact speed of the few-body tests [m/s] (δ_m/2R ≈ 0.06 for a pair,
/// m v²/Γ ≈ 3.6e-3).
const SPEED: f64 = 2.0;

struct Outcome {
    energy_error: f64,
    momentum_error: f64,
    min_distance_ratio: f64,
    records: Vec<ContactRecord>,
    velocities: Vec<Vec3>,
    quiet: bool,
}

/// Runs a periodic few-body system until `t_end` and measures it there.
fn run_few_body(positions: Vec<Vec3>, velocities: Vec<Vec3>, substeps: u32, t_end: f64) -> Outcome {
    let r = constants().radius;
    let start = system(periodic(40.0 * r), positions, velocities);
    let e0 = start.kinetic_energy();
    let p0: Vec3 = start.velocities.iter().sum();
    let mut engine = hybrid(start, substeps);
    engine.run_until(t_end).expect("run");
    engine.check_finite().expect("finite");
    let s = engine.snapshot();
    let p1: Vec3 = s.velocities.iter().sum();
    Outcome {
        energy_error: (total_energy(&engine) - e0) / e0,
        momentum_error: momentum_error(p0, p1, SPEED),
        min_distance_ratio: s.min_pair_distance_ratio(),
        records: sorted_records(&mut engine),
        velocities: s.velocities,
        quiet: engine.live_clusters() == 0,
    }
}

/// Common checks of a symmetric few-body impact at n = 25, 50, 100, 200:
/// momentum to round-off, no overlap and the contact count at the end, the
/// energy error below `bound` at n = 25 and converging (order > 1.5, or at
/// round-off). Returns the outcome at n = 200.
fn check_few_body(
    name: &str,
    positions: &[Vec3],
    velocities: &[Vec3],
    t_end: f64,
    contacts: usize,
    bound: f64,
) -> Outcome {
    let mut points = Vec::new();
    let mut last = None;
    for n in [25u32, 50, 100, 200] {
        let o = run_few_body(positions.to_vec(), velocities.to_vec(), n, t_end);
        eprintln!(
            "{name}: n = {n:3}: |dE|/E {:.3e}, |dp|/mv {:.1e}, min r/2R {:.12}, contacts {}",
            o.energy_error.abs(),
            o.momentum_error,
            o.min_distance_ratio,
            o.records.len()
        );
        assert!(o.quiet, "{name}, n = {n}: contacts still open at the end");
        assert!(
            o.momentum_error < 1e-12,
            "{name}, n = {n}: momentum error {:.3e} m v",
            o.momentum_error
        );
        assert!(
            o.min_distance_ratio > 1.0 - 1e-9,
            "{name}, n = {n}: free particles overlap, r/2R = {}",
            o.min_distance_ratio
        );
        assert_eq!(o.records.len(), contacts, "{name}, n = {n}: contacts");
        for rec in &o.records {
            assert!(rec.end > rec.start && rec.peak_overlap > 0.0, "{rec:?}");
        }
        points.push((f64::from(n), o.energy_error));
        last = Some(o);
    }
    assert!(
        points[0].1.abs() < bound,
        "{name}: energy error {:.3e} at n = 25",
        points[0].1
    );
    if let Some(order) = convergence_order(&points, 1e-13) {
        eprintln!("{name}: energy error order {order:.2}");
        assert!(
            order > 1.5 || points[3].1.abs() < 1e-12,
            "{name}: energy order {order}"
        );
    }
    last.expect("four runs")
}

#[test]
fn two_hit_one_at_rest_from_opposite_sides() {
    // B at rest; A and C hit it at the same instant. By symmetry B feels no
    // net force, so each outer sphere bounces off an immovable sphere: back
    // with −v, contact duration 2^{2/5} t_c,pair(v).
    let r = constants().radius;
    let gap = 0.2 * r;
    let c = Vec3::repeat(20.0 * r);
    let dx = Vec3::new(2.0 * r + gap, 0.0, 0.0);
    let positions = vec![c - dx, c, c + dx];
    let velocities = vec![
        Vec3::new(SPEED, 0.0, 0.0),
        Vec3::zeros(),
        Vec3::new(-SPEED, 0.0, 0.0),
    ];
    let tc = duration_on_fixed_sphere(SPEED);
    let o = check_few_body(
        "collinear three",
        &positions,
        &velocities,
        gap / SPEED + 3.0 * tc,
        2,
        2e-3,
    );
    for rec in &o.records {
        let err = (rec.end - rec.start) / tc - 1.0;
        assert!(err.abs() < 1e-3, "duration error {err:.3e} at n = 200");
        assert!(
            (rec.start - gap / SPEED).abs() < 1e-9 * tc,
            "touch at {}",
            rec.start
        );
        assert_eq!(rec.largest_cluster, 3);
    }
    assert!(
        (o.velocities[0].x + SPEED).abs() < 1e-5 * SPEED,
        "{:?}",
        o.velocities
    );
    assert!(
        (o.velocities[2].x - SPEED).abs() < 1e-5 * SPEED,
        "{:?}",
        o.velocities
    );
    assert!(o.velocities[1].norm() < 1e-5 * SPEED, "{:?}", o.velocities);
}

#[test]
fn asymmetric_three_body_in_a_line() {
    // The outer spheres arrive at different speeds and slightly different
    // times, so the middle one is squeezed while it moves. Only the
    // invariants are exact; at least two contacts happen.
    let r = constants().radius;
    let c = Vec3::repeat(20.0 * r);
    let positions = vec![
        c - Vec3::new(2.2 * r, 0.0, 0.0),
        c,
        c + Vec3::new(2.15 * r, 0.03 * r, 0.0),
    ];
    let velocities = vec![
        Vec3::new(SPEED, 0.0, 0.0),
        Vec3::zeros(),
        Vec3::new(-0.6 * SPEED, 0.0, 0.0),
    ];
    let t_end = 0.2 * r / SPEED + 8.0 * constants().pair.duration(SPEED);
    let mut points = Vec::new();
    for n in [25u32, 50, 100, 200] {
        let o = run_few_body(positions.clone(), velocities.clone(), n, t_end);
        eprintln!(
            "asymmetric three: n = {n:3}: |dE|/E {:.3e}, |dp|/mv {:.1e}, contacts {}",
            o.energy_error.abs(),
            o.momentum_error,
            o.records.len()
        );
        assert!(o.quiet);
        assert!(
            o.momentum_error < 1e-12,
            "momentum {:.3e}",
            o.momentum_error
        );
        assert!(o.min_distance_ratio > 1.0 - 1e-9);
        assert!(o.records.len() >= 2);
        assert!(o.records.iter().any(|rec| rec.largest_cluster == 3));
        points.push((f64::from(n), o.energy_error));
    }
    assert!(points[0].1.abs() < 1e-3);
    let order = convergence_order(&points, 1e-13).unwrap_or(f64::INFINITY);
    eprintln!("asymmetric three: energy order {order:.2}");
    assert!(order > 1.5, "energy order {order}");
}

/// Vertices of a regular polygon/polyhedron around `c` whose edge is
/// `edge`, all moving to the centre at `SPEED`.
fn converging(units: &[Vec3], edge_over_unit: f64, c: Vec3) -> (Vec<Vec3>, Vec<Vec3>) {
    let positions = units.iter().map(|u| c + u * edge_over_unit).collect();
    let velocities = units.iter().map(|u| -u.normalize() * SPEED).collect();
    (positions, velocities)
}

#[test]
fn triangle_converging_on_its_centre() {
    let r = constants().radius;
    let sigma = 2.0 * r;
    // Unit circumradius; edge √3.
    let units: Vec<Vec3> = (0..3)
        .map(|k| {
            let a = std::f64::consts::TAU * f64::from(k) / 3.0;
            Vec3::new(a.cos(), a.sin(), 0.0)
        })
        .collect();
    let edge = 1.1 * sigma;
    let (positions, velocities) = converging(&units, edge / 3f64.sqrt(), Vec3::repeat(20.0 * r));
    // Approach speed along an edge: 2 v cos 30° = √3 v.
    let v_n = 3f64.sqrt() * SPEED;
    let t_touch = 0.1 * sigma / v_n;
    let o = check_few_body(
        "triangle",
        &positions,
        &velocities,
        t_touch + 4.0 * constants().pair.duration(v_n),
        3,
        2e-3,
    );
    // Each sphere goes back out radially at the speed it came in.
    for (k, v) in o.velocities.iter().enumerate() {
        let radial = v.dot(&units[k]);
        assert!((radial / SPEED - 1.0).abs() < 1e-5, "sphere {k}: {v:?}");
        assert!(
            (v - units[k] * radial).norm() < 1e-9 * SPEED,
            "sphere {k}: {v:?}"
        );
    }
    for rec in &o.records {
        assert!((rec.impact_speed / v_n - 1.0).abs() < 1e-12);
        assert!((rec.start - t_touch).abs() < 1e-9 * t_touch);
    }
}

#[test]
fn tetrahedron_converging_on_its_centre() {
    let r = constants().radius;
    let sigma = 2.0 * r;
    // Vertices of the unit cube of even parity: edge 2√2, circumradius √3.
    let units: Vec<Vec3> = [
        Vec3::new(1.0, 1.0, 1.0),
        Vec3::new(1.0, -1.0, -1.0),
        Vec3::new(-1.0, 1.0, -1.0),
        Vec3::new(-1.0, -1.0, 1.0),
    ]
    .iter()
    .map(|u| u / 3f64.sqrt())
    .collect();
    // Unit circumradius: edge 2√2/√3.
    let edge_unit = 2.0 * 2f64.sqrt() / 3f64.sqrt();
    let edge = 1.1 * sigma;
    let (positions, velocities) = converging(&units, edge / edge_unit, Vec3::repeat(20.0 * r));
    // Edge shrinks at v · edge / circumradius.
    let v_n = SPEED * edge_unit;
    let o = check_few_body(
        "tetrahedron",
        &positions,
        &velocities,
        0.1 * sigma / v_n + 4.0 * constants().pair.duration(v_n),
        6,
        2e-3,
    );
    for (k, v) in o.velocities.iter().enumerate() {
        let radial = v.dot(&units[k]);
        assert!((radial / SPEED - 1.0).abs() < 1e-5, "sphere {k}: {v:?}");
        assert!(
            (v - units[k] * radial).norm() < 1e-9 * SPEED,
            "sphere {k}: {v:?}"
        );
    }
    for rec in &o.records {
        assert_eq!(rec.largest_cluster, 4);
    }
}

// ---------------------------------------------------------------- piston

const PISTON: f64 = 1.0;

/// One sphere, velocity `v0` along z, hit by the piston: leaves with
/// 2 u_w − v0. Returns (relative velocity error, wall-momentum balance
/// error relative to m u_w, relative duration error).
fn piston_single(substeps: u32, v0: f64) -> (f64, f64, f64) {
    let c = constants();
    let r = c.radius;
    let gap = 0.2 * r;
    let start = system(
        piston_box(8.0 * r, 60.0 * r, PISTON),
        vec![Vec3::new(4.0 * r, 4.0 * r, r + gap)],
        vec![Vec3::new(0.0, 0.0, v0)],
    );
    let mut engine = hybrid(start, substeps);
    let speed = PISTON - v0;
    let tc = c.wall.duration(speed);
    engine.run_until(gap / speed + 3.0 * tc).expect("run");
    engine.check_finite().expect("finite");
    assert_eq!(engine.live_clusters(), 0);
    let records = engine.take_records();
    assert_eq!(records.len(), 1);
    assert!(records[0].wall);
    let v = engine.snapshot().velocities[0];
    assert!(v.x == 0.0 && v.y == 0.0);
    let want = 2.0 * PISTON - v0;
    let balance = (c.mass * (v.z - v0) + engine.wall_impulse()[4]) / (c.mass * PISTON);
    (
        (v.z - want) / want,
        balance,
        (records[0].end - records[0].start) / tc - 1.0,
    )
}

#[test]
fn piston_alone_returns_two_u_minus_v_at_second_order() {
    for v0 in [0.0, -0.5 * PISTON, 0.4 * PISTON] {
        let mut points = Vec::new();
        for n in [25u32, 50, 100, 200] {
            let (err, balance, duration) = piston_single(n, v0);
            eprintln!(
                "piston, v0 = {v0:+.1}: n = {n:3}: v error {err:+.3e}, duration {duration:+.3e}, balance {balance:.1e}"
            );
            assert!(balance.abs() < 1e-12, "wall momentum balance {balance:.3e}");
            assert!(
                duration.abs() < 0.2 / f64::from(n),
                "duration error {duration}"
            );
            points.push((f64::from(n), err));
        }
        assert!(
            points[1].1.abs() < 1e-4,
            "v error at n = 50: {}",
            points[1].1
        );
        if let Some(order) = convergence_order(&points, 1e-13) {
            eprintln!("piston, v0 = {v0:+.1}: velocity order {order:.2}");
            assert!(order > 1.8, "order {order}");
        }
    }
}

struct Squeeze {
    /// (v − u)² summed, relative to its start (the energy in the piston frame).
    frame_energy_error: f64,
    /// m Δ(Σ v) + impulse given to the walls, relative to m u_w.
    balance_error: f64,
    velocities: Vec<Vec3>,
    records: usize,
}

/// Spheres on the z axis at the given heights and z velocities, the piston
/// at z = 0 moving up; runs until `t_end`.
fn squeeze(substeps: u32, heights: &[f64], speeds: &[f64], t_end: f64) -> Squeeze {
    let c = constants();
    let r = c.radius;
    let positions = heights
        .iter()
        .map(|&z| Vec3::new(4.0 * r, 4.0 * r, z))
        .collect();
    let velocities: Vec<Vec3> = speeds.iter().map(|&v| Vec3::new(0.0, 0.0, v)).collect();
    let frame = |v: &[Vec3]| {
        v.iter()
            .map(|v| (v - Vec3::new(0.0, 0.0, PISTON)).norm_squared())
            .sum::<f64>()
    };
    let e0 = frame(&velocities);
    let p0: Vec3 = velocities.iter().sum();
    let start = system(
        piston_box(8.0 * r, 200.0 * r, PISTON),
        positions,
        velocities,
    );
    let mut engine = hybrid(start, substeps);
    engine.run_until(t_end).expect("run");
    engine.check_finite().expect("finite");
    assert_eq!(engine.live_clusters(), 0, "contacts still open");
    let s = engine.snapshot();
    assert!(
        s.min_pair_distance_ratio() > 1.0 - 1e-9,
        "overlap at the end"
    );
    let piston_z = PISTON * engine.time();
    for p in &s.positions {
        assert!(
            p.z - piston_z >= r * (1.0 - 1e-9),
            "sphere inside the piston"
        );
        assert!(
            p.z <= 200.0 * r - r,
            "sphere reached the top wall: make the box taller"
        );
    }
    let p1: Vec3 = s.velocities.iter().sum();
    let impulse: f64 = engine.wall_impulse().iter().sum();
    Squeeze {
        frame_energy_error: frame(&s.velocities) / e0 - 1.0,
        balance_error: (c.mass * (p1.z - p0.z) + impulse) / (c.mass * PISTON),
        records: engine.take_records().len(),
        velocities: s.velocities,
    }
}

fn check_moving_away(s: &Squeeze) {
    // Nobody approaches the piston, and along z each sphere is at least as
    // fast as the one below it (no pending collision).
    let tol = 1e-6 * PISTON;
    for w in s.velocities.windows(2) {
        assert!(
            w[1].z >= w[0].z - tol,
            "approaching pair {:?}",
            s.velocities
        );
    }
    assert!(
        s.velocities[0].z >= PISTON - tol,
        "approaching the piston {:?}",
        s.velocities
    );
}

#[test]
fn particle_squeezed_between_piston_and_neighbour() {
    // A at rest just above the piston, B at rest just above A: A is pushed
    // into B while the piston still presses on it (a three-body contact
    // with an infinitely massive wall). In the piston frame the collisions
    // are elastic on a fixed wall: Σ (v − u)² is conserved.
    let r = constants().radius;
    let heights = [1.1 * r, 3.15 * r];
    let speeds = [0.0, 0.0];
    let t_end = 0.3 * r / PISTON + 40.0 * constants().wall.duration(PISTON);
    let mut points = Vec::new();
    for n in [25u32, 50, 100, 200] {
        let s = squeeze(n, &heights, &speeds, t_end);
        eprintln!(
            "squeeze: n = {n:3}: frame energy {:+.3e}, balance {:.1e}, contacts {}, v = ({:.6}, {:.6})",
            s.frame_energy_error, s.balance_error, s.records, s.velocities[0].z, s.velocities[1].z
        );
        check_moving_away(&s);
        assert!(s.records >= 2);
        assert!(
            s.balance_error.abs() < 1e-12,
            "balance {:.3e}",
            s.balance_error
        );
        points.push((f64::from(n), s.frame_energy_error));
    }
    assert!(
        points[0].1.abs() < 1e-3,
        "frame energy at n = 25: {}",
        points[0].1
    );
    let order = convergence_order(&points, 1e-13).unwrap_or(f64::INFINITY);
    eprintln!("squeeze: frame energy order {order:.2}");
    assert!(order > 1.5, "order {order}");
}

#[test]
fn squeeze_with_a_merge_keeps_the_wall_momentum_balance() {
    // The piston hits A while C hits B from above: two clusters, {A, piston}
    // and {B, C}; then A meets B, a merge that cuts both drifts. The momentum
    // the walls receive must still balance the spheres' momentum change.
    let r = constants().radius;
    let heights = [1.1 * r, 3.2 * r, 5.3 * r];
    let speeds = [0.0, 0.0, -PISTON];
    let t_end = 0.3 * r / PISTON + 60.0 * constants().wall.duration(PISTON);
    for n in [25u32, 100] {
        let s = squeeze(n, &heights, &speeds, t_end);
        eprintln!(
            "squeeze + merge: n = {n:3}: frame energy {:+.3e}, balance {:.3e}, contacts {}",
            s.frame_energy_error, s.balance_error, s.records
        );
        check_moving_away(&s);
        assert!(s.frame_energy_error.abs() < 1e-3);
        assert!(
            s.balance_error.abs() < 1e-12,
            "balance {:.3e}",
            s.balance_error
        );
    }
}

// ------------------------------------------------------- dense cluster

fn dense_scene(n: usize) -> softgran::system::System {
    let text = format!(
        "version = 1\n[box]\nn_particles = {n}\nvolume_fraction = 0.5\n[initial]\nplacement = \"lattice\"\ntemperature_star = 1e-2\nseed = 11\n[engine]\nmode = \"hybrid\""
    );
    let scene = Scene::from_toml_str(&text, "dense.toml", &[]).expect("scene");
    let derived = Derived::new(&scene);
    softgran::init::initial_state(&scene, &derived, "dense.toml").expect("state")
}

struct Dense {
    energy_error: f64,
    momentum_error: f64,
    largest: u64,
    seconds: f64,
}

/// ν = 0.5, T* = 1e-2, FCC start (no contact at t = 0): runs `touches`
/// pair touches per particle... measured at a fixed time so that runs with
/// different n compare the same physical stretch.
fn dense(n_particles: usize, substeps: u32, t_end: f64) -> Dense {
    let start = dense_scene(n_particles);
    let e0 = start.kinetic_energy();
    let p0: Vec3 = start.velocities.iter().sum();
    let scale = (2.0 * e0 / (start.constants.mass * n_particles as f64)).sqrt();
    let mut engine: EventEngine =
        EventEngine::new(start, ContactModel::Hybrid { substeps }).expect("engine");
    let clock = std::time::Instant::now();
    engine.run_until(t_end).expect("run");
    engine.check_finite().expect("finite");
    let s = engine.snapshot();
    let p1: Vec3 = s.velocities.iter().sum();
    Dense {
        energy_error: (total_energy(&engine) - e0) / e0,
        momentum_error: momentum_error(p0, p1, scale),
        largest: engine.statistics().largest_cluster,
        seconds: clock.elapsed().as_secs_f64(),
    }
}

/// Time of about `per_particle` pair touches per particle at n = 25.
fn dense_duration(n_particles: usize, per_particle: u64) -> f64 {
    let start = dense_scene(n_particles);
    let mut engine: EventEngine =
        EventEngine::new(start, ContactModel::Hybrid { substeps: 25 }).expect("engine");
    engine
        .run_pair_touches(per_particle * n_particles as u64)
        .expect("run");
    engine.time()
}

fn check_dense(n_particles: usize, per_particle: u64, substeps: &[u32]) {
    let t_end = dense_duration(n_particles, per_particle);
    let mut points = Vec::new();
    for &n in substeps {
        let d = dense(n_particles, n, t_end);
        eprintln!(
            "dense N = {n_particles}: n = {n:3}: dE/E {:+.3e}, |dp|/(m v_rms) {:.1e}, largest cluster {}, {:.2} s",
            d.energy_error, d.momentum_error, d.largest, d.seconds
        );
        assert!(
            d.momentum_error < 1e-12 * n_particles as f64,
            "momentum {:.3e}",
            d.momentum_error
        );
        assert!(d.largest > 10, "largest cluster {}", d.largest);
        points.push((f64::from(n), d.energy_error));
    }
    assert!(
        points[0].1.abs() < 2e-2,
        "energy error at n = {}: {}",
        substeps[0],
        points[0].1
    );
    let order = convergence_order(&points, 1e-12).unwrap_or(f64::INFINITY);
    eprintln!("dense: energy order {order:.2}");
    // The measurement is mid-drift (a percolating system never gets quiet):
    // the half-kick bias is O(dt), so only first order is guaranteed.
    assert!(order > 0.8, "order {order}");
}

#[test]
fn dense_soft_cluster_percolates_and_conserves() {
    check_dense(108, 4, &[25, 50, 100]);
}

#[test]
#[ignore = "slow (> 3 s in release): 256 particles, n up to 200"]
fn dense_soft_cluster_percolates_and_conserves_256() {
    check_dense(256, 10, &[25, 50, 100, 200]);
}

// ------------------------------------------------------------- grazing

/// Two spheres at relative speed SPEED with impact parameter 2R (1 − ε).
fn grazing(substeps: u32, epsilon: f64) -> (Vec<ContactRecord>, Vec3, Vec3, f64) {
    let r = constants().radius;
    let sigma = 2.0 * r;
    let b = sigma * (1.0 - epsilon);
    let p1 = Vec3::repeat(20.0 * r);
    let p2 = p1 + Vec3::new(4.0 * r, b, 0.0);
    let v_in = Vec3::new(-SPEED, 0.0, 0.0);
    let start = system(
        periodic(40.0 * r),
        vec![p1, p2],
        vec![
            Vec3::new(0.5 * SPEED, 0.0, 0.0),
            Vec3::new(-0.5 * SPEED, 0.0, 0.0),
        ],
    );
    let e0 = start.kinetic_energy();
    let mut engine = hybrid(start, substeps);
    // Free flight to the touch takes at most 2R/SPEED; a grazing contact is
    // much shorter than a head-on one.
    let tc = constants().pair.duration(SPEED);
    assert!(run_until_quiet(
        &mut engine,
        2.0 * sigma / SPEED + tc,
        tc,
        2.0 * sigma / SPEED + 100.0 * tc
    ));
    engine.check_finite().expect("finite");
    let s = engine.snapshot();
    let v_out = s.velocities[1] - s.velocities[0];
    let energy = (s.kinetic_energy() + engine.elastic_energy()) / e0 - 1.0;
    (engine.take_records(), v_in, v_out, energy)
}

#[test]
fn grazing_contacts_stay_finite_and_elastic() {
    for epsilon in [1e-1, 1e-2, 1e-3, 1e-4, 1e-6, 1e-9, 1e-12, 0.0] {
        let mut deflections = Vec::new();
        for n in [25u32, 50, 200] {
            let (records, v_in, v_out, energy) = grazing(n, epsilon);
            assert!(records.len() <= 1, "ε = {epsilon}: {records:?}");
            for rec in &records {
                assert!(rec.start.is_finite() && rec.end.is_finite());
                assert!(rec.end >= rec.start, "{rec:?}");
                assert!(rec.peak_overlap.is_finite() && rec.peak_overlap >= 0.0);
                // Never longer than a head-on contact at the full speed.
                assert!(rec.end - rec.start < constants().pair.duration(rec.impact_speed) * 1.01);
            }
            let speed_error = v_out.norm() / v_in.norm() - 1.0;
            let deflection = v_out.y.atan2(-v_out.x);
            assert!(energy.is_finite());
            assert!(
                speed_error.abs() < 2e-4,
                "ε = {epsilon}, n = {n}: |v12| error {speed_error:.3e}"
            );
            deflections.push((n, deflection, speed_error, records.len()));
        }
        eprintln!(
            "grazing ε = {epsilon:.0e}: (n, deflection, |v12| error, contacts) {deflections:?}"
        );
        // The deflection at n = 25 is within 5 % of n = 200, or below 1e-8 rad
        // (for ε ≲ 1e-6 the straight line crosses the overlap faster than one
        // sub-step t_c(v_n)/n, so the tiny true deflection, ~1e-9 rad, is lost).
        let (coarse, fine) = (deflections[0].1, deflections[2].1);
        assert!(
            (coarse - fine).abs() <= 0.05 * fine.abs() + 1e-8,
            "ε = {epsilon}: deflection {coarse} (n = 25) against {fine} (n = 200)"
        );
    }
}

// ------------------------------------------------- small periodic boxes

/// Two spheres on the z axis of a periodic cube of side 5.5 · 2R, the upper
/// one moving down at 1 m/s towards the lower one (at rest). At t = 0 their
/// minimum image is the *other* one (through the periodic face), receding,
/// so a prediction made with the minimum image finds nothing. The grid has
/// one cell per axis here (CELLS_PER_PARTICLE caps it), so no cell crossing
/// re-predicts before the spheres meet.
fn far_image_pair(model: ContactModel) -> (usize, f64) {
    let r = constants().radius;
    let sigma = 2.0 * r;
    let l = 5.5 * sigma;
    let p0 = Vec3::new(0.5 * l, 0.5 * l, 0.3 * sigma);
    let p1 = Vec3::new(0.5 * l, 0.5 * l, 0.3 * sigma + 0.5 * l + 0.3 * sigma);
    let start = system(
        periodic(l),
        vec![p0, p1],
        vec![Vec3::zeros(), Vec3::new(0.0, 0.0, -1.0)],
    );
    let mut engine: EventEngine = EventEngine::new(start, model).expect("engine");
    // Touch after (L/2 + 0.3σ − σ) / v; run a little longer, sampling.
    let t_touch = 0.5 * l - 0.7 * sigma;
    let mut closest = f64::INFINITY;
    for k in 1..=200 {
        engine
            .run_until(t_touch * 1.5 * f64::from(k) / 200.0)
            .expect("run");
        closest = closest.min(engine.snapshot().min_pair_distance_ratio());
    }
    (engine.take_records().len(), closest)
}

#[test]
fn touch_through_the_far_image_in_a_small_periodic_box() {
    for model in [ContactModel::Hybrid { substeps: 50 }, ContactModel::Hard] {
        let (contacts, closest) = far_image_pair(model);
        eprintln!("{model:?}: contacts {contacts}, closest r/2R {closest:.4}");
        assert_eq!(contacts, 1, "{model:?}: the head-on touch was missed");
        if model == ContactModel::Hard {
            assert!(closest > 1.0 - 1e-9, "hard spheres overlap: {closest}");
        } else {
            assert!(closest > 0.8, "overlap beyond the Hertz peak: {closest}");
        }
    }
}
