//! Equation of state of the Hertz fluid from the perturbation theory:
//! compressibility factor z(ν, T*) (Eqs. 14, 17, 19) and energy ratio
//! ψ(ν, T*) = e/T (Eqs. 18, 20). Everything here is dimensionless.
//!
//! z = 1 + n* (∂A^e*/∂n*)_{T*} and ψ = 3/2 − T* (∂A^e*/∂T*)_{n*}, with A^e*
//! the minimised bound of [`perturbation::minimise`]. Three ways to take the
//! derivatives ([`Derivative`]):
//!
//! * **envelope** (default, exact): A^e* is stationary in ζ at ζ_m, so the
//!   derivatives may be taken at fixed ζ (sheet §7.1):
//!   ψ = 3/2 + S and z = z0(ν_h) + S + (12 ν ν_h / T*) ∂J/∂η, with
//!   S = 12 ν J / T*. Accurate to round-off once ζ_m is (it is polished to
//!   round-off).
//! * **central differences** of the minimised A^e* in ln n* and ln T*, with a
//!   relative step h: z = 1 + [A(n*(1+h)) − A(n*(1−h))]/(2h) and likewise ψ.
//!   Truncation error O(h²), round-off ~1e-16 |A|/h. Measured against the
//!   envelope values on the reference grid: worst relative error of z
//!   1.4e-8 at h = 1e-4 and 5.7e-10 at [`CENTRAL_STEP`] = 2e-5 (ν = 0.5,
//!   T* = 1e-8), of ψ 4.7e-11 (`tests/theory_reference.rs`).
//! * **the paper's forward differences** (Section III): Δn* = 0.01 n* and
//!   ΔT* = 0.01 T*, z = 1 + [A(1.01 n*) − A(n*)]/0.01, ψ = 3/2 −
//!   [A(1.01 T*) − A(T*)]/0.01. Biased by O(1 %) (up to +1.2 % in z at
//!   ν = 0.5); available so the paper's own curves can be shown.

use crate::theory::TheoryError;
use crate::theory::hard_sphere;
use crate::theory::perturbation::{self, Minimum};

/// Relative step of the default central differences (see the module docs).
pub const CENTRAL_STEP: f64 = 2e-5;

/// The paper's relative forward-difference step, Δn*/n* = ΔT*/T* = 0.01 (Section III).
pub const PAPER_STEP: f64 = 0.01;

/// How z and ψ are obtained from A^e*(n*, T*).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum Derivative {
    /// Exact envelope formulas at ζ_m (sheet §7.1).
    #[default]
    Envelope,
    /// Central differences of A^e* with this relative step in n* and T*.
    Central {
        /// h [–]: n* → n* (1 ± h), T* → T* (1 ± h).
        relative_step: f64,
    },
    /// The paper's 1 % forward differences.
    PaperForward,
}

/// One state point of the theory at (ν, T*), all fields dimensionless.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StatePoint {
    /// ν, the solid fraction.
    pub volume_fraction: f64,
    /// T* = m T / Γ.
    pub t_star: f64,
    /// ζ_m, the reduced diameter d/2R of the best hard-sphere reference.
    pub zeta: f64,
    /// ν_h = ν ζ_m³, the packing fraction of the reference.
    pub reference_packing: f64,
    /// A^e* = A^e/(N m T), the minimised reduced excess free energy (Eq. 16).
    pub excess_free_energy: f64,
    /// S = ⟨Φ'⟩₀/(N m T): mean elastic energy per particle over m T (Eq. 20).
    pub elastic_energy: f64,
    /// z = p/(n m T) (Eq. 19), by the chosen [`Derivative`].
    pub compressibility_factor: f64,
    /// ψ = e/T (Eq. 20), by the chosen [`Derivative`].
    pub energy_ratio: f64,
}

impl StatePoint {
    /// n* = 6ν/π [–].
    pub fn reduced_density(&self) -> f64 {
        crate::units::reduced_density_from_volume_fraction(self.volume_fraction)
    }

    /// Elastic share of the internal energy, (ψ − 3/2)/ψ = 1 − 3/(2ψ) [–] (Eqs. 20, 46).
    pub fn elastic_energy_fraction(&self) -> f64 {
        1.0 - 1.5 / self.energy_ratio
    }

    /// Hard-sphere z0(ν) at the same solid fraction [–] (Eq. 15).
    pub fn hard_sphere_compressibility_factor(&self) -> f64 {
        hard_sphere::compressibility_factor(self.volume_fraction)
    }

    /// Largest relative deviation of the Eq. 13 polynomial from the exact PY g
    /// on [1, 1/ζ_m] at ν_h [–]; below 0.01 means "within 1 %" (sheet §8, Fig. 2).
    pub fn polynomial_rdf_deviation(&self) -> f64 {
        hard_sphere::max_relative_deviation_polynomial(1.0 / self.zeta, self.reference_packing)
    }
}

/// The minimised reduced excess free energy A^e*(ν, T*) [–] (Eq. 16).
pub fn excess_free_energy(volume_fraction: f64, t_star: f64) -> Result<f64, TheoryError> {
    Ok(perturbation::minimise(volume_fraction, t_star)?.excess_free_energy())
}

/// The state point at volume fraction ν ∈ (0, 1) and T* > 0, with z and ψ by `method`.
pub fn state_point(
    volume_fraction: f64,
    t_star: f64,
    method: Derivative,
) -> Result<StatePoint, TheoryError> {
    let minimum = perturbation::minimise(volume_fraction, t_star)?;
    let (z, psi) = match method {
        Derivative::Envelope => envelope(volume_fraction, t_star, &minimum),
        Derivative::Central { relative_step: h } => {
            if !(h > 0.0 && h < 0.5) {
                return Err(TheoryError::Domain {
                    name: "relative_step",
                    value: h,
                    domain: "(0, 0.5)",
                });
            }
            let a = |nu: f64, ts: f64| excess_free_energy(nu, ts);
            let dn = (a(volume_fraction * (1.0 + h), t_star)?
                - a(volume_fraction * (1.0 - h), t_star)?)
                / (2.0 * h);
            let dt = (a(volume_fraction, t_star * (1.0 + h))?
                - a(volume_fraction, t_star * (1.0 - h))?)
                / (2.0 * h);
            (1.0 + dn, 1.5 - dt)
        }
        Derivative::PaperForward => {
            let h = PAPER_STEP;
            let a0 = minimum.excess_free_energy();
            let dn = (excess_free_energy(volume_fraction * (1.0 + h), t_star)? - a0) / h;
            let dt = (excess_free_energy(volume_fraction, t_star * (1.0 + h))? - a0) / h;
            (1.0 + dn, 1.5 - dt)
        }
    };
    Ok(StatePoint {
        volume_fraction,
        t_star,
        zeta: minimum.zeta(),
        reference_packing: minimum.trial.reference_packing,
        excess_free_energy: minimum.excess_free_energy(),
        elastic_energy: minimum.trial.perturbation,
        compressibility_factor: z,
        energy_ratio: psi,
    })
}

/// Envelope formulas (sheet §7.1): z = z0(ν_h) + S + (12 ν ν_h/T*) ∂J/∂η, ψ = 3/2 + S.
fn envelope(volume_fraction: f64, t_star: f64, minimum: &Minimum) -> (f64, f64) {
    let t = &minimum.trial;
    let eta = t.reference_packing;
    let z = hard_sphere::compressibility_factor(eta)
        + t.perturbation
        + 12.0 * volume_fraction * eta / t_star * t.integral.d_eta;
    (z, 1.5 + t.perturbation)
}

/// z(ν, T*) and ψ(ν, T*) [–] by `method` (Eqs. 19, 20).
pub fn compressibility_and_energy_ratio(
    volume_fraction: f64,
    t_star: f64,
    method: Derivative,
) -> Result<(f64, f64), TheoryError> {
    let p = state_point(volume_fraction, t_star, method)?;
    Ok((p.compressibility_factor, p.energy_ratio))
}
