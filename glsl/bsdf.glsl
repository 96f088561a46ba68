// BSDFs: Lambert, and glTF metallic-roughness (GGX with height-correlated Smith, visible-normal
// sampling; Lambert diffuse under a dielectric Fresnel), in a local frame with the normal on +z.
// Rust twin: src/bsdf.rs.
#ifndef BSDF_GLSL
#define BSDF_GLSL

#include "common.glsl"

struct Bsdf {
    vec3 base_color;
    float metallic;
    float alpha;     // GGX roughness (glTF roughness squared, clamped)
    bool lambert;    // pure Lambert with base_color as albedo
};

Bsdf make_bsdf(vec3 base_color, float metallic, float roughness, bool lambert_only) {
    float r = clamp(roughness, 0.0, 1.0);
    return Bsdf(base_color, clamp(metallic, 0.0, 1.0), max(r * r, 2e-3), lambert_only);
}

float luminance(vec3 c) { return dot(c, vec3(0.2126, 0.7152, 0.0722)); }

// The denominator's 1 - h.z²(1 - α²) as (h.x² + h.y²) + h.z²α²: no cancellation near the peak at
// low roughness (twin: ggx_d in src/bsdf.rs).
float ggx_d(vec3 h, float a) {
    float a2 = a * a;
    float t = (h.x * h.x + h.y * h.y) + h.z * h.z * a2;
    return a2 / (PI * t * t);
}

float smith_lambda(vec3 w, float a) {
    float z2 = w.z * w.z;
    float tan2 = max(1.0 - z2, 0.0) / max(z2, 1e-12);
    return 0.5 * (sqrt(1.0 + a * a * tan2) - 1.0);
}

float smith_g1(vec3 w, float a) { return 1.0 / (1.0 + smith_lambda(w, a)); }

float smith_g2(vec3 wo, vec3 wi, float a) {
    return 1.0 / (1.0 + smith_lambda(wo, a) + smith_lambda(wi, a));
}

vec3 schlick(vec3 f0, float cos_theta) {
    float m = 1.0 - clamp(cos_theta, 0.0, 1.0);
    float m2 = m * m;
    return f0 + (1.0 - f0) * (m2 * m2 * m);
}

// Probability of sampling the specular lobe: by the lobes' albedo estimates at normal incidence.
float specular_probability(Bsdf b) {
    vec3 f0 = mix(vec3(0.04), b.base_color, b.metallic);
    float spec = luminance(f0);
    float diff = luminance(b.base_color) * (1.0 - b.metallic);
    if (diff <= 0.0) return 1.0;
    return clamp(spec / (spec + diff), 0.1, 0.9);
}

// The BSDF layer id of the guide's descriptor: 1 where the glossy lobe dominates. Twin: Bsdf::layer.
uint bsdf_layer(Bsdf b) {
    return (!b.lambert && specular_probability(b) >= 0.5) ? 1u : 0u;
}

// The dielectric's diffuse weight, (1 - F(n·wo))(1 - F(n·wi)) over the cosine-weighted mean of
// 1 - F: reciprocal, diffuse albedo (1 - F(n·wo))·base, total albedo at most 1 (twin: src/bsdf.rs).
float dielectric_diffuse(float cos_o, float cos_i) {
    const float MEAN_TRANSMISSION = 0.96 - 0.96 / 21.0;
    float through_o = 1.0 - schlick(vec3(0.04), cos_o).x;
    float through_i = 1.0 - schlick(vec3(0.04), cos_i).x;
    return through_o * through_i / MEAN_TRANSMISSION;
}

vec3 bsdf_eval(Bsdf b, vec3 wo, vec3 wi) {
    if (wo.z <= 0.0 || wi.z <= 0.0) return vec3(0.0);
    if (b.lambert) return b.base_color / PI;
    vec3 h = normalize(wo + wi);
    float voh = dot(wo, h);
    float dg = ggx_d(h, b.alpha) * smith_g2(wo, wi, b.alpha) / (4.0 * wo.z * wi.z);
    vec3 f_dielectric = schlick(vec3(0.04), voh);
    vec3 f_metal = schlick(b.base_color, voh);
    vec3 dielectric = dielectric_diffuse(wo.z, wi.z) * b.base_color / PI + f_dielectric * dg;
    vec3 metal = f_metal * dg;
    return mix(dielectric, metal, b.metallic);
}

// bsdf_eval and bsdf_pdf at once, the half vector, D and Λ(wo) shared (a path needs both at every
// light sample and every BSDF sample); the same operations as the two. Twin: Bsdf::eval_pdf.
vec3 bsdf_eval_pdf(Bsdf b, vec3 wo, vec3 wi, out float pdf) {
    pdf = 0.0;
    if (wo.z <= 0.0 || wi.z <= 0.0) return vec3(0.0);
    float diffuse = wi.z / PI;
    pdf = diffuse;
    if (b.lambert) return b.base_color / PI;
    vec3 h = normalize(wo + wi);
    float voh = dot(wo, h);
    float d = ggx_d(h, b.alpha);
    float lambda_o = smith_lambda(wo, b.alpha);
    float g2 = 1.0 / (1.0 + lambda_o + smith_lambda(wi, b.alpha));
    float dg = d * g2 / (4.0 * wo.z * wi.z);
    vec3 f_dielectric = schlick(vec3(0.04), voh);
    vec3 f_metal = schlick(b.base_color, voh);
    vec3 dielectric = dielectric_diffuse(wo.z, wi.z) * b.base_color / PI + f_dielectric * dg;
    float spec = d * (1.0 / (1.0 + lambda_o)) / (4.0 * wo.z);
    float ps = specular_probability(b);
    pdf = ps * spec + (1.0 - ps) * diffuse;
    return mix(dielectric, f_metal * dg, b.metallic);
}

float bsdf_pdf(Bsdf b, vec3 wo, vec3 wi) {
    if (wo.z <= 0.0 || wi.z <= 0.0) return 0.0;
    float diffuse = wi.z / PI;
    if (b.lambert) return diffuse;
    vec3 h = normalize(wo + wi);
    float spec = ggx_d(h, b.alpha) * smith_g1(wo, b.alpha) / (4.0 * wo.z);
    float ps = specular_probability(b);
    return ps * spec + (1.0 - ps) * diffuse;
}

// Shirley and Chiu's concentric map of the unit square onto the unit disk (Rust twin:
// concentric_disk): strata stay nearly square where the polar map's are thin wedges.
vec2 concentric_disk(vec2 u) {
    vec2 o = 2.0 * u - 1.0;
    if (o.x == 0.0 && o.y == 0.0) return vec2(0.0);
    float r;
    float theta;
    if (abs(o.x) > abs(o.y)) {
        r = o.x;
        theta = (PI / 4.0) * (o.y / o.x);
    } else {
        r = o.y;
        theta = PI / 2.0 - (PI / 4.0) * (o.x / o.y);
    }
    return r * vec2(cos(theta), sin(theta));
}

// A cosine-distributed direction about +z: the concentric disk point lifted to the hemisphere.
vec3 cosine_hemisphere(vec2 u) {
    vec2 d = concentric_disk(u);
    return vec3(d, sqrt(max(0.0, 1.0 - d.x * d.x - d.y * d.y)));
}

// Heitz 2018, "Sampling the GGX Distribution of Visible Normals".
vec3 sample_vndf(vec3 wo, float a, vec2 u) {
    vec3 vh = normalize(vec3(a * wo.x, a * wo.y, wo.z));
    float lensq = vh.x * vh.x + vh.y * vh.y;
    vec3 t1 = lensq > 0.0 ? vec3(-vh.y, vh.x, 0.0) * inversesqrt(lensq) : vec3(1.0, 0.0, 0.0);
    vec3 t2 = cross(vh, t1);
    float r = sqrt(u.x);
    float phi = 2.0 * PI * u.y;
    float p1 = r * cos(phi);
    float p2 = r * sin(phi);
    float s = 0.5 * (1.0 + vh.z);
    p2 = (1.0 - s) * sqrt(max(0.0, 1.0 - p1 * p1)) + s * p2;
    vec3 nh = p1 * t1 + p2 * t2 + sqrt(max(0.0, 1.0 - p1 * p1 - p2 * p2)) * vh;
    return normalize(vec3(a * nh.x, a * nh.y, max(1e-6, nh.z)));
}

// Samples wi; returns false when no direction could be drawn. `u.z` picks the lobe.
bool bsdf_sample(Bsdf b, vec3 wo, vec3 u, out vec3 wi) {
    if (wo.z <= 0.0) return false;
    if (b.lambert || u.z >= specular_probability(b)) {
        wi = cosine_hemisphere(u.xy);
    } else {
        vec3 h = sample_vndf(wo, b.alpha, u.xy);
        wi = reflect(-wo, h);
    }
    return wi.z > 0.0;
}

// An orthonormal basis around n (Duff et al. 2017).
void basis(vec3 n, out vec3 t, out vec3 b) {
    float s = n.z >= 0.0 ? 1.0 : -1.0;
    float a = -1.0 / (s + n.z);
    float c = n.x * n.y * a;
    t = vec3(1.0 + s * n.x * n.x * a, s * c, -s * n.x);
    b = vec3(c, s + n.y * n.y * a, -n.y);
}

#endif
