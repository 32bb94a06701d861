//! Progress on stderr for runs and sweeps: a bar on a terminal, plain periodic lines otherwise.

use crate::run::RunProgress;
use crate::sim::Observation;
use crate::sweep::{PointOutcome, SweepProgress};
use indicatif::{ProgressBar, ProgressStyle};
use std::io::IsTerminal;
use std::path::Path;
use std::sync::{Arc, Mutex};
use std::time::Instant;

/// A bar when stderr is a terminal, with `template` (its length is set when the work starts).
fn terminal_bar(template: &str) -> Option<ProgressBar> {
    std::io::stderr().is_terminal().then(|| {
        let b = ProgressBar::new(0);
        b.set_style(ProgressStyle::with_template(template).expect("valid template"));
        b
    })
}

/// The progress of a run's steps.
pub struct StepProgress {
    bar: Option<ProgressBar>,
    /// When the last plain line was printed (no terminal).
    last_line: Mutex<Instant>,
    /// When this segment's first step was reported, and its number.
    segment: Mutex<Option<(Instant, usize)>>,
}

impl StepProgress {
    /// Shared, for [`crate::run::RunOptions::progress`].
    pub fn shared() -> Arc<dyn RunProgress> {
        Arc::new(StepProgress {
            bar: terminal_bar("{bar:40} {pos}/{len} steps  {msg}  [{elapsed}]"),
            last_line: Mutex::new(Instant::now()),
            segment: Mutex::new(None),
        })
    }

    /// The time left (s) at `step` of `total`, from the mean rate of this segment's steps: indicatif's own
    /// ETA follows the last seconds' rate, which swung tenfold as the wake grew; the mean moves smoothly
    /// (it underestimates while the cost per step still grows with the wake).
    fn eta_s(&self, step: usize, total: usize) -> Option<f64> {
        let mut segment = self.segment.lock().unwrap_or_else(|e| e.into_inner());
        let (started, first) = *segment.get_or_insert((Instant::now(), step));
        let done = step.checked_sub(first).filter(|&d| d > 0)?;
        Some(started.elapsed().as_secs_f64() / done as f64 * total.saturating_sub(step) as f64)
    }
}

/// Seconds as `1h02m`, `3m05s` or `42s`.
fn duration_text(s: f64) -> String {
    let s = s.round() as u64;
    match s {
        0..60 => format!("{s}s"),
        60..3600 => format!("{}m{:02}s", s / 60, s % 60),
        _ => format!("{}h{:02}m", s / 3600, s / 60 % 60),
    }
}

impl RunProgress for StepProgress {
    fn resumed(&self, dir: &Path, step: usize, total: usize, checkpoint: &Path) {
        eprintln!(
            "resuming {} from step {step} of {total} ({})",
            dir.display(),
            checkpoint.display()
        );
    }

    fn step(&self, step: usize, total: usize, o: &Observation) {
        let (t, v_par) = (o.t, o.v_par);
        if let Some(b) = &self.bar {
            if step.is_multiple_of(64) || step == total {
                b.set_length(total as u64);
                b.set_position(step as u64);
                let eta = self
                    .eta_s(step, total)
                    .map_or(String::new(), |e| format!("  ~{} left", duration_text(e)));
                b.set_message(format!("t = {t:.2} s  V_par = {v_par:+.4} m/s{eta}"));
            }
        } else {
            // Every step, so the segment's start is its first step.
            let eta = self.eta_s(step, total);
            let mut last = self.last_line.lock().unwrap_or_else(|e| e.into_inner());
            if last.elapsed().as_secs_f64() > 10.0 || step == total {
                *last = Instant::now();
                let eta = eta.map_or(String::new(), |e| format!("  ~{} left", duration_text(e)));
                eprintln!("step {step}/{total}  t = {t:.3} s  V_par = {v_par:+.5} m/s{eta}");
            }
        }
    }

    fn finish(&self) {
        // Left where it stopped: an interrupted or failed run's bar does not jump to the end.
        if let Some(b) = &self.bar {
            b.abandon();
        }
    }
}

/// The progress of a sweep's points.
pub struct PointProgress {
    bar: Option<ProgressBar>,
    started: Instant,
}

impl PointProgress {
    /// Shared, for [`crate::sweep::SweepOptions::progress`].
    pub fn shared() -> Arc<dyn SweepProgress> {
        Arc::new(PointProgress {
            bar: terminal_bar("{bar:40} {pos}/{len} points  [{elapsed} < {eta}]"),
            started: Instant::now(),
        })
    }
}

impl SweepProgress for PointProgress {
    fn start(&self, points: usize, to_run: usize) {
        if let Some(b) = &self.bar {
            b.set_length(to_run as u64);
        }
        eprintln!("{points} points, {to_run} to run, {} already done", points - to_run);
    }

    fn point(&self, done: usize, to_run: usize, id: &str, outcome: &PointOutcome) {
        if let Some(b) = &self.bar {
            b.set_position(done as u64);
        } else {
            let eta = self.started.elapsed().as_secs_f64() / done as f64 * (to_run - done) as f64;
            eprintln!("point {done}/{to_run} ({id}): {outcome:?}, ETA {eta:.0} s");
        }
    }

    fn finish(&self) {
        // Left where it stopped: an interrupted or failed run's bar does not jump to the end.
        if let Some(b) = &self.bar {
            b.abandon();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::Duration;

    fn hidden(segment: Option<(Instant, usize)>) -> StepProgress {
        StepProgress {
            bar: Some(ProgressBar::hidden()),
            last_line: Mutex::new(Instant::now()),
            segment: Mutex::new(segment),
        }
    }

    /// Ctrl-C at step 128 of 48,000: the bar stays at 128 (indicatif's `finish` moved it to 48,000, as if the
    /// run had finished).
    #[test]
    fn an_interrupted_runs_bar_stays_where_it_stopped() {
        let p = hidden(None);
        p.step(128, 48_000, &Observation::default());
        p.finish();
        let b = p.bar.as_ref().unwrap();
        assert_eq!((b.position(), b.length()), (128, Some(48_000)));
    }

    /// The time left is the segment's mean time per step times the steps left: 10 s for the first 100 steps
    /// of 1,100 leave 100 s, whatever the last seconds' rate was.
    #[test]
    fn the_eta_is_the_segments_mean_rate() {
        let p = hidden(Some((Instant::now() - Duration::from_secs(10), 0)));
        let eta = p.eta_s(100, 1_100).unwrap();
        assert!((100.0..101.0).contains(&eta), "{eta}");
        // The first report of a segment starts it and has no rate yet.
        assert_eq!(hidden(None).eta_s(64, 1_100), None);
        assert_eq!(duration_text(3725.0), "1h02m");
        assert_eq!(duration_text(185.0), "3m05s");
        assert_eq!(duration_text(42.4), "42s");
    }
}
