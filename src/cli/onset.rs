//! `swimfsi onset [CASE] --out DIR`: the linear stability of the case's straight body under its delayed
//! curvature feedback ([`crate::onset`]) over a grid of tau/T1, gain and damping; the files are those of
//! [`crate::viz::onset`]. Every option is checked before any work starts.

use crate::Case;
use crate::onset::calibration::Calibration;
use crate::onset::measure::{MeasureError, MeasureSpec};
use crate::onset::request::{DEFAULT_MODES, DEFAULT_WAKE_PANELS, MAX_WAKE_PANELS, MIN_WAKE_PANELS};
use crate::onset::roots::COUPLING_NEGLIGIBLE;
use crate::onset::wake::WakeTable;
use crate::onset::{LinearModel, OnsetChart, OnsetError, OnsetRequest, OnsetSpec, Root, TauGrid, delay_steps_of};
use crate::viz::onset::write_onset;
use anyhow::bail;
use std::path::PathBuf;

/// Flags of `swimfsi onset`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Case file (TOML); without one, the embedded default (the Fig. 2 swimmer).
    pub case: Option<PathBuf>,
    /// Output directory.
    #[arg(long)]
    pub out: PathBuf,
    /// Delays tau/T1 as FROM:TO:STEP (inclusive), 0 <= FROM < TO <= 100, STEP >= 1e-9.
    #[arg(long, default_value = "0.02:3:0.01", allow_hyphen_values = true)]
    pub tau_over_t1: String,
    /// Feedback gains chi, comma separated (default: the case's actuation.feedback.gain).
    #[arg(long, value_delimiter = ',', allow_negative_numbers = true)]
    pub gain: Option<Vec<f64>>,
    /// Kelvin–Voigt coefficients eta (s), comma separated (default: the case's structure.damping).
    #[arg(long, value_delimiter = ',', allow_negative_numbers = true)]
    pub damping: Option<Vec<f64>>,
    /// Bending modes in the model (their rows in onset.csv): 1 up to the discretisation's count.
    #[arg(long, default_value_t = DEFAULT_MODES)]
    pub modes: usize,
    /// Swimming speed U (m/s) of the wake's share (growth_rate_wake_per_s): 0 is the onset at rest, where the
    /// linearised wake adds nothing; a swimming state's V-bar asks whether it is stable.
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    pub speed: f64,
    /// Panels of the wake's frequency-domain panel model (10 to 1000; used only with --speed above 0).
    #[arg(long, default_value_t = DEFAULT_WAKE_PANELS)]
    pub wake_panels: usize,
    /// Overwrite the files of a previous `swimfsi onset` in --out.
    #[arg(long)]
    pub force: bool,
    /// Also measure the growth rates on the nonlinear solver at these delays tau/T1 (comma separated): a
    /// few-second run from a small bend shaped like each seeded mode, for each damping, at the one gain
    /// (measure.csv, passive.csv; about 11 CPU seconds a run of 8 s of the default case, in parallel over
    /// RAYON_NUM_THREADS).
    #[arg(long, value_delimiter = ',')]
    pub measure: Option<Vec<f64>>,
    /// Modes seeded by --measure, comma separated (1-based).
    #[arg(long, value_delimiter = ',', default_value = "1,2")]
    pub measure_modes: Vec<usize>,
    /// Simulated time of each --measure run (s), in (2, 20].
    #[arg(long, default_value_t = 8.0)]
    pub measure_duration: f64,
    /// Skip --measure's free-decay runs (gain 0) and their calibrated prediction.
    #[arg(long)]
    pub no_calibration: bool,
    /// Chart with the solver's own fluid loading at rest: first a free-decay run of each mode at each damping
    /// (8 s each, about 11 CPU seconds for the default case, in parallel over RAYON_NUM_THREADS), its
    /// measured rate and frequency put into the mode's row of the model (calibration.csv).
    #[arg(long)]
    pub calibrate: bool,
}

/// Parses FROM:TO:STEP into the grid of [`TauGrid::delays`], the errors naming the option.
fn parse_range(text: &str) -> anyhow::Result<Vec<f64>> {
    let allowed = "FROM:TO:STEP with 0 <= FROM < TO and STEP > 0, e.g. 0.02:3:0.01";
    let parts: Vec<&str> = text.split(':').collect();
    let values: Option<Vec<f64>> = (parts.len() == 3)
        .then(|| parts.iter().map(|p| p.trim().parse::<f64>().ok()).collect())
        .flatten();
    let Some([from, to, step]) = values.as_deref().map(|v| [v[0], v[1], v[2]]) else {
        bail!("--tau-over-t1 {text:?}: not three numbers; allowed: {allowed}");
    };
    TauGrid { from, to, step }.delays().map_err(|e| match e {
        OnsetError::Grid { rule, .. } => anyhow::anyhow!("--tau-over-t1 {text:?}: {rule}"),
        other => other.into(),
    })
}

pub fn run(a: &Args) -> anyhow::Result<()> {
    run_claimed(a, |case| {
        crate::io::claim_output_dir(&a.out, "onset", &crate::run::case_id(case), a.force)
    })
}

/// `swimfsi onset` with `claim` in place of its own claim of `--out` (made once every option is checked):
/// `reproduce onset` has claimed the directory already, for the figures' contract.
pub fn run_claimed(a: &Args, claim: impl FnOnce(&Case) -> Result<(), crate::io::OutputError>) -> anyhow::Result<()> {
    let case = Case::load(a.case.as_deref())?;
    let request = OnsetRequest {
        tau_over_t1: parse_range(&a.tau_over_t1)?,
        gain: a.gain.clone(),
        damping: a.damping.clone(),
        modes: a.modes,
        speed: a.speed,
        wake_panels: a.wake_panels,
        calibrate: a.calibrate,
    };
    let (spec, mut model) = request.prepare(&case).map_err(|e| refusal(a, e))?;
    let measure = match &a.measure {
        Some(delays) => Some(measure_spec(a, &case, &spec, delays)?),
        None => None,
    };
    claim(&case)?;

    if a.calibrate {
        eprintln!(
            "calibrating on the nonlinear solver: {} free-decay runs of {} s ...",
            spec.damping.len() * model.modes(),
            crate::onset::calibration::DURATION_S
        );
    }
    let start = std::time::Instant::now();
    request.calibrate(&case, &spec, &mut model)?;
    let calibration_seconds = start.elapsed().as_secs_f64();
    let start = std::time::Instant::now();
    let wake = request.wake_table(&case, &model);
    let chart = OnsetChart::compute(&model, &spec, wake.as_ref())?;
    let chart_seconds = start.elapsed().as_secs_f64();
    let point = CasePoint::of(&case, &model, wake.as_ref())?;
    let json = serde_json::json!({
        "case": a.case.as_ref().map_or("(default)".to_string(), |c| c.display().to_string()),
        "spec": &spec,
        "model": {
            "modes": model.modes(),
            "frequencies_hz": &model.frequencies_hz,
            "bending_stiffness": model.bending_stiffness,
            "projection": &model.projection,
            "method": "fluid-loaded modes of the case's discretisation (added mass of the straight body); \
                       Kelvin-Voigt damping and the feedback's generalised force (natural-spline curvature, \
                       element active-moment work) projected on them; rightmost roots by Newton on the \
                       characteristic branches; the wake's share (at speed > 0) from a frequency-domain \
                       lumped-vortex panel model with a planar wake, by p-k iteration; no friction drag, linear",
            "calibration": &model.calibration,
        },
        "case_point": point.json(),
        "chart_seconds": chart_seconds,
        "calibration_seconds": calibration_seconds,
    });
    let pictures = write_onset(&chart, json, &a.out)?;
    if let Some(c) = &model.calibration {
        let text = crate::onset::measure::passive_csv(&c.passive);
        crate::io::write_atomic(&a.out.join("calibration.csv"), text.as_bytes())?;
        print_calibration(c, calibration_seconds, &a.out);
    }
    print_model(&model, point.coupling);
    point.print(a.speed);
    println!(
        "chart: {} damping x {} gain x {} delays x {} modes in {chart_seconds:.2} s -> {}/{{onset.csv, windows.csv, \
         onset.json}}, {} pictures in {}/plots",
        spec.damping.len(),
        spec.gain.len(),
        spec.tau_over_t1.len(),
        model.modes(),
        a.out.display(),
        pictures.len(),
        a.out.display()
    );
    if let Some(spec) = &measure {
        measure_and_print(&case, spec, &a.out)?;
    }
    Ok(())
}

/// A refusal of [`OnsetRequest::prepare`] in the command line's words: the option, the value, the rule.
fn refusal(a: &Args, e: OnsetError) -> anyhow::Error {
    match e {
        OnsetError::Modes { available, .. } => {
            anyhow::anyhow!(
                "--modes {}: allowed: 1..={available} (the case's bending modes)",
                a.modes
            )
        }
        OnsetError::WakePanels { .. } => anyhow::anyhow!(
            "--wake-panels {}: allowed: {MIN_WAKE_PANELS} to {MAX_WAKE_PANELS} (with --speed above 0)",
            a.wake_panels
        ),
        // The case's own dt and F1 are checked with the case; the others are options.
        OnsetError::Parameter {
            argument, value, rule, ..
        } if !matches!(argument, "dt" | "first_natural_frequency") => {
            anyhow::anyhow!("--{} {value}: allowed: {rule}", argument.replace('_', "-"))
        }
        refused @ (OnsetError::Heave
        | OnsetError::UnderResolved(_)
        | OnsetError::CalibrationRuns { .. }
        | OnsetError::Parameter { .. }
        | OnsetError::NoValues { .. }
        | OnsetError::TooManyPoints { .. }) => refused.into(),
        other => anyhow::Error::from(other).context("the linear model of the straight body"),
    }
}

/// `--measure`'s runs, checked against the chart's `spec` (one gain) and the case before any work.
fn measure_spec(a: &Args, case: &Case, spec: &OnsetSpec, delays: &[f64]) -> anyhow::Result<MeasureSpec> {
    if spec.gain.len() != 1 {
        bail!(
            "--measure with --gain {}: one gain at a time (measure.csv's rows are per damping, delay and mode); allowed: a single --gain",
            spec.gain.iter().map(|g| g.to_string()).collect::<Vec<_>>().join(",")
        );
    }
    if let Some(m) = a.measure_modes.iter().find(|&&m| m > a.modes) {
        bail!(
            "--measure-modes {m}: allowed: 1..={} (the --modes of the model)",
            a.modes
        );
    }
    let measure = MeasureSpec {
        gain: Some(spec.gain[0]),
        damping: spec.damping.clone(),
        delays_over_t1: delays.to_vec(),
        modes: a.measure_modes.clone(),
        duration_s: a.measure_duration,
        calibrate: !a.no_calibration,
    };
    measure.check(case).map_err(|e| {
        let option = |argument: &'static str| match argument {
            "delays_over_t1" => "--measure",
            "modes" => "--measure-modes",
            "duration_s" => "--measure-duration",
            "gain" => "--gain",
            "damping" => "--damping",
            other => other,
        };
        match e {
            MeasureError::Parameter { argument, value, rule } => {
                anyhow::anyhow!("{} {value}: allowed: {rule}", option(argument))
            }
            MeasureError::NoValues { argument } => anyhow::anyhow!("{}: no value given", option(argument)),
            other => other.into(),
        }
    })?;
    Ok(measure)
}

/// The case's own point: its eta, chi and delay (in the steps its run uses), and each mode's rightmost
/// root there, with the wake's share when the chart has it.
struct CasePoint {
    eta: f64,
    chi: f64,
    steps: usize,
    tau: f64,
    first_natural_frequency: f64,
    roots: Vec<Option<Root>>,
    with_wake: Option<Vec<Option<Root>>>,
    /// The modal system's largest relative off-diagonal entry there ([`crate::onset::ModalDde::coupling`]).
    coupling: f64,
    /// Whether the model is calibrated at the case's eta (None: not calibrated at all).
    calibrated: Option<bool>,
}

impl CasePoint {
    fn of(case: &Case, model: &LinearModel, wake: Option<&WakeTable>) -> Result<CasePoint, OnsetError> {
        let f1 = case.analysis.first_natural_frequency;
        let (eta, chi) = (case.structure.damping, case.actuation.feedback.gain);
        let steps = case
            .delay_steps()
            .unwrap_or_else(|| delay_steps_of(case.actuation.feedback.delay * f1, f1, case.numerics.dt));
        let tau = steps as f64 * case.numerics.dt;
        let sys = model.system(eta, chi, tau);
        let roots = sys.rightmost_per_mode()?;
        let with_wake = wake.map(|w| crate::onset::wake::rightmost_with_wake(&sys, w, &roots));
        Ok(CasePoint {
            eta,
            chi,
            steps,
            tau,
            first_natural_frequency: f1,
            roots,
            with_wake,
            coupling: sys.coupling(),
            calibrated: (model.calibration.as_ref()).map(|c| c.passive.iter().any(|p| p.eta == eta)),
        })
    }

    /// onset.json's `case_point`.
    fn json(&self) -> serde_json::Value {
        serde_json::json!({
            "eta": self.eta, "chi": self.chi, "tau_steps": self.steps, "tau_s": self.tau,
            "tau_over_t1": self.tau * self.first_natural_frequency, "calibrated": self.calibrated,
            "modes": self.roots.iter().enumerate().map(|(n, r)| {
                let w = self.with_wake.as_ref().map_or(*r, |w| w[n]);
                serde_json::json!({
                    "mode": n + 1,
                    "growth_rate_per_s": r.map(|r| r.growth_rate()),
                    "frequency_hz": r.map(|r| r.frequency_hz()),
                    "growth_rate_wake_per_s": w.map(|r| r.growth_rate()),
                    "frequency_wake_hz": w.map(|r| r.frequency_hz()),
                })
            }).collect::<Vec<_>>(),
        })
    }

    /// The first three modes' roots on standard output; `speed` (m/s) that of the wake's share.
    fn print(&self, speed: f64) {
        println!(
            "the case's point: eta = {} s, chi = {}, tau = {} steps = {} s (tau/T1 = {:.4}):",
            self.eta,
            self.chi,
            self.steps,
            self.tau,
            self.tau * self.first_natural_frequency
        );
        if self.calibrated == Some(false) {
            println!("  (not calibrated: the case's eta is not among --damping, so these are the model's roots)");
        }
        for (n, r) in self.roots.iter().enumerate().take(3) {
            let Some(r) = r else { continue };
            println!(
                "  mode {}: growth rate {:+.4} 1/s at {:.4} Hz (T/T1 = {:.3})",
                n + 1,
                r.growth_rate(),
                r.frequency_hz(),
                self.first_natural_frequency / r.frequency_hz()
            );
            if let Some(w) = self.with_wake.as_ref().and_then(|w| w[n]) {
                println!(
                    "          with the wake at U = {speed} m/s: {:+.4} 1/s at {:.4} Hz",
                    w.growth_rate(),
                    w.frequency_hz()
                );
            }
        }
    }
}

/// The model's modes and how its feedback projects on them, on standard output; `coupling` the modal
/// system's at the case's point, which decides whether the roots are solved mode by mode.
fn print_model(model: &LinearModel, coupling: f64) {
    let p = &model.projection;
    println!(
        "fluid-loaded modes: {} Hz; feedback projection G EI / omega^2 - 1 up to {:.1e}, off-diagonal {:.1e} \
         (modes {} and {}): solved {}",
        model
            .frequencies_hz
            .iter()
            .map(|f| format!("{f:.3}"))
            .collect::<Vec<_>>()
            .join(", "),
        p.feedback_diagonal_ratio
            .iter()
            .map(|r| (r - 1.0).abs())
            .fold(0.0, f64::max),
        p.feedback_coupling,
        p.feedback_coupling_modes.0,
        p.feedback_coupling_modes.1,
        match coupling > COUPLING_NEGLIGIBLE {
            true => "with the modes coupled",
            false => "mode by mode",
        }
    );
}

/// The calibration's free decays on standard output.
fn print_calibration(c: &Calibration, seconds: f64, out: &std::path::Path) {
    println!(
        "calibrated in {seconds:.0} s -> {}/calibration.csv; measured (model) per mode, 1/s at Hz:",
        out.display()
    );
    let f = |v: Option<f64>| v.map_or("not fitted".to_string(), |v| format!("{v:+.4}"));
    for p in &c.passive {
        println!(
            "  eta = {} s, mode {}: {} at {} ({} at {})",
            p.eta,
            p.mode,
            f(p.growth_rate_per_s),
            f(p.frequency_hz),
            f(p.predicted.map(|p| p.0)),
            f(p.predicted.map(|p| p.1))
        );
    }
}

/// `--measure`: the runs, measure.csv and passive.csv into `out`, and the seeded modes on standard output.
fn measure_and_print(case: &Case, spec: &MeasureSpec, out: &std::path::Path) -> anyhow::Result<()> {
    let start = std::time::Instant::now();
    eprintln!(
        "measuring on the nonlinear solver: {} runs of {} s ...",
        spec.damping.len() * spec.modes.len() * (spec.delays_over_t1.len() + usize::from(spec.calibrate)),
        spec.duration_s
    );
    let m = crate::onset::measure::measure(case, spec)?;
    crate::io::write_atomic(&out.join("measure.csv"), m.csv().as_bytes())?;
    crate::io::write_atomic(&out.join("passive.csv"), m.passive_csv().as_bytes())?;
    println!(
        "measured in {:.0} s -> {}/{{measure.csv, passive.csv}}; seeded modes (measured, predicted, calibrated, 1/s):",
        start.elapsed().as_secs_f64(),
        out.display()
    );
    let f = |v: Option<f64>| v.map_or("-".to_string(), |v| format!("{v:+.3}"));
    for r in m.rows.iter().filter(|r| r.mode == r.seeded_mode) {
        println!(
            "  eta = {} s, tau/T1 = {:.3}, mode {}: {}, {}, {}",
            r.eta,
            r.tau_over_t1,
            r.mode,
            f(r.measured_per_s),
            f(r.predicted_per_s),
            f(r.calibrated.map(|c| c.0))
        );
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::{Args, parse_range};
    use crate::onset::request::DEFAULT_TAU_OVER_T1;
    use clap::Args as _;

    #[test]
    fn ranges_parse_and_bad_ones_name_the_option() {
        // The flag's default is the library's default grid.
        let default = Args::augment_args(clap::Command::new("onset"))
            .get_arguments()
            .find(|a| a.get_id() == "tau_over_t1")
            .and_then(|a| a.get_default_values().first().map(|v| v.to_string_lossy().into_owned()))
            .unwrap();
        let g = parse_range(&default).unwrap();
        assert_eq!(g, DEFAULT_TAU_OVER_T1.delays().unwrap());
        for bad in ["1:0:0.1", "0:1", "a:1:0.1", "0:1:0", "-1:1:0.1", "0:1:1e-9"] {
            let e = parse_range(bad).unwrap_err().to_string();
            assert!(e.contains("--tau-over-t1") && e.contains(bad), "{e}");
        }
    }
}
