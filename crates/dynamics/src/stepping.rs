//! Time-domain stepping of a [`ClosedLoop`] for R realisations at once.
//!
//! The state of all realisations is one `n x R` matrix, so each step is two
//! matrix products (`A X + B W`), and the selected outputs a third. Inputs
//! come from a caller's [`InputSource`], outputs go to a caller's
//! [`OutputSink`]: the engine owns no randomness and no I/O. The inner loop
//! allocates nothing. One realisation is the same code with `R = 1`.

use nalgebra::DMatrix;

use crate::{ClosedLoop, DynamicsError};

/// Supplies the inputs of every realisation at each step.
pub trait InputSource {
    /// Fills `w` (`n_inputs x R`, zeroed by the engine) for step `step`.
    fn fill(&mut self, step: u64, w: &mut DMatrix<f64>);
}

/// Receives the selected outputs of every realisation at each step.
pub trait OutputSink {
    /// Called with `y` (`n_selected x R`) for step `step`.
    fn accept(&mut self, step: u64, y: &DMatrix<f64>);
}

impl<F: FnMut(u64, &mut DMatrix<f64>)> InputSource for F {
    fn fill(&mut self, step: u64, w: &mut DMatrix<f64>) {
        self(step, w)
    }
}

/// Collects every selected output of every step (for tests and short runs).
#[derive(Default, Debug, Clone)]
pub struct Recorder {
    /// `samples[step]` is the `n_selected x R` output matrix of that step.
    pub samples: Vec<DMatrix<f64>>,
}

impl OutputSink for Recorder {
    fn accept(&mut self, _step: u64, y: &DMatrix<f64>) {
        self.samples.push(y.clone());
    }
}

impl Recorder {
    /// The series of one selected output in one realisation.
    pub fn series(&self, output: usize, realization: usize) -> Vec<f64> {
        self.samples
            .iter()
            .map(|y| y[(output, realization)])
            .collect()
    }
}

/// Steps R realisations of a closed loop.
pub struct Stepper<'a> {
    loop_: &'a ClosedLoop,
    selected: Vec<usize>,
    c: DMatrix<f64>,
    d: DMatrix<f64>,
    x: DMatrix<f64>,
    x_next: DMatrix<f64>,
    w: DMatrix<f64>,
    y: DMatrix<f64>,
    step: u64,
}

impl<'a> Stepper<'a> {
    /// A stepper for `realizations` realisations starting at rest, emitting
    /// the outputs named in `outputs`.
    pub fn new(
        loop_: &'a ClosedLoop,
        outputs: &[&str],
        realizations: usize,
    ) -> Result<Self, DynamicsError> {
        let selected = outputs
            .iter()
            .map(|name| loop_.output(name))
            .collect::<Result<Vec<_>, _>>()?;
        let c = DMatrix::from_fn(selected.len(), loop_.a.nrows(), |i, j| {
            loop_.c[(selected[i], j)]
        });
        let d = DMatrix::from_fn(selected.len(), loop_.b.ncols(), |i, j| {
            loop_.d[(selected[i], j)]
        });
        let n = loop_.a.nrows();
        Ok(Stepper {
            loop_,
            c,
            d,
            x: DMatrix::zeros(n, realizations),
            x_next: DMatrix::zeros(n, realizations),
            w: DMatrix::zeros(loop_.b.ncols(), realizations),
            y: DMatrix::zeros(selected.len(), realizations),
            selected,
            step: 0,
        })
    }

    /// Sets the state of every realisation (`n x R`).
    pub fn set_state(&mut self, x: &DMatrix<f64>) {
        self.x.copy_from(x);
    }

    /// The current state (`n x R`).
    pub fn state(&self) -> &DMatrix<f64> {
        &self.x
    }

    /// Runs `steps` steps, feeding `sink` the outputs of each. Stops at the
    /// first non-finite output, naming the step and the output.
    pub fn run(
        &mut self,
        steps: u64,
        source: &mut impl InputSource,
        sink: &mut impl OutputSink,
    ) -> Result<(), DynamicsError> {
        for _ in 0..steps {
            self.w.fill(0.0);
            source.fill(self.step, &mut self.w);
            self.y.gemm(1.0, &self.c, &self.x, 0.0);
            self.y.gemm(1.0, &self.d, &self.w, 1.0);
            if let Some(bad) = self.y.iter().position(|v| !v.is_finite()) {
                let row = bad % self.y.nrows();
                return Err(DynamicsError::NonFinite {
                    step: self.step,
                    output: self.loop_.outputs[self.selected[row]].clone(),
                });
            }
            sink.accept(self.step, &self.y);
            self.x_next.gemm(1.0, &self.loop_.a, &self.x, 0.0);
            self.x_next.gemm(1.0, &self.loop_.b, &self.w, 1.0);
            std::mem::swap(&mut self.x, &mut self.x_next);
            self.step += 1;
        }
        Ok(())
    }
}
