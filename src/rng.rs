//! The Rust twin of `glsl/common.glsl`'s random numbers: PCG hash seeding, a PCG stream,
//! and the paths' low-discrepancy sample stream, so CPU and GPU draw the same numbers for the same
//! (pixel, sample, seed).

/// PCG hash (Jarzynski & Olano 2020).
pub fn pcg_hash(v: u32) -> u32 {
    let state = v.wrapping_mul(747_796_405).wrapping_add(2_891_336_453);
    let word = ((state >> ((state >> 28) + 4)) ^ state).wrapping_mul(277_803_737);
    (word >> 22) ^ word
}

#[derive(Clone, Debug)]
pub struct Rng {
    state: u32,
}

impl Rng {
    pub fn seed(a: u32, b: u32, c: u32) -> Self {
        Self { state: pcg_hash(a ^ pcg_hash(b ^ pcg_hash(c))) }
    }

    /// Uniform in [0, 1) with 24 bits.
    pub fn next_f32(&mut self) -> f32 {
        self.state = self.state.wrapping_mul(747_796_405).wrapping_add(2_891_336_453);
        let s = self.state;
        let word = ((s >> ((s >> 28) + 4)) ^ s).wrapping_mul(277_803_737);
        let word = (word >> 22) ^ word;
        (word >> 8) as f32 * (1.0 / 16_777_216.0)
    }
}

/// α_d = frac(√p_d) of the first 64 primes, in 32-bit fixed point (as `KRONECKER_ALPHA`).
const KRONECKER_ALPHA: [u32; 64] = [
    0x6a09e667, 0xbb67ae85, 0x3c6ef372, 0xa54ff53a, 0x510e527f, 0x9b05688c, 0x1f83d9ab, 0x5be0cd19, 0xcbbb9d5d,
    0x629a292a, 0x9159015a, 0x152fecd8, 0x67332667, 0x8eb44a87, 0xdb0c2e0d, 0x47b5481d, 0xae5f9156, 0xcf6c85d3,
    0x2f73477d, 0x6d1826ca, 0x8b43d457, 0xe360b596, 0x1c456002, 0x6f196331, 0xd94ebeb1, 0x0cc4a611, 0x261dc1f2,
    0x5815a7be, 0x70b7ed67, 0xa1513c69, 0x44f93635, 0x720dcdfd, 0xb467369e, 0xca320b75, 0x34e0d42e, 0x49c7d9bd,
    0x87abb9f2, 0xc463a2fc, 0xec3fc3f3, 0x27277f6d, 0x610bebf2, 0x7420b49e, 0xd1fd8a33, 0xe4773594, 0x092197f6,
    0x1b530c95, 0x869d6342, 0xeee52e4f, 0x11076689, 0x21fba37b, 0x43ab9fb6, 0x75a9f91d, 0x86305019, 0xd7cd8173,
    0x07fe00ff, 0x379f513f, 0x66b651a8, 0x764ab842, 0xa4b06be1, 0xc3578c15, 0xd2962a53, 0x1e039f40, 0x857b7bee,
    0xa29bf2de,
];

/// The samples of a path: dimension d of sample n at a pixel is the Kronecker point m·α_d (mod 1)
/// at m = n XOR h, Cranley–Patterson-rotated by s, with h and s hashes of (pixel, d, seed): the
/// first 2^k samples of every dimension stay a Kronecker segment (low-discrepancy), in an order
/// shuffled per dimension so that dimensions with nearby α do not correlate. Independent across
/// pixels; past 64 dimensions, independent hashes. Twin: `path_rng_next` in common.glsl.
#[derive(Clone, Debug)]
pub struct PathRng {
    pixel: u32,
    sample: u32,
    seed: u32,
    dim: u32,
    independent: bool,
}

impl PathRng {
    pub fn new(pixel: u32, sample: u32, seed: u32) -> Self {
        Self { pixel, sample, seed, dim: 0, independent: false }
    }

    /// Every number an independent hash: what a sampler that learns from the same pixel's earlier
    /// samples needs (a Kronecker point is a function of the earlier points; the learned pmf would
    /// depend on it). The guided samplers use it only with `--guide-no-split`.
    pub fn independent(self, independent: bool) -> Self {
        Self { independent, ..self }
    }

    /// Uniform in [0, 1) with 24 bits, an independent hash that takes no dimension: for numbers
    /// that need no stratification (the warm-up's extra shadow rays), so that every sampler gives
    /// the same dimensions to the pixel, light, point and BSDF. `k` tells apart several at one
    /// vertex. Twin: `path_rng_side`.
    pub fn side_f32(&self, k: u32) -> f32 {
        let h =
            pcg_hash(self.pixel ^ pcg_hash(self.dim ^ pcg_hash(self.seed ^ pcg_hash(self.sample ^ (0x51de_0000 + k)))));
        (h >> 8) as f32 * (1.0 / 16_777_216.0)
    }

    /// As [`PathRng::side_f32`], but the same in every sample of the pixel (it takes the vertex's
    /// dimension, not the sample index): the guide's jitter. A pixel then keeps its cell from
    /// sample to sample, so its low-discrepancy light numbers meet the same CDF (changing cells
    /// breaks their stratification: 15% more error on the maze with trained CDFs), while
    /// neighbouring pixels still dither the cell boundaries. Twin: `path_rng_pixel`.
    pub fn pixel_f32(&self, k: u32) -> f32 {
        let h = pcg_hash(self.pixel ^ pcg_hash(self.dim ^ pcg_hash(self.seed ^ (0x5e11_0000 + k))));
        (h >> 8) as f32 * (1.0 / 16_777_216.0)
    }

    /// Uniform in [0, 1) with 24 bits: the next dimension.
    pub fn next_f32(&mut self) -> f32 {
        let d = self.dim;
        self.dim += 1;
        let shift = pcg_hash(self.pixel ^ pcg_hash(d ^ pcg_hash(self.seed)));
        let index = self.sample ^ pcg_hash(shift ^ 0x68e3_1da4);
        let u = if d < 64 && !self.independent {
            shift.wrapping_add(index.wrapping_mul(KRONECKER_ALPHA[d as usize]))
        } else {
            pcg_hash(shift ^ pcg_hash(self.sample))
        };
        (u >> 8) as f32 * (1.0 / 16_777_216.0)
    }
}
