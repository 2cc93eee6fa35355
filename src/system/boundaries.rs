//! The box: per-axis periodic or walled boundaries, and the optional piston.

use crate::Vec3;
use crate::scene::{Boundary, Scene};

/// A moving lower wall: at time t it stands at `speed · t` on `axis`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PistonWall {
    /// Axis index 0, 1 or 2.
    pub axis: usize,
    /// u_w [m/s] > 0, into the box.
    pub speed: f64,
}

/// Geometry of the simulation box [0, L_x) × [0, L_y) × [0, L_z).
#[derive(Debug, Clone, PartialEq)]
pub struct Boundaries {
    /// L_i \[m].
    pub lengths: [f64; 3],
    /// Whether each axis is periodic (else it has walls at 0 and L_i).
    pub periodic: [bool; 3],
    /// The moving lower wall, if any (its axis is walled).
    pub piston: Option<PistonWall>,
}

impl Boundaries {
    /// The box of a validated scene.
    pub fn from_scene(scene: &Scene) -> Self {
        Self {
            lengths: scene.box_lengths(),
            periodic: scene.domain.boundary.map(|b| b == Boundary::Periodic),
            piston: scene.piston.map(|p| PistonWall {
                axis: p.axis.index(),
                speed: p.speed,
            }),
        }
    }

    /// Whether any axis has walls.
    pub fn has_walls(&self) -> bool {
        self.periodic.iter().any(|p| !p)
    }

    /// Minimum image of a separation vector `d` \[m] on the periodic axes.
    #[inline]
    pub fn minimum_image(&self, mut d: Vec3) -> Vec3 {
        for axis in 0..3 {
            if self.periodic[axis] {
                let l = self.lengths[axis];
                let x = d[axis];
                // A branch instead of `round` (a libm call on baseline
                // x86-64) for the common case of less than 1.5 L.
                if x.abs() > 0.5 * l {
                    d[axis] = if x.abs() < 1.5 * l {
                        x - l.copysign(x)
                    } else {
                        x - l * (x / l).round()
                    };
                }
            }
        }
        d
    }

    /// Wraps a position \[m] into [0, L) on the periodic axes.
    #[inline]
    pub fn wrap(&self, p: &mut Vec3) {
        for axis in 0..3 {
            if self.periodic[axis] {
                let l = self.lengths[axis];
                // Inside [0, L) rem_euclid is the identity: skip its libm call.
                if (0.0..l).contains(&p[axis]) {
                    continue;
                }
                p[axis] = p[axis].rem_euclid(l);
                // rem_euclid can return l itself for tiny negative inputs.
                if p[axis] >= l {
                    p[axis] = 0.0;
                }
            }
        }
    }

    /// Position \[m] of the lower wall of a walled `axis` at `time` \[s].
    #[inline]
    pub fn lower_wall(&self, axis: usize, time: f64) -> f64 {
        match self.piston {
            Some(p) if p.axis == axis => p.speed * time,
            _ => 0.0,
        }
    }

    /// Velocity [m/s] of the lower wall of `axis`.
    #[inline]
    pub fn lower_wall_speed(&self, axis: usize) -> f64 {
        match self.piston {
            Some(p) if p.axis == axis => p.speed,
            _ => 0.0,
        }
    }

    /// Position \[m] of the upper wall of a walled `axis`.
    #[inline]
    pub fn upper_wall(&self, axis: usize) -> f64 {
        self.lengths[axis]
    }

    /// Volume \[m³] between the walls at `time` \[s] (shrinks with the piston).
    pub fn volume(&self, time: f64) -> f64 {
        let mut v = 1.0;
        for axis in 0..3 {
            v *= self.upper_wall(axis) - self.lower_wall(axis, time);
        }
        v
    }
}
