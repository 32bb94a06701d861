//! The chart with the solver's own fluid loading at rest (`swimfsi onset --calibrate`).
//!
//! The linear model's inertia is the added mass of the straight body alone; the solver, which sheds
//! vorticity at the trailing edge at rest, loads each mode differently: its free decays run 3-5% faster in
//! frequency and a little more damped (docs/onset.md, "The nonlinear solver's growth rates beside the
//! predictions"). A [`Calibration`] measures that loading, one free-decay run of each mode at each damping
//! (the same runs as `onset --measure`'s calibration), and puts it into the model: mode n's row of the modal
//! system takes the measured stiffness over inertia delta' = (2 pi f)^2 + sigma^2 and damping -2 sigma, and
//! the rest of its row (the feedback, the coupling) is scaled by delta' / delta, the fluid at rest taken to
//! change the mode's inertia and damping, not its stiffness. On one mode this is [`calibrated_root`]'s
//! oscillator.
//!
//! [`calibrated_root`]: super::measure::calibrated_root

use super::measure::{AMPLITUDE_M, MeasureError, Passive, free_decay, loaded_stiffness, run_seeded};
use super::{LinearModel, ModalDde};
use crate::Case;
use rayon::prelude::*;

/// Most free-decay runs (dampings x modes) one calibration makes: 60 are some 11 CPU minutes for the default
/// case.
pub const MAX_RUNS: usize = 60;

/// Simulated time of each free-decay run (s), `onset --measure`'s default: the fit starts at 1 s.
pub const DURATION_S: f64 = 8.0;

/// The free decays a chart is calibrated with: per damping and mode, the measured rate and frequency (a
/// mode whose decay could not be fitted keeps the model's loading).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Calibration {
    /// One free decay per damping and mode, by damping, then mode.
    pub passive: Vec<Passive>,
}

impl Calibration {
    /// Runs the free decay of every mode of `model` at each eta of `damping` (s) on `case` (straight, gain 0,
    /// [`DURATION_S`] long, bent 1 mm at the tail into the mode), in parallel over rayon's pool, and fits
    /// them. `model` is the case's, without a calibration.
    pub fn measure(case: &Case, model: &LinearModel, damping: &[f64]) -> Result<Calibration, MeasureError> {
        let mut base = case.clone();
        base.actuation.feedback.gain = 0.0;
        base.initial.curvature = 0.0;
        base.numerics.duration = DURATION_S;
        let jobs: Vec<(f64, usize)> = (damping.iter())
            .flat_map(|&eta| (1..=model.modes()).map(move |mode| (eta, mode)))
            .collect();
        let passive = jobs
            .par_iter()
            .map(|&(eta, mode)| {
                let mut c = base.clone();
                c.structure.damping = eta;
                let run = run_seeded(&c, model, mode, AMPLITUDE_M)?;
                Ok(free_decay(&run, model, eta, mode)?)
            })
            .collect::<Result<_, MeasureError>>()?;
        Ok(Calibration { passive })
    }

    /// Mode `mode`'s (1-based) measured decay rate sigma (1/s) and frequency f (Hz) at `eta`, if fitted.
    pub fn loading(&self, eta: f64, mode: usize) -> Option<(f64, f64)> {
        let p = self.passive.iter().find(|p| p.eta == eta && p.mode == mode)?;
        p.growth_rate_per_s.zip(p.frequency_hz)
    }

    /// `sys` (the model's system at damping `eta`) with each mode's measured loading at `eta`: the mode's
    /// row of D and B scaled by delta' / K_nn, then K_nn = delta' = (2 pi f)^2 + sigma^2 and D_nn = -2 sigma.
    pub fn apply(&self, sys: &mut ModalDde, eta: f64) {
        for n in 0..sys.stiffness.nrows() {
            let Some((sigma, f)) = self.loading(eta, n + 1) else {
                continue;
            };
            let delta = loaded_stiffness(f, sigma);
            let ratio = delta / sys.stiffness[(n, n)];
            for m in 0..sys.stiffness.ncols() {
                sys.damping[(n, m)] *= ratio;
                sys.feedback[(n, m)] *= ratio;
            }
            sys.stiffness[(n, n)] = delta;
            sys.damping[(n, n)] = -2.0 * sigma;
        }
    }
}
