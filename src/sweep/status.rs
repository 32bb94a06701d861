//! Where a sweep directory stands (`swimfsi status DIR`): which points have finished, failed, started (and
//! how far their checkpoints reach) or not started, the CPU time the finished ones took, and what the rest
//! would take at their mean. Reads the directory only, so it can watch a sweep that is running.

use super::runner::{Listed, listed_points};
use crate::io::OutputError;
use std::path::Path;

/// Where one point stands.
#[derive(Debug, Clone, PartialEq)]
pub enum PointState {
    /// Finished: its summary, with the CPU time of its run (s, all segments).
    Finished { cpu_time_s: f64 },
    /// Failed: its error.txt (a sweep retries it only when told to).
    Failed,
    /// Started and not finished (running now, or stopped): the step of its newest checkpoint (None before
    /// the first) out of the most its case runs (None if its case.toml does not say).
    Started {
        checkpoint_step: Option<usize>,
        total_steps: Option<usize>,
    },
    /// Not started: no directory of its own yet.
    NotStarted,
}

/// Where a sweep directory stands.
#[derive(Debug, Clone, PartialEq)]
pub struct SweepStatus {
    /// Each listed point: (index, id, state), by index.
    pub points: Vec<(u64, String, PointState)>,
    /// Point directories that are not the sweep's (another sweep run into the same directory).
    pub foreign: usize,
    /// Whether the directory lists its points (`sweep.json`); one from before it knows only the points that
    /// have a directory.
    pub listed: bool,
}

impl SweepStatus {
    /// The status of the sweep in `dir` (a directory that is not a sweep's is refused, saying what it is).
    pub fn of(dir: &Path) -> Result<SweepStatus, OutputError> {
        let Listed { points, foreign, .. } = listed_points(dir)?;
        let points = points
            .into_iter()
            .map(|(index, id, _)| {
                let d = dir.join("points").join(&id);
                let state = point_state(&d);
                (index, id, state)
            })
            .collect();
        Ok(SweepStatus {
            points,
            foreign,
            listed: dir.join("sweep.json").is_file(),
        })
    }

    /// Points in each state: (finished, failed, started, not started).
    pub fn counts(&self) -> (usize, usize, usize, usize) {
        let mut c = (0, 0, 0, 0);
        for (_, _, s) in &self.points {
            match s {
                PointState::Finished { .. } => c.0 += 1,
                PointState::Failed => c.1 += 1,
                PointState::Started { .. } => c.2 += 1,
                PointState::NotStarted => c.3 += 1,
            }
        }
        c
    }

    /// Total CPU time of the finished points (s).
    pub fn finished_cpu_s(&self) -> f64 {
        self.points
            .iter()
            .map(|(_, _, s)| match s {
                PointState::Finished { cpu_time_s } => *cpu_time_s,
                _ => 0.0,
            })
            .sum()
    }

    /// The report `swimfsi status` prints: the counts, how far the started points' checkpoints reach, the
    /// finished points' CPU time and, at their mean, what the unfinished ones would take on `cores` cores.
    pub fn report(&self, dir: &Path, cores: usize) -> String {
        let (finished, failed, started, not_started) = self.counts();
        let mut text = format!(
            "{}: a sweep of {} points: {finished} finished, {failed} failed, {started} started, {not_started} not started\n",
            dir.display(),
            self.points.len()
        );
        for (index, id, s) in &self.points {
            if let PointState::Started {
                checkpoint_step,
                total_steps,
            } = s
            {
                let reach = match (checkpoint_step, total_steps) {
                    (Some(step), Some(total)) => format!(
                        "checkpoint at step {step} of at most {total} ({:.0}%)",
                        100.0 * *step as f64 / (*total).max(1) as f64
                    ),
                    (Some(step), None) => format!("checkpoint at step {step}"),
                    (None, _) => "no checkpoint yet".to_string(),
                };
                text.push_str(&format!("  started: point {index} ({id}): {reach}\n"));
            }
        }
        if failed > 0 {
            text.push_str("  failed points have their message in points/<id>/error.txt; a sweep with --retry-failed runs them again\n");
        }
        let cpu = self.finished_cpu_s();
        if !self.listed {
            text.push_str(
                "  (no sweep.json: a sweep from before it, of which only the points with a directory are known)\n",
            );
        }
        let left = self.points.len() - finished - failed;
        if finished > 0 && left == 0 {
            text.push_str(&format!(
                "CPU time of the finished points: {cpu:.0} s; {}\n",
                if self.listed {
                    "none left to run"
                } else {
                    "every known point has finished"
                }
            ));
        } else if finished > 0 {
            let mean = cpu / finished as f64;
            text.push_str(&format!(
                "CPU time of the finished points: {cpu:.0} s, {mean:.0} s a point; the {left} unfinished: about {:.1} CPU h at that mean, {:.1} h of wall time {cores} at a time\n",
                left as f64 * mean / 3600.0,
                left as f64 * mean / 3600.0 / cores.max(1) as f64
            ));
        }
        if self.foreign > 0 {
            text.push_str(&format!(
                "{} point directories are another sweep's (left out of results.csv)\n",
                self.foreign
            ));
        }
        text
    }
}

impl PointState {
    /// Where the run whose directory is `d` stands (a sweep's point, or any run directory).
    pub fn of(d: &Path) -> PointState {
        point_state(d)
    }
}

/// Where the point whose directory is `d` stands.
fn point_state(d: &Path) -> PointState {
    if let Some(cpu_time_s) = std::fs::read_to_string(d.join("summary.json"))
        .ok()
        .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
        .map(|s| s["cpu_time_s"].as_f64().unwrap_or(f64::NAN))
    {
        return PointState::Finished { cpu_time_s };
    }
    if d.join("error.txt").is_file() {
        return PointState::Failed;
    }
    // The case as the run wrote it, read for its length alone (no validation: any readable case counts).
    let Ok(text) = std::fs::read_to_string(d.join("case.toml")) else {
        // point.json only: written as the point was taken, before its run wrote its case.
        return PointState::NotStarted;
    };
    let numerics = text
        .parse::<toml::Table>()
        .ok()
        .and_then(|t| t.get("numerics").cloned());
    let number = |key: &str| {
        numerics
            .as_ref()
            .and_then(|n| n.get(key))
            .and_then(toml::Value::as_float)
    };
    PointState::Started {
        checkpoint_step: crate::checkpoint::list(&crate::checkpoint::dir_of(d))
            .first()
            .map(|c| c.0),
        total_steps: match (number("duration"), number("dt")) {
            (Some(duration), Some(dt)) if dt > 0.0 => Some((duration / dt).round() as usize),
            _ => None,
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_state_is_read_from_its_files() {
        let dir = std::env::temp_dir().join(format!("swimfsi-status-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let point = |id: &str| {
            let d = dir.join("points").join(id);
            std::fs::create_dir_all(&d).unwrap();
            d
        };
        std::fs::write(point("a").join("summary.json"), r#"{"cpu_time_s": 2400.0}"#).unwrap();
        std::fs::write(point("b").join("error.txt"), "diverged").unwrap();
        let mut case = crate::Case::default();
        case.numerics.duration = 2.0;
        let c = point("c");
        std::fs::write(c.join("case.toml"), case.to_toml_string()).unwrap();
        std::fs::create_dir_all(c.join("checkpoints")).unwrap();
        for step in [400, 800] {
            std::fs::write(c.join("checkpoints").join(crate::checkpoint::file_name(step)), b"").unwrap();
        }
        std::fs::write(point("d").join("case.toml"), case.to_toml_string()).unwrap();
        let list: Vec<serde_json::Value> = ["a", "b", "c", "d", "e"]
            .iter()
            .enumerate()
            .map(|(i, id)| serde_json::json!({"index": i, "id": id, "values": [i as f64]}))
            .collect();
        std::fs::write(
            dir.join("sweep.json"),
            serde_json::json!({"keys": ["structure.damping"], "points": list}).to_string(),
        )
        .unwrap();
        let status = SweepStatus::of(&dir).unwrap();
        let states: Vec<&PointState> = status.points.iter().map(|p| &p.2).collect();
        assert_eq!(
            states,
            [
                &PointState::Finished { cpu_time_s: 2400.0 },
                &PointState::Failed,
                &PointState::Started {
                    checkpoint_step: Some(800),
                    total_steps: Some(1600)
                },
                &PointState::Started {
                    checkpoint_step: None,
                    total_steps: Some(1600)
                },
                &PointState::NotStarted,
            ]
        );
        assert_eq!(status.counts(), (1, 1, 2, 1));
        let report = status.report(&dir, 2);
        assert!(
            report.contains("a sweep of 5 points: 1 finished, 1 failed, 2 started, 1 not started"),
            "{report}"
        );
        assert!(
            report.contains("point 2 (c): checkpoint at step 800 of at most 1600 (50%)"),
            "{report}"
        );
        assert!(report.contains("point 3 (d): no checkpoint yet"), "{report}");
        // The three unfinished and not failed points at the finished one's 2,400 s.
        assert!(
            report.contains("the 3 unfinished: about 2.0 CPU h at that mean, 1.0 h of wall time 2 at a time"),
            "{report}"
        );
        assert!(SweepStatus::of(&dir.join("points").join("a")).is_err());
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
