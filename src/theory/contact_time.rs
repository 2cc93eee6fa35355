//! Contact time against free time (Eqs. 21–26).
//!
//! The paper compares the Hertz contact duration t_c at its mean impact
//! speed v_c = (2/3) √2 ⟨c⟩ (Eqs. 22–23) with the Enskog mean free time
//! t_f = R / (3√2 ν ⟨c⟩ g(ν)) (Eqs. 24–25), g the PY contact value, and finds
//! (Eq. 26) t_c/t_f = C ν g(ν) T*^{2/5}. The constant is
//!
//! * 21.0 in the paper ([`PAPER_CONSTANT`]);
//! * 21.094 266… from its definition, 3√2 · C23 · (32/(5π²))^{2/5} with
//!   C23 = C_H (5π/(2√2))^{2/5} (2√2/3)^{−1/5} ([`exact_constant`]);
//! * 21.294 … with the exact Maxwell–Boltzmann flux average of
//!   t_c ∝ v^{−1/5} over the relative normal speed, ⟨t_c⟩_flux / t_c(v_c) =
//!   2^{−1/5} Γ(9/10) (8/(3√π))^{1/5} = 1.009 484 ([`flux_average_factor`]).
//!
//! Dimensional versions ([`contact_time`], [`free_time`]) reuse
//! [`crate::units`] and [`crate::hertz::DURATION_CONSTANT`], so the tests
//! check that the reduced formula is the ratio of the two.

use std::f64::consts::PI;

use crate::hertz::DURATION_CONSTANT;
use crate::material::MaterialConstants;
use crate::theory::hard_sphere;
use crate::units;

/// The paper's rounded constant of Eq. 26 [–].
pub const PAPER_CONSTANT: f64 = 21.0;

/// C23 = C_H (5π/(2√2))^{2/5} (2√2/3)^{−1/5} = 5.912 567 [–] (Eq. 23:
/// t_c = C23 R [(1 − σ²) ρ_p / E]^{2/5} ⟨c⟩^{−1/5}; the paper's 5.913).
pub fn impact_constant() -> f64 {
    let sqrt2 = 2f64.sqrt();
    DURATION_CONSTANT * (5.0 * PI / (2.0 * sqrt2)).powf(0.4) * (2.0 * sqrt2 / 3.0).powf(-0.2)
}

/// 3√2 · C23 = 25.084 897 [–], the dimensional constant of Eq. 26 (the paper's 25.08).
pub fn dimensional_constant() -> f64 {
    3.0 * 2f64.sqrt() * impact_constant()
}

/// 25.0849 · (32/(5π²))^{2/5} = 21.094 266 [–], Eq. 26's constant from its definition.
pub fn exact_constant() -> f64 {
    dimensional_constant() * (32.0 / (5.0 * PI * PI)).powf(0.4)
}

/// ⟨t_c⟩_flux / t_c(v_c) = 2^{−1/5} Γ(9/10) (8/(3√π))^{1/5} = 1.009 484 [–]
/// (sheet §3, check of Eq. 23): the flux-weighted Maxwell–Boltzmann mean of
/// the duration over the paper's duration at v_c.
pub fn flux_average_factor() -> f64 {
    2f64.powf(-0.2) * libm::tgamma(0.9) * (8.0 / (3.0 * PI.sqrt())).powf(0.2)
}

/// t_c/t_f = C ν g(ν) T*^{2/5} [–] (Eq. 26) with constant C [–], g the PY
/// contact value at ν [–], T* [–].
pub fn ratio(volume_fraction: f64, t_star: f64, constant: f64) -> f64 {
    constant * volume_fraction * hard_sphere::contact_value_py(volume_fraction) * t_star.powf(0.4)
}

/// The three versions of Eq. 26 at one state point, all dimensionless.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ratios {
    /// With the paper's 21.0.
    pub paper: f64,
    /// With the exact constant 21.094 266.
    pub exact_constant: f64,
    /// With the exact Maxwell–Boltzmann flux average (21.294 …).
    pub flux_averaged: f64,
}

/// t_c/t_f at ν [–] and T* [–] in the three versions of [`Ratios`].
pub fn ratios(volume_fraction: f64, t_star: f64) -> Ratios {
    let exact = exact_constant();
    Ratios {
        paper: ratio(volume_fraction, t_star, PAPER_CONSTANT),
        exact_constant: ratio(volume_fraction, t_star, exact),
        flux_averaged: ratio(volume_fraction, t_star, exact * flux_average_factor()),
    }
}

/// t_c \[s] at the paper's mean impact speed v_c (Eqs. 22–23) for granular
/// temperature `temperature` [m² s⁻²].
pub fn contact_time(material: &MaterialConstants, temperature: f64) -> f64 {
    units::contact_time_at_mean_impact(&material.pair, temperature)
}

/// Exact Maxwell–Boltzmann flux average of the Hertz duration \[s]
/// (= [`flux_average_factor`] × [`contact_time`]).
pub fn flux_averaged_contact_time(material: &MaterialConstants, temperature: f64) -> f64 {
    flux_average_factor() * contact_time(material, temperature)
}

/// Enskog mean free time t_f = R / (3√2 ν ⟨c⟩ g(ν)) \[s] (Eq. 25) at solid
/// fraction ν [–] and temperature [m² s⁻²].
pub fn free_time(material: &MaterialConstants, volume_fraction: f64, temperature: f64) -> f64 {
    units::mean_free_time(material.radius, volume_fraction, temperature)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::material::Material;
    use crate::quadrature::GaussLegendre;

    #[test]
    fn dimensional_ratio_is_eq26_with_the_exact_constant() {
        let c = Material::default().constants();
        for &(nu, t) in &[(0.1, 1.119), (0.3, 0.112), (0.05, 5.0)] {
            let dim = contact_time(&c, t) / free_time(&c, nu, t);
            let reduced = ratio(nu, c.t_star(t), exact_constant());
            assert!((dim / reduced - 1.0).abs() < 1e-12, "{dim} vs {reduced}");
        }
    }

    #[test]
    fn flux_factor_by_quadrature() {
        // <v^{-1/5}> over f(v) = v e^{-v²/4T}/(2T) at T = 1. With y = v²/4 it is
        // ∫ (2 sqrt y)^{-1/5} e^{-y} dy; y = t^10 removes the y^{-1/10} endpoint
        // singularity: 2^{-1/5} ∫ 10 t^8 e^{-t^10} dt, negligible beyond t = 2.5.
        let rule = GaussLegendre::new(32);
        let mean = 2f64.powf(-0.2)
            * rule.integrate_composite(0.0, 2.5, 40, |t: f64| {
                10.0 * t.powi(8) * (-t.powi(10)).exp()
            });
        // Paper's v_c = (8/3) sqrt(T/π): <t_c>/t_c(v_c) = <v^{-1/5}> v_c^{1/5}.
        let vc = 8.0 / 3.0 / PI.sqrt();
        let factor = mean * vc.powf(0.2);
        assert!((factor - flux_average_factor()).abs() < 1e-12, "{factor}");
    }
}
