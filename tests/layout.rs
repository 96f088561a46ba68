//! The buffer layouts that Rust writes (src/layout.rs) are the ones GLSL reads
//! (glsl/include/layout.glsl): `layout_probe.comp` reads element 1 of every shared array through
//! the shaders' own declarations and writes each field's bits in declaration order.

mod common;

use bytemuck::Pod;
use shadowguide::layout::*;
use shadowguide::vk::{Buffer, Pipeline, ShaderLibrary};

/// Two elements, every 32-bit word distinct, so a wrong offset or stride reads a wrong value.
fn pair<T: Pod>(tag: u32) -> Vec<T> {
    let words = 2 * std::mem::size_of::<T>() / 4;
    let values: Vec<u32> = (0..words as u32).map(|i| (tag << 16) | (i + 1)).collect();
    bytemuck::pod_collect_to_vec(&values)
}

fn words_of<T: Pod>(v: &T) -> Vec<u32> {
    bytemuck::pod_collect_to_vec(bytemuck::bytes_of(v))
}

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct ProbePush {
    scene: GpuSceneRefs,
    a: u32,
    b: u32,
    c: [u32; 2],
}

#[test]
fn rust_and_glsl_layouts_agree() {
    let ctx = common::gpu();
    let shaders = ShaderLibrary::embedded().unwrap();
    let nodes: Vec<GpuBvhNode> = pair(1);
    let tris: Vec<GpuTriangle> = pair(2);
    let verts: Vec<GpuVertex> = pair(3);
    let idx: Vec<GpuTriIndices> = pair(4);
    let mats: Vec<GpuMaterial> = pair(5);
    let lights: Vec<GpuLight> = pair(6);
    let rays: Vec<GpuRay> = pair(7);
    let hits: Vec<GpuHit> = pair(8);
    let cams: Vec<GpuCamera> = pair(9);
    let b = |name, bytes: &[u8]| Buffer::from_slice(&ctx, name, bytes).unwrap();
    let scene_bufs = [
        b("nodes", bytemuck::cast_slice(&nodes)),
        b("tris", bytemuck::cast_slice(&tris)),
        b("verts", bytemuck::cast_slice(&verts)),
        b("idx", bytemuck::cast_slice(&idx)),
        b("mats", bytemuck::cast_slice(&mats)),
        b("lights", bytemuck::cast_slice(&lights)),
    ];
    let a = |i: usize| split_address(scene_bufs[i].address());
    let push = ProbePush {
        scene: GpuSceneRefs {
            nodes: a(0),
            triangles: a(1),
            vertices: a(2),
            indices: a(3),
            materials: a(4),
            lights: a(5),
        },
        a: 0xA1,
        b: 0xB2,
        c: [0xC3, 0xC4],
    };
    let ray_buf = b("rays", bytemuck::cast_slice(&rays));
    let hit_buf = b("hits", bytemuck::cast_slice(&hits));
    let cam_buf = b("cams", bytemuck::cast_slice(&cams));
    let out = Buffer::zeroed(&ctx, "probe out", 4096).unwrap();
    let pipeline = Pipeline::new(
        &ctx,
        "layout_probe",
        shaders.get("layout_probe").unwrap(),
        4,
        std::mem::size_of::<ProbePush>() as u32,
    )
    .unwrap();
    let set = pipeline
        .bind(&[&out, &ray_buf, &hit_buf, &cam_buf])
        .unwrap();
    ctx.submit(|rec| rec.dispatch(&pipeline, &set, &push, [1, 1, 1]))
        .unwrap();

    let mut expected = Vec::new();
    expected.extend(words_of(&nodes[1]));
    expected.extend(words_of(&tris[1]));
    expected.extend(words_of(&verts[1]));
    expected.extend(words_of(&idx[1]));
    expected.extend(words_of(&mats[1]));
    expected.extend(words_of(&lights[1]));
    expected.extend(words_of(&rays[1]));
    expected.extend(words_of(&hits[1]));
    expected.extend(words_of(&cams[1]));
    expected.extend([0xA1, 0xB2, 0xC3, 0xC4]);
    let got: Vec<u32> = out.read(&ctx, expected.len()).unwrap();
    for (i, (g, e)) in got.iter().zip(&expected).enumerate() {
        assert_eq!(g, e, "word {i}: GLSL read {g:#x}, Rust wrote {e:#x}");
    }
    // The push-constant structs the passes declare have the sizes the Rust side pushes.
    assert_eq!(std::mem::size_of::<TracePush>(), 64);
    assert_eq!(std::mem::size_of::<DirectPush>(), 80);
    assert_eq!(
        std::mem::size_of::<ProbePush>(),
        std::mem::size_of::<TracePush>()
    );
    common::assert_validation_clean(&ctx);
}
