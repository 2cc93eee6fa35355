//! Stepped binary contacts (`engine.binary = "stepped"`, `engine::stepped`):
//! an isolated pair integrated ahead at its touch ends where the resolved
//! path's sub-steps take it (the same kick-drift-kick rule, to round-off),
//! at every n_sub and impact parameter; a contact demoted inside its window
//! continues as the resolved contact would; and gases run this way conserve
//! momentum, keep every overlap inside an open contact, and agree with the
//! resolved hybrid on pressure and contact rate within statistical error.

mod common_hybrid;

use common_hybrid::{
    assert_blocks_agree, pair_in_box, pair_with_bystander, relative, run_gas_checked,
};
use softgran::Vec3;
use softgran::derived::Derived;
use softgran::engine::{ContactModel, EventEngine};
use softgran::material::Material;
use softgran::scene::{Binary, Scene};
use softgran::system::System;

/// The pair of [`pair_in_box`], drifting sideways at a tenth of its speed.
fn pair(speed: f64, offset: f64) -> (System, f64) {
    pair_in_box(speed, offset, 0.1)
}

fn engine(system: System, substeps: u32, binary: Binary) -> EventEngine {
    let mut e: EventEngine = EventEngine::new(system, ContactModel::Hybrid { substeps }).unwrap();
    e.set_binary(binary).unwrap();
    e
}

#[test]
fn a_stepped_pair_ends_where_the_resolved_sub_steps_take_it() {
    let r = Material::default().constants().radius;
    for substeps in [5u32, 20, 50, 400] {
        for offset_in_r in [0.0, 0.7, 1.6, 1.98] {
            let (system, touch) = pair(1.0, offset_in_r * r);
            let sigma = 2.0 * r;
            let v0 = relative(&system).1;
            let t_end = 1.5 * touch + 1e-3;
            let mut stepped = engine(system.clone(), substeps, Binary::Stepped);
            stepped.run_until(t_end).unwrap();
            let mut resolved = engine(system, substeps, Binary::Resolved);
            resolved.run_until(t_end).unwrap();
            let case = format!("n_sub {substeps}, offset {offset_in_r} R");
            let stats = stepped.statistics();
            assert_eq!(stats.exact_contacts, 1, "{case}: taken through a window");
            assert_eq!(stats.substeps, 0, "{case}: no cluster step");
            assert!(resolved.statistics().substeps > 0, "{case}");
            let (a, b) = (stepped.take_records(), resolved.take_records());
            assert_eq!((a.len(), b.len()), (1, 1), "{case}");
            let (a, b) = (a[0], b[0]);
            let duration = b.end - b.start;
            assert!((a.start - b.start).abs() < 1e-12 * b.start, "{case}");
            assert!(
                ((a.end - a.start) / duration - 1.0).abs() < 1e-9,
                "{case}: duration {} vs {duration}",
                a.end - a.start
            );
            assert!(
                (a.peak_overlap / b.peak_overlap - 1.0).abs() < 1e-9,
                "{case}: peak {} vs {}",
                a.peak_overlap,
                b.peak_overlap
            );
            assert!(
                (stepped.virial() / resolved.virial() - 1.0).abs() < 1e-9,
                "{case}: virial {} vs {}",
                stepped.virial(),
                resolved.virial()
            );
            let (sa, sb) = (stepped.snapshot(), resolved.snapshot());
            let ((da, va), (db, vb)) = (relative(&sa), relative(&sb));
            assert!(
                (va - vb).norm() < 1e-11 * v0.norm(),
                "{case}: {va:?} vs {vb:?}"
            );
            assert!((da - db).norm() < 1e-11 * sigma, "{case}");
            // The centre of mass never felt anything.
            let p = |s: &System| s.velocities[0] + s.velocities[1];
            assert!((p(&sa) - p(&sb)).norm() < 1e-14 * v0.norm(), "{case}");
        }
    }
}

/// The outcome of the pair of [`pair`] (offset R/2) with `substeps`: the
/// resolved run through the whole contact, and the stepped one demoted at
/// `fraction` of it by a switch to resolved pairs; each as (relative
/// velocity after [m/s], duration [s], energy error [–]). Checks on the way
/// that inside the window the stepped state is the resolved one.
fn demoted(substeps: u32, fraction: f64) -> [(Vec3, f64, f64); 2] {
    let r = Material::default().constants().radius;
    let sigma = 2.0 * r;
    let (system, touch) = pair(1.0, 0.5 * r);
    let e0 = system.kinetic_energy();
    let t_end = 1.5 * touch + 1e-3;
    // (Also the contact's record.)
    let outcome = |e: &mut EventEngine| {
        let records = e.take_records();
        assert_eq!(records.len(), 1, "{fraction}");
        let energy = e.snapshot().kinetic_energy() + e.elastic_energy();
        let state = (
            relative(&e.snapshot()).1,
            records[0].end - records[0].start,
            energy / e0 - 1.0,
        );
        (state, records[0])
    };
    let mut reference = engine(system.clone(), substeps, Binary::Resolved);
    reference.run_until(t_end).unwrap();
    let (resolved, whole) = outcome(&mut reference);
    let middle = whole.start + fraction * (whole.end - whole.start);
    let mut e = engine(system.clone(), substeps, Binary::Stepped);
    e.run_until(middle).unwrap();
    let mut r = engine(system, substeps, Binary::Resolved);
    r.run_until(middle).unwrap();
    let (s, sr) = (e.snapshot(), r.snapshot());
    for k in 0..2 {
        let dx = s.boundaries.minimum_image(s.positions[k] - sr.positions[k]);
        assert!(dx.norm() < 1e-12 * sigma, "{fraction}: position {k}");
        assert!(
            (s.velocities[k] - sr.velocities[k]).norm() < 1e-11,
            "{fraction}: velocity {k}"
        );
    }
    let (inside, elastic) = (e.elastic_energy(), r.elastic_energy());
    assert!(inside > 0.0, "{fraction}: inside the contact");
    assert!(
        (inside / elastic - 1.0).abs() < 1e-9,
        "{fraction}: elastic {inside:e} vs {elastic:e}"
    );
    // Switching to resolved pairs demotes every window: it finishes in
    // cluster sub-steps from its current drift.
    e.set_binary(Binary::Resolved).unwrap();
    assert_eq!(e.statistics().exact_demoted, 1, "{fraction}");
    assert_eq!(e.statistics().exact_contacts, 1, "{fraction}");
    e.run_until(t_end).unwrap();
    let (stepped, record) = outcome(&mut e);
    assert!((record.start - whole.start).abs() < 1e-12 * whole.start);
    [stepped, resolved]
}

/// A demoted window continues as the resolved path's cluster at that
/// instant: mid-drift, its next step at the end of the current drift, so the
/// outcome is the resolved one to round-off (a cut of the drift instead
/// would leave it at second order in dt/t_c, with a constant up to 50×
/// the scheme's own error near the peak: notes/hybrid.md, "Session 13").
#[test]
fn a_demoted_stepped_contact_continues_like_the_resolved_one() {
    for fraction in [0.05, 0.4123, 0.83] {
        for substeps in [50u32, 400] {
            let [(va, da, ea), (vb, db, eb)] = demoted(substeps, fraction);
            let case = format!("{fraction}, n_sub {substeps}");
            assert!(
                (va - vb).norm() < 1e-11 * vb.norm(),
                "{case}: {va:?} vs {vb:?}"
            );
            assert!(
                (da / db - 1.0).abs() < 1e-9,
                "{case}: duration {da} vs {db}"
            );
            assert!(
                (ea - eb).abs() < 1e-11,
                "{case}: energy error {ea:e} vs {eb:e}"
            );
        }
    }
}

fn gas_scene(n: usize, nu: f64, t_star: f64, seed: u64) -> (System, Derived) {
    let text = format!(
        "version = 1\n[box]\nn_particles = {n}\nvolume_fraction = {nu}\n[initial]\ntemperature_star = {t_star}\nseed = {seed}"
    );
    let scene = Scene::from_toml_str(&text, "stepped.toml", &[]).unwrap();
    let d = Derived::new(&scene);
    let system = softgran::init::initial_state(&scene, &d, "stepped.toml").unwrap();
    (system, d)
}

/// At ν = 0.3, T* = 1e-6 a sixth of the touches have a third body near and
/// a fifth of the windows open beside a cluster; a few are demoted. Every
/// overlap in the box must belong to an open contact (a missed touch would
/// let two free spheres pass through each other), momentum holds to
/// round-off, and the energy error shrinks with n_sub as the resolved
/// path's does. (Mutation: with the centre line's spread left out of the
/// certificate, a touch comes at 0.9995 × 2R and the run stops with an
/// internal error; with the stored line's margin left out, nothing here
/// fails, as for exact windows: `notes/hybrid.md`, "Session 13".)
#[test]
fn stepped_gases_keep_every_overlap_in_an_open_contact() {
    let (start, d) = gas_scene(500, 0.3, 1e-6, 11);
    let runs = run_gas_checked(&start, d.mean_free_time, d.temperature, |s, n| {
        engine(s, n, Binary::Stepped)
    });
    for (stats, _) in &runs {
        assert!(
            stats.exact_contacts as f64 > 0.5 * stats.pair_touches as f64,
            "most touches are isolated: {stats:?}"
        );
        assert!(
            stats.exact_beside_cluster > 0 && stats.exact_demoted > 0,
            "the paths under test must be taken: {stats:?}"
        );
    }
    let drifts: Vec<f64> = runs.iter().map(|x| x.1).collect();
    assert!(
        drifts[1] < 0.2 * drifts[0] + 1e-12,
        "energy error {:e} at n_sub 50, {:e} at 400",
        drifts[0],
        drifts[1]
    );
}

/// Per block of one t_f after 2 t_f: (virial rate [J], contacts per second).
fn blocks(nu: f64, t_star: f64, binary: Binary, seed: u64, blocks: usize) -> Vec<(f64, f64)> {
    let (system, d) = gas_scene(2000, nu, t_star, seed);
    let mut e = engine(system, 50, binary);
    let t_f = d.mean_free_time;
    e.run_until(2.0 * t_f).unwrap();
    e.take_records();
    let mut out = Vec::new();
    for k in 0..blocks {
        let (w0, t0) = (e.virial(), e.time());
        e.run_until((3 + k) as f64 * t_f).unwrap();
        let span = e.time() - t0;
        let contacts = e.take_records().len() as f64;
        out.push(((e.virial() - w0) / span, contacts / span));
    }
    out
}

/// The gas with stepped and with resolved pairs, from independent starts
/// (seeds 5 and 6, so the two means are independent): the statistics agree
/// within 3.5 combined standard errors (block averages over 10 t_f).
#[test]
fn stepped_and_resolved_pairs_agree_on_pressure_and_contact_rate() {
    let (nu, t_star) = (0.2, 1e-6);
    let a = blocks(nu, t_star, Binary::Stepped, 5, 10);
    let b = blocks(nu, t_star, Binary::Resolved, 6, 10);
    assert_blocks_agree(&a, &b, ["stepped", "resolved"]);
}

#[test]
fn stepped_is_refused_outside_the_hybrid() {
    let text = "version = 1\n[box]\nn_particles = 10\nvolume_fraction = 0.1\n[initial]\ntemperature_star = 1e-4\n[engine]\nmode = \"dem\"\nbinary = \"stepped\"";
    let err = Scene::from_toml_str(text, "bad.toml", &[]).unwrap_err();
    let message = err.to_string();
    assert!(
        message.contains("engine.binary")
            && message.contains("bad.toml")
            && message.contains("\"stepped\""),
        "{message}"
    );
}

/// The scene of `pair_with_bystander` with stepped pairs.
fn with_bystander(angle: f64, gap: f64, substeps: u32) -> (EventEngine, f64) {
    let (system, t_end) = pair_with_bystander(angle, gap);
    (engine(system, substeps, Binary::Stepped), t_end)
}

/// The certificate sees the stepped path: a bystander 0.3 δ_m off beside
/// the approach (90°) is never reached (member 0 moves along x by less than
/// δ_m/2 and back), so the pair is stepped after the check against its
/// vertices; one 0.1 δ_m off ahead of it (60°) is reached by the
/// compression, so the pair is resolved and the bystander hit.
#[test]
fn a_close_bystander_is_checked_against_the_stepped_path() {
    for substeps in [10u32, 50] {
        let (mut e, t_end) = with_bystander(0.5 * std::f64::consts::PI, 0.3, substeps);
        e.run_until(t_end).unwrap();
        let s = e.statistics().clone();
        assert_eq!(
            (s.exact_contacts, s.exact_near_certified, s.substeps),
            (1, 1, 0),
            "n_sub {substeps}: {s:?}"
        );
        assert_eq!(e.snapshot().velocities[2], Vec3::zeros());
        let (mut e, t_end) = with_bystander(std::f64::consts::PI / 3.0, 0.1, substeps);
        e.run_until(t_end).unwrap();
        let s = e.statistics().clone();
        assert_eq!(
            (s.exact_contacts, s.exact_refused_path),
            (0, 1),
            "n_sub {substeps}: refused by the path check: {s:?}"
        );
        assert!(s.substeps > 0);
        assert!(
            e.snapshot().velocities[2].norm() > 0.0,
            "n_sub {substeps}: the bystander was hit"
        );
    }
}
