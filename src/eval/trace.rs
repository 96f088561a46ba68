//! GPU pass times as a Chrome trace (JSON Trace Event Format; Perfetto and chrome://tracing open
//! it): the passes laid end to end on one track, in the order given (submission order).
//!
//! Timestamp queries give each pass's duration, not when it started, so the track shows the GPU's
//! busy time packed without gaps. Each pass is a complete ("X") event, `ts`/`dur` in microseconds
//! (kept exact to the nanosecond), `pid` 1, `tid` 1, category `gpu`, with `args.iteration`: an
//! iteration begins at each occurrence of the first pass's name (for the path tracer, `camera`,
//! once per sample). Two metadata ("M") events name the process and the track.

use std::path::Path;

use anyhow::{ensure, Context as _, Result};
use serde_json::{json, Value};

use crate::timing::PassTime;

/// The trace of `passes` as a JSON object `{"traceEvents": [...], "displayTimeUnit": "ms"}`.
/// Fails on a negative or non-finite time, naming the pass.
pub fn chrome_trace(passes: &[PassTime]) -> Result<Value> {
    let mut events = vec![
        json!({"name": "process_name", "ph": "M", "pid": 1, "tid": 1,
               "args": {"name": "shadowguide GPU"}}),
        json!({"name": "thread_name", "ph": "M", "pid": 1, "tid": 1,
               "args": {"name": "passes (submission order)"}}),
    ];
    let first = passes.first().map(|p| p.name.as_str());
    let mut start_ns: u64 = 0;
    let mut iteration: i64 = -1;
    for (i, p) in passes.iter().enumerate() {
        ensure!(p.ms.is_finite() && p.ms >= 0.0, "pass {i} ({}) has no valid time: {} ms", p.name, p.ms);
        if Some(p.name.as_str()) == first {
            iteration += 1;
        }
        let dur_ns = (p.ms * 1e6).round() as u64;
        events.push(json!({
            "name": p.name,
            "cat": "gpu",
            "ph": "X",
            "ts": start_ns as f64 / 1e3,
            "dur": dur_ns as f64 / 1e3,
            "pid": 1,
            "tid": 1,
            "args": {"iteration": iteration, "index": i},
        }));
        start_ns += dur_ns;
    }
    Ok(json!({"traceEvents": events, "displayTimeUnit": "ms"}))
}

/// Writes [`chrome_trace`] of `passes` to `path` (`.json`).
pub fn write_chrome_trace(path: &Path, passes: &[PassTime]) -> Result<()> {
    let text = serde_json::to_string(&chrome_trace(passes)?)?;
    std::fs::write(path, text).with_context(|| format!("writing {}", path.display()))
}
