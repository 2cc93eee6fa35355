//! Hard-sphere reference quantities (Percus–Yevick and Carnahan–Starling).
//!
//! Every function here takes a packing fraction η [–] (the volume fraction of
//! the hard spheres: ν for the real system, ν_h = ν ζ³ for the reference of
//! the perturbation theory) and returns a dimensionless number. Equation
//! numbers are those of `shared/physics/EQUATIONS.md`. The functions are
//! plain formulas: they do not validate η (the callers in [`crate::theory`]
//! do); outside 0 ≤ η < 1 they return whatever the formula gives.

use nalgebra::Complex;

/// z0(η) = (1 + η + η² − 1.5 η³) / (1 − η)³ [–] (Eq. 15): the arithmetic mean
/// of the PY virial route (1 + 2η + 3η²)/(1 − η)² and the PY compressibility
/// route (1 + η + η²)/(1 − η)³.
pub fn compressibility_factor(packing_fraction: f64) -> f64 {
    let eta = packing_fraction;
    let u = 1.0 - eta;
    (1.0 + eta + eta * eta - 1.5 * eta * eta * eta) / (u * u * u)
}

/// dz0/dη [–] (Eq. 15): (1 + 2η − 4.5η²)/(1 − η)³ + 3 (1 + η + η² − 1.5η³)/(1 − η)⁴.
pub fn compressibility_factor_slope(packing_fraction: f64) -> f64 {
    let eta = packing_fraction;
    let u = 1.0 - eta;
    (1.0 + 2.0 * eta - 4.5 * eta * eta) / (u * u * u)
        + 3.0 * (1.0 + eta + eta * eta - 1.5 * eta * eta * eta) / (u * u * u * u)
}

/// PY virial-route compressibility factor (1 + 2η + 3η²)/(1 − η)² [–] (Eq. 15, first route).
pub fn compressibility_factor_virial_py(packing_fraction: f64) -> f64 {
    let eta = packing_fraction;
    (1.0 + 2.0 * eta + 3.0 * eta * eta) / ((1.0 - eta) * (1.0 - eta))
}

/// PY compressibility-route compressibility factor (1 + η + η²)/(1 − η)³ [–] (Eq. 15, second route).
pub fn compressibility_factor_compressibility_py(packing_fraction: f64) -> f64 {
    let eta = packing_fraction;
    (1.0 + eta + eta * eta) / (1.0 - eta).powi(3)
}

/// Carnahan–Starling compressibility factor (1 + η + η² − η³)/(1 − η)³ [–]
/// (sheet Eq. 15 remark; comparison only, not used by the theory).
pub fn compressibility_factor_carnahan_starling(packing_fraction: f64) -> f64 {
    let eta = packing_fraction;
    (1.0 + eta + eta * eta - eta * eta * eta) / (1.0 - eta).powi(3)
}

/// Reduced excess free energy of the reference A0^e*(η) = A0^e/(N k T) [–] (Eq. 16):
/// ½ ln(1 − η) + 3/(1 − η) + 3/(4 (1 − η)²) − 15/4 = ∫₀^η (z0(t) − 1)/t dt.
pub fn excess_free_energy(packing_fraction: f64) -> f64 {
    let u = 1.0 - packing_fraction;
    0.5 * u.ln() + 3.0 / u + 0.75 / (u * u) - 3.75
}

/// dA0^e*/dη = (z0(η) − 1)/η = (4 − 2η − η²/2)/(1 − η)³ [–] (sheet §7.1).
pub fn excess_free_energy_slope(packing_fraction: f64) -> f64 {
    let eta = packing_fraction;
    (4.0 - 2.0 * eta - 0.5 * eta * eta) / (1.0 - eta).powi(3)
}

/// PY contact value g(1) = (1 + η/2) / (1 − η)² [–] (Eq. 24 with Eq. 13 at x = 1).
pub fn contact_value_py(volume_fraction: f64) -> f64 {
    let nu = volume_fraction;
    (1.0 + 0.5 * nu) / ((1.0 - nu) * (1.0 - nu))
}

/// Carnahan–Starling contact value (1 − η/2) / (1 − η)³ [–] (sheet §7.2; comparison only).
pub fn contact_value_carnahan_starling(packing_fraction: f64) -> f64 {
    let eta = packing_fraction;
    (1.0 - 0.5 * eta) / (1.0 - eta).powi(3)
}

/// Coefficients of the Eq. 13 polynomial, g0(x; η) = (a0 + a1 x + a3 x³)/(1 − η)⁴,
/// and their η-derivatives (sheet §7.1). All dimensionless.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PolynomialCoefficients {
    /// a0 = (1 + 2η)².
    pub a0: f64,
    /// a1 = −6η (1 + η/2)².
    pub a1: f64,
    /// a3 = (η/2)(1 + 2η)².
    pub a3: f64,
    /// da0/dη = 4 (1 + 2η).
    pub da0: f64,
    /// da1/dη = −6 (1 + η/2)(1 + 3η/2).
    pub da1: f64,
    /// da3/dη = (1 + 2η)(1/2 + 3η).
    pub da3: f64,
}

impl PolynomialCoefficients {
    /// The coefficients at packing fraction `packing_fraction` η [–].
    pub fn new(packing_fraction: f64) -> Self {
        let eta = packing_fraction;
        let p = 1.0 + 2.0 * eta;
        let q = 1.0 + 0.5 * eta;
        Self {
            a0: p * p,
            a1: -6.0 * eta * q * q,
            a3: 0.5 * eta * p * p,
            da0: 4.0 * p,
            da1: -6.0 * q * (1.0 + 1.5 * eta),
            da3: p * (0.5 + 3.0 * eta),
        }
    }
}

/// The PY radial distribution function near contact, Eq. 13 [–]:
/// g0(x; η) = [(1 + 2η)² − 6η (1 + η/2)² x + (η/2)(1 + 2η)² x³] / (1 − η)⁴,
/// with x = r/d the distance in reference diameters. Exact for x = 1 (the PY
/// contact value) and within 1 % of the exact PY g(x) only near contact
/// (see [`max_relative_deviation_polynomial`]).
pub fn rdf_polynomial(x: f64, packing_fraction: f64) -> f64 {
    let c = PolynomialCoefficients::new(packing_fraction);
    (c.a0 + c.a1 * x + c.a3 * x * x * x) / (1.0 - packing_fraction).powi(4)
}

/// The three roots of S(s) = (1 − η)² s³ + 6η(1 − η) s² + 18η² s − 12η(1 + 2η) (sheet §7.3).
///
/// S has exactly one positive real root (one sign change, Descartes); it is
/// found by Newton's method from an upper bound and the quadratic left after
/// deflation gives the other two (a complex pair for 0 < η < 1).
fn py_roots(eta: f64) -> [Complex<f64>; 3] {
    let c3 = (1.0 - eta) * (1.0 - eta);
    let c2 = 6.0 * eta * (1.0 - eta);
    let c1 = 18.0 * eta * eta;
    let c0 = -12.0 * eta * (1.0 + 2.0 * eta);
    // Monic form s³ + b2 s² + b1 s + b0.
    let (b2, b1, b0) = (c2 / c3, c1 / c3, c0 / c3);
    // Cauchy bound on the positive root; S is convex there, so Newton from the
    // right converges monotonically.
    let mut s = 1.0 + b2.abs().max(b1.abs()).max(b0.abs());
    for _ in 0..200 {
        let f = ((s + b2) * s + b1) * s + b0;
        let df = (3.0 * s + 2.0 * b2) * s + b1;
        let step = f / df;
        s -= step;
        if step.abs() <= 1e-15 * s.abs() {
            break;
        }
    }
    // Deflate: s³ + b2 s² + b1 s + b0 = (s − r)(s² + p s + q).
    let p = b2 + s;
    let q = b1 + p * s;
    let disc = Complex::new(p * p - 4.0 * q, 0.0).sqrt();
    let r1 = (Complex::new(-p, 0.0) + disc) * 0.5;
    let r2 = (Complex::new(-p, 0.0) - disc) * 0.5;
    [Complex::new(s, 0.0), r1, r2]
}

/// The exact PY radial distribution function on its first shell, 1 ≤ x ≤ 2 [–]
/// (Wertheim–Thiele; the values Throop & Bearman tabulated; sheet §7.3):
///
/// x g(x) = Σᵢ sᵢ [(1 + η/2) sᵢ + 1 + 2η] e^{sᵢ (x − 1)} / S'(sᵢ),
///
/// summed over the three roots of S (see `py_roots`). Returns 0 for x < 1
/// (inside the core). For x > 2 the formula is no longer g (the second shell
/// adds terms) and `None` is returned.
pub fn rdf_exact_py(x: f64, packing_fraction: f64) -> Option<f64> {
    if x.is_nan() || x > 2.0 + 1e-12 {
        return None;
    }
    if x < 1.0 {
        return Some(0.0);
    }
    let eta = packing_fraction;
    let c3 = (1.0 - eta) * (1.0 - eta);
    let c2 = 6.0 * eta * (1.0 - eta);
    let c1 = 18.0 * eta * eta;
    let mut sum = Complex::new(0.0, 0.0);
    for s in py_roots(eta) {
        let derivative = (s * (3.0 * c3) + 2.0 * c2) * s + c1;
        let numerator = s * (s * (1.0 + 0.5 * eta) + (1.0 + 2.0 * eta));
        sum += numerator * (s * (x - 1.0)).exp() / derivative;
    }
    Some(sum.re / x)
}

/// Largest relative deviation |g13/g_PY − 1| [–] of the Eq. 13 polynomial from the
/// exact PY g (§7.3) over 1 ≤ x ≤ `x_max`, at packing fraction η; infinite when
/// `x_max` > 2, where the first-shell formula of §7.3 no longer holds (so such a
/// point never counts as "within 1 %").
///
/// This is the test of sheet §8 (Fig. 2): the perturbation integral of
/// Eq. 12 samples g0 on [1, 1/ζ_m], so a state point is "within 1 %" when this
/// deviation, with `x_max` = 1/ζ_m and η = ν_h, is below 0.01. Sampled at 65
/// equally spaced points (the deviation grows like (x − 1)⁴ and is smooth, so
/// the sampled maximum is the maximum to plotting accuracy).
pub fn max_relative_deviation_polynomial(x_max: f64, packing_fraction: f64) -> f64 {
    if x_max.is_nan() || x_max > 2.0 {
        return f64::INFINITY;
    }
    let x_max = x_max.max(1.0);
    let n = 64;
    (0..=n)
        .map(|i| {
            let x = 1.0 + (x_max - 1.0) * i as f64 / n as f64;
            let exact = rdf_exact_py(x, packing_fraction).unwrap_or(f64::NAN);
            (rdf_polynomial(x, packing_fraction) / exact - 1.0).abs()
        })
        .fold(0.0, f64::max)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mean_of_the_two_py_routes() {
        for &eta in &[0.01, 0.2, 0.45] {
            let mean = 0.5
                * (compressibility_factor_virial_py(eta)
                    + compressibility_factor_compressibility_py(eta));
            assert!((mean - compressibility_factor(eta)).abs() < 1e-13 * mean);
        }
    }

    #[test]
    fn free_energy_integrates_z0() {
        // η dA0/dη = z0 − 1 (Eq. 14 for the reference), by central differences.
        for &eta in &[0.05, 0.3, 0.5] {
            let h = 1e-6;
            let slope = (excess_free_energy(eta + h) - excess_free_energy(eta - h)) / (2.0 * h);
            let z0m1 = compressibility_factor(eta) - 1.0;
            assert!((eta * slope - z0m1).abs() < 1e-8 * z0m1);
            assert!((slope - excess_free_energy_slope(eta)).abs() < 1e-8 * slope);
            let dz =
                (compressibility_factor(eta + h) - compressibility_factor(eta - h)) / (2.0 * h);
            assert!((dz - compressibility_factor_slope(eta)).abs() < 1e-6 * dz);
        }
        assert_eq!(excess_free_energy(0.0), 0.0);
    }

    #[test]
    fn polynomial_and_exact_py_agree_at_contact() {
        for &eta in &[0.05, 0.25, 0.49] {
            let g = contact_value_py(eta);
            assert!((rdf_polynomial(1.0, eta) - g).abs() < 1e-13 * g);
            let exact = rdf_exact_py(1.0, eta).unwrap();
            assert!((exact - g).abs() < 1e-12 * g, "{exact} vs {g}");
        }
        assert_eq!(rdf_exact_py(2.5, 0.3), None);
        assert_eq!(rdf_exact_py(0.5, 0.3), Some(0.0));
    }

    #[test]
    fn coefficient_derivatives() {
        let h = 1e-6;
        for &eta in &[0.1, 0.4] {
            let (p, m, c) = (
                PolynomialCoefficients::new(eta + h),
                PolynomialCoefficients::new(eta - h),
                PolynomialCoefficients::new(eta),
            );
            assert!(((p.a0 - m.a0) / (2.0 * h) - c.da0).abs() < 1e-8);
            assert!(((p.a1 - m.a1) / (2.0 * h) - c.da1).abs() < 1e-8);
            assert!(((p.a3 - m.a3) / (2.0 * h) - c.da3).abs() < 1e-8);
        }
    }
}
