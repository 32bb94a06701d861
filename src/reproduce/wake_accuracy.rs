//! `swimfsi reproduce wake-accuracy`: the default case against the preset `reference_wake` (the default
//! swimmer with its wake uncoarsened), on the wake-accuracy criteria ([`crate::analysis::compare`]).
//!
//! Runs both into DIR/reference and DIR/default (side by side with two jobs; a finished run of the same case,
//! or of a longer one, is reused, an interrupted one continued), then writes DIR/accuracy.json and
//! DIR/accuracy.md: each criterion with both values, the measured and the allowed difference and whether it
//! passed, and the runs' CPU and wall times from their summary.json.

use crate::Case;
use crate::analysis::compare::{AccuracyCriteria, Criterion, compare_runs};
use crate::coupling::fluid_loaded_frequencies;
use crate::run::RunError;
use crate::sweep::{PointOutcome, run_or_resume_with};
use anyhow::{Context, bail};
use rayon::prelude::*;
use std::fmt::Write as _;
use std::path::Path;
use std::sync::atomic::{AtomicUsize, Ordering};

/// The preset: the default case with its wake settings written out, uncoarsened.
const REFERENCE_PRESET: &str = include_str!("presets/reference_wake.toml");

/// CPU time (s) of the reference case on one thread after this much simulated time (s), measured at commit
/// 95e20c6: the basis of the estimate printed before the runs.
const REFERENCE_CPU_S: [(f64, f64); 5] = [(0.0, 0.0), (5.0, 45.0), (10.0, 91.0), (20.0, 244.0), (60.0, 1431.0)];

/// What the item runs and checks.
#[derive(Debug, Clone)]
struct AccuracyPlan {
    /// Simulated time of both runs (s).
    duration_s: f64,
    /// The criteria; their windows must fit in `duration_s`.
    criteria: AccuracyCriteria,
}

impl AccuracyPlan {
    /// The full item (the reference preset's duration, all criteria) or `quick` (to the end of the
    /// first-mode phase, its criteria only).
    fn new(reference: &Case, quick: bool) -> AccuracyPlan {
        let criteria = AccuracyCriteria::default();
        match quick {
            true => AccuracyPlan {
                duration_s: criteria.first_mode_end_s,
                criteria: AccuracyCriteria { late: None, ..criteria },
            },
            false => AccuracyPlan {
                duration_s: reference.numerics.duration,
                criteria,
            },
        }
    }
}

/// The reference case (the preset over the embedded default).
fn reference_case() -> anyhow::Result<Case> {
    Ok(Case::from_toml_str(REFERENCE_PRESET, "preset reference_wake")?)
}

/// `swimfsi reproduce wake-accuracy`; returns the table to show.
pub(super) fn wake_accuracy(out: &Path, quick: bool, jobs: usize, watch: &super::Watch) -> anyhow::Result<String> {
    let reference = reference_case()?;
    let plan = AccuracyPlan::new(&reference, quick);
    wake_accuracy_with(out, &reference, &Case::default(), &plan, jobs, watch)
}

/// The estimated CPU time (s) of the reference case over `duration_s` (s), interpolated in
/// [`REFERENCE_CPU_S`] (extrapolated beyond its last point at its last slope).
fn estimated_reference_cpu_s(duration_s: f64) -> f64 {
    let k = REFERENCE_CPU_S
        .windows(2)
        .position(|w| duration_s <= w[1].0)
        .unwrap_or(REFERENCE_CPU_S.len() - 2);
    let ((t0, c0), (t1, c1)) = (REFERENCE_CPU_S[k], REFERENCE_CPU_S[k + 1]);
    c0 + (c1 - c0) * (duration_s - t0) / (t1 - t0)
}

/// Whether `dir` holds a finished run whose case is `case`, or `case` run longer: equal apart from a longer
/// `numerics.duration` and its `analysis.window_steps`, which change only what summary.json reports (its
/// first `numerics.duration` seconds are then `case`'s run).
fn finished_run_covers(dir: &Path, case: &Case) -> bool {
    if !dir.join("summary.json").exists() {
        return false;
    }
    let Ok(mut stored) = Case::from_file(&dir.join("case.toml")) else {
        return false;
    };
    let longer = stored.numerics.duration >= case.numerics.duration;
    stored.numerics.duration = case.numerics.duration;
    stored.analysis.window_steps = case.analysis.window_steps;
    longer && stored == *case
}

/// The item with `reference` and `default` run for `plan.duration_s` into `out`/reference and `out`/default
/// and compared on `plan.criteria`; returns the table to show.
fn wake_accuracy_with(
    out: &Path,
    reference: &Case,
    default: &Case,
    plan: &AccuracyPlan,
    jobs: usize,
    watch: &super::Watch,
) -> anyhow::Result<String> {
    let with_duration = |case: &Case| {
        let mut case = case.clone();
        case.numerics.duration = plan.duration_s;
        // The criteria read the whole duration: a quasi-steady stop would end a run early.
        case.numerics.stop = crate::config::StopRule::Duration;
        // summary.json's window, at most the run (a quick run is shorter than the 2^14 steps).
        case.analysis.window_steps = case.analysis.window_steps.min(case.total_steps());
        case.validate().map(|()| case)
    };
    let runs = [
        ("reference", with_duration(reference)?),
        ("default", with_duration(default)?),
    ];
    if runs[0].1.numerics.dt != runs[1].1.numerics.dt
        || runs[0].1.output.timeseries_every != runs[1].1.output.timeseries_every
    {
        bail!(
            "the default case's numerics.dt or output.timeseries_every differs from the reference's: \
             V_par cannot be compared at the same sample times"
        );
    }
    let todo: Vec<&(&str, Case)> = runs
        .iter()
        .filter(|(name, case)| !finished_run_covers(&out.join(name), case))
        .collect();
    let estimate = estimated_reference_cpu_s(plan.duration_s);
    if todo.is_empty() {
        eprintln!(
            "wake-accuracy: both runs of {} s are in {}: not run again",
            plan.duration_s,
            out.display()
        );
    } else {
        eprintln!(
            "wake-accuracy: running {} of {} s into {} ({} at a time). Expected CPU time, an estimate from the \
             reference's cost measured at commit 95e20c6 (one thread): about {:.0} CPU min for the reference, \
             the default less if its wake is cheaper.",
            todo.iter().map(|(name, _)| *name).collect::<Vec<_>>().join(" and "),
            plan.duration_s,
            out.display(),
            jobs.clamp(1, todo.len()),
            estimate / 60.0,
        );
    }
    let progress = watch.progress.as_deref().unwrap_or(&());
    let control = watch.control();
    progress.start(runs.len(), todo.len());
    let done = AtomicUsize::new(0);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(jobs.clamp(1, runs.len()))
        .build()
        .context("building the thread pool")?;
    let outcomes: Vec<(&str, PointOutcome)> = pool.install(|| {
        todo.par_iter()
            .with_max_len(1)
            .map(|(name, case)| {
                let outcome = match control.stopped() {
                    true => PointOutcome::Interrupted,
                    false => match run_or_resume_with(case, &out.join(name), &control) {
                        Ok(_) => PointOutcome::Finished,
                        Err(RunError::Interrupted { .. }) => PointOutcome::Interrupted,
                        Err(e) => PointOutcome::Failed(e.to_string()),
                    },
                };
                let k = done.fetch_add(1, Ordering::Relaxed) + 1;
                progress.point(k, todo.len(), name, &outcome);
                (*name, outcome)
            })
            .collect()
    });
    progress.finish();
    let failures: Vec<String> = outcomes
        .iter()
        .filter_map(|(name, o)| match o {
            PointOutcome::Failed(e) => Some(format!("the {name} run failed: {e}")),
            _ => None,
        })
        .collect();
    if let Some(stopped) = crate::sweep::SweepInterrupted::of(out, outcomes.iter().map(|(_, o)| o)) {
        for f in &failures {
            eprintln!("{f}");
        }
        return Err(stopped.into());
    }
    if !failures.is_empty() {
        bail!("{}", failures.join("\n"));
    }

    let (reference_run, reference_summary) = super::load_run(&out.join("reference"), plan.duration_s)?;
    let (default_run, default_summary) = super::load_run(&out.join("default"), plan.duration_s)?;
    let f = fluid_loaded_frequencies(&runs[0].1)?;
    if f.len() < 2 {
        bail!("the reference body has fewer than two fluid-loaded bending modes");
    }
    let mode_split_hz = 0.5 * (f[0] + f[1]);
    let criteria = compare_runs(&reference_run, &default_run, &plan.criteria, mode_split_hz)?;
    let passed = criteria.iter().all(|c| c.passed);
    let timing = |summary: &serde_json::Value, name: &str| {
        serde_json::json!({
            "dir": name,
            "cpu_time_s": summary["cpu_time_s"],
            "wall_time_s": summary["wall_time_s"],
            "steps": summary["steps"],
            "wake_particles": summary["wake_particles"],
        })
    };
    let json = serde_json::json!({
        "item": "wake-accuracy",
        "what": "the default case (the candidate) against the preset reference_wake (the default case with its wake uncoarsened), on the wake-accuracy criteria",
        "duration_s": plan.duration_s,
        "passed": passed,
        "criteria": criteria,
        "settings": plan.criteria,
        "fluid_loaded_frequencies_hz": [f[0], f[1]],
        "mode_split_hz": mode_split_hz,
        "runs": {
            "reference": timing(&reference_summary, "reference"),
            "default": timing(&default_summary, "default"),
        },
        "estimated_reference_cpu_time_s": estimate,
    });
    crate::io::write_atomic(
        &out.join("accuracy.json"),
        serde_json::to_string_pretty(&json)?.as_bytes(),
    )?;
    let table = markdown(
        &criteria,
        passed,
        &[("reference", &reference_summary), ("default", &default_summary)],
    );
    let mut md = String::from(
        "# wake-accuracy: the default case against the preset reference_wake\n\n\
         `swimfsi reproduce wake-accuracy`: the default case against the default swimmer with its wake \
         uncoarsened (src/reproduce/presets/reference_wake.toml), on the wake-accuracy criteria.\n\n",
    );
    let _ = writeln!(
        md,
        "Runs of {} s; mode 2 counts as taking over when the tail's dominant frequency exceeds {:.4} Hz, the \
         midpoint of the reference body's first two fluid-loaded natural frequencies ({:.4}, {:.4} Hz).\n",
        plan.duration_s, mode_split_hz, f[0], f[1]
    );
    md.push_str(&table);
    crate::io::write_atomic(&out.join("accuracy.md"), md.as_bytes())?;
    Ok(table)
}

/// The criteria and the runs' times as Markdown tables, and the verdict.
fn markdown(criteria: &[Criterion], passed: bool, runs: &[(&str, &serde_json::Value)]) -> String {
    let value = |v: Option<f64>| v.map_or("none".to_string(), |v| format!("{v:.6}"));
    let difference = |c: &Criterion, v: f64| match c.difference_unit {
        "" => format!("{:+.3}%", 100.0 * v),
        unit => format!("{v:+.3} {unit}"),
    };
    let mut s = String::from("| criterion | unit | reference | default | difference | allowed | result |\n");
    s.push_str("|---|---|---|---|---|---|---|\n");
    for c in criteria {
        let allowed = match c.difference_unit {
            "" => format!("{}%", 100.0 * c.allowed),
            unit => format!("{} {unit}", c.allowed),
        };
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {} | {} | {} |",
            c.name.replace('|', "\\|"),
            c.unit,
            value(c.reference),
            value(c.candidate),
            c.difference.map_or("none".to_string(), |d| difference(c, d)),
            allowed,
            if c.passed { "pass" } else { "FAIL" },
        );
    }
    s.push_str("\n| run | CPU time (s) | wall time (s) | steps | wake particles at the end |\n|---|---|---|---|---|\n");
    for (name, summary) in runs {
        let field = |key: &str| summary[key].as_f64().map_or("n/a".to_string(), |v| format!("{v:.0}"));
        let _ = writeln!(
            s,
            "| {name} | {} | {} | {} | {} |",
            field("cpu_time_s"),
            field("wall_time_s"),
            field("steps"),
            field("wake_particles")
        );
    }
    let _ = writeln!(
        s,
        "\n{}",
        if passed {
            "All criteria passed."
        } else {
            "Some criteria FAILED."
        }
    );
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analysis::compare::LateCriteria;

    #[test]
    fn the_reference_preset_writes_out_every_wake_key_of_the_default_case() {
        let table = |text: &str| text.parse::<toml::Table>().unwrap()["wake"].as_table().unwrap().clone();
        let preset = table(REFERENCE_PRESET);
        let default = table(include_str!("../cases/default.toml"));
        let missing: Vec<&String> = default.keys().filter(|k| !preset.contains_key(*k)).collect();
        assert!(
            missing.is_empty(),
            "reference_wake.toml does not set wake keys {missing:?}"
        );
        // The reference's own values, whatever the default case's are.
        let reference = reference_case().unwrap();
        assert_eq!(reference.wake.merge_after, 400);
        assert!(!reference.wake.coarsen);
        assert_eq!(reference.wake.tolerance, 1e-6);
        assert_eq!(reference.numerics.duration, 60.0);
        assert_eq!(AccuracyPlan::new(&reference, true).duration_s, 15.0);
        assert!(AccuracyPlan::new(&reference, true).criteria.late.is_none());
        assert!(AccuracyPlan::new(&reference, false).criteria.late.is_some());
    }

    #[test]
    fn the_cpu_estimate_interpolates_the_measured_costs() {
        assert_eq!(estimated_reference_cpu_s(10.0), 91.0);
        assert_eq!(estimated_reference_cpu_s(15.0), 0.5 * (91.0 + 244.0));
        assert_eq!(estimated_reference_cpu_s(60.0), 1431.0);
        assert!(estimated_reference_cpu_s(100.0) > 1431.0);
    }

    #[test]
    fn a_short_variant_writes_every_criterion_and_reuses_finished_runs() {
        let dir = std::env::temp_dir().join(format!("swimfsi-wake-accuracy-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let reference = reference_case().unwrap();
        // The default case made slightly different, so that the differences are not all zero.
        let mut other = Case::default();
        other.wake.core_radius = 0.003;
        let plan = AccuracyPlan {
            duration_s: 0.6,
            criteria: AccuracyCriteria {
                first_mode_end_s: 0.6,
                gait_window_s: [0.3, 0.6],
                late: Some(LateCriteria {
                    takeover_window_s: 0.16,
                    takeover_step_s: 0.05,
                    takeover_tolerance_s: 1.5,
                    final_window_s: 0.2,
                    final_tolerance: 0.02,
                }),
                ..AccuracyCriteria::default()
            },
        };
        let table = wake_accuracy_with(&dir, &reference, &other, &plan, 2, &super::super::Watch::default()).unwrap();
        let json: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(dir.join("accuracy.json")).unwrap()).unwrap();
        let criteria = json["criteria"].as_array().unwrap();
        assert_eq!(criteria.len(), 8);
        for c in criteria {
            for key in [
                "name",
                "unit",
                "reference",
                "candidate",
                "difference",
                "allowed",
                "passed",
            ] {
                assert!(c.get(key).is_some(), "{key} missing in {c}");
            }
        }
        assert!(criteria[0]["difference"].as_f64().unwrap() > 0.0, "{}", criteria[0]);
        assert_eq!(json["duration_s"], 0.6);
        assert!(json["runs"]["reference"]["wall_time_s"].as_f64().unwrap() > 0.0);
        let md = std::fs::read_to_string(dir.join("accuracy.md")).unwrap();
        assert!(md.contains(&table) && table.contains("V-bar over 0.3-0.6 s"), "{md}");
        // Run again: both runs are finished and reused; a shorter item reuses them too.
        let stamp = |name: &str| {
            std::fs::metadata(dir.join(name).join("summary.json"))
                .unwrap()
                .modified()
                .unwrap()
        };
        let before = (stamp("reference"), stamp("default"));
        wake_accuracy_with(&dir, &reference, &other, &plan, 2, &super::super::Watch::default()).unwrap();
        let shorter = AccuracyPlan {
            duration_s: 0.5,
            criteria: AccuracyCriteria {
                first_mode_end_s: 0.5,
                gait_window_s: [0.3, 0.5],
                late: None,
                ..AccuracyCriteria::default()
            },
        };
        wake_accuracy_with(&dir, &reference, &other, &shorter, 1, &super::super::Watch::default()).unwrap();
        assert_eq!((stamp("reference"), stamp("default")), before);
        let json: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(dir.join("accuracy.json")).unwrap()).unwrap();
        assert_eq!(json["criteria"].as_array().unwrap().len(), 4);
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
