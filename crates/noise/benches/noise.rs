//! Noise generation and spectral estimation throughput.
//!
//! Per channel-sample costs are criterion "elements"; the bare Gaussian
//! draw (`gaussian/fill`, one draw at a time through `rand::Rng`) is the
//! in-run baseline every source includes; `gaussian/fill_normal` is the
//! block sampler of [`StreamRng`](dfacs_noise::StreamRng) (the same
//! numbers), `gaussian/lanes8` eight streams at once in lane layout
//! ([`fill_normal_lanes`](dfacs_noise::fill_normal_lanes), the Monte Carlo
//! drive's sampler, the same numbers per stream) and `gaussian/u64` the
//! bare generator.

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use dfacs_noise::{
    fill_normal_lanes, fill_standard_normal, lpsd, stream_rng, CornerNoise, LpsdConfig, NoiseBank,
    Welch, WelchConfig, Window,
};

const BLOCK: usize = 4096;

fn sources() -> Vec<(&'static str, CornerNoise)> {
    vec![
        ("white", CornerNoise::white(1.0, 10.0).unwrap()),
        (
            "inv_sqrt_f",
            CornerNoise::new(1.0, 1e-3, 0.5, 10.0, 1e-5).unwrap(),
        ),
        (
            "inv_f",
            CornerNoise::new(1.0, 1e-3, 1.0, 10.0, 1e-5).unwrap(),
        ),
        (
            "inv_f2",
            CornerNoise::new(1.0, 1e-3, 2.0, 10.0, 1e-5).unwrap(),
        ),
    ]
}

fn generation(c: &mut Criterion) {
    let mut g = c.benchmark_group("generation");
    g.throughput(Throughput::Elements(BLOCK as u64));
    let mut buf = vec![0.0; BLOCK];
    let mut rng = stream_rng(1, 0, "bench");
    g.bench_function("gaussian/fill", |b| {
        b.iter(|| {
            fill_standard_normal(&mut rng, &mut buf);
            black_box(&buf);
        })
    });
    let mut rng_block = stream_rng(1, 0, "bench");
    g.bench_function("gaussian/fill_normal", |b| {
        b.iter(|| {
            rng_block.fill_normal(&mut buf);
            black_box(&buf);
        })
    });
    // Eight streams side by side (a campaign batch's channel), BLOCK
    // samples in all: the lane sampler of the Monte Carlo drive.
    let mut rngs_lanes: Vec<_> = (0..8).map(|r| stream_rng(1, r, "bench")).collect();
    g.bench_function("gaussian/lanes8", |b| {
        b.iter(|| {
            fill_normal_lanes(&mut rngs_lanes, &mut buf);
            black_box(&buf);
        })
    });
    let mut rng_bits = stream_rng(1, 0, "bench");
    g.bench_function("gaussian/u64", |b| {
        b.iter(|| {
            let mut acc = 0u64;
            for _ in 0..BLOCK {
                acc ^= rng_bits.next_bits();
            }
            black_box(acc)
        })
    });
    for (name, src) in sources() {
        let mut s = src.clone();
        g.bench_with_input(BenchmarkId::new("single", name), &(), |b, _| {
            b.iter(|| {
                let mut acc = 0.0;
                for _ in 0..BLOCK {
                    acc += s.next(&mut rng);
                }
                black_box(acc)
            })
        });
        let mut s = src.clone();
        g.bench_with_input(BenchmarkId::new("block", name), &(), |b, _| {
            b.iter(|| {
                s.fill(&mut rng, &mut buf);
                black_box(&buf);
            })
        });
    }
    g.finish();

    // A bank of 16 channels (4 of each shape), channel-major blocks.
    let mut g = c.benchmark_group("bank16");
    g.throughput(Throughput::Elements((16 * BLOCK) as u64));
    let mut bank = NoiseBank::new(1, 0);
    for i in 0..4 {
        for (name, src) in sources() {
            bank.push(&format!("{name}_{i}"), src);
        }
    }
    let mut out = vec![0.0; 16 * BLOCK];
    g.bench_function("fill_block", |b| {
        b.iter(|| {
            bank.fill_block(&mut out);
            black_box(&out);
        })
    });
    g.finish();
}

fn spectra(c: &mut Criterion) {
    let n = 1_000_000;
    let mut x = vec![0.0; n];
    CornerNoise::new(1.0, 1e-2, 1.0, 10.0, 1e-4)
        .unwrap()
        .fill(&mut stream_rng(2, 0, "bench"), &mut x);
    let mut g = c.benchmark_group("spectra_1e6");
    g.sample_size(10);
    g.throughput(Throughput::Elements(n as u64));
    let welch = Welch::new(WelchConfig::new(Window::Hann, 16_384), 10.0).unwrap();
    g.bench_function("welch_hann_L16384", |b| {
        b.iter(|| black_box(welch.estimate(&x).unwrap()))
    });
    let cfg = LpsdConfig {
        jdes: 200,
        kdes: 100,
        ..LpsdConfig::new(Window::Hann)
    };
    g.bench_function("lpsd_hann_J200_K100", |b| {
        b.iter(|| black_box(lpsd(&x, 10.0, &cfg).unwrap()))
    });
    g.finish();
}

criterion_group!(benches, generation, spectra);
criterion_main!(benches);
