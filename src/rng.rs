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
        to_unit(word)
    }
}

/// Number `k` of photon `index` of iteration `sample` (`guide::photons`): a hash of the four,
/// apart from every path's numbers. Twin: `photon_number` in common.glsl.
pub fn photon_number(seed: u32, sample: u32, index: u32, k: u32) -> f32 {
    to_unit(pcg_hash(index ^ pcg_hash(k ^ pcg_hash(seed ^ pcg_hash(sample ^ 0x7068_6f74)))))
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

/// How a path's numbers are drawn (`--sampler-pattern`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum SamplePattern {
    /// Owen-scrambled Sobol' (Burley 2020) in padded domains: each call of `next_2d` / `next_3d`
    /// is one domain, its sample order and its dimensions scrambled apart from every other's.
    #[default]
    Sobol,
    /// Per-dimension Kronecker points in a shuffled order (stratified at powers of two only).
    Kronecker,
    /// Every number an independent hash.
    Independent,
    /// pbrt-v4's ZSobol (Ahmed and Wonka 2020): one Owen-scrambled Sobol' sequence for the whole
    /// image, pixels taking its consecutive blocks in Morton order with each base-4 digit of the
    /// index permuted per domain, so that neighbouring pixels' samples are a net together and
    /// their errors blue noise. Needs the pixel's position and the samples per pixel
    /// (`PathRng::zsobol`).
    ZSobol,
}

impl SamplePattern {
    /// The pattern's flag bits for the GPU (`PT_SOBOL`, `PT_INDEPENDENT_SAMPLES`).
    pub fn gpu_flags(self) -> u32 {
        match self {
            SamplePattern::Sobol => crate::layout::PT_SOBOL,
            SamplePattern::Kronecker => 0,
            SamplePattern::Independent => crate::layout::PT_INDEPENDENT_SAMPLES,
            SamplePattern::ZSobol => crate::layout::PT_ZSOBOL,
        }
    }

    /// Whether the pattern draws each domain from Sobol' points (Sobol', ZSobol).
    fn sobol_like(self) -> bool {
        matches!(self, SamplePattern::Sobol | SamplePattern::ZSobol)
    }
}

/// Where an image's pixels and samples sit in ZSobol's one sequence: samples per pixel rounded up
/// to a power of two (2^log2_spp), and the base-4 digits of a (Morton code, sample) index, capped
/// at 16 (32 bits: past 2^32 pixel samples the pattern repeats in tiles).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct ZSobolLayout {
    pub log2_spp: u32,
    pub digits: u32,
}

impl ZSobolLayout {
    pub fn new(width: u32, height: u32, spp: u32) -> Self {
        // Capped below 32 so the shift past it stays defined (2^30 samples a pixel and more share
        // their pixels' bits).
        let log2_spp = spp.max(1).checked_next_power_of_two().map_or(31, u32::trailing_zeros).min(30);
        let log2_res = width.max(height).max(1).checked_next_power_of_two().map_or(32, u32::trailing_zeros);
        Self { log2_spp, digits: (log2_res + log2_spp.div_ceil(2)).min(16) }
    }

    /// The GPU's packing (`PtGlobals::zsobol`): log2 spp, digits.
    pub fn words(self) -> [u32; 2] {
        [self.log2_spp, self.digits]
    }
}

/// x and y's low 16 bits interleaved, x in the even bits.
pub fn morton2(x: u32, y: u32) -> u32 {
    fn spread(v: u32) -> u32 {
        let mut v = v & 0xffff;
        v = (v | (v << 8)) & 0x00ff_00ff;
        v = (v | (v << 4)) & 0x0f0f_0f0f;
        v = (v | (v << 2)) & 0x3333_3333;
        (v | (v << 1)) & 0x5555_5555
    }
    spread(x) | (spread(y) << 1)
}

/// Digit `digit` of the `p`-th (lexicographic) of the 24 orders of 0..3: p's factorial digits
/// (p / 6, p / 2 mod 3, p mod 2) pick each place from the digits not yet placed. Twin:
/// `zsobol_permuted_digit`.
pub fn permuted_digit(p: u32, digit: u32) -> u32 {
    let picks = [p / 6, (p / 2) % 3, p % 2, 0];
    let mut rest = 0b11_10_01_00u32; // the digits not yet placed, 2 bits each, ascending
    let mut value = 0;
    for &pick in &picks[..=digit as usize] {
        value = (rest >> (2 * pick)) & 3;
        rest = (rest & ((1 << (2 * pick)) - 1)) | ((rest >> (2 * pick + 2)) << (2 * pick));
    }
    value
}

/// ZSobol's index of the sample whose (Morton code << log2 spp | sample) is `morton_index`, in
/// domain `domain`: each base-4 digit permuted by one of the 24 orders that a hash of the digits
/// above it and of the domain picks (pbrt-v4's `ZSobolSampler::GetSampleIndex`, with pcg_hash for
/// its MixBits); with an odd log2 spp the last digit is binary and flipped by such a hash.
pub fn zsobol_index(morton_index: u32, layout: ZSobolLayout, domain: u32) -> u32 {
    let odd = layout.log2_spp & 1;
    let mut index = 0u32;
    for i in (odd..layout.digits).rev() {
        let shift = 2 * i - odd;
        let digit = (morton_index >> shift) & 3;
        let higher = if shift + 2 >= 32 { 0 } else { morton_index >> (shift + 2) };
        let p = (pcg_hash(higher ^ 0x5555_5555u32.wrapping_mul(domain)) >> 24) % 24;
        index |= permuted_digit(p, digit) << shift;
    }
    if odd == 1 {
        index |= (morton_index & 1) ^ (pcg_hash((morton_index >> 1) ^ 0x5555_5555u32.wrapping_mul(domain)) & 1);
    }
    index
}

/// Sobol' direction numbers of dimensions 1–3 (dimension 0 is the bit reversal), from Joe and Kuo's
/// primitive polynomials and initial numbers (new-joe-kuo-6.21201, d = 2, 3, 4): `(s, a, m)`.
const SOBOL_POLYNOMIALS: [(usize, u32, [u32; 3]); 3] = [(1, 0, [1, 0, 0]), (2, 1, [1, 3, 0]), (3, 1, [1, 3, 1])];

/// Bit `b` of a Sobol' index flips these bits of dimension 1 + i: Bratley and Fox's recurrence
/// over m_k, v_k = m_k · 2^(32 − k). `SOBOL_DIRECTIONS` in common.glsl holds the same words.
pub const fn sobol_directions() -> [[u32; 32]; 3] {
    let mut v = [[0u32; 32]; 3];
    let mut d = 0;
    while d < 3 {
        let (s, a, m0) = SOBOL_POLYNOMIALS[d];
        let mut m = [0u32; 33]; // m[k], k = 1..=32
        let mut k = 1;
        while k <= 32 {
            m[k] = if k <= s {
                m0[k - 1]
            } else {
                let mut x = m[k - s] ^ (m[k - s] << s);
                let mut j = 1;
                while j < s {
                    if (a >> (s - 1 - j)) & 1 == 1 {
                        x ^= m[k - j] << j;
                    }
                    j += 1;
                }
                x
            };
            v[d][k - 1] = m[k] << (32 - k);
            k += 1;
        }
        d += 1;
    }
    v
}

const SOBOL_DIRECTIONS: [[u32; 32]; 3] = sobol_directions();

/// Sobol' points in the bit-reversed domain that Owen scrambling works in: `t[d][k][v]` is the
/// XOR of the *reversed* direction numbers of dimension d (0: the bit reversal itself) of the
/// index bits that byte k of the *reversed* index holds when it is v. A scrambled domain
/// (`sobol_domain`) holds its index reversed and wants each point reversed, so it reads them off
/// directly: four lookups per point and no bit reversal in between (the bit loop was a fifth of
/// the CPU twin's time; with the reversals around the lookups the sampler's functions were still
/// an eighth of a light sweep's).
const fn reversed_sobol_byte_tables() -> [[[u32; 256]; 4]; 4] {
    let mut t = [[[0u32; 256]; 4]; 4];
    let mut d = 0;
    while d < 4 {
        let mut byte = 0;
        while byte < 4 {
            let mut value = 0;
            while value < 256 {
                let mut x = 0;
                let mut bit = 0;
                while bit < 8 {
                    if (value >> bit) & 1 == 1 {
                        // Bit 8·byte + bit of the reversed index is bit 31 − that of the index.
                        let index_bit = 31 - (8 * byte + bit);
                        let direction =
                            if d == 0 { 1u32 << (31 - index_bit) } else { SOBOL_DIRECTIONS[d - 1][index_bit] };
                        x ^= direction.reverse_bits();
                    }
                    bit += 1;
                }
                t[d][byte][value] = x;
                value += 1;
            }
            byte += 1;
        }
        d += 1;
    }
    t
}

static REVERSED_SOBOL_BYTES: [[[u32; 256]; 4]; 4] = reversed_sobol_byte_tables();

/// Dimension `dim` (0–3) of the Sobol' point whose index is `reversed_index` bit-reversed, itself
/// bit-reversed.
fn reversed_sobol(reversed_index: u32, dim: usize) -> u32 {
    let t = &REVERSED_SOBOL_BYTES[dim];
    let [b0, b1, b2, b3] = reversed_index.to_le_bytes();
    t[0][b0 as usize] ^ t[1][b1 as usize] ^ t[2][b2 as usize] ^ t[3][b3 as usize]
}

/// Dimension `dim` (0–3) of Sobol' point `index`, in 32-bit fixed point: the XOR of the direction
/// numbers of the index's set bits (`sobol` in common.glsl, bit by bit), a byte at a time.
pub fn sobol(index: u32, dim: usize) -> u32 {
    reversed_sobol(index.reverse_bits(), dim).reverse_bits()
}

/// [`sobol`] bit by bit, as the GPU computes it: what the byte tables must agree with.
pub fn sobol_by_bits(index: u32, dim: usize) -> u32 {
    if dim == 0 {
        return index.reverse_bits();
    }
    (0..32).filter(|b| (index >> b) & 1 == 1).fold(0, |x, b| x ^ SOBOL_DIRECTIONS[dim - 1][b])
}

/// Vegdahl's improved Laine–Karras hash ("Building a better LK hash", 2021): bit i of the result
/// depends only on bits ≤ i of `x`, so on reversed bits it is a nested uniform (Owen) scramble.
/// Burley's original constants left visible correlation: on a white-noise step function they
/// drew 11% more error than independent numbers at 16 spp (Vegdahl's and an exact per-bit Owen
/// scramble: 0.4% less; tests/sampler.rs's NEE-like integrand measures the same).
fn owen_hash(mut x: u32, seed: u32) -> u32 {
    x ^= x.wrapping_mul(0x3d20_adea);
    x = x.wrapping_add(seed);
    x = x.wrapping_mul((seed >> 16) | 1);
    x ^= x.wrapping_mul(0x0552_6c56);
    x ^= x.wrapping_mul(0x53a2_2864);
    x
}

/// Owen scrambling of a 32-bit fraction: each bit flipped by a hash of the bits above it.
pub fn nested_uniform_scramble(x: u32, seed: u32) -> u32 {
    owen_hash(x.reverse_bits(), seed).reverse_bits()
}

/// The samples of a path. Kronecker: dimension d of sample n at a pixel is the Kronecker point
/// m·α_d (mod 1) at m = n XOR h, Cranley–Patterson-rotated by s, with h and s hashes of
/// (pixel, d, seed): the first 2^k samples of every dimension stay a Kronecker segment
/// (low-discrepancy), in an order shuffled per dimension so that dimensions with nearby α do not
/// correlate; past 64 dimensions, independent hashes. Sobol': each domain (the pixel position, a
/// light sample, a BSDF sample, the roulette) takes the first dimensions of an Owen-scrambled
/// Sobol' point whose index is the sample's, Owen-scrambled per (pixel, domain, seed) (Burley
/// 2020): the first 2^k samples of a 2-D domain are a (0, k, 2)-net and every sample count keeps
/// the sequence's prefix property. Independent across pixels. Twin: `path_rng_*` in common.glsl.
#[derive(Clone, Debug)]
pub struct PathRng {
    pixel: u32,
    sample: u32,
    seed: u32,
    dim: u32,
    pattern: SamplePattern,
    /// What every Sobol' domain of the path starts from: the sample index reversed (the domain
    /// Owen scrambling works in) and the render seed's part of each domain's scramble seed.
    reversed_sample: u32,
    sobol_seed: u32,
    /// ZSobol: the pixel's Morton code << log2 spp | the sample, and the image's layout.
    morton_index: u32,
    zsobol: ZSobolLayout,
}

impl PathRng {
    pub fn new(pixel: u32, sample: u32, seed: u32) -> Self {
        let (reversed_sample, sobol_seed) = (sample.reverse_bits(), pcg_hash(seed ^ 0x50b0_1000));
        Self {
            pixel,
            sample,
            seed,
            dim: 0,
            pattern: SamplePattern::default(),
            reversed_sample,
            sobol_seed,
            morton_index: 0,
            zsobol: ZSobolLayout::default(),
        }
    }

    /// Where the path's pixel (x, y) and sample sit in the image's ZSobol sequence; used when the
    /// pattern is `ZSobol`. Twin: `path_rng_morton_index` in common.glsl.
    pub fn zsobol(self, x: u32, y: u32, layout: ZSobolLayout) -> Self {
        let morton_index = (morton2(x, y) << layout.log2_spp) | self.sample;
        Self { morton_index, zsobol: layout, ..self }
    }

    pub fn pattern(self, pattern: SamplePattern) -> Self {
        Self { pattern, ..self }
    }

    /// Every number an independent hash when `independent`: what a sampler that learns from the
    /// same pixel's earlier samples needs (a low-discrepancy point is a function of the earlier
    /// points; the learned pmf would depend on it). The guided samplers use it only with
    /// `--guide-no-split`.
    pub fn independent(self, independent: bool) -> Self {
        if independent {
            self.pattern(SamplePattern::Independent)
        } else {
            self
        }
    }

    /// Uniform in [0, 1) with 24 bits, an independent hash that takes no dimension: for numbers
    /// that need no stratification (the warm-up's extra shadow rays), so that every sampler gives
    /// the same dimensions to the pixel, light, point and BSDF. `k` tells apart several at one
    /// vertex. Twin: `path_rng_side`.
    pub fn side_f32(&self, k: u32) -> f32 {
        let h =
            pcg_hash(self.pixel ^ pcg_hash(self.dim ^ pcg_hash(self.seed ^ pcg_hash(self.sample ^ (0x51de_0000 + k)))));
        to_unit(h)
    }

    /// As [`PathRng::side_f32`], but the same in every sample of the pixel (it takes the vertex's
    /// dimension, not the sample index): the guide's jitter. A pixel then keeps its cell from
    /// sample to sample, so its low-discrepancy light numbers meet the same CDF (changing cells
    /// breaks their stratification: 15% more error on the maze with trained CDFs), while
    /// neighbouring pixels still dither the cell boundaries. Twin: `path_rng_pixel`.
    pub fn pixel_f32(&self, k: u32) -> f32 {
        let h = pcg_hash(self.pixel ^ pcg_hash(self.dim ^ pcg_hash(self.seed ^ (0x5e11_0000 + k))));
        to_unit(h)
    }

    /// Uniform in [0, 1) with 24 bits: a one-dimensional domain (Kronecker: the next dimension).
    pub fn next_f32(&mut self) -> f32 {
        if self.pattern.sobol_like() {
            return self.sobol_domain::<1>()[0];
        }
        let d = self.dim;
        self.dim += 1;
        let shift = pcg_hash(self.pixel ^ pcg_hash(d ^ pcg_hash(self.seed)));
        let index = self.sample ^ pcg_hash(shift ^ 0x68e3_1da4);
        let u = if d < 64 && self.pattern == SamplePattern::Kronecker {
            shift.wrapping_add(index.wrapping_mul(KRONECKER_ALPHA[d as usize]))
        } else {
            pcg_hash(shift ^ pcg_hash(self.sample))
        };
        to_unit(u)
    }

    /// A two-dimensional domain (Kronecker: the next two dimensions).
    pub fn next_2d(&mut self) -> [f32; 2] {
        if self.pattern.sobol_like() {
            return self.sobol_domain::<2>();
        }
        [self.next_f32(), self.next_f32()]
    }

    /// A three-dimensional domain (Kronecker: the next three dimensions).
    pub fn next_3d(&mut self) -> [f32; 3] {
        if self.pattern.sobol_like() {
            return self.sobol_domain::<3>();
        }
        [self.next_f32(), self.next_f32(), self.next_f32()]
    }

    /// A light sample's domain: the number that picks the light and the point on it. Sobol': the
    /// point takes dimensions 0 and 1 (a (0, k, 2)-net at every 2^k samples), the light dimension 2
    /// (stratified in itself). Kronecker: the next three dimensions, light first.
    pub fn next_light_sample(&mut self) -> (f32, [f32; 2]) {
        if self.pattern.sobol_like() {
            let [x, y, light] = self.sobol_domain::<3>();
            return (light, [x, y]);
        }
        (self.next_f32(), [self.next_f32(), self.next_f32()])
    }

    /// The next domain's N dimensions of the pixel's Owen-scrambled, shuffled Sobol' sequence.
    fn sobol_domain<const N: usize>(&mut self) -> [f32; N] {
        let domain = self.dim;
        self.dim += 1;
        let (seed, reversed_index) = if self.pattern == SamplePattern::ZSobol {
            // One sequence for the image: the scramble takes no pixel, the index its place in it.
            let seed = pcg_hash(domain ^ self.sobol_seed);
            (seed, zsobol_index(self.morton_index, self.zsobol, domain).reverse_bits())
        } else {
            // The scrambled index, nested_uniform_scramble(sample, seed), kept reversed.
            let seed = pcg_hash(self.pixel ^ pcg_hash(domain ^ self.sobol_seed));
            (seed, owen_hash(self.reversed_sample, seed))
        };
        // Each point nested_uniform_scramble(sobol(index, d), ..) with its reversals cancelled.
        std::array::from_fn(|d| {
            to_unit(owen_hash(reversed_sobol(reversed_index, d), pcg_hash(seed ^ (d as u32 + 1))).reverse_bits())
        })
    }
}

/// Light number `k` of `n` at one vertex whose first is `first`: first + k / n (mod 1), on 24
/// bits so that both twins get the same bits (`k < 256`). Each is uniform where `first` is, and
/// together they stratify the light choice, since a sampler maps the unit interval onto its lights
/// in consecutive spans of their pmf: the n light samples at a vertex (`--shadow-rays`, the
/// warm-up's) are a systematic sample of the pmf they are drawn with instead of n independent
/// draws (not for the alias table: `SamplerKind::stratifies_systematic_numbers`). Measured
/// December 24 (README, "The warm-up's rays as one systematic sample"): the maze's direct light
/// 11% below independent numbers at 16 spp, and 21–22% at `--shadow-rays 4`. Twin:
/// `systematic_light_number` in common.glsl.
pub fn systematic_light_number(first: f32, k: u32, n: u32) -> f32 {
    const ONE: u32 = 1 << 24;
    debug_assert!(k < 256 && (0.0..1.0).contains(&first));
    let base = (first * ONE as f32) as u32;
    let step = (k * ONE) / n.max(1);
    (base.wrapping_add(step) & (ONE - 1)) as f32 * (1.0 / ONE as f32)
}

/// The top 24 bits of a 32-bit fraction as a float in [0, 1), exactly.
fn to_unit(u: u32) -> f32 {
    (u >> 8) as f32 * (1.0 / 16_777_216.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A Sobol' domain as its definition reads (`sobol_domain`'s reversals cancelled, here spelled
    /// out): the scrambled index's point, each dimension scrambled by its own seed.
    fn domain_by_definition(pixel: u32, sample: u32, seed: u32, domain: u32) -> [f32; 3] {
        let seed = pcg_hash(pixel ^ pcg_hash(domain ^ pcg_hash(seed ^ 0x50b0_1000)));
        let index = nested_uniform_scramble(sample, seed);
        std::array::from_fn(|d| to_unit(nested_uniform_scramble(sobol(index, d), pcg_hash(seed ^ (d as u32 + 1)))))
    }

    #[test]
    fn sobol_domains_are_the_scrambled_points_they_are_defined_as() {
        for (pixel, sample, seed) in [(0, 0, 0), (7, 1, 3), (123_456, 17, 9), (u32::MAX, 4095, 1 << 31)] {
            let mut rng = PathRng::new(pixel, sample, seed).pattern(SamplePattern::Sobol);
            for domain in 0..6 {
                let (light, [x, y]) = rng.next_light_sample();
                assert_eq!([x, y, light], domain_by_definition(pixel, sample, seed, domain), "domain {domain}");
            }
        }
    }

    /// The warm-up's n light numbers at a vertex put one in each interval [j / n, (j + 1) / n),
    /// the first's own included (a sampler's consecutive spans of pmf are then drawn in
    /// proportion, not by chance); and each one is uniform over random firsts (a histogram of
    /// 16 bins per k, against the binomial's spread), so every ray stays an unbiased draw.
    #[test]
    fn systematic_light_numbers_stratify_and_each_is_uniform() {
        for n in [1u32, 2, 3, 5, 16, 37, 64] {
            for i in 0..200u32 {
                let first = to_unit(pcg_hash(i ^ (n << 20)));
                let mut strata = vec![0u32; n as usize];
                for k in 0..n {
                    let u = systematic_light_number(first, k, n);
                    assert!((0.0..1.0).contains(&u), "n {n} k {k}: {u}");
                    strata[((u * n as f32) as usize).min(n as usize - 1)] += 1;
                }
                assert_eq!(systematic_light_number(first, 0, n), first);
                assert!(strata.iter().all(|&c| c == 1), "n {n}, first {first}: {strata:?}");
            }
        }
        const DRAWS: u32 = 32_000;
        for k in [1u32, 7, 15] {
            let mut bins = [0u32; 16];
            for i in 0..DRAWS {
                let u = systematic_light_number(to_unit(pcg_hash(i ^ 0x5757_0000)), k, 16);
                bins[(u * 16.0) as usize] += 1;
            }
            let expected = DRAWS as f64 / 16.0;
            let sigma = (expected * (1.0 - 1.0 / 16.0)).sqrt();
            for (b, &c) in bins.iter().enumerate() {
                assert!((c as f64 - expected).abs() < 5.0 * sigma, "k {k}, bin {b}: {c} of {DRAWS}");
            }
        }
    }
}
