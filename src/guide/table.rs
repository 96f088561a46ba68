//! The lock-free linear-probing hash table (CPU twin of `glsl/guide/hash_grid.glsl`): a slot is
//! claimed by compare-and-swap of its verification key (0 = empty), probing at most `max_probe`
//! slots; past that the lookup gives up and the caller falls back (and counts it).

use std::sync::atomic::{AtomicU32, Ordering};

/// Where a key lives: its slot, or None when the probe bound ran out.
pub type Slot = Option<u32>;

/// Probes for `key` from `hash % len`, claiming an empty slot: the slot holding `key` afterwards.
pub fn insert(keys: &[AtomicU32], hash: u32, key: u32, max_probe: u32) -> Slot {
    insert_by(keys.len() as u32, |s| &keys[s], hash, key, max_probe)
}

/// As [`insert`], the keys of a table `len` slots long where `key_at` says (they may sit in
/// structs with what a lookup reads beside them).
pub fn insert_by<'a>(len: u32, key_at: impl Fn(usize) -> &'a AtomicU32, hash: u32, key: u32, max_probe: u32) -> Slot {
    let start = hash % len;
    for i in 0..max_probe.min(len) {
        let s = (start + i) % len;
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
    let start = hash % len;
    for i in 0..max_probe.min(len) {
        let s = (start + i) % len;
        match key_at(s as usize) {
            k if k == key => return Some(s),
            0 => return None,
            _ => continue,
        }
    }
    None
}
