//! Welch and LPSD of generated series against the sources' targets.

use dfacs_noise::{
    digamma, lpsd, stream_rng, CornerNoise, Detrend, LpsdConfig, Welch, WelchConfig, Window,
};

const SHAPES: [f64; 4] = [0.0, 0.5, 1.0, 2.0];
const SEGMENT: usize = 4096;

/// A source whose red part is visible over Welch's band: corner at bin 82
/// (0.02 fs) of a 4096-sample segment at 10 Hz, at bin 41 (0.01 fs) at 1 Hz
/// (so the two rates have different discrete filters), flattening at bin
/// 0.25 (keeps sidelobe leakage from below the first bin negligible).
fn source(a: f64, fs: f64) -> CornerNoise {
    let corner = if fs >= 10.0 { 0.02 * fs } else { 0.01 * fs };
    CornerNoise::new(1.0, corner, a, fs, 0.25 * fs / SEGMENT as f64).unwrap()
}

fn series(src: &CornerNoise, n: usize, name: &str) -> Vec<f64> {
    let mut s = src.clone();
    let mut x = vec![0.0; n];
    s.fill(&mut stream_rng(2026, 0, name), &mut x);
    x
}

/// Outcome of comparing an estimate with a target on selected points.
struct Check {
    points: usize,
    outside: usize,
    worst_decade_db: f64,
}

/// Count points whose 99 % interval misses the target, and the mean log
/// ratio per decade corrected for the chi-square log bias
/// `E[ln(chi2_nu / nu)] = psi(nu/2) - ln(nu/2)` (0.1 dB at nu = 100 and
/// 2.5 dB at nu = 2, so it matters for LPSD's low end).
fn check(
    freq: &[f64],
    psd: &[f64],
    lo: &[f64],
    hi: &[f64],
    dof: &[f64],
    target: impl Fn(f64) -> f64,
    keep: impl Fn(usize) -> bool,
) -> Check {
    let mut points = 0;
    let mut outside = 0;
    let mut decades: std::collections::BTreeMap<i32, (f64, f64)> = Default::default();
    // Only decades whose dof-weighted standard error 4.34 sqrt(2 / sum nu)
    // is below 0.15 dB are judged, so 0.5 dB is a > 3.3 sigma bound.
    for i in 0..freq.len() {
        if !keep(i) {
            continue;
        }
        let t = target(freq[i]);
        points += 1;
        if t < lo[i] || t > hi[i] {
            outside += 1;
        }
        let nu = dof[i];
        let log_bias = digamma(0.5 * nu) - (0.5 * nu).ln();
        let e = decades.entry(freq[i].log10().floor() as i32).or_default();
        // Weight by dof: the variance of ln(chi2/nu) is ~2/nu.
        e.0 += nu * ((psd[i] / t).ln() - log_bias);
        e.1 += nu;
    }
    let worst_decade_db = decades
        .values()
        .filter(|(_, w)| 10.0 / std::f64::consts::LN_10 * (2.0 / w).sqrt() < 0.15)
        .map(|(s, w)| 10.0 / std::f64::consts::LN_10 * s / w)
        .fold(0.0, |m: f64, v| if v.abs() > m.abs() { v } else { m });
    Check {
        points,
        outside,
        worst_decade_db,
    }
}

/// Smallest `c` with `P(Bin(n, p) > c) < tail`.
fn binomial_upper(n: usize, p: f64, tail: f64) -> usize {
    let mut pmf = (1.0 - p).powi(n as i32);
    let mut cdf = pmf;
    let mut c = 0;
    while 1.0 - cdf >= tail && c < n {
        pmf *= (n - c) as f64 / (c + 1) as f64 * p / (1.0 - p);
        c += 1;
        cdf += pmf;
    }
    c
}

#[test]
fn binomial_bound_values() {
    // P(Bin(169, 0.01) > 7) = 4.3e-4 < 1e-3 <= P(> 6) = 1.8e-3.
    assert_eq!(binomial_upper(169, 0.01, 1e-3), 7);
    assert_eq!(binomial_upper(814, 0.01, 1e-4), 21);
    // P(Bin(10, 0.5) > 9) = 1/1024 < 1e-3.
    assert_eq!(binomial_upper(10, 0.5, 1e-3), 9);
}

#[test]
fn welch_of_generated_noise_matches_target() {
    // N = 2^20, L = 4096, Hann 50 %: K = 511 segments, nu ~ 990 per bin.
    // Points: bins from the window/slope minimum (1 % curvature bias, see
    // Window::min_bin_for_slope) to 0.4 x Nyquist, about 800 bins. With a
    // 99 % interval 1 % of bins (~8) are expected outside; the bound 2 %
    // (16) is exceeded by chance with probability ~3e-3 for independent
    // bins (binomial), and the seed is fixed. Decade means: each averages
    // >= 20 bins of nu ~ 990, standard error < 0.03 dB, bound 0.5 dB.
    for fs in [10.0, 1.0] {
        for a in SHAPES {
            let src = source(a, fs);
            let x = series(&src, 1 << 20, &format!("welch_check_{fs}_{a}"));
            let welch = Welch::new(WelchConfig::new(Window::Hann, SEGMENT), fs).unwrap();
            let s = welch.estimate(&x).unwrap();
            let (lo, hi) = s.confidence_interval(0.99);
            let kmin = Window::Hann.min_bin_for_slope(2.0 * a, 0.01);
            let kmax = (0.4 * SEGMENT as f64 / 2.0) as usize;
            let c = check(
                &s.freq_hz,
                &s.psd,
                &lo,
                &hi,
                &s.dof,
                |f| src.target_psd(f),
                |i| s.valid[i] && i >= kmin && i <= kmax && s.freq_hz[i] >= 10.0 * src.f_low_hz(),
            );
            println!(
                "welch fs {fs} a {a}: {} / {} outside 99 % ({:.2} %), worst decade {:+.3} dB",
                c.outside,
                c.points,
                100.0 * c.outside as f64 / c.points as f64,
                c.worst_decade_db
            );
            assert!(c.points > 700);
            let bound = binomial_upper(c.points, 0.01, 1e-4);
            assert!(
                c.outside <= bound,
                "fs {fs} a {a}: {} / {} (bound {bound})",
                c.outside,
                c.points
            );
            assert!(
                c.worst_decade_db.abs() < 0.5,
                "fs {fs} a {a}: {}",
                c.worst_decade_db
            );
        }
    }
}

#[test]
fn lpsd_of_generated_noise_matches_target() {
    // N = 2^19, Jdes = 400, Kdes = 100, Hann 50 %. Points a decade above
    // f_low up to 0.4 x Nyquist with bin number >= the 1 % curvature-bias
    // minimum: ~170 points, 1.7 expected outside the 99 % interval. With
    // so few points a 2 % bound (3) is exceeded by chance 9 % of the time,
    // so the bound is the binomial tail: the smallest c with
    // P(Bin(n, 0.01) > c) < 1e-4 (c = 8 for n = 169). Points one
    // resolution apart are correlated, which widens the spread; the seed
    // is fixed.
    for fs in [10.0, 1.0] {
        for a in SHAPES {
            let src = source(a, fs);
            let x = series(&src, 1 << 19, &format!("lpsd_check_{fs}_{a}"));
            let cfg = LpsdConfig {
                jdes: 400,
                kdes: 100,
                ..LpsdConfig::new(Window::Hann)
            };
            let s = lpsd(&x, fs, &cfg).unwrap();
            let (lo, hi) = s.confidence_interval(0.99);
            let kmin = Window::Hann.min_bin_for_slope(2.0 * a, 0.01) as f64;
            let c = check(
                &s.freq_hz,
                &s.psd,
                &lo,
                &hi,
                &s.dof,
                |f| src.target_psd(f),
                |i| {
                    let f = s.freq_hz[i];
                    s.bins[i].bin >= kmin && f >= 10.0 * src.f_low_hz() && f <= 0.2 * fs
                },
            );
            println!(
                "lpsd fs {fs} a {a}: {} / {} outside 99 % ({:.2} %), worst decade {:+.3} dB",
                c.outside,
                c.points,
                100.0 * c.outside as f64 / c.points as f64,
                c.worst_decade_db
            );
            assert!(c.points > 150);
            let bound = binomial_upper(c.points, 0.01, 1e-4);
            assert!(
                c.outside <= bound,
                "fs {fs} a {a}: {} / {} (bound {bound})",
                c.outside,
                c.points
            );
            assert!(
                c.worst_decade_db.abs() < 0.5,
                "fs {fs} a {a}: {}",
                c.worst_decade_db
            );
        }
    }
}

#[test]
fn welch_recovers_white_level_with_every_option() {
    // White ASD 3e-12 at 4 Hz: mean of the valid bins within 3 standard
    // errors (relative 1/sqrt(nu * bins)), for both windows, every
    // detrend and both averages.
    let src = CornerNoise::white(3e-12, 4.0).unwrap();
    let x = series(&src, 1 << 17, "white");
    for window in [Window::Hann, Window::BlackmanHarris92] {
        for detrend in [Detrend::None, Detrend::Mean, Detrend::Linear] {
            for average in [dfacs_noise::Average::Mean, dfacs_noise::Average::Median] {
                let cfg = WelchConfig {
                    detrend,
                    average,
                    ..WelchConfig::new(window, 1024)
                };
                let s = Welch::new(cfg, 4.0).unwrap().estimate(&x).unwrap();
                let sel: Vec<usize> = (0..s.psd.len() - 1).filter(|&i| s.valid[i]).collect();
                let mean = sel.iter().map(|&i| s.psd[i]).sum::<f64>() / sel.len() as f64;
                // Neighbouring bins are correlated (main lobe): count them
                // as bins / 4 independent ones.
                let se = (2.0 / s.dof[1] / (sel.len() as f64 / 4.0)).sqrt();
                let rel = mean / (3e-12f64 * 3e-12) - 1.0;
                assert!(
                    rel.abs() < 3.0 * se,
                    "{window:?} {detrend:?} {average:?}: {rel} vs {se}"
                );
            }
        }
    }
}

#[test]
fn lpsd_and_welch_agree_where_both_resolve() {
    // a = 1 source at fs = 10 Hz, one series, Welch L = 4096 and LPSD: at
    // every LPSD frequency inside Welch's valid band (interpolated
    // linearly in log-log), the dof-weighted mean log ratio per decade
    // agrees within 0.3 dB (both are unbiased to < 0.05 dB there).
    let fs = 10.0;
    let src = source(1.0, fs);
    let x = series(&src, 1 << 19, "agree");
    let w = Welch::new(WelchConfig::new(Window::Hann, SEGMENT), fs)
        .unwrap()
        .estimate(&x)
        .unwrap();
    let cfg = LpsdConfig {
        jdes: 150,
        ..LpsdConfig::new(Window::Hann)
    };
    let l = lpsd(&x, fs, &cfg).unwrap();
    let kmin = Window::Hann.min_bin_for_slope(2.0, 0.01);
    let df = fs / SEGMENT as f64;
    let mut decades: std::collections::BTreeMap<i32, (f64, usize)> = Default::default();
    for (j, &f) in l.freq_hz.iter().enumerate() {
        let pos = f / df;
        if pos < kmin as f64 || f > 0.2 * fs {
            continue;
        }
        let k = pos.floor() as usize;
        let t = pos - k as f64;
        let wl = (1.0 - t) * w.psd[k].ln() + t * w.psd[k + 1].ln();
        let e = decades.entry(f.log10().floor() as i32).or_default();
        e.0 += l.psd[j].ln() - wl;
        e.1 += 1;
    }
    assert!(decades.len() >= 2);
    for (d, (s, n)) in decades {
        let db = 10.0 / std::f64::consts::LN_10 * s / n as f64;
        println!("lpsd/welch decade 1e{d}: {n} points, mean {db:+.3} dB");
        assert!(db.abs() < 0.3, "decade {d}: {db} dB over {n} points");
    }
}
