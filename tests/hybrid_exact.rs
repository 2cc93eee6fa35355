//! Exact binary contacts (`engine.binary = "exact"`, `engine::exact`):
//! an isolated pair ends exactly where the scattering solution says, a
//! demoted contact continues as a resolved one, and gases run with exact
//! pairs conserve momentum and energy and agree with the resolved hybrid on
//! pressure and contact rate within statistical error.

mod common_hybrid;

use common_hybrid::{
    assert_blocks_agree, pair_in_box, pair_with_bystander, relative, run_gas_checked,
};
use softgran::Vec3;
use softgran::derived::Derived;
use softgran::engine::{ContactModel, EventEngine};
use softgran::material::Material;
use softgran::scatter::Scatterer;
use softgran::scene::Scene;
use softgran::system::{Boundaries, System};

/// The pair of [`pair_in_box`], drifting sideways at a tenth of its speed.
fn pair(speed: f64, offset: f64) -> (System, f64) {
    pair_in_box(speed, offset, 0.1)
}

fn engine(system: System, substeps: u32, exact: bool) -> EventEngine {
    let mut e: EventEngine = EventEngine::new(system, ContactModel::Hybrid { substeps }).unwrap();
    e.set_exact_pairs(exact).unwrap();
    e
}

#[test]
fn an_isolated_pair_ends_on_the_scattering_solution() {
    for offset_in_r in [0.0, 0.7, 1.6, 1.98] {
        let (system, touch) = pair(1.0, offset_in_r * Material::default().constants().radius);
        let constants = system.constants;
        let sigma = 2.0 * constants.radius;
        let scatterer = Scatterer::new(constants.pair, sigma);
        let before = system.clone();
        let mut e = engine(system, 50, true);
        let t_end = 1.5 * touch + 1e-3;
        e.run_until(t_end).unwrap();
        assert_eq!(e.statistics().exact_contacts, 1, "offset {offset_in_r} R");
        assert_eq!(e.statistics().substeps, 0);
        let records = e.take_records();
        assert_eq!(records.len(), 1);
        let s = e.snapshot();
        // The touch state, from the initial lines.
        let (d0, v0) = relative(&before);
        let t0 = softgran::event::predict::pair_touch_time(&d0, &v0, sigma).unwrap();
        let (orbit, d1, v1) = scatterer.collide(&(d0 + v0 * t0), &v0).unwrap();
        let (d, v) = relative(&s);
        let tail = t_end - (t0 + orbit.duration);
        assert!(
            (v - v1).norm() < 1e-13 * v0.norm(),
            "{offset_in_r}: {v:?} vs {v1:?}"
        );
        assert!(
            (d - (d1 + v1 * tail)).norm() < 1e-12 * sigma,
            "{offset_in_r}"
        );
        // Elastic to round-off, momentum conserved to round-off.
        assert!((v.norm() / v0.norm() - 1.0).abs() < 1e-14);
        let p0 = before.velocities[0] + before.velocities[1];
        assert!((s.velocities[0] + s.velocities[1] - p0).norm() < 1e-15 * v0.norm());
        let rec = records[0];
        assert!((rec.start - t0).abs() < 1e-12 * t0);
        assert!((rec.end - rec.start - orbit.duration).abs() < 1e-9 * orbit.duration);
        assert!((rec.peak_overlap / orbit.peak_overlap - 1.0).abs() < 1e-12);
        // The resolved contact at many sub-steps lands on the same outcome.
        let mut fine = engine(before.clone(), 1000, false);
        fine.run_until(t_end).unwrap();
        let fine_records = fine.take_records();
        let (df, vf) = relative(&fine.snapshot());
        let duration = fine_records[0].end - fine_records[0].start;
        assert!(
            (duration / orbit.duration - 1.0).abs() < 1e-5,
            "{duration} vs {orbit:?}"
        );
        assert!((vf - v1).norm() < 1e-5 * v0.norm(), "{vf:?} vs {v1:?}");
        assert!((df - d).norm() < 1e-5 * sigma);
    }
}

#[test]
fn a_demoted_contact_continues_resolved_from_its_exact_state() {
    let (system, touch) = pair(1.0, 0.5 * Material::default().constants().radius);
    let constants = system.constants;
    let sigma = 2.0 * constants.radius;
    let before = system.clone();
    let (d0, v0) = relative(&before);
    let t0 = softgran::event::predict::pair_touch_time(&d0, &v0, sigma).unwrap();
    let scatterer = Scatterer::new(constants.pair, sigma);
    let (orbit, _, v1) = scatterer.collide(&(d0 + v0 * t0), &v0).unwrap();
    let mut e = engine(system, 200, true);
    let middle = t0 + 0.4 * orbit.duration;
    e.run_until(middle).unwrap();
    // Inside the window the snapshot shows the true state: energy is
    // shared between motion and the contact, to round-off.
    let s = e.snapshot();
    let kinetic = 0.5 * constants.mass * s.velocities.iter().map(|v| v.norm_squared()).sum::<f64>();
    let start = 0.5
        * constants.mass
        * before
            .velocities
            .iter()
            .map(|v| v.norm_squared())
            .sum::<f64>();
    let elastic = e.elastic_energy();
    assert!(
        elastic > 0.1 * start,
        "deep in the contact: {elastic} of {start}"
    );
    assert!(((kinetic + elastic) / start - 1.0).abs() < 1e-12);
    let (d, _) = relative(&s);
    assert!(d.norm() < sigma);
    // A rescale to the same temperature changes every line: the contact is
    // demoted and finishes in sub-steps.
    let t = s.temperature();
    e.rescale_temperature(t).unwrap();
    assert_eq!(e.statistics().exact_demoted, 1);
    e.run_until(touch * 1.5 + 1e-3).unwrap();
    assert!(e.statistics().substeps > 50);
    let records = e.take_records();
    assert_eq!(records.len(), 1);
    assert!((records[0].start - t0).abs() < 1e-12 * t0);
    let duration = records[0].end - records[0].start;
    assert!(
        (duration / orbit.duration - 1.0).abs() < 1e-4,
        "{duration} vs {orbit:?}"
    );
    // The resolved part sees the peak at its kicks only: (π/n)²-ish low.
    assert!((records[0].peak_overlap / orbit.peak_overlap - 1.0).abs() < 1e-3);
    let (_, v) = relative(&e.snapshot());
    assert!((v - v1).norm() < 1e-4 * v0.norm(), "{v:?} vs {v1:?}");
}

/// Per block: (virial rate [J], contacts per second), and the run's
/// statistics.
fn gas(
    nu: f64,
    t_star: f64,
    exact: bool,
    n: usize,
    blocks: usize,
) -> (Vec<(f64, f64)>, EventEngine, f64) {
    let text = format!(
        "version = 1\n[box]\nn_particles = {n}\nvolume_fraction = {nu}\n[initial]\ntemperature_star = {t_star}\nseed = 5"
    );
    let scene = Scene::from_toml_str(&text, "exact.toml", &[]).unwrap();
    let d = Derived::new(&scene);
    let system = softgran::init::initial_state(&scene, &d, "exact.toml").unwrap();
    let mut e = engine(system, 50, exact);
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
    (out, e, t_f)
}

/// Relative energy drift of a 500-particle gas run with exact pairs over
/// 8 t_f in 40 pieces (momentum checked at every piece end), and its
/// statistics.
fn drift(nu: f64, t_star: f64, substeps: u32) -> (f64, softgran::engine::EventStatistics) {
    let text = format!(
        "version = 1\n[box]\nn_particles = 500\nvolume_fraction = {nu}\n[initial]\ntemperature_star = {t_star}\nseed = 3"
    );
    let scene = Scene::from_toml_str(&text, "exact.toml", &[]).unwrap();
    let d = Derived::new(&scene);
    let system = softgran::init::initial_state(&scene, &d, "exact.toml").unwrap();
    let mass = system.constants.mass;
    let energy = |e: &EventEngine| e.snapshot().kinetic_energy() + e.elastic_energy();
    let mut e = engine(system, substeps, true);
    let (p0, e0) = (e.snapshot().momentum(), energy(&e));
    // Many short pieces: each end looks inside open windows.
    for k in 1..=40 {
        e.run_until(0.2 * k as f64 * d.mean_free_time).unwrap();
        let p = e.snapshot().momentum();
        let scale = mass * (3.0 * d.temperature).sqrt() * 500.0;
        assert!(
            (p - p0).norm() < 1e-12 * scale,
            "nu {nu} T* {t_star}: momentum"
        );
    }
    ((energy(&e) - e0).abs() / e0, e.statistics().clone())
}

#[test]
fn gases_with_exact_pairs_conserve_momentum_and_energy() {
    // State points where most contacts are isolated: the margin of a
    // window is a few δ_m, and a pair is resolved whenever a neighbour is
    // that close, so at ν = 0.3 the exact path needs T* ≲ 1e-7 (at T* =
    // 1e-4 one contact in 1800 is isolated).
    for (nu, t_star) in [(0.1, 1e-6), (0.2, 1e-7), (0.3, 1e-8)] {
        let (coarse, stats) = drift(nu, t_star, 50);
        let (fine, fine_stats) = drift(nu, t_star, 400);
        eprintln!(
            "nu {nu} T* {t_star}: exact {} of {} contacts, demoted {}; drift {coarse:e} (n_sub 50), {fine:e} (400)",
            stats.exact_contacts, stats.pair_touches, stats.exact_demoted
        );
        // Exact contacts are elastic to round-off (the pair test); what is
        // left is the resolved contacts' error, which shrinks with n_sub
        // (KDK: |e − 1| ~ n^-3.5 for a binary contact).
        assert!(
            fine < 1e-6,
            "nu {nu} T* {t_star}: drift {fine:e} at n_sub = 400 ({fine_stats:?})"
        );
        assert!(
            fine < 0.2 * coarse + 1e-9,
            "nu {nu} T* {t_star}: drift {coarse:e} at 50, {fine:e} at 400"
        );
        // A member's margin is a few δ_m (≈ 1 % of 2R at ν = 0.1, T* =
        // 1e-6): only pairs with a neighbour that close are resolved.
        assert!(
            stats.exact_contacts as f64 > 0.85 * stats.pair_touches as f64,
            "{stats:?}"
        );
    }
}

#[test]
fn exact_and_resolved_pairs_agree_on_pressure_and_contact_rate() {
    let (nu, t_star) = (0.2, 1e-6);
    let (a, exact, _) = gas(nu, t_star, true, 2000, 10);
    let (b, _, _) = gas(nu, t_star, false, 2000, 10);
    let stats = exact.statistics();
    assert!(
        stats.exact_contacts as f64 > 0.5 * stats.pair_touches as f64,
        "{stats:?}"
    );
    assert_blocks_agree(&a, &b, ["exact", "resolved"]);
}

#[test]
fn exact_is_refused_outside_the_hybrid() {
    let text = "version = 1\n[box]\nn_particles = 10\nvolume_fraction = 0.1\n[initial]\ntemperature_star = 1e-4\n[engine]\nmode = \"hard\"\nbinary = \"exact\"";
    let err = Scene::from_toml_str(text, "bad.toml", &[]).unwrap_err();
    let message = err.to_string();
    assert!(
        message.contains("engine.binary") && message.contains("bad.toml"),
        "{message}"
    );
}

/// The scene of `pair_with_bystander` with exact pairs at n_sub = 50.
fn with_bystander(angle: f64, gap: f64) -> (EventEngine, f64) {
    let (system, t_end) = pair_with_bystander(angle, gap);
    (engine(system, 50, true), t_end)
}

#[test]
fn a_close_bystander_is_checked_against_the_true_path() {
    // Beside the approach (90°): member 0 moves along x by less than δ_m
    // and away again, so the bystander 0.3 δ_m off (inside the margins) is
    // never reached: exact after the path check.
    let (mut e, t_end) = with_bystander(0.5 * std::f64::consts::PI, 0.3);
    e.run_until(t_end).unwrap();
    let s = e.statistics().clone();
    assert_eq!(
        (s.exact_contacts, s.exact_near_certified, s.substeps),
        (1, 1, 0),
        "{s:?}"
    );
    assert_eq!(e.snapshot().velocities[2], Vec3::zeros());
    // Ahead of it (60°), 0.1 δ_m off: the compression carries member 0
    // towards the bystander by more than that, so the pair is resolved
    // and the bystander is hit.
    let (mut e, t_end) = with_bystander(std::f64::consts::PI / 3.0, 0.1);
    e.run_until(t_end).unwrap();
    let s = e.statistics().clone();
    assert_eq!(s.exact_contacts, 0, "{s:?}");
    assert!(s.substeps > 0);
    assert!(
        e.snapshot().velocities[2].norm() > 0.0,
        "the bystander was hit"
    );
}

/// Review finding (session 5): a quiet wall contact whose member crosses
/// into the cell next to an open exact window demotes that window from
/// inside its own sub-step; the demoted pair's new cluster must not take the
/// slot of the cluster being stepped (it did: a panic, or with spare slots
/// members pointing at the wrong cluster).
#[test]
fn a_window_demoted_from_inside_a_cluster_step_gets_its_own_slot() {
    let constants = Material::default().constants();
    let r = constants.radius;
    let sigma = 2.0 * r;
    let (l, h) = (24.1e-3, 12e-3);
    let boundaries = Boundaries {
        lengths: [l, l, h],
        periodic: [true, true, false],
        piston: None,
    };
    let width = l / 20.0;
    for spare in [false, true] {
        // A resting lattice far above keeps the grid fine (20 cells a side).
        let mut positions = Vec::new();
        for (ix, iy, iz) in
            (0..16).flat_map(|x| (0..16).flat_map(move |y| (0..3).map(move |z| (x, y, z))))
        {
            positions.push(Vec3::new(
                (0.75 + 1.5 * f64::from(ix)) * 1e-3,
                (0.75 + 1.5 * f64::from(iy)) * 1e-3,
                (7.5 + 1.5 * f64::from(iz)) * 1e-3,
            ));
        }
        let mut velocities = vec![Vec3::zeros(); positions.len()];
        let (t_wall, x_face, y0) = (1e-3, 6.0 * width, 10.5 * width);
        // m: on the lower wall at t_wall, across x_face 0.1 ms later.
        let (u, w) = (2.0, 0.2);
        positions.push(Vec3::new(
            x_face - u * (t_wall + 0.1e-3),
            y0,
            r + w * t_wall,
        ));
        velocities.push(Vec3::new(u, 0.0, -w));
        // A head-on pair touching 0.05 ms after, two cells further on.
        let t_pair = t_wall + 0.05e-3;
        let (xk, zk) = (x_face + width + 0.05e-3, 0.7e-3);
        positions.push(Vec3::new(xk, y0 - 0.5 * t_pair, zk));
        velocities.push(Vec3::new(0.0, 0.5, 0.0));
        positions.push(Vec3::new(xk, y0 + sigma + 0.5 * t_pair, zk));
        velocities.push(Vec3::new(0.0, -0.5, 0.0));
        if spare {
            // Two earlier wall contacts far away leave spare slots.
            positions.push(Vec3::new(0.3 * l, 0.8 * l, r + 0.5e-3));
            velocities.push(Vec3::new(0.0, 0.0, -1.0));
            positions.push(Vec3::new(0.8 * l, 0.3 * l, r + 0.4e-3));
            velocities.push(Vec3::new(0.0, 0.0, -1.0));
        }
        let system = System {
            constants,
            boundaries: boundaries.clone(),
            positions,
            velocities,
            time: 0.0,
        };
        let before: Vec3 = system.velocities.iter().sum();
        let mut e = engine(system, 50, true);
        e.run_until(t_wall + 1.0e-3).unwrap();
        let s = e.statistics().clone();
        assert!(
            s.exact_contacts >= 1 && s.exact_demoted >= 1,
            "spare {spare}: {s:?}"
        );
        let snap = e.snapshot();
        assert!(snap.min_pair_distance_ratio() >= 1.0 - 1e-9 || e.live_clusters() > 0);
        // Walls take momentum along z only.
        let after: Vec3 = snap.velocities.iter().sum();
        assert!((after.x - before.x).abs() < 1e-12 && (after.y - before.y).abs() < 1e-12);
    }
}

/// Session 9: an exact window may open beside a cluster (its members'
/// lines checked until their next step, or their quiet window's end; later
/// their own predictions check the window). At ν = 0.3, T* = 1e-6 a fifth
/// of the exact contacts open so. Every overlap in the box must belong to
/// an open contact (the engine's elastic energy is the geometric one: a
/// missed touch would let two free spheres pass through each other),
/// momentum holds to round-off, and the energy error shrinks with n_sub.
#[test]
fn exact_windows_beside_clusters_keep_the_gas_consistent() {
    let text = "version = 1\n[box]\nn_particles = 500\nvolume_fraction = 0.3\n[initial]\ntemperature_star = 1e-6\nseed = 11";
    let scene = Scene::from_toml_str(text, "beside.toml", &[]).unwrap();
    let d = Derived::new(&scene);
    let start = softgran::init::initial_state(&scene, &d, "beside.toml").unwrap();
    let runs = run_gas_checked(&start, d.mean_free_time, d.temperature, |s, n| {
        engine(s, n, true)
    });
    for (stats, _) in &runs {
        assert!(
            stats.exact_beside_cluster as f64 > 0.05 * stats.exact_contacts as f64,
            "the path under test must be taken: {stats:?}"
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

/// The quiet branch of the certificate, set up on purpose: Q sits in a slow
/// wall contact that is quiet and watches W (W touches it late); C hits D
/// head-on nearby, and D leaves straight at Q. D's post-contact line
/// reaches Q inside Q's quiet window but after Q's next step, and Q's
/// cluster does not watch D, so the pair C–D must not be taken exactly
/// unless the certificate counts Q's quiet margin until its window ends
/// (checked by mutation: with the quiet margin ignored, D passes through Q
/// and the overlap check fails). Whatever the engine does, D must hit Q (Q
/// leaves with +x velocity), every overlap must be an open contact, and
/// energy must hold.
#[test]
fn an_exact_pair_aimed_at_a_quiet_wall_contact_does_not_pass_through_it() {
    let constants = Material::default().constants();
    let r = constants.radius;
    let sigma = 2.0 * r;
    let l = 40.0 * r;
    let boundaries = Boundaries {
        lengths: [l; 3],
        periodic: [true, true, false],
        piston: None,
    };
    // Q: 0.05 m/s onto the lower wall, touching it at t_q; its quiet margin
    // is about 2.1 u_q × (1.25 t_cw) (`cluster::try_quiet`).
    let u_q = 0.05;
    let t_cw = constants.wall.duration(u_q);
    let gap_q = 0.02 * r;
    let t_q = gap_q / u_q;
    let height = r + gap_q;
    let q = Vec3::new(0.5 * l, 0.5 * l, height);
    let quiet_margin = 2.1 * u_q * 1.25 * t_cw;
    // D at rest on Q's −x side; C hits it head-on at t₁ = t_q + 0.05 t_cw and
    // D leaves at v₀. The gap leaves D's true path during the contact (it
    // covers about v₀ τ / 2) clear of Q's margin; the touch follows soon after.
    let v0 = 2.0;
    let t1 = t_q + 0.05 * t_cw;
    let tau = constants.pair.duration(v0);
    let g_d = 0.5 * v0 * tau + 3.0 * quiet_margin;
    // D and C fly higher than Q, clear of the wall by more than the
    // window's margin (≈ v₀ τ / 2), so D hits Q slightly off-centre.
    let lift = 1.5 * v0 * tau - gap_q;
    let d = q + Vec3::new(-(sigma + g_d), 0.0, lift);
    let v_c = Vec3::new(v0, 0.0, 0.0);
    let c = d - Vec3::new(sigma, 0.0, 0.0) - v_c * t1;
    let t_dq = t1 + tau + (g_d - 0.5 * v0 * tau) / v0;
    assert!(
        t_dq < t_q + 1.0 * t_cw && t_dq > t1 + tau + 0.05 * t_cw,
        "timeline: D at Q {t_dq:e} s, Q's contact {t_q:e} + {t_cw:e} s, tau {tau:e} s"
    );
    // W: slow, from +y, touching Q late in its quiet window (so Q's
    // cluster is quiet with a watch list; since session 10 its sub-steps
    // are integrated ahead up to W's touch, and the certificate reads the
    // line of its last committed kick with the quiet margin).
    let u_w = 0.01;
    let t_w = t_q + 0.9 * t_cw;
    let w = q + Vec3::new(0.0, sigma + u_w * t_w, 0.0);
    // Spectators at rest far away, so that the grid has enough cells per
    // axis for the general certificate (a box of a few cells takes the
    // every-image path, where a cluster neighbour always refuses).
    let mut positions = vec![q, d, c, w];
    let mut velocities = vec![
        Vec3::new(0.0, 0.0, -u_q),
        Vec3::zeros(),
        v_c,
        Vec3::new(0.0, -u_w, 0.0),
    ];
    for k in 0..12 {
        positions.push(Vec3::new((k as f64 + 0.5) * l / 12.0, 0.1 * l, 0.5 * l));
        velocities.push(Vec3::zeros());
    }
    let start = System {
        constants,
        boundaries,
        positions,
        velocities,
        time: 0.0,
    };
    assert!(start.min_pair_distance_ratio() > 1.0);
    let e0 = start.kinetic_energy();
    let mut e = engine(start, 50, true);
    let t_end = t_q + 3.0 * t_cw;
    for k in 1..=60 {
        e.run_until(t_end * k as f64 / 60.0).unwrap();
        let s = e.snapshot();
        let (inside, geometric) = (e.elastic_energy(), s.overlap_energy());
        assert!(
            (geometric - inside).abs() <= 1e-9 * geometric.max(inside) + 1e-30,
            "piece {k}: overlaps hold {geometric:e} J, open contacts {inside:e} J ({:?})",
            e.statistics()
        );
    }
    let s = e.snapshot();
    let stats = e.statistics().clone();
    eprintln!(
        "exact {}, refused for a cluster {}, quiet clusters {}, v_Q {:?}",
        stats.exact_contacts, stats.exact_refused_cluster, stats.quiet_clusters, s.velocities[0]
    );
    assert!(stats.quiet_clusters >= 1, "{stats:?}");
    assert!(
        s.velocities[0].x > 0.1 * v0,
        "D must have hit Q: v_Q = {:?} ({stats:?})",
        s.velocities[0]
    );
    let de = ((s.kinetic_energy() + e.elastic_energy()) / e0 - 1.0).abs();
    assert!(de < 1e-4, "energy {de:e} ({stats:?})");
}
