//! Welch against scipy.signal.welch on a committed input.
//!
//! `tests/golden/welch_golden.json` was written by
//! `tests/golden/make_welch_golden.py` (numpy default_rng(1) noise plus a
//! sine and a ramp, 4096 samples at 10 Hz; Hann, nperseg 512, noverlap 256
//! and 384, detrend constant / linear / none, average mean / median).

use dfacs_noise::{Average, Detrend, Welch, WelchConfig, Window};
use serde::Deserialize;

#[derive(Deserialize)]
struct Golden {
    fs_hz: f64,
    window: String,
    input: Vec<f64>,
    cases: Vec<Case>,
}

#[derive(Deserialize)]
struct Case {
    nperseg: usize,
    noverlap: usize,
    detrend: String,
    average: String,
    freq_hz: Vec<f64>,
    psd: Vec<f64>,
}

#[test]
fn welch_matches_scipy() {
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/golden/welch_golden.json"
    ))
    .unwrap();
    let g: Golden = serde_json::from_str(&text).unwrap();
    assert_eq!(g.window, "hann");
    assert_eq!(g.cases.len(), 12);
    for c in &g.cases {
        let detrend = match c.detrend.as_str() {
            "constant" => Detrend::Mean,
            "linear" => Detrend::Linear,
            "none" => Detrend::None,
            other => panic!("unknown detrend {other}"),
        };
        let average = match c.average.as_str() {
            "mean" => Average::Mean,
            "median" => Average::Median,
            other => panic!("unknown average {other}"),
        };
        let cfg = WelchConfig {
            window: Window::Hann,
            segment_len: c.nperseg,
            overlap_len: c.noverlap,
            detrend,
            average,
        };
        let s = Welch::new(cfg, g.fs_hz)
            .unwrap()
            .estimate(&g.input)
            .unwrap();
        assert_eq!(s.psd.len(), c.psd.len());
        // Both sides are double-precision FFTs of 512 points (~1e-15
        // relative per bin); 1e-10 leaves room for summation order only.
        let worst = s
            .psd
            .iter()
            .zip(&c.psd)
            .map(|(a, b)| ((a - b) / b).abs())
            .fold(0.0, f64::max);
        let worst_f = s
            .freq_hz
            .iter()
            .zip(&c.freq_hz)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        println!(
            "nperseg {} noverlap {} detrend {} average {}: max relative difference {worst:.2e}",
            c.nperseg, c.noverlap, c.detrend, c.average
        );
        assert!(
            worst < 1e-10,
            "{} {} {} {}: {worst:e}",
            c.nperseg,
            c.noverlap,
            c.detrend,
            c.average
        );
        assert!(worst_f < 1e-12);
    }
}
