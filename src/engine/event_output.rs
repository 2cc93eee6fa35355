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
use crate::observe::profile::{Slab, slab_profile};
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
    /// Where files go (None: keep samples in memory only).
    dir: Option<PathBuf>,
    /// Sampling interval [s].
    every: f64,
    /// Next sample time [s].
    next: f64,
    trajectory: bool,
    frames: u64,
    profile_axis: Option<usize>,
    series: String,
    profiles: String,
    /// Profile samples (time [s], slabs), kept for the shock analysis.
    pub profile_samples: Vec<(f64, Vec<Slab>)>,
    /// Momentum given to the lower wall of the profile axis at each profile
    /// sample (time [s], impulse [kg m/s]).
    pub piston_impulse: Vec<(f64, f64)>,
}

impl Outputs {
    /// Opens the outputs of a run: into `dir` (writing the manifest now), or
    /// in memory only when `dir` is None.
    pub fn start(
        dir: Option<&Path>,
        scene: &Scene,
        derived: &Derived,
        file: &str,
        start: f64,
    ) -> Result<Self> {
        if let Some(dir) = dir {
            let manifest = Manifest {
                softgran_version: env!("CARGO_PKG_VERSION"),
                git_commit: option_env!("SOFTGRAN_GIT_COMMIT").unwrap_or("unknown"),
                scene_file: file,
                scene,
                derived,
            };
            write_json_atomic(dir, "manifest.json", &manifest)?;
        }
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
            dir: dir.map(Path::to_path_buf),
            every,
            next: start,
            trajectory: scene.output.trajectory,
            frames: 0,
            profile_axis,
            series: "time_s,phase,temperature_m2_s2,t_star,kinetic_j,elastic_j,total_j,piston_work_j,pair_touches,events\n".into(),
            profiles: "time_s,bin_center_m,volume_fraction,mean_velocity_m_s,temperature_m2_s2,particles\n".into(),
            profile_samples: Vec::new(),
            piston_impulse: Vec::new(),
        })
    }

    /// Runs `engine` to absolute time `t`, sampling at every due time on the way.
    pub fn run_to<C: Calendar>(
        &mut self,
        engine: &mut EventEngine<C>,
        t: f64,
        phase: u8,
    ) -> Result<()> {
        while self.next <= t {
            engine.run_until(self.next)?;
            self.sample(engine, phase)?;
            self.next += self.every;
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
            let slabs = slab_profile(&s, axis);
            for slab in &slabs {
                let _ = writeln!(
                    self.profiles,
                    "{:.12e},{:.12e},{:.12e},{:.12e},{:.12e},{}",
                    s.time,
                    slab.center,
                    slab.volume_fraction,
                    slab.mean_velocity,
                    slab.temperature,
                    slab.particles
                );
            }
            self.profile_samples.push((s.time, slabs));
            self.piston_impulse
                .push((s.time, engine.wall_impulse()[2 * axis]));
        }
        if self.trajectory && self.dir.is_some() {
            self.frame(&s)?;
        }
        Ok(())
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
        if let Some(dir) = &self.dir {
            write_text_atomic(
                &dir.join("trajectory"),
                &format!("frame_{:06}.xyz", self.frames),
                &text,
            )?;
        }
        self.frames += 1;
        Ok(())
    }

    /// Rewrites `timeseries.csv` (and `profiles.csv`) atomically.
    pub fn flush(&self) -> Result<()> {
        let Some(dir) = &self.dir else { return Ok(()) };
        write_text_atomic(dir, "timeseries.csv", &self.series)?;
        if self.profile_axis.is_some() {
            write_text_atomic(dir, "profiles.csv", &self.profiles)?;
        }
        Ok(())
    }
}
