//! Mode 2 at tau/T1 = 1.4: one rate, or two roots beating? Seeded in mode 2 (a 1 mm bend, as
//! `swimfsi onset --measure` seeds it), the Fig. 2 swimmer's mode-2 amplitude is fitted by the matrix pencil
//! ([`pencil_roots`]: several exponentials at once) beside the peak fit (one rate), and both against the two
//! rightmost roots of mode 2's delayed oscillator, as the model has it and calibrated with the solver's own
//! loading at rest (a free decay of the mode, [`Calibration`]). At eta = 0.005 and 0.01 s.
//! `cargo run --release --example beating_modes [CASE.toml]` (eight runs of 8 s: at each damping the three
//! free decays in parallel over RAYON_NUM_THREADS, then the seeded run).
use swimfsi::onset::calibration::{Calibration, DURATION_S};
use swimfsi::onset::measure::{
    AMPLITUDE_M, LINEAR_LIMIT_M, PENCIL_COMPONENTS, PENCIL_SAMPLE_S, peak_growth, pencil_roots, run_seeded,
};
use swimfsi::onset::{LinearModel, delay_steps_of, scalar_roots};

/// The delay (tau/T1) where the calibrated model has two mode-2 roots of nearly one growth.
const TAU_OVER_T1: f64 = 1.4;

fn main() -> anyhow::Result<()> {
    let mut case = match std::env::args().nth(1) {
        Some(path) => swimfsi::Case::from_file(std::path::Path::new(&path))?,
        None => swimfsi::Case::default(),
    };
    case.initial.curvature = 0.0;
    case.numerics.duration = DURATION_S;
    let (f1, dt) = (case.analysis.first_natural_frequency, case.numerics.dt);
    let tau = delay_steps_of(TAU_OVER_T1, f1, dt) as f64 * dt;
    case.actuation.feedback.delay = tau;
    let chi = case.actuation.feedback.gain;
    let model = LinearModel::from_case(&case, 3)?;
    println!(
        "chi = {chi}, tau = {tau} s (tau/T1 = {:.4}); growth rates in 1/s at Hz",
        tau * f1
    );
    for eta in [0.005, 0.01] {
        let mut c = case.clone();
        c.structure.damping = eta;
        let calibration = Calibration::measure(&c, &model, &[eta])?;
        let run = run_seeded(&c, &model, 2, AMPLITUDE_M)?;
        let from = 1f64.max(2.0 * tau);
        let xi = &run.xi[1];
        let show = |z: &nalgebra::Complex<f64>| format!("{:+.3} at {:.3}", z.re, z.im / (2.0 * std::f64::consts::PI));
        let pencil: Vec<String> = pencil_roots(&run.t, xi, from, run.until_s, PENCIL_SAMPLE_S, PENCIL_COMPONENTS)
            .iter()
            .filter(|c| c.lambda.im > 0.0)
            .map(|c| format!("{} (amplitude {:.2e})", show(&c.lambda), c.amplitude))
            .collect();
        let sys = model.system(eta, chi, tau);
        let (k, d, b) = (sys.stiffness[(1, 1)], sys.damping[(1, 1)], sys.feedback[(1, 1)]);
        let model_roots: Vec<String> = scalar_roots(k, d, b, tau).iter().take(2).map(show).collect();
        let mut calibrated = model.clone();
        calibrated.calibration = Some(calibration);
        let sys = calibrated.system(eta, chi, tau);
        let (k, d, b) = (sys.stiffness[(1, 1)], sys.damping[(1, 1)], sys.feedback[(1, 1)]);
        let calibrated_roots: Vec<String> = scalar_roots(k, d, b, tau).iter().take(2).map(show).collect();
        let peak = peak_growth(&run.t, xi, from, run.until_s);
        println!(
            "eta = {eta} s: fitted over {from:.2}-{:.2} s (the tail below {LINEAR_LIMIT_M} m)",
            run.until_s.min(DURATION_S)
        );
        println!(
            "  peak fit (one rate): {}",
            peak.map_or("not fitted".into(), |r| format!("{r:+.3}"))
        );
        println!("  pencil ({PENCIL_COMPONENTS} exponentials): {}", pencil.join("; "));
        println!("  model's two rightmost roots: {}", model_roots.join("; "));
        println!("  calibrated: {}", calibrated_roots.join("; "));
    }
    Ok(())
}
