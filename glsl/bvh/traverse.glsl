// BVH traversal over the arrays built by src/bvh (its Rust twin: src/bvh/traverse.rs; keep the two
// in step: same tests, same order, same tie rules).
#ifndef BVH_GLSL
#define BVH_GLSL

#include "layout.glsl"

#define BVH_STACK_SIZE 64

// A pass that defines BVH_BINDING binds the nodes there and the triangles at BVH_BINDING + 1, as
// uniform texel buffers of RGBA32UI: lavapipe fetches a 16-byte texel for the price of one word
// from a storage buffer and 1.7x faster than a uvec4 storage load (`shadowguide bench-loads`).
// A node is two texels (min, prim_count | max, first_index), a triangle three (v0 + id, e1, e2).
// Without BVH_BINDING, the arrays are read through SceneRefs (any size, slower).
#ifdef BVH_BINDING
layout(binding = BVH_BINDING) uniform usamplerBuffer bvh_node_texels;
layout(binding = BVH_BINDING + 1) uniform usamplerBuffer bvh_triangle_texels;

BvhNode bvh_node(uint i) {
    uvec4 lo = texelFetch(bvh_node_texels, int(2u * i));
    uvec4 hi = texelFetch(bvh_node_texels, int(2u * i + 1u));
    return BvhNode(uintBitsToFloat(lo.xyz), lo.w, uintBitsToFloat(hi.xyz), hi.w);
}

BvhTriangle bvh_triangle(uint i) {
    int t = int(3u * i);
    return BvhTriangle(uintBitsToFloat(texelFetch(bvh_triangle_texels, t)),
                       uintBitsToFloat(texelFetch(bvh_triangle_texels, t + 1)),
                       uintBitsToFloat(texelFetch(bvh_triangle_texels, t + 2)));
}
#define BVH_NODE(i) bvh_node(i)
#define BVH_TRIANGLE(i) bvh_triangle(i)
#else
#define BVH_NODE(i) NodeArray(scene.nodes).n[i]
#define BVH_TRIANGLE(i) TriangleArray(scene.triangles).t[i]
#endif

// Zero direction components would make 1/d infinite and 0·inf a NaN in the slab test.
float safe_rcp(float d) {
    return 1.0 / (abs(d) > 1e-20 ? d : (d < 0.0 ? -1e-20 : 1e-20));
}

vec3 safe_inverse(vec3 d) {
    return vec3(safe_rcp(d.x), safe_rcp(d.y), safe_rcp(d.z));
}

// Entry distance of the slab test, or +inf when the box is missed within (tmin, tmax).
float hit_box(vec3 org, vec3 inv, vec3 bmin, vec3 bmax, float tmin, float tmax) {
    vec3 t0 = (bmin - org) * inv;
    vec3 t1 = (bmax - org) * inv;
    vec3 lo = min(t0, t1);
    vec3 hi = max(t0, t1);
    float tnear = max(max(lo.x, lo.y), max(lo.z, tmin));
    float tfar = min(min(hi.x, hi.y), min(hi.z, tmax));
    return tnear <= tfar ? tnear : 1.0 / 0.0;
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

// Closest hit in (tmin, tmax), or the first hit found when any_hit (shadow rays). A node is
// carried as what its parent's box test loaded (prim_count, first_index), so no node is fetched
// twice; the stack keeps each pending node's entry distance, so one behind the closest hit found
// since it was pushed is dropped unvisited.
Hit trace_ray(SceneRefs scene, Ray ray, bool any_hit) {
    Hit hit = Hit(ray.tmax, MISS, 0.0, 0.0);
    vec3 inv = safe_inverse(ray.dir);
    uvec2 stack[BVH_STACK_SIZE];
    float stack_t[BVH_STACK_SIZE];
    uint top = 0u;
    BvhNode root = BVH_NODE(0);
    if (hit_box(ray.origin, inv, root.bmin, root.bmax, ray.tmin, hit.t) == 1.0 / 0.0) return hit;
    uvec2 node = uvec2(root.prim_count, root.first_index);
    while (true) {
        if (node.x > 0u) {
            for (uint i = 0u; i < node.x; ++i) {
                if (hit_triangle(BVH_TRIANGLE(node.y + i), ray, hit) && any_hit) return hit;
            }
        } else {
            BvhNode n0 = BVH_NODE(node.y);
            BvhNode n1 = BVH_NODE(node.y + 1u);
            float t0 = hit_box(ray.origin, inv, n0.bmin, n0.bmax, ray.tmin, hit.t);
            float t1 = hit_box(ray.origin, inv, n1.bmin, n1.bmax, ray.tmin, hit.t);
            uvec2 r0 = uvec2(n0.prim_count, n0.first_index);
            uvec2 r1 = uvec2(n1.prim_count, n1.first_index);
            bool h0 = t0 != 1.0 / 0.0;
            bool h1 = t1 != 1.0 / 0.0;
            if (h0 && h1) {
                bool first_near = t0 <= t1;
                node = first_near ? r0 : r1;
                stack[top] = first_near ? r1 : r0;
                stack_t[top] = first_near ? t1 : t0;
                ++top;
                continue;
            }
            if (h0 || h1) {
                node = h0 ? r0 : r1;
                continue;
            }
        }
        while (top > 0u && stack_t[top - 1u] >= hit.t) --top;
        if (top == 0u) break;
        node = stack[--top];
    }
    return hit;
}

#endif
