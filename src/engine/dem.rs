//! Fixed-step DEM: velocity Verlet (kick–drift–kick) with Hertz sphere–sphere
//! and sphere–wall forces (Eqs. 1–2 of `shared/physics/EQUATIONS.md`) at a
//! global time step dt (DESIGN.md §4; dt = t_c(v_ref)/n from
//! [`crate::derived::Derived::dem_dt`]).
//!
//! # Pipeline of one step
//!
//! 1. kick and drift (per particle): v ← v + (dt/2) F/m, x ← x + dt v; the
//!    largest displacement since the last list build is reduced by `max`
//!    (exact, so order-free);
//! 2. if some particle has moved more than skin/2: rebuild the Verlet lists
//!    from a cell grid (wrapping positions, optionally sorting particles by
//!    cell for locality, carrying contact state over);
//! 3. forces (per particle, a *gather*): each particle sums the forces of its
//!    own list in list order, then its wall forces; it also sums half of each
//!    pair's elastic energy and virial, and tracks the contacts it owns (the
//!    lower index of the pair). A chunk's gather is one flat loop over its
//!    list entries (an owner index per entry), and the chunk is kicked
//!    (v ← v + (dt/2) F/m, with per-chunk sums of the kinetic energy and
//!    momentum and a finiteness check) as soon as its forces are done, in
//!    the same task: no separate sweep for the final kick;
//! 4. impact speeds of the contacts started at this step, from the
//!    half-step velocities v − (dt/2) F/m of both partners (a partner in
//!    another chunk may have been kicked already during step 3).
//!
//! # Determinism
//!
//! Particles are split into fixed chunks of [`CHUNK`] particles, whatever
//! the number of threads; every sum runs sequentially inside a chunk, and
//! chunk sums are added sequentially in chunk order. Each pair force is
//! computed twice (by each partner) from exactly antisymmetric separations
//! (x_j − x_i) + s L, with the image s stored in the list entry at the build
//! ([`Image::shift_code`]; the partner's entry holds −s), so the two copies
//! cancel bit for bit. Results are
//! therefore bit-identical for any thread count and any run with the same
//! initial state.
//!
//! # Contacts as a fixed-step code sees them
//!
//! A contact starts at the first step with overlap and ends at the first
//! step without; its duration is a whole number of steps. Its impact speed is
//! the normal approach speed from the half-step velocities at its first step
//! (the pre-contact speed when nothing else acted); its peak overlap is the
//! largest overlap seen at a step. The owner of a pair contact flags it in
//! the high bit of its list entry, so contact bookkeeping costs nothing for
//! pairs that do not touch; the contact's state lives in a small dense
//! per-chunk vector, indexed from a `u32` per entry.
//!
//! # Memory
//!
//! Nothing is allocated per step once the buffers have grown: lists,
//! contact slots and ended-contact buffers keep their capacity.

use std::sync::Arc;

use rayon::prelude::*;

use crate::Vec3;
use crate::material::MaterialConstants;
use crate::neighbour::{CellGrid, Image, norm2, verlet};
use crate::observe::{ContactRecord, Partner, Thermo};
use crate::system::{Boundaries, System};
use crate::{Error, Result};

/// Particles per work unit [–]; fixed so that sums do not depend on threads.
pub const CHUNK: usize = 512;

/// High bit of a list entry: the pair is in contact (set only in the owner's entry).
const IN_CONTACT: u32 = 1 << 31;
/// Index bits of a list entry (bits 26..31 hold the pair's image code).
const INDEX: u32 = verlet::INDEX;
/// `Slot::start_step` of no contact.
const IDLE: u64 = u64::MAX;

/// Knobs of the DEM engine. Plain data; [`DemConfig::new`] gives the defaults.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DemConfig {
    /// Global time step dt \[s] (> 0).
    pub dt: f64,
    /// Verlet skin \[m] (≥ 0): lists hold pairs closer than 2R + skin and are
    /// rebuilt when a particle has moved skin/2. Default 0.25 diameters (see
    /// `notes/dem.md` for the measured optimum). Reduced automatically when a
    /// periodic axis is shorter than 2 (2R + skin).
    pub skin: f64,
    /// Sort particles by cell at every `sort_every`-th list rebuild
    /// (0 = never). Default 1.
    pub sort_every: u32,
    /// Worker threads (None: rayon's default, one per core). Results do not
    /// depend on it.
    pub threads: Option<usize>,
}

impl DemConfig {
    /// Defaults for a time step `dt` \[s] and particles of `radius` \[m].
    pub fn new(dt: f64, radius: f64) -> Self {
        Self {
            dt,
            skin: 0.5 * radius,
            sort_every: 1,
            threads: None,
        }
    }
}

/// Cheap counters of a DEM run.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct DemCounters {
    /// Steps done [–].
    pub steps: u64,
    /// Verlet list builds, the initial one included [–].
    pub rebuilds: u64,
    /// Sorts of the particles by cell [–].
    pub sorts: u64,
    /// Pair contacts started [–].
    pub pair_contacts_started: u64,
    /// Wall contacts started [–].
    pub wall_contacts_started: u64,
}

/// State of one contact while it lasts.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Slot {
    start_step: u64,
    impact_speed: f64,
    peak_overlap: f64,
}

const IDLE_SLOT: Slot = Slot {
    start_step: IDLE,
    impact_speed: 0.0,
    peak_overlap: 0.0,
};

/// Wall contact state of one particle on one walled axis (a particle touches
/// at most one wall per axis: walls are at least two diameters apart).
#[derive(Debug, Clone, Copy, PartialEq)]
struct WallSlot {
    slot: Slot,
    upper: bool,
}

const IDLE_WALL: WallSlot = WallSlot {
    slot: IDLE_SLOT,
    upper: false,
};

/// Per-chunk sums of the force pass.
#[derive(Debug, Clone, Copy, Default)]
struct ForceSums {
    elastic: f64,
    virial: f64,
    piston_force: f64,
    pairs_started: u64,
    walls_started: u64,
}

/// Per-chunk sums of the final kick.
#[derive(Debug, Clone, Copy, Default)]
struct MotionSums {
    speed2: f64,
    velocity: [f64; 3],
    finite: bool,
}

/// Verlet lists and contact state of one chunk of particles.
#[derive(Debug, Clone, Default)]
struct Chunk {
    /// List of local particle k: neighbours[offsets[k]..offsets[k + 1]].
    offsets: Vec<u32>,
    neighbours: Vec<u32>,
    /// Local index of the particle whose list holds each entry (parallel to
    /// `neighbours`), so the gather runs as one flat loop over the entries:
    /// no loop exit per particle to mispredict.
    owner: Vec<u16>,
    /// Index into `active` of the contact of each entry, parallel to
    /// `neighbours` (read only in owner entries flagged in contact): 4 bytes
    /// per entry, where a parallel `Slot` array (24 bytes) did not fit in
    /// cache at ν = 0.3.
    slot_of: Vec<u32>,
    /// State of the chunk's pair contacts in progress (dense, small).
    active: Vec<Slot>,
    /// Free indices of `active`.
    free: Vec<u32>,
    /// Entries whose contact started at this step; their impact speed is
    /// filled in after the force pass (it needs the partner's half-step
    /// velocity, which the partner's chunk may already have kicked).
    started: Vec<u32>,
    /// Contacts that ended during the current step.
    ended: Vec<ContactRecord>,
    sums: ForceSums,
}

/// Constants of the force pass, copied into every task.
#[derive(Debug, Clone, Copy)]
struct Kernel {
    image: Image,
    /// Image shifts by list-entry code ([`Image::shifts`]).
    shifts: [[f64; 3]; 32],
    radius: f64,
    diameter: f64,
    diameter2: f64,
    pair_stiffness: f64,
    wall_stiffness: f64,
    walled: [bool; 3],
    lengths: [f64; 3],
    /// (axis, u_w [m/s]) of the piston.
    piston: Option<(usize, f64)>,
    step: u64,
    time: f64,
    dt: f64,
    t0: f64,
}

impl Kernel {
    fn time_of(&self, step: u64) -> f64 {
        self.t0 + step as f64 * self.dt
    }

    fn record(&self, particle: u32, partner: Partner, slot: &Slot) -> ContactRecord {
        let start_time = self.time_of(slot.start_step);
        ContactRecord {
            particle,
            partner,
            start_time,
            end_time: self.time,
            duration: (self.step - slot.start_step) as f64 * self.dt,
            impact_speed: slot.impact_speed,
            peak_overlap: slot.peak_overlap,
            largest_cluster: 0,
        }
    }
}

/// The DEM engine: particles in storage order (which list rebuilds may
/// permute for locality; `ids` maps back to the initial order).
pub struct Dem {
    constants: MaterialConstants,
    boundaries: Boundaries,
    config: DemConfig,
    image: Image,
    pool: Arc<rayon::ThreadPool>,
    cutoff: f64,
    t0: f64,
    step: u64,
    ids: Vec<u32>,
    positions: Vec<[f64; 3]>,
    velocities: Vec<[f64; 3]>,
    forces: Vec<[f64; 3]>,
    positions_at_build: Vec<[f64; 3]>,
    wall_slots: Vec<[WallSlot; 3]>,
    chunks: Vec<Chunk>,
    motion: Vec<MotionSums>,
    grid: CellGrid,
    thermo: Thermo,
    piston_force: f64,
    /// Step at which `thermo` was last reduced (the virial integral advances once per step).
    thermo_step: u64,
    ended: Vec<ContactRecord>,
    counters: DemCounters,
    carry: Vec<(u32, u32, Slot)>,
    scratch_f3: Vec<[f64; 3]>,
    scratch_ids: Vec<u32>,
    scratch_walls: Vec<[WallSlot; 3]>,
    inverse: Vec<u32>,
}

impl std::fmt::Debug for Dem {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Dem")
            .field("n_particles", &self.ids.len())
            .field("config", &self.config)
            .field("step", &self.step)
            .field("counters", &self.counters)
            .finish_non_exhaustive()
    }
}

fn to_array(v: &Vec3) -> [f64; 3] {
    [v[0], v[1], v[2]]
}

impl Dem {
    /// An engine starting from `system` (at `system.time`); computes the
    /// initial forces. Fails (Internal) on a non-finite dt, a box too small
    /// for minimum image, too many particles, or a non-finite initial state.
    pub fn new(system: System, mut config: DemConfig) -> Result<Self> {
        let n = system.len();
        if !(config.dt.is_finite() && config.dt > 0.0) {
            return Err(Error::Internal(format!(
                "DEM time step must be finite and > 0, got {} s",
                config.dt
            )));
        }
        if n >= verlet::MAX_PARTICLES {
            return Err(Error::Internal(format!(
                "DEM supports fewer than {} particles, got {n}",
                verlet::MAX_PARTICLES
            )));
        }
        let diameter = 2.0 * system.constants.radius;
        let b = &system.boundaries;
        // Minimum image by one shift needs L > 2 (2R + skin) on periodic axes.
        let mut skin = config.skin.max(0.0);
        for a in 0..3 {
            if b.periodic[a] {
                let room = 0.999 * (0.5 * b.lengths[a] - diameter);
                if room <= 0.0 {
                    return Err(Error::Internal(format!(
                        "periodic axis {a} is {} m long, not more than two diameters",
                        b.lengths[a]
                    )));
                }
                skin = skin.min(room);
            }
        }
        config.skin = skin;
        let cutoff = diameter + skin;
        let mut builder = rayon::ThreadPoolBuilder::new();
        if let Some(t) = config.threads {
            builder = builder.num_threads(t.max(1));
        }
        let pool = builder
            .build()
            .map_err(|e| Error::Internal(format!("cannot start the thread pool: {e}")))?;
        let n_chunks = n.div_ceil(CHUNK);
        let mut dem = Self {
            constants: system.constants,
            image: Image::new(b),
            grid: CellGrid::new(b, cutoff),
            boundaries: system.boundaries.clone(),
            config,
            pool: Arc::new(pool),
            cutoff,
            t0: system.time,
            step: 0,
            ids: (0..n as u32).collect(),
            positions: system.positions.iter().map(to_array).collect(),
            velocities: system.velocities.iter().map(to_array).collect(),
            forces: vec![[0.0; 3]; n],
            positions_at_build: vec![[0.0; 3]; n],
            wall_slots: vec![[IDLE_WALL; 3]; n],
            chunks: vec![Chunk::default(); n_chunks],
            motion: vec![MotionSums::default(); n_chunks],
            thermo: Thermo::default(),
            piston_force: 0.0,
            thermo_step: 0,
            ended: Vec::new(),
            counters: DemCounters::default(),
            carry: Vec::new(),
            scratch_f3: Vec::new(),
            scratch_ids: Vec::new(),
            scratch_walls: Vec::new(),
            inverse: Vec::new(),
        };
        let pool = Arc::clone(&dem.pool);
        pool.install(|| {
            dem.rebuild();
            dem.force_pass(0.0);
        });
        dem.reduce(0.0)?;
        Ok(dem)
    }

    /// The knobs in use (the skin possibly reduced for a small box).
    pub fn config(&self) -> &DemConfig {
        &self.config
    }

    /// Time step dt \[s].
    pub fn dt(&self) -> f64 {
        self.config.dt
    }

    /// Steps done [–].
    pub fn steps(&self) -> u64 {
        self.step
    }

    /// Simulated time \[s] (start time + steps × dt, no accumulated round-off).
    pub fn time(&self) -> f64 {
        self.t0 + self.step as f64 * self.config.dt
    }

    /// Thermodynamic reduction at the current time.
    pub fn thermo(&self) -> &Thermo {
        &self.thermo
    }

    /// Counters.
    pub fn counters(&self) -> DemCounters {
        DemCounters {
            steps: self.step,
            ..self.counters
        }
    }

    /// Contacts that ended in the last step, in a deterministic order.
    pub fn ended_contacts(&self) -> &[ContactRecord] {
        &self.ended
    }

    /// Start time \[s] (first step with overlap) of the oldest contact still
    /// open, pair or wall (+∞ when none).
    pub fn earliest_open_contact(&self) -> f64 {
        let pairs = self
            .chunks
            .iter()
            .flat_map(|c| &c.active)
            .map(|s| s.start_step);
        let walls = self.wall_slots.iter().flatten().map(|w| w.slot.start_step);
        match pairs.chain(walls).filter(|&s| s != IDLE).min() {
            Some(step) => self.t0 + step as f64 * self.config.dt,
            None => f64::INFINITY,
        }
    }

    /// Particle ids (index in the initial state) in storage order.
    pub fn ids(&self) -> &[u32] {
        &self.ids
    }

    /// Positions \[m] in storage order (periodic axes unwrapped by less than
    /// one box length since the last list build).
    pub fn positions(&self) -> &[[f64; 3]] {
        &self.positions
    }

    /// Velocities [m/s] in storage order, at the current time.
    pub fn velocities(&self) -> &[[f64; 3]] {
        &self.velocities
    }

    /// The material constants.
    pub fn constants(&self) -> &MaterialConstants {
        &self.constants
    }

    /// The box.
    pub fn boundaries(&self) -> &Boundaries {
        &self.boundaries
    }

    /// The state in the initial particle order, positions wrapped.
    pub fn system(&self) -> System {
        let n = self.ids.len();
        let mut positions = vec![Vec3::zeros(); n];
        let mut velocities = vec![Vec3::zeros(); n];
        for (k, &id) in self.ids.iter().enumerate() {
            let mut p = Vec3::from(self.positions[k]);
            self.boundaries.wrap(&mut p);
            positions[id as usize] = p;
            velocities[id as usize] = Vec3::from(self.velocities[k]);
        }
        System {
            constants: self.constants,
            boundaries: self.boundaries.clone(),
            positions,
            velocities,
            time: self.time(),
        }
    }

    /// Distance \[m] from the piston to the far wall of its axis (None without a piston).
    pub fn piston_gap(&self) -> Option<f64> {
        self.boundaries.piston.map(|p| {
            self.boundaries.upper_wall(p.axis) - self.boundaries.lower_wall(p.axis, self.time())
        })
    }

    /// Rescales the peculiar velocities v − u so that the temperature is
    /// `temperature` [m² s⁻²] (u, the mean velocity, is kept). Does nothing
    /// when the current temperature is zero.
    pub fn rescale_temperature(&mut self, temperature: f64) -> Result<()> {
        let t = self.thermo.temperature;
        if t.is_nan() || t <= 0.0 {
            return Ok(());
        }
        let scale = (temperature / t).sqrt();
        let n = self.ids.len() as f64;
        let mean = self.thermo.momentum.map(|p| p / (self.constants.mass * n));
        for v in &mut self.velocities {
            for a in 0..3 {
                v[a] = mean[a] + (v[a] - mean[a]) * scale;
            }
        }
        let pool = Arc::clone(&self.pool);
        pool.install(|| self.kick_pass(0.0));
        self.reduce(0.0)
    }

    /// Advances one step dt. Fails (Internal) on a non-finite state, naming
    /// the first bad particle and the time.
    pub fn step(&mut self) -> Result<()> {
        let pool = Arc::clone(&self.pool);
        let previous_piston_force = self.piston_force;
        pool.install(|| {
            let half_kick = 0.5 * self.config.dt / self.constants.mass;
            let moved2 = self.drift_pass(half_kick);
            self.step += 1;
            for chunk in &mut self.chunks {
                chunk.ended.clear();
            }
            let half_skin = 0.5 * self.config.skin;
            // A NaN also rebuilds; the finiteness check below reports it.
            if moved2.is_nan() || moved2 > half_skin * half_skin {
                self.rebuild();
            }
            self.force_pass(half_kick);
        });
        self.reduce(previous_piston_force)
    }

    /// Advances `steps` steps.
    pub fn run_steps(&mut self, steps: u64) -> Result<()> {
        for _ in 0..steps {
            self.step()?;
        }
        Ok(())
    }

    /// Kick and drift; returns the largest squared displacement since the
    /// last list build [m²].
    fn drift_pass(&mut self, half_kick: f64) -> f64 {
        let dt = self.config.dt;
        self.positions
            .par_chunks_mut(CHUNK)
            .zip(self.velocities.par_chunks_mut(CHUNK))
            .zip(self.forces.par_chunks(CHUNK))
            .zip(self.positions_at_build.par_chunks(CHUNK))
            .map(|(((x, v), f), x0)| {
                let mut moved2 = 0.0f64;
                for k in 0..x.len() {
                    for a in 0..3 {
                        v[k][a] += half_kick * f[k][a];
                        x[k][a] += dt * v[k][a];
                    }
                    let d = [x[k][0] - x0[k][0], x[k][1] - x0[k][1], x[k][2] - x0[k][2]];
                    moved2 = moved2.max(norm2(&d));
                }
                moved2
            })
            .reduce(|| 0.0, f64::max)
    }

    fn kernel(&self) -> Kernel {
        let diameter = 2.0 * self.constants.radius;
        Kernel {
            image: self.image,
            shifts: self.image.shifts(),
            radius: self.constants.radius,
            diameter,
            diameter2: diameter * diameter,
            pair_stiffness: self.constants.pair.stiffness,
            wall_stiffness: self.constants.wall.stiffness,
            walled: self.boundaries.periodic.map(|p| !p),
            lengths: self.boundaries.lengths,
            piston: self.boundaries.piston.map(|p| (p.axis, p.speed)),
            step: self.step,
            time: self.time(),
            dt: self.config.dt,
            t0: self.t0,
        }
    }

    /// Forces at the current positions, with elastic energy, virial and
    /// contact bookkeeping, fused with the final kick by `half_kick` × F
    /// (0 just to take sums) and its per-chunk sums: a chunk's forces are
    /// final once its own gather is done, so the kick needs no second sweep.
    fn force_pass(&mut self, half_kick: f64) {
        let kernel = self.kernel();
        let positions = &self.positions;
        let ids = &self.ids;
        self.forces
            .par_chunks_mut(CHUNK)
            .zip(self.velocities.par_chunks_mut(CHUNK))
            .zip(self.wall_slots.par_chunks_mut(CHUNK))
            .zip(self.chunks.par_iter_mut())
            .zip(self.motion.par_iter_mut())
            .enumerate()
            .for_each(|(c, ((((forces, velocities), walls), chunk), motion))| {
                let base = c * CHUNK;
                forces_of_chunk(
                    &kernel, base, chunk, forces, velocities, walls, positions, ids,
                );
                *motion = kick(
                    half_kick,
                    forces,
                    velocities,
                    &positions[base..base + forces.len()],
                );
            });
        // Impact speeds of the contacts started at this step, from the
        // half-step velocities v − (dt/2) F/m (all kicks are done now).
        let (velocities, forces, image) = (&self.velocities, &self.forces, &kernel.image);
        self.chunks
            .par_iter_mut()
            .enumerate()
            .filter(|(_, chunk)| !chunk.started.is_empty())
            .for_each(|(c, chunk)| {
                for &e in &chunk.started {
                    let e = e as usize;
                    let i = c * CHUNK + chunk.owner[e] as usize;
                    let j = (chunk.neighbours[e] & INDEX) as usize;
                    let d = image.separation(&positions[i], &positions[j]);
                    let r = norm2(&d).sqrt();
                    let mut approach = 0.0;
                    for a in 0..3 {
                        let vi = velocities[i][a] - half_kick * forces[i][a];
                        let vj = velocities[j][a] - half_kick * forces[j][a];
                        approach -= (vj - vi) * d[a];
                    }
                    let slot = chunk.slot_of[e] as usize;
                    chunk.active[slot].impact_speed = approach / r;
                }
            });
    }

    /// Kick by `half_kick` × F (0 just to take sums), with per-chunk sums
    /// (without a force pass: after a velocity rescale).
    fn kick_pass(&mut self, half_kick: f64) {
        self.velocities
            .par_chunks_mut(CHUNK)
            .zip(self.forces.par_chunks(CHUNK))
            .zip(self.positions.par_chunks(CHUNK))
            .zip(self.motion.par_iter_mut())
            .for_each(|(((v, f), x), sums)| *sums = kick(half_kick, f, v, x));
    }

    /// Sequential reduction of the chunk sums into [`Thermo`]; collects the
    /// ended contacts; the non-finite chokepoint.
    fn reduce(&mut self, previous_piston_force: f64) -> Result<()> {
        let n = self.ids.len();
        let m = self.constants.mass;
        let mut speed2 = 0.0;
        let mut velocity = [0.0; 3];
        let mut finite = true;
        for s in &self.motion {
            speed2 += s.speed2;
            for (sum, v) in velocity.iter_mut().zip(s.velocity) {
                *sum += v;
            }
            finite &= s.finite;
        }
        let mut elastic = 0.0;
        let mut virial = 0.0;
        let mut piston_force = 0.0;
        self.ended.clear();
        for chunk in &self.chunks {
            elastic += chunk.sums.elastic;
            virial += chunk.sums.virial;
            piston_force += chunk.sums.piston_force;
            self.counters.pair_contacts_started += chunk.sums.pairs_started;
            self.counters.wall_contacts_started += chunk.sums.walls_started;
            self.ended.extend_from_slice(&chunk.ended);
        }
        if !finite || !(elastic + virial).is_finite() {
            return Err(self.non_finite_error());
        }
        let nf = n as f64;
        let mean2 = norm2(&velocity) / (nf * nf);
        let peculiar2 = (speed2 - nf * mean2).max(0.0);
        let time = self.time();
        let piston_work = if self.step == 0 {
            0.0
        } else {
            let speed = self.boundaries.piston.map_or(0.0, |p| p.speed);
            self.thermo.piston_work
                + 0.5 * speed * self.config.dt * (previous_piston_force + piston_force)
        };
        self.piston_force = piston_force;
        self.thermo = Thermo {
            n_particles: n,
            mass: m,
            kinetic: 0.5 * m * speed2,
            peculiar_kinetic: 0.5 * m * peculiar2,
            elastic,
            temperature: peculiar2 / (3.0 * nf),
            virial,
            // Trapezoid rule over the step just made (unchanged by a rescale,
            // which makes no step).
            virial_integral: if self.step == self.thermo_step {
                self.thermo.virial_integral
            } else {
                self.thermo.virial_integral + 0.5 * self.config.dt * (self.thermo.virial + virial)
            },
            volume: self.boundaries.volume(time),
            momentum: velocity.map(|v| m * v),
            piston_work,
        };
        self.thermo_step = self.step;
        Ok(())
    }

    /// The error naming the first particle (by id) with a non-finite
    /// position, velocity or force.
    fn non_finite_error(&self) -> Error {
        let time = self.time();
        // The lowest id among the bad particles (storage order is cell order).
        let bad = (0..self.ids.len())
            .filter(|&k| {
                self.positions[k]
                    .iter()
                    .chain(&self.velocities[k])
                    .chain(&self.forces[k])
                    .any(|x| !x.is_finite())
            })
            .min_by_key(|&k| self.ids[k]);
        match bad {
            Some(k) => Error::Internal(format!(
                "non-finite state at t = {time:e} s (step {}): particle {} has position {:?} m, \
                 velocity {:?} m/s, force {:?} N; the time step is probably too large",
                self.step, self.ids[k], self.positions[k], self.velocities[k], self.forces[k]
            )),
            None => Error::Internal(format!(
                "non-finite energy or virial at t = {time:e} s (step {})",
                self.step
            )),
        }
    }

    /// Rebuilds the Verlet lists (and sorts particles by cell when due),
    /// carrying the state of the contacts in progress over.
    fn rebuild(&mut self) {
        let kernel = self.kernel();
        // Contacts in progress, by (owner, partner) storage index.
        self.carry.clear();
        for (c, chunk) in self.chunks.iter().enumerate() {
            for local in 0..chunk.offsets.len().saturating_sub(1) {
                let range = chunk.offsets[local] as usize..chunk.offsets[local + 1] as usize;
                for e in range {
                    let entry = chunk.neighbours[e];
                    if entry & IN_CONTACT != 0 {
                        self.carry.push((
                            (c * CHUNK + local) as u32,
                            entry & INDEX,
                            chunk.active[chunk.slot_of[e] as usize],
                        ));
                    }
                }
            }
        }
        let lengths = self.boundaries.lengths;
        let periodic = self.boundaries.periodic;
        self.positions.par_iter_mut().for_each(|x| {
            for a in 0..3 {
                if periodic[a] {
                    if x[a] < 0.0 {
                        x[a] += lengths[a];
                        if x[a] >= lengths[a] {
                            x[a] = 0.0;
                        }
                    } else if x[a] >= lengths[a] {
                        x[a] -= lengths[a];
                    }
                }
            }
        });
        self.grid.bin(&self.positions);
        let sort_every = u64::from(self.config.sort_every);
        if sort_every > 0 && self.counters.rebuilds % sort_every == 0 {
            self.sort_by_cell();
            self.grid.bin(&self.positions);
        }
        self.positions_at_build.copy_from_slice(&self.positions);
        let n = self.ids.len();
        let (positions, grid, image, cutoff) =
            (&self.positions, &self.grid, &self.image, self.cutoff);
        self.chunks
            .par_iter_mut()
            .enumerate()
            .for_each(|(c, chunk)| {
                let range = c * CHUNK..((c + 1) * CHUNK).min(n);
                verlet::build(
                    range,
                    positions,
                    grid,
                    image,
                    cutoff,
                    &mut chunk.offsets,
                    &mut chunk.neighbours,
                );
                chunk.owner.resize(chunk.neighbours.len(), 0);
                for (local, w) in chunk.offsets.windows(2).enumerate() {
                    chunk.owner[w[0] as usize..w[1] as usize].fill(local as u16);
                }
                chunk.slot_of.resize(chunk.neighbours.len(), 0);
                chunk.active.clear();
                chunk.free.clear();
            });
        for &(a, b, slot) in &self.carry {
            let (owner, other) = if a < b { (a, b) } else { (b, a) };
            let chunk = &mut self.chunks[owner as usize / CHUNK];
            let local = owner as usize % CHUNK;
            let range = chunk.offsets[local] as usize..chunk.offsets[local + 1] as usize;
            match chunk.neighbours[range.clone()]
                .iter()
                .position(|&j| j & INDEX == other)
            {
                Some(k) => {
                    chunk.neighbours[range.start + k] |= IN_CONTACT;
                    chunk.slot_of[range.start + k] = chunk.active.len() as u32;
                    chunk.active.push(slot);
                }
                // Out of the cut-off, hence out of contact at this step: the
                // contact ends here (the usual path with a zero skin).
                None => chunk.ended.push(kernel.record(
                    self.ids[owner as usize],
                    Partner::Particle(self.ids[other as usize]),
                    &slot,
                )),
            }
        }
        self.counters.rebuilds += 1;
    }

    /// Permutes every per-particle array into cell order (the grid must be
    /// freshly binned); maps carried contacts to the new indices.
    fn sort_by_cell(&mut self) {
        let order = self.grid.order();
        let n = order.len();
        self.inverse.resize(n, 0);
        for (new, &old) in order.iter().enumerate() {
            self.inverse[old as usize] = new as u32;
        }
        fn permute<T: Copy>(data: &mut Vec<T>, order: &[u32], scratch: &mut Vec<T>) {
            scratch.clear();
            scratch.extend(order.iter().map(|&old| data[old as usize]));
            std::mem::swap(data, scratch);
        }
        permute(&mut self.positions, order, &mut self.scratch_f3);
        permute(&mut self.velocities, order, &mut self.scratch_f3);
        permute(&mut self.forces, order, &mut self.scratch_f3);
        permute(&mut self.ids, order, &mut self.scratch_ids);
        permute(&mut self.wall_slots, order, &mut self.scratch_walls);
        for (a, b, _) in &mut self.carry {
            *a = self.inverse[*a as usize];
            *b = self.inverse[*b as usize];
        }
        self.counters.sorts += 1;
    }
}

/// Kick of one chunk by `half_kick` × F, with its sums and finiteness check.
fn kick(half_kick: f64, f: &[[f64; 3]], v: &mut [[f64; 3]], x: &[[f64; 3]]) -> MotionSums {
    let mut s = MotionSums::default();
    let mut check = 0.0;
    for ((v, f), x) in v.iter_mut().zip(f).zip(x) {
        for a in 0..3 {
            v[a] += half_kick * f[a];
            s.velocity[a] += v[a];
        }
        s.speed2 += norm2(v);
        // A NaN or infinity anywhere makes the sum non-finite (finite
        // values of this size cannot overflow it).
        check += ((x[0] + x[1]) + (x[2] + f[0])) + (f[1] + f[2]);
    }
    s.finite = (check + s.speed2 + s.velocity[0] + s.velocity[1] + s.velocity[2]).is_finite();
    s
}

/// The gather of one chunk: forces, energies, virial, contact bookkeeping.
/// One flat loop over the chunk's list entries (each particle's forces still
/// summed in its own list order, then its walls).
#[allow(clippy::too_many_arguments)]
fn forces_of_chunk(
    k: &Kernel,
    base: usize,
    chunk: &mut Chunk,
    forces: &mut [[f64; 3]],
    velocities: &[[f64; 3]],
    walls: &mut [[WallSlot; 3]],
    positions: &[[f64; 3]],
    ids: &[u32],
) {
    let mut sums = ForceSums::default();
    let Chunk {
        owner,
        neighbours,
        slot_of,
        active,
        free,
        started,
        ended,
        sums: chunk_sums,
        ..
    } = chunk;
    started.clear();
    forces.fill([0.0; 3]);
    let mut elastic = 0.0;
    let mut virial = 0.0;
    for (e, (entry, &local)) in neighbours.iter_mut().zip(owner.iter()).enumerate() {
        let local = local as usize;
        let i = base + local;
        let j = (*entry & INDEX) as usize;
        // The pair's image, stored at the list build: no minimum-image test.
        let shift = &k.shifts[((*entry >> verlet::SHIFT_AT) & verlet::SHIFT) as usize];
        let (xi, xj) = (&positions[i], &positions[j]);
        let d = [
            (xj[0] - xi[0]) + shift[0],
            (xj[1] - xi[1]) + shift[1],
            (xj[2] - xi[2]) + shift[2],
        ];
        let r2 = norm2(&d);
        if r2 < k.diameter2 {
            // Eq. 2: F = k δ^{3/2} along the line of centres, pushing i away from j.
            let r = r2.sqrt();
            let overlap = k.diameter - r;
            let root = overlap.sqrt();
            let magnitude = k.pair_stiffness * overlap * root;
            let s = magnitude / r;
            let f = &mut forces[local];
            f[0] -= s * d[0];
            f[1] -= s * d[1];
            f[2] -= s * d[2];
            // Half of each pair's (2/5) k δ^{5/2} and r·F: the partner adds the other half.
            elastic += 0.2 * magnitude * overlap;
            virial += 0.5 * magnitude * r;
            if j > i {
                if *entry & IN_CONTACT == 0 {
                    *entry |= IN_CONTACT;
                    let slot = Slot {
                        start_step: k.step,
                        impact_speed: f64::NAN,
                        peak_overlap: overlap,
                    };
                    slot_of[e] = match free.pop() {
                        Some(free) => {
                            active[free as usize] = slot;
                            free
                        }
                        None => {
                            active.push(slot);
                            active.len() as u32 - 1
                        }
                    };
                    started.push(e as u32);
                    sums.pairs_started += 1;
                } else {
                    let slot = &mut active[slot_of[e] as usize];
                    slot.peak_overlap = slot.peak_overlap.max(overlap);
                }
            }
        } else if *entry & IN_CONTACT != 0 {
            *entry &= !IN_CONTACT;
            let slot = slot_of[e];
            ended.push(k.record(ids[i], Partner::Particle(ids[j]), &active[slot as usize]));
            active[slot as usize].start_step = IDLE;
            free.push(slot);
        }
    }
    if k.walled.iter().any(|&w| w) {
        for (local, f) in forces.iter_mut().enumerate() {
            let i = base + local;
            let xi = positions[i];
            for a in 0..3 {
                if !k.walled[a] {
                    continue;
                }
                let (lower, lower_speed) = match k.piston {
                    Some((axis, speed)) if axis == a => (speed * k.time, speed),
                    _ => (0.0, 0.0),
                };
                let below = xi[a] - lower;
                let above = k.lengths[a] - xi[a];
                let upper = above < below;
                let h = if upper { above } else { below };
                let ws = &mut walls[local][a];
                if h < k.radius {
                    // Sphere–wall Hertz law, k_wall = 2 sqrt(R) E / (3 (1 − σ²)), δ_w = R − h.
                    let overlap = k.radius - h;
                    let root = overlap.sqrt();
                    let magnitude = k.wall_stiffness * overlap * root;
                    f[a] += if upper { -magnitude } else { magnitude };
                    elastic += 0.4 * magnitude * overlap;
                    virial += magnitude * h;
                    if !upper && lower_speed != 0.0 {
                        sums.piston_force += magnitude;
                    }
                    if ws.slot.start_step != IDLE && ws.upper != upper {
                        // Cannot happen with walls two diameters apart; kept total.
                        ended.push(k.record(
                            ids[i],
                            Partner::Wall {
                                axis: a as u8,
                                upper: ws.upper,
                            },
                            &ws.slot,
                        ));
                        ws.slot.start_step = IDLE;
                    }
                    if ws.slot.start_step == IDLE {
                        // The chunk is not kicked yet: v is the half-step velocity.
                        let v = velocities[local][a];
                        let approach = if upper { v } else { lower_speed - v };
                        *ws = WallSlot {
                            slot: Slot {
                                start_step: k.step,
                                impact_speed: approach,
                                peak_overlap: overlap,
                            },
                            upper,
                        };
                        sums.walls_started += 1;
                    } else if overlap > ws.slot.peak_overlap {
                        ws.slot.peak_overlap = overlap;
                    }
                } else if ws.slot.start_step != IDLE {
                    ended.push(k.record(
                        ids[i],
                        Partner::Wall {
                            axis: a as u8,
                            upper: ws.upper,
                        },
                        &ws.slot,
                    ));
                    ws.slot.start_step = IDLE;
                }
            }
        }
    }
    sums.elastic = elastic;
    sums.virial = virial;
    *chunk_sums = sums;
}
