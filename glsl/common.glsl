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

// The (x, y) workgroups of a dispatch that covers `groups`, folded into rows of `fold` as
// groups_for folds: what the passes that count their own dispatch (a queue's, the claimed cells')
// grow it to.
uvec2 folded_groups(uint groups, uint fold) {
    return uvec2(min(groups, fold), (groups + fold - 1u) / fold);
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

// Sobol' direction numbers of dimensions 1-3, 32 per dimension (bit b of the index flips word
// 32·(d − 1) + b of dimension d; dimension 0 is the bit reversal): src/rng.rs's
// sobol_directions(), from Joe and Kuo's polynomials. The rng test checks every word through the
// numbers drawn.
const uint SOBOL_DIRECTIONS[96] = uint[96](
    0x80000000u, 0xc0000000u, 0xa0000000u, 0xf0000000u, 0x88000000u, 0xcc000000u, 0xaa000000u, 0xff000000u,
    0x80800000u, 0xc0c00000u, 0xa0a00000u, 0xf0f00000u, 0x88880000u, 0xcccc0000u, 0xaaaa0000u, 0xffff0000u,
    0x80008000u, 0xc000c000u, 0xa000a000u, 0xf000f000u, 0x88008800u, 0xcc00cc00u, 0xaa00aa00u, 0xff00ff00u,
    0x80808080u, 0xc0c0c0c0u, 0xa0a0a0a0u, 0xf0f0f0f0u, 0x88888888u, 0xccccccccu, 0xaaaaaaaau, 0xffffffffu,
    0x80000000u, 0xc0000000u, 0x60000000u, 0x90000000u, 0xe8000000u, 0x5c000000u, 0x8e000000u, 0xc5000000u,
    0x68800000u, 0x9cc00000u, 0xee600000u, 0x55900000u, 0x80680000u, 0xc09c0000u, 0x60ee0000u, 0x90550000u,
    0xe8808000u, 0x5cc0c000u, 0x8e606000u, 0xc5909000u, 0x6868e800u, 0x9c9c5c00u, 0xeeee8e00u, 0x5555c500u,
    0x8000e880u, 0xc0005cc0u, 0x60008e60u, 0x9000c590u, 0xe8006868u, 0x5c009c9cu, 0x8e00eeeeu, 0xc5005555u,
    0x80000000u, 0xc0000000u, 0x20000000u, 0x50000000u, 0xf8000000u, 0x74000000u, 0xa2000000u, 0x93000000u,
    0xd8800000u, 0x25400000u, 0x59e00000u, 0xe6d00000u, 0x78080000u, 0xb40c0000u, 0x82020000u, 0xc3050000u,
    0x208f8000u, 0x51474000u, 0xfbea2000u, 0x75d93000u, 0xa0858800u, 0x914e5400u, 0xdbe79e00u, 0x25db6d00u,
    0x58800080u, 0xe54000c0u, 0x79e00020u, 0xb6d00050u, 0x800800f8u, 0xc00c0074u, 0x200200a2u, 0x50050093u);
// A private copy, for the reason given at kronecker_alpha.
uint sobol_directions[96] = SOBOL_DIRECTIONS;

// How the paths draw their numbers (SamplePattern in src/rng.rs).
const uint RNG_KRONECKER = 0u;
const uint RNG_SOBOL = 1u;
// Every number an independent hash: a sampler that adapts to earlier samples of the same pixel
// needs that: a low-discrepancy point is a function of the earlier points, so the pmf learned from
// them would not be independent of it, and the estimate would be biased. (The guided samplers use
// it with --guide-no-split; split, a pixel samples only from cells the other half of the pixels
// learned.)
const uint RNG_INDEPENDENT = 2u;
// pbrt-v4's ZSobol: one Sobol' sequence over the image in Morton order (SamplePattern::ZSobol).
const uint RNG_ZSOBOL = 3u;

struct PathRng {
    uint pixel;
    uint sample_index;
    uint seed;
    uint dim;
    uint pattern;
    uint morton_index;  // ZSobol: the pixel's Morton code << log2 spp | the sample (path_rng_morton_index)
    uvec2 zsobol;       // ZSobol: log2 spp, base-4 digits of a morton_index (ZSobolLayout)
};

// x and y's low 16 bits interleaved, x in the even bits (src/rng.rs: morton2).
uint morton2(uint x, uint y) {
    uvec2 v = uvec2(x, y) & 0xffffu;
    v = (v | (v << 8u)) & 0x00ff00ffu;
    v = (v | (v << 4u)) & 0x0f0f0f0fu;
    v = (v | (v << 2u)) & 0x33333333u;
    v = (v | (v << 1u)) & 0x55555555u;
    return v.x | (v.y << 1u);
}

// Where pixel (x, y)'s sample sits in the image's ZSobol sequence (PathRng::zsobol).
uint path_rng_morton_index(uint x, uint y, uint sample_index, uvec2 zsobol) {
    return (morton2(x, y) << zsobol.x) | sample_index;
}

// The top 24 bits of a 32-bit fraction as a float in [0, 1), exactly (src/rng.rs: to_unit).
float rng_unit(uint u) {
    return float(u >> 8) * (1.0 / 16777216.0);
}

// Number k of photon `index` of iteration `sample_index` (pt_photons.comp). Twin: photon_number.
float photon_number(uint seed, uint sample_index, uint index, uint k) {
    return rng_unit(pcg_hash(index ^ pcg_hash(k ^ pcg_hash(seed ^ pcg_hash(sample_index ^ 0x70686f74u)))));
}

// Light number k of n at one vertex whose first is `first`: first + k / n (mod 1) on 24 bits
// (k < 256), so the light samples at a vertex (--shadow-rays, the warm-up's) are one systematic
// sample of the light choice. Twin: rng::systematic_light_number.
float systematic_light_number(float first, uint k, uint n) {
    const uint ONE = 1u << 24;
    uint base = uint(first * float(ONE));
    uint step = (k * ONE) / max(n, 1u);
    return float((base + step) & (ONE - 1u)) * (1.0 / float(ONE));
}

// An independent hash that takes no dimension, for numbers that need no stratification (the
// warm-up's extra shadow rays' points): every sampler then gives the same dimensions to pixel,
// light, point and BSDF. Twin: PathRng::side_f32.
float path_rng_side(PathRng r, uint k) {
    uint h = pcg_hash(r.pixel ^ pcg_hash(r.dim ^ pcg_hash(r.seed ^ pcg_hash(r.sample_index ^ (0x51de0000u + k)))));
    return rng_unit(h);
}

// As path_rng_side, but the same in every sample of the pixel: the guide's jitter, so that a
// pixel keeps its cell and its light numbers stay stratified. Twin: PathRng::pixel_f32.
float path_rng_pixel(PathRng r, uint k) {
    uint h = pcg_hash(r.pixel ^ pcg_hash(r.dim ^ pcg_hash(r.seed ^ (0x5e110000u + k))));
    return rng_unit(h);
}

// Dimension d (0-3) of Sobol' point `index`: every bit's word, without a branch per bit (lanes
// would wait for the one with the most bits set).
uint sobol(uint index, uint d) {
    if (d == 0u) return bitfieldReverse(index);
    uint x = 0u;
    uint base = 32u * (d - 1u);
    for (uint b = 0u; b < 32u; ++b) x ^= sobol_directions[base + b] & (0u - ((index >> b) & 1u));
    return x;
}

// Vegdahl's improved Laine-Karras hash on reversed bits: Owen scrambling (src/rng.rs: owen_hash).
uint nested_uniform_scramble(uint x, uint seed) {
    x = bitfieldReverse(x);
    x ^= x * 0x3d20adeau;
    x += seed;
    x *= (seed >> 16) | 1u;
    x ^= x * 0x05526c56u;
    x ^= x * 0x53a22864u;
    return bitfieldReverse(x);
}

// Digit `digit` of the p-th (lexicographic) order of 0..3 (src/rng.rs: permuted_digit).
uint zsobol_permuted_digit(uint p, uint digit) {
    uint rest = 0xe4u;  // the digits not yet placed, 2 bits each, ascending
    uint value = 0u;
    for (uint place = 0u; place <= digit; ++place) {
        uint pick = place == 0u ? p / 6u : place == 1u ? (p / 2u) % 3u : place == 2u ? p % 2u : 0u;
        value = (rest >> (2u * pick)) & 3u;
        rest = (rest & ((1u << (2u * pick)) - 1u)) | ((rest >> (2u * pick + 2u)) << (2u * pick));
    }
    return value;
}

// ZSobol's index in `domain` (src/rng.rs: zsobol_index): each base-4 digit of morton_index
// permuted by one of the 24 orders of four that a hash of the digits above it and of the domain
// picks; with an odd log2 spp the last digit is binary, flipped by such a hash.
uint zsobol_index(uint morton_index, uvec2 zsobol, uint domain) {
    uint odd = zsobol.x & 1u;
    uint index = 0u;
    for (uint i = zsobol.y; i > odd; --i) {
        uint shift = 2u * (i - 1u) - odd;
        uint digit = (morton_index >> shift) & 3u;
        uint higher = shift + 2u >= 32u ? 0u : morton_index >> (shift + 2u);
        uint p = (pcg_hash(higher ^ (0x55555555u * domain)) >> 24u) % 24u;
        index |= zsobol_permuted_digit(p, digit) << shift;
    }
    if (odd == 1u) index |= (morton_index & 1u) ^ (pcg_hash((morton_index >> 1u) ^ (0x55555555u * domain)) & 1u);
    return index;
}

// The next Sobol' domain: its seed and the sample's scrambled index (PathRng::sobol_domain).
// ZSobol: one sequence for the image, so the seed takes no pixel and the index is the sample's
// place in it.
uint path_rng_domain(inout PathRng r, out uint index) {
    if (r.pattern == RNG_ZSOBOL) {
        uint domain = r.dim++;
        index = zsobol_index(r.morton_index, r.zsobol, domain);
        return pcg_hash(domain ^ pcg_hash(r.seed ^ 0x50b01000u));
    }
    uint seed = pcg_hash(r.pixel ^ pcg_hash(r.dim++ ^ pcg_hash(r.seed ^ 0x50b01000u)));
    index = nested_uniform_scramble(r.sample_index, seed);
    return seed;
}

float sobol_unit(uint index, uint d, uint seed) {
    return rng_unit(nested_uniform_scramble(sobol(index, d), pcg_hash(seed ^ (d + 1u))));
}

// A one-dimensional domain (Kronecker: the next dimension).
float path_rng_next(inout PathRng r) {
    if (r.pattern == RNG_SOBOL || r.pattern == RNG_ZSOBOL) {
        uint index;
        uint seed = path_rng_domain(r, index);
        return sobol_unit(index, 0u, seed);
    }
    uint d = r.dim++;
    uint shift = pcg_hash(r.pixel ^ pcg_hash(d ^ pcg_hash(r.seed)));
    uint index = r.sample_index ^ pcg_hash(shift ^ 0x68e31da4u);
    uint u = (d < 64u && r.pattern == RNG_KRONECKER) ? shift + index * kronecker_alpha[d]
                                                     : pcg_hash(shift ^ pcg_hash(r.sample_index));
    return rng_unit(u);
}

vec2 path_rng_2d(inout PathRng r) {
    if (r.pattern == RNG_SOBOL || r.pattern == RNG_ZSOBOL) {
        uint index;
        uint seed = path_rng_domain(r, index);
        return vec2(sobol_unit(index, 0u, seed), sobol_unit(index, 1u, seed));
    }
    float x = path_rng_next(r);
    return vec2(x, path_rng_next(r));
}

vec3 path_rng_3d(inout PathRng r) {
    if (r.pattern == RNG_SOBOL || r.pattern == RNG_ZSOBOL) {
        uint index;
        uint seed = path_rng_domain(r, index);
        return vec3(sobol_unit(index, 0u, seed), sobol_unit(index, 1u, seed), sobol_unit(index, 2u, seed));
    }
    float x = path_rng_next(r);
    float y = path_rng_next(r);
    return vec3(x, y, path_rng_next(r));
}

// A light sample's numbers: .x picks the light, .yz the point on it (PathRng::next_light_sample).
vec3 path_rng_light_sample(inout PathRng r) {
    if (r.pattern == RNG_SOBOL || r.pattern == RNG_ZSOBOL) return path_rng_3d(r).zxy;
    return path_rng_3d(r);
}

#endif
