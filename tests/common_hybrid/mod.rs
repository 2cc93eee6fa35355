//! Shared helpers of the hybrid many-body and invariant tests: hand-built
//! systems of the default material, and measurements taken only when no
//! contact is open (all velocities are then exact ballistic ones, so the
//! kinetic energy carries no half-kick bias).
#![allow(dead_code)]

use softgran::Vec3;
use softgran::engine::{ContactModel, ContactRecord, EventEngine, EventStatistics};
use softgran::material::{Material, MaterialConstants};
use softgran::system::{Boundaries, PistonWall, System};

/// Constants of the default material (R = 0.5 mm, E = 10 MPa).
pub fn constants() -> MaterialConstants {
    Material::default().constants()
}

/// A periodic cube of side `length` [m].
pub fn periodic(length: f64) -> Boundaries {
    Boundaries {
        lengths: [length; 3],
        periodic: [true; 3],
        piston: None,
    }
}

/// Periodic in x and y, walls on z, the lower z wall a piston at `speed`.
pub fn piston_box(length: f64, height: f64, speed: f64) -> Boundaries {
    Boundaries {
        lengths: [length, length, height],
        periodic: [true, true, false],
        piston: Some(PistonWall { axis: 2, speed }),
    }
}

/// A system at time zero.
pub fn system(boundaries: Boundaries, positions: Vec<Vec3>, velocities: Vec<Vec3>) -> System {
    System {
        constants: constants(),
        boundaries,
        positions,
        velocities,
        time: 0.0,
    }
}

/// Two spheres of the default material 0.2 R apart in a periodic cube of
/// side 40 R, closing along x at relative speed `speed` [m/s] with impact
/// parameter `offset` [m] (along y), both drifting along y at `sideways` ×
/// speed; and the time [s] they need to close the gap.
pub fn pair_in_box(speed: f64, offset: f64, sideways: f64) -> (System, f64) {
    let r = constants().radius;
    let l = 40.0 * r;
    let gap = 0.2 * r;
    let p1 = Vec3::new(0.3 * l, 0.5 * l, 0.5 * l);
    let p2 = p1 + Vec3::new((4.0 * r * r - offset * offset).sqrt() + gap, offset, 0.0);
    let velocities = vec![
        Vec3::new(0.5 * speed, sideways * speed, 0.0),
        Vec3::new(-0.5 * speed, sideways * speed, 0.0),
    ];
    (system(periodic(l), vec![p1, p2], velocities), gap / speed)
}

/// Relative position (minimum image) and velocity of particle 1 from 0.
pub fn relative(s: &System) -> (Vec3, Vec3) {
    (
        s.boundaries.minimum_image(s.positions[1] - s.positions[0]),
        s.velocities[1] - s.velocities[0],
    )
}

/// Runs `start` as `make(system, n_sub)` builds it, at n_sub = 50 and 400,
/// for 4 mean free times `t_f` [s] in 40 pieces, checking after each piece
/// that momentum holds to 1e-12 of N m √(3T) (`temperature` [m²/s²]) and
/// that the overlaps in the box hold exactly the open contacts' elastic
/// energy (1e-9): a missed touch would leave two free spheres overlapping.
/// Returns, per n_sub, the run's statistics and its relative energy error,
/// after printing the first.
pub fn run_gas_checked(
    start: &System,
    t_f: f64,
    temperature: f64,
    make: impl Fn(System, u32) -> EventEngine,
) -> Vec<(EventStatistics, f64)> {
    let n = start.positions.len() as f64;
    let scale = start.constants.mass * (3.0 * temperature).sqrt() * n;
    let mut out = Vec::new();
    for substeps in [50, 400] {
        let mut e = make(start.clone(), substeps);
        let (p0, e0) = (e.snapshot().momentum(), total_energy(&e));
        for k in 1..=40 {
            e.run_until(0.1 * k as f64 * t_f).expect("run");
            let s = e.snapshot();
            assert!((s.momentum() - p0).norm() < 1e-12 * scale, "momentum");
            let (engine_side, geometric) = (e.elastic_energy(), s.overlap_energy());
            assert!(
                (geometric - engine_side).abs() <= 1e-9 * geometric.max(engine_side) + 1e-30,
                "n_sub {substeps}, piece {k}: overlaps hold {geometric:e} J, open contacts {engine_side:e} J"
            );
        }
        let stats = e.statistics().clone();
        eprintln!(
            "n_sub {substeps}: {} touches, {} windows, {} beside a cluster, {} demoted, {} sub-steps, {} quiet clusters",
            stats.pair_touches,
            stats.exact_contacts,
            stats.exact_beside_cluster,
            stats.exact_demoted,
            stats.substeps,
            stats.quiet_clusters
        );
        let drift = (total_energy(&e) - e0).abs() / e0;
        out.push((stats, drift));
    }
    out
}

/// A head-on pair of [`pair_in_box`] (unit relative speed along x) and a
/// third sphere at rest beside member 0 at `angle` [rad] from +x, `gap` peak
/// overlaps beyond contact with member 0's position at the touch; and a time
/// [s] well after the contact.
pub fn pair_with_bystander(angle: f64, gap: f64) -> (System, f64) {
    let (mut system, touch) = pair_in_box(1.0, 0.0, 0.0);
    let constants = system.constants;
    let sigma = 2.0 * constants.radius;
    let peak = constants.pair.peak_overlap(1.0);
    let at_touch = system.positions[0] + Vec3::new(0.5 * touch, 0.0, 0.0);
    let offset = Vec3::new(angle.cos(), angle.sin(), 0.0) * (sigma + gap * peak);
    system.positions.push(at_touch + offset);
    system.velocities.push(Vec3::zeros());
    (system, touch + 3.0 * constants.pair.duration(1.0))
}

/// Mean and its standard error of independent blocks `x`.
pub fn mean_and_error(x: &[f64]) -> (f64, f64) {
    let n = x.len() as f64;
    let m = x.iter().sum::<f64>() / n;
    let var = x.iter().map(|v| (v - m) * (v - m)).sum::<f64>() / (n - 1.0);
    (m, (var / n).sqrt())
}

/// Asserts that two runs' blocks of (virial rate [J], contact rate [1/s])
/// agree within 3.5 combined standard errors, naming the runs `names`.
pub fn assert_blocks_agree(a: &[(f64, f64)], b: &[(f64, f64)], names: [&str; 2]) {
    for (name, pick) in [("virial", 0usize), ("contact rate", 1)] {
        let value = |x: &(f64, f64)| if pick == 0 { x.0 } else { x.1 };
        let xa: Vec<f64> = a.iter().map(value).collect();
        let xb: Vec<f64> = b.iter().map(value).collect();
        let ((ma, ea), (mb, eb)) = (mean_and_error(&xa), mean_and_error(&xb));
        let k = (ma - mb).abs() / (ea * ea + eb * eb).sqrt();
        assert!(
            k < 3.5,
            "{name}: {} {ma:e} ± {ea:e}, {} {mb:e} ± {eb:e} ({k:.2} sigma)",
            names[0],
            names[1]
        );
    }
}

/// A hybrid engine with `substeps` sub-steps per contact.
pub fn hybrid(system: System, substeps: u32) -> EventEngine {
    EventEngine::new(system, ContactModel::Hybrid { substeps }).expect("engine")
}

/// Kinetic plus elastic energy now [J] (half-kick bias if clusters are open).
pub fn total_energy(engine: &EventEngine) -> f64 {
    engine.snapshot().kinetic_energy() + engine.elastic_energy()
}

/// Runs to `t_min` [s], then on in slices of `slice` [s] until no cluster
/// and no exact contact is left, at most until `t_max` [s]; returns whether
/// it got quiet.
pub fn run_until_quiet(engine: &mut EventEngine, t_min: f64, slice: f64, t_max: f64) -> bool {
    engine.run_until(t_min).expect("run");
    let mut t = t_min;
    let open = |e: &EventEngine| e.live_clusters() > 0 || e.earliest_open_contact().is_finite();
    while open(engine) && t < t_max {
        t = (t + slice).min(t_max);
        engine.run_until(t).expect("run");
        engine.check_finite().expect("finite state");
    }
    !open(engine)
}

/// Contacts the whole run produced, sorted by start.
pub fn sorted_records(engine: &mut EventEngine) -> Vec<ContactRecord> {
    let mut records = engine.take_records();
    records.sort_by(|a, b| a.start.total_cmp(&b.start));
    records
}

/// Largest component of |Σ v| relative to `scale` [m/s].
pub fn momentum_error(before: Vec3, after: Vec3, scale: f64) -> f64 {
    (after - before).amax() / scale
}

/// Centre-to-centre distance of two particles in a system [m].
pub fn distance(system: &System, i: usize, j: usize) -> f64 {
    system
        .boundaries
        .minimum_image(system.positions[j] - system.positions[i])
        .norm()
}

/// Contact duration of a sphere of mass m on an immovable sphere, normal
/// speed `speed`: the pair law with μ = m instead of m/2, t_c ∝ μ^{2/5}.
pub fn duration_on_fixed_sphere(speed: f64) -> f64 {
    constants().pair.duration(speed) * 2f64.powf(0.4)
}

/// Least-squares slope of log(error) against log(n) (the order of
/// convergence is minus this slope), over the points with error > floor.
pub fn convergence_order(points: &[(f64, f64)], floor: f64) -> Option<f64> {
    let used: Vec<(f64, f64)> = points
        .iter()
        .filter(|p| p.1.abs() > floor)
        .map(|p| (p.0.ln(), p.1.abs().ln()))
        .collect();
    if used.len() < 2 {
        return None;
    }
    let n = used.len() as f64;
    let mx = used.iter().map(|p| p.0).sum::<f64>() / n;
    let my = used.iter().map(|p| p.1).sum::<f64>() / n;
    let sxy: f64 = used.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    let sxx: f64 = used.iter().map(|p| (p.0 - mx).powi(2)).sum();
    Some(-sxy / sxx)
}

/// A hard-mode engine.
pub fn hard(system: System) -> EventEngine {
    EventEngine::new(system, ContactModel::Hard).expect("engine")
}

/// A scene from TOML text: its derived constants and its seeded initial
/// state (not melted).
pub fn scene_state(text: &str) -> (softgran::derived::Derived, System) {
    let scene = softgran::scene::Scene::from_toml_str(text, "test.toml", &[]).expect("scene");
    let derived = softgran::derived::Derived::new(&scene);
    let state = softgran::init::initial_state(&scene, &derived, "test.toml").expect("state");
    (derived, state)
}

/// Kinetic energy of the velocities in the frame moving at `frame` [J].
pub fn frame_kinetic_energy(system: &System, frame: Vec3) -> f64 {
    0.5 * system.constants.mass
        * system
            .velocities
            .iter()
            .map(|v| (v - frame).norm_squared())
            .sum::<f64>()
}

/// What two runs that must be the same bit for bit are compared on: the
/// final positions' and velocities' bits, every contact record, and the
/// touch and sub-step counts.
pub struct SameRun {
    pub bits: Vec<u64>,
    pub records: Vec<ContactRecord>,
    pub pair_touches: u64,
    pub substeps: u64,
}

impl SameRun {
    /// The engine's final state and counts, with the records collected.
    pub fn of(engine: &EventEngine, records: Vec<ContactRecord>) -> Self {
        let s = engine.snapshot();
        Self {
            bits: s
                .positions
                .iter()
                .chain(&s.velocities)
                .flat_map(|v| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>())
                .collect(),
            records,
            pair_touches: engine.statistics().pair_touches,
            substeps: engine.statistics().substeps,
        }
    }

    /// Panics, naming `what`, unless `other` is the same run; both must
    /// hold more than `min_records` records.
    pub fn assert_same(&self, other: &Self, min_records: usize, what: &str) {
        assert!(
            self.records.len() > min_records,
            "{what}: {}",
            self.records.len()
        );
        assert_eq!(self.pair_touches, other.pair_touches, "{what}");
        assert_eq!(self.substeps, other.substeps, "{what}");
        assert_eq!(self.records.len(), other.records.len(), "{what}");
        if let Some(k) = (0..self.records.len()).find(|&k| self.records[k] != other.records[k]) {
            panic!(
                "{what}: record {k} of {} differs: {:?} vs {:?}",
                self.records.len(),
                self.records[k],
                other.records[k]
            );
        }
        assert!(self.bits == other.bits, "{what}: trajectories differ");
    }
}
