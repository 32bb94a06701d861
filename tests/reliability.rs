//! Reliability: checkpoint and restart (bit-identical after SIGKILL and SIGTERM), refused checkpoints,
//! runs that fail loudly, output safety, determinism across runs and thread counts, and parsers that never
//! panic (proptests and the seed corpus in tests/corpus).
//!
//! The run tests spawn the real binary on a tiny case (8 elements, 640 steps, over 300 wake particles so the
//! fast multipole path is exercised); `cargo test --release --test reliability` takes well under a minute.

mod common;

use common::allocations::count_allocations;
use proptest::prelude::*;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::sync::OnceLock;
use std::time::{Duration, Instant};
use swimfsi::Case;
use swimfsi::sweep::{Sweep, SweepError};

const BIN: &str = env!("CARGO_BIN_EXE_swimfsi");

use common::tiny::TINY;

fn scratch(name: &str) -> PathBuf {
    common::scratch::scratch_dir("reliability", name)
}

fn write_case(dir: &Path, text: &str) -> PathBuf {
    let p = dir.join("case-in.toml");
    std::fs::write(&p, text).unwrap();
    p
}

fn spawn(args: &[&str], threads: Option<&str>) -> Child {
    let mut c = Command::new(BIN);
    c.args(args)
        .arg("--quiet")
        .stdout(Stdio::piped())
        .stderr(Stdio::piped());
    if let Some(t) = threads {
        c.env("RAYON_NUM_THREADS", t);
    }
    c.spawn().expect("the swimfsi binary starts")
}

fn run(args: &[&str]) -> Output {
    spawn(args, None).wait_with_output().unwrap()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// `summary.json` without its `wall_time_s` and `cpu_time_s` lines, the fields that differ between runs.
fn summary_without_wall_time(dir: &Path) -> String {
    let text = std::fs::read_to_string(dir.join("summary.json")).unwrap();
    assert!(
        text.contains("\"wall_time_s\"") && text.contains("\"cpu_time_s\""),
        "{text}"
    );
    text.lines()
        .filter(|l| !l.trim_start().starts_with("\"wall_time_s\"") && !l.trim_start().starts_with("\"cpu_time_s\""))
        .collect::<Vec<_>>()
        .join("\n")
}

fn outputs(dir: &Path) -> (Vec<u8>, String) {
    (
        std::fs::read(dir.join("timeseries.csv")).unwrap(),
        summary_without_wall_time(dir),
    )
}

fn assert_same_outputs(a: &Path, b: &Path) {
    let (ca, sa) = outputs(a);
    let (cb, sb) = outputs(b);
    assert!(ca == cb, "timeseries.csv differ: {} vs {} bytes", ca.len(), cb.len());
    assert_eq!(sa, sb, "summary.json differ");
}

/// The uninterrupted reference run of TINY, made once for all tests.
fn reference() -> &'static Path {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let d = scratch("reference");
        let case = write_case(&d, TINY);
        let out = d.join("out");
        let o = run(&["run", case.to_str().unwrap(), "--out", out.to_str().unwrap()]);
        assert!(o.status.success(), "{}", stderr(&o));
        assert!(
            !out.join("checkpoints").exists(),
            "a finished run removes its checkpoints"
        );
        out
    })
}

fn newest_checkpoint(out: &Path) -> Option<usize> {
    swimfsi::checkpoint::list(&swimfsi::checkpoint::dir_of(out))
        .first()
        .map(|c| c.0)
}

/// Waits until `child` has written a checkpoint of step >= `step`; false if it ended first.
fn wait_for_checkpoint(child: &mut Child, out: &Path, step: usize) -> bool {
    let deadline = Instant::now() + Duration::from_secs(120);
    while Instant::now() < deadline {
        if newest_checkpoint(out).is_some_and(|s| s >= step) {
            return true;
        }
        if child.try_wait().unwrap().is_some() {
            return false;
        }
        std::thread::sleep(Duration::from_millis(1));
    }
    panic!("no checkpoint of step {step} within two minutes");
}

/// A small deterministic generator for the kill points (xorshift64*).
struct Rng(u64);
impl Rng {
    fn below(&mut self, n: u64) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_f491_4f6c_dd1d) % n
    }
}

/// Started, then SIGKILLed right after checkpoints at seeded random steps (and so at a random point of the
/// following steps, possibly inside a checkpoint write or a CSV row), resumed each time: the final outputs
/// are those of the uninterrupted run, byte for byte (wall time excepted).
#[test]
fn resume_after_sigkill_at_random_points_is_bit_identical() {
    let d = scratch("sigkill");
    let case = write_case(&d, TINY);
    let out = d.join("out");
    let out_s = out.to_str().unwrap().to_string();
    let mut rng = Rng(0x5eed_cafe_f00d_1234);
    // Three kill points at checkpoint steps (multiples of 40) in the first, second and last third of the run.
    let targets: Vec<usize> = [1, 5, 10].iter().map(|k| 40 * (k + rng.below(4) as usize)).collect();
    let mut kills = 0;
    let mut first = true;
    for &target in &targets {
        let mut child = if first {
            spawn(&["run", case.to_str().unwrap(), "--out", &out_s], None)
        } else {
            spawn(&["run", "--resume", &out_s], None)
        };
        first = false;
        if wait_for_checkpoint(&mut child, &out, target) {
            // Somewhere in the steps after the checkpoint: a few random milliseconds more.
            std::thread::sleep(Duration::from_millis(rng.below(20)));
            child.kill().unwrap();
            kills += 1;
        }
        let status = child.wait().unwrap();
        assert!(!status.success() || out.join("summary.json").exists());
        if out.join("summary.json").exists() {
            break;
        }
        assert!(
            out.join("timeseries.csv.partial").exists(),
            "the killed run left its partial series"
        );
    }
    assert!(kills >= 2, "killed {kills} times at {targets:?}");
    if !out.join("summary.json").exists() {
        let o = run(&["run", "--resume", &out_s]);
        assert!(o.status.success(), "{}", stderr(&o));
    }
    assert_same_outputs(reference(), &out);
    assert!(!out.join("timeseries.csv.partial").exists());
}

/// Runs TINY into `out` and stops it with SIGTERM once a checkpoint of step >= `step` exists.
fn interrupted_run(d: &Path, out: &Path, step: usize) -> Output {
    let case = write_case(d, TINY);
    let mut child = spawn(&["run", case.to_str().unwrap(), "--out", out.to_str().unwrap()], None);
    assert!(
        wait_for_checkpoint(&mut child, out, step),
        "run ended before step {step}"
    );
    // SAFETY: kill(2) on our own child's pid, which it still is (not yet waited for).
    let rc = unsafe { libc::kill(child.id() as libc::pid_t, libc::SIGTERM) };
    assert_eq!(rc, 0);
    child.wait_with_output().unwrap()
}

/// SIGTERM: the run finishes its step, checkpoints, keeps the partial series, says how to continue and
/// exits with 130; resuming gives the uninterrupted run's outputs.
#[test]
fn sigterm_checkpoints_and_resume_is_bit_identical() {
    let d = scratch("sigterm");
    let out = d.join("out");
    let o = interrupted_run(&d, &out, 80);
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(130), "{e}");
    assert!(e.contains("interrupted at step") && e.contains("--resume"), "{e}");
    assert!(out.join("timeseries.csv").exists(), "the partial series is in place");
    assert!(!out.join("summary.json").exists());
    let step = newest_checkpoint(&out).unwrap();
    assert!(e.contains(&format!("interrupted at step {step} of 640")), "{e}");
    // The diagnostics of a segment that failed after that checkpoint (a swimfsi since fixed, say) do not
    // outlive a resume that carries on past it.
    std::fs::write(out.join("failure.json"), "{}").unwrap();
    let o = run(&["run", "--resume", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        !out.join("failure.json").exists(),
        "a stale failure.json beside the finished run"
    );
    assert_same_outputs(reference(), &out);
    // A finished run is not resumed again.
    let o = run(&["run", "--resume", out.to_str().unwrap()]);
    assert!(
        !o.status.success() && stderr(&o).contains("already finished"),
        "{}",
        stderr(&o)
    );
}

/// A sweep killed while a point runs continues that point from its checkpoint when run again, and the
/// point's outputs are those of the uninterrupted run.
#[test]
fn a_killed_sweep_resumes_its_point_from_the_checkpoint() {
    let d = scratch("sweep");
    let case = write_case(&d, TINY);
    let sweep = d.join("sweep.toml");
    std::fs::write(
        &sweep,
        format!(
            "[sweep]\nbase = \"{}\"\n[[sweep.parameter]]\nkey = \"structure.damping\"\nvalues = [0.005]\n",
            case.file_name().unwrap().to_string_lossy()
        ),
    )
    .unwrap();
    let out = d.join("out");
    let args = [
        "sweep",
        sweep.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--jobs",
        "1",
    ];
    let mut child = spawn(&args, None);
    let point = |out: &Path| {
        std::fs::read_dir(out.join("points"))
            .ok()
            .and_then(|mut e| e.next())
            .and_then(|e| e.ok())
            .map(|e| e.path())
    };
    let deadline = Instant::now() + Duration::from_secs(120);
    while point(&out).is_none_or(|p| newest_checkpoint(&p).is_none_or(|s| s < 200)) {
        assert!(Instant::now() < deadline && child.try_wait().unwrap().is_none());
        std::thread::sleep(Duration::from_millis(1));
    }
    child.kill().unwrap();
    child.wait().unwrap();
    let p = point(&out).unwrap();
    assert!(!p.join("summary.json").exists());
    let o = run(&args);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(!p.join("checkpoints").exists());
    // The point's case is TINY itself (its damping is the default), so its outputs are the reference's.
    assert_same_outputs(reference(), &p);
}

fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap().flatten() {
        let p = e.path();
        if p.is_dir() {
            copy_dir(&p, &to.join(e.file_name()));
        } else {
            std::fs::copy(&p, to.join(e.file_name())).unwrap();
        }
    }
}

/// A damaged newest checkpoint is skipped for the older one (with a warning) and the result is still exact;
/// with every checkpoint damaged, of another format version or of another case the resume is refused with
/// the reason and nothing in the directory changes.
#[test]
fn damaged_foreign_and_other_version_checkpoints_are_refused() {
    let d = scratch("damaged");
    let base = d.join("base");
    let o = interrupted_run(&d, &base, 120);
    assert_eq!(o.status.code(), Some(130), "{}", stderr(&o));
    let ckpts = |dir: &Path| swimfsi::checkpoint::list(&swimfsi::checkpoint::dir_of(dir));
    assert_eq!(ckpts(&base).len(), 2, "the newest two are kept");

    let flip = |p: &Path, at: usize, value: Option<u8>| {
        let mut b = std::fs::read(p).unwrap();
        let i = at.min(b.len() - 1);
        b[i] = value.unwrap_or(b[i] ^ 0x01);
        std::fs::write(p, b).unwrap();
    };

    // Newest damaged: fall back to the older, exactly.
    let one = d.join("one");
    copy_dir(&base, &one);
    let c = ckpts(&one);
    flip(&c[0].1, 1000, None);
    let o = run(&["run", "--resume", one.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("damaged"),
        "warns about the skipped file: {}",
        stderr(&o)
    );
    assert_same_outputs(reference(), &one);

    let refused = |dir: &Path, expect: &[&str]| {
        let before = std::fs::read(dir.join("timeseries.csv")).unwrap();
        let o = run(&["run", "--resume", dir.to_str().unwrap()]);
        let e = stderr(&o);
        assert!(!o.status.success(), "{e}");
        for x in expect {
            assert!(e.contains(x), "missing {x:?} in {e}");
        }
        assert_eq!(
            std::fs::read(dir.join("timeseries.csv")).unwrap(),
            before,
            "series untouched"
        );
        assert!(!dir.join("summary.json").exists());
    };

    // All damaged (a payload byte, a truncation).
    let all = d.join("all");
    copy_dir(&base, &all);
    let c = ckpts(&all);
    flip(&c[0].1, 2000, None);
    let b = std::fs::read(&c[1].1).unwrap();
    std::fs::write(&c[1].1, &b[..b.len() - 3]).unwrap();
    refused(&all, &["no usable checkpoint", "checksum", "damaged"]);

    // Another format version: the one after this build's.
    let ver = d.join("version");
    copy_dir(&base, &ver);
    let newer = swimfsi::checkpoint::FORMAT_VERSION + 1;
    for (_, p) in ckpts(&ver) {
        flip(&p, 8, Some(newer as u8));
    }
    let expected = format!(
        "format version {newer}, this build reads only version {}",
        swimfsi::checkpoint::FORMAT_VERSION
    );
    refused(&ver, &[&expected]);

    // Another case.
    let other = d.join("other");
    copy_dir(&base, &other);
    let text = std::fs::read_to_string(other.join("case.toml")).unwrap();
    let changed = text.replacen("damping = 0.005", "damping = 0.006", 1);
    assert_ne!(text, changed);
    std::fs::write(other.join("case.toml"), changed).unwrap();
    refused(&other, &["written for another case"]);

    // A time series that is not the one the checkpoint recorded.
    let csv = d.join("csv");
    copy_dir(&base, &csv);
    flip(&csv.join("timeseries.csv"), 500, Some(b'#'));
    refused(&csv, &["timeseries.csv", "not those the checkpoint recorded"]);
}

/// Same case, same bytes: twice, and with one and two rayon threads.
#[test]
fn outputs_are_identical_across_runs_and_thread_counts() {
    let d = scratch("determinism");
    let case = write_case(&d, TINY);
    for threads in ["1", "2"] {
        let out = d.join(format!("t{threads}"));
        let o = spawn(
            &["run", case.to_str().unwrap(), "--out", out.to_str().unwrap()],
            Some(threads),
        )
        .wait_with_output()
        .unwrap();
        assert!(o.status.success(), "{}", stderr(&o));
        assert_same_outputs(reference(), &out);
    }
    let wake: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(reference().join("summary.json")).unwrap()).unwrap();
    assert!(
        wake["wake_particles"].as_u64().unwrap() > 300,
        "the fast summation's tree is in use"
    );
}

/// A case built to fail: it ends non-zero with the diagnostic named `kind`, `failure.json` saying what,
/// where and the state, the partial time series up to the last good step, and no summary.json.
fn assert_fails(name: &str, case: &str, kind: &str, message: &str) {
    let d = scratch(name);
    let p = write_case(&d, case);
    let out = d.join("out");
    let o = run(&["run", p.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(1), "{e}");
    // `message` and `kind` may list alternatives separated by `|`.
    assert!(
        message.split('|').any(|m| e.contains(m)),
        "{name}: expected {message:?} in {e}"
    );
    assert!(e.contains("failure.json") && e.contains("no summary.json"), "{e}");
    assert!(!out.join("summary.json").exists());
    let f: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("failure.json")).unwrap()).unwrap();
    assert!(
        kind.split('|').any(|k| f["kind"] == k),
        "{name}: expected kind {kind:?}: {f}"
    );
    let step = f["step"].as_u64().unwrap() as usize;
    assert!(step >= 1);
    assert!(message.split('|').any(|m| f["error"].as_str().unwrap().contains(m)));
    assert_eq!(f["nodes"]["x"].as_array().unwrap().len(), 9);
    let c = Case::from_toml_str(case, name).unwrap();
    let csv = std::fs::read_to_string(out.join("timeseries.csv")).unwrap();
    // Header, then steps 0 ..= step - 1 (the failing step is not recorded).
    assert_eq!(csv.lines().count(), step + 1, "{name}");
    let last_t: f64 = csv.lines().last().unwrap().split(',').next().unwrap().parse().unwrap();
    assert!((last_t - (step - 1) as f64 * c.numerics.dt).abs() < 1e-9 * c.numerics.duration);
    if step > 1 {
        assert!((f["last_observation"]["t"].as_f64().unwrap() - last_t).abs() < 1e-12);
    }
    assert!(!out.join("timeseries.csv.partial").exists());
}

const FAIL_BASE: &str = "[structure]\nelements = 8\n[analysis]\nwindow_steps = 8\n[output]\ntimeseries_every = 1\n";

#[test]
fn an_absurd_feedback_gain_stretches_the_body() {
    // chi = 1e4 N m^2 against EI = 30 N m^2: the feedback moment pulls the body past its axial penalty.
    let case = format!("{FAIL_BASE}[numerics]\nduration = 0.8\n[actuation.feedback]\ndelay = 0.1\ngain = 1e4\n");
    assert_fails("gain", &case, "stretched", "the body stretched");
}

#[test]
fn a_tiny_stiffness_under_feedback_loses_the_structural_newton() {
    // EI = 0.01 N m^2 < chi = 7.5: a negative effective stiffness; the shape runs away until the coupled
    // solve fails, by structural Newton non-convergence, a singular Newton matrix or fluid and structure no
    // longer agreeing, depending on the path.
    let case = FAIL_BASE.replace("elements = 8\n", "elements = 8\nbending_stiffness = 0.01\n")
        + "[numerics]\nduration = 0.8\n[actuation.feedback]\ndelay = 0.1\n";
    assert_fails(
        "soft",
        &case,
        "newton_not_converged|structure|coupling_not_converged",
        "structural Newton did not converge|singular structural matrix|coupling did not converge",
    );
}

#[test]
fn a_far_too_large_step_on_a_passive_body_creates_energy() {
    // A strongly bent passive body released in still water must lose energy; dt = 0.08 s (64 times the
    // default) with the energy-conserving trapezoidal rule makes it gain some in its first step. (Such a dt
    // is refused before the run unless allowed: 1.8 steps per period of the third mode.)
    let case = format!(
        "{FAIL_BASE}[actuation]\nkind = \"none\"\n[initial]\ncurvature = 3.0\n\
         [numerics]\ndt = 0.08\nduration = 1.6\nbossak_alpha = 0.0\nallow_under_resolved = true\n"
    );
    assert_fails("bigdt", &case, "energy_growth", "a passive body gained energy");
}

#[test]
fn a_wake_blown_back_over_the_body_is_caught() {
    // The heave rig in a stream from tail to head: the particles shed at the tail are carried back along the
    // body. With neither absorption nor mirroring one crosses it and the health check stops the run ... (a
    // core of 0.08 panels: the default 0.0025 m is 0.02 of these 8 elements' panels, and with it the
    // particles sliding along the body pull it apart, which the stretch check catches)
    let case = format!(
        "{FAIL_BASE}[actuation]\nkind = \"heave\"\n[fluid]\nstream_velocity = [-1.0, 0.0]\n[numerics]\nduration = 0.5\n\
         [wake]\ncore_radius = 0.01\n"
    );
    assert_fails(
        "blown-back",
        &format!("{case}reflect_crossings = false\nabsorb_distance = 0.0\n"),
        "wake_crossed_body",
        "crossed body panel",
    );
    let finishes = |name: &str, case: &str| -> serde_json::Value {
        let d = scratch(name);
        let p = write_case(&d, case);
        let out = d.join("out");
        let o = run(&["run", p.to_str().unwrap(), "--out", out.to_str().unwrap()]);
        assert!(o.status.success(), "{}", stderr(&o));
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap()
    };
    // ... mirrored, every crossing particle is sent back, counted, and the run finishes ...
    let s = finishes("blown-back-mirrored", &format!("{case}absorb_distance = 0.0\n"));
    assert!(s["wake_reflections"].as_u64().unwrap() > 0, "{s}");
    // ... and with the default absorption the particles join the body before they cross it.
    let s = finishes("blown-back-absorbed", &case);
    assert!(s["wake_absorbed"].as_u64().unwrap() > 0, "{s}");
    assert_eq!(s["wake_reflections"].as_u64().unwrap(), 0, "{s}");
}

/// The health checks are quiet on healthy runs: the reference swimmer and a strongly bent passive body at
/// the default step finish.
#[test]
fn healthy_runs_pass_the_checks() {
    let _ = reference();
    let d = scratch("healthy");
    let case =
        format!("{FAIL_BASE}[actuation]\nkind = \"none\"\n[initial]\ncurvature = 3.0\n[numerics]\nduration = 0.3\n");
    let p = write_case(&d, &case);
    let out = d.join("out");
    let o = run(&["run", p.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
}

/// The coupled step, health checks included, allocates nothing once the simulation is built (counted on this
/// thread; the direct wake sum keeps the work on it).
#[test]
fn the_checked_step_allocates_nothing() {
    let case = Case::from_toml_str(&format!("{TINY}[wake]\nsummation = \"direct\"\n"), "t").unwrap();
    let mut sim = swimfsi::sim::Simulation::new(&case).unwrap();
    for _ in 0..5 {
        sim.step().unwrap();
    }
    let allocations = count_allocations(|| {
        for _ in 0..50 {
            sim.step().unwrap();
        }
    });
    assert_eq!(allocations, 0, "allocations in 50 steps");
}

/// A particle carried across a panel by one step is caught; one that stays on its side is not.
#[test]
fn a_wake_particle_crossing_the_body_is_detected() {
    use swimfsi::fluid::{BodyKinematics, PanelMethod};
    use swimfsi::wake::Particles;
    let case = Case::default();
    let n = 9;
    let x: Vec<f64> = (0..n).map(|i| i as f64 / (n - 1) as f64).collect();
    let zero = vec![0.0; n];
    let crossing = |lift: f64| {
        let mut f = PanelMethod::from_case(&case, n, 16);
        f.start(
            0.0,
            &BodyKinematics {
                x: &x,
                y: &zero,
                u: &zero,
                v: &zero,
            },
        )
        .unwrap();
        // A weak particle 1 mm above the middle of panel 3, nearly at rest.
        let mut p = Particles::default();
        p.push(0.44, 0.001, 1e-9);
        f.set_wake(&p);
        // The body jumps up by `lift` within the step (a very large step or a very fast body).
        let y = vec![lift; n];
        let v = vec![lift / 0.01; n];
        f.solve(
            0.01,
            0.01,
            &BodyKinematics {
                x: &x,
                y: &y,
                u: &zero,
                v: &v,
            },
        )
        .unwrap();
        f.wake_crossing(1)
    };
    let c = crossing(0.003).expect("the body passed the particle");
    assert_eq!((c.panel, c.particle), (3, 0));
    assert!(crossing(0.0005).is_none(), "below the particle: no crossing");
}

/// A directory holding a previous run (finished or failed) is refused without --force; --force clears every
/// result file of the old run, checkpoints and failure.json included.
#[test]
fn previous_results_are_not_overwritten_without_force() {
    let d = scratch("force");
    let bad = write_case(
        &d,
        &format!("{FAIL_BASE}[numerics]\nduration = 0.1\n[actuation.feedback]\ndelay = 0.05\ngain = 1e4\n"),
    );
    let out = d.join("out");
    let o = run(&["run", bad.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    assert!(!o.status.success());
    assert!(out.join("failure.json").exists());
    std::fs::create_dir_all(out.join("checkpoints")).unwrap();
    let good = d.join("good.toml");
    std::fs::write(
        &good,
        format!("{FAIL_BASE}[numerics]\nduration = 0.02\n[actuation.feedback]\ndelay = 0.0\n"),
    )
    .unwrap();
    let o = run(&["run", good.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("already holds results"), "{}", stderr(&o));
    assert!(out.join("failure.json").exists(), "nothing was removed");
    let o = run(&["run", good.to_str().unwrap(), "--out", out.to_str().unwrap(), "--force"]);
    assert!(o.status.success(), "{}", stderr(&o));
    for gone in ["failure.json", "checkpoints", "timeseries.csv.partial"] {
        assert!(!out.join(gone).exists(), "{gone} left over");
    }
    assert!(out.join("summary.json").exists());
    // No temporary files of the atomic writes are left behind.
    for e in std::fs::read_dir(&out).unwrap().flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        assert!(!name.ends_with(".tmp"), "{name}");
    }
}

fn corpus(kind: &str) -> Vec<(PathBuf, String)> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/corpus").join(kind);
    let mut files: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .map(|p| {
            let t = std::fs::read_to_string(&p).unwrap();
            (p, t)
        })
        .collect();
    files.sort();
    files
}

/// Every corpus file goes through both parsers without panicking; valid files are accepted by their own
/// parser, invalid ones refused with an error naming the key of their `# expect:` line.
#[test]
fn corpus_files_parse_or_name_the_key() {
    let mut checked = 0;
    for kind in ["case", "sweep"] {
        let files = corpus(kind);
        assert!(files.len() >= 10, "{kind} corpus has {} files", files.len());
        for (path, text) in files {
            let name = path.file_name().unwrap().to_string_lossy().into_owned();
            let dir = path.parent();
            let as_case = Case::from_toml_str(&text, &name).map(|_| ()).map_err(|e| e.to_string());
            let as_sweep = Sweep::from_toml_str(&text, &name, dir)
                .map(|_| ())
                .map_err(|e| e.to_string());
            let own = if kind == "case" { as_case } else { as_sweep };
            if name.starts_with("valid-") {
                assert!(own.is_ok(), "{name}: {own:?}");
            } else {
                assert!(name.starts_with("invalid-"), "{name}: name it valid-* or invalid-*");
                let expect = text
                    .lines()
                    .next()
                    .and_then(|l| l.strip_prefix("# expect: "))
                    .unwrap_or_else(|| panic!("{name}: first line must be `# expect: KEY`"));
                let e = own.expect_err(&name);
                assert!(e.contains(expect), "{name}: expected {expect:?} in {e}");
            }
            checked += 1;
        }
    }
    assert!(checked >= 25);
}

/// A small valid sweep to mutate (two parameters, four points).
const SWEEP: &str = r#"[sweep]
[[sweep.parameter]]
key = "actuation.feedback.delay_over_t1"
start = 0.5
stop = 1.0
count = 2
[[sweep.parameter]]
key = "structure.damping"
values = [0.005, 0.01]
[case]
numerics.duration = 30.0
structure.elements = 10
"#;

proptest! {
    #![proptest_config(ProptestConfig { cases: 40_000, failure_persistence: None, ..ProptestConfig::default() })]

    /// Arbitrary text never panics the sweep parser.
    #[test]
    fn sweep_parser_never_panics_on_arbitrary_text(text in "\\PC{0,200}") {
        if let Err(e) = Sweep::from_toml_str(&text, "fuzz", None) {
            prop_assert!(!e.to_string().is_empty());
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 20_000, failure_persistence: None, ..ProptestConfig::default() })]

    /// A valid sweep with one line replaced by junk or one value by an extreme number never panics, and a
    /// refusal names the file.
    #[test]
    fn mutated_valid_sweeps_never_panic(
        line in 0usize..16,
        junk in "[a-z_\\.=\\[\\]\" 0-9eE+-]{0,30}",
        value in prop_oneof![
            Just(f64::NAN), Just(f64::INFINITY), Just(-1e308), Just(0.0), Just(-1.0), Just(1e12), Just(3e5),
            any::<f64>()
        ],
        replace_value in any::<bool>(),
    ) {
        let mut lines: Vec<String> = SWEEP.lines().map(str::to_string).collect();
        let i = line % lines.len();
        if replace_value {
            if let Some((key, _)) = lines[i].split_once('=') {
                let v = if key.trim() == "count" { format!("{}", value.abs().min(1e18) as u64) } else { format!("{value:?}") };
                lines[i] = format!("{key}= {v}");
            }
        } else {
            lines[i] = junk;
        }
        match Sweep::from_toml_str(&lines.join("\n"), "fuzz", None) {
            Ok(s) => prop_assert!(!s.points.is_empty() && s.points.len() <= swimfsi::sweep::MAX_POINTS),
            Err(SweepError::Io { path, .. }) => prop_assert!(!path.is_empty()),
            Err(e) => prop_assert!(e.to_string().contains("fuzz")),
        }
    }
}
