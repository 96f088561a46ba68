//! shadowguide: many-light next-event estimation guided by visibility-aware partial CDFs.
//!
//! `scene`, `bvh`, `lights`, `guide`, `bsdf`, `texture` and `layout` are plain Rust (the CPU twins);
//! `render` drives `vk` with them and is all the command line talks to; `eval` measures images;
//! `film` (images and their files) and `timing` (GPU time per pass) are the plain data below both.

pub mod bench;
pub mod bsdf;
pub mod bvh;
pub mod compare;
pub mod eval;
pub mod film;
pub mod guide;
pub mod layout;
pub mod lights;
pub mod prefetch;
pub mod psf;
pub mod render;
pub mod rng;
pub mod scene;
pub mod texture;
pub mod timing;
pub mod vk;
