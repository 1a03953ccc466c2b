//! Identities that hold for all inputs (proptest).

use dfacs_noise::{percentile_band, Average, Detrend, Welch, WelchConfig, Window};
use proptest::prelude::*;

fn detrend_of(i: u8) -> Detrend {
    [Detrend::None, Detrend::Mean, Detrend::Linear][i as usize % 3]
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    /// Parseval for the density normalisation: the integral over frequency
    /// of the mean-averaged one-sided Welch PSD equals the mean over
    /// segments of sum (w x_detrended)^2 / sum w^2 (time-domain power), for
    /// any data, segment length (even or odd), overlap, window and detrend.
    #[test]
    fn welch_parseval(
        x in prop::collection::vec(-1e3f64..1e3, 64..600),
        seg in 8usize..64,
        overlap_frac in 0.0f64..0.9,
        d in 0u8..3,
        bh in any::<bool>(),
        fs in 0.1f64..100.0,
    ) {
        let window = if bh { Window::BlackmanHarris92 } else { Window::Hann };
        let overlap_len = ((seg as f64) * overlap_frac) as usize;
        let detrend = detrend_of(d);
        let cfg = WelchConfig { window, segment_len: seg, overlap_len, detrend, average: Average::Mean };
        let s = Welch::new(cfg, fs).unwrap().estimate(&x).unwrap();
        let integral: f64 = s.psd.iter().sum::<f64>() * fs / seg as f64;
        let w = window.coefficients(seg);
        let energy: f64 = w.iter().map(|v| v * v).sum();
        let step = seg - overlap_len;
        let k = (x.len() - seg) / step + 1;
        prop_assert_eq!(k, s.segments);
        let mut power = 0.0;
        for i in 0..k {
            let mut y = x[i * step..i * step + seg].to_vec();
            // Reference detrend written independently: least squares via
            // normal equations on [1, n].
            let n = seg as f64;
            match detrend {
                Detrend::None => {}
                Detrend::Mean => { let m = y.iter().sum::<f64>() / n; y.iter_mut().for_each(|v| *v -= m); }
                Detrend::Linear => {
                    let (st, stt) = ((0..seg).map(|t| t as f64).sum::<f64>(), (0..seg).map(|t| (t * t) as f64).sum::<f64>());
                    let (sy, sty) = (y.iter().sum::<f64>(), y.iter().enumerate().map(|(t, v)| t as f64 * v).sum::<f64>());
                    let det = n * stt - st * st;
                    let b = (n * sty - st * sy) / det;
                    let a = (sy - b * st) / n;
                    y.iter_mut().enumerate().for_each(|(t, v)| *v -= a + b * t as f64);
                }
            }
            power += y.iter().zip(&w).map(|(v, w)| (v * w).powi(2)).sum::<f64>() / energy;
        }
        power /= k as f64;
        let scale = x.iter().map(|v| v * v).sum::<f64>() / x.len() as f64 + 1e-300;
        // Rounding of FFT and sums: ~1e3 eps relative to the data power.
        prop_assert!((integral - power).abs() <= 1e-11 * scale.max(power), "{} vs {}", integral, power);
    }

    /// Percentile bands are ordered in p and bracketed by min and max.
    #[test]
    fn percentile_monotone(
        data in prop::collection::vec(prop::collection::vec(0.0f64..1.0, 5), 1..20),
        p1 in 0.0f64..100.0,
        p2 in 0.0f64..100.0,
    ) {
        let (lo, hi) = if p1 <= p2 { (p1, p2) } else { (p2, p1) };
        let a = percentile_band(&data, lo).unwrap();
        let b = percentile_band(&data, hi).unwrap();
        let mn = percentile_band(&data, 0.0).unwrap();
        let mx = percentile_band(&data, 100.0).unwrap();
        for i in 0..5 {
            prop_assert!(mn[i] <= a[i] && a[i] <= b[i] && b[i] <= mx[i]);
        }
    }
}
