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

/// The library's harmonic fit ([`swimfsi::analysis::fit_harmonic`]), failing the test where the samples do not
/// determine the amplitudes (the library returns NaN there).
pub fn fit_harmonic(t: &[f64], y: &[f64], w: f64) -> (f64, f64) {
    let (a, b) = swimfsi::analysis::fit_harmonic(t, y, w);
    assert!(
        a.is_finite() && b.is_finite(),
        "the samples do not determine the harmonic fit"
    );
    (a, b)
}
