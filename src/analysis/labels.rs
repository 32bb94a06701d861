//! What a finished swimmer run is: the mode it swims in, whether it swims at all, whether its window is
//! quasi-steady, and when its final mode took over. The sweeps of the paper's figures label every point with
//! these (`swimfsi reproduce fig5|fig6a|fig6b|fig7`, file `labels.csv`).
//!
//! - The **mode** is the bending mode whose natural frequency is nearest the run's dominant frequency: the
//!   frequency axis is cut at the midpoints between consecutive fluid-loaded natural frequencies of the free
//!   body (the case's own, [`crate::coupling::fluid_loaded_frequencies`]), and mode k owns the band around
//!   F_k. A run without a dominant frequency (no motion) has none.
//! - A run **swims** when its V-bar exceeds [`SWIMMING_SPEED`].
//! - The **takeover** time of a run whose final mode k is above 1 is the centre of the first sliding window in
//!   which the dominant frequency of the tail's lateral motion is above the midpoint between F_(k-1) and F_k
//!   ([`SampledRun::mode_takeover_time`], windows of [`TAKEOVER_WINDOW_S`] every [`TAKEOVER_STEP_S`]). A run
//!   that starts in its final mode, or whose final mode is 1, has none.
//! - The **rise in the window** is how much V-bar changed across the window: the mean of V_par over its second
//!   half less that over its first, over V-bar ([`window_rise`]). The quasi-steady flag compares the same two
//!   halves with the RMS of V_par, which a slow swimmer's oscillation makes large beside its mean, so a slow
//!   body still speeding up can pass it; the rise says how far it still was from settled.

use super::compare::SampledRun;

/// V-bar above which a run swims (m/s): one hundredth of the paper's 1 m body length per second. The paper
/// states no threshold; this one is a choice, and `labels.csv` keeps V-bar beside the label.
pub const SWIMMING_SPEED: f64 = 0.01;

/// Length of the takeover's sliding window (s), also the wake-accuracy check's
/// ([`super::compare::LateCriteria`]): 256 samples of 10 ms, about three periods of mode 1 (1.1-1.16 Hz),
/// 0.39 Hz frequency bins.
pub const TAKEOVER_WINDOW_S: f64 = 2.56;

/// Step of the takeover's sliding window (s).
pub const TAKEOVER_STEP_S: f64 = 0.1;

/// A finished run's labels.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct RunLabels {
    /// The bending mode it swims in (1 the first), `None` without a dominant frequency.
    pub mode: Option<usize>,
    /// Its dominant frequency over F1, the first fluid-loaded natural frequency of the free body (NaN, written
    /// as JSON's null, when the run has none).
    #[serde(deserialize_with = "nan_for_null")]
    pub frequency_over_f1: f64,
    /// V-bar above [`SWIMMING_SPEED`].
    pub swims: bool,
    /// When its final mode took over (s), `None` when it did not (see the module docs).
    pub takeover_s: Option<f64>,
    /// How it ended, with the evidence ([`super::terminal::classify_end`]); `None` for labels written before
    /// it was classified, or by [`label_run`] alone.
    #[serde(default)]
    pub end: Option<super::terminal::EndReport>,
}

/// A number that JSON wrote as null because it was not finite.
fn nan_for_null<'de, D: serde::Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    Ok(<Option<f64> as serde::Deserialize>::deserialize(d)?.unwrap_or(f64::NAN))
}

/// The mode (1-based) whose band holds `frequency_hz`, the bands cut at the midpoints of the increasing
/// natural frequencies `natural_hz` (Hz); `None` for a frequency that is not positive and finite or an empty
/// list.
pub fn mode_of(frequency_hz: f64, natural_hz: &[f64]) -> Option<usize> {
    if !(frequency_hz > 0.0 && frequency_hz.is_finite()) || natural_hz.is_empty() {
        return None;
    }
    let above = natural_hz
        .windows(2)
        .take_while(|f| frequency_hz > 0.5 * (f[0] + f[1]))
        .count();
    Some(above + 1)
}

/// The labels of a run with window statistics `mean_velocity` (V-bar, m/s) and `frequency_hz` (its dominant
/// frequency, Hz), its time series `series`, and the body's increasing fluid-loaded natural frequencies
/// `natural_hz` (Hz, at least one).
pub fn label_run(mean_velocity: f64, frequency_hz: f64, series: &SampledRun, natural_hz: &[f64]) -> RunLabels {
    let mode = mode_of(frequency_hz, natural_hz);
    let takeover_s = match mode {
        Some(k) if k >= 2 => {
            let split_hz = 0.5 * (natural_hz[k - 2] + natural_hz[k - 1]);
            let window = (TAKEOVER_WINDOW_S / series.dt).round() as usize;
            let step = (TAKEOVER_STEP_S / series.dt).round() as usize;
            series
                .mode_takeover_time(window, step, split_hz)
                // A run in its final mode from its first window did not change mode.
                .filter(|&t| t > series.start_s + 0.5 * TAKEOVER_WINDOW_S + TAKEOVER_STEP_S)
        }
        _ => None,
    };
    RunLabels {
        mode,
        frequency_over_f1: natural_hz.first().map_or(f64::NAN, |f1| frequency_hz / f1),
        swims: mean_velocity > SWIMMING_SPEED,
        takeover_s,
        end: None,
    }
}

/// The rise of V-bar across a window (dimensionless): `(halves[1] - halves[0]) / mean_velocity`, the means of
/// V_par over the window's second and first halves (m/s) against its whole mean (m/s); `None` when the mean
/// is zero or any of the three is not finite. 0.1 is a body whose speed rose by a tenth of V-bar within
/// the window; a negative rise is a body slowing down.
pub fn window_rise(halves: [f64; 2], mean_velocity: f64) -> Option<f64> {
    // A half that is not finite makes the rise not finite too.
    let rise = (halves[1] - halves[0]) / mean_velocity;
    rise.is_finite().then_some(rise)
}

#[cfg(test)]
mod tests {
    use super::*;

    const NATURAL: [f64; 3] = [1.08, 3.22, 6.77];

    /// Labels written to JSON read back the same, a missing frequency (NaN, JSON's null) included.
    #[test]
    fn labels_survive_json() {
        use super::super::terminal::{EndReport, EndState};
        let end = EndReport {
            state: EndState::Settling,
            trend_per_s: Some(1e-4),
            projected_drift: Some(0.02),
            settles_at_s: Some(420.0),
            growth_wait_s: None,
            second_frequency_hz: None,
            frequency_ratio: None,
        };
        let labels = RunLabels {
            mode: Some(2),
            frequency_over_f1: 2.9814,
            swims: true,
            takeover_s: Some(12.5),
            end: Some(end),
        };
        let back: RunLabels = serde_json::from_str(&serde_json::to_string(&labels).unwrap()).unwrap();
        assert_eq!(back, labels);
        // Labels kept before the end was classified read back without one.
        let old = r#"{"mode":1,"frequency_over_f1":1.0,"swims":true,"takeover_s":null}"#;
        assert_eq!(serde_json::from_str::<RunLabels>(old).unwrap().end, None);
        let none = RunLabels {
            mode: None,
            frequency_over_f1: f64::NAN,
            swims: false,
            takeover_s: None,
            end: None,
        };
        let text = serde_json::to_string(&none).unwrap();
        assert!(text.contains("\"frequency_over_f1\":null"), "{text}");
        let back: RunLabels = serde_json::from_str(&text).unwrap();
        assert!(back.frequency_over_f1.is_nan() && back.mode.is_none() && !back.swims && back.takeover_s.is_none());
    }

    #[test]
    fn the_bands_are_cut_at_the_midpoints() {
        assert_eq!(mode_of(0.5, &NATURAL), Some(1));
        assert_eq!(mode_of(2.14, &NATURAL), Some(1));
        assert_eq!(mode_of(2.16, &NATURAL), Some(2));
        assert_eq!(mode_of(3.04, &NATURAL), Some(2));
        assert_eq!(mode_of(5.0, &NATURAL), Some(3));
        assert_eq!(mode_of(40.0, &NATURAL), Some(3));
        assert_eq!(mode_of(0.0, &NATURAL), None);
        assert_eq!(mode_of(f64::NAN, &NATURAL), None);
        assert_eq!(mode_of(1.0, &[]), None);
    }

    /// A tail that moves at F1 until 20 s and at F2's frequency after: mode 2, taking over within one
    /// window of the switch; the same signal at F1 throughout is mode 1 with no takeover.
    #[test]
    fn a_switch_of_frequency_is_a_takeover_of_the_second_mode() {
        let dt = 0.01;
        let t: Vec<f64> = (0..6000).map(|i| i as f64 * dt).collect();
        let (f1, f2) = (1.1, 3.0);
        let switched: Vec<f64> = t
            .iter()
            .map(|&t| {
                let f = if t < 20.0 { f1 } else { f2 };
                (2.0 * std::f64::consts::PI * f * t).sin()
            })
            .collect();
        let v = vec![1.0; t.len()];
        let run = SampledRun::from_columns(&t, &v, &switched).unwrap();
        let l = label_run(1.0, f2, &run, &NATURAL);
        assert_eq!(l.mode, Some(2));
        assert!(l.swims);
        let at = l.takeover_s.expect("a takeover");
        assert!((at - 20.0).abs() <= 0.5 * TAKEOVER_WINDOW_S, "{at}");
        assert!((l.frequency_over_f1 - f2 / NATURAL[0]).abs() < 1e-15);

        let steady: Vec<f64> = t.iter().map(|&t| (2.0 * std::f64::consts::PI * f1 * t).sin()).collect();
        let run = SampledRun::from_columns(&t, &v, &steady).unwrap();
        let l = label_run(0.005, f1, &run, &NATURAL);
        assert_eq!((l.mode, l.swims, l.takeover_s), (Some(1), false, None));
    }

    /// A body accelerating uniformly from 0.1 to 0.3 m/s over a window: halves at 0.15 and 0.25, mean 0.2, so a
    /// rise of a half; a constant speed has none, and a body at rest none defined.
    #[test]
    fn the_rise_is_the_change_between_the_halves_over_the_mean() {
        let n = 1000;
        let v: Vec<f64> = (0..n).map(|i| 0.1 + 0.2 * (i as f64 + 0.5) / n as f64).collect();
        let mean = |s: &[f64]| s.iter().sum::<f64>() / s.len() as f64;
        let halves = [mean(&v[..n / 2]), mean(&v[n / 2..])];
        let rise = window_rise(halves, mean(&v)).unwrap();
        assert!((rise - 0.5).abs() < 1e-12, "{rise}");
        assert_eq!(window_rise([0.2, 0.2], 0.2), Some(0.0));
        assert!(window_rise([0.1, 0.05], 0.075).unwrap() < 0.0);
        assert_eq!(window_rise([0.0, 0.0], 0.0), None);
        assert_eq!(window_rise([f64::NAN, 0.1], 0.1), None);
    }

    /// A run in mode 2 from its start has no takeover.
    #[test]
    fn a_run_in_its_final_mode_from_the_start_has_no_takeover() {
        let dt = 0.01;
        let t: Vec<f64> = (0..3000).map(|i| i as f64 * dt).collect();
        let y: Vec<f64> = t
            .iter()
            .map(|&t| (2.0 * std::f64::consts::PI * 3.0 * t).sin())
            .collect();
        let run = SampledRun::from_columns(&t, &vec![1.0; t.len()], &y).unwrap();
        assert_eq!(label_run(1.0, 3.0, &run, &NATURAL).takeover_s, None);
    }
}
