//! The Rust twin of `glsl/include/common.glsl`'s random numbers: PCG hash seeding and a PCG
//! stream, so CPU and GPU draw the same numbers for the same (pixel, sample, seed).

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
