//! A scene whose triangle array exceeds lavapipe's 128 MiB per storage-buffer binding still traces
//! and renders: the BVH through texel bindings (2 GiB of RGBA32UI texels) and through buffer
//! device addresses; the path tracer reads every array as texels (tests/path_tracer.rs shows its
//! address variants render the same bits).

mod common;

use glam::Vec3;
use shadowguide::layout::{GpuRay, GpuTriangle, MISS};
use shadowguide::lights::SamplerKind;
use shadowguide::render::{GpuScene, GpuTracer, PathTracer, PixelFilter, PtSettings};
use shadowguide::scene::{Camera, PunctualKind, PunctualLight};
use shadowguide::vk::ShaderLibrary;

const BINDING_LIMIT: usize = 128 << 20;

#[test]
fn three_million_triangles_past_the_binding_limit() {
    let mut scene = common::terrain(1225);
    assert!(scene.triangles.len() >= 3_000_000);
    scene.punctual_lights.push(PunctualLight {
        name: "lamp".into(),
        position: Vec3::new(0.5, 1.5, 0.5),
        direction: -Vec3::Y,
        intensity: Vec3::splat(2.0),
        kind: PunctualKind::Point,
    });
    let ctx = common::gpu();
    let shaders = ShaderLibrary::embedded().unwrap();
    let gpu_scene = GpuScene::upload(&ctx, &scene).unwrap();
    let bvh = &gpu_scene.bvh;
    assert!(bvh.triangle_bytes() > BINDING_LIMIT, "the test must exceed one binding");

    // Rays straight down onto the triangles stored last, beyond the first 128 MiB.
    let per = std::mem::size_of::<GpuTriangle>();
    let first_far = BINDING_LIMIT / per + 1;
    let rays: Vec<GpuRay> = bvh.triangles[first_far..]
        .iter()
        .step_by(7)
        .map(|t| {
            let v0 = Vec3::new(t.v0[0], t.v0[1], t.v0[2]);
            let c = v0 + (Vec3::from_slice(&t.e1[..3]) + Vec3::from_slice(&t.e2[..3])) / 3.0;
            GpuRay { origin: (c + Vec3::Y).to_array(), tmin: 0.0, dir: [0.0, -1.0, 0.0], tmax: f32::INFINITY }
        })
        .collect();
    let cpu = bvh.trace_batch(&rays, false);
    let far_ids: std::collections::HashSet<u32> =
        bvh.triangles[first_far..].iter().map(|t| t.v0[3].to_bits()).collect();
    for tracer in [GpuTracer::new(&ctx, &shaders).unwrap(), GpuTracer::new(&ctx, &shaders).unwrap().through_addresses()]
    {
        let gpu = tracer.trace(&gpu_scene, &rays, false).unwrap();
        let mut far_hits = 0;
        for (g, c) in gpu.iter().zip(&cpu) {
            assert_eq!(g.tri, c.tri);
            assert!(g.tri != MISS);
            far_hits += far_ids.contains(&g.tri) as usize;
        }
        assert!(far_hits * 10 > rays.len() * 9, "only {far_hits} of {} hits beyond 128 MiB", rays.len());
    }

    let above = Camera::look_at("above", Vec3::new(0.5, 1.2, 1.4), Vec3::new(0.5, 0.0, 0.5), 0.9);
    let settings = PtSettings {
        width: 32,
        height: 32,
        spp: 1,
        seed: 1,
        max_depth: 2,
        shadow_rays: 1,
        sampler: SamplerKind::Power,
        pixel_filter: PixelFilter::Box,
        pattern: Default::default(),
        solid_angle_lights: false,
        roulette: Default::default(),
        lambert_only: true,
        guide: Default::default(),
        psf: None,
    };
    let tracer = PathTracer::new(&ctx, &shaders).unwrap();
    let image = tracer.render(&gpu_scene, &above, &settings, false, |_, _| {}).unwrap().0;
    let lit = image.mean.iter().filter(|p| p[1] > 0.0).count();
    assert!(image.mean.iter().all(|p| p.iter().all(|c| c.is_finite())));
    assert!(lit > 32 * 32 / 4, "only {lit} pixels lit");
    common::assert_validation_clean(&ctx);
}
