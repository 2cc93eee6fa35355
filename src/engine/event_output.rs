//! Files a hard or hybrid run writes while it runs (beside `summary.json`,
//! which the CLI writes at the end): `manifest.json` at the start,
//! `timeseries.csv` and `profiles.csv` rewritten atomically after every
//! block (so an interrupted run keeps everything up to its last block, each
//! file complete), and on request one extended-XYZ file per frame in
//! `trajectory/` (OVITO reads the sequence `frame_*.xyz`).

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use serde::Serialize;

use super::event_loop::EventEngine;
use crate::Result;
use crate::derived::Derived;
use crate::event::Calendar;
use crate::observe::writer::{write_json_atomic, write_text_atomic};
use crate::scene::Scene;

/// `manifest.json`: what produced a run.
#[derive(Debug, Serialize)]
struct Manifest<'a> {
    softgran_version: &'static str,
    git_commit: &'static str,
    scene_file: &'a str,
    scene: &'a Scene,
    derived: &'a Derived,
}

/// The time-series, profile and trajectory writers of one run.
pub struct Outputs {
    dir: PathBuf,
    /// Sampling interval [s].
    every: f64,
    /// Next sample time [s].
    next: f64,
    trajectory: bool,
    frames: u64,
    profile_axis: Option<usize>,
    series: String,
    profiles: String,
}

impl Outputs {
    /// Opens the outputs of a run into `dir` and writes the manifest.
    pub fn start(
        dir: &Path,
        scene: &Scene,
        derived: &Derived,
        file: &str,
        start: f64,
    ) -> Result<Self> {
        let manifest = Manifest {
            softgran_version: env!("CARGO_PKG_VERSION"),
            git_commit: option_env!("SOFTGRAN_GIT_COMMIT").unwrap_or("unknown"),
            scene_file: file,
            scene,
            derived,
        };
        write_json_atomic(dir, "manifest.json", &manifest)?;
        let every = match scene.output.sample_every {
            crate::scene::Span::CollisionsPerParticle(c) => c * derived.mean_free_time,
            span => derived.span_seconds(span).unwrap_or(derived.mean_free_time),
        };
        let profile_axis = scene
            .output
            .profile_axis
            .or(scene.piston.map(|p| p.axis))
            .map(|a| a.index());
        Ok(Self {
            dir: dir.to_path_buf(),
            every,
            next: start,
            trajectory: scene.output.trajectory,
            frames: 0,
            profile_axis,
            series: "time_s,phase,temperature_m2_s2,t_star,kinetic_j,elastic_j,total_j,piston_work_j,pair_touches,events\n".into(),
            profiles: "time_s,bin_center_m,volume_fraction,mean_velocity_m_s,temperature_m2_s2,particles\n".into(),
        })
    }

    /// Runs `engine` to absolute time `t`, sampling at every due time on the way.
    pub fn run_to<C: Calendar>(
        outputs: &mut Option<Self>,
        engine: &mut EventEngine<C>,
        t: f64,
        phase: u8,
    ) -> Result<()> {
        if let Some(o) = outputs.as_mut() {
            while o.next <= t {
                engine.run_until(o.next)?;
                o.sample(engine, phase)?;
                o.next += o.every;
            }
        }
        engine.run_until(t)
    }

    fn sample<C: Calendar>(&mut self, engine: &EventEngine<C>, phase: u8) -> Result<()> {
        let s = engine.snapshot();
        let kinetic = s.kinetic_energy();
        let elastic = engine.elastic_energy();
        let work = match engine.boundaries().piston {
            Some(p) => -p.speed * engine.wall_impulse()[2 * p.axis],
            None => 0.0,
        };
        let temperature = s.temperature();
        let stats = engine.statistics();
        let _ = writeln!(
            self.series,
            "{:.12e},{phase},{:.12e},{:.12e},{:.12e},{:.12e},{:.12e},{:.12e},{},{}",
            s.time,
            temperature,
            s.constants.t_star(temperature),
            kinetic,
            elastic,
            kinetic + elastic,
            work,
            stats.pair_touches,
            stats.events()
        );
        if let Some(axis) = self.profile_axis {
            self.profile(&s, axis);
        }
        if self.trajectory {
            self.frame(&s)?;
        }
        Ok(())
    }

    /// Slab profile along `axis`, bins of 4R from the lower wall (or 0).
    fn profile(&mut self, s: &crate::system::System, axis: usize) {
        let width = 4.0 * s.constants.radius;
        let lower = s.boundaries.lower_wall(axis, s.time);
        let lower = if s.boundaries.periodic[axis] {
            0.0
        } else {
            lower
        };
        let length = s.boundaries.lengths[axis] - lower;
        let bins = ((length / width).ceil() as usize).max(1);
        let mut count = vec![0usize; bins];
        let mut velocity = vec![0.0f64; bins];
        let mut square = vec![crate::Vec3::zeros(); bins];
        let mut mean = vec![crate::Vec3::zeros(); bins];
        for (p, v) in s.positions.iter().zip(&s.velocities) {
            let b = (((p[axis] - lower) / width).floor().max(0.0) as usize).min(bins - 1);
            count[b] += 1;
            velocity[b] += v[axis];
            mean[b] += v;
            square[b] += v.component_mul(v);
        }
        let cross = s
            .boundaries
            .lengths
            .iter()
            .enumerate()
            .filter(|&(a, _)| a != axis)
            .map(|(_, l)| l)
            .product::<f64>();
        let particle_volume = crate::units::particle_volume(s.constants.radius);
        for b in 0..bins {
            let n = count[b] as f64;
            let (u, t) = if count[b] > 0 {
                let m = mean[b] / n;
                let var = square[b] / n - m.component_mul(&m);
                (velocity[b] / n, (var.x + var.y + var.z) / 3.0)
            } else {
                (0.0, 0.0)
            };
            let _ = writeln!(
                self.profiles,
                "{:.12e},{:.12e},{:.12e},{:.12e},{:.12e},{}",
                s.time,
                lower + (b as f64 + 0.5) * width,
                n * particle_volume / (cross * width),
                u,
                t,
                count[b]
            );
        }
    }

    fn frame(&mut self, s: &crate::system::System) -> Result<()> {
        let l = s.boundaries.lengths;
        let mut text = String::with_capacity(80 * s.len() + 200);
        let _ = writeln!(text, "{}", s.len());
        let _ = writeln!(
            text,
            "Lattice=\"{:e} 0 0 0 {:e} 0 0 0 {:e}\" Properties=species:S:1:pos:R:3:velo:R:3:radius:R:1 Time={:e} pbc=\"{} {} {}\"",
            l[0],
            l[1],
            l[2],
            s.time,
            if s.boundaries.periodic[0] { "T" } else { "F" },
            if s.boundaries.periodic[1] { "T" } else { "F" },
            if s.boundaries.periodic[2] { "T" } else { "F" }
        );
        for (p, v) in s.positions.iter().zip(&s.velocities) {
            let _ = writeln!(
                text,
                "P {:e} {:e} {:e} {:e} {:e} {:e} {:e}",
                p.x, p.y, p.z, v.x, v.y, v.z, s.constants.radius
            );
        }
        write_text_atomic(
            &self.dir.join("trajectory"),
            &format!("frame_{:06}.xyz", self.frames),
            &text,
        )?;
        self.frames += 1;
        Ok(())
    }

    /// Rewrites `timeseries.csv` (and `profiles.csv`) atomically.
    pub fn flush(&self) -> Result<()> {
        write_text_atomic(&self.dir, "timeseries.csv", &self.series)?;
        if self.profile_axis.is_some() {
            write_text_atomic(&self.dir, "profiles.csv", &self.profiles)?;
        }
        Ok(())
    }
}
