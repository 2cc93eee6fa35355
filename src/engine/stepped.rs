//! Isolated binary contacts integrated ahead at their touch (`engine.binary
//! = "stepped"`).
//!
//! The resolved path steps a touching pair as a cluster: one calendar event
//! per sub-step (or a quiet plan), a neighbour scan when it goes quiet, and
//! both members' predictions again when it ends. Here the same contact is
//! integrated at the touch, in one loop, by the resolved path's own rule
//! (kick-drift-kick with merged kicks, dt = min(t_c(v_n), 2·2R·v_n/|v₁₂|²) /
//! n_sub, the stability and drift guards, the end at the exact zero
//! crossing inside the last drift; see `cluster::step_cluster`), in the
//! relative coordinate r = r_b − r_a (the centre of mass moves on its line).
//! The outcome then goes through the exact-window machinery of
//! [`crate::engine::exact`]: one certificate scan per member, which also
//! predicts the touches after the contact, members stored on their
//! post-contact lines, and demotion to a resolved cluster if anything comes
//! within reach. So the physics and the accuracy knob (n_sub) are those of
//! the resolved path, to round-off (the member-wise and the relative
//! arithmetic round differently), at the cost of an exact contact plus the
//! loop.
//!
//! The path is a polyline (straight drifts between kicks), so the bounds
//! the certificate needs are exact maxima over its vertices, not estimates:
//! how far the relative coordinate strays from its touch value (the
//! centre-line spread) and from the post-contact line (the stored line's
//! margin), and the largest relative speed.

use super::cluster::{DRIFT_GUARD, STABILITY_GUARD, pair_time_scale};
use super::event_loop::{ContactModel, EventEngine};
use crate::Vec3;
use crate::event::Calendar;
use crate::event::predict::separation_time;
use crate::scatter::{Orbit, OrbitPoint};

/// One kick of a stepped contact: the state at a sub-step boundary.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Vertex {
    /// Time since the touch [s].
    pub elapsed: f64,
    /// Relative position r_b − r_a at the kick [m].
    pub separation: Vec3,
    /// Relative velocity after the kick [m/s].
    pub velocity: Vec3,
    /// Force on member a at the kick, −r̂ F [N].
    pub force: Vec3,
    /// F |r| at the kick [J].
    pub pair_virial: f64,
    /// The drift after the kick [s].
    pub dt: f64,
    /// Largest overlap at the kicks up to this one [m].
    pub peak: f64,
    /// Pair virial Σ F |r| w up to and with this kick (its opening half over
    /// the whole drift, as the resolved path counts it) [J s].
    pub virial: f64,
}

/// The outcome of a stepped contact.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Stepped {
    /// Normal and tangential speed at the touch, peak overlap (at the
    /// kicks), duration (touch to zero crossing), virial; `angle` is not
    /// used for a stepped contact and is 0.
    pub orbit: Orbit,
    /// Relative position at the end (|r| = σ to round-off) [m].
    pub separation: Vec3,
    /// Relative velocity after the last kick [m/s].
    pub velocity: Vec3,
    /// max |r(t) − r(0)| over the contact [m].
    pub from_start: f64,
    /// max |r(t) − (r₁ + v₁ (t − t₁))| over the contact, (r₁, v₁, t₁) the
    /// end [m].
    pub from_end_line: f64,
    /// Largest relative speed over the contact [m/s].
    pub fastest: f64,
}

/// Most sub-steps a stepped contact may take, per n_sub [–]: a contact that
/// needs more (guards binding all the way) is left to the resolved path.
const MOST_STEPS_PER_SUBSTEP: usize = 16;

/// Largest n_sub for which contacts are stepped ahead [–]: above it the
/// kicks kept in memory (112 B each, up to 16 n_sub + 16) would grow without
/// bound with a user's setting, and the contact is resolved instead.
const MOST_SUBSTEPS: u32 = 100_000;

impl<C: Calendar> EventEngine<C> {
    /// Integrates the isolated contact of a free pair touching at relative
    /// position `d` [m] and velocity `u` [m/s] (approaching), centre-of-mass
    /// velocity `centre` [m/s], with the resolved path's rule, writing every
    /// kick into `vertices` (cleared first). `None` if the pair does not
    /// approach, the input is not finite, or the contact would take more
    /// than `MOST_STEPS_PER_SUBSTEP` · n_sub + 16 sub-steps, or n_sub is
    /// above `MOST_SUBSTEPS`.
    pub(crate) fn step_pair(
        &self,
        d: &Vec3,
        u: &Vec3,
        centre: &Vec3,
        vertices: &mut Vec<Vertex>,
    ) -> Option<Stepped> {
        vertices.clear();
        let ContactModel::Hybrid { substeps } = self.model else {
            return None;
        };
        if substeps > MOST_SUBSTEPS {
            return None;
        }
        let n_sub = f64::from(substeps);
        let law = self.constants.pair;
        let (sigma, mass) = (self.sigma, self.constants.mass);
        let drift = DRIFT_GUARD * self.drift_margin;
        let speed = u.norm();
        let normal_speed = -d.dot(u) / d.norm();
        if !(normal_speed > 0.0 && speed.is_finite() && d.iter().all(|x| x.is_finite())) {
            return None;
        }
        // `cluster::contact`: the time scale, over n_sub.
        let time_scale = pair_time_scale(law.duration(normal_speed), sigma, normal_speed, speed);
        let dt_contact = time_scale / n_sub;
        let most = MOST_STEPS_PER_SUBSTEP * substeps as usize + 16;
        // Guards as in `cluster::quiet_run`: evaluated only where they can
        // bind (squared tests with 1e-9 to spare), giving the same minimum.
        const SURE: f64 = 1.0 - 1e-9;
        let stiff_dt = n_sub * dt_contact;
        let guard2 = SURE * (STABILITY_GUARD * STABILITY_GUARD) / (stiff_dt * stiff_dt);
        let drift2 = SURE * (drift * drift);
        let stiffness_3 = 3.0 * law.stiffness / mass;
        let stiffness = law.stiffness;
        let (mut r, mut v) = (*d, *u);
        let (mut t, mut last_kick) = (0.0f64, 0.0f64);
        let (mut peak, mut virial) = (0.0f64, 0.0f64);
        let mut fastest2 = speed * speed;
        loop {
            // Force at t; back at zero overlap while receding: ended.
            let distance = r.norm();
            let inverse = 1.0 / distance;
            let overlap = sigma - distance;
            let rate = v.dot(&r) * inverse;
            if overlap <= 0.0 && rate >= 0.0 && t > 0.0 {
                break;
            }
            if vertices.len() >= most || !distance.is_finite() {
                return None;
            }
            // `ContactLaw::force` and `local_stiffness`, one square root.
            let root = if overlap > 0.0 { overlap.sqrt() } else { 0.0 };
            let force = stiffness * overlap.max(0.0) * root;
            peak = peak.max(overlap);
            // Sub-step and guards, with the members' own pre-kick speeds
            // |V ∓ v/2|.
            let mut dt = dt_contact;
            let omega2 = stiffness_3 * root;
            if omega2 >= guard2 {
                dt = dt.min(STABILITY_GUARD / (n_sub * omega2.sqrt()));
            }
            let half = v * 0.5;
            for s2 in [
                (centre - half).norm_squared(),
                (centre + half).norm_squared(),
            ] {
                if s2 > 0.0 && s2 * (dt * dt) >= drift2 {
                    dt = dt.min(drift / s2.sqrt());
                }
            }
            let weight = 0.5 * ((t - last_kick) + dt);
            // Member a gets −r̂ F w / m, b the opposite: v = v_b − v_a.
            let kick = 2.0 * force * weight / mass * inverse;
            v += r * kick;
            virial += force * distance * weight;
            fastest2 = fastest2.max(v.norm_squared());
            vertices.push(Vertex {
                elapsed: t,
                separation: r,
                velocity: v,
                force: r * (-force * inverse),
                pair_virial: force * distance,
                dt,
                peak,
                virial,
            });
            last_kick = t;
            r += v * dt;
            t += dt;
        }
        let fastest = fastest2.sqrt();
        // The end: the zero crossing inside the last drift.
        let last = *vertices.last()?;
        let elapsed = t - last.elapsed;
        let crossing = separation_time(&last.separation, &last.velocity, sigma)
            .unwrap_or(elapsed)
            .clamp(0.0, elapsed);
        let duration = last.elapsed + crossing;
        let end = last.separation + last.velocity * crossing;
        let line = |s: f64| end + last.velocity * (s - duration);
        let (mut from_start, mut from_end_line) = ((end - d).norm(), 0.0f64);
        for x in vertices.iter() {
            from_start = from_start.max((x.separation - d).norm());
            from_end_line = from_end_line.max((x.separation - line(x.elapsed)).norm());
        }
        let tangential = (u - d * (d.dot(u) / d.norm_squared())).norm();
        Some(Stepped {
            orbit: Orbit {
                normal_speed,
                tangential_speed: tangential,
                peak_overlap: peak,
                duration,
                angle: 0.0,
                virial,
            },
            separation: end,
            velocity: last.velocity,
            from_start,
            from_end_line,
            fastest,
        })
    }

    /// The relative state of a stepped contact (touch at `d`, `u`, centre
    /// `centre`) `elapsed` [s] after its touch, and the kick its current
    /// drift started from. `None` if it cannot be integrated again (never
    /// for a contact that was taken).
    pub(crate) fn stepped_point(
        &self,
        d: &Vec3,
        u: &Vec3,
        centre: &Vec3,
        elapsed: f64,
    ) -> Option<(OrbitPoint, Vertex)> {
        let mut vertices = Vec::new();
        self.step_pair(d, u, centre, &mut vertices)?;
        let index = vertices
            .iter()
            .rposition(|x| x.elapsed <= elapsed)
            .unwrap_or(0);
        let kick = vertices[index];
        let separation = kick.separation + kick.velocity * (elapsed - kick.elapsed).max(0.0);
        let overlap = (self.sigma - separation.norm()).max(0.0);
        Some((
            OrbitPoint {
                separation,
                velocity: kick.velocity,
                overlap,
                peak_so_far: kick.peak,
                virial_so_far: kick.virial,
            },
            kick,
        ))
    }
}
