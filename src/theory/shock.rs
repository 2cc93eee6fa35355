//! Piston-driven shocks (Eqs. 27–51).
//!
//! **Strong shock in soft spheres** (Eqs. 30–46). Gas at rest ahead (T₀ = 0,
//! so p₀ = e₀ = 0), piston at u_w. Mass, momentum and energy across the
//! shock (Eqs. 30–32) reduce to p₁ = ρ₀ρ₁u_w²/(ρ₁ − ρ₀) and e₁ = u_w²/2
//! (Eqs. 33–34), which in reduced form are (Eqs. 39–40)
//!
//! f = n₁* T₁* z(n₁*, T₁*) − Π n₀* n₁*/(n₁* − n₀*) = 0,   g = T₁* ψ(n₁*, T₁*) − Π/2 = 0,
//!
//! with Π = m u_w²/Γ. So the shock depends only on (ν₀, Π). They are solved
//! by Newton–Raphson (Eqs. 41–42) in the variables (ln n₁*, ln T₁*) on the
//! scaled residuals f (n₁* − n₀*)/(Π n₀* n₁*) and 2g/Π (same roots, order-one
//! size), with a central-difference Jacobian (relative step
//! [`JACOBIAN_STEP`]), starting from the hard-sphere solution (ν₁ᴴˢ,
//! T₁* = Π/3), and a step halved until the residual norm decreases and
//! ν₀ < ν₁ < [`MAX_VOLUME_FRACTION`]. Converged when the max-norm of the
//! scaled residuals is below [`NEWTON_TOLERANCE`].
//!
//! **Hard spheres** (Eqs. 47–48): ρ₁/ρ₀ = (3 + z0(ν₁))/z0(ν₁) with ν₁ = ν₀ ρ₁/ρ₀,
//! U_s/u_w = (3 + z0(ν₁))/3. **Goldshtein et al.** (Eqs. 49–51): the same
//! with z = 1 + 4νg(ν), g = [1 − (ν/ν_M)^{4ν_M/3}]^{−1}, ν_M = 0.64.
//!
//! **Ideal gas** (γ = 5/3): strong shock ρ₁/ρ₀ = (γ+1)/(γ−1) = 4 and
//! U_s/u_w = (γ+1)/2 = 4/3 (Eqs. 28–29); at a finite piston Mach number
//! M_p0 = u_w/√(γT₀) (Eq. 27) the Rankine–Hugoniot relations give the shock
//! Mach number M_s = (γ+1)M_p/4 + √(((γ+1)M_p/4)² + 1) (derivation in
//! `notes/theory.md`), ρ₁/ρ₀ = (γ+1)M_s²/((γ−1)M_s² + 2) and
//! U_s/u_w = M_s/M_p.

use crate::theory::TheoryError;
use crate::theory::eos::{self, Derivative};
use crate::theory::hard_sphere;
use crate::theory::solve;

/// Relative step in ln n₁* and ln T₁* of the central-difference Jacobian [–].
pub const JACOBIAN_STEP: f64 = 1e-6;

/// Convergence threshold on the max-norm of the scaled residuals [–].
pub const NEWTON_TOLERANCE: f64 = 1e-13;

/// Largest Newton iteration count before [`TheoryError::NoConvergence`].
pub const MAX_ITERATIONS: usize = 60;

/// Largest post-shock solid fraction the Newton iteration may visit [–]
/// (z0 diverges at ν = 1; states past close packing are reported, not hidden).
pub const MAX_VOLUME_FRACTION: f64 = 0.95;

/// Random close packing of Goldshtein's g(ν) (Eq. 51) [–].
pub const GOLDSHTEIN_MAX_PACKING: f64 = 0.64;

/// Adiabatic index of the monatomic ideal gas [–].
pub const GAMMA: f64 = 5.0 / 3.0;

/// The strong-shock state behind a piston shock in soft spheres. Dimensionless.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StrongShock {
    /// ν₀, solid fraction ahead of the shock.
    pub initial_volume_fraction: f64,
    /// Π = m u_w²/Γ.
    pub piston_parameter: f64,
    /// ν₁ behind the shock.
    pub volume_fraction: f64,
    /// T₁* = m T₁/Γ behind the shock.
    pub t_star: f64,
    /// z(ν₁, T₁*).
    pub compressibility_factor: f64,
    /// ψ(ν₁, T₁*).
    pub energy_ratio: f64,
    /// ζ_m(ν₁, T₁*).
    pub zeta: f64,
    /// ν_h at state 1.
    pub reference_packing: f64,
    /// Newton iterations used.
    pub iterations: usize,
    /// Final max-norm of the scaled residuals.
    pub residual: f64,
}

impl StrongShock {
    /// ρ₁/ρ₀ = n₁*/n₀* [–] (Eq. 43).
    pub fn density_ratio(&self) -> f64 {
        self.volume_fraction / self.initial_volume_fraction
    }
    /// U_s/u_w = n₁*/(n₁* − n₀*) [–] (Eq. 44).
    pub fn shock_speed_ratio(&self) -> f64 {
        self.volume_fraction / (self.volume_fraction - self.initial_volume_fraction)
    }
    /// 3T₁/u_w² = 3T₁*/Π [–] (Eq. 45; Fig. 9).
    pub fn temperature_ratio(&self) -> f64 {
        3.0 * self.t_star / self.piston_parameter
    }
    /// Elastic share of e₁, e_e1/e₁ = 1 − 3T₁/u_w² [–] (Eq. 46).
    pub fn elastic_energy_fraction(&self) -> f64 {
        1.0 - self.temperature_ratio()
    }
    /// Relative residuals [–] of the jump conditions Eqs. 30, 31, 32 (mass,
    /// momentum, energy) evaluated on this solution in units u_w = 1,
    /// ρ_p = 1 (so T₁ = T₁*/Π): an independent check of the Newton solution
    /// of Eqs. 39–40, which never uses them in this form.
    pub fn conservation_residuals(&self) -> [f64; 3] {
        let (rho0, rho1) = (self.initial_volume_fraction, self.volume_fraction);
        let us = self.shock_speed_ratio();
        let t1 = self.t_star / self.piston_parameter;
        let p1 = rho1 * t1 * self.compressibility_factor;
        let e1 = self.energy_ratio * t1;
        [
            (rho0 * us - rho1 * (us - 1.0)) / (rho0 * us),
            (rho0 * us * us - p1 - rho1 * (us - 1.0).powi(2)) / (rho0 * us * us),
            (0.5 * us * us - 0.5 * (us - 1.0).powi(2) - p1 / rho1 - e1) / (0.5 * us * us),
        ]
    }
    /// Largest relative deviation of Eq. 13 from exact PY g on [1, 1/ζ_m] at
    /// state 1 [–]; below 0.01 means the theory is "within 1 %" (sheet §8).
    pub fn polynomial_rdf_deviation(&self) -> f64 {
        hard_sphere::max_relative_deviation_polynomial(1.0 / self.zeta, self.reference_packing)
    }
}

/// Hard-sphere-like shock ratios. Dimensionless.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ShockRatios {
    /// ν₁.
    pub volume_fraction: f64,
    /// ρ₁/ρ₀.
    pub density_ratio: f64,
    /// U_s/u_w.
    pub shock_speed_ratio: f64,
}

fn check_initial(volume_fraction: f64, limit: f64) -> Result<(), TheoryError> {
    if volume_fraction > 0.0 && volume_fraction < limit {
        Ok(())
    } else {
        Err(TheoryError::Domain {
            name: "nu0",
            value: volume_fraction,
            domain: "(0, close packing of the model)",
        })
    }
}

/// Strong shock of a hard-sphere fluid of compressibility factor `z(ν)`:
/// ρ₁/ρ₀ = (3 + z(ν₁))/z(ν₁), ν₁ = ν₀ ρ₁/ρ₀ (the root on (ν₀, ν_max) of
/// ν₁ z(ν₁) − ν₀ (3 + z(ν₁))), U_s/u_w = (3 + z(ν₁))/3.
fn hard_shock(
    initial_volume_fraction: f64,
    upper: f64,
    z: impl Fn(f64) -> f64,
) -> Result<ShockRatios, TheoryError> {
    let nu0 = initial_volume_fraction;
    let nu1 = solve::root(|nu1| nu1 * z(nu1) - nu0 * (3.0 + z(nu1)), nu0, upper, 0.0).ok_or(
        TheoryError::NoConvergence {
            what: "hard-sphere shock root",
            iterations: 0,
            residual: f64::NAN,
        },
    )?;
    let z1 = z(nu1);
    Ok(ShockRatios {
        volume_fraction: nu1,
        density_ratio: (3.0 + z1) / z1,
        shock_speed_ratio: (3.0 + z1) / 3.0,
    })
}

/// PY hard-sphere strong shock (Eqs. 47–48), z = z0 of Eq. 15, ν₀ ∈ (0, 1).
pub fn hard_sphere_shock(initial_volume_fraction: f64) -> Result<ShockRatios, TheoryError> {
    check_initial(initial_volume_fraction, 1.0)?;
    hard_shock(
        initial_volume_fraction,
        1.0 - 1e-12,
        hard_sphere::compressibility_factor,
    )
}

/// Goldshtein's radial distribution function g(ν) = [1 − (ν/ν_M)^{4ν_M/3}]^{−1}
/// [–] (Eq. 51, reconstructed), ν_M = [`GOLDSHTEIN_MAX_PACKING`].
pub fn goldshtein_rdf(volume_fraction: f64) -> f64 {
    let m = GOLDSHTEIN_MAX_PACKING;
    1.0 / (1.0 - (volume_fraction / m).powf(4.0 * m / 3.0))
}

/// Goldshtein et al.'s strong shock (Eqs. 49–50), z = 1 + 4νg(ν), ν₀ ∈ (0, ν_M).
pub fn goldshtein_shock(initial_volume_fraction: f64) -> Result<ShockRatios, TheoryError> {
    check_initial(initial_volume_fraction, GOLDSHTEIN_MAX_PACKING)?;
    hard_shock(
        initial_volume_fraction,
        GOLDSHTEIN_MAX_PACKING * (1.0 - 1e-12),
        |nu| 1.0 + 4.0 * nu * goldshtein_rdf(nu),
    )
}

/// Ideal-gas strong shock (Eqs. 28–29): ρ₁/ρ₀ = (γ+1)/(γ−1) = 4, U_s/u_w = (γ+1)/2 = 4/3.
pub fn ideal_gas_strong_shock() -> ShockRatios {
    ShockRatios {
        volume_fraction: f64::NAN,
        density_ratio: (GAMMA + 1.0) / (GAMMA - 1.0),
        shock_speed_ratio: 0.5 * (GAMMA + 1.0),
    }
}

/// Ideal-gas (γ = 5/3) piston shock at piston Mach number M_p0 = u_w/√(γT₀) > 0 [–]
/// (Eq. 27; Rankine–Hugoniot, solid lines of Figs. 5–6). An infinite M_p0
/// gives Eqs. 28–29. `volume_fraction` is left NaN (an ideal gas has none).
pub fn ideal_gas_piston_shock(piston_mach: f64) -> Result<ShockRatios, TheoryError> {
    if piston_mach.is_nan() || piston_mach <= 0.0 {
        return Err(TheoryError::Domain {
            name: "M_p0",
            value: piston_mach,
            domain: "(0, inf]",
        });
    }
    if piston_mach.is_infinite() {
        return Ok(ideal_gas_strong_shock());
    }
    let b = 0.25 * (GAMMA + 1.0) * piston_mach;
    let shock_mach = b + (b * b + 1.0).sqrt();
    let m2 = shock_mach * shock_mach;
    Ok(ShockRatios {
        volume_fraction: f64::NAN,
        density_ratio: (GAMMA + 1.0) * m2 / ((GAMMA - 1.0) * m2 + 2.0),
        shock_speed_ratio: shock_mach / piston_mach,
    })
}

/// Scaled residuals of Eqs. 39–40 at (ν₁, T₁*): f (n₁* − n₀*)/(Π n₀* n₁*) and 2g/Π.
fn residuals(
    nu0: f64,
    pi: f64,
    nu1: f64,
    t1: f64,
    method: Derivative,
) -> Result<[f64; 2], TheoryError> {
    let (z, psi) = eos::compressibility_and_energy_ratio(nu1, t1, method)?;
    Ok([
        t1 * z * (nu1 - nu0) / (pi * nu0) - 1.0,
        2.0 * t1 * psi / pi - 1.0,
    ])
}

fn norm(r: &[f64; 2]) -> f64 {
    r[0].abs().max(r[1].abs())
}

/// Solves the strong shock (Eqs. 39–42) for ν₀ ∈ (0, 1) and Π > 0, with z and
/// ψ by `method` ([`Derivative::Envelope`] for the accurate solution,
/// [`Derivative::PaperForward`] for the paper's). See the module docs.
pub fn strong_shock(
    initial_volume_fraction: f64,
    piston_parameter: f64,
    method: Derivative,
) -> Result<StrongShock, TheoryError> {
    let nu0 = initial_volume_fraction;
    let pi = piston_parameter;
    check_initial(nu0, 1.0)?;
    if !(pi > 0.0 && pi.is_finite()) {
        return Err(TheoryError::Domain {
            name: "Pi",
            value: pi,
            domain: "(0, inf)",
        });
    }
    // Safe start: hard spheres (exact as Π → 0), else the ideal gas.
    let nu_start = match hard_sphere_shock(nu0) {
        Ok(hs) => hs.volume_fraction,
        Err(_) => (4.0 * nu0).min(0.5 * (nu0 + MAX_VOLUME_FRACTION)),
    };
    let admissible = |nu1: f64| nu1 > nu0 && nu1 < MAX_VOLUME_FRACTION;
    let (mut x0, mut x1) = (nu_start.ln(), (pi / 3.0).ln());
    let mut r = residuals(nu0, pi, x0.exp(), x1.exp(), method)?;
    let mut iterations = 0;
    while norm(&r) > NEWTON_TOLERANCE {
        if iterations >= MAX_ITERATIONS {
            return Err(TheoryError::NoConvergence {
                what: "strong-shock Newton-Raphson",
                iterations,
                residual: norm(&r),
            });
        }
        iterations += 1;
        // Central-difference Jacobian in (ln ν₁, ln T₁*) (Eqs. 41–42).
        let h = JACOBIAN_STEP;
        let mut jac = [[0.0; 2]; 2];
        for (k, column) in [(h, 0.0), (0.0, h)].into_iter().enumerate() {
            let plus = residuals(
                nu0,
                pi,
                (x0 + column.0).exp(),
                (x1 + column.1).exp(),
                method,
            )?;
            let minus = residuals(
                nu0,
                pi,
                (x0 - column.0).exp(),
                (x1 - column.1).exp(),
                method,
            )?;
            for i in 0..2 {
                jac[i][k] = (plus[i] - minus[i]) / (2.0 * h);
            }
        }
        let det = jac[0][0] * jac[1][1] - jac[0][1] * jac[1][0];
        if !(det.is_finite() && det != 0.0) {
            return Err(TheoryError::NoConvergence {
                what: "strong-shock Newton-Raphson (singular Jacobian)",
                iterations,
                residual: norm(&r),
            });
        }
        let d0 = -(jac[1][1] * r[0] - jac[0][1] * r[1]) / det;
        let d1 = -(jac[0][0] * r[1] - jac[1][0] * r[0]) / det;
        // Damped step: halve until admissible and the residual decreases.
        let mut lambda = 1.0;
        let mut accepted = None;
        for _ in 0..40 {
            let (y0, y1) = (x0 + lambda * d0, x1 + lambda * d1);
            if admissible(y0.exp()) {
                if let Ok(rn) = residuals(nu0, pi, y0.exp(), y1.exp(), method) {
                    if norm(&rn) < norm(&r) {
                        accepted = Some((y0, y1, rn));
                        break;
                    }
                }
            }
            lambda *= 0.5;
        }
        match accepted {
            Some((y0, y1, rn)) => {
                x0 = y0;
                x1 = y1;
                r = rn;
            }
            // No decrease along the Newton direction: at round-off level the
            // iteration has converged as far as it can; otherwise report.
            None if norm(&r) < 1e-11 => break,
            None => {
                return Err(TheoryError::NoConvergence {
                    what: "strong-shock Newton-Raphson (no descent)",
                    iterations,
                    residual: norm(&r),
                });
            }
        }
    }
    let (nu1, t1) = (x0.exp(), x1.exp());
    let point = eos::state_point(nu1, t1, method)?;
    Ok(StrongShock {
        initial_volume_fraction: nu0,
        piston_parameter: pi,
        volume_fraction: nu1,
        t_star: t1,
        compressibility_factor: point.compressibility_factor,
        energy_ratio: point.energy_ratio,
        zeta: point.zeta,
        reference_packing: point.reference_packing,
        iterations,
        residual: norm(&r),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ideal_gas_finite_mach_limits_and_mass_balance() {
        let strong = ideal_gas_piston_shock(f64::INFINITY).unwrap();
        assert_eq!(strong.density_ratio, 4.0);
        assert!((strong.shock_speed_ratio - 4.0 / 3.0).abs() < 1e-15);
        let big = ideal_gas_piston_shock(1e6).unwrap();
        assert!((big.density_ratio - 4.0).abs() < 1e-9);
        assert!((big.shock_speed_ratio - 4.0 / 3.0).abs() < 1e-6);
        for &m in &[0.1, 1.24, 3.71, 6.18] {
            let s = ideal_gas_piston_shock(m).unwrap();
            // Mass balance (Eq. 30): U_s/u_w = r/(r − 1).
            let r = s.density_ratio;
            assert!((s.shock_speed_ratio - r / (r - 1.0)).abs() < 1e-12 * s.shock_speed_ratio);
            // Weak piston: an acoustic wave, U_s → a₀, ρ₁/ρ₀ → 1.
            assert!(r > 1.0 && r < 4.0);
        }
        let weak = ideal_gas_piston_shock(1e-6).unwrap();
        assert!((weak.shock_speed_ratio * 1e-6 - 1.0).abs() < 1e-6);
        assert!(ideal_gas_piston_shock(0.0).is_err());
        assert!(ideal_gas_piston_shock(f64::NAN).is_err());
    }

    #[test]
    fn hard_sphere_shock_is_dilute_ideal() {
        let s = hard_sphere_shock(1e-9).unwrap();
        assert!((s.density_ratio - 4.0).abs() < 1e-7);
        let g = goldshtein_shock(1e-9).unwrap();
        assert!((g.shock_speed_ratio - 4.0 / 3.0).abs() < 1e-7);
        assert!(goldshtein_shock(0.7).is_err());
    }
}
