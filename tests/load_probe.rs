//! `bench-loads` measures what it claims to: every access path's invocations read the words the
//! Rust twin of its loop reads (same sums), so a rate in the table is a rate of real loads.

mod common;

use shadowguide::render::load_probe::{expected_sum, probe_data, probe_loads, LOAD_PATHS};
use shadowguide::render::GpuOptions;
use shadowguide::vk::validation_layer_installed;

#[test]
fn every_access_path_loads_what_its_twin_loads() {
    drop(common::gpu()); // fails in CI without the validation layer
    let options = GpuOptions { validate: validation_layer_installed(), ..Default::default() };
    let (words, count, loads) = (1 << 14, 1000, 24);
    let (_, rates, sums) = probe_loads(&options, words, count, loads, 1).unwrap();
    let data = probe_data(words);
    assert_eq!(rates.len(), LOAD_PATHS.len());
    for ((shader, _), got) in LOAD_PATHS.iter().zip(&sums) {
        let want: Vec<u32> = (0..count).map(|i| expected_sum(shader, &data, i, loads)).collect();
        assert_eq!(got, &want, "{shader}: the probe's sums differ from its twin's");
    }
    // The paths differ: a probe whose variants all compiled to the same loop would sum alike.
    let sums_of = |name: &str| &sums[LOAD_PATHS.iter().position(|(s, _)| *s == name).unwrap()];
    assert_ne!(
        sums_of("load_probe"),
        sums_of("load_probe.uniform_index"),
        "the shared-index variant reads what the per-lane one does"
    );
    assert_ne!(sums_of("load_probe"), sums_of("load_probe.texel4"), "the 16-byte loads fold what one word holds");
    assert!(rates.iter().all(|r| r.loads_per_second > 0.0 && r.ms > 0.0));
}
