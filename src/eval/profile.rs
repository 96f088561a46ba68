//! GPU pass times summarised per pass name, and that summary as a markdown table.

use std::fmt::Write as _;

use crate::timing::PassTime;

/// The times of every pass of one name.
#[derive(Clone, Debug, PartialEq)]
pub struct PassSummary {
    pub name: String,
    pub count: usize,
    pub median_ms: f64,
    pub total_ms: f64,
    /// Percent of the time of all passes (0 when that is 0).
    pub share_percent: f64,
}

/// One summary per distinct pass name, in first-seen order. The median of an even count is the
/// mean of the middle two.
pub fn pass_summary(passes: &[PassTime]) -> Vec<PassSummary> {
    let mut names: Vec<&str> = Vec::new();
    let mut times: Vec<Vec<f64>> = Vec::new();
    for p in passes {
        match names.iter().position(|n| *n == p.name) {
            Some(i) => times[i].push(p.ms),
            None => {
                names.push(&p.name);
                times.push(vec![p.ms]);
            }
        }
    }
    let all: f64 = passes.iter().map(|p| p.ms).sum();
    names
        .into_iter()
        .zip(times)
        .map(|(name, mut ms)| {
            ms.sort_by(f64::total_cmp);
            let n = ms.len();
            let median_ms = if n % 2 == 1 { ms[n / 2] } else { (ms[n / 2 - 1] + ms[n / 2]) / 2.0 };
            let total_ms: f64 = ms.iter().sum();
            PassSummary {
                name: name.to_string(),
                count: n,
                median_ms,
                total_ms,
                share_percent: if all > 0.0 { 100.0 * total_ms / all } else { 0.0 },
            }
        })
        .collect()
}

/// [`pass_summary`] as a markdown table: pass, count, median ms, total ms, share %
/// (times to 3 decimals, shares to 1).
pub fn pass_table(passes: &[PassTime]) -> String {
    let mut out = String::from("| pass | count | median ms | total ms | share % |\n|---|---:|---:|---:|---:|\n");
    for s in pass_summary(passes) {
        let _ = writeln!(
            out,
            "| {} | {} | {:.3} | {:.3} | {:.1} |",
            s.name, s.count, s.median_ms, s.total_ms, s.share_percent
        );
    }
    out
}
