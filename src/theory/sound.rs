//! Speed of sound of the Hertz fluid (Eqs. 52–56), as a/√T [–].
//!
//! a² = (∂p/∂ρ)_s (Eq. 52). With p = ρ_p ν T z(ν, T) and e = ψ(ν, T) T,
//! Eqs. 53–55 give
//!
//! a²/T = z + ν (∂z/∂ν)_T + Y,   Y = [z + T (∂z/∂T)_ν]² / [ψ + T (∂ψ/∂T)_ν],
//!
//! with T ∂/∂T = T* ∂/∂T* at fixed material. The dilute limit is
//! a² = 5T/3; the hard-sphere form (Eq. 56) has z = z0(ν), ψ = 3/2.
//!
//! The second derivatives of A^e* inside ν ∂z/∂ν, T* ∂z/∂T* and T* ∂ψ/∂T*
//! are taken by central differences in ln ν and ln T* of the exact
//! (envelope) z and ψ (exact to ~1e-15). The two steps differ because the
//! errors differ: ν ∂z/∂ν is of the size of z and its error is truncation,
//! O(h²) (measured 3e-8 relative at h = 1e-4, 1.3e-9 at h = 2e-5), so
//! [`SOUND_STEP_NU`] = 2e-5; T* ∂z/∂T* and T* ∂ψ/∂T* are small when the
//! particles are hard (2e-5 at T* = 1e-8), so their relative error is
//! round-off, ~1e-15/(2h) divided by their size (measured 1.5e-7 at
//! h = 2e-5, 3e-8 at h = 1e-4), so [`SOUND_STEP_T`] = 1e-4. The measured
//! error of a/√T against the reference is below 1e-9 (`tests/theory_reference.rs`).
//! The paper's variant ([`Derivative::PaperForward`]) uses its 1 % forward
//! differences throughout: z and ψ from forward differences of A^e*, and
//! their derivatives again by 1 % forward differences.

use crate::theory::TheoryError;
use crate::theory::eos::{self, Derivative};
use crate::theory::hard_sphere;

/// Relative step in ν of the central difference ν ∂z/∂ν (see the module docs).
pub const SOUND_STEP_NU: f64 = 2e-5;

/// Relative step in T* of the central differences T* ∂z/∂T*, T* ∂ψ/∂T* (see the module docs).
pub const SOUND_STEP_T: f64 = 1e-4;

/// a/√T and its ingredients at one state point, all dimensionless.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SoundSpeed {
    /// a/√T (Eq. 54).
    pub a_over_sqrt_t: f64,
    /// z at the state point.
    pub compressibility_factor: f64,
    /// ψ at the state point.
    pub energy_ratio: f64,
    /// ν (∂z/∂ν)_{T*}.
    pub nu_dz_dnu: f64,
    /// T* (∂z/∂T*)_ν.
    pub t_dz_dt: f64,
    /// T* (∂ψ/∂T*)_ν.
    pub t_dpsi_dt: f64,
    /// Y of Eq. 55.
    pub y: f64,
}

/// a/√T at ν ∈ (0, 1), T* > 0 (Eqs. 54–55). `method` selects how z and ψ
/// are obtained ([`Derivative::Envelope`] for the accurate value); their
/// derivatives are central differences with [`SOUND_STEP_NU`] and
/// [`SOUND_STEP_T`], except for
/// [`Derivative::PaperForward`], which uses the paper's 1 % forward differences.
pub fn sound_speed(
    volume_fraction: f64,
    t_star: f64,
    method: Derivative,
) -> Result<SoundSpeed, TheoryError> {
    let eos = |nu: f64, ts: f64| eos::compressibility_and_energy_ratio(nu, ts, method);
    let (z, psi) = eos(volume_fraction, t_star)?;
    let (nu_dz_dnu, t_dz_dt, t_dpsi_dt) = match method {
        Derivative::PaperForward => {
            let h = eos::PAPER_STEP;
            let (zn, _) = eos(volume_fraction * (1.0 + h), t_star)?;
            let (zt, psit) = eos(volume_fraction, t_star * (1.0 + h))?;
            ((zn - z) / h, (zt - z) / h, (psit - psi) / h)
        }
        _ => {
            let (hn, ht) = (SOUND_STEP_NU, SOUND_STEP_T);
            let (zp, _) = eos(volume_fraction * (1.0 + hn), t_star)?;
            let (zm, _) = eos(volume_fraction * (1.0 - hn), t_star)?;
            let (ztp, psitp) = eos(volume_fraction, t_star * (1.0 + ht))?;
            let (ztm, psitm) = eos(volume_fraction, t_star * (1.0 - ht))?;
            (
                (zp - zm) / (2.0 * hn),
                (ztp - ztm) / (2.0 * ht),
                (psitp - psitm) / (2.0 * ht),
            )
        }
    };
    let y = (z + t_dz_dt).powi(2) / (psi + t_dpsi_dt);
    let a2 = z + nu_dz_dnu + y;
    if a2.is_nan() || a2 <= 0.0 {
        return Err(TheoryError::Domain {
            name: "a^2/T",
            value: a2,
            domain: "(0, inf) (mechanically unstable state)",
        });
    }
    Ok(SoundSpeed {
        a_over_sqrt_t: a2.sqrt(),
        compressibility_factor: z,
        energy_ratio: psi,
        nu_dz_dnu,
        t_dz_dt,
        t_dpsi_dt,
        y,
    })
}

/// Hard-sphere a/√T = sqrt(z0 [1 + (2/3) z0 + (ν/z0) dz0/dν]) [–] (Eq. 56), ν [–].
pub fn hard_sphere_sound_speed(volume_fraction: f64) -> f64 {
    let nu = volume_fraction;
    let z0 = hard_sphere::compressibility_factor(nu);
    (z0 + nu * hard_sphere::compressibility_factor_slope(nu) + 2.0 / 3.0 * z0 * z0).sqrt()
}

/// Ideal-gas a/√T = sqrt(5/3) [–] (dilute limit of Eq. 54, γ = 5/3).
pub fn ideal_gas_sound_speed() -> f64 {
    (5.0f64 / 3.0).sqrt()
}
