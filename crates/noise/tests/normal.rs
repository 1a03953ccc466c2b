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
    // Odd pieces and single samples: calls that start on a spare half.
    let mut from = 0;
    for count in [601, 1, 1, 397] {
        rng.fill_normal_strided(&mut b, (2 + 3 * from, 3, count));
        from += count;
    }
    let picked: Vec<f64> = (0..1000).map(|k| b[2 + 3 * k]).collect();
    assert_eq!(a, picked);
    assert!(b[0].is_nan() && b[1].is_nan() && b[3].is_nan());
}

#[test]
fn lane_draws_are_each_streams_own_numbers() {
    use dfacs_noise::{fill_normal_lanes, stream_rng};
    for lanes in [1usize, 3, 8, 13, 32, 65, 70] {
        let steps = 300;
        let mut rngs: Vec<_> = (0..lanes as u64)
            .map(|r| stream_rng(5, r, "lanes"))
            .collect();
        let mut out = vec![0.0; steps * lanes];
        // Odd pieces: streams holding a spare half word start a call.
        let mut from = 0;
        for rows in [101, 1, 99, 99] {
            fill_normal_lanes(&mut rngs, &mut out[from * lanes..(from + rows) * lanes]);
            from += rows;
        }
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

#[test]
fn lanes_half_a_word_apart_are_each_streams_own_numbers() {
    use dfacs_noise::{fill_normal_lanes, stream_rng};
    // Streams 1 and 2 are one sample ahead (they hold a spare half, the
    // others do not), stream 4 three; then all draw side by side, one row
    // and then 77.
    let lanes = 5;
    let ahead = [0usize, 1, 1, 0, 3];
    let mut rngs: Vec<_> = (0..lanes as u64)
        .map(|r| stream_rng(8, r, "apart"))
        .collect();
    for (rng, &a) in rngs.iter_mut().zip(&ahead) {
        rng.fill_normal(&mut vec![0.0; a]);
    }
    let steps = 78;
    let mut out = vec![0.0; steps * lanes];
    let (one, rest) = out.split_at_mut(lanes);
    fill_normal_lanes(&mut rngs, one);
    fill_normal_lanes(&mut rngs, rest);
    for (l, rng) in rngs.iter().enumerate() {
        let mut own = stream_rng(8, l as u64, "apart");
        let mut col = vec![0.0; steps + ahead[l]];
        own.fill_normal(&mut col);
        let lane: Vec<f64> = (0..steps).map(|k| out[k * lanes + l]).collect();
        assert_eq!(lane, col[ahead[l]..], "lane {l}");
        assert_eq!(*rng, own, "lane {l}: final state");
    }
}

#[test]
fn random_pieces_through_every_slow_path_are_the_sequential_numbers() {
    // 1e6 samples in pieces of random length (0 to 200, so calls start and
    // end on either half of a word), block sampler against the sequential
    // one: about 260 tail samples beyond r and 4000 wedge tests among them.
    let mut block = stream_rng(10, 0, "pieces");
    let mut one = stream_rng(10, 0, "pieces");
    let mut lengths = stream_rng(10, 1, "lengths");
    let (mut total, mut tails) = (0usize, 0usize);
    while total < 1_000_000 {
        let len = (lengths.next_bits() % 201) as usize;
        let mut v = vec![0.0; len];
        block.fill_normal(&mut v);
        for &x in &v {
            assert_eq!(x, standard_normal(&mut one), "sample {total}");
            tails += usize::from(x.abs() > 3.654_152_885_361_009);
            total += 1;
        }
        assert_eq!(block, one, "after {total} samples");
    }
    assert!(tails > 150, "{tails} tail samples");
}

#[test]
fn vector_levels_draw_the_same_bits() {
    // The dispatched samplers (AVX2 where the CPU has it) against the
    // portable builds: the same numbers and states. On a CPU without AVX2
    // both are the portable build.
    use dfacs_noise::stream::portable;
    use dfacs_noise::{fill_normal_lanes, stream_rng};
    let mut a = stream_rng(11, 3, "levels");
    let mut b = a.clone();
    for len in [1usize, 63, 64, 65, 2, 1000, 129, 0, 7] {
        let (mut x, mut y) = (vec![0.0; len], vec![0.0; len]);
        a.fill_normal(&mut x);
        portable::fill_normal(&mut b, &mut y);
        assert_eq!(x, y, "length {len}");
        assert_eq!(a, b, "length {len}");
    }
    for lanes in [1usize, 2, 8, 65, 70] {
        let mut one: Vec<_> = (0..lanes as u64).map(|r| stream_rng(12, r, "l")).collect();
        let mut two = one.clone();
        for rows in [301usize, 1, 2, 64] {
            let (mut x, mut y) = (vec![0.0; rows * lanes], vec![0.0; rows * lanes]);
            fill_normal_lanes(&mut one, &mut x);
            portable::fill_normal_lanes(&mut two, &mut y);
            assert_eq!(x, y, "lanes {lanes}, rows {rows}");
            assert_eq!(one, two, "lanes {lanes}, rows {rows}");
        }
    }
}

#[test]
fn two_samples_share_a_word() {
    // The first tries of samples 2k and 2k + 1 are the low and high halves
    // of one word: 100000 samples take 50000 words plus the slow paths'
    // own, for about 1.5 % of the samples (tail and wedge), one to a few
    // words each.
    use dfacs_noise::stream_rng;
    let mut rng = stream_rng(9, 0, "share");
    let mut v = vec![0.0; 100_000];
    rng.fill_normal(&mut v);
    let mut counter = stream_rng(9, 0, "share");
    let mut words = 0u64;
    while counter != rng && words < 200_000 {
        counter.next_bits();
        words += 1;
    }
    assert_eq!(counter, rng, "the stream is a counter");
    let extra_per_sample = (words as f64 - 50_000.0) / 100_000.0;
    assert!(
        (0.01..0.04).contains(&extra_per_sample),
        "{words} words for 100000 samples"
    );
}

#[test]
fn the_normal_stream_is_pinned() {
    // Every stored Monte Carlo result depends on these numbers: a change of
    // the sampler or of the generator must be deliberate (and documented).
    let mut v = [0.0; 3];
    stream_rng(1, 2, "x1_ifo").fill_normal(&mut v);
    let bits = v.map(f64::to_bits);
    println!("{v:?} {bits:x?}");
    assert_eq!(bits, PINNED_NORMALS);
}

const PINNED_NORMALS: [u64; 3] = [
    0x3fe6_ac93_c90c_b67c,
    0x3ff2_981c_4a54_0167,
    0x3fe1_77a2_8bc0_bbf1,
];
