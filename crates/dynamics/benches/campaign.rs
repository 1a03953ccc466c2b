//! Monte Carlo campaign throughput, in realisations per second.
//!
//! Group `campaign_td`: a time-domain campaign of [`REALIZATIONS`]
//! realisations of [`STEPS`] steps each on the nominal optimal loop, every
//! realisation with its own 44 degraded noise streams ([`ScenarioDrive`]),
//! four outputs reduced on the fly to their mean square (a campaign keeps
//! statistics, not series). Variants: `batch/<R>/threads/<T>`, R
//! realisations stepped together, batches spread over T rayon threads.
//! `batch/1/threads/1` is the one-realisation-at-a-time baseline of the
//! same run.
//!
//! Group `campaign_td_loops`: the same realisations (one thread, batches of
//! 8) when the campaign disperses the loop itself, each realisation on its
//! own loop (opening angle 59-61 deg and drag-free bandwidth 0.15-0.25 Hz
//! drawn): `dispersed/batch/8` steps each batch's loops together
//! ([`Stepper::for_loops`], coefficients per lane), `dispersed/alone` each
//! realisation alone (the previous path, the baseline), and
//! `identical/batch/8` the nominal loop for all (the throughput a
//! dispersed campaign is measured against). Loops are built outside the
//! timing (a campaign builds them whatever the stepping); compiling each
//! loop's program is inside.
//!
//! Group `campaign_fd`: a frequency-domain campaign: per realisation a
//! loop assembled for a drawn opening angle (59-61 deg), its stability
//! checked (eigenvalues), and the exact noise budget of `F_y1` (every noise
//! input's response) on 100 frequencies.
//!
//! Extrapolation to the issue's target (1000 realisations x 1e6 steps with
//! noise) = 1e4 x the time of one `campaign_td` iteration's 1e5-step
//! realisation, i.e. `1000 * 10 / (realisations per second)` seconds.
//!
//! ```text
//! cargo bench -p dfacs-dynamics --features bench --bench campaign
//! ```

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use dfacs_dynamics::{ClosedLoop, OutputSink, ScenarioDrive, SinkError, Stepper};
use dfacs_geometry::SchemeKind;
use dfacs_scenario::{Override, Scenario};
use nalgebra::DMatrix;
use rayon::prelude::*;

/// Steps per realisation.
const STEPS: u64 = 100_000;
/// Realisations per criterion iteration (a multiple of every batch size).
const REALIZATIONS: usize = 16;
/// Outputs a campaign keeps statistics of.
const OUTPUTS: [&str; 4] = ["F_y1", "tm1_y", "tm1_acc_x", "x1_ifo"];

/// Mean square of every selected output of every realisation.
struct MeanSquare {
    sum: DMatrix<f64>,
    steps: u64,
}

impl OutputSink for MeanSquare {
    fn accept(&mut self, _step: u64, y: &DMatrix<f64>) -> Result<(), SinkError> {
        self.sum.zip_apply(y, |s, v| *s += v * v);
        self.steps += 1;
        Ok(())
    }
}

/// Runs the realisations `first..first + batch`; the sum of their mean squares.
fn run_batch(cl: &ClosedLoop, scenario: &Scenario, first: usize, batch: usize) -> f64 {
    let scenarios = vec![scenario; first + batch];
    run_loops(&vec![cl; batch], &members(&scenarios, first, batch))
}

fn time_domain(c: &mut Criterion) {
    let scenario = Scenario::nominal();
    let cl = ClosedLoop::new(&scenario, SchemeKind::Optimal).expect("stable");
    let mut g = c.benchmark_group("campaign_td");
    g.sample_size(10);
    g.throughput(Throughput::Elements(REALIZATIONS as u64));
    for (batch, threads) in [(1, 1), (8, 1), (1, 2), (8, 2)] {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .expect("threads start");
        let id = BenchmarkId::new(format!("batch/{batch}/threads"), threads);
        g.bench_function(id, |b| {
            b.iter(|| {
                pool.install(|| {
                    (0..REALIZATIONS / batch)
                        .into_par_iter()
                        .map(|k| run_batch(&cl, &scenario, k * batch, batch))
                        .sum::<f64>()
                })
            });
        });
    }
    g.finish();
}

/// Realisations `first..first + n` with their scenarios.
fn members<'s>(scenarios: &[&'s Scenario], first: usize, n: usize) -> Vec<(u64, &'s Scenario)> {
    (first..first + n)
        .map(|r| (r as u64, scenarios[r]))
        .collect()
}

/// Runs `members` (realisation index and scenario) on their `loops`
/// together; the sum of their mean squares.
fn run_loops(loops: &[&ClosedLoop], members: &[(u64, &Scenario)]) -> f64 {
    let mut drive = ScenarioDrive::for_members(loops[0], members, 1, true, &mut |ch, fs, f| {
        dfacs_dynamics::generator(ch, fs, f)
    })
    .expect("the nominal noise channels are valid");
    let mut stepper = Stepper::for_loops(loops, &OUTPUTS).expect("one structure");
    let mut sink = MeanSquare {
        sum: DMatrix::zeros(OUTPUTS.len(), loops.len()),
        steps: 0,
    };
    stepper
        .run(STEPS, &mut drive, &mut sink)
        .expect("stationary noise stays finite");
    sink.sum.sum() / sink.steps as f64
}

fn dispersed_loops(c: &mut Criterion) {
    let nominal = Scenario::nominal();
    let scenarios: Vec<Scenario> = (0..REALIZATIONS)
        .map(|r| {
            let u = |k: f64| (r as f64 * k + 0.5) % 1.0;
            nominal
                .with_overrides(&[
                    Override::new("geometry.opening_angle_deg", 59.0 + 2.0 * u(0.618_034)),
                    Override::new("control.drag_free_bandwidth_hz", 0.15 + 0.1 * u(0.414_214)),
                ])
                .expect("valid angle and bandwidth")
        })
        .collect();
    let loops: Vec<ClosedLoop> = scenarios
        .iter()
        .map(|s| ClosedLoop::new(s, SchemeKind::Optimal).expect("stable"))
        .collect();
    let nominal_loop = ClosedLoop::new(&nominal, SchemeKind::Optimal).expect("stable");
    let mut g = c.benchmark_group("campaign_td_loops");
    g.sample_size(10);
    g.throughput(Throughput::Elements(REALIZATIONS as u64));
    let batch = 8;
    let dispersed: Vec<&Scenario> = scenarios.iter().collect();
    let identical: Vec<&Scenario> = vec![&nominal; REALIZATIONS];
    g.bench_function("identical/batch/8", |b| {
        b.iter(|| {
            (0..REALIZATIONS / batch)
                .map(|k| {
                    let loops = vec![&nominal_loop; batch];
                    run_loops(&loops, &members(&identical, k * batch, batch))
                })
                .sum::<f64>()
        });
    });
    g.bench_function("dispersed/batch/8", |b| {
        b.iter(|| {
            (0..REALIZATIONS / batch)
                .map(|k| {
                    let own: Vec<&ClosedLoop> = loops[k * batch..(k + 1) * batch].iter().collect();
                    run_loops(&own, &members(&dispersed, k * batch, batch))
                })
                .sum::<f64>()
        });
    });
    g.bench_function("dispersed/alone", |b| {
        b.iter(|| {
            (0..REALIZATIONS)
                .map(|r| run_loops(&[&loops[r]], &members(&dispersed, r, 1)))
                .sum::<f64>()
        });
    });
    g.finish();
}

fn frequency_domain(c: &mut Criterion) {
    let scenario = Scenario::nominal();
    let freqs: Vec<f64> = (0..100)
        .map(|k| 1e-4 * (4.5e3f64).powf(k as f64 / 99.0))
        .collect();
    let mut g = c.benchmark_group("campaign_fd");
    g.sample_size(10);
    g.throughput(Throughput::Elements(1));
    let mut draw = 0u32;
    g.bench_function("budget_F_y1_opening_angle", |b| {
        b.iter(|| {
            draw = draw.wrapping_add(1);
            let angle = 59.0 + 2.0 * ((draw as f64 * 0.618_034) % 1.0);
            // As a campaign realisation: the edited scenario validated,
            // then its loop built.
            let s = scenario
                .with_overrides(&[Override::new("geometry.opening_angle_deg", angle)])
                .expect("valid angle");
            let cl = ClosedLoop::new(&s, SchemeKind::Optimal).expect("stable");
            let inputs: Vec<usize> = (0..cl.inputs.len())
                .filter(|&i| cl.inputs[i].starts_with("noise_"))
                .collect();
            let out = [cl.output("F_y1").expect("output exists")];
            let total: f64 = freqs
                .iter()
                .map(|&f| {
                    cl.frequency_response(&inputs, &out, f)
                        .iter()
                        .map(|h| h.norm_sqr())
                        .sum::<f64>()
                })
                .sum();
            black_box(total)
        });
    });
    g.finish();
}

criterion_group!(benches, time_domain, dispersed_loops, frequency_domain);
criterion_main!(benches);
