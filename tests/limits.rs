//! Known limits: the hybrid tends to hard spheres as T* → 0 (DESIGN.md §1).
//! At T* = 1e-10 contacts last 1e-4 of a free time (t_c/t_f ≈ 2e-4 at
//! ν = 0.3), so z and the collision rate must agree with hard mode within
//! their statistical errors (the soft corrections, ∝ T*^{2/5} ≈ 1e-4, are
//! far below them).

use softgran::derived::Derived;
use softgran::engine::event_driver::run_event;
use softgran::scene::Scene;

fn run(mode: &str) -> softgran::engine::event_driver::EventSummary {
    let overrides = [
        "box.n_particles=1500".to_string(),
        "box.volume_fraction=0.3".to_string(),
        "initial.temperature_star=1e-10".to_string(),
        "initial.seed=8".to_string(),
        format!("engine.mode=\"{mode}\""),
        "run.equilibrate={ free_times = 3 }".to_string(),
        "run.duration={ free_times = 20 }".to_string(),
    ];
    let scene = Scene::from_toml_str("version = 1", "limit.toml", &overrides).unwrap();
    let d = Derived::new(&scene);
    let system = softgran::init::initial_state(&scene, &d, "limit.toml").unwrap();
    run_event(&scene, &d, system, "limit.toml", None).unwrap()
}

#[test]
fn hybrid_tends_to_hard_spheres() {
    let hard = run("hard");
    let hybrid = run("hybrid");
    eprintln!(
        "z: hard {:.4} ± {:.4}, hybrid {:.4} ± {:.4}; t_f: hard {:.5e} ± {:.1e}, hybrid {:.5e} ± {:.1e}; psi hybrid {:.6}",
        hard.z,
        hard.z_stderr,
        hybrid.z,
        hybrid.z_stderr,
        hard.mean_free_time,
        hard.mean_free_time_stderr,
        hybrid.mean_free_time,
        hybrid.mean_free_time_stderr,
        hybrid.psi
    );
    let z_sigma = (hard.z_stderr.powi(2) + hybrid.z_stderr.powi(2)).sqrt();
    assert!(
        (hard.z - hybrid.z).abs() < 3.0 * z_sigma,
        "z differs by more than 3 sigma"
    );
    let tf_sigma =
        (hard.mean_free_time_stderr.powi(2) + hybrid.mean_free_time_stderr.powi(2)).sqrt();
    assert!((hard.mean_free_time - hybrid.mean_free_time).abs() < 3.0 * tf_sigma);
    // The stored elastic energy vanishes: psi − 3/2 ≈ 12 ν J/T* is ~1e-5 here.
    assert!((hybrid.psi - 1.5).abs() < 1e-3);
}
