//! Closed-loop stepping throughput by realisation count R.
//!
//! Group `step`, one criterion "element" per realisation-step, on the
//! nominal optimal closed loop (n = 60 states, m = 80 inputs, p = 12
//! selected outputs):
//!
//! * `dense_stepper/R`: [`DenseStepper::run`] (two `gemm`s for the state,
//!   two for the outputs, all R realisations at once; this was `stepper/R`
//!   before the structured engine);
//! * `gemv_baseline/R`: the same arithmetic as four `gemv`s per
//!   realisation, on the same matrices, with the same inputs and sink;
//! * `dense_stepper_noise/R`: the dense stepper fed by [`ScenarioDrive`]:
//!   all 44 scenario noise channels generated per realisation (degraded
//!   thrust; this was `stepper_noise/R`);
//! * `stepper/R`: the structured [`Stepper`] (compiled sparse factor
//!   chain, realisations in lanes) with the four driven inputs declared;
//! * `stepper_all_inputs/R`: the same with all 80 inputs stepped (a
//!   source that does not declare its inputs);
//! * `stepper_noise/R`: the structured stepper fed by [`ScenarioDrive`]
//!   (which declares its 44 noise inputs), noise generation included;
//! * `noise_only/R`: the [`ScenarioDrive`] alone filling the 44 inputs
//!   (what `stepper_noise` spends on noise);
//! * `stepper_engine/R`: the structured stepper on the 44 noise inputs of
//!   `stepper_noise` with a source that costs nothing (it leaves the
//!   inputs as they are): the engine alone. `stepper/R` and the dense
//!   groups pay for their source's four sines per realisation-step too.
//!
//! All run the dense equivalent of
//! `2 n (n + m) + 2 p (n + m)` flops per realisation-step (printed at
//! start): GFLOP/s = that count / (ns per element).
//!
//! Inputs are zero except four deterministic sinusoids (a S/C force and a
//! TM force injection, an IFO noise channel and a guidance channel); the
//! sink sums every output so nothing is optimised away.
//!
//! ```text
//! cargo bench -p dfacs-dynamics --features bench --bench step
//! ```

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use dfacs_dynamics::{
    ClosedLoop, DenseStepper, InputSource, OutputSink, ScenarioDrive, SinkError, Stepper,
};
use dfacs_geometry::SchemeKind;
use dfacs_scenario::Scenario;
use nalgebra::DMatrix;

/// Steps per criterion iteration.
const STEPS: u64 = 1000;

/// Realisation counts.
const REALIZATIONS: [usize; 4] = [1, 8, 32, 128];

/// Selected outputs: the science and suspension channels a Monte Carlo
/// run would keep.
const OUTPUTS: [&str; 12] = [
    "x1_ifo",
    "x2_ifo",
    "eta1_ifo",
    "phi1_ifo",
    "F_y1",
    "F_z1",
    "F_y2",
    "F_z2",
    "tm1_acc_x",
    "tm2_acc_x",
    "sc_Theta",
    "sc_Phi",
];

/// The nonzero inputs: (name, amplitude, angular frequency in rad/step).
const DRIVES: [(&str, f64, f64); 4] = [
    ("inj_F_X", 1e-6, 2e-3),
    ("inj_F_y1", 1e-9, 7e-3),
    ("noise_x1_ifo", 1e-12, 0.9),
    ("guidance_H", 1e-7, 3e-4),
];

/// Sums every output it is handed.
#[derive(Default)]
struct SumSink(f64);

impl OutputSink for SumSink {
    fn accept(&mut self, _step: u64, y: &DMatrix<f64>) -> Result<(), SinkError> {
        self.0 += y.sum();
        Ok(())
    }
}

/// An input source writing the [`DRIVES`] sinusoids, phase-shifted per
/// realisation, into the (zeroed) `n_inputs x R` matrix.
fn drive(cl: &ClosedLoop) -> impl FnMut(u64, &mut DMatrix<f64>) {
    let drives: Vec<(usize, f64, f64)> = DRIVES
        .iter()
        .map(|&(name, amp, omega)| (cl.input(name).expect("input exists"), amp, omega))
        .collect();
    move |step, w| {
        let t = step as f64;
        for r in 0..w.ncols() {
            let phase = 0.1 * r as f64;
            for &(i, amp, omega) in &drives {
                w[(i, r)] = amp * (omega * t + phase).sin();
            }
        }
    }
}

/// A source declaring the inputs it holds and writing nothing.
struct Quiet(Vec<usize>);

impl InputSource for Quiet {
    fn fill(&mut self, _step: u64, _w: &mut DMatrix<f64>) {}

    fn active_inputs(&self) -> Option<Vec<usize>> {
        Some(self.0.clone())
    }

    fn fill_rows(&mut self, _step: u64, _inputs: &[usize], _w: &mut [f64]) -> bool {
        true
    }
}

/// Flops of the dense equivalent per realisation-step.
fn flops_per_realisation_step(n: usize, m: usize, p: usize) -> usize {
    2 * n * (n + m) + 2 * p * (n + m)
}

/// The per-realisation matrix-vector baseline: state and outputs of every
/// realisation by `gemv`, on the stepper's matrices.
struct GemvLoop {
    a: DMatrix<f64>,
    b: DMatrix<f64>,
    c: DMatrix<f64>,
    d: DMatrix<f64>,
    x: DMatrix<f64>,
    x_next: DMatrix<f64>,
    w: DMatrix<f64>,
    y: DMatrix<f64>,
    step: u64,
}

impl GemvLoop {
    fn new(cl: &ClosedLoop, selected: &[usize], realizations: usize) -> Self {
        let n = cl.a.nrows();
        let m = cl.b.ncols();
        let p = selected.len();
        GemvLoop {
            a: cl.a.clone(),
            b: cl.b.clone(),
            c: DMatrix::from_fn(p, n, |i, j| cl.c[(selected[i], j)]),
            d: DMatrix::from_fn(p, m, |i, j| cl.d[(selected[i], j)]),
            x: DMatrix::zeros(n, realizations),
            x_next: DMatrix::zeros(n, realizations),
            w: DMatrix::zeros(m, realizations),
            y: DMatrix::zeros(p, realizations),
            step: 0,
        }
    }

    fn run(
        &mut self,
        steps: u64,
        source: &mut impl FnMut(u64, &mut DMatrix<f64>),
        sink: &mut impl OutputSink,
    ) {
        for _ in 0..steps {
            self.w.fill(0.0);
            source(self.step, &mut self.w);
            for r in 0..self.x.ncols() {
                let (x, w) = (self.x.column(r), self.w.column(r));
                let mut y = self.y.column_mut(r);
                y.gemv(1.0, &self.c, &x, 0.0);
                y.gemv(1.0, &self.d, &w, 1.0);
                let mut x_next = self.x_next.column_mut(r);
                x_next.gemv(1.0, &self.a, &x, 0.0);
                x_next.gemv(1.0, &self.b, &w, 1.0);
            }
            sink.accept(self.step, &self.y)
                .expect("the bench's sink never fails");
            std::mem::swap(&mut self.x, &mut self.x_next);
            self.step += 1;
        }
    }
}

fn step(c: &mut Criterion) {
    let scenario = Scenario::nominal();
    let cl = ClosedLoop::new(&scenario, SchemeKind::Optimal)
        .expect("the nominal optimal loop is stable");
    let selected: Vec<usize> = OUTPUTS
        .iter()
        .map(|name| cl.output(name).expect("output exists"))
        .collect();
    let (n, m, p) = (cl.a.nrows(), cl.b.ncols(), OUTPUTS.len());
    let flops = flops_per_realisation_step(n, m, p);
    eprintln!(
        "step: n = {n}, m = {m}, p = {p}: dense equivalent {flops} flops per \
         realisation-step; GFLOP/s = {flops} / (ns per element)"
    );

    let mut g = c.benchmark_group("step");
    for r in REALIZATIONS {
        g.throughput(Throughput::Elements(r as u64 * STEPS));

        let mut dense = DenseStepper::new(&cl, &OUTPUTS, r).expect("outputs exist");
        let mut source = drive(&cl);
        let mut sink = SumSink::default();
        g.bench_with_input(BenchmarkId::new("dense_stepper", r), &r, |bch, _| {
            bch.iter(|| {
                dense
                    .run(STEPS, &mut source, &mut sink)
                    .expect("bounded inputs stay finite");
                black_box(sink.0)
            })
        });

        let mut dense = DenseStepper::new(&cl, &OUTPUTS, r).expect("outputs exist");
        let mut noise = ScenarioDrive::new(&cl, &scenario, 1, 0, r, true)
            .expect("the nominal noise channels are valid");
        let mut sink = SumSink::default();
        g.bench_with_input(BenchmarkId::new("dense_stepper_noise", r), &r, |bch, _| {
            bch.iter(|| {
                dense
                    .run(STEPS, &mut noise, &mut sink)
                    .expect("stationary noise stays finite");
                black_box(sink.0)
            })
        });

        let driven: Vec<&str> = DRIVES.iter().map(|d| d.0).collect();
        let mut stepper = Stepper::with_inputs(&cl, &OUTPUTS, &driven, r).expect("outputs exist");
        let mut source = drive(&cl);
        let mut sink = SumSink::default();
        g.bench_with_input(BenchmarkId::new("stepper", r), &r, |bch, _| {
            bch.iter(|| {
                stepper
                    .run(STEPS, &mut source, &mut sink)
                    .expect("bounded inputs stay finite");
                black_box(sink.0)
            })
        });
        if let Some(p) = stepper.program() {
            if r == 1 {
                eprintln!(
                    "stepper: {} slots, {} signal rows, {} terms (multiply-adds) per realisation-step",
                    p.n_slots(),
                    p.n_signal_rows(),
                    p.n_terms()
                );
            }
        }

        let mut stepper = Stepper::new(&cl, &OUTPUTS, r).expect("outputs exist");
        let mut source = drive(&cl);
        let mut sink = SumSink::default();
        g.bench_with_input(BenchmarkId::new("stepper_all_inputs", r), &r, |bch, _| {
            bch.iter(|| {
                stepper
                    .run(STEPS, &mut source, &mut sink)
                    .expect("bounded inputs stay finite");
                black_box(sink.0)
            })
        });

        let mut stepper = Stepper::new(&cl, &OUTPUTS, r).expect("outputs exist");
        let mut noise = ScenarioDrive::new(&cl, &scenario, 1, 0, r, true)
            .expect("the nominal noise channels are valid");
        let mut sink = SumSink::default();
        g.bench_with_input(BenchmarkId::new("stepper_noise", r), &r, |bch, _| {
            bch.iter(|| {
                stepper
                    .run(STEPS, &mut noise, &mut sink)
                    .expect("stationary noise stays finite");
                black_box(sink.0)
            })
        });
        if let Some(p) = stepper.program() {
            if r == 1 {
                eprintln!(
                    "stepper_noise: {} active inputs, {} slots, {} terms per realisation-step",
                    p.active_inputs().len(),
                    p.n_slots(),
                    p.n_terms()
                );
            }
        }

        let mut noise = ScenarioDrive::new(&cl, &scenario, 1, 0, r, true)
            .expect("the nominal noise channels are valid");
        let inputs = noise
            .active_inputs()
            .expect("the drive declares its inputs");
        let mut rows = vec![0.0; inputs.len() * r];
        let mut step = 0u64;
        g.bench_with_input(BenchmarkId::new("noise_only", r), &r, |bch, _| {
            bch.iter(|| {
                for _ in 0..STEPS {
                    noise.fill_rows(step, &inputs, &mut rows);
                    step += 1;
                }
                black_box(rows[0])
            })
        });

        let mut stepper = Stepper::new(&cl, &OUTPUTS, r).expect("outputs exist");
        let mut quiet = Quiet(inputs.clone());
        let mut sink = SumSink::default();
        g.bench_with_input(BenchmarkId::new("stepper_engine", r), &r, |bch, _| {
            bch.iter(|| {
                stepper
                    .run(STEPS, &mut quiet, &mut sink)
                    .expect("zero inputs stay finite");
                black_box(sink.0)
            })
        });

        let mut baseline = GemvLoop::new(&cl, &selected, r);
        let mut source = drive(&cl);
        let mut sink = SumSink::default();
        g.bench_with_input(BenchmarkId::new("gemv_baseline", r), &r, |bch, _| {
            bch.iter(|| {
                baseline.run(STEPS, &mut source, &mut sink);
                black_box(sink.0)
            })
        });
    }
    g.finish();
}

criterion_group!(benches, step);
criterion_main!(benches);
