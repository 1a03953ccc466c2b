//! Streaming Welch against the batch estimate, and the lock-in's
//! amplitude and statistical error.

use std::f64::consts::TAU;

use dfacs_noise::{
    fill_standard_normal, stream_rng, Average, CornerNoise, Detrend, LockIn, StreamingWelch, Welch,
    WelchConfig, Window,
};

/// `channels` series of `n` samples: red (a = 1) and white noise.
fn series(channels: usize, n: usize, fs: f64) -> Vec<Vec<f64>> {
    (0..channels)
        .map(|c| {
            let mut x = vec![0.0; n];
            if c % 2 == 0 {
                let mut src = CornerNoise::new(1.0, 0.05 * fs, 1.0, fs, 1e-3 * fs).unwrap();
                src.fill(&mut stream_rng(3, c as u64, "streaming"), &mut x);
            } else {
                fill_standard_normal(&mut stream_rng(3, c as u64, "streaming"), &mut x);
                x.iter_mut().for_each(|v| *v = 1e-3 * *v + 5.0);
            }
            x
        })
        .collect()
}

#[test]
fn streaming_welch_equals_the_batch_estimate_bit_for_bit() {
    let fs = 10.0;
    let configs = [
        WelchConfig::new(Window::Hann, 256),
        WelchConfig {
            overlap_len: 0,
            detrend: Detrend::Linear,
            ..WelchConfig::new(Window::BlackmanHarris92, 255)
        },
        WelchConfig {
            overlap_len: 100,
            detrend: Detrend::None,
            ..WelchConfig::new(Window::Hann, 128)
        },
    ];
    let x = series(3, 5000, fs);
    for config in configs {
        let welch = Welch::new(config, fs).unwrap();
        let mut stream = StreamingWelch::new(config, fs, x.len()).unwrap();
        assert!(stream.spectrum(0).is_none());
        let mut frame = vec![0.0; x.len()];
        for n in 0..x[0].len() {
            frame.iter_mut().zip(&x).for_each(|(f, s)| *f = s[n]);
            stream.push(&frame);
            let seen = n + 1;
            // At every segment boundary and a few samples after one.
            let checkpoint = seen >= config.segment_len
                && (seen - config.segment_len) % welch.shift() < 2
                && seen % 7 < 3;
            if checkpoint || seen == x[0].len() {
                for (c, s) in x.iter().enumerate() {
                    let batch = welch.estimate(&s[..seen]).unwrap();
                    assert_eq!(stream.segments(), batch.segments);
                    assert_eq!(
                        stream.spectrum(c).unwrap(),
                        batch,
                        "{config:?}: {seen}, {c}"
                    );
                }
            }
        }
        println!(
            "{config:?}: {} segments, bit-identical to Welch::estimate",
            stream.segments()
        );
        // The per-segment sum a sink used to form (one `estimate` per
        // segment, summed, divided by the count) is the same numbers too.
        let k = stream.segments();
        for (c, s) in x.iter().enumerate() {
            let mut sum = vec![0.0; config.segment_len / 2 + 1];
            for j in 0..k {
                let start = j * welch.shift();
                let one = welch
                    .estimate(&s[start..start + config.segment_len])
                    .unwrap();
                sum.iter_mut().zip(&one.psd).for_each(|(a, p)| *a += p);
            }
            let old: Vec<f64> = sum.iter().map(|a| a / k as f64).collect();
            assert_eq!(stream.psd(c), old);
        }
    }
}

#[test]
fn streaming_welch_push_with_is_push_and_median_is_refused() {
    let fs = 1.0;
    let config = WelchConfig::new(Window::Hann, 64);
    let x = series(2, 500, fs);
    let mut a = StreamingWelch::new(config, fs, 2).unwrap();
    let mut b = StreamingWelch::new(config, fs, 2).unwrap();
    for (n, (&u, &v)) in x[0].iter().zip(&x[1]).enumerate() {
        a.push(&[u, v]);
        b.push_with(|c| x[c][n]);
    }
    assert_eq!(a.samples(), 500);
    assert_eq!(a.segments(), (500 - 64) / 32 + 1);
    assert_eq!(a.psd(1), b.psd(1));
    assert_eq!(a.psd(0), b.psd(0));
    let median = WelchConfig {
        average: Average::Median,
        ..config
    };
    assert!(StreamingWelch::new(median, fs, 1).is_err());
    assert_eq!(
        StreamingWelch::new(config, fs, 1).unwrap().psd(0),
        vec![0.0; 33]
    );
}

#[test]
fn lock_in_recovers_a_sine_in_white_noise_within_its_error() {
    // Amplitude 0.1 at 12.3 mHz in unit white noise, 1e5 samples at 10 Hz:
    // standard error sigma sqrt(2 / N) = 4.47e-3.
    let (fs, f, amp, n) = (10.0, 0.0123, 0.1, 100_000);
    let sigma_a = (2.0 / n as f64).sqrt();
    let runs = 64;
    let mut errors = Vec::with_capacity(runs);
    let mut x = vec![0.0; n];
    for seed in 0..runs {
        fill_standard_normal(&mut stream_rng(seed as u64, 0, "lock_in"), &mut x);
        let phase = 0.1 * seed as f64;
        let mut lock = LockIn::new(1, &[vec![f]]).unwrap();
        for (i, v) in x.iter().enumerate() {
            let t = i as f64 / fs;
            lock.push(t, &[v + amp * (TAU * f * t + phase).cos()]);
        }
        assert_eq!(lock.samples(), n);
        let e = lock.amplitude(0, 0, 0) - amp;
        assert!(
            e.abs() < 4.5 * sigma_a,
            "seed {seed}: error {e:e} vs {sigma_a:e}"
        );
        errors.push(e);
    }
    let mean = errors.iter().sum::<f64>() / runs as f64;
    let sd = (errors.iter().map(|e| (e - mean).powi(2)).sum::<f64>() / (runs - 1) as f64).sqrt();
    println!(
        "lock-in, {runs} runs: mean error {mean:.2e}, scatter {sd:.3e}, \
         predicted sigma sqrt(2/N) = {sigma_a:.3e}"
    );
    // The mean within 4 standard errors of 0; the scatter's own relative
    // error is 1/sqrt(2 (runs - 1)) = 9 %: 30 % is over 3 sigma.
    assert!(
        mean.abs() < 4.0 * sigma_a / (runs as f64).sqrt(),
        "{mean:e}"
    );
    assert!((sd / sigma_a - 1.0).abs() < 0.3, "{sd:e} vs {sigma_a:e}");
}

#[test]
fn lock_in_groups_are_independent_lock_ins() {
    // Two channels in each of three groups; groups 0 and 1 share their line
    // frequencies (one sin_cos per step and line), group 2 has its own.
    let freqs = vec![vec![0.01, 0.02], vec![0.01, 0.02], vec![0.011, 0.02]];
    let fs = 10.0;
    let mut many = LockIn::new(2, &freqs).unwrap();
    let mut single: Vec<LockIn> = (0..6)
        .map(|k| LockIn::new(1, &[freqs[k % 3].clone()]).unwrap())
        .collect();
    let x = series(6, 3000, fs);
    let frames: Vec<Vec<f64>> = (0..3000)
        .map(|i| x.iter().map(|s| s[i]).collect())
        .collect();
    for (i, frame) in frames.iter().enumerate() {
        let t = (i + 17) as f64 / fs;
        many.push_with(t, |c, g| frame[c * 3 + g]);
        for (s, &y) in single.iter_mut().zip(frame) {
            s.push(t, &[y]);
        }
    }
    for c in 0..2 {
        for g in 0..3 {
            for l in 0..2 {
                assert_eq!(
                    many.amplitude(c, g, l),
                    single[c * 3 + g].amplitude(0, 0, l),
                    "channel {c}, group {g}, line {l}"
                );
            }
        }
    }
    assert!(LockIn::new(1, &[vec![0.01], vec![0.01, 0.02]]).is_err());
    assert!(LockIn::new(1, &[vec![f64::NAN]]).is_err());
    assert_eq!(
        LockIn::new(1, &[vec![0.01]]).unwrap().amplitude(0, 0, 0),
        0.0
    );
}
