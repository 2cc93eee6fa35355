//! Slab profiles along one axis (DESIGN.md §5): bins of 4R from the lower
//! wall (the piston's current position on a piston axis, 0 on a periodic
//! axis), with the solid fraction, the mean velocity along the axis and the
//! granular temperature of each bin.

use std::fmt::Write as _;
use std::path::PathBuf;

use super::writer::write_text_atomic;
use super::{Observer, Sample};
use crate::Result;
use crate::Vec3;
use crate::system::{Boundaries, System};

/// One bin of a slab profile.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Slab {
    /// Bin centre along the axis \[m].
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

/// Bin width of the profiles, 4R \[m].
pub fn bin_width(radius: f64) -> f64 {
    4.0 * radius
}

/// The slab profile of `system` along `axis`.
pub fn slab_profile(system: &System, axis: usize) -> Vec<Slab> {
    slabs(
        &system.boundaries,
        system.constants.radius,
        system.time,
        system
            .positions
            .iter()
            .zip(&system.velocities)
            .map(|(p, v)| (*p, *v)),
        axis,
    )
}

/// The slab profile along `axis` of particles of radius `radius` \[m] given
/// as (position \[m], velocity [m/s]) pairs at `time` \[s] in `boundaries`.
pub fn slabs(
    boundaries: &Boundaries,
    radius: f64,
    time: f64,
    particles: impl Iterator<Item = (Vec3, Vec3)>,
    axis: usize,
) -> Vec<Slab> {
    let width = bin_width(radius);
    let b = boundaries;
    let lower = if b.periodic[axis] {
        0.0
    } else {
        b.lower_wall(axis, time)
    };
    let length = b.lengths[axis] - lower;
    let bins = ((length / width).ceil() as usize).max(1);
    let mut count = vec![0usize; bins];
    let mut sum = vec![Vec3::zeros(); bins];
    let mut square = vec![Vec3::zeros(); bins];
    for (p, v) in particles {
        let x = if b.periodic[axis] {
            p[axis].rem_euclid(b.lengths[axis])
        } else {
            p[axis]
        };
        let k = (((x - lower) / width).floor().max(0.0) as usize).min(bins - 1);
        count[k] += 1;
        sum[k] += v;
        square[k] += v.component_mul(&v);
    }
    let cross: f64 = (0..3)
        .filter(|&a| a != axis)
        .map(|a| b.lengths[a])
        .product();
    let particle_volume = crate::units::particle_volume(radius);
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

/// Samples slab profiles along one axis when its trigger fires; keeps them
/// (for the shock analysis) with the piston work at each, and writes
/// `profiles.csv` atomically at checkpoints when given a directory.
#[derive(Debug, Clone)]
pub struct ProfileObserver {
    axis: usize,
    boundaries: Boundaries,
    radius: f64,
    dir: Option<PathBuf>,
    text: String,
    /// (time \[s], slabs) of every sample.
    pub samples: Vec<(f64, Vec<Slab>)>,
    /// (time \[s], work done by the piston so far \[J]) at every sample.
    pub piston_work: Vec<(f64, f64)>,
}

impl ProfileObserver {
    /// Profiles along `axis` (0..3) of a box with `boundaries`, particles of
    /// radius `radius` \[m]; `dir` receives `profiles.csv`.
    pub fn new(axis: usize, boundaries: Boundaries, radius: f64, dir: Option<PathBuf>) -> Self {
        Self {
            axis,
            boundaries,
            radius,
            dir,
            text: "time_s,bin_center_m,volume_fraction,mean_velocity_m_s,temperature_m2_s2,particles\n"
                .into(),
            samples: Vec::new(),
            piston_work: Vec::new(),
        }
    }

    /// Mean pressure on the piston \[Pa] between the samples at or after
    /// times `a` and `b` \[s]: the piston's work over u_w, the area and the
    /// time (NaN without a piston on this axis or without two samples).
    pub fn piston_pressure(&self, a: f64, b: f64) -> f64 {
        let speed = self.boundaries.lower_wall_speed(self.axis);
        let area: f64 = (0..3)
            .filter(|&k| k != self.axis)
            .map(|k| self.boundaries.lengths[k])
            .product();
        let at = |t: f64| self.piston_work.iter().find(|(s, _)| *s >= t).copied();
        match (at(a), at(b)) {
            (Some((ta, wa)), Some((tb, wb))) if tb > ta && speed != 0.0 => {
                (wb - wa) / (speed * area * (tb - ta))
            }
            _ => f64::NAN,
        }
    }
}

impl Observer for ProfileObserver {
    fn sample(&mut self, sample: &Sample<'_>) -> Result<()> {
        let slabs = slabs(
            &self.boundaries,
            self.radius,
            sample.time,
            sample
                .positions
                .iter()
                .zip(sample.velocities)
                .map(|(p, v)| (Vec3::from(*p), Vec3::from(*v))),
            self.axis,
        );
        for slab in &slabs {
            let _ = writeln!(
                self.text,
                "{:.12e},{:.12e},{:.12e},{:.12e},{:.12e},{}",
                sample.time,
                slab.center,
                slab.volume_fraction,
                slab.mean_velocity,
                slab.temperature,
                slab.particles
            );
        }
        self.samples.push((sample.time, slabs));
        self.piston_work
            .push((sample.time, sample.thermo.piston_work));
        Ok(())
    }

    fn checkpoint(&mut self) -> Result<()> {
        match &self.dir {
            Some(dir) => write_text_atomic(dir, "profiles.csv", &self.text),
            None => Ok(()),
        }
    }

    fn finish(&mut self, _sample: &Sample<'_>) -> Result<()> {
        self.checkpoint()
    }
}
