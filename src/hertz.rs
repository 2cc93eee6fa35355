//! Hertz contact law for identical smooth elastic spheres, and the exact
//! solution of a binary (or sphere–wall) collision.
//!
//! Notation of `notes/notation.md`; equation numbers are those of the paper
//! as rebuilt in `shared/physics/EQUATIONS.md`.
//!
//! * sphere–sphere: F = k δ^{3/2}, k = sqrt(2R) E / (3 (1 − σ²)) (Eq. 2),
//!   δ = 2R − r; potential φ = (2/5) k δ^{5/2} = Γ (δ / 2R)^{5/2} (Eq. 3);
//! * sphere–wall: the same law with R₂ → ∞ and the wall of the particle's
//!   material, k_wall = 2 sqrt(R) E / (3 (1 − σ²)), δ_w = R − h.
//!
//! A collision with normal approach speed v in the law's reduced mass μ
//! (m/2 for a pair, m for a particle against an infinitely massive wall)
//! reaches the peak overlap δ_m = (5 μ v² / (4 k))^{2/5} (energy balance
//! ½ μ v² = (2/5) k δ_m^{5/2}, Eq. 22) and lasts t_c = C_H δ_m / v with
//! C_H = 2 ∫₀¹ (1 − ξ^{5/2})^{−1/2} dξ = (4/5) √π Γ(2/5) / Γ(9/10).
//! In the reduced variables y = δ / δ_m and τ = t v / δ_m every such
//! collision follows one universal curve y(τ), solved here by quadrature.

use crate::quadrature::GaussLegendre;

/// C_H, the Hertz duration constant [–]: t_c = C_H δ_m / v (Eq. 22).
///
/// Equal to (4/5) √π Γ(2/5) / Γ(9/10); the paper rounds it to 2.943. The
/// tests recompute it from its defining integral and from the Gamma form.
pub const DURATION_CONSTANT: f64 = 2.943_275_184_324_704_7;

/// Hertz pair stiffness k = sqrt(2R) E / (3 (1 − σ²)) [N m^-3/2] (Eq. 2).
///
/// `radius` \[m], `youngs_modulus` \[Pa], `poisson_ratio` [–].
pub fn pair_stiffness(radius: f64, youngs_modulus: f64, poisson_ratio: f64) -> f64 {
    (2.0 * radius).sqrt() * youngs_modulus / (3.0 * (1.0 - poisson_ratio * poisson_ratio))
}

/// Sphere–wall stiffness k_wall = 2 sqrt(R) E / (3 (1 − σ²)) [N m^-3/2]
/// (Eq. 1 with R₂ → ∞, the wall made of the particle's material).
pub fn wall_stiffness(radius: f64, youngs_modulus: f64, poisson_ratio: f64) -> f64 {
    2.0 * radius.sqrt() * youngs_modulus / (3.0 * (1.0 - poisson_ratio * poisson_ratio))
}

/// Γ = 16 R³ E / (15 (1 − σ²)) \[J], amplitude of the pair potential (Eq. 3).
pub fn potential_amplitude(radius: f64, youngs_modulus: f64, poisson_ratio: f64) -> f64 {
    16.0 * radius.powi(3) * youngs_modulus / (15.0 * (1.0 - poisson_ratio * poisson_ratio))
}

/// One Hertz contact law F = k δ^{3/2} acting on a reduced mass μ.
///
/// Built once from the material (user parameters stay as given; this holds
/// the derived constants).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactLaw {
    /// k [N m^-3/2].
    pub stiffness: f64,
    /// μ \[kg]: m/2 for two identical spheres, m for a sphere on a wall.
    pub reduced_mass: f64,
}

impl ContactLaw {
    /// Sphere–sphere law of two identical spheres of `radius` \[m] and `mass` \[kg].
    pub fn pair(radius: f64, mass: f64, youngs_modulus: f64, poisson_ratio: f64) -> Self {
        Self {
            stiffness: pair_stiffness(radius, youngs_modulus, poisson_ratio),
            reduced_mass: 0.5 * mass,
        }
    }

    /// Sphere–wall law (the wall infinitely massive, of the particle's material).
    pub fn wall(radius: f64, mass: f64, youngs_modulus: f64, poisson_ratio: f64) -> Self {
        Self {
            stiffness: wall_stiffness(radius, youngs_modulus, poisson_ratio),
            reduced_mass: mass,
        }
    }

    /// Repulsive normal force k δ^{3/2} \[N]; zero when `overlap` \[m] ≤ 0.
    #[inline]
    pub fn force(&self, overlap: f64) -> f64 {
        if overlap > 0.0 {
            self.stiffness * overlap * overlap.sqrt()
        } else {
            0.0
        }
    }

    /// Elastic energy (2/5) k δ^{5/2} \[J]; zero when `overlap` \[m] ≤ 0.
    #[inline]
    pub fn energy(&self, overlap: f64) -> f64 {
        if overlap > 0.0 {
            0.4 * self.stiffness * overlap * overlap * overlap.sqrt()
        } else {
            0.0
        }
    }

    /// Local stiffness dF/dδ = (3/2) k δ^{1/2} [N m^-1].
    #[inline]
    pub fn local_stiffness(&self, overlap: f64) -> f64 {
        if overlap > 0.0 {
            1.5 * self.stiffness * overlap.sqrt()
        } else {
            0.0
        }
    }

    /// Peak overlap δ_m = (5 μ v² / (4 k))^{2/5} \[m] of a collision with
    /// normal approach speed `speed` [m/s] (Eq. 22).
    pub fn peak_overlap(&self, speed: f64) -> f64 {
        (1.25 * self.reduced_mass * speed * speed / self.stiffness).powf(0.4)
    }

    /// The impact speed [m/s] whose peak overlap δ_m is `overlap` \[m]:
    /// v = sqrt(k δ^{5/2} / (5/4 μ)), the inverse of [`Self::peak_overlap`].
    pub fn speed_for_peak_overlap(&self, overlap: f64) -> f64 {
        (self.stiffness * overlap.powf(2.5) / (1.25 * self.reduced_mass)).sqrt()
    }

    /// Exact contact duration t_c = C_H δ_m / v \[s] (Eq. 22); scales as v^{-1/5}.
    /// Infinite for `speed` = 0.
    pub fn duration(&self, speed: f64) -> f64 {
        DURATION_CONSTANT * self.peak_overlap(speed) / speed
    }

    /// Exact overlap δ(t) \[m] a time `time` \[s] after the touch of a collision
    /// with normal approach speed `speed` [m/s]; zero outside [0, t_c].
    pub fn overlap_at(&self, speed: f64, time: f64) -> f64 {
        let peak = self.peak_overlap(speed);
        peak * profile(time * speed / peak)
    }
}

/// Integrand pieces of τ(y) = ∫₀^y (1 − s^{5/2})^{−1/2} ds, split at s = 1/2
/// so that both pieces are analytic and Gauss–Legendre converges
/// geometrically: s = t² on [0, 1/2] (then s^{5/2} = t⁵) and s = 1 − w² on
/// [1/2, 1] (then 1 − s^{5/2} = w² × analytic, cancelling the endpoint root).
fn rising_time_lower(t_hi: f64) -> f64 {
    GaussLegendre::order24().integrate(0.0, t_hi, |t| 2.0 * t / (1.0 - t.powi(5)).sqrt())
}

fn rising_time_upper(w_lo: f64) -> f64 {
    let w_hi = std::f64::consts::FRAC_1_SQRT_2;
    GaussLegendre::order24().integrate(w_lo, w_hi, |w| {
        if w == 0.0 {
            // Limit of 2w / sqrt(1 − (1 − w²)^{5/2}) as w → 0.
            return 2.0 / 2.5f64.sqrt();
        }
        // 1 − (1 − w²)^{5/2}, without cancellation for small w.
        let gap = -(2.5 * (-w * w).ln_1p()).exp_m1();
        2.0 * w / gap.sqrt()
    })
}

/// Reduced time τ(y) [–] at which the rising branch of the universal
/// collision reaches the reduced overlap y = δ/δ_m ∈ [0, 1].
pub fn profile_time(reduced_overlap: f64) -> f64 {
    let y = reduced_overlap.clamp(0.0, 1.0);
    if y <= 0.5 {
        rising_time_lower(y.sqrt())
    } else {
        rising_time_lower(std::f64::consts::FRAC_1_SQRT_2) + rising_time_upper((1.0 - y).sqrt())
    }
}

/// The universal overlap profile y(τ) = δ/δ_m [–] at reduced time
/// τ = t v / δ_m; symmetric about τ = C_H / 2, zero outside [0, C_H].
///
/// Solves τ(y) = τ by bisection (64 halvings: y to round-off).
pub fn profile(reduced_time: f64) -> f64 {
    if !(reduced_time > 0.0 && reduced_time < DURATION_CONSTANT) {
        return 0.0;
    }
    let tau = reduced_time.min(DURATION_CONSTANT - reduced_time);
    let (mut lo, mut hi) = (0.0f64, 1.0f64);
    for _ in 0..64 {
        let mid = 0.5 * (lo + hi);
        if profile_time(mid) < tau {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn duration_constant_from_its_integral_and_gamma_form() {
        let from_integral = 2.0 * profile_time(1.0);
        assert!(
            (from_integral - DURATION_CONSTANT).abs() < 1e-14,
            "{from_integral}"
        );
        let from_gamma = 0.8 * std::f64::consts::PI.sqrt() * libm::tgamma(0.4) / libm::tgamma(0.9);
        assert!((from_gamma - DURATION_CONSTANT).abs() < 1e-14);
    }

    #[test]
    fn profile_satisfies_the_energy_equation() {
        // (dy/dτ)² = 1 − y^{5/2}: check by central differences at a few τ.
        for &tau in &[0.1, 0.5, 1.0, 1.3, 2.0, 2.7] {
            let h = 1e-5;
            let slope = (profile(tau + h) - profile(tau - h)) / (2.0 * h);
            let y = profile(tau);
            let lhs = slope * slope;
            let rhs = 1.0 - y.powf(2.5);
            assert!((lhs - rhs).abs() < 1e-8, "tau = {tau}: {lhs} vs {rhs}");
        }
        assert!((profile(0.5 * DURATION_CONSTANT) - 1.0).abs() < 1e-12);
        assert_eq!(profile(-0.1), 0.0);
        assert_eq!(profile(DURATION_CONSTANT + 0.1), 0.0);
    }

    #[test]
    fn speed_for_peak_overlap_inverts_peak_overlap() {
        let law = ContactLaw::pair(0.5e-3, 1.3e-6, 1e7, 0.3);
        for v in [1e-3, 0.5, 2.5, 70.0] {
            let back = law.speed_for_peak_overlap(law.peak_overlap(v));
            assert!((back / v - 1.0).abs() < 1e-12, "{v}: {back}");
        }
    }

    #[test]
    fn force_energy_stiffness_are_consistent() {
        let law = ContactLaw::pair(0.5e-3, 1.3e-6, 1e7, 0.3);
        let delta = 2e-5;
        let h = 1e-9;
        let dfe = -(law.energy(delta + h) - law.energy(delta - h)) / (2.0 * h);
        assert!((dfe + law.force(delta)).abs() < 1e-6 * law.force(delta));
        let dk = (law.force(delta + h) - law.force(delta - h)) / (2.0 * h);
        assert!((dk - law.local_stiffness(delta)).abs() < 1e-6 * dk);
        assert_eq!(law.force(-1e-6), 0.0);
        assert_eq!(law.energy(0.0), 0.0);
    }
}
