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
}

impl StepProgress {
    /// Shared, for [`crate::run::RunOptions::progress`].
    pub fn shared() -> Arc<dyn RunProgress> {
        Arc::new(StepProgress {
            bar: terminal_bar("{bar:40} {pos}/{len} steps  {msg}  [{elapsed} < {eta}]"),
            last_line: Mutex::new(Instant::now()),
        })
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
                b.set_message(format!("t = {t:.2} s  V_par = {v_par:+.4} m/s"));
            }
        } else {
            let mut last = self.last_line.lock().unwrap_or_else(|e| e.into_inner());
            if last.elapsed().as_secs_f64() > 10.0 || step == total {
                *last = Instant::now();
                eprintln!("step {step}/{total}  t = {t:.3} s  V_par = {v_par:+.5} m/s");
            }
        }
    }

    fn finish(&self) {
        if let Some(b) = &self.bar {
            b.finish();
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
        if let Some(b) = &self.bar {
            b.finish();
        }
    }
}
