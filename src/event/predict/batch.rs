//! Touch times of many candidate pairs at once: the hard-mode hot loop.
//!
//! One prediction of a particle tests 10–30 neighbours. Done one at a time
//! ([`super::touch_time_squared`] per neighbour), every test is a chain of
//! dependent scalar operations around a square root and a division, and the
//! loop body spills registers. Here the caller gathers each candidate's
//! relative position and velocity (advanced to the common time and
//! minimum-imaged, scalar code whose branches are predictable) into
//! structure-of-arrays buffers ([`TouchBatch::push`]); [`TouchBatch::flush`]
//! then solves them in groups of [`LANES`] with straight-line code the
//! compiler turns into packed SIMD arithmetic, and folds the results in the
//! order they were pushed. (Advancing and imaging inside the lanes as well
//! was measured slower on baseline x86-64: `notes/event_speed.md`,
//! session 7.)
//!
//! Every lane performs the operations of [`super::touch_time_squared`] in
//! the same order, without fused multiply-adds (Rust never contracts
//! `a * b + c`), so each time is the same bit for bit as the scalar query;
//! `tests` below check it on random and edge-case input.

use crate::Vec3;

/// Candidates a batch holds before the caller must flush it.
pub const BATCH: usize = 32;

/// Candidates solved per group (the unrolled inner loop).
pub const LANES: usize = 4;

const GROUPS: usize = BATCH / LANES;

/// Gathered candidate pairs of one particle (see the module docs):
/// relative positions [m] and velocities [m/s] at the common time, partner
/// ids, and after solving the absolute touch times [s].
#[derive(Debug, Clone)]
pub struct TouchBatch {
    d: [[f64; BATCH]; 3],
    v: [[f64; BATCH]; 3],
    times: [f64; BATCH],
    ids: [u32; BATCH],
    len: usize,
}

impl Default for TouchBatch {
    fn default() -> Self {
        Self {
            d: [[0.0; BATCH]; 3],
            v: [[0.0; BATCH]; 3],
            times: [0.0; BATCH],
            ids: [0; BATCH],
            len: 0,
        }
    }
}

/// A group of [`LANES`] values.
type Lanes = [f64; LANES];

impl TouchBatch {
    /// Adds partner `id` at relative position `d` [m] and relative velocity
    /// `v` [m/s] (partner minus owner, minimum-imaged, at the common time).
    /// Returns whether the batch is now full: the caller must then
    /// [`Self::flush`] before the next push.
    #[inline(always)]
    pub fn push(&mut self, id: u32, d: &Vec3, v: &Vec3) -> bool {
        // The mask keeps the index provably in range (no bounds check);
        // `len < BATCH` holds whenever the caller flushed a full batch.
        debug_assert!(self.len < BATCH, "push on a full batch (flush first)");
        let k = self.len & (BATCH - 1);
        for a in 0..3 {
            self.d[a][k] = d[a];
            self.v[a][k] = v[a];
        }
        self.ids[k] = id;
        self.len = k + 1;
        self.len == BATCH
    }

    /// Solves the gathered candidates: `now` [s] plus the touch delay of
    /// [`super::touch_time_squared`] with squared touch distance
    /// `sigma_squared` [m²], NaN where that query gives `None`.
    #[inline(always)]
    fn solve(&mut self, sigma_squared: f64, now: f64) {
        let groups = self.len.div_ceil(LANES).min(GROUPS);
        for g in 0..groups {
            let range = g * LANES..(g + 1) * LANES;
            let lane = |x: &[f64; BATCH]| -> Lanes {
                let mut out = [0.0; LANES];
                out.copy_from_slice(&x[range.clone()]);
                out
            };
            // Lanes past `len` hold stale but harmless values.
            let d = [lane(&self.d[0]), lane(&self.d[1]), lane(&self.d[2])];
            let v = [lane(&self.v[0]), lane(&self.v[1]), lane(&self.v[2])];
            let out = touch_lanes(&d, &v, sigma_squared, now);
            self.times[range].copy_from_slice(&out);
        }
    }

    /// Solves the batch (squared touch distance `sigma_squared` [m²],
    /// common time `now` [s]), folds every touch at or before `limit` [s]
    /// in the order the candidates were pushed, and empties the batch.
    /// With `earliest_only` a touch replaces `best` (time [s], partner) if
    /// it comes first, a tie going to the lower partner id (the order of
    /// `Event`); otherwise every such touch is appended to `touches`.
    #[inline(always)]
    pub fn flush(
        &mut self,
        sigma_squared: f64,
        now: f64,
        limit: f64,
        earliest_only: bool,
        best: &mut (f64, u32),
        touches: &mut Vec<(f64, u32)>,
    ) {
        if self.len == 0 {
            return;
        }
        self.solve(sigma_squared, now);
        let n = self.len.min(BATCH);
        let found = self.times[..n].iter().zip(&self.ids[..n]);
        if earliest_only {
            for (&t, &j) in found {
                // NaN (no touch) fails every comparison.
                if t <= limit && (t < best.0 || (t == best.0 && j < best.1)) {
                    *best = (t, j);
                }
            }
        } else {
            for (&t, &j) in found {
                if t <= limit {
                    touches.push((t, j));
                }
            }
        }
        self.len = 0;
    }
}

/// Applies `f` lane by lane: one packed operation per step, as the
/// compiler sees a fixed-length loop over independent lanes.
#[inline(always)]
fn map<const K: usize>(args: [&Lanes; K], f: impl Fn([f64; K]) -> f64) -> Lanes {
    let mut out = [0.0; LANES];
    for l in 0..LANES {
        out[l] = f(args.map(|a| a[l]));
    }
    out
}

/// Each lane: `now` + [`super::touch_time_squared`]`(d, v, sigma_squared)`,
/// NaN for `None`, with the same operations in the same order.
#[inline(always)]
fn touch_lanes(d: &[Lanes; 3], v: &[Lanes; 3], sigma_squared: f64, now: f64) -> Lanes {
    let dot = |a: &[Lanes; 3], b: &[Lanes; 3]| {
        let xy = map([&a[0], &b[0], &a[1], &b[1]], |[a0, b0, a1, b1]| {
            a0 * b0 + a1 * b1
        });
        map([&xy, &a[2], &b[2]], |[xy, a2, b2]| xy + a2 * b2)
    };
    let approach = dot(d, v);
    let squared = dot(d, d);
    let gap = map([&squared], |[s]| s - sigma_squared);
    let speed_squared = dot(v, v);
    let product = map(
        [&gap, &speed_squared],
        |[g, s]| {
            if g == 0.0 { 0.0 } else { s * g }
        },
    );
    let discriminant = map([&approach, &product], |[b, p]| b * b - p);
    let root = map([&discriminant], |[x]| if x >= 0.0 { x.sqrt() } else { 0.0 });
    let time = map([&gap, &approach, &root], |[g, b, r]| g / (-b + r));
    let time = map([&gap, &time], |[g, t]| if g <= 0.0 { 0.0 } else { t });
    // `x.abs() < ∞` is `is_finite` (false for NaN) in a vectorisable form.
    map([&approach, &gap, &discriminant, &time], |[b, g, x, t]| {
        let finite = (g.abs() < f64::INFINITY) & (t.abs() < f64::INFINITY);
        if (b < 0.0) & (x >= 0.0) & finite {
            now + t
        } else {
            f64::NAN
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::event::predict::touch_time_squared;
    use proptest::prelude::*;

    /// A candidate: relative position [m] and velocity [m/s].
    type Pair = (Vec3, Vec3);

    fn scalar((d, v): &Pair, s2: f64, now: f64) -> f64 {
        touch_time_squared(d, v, s2).map_or(f64::NAN, |t| now + t)
    }

    fn same(a: f64, b: f64) -> bool {
        a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan())
    }

    /// Pushes every case, flushing when full, and checks each time and the
    /// fold against the scalar query bit for bit (NaN for none).
    fn check(cases: &[Pair], s2: f64, now: f64, limit: f64) {
        for earliest in [true, false] {
            let mut batch = TouchBatch::default();
            let (mut best, mut want_best) = ((f64::INFINITY, u32::MAX), (f64::INFINITY, u32::MAX));
            let (mut touches, mut want) = (Vec::new(), Vec::new());
            for (j, c) in cases.iter().enumerate() {
                let t = scalar(c, s2, now);
                let j = j as u32 % 7; // repeated ids exercise the tie rule
                if t <= limit {
                    if !earliest {
                        want.push((t, j));
                    } else if t < want_best.0 || (t == want_best.0 && j < want_best.1) {
                        want_best = (t, j);
                    }
                }
                if batch.push(j, &c.0, &c.1) {
                    batch.flush(s2, now, limit, earliest, &mut best, &mut touches);
                }
            }
            batch.flush(s2, now, limit, earliest, &mut best, &mut touches);
            assert_eq!(batch.len, 0);
            if earliest {
                assert!(same(best.0, want_best.0) && best.1 == want_best.1);
            } else {
                assert_eq!(touches.len(), want.len());
                for (a, b) in touches.iter().zip(&want) {
                    assert!(same(a.0, b.0) && a.1 == b.1, "{a:?} {b:?}");
                }
            }
        }
        // Every lane bit for bit, one batch at a time.
        for chunk in cases.chunks(BATCH) {
            let mut batch = TouchBatch::default();
            for (j, c) in chunk.iter().enumerate() {
                batch.push(j as u32, &c.0, &c.1);
            }
            assert_eq!(batch.len, chunk.len());
            batch.solve(s2, now);
            for (k, c) in chunk.iter().enumerate() {
                let (got, want) = (batch.times[k], scalar(c, s2, now));
                assert!(same(got, want), "lane {k}: {got} against {want} for {c:?}");
            }
        }
    }

    #[test]
    fn edge_cases_match_the_scalar_query() {
        let x = Vec3::x();
        let (z, inf, nan) = (Vec3::zeros(), f64::INFINITY, f64::NAN);
        let cases: Vec<Pair> = vec![
            (2.0 * x, -x),                   // head-on: t = 1
            (2.0 * x, x),                    // receding
            (2.0 * x, Vec3::y()),            // tangential
            (2.0 * x + 5.0 * Vec3::y(), -x), // misses
            (x, -x),                         // touching, approaching
            (0.5 * x, -x),                   // overlapping, approaching
            (0.5 * x, x),                    // overlapping, receding
            (2.0 * x, z),                    // no relative motion
            (z, z),
            (Vec3::new(-0.0, 0.0, -0.0), Vec3::new(-0.0, 0.0, 0.0)),
            (2.0 * x, -1e-300 * x),             // root overflows
            (4.0 * x, -1e-308 * x),             // the time overflows to ∞
            (x, -1e200 * x),                    // a·c = ∞·0
            (1.5 * x, 1e200 * (Vec3::y() - x)), // Δ overflows
            (Vec3::new(inf, 0.0, 0.0), -x),
            (2.0 * x, Vec3::new(-inf, 0.0, 0.0)),
            (Vec3::new(nan, 0.0, 0.0), -x),
            (2.0 * x, Vec3::new(nan, 0.0, 0.0)),
            (Vec3::new(1.2, 0.3, -0.4), Vec3::new(-0.7, -0.1, 0.2)),
        ];
        for now in [0.0, 3.25, -1.0] {
            for limit in [inf, 1.5, 0.0] {
                check(&cases, 1.0, now, limit);
            }
        }
        // A batch that fills more than once.
        let many: Vec<Pair> = (0..3 * BATCH + 5)
            .map(|k| {
                let d = Vec3::new(1.0 + k as f64 * 0.037, 0.1, -0.2);
                (d, Vec3::new(-1.0, 0.01 * k as f64, 0.0))
            })
            .collect();
        check(&many, 1.0, 0.5, inf);
    }

    fn component() -> impl Strategy<Value = f64> {
        prop_oneof![
            8 => -3.0f64..3.0,
            1 => Just(0.0),
            1 => Just(-0.0),
            1 => Just(1.0),
        ]
    }

    fn vector() -> impl Strategy<Value = Vec3> {
        (component(), component(), component()).prop_map(|(x, y, z)| Vec3::new(x, y, z))
    }

    proptest! {
        #[test]
        fn random_candidates_match_the_scalar_query(
            cases in proptest::collection::vec((vector(), vector()), 0..80),
            s2 in prop_oneof![Just(1.0), 0.01f64..4.0],
            now in -10.0f64..10.0,
            limit in prop_oneof![Just(f64::INFINITY), -10.0f64..20.0],
        ) {
            check(&cases, s2, now, limit);
        }
    }
}
