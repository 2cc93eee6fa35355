//! Invariants of the theory (proptest): limits and monotonicity.

use proptest::prelude::*;
use softgran::theory::eos::{self, Derivative};
use softgran::theory::{hard_sphere, shock, sound};

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    /// z → z0(ν) and ψ → 3/2 as T* → 0: both deviations vanish like T*^{2/5}.
    #[test]
    fn hard_sphere_limit(nu in 0.01f64..0.6) {
        let z0 = hard_sphere::compressibility_factor(nu);
        let mut previous = f64::INFINITY;
        for &t in &[1e-6, 1e-9, 1e-12] {
            let p = eos::state_point(nu, t, Derivative::Envelope).unwrap();
            let dz = (p.compressibility_factor - z0).abs() / z0;
            let dpsi = p.energy_ratio - 1.5;
            prop_assert!(dpsi > 0.0);
            prop_assert!(dz < previous);
            previous = dz;
            // Deviations bounded by C T*^{2/5} with the dilute-limit size.
            prop_assert!(dz < 60.0 * t.powf(0.4), "dz {dz} at T* {t}");
            prop_assert!(dpsi < 60.0 * t.powf(0.4), "dpsi {dpsi} at T* {t}");
        }
        prop_assert!(previous < 1e-3);
    }

    /// At fixed ν, z decreases with T* over the whole range (checked up to T* = 0.3).
    #[test]
    fn z_decreases_with_t_star(nu in 0.01f64..0.64, log_t in -8.0f64..-1.0, factor in 1.05f64..3.0) {
        let t = 10f64.powf(log_t);
        let a = eos::state_point(nu, t, Derivative::Envelope).unwrap();
        let b = eos::state_point(nu, t * factor, Derivative::Envelope).unwrap();
        prop_assert!(b.compressibility_factor < a.compressibility_factor);
    }

    /// At fixed ν, ψ increases with T* — but only below a maximum at
    /// T*_max(ν): 9.6e-2 at ν = 0.1, 2.9e-2 at 0.4, 1.6e-2 at 0.5, 7.3e-3 at
    /// 0.6 (a property of the theory, checked against a brute-force grid
    /// minimum of F(ζ); see notes/theory.md). So the test stays below 6e-3
    /// with ν ≤ 0.6, and the next test pins the maximum itself.
    #[test]
    fn psi_increases_with_t_star_below_its_maximum(
        nu in 0.01f64..0.6, log_t in -8.0f64..-2.7, factor in 1.05f64..3.0,
    ) {
        let t = 10f64.powf(log_t);
        let a = eos::state_point(nu, t, Derivative::Envelope).unwrap();
        let b = eos::state_point(nu, t * factor, Derivative::Envelope).unwrap();
        prop_assert!(b.energy_ratio > a.energy_ratio);
    }

    /// Dilute shocks: ρ1/ρ0 → 4 and U_s/u_w → 4/3.
    #[test]
    fn dilute_shock(log_pi in -5.0f64..-1.3) {
        let pi = 10f64.powf(log_pi);
        let s = shock::strong_shock(1e-6, pi, Derivative::Envelope).unwrap();
        prop_assert!((s.density_ratio() - 4.0).abs() < 1e-4, "{}", s.density_ratio());
        prop_assert!((s.shock_speed_ratio() - 4.0 / 3.0).abs() < 1e-4);
        prop_assert!((s.temperature_ratio() - 1.0).abs() < 1e-4);
    }

    /// Dilute sound: a² → 5T/3.
    #[test]
    fn dilute_sound(log_t in -8.0f64..-1.0) {
        let t = 10f64.powf(log_t);
        let s = sound::sound_speed(1e-6, t, Derivative::Envelope).unwrap();
        prop_assert!((s.a_over_sqrt_t.powi(2) - 5.0 / 3.0).abs() < 1e-4);
        prop_assert!((sound::hard_sphere_sound_speed(1e-9).powi(2) - 5.0 / 3.0).abs() < 1e-7);
    }

    /// The strong-shock solution satisfies Eqs. 30–32 (units u_w = ρ_p = 1).
    #[test]
    fn shock_conserves_mass_momentum_energy(nu0 in 0.001f64..0.35, log_pi in -5.0f64..-1.3) {
        let pi = 10f64.powf(log_pi);
        let s = shock::strong_shock(nu0, pi, Derivative::Envelope).unwrap();
        let [mass, momentum, energy] = s.conservation_residuals();
        prop_assert!(mass.abs() < 1e-10, "mass {mass:e}");
        prop_assert!(momentum.abs() < 1e-10, "momentum {momentum:e}");
        prop_assert!(energy.abs() < 1e-10, "energy {energy:e}");
        // Softer particles are compressed further than hard spheres (Fig. 7).
        let hs = shock::hard_sphere_shock(nu0).unwrap();
        prop_assert!(s.density_ratio() > hs.density_ratio);
    }

    /// The envelope z agrees with central differences of A^e*.
    #[test]
    fn envelope_equals_finite_differences(nu in 0.01f64..0.55, log_t in -8.0f64..-1.5) {
        let t = 10f64.powf(log_t);
        let e = eos::state_point(nu, t, Derivative::Envelope).unwrap();
        let c = eos::state_point(nu, t, Derivative::Central { relative_step: eos::CENTRAL_STEP }).unwrap();
        prop_assert!((e.compressibility_factor / c.compressibility_factor - 1.0).abs() < 2e-9);
        prop_assert!((e.energy_ratio / c.energy_ratio - 1.0).abs() < 2e-9);
    }
}

#[test]
fn psi_has_a_maximum_in_t_star_at_high_density() {
    // ν = 0.5: ψ rises up to T* ≈ 1.6e-2, then falls.
    let psi = |t: f64| {
        eos::state_point(0.5, t, Derivative::Envelope)
            .unwrap()
            .energy_ratio
    };
    assert!(psi(1e-2) < psi(1.6e-2));
    assert!(psi(1.6e-2) > psi(3e-2));
    assert!(psi(3e-2) > psi(1e-1));
}
