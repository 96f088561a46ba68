//! Asking for memory ahead of its use: the CPU twin's walks over large light sets and large BVHs
//! read light-tree steps, lights, nodes and triangles at random, and a read that waits for its
//! cache line stalls the walk; when the next reads are known before they are needed (the steps a
//! level's samples go on to, the lights a vertex drew, the children a node's test kept), asking
//! for all of them first lets their misses overlap.

/// Hints that `value`'s cache lines will be read soon. A hint only: no effect on the result, and
/// none at all off x86-64.
#[inline(always)]
pub fn prefetch<T>(value: &T) {
    #[cfg(target_arch = "x86_64")]
    {
        use std::arch::x86_64::{_mm_prefetch, _MM_HINT_T0};
        let base = (value as *const T).cast::<i8>();
        let mut line = 0;
        while line < std::mem::size_of::<T>() {
            // SAFETY: a prefetch never faults, and the address lies within `value`.
            unsafe { _mm_prefetch::<_MM_HINT_T0>(base.add(line)) };
            line += 64;
        }
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = value;
}
