//! shadowguide: many-light next-event estimation guided by visibility-aware partial CDFs.
//!
//! `scene`, `bvh`, `lights`, `guide`, `bsdf`, `texture` and `layout` are plain Rust (the CPU twins);
//! `render` drives `vk` with them; `eval` measures images.

pub mod bench;
pub mod bsdf;
pub mod bvh;
pub mod compare;
pub mod eval;
pub mod guide;
pub mod layout;
pub mod lights;
pub mod render;
pub mod rng;
pub mod scene;
pub mod texture;
pub mod vk;
