// A triangle light seen from a shading point as a spherical triangle: its solid angle and
// directions uniform within it (Arvo 1995 as pbrt-v4 writes it; the solid angle by Van Oosterom
// and Strackee). Rust twin: src/lights/spherical.rs, where the constants and choices are explained.
#ifndef SPHERICAL_GLSL
#define SPHERICAL_GLSL

const float MIN_SPHERICAL_SIZE = 0.05;
const float MAX_SPHERICAL_AREA = 6.22;
const float MIN_SPHERICAL_AREA = 3e-4;

struct SphericalTriangle {
    vec3 a;
    vec3 b;
    vec3 c;
    float sin_alpha;
    float cos_alpha;
    float area;
};

// atan2(y, x) for y >= 0 and sin / cos of theta in [0, 2 pi), from arithmetic the Rust twin repeats
// (atan2_upper, sin_cos): GLSL's own may be as loose as 2^-11.
float atan2_upper(float y, float x) {
    float ax = abs(x);
    bool swap = y > ax;
    float t = swap ? ax / y : (ax > 0.0 ? y / ax : 0.0);
    float offset = 0.0;
    if (t > 0.41421357) {
        t = (t - 1.0) / (t + 1.0);
        offset = 0.78539819;
    }
    float t2 = t * t;
    float series = 1.0 / 15.0;
    series = 1.0 / 13.0 - t2 * series;
    series = 1.0 / 11.0 - t2 * series;
    series = 1.0 / 9.0 - t2 * series;
    series = 1.0 / 7.0 - t2 * series;
    series = 1.0 / 5.0 - t2 * series;
    series = 1.0 / 3.0 - t2 * series;
    series = 1.0 - t2 * series;
    float r = offset + t * series;
    if (swap) r = 1.5707964 - r;
    return x < 0.0 ? 3.1415927 - r : r;
}

vec2 sin_cos(float theta) {
    float k = floor(theta * 0.63661977 + 0.5);
    float r = theta - k * 1.5707964;
    float r2 = r * r;
    float s = r * (1.0 - r2 / 6.0 * (1.0 - r2 / 20.0 * (1.0 - r2 / 42.0 * (1.0 - r2 / 72.0))));
    float c = 1.0 - r2 / 2.0 * (1.0 - r2 / 12.0 * (1.0 - r2 / 30.0 * (1.0 - r2 / 56.0 * (1.0 - r2 / 90.0))));
    uint q = uint(int(k)) & 3u;
    return q == 0u ? vec2(s, c) : q == 1u ? vec2(c, -s) : q == 2u ? vec2(-s, -c) : vec2(-c, s);
}

#include "lights/spherical_rectangle.glsl"

vec3 unit_or_zero(vec3 v) {
    float l = length(v);
    return l > 0.0 ? v * (1.0 / l) : vec3(0.0);
}

vec3 orthonormal_part(vec3 v, vec3 w) {
    return normalize(v - dot(v, w) * w);
}

// The spherical triangle corners v0, v1, v2 subtend at p, when sampling it by solid angle pays and
// is well conditioned; false: sample the light by area. NEE and the MIS weight of a BSDF ray that
// hits the light both decide here.
bool spherical_triangle(vec3 v0, vec3 v1, vec3 v2, vec3 p, out SphericalTriangle t) {
    vec3 e1 = v1 - v0;
    vec3 e2 = v2 - v0;
    vec3 to_centroid = (v0 + v1 + v2) * (1.0 / 3.0) - p;
    t.area = 0.0;
    if (0.5 * length(cross(e1, e2)) < MIN_SPHERICAL_SIZE * dot(to_centroid, to_centroid)) return false;
    t.a = unit_or_zero(v0 - p);
    t.b = unit_or_zero(v1 - p);
    t.c = unit_or_zero(v2 - p);
    float triple = abs(dot(t.a, cross(t.b, t.c)));
    float area = 2.0 * atan2_upper(triple, 1.0 + dot(t.a, t.b) + dot(t.b, t.c) + dot(t.c, t.a));
    if (!(area > MIN_SPHERICAL_AREA && area < MAX_SPHERICAL_AREA)) return false;
    vec3 n_ab = cross(t.a, t.b);
    vec3 n_ac = cross(t.a, t.c);
    float lengths = length(n_ab) * length(n_ac);
    if (!(lengths > 0.0)) return false;
    t.cos_alpha = clamp(dot(n_ab, n_ac) / lengths, -1.0, 1.0);
    t.sin_alpha = min(triple / lengths, 1.0);
    t.area = area;
    return true;
}

// A direction uniform in the triangle's solid angle (pdf 1 / t.area).
vec3 spherical_triangle_sample(SphericalTriangle t, vec2 u) {
    // As the Rust twin: phi = pi - (alpha - A'), k1 from half angles, and 1 - cos b' from the
    // closed form of D - N so that a thin sub-triangle keeps its arc.
    vec2 half_sc = sin_cos(0.5 * u.x * t.area);
    float sin_half = half_sc.x;
    float cos_half = half_sc.y;
    float sin_sub = 2.0 * sin_half * cos_half;
    float cos_sub = 1.0 - 2.0 * sin_half * sin_half;
    float sin_phi = t.sin_alpha * cos_sub - t.cos_alpha * sin_sub;
    float cos_phi = -(t.cos_alpha * cos_sub + t.sin_alpha * sin_sub);
    float k1 = -2.0 * sin_half * (t.sin_alpha * cos_half - t.cos_alpha * sin_half);
    float k2 = sin_phi - t.sin_alpha * dot(t.a, t.b);
    float d = (k2 * sin_phi + k1 * cos_phi) * t.sin_alpha;
    float one_minus_cos = 2.0 * sin_half * sin_half * t.sin_alpha * (1.0 + dot(t.a, t.b)) / d;
    one_minus_cos = isnan(one_minus_cos) ? 0.0 : clamp(one_minus_cos, 0.0, 2.0);
    float cos_bp = 1.0 - one_minus_cos;
    float sin_bp = sqrt(one_minus_cos * (2.0 - one_minus_cos));
    vec3 cp = cos_bp * t.a + sin_bp * orthonormal_part(t.c, t.a);
    float cos_theta = 1.0 - u.y * (1.0 - dot(cp, t.b));
    float sin_theta = sqrt(max(1.0 - cos_theta * cos_theta, 0.0));
    return cos_theta * t.b + sin_theta * orthonormal_part(cp, t.b);
}

// Barycentrics where the ray from p along w meets the plane of v0 + s·e1 + t·e2, clamped into the
// triangle.
bool barycentrics_along(vec3 v0, vec3 e1, vec3 e2, vec3 p, vec3 w, out vec2 bary) {
    vec3 q = cross(w, e2);
    float det = dot(e1, q);
    bary = vec2(0.0);
    if (det == 0.0) return false;
    vec3 s = p - v0;
    float u = max(dot(s, q) / det, 0.0);
    float v = max(dot(w, cross(s, e1)) / det, 0.0);
    float sum = u + v;
    bary = sum > 1.0 ? vec2(u / sum, v / sum) : vec2(u, v);
    return true;
}

// A triangle or parallelogram light v0 + s·e1 + t·e2 seen from a shading point, sampled uniformly in
// its solid angle: a rectangle by Ureña's map, another parallelogram as its two spherical triangles
// (the first corner's half and the opposite corner's), chosen by the first number in proportion to
// their solid angles; a triangle is its first half alone (split 1). Rust twin: SphericalLight.
struct SphericalLight {
    SphericalTriangle first;
    SphericalTriangle second;
    SphericalRectangle rect;
    bool is_rect;
    float split;
    float area;
};

bool spherical_light(vec3 v0, vec3 e1, vec3 e2, bool parallelogram, vec3 p, out SphericalLight s) {
    s.split = 1.0;
    s.area = 0.0;
    s.second.area = 0.0;
    s.is_rect = parallelogram && is_rectangle(e1, e2);
    if (s.is_rect) {
        vec3 to_center = v0 + 0.5 * (e1 + e2) - p;
        if (length(cross(e1, e2)) < MIN_SPHERICAL_SIZE * dot(to_center, to_center)) return false;
        if (!spherical_rectangle(v0, e1, e2, p, s.rect)) return false;
        s.area = s.rect.area;
        return true;
    }
    if (!spherical_triangle(v0, v0 + e1, v0 + e2, p, s.first)) return false;
    if (!parallelogram) {
        s.area = s.first.area;
        return true;
    }
    vec3 opposite = v0 + e1 + e2;
    if (!spherical_triangle(opposite, opposite - e1, opposite - e2, p, s.second)) return false;
    s.area = s.first.area + s.second.area;
    s.split = s.first.area / s.area;
    return true;
}

// The point that u picks, as its weights along e1 and e2 (pdf 1 / s.area in solid angle).
bool spherical_light_sample(SphericalLight s, bool parallelogram, vec3 v0, vec3 e1, vec3 e2, vec3 p, vec2 u, out vec2 b) {
    if (s.is_rect) {
        b = spherical_rectangle_sample(s.rect, u);
        return true;
    }
    if (parallelogram && u.x >= s.split) {
        vec2 v = vec2((u.x - s.split) / (1.0 - s.split), u.y);
        bool ok = barycentrics_along(v0 + e1 + e2, -e1, -e2, p, spherical_triangle_sample(s.second, v), b);
        b = vec2(1.0) - b;
        return ok;
    }
    return barycentrics_along(v0, e1, e2, p, spherical_triangle_sample(s.first, vec2(u.x / s.split, u.y)), b);
}

#endif
