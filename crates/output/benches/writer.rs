//! MCAP log writing throughput, against the cheapest possible record of the
//! same numbers.
//!
//! One "sample" is what a run logs per log tick: seven protobuf messages
//! (90 doubles and seven timestamps). Groups:
//!
//! * `messages`: criterion elements are messages (7 per sample);
//! * `bytes`: criterion bytes are the raw payload, 90 doubles and one u64
//!   time per sample (728 B), so MB/s compare directly.
//!
//! In each, `mcap_zstd` is [`McapLog`] (zstd at `ZSTD_LEVEL`, chunk
//! indexes and CRCs, the file finished and synced), `mcap_none` the same
//! with uncompressed chunks, and `raw_f64` writes the same numbers as
//! little-endian doubles through a `BufWriter` to a file (synced): the
//! in-run baseline. Values are noise-like (a sinusoid plus 1e-9-relative
//! jitter), so the mantissas compress as real simulation output does.
//!
//! ```text
//! cargo bench -p dfacs-output --features bench --bench writer
//! ```

use std::hint::black_box;
use std::io::Write;
use std::path::{Path, PathBuf};

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use dfacs_output::mcap::{LogCompression, LogMeta, LogSampling, McapLog, StepRecord, TOPICS};

/// Samples per iteration (70 000 messages).
const SAMPLES: u64 = 10_000;

fn values(k: u64) -> Vec<Vec<f64>> {
    TOPICS
        .iter()
        .enumerate()
        .map(|(t, (_, _, labels))| {
            (0..labels.len())
                .map(|j| {
                    let mut s = (k << 16 | (t as u64) << 8 | j as u64)
                        .wrapping_mul(0x9E37_79B9_7F4A_7C15)
                        | 1;
                    s ^= s << 13;
                    s ^= s >> 7;
                    s ^= s << 17;
                    let jitter = (s >> 11) as f64 / (1u64 << 53) as f64 - 0.5;
                    1e-6 * (k as f64 * 0.01 * (j + 1) as f64 + t as f64).sin()
                        * (1.0 + 1e-9 * jitter)
                })
                .collect()
        })
        .collect()
}

fn meta(compression: LogCompression) -> LogMeta {
    LogMeta {
        experiment: "bench".into(),
        scheme: "optimal".into(),
        seed: 1,
        scenario_name: "bench".into(),
        scenario_hash: "fnv1a64:0".into(),
        scenario_overrides: Vec::new(),
        dfacs_version: env!("CARGO_PKG_VERSION").into(),
        settling_s: 0.0,
        duration_s: SAMPLES as f64,
        sampling: LogSampling::raw(1.0),
        compression,
    }
}

fn write_mcap(path: &Path, samples: &[Vec<Vec<f64>>], compression: LogCompression) {
    let meta = meta(compression);
    let mut log = McapLog::create(path, &meta, "bench.toml", "name = \"bench\"\n").unwrap();
    for (k, v) in samples.iter().enumerate() {
        let rec = StepRecord::from_topics(v);
        log.write_step(k as u64 * 1_000_000_000, &rec).unwrap();
    }
    black_box(log.finish().unwrap());
}

fn write_raw(path: &Path, samples: &[Vec<Vec<f64>>]) {
    let file = std::fs::File::create(path).unwrap();
    let mut w = std::io::BufWriter::with_capacity(1 << 20, file);
    for (k, v) in samples.iter().enumerate() {
        w.write_all(&(k as u64 * 1_000_000_000).to_le_bytes())
            .unwrap();
        for topic in v {
            for x in topic {
                w.write_all(&x.to_le_bytes()).unwrap();
            }
        }
    }
    let file = w.into_inner().unwrap();
    file.sync_all().unwrap();
}

fn bench(c: &mut Criterion) {
    let dir: PathBuf =
        std::env::temp_dir().join(format!("dfacs-bench-writer-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let samples: Vec<_> = (0..SAMPLES).map(values).collect();
    let values_per_sample: usize = TOPICS.iter().map(|(_, _, l)| l.len()).sum();
    let payload = SAMPLES * (8 * values_per_sample as u64 + 8);
    let mcap = dir.join("bench.mcap");
    let raw = dir.join("bench.raw");
    let size = |p: &Path| std::fs::metadata(p).unwrap().len();
    write_mcap(&mcap, &samples, LogCompression::None);
    let uncompressed = size(&mcap);
    write_mcap(&mcap, &samples, LogCompression::Zstd);
    write_raw(&raw, &samples);
    eprintln!(
        "{SAMPLES} samples: raw payload {payload} B; mcap file {} B (uncompressed {} B), \
         raw file {} B",
        size(&mcap),
        uncompressed,
        size(&raw)
    );
    for (group, throughput) in [
        ("messages", Throughput::Elements(7 * SAMPLES)),
        ("bytes", Throughput::Bytes(payload)),
    ] {
        let mut g = c.benchmark_group(group);
        g.throughput(throughput);
        g.sample_size(10);
        for compression in LogCompression::ALL {
            let name = format!("mcap_{}", compression.name());
            g.bench_function(name, |b| {
                b.iter(|| write_mcap(&mcap, &samples, compression))
            });
        }
        g.bench_function("raw_f64", |b| b.iter(|| write_raw(&raw, &samples)));
        g.finish();
    }
    let _ = std::fs::remove_dir_all(&dir);
}

criterion_group!(benches, bench);
criterion_main!(benches);
