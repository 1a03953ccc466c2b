//! Frequency-response throughput on the nominal optimal closed loop, 1000
//! log-spaced frequencies 1e-5..4.9 Hz (one criterion "element" per
//! frequency), in two shapes:
//!
//! - `all_to_all`: every input (80) to every output (90);
//! - `budget`: every noise source (44) to one output (F_y1), the shape of
//!   `dfacs budget` and of every noise-budget metric.
//!
//! Each shape is timed through [`ResponseMap`] (one complex LU of `z I - A`
//! per frequency, solved from the smaller side; `*_at_each`: the same with
//! the frequencies spread over every core) and through the previous
//! path as the baseline in the same run (`*_nalgebra_lu`: nalgebra's LU of
//! `z I - A` solved against every selected column of `B`, then `C X + D`).
//!
//! ```text
//! cargo bench -p dfacs-dynamics --features bench --bench freqresp
//! ```

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use dfacs_dynamics::{ClosedLoop, ResponseMap};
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

/// The previous frequency response: nalgebra's complex LU of `z I - A`,
/// solved against the selected columns of `B`, then `C X + D`.
fn nalgebra_lu(
    cl: &ClosedLoop,
    inputs: &[usize],
    outputs: &[usize],
    freq_hz: f64,
) -> DMatrix<Complex<f64>> {
    let n = cl.a.nrows();
    let z = Complex::from_polar(1.0, 2.0 * std::f64::consts::PI * freq_hz * cl.dt_s);
    let m = DMatrix::from_fn(n, n, |i, j| {
        let a = Complex::new(-cl.a[(i, j)], 0.0);
        if i == j {
            a + z
        } else {
            a
        }
    });
    let rhs = DMatrix::from_fn(n, inputs.len(), |i, j| {
        Complex::new(cl.b[(i, inputs[j])], 0.0)
    });
    let x = m.lu().solve(&rhs).expect("zI - A is invertible");
    let c = DMatrix::from_fn(outputs.len(), n, |r, k| {
        Complex::new(cl.c[(outputs[r], k)], 0.0)
    });
    let mut h = DMatrix::from_fn(outputs.len(), inputs.len(), |r, j| {
        Complex::new(cl.d[(outputs[r], inputs[j])], 0.0)
    });
    h.gemm(Complex::new(1.0, 0.0), &c, &x, Complex::new(1.0, 0.0));
    h
}

fn freqresp(c: &mut Criterion) {
    let cl = ClosedLoop::new(&Scenario::nominal(), SchemeKind::Optimal)
        .expect("the nominal optimal loop is stable");
    let all_inputs: Vec<usize> = (0..cl.inputs.len()).collect();
    let all_outputs: Vec<usize> = (0..cl.outputs.len()).collect();
    let sources: Vec<usize> = (0..cl.inputs.len())
        .filter(|&i| cl.inputs[i].starts_with("noise_"))
        .collect();
    let fy1 = vec![cl.output("F_y1").expect("F_y1 is an output")];
    let freqs_hz = frequencies_hz();

    let mut g = c.benchmark_group("freqresp");
    g.sample_size(10);
    g.throughput(Throughput::Elements(N_FREQ as u64));
    for (shape, inputs, outputs) in [
        ("all_to_all", &all_inputs, &all_outputs),
        ("budget", &sources, &fy1),
    ] {
        g.bench_function(format!("{shape}_response_map"), |bch| {
            bch.iter(|| {
                let map = ResponseMap::new(&cl, inputs, outputs);
                for &f in &freqs_hz {
                    black_box(map.at(f));
                }
            })
        });
        // The same on every core (the global rayon pool: 2 threads here).
        g.bench_function(format!("{shape}_response_map_at_each"), |bch| {
            bch.iter(|| {
                let map = ResponseMap::new(&cl, inputs, outputs);
                black_box(map.at_each(&freqs_hz));
            })
        });
        g.bench_function(format!("{shape}_nalgebra_lu"), |bch| {
            bch.iter(|| {
                for &f in &freqs_hz {
                    black_box(nalgebra_lu(&cl, inputs, outputs, f));
                }
            })
        });
    }
    g.finish();
}

criterion_group!(benches, freqresp);
criterion_main!(benches);
