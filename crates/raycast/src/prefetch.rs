//! A cache prefetch hint: the one `unsafe` of the library crates, allowed here alone.
//!
//! A batched cast knows which table entries it will read long before it reads them. A plain load
//! issued early does not help: a load that misses holds the processor's reorder window until the
//! data arrives, so only a few dozen rays' misses overlap. A prefetch retires at once, so a whole
//! chunk's misses are in flight together (docs/benchmarks.md measures the gain). Rust offers the
//! instruction only as an `unsafe` intrinsic, although it cannot fault, reads nothing into the
//! program and writes nothing.
#![allow(unsafe_code)]

/// Asks the processor to bring `data[index]` into the caches; no effect when `index` is out of
/// range or on targets without the instruction.
#[inline(always)]
pub(crate) fn prefetch<T>(data: &[T], index: usize) {
    #[cfg(target_arch = "x86_64")]
    if let Some(item) = data.get(index) {
        use std::arch::x86_64::{_MM_HINT_T0, _mm_prefetch};
        // SAFETY: `_mm_prefetch` needs SSE, which every x86-64 processor has (the target's
        // baseline); it is a hint that never faults and does not access memory in the
        // program's sense, and the pointer comes from a live reference anyway.
        unsafe { _mm_prefetch::<_MM_HINT_T0>(std::ptr::from_ref(item).cast::<i8>()) }
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = (data, index);
}
