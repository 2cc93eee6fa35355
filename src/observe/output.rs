//! Run files every mode writes (beside `summary.json`, which the CLI writes
//! at the end): `manifest.json` at the start; `timeseries.csv` (one row per
//! sample) rewritten atomically at every checkpoint, so an interrupted run
//! keeps everything up to its last checkpoint and each file is complete; on
//! request one extended-XYZ file per sample in `trajectory/` (OVITO reads
//! the sequence `frame_*.xyz`) and `contacts.csv`, one row per contact that
//! ended in the measured stretch. Profiles are `observe::profile`'s.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use serde::Serialize;

use super::profile::ProfileObserver;
use super::writer::{write_json_atomic, write_text_atomic};
use super::{ContactRecord, Observer, Partner, Phase, Sample};
use crate::Result;
use crate::derived::Derived;
use crate::scene::Scene;
use crate::system::Boundaries;

/// `manifest.json`: what produced a run.
#[derive(Debug, Serialize)]
struct Manifest<'a> {
    softgran_version: &'static str,
    git_commit: &'static str,
    scene_file: &'a str,
    scene: &'a Scene,
    derived: &'a Derived,
}

/// Writes `manifest.json` (version, git commit, the scene as read, its
/// derived constants) into `dir`, atomically.
pub fn write_manifest(dir: &Path, scene: &Scene, derived: &Derived, file: &str) -> Result<()> {
    let manifest = Manifest {
        softgran_version: env!("CARGO_PKG_VERSION"),
        git_commit: option_env!("SOFTGRAN_GIT_COMMIT").unwrap_or("unknown"),
        scene_file: file,
        scene,
        derived,
    };
    write_json_atomic(dir, "manifest.json", &manifest)
}

/// Header of `timeseries.csv`.
pub const TIMESERIES_HEADER: &str = "time_s,phase,temperature_m2_s2,t_star,kinetic_j,elastic_j,total_j,piston_work_j,virial_integral_j_s,step\n";

/// `timeseries.csv`: one row per sample of the global state.
#[derive(Debug, Clone)]
pub struct TimeSeries {
    dir: PathBuf,
    /// m/Γ [s² m⁻²], so that T* = T m/Γ.
    t_star_per_temperature: f64,
    text: String,
}

impl TimeSeries {
    /// A series written into `dir`; `t_star_per_temperature` = m/Γ.
    pub fn new(dir: &Path, t_star_per_temperature: f64) -> Self {
        Self {
            dir: dir.to_path_buf(),
            t_star_per_temperature,
            text: TIMESERIES_HEADER.into(),
        }
    }
}

impl Observer for TimeSeries {
    fn sample(&mut self, sample: &Sample<'_>) -> Result<()> {
        let t = sample.thermo;
        let phase = match sample.phase {
            Phase::Equilibration => 0,
            Phase::Measurement => 1,
        };
        let _ = writeln!(
            self.text,
            "{:.12e},{phase},{:.12e},{:.12e},{:.12e},{:.12e},{:.12e},{:.12e},{:.12e},{}",
            sample.time,
            t.temperature,
            t.temperature * self.t_star_per_temperature,
            t.kinetic,
            t.elastic,
            t.total_energy(),
            t.piston_work,
            t.virial_integral,
            sample.step
        );
        Ok(())
    }

    fn checkpoint(&mut self) -> Result<()> {
        write_text_atomic(&self.dir, "timeseries.csv", &self.text)
    }

    fn finish(&mut self, _sample: &Sample<'_>) -> Result<()> {
        self.checkpoint()
    }
}

/// Extended-XYZ frames, one file per sample, in `dir/trajectory/`.
#[derive(Debug, Clone)]
pub struct Trajectory {
    dir: PathBuf,
    boundaries: Boundaries,
    radius: f64,
    frames: u64,
}

impl Trajectory {
    /// Frames of particles of radius `radius` \[m] in `boundaries`, into
    /// `dir/trajectory/frame_NNNNNN.xyz`.
    pub fn new(dir: &Path, boundaries: Boundaries, radius: f64) -> Self {
        Self {
            dir: dir.join("trajectory"),
            boundaries,
            radius,
            frames: 0,
        }
    }

    /// Frames written so far [–].
    pub fn frames(&self) -> u64 {
        self.frames
    }
}

impl Observer for Trajectory {
    fn sample(&mut self, sample: &Sample<'_>) -> Result<()> {
        let b = &self.boundaries;
        let l = b.lengths;
        let flag = |a: usize| if b.periodic[a] { "T" } else { "F" };
        let mut text = String::with_capacity(96 * sample.positions.len() + 256);
        let _ = writeln!(text, "{}", sample.positions.len());
        let _ = writeln!(
            text,
            "Lattice=\"{:e} 0 0 0 {:e} 0 0 0 {:e}\" Properties=species:S:1:id:I:1:pos:R:3:velo:R:3:radius:R:1 Time={:e} pbc=\"{} {} {}\"",
            l[0],
            l[1],
            l[2],
            sample.time,
            flag(0),
            flag(1),
            flag(2)
        );
        for ((p, v), id) in sample
            .positions
            .iter()
            .zip(sample.velocities)
            .zip(sample.ids)
        {
            // Periodic coordinates wrapped into [0, L).
            let x: Vec<f64> = (0..3)
                .map(|a| {
                    if b.periodic[a] {
                        p[a].rem_euclid(l[a])
                    } else {
                        p[a]
                    }
                })
                .collect();
            let _ = writeln!(
                text,
                "P {id} {:e} {:e} {:e} {:e} {:e} {:e} {:e}",
                x[0], x[1], x[2], v[0], v[1], v[2], self.radius
            );
        }
        write_text_atomic(&self.dir, &format!("frame_{:06}.xyz", self.frames), &text)?;
        self.frames += 1;
        Ok(())
    }
}

/// Header of `contacts.csv`.
pub const CONTACTS_HEADER: &str =
    "particle,partner,start_s,end_s,duration_s,impact_speed_m_s,peak_overlap_m,largest_cluster\n";

/// `contacts.csv`: every contact that ended in the measured stretch, in the
/// order the engine reported them. `partner` is a particle id, or
/// `wall_<axis><lo|hi>` (the piston is the lower wall of its axis);
/// `largest_cluster` is 0 where the engine tracks no clusters (DEM).
#[derive(Debug, Clone)]
pub struct ContactLog {
    dir: PathBuf,
    text: String,
}

impl ContactLog {
    /// A log written into `dir`.
    pub fn new(dir: &Path) -> Self {
        Self {
            dir: dir.to_path_buf(),
            text: CONTACTS_HEADER.into(),
        }
    }
}

impl Observer for ContactLog {
    fn sample(&mut self, _sample: &Sample<'_>) -> Result<()> {
        Ok(())
    }

    fn contacts(&mut self, phase: Phase, ended: &[ContactRecord]) -> Result<()> {
        if phase != Phase::Measurement {
            return Ok(());
        }
        for c in ended {
            let _ = match c.partner {
                Partner::Particle(j) => write!(self.text, "{},{j},", c.particle),
                Partner::Wall { axis, upper } => write!(
                    self.text,
                    "{},wall_{}{},",
                    c.particle,
                    ["x", "y", "z"][usize::from(axis.min(2))],
                    if upper { "hi" } else { "lo" }
                ),
            };
            let _ = writeln!(
                self.text,
                "{:.12e},{:.12e},{:.12e},{:.12e},{:.12e},{}",
                c.start_time,
                c.end_time,
                c.duration,
                c.impact_speed,
                c.peak_overlap,
                c.largest_cluster
            );
        }
        Ok(())
    }

    fn checkpoint(&mut self) -> Result<()> {
        write_text_atomic(&self.dir, "contacts.csv", &self.text)
    }

    fn finish(&mut self, _sample: &Sample<'_>) -> Result<()> {
        self.checkpoint()
    }
}

/// The file observers of a run, as a scene asks for them: the time series
/// (whenever there is an output directory), trajectory frames, slab profiles
/// (kept in memory for the shock fit even without a directory) and the
/// contact log; all but the log sample every `every` seconds.
#[derive(Debug)]
pub struct RunFiles {
    /// `timeseries.csv`.
    pub series: Option<TimeSeries>,
    /// `trajectory/frame_*.xyz`.
    pub trajectory: Option<Trajectory>,
    /// Slab profiles (`profiles.csv`).
    pub profiles: Option<ProfileObserver>,
    /// `contacts.csv`.
    pub log: Option<ContactLog>,
    /// Sampling interval `output.sample_every` in seconds \[s].
    pub every: f64,
}

impl RunFiles {
    /// Writes the manifest into `output` (if any) and opens the observers a
    /// scene asks for, for particles in `boundaries`.
    pub fn open(
        scene: &Scene,
        derived: &Derived,
        file: &str,
        boundaries: &Boundaries,
        output: Option<&Path>,
    ) -> Result<Self> {
        if let Some(dir) = output {
            write_manifest(dir, scene, derived, file)?;
        }
        let radius = derived.constants.radius;
        let every = match scene.output.sample_every {
            crate::scene::Span::CollisionsPerParticle(c) => c * derived.mean_free_time,
            span => derived.span_seconds(span).unwrap_or(derived.mean_free_time),
        };
        Ok(Self {
            series: output.map(|d| TimeSeries::new(d, derived.mass / derived.constants.gamma)),
            trajectory: output
                .filter(|_| scene.output.trajectory)
                .map(|d| Trajectory::new(d, boundaries.clone(), radius)),
            profiles: scene
                .output
                .profile_axis
                .or(scene.piston.map(|p| p.axis))
                .map(|a| {
                    ProfileObserver::new(
                        a.index(),
                        boundaries.clone(),
                        radius,
                        output.map(Into::into),
                    )
                }),
            log: output
                .filter(|_| scene.output.contacts)
                .map(ContactLog::new),
            every: if every.is_finite() && every > 0.0 {
                every
            } else {
                derived.mean_free_time
            },
        })
    }

    /// Adds every open observer to `schedule`, the sampled ones due from
    /// `from` \[s] on every `every` seconds, the log on contacts only.
    pub fn add_to<'a>(&'a mut self, schedule: &mut super::Schedule<'a>, from: f64) {
        let every = self.every;
        let timed = || super::Trigger::every_seconds_from(from, every);
        if let Some(o) = self.series.as_mut() {
            schedule.add(timed(), o);
        }
        if let Some(o) = self.trajectory.as_mut() {
            schedule.add(timed(), o);
        }
        if let Some(o) = self.profiles.as_mut() {
            schedule.add(timed(), o);
        }
        if let Some(o) = self.log.as_mut() {
            schedule.add(super::Trigger::Never, o);
        }
    }

    /// Runs the `setup` hook of every open observer.
    pub fn setup(&mut self, info: &super::RunInfo) -> Result<()> {
        let observers: [Option<&mut dyn Observer>; 4] = [
            self.series.as_mut().map(|o| o as &mut dyn Observer),
            self.trajectory.as_mut().map(|o| o as &mut dyn Observer),
            self.profiles.as_mut().map(|o| o as &mut dyn Observer),
            self.log.as_mut().map(|o| o as &mut dyn Observer),
        ];
        for o in observers.into_iter().flatten() {
            o.setup(info)?;
        }
        Ok(())
    }
}

/// What every observer may need before the first step, for a scene run in
/// `mode` with step `dt` (None: event-driven), `planned_steps` when known,
/// and fine blocks of `block_samples` samples.
pub fn run_info(
    derived: &Derived,
    mode: &'static str,
    dt: Option<f64>,
    planned_steps: Option<u64>,
    block_samples: u64,
) -> super::RunInfo {
    super::RunInfo {
        mode,
        n_particles: derived.n_particles,
        mass: derived.mass,
        radius: derived.constants.radius,
        dt,
        planned_steps,
        temperature: derived.temperature,
        contact_time: derived.contact_time,
        mean_free_time: derived.mean_free_time,
        block_samples,
    }
}
