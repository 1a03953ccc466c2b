//! Exact zero-order-hold discretisation.
//!
//! `[Ad Bd; 0 I] = exp([A B; 0 0] dt)` (Van Loan's augmented block), which
//! is exact for any A, singular included: the double integrators of the
//! plant give `Bd = [dt^2/2; dt]` to rounding. `A^-1 (Ad - I) B` is never
//! used: it fails for singular A.

use nalgebra::DMatrix;

/// ZOH discretisation of `x' = A x + B u` over `dt_s`: returns `(Ad, Bd)`.
pub fn zoh(a: &DMatrix<f64>, b: &DMatrix<f64>, dt_s: f64) -> (DMatrix<f64>, DMatrix<f64>) {
    let n = a.nrows();
    let m = b.ncols();
    assert_eq!(a.ncols(), n, "A must be square");
    assert_eq!(b.nrows(), n, "B must have as many rows as A");
    let mut block = DMatrix::<f64>::zeros(n + m, n + m);
    block.view_mut((0, 0), (n, n)).copy_from(&(a * dt_s));
    block.view_mut((0, n), (n, m)).copy_from(&(b * dt_s));
    let e = block.exp();
    (
        e.view((0, 0), (n, n)).into_owned(),
        e.view((0, n), (n, m)).into_owned(),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn double_integrator_is_exact() {
        let dt = 0.1;
        let a = DMatrix::from_row_slice(2, 2, &[0.0, 1.0, 0.0, 0.0]);
        let b = DMatrix::from_row_slice(2, 1, &[0.0, 1.0]);
        let (ad, bd) = zoh(&a, &b, dt);
        let ad_exact = DMatrix::from_row_slice(2, 2, &[1.0, dt, 0.0, 1.0]);
        let bd_exact = DMatrix::from_row_slice(2, 1, &[dt * dt / 2.0, dt]);
        assert!((ad - ad_exact).amax() < 4.0 * f64::EPSILON);
        assert!((bd - bd_exact).amax() < 4.0 * f64::EPSILON * dt);
    }

    #[test]
    fn first_order_lag_matches_closed_form() {
        // x' = -a x + u: Ad = e^{-a dt}, Bd = (1 - e^{-a dt}) / a.
        let (a, dt) = (0.7, 0.25);
        let (ad, bd) = zoh(
            &DMatrix::from_element(1, 1, -a),
            &DMatrix::from_element(1, 1, 1.0),
            dt,
        );
        let e = (-a * dt).exp();
        assert!((ad[(0, 0)] - e).abs() < 4.0 * f64::EPSILON);
        assert!((bd[(0, 0)] - (1.0 - e) / a).abs() < 8.0 * f64::EPSILON);
    }
}
