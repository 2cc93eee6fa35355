//! The paper's theory: hard-sphere reference, perturbation equation of state,
//! strong shocks, speed of sound and the contact-time estimate.

pub mod hard_sphere;
