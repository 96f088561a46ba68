//! The talk's method: partial CDFs over the lights that really reach a cell, learned from shadow
//! rays into a lock-free hash grid of world-space cells, sampled in a mixture with a fallback.
//! Plain Rust here (the CPU twins); the GLSL is `glsl/guide/hash_grid.glsl` and `guide.glsl`.
//! Cells learn from camera paths and, with `--guide-photons`, from photons (`photons`).

mod batch;
pub mod cdf;
pub mod descriptor;
pub mod grid;
pub mod photons;
mod settings;
pub mod table;

pub use batch::LearnBatch;
pub use cdf::{build_cell, learn_weight, CellCdf, Mixture};
pub use descriptor::{
    cell_size, descriptor, hash, hash2, hashes_by_half, level_of_detail, vertex_layer, vertex_level, Descriptor,
    GridParams, GridVertex, NARROW_LOBE, NARROW_LOBE_ALPHA, NARROW_LOBE_LEVELS,
};
pub use grid::{pixel_half, CellRef, HashGrid};
pub use settings::{GuideSettings, CELL_PIXELS, MAX_PHOTONS};
