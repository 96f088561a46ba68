// Reads element 1 of every shared struct array through the same declarations the passes use and
// writes each field's bits in declaration order, then every constant of layout.glsl; tests/layout.rs
// checks them against what Rust wrote and declares.
#version 460
#extension GL_GOOGLE_include_directive : require

#include "layout.glsl"

layout(local_size_x = 1) in;

layout(std430, binding = 0) writeonly buffer Out { uint words[]; };
layout(std430, binding = 1) readonly buffer Rays { Ray rays[]; };
layout(std430, binding = 2) readonly buffer Hits { Hit hits[]; };
layout(std430, binding = 3) readonly buffer Cameras { Camera cameras[]; };
layout(std430, binding = 4) readonly buffer Paths { PathState paths[]; };
layout(std430, binding = 5) readonly buffer Shadows { ShadowRay shadows[]; };
layout(std430, binding = 6) readonly buffer Globals { PtGlobals globals[]; };
// The same hits, path states and shadow rays as 16-byte words, for the texel decoders.
layout(std430, binding = 2) readonly buffer HitWords { uvec4 t[]; } hit_words;
layout(std430, binding = 4) readonly buffer PathWords { uvec4 t[]; } path_words;
layout(std430, binding = 5) readonly buffer ShadowWords { uvec4 t[]; } shadow_words;
layout(std430, binding = 7) readonly buffer Queries { vec4 queries[]; };  // GpuLightQuery: p,u / n,pad
layout(std430, binding = 8) readonly buffer PsfVertices { PsfVertex psf_vertices[]; };
layout(std430, binding = 9) readonly buffer PtPushes { PtPushData pt_pushes[]; };

layout(push_constant) uniform Push {
    SceneRefs scene;
    SamplerRefs light_sampler;
    uint a;
    uint b;
    uvec2 c;
} pc;

uint n = 0u;
void put(uint w) { words[n++] = w; }
void putf(float f) { put(floatBitsToUint(f)); }
void put2(uvec2 v) { put(v.x); put(v.y); }
void put3(vec3 v) { putf(v.x); putf(v.y); putf(v.z); }
void put4(vec4 v) { put3(v.xyz); putf(v.w); }
void put_ray(Ray r) { put3(r.origin); putf(r.tmin); put3(r.dir); putf(r.tmax); }
void put_camera(Camera c) { put4(c.origin); put4(c.right); put4(c.up); put4(c.forward); }
void put_scene(SceneRefs s) {
    put2(s.nodes); put2(s.triangles); put2(s.vertices); put2(s.indices); put2(s.materials);
    put2(s.lights); put2(s.textures); put2(s.texels); put2(s.tri_lights);
}
void put_sampler(SamplerRefs s) { put2(s.alias); put2(s.nodes); put2(s.trails); put(s.kind); put(s.light_count); }
void put_vertex(Vertex v) { put3(v.position); putf(v.u); put3(v.normal); putf(v.v); }
void put_indices(TriIndices i) { put(i.idx.x); put(i.idx.y); put(i.idx.z); put(i.material); }
void put_material(Material m) {
    put4(m.base_color); put3(m.emission); put(m.flags);
    putf(m.metallic); putf(m.roughness); put(m.base_color_texture); put(m.emissive_texture);
}
void put_light(Light l) { put4(l.a); put4(l.b); put4(l.c); put3(l.emission); put(l.kind); }
void put_alias(AliasEntry e) { putf(e.prob); put(e.alias); putf(e.pmf); put(e._pad); }
void put_light_node(LightNode n) {
    put3(n.bmin); putf(n.phi); put3(n.bmax); putf(n.cos_theta_o); put3(n.w); putf(n.cos_theta_e);
    put(n.child_or_light); put(n.flags); putf(n.spot_cos_outer); putf(n.spot_inv_width);
}
void put_hit(Hit h) { putf(h.t); put(h.tri); putf(h.u); putf(h.v); }
void put_path(PathState p) {
    put_ray(p.ray); put3(p.throughput); put(p.pixel); put3(p.prev_p); putf(p.prev_bsdf_pdf);
    put3(p.prev_n); put(p.flags); put3(p.radiance); put(p.rng);
    put(p.prev_cell); put(p._pad0); put2(p._pad1);
}
void put_shadow(ShadowRay r) {
    put_ray(r.ray); put3(r.contribution); put(r.light); put(r.cell); putf(r.learn_weight); putf(r.pmf);
    putf(r.fb_share); putf(r.q_share); put(r._pad0); put(r._pad1); put(r._pad2);
}

// In the order of CONSTANTS in tests/layout.rs.
void put_constants() {
    put(MISS);
    put(MATERIAL_DOUBLE_SIDED);
    put(TEXTURE_NEAREST);
    put(TEXTURE_WRAP_REPEAT);
    put(TEXTURE_WRAP_MIRRORED);
    put(TEXTURE_WRAP_CLAMP);
    put(TEXTURE_WRAP_S_SHIFT);
    put(TEXTURE_WRAP_T_SHIFT);
    put(TEXTURE_SRGB);
    put(LIGHT_TRIANGLE);
    put(LIGHT_POINT);
    put(LIGHT_SPOT);
    put(LIGHT_TWO_SIDED);
    put(LIGHT_PARALLELOGRAM);
    put(LIGHT_NODE_LEAF);
    put(LIGHT_NODE_CHILDREN_SHIFT);
    put(LIGHT_NODE_TWO_SIDED);
    put(LIGHT_NODE_SPOT);
    put(LIGHT_TREE_MAX_DEPTH);
    put(SAMPLER_UNIFORM);
    put(SAMPLER_POWER);
    put(SAMPLER_HIERARCHY);
    put(PATH_ALIVE);
    put(PATH_FILTERED);
    put(GUIDE_ENABLED);
    put(GUIDE_JITTER);
    put(GUIDE_NORMAL);
    put(GUIDE_LEARN);
    put(GUIDE_DIRECTION);
    put(GUIDE_LAYER);
    put(GUIDE_SPLIT);
    put(GUIDE_LEARN_B);
    put(GUIDE_Q_RMS);
    put(GUIDE_BSDF);
    put(GUIDE_STEP_ASIDE);
    put(GUIDE_FINE_GLOSSY);
    put(GUIDE_B_CANDIDATE_COUNT);
    put(GUIDE_B_STATS);
    put(GUIDE_GIVE_UPS);
    put(GUIDE_FULL_DROPS);
    put(GUIDE_FLOAT_GIVE_UPS);
    put(GUIDE_MIXING_CELLS);
    put(GUIDE_STEPPED_ASIDE);
    put(GUIDE_CONFIDENT_CELLS);
    put(GUIDE_ENTRY_PROBES);
    put(GUIDE_SORTED_MASK);
    put(GUIDE_CLAIM_UNIT);
    put(GUIDE_CONFIDENT_COUNT_CAP);
    put(FILTER_BOX);
    put(FILTER_CENTER);
    put(FILTER_TENT);
    put(PT_LAMBERT_ONLY);
    put(PT_INDEPENDENT_SAMPLES);
    put(PT_SOBOL);
    put(PT_ZSOBOL);
    put(PT_SOLID_ANGLE);
    put(PT_ROULETTE_LINEAR);
    put(PT_ROULETTE_START_SHIFT);
    put(WIDE_WIDTH);
    put(WIDE_EMPTY);
    put(WIDE_COUNT_BITS);
    put(WIDE_STACK_SIZE);
    put(PSF_ENABLED);
    put(PSF_JITTER);
    put(PSF_NORMAL);
    put(PSF_DIRECTION);
    put(PSF_GIVE_UPS);
    put(PSF_FLOAT_GIVE_UPS);
    put(PSF_JITTER_SIDE);
    put2(NO_TRAIL);
    for (uint i = 0u; i < GUIDE_B_CANDIDATE_COUNT; ++i) putf(GUIDE_B_CANDIDATES[i]);
    putf(GUIDE_B_MIN_SAMPLES);
    putf(GUIDE_B_PRIOR_SAMPLES);
    putf(GUIDE_B_STRATIFIED_EDGE);
    putf(GUIDE_NARROW_LOBE_ALPHA);
    putf(PSF_MIN_ALBEDO);
}

void main() {
    TexelArray node_texels = TexelArray(pc.scene.nodes);
    BvhWideNode node = wide_node(node_texels.t[4], node_texels.t[5], node_texels.t[6], node_texels.t[7]);
    put3(node.origin); put(node.exponents);
    for (uint k = 0u; k < 6u; ++k) put(node.quantized[k]);
    for (uint k = 0u; k < 4u; ++k) put(node.children[k]);
    put(node.pad[0]); put(node.pad[1]);
    BvhTriangle t = TriangleArray(pc.scene.triangles).t[1];
    put4(t.v0); put4(t.e1); put4(t.e2);
    // The arrays the path tracer also reads as texels: element 1 as a struct, then decoded from
    // its texels (layout.glsl's *_from).
    put_vertex(VertexArray(pc.scene.vertices).v[1]);
    TexelArray vt = TexelArray(pc.scene.vertices);
    put_vertex(vertex_from(vt.t[2], vt.t[3]));
    put_indices(IndexArray(pc.scene.indices).i[1]);
    put_indices(tri_indices_from(TexelArray(pc.scene.indices).t[1]));
    put_material(MaterialArray(pc.scene.materials).m[1]);
    TexelArray mt = TexelArray(pc.scene.materials);
    put_material(material_from(mt.t[3], mt.t[4], mt.t[5]));
    put_light(LightArray(pc.scene.lights).l[1]);
    TexelArray lt = TexelArray(pc.scene.lights);
    put_light(light_from(lt.t[4], lt.t[5], lt.t[6], lt.t[7]));
    Texture tx = TextureArray(pc.scene.textures).t[1];
    put(tx.offset); put(tx.width); put(tx.height); put(tx.flags);
    put_alias(AliasArray(pc.light_sampler.alias).e[1]);
    put_alias(alias_entry_from(TexelArray(pc.light_sampler.alias).t[1]));
    put_light_node(LightNodeArray(pc.light_sampler.nodes).n[1]);
    TexelArray nt = TexelArray(pc.light_sampler.nodes);
    put_light_node(light_node_from(nt.t[4], nt.t[5], nt.t[6], nt.t[7]));
    put2(TrailArray(pc.light_sampler.trails).t[1]);
    put_ray(rays[1]);
    put_hit(hits[1]);
    put_hit(hit_from(hit_words.t[1]));
    put_camera(cameras[1]);
    put_path(paths[1]);
    uvec4 pw[7];
    for (uint k = 0u; k < 7u; ++k) pw[k] = path_words.t[7u + k];
    put_path(path_state_from(pw[0], pw[1], pw[2], pw[3], pw[4], pw[5], pw[6]));
    put_shadow(shadows[1]);
    uvec4 sw[5];
    for (uint k = 0u; k < 5u; ++k) sw[k] = shadow_words.t[5u + k];
    put_shadow(shadow_ray_from(sw[0], sw[1], sw[2], sw[3], sw[4]));
    PtGlobals g = globals[1];
    put_camera(g.camera); put_scene(g.scene); put_sampler(g.light_sampler);
    put(g.width); put(g.height); put(g.max_depth); put(g.shadow_rays);
    put(g.seed); put(g.pixel_filter); put(g.flags); put(g.fold_groups); put2(g.zsobol);
    GuideRefs gr = g.guide;
    put2(gr.keys); put2(gr.cdf_keys); put2(gr.cell_lights); put2(gr.cell_weights); put2(gr.cdf_lights);
    put2(gr.cdf_values); put2(gr.counters); put2(gr.cell_dropped); put2(gr.cdf_b); put2(gr.b_stats); put2(gr.cell_half); put2(gr.b_prior); put2(gr.cell_counts); put2(gr.claimed); put2(gr.cell_sorted); put(gr.table_size); put(gr.k); put(gr.max_probe); put(gr.flags);
    putf(gr.scale); putf(gr.lod_factor2); putf(gr.b); putf(gr.b_confident); put(gr.confident_samples); put(gr._pad0);
    PsfRefs pr = g.psf;
    put2(pr.vertices); put2(pr.keys); put2(pr.sums); put2(pr.counters); put(pr.table_size); put(pr.max_probe);
    put(pr.flags); putf(pr.scale); putf(pr.lod_factor2); putf(pr.min_alpha); put2(pr._pad);
    put4(queries[2]); put4(queries[3]);
    PsfVertex pv = psf_vertices[1];
    put3(pv.pre); put(pv.hash); put3(pv.beta); put(pv.key); put3(pv.albedo); put(pv._pad);
    PtPushData pp = pt_pushes[1];
    put(pp.depth); put(pp.sample_index); put(pp.shadow_rays); put(pp.stratified_rays); put(pp.first_pixel);
    put(pp.path_count); put(pp.max_depth); put(pp.shadow_stride); put(pp.flags); put(pp.width); put(pp.height);
    put(pp.seed); put2(pp.zsobol); put(pp.light_count); put(pp.guide_table_size); put(pp.guide_k);
    put(pp.guide_max_probe); put(pp.guide_flags); putf(pp.guide_scale); putf(pp.guide_lod_factor2); putf(pp.guide_b);
    putf(pp.camera_origin_x); putf(pp.camera_origin_y); putf(pp.camera_origin_z); put(pp._pad);
    put_scene(pc.scene); put_sampler(pc.light_sampler);
    put(pc.a); put(pc.b); put(pc.c.x); put(pc.c.y);
    put_constants();
}
