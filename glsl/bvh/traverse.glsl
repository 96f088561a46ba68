// BVH traversal over the arrays built by src/bvh (its Rust twin: src/bvh/traverse.rs; keep the two
// in step: same tests, same order, same tie rules).
#ifndef BVH_GLSL
#define BVH_GLSL

#include "layout.glsl"

// A pass that defines BVH_BINDING binds the wide nodes there and the triangles at BVH_BINDING + 1,
// as uniform texel buffers of RGBA32UI: lavapipe fetches a 16-byte texel for the price of one word
// from a storage buffer and 1.7x faster than a uvec4 storage load (`shadowguide bench-loads`).
// A node is four texels (wide_node() in layout.glsl), a triangle three (v0 + id, e1, e2).
// Without BVH_BINDING, the same texels are read through SceneRefs (any size, slower).
#ifdef BVH_BINDING
layout(binding = BVH_BINDING) uniform usamplerBuffer bvh_node_texels;
layout(binding = BVH_BINDING + 1) uniform usamplerBuffer bvh_triangle_texels;
#define BVH_NODE_TEXEL(k) texelFetch(bvh_node_texels, int(k))
#define BVH_TRIANGLE_TEXEL(k) texelFetch(bvh_triangle_texels, int(k))
#else
#define BVH_NODE_TEXEL(k) TexelArray(scene.nodes).t[k]
#define BVH_TRIANGLE_TEXEL(k) TexelArray(scene.triangles).t[k]
#endif

#define BVH_NODE(i) wide_node(BVH_NODE_TEXEL(4u * (i)), BVH_NODE_TEXEL(4u * (i) + 1u), \
                              BVH_NODE_TEXEL(4u * (i) + 2u), BVH_NODE_TEXEL(4u * (i) + 3u))
#define BVH_TRIANGLE(i) BvhTriangle(uintBitsToFloat(BVH_TRIANGLE_TEXEL(3u * (i))), \
                                    uintBitsToFloat(BVH_TRIANGLE_TEXEL(3u * (i) + 1u)), \
                                    uintBitsToFloat(BVH_TRIANGLE_TEXEL(3u * (i) + 2u)))

// Zero direction components would make 1/d infinite and 0·inf a NaN in the slab test.
float safe_rcp(float d) {
    return 1.0 / (abs(d) > 1e-20 ? d : (d < 0.0 ? -1e-20 : 1e-20));
}

vec3 safe_inverse(vec3 d) {
    return vec3(safe_rcp(d.x), safe_rcp(d.y), safe_rcp(d.z));
}

// Möller–Trumbore; updates hit when closer than hit.t.
bool hit_triangle(BvhTriangle tri, Ray ray, inout Hit hit) {
    vec3 e1 = tri.e1.xyz;
    vec3 e2 = tri.e2.xyz;
    vec3 p = cross(ray.dir, e2);
    float det = dot(e1, p);
    if (det == 0.0) return false;
    float inv_det = 1.0 / det;
    vec3 s = ray.origin - tri.v0.xyz;
    float u = dot(s, p) * inv_det;
    if (u < 0.0 || u > 1.0) return false;
    vec3 q = cross(s, e1);
    float v = dot(ray.dir, q) * inv_det;
    if (v < 0.0 || u + v > 1.0) return false;
    float t = dot(e2, q) * inv_det;
    if (!(t > ray.tmin && t < hit.t)) return false;
    hit = Hit(t, floatBitsToUint(tri.v0.w), u, v);
    return true;
}

// Entry distances of a node's four children (+inf: missed or empty). A corner q steps of
// 2^(e - 127) from the origin is at distance q * (step / d) + (origin - o) / d along the ray
// (Ylitie et al. 2017), one fused multiply-add per slab side; the ray's octant says which corner of
// each axis is the near one, so no min/max sorts the two. The Rust twin (src/bvh/traverse.rs)
// rounds the same terms unfused: entries may differ in the last bit, which only a ray grazing a box
// can notice (the tests count those among the near-ties).
vec4 wide_child_entries(BvhWideNode n, Ray ray, vec3 inv, float tmax) {
    uvec3 e = uvec3(n.exponents & 255u, (n.exponents >> 8) & 255u, (n.exponents >> 16) & 255u);
    vec3 scale = uintBitsToFloat(e << 23) * inv;
    vec3 offset = (n.origin - ray.origin) * inv;
    bvec3 negative = lessThan(inv, vec3(0.0));
    uvec3 lo = uvec3(n.quantized[0], n.quantized[2], n.quantized[4]);
    uvec3 hi = uvec3(n.quantized[1], n.quantized[3], n.quantized[5]);
    uvec3 near_words = mix(lo, hi, negative);
    uvec3 far_words = mix(hi, lo, negative);
    vec4 entries;
    for (uint i = 0u; i < 4u; ++i) {
        uint shift = 8u * i;
        vec3 t_near = vec3(near_words >> shift & 255u) * scale + offset;
        vec3 t_far = vec3(far_words >> shift & 255u) * scale + offset;
        float tnear = max(max(t_near.x, t_near.y), max(t_near.z, ray.tmin));
        float tfar = min(min(t_far.x, t_far.y), min(t_far.z, tmax));
        entries[i] = tnear <= tfar && n.children[i] != WIDE_EMPTY ? tnear : 1.0 / 0.0;
    }
    return entries;
}

// One compare-exchange of the nearest-first sorting network over (t, r).
#define BVH_SORT_PAIR(a, b) \
    if (t.b < t.a) { float tt = t.a; t.a = t.b; t.b = tt; uint rr = r.a; r.a = r.b; r.b = rr; }

// Closest hit in (tmin, tmax), or the first hit found when any_hit (shadow rays). Children are
// visited nearest first; the stack keeps each pending child's entry distance, so one behind the
// closest hit found since it was pushed is dropped unvisited. Each lane visits what the Rust twin
// visits, in the same order.
Hit trace_ray(SceneRefs scene, Ray ray, bool any_hit) {
    Hit hit = Hit(ray.tmax, MISS, 0.0, 0.0);
    vec3 inv = safe_inverse(ray.dir);
    uint stack[WIDE_STACK_SIZE];
    float stack_t[WIDE_STACK_SIZE];
    uint top = 0u;
    uint child = 0u;  // the root: inner node 0
    const uint count_mask = (1u << WIDE_COUNT_BITS) - 1u;
    const uint DONE = 0xfffffffeu;  // no leaf holds 14 triangles, so no child is DONE
    while (child != DONE) {
        // Inner nodes until this lane holds a leaf or has nothing left. Looping over inner nodes
        // apart from leaves (Aila and Laine's while-while) keeps lanes that reach leaves at
        // different times from running both halves each iteration: lavapipe runs 8 lanes as one.
        while ((child & count_mask) == 0u) {
            BvhWideNode node = BVH_NODE(child >> WIDE_COUNT_BITS);
            vec4 t = wide_child_entries(node, ray, inv, hit.t);
            uvec4 r = uvec4(node.children[0], node.children[1], node.children[2], node.children[3]);
            BVH_SORT_PAIR(x, y) BVH_SORT_PAIR(z, w) BVH_SORT_PAIR(x, z) BVH_SORT_PAIR(y, w) BVH_SORT_PAIR(y, z)
            if (t.x != 1.0 / 0.0) {
                child = r.x;
                if (t.w != 1.0 / 0.0) { stack[top] = r.w; stack_t[top] = t.w; ++top; }
                if (t.z != 1.0 / 0.0) { stack[top] = r.z; stack_t[top] = t.z; ++top; }
                if (t.y != 1.0 / 0.0) { stack[top] = r.y; stack_t[top] = t.y; ++top; }
            } else {
                while (top > 0u && stack_t[top - 1u] >= hit.t) --top;
                if (top == 0u) { child = DONE; break; }
                --top;
                child = stack[top];
            }
        }
        if (child == DONE) break;
        uint index = child >> WIDE_COUNT_BITS;
        uint count = child & count_mask;
        for (uint i = 0u; i < count; ++i) {
            if (hit_triangle(BVH_TRIANGLE(index + i), ray, hit) && any_hit) return hit;
        }
        while (top > 0u && stack_t[top - 1u] >= hit.t) --top;
        if (top == 0u) break;
        --top;
        child = stack[top];
    }
    return hit;
}

#endif
