//! Observers: what every engine reports, defined once (DESIGN.md §5).
//!
//! An engine advances; after each of its steps it hands a [`Sample`] (the
//! state and its [`Thermo`] reduction at that instant) and the contacts that
//! ended during the step ([`ContactRecord`]) to a [`Schedule`]. The schedule
//! owns, per observer, a [`Trigger`] deciding *when* the observer's
//! [`Observer::sample`] hook runs (HOOMD's split of trigger and observer);
//! contacts are streamed to every observer at every step, since a contact
//! that ends between two samples must not be lost. Lifecycle (lumol's):
//! [`Observer::setup`] once before the first step, `sample`/`contacts` while
//! running, [`Observer::finish`] once after the last step; all hooks but
//! `sample` have no-op defaults.
//!
//! Units: SI (m, kg, s, J); temperatures per unit mass [m² s⁻²].

pub mod blocks;
pub mod contacts;
pub mod output;
pub mod profile;
pub mod progress;
pub mod shock;
pub mod thermo;
pub mod trigger;
pub mod writer;

pub use blocks::BlockAverages;
pub use contacts::ContactStatistics;
pub use thermo::ThermoAverages;
pub use trigger::Trigger;

use crate::Result;

/// Which stretch of a run a sample belongs to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Phase {
    /// Before measuring (`run.equilibrate`): observers that average skip it.
    Equilibration,
    /// The measured stretch (`run.duration`).
    Measurement,
}

/// What an observer may need to know before the first step.
#[derive(Debug, Clone, Copy)]
pub struct RunInfo {
    /// Engine mode name (`"dem"`, `"hybrid"`, `"hard"`).
    pub mode: &'static str,
    /// N [–].
    pub n_particles: usize,
    /// m \[kg].
    pub mass: f64,
    /// R \[m].
    pub radius: f64,
    /// Global time step \[s] of a fixed-step engine (None for event-driven ones).
    pub dt: Option<f64>,
    /// Total number of steps planned, when known in advance (for progress bars).
    pub planned_steps: Option<u64>,
    /// Reference temperature T₀ of the scene [m² s⁻²] (0 for a start at
    /// rest): the unit of the impact-speed histogram is sqrt(T₀).
    pub temperature: f64,
    /// t_c(v_c) at T₀ (Eqs. 22–23) \[s]: the unit of the contact-duration
    /// histogram (NaN for a start at rest).
    pub contact_time: f64,
    /// Enskog mean free time at T₀ (Eq. 25) \[s]: the unit of the histogram
    /// of times between contacts (NaN for a start at rest).
    pub mean_free_time: f64,
    /// Samples per fine block of the averaging observers [–] (their error
    /// bars come from a blocking analysis over these, `observe::blocks`).
    pub block_samples: u64,
}

/// Global thermodynamic reduction of the state at one instant.
///
/// Every field is a sum over particles (or contacts) reduced in an order that
/// does not depend on the thread count, so it is bit-reproducible.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Thermo {
    /// N [–].
    pub n_particles: usize,
    /// m \[kg].
    pub mass: f64,
    /// ½ m Σ|v|² \[J], lab frame.
    pub kinetic: f64,
    /// ½ m Σ|v − u|² = (3/2) N m T \[J], u the mean velocity (equal to
    /// `kinetic` in a periodic box at zero momentum).
    pub peculiar_kinetic: f64,
    /// Σ over current contacts of (2/5) k δ^{5/2} \[J] (Eq. 3; walls with k_wall).
    pub elastic: f64,
    /// T = Σ|v − u|² / (3N) [m² s⁻²] (§0).
    pub temperature: f64,
    /// W = Σ_pairs r_ij·F_ij + Σ_wall contacts h F \[J]: the contact virial,
    /// with a wall contact counted as a pair whose partner sits on the wall
    /// plane at the centre's distance h (so that (2 K_pec + W)/(3V) is the
    /// pressure the walls feel), at this instant. Event-driven engines report
    /// NaN here (hard collisions are impulsive) and give the integral below.
    pub virial: f64,
    /// ∫₀ᵗ W dt' [J s]: the time integral of the contact virial (DEM: pairs
    /// and walls, as `virial`; event engines: pair contacts only) (Σ r_ij·Δp_ij over hard collisions; the kick-weighted
    /// sum over sub-steps in hybrid mode; the trapezoid rule over steps in
    /// DEM). z over a stretch is 1 + ΔI/(3 N m ∫T dt).
    pub virial_integral: f64,
    /// V \[m³] between the walls (the whole box on periodic axes) at this time.
    pub volume: f64,
    /// Σ m v [kg m/s].
    pub momentum: [f64; 3],
    /// Work done by the piston on the particles since t = 0 \[J] (zero
    /// without a piston); E − W_piston is the conserved quantity.
    pub piston_work: f64,
}

impl Thermo {
    /// Total energy, kinetic plus elastic \[J].
    pub fn total_energy(&self) -> f64 {
        self.kinetic + self.elastic
    }

    /// Virial pressure p = (2 K_pec + W) / (3V) \[Pa] (DESIGN.md §5).
    pub fn pressure(&self) -> f64 {
        (2.0 * self.peculiar_kinetic + self.virial) / (3.0 * self.volume)
    }

    /// z = p / (n m T) = 1 + W / (3 N m T) [–] (§0), instantaneous.
    pub fn compressibility(&self) -> f64 {
        1.0 + self.virial / (3.0 * self.n_particles as f64 * self.mass * self.temperature)
    }

    /// ψ = (K_pec + U) / (N m T) [–] (§0: e/T, 3/2 for an ideal gas), instantaneous.
    pub fn energy_ratio(&self) -> f64 {
        (self.peculiar_kinetic + self.elastic)
            / (self.n_particles as f64 * self.mass * self.temperature)
    }
}

/// The other body of a contact.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
pub enum Partner {
    /// Another particle, by its id (index in the initial state).
    Particle(u32),
    /// A wall: `axis` 0..3, `upper` false for the lower wall (the piston, if any).
    Wall {
        /// Axis index 0, 1 or 2.
        axis: u8,
        /// Whether this is the wall at L (else the one at 0 or the piston).
        upper: bool,
    },
}

/// One finished contact, as the engine saw it.
///
/// A fixed-step engine sees a contact from the first step with overlap to
/// the first step without; its duration is then a whole number of steps.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactRecord {
    /// Id of the particle (index in the initial state).
    pub particle: u32,
    /// The other body.
    pub partner: Partner,
    /// Time of the first step with overlap \[s].
    pub start_time: f64,
    /// Time of the first step without overlap \[s].
    pub end_time: f64,
    /// end_time − start_time \[s].
    pub duration: f64,
    /// Normal approach speed [m/s] estimated at the first step of the
    /// contact (from the half-step velocities just before it: the
    /// pre-contact speed when nothing else acted).
    pub impact_speed: f64,
    /// Largest overlap δ seen at a step \[m].
    pub peak_overlap: f64,
    /// Largest cluster (connected component of the contact graph) the
    /// contact belonged to \[particles]; 0 when the engine does not track
    /// clusters (DEM).
    pub largest_cluster: u32,
}

impl ContactRecord {
    /// Whether the partner is another particle.
    pub fn is_pair(&self) -> bool {
        matches!(self.partner, Partner::Particle(_))
    }
}

/// The state handed to observers after a step.
#[derive(Debug, Clone, Copy)]
pub struct Sample<'a> {
    /// Steps (or events) done so far [–].
    pub step: u64,
    /// Simulated time \[s].
    pub time: f64,
    /// Equilibration or measurement.
    pub phase: Phase,
    /// The global reduction at `time`.
    pub thermo: &'a Thermo,
    /// Particle ids in the engine's storage order (it may sort particles).
    pub ids: &'a [u32],
    /// Positions \[m] in storage order (periodic axes possibly unwrapped by
    /// less than one box length).
    pub positions: &'a [[f64; 3]],
    /// Velocities [m/s] in storage order.
    pub velocities: &'a [[f64; 3]],
    /// Start time \[s] of the oldest contact still open (+∞ when none), or
    /// any lower bound of it (an earlier step's value is one).
    pub open_since: f64,
}

/// An observer: measures something along a run.
pub trait Observer {
    /// Called once before the first step.
    fn setup(&mut self, _info: &RunInfo) -> Result<()> {
        Ok(())
    }

    /// Called when the observer's trigger fires.
    fn sample(&mut self, sample: &Sample<'_>) -> Result<()>;

    /// Called after every step with the contacts that ended in it (in a
    /// deterministic order), whatever the trigger.
    fn contacts(&mut self, _phase: Phase, _ended: &[ContactRecord]) -> Result<()> {
        Ok(())
    }

    /// Called at safe points (block ends): write what is complete so far,
    /// atomically, so that an interrupted run keeps it.
    fn checkpoint(&mut self) -> Result<()> {
        Ok(())
    }

    /// Called once after the last step, with the final state.
    fn finish(&mut self, _sample: &Sample<'_>) -> Result<()> {
        Ok(())
    }
}

/// Observers with their triggers, driven by an engine loop.
#[derive(Default)]
pub struct Schedule<'a> {
    entries: Vec<(Trigger, &'a mut dyn Observer)>,
}

impl<'a> Schedule<'a> {
    /// An empty schedule.
    pub fn new() -> Self {
        Self::default()
    }

    /// Adds an observer run when `trigger` fires.
    pub fn add(&mut self, trigger: Trigger, observer: &'a mut dyn Observer) -> &mut Self {
        self.entries.push((trigger, observer));
        self
    }

    /// Runs every `setup` hook.
    pub fn setup(&mut self, info: &RunInfo) -> Result<()> {
        for (_, o) in &mut self.entries {
            o.setup(info)?;
        }
        Ok(())
    }

    /// Hands one step's results to every observer: contacts always, the
    /// sample when the trigger fires.
    pub fn after_step(&mut self, sample: &Sample<'_>, ended: &[ContactRecord]) -> Result<()> {
        for (trigger, o) in &mut self.entries {
            if !ended.is_empty() {
                o.contacts(sample.phase, ended)?;
            }
            if trigger.fires(sample.step, sample.time) {
                o.sample(sample)?;
            }
        }
        Ok(())
    }

    /// The earliest time after `now` \[s] at which a time trigger is due
    /// (None when no trigger is timed). Event-driven engines stop there, so
    /// that time-triggered samples are taken at exactly their due times.
    pub fn next_due(&self, now: f64) -> Option<f64> {
        self.entries
            .iter()
            .filter_map(|(t, _)| t.next_due(now))
            .min_by(f64::total_cmp)
    }

    /// Whether any observer's trigger is due at `time` \[s] (step triggers
    /// always are).
    pub fn due(&self, time: f64) -> bool {
        self.entries.iter().any(|(t, _)| match t {
            Trigger::EveryStep | Trigger::EverySteps(_) => true,
            Trigger::Never => false,
            timed => timed.next_due(time).is_some_and(|d| d <= time),
        })
    }

    /// Streams contacts that ended to every observer without a sample.
    pub fn contacts(&mut self, phase: Phase, ended: &[ContactRecord]) -> Result<()> {
        if ended.is_empty() {
            return Ok(());
        }
        for (_, o) in &mut self.entries {
            o.contacts(phase, ended)?;
        }
        Ok(())
    }

    /// Runs every `checkpoint` hook.
    pub fn checkpoint(&mut self) -> Result<()> {
        for (_, o) in &mut self.entries {
            o.checkpoint()?;
        }
        Ok(())
    }

    /// Runs every `finish` hook.
    pub fn finish(&mut self, sample: &Sample<'_>) -> Result<()> {
        for (_, o) in &mut self.entries {
            o.finish(sample)?;
        }
        Ok(())
    }
}
