//! Butterworth low-pass, cascaded block means, linear detrend and the
//! sine-with-trend fit, each against a number it must reproduce.

use std::f64::consts::{FRAC_1_SQRT_2, PI, TAU};

use dfacs_noise::{
    cascaded_mean_taps, fill_standard_normal, fit_sinusoid, fit_sinusoid_with_quadratic_trend,
    remove_linear_trend, stream_rng, Butterworth3,
};

fn sine(n: usize, fs_hz: f64, freq_hz: f64, amplitude: f64, phase_rad: f64) -> Vec<f64> {
    (0..n)
        .map(|i| amplitude * (TAU * freq_hz * i as f64 / fs_hz + phase_rad).cos())
        .collect()
}

/// Amplitude of the `freq_hz` line of `x` filtered by `lp`, from a
/// least-squares fit after the start from rest has died out.
fn filtered_amplitude(lp: &Butterworth3, freq_hz: f64) -> f64 {
    let fs = lp.fs_hz();
    let y = lp.filter(&sine(30_000, fs, freq_hz, 1.0, 0.3));
    fit_sinusoid_with_quadratic_trend(&y[10_000..], fs, freq_hz)
        .unwrap()
        .amplitude
}

#[test]
fn butterworth3_is_half_power_at_its_corner() {
    let (fc, fs) = (2e-3, 1.0);
    let lp = Butterworth3::new(fc, fs).unwrap();
    let gain = lp.gain(fc);
    assert!((gain - FRAC_1_SQRT_2).abs() < 1e-15, "{gain}");
    let measured = filtered_amplitude(&lp, fc);
    println!(
        "|H(fc)| measured {measured:.15}, / (1/sqrt(2)) - 1 = {:.1e}",
        measured / FRAC_1_SQRT_2 - 1.0
    );
    assert!((measured / FRAC_1_SQRT_2 - 1.0).abs() < 1e-6, "{measured}");
}

#[test]
fn butterworth3_rolls_off_at_third_order_as_its_gain_says() {
    let (fc, fs) = (2e-3, 1.0);
    let lp = Butterworth3::new(fc, fs).unwrap();
    for f in [0.5 * fc, 2.0 * fc, 5.0 * fc, 10.0 * fc, 0.05] {
        let measured = filtered_amplitude(&lp, f);
        let gain = lp.gain(f);
        println!(
            "f/fc {:5.1}: measured {measured:.9e}, gain {gain:.9e}, ratio - 1 = {:.1e}",
            f / fc,
            measured / gain - 1.0
        );
        assert!(
            (measured / gain - 1.0).abs() < 1e-6,
            "{f}: {measured:e} vs {gain:e}"
        );
    }
    // Far above the corner |H| ~ (fc/f)^3, -18 dB per octave: the
    // log-slope between 10 and 20 fc is -3, a little steeper as the
    // bilinear map squeezes frequencies towards Nyquist (tan(pi f/fs) is
    // 0.5 % above pi f/fs at 40 mHz and 1 Hz: -3.017).
    let slope = (lp.gain(20.0 * fc) / lp.gain(10.0 * fc)).log2();
    println!("log2 slope 10..20 fc: {slope:.5}");
    assert!(slope < -3.0 && slope > -3.03, "{slope}");
    for f in [10.0 * fc, 0.05] {
        let ratio = lp.gain(f) / (fc / f).powi(3);
        assert!(ratio < 1.0 && ratio > 0.9, "{f}: {ratio}");
    }
    // The prewarped response is exactly 0 at Nyquist.
    assert!(lp.gain(0.5 * fs) < 1e-15);
}

#[test]
fn butterworth3_passes_dc_and_cuts_above_its_corner() {
    // Moved from dfacs-experiments' estimator-run with the filter.
    let fs = 1.0;
    let lp = Butterworth3::new(2e-3, fs).unwrap();
    let dc = lp.filter(&vec![2.0; 5000]);
    assert!((dc[4999] - 2.0).abs() < 1e-9);
    let f = 0.05;
    let x = sine(20_000, fs, f, 1.0, -0.5 * PI);
    let y = lp.filter(&x);
    // |H| = 1/sqrt(1 + (f/fc)^6) ~ (fc/f)^3 = 6.4e-5 (bilinear: a little less).
    let amplitude = fit_sinusoid_with_quadratic_trend(&y[10_000..], fs, f)
        .unwrap()
        .amplitude;
    let gain = lp.gain(f);
    assert!(
        (amplitude / gain - 1.0).abs() < 1e-6,
        "{amplitude:e} vs {gain:e}"
    );
    assert!(gain < 1e-4 && gain > 1e-5);
}

#[test]
fn butterworth3_settles_in_ten_time_constants_and_rejects_bad_corners() {
    let lp = Butterworth3::new(2e-3, 1.0).unwrap();
    // 10 / (2 pi 2 mHz) = 795.8 s.
    assert_eq!(lp.settle_samples(), 796);
    assert_eq!(
        Butterworth3::new(2e-3, 10.0).unwrap().settle_samples(),
        7958
    );
    assert!(Butterworth3::new(0.5, 1.0).is_err());
    assert!(Butterworth3::new(0.0, 1.0).is_err());
    assert!(Butterworth3::new(1e-3, f64::NAN).is_err());
}

/// `|sum_n h_n e^{-2 pi j f n / fs}|`.
fn fir_gain(taps: &[f64], freq_hz: f64, fs_hz: f64) -> f64 {
    let (re, im) = taps
        .iter()
        .enumerate()
        .fold((0.0, 0.0), |(re, im), (n, h)| {
            let (s, c) = (TAU * freq_hz * n as f64 / fs_hz).sin_cos();
            (re + h * c, im - h * s)
        });
    f64::hypot(re, im)
}

#[test]
fn cascaded_mean_taps_sum_to_one_and_null_every_block_rate() {
    let fs = 10.0;
    for (block, stages) in [(10, 3), (7, 3), (10, 1), (4, 2)] {
        let taps = cascaded_mean_taps(block, stages).unwrap();
        assert_eq!(taps.len(), stages * (block - 1) + 1);
        let sum: f64 = taps.iter().sum();
        assert!((sum - 1.0).abs() < 1e-15, "{block} x {stages}: sum {sum}");
        for (a, b) in taps.iter().zip(taps.iter().rev()) {
            assert!((a - b).abs() < 1e-16, "symmetric");
        }
        let block_rate = fs / block as f64;
        for m in 1..=3 {
            let g = fir_gain(&taps, m as f64 * block_rate, fs);
            assert!(g < 1e-14, "{block} x {stages}: |H({m} fs/B)| = {g:e}");
        }
        // Off the nulls the response is (sin(pi f B/fs) / (B sin(pi f/fs)))^stages.
        for f in [0.01, 0.3, 1.7] {
            let x = PI * f / fs;
            let expect = ((block as f64 * x).sin() / (block as f64 * x.sin()))
                .abs()
                .powi(stages as i32);
            let g = fir_gain(&taps, f, fs);
            assert!(
                (g - expect).abs() < 1e-13,
                "{block} x {stages} at {f}: {g} vs {expect}"
            );
        }
    }
    // E7's filter: three 1 s means at 10 Hz pass 10 mHz at -0.05 %.
    let taps = cascaded_mean_taps(10, 3).unwrap();
    let loss = 1.0 - fir_gain(&taps, 0.01, 10.0);
    println!("three 1 s means at 10 mHz: -{:.4} %", 100.0 * loss);
    assert!((loss - 5e-4).abs() < 0.2e-4, "{loss:e}");
    assert_eq!(cascaded_mean_taps(3, 0).unwrap(), vec![1.0]);
    assert!(cascaded_mean_taps(0, 3).is_err());
}

#[test]
fn remove_linear_trend_removes_a_line_and_keeps_a_sine() {
    let n = 10_000;
    let line: Vec<f64> = (0..n).map(|i| 3.0 - 2.5e-3 * i as f64).collect();
    let rest = remove_linear_trend(&line);
    let worst = rest.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    println!("exact line (|x| <= 22): largest residual {worst:e}");
    assert!(worst < 1e-12, "{worst:e}");

    // A sine on the line: the line goes, the sine stays (amplitude within
    // its own small projection onto a line over 123.7 periods).
    let (fs, f, amp) = (1.0, 0.01237, 2.0);
    let s = sine(n, fs, f, amp, 0.4);
    let x: Vec<f64> = s.iter().zip(&line).map(|(a, b)| a + b).collect();
    let d = remove_linear_trend(&x);
    let fit = fit_sinusoid(&d, fs, f, false).unwrap();
    println!(
        "sine after detrend: amplitude {} (true {amp})",
        fit.amplitude
    );
    assert!((fit.amplitude / amp - 1.0).abs() < 1e-3, "{fit:?}");
    // Linear: detrending the sum is detrending the sine alone.
    let ds = remove_linear_trend(&s);
    let diff = d
        .iter()
        .zip(&ds)
        .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
    assert!(diff < 1e-12, "{diff:e}");
    let mean = d.iter().sum::<f64>() / n as f64;
    assert!(mean.abs() < 1e-12);
    assert_eq!(remove_linear_trend(&[4.0]), vec![0.0]);
    assert!(remove_linear_trend(&[]).is_empty());
}

#[test]
fn sine_with_quadratic_trend_recovers_the_amplitude_a_plain_fit_misses() {
    // 2.3 periods of a 1e-4 Hz line at 1 Hz under a quadratic drift 50 times
    // its amplitude, plus white noise.
    let (fs, f, amp, phase) = (1.0, 1e-4, 1.0, 0.9);
    let n = 23_000;
    let half = (n as f64 - 1.0) / 2.0;
    let trend = [4.0, -30.0, 50.0];
    let mut x = vec![0.0; n];
    fill_standard_normal(&mut stream_rng(11, 0, "trend_fit"), &mut x);
    for (i, v) in x.iter_mut().enumerate() {
        let u = (i as f64 - half) / half;
        *v = 0.1 * *v
            + amp * (TAU * f * i as f64 / fs + phase).cos()
            + trend[0]
            + trend[1] * u
            + trend[2] * u * u;
    }
    let fit = fit_sinusoid_with_quadratic_trend(&x, fs, f).unwrap();
    println!("with trend: {fit:?}");
    // Noise 0.1 over 23000 samples: amplitude standard error about
    // 0.1 sqrt(2 / 23000) = 9e-4, more with the trend's covariance.
    assert!((fit.amplitude / amp - 1.0).abs() < 0.01, "{fit:?}");
    assert!((fit.phase_rad - phase).abs() < 0.01, "{fit:?}");
    for (c, t) in fit.trend.iter().zip(trend) {
        assert!((c - t).abs() < 0.05, "{fit:?}");
    }
    let plain = fit_sinusoid(&x, fs, f, true).unwrap();
    println!("offset only: amplitude {}", plain.amplitude);
    assert!((plain.amplitude / amp - 1.0).abs() > 0.1, "{plain:?}");

    // Without noise: to rounding.
    let exact: Vec<f64> = (0..n)
        .map(|i| {
            let u = (i as f64 - half) / half;
            amp * (TAU * f * i as f64 / fs + phase).cos() + 2.0 * u * u
        })
        .collect();
    let fit = fit_sinusoid_with_quadratic_trend(&exact, fs, f).unwrap();
    assert!((fit.amplitude - amp).abs() < 1e-9, "{fit:?}");
    assert!(fit_sinusoid_with_quadratic_trend(&exact[..4], fs, f).is_err());
    assert!(fit_sinusoid_with_quadratic_trend(&exact, fs, 0.5).is_err());
}
