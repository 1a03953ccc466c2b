//! Time-domain runs of a closed loop from Python: the scenario's noise
//! (`ScenarioDrive`, seeded) and/or the caller's input series, stepped by
//! the library's `Stepper` for several realisations at once, the selected
//! outputs collected into one array.

use dfacs::dynamics::{ClosedLoop, InputSource, OutputSink, ScenarioDrive, SinkError, Stepper};
use dfacs::experiments::Cancel;
use dfacs::scenario::Scenario;
use nalgebra::DMatrix;

use crate::errors::Failure;

/// Most values a run may return (outputs x realisations x steps): 2^28,
/// 2 GiB of float64.
pub const MAX_VALUES: u64 = 1 << 28;

/// One input series of the caller: the loop input's index and its values,
/// `steps` of them for every realisation, or `steps x realisations`.
pub struct Series {
    /// Index into the loop's inputs.
    pub input: usize,
    /// Row-major values: `[step]` or `[step * realisations + r]`.
    pub values: Vec<f64>,
    /// One column per realisation.
    pub per_realization: bool,
}

/// The scenario's noise (if any) plus the caller's series.
struct Drive {
    noise: Option<ScenarioDrive>,
    series: Vec<Series>,
    realizations: usize,
}

impl InputSource for Drive {
    fn fill(&mut self, step: u64, w: &mut DMatrix<f64>) {
        if let Some(noise) = &mut self.noise {
            noise.fill(step, w);
        }
        let k = step as usize;
        for s in &self.series {
            for r in 0..self.realizations {
                let v = if s.per_realization {
                    s.values[k * self.realizations + r]
                } else {
                    s.values[k]
                };
                w[(s.input, r)] += v;
            }
        }
    }

    fn active_inputs(&self) -> Option<Vec<usize>> {
        let mut active: Vec<usize> = self
            .noise
            .as_ref()
            .map(|n| n.active_inputs().unwrap_or_default())
            .unwrap_or_default();
        active.extend(self.series.iter().map(|s| s.input));
        active.sort_unstable();
        active.dedup();
        Some(active)
    }
}

/// Keeps every selected output, `values[(output * R + r) * steps + step]`,
/// and stops the run when `cancel` is set.
struct Collect {
    values: Vec<f64>,
    steps: usize,
    realizations: usize,
    cancel: Cancel,
}

impl OutputSink for Collect {
    fn accept(&mut self, step: u64, y: &DMatrix<f64>) -> Result<(), SinkError> {
        if step.is_multiple_of(1024) && self.cancel.is_cancelled() {
            return Err(SinkError::new("interrupted"));
        }
        let k = step as usize;
        for o in 0..y.nrows() {
            for r in 0..self.realizations {
                self.values[(o * self.realizations + r) * self.steps + k] = y[(o, r)];
            }
        }
        Ok(())
    }
}

/// What a run is asked for.
pub struct Request {
    /// The outputs to return, by name.
    pub outputs: Vec<String>,
    /// Steps of the loop period.
    pub steps: usize,
    /// Realisations stepped together.
    pub realizations: usize,
    /// Noise seed (realisation r draws the streams `stream_rng(seed, r, channel)`),
    /// or `None` for no noise.
    pub noise_seed: Option<u64>,
    /// "Degraded stability" thrust noise.
    pub degraded: bool,
    /// The caller's input series.
    pub series: Vec<Series>,
}

/// Runs `request` on `cl` (the loop of `scenario`) from rest: the outputs'
/// values, `[(output * R + r) * steps + step]`.
pub fn run(
    cl: &ClosedLoop,
    scenario: &Scenario,
    request: Request,
    cancel: &Cancel,
) -> Result<Vec<f64>, Failure> {
    let names: Vec<&str> = request.outputs.iter().map(String::as_str).collect();
    let mut stepper = Stepper::new(cl, &names, request.realizations)?;
    let noise = match request.noise_seed {
        Some(seed) => Some(ScenarioDrive::new(
            cl,
            scenario,
            seed,
            0,
            request.realizations,
            request.degraded,
        )?),
        None => None,
    };
    let mut drive = Drive {
        noise,
        series: request.series,
        realizations: request.realizations,
    };
    let mut sink = Collect {
        values: vec![0.0; names.len() * request.realizations * request.steps],
        steps: request.steps,
        realizations: request.realizations,
        cancel: cancel.clone(),
    };
    stepper.run(request.steps as u64, &mut drive, &mut sink)?;
    Ok(sink.values)
}
