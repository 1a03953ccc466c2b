//! A closed loop compiled to a straight-line sparse program.
//!
//! [`Program::compile`] takes a [`LoopStructure`] (the loop as a chain of
//! sparse factors), the outputs to keep and the inputs that can be nonzero,
//! and produces the rows one step evaluates: each row is
//! `v[dst] = sum_k coef_k * v[src_k]` over a work vector holding the state,
//! the active inputs and the intermediate signals. On the way it
//!
//! * drops exact zeros and every inactive input (the loop-breaking inputs,
//!   injections and guidance unless a source drives them);
//! * folds a signal that is one scaled term (`c * v[s]`, e.g. an identity
//!   block or a command that copies its coordinate) into its consumers;
//! * removes every signal no kept output and no state depends on.
//!
//! Rows are evaluated for `L` realisations at once (`[f64; L]` lanes), each
//! lane by the same sequence of IEEE multiplications and additions, in the
//! same order, whatever `L` and whatever the lane: no reduction crosses
//! lanes and Rust never contracts `a * b + c` into a fused multiply-add. A
//! realisation's results are therefore bit-for-bit the same for any
//! realisation count, any position in the batch and any CPU.
//!
//! Loops of one structure (a campaign's loops with dispersed geometry,
//! bandwidths or masses: the same factors and sparsity, other values)
//! compile to programs of the same shape ([`Program::same_shape`]: the
//! same rows and sources, other coefficients). [`Program::eval_lanes`]
//! runs such programs side by side, each lane with its own coefficients
//! ([`Program::lane_coefficients`]) and the same operations as
//! [`Program::eval`], so a lane's results are bit-for-bit its own
//! program's run alone.

use nalgebra::DMatrix;

use crate::closed_loop::LoopStructure;
use crate::ClosedLoop;

/// One row: `v[dst] = sum over terms[start..end]` (see [`Program`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct Row {
    dst: u32,
    start: u32,
    end: u32,
}

/// What a column of the extended vector `z` has become in the program.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Value {
    /// Exactly zero.
    Zero,
    /// `coef * v[slot]`.
    Term(u32, f64),
}

/// A compiled step: state, active inputs and signals in one work vector.
///
/// Slots `0..n_states` hold the state, `n_states..n_states + n_active` the
/// active inputs, the rest the signals the rows compute.
#[derive(Clone, Debug)]
pub struct Program {
    n_states: usize,
    active: Vec<usize>,
    n_slots: usize,
    rows: Vec<Row>,
    next: Vec<Row>,
    outputs: Vec<Row>,
    src: Vec<u32>,
    coef: Vec<f64>,
}

impl Program {
    /// Compiles `structure` keeping the outputs `selected` (indices into its
    /// output rows) with only the inputs `active` nonzero (sorted, distinct
    /// indices into the loop's inputs; others are treated as zero).
    pub fn compile(structure: &LoopStructure, selected: &[usize], active: &[usize]) -> Program {
        let (nx, nw) = (structure.n_states, structure.n_inputs);
        let mut values = Vec::with_capacity(structure.len_z());
        values.extend((0..nx).map(|i| Value::Term(i as u32, 1.0)));
        let mut input_slot = vec![None; nw];
        for (k, &i) in active.iter().enumerate() {
            input_slot[i] = Some((nx + k) as u32);
        }
        values.extend(input_slot.iter().map(|s| match s {
            Some(slot) => Value::Term(*slot, 1.0),
            None => Value::Zero,
        }));
        let mut next_slot = (nx + active.len()) as u32;
        // Candidate rows (dst slot, terms); dead ones are removed below.
        let mut rows: Vec<(u32, Vec<(u32, f64)>)> = Vec::new();
        for (_, m) in &structure.stages {
            for i in 0..m.nrows() {
                let terms = gather(m, i, &values);
                let value = match terms.len() {
                    0 => Value::Zero,
                    1 => Value::Term(terms[0].0, terms[0].1),
                    _ => {
                        rows.push((next_slot, terms));
                        next_slot += 1;
                        Value::Term(next_slot - 1, 1.0)
                    }
                };
                values.push(value);
            }
        }
        let next: Vec<Vec<(u32, f64)>> = (0..nx)
            .map(|i| gather(&structure.next_state, i, &values))
            .collect();
        let outputs: Vec<Vec<(u32, f64)>> = selected
            .iter()
            .map(|&i| gather(&structure.outputs, i, &values))
            .collect();

        // Liveness, backwards: rows are in dependency order.
        let mut live = vec![false; next_slot as usize];
        for terms in next.iter().chain(&outputs) {
            for &(s, _) in terms {
                live[s as usize] = true;
            }
        }
        for (dst, terms) in rows.iter().rev() {
            if live[*dst as usize] {
                for &(s, _) in terms {
                    live[s as usize] = true;
                }
            }
        }
        // Renumber: state and inputs keep their slots, live signals follow.
        let fixed = nx + active.len();
        let mut renumber: Vec<u32> = (0..fixed as u32).collect();
        let mut n_slots = fixed as u32;
        for (dst, _) in &rows {
            if live[*dst as usize] {
                renumber.resize(*dst as usize, u32::MAX);
                renumber.push(n_slots);
                n_slots += 1;
            }
        }
        renumber.resize(next_slot as usize, u32::MAX);

        let mut program = Program {
            n_states: nx,
            active: active.to_vec(),
            n_slots: n_slots as usize,
            rows: Vec::new(),
            next: Vec::new(),
            outputs: Vec::new(),
            src: Vec::new(),
            coef: Vec::new(),
        };
        let emit = |p: &mut Program, dst: u32, terms: &[(u32, f64)]| -> Row {
            let start = p.src.len() as u32;
            for &(s, c) in terms {
                p.src.push(renumber[s as usize]);
                p.coef.push(c);
            }
            Row {
                dst,
                start,
                end: p.src.len() as u32,
            }
        };
        for (dst, terms) in &rows {
            if live[*dst as usize] {
                let row = emit(&mut program, renumber[*dst as usize], terms);
                program.rows.push(row);
            }
        }
        for (i, terms) in next.iter().enumerate() {
            let row = emit(&mut program, i as u32, terms);
            program.next.push(row);
        }
        for (i, terms) in outputs.iter().enumerate() {
            let row = emit(&mut program, i as u32, terms);
            program.outputs.push(row);
        }
        program
    }

    /// The structure of a loop known only by its dense matrices: one stage
    /// per nothing, next state `[A B]`, outputs `[C D]`.
    pub fn dense_structure(cl: &ClosedLoop) -> LoopStructure {
        let (nx, nw) = (cl.a.nrows(), cl.b.ncols());
        let mut next_state = DMatrix::zeros(nx, nx + nw);
        next_state.columns_mut(0, nx).copy_from(&cl.a);
        next_state.columns_mut(nx, nw).copy_from(&cl.b);
        let mut outputs = DMatrix::zeros(cl.c.nrows(), nx + nw);
        outputs.columns_mut(0, nx).copy_from(&cl.c);
        outputs.columns_mut(nx, nw).copy_from(&cl.d);
        LoopStructure {
            n_states: nx,
            n_inputs: nw,
            stages: Vec::new(),
            next_state,
            outputs,
        }
    }

    /// Number of states.
    pub fn n_states(&self) -> usize {
        self.n_states
    }

    /// The active inputs, in slot order.
    pub fn active_inputs(&self) -> &[usize] {
        &self.active
    }

    /// Slots of the work vector (per realisation).
    pub fn n_slots(&self) -> usize {
        self.n_slots
    }

    /// Number of selected outputs.
    pub fn n_outputs(&self) -> usize {
        self.outputs.len()
    }

    /// Multiplications per realisation-step (terms of every row).
    pub fn n_terms(&self) -> usize {
        self.src.len()
    }

    /// Signal rows computed per step (excluding next state and outputs).
    pub fn n_signal_rows(&self) -> usize {
        self.rows.len()
    }

    /// Whether `other` evaluates the same operations as `self` (the same
    /// states, active inputs, slots, rows and sources), possibly on other
    /// coefficients: the programs of loops of one structure.
    pub fn same_shape(&self, other: &Program) -> bool {
        self.n_states == other.n_states
            && self.active == other.active
            && self.n_slots == other.n_slots
            && self.rows == other.rows
            && self.next == other.next
            && self.outputs == other.outputs
            && self.src == other.src
    }

    /// The coefficient of every term, in evaluation order.
    pub fn coefficients(&self) -> &[f64] {
        &self.coef
    }

    /// The coefficients of `L` programs of [`Program::same_shape`] as
    /// lanes for [`Program::eval_lanes`]: term `k`'s lane `l` is
    /// `programs[l]`'s coefficient `k` (lanes past `programs.len()` are
    /// zero). Panics if a program has another shape than `self`.
    pub fn lane_coefficients<const L: usize>(&self, programs: &[&Program]) -> Vec<[f64; L]> {
        assert!(programs.len() <= L, "more programs than lanes");
        let mut lanes = vec![[0.0; L]; self.coef.len()];
        for (l, p) in programs.iter().enumerate() {
            assert!(self.same_shape(p), "lane {l}: a program of another shape");
            for (lane, &c) in lanes.iter_mut().zip(&p.coef) {
                lane[l] = c;
            }
        }
        lanes
    }

    /// One step for `L` realisations: `v` is the work vector (state and
    /// active inputs filled in), `y` receives the selected outputs and
    /// `next` the next state (which the caller copies back into `v`).
    ///
    /// On x86-64 CPUs with AVX-512F or AVX the same code runs compiled for
    /// those vector widths (chosen at run time). Only the width changes:
    /// the operations are the same IEEE-754 double multiplications and
    /// additions (no fused multiply-add is enabled or formed), so every
    /// result is bit-for-bit the same on any CPU.
    #[inline]
    pub fn eval<const L: usize>(
        &self,
        v: &mut [[f64; L]],
        y: &mut [[f64; L]],
        next: &mut [[f64; L]],
    ) {
        self.dispatch(&self.coef, v, y, next);
    }

    /// [`Program::eval`] with lane `l` on its own coefficients,
    /// `coef[k][l]` for term `k` ([`Program::lane_coefficients`]): each
    /// lane runs the operations of `eval` in the same order, so its
    /// results are bit-for-bit those of its own program.
    #[inline]
    pub fn eval_lanes<const L: usize>(
        &self,
        coef: &[[f64; L]],
        v: &mut [[f64; L]],
        y: &mut [[f64; L]],
        next: &mut [[f64; L]],
    ) {
        assert_eq!(coef.len(), self.coef.len(), "one lane coefficient per term");
        self.dispatch(coef, v, y, next);
    }

    #[inline(always)]
    fn dispatch<const L: usize, C: Coef<L>>(
        &self,
        coef: &[C],
        v: &mut [[f64; L]],
        y: &mut [[f64; L]],
        next: &mut [[f64; L]],
    ) {
        #[cfg(target_arch = "x86_64")]
        if L >= 4 {
            if std::arch::is_x86_feature_detected!("avx512f") {
                // SAFETY: the CPU supports AVX-512F (checked just above),
                // the only requirement of `eval_avx512`.
                unsafe { self.eval_avx512(coef, v, y, next) };
                return;
            }
            if std::arch::is_x86_feature_detected!("avx") {
                // SAFETY: the CPU supports AVX (checked just above).
                unsafe { self.eval_avx(coef, v, y, next) };
                return;
            }
        }
        self.eval_body(coef, v, y, next);
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx512f")]
    fn eval_avx512<const L: usize, C: Coef<L>>(
        &self,
        coef: &[C],
        v: &mut [[f64; L]],
        y: &mut [[f64; L]],
        next: &mut [[f64; L]],
    ) {
        self.eval_body(coef, v, y, next);
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx")]
    fn eval_avx<const L: usize, C: Coef<L>>(
        &self,
        coef: &[C],
        v: &mut [[f64; L]],
        y: &mut [[f64; L]],
        next: &mut [[f64; L]],
    ) {
        self.eval_body(coef, v, y, next);
    }

    #[inline(always)]
    fn eval_body<const L: usize, C: Coef<L>>(
        &self,
        coef: &[C],
        v: &mut [[f64; L]],
        y: &mut [[f64; L]],
        next: &mut [[f64; L]],
    ) {
        for row in &self.rows {
            let (lo, hi) = v.split_at_mut(row.dst as usize);
            hi[0] = self.dot(coef, row, lo);
        }
        for row in &self.outputs {
            y[row.dst as usize] = self.dot(coef, row, v);
        }
        for row in &self.next {
            next[row.dst as usize] = self.dot(coef, row, v);
        }
    }

    /// `sum_k coef_k v[src_k]` lane by lane, as four partial sums (term
    /// `k` into sum `k mod 4`, each in term order) combined as
    /// `(s0 + s1) + (s2 + s3)`: four independent addition chains, so even
    /// one lane is not bound by the addition latency. The order is fixed
    /// by the program alone, never by `L` or by where the coefficients
    /// come from.
    #[inline(always)]
    fn dot<const L: usize, C: Coef<L>>(&self, coef: &[C], row: &Row, v: &[[f64; L]]) -> [f64; L] {
        let (start, end) = (row.start as usize, row.end as usize);
        let src = &self.src[start..end];
        let coef = &coef[start..end];
        let mut acc = [[0.0; L]; 4];
        let mut quads = src.chunks_exact(4).zip(coef.chunks_exact(4));
        for (s4, c4) in &mut quads {
            for j in 0..4 {
                let (c, x) = (&c4[j], &v[s4[j] as usize]);
                for l in 0..L {
                    acc[j][l] += c.lane(l) * x[l];
                }
            }
        }
        let tail = src.len() - src.len() % 4;
        for (j, (&s, c)) in src[tail..].iter().zip(&coef[tail..]).enumerate() {
            let x = &v[s as usize];
            for l in 0..L {
                acc[j][l] += c.lane(l) * x[l];
            }
        }
        let mut out = [0.0; L];
        for l in 0..L {
            out[l] = (acc[0][l] + acc[1][l]) + (acc[2][l] + acc[3][l]);
        }
        out
    }
}

/// A term's coefficient as seen by lane `l`: one for every lane (`f64`)
/// or one per lane (`[f64; L]`).
trait Coef<const L: usize>: Copy {
    fn lane(&self, l: usize) -> f64;
}

impl<const L: usize> Coef<L> for f64 {
    #[inline(always)]
    fn lane(&self, _l: usize) -> f64 {
        *self
    }
}

impl<const L: usize> Coef<L> for [f64; L] {
    #[inline(always)]
    fn lane(&self, l: usize) -> f64 {
        self[l]
    }
}

/// The nonzero terms of row `i` of `m` in program slots, duplicates merged.
fn gather(m: &DMatrix<f64>, i: usize, values: &[Value]) -> Vec<(u32, f64)> {
    let mut terms: Vec<(u32, f64)> = Vec::new();
    for j in 0..m.ncols() {
        let a = m[(i, j)];
        if a == 0.0 {
            continue;
        }
        if let Value::Term(s, c) = values[j] {
            let t = if c == 1.0 { a } else { a * c };
            match terms.iter_mut().find(|(slot, _)| *slot == s) {
                Some((_, acc)) => *acc += t,
                None => terms.push((s, t)),
            }
        }
    }
    terms.retain(|&(_, c)| c != 0.0);
    terms
}
