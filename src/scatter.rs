//! Exact outcome of an isolated binary Hertz contact (DESIGN.md §3, "beyond
//! the card"): the relative coordinate of two identical frictionless spheres
//! is a central-force scattering problem in the Hertz potential, so its
//! duration, deflection, peak overlap and virial follow from quadratures.
//!
//! Relative coordinate r = r_b − r_a, relative velocity v = v_b − v_a,
//! reduced mass μ (the law's), touch distance σ = 2R, overlap δ = σ − |r|.
//! At the touch |r| = σ with normal approach speed v_n = −v·r̂ > 0 and
//! tangential speed v_t; the specific angular momentum h = σ v_t and the
//! energy are conserved, so the radial motion obeys
//!
//!   ṙ² = g(r) = v² − h²/r² − c δ^{5/2},   c = 4k / (5μ)
//!
//! (½ μ ṙ² + μ h² / (2 r²) + (2/5) k δ^{5/2} = ½ μ v²). The deepest point r_m
//! (peak overlap δ_m = σ − r_m) is the root of g; the orbit is symmetric
//! about it. With r = r_m + δ_m w, w ∈ [0, 1], the radicand factors without
//! cancellation as g = w G(w),
//!
//!   G(w) = h² δ_m (r + r_m) / (r² r_m²) + c δ_m^{5/2} P(s) / (1 + s),
//!   s = sqrt(1 − w),  P(s) = 1 + s + s² + s³ + s⁴,
//!
//! and the substitution w = w_x sin²θ turns every integral from r_m to
//! r_m + δ_m w_x into ∫₀^{π/2} 2 δ_m sqrt(w_x) cos θ f(r) / sqrt(G) dθ with an
//! analytic integrand (f = 1 for time, h/r² for the swept angle, r k δ^{3/2}
//! for the virial), which Gauss–Legendre integrates to round-off with a few
//! dozen nodes. The head-on case reproduces t_c = C_H δ_m / v_n
//! ([`crate::hertz::DURATION_CONSTANT`]); the tests check that and the
//! agreement with a finely resolved integration of the same orbit.
//!
//! Units: SI (m, s, m/s, J s for the virial ∫ r F dt).

use crate::Vec3;
use crate::hertz::ContactLaw;
use crate::quadrature::GaussLegendre;

/// Quadrature nodes on θ ∈ [0, π/2] [–]. 20 reproduce a 96-node rule to
/// 2e-14 relative over the tested range of speeds and impact parameters
/// (16 still do, 12 do not: tests).
pub const ORBIT_NODES: usize = 20;

/// One node of the rule on θ ∈ [0, π/2]: sin²θ, and cos θ × weight.
#[derive(Debug, Clone, Copy)]
struct Node {
    sin2: f64,
    cos_weight: f64,
}

/// Nodes summed side by side in [`Scatterer::integrals`] (independent
/// partial sums, so the compiler can use vector square roots) [–].
const LANES: usize = 4;

/// Solver of isolated pair contacts for one contact law and touch distance.
#[derive(Debug, Clone)]
pub struct Scatterer {
    law: ContactLaw,
    sigma: f64,
    /// c = 4k / (5μ) [m^-1/2 s^-2].
    c: f64,
    nodes: Vec<Node>,
}

/// Everything about one isolated contact that is fixed at its touch.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Orbit {
    /// Normal approach speed at the touch [m/s].
    pub normal_speed: f64,
    /// Tangential relative speed at the touch [m/s].
    pub tangential_speed: f64,
    /// Peak overlap δ_m \[m].
    pub peak_overlap: f64,
    /// Contact duration \[s].
    pub duration: f64,
    /// Angle the relative coordinate sweeps during the contact \[rad].
    pub angle: f64,
    /// Pair virial of the whole contact, ∫ |r| F dt [J s].
    pub virial: f64,
}

/// The relative state of a contact at some time inside it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OrbitPoint {
    /// Relative position r_b − r_a \[m] (|r| ≤ σ).
    pub separation: Vec3,
    /// Relative velocity v_b − v_a [m/s].
    pub velocity: Vec3,
    /// Overlap now \[m].
    pub overlap: f64,
    /// Largest overlap so far \[m].
    pub peak_so_far: f64,
    /// Virial since the touch, ∫ |r| F dt [J s].
    pub virial_so_far: f64,
}

/// Touch state in the orbit's plane: r̂ at the touch and the unit vector of
/// the tangential velocity (zero for a head-on contact).
#[derive(Debug, Clone, Copy)]
struct Plane {
    radial: Vec3,
    tangential: Vec3,
}

impl Scatterer {
    /// Solver for `law` (pair law: μ = m/2) at touch distance `sigma` \[m].
    pub fn new(law: ContactLaw, sigma: f64) -> Self {
        Self::with_nodes(law, sigma, ORBIT_NODES)
    }

    /// The same with an `n`-node rule (the tests compare orders).
    pub fn with_nodes(law: ContactLaw, sigma: f64, n: usize) -> Self {
        let rule = GaussLegendre::new(n);
        let quarter = 0.25 * std::f64::consts::PI;
        let mut nodes = rule
            .nodes
            .iter()
            .zip(&rule.weights)
            .map(|(&x, &w)| {
                let theta = quarter * (x + 1.0);
                let s = theta.sin();
                Node {
                    sin2: s * s,
                    cos_weight: theta.cos() * w * quarter,
                }
            })
            .collect::<Vec<_>>();
        // Padded to whole groups of lanes with nodes of zero weight.
        while nodes.len() % LANES != 0 {
            nodes.push(Node {
                sin2: 0.0,
                cos_weight: 0.0,
            });
        }
        Self {
            law,
            sigma,
            c: 0.8 * law.stiffness / law.reduced_mass,
            nodes,
        }
    }

    /// Touch distance σ \[m].
    pub fn sigma(&self) -> f64 {
        self.sigma
    }

    /// Peak overlap δ_m \[m]: the root of c δ^{5/2} + v_t² δ (2σ − δ)/(σ − δ)² = v_n²,
    /// by Newton's method from the head-on overlap (the function is convex
    /// and increasing, so the iterates fall monotonically onto the root).
    pub fn peak_overlap(&self, normal_speed: f64, tangential_speed: f64) -> f64 {
        let (vn2, vt2, s) = (
            normal_speed * normal_speed,
            tangential_speed * tangential_speed,
            self.sigma,
        );
        let mut d = (vn2 / self.c).powf(0.4);
        let positive = d > 0.0;
        if vt2 == 0.0 || !positive {
            return d;
        }
        for _ in 0..200 {
            let rest = s - d;
            let f = self.c * d * d * d.sqrt() + vt2 * d * (2.0 * s - d) / (rest * rest) - vn2;
            if f <= 0.0 {
                break;
            }
            let df = 2.5 * self.c * d * d.sqrt() + vt2 * 2.0 * s * s / (rest * rest * rest);
            let step = f / df;
            d -= step;
            if step <= 1e-16 * d {
                break;
            }
        }
        d
    }

    /// (time, angle, virial) from the deepest point out to reduced depth
    /// `wx` ∈ [0, 1] (w = 1: the touch sphere).
    fn integrals(&self, h: f64, peak: f64, wx: f64) -> (f64, f64, f64) {
        let (s, c, k) = (self.sigma, self.c, self.law.stiffness);
        let rm = s - peak;
        let a = h * h * peak / (rm * rm);
        let b = c * peak * peak * peak.sqrt();
        let scale = 2.0 * peak * wx.sqrt();
        let mut sums = [[0.0f64; LANES]; 3];
        for group in self.nodes.chunks_exact(LANES) {
            for (l, node) in group.iter().enumerate() {
                let w = wx * node.sin2;
                let q = (1.0 - w).sqrt();
                let depth = peak * q * q;
                let r = s - depth;
                let p = 1.0 + q * (1.0 + q * (1.0 + q * (1.0 + q)));
                let g = a * (r + rm) / (r * r) + b * p / (1.0 + q);
                let dt = node.cos_weight / g.sqrt();
                sums[0][l] += dt;
                sums[1][l] += dt * h / (r * r);
                sums[2][l] += dt * r * k * depth * depth.sqrt();
            }
        }
        let [time, angle, virial] = sums.map(|x| x.iter().sum::<f64>());
        (time * scale, angle * scale, virial * scale)
    }

    /// The orbit of a contact touching with normal speed `normal_speed` > 0
    /// and tangential speed `tangential_speed` ≥ 0 [m/s].
    pub fn orbit(&self, normal_speed: f64, tangential_speed: f64) -> Orbit {
        let peak = self.peak_overlap(normal_speed, tangential_speed);
        let h = self.sigma * tangential_speed;
        let (time, angle, virial) = self.integrals(h, peak, 1.0);
        Orbit {
            normal_speed,
            tangential_speed,
            peak_overlap: peak,
            duration: 2.0 * time,
            angle: 2.0 * angle,
            virial: 2.0 * virial,
        }
    }

    fn plane(separation: &Vec3, velocity: &Vec3) -> (Plane, f64, f64) {
        let radial = separation / separation.norm();
        let vr = velocity.dot(&radial);
        let tangent = velocity - radial * vr;
        let vt = tangent.norm();
        let tangential = if vt > 0.0 {
            tangent / vt
        } else {
            Vec3::zeros()
        };
        (Plane { radial, tangential }, -vr, vt)
    }

    /// The contact that starts from relative position `separation` (|r| = σ
    /// to round-off) and relative velocity `velocity` (approaching), and
    /// its relative state when it ends. `None` unless the pair approaches.
    pub fn collide(&self, separation: &Vec3, velocity: &Vec3) -> Option<(Orbit, Vec3, Vec3)> {
        let (plane, vn, vt) = Self::plane(separation, velocity);
        let approaching = vn > 0.0;
        if !approaching || !vt.is_finite() {
            return None;
        }
        let orbit = self.orbit(vn, vt);
        if !(orbit.duration.is_finite() && orbit.angle.is_finite()) {
            return None;
        }
        let (sin, cos) = orbit.angle.sin_cos();
        let radial = plane.radial * cos + plane.tangential * sin;
        let normal = plane.tangential * cos - plane.radial * sin;
        Some((orbit, radial * self.sigma, radial * vn + normal * vt))
    }

    /// Relative state `elapsed` \[s] after the touch (0 ≤ elapsed ≤
    /// duration) of the contact that touched at (`separation`, `velocity`)
    /// and follows `orbit`.
    pub fn state_at(
        &self,
        orbit: &Orbit,
        separation: &Vec3,
        velocity: &Vec3,
        elapsed: f64,
    ) -> OrbitPoint {
        let (plane, _, _) = Self::plane(separation, velocity);
        let half = 0.5 * orbit.duration;
        let elapsed = elapsed.clamp(0.0, orbit.duration);
        let outgoing = elapsed > half;
        let target = (elapsed - half).abs();
        let peak = orbit.peak_overlap;
        let h = self.sigma * orbit.tangential_speed;
        // T(u) = time from the deepest point to w = u², increasing in u:
        // regula falsi (Illinois) on u ∈ [0, 1].
        let time_to = |u: f64| self.integrals(h, peak, u * u).0;
        let (mut lo, mut hi) = (0.0f64, 1.0f64);
        let (mut f_lo, mut f_hi) = (-target, half - target);
        let mut u = 1.0;
        if f_hi > 0.0 && target > 0.0 {
            let mut side = 0i8;
            for _ in 0..100 {
                u = (lo * f_hi - hi * f_lo) / (f_hi - f_lo);
                if !(u > lo && u < hi) {
                    u = 0.5 * (lo + hi);
                }
                let f = time_to(u) - target;
                if f == 0.0 || hi - lo < 1e-16 {
                    break;
                }
                if f < 0.0 {
                    lo = u;
                    f_lo = f;
                    if side == -1 {
                        f_hi *= 0.5;
                    }
                    side = -1;
                } else {
                    hi = u;
                    f_hi = f;
                    if side == 1 {
                        f_lo *= 0.5;
                    }
                    side = 1;
                }
            }
        } else if target == 0.0 {
            u = 0.0;
        }
        let w = u * u;
        let (_, angle, virial) = self.integrals(h, peak, w);
        let q = (1.0 - w).sqrt();
        let overlap = peak * q * q;
        let r = self.sigma - overlap;
        let rm = self.sigma - peak;
        let p = 1.0 + q * (1.0 + q * (1.0 + q * (1.0 + q)));
        let g = h * h * peak / (rm * rm) * (r + rm) / (r * r)
            + self.c * peak * peak * peak.sqrt() * p / (1.0 + q);
        let radial_speed = u * g.sqrt();
        let (phi, rate, virial_so_far, peak_so_far) = if outgoing {
            (
                0.5 * orbit.angle + angle,
                radial_speed,
                0.5 * orbit.virial + virial,
                peak,
            )
        } else {
            (
                0.5 * orbit.angle - angle,
                -radial_speed,
                0.5 * orbit.virial - virial,
                overlap,
            )
        };
        let (sin, cos) = phi.sin_cos();
        let e_r = plane.radial * cos + plane.tangential * sin;
        let e_t = plane.tangential * cos - plane.radial * sin;
        OrbitPoint {
            separation: e_r * r,
            velocity: e_r * rate + e_t * (h / r),
            overlap,
            peak_so_far,
            virial_so_far,
        }
    }

    /// Calls `f(elapsed, separation)` at 2 n + 1 instants of the contact
    /// that touched at (`separation`, `velocity`) and follows `orbit`, in
    /// time order from the touch (elapsed 0) to the end (elapsed = duration):
    /// the points of reduced depth w = (k/n)², k = n … 0 … n, on the way in
    /// and out (one quadrature per depth, no root finding). `n` ≤ 32.
    pub fn for_each_sample(
        &self,
        orbit: &Orbit,
        separation: &Vec3,
        velocity: &Vec3,
        n: usize,
        mut f: impl FnMut(f64, Vec3),
    ) {
        let n = n.clamp(1, 32);
        let (plane, _, _) = Self::plane(separation, velocity);
        let half = 0.5 * orbit.duration;
        let h = self.sigma * orbit.tangential_speed;
        let peak = orbit.peak_overlap;
        let mut table = [(0.0f64, 0.0f64, 0.0f64); 33];
        for (k, entry) in table.iter_mut().enumerate().take(n + 1) {
            let u = k as f64 / n as f64;
            let w = u * u;
            let (time, angle, _) = if k == 0 {
                (0.0, 0.0, 0.0)
            } else {
                self.integrals(h, peak, w)
            };
            *entry = (time, angle, self.sigma - peak * (1.0 - w));
        }
        let mut point = |k: usize, outgoing: bool| {
            let (time, angle, r) = table[k];
            let (elapsed, phi) = if outgoing {
                (half + time, 0.5 * orbit.angle + angle)
            } else {
                (half - time, 0.5 * orbit.angle - angle)
            };
            let (sin, cos) = phi.sin_cos();
            f(elapsed, (plane.radial * cos + plane.tangential * sin) * r);
        };
        for k in (0..=n).rev() {
            point(k, false);
        }
        for k in 1..=n {
            point(k, true);
        }
    }

    /// Elastic energy (2/5) k δ^{5/2} \[J] at overlap `overlap` \[m].
    pub fn energy(&self, overlap: f64) -> f64 {
        self.law.energy(overlap)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::hertz::DURATION_CONSTANT;

    fn scatterer() -> Scatterer {
        // Soft spheres of radius 1 mm (SI): at 1 m/s the peak overlap is
        // 1 % of 2R, so the curvature of the orbit matters.
        let law = ContactLaw::pair(1e-3, 4.0e-6, 1.0e8, 0.23);
        Scatterer::new(law, 2e-3)
    }

    /// Velocity-Verlet integration of the relative coordinate through the
    /// contact with `steps` steps per head-on duration; returns (duration,
    /// final separation, final velocity, peak overlap).
    fn resolved(s: &Scatterer, d: Vec3, v: Vec3, steps: f64) -> (f64, Vec3, Vec3, f64) {
        let law = s.law;
        let force = |r: &Vec3| {
            let n = r.norm();
            let overlap = s.sigma - n;
            r * (law.force(overlap) / (law.reduced_mass * n))
        };
        let vn = -v.dot(&d) / d.norm();
        let dt = law.duration(vn) / steps;
        let (mut r, mut u, mut t, mut peak) = (d, v, 0.0, 0.0f64);
        let mut a = force(&r);
        loop {
            let u_half = u + a * (0.5 * dt);
            let r_next = r + u_half * dt;
            if r_next.norm() >= s.sigma && t > 0.0 {
                // Exact crossing of the straight drift line with the sphere.
                let tc = crate::event::predict::separation_time(&r, &u_half, s.sigma)
                    .unwrap_or(dt)
                    .min(dt);
                return (t + tc, r + u_half * tc, u_half, peak);
            }
            r = r_next;
            a = force(&r);
            u = u_half + a * (0.5 * dt);
            t += dt;
            peak = peak.max(s.sigma - r.norm());
        }
    }

    #[test]
    fn head_on_matches_the_hertz_duration() {
        let s = scatterer();
        for vn in [1e-3, 0.1, 1.0, 10.0] {
            let o = s.orbit(vn, 0.0);
            let peak = s.law.peak_overlap(vn);
            assert!((o.peak_overlap / peak - 1.0).abs() < 1e-14, "{o:?}");
            let expected = DURATION_CONSTANT * peak / vn;
            assert!(
                (o.duration / expected - 1.0).abs() < 1e-13,
                "{o:?} {expected}"
            );
            assert_eq!(o.angle, 0.0);
        }
    }

    #[test]
    fn the_rule_is_converged() {
        let law = scatterer().law;
        let (a, b) = (
            Scatterer::with_nodes(law, 2e-3, ORBIT_NODES),
            Scatterer::with_nodes(law, 2e-3, 96),
        );
        for (vn, vt) in [
            (1.0, 0.0),
            (1.0, 1.0),
            (0.1, 3.0),
            (1e-3, 1.0),
            (1e-6, 1.0),
            (5.0, 0.2),
        ] {
            let (x, y) = (a.orbit(vn, vt), b.orbit(vn, vt));
            for (p, q) in [
                (x.duration, y.duration),
                (x.angle, y.angle),
                (x.virial, y.virial),
            ] {
                assert!(
                    (p - q).abs() <= 2e-14 * q.abs().max(1e-300),
                    "{vn} {vt}: {x:?} {y:?}"
                );
            }
        }
    }

    #[test]
    fn oblique_contacts_agree_with_a_resolved_integration() {
        let s = scatterer();
        let d = Vec3::new(2e-3, 0.0, 0.0);
        for (vn, vt) in [
            (1.0, 0.0),
            (1.0, 0.5),
            (0.3, 2.0),
            (2.0, 0.05),
            (0.05, 1.0),
            (20.0, 10.0),
        ] {
            let v = Vec3::new(-vn, vt, 0.3 * vt);
            let (vn, vt) = (vn, vt * (1.0f64 + 0.09).sqrt());
            let (orbit, d1, v1) = s.collide(&d, &v).expect("approaching");
            assert!((orbit.normal_speed - vn).abs() < 1e-15 * vn.max(1.0));
            assert!((orbit.tangential_speed - vt).abs() < 1e-14 * vt.max(1.0));
            // Energy, angular momentum and |r| = σ at the end, to round-off.
            assert!((v1.norm() / v.norm() - 1.0).abs() < 1e-14);
            assert!((d1.cross(&v1) - d.cross(&v)).norm() <= 1e-14 * d.cross(&v).norm().max(1e-18));
            assert!((d1.norm() / s.sigma - 1.0).abs() < 1e-15);
            let (t, r, u, peak) = resolved(&s, d, v, 20_000.0);
            let scale = orbit.duration;
            assert!(
                (t - orbit.duration).abs() < 1e-6 * scale,
                "{vn} {vt}: {t} vs {orbit:?}"
            );
            assert!(
                (r - d1).norm() < 1e-6 * s.sigma,
                "{vn} {vt}: {r:?} vs {d1:?}"
            );
            assert!(
                (u - v1).norm() < 1e-6 * v.norm(),
                "{vn} {vt}: {u:?} vs {v1:?}"
            );
            assert!(
                (peak / orbit.peak_overlap - 1.0).abs() < 1e-6,
                "{peak} {orbit:?}"
            );
            let swept = d.angle(&r);
            assert!(
                (swept - orbit.angle).abs() < 1e-6 * orbit.angle.max(1e-9),
                "{swept} {orbit:?}"
            );
        }
    }

    #[test]
    fn states_inside_the_contact_conserve_energy_and_end_where_the_contact_ends() {
        let s = scatterer();
        let d = Vec3::new(0.0, 2e-3, 0.0);
        let v = Vec3::new(0.4, -1.0, 0.1);
        let (orbit, d1, v1) = s.collide(&d, &v).expect("approaching");
        let energy = 0.5 * s.law.reduced_mass * v.norm_squared();
        let l = d.cross(&v);
        let mut last_virial = 0.0;
        for k in 0..=20 {
            let t = orbit.duration * f64::from(k) / 20.0;
            let p = s.state_at(&orbit, &d, &v, t);
            let e = 0.5 * s.law.reduced_mass * p.velocity.norm_squared() + s.energy(p.overlap);
            assert!((e / energy - 1.0).abs() < 1e-12, "{k}: {e} vs {energy}");
            assert!((p.separation.cross(&p.velocity) - l).norm() < 1e-12 * l.norm());
            assert!(p.virial_so_far >= last_virial - 1e-18 * orbit.virial);
            last_virial = p.virial_so_far;
            assert!((p.separation.norm() - (s.sigma - p.overlap)).abs() < 1e-15 * s.sigma);
        }
        let start = s.state_at(&orbit, &d, &v, 0.0);
        assert!((start.separation - d).norm() < 1e-12 * s.sigma);
        assert!((start.velocity - v).norm() < 1e-9 * v.norm());
        let end = s.state_at(&orbit, &d, &v, orbit.duration);
        assert!((end.separation - d1).norm() < 1e-12 * s.sigma);
        assert!((end.velocity - v1).norm() < 1e-9 * v.norm());
        assert!((end.virial_so_far / orbit.virial - 1.0).abs() < 1e-12);
        let mid = s.state_at(&orbit, &d, &v, 0.5 * orbit.duration);
        assert!((mid.overlap / orbit.peak_overlap - 1.0).abs() < 1e-9);
        // Against the resolved integration stopped half-way.
        let (_, _, _, peak) = resolved(&s, d, v, 20_000.0);
        assert!((peak / mid.peak_so_far - 1.0).abs() < 1e-6);
    }

    #[test]
    fn samples_follow_the_orbit_in_time_order() {
        let s = scatterer();
        let d = Vec3::new(0.0, 0.0, 2e-3);
        let v = Vec3::new(0.7, 0.0, -1.0);
        let (orbit, d1, _) = s.collide(&d, &v).expect("approaching");
        let mut points = Vec::new();
        s.for_each_sample(&orbit, &d, &v, 12, |t, r| points.push((t, r)));
        assert_eq!(points.len(), 25);
        assert_eq!(points[0].0, 0.0);
        assert!((points[0].1 - d).norm() < 1e-15 * s.sigma);
        assert!((points[24].0 - orbit.duration).abs() < 1e-15 * orbit.duration);
        assert!((points[24].1 - d1).norm() < 1e-12 * s.sigma);
        for w in points.windows(2) {
            assert!(w[1].0 > w[0].0, "time order");
        }
        for &(t, r) in &points {
            let p = s.state_at(&orbit, &d, &v, t);
            assert!(
                (p.separation - r).norm() < 1e-10 * s.sigma,
                "{t}: {r:?} vs {p:?}"
            );
        }
    }

    #[test]
    fn oblique_durations_match_the_recorded_integration() {
        // notes/hybrid.md, "Measurements": on the paper's material at 2 m/s
        // an independent fine integration found the oblique contact shorter
        // than t_c(v_n) by 0.17 %, 0.79 % and 3.1 % at offsets 0.5 R, R, 1.6 R.
        let constants = crate::material::Material::default().constants();
        let r = constants.radius;
        let s = Scatterer::new(constants.pair, 2.0 * r);
        for (offset, shorter) in [(0.5, 0.17e-2), (1.0, 0.79e-2), (1.6, 3.1e-2)] {
            let b = offset * r / (2.0 * r);
            let (vn, vt) = (2.0 * (1.0 - b * b).sqrt(), 2.0 * b);
            let o = s.orbit(vn, vt);
            let found = 1.0 - o.duration / constants.pair.duration(vn);
            let tolerance = if offset < 1.5 { 0.006e-2 } else { 0.06e-2 };
            assert!(
                (found - shorter).abs() < tolerance,
                "offset {offset} R: {found:e}"
            );
        }
    }

    #[test]
    fn grazing_contacts_are_shallow_and_short() {
        let s = scatterer();
        let o = s.orbit(1e-6, 1.0);
        // Centrifugal balance: δ ≈ v_n² σ / (2 v_t²).
        let estimate = 1e-12 * s.sigma / 2.0;
        assert!((o.peak_overlap / estimate - 1.0).abs() < 1e-3, "{o:?}");
        assert!(o.duration.is_finite() && o.duration > 0.0);
        assert!(
            s.collide(&Vec3::new(2e-3, 0.0, 0.0), &Vec3::new(1.0, 1.0, 0.0))
                .is_none()
        );
    }
}
