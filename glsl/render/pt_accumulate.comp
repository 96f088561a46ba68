// Path tracer, pass 5: adds every path's sample to its pixel's sums (Σ L and Σ L², for the mean
// and its error bar); with the path space filter, the sample as its cell resolves it (psf.glsl).
// Filter vertices past the storage-binding limit are read through their address:
// variant address: SCENE_VIA_ADDRESS
#version 460
#extension GL_GOOGLE_include_directive : require

#include "render/pt_common.glsl"
#include "render/psf.glsl"
#include "render/features.glsl"

void main() {
    uint i = flat_invocation();
    if (i >= pc.path_count) return;
    // Read as texels (two of the seven survive): a storage word is a loop over the lanes.
    PathState path = PATH_IN(i);
    vec3 l = path.radiance;
    if (FEATURE_PSF && psf_enabled(g.psf)) l = psf_resolve(g.psf, PSF_VERTEX(g.psf, i), l);
    uint pixel = path.pixel;
    accum[pixel] += vec4(l, 1.0);
    accum2[pixel] += vec4(l * l, 0.0);
}
