//! Times the stream generator and the normal samplers (ns per draw):
//! `fill_normal` in blocks of 64 (one stream), `fill_normal_lanes` over
//! 8 streams in blocks of 64 rows (a Monte Carlo batch's channel), the
//! generic one-at-a-time `fill_standard_normal` (what `CornerNoise::fill`
//! draws through) and the bare 64-bit generator. Prints the median of 9
//! repetitions of each.
use dfacs_noise::{fill_normal_lanes, fill_standard_normal, stream_rng};
use rand::RngCore;
use std::time::Instant;

fn median_ns(per: usize, mut run: impl FnMut()) -> f64 {
    let mut t: Vec<f64> = (0..9)
        .map(|_| {
            let t0 = Instant::now();
            run();
            t0.elapsed().as_secs_f64() * 1e9 / per as f64
        })
        .collect();
    t.sort_by(f64::total_cmp);
    t[4]
}

fn main() {
    let n = 1 << 20;
    let mut v = vec![0.0; 64 * 8];
    let mut rng = stream_rng(1, 0, "speed");
    let block = median_ns(n, || {
        for _ in 0..n / 64 {
            rng.fill_normal(&mut v[..64]);
            std::hint::black_box(&v);
        }
    });
    let mut rngs: Vec<_> = (0..8).map(|r| stream_rng(1, r, "speed")).collect();
    let lanes = median_ns(n, || {
        for _ in 0..n / (64 * 8) {
            fill_normal_lanes(&mut rngs, &mut v);
            std::hint::black_box(&v);
        }
    });
    let generic = median_ns(n, || {
        for _ in 0..n / 64 {
            fill_standard_normal(&mut rng, &mut v[..64]);
            std::hint::black_box(&v);
        }
    });
    let mut acc = 0u64;
    let bits = median_ns(n, || {
        for _ in 0..n {
            acc ^= rng.next_u64();
        }
    });
    std::hint::black_box(acc);
    println!(
        "fill_normal {block:.2} ns, lanes8 {lanes:.2} ns, generic {generic:.2} ns, u64 {bits:.2} ns"
    );
}
