//! A near-dilute strong shock (T₀ = 0, ν₀ = 0.021, E = 1e9 Pa,
//! `experiments/scenes/strong_shock_dilute.toml`) in hybrid mode: ρ₁/ρ₀ and
//! U_s/u_w from the slab profiles (`observe::shock`) within 5 % of the
//! theory module's strong-shock solution (Eqs. 39–44), which at this ν₀ is
//! already below the ideal-gas 4 and 4/3 (3.28 and 1.44), and 3T₁/u_w²
//! within 3 % of the theory's 0.998 (Eq. 45). The last check fails with the
//! biased per-bin temperature or the piston-half plateau window that
//! `observe::shock` used before (0.94–0.95).

use softgran::derived::Derived;
use softgran::engine::event_driver::run_event;
use softgran::scene::Scene;

#[test]
fn dilute_strong_shock_matches_the_theory() {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/experiments/scenes/strong_shock_dilute.toml"
    );
    let scene = Scene::load(std::path::Path::new(path), &[]).unwrap();
    let d = Derived::new(&scene);
    let system = softgran::init::initial_state(&scene, &d, path).unwrap();
    let s = run_event(&scene, &d, system, path, None).unwrap();
    let shock = s.shock.expect("a shock front is found");
    let pi = d.piston_parameter.unwrap();
    let theory =
        softgran::theory::shock::strong_shock(d.volume_fraction, pi, Default::default()).unwrap();
    eprintln!(
        "rho1/rho0 = {:.4} ± {:.4} (theory {:.4}), Us/uw = {:.4} ± {:.4} (theory {:.4}), 3T1/uw^2 = {:.4} (theory {:.4}), {} samples, piston pressure {:.1} Pa",
        shock.shock_density_ratio,
        shock.shock_density_ratio_stderr,
        theory.density_ratio(),
        shock.shock_speed_ratio,
        shock.shock_speed_ratio_stderr,
        theory.shock_speed_ratio(),
        shock.shock_temperature_ratio,
        theory.temperature_ratio(),
        shock.shock_fit_samples,
        shock.piston_pressure
    );
    assert!(shock.shock_fit_samples >= 10);
    assert!((shock.shock_density_ratio / theory.density_ratio() - 1.0).abs() < 0.05);
    assert!((shock.shock_speed_ratio / theory.shock_speed_ratio() - 1.0).abs() < 0.05);
    assert!((shock.shock_temperature_ratio / theory.temperature_ratio() - 1.0).abs() < 0.03);
}
