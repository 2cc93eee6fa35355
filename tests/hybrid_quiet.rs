//! Quiet isolated pairs skip only predictions that cannot find anything:
//! the trajectory with and without them is the same bit for bit.

use softgran::derived::Derived;
use softgran::engine::{ContactModel, EventEngine};
use softgran::scene::Scene;

fn run(quiet: bool, nu: f64, t_star: f64) -> (Vec<u64>, usize, u64) {
    let text = format!(
        "version = 1\n[box]\nn_particles = 600\nvolume_fraction = {nu}\n[initial]\ntemperature_star = {t_star}\nseed = 11"
    );
    let scene = Scene::from_toml_str(&text, "quiet.toml", &[]).unwrap();
    let d = Derived::new(&scene);
    let system = softgran::init::initial_state(&scene, &d, "quiet.toml").unwrap();
    let mut engine: EventEngine =
        EventEngine::new(system, ContactModel::Hybrid { substeps: 30 }).unwrap();
    engine.set_quiet_pairs(quiet);
    engine.run_until(8.0 * d.mean_free_time).unwrap();
    let s = engine.snapshot();
    let bits = s
        .positions
        .iter()
        .chain(&s.velocities)
        .flat_map(|v| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>())
        .collect();
    (
        bits,
        engine.take_records().len(),
        engine.statistics().pair_checks,
    )
}

#[test]
fn quiet_pairs_change_nothing_but_the_cost() {
    for (nu, t_star) in [(0.1, 1e-6), (0.3, 1e-6), (0.3, 1e-3)] {
        let (quiet, contacts_q, predictions_q) = run(true, nu, t_star);
        let (plain, contacts_p, predictions_p) = run(false, nu, t_star);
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
