//! Noise sources: exact discrete PSD against the target, stationary start,
//! covariance solve, parameter errors.

use dfacs_noise::{stream_rng, CornerNoise, NoiseError, Slope};

const SHAPES: [f64; 4] = [0.0, 0.5, 1.0, 2.0];

/// Max |dB| error of the exact PSD against the nominal target on a dense
/// log grid from 10 f_low to 0.4 x Nyquist.
fn max_db_error(n: &CornerNoise) -> f64 {
    let (lo, hi) = ((10.0 * n.f_low_hz()).ln(), (0.2 * n.fs_hz()).ln());
    (0..=4000)
        .map(|k| (lo + (hi - lo) * k as f64 / 4000.0).exp())
        .map(|f| (10.0 * (n.psd(f) / n.target_psd(f)).log10()).abs())
        .fold(0.0, f64::max)
}

#[test]
fn exact_psd_tracks_target_within_half_db() {
    // Paper-like corners and rates, plus a wide f_low range and a corner
    // close to the 0.1 x Nyquist limit of the documented accuracy.
    let cases = [
        (10.0, 1e-3, 1e-5),
        (1.0, 1e-3, 1e-5),
        (4.0, 1.5e-3, 1e-7),
        (10.0, 0.5, 1e-3),
        (1.0, 0.05, 1e-4),
    ];
    for &(fs, fc, fl) in &cases {
        for a in SHAPES {
            let n = CornerNoise::new(2.0, fc, a, fs, fl).unwrap();
            let e = max_db_error(&n);
            println!(
                "fs {fs} Hz corner {fc} Hz f_low {fl} Hz a {a}: order {}, max error {e:.4} dB",
                n.filter().order()
            );
            assert!(e < 0.5, "a {a} fs {fs}: {e} dB");
        }
    }
}

#[test]
fn sqrt_ladder_fit_is_close_to_the_flattened_target() {
    // The ladder fit itself (not the flattening) reaches ~0.01 dB over
    // the whole band including below f_low.
    for &(fs, fc, fl) in &[(10.0, 1e-3, 1e-5), (1.0, 1e-3, 1e-6)] {
        let n = CornerNoise::new(1.0, fc, 0.5, fs, fl).unwrap();
        let (lo, hi) = ((0.1 * fl).ln(), (0.2 * fs).ln());
        let worst = (0..=3000)
            .map(|k| (lo + (hi - lo) * k as f64 / 3000.0).exp())
            .map(|f| (10.0 * (n.psd(f) / n.flattened_target_psd(f)).log10()).abs())
            .fold(0.0, f64::max);
        println!(
            "a=1/2 ladder fs {fs} fl {fl}: order {}, max fit error {worst:.4} dB",
            n.filter().order()
        );
        assert!(worst < 0.03, "{worst}");
    }
}

/// Doubling algorithm P <- P + A P A^T, A <- A^2 (independent check).
fn doubling(n: &CornerNoise) -> nalgebra::DMatrix<f64> {
    let f = n.filter();
    let mut a = f.a.clone();
    let mut p = &f.b * f.b.transpose();
    for _ in 0..200 {
        let next = &p + &a * &p * a.transpose();
        a = &a * &a;
        let done = (&next - &p).abs().max() <= 1e-15 * next.abs().max();
        p = next;
        if done {
            break;
        }
    }
    p
}

#[test]
fn stationary_covariance_solves_lyapunov_and_matches_doubling() {
    for a in SHAPES {
        for &fl in &[1e-4, 1e-8] {
            let n = CornerNoise::new(1.0, 1e-3, a, 10.0, fl).unwrap();
            let f = n.filter();
            let p = n.stationary_covariance();
            let res = &f.a * p * f.a.transpose() + &f.b * f.b.transpose() - p;
            let scale = p.abs().max().max(1.0);
            // Residual at rounding level of the largest entry.
            assert!(
                res.abs().max() <= 1e3 * f64::EPSILON * scale,
                "a {a} fl {fl}"
            );
            if fl >= 1e-4 {
                // Doubling converges in ~log2(1/leak) steps for moderate
                // leaks; its own rounding grows with the condition, so
                // 1e-9 relative.
                let d = doubling(&n);
                assert!((&d - p).abs().max() <= 1e-9 * scale, "a {a}");
            }
        }
    }
}

#[test]
fn stationary_variance_equals_integral_of_exact_psd() {
    // Variance = int_0^{fs/2} psd df. Integrated in log f with the
    // trapezoid rule on 20000 points from 1e-4 f_low (below that the
    // flattened PSD contributes < 1e-4 of the total).
    for a in SHAPES {
        let n = CornerNoise::new(1.0, 1e-2, a, 1.0, 1e-4).unwrap();
        let (lo, hi) = ((1e-8f64).ln(), (0.5f64).ln());
        let m = 20_000;
        let mut integral = 1e-8 * n.psd(1e-8);
        let mut prev = None;
        for k in 0..=m {
            let lf = lo + (hi - lo) * k as f64 / m as f64;
            let g = n.psd(lf.exp()) * lf.exp();
            if let Some(p) = prev {
                integral += 0.5 * (p + g) * (hi - lo) / m as f64;
            }
            prev = Some(g);
        }
        let v = n.stationary_variance();
        assert!(
            (integral / v - 1.0).abs() < 1e-3,
            "a {a}: {integral} vs {v}"
        );
    }
}

#[test]
fn first_sample_has_the_stationary_variance() {
    // R independent realisations: sum x0^2 / var ~ chi2(R). With R = 4000
    // the 99.9 % two-sided band is about R +/- 3.3 sqrt(2 R) = R (1 +/- 0.074);
    // we allow +/- 0.08. Checked for the first sample and for sample 2000
    // (stationarity, not only the initial draw), including red noise whose
    // stationary variance is ~1e12 (f_low = 1e-8 Hz).
    let r = 4000;
    for a in SHAPES {
        for &fl in &[1e-5, 1e-8] {
            let proto = CornerNoise::new(1.0, 1e-3, a, 10.0, fl).unwrap();
            let var = proto.stationary_variance();
            let (mut s0, mut s1) = (0.0, 0.0);
            let mut buf = vec![0.0; 2001];
            for i in 0..r {
                let mut n = proto.clone();
                n.fill(&mut stream_rng(11, i, "stationary"), &mut buf);
                s0 += buf[0] * buf[0];
                s1 += buf[2000] * buf[2000];
            }
            for s in [s0, s1] {
                let ratio = s / (r as f64 * var);
                assert!(
                    (ratio - 1.0).abs() < 0.08,
                    "a {a} f_low {fl}: ratio {ratio} (var {var:e})"
                );
            }
        }
    }
}

#[test]
fn next_and_fill_give_the_same_sequence() {
    let proto = CornerNoise::new(1.0, 1e-2, 0.5, 1.0, 1e-4).unwrap();
    let mut a = proto.clone();
    let mut b = proto.clone();
    let mut ra = stream_rng(1, 0, "x");
    let mut rb = stream_rng(1, 0, "x");
    let mut block = vec![0.0; 100];
    b.fill(&mut rb, &mut block[..37]);
    b.fill(&mut rb, &mut block[37..]);
    for v in &block {
        assert_eq!(a.next(&mut ra), *v);
    }
}

#[test]
fn bad_parameters_are_typed_errors() {
    assert!(matches!(
        CornerNoise::new(f64::NAN, 1e-3, 1.0, 10.0, 1e-5),
        Err(NoiseError::NonFinite { name: "floor", .. })
    ));
    assert!(matches!(
        CornerNoise::new(-1.0, 1e-3, 1.0, 10.0, 1e-5),
        Err(NoiseError::NonPositive { name: "floor", .. })
    ));
    assert!(matches!(
        CornerNoise::new(1.0, 6.0, 1.0, 10.0, 1e-5),
        Err(NoiseError::AboveNyquist {
            name: "corner_hz",
            ..
        })
    ));
    assert!(
        matches!(CornerNoise::new(1.0, 1e-3, 1.5, 10.0, 1e-5), Err(NoiseError::UnsupportedSlope { value }) if value == 1.5)
    );
    assert!(matches!(
        CornerNoise::new(1.0, 1e-3, 1.0, 10.0, 1e-2),
        Err(NoiseError::LowLimitAboveCorner { .. })
    ));
    assert!(matches!(
        CornerNoise::new(1.0, 1e-3, 1.0, 0.0, 1e-5),
        Err(NoiseError::NonPositive { name: "fs_hz", .. })
    ));
    let msg = CornerNoise::new(1.0, 6.0, 1.0, 10.0, 1e-5)
        .unwrap_err()
        .to_string();
    assert_eq!(
        msg,
        "corner_hz = 6 Hz: expected below the Nyquist frequency 5 Hz"
    );
    assert_eq!(Slope::from_exponent(2.0).unwrap(), Slope::InvF2);
    assert!(CornerNoise::white(1.0, 10.0).is_ok());
}

#[test]
fn realised_psd_is_the_warped_design_for_any_corner() {
    // The design identity of the discretisation: with u = 4 sin^2(w/2) and
    // q = (2 pi f / fs)^2, the realised PSD is floor^2 (1 + (q_c / (u +
    // q_l))^a) exactly for a = 1, 2 (rounding, < 1e-9 dB) and to the ladder
    // fit (< 0.01 dB) for a = 1/2, from 0.1 f_low to Nyquist, for corners
    // up to 0.45 fs and f_low / corner from 0.1 to 1e-6.
    let fs = 1.0;
    for &fc in &[1e-5, 1e-2, 0.3] {
        for &ratio in &[0.1, 1e-3, 1e-6] {
            let fl = fc * ratio;
            for a in [0.5, 1.0, 2.0] {
                let n = CornerNoise::new(1.0, fc, a, fs, fl).unwrap();
                let qc = (std::f64::consts::TAU * fc / fs).powi(2);
                let ql = (std::f64::consts::TAU * fl / fs).powi(2);
                let (lo, hi) = ((0.1 * fl).ln(), (0.4999f64 * fs).ln());
                let worst = (0..=1500)
                    .map(|k| (lo + (hi - lo) * k as f64 / 1500.0).exp())
                    .map(|f| {
                        let u = 4.0 * (std::f64::consts::PI * f / fs).sin().powi(2);
                        let design = 1.0 + (qc / (u + ql)).powf(a);
                        (10.0 * (n.psd(f) / design).log10()).abs()
                    })
                    .fold(0.0, f64::max);
                let tol = if a == 0.5 { 0.01 } else { 1e-9 };
                assert!(worst < tol, "fc {fc} f_low/fc {ratio} a {a}: {worst} dB");
            }
        }
    }
}

#[test]
fn lane_filtering_is_bit_for_bit_each_source_on_its_own() {
    // 19 lanes: two chunks of eight and three lanes on their own.
    let lanes = 19;
    let steps = 300;
    let sources = [
        CornerNoise::white(2.0, 10.0).unwrap(),
        CornerNoise::new(1.0, 1e-3, 0.5, 10.0, 1e-5).unwrap(),
        CornerNoise::new(1.0, 1e-3, 1.0, 10.0, 1e-5).unwrap(),
        CornerNoise::new(1.0, 1e-3, 2.0, 10.0, 1e-5).unwrap(),
    ];
    for template in sources {
        let order = template.state().len();
        let mut singles: Vec<CornerNoise> = (0..lanes)
            .map(|l| {
                let mut s = template.clone();
                s.start_stationary(&mut stream_rng(1, l as u64, "lanes"));
                s
            })
            .collect();
        let mut states = vec![0.0; order * lanes];
        for (l, s) in singles.iter().enumerate() {
            for (i, &v) in s.state().iter().enumerate() {
                states[i * lanes + l] = v;
            }
        }
        let white: Vec<Vec<f64>> = (0..lanes)
            .map(|l| {
                let mut w = vec![0.0; steps];
                stream_rng(2, l as u64, "lanes").fill_normal(&mut w);
                w
            })
            .collect();
        let mut block = vec![0.0; steps * lanes];
        for (l, w) in white.iter().enumerate() {
            for (k, &v) in w.iter().enumerate() {
                block[k * lanes + l] = v;
            }
        }
        template.filter_lanes(&mut states, lanes, &mut block);
        for (l, s) in singles.iter_mut().enumerate() {
            let mut w = white[l].clone();
            s.filter_in_place(&mut w);
            for (k, &v) in w.iter().enumerate() {
                assert_eq!(
                    v.to_bits(),
                    block[k * lanes + l].to_bits(),
                    "lane {l} step {k}"
                );
            }
            for (i, &v) in s.state().iter().enumerate() {
                assert_eq!(
                    v.to_bits(),
                    states[i * lanes + l].to_bits(),
                    "lane {l} state {i}"
                );
            }
        }
    }
}
