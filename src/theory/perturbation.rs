//! First-order thermodynamic perturbation theory of the Hertz fluid about a
//! hard-sphere reference of reduced diameter ζ = d/2R (Eqs. 3–16).
//!
//! The Gibbs–Bogoliubov bound (Eq. 8) on the reduced excess free energy is,
//! for a trial ζ (Eqs. 12 and 16),
//!
//! F(ζ) = A0^e*(ν_h) + S,   S = (12 ν_h / T*) I(ζ, ν_h),   ν_h = ν ζ³,
//! I(ζ, η) = ∫₁^{1/ζ} (1 − ζx)^{5/2} g0(x; η) x² dx,
//!
//! with g0 the Eq. 13 polynomial. Everything in this module is dimensionless.
//!
//! **Integral (primary: closed form).** With s = ζx, I = J/ζ³ and
//! J = [a0 M2 + a1 M3/ζ + a3 M5/ζ³]/(1 − η)⁴, where
//! M_m(ζ) = ∫_ζ¹ (1 − s)^{5/2} s^m ds is a finite binomial sum (sheet §7.1).
//! This is exact and costs a handful of flops, so it is what the theory uses.
//!
//! **Integral (cross-check: quadrature).** Substituting 1 − ζx = w² turns the
//! endpoint factor (1 − ζx)^{5/2} into w⁵ and dx into (2w/ζ) dw, so the
//! integrand becomes analytic in w (for Eq. 13 a polynomial of degree 16):
//! Gauss–Legendre in w then converges geometrically and the 24-point rule is
//! exact to round-off for Eq. 13 ([`integral_quadrature`]). In x, the
//! (1 − ζx)^{5/2} endpoint is not analytic, which is why composite Simpson
//! (the paper's method, [`integral_simpson`]) converges only like N^−3.5.
//!
//! **Minimisation.** dF/dζ is known in closed form. At ζ = 1 it equals
//! 3ν A0^e*'(ν) > 0; it changes sign at the minimum, which is the first sign
//! change below ζ = 1 (sheet §7.1). [`minimise`] brackets that sign change
//! by a geometric scan in 1 − ζ, runs Brent's minimiser on F inside the
//! bracket (tolerance 2√ε |ζ|, the best F alone allows), and then polishes ζ
//! to round-off with Brent's root finder on the analytic dF/dζ, because the
//! envelope formulas for z (Eq. 19) are first-order sensitive to an error in ζ.

use crate::quadrature::GaussLegendre;
use crate::theory::TheoryError;
use crate::theory::hard_sphere::{self, PolynomialCoefficients};

/// M_m(ζ) = ∫_ζ¹ (1 − s)^{5/2} s^m ds = Σ_{j=0}^{m} C(m, j) (−1)^j (1 − ζ)^{j+7/2}/(j + 7/2)
/// [–] (sheet §7.1), for order m ≤ 8.
pub fn moment(order: u32, zeta: f64) -> f64 {
    let w = 1.0 - zeta;
    let base = w * w * w * w.sqrt();
    let mut binomial = 1.0;
    let mut power = base;
    let mut sum = 0.0;
    for j in 0..=order.min(8) {
        let sign = if j % 2 == 0 { 1.0 } else { -1.0 };
        sum += sign * binomial * power / (j as f64 + 3.5);
        binomial *= (order - j) as f64 / (j + 1) as f64;
        power *= w;
    }
    sum
}

/// J(ζ, η) and its partial derivatives (sheet §7.1), all dimensionless.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReducedIntegral {
    /// J = ∫_ζ¹ (1 − s)^{5/2} g0(s/ζ; η) s² ds = ζ³ I.
    pub value: f64,
    /// ∂J/∂ζ at fixed η.
    pub d_zeta: f64,
    /// ∂J/∂η at fixed ζ.
    pub d_eta: f64,
}

/// J(ζ, η) = [a0 M2 + a1 M3/ζ + a3 M5/ζ³]/(1 − η)⁴ with its derivatives (sheet §7.1):
/// ∂J/∂ζ = [−(1 − ζ)^{5/2} ζ² (a0 + a1 + a3) − a1 M3/ζ² − 3 a3 M5/ζ⁴]/(1 − η)⁴,
/// ∂J/∂η = [a0' M2 + a1' M3/ζ + a3' M5/ζ³]/(1 − η)⁴ + 4J/(1 − η).
pub fn reduced_integral(zeta: f64, packing_fraction: f64) -> ReducedIntegral {
    let eta = packing_fraction;
    let c = PolynomialCoefficients::new(eta);
    let (m2, m3, m5) = (moment(2, zeta), moment(3, zeta), moment(5, zeta));
    let u = 1.0 - eta;
    let inv_u4 = 1.0 / (u * u * u * u);
    let z2 = zeta * zeta;
    let z3 = z2 * zeta;
    let value = (c.a0 * m2 + c.a1 * m3 / zeta + c.a3 * m5 / z3) * inv_u4;
    let w = 1.0 - zeta;
    let d_zeta = (-(w * w * w.sqrt()) * z2 * (c.a0 + c.a1 + c.a3)
        - c.a1 * m3 / z2
        - 3.0 * c.a3 * m5 / (z2 * z2))
        * inv_u4;
    let d_eta = (c.da0 * m2 + c.da1 * m3 / zeta + c.da3 * m5 / z3) * inv_u4 + 4.0 * value / u;
    ReducedIntegral {
        value,
        d_zeta,
        d_eta,
    }
}

/// I(ζ, η) = ∫₁^{1/ζ} (1 − ζx)^{5/2} g0(x; η) x² dx = J/ζ³ [–] (Eq. 12), closed form.
pub fn integral(zeta: f64, packing_fraction: f64) -> f64 {
    reduced_integral(zeta, packing_fraction).value / (zeta * zeta * zeta)
}

/// I(ζ) for any g(x) by Gauss–Legendre after the substitution 1 − ζx = w² [–]:
/// I = ∫₀^{√(1−ζ)} w⁵ g(x) x² (2w/ζ) dw, x = (1 − w²)/ζ; `panels` panels of
/// the 24-point rule. Exact to round-off with one panel for Eq. 13; used as
/// the cross-check of [`integral`] and with the exact PY g (§7.3).
pub fn integral_quadrature(zeta: f64, panels: usize, g: impl Fn(f64) -> f64) -> f64 {
    let top = (1.0 - zeta).max(0.0).sqrt();
    GaussLegendre::order24().integrate_composite(0.0, top, panels, |w| {
        let x = (1.0 - w * w) / zeta;
        let w2 = w * w;
        w2 * w2 * w * g(x) * x * x * 2.0 * w / zeta
    })
}

/// I(ζ) by composite Simpson in x on [1, 1/ζ] with `intervals` (made even)
/// intervals [–]: the paper's method, kept to show its N^−3.5 convergence.
pub fn integral_simpson(zeta: f64, intervals: usize, g: impl Fn(f64) -> f64) -> f64 {
    let n = intervals.max(2).div_ceil(2) * 2;
    let (a, b) = (1.0, 1.0 / zeta);
    let h = (b - a) / n as f64;
    let f = |x: f64| (1.0 - zeta * x).max(0.0).powf(2.5) * g(x) * x * x;
    let mut sum = f(a) + f(b);
    for i in 1..n {
        let weight = if i % 2 == 1 { 4.0 } else { 2.0 };
        sum += weight * f(a + h * i as f64);
    }
    sum * h / 3.0
}

/// The Gibbs–Bogoliubov bound at one trial ζ, with the pieces the envelope
/// formulas need. All dimensionless.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Trial {
    /// ζ = d/2R.
    pub zeta: f64,
    /// ν_h = ν ζ³.
    pub reference_packing: f64,
    /// J(ζ, ν_h) and derivatives.
    pub integral: ReducedIntegral,
    /// S = 12 ν J / T* = 12 ν_h I / T* (Eq. 16): the mean elastic energy per
    /// particle over m T (Eq. 20).
    pub perturbation: f64,
    /// F(ζ) = A0^e*(ν_h) + S (Eq. 16).
    pub free_energy: f64,
    /// dF/dζ = 3νζ² A0^e*'(ν_h) + (12ν/T*)[∂J/∂ζ + 3νζ² ∂J/∂η] (sheet §7.1).
    pub slope: f64,
}

/// F(ζ) and dF/dζ at volume fraction ν [–], reduced temperature T* [–] and trial ζ [–].
pub fn trial(volume_fraction: f64, t_star: f64, zeta: f64) -> Trial {
    let nu = volume_fraction;
    let eta = nu * zeta * zeta * zeta;
    let integral = reduced_integral(zeta, eta);
    let perturbation = 12.0 * nu * integral.value / t_star;
    let dv = 3.0 * nu * zeta * zeta;
    Trial {
        zeta,
        reference_packing: eta,
        integral,
        perturbation,
        free_energy: hard_sphere::excess_free_energy(eta) + perturbation,
        slope: dv * hard_sphere::excess_free_energy_slope(eta)
            + 12.0 * nu / t_star * (integral.d_zeta + dv * integral.d_eta),
    }
}

/// The minimum of the Gibbs–Bogoliubov bound over ζ.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Minimum {
    /// The bound and its pieces at ζ_m (ζ polished to round-off).
    pub trial: Trial,
    /// ζ as returned by Brent's minimiser before polishing [–].
    pub zeta_brent: f64,
    /// The scan bracket (ζ_lo, ζ_hi) with dF/dζ(ζ_lo) < 0 < dF/dζ(ζ_hi) [–].
    pub bracket: (f64, f64),
}

impl Minimum {
    /// ζ_m [–].
    pub fn zeta(&self) -> f64 {
        self.trial.zeta
    }
    /// A^e* = F(ζ_m) [–] (Eq. 16).
    pub fn excess_free_energy(&self) -> f64 {
        self.trial.free_energy
    }
}

/// Smallest ζ the scan looks at: below it the reference is a point gas and
/// the theory has nothing left to say.
pub const SMALLEST_ZETA: f64 = 1e-3;

/// Relative tolerance of Brent's minimiser on ζ: 2√ε (Brent's recommended floor).
pub const BRENT_RELATIVE_TOLERANCE: f64 = 2.0 * 1.490_116_119_384_765_6e-8;

/// Checks 0 < ν < 1 and 0 < T* < ∞ (both finite).
pub(crate) fn check_state(volume_fraction: f64, t_star: f64) -> Result<(), TheoryError> {
    if !(volume_fraction > 0.0 && volume_fraction < 1.0) {
        return Err(TheoryError::Domain {
            name: "nu",
            value: volume_fraction,
            domain: "(0, 1)",
        });
    }
    if !(t_star > 0.0 && t_star.is_finite()) {
        return Err(TheoryError::Domain {
            name: "T*",
            value: t_star,
            domain: "(0, inf)",
        });
    }
    Ok(())
}

/// Minimises F(ζ) over ζ ∈ (0, 1] at volume fraction ν ∈ (0, 1) and T* > 0 (Eq. 16).
///
/// The scan starts at 1 − ζ = 10⁻³ × (T*)^{2/5} (far inside the region where
/// dF/dζ > 0, since 1 − ζ_m ≈ T*^{2/5} when dilute; it shrinks further if
/// needed) and grows 1 − ζ by a factor 1.2 until dF/dζ < 0; then Brent's
/// minimiser and the dF/dζ = 0 polish run inside that bracket.
pub fn minimise(volume_fraction: f64, t_star: f64) -> Result<Minimum, TheoryError> {
    check_state(volume_fraction, t_star)?;
    let nu = volume_fraction;
    let slope = |zeta: f64| trial(nu, t_star, zeta).slope;
    let no_minimum = || TheoryError::NoMinimum {
        volume_fraction: nu,
        t_star,
    };
    let mut gap = (1e-3 * t_star.powf(0.4)).min(1e-2);
    let mut tries = 0;
    while slope(1.0 - gap).partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater) {
        gap *= 0.1;
        tries += 1;
        if tries > 20 {
            return Err(no_minimum());
        }
    }
    let mut hi = 1.0 - gap;
    let lo = loop {
        gap *= 1.2;
        if gap > 1.0 - SMALLEST_ZETA {
            return Err(no_minimum());
        }
        let zeta = 1.0 - gap;
        let s = slope(zeta);
        if !s.is_finite() {
            return Err(no_minimum());
        }
        if s < 0.0 {
            break zeta;
        }
        hi = zeta;
    };
    let brent = super::solve::minimise(
        |zeta| trial(nu, t_star, zeta).free_energy,
        lo,
        hi,
        BRENT_RELATIVE_TOLERANCE,
        1e-15,
    );
    let zeta = super::solve::root(slope, lo, hi, 0.0).ok_or_else(no_minimum)?;
    let polished = trial(nu, t_star, zeta);
    // The polish must not lose the minimum Brent found (it cannot, up to the
    // flatness of F at its minimum); this is an internal invariant.
    let allowed = brent.value + 1e-12 * brent.value.abs().max(1.0);
    if polished.free_energy.is_nan() || polished.free_energy > allowed {
        return Err(no_minimum());
    }
    Ok(Minimum {
        trial: polished,
        zeta_brent: brent.x,
        bracket: (lo, hi),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn moments_match_quadrature() {
        for &zeta in &[0.5f64, 0.9, 0.999] {
            for order in [2, 3, 5] {
                let q = GaussLegendre::order24().integrate(0.0, (1.0 - zeta).sqrt(), |w| {
                    let s = 1.0 - w * w;
                    w.powi(5) * s.powi(order as i32) * 2.0 * w
                });
                let m = moment(order, zeta);
                assert!((q - m).abs() < 1e-13 * m, "M{order}({zeta}): {q} vs {m}");
            }
        }
    }

    #[test]
    fn closed_form_matches_both_quadratures() {
        for &(zeta, eta) in &[(0.97, 0.05), (0.9, 0.3), (0.8, 0.45)] {
            let g = |x: f64| hard_sphere::rdf_polynomial(x, eta);
            let closed = integral(zeta, eta);
            let gauss = integral_quadrature(zeta, 1, g);
            assert!(
                (gauss - closed).abs() < 1e-13 * closed,
                "{gauss} vs {closed}"
            );
            // Simpson converges like N^-3.5: 100 intervals give < 1e-7.
            let simpson = integral_simpson(zeta, 100, g);
            let err = (simpson / closed - 1.0).abs();
            assert!(err < 1e-7 && err > 1e-13, "Simpson error {err}");
        }
    }

    #[test]
    fn analytic_slopes_match_central_differences() {
        let (zeta, eta, h) = (0.9, 0.3, 1e-6);
        let j = reduced_integral(zeta, eta);
        let dz = (reduced_integral(zeta + h, eta).value - reduced_integral(zeta - h, eta).value)
            / (2.0 * h);
        let de = (reduced_integral(zeta, eta + h).value - reduced_integral(zeta, eta - h).value)
            / (2.0 * h);
        assert!((dz - j.d_zeta).abs() < 1e-7 * j.d_zeta.abs());
        assert!((de - j.d_eta).abs() < 1e-7 * j.d_eta.abs());
        let (nu, ts) = (0.3, 1e-3);
        let f = |z: f64| trial(nu, ts, z).free_energy;
        let slope = (f(zeta + h) - f(zeta - h)) / (2.0 * h);
        let exact = trial(nu, ts, zeta).slope;
        assert!((slope - exact).abs() < 1e-6 * exact.abs());
    }

    #[test]
    fn minimiser_and_polish_agree() {
        for &(nu, ts) in &[(0.01, 1e-8), (0.3, 1e-4), (0.5, 1e-2), (0.6, 0.1)] {
            let m = minimise(nu, ts).unwrap();
            assert!(m.trial.slope.abs() < 1e-8 * (3.0 * nu), "{m:?}");
            assert!((m.zeta_brent - m.zeta()).abs() < 1e-6, "{m:?}");
            assert!(m.bracket.0 < m.zeta() && m.zeta() < m.bracket.1);
        }
        assert!(minimise(1.2, 1e-3).is_err());
        assert!(minimise(0.3, 0.0).is_err());
        assert!(minimise(0.3, f64::NAN).is_err());
    }
}
