//! Frequency responses of a closed loop, `H(z) = C (z I - A)^-1 B + D` at
//! `z = exp(j 2 pi f dt)`, for a fixed set of inputs and outputs on many
//! frequencies.
//!
//! Each frequency costs one complex LU of `z I - A` (partial pivoting) and
//! a solve against the smaller side of the map: the selected columns of `B`
//! when there are fewer inputs than outputs, else the selected rows of `C`
//! through the transposed system `(z I - A)^T Y = C^T`. A noise budget (all
//! sources to one output) therefore solves one right-hand side, not one
//! per source. The contraction with the other side is two real matrix
//! products (real and imaginary parts).
//!
//! The LU works on `z I - A` itself, not on a Hessenberg or modal form of
//! `A`: the closed-loop responses span many decades between states
//! (integrators near `z = 1` at low frequency) and an orthogonal change of
//! basis mixes them, so a response that the schemes make zero (the optimal
//! scheme's isolation, ~1e-19 here) would come out at ~1e-8 of the largest
//! state. Partial pivoting on the sparse, well-scaled `z I - A` keeps those
//! zeros at rounding level.

use faer::linalg::solvers::Solve;
use nalgebra::{Complex, DMatrix};
use rayon::prelude::*;

use crate::ClosedLoop;

/// The response of a closed loop from a fixed list of inputs to a fixed
/// list of outputs, ready to evaluate at any number of frequencies.
///
/// ```
/// use dfacs_dynamics::{ClosedLoop, ResponseMap};
/// use dfacs_geometry::SchemeKind;
/// use dfacs_scenario::Scenario;
///
/// // A S/C force along Y at 20 mHz: the simple scheme's y suspension of
/// // TM1 feels the jitter it leaves (3.8e-7 N per N), the optimal
/// // scheme's does not (rounding, ~1e-20).
/// let fy1_per_fy = |kind| -> Result<f64, dfacs_dynamics::DynamicsError> {
///     let cl = ClosedLoop::new(&Scenario::nominal(), kind)?;
///     let map = ResponseMap::new(&cl, &[cl.input("inj_F_Y")?], &[cl.output("F_y1")?]);
///     Ok(map.at(0.02)[(0, 0)].norm())
/// };
/// assert!(fy1_per_fy(SchemeKind::Simple)? > 1e-7);
/// assert!(fy1_per_fy(SchemeKind::Optimal)? < 1e-15);
/// # Ok::<(), dfacs_dynamics::DynamicsError>(())
/// ```
#[derive(Clone, Debug)]
pub struct ResponseMap {
    dt_s: f64,
    /// `-A` (`z I - A` less its `z` diagonal), n x n.
    minus_a: faer::Mat<f64>,
    /// The selected columns of `B` (n x inputs).
    b: DMatrix<f64>,
    /// The selected rows of `C` (outputs x n).
    c: DMatrix<f64>,
    /// The selected block of `D` (outputs x inputs).
    d: DMatrix<f64>,
    /// Solve from the output side (`(z I - A)^T Y = C^T`).
    from_outputs: bool,
}

impl ResponseMap {
    /// The map from `inputs` to `outputs` (indices into
    /// [`ClosedLoop::inputs`] and [`ClosedLoop::outputs`]) of `cl`.
    pub fn new(cl: &ClosedLoop, inputs: &[usize], outputs: &[usize]) -> Self {
        let n = cl.a.nrows();
        Self {
            dt_s: cl.dt_s,
            minus_a: faer::Mat::<f64>::from_fn(n, n, |i, j| -cl.a[(i, j)]),
            b: DMatrix::from_fn(n, inputs.len(), |i, j| cl.b[(i, inputs[j])]),
            c: DMatrix::from_fn(outputs.len(), n, |r, k| cl.c[(outputs[r], k)]),
            d: DMatrix::from_fn(outputs.len(), inputs.len(), |r, j| {
                cl.d[(outputs[r], inputs[j])]
            }),
            from_outputs: outputs.len() < inputs.len(),
        }
    }

    /// Number of inputs (columns of every response).
    pub fn n_inputs(&self) -> usize {
        self.b.ncols()
    }

    /// Number of outputs (rows of every response).
    pub fn n_outputs(&self) -> usize {
        self.c.nrows()
    }

    /// The responses at each of `freqs_hz`, in order, evaluated in parallel
    /// on the current rayon pool; each is bit-for-bit [`ResponseMap::at`].
    pub fn at_each(&self, freqs_hz: &[f64]) -> Vec<DMatrix<Complex<f64>>> {
        freqs_hz.par_iter().map(|&f| self.at(f)).collect()
    }

    /// The complex response at `freq_hz` (rows: outputs, columns: inputs).
    pub fn at(&self, freq_hz: f64) -> DMatrix<Complex<f64>> {
        let n = self.minus_a.nrows();
        let z = Complex::from_polar(1.0, 2.0 * std::f64::consts::PI * freq_hz * self.dt_s);
        let m = faer::Mat::<Complex<f64>>::from_fn(n, n, |i, j| {
            let a = Complex::new(self.minus_a[(i, j)], 0.0);
            if i == j {
                a + z
            } else {
                a
            }
        });
        let lu = m.partial_piv_lu();
        // The solved side as real and imaginary parts, n x k.
        let (re, im) = if self.from_outputs {
            let mut y = faer::Mat::<Complex<f64>>::from_fn(n, self.c.nrows(), |k, r| {
                Complex::new(self.c[(r, k)], 0.0)
            });
            lu.solve_transpose_in_place(&mut y);
            split(&y)
        } else {
            let mut x = faer::Mat::<Complex<f64>>::from_fn(n, self.b.ncols(), |k, j| {
                Complex::new(self.b[(k, j)], 0.0)
            });
            lu.solve_in_place(&mut x);
            split(&x)
        };
        let (h_re, h_im) = if self.from_outputs {
            (re.tr_mul(&self.b) + &self.d, im.tr_mul(&self.b))
        } else {
            (&self.c * re + &self.d, &self.c * im)
        };
        DMatrix::from_fn(h_re.nrows(), h_re.ncols(), |r, j| {
            Complex::new(h_re[(r, j)], h_im[(r, j)])
        })
    }
}

/// Real and imaginary parts of a complex faer matrix as nalgebra matrices.
fn split(m: &faer::Mat<Complex<f64>>) -> (DMatrix<f64>, DMatrix<f64>) {
    (
        DMatrix::from_fn(m.nrows(), m.ncols(), |i, j| m[(i, j)].re),
        DMatrix::from_fn(m.nrows(), m.ncols(), |i, j| m[(i, j)].im),
    )
}
