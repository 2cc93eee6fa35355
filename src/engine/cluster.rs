//! Hybrid mode: contact clusters advanced by kick-drift-kick sub-steps
//! (DESIGN.md §3; the choices it leaves open are in `notes/hybrid.md`).
//!
//! A cluster step at time t (the end of a drift):
//! 1. every member moves along its drift line to t;
//! 2. each contact's Hertz force is evaluated at t;
//! 3. contacts whose overlap is back to zero while receding end, at the
//!    exact crossing time inside the last drift;
//! 4. the remaining contacts get their closing half-kick, weighted by the
//!    time since their own last kick (a contact opened mid-drift gets the
//!    trapezoid (0 + F(t))/2 over its part of the drift, so both partners
//!    receive equal and opposite impulses: momentum is exact);
//! 5. the contact graph is split into connected components (walls carry no
//!    coupling, being infinitely massive); a member without contacts
//!    leaves as a free particle with an exact ballistic state;
//! 6. each component chooses its sub-step dt = min over its contacts of
//!    t_c(v_n)/n_sub, limited by a stability guard and a drift guard, gets
//!    its opening half-kick, re-predicts every member's touches inside
//!    [t, t + dt] and schedules its next step at t + dt.
//!
//! Opening and closing kicks of consecutive steps use the same force, so
//! they are applied together (weight (w + dt)/2).

use super::event_loop::{
    Cluster, Contact, ContactModel, ContactRecord, EventEngine, NONE, ParticleState, Partner,
};
use crate::Vec3;
use crate::error::Error;
use crate::event::{Calendar, Event, EventKind, Side};
use crate::hertz::ContactLaw;

/// ω t_c of a binary Hertz contact at its peak (ω² = (3/2) k δ_m^{1/2} / μ),
/// ≈ 4.03: the stability guard dt ≤ GUARD / (n_sub ω_max) equals t_c/n_sub
/// for an isolated pair at its deepest and binds only for clusters stiffer
/// than that (many-body squeezes, a particle pinned against the piston).
pub const STABILITY_GUARD: f64 = 4.03;

/// A member drifts at most this fraction of the grid's drift margin in one
/// sub-step (the rest covers the change of speed at the opening kick) [–].
pub const DRIFT_GUARD: f64 = 0.8;

/// Free neighbours within reach that a quiet cluster may watch (predict
/// against at every drift) instead of giving up being quiet [–].
pub(crate) const MAX_WATCHED: usize = 4;

/// Relative slack [–] on a planned drift's end when it is checked against
/// the watched (`EventEngine::quiet_run`): far above the round-off by which
/// a watched neighbour's stored line can change without a change of line
/// (a few ulps of position at a cell crossing, i.e. ~1e-16 L / v in time).
const WATCH_SLACK: f64 = 1e-6;

/// The watched neighbours collected by the quiet scans of one cluster.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Watch {
    ids: [u32; MAX_WATCHED],
    count: u8,
}

impl Default for Watch {
    fn default() -> Self {
        Self {
            ids: [NONE; MAX_WATCHED],
            count: 0,
        }
    }
}

impl Watch {
    /// Adds `j` (once); false if full.
    fn add(&mut self, j: u32) -> bool {
        let n = usize::from(self.count);
        if self.ids[..n].contains(&j) {
            return true;
        }
        if n == MAX_WATCHED {
            return false;
        }
        self.ids[n] = j;
        self.count += 1;
        true
    }
}

/// Longest wait, in non-quiet steps, between two tries of a cluster to go
/// quiet after failed ones (`EventEngine::predict_cluster`) [–].
pub(crate) const MAX_QUIET_WAIT: u8 = 16;

/// Length of the quiet window of a simple cluster in units of t_c(v_n) [–]:
/// a little longer than the binary contact itself (oblique contacts are
/// shorter than t_c(v_n), see `notes/hybrid.md`).
pub const QUIET_WINDOW: f64 = 1.25;

/// Most members of a cluster of several contacts that may go quiet
/// (`EventEngine::try_quiet_many`; its pair check is quadratic) [–].
pub const MAX_QUIET_MEMBERS: usize = 8;

/// Safety factor on the energy-bound margin of a quiet cluster of several
/// contacts [–]. The energy is read from the half-step (drift) velocities
/// and the overlaps at the kick, which differ from the integrator's
/// conserved quantity by a term first order in dt/t_c (a speed ratio of
/// about 1.3 at 5 sub-steps, harmonic estimate). The review of session 6
/// measured the largest path-to-line deviation at 0.12–0.32 of the
/// (smaller, first-version) margin at 5–50 sub-steps.
const MANY_MARGIN_FACTOR: f64 = 1.25;

/// Work arrays reused by every step (no allocation per step once warm),
/// and the end states of the quiet plans (`plan_ends`, the one part that
/// is state: it must not be emptied while a plan is pending, and
/// `step_cluster` takes the whole struct only from its force pass through
/// its kicks, where no plan is made or finished).
#[derive(Debug, Clone, Default)]
pub(crate) struct Scratch {
    pub neighbours: Vec<u32>,
    /// Hard mode: pair touches found by one prediction (time [s], partner).
    pub touches: Vec<(f64, u32)>,
    /// (member, neighbour) pairs an exact contact checks against the
    /// true paths (`engine::exact`).
    pub candidates: Vec<(u32, u32)>,
    /// The kicks of a stepped contact being tried (`engine::stepped`).
    pub vertices: Vec<super::stepped::Vertex>,
    parent: Vec<u32>,
    local: Vec<u32>,
    force: Vec<Vec3>,
    virial: Vec<f64>,
    stiffness: Vec<f64>,
    has_contact: Vec<bool>,
    group_of_root: Vec<u32>,
    member_group: Vec<u32>,
    contact_group: Vec<u32>,
    dt_group: Vec<f64>,
    omega2: Vec<f64>,
    freed: Vec<u32>,
    /// Emptied clusters kept for their vectors' capacity (at most
    /// [`SPARE_CLUSTERS`]), so that a contact's cluster costs no allocation.
    spare: Vec<Cluster>,
    /// Per cluster slot, the end state of its quiet plan ([`QuietPlan`]),
    /// kept out of `Cluster` so that the cluster, moved in and out of its
    /// slot at every step, stays small.
    plan_ends: Vec<QuietState>,
}

/// Most emptied clusters kept for reuse [–].
const SPARE_CLUSTERS: usize = 64;

/// State of a quiet simple cluster at one of its kicks: everything one of
/// its sub-steps reads and writes (members in the cluster's order).
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct QuietState {
    pos: [Vec3; 2],
    vel: [Vec3; 2],
    time: [f64; 2],
    last_kick: f64,
    kick_force: Vec3,
    kick_virial: f64,
    planned_end: f64,
    peak_overlap: f64,
    next_step: f64,
    /// Pair virial the sub-steps since the state was read added [J s].
    virial: f64,
    /// Momentum the sub-steps gave the contact's wall [kg m/s].
    wall_impulse: f64,
}

/// The time [s] a pair contact's sub-step is 1/n_sub of: its Hertz
/// duration `duration` [s] at normal impact speed `impact_speed` [m/s], at
/// most 2·`sigma`·v_n/|v₁₂|² for relative speed `relative_speed` [m/s]
/// (see [`EventEngine::contact`]).
pub(crate) fn pair_time_scale(
    duration: f64,
    sigma: f64,
    impact_speed: f64,
    relative_speed: f64,
) -> f64 {
    if relative_speed > 0.0 {
        duration.min(2.0 * sigma * impact_speed / (relative_speed * relative_speed))
    } else {
        duration
    }
}

/// Sub-steps of a quiet cluster integrated ahead, without calendar events.
///
/// While a simple cluster is quiet nothing but its watched neighbours can
/// reach its members, so its sub-steps depend on its own state only until
/// one of those touches. At the kick that makes it quiet the engine
/// integrates them ahead, exactly as `step_cluster` would (same operations
/// in the same order), up to the first step that is not *plain*: one at
/// which a member changes cell (its new neighbourhood must be scanned with
/// the state of that instant), the contact ends, the next drift would leave
/// the quiet window, or a watched neighbour may touch a member in the next
/// drift. Only that step, at `target`, goes on
/// the calendar (`Cluster::scheduled`). The engine's own arrays keep the state of the last
/// committed kick; whoever needs a member at a later time (a neighbour's
/// prediction, a scan, a wake-up, the end of a run, a re-basing) first
/// commits the plain steps whose cluster-step events would have been
/// processed before the event being handled (`EventEngine::materialize`),
/// so every observer sees the state the event-by-event run has, bit for bit.
/// What differs is only the order in which the pair's virial and wall
/// impulse are added into the engine's sums (round-off). The state after
/// all plain steps, valid while nothing was committed, is kept in
/// `Scratch::plan_ends`.
#[derive(Debug, Clone, Copy)]
pub(crate) struct QuietPlan {
    /// Plain steps from the planning kick to `target` [–].
    plain: u32,
    /// Plain steps committed so far [–].
    done: u32,
}

/// The position `position_at` gives on the line of a particle at `p` at
/// time `from`: `p` itself at `to` = `from`, else `p + v (to − from)`.
/// Right after `advance` moved it to `to` this is `p`, and the comparison,
/// which is predicted, replaces a multiply and an add in the chain of
/// dependent operations of a quiet sub-step.
#[inline(always)]
fn on_line(p: &Vec3, v: &Vec3, from: f64, to: f64) -> Vec3 {
    if from == to { *p } else { p + v * (to - from) }
}

/// Whether `p` lies in the box `(lo, hi)`, bounds included.
#[inline(always)]
fn inside(p: &Vec3, (lo, hi): &(Vec3, Vec3)) -> bool {
    (0..3).all(|a| p[a] >= lo[a] && p[a] <= hi[a])
}

fn find(parent: &mut [u32], mut x: u32) -> u32 {
    while parent[x as usize] != x {
        let up = parent[parent[x as usize] as usize];
        parent[x as usize] = up;
        x = up;
    }
    x
}

impl<C: Calendar> EventEngine<C> {
    fn substeps(&self) -> f64 {
        match self.model {
            ContactModel::Hybrid { substeps } => f64::from(substeps),
            ContactModel::Hard => 1.0,
        }
    }

    fn law(&self, partner: Partner) -> ContactLaw {
        match partner {
            Partner::Particle(_) => self.constants.pair,
            Partner::Wall(_) => self.constants.wall,
        }
    }

    /// An empty cluster whose drift ends at `next_step`, from the spares.
    fn empty_cluster(&mut self, next_step: f64) -> Cluster {
        match self.scratch.spare.pop() {
            Some(mut c) => {
                let (mut members, mut contacts) = (c.members, c.contacts);
                members.clear();
                contacts.clear();
                c = Cluster::new(next_step);
                c.members = members;
                c.contacts = contacts;
                c
            }
            None => Cluster::new(next_step),
        }
    }

    /// Keeps an emptied cluster's vectors for reuse.
    fn recycle(&mut self, cluster: Cluster) {
        if self.scratch.spare.len() < SPARE_CLUSTERS {
            self.scratch.spare.push(cluster);
        }
    }

    pub(crate) fn new_cluster(&mut self, first: u32, second: Option<u32>) -> u32 {
        let mut cluster = self.empty_cluster(self.now);
        cluster.members.push(first);
        cluster.members.extend(second);
        self.stats.clusters_formed += 1;
        self.install(cluster)
    }

    /// A new contact at `now`. Its sub-step is t_c(v_n)/n_sub, and for a
    /// pair at most the time 2·2R·v_n/|v₁₂|² the straight relative line takes
    /// to cross the touch sphere, over n_sub: a grazing contact (v_n → 0 at
    /// finite |v₁₂|) is then still resolved instead of being crossed in one
    /// drift.
    pub(crate) fn contact(
        &self,
        a: u32,
        partner: Partner,
        impact_speed: f64,
        relative_speed: f64,
        size: usize,
    ) -> Contact {
        let t = self.now;
        let duration = self.law(partner).duration(impact_speed);
        let time_scale = match partner {
            Partner::Particle(_) => {
                pair_time_scale(duration, self.sigma, impact_speed, relative_speed)
            }
            Partner::Wall(_) => duration,
        };
        Contact {
            a,
            partner,
            impact_speed,
            dt: time_scale / self.substeps(),
            opened: t,
            last_kick: t,
            kick_force: Vec3::zeros(),
            kick_virial: 0.0,
            planned_end: t,
            peak_overlap: 0.0,
            largest_cluster: size as u32,
        }
    }

    pub(crate) fn link(&mut self, a: u32, partner: Partner) -> Result<(), Error> {
        match partner {
            Partner::Particle(b) => {
                self.add_link(a, b)?;
                self.add_link(b, a)
            }
            Partner::Wall(w) => self.add_link(a, Self::wall_tag(w)),
        }
    }

    /// A touch at `now` between `i` and `partner` with normal approach speed
    /// `impact_speed` [m/s] and relative speed `relative_speed` [m/s] opens a
    /// contact at exactly zero overlap.
    pub(crate) fn open_contact(
        &mut self,
        i: u32,
        partner: Partner,
        impact_speed: f64,
        relative_speed: f64,
    ) -> Result<(), Error> {
        let t = self.now;
        let ci = self.member_of[i as usize];
        let cj = match partner {
            Partner::Particle(j) => self.member_of[j as usize],
            Partner::Wall(_) => NONE,
        };
        match (partner, ci, cj) {
            // A free particle on a wall, or two free particles: a new cluster, stepped now.
            (Partner::Wall(_), NONE, _) | (Partner::Particle(_), NONE, NONE) => {
                let second = match partner {
                    Partner::Particle(j) => Some(j),
                    Partner::Wall(_) => None,
                };
                let members = [i, second.unwrap_or(i)];
                let members = &members[..1 + usize::from(second.is_some())];
                for &m in members {
                    self.advance(m, t);
                }
                let slot = self.new_cluster(i, second);
                let contact = self.contact(i, partner, impact_speed, relative_speed, members.len());
                for &m in members {
                    self.member_of[m as usize] = slot;
                }
                self.link(i, partner)?;
                if let Some(c) = self.clusters[slot as usize].as_mut() {
                    c.contacts.push(contact);
                }
                self.step_cluster(slot, t)
            }
            // A member touches a free particle: the particle joins on its own
            // line until the drift ends, unless the rest of the drift is longer
            // than the new contact's sub-step or than the joiner may drift
            // without re-binning; then the drift is cut and stepped now.
            (Partner::Particle(j), a, NONE) | (Partner::Particle(j), NONE, a) => {
                let joiner = if ci == NONE { i } else { j };
                self.advance(joiner, t);
                self.member_of[joiner as usize] = a;
                let size = {
                    let c = self.clusters[a as usize].as_mut().expect("live cluster");
                    // A new composition gets a new quiet try.
                    c.quiet_until = f64::NEG_INFINITY;
                    c.quiet_tried = false;
                    c.members.push(joiner);
                    c.members.len()
                };
                let contact = self.contact(i, partner, impact_speed, relative_speed, size);
                let contact_dt = contact.dt;
                self.link(i, partner)?;
                let end = {
                    let c = self.clusters[a as usize].as_mut().expect("live cluster");
                    c.contacts.push(contact);
                    c.next_step
                };
                self.stats.largest_cluster = self.stats.largest_cluster.max(size as u64);
                self.calendar.invalidate(joiner);
                let rest = end - t;
                let drift = self.particles[joiner as usize].vel.norm() * rest;
                if rest > contact_dt || drift > DRIFT_GUARD * self.drift_margin {
                    self.cut(a, t);
                    return self.step_cluster(a, t);
                }
                self.predict_all(joiner, end)
            }
            // Two members of one cluster, or a member and a wall: one more contact.
            (Partner::Wall(_), a, _) => {
                self.add_contact(a, i, partner, impact_speed, relative_speed)
            }
            (Partner::Particle(_), a, b) if a == b => {
                self.add_contact(a, i, partner, impact_speed, relative_speed)
            }
            // Members of two clusters: cut both drifts at t, merge, step now.
            (Partner::Particle(_), a, b) => {
                self.cut(a, t);
                self.cut(b, t);
                let other = self.clusters[b as usize].take().expect("live cluster");
                self.free_slots.push(b);
                for &m in &other.members {
                    self.member_of[m as usize] = a;
                }
                self.stats.cluster_merges += 1;
                {
                    let c = self.clusters[a as usize].as_mut().expect("live cluster");
                    c.quiet_until = f64::NEG_INFINITY;
                    c.quiet_tried = false;
                    c.members.extend_from_slice(&other.members);
                    c.contacts.extend(other.contacts);
                }
                let size = self.clusters[a as usize]
                    .as_ref()
                    .map_or(0, |c| c.members.len());
                let contact = self.contact(i, partner, impact_speed, relative_speed, size);
                self.link(i, partner)?;
                if let Some(c) = self.clusters[a as usize].as_mut() {
                    c.contacts.push(contact);
                }
                self.step_cluster(a, t)
            }
        }
    }

    /// One more contact inside `cluster` (two members, or a member and a
    /// wall). If the rest of the drift is longer than its sub-step, the
    /// drift is cut and the cluster stepped now.
    fn add_contact(
        &mut self,
        cluster: u32,
        i: u32,
        partner: Partner,
        impact_speed: f64,
        relative_speed: f64,
    ) -> Result<(), Error> {
        let size = self.clusters[cluster as usize]
            .as_ref()
            .map_or(0, |c| c.members.len());
        let contact = self.contact(i, partner, impact_speed, relative_speed, size);
        let contact_dt = contact.dt;
        self.link(i, partner)?;
        let end = {
            let c = self.clusters[cluster as usize]
                .as_mut()
                .expect("live cluster");
            c.quiet_until = f64::NEG_INFINITY;
            c.quiet_tried = false;
            c.contacts.push(contact);
            c.next_step
        };
        if end - self.now > contact_dt {
            self.cut(cluster, self.now);
            return self.step_cluster(cluster, self.now);
        }
        Ok(())
    }

    /// Ends the current drift of `cluster` early, at `t`: members move along
    /// their lines to t, and the opening half-kick (which assumed a drift to
    /// `planned_end`) is cut back to the drift actually taken, so the step
    /// is a proper kick-drift-kick step of length t − last_kick.
    fn cut(&mut self, cluster: u32, t: f64) {
        let Some(c) = self.clusters[cluster as usize].take() else {
            return;
        };
        for &m in &c.members {
            self.advance(m, t);
        }
        let inverse_mass = 1.0 / self.constants.mass;
        for contact in &c.contacts {
            let excess = contact.planned_end - t;
            if excess > 0.0 {
                let dv = contact.kick_force * (0.5 * excess * inverse_mass);
                self.particles[contact.a as usize].vel -= dv;
                self.note_speed_of(contact.a);
                match contact.partner {
                    Partner::Particle(b) => {
                        self.particles[b as usize].vel += dv;
                        self.note_speed_of(b);
                        self.virial -= contact.kick_virial * 0.5 * excess;
                    }
                    // The inverse of the wall bookkeeping of `step_cluster`.
                    Partner::Wall(w) => {
                        self.wall_impulse[usize::from(w)] +=
                            self.constants.mass * dv[usize::from(w / 2)];
                    }
                }
            }
        }
        self.clusters[cluster as usize] = Some(c);
    }

    /// One sub-step of `cluster` at local time `t` (see the module docs).
    pub(crate) fn step_cluster(&mut self, cluster: u32, t: f64) -> Result<(), Error> {
        let Some(mut c) = self.clusters[cluster as usize].take() else {
            return Ok(());
        };
        self.stats.substeps += 1;
        // 1. Members to t, into their cells. A quiet member that changed
        // cell looks at its new neighbourhood (as a free particle does at a
        // cell crossing) and wakes the cluster if anything is within reach.
        let quiet = t < c.quiet_until;
        for index in 0..c.members.len() {
            let m = c.members[index];
            self.advance(m, t);
            let before = self.grid.cell_of[m as usize];
            self.rebin(m);
            if quiet && self.grid.cell_of[m as usize] != before {
                let own_wall = c.contacts.first().and_then(|k| match k.partner {
                    Partner::Wall(w) => Some(usize::from(w)),
                    Partner::Particle(_) => None,
                });
                if self.quiet_scan(m, cluster, t, c.quiet_until, c.margin, own_wall, None)? {
                    // Tried again when this step's predictions are made
                    // (`predict_cluster`), where the new neighbourhood may
                    // be watched (as after a wake).
                    c.quiet_until = f64::NEG_INFINITY;
                    c.quiet_tried = false;
                }
            }
        }
        // The slot is free for the rest of the step (reinstalled below) only
        // now: waking a neighbour in step 1 may demote an exact contact,
        // which installs a cluster of its own (review, session 5).
        self.free_slots.push(cluster);
        // 2-3. Forces at t; contacts back at zero overlap while receding end.
        let mut scratch = std::mem::take(&mut self.scratch);
        scratch.force.clear();
        scratch.virial.clear();
        scratch.stiffness.clear();
        let mut k = 0;
        while k < c.contacts.len() {
            let contact = &c.contacts[k];
            let (overlap, normal, distance) = self.overlap(contact, t);
            let law = self.law(contact.partner);
            let partner = contact.partner;
            let velocity_a = self.particles[contact.a as usize].vel;
            // Separation rate along the normal (negative while approaching).
            let rate = match contact.partner {
                Partner::Particle(b) => (self.particles[b as usize].vel - velocity_a).dot(&normal),
                Partner::Wall(w) => (self.wall_velocity(w) - velocity_a).dot(&normal),
            };
            // A contact opened at this very instant (δ = 0 by construction)
            // cannot end before its first drift: the velocities it sees may
            // have just been changed by a cut, and ending it here would let
            // the same touch be found again at the same instant, forever.
            if overlap <= 0.0 && rate >= 0.0 && contact.opened < t {
                let contact = c.contacts.swap_remove(k);
                self.end_contact(&contact, distance, rate, t);
                // Its two members are no longer linked: a quiet window
                // certified them as a contact, not as a pair kept apart
                // (review, session 6), so the cluster tries again.
                c.quiet_until = f64::NEG_INFINITY;
                c.quiet_tried = false;
                continue;
            }
            let force = law.force(overlap);
            let peak = &mut c.contacts[k].peak_overlap;
            *peak = peak.max(overlap);
            scratch.force.push(-normal * force);
            scratch.virial.push(match partner {
                Partner::Particle(_) => force * distance,
                Partner::Wall(_) => 0.0,
            });
            scratch.stiffness.push(law.local_stiffness(overlap));
            k += 1;
        }
        // 5. Connected components of the remaining contact graph.
        let members = c.members.len();
        if scratch.local.len() < self.len() {
            scratch.local.resize(self.len(), NONE);
        }
        scratch.parent.clear();
        scratch.has_contact.clear();
        scratch.has_contact.resize(members, false);
        for (index, &m) in c.members.iter().enumerate() {
            scratch.local[m as usize] = index as u32;
            scratch.parent.push(index as u32);
        }
        for contact in &c.contacts {
            let la = scratch.local[contact.a as usize];
            scratch.has_contact[la as usize] = true;
            if let Partner::Particle(b) = contact.partner {
                let lb = scratch.local[b as usize];
                scratch.has_contact[lb as usize] = true;
                let (ra, rb) = (find(&mut scratch.parent, la), find(&mut scratch.parent, lb));
                if ra != rb {
                    scratch.parent[ra.max(rb) as usize] = ra.min(rb);
                }
            }
        }
        // Group index of every member (NONE: freed), groups in order of
        // their first member, so the result never depends on anything but
        // the cluster's own order.
        scratch.group_of_root.clear();
        scratch.group_of_root.resize(members, NONE);
        scratch.member_group.clear();
        let mut groups = 0usize;
        for index in 0..members {
            if !scratch.has_contact[index] {
                scratch.member_group.push(NONE);
                continue;
            }
            let root = find(&mut scratch.parent, index as u32) as usize;
            if scratch.group_of_root[root] == NONE {
                scratch.group_of_root[root] = groups as u32;
                groups += 1;
            }
            scratch.member_group.push(scratch.group_of_root[root]);
        }
        scratch.contact_group.clear();
        for contact in &c.contacts {
            let la = scratch.local[contact.a as usize] as usize;
            scratch.contact_group.push(scratch.member_group[la]);
        }
        // 6. Sub-step of each group: min t_c(v_n)/n, stability and drift guards.
        let n_sub = self.substeps();
        let mass = self.constants.mass;
        scratch.dt_group.clear();
        scratch.dt_group.resize(groups, f64::INFINITY);
        scratch.omega2.clear();
        scratch.omega2.resize(members, 0.0);
        for (index, contact) in c.contacts.iter().enumerate() {
            let g = scratch.contact_group[index] as usize;
            scratch.dt_group[g] = scratch.dt_group[g].min(contact.dt);
            let la = scratch.local[contact.a as usize] as usize;
            match contact.partner {
                Partner::Particle(b) => {
                    let lb = scratch.local[b as usize] as usize;
                    scratch.omega2[la] += 2.0 * scratch.stiffness[index] / mass;
                    scratch.omega2[lb] += 2.0 * scratch.stiffness[index] / mass;
                }
                Partner::Wall(_) => scratch.omega2[la] += scratch.stiffness[index] / mass,
            }
        }
        for (index, &m) in c.members.iter().enumerate() {
            let g = scratch.member_group[index];
            if g == NONE {
                continue;
            }
            let g = g as usize;
            if scratch.omega2[index] > 0.0 {
                scratch.dt_group[g] = scratch.dt_group[g]
                    .min(STABILITY_GUARD / (n_sub * scratch.omega2[index].sqrt()));
            }
            // Pre-kick speed; the factor leaves room for the opening kick.
            let speed = self.particles[m as usize].vel.norm();
            if speed > 0.0 {
                scratch.dt_group[g] =
                    scratch.dt_group[g].min(DRIFT_GUARD * self.drift_margin / speed);
            }
        }
        // Kicks: closing (weight t − last_kick) and opening (weight dt) together.
        for (index, contact) in c.contacts.iter_mut().enumerate() {
            let dt = scratch.dt_group[scratch.contact_group[index] as usize];
            let weight = 0.5 * ((t - contact.last_kick) + dt);
            let dv = scratch.force[index] * (weight / mass);
            self.particles[contact.a as usize].vel += dv;
            self.note_speed_of(contact.a);
            match contact.partner {
                Partner::Particle(b) => {
                    self.particles[b as usize].vel -= dv;
                    self.note_speed_of(b);
                    self.virial += scratch.virial[index] * weight;
                }
                Partner::Wall(w) => {
                    self.wall_impulse[usize::from(w)] -= mass * dv[usize::from(w / 2)];
                }
            }
            contact.last_kick = t;
            contact.kick_force = scratch.force[index];
            contact.kick_virial = scratch.virial[index];
            contact.planned_end = t + dt;
        }
        let freed_any = scratch.member_group.contains(&NONE);
        self.scratch = scratch;
        // Install the groups. Common case: one group, nobody freed, so the
        // cluster keeps its slot and its vectors.
        if groups == 1 && !freed_any {
            c.next_step = t + self.scratch.dt_group[0];
            let size = c.members.len() as u32;
            for contact in &mut c.contacts {
                contact.largest_cluster = contact.largest_cluster.max(size);
            }
            self.stats.largest_cluster = self.stats.largest_cluster.max(u64::from(size));
            let slot = self.free_slots.pop().expect("slot freed above");
            self.clusters[slot as usize] = Some(c);
            return self.predict_cluster(slot, t);
        }
        let mut split: Vec<Cluster> = Vec::with_capacity(groups);
        for g in 0..groups {
            let next_step = t + self.scratch.dt_group[g];
            let cluster = self.empty_cluster(next_step);
            split.push(cluster);
        }
        let mut freed = std::mem::take(&mut self.scratch.freed);
        freed.clear();
        for (index, &m) in c.members.iter().enumerate() {
            match self.scratch.member_group[index] {
                NONE => freed.push(m),
                g => split[g as usize].members.push(m),
            }
        }
        for (index, contact) in c.contacts.drain(..).enumerate() {
            split[self.scratch.contact_group[index] as usize]
                .contacts
                .push(contact);
        }
        let mut installed: Vec<u32> = Vec::with_capacity(groups);
        for (g, mut group) in split.into_iter().enumerate() {
            let size = group.members.len() as u32;
            for contact in &mut group.contacts {
                contact.largest_cluster = contact.largest_cluster.max(size);
            }
            self.stats.largest_cluster = self.stats.largest_cluster.max(u64::from(size));
            let slot = if g == 0 {
                let slot = self.free_slots.pop().expect("slot freed above");
                self.clusters[slot as usize] = Some(std::mem::take(&mut group));
                slot
            } else {
                self.stats.clusters_formed += 1;
                self.install(group)
            };
            let cluster = self.clusters[slot as usize].as_ref().expect("installed");
            for &m in &cluster.members {
                self.member_of[m as usize] = slot;
            }
            installed.push(slot);
        }
        for &m in &freed {
            self.member_of[m as usize] = NONE;
        }
        self.recycle(c);
        // Every group's drift is set before anyone predicts against it.
        for &slot in &installed {
            self.predict_cluster(slot, t)?;
        }
        let mut result = Ok(());
        for &m in &freed {
            self.calendar.invalidate(m);
            result = self.predict_all(m, f64::INFINITY);
            if result.is_err() {
                break;
            }
        }
        self.scratch.freed = freed;
        result
    }

    fn install(&mut self, cluster: Cluster) -> u32 {
        if let Some(slot) = self.free_slots.pop() {
            self.clusters[slot as usize] = Some(cluster);
            slot
        } else {
            self.clusters.push(Some(cluster));
            (self.clusters.len() - 1) as u32
        }
    }

    /// Schedules the next step of `slot` and its members' predictions inside
    /// the coming drift, unless the cluster is quiet (an isolated pair, a
    /// single particle on a wall, or a cluster of several contacts, that no
    /// third body can reach for a while: see [`Self::try_quiet`]).
    pub(crate) fn predict_cluster(&mut self, slot: u32, t: f64) -> Result<(), Error> {
        let (end, quiet, tried) = {
            let cluster = self.clusters[slot as usize].as_mut().expect("installed");
            // Quiet only if the whole coming drift lies inside the window:
            // the guarantee says nothing about what follows it. A window
            // that ran out may be tried again at once; after a failed try
            // the cluster waits a number of steps that doubles with every
            // failure in a row (what blocked it, often a neighbour's own
            // contact, may be gone by then; a try costs about what one
            // non-quiet step's predictions cost).
            let quiet = cluster.next_step <= cluster.quiet_until;
            let expired = !quiet && cluster.quiet_until > f64::NEG_INFINITY;
            let mut tried = cluster.quiet_tried && !expired;
            if tried && !quiet {
                cluster.quiet_wait = cluster.quiet_wait.saturating_sub(1);
                tried = cluster.quiet_wait > 0;
            }
            (cluster.next_step, quiet, tried)
        };
        // The members' lines changed at this kick: every event predicted on
        // the old lines (by them or against them) is stale, quiet or not.
        let members = std::mem::take(
            &mut self.clusters[slot as usize]
                .as_mut()
                .expect("installed")
                .members,
        );
        for &m in &members {
            self.calendar.invalidate(m);
        }
        self.clusters[slot as usize]
            .as_mut()
            .expect("installed")
            .members = members;
        // Quiet: nothing but the watched neighbours (if any) can reach the
        // members before the window ends.
        let mut watch = None;
        let quiet = quiet || (!tried && self.try_quiet(slot, t)?);
        if !quiet && !tried {
            self.stats.quiet_failed += u64::from(self.quiet_pairs);
            let c = self.clusters[slot as usize].as_mut().expect("installed");
            c.quiet_wait = c.quiet_backoff;
            c.quiet_backoff = c.quiet_backoff.saturating_mul(2).min(MAX_QUIET_WAIT);
        }
        if quiet {
            self.stats.quiet_steps += 1;
            let c = self.clusters[slot as usize].as_ref().expect("installed");
            // With no watched neighbour touching a member in the coming
            // drift (all still free, so that `predict_pair` would push
            // nothing else), nothing is predicted now and the sub-steps
            // after it are integrated ahead, each drift checked against the
            // watched the same way; the first drift with such a touch is
            // stepped as an event and predicts it.
            let (ids, count) = (c.watch, usize::from(c.watched));
            if count == 0 || !self.watched_touch(&c.members, &ids[..count], end) {
                let target = self.plan_quiet(slot, &ids[..count]);
                return self.schedule(slot, target);
            }
            // A step at a time, predicting against the watched alone.
            watch = Some((ids, count));
        }
        self.schedule(slot, end)?;
        let members = std::mem::take(
            &mut self.clusters[slot as usize]
                .as_mut()
                .expect("installed")
                .members,
        );
        let mut result = Ok(());
        'members: for &m in &members {
            match &watch {
                None => result = self.predict_all(m, end),
                Some((ids, count)) => {
                    for &k in &ids[..*count] {
                        result = self.predict_pair(m, k, end);
                        if result.is_err() {
                            break;
                        }
                    }
                }
            }
            if result.is_err() {
                break 'members;
            }
        }
        self.clusters[slot as usize]
            .as_mut()
            .expect("installed")
            .members = members;
        result
    }

    /// Tries to make a fresh simple cluster quiet: with v_n its impact
    /// speed, every member stays within `margin` = k v_n W of its current
    /// line over the window W = [`QUIET_WINDOW`] t_c(v_n) (a member's
    /// velocity changes by at most v_n in a pair contact, k = 1, and by at
    /// most 2 v_n on a wall, k = 2). If no neighbour line comes within
    /// 2R + margin (+ the neighbour's own margin if it is quiet) and no wall
    /// within R + margin during W, nothing can touch the members before the
    /// window ends, and per-drift predictions are skipped. Whoever changes
    /// its line later re-predicts against the members with the margin
    /// ([`Self::predict_pair`]) and wakes the cluster up if needed.
    fn try_quiet(&mut self, slot: u32, t: f64) -> Result<bool, Error> {
        if !self.quiet_pairs {
            return Ok(false);
        }
        let (simple, contact) = {
            let cluster = self.clusters[slot as usize].as_mut().expect("installed");
            cluster.quiet_tried = true;
            cluster.quiet_until = f64::NEG_INFINITY;
            let simple = cluster.contacts.len() == 1
                && match cluster.contacts[0].partner {
                    Partner::Particle(_) => cluster.members.len() == 2,
                    Partner::Wall(_) => cluster.members.len() == 1,
                };
            (simple, cluster.contacts.first().cloned())
        };
        let Some(contact) = contact else {
            return Ok(false);
        };
        if !simple {
            return self.try_quiet_many(slot, t);
        }
        let law = self.law(contact.partner);
        let until = contact.opened + QUIET_WINDOW * law.duration(contact.impact_speed);
        let factor = match contact.partner {
            Partner::Particle(_) => 1.0,
            Partner::Wall(_) => 2.0,
        };
        // The velocity change still to come is bounded by the contact's
        // normal energy *now*, not by its impact speed: a pair (or a
        // particle on a wall) left over by a split may hold a contact opened
        // slowly and then compressed by bodies that have since left, and
        // rebounds much faster than v_n (the margin was then too small and
        // a third body's touch went unpredicted: tests/issue_missed_touch.rs).
        let speed = contact
            .impact_speed
            .max(self.normal_energy_speed(&contact, t));
        let margin = 1.05 * factor * speed * (until - t) + 1e-9 * self.sigma;
        let drift_end = self.clusters[slot as usize]
            .as_ref()
            .expect("installed")
            .next_step;
        if drift_end > until || until.is_nan() || margin > self.drift_margin {
            return Ok(false);
        }
        let own_wall = match contact.partner {
            Partner::Wall(w) => Some(usize::from(w)),
            Partner::Particle(_) => None,
        };
        // A simple cluster has at most two members: no allocation.
        let (members, count) = {
            let m = &self.clusters[slot as usize]
                .as_ref()
                .expect("installed")
                .members;
            ([m[0], m.get(1).copied().unwrap_or(m[0])], m.len())
        };
        self.open_quiet(slot, t, &members[..count], (until, margin), own_wall)
    }

    /// Scans the neighbourhood of every member of `slot` (state at `t`)
    /// for the quiet window (`until` [s], `margin` [m]) with a shared watch
    /// list, and opens the window if nothing else can reach them.
    fn open_quiet(
        &mut self,
        slot: u32,
        t: f64,
        members: &[u32],
        (until, margin): (f64, f64),
        own_wall: Option<usize>,
    ) -> Result<bool, Error> {
        let mut watch = Watch::default();
        for &m in members {
            if self.quiet_scan(m, slot, t, until, margin, own_wall, Some(&mut watch))? {
                return Ok(false);
            }
        }
        // The members' true velocities stay within margin / (until − t) of
        // their current ones for the whole window, planned steps included.
        let deviation = margin / (until - t);
        for &m in members {
            let v = &self.particles[m as usize].vel;
            self.note_speed(v.norm() + deviation);
        }
        let cluster = self.clusters[slot as usize].as_mut().expect("installed");
        cluster.quiet_until = until;
        cluster.quiet_backoff = 1;
        cluster.margin = margin;
        cluster.watch = watch.ids;
        cluster.watched = watch.count;
        self.stats.quiet_clusters += 1;
        Ok(true)
    }

    /// [`Self::try_quiet`] for a cluster of more than one contact, all
    /// between particles (up to [`MAX_QUIET_MEMBERS`] members). While
    /// nothing outside touches them, the members' centre-of-mass velocity V
    /// is constant and their internal energy E (kinetic energy relative to
    /// V plus the elastic energy of the contacts) is conserved, so no
    /// member's velocity differs from V by more than √(2E/m), nor from any
    /// of its own drift velocities by more than 2√(2E/m). Over the window W
    /// (from now, [`QUIET_WINDOW`] times the shortest contact duration) a
    /// member then strays at most 2√(2E/m) W from any of its lines: the
    /// margin, with a factor for the integrator's energy error. Members
    /// not in contact with each other must stay apart by 2R + two margins
    /// over W (their touch would not be predicted), neighbours and walls
    /// are scanned as for a pair. At the end of the window the cluster may
    /// try again.
    fn try_quiet_many(&mut self, slot: u32, t: f64) -> Result<bool, Error> {
        // The energy below is read from half-step velocities, off by a term
        // first order in dt/t_c: below the scenes' floor of sub-steps the
        // factor on the margin would not cover it.
        let coarse = match self.model {
            ContactModel::Hybrid { substeps } => substeps < crate::scene::MIN_SUBSTEPS,
            ContactModel::Hard => true,
        };
        if coarse {
            return Ok(false);
        }
        let c = self.clusters[slot as usize].as_ref().expect("installed");
        if c.members.len() > MAX_QUIET_MEMBERS
            || c.contacts
                .iter()
                .any(|k| matches!(k.partner, Partner::Wall(_)))
        {
            return Ok(false);
        }
        let mut ids = [NONE; MAX_QUIET_MEMBERS];
        ids[..c.members.len()].copy_from_slice(&c.members);
        let members = &ids[..c.members.len()];
        let mass = self.constants.mass;
        let centre = members.iter().fold(Vec3::zeros(), |sum, &m| {
            sum + self.particles[m as usize].vel
        }) / members.len() as f64;
        let mut energy = 0.0;
        for &m in members {
            let u = (self.particles[m as usize].vel - centre).norm();
            energy += 0.5 * mass * u * u;
        }
        let mut shortest = f64::INFINITY;
        for contact in &c.contacts {
            let law = self.law(contact.partner);
            let (overlap, _, _) = self.overlap(contact, t);
            energy += law.energy(overlap.max(0.0));
            shortest = shortest.min(law.duration(contact.impact_speed));
        }
        let until = t + QUIET_WINDOW * shortest;
        // Every member's velocity stays within √(2E/m) of V, so it differs
        // from any of its drift lines during the window (not only the
        // current one: others compare against the line a member has at its
        // own time) by at most twice that.
        let speed = 2.0 * (2.0 * energy / mass).sqrt();
        let margin = MANY_MARGIN_FACTOR * speed * (until - t) + 1e-9 * self.sigma;
        let drift_end = c.next_step;
        // (NaN-proof: every comparison with a NaN fails.)
        if !(drift_end <= until && margin <= self.drift_margin) {
            return Ok(false);
        }
        // Members not in contact: apart for the whole window.
        let reach = self.sigma + 2.0 * margin;
        for (k, &a) in members.iter().enumerate() {
            for &b in &members[k + 1..] {
                if self.linked(a, b) {
                    continue;
                }
                let d = self
                    .boundaries
                    .minimum_image(self.particles[b as usize].pos - self.particles[a as usize].pos);
                let v = self.particles[b as usize].vel - self.particles[a as usize].vel;
                let mut near = false;
                self.for_each_image(&d, |d| {
                    near |= super::event_loop::reach_time(d, &v, reach)
                        .is_some_and(|delay| t + delay <= until);
                });
                if near {
                    return Ok(false);
                }
            }
        }
        let opened = self.open_quiet(slot, t, members, (until, margin), None)?;
        self.stats.quiet_many += u64::from(opened);
        Ok(opened)
    }

    /// Normal speed [m/s] of contact `c` at `t` once all of its elastic
    /// energy is released, sqrt(w² + 2 U(δ)/μ) (w the normal relative
    /// speed, U the Hertz energy, μ the law's reduced mass): with no third
    /// body, energy conservation keeps the normal relative speed below it for
    /// the rest of the contact. For a contact that has been isolated since
    /// its touch it equals the impact speed.
    fn normal_energy_speed(&self, c: &Contact, t: f64) -> f64 {
        let (overlap, normal, _) = self.overlap(c, t);
        let partner_velocity = match c.partner {
            Partner::Particle(b) => self.particles[b as usize].vel,
            Partner::Wall(w) => self.wall_velocity(w),
        };
        let w = (partner_velocity - self.particles[c.a as usize].vel).dot(&normal);
        let law = self.law(c.partner);
        (w * w + 2.0 * law.energy(overlap) / law.reduced_mass).sqrt()
    }

    /// Whether anything can come within reach of quiet member `m` (state
    /// at `t`) before `until`: a neighbour line within 2R + `margin` (+ its
    /// own margin if quiet; such a neighbour is woken), or a wall other than
    /// `own_wall` within R + `margin`. With `watch`, free neighbours within
    /// reach (no cluster, no exact contact) are added to it instead, up to
    /// [`MAX_WATCHED`], and do not count.
    #[allow(clippy::too_many_arguments)]
    fn quiet_scan(
        &mut self,
        m: u32,
        slot: u32,
        t: f64,
        until: f64,
        margin: f64,
        own_wall: Option<usize>,
        mut watch: Option<&mut Watch>,
    ) -> Result<bool, Error> {
        let mut found = std::mem::take(&mut self.scratch.neighbours);
        found.clear();
        let cell = self.grid.cell_of[m as usize];
        self.grid.for_each_in_block(cell, |j| found.push(j));
        let rm = self.particles[m as usize].pos;
        let vm = self.particles[m as usize].vel;
        let mut candidate = false;
        let mut woken = Ok(());
        for &j in &found {
            let cj = self.member_of[j as usize];
            if cj == slot {
                continue;
            }
            // A neighbour integrated ahead is brought to its state at t.
            if cj != NONE {
                if let Err(e) = self.materialize(cj) {
                    self.scratch.neighbours = found;
                    return Err(e);
                }
            }
            let (extra, window_end) = self
                .window_margin(j)
                .unwrap_or_else(|| self.quiet_margin(j));
            let rj = self.position_at(j, t);
            let d = self.boundaries.minimum_image(rj - rm);
            let v = self.particles[j as usize].vel - vm;
            let reach = self.sigma + margin + extra;
            let limit = until.min(self.line_end(j).max(window_end));
            let mut near = false;
            self.for_each_image(&d, |d| {
                near |= super::event_loop::reach_time(d, &v, reach)
                    .is_some_and(|delay| t + delay <= limit);
            });
            if near {
                let free = cj == NONE && self.window_of[j as usize] == NONE;
                if let Some(w) = watch.as_deref_mut() {
                    if free && w.add(j) {
                        continue;
                    }
                }
                candidate = true;
                woken = self.wake(j);
                break;
            }
        }
        self.scratch.neighbours = found;
        if candidate {
            return woken.map(|()| true);
        }
        let radius = self.constants.radius + margin;
        for axis in 0..3 {
            if self.boundaries.periodic[axis] {
                continue;
            }
            // As for pairs (`reach_time`): a line already within reach of a
            // wall can meet it on the true path even while receding, so
            // such a wall is a candidate at once (the touch predictions
            // below see approaching lines only). Without this a quiet pair
            // near a wall was kicked into it unpredicted (found by the
            // wall-touch distance check, tests/hybrid_quiet.rs).
            let gaps = [
                rm[axis] - self.lower_wall(axis, t),
                self.boundaries.upper_wall(axis) - rm[axis],
            ];
            for (side, gap) in gaps.into_iter().enumerate() {
                if own_wall != Some(2 * axis + side) && gap <= radius {
                    return Ok(true);
                }
            }
            let u = self.boundaries.lower_wall_speed(axis);
            let lower = crate::event::predict::piston_touch_time(
                rm[axis],
                vm[axis],
                self.lower_wall(axis, t),
                u,
                Side::High,
                radius,
            );
            let upper = crate::event::predict::wall_touch_time(
                rm[axis],
                vm[axis],
                self.boundaries.upper_wall(axis),
                Side::Low,
                radius,
            );
            for (wall, delay) in [(2 * axis, lower), (2 * axis + 1, upper)] {
                if own_wall != Some(wall) && delay.is_some_and(|d| t + d <= until) {
                    return Ok(true);
                }
            }
        }
        Ok(false)
    }

    /// Pushes the cluster-step event of `slot` at `time` and makes it the
    /// cluster's current one.
    pub(crate) fn schedule(&mut self, slot: u32, time: f64) -> Result<(), Error> {
        if let Some(c) = self.clusters[slot as usize].as_mut() {
            c.scheduled = time;
        }
        self.push(Event::system(
            time,
            EventKind::ClusterStep { cluster: slot },
        ))
    }

    /// Whether a neighbour in `watched` may touch a member of `members`
    /// (states at the engine's clock) before `end` [s], or is no longer
    /// free (its predictions are then more than a touch time): true if
    /// [`Self::predict_pair`] of a member against it could push anything.
    fn watched_touch(&self, members: &[u32], watched: &[u32], end: f64) -> bool {
        let t = self.now;
        watched.iter().any(|&k| {
            let uk = k as usize;
            self.member_of[uk] != NONE
                || self.window_of[uk] != NONE
                || members.iter().any(|&m| {
                    self.window_of[m as usize] != NONE
                        || t + self.free_delay_at::<true>(&self.particles[m as usize], k, t) <= end
                })
        })
    }

    /// Integrates quiet cluster `slot` ahead from its current kick
    /// ([`QuietPlan`]), each planned drift checked against the free
    /// neighbours `watched`, and returns the time of the step that must be
    /// an event.
    fn plan_quiet(&mut self, slot: u32, watched: &[u32]) -> f64 {
        // With the re-basing checked after every event, the plan must stay
        // short of the count at which it would fall.
        let budget = if !self.quiet_plans {
            0
        } else if self.exact_rebase {
            self.rebase_threshold()
                .saturating_sub(self.events_since_rebase + self.lazy_pending + 1)
        } else {
            u64::MAX
        };
        let Some(c) = self.clusters[slot as usize].as_ref() else {
            return f64::NAN;
        };
        let mut state = self.quiet_state(c);
        let mut plain = 0;
        if c.contacts.len() == 1 && c.members.len() <= 2 {
            let most = u32::try_from(budget).unwrap_or(u32::MAX);
            plain = self.quiet_run(c, &mut state, most, None, watched).0;
        }
        let c = self.clusters[slot as usize].as_mut().expect("checked");
        if plain > 0 {
            c.plan = Some(QuietPlan { plain, done: 0 });
            let ends = &mut self.scratch.plan_ends;
            if ends.len() <= slot as usize {
                ends.resize(slot as usize + 1, QuietState::default());
            }
            ends[slot as usize] = state;
            self.lazy_pending += u64::from(plain);
            state.next_step
        } else {
            c.next_step
        }
    }

    /// Per member, a box inside its cell (shrunk by 1e-9 of the width) in
    /// which `wrap` is the identity and `coords_of` gives that cell for
    /// sure, so that a quiet sub-step checks the cell by comparisons alone.
    fn safe_boxes(&self, c: &Cluster) -> [(Vec3, Vec3); 2] {
        std::array::from_fn(|k| {
            let m = c.members.get(k).copied().unwrap_or(c.members[0]);
            let (lo, hi) = self.grid.bounds(self.grid.cell_of[m as usize]);
            let shrink = Vec3::from_fn(|a, _| 1e-9 * self.grid.width[a]);
            (lo + shrink, hi - shrink)
        })
    }

    /// The state of simple cluster `c` at its last kick, from the engine's arrays.
    fn quiet_state(&self, c: &Cluster) -> QuietState {
        let contact = &c.contacts[0];
        let m0 = c.members[0] as usize;
        let m1 = c.members.get(1).map_or(m0, |&m| m as usize);
        QuietState {
            pos: [self.particles[m0].pos, self.particles[m1].pos],
            vel: [self.particles[m0].vel, self.particles[m1].vel],
            time: [self.particles[m0].time, self.particles[m1].time],
            last_kick: contact.last_kick,
            kick_force: contact.kick_force,
            kick_virial: contact.kick_virial,
            planned_end: contact.planned_end,
            peak_overlap: contact.peak_overlap,
            next_step: c.next_step,
            virial: 0.0,
            wall_impulse: 0.0,
        }
    }

    /// Plain sub-steps of quiet simple cluster `c` (one contact; two
    /// members, or one on a wall) from state `s`, in place: at most `most`
    /// of them, and, given a horizon (slot, event), only those whose
    /// cluster-step events sort before it. Each is computed with the very
    /// operations of [`Self::step_cluster`] and [`Self::predict_cluster`]
    /// in their order, so the bits are the same. Returns the number of steps
    /// taken and whether the run stopped at a step that is not plain
    /// ([`QuietPlan`]); `s` is then the state before that step.
    ///
    /// Written for the machine (this loop is most of a quiet contact's
    /// cost): the state lives in locals, what a sub-step reads but never
    /// changes (law, guards' thresholds, cells) is computed once, and a
    /// guard is evaluated only when it can bind.
    fn quiet_run(
        &self,
        c: &Cluster,
        s: &mut QuietState,
        most: u32,
        horizon: Option<(u32, Event)>,
        watched: &[u32],
    ) -> (u32, bool) {
        let contact = &c.contacts[0];
        let n = c.members.len();
        let boxes = self.safe_boxes(c);
        let cells: [u32; 2] =
            std::array::from_fn(|k| self.grid.cell_of[c.members[k.min(n - 1)] as usize]);
        let la = usize::from(c.members[0] != contact.a);
        let law = self.law(contact.partner);
        let stiffness_15 = 1.5 * law.stiffness;
        let (sigma, radius, mass) = (self.sigma, self.constants.radius, self.constants.mass);
        let (opened, quiet_until) = (contact.opened, c.quiet_until);
        let wall_velocity = match contact.partner {
            Partner::Wall(w) => self.wall_velocity(w),
            Partner::Particle(_) => Vec3::zeros(),
        };
        // Guards (`step_cluster`): dt = min(dt_contact, 4.03/(n_sub ω),
        // drift/|v|). A guard larger than dt by far more than round-off
        // cannot change the minimum, so it is not evaluated. Since the
        // rounded products below grow with dt, a guard that cannot bind
        // at dt_contact cannot bind at any smaller dt either.
        let n_sub = self.substeps();
        let drift = DRIFT_GUARD * self.drift_margin;
        const SURE: f64 = 1.0 - 1e-9;
        let guard2 = SURE * (STABILITY_GUARD * STABILITY_GUARD) * mass;
        let drift2 = SURE * (drift * drift);
        let dt_contact = f64::INFINITY.min(contact.dt);
        let stiff_dt = n_sub * dt_contact;
        let stiff_dt2 = stiff_dt * stiff_dt;
        let dt_contact2 = dt_contact * dt_contact;
        let guarded = |omega2_mass: f64, vel: &[Vec3; 2]| -> f64 {
            let mut dt = dt_contact;
            for v in &vel[..n] {
                let stiff_dt = n_sub * dt;
                if omega2_mass > 0.0 && omega2_mass * (stiff_dt * stiff_dt) >= guard2 {
                    // `step_cluster` sums into zero: 0 + x = x for x > 0.
                    let o = omega2_mass / mass;
                    if o > 0.0 {
                        dt = dt.min(STABILITY_GUARD / (n_sub * o.sqrt()));
                    }
                }
                let speed2 = v.norm_squared();
                if speed2 > 0.0 && speed2 * (dt * dt) >= drift2 {
                    dt = dt.min(drift / speed2.sqrt());
                }
            }
            dt
        };

        // Member `a` of the contact and its partner `b` (for a wall, `b`
        // is `a` again and never used), kept apart so that the loop's state
        // stays in registers.
        let pair = n == 2;
        let lb = if pair { 1 - la } else { la };
        let (box_a, box_b) = (boxes[la], boxes[lb]);
        let (cell_a, cell_b) = (cells[la], cells[lb]);
        let (mut pos_a, mut vel_a, mut time_a) = (s.pos[la], s.vel[la], s.time[la]);
        let (mut pos_b, mut vel_b, mut time_b) = (s.pos[lb], s.vel[lb], s.time[lb]);
        let QuietState {
            mut last_kick,
            mut kick_force,
            mut kick_virial,
            mut planned_end,
            mut peak_overlap,
            mut next_step,
            mut virial,
            mut wall_impulse,
            ..
        } = *s;
        // 1. A member to t (`advance`, `rebin`); false if it changes cell.
        let advance = |p: &mut Vec3, v: &Vec3, time: f64, t: f64, bounds: &(Vec3, Vec3), cell| {
            *p += v * (t - time);
            inside(p, bounds) || self.stays_in_cell(p, cell)
        };
        let mut steps = 0;
        let not_plain = loop {
            if steps == most
                || horizon.is_some_and(|(slot, h)| Self::step_event(slot, next_step) >= h)
            {
                break false;
            }
            let t = next_step;
            let (mut p_a, mut p_b) = (pos_a, pos_b);
            let same_a = advance(&mut p_a, &vel_a, time_a, t, &box_a, cell_a);
            let same_b = !pair || advance(&mut p_b, &vel_b, time_b, t, &box_b, cell_b);
            if !(same_a && same_b) {
                break true;
            }
            // 2-3. Force at t (`overlap`); a contact back at zero while receding ends.
            let ra = on_line(&p_a, &vel_a, t, t);
            let (overlap, normal, distance, rate) = match contact.partner {
                Partner::Particle(_) => {
                    let rb = on_line(&p_b, &vel_b, t, t);
                    let d = self.boundaries.minimum_image(rb - ra);
                    let r = d.norm();
                    let normal = d / r;
                    let rate = (vel_b - vel_a).dot(&normal);
                    (sigma - r, normal, r, rate)
                }
                Partner::Wall(w) => {
                    let (normal, h) = self.wall_gap(w, &ra, t);
                    let rate = (wall_velocity - vel_a).dot(&normal);
                    (radius - h, normal, h, rate)
                }
            };
            if overlap <= 0.0 && rate >= 0.0 && opened < t {
                break true;
            }
            // `ContactLaw::force` and `local_stiffness`, one square root.
            let (force, stiffness) = if overlap > 0.0 {
                let root = overlap.sqrt();
                (law.stiffness * overlap * root, stiffness_15 * root)
            } else {
                (0.0, 0.0)
            };
            let force_vector = -normal * force;
            let (pair_virial, omega2_mass) = match contact.partner {
                // ω² m of every member: 2 K for a pair's two, K on a wall.
                Partner::Particle(_) => (force * distance, 2.0 * stiffness),
                Partner::Wall(_) => (0.0, stiffness),
            };
            // 6. Sub-step: t_c(v_n)/n, stability and drift guards.
            let quiet_guards = omega2_mass * stiff_dt2 < guard2
                && vel_a.norm_squared() * dt_contact2 < drift2
                && (!pair || vel_b.norm_squared() * dt_contact2 < drift2);
            let dt = if quiet_guards {
                dt_contact
            } else {
                // Members in the cluster's order, as `step_cluster` takes them.
                let ordered = if la == 0 {
                    [vel_a, vel_b]
                } else {
                    [vel_b, vel_a]
                };
                guarded(omega2_mass, &ordered)
            };
            // The drift after this kick must lie inside the window (`predict_cluster`).
            let end = t + dt;
            let inside = end <= quiet_until;
            if !inside {
                break true;
            }
            // Kicks, closing and opening together.
            let weight = 0.5 * ((t - last_kick) + dt);
            let dv = force_vector * (weight / mass);
            let (new_a, new_b) = (vel_a + dv, vel_b - dv);
            // The drift after this kick, against the watched: a touch in it
            // is predicted by this step as an event (`predict_cluster`).
            // A touch just past its end stops the plan too: a watched
            // neighbour's stored line may be re-rounded before that step (a
            // cell crossing advances and wraps it), and the step's own
            // prediction must decide such a touch on the bits it then has.
            if !watched.is_empty() {
                let slack_end = end + WATCH_SLACK * dt;
                let lines = [(p_a, new_a), (p_b, new_b)];
                let touch = lines[..n].iter().any(|&(pos, vel)| {
                    let own = ParticleState { pos, vel, time: t };
                    watched
                        .iter()
                        .any(|&k| t + self.free_delay_at::<true>(&own, k, t) <= slack_end)
                });
                if touch {
                    break true;
                }
            }
            vel_a = new_a;
            if self.audit {
                let fastest = new_a.norm().max(if pair { new_b.norm() } else { 0.0 });
                assert!(
                    fastest <= self.speed_bound(),
                    "audit: a quiet plan's sub-step moves at {fastest:e} m/s, above the speed bound {:e} m/s",
                    self.speed_bound()
                );
            }
            match contact.partner {
                Partner::Particle(_) => {
                    vel_b = new_b;
                    virial += pair_virial * weight;
                }
                Partner::Wall(w) => wall_impulse -= mass * dv[usize::from(w / 2)],
            }
            (pos_a, pos_b) = (p_a, p_b);
            (time_a, time_b) = (t, t);
            peak_overlap = peak_overlap.max(overlap);
            last_kick = t;
            kick_force = force_vector;
            kick_virial = pair_virial;
            planned_end = end;
            next_step = end;
            steps += 1;
        };
        if pair {
            (s.pos[lb], s.vel[lb], s.time[lb]) = (pos_b, vel_b, time_b);
        }
        (s.pos[la], s.vel[la], s.time[la]) = (pos_a, vel_a, time_a);
        s.last_kick = last_kick;
        s.kick_force = kick_force;
        s.kick_virial = kick_virial;
        s.planned_end = planned_end;
        s.peak_overlap = peak_overlap;
        s.next_step = next_step;
        s.virial = virial;
        s.wall_impulse = wall_impulse;
        (steps, not_plain)
    }

    /// Whether position `p`, just outside its cell's safe box, wraps into
    /// `cell` (the slow path of a quiet sub-step's cell check).
    #[cold]
    fn stays_in_cell(&self, p: &mut Vec3, cell: u32) -> bool {
        self.boundaries.wrap(p);
        self.grid.index(self.grid.coords_of(p)) == cell
    }

    /// Writes the state after `steps` plain sub-steps of `slot` into the
    /// engine (members, contact, sums, counters); its members' lines changed.
    fn commit_quiet(&mut self, slot: u32, s: &QuietState, steps: u32) {
        if steps == 0 {
            return;
        }
        let c = self.clusters[slot as usize].as_mut().expect("live cluster");
        let members = [c.members[0], c.members.get(1).copied().unwrap_or(NONE)];
        let contact = &mut c.contacts[0];
        contact.last_kick = s.last_kick;
        contact.kick_force = s.kick_force;
        contact.kick_virial = s.kick_virial;
        contact.planned_end = s.planned_end;
        contact.peak_overlap = s.peak_overlap;
        let partner = contact.partner;
        c.next_step = s.next_step;
        self.virial += s.virial;
        if let Partner::Wall(w) = partner {
            self.wall_impulse[usize::from(w)] += s.wall_impulse;
        }
        for (k, &m) in members.iter().enumerate() {
            if m == NONE {
                continue;
            }
            let m = m as usize;
            self.particles[m].pos = s.pos[k];
            self.particles[m].vel = s.vel[k];
            self.particles[m].time = s.time[k];
            self.note_speed_of(m as u32);
            self.calendar.invalidate(m as u32);
        }
        let steps = u64::from(steps);
        self.stats.substeps += steps;
        self.stats.quiet_steps += steps;
        self.events_since_rebase += steps;
    }

    /// The cluster-step event of `slot` at `time`, for ordering against the horizon.
    #[inline]
    fn step_event(slot: u32, time: f64) -> Event {
        Event::system(time, EventKind::ClusterStep { cluster: slot })
    }

    fn reintegrated_differently(&self, slot: u32) -> Error {
        Error::Internal(format!(
            "quiet cluster {slot} re-integrated differently at t = {:.9e} s",
            self.time()
        ))
    }

    /// Commits the plain sub-steps of `slot`'s plan whose cluster-step
    /// events sort before the event being processed (the horizon).
    pub(crate) fn materialize(&mut self, slot: u32) -> Result<(), Error> {
        let horizon = self.horizon;
        let Some(c) = self.clusters[slot as usize].as_ref() else {
            return Ok(());
        };
        let Some(plan) = c.plan.filter(|p| p.done < p.plain) else {
            return Ok(());
        };
        if Self::step_event(slot, c.next_step) >= horizon {
            return Ok(());
        }
        let mut state = self.quiet_state(c);
        let most = plan.plain - plan.done;
        // (Without the watch: these steps were checked against the watched
        // lines when planned. A watched neighbour that changed its line since
        // did so where it could not reach the members' true paths before the
        // quiet window ends: a touch or a cluster step of its own predicts
        // against the members (waking this cluster if it is near), and an
        // exact window is certified against them with their quiet margin.)
        let (steps, not_plain) = self.quiet_run(c, &mut state, most, Some((slot, horizon)), &[]);
        self.commit_quiet(slot, &state, steps);
        self.lazy_pending -= u64::from(steps);
        if let Some(p) = self.clusters[slot as usize]
            .as_mut()
            .and_then(|c| c.plan.as_mut())
        {
            p.done += steps;
        }
        if not_plain {
            return Err(self.reintegrated_differently(slot));
        }
        Ok(())
    }

    /// At the plan's target: commits what is left of it.
    pub(crate) fn finish_plan(&mut self, slot: u32) -> Result<(), Error> {
        let Some(c) = self.clusters[slot as usize].as_mut() else {
            return Ok(());
        };
        let Some(plan) = c.plan.take() else {
            return Ok(());
        };
        let left = plan.plain - plan.done;
        self.lazy_pending -= u64::from(left);
        if plan.done == 0 {
            let end = self.scratch.plan_ends[slot as usize];
            self.commit_quiet(slot, &end, left);
            return Ok(());
        }
        let c = self.clusters[slot as usize].as_ref().expect("checked");
        let mut state = self.quiet_state(c);
        let (steps, not_plain) = self.quiet_run(c, &mut state, left, None, &[]);
        self.commit_quiet(slot, &state, left);
        if not_plain || steps < left {
            return Err(self.reintegrated_differently(slot));
        }
        Ok(())
    }

    /// Cuts `slot`'s plan back to its current drift (committed up to the
    /// horizon first): its next step becomes an event again.
    pub(crate) fn cancel_plan(&mut self, slot: u32) -> Result<(), Error> {
        if self.clusters[slot as usize]
            .as_ref()
            .is_none_or(|c| c.plan.is_none())
        {
            return Ok(());
        }
        self.materialize(slot)?;
        let c = self.clusters[slot as usize].as_mut().expect("checked");
        let Some(plan) = c.plan.take() else {
            return Ok(());
        };
        self.lazy_pending -= u64::from(plan.plain - plan.done);
        let (next_step, scheduled) = (c.next_step, c.scheduled);
        if scheduled != next_step {
            self.orphans.push((scheduled, slot));
            self.schedule(slot, next_step)?;
        }
        Ok(())
    }

    /// Commits every plan up to the horizon.
    pub(crate) fn materialize_all(&mut self) -> Result<(), Error> {
        if self.lazy_pending == 0 {
            return Ok(());
        }
        for slot in 0..self.clusters.len() as u32 {
            self.materialize(slot)?;
        }
        Ok(())
    }

    /// Cuts every plan back to its current drift.
    pub(crate) fn cancel_all_plans(&mut self) -> Result<(), Error> {
        if self.lazy_pending == 0 {
            return Ok(());
        }
        for slot in 0..self.clusters.len() as u32 {
            self.cancel_plan(slot)?;
        }
        Ok(())
    }

    /// Records a contact that ended at the step at `t`: the exact zero
    /// crossing inside the drift since its last kick.
    fn end_contact(&mut self, contact: &Contact, distance: f64, rate: f64, t: f64) {
        // For a pair the crossing comes from the relative line itself.
        let elapsed = t - contact.last_kick;
        // On the drift line the gap grows linearly for a wall, and as the
        // chord of a straight relative line for a pair.
        let crossing = match contact.partner {
            Partner::Particle(b) => {
                let ra = self.position_at(contact.a, contact.last_kick);
                let rb = self.position_at(b, contact.last_kick);
                let d = self.boundaries.minimum_image(rb - ra);
                let v = self.particles[b as usize].vel - self.particles[contact.a as usize].vel;
                crate::event::predict::separation_time(&d, &v, self.sigma).unwrap_or(elapsed)
            }
            Partner::Wall(_) => {
                // h(s) = h(t) − rate·(t − s), crossing at h = R.
                let radius = self.constants.radius;
                if rate > 0.0 {
                    elapsed - (distance - radius) / rate
                } else {
                    elapsed
                }
            }
        }
        .clamp(0.0, elapsed);
        let end = contact.last_kick + crossing;
        match contact.partner {
            Partner::Particle(b) => {
                self.remove_link(contact.a, b);
                self.remove_link(b, contact.a);
            }
            Partner::Wall(w) => self.remove_link(contact.a, Self::wall_tag(w)),
        }
        self.records.push(ContactRecord {
            start: self.time() - self.now + contact.opened,
            end: self.time() - self.now + end,
            impact_speed: contact.impact_speed,
            peak_overlap: contact.peak_overlap,
            largest_cluster: contact.largest_cluster,
            wall: matches!(contact.partner, Partner::Wall(_)),
            particle: contact.a,
            partner: match contact.partner {
                Partner::Particle(b) => crate::observe::Partner::Particle(b),
                Partner::Wall(w) => crate::observe::Partner::Wall {
                    axis: w / 2,
                    upper: w % 2 == 1,
                },
            },
        });
    }
}
