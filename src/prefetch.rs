//! Asking for memory ahead of its use: the CPU twin's walks over large light sets and large BVHs
//! read light-tree steps, lights, nodes and triangles at random, and a read that waits for its
//! cache line stalls the walk; when the next reads are known before they are needed (the steps a
//! level's samples go on to, the lights a vertex drew, the children a node's test kept), asking
//! for all of them first lets their misses overlap.

/// Hints that `value`'s cache lines will be read soon. A hint only: no effect on the result, and
/// none at all off x86-64.
#[inline(always)]
pub fn prefetch<T>(value: &T) {
    prefetch_bytes((value as *const T).cast::<u8>(), std::mem::size_of::<T>());
}

/// Hints that every cache line of `values` will be read soon (see [`prefetch`]).
#[inline(always)]
pub fn prefetch_slice<T>(values: &[T]) {
    prefetch_bytes(values.as_ptr().cast::<u8>(), std::mem::size_of_val(values));
}

#[inline(always)]
fn prefetch_bytes(base: *const u8, len: usize) {
    #[cfg(target_arch = "x86_64")]
    {
        use std::arch::x86_64::{_mm_prefetch, _MM_HINT_T0};
        // Every line the bytes touch, from the one the first is in: a value not aligned to a line
        // (a 160-byte triangle block, aligned to 16) may touch one line more than its size
        // rounded up to lines, and that one was left out (the block's ids, which a hit reads).
        let first = base.wrapping_sub(base as usize % 64);
        let end = base as usize + len;
        let mut line = first;
        while (line as usize) < end {
            // SAFETY: a prefetch never faults, whatever the address.
            unsafe { _mm_prefetch::<_MM_HINT_T0>(line.cast::<i8>()) };
            line = line.wrapping_add(64);
        }
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = (base, len);
}
