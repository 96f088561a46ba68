//! The lock-free linear-probing hash table (CPU twin of `glsl/guide/hash_grid.glsl`): a slot is
//! claimed by compare-and-swap of its verification key (0 = empty), probing at most `max_probe`
//! slots; past that the lookup gives up and the caller falls back (and counts it).

use std::sync::atomic::{AtomicU32, Ordering};

/// Where a key lives: its slot, or None when the probe bound ran out.
pub type Slot = Option<u32>;

/// `hash % len`, the first slot a probe looks at, by a mask where `len` is a power of two (the
/// default table): the same slot without the division every lookup waited on (`perf`, the maze:
/// the lookup's samples over the traversal's 0.22 → 0.15–0.21). Twin: `grid_probe_start`.
#[inline(always)]
fn probe_start(hash: u32, len: u32) -> u32 {
    if len.is_power_of_two() {
        hash & (len - 1)
    } else {
        hash % len
    }
}

/// The slot after `s`, wrapping at `len`: `(start + i) % len` without a division per probe.
#[inline(always)]
fn next_slot(s: u32, len: u32) -> u32 {
    if s + 1 == len {
        0
    } else {
        s + 1
    }
}

/// Probes for `key` from `hash % len`, claiming an empty slot: the slot holding `key` afterwards.
pub fn insert(keys: &[AtomicU32], hash: u32, key: u32, max_probe: u32) -> Slot {
    insert_by(keys.len() as u32, |s| &keys[s], hash, key, max_probe)
}

/// As [`insert`], the keys of a table `len` slots long where `key_at` says (they may sit in
/// structs with what a lookup reads beside them).
pub fn insert_by<'a>(len: u32, key_at: impl Fn(usize) -> &'a AtomicU32, hash: u32, key: u32, max_probe: u32) -> Slot {
    let mut next = probe_start(hash, len);
    for _ in 0..max_probe.min(len) {
        let s = next;
        next = next_slot(s, len);
        // Read first (as grid_insert): most lookups find their cell claimed, and a read takes no
        // cache line away from the other cores.
        let slot_key = key_at(s as usize);
        match slot_key.load(Ordering::Acquire) {
            k if k == key => return Some(s),
            0 => {}
            _ => continue,
        }
        match slot_key.compare_exchange(0, key, Ordering::AcqRel, Ordering::Acquire) {
            Ok(_) => return Some(s),
            Err(existing) if existing == key => return Some(s),
            Err(_) => continue,
        }
    }
    None
}

/// Probes for `key` without inserting (a read-only snapshot of keys).
pub fn find(keys: &[u32], hash: u32, key: u32, max_probe: u32) -> Slot {
    find_by(keys.len() as u32, |s| keys[s], hash, key, max_probe)
}

/// As [`find`], the keys where `key_at` says (see [`insert_by`]).
pub fn find_by(len: u32, key_at: impl Fn(usize) -> u32, hash: u32, key: u32, max_probe: u32) -> Slot {
    let mut next = probe_start(hash, len);
    for _ in 0..max_probe.min(len) {
        let s = next;
        next = next_slot(s, len);
        match key_at(s as usize) {
            k if k == key => return Some(s),
            0 => return None,
            _ => continue,
        }
    }
    None
}
