//! Frequency-response throughput: every input to every output of the
//! nominal optimal closed loop on 1000 log-spaced frequencies
//! 1e-5..4.9 Hz, one [`ClosedLoop::frequency_response`] call per
//! frequency (one criterion "element" per frequency).
//!
//! Baseline in the same group, `lu_solve`: only the complex LU of
//! `z I - A` and its solve against all of `B` per frequency, i.e. the part
//! of each call that is not the `C X + D` contraction.
//!
//! ```text
//! cargo bench -p dfacs-dynamics --features bench --bench freqresp
//! ```

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use dfacs_dynamics::ClosedLoop;
use dfacs_geometry::SchemeKind;
use dfacs_scenario::Scenario;
use nalgebra::{Complex, DMatrix};

/// Number of frequencies.
const N_FREQ: usize = 1000;

/// `N_FREQ` log-spaced frequencies from 1e-5 Hz to 4.9 Hz (just under the
/// 5 Hz Nyquist frequency of the nominal 0.1 s step).
fn frequencies_hz() -> Vec<f64> {
    let (lo, hi) = (1e-5_f64.log10(), 4.9_f64.log10());
    (0..N_FREQ)
        .map(|k| 10f64.powf(lo + (hi - lo) * k as f64 / (N_FREQ - 1) as f64))
        .collect()
}

fn freqresp(c: &mut Criterion) {
    let cl = ClosedLoop::new(&Scenario::nominal(), SchemeKind::Optimal)
        .expect("the nominal optimal loop is stable");
    let inputs: Vec<usize> = (0..cl.inputs.len()).collect();
    let outputs: Vec<usize> = (0..cl.outputs.len()).collect();
    let freqs_hz = frequencies_hz();

    let mut g = c.benchmark_group("freqresp");
    g.sample_size(10);
    g.throughput(Throughput::Elements(N_FREQ as u64));
    g.bench_function("all_to_all_1000", |bch| {
        bch.iter(|| {
            for &f in &freqs_hz {
                black_box(cl.frequency_response(&inputs, &outputs, f));
            }
        })
    });

    let n = cl.a.nrows();
    let b = cl.b.map(|v| Complex::new(v, 0.0));
    g.bench_function("lu_solve_1000", |bch| {
        bch.iter(|| {
            for &f in &freqs_hz {
                let z = Complex::from_polar(1.0, 2.0 * std::f64::consts::PI * f * cl.dt_s);
                let m = DMatrix::from_fn(n, n, |i, j| {
                    let a = Complex::new(-cl.a[(i, j)], 0.0);
                    if i == j {
                        a + z
                    } else {
                        a
                    }
                });
                black_box(m.lu().solve(&b));
            }
        })
    });
    g.finish();
}

criterion_group!(benches, freqresp);
criterion_main!(benches);
