//! Isolated binary contacts by their exact outcome (`engine.binary =
//! "exact"`, DESIGN.md §3 "beyond the card").
//!
//! At the touch of two free particles the engine computes the whole
//! contact from the central-force scattering of [`crate::scatter`]: its
//! duration τ, the members' states at its end t₁ = t₀ + τ, its peak overlap
//! and virial. Each member is then stored on its *post-contact* line,
//! extrapolated back to t₀ (its lazy state at t₀), so that every reader of
//! lazy states sees the exact trajectory from t₁ on; during the window
//! [t₀, t₁] the true path stays within `margin` of that line: half of
//! min(|v₁₂| τ, δ_m + 2R Φ) + |v₁₂| τ (how far the relative coordinate can be
//! from its end point, by speed or by depth and swept arc, plus how far its
//! straight outgoing line goes back), with 5 % to spare.
//!
//! The pair is taken this way only when nothing can reach it during the
//! window. One scan per member over its neighbour block checks every
//! neighbour line against the line through the member's touch position at
//! the pair's centre-of-mass velocity, which its true path stays within
//! `spread` = min(|v₁₂| τ, δ_m + 2R Φ)/2 of for the whole window, within 2R +
//! `spread` (+ the neighbour's own margin if it is in a window too, and then
//! also against the post-contact line until that window ends), and no wall
//! within R + margin; the same scan predicts the member's touches after the
//! contact (from t₁ on), so an exact contact costs about one hard-sphere
//! collision plus the quadrature. A free neighbour found that close is a
//! candidate, checked against the member's true path sampled along the
//! orbit (`EventEngine::path_clear`). A cluster member in the block is
//! checked the same way on its current line, but only until that line ends
//! (its next step; with its quiet margin until its quiet window ends, if its
//! cluster is quiet): from then on its own predictions see the window
//! (`check_windows`, or the quiet scan), and its touches with the members
//! are stored only up to its line's end (for a cluster integrated ahead,
//! a quiet plan, the line of its last committed kick, which the quiet margin
//! covers). A near cluster member, more than `MAX_CANDIDATES` candidates, a
//! failed path check or a wall sends the pair to the resolved path instead
//! (nothing has been changed by then); `EventStatistics::exact_refused_*`
//! count the reasons.
//!
//! Whoever changes its line during a window re-predicts against the
//! members with the margin (`EventEngine::predict_pair`, the quiet scan):
//! if it could come within reach before t₁, the contact is *demoted*: the
//! members are put on their exact state at that instant
//! ([`crate::scatter::Scatterer::state_at`]) and the contact continues as a
//! resolved cluster (opened at t₀, stepped from now on with the usual
//! kick-drift-kick sub-steps). A `ContactEnd` event at t₁ closes an
//! undisturbed window: it records the contact and adds its virial.

use super::event_loop::{ContactRecord, EventEngine, NONE, Partner, reach_time};
use super::prefetch::prefetch;
use super::stepped::Vertex;
use crate::Vec3;
use crate::error::Error;
use crate::event::predict::{self, Side};
use crate::event::{Calendar, Event, EventKind};
use crate::scatter::{Orbit, OrbitPoint};

/// A binary contact taken by its exact outcome, still inside its window.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Window {
    /// The members (`a` owns the closing event).
    pub a: u32,
    pub b: u32,
    /// Touch and end times (local) [s].
    pub start: f64,
    pub end: f64,
    /// True positions of the members at the touch (unwrapped) [m].
    pub pos_a: Vec3,
    pub pos_b: Vec3,
    /// Centre-of-mass velocity [m/s].
    pub centre_velocity: Vec3,
    /// Relative position and velocity at the touch (b − a, minimum image).
    pub separation: Vec3,
    pub velocity: Vec3,
    pub orbit: Orbit,
    /// Largest distance of a member's true path from its stored line
    /// during the window [m].
    pub margin: f64,
}

impl Window {
    /// (id, position [m], velocity [m/s]) of both members `elapsed` [s]
    /// after the touch, the contact being at relative state `point`:
    /// centre of mass on its line, members at ∓ r/2 from it.
    pub(crate) fn members_at(&self, point: &OrbitPoint, elapsed: f64) -> [(u32, Vec3, Vec3); 2] {
        let shift = (point.separation - self.separation) * 0.5;
        let drift = self.centre_velocity * elapsed;
        let half = point.velocity * 0.5;
        [
            (
                self.a,
                self.pos_a + drift - shift,
                self.centre_velocity - half,
            ),
            (
                self.b,
                self.pos_b + drift + shift,
                self.centre_velocity + half,
            ),
        ]
    }
}

/// A member's lines for the certificate scan: its position at the touch
/// (now) with the pair's centre-of-mass velocity (the line its true path
/// stays near during the contact), post-contact (stored line at now,
/// velocity), and the partner's post-contact line for the scan that
/// predicts their touch.
struct Lines {
    centre: (Vec3, Vec3),
    post: (Vec3, Vec3),
    partner: Option<(Vec3, Vec3)>,
}

/// Whether the lines at separation `d` [m] and relative velocity `v`
/// [m/s] come within `reach` [m] at some delay in [`lo`, `hi`] [s]: the
/// least of |d + v t|² over the interval, at the clamped vertex. NaN counts
/// as within.
#[inline]
fn comes_within(d: &Vec3, v: &Vec3, reach: f64, lo: f64, hi: f64) -> bool {
    let (a, c) = (v.dot(v), d.dot(d));
    // Most neighbours are far: |d| > reach + |v| hi, tested as
    // |d|² > 2 (reach² + |v|² hi²) ≥ (reach + |v| hi)², can never reach.
    if c > 2.0 * (reach * reach + a * hi * hi) {
        return false;
    }
    let b = d.dot(v);
    let t = if a > 0.0 { (-b / a).clamp(lo, hi) } else { lo };
    let least = c - reach * reach + t * (2.0 * b + a * t);
    let apart = least > 0.0;
    !apart
}

/// Neighbours within the margins of a pair that are checked against the
/// members' true paths before the pair is sent to the resolved path [–].
const MAX_CANDIDATES: usize = 4;

/// Sampled depths per half of a contact in [`EventEngine::path_clear`] [–].
const PATH_SAMPLES: usize = 16;

/// A pair at its touch, for [`EventEngine::path_clear`]: its orbit, the
/// relative state at the touch, the centre-of-mass velocity, and each
/// member's id, position at the touch and side (−1 for a, +1 for b:
/// member = centre ∓ r/2).
struct PairAtTouch<'a> {
    orbit: &'a Orbit,
    /// A stepped contact's kicks (empty for an exact one), its end
    /// (duration [s], relative position [m]) and its largest relative
    /// speed [m/s].
    vertices: &'a [Vertex],
    end: (f64, Vec3),
    fastest: f64,
    separation: &'a Vec3,
    velocity: &'a Vec3,
    centre: Vec3,
    members: [(u32, Vec3, f64); 2],
}

/// A window's contact as the binary operator gives it: the orbit, the
/// relative state at its end, the stored line's margin and the centre
/// line's spread [m] (see [`EventEngine::try_exact`]), and the largest
/// relative speed [m/s].
#[derive(Debug, Clone, Copy)]
struct WindowOrbit {
    orbit: Orbit,
    end: (Vec3, Vec3),
    margin: f64,
    spread: f64,
    fastest: f64,
}

/// The end [s] of the drift a stepped contact (touch at `start` [s]) is in
/// at `now` [s], after `kick`: never before now.
fn contact_end_of_drift(now: f64, start: f64, kick: &Vertex) -> f64 {
    (start + kick.elapsed + kick.dt).max(now)
}

/// Outcome of the certificate scan of one member.
enum Scan {
    Clear,
    /// A neighbour in a cluster.
    Cluster,
    /// More near neighbours than `MAX_CANDIDATES`.
    Crowded,
    /// A near neighbour in an exact window.
    Window,
}

impl<C: Calendar> EventEngine<C> {
    /// Tries to take the touch of free particles `i` and `j` (relative
    /// position `d` = r_j − r_i at the touch, relative velocity `v`) by its
    /// exact outcome. `Ok(false)`: not taken, nothing changed.
    pub(crate) fn try_exact(&mut self, i: u32, j: u32, d: &Vec3, v: &Vec3) -> Result<bool, Error> {
        if !self.windows_on() {
            return Ok(false);
        }
        if self.member_of[i as usize] != NONE || self.member_of[j as usize] != NONE {
            self.stats.exact_refused_cluster += 1;
            return Ok(false);
        }
        let now = self.now;
        let (pi, pj) = (self.position_at(i, now), self.position_at(j, now));
        let (vi, vj) = (
            self.particles[i as usize].vel,
            self.particles[j as usize].vel,
        );
        let centre = (vi + vj) * 0.5;
        let mut vertices = std::mem::take(&mut self.scratch.vertices);
        let taken = self.window_orbit(d, v, &centre, &mut vertices);
        let result = match taken {
            Some(path) => self.try_window(i, j, d, v, (pi, pj, centre), &path, &vertices),
            None => {
                self.stats.exact_refused_orbit += 1;
                Ok(false)
            }
        };
        self.scratch.vertices = vertices;
        result
    }

    /// The contact of a free pair touching at relative position `d`,
    /// velocity `v` and centre-of-mass velocity `centre`, by the engine's
    /// binary operator: exact, or stepped (its kicks into `vertices`).
    fn window_orbit(
        &self,
        d: &Vec3,
        v: &Vec3,
        centre: &Vec3,
        vertices: &mut Vec<Vertex>,
    ) -> Option<WindowOrbit> {
        let sigma = self.sigma;
        if self.stepped_pairs {
            let s = self.step_pair(d, v, centre, vertices)?;
            // The path is a polyline: the bounds are its exact maxima (the
            // 5 % kept as for the exact orbit).
            return Some(WindowOrbit {
                orbit: s.orbit,
                end: (s.separation, s.velocity),
                margin: 1.05 * 0.5 * s.from_end_line + 1e-9 * sigma,
                spread: 1.05 * 0.5 * s.from_start + 1e-9 * sigma,
                fastest: s.fastest,
            });
        }
        let (orbit, d1, v1) = self.scatterer.as_ref()?.collide(d, v)?;
        // Member a is at R(t) − r(t)/2 and its stored line at R(t) −
        // (r₁ + v₁ (t − t₁))/2: they differ by half of |r(t) − r₁| + |v₁| (t₁ − t),
        // where |r(t) − r₁| ≤ min(|v| τ, δ_m + σ Φ) (speed; depth plus arc).
        let travel = v.norm() * orbit.duration;
        let arc = orbit.peak_overlap + sigma * orbit.angle.abs();
        // For the certificate: member a's true path R(t) − r(t)/2 differs
        // from the line through its touch position at the centre-of-mass
        // velocity, R(t) − r₀/2, by |r(t) − r₀|/2 ≤ min(|v| τ, δ_m + σ Φ)/2
        // over the whole window (as tight as the stored line's bound at
        // either end of the window, tighter in between).
        Some(WindowOrbit {
            orbit,
            end: (d1, v1),
            margin: 1.05 * 0.5 * (travel.min(arc) + travel) + 1e-9 * sigma,
            spread: 1.05 * 0.5 * travel.min(arc) + 1e-9 * sigma,
            fastest: v.norm(),
        })
    }

    /// [`Self::try_exact`] once the contact's orbit `path` is known
    /// (`vertices`: its kicks if stepped); `touch` = both members'
    /// positions at now and the centre-of-mass velocity.
    #[allow(clippy::too_many_arguments)]
    fn try_window(
        &mut self,
        i: u32,
        j: u32,
        d: &Vec3,
        v: &Vec3,
        (pi, pj, centre): (Vec3, Vec3, Vec3),
        path: &WindowOrbit,
        vertices: &[Vertex],
    ) -> Result<bool, Error> {
        let WindowOrbit {
            orbit,
            end: (d1, v1),
            margin,
            spread,
            fastest,
        } = *path;
        let tau = orbit.duration;
        // (NaN-proof: a NaN margin or duration is not usable.)
        let usable = margin < self.drift_margin && tau > 0.0;
        if !usable {
            self.stats.exact_refused_margin += 1;
            return Ok(false);
        }
        let now = self.now;
        let end = now + tau;
        let shift = (d1 - d) * 0.5;
        // Post-contact lines, through the end states at t₁, at local time now.
        let (wi, wj) = (centre - v1 * 0.5, centre + v1 * 0.5);
        let line_i = pi + centre * tau - shift - wi * tau;
        let line_j = pj + centre * tau + shift - wj * tau;
        let mut touches = std::mem::take(&mut self.scratch.touches);
        touches.clear();
        let mut split = touches.len();
        let mut clear = true;
        let mut beside = false;
        let mut candidates = std::mem::take(&mut self.scratch.candidates);
        candidates.clear();
        let scans = [
            (i, j, pi, line_i, wi, Some((line_j, wj))),
            (j, i, pj, line_j, wj, None),
        ];
        for (m, other, touch, line, vel, partner) in scans {
            let lines = Lines {
                centre: (touch, centre),
                post: (line, vel),
                partner,
            };
            let scan = self.window_scan(
                m,
                other,
                &lines,
                (margin, spread),
                end,
                &mut touches,
                &mut candidates,
                &mut beside,
            );
            let refused = match scan {
                Scan::Clear if self.walls_clear(&line, &vel, margin, end) => None,
                Scan::Clear => Some(&mut self.stats.exact_refused_wall),
                Scan::Cluster => Some(&mut self.stats.exact_refused_cluster),
                Scan::Crowded => Some(&mut self.stats.exact_refused_crowded),
                Scan::Window => Some(&mut self.stats.exact_refused_window),
            };
            if let Some(count) = refused {
                *count += 1;
                clear = false;
                break;
            }
            if m == i {
                split = touches.len();
            }
        }
        if clear && !candidates.is_empty() {
            let pair = PairAtTouch {
                orbit: &orbit,
                vertices,
                end: (tau, d1),
                fastest,
                separation: d,
                velocity: v,
                centre,
                members: [(i, pi, -1.0), (j, pj, 1.0)],
            };
            clear = candidates
                .iter()
                .all(|&(m, k)| self.path_clear(&pair, m, k));
            if clear {
                self.stats.exact_near_certified += 1;
            } else {
                self.stats.exact_refused_path += 1;
            }
        }
        self.scratch.candidates = candidates;
        if !clear {
            self.scratch.touches = touches;
            return Ok(false);
        }
        // Commit: both members on their post-contact lines. In the window a
        // member moves at R' ∓ r'/2 with |r'| ≤ |v₁₂| (a repulsive force).
        self.note_speed(centre.norm() + 0.5 * fastest);
        if self.audit {
            self.audit_orbit(&orbit, vertices, d, v, &centre)?;
        }
        self.restart(i, line_i, wi);
        self.restart(j, line_j, wj);
        let slot = match self.free_windows.pop() {
            Some(s) => s,
            None => {
                self.windows.push(None);
                (self.windows.len() - 1) as u32
            }
        };
        self.windows[slot as usize] = Some(Window {
            a: i,
            b: j,
            start: now,
            end,
            pos_a: pi,
            pos_b: pj,
            centre_velocity: centre,
            separation: *d,
            velocity: *v,
            orbit,
            margin,
        });
        self.window_of[i as usize] = slot;
        self.window_of[j as usize] = slot;
        self.stats.exact_contacts += 1;
        self.stats.exact_beside_cluster += u64::from(beside);
        let mut result = Ok(());
        for (k, &(t, other)) in touches.iter().enumerate() {
            let owner = if k < split { i } else { j };
            let event = Event::pair_touch(
                t,
                owner,
                self.calendar.stamp(owner),
                other,
                self.calendar.stamp(other),
            );
            result = self.push(event);
            if result.is_err() {
                break;
            }
        }
        self.scratch.touches = touches;
        result?;
        for m in [i, j] {
            self.predict_walls(m, f64::INFINITY)?;
            self.predict_cell_exit(m)?;
        }
        let close = Event::new(
            end,
            EventKind::ContactEnd {
                partner: j,
                partner_stamp: self.calendar.stamp(j),
            },
            i,
            self.calendar.stamp(i),
        );
        self.push(close)?;
        Ok(true)
    }

    /// The certificate and the post-contact touches of member `m` (line
    /// `line` at now, velocity `vel`) against its neighbour block; `other`
    /// is its partner, whose own post-contact line is given (`partner`) to
    /// one of the two scans only, so that their touch is predicted once.
    #[allow(clippy::too_many_arguments)]
    fn window_scan(
        &self,
        m: u32,
        other: u32,
        lines: &Lines,
        (margin, spread): (f64, f64),
        end: f64,
        touches: &mut Vec<(f64, u32)>,
        candidates: &mut Vec<(u32, u32)>,
        beside: &mut bool,
    ) -> Scan {
        let now = self.now;
        let (line, vel) = (&lines.post.0, &lines.post.1);
        let partner = lines.partner;
        // The centre line's separation from a neighbour is the post line's
        // plus this (one minimum image serves both).
        let (touch, centre) = lines.centre;
        let to_centre = line - touch;
        let mut wrapped = *line;
        self.boundaries.wrap(&mut wrapped);
        let cell = self.grid.index(self.grid.coords_of(&wrapped));
        let mut blocked = Scan::Clear;
        let window = end - now;
        let direct = self.direct_blocks;
        self.grid.for_each_in_block_split(
            cell,
            |h| prefetch(&self.particles[h as usize]),
            |k, interior| {
                if !matches!(blocked, Scan::Clear) || k == m {
                    return;
                }
                if k == other {
                    // The partner: no certificate (their lines are the contact),
                    // but its touches through other periodic images after the
                    // contact are predicted (the stored lines overlap and recede
                    // in the nearest one).
                    if let Some((other_line, other_vel)) = partner {
                        if let Some(t) = self.partner_touch(line, vel, &other_line, &other_vel, end)
                        {
                            touches.push((t, k));
                        }
                    }
                    return;
                }
                // A neighbour in a window of its own: its margin too, up to the
                // later of the two ends (its line is exact only after its own).
                // A cluster member (boxes without short axes; integrated
                // ahead: its committed line): its line is exact until its
                // next step (straying by its quiet margin until its quiet
                // window ends, if quiet), after which its own predictions
                // check this window (`check_windows`, or the quiet scan);
                // touches on its line count only before its line ends.
                let (extra, until, line_end) = if self.member_of[k as usize] != NONE {
                    let Some((extra, until)) = self.member_reach(k) else {
                        blocked = Scan::Cluster;
                        return;
                    };
                    *beside = true;
                    (extra, until - now, self.line_end(k))
                } else {
                    let (extra, until) = self
                        .window_margin(k)
                        .map_or((0.0, window), |(x, e)| (x, (e - now).max(window)));
                    (extra, until, f64::INFINITY)
                };
                let member = line_end < f64::INFINITY;
                let other_state = &self.particles[k as usize];
                let rk = other_state.pos + other_state.vel * (now - other_state.time);
                // Inside an interior block no image is needed (`direct_blocks`).
                let image = |x: Vec3| {
                    if direct && interior {
                        x
                    } else {
                        self.nearest_image(x)
                    }
                };
                let d = image(rk - line);
                let v = other_state.vel - vel;
                let reach = self.sigma + margin + extra;
                let delay = if self.any_small_axis {
                    if member {
                        blocked = Scan::Cluster;
                        return;
                    }
                    let mut near = false;
                    self.for_each_image(&d, |d| {
                        near |= reach_time(d, &v, reach).is_some_and(|delay| delay <= until);
                    });
                    if near {
                        // As below, with the full margin and every image.
                        if extra > 0.0 {
                            blocked = Scan::Window;
                            return;
                        }
                        if candidates.len() >= MAX_CANDIDATES {
                            blocked = Scan::Crowded;
                            return;
                        }
                        candidates.push((m, k));
                        let delay = self.touch_delay(&(d + v * window), &v);
                        if delay.is_finite() {
                            touches.push((end + delay, k));
                        }
                        return;
                    }
                    self.touch_delay(&(d + v * window), &v)
                } else {
                    // The window against the centre line with the spread; past
                    // it (a neighbour's own window ending later) against the
                    // post-contact line, true by then.
                    let reach = self.sigma + spread + extra;
                    let dc = d + to_centre;
                    let vc = other_state.vel - centre;
                    if comes_within(&dc, &vc, reach, 0.0, window.min(until))
                        || (until > window && comes_within(&d, &v, reach, window, until))
                    {
                        // A free neighbour that close is checked against the
                        // true path of the member later (`path_clear`).
                        if member {
                            blocked = Scan::Cluster;
                            return;
                        }
                        if extra > 0.0 {
                            blocked = Scan::Window;
                            return;
                        }
                        if candidates.len() >= MAX_CANDIDATES {
                            blocked = Scan::Crowded;
                            return;
                        }
                        candidates.push((m, k));
                        // The stored line may pass within 2R of it before the
                        // end (only the true path is checked): predicted from
                        // the end on, where both lines are true.
                        let at_end = d + v * window;
                        if let Some(delay) =
                            predict::touch_time_squared(&at_end, &v, self.sigma_squared)
                        {
                            touches.push((end + delay, k));
                        }
                        return;
                    }
                    predict::touch_time_squared(&(d + v * window), &v, self.sigma_squared)
                        .unwrap_or(f64::INFINITY)
                };
                // Every post-contact touch is predicted from the end of the
                // contact on, where the stored line is the true one (the
                // certificate keeps the true path apart before; the stored line
                // itself is not certified inside the window).
                if delay.is_finite() && end + delay <= line_end {
                    touches.push((end + delay, k));
                }
            },
        );
        blocked
    }

    /// Next touch [s] of two partners of an exact contact (lines at now,
    /// velocities) after its end `end`: their stored lines are the
    /// post-contact ones, which overlap before the end (extrapolated back),
    /// so they are predicted from the end on, where they touch and recede
    /// in the nearest image and can meet again only through another one.
    fn partner_touch(&self, pa: &Vec3, va: &Vec3, pb: &Vec3, vb: &Vec3, end: f64) -> Option<f64> {
        let span = end - self.now;
        let d = self
            .boundaries
            .minimum_image((pb + vb * span) - (pa + va * span));
        let delay = self.touch_delay(&d, &(vb - va));
        delay.is_finite().then_some(end + delay)
    }

    /// Whether free particle `k` stays farther than 2R from the true path of
    /// member `m` of the pair during its contact. The path is sampled at
    /// [`PATH_SAMPLES`] depths per half (`Scatterer::for_each_sample`);
    /// between two samples Δt apart, whose distances to `k` are D₁ and D₂,
    /// the distance stays above (D₁ + D₂ − L Δt)/2 with L = |v_k| + |V| +
    /// |v₁₂|/2 a bound on the speed of the distance (a member moves at most
    /// at |V| + |v₁₂|/2: the relative speed never exceeds |v₁₂|).
    fn path_clear(&self, pair: &PairAtTouch, m: u32, k: u32) -> bool {
        let Some(&(_, start, sign)) = pair.members.iter().find(|x| x.0 == m) else {
            return false;
        };
        let now = self.now;
        let other = self.particles[k as usize];
        let lipschitz = other.vel.norm() + pair.centre.norm() + 0.5 * pair.fastest;
        let mut previous: Option<(f64, f64)> = None;
        let mut clear = true;
        let mut sample = |elapsed: f64, r: Vec3| {
            if !clear {
                return;
            }
            let member = start + pair.centre * elapsed + (r - pair.separation) * (0.5 * sign);
            let q = other.pos + other.vel * (now + elapsed - other.time);
            let mut distance = f64::INFINITY;
            self.for_each_image(&self.nearest_image(q - member), |x| {
                distance = distance.min(x.norm());
            });
            let least = match previous {
                Some((t, dist)) => 0.5 * (dist + distance - lipschitz * (elapsed - t)),
                None => distance,
            };
            let apart = least > self.sigma * (1.0 + 1e-9);
            clear = apart;
            previous = Some((elapsed, distance));
        };
        if self.stepped_pairs {
            // A polyline: every vertex, then the end.
            for x in pair.vertices {
                sample(x.elapsed, x.separation);
            }
            sample(pair.end.0, pair.end.1);
        } else if let Some(scatterer) = self.scatterer.as_ref() {
            scatterer.for_each_sample(
                pair.orbit,
                pair.separation,
                pair.velocity,
                PATH_SAMPLES,
                sample,
            );
        } else {
            return false;
        }
        clear
    }

    /// Whether a line at `pos` (now) with velocity `vel` stays farther than
    /// R + `margin` from every wall and the piston until `end`.
    fn walls_clear(&self, pos: &Vec3, vel: &Vec3, margin: f64, end: f64) -> bool {
        let now = self.now;
        let radius = self.constants.radius + margin;
        for axis in 0..3 {
            if self.boundaries.periodic[axis] {
                continue;
            }
            let lower = self.lower_wall(axis, now);
            let upper = self.boundaries.upper_wall(axis);
            if pos[axis] - lower <= radius || upper - pos[axis] <= radius {
                return false;
            }
            let u = self.boundaries.lower_wall_speed(axis);
            let low =
                predict::piston_touch_time(pos[axis], vel[axis], lower, u, Side::High, radius);
            let high = predict::wall_touch_time(pos[axis], vel[axis], upper, Side::Low, radius);
            if low.is_some_and(|t| now + t <= end) || high.is_some_and(|t| now + t <= end) {
                return false;
            }
        }
        true
    }

    /// For the certificate scan, cluster member `k`'s line: (how far its
    /// true path may stray from it \[m], until when that holds, local \[s]):
    /// (quiet margin, quiet end) while its cluster is quiet, else (0, its
    /// next step). A cluster integrated ahead (`plan`) is taken as quiet:
    /// its stored state is the line of its last committed kick, and the
    /// quiet margin bounds how far the true path strays from every line the
    /// member has in the window, so from that one too. None for a plan at
    /// the very end of its window (no margin left to rely on).
    fn member_reach(&self, k: u32) -> Option<(f64, f64)> {
        let c = self.member_of[k as usize];
        let cluster = self.clusters.get(c as usize)?.as_ref()?;
        let (quiet, quiet_end) = self.quiet_margin(k);
        if quiet > 0.0 {
            Some((quiet, quiet_end))
        } else if cluster.plan.is_some() {
            None
        } else {
            Some((0.0, cluster.next_step))
        }
    }

    /// The window's members, if `j` is in one.
    #[inline]
    pub(crate) fn window_margin(&self, j: u32) -> Option<(f64, f64)> {
        let w = self.window_of[j as usize];
        if w == NONE {
            return None;
        }
        self.windows[w as usize].as_ref().map(|x| (x.margin, x.end))
    }

    /// Before `i` (state at now) predicts against `j`: if either is inside
    /// an exact window and their lines come within reach before it ends,
    /// the window(s) are demoted. `Ok(true)`: the pair needs no prediction
    /// here (a demoted member, whose cluster step at now predicts it).
    pub(crate) fn check_windows(&mut self, i: u32, j: u32) -> Result<bool, Error> {
        let (wi, wj) = (self.window_of[i as usize], self.window_of[j as usize]);
        if wi == NONE && wj == NONE {
            return Ok(false);
        }
        if wi == wj {
            // Partners: predicted from the end of the contact on.
            let end = self.windows[wi as usize]
                .as_ref()
                .map_or(self.now, |w| w.end);
            let (pi, pj) = (self.position_at(i, self.now), self.position_at(j, self.now));
            let (vi, vj) = (
                self.particles[i as usize].vel,
                self.particles[j as usize].vel,
            );
            if let Some(t) = self.partner_touch(&pi, &vi, &pj, &vj, end) {
                let event =
                    Event::pair_touch(t, i, self.calendar.stamp(i), j, self.calendar.stamp(j));
                self.push(event)?;
            }
            return Ok(true);
        }
        let (mut margin, mut until) = (0.0, f64::NEG_INFINITY);
        for (w, x) in [(wi, i), (wj, j)] {
            if let Some(window) = self.windows.get(w as usize).and_then(|x| x.as_ref()) {
                margin += window.margin;
                until = until.max(window.end);
            } else {
                // The other may be a quiet member, straying from its line
                // by its cluster's margin (review, session 5).
                let (quiet, quiet_end) = self.quiet_margin(x);
                margin += quiet;
                until = until.max(quiet_end);
            }
        }
        let now = self.now;
        let d = self
            .boundaries
            .minimum_image(self.position_at(j, now) - self.position_at(i, now));
        let v = self.particles[j as usize].vel - self.particles[i as usize].vel;
        let reach = self.sigma + margin;
        let mut near = false;
        self.for_each_image(&d, |d| {
            near |= reach_time(d, &v, reach).is_some_and(|delay| now + delay <= until);
        });
        if !near {
            return Ok(false);
        }
        for w in [wi, wj] {
            if w != NONE {
                self.demote(w)?;
            }
        }
        Ok(true)
    }

    /// Ends window `slot` now: its members go onto their exact states at
    /// now and the contact continues as a resolved cluster, stepped at now.
    pub(crate) fn demote(&mut self, slot: u32) -> Result<(), Error> {
        let Some(w) = self.windows[slot as usize].take() else {
            return Ok(());
        };
        self.free_windows.push(slot);
        self.window_of[w.a as usize] = NONE;
        self.window_of[w.b as usize] = NONE;
        self.stats.exact_demoted += 1;
        let now = self.now;
        let elapsed = now - w.start;
        // A stepped contact continues from its current drift: its last kick
        // is the contact's.
        let (point, kick) = if self.stepped_pairs {
            let (point, kick) = self
                .stepped_point(&w.separation, &w.velocity, &w.centre_velocity, elapsed)
                .ok_or_else(|| {
                    Error::Internal("a stepped contact integrated differently".into())
                })?;
            (point, Some(kick))
        } else {
            let point = self
                .window_point(&w)
                .expect("windows exist only with a binary operator");
            (point, None)
        };
        for (m, pos, vel) in w.members_at(&point, elapsed) {
            self.restart(m, pos, vel);
        }
        self.virial += point.virial_so_far;
        let slot = self.new_cluster(w.a, Some(w.b));
        let mut contact = self.contact(
            w.a,
            Partner::Particle(w.b),
            w.orbit.normal_speed,
            w.velocity.norm(),
            2,
        );
        contact.opened = w.start;
        contact.peak_overlap = point.peak_so_far;
        if let Some(kick) = kick {
            contact.last_kick = w.start + kick.elapsed;
            contact.kick_force = kick.force;
            contact.kick_virial = kick.pair_virial;
            contact.planned_end = contact.last_kick + kick.dt;
        }
        self.member_of[w.a as usize] = slot;
        self.member_of[w.b as usize] = slot;
        self.link(w.a, Partner::Particle(w.b))?;
        if let Some(c) = self.clusters[slot as usize].as_mut() {
            c.contacts.push(contact);
        }
        self.stats.largest_cluster = self.stats.largest_cluster.max(2);
        if let Some(kick) = kick {
            // The resolved path's cluster at this instant, mid-drift: its
            // next step is the end of the current drift (no cut: a drift cut
            // short leaves the members where the full half-kick took them,
            // an error second order in dt but with a large constant near the
            // peak, notes/hybrid.md "Session 13"); not before now, which
            // the relative and the absolute clocks may round to either side
            // of. The event at now only predicts that drift (see
            // `EventEngine::process`): demotions happen inside other
            // predictions and steps, which must not be re-entered.
            if let Some(c) = self.clusters[slot as usize].as_mut() {
                c.next_step = contact_end_of_drift(now, w.start, &kick);
            }
        }
        self.schedule(slot, now)
    }

    /// Demotes every open window (before anything that changes every line).
    pub(crate) fn demote_all(&mut self) -> Result<(), Error> {
        for slot in 0..self.windows.len() as u32 {
            if self.windows[slot as usize].is_some() {
                self.demote(slot)?;
            }
        }
        Ok(())
    }

    /// The closing event of a window at its end: records the contact.
    pub(crate) fn close_window(&mut self, a: u32, b: u32) -> Result<(), Error> {
        let slot = self.window_of[a as usize];
        let valid = slot != NONE
            && self.window_of[b as usize] == slot
            && self.windows[slot as usize]
                .as_ref()
                .is_some_and(|w| w.a == a && w.b == b);
        if !valid {
            self.stats.rejected += 1;
            return Ok(());
        }
        let w = self.windows[slot as usize].take().expect("checked");
        self.free_windows.push(slot);
        self.window_of[a as usize] = NONE;
        self.window_of[b as usize] = NONE;
        self.virial += w.orbit.virial;
        let offset = self.time() - self.now;
        self.records.push(ContactRecord {
            start: offset + w.start,
            end: offset + w.end,
            impact_speed: w.orbit.normal_speed,
            peak_overlap: w.orbit.peak_overlap,
            largest_cluster: 2,
            wall: false,
            particle: a,
            partner: crate::observe::Partner::Particle(b),
        });
        Ok(())
    }

    /// [`EventEngine::set_audit`]: the members' velocities along the orbit
    /// of a contact (relative state `d`, `v` at the touch, centre-of-mass
    /// velocity `centre`), sampled, within the speed bound.
    fn audit_orbit(
        &self,
        orbit: &Orbit,
        vertices: &[Vertex],
        d: &Vec3,
        v: &Vec3,
        centre: &Vec3,
    ) -> Result<(), Error> {
        let velocities: Vec<Vec3> = match self.scatterer.as_ref() {
            Some(s) => (0..=32)
                .map(|k| {
                    s.state_at(orbit, d, v, orbit.duration * f64::from(k) / 32.0)
                        .velocity
                })
                .collect(),
            None => vertices.iter().map(|x| x.velocity).collect(),
        };
        for velocity in velocities {
            let half = velocity * 0.5;
            let fastest = (centre - half).norm().max((centre + half).norm());
            if fastest > self.speed_bound() {
                return Err(Error::Internal(format!(
                    "audit: an exact contact's member moves at {fastest:e} m/s, above the speed bound {:e} m/s",
                    self.speed_bound()
                )));
            }
        }
        Ok(())
    }

    /// The relative state of window `w`'s contact at now.
    pub(crate) fn window_point(&self, w: &Window) -> Option<OrbitPoint> {
        let elapsed = self.now - w.start;
        if self.stepped_pairs {
            return self
                .stepped_point(&w.separation, &w.velocity, &w.centre_velocity, elapsed)
                .map(|(point, _)| point);
        }
        let s = self.scatterer.as_ref()?;
        Some(s.state_at(&w.orbit, &w.separation, &w.velocity, elapsed))
    }

    /// Puts `m` on the line through `pos` [m] with velocity `vel` [m/s] at
    /// now: its cell, and its old events stale.
    fn restart(&mut self, m: u32, pos: Vec3, vel: Vec3) {
        let p = &mut self.particles[m as usize];
        p.pos = pos;
        p.vel = vel;
        p.time = self.now;
        self.note_speed_of(m);
        self.rebin(m);
        self.calendar.invalidate(m);
    }

    /// Σ over open windows of (elastic energy now [J], virial so far [J s]).
    pub(crate) fn window_totals(&self) -> (f64, f64) {
        let law = self.constants.pair;
        let mut total = (0.0, 0.0);
        for w in self.windows.iter().flatten() {
            if let Some(p) = self.window_point(w) {
                total.0 += law.energy(p.overlap);
                total.1 += p.virial_so_far;
            }
        }
        total
    }
}
