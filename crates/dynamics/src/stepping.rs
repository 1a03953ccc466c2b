//! Time-domain stepping of a [`ClosedLoop`] for R realisations at once.
//!
//! [`Stepper`] runs the loop's sparse factor chain compiled to a
//! straight-line program ([`Program`]): only the inputs the source can make
//! nonzero, only the signals the kept outputs and the state need, and R
//! realisations side by side in lanes so every row is a vector operation.
//! [`DenseStepper`] is the plain dense version (the state of all
//! realisations one `n x R` matrix, each step matrix products) kept as the
//! reference. Inputs come from a caller's [`InputSource`], outputs go to a
//! caller's [`OutputSink`]: the engines own no randomness and no I/O. The
//! inner loops allocate nothing. One realisation is the same code with
//! `R = 1`.

use nalgebra::DMatrix;

use crate::program::Program;
use crate::{ClosedLoop, DynamicsError};

/// Supplies the inputs of every realisation at each step.
pub trait InputSource {
    /// Fills `w` (`n_inputs x R`, zeroed by the engine) for step `step`.
    fn fill(&mut self, step: u64, w: &mut DMatrix<f64>);

    /// The inputs this source can make nonzero, sorted (`None`, the
    /// default: any). [`Stepper`] treats every other input as zero.
    fn active_inputs(&self) -> Option<Vec<usize>> {
        None
    }

    /// Fast path of [`InputSource::fill`]: writes input `inputs[k]` of
    /// realisation `r` at step `step` into `w[k * R + r]` (realisations
    /// contiguous; `w` is not zeroed) and returns `true`, or returns
    /// `false` (the default) if the source only supports `fill`.
    fn fill_rows(&mut self, step: u64, inputs: &[usize], w: &mut [f64]) -> bool {
        let _ = (step, inputs, w);
        false
    }
}

/// Why an [`OutputSink`] stopped a run: its message, causes included.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SinkError(pub String);

impl SinkError {
    /// A sink error from anything printable (`{:#}` keeps an error's causes).
    pub fn new(message: impl std::fmt::Display) -> SinkError {
        SinkError(message.to_string())
    }
}

impl std::fmt::Display for SinkError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for SinkError {}

/// Receives the selected outputs of every realisation at each step.
pub trait OutputSink {
    /// Called with `y` (`n_selected x R`) for step `step`. An error stops
    /// the run there ([`DynamicsError::Sink`], naming the step); the
    /// stepper stays usable, so the caller may finish its files and report.
    fn accept(&mut self, step: u64, y: &DMatrix<f64>) -> Result<(), SinkError>;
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
    fn accept(&mut self, _step: u64, y: &DMatrix<f64>) -> Result<(), SinkError> {
        self.samples.push(y.clone());
        Ok(())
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

/// Steps R realisations of a closed loop: the loop's factor chain
/// compiled to a sparse straight-line [`Program`] for the inputs the
/// source drives, evaluated for up to 32 realisations at a time in
/// lanes.
///
/// Realisation `r`'s results are bit-for-bit those of a one-realisation
/// run with the same inputs (see [`Program`]: lanes never interact and
/// each runs the same operation sequence). They differ from
/// [`DenseStepper`]'s by rounding only (the factor chain sums in a
/// different order than the composed dense matrices).
pub struct Stepper<'a> {
    loop_: &'a ClosedLoop,
    selected: Vec<usize>,
    declared: Option<Vec<usize>>,
    program: Option<Program>,
    realizations: usize,
    x: DMatrix<f64>,
    w: DMatrix<f64>,
    w_rows: Vec<f64>,
    y: DMatrix<f64>,
    lanes: Lanes,
    step: u64,
}

/// Work vectors in blocks of `L` realisations.
enum Lanes {
    L1(Blocks<1>),
    L2(Blocks<2>),
    L4(Blocks<4>),
    L8(Blocks<8>),
    L16(Blocks<16>),
    L32(Blocks<32>),
}

struct Blocks<const L: usize> {
    /// `blocks * n_slots` work lanes, block-major.
    v: Vec<[f64; L]>,
    y: Vec<[f64; L]>,
    next: Vec<[f64; L]>,
}

impl<const L: usize> Blocks<L> {
    fn new() -> Self {
        Blocks {
            v: Vec::new(),
            y: Vec::new(),
            next: Vec::new(),
        }
    }

    fn blocks(r: usize) -> usize {
        r.div_ceil(L)
    }

    /// Sizes the buffers for `p` and copies the state `x` (`n x R`) in.
    fn load(&mut self, p: &Program, x: &DMatrix<f64>) {
        let (n, r) = (p.n_slots(), x.ncols());
        let blocks = Self::blocks(r);
        self.v = vec![[0.0; L]; blocks * n];
        self.y = vec![[0.0; L]; p.n_outputs()];
        self.next = vec![[0.0; L]; p.n_states()];
        for j in 0..r {
            for i in 0..p.n_states() {
                self.v[(j / L) * n + i][j % L] = x[(i, j)];
            }
        }
    }

    fn store(&self, p: &Program, x: &mut DMatrix<f64>) {
        let n = p.n_slots();
        for j in 0..x.ncols() {
            for i in 0..p.n_states() {
                x[(i, j)] = self.v[(j / L) * n + i][j % L];
            }
        }
    }

    /// One step: inputs from `w_rows` (`n_active x R`), outputs into `y`.
    fn step(&mut self, p: &Program, w_rows: &[f64], y: &mut DMatrix<f64>) {
        let (n, r) = (p.n_slots(), y.ncols());
        let (nx, na) = (p.n_states(), p.active_inputs().len());
        for (b, v) in self.v.chunks_exact_mut(n).enumerate() {
            let lanes = L.min(r - b * L);
            for k in 0..na {
                let src = &w_rows[k * r + b * L..k * r + b * L + lanes];
                for (d, &x) in v[nx + k].iter_mut().zip(src) {
                    *d = x;
                }
            }
            p.eval(v, &mut self.y, &mut self.next);
            v[..nx].copy_from_slice(&self.next);
            for (i, yi) in self.y.iter().enumerate() {
                for (l, &value) in yi[..lanes].iter().enumerate() {
                    y[(i, b * L + l)] = value;
                }
            }
        }
    }
}

impl<'a> Stepper<'a> {
    /// A stepper for `realizations` realisations starting at rest, emitting
    /// the outputs named in `outputs`. The inputs stepped are those the
    /// source of each [`Stepper::run`] declares active (all if it does not
    /// say).
    pub fn new(
        loop_: &'a ClosedLoop,
        outputs: &[&str],
        realizations: usize,
    ) -> Result<Self, DynamicsError> {
        let selected = outputs
            .iter()
            .map(|name| loop_.output(name))
            .collect::<Result<Vec<_>, _>>()?;
        let (n, m) = (loop_.a.nrows(), loop_.b.ncols());
        let lanes = match realizations {
            0 | 1 => Lanes::L1(Blocks::new()),
            2 => Lanes::L2(Blocks::new()),
            3 | 4 => Lanes::L4(Blocks::new()),
            5..=8 => Lanes::L8(Blocks::new()),
            9..=16 => Lanes::L16(Blocks::new()),
            _ => Lanes::L32(Blocks::new()),
        };
        Ok(Stepper {
            loop_,
            y: DMatrix::zeros(selected.len(), realizations),
            selected,
            declared: None,
            program: None,
            realizations,
            x: DMatrix::zeros(n, realizations),
            w: DMatrix::zeros(m, realizations),
            w_rows: Vec::new(),
            lanes,
            step: 0,
        })
    }

    /// As [`Stepper::new`], stepping only the inputs named in `inputs`
    /// (every other input is treated as zero, whatever the source writes).
    pub fn with_inputs(
        loop_: &'a ClosedLoop,
        outputs: &[&str],
        inputs: &[&str],
        realizations: usize,
    ) -> Result<Self, DynamicsError> {
        let mut s = Stepper::new(loop_, outputs, realizations)?;
        let mut idx = inputs
            .iter()
            .map(|name| loop_.input(name))
            .collect::<Result<Vec<_>, _>>()?;
        idx.sort_unstable();
        idx.dedup();
        s.declared = Some(idx);
        Ok(s)
    }

    /// Sets the state of every realisation (`n x R`).
    pub fn set_state(&mut self, x: &DMatrix<f64>) {
        self.x.copy_from(x);
        // Reloaded into the work lanes at the next run.
        self.program = None;
    }

    /// The current state (`n x R`).
    pub fn state(&self) -> &DMatrix<f64> {
        &self.x
    }

    /// The compiled program of the last run (`None` before the first).
    pub fn program(&self) -> Option<&Program> {
        self.program.as_ref()
    }

    /// Compiles for `active` if the program is missing or was built for
    /// another input set, carrying the state over.
    fn prepare(&mut self, active: Vec<usize>) {
        if self
            .program
            .as_ref()
            .is_some_and(|p| p.active_inputs() == active.as_slice())
        {
            return;
        }
        if let Some(p) = &self.program {
            match &self.lanes {
                Lanes::L1(b) => b.store(p, &mut self.x),
                Lanes::L2(b) => b.store(p, &mut self.x),
                Lanes::L4(b) => b.store(p, &mut self.x),
                Lanes::L8(b) => b.store(p, &mut self.x),
                Lanes::L16(b) => b.store(p, &mut self.x),
                Lanes::L32(b) => b.store(p, &mut self.x),
            }
        }
        let dense;
        let structure = match &self.loop_.structure {
            Some(s) => s,
            None => {
                dense = Program::dense_structure(self.loop_);
                &dense
            }
        };
        let p = Program::compile(structure, &self.selected, &active);
        match &mut self.lanes {
            Lanes::L1(b) => b.load(&p, &self.x),
            Lanes::L2(b) => b.load(&p, &self.x),
            Lanes::L4(b) => b.load(&p, &self.x),
            Lanes::L8(b) => b.load(&p, &self.x),
            Lanes::L16(b) => b.load(&p, &self.x),
            Lanes::L32(b) => b.load(&p, &self.x),
        }
        self.w_rows = vec![0.0; active.len() * self.realizations];
        self.program = Some(p);
    }

    /// Runs `steps` steps, feeding `sink` the outputs of each. Stops at the
    /// first non-finite output, naming the step and the output.
    pub fn run(
        &mut self,
        steps: u64,
        source: &mut impl InputSource,
        sink: &mut impl OutputSink,
    ) -> Result<(), DynamicsError> {
        let active = match &self.declared {
            Some(d) => d.clone(),
            None => source
                .active_inputs()
                .unwrap_or_else(|| (0..self.loop_.b.ncols()).collect()),
        };
        self.prepare(active);
        let p = self.program.as_ref().expect("prepared above");
        let r = self.realizations;
        let mut result = Ok(());
        for _ in 0..steps {
            if !source.fill_rows(self.step, p.active_inputs(), &mut self.w_rows) {
                self.w.fill(0.0);
                source.fill(self.step, &mut self.w);
                for (k, &i) in p.active_inputs().iter().enumerate() {
                    for j in 0..r {
                        self.w_rows[k * r + j] = self.w[(i, j)];
                    }
                }
            }
            match &mut self.lanes {
                Lanes::L1(b) => b.step(p, &self.w_rows, &mut self.y),
                Lanes::L2(b) => b.step(p, &self.w_rows, &mut self.y),
                Lanes::L4(b) => b.step(p, &self.w_rows, &mut self.y),
                Lanes::L8(b) => b.step(p, &self.w_rows, &mut self.y),
                Lanes::L16(b) => b.step(p, &self.w_rows, &mut self.y),
                Lanes::L32(b) => b.step(p, &self.w_rows, &mut self.y),
            }
            if let Some(bad) = self.y.iter().position(|v| !v.is_finite()) {
                let row = bad % self.y.nrows();
                result = Err(DynamicsError::NonFinite {
                    step: self.step,
                    output: self.loop_.outputs[self.selected[row]].clone(),
                });
                break;
            }
            if let Err(SinkError(message)) = sink.accept(self.step, &self.y) {
                result = Err(DynamicsError::Sink {
                    step: self.step,
                    message,
                });
                self.step += 1;
                break;
            }
            self.step += 1;
        }
        match &self.lanes {
            Lanes::L1(b) => b.store(p, &mut self.x),
            Lanes::L2(b) => b.store(p, &mut self.x),
            Lanes::L4(b) => b.store(p, &mut self.x),
            Lanes::L8(b) => b.store(p, &mut self.x),
            Lanes::L16(b) => b.store(p, &mut self.x),
            Lanes::L32(b) => b.store(p, &mut self.x),
        }
        result
    }
}

/// Steps R realisations of a closed loop with dense matrix products
/// (`A X + B W`, `C X + D W` by `gemm`): the reference the structured
/// [`Stepper`] is tested and benchmarked against.
pub struct DenseStepper<'a> {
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

impl<'a> DenseStepper<'a> {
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
        Ok(DenseStepper {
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
            if let Err(SinkError(message)) = sink.accept(self.step, &self.y) {
                return Err(DynamicsError::Sink {
                    step: self.step,
                    message,
                });
            }
            self.x_next.gemm(1.0, &self.loop_.a, &self.x, 0.0);
            self.x_next.gemm(1.0, &self.loop_.b, &self.w, 1.0);
            std::mem::swap(&mut self.x, &mut self.x_next);
            self.step += 1;
        }
        Ok(())
    }
}
