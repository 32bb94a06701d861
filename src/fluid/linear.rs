//! Dense solvers for the panel influence system, both working in preallocated storage so that a time step
//! allocates nothing: an in-place LU factorisation with partial pivoting, and the paper's Newton iteration
//! for the inverse, X <- X (2I - A X), started from the previous step's inverse (Pan & Reif 1985).
//!
//! nalgebra's own `LU` allocates its permutation on every factorisation, hence the small in-place version
//! here (checked against nalgebra's in the unit tests).

use nalgebra::{DMatrix, DVector};

/// LU factorisation P A = L U with partial pivoting (the crate's in-place, allocation-free dense LU) in storage
/// reused between factorisations.
#[derive(Debug, Clone)]
pub struct DenseLu {
    lu: DMatrix<f64>,
    piv: Vec<usize>,
}

impl DenseLu {
    /// Storage for n x n systems.
    pub fn new(n: usize) -> Self {
        DenseLu {
            lu: DMatrix::zeros(n, n),
            piv: vec![0; n],
        }
    }

    /// Factorises `a` (copied, `a` is left untouched). Returns false when the matrix is singular.
    pub fn factor(&mut self, a: &DMatrix<f64>) -> bool {
        self.lu.copy_from(a);
        crate::linalg::factor(&mut self.lu, &mut self.piv).is_ok()
    }

    /// Solves A x = b with the last factorisation; `b` is overwritten by x.
    pub fn solve_in_place(&self, b: &mut DVector<f64>) {
        crate::linalg::solve(&self.lu, &self.piv, b);
    }

    /// Writes A^-1 into `inv` (column by column), using `col` (length n) as scratch.
    pub fn inverse_into(&self, inv: &mut DMatrix<f64>, col: &mut DVector<f64>) {
        for j in 0..self.lu.nrows() {
            col.fill(0.0);
            col[j] = 1.0;
            self.solve_in_place(col);
            inv.set_column(j, col);
        }
    }
}

/// Newton–Schulz iteration for the inverse of A from a nearby inverse X0: X <- X (2I - A X).
///
/// Converges quadratically when ||I - A X0|| < 1; the residual ||I - A X||_max after the last iteration
/// is returned with the iteration count.
#[derive(Debug, Clone)]
pub struct NewtonInverse {
    ax: DMatrix<f64>,
    next: DMatrix<f64>,
}

impl NewtonInverse {
    /// Storage for n x n matrices.
    pub fn new(n: usize) -> Self {
        NewtonInverse {
            ax: DMatrix::zeros(n, n),
            next: DMatrix::zeros(n, n),
        }
    }

    /// Refines `x` towards A^-1 until max |I - A X| <= `tolerance` or `max_iterations` updates were made.
    /// Returns (iterations, residual); the residual is of the returned `x`.
    pub fn refine(
        &mut self,
        a: &DMatrix<f64>,
        x: &mut DMatrix<f64>,
        tolerance: f64,
        max_iterations: usize,
    ) -> (usize, f64) {
        let mut iterations = 0;
        loop {
            self.ax.gemm(1.0, a, x, 0.0);
            // R = I - A X, kept in `ax`.
            let mut residual: f64 = 0.0;
            let n = self.ax.nrows();
            for j in 0..n {
                for i in 0..n {
                    let r = if i == j { 1.0 } else { 0.0 } - self.ax[(i, j)];
                    self.ax[(i, j)] = r;
                    residual = residual.max(r.abs());
                }
            }
            if residual <= tolerance || iterations >= max_iterations || !residual.is_finite() {
                return (iterations, residual);
            }
            // X (2I - A X) = X + X R.
            self.next.copy_from(x);
            self.next.gemm(1.0, x, &self.ax, 1.0);
            std::mem::swap(x, &mut self.next);
            iterations += 1;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn test_matrix(n: usize, shift: f64) -> DMatrix<f64> {
        DMatrix::from_fn(n, n, |i, j| {
            let d = if i == j { 3.0 + shift } else { 0.0 };
            d + ((i * 7 + j * 3) % 5) as f64 * 0.3 - 0.6 + shift * (i as f64 - j as f64) * 0.01
        })
    }

    #[test]
    fn lu_matches_nalgebra() {
        let n = 9;
        let a = test_matrix(n, 0.0);
        let b = DVector::from_fn(n, |i, _| (i as f64).sin());
        let mut lu = DenseLu::new(n);
        assert!(lu.factor(&a));
        let mut x = b.clone();
        lu.solve_in_place(&mut x);
        let reference = a.clone().lu().solve(&b).unwrap();
        assert!((&x - &reference).amax() < 1e-13 * reference.amax());
        assert!((&a * &x - &b).amax() < 1e-13);
    }

    #[test]
    fn newton_inverse_converges_quadratically() {
        let n = 9;
        let a0 = test_matrix(n, 0.0);
        let a1 = test_matrix(n, 0.05);
        let mut lu = DenseLu::new(n);
        assert!(lu.factor(&a0));
        let mut x = DMatrix::zeros(n, n);
        let mut c = DVector::zeros(n);
        lu.inverse_into(&mut x, &mut c);
        let mut newton = NewtonInverse::new(n);
        let mut residuals = Vec::new();
        for _ in 0..4 {
            let mut xi = x.clone();
            let r = newton.refine(&a1, &mut xi, 0.0, residuals.len());
            residuals.push(r.1);
        }
        // Each update squares the residual (up to a constant of order one).
        assert!(residuals[0] < 0.5);
        assert!(residuals[1] < 4.0 * residuals[0] * residuals[0]);
        assert!(residuals[2] < 4.0 * residuals[1] * residuals[1]);
        assert!(residuals[3] < 4.0 * residuals[2] * residuals[2]);
    }
}
