//! The run's checkpoints: what one holds and when they are written ([`crate::checkpoint`] is the file format).

use super::record::{Recorder, RecorderState};
use super::{RunError, Tally};
use crate::Case;
use crate::checkpoint;
use crate::sim::{Simulation, SimulationState};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Checkpoints kept in `DIR/checkpoints`: the newest ones, so a damaged newest still leaves one to resume.
const CHECKPOINTS_KEPT: usize = 2;

/// What a checkpoint of a run holds ([`crate::checkpoint`]): the simulation's state and the recorder's.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunState {
    /// The simulation between two steps.
    pub simulation: SimulationState,
    /// Where the outputs stood.
    pub recorder: RecorderState,
}

/// Wall time (s) after which a run (or a resumed segment) writes its first checkpoint when
/// `output.checkpoint_interval` is longer: the later ones follow that interval.
pub const FIRST_CHECKPOINT_AFTER_S: f64 = 60.0;

/// Writes checkpoints on the case's schedule into `DIR/checkpoints`, keeping the newest few.
pub(super) struct Checkpointer {
    pub(super) dir: PathBuf,
    pub(super) every: usize,
    pub(super) interval: f64,
    pub(super) last: Instant,
    pub(super) case_hash: u64,
    /// Checkpoints written in this segment.
    pub(super) written: usize,
    /// The encoded file, its allocation reused between checkpoints.
    pub(super) buf: Vec<u8>,
}

impl Checkpointer {
    pub(super) fn new(case: &Case, out: &Path) -> Self {
        Checkpointer {
            dir: checkpoint::dir_of(out),
            every: case.output.checkpoint_every,
            interval: case.output.checkpoint_interval,
            last: Instant::now(),
            case_hash: checkpoint::case_hash(case),
            written: 0,
            buf: Vec::new(),
        }
    }

    pub(super) fn due(&self, step: usize) -> bool {
        // The first checkpoint of a segment comes early: a run killed in its first minutes loses at most
        // one of them. Only the clock changes; what a checkpoint holds does not.
        let interval = match self.written {
            0 => self.interval.min(FIRST_CHECKPOINT_AFTER_S),
            _ => self.interval,
        };
        (self.every > 0 && step.is_multiple_of(self.every))
            || (interval > 0.0 && self.last.elapsed().as_secs_f64() >= interval)
    }

    /// Syncs the time series, then writes the state atomically: a checkpoint on disk never points past the
    /// durable end of the series.
    pub(super) fn write(&mut self, sim: &Simulation, rec: &mut Recorder, tally: &Tally) -> Result<PathBuf, RunError> {
        rec.csv.sync()?;
        let state = RunState {
            simulation: sim.state(),
            recorder: RecorderState::of(rec, tally),
        };
        let path = self.dir.join(checkpoint::file_name(sim.steps()));
        checkpoint::write(&path, &state, self.case_hash, sim.steps() as u64, &mut self.buf)?;
        for (_, old) in checkpoint::list(&self.dir).into_iter().skip(CHECKPOINTS_KEPT) {
            let _ = std::fs::remove_file(old);
        }
        self.last = Instant::now();
        self.written += 1;
        Ok(path)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::Duration;

    /// The default case's clock of 600 s writes its first checkpoint after a minute, the next ones after
    /// 600 s again (so that a run killed after 9 minutes does not lose everything).
    #[test]
    fn the_first_checkpoint_comes_after_a_minute() {
        let case = Case::default();
        assert_eq!(case.output.checkpoint_interval, 600.0);
        let mut c = Checkpointer::new(&case, Path::new("unused"));
        let ago = |s: f64| Instant::now() - Duration::from_secs_f64(s);
        c.last = ago(FIRST_CHECKPOINT_AFTER_S - 5.0);
        assert!(!c.due(1));
        c.last = ago(FIRST_CHECKPOINT_AFTER_S + 1.0);
        assert!(c.due(1));
        c.written = 1;
        assert!(!c.due(1));
        c.last = ago(601.0);
        assert!(c.due(1));
    }
}
