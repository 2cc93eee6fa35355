//! Regression: a round-off loop at one instant in hybrid mode.
//!
//! Root cause: two members of two different pair clusters touched; the
//! merge cut both drifts, and the cut's velocity correction made the new
//! pair (opened at exactly zero overlap) recede, so the very step that
//! merged them ended the new contact at once and split the cluster again.
//! The opening kicks then made the pair approach, the same touch was
//! predicted at the same instant, and so on for ever (the engine stopped
//! with "events at one instant"). Fix: a contact cannot end at the instant
//! it was opened (`cluster::step_cluster`).

use softgran::derived::Derived;
use softgran::engine::{ContactModel, EventEngine};
use softgran::scene::Scene;

#[test]
fn merged_pair_clusters_do_not_loop() {
    // The state point and seed where the loop first appeared.
    let text = "version = 1\n[box]\nn_particles = 4000\nvolume_fraction = 0.3\n[initial]\ntemperature_star = 1e-4\nseed = 1";
    let scene = Scene::from_toml_str(text, "loop.toml", &[]).unwrap();
    let d = Derived::new(&scene);
    let system = softgran::init::initial_state(&scene, &d, "loop.toml").unwrap();
    let mut engine: EventEngine =
        EventEngine::new(system, ContactModel::Hybrid { substeps: 50 }).unwrap();
    engine.run_until(2.0 * d.mean_free_time).unwrap();
    engine.check_finite().unwrap();
    let stats = engine.statistics();
    assert!(stats.cluster_merges > 0, "the run must exercise merges");
    assert!(
        stats.longest_same_time_run < 100,
        "{} events at one instant",
        stats.longest_same_time_run
    );
}
