//! How far one run of a swimmer is from another: the accuracy criteria a cheaper setting (a coarser wake, a
//! faster structure solve) must meet against a reference setting, computed from the two runs' sampled time
//! series (V_par and the tail's lateral displacement, as in `timeseries.csv`).
//!
//! The wake-accuracy criteria ([`AccuracyCriteria::default`]): over the first-mode phase (0-15 s) V_par(t)
//! within 0.5% of its largest magnitude, sample by sample; V-bar, the dominant frequency and the tail
//! amplitude over 6.9-12 s within 0.5%; the time mode 2 takes over within 1.5 s; V-bar, frequency and tail
//! amplitude over the last 20.48 s within 2%.
//!
//! A window (start, end] holds the samples with start < t <= end, like the run's own analysis window (the
//! last `window_steps` steps before the end); V-bar, frequency and amplitude over it are
//! [`summarise_window`]'s. Sampled every few steps, the tail amplitude (half the range of the samples) is
//! low by up to 1 - cos(pi s / P) for samples s apart at period P: 5e-4 relative for 8 steps of 1.25 ms at
//! 1 Hz, and differently for two runs whose phases differ.

use super::{WindowSummary, dominant_frequency, summarise_window};
use std::ops::Range;

/// Samples per window a statistic needs at least (the fewest [`super::Spectrum`] resolves).
const MIN_WINDOW_SAMPLES: usize = 4;

/// Slack, in sample spacings, of a window's ends and of the sampling checks: times written as text differ
/// from k dt by rounding only.
const TIME_SLACK: f64 = 1e-6;

/// A run's time series, uniformly sampled.
#[derive(Debug, Clone, PartialEq)]
pub struct SampledRun {
    /// Time of the first sample (s).
    pub start_s: f64,
    /// Sample spacing (s, > 0).
    pub dt: f64,
    /// V_par at each sample (m/s).
    pub v_par: Vec<f64>,
    /// The tail's lateral displacement in the body frame at each sample (m).
    pub tail_lateral: Vec<f64>,
}

/// Time series that cannot be compared.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CompareError {
    /// The columns have different lengths or fewer than two samples.
    #[error(
        "a run needs at least two samples in columns of equal length (t: {t}, v_par: {v_par}, tail_lateral: {tail_lateral})"
    )]
    Columns {
        /// Samples of each column.
        t: usize,
        v_par: usize,
        tail_lateral: usize,
    },
    /// The sample times are not evenly spaced (or not increasing).
    #[error("the samples are not evenly spaced: t[{index}] - t[{}] = {gap} s, the first spacing is {dt} s", index - 1)]
    Uneven {
        /// The sample after the gap.
        index: usize,
        /// Its gap to the sample before (s).
        gap: f64,
        /// The first spacing (s).
        dt: f64,
    },
    /// The two runs are not sampled at the same times.
    #[error(
        "the runs are sampled at different times: the reference from {reference_start_s} s every {reference_dt} s, \
         the candidate from {candidate_start_s} s every {candidate_dt} s"
    )]
    Sampling {
        /// The reference's first sample time and spacing (s).
        reference_start_s: f64,
        reference_dt: f64,
        /// The candidate's (s).
        candidate_start_s: f64,
        candidate_dt: f64,
    },
    /// A window lies (partly) outside the run or holds too few samples.
    #[error(
        "the window {start_s}-{end_s} s does not fit the run ({run_start_s}-{run_end_s} s sampled every {dt} s): \
         it must lie within it and hold at least {MIN_WINDOW_SAMPLES} samples"
    )]
    Window {
        /// The window (s).
        start_s: f64,
        end_s: f64,
        /// The run's first and last sample times and spacing (s).
        run_start_s: f64,
        run_end_s: f64,
        dt: f64,
    },
}

impl SampledRun {
    /// The run of the columns `t` (s, evenly spaced, increasing), `v_par` (m/s) and `tail_lateral` (m).
    pub fn from_columns(t: &[f64], v_par: &[f64], tail_lateral: &[f64]) -> Result<SampledRun, CompareError> {
        if t.len() < 2 || v_par.len() != t.len() || tail_lateral.len() != t.len() {
            return Err(CompareError::Columns {
                t: t.len(),
                v_par: v_par.len(),
                tail_lateral: tail_lateral.len(),
            });
        }
        let dt = t[1] - t[0];
        for (index, pair) in t.windows(2).enumerate().map(|(i, p)| (i + 1, p)) {
            let gap = pair[1] - pair[0];
            // Negated, so that a NaN time fails too.
            if !(dt > 0.0 && (gap - dt).abs() <= TIME_SLACK * dt) {
                return Err(CompareError::Uneven { index, gap, dt });
            }
        }
        Ok(SampledRun {
            start_s: t[0],
            dt,
            v_par: v_par.to_vec(),
            tail_lateral: tail_lateral.to_vec(),
        })
    }

    /// Time of sample `i` (s).
    pub fn time(&self, i: usize) -> f64 {
        self.start_s + i as f64 * self.dt
    }

    /// Time of the last sample (s).
    pub fn end_s(&self) -> f64 {
        self.time(self.v_par.len() - 1)
    }

    /// The samples of the window (`start_s`, `end_s`] (s): an error when the window reaches beyond the run's
    /// samples or holds fewer than four.
    pub fn window(&self, start_s: f64, end_s: f64) -> Result<Range<usize>, CompareError> {
        let n = self.v_par.len();
        let position = |t: f64| (t - self.start_s) / self.dt;
        let (first, last) = (position(start_s), position(end_s));
        let fits = first >= -TIME_SLACK && last <= (n - 1) as f64 + TIME_SLACK;
        // The first sample after start_s, and the last one at or before end_s.
        let lo = (first + TIME_SLACK).floor() as i64 + 1;
        let hi = (last + TIME_SLACK).floor() as i64 + 1;
        if !fits || hi - lo < MIN_WINDOW_SAMPLES as i64 {
            return Err(CompareError::Window {
                start_s,
                end_s,
                run_start_s: self.start_s,
                run_end_s: self.end_s(),
                dt: self.dt,
            });
        }
        Ok(lo.max(0) as usize..hi as usize)
    }

    /// V-bar, dominant frequency and tail amplitude over the samples `range` ([`summarise_window`]).
    pub fn summary(&self, range: Range<usize>) -> WindowSummary {
        summarise_window(&self.v_par[range.clone()], &self.tail_lateral[range], self.dt)
    }

    /// The time mode 2 takes over: the centre (s) of the first window of `window` samples, the windows
    /// starting every `step` samples from the first, in which the dominant frequency of the tail's lateral
    /// motion exceeds `split_hz` (e.g. the midpoint between the first two natural frequencies); `None`
    /// when no window's does, or the run is shorter than a window.
    pub fn mode_takeover_time(&self, window: usize, step: usize, split_hz: f64) -> Option<f64> {
        let window = window.max(MIN_WINDOW_SAMPLES);
        let n = self.tail_lateral.len();
        (0..=n.checked_sub(window)?)
            .step_by(step.max(1))
            .find(|&s| dominant_frequency(&self.tail_lateral[s..s + window], self.dt) > split_hz)
            .map(|s| self.start_s + (s as f64 + 0.5 * (window - 1) as f64) * self.dt)
    }
}

/// The largest deviation of `candidate`'s V_par from `reference`'s over the window (`start_s`, `end_s`]
/// (s), sample by sample, and the largest magnitudes of both there (m/s): (max |V_c - V_r|, max |V_r|,
/// max |V_c|). The runs must be sampled at the same times.
pub fn velocity_deviation(
    reference: &SampledRun,
    candidate: &SampledRun,
    start_s: f64,
    end_s: f64,
) -> Result<(f64, f64, f64), CompareError> {
    let same = (reference.start_s - candidate.start_s).abs() <= TIME_SLACK * reference.dt
        && (reference.dt - candidate.dt).abs() <= TIME_SLACK * reference.dt;
    if !same {
        return Err(CompareError::Sampling {
            reference_start_s: reference.start_s,
            reference_dt: reference.dt,
            candidate_start_s: candidate.start_s,
            candidate_dt: candidate.dt,
        });
    }
    let range = reference.window(start_s, end_s)?;
    candidate.window(start_s, end_s)?;
    let largest = |v: &[f64]| v.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    let (r, c) = (&reference.v_par[range.clone()], &candidate.v_par[range]);
    let deviation = r.iter().zip(c).fold(0.0f64, |m, (a, b)| m.max((b - a).abs()));
    Ok((deviation, largest(r), largest(c)))
}

/// (candidate - reference) / |reference|; infinite or NaN when the reference is 0.
pub fn relative_difference(reference: f64, candidate: f64) -> f64 {
    (candidate - reference) / reference.abs()
}

/// The criteria a run must meet against a reference run. [`Default`]: the wake-accuracy criteria of the module docs.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct AccuracyCriteria {
    /// End of the first-mode phase (s): V_par is compared sample by sample over (start, this].
    pub first_mode_end_s: f64,
    /// Largest deviation of V_par over the first-mode phase, relative to the reference's largest |V_par|.
    pub velocity_tolerance: f64,
    /// The window of the first-mode gait (s): V-bar, frequency and tail amplitude are compared over it.
    pub gait_window_s: [f64; 2],
    /// Largest relative difference of the gait's V-bar, frequency and tail amplitude.
    pub gait_tolerance: f64,
    /// The checks of the phase after the first mode's; `None` for runs that end with the first-mode phase.
    pub late: Option<LateCriteria>,
}

/// The criteria after the first-mode phase: when mode 2 takes over, and the gait at the end.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct LateCriteria {
    /// Length of the sliding window of [`SampledRun::mode_takeover_time`] (s).
    pub takeover_window_s: f64,
    /// Its step (s).
    pub takeover_step_s: f64,
    /// Largest difference of the takeover times (s).
    pub takeover_tolerance_s: f64,
    /// The final window: the last this long of each run (s).
    pub final_window_s: f64,
    /// Largest relative difference of V-bar, frequency and tail amplitude over the final window.
    pub final_tolerance: f64,
}

impl Default for AccuracyCriteria {
    fn default() -> Self {
        AccuracyCriteria {
            first_mode_end_s: 15.0,
            velocity_tolerance: 0.005,
            gait_window_s: [6.9, 12.0],
            gait_tolerance: 0.005,
            late: Some(LateCriteria {
                takeover_window_s: super::labels::TAKEOVER_WINDOW_S,
                takeover_step_s: super::labels::TAKEOVER_STEP_S,
                takeover_tolerance_s: 1.5,
                // The paper's 2^14 steps of 1.25 ms.
                final_window_s: 20.48,
                final_tolerance: 0.02,
            }),
        }
    }
}

/// One criterion: the two runs' values, their difference and whether it is within the allowed one.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Criterion {
    /// What is compared, with its window.
    pub name: String,
    /// Unit of `reference` and `candidate`.
    pub unit: &'static str,
    /// The reference run's value; `None` when it has none (no takeover).
    pub reference: Option<f64>,
    /// The candidate run's value (the run measured against the reference).
    pub candidate: Option<f64>,
    /// The measured difference, as `measure` says; `None` when either value is missing.
    pub difference: Option<f64>,
    /// How the difference is measured.
    pub measure: &'static str,
    /// Unit of `difference` and `allowed`: "" (a ratio) or "s".
    pub difference_unit: &'static str,
    /// The largest |difference| allowed (in `measure`'s terms).
    pub allowed: f64,
    /// |difference| <= allowed (or both values missing: neither run has the event).
    pub passed: bool,
}

impl Criterion {
    fn relative(name: String, unit: &'static str, reference: f64, candidate: f64, allowed: f64) -> Criterion {
        let difference = relative_difference(reference, candidate);
        Criterion {
            name,
            unit,
            reference: Some(reference),
            candidate: Some(candidate),
            difference: Some(difference),
            measure: "(candidate - reference) / |reference|",
            difference_unit: "",
            allowed,
            passed: difference.abs() <= allowed,
        }
    }
}

/// The three gait criteria (V-bar, frequency, tail amplitude) over `window` of each run.
fn gait_criteria(label: &str, reference: WindowSummary, candidate: WindowSummary, allowed: f64) -> [Criterion; 3] {
    [
        Criterion::relative(
            format!("V-bar over {label}"),
            "m/s",
            reference.mean_velocity,
            candidate.mean_velocity,
            allowed,
        ),
        Criterion::relative(
            format!("tail frequency over {label}"),
            "Hz",
            reference.frequency_hz,
            candidate.frequency_hz,
            allowed,
        ),
        Criterion::relative(
            format!("tail amplitude over {label}"),
            "m",
            reference.tail_amplitude_m,
            candidate.tail_amplitude_m,
            allowed,
        ),
    ]
}

/// Measures `criteria` of `candidate` against `reference` (sampled at the same times); `mode_split_hz` is
/// the frequency above which the tail's motion counts as mode 2 (Hz). The criteria in order: V_par over the
/// first-mode phase, the gait over its window (3), and with `criteria.late` the takeover time and the final
/// gait (3).
pub fn compare_runs(
    reference: &SampledRun,
    candidate: &SampledRun,
    criteria: &AccuracyCriteria,
    mode_split_hz: f64,
) -> Result<Vec<Criterion>, CompareError> {
    let mut out = Vec::new();
    let (start, end) = (reference.start_s, criteria.first_mode_end_s);
    let (deviation, largest_reference, largest_candidate) = velocity_deviation(reference, candidate, start, end)?;
    let relative = deviation / largest_reference;
    out.push(Criterion {
        name: format!("V_par(t) over {start}-{end} s (values: the largest |V_par|)"),
        unit: "m/s",
        reference: Some(largest_reference),
        candidate: Some(largest_candidate),
        difference: Some(relative),
        measure: "max |V_par candidate - V_par reference| / max |V_par reference|, at the same sample times",
        difference_unit: "",
        allowed: criteria.velocity_tolerance,
        passed: relative <= criteria.velocity_tolerance,
    });
    let [a, b] = criteria.gait_window_s;
    let summary = |run: &SampledRun| run.window(a, b).map(|r| run.summary(r));
    out.extend(gait_criteria(
        &format!("{a}-{b} s"),
        summary(reference)?,
        summary(candidate)?,
        criteria.gait_tolerance,
    ));
    let Some(late) = &criteria.late else {
        return Ok(out);
    };
    let samples = |seconds: f64| (seconds / reference.dt).round() as usize;
    let takeover = |run: &SampledRun| {
        run.mode_takeover_time(
            samples(late.takeover_window_s),
            samples(late.takeover_step_s),
            mode_split_hz,
        )
    };
    let (r, c) = (takeover(reference), takeover(candidate));
    let difference = r.zip(c).map(|(r, c)| c - r);
    out.push(Criterion {
        name: format!(
            "time mode 2 takes over (the centre of the first {} s window, windows every {} s, in which the tail's dominant frequency exceeds {mode_split_hz:.4} Hz)",
            late.takeover_window_s, late.takeover_step_s
        ),
        unit: "s",
        reference: r,
        candidate: c,
        difference,
        measure: "candidate - reference",
        difference_unit: "s",
        allowed: late.takeover_tolerance_s,
        passed: match difference {
            Some(d) => d.abs() <= late.takeover_tolerance_s,
            None => r.is_none() && c.is_none(),
        },
    });
    let last = |run: &SampledRun| {
        let end = run.end_s();
        run.window(end - late.final_window_s, end).map(|r| run.summary(r))
    };
    out.extend(gait_criteria(
        &format!("the last {} s", late.final_window_s),
        last(reference)?,
        last(candidate)?,
        late.final_tolerance,
    ));
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    /// `n` samples every `dt` from 0 of V_par = `v(t)` and tail = `y(t)`.
    fn sampled(n: usize, dt: f64, v: impl Fn(f64) -> f64, y: impl Fn(f64) -> f64) -> SampledRun {
        let t: Vec<f64> = (0..n).map(|i| i as f64 * dt).collect();
        let v: Vec<f64> = t.iter().map(|&t| v(t)).collect();
        let y: Vec<f64> = t.iter().map(|&t| y(t)).collect();
        SampledRun::from_columns(&t, &v, &y).unwrap()
    }

    #[test]
    fn a_window_holds_the_samples_after_its_start_up_to_its_end() {
        let run = sampled(1501, 0.01, |_| 0.0, |_| 0.0);
        // (6.9, 12]: 6.91 .. 12.00, 510 samples, whatever the rounding of the times.
        assert_eq!(run.window(6.9, 12.0).unwrap(), 691..1201);
        assert_eq!(run.window(6.9 + 1e-12, 12.0 - 1e-12).unwrap(), 691..1201);
        // The last 5.12 s: 512 samples ending with the last.
        assert_eq!(run.window(15.0 - 5.12, 15.0).unwrap(), 989..1501);
        // Beyond the run, or too short.
        assert!(run.window(10.0, 15.5).is_err());
        assert!(run.window(-1.0, 2.0).is_err());
        assert!(run.window(1.0, 1.02).is_err());
    }

    #[test]
    fn columns_must_be_even_and_of_equal_length() {
        let ok = SampledRun::from_columns(&[0.0, 0.5, 1.0], &[1.0; 3], &[0.0; 3]).unwrap();
        assert_eq!((ok.start_s, ok.dt, ok.end_s()), (0.0, 0.5, 1.0));
        assert!(matches!(
            SampledRun::from_columns(&[0.0, 0.5, 1.1], &[1.0; 3], &[0.0; 3]),
            Err(CompareError::Uneven { index: 2, .. })
        ));
        assert!(matches!(
            SampledRun::from_columns(&[0.0, 0.5, 1.0], &[1.0; 2], &[0.0; 3]),
            Err(CompareError::Columns { .. })
        ));
        assert!(matches!(
            SampledRun::from_columns(&[0.0, f64::NAN, 1.0], &[1.0; 3], &[0.0; 3]),
            Err(CompareError::Uneven { .. })
        ));
    }

    #[test]
    fn the_takeover_of_a_sine_that_switches_frequency_is_found_within_a_window_step() {
        // 1.1 Hz until the switch, then 3.2 Hz at the same amplitude: the Hann-weighted spectrum of a window
        // peaks at the second frequency once more than half its weight lies after the switch, i.e. once its
        // centre has passed the switch.
        let (dt, window, step) = (0.01, 256, 10);
        for switch in [7.0, 18.37, 21.05] {
            let y = |t: f64| {
                let f = if t < switch { 1.1 } else { 3.2 };
                0.03 * (2.0 * PI * f * (t - switch)).sin()
            };
            let run = sampled(3001, dt, |_| 0.0, y);
            let found = run.mode_takeover_time(window, step, 0.5 * (1.1 + 3.2)).unwrap();
            assert!(
                found >= switch - dt && found <= switch + step as f64 * dt + dt,
                "switch at {switch} s, found {found} s"
            );
        }
        // No switch: none.
        let run = sampled(3001, dt, |_| 0.0, |t| (2.0 * PI * 1.1 * t).sin());
        assert_eq!(run.mode_takeover_time(window, step, 2.15), None);
        // Shorter than a window: none.
        assert_eq!(
            sampled(100, dt, |_| 0.0, |_| 0.0).mode_takeover_time(window, step, 2.15),
            None
        );
    }

    #[test]
    fn the_measured_differences_are_the_imposed_ones() {
        // The reference: a speed ramp with a surge at twice the beat, a 1.1 Hz beat switching to 3.2 Hz at
        // 20 s. The other run: V_par higher by 0.3% of the reference's largest |V_par| over the first-mode
        // phase and by 1.5% at the end, beat 0.2% faster before and 1% after the switch, amplitude 0.4% and
        // 1.8% larger, switching 0.7 s later. Sampled finely, so that the sampled peaks of the tail are
        // close to its amplitude.
        let (dt, n) = (0.0025, 24001);
        let v_ref = |t: f64| 0.02 * t * (1.0 + 0.1 * (2.0 * PI * 2.2 * t).sin());
        let beat = |t: f64, switch: f64, f1: f64, f2: f64, a1: f64, a2: f64| {
            if t < switch {
                a1 * (2.0 * PI * f1 * t).sin()
            } else {
                a2 * (2.0 * PI * f2 * (t - switch)).sin()
            }
        };
        let reference = sampled(n, dt, v_ref, |t| beat(t, 20.0, 1.1, 3.2, 0.03, 0.02));
        let (_, largest, _) = velocity_deviation(&reference, &reference, 0.0, 15.0).unwrap();
        let v_other = |t: f64| {
            if t <= 15.0 {
                v_ref(t) + 0.003 * largest
            } else {
                v_ref(t) * 1.015
            }
        };
        let (f1, f2) = (1.1 * 1.002, 3.2 * 1.01);
        let other = sampled(n, dt, v_other, |t| beat(t, 20.7, f1, f2, 0.03 * 1.004, 0.02 * 1.018));
        let criteria = AccuracyCriteria::default();
        let c = compare_runs(&reference, &other, &criteria, 2.15).unwrap();
        assert_eq!(c.len(), 8);
        let d = |i: usize| c[i].difference.unwrap();
        assert!((d(0) - 0.003).abs() < 1e-12, "{:?}", c[0]);
        assert!(c[0].passed);
        // V-bar over 6.9-12 s: the constant offset over the window's mean.
        let mean = reference.summary(reference.window(6.9, 12.0).unwrap()).mean_velocity;
        assert!((d(1) - 0.003 * largest / mean).abs() < 1e-12, "{:?}", c[1]);
        assert!(
            !c[1].passed,
            "0.3% of the maximum is more than 0.5% of the window's mean"
        );
        // The frequencies are the window's dominant ones. Their interpolated FFT peaks are biased by about
        // 0.015 of a bin (0.23% at 1.1 Hz over 5.1 s), the bias changing with the frequency's place between
        // the bins: by 1.3e-4 and 2.9e-4 of the difference here, a tenth of the 0.5% and 2% tolerances.
        let window = reference.window(6.9, 12.0).unwrap();
        let peak = dominant_frequency(&reference.tail_lateral[window], dt);
        assert_eq!(c[2].reference, Some(peak));
        assert!((d(2) - 0.002).abs() < 5e-4, "{:?}", c[2]);
        // Half the range of the samples lies within a factor cos(pi f dt) of the amplitude.
        let sampling = |f: f64| 1.0 - (PI * f * dt).cos();
        assert!(
            (d(3) - 0.004).abs() < 1.004 * (sampling(1.1) + sampling(f1)),
            "{:?}",
            c[3]
        );
        // The takeover: 0.7 s later, each found within a window step (0.1 s) of its switch.
        assert!((d(4) - 0.7).abs() <= 0.1 + 2.0 * dt, "{:?}", c[4]);
        assert!(c[4].passed);
        assert!((d(5) - 0.015).abs() < 1e-12, "{:?}", c[5]);
        assert!((d(6) - 0.01).abs() < 5e-4, "{:?}", c[6]);
        assert!(
            (d(7) - 0.018).abs() < 1.018 * (sampling(3.2) + sampling(f2)),
            "{:?}",
            c[7]
        );
        assert!(c[5..].iter().all(|c| c.passed), "{c:?}");
        // A run against itself: all zero, all passed.
        let same = compare_runs(&reference, &reference, &criteria, 2.15).unwrap();
        assert!(same.iter().all(|c| c.passed && c.difference == Some(0.0)), "{same:?}");
        // A tolerance the difference exceeds fails the criterion.
        let strict = AccuracyCriteria {
            velocity_tolerance: 0.0029,
            ..criteria.clone()
        };
        assert!(!compare_runs(&reference, &other, &strict, 2.15).unwrap()[0].passed);
        // The first-mode phase alone: four criteria.
        let first = AccuracyCriteria { late: None, ..criteria };
        assert_eq!(compare_runs(&reference, &other, &first, 2.15).unwrap().len(), 4);
    }

    #[test]
    fn runs_sampled_differently_are_refused() {
        let a = sampled(2000, 0.01, |_| 1.0, |_| 0.0);
        let b = sampled(2000, 0.02, |_| 1.0, |_| 0.0);
        assert!(matches!(
            velocity_deviation(&a, &b, 0.0, 15.0),
            Err(CompareError::Sampling { .. })
        ));
        let c = AccuracyCriteria::default();
        // A run shorter than the gait window.
        let short = sampled(1000, 0.01, |_| 1.0, |_| 0.0);
        assert!(matches!(
            compare_runs(&short, &short, &c, 2.0),
            Err(CompareError::Window { .. })
        ));
    }
}
