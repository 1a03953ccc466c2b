//! The unit tests of dfacs-noise's modules, one module each, on its public
//! API. They live here rather than in the library so that `cargo test` does
//! not compile the whole crate a second time with `cfg(test)` (the crate's
//! `[lib] test = false`).

mod lpsd {
    use dfacs_noise::lpsd::*;
    #[allow(unused_imports)]
    use dfacs_noise::*;

    #[test]
    fn plan_is_log_spaced_and_bounded() {
        let cfg = LpsdConfig {
            jdes: 200,
            kdes: 50,
            ..LpsdConfig::new(Window::Hann)
        };
        let plan = lpsd_plan(1 << 16, 10.0, &cfg).unwrap();
        assert!(plan.len() > 100 && plan.len() < 400, "{}", plan.len());
        for w in plan.windows(2) {
            assert!(w[1].freq_hz > w[0].freq_hz);
        }
        for b in &plan {
            // Rounding L to an integer can lower b by at most bmin / (2 L).
            assert!(b.bin >= cfg.bmin * (1.0 - 0.5 / b.segment_len as f64) - 1e-9);
            assert!(b.segment_len <= 1 << 16);
            assert!(b.freq_hz < 5.0);
        }
        // The high end follows the log spacing: r / f close to g.
        let last = plan.last().unwrap();
        let g = (0.5 * 65536f64).powf(1.0 / 200.0) - 1.0;
        assert!((last.resolution_hz / last.freq_hz / g - 1.0).abs() < 0.1);
    }

    #[test]
    fn rejects_bad_parameters() {
        let cfg = LpsdConfig {
            overlap: 1.0,
            ..LpsdConfig::new(Window::Hann)
        };
        assert!(lpsd_plan(1000, 1.0, &cfg).is_err());
        let cfg = LpsdConfig {
            bmin: 0.5,
            ..LpsdConfig::new(Window::Hann)
        };
        assert!(lpsd_plan(1000, 1.0, &cfg).is_err());
        assert!(lpsd_plan(10, 1.0, &LpsdConfig::new(Window::Hann)).is_err());
    }
}

mod sine {
    use dfacs_noise::sine::*;
    use dfacs_noise::stream::{fill_standard_normal, stream_rng};
    #[allow(unused_imports)]
    use dfacs_noise::*;

    #[test]
    fn recovers_amplitude_and_phase_in_noise() {
        // 1e-3 amplitude sine at 20 mHz in unit white noise, fs = 10 Hz,
        // N = 2e5: amplitude standard error sqrt(2 / N) = 3.2e-3 ... too big
        // for a 1e-3 sine, so use amplitude 1: relative error 0.3 % (1 sigma),
        // the 1 % bound is > 3 sigma.
        let (fs, f, n) = (10.0, 0.02, 200_000);
        let (amp, phase) = (1.0, 0.7);
        let mut x = vec![0.0; n];
        fill_standard_normal(&mut stream_rng(5, 0, "sine_fit"), &mut x);
        for (i, v) in x.iter_mut().enumerate() {
            *v += amp * (std::f64::consts::TAU * f * i as f64 / fs + phase).cos() + 3.0;
        }
        let fit = fit_sinusoid(&x, fs, f, true).unwrap();
        assert!((fit.amplitude / amp - 1.0).abs() < 0.01, "{fit:?}");
        assert!((fit.phase_rad - phase).abs() < 0.01, "{fit:?}");
        assert!((fit.offset - 3.0).abs() < 0.02, "{fit:?}");
    }

    #[test]
    fn exact_without_noise() {
        let x: Vec<f64> = (0..1000)
            .map(|i| 2.5 * (0.1 * i as f64 - 1.0).cos())
            .collect();
        let fs = 1.0;
        let f = 0.1 / std::f64::consts::TAU;
        let fit = fit_sinusoid(&x, fs, f, false).unwrap();
        assert!((fit.amplitude - 2.5).abs() < 1e-10);
        assert!((fit.phase_rad + 1.0).abs() < 1e-10);
        assert!(fit_sinusoid(&x, fs, 0.6, false).is_err());
    }
}

mod stats {
    use dfacs_noise::stats::*;
    #[allow(unused_imports)]
    use dfacs_noise::*;

    #[test]
    fn chi2_quantiles_match_tables() {
        // Reference values (standard chi-square tables, 4+ digits).
        assert!((chi2_quantile(0.95, 1.0) - 3.841_458_820_694_124).abs() < 1e-9);
        assert!((chi2_quantile(0.005, 10.0) - 2.155_856_481).abs() < 1e-7);
        assert!((chi2_quantile(0.995, 100.0) - 140.169_489_7).abs() < 1e-5);
        assert!((chi2_quantile(0.5, 2.0) - 2.0 * 2f64.ln()).abs() < 1e-12);
    }

    #[test]
    fn digamma_reference_values() {
        // psi(1) = -Euler-Mascheroni, psi(1/2) = -gamma - 2 ln 2.
        let g = 0.577_215_664_901_532_9;
        assert!((digamma(1.0) + g).abs() < 1e-12);
        assert!((digamma(0.5) + g + 2.0 * 2f64.ln()).abs() < 1e-12);
    }

    #[test]
    fn percentile_linear_interpolation() {
        let s = vec![
            vec![1.0, 10.0],
            vec![3.0, 30.0],
            vec![2.0, 20.0],
            vec![4.0, 40.0],
        ];
        assert_eq!(percentile_band(&s, 0.0).unwrap(), vec![1.0, 10.0]);
        assert_eq!(percentile_band(&s, 100.0).unwrap(), vec![4.0, 40.0]);
        // h = 3 * 0.5 = 1.5 -> between 2 and 3.
        assert_eq!(percentile_band(&s, 50.0).unwrap(), vec![2.5, 25.0]);
        assert!(percentile_band(&s, 101.0).is_err());
        assert!(percentile_band(&[vec![1.0], vec![1.0, 2.0]], 50.0).is_err());
    }

    #[test]
    fn median_of_odd_even_and_empty_sets() {
        assert_eq!(median(vec![3.0, 1.0, 2.0]), 2.0);
        assert_eq!(median(vec![4.0, 1.0, 3.0, 2.0]), 2.5);
        assert!(median(Vec::new()).is_nan());
        // NaN sorts last: the median of the finite part's lower side.
        assert_eq!(median(vec![f64::NAN, 1.0, 2.0]), 2.0);
    }
}

mod stream {
    use dfacs_noise::stream::*;
    #[allow(unused_imports)]
    use dfacs_noise::*;
    use rand::RngCore;

    #[test]
    fn splitmix64_reference_values() {
        // First outputs of SplitMix64 seeded with 0 (reference sequence of
        // the published algorithm).
        let mut s = 0u64;
        assert_eq!(splitmix64(&mut s), 0xE220_A839_7B1D_CDAF);
        assert_eq!(splitmix64(&mut s), 0x6E78_9E6A_A1B9_65F4);
    }

    #[test]
    fn stream_key_is_pinned() {
        // Pinned so an accidental change of the derivation is caught: every
        // stored Monte Carlo result depends on it.
        let mut r = stream_rng(1, 2, "x1_ifo");
        let first = r.next_u64();
        let again = stream_rng(1, 2, "x1_ifo").next_u64();
        assert_eq!(first, again);
        assert_eq!(stream_key(1, 2, "x1_ifo"), PINNED_KEY);
    }

    const PINNED_KEY: u128 = 69_314_140_455_965_819_695_639_019_621_385_801_436;

    #[test]
    fn keys_differ_for_near_names() {
        let k = |n: &str| stream_key(3, 0, n);
        assert_ne!(k("ab"), k("ab\0"));
        assert_ne!(k(""), k("\0"));
        assert_ne!(k("x1_ifo"), k("x2_ifo"));
        assert_ne!(stream_key(3, 0, "a"), stream_key(3, 1, "a"));
        assert_ne!(stream_key(3, 0, "a"), stream_key(4, 0, "a"));
    }
}

mod welch {
    use dfacs_noise::stream::{fill_standard_normal, stream_rng};
    use dfacs_noise::welch::*;
    #[allow(unused_imports)]
    use dfacs_noise::*;

    #[test]
    fn median_bias_matches_scipy_values() {
        assert_eq!(median_bias(1), 1.0);
        assert_eq!(median_bias(2), 1.0);
        assert!((median_bias(3) - (1.0 + 1.0 / 3.0 - 0.5)).abs() < 1e-15);
        // Tends to ln 2 for many segments.
        assert!((median_bias(100_001) - std::f64::consts::LN_2).abs() < 1e-5);
    }

    #[test]
    fn hann_half_overlap_dof() {
        // Hann at 50 %: rho^2 = 1/36 -> nu = 2k / (1 + 2 (1 - 1/k) / 36).
        let w = Window::Hann.coefficients(1024);
        let k = 100;
        let expect = 2.0 * k as f64 / (1.0 + 2.0 * (1.0 - 1.0 / k as f64) / 36.0);
        assert!((overlapped_dof(&w, k, 512) - expect).abs() < 1e-3 * expect);
    }

    /// Parseval: with a rectangular-equivalent check, the integral of the
    /// density-scaled one-sided periodogram over frequency equals the mean
    /// square of the windowed segment divided by the window's mean square.
    #[test]
    fn parseval_single_segment() {
        let l = 512;
        let fs = 4.0;
        let mut x = vec![0.0; l];
        fill_standard_normal(&mut stream_rng(1, 0, "parseval"), &mut x);
        for detrend in [Detrend::None, Detrend::Mean] {
            let cfg = WelchConfig {
                window: Window::Hann,
                segment_len: l,
                overlap_len: 0,
                detrend,
                average: Average::Mean,
            };
            let s = Welch::new(cfg, fs).unwrap().estimate(&x).unwrap();
            let df = fs / l as f64;
            let integral: f64 = s.psd.iter().sum::<f64>() * df;
            let mut seg = x.clone();
            detrend_in_place(&mut seg, detrend);
            let w = Window::Hann.coefficients(l);
            let num: f64 = seg.iter().zip(&w).map(|(v, w)| (v * w).powi(2)).sum();
            let den: f64 = w.iter().map(|w| w * w).sum();
            // Exact identity up to FFT rounding: ~L eps.
            assert!((integral - num / den).abs() < 1e3 * f64::EPSILON * l as f64 * integral);
        }
    }
}

mod window {
    use dfacs_noise::window::*;
    #[allow(unused_imports)]
    use dfacs_noise::*;

    #[test]
    fn hann_second_moment_is_one_third() {
        assert!((Window::Hann.spectral_second_moment_bins2() - 1.0 / 3.0).abs() < 1e-15);
    }

    #[test]
    fn coefficients_are_periodic_and_peak_at_centre() {
        for w in [Window::Hann, Window::BlackmanHarris92] {
            let c = w.coefficients(64);
            // DFT-even: c[k] == c[N - k].
            for k in 1..32 {
                assert!((c[k] - c[64 - k]).abs() < 1e-15);
            }
            assert!((c[32] - 1.0).abs() < 1e-4);
            assert!(c[0].abs() < 1e-4);
        }
    }

    #[test]
    fn min_bin_for_slope_is_at_least_window_minimum() {
        assert_eq!(Window::Hann.min_bin_for_slope(0.0, 0.01), 4);
        // f^-4 PSD, 1 % bias: sqrt(20 / 3 / 0.02) = 18.3 -> 19.
        assert_eq!(Window::Hann.min_bin_for_slope(4.0, 0.01), 19);
    }
}
