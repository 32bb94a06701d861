//! Why the Fig. 2 swimmer changes mode: each flexible mode of the straight body under the delayed curvature
//! feedback M_f = chi kappa(t - tau) is its own delayed oscillator.
//!
//! The feedback moment and the elastic moment EI kappa are both proportional to the curvature, so for a uniform
//! beam the feedback's generalised force on mode n is (chi / EI) k_n q_n(t - tau), k_n the modal stiffness, and
//! the Kelvin-Voigt moment EI eta dkappa/dt gives eta k_n dq_n/dt: the modes do not couple, and with the fluid's
//! added mass in the modal mass
//!   q_n'' + eta w_n^2 q_n' + w_n^2 q_n = (chi / EI) w_n^2 q_n(t - tau),
//! the paper's Eq. 8 with delta = w_n^2, eta delta = eta w_n^2, b = (chi / EI) w_n^2. This leaves out the wake's
//! damping and every non-linear effect, so it ranks the modes; it does not predict the amplitudes.
//! `cargo run --release --example feedback_modes [CASE.toml]`
use swimfsi::delay::{DelaySystem, SdConfig};

fn main() -> anyhow::Result<()> {
    let case = match std::env::args().nth(1) {
        Some(path) => swimfsi::Case::from_file(std::path::Path::new(&path))?,
        None => swimfsi::Case::default(),
    };
    let (ei, eta) = (case.structure.bending_stiffness, case.structure.damping);
    let (chi, tau) = (case.actuation.feedback.gain, case.actuation.feedback.delay);
    let f = swimfsi::coupling::fluid_loaded_frequencies(&case)?;
    println!("chi = {chi} N m/rad, EI = {ei} N m^2, eta = {eta} s, tau = {tau} s");
    for (n, &fn_hz) in f.iter().take(3).enumerate() {
        let w = 2.0 * std::f64::consts::PI * fn_hz;
        let delta = w * w;
        let sys = DelaySystem::oscillator(delta, eta * delta, chi / ei * delta, tau)?;
        let growth = sys.semi_discretize(&SdConfig::new(2, tau / 400.0))?.growth_rate();
        println!(
            "mode {}: {fn_hz:.3} Hz in fluid, tau f = {:.3}, eta delta = {:.3} 1/s, b = {:.2} 1/s^2: growth rate {growth:+.3} 1/s",
            n + 1,
            tau * fn_hz,
            eta * delta,
            chi / ei * delta
        );
    }
    Ok(())
}
