//! Scene files: plain serde data read from TOML, with one `validate()` that
//! checks everything before anything runs or is written.
//!
//! Every key, its unit and its default are listed in README.md ("Scene
//! reference"); the names are part of the user contract. Unknown keys are
//! refused (`deny_unknown_fields`) and `version = 1` is required so that the
//! format can evolve without silently changing old scenes.

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::error::InputError;
use crate::material::Material;

/// The scene format version this build reads.
/// Fewest hybrid sub-steps per contact a scene may ask for [–]: below it
/// the restitution error of a binary contact exceeds 1 %
/// (`tests/hard_cases.rs`: e = 2.13 at 2, 1.058 at 3, 1.0105 at 5).
pub const MIN_SUBSTEPS: u32 = 5;

pub const SCENE_VERSION: u32 = 1;

/// Random sequential placement jams near ν = 0.38 in 3-D and becomes
/// impractically slow before that; above this ν a lattice start is required.
pub const RANDOM_PLACEMENT_MAX_VOLUME_FRACTION: f64 = 0.36;

/// Upper bound on any volume fraction: FCC close packing is π/(3√2) ≈ 0.7405.
pub const MAX_VOLUME_FRACTION: f64 = 0.74;

/// Conservative memory cost of one particle across all modes \[bytes]: state,
/// neighbour grid, calendar entries, contact bookkeeping and observers.
pub const BYTES_PER_PARTICLE: u64 = 1024;

/// A whole scene. See README.md for every key.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scene {
    /// Format version; must be 1.
    pub version: u32,
    /// Particle material (SI).
    #[serde(default)]
    pub material: Material,
    /// The simulation box.
    #[serde(rename = "box", default)]
    pub domain: Domain,
    /// Optional piston: the lower wall of `axis` moving into the box.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub piston: Option<Piston>,
    /// Initial state.
    #[serde(default)]
    pub initial: Initial,
    /// Engine choice and accuracy knobs.
    #[serde(default)]
    pub engine: Engine,
    /// How long to run.
    #[serde(default)]
    pub run: Run,
    /// Where and how often to write.
    #[serde(default)]
    pub output: Output,
}

/// Boundary condition of one axis.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Boundary {
    /// Periodic with minimum image.
    Periodic,
    /// A pair of flat walls at 0 and L (either may be the piston).
    Walls,
}

/// A Cartesian axis.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Axis {
    /// x (index 0).
    X,
    /// y (index 1).
    Y,
    /// z (index 2).
    Z,
}

impl Axis {
    /// 0, 1 or 2.
    pub fn index(self) -> usize {
        match self {
            Axis::X => 0,
            Axis::Y => 1,
            Axis::Z => 2,
        }
    }
}

/// The `[box]` table.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Domain {
    /// N [–], number of particles. Default 4000.
    pub n_particles: usize,
    /// ν [–], solid fraction; sets the volume V = N (4/3)πR³ / ν. Default 0.1
    /// when `lengths` is not given. Give one of the two, not both.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub volume_fraction: Option<f64>,
    /// [Lx, Ly, Lz] \[m], explicit box lengths (then ν follows from N).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub lengths: Option<[f64; 3]>,
    /// Relative box lengths [–] used with `volume_fraction`. Default [1, 1, 1].
    pub aspect: [f64; 3],
    /// Boundary per axis. Default all periodic.
    pub boundary: [Boundary; 3],
}

impl Default for Domain {
    fn default() -> Self {
        Self {
            n_particles: 4000,
            volume_fraction: None,
            lengths: None,
            aspect: [1.0; 3],
            boundary: [Boundary::Periodic; 3],
        }
    }
}

/// The `[piston]` table: the lower wall (at coordinate 0) of `axis` moves at
/// constant `speed` into the box; it is infinitely massive.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Piston {
    /// Axis the piston moves along; that axis must have `"walls"`.
    pub axis: Axis,
    /// u_w [m/s] > 0, piston speed into the box.
    pub speed: f64,
}

/// How particles are placed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Placement {
    /// Random sequential addition without overlap (ν up to 0.36).
    #[default]
    Random,
    /// Face-centred cubic lattice (ν up to 0.74; melted by a hard-sphere run).
    Lattice,
}

/// The `[initial]` table.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Initial {
    /// Placement. Default `"random"`.
    pub placement: Placement,
    /// T* = m T / Γ [–] of the Maxwell–Boltzmann start. Default 1e-4 when
    /// neither `temperature` nor `at_rest` is given.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub temperature_star: Option<f64>,
    /// T [m² s⁻²], granular temperature of the start (instead of `temperature_star`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub temperature: Option<f64>,
    /// All particles at rest (T₀ = 0, the strong-shock start; needs a piston).
    pub at_rest: bool,
    /// Seed of every random choice of the run. Default 1.
    pub seed: u64,
    /// Rescale velocities after equilibration until the measured T* is within
    /// 1 % of the target (default true); false keeps the paper's fixed-energy protocol.
    pub rescale: bool,
}

impl Default for Initial {
    fn default() -> Self {
        Self {
            placement: Placement::Random,
            temperature_star: None,
            temperature: None,
            at_rest: false,
            seed: 1,
            rescale: true,
        }
    }
}

/// Engine mode.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Mode {
    /// Event-driven free flight, resolved Hertz contacts in clusters (default).
    #[default]
    Hybrid,
    /// Fixed-step velocity Verlet with Hertz forces (the reference).
    Dem,
    /// Instantaneous elastic collisions (T* → 0).
    Hard,
}

impl Mode {
    /// The name used in scene files and outputs.
    pub fn name(self) -> &'static str {
        match self {
            Mode::Hybrid => "hybrid",
            Mode::Dem => "dem",
            Mode::Hard => "hard",
        }
    }
}

/// How the hybrid treats a binary contact that nothing else can reach.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Binary {
    /// Resolved in kick-drift-kick sub-steps like every contact (default).
    #[default]
    Resolved,
    /// By its exact outcome (central-force scattering in the Hertz
    /// potential, `scatter`), when no third body or wall can reach the
    /// pair during the contact; otherwise resolved (`engine::exact`).
    Exact,
    /// Resolved by the same kick-drift-kick rule, but integrated ahead at
    /// the touch in one loop when no third body or wall can reach the pair
    /// (`engine::stepped`): the resolved physics and accuracy knob at
    /// about the cost of an exact contact; otherwise resolved as usual.
    Stepped,
}

impl Binary {
    /// The name in scene files.
    pub fn name(self) -> &'static str {
        match self {
            Binary::Resolved => "resolved",
            Binary::Exact => "exact",
            Binary::Stepped => "stepped",
        }
    }
}

/// The `[engine]` table.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Engine {
    /// Mode. Default `"hybrid"`.
    pub mode: Mode,
    /// Hybrid: per-contact sub-step dt = t_c(v_n) / substeps [–], at least
    /// [`MIN_SUBSTEPS`]. Default 50.
    pub substeps: u32,
    /// Hybrid: isolated binary contacts `"resolved"` (default), `"exact"` or
    /// `"stepped"`.
    pub binary: Binary,
    /// DEM: dt = t_c(v_ref) / dem_steps_per_contact [–]. Default 50.
    pub dem_steps_per_contact: u32,
    /// v_ref [m/s] for the DEM step (default: Eq. 23 mean impact speed at the
    /// initial T, or 2 u_w for a start at rest).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub reference_speed: Option<f64>,
    /// Explicit DEM time step \[s]; overrides the rule above.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub dt: Option<f64>,
}

impl Default for Engine {
    fn default() -> Self {
        Self {
            mode: Mode::Hybrid,
            substeps: 50,
            binary: Binary::Resolved,
            dem_steps_per_contact: 50,
            reference_speed: None,
            dt: None,
        }
    }
}

/// A stretch of simulated time, in one of three units.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum Span {
    /// In Enskog mean free times t_f (Eq. 25) at the initial state [–].
    FreeTimes(f64),
    /// In seconds \[s].
    Seconds(f64),
    /// Until this many contacts (or collisions) per particle have happened [–].
    CollisionsPerParticle(f64),
}

impl Span {
    fn value(self) -> f64 {
        match self {
            Span::FreeTimes(v) | Span::Seconds(v) | Span::CollisionsPerParticle(v) => v,
        }
    }

    fn unit_key(self) -> &'static str {
        match self {
            Span::FreeTimes(_) => "free_times",
            Span::Seconds(_) => "seconds",
            Span::CollisionsPerParticle(_) => "collisions_per_particle",
        }
    }
}

/// The `[run]` table.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Run {
    /// Equilibration before measuring. Default `{ free_times = 20 }`.
    pub equilibrate: Span,
    /// Measured stretch. Default `{ free_times = 200 }`.
    pub duration: Span,
}

impl Default for Run {
    fn default() -> Self {
        Self {
            equilibrate: Span::FreeTimes(20.0),
            duration: Span::FreeTimes(200.0),
        }
    }
}

/// The `[output]` table.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Output {
    /// Output directory (created if missing). Default `"results/run"`.
    pub dir: String,
    /// Sampling interval of the time series, profiles and trajectory
    /// frames. Default `{ free_times = 1 }`.
    pub sample_every: Span,
    /// Write an extended-XYZ frame (readable by OVITO) at every sample into
    /// `dir/trajectory/`. Default false.
    pub trajectory: bool,
    /// Axis of the slab profiles (bins of 4R): volume fraction, mean
    /// velocity and granular temperature per bin. Default: the piston axis
    /// if there is a piston, else no profiles.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub profile_axis: Option<Axis>,
    /// Write every contact that ends in the measured stretch (start, end,
    /// duration, impact speed, peak overlap, largest cluster) into
    /// `dir/contacts.csv`. Default false.
    pub contacts: bool,
}

impl Default for Output {
    fn default() -> Self {
        Self {
            dir: "results/run".into(),
            sample_every: Span::FreeTimes(1.0),
            trajectory: false,
            profile_axis: None,
            contacts: false,
        }
    }
}

impl Default for Scene {
    fn default() -> Self {
        Self {
            version: SCENE_VERSION,
            material: Material::default(),
            domain: Domain::default(),
            piston: None,
            initial: Initial::default(),
            engine: Engine::default(),
            run: Run::default(),
            output: Output::default(),
        }
    }
}

/// How the initial temperature is given, after validation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum InitialTemperature {
    /// T* [–].
    Reduced(f64),
    /// T [m² s⁻²].
    Si(f64),
    /// All at rest.
    AtRest,
}

impl Scene {
    /// Reads, parses and validates a scene file, applying `overrides`
    /// (`key.path=value`, value in TOML syntax, bare words taken as strings)
    /// before validation.
    pub fn load(path: &Path, overrides: &[String]) -> Result<Scene, InputError> {
        let file = path.display().to_string();
        let text = std::fs::read_to_string(path)
            .map_err(|e| InputError::new(&file, "<file>", format!("cannot read: {e}")))?;
        Scene::from_toml_str(&text, &file, overrides)
    }

    /// Parses and validates scene text; `file` names it in error messages.
    pub fn from_toml_str(
        text: &str,
        file: &str,
        overrides: &[String],
    ) -> Result<Scene, InputError> {
        let mut table: toml::Table = text.parse().map_err(|e: toml::de::Error| {
            InputError::new(file, "<file>", syntax_message(text, &e))
        })?;
        for item in overrides {
            apply_override(&mut table, item)?;
        }
        let scene: Scene =
            serde_path_to_error::deserialize(toml::Value::Table(table)).map_err(|e| {
                let key = e.path().to_string();
                let key = if key == "." || key.is_empty() {
                    "<file>".to_string()
                } else {
                    key
                };
                InputError::new(
                    file,
                    key,
                    e.into_inner().to_string().replace('\n', " ").trim_end(),
                )
            })?;
        scene.validate(file)?;
        Ok(scene)
    }

    /// The initial temperature as given (defaults applied).
    pub fn initial_temperature(&self) -> InitialTemperature {
        let i = &self.initial;
        if i.at_rest {
            InitialTemperature::AtRest
        } else if let Some(t) = i.temperature {
            InitialTemperature::Si(t)
        } else {
            InitialTemperature::Reduced(i.temperature_star.unwrap_or(1e-4))
        }
    }

    /// Box lengths \[m] (from `lengths`, or from ν, N and `aspect`).
    pub fn box_lengths(&self) -> [f64; 3] {
        if let Some(l) = self.domain.lengths {
            return l;
        }
        let nu = self.domain.volume_fraction.unwrap_or(0.1);
        let volume = self.domain.n_particles as f64
            * crate::units::particle_volume(self.material.radius)
            / nu;
        let a = self.domain.aspect;
        let scale = (volume / (a[0] * a[1] * a[2])).cbrt();
        [a[0] * scale, a[1] * scale, a[2] * scale]
    }

    /// Solid fraction ν [–] of the box.
    pub fn volume_fraction(&self) -> f64 {
        let l = self.box_lengths();
        self.domain.n_particles as f64 * crate::units::particle_volume(self.material.radius)
            / (l[0] * l[1] * l[2])
    }

    /// Estimated peak memory of a run \[bytes].
    pub fn estimated_memory(&self) -> u64 {
        (self.domain.n_particles as u64).saturating_mul(BYTES_PER_PARTICLE) + (16 << 20)
    }

    /// Checks every rule; the first violation is returned, naming its key.
    pub fn validate(&self, file: &str) -> Result<(), InputError> {
        let err = |key: &str, reason: String| Err(InputError::new(file, key, reason));
        if self.version != SCENE_VERSION {
            return err(
                "version",
                format!(
                    "this build reads version {SCENE_VERSION}, got {}",
                    self.version
                ),
            );
        }
        let m = &self.material;
        positive(file, "material.radius", m.radius, "m")?;
        positive(file, "material.density", m.density, "kg/m^3")?;
        positive(file, "material.youngs_modulus", m.youngs_modulus, "Pa")?;
        if !(m.poisson_ratio > -1.0 && m.poisson_ratio < 0.5) {
            return err(
                "material.poisson_ratio",
                format!("must be in (-1, 0.5), got {}", m.poisson_ratio),
            );
        }

        let d = &self.domain;
        if d.n_particles < 2 {
            return err(
                "box.n_particles",
                format!("need at least 2 particles, got {}", d.n_particles),
            );
        }
        match (d.volume_fraction, d.lengths) {
            (Some(_), Some(_)) => {
                return err(
                    "box.lengths",
                    "give either box.volume_fraction or box.lengths, not both".into(),
                );
            }
            (Some(nu), None) => {
                if !(nu > 0.0 && nu < MAX_VOLUME_FRACTION) {
                    return err(
                        "box.volume_fraction",
                        format!("must be in (0, {MAX_VOLUME_FRACTION}), got {nu}"),
                    );
                }
            }
            (None, Some(l)) => {
                for (i, &len) in l.iter().enumerate() {
                    positive(file, &format!("box.lengths[{i}]"), len, "m")?;
                }
            }
            (None, None) => {}
        }
        for (i, &a) in d.aspect.iter().enumerate() {
            positive(file, &format!("box.aspect[{i}]"), a, "(relative)")?;
        }
        let nu = self.volume_fraction();
        let key_nu = if d.lengths.is_some() {
            "box.lengths"
        } else {
            "box.volume_fraction"
        };
        if !(nu > 0.0 && nu < MAX_VOLUME_FRACTION) {
            return err(
                key_nu,
                format!(
                    "the box gives volume fraction {nu:.4}, outside (0, {MAX_VOLUME_FRACTION})"
                ),
            );
        }
        if self.initial.placement == Placement::Random && nu > RANDOM_PLACEMENT_MAX_VOLUME_FRACTION
        {
            return err(
                key_nu,
                format!(
                    "volume fraction {nu:.4} is too dense for random placement (random \
                     sequential addition jams near 0.38 and is impractical above \
                     {RANDOM_PLACEMENT_MAX_VOLUME_FRACTION}); set initial.placement = \"lattice\""
                ),
            );
        }
        let lengths = self.box_lengths();
        let diameter = 2.0 * m.radius;
        for axis in 0..3 {
            let len = lengths[axis];
            let name = ["x", "y", "z"][axis];
            let needed = match d.boundary[axis] {
                // Two neighbour cells of at least 1.5 diameters: a particle can
                // then never touch two images of the same particle.
                Boundary::Periodic => 3.0 * diameter,
                Boundary::Walls => 2.0 * diameter,
            };
            if len.is_nan() || len < needed {
                return err(
                    "box",
                    format!(
                        "the box is {len:.4e} m along {name}, less than the {needed:.4e} m \
                         ({} diameters) a {} axis needs; use more particles, another \
                         aspect or larger lengths",
                        needed / diameter,
                        if d.boundary[axis] == Boundary::Periodic {
                            "periodic"
                        } else {
                            "walled"
                        }
                    ),
                );
            }
        }

        if let Some(p) = &self.piston {
            if !(p.speed.is_finite() && p.speed > 0.0) {
                return err(
                    "piston.speed",
                    format!(
                        "must be a finite speed > 0 m/s into the box, got {}",
                        p.speed
                    ),
                );
            }
            if d.boundary[p.axis.index()] != Boundary::Walls {
                return err(
                    "piston.axis",
                    format!(
                        "the piston moves along {}, which must have boundary \"walls\" \
                         (box.boundary[{}])",
                        ["x", "y", "z"][p.axis.index()],
                        p.axis.index()
                    ),
                );
            }
        }

        let i = &self.initial;
        let given = [
            i.temperature_star.is_some(),
            i.temperature.is_some(),
            i.at_rest,
        ]
        .iter()
        .filter(|&&b| b)
        .count();
        if given > 1 {
            return err(
                "initial",
                "give only one of temperature_star, temperature and at_rest = true".into(),
            );
        }
        if let Some(t) = i.temperature_star {
            positive(file, "initial.temperature_star", t, "(reduced)")?;
        }
        if let Some(t) = i.temperature {
            positive(file, "initial.temperature", t, "m^2/s^2")?;
        }
        if i.at_rest && self.piston.is_none() {
            return err(
                "initial.at_rest",
                "a system at rest without a piston never moves; add a [piston] or give a \
                 temperature"
                    .into(),
            );
        }

        let e = &self.engine;
        if e.substeps < MIN_SUBSTEPS {
            return err(
                "engine.substeps",
                format!(
                    "must be at least {MIN_SUBSTEPS}, got {} (a contact resolved in fewer \
                     sub-steps is not elastic: e = 2.13 at 2, 1.058 at 3, 1.0105 at 5)",
                    e.substeps
                ),
            );
        }
        if e.binary != Binary::Resolved && e.mode != Mode::Hybrid {
            return err(
                "engine.binary",
                format!(
                    "\"{}\" applies to mode = \"hybrid\" only, the mode is \"{}\"",
                    e.binary.name(),
                    e.mode.name()
                ),
            );
        }
        if e.dem_steps_per_contact < 2 {
            return err(
                "engine.dem_steps_per_contact",
                format!("must be at least 2, got {}", e.dem_steps_per_contact),
            );
        }
        if let Some(v) = e.reference_speed {
            positive(file, "engine.reference_speed", v, "m/s")?;
        }
        if let Some(dt) = e.dt {
            positive(file, "engine.dt", dt, "s")?;
        }

        span(file, "run.equilibrate", self.run.equilibrate, true)?;
        span(file, "run.duration", self.run.duration, false)?;
        span(file, "output.sample_every", self.output.sample_every, false)?;
        if self.output.dir.trim().is_empty() {
            return err("output.dir", "must not be empty".into());
        }

        let need = self.estimated_memory();
        let have = available_memory();
        if need > have {
            return err(
                "box.n_particles",
                format!(
                    "{} particles need about {:.1} GiB ({} bytes each), more than the {:.1} GiB \
                     this machine can give",
                    d.n_particles,
                    need as f64 / (1u64 << 30) as f64,
                    BYTES_PER_PARTICLE,
                    have as f64 / (1u64 << 30) as f64
                ),
            );
        }
        Ok(())
    }
}

fn positive(file: &str, key: &str, value: f64, unit: &str) -> Result<(), InputError> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(InputError::new(
            file,
            key,
            format!("must be a finite number > 0 {unit}, got {value}"),
        ))
    }
}

fn span(file: &str, key: &str, value: Span, zero_ok: bool) -> Result<(), InputError> {
    let v = value.value();
    let ok = v.is_finite() && (v > 0.0 || (zero_ok && v == 0.0));
    if ok {
        Ok(())
    } else {
        Err(InputError::new(
            file,
            format!("{key}.{}", value.unit_key()),
            format!(
                "must be a finite number {} 0, got {v}",
                if zero_ok { ">=" } else { ">" }
            ),
        ))
    }
}

/// 80 % of the machine's memory [bytes], from /proc/meminfo (24 GiB if unreadable).
fn available_memory() -> u64 {
    let total = std::fs::read_to_string("/proc/meminfo")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("MemTotal:"))
                .and_then(|l| l.split_whitespace().nth(1))
                .and_then(|kb| kb.parse::<u64>().ok())
        })
        .map(|kb| kb * 1024)
        .unwrap_or(24 << 30);
    total / 5 * 4
}

fn syntax_message(text: &str, e: &toml::de::Error) -> String {
    let message = e.message().replace('\n', " ");
    match e.span() {
        Some(span) => {
            let before = &text[..span.start.min(text.len())];
            let line = before.matches('\n').count() + 1;
            let column = before.len() - before.rfind('\n').map_or(0, |p| p + 1) + 1;
            format!("TOML syntax error at line {line}, column {column}: {message}")
        }
        None => format!("TOML syntax error: {message}"),
    }
}

/// Applies one `key.path=value` override to the parsed table.
fn apply_override(table: &mut toml::Table, item: &str) -> Result<(), InputError> {
    const SOURCE: &str = "<command line>";
    let Some((path, raw)) = item.split_once('=') else {
        return Err(InputError::new(
            SOURCE,
            item,
            "--set expects key.path=value".to_string(),
        ));
    };
    let path = path.trim();
    let keys: Vec<&str> = path.split('.').map(str::trim).collect();
    if keys.iter().any(|k| k.is_empty()) {
        return Err(InputError::new(
            SOURCE,
            path,
            "empty key in the path".to_string(),
        ));
    }
    let raw = raw.trim();
    // TOML syntax first (numbers, booleans, arrays, inline tables, quoted
    // strings); anything else is taken as a bare string.
    let value = format!("v = {raw}")
        .parse::<toml::Table>()
        .ok()
        .and_then(|mut t| t.remove("v"))
        .unwrap_or_else(|| toml::Value::String(raw.to_string()));
    let (last, parents) = keys.split_last().expect("split yields at least one key");
    let mut current = table;
    for (depth, key) in parents.iter().enumerate() {
        let entry = current
            .entry(key.to_string())
            .or_insert_with(|| toml::Value::Table(toml::Table::new()));
        current = match entry {
            toml::Value::Table(t) => t,
            _ => {
                return Err(InputError::new(
                    SOURCE,
                    keys[..=depth].join("."),
                    "is not a table, cannot set a key inside it".to_string(),
                ));
            }
        };
    }
    current.insert(last.to_string(), value);
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn minimal_scene_takes_defaults() {
        let s = Scene::from_toml_str("version = 1", "t.toml", &[]).unwrap();
        assert_eq!(s.domain.n_particles, 4000);
        assert!((s.volume_fraction() - 0.1).abs() < 1e-12);
        assert_eq!(s.initial_temperature(), InitialTemperature::Reduced(1e-4));
    }

    #[test]
    fn overrides_reach_nested_keys() {
        let s = Scene::from_toml_str(
            "version = 1",
            "t.toml",
            &[
                "box.volume_fraction=0.2".into(),
                "engine.mode=dem".into(),
                "run.duration={ seconds = 0.5 }".into(),
            ],
        )
        .unwrap();
        assert_eq!(s.domain.volume_fraction, Some(0.2));
        assert_eq!(s.engine.mode, Mode::Dem);
        assert_eq!(s.run.duration, Span::Seconds(0.5));
    }

    #[test]
    fn box_lengths_reproduce_the_volume_fraction() {
        let s = Scene::from_toml_str(
            "version = 1\n[box]\nvolume_fraction = 0.3\naspect = [1.0, 2.0, 3.0]",
            "t.toml",
            &[],
        )
        .unwrap();
        let l = s.box_lengths();
        assert!((l[1] / l[0] - 2.0).abs() < 1e-12 && (l[2] / l[0] - 3.0).abs() < 1e-12);
        assert!((s.volume_fraction() - 0.3).abs() < 1e-12);
    }
}
