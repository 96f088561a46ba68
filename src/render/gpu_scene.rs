//! The scene as flat arrays in the GPU layout (`SceneArrays`: what the CPU twins read), and the
//! same arrays on the device (`GpuScene`), reached by device address.

use std::ops::Deref;

use anyhow::Result;
use glam::Vec3;

use crate::bvh::Bvh;
use crate::layout::*;
use crate::lights::{gpu_lights, LightSet, SamplerKind};
use crate::scene::Scene;
use crate::vk::{Binding, Buffer, Context, TexelFormat, TexelView};

/// Every array the renderers read, built once on the CPU.
pub struct SceneArrays {
    pub bvh: Bvh,
    pub vertices: Vec<GpuVertex>,
    pub indices: Vec<GpuTriIndices>,
    pub materials: Vec<GpuMaterial>,
    pub textures: Vec<GpuTexture>,
    pub texels: Vec<u32>,
    /// The lights and their samplers.
    pub light_set: LightSet,
    /// Per triangle: its light index, or `MISS`.
    pub tri_lights: Vec<u32>,
}

/// Corner positions of every triangle, in scene order: what the BVH is built over.
pub fn triangle_corners(scene: &Scene) -> Vec<[Vec3; 3]> {
    (0..scene.triangles.len()).map(|t| scene.triangle_positions(t)).collect()
}

/// Emitted radiance and intensities must be finite and not negative: the light samplers would
/// disagree about such a light (the hierarchy drops a light without power, uniform selection
/// keeps it). The glTF loader refuses them with the file's name; this guards scenes built in code.
fn check_emitters(scene: &Scene) -> Result<()> {
    for m in &scene.materials {
        anyhow::ensure!(
            m.emission.is_finite() && m.emission.min_element() >= 0.0,
            "material \"{}\" has the emission {}: emitted radiance must be finite and not negative",
            m.name,
            m.emission
        );
    }
    for l in &scene.punctual_lights {
        anyhow::ensure!(
            l.intensity.is_finite() && l.intensity.min_element() >= 0.0,
            "light \"{}\" has the intensity {}: it must be finite and not negative",
            l.name,
            l.intensity
        );
    }
    Ok(())
}

impl SceneArrays {
    pub fn build(scene: &Scene) -> Result<Self> {
        Self::with_bvh(scene, Bvh::build(&triangle_corners(scene))?)
    }

    pub fn with_bvh(scene: &Scene, bvh: Bvh) -> Result<Self> {
        check_emitters(scene)?;
        let vertices = scene
            .vertices
            .iter()
            .map(|v| GpuVertex { position: v.position.to_array(), u: v.uv.x, normal: v.normal.to_array(), v: v.uv.y })
            .collect();
        let indices = scene.triangles.iter().map(|t| GpuTriIndices { idx: t.indices, material: t.material }).collect();
        let materials = scene.materials.iter().map(gpu_material).collect();
        let (textures, texels) = gpu_textures(scene);
        let light_set = LightSet::new(gpu_lights(scene));
        let tri_lights = triangle_lights(scene.triangles.len(), &light_set.lights);
        Ok(Self { bvh, vertices, indices, materials, textures, texels, light_set, tri_lights })
    }

    /// The length of the scene bounds' diagonal (the BVH root's box).
    pub fn diagonal(&self) -> f32 {
        self.bvh.nodes.first().map_or(0.0, |root| (Vec3::from_array(root.max) - Vec3::from_array(root.min)).length())
    }

    pub fn light_count(&self) -> u32 {
        self.light_set.lights.len() as u32
    }

    /// Whether there is light to sample: refuses a scene without lights, or whose lights all
    /// have zero power (black emission, zero intensity, a spot of zero angle), which would
    /// render black and leave the light hierarchy without a node.
    pub fn check_lights(&self) -> Result<()> {
        anyhow::ensure!(
            self.light_count() > 0,
            "the scene has no lights: no emissive triangles (emissiveFactor > 0) and no \
             KHR_lights_punctual point or spot lights; it would render black"
        );
        anyhow::ensure!(
            !self.light_set.hierarchy.nodes.is_empty(),
            "all {} lights of the scene have zero power (black emission colour, zero intensity or \
             a spot cone of zero angle): there is no light to sample and the image would be black",
            self.light_count()
        );
        Ok(())
    }
}

/// `SceneArrays` on the device. Derefs to the arrays, which the CPU twins read.
pub struct GpuScene {
    arrays: SceneArrays,
    pub light_count: u32,
    pub refs: GpuSceneRefs,
    sampler_arrays: [[u32; 2]; 3],
    /// Kept alive for the addresses in `refs`; the BVH's are also bound.
    _buffers: SceneBuffers,
    /// Every array the path tracer reads, as texels, where the device's texel buffer limit allows
    /// (`BVH_BINDING`, `SCENE_BINDING`, `SAMPLER_BINDING`); in `TEXEL_ARRAYS` order.
    texels: Option<[TexelView; TEXEL_ARRAYS]>,
}

/// How many arrays the passes bind as texels: the BVH's two, the five surface and light arrays,
/// the light samplers' three.
pub const TEXEL_ARRAYS: usize = 10;

/// The scene's arrays on the device, one buffer each.
struct SceneBuffers {
    nodes: Buffer,
    triangles: Buffer,
    vertices: Buffer,
    indices: Buffer,
    materials: Buffer,
    lights: Buffer,
    power_alias: Buffer,
    hierarchy_nodes: Buffer,
    hierarchy_trails: Buffer,
    textures: Buffer,
    texels: Buffer,
    tri_lights: Buffer,
}

impl Deref for GpuScene {
    type Target = SceneArrays;
    fn deref(&self) -> &SceneArrays {
        &self.arrays
    }
}

impl GpuScene {
    pub fn upload(ctx: &Context, scene: &Scene) -> Result<Self> {
        Self::upload_arrays(ctx, SceneArrays::build(scene)?)
    }

    pub fn upload_with_bvh(ctx: &Context, scene: &Scene, bvh: Bvh) -> Result<Self> {
        Self::upload_arrays(ctx, SceneArrays::with_bvh(scene, bvh)?)
    }

    pub fn upload_arrays(ctx: &Context, arrays: SceneArrays) -> Result<Self> {
        let a = &arrays;
        let ls = &a.light_set;
        let b = SceneBuffers {
            nodes: Buffer::from_slice(ctx, "bvh nodes", &a.bvh.wide)?,
            triangles: Buffer::from_slice(ctx, "bvh triangles", &a.bvh.triangles)?,
            vertices: Buffer::from_slice(ctx, "vertices", &a.vertices)?,
            indices: Buffer::from_slice(ctx, "triangle indices", &a.indices)?,
            materials: Buffer::from_slice(ctx, "materials", &a.materials)?,
            lights: Buffer::from_slice(ctx, "lights", &ls.lights)?,
            power_alias: Buffer::from_slice(ctx, "power alias table", &ls.power.table)?,
            hierarchy_nodes: Buffer::from_slice(ctx, "light hierarchy nodes", &ls.hierarchy.nodes)?,
            hierarchy_trails: Buffer::from_slice(ctx, "light hierarchy trails", &ls.hierarchy.trails)?,
            textures: Buffer::from_slice(ctx, "textures", &a.textures)?,
            texels: Buffer::from_slice(ctx, "texels", &a.texels)?,
            tri_lights: Buffer::from_slice(ctx, "triangle lights", &a.tri_lights)?,
        };
        let at = |buffer: &Buffer| split_address(buffer.address());
        let refs = GpuSceneRefs {
            nodes: at(&b.nodes),
            triangles: at(&b.triangles),
            vertices: at(&b.vertices),
            indices: at(&b.indices),
            materials: at(&b.materials),
            lights: at(&b.lights),
            textures: at(&b.textures),
            texels: at(&b.texels),
            tri_lights: at(&b.tri_lights),
        };
        let texels = texel_views(ctx, &b);
        Ok(Self {
            texels,
            light_count: arrays.light_count(),
            sampler_arrays: [at(&b.power_alias), at(&b.hierarchy_nodes), at(&b.hierarchy_trails)],
            arrays,
            refs,
            _buffers: b,
        })
    }

    /// The BVH's node and triangle texels, for passes that bind them (`BVH_BINDING`); `None` when
    /// an array exceeds the device's texel buffer limit (the passes then read through addresses).
    pub fn bvh_bindings(&self) -> Option<[Binding<'_>; 2]> {
        self.texels.as_ref().map(|t| [Binding::Texels(&t[0]), Binding::Texels(&t[1])])
    }

    /// Every array the path tracer binds, as texels, in binding order: the BVH's nodes and
    /// triangles (`BVH_BINDING`), vertices, triangle indices, materials, lights, triangle lights
    /// (`SCENE_BINDING`), the power alias table, the hierarchy's nodes and trails
    /// (`SAMPLER_BINDING`). `None` as `bvh_bindings`.
    pub fn texel_bindings(&self) -> Option<[Binding<'_>; TEXEL_ARRAYS]> {
        self.texels.as_ref().map(|t| std::array::from_fn(|i| Binding::Texels(&t[i])))
    }

    /// The device addresses a shader needs to run light sampler `kind`.
    pub fn sampler_refs(&self, kind: SamplerKind) -> GpuSamplerRefs {
        let [alias, nodes, trails] = self.sampler_arrays;
        GpuSamplerRefs { alias, nodes, trails, kind: kind.gpu_id(), light_count: self.light_count }
    }
}

/// Texel views of the arrays in `TEXEL_ARRAYS` order, or `None` if one exceeds the device's
/// texel buffer limit. Each struct is whole texels of its format (tests/layout.rs decodes them).
fn texel_views(ctx: &Context, b: &SceneBuffers) -> Option<[TexelView; TEXEL_ARRAYS]> {
    use TexelFormat::{R32Uint, Rg32Uint, Rgba32Uint};
    let arrays: [(&Buffer, TexelFormat, &str); TEXEL_ARRAYS] = [
        (&b.nodes, Rgba32Uint, "bvh node texels"),
        (&b.triangles, Rgba32Uint, "bvh triangle texels"),
        (&b.vertices, Rgba32Uint, "vertex texels"),
        (&b.indices, Rgba32Uint, "triangle index texels"),
        (&b.materials, Rgba32Uint, "material texels"),
        (&b.lights, Rgba32Uint, "light texels"),
        (&b.tri_lights, R32Uint, "triangle light texels"),
        (&b.power_alias, Rgba32Uint, "power alias texels"),
        (&b.hierarchy_nodes, Rgba32Uint, "light hierarchy node texels"),
        (&b.hierarchy_trails, Rg32Uint, "light hierarchy trail texels"),
    ];
    let views: Vec<TexelView> = arrays
        .iter()
        .map(|&(buffer, format, name)| TexelView::new(ctx, buffer, format, name))
        .collect::<Result<_>>()
        .ok()?;
    views.try_into().ok()
}

fn gpu_material(m: &crate::scene::Material) -> GpuMaterial {
    GpuMaterial {
        base_color: m.base_color,
        emission: m.emission.to_array(),
        flags: if m.double_sided { MATERIAL_DOUBLE_SIDED } else { 0 },
        metallic: m.metallic,
        roughness: m.roughness,
        base_color_texture: m.base_color_texture.unwrap_or(MISS),
        emissive_texture: m.emissive_texture.unwrap_or(MISS),
    }
}

/// The texture table and all texels, RGBA8 packed little-endian (`unpackUnorm4x8` order).
pub fn gpu_textures(scene: &Scene) -> (Vec<GpuTexture>, Vec<u32>) {
    use crate::scene::Wrap;
    let wrap = |w: Wrap| match w {
        Wrap::Repeat => TEXTURE_WRAP_REPEAT,
        Wrap::MirroredRepeat => TEXTURE_WRAP_MIRRORED,
        Wrap::ClampToEdge => TEXTURE_WRAP_CLAMP,
    };
    let mut table = Vec::new();
    let mut texels = Vec::new();
    for t in &scene.textures {
        let flags = if t.sampler.nearest { TEXTURE_NEAREST } else { 0 }
            | wrap(t.sampler.wrap_s) << TEXTURE_WRAP_S_SHIFT
            | wrap(t.sampler.wrap_t) << TEXTURE_WRAP_T_SHIFT
            | if t.srgb { TEXTURE_SRGB } else { 0 };
        table.push(GpuTexture { offset: texels.len() as u32, width: t.width, height: t.height, flags });
        texels.extend(t.rgba8.chunks_exact(4).map(|c| u32::from_le_bytes([c[0], c[1], c[2], c[3]])));
    }
    (table, texels)
}

/// Per triangle, the index of its area light in `lights`, or `MISS`.
pub fn triangle_lights(triangles: usize, lights: &[GpuLight]) -> Vec<u32> {
    let mut map = vec![MISS; triangles];
    for (i, l) in lights.iter().enumerate() {
        if l.kind & 0xff == LIGHT_TRIANGLE {
            map[l.b[3].to_bits() as usize] = i as u32;
            if l.kind & LIGHT_PARALLELOGRAM != 0 {
                map[l.c[3].to_bits() as usize] = i as u32;
            }
        }
    }
    map
}
