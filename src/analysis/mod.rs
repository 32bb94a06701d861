//! Analysis of a run: the body frame and swimming velocity (the crate docs' conventions), window statistics
//! by FFT (mean forward velocity, dominant frequency, amplitude) and the tests of the quasi-steady stopping
//! rule (`stopping.rs`), reused by `run` and by sweeps; [`compare`] measures how far one run is from another
//! on them, and [`labels`] says which mode a finished run swims in; [`energy`] holds the body's energetics
//! step by step and the energy budget, [`swimming`] the metrics of a window (cost of transport, Strouhal
//! number, body wave, efficiencies).

pub mod compare;
pub mod energy;
pub mod labels;
mod spectrum;
mod stopping;
pub mod swimming;
pub mod terminal;

pub use energy::{BudgetReport, EnergyBudget, PowerForces, StepEnergetics};
pub use spectrum::{Spectrum, dominant_frequency};
pub use stopping::{MIN_PERIODS, at_rest, projected_drift, rms, trend, windows_agree};
pub use swimming::{BodyWave, METRIC_NAMES, MetricInputs, SwimmingMetrics, WindowMeans};

/// The body's mean frame: centroid of the nodes and the mean orientation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BodyFrame {
    /// Mean of the node positions (m).
    pub centroid: [f64; 2],
    /// Unit vector of the mean orientation, pointing from tail to head (forward).
    pub forward: [f64; 2],
}

impl BodyFrame {
    /// The frame of the nodes (x, y), head first: `forward` is minus the mean of the element unit tangents.
    pub fn from_nodes(x: &[f64], y: &[f64]) -> Self {
        let n = x.len();
        let (mut cx, mut cy) = (0.0, 0.0);
        for i in 0..n {
            cx += x[i];
            cy += y[i];
        }
        let (mut tx, mut ty) = (0.0, 0.0);
        for i in 0..n - 1 {
            let (dx, dy) = (x[i + 1] - x[i], y[i + 1] - y[i]);
            let l = dx.hypot(dy);
            tx += dx / l;
            ty += dy / l;
        }
        let l = tx.hypot(ty);
        BodyFrame {
            centroid: [cx / n as f64, cy / n as f64],
            forward: [-tx / l, -ty / l],
        }
    }

    /// The lateral unit vector: `forward` turned +90 degrees.
    pub fn lateral(&self) -> [f64; 2] {
        [-self.forward[1], self.forward[0]]
    }

    /// Components (along `forward`, along `lateral`) of a vector.
    pub fn components(&self, v: [f64; 2]) -> (f64, f64) {
        let l = self.lateral();
        (
            v[0] * self.forward[0] + v[1] * self.forward[1],
            v[0] * l[0] + v[1] * l[1],
        )
    }
}

/// The swimming velocity V: the mean of the node velocities (m/s).
pub fn mean_velocity(u: &[f64], v: &[f64]) -> [f64; 2] {
    let n = u.len() as f64;
    [u.iter().sum::<f64>() / n, v.iter().sum::<f64>() / n]
}

/// Statistics of the analysis window.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct WindowSummary {
    /// V-bar: mean of V_par over the window (m/s).
    pub mean_velocity: f64,
    /// Mean of V_par over the window's first and second halves (m/s), to judge steadiness.
    pub mean_velocity_halves: [f64; 2],
    /// Dominant frequency of the tail's lateral motion (Hz); 0 when the signal is flat.
    pub frequency_hz: f64,
    /// 1 / frequency (s); infinite when the signal is flat.
    pub period_s: f64,
    /// Half the peak-to-peak tail lateral displacement over the window (m).
    pub tail_amplitude_m: f64,
}

/// Window statistics from per-step samples of V_par (m/s) and the tail's lateral displacement (m), spaced `dt` (s).
pub fn summarise_window(v_par: &[f64], tail_lateral: &[f64], dt: f64) -> WindowSummary {
    let mean = |s: &[f64]| s.iter().sum::<f64>() / s.len().max(1) as f64;
    let half = v_par.len() / 2;
    let (lo, hi) = tail_lateral
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &y| {
            (lo.min(y), hi.max(y))
        });
    let frequency_hz = dominant_frequency(tail_lateral, dt);
    WindowSummary {
        mean_velocity: mean(v_par),
        mean_velocity_halves: [mean(&v_par[..half]), mean(&v_par[half..])],
        frequency_hz,
        period_s: if frequency_hz > 0.0 {
            1.0 / frequency_hz
        } else {
            f64::INFINITY
        },
        tail_amplitude_m: if tail_lateral.is_empty() { 0.0 } else { 0.5 * (hi - lo) },
    }
}

/// The heave rig's response over the analysis window (the paper's §3.1, Fig. 4).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct HeaveResponse {
    /// A_tail / A_head: half the peak-to-peak excursion of the tail's absolute y (inertial frame, node N) over
    /// the window, divided by the heave amplitude A (dimensionless).
    pub amplitude_ratio: f64,
    /// The same from the first harmonic only: the amplitude of the tail's y at the heave frequency f, by
    /// projection on sin and cos over the largest whole number of heave periods at the end of the window,
    /// divided by A (dimensionless). Equal to `amplitude_ratio` for a settled, linear response; a transient
    /// at another frequency or a non-linear response makes them differ. `None` when the window is shorter than
    /// one period.
    pub amplitude_ratio_harmonic: Option<f64>,
}

/// The heave response from per-step samples of the tail's absolute y (m) spaced `dt` (s), for heave amplitude
/// `amplitude` (m, > 0) at `frequency` (Hz).
pub fn heave_response(tail_y: &[f64], amplitude: f64, frequency: f64, dt: f64) -> HeaveResponse {
    let (lo, hi) = tail_y.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &y| {
        (lo.min(y), hi.max(y))
    });
    let amplitude_ratio = if tail_y.is_empty() {
        0.0
    } else {
        0.5 * (hi - lo) / amplitude
    };
    let periods = (tail_y.len() as f64 * frequency * dt).floor();
    let n = (periods / (frequency * dt)).round() as usize;
    let amplitude_ratio_harmonic = (periods >= 1.0 && n >= 2).then(|| {
        let w = 2.0 * std::f64::consts::PI * frequency * dt;
        let tail = &tail_y[tail_y.len() - n..];
        let (mut s, mut c) = (0.0, 0.0);
        for (k, y) in tail.iter().enumerate() {
            s += y * (w * k as f64).sin();
            c += y * (w * k as f64).cos();
        }
        2.0 * s.hypot(c) / n as f64 / amplitude
    });
    HeaveResponse {
        amplitude_ratio,
        amplitude_ratio_harmonic,
    }
}

/// Least-squares fit of y ~ a sin(w t) + c cos(w t) + d + e (t - t_0) to samples `y` at times `t` (s),
/// angular frequency `w` (rad/s): the trend absorbs a slow drift such as a starting vortex's decay. Returns
/// (a, c), NaN when the samples do not determine them (fewer than four distinct times).
pub fn fit_harmonic(t: &[f64], y: &[f64], w: f64) -> (f64, f64) {
    use nalgebra::{Matrix4, Vector4};
    let mut m = Matrix4::zeros();
    let mut r = Vector4::zeros();
    for (&ti, &yi) in t.iter().zip(y) {
        let phi = Vector4::new((w * ti).sin(), (w * ti).cos(), 1.0, ti - t[0]);
        m += phi * phi.transpose();
        r += phi * yi;
    }
    match m.lu().solve(&r) {
        Some(c) => (c[0], c[1]),
        None => (f64::NAN, f64::NAN),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frame_of_a_straight_body_points_to_the_head() {
        let x = [0.0, 0.5, 1.0];
        let y = [0.0, 0.0, 0.0];
        let f = BodyFrame::from_nodes(&x, &y);
        assert_eq!(f.forward, [-1.0, 0.0]);
        assert_eq!(f.lateral(), [-0.0, -1.0]);
        assert_eq!(f.centroid, [0.5, 0.0]);
        assert_eq!(f.components([-2.0, 0.0]).0, 2.0);
    }

    #[test]
    fn window_summary_of_a_sine() {
        let dt = 0.00125;
        let f = 1.3;
        let n = 16384;
        let tail: Vec<f64> = (0..n)
            .map(|i| 0.1 * (2.0 * std::f64::consts::PI * f * i as f64 * dt).sin())
            .collect();
        let v: Vec<f64> = vec![0.2; n];
        let s = summarise_window(&v, &tail, dt);
        assert!((s.mean_velocity - 0.2).abs() < 1e-12);
        assert!((s.frequency_hz - f).abs() < 1e-3 * f, "{}", s.frequency_hz);
        assert!((s.tail_amplitude_m - 0.1).abs() < 1e-4);
    }

    #[test]
    fn heave_response_of_a_sine_and_of_a_transient() {
        let (dt, f, a) = (0.001, 2.3, 0.004);
        let w = 2.0 * std::f64::consts::PI * f;
        // A settled response: 3 A at f, phase-shifted, on an offset.
        let y: Vec<f64> = (0..5000)
            .map(|i| 0.01 + 3.0 * a * (w * i as f64 * dt + 0.7).sin())
            .collect();
        let r = heave_response(&y, a, f, dt);
        assert!((r.amplitude_ratio - 3.0).abs() < 1e-4, "{r:?}");
        assert!((r.amplitude_ratio_harmonic.unwrap() - 3.0).abs() < 2e-3, "{r:?}");
        // Plus a free oscillation at 1.7 f: peak-to-peak sees it, the first harmonic (almost) does not.
        let z: Vec<f64> = y
            .iter()
            .enumerate()
            .map(|(i, v)| v + a * (1.7 * w * i as f64 * dt).sin())
            .collect();
        let r = heave_response(&z, a, f, dt);
        assert!(r.amplitude_ratio > 3.5, "{r:?}");
        assert!((r.amplitude_ratio_harmonic.unwrap() - 3.0).abs() < 0.05, "{r:?}");
        // Shorter than one period: no harmonic.
        assert_eq!(heave_response(&y[..100], a, f, dt).amplitude_ratio_harmonic, None);
    }
}
