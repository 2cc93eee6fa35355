//! The paper's theory: hard-sphere reference, perturbation equation of state,
//! strong shocks, speed of sound and the contact-time estimate.
//!
//! Equation numbers are those of the paper as rebuilt in
//! `shared/physics/EQUATIONS.md`; `notes/theory.md` describes the numerical
//! choices. All functions take and return reduced (dimensionless) quantities
//! unless their docs say otherwise: ν (solid fraction), n* = 6ν/π,
//! T* = m T/Γ and Π = m u_w²/Γ.

pub mod contact_time;
pub mod eos;
pub mod hard_sphere;
pub mod perturbation;
pub mod shock;
pub mod solve;
pub mod sound;

/// A failure of the theory: an argument outside the domain of a formula, or
/// a solver that found no answer. Converted into [`crate::Error::Internal`]
/// (the command line validates user input itself, before calling the theory).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TheoryError {
    /// An argument is outside the domain where the formula is defined.
    #[error("{name} = {value} is outside {domain}")]
    Domain {
        /// Symbol of the argument (e.g. `nu`, `T*`).
        name: &'static str,
        /// The value given.
        value: f64,
        /// The admissible range.
        domain: &'static str,
    },
    /// No minimum of the Gibbs–Bogoliubov bound in ζ ∈ (0.001, 1).
    #[error(
        "no minimum of the Gibbs-Bogoliubov bound over zeta at nu = {volume_fraction}, T* = {t_star}"
    )]
    NoMinimum {
        /// ν [–].
        volume_fraction: f64,
        /// T* [–].
        t_star: f64,
    },
    /// A root finder found no bracket or an iteration did not converge.
    #[error("{what} did not converge after {iterations} iterations (residual {residual:e})")]
    NoConvergence {
        /// What was being solved.
        what: &'static str,
        /// Iterations used.
        iterations: usize,
        /// Last residual (max-norm of the scaled equations) [–].
        residual: f64,
    },
}

impl From<TheoryError> for crate::Error {
    fn from(e: TheoryError) -> Self {
        crate::Error::Internal(format!("theory: {e}"))
    }
}
