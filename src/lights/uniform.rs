//! Every light with the same probability.

use super::sampler::{LightSampler, ShadingPoint};

pub struct UniformSampler {
    count: u32,
}

impl UniformSampler {
    pub fn new(count: u32) -> Self {
        Self { count }
    }
}

impl LightSampler for UniformSampler {
    fn sample(&self, _ctx: &ShadingPoint, u: f32) -> Option<(u32, f32)> {
        if self.count == 0 {
            return None;
        }
        let i = ((u * self.count as f32) as u32).min(self.count - 1);
        Some((i, 1.0 / self.count as f32))
    }

    fn pmf(&self, _ctx: &ShadingPoint, light: u32) -> f32 {
        if light < self.count {
            1.0 / self.count as f32
        } else {
            0.0
        }
    }

    fn light_count(&self) -> u32 {
        self.count
    }
}
