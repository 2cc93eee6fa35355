//! The paper's contact-time argument at one cheap state (ν = 0.1,
//! T* = 1e-6), measured in hybrid mode: the mean contact duration against
//! the exact Maxwell–Boltzmann flux average of the Hertz duration (within 3
//! standard errors), and t_c/t_f against Eq. 26 with its exact constant
//! (within 5 %).
//!
//! Physics note (why the first comparison needs more than t_c(v_n)): an
//! oblique Hertz contact lasts less than the head-on t_c(v_n) of its normal
//! speed, by an amount of order δ_m/R (at 2 m/s on the paper's material:
//! −0.17 %, −0.79 %, −3.1 % for impact parameters 0.5R, R, 1.6R, from an
//! independent high-resolution integration). At T* = 1e-6 this shifts the
//! mean by about −0.3 %, three times the statistical error of the
//! measurement, so the flux average of t_c(v_n) (the paper's argument and
//! `theory::contact_time`) is 3σ off. The exact reference is therefore the
//! flux average of the exact oblique duration: relative speeds weighted by
//! v³ e^{−v²/4T}, impact parameters uniform in b², each contact integrated
//! here by an independent fourth-order Runge–Kutta in the collision plane.

use softgran::derived::Derived;
use softgran::engine::event_driver::run_event;
use softgran::scene::Scene;

#[test]
fn contact_time_matches_the_flux_average_and_eq26() {
    let overrides = [
        "box.n_particles=1500".to_string(),
        "box.volume_fraction=0.1".to_string(),
        "initial.temperature_star=1e-6".to_string(),
        "initial.seed=4".to_string(),
        "run.equilibrate={ free_times = 5 }".to_string(),
        "run.duration={ free_times = 40 }".to_string(),
    ];
    let scene = Scene::from_toml_str("version = 1", "contact_time.toml", &overrides).unwrap();
    let d = Derived::new(&scene);
    let system = softgran::init::initial_state(&scene, &d, "contact_time.toml").unwrap();
    let s = run_event(&scene, &d, system, "contact_time.toml", None).unwrap();
    let head_on =
        softgran::theory::contact_time::flux_averaged_contact_time(&d.constants, s.temperature);
    // Control variate: the closed-form flux average of t_c(v_n) plus the
    // Monte Carlo mean of (exact − t_c(v_n)), whose spread is small.
    let (shift, exact_err) = oblique_shift(&d.constants, s.temperature, 10_000);
    let exact = head_on + shift;
    eprintln!(
        "t_c = {:.6e} ± {:.2e} s, oblique flux average {exact:.6e} ± {exact_err:.1e} s, t_c(v_n) flux average {head_on:.6e} s (shift {shift:.3e} s); t_c/t_f = {:.5e} ± {:.1e}, Eq. 26 exact constant {:.5e}, contacts {}",
        s.contact.mean_contact_duration,
        s.contact.mean_contact_duration_stderr,
        s.contact.tc_over_tf,
        s.contact.tc_over_tf_stderr,
        s.tc_over_tf_eq26_exact_constant,
        s.contact.contacts
    );
    assert!(
        s.contact.contacts > 20_000,
        "statistics: {} contacts",
        s.contact.contacts
    );
    assert!(
        (s.contact.mean_contact_duration - exact).abs()
            < 3.0 * (s.contact.mean_contact_duration_stderr.powi(2) + exact_err.powi(2)).sqrt(),
        "t_c {} ± {} vs oblique flux average {exact} ± {exact_err}",
        s.contact.mean_contact_duration,
        s.contact.mean_contact_duration_stderr
    );
    let ratio = s.contact.tc_over_tf / s.tc_over_tf_eq26_exact_constant;
    assert!((ratio - 1.0).abs() < 0.05, "t_c/t_f over Eq. 26: {ratio}");
}

#[test]
fn same_seed_same_summary() {
    let overrides = [
        "box.n_particles=300".to_string(),
        "initial.temperature_star=1e-4".to_string(),
        "run.equilibrate={ free_times = 2 }".to_string(),
        "run.duration={ free_times = 5 }".to_string(),
    ];
    let run = || {
        let scene = Scene::from_toml_str("version = 1", "seed.toml", &overrides).unwrap();
        let d = Derived::new(&scene);
        let system = softgran::init::initial_state(&scene, &d, "seed.toml").unwrap();
        let mut s = serde_json::to_value(run_event(&scene, &d, system, "seed.toml", None).unwrap())
            .unwrap();
        // Wall-clock quantities are the only ones allowed to differ.
        s["wall_seconds"] = serde_json::Value::Null;
        s["statistics"]["loop_seconds"] = serde_json::Value::Null;
        s
    };
    assert_eq!(run(), run());
}

/// Flux-weighted mean of (exact oblique duration − t_c(v_n)) of binary
/// Hertz contacts at granular temperature `t` [m²/s²], by Monte Carlo over
/// `samples` collisions: (mean, its standard error) [s].
fn oblique_shift(c: &softgran::material::MaterialConstants, t: f64, samples: usize) -> (f64, f64) {
    use rand::{Rng, SeedableRng};
    use rand_distr::{Distribution, Gamma};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(2024);
    // v² / (4T) ~ Gamma(2, 1) for a density ∝ v³ e^{−v²/4T}.
    let gamma = Gamma::new(2.0, 1.0).unwrap();
    let sigma = 2.0 * c.radius;
    let law = c.pair;
    let (mut sum, mut sum2) = (0.0, 0.0);
    for _ in 0..samples {
        let v = (4.0 * t * gamma.sample(&mut rng)).sqrt();
        let b = sigma * rng.random::<f64>().sqrt();
        let v_n = v * (1.0 - (b / sigma).powi(2)).sqrt();
        let shift =
            oblique_duration(law.stiffness, law.reduced_mass, sigma, v, b) - law.duration(v_n);
        sum += shift;
        sum2 += shift * shift;
    }
    let n = samples as f64;
    let mean = sum / n;
    let var = (sum2 / n - mean * mean).max(0.0);
    (mean, (var / n).sqrt())
}

/// Exact duration [s] of a contact at relative speed `v` and impact
/// parameter `b`: μ r̈ = k (σ − |r|)^{3/2} r̂ in the collision plane, RK4
/// with 4000 steps over the shorter of t_c(v_n) and the chord time.
fn oblique_duration(k: f64, mu: f64, sigma: f64, v: f64, b: f64) -> f64 {
    let v_n = v * (1.0 - (b / sigma).powi(2)).sqrt();
    if v_n <= 0.0 {
        return 0.0;
    }
    let peak = (1.25 * mu * v_n * v_n / k).powf(0.4);
    let t_c = softgran::hertz::DURATION_CONSTANT * peak / v_n;
    let dt = t_c.min(2.0 * sigma * v_n / (v * v)) / 4000.0;
    let accel = |s: [f64; 4]| -> [f64; 4] {
        let r = s[0].hypot(s[1]);
        let overlap = sigma - r;
        let a = if overlap > 0.0 {
            k * overlap * overlap.sqrt() / mu / r
        } else {
            0.0
        };
        [s[2], s[3], a * s[0], a * s[1]]
    };
    let mut s = [-(sigma * sigma - b * b).sqrt(), b, v, 0.0];
    let mut time = 0.0;
    loop {
        let k1 = accel(s);
        let add = |s: [f64; 4], k: [f64; 4], h: f64| {
            std::array::from_fn::<f64, 4, _>(|i| s[i] + h * k[i])
        };
        let k2 = accel(add(s, k1, 0.5 * dt));
        let k3 = accel(add(s, k2, 0.5 * dt));
        let k4 = accel(add(s, k3, dt));
        let next: [f64; 4] =
            std::array::from_fn(|i| s[i] + dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]));
        let r = next[0].hypot(next[1]);
        if r >= sigma && time > 0.0 {
            // Back along the outgoing radial speed to the exact crossing.
            let radial = (next[0] * next[2] + next[1] * next[3]) / r;
            return time + dt - (r - sigma) / radial;
        }
        s = next;
        time += dt;
    }
}
