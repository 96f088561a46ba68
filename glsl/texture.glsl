// Texture lookups as the glTF sampler says: nearest or bilinear, repeat / mirrored / clamp, sRGB
// decoded per texel before filtering. Rust twin: src/texture.rs.
#ifndef TEXTURES_GLSL
#define TEXTURES_GLSL

#include "layout.glsl"
#include "render/features.glsl"

float srgb_to_linear(float c) {
    return c <= 0.04045 ? c / 12.92 : pow((c + 0.055) / 1.055, 2.4);
}

int wrap_texel(int i, int size, uint mode) {
    if (mode == TEXTURE_WRAP_CLAMP) return clamp(i, 0, size - 1);
    if (mode == TEXTURE_WRAP_MIRRORED) {
        int period = 2 * size;
        int m = ((i % period) + period) % period;
        return m < size ? m : period - 1 - m;
    }
    return ((i % size) + size) % size;
}

vec4 texel(SceneRefs scene, Texture t, int x, int y) {
    x = wrap_texel(x, int(t.width), (t.flags >> TEXTURE_WRAP_S_SHIFT) & 3u);
    y = wrap_texel(y, int(t.height), (t.flags >> TEXTURE_WRAP_T_SHIFT) & 3u);
    vec4 c = unpackUnorm4x8(UintArray(scene.texels).u[t.offset + uint(y) * t.width + uint(x)]);
    if ((t.flags & TEXTURE_SRGB) != 0u) {
        c.rgb = vec3(srgb_to_linear(c.r), srgb_to_linear(c.g), srgb_to_linear(c.b));
    }
    return c;
}

vec4 sample_texture(SceneRefs scene, uint index, vec2 uv) {
    // Without textures in the scene every index is MISS and this is never called: compiled out.
    if (!FEATURE_TEXTURES) return vec4(1.0);
    Texture t = TextureArray(scene.textures).t[index];
    vec2 p = uv * vec2(t.width, t.height);
    if ((t.flags & TEXTURE_NEAREST) != 0u) {
        return texel(scene, t, int(floor(p.x)), int(floor(p.y)));
    }
    p -= 0.5;
    vec2 f = p - floor(p);
    int x = int(floor(p.x));
    int y = int(floor(p.y));
    return mix(mix(texel(scene, t, x, y), texel(scene, t, x + 1, y), f.x),
               mix(texel(scene, t, x, y + 1), texel(scene, t, x + 1, y + 1), f.x), f.y);
}

#endif
