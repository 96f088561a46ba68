//! Learning summed privately by one CPU worker and added to the [`HashGrid`] once per cell and
//! light: the grid's atomics cost a locked instruction each, twelve per shadow ray (the entry's
//! count and weight, the b statistics' nine sums and count), which was a tenth of a guided render
//! on the CPU twin. Nothing reads what is learned before the iteration's `build`, so summing first
//! changes only the order of the additions (and counts the occluded samples of a light that a row
//! drew before its first visible one, which the per-sample order could miss, and in a cell whose
//! entries all get claimed, the samples of its lights that came after: learning one by one looks
//! for no light there then, see `HashGrid::entry_since_build`).

use super::cdf::{b_moment, B_CANDIDATES, B_STATS};
use super::grid::{HashGrid, Summed};
use crate::rng::pcg_hash;

/// Slots of each open-addressing map; a batch flushes when either is half full.
const CAPACITY: usize = 1 << 14;

#[derive(Clone, Copy)]
struct Entry {
    slot: u32,
    light: u32,
    weight: f32,
    samples: u32,
    visible: u32,
}

#[derive(Clone, Copy)]
struct Cell {
    slot: u32,
    stats: [f32; B_STATS],
}

/// A worker's pending learning: per (cell, light) its summed weight and samples, per cell its b
/// statistics. [`LearnBatch::flush`] adds them to the grid; a batch that fills flushes itself.
pub struct LearnBatch {
    /// Index + 1 into `entries` (0: free), by hash of (slot, light).
    entry_index: Vec<u32>,
    entries: Vec<Entry>,
    /// Index + 1 into `cells` (0: free), by hash of the slot.
    cell_index: Vec<u32>,
    cells: Vec<Cell>,
    /// Where each cell's run of `entries` starts during a flush, and one past the last.
    run_starts: Vec<usize>,
}

impl Default for LearnBatch {
    fn default() -> Self {
        Self {
            entry_index: vec![0; CAPACITY],
            entries: Vec::with_capacity(CAPACITY / 2),
            cell_index: vec![0; CAPACITY],
            cells: Vec::with_capacity(CAPACITY / 2),
            run_starts: Vec::with_capacity(CAPACITY / 2 + 1),
        }
    }
}

/// The first map slot to probe for `hash`, and the probe's wrap mask.
fn probe_start(hash: u32) -> (usize, usize) {
    (hash as usize & (CAPACITY - 1), CAPACITY - 1)
}

impl LearnBatch {
    /// As [`HashGrid::learn`]: one sample of `light` from cell `slot`, `weight` 0 when occluded.
    pub fn learn(&mut self, grid: &HashGrid, slot: u32, light: u32, weight: f32) {
        let weight = if weight > 0.0 { grid.learned_weight(weight) } else { 0.0 };
        let (mut i, mask) = probe_start(pcg_hash(slot ^ pcg_hash(light)));
        loop {
            match self.entry_index[i] {
                0 => break,
                e => {
                    let entry = &mut self.entries[e as usize - 1];
                    if entry.slot == slot && entry.light == light {
                        entry.weight += weight;
                        entry.samples += 1;
                        entry.visible += (weight > 0.0) as u32;
                        return;
                    }
                }
            }
            i = (i + 1) & mask;
        }
        self.entries.push(Entry { slot, light, weight, samples: 1, visible: (weight > 0.0) as u32 });
        self.entry_index[i] = self.entries.len() as u32;
        if self.entries.len() >= CAPACITY / 2 {
            self.flush(grid);
        }
    }

    /// As [`HashGrid::learn_b_stats`].
    pub fn learn_b_stats(&mut self, grid: &HashGrid, slot: u32, phi: f32, fb: f32, q: f32) {
        let (mut i, mask) = probe_start(pcg_hash(slot));
        let cell = loop {
            match self.cell_index[i] {
                0 => {
                    self.cells.push(Cell { slot, stats: [0.0; B_STATS] });
                    self.cell_index[i] = self.cells.len() as u32;
                    break self.cells.len() - 1;
                }
                c if self.cells[c as usize - 1].slot == slot => break c as usize - 1,
                _ => i = (i + 1) & mask,
            }
        };
        let stats = &mut self.cells[cell].stats;
        if phi > 0.0 {
            for (sum, &b) in stats.iter_mut().zip(&B_CANDIDATES) {
                *sum += b_moment(phi, fb, q, b);
            }
        }
        stats[B_CANDIDATES.len()] += 1.0;
        if self.cells.len() >= CAPACITY / 2 {
            self.flush(grid);
        }
    }

    /// Adds everything pending to `grid` and empties the batch.
    pub fn flush(&mut self, grid: &HashGrid) {
        // A cell's lights together: what its full cell cannot hold is added once.
        // Stable: each cell takes its new lights in the order they came, as one by one.
        self.entries.sort_by_key(|e| e.slot);
        self.run_starts.clear();
        self.run_starts
            .extend((0..self.entries.len()).filter(|&i| i == 0 || self.entries[i - 1].slot != self.entries[i].slot));
        self.run_starts.push(self.entries.len());
        let cells = self.run_starts.len() - 1;
        for c in 0..cells {
            // Two cells ahead the learning slot, one ahead its sorted entries.
            let slot_of = |run: usize| self.entries[self.run_starts[run]].slot;
            if c + 2 < cells {
                grid.prefetch_learning_slot(slot_of(c + 2));
            }
            if c + 1 < cells {
                grid.prefetch_sorted_entries(slot_of(c + 1));
            }
            let run = &self.entries[self.run_starts[c]..self.run_starts[c + 1]];
            let summed =
                run.iter().map(|e| Summed { light: e.light, weight: e.weight, samples: e.samples, visible: e.visible });
            grid.learn_cell(run[0].slot, summed);
        }
        self.entries.clear();
        for (i, c) in self.cells.iter().enumerate() {
            if let Some(ahead) = self.cells.get(i + 2) {
                grid.prefetch_b_stats(ahead.slot);
            }
            grid.add_b_stats(c.slot, &c.stats);
        }
        self.cells.clear();
        self.entry_index.fill(0);
        self.cell_index.fill(0);
    }

    /// Nothing pending.
    pub fn is_empty(&self) -> bool {
        self.entries.is_empty() && self.cells.is_empty()
    }
}

impl Drop for LearnBatch {
    fn drop(&mut self) {
        // Learning that was never flushed would be lost without a trace: a bug in the caller.
        debug_assert!(self.is_empty() || std::thread::panicking(), "a LearnBatch dropped unflushed");
    }
}
