//! glTF 2.0 → a flat world-space scene: triangles, materials, emitters, punctual lights, cameras.
//! Plain data: no Vulkan here.

pub mod builtin;
mod gltf_load;
pub mod gltf_writer;

use glam::{Mat4, Vec2, Vec3};

pub use gltf_load::{load_gltf, load_gltf_slice, SceneError};

/// A vertex in world space.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Vertex {
    pub position: Vec3,
    /// Unit length, world space (transformed by the inverse transpose).
    pub normal: Vec3,
    pub uv: Vec2,
}

/// One triangle: three indices into `Scene::vertices` and a material index.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Triangle {
    pub indices: [u32; 3],
    pub material: u32,
}

/// A texture decoded to RGBA8 as stored in the file; `srgb` says how to decode it.
#[derive(Clone, Debug)]
pub struct Texture {
    pub width: u32,
    pub height: u32,
    pub rgba8: Vec<u8>,
    pub srgb: bool,
    pub sampler: Sampler,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Wrap {
    Repeat,
    MirroredRepeat,
    ClampToEdge,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Sampler {
    pub nearest: bool,
    pub wrap_s: Wrap,
    pub wrap_t: Wrap,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Material {
    pub name: String,
    /// Linear RGBA factor.
    pub base_color: [f32; 4],
    pub base_color_texture: Option<u32>,
    pub metallic: f32,
    pub roughness: f32,
    /// emissiveFactor × KHR_materials_emissive_strength: emitted radiance.
    pub emission: Vec3,
    pub emissive_texture: Option<u32>,
    /// Emits (and is seen) from both sides; otherwise from the counter-clockwise front only.
    pub double_sided: bool,
}

impl Default for Material {
    fn default() -> Self {
        Self {
            name: "default".into(),
            base_color: [0.8, 0.8, 0.8, 1.0],
            base_color_texture: None,
            metallic: 0.0,
            roughness: 1.0,
            emission: Vec3::ZERO,
            emissive_texture: None,
            double_sided: false,
        }
    }
}

impl Material {
    pub fn is_emissive(&self) -> bool {
        self.emission.max_element() > 0.0
    }
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub enum PunctualKind {
    Point,
    /// Cone half-angles in radians, as KHR_lights_punctual.
    Spot {
        inner_cone: f32,
        outer_cone: f32,
    },
}

/// A KHR_lights_punctual point or spot light in world space.
#[derive(Clone, Debug, PartialEq)]
pub struct PunctualLight {
    pub name: String,
    pub position: Vec3,
    /// Unit direction the spot points to (the node's -Z).
    pub direction: Vec3,
    /// Radiant intensity: color × intensity, in the scale of emitted radiance.
    pub intensity: Vec3,
    pub kind: PunctualKind,
}

/// A perspective pinhole camera.
#[derive(Clone, Debug, PartialEq)]
pub struct Camera {
    pub name: String,
    /// Camera-to-world; the camera looks down its -Z with +Y up.
    pub camera_to_world: Mat4,
    /// Vertical field of view, radians.
    pub yfov: f32,
}

impl Camera {
    pub fn position(&self) -> Vec3 {
        self.camera_to_world.w_axis.truncate()
    }

    /// A camera at `eye` looking at `target`, +Y up.
    pub fn look_at(name: &str, eye: Vec3, target: Vec3, yfov: f32) -> Self {
        let back = (eye - target).normalize();
        let right = Vec3::Y.cross(back).try_normalize().unwrap_or(Vec3::X);
        let up = back.cross(right);
        let camera_to_world = Mat4::from_cols(right.extend(0.0), up.extend(0.0), back.extend(0.0), eye.extend(1.0));
        Self { name: name.into(), camera_to_world, yfov }
    }

    /// A camera on +Z of the bounds looking at their centre, the whole box in view.
    pub fn framing(min: Vec3, max: Vec3) -> Self {
        let center = (min + max) * 0.5;
        let radius = ((max - min).length() * 0.5).max(1e-3);
        let yfov = 45f32.to_radians();
        let distance = radius / (yfov * 0.5).sin();
        Self::look_at("default framing camera", center + Vec3::new(0.0, 0.0, distance), center, yfov)
    }
}

/// A whole scene in world space.
#[derive(Clone, Debug, Default)]
pub struct Scene {
    pub vertices: Vec<Vertex>,
    pub triangles: Vec<Triangle>,
    pub materials: Vec<Material>,
    pub textures: Vec<Texture>,
    pub punctual_lights: Vec<PunctualLight>,
    pub cameras: Vec<Camera>,
    /// Things skipped while loading (non-triangle primitives, …), for the user to see.
    pub warnings: Vec<String>,
}

impl Scene {
    pub fn triangle_positions(&self, t: usize) -> [Vec3; 3] {
        let idx = self.triangles[t].indices;
        idx.map(|i| self.vertices[i as usize].position)
    }

    /// Axis-aligned bounds of all vertices, or None when empty.
    pub fn bounds(&self) -> Option<(Vec3, Vec3)> {
        let mut it = self.vertices.iter().map(|v| v.position);
        let first = it.next()?;
        Some(it.fold((first, first), |(lo, hi), p| (lo.min(p), hi.max(p))))
    }

    /// The camera named `name`, else the file's first, else one framing the scene.
    pub fn camera(&self, name: Option<&str>) -> Result<Camera, SceneError> {
        match name {
            Some(n) => self.cameras.iter().find(|c| c.name == n).cloned().ok_or_else(|| SceneError::NoSuchCamera {
                name: n.to_string(),
                available: self.cameras.iter().map(|c| c.name.clone()).collect(),
            }),
            None => Ok(self.cameras.first().cloned().unwrap_or_else(|| {
                let (lo, hi) = self.bounds().unwrap_or((Vec3::splat(-1.0), Vec3::splat(1.0)));
                Camera::framing(lo, hi)
            })),
        }
    }

    /// Indices of triangles whose material emits: each is an area light.
    pub fn emissive_triangles(&self) -> Vec<u32> {
        (0..self.triangles.len() as u32)
            .filter(|&t| self.materials[self.triangles[t as usize].material as usize].is_emissive())
            .collect()
    }
}

/// The embedded default scene (written by `shadowguide scene cornell`).
pub const DEFAULT_SCENE_GLTF: &[u8] = include_bytes!("../../scenes/cornell.gltf");

/// The Cornell-like box that `shadowguide render` renders when given no scene.
pub fn default_scene() -> Result<Scene, SceneError> {
    load_gltf_slice(DEFAULT_SCENE_GLTF, None)
}
