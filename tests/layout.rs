//! The buffer layouts that Rust writes (src/layout.rs) are the ones GLSL reads
//! (glsl/layout.glsl): `layout_probe.comp` reads element 1 of every shared array through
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

/// Every `const` of layout.glsl with its Rust twin, in the order `put_constants` writes them
/// (then NO_TRAIL and the learned-b floats, checked below).
const CONSTANTS: &[(&str, u32)] = &[
    ("MISS", MISS),
    ("MATERIAL_DOUBLE_SIDED", MATERIAL_DOUBLE_SIDED),
    ("TEXTURE_NEAREST", TEXTURE_NEAREST),
    ("TEXTURE_WRAP_REPEAT", TEXTURE_WRAP_REPEAT),
    ("TEXTURE_WRAP_MIRRORED", TEXTURE_WRAP_MIRRORED),
    ("TEXTURE_WRAP_CLAMP", TEXTURE_WRAP_CLAMP),
    ("TEXTURE_WRAP_S_SHIFT", TEXTURE_WRAP_S_SHIFT),
    ("TEXTURE_WRAP_T_SHIFT", TEXTURE_WRAP_T_SHIFT),
    ("TEXTURE_SRGB", TEXTURE_SRGB),
    ("LIGHT_TRIANGLE", LIGHT_TRIANGLE),
    ("LIGHT_POINT", LIGHT_POINT),
    ("LIGHT_SPOT", LIGHT_SPOT),
    ("LIGHT_TWO_SIDED", LIGHT_TWO_SIDED),
    ("LIGHT_PARALLELOGRAM", LIGHT_PARALLELOGRAM),
    ("LIGHT_NODE_LEAF", LIGHT_NODE_LEAF),
    ("LIGHT_NODE_CHILDREN_SHIFT", LIGHT_NODE_CHILDREN_SHIFT),
    ("LIGHT_NODE_TWO_SIDED", LIGHT_NODE_TWO_SIDED),
    ("LIGHT_NODE_SPOT", LIGHT_NODE_SPOT),
    ("LIGHT_TREE_MAX_DEPTH", LIGHT_TREE_MAX_DEPTH),
    ("SAMPLER_UNIFORM", SAMPLER_UNIFORM),
    ("SAMPLER_POWER", SAMPLER_POWER),
    ("SAMPLER_HIERARCHY", SAMPLER_HIERARCHY),
    ("PATH_ALIVE", PATH_ALIVE),
    ("PATH_FILTERED", PATH_FILTERED),
    ("GUIDE_ENABLED", GUIDE_ENABLED),
    ("GUIDE_JITTER", GUIDE_JITTER),
    ("GUIDE_NORMAL", GUIDE_NORMAL),
    ("GUIDE_LEARN", GUIDE_LEARN),
    ("GUIDE_DIRECTION", GUIDE_DIRECTION),
    ("GUIDE_LAYER", GUIDE_LAYER),
    ("GUIDE_SPLIT", GUIDE_SPLIT),
    ("GUIDE_LEARN_B", GUIDE_LEARN_B),
    ("GUIDE_Q_RMS", GUIDE_Q_RMS),
    ("GUIDE_BSDF", GUIDE_BSDF),
    ("GUIDE_STEP_ASIDE", GUIDE_STEP_ASIDE),
    ("GUIDE_FINE_GLOSSY", GUIDE_FINE_GLOSSY),
    ("GUIDE_B_CANDIDATE_COUNT", shadowguide::guide::cdf::B_CANDIDATES.len() as u32),
    ("GUIDE_B_STATS", shadowguide::guide::cdf::B_STATS as u32),
    ("GUIDE_GIVE_UPS", GUIDE_GIVE_UPS as u32),
    ("GUIDE_FULL_DROPS", GUIDE_FULL_DROPS as u32),
    ("GUIDE_FLOAT_GIVE_UPS", GUIDE_FLOAT_GIVE_UPS as u32),
    ("GUIDE_MIXING_CELLS", GUIDE_MIXING_CELLS as u32),
    ("GUIDE_STEPPED_ASIDE", GUIDE_STEPPED_ASIDE as u32),
    ("GUIDE_CONFIDENT_CELLS", GUIDE_CONFIDENT_CELLS as u32),
    ("GUIDE_ENTRY_PROBES", GUIDE_ENTRY_PROBES),
    ("GUIDE_SORTED_MASK", GUIDE_SORTED_MASK),
    ("GUIDE_CLAIM_UNIT", GUIDE_CLAIM_UNIT),
    ("GUIDE_CONFIDENT_COUNT_CAP", shadowguide::guide::cdf::CONFIDENT_COUNT_CAP),
    ("FILTER_BOX", FILTER_BOX),
    ("FILTER_CENTER", FILTER_CENTER),
    ("FILTER_TENT", FILTER_TENT),
    ("PT_LAMBERT_ONLY", PT_LAMBERT_ONLY),
    ("PT_INDEPENDENT_SAMPLES", PT_INDEPENDENT_SAMPLES),
    ("PT_SOBOL", PT_SOBOL),
    ("PT_ZSOBOL", PT_ZSOBOL),
    ("PT_SOLID_ANGLE", PT_SOLID_ANGLE),
    ("PT_ROULETTE_LINEAR", PT_ROULETTE_LINEAR),
    ("PT_ROULETTE_START_SHIFT", PT_ROULETTE_START_SHIFT),
    ("WIDE_WIDTH", WIDE_WIDTH),
    ("WIDE_EMPTY", WIDE_EMPTY),
    ("WIDE_COUNT_BITS", WIDE_COUNT_BITS),
    ("WIDE_STACK_SIZE", WIDE_STACK_SIZE),
    ("PSF_ENABLED", PSF_ENABLED),
    ("PSF_JITTER", PSF_JITTER),
    ("PSF_NORMAL", PSF_NORMAL),
    ("PSF_DIRECTION", PSF_DIRECTION),
    ("PSF_GIVE_UPS", PSF_GIVE_UPS as u32),
    ("PSF_FLOAT_GIVE_UPS", PSF_FLOAT_GIVE_UPS as u32),
    ("PSF_JITTER_SIDE", PSF_JITTER_SIDE),
];
const FLOAT_CONSTANTS: [&str; 7] = [
    "NO_TRAIL",
    "GUIDE_B_CANDIDATES",
    "GUIDE_B_MIN_SAMPLES",
    "GUIDE_B_PRIOR_SAMPLES",
    "GUIDE_B_STRATIFIED_EDGE",
    "GUIDE_NARROW_LOBE_ALPHA",
    "PSF_MIN_ALBEDO",
];

/// The words `put_constants` writes, from the Rust declarations.
fn constant_words() -> Vec<u32> {
    use shadowguide::guide::cdf::{B_CANDIDATES, B_MIN_SAMPLES, B_PRIOR_SAMPLES, B_STRATIFIED_EDGE};
    let mut words: Vec<u32> = CONSTANTS.iter().map(|&(_, v)| v).collect();
    words.extend(NO_TRAIL);
    words.extend(B_CANDIDATES.iter().map(|b| b.to_bits()));
    words.extend([
        B_MIN_SAMPLES.to_bits(),
        B_PRIOR_SAMPLES.to_bits(),
        B_STRATIFIED_EDGE.to_bits(),
        shadowguide::guide::NARROW_LOBE_ALPHA.to_bits(),
        PSF_MIN_ALBEDO.to_bits(),
    ]);
    words
}

/// Every constant layout.glsl declares has a row above: none is left to agree by luck.
#[test]
fn every_glsl_constant_is_checked() {
    let text = include_str!("../glsl/layout.glsl");
    let declared: Vec<&str> = text
        .lines()
        .filter_map(|l| l.strip_prefix("const "))
        .filter_map(|l| l.split_whitespace().nth(1))
        .map(|name| name.split('[').next().unwrap())
        .collect();
    assert!(declared.len() > 30, "parsed too few constants: {declared:?}");
    for name in declared {
        let checked = CONSTANTS.iter().any(|&(n, _)| n == name) || FLOAT_CONSTANTS.contains(&name);
        assert!(checked, "{name} in layout.glsl has no row in CONSTANTS (tests/layout.rs)");
    }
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
        self.array_read::<T>(tag, 1)
    }

    /// An array the probe reads `reads` times (as a struct, then decoded from texels).
    fn array_read<T: Pod>(&mut self, tag: u32, reads: usize) -> [u32; 2] {
        let data: Vec<T> = pair(tag);
        for _ in 0..reads {
            self.words.extend(words_of(&data[1]));
        }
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
    let nodes = e.array::<GpuWideNode>(1);
    let triangles = e.array::<GpuTriangle>(2);
    let vertices = e.array_read::<GpuVertex>(3, 2);
    let indices = e.array_read::<GpuTriIndices>(4, 2);
    let materials = e.array_read::<GpuMaterial>(5, 2);
    let lights = e.array_read::<GpuLight>(6, 2);
    let textures = e.array::<GpuTexture>(7);
    let alias = e.array_read::<GpuAliasEntry>(8, 2);
    let light_nodes = e.array_read::<GpuLightNode>(9, 2);
    let trails = e.array::<[u32; 2]>(10);
    let bound_first = e.buffers.len();
    e.array::<GpuRay>(11);
    e.array_read::<GpuHit>(12, 2);
    e.array::<GpuCamera>(13);
    e.array_read::<GpuPathState>(14, 2);
    e.array_read::<GpuShadowRay>(15, 2);
    e.array::<GpuPtGlobals>(16);
    e.array::<GpuLightQuery>(17);
    e.array::<GpuPsfVertex>(18);
    e.array::<PtPush>(19);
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
    let constants_start = expected.len();
    expected.extend(constant_words());

    let out = Buffer::zeroed(&ctx, "probe out", 8192).unwrap();
    let pipeline = Pipeline::new(
        &ctx,
        "layout_probe",
        shaders.get("layout_probe").unwrap(),
        10,
        std::mem::size_of::<ProbePush>() as u32,
    )
    .unwrap();
    let mut bound: Vec<&Buffer> = vec![&out];
    bound.extend(&e.buffers[bound_first..]);
    let set = pipeline.bind(&bound).unwrap();
    ctx.submit(|rec| rec.dispatch(&pipeline, &set, &push, [1, 1, 1])).unwrap();

    let got: Vec<u32> = out.read(&ctx, expected.len()).unwrap();
    for (i, (g, w)) in got.iter().zip(&expected).enumerate() {
        let what = match i.checked_sub(constants_start) {
            Some(c) => CONSTANTS.get(c).map_or("a float constant", |&(name, _)| name).to_string(),
            None => format!("word {i}"),
        };
        assert_eq!(g, w, "{what}: GLSL read {g:#x}, Rust wrote {w:#x}");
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
