#ifndef COMMON_GLSL
#define COMMON_GLSL

const float PI = 3.14159265358979323846;

// Every 1-D kernel runs 64 invocations per workgroup (LOCAL in the Rust passes). Declared here, not
// in each shader, because gl_WorkGroupSize read before the declaration is (1, 1, 1).
#define WORKGROUP_SIZE 64u
layout(local_size_x = 64) in;

// The flat invocation index of a 1-D kernel dispatched with groups_for() (src/vk/commands.rs),
// which folds large counts into a second dimension.
uint flat_invocation() {
    return gl_GlobalInvocationID.y * gl_NumWorkGroups.x * WORKGROUP_SIZE + gl_GlobalInvocationID.x;
}

// PCG hash (Jarzynski & Olano 2020): a good 32-bit mix for seeding per sample.
uint pcg_hash(uint v) {
    uint state = v * 747796405u + 2891336453u;
    uint word = ((state >> ((state >> 28u) + 4u)) ^ state) * 277803737u;
    return (word >> 22u) ^ word;
}

struct Rng { uint state; };

Rng rng_seed(uint a, uint b, uint c) {
    return Rng(pcg_hash(a ^ pcg_hash(b ^ pcg_hash(c))));
}

float rng_next(inout Rng rng) {
    rng.state = rng.state * 747796405u + 2891336453u;
    uint word = ((rng.state >> ((rng.state >> 28u) + 4u)) ^ rng.state) * 277803737u;
    word = (word >> 22u) ^ word;
    return float(word >> 8) * (1.0 / 16777216.0);
}

#endif
