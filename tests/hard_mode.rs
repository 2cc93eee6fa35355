//! Hard mode against the hard-sphere equation of state and the exact
//! collision rate.
//!
//! Reference: Kolafa, Labík & Malijevský (2004), Phys. Chem. Chem. Phys. 6,
//! 2335: z = (1 + ν + ν² − (2/3)ν³(1 + ν)) / (1 − ν)³, accurate to ~1e-4 in
//! the fluid. The collision rate per particle of hard spheres is exactly
//! ω = 4√π n σ² g √T with g = (z − 1)/(4ν) (virial theorem), σ = 2R.

mod common;

use softgran::derived::Derived;
use softgran::engine::{ContactModel, EventEngine};
use softgran::scene::Scene;

fn klm(nu: f64) -> f64 {
    (1.0 + nu + nu * nu - 2.0 / 3.0 * nu.powi(3) * (1.0 + nu)) / (1.0 - nu).powi(3)
}

struct Measured {
    z: f64,
    z_stderr: f64,
    rate_ratio: f64,
    blocks: usize,
}

fn measure(
    nu: f64,
    n: usize,
    placement: &str,
    melt: u64,
    blocks: usize,
    per_block: u64,
) -> Measured {
    let text = format!(
        "version = 1\n[box]\nn_particles = {n}\nvolume_fraction = {nu}\n[initial]\nplacement = \"{placement}\"\nseed = 5\n[engine]\nmode = \"hard\""
    );
    let scene = Scene::from_toml_str(&text, "hard.toml", &[]).unwrap();
    let derived = Derived::new(&scene);
    let system = softgran::init::initial_state(&scene, &derived, "hard.toml").unwrap();
    let temperature = system.temperature();
    let mass = system.constants.mass;
    let mut engine: EventEngine = EventEngine::new(system, ContactModel::Hard).unwrap();
    // Melt / equilibrate.
    engine.run_pair_touches(melt * n as u64 / 2).unwrap();
    let mut zs = Vec::new();
    let mut collisions = 0u64;
    let t_start = engine.time();
    for _ in 0..blocks {
        let w0 = engine.virial();
        let c0 = engine.statistics().pair_touches;
        let t0 = engine.time();
        engine.run_pair_touches(per_block * n as u64 / 2).unwrap();
        let dt = engine.time() - t0;
        zs.push(1.0 + (engine.virial() - w0) / (3.0 * n as f64 * mass * temperature * dt));
        collisions += engine.statistics().pair_touches - c0;
    }
    engine.check_finite().unwrap();
    let elapsed = engine.time() - t_start;
    let z = zs.iter().sum::<f64>() / blocks as f64;
    let var = zs.iter().map(|x| (x - z).powi(2)).sum::<f64>() / (blocks as f64 - 1.0);
    let radius = derived.constants.radius;
    let number_density = n as f64 / scene.box_lengths().iter().product::<f64>();
    let g = (z - 1.0) / (4.0 * nu);
    let sigma = 2.0 * radius;
    let omega =
        4.0 * std::f64::consts::PI.sqrt() * number_density * sigma * sigma * g * temperature.sqrt();
    let measured_rate = 2.0 * collisions as f64 / (n as f64 * elapsed);
    Measured {
        z,
        z_stderr: (var / blocks as f64).sqrt(),
        rate_ratio: measured_rate / omega,
        blocks,
    }
}

#[test]
fn quick_equation_of_state_at_nu_03() {
    let m = measure(0.3, 1000, "random", 20, 10, 20);
    let want = klm(0.3);
    eprintln!(
        "nu 0.3: z = {} +- {} (KLM {want}), rate ratio {}",
        m.z, m.z_stderr, m.rate_ratio
    );
    assert!(
        (m.z - want).abs() < 3.0 * m.z_stderr + 0.01 * want,
        "z {} vs {want}",
        m.z
    );
    assert!(
        (m.rate_ratio - 1.0).abs() < 0.01,
        "collision rate / exact {}",
        m.rate_ratio
    );
    assert_eq!(m.blocks, 10);
}

/// Slow: `cargo test --release --test hard_mode -- --ignored`.
#[test]
#[ignore]
fn equation_of_state_within_0_2_percent_of_klm() {
    for (nu, placement) in [(0.1, "random"), (0.3, "random"), (0.45, "lattice")] {
        let m = measure(nu, 4000, placement, 50, 20, 50);
        let want = klm(nu);
        eprintln!(
            "nu {nu}: z = {} +- {} (KLM {want}), rate ratio {}",
            m.z, m.z_stderr, m.rate_ratio
        );
        assert!(
            (m.z - want).abs() < 3.0 * m.z_stderr,
            "nu {nu}: z {} +- {} vs {want}",
            m.z,
            m.z_stderr
        );
        assert!(
            (m.z - want).abs() < 0.002 * want,
            "nu {nu}: z {} vs {want}",
            m.z
        );
        assert!(
            (m.rate_ratio - 1.0).abs() < 0.01,
            "nu {nu}: rate ratio {}",
            m.rate_ratio
        );
    }
}
