//! Does the solver's fluid loading at rest depend on the bend's size? The free decay of modes 1 and 2 (no
//! feedback, the straight body bent into a copy of the fluid-loaded mode, as `swimfsi onset --calibrate`
//! runs it at a 1 mm tail) at tail displacements of 0.5, 1, 2 and 4 mm, each fitted as the calibration fits
//! it, beside the linear model's gain-0 root. `cargo run --release --example passive_loading [CASE.toml]`
//! (eight runs of 8 s in parallel over RAYON_NUM_THREADS; a smaller bend costs more: docs/onset.md).
use rayon::prelude::*;
use swimfsi::cost::run_cpu_time;
use swimfsi::onset::LinearModel;
use swimfsi::onset::calibration::DURATION_S;
use swimfsi::onset::measure::{free_decay, run_seeded};

/// Tail displacements of the initial bend (m).
const AMPLITUDES_M: [f64; 4] = [0.5e-3, 1e-3, 2e-3, 4e-3];

fn main() -> anyhow::Result<()> {
    let mut case = match std::env::args().nth(1) {
        Some(path) => swimfsi::Case::from_file(std::path::Path::new(&path))?,
        None => swimfsi::Case::default(),
    };
    case.actuation.feedback.gain = 0.0;
    case.initial.curvature = 0.0;
    case.numerics.duration = DURATION_S;
    let model = LinearModel::from_case(&case, 3)?;
    let eta = case.structure.damping;
    let jobs: Vec<(usize, f64)> = [1, 2]
        .into_iter()
        .flat_map(|mode| AMPLITUDES_M.map(|a| (mode, a)))
        .collect();
    let fits = jobs
        .par_iter()
        .map(|&(mode, a)| {
            let start = run_cpu_time();
            let run = run_seeded(&case, &model, mode, a)?;
            let cpu = run_cpu_time().zip(start).map_or(f64::NAN, |(end, start)| end - start);
            Ok((free_decay(&run, &model, eta, mode)?, cpu))
        })
        .collect::<anyhow::Result<Vec<_>>>()?;
    println!("eta = {eta} s; mode, tail bend (mm): measured decay rate (1/s) at frequency (Hz), model's; CPU (s)");
    for ((mode, a), (p, cpu)) in jobs.iter().zip(fits) {
        let f = |v: Option<f64>| v.map_or("not fitted".to_string(), |v| format!("{v:+.4}"));
        let (model_rate, model_f) = p.predicted.unwrap_or((f64::NAN, f64::NAN));
        println!(
            "mode {mode}, {:.1} mm: {} at {} (model {model_rate:+.4} at {model_f:.4}); {cpu:.0} s",
            a * 1e3,
            f(p.growth_rate_per_s),
            f(p.frequency_hz),
        );
    }
    Ok(())
}
