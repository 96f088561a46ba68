//! Lights in proportion to their emitted power, through an alias table (Vose): O(1) sampling and
//! O(1) pmf on the GPU as on the CPU.

use super::sampler::{LightSampler, ShadingPoint};
use crate::layout::GpuAliasEntry;

pub struct PowerSampler {
    pub table: Vec<GpuAliasEntry>,
}

impl PowerSampler {
    /// From the power of each light; all zero (or non-finite) falls back to uniform.
    pub fn new(powers: &[f32]) -> Self {
        let n = powers.len();
        let clean: Vec<f64> = powers.iter().map(|&p| if p.is_finite() && p > 0.0 { p as f64 } else { 0.0 }).collect();
        let total: f64 = clean.iter().sum();
        let pmf: Vec<f64> =
            if total > 0.0 { clean.iter().map(|p| p / total).collect() } else { vec![1.0 / n as f64; n] };
        let mut table: Vec<GpuAliasEntry> = pmf
            .iter()
            .enumerate()
            .map(|(i, &p)| GpuAliasEntry { prob: 1.0, alias: i as u32, pmf: p as f32, _pad: 0 })
            .collect();
        let mut scaled: Vec<f64> = pmf.iter().map(|p| p * n as f64).collect();
        let (mut small, mut large): (Vec<usize>, Vec<usize>) = (0..n).partition(|&i| scaled[i] < 1.0);
        while let (Some(s), Some(&l)) = (small.pop(), large.last()) {
            table[s].prob = scaled[s] as f32;
            table[s].alias = l as u32;
            scaled[l] -= 1.0 - scaled[s];
            if scaled[l] < 1.0 {
                large.pop();
                small.push(l);
            }
        }
        // What remains has probability one up to rounding.
        for i in small.into_iter().chain(large) {
            table[i].prob = 1.0;
            table[i].alias = i as u32;
        }
        Self { table }
    }
}

impl LightSampler for PowerSampler {
    fn sample(&self, _ctx: &ShadingPoint, u: f32) -> Option<(u32, f32)> {
        let n = self.table.len() as u32;
        if n == 0 {
            return None;
        }
        let scaled = u * n as f32;
        let i = (scaled as u32).min(n - 1);
        let up = scaled - i as f32;
        let e = &self.table[i as usize];
        let light = if up < e.prob { i } else { e.alias };
        Some((light, self.table[light as usize].pmf))
    }

    fn pmf(&self, _ctx: &ShadingPoint, light: u32) -> f32 {
        self.table.get(light as usize).map_or(0.0, |e| e.pmf)
    }

    fn light_count(&self) -> u32 {
        self.table.len() as u32
    }
}
