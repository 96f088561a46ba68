//! The CPU reference renderer: the path tracer of the `pt_*.comp` passes written as a plain loop
//! per path (or per group of paths, a bounce at a time, where the light hierarchy is large:
//! `LOCKSTEP_FROM_LIGHTS`) over the same `SceneArrays`, the same samplers, BSDFs, textures and
//! random numbers.
//! Used for references and to check the GPU statistically.

use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Mutex;
use std::time::Instant;

use anyhow::Result;
use glam::{Vec2, Vec3};
use rayon::prelude::*;

use super::camera::camera_to_gpu;
use super::gpu_scene::SceneArrays;
use super::path_tracer::{GuideStats, PixelFilter, PtImage, PtSettings, PtStats};
use crate::bsdf::{basis, Bsdf};
use crate::guide::{photons, pixel_half, vertex_layer, CellRef, GridParams, GridVertex, HashGrid, LearnBatch, Mixture};
use crate::layout::*;
use crate::lights::{
    area_light_point, sample_light_point, triangle_point_pdf, LightChoice, LightPoint, LightSampler, OracleSampler,
    SamplerKind, ShadingPoint, ORACLE_POINTS,
};
use crate::prefetch::prefetch;
use crate::psf::{self, PsfTable};
use crate::rng::{photon_number, systematic_light_number, PathRng, ZSobolLayout};
use crate::scene::Camera;
use crate::texture;

fn v3(a: [f32; 3]) -> Vec3 {
    Vec3::from_array(a)
}

fn v4(a: [f32; 4]) -> Vec3 {
    Vec3::new(a[0], a[1], a[2])
}

fn power_heuristic(a: f32, b: f32) -> f32 {
    let (a2, b2) = (a * a, b * b);
    if a2 + b2 > 0.0 {
        a2 / (a2 + b2)
    } else {
        0.0
    }
}

fn tent(u: f32) -> f32 {
    if u < 0.5 {
        (2.0 * u).sqrt() - 1.0
    } else {
        1.0 - (2.0 - 2.0 * u).sqrt()
    }
}

/// Offset along the normal on the side of `toward` (as `offset_origin` in shading.glsl).
fn offset_origin(p: Vec3, n: Vec3, toward: Vec3) -> Vec3 {
    let scale = 1e-4 * p.abs().max_element().max(1.0);
    p + if n.dot(toward) >= 0.0 { n } else { -n } * scale
}

struct Surface {
    position: Vec3,
    geometric_normal: Vec3,
    shading_normal: Vec3,
    uv: Vec2,
    material: u32,
}

struct Tracer<'a> {
    a: &'a SceneArrays,
    /// The classic sampler, or a guided sampler's fallback.
    sampler: &'a dyn LightSampler,
    /// The hash grid of partial CDFs, for the guided samplers.
    grid: Option<&'a HashGrid>,
    /// The path space filter's cells, when filtering.
    psf: Option<&'a GridParams>,
    settings: &'a PtSettings,
    /// Where the pixels' samples sit in ZSobol's sequence (`settings.zsobol_layout()`, once).
    zsobol: ZSobolLayout,
}

/// The light sampler NEE uses at one vertex, chosen once: the oracle's pmf there, a guided cell's
/// mixture, or the classic sampler. Kept for the next vertex's MIS weight on a BSDF hit (a
/// copy: the oracle's arrays are copied, once per vertex that also traced a ray to every light).
#[derive(Clone)]
enum VertexSampler<'a> {
    Oracle(OracleSampler),
    Guided(Mixture<'a>),
    Classic(&'a dyn LightSampler),
}

impl VertexSampler<'_> {
    fn get(&self) -> &dyn LightSampler {
        match self {
            VertexSampler::Oracle(o) => o,
            VertexSampler::Guided(m) => m,
            VertexSampler::Classic(s) => *s,
        }
    }
}

impl<'a> Tracer<'a> {
    /// Every light's contribution at this vertex, visibility included (a shadow ray to each of
    /// `ORACLE_POINTS` points spread over an area light, one to a point light), made into a pmf:
    /// the best a light-selection pmf can do, at O(lights) rays.
    fn oracle(
        &self,
        ctx: &ShadingPoint,
        bsdf: &Bsdf,
        wo_local: Vec3,
        local: &dyn Fn(Vec3) -> Vec3,
        ng: Vec3,
        rays: &mut u64,
    ) -> OracleSampler {
        let lights = &self.a.light_set.lights;
        let mut contribution_at = |l: &GpuLight, u: Vec2| -> f32 {
            let Some(lp) = self.sample_light_point(l, ctx.p, u) else { return 0.0 };
            if ng.dot(lp.wi) <= 0.0 {
                return 0.0;
            }
            let wi = local(lp.wi);
            let c = crate::bsdf::luminance(bsdf.eval(wo_local, wi) * lp.li) * wi.z / lp.pdf;
            if c <= 0.0
                || !c.is_finite()
                || self.occluded(offset_origin(ctx.p, ng, lp.wi), ctx.p + lp.wi * lp.dist, rays)
            {
                return 0.0;
            }
            c
        };
        let contributions: Vec<f32> = lights
            .iter()
            .map(|l| {
                if l.kind & 0xff != LIGHT_TRIANGLE {
                    return contribution_at(l, Vec2::ZERO);
                }
                ORACLE_POINTS.iter().map(|&u| contribution_at(l, u)).sum::<f32>() / ORACLE_POINTS.len() as f32
            })
            .collect();
        OracleSampler::new(&contributions, self.sampler, ctx)
    }

    fn surface(&self, hit: &GpuHit) -> Surface {
        let tri = self.a.indices[hit.tri as usize];
        let [va, vb, vc] = tri.idx.map(|i| self.a.vertices[i as usize]);
        let w = 1.0 - hit.u - hit.v;
        let (pa, pb, pc) = (v3(va.position), v3(vb.position), v3(vc.position));
        let ng = (pb - pa).cross(pc - pa).normalize();
        let n = w * v3(va.normal) + hit.u * v3(vb.normal) + hit.v * v3(vc.normal);
        let uv = |x: GpuVertex| Vec2::new(x.u, x.v);
        Surface {
            position: w * pa + hit.u * pb + hit.v * pc,
            geometric_normal: ng,
            shading_normal: if n.length_squared() > 0.0 { n.normalize() } else { ng },
            uv: w * uv(va) + hit.u * uv(vb) + hit.v * uv(vc),
            material: tri.material,
        }
    }

    /// The BSDF of material `m` at texture coordinates `uv`.
    fn bsdf(&self, m: &GpuMaterial, uv: Vec2) -> Bsdf {
        let s = self.settings;
        let mut base = Vec3::new(m.base_color[0], m.base_color[1], m.base_color[2]);
        if m.base_color_texture != MISS {
            base *= self.texture(m.base_color_texture, uv).truncate();
        }
        Bsdf::new(base, if s.lambert_only { 0.0 } else { m.metallic }, m.roughness, s.lambert_only)
    }

    /// Photon `index` of iteration `sample` (`guide::photons`): from a light `power` chooses, to
    /// its first hit, where the learning cells of both halves learn its light as a visible NEE
    /// sample of the hit point toward the photon's origin: with the weight that sample would have
    /// learned, and in the cells a camera vertex there would have looked up (seen from the camera
    /// where the camera is on the lit side, else head-on; at the camera's own vertex too, where a
    /// narrow lobe gives that one finer cells). The b statistics learn nothing: no mixture drew it.
    fn learn_photon(&self, g: &HashGrid, power: &dyn LightSampler, index: u32, sample: u32, learned: &mut LearnBatch) {
        let s = self.settings;
        let u = |k| photon_number(s.seed, sample, index, k);
        let nowhere = ShadingPoint { p: Vec3::ZERO, n: Vec3::ZERO };
        let Some((light, _)) = power.sample(&nowhere, u(0)) else {
            return;
        };
        let l = &self.a.light_set.lights[light as usize];
        let e = photons::emit(l, std::array::from_fn(|k| u(1 + k as u32)));
        let origin = e.area.map_or(e.origin, |(_, n)| offset_origin(e.origin, n, e.dir));
        let ray = GpuRay { origin: origin.to_array(), tmin: 0.0, dir: e.dir.to_array(), tmax: f32::INFINITY };
        let hit = self.a.bvh.trace(&ray, false);
        if hit.tri == MISS {
            return;
        }
        let surf = self.surface(&hit);
        let (p, mut ng, mut ns) = (surf.position, surf.geometric_normal, surf.shading_normal);
        if ng.dot(e.dir) > 0.0 {
            ng = -ng;
            ns = -ns;
        }
        let emission = |triangle, b| self.emitted_at(triangle, b);
        let Some(lp) = (match e.area {
            Some((b, _)) => area_light_point(l, p, b, s.solid_angle_lights, emission),
            None => sample_light_point(l, p, Vec2::ZERO, false, emission),
        }) else {
            return;
        };
        let to_camera = (g.params.camera - p).normalize_or_zero();
        let wo = if ng.dot(to_camera) > 0.0 { to_camera } else { ng };
        let bsdf = self.bsdf(&self.a.materials[surf.material as usize], surf.uv);
        let (tx, ty) = basis(ns);
        let frame = [tx, ty, ns];
        let wi_local = local_to(&frame, lp.wi);
        let (f, _) = bsdf.eval_pdf(local_to(&frame, wo), wi_local);
        if ng.dot(lp.wi) <= 0.0 || f == Vec3::ZERO || lp.li == Vec3::ZERO {
            return;
        }
        let weight = crate::guide::learn_weight(f, lp.li, wi_local.z, lp.pdf, s.guide.bsdf);
        if !(weight > 0.0 && weight.is_finite()) {
            return;
        }
        let jitter = [u(1 + photons::EMISSION_NUMBERS as u32), u(2 + photons::EMISSION_NUMBERS as u32)];
        let (deeper, first) =
            (vertex_layer(&bsdf, s.guide.fine_glossy, 1), vertex_layer(&bsdf, s.guide.fine_glossy, 0));
        let layers = if first == deeper { &[deeper][..] } else { &[deeper, first][..] };
        for &layer in layers {
            let v = GridVertex { p, n: ng, wo, layer };
            for half in 0..if g.split { 2 } else { 1 } {
                if let Some(slot) = g.learning_cell(&v, jitter, half) {
                    learned.learn(g, slot, light, weight);
                }
            }
        }
    }

    /// Iteration `sample`'s photons (`--guide-photons`), learned into the workers' `batches`.
    fn photons(&self, g: &HashGrid, sample: u32, batches: &[Mutex<LearnBatch>]) {
        let (photons, power) = (self.settings.guide.photons, self.a.light_set.sampler(SamplerKind::Power));
        (0..photons.div_ceil(PHOTONS_PER_TASK)).into_par_iter().for_each(|task| {
            let mut learned = batches[rayon::current_thread_index().unwrap_or(0) % batches.len()].lock().unwrap();
            for i in task * PHOTONS_PER_TASK..((task + 1) * PHOTONS_PER_TASK).min(photons) {
                self.learn_photon(g, power, i, sample, &mut learned);
            }
        });
    }

    fn texture(&self, index: u32, uv: Vec2) -> glam::Vec4 {
        texture::sample(&self.a.textures[index as usize], &self.a.texels, uv)
    }

    fn emitted(&self, m: &GpuMaterial, uv: Vec2) -> Vec3 {
        let e = v3(m.emission);
        if m.emissive_texture != MISS {
            e * self.texture(m.emissive_texture, uv).truncate()
        } else {
            e
        }
    }

    fn sample_light_point(&self, light: &GpuLight, p: Vec3, u: Vec2) -> Option<LightPoint> {
        sample_light_point(light, p, u, self.settings.solid_angle_lights, |triangle, b| self.emitted_at(triangle, b))
    }

    /// What emitting triangle `triangle` sends out at barycentric `b` (its texture included).
    fn emitted_at(&self, triangle: u32, b: Vec2) -> Vec3 {
        let tri = self.a.indices[triangle as usize];
        let m = &self.a.materials[tri.material as usize];
        let uv = if m.emissive_texture != MISS {
            let [v0, v1, v2] = tri.idx.map(|i| self.a.vertices[i as usize]);
            let uv = |x: GpuVertex| Vec2::new(x.u, x.v);
            (1.0 - b.x - b.y) * uv(v0) + b.x * uv(v1) + b.y * uv(v2)
        } else {
            Vec2::ZERO
        };
        self.emitted(m, uv)
    }

    /// Whether a shadow ray from `origin` to `target` is blocked; counts it in `rays` (a count per
    /// thread: one shared atomic counter cost the twin 6% in cache-line traffic between cores).
    fn occluded(&self, origin: Vec3, target: Vec3, rays: &mut u64) -> bool {
        let to = target - origin;
        let reach = to.length();
        let ray =
            GpuRay { origin: origin.to_array(), tmin: 0.0, dir: (to / reach).to_array(), tmax: reach * (1.0 - 1e-4) };
        *rays += 1;
        self.a.bvh.trace(&ray, true).tri != MISS
    }

    /// Whether the paths go a group at a time (`LOCKSTEP_FROM_LIGHTS`): the classic hierarchy,
    /// without a guide, over many lights.
    fn walks_in_lockstep(&self) -> bool {
        let s = self.settings;
        self.grid.is_none()
            && s.sampler != SamplerKind::Oracle
            && s.sampler.fallback() == SamplerKind::Hierarchy
            && self.a.light_count() >= LOCKSTEP_FROM_LIGHTS
    }

    /// A camera path at its pixel, its ray not yet traced.
    #[inline(always)]
    fn start(&self, camera: &GpuCamera, pixel: u32, sample: u32) -> PathState<'a> {
        let s = self.settings;
        let mut rng = PathRng::new(pixel, sample, s.seed).pattern(s.sample_pattern()).zsobol(
            pixel % s.width,
            pixel / s.width,
            self.zsobol,
        );
        let u = Vec2::from_array(rng.next_2d());
        let offset = match s.pixel_filter {
            PixelFilter::Center => Vec2::splat(0.5),
            PixelFilter::Tent => Vec2::splat(0.5) + Vec2::new(tent(u.x), tent(u.y)),
            PixelFilter::Box => u,
        };
        let film = (Vec2::new((pixel % s.width) as f32, (pixel / s.width) as f32) + offset)
            / Vec2::new(s.width as f32, s.height as f32);
        let ndc = Vec2::new(2.0 * film.x - 1.0, 1.0 - 2.0 * film.y);
        let dir = (v4(camera.forward) + ndc.x * v4(camera.right) + ndc.y * v4(camera.up)).normalize();
        PathState {
            pixel,
            rng,
            ray: GpuRay { origin: v4(camera.origin).to_array(), tmin: 0.0, dir: dir.to_array(), tmax: f32::INFINITY },
            beta: Vec3::ONE,
            radiance: Vec3::ZERO,
            previous: None,
            filter_vertex: GpuPsfVertex::default(),
            filtered: false,
        }
    }

    /// Traces the path's ray and adds what an emitter it hits sends back; the vertex it goes on
    /// from, or None where the path ends (a miss, or the last bounce).
    #[inline(always)]
    fn arrive(&self, path: &mut PathState<'a>, depth: u32, sample: u32, rays: &mut u64) -> Option<Vertex<'a>> {
        let s = self.settings;
        let k_count = s.shadow_rays_at(sample);
        let ray = &path.ray;
        let hit = self.a.bvh.trace(ray, false);
        if hit.tri == MISS {
            return None;
        }
        let surf = self.surface(&hit);
        let m = &self.a.materials[surf.material as usize];
        let wo = -v3(ray.dir);
        let emits = m.flags & MATERIAL_DOUBLE_SIDED != 0 || surf.geometric_normal.dot(wo) > 0.0;
        if v3(m.emission) != Vec3::ZERO && emits {
            let le = self.emitted(m, surf.uv);
            let light = self.a.tri_lights[hit.tri as usize];
            let mut weight = 1.0;
            if let Some(prev) = path.previous.as_ref().filter(|_| depth > 0 && light != MISS) {
                let l = &self.a.light_set.lights[light as usize];
                let cos_l = surf.geometric_normal.dot(wo).abs();
                let ctx = ShadingPoint { p: prev.p, n: prev.n };
                // The pmf NEE had at the previous vertex: same cell, same fallback.
                let pmf = prev.sampler.get().pmf(&ctx, light);
                // The distance from the point NEE measures from (the ray started at an offset).
                let pdf_light = pmf
                    * triangle_point_pdf(
                        l,
                        prev.p,
                        surf.position.distance_squared(prev.p),
                        cos_l,
                        s.solid_angle_lights,
                    );
                weight = power_heuristic(prev.pdf, k_count as f32 * pdf_light);
            }
            path.radiance += path.beta * le * weight;
        }
        if depth >= s.max_depth {
            return None;
        }
        let (mut ng, mut ns) = (surf.geometric_normal, surf.shading_normal);
        if ng.dot(wo) < 0.0 {
            ng = -ng;
            ns = -ns;
        }
        let bsdf = self.bsdf(m, surf.uv);
        let (tx, ty) = basis(ns);
        let frame = [tx, ty, ns];
        let wo_local = local_to(&frame, wo);

        let ctx = ShadingPoint { p: surf.position, n: ng };
        // The vertex's cell: learning claims it; sampling uses it if the snapshot learned it.
        let vertex = GridVertex { p: surf.position, n: ng, wo, layer: vertex_layer(&bsdf, s.guide.fine_glossy, depth) };
        let half = pixel_half(path.pixel, s.width);
        let rng = &mut path.rng;
        let cell = self.grid.map(|g| g.lookup(&vertex, [rng.pixel_f32(0), rng.pixel_f32(1)], half));
        // The first vertex diffuse enough is the path's filter vertex (as in pt_shade).
        if let (Some(params), Some(p)) = (self.psf, &s.psf) {
            if !path.filtered && psf::filters_at(&bsdf, p.min_alpha()) {
                path.filtered = true;
                let u = [rng.side_f32(PSF_JITTER_SIDE), rng.side_f32(PSF_JITTER_SIDE + 1)];
                let v = GridVertex { layer: 0, ..vertex };
                path.filter_vertex = psf::vertex(params, &v, u, path.radiance, path.beta, psf::albedo(&bsdf));
            }
        }
        let nee = if s.sampler == SamplerKind::Oracle {
            VertexSampler::Oracle(self.oracle(&ctx, &bsdf, wo_local, &|w| local_to(&frame, w), ng, rays))
        } else if let Some(g) = self.grid {
            VertexSampler::Guided(g.mixture(cell.and_then(|c| c.sample), self.sampler))
        } else {
            VertexSampler::Classic(self.sampler)
        };
        // One light sample: its numbers now, its light chosen by the caller (`choose_together`).
        let one = (k_count == 1).then(|| {
            let (u_light, u_point) = self.light_numbers(rng, 0, 1, 0.0);
            OneSample { u_light, u_point, chosen: None }
        });
        Some(Vertex { ctx, frame, bsdf, wo_local, cell, nee, one })
    }

    /// The numbers of light sample `k` of `n` at a vertex, the first's light number being
    /// `first`: the path's next ones for the samples every iteration draws, side numbers for the
    /// points of the warm-up's extra rays (as pt_shade: the same dimensions in every iteration);
    /// past the first, the light's number a systematic step from it where that stratifies the
    /// sampler's choices (`stratifies_systematic_numbers`; always for the warm-up's extra rays,
    /// which only the guided samplers draw), so that the n choices are one systematic sample.
    #[inline(always)]
    fn light_numbers(&self, rng: &mut PathRng, k: u32, n: u32, first: f32) -> (f32, Vec2) {
        let stratified = k < self.settings.shadow_rays;
        let (u_light, u_point) = if stratified {
            let (u_light, u_point) = rng.next_light_sample();
            (u_light, Vec2::from_array(u_point))
        } else {
            let side = 2 + 3 * k;
            (0.0, Vec2::new(rng.side_f32(side + 1), rng.side_f32(side + 2)))
        };
        let stepped = k > 0 && (self.settings.sampler.stratifies_systematic_numbers() || !stratified);
        (if stepped { systematic_light_number(first, k, n) } else { u_light }, u_point)
    }

    /// The lights of a group's vertices that take one light sample each, all of the classic
    /// sampler (`walks_in_lockstep`), chosen at once.
    fn choose_together(&self, vertices: &mut [Option<Vertex>; GROUP]) {
        let nowhere = ShadingPoint { p: Vec3::ZERO, n: Vec3::ZERO };
        let (mut ctxs, mut us, mut of, mut n) = ([nowhere; GROUP], [0f32; GROUP], [0usize; GROUP], 0);
        for (i, v) in vertices.iter().enumerate() {
            if let Some((v, one)) = v.as_ref().and_then(|v| Some((v, v.one?))) {
                debug_assert!(matches!(v.nee, VertexSampler::Classic(_)), "groups walk the classic sampler only");
                (ctxs[n], us[n], of[n], n) = (v.ctx, one.u_light, i, n + 1);
            }
        }
        let mut picks = [None; GROUP];
        self.sampler.choose_each(&ctxs[..n], &us[..n], &mut picks[..n]);
        for (&i, &pick) in of[..n].iter().zip(&picks) {
            if let Some(one) = vertices[i].as_mut().and_then(|v| v.one.as_mut()) {
                one.chosen = pick;
            }
            // Every chosen light asked for before the first is read (prefetch.rs): at 100k point
            // lights the records are 6 MB, one miss each.
            if let Some(c) = pick {
                prefetch(&self.a.light_set.lights[c.light as usize]);
            }
        }
    }

    /// Next-event estimation at the vertex (its light chosen already where it takes one sample),
    /// then the BSDF sample the path goes on with; false where the path ends there.
    /// `learned` holds this worker's learning until the caller flushes it into the grid.
    #[inline(always)]
    fn leave(
        &self,
        path: &mut PathState<'a>,
        v: &Vertex<'a>,
        sample: u32,
        depth: u32,
        rays: &mut u64,
        learned: &mut LearnBatch,
    ) -> bool {
        let s = self.settings;
        let k_count = s.shadow_rays_at(sample);
        let Vertex { ctx, frame, bsdf, wo_local, cell, ref nee, one } = *v;
        let (p, ng) = (ctx.p, ctx.n);
        let local = |w: Vec3| local_to(&frame, w);
        // Several light samples: every one's numbers first, in the order pt_shade draws them,
        // then the lights at once (the hierarchy evaluates the nodes they share once). One: drawn
        // and chosen already (zeroing the arrays for 64 cost a vertex more than its walk).
        let (one_point, one_choice);
        let (mut batch_lights, mut batch_points, mut batch_choices);
        let (u_points, choices): (&[Vec2], &[Option<LightChoice>]) = if let Some(one) = one {
            (one_point, one_choice) = ([one.u_point], [one.chosen]);
            (&one_point, &one_choice)
        } else {
            (batch_lights, batch_points, batch_choices) = ([0f32; 64], [Vec2::ZERO; 64], [None; 64]);
            let k_used = k_count as usize;
            for k in 0..k_count {
                (batch_lights[k as usize], batch_points[k as usize]) =
                    self.light_numbers(&mut path.rng, k, k_count, batch_lights[0]);
            }
            nee.get().choose_many(&ctx, &batch_lights[..k_used], &mut batch_choices[..k_used]);
            // All of the drawn lights asked for before the first is read (prefetch.rs).
            for choice in batch_choices[..k_used].iter().flatten() {
                prefetch(&self.a.light_set.lights[choice.light as usize]);
            }
            (&batch_points[..k_used], &batch_choices[..k_used])
        };
        for (&choice, &u_point) in choices.iter().zip(u_points) {
            // The guided pmf's parts (fallback pmf, q) feed the cell's b statistics.
            let Some(LightChoice { light, pmf, parts }) = choice else {
                continue;
            };
            if pmf <= 0.0 {
                continue;
            }
            let l = &self.a.light_set.lights[light as usize];
            let Some(lp) = self.sample_light_point(l, p, u_point) else {
                continue;
            };
            if ng.dot(lp.wi) <= 0.0 {
                continue;
            }
            let wi_local = local(lp.wi);
            let (f, bsdf_pdf) = bsdf.eval_pdf(wo_local, wi_local);
            if f == Vec3::ZERO || lp.li == Vec3::ZERO {
                continue;
            }
            let pdf_light = pmf * lp.pdf;
            let weight = if lp.delta { 1.0 } else { power_heuristic(k_count as f32 * pdf_light, bsdf_pdf) };
            let contribution = path.beta * f * wi_local.z * lp.li * weight / (pdf_light * k_count as f32);
            let origin = offset_origin(p, ng, lp.wi);
            let visible = !self.occluded(origin, p + lp.wi * lp.dist, rays);
            // What the cell's entry averages (0 when occluded).
            let learn = crate::guide::learn_weight(f, lp.li, wi_local.z, lp.pdf, s.guide.bsdf);
            let learn = if visible && learn > 0.0 && learn.is_finite() { learn } else { 0.0 };
            if visible {
                path.radiance += contribution;
            }
            if let (Some(g), Some(slot)) = (self.grid, cell.and_then(|c| c.learn)) {
                learned.learn(g, slot, light, learn);
                // Φ = cos · L / (p(x) · P(light)) for the b statistics.
                if let Some((fb, q)) = parts.filter(|_| g.learn_b) {
                    learned.learn_b_stats(g, slot, learn / pmf, fb / pmf, q / pmf);
                }
            }
        }

        let rng = &mut path.rng;
        let u_bsdf = rng.next_3d();
        let Some(wi_local) = bsdf.sample(wo_local, u_bsdf) else {
            return false;
        };
        let [tx, ty, ns] = frame;
        let wi = wi_local.x * tx + wi_local.y * ty + wi_local.z * ns;
        let (f, pdf) = bsdf.eval_pdf(wo_local, wi_local);
        if pdf <= 0.0 || ng.dot(wi) <= 0.0 || f == Vec3::ZERO {
            return false;
        }
        path.beta *= f * wi_local.z / pdf;
        let survival = s.roulette.survival(path.beta.max_element());
        if survival < 1.0 && s.roulette.plays_at(depth) {
            let q = (1.0 - survival).max(0.0);
            if rng.next_f32() < q {
                return false;
            }
            path.beta /= 1.0 - q;
        }
        path.ray =
            GpuRay { origin: offset_origin(p, ng, wi).to_array(), tmin: 0.0, dir: wi.to_array(), tmax: f32::INFINITY };
        path.previous = Some(Previous { p, n: ng, pdf, sampler: nee.clone() });
        true
    }

    /// One camera path: its radiance estimate and, when filtering, the record of its filter
    /// vertex (key 0: none); adds its shadow rays to `rays` and its learning to `learned`.
    fn path(
        &self,
        camera: &GpuCamera,
        pixel: u32,
        sample: u32,
        rays: &mut u64,
        learned: &mut LearnBatch,
    ) -> (Vec3, GpuPsfVertex) {
        let mut path = self.start(camera, pixel, sample);
        for depth in 0..=self.settings.max_depth {
            let Some(mut v) = self.arrive(&mut path, depth, sample, rays) else { break };
            if let Some(one) = v.one.as_mut() {
                one.chosen = v.nee.get().choose(&v.ctx, one.u_light);
            }
            if !self.leave(&mut path, &v, sample, depth, rays, learned) {
                break;
            }
        }
        (path.radiance, path.filter_vertex)
    }

    /// The camera paths of pixels `first..first + radiance.len()` (at most `GROUP`), a bounce at a
    /// time: their radiance estimates into `radiance` and, when filtering, the record of each one's
    /// filter vertex into `filtered` (key 0: none; None: not filtering). Adds their shadow rays to
    /// `rays` and their learning to `learned`.
    #[allow(clippy::too_many_arguments)]
    fn paths(
        &self,
        camera: &GpuCamera,
        first: u32,
        sample: u32,
        radiance: &mut [Vec3],
        mut filtered: Option<&mut [GpuPsfVertex]>,
        rays: &mut u64,
        learned: &mut LearnBatch,
    ) {
        let n = radiance.len().min(GROUP);
        let mut paths: [Option<PathState<'a>>; GROUP] =
            std::array::from_fn(|i| (i < n).then(|| self.start(camera, first + i as u32, sample)));
        let mut finish = |i: usize, path: &PathState| {
            radiance[i] = path.radiance;
            if let Some(slot) = filtered.as_deref_mut().and_then(|f| f.get_mut(i)) {
                *slot = path.filter_vertex;
            }
        };
        for depth in 0..=self.settings.max_depth {
            let mut vertices: [Option<Vertex<'a>>; GROUP] = std::array::from_fn(|_| None);
            for (i, slot) in paths.iter_mut().enumerate() {
                if let Some(path) = slot.as_mut() {
                    vertices[i] = self.arrive(path, depth, sample, rays);
                    if vertices[i].is_none() {
                        finish(i, path);
                        *slot = None;
                    }
                }
            }
            if paths.iter().all(Option::is_none) {
                return;
            }
            self.choose_together(&mut vertices);
            for (i, (slot, v)) in paths.iter_mut().zip(&vertices).enumerate() {
                let (Some(path), Some(v)) = (slot.as_mut(), v) else { continue };
                if !self.leave(path, v, sample, depth, rays, learned) {
                    finish(i, path);
                    *slot = None;
                }
            }
        }
        for (i, path) in paths.iter().enumerate() {
            if let Some(path) = path {
                finish(i, path);
            }
        }
    }
}

/// Photons a worker takes at a time (one lock of its learning batch).
const PHOTONS_PER_TASK: u32 = 4096;

/// Paths a worker advances together, a bounce at a time, where their light choices are made
/// together (`LightSampler::choose_each`: the hierarchy walks them in lockstep).
const GROUP: usize = 16;

/// Lights from which the classic hierarchy's choices are made a group at a time. A group keeps
/// its paths' state in memory between stages, which a shallow tree's walks do not win back:
/// grouped, the Cornell box (one light, the root) rendered 7% slower, the textured scene (two)
/// 4% (256², 16–32 spp, depth 5, medians of four), the punctual scene (18) the same; the
/// glossy hall (144) 1.56 → 1.47 s, the lights sweep's point lights (direct light, 256², 4 spp,
/// ns per path) 100 257–262 → 252, 1,000 293–295 → 272–277, 10k 334–372 → 295–310, 100k
/// 429–481 → 366–397. A guided sampler's mixtures walked the same way (the fallback's samples
/// and pmfs asked for at once) rendered 0–10% slower, so guided vertices are never grouped.
const LOCKSTEP_FROM_LIGHTS: u32 = 64;

/// A camera path between its bounces.
struct PathState<'a> {
    pixel: u32,
    rng: PathRng,
    /// The ray it traces next.
    ray: GpuRay,
    beta: Vec3,
    radiance: Vec3,
    /// The vertex the ray left (None for the camera's): an emitter's MIS weight is measured there.
    previous: Option<Previous<'a>>,
    filter_vertex: GpuPsfVertex,
    filtered: bool,
}

/// What an emitter's MIS weight needs of the vertex the ray left: its point and normal, its BSDF
/// sample's pdf, the pmf its NEE sampled with.
struct Previous<'a> {
    p: Vec3,
    n: Vec3,
    pdf: f32,
    sampler: VertexSampler<'a>,
}

/// A path at the surface it samples lights and its BSDF from.
struct Vertex<'a> {
    /// Its point and its geometric normal, turned to the side the ray came from.
    ctx: ShadingPoint,
    /// The shading frame: tangent, bitangent, shading normal.
    frame: [Vec3; 3],
    bsdf: Bsdf,
    wo_local: Vec3,
    cell: Option<CellRef>,
    nee: VertexSampler<'a>,
    /// With one light sample per vertex: that sample.
    one: Option<OneSample>,
}

/// A vertex's only light sample: its numbers, drawn at the vertex, and the light chosen with
/// them, by the group where the group chooses (`choose_together`).
#[derive(Clone, Copy)]
struct OneSample {
    u_light: f32,
    u_point: Vec2,
    chosen: Option<LightChoice>,
}

/// `w` in the shading frame `[tx, ty, n]`.
fn local_to(frame: &[Vec3; 3], w: Vec3) -> Vec3 {
    Vec3::new(w.dot(frame[0]), w.dot(frame[1]), w.dot(frame[2]))
}

/// `n` zeros written in parallel. `vec![0; n]` maps the kernel's zero page, so each page's first
/// addition (a read, then a write) faults twice and the second fault flushes the other cores'
/// TLBs: 13% of a 4M-pixel, 1-spp render on two cores.
fn written_zeros(n: usize) -> Vec<[f32; 4]> {
    (0..n).into_par_iter().map(|_| [0f32; 4]).collect()
}

/// The CPU twin of the grid that `PathTracer` allocates for a guided render.
pub fn grid_for(arrays: &SceneArrays, camera: &Camera, settings: &PtSettings) -> HashGrid {
    let g = &settings.for_scene(arrays.light_count()).guide;
    HashGrid::new(
        g,
        g.grid_params(camera.position(), camera.yfov, (settings.width, settings.height), arrays.diagonal()),
    )
}

/// Iteration `sample`'s photons (`settings.guide.photons` of them) learned into `grid` alone, no
/// camera path traced and no build after: what photons teach the cells, for the tests.
pub fn learn_photons(arrays: &SceneArrays, settings: &PtSettings, grid: &HashGrid, sample: u32) {
    let settings = &settings.for_scene(arrays.light_count());
    arrays.bvh.twin();
    let tracer = Tracer {
        a: arrays,
        sampler: arrays.light_set.sampler(settings.sampler),
        grid: Some(grid),
        psf: None,
        settings,
        zsobol: settings.zsobol_layout(),
    };
    let batches: Vec<Mutex<LearnBatch>> = (0..rayon::current_num_threads()).map(|_| Mutex::default()).collect();
    tracer.photons(grid, sample, &batches);
    batches.par_iter().for_each(|b| b.lock().unwrap().flush(grid));
}

/// Renders on all cores, one sample per pixel at a time (a guided sampler learns between them);
/// `progress(done, spp)` after each.
pub fn render_cpu(
    arrays: &SceneArrays,
    camera: &Camera,
    settings: &PtSettings,
    progress: impl FnMut(u32, u32),
) -> Result<(PtImage, PtStats)> {
    let guided = settings.for_scene(arrays.light_count()).sampler.is_guided();
    let mut grid = guided.then(|| grid_for(arrays, camera, settings));
    render_cpu_with_grid(arrays, camera, settings, grid.as_mut(), progress)
}

/// As [`render_cpu`], learning into (and sampling from) a grid the caller keeps, so that it can
/// look inside afterwards or go on learning. `grid` must be given exactly for guided samplers; it
/// may be None, and stays untouched, where the guide has nothing to learn
/// (`PtSettings::guide_has_nothing_to_learn`).
pub fn render_cpu_with_grid(
    arrays: &SceneArrays,
    camera: &Camera,
    settings: &PtSettings,
    grid: Option<&mut HashGrid>,
    mut progress: impl FnMut(u32, u32),
) -> Result<(PtImage, PtStats)> {
    settings.check()?;
    arrays.check_lights()?;
    let nothing_to_learn = settings.guide_has_nothing_to_learn(arrays.light_count());
    anyhow::ensure!(
        settings.sampler.is_guided() == grid.is_some() || nothing_to_learn,
        "a guided sampler needs a grid, and only a guided one"
    );
    let settings = &settings.for_scene(arrays.light_count());
    let guided = settings.sampler.is_guided();
    let mut grid = if guided { grid } else { None };
    let cam = camera_to_gpu(camera, settings.width, settings.height);
    // The twin's form of the BVH is scene set-up, not render time.
    arrays.bvh.twin();
    let start = Instant::now();
    let (w, h) = (settings.width, settings.height);
    let mut sum = written_zeros((w * h) as usize);
    let mut sum2 = written_zeros((w * h) as usize);
    let shadow_rays = AtomicU64::new(0);
    let warmup = settings.warmup();
    // Each worker's learning, summed over its rows and added to the grid after the iteration.
    let batches: Vec<Mutex<LearnBatch>> = (0..rayon::current_num_threads()).map(|_| Mutex::default()).collect();
    // This iteration's paths: radiance and filter vertex per pixel.
    let mut frame = vec![Vec3::ZERO; (w * h) as usize];
    // Filter vertices per pixel when filtering, else one placeholder per row.
    let vertices_per_row = if settings.psf.is_some() { w as usize } else { 1 };
    let mut vertices = vec![GpuPsfVertex::default(); vertices_per_row * h as usize];
    let psf_grid = settings.psf.map(|p| p.grid_params(camera.position(), camera.yfov, h, arrays.diagonal()));
    let mut psf_table = settings.psf.map(|p| PsfTable::new(p.table_size(w * h), p.max_probe));
    let mut stepped_aside = None;
    for sample in 0..settings.spp {
        // Every cell chose b = 1 at the last build: the fallback renders alone from here on (no
        // build follows, so it stays so), as guide_stepped_aside does on the GPU.
        let aside = grid.as_deref().is_some_and(|g| g.steps_aside(&settings.guide));
        if aside {
            stepped_aside.get_or_insert(sample);
        }
        let tracer = Tracer {
            a: arrays,
            sampler: arrays.light_set.sampler(settings.sampler),
            grid: if aside { None } else { grid.as_deref() },
            psf: psf_grid.as_ref(),
            settings,
            zsobol: settings.zsobol_layout(),
        };
        let keep = !(sample < warmup && settings.guide.discard_warmup);
        let grouped = tracer.walks_in_lockstep();
        let rows = frame.par_chunks_mut(w as usize).zip(vertices.par_chunks_mut(vertices_per_row));
        rows.enumerate().for_each(|(y, (row, row_vertices))| {
            // A worker runs one row at a time, so its batch's lock is never contended.
            let mut learned = batches[rayon::current_thread_index().unwrap_or(0) % batches.len()].lock().unwrap();
            let mut rays = 0;
            if grouped {
                for (g, group) in row.chunks_mut(GROUP).enumerate() {
                    let x = g * GROUP;
                    let filtered = settings.psf.is_some().then(|| &mut row_vertices[x..x + group.len()]);
                    tracer.paths(&cam, y as u32 * w + x as u32, sample, group, filtered, &mut rays, &mut learned);
                }
            } else {
                for (x, l) in row.iter_mut().enumerate() {
                    let v;
                    (*l, v) = tracer.path(&cam, y as u32 * w + x as u32, sample, &mut rays, &mut learned);
                    if let Some(slot) = row_vertices.get_mut(x) {
                        *slot = v;
                    }
                }
            }
            shadow_rays.fetch_add(rays, Ordering::Relaxed);
        });
        if keep {
            if let Some(table) = psf_table.as_mut() {
                table.gather(&vertices, &frame);
            }
            let resolved = |i: usize| psf_table.as_ref().map_or(frame[i], |t| t.resolve(&vertices[i], frame[i]));
            let paths = sum.par_iter_mut().zip(sum2.par_iter_mut()).enumerate();
            paths.for_each(|(i, (s, s2))| {
                let l = resolved(i);
                *s = [s[0] + l.x, s[1] + l.y, s[2] + l.z, s[3] + 1.0];
                *s2 = [s2[0] + l.x * l.x, s2[1] + l.y * l.y, s2[2] + l.z * l.z, 0.0];
            });
        }
        if let Some(g) = tracer.grid {
            tracer.photons(g, sample, &batches);
            batches.par_iter().for_each(|b| b.lock().unwrap().flush(g));
        }
        if let Some(g) = grid.as_mut().filter(|_| !aside) {
            g.build();
        }
        progress(sample + 1, settings.spp);
    }
    let mut image = PtImage::from_sums(w, h, &sum, &sum2);
    image.shadow_rays = shadow_rays.load(Ordering::Relaxed) as f64;
    let guide = grid.as_deref().map(|g| GuideStats {
        give_ups: g.give_ups(),
        full_drops: g.full_drops(),
        float_give_ups: 0,
        fill_ratio: g.cells() as f64 / g.table_size() as f64,
        cells: g.cells(),
        mean_b: g.mean_b(),
        confident_cells: g.confident_cells() as u64,
        stepped_aside_at: stepped_aside,
    });
    let psf = psf_table.map(|t| t.stats(frame.len()));
    Ok((image, PtStats { seconds: start.elapsed().as_secs_f64(), passes: Vec::new(), guide, psf }))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::psf::PsfSettings;
    use crate::scene::{builtin, load_gltf_slice};

    /// Paths advanced a group at a time (the hierarchy's light choices made together) are the
    /// paths traced one by one, bit for bit: radiance, filter vertices and shadow rays, on the
    /// street's 5,779 lights, whole and partial groups, with and without path space filtering.
    #[test]
    fn paths_in_groups_are_the_paths_one_by_one() {
        let scene = load_gltf_slice(builtin::generate("street").unwrap().as_bytes(), None).unwrap();
        let camera = scene.camera(None).unwrap();
        let arrays = SceneArrays::build(&scene).unwrap();
        let (w, h) = (40u32, 12u32);
        for psf in [None, Some(PsfSettings::default())] {
            let settings = PtSettings {
                width: w,
                height: h,
                spp: 2,
                seed: 3,
                max_depth: 4,
                shadow_rays: 1,
                sampler: SamplerKind::Hierarchy,
                pixel_filter: PixelFilter::Tent,
                pattern: Default::default(),
                solid_angle_lights: false,
                roulette: Default::default(),
                lambert_only: false,
                guide: Default::default(),
                psf,
            }
            .for_scene(arrays.light_count());
            let psf_grid = psf.map(|p| p.grid_params(camera.position(), camera.yfov, h, arrays.diagonal()));
            let tracer = Tracer {
                a: &arrays,
                sampler: arrays.light_set.sampler(settings.sampler),
                grid: None,
                psf: psf_grid.as_ref(),
                settings: &settings,
                zsobol: settings.zsobol_layout(),
            };
            assert!(tracer.walks_in_lockstep());
            let cam = camera_to_gpu(&camera, w, h);
            let mut learned = LearnBatch::default();
            let (mut lit, mut filtered) = (0, 0);
            for sample in 0..settings.spp {
                for y in 0..h {
                    let (mut one_rays, mut group_rays) = (0, 0);
                    let one: Vec<(Vec3, GpuPsfVertex)> =
                        (0..w).map(|x| tracer.path(&cam, y * w + x, sample, &mut one_rays, &mut learned)).collect();
                    let mut radiance = vec![Vec3::NAN; w as usize];
                    let mut vertices = vec![GpuPsfVertex::default(); w as usize];
                    for (g, (r, v)) in radiance.chunks_mut(GROUP).zip(vertices.chunks_mut(GROUP)).enumerate() {
                        let first = y * w + (g * GROUP) as u32;
                        let v = psf.is_some().then_some(v);
                        tracer.paths(&cam, first, sample, r, v, &mut group_rays, &mut learned);
                    }
                    assert_eq!(one_rays, group_rays, "row {y}, sample {sample}: shadow rays");
                    for (x, ((l, v), (gl, gv))) in one.iter().zip(radiance.iter().zip(&vertices)).enumerate() {
                        let bits = |l: &Vec3| l.to_array().map(f32::to_bits);
                        assert_eq!(bits(l), bits(gl), "pixel ({x}, {y}), sample {sample}");
                        assert_eq!(bytemuck::bytes_of(v), bytemuck::bytes_of(gv), "pixel ({x}, {y}): filter vertex");
                        lit += (l.max_element() > 0.0) as u32;
                        filtered += (v != &GpuPsfVertex::default()) as u32;
                    }
                }
            }
            assert!(lit > w * h / 2, "too few pixels lit: {lit}");
            assert_eq!(filtered > w * h, psf.is_some(), "filter vertices: {filtered}");
        }
    }
}
