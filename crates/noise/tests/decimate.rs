//! The anti-alias decimator: its response meets the band guarantees for
//! every factor shape (single stage, cascade, large prime), a sine keeps its
//! amplitude and phase exactly (delay compensated), a sine above the output
//! Nyquist frequency is gone, and the spectrum of decimated blue noise is the
//! full-rate spectrum in the passband, where plain sample dropping folds the
//! high-frequency power in.

use std::f64::consts::TAU;

use dfacs_noise::decimate::{
    PASSBAND_FRACTION, PASSBAND_RIPPLE_DB, STOPBAND_ATTENUATION_DB, STOPBAND_FRACTION,
};
use dfacs_noise::{fill_standard_normal, stream_rng, Decimator, Welch, WelchConfig, Window};

const FACTORS: [u64; 9] = [2, 3, 5, 10, 16, 20, 100, 77, 97];

#[test]
fn response_is_flat_in_the_passband_and_80_db_down_above_the_output_nyquist() {
    for factor in FACTORS {
        let d = Decimator::new(factor, 1).unwrap();
        let f_out = 1.0 / factor as f64;
        let n = 4000;
        let mut worst_pass_db: f64 = 0.0;
        for i in 0..=n {
            let f = PASSBAND_FRACTION * f_out * i as f64 / n as f64;
            worst_pass_db = worst_pass_db.max((20.0 * d.gain(f).log10()).abs());
        }
        assert!(
            worst_pass_db <= PASSBAND_RIPPLE_DB,
            "x{factor}: passband deviation {worst_pass_db} dB"
        );
        // The stopband, from the output Nyquist frequency to the input one,
        // at a step well below the narrowest lobe of the longest stage.
        let longest = d.stages().iter().map(|s| s.1).max().unwrap() as f64;
        let step = (0.25 / longest).min(1e-4);
        let (lo, hi) = (STOPBAND_FRACTION * f_out, 0.5);
        let points = ((hi - lo) / step).ceil() as usize;
        let mut worst_stop_db = f64::NEG_INFINITY;
        for i in 0..=points {
            let f = lo + (hi - lo) * i as f64 / points as f64;
            worst_stop_db = worst_stop_db.max(20.0 * d.gain(f).log10());
        }
        assert!(
            worst_stop_db <= -STOPBAND_ATTENUATION_DB,
            "x{factor} {:?}: stopband peak {worst_stop_db} dB",
            d.stages()
        );
    }
}

#[test]
fn a_passband_sine_keeps_amplitude_and_phase_at_the_output_times() {
    for factor in [10, 100, 77] {
        let f_out = 1.0 / factor as f64;
        // Three channels: DC, a low line and one at the passband edge.
        let freqs = [0.0, 0.05 * f_out, PASSBAND_FRACTION * f_out];
        let mut d = Decimator::new(factor, freqs.len()).unwrap();
        let gains = freqs.map(|f| d.gain(f));
        let settle = 2 * d.delay_samples() + 1;
        let n_in = settle + 200 * factor;
        let mut q = 0u64;
        let mut worst: f64 = 0.0;
        let mut frame = vec![0.0; freqs.len()];
        for n in 0..n_in {
            for (x, f) in frame.iter_mut().zip(freqs) {
                *x = (TAU * f * n as f64 + 0.3).cos();
            }
            if let Some(y) = d.push(&frame) {
                let t = (q * factor) as f64;
                if q * factor >= settle {
                    for ((v, f), g) in y.iter().zip(freqs).zip(gains) {
                        let expected = g * (TAU * f * t + 0.3).cos();
                        worst = worst.max((v - expected).abs());
                    }
                }
                q += 1;
            }
        }
        assert!(q >= 200, "x{factor}: only {q} outputs");
        assert!(worst < 1e-12, "x{factor}: worst deviation {worst}");
    }
}

#[test]
fn a_sine_above_the_output_nyquist_frequency_is_removed() {
    let factor = 10;
    let f = 0.6 / factor as f64; // aliases to 0.4 f_out without a filter
    let mut d = Decimator::new(factor, 1).unwrap();
    let settle = 2 * d.delay_samples();
    let mut peak: f64 = 0.0;
    let mut q = 0u64;
    for n in 0..settle + 5000 {
        if let Some(y) = d.push(&[(TAU * f * n as f64).sin()]) {
            if q * factor >= settle {
                peak = peak.max(y[0].abs());
            }
            q += 1;
        }
    }
    assert!(peak < 10f64.powf(-STOPBAND_ATTENUATION_DB / 20.0), "{peak}");
}

#[test]
fn factor_one_passes_samples_through() {
    let mut d = Decimator::new(1, 2).unwrap();
    assert_eq!(d.delay_samples(), 0);
    assert!(d.stages().is_empty());
    for k in 0..10 {
        let x = [k as f64, -0.5 * k as f64];
        assert_eq!(d.push(&x).unwrap(), &x);
    }
    assert!(Decimator::new(0, 1).is_err());
    assert!(Decimator::new(10, 0).is_err());
}

/// Blue noise (differenced white, PSD 4 sin^2(pi f) times white): most of
/// its power is above any low output rate, so dropping samples folds it into
/// the band; the decimator keeps the full-rate PSD there.
#[test]
fn decimated_blue_noise_has_the_full_rate_spectrum_in_the_passband() {
    let factor = 10;
    let n = 1 << 21;
    let mut w = vec![0.0; n + 1];
    fill_standard_normal(&mut stream_rng(11, 0, "blue"), &mut w);
    let x: Vec<f64> = w.windows(2).map(|p| p[1] - p[0]).collect();

    let mut d = Decimator::new(factor, 1).unwrap();
    let filtered: Vec<f64> = x
        .iter()
        .filter_map(|&v| d.push(&[v]).map(|y| y[0]))
        .collect();
    let dropped: Vec<f64> = x.iter().step_by(factor as usize).copied().collect();

    let seg = 1 << 10;
    let fs_out = 1.0 / factor as f64;
    let welch = Welch::new(WelchConfig::new(Window::Hann, seg), fs_out).unwrap();
    let skip = (2 * d.delay_samples() / factor) as usize;
    let s_filtered = welch.estimate(&filtered[skip..]).unwrap();
    let s_dropped = welch.estimate(&dropped[skip..]).unwrap();
    // Full-rate PSD, one-sided, unit sample rate: 2 * 4 sin^2(pi f).
    let exact = |f: f64| 8.0 * (std::f64::consts::PI * f).sin().powi(2);
    let band: Vec<usize> = (0..s_filtered.freq_hz.len())
        .filter(|&i| {
            let f = s_filtered.freq_hz[i];
            f >= 0.05 * fs_out && f <= PASSBAND_FRACTION * fs_out
        })
        .collect();
    let mean_ratio = |psd: &[f64]| {
        band.iter()
            .map(|&i| psd[i] / exact(s_filtered.freq_hz[i]))
            .sum::<f64>()
            / band.len() as f64
    };
    let r_filtered = mean_ratio(&s_filtered.psd);
    let r_dropped = mean_ratio(&s_dropped.psd);
    // ~200 averages per bin, ~60 bins: the mean is good to a few 1e-3.
    assert!(
        (r_filtered - 1.0).abs() < 0.03,
        "decimated/full-rate {r_filtered}"
    );
    assert!(
        r_dropped > 5.0,
        "dropping samples folds the noise in: {r_dropped}"
    );
}
