//! Nothing lost, nothing misleading: the output-directory contract (a marker naming the command
//! and the case; another command's or another case's directory refused without `--force`; `--force` clearing
//! what swimfsi wrote and only that; a user's input never overwritten), sweeps that cannot mix (duplicates
//! after snapping run once, another sweep's points left out of `results.csv`, a failed point a non-zero
//! exit), and point ids that do not change.
//!
//! Each test reproduces a failure of the released binary of commit 0bf8d3f. The binary-level tests run
//! `$SWIMFSI_EXE` when it is set, so that they can be shown to fail on an older binary:
//! `SWIMFSI_EXE=/path/to/old/swimfsi cargo test --release --test noloss`.

mod common;

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn exe() -> PathBuf {
    std::env::var_os("SWIMFSI_EXE").map_or_else(|| PathBuf::from(env!("CARGO_BIN_EXE_swimfsi")), PathBuf::from)
}

fn scratch(name: &str) -> PathBuf {
    common::scratch::scratch_dir("noloss", name)
}

/// Runs swimfsi with `args` in `dir`.
fn swimfsi(dir: &Path, args: &[&str]) -> Output {
    Command::new(exe()).current_dir(dir).args(args).output().unwrap()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// A short travelling-wave run on a coarse body: 80 steps, a 40-step window.
const SHORT_RUN: &str = "# my commented case\n[structure]\nelements = 6\n[actuation]\nkind = \"wave\"\n\
                         [numerics]\nduration = 0.1\n[analysis]\nwindow_steps = 40\n";

/// The rigid plate of `swimfsi fluid`, 20 steps.
const PLATE: &str = "[fluid]\nstream_velocity = [1.0, 0.0]\n[plate]\nmotion = \"heave\"\npanels = 10\n\
                     amplitude = 0.01\nfrequency = 1.0\ndt = 0.01\nsteps = 20\n";

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

#[test]
fn fluid_refuses_a_swimmer_run_directory() {
    let d = scratch("fluid-into-run");
    write(&d, "case.toml", SHORT_RUN);
    write(&d, "plate.toml", PLATE);
    let o = swimfsi(&d, &["run", "case.toml", "--out", "r", "--quiet"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let series = std::fs::read(d.join("r/timeseries.csv")).unwrap();
    let o = swimfsi(&d, &["fluid", "plate.toml", "--out", "r"]);
    assert!(!o.status.success(), "fluid wrote into a run directory");
    assert!(stderr(&o).contains("swimfsi run"), "{}", stderr(&o));
    assert_eq!(std::fs::read(d.join("r/timeseries.csv")).unwrap(), series);
    // With --force the run's files go, the swimmer's case.toml with them (plot no longer mistakes the
    // directory for a run), and the user's files stay.
    write(&d.join("r"), "notes.txt", "mine");
    let o = swimfsi(&d, &["fluid", "plate.toml", "--out", "r", "--force"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(!d.join("r/case.toml").exists());
    assert!(d.join("r/notes.txt").exists());
    assert!(stdout(&o).contains("N/m"), "{}", stdout(&o));
    let o = swimfsi(&d, &["plot", "r"]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("output of `swimfsi fluid`"), "{}", stderr(&o));
}

#[test]
fn run_never_overwrites_its_input_case_file() {
    let d = scratch("input-case");
    write(&d, "case.toml", SHORT_RUN);
    for force in [false, true] {
        let mut args = vec!["run", "case.toml", "--out", ".", "--quiet"];
        if force {
            args.push("--force");
        }
        let o = swimfsi(&d, &args);
        assert!(!o.status.success(), "force = {force}: the run wrote over its input");
        assert!(stderr(&o).contains("your case file"), "{}", stderr(&o));
        assert_eq!(std::fs::read_to_string(d.join("case.toml")).unwrap(), SHORT_RUN);
    }
}

#[test]
fn force_clears_a_previous_runs_plots() {
    let d = scratch("force-plots");
    write(&d, "case.toml", SHORT_RUN);
    assert!(
        swimfsi(&d, &["run", "case.toml", "--out", "r", "--quiet"])
            .status
            .success()
    );
    std::fs::create_dir_all(d.join("r/plots")).unwrap();
    write(&d.join("r/plots"), "velocity.png", "old picture");
    let o = swimfsi(&d, &["run", "case.toml", "--out", "r", "--quiet", "--force"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        !d.join("r/plots").exists(),
        "an old plots/ folder stayed beside the new results"
    );
}

#[test]
fn out_on_a_regular_file_says_so() {
    let d = scratch("out-file");
    write(&d, "case.toml", SHORT_RUN);
    write(&d, "afile", "x");
    let o = swimfsi(&d, &["run", "case.toml", "--out", "afile", "--quiet"]);
    assert!(!o.status.success());
    assert!(
        stderr(&o).contains("--out afile: is a file, not a directory"),
        "{}",
        stderr(&o)
    );
}

/// A sweep of the short run over `key` with `values`.
fn sweep_text(key: &str, values: &str, extra: &str) -> String {
    format!(
        "[sweep]\n[[sweep.parameter]]\nkey = \"{key}\"\nvalues = {values}\n[case]\nstructure.elements = 6\n\
         numerics.duration = 0.1\nanalysis.window_steps = 40\n{extra}"
    )
}

fn results_rows(out: &Path) -> Vec<String> {
    let text = std::fs::read_to_string(out.join("results.csv")).unwrap();
    text.lines().skip(1).map(str::to_string).collect()
}

#[test]
fn a_reused_sweep_directory_lists_only_the_current_sweeps_points() {
    let d = scratch("reused-sweep");
    let wave = "actuation.kind = \"wave\"\n";
    write(
        &d,
        "a.toml",
        &sweep_text("actuation.wave.frequency", "[0.8, 1.1]", wave),
    );
    write(
        &d,
        "b.toml",
        &sweep_text("actuation.wave.frequency", "[1.1, 1.6, 2.0]", wave),
    );
    assert!(
        swimfsi(&d, &["sweep", "a.toml", "--out", "s", "--quiet"])
            .status
            .success()
    );
    let o = swimfsi(&d, &["sweep", "b.toml", "--out", "s", "--quiet"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let rows = results_rows(&d.join("s"));
    assert_eq!(rows.len(), 3, "{rows:?}");
    let indices: Vec<&str> = rows.iter().map(|r| r.split(',').next().unwrap()).collect();
    assert_eq!(indices, ["0", "1", "2"]);
    assert!(stderr(&o).contains("1 point directories"), "{}", stderr(&o));
    // The shared point (1.1 Hz) was not run again.
    assert!(stdout(&o).contains("2 run now"), "{}", stdout(&o));
}

/// A directory without the marker that holds the user's own `results.csv` and `sweep.json` (and no sweep's
/// `points/`) is refused, and both files are left byte for byte.
#[test]
fn a_sweep_refuses_a_markerless_directory_of_the_users_files() {
    let d = scratch("markerless-sweep");
    write(&d, "s.toml", &sweep_text("structure.damping", "[0.01]", ""));
    let out = d.join("mine");
    std::fs::create_dir_all(&out).unwrap();
    let (results, sweep) = ("my,own\n1,2\n", "{\"mine\": true}");
    write(&out, "results.csv", results);
    write(&out, "sweep.json", sweep);
    let o = swimfsi(&d, &["sweep", "s.toml", "--out", "mine", "--quiet"]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("did not write"), "{}", stderr(&o));
    assert_eq!(std::fs::read_to_string(out.join("results.csv")).unwrap(), results);
    assert_eq!(std::fs::read_to_string(out.join("sweep.json")).unwrap(), sweep);
    assert!(!out.join("points").exists() && !out.join("swimfsi.json").exists());
}

/// `--jobs` beyond the machine's cores runs as many as it has, and says so; the pool has no more threads
/// than points (a two-point sweep at --jobs 10000 created thousands of threads before any point ran).
#[test]
fn a_sweep_s_jobs_are_bounded_by_the_cores_and_said() {
    let d = scratch("jobs");
    write(&d, "s.toml", &sweep_text("structure.damping", "[0.01, 0.02]", ""));
    let o = swimfsi(&d, &["sweep", "s.toml", "--out", "s", "--jobs", "10000", "--quiet"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    assert!(
        stderr(&o).contains(&format!("note: --jobs 10000: this machine runs {cores} at once")),
        "{}",
        stderr(&o)
    );
    assert_eq!(results_rows(&d.join("s")).len(), 2);
}

#[test]
fn duplicate_and_snapped_sweep_values_run_once_with_one_row() {
    let d = scratch("duplicates");
    // 0.4995 and 0.499 T1 snap to the same whole number of steps (373); 0.6 twice is a plain duplicate.
    write(
        &d,
        "s.toml",
        &sweep_text("actuation.feedback.delay_over_t1", "[0.4995, 0.499, 0.6, 0.6]", ""),
    );
    let o = swimfsi(&d, &["sweep", "s.toml", "--out", "s", "--quiet", "--jobs", "2"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let rows = results_rows(&d.join("s"));
    assert_eq!(rows.len(), 2, "{rows:?}");
    assert!(rows.iter().all(|r| r.contains(",finished,")), "{rows:?}");
    let e = stderr(&o);
    assert!(
        e.contains("point 1 is point 0") && e.contains("point 3 is point 2"),
        "{e}"
    );
}

#[test]
fn a_sweep_with_a_failed_point_exits_non_zero_and_a_retry_counts_what_it_reran() {
    let d = scratch("failed-point");
    // A stretch limit of 1e-15 stops the run at its first step.
    let wave = "actuation.kind = \"wave\"\n";
    write(&d, "s.toml", &sweep_text("health.max_stretch", "[0.5, 1e-15]", wave));
    let o = swimfsi(&d, &["sweep", "s.toml", "--out", "s", "--quiet"]);
    assert!(!o.status.success(), "a sweep with a failed point exited 0");
    assert!(stderr(&o).contains("1 of the 2 points failed"), "{}", stderr(&o));
    let o = swimfsi(&d, &["sweep", "s.toml", "--out", "s", "--quiet", "--retry-failed"]);
    assert!(!o.status.success());
    assert!(
        stdout(&o).contains("1 run now (0 finished, 1 failed)"),
        "{}",
        stdout(&o)
    );
}

#[test]
fn sweep_messages_name_the_real_problem() {
    let d = scratch("sweep-messages");
    let wave = "actuation.kind = \"wave\"\n";
    write(
        &d,
        "s.toml",
        &sweep_text("actuation.wave.frequency", "[0.8, 1.1, 1.6, 2.0]", wave),
    );
    let o = swimfsi(&d, &["sweep", "s.toml", "--out", "s", "--quiet", "--shard", "5/5"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains("no point falls in this shard"), "{}", stderr(&o));
    write(&d, "case.toml", SHORT_RUN);
    assert!(
        swimfsi(&d, &["run", "case.toml", "--out", "r", "--quiet"])
            .status
            .success()
    );
    let o = swimfsi(&d, &["sweep", "--collect", "r"]);
    assert!(
        stderr(&o).contains("not a sweep directory (it holds a run's results)"),
        "{}",
        stderr(&o)
    );
    let o = swimfsi(&d, &["sweep", "s.toml", "--out", "r", "--quiet"]);
    assert!(!o.status.success());
    assert!(
        stderr(&o).contains("holds the output of `swimfsi run`"),
        "{}",
        stderr(&o)
    );
}

#[test]
fn concurrent_atomic_writes_of_one_file_all_succeed() {
    let d = scratch("atomic-threads");
    let path = d.join("point.json");
    std::thread::scope(|s| {
        for t in 0..8 {
            let path = &path;
            s.spawn(move || {
                for k in 0..50 {
                    swimfsi::io::write_atomic(path, format!("{t} {k}").as_bytes()).unwrap();
                }
            });
        }
    });
    assert_eq!(std::fs::read_dir(&d).unwrap().count(), 1, "a temporary file was left");
}

/// The default case's sweep point id (a one-point sweep of `structure.damping = [0.005]`, the default value,
/// makes `points/dacdf21d6163345c`). A sweep finds its finished points again by these ids, so a change of the
/// effective case's TOML, such as a new key serialised at its default, fails here. A changed default (such
/// as `wake.coarsen_distance`, 0.01 here) makes new cases and so new ids: a sweep run under one default is
/// not resumed with the points of another.
#[test]
fn the_default_cases_point_id_is_the_recorded_one() {
    assert_eq!(swimfsi::sweep::point_id(&swimfsi::Case::default()), "dacdf21d6163345c");
}

/// Point 0 of the full Fig. 6a preset (300 s at most, 0.5% tolerance: the terminal states), as its sweep
/// names the directory. A change of the preset's case makes new points, as a new default does.
#[test]
fn the_fig6a_presets_first_point_id_is_the_recorded_one() {
    let text = include_str!("../src/reproduce/presets/fig6a.toml");
    let sweep = swimfsi::sweep::Sweep::from_toml_str(text, "fig6a", None).unwrap();
    assert_eq!(sweep.points[0].id, "4f1022e63b590d55");
}

/// Point 2 of the full Fig. 5 preset (1.0 Hz, eta = 0.005 s, 240 s at most), as `results/fig5` names its
/// directory: `results/duration/f5_1.0Hz_eta005`, run from the 60 s point's case with the duration changed,
/// is that point.
#[test]
fn the_fig5_presets_first_peak_point_id_is_the_recorded_one() {
    let text = include_str!("../src/reproduce/presets/fig5.toml");
    let sweep = swimfsi::sweep::Sweep::from_toml_str(text, "fig5", None).unwrap();
    assert_eq!(sweep.points[2].values, [1.0, 0.005]);
    assert_eq!(sweep.points[2].id, "c02405d7eeb1067e");
}

/// A sweep with duplicate and snapped values killed (SIGKILL) part way, twice (each time once one more
/// point has finished, while others still run), then run to the end: results.csv has exactly one row per
/// resolved point, each finished, and the last run reran none of the points finished before.
#[test]
fn a_killed_sweep_with_duplicates_ends_with_one_row_per_resolved_point() {
    let d = scratch("kill-duplicates");
    let values = "[0.4995, 0.499, 0.6, 0.6, 0.7, 0.4995, 0.8, 0.9, 0.9]";
    let text = sweep_text("actuation.feedback.delay_over_t1", values, "")
        .replace("numerics.duration = 0.1\n", "numerics.duration = 1.0\n");
    write(&d, "s.toml", &text);
    let resolved = swimfsi::sweep::Sweep::from_file(&d.join("s.toml"))
        .unwrap()
        .distinct()
        .len();
    assert_eq!(resolved, 5);
    let finished = || -> usize {
        std::fs::read_dir(d.join("s/points"))
            .into_iter()
            .flatten()
            .flatten()
            .filter(|e| e.path().join("summary.json").exists())
            .count()
    };
    for kill_after in [1, 2] {
        let mut child = Command::new(exe())
            .current_dir(&d)
            .args(["sweep", "s.toml", "--out", "s", "--quiet", "--jobs", "2"])
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::null())
            .spawn()
            .unwrap();
        while finished() < kill_after && child.try_wait().unwrap().is_none() {
            std::thread::sleep(std::time::Duration::from_millis(2));
        }
        assert!(
            child.try_wait().unwrap().is_none(),
            "the sweep ended before it was killed"
        );
        child.kill().unwrap();
        child.wait().unwrap();
    }
    let done_before = finished();
    assert!(
        (2..resolved).contains(&done_before),
        "{done_before} points finished before the last run"
    );
    let o = swimfsi(&d, &["sweep", "s.toml", "--out", "s", "--quiet", "--jobs", "2"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        stdout(&o).contains(&format!("{done_before} done before")),
        "{}",
        stdout(&o)
    );
    let rows = results_rows(&d.join("s"));
    assert_eq!(rows.len(), resolved, "{rows:?}");
    let ids: std::collections::HashSet<&str> = rows.iter().map(|r| r.split(',').nth(1).unwrap()).collect();
    assert_eq!(ids.len(), resolved);
    assert!(rows.iter().all(|r| r.contains(",finished,")), "{rows:?}");
}

#[test]
fn messages_name_the_key_and_a_readable_value() {
    let d = scratch("messages");
    let check = |text: &str| {
        let p = write(&d, "m.toml", text);
        let o = swimfsi(&d, &["check", p.to_str().unwrap()]);
        assert!(!o.status.success(), "{text} was accepted");
        stderr(&o)
    };
    let e = check("[numerics]\ndt = inf\n");
    assert!(e.contains("numerics.dt = inf: must be a finite number > 0"), "{e}");
    assert!(!e.contains("NaN"), "{e}");
    let e = check("[numerics]\ndt = 1e-300\n");
    assert!(e.contains("numerics.dt = 1e-300"), "{e}");
    assert!(!e.contains("dt = 0 "), "{e}");
    let e = check("[numerics]\nduration = 1e300\n");
    assert!(e.contains("numerics.duration = 1e300"), "{e}");
    let e = check("[numerics]\nduration = 2.0006\n[analysis]\nwindow_steps = 64\n");
    assert!(
        e.contains("numerics.duration = 2.0006: must be a whole number of time steps"),
        "{e}"
    );
    let o = swimfsi(&d, &["check", "missing.toml"]);
    let e = stderr(&o);
    assert_eq!(e.matches("os error 2").count(), 1, "{e}");
    write(
        &d,
        "nobase.toml",
        "[sweep]\nbase = \"gone.toml\"\n[[sweep.parameter]]\nkey = \"structure.damping\"\nvalues = [0.01]\n",
    );
    let e = stderr(&swimfsi(&d, &["sweep", "nobase.toml", "--out", "x"]));
    assert!(
        e.contains("sweep.base = \"gone.toml\": cannot read the base case"),
        "{e}"
    );
    write(&d, "noparam.toml", "[case]\nnumerics.duration = 1.0\n");
    let e = stderr(&swimfsi(&d, &["sweep", "noparam.toml", "--out", "x"]));
    assert!(e.contains("no [sweep] table"), "{e}");
    // A huge file is refused by its size, before it is read.
    let big = d.join("big.toml");
    let f = std::fs::File::create(&big).unwrap();
    f.set_len(50 << 20).unwrap();
    let started = std::time::Instant::now();
    let e = stderr(&swimfsi(&d, &["check", "big.toml"]));
    assert!(e.contains("more than the 4194304 (4 MiB) a case file may have"), "{e}");
    assert!(started.elapsed().as_secs_f64() < 2.0);
    // An endless stream (no size to check first) is read up to the limit only, then refused.
    for stream in ["/dev/zero", "/dev/urandom"] {
        let o = swimfsi(&d, &["check", stream]);
        assert!(!o.status.success());
        let e = stderr(&o);
        assert!(
            e.contains("more than the 4194304 bytes (4 MiB) a case file may have"),
            "{stream}: {e}"
        );
    }
}

#[test]
fn an_under_resolved_dt_is_refused_unless_allowed_and_then_marked() {
    let d = scratch("under-resolved");
    // The default swimmer at dt = 0.05 s: 3 steps per period of its third mode (6.8 Hz).
    let text = "[structure]\nelements = 6\n[numerics]\ndt = 0.05\nduration = 1.0\n[actuation.feedback]\ndelay = 0.6\n\
                [analysis]\nwindow_steps = 20\n";
    write(&d, "c.toml", text);
    let o = swimfsi(&d, &["run", "c.toml", "--out", "r", "--quiet"]);
    assert!(!o.status.success(), "an under-resolved dt ran");
    assert!(stderr(&o).contains("numerics.dt = 0.05 s:"), "{}", stderr(&o));
    assert!(!d.join("r/timeseries.csv.partial").exists() && !d.join("r/timeseries.csv").exists());
    let allowed = text.replace("duration = 1.0\n", "duration = 1.0\nallow_under_resolved = true\n");
    write(&d, "c.toml", &allowed);
    let o = swimfsi(&d, &["run", "c.toml", "--out", "r", "--quiet"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains("WARNING"), "{}", stderr(&o));
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("r/summary.json")).unwrap()).unwrap();
    let warnings = summary["warnings"].as_array().unwrap();
    assert!(
        warnings
            .iter()
            .any(|w| w.as_str().unwrap().contains("numerics.dt = 0.05 s")),
        "{warnings:?}"
    );
}

#[test]
fn a_window_too_short_to_judge_is_not_quasi_steady() {
    let d = scratch("short-window");
    write(&d, "case.toml", SHORT_RUN);
    let o = swimfsi(&d, &["run", "case.toml", "--out", "r", "--quiet"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("r/summary.json")).unwrap()).unwrap();
    assert_eq!(
        summary["quasi_steady"], false,
        "a 40-step window was judged quasi-steady"
    );
    assert!(summary["window_periods"].as_f64().unwrap() < 4.0);
    assert!(summary["warnings"][0].as_str().unwrap().contains("fewer than 4"));
}

#[test]
fn resume_without_a_checkpoint_says_how_to_start_again() {
    let d = scratch("no-checkpoint");
    write(&d, "case.toml", SHORT_RUN);
    assert!(
        swimfsi(&d, &["run", "case.toml", "--out", "r", "--quiet"])
            .status
            .success()
    );
    // What a run killed before its first checkpoint leaves: the marker, the case, the partial series.
    std::fs::remove_file(d.join("r/summary.json")).unwrap();
    std::fs::rename(d.join("r/timeseries.csv"), d.join("r/timeseries.csv.partial")).unwrap();
    let o = swimfsi(&d, &["run", "--resume", "r"]);
    assert!(!o.status.success());
    let e = stderr(&o);
    let advice = "start it again with `swimfsi run r/case.toml --out r --force`";
    assert!(e.contains("no checkpoint") && e.contains(advice), "{e}");
    // The advice works: the run's own case.toml is not the user's input.
    let o = swimfsi(&d, &["run", "r/case.toml", "--out", "r", "--force", "--quiet"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(d.join("r/summary.json").exists());
}

#[test]
fn modes_says_which_f1_its_t_over_t1_column_uses() {
    let d = scratch("modes");
    let o = swimfsi(&d, &["modes"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let out = stdout(&o);
    let f1 = swimfsi::coupling::fluid_loaded_frequencies(&swimfsi::Case::default()).unwrap()[0];
    assert!(out.contains(&format!("T1 = 1/f1 with f1 = {f1:.4} Hz")), "{out}");
    assert!(out.contains("analysis.first_natural_frequency = 1.071 Hz"), "{out}");
}

#[test]
fn sweep_help_shows_the_sweep_file_format() {
    let d = scratch("sweep-help");
    let o = swimfsi(&d, &["sweep", "--help"]);
    assert!(o.status.success());
    let out = stdout(&o);
    for needle in [
        "[[sweep.parameter]]",
        "key = ",
        "values = ",
        "start = ",
        "count = ",
        "[case]",
        "base = ",
    ] {
        assert!(out.contains(needle), "{needle} missing from `sweep --help`:\n{out}");
    }
}

#[test]
fn every_writing_command_refuses_a_regular_file_as_out() {
    let d = scratch("out-file-all");
    write(&d, "afile", "x");
    write(&d, "plate.toml", PLATE);
    write(&d, "s.toml", &sweep_text("structure.damping", "[0.01]", ""));
    for args in [
        &["fluid", "plate.toml", "--out", "afile"][..],
        &["sweep", "s.toml", "--out", "afile", "--quiet"][..],
    ] {
        let o = swimfsi(&d, args);
        assert!(!o.status.success(), "{args:?}");
        assert!(
            stderr(&o).contains("--out afile: is a file, not a directory"),
            "{args:?}: {}",
            stderr(&o)
        );
        assert_eq!(std::fs::read_to_string(d.join("afile")).unwrap(), "x");
    }
}

#[test]
fn plot_animate_and_stability_never_write_among_files_they_did_not_write() {
    let d = scratch("pictures");
    write(&d, "case.toml", SHORT_RUN);
    for out in ["r", "r2"] {
        let o = swimfsi(&d, &["run", "case.toml", "--out", out, "--quiet"]);
        assert!(o.status.success(), "{}", stderr(&o));
    }
    std::fs::create_dir_all(d.join("mine")).unwrap();
    write(&d.join("mine"), "velocity.png", "my picture");
    write(&d, "mine.gif", "my animation");
    let refused = |args: &[&str], says: &str| {
        let o = swimfsi(&d, args);
        assert!(!o.status.success(), "{args:?} was accepted");
        assert!(stderr(&o).contains(says), "{args:?}: {}", stderr(&o));
    };
    refused(
        &["plot", "r", "--out", "mine"],
        "--out mine: it holds a file or folder swimfsi did not write",
    );
    refused(&["plot", "r", "--out", "r2"], "holds the output of `swimfsi run`");
    refused(
        &["animate", "r", "--out", "mine.gif"],
        "--out mine.gif: the file exists and swimfsi did not write it here; remove it",
    );
    refused(
        &["stability", "--tau-max", "1", "--out", "r"],
        "holds the output of `swimfsi run`",
    );
    assert_eq!(
        std::fs::read_to_string(d.join("mine/velocity.png")).unwrap(),
        "my picture"
    );
    assert_eq!(std::fs::read_to_string(d.join("mine.gif")).unwrap(), "my animation");
    // A new directory is drawn into, and drawn into again (the marker says the pictures are swimfsi's).
    for _ in 0..2 {
        let o = swimfsi(&d, &["plot", "r", "--out", "pics"]);
        assert!(o.status.success(), "{}", stderr(&o));
    }
    assert!(d.join("pics/velocity.png").exists());
}

#[test]
fn check_and_sweep_refuse_an_under_resolved_dt_before_any_work() {
    let d = scratch("under-resolved-sweep");
    let text = "[structure]\nelements = 6\n[numerics]\ndt = 0.05\nduration = 1.0\n[actuation.feedback]\ndelay = 0.6\n\
                [analysis]\nwindow_steps = 20\n";
    write(&d, "c.toml", text);
    let o = swimfsi(&d, &["check", "c.toml"]);
    assert!(!o.status.success(), "check accepted what run refuses");
    assert!(stderr(&o).contains("numerics.dt = 0.05 s:"), "{}", stderr(&o));
    // The second point's dt (0.05 s) gives 3 steps per period of the third mode; the first (0.005 s) 30.
    let sweep = "[sweep]\n[[sweep.parameter]]\nkey = \"numerics.dt\"\nvalues = [0.005, 0.05]\n[case]\n\
                 structure.elements = 6\nnumerics.duration = 1.0\nactuation.feedback.delay = 0.6\nanalysis.window_steps = 20\n";
    write(&d, "s.toml", sweep);
    let o = swimfsi(&d, &["sweep", "s.toml", "--out", "s", "--quiet"]);
    assert!(!o.status.success(), "an under-resolved point ran");
    let e = stderr(&o);
    assert!(
        e.contains("1 of the 2 points do not resolve") && e.contains("point 1 (numerics.dt = 0.05)"),
        "{e}"
    );
    assert!(!d.join("s").exists(), "the sweep wrote before refusing");
}

#[test]
fn a_missing_sweep_key_is_named_in_full() {
    let d = scratch("missing-sweep-key");
    write(&d, "s.toml", "[sweep]\n");
    let e = stderr(&swimfsi(&d, &["sweep", "s.toml", "--out", "x"]));
    assert!(
        e.contains("s.toml: sweep.parameter: missing (see `swimfsi sweep --help`)"),
        "{e}"
    );
    write(&d, "k.toml", "[sweep]\n[[sweep.parameter]]\nvalues = [1.0]\n");
    let e = stderr(&swimfsi(&d, &["sweep", "k.toml", "--out", "x"]));
    assert!(e.contains("sweep.parameter[0].key: missing"), "{e}");
    assert!(!d.join("x").exists());
}

#[test]
fn reproduce_onset_charts_the_papers_grid_and_rewrites_only_its_own_files() {
    let d = scratch("reproduce-onset");
    write(&d, "case.toml", SHORT_RUN);
    let o = swimfsi(&d, &["run", "case.toml", "--out", "r", "--quiet"]);
    assert!(o.status.success(), "{}", stderr(&o));
    // Twice into one directory: the second rewrites what the first wrote.
    for _ in 0..2 {
        let o = swimfsi(&d, &["reproduce", "onset", "--quick", "--out", "onset"]);
        assert!(o.status.success(), "{}", stderr(&o));
    }
    let csv = std::fs::read_to_string(d.join("onset/onset.csv")).unwrap();
    let rows: Vec<Vec<&str>> = csv.lines().skip(1).map(|l| l.split(',').collect()).collect();
    // 3 dampings x 5 gains x 60 delays (0.05 to 3 in 0.05) x 4 modes.
    assert_eq!(rows.len(), 3 * 5 * 60 * 4);
    let distinct = |column: usize| {
        let mut v: Vec<f64> = rows.iter().map(|r| r[column].parse().unwrap()).collect();
        v.sort_by(f64::total_cmp);
        v.dedup();
        v
    };
    assert_eq!(distinct(0), [0.005, 0.01, 0.02]);
    assert_eq!(distinct(1), [2.5, 3.25, 5.0, 6.25, 7.5]);
    assert!(d.join("onset/windows.csv").exists() && d.join("onset/plots/growth_eta0p005_chi7p5.png").exists());
    let o = swimfsi(&d, &["reproduce", "onset", "--quick", "--out", "r"]);
    assert!(
        !o.status.success() && stderr(&o).contains("holds the output of `swimfsi run`"),
        "{}",
        stderr(&o)
    );
}

/// A 6-element body with a short window: the onset runs in a few CPU seconds.
const SMALL_BODY: &str = "[structure]\nelements = 6\n[analysis]\nwindow_steps = 40\n";

/// `onset CASE --out o` on the 6-element body over tau/T1 = 0.6, 0.65, 0.7, then `extra`.
fn small_onset<'a>(extra: &[&'a str]) -> Vec<&'a str> {
    let chart = ["onset", "c.toml", "--out", "o", "--tau-over-t1", "0.6:0.7:0.05"];
    [&chart[..], extra].concat()
}

#[test]
fn onset_measure_writes_its_runs_beside_the_chart() {
    let d = scratch("onset-measure");
    write(&d, "c.toml", SMALL_BODY);
    let args = small_onset(&["--measure", "0.63", "--measure-modes", "1", "--measure-duration", "2.5"]);
    let o = swimfsi(&d, &args);
    assert!(o.status.success(), "{}", stderr(&o));
    let rows = |f: &str| std::fs::read_to_string(d.join("o").join(f)).unwrap().lines().count() - 1;
    // One run with the feedback (three modes of the model, a row each) and one free decay.
    assert_eq!((rows("measure.csv"), rows("passive.csv")), (3, 1));
    assert!(stdout(&o).contains("tau/T1 = 0.631, mode 1:"), "{}", stdout(&o));
    let o = swimfsi(&d, &args);
    assert!(!o.status.success() && stderr(&o).contains("--force"), "{}", stderr(&o));
}

/// `onset --measure`'s refusals name the option, the value and the rule, and come before `--out` is made.
#[test]
fn onset_measure_refusals_name_the_option_before_any_work() {
    let d = scratch("onset-measure-refusals");
    for (args, message) in [
        (
            &["--measure", "0.63", "--measure-duration", "1"][..],
            "--measure-duration 1: allowed: more than 2 s",
        ),
        (&["--measure", "0.5,0"], "--measure 0: allowed: finite, above 0"),
        (
            &["--measure", "0.63", "--measure-modes", "0"],
            "--measure-modes 0: allowed: 1 or more",
        ),
        (
            &["--measure", "0.63", "--measure-modes", "5"],
            "--measure-modes 5: allowed: 1..=4",
        ),
        (&["--measure", "0.63", "--gain", "1,2"], "one gain at a time"),
        (
            &["--measure", "0.63", "--gain", "1e9"],
            "--gain 1000000000: allowed: finite, |chi| <= 1000 EI",
        ),
        (
            &["--calibrate", "--speed", "0.3"],
            "--speed 0.3: allowed: 0 with calibrate",
        ),
        (
            &["--calibrate", "--modes", "19", "--damping", "0.005,0.01,0.02,0.03"],
            "76 free-decay runs",
        ),
    ] {
        let o = swimfsi(&d, &[&["onset", "--out", "o"][..], args].concat());
        assert!(
            !o.status.success() && stderr(&o).contains(message),
            "{args:?}: {}",
            stderr(&o)
        );
        assert!(!d.join("o").exists(), "{args:?}");
    }
}

/// `onset --calibrate` runs a free decay of each mode, writes them to calibration.csv and into onset.json,
/// and charts with them (its mode-1 rates differ from the chart without); a rerun with `--force` and without
/// `--calibrate` removes calibration.csv, so no stale calibration sits beside a chart that did not use it; an
/// under-resolved case is refused with `--calibrate`.
#[test]
fn onset_calibrate_charts_with_the_free_decays_and_force_clears_them() {
    let d = scratch("onset-calibrate");
    write(&d, "c.toml", SMALL_BODY);
    let o = swimfsi(&d, &small_onset(&["--modes", "2", "--calibrate"]));
    assert!(o.status.success(), "{}", stderr(&o));
    let read = |f: &str| std::fs::read_to_string(d.join("o").join(f)).unwrap();
    let calibration = read("calibration.csv");
    assert_eq!(calibration.lines().count(), 3, "{calibration}");
    assert!(
        calibration.lines().skip(1).all(|l| !l.contains(",,")),
        "a mode not fitted: {calibration}"
    );
    let json: serde_json::Value = serde_json::from_str(&read("onset.json")).unwrap();
    assert_eq!(
        json["model"]["calibration"]["passive"].as_array().map(|p| p.len()),
        Some(2)
    );
    let calibrated = read("onset.csv");
    let o = swimfsi(&d, &small_onset(&["--modes", "2", "--force"]));
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(!d.join("o/calibration.csv").exists());
    let json: serde_json::Value = serde_json::from_str(&read("onset.json")).unwrap();
    assert!(json["model"]["calibration"].is_null());
    assert_ne!(read("onset.csv"), calibrated);
    // An under-resolved case is refused before the runs, naming the key.
    write(
        &d,
        "coarse.toml",
        "[numerics]\ndt = 0.025\n[actuation.feedback]\ndelay = 0.6\n[analysis]\nwindow_steps = 40\n",
    );
    let o = swimfsi(&d, &["onset", "coarse.toml", "--out", "c", "--calibrate"]);
    assert!(
        !o.status.success() && stderr(&o).starts_with("error: onset --calibrate: numerics.dt = 0.025 s"),
        "{}",
        stderr(&o)
    );
    assert!(!d.join("c").exists());
}
