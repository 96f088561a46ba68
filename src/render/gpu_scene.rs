//! The scene on the device: BVH, shading data, materials and lights, reached by device address.

use anyhow::Result;
use glam::Vec3;

use crate::bvh::Bvh;
use crate::layout::*;
use crate::lights::{gpu_lights, LightSet, SamplerKind};
use crate::scene::Scene;
use crate::vk::{Buffer, Context};

pub struct GpuScene {
    pub bvh: Bvh,
    pub light_count: u32,
    /// The lights and their samplers, as uploaded: the CPU twins use these very arrays.
    pub light_set: LightSet,
    pub refs: GpuSceneRefs,
    sampler_arrays: [[u32; 2]; 3],
    /// Kept alive for the addresses in `refs`.
    _buffers: Vec<Buffer>,
}

/// Corner positions of every triangle, in scene order: what the BVH is built over.
pub fn triangle_corners(scene: &Scene) -> Vec<[Vec3; 3]> {
    (0..scene.triangles.len())
        .map(|t| scene.triangle_positions(t))
        .collect()
}

impl GpuScene {
    pub fn upload(ctx: &Context, scene: &Scene) -> Result<Self> {
        let bvh = Bvh::build(&triangle_corners(scene))?;
        Self::upload_with_bvh(ctx, scene, bvh)
    }

    pub fn upload_with_bvh(ctx: &Context, scene: &Scene, bvh: Bvh) -> Result<Self> {
        let vertices: Vec<GpuVertex> = scene
            .vertices
            .iter()
            .map(|v| GpuVertex {
                position: v.position.to_array(),
                u: v.uv.x,
                normal: v.normal.to_array(),
                v: v.uv.y,
            })
            .collect();
        let indices: Vec<GpuTriIndices> = scene
            .triangles
            .iter()
            .map(|t| GpuTriIndices {
                idx: t.indices,
                material: t.material,
            })
            .collect();
        let materials: Vec<GpuMaterial> = scene.materials.iter().map(gpu_material).collect();
        let (textures, texels) = gpu_textures(scene);
        let light_set = LightSet::new(gpu_lights(scene));
        let lights = &light_set.lights;
        let tri_lights = triangle_lights(scene.triangles.len(), lights);
        let buffers = vec![
            Buffer::from_slice(ctx, "bvh nodes", &bvh.nodes)?,
            Buffer::from_slice(ctx, "bvh triangles", &bvh.triangles)?,
            Buffer::from_slice(ctx, "vertices", &vertices)?,
            Buffer::from_slice(ctx, "triangle indices", &indices)?,
            Buffer::from_slice(ctx, "materials", &materials)?,
            Buffer::from_slice(ctx, "lights", lights)?,
            Buffer::from_slice(ctx, "power alias table", &light_set.power.table)?,
            Buffer::from_slice(ctx, "light hierarchy nodes", &light_set.hierarchy.nodes)?,
            Buffer::from_slice(ctx, "light hierarchy trails", &light_set.hierarchy.trails)?,
            Buffer::from_slice(ctx, "textures", &textures)?,
            Buffer::from_slice(ctx, "texels", &texels)?,
            Buffer::from_slice(ctx, "triangle lights", &tri_lights)?,
        ];
        let a = |i: usize| split_address(buffers[i].address());
        let refs = GpuSceneRefs {
            nodes: a(0),
            triangles: a(1),
            vertices: a(2),
            indices: a(3),
            materials: a(4),
            lights: a(5),
            textures: a(9),
            texels: a(10),
            tri_lights: a(11),
        };
        Ok(Self {
            bvh,
            light_count: lights.len() as u32,
            sampler_arrays: [a(6), a(7), a(8)],
            light_set,
            refs,
            _buffers: buffers,
        })
    }

    /// The device addresses a shader needs to run light sampler `kind`.
    pub fn sampler_refs(&self, kind: SamplerKind) -> GpuSamplerRefs {
        let [alias, nodes, trails] = self.sampler_arrays;
        GpuSamplerRefs {
            alias,
            nodes,
            trails,
            kind: kind.gpu_id(),
            light_count: self.light_count,
        }
    }

    /// Bytes on the device.
    pub fn device_bytes(&self) -> u64 {
        self._buffers.iter().map(|b| b.size()).sum()
    }
}

fn gpu_material(m: &crate::scene::Material) -> GpuMaterial {
    GpuMaterial {
        base_color: m.base_color,
        emission: m.emission.to_array(),
        flags: if m.double_sided {
            MATERIAL_DOUBLE_SIDED
        } else {
            0
        },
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
        let flags = if t.sampler.nearest {
            TEXTURE_NEAREST
        } else {
            0
        } | wrap(t.sampler.wrap_s) << TEXTURE_WRAP_S_SHIFT
            | wrap(t.sampler.wrap_t) << TEXTURE_WRAP_T_SHIFT
            | if t.srgb { TEXTURE_SRGB } else { 0 };
        table.push(GpuTexture {
            offset: texels.len() as u32,
            width: t.width,
            height: t.height,
            flags,
        });
        texels.extend(
            t.rgba8
                .chunks_exact(4)
                .map(|c| u32::from_le_bytes([c[0], c[1], c[2], c[3]])),
        );
    }
    (table, texels)
}

/// Per triangle, the index of its area light in `lights`, or `MISS`.
pub fn triangle_lights(triangles: usize, lights: &[GpuLight]) -> Vec<u32> {
    let mut map = vec![MISS; triangles];
    for (i, l) in lights.iter().enumerate() {
        if l.kind & 0xff == LIGHT_TRIANGLE {
            map[l.b[3].to_bits() as usize] = i as u32;
        }
    }
    map
}
