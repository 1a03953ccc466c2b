//! The cost of a regime-map point (`dfacs regime`), and of its cross-talk
//! figure (both TMs' closed-loop cross-talk over 60 frequencies of
//! 10-100 mHz, the degraded noise budget of `xtalk_F_x1` and `xtalk_F_x2`)
//! through two paths in the same run:
//!
//! - `contributions_to`: one `Sources` and one response map per output,
//!   each source's PSD once per frequency (today's path);
//! - `one_output_at_a_time`: per output its own `Sources`, and per
//!   frequency a fresh response (`Sources::gains`) and the PSDs, as
//!   `budget::contributions` did before (the baseline).
//!
//! Both give the same bits (tested in `budget.rs`).
//!
//! ```text
//! cargo bench -p dfacs-experiments --features bench --bench regime
//! ```

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, Criterion};
use dfacs_dynamics::ClosedLoop;
use dfacs_experiments::budget::{contributions_to, Sources};
use dfacs_experiments::regime::{point, variant};
use dfacs_experiments::run::log_grid;
use dfacs_geometry::SchemeKind;
use dfacs_scenario::{Override, Scenario};

fn bench(c: &mut Criterion) {
    let coupled = Scenario::nominal()
        .with_overrides(&[Override::new("crosstalk.enabled", true)])
        .unwrap();
    let cl = ClosedLoop::new(&coupled, SchemeKind::Simple).unwrap();
    let outputs = [
        cl.output("xtalk_F_x1").unwrap(),
        cl.output("xtalk_F_x2").unwrap(),
    ];
    let freqs = log_grid(0.01, 0.1, 60);
    let mut g = c.benchmark_group("crosstalk_figure");
    g.sample_size(20);
    g.bench_function("contributions_to", |b| {
        b.iter(|| {
            let sources = Sources::new(&cl, &coupled, true).unwrap();
            black_box(contributions_to(&cl, &sources, &outputs, &freqs))
        })
    });
    g.bench_function("one_output_at_a_time", |b| {
        b.iter(|| {
            for &o in &outputs {
                let sources = Sources::new(&cl, &coupled, true).unwrap();
                for &f in &freqs {
                    let gains = sources.gains(&cl, &[o], f);
                    let psd: Vec<f64> = (0..sources.sources.len())
                        .map(|j| gains[(0, j)] * sources.psd(j, f))
                        .collect();
                    black_box(psd);
                }
            }
        })
    });
    g.finish();
    let nominal = Scenario::nominal();
    let at = variant(&nominal, 2000.0, 0.2).expect("a valid grid point");
    let mut g = c.benchmark_group("regime");
    g.sample_size(10);
    g.bench_function("point", |b| b.iter(|| black_box(point(&at))));
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
