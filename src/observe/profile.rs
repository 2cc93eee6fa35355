//! Slab profiles along one axis (DESIGN.md §5): bins of 4R from the lower
//! wall (the piston's current position on a piston axis, 0 on a periodic
//! axis), with the solid fraction, the mean velocity along the axis and the
//! granular temperature of each bin.

use crate::Vec3;
use crate::system::System;

/// One bin of a slab profile.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Slab {
    /// Bin centre along the axis [m].
    pub center: f64,
    /// Solid fraction ν of the bin [–] (particles counted by centre).
    pub volume_fraction: f64,
    /// Mean velocity along the axis [m/s].
    pub mean_velocity: f64,
    /// Granular temperature ⟨|v − u_bin|²⟩/3 [m² s⁻²].
    pub temperature: f64,
    /// Particles in the bin.
    pub particles: usize,
}

/// Bin width of the profiles, 4R [m].
pub fn bin_width(radius: f64) -> f64 {
    4.0 * radius
}

/// The slab profile of `system` along `axis`.
pub fn slab_profile(system: &System, axis: usize) -> Vec<Slab> {
    let width = bin_width(system.constants.radius);
    let b = &system.boundaries;
    let lower = if b.periodic[axis] {
        0.0
    } else {
        b.lower_wall(axis, system.time)
    };
    let length = b.lengths[axis] - lower;
    let bins = ((length / width).ceil() as usize).max(1);
    let mut count = vec![0usize; bins];
    let mut sum = vec![Vec3::zeros(); bins];
    let mut square = vec![Vec3::zeros(); bins];
    for (p, v) in system.positions.iter().zip(&system.velocities) {
        let k = (((p[axis] - lower) / width).floor().max(0.0) as usize).min(bins - 1);
        count[k] += 1;
        sum[k] += v;
        square[k] += v.component_mul(v);
    }
    let cross: f64 = (0..3)
        .filter(|&a| a != axis)
        .map(|a| b.lengths[a])
        .product();
    let particle_volume = crate::units::particle_volume(system.constants.radius);
    (0..bins)
        .map(|k| {
            let n = count[k] as f64;
            let (mean, temperature) = if count[k] > 0 {
                let m = sum[k] / n;
                let var = square[k] / n - m.component_mul(&m);
                (m[axis], (var.x + var.y + var.z) / 3.0)
            } else {
                (0.0, 0.0)
            };
            // The last bin may be cut by the far wall.
            let top = (lower + (k as f64 + 1.0) * width).min(b.lengths[axis]);
            let bottom = lower + k as f64 * width;
            Slab {
                center: 0.5 * (bottom + top),
                volume_fraction: n * particle_volume / (cross * (top - bottom)),
                mean_velocity: mean,
                temperature,
                particles: count[k],
            }
        })
        .collect()
}
