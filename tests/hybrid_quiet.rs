//! Quiet windows (isolated pairs, wall contacts, clusters of several
//! contacts) skip only predictions that cannot find anything:
//! the trajectory with and without them is the same bit for bit.

mod common_hybrid;

use common_hybrid::SameRun;
use softgran::derived::Derived;
use softgran::engine::{ContactModel, EventEngine, EventStatistics};
use softgran::scene::Scene;

/// A gas of `n` particles at (ν, T*), one seed, run for `free_times` t_f:
/// the final state's bits, the contact count, the statistics.
struct Gas {
    n: usize,
    nu: f64,
    t_star: f64,
    seed: u64,
    substeps: u32,
    free_times: f64,
}

fn run(quiet: bool, gas: &Gas) -> (Vec<u64>, usize, EventStatistics) {
    let text = format!(
        "version = 1\n[box]\nn_particles = {}\nvolume_fraction = {}\n[initial]\ntemperature_star = {}\nseed = {}",
        gas.n, gas.nu, gas.t_star, gas.seed
    );
    let scene = Scene::from_toml_str(&text, "quiet.toml", &[]).unwrap();
    let d = Derived::new(&scene);
    let system = softgran::init::initial_state(&scene, &d, "quiet.toml").unwrap();
    let model = ContactModel::Hybrid {
        substeps: gas.substeps,
    };
    let mut engine: EventEngine = EventEngine::new(system, model).unwrap();
    engine.set_quiet_pairs(quiet);
    engine.run_until(gas.free_times * d.mean_free_time).unwrap();
    let s = engine.snapshot();
    let bits = s
        .positions
        .iter()
        .chain(&s.velocities)
        .flat_map(|v| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>())
        .collect();
    let contacts = engine.take_records().len();
    (bits, contacts, engine.statistics().clone())
}

#[test]
fn quiet_pairs_change_nothing_but_the_cost() {
    for (nu, t_star) in [(0.1, 1e-6), (0.3, 1e-6), (0.3, 1e-3)] {
        let gas = Gas {
            n: 600,
            nu,
            t_star,
            seed: 11,
            substeps: 30,
            free_times: 8.0,
        };
        let (quiet, contacts_q, stats_q) = run(true, &gas);
        let (plain, contacts_p, stats_p) = run(false, &gas);
        // Pairs visited (checked, or skipped by a near-miss table, which
        // also serves the run without quiet pairs).
        let visited = |s: &EventStatistics| s.pair_checks + s.pair_checks_skipped;
        let (predictions_q, predictions_p) = (visited(&stats_q), visited(&stats_p));
        let many = stats_q.quiet_many;
        // Clusters of several contacts went quiet too (the energy-bound
        // margin of `try_quiet_many`), so the identity covers them (not at
        // T* = 1e-3, where the margins exceed the grid's slack).
        assert!(
            nu < 0.2 || t_star > 1e-4 || many > 0,
            "nu {nu} T* {t_star}: no multi-contact cluster went quiet"
        );
        assert!(contacts_q > 1000, "enough contacts to matter: {contacts_q}");
        assert_eq!(contacts_q, contacts_p);
        assert!(quiet == plain, "nu {nu} T* {t_star}: trajectories differ");
        // At T* = 1e-3 the quiet margin exceeds the grid's slack for most
        // contacts: no saving is promised there, only identity.
        assert!(
            t_star > 1e-4 || predictions_q < predictions_p / 2,
            "quiet pairs should save most pair checks: {predictions_q} vs {predictions_p}"
        );
    }
}

/// Everything a run exposes, for comparing two runs.
struct Outcome {
    same: SameRun,
    virial: f64,
    wall_impulse: [f64; 6],
}

/// A run in many short pieces (each end is a point where integrated-ahead
/// quiet sub-steps must be committed exactly), with re-basings, a
/// temperature rescale and a stretch of `run_pair_touches` (re-basing
/// checked after every event) on the way.
fn run_in_pieces(text: &str, quiet: bool, plans: bool, substeps: u32) -> Outcome {
    let (d, system) = common_hybrid::scene_state(text);
    let mut engine: EventEngine =
        EventEngine::new(system, ContactModel::Hybrid { substeps }).unwrap();
    engine.set_quiet_pairs(quiet);
    engine.set_quiet_plans(plans);
    let t_f = d.mean_free_time;
    let mut records = Vec::new();
    for k in 1..=60 {
        engine.run_until(0.1 * k as f64 * t_f).unwrap();
        records.extend(engine.take_records());
        if k == 30 {
            let t = engine.snapshot().temperature();
            engine.rescale_temperature(1.01 * t).unwrap();
        }
    }
    engine.run_pair_touches(engine.len() as u64 * 3).unwrap();
    records.extend(engine.take_records());
    let t = engine.time();
    for k in 1..=20 {
        engine.run_until(t + 0.2 * k as f64 * t_f).unwrap();
        records.extend(engine.take_records());
    }
    assert!(engine.statistics().rebases > 0, "{:?}", engine.statistics());
    Outcome {
        same: SameRun::of(&engine, records),
        virial: engine.virial(),
        wall_impulse: engine.wall_impulse(),
    }
}

/// The two runs agree bit for bit on the trajectory, every contact record
/// and the counts; the virial and wall impulses to round-off.
fn assert_same(a: &Outcome, b: &Outcome, what: &str) {
    a.same.assert_same(&b.same, 500, what);
    let scale = a.virial.abs().max(b.virial.abs());
    assert!(
        (a.virial - b.virial).abs() <= 1e-12 * scale,
        "{what}: virial {} vs {}",
        a.virial,
        b.virial
    );
    let scale = a.wall_impulse.iter().map(|x| x.abs()).fold(0.0, f64::max);
    for w in 0..6 {
        assert!(
            (a.wall_impulse[w] - b.wall_impulse[w]).abs() <= 1e-12 * scale,
            "{what}: wall {w}: {:?} vs {:?}",
            a.wall_impulse,
            b.wall_impulse
        );
    }
}

/// Quiet sub-steps are integrated ahead without calendar events
/// (`engine::cluster::QuietPlan`) and committed whenever anything needs the
/// members' state. Against the same quiet clusters stepped event by event,
/// and against no quiet clusters at all, the trajectory, every contact
/// record and the sub-step count are the same bit for bit, in periodic,
/// walled and piston boxes. Only the order in which the quiet pairs' virial
/// and wall impulses enter the engine's sums differs, so those agree to
/// round-off.
///
/// (Until session 3 the walled boxes differed from no quiet clusters: a
/// quiet pair within reach of a wall while receding from it was not seen
/// as a candidate, and was kicked into the wall unpredicted. The wall-touch
/// distance check made this run stop; `cluster::quiet_scan` now treats a
/// wall within reach as a candidate.)
#[test]
fn quiet_sub_steps_integrated_ahead_change_nothing() {
    let periodic = |nu: f64, t_star: f64| {
        format!(
            "version = 1\n[box]\nn_particles = 400\nvolume_fraction = {nu}\n[initial]\ntemperature_star = {t_star}\nseed = 7"
        )
    };
    let walled = "version = 1\n[box]\nn_particles = 400\nvolume_fraction = 0.15\nboundary = [\"walls\", \"periodic\", \"walls\"]\n[initial]\ntemperature_star = 1e-7\nseed = 9".to_string();
    let piston = "version = 1\n[material]\nradius = 0.5e-3\ndensity = 2500.0\nyoungs_modulus = 1.0e9\npoisson_ratio = 0.3\n[box]\nn_particles = 300\nlengths = [0.006, 0.006, 0.060]\nboundary = [\"periodic\", \"periodic\", \"walls\"]\n[piston]\naxis = \"z\"\nspeed = 0.02\n[initial]\ntemperature_star = 1e-6\nseed = 3".to_string();
    for (text, substeps) in [
        (periodic(0.1, 1e-8), 50),
        (periodic(0.3, 1e-5), 30),
        (walled, 40),
        (piston, 30),
    ] {
        let ahead = run_in_pieces(&text, true, true, substeps);
        let stepped = run_in_pieces(&text, true, false, substeps);
        assert_same(&ahead, &stepped, &text);
        let plain = run_in_pieces(&text, false, false, substeps);
        assert_same(&ahead, &plain, &text);
    }
}

/// Quiet windows of clusters of several contacts at the scenes' floor of
/// sub-steps (where the energy bound is read least accurately) and at a
/// density where contacts often end inside a cluster that stays connected
/// (the ended pair must then be re-certified: review, session 6): the
/// trajectory is the same bit for bit with and without quiet windows.
#[test]
fn many_contact_quiet_windows_change_nothing() {
    let mut windows = 0;
    for substeps in [5, 20] {
        for seed in 1..=3 {
            let gas = Gas {
                n: 2000,
                nu: 0.35,
                t_star: 1e-6,
                seed,
                substeps,
                free_times: 3.0,
            };
            let (quiet, _, stats) = run(true, &gas);
            let (plain, _, _) = run(false, &gas);
            let many = stats.quiet_many;
            assert!(
                quiet == plain,
                "substeps {substeps}, seed {seed}: trajectories differ"
            );
            windows += many;
        }
    }
    assert!(windows > 0, "no cluster of several contacts went quiet");
}
