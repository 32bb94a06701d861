//! Why the Fig. 2 swimmer changes mode: each flexible mode of the straight body under the delayed curvature
//! feedback M_f = chi kappa(t - tau) is its own delayed oscillator
//!   q_n'' + eta w_n^2 q_n' + w_n^2 q_n = (chi / EI) w_n^2 q_n(t - tau),
//! the paper's Eq. 8 with delta = w_n^2, eta delta = eta w_n^2, b = (chi / EI) w_n^2, w_n the fluid-loaded
//! natural frequencies. The model is the library's [`swimfsi::onset`] (which measures that the case's
//! discretised feedback projects on the modes this way, and solves the characteristic equation); this prints
//! the case's own point beside the semi-discretization of [`swimfsi::delay`] as a check. It leaves out the
//! wake's damping and every non-linear effect, so it ranks the modes; it does not predict the amplitudes.
//! `cargo run --release --example feedback_modes [CASE.toml]`; `swimfsi onset` charts it along tau/T1.
use swimfsi::delay::{DelaySystem, SdConfig};
use swimfsi::onset::LinearModel;

fn main() -> anyhow::Result<()> {
    let case = match std::env::args().nth(1) {
        Some(path) => swimfsi::Case::from_file(std::path::Path::new(&path))?,
        None => swimfsi::Case::default(),
    };
    let (ei, eta) = (case.structure.bending_stiffness, case.structure.damping);
    let (chi, tau) = (case.actuation.feedback.gain, case.actuation.feedback.delay);
    let model = LinearModel::from_case(&case, 3)?;
    let sys = model.system(eta, chi, tau);
    println!("chi = {chi} N m^2, EI = {ei} N m^2, eta = {eta} s, tau = {tau} s");
    for (n, root) in sys.rightmost_per_mode()?.into_iter().enumerate() {
        let fn_hz = model.frequencies_hz[n];
        let (delta, c, b) = (sys.stiffness[(n, n)], sys.damping[(n, n)], sys.feedback[(n, n)]);
        let sd = DelaySystem::oscillator(delta, c, b, tau)?
            .semi_discretize(&SdConfig::new(2, tau / 400.0))?
            .growth_rate();
        let growth = root.map_or(f64::NAN, |r| r.growth_rate());
        println!(
            "mode {}: {fn_hz:.3} Hz in fluid, tau f = {:.3}, eta delta = {c:.3} 1/s, b = {b:.2} 1/s^2: growth rate \
             {growth:+.3} 1/s (semi-discretization {sd:+.3})",
            n + 1,
            tau * fn_hz,
        );
    }
    Ok(())
}
