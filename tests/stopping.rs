//! The stopping rule (`numerics.stop`) and a run's cost bookkeeping: a run that settles stops early, says so,
//! and its summary is that of a run to that time; a body at rest stops as at rest; the duration still ends
//! a run that does not settle; a resumed run takes the uninterrupted run's decision bit for bit and its
//! `cpu_time_s` adds up over the parts; the step's phases are measured without allocating.

mod common;

use common::allocations::count_allocations;
use common::scratch::{run_options, scratch_dir};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, OnceLock};
use swimfsi::Case;
use swimfsi::config::StopRule;
use swimfsi::cost::run_cpu_time;
use swimfsi::run::{
    RunControl, RunError, RunOptions, RunProgress, RunState, RunSummary, StopReason, resume_run, run_case,
    run_case_with,
};
use swimfsi::sim::{Observation, Simulation};

/// The heave rig ([`common::rig::RIG`]: a 1 m plate of 10 elements in a 0.3 m/s stream, wake-damped) heaved at
/// 1.5 Hz, about 1.4 F1: settles within about 11 s. 4 s windows (160 steps, 6 beats), a check every 20 steps,
/// 30 s at the most, stopped when quasi-steady; a row of the time series and a checkpoint every few steps.
fn rig() -> Case {
    let mut rig = case(common::rig::RIG);
    rig.actuation.heave.frequency = 1.5;
    rig.numerics.stop = StopRule::QuasiSteady;
    rig.analysis.window_steps = 160;
    rig.output.timeseries_every = 1;
    rig.output.checkpoint_every = 5;
    rig.output.checkpoint_interval = 0.0;
    rig.validate().unwrap();
    rig
}

/// A small feedback swimmer (8 elements) whose 64-step window holds a fraction of a beat: never judged
/// quasi-steady, never at rest.
const TINY: &str = r#"
[structure]
elements = 8
[numerics]
duration = 0.8
stop = "quasi-steady"
[analysis]
window_steps = 64
[output]
timeseries_every = 1
checkpoint_interval = 0.0
[actuation.feedback]
delay = 0.1
"#;

fn scratch(name: &str) -> PathBuf {
    scratch_dir("stopping", name)
}

fn case(text: &str) -> Case {
    Case::from_toml_str(text, "test case").unwrap()
}

/// Columns of `timeseries.csv` (one row per step here) after t = 0.
fn series(dir: &Path, column: &str) -> Vec<f64> {
    let text = std::fs::read_to_string(dir.join("timeseries.csv")).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let k = header.iter().position(|h| *h == column).unwrap();
    lines
        .skip(1)
        .map(|l| l.split(',').nth(k).unwrap().parse().unwrap())
        .collect()
}

/// `summary.json` without the lines that differ between runs of one case (wall and CPU time).
fn summary_text(dir: &Path) -> String {
    std::fs::read_to_string(dir.join("summary.json"))
        .unwrap()
        .lines()
        .filter(|l| !l.trim_start().starts_with("\"wall_time_s\"") && !l.trim_start().starts_with("\"cpu_time_s\""))
        .collect::<Vec<_>>()
        .join("\n")
}

/// The rig run once to its stop, shared by the tests that compare with it.
fn settled_rig() -> &'static (PathBuf, RunSummary) {
    static RUN: OnceLock<(PathBuf, RunSummary)> = OnceLock::new();
    RUN.get_or_init(|| {
        let dir = scratch("rig-whole");
        let summary = run_case(&rig(), &run_options(&dir)).unwrap();
        (dir, summary)
    })
}

#[test]
fn a_settling_rig_stops_as_quasi_steady_with_the_answer_of_the_whole_duration() {
    let rig = rig();
    let (dir, s) = settled_rig();
    let window = rig.analysis.window_steps;
    assert_eq!(s.stop_reason, StopReason::QuasiSteady, "{s:?}");
    assert!(
        s.steps < rig.total_steps(),
        "stopped at step {} of {}",
        s.steps,
        rig.total_steps()
    );
    assert!(s.steps >= 2 * window && s.steps.is_multiple_of(StopRule::check_every(window)));
    assert_eq!(s.stopped_at_s, s.steps as f64 * rig.numerics.dt);

    // The two windows agree, computed here from the time series: V-bar within 1% of the RMS of V_par and
    // the tail amplitude within 1%.
    let (v, tail) = (series(dir, "v_par_m_s"), series(dir, "tail_lateral_m"));
    assert_eq!(v.len(), s.steps);
    let mean = |x: &[f64]| x.iter().sum::<f64>() / x.len() as f64;
    let half_range = |x: &[f64]| {
        let (lo, hi) = x
            .iter()
            .fold((f64::MAX, f64::MIN), |(lo, hi), &y| (lo.min(y), hi.max(y)));
        0.5 * (hi - lo)
    };
    let both = 2 * window;
    let (previous, last) = v[v.len() - both..].split_at(window);
    let rms = (v[v.len() - both..].iter().map(|x| x * x).sum::<f64>() / both as f64).sqrt();
    assert!((mean(last) - mean(previous)).abs() <= 0.01 * rms);
    let (ta, tb) = tail[tail.len() - both..].split_at(window);
    assert!((half_range(tb) - half_range(ta)).abs() <= 0.01 * half_range(ta).max(half_range(tb)));

    // Run by the duration rule to the stop, the same case gives the same time series and statistics; to the
    // whole 30 s, the same rig's response within the rule's 1%, and the same steps up to the stop.
    let mut fixed = rig.clone();
    fixed.numerics.stop = StopRule::Duration;
    let mut run_to = |duration: f64, name: &str| {
        fixed.numerics.duration = duration;
        let out = scratch(name);
        (run_case(&fixed, &run_options(&out)).unwrap(), out)
    };
    let (to_stop, to_stop_dir) = run_to(s.stopped_at_s, "rig-to-stop");
    let (to_end, to_end_dir) = run_to(30.0, "rig-to-end");
    assert_eq!(to_stop.stop_reason, StopReason::Duration);
    let stopped = std::fs::read(dir.join("timeseries.csv")).unwrap();
    assert!(stopped == std::fs::read(to_stop_dir.join("timeseries.csv")).unwrap());
    assert_eq!(
        (
            to_stop.mean_velocity,
            to_stop.frequency_hz,
            to_stop.tail_amplitude_m,
            to_stop.amplitude_ratio
        ),
        (s.mean_velocity, s.frequency_hz, s.tail_amplitude_m, s.amplitude_ratio)
    );
    assert!(
        std::fs::read(to_end_dir.join("timeseries.csv"))
            .unwrap()
            .starts_with(&stopped)
    );
    let relative = |a: f64, b: f64| (a - b).abs() / b.abs();
    let (ratio, ratio_30) = (s.amplitude_ratio.unwrap(), to_end.amplitude_ratio.unwrap());
    assert!(
        relative(ratio, ratio_30) < 0.01,
        "A_tail/A at the stop {ratio}, at 30 s {ratio_30}"
    );
    assert!(relative(s.frequency_hz, to_end.frequency_hz) < 0.01);
    assert!(relative(s.tail_amplitude_m, to_end.tail_amplitude_m) < 0.01);
    for d in [to_stop_dir, to_end_dir] {
        let _ = std::fs::remove_dir_all(d);
    }
}

/// Raises the stop flag after step `at`: the run checkpoints there and returns interrupted.
struct StopAt {
    at: usize,
    flag: Arc<AtomicBool>,
}

impl RunProgress for StopAt {
    fn step(&self, step: usize, _total: usize, _observation: &Observation) {
        if step == self.at {
            self.flag.store(true, Ordering::SeqCst);
        }
    }
}

#[test]
fn a_resumed_run_takes_the_uninterrupted_run_s_stopping_decision_and_adds_up_its_cpu_time() {
    let rig = rig();
    let (whole, reference) = settled_rig();
    // Between the last two checks of the uninterrupted run: the windows agreed at the first, so the
    // resumed run stops at the second only if the checkpoint kept that; the history's ring has wrapped.
    let every = StopRule::check_every(rig.analysis.window_steps);
    let at = reference.steps - every / 2;
    assert!(at > 2 * rig.analysis.window_steps);
    let parts = scratch("rig-parts");
    let flag = Arc::new(AtomicBool::new(false));
    let options = RunOptions {
        progress: Some(Arc::new(StopAt { at, flag: flag.clone() })),
        ..run_options(&parts)
    };
    let cpu_before = run_cpu_time();
    let first = run_case_with(&rig, &options, &RunControl { stop: Some(flag) });
    let cpu_first = run_cpu_time();
    let checkpoint = match first {
        Err(RunError::Interrupted { step, checkpoint, .. }) => {
            assert_eq!(step, at);
            checkpoint
        }
        other => panic!("expected an interrupted run, got {:?}", other.map(|s| s.steps)),
    };
    let saved = swimfsi::checkpoint::read::<RunState>(&checkpoint, swimfsi::checkpoint::case_hash(&rig)).unwrap();
    assert_eq!(saved.state.recorder.steady_checks, swimfsi::run::STEADY_CHECKS - 1);
    let resumed = resume_run(&run_options(&parts), &RunControl::default()).unwrap();
    let cpu_after = run_cpu_time();

    assert_eq!(resumed.stop_reason, StopReason::QuasiSteady);
    assert_eq!(resumed.steps, reference.steps);
    assert!(
        std::fs::read(whole.join("timeseries.csv")).unwrap() == std::fs::read(parts.join("timeseries.csv")).unwrap(),
        "timeseries.csv differ"
    );
    assert_eq!(summary_text(whole), summary_text(&parts));

    // CPU time: the checkpoint carries the first part's, the summary adds the second's, and nothing is
    // counted twice (read the same way around both parts here; work that tests running meanwhile give
    // rayon's pool adds to both readings).
    if let (Some(before), Some(first), Some(after)) = (cpu_before, cpu_first, cpu_after) {
        let part1 = saved.state.recorder.cpu_time_s.unwrap();
        let total = resumed.cpu_time_s.unwrap();
        assert!(part1 > 0.0 && part1 <= first - before + 0.02, "first part {part1} s");
        assert!(total > part1, "total {total} s, first part {part1} s");
        assert!(
            total <= after - before + 0.02,
            "total {total} s of the {} s both parts took",
            after - before
        );
    }
    let _ = std::fs::remove_dir_all(&parts);
}

#[test]
fn a_passive_body_that_settles_stops_as_at_rest() {
    let text = r#"
[structure]
elements = 8
damping = 0.2
[actuation]
kind = "none"
[numerics]
duration = 8.0
stop = "quasi-steady"
[analysis]
window_steps = 400
[output]
timeseries_every = 1
checkpoint_interval = 0.0
"#;
    let c = case(text);
    let dir = scratch("rest");
    let s = run_case(&c, &run_options(&dir)).unwrap();
    assert_eq!(s.stop_reason, StopReason::AtRest, "{s:?}");
    assert!(s.steps < c.total_steps() && s.steps >= c.analysis.window_steps);
    // Over the last window, computed here: speed below rest_tolerance L F1, tail below rest_tolerance L.
    let w = c.analysis.window_steps;
    let (vpar, vperp, tail) = (
        series(&dir, "v_par_m_s"),
        series(&dir, "v_perp_m_s"),
        series(&dir, "tail_lateral_m"),
    );
    let l = c.structure.length;
    let speed_limit = c.numerics.rest_tolerance * l * c.analysis.first_natural_frequency;
    for k in vpar.len() - w..vpar.len() {
        assert!(vpar[k].hypot(vperp[k]) <= speed_limit, "speed at step {}", k + 1);
        assert!(tail[k].abs() <= c.numerics.rest_tolerance * l, "tail at step {}", k + 1);
    }
    // The body moved at first: the rule did not stop a body that was never set going.
    assert!(tail[..w].iter().any(|t| t.abs() > c.numerics.rest_tolerance * l));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn the_duration_ends_a_run_that_never_settles() {
    let c = case(TINY);
    let dir = scratch("duration");
    let s = run_case(&c, &run_options(&dir)).unwrap();
    assert_eq!(s.stop_reason, StopReason::Duration);
    assert_eq!((s.steps, s.stopped_at_s), (c.total_steps(), 0.8));
    assert!(s.phase_wall_time.is_none(), "output.step_cost is off");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn the_step_phases_are_measured_when_asked_and_add_up_without_allocating() {
    // The direct wake sum keeps the work on this thread, where the allocations are counted.
    let mut c = case(&format!("{TINY}[wake]\nsummation = \"direct\"\n"));
    c.numerics.duration = 0.2;
    c.numerics.stop = StopRule::Duration;
    c.output.step_cost = true;
    let mut sim = Simulation::new(&c).unwrap();
    assert!(sim.step_cost().is_none());
    sim.measure_cost(true);
    for _ in 0..5 {
        sim.step().unwrap();
    }
    let allocations = count_allocations(|| {
        for _ in 0..50 {
            sim.step().unwrap();
        }
    });
    assert_eq!(allocations, 0, "allocations in 50 measured steps");
    let cost = sim.step_cost().unwrap();
    assert_eq!(cost.steps, 55);
    let phases: f64 = cost.phases().iter().map(|(_, s)| s).sum();
    assert!((phases - cost.step_s).abs() <= 1e-9 * cost.step_s, "{cost:?}");
    for (name, seconds) in cost.phases() {
        if name != "other" {
            assert!(seconds > 0.0, "{name}: {seconds} s");
        }
    }

    // A run with output.step_cost writes them into its summary, over all its steps.
    let dir = scratch("phases");
    let s = run_case(&c, &run_options(&dir)).unwrap();
    let measured = s.phase_wall_time.unwrap();
    assert_eq!(measured.steps, s.steps);
    assert!(measured.step_s > 0.0 && measured.step_s <= s.wall_time_s);
    let _ = std::fs::remove_dir_all(&dir);
}

/// A straight body at rest under the feedback stays straight and still (no curvature, nothing to feed
/// back), so its motion alone would pass the at-rest test at the first window. Where the straight body is
/// linearly unstable ([`swimfsi::onset::case_growth_rate`] positive: the default gain and delay) the rule
/// must not call it at rest, since any bend would grow; where it is stable (no gain) it must.
#[test]
fn a_still_body_is_at_rest_only_where_the_straight_body_is_linearly_stable() {
    let text = r#"
[structure]
elements = 8
[initial]
curvature = 0.0
[numerics]
duration = 1.5
stop = "quasi-steady"
[analysis]
window_steps = 400
[output]
checkpoint_interval = 0.0
"#;
    let unstable = case(text);
    let growth = swimfsi::onset::case_growth_rate(&unstable).unwrap().unwrap();
    assert!(
        growth > 0.0,
        "the default gain and delay destabilise the straight body: {growth}"
    );
    let mut stable = unstable.clone();
    stable.actuation.feedback.gain = 0.0;
    let decay = swimfsi::onset::case_growth_rate(&stable).unwrap().unwrap();
    assert!(decay < 0.0, "without gain the damped body is stable: {decay}");
    for (c, name, reason, rate) in [
        (&unstable, "unstable", StopReason::Duration, growth),
        (&stable, "stable", StopReason::AtRest, decay),
    ] {
        let dir = scratch(name);
        let s = run_case(c, &run_options(&dir)).unwrap();
        assert_eq!(s.stop_reason, reason, "{name}: {s:?}");
        assert_eq!(s.linear_growth_rate_per_s, Some(rate));
        assert!(
            s.tail_amplitude_m <= c.numerics.rest_tolerance * c.structure.length,
            "{name}: still"
        );
        let _ = std::fs::remove_dir_all(&dir);
    }
}
