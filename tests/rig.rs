//! The validation rig (the paper's §3.1, Fig. 4): a plate clamped at the head and heaved there,
//! y(0, t) = A sin(2 pi f t), in a uniform stream. Its own natural frequencies (clamped head), its
//! tail-to-head amplitude ratio and its resonance at the first fluid-loaded natural frequency.
//!
//! `cargo test --release --test rig` took 20-27 s on the shared 2-core machine (the frequency scan, 12 short
//! runs two at a time, is most of it).

mod common;

use common::fit::observed_order;
use common::rig::RIG;
use common::scratch::run_options;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use swimfsi::Case;
use swimfsi::beam::{BeamParams, Support, natural_frequencies_supported};
use swimfsi::coupling::{case_support, fluid_loaded_frequencies_supported};
use swimfsi::run::{RunControl, RunError, resume_run, run_case_with};
use swimfsi::sweep::{HEAVE_FREQUENCY_OVER_F1, Sweep, SweepOptions, run_sweep};

fn scratch(name: &str) -> PathBuf {
    common::scratch::scratch_dir("rig", name)
}

/// beta_n L of the n-th clamped-free Euler–Bernoulli mode: the root of cos x cosh x + 1 = 0 near
/// (n - 1/2) pi, by bisection on cos x + 1 / cosh x over (n - 1) pi .. n pi, where it changes sign once.
fn cantilever_root(n: usize) -> f64 {
    let g = |x: f64| x.cos() + 1.0 / x.cosh();
    let pi = std::f64::consts::PI;
    let (mut a, mut b) = ((n as f64 - 1.0) * pi + 1e-9, n as f64 * pi);
    assert!(g(a) * g(b) < 0.0, "bracket of root {n}");
    for _ in 0..200 {
        let m = 0.5 * (a + b);
        if g(a) * g(m) <= 0.0 {
            b = m;
        } else {
            a = m;
        }
    }
    0.5 * (a + b)
}

/// The clamped-head beam in vacuum converges to the continuum cantilever, f_n = (beta_n L)^2 / (2 pi L^2)
/// sqrt(EI / m), at second order in the element length (lumped mass, exact co-rotational stiffness).
#[test]
fn clamped_head_modes_in_vacuum_converge_to_the_cantilever_at_second_order() {
    let (l, m, ei): (f64, f64, f64) = (0.8, 2.0, 5.0);
    let errors: Vec<[f64; 3]> = [10, 20, 40]
        .iter()
        .map(|n| {
            let case = Case::from_toml_str(
                &format!(
                    "[structure]\nlength = {l}\nmass_per_length = {m}\nbending_stiffness = {ei}\nelements = {n}\n\
                     [actuation]\nkind = \"heave\"\n"
                ),
                "cantilever",
            )
            .unwrap();
            assert_eq!(case_support(&case), Support::ClampedHead);
            let f = natural_frequencies_supported(&BeamParams::from_case(&case), None, Support::ClampedHead).unwrap();
            std::array::from_fn(|k| {
                let bl = cantilever_root(k + 1);
                let exact = bl * bl / (2.0 * std::f64::consts::PI * l * l) * (ei / m).sqrt();
                (f[k] - exact).abs() / exact
            })
        })
        .collect();
    for k in 0..3 {
        let orders: Vec<f64> = (0..2)
            .map(|i| observed_order(errors[i][k], errors[i + 1][k], 2.0))
            .collect();
        eprintln!(
            "mode {}: relative errors {:?}, orders {orders:?}",
            k + 1,
            errors.iter().map(|e| e[k]).collect::<Vec<_>>()
        );
        for p in orders {
            assert!((1.8..2.2).contains(&p), "mode {}: order {p}", k + 1);
        }
        assert!(errors[2][k] < 2e-3, "mode {}: {}", k + 1, errors[2][k]);
    }
}

/// The clamped rig's fluid-loaded frequencies: the added mass lowers every mode, and the clamped rig's F1
/// is far below the free-free body's (a cantilever's beta_1 L = 1.875 against 4.730).
#[test]
fn rig_fluid_loaded_frequencies_are_the_clamped_body_s() {
    let case = Case::from_toml_str(RIG, "rig").unwrap();
    let params = BeamParams::from_case(&case);
    let dry = natural_frequencies_supported(&params, None, Support::ClampedHead).unwrap();
    let wet = fluid_loaded_frequencies_supported(&case, Support::ClampedHead).unwrap();
    let free = fluid_loaded_frequencies_supported(&case, Support::Free).unwrap();
    eprintln!(
        "clamped dry {:?}, wet {:?}, free-free wet {:?}",
        &dry[..3],
        &wet[..3],
        &free[..2]
    );
    for k in 0..3 {
        assert!(wet[k] < 0.5 * dry[k], "mode {}: {} against {}", k + 1, wet[k], dry[k]);
    }
    assert!(wet[0] < 0.5 * free[0]);
    // The stream does not enter the modal analysis.
    let mut still = case.clone();
    still.fluid.stream_velocity = [0.0, 0.0];
    assert_eq!(
        fluid_loaded_frequencies_supported(&still, Support::ClampedHead).unwrap(),
        wet
    );
}

/// The scan: f / F1 from 0.5 to 1.6 in steps of 0.1 (the resolution).
const SCAN: (f64, f64, usize) = (0.5, 1.6, 12);

/// (f / F1, amplitude_ratio, amplitude_ratio_harmonic) of the finished points of a sweep, ascending.
fn scan_results(out: &Path) -> Vec<(f64, f64, f64)> {
    let text = std::fs::read_to_string(out.join("results.csv")).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |n: &str| {
        header
            .iter()
            .position(|h| *h == n)
            .unwrap_or_else(|| panic!("no column {n}"))
    };
    let (x, st, a, h) = (
        col(HEAVE_FREQUENCY_OVER_F1),
        col("status"),
        col("amplitude_ratio"),
        col("amplitude_ratio_harmonic"),
    );
    let mut rows: Vec<(f64, f64, f64)> = lines
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            assert_eq!(f[st], "finished", "{l}");
            (f[x].parse().unwrap(), f[a].parse().unwrap(), f[h].parse().unwrap())
        })
        .collect();
    rows.sort_by(|p, q| p.0.total_cmp(&q.0));
    rows
}

/// Over a frequency scan the tail-to-head amplitude ratio of the heave rig peaks at the rig's own
/// first fluid-loaded natural frequency F1 (clamped head, still fluid, body-alone added mass), computed
/// here by the modal analysis: the highest point of the scan is the one nearest F1, within half the scan's
/// step (0.05 F1), and the parabola through it and its neighbours puts the peak within one step (0.1 F1)
/// of F1. It is a resonance: the ratio rises monotonically to it and falls after, and exceeds both ends of
/// the scan by half. Every response is settled and harmonic: the peak-to-peak and first-harmonic ratios
/// agree to 2%.
#[test]
fn rig_amplitude_ratio_peaks_at_the_first_fluid_loaded_frequency() {
    let base = Case::from_toml_str(RIG, "rig").unwrap();
    let f1 = fluid_loaded_frequencies_supported(&base, Support::ClampedHead).unwrap()[0];
    let (start, stop, count) = SCAN;
    let step = (stop - start) / (count - 1) as f64;
    let mut text = format!(
        "[sweep]\n[[sweep.parameter]]\nkey = \"{HEAVE_FREQUENCY_OVER_F1}\"\nstart = {start}\nstop = {stop}\ncount = {count}\n[case]\n"
    );
    for line in RIG.lines() {
        // The case's tables nested under [case].
        match line.strip_prefix('[') {
            Some(rest) => text.push_str(&format!("[case.{rest}")),
            None => text.push_str(line),
        }
        text.push('\n');
    }
    let sweep = Sweep::from_toml_str(&text, "rig scan", None).unwrap();
    for p in &sweep.points {
        let f = p.case.actuation.heave.frequency;
        assert!(
            (f - p.values[0] * f1).abs() <= 1e-12 * f,
            "{f} against {} F1",
            p.values[0]
        );
        assert_eq!(p.case.analysis.first_natural_frequency, f1);
    }
    let out = scratch("scan");
    let outcomes = run_sweep(
        &sweep,
        &SweepOptions {
            out: out.clone(),
            jobs: 2,
            shard: None,
            retry_failed: false,
            progress: None,
            stop: None,
        },
    )
    .unwrap();
    assert_eq!(outcomes.len(), count);
    let rows = scan_results(&out);
    eprintln!("F1 = {f1} Hz; f/F1, A_tail/A_head (peak-to-peak), (first harmonic):");
    for r in &rows {
        eprintln!("  {:.2}  {:.4}  {:.4}", r.0, r.1, r.2);
    }
    for r in &rows {
        assert!(
            (r.1 - r.2).abs() <= 0.02 * r.1,
            "not settled or not harmonic at f/F1 = {}: {r:?}",
            r.0
        );
    }
    let k = (0..rows.len())
        .max_by(|&a, &b| rows[a].1.total_cmp(&rows[b].1))
        .unwrap();
    assert!(
        (rows[k].0 - 1.0).abs() <= 0.5 * step + 1e-9,
        "the scan peaks at f/F1 = {}, not within {} of 1",
        rows[k].0,
        0.5 * step
    );
    assert!(k > 0 && k + 1 < rows.len(), "the peak is at an end of the scan");
    let ((x0, y0), (x1, y1), (x2, y2)) = (
        (rows[k - 1].0, rows[k - 1].1),
        (rows[k].0, rows[k].1),
        (rows[k + 1].0, rows[k + 1].1),
    );
    // Vertex of the parabola through three equally spaced points.
    let vertex = x1 + 0.5 * (x2 - x1) * (y0 - y2) / (y0 - 2.0 * y1 + y2);
    assert!((x1 - x0 - step).abs() < 1e-9 && (x2 - x1 - step).abs() < 1e-9);
    eprintln!("peak A_tail/A_head = {y1:.4} at f/F1 = {x1}; parabola vertex at f/F1 = {vertex:.4}");
    assert!((vertex - 1.0).abs() < step, "refined peak at f/F1 = {vertex}");
    for i in 0..rows.len() - 1 {
        let rising = rows[i + 1].1 > rows[i].1;
        assert_eq!(
            rising,
            i < k,
            "not a single peak between f/F1 = {} and {}",
            rows[i].0,
            rows[i + 1].0
        );
    }
    let ends = rows[0].1.max(rows[rows.len() - 1].1);
    assert!(y1 > 1.5 * ends, "peak {y1} against the scan's ends {ends}");
    let _ = std::fs::remove_dir_all(&out);
}

/// A heave run stopped inside its analysis window (the tail y samples of the amplitude ratio are in the
/// checkpoint) and resumed writes the same time series and summary as the uninterrupted run, bit for bit
/// (wall and CPU time excepted).
#[test]
fn heave_run_resumed_inside_the_window_is_bit_identical() {
    let text = format!(
        "{}\n",
        RIG.replace("duration = 30.0", "duration = 20.0")
            .replace("window_steps = 320", "window_steps = 400")
            .replace(
                "timeseries_every = 4",
                "timeseries_every = 1\ncheckpoint_every = 20\ncheckpoint_interval = 0.0"
            )
    );
    let case = Case::from_toml_str(&text, "rig resume").unwrap();
    assert_eq!(case.total_steps(), 800);
    let d = scratch("resume");
    let whole = d.join("whole");
    let reference = run_case_with(&case, &run_options(&whole), &RunControl::default()).unwrap();
    assert!(reference.amplitude_ratio.is_some() && reference.amplitude_ratio_harmonic.is_some());

    // Stop once a checkpoint inside the window (steps 401..800) exists.
    let parts = d.join("parts");
    let stop = Arc::new(AtomicBool::new(false));
    let watcher = {
        let (stop, dir) = (stop.clone(), swimfsi::checkpoint::dir_of(&parts));
        std::thread::spawn(move || {
            for _ in 0..600_000 {
                if swimfsi::checkpoint::list(&dir).first().is_some_and(|c| c.0 >= 500) {
                    stop.store(true, Ordering::SeqCst);
                    return;
                }
                std::thread::sleep(std::time::Duration::from_micros(100));
            }
        })
    };
    let first = run_case_with(&case, &run_options(&parts), &RunControl { stop: Some(stop) });
    watcher.join().unwrap();
    match first {
        Err(RunError::Interrupted { step, .. }) => assert!((500..800).contains(&step), "stopped at {step}"),
        other => panic!("expected an interrupted run, got {:?}", other.map(|s| s.steps)),
    }
    let resumed = resume_run(&run_options(&parts), &RunControl::default()).unwrap();
    assert_eq!(resumed.amplitude_ratio, reference.amplitude_ratio);
    assert_eq!(resumed.amplitude_ratio_harmonic, reference.amplitude_ratio_harmonic);
    assert_eq!(
        std::fs::read(whole.join("timeseries.csv")).unwrap(),
        std::fs::read(parts.join("timeseries.csv")).unwrap()
    );
    let without_wall = |dir: &Path| {
        std::fs::read_to_string(dir.join("summary.json"))
            .unwrap()
            .lines()
            .filter(|l| !l.trim_start().starts_with("\"wall_time_s\"") && !l.trim_start().starts_with("\"cpu_time_s\""))
            .collect::<Vec<_>>()
            .join("\n")
    };
    assert_eq!(without_wall(&whole), without_wall(&parts));
    let _ = std::fs::remove_dir_all(&d);
}

/// A swimmer (no heave) has no amplitude ratio.
#[test]
fn only_the_heave_rig_reports_an_amplitude_ratio() {
    let case = Case::from_toml_str(
        "[structure]\nelements = 6\n[numerics]\nduration = 0.05\n[analysis]\nwindow_steps = 20\n",
        "swimmer",
    )
    .unwrap();
    let d = scratch("swimmer");
    let s = run_case_with(&case, &run_options(&d.join("out")), &RunControl::default()).unwrap();
    assert_eq!(s.amplitude_ratio, None);
    assert_eq!(s.amplitude_ratio_harmonic, None);
    let _ = std::fs::remove_dir_all(&d);
}
