//! Where the trailing edge puts the particle it sheds.
//!
//! Near the trailing edge the discrete body is a row of vortices one panel length h apart (at the nodes; the
//! trailing-edge node carries none), the last collocation point half a panel behind the last of them. The
//! wake continues that row with the particles of the last steps, s apart, s the trailing edge's path
//! relative to the far fluid over one step. Where the first particle sits decides what the last collocation
//! point sees of the near wake: in the continuous limit a locally uniform sheet induces nothing at a point on
//! itself, and the two rows reproduce that only if their sums balance. With K body vortices at distances
//! h (k + 1/2) ahead and the particles at d, d + a s, d + (a + 1) s, ... behind (a s the first step of a new
//! particle: a = 1 for forward Euler, 3/2 for Adams–Bashforth without history), both rows covering the same
//! length D -> infinity,
//!
//!   sum_k 1 / (k + 1/2) - ln(D / h)  ->  -psi(1/2),
//!   s / d + sum_m s / (d + (a + m) s) - ln(D / s)  ->  s / d - psi(d / s + a),
//!
//! psi the digamma function, so the balance is
//!
//!   s / d - psi(d / s + a) = ln(s / h) - psi(1/2).                                      (*)
//!
//! At s = h and a = 1 its root is d = h / 2: the particles continue the body's row exactly (the classical
//! lumped-vortex wake, one particle per panel length, the first a quarter of the path behind a trailing
//! edge set a quarter panel ahead of the node). As s / h -> 0 it tends to d = e^psi(1/2) h = 0.1404 h, closer
//! than the quarter-panel rule's h / 4 + s / 4, which puts a finely spaced near wake too far from the last
//! collocation point: on a heaving plate at k = 1 with 20 panels and U dt = h / 10 the quarter-panel rule's
//! lift is 7.9 % above Theodorsen's against 3.4 % with (*), which is within 0.4 % of its value at U dt = h
//! (`tests/fluid.rs`). The swimmer's are about s / h = 0.03 (1.3 m/s times dt over a 0.05 m panel).
//!
//! The particle then sits at d from the collocation point, well inside one core radius if the kernel's core
//! is not small against 0.14 h: the core would then hide the newest particles from the body. Keep
//! `wake.core_radius` below about 0.05 h (on the plate at U dt = h / 10, 20 panels: lift 3.4 % above
//! Theodorsen with cores of 0.02 h and below, 5.6 % with 0.2 h).
//!
//! The free swimmer at low speed sweeps its tail back through its own recent wake, and particles end up
//! within micrometres of its panels (the crossing mirror keeps them on their side, not away from it). A
//! core of 0.2 h blunts them; a core small enough for this rule does not: the Fig. 2 case at 40 elements
//! with a 0.00125 m core (0.05 h) gathers 300 such particles on its rear panels from t = 6.75 s on and then
//! accelerates from 0.09 to 0.49 m/s within 2 s. With the particles that come within 0.1 h of a panel
//! absorbed into the bound circulation (`wake.absorb_distance`, [`super::PanelMethod::absorb_near_body`])
//! the same run gives V-bar = 0.1265 m/s over 6.9-12 s against 0.1270 at 20 elements, and this rule is
//! the default.

/// Distance d / h (panel lengths) between the last collocation point and the newly shed particle that
/// balances the near wake against the body's vortex row, the root of (*) in the module docs.
///
/// `spacing` is s / h, the trailing edge's relative path over the step in panel lengths (>= 0); `first_step`
/// is a, a new particle's first convection step in units of s (1 for forward Euler, 3/2 for Adams–Bashforth
/// with a zero previous velocity).
pub fn lattice_distance(spacing: f64, first_step: f64) -> f64 {
    let psi_half = digamma(0.5);
    // Below this spacing the root is its s -> 0 expansion d = e^psi(1/2) h - (a - 3/2) s to round-off.
    if spacing < 1e-6 {
        return psi_half.exp() - (first_step - 1.5) * spacing;
    }
    let target = spacing.ln() - psi_half;
    // g(x) = 1/x - psi(x + a), x = d / s, falls monotonically from +inf to -inf: bracket, then Newton.
    let g = |x: f64| 1.0 / x - digamma(x + first_step) - target;
    let (mut lo, mut hi) = (1e-12, 1.0);
    while g(hi) > 0.0 {
        lo = hi;
        hi *= 2.0;
    }
    let mut x = 0.5 * (lo + hi);
    for _ in 0..100 {
        let gx = g(x);
        if gx > 0.0 {
            lo = x;
        } else {
            hi = x;
        }
        let newton = x + gx / (1.0 / (x * x) + trigamma(x + first_step));
        x = if newton > lo && newton < hi {
            newton
        } else {
            0.5 * (lo + hi)
        };
        if hi - lo < 1e-15 * hi || gx == 0.0 {
            break;
        }
    }
    x * spacing
}

/// Digamma function psi(x) = d ln Gamma / dx for x > 0: upward recurrence to x >= 16, then the asymptotic
/// series to x^-10 (truncation below 1e-16 there).
fn digamma(mut x: f64) -> f64 {
    let mut sum = 0.0;
    while x < 16.0 {
        sum -= 1.0 / x;
        x += 1.0;
    }
    let z = 1.0 / (x * x);
    let series = z * (1.0 / 12.0 - z * (1.0 / 120.0 - z * (1.0 / 252.0 - z * (1.0 / 240.0 - z / 132.0))));
    sum + x.ln() - 0.5 / x - series
}

/// Trigamma function psi'(x) for x > 0, by the same recurrence and its series to x^-11.
fn trigamma(mut x: f64) -> f64 {
    let mut sum = 0.0;
    while x < 16.0 {
        sum += 1.0 / (x * x);
        x += 1.0;
    }
    let z = 1.0 / (x * x);
    let series = z / x * (1.0 / 6.0 - z * (1.0 / 30.0 - z * (1.0 / 42.0 - z * (1.0 / 30.0 - z * 5.0 / 66.0))));
    sum + 1.0 / x + 0.5 * z + series
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn digamma_matches_known_values() {
        let euler = 0.577_215_664_901_532_9;
        assert!((digamma(1.0) + euler).abs() < 1e-14);
        assert!((digamma(0.5) + euler + 2.0 * 2f64.ln()).abs() < 1e-14);
        // psi(x + 1) = psi(x) + 1/x across the recurrence's switch at 16.
        for x in [0.3, 2.7, 15.5, 15.99, 30.0] {
            assert!((digamma(x + 1.0) - digamma(x) - 1.0 / x).abs() < 1e-14);
        }
        assert!((trigamma(1.0) - std::f64::consts::PI.powi(2) / 6.0).abs() < 1e-14);
        for x in [0.4, 3.0, 9.0] {
            let numeric = (digamma(x + 1e-5) - digamma(x - 1e-5)) / 2e-5;
            assert!((trigamma(x) - numeric).abs() < 1e-8 * trigamma(x));
        }
    }

    /// The velocity the two rows induce at the collocation point, summed vortex by vortex over a length
    /// `length` (in panel lengths) on either side, each vortex of strength gamma times its spacing: the
    /// near wake at distance d, then a, a + 1, ... spacings further.
    fn imbalance(d: f64, s: f64, a: f64, length: f64) -> f64 {
        let body: f64 = (0..length.round() as usize).map(|k| 1.0 / (k as f64 + 0.5)).sum();
        let mut wake = s / d;
        let mut x = d + a * s;
        while x < length {
            wake += s / x;
            x += s;
        }
        body - wake
    }

    #[test]
    fn the_shed_distance_balances_the_rows() {
        // At s = h with forward Euler the wake continues the body's row: d = h / 2.
        assert!((lattice_distance(1.0, 1.0) - 0.5).abs() < 1e-12);
        for (s, a) in [(1.0, 1.0), (0.3, 1.0), (0.1, 1.5), (0.03, 1.5), (2.0, 1.0)] {
            let d = lattice_distance(s, a);
            let length = 20_000.0;
            // The sums converge like spacing / length; a quarter of the spacing off in d is felt at O(1).
            let at_root = imbalance(d, s, a, length).abs();
            let off = imbalance(d * 1.25, s, a, length).abs();
            assert!(at_root < 1e-3, "s = {s}, a = {a}: imbalance {at_root} at d = {d}");
            assert!(off > 20.0 * at_root, "s = {s}: {off} vs {at_root}");
        }
        // The small-spacing limit.
        let limit = digamma(0.5).exp();
        assert!((lattice_distance(0.0, 1.5) - limit).abs() < 1e-15);
        assert!((lattice_distance(1e-4, 1.0) - (limit + 0.5e-4)).abs() < 1e-8);
        assert!((lattice_distance(2e-6, 1.0) - lattice_distance(0.5e-6, 1.0)).abs() < 1e-5);
    }
}
