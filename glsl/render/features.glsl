// What a render uses, fixed per pipeline as specialisation constants (twin: `Features` in
// src/render/path_tracer.rs, which sets them). llvmpipe executes both sides of every branch, masked,
// and never skips one: what a render does not use is folded away when its pipeline is made
// instead of branched around. Pipelines made without specialisation (the probes) get everything.
#ifndef FEATURES_GLSL
#define FEATURES_GLSL

layout(constant_id = 0) const bool FEATURE_TEXTURES = true;        // the scene has textures
layout(constant_id = 1) const bool FEATURE_GLTF_MATERIALS = true;  // false: --materials lambert
layout(constant_id = 2) const bool FEATURE_GUIDE = true;           // a guided sampler
layout(constant_id = 3) const bool FEATURE_PUNCTUAL = true;        // point or spot lights
layout(constant_id = 4) const uint FEATURE_SAMPLER = 0xffffffffu;  // the light sampler's kind; all: any
layout(constant_id = 5) const bool FEATURE_PSF = true;             // --path-space-filter

#endif
