//! Validation: z and ψ of the Hertz fluid at one cheap state (ν = 0.2,
//! T* = 1e-3, hybrid, N = 500) against the perturbation theory, with the
//! theory's known error stated rather than hidden in a loose tolerance.
//!
//! The first-order (Gibbs–Bogoliubov) theory underestimates the softening at
//! low density (sheet §7.4, §9 caveat 3): the exact second-virial slopes are
//! (z−1)/ν → B_z = 12∫₀¹(1 − e^{−u/T*}) s² ds and
//! (ψ−3/2)/ν → B_ψ = 12∫₀¹(u/T*) e^{−u/T*} s² ds, u = (1−s)^{5/2}, while the
//! theory's slopes are smaller in the softening (B_ψ by about 20 % as T* → 0).
//! So:
//!
//! * **z**: the theory minus its expected overestimate m_z = ν g(ν)
//!   |B_z − B_z,theory| (the dilute deficit carried to ν by the PY contact
//!   value g(ν); 0.039 here, 1.8 % of z), within 3σ + m_z/2. The factor 1/2
//!   is the uncertainty of carrying the dilute deficit to ν = 0.2: in the
//!   quick table of `notes/equation_of_state.md` the measured
//!   z_theory − z is 0.8–1.34 times m_z at T* = 1e-3 and 1e-2 for
//!   ν = 0.1–0.4 (here 1.46 ± 0.25).
//! * **ψ − 3/2**: the theory's value times the exact dilute ratio
//!   R = B_ψ / B_ψ,theory (1.198 at T* = 1e-3), within 3σ + 5 % of ψ_theory − 3/2.
//!   The 5 % is evidence, not a guess: in `notes/equation_of_state.md` the
//!   measured ratio (ψ − 3/2)/(ψ_theory − 3/2) at T* ≤ 1e-3 stays between
//!   1.14 and 1.21 for ν = 0.1–0.4, within 5 % of R (1.198 at 1e-3, 1.225 at
//!   1e-4); here 1.157 ± 0.015. At T* = 1e-2 it falls with ν (1.10 to 1.01
//!   against R = 1.128), so this test stays at T* = 1e-3. The test also
//!   asserts that the theory is *below* the measurement by more than 3σ
//!   (caveat 3 seen, not only tolerated).

use softgran::derived::Derived;
use softgran::engine::event_driver::run_event;
use softgran::quadrature::GaussLegendre;
use softgran::scene::Scene;
use softgran::theory::eos::{Derivative, compressibility_and_energy_ratio};
use softgran::theory::hard_sphere;

/// ∫₀¹ f(s) ds over s = 1 − y²: the u = (1−s)^{5/2} = y⁵ kernels become analytic in y.
fn over_s(f: impl Fn(f64, f64) -> f64) -> f64 {
    GaussLegendre::order24().integrate_composite(0.0, 1.0, 200, |y| {
        let s = 1.0 - y * y;
        2.0 * y * f(s, y.powi(5))
    })
}

/// Exact dilute slopes (B_z, B_ψ) at T* (sheet §7.4).
fn exact_dilute_slopes(t_star: f64) -> (f64, f64) {
    let bz = over_s(|s, u| 12.0 * (1.0 - (-u / t_star).exp()) * s * s);
    let bpsi = over_s(|s, u| 12.0 * (u / t_star) * (-u / t_star).exp() * s * s);
    (bz, bpsi)
}

/// The theory's dilute slopes at T*: (z−1)/ν and (ψ−3/2)/ν at ν = 1e-6 and
/// 2e-6, extrapolated linearly to ν = 0 (the third-virial term 10ν would
/// otherwise shift B_z by 1e-5 at ν = 1e-6).
fn theory_dilute_slopes(t_star: f64) -> (f64, f64) {
    let slopes = |nu: f64| {
        let (z, psi) = compressibility_and_energy_ratio(nu, t_star, Derivative::Envelope).unwrap();
        ((z - 1.0) / nu, (psi - 1.5) / nu)
    };
    let (a, b) = (slopes(1e-6), slopes(2e-6));
    (2.0 * a.0 - b.0, 2.0 * a.1 - b.1)
}

#[test]
fn dilute_slopes_match_the_sheet() {
    // Sheet §7.4, leading order in T*: B_z → 4 − 10.65 T*^{2/5}, B_ψ → 4.259 T*^{2/5};
    // theory 4 − 8.57 T*^{2/5} and 3.429 T*^{2/5}. At T* = 1e-8 the next order is < 1e-3.
    let t: f64 = 1e-8;
    let a = t.powf(0.4);
    let (bz, bpsi) = exact_dilute_slopes(t);
    let (tz, tpsi) = theory_dilute_slopes(t);
    assert!(((4.0 - bz) / a - 10.65).abs() < 0.02, "B_z {bz}");
    assert!((bpsi / a - 4.259).abs() < 0.01, "B_psi {bpsi}");
    assert!(((4.0 - tz) / a - 8.57).abs() < 0.02, "theory B_z {tz}");
    assert!((tpsi / a - 3.429).abs() < 0.01, "theory B_psi {tpsi}");
}

#[test]
fn hybrid_z_and_psi_against_the_theory_with_its_known_error() {
    let (nu, t_target) = (0.2, 1e-3);
    let overrides = [
        "box.n_particles=500".to_string(),
        format!("box.volume_fraction={nu}"),
        format!("initial.temperature_star={t_target}"),
        "initial.seed=3".to_string(),
        "engine.mode=\"hybrid\"".to_string(),
        "run.equilibrate={ free_times = 5 }".to_string(),
        "run.duration={ free_times = 60 }".to_string(),
    ];
    let scene = Scene::from_toml_str("version = 1", "eos.toml", &overrides).unwrap();
    let d = Derived::new(&scene);
    let system = softgran::init::initial_state(&scene, &d, "eos.toml").unwrap();
    let s = run_event(&scene, &d, system, "eos.toml", None).unwrap();
    let t = s.t_star;
    let (z_th, psi_th) = compressibility_and_energy_ratio(nu, t, Derivative::Envelope).unwrap();
    let (bz, bpsi) = exact_dilute_slopes(t);
    let (tz, tpsi) = theory_dilute_slopes(t);
    let g = hard_sphere::contact_value_py(nu);
    let margin_z = nu * g * (bz - tz).abs();
    let ratio = bpsi / tpsi;
    let expected_dpsi = ratio * (psi_th - 1.5);
    eprintln!(
        "T* = {t:.4e}: z = {:.4} ± {:.4} (theory {z_th:.4}, margin {margin_z:.4}); \
         psi - 3/2 = {:.5} ± {:.5} (theory {:.5}, x R = {ratio:.4} -> {expected_dpsi:.5}; \
         measured/theory {:.4}); B_z {bz:.4} vs {tz:.4}, B_psi {bpsi:.4} vs {tpsi:.4}; \
         drift {:.1e}, {:.2} s",
        s.z,
        s.z_stderr,
        s.psi - 1.5,
        s.psi_stderr,
        psi_th - 1.5,
        (s.psi - 1.5) / (psi_th - 1.5),
        s.energy_relative_drift,
        s.wall_seconds
    );
    assert!((t / t_target - 1.0).abs() < 0.02, "rescaled T* {t}");
    assert!(s.z_stderr > 0.0 && s.psi_stderr > 0.0);
    assert!(
        (s.z - (z_th - margin_z)).abs() <= 3.0 * s.z_stderr + 0.5 * margin_z,
        "z {} ± {} vs theory {z_th} − deficit {margin_z}",
        s.z,
        s.z_stderr
    );
    let dpsi = s.psi - 1.5;
    assert!(
        (dpsi - expected_dpsi).abs() <= 3.0 * s.psi_stderr + 0.05 * (psi_th - 1.5),
        "psi - 3/2 = {dpsi} ± {} vs R x theory {expected_dpsi}",
        s.psi_stderr
    );
    assert!(
        dpsi - (psi_th - 1.5) > 3.0 * s.psi_stderr,
        "caveat 3: theory psi - 3/2 = {} should be below the measured {dpsi} ± {}",
        psi_th - 1.5,
        s.psi_stderr
    );
}
