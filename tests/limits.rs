//! Known limits: the hybrid tends to hard spheres as T* → 0 (DESIGN.md §1),
//! and to DEM at a small step on the same initial state.
//!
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
        hard.contact.mean_free_time,
        hard.contact.mean_free_time_stderr,
        hybrid.contact.mean_free_time,
        hybrid.contact.mean_free_time_stderr,
        hybrid.psi
    );
    let z_sigma = (hard.z_stderr.powi(2) + hybrid.z_stderr.powi(2)).sqrt();
    assert!(
        (hard.z - hybrid.z).abs() < 3.0 * z_sigma,
        "z differs by more than 3 sigma"
    );
    let tf_sigma = (hard.contact.mean_free_time_stderr.powi(2)
        + hybrid.contact.mean_free_time_stderr.powi(2))
    .sqrt();
    assert!((hard.contact.mean_free_time - hybrid.contact.mean_free_time).abs() < 3.0 * tf_sigma);
    // The stored elastic energy vanishes: psi − 3/2 ≈ 12 ν J/T* is ~1e-5 here.
    assert!((hybrid.psi - 1.5).abs() < 1e-3);
}

/// Hybrid and DEM at a small step (n = n_sub = 500) on the same initial
/// state, fixed energy (no rescale), ν = 0.2, T* = 1e-3: z, ψ, the mean
/// contact duration and the mean free time agree within 3 standard errors.
#[test]
fn hybrid_agrees_with_dem_at_a_small_step() {
    let overrides = |mode: &str| {
        [
            "box.n_particles=1000".to_string(),
            "box.volume_fraction=0.2".to_string(),
            "initial.temperature_star=1e-3".to_string(),
            "initial.rescale=false".to_string(),
            "initial.seed=12".to_string(),
            format!("engine.mode=\"{mode}\""),
            "engine.substeps=500".to_string(),
            "engine.dem_steps_per_contact=500".to_string(),
            "run.equilibrate={ free_times = 3 }".to_string(),
            "run.duration={ free_times = 12 }".to_string(),
        ]
    };
    let scene = |mode: &str| {
        Scene::from_toml_str("version = 1", "dem_limit.toml", &overrides(mode)).unwrap()
    };
    let hybrid_scene = scene("hybrid");
    let d = Derived::new(&hybrid_scene);
    let system = softgran::init::initial_state(&hybrid_scene, &d, "dem_limit.toml").unwrap();
    let hybrid = run_event(&hybrid_scene, &d, system.clone(), "dem_limit.toml", None).unwrap();
    let dem_scene = scene("dem");
    let options = softgran::engine::driver::RunOptions {
        threads: Some(1),
        progress: false,
        output: None,
    };
    let dem = softgran::engine::driver::run_dem(&dem_scene, &d, system, "dem_limit.toml", options)
        .unwrap();
    eprintln!(
        "z {:.4} ± {:.4} vs {:.4} ± {:.4}; psi {:.5} ± {:.5} vs {:.5} ± {:.5}; t_c {:.5e} vs {:.5e}; t_f {:.5e} vs {:.5e}; T* {:.4e} vs {:.4e}",
        hybrid.z,
        hybrid.z_stderr,
        dem.z,
        dem.z_stderr,
        hybrid.psi,
        hybrid.psi_stderr,
        dem.psi,
        dem.psi_stderr,
        hybrid.contact.mean_contact_duration,
        dem.contact.mean_contact_duration,
        hybrid.contact.mean_free_time,
        dem.contact.mean_free_time,
        hybrid.t_star,
        dem.t_star
    );
    let within =
        |a: f64, sa: f64, b: f64, sb: f64| (a - b).abs() < 3.0 * (sa * sa + sb * sb).sqrt();
    assert!(within(hybrid.z, hybrid.z_stderr, dem.z, dem.z_stderr), "z");
    assert!(
        within(hybrid.psi, hybrid.psi_stderr, dem.psi, dem.psi_stderr),
        "psi"
    );
    // DEM counts durations in whole steps of t_c/500: a bias below 1/500.
    assert!(
        (hybrid.contact.mean_contact_duration / dem.contact.mean_contact_duration - 1.0).abs()
            < 3.0 * hybrid.contact.mean_contact_duration_stderr
                / hybrid.contact.mean_contact_duration
                + 2e-3,
        "t_c"
    );
    assert!(
        within(
            hybrid.contact.mean_free_time,
            hybrid.contact.mean_free_time_stderr,
            dem.contact.mean_free_time,
            dem.contact.mean_free_time_stderr
        ),
        "t_f"
    );
    // The contact-duration histograms (units of t_c(v_c), merged to bins of
    // 0.1 = 50 DEM steps so that whole-step durations do not alias) agree by
    // a two-sample χ² test at p = 0.001. Both runs start from one state and
    // stay correlated over 15 t_f (measured: χ² = 2.0 on 24 dof), so this is
    // stricter than a test of independent samples.
    let h = hybrid.contact.duration_histogram.as_ref().unwrap();
    let g = dem.contact.duration_histogram.as_ref().unwrap();
    let (chi2, dof) = two_sample_chi2(&merge(&h.counts, 4), &merge(&g.counts, 4));
    let crit = chi2_quantile_999(dof);
    eprintln!("duration histograms: chi2 = {chi2:.1} on {dof} dof (p = 0.001 at {crit:.1})");
    assert!(dof >= 5, "too few populated bins: {dof}");
    assert!(
        chi2 < crit,
        "duration histograms differ: chi2 {chi2} > {crit}"
    );
}

/// Sums of `k` neighbouring bins.
fn merge(counts: &[u64], k: usize) -> Vec<u64> {
    counts.chunks(k).map(|c| c.iter().sum()).collect()
}

/// Two-sample χ² of histograms `a`, `b` with different totals (bins with
/// fewer than 10 entries in total are pooled with their neighbours first):
/// (χ², degrees of freedom = pooled bins − 1).
fn two_sample_chi2(a: &[u64], b: &[u64]) -> (f64, usize) {
    let mut pooled: Vec<(f64, f64)> = Vec::new();
    let mut acc = (0.0, 0.0);
    for (&x, &y) in a.iter().zip(b) {
        acc.0 += x as f64;
        acc.1 += y as f64;
        if acc.0 + acc.1 >= 10.0 {
            pooled.push(acc);
            acc = (0.0, 0.0);
        }
    }
    if let Some(last) = pooled.last_mut() {
        last.0 += acc.0;
        last.1 += acc.1;
    }
    let na: f64 = pooled.iter().map(|p| p.0).sum();
    let nb: f64 = pooled.iter().map(|p| p.1).sum();
    let chi2 = pooled
        .iter()
        .map(|&(x, y)| ((nb / na).sqrt() * x - (na / nb).sqrt() * y).powi(2) / (x + y))
        .sum();
    (chi2, pooled.len() - 1)
}

/// χ² quantile at p = 0.001 (Wilson–Hilferty, z = 3.090).
fn chi2_quantile_999(dof: usize) -> f64 {
    let k = dof as f64;
    k * (1.0 - 2.0 / (9.0 * k) + 3.090 * (2.0 / (9.0 * k)).sqrt()).powi(3)
}
