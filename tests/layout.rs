//! The buffer layouts that Rust writes (src/layout.rs) are the ones GLSL reads
//! (glsl/include/layout.glsl): `layout_probe.comp` reads element 1 of every shared array through
//! the shaders' own declarations and writes each field's bits in declaration order. Element 1, not
//! 0, so that a wrong array stride shows as well as a wrong offset.

mod common;

use bytemuck::Pod;
use shadowguide::layout::*;
use shadowguide::vk::{Buffer, Context, Pipeline, ShaderLibrary};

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
    sampler: GpuSamplerRefs,
    a: u32,
    b: u32,
    c: [u32; 2],
}

/// Uploads `data` and returns its buffer, remembering element 1's words as expected output.
struct Expect<'a> {
    ctx: &'a Context,
    words: Vec<u32>,
    buffers: Vec<Buffer>,
}

impl Expect<'_> {
    fn array<T: Pod>(&mut self, tag: u32) -> [u32; 2] {
        let data: Vec<T> = pair(tag);
        self.words.extend(words_of(&data[1]));
        let b = Buffer::from_slice(self.ctx, "probe input", &data).unwrap();
        let a = split_address(b.address());
        self.buffers.push(b);
        a
    }
}

#[test]
fn rust_and_glsl_layouts_agree() {
    let ctx = common::gpu();
    let shaders = ShaderLibrary::embedded().unwrap();
    let mut e = Expect { ctx: &ctx, words: Vec::new(), buffers: Vec::new() };
    // Order = the probe's reading order.
    let nodes = e.array::<GpuBvhNode>(1);
    let triangles = e.array::<GpuTriangle>(2);
    let vertices = e.array::<GpuVertex>(3);
    let indices = e.array::<GpuTriIndices>(4);
    let materials = e.array::<GpuMaterial>(5);
    let lights = e.array::<GpuLight>(6);
    let textures = e.array::<GpuTexture>(7);
    let alias = e.array::<GpuAliasEntry>(8);
    let light_nodes = e.array::<GpuLightNode>(9);
    let trails = e.array::<[u32; 2]>(10);
    let bound_first = e.buffers.len();
    e.array::<GpuRay>(11);
    e.array::<GpuHit>(12);
    e.array::<GpuCamera>(13);
    e.array::<GpuPathState>(14);
    e.array::<GpuShadowRay>(15);
    e.array::<GpuPtGlobals>(16);
    e.array::<GpuLightQuery>(17);
    let scene = GpuSceneRefs {
        nodes,
        triangles,
        vertices,
        indices,
        materials,
        lights,
        textures,
        texels: [91, 92],
        tri_lights: [93, 94],
    };
    let sampler = GpuSamplerRefs { alias, nodes: light_nodes, trails, kind: 95, light_count: 96 };
    let push = ProbePush { scene, sampler, a: 0xA1, b: 0xB2, c: [0xC3, 0xC4] };
    let mut expected = e.words.clone();
    expected.extend(words_of(&scene));
    expected.extend(words_of(&sampler));
    expected.extend([0xA1, 0xB2, 0xC3, 0xC4]);

    let out = Buffer::zeroed(&ctx, "probe out", 8192).unwrap();
    let pipeline = Pipeline::new(
        &ctx,
        "layout_probe",
        shaders.get("layout_probe").unwrap(),
        8,
        std::mem::size_of::<ProbePush>() as u32,
    )
    .unwrap();
    let mut bound: Vec<&Buffer> = vec![&out];
    bound.extend(&e.buffers[bound_first..]);
    let set = pipeline.bind(&bound).unwrap();
    ctx.submit(|rec| rec.dispatch(&pipeline, &set, &push, [1, 1, 1])).unwrap();

    let got: Vec<u32> = out.read(&ctx, expected.len()).unwrap();
    for (i, (g, w)) in got.iter().zip(&expected).enumerate() {
        assert_eq!(g, w, "word {i}: GLSL read {g:#x}, Rust wrote {w:#x}");
    }
    // Push constants fit the 128 bytes every Vulkan device guarantees.
    for size in [
        std::mem::size_of::<TracePush>(),
        std::mem::size_of::<LightProbePush>(),
        std::mem::size_of::<PtPush>(),
        std::mem::size_of::<ProbePush>(),
    ] {
        assert!(size <= 128, "{size} bytes of push constants");
    }
    drop(e);
    common::assert_validation_clean(&ctx);
}
