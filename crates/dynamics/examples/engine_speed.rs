//! Times the structured stepper alone (inputs left as they are, no sink
//! work), ns per realisation-step, for a few realisation counts.
use std::time::Instant;

use dfacs_dynamics::{ClosedLoop, InputSource, OutputSink, ScenarioDrive, SinkError, Stepper};
use dfacs_geometry::SchemeKind;
use dfacs_scenario::Scenario;
use nalgebra::DMatrix;

struct Quiet(Vec<usize>);
impl InputSource for Quiet {
    fn fill(&mut self, _: u64, _: &mut DMatrix<f64>) {}
    fn active_inputs(&self) -> Option<Vec<usize>> {
        Some(self.0.clone())
    }
    fn fill_rows(&mut self, _: u64, _: &[usize], _: &mut [f64]) -> bool {
        true
    }
}
struct Nothing;
impl OutputSink for Nothing {
    fn accept(&mut self, _: u64, y: &DMatrix<f64>) -> Result<(), SinkError> {
        std::hint::black_box(y);
        Ok(())
    }
}

fn main() {
    if std::env::args().any(|a| a == "--orders") {
        orders();
        return;
    }
    let s = Scenario::nominal();
    let cl = ClosedLoop::new(&s, SchemeKind::Optimal).unwrap();
    let outputs = [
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
    let noise = ScenarioDrive::new(&cl, &s, 1, 0, 1, true).unwrap();
    let active = noise.active_inputs().unwrap();
    let only: Option<usize> = std::env::args()
        .skip_while(|a| a != "--r")
        .nth(1)
        .map(|v| v.parse().expect("--r N"));
    for r in [1usize, 8, 32, 128] {
        if only.is_some_and(|o| o != r) {
            continue;
        }
        let mut st = Stepper::new(&cl, &outputs, r).unwrap();
        let steps = 200_000 / r as u64 + 1000;
        let mut best = f64::MAX;
        for _ in 0..5 {
            let t = Instant::now();
            st.run(steps, &mut Quiet(active.clone()), &mut Nothing)
                .unwrap();
            best = best.min(t.elapsed().as_secs_f64() * 1e9 / (steps as f64 * r as f64));
        }
        let mut drive = ScenarioDrive::new(&cl, &s, 1, 0, r, true).unwrap();
        let mut rows = vec![0.0; active.len() * r];
        let mut nbest = f64::MAX;
        for k in 0..5 {
            let t = Instant::now();
            for i in 0..steps {
                drive.fill_rows(k * steps + i, &active, &mut rows);
            }
            nbest = nbest.min(t.elapsed().as_secs_f64() * 1e9 / (steps as f64 * r as f64));
        }
        println!("R = {r}: engine {best:.1} ns, noise {nbest:.1} ns per realisation-step");
    }
}

/// Filter order of every scenario noise channel (printed with `--orders`).
#[allow(dead_code)]
fn orders() {
    let s = Scenario::nominal();
    let fs = s.simulation().dfacs_rate_hz;
    let f_low = s.simulation().noise_low_freq_limit_hz;
    let mut total = 0;
    for ch in s.noise().channels(true) {
        if let Some(g) = dfacs_dynamics::generator(&ch, fs, f_low).unwrap() {
            total += g.state().len();
            print!("{}:{} ", ch.name(), g.state().len());
        }
    }
    println!("\ntotal order {total}");
}
