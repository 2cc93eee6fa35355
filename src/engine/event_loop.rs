//! The event-driven engine shared by `hard` and `hybrid` modes.
//!
//! State per particle (one 64-byte `ParticleState` record, plus the cluster
//! index and contact links beside it): position and velocity at the
//! particle's own local time, the local time, and the cluster it belongs to
//! (or none: a free particle). A free particle is touched only at its own
//! events (lazy update). A cluster member is stored at its cluster's last
//! kick: during a drift it moves on a straight line, so the same lazy
//! formula `position + velocity · (t − time)` gives its position at any t
//! inside the drift, and the exact straight-line predictions of
//! `crate::event::predict` find its touches with anything else.
//!
//! Hard mode: every touch is an instantaneous elastic collision (or a wall
//! reflection, 2 u_w − v off the piston). Hybrid mode (DESIGN.md §3): a touch
//! opens a contact at exactly zero overlap; contacts and the particles they
//! join form clusters advanced by kick-drift-kick sub-steps
//! (`engine::cluster`). Choices the design leaves open are listed in
//! `notes/hybrid.md`.
//!
//! Invariant that makes lazy invalidation complete: whenever a particle's
//! trajectory changes (collision, kick, joining or leaving a cluster) its
//! counter is bumped and it re-predicts against every neighbour; a free
//! particle entering a cell predicts against the new layer of cells. A
//! prediction against a cluster member is limited to that member's current
//! drift, after which the member re-predicts.
//!
//! Hard mode has two speed options ([`HardScheme`], chosen per density):
//! neighbour shells instead of the 27-cell block (`engine::shells`: a
//! particle reaching its shell re-predicts against its new neighbours,
//! as a cell crossing does against the new layer), and DynamO's
//! earliest-event-only storage: a particle stores its least touch (and its
//! exit or crossing separately); an event popped with a stale partner is
//! handed back and its owner re-predicts. This stays complete because for
//! any future touch of a and b, whichever of the two changed its line (or
//! met the other as a new neighbour) last has stored a touch no later than
//! it; a touch found later at an exit is stored only if it precedes the
//! stored one, which is otherwise handed back or happens first.

use std::time::Instant;

use serde::Serialize;

use super::grid::Grid;
use super::prefetch::prefetch;
use super::shells::{self, Shells};
use crate::Vec3;
use crate::error::Error;
use crate::event::predict::{self, Side, TouchBatch};
use crate::event::{Calendar, Event, EventKind, LazyHeap, ParticleId};
use crate::material::MaterialConstants;
use crate::system::{Boundaries, System};

/// Marks a free particle in `member_of`, and an empty link.
pub(crate) const NONE: u32 = u32::MAX;

/// Most contacts one particle may hold at once [–] (identical spheres have
/// a kissing number of 12; the rest is room for strong compression).
pub const MAX_LINKS: usize = 16;

/// Events processed between two re-basings of the clock, per particle [–].
const REBASE_EVENTS_PER_PARTICLE: u64 = 64;

/// Consecutive events at one instant after which the engine reports a
/// round-off loop instead of spinning [–].
const MAX_EVENTS_AT_ONE_INSTANT: u64 = 100_000;

/// Travels of a typical contact that the hybrid's drift margin spans [–]
/// (see [`hybrid_drift_margin`]).
const DRIFT_TRAVELS: f64 = 4.0;

/// Least and greatest hybrid drift margin, in units of 2R [–].
const DRIFT_RANGE: (f64, f64) = (0.01, 0.1);

/// The hybrid's drift margin \[m] for a start state (before the cells'
/// rounding, which can only widen it): `DRIFT_TRAVELS` times the distance
/// u t_c(u) a pair covers during a contact at the typical relative speed
/// u, between `DRIFT_RANGE` × 2R. u is the rms relative speed of two
/// particles, √2 times the rms peculiar speed, or twice the piston speed
/// if that is more (the gas behind a shock moves at the piston's speed).
///
/// The margin bounds a cluster member's drift in one sub-step (a few
/// hundredths of u t_c at `substeps` ≥ 20) and an exact window's spread
/// (≈ |v₁₂| τ, `engine::exact`): a contact that needs more is still right,
/// only dearer (resolved instead of exact, or more sub-steps). The cells
/// are 2R + 2 × margin wide, so a cold gas gets cells nearly as narrow as
/// hard mode's and each prediction fewer candidates (a fixed 0.1 × 2R,
/// the rule before, made a 27-cell block hold 1.7× hard mode's).
pub(crate) fn hybrid_drift_margin(system: &System, sigma: f64) -> f64 {
    let (lo, hi) = (DRIFT_RANGE.0 * sigma, DRIFT_RANGE.1 * sigma);
    // ⟨|v − u|²⟩ = 3 T; two particles' relative speed has twice that.
    let square = 3.0 * system.temperature();
    let piston = system.boundaries.piston.map_or(0.0, |p| 2.0 * p.speed);
    let speed = (2.0 * square).sqrt().max(piston);
    if speed.is_nan() || speed <= 0.0 {
        return lo;
    }
    let c = &system.constants;
    let duration = c.pair.duration(speed).max(c.wall.duration(speed));
    let margin = DRIFT_TRAVELS * speed * duration;
    if margin.is_finite() {
        margin.clamp(lo, hi)
    } else {
        hi
    }
}

/// Delay [s] until two lines first come within `reach` [m] of each other:
/// zero if they already are (approaching or not), else the touch time.
/// Margin checks use it: a line inside the reach while receding can still
/// meet a true path that strays from its line.
#[inline]
pub(crate) fn reach_time(d: &Vec3, v: &Vec3, reach: f64) -> Option<f64> {
    if d.norm_squared() <= reach * reach {
        Some(0.0)
    } else {
        predict::pair_touch_time(d, v, reach)
    }
}

/// How contacts are treated.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ContactModel {
    /// Instantaneous elastic collisions (T* → 0).
    Hard,
    /// Resolved Hertz contacts, per-contact dt = t_c(v_n) / `substeps`.
    Hybrid {
        /// n_sub [–] ≥ 2.
        substeps: u32,
    },
}

/// Counters and timers of a run (written into `summary.json`).
#[derive(Debug, Clone, Default, Serialize, serde::Deserialize)]
pub struct EventStatistics {
    /// Pair touches processed (collisions in hard mode, contact openings in hybrid).
    pub pair_touches: u64,
    /// Wall touches processed (fixed walls).
    pub wall_touches: u64,
    /// Piston touches processed.
    pub piston_touches: u64,
    /// Cell crossings processed.
    pub cell_crossings: u64,
    /// Neighbour-shell exits processed (hard mode with shells, `engine::shells`).
    pub shell_exits: u64,
    /// Cluster sub-steps taken.
    pub substeps: u64,
    /// Clusters created (new touches of free particles, and splits).
    pub clusters_formed: u64,
    /// Cluster merges (a touch between members of two clusters).
    pub cluster_merges: u64,
    /// Quiet windows opened (`cluster::try_quiet`: a cluster that no third
    /// body or wall can reach for a while skips per-drift predictions); a
    /// cluster may open several, one after each wake-up, change of
    /// composition or expired window.
    pub quiet_clusters: u64,
    /// Sub-steps of quiet clusters (no predictions).
    pub quiet_steps: u64,
    /// Of `quiet_clusters`, those of clusters with several contacts
    /// (`cluster::try_quiet_many`).
    pub quiet_many: u64,
    /// Quiet clusters woken by an approaching third body.
    pub quiet_woken: u64,
    /// Tries to go quiet that failed: the cluster then predicts drift by
    /// drift until its next try (`cluster::MAX_QUIET_WAIT`).
    pub quiet_failed: u64,
    /// Binary contacts taken by their exact outcome (`engine.binary =
    /// "exact"`, `engine::exact`).
    pub exact_contacts: u64,
    /// Exact contacts demoted to resolved ones because a third body could
    /// reach them before they ended.
    pub exact_demoted: u64,
    /// Exact contacts taken after a neighbour within the margins was
    /// checked against the members' true paths (`engine::exact`).
    pub exact_near_certified: u64,
    /// Of `exact_contacts`, those certified with a cluster member in a
    /// member's neighbour block (its line checked until its next step, or
    /// its quiet window's end).
    pub exact_beside_cluster: u64,
    /// Touches of free pairs not taken exactly (`engine.binary = "exact"`),
    /// by reason: a member or a block neighbour in a cluster.
    pub exact_refused_cluster: u64,
    /// ... the window's margin not below the drift margin (a slow or
    /// grazing contact of a hot gas).
    pub exact_refused_margin: u64,
    /// ... more near neighbours than the path check takes.
    pub exact_refused_crowded: u64,
    /// ... a near neighbour inside an exact window of its own.
    pub exact_refused_window: u64,
    /// ... a wall or the piston within reach.
    pub exact_refused_wall: u64,
    /// ... a near neighbour the true path could reach (`path_clear`).
    pub exact_refused_path: u64,
    /// ... no orbit from the binary operator: not approaching or not finite,
    /// or a stepped contact that would take more than 16 n_sub + 16
    /// sub-steps, or n_sub above 100 000 (its kicks are kept in memory).
    pub exact_refused_orbit: u64,
    /// Largest cluster seen \[particles].
    pub largest_cluster: u64,
    /// Popped events whose re-check failed (receding pair, dissolved cluster).
    pub rejected: u64,
    /// Hard mode, earliest event only: events handed back to their owner
    /// because the partner changed line since the prediction.
    pub handed_back: u64,
    /// Longest run of consecutive events at one instant.
    pub longest_same_time_run: u64,
    /// Clock re-basings.
    pub rebases: u64,
    /// Events predicted and stored.
    pub predictions: u64,
    /// Pair predictions computed (stored or not).
    pub pair_checks: u64,
    /// Pair predictions a cluster member's drift skipped because the pair
    /// provably stays apart until the drift's end (`EventEngine::predict_all`,
    /// the near-miss table and the speed bound).
    pub pair_checks_skipped: u64,
    /// Seconds spent in the event loop \[s].
    pub loop_seconds: f64,
}

impl EventStatistics {
    /// The counts since `earlier` (a copy of these statistics taken before):
    /// every counter minus its earlier value, the maxima (largest cluster,
    /// longest same-time run) as they are now.
    pub fn since(&self, earlier: &Self) -> Self {
        let d = |b: u64, a: u64| b.saturating_sub(a);
        Self {
            pair_touches: d(self.pair_touches, earlier.pair_touches),
            wall_touches: d(self.wall_touches, earlier.wall_touches),
            piston_touches: d(self.piston_touches, earlier.piston_touches),
            cell_crossings: d(self.cell_crossings, earlier.cell_crossings),
            shell_exits: d(self.shell_exits, earlier.shell_exits),
            substeps: d(self.substeps, earlier.substeps),
            clusters_formed: d(self.clusters_formed, earlier.clusters_formed),
            cluster_merges: d(self.cluster_merges, earlier.cluster_merges),
            quiet_clusters: d(self.quiet_clusters, earlier.quiet_clusters),
            quiet_steps: d(self.quiet_steps, earlier.quiet_steps),
            quiet_many: d(self.quiet_many, earlier.quiet_many),
            quiet_woken: d(self.quiet_woken, earlier.quiet_woken),
            quiet_failed: d(self.quiet_failed, earlier.quiet_failed),
            exact_contacts: d(self.exact_contacts, earlier.exact_contacts),
            exact_demoted: d(self.exact_demoted, earlier.exact_demoted),
            exact_near_certified: d(self.exact_near_certified, earlier.exact_near_certified),
            exact_beside_cluster: d(self.exact_beside_cluster, earlier.exact_beside_cluster),
            exact_refused_cluster: d(self.exact_refused_cluster, earlier.exact_refused_cluster),
            exact_refused_margin: d(self.exact_refused_margin, earlier.exact_refused_margin),
            exact_refused_crowded: d(self.exact_refused_crowded, earlier.exact_refused_crowded),
            exact_refused_window: d(self.exact_refused_window, earlier.exact_refused_window),
            exact_refused_wall: d(self.exact_refused_wall, earlier.exact_refused_wall),
            exact_refused_path: d(self.exact_refused_path, earlier.exact_refused_path),
            exact_refused_orbit: d(self.exact_refused_orbit, earlier.exact_refused_orbit),
            largest_cluster: self.largest_cluster,
            rejected: d(self.rejected, earlier.rejected),
            handed_back: d(self.handed_back, earlier.handed_back),
            longest_same_time_run: self.longest_same_time_run,
            rebases: d(self.rebases, earlier.rebases),
            predictions: d(self.predictions, earlier.predictions),
            pair_checks: d(self.pair_checks, earlier.pair_checks),
            pair_checks_skipped: d(self.pair_checks_skipped, earlier.pair_checks_skipped),
            loop_seconds: self.loop_seconds - earlier.loop_seconds,
        }
    }

    /// All processed events.
    pub fn events(&self) -> u64 {
        self.pair_touches
            + self.wall_touches
            + self.piston_touches
            + self.cell_crossings
            + self.shell_exits
            + self.substeps
    }
}

/// One finished contact (hybrid) or collision (hard, zero duration).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ContactRecord {
    /// Touch time \[s].
    pub start: f64,
    /// Separation time \[s], the exact zero crossing inside the last drift.
    pub end: f64,
    /// Normal approach speed at the touch [m/s].
    pub impact_speed: f64,
    /// Largest overlap seen at a sub-step \[m].
    pub peak_overlap: f64,
    /// Largest cluster the contact belonged to \[particles].
    pub largest_cluster: u32,
    /// Whether the contact was with a wall or the piston.
    pub wall: bool,
    /// Id of the particle (index in the initial state).
    pub particle: u32,
    /// The other body: a particle id, or a wall (the piston is the lower
    /// wall of its axis).
    pub partner: crate::observe::Partner,
}

/// The other body of a contact.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Partner {
    Particle(u32),
    /// Wall id 2·axis (lower, possibly the piston) or 2·axis + 1 (upper).
    Wall(u8),
}

/// A resolved contact inside a cluster.
#[derive(Debug, Clone)]
pub(crate) struct Contact {
    pub a: u32,
    pub partner: Partner,
    /// v_n at the touch [m/s].
    pub impact_speed: f64,
    /// t_c(v_n) / n_sub [s].
    pub dt: f64,
    /// Touch time (local clock) [s].
    pub opened: f64,
    /// Time of its last kick (local clock) [s].
    pub last_kick: f64,
    /// Force on `a` at the last kick [N].
    pub kick_force: Vec3,
    /// Virial r·F at the last kick [J].
    pub kick_virial: f64,
    /// Drift end planned at the last kick [s].
    pub planned_end: f64,
    pub peak_overlap: f64,
    pub largest_cluster: u32,
}

/// A contact cluster: members, contacts, end of the current drift.
#[derive(Debug, Clone, Default)]
pub(crate) struct Cluster {
    pub members: Vec<u32>,
    pub contacts: Vec<Contact>,
    /// End of the current drift = time of the next sub-step (local clock) [s].
    pub next_step: f64,
    /// While the clock is before this, no third body can reach the members
    /// and they skip per-drift predictions (`cluster::try_quiet`) [s].
    pub quiet_until: f64,
    /// Largest distance a member can stray from its current line while quiet [m].
    pub margin: f64,
    /// Whether a quiet window was already tried for this cluster (cleared
    /// when it is woken, changes composition, or a member's new cell finds
    /// a neighbour within reach: it then tries again).
    pub quiet_tried: bool,
    /// After a failed try: non-quiet steps left before the next one [–].
    pub quiet_wait: u8,
    /// The wait set by the next failed try (doubling from 1 up to
    /// `cluster::MAX_QUIET_WAIT`, back to 1 once the cluster goes quiet) [–].
    pub quiet_backoff: u8,
    /// Time [s] of the one cluster-step event that is current for this
    /// cluster (`next_step`, or the target of a quiet plan).
    pub scheduled: f64,
    /// Sub-steps integrated ahead without events while quiet
    /// (`cluster::QuietPlan`).
    pub plan: Option<super::cluster::QuietPlan>,
    /// Free neighbours found within reach when the cluster went quiet: it
    /// then predicts against these alone at every drift, and a quiet plan
    /// stops at the first drift in which one of them touches a member; the
    /// first `watched` entries are valid.
    pub watch: [u32; super::cluster::MAX_WATCHED],
    pub watched: u8,
}

impl Cluster {
    /// An empty cluster whose drift ends at `next_step` [s], not quiet.
    pub fn new(next_step: f64) -> Self {
        Self {
            members: Vec::new(),
            contacts: Vec::new(),
            next_step,
            quiet_until: f64::NEG_INFINITY,
            margin: 0.0,
            quiet_tried: false,
            quiet_wait: 0,
            quiet_backoff: 1,
            scheduled: next_step,
            plan: None,
            watch: [NONE; super::cluster::MAX_WATCHED],
            watched: 0,
        }
    }
}

/// A particle's lazy state: position [m] and velocity [m/s] at its own
/// local time [s]; between events it moves on the straight line through
/// them. One 64-byte record, so that a prediction reads one cache line per
/// neighbour (three with separate arrays).
#[derive(Debug, Clone, Copy)]
#[repr(C, align(64))]
pub(crate) struct ParticleState {
    pub pos: Vec3,
    pub vel: Vec3,
    pub time: f64,
}

/// Slots of a particle's near-miss table (direct-mapped by partner id) [–].
const NEAR_MISS_SLOTS: usize = 32;

/// One entry of a particle's near-miss table (hybrid): at the table's
/// time s [s] the true distance of the particle and `partner`, minus the
/// touch distance, was at least `gap` [m]. No particle is faster than the
/// engine's speed bound V at any time (`EventEngine::note_speed`), so the
/// two stay apart at least until s + gap / (2 V), whatever either does in
/// between. An entry measured later, at t with gap g, is stored as
/// g + 2 V (t − s), which gives the same limit (and a safe one for any
/// later, larger V).
#[derive(Debug, Clone, Copy)]
pub(crate) struct NearMiss {
    partner: u32,
    /// Rounded down [m].
    gap: f32,
}

impl NearMiss {
    const EMPTY: Self = Self {
        partner: NONE,
        gap: 0.0,
    };
}

/// A particle's near-miss table: its time s (local) [s] and its entries,
/// direct-mapped by partner id (four cache lines).
#[derive(Debug, Clone, Copy)]
pub(crate) struct NearMisses {
    since: f64,
    entries: [NearMiss; NEAR_MISS_SLOTS],
}

/// The event-driven engine. `C` is the calendar design.
pub struct EventEngine<C: Calendar = LazyHeap> {
    pub(crate) constants: MaterialConstants,
    pub(crate) boundaries: Boundaries,
    pub(crate) model: ContactModel,
    /// Largest normal impact speeds [m/s] the Hertz law can stop (pair,
    /// wall): see [`Self::check_impact`].
    impact_limits: [f64; 2],
    /// Lazy particle states, one cache line each.
    pub(crate) particles: Vec<ParticleState>,
    pub(crate) member_of: Vec<u32>,
    pub(crate) links: Vec<[u32; MAX_LINKS]>,
    pub(crate) link_count: Vec<u8>,
    pub(crate) grid: Grid,
    /// Neighbour shells (hard mode in boxes wide enough, `engine::shells`):
    /// the grid then bins shell centres and free flight has no cell
    /// crossings.
    pub(crate) shells: Option<Shells>,
    pub(crate) calendar: C,
    pub(crate) clusters: Vec<Option<Cluster>>,
    pub(crate) free_slots: Vec<u32>,
    /// Absolute time of local time zero [s].
    origin: f64,
    /// Local time of the event being processed [s].
    pub(crate) now: f64,
    /// 2R [m].
    pub(crate) sigma: f64,
    /// Lower-wall position of the piston axis at local time zero [m].
    pub(crate) piston_origin: f64,
    /// Largest distance a cluster member may drift in one sub-step [m]
    /// (the grid's cells are this much wider than 2R).
    pub(crate) drift_margin: f64,
    pub(crate) stats: EventStatistics,
    pub(crate) records: Vec<ContactRecord>,
    /// Pair virial: Σ r·Δp (hard) or ∫ Σ r·F dt (hybrid) [J s].
    pub(crate) virial: f64,
    /// Momentum given to each wall, index 2·axis + (0 lower, 1 upper) [kg m/s].
    pub(crate) wall_impulse: [f64; 6],
    pub(crate) events_since_rebase: u64,
    same_time_run: u64,
    last_time: f64,
    pub(crate) scratch: super::cluster::Scratch,
    /// The pair checks' gathering buffer ([`TouchBatch`]), taken out
    /// while a prediction fills it (`None` only then).
    batch: Option<Box<TouchBatch>>,
    /// Whether isolated pairs may skip per-drift predictions (default true).
    pub(crate) quiet_pairs: bool,
    /// Whether quiet sub-steps are integrated ahead without calendar
    /// events (`cluster::QuietPlan`; default true).
    pub(crate) quiet_plans: bool,
    /// Periodic axes with fewer than 4 cells (two images to try).
    pub(crate) small_axes: [bool; 3],
    /// Whether any of `small_axes` is set.
    pub(crate) any_small_axis: bool,
    /// Whether every axis is periodic (no wall or piston to predict).
    all_periodic: bool,
    /// Half the box length on periodic axes, ∞ on walled ones [m]
    /// ([`Self::nearest_image`]).
    image_half: [f64; 3],
    /// (2R)² [m²].
    pub(crate) sigma_squared: f64,
    /// Hard mode with cells: pairs within one interior block of the grid
    /// need no minimum image (`Grid::unwrapped_blocks`, and no periodic
    /// axis with fewer than 4 cells, where several images are tried).
    pub(crate) direct_blocks: bool,
    /// The event being processed (after a run: a stop at its end time).
    /// A quiet plan's sub-step counts as done once its cluster-step event
    /// would sort before this one (`cluster::QuietPlan`).
    pub(crate) horizon: Event,
    /// Planned quiet sub-steps not yet committed, over all clusters [–].
    pub(crate) lazy_pending: u64,
    /// Whether the re-basing is checked after every event (as in
    /// [`Self::run_pair_touches`]): quiet plans must then never hold the
    /// sub-step at which the re-basing would fall.
    pub(crate) exact_rebase: bool,
    /// Cluster-step events (time, cluster) left on the calendar by cancelled
    /// quiet plans: dropped uncounted when popped, so that the count of
    /// processed events (hence the re-basing) is the event-by-event run's.
    pub(crate) orphans: Vec<(f64, u32)>,
    /// Hard mode: each particle keeps only its earliest predicted event on
    /// the calendar (DynamO's scheme); an event whose partner changed line
    /// is handed back and its owner re-predicts (`stats.handed_back`).
    /// Needs a calendar with owner-only invalidation.
    pub(crate) earliest_only: bool,
    /// While a hard-mode particle's wall touches are predicted under
    /// `earliest_only`: pushes keep the least event in `best` (which starts
    /// as the best pair touch) instead of storing it.
    collecting: bool,
    best: Option<Event>,
    /// Hard mode, `earliest_only`: time of each particle's stored touch
    /// event (∞ if none) [s].
    touch_due: Vec<f64>,
    /// Hybrid with exact binary contacts: the solver (`engine::exact`).
    pub(crate) scatterer: Option<crate::scatter::Scatterer>,
    /// Hybrid with stepped binary contacts (`engine::stepped`): windows
    /// whose orbit is the resolved path's, integrated at the touch.
    pub(crate) stepped_pairs: bool,
    /// Exact contacts inside their window, by slot.
    pub(crate) windows: Vec<Option<super::exact::Window>>,
    pub(crate) free_windows: Vec<u32>,
    /// Window slot of each particle (`NONE`: not in one).
    pub(crate) window_of: Vec<u32>,
    /// Hybrid: an upper bound on every particle's speed at every time since
    /// the start, free or in contact, kept by [`Self::note_speed`] at every
    /// write of a velocity and at every quiet or exact window (whose true
    /// speeds are not all written) [m/s], and its square [m²/s²].
    speed_bound: f64,
    speed_bound_squared: f64,
    /// Hybrid, boxes with one image per pair: each particle's near-miss
    /// table (empty otherwise), read by a cluster member's drift
    /// predictions ([`Self::predict_all`]).
    near_misses: Vec<NearMisses>,
    /// Tests: check the speed bound's invariant as the run goes
    /// ([`Self::set_audit`]).
    pub(crate) audit: bool,
}

/// How hard mode finds and stores its events. Speed only: every scheme
/// processes the same collisions (to round-off in the predicted times).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HardScheme {
    /// Neighbour-shell thickness [units of 2R] (`engine::shells`); `None`:
    /// the 27-cell block of the grid, with cell-crossing events. Boxes too
    /// small for shells fall back to the cells.
    pub shell_skin: Option<f64>,
    /// Store only each particle's earliest event (needs a calendar with
    /// owner-only invalidation, else ignored).
    pub earliest_only: bool,
}

impl HardScheme {
    /// The scheme for volume fraction `nu` [–] (`notes/event_speed.md`,
    /// session 3): shells where they pay (ν ≥ 0.4, 1.2–1.3× there);
    /// earliest-only storage from ν = 0.2 on, where it is as fast and takes
    /// 20–40 % less memory (in the gas it cost up to 1.4× speed).
    pub fn for_density(nu: f64) -> Self {
        Self {
            shell_skin: shells::default_skin(nu),
            earliest_only: nu >= 0.2,
        }
    }
}

impl<C: Calendar> EventEngine<C> {
    /// Builds the engine from a state with no overlaps, at `system.time`;
    /// hard mode uses [`HardScheme::for_density`].
    pub fn new(system: System, model: ContactModel) -> Result<Self, Error> {
        let sigma = 2.0 * system.constants.radius;
        let volume: f64 = system.boundaries.lengths.iter().product();
        let nu = system.len() as f64 * std::f64::consts::PI / 6.0 * sigma.powi(3) / volume;
        Self::with_scheme(system, model, HardScheme::for_density(nu))
    }

    /// [`Self::new`] with the hard-mode scheme given (ignored in hybrid mode).
    pub fn with_scheme(
        system: System,
        model: ContactModel,
        scheme: HardScheme,
    ) -> Result<Self, Error> {
        let n = system.len();
        if n > u32::MAX as usize - 1 {
            return Err(Error::Internal(format!(
                "{n} particles exceed the engine's u32 ids"
            )));
        }
        let sigma = 2.0 * system.constants.radius;
        let drift_margin = match model {
            ContactModel::Hard => 0.0,
            ContactModel::Hybrid { .. } => hybrid_drift_margin(&system, sigma),
        };
        let skin = scheme.shell_skin.unwrap_or(0.0) * sigma;
        let mut grid = Grid::new(&system.boundaries, n, sigma + 2.0 * drift_margin);
        let use_shells = matches!(model, ContactModel::Hard) && n > 1 && skin > 0.0 && {
            let wide = Grid::new(&system.boundaries, n, Shells::reach(sigma, skin));
            let fit = Shells::fit(&system.boundaries, &wide, sigma, skin);
            if fit {
                grid = wide;
            }
            fit
        };
        // Cells wider than asked (dilute boxes) leave more room to drift.
        let drift_margin = match model {
            ContactModel::Hard => 0.0,
            ContactModel::Hybrid { .. } => {
                let narrowest = grid.width.iter().copied().fold(f64::INFINITY, f64::min);
                drift_margin.max(0.5 * (narrowest - sigma))
            }
        };
        let mut pos = system.positions;
        for (i, p) in pos.iter_mut().enumerate() {
            system.boundaries.wrap(p);
            let c = grid.coords_of(p);
            let index = grid.index(c);
            grid.insert(i as u32, index);
        }
        let shells = use_shells.then(|| Shells::new(&system.boundaries, &grid, &pos, sigma, skin));
        let piston_origin = system
            .boundaries
            .piston
            .map_or(0.0, |p| p.speed * system.time);
        let radius = system.constants.radius;
        let all_periodic = system.boundaries.periodic.iter().all(|&p| p);
        let image_half = std::array::from_fn(|a| {
            if system.boundaries.periodic[a] {
                0.5 * system.boundaries.lengths[a]
            } else {
                f64::INFINITY
            }
        });
        let mut engine = Self {
            constants: system.constants,
            boundaries: system.boundaries,
            model,
            impact_limits: [
                system.constants.pair.speed_for_peak_overlap(2.0 * radius),
                system.constants.wall.speed_for_peak_overlap(radius),
            ],
            particles: pos
                .iter()
                .zip(&system.velocities)
                .map(|(&pos, &vel)| ParticleState {
                    pos,
                    vel,
                    time: 0.0,
                })
                .collect(),
            member_of: vec![NONE; n],
            links: vec![[NONE; MAX_LINKS]; n],
            link_count: vec![0; n],
            grid,
            shells,
            calendar: C::with_particles(n),
            clusters: Vec::new(),
            free_slots: Vec::new(),
            origin: system.time,
            now: 0.0,
            sigma,
            piston_origin,
            drift_margin,
            stats: EventStatistics::default(),
            records: Vec::new(),
            virial: 0.0,
            wall_impulse: [0.0; 6],
            events_since_rebase: 0,
            same_time_run: 0,
            last_time: f64::NEG_INFINITY,
            scratch: Default::default(),
            batch: Some(Box::default()),
            quiet_pairs: true,
            quiet_plans: true,
            small_axes: [false; 3],
            any_small_axis: false,
            all_periodic,
            image_half,
            // An invalid radius gives no touch at all, as
            // `predict::pair_touch_time` does (NaN gap).
            sigma_squared: if sigma.is_finite() && sigma > 0.0 {
                sigma * sigma
            } else {
                f64::NAN
            },
            direct_blocks: false,
            horizon: Event::system(0.0, EventKind::Stop),
            lazy_pending: 0,
            exact_rebase: false,
            orphans: Vec::new(),
            earliest_only: false,
            collecting: false,
            best: None,
            touch_due: Vec::new(),
            scatterer: None,
            stepped_pairs: false,
            windows: Vec::new(),
            free_windows: Vec::new(),
            window_of: vec![NONE; n],
            speed_bound: 0.0,
            speed_bound_squared: 0.0,
            near_misses: Vec::new(),
            audit: false,
        };
        for i in 0..n as u32 {
            engine.note_speed_of(i);
        }
        if matches!(model, ContactModel::Hard) && scheme.earliest_only {
            engine.earliest_only = engine.calendar.set_owner_only(true);
            engine.touch_due = vec![f64::INFINITY; n];
        }
        // With shells a listed pair has one image that can touch
        // (`Shells::fit`).
        engine.small_axes = std::array::from_fn(|a| {
            engine.shells.is_none() && engine.boundaries.periodic[a] && engine.grid.cells[a] < 4
        });
        engine.any_small_axis = engine.small_axes.iter().any(|&s| s);
        engine.direct_blocks = !engine.any_small_axis && engine.grid.unwrapped_blocks();
        engine.set_near_misses(true);
        for i in 0..n as u32 {
            engine.predict_all(i, f64::INFINITY)?;
        }
        Ok(engine)
    }

    /// Number of particles.
    pub fn len(&self) -> usize {
        self.particles.len()
    }

    /// Takes isolated binary contacts by their exact outcome (hybrid mode;
    /// `engine::exact`) instead of resolving them in sub-steps. Contacts
    /// with a third body in reach, walls, and clusters stay resolved.
    /// Switching it off demotes the contacts inside their window.
    pub fn set_exact_pairs(&mut self, exact: bool) -> Result<(), Error> {
        self.set_binary(if exact {
            crate::scene::Binary::Exact
        } else {
            crate::scene::Binary::Resolved
        })
    }

    /// How isolated binary contacts are taken (hybrid mode): resolved in
    /// cluster sub-steps, by their exact outcome ([`Self::set_exact_pairs`]),
    /// or stepped ahead at the touch by the resolved rule
    /// (`engine::stepped`). Contacts with a third body in reach, walls, and
    /// clusters stay resolved in every case. A change demotes the contacts
    /// inside their window first. Hard mode ignores it.
    pub fn set_binary(&mut self, binary: crate::scene::Binary) -> Result<(), Error> {
        self.demote_all()?;
        self.scatterer = None;
        self.stepped_pairs = false;
        if matches!(self.model, ContactModel::Hybrid { .. }) {
            match binary {
                crate::scene::Binary::Resolved => {}
                crate::scene::Binary::Exact => {
                    self.scatterer = Some(crate::scatter::Scatterer::new(
                        self.constants.pair,
                        self.sigma,
                    ));
                }
                crate::scene::Binary::Stepped => self.stepped_pairs = true,
            }
        }
        Ok(())
    }

    /// Whether isolated pairs may be taken through a window (exact or
    /// stepped binary contacts).
    #[inline]
    pub(crate) fn windows_on(&self) -> bool {
        self.scatterer.is_some() || self.stepped_pairs
    }

    /// Allows or forbids quiet isolated pairs (`cluster::try_quiet`). Quiet
    /// pairs only skip predictions that cannot find anything, so without
    /// exact pairs both settings give the same trajectory bit for bit
    /// (tested); false exists for that test and for measuring the saving.
    /// With `engine.binary = "exact"` they may differ: a try wakes a near
    /// neighbour (demoting its exact window), and an exact pair beside a
    /// quiet member is certified with its margin (as for
    /// [`Self::set_quiet_plans`]).
    pub fn set_quiet_pairs(&mut self, allowed: bool) {
        self.quiet_pairs = allowed;
    }

    /// Allows or forbids integrating a quiet cluster's sub-steps ahead of
    /// the calendar (`cluster::QuietPlan`). Either way the trajectory is the
    /// same bit for bit without exact pairs (tested); false exists for that
    /// test and for measuring the saving. With `engine.binary = "exact"` the
    /// two may differ: an exact window beside a planned cluster is certified
    /// against the member's committed line, beside a stepped one against
    /// its current line, and a watched neighbour in a window is predicted
    /// (and may demote the window) only at a stepped drift.
    pub fn set_quiet_plans(&mut self, allowed: bool) {
        self.quiet_plans = allowed;
    }

    /// Allows or forbids the near-miss tables (hybrid mode, boxes with one
    /// image per pair; on by default): a cluster member's drift skips the
    /// neighbours its table shows out of reach until the drift's end
    /// (`NearMiss`). They only skip predictions that cannot find
    /// anything, so both settings give the same trajectory bit for bit
    /// (tested); false exists for that test and for measuring the saving.
    /// Switching them on starts with empty tables.
    pub fn set_near_misses(&mut self, allowed: bool) {
        let usable = matches!(self.model, ContactModel::Hybrid { .. }) && !self.any_small_axis;
        self.near_misses = if allowed && usable {
            let empty = NearMisses {
                since: self.now,
                entries: [NearMiss::EMPTY; NEAR_MISS_SLOTS],
            };
            vec![empty; self.len()]
        } else {
            Vec::new()
        };
    }

    /// Checks, as the run goes, what the near-miss tables rely on (slow; for
    /// tests): after every event no stored velocity is above the speed
    /// bound, nor is any velocity of a quiet plan's sub-steps or of an
    /// exact contact's orbit (sampled); every pair a table skips has no
    /// touch on the current lines before the drift's end and is at least
    /// as far apart as its entry promises. A violation ends the run with
    /// [`Error::Internal`] (a quiet plan's, which is computed without
    /// access to errors, panics).
    pub fn set_audit(&mut self, on: bool) {
        self.audit = on;
    }

    /// [`Self::set_audit`]: every stored speed within the bound.
    fn audit_speeds(&self) -> Result<(), Error> {
        for (k, p) in self.particles.iter().enumerate() {
            let squared = p.vel.dot(&p.vel);
            if squared > self.speed_bound_squared {
                return Err(Error::Internal(format!(
                    "audit: particle {k} moves at {:e} m/s, above the speed bound {:e} m/s",
                    squared.sqrt(),
                    self.speed_bound
                )));
            }
        }
        Ok(())
    }

    /// [`Self::set_audit`]: `i` (state at now) skipped `j` until `limit` on
    /// a promised gap of at least `promised` [m] now.
    fn audit_skip(&self, i: u32, j: u32, limit: f64, promised: f64) -> Result<(), Error> {
        let gap = self.free_gap(i, j);
        let own = self.particles[i as usize];
        let delay = self.free_delay::<true>(&own, j);
        if gap.is_nan() || gap < promised || self.now + delay <= limit {
            return Err(Error::Internal(format!(
                "audit: near-miss skip of {i} and {j} at t = {:e} s: gap {gap:e} m against \
                 {promised:e} m promised, touch after {delay:e} s, drift {:e} s",
                self.time(),
                limit - self.now
            )));
        }
        Ok(())
    }

    /// The engine's bound on every particle's speed at every time so far,
    /// free or in contact (hybrid: what the near-miss tables rely on) [m/s].
    pub fn speed_bound(&self) -> f64 {
        self.speed_bound
    }

    /// Whether there are no particles.
    pub fn is_empty(&self) -> bool {
        self.particles.is_empty()
    }

    /// Absolute simulated time of the last processed event \[s].
    pub fn time(&self) -> f64 {
        self.origin + self.now
    }

    /// Largest distance a cluster member may drift in one sub-step \[m]
    /// (0 in hard mode; in hybrid mode set from the start state, see
    /// `notes/hybrid.md`, session 9).
    pub fn drift_margin(&self) -> f64 {
        self.drift_margin
    }

    /// Counters and timers so far.
    pub fn statistics(&self) -> &EventStatistics {
        &self.stats
    }

    /// Stale events the calendar dropped so far.
    pub fn stale_dropped(&self) -> u64 {
        self.calendar.stale_dropped()
    }

    /// Pair virial so far: Σ r·Δp (hard) or ∫ Σ r·F dt (hybrid) [J s].
    pub fn virial(&self) -> f64 {
        self.virial + self.window_totals().1
    }

    /// Momentum given to each wall so far [kg m/s], index 2·axis (lower) or
    /// 2·axis + 1 (upper).
    pub fn wall_impulse(&self) -> [f64; 6] {
        self.wall_impulse
    }

    /// The box.
    pub fn boundaries(&self) -> &Boundaries {
        &self.boundaries
    }

    /// Scales the peculiar velocities so that the granular temperature is
    /// `target` [m² s⁻²] now (LAMMPS's `velocity scale`). Every particle is
    /// moved to the current time on its line first, and everything is
    /// re-predicted, since every line changes; quiet clusters wake up.
    pub fn rescale_temperature(&mut self, target: f64) -> Result<(), Error> {
        self.demote_all()?;
        self.cancel_all_plans()?;
        let now = self.now;
        for i in 0..self.len() as u32 {
            self.advance(i, now);
        }
        let velocities: Vec<Vec3> = self.particles.iter().map(|p| p.vel).collect();
        let measured = crate::units::granular_temperature(&velocities);
        if !(measured > 0.0 && target.is_finite() && target > 0.0) {
            return Err(Error::Internal(format!(
                "cannot rescale a temperature of {measured:e} m^2/s^2 to {target:e} m^2/s^2"
            )));
        }
        let mean = velocities.iter().sum::<Vec3>() / self.len() as f64;
        let factor = (target / measured).sqrt();
        for p in &mut self.particles {
            p.vel = mean + (p.vel - mean) * factor;
        }
        for i in 0..self.len() as u32 {
            self.note_speed_of(i);
        }
        for cluster in self.clusters.iter_mut().flatten() {
            cluster.quiet_until = f64::NEG_INFINITY;
        }
        for i in 0..self.len() as u32 {
            self.calendar.invalidate(i);
        }
        for i in 0..self.len() as u32 {
            let limit = self.line_end(i);
            self.predict_all(i, limit)?;
        }
        Ok(())
    }

    /// Takes the contact records finished since the last call.
    pub fn take_records(&mut self) -> Vec<ContactRecord> {
        std::mem::take(&mut self.records)
    }

    /// Number of clusters alive now.
    pub fn live_clusters(&self) -> usize {
        self.clusters.iter().filter(|c| c.is_some()).count()
    }

    /// Raises the speed bound to `speed` [m/s] if that is above it: called
    /// with every velocity written and with the largest speed a quiet or
    /// exact window's true paths can reach (the near-miss table relies on
    /// the bound, `predict_all`). NaN leaves it as it is.
    #[inline]
    pub(crate) fn note_speed(&mut self, speed: f64) {
        self.raise_bound(speed * speed, || speed);
    }

    /// [`Self::note_speed`] of particle `i`'s stored velocity (the square
    /// root taken only when the bound rises).
    #[inline]
    pub(crate) fn note_speed_of(&mut self, i: u32) {
        let v = &self.particles[i as usize].vel;
        let squared = v.dot(v);
        self.raise_bound(squared, || squared.sqrt());
    }

    #[inline]
    fn raise_bound(&mut self, squared: f64, speed: impl FnOnce() -> f64) {
        if squared > self.speed_bound_squared {
            self.speed_bound_squared = squared;
            self.speed_bound = speed();
        }
    }

    /// The fastest two particles can close in on each other, 2V, with
    /// 1e-9 to spare for the round-off of the times it multiplies [m/s].
    #[inline]
    fn approach_bound(&self) -> f64 {
        2.0 * self.speed_bound * (1.0 + 1e-9)
    }

    /// Position of particle `i` at local time `t` on its current line [m]:
    /// its stored position itself at its own time (`p + v · 0` would turn a
    /// −0 coordinate into +0, and a non-finite velocity into NaN).
    #[inline]
    pub(crate) fn position_at(&self, i: u32, t: f64) -> Vec3 {
        let p = &self.particles[i as usize];
        if t == p.time {
            p.pos
        } else {
            p.pos + p.vel * (t - p.time)
        }
    }

    /// Lower-wall position of `axis` at local time `t` [m].
    #[inline]
    pub(crate) fn lower_wall(&self, axis: usize, t: f64) -> f64 {
        match self.boundaries.piston {
            Some(p) if p.axis == axis => self.piston_origin + p.speed * t,
            _ => 0.0,
        }
    }

    /// End of the drift in which particle `j`'s line is valid (∞ if free).
    #[inline]
    pub(crate) fn line_end(&self, j: u32) -> f64 {
        let c = self.member_of[j as usize];
        if c == NONE {
            f64::INFINITY
        } else {
            self.clusters[c as usize]
                .as_ref()
                .map_or(f64::INFINITY, |k| k.next_step)
        }
    }

    /// Margin [m] and end of the quiet window [s] of particle `j`'s cluster
    /// if it is quiet now, else (0, −∞).
    #[inline]
    pub(crate) fn quiet_margin(&self, j: u32) -> (f64, f64) {
        let c = self.member_of[j as usize];
        if c != NONE {
            if let Some(cluster) = self.clusters[c as usize].as_ref() {
                if self.now < cluster.quiet_until {
                    return (cluster.margin, cluster.quiet_until);
                }
            }
        }
        (0.0, f64::NEG_INFINITY)
    }

    /// Ends the quiet window of `j`'s cluster: from its next step on, its
    /// members predict every drift again.
    /// A quiet plan is cut back to the current drift first.
    pub(crate) fn wake(&mut self, j: u32) -> Result<(), Error> {
        let w = self.window_of[j as usize];
        if w != NONE {
            return self.demote(w);
        }
        let c = self.member_of[j as usize];
        if c != NONE {
            self.cancel_plan(c)?;
            if let Some(cluster) = self.clusters[c as usize].as_mut() {
                if self.now < cluster.quiet_until {
                    self.stats.quiet_woken += 1;
                    // Tried again at the next step, with the waker's new
                    // line in the scan (watched if it is free and there is
                    // room): otherwise one neighbour's change of line left
                    // the cluster predicting every drift to its end.
                    cluster.quiet_tried = false;
                }
                cluster.quiet_until = f64::NEG_INFINITY;
            }
        }
        Ok(())
    }

    /// Whether `i` holds a contact with `other` (a particle id or a wall tag).
    #[inline]
    pub(crate) fn linked(&self, i: u32, other: u32) -> bool {
        let i = i as usize;
        self.links[i][..self.link_count[i] as usize].contains(&other)
    }

    /// Tag of a wall in the link lists.
    #[inline]
    pub(crate) fn wall_tag(wall: u8) -> u32 {
        NONE - 1 - u32::from(wall)
    }

    pub(crate) fn add_link(&mut self, i: u32, other: u32) -> Result<(), Error> {
        let k = self.link_count[i as usize] as usize;
        if k >= MAX_LINKS {
            return Err(Error::Internal(format!(
                "particle {i} would hold more than {MAX_LINKS} contacts at t = {:.9e} s",
                self.time()
            )));
        }
        self.links[i as usize][k] = other;
        self.link_count[i as usize] += 1;
        Ok(())
    }

    pub(crate) fn remove_link(&mut self, i: u32, other: u32) {
        let i = i as usize;
        let k = self.link_count[i] as usize;
        if let Some(p) = self.links[i][..k].iter().position(|&x| x == other) {
            self.links[i][p] = self.links[i][k - 1];
            self.links[i][k - 1] = NONE;
            self.link_count[i] -= 1;
        }
    }

    /// Moves particle `i` along its line to local time `t`, wrapping it on
    /// periodic axes (its trajectory, hence its events, do not change).
    #[inline]
    pub(crate) fn advance(&mut self, i: u32, t: f64) {
        let k = i as usize;
        let p = &mut self.particles[k];
        p.pos += p.vel * (t - p.time);
        p.time = t;
    }

    /// Puts particle `i` into the cell of its position (wrapping it first).
    pub(crate) fn rebin(&mut self, i: u32) {
        let k = i as usize;
        self.boundaries.wrap(&mut self.particles[k].pos);
        let c = self.grid.coords_of(&self.particles[k].pos);
        let index = self.grid.index(c);
        self.grid.relocate(i, index);
    }

    /// Predicts every event of particle `i` (at local time `now`, state at
    /// `now`) up to `limit` [s]: touches with all neighbours, walls and the
    /// piston, and (free particles) the next cell crossing.
    pub(crate) fn predict_all(&mut self, i: u32, limit: f64) -> Result<(), Error> {
        if matches!(self.model, ContactModel::Hard) {
            return self.predict_all_hard(i, limit, true);
        }
        let cell = self.grid.cell_of[i as usize];
        let mut found = std::mem::take(&mut self.scratch.neighbours);
        found.clear();
        // A drift's predictions (finite limit, state at now) pass over the
        // neighbours that provably stay apart until the limit (see
        // `NearMiss`) and whose prediction could change nothing else
        // ([`Self::plain_neighbour`]): they could push nothing.
        let table = limit < f64::INFINITY
            && !self.near_misses.is_empty()
            && self.particles[i as usize].time == self.now;
        let approach = self.approach_bound();
        let mut skipped = 0u64;
        if table {
            let row = &self.near_misses[i as usize];
            let need = approach * (limit - row.since);
            let mut audited = Ok(());
            self.grid.for_each_in_block(cell, |j| {
                let entry = &row.entries[j as usize % NEAR_MISS_SLOTS];
                let apart =
                    entry.partner == j && f64::from(entry.gap) > need && self.plain_neighbour(j);
                if apart {
                    skipped += 1;
                    if self.audit && audited.is_ok() {
                        let promised = f64::from(entry.gap) - approach * (self.now - row.since);
                        audited = self.audit_skip(i, j, limit, promised);
                    }
                } else {
                    found.push(j);
                }
            });
            if audited.is_err() {
                self.scratch.neighbours = found;
                return audited;
            }
        } else {
            self.grid.for_each_in_block(cell, |j| found.push(j));
        }
        for &j in &found {
            prefetch(&self.particles[j as usize]);
        }
        let now = self.now;
        for &j in &found {
            if j == i {
                continue;
            }
            if table && self.plain_neighbour(j) {
                // Far enough to stay apart until the limit: noted, not
                // predicted (the bound read afresh: a prediction earlier in
                // this loop may have raised it). A table whose time lies
                // more than a diameter of travel back starts again now, so
                // that the stored values stay of the order of the gaps.
                let approach = self.approach_bound();
                let gap = self.free_gap(i, j);
                if gap > approach * (limit - now) {
                    if self.audit {
                        if let Err(e) = self.audit_skip(i, j, limit, gap) {
                            self.scratch.neighbours = found;
                            return Err(e);
                        }
                    }
                    let sigma = self.sigma;
                    let row = &mut self.near_misses[i as usize];
                    let mut back = approach * (now - row.since);
                    if back.is_nan() || back > sigma {
                        row.since = now;
                        row.entries = [NearMiss::EMPTY; NEAR_MISS_SLOTS];
                        back = 0.0;
                    }
                    row.entries[j as usize % NEAR_MISS_SLOTS] = NearMiss {
                        partner: j,
                        // Rounded down: below by at least 1e-6 of it.
                        gap: ((gap + back) * (1.0 - 1e-6)) as f32,
                    };
                    skipped += 1;
                    continue;
                }
            }
            self.predict_pair(i, j, limit)?;
        }
        self.stats.pair_checks_skipped += skipped;
        self.scratch.neighbours = found;
        self.predict_walls(i, limit)?;
        if self.member_of[i as usize] == NONE {
            self.predict_cell_exit(i)?;
        }
        Ok(())
    }

    /// [`Self::predict_all`] in hard mode (every particle is free):
    /// touches with the listed neighbours (shells) or the 27-cell block and
    /// walls, then (`exit`) the shell exit or cell crossing. With
    /// `earliest_only` only the least touch is stored (its time kept in
    /// `touch_due`); the exit is stored on its own, so that a shell exit
    /// ([`Self::predict_new_touches`]) or a cell crossing (its new layer,
    /// in [`Self::cell_crossing`]) needs only the new neighbours.
    fn predict_all_hard(&mut self, i: u32, limit: f64, exit: bool) -> Result<(), Error> {
        let mut touches = std::mem::take(&mut self.scratch.touches);
        touches.clear();
        let mut best = (f64::INFINITY, NONE);
        let mut checks = 0u64;
        let own = self.particles[i as usize];
        match &self.shells {
            Some(shells) => {
                let list = shells.neighbours(i);
                for &j in list {
                    prefetch(&self.particles[j as usize]);
                }
                let mut batch = self.batch.take().unwrap_or_default();
                for &j in list {
                    checks += 1;
                    self.gather(&own, j, limit, &mut batch, &mut best, &mut touches);
                }
                self.flush(&mut batch, limit, &mut best, &mut touches);
                self.batch = Some(batch);
            }
            None => {
                // The common interior case needs no minimum image
                // (`direct_blocks`).
                let direct = self.direct_blocks;
                let ahead = |h: u32| prefetch(&self.particles[h as usize]);
                self.grid.for_each_in_block_split(
                    self.grid.cell_of[i as usize],
                    ahead,
                    |j, interior| {
                        if j != i {
                            checks += 1;
                            if direct && interior {
                                self.free_touch::<false>(&own, j, limit, &mut best, &mut touches);
                            } else {
                                self.free_touch::<true>(&own, j, limit, &mut best, &mut touches);
                            }
                        }
                    },
                );
            }
        }
        self.stats.pair_checks += checks;
        let result = self.store_hard_touches(i, limit, best, &touches);
        self.scratch.touches = touches;
        result?;
        if !exit {
            Ok(())
        } else if self.shells.is_some() {
            self.predict_shell_exit(i)
        } else {
            self.predict_cell_exit(i)
        }
    }

    /// Delay [s] until free particle `j` touches the free line `own` (state
    /// at `now`), ∞ if never: the lean pair check of hard mode and of the
    /// hybrid's free partners. `IMAGE` as in [`Self::free_touch`].
    #[inline(always)]
    fn free_delay<const IMAGE: bool>(&self, own: &ParticleState, j: u32) -> f64 {
        self.free_delay_at::<IMAGE>(own, j, self.now)
    }

    /// [`Self::free_delay`] with `own` given at time `now` [s] (local)
    /// instead of the engine's clock: a quiet plan's check of its watched
    /// neighbours at a sub-step ahead (`cluster::quiet_run`).
    #[inline(always)]
    pub(crate) fn free_delay_at<const IMAGE: bool>(
        &self,
        own: &ParticleState,
        j: u32,
        now: f64,
    ) -> f64 {
        let other = &self.particles[j as usize];
        let rj = other.pos + other.vel * (now - other.time);
        let d = if IMAGE {
            self.nearest_image(rj - own.pos)
        } else {
            rj - own.pos
        };
        let v = other.vel - own.vel;
        if self.any_small_axis {
            self.touch_delay(&d, &v)
        } else {
            predict::touch_time_squared(&d, &v, self.sigma_squared).unwrap_or(f64::INFINITY)
        }
    }

    /// Hard mode, one candidate pair (free particles `own`, state at `now`,
    /// and `j`): with `earliest_only` the touch replaces `best` (time [s],
    /// partner) if it comes first (a tie goes to the lower partner id, the
    /// order of [`Event`]); otherwise every touch up to `limit` is listed.
    /// `IMAGE`: take the nearest image of the separation (false only where
    /// the plain separation is known to be it, `direct_blocks`).
    #[inline(always)]
    fn free_touch<const IMAGE: bool>(
        &self,
        own: &ParticleState,
        j: u32,
        limit: f64,
        best: &mut (f64, u32),
        touches: &mut Vec<(f64, u32)>,
    ) {
        let delay = self.free_delay::<IMAGE>(own, j);
        if delay.is_finite() {
            let t = self.now + delay;
            if t <= limit {
                if !self.earliest_only {
                    touches.push((t, j));
                } else if t < best.0 || (t == best.0 && j < best.1) {
                    *best = (t, j);
                }
            }
        }
    }

    /// [`Self::free_touch`] through the batch, for a shell neighbour `j`:
    /// its separation and relative velocity at `now` are gathered and
    /// solved with the others at the next [`Self::flush`], with the same
    /// result bit for bit (`predict::batch`). Only shell lists take this
    /// path: with ~11 neighbours the lanes pay (1.1–1.2× at ν = 0.45), while
    /// the few candidates of a gas's cell block or new layer ran 3–7 %
    /// slower through it (`notes/event_speed.md`, session 7). Shells never
    /// have an axis too short for one image per pair (`Shells::fit`).
    #[inline(always)]
    fn gather(
        &self,
        own: &ParticleState,
        j: u32,
        limit: f64,
        batch: &mut TouchBatch,
        best: &mut (f64, u32),
        touches: &mut Vec<(f64, u32)>,
    ) {
        debug_assert!(!self.any_small_axis);
        let other = &self.particles[j as usize];
        let rj = other.pos + other.vel * (self.now - other.time);
        let d = self.nearest_image(rj - own.pos);
        let v = other.vel - own.vel;
        if batch.push(j, &d, &v) {
            self.flush(batch, limit, best, touches);
        }
    }

    /// Solves and folds what [`Self::gather`] collected (see
    /// [`TouchBatch::flush`]).
    #[inline(always)]
    fn flush(
        &self,
        batch: &mut TouchBatch,
        limit: f64,
        best: &mut (f64, u32),
        touches: &mut Vec<(f64, u32)>,
    ) {
        let (s2, now, earliest) = (self.sigma_squared, self.now, self.earliest_only);
        batch.flush(s2, now, limit, earliest, best, touches);
    }

    /// Stores what [`Self::free_touch`] found for `i`, with its wall
    /// touches up to `limit`: every touch, or (`earliest_only`) the least
    /// of the best pair touch and the walls (its time kept in `touch_due`).
    fn store_hard_touches(
        &mut self,
        i: u32,
        limit: f64,
        best: (f64, u32),
        touches: &[(f64, u32)],
    ) -> Result<(), Error> {
        if !self.earliest_only {
            self.push_pair_touches(i, touches)?;
            return self.predict_walls(i, limit);
        }
        self.best = (best.1 != NONE).then(|| self.pair_event(i, best));
        self.collecting = true;
        let walls = self.predict_walls(i, limit);
        self.collecting = false;
        walls?;
        let best = self.best.take();
        self.touch_due[i as usize] = best.map_or(f64::INFINITY, |e| e.time);
        match best {
            Some(event) => self.push(event),
            None => Ok(()),
        }
    }

    /// The pair-touch event of `i` with `touch` = (time [s], partner),
    /// stamped now.
    #[inline]
    fn pair_event(&self, i: u32, (t, j): (f64, u32)) -> Event {
        Event::pair_touch(t, i, self.calendar.stamp(i), j, self.calendar.stamp(j))
    }

    /// Stores every touch [`Self::free_touch`] listed for `i`.
    fn push_pair_touches(&mut self, i: u32, touches: &[(f64, u32)]) -> Result<(), Error> {
        for &touch in touches {
            self.push(self.pair_event(i, touch))?;
        }
        Ok(())
    }

    /// Hard mode: touches of `i` with the particles in `found` (new
    /// neighbours after an exit). With `earliest_only` the least is stored
    /// only if it comes before `i`'s stored touch: a later one is found
    /// again when that touch happens or is handed back.
    fn predict_new_touches(&mut self, i: u32, found: &[u32]) -> Result<(), Error> {
        let mut touches = std::mem::take(&mut self.scratch.touches);
        touches.clear();
        let mut best = (f64::INFINITY, NONE);
        let mut checks = 0u64;
        let own = self.particles[i as usize];
        let mut batch = self.batch.take().unwrap_or_default();
        let limit = f64::INFINITY;
        for &j in found {
            if j != i {
                checks += 1;
                self.gather(&own, j, limit, &mut batch, &mut best, &mut touches);
            }
        }
        self.flush(&mut batch, limit, &mut best, &mut touches);
        self.batch = Some(batch);
        self.stats.pair_checks += checks;
        let result = self.store_new_touches(i, best, &touches);
        self.scratch.touches = touches;
        result
    }

    /// Stores what [`Self::free_touch`] found among `i`'s new neighbours:
    /// every touch, or (`earliest_only`) the best one if it precedes `i`'s
    /// stored touch.
    fn store_new_touches(
        &mut self,
        i: u32,
        best: (f64, u32),
        touches: &[(f64, u32)],
    ) -> Result<(), Error> {
        if !self.earliest_only {
            self.push_pair_touches(i, touches)?;
        } else if best.1 != NONE && best.0 < self.touch_due[i as usize] {
            self.touch_due[i as usize] = best.0;
            self.push(self.pair_event(i, best))?;
        }
        Ok(())
    }

    /// [`Boundaries::minimum_image`] of `d` [m], bit for bit, without
    /// reading the periodic flags (walled axes have an infinite half
    /// length).
    #[inline(always)]
    pub(crate) fn nearest_image(&self, mut d: Vec3) -> Vec3 {
        for a in 0..3 {
            let (x, h) = (d[a], self.image_half[a]);
            if x > h || x < -h {
                let l = self.boundaries.lengths[a];
                d[a] = if x.abs() < 1.5 * l {
                    x - l.copysign(x)
                } else {
                    x - l * (x / l).round()
                };
            }
        }
        d
    }

    /// Whether the lines at minimum-imaged separation `d` [m] and relative
    /// velocity `v` [m/s] surely stay apart for the next `tau` [s]:
    /// |d|² > 2 (σ² + |v|² τ²) ≥ (σ + |v| τ)² (with 1e-9 to spare, which
    /// also covers a touch a few ulps past τ that `now + delay` would round
    /// onto the limit), in a box with one image per pair. Cluster members
    /// predict one drift at a time, and most of their neighbours are that
    /// far; false for τ = ∞ or NaN input.
    #[inline(always)]
    fn beyond_reach(&self, d: &Vec3, v: &Vec3, tau: f64) -> bool {
        !self.any_small_axis
            && d.norm_squared()
                > 2.0 * (1.0 + 1e-9) * (self.sigma_squared + v.norm_squared() * (tau * tau))
    }

    /// [`Self::free_delay`] (with the nearest image) for a prediction that
    /// only counts up to `tau` [s] from now: ∞ at once for a neighbour
    /// [`Self::beyond_reach`], else the same bits. (It repeats
    /// `free_delay_at`'s lines on purpose: sharing them through a helper
    /// that returns the separation cost hard mode 2.7 % more instructions
    /// per run, callgrind at ν = 0.3.)
    #[inline(always)]
    fn free_delay_within(&self, own: &ParticleState, j: u32, tau: f64) -> f64 {
        let other = &self.particles[j as usize];
        let rj = other.pos + other.vel * (self.now - other.time);
        let d = self.nearest_image(rj - own.pos);
        let v = other.vel - own.vel;
        if self.beyond_reach(&d, &v, tau) {
            return f64::INFINITY;
        }
        if self.any_small_axis {
            self.touch_delay(&d, &v)
        } else {
            predict::touch_time_squared(&d, &v, self.sigma_squared).unwrap_or(f64::INFINITY)
        }
    }

    /// Whether `j`'s stored line is its true path now and a prediction
    /// against it ([`Self::predict_pair`]) could do nothing but push a
    /// touch: `j` outside exact windows, and free or in an installed
    /// cluster (the member's own included) that is neither quiet now (no
    /// wake-up to decide: the complement of `quiet_margin`'s test) nor
    /// integrated ahead (nothing to materialize; a plan can still be
    /// pending at the very instant its quiet window ends).
    #[inline]
    fn plain_neighbour(&self, j: u32) -> bool {
        if self.window_of[j as usize] != NONE {
            return false;
        }
        let c = self.member_of[j as usize];
        c == NONE
            || self.clusters[c as usize]
                .as_ref()
                .is_some_and(|k| k.plan.is_none() && k.quiet_until <= self.now)
    }

    /// How far the true distance of `i` (state at now) from `j` (see
    /// [`Self::plain_neighbour`]) exceeds the touch distance
    /// now [m], less 1e-9 of it for the round-off of the distance (negative
    /// if they overlap; NaN for non-finite states). Boxes with one image per
    /// pair.
    #[inline]
    fn free_gap(&self, i: u32, j: u32) -> f64 {
        let own = &self.particles[i as usize];
        let other = &self.particles[j as usize];
        let rj = other.pos + other.vel * (self.now - other.time);
        let d = self.nearest_image(rj - own.pos);
        d.norm() - self.sigma * (1.0 + 1e-9)
    }

    /// Delay [s] until the lines at minimum-imaged separation `d` [m] and
    /// relative velocity `v` [m/s] touch, over the images that can
    /// ([`Self::for_each_image`]); ∞ if never.
    #[inline]
    pub(crate) fn touch_delay(&self, d: &Vec3, v: &Vec3) -> f64 {
        if !self.any_small_axis {
            return predict::pair_touch_time(d, v, self.sigma).unwrap_or(f64::INFINITY);
        }
        let mut delay = f64::INFINITY;
        self.for_each_image(d, |d| {
            if let Some(x) = predict::pair_touch_time(d, v, self.sigma) {
                delay = delay.min(x);
            }
        });
        delay
    }

    /// Next shell exit of particle `i` (state at `now`).
    fn predict_shell_exit(&mut self, i: u32) -> Result<(), Error> {
        let Some(shells) = &self.shells else {
            return Ok(());
        };
        let k = i as usize;
        let offset = self
            .boundaries
            .minimum_image(self.particles[k].pos - shells.centre[k]);
        if let Some(delay) = shells.exit_delay(&offset, &self.particles[k].vel) {
            let event = Event::new(
                self.now + delay,
                EventKind::ShellExit,
                i,
                self.calendar.stamp(i),
            );
            self.push(event)?;
        }
        Ok(())
    }

    /// Particle `i` reached its shell: new centre at its position, new
    /// list, touches predicted with the new neighbours (its line did not
    /// change, so its other events stand).
    fn shell_exit(&mut self, i: u32) -> Result<(), Error> {
        self.stats.shell_exits += 1;
        self.advance(i, self.now);
        self.rebin(i);
        let position = self.particles[i as usize].pos;
        let mut added = std::mem::take(&mut self.scratch.neighbours);
        added.clear();
        if let Some(shells) = self.shells.as_mut() {
            shells.rebuild(&self.boundaries, &self.grid, i, position, &mut added);
        }
        let result = self.predict_new_touches(i, &added);
        self.scratch.neighbours = added;
        result?;
        self.predict_shell_exit(i)
    }

    /// Pair touch of `i` (state at `now`) with `j`, owned by `i`.
    #[inline]
    pub(crate) fn predict_pair(&mut self, i: u32, j: u32, limit: f64) -> Result<(), Error> {
        self.stats.pair_checks += 1;
        let (ui, uj) = (i as usize, j as usize);
        if self.member_of[uj] == NONE && self.window_of[uj] == NONE && self.window_of[ui] == NONE {
            // A free partner (the common case): no cluster, plan, quiet or
            // window to ask about, so hard mode's lean computation (the same
            // operations as the general path below: tested nearest image,
            // same quadratic; `position_at` returns the stored position
            // itself at the particle's own time, where this adds v · 0,
            // which differs only in the sign of a zero coordinate).
            let own = self.particles[ui];
            let delay = if limit < f64::INFINITY {
                self.free_delay_within(&own, j, limit - self.now)
            } else {
                self.free_delay::<true>(&own, j)
            };
            if delay.is_finite() {
                let t = self.now + delay;
                if t <= limit {
                    let event =
                        Event::pair_touch(t, i, self.calendar.stamp(i), j, self.calendar.stamp(j));
                    self.push(event)?;
                }
            }
            return Ok(());
        }
        let cj = self.member_of[j as usize];
        if cj != NONE
            && self.clusters[cj as usize]
                .as_ref()
                .is_some_and(|c| c.plan.is_some())
        {
            self.materialize(cj)?;
        }
        if self.windows_on() && self.check_windows(i, j)? {
            return Ok(());
        }
        let now = self.now;
        let rj = self.position_at(j, now);
        let d = self
            .boundaries
            .minimum_image(rj - self.particles[i as usize].pos);
        let v = self.particles[j as usize].vel - self.particles[i as usize].vel;
        let (margin, quiet_end) = self.quiet_margin(j);
        if margin > 0.0 {
            // j is quiet: wake its cluster if i's line can come within reach
            // of j's true path before the quiet window ends.
            let reach = self.sigma + margin;
            let mut near = false;
            self.for_each_image(&d, |d| {
                near |= reach_time(d, &v, reach).is_some_and(|delay| now + delay <= quiet_end);
            });
            if near {
                self.wake(j)?;
            }
        }
        if self.beyond_reach(&d, &v, limit - now) {
            return Ok(());
        }
        let delay = self.touch_delay(&d, &v);
        if delay.is_finite() {
            let t = now + delay;
            if t <= limit && t <= self.line_end(j) {
                if self.member_of[i as usize] != NONE
                    && self.member_of[i as usize] == self.member_of[j as usize]
                    && self.linked(i, j)
                {
                    return Ok(());
                }
                let event =
                    Event::pair_touch(t, i, self.calendar.stamp(i), j, self.calendar.stamp(j));
                self.push(event)?;
            }
        }
        Ok(())
    }

    /// Calls `f` for every periodic image of a minimum-imaged separation `d`
    /// that can touch before the next re-prediction: `d` itself in any box
    /// with at least 4 cells per periodic axis; on a periodic axis with
    /// fewer cells, where the pair can move by up to two cell widths (two box
    /// lengths for a single cell) between two cell crossings, also the
    /// images shifted by ±L and ±2L along that axis.
    #[inline]
    pub(crate) fn for_each_image(&self, d: &Vec3, mut f: impl FnMut(&Vec3)) {
        if !self.any_small_axis {
            f(d);
            return;
        }
        let shifts = |a: usize| if self.small_axes[a] { -2i32..=2 } else { 0..=0 };
        for kx in shifts(0) {
            for ky in shifts(1) {
                for kz in shifts(2) {
                    let l = self.boundaries.lengths;
                    let image = Vec3::new(
                        d.x + f64::from(kx) * l[0],
                        d.y + f64::from(ky) * l[1],
                        d.z + f64::from(kz) * l[2],
                    );
                    f(&image);
                }
            }
        }
    }

    /// Wall and piston touches of `i` (state at `now`) up to `limit`.
    pub(crate) fn predict_walls(&mut self, i: u32, limit: f64) -> Result<(), Error> {
        if self.all_periodic {
            // Skips the loop's set-up on the hot path of periodic boxes.
            return Ok(());
        }
        let radius = self.constants.radius;
        let now = self.now;
        let k = i as usize;
        for axis in 0..3 {
            if self.boundaries.periodic[axis] {
                continue;
            }
            let x = self.particles[k].pos[axis];
            let v = self.particles[k].vel[axis];
            let lower_id = (2 * axis) as u8;
            let upper_id = lower_id + 1;
            let piston = matches!(self.boundaries.piston, Some(p) if p.axis == axis);
            if !self.linked(i, Self::wall_tag(lower_id)) {
                let delay = if piston {
                    let u = self.boundaries.lower_wall_speed(axis);
                    predict::piston_touch_time(
                        x,
                        v,
                        self.lower_wall(axis, now),
                        u,
                        Side::High,
                        radius,
                    )
                } else {
                    predict::wall_touch_time(x, v, 0.0, Side::High, radius)
                };
                if let Some(delay) = delay {
                    let t = now + delay;
                    if t <= limit {
                        let kind = if piston {
                            EventKind::PistonTouch {
                                wall: u32::from(lower_id),
                            }
                        } else {
                            EventKind::WallTouch {
                                wall: u32::from(lower_id),
                            }
                        };
                        self.push(Event::new(t, kind, i, self.calendar.stamp(i)))?;
                    }
                }
            }
            if !self.linked(i, Self::wall_tag(upper_id)) {
                let wall = self.boundaries.upper_wall(axis);
                if let Some(delay) = predict::wall_touch_time(x, v, wall, Side::Low, radius) {
                    let t = now + delay;
                    if t <= limit {
                        let kind = EventKind::WallTouch {
                            wall: u32::from(upper_id),
                        };
                        self.push(Event::new(t, kind, i, self.calendar.stamp(i)))?;
                    }
                }
            }
        }
        Ok(())
    }

    /// Next cell crossing of free particle `i` (state at `now`).
    pub(crate) fn predict_cell_exit(&mut self, i: u32) -> Result<(), Error> {
        let (lo, hi) = self.grid.bounds(self.grid.cell_of[i as usize]);
        let k = i as usize;
        if let Some(exit) =
            predict::cell_exit(&self.particles[k].pos, &self.particles[k].vel, &lo, &hi)
        {
            let axis = usize::from(exit.axis);
            // A crossing that only re-enters the same cell (a single cell
            // along a walled axis) is not worth an event.
            if self.grid.cells[axis] > 1 || self.boundaries.periodic[axis] {
                let kind = EventKind::CellCrossing {
                    axis: exit.axis,
                    side: exit.side,
                };
                self.push(Event::new(
                    self.now + exit.time,
                    kind,
                    i,
                    self.calendar.stamp(i),
                ))?;
            }
        }
        Ok(())
    }

    #[inline]
    pub(crate) fn push(&mut self, event: Event) -> Result<(), Error> {
        if self.collecting {
            if self
                .best
                .is_none_or(|b| event.time < b.time || (event.time == b.time && event < b))
            {
                self.best = Some(event);
            }
            return Ok(());
        }
        self.stats.predictions += 1;
        self.calendar.push(event).map_err(|e| {
            Error::Internal(format!(
                "calendar refused an event at t = {:.9e} s: {e}",
                self.time()
            ))
        })
    }

    /// Processes events until the absolute time `t_end` \[s]; afterwards
    /// [`Self::snapshot`] gives the state at `t_end`.
    pub fn run_until(&mut self, t_end: f64) -> Result<(), Error> {
        let start = Instant::now();
        let local_end = t_end - self.origin;
        if local_end.is_nan() || local_end < self.now {
            return Err(Error::Internal(format!(
                "run_until({t_end:.9e} s) is before the engine time {:.9e} s",
                self.time()
            )));
        }
        loop {
            let next = self.calendar.peek();
            match next {
                Some(event) if event.time <= local_end => {
                    let event = self.calendar.pop().expect("peeked event");
                    self.prefetch_next();
                    self.process(event)?;
                    if self.audit {
                        self.audit_speeds()?;
                    }
                }
                _ => break,
            }
        }
        self.now = local_end;
        // Everything up to `t_end` is done: so are the quiet sub-steps.
        self.horizon = Event::system(local_end, EventKind::Stop);
        self.materialize_all()?;
        self.stats.loop_seconds += start.elapsed().as_secs_f64();
        if self.events_since_rebase > self.rebase_threshold() {
            self.rebase()?;
        }
        Ok(())
    }

    /// Events after which the clock is re-based [–].
    #[inline]
    pub(crate) fn rebase_threshold(&self) -> u64 {
        REBASE_EVENTS_PER_PARTICLE * self.len() as u64
    }

    /// Processes events until `count` more pair touches have happened (or
    /// nothing can happen any more).
    pub fn run_pair_touches(&mut self, count: u64) -> Result<(), Error> {
        let start = Instant::now();
        let target = self.stats.pair_touches + count;
        // The re-basing is checked after every event here, so no quiet plan
        // may hold the sub-step after which it would fall (see
        // `cluster::QuietPlan`): plans are cut back before the count could
        // reach the threshold.
        self.exact_rebase = true;
        let threshold = self.rebase_threshold();
        if self.lazy_pending > 0 && self.events_since_rebase + self.lazy_pending >= threshold {
            self.cancel_all_plans()?;
        }
        while self.stats.pair_touches < target {
            let Some(event) = self.calendar.pop() else {
                break;
            };
            self.prefetch_next();
            self.process(event)?;
            if self.audit {
                self.audit_speeds()?;
            }
            if self.lazy_pending > 0 && self.events_since_rebase + self.lazy_pending >= threshold {
                self.cancel_all_plans()?;
            }
            if self.events_since_rebase > threshold {
                self.rebase()?;
            }
        }
        self.materialize_all()?;
        self.exact_rebase = false;
        self.stats.loop_seconds += start.elapsed().as_secs_f64();
        Ok(())
    }

    /// Starts loading what the calendar's front event will read (its
    /// particles' states and neighbour lists) while the current event is
    /// processed; a hint only, nothing changes.
    #[inline]
    fn prefetch_next(&self) {
        let ahead = |p: u32| {
            if let Some(state) = self.particles.get(p as usize) {
                prefetch(state);
                if let Some(shells) = &self.shells {
                    prefetch(shells.list_head(p));
                }
            }
        };
        // Only the front: the heap's next four entries too measured slower
        // at ν = 0.3 and 0.45 (`notes/event_speed.md`, session 6).
        let Some(next) = self.calendar.front_hint() else {
            return;
        };
        if let Some(owner) = next.particle {
            ahead(owner);
        }
        if let EventKind::PairTouch { partner, .. } = next.kind {
            ahead(partner);
        }
    }

    fn process(&mut self, event: Event) -> Result<(), Error> {
        if let EventKind::ClusterStep { cluster } = event.kind {
            if !self.orphans.is_empty() {
                let orphan = self
                    .orphans
                    .iter()
                    .position(|&(t, c)| t == event.time && c == cluster);
                if let Some(k) = orphan {
                    self.orphans.swap_remove(k);
                    return Ok(());
                }
            }
        }
        if event.time < self.now {
            return Err(Error::Internal(format!(
                "event at {:.17e} s popped after the clock reached {:.17e} s ({:?})",
                event.time + self.origin,
                self.time(),
                event.kind
            )));
        }
        if event.time == self.last_time {
            self.same_time_run += 1;
            self.stats.longest_same_time_run =
                self.stats.longest_same_time_run.max(self.same_time_run);
            if self.same_time_run > MAX_EVENTS_AT_ONE_INSTANT {
                return Err(Error::Internal(format!(
                    "{} events at one instant t = {:.17e} s (last {:?} of particle {:?}): a round-off loop",
                    self.same_time_run,
                    self.time(),
                    event.kind,
                    event.particle
                )));
            }
        } else {
            self.same_time_run = 0;
            self.last_time = event.time;
        }
        self.now = event.time;
        self.horizon = event;
        self.events_since_rebase += 1;
        let owner = event.particle.unwrap_or(0);
        match event.kind {
            EventKind::PairTouch {
                partner,
                partner_stamp,
            } if self.earliest_only && self.calendar.stamp(partner) != partner_stamp => {
                // The partner changed line: the owner's only event is gone.
                self.stats.handed_back += 1;
                self.advance(owner, self.now);
                self.predict_all_hard(owner, f64::INFINITY, false)
            }
            EventKind::PairTouch { partner, .. } => self.pair_touch(owner, partner),
            EventKind::WallTouch { wall } => self.wall_touch(owner, wall as u8, false),
            EventKind::PistonTouch { wall } => self.wall_touch(owner, wall as u8, true),
            EventKind::CellCrossing { axis, side } => {
                self.cell_crossing(owner, usize::from(axis), side)
            }
            EventKind::ShellExit => self.shell_exit(owner),
            EventKind::ClusterStep { cluster } => {
                let valid = self
                    .clusters
                    .get(cluster as usize)
                    .and_then(|c| c.as_ref())
                    .is_some_and(|c| c.scheduled == event.time);
                if valid {
                    self.finish_plan(cluster)?;
                    // A step before the drift's end is a demoted stepped
                    // contact's (`exact::demote`): its members are mid-drift
                    // on the resolved grid, so the drift is only predicted.
                    let resume = self.clusters[cluster as usize]
                        .as_ref()
                        .is_some_and(|c| event.time < c.next_step);
                    if resume {
                        self.predict_cluster(cluster, event.time)
                    } else {
                        self.step_cluster(cluster, event.time)
                    }
                } else {
                    self.stats.rejected += 1;
                    Ok(())
                }
            }
            EventKind::ContactEnd { partner, .. } => self.close_window(owner, partner),
            EventKind::WallContactEnd { .. } | EventKind::Sample | EventKind::Stop => Ok(()),
        }
    }

    fn cell_crossing(&mut self, i: u32, axis: usize, side: Side) -> Result<(), Error> {
        self.stats.cell_crossings += 1;
        self.advance(i, self.now);
        let k = i as usize;
        let from = self.grid.cell_of[k];
        let step: i64 = if side == Side::High { 1 } else { -1 };
        let coords = self.grid.coords(from);
        let Some(to_coords) = self.grid.shifted(coords, axis, step) else {
            // Leaving through a walled face: nothing beyond; the wall event
            // handles the particle. Re-predict its next crossing only.
            return self.predict_cell_exit(i);
        };
        if self.boundaries.periodic[axis] {
            let l = self.boundaries.lengths[axis];
            if step > 0 && to_coords[axis] == 0 {
                self.particles[k].pos[axis] -= l;
            } else if step < 0 && to_coords[axis] == self.grid.cells[axis] - 1 {
                self.particles[k].pos[axis] += l;
            }
        }
        // Pin the coordinate onto the face it crossed, so round-off never
        // leaves it outside the cell it now belongs to.
        let to = self.grid.index(to_coords);
        let (lo, hi) = self.grid.bounds(to);
        self.particles[k].pos[axis] = if step > 0 { lo[axis] } else { hi[axis] };
        self.grid.remove(i);
        self.grid.insert(i, to);
        if matches!(self.model, ContactModel::Hard) {
            // Straight from the new layer's lists: no candidate list.
            let mut touches = std::mem::take(&mut self.scratch.touches);
            touches.clear();
            let mut best = (f64::INFINITY, NONE);
            let mut checks = 0u64;
            // One at a time: a new layer holds a few candidates (1.7 at
            // ν = 0.1), too few for the batch (`predict::batch`) to pay.
            let own = self.particles[i as usize];
            let direct = self.direct_blocks;
            let ahead = |h: u32| prefetch(&self.particles[h as usize]);
            self.grid
                .for_each_in_new_layer_split(to, axis, step, ahead, |j, interior| {
                    if j != i {
                        checks += 1;
                        let limit = f64::INFINITY;
                        if direct && interior {
                            self.free_touch::<false>(&own, j, limit, &mut best, &mut touches);
                        } else {
                            self.free_touch::<true>(&own, j, limit, &mut best, &mut touches);
                        }
                    }
                });
            self.stats.pair_checks += checks;
            let result = self.store_new_touches(i, best, &touches);
            self.scratch.touches = touches;
            result?;
            return self.predict_cell_exit(i);
        }
        // Hybrid: free neighbours straight from the layer's lists, as in
        // hard mode (the same operations as `predict_pair`'s free-partner
        // path); members and exact contacts through `predict_pair`.
        let mut found = std::mem::take(&mut self.scratch.neighbours);
        found.clear();
        let mut touches = std::mem::take(&mut self.scratch.touches);
        touches.clear();
        let lean = self.window_of[k] == NONE;
        let own = self.particles[k];
        let direct = self.direct_blocks;
        let mut checks = 0u64;
        let mut best = (f64::INFINITY, NONE);
        let ahead = |h: u32| prefetch(&self.particles[h as usize]);
        self.grid
            .for_each_in_new_layer_split(to, axis, step, ahead, |j, interior| {
                if j == i {
                    return;
                }
                let ju = j as usize;
                if lean && self.member_of[ju] == NONE && self.window_of[ju] == NONE {
                    checks += 1;
                    let limit = f64::INFINITY;
                    if direct && interior {
                        self.free_touch::<false>(&own, j, limit, &mut best, &mut touches);
                    } else {
                        self.free_touch::<true>(&own, j, limit, &mut best, &mut touches);
                    }
                } else {
                    found.push(j);
                }
            });
        self.stats.pair_checks += checks;
        let mut result = self.push_pair_touches(i, &touches);
        self.scratch.touches = touches;
        if result.is_ok() {
            result = found
                .iter()
                .try_for_each(|&j| self.predict_pair(i, j, f64::INFINITY));
        }
        self.scratch.neighbours = found;
        result?;
        self.predict_cell_exit(i)
    }

    fn pair_touch(&mut self, i: u32, j: u32) -> Result<(), Error> {
        let t = self.now;
        let ri = self.position_at(i, t);
        let rj = self.position_at(j, t);
        let d = self.boundaries.minimum_image(rj - ri);
        let v = self.particles[j as usize].vel - self.particles[i as usize].vel;
        let approach = d.dot(&v);
        if approach.is_nan() || approach >= 0.0 {
            self.stats.rejected += 1;
            return self.reject_hard(i);
        }
        // A current event is at the touch distance to round-off; anything
        // else means a prediction survived a change of line (an engine bug).
        let mismatch = (d.norm() - self.sigma).abs();
        if mismatch > 1e-9 * self.sigma {
            return Err(Error::Internal(format!(
                "pair {i}-{j} touched at distance {:.17e} m instead of 2R = {:.17e} m at t = {:.9e} s",
                d.norm(),
                self.sigma,
                self.time()
            )));
        }
        match self.model {
            ContactModel::Hard => {
                self.stats.pair_touches += 1;
                self.advance(i, t);
                self.advance(j, t);
                let dv = d * (approach / d.norm_squared());
                self.particles[i as usize].vel += dv;
                self.particles[j as usize].vel -= dv;
                self.note_speed_of(i);
                self.note_speed_of(j);
                // r₁₂·Δp₂ = −m (r₁₂·v₁₂) > 0.
                self.virial -= self.constants.mass * approach;
                self.records.push(ContactRecord {
                    start: self.time(),
                    end: self.time(),
                    impact_speed: -approach / d.norm(),
                    peak_overlap: 0.0,
                    largest_cluster: 2,
                    wall: false,
                    particle: i,
                    partner: crate::observe::Partner::Particle(j),
                });
                self.calendar.invalidate(i);
                self.calendar.invalidate(j);
                // j's neighbours load while i's are predicted.
                match &self.shells {
                    Some(shells) => {
                        for &k in shells.neighbours(j) {
                            prefetch(&self.particles[k as usize]);
                        }
                    }
                    None => self.grid.block_heads(self.grid.cell_of[j as usize], |h| {
                        prefetch(&self.particles[h as usize]);
                    }),
                }
                self.predict_all(i, f64::INFINITY)?;
                self.predict_all(j, f64::INFINITY)
            }
            ContactModel::Hybrid { .. } => {
                if self.linked(i, j) {
                    self.stats.rejected += 1;
                    return Ok(());
                }
                self.stats.pair_touches += 1;
                let impact_speed = -approach / d.norm();
                self.check_impact(i, Some(j), impact_speed)?;
                if self.window_of[i as usize] != NONE || self.window_of[j as usize] != NONE {
                    return Err(Error::Internal(format!(
                        "pair {i}-{j} touched at t = {:.9e} s while inside an exact contact",
                        self.time()
                    )));
                }
                if self.try_exact(i, j, &d, &v)? {
                    return Ok(());
                }
                self.open_contact(i, Partner::Particle(j), impact_speed, v.norm())
            }
        }
    }

    /// After a rejected touch of `i`: with `earliest_only` (hard mode) that
    /// was its only stored event, so it re-predicts from now.
    fn reject_hard(&mut self, i: u32) -> Result<(), Error> {
        if self.earliest_only {
            self.advance(i, self.now);
            self.predict_all_hard(i, f64::INFINITY, false)
        } else {
            Ok(())
        }
    }

    fn wall_touch(&mut self, i: u32, wall: u8, piston: bool) -> Result<(), Error> {
        let t = self.now;
        let axis = usize::from(wall / 2);
        let lower = wall % 2 == 0;
        let wall_speed = if lower {
            self.boundaries.lower_wall_speed(axis)
        } else {
            0.0
        };
        let v = self.particles[i as usize].vel[axis] - wall_speed;
        // Approaching: towards −axis for the lower wall, +axis for the upper.
        let approaching = if lower { v < 0.0 } else { v > 0.0 };
        if !approaching {
            self.stats.rejected += 1;
            return self.reject_hard(i);
        }
        // As for pairs: a current wall event is at the touch distance R to
        // round-off, anything else is a prediction that outlived its line.
        let x = self.position_at(i, t)[axis];
        let gap = if lower {
            x - self.lower_wall(axis, t)
        } else {
            self.boundaries.upper_wall(axis) - x
        };
        let radius = self.constants.radius;
        if (gap - radius).abs() > 1e-9 * self.sigma {
            return Err(Error::Internal(format!(
                "particle {i} touched wall {wall} at distance {gap:.17e} m instead of R = {radius:.17e} m at t = {:.9e} s",
                self.time()
            )));
        }
        if piston {
            self.stats.piston_touches += 1;
        } else {
            self.stats.wall_touches += 1;
        }
        match self.model {
            ContactModel::Hard => {
                self.advance(i, t);
                let k = i as usize;
                let new = wall_speed - v;
                let dv = new + wall_speed - self.particles[k].vel[axis];
                self.particles[k].vel[axis] += dv;
                self.note_speed_of(k as u32);
                self.wall_impulse[usize::from(wall)] -= self.constants.mass * dv;
                self.records.push(ContactRecord {
                    start: self.time(),
                    end: self.time(),
                    impact_speed: v.abs(),
                    peak_overlap: 0.0,
                    largest_cluster: 1,
                    wall: true,
                    particle: i,
                    partner: crate::observe::Partner::Wall {
                        axis: wall / 2,
                        upper: wall % 2 == 1,
                    },
                });
                self.calendar.invalidate(i);
                self.predict_all(i, f64::INFINITY)
            }
            ContactModel::Hybrid { .. } => {
                self.check_impact(i, None, v.abs())?;
                self.open_contact(i, Partner::Wall(wall), v.abs(), v.abs())
            }
        }
    }

    /// The chokepoint for impacts the Hertz law cannot stop: a pair whose
    /// binary peak overlap would reach a diameter (the centres would pass
    /// through each other), or a particle whose wall overlap would reach its
    /// radius (its centre would cross the wall). Such a run stops with an
    /// error naming the bodies, the speed and the time, instead of producing
    /// NaN or spheres passing through each other.
    fn check_impact(&self, i: u32, j: Option<u32>, speed: f64) -> Result<(), Error> {
        let limit = self.impact_limits[usize::from(j.is_none())];
        if speed < limit {
            return Ok(());
        }
        let radius = self.constants.radius;
        let (law, reach, bodies) = match j {
            Some(j) => (&self.constants.pair, 2.0 * radius, format!("pair {i}-{j}")),
            None => (
                &self.constants.wall,
                radius,
                format!("particle {i} on a wall"),
            ),
        };
        Err(Error::Internal(format!(
            "{bodies} met at t = {:.9e} s with normal speed {speed:.4e} m/s: the Hertz peak \
             overlap would be {:.3} of {} (at most {limit:.4e} m/s can be stopped); the \
             particles are too soft for this impact",
            self.time(),
            law.peak_overlap(speed) / reach,
            if j.is_some() {
                "a diameter"
            } else {
                "a radius"
            },
        )))
    }

    /// Shifts the clock so that the current time is zero: every stored
    /// time and the calendar move by the same offset (see
    /// `event::calendar` for why nothing is lost).
    fn rebase(&mut self) -> Result<(), Error> {
        let offset = self.now;
        if offset == 0.0 {
            return Ok(());
        }
        // A plan's states were integrated on the old origin; on the new one
        // the same sub-steps round differently, so they are re-planned.
        self.cancel_all_plans()?;
        self.calendar
            .rebase(offset)
            .map_err(|e| Error::Internal(format!("re-basing the calendar failed: {e}")))?;
        for p in &mut self.particles {
            p.time -= offset;
        }
        for table in &mut self.near_misses {
            table.since -= offset;
        }
        for t in &mut self.touch_due {
            *t -= offset;
        }
        for w in self.windows.iter_mut().flatten() {
            w.start -= offset;
            w.end -= offset;
        }
        for cluster in self.clusters.iter_mut().flatten() {
            cluster.next_step -= offset;
            cluster.scheduled -= offset;
            cluster.quiet_until -= offset;
            for c in &mut cluster.contacts {
                c.opened -= offset;
                c.last_kick -= offset;
                c.planned_end -= offset;
            }
        }
        if let Some(p) = self.boundaries.piston {
            self.piston_origin += p.speed * offset;
        }
        self.origin += offset;
        self.last_time -= offset;
        self.horizon.time -= offset;
        for orphan in &mut self.orphans {
            orphan.0 -= offset;
        }
        self.now = 0.0;
        self.events_since_rebase = 0;
        self.stats.rebases += 1;
        Ok(())
    }

    /// The state at the engine's current time, every particle moved along
    /// its line (members of clusters: inside their current drift, velocity
    /// as half-kicked). Positions wrapped into the box.
    pub fn snapshot(&self) -> System {
        let t = self.now;
        let mut positions: Vec<Vec3> = (0..self.len() as u32)
            .map(|i| self.position_at(i, t))
            .collect();
        let mut velocities: Vec<Vec3> = self.particles.iter().map(|p| p.vel).collect();
        // Members of exact contacts: their true state inside the contact.
        for w in self.windows.iter().flatten() {
            if let Some(point) = self.window_point(w) {
                for (m, p, v) in w.members_at(&point, t - w.start) {
                    positions[m as usize] = p;
                    velocities[m as usize] = v;
                }
            }
        }
        for p in &mut positions {
            self.boundaries.wrap(p);
        }
        System {
            constants: self.constants,
            boundaries: self.boundaries.clone(),
            positions,
            velocities,
            time: self.time(),
        }
    }

    /// Elastic energy of all open contacts at the current time \[J].
    pub fn elastic_energy(&self) -> f64 {
        let t = self.now;
        let mut energy = 0.0;
        for cluster in self.clusters.iter().flatten() {
            for c in &cluster.contacts {
                let overlap = self.overlap(c, t).0;
                energy += match c.partner {
                    Partner::Particle(_) => self.constants.pair.energy(overlap),
                    Partner::Wall(_) => self.constants.wall.energy(overlap),
                };
            }
        }
        energy + self.window_totals().0
    }

    /// Start time \[s] of the oldest contact still open (+∞ when none):
    /// observers use it to know that no contact which started earlier can
    /// still end.
    pub fn earliest_open_contact(&self) -> f64 {
        let offset = self.time() - self.now;
        self.clusters
            .iter()
            .flatten()
            .flat_map(|c| &c.contacts)
            .map(|c| offset + c.opened)
            .chain(self.windows.iter().flatten().map(|w| offset + w.start))
            .fold(f64::INFINITY, f64::min)
    }

    /// Unit normal of wall `w` (from the particle into the wall) and the
    /// distance h [m] of a centre at `ra` from the wall at local time `t`.
    #[inline]
    pub(crate) fn wall_gap(&self, w: u8, ra: &Vec3, t: f64) -> (Vec3, f64) {
        let axis = usize::from(w / 2);
        let mut normal = Vec3::zeros();
        let h = if w % 2 == 0 {
            normal[axis] = -1.0;
            ra[axis] - self.lower_wall(axis, t)
        } else {
            normal[axis] = 1.0;
            self.boundaries.upper_wall(axis) - ra[axis]
        };
        (normal, h)
    }

    /// Velocity of wall `w` [m/s]: the piston's for the lower wall of its
    /// axis, zero otherwise.
    #[inline]
    pub(crate) fn wall_velocity(&self, w: u8) -> Vec3 {
        let axis = usize::from(w / 2);
        let mut velocity = Vec3::zeros();
        if w % 2 == 0 {
            velocity[axis] = self.boundaries.lower_wall_speed(axis);
        }
        velocity
    }

    /// Overlap [m] of a contact at local time `t` on the members' lines, and
    /// the unit normal from `a` towards its partner (for a wall: from the
    /// particle into the wall), and the centre distance [m].
    #[inline]
    pub(crate) fn overlap(&self, c: &Contact, t: f64) -> (f64, Vec3, f64) {
        let ra = self.position_at(c.a, t);
        match c.partner {
            Partner::Particle(b) => {
                let d = self.boundaries.minimum_image(self.position_at(b, t) - ra);
                let r = d.norm();
                (self.sigma - r, d / r, r)
            }
            Partner::Wall(w) => {
                let (normal, h) = self.wall_gap(w, &ra, t);
                (self.constants.radius - h, normal, h)
            }
        }
    }

    /// Checks that no value is NaN or infinite (the chokepoint of STYLE
    /// habit 13), naming the first bad particle and the time.
    pub fn check_finite(&self) -> Result<(), Error> {
        for i in 0..self.len() {
            let ok = self.particles[i].pos.iter().all(|x| x.is_finite())
                && self.particles[i].vel.iter().all(|x| x.is_finite())
                && self.particles[i].time.is_finite();
            if !ok {
                return Err(Error::Internal(format!(
                    "non-finite state of particle {i} at t = {:.9e} s: position {:?}, velocity {:?}",
                    self.time(),
                    self.particles[i].pos,
                    self.particles[i].vel
                )));
            }
        }
        Ok(())
    }

    /// The owner ids of the particles, for iteration.
    pub fn particle_ids(&self) -> std::ops::Range<ParticleId> {
        0..self.len() as ParticleId
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::derived::Derived;
    use crate::event::ParticleMinima;
    use crate::scene::Scene;

    /// `since` subtracts every counter (each field of the statistics set to
    /// a different count, through their serialised form so that a field
    /// added later is covered too) and keeps the two maxima as they are.
    #[test]
    fn statistics_since_subtracts_every_counter() {
        let fields = |s: &EventStatistics| match serde_json::to_value(s).unwrap() {
            serde_json::Value::Object(m) => m,
            _ => unreachable!(),
        };
        let mut earlier = fields(&EventStatistics::default());
        let mut later = earlier.clone();
        for (k, (key, value)) in earlier.iter_mut().enumerate() {
            *value = serde_json::json!(k + 1);
            later[key] = serde_json::json!(3 * k + 10);
        }
        let earlier: EventStatistics =
            serde_json::from_value(serde_json::Value::Object(earlier)).unwrap();
        let later_stats: EventStatistics =
            serde_json::from_value(serde_json::Value::Object(later.clone())).unwrap();
        let d = fields(&later_stats.since(&earlier));
        for (k, (key, value)) in d.iter().enumerate() {
            let want = if key == "largest_cluster" || key == "longest_same_time_run" {
                later[key].as_f64().unwrap()
            } else {
                (2 * k + 9) as f64
            };
            assert_eq!(value.as_f64().unwrap(), want, "{key}");
        }
    }

    /// The hybrid's drift margin: four contact travels at the rms relative
    /// speed, clamped to [0.01, 0.1] × 2R, the piston speed counted twice.
    #[test]
    fn drift_margin_follows_the_contact_travel() {
        let text = "version = 1\n[box]\nn_particles = 500\nvolume_fraction = 0.2\n[initial]\ntemperature_star = 1e-6\nseed = 3";
        let scene = Scene::from_toml_str(text, "margin.toml", &[]).unwrap();
        let d = Derived::new(&scene);
        let mut system = crate::init::initial_state(&scene, &d, "margin.toml").unwrap();
        let sigma = 2.0 * system.constants.radius;
        // Two particles moving apart at ±u/2 along x: peculiar speeds u/2,
        // rms relative speed u/√2 · √2 = u.
        let u = 3.0;
        system.velocities = vec![Vec3::zeros(); system.len()];
        system.velocities[0] = Vec3::new(0.5 * u, 0.0, 0.0);
        system.velocities[1] = Vec3::new(-0.5 * u, 0.0, 0.0);
        let n = system.len() as f64;
        let rms_relative = (2.0 * 2.0 * (0.5 * u) * (0.5 * u) / n).sqrt();
        let c = system.constants;
        let duration = c
            .pair
            .duration(rms_relative)
            .max(c.wall.duration(rms_relative));
        let expected = 4.0 * rms_relative * duration;
        assert!(
            expected > 0.01 * sigma && expected < 0.1 * sigma,
            "{expected:e}"
        );
        let margin = hybrid_drift_margin(&system, sigma);
        assert!(
            (margin / expected - 1.0).abs() < 1e-12,
            "{margin:e} {expected:e}"
        );
        // At rest: the floor; a fast piston: as if the gas moved at 2 u_w.
        let mut still = system.clone();
        still.velocities = vec![Vec3::zeros(); still.len()];
        assert_eq!(hybrid_drift_margin(&still, sigma), 0.01 * sigma);
        still.boundaries.piston = Some(crate::system::PistonWall {
            axis: 0,
            speed: 0.5 * rms_relative,
        });
        assert!((hybrid_drift_margin(&still, sigma) / expected - 1.0).abs() < 1e-12);
        // Very hot: the cap; the engine's margin is at least the rule's.
        let mut hot = system.clone();
        for v in &mut hot.velocities {
            *v *= 1e3;
        }
        assert_eq!(hybrid_drift_margin(&hot, sigma), 0.1 * sigma);
        let engine: EventEngine =
            EventEngine::new(system, ContactModel::Hybrid { substeps: 50 }).unwrap();
        assert!(engine.drift_margin() >= margin);
    }

    /// Bits of every position and velocity after a seeded run, and the
    /// number of pair touches.
    fn run<C: Calendar>(model: ContactModel, nu: f64, t_star: f64) -> (Vec<u64>, u64) {
        let placement = if nu > 0.36 { "lattice" } else { "random" };
        let text = format!(
            "version = 1\n[box]\nn_particles = 500\nvolume_fraction = {nu}\n[initial]\nplacement = \"{placement}\"\ntemperature_star = {t_star}\nseed = 5"
        );
        let scene = Scene::from_toml_str(&text, "calendars.toml", &[]).unwrap();
        let d = Derived::new(&scene);
        let system = crate::init::initial_state(&scene, &d, "calendars.toml").unwrap();
        let scheme = HardScheme {
            earliest_only: false,
            ..HardScheme::for_density(nu)
        };
        let mut engine: EventEngine<C> = EventEngine::with_scheme(system, model, scheme).unwrap();
        for k in 1..=30 {
            engine.run_until(5.0 * k as f64 * d.mean_free_time).unwrap();
        }
        let s = engine.snapshot();
        let bits = s
            .positions
            .iter()
            .chain(&s.velocities)
            .flat_map(|v| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>())
            .collect();
        assert!(
            engine.statistics().rebases > 0,
            "a re-basing on the way: {:?}",
            engine.statistics()
        );
        (bits, engine.statistics().pair_touches)
    }

    /// Both calendars pop the earliest current event of the same total
    /// order, so the engine's trajectory does not depend on the design, bit
    /// for bit (hard and hybrid mode, with re-basings on the way).
    #[test]
    fn calendar_designs_give_the_same_trajectory_bit_for_bit() {
        for (model, nu, t_star) in [
            (ContactModel::Hard, 0.1, 1e-6),
            (ContactModel::Hard, 0.45, 1e-6),
            (ContactModel::Hybrid { substeps: 20 }, 0.1, 1e-6),
            (ContactModel::Hybrid { substeps: 20 }, 0.3, 1e-3),
        ] {
            // `ParticleMinima` has no owner-only invalidation, so hard mode
            // stores every prediction in both (shells as by default).
            let (lazy, touches) = run::<LazyHeap>(model, nu, t_star);
            let (minima, touches_minima) = run::<ParticleMinima>(model, nu, t_star);
            assert!(touches > 1000, "enough touches to matter: {touches}");
            assert_eq!(touches, touches_minima, "{model:?} nu {nu}");
            assert!(lazy == minima, "{model:?} nu {nu}: trajectories differ");
        }
    }

    /// The engine's nearest image is `Boundaries::minimum_image` bit for
    /// bit, on periodic and walled axes, near ±L/2, ±1.5 L and beyond.
    #[test]
    fn nearest_image_is_the_minimum_image() {
        let text = "version = 1\n[box]\nn_particles = 64\nvolume_fraction = 0.1\nboundary = [\"periodic\", \"walls\", \"periodic\"]\n[initial]\nseed = 3";
        let scene = Scene::from_toml_str(text, "image.toml", &[]).unwrap();
        let d = Derived::new(&scene);
        let system = crate::init::initial_state(&scene, &d, "image.toml").unwrap();
        let engine: EventEngine = EventEngine::new(system, ContactModel::Hard).unwrap();
        let l = engine.boundaries.lengths[0];
        let h = 0.5 * l;
        let xs = [
            0.0,
            -0.0,
            0.3 * l,
            h,
            -h,
            h.next_up(),
            (-h).next_down(),
            1.49 * l,
            -1.49 * l,
            1.5 * l,
            -1.5 * l,
            3.7 * l,
            -5.2 * l,
            f64::NAN,
        ];
        for &x in &xs {
            for &y in &xs {
                let v = Vec3::new(x, y, -x);
                let a = engine.nearest_image(v);
                let b = engine.boundaries.minimum_image(v);
                for k in 0..3 {
                    assert_eq!(a[k].to_bits(), b[k].to_bits(), "{v:?} axis {k}");
                }
            }
        }
    }

    /// Pairs inside an interior block skip the minimum image
    /// (`direct_blocks`): the trajectory is the one with the image taken
    /// everywhere, bit for bit (cells, both storages).
    #[test]
    fn direct_blocks_change_nothing() {
        for (nu, earliest_only) in [(0.1, false), (0.3, true)] {
            let text = format!(
                "version = 1\n[box]\nn_particles = 2000\nvolume_fraction = {nu}\n[initial]\nseed = 9"
            );
            let scene = Scene::from_toml_str(&text, "direct.toml", &[]).unwrap();
            let d = Derived::new(&scene);
            let system = crate::init::initial_state(&scene, &d, "direct.toml").unwrap();
            let scheme = HardScheme {
                shell_skin: None,
                earliest_only,
            };
            let bits = |direct: bool| {
                let mut engine: EventEngine =
                    EventEngine::with_scheme(system.clone(), ContactModel::Hard, scheme).unwrap();
                assert!(engine.direct_blocks, "the box has enough cells");
                engine.direct_blocks = direct;
                engine.run_pair_touches(20_000).unwrap();
                let s = engine.snapshot();
                s.positions
                    .iter()
                    .chain(&s.velocities)
                    .flat_map(|v| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>())
                    .collect::<Vec<u64>>()
            };
            assert!(bits(true) == bits(false), "nu {nu}: trajectories differ");
        }
    }
}
