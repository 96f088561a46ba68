// A rectangular light seen from a shading point as a spherical rectangle: its solid angle and
// points uniform in it by Ureña, Fajardo and King's area-preserving map (EGSR 2013). Rust twin:
// src/lights/spherical_rectangle.rs, where the constants and choices are explained. Needs
// atan2_upper and sin_cos (lights/spherical.glsl includes this file after them).
#ifndef SPHERICAL_RECTANGLE_GLSL
#define SPHERICAL_RECTANGLE_GLSL

const float MAX_RECTANGLE_SKEW = 1e-4;
const float MIN_RECTANGLE_AREA = 2e-3;

// The rectangle in the frame of its edges and normal, the shading point at the origin and the
// rectangle below it (z0 < 0).
struct SphericalRectangle {
    float x0;
    float x1;
    float y0;
    float y1;
    float z0;
    float b0;
    float b1;
    vec2 start;  // cos and sin of the map's first angle
    float area;
};

vec2 complex_times(vec2 a, vec2 b) {
    return vec2(a.x * b.x - a.y * b.y, a.x * b.y + a.y * b.x);
}

float atan2_full(float y, float x) {
    return y < 0.0 ? 6.2831855 - atan2_upper(-y, x) : atan2_upper(y, x);
}

vec2 unit2_or_zero(vec2 v) {
    float l = length(v);
    return l > 0.0 ? v * (1.0 / l) : vec2(0.0);
}

bool is_rectangle(vec3 e1, vec3 e2) {
    return abs(dot(e1, e2)) <= MAX_RECTANGLE_SKEW * length(e1) * length(e2);
}

vec2 rectangle_corner(float cx, float cy, float z0, float h, float along) {
    return vec2(along, sqrt(cx * cx + cy * cy + z0 * z0) * h);
}

// The rectangle v0 + s·e1 + t·e2 (e1 ⟂ e2) as seen from p; false where the map would not be exact.
bool spherical_rectangle(vec3 v0, vec3 e1, vec3 e2, vec3 p, out SphericalRectangle r) {
    float x_len = length(e1);
    vec3 x = e1 / x_len;
    vec3 z = normalize(cross(e1, e2));
    vec3 y = cross(z, x);
    float y_len = dot(e2, y);
    vec3 d = v0 - p;
    float x0 = dot(d, x);
    float y0 = dot(d, y);
    float h = abs(dot(d, z));
    float x1 = x0 + x_len;
    float y1 = y0 + y_len;
    r.area = 0.0;
    if (!(h > 0.0)) return false;  // edge-on: no solid angle (Rust twin)
    // Coordinates near 1 keep the products in f32's range in any scene's units.
    float inv = 1.0 / max(max(max(max(abs(x0), abs(x1)), abs(y0)), abs(y1)), h);
    r.x0 = x0 * inv;
    r.x1 = x1 * inv;
    r.y0 = y0 * inv;
    r.y1 = y1 * inv;
    h *= inv;
    r.z0 = -h;
    // Corner angles add as arguments of a product (Rust twin: why).
    vec2 first = unit2_or_zero(complex_times(rectangle_corner(r.x1, r.y0, r.z0, h, r.x1 * r.y0),
                                             rectangle_corner(r.x1, r.y1, r.z0, h, -r.x1 * r.y1)));
    vec2 last = unit2_or_zero(complex_times(rectangle_corner(r.x0, r.y1, r.z0, h, r.x0 * r.y1),
                                            rectangle_corner(r.x0, r.y0, r.z0, h, -r.x0 * r.y0)));
    vec2 sum = complex_times(first, last);
    r.area = atan2_full(sum.y, sum.x);
    r.start = vec2(last.x, -last.y);
    r.b0 = -r.y0 / sqrt(r.y0 * r.y0 + r.z0 * r.z0);
    r.b1 = r.y1 / sqrt(r.y1 * r.y1 + r.z0 * r.z0);
    return r.area > MIN_RECTANGLE_AREA && r.area < MAX_SPHERICAL_AREA;
}

// The point u picks, as its weights along e1 and e2 (pdf 1 / r.area in solid angle).
vec2 spherical_rectangle_sample(SphericalRectangle r, vec2 u) {
    vec2 part = sin_cos(u.x * r.area);
    vec2 au = complex_times(r.start, vec2(part.y, part.x));
    float fu = (au.x * r.b0 - r.b1) / au.y;
    float cu = (fu < 0.0 ? -1.0 : 1.0) / sqrt(fu * fu + r.b0 * r.b0);
    cu = clamp(cu, -0.999999, 0.999999);
    float xu = -(cu * r.z0) / sqrt(1.0 - cu * cu);
    xu = xu > r.x0 ? min(xu, r.x1) : r.x0;
    float dd = sqrt(xu * xu + r.z0 * r.z0);
    float h0 = r.y0 / sqrt(dd * dd + r.y0 * r.y0);
    float h1 = r.y1 / sqrt(dd * dd + r.y1 * r.y1);
    float hv = h0 + u.y * (h1 - h0);
    float hv2 = hv * hv;
    float yv = hv2 < 1.0 - 1e-6 ? hv * dd / sqrt(1.0 - hv2) : r.y1;
    yv = yv > r.y0 ? min(yv, r.y1) : r.y0;
    return clamp(vec2((xu - r.x0) / (r.x1 - r.x0), (yv - r.y0) / (r.y1 - r.y0)), vec2(0.0), vec2(1.0));
}

#endif
