// Reads element 1 of every shared struct array through the same declarations the passes use and
// writes each field's bits in declaration order; tests/layout.rs checks them against what Rust wrote.
#version 460
#extension GL_GOOGLE_include_directive : require

#include "layout.glsl"

layout(local_size_x = 1) in;

layout(std430, binding = 0) writeonly buffer Out { uint words[]; };
layout(std430, binding = 1) readonly buffer Rays { Ray rays[]; };
layout(std430, binding = 2) readonly buffer Hits { Hit hits[]; };
layout(std430, binding = 3) readonly buffer Cameras { Camera cameras[]; };

layout(push_constant) uniform Push {
    SceneRefs scene;
    uint a;
    uint b;
    uvec2 c;
} pc;

uint n = 0u;
void put(uint w) { words[n++] = w; }
void putf(float f) { put(floatBitsToUint(f)); }
void put3(vec3 v) { putf(v.x); putf(v.y); putf(v.z); }
void put4(vec4 v) { put3(v.xyz); putf(v.w); }

void main() {
    BvhNode node = NodeArray(pc.scene.nodes).n[1];
    put3(node.bmin); put(node.prim_count); put3(node.bmax); put(node.first_index);
    BvhTriangle t = TriangleArray(pc.scene.triangles).t[1];
    put4(t.v0); put4(t.e1); put4(t.e2);
    Vertex v = VertexArray(pc.scene.vertices).v[1];
    put3(v.position); putf(v.u); put3(v.normal); putf(v.v);
    TriIndices i = IndexArray(pc.scene.indices).i[1];
    put(i.idx.x); put(i.idx.y); put(i.idx.z); put(i.material);
    Material m = MaterialArray(pc.scene.materials).m[1];
    put4(m.base_color); put3(m.emission); put(m.flags);
    Light l = LightArray(pc.scene.lights).l[1];
    put4(l.a); put4(l.b); put4(l.c); put3(l.emission); put(l.kind);
    Ray r = rays[1];
    put3(r.origin); putf(r.tmin); put3(r.dir); putf(r.tmax);
    Hit h = hits[1];
    putf(h.t); put(h.tri); putf(h.u); putf(h.v);
    Camera c = cameras[1];
    put4(c.origin); put4(c.right); put4(c.up); put4(c.forward);
    put(pc.a); put(pc.b); put(pc.c.x); put(pc.c.y);
}
