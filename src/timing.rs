//! GPU time per pass: what the profiler measures and the reports print. Plain data below `vk`,
//! `render` and `eval`.

/// GPU time of one pass of one submission.
#[derive(Clone, Debug)]
pub struct PassTime {
    pub name: String,
    pub ms: f64,
}
