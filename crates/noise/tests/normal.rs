//! The ziggurat normal generator: moments, tail fractions (including the
//! region beyond the ziggurat's base layer, r = 3.654, drawn by the tail
//! algorithm) and a Kolmogorov-Smirnov test, each on 2e6 draws; every
//! bound is five standard errors (or a 1e-3 KS quantile), so a correct
//! generator fails by chance with probability below 1e-3 per run.

use dfacs_noise::{fill_standard_normal, standard_normal, stream_rng};

const N: usize = 2_000_000;

/// erfc(x) for x >= 0 (Abramowitz and Stegun 7.1.26, absolute error < 1.5e-7).
fn erfc(x: f64) -> f64 {
    let t = 1.0 / (1.0 + 0.327_591_1 * x);
    let poly = t
        * (0.254_829_592
            + t * (-0.284_496_736
                + t * (1.421_413_741 + t * (-1.453_152_027 + t * 1.061_405_429))));
    poly * (-x * x).exp()
}

/// Standard normal CDF.
fn phi(x: f64) -> f64 {
    let e = 0.5 * erfc(x.abs() / std::f64::consts::SQRT_2);
    if x >= 0.0 {
        1.0 - e
    } else {
        e
    }
}

fn draws(seed: u64) -> Vec<f64> {
    let mut v = vec![0.0; N];
    stream_rng(seed, 0, "normal_test").fill_normal(&mut v);
    v
}

#[test]
fn block_and_single_draws_are_the_same_numbers() {
    let mut a = vec![0.0; 10_000];
    let mut b = vec![0.0; 10_000];
    stream_rng(3, 1, "x").fill_normal(&mut a);
    fill_standard_normal(&mut stream_rng(3, 1, "x"), &mut b);
    assert_eq!(a, b);
    let mut rng = stream_rng(3, 1, "x");
    let c: Vec<f64> = (0..10_000).map(|_| standard_normal(&mut rng)).collect();
    assert_eq!(a, c);
}

#[test]
fn moments_are_standard_normal() {
    let x = draws(11);
    let n = N as f64;
    let mean = x.iter().sum::<f64>() / n;
    let m = |k: i32| x.iter().map(|v| (v - mean).powi(k)).sum::<f64>() / n;
    let (var, m3, m4) = (m(2), m(3), m(4));
    let skew = m3 / var.powf(1.5);
    let kurt = m4 / (var * var) - 3.0;
    println!("mean {mean:.2e} var {var:.6} skew {skew:.2e} excess kurtosis {kurt:.2e}");
    assert!(mean.abs() < 5.0 / n.sqrt(), "mean {mean}");
    assert!((var - 1.0).abs() < 5.0 * (2.0 / n).sqrt(), "variance {var}");
    assert!(skew.abs() < 5.0 * (6.0 / n).sqrt(), "skewness {skew}");
    assert!(
        kurt.abs() < 5.0 * (24.0 / n).sqrt(),
        "excess kurtosis {kurt}"
    );
    let positive = x.iter().filter(|v| **v > 0.0).count() as f64;
    assert!((positive - 0.5 * n).abs() < 5.0 * (0.25 * n).sqrt());
}

#[test]
fn tail_fractions_match_the_normal_tails() {
    let x = draws(12);
    let n = N as f64;
    for t in [
        0.5,
        1.0,
        2.0,
        3.0,
        3.5,
        3.654_152_885_361_009,
        3.8,
        4.0,
        4.5,
    ] {
        let p = erfc(t / std::f64::consts::SQRT_2);
        let count = x.iter().filter(|v| v.abs() > t).count() as f64;
        let sd = (n * p * (1.0 - p)).sqrt();
        println!("|x| > {t}: {count} vs {:.1} (+- {sd:.1})", n * p);
        assert!(
            (count - n * p).abs() < 5.0 * sd + 1.0,
            "|x| > {t}: {count} draws, expected {:.1}",
            n * p
        );
    }
    // Nothing absurd: the largest of 2e6 normals is ~5.5.
    let max = x.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
    assert!(max > 4.0 && max < 7.0, "max |x| = {max}");
}

#[test]
fn kolmogorov_smirnov_against_the_normal_cdf() {
    for seed in [13, 14] {
        let mut x = draws(seed);
        x.sort_by(f64::total_cmp);
        let n = N as f64;
        let d = x
            .iter()
            .enumerate()
            .map(|(i, &v)| {
                let f = phi(v);
                (f - i as f64 / n).abs().max(((i + 1) as f64 / n - f).abs())
            })
            .fold(0.0, f64::max);
        // P(sqrt(n) D > 1.949) = 1e-3 (Kolmogorov distribution).
        println!("seed {seed}: sqrt(n) D = {:.3}", d * n.sqrt());
        assert!(
            d * n.sqrt() < 1.949,
            "KS statistic sqrt(n) D = {}",
            d * n.sqrt()
        );
    }
}

#[test]
fn block_draws_continue_the_stream_exactly() {
    // Odd lengths, so blocks end mid-way and slow paths straddle them.
    let mut rng = stream_rng(4, 2, "y");
    let mut pieces = Vec::new();
    for len in [1, 63, 64, 65, 7, 1000, 129] {
        let mut v = vec![0.0; len];
        rng.fill_normal(&mut v);
        pieces.extend(v);
    }
    let mut one = stream_rng(4, 2, "y");
    let single: Vec<f64> = (0..pieces.len())
        .map(|_| standard_normal(&mut one))
        .collect();
    assert_eq!(pieces, single);
    // And the generator is left where the sequential sampler leaves it.
    assert_eq!(rng, one);
}

#[test]
fn strided_draws_are_the_same_numbers() {
    let mut a = vec![0.0; 1000];
    stream_rng(6, 0, "z").fill_normal(&mut a);
    let mut b = vec![f64::NAN; 3 * 1000 + 2];
    let mut rng = stream_rng(6, 0, "z");
    rng.fill_normal_strided(&mut b, (2, 3, 600));
    rng.fill_normal_strided(&mut b, (2 + 3 * 600, 3, 400));
    let picked: Vec<f64> = (0..1000).map(|k| b[2 + 3 * k]).collect();
    assert_eq!(a, picked);
    assert!(b[0].is_nan() && b[1].is_nan() && b[3].is_nan());
}

#[test]
fn lane_draws_are_each_streams_own_numbers() {
    use dfacs_noise::{fill_normal_lanes, stream_rng};
    for lanes in [1usize, 3, 8, 13, 32] {
        let steps = 300;
        let mut rngs: Vec<_> = (0..lanes as u64)
            .map(|r| stream_rng(5, r, "lanes"))
            .collect();
        let mut out = vec![0.0; steps * lanes];
        fill_normal_lanes(&mut rngs, &mut out[..100 * lanes]);
        fill_normal_lanes(&mut rngs, &mut out[100 * lanes..]);
        for (l, rng) in rngs.iter().enumerate() {
            let mut own = stream_rng(5, l as u64, "lanes");
            let mut col = vec![0.0; steps];
            own.fill_normal(&mut col);
            let lane: Vec<f64> = (0..steps).map(|k| out[k * lanes + l]).collect();
            assert_eq!(lane, col, "lanes {lanes}, lane {l}");
            assert_eq!(*rng, own, "lanes {lanes}, lane {l}: final state");
        }
    }
}
