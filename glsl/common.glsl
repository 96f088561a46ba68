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


// The samples of a path: dimension d of sample n at a pixel is the Kronecker point m·α_d (mod 1,
// α_d = frac(√p_d), p_d the d-th prime, in 32-bit fixed point so the sum is exact) at the index
// m = n XOR h, rotated by s (Cranley–Patterson), with h and s hashes of (pixel, d, seed). The XOR
// keeps the first 2^k samples a Kronecker segment (low-discrepancy in every dimension) while
// shuffling their order differently per dimension, so that dimensions with nearby α do not
// correlate. Independent across pixels; past 64 dimensions, independent hashes. Twin: src/rng.rs.
const uint KRONECKER_ALPHA[64] = uint[64](
    0x6a09e667u, 0xbb67ae85u, 0x3c6ef372u, 0xa54ff53au, 0x510e527fu, 0x9b05688cu, 0x1f83d9abu, 0x5be0cd19u, 0xcbbb9d5du, 0x629a292au, 0x9159015au, 0x152fecd8u, 0x67332667u, 0x8eb44a87u, 0xdb0c2e0du, 0x47b5481du, 0xae5f9156u, 0xcf6c85d3u, 0x2f73477du, 0x6d1826cau, 0x8b43d457u, 0xe360b596u, 0x1c456002u, 0x6f196331u, 0xd94ebeb1u, 0x0cc4a611u, 0x261dc1f2u, 0x5815a7beu, 0x70b7ed67u, 0xa1513c69u, 0x44f93635u, 0x720dcdfdu, 0xb467369eu, 0xca320b75u, 0x34e0d42eu, 0x49c7d9bdu, 0x87abb9f2u, 0xc463a2fcu, 0xec3fc3f3u, 0x27277f6du, 0x610bebf2u, 0x7420b49eu, 0xd1fd8a33u, 0xe4773594u, 0x092197f6u, 0x1b530c95u, 0x869d6342u, 0xeee52e4fu, 0x11076689u, 0x21fba37bu, 0x43ab9fb6u, 0x75a9f91du, 0x86305019u, 0xd7cd8173u, 0x07fe00ffu, 0x379f513fu, 0x66b651a8u, 0x764ab842u, 0xa4b06be1u, 0xc3578c15u, 0xd2962a53u, 0x1e039f40u, 0x857b7beeu, 0xa29bf2deu);

// The table as a private copy, initialised once per invocation: Mesa 22.3 (lavapipe) rebuilds a
// dynamically indexed constant array at every access, which cost the shade pass 40% of its time
// (Cornell 256², 83 → 45 ms per dispatch).
uint kronecker_alpha[64] = KRONECKER_ALPHA;

// `independent`: every number an independent hash instead. A sampler that adapts to earlier
// samples of the same pixel needs that: a Kronecker point is a function of the earlier points, so
// the pmf learned from them would not be independent of it, and the estimate would be biased.
// (The guided samplers use it with --guide-no-split; split, a pixel samples only from cells the
// other half of the pixels learned.)
struct PathRng {
    uint pixel;
    uint sample_index;
    uint seed;
    uint dim;
    bool independent;
};

// An independent hash that takes no dimension, for numbers that need no stratification (the
// warm-up's extra shadow rays): every sampler then gives the same dimensions to pixel, light,
// point and BSDF. Twin: PathRng::side_f32.
float path_rng_side(PathRng r, uint k) {
    uint h = pcg_hash(r.pixel ^ pcg_hash(r.dim ^ pcg_hash(r.seed ^ pcg_hash(r.sample_index ^ (0x51de0000u + k)))));
    return float(h >> 8) * (1.0 / 16777216.0);
}

// As path_rng_side, but the same in every sample of the pixel: the guide's jitter, so that a
// pixel keeps its cell and its light numbers stay stratified. Twin: PathRng::pixel_f32.
float path_rng_pixel(PathRng r, uint k) {
    uint h = pcg_hash(r.pixel ^ pcg_hash(r.dim ^ pcg_hash(r.seed ^ (0x5e110000u + k))));
    return float(h >> 8) * (1.0 / 16777216.0);
}

float path_rng_next(inout PathRng r) {
    uint d = r.dim++;
    uint shift = pcg_hash(r.pixel ^ pcg_hash(d ^ pcg_hash(r.seed)));
    uint index = r.sample_index ^ pcg_hash(shift ^ 0x68e31da4u);
    uint u = (d < 64u && !r.independent) ? shift + index * kronecker_alpha[d] : pcg_hash(shift ^ pcg_hash(r.sample_index));
    return float(u >> 8) * (1.0 / 16777216.0);
}

#endif
