//! Peer-comparison run of the stepper against `scipy.signal.dlsim`.
//!
//! Builds the nominal optimal closed loop, generates `N` steps of
//! deterministic inputs (sinusoids on the injection and guidance inputs,
//! splitmix64 uniform values on the 44 noise inputs, zero on the loop
//! breakers), runs one realisation from rest and writes, into `DIR`:
//!
//! * `inputs.f64`: `N x 80` little-endian f64, row-major (step-major);
//! * `outputs.f64`: `N x p` little-endian f64, row-major, the selected
//!   outputs `y[n] = C x[n] + D w[n]`, `x[n+1] = A x[n] + B w[n]`, `x[0] = 0`;
//! * `peer.json`: shapes, names, `dt_s` and the timings (median of `RUNS`
//!   runs at R = 1 and at R = 32 with every realisation fed the same inputs)
//!   of the structured [`Stepper`] stepping the inputs that are nonzero here
//!   (noise and sines; the loop breakers stay zero), and of the
//!   [`DenseStepper`] for reference.
//!
//! `scripts/peer_dlsim.py` runs this and compares.
//!
//! ```text
//! cargo run --release --example peer_step -p dfacs-dynamics -- [DIR] [N]
//! ```

use std::error::Error;
use std::fs;
use std::path::PathBuf;
use std::time::Instant;

use dfacs_dynamics::{ClosedLoop, DenseStepper, InputSource, OutputSink, SinkError, Stepper};
use dfacs_geometry::SchemeKind;
use dfacs_scenario::Scenario;
use nalgebra::DMatrix;

/// Default number of steps.
const DEFAULT_STEPS: usize = 20_000;

/// Timed runs per configuration (the median is reported).
const RUNS: usize = 5;

/// Realisations of the multi-realisation timing.
const R_MANY: usize = 32;

/// Selected outputs (the same set as `benches/step.rs`).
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

/// Sinusoidal inputs: (name, amplitude, frequency in Hz).
const SINES: [(&str, f64, f64); 5] = [
    ("inj_F_X", 1e-6, 1e-3),
    ("inj_F_y1", 1e-9, 1.3e-2),
    ("inj_N_z2", 1e-12, 3.7e-2),
    ("guidance_H", 1e-7, 2e-4),
    ("guidance_Phi", 1e-7, 5e-3),
];

/// splitmix64: a fixed, dependency-free pseudo-random sequence.
fn splitmix64(state: &mut u64) -> u64 {
    *state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
    let mut z = *state;
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// Uniform in [-1, 1).
fn uniform(state: &mut u64) -> f64 {
    (splitmix64(state) >> 11) as f64 * (2.0 / (1u64 << 53) as f64) - 1.0
}

/// Representative amplitude of a noise input, by the unit its name implies.
fn noise_scale(name: &str) -> f64 {
    if name.starts_with("noise_thrust_") {
        1e-7
    } else if name.starts_with("noise_sus_") {
        1e-12
    } else if name.starts_with("noise_acc_") {
        1e-14
    } else {
        // Sensor noise: metres or radians.
        1e-9
    }
}

/// Deterministic inputs, `steps x n_inputs`, row `k` the inputs of step `k`.
fn make_inputs(cl: &ClosedLoop, steps: usize) -> Result<DMatrix<f64>, Box<dyn Error>> {
    let m = cl.inputs.len();
    let mut u = DMatrix::<f64>::zeros(steps, m);
    let mut rng = 0x5EED_u64;
    for (j, name) in cl.inputs.iter().enumerate() {
        if name.starts_with("noise_") {
            let scale = noise_scale(name);
            for k in 0..steps {
                u[(k, j)] = scale * uniform(&mut rng);
            }
        }
    }
    for (name, amp, freq_hz) in SINES {
        let j = cl.input(name)?;
        for k in 0..steps {
            let t_s = k as f64 * cl.dt_s;
            u[(k, j)] = amp * (2.0 * std::f64::consts::PI * freq_hz * t_s).sin();
        }
    }
    Ok(u)
}

/// Copies realisation 0's outputs into a preallocated `steps x p` buffer
/// (row-major) and sums every realisation's outputs.
struct Capture {
    rows: Vec<f64>,
    sum: f64,
}

impl OutputSink for Capture {
    fn accept(&mut self, step: u64, y: &DMatrix<f64>) -> Result<(), SinkError> {
        let p = y.nrows();
        let k = step as usize;
        self.rows[k * p..(k + 1) * p].copy_from_slice(y.column(0).as_slice());
        self.sum += y.sum();
        Ok(())
    }
}

/// Pre-generated inputs (`u` transposed: column `step` holds that step's
/// inputs), the same in every realisation, as dlsim gets them.
struct Pregenerated {
    u_t: DMatrix<f64>,
    realizations: usize,
}

impl InputSource for Pregenerated {
    fn fill(&mut self, step: u64, w: &mut DMatrix<f64>) {
        let col = self.u_t.column(step as usize);
        for mut c in w.column_iter_mut() {
            c.copy_from(&col);
        }
    }

    fn fill_rows(&mut self, step: u64, inputs: &[usize], w: &mut [f64]) -> bool {
        let col = self.u_t.column(step as usize);
        let r = self.realizations;
        for (k, &i) in inputs.iter().enumerate() {
            w[k * r..(k + 1) * r].fill(col[i]);
        }
        true
    }
}

/// The inputs `make_inputs` sets nonzero.
fn driven_inputs(cl: &ClosedLoop) -> Vec<&str> {
    cl.inputs
        .iter()
        .map(String::as_str)
        .filter(|n| n.starts_with("noise_") || SINES.iter().any(|s| s.0 == *n))
        .collect()
}

/// One run of `steps` steps at `realizations` realisations (every column
/// fed row `step` of `u`): its wall time and captured outputs, with the
/// structured stepper or (`dense`) the dense one.
fn run_once(
    cl: &ClosedLoop,
    u: &DMatrix<f64>,
    realizations: usize,
    dense: bool,
) -> Result<(f64, Capture), Box<dyn Error>> {
    let steps = u.nrows();
    let mut sink = Capture {
        rows: vec![0.0; steps * OUTPUTS.len()],
        sum: 0.0,
    };
    let mut source = Pregenerated {
        u_t: u.transpose(),
        realizations,
    };
    let start;
    if dense {
        let mut stepper = DenseStepper::new(cl, &OUTPUTS, realizations)?;
        start = Instant::now();
        stepper.run(steps as u64, &mut source, &mut sink)?;
    } else {
        let mut stepper = Stepper::with_inputs(cl, &OUTPUTS, &driven_inputs(cl), realizations)?;
        start = Instant::now();
        stepper.run(steps as u64, &mut source, &mut sink)?;
    }
    let elapsed_s = start.elapsed().as_secs_f64();
    std::hint::black_box(sink.sum);
    Ok((elapsed_s, sink))
}

fn to_le_bytes_row_major(m: &DMatrix<f64>) -> Vec<u8> {
    let mut bytes = Vec::with_capacity(m.len() * 8);
    for row in m.row_iter() {
        for v in row.iter() {
            bytes.extend_from_slice(&v.to_le_bytes());
        }
    }
    bytes
}

fn main() -> Result<(), Box<dyn Error>> {
    let mut args = std::env::args().skip(1);
    let dir = PathBuf::from(args.next().unwrap_or_else(|| "target/peer".into()));
    let steps: usize = match args.next() {
        Some(s) => s.parse()?,
        None => DEFAULT_STEPS,
    };
    fs::create_dir_all(&dir)?;

    let cl = ClosedLoop::new(&Scenario::nominal(), SchemeKind::Optimal)?;
    let u = make_inputs(&cl, steps)?;

    let mut times_1 = Vec::new();
    let mut capture = None;
    for _ in 0..RUNS {
        let (t, c) = run_once(&cl, &u, 1, false)?;
        times_1.push(t);
        capture = Some(c);
    }
    let capture = capture.expect("RUNS > 0");

    let mut times_many = Vec::new();
    let mut max_diff_many = 0.0_f64;
    for _ in 0..RUNS {
        let (t, c) = run_once(&cl, &u, R_MANY, false)?;
        times_many.push(t);
        for (a, b) in c.rows.iter().zip(&capture.rows) {
            max_diff_many = max_diff_many.max((a - b).abs());
        }
    }

    let mut dense_1 = Vec::new();
    let mut dense_many = Vec::new();
    for _ in 0..RUNS {
        dense_1.push(run_once(&cl, &u, 1, true)?.0);
        dense_many.push(run_once(&cl, &u, R_MANY, true)?.0);
    }
    let dense_us_1 = 1e6 * dfacs_noise::median(dense_1) / steps as f64;
    let dense_us_many = 1e6 * dfacs_noise::median(dense_many) / (steps * R_MANY) as f64;

    let t1_s = dfacs_noise::median(times_1.clone());
    let tm_s = dfacs_noise::median(times_many.clone());
    let us_per_step_1 = 1e6 * t1_s / steps as f64;
    let us_per_step_many = 1e6 * tm_s / (steps * R_MANY) as f64;

    fs::write(dir.join("inputs.f64"), to_le_bytes_row_major(&u))?;
    let y = DMatrix::from_row_slice(steps, OUTPUTS.len(), &capture.rows);
    fs::write(dir.join("outputs.f64"), to_le_bytes_row_major(&y))?;
    let header = serde_json::json!({
        "dt_s": cl.dt_s,
        "steps": steps,
        "dtype": "<f8",
        "order": "row-major",
        "inputs_file": "inputs.f64",
        "inputs_shape": [steps, cl.inputs.len()],
        "inputs": cl.inputs,
        "outputs_file": "outputs.f64",
        "outputs_shape": [steps, OUTPUTS.len()],
        "outputs": OUTPUTS,
        "timing": {
            "runs": RUNS,
            "r1_seconds": times_1,
            "r1_median_s": t1_s,
            "r1_us_per_realisation_step": us_per_step_1,
            "r_many": R_MANY,
            "r_many_seconds": times_many,
            "r_many_median_s": tm_s,
            "r_many_us_per_realisation_step": us_per_step_many,
            "r_many_max_abs_diff_from_r1": max_diff_many,
            "dense_r1_us_per_realisation_step": dense_us_1,
            "dense_r_many_us_per_realisation_step": dense_us_many,
        },
    });
    fs::write(
        dir.join("peer.json"),
        serde_json::to_string_pretty(&header)?,
    )?;
    eprintln!(
        "peer_step: {steps} steps; R=1 {us_per_step_1:.3} us/step, R={R_MANY} \
         {us_per_step_many:.3} us/realisation-step (dense {dense_us_1:.3}, \
         {dense_us_many:.3}); wrote {}",
        dir.display()
    );
    Ok(())
}
