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
use crate::event::{Calendar, Event, EventKind};
use crate::hertz::ContactLaw;

/// ω t_c of a binary Hertz contact at its peak (ω² = (3/2) k δ_m^{1/2} / μ),
/// ≈ 4.03: the stability guard dt ≤ GUARD / (n_sub ω_max) equals t_c/n_sub
/// for an isolated pair at its deepest and binds only for clusters stiffer
/// than that (many-body squeezes, a particle pinned against the piston).
pub const STABILITY_GUARD: f64 = 4.03;

/// Work arrays reused by every step (no allocation per step once warm).
#[derive(Debug, Clone, Default)]
pub(crate) struct Scratch {
    pub neighbours: Vec<u32>,
    parent: Vec<u32>,
    local: Vec<u32>,
    force: Vec<Vec3>,
    virial: Vec<f64>,
    stiffness: Vec<f64>,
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
        let cluster = Cluster {
            members,
            contacts: Vec::new(),
            next_step: self.now,
        };
        self.stats.clusters_formed += 1;
        if let Some(slot) = self.free_slots.pop() {
            self.clusters[slot as usize] = Some(cluster);
            slot
        } else {
            self.clusters.push(Some(cluster));
            (self.clusters.len() - 1) as u32
        }
    }

    fn contact(&self, a: u32, partner: Partner, impact_speed: f64, size: usize) -> Contact {
        let t = self.now;
        Contact {
            a,
            partner,
            impact_speed,
            dt: self.law(partner).duration(impact_speed) / self.substeps(),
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
    /// `impact_speed` [m/s] opens a contact at exactly zero overlap.
    pub(crate) fn open_contact(
        &mut self,
        i: u32,
        partner: Partner,
        impact_speed: f64,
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
                let contact = self.contact(i, partner, impact_speed, members.len());
                for &m in &members {
                    self.member_of[m as usize] = slot;
                }
                self.link(i, partner)?;
                if let Some(c) = self.clusters[slot as usize].as_mut() {
                    c.contacts.push(contact);
                }
                self.step_cluster(slot, t)
            }
            // A member touches a free particle: the particle joins on its own line.
            (Partner::Particle(j), a, NONE) | (Partner::Particle(j), NONE, a) => {
                let joiner = if ci == NONE { i } else { j };
                self.advance(joiner, t);
                self.member_of[joiner as usize] = a;
                let size = {
                    let c = self.clusters[a as usize].as_mut().expect("live cluster");
                    c.members.push(joiner);
                    c.members.len()
                };
                let contact = self.contact(i, partner, impact_speed, size);
                self.link(i, partner)?;
                let end = {
                    let c = self.clusters[a as usize].as_mut().expect("live cluster");
                    c.contacts.push(contact);
                    c.next_step
                };
                self.stats.largest_cluster = self.stats.largest_cluster.max(size as u64);
                self.calendar.invalidate(joiner);
                self.predict_all(joiner, end)
            }
            // Two members of one cluster, or a member and a wall: one more contact.
            (Partner::Wall(_), a, _) => self.add_contact(a, i, partner, impact_speed),
            (Partner::Particle(_), a, b) if a == b => self.add_contact(a, i, partner, impact_speed),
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
                    c.members.extend_from_slice(&other.members);
                    c.contacts.extend(other.contacts);
                }
                let size = self.clusters[a as usize]
                    .as_ref()
                    .map_or(0, |c| c.members.len());
                let contact = self.contact(i, partner, impact_speed, size);
                self.link(i, partner)?;
                if let Some(c) = self.clusters[a as usize].as_mut() {
                    c.contacts.push(contact);
                }
                self.step_cluster(a, t)
            }
        }
    }

    fn add_contact(
        &mut self,
        cluster: u32,
        i: u32,
        partner: Partner,
        impact_speed: f64,
    ) -> Result<(), Error> {
        let size = self.clusters[cluster as usize]
            .as_ref()
            .map_or(0, |c| c.members.len());
        let contact = self.contact(i, partner, impact_speed, size);
        self.link(i, partner)?;
        if let Some(c) = self.clusters[cluster as usize].as_mut() {
            c.contacts.push(contact);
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
                if let Partner::Particle(b) = contact.partner {
                    self.vel[b as usize] += dv;
                    self.virial -= contact.kick_virial * 0.5 * excess;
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
        // 1. Members to t, into their cells.
        for &m in &c.members {
            self.advance(m, t);
            self.rebin(m);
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
            if overlap <= 0.0 && rate >= 0.0 {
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
        if scratch.local.len() < self.len() {
            scratch.local.resize(self.len(), NONE);
        }
        scratch.parent.clear();
        for (index, &m) in c.members.iter().enumerate() {
            scratch.local[m as usize] = index as u32;
            scratch.parent.push(index as u32);
        }
        let mut has_contact = vec![false; c.members.len()];
        for contact in &c.contacts {
            let la = scratch.local[contact.a as usize];
            has_contact[la as usize] = true;
            if let Partner::Particle(b) = contact.partner {
                let lb = scratch.local[b as usize];
                has_contact[lb as usize] = true;
                let (ra, rb) = (find(&mut scratch.parent, la), find(&mut scratch.parent, lb));
                if ra != rb {
                    scratch.parent[ra.max(rb) as usize] = ra.min(rb);
                }
            }
        }
        // Component of each member (by root), clusters in order of first member.
        let mut roots: Vec<u32> = Vec::new();
        let mut groups: Vec<Cluster> = Vec::new();
        let mut freed: Vec<u32> = Vec::new();
        let mut group_of_root = vec![NONE; c.members.len()];
        for (index, &m) in c.members.iter().enumerate() {
            if !has_contact[index] {
                freed.push(m);
                continue;
            }
            let root = find(&mut scratch.parent, index as u32);
            if group_of_root[root as usize] == NONE {
                group_of_root[root as usize] = groups.len() as u32;
                roots.push(root);
                groups.push(Cluster::default());
            }
            groups[group_of_root[root as usize] as usize]
                .members
                .push(m);
        }
        let forces = std::mem::take(&mut scratch.force);
        let virials = std::mem::take(&mut scratch.virial);
        let stiffness = std::mem::take(&mut scratch.stiffness);
        let mut contact_group: Vec<(u32, usize)> = Vec::with_capacity(c.contacts.len());
        for (index, contact) in c.contacts.iter().enumerate() {
            let la = scratch.local[contact.a as usize];
            let root = find(&mut scratch.parent, la);
            contact_group.push((group_of_root[root as usize], index));
        }
        self.scratch = scratch;
        // 6. Sub-step of each component: min t_c(v_n)/n, stability and drift guards.
        let n_sub = self.substeps();
        let mass = self.constants.mass;
        let mut dt_group = vec![f64::INFINITY; groups.len()];
        let mut omega2 = vec![0.0f64; c.members.len()];
        for &(g, index) in &contact_group {
            let contact = &c.contacts[index];
            dt_group[g as usize] = dt_group[g as usize].min(contact.dt);
            let la = self.scratch.local[contact.a as usize] as usize;
            match contact.partner {
                Partner::Particle(b) => {
                    let lb = self.scratch.local[b as usize] as usize;
                    omega2[la] += 2.0 * stiffness[index] / mass;
                    omega2[lb] += 2.0 * stiffness[index] / mass;
                }
                Partner::Wall(_) => omega2[la] += stiffness[index] / mass,
            }
        }
        for (g, group) in groups.iter().enumerate() {
            for &m in &group.members {
                let l = self.scratch.local[m as usize] as usize;
                if omega2[l] > 0.0 {
                    dt_group[g] = dt_group[g].min(STABILITY_GUARD / (n_sub * omega2[l].sqrt()));
                }
                let speed = self.vel[m as usize].norm();
                if speed > 0.0 {
                    dt_group[g] = dt_group[g].min(self.drift_margin / speed);
                }
            }
        }
        // Kicks: closing (weight t − last_kick) and opening (weight dt) together.
        for &(g, index) in &contact_group {
            let dt = dt_group[g as usize];
            let contact = &mut c.contacts[index];
            let weight = 0.5 * ((t - contact.last_kick) + dt);
            let dv = forces[index] * (weight / mass);
            self.vel[contact.a as usize] += dv;
            match contact.partner {
                Partner::Particle(b) => {
                    self.vel[b as usize] -= dv;
                    self.virial += virials[index] * weight;
                }
                Partner::Wall(w) => {
                    self.wall_impulse[usize::from(w)] -= mass * dv[usize::from(w / 2)];
                }
            }
            contact.last_kick = t;
            contact.kick_force = forces[index];
            contact.kick_virial = virials[index];
            contact.planned_end = t + dt;
        }
        // Hand the contacts to their groups.
        let mut contacts: Vec<Option<Contact>> = c.contacts.drain(..).map(Some).collect();
        for &(g, index) in &contact_group {
            if let Some(contact) = contacts[index].take() {
                groups[g as usize].contacts.push(contact);
            }
        }
        // Install the groups: the first reuses a slot, the others get new ones.
        let mut installed: Vec<u32> = Vec::with_capacity(groups.len());
        for (g, mut group) in groups.into_iter().enumerate() {
            let size = group.members.len() as u32;
            for contact in &mut group.contacts {
                contact.largest_cluster = contact.largest_cluster.max(size);
            }
            self.stats.largest_cluster = self.stats.largest_cluster.max(u64::from(size));
            group.next_step = t + dt_group[g];
            let slot = if g == 0 {
                let slot = self.free_slots.pop().expect("slot freed above");
                self.clusters[slot as usize] = Some(group);
                slot
            } else {
                let members = std::mem::take(&mut group.members);
                let slot = self.new_cluster(members);
                let cluster = self.clusters[slot as usize].as_mut().expect("new cluster");
                cluster.contacts = std::mem::take(&mut group.contacts);
                cluster.next_step = group.next_step;
                slot
            };
            let members = self.clusters[slot as usize]
                .as_ref()
                .expect("installed")
                .members
                .clone();
            for &m in &members {
                self.member_of[m as usize] = slot;
            }
            installed.push(slot);
        }
        for &m in &freed {
            self.member_of[m as usize] = NONE;
        }
        drop(c);
        // Predictions: members inside their drift, freed particles for good.
        for &slot in &installed {
            let (members, end) = {
                let cluster = self.clusters[slot as usize].as_ref().expect("installed");
                (cluster.members.clone(), cluster.next_step)
            };
            self.push(Event::system(end, EventKind::ClusterStep { cluster: slot }))?;
            for &m in &members {
                self.calendar.invalidate(m);
            }
            for &m in &members {
                self.predict_all(m, end)?;
            }
        }
        for &m in &freed {
            self.calendar.invalidate(m);
            self.predict_all(m, f64::INFINITY)?;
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
        });
    }
}
