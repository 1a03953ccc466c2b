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
//!
//! The realisations may each have their own loop ([`Stepper::for_loops`]):
//! loops of one structure (dispersed geometry, bandwidths, masses) share
//! the program's shape and step together in lanes, each lane with its own
//! coefficients, and each realisation's results are bit-for-bit those of
//! its loop stepped alone.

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
/// each runs the same operation sequence), whether the realisations share
/// one loop ([`Stepper::new`]) or each has its own
/// ([`Stepper::for_loops`]). They differ from [`DenseStepper`]'s by
/// rounding only (the factor chain sums in a different order than the
/// composed dense matrices).
pub struct Stepper<'a> {
    /// Realisation 0's loop: the names and sizes.
    loop_: &'a ClosedLoop,
    /// Realisation `r`'s loop (empty: every realisation on `loop_`).
    loops: Vec<&'a ClosedLoop>,
    selected: Vec<usize>,
    declared: Option<Vec<usize>>,
    /// The compiled programs, one per shape, each with its realisations
    /// (empty before the first run and after [`Stepper::set_state`]).
    groups: Vec<Group>,
    realizations: usize,
    x: DMatrix<f64>,
    w: DMatrix<f64>,
    w_rows: Vec<f64>,
    y: DMatrix<f64>,
    step: u64,
}

/// Realisations whose programs have one shape, stepped together.
struct Group {
    program: Program,
    /// The realisations, ascending.
    members: Vec<usize>,
    /// `members[0]` when the members are consecutive.
    start: Option<usize>,
    lanes: Lanes,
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

impl Lanes {
    /// The lane width for `realizations` realisations.
    fn for_count(realizations: usize) -> Lanes {
        match realizations {
            0 | 1 => Lanes::L1(Blocks::new()),
            2 => Lanes::L2(Blocks::new()),
            3 | 4 => Lanes::L4(Blocks::new()),
            5..=8 => Lanes::L8(Blocks::new()),
            9..=16 => Lanes::L16(Blocks::new()),
            _ => Lanes::L32(Blocks::new()),
        }
    }
}

/// Applies `$body` to the blocks of `$lanes`, whatever their width.
macro_rules! with_blocks {
    ($lanes:expr, $b:ident => $body:expr) => {
        match $lanes {
            Lanes::L1($b) => $body,
            Lanes::L2($b) => $body,
            Lanes::L4($b) => $body,
            Lanes::L8($b) => $body,
            Lanes::L16($b) => $body,
            Lanes::L32($b) => $body,
        }
    };
}

/// The block buffers of one [`Group`]: lane `m` of the blocks is the
/// group's member `m`, realisation `members[m]` of the stepper's `x`,
/// `w_rows` and `y`.
struct Blocks<const L: usize> {
    /// `blocks * n_slots` work lanes, block-major.
    v: Vec<[f64; L]>,
    /// `blocks * n_terms` coefficient lanes, block-major, when the
    /// members' loops differ (empty: the program's own, shared).
    coef: Vec<[f64; L]>,
    y: Vec<[f64; L]>,
    next: Vec<[f64; L]>,
}

impl<const L: usize> Blocks<L> {
    fn new() -> Self {
        Blocks {
            v: Vec::new(),
            coef: Vec::new(),
            y: Vec::new(),
            next: Vec::new(),
        }
    }

    /// Sizes the buffers for `p` and copies the members' state in from `x`
    /// (`n x R`); `lanes[m]`, if given, is member `m`'s program (of `p`'s
    /// shape).
    fn load(
        &mut self,
        p: &Program,
        members: &[usize],
        x: &DMatrix<f64>,
        lanes: Option<&[&Program]>,
    ) {
        let n = p.n_slots();
        self.v = vec![[0.0; L]; members.len().div_ceil(L) * n];
        self.coef = match lanes {
            Some(programs) => programs
                .chunks(L)
                .flat_map(|block| p.lane_coefficients::<L>(block))
                .collect(),
            None => Vec::new(),
        };
        self.y = vec![[0.0; L]; p.n_outputs()];
        self.next = vec![[0.0; L]; p.n_states()];
        for (m, &j) in members.iter().enumerate() {
            for i in 0..p.n_states() {
                self.v[(m / L) * n + i][m % L] = x[(i, j)];
            }
        }
    }

    /// Copies the members' state out into `x`.
    fn store(&self, p: &Program, members: &[usize], x: &mut DMatrix<f64>) {
        let n = p.n_slots();
        for (m, &j) in members.iter().enumerate() {
            for i in 0..p.n_states() {
                x[(i, j)] = self.v[(m / L) * n + i][m % L];
            }
        }
    }

    /// One step of the members: inputs from `w_rows` (`n_active x R`,
    /// realisations contiguous), outputs into their columns of `y`.
    fn step(
        &mut self,
        p: &Program,
        (members, start): (&[usize], Option<usize>),
        w_rows: &[f64],
        y: &mut DMatrix<f64>,
    ) {
        let (n, r) = (p.n_slots(), y.ncols());
        let (nx, na) = (p.n_states(), p.active_inputs().len());
        let nt = p.n_terms();
        for (b, v) in self.v.chunks_exact_mut(n).enumerate() {
            let lanes = L.min(members.len() - b * L);
            let block = &members[b * L..b * L + lanes];
            for k in 0..na {
                let row = &w_rows[k * r..(k + 1) * r];
                match start {
                    Some(first) => {
                        let src = &row[first + b * L..first + b * L + lanes];
                        crate::drive::copy_lanes(&mut v[nx + k][..lanes], src);
                    }
                    None => {
                        for (d, &j) in v[nx + k].iter_mut().zip(block) {
                            *d = row[j];
                        }
                    }
                }
            }
            if self.coef.is_empty() {
                p.eval(v, &mut self.y, &mut self.next);
            } else {
                let coef = &self.coef[b * nt..(b + 1) * nt];
                p.eval_lanes(coef, v, &mut self.y, &mut self.next);
            }
            v[..nx].copy_from_slice(&self.next);
            for (i, yi) in self.y.iter().enumerate() {
                for (&value, &j) in yi.iter().zip(block) {
                    y[(i, j)] = value;
                }
            }
        }
    }
}

impl Group {
    fn store(&self, x: &mut DMatrix<f64>) {
        with_blocks!(&self.lanes, b => b.store(&self.program, &self.members, x));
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
        Ok(Stepper {
            loop_,
            loops: Vec::new(),
            y: DMatrix::zeros(selected.len(), realizations),
            selected,
            declared: None,
            groups: Vec::new(),
            realizations,
            x: DMatrix::zeros(n, realizations),
            w: DMatrix::zeros(m, realizations),
            w_rows: Vec::new(),
            step: 0,
        })
    }

    /// A stepper for one realisation per loop of `loops` (realisation `r`
    /// on `loops[r]`), starting at rest, emitting the outputs named in
    /// `outputs`. The loops must have the same states, inputs and outputs
    /// (a [`DynamicsError::Structure`] otherwise). Loops whose compiled
    /// programs have one shape ([`Program::same_shape`]: dispersed
    /// geometry, bandwidths or masses) step together in lanes, each
    /// realisation on its own coefficients; loops of another sparsity (a
    /// coupling switched off, a parameter at a value that zeroes a term)
    /// step in a group of their own. A loop given twice (the same
    /// reference) is compiled once, and realisations whose loops compile
    /// to the same coefficients share them as with [`Stepper::new`].
    pub fn for_loops(loops: &[&'a ClosedLoop], outputs: &[&str]) -> Result<Self, DynamicsError> {
        let Some(&first) = loops.first() else {
            return Err(DynamicsError::Numerical(
                "Stepper::for_loops: no loop given (one per realisation)".into(),
            ));
        };
        for (r, cl) in loops.iter().enumerate().skip(1) {
            let differs = if cl.states != first.states {
                Some("states")
            } else if cl.inputs != first.inputs {
                Some("inputs")
            } else if cl.outputs != first.outputs {
                Some("outputs")
            } else {
                None
            };
            if let Some(what) = differs {
                return Err(DynamicsError::Structure {
                    realization: r,
                    why: format!("its {what} differ"),
                });
            }
        }
        let mut s = Stepper::new(first, outputs, loops.len())?;
        if loops.iter().any(|cl| !std::ptr::eq(*cl, first)) {
            s.loops = loops.to_vec();
        }
        Ok(s)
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
        self.groups.clear();
    }

    /// The current state (`n x R`).
    pub fn state(&self) -> &DMatrix<f64> {
        &self.x
    }

    /// The compiled program of the last run (`None` before the first):
    /// realisation 0's, whose shape its group shares.
    pub fn program(&self) -> Option<&Program> {
        self.groups.first().map(|g| &g.program)
    }

    /// The realisations of each program shape of the last run: one group
    /// when every loop has one structure (or when there is one loop).
    pub fn shape_groups(&self) -> Vec<&[usize]> {
        self.groups.iter().map(|g| g.members.as_slice()).collect()
    }

    /// Whether the last run stepped realisations on coefficients of their
    /// own (loops of one shape that differ), not on one shared program.
    pub fn per_lane_coefficients(&self) -> bool {
        self.groups
            .iter()
            .any(|g| with_blocks!(&g.lanes, b => !b.coef.is_empty()))
    }

    /// Compiles for `active` if the programs are missing or were built for
    /// another input set, carrying the state over.
    fn prepare(&mut self, active: Vec<usize>) {
        if self
            .program()
            .is_some_and(|p| p.active_inputs() == active.as_slice())
        {
            return;
        }
        for g in &self.groups {
            g.store(&mut self.x);
        }
        // Each distinct loop's program (by reference), and each
        // realisation's among them.
        let mut distinct: Vec<(&ClosedLoop, Program)> =
            vec![(self.loop_, compile(self.loop_, &self.selected, &active))];
        let mut of_realization = vec![0; self.realizations];
        for (r, &cl) in self.loops.iter().enumerate() {
            of_realization[r] = match distinct.iter().position(|(o, _)| std::ptr::eq(*o, cl)) {
                Some(k) => k,
                None => {
                    distinct.push((cl, compile(cl, &self.selected, &active)));
                    distinct.len() - 1
                }
            };
        }
        // The shapes among them, each represented by its first program.
        let mut shape_of = Vec::with_capacity(distinct.len());
        let mut shapes: Vec<usize> = Vec::new();
        for (k, (_, q)) in distinct.iter().enumerate() {
            match shapes.iter().position(|&s| distinct[s].1.same_shape(q)) {
                Some(s) => shape_of.push(s),
                None => {
                    shape_of.push(shapes.len());
                    shapes.push(k);
                }
            }
        }
        self.groups = shapes
            .iter()
            .enumerate()
            .map(|(s, &rep)| {
                let members: Vec<usize> = (0..self.realizations)
                    .filter(|&r| shape_of[of_realization[r]] == s)
                    .collect();
                let program = distinct[rep].1.clone();
                let own: Vec<&Program> = members
                    .iter()
                    .map(|&r| &distinct[of_realization[r]].1)
                    .collect();
                let shared = own
                    .iter()
                    .all(|q| q.coefficients() == program.coefficients());
                let start = members
                    .first()
                    .copied()
                    .filter(|&f| members.last() == Some(&(f + members.len() - 1)));
                let mut lanes = Lanes::for_count(members.len());
                let lane_programs = (!shared).then_some(own.as_slice());
                with_blocks!(&mut lanes, b => b.load(&program, &members, &self.x, lane_programs));
                Group {
                    program,
                    members,
                    start,
                    lanes,
                }
            })
            .collect();
        self.w_rows = vec![0.0; active.len() * self.realizations];
    }

    /// Runs `steps` steps, feeding `sink` the outputs of each. Stops at the
    /// first non-finite output, naming the step and the output, and, inside
    /// a [`Cancel::watch`](crate::Cancel::watch) of a token that is set,
    /// at the next of every [`CANCEL_CHECK_STEPS`](crate::CANCEL_CHECK_STEPS)
    /// steps ([`DynamicsError::Cancelled`]).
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
        let r = self.realizations;
        let mut result = Ok(());
        for k in 0..steps {
            if k % crate::cancel::CANCEL_CHECK_STEPS == 0 && crate::cancel::stop_requested() {
                result = Err(DynamicsError::Cancelled { step: self.step });
                break;
            }
            let active = self.groups[0].program.active_inputs();
            if !source.fill_rows(self.step, active, &mut self.w_rows) {
                self.w.fill(0.0);
                source.fill(self.step, &mut self.w);
                for (k, &i) in active.iter().enumerate() {
                    for j in 0..r {
                        self.w_rows[k * r + j] = self.w[(i, j)];
                    }
                }
            }
            for g in &mut self.groups {
                let members = (g.members.as_slice(), g.start);
                with_blocks!(&mut g.lanes, b => b.step(&g.program, members, &self.w_rows, &mut self.y));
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
        for g in &self.groups {
            g.store(&mut self.x);
        }
        result
    }
}

/// `cl` compiled for the outputs `selected` and the inputs `active`
/// (through its dense matrices if it has no factor chain).
fn compile(cl: &ClosedLoop, selected: &[usize], active: &[usize]) -> Program {
    match &cl.structure {
        Some(structure) => Program::compile(structure, selected, active),
        None => Program::compile(&Program::dense_structure(cl), selected, active),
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
