//! Streams: determinism independent of order and threads; independence.

use dfacs_noise::{fill_standard_normal, stream_rng, CornerNoise, NoiseBank};

fn block(seed: u64, r: u64, name: &str, n: usize) -> Vec<f64> {
    let mut v = vec![0.0; n];
    fill_standard_normal(&mut stream_rng(seed, r, name), &mut v);
    v
}

#[test]
fn same_key_same_numbers_whatever_the_order_or_thread() {
    let names = ["x1_ifo", "x2_ifo", "theta2_grs", "Phi_ldws", "F_y1"];
    let forward: Vec<Vec<f64>> = names.iter().map(|n| block(9, 3, n, 1000)).collect();
    let mut backward: Vec<Vec<f64>> = names.iter().rev().map(|n| block(9, 3, n, 1000)).collect();
    backward.reverse();
    assert_eq!(forward, backward);
    let threaded: Vec<Vec<f64>> = std::thread::scope(|s| {
        let handles: Vec<_> = names
            .iter()
            .map(|n| s.spawn(move || block(9, 3, n, 1000)))
            .collect();
        handles.into_iter().map(|h| h.join().unwrap()).collect()
    });
    assert_eq!(forward, threaded);
}

#[test]
fn bank_channels_do_not_depend_on_each_other() {
    let src = CornerNoise::new(1.0, 1e-2, 1.0, 1.0, 1e-4).unwrap();
    let mut full = NoiseBank::new(4, 2);
    full.push("a", src.clone());
    full.push("b", src.clone());
    full.push("c", src.clone());
    let mut only_c = NoiseBank::new(4, 2);
    only_c.push("c", src.clone());
    let mut out = vec![0.0; 3 * 64];
    full.fill_block(&mut out);
    let mut c = vec![0.0; 64];
    only_c.fill_block(&mut c);
    assert_eq!(&out[128..], &c[..]);
    // Sample-by-sample generation gives the same numbers as blocks.
    let mut step = NoiseBank::new(4, 2);
    step.push("a", src.clone());
    step.push("b", src.clone());
    step.push("c", src);
    let mut one = [0.0; 3];
    for i in 0..64 {
        step.next_sample(&mut one);
        assert_eq!(one, [out[i], out[64 + i], out[128 + i]]);
    }
}

#[test]
fn different_names_and_indices_are_uncorrelated() {
    // For independent N(0,1) series the sample correlation at any lag has
    // standard deviation 1/sqrt(N); |rho| < 4.5/sqrt(N) fails by chance with
    // probability ~7e-6 per pair (and a key collision would give rho = 1).
    let n = 100_000;
    let bound = 4.5 / (n as f64).sqrt();
    let series = [
        block(1, 0, "x1_ifo", n),
        block(1, 0, "x2_ifo", n),
        block(1, 1, "x1_ifo", n),
        block(2, 0, "x1_ifo", n),
        block(1, 0, "x1_ifo ", n),
    ];
    for i in 0..series.len() {
        for j in 0..series.len() {
            for lag in [0usize, 1, 7] {
                if i == j && lag == 0 {
                    continue;
                }
                let (a, b) = (&series[i][lag..], &series[j][..n - lag]);
                let rho: f64 = a.iter().zip(b).map(|(x, y)| x * y).sum::<f64>() / (n - lag) as f64;
                assert!(rho.abs() < bound, "pair ({i},{j}) lag {lag}: rho {rho}");
            }
        }
    }
    // And the draws are standard normal: mean and variance.
    let s = &series[0];
    let mean = s.iter().sum::<f64>() / n as f64;
    let var = s.iter().map(|v| v * v).sum::<f64>() / n as f64;
    assert!(mean.abs() < bound);
    // var of the sample variance is 2/N: 4.5 sigma.
    assert!((var - 1.0).abs() < 4.5 * (2.0 / n as f64).sqrt());
}
