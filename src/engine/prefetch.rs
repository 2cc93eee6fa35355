//! A hint to the processor that a line will be read soon.
//!
//! The hard-mode hot loops know, before they compute anything, which
//! particles they will read (a neighbour list, the candidates of a shell
//! rebuild): at N ≳ 30 000 the states they name are mostly outside the
//! last-level cache (`notes/event_speed.md`, session 6), and a loop body of
//! ~150 instructions lets the out-of-order core overlap only two or three
//! of those misses. Asking for every line up front overlaps all of them.
//! A prefetch changes no value the program computes, so trajectories stay
//! bit for bit.

/// Asks for the cache line holding `value` to be brought into every cache
/// level; no effect on targets without the instruction.
#[inline(always)]
pub(crate) fn prefetch<T>(value: &T) {
    #[cfg(target_arch = "x86_64")]
    {
        use std::arch::x86_64::{_MM_HINT_T0, _mm_prefetch};
        // SAFETY: a prefetch reads nothing architecturally and cannot fault;
        // the pointer comes from a live reference anyway. SSE is part of
        // the x86_64 baseline, so the instruction exists on every target of
        // this arch.
        unsafe { _mm_prefetch::<_MM_HINT_T0>((value as *const T).cast::<i8>()) };
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = value;
}
