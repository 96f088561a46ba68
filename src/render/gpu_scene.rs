//! The scene on the device: BVH, shading data, materials and lights, reached by device address.

use anyhow::Result;
use glam::Vec3;

use crate::bvh::Bvh;
use crate::layout::*;
use crate::lights::gpu_lights;
use crate::scene::Scene;
use crate::vk::{Buffer, Context};

pub struct GpuScene {
    pub bvh: Bvh,
    pub light_count: u32,
    pub refs: GpuSceneRefs,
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
        let materials: Vec<GpuMaterial> = scene
            .materials
            .iter()
            .map(|m| GpuMaterial {
                base_color: m.base_color,
                emission: m.emission.to_array(),
                flags: if m.double_sided {
                    MATERIAL_DOUBLE_SIDED
                } else {
                    0
                },
            })
            .collect();
        let lights = gpu_lights(scene);
        let buffers = vec![
            Buffer::from_slice(ctx, "bvh nodes", &bvh.nodes)?,
            Buffer::from_slice(ctx, "bvh triangles", &bvh.triangles)?,
            Buffer::from_slice(ctx, "vertices", &vertices)?,
            Buffer::from_slice(ctx, "triangle indices", &indices)?,
            Buffer::from_slice(ctx, "materials", &materials)?,
            Buffer::from_slice(ctx, "lights", &lights)?,
        ];
        let a = |i: usize| split_address(buffers[i].address());
        let refs = GpuSceneRefs {
            nodes: a(0),
            triangles: a(1),
            vertices: a(2),
            indices: a(3),
            materials: a(4),
            lights: a(5),
        };
        Ok(Self {
            bvh,
            light_count: lights.len() as u32,
            refs,
            _buffers: buffers,
        })
    }

    /// Bytes on the device.
    pub fn device_bytes(&self) -> u64 {
        self._buffers.iter().map(|b| b.size()).sum()
    }
}
