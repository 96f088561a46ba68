//! The built-in scenes, one file per design, written as glTF by `gltf_writer`.
//!
//! Output is byte-identical on every run: numbers are written in their shortest round-trip form
//! and object keys are sorted before serializing (so the result does not depend on serde_json's
//! `preserve_order` feature); scenes draw their randomness from `parts::Choices`.

mod cornell;
mod glossy;
mod maze;
mod parts;
mod punctual;
mod street;
mod terrain;
mod textured;

pub use maze::{MAZE_ROOMS, MAZE_ROOM_SIZE};

/// Names accepted by [`generate`] whose output is committed under `scenes/`.
pub const NAMES: &[&str] = &["cornell", "maze", "street", "punctual", "textured", "glossy"];

/// Names accepted by [`generate`] whose output is too large to commit: benchmarks generate them
/// on demand (`shadowguide scene terrain --out /tmp/terrain.gltf`).
pub const ON_DEMAND: &[&str] = &["terrain"];

/// The `.gltf` text of the built-in scene `name`, or None for an unknown name.
pub fn generate(name: &str) -> Option<String> {
    match name {
        "cornell" => Some(cornell::cornell().finish()),
        "maze" => Some(maze::maze().finish()),
        "street" => Some(street::street().finish()),
        "punctual" => Some(punctual::punctual().finish()),
        "textured" => Some(textured::textured().finish()),
        "glossy" => Some(glossy::glossy().finish()),
        "terrain" => Some(terrain::terrain(708).finish()),
        _ => None,
    }
}
