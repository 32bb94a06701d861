//! The tests of the quasi-steady stopping rule (`numerics.stop = "quasi-steady"`, applied by
//! [`crate::run`]): two consecutive analysis windows that agree relative to the signal's own scale, a trend
//! of V_par over them that projects no more than the same tolerance of change to twice the elapsed time
//! (terminal, not merely slow), and a body at rest relative to the body's scales. Pure functions of the
//! windows' samples.

use super::summarise_window;

/// Fewest periods of its dominant frequency a window must hold for its frequency, and so its steadiness,
/// to be judged: fewer, and a drifting transient can pass for a steady beat.
pub const MIN_PERIODS: f64 = 4.0;

/// Whether the last analysis window and the one before agree within `tolerance` (relative, in (0, 1)),
/// from their per-step samples of V_par (m/s) and of the tail's lateral displacement (m) spaced `dt` (s),
/// the two windows of one length:
/// - V-bar: |V-bar_last - V-bar_previous| <= tolerance x the RMS of V_par over both windows (the velocity's
///   own scale: V-bar itself for a swimmer, the oscillation for a body that only beats in place);
/// - the tail's dominant frequency: both windows hold at least [`MIN_PERIODS`] periods of it, and
///   |f_last - f_previous| <= tolerance x the larger;
/// - the tail amplitude (half its peak to peak): |A_last - A_previous| <= tolerance x the larger, which is
///   not zero.
///
/// A flat signal (no beat, or V_par zero throughout) is never quasi-steady here: that is [`at_rest`]'s case.
pub fn windows_agree(
    previous_v_par: &[f64],
    previous_tail: &[f64],
    last_v_par: &[f64],
    last_tail: &[f64],
    dt: f64,
    tolerance: f64,
) -> bool {
    let samples = previous_v_par.len() + last_v_par.len();
    if previous_v_par.is_empty() || last_v_par.is_empty() {
        return false;
    }
    let previous = summarise_window(previous_v_par, previous_tail, dt);
    let last = summarise_window(last_v_par, last_tail, dt);
    let square_sum: f64 = previous_v_par.iter().chain(last_v_par).map(|v| v * v).sum();
    let rms = (square_sum / samples as f64).sqrt();
    let velocity = rms > 0.0 && (last.mean_velocity - previous.mean_velocity).abs() <= tolerance * rms;
    let judged = |f: f64, window: &[f64]| f * window.len() as f64 * dt >= MIN_PERIODS;
    let (fp, fl) = (previous.frequency_hz, last.frequency_hz);
    let frequency = judged(fp, previous_tail) && judged(fl, last_tail) && (fl - fp).abs() <= tolerance * fl.max(fp);
    let (ap, al) = (previous.tail_amplitude_m, last.tail_amplitude_m);
    let amplitude = al.max(ap) > 0.0 && (al - ap).abs() <= tolerance * al.max(ap);
    velocity && frequency && amplitude
}

/// The root mean square of `samples` (their units); 0 for none.
pub fn rms(samples: &[f64]) -> f64 {
    (samples.iter().map(|v| v * v).sum::<f64>() / samples.len().max(1) as f64).sqrt()
}

/// Harmonics of the beat fitted beside the line in [`trend`]: V_par oscillates at twice the tail's
/// frequency, and an asymmetric gait adds the frequency itself and its third multiple.
pub const TREND_HARMONICS: usize = 3;

/// The slope (units of the samples per second) of the line in a least-squares fit of a line and the first
/// [`TREND_HARMONICS`] harmonics of `frequency_hz` to `samples` spaced `dt` (s): the beat's oscillation,
/// fitted with it, does not tilt the line as it tilts a line fitted alone (by 12 A / (w T^2) for
/// A sin(w t) over T, which the elapsed time of [`projected_drift`] multiplies). A frequency that is not
/// positive and finite fits the line alone; 0 for fewer samples than unknowns (or a singular fit).
pub fn trend(samples: &[f64], dt: f64, frequency_hz: f64) -> f64 {
    use nalgebra::{SMatrix, SVector};
    const UNKNOWNS: usize = 2 + 2 * TREND_HARMONICS;
    let beats = frequency_hz.is_finite() && frequency_hz > 0.0;
    let n = samples.len();
    if n < UNKNOWNS {
        return 0.0;
    }
    let mut normal = SMatrix::<f64, UNKNOWNS, UNKNOWNS>::zeros();
    let mut rhs = SVector::<f64, UNKNOWNS>::zeros();
    let centre = 0.5 * (n - 1) as f64 * dt;
    let w = 2.0 * std::f64::consts::PI * frequency_hz;
    for (i, &y) in samples.iter().enumerate() {
        let t = i as f64 * dt - centre;
        let mut phi = SVector::<f64, UNKNOWNS>::zeros();
        phi[0] = 1.0;
        phi[1] = t;
        for k in 0..TREND_HARMONICS {
            // Without a beat the harmonic columns stay zero and are pinned below.
            if beats {
                let (s, c) = (w * (k + 1) as f64 * t).sin_cos();
                phi[2 + 2 * k] = s;
                phi[3 + 2 * k] = c;
            }
        }
        normal += phi * phi.transpose();
        rhs += phi * y;
    }
    if !beats {
        for j in 2..UNKNOWNS {
            normal[(j, j)] = 1.0;
        }
    }
    normal.lu().solve(&rhs).map_or(0.0, |c| c[1])
}

/// The change of V-bar that the trend of `v_par` (m/s, samples spaced `dt` s, the last one at `elapsed` s
/// of the run, the tail's beat at `frequency_hz`: [`trend`]) projects from now to twice the elapsed time,
/// relative to the RMS of `v_par`: |trend| x elapsed / RMS (dimensionless; infinite for a signal without
/// motion). A body approaching its terminal state as V-bar_inf - A exp(-t / T) changes by less than the
/// projection from now on, so a run the rule stops with projection `d` has V-bar within `d` of its value at
/// twice its stopping time; a body still accelerating faster than linearly (a mode taking over) is the case
/// it cannot foresee.
pub fn projected_drift(v_par: &[f64], dt: f64, frequency_hz: f64, elapsed: f64) -> f64 {
    let rms = rms(v_par);
    if rms > 0.0 {
        trend(v_par, dt, frequency_hz).abs() * elapsed / rms
    } else {
        f64::INFINITY
    }
}

/// Whether the body is at rest over a window, from its per-step samples of the swimming speed |V| (m/s) and
/// of the tail's lateral displacement (m): every |sample| at most `speed_limit` (m/s) and `tail_limit` (m)
/// respectively, and neither largest |sample| growing from the window's first half to its second (so that a
/// slowly growing instability still small is not taken for rest).
pub fn at_rest(speed: &[f64], tail: &[f64], speed_limit: f64, tail_limit: f64) -> bool {
    if speed.len() < 2 || tail.len() < 2 {
        return false;
    }
    let largest = |s: &[f64]| s.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let settled = |s: &[f64], limit: f64| {
        let half = s.len() / 2;
        let (first, second) = (largest(&s[..half]), largest(&s[half..]));
        first.max(second) <= limit && second <= first
    };
    settled(speed, speed_limit) && settled(tail, tail_limit)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    const DT: f64 = 0.01;
    const N: usize = 1000;

    /// V_par = v + dv sin(4 pi f t) and tail = a sin(2 pi f t) over window `k` (0, 1) of N steps.
    fn window(k: usize, v: f64, dv: f64, f: f64, a: f64) -> (Vec<f64>, Vec<f64>) {
        let t = |i: usize| (k * N + i) as f64 * DT;
        (
            (0..N).map(|i| v + dv * (4.0 * PI * f * t(i)).sin()).collect(),
            (0..N).map(|i| a * (2.0 * PI * f * t(i)).sin()).collect(),
        )
    }

    fn agree(previous: &(Vec<f64>, Vec<f64>), last: &(Vec<f64>, Vec<f64>), tolerance: f64) -> bool {
        windows_agree(&previous.0, &previous.1, &last.0, &last.1, DT, tolerance)
    }

    #[test]
    fn a_steady_beat_agrees_and_a_change_of_each_statistic_beyond_the_tolerance_does_not() {
        // 10 s windows at 1.3 Hz: 13 periods each.
        let steady = window(0, 0.5, 0.05, 1.3, 0.1);
        assert!(agree(&steady, &window(1, 0.5, 0.05, 1.3, 0.1), 0.01));
        // V-bar 2% higher, the RMS about 0.5: outside 1%, inside 5%.
        let faster = window(1, 0.51, 0.05, 1.3, 0.1);
        assert!(!agree(&steady, &faster, 0.01));
        assert!(agree(&steady, &faster, 0.05));
        // Frequency 3% higher.
        let higher = window(1, 0.5, 0.05, 1.339, 0.1);
        assert!(!agree(&steady, &higher, 0.01));
        assert!(agree(&steady, &higher, 0.05));
        // Amplitude 3% larger.
        let wider = window(1, 0.5, 0.05, 1.3, 0.103);
        assert!(!agree(&steady, &wider, 0.01));
        assert!(agree(&steady, &wider, 0.05));
    }

    #[test]
    fn velocity_is_judged_against_the_signal_not_a_fixed_floor() {
        // A body beating in place: V-bar about 0, V_par oscillating at 0.2 m/s. A drift of V-bar by 1e-3 m/s
        // is 0.7% of the RMS (0.14 m/s): within 1%; 5e-3 m/s is not.
        let previous = window(0, 0.0, 0.2, 1.3, 0.1);
        assert!(agree(&previous, &window(1, 1e-3, 0.2, 1.3, 0.1), 0.01));
        assert!(!agree(&previous, &window(1, 5e-3, 0.2, 1.3, 0.1), 0.01));
        // A slow swimmer whose V-bar grows by half, from 1e-4 to 1.5e-4 m/s: a change a fixed floor of
        // 1e-4 m/s would let pass, 40% of the RMS.
        let slow = window(0, 1e-4, 1e-5, 1.3, 1e-3);
        assert!(!agree(&slow, &window(1, 1.5e-4, 1e-5, 1.3, 1e-3), 0.01));
    }

    #[test]
    fn a_window_of_too_few_periods_or_a_flat_signal_is_not_judged_steady() {
        // 0.35 Hz: 3.5 periods in 10 s, fewer than MIN_PERIODS, however steady.
        let slow = window(0, 0.5, 0.05, 0.35, 0.1);
        assert!(!agree(&slow, &window(1, 0.5, 0.05, 0.35, 0.1), 0.5));
        let beat = window(0, 0.5, 0.05, 0.45, 0.1);
        assert!(agree(&beat, &window(1, 0.5, 0.05, 0.45, 0.1), 0.01));
        let flat = window(0, 0.0, 0.0, 1.3, 0.0);
        assert!(!agree(&flat, &window(1, 0.0, 0.0, 1.3, 0.0), 0.5));
    }

    #[test]
    fn the_trend_is_the_slope_of_the_mean_and_the_beat_does_not_tilt_it() {
        let line: Vec<f64> = (0..N).map(|i| 0.3 + 0.02 * i as f64 * DT).collect();
        assert!((trend(&line, DT, 1.3) - 0.02).abs() < 1e-12);
        assert!((trend(&line, DT, 0.0) - 0.02).abs() < 1e-12, "the line alone");
        assert_eq!(trend(&line[..5], DT, 1.3), 0.0, "fewer samples than unknowns");
        // A beat on a rising mean, V_par at 2 and 1 times a tail frequency of 2.37 Hz (not a whole number of
        // periods in the window, nor of samples in a period): the slope of the mean alone. The line fitted
        // alone is tilted by the beat, by 12 A / (w T^2) for the whole periods of the 4.74 Hz term (the
        // integral of (t - T/2) sin(w t) over whole periods is -T / w, that of (t - T/2)^2 is T^3 / 12).
        let f = 2.37;
        let beat = |t: f64| 0.05 * (2.0 * PI * 2.0 * f * t).sin() + 0.01 * (2.0 * PI * f * t + 0.3).cos();
        let v: Vec<f64> = (0..N)
            .map(|i| 0.5 + 1e-3 * i as f64 * DT + beat(i as f64 * DT))
            .collect();
        assert!((trend(&v, DT, f) - 1e-3).abs() < 1e-9, "{}", trend(&v, DT, f));
        let whole: Vec<f64> = (0..N).map(|i| 0.05 * (2.0 * PI * 5.0 * i as f64 * DT).sin()).collect();
        let tilt = 12.0 * 0.05 / (2.0 * PI * 5.0 * 10.0 * 10.0);
        let alone = trend(&whole, DT, 0.0);
        assert!((alone.abs() - tilt).abs() <= 0.01 * tilt, "{alone} against {tilt}");
        assert!(trend(&whole, DT, 2.5).abs() < 1e-12);
    }

    #[test]
    fn the_projected_drift_is_the_trend_carried_to_twice_the_time_over_the_rms() {
        // V_par = 1 + 1e-4 t over the last 10 s of a 40 s run: the trend projects 1e-4 x 40 = 4e-3 m/s of
        // change by 80 s, against an RMS of about 1.0035 m/s.
        let rising: Vec<f64> = (0..N).map(|i| 1.0 + 1e-4 * (30.0 + i as f64 * DT)).collect();
        let rms = (rising.iter().map(|v| v * v).sum::<f64>() / N as f64).sqrt();
        let d = projected_drift(&rising, DT, 2.0, 40.0);
        assert!((d - 4e-3 / rms).abs() < 1e-9, "{d}");
        // The same approach as an exponential, V = 1 - 0.1 exp(-t / 20), stopped where the projection is
        // 0.005: its value at twice the time is within the projection.
        let v = |t: f64| 1.0 - 0.1 * (-t / 20.0).exp();
        let elapsed = (1..2000)
            .map(|k| k as f64 * 0.5)
            .find(|&t| {
                let s: Vec<f64> = (0..N).map(|i| v(t - 10.0 + i as f64 * DT)).collect();
                projected_drift(&s, DT, 2.0, t) <= 0.005
            })
            .expect("the approach settles");
        assert!((v(2.0 * elapsed) - v(elapsed)).abs() / v(elapsed) <= 0.005);
        assert_eq!(projected_drift(&vec![0.0; N], DT, 2.0, 40.0), f64::INFINITY);
    }

    #[test]
    fn rest_needs_small_and_not_growing_motion() {
        let decaying: Vec<f64> = (0..N).map(|i| 1e-5 * (-(i as f64) * DT).exp()).collect();
        let growing: Vec<f64> = decaying.iter().rev().copied().collect();
        assert!(at_rest(&decaying, &decaying, 1e-5, 1e-5));
        assert!(!at_rest(&decaying, &decaying, 0.9e-5, 1e-5), "a speed above its limit");
        assert!(!at_rest(&decaying, &decaying, 1e-5, 0.9e-5), "a tail above its limit");
        assert!(!at_rest(&growing, &decaying, 1e-5, 1e-5), "a growing speed");
        assert!(!at_rest(&decaying, &growing, 1e-5, 1e-5), "a growing tail");
        let still = vec![0.0; N];
        assert!(at_rest(&still, &still, 1e-9, 1e-9));
        assert!(!at_rest(&[], &[], 1.0, 1.0));
    }
}
