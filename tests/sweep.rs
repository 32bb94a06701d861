//! Sweeps: parallel results equal serial ones, an interrupted sweep resumes without rerunning finished
//! points, and shards are disjoint, cover the sweep and collect into the unsharded results.

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

const EXE: &str = env!("CARGO_BIN_EXE_swimfsi");

/// A small sweep: 6 points of a short travelling-wave run on a coarse body.
fn sweep_file(dir: &Path, duration: f64) -> PathBuf {
    let text = format!(
        r#"
[sweep]
[[sweep.parameter]]
key = "actuation.wave.frequency"
values = [0.8, 1.1, 1.6]
[[sweep.parameter]]
key = "structure.damping"
values = [0.005, 0.02]
[case]
structure.elements = 6
actuation.kind = "wave"
numerics.duration = {duration}
analysis.window_steps = 40
output.timeseries_every = 4
"#
    );
    let p = dir.join("sweep.toml");
    std::fs::create_dir_all(dir).unwrap();
    std::fs::write(&p, text).unwrap();
    p
}

fn scratch(name: &str) -> PathBuf {
    common::scratch::scratch_dir("sweep", name)
}

fn sweep(file: &Path, out: &Path, extra: &[&str]) {
    let status = Command::new(EXE)
        .arg("sweep")
        .arg(file)
        .arg("--out")
        .arg(out)
        .arg("--quiet")
        .args(extra)
        .status()
        .unwrap();
    assert!(status.success());
}

/// results.csv without the wall-time and CPU-time columns, the only figures that may differ between runs.
fn results(out: &Path) -> Vec<String> {
    let text = std::fs::read_to_string(out.join("results.csv")).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let column = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let (wall, cpu) = (column("wall_time_s"), column("cpu_time_s"));
    std::iter::once(header.join(","))
        .chain(lines.map(|l| {
            l.split(',')
                .enumerate()
                .filter(|(i, _)| *i != wall && *i != cpu)
                .map(|(_, v)| v)
                .collect::<Vec<_>>()
                .join(",")
        }))
        .collect()
}

fn timeseries(out: &Path) -> Vec<(String, Vec<u8>)> {
    let mut v: Vec<(String, Vec<u8>)> = std::fs::read_dir(out.join("points"))
        .unwrap()
        .map(|e| {
            let d = e.unwrap().path();
            (
                d.file_name().unwrap().to_string_lossy().into_owned(),
                std::fs::read(d.join("timeseries.csv")).unwrap(),
            )
        })
        .collect();
    v.sort();
    v
}

#[test]
fn parallel_results_are_bit_identical_to_serial_ones() {
    let dir = scratch("parallel");
    let file = sweep_file(&dir, 0.1);
    sweep(&file, &dir.join("serial"), &["--jobs", "1"]);
    sweep(&file, &dir.join("parallel"), &["--jobs", "2"]);
    assert_eq!(results(&dir.join("serial")), results(&dir.join("parallel")));
    assert_eq!(timeseries(&dir.join("serial")), timeseries(&dir.join("parallel")));
    assert_eq!(results(&dir.join("serial")).len(), 7, "header and 6 points");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn shards_cover_the_sweep_and_collect_into_the_unsharded_results() {
    let dir = scratch("shards");
    let file = sweep_file(&dir, 0.1);
    sweep(&file, &dir.join("whole"), &[]);
    for i in 1..=4 {
        sweep(&file, &dir.join("sharded"), &["--shard", &format!("{i}/4")]);
    }
    let status = Command::new(EXE)
        .args(["sweep", "--collect"])
        .arg(dir.join("sharded"))
        .status()
        .unwrap();
    assert!(status.success());
    assert_eq!(results(&dir.join("whole")), results(&dir.join("sharded")));
    let bad = Command::new(EXE)
        .arg("sweep")
        .arg(&file)
        .arg("--out")
        .arg(dir.join("x"))
        .args(["--shard", "5/4"])
        .output()
        .unwrap();
    assert!(!bad.status.success());
    assert!(String::from_utf8_lossy(&bad.stderr).contains("--shard 5/4"));
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A sweep killed with SIGKILL midway and started again runs only the missing points, and ends with the
/// results of an uninterrupted sweep.
#[test]
fn a_killed_sweep_resumes_without_rerunning_finished_points() {
    let dir = scratch("resume");
    let file = sweep_file(&dir, 1.0);
    let out = dir.join("killed");
    let mut child = Command::new(EXE)
        .arg("sweep")
        .arg(&file)
        .arg("--out")
        .arg(&out)
        .args(["--jobs", "1", "--quiet"])
        .spawn()
        .unwrap();
    let finished = |out: &Path| -> Vec<PathBuf> {
        let Ok(entries) = std::fs::read_dir(out.join("points")) else {
            return vec![];
        };
        entries
            .map(|e| e.unwrap().path().join("summary.json"))
            .filter(|p| p.exists())
            .collect()
    };
    let start = Instant::now();
    while finished(&out).len() < 2 {
        assert!(start.elapsed() < Duration::from_secs(300), "no point finished in time");
        assert!(
            child.try_wait().unwrap().is_none(),
            "the sweep ended before it could be killed"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    child.kill().unwrap();
    child.wait().unwrap();
    let done: Vec<(PathBuf, std::time::SystemTime, Vec<u8>)> = finished(&out)
        .into_iter()
        .map(|p| {
            (
                p.clone(),
                std::fs::metadata(&p).unwrap().modified().unwrap(),
                std::fs::read(&p).unwrap(),
            )
        })
        .collect();
    assert!(done.len() < 6, "all points finished before the kill");

    sweep(&file, &out, &[]);
    for (p, mtime, bytes) in &done {
        assert_eq!(
            std::fs::metadata(p).unwrap().modified().unwrap(),
            *mtime,
            "{} was run again",
            p.display()
        );
        assert_eq!(&std::fs::read(p).unwrap(), bytes);
    }
    sweep(&file, &dir.join("uninterrupted"), &[]);
    assert_eq!(results(&out), results(&dir.join("uninterrupted")));
    assert_eq!(timeseries(&out), timeseries(&dir.join("uninterrupted")));
    std::fs::remove_dir_all(&dir).unwrap();
}
