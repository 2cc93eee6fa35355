//! Exact event predictions for straight-line motion, as pure functions.
//!
//! Every query takes the state of the bodies at one common reference time
//! (the caller brings particles with different local times to a common time
//! first) and returns the delay `t` \[s] from that reference time to the
//! event, or `None` when there is no event. None of them allocates or
//! panics; non-finite input gives `None`.
//!
//! # Round-off rules (after Bannerman, Lue & Lue 2014)
//!
//! Bannerman, Lue & Lue, "Stable algorithm for event detection in
//! event-driven particle dynamics", Comput. Part. Mech. 1 (2014) 191,
//! doi:10.1007/s40571-014-0021-7. Round-off leaves particles slightly inside
//! each other (or inside a wall) after an event; the naive root then either
//! misses the collision (the particles tunnel through each other) or finds it
//! again at a tiny positive time (an endless loop of repeated events). The
//! rules used by every touch query here:
//!
//! 1. The event is decided by the *sign of the approach rate* first: only a
//!    pair (or particle and wall) that is approaching, rate strictly
//!    negative, can touch. A zero rate (tangential motion, or no relative
//!    motion) is never a touch.
//! 2. Approaching and already at or inside the touch distance (gap `c <= 0`):
//!    the event is now, `Some(0.0)`. The overlap left by round-off is
//!    resolved immediately instead of being tunnelled through.
//! 3. Receding or tangential while overlapping: `None`. Such a pair has
//!    just been resolved (its post-event velocities separate it); finding it
//!    again would be the classic repeated-event trap.
//! 4. Otherwise the root is computed in a form without cancellation, and a
//!    root that is not finite (overflow for vanishing approach speed) is
//!    `None`.
//!
//! Each query's documentation restates what its `c <= 0` and zero-rate
//! cases return.

pub(crate) mod batch;
pub mod cell;
pub mod image;
pub mod pair;
pub mod wall;

pub(crate) use batch::TouchBatch;
pub use cell::{CellExit, cell_exit};
pub use image::minimum_image;
pub use pair::{pair_touch_time, separation_time, touch_time_squared};
pub use wall::{piston_touch_time, wall_touch_time};

/// Which side of a plane (or which face of a cell) along one axis.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Side {
    /// The lower-coordinate side: a particle at `x < w` is on the low side
    /// of a plane at `w`; the lower face `lo` of a cell `[lo, hi)`.
    Low,
    /// The higher-coordinate side: `x > w`; the upper face `hi` of a cell.
    High,
}

impl Side {
    /// +1 for [`Side::High`], −1 for [`Side::Low`] [–]: the direction of the
    /// outward normal of the face, or of the normal from the plane to a
    /// particle on that side.
    #[inline]
    pub fn sign(self) -> f64 {
        match self {
            Side::Low => -1.0,
            Side::High => 1.0,
        }
    }
}
