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
    Cluster, Contact, ContactModel, ContactRecord, EventEngine, NONE, Partner,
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

/// Length of the quiet window of a simple cluster in units of t_c(v_n) [–]:
/// a little longer than the binary contact itself (oblique contacts are
/// shorter than t_c(v_n), see `notes/hybrid.md`).
pub const QUIET_WINDOW: f64 = 1.25;

/// Work arrays reused by every step (no allocation per step once warm).
#[derive(Debug, Clone, Default)]
pub(crate) struct Scratch {
    pub neighbours: Vec<u32>,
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

    fn new_cluster(&mut self, members: Vec<u32>) -> u32 {
        let mut cluster = Cluster::new(self.now);
        cluster.members = members;
        self.stats.clusters_formed += 1;
        self.install(cluster)
    }

    /// A new contact at `now`. Its sub-step is t_c(v_n)/n_sub, and for a
    /// pair at most the time 2·2R·v_n/|v₁₂|² the straight relative line takes
    /// to cross the touch sphere, over n_sub: a grazing contact (v_n → 0 at
    /// finite |v₁₂|) is then still resolved instead of being crossed in one
    /// drift.
    fn contact(
        &self,
        a: u32,
        partner: Partner,
        impact_speed: f64,
        relative_speed: f64,
        size: usize,
    ) -> Contact {
        let t = self.now;
        let mut time_scale = self.law(partner).duration(impact_speed);
        if let Partner::Particle(_) = partner {
            if relative_speed > 0.0 {
                time_scale = time_scale
                    .min(2.0 * self.sigma * impact_speed / (relative_speed * relative_speed));
            }
        }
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

    fn link(&mut self, a: u32, partner: Partner) -> Result<(), Error> {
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
                let mut members = vec![i];
                if let Partner::Particle(j) = partner {
                    members.push(j);
                }
                for &m in &members {
                    self.advance(m, t);
                }
                let slot = self.new_cluster(members.clone());
                let contact = self.contact(i, partner, impact_speed, relative_speed, members.len());
                for &m in &members {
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
                    c.quiet_until = f64::NEG_INFINITY;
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
                let drift = self.vel[joiner as usize].norm() * rest;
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
                self.vel[contact.a as usize] -= dv;
                match contact.partner {
                    Partner::Particle(b) => {
                        self.vel[b as usize] += dv;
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
        self.free_slots.push(cluster);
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
                if self.quiet_scan(m, cluster, t, c.quiet_until, c.margin, own_wall) {
                    c.quiet_until = f64::NEG_INFINITY;
                }
            }
        }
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
            let velocity_a = self.vel[contact.a as usize];
            // Separation rate along the normal (negative while approaching).
            let rate = match contact.partner {
                Partner::Particle(b) => (self.vel[b as usize] - velocity_a).dot(&normal),
                Partner::Wall(w) => {
                    let axis = usize::from(w / 2);
                    let mut wall_velocity = Vec3::zeros();
                    if w % 2 == 0 {
                        wall_velocity[axis] = self.boundaries.lower_wall_speed(axis);
                    }
                    (wall_velocity - velocity_a).dot(&normal)
                }
            };
            // A contact opened at this very instant (δ = 0 by construction)
            // cannot end before its first drift: the velocities it sees may
            // have just been changed by a cut, and ending it here would let
            // the same touch be found again at the same instant, forever.
            if overlap <= 0.0 && rate >= 0.0 && contact.opened < t {
                let contact = c.contacts.swap_remove(k);
                self.end_contact(&contact, distance, rate, t);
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
            let speed = self.vel[m as usize].norm();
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
            self.vel[contact.a as usize] += dv;
            match contact.partner {
                Partner::Particle(b) => {
                    self.vel[b as usize] -= dv;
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
        let mut split: Vec<Cluster> = (0..groups)
            .map(|g| Cluster::new(t + self.scratch.dt_group[g]))
            .collect();
        let mut freed: Vec<u32> = Vec::new();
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
        // Every group's drift is set before anyone predicts against it.
        for &slot in &installed {
            self.predict_cluster(slot, t)?;
        }
        for &m in &freed {
            self.calendar.invalidate(m);
            self.predict_all(m, f64::INFINITY)?;
        }
        Ok(())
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
    /// the coming drift, unless the cluster is quiet (an isolated pair or a
    /// single particle on a wall that no third body can reach before the
    /// contact is over: see [`Self::try_quiet`]).
    fn predict_cluster(&mut self, slot: u32, t: f64) -> Result<(), Error> {
        let (end, quiet, tried) = {
            let cluster = self.clusters[slot as usize].as_ref().expect("installed");
            // Quiet only if the whole coming drift lies inside the window:
            // the guarantee says nothing about what follows it.
            (
                cluster.next_step,
                cluster.next_step <= cluster.quiet_until,
                cluster.quiet_tried,
            )
        };
        self.push(Event::system(end, EventKind::ClusterStep { cluster: slot }))?;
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
        if quiet || (!tried && self.try_quiet(slot, t)?) {
            self.stats.quiet_steps += 1;
            return Ok(());
        }
        let members = std::mem::take(
            &mut self.clusters[slot as usize]
                .as_mut()
                .expect("installed")
                .members,
        );
        let mut result = Ok(());
        for &m in &members {
            result = self.predict_all(m, end);
            if result.is_err() {
                break;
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
            return Ok(false);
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
        let members = self.clusters[slot as usize]
            .as_ref()
            .expect("installed")
            .members
            .clone();
        for &m in &members {
            if self.quiet_scan(m, slot, t, until, margin, own_wall) {
                return Ok(false);
            }
        }
        let cluster = self.clusters[slot as usize].as_mut().expect("installed");
        cluster.quiet_until = until;
        cluster.margin = margin;
        self.stats.quiet_clusters += 1;
        Ok(true)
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
            Partner::Particle(b) => self.vel[b as usize],
            Partner::Wall(w) => {
                let axis = usize::from(w / 2);
                let mut wall_velocity = Vec3::zeros();
                if w % 2 == 0 {
                    wall_velocity[axis] = self.boundaries.lower_wall_speed(axis);
                }
                wall_velocity
            }
        };
        let w = (partner_velocity - self.vel[c.a as usize]).dot(&normal);
        let law = self.law(c.partner);
        (w * w + 2.0 * law.energy(overlap) / law.reduced_mass).sqrt()
    }

    /// Whether anything can come within reach of quiet member `m` (state
    /// at `t`) before `until`: a neighbour line within 2R + `margin` (+ its
    /// own margin if quiet; such a neighbour is woken), or a wall other than
    /// `own_wall` within R + `margin`.
    fn quiet_scan(
        &mut self,
        m: u32,
        slot: u32,
        t: f64,
        until: f64,
        margin: f64,
        own_wall: Option<usize>,
    ) -> bool {
        let mut found = std::mem::take(&mut self.scratch.neighbours);
        found.clear();
        let cell = self.grid.cell_of[m as usize];
        self.grid.for_each_neighbour_cell(cell, |c| {
            self.grid.for_each_in_cell(c, |j| found.push(j));
        });
        let rm = self.pos[m as usize];
        let vm = self.vel[m as usize];
        let mut candidate = false;
        for &j in &found {
            if self.member_of[j as usize] == slot {
                continue;
            }
            let (extra, window_end) = self.quiet_margin(j);
            let rj = self.position_at(j, t);
            let d = self.boundaries.minimum_image(rj - rm);
            let v = self.vel[j as usize] - vm;
            let reach = self.sigma + margin + extra;
            let limit = until.min(self.line_end(j).max(window_end));
            let mut near = false;
            self.for_each_image(&d, |d| {
                near |= super::event_loop::reach_time(d, &v, reach)
                    .is_some_and(|delay| t + delay <= limit);
            });
            if near {
                candidate = true;
                self.wake(j);
                break;
            }
        }
        self.scratch.neighbours = found;
        if candidate {
            return true;
        }
        let radius = self.constants.radius + margin;
        for axis in 0..3 {
            if self.boundaries.periodic[axis] {
                continue;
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
                    return true;
                }
            }
        }
        false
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
                let v = self.vel[b as usize] - self.vel[contact.a as usize];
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
