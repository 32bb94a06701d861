//! The fits behind the convergence and frequency-response checks.

/// Observed order of convergence p from the errors of two discretisations whose step differs by
/// `refinement` (> 1): coarse / fine = refinement^p.
pub fn observed_order(coarse_error: f64, fine_error: f64, refinement: f64) -> f64 {
    (coarse_error / fine_error).ln() / refinement.ln()
}

/// Observed orders of an error sequence over successive halvings of the step, one per consecutive pair.
pub fn orders_over_halvings(errors: &[f64]) -> Vec<f64> {
    errors.windows(2).map(|e| observed_order(e[0], e[1], 2.0)).collect()
}

/// Least-squares fit y ~ a sin(w t) + b cos(w t) + c + d t, with w in rad/s (the trend absorbs a slow
/// drift, such as a starting vortex's decay); returns (a, b) in the units of y.
pub fn fit_harmonic(t: &[f64], y: &[f64], w: f64) -> (f64, f64) {
    use nalgebra::{Matrix4, Vector4};
    let mut m = Matrix4::zeros();
    let mut r = Vector4::zeros();
    for (&ti, &yi) in t.iter().zip(y) {
        let phi = Vector4::new((w * ti).sin(), (w * ti).cos(), 1.0, ti - t[0]);
        m += phi * phi.transpose();
        r += phi * yi;
    }
    let c = m.lu().solve(&r).unwrap();
    (c[0], c[1])
}
