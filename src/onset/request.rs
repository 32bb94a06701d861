//! A chart asked of a case ([`OnsetRequest`]): the delays, gains, dampings, modes and the wake's speed that
//! `swimfsi onset` and Python's `swimfsi.onset` take, checked against the case before any work, the case's
//! own gain and damping where none are given.

use super::calibration::Calibration;
use super::wake::WakeTable;
use super::{LinearModel, OnsetChart, OnsetError, OnsetSpec};
use crate::Case;
use crate::config::ActuationKind;

/// The default delay grid (tau/T1): from 0.02 to 3 by 0.01, the range of the paper's Fig. 6-8.
pub const DEFAULT_TAU_OVER_T1: TauGrid = TauGrid {
    from: 0.02,
    to: 3.0,
    step: 0.01,
};

/// Bending modes of the model by default: the first four, one above the highest the paper's swimmers swim in.
pub const DEFAULT_MODES: usize = 4;

/// Panels of the wake's frequency-domain panel model by default ([`super::wake`]): on a rigid heaving plate
/// at k = 0.5 its damping is 0.14% from Theodorsen's there, converging at first order in the panel length
/// (tests/onset.rs, docs/onset.md).
pub const DEFAULT_WAKE_PANELS: usize = 100;

/// Fewest panels of the wake's model accepted: at first order from the default's error, about 1.4% on the
/// heaving plate at 10 panels, and worse below.
pub const MIN_WAKE_PANELS: usize = 10;

/// Most panels of the wake's model accepted: its dense system is solved at every tabulated frequency, so
/// its table costs about M^3 (0.7, 4.2 and 31 CPU s at 100, 200 and 400 panels, measured with
/// `swimfsi onset --speed 0.3`), some 8 CPU minutes at 1,000.
pub const MAX_WAKE_PANELS: usize = 1_000;

/// Largest feedback gain accepted, in units of the case's bending stiffness EI: the root search's reach
/// grows as sqrt(chi / EI), and a gain of 1,000 EI is far beyond any swimming (the paper's are below EI / 3).
pub const MAX_GAIN_OVER_EI: f64 = 1_000.0;

/// Smallest spacing of a delay grid (tau/T1): the delays are rounded to 1e-12, so finer steps would merge.
pub const MIN_TAU_STEP: f64 = 1e-9;

/// Most grid delays accepted (the chart's cost is linear in them).
pub const MAX_DELAYS: usize = 100_000;

/// Delays tau/T1 from `from` to `to` (inclusive) by `step` (dimensionless).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TauGrid {
    /// First delay (>= 0).
    pub from: f64,
    /// Last delay (> from), included when the steps reach it to round-off.
    pub to: f64,
    /// Spacing (> 0).
    pub step: f64,
}

impl TauGrid {
    /// The delays from, from + step, ... <= to, each from its index (so that 0.02 + k 0.01 does not
    /// accumulate round-off) rounded to 1e-12 (so that a delay prints as typed: 0.58, not
    /// 0.5800000000000001). Refuses a grid that is not 0 <= from < to, step > 0, or has more than
    /// [`MAX_DELAYS`] delays.
    pub fn delays(&self) -> Result<Vec<f64>, OnsetError> {
        let TauGrid { from, to, step } = *self;
        let refuse = |rule: String| Err(OnsetError::Grid { from, to, step, rule });
        if !(from.is_finite() && to.is_finite() && step.is_finite() && from >= 0.0 && to > from && step > 0.0) {
            return refuse("allowed: 0 <= FROM < TO and STEP > 0, all finite".into());
        }
        // Counted in floating point: a huge count must be refused, not wrapped by the cast.
        let count = ((to - from) / step + 1e-9).floor() + 1.0;
        if count > MAX_DELAYS as f64 {
            return refuse(format!("{count:.0} delays; allowed: at most {MAX_DELAYS}"));
        }
        if step < MIN_TAU_STEP {
            return refuse(format!(
                "allowed: STEP >= {MIN_TAU_STEP:e} (delays are rounded to 1e-12)"
            ));
        }
        Ok((0..count as usize)
            .map(|k| ((from + k as f64 * step) * 1e12).round() / 1e12)
            .collect())
    }
}

/// What to chart of a case.
#[derive(Debug, Clone, PartialEq)]
pub struct OnsetRequest {
    /// Delays tau/T1 (dimensionless, >= 0, strictly ascending).
    pub tau_over_t1: Vec<f64>,
    /// Feedback gains chi (N m^2 per unit span, |chi| <= [`MAX_GAIN_OVER_EI`] EI); None: the case's
    /// `actuation.feedback.gain`.
    pub gain: Option<Vec<f64>>,
    /// Kelvin–Voigt coefficients eta (s, >= 0); None: the case's `structure.damping`.
    pub damping: Option<Vec<f64>>,
    /// Bending modes of the model: 1 up to the discretisation's count.
    pub modes: usize,
    /// Swimming speed U of the wake's share (m/s, >= 0; 0: the onset at rest, where the share is zero).
    pub speed: f64,
    /// Panels of the wake's model ([`MIN_WAKE_PANELS`] to [`MAX_WAKE_PANELS`]); used only at a speed above 0.
    pub wake_panels: usize,
    /// Whether to chart with the solver's own fluid loading at rest ([`super::calibration`]): a free-decay
    /// run of each mode at each damping first (about 11 CPU seconds each for the default case).
    pub calibrate: bool,
}

/// Why the gain `chi` (N m^2) is refused for `case`'s charts and measurements (the rule in words), or None:
/// finite, |chi| at most [`MAX_GAIN_OVER_EI`] EI.
pub fn gain_refused(case: &Case, chi: f64) -> Option<String> {
    let max_gain = MAX_GAIN_OVER_EI * case.structure.bending_stiffness;
    (!(chi.is_finite() && chi.abs() <= max_gain)).then(|| {
        format!("finite, |chi| <= {MAX_GAIN_OVER_EI} EI = {max_gain} N m^2 (EI the case's structure.bending_stiffness)")
    })
}

impl OnsetRequest {
    /// The default chart of a case: [`DEFAULT_TAU_OVER_T1`], its own gain and damping, [`DEFAULT_MODES`],
    /// at rest.
    pub fn of_case_defaults() -> OnsetRequest {
        OnsetRequest {
            tau_over_t1: DEFAULT_TAU_OVER_T1.delays().expect("the default grid is valid"),
            gain: None,
            damping: None,
            modes: DEFAULT_MODES,
            speed: 0.0,
            wake_panels: DEFAULT_WAKE_PANELS,
            calibrate: false,
        }
    }

    /// Checks the request against `case` and builds the case's linear model: every refusal ([`OnsetError`]
    /// naming the value and the rule) comes before the chart's work. A heave case is refused: its body is
    /// held at the head, and the onset analysis is of the free body under delayed feedback.
    pub fn prepare(&self, case: &Case) -> Result<(OnsetSpec, LinearModel), OnsetError> {
        if case.actuation.kind == ActuationKind::Heave {
            return Err(OnsetError::Heave);
        }
        let spec = OnsetSpec {
            damping: self.damping.clone().unwrap_or(vec![case.structure.damping]),
            gain: self.gain.clone().unwrap_or(vec![case.actuation.feedback.gain]),
            tau_over_t1: self.tau_over_t1.clone(),
            dt: case.numerics.dt,
            first_natural_frequency: case.analysis.first_natural_frequency,
            speed: self.speed,
        };
        spec.validate()?;
        if let Some(&chi) = spec.gain.iter().find(|c| gain_refused(case, **c).is_some()) {
            return Err(OnsetError::Parameter {
                argument: "gain",
                what: "gain chi (N m^2)",
                value: chi,
                rule: gain_refused(case, chi).expect("refused above"),
            });
        }
        if self.speed > 0.0 && !(MIN_WAKE_PANELS..=MAX_WAKE_PANELS).contains(&self.wake_panels) {
            return Err(OnsetError::WakePanels {
                panels: self.wake_panels,
            });
        }
        if self.calibrate {
            // The calibration rescales each mode's row; the wake's panel model would keep the model's inertia.
            if self.speed > 0.0 {
                return Err(OnsetError::Parameter {
                    argument: "speed",
                    what: "speed (m/s)",
                    value: self.speed,
                    rule: "0 with calibrate (the wake's share is not calibrated)".into(),
                });
            }
            let runs = spec.damping.len() * self.modes;
            if runs > super::calibration::MAX_RUNS {
                return Err(OnsetError::CalibrationRuns { runs });
            }
            if let Err(e) = crate::run::refuse_under_resolved(case) {
                return Err(OnsetError::UnderResolved(e.to_string()));
            }
        }
        let model = LinearModel::from_case(case, self.modes)?;
        Ok((spec, model))
    }

    /// With [`Self::calibrate`], measures the solver's loading at the spec's dampings and puts it into
    /// `model` ([`Calibration::measure`]); without it, nothing.
    pub fn calibrate(&self, case: &Case, spec: &OnsetSpec, model: &mut LinearModel) -> Result<(), OnsetError> {
        if self.calibrate {
            let c =
                Calibration::measure(case, model, &spec.damping).map_err(|e| OnsetError::Calibration(e.to_string()))?;
            model.calibration = Some(c);
        }
        Ok(())
    }

    /// The wake's share at the request's speed, None at rest ([`LinearModel::wake_table`]).
    pub fn wake_table(&self, case: &Case, model: &LinearModel) -> Option<WakeTable> {
        (self.speed > 0.0).then(|| model.wake_table(case, self.speed, self.wake_panels))
    }

    /// [`Self::prepare`] and [`Self::calibrate`], then the chart ([`OnsetChart::compute`]) with the wake's
    /// share of [`Self::wake_table`]: the model (with its calibration), the wake's table and the chart.
    pub fn chart(&self, case: &Case) -> Result<(LinearModel, Option<WakeTable>, OnsetChart), OnsetError> {
        let (spec, mut model) = self.prepare(case)?;
        self.calibrate(case, &spec, &mut model)?;
        let wake = self.wake_table(case, &model);
        let chart = OnsetChart::compute(&model, &spec, wake.as_ref())?;
        Ok((model, wake, chart))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_default_grid_has_its_ends_as_typed() {
        let g = DEFAULT_TAU_OVER_T1.delays().unwrap();
        assert_eq!(g.len(), 299);
        assert_eq!(g[0], 0.02);
        assert_eq!(g[56], 0.58);
        assert_eq!(g[298], 3.0);
        let bad = |from, to, step| TauGrid { from, to, step }.delays().unwrap_err().to_string();
        for (from, to, step) in [(1.0, 0.0, 0.1), (0.0, 1.0, 0.0), (-1.0, 1.0, 0.1), (0.0, f64::NAN, 0.1)] {
            assert!(
                bad(from, to, step).contains("0 <= FROM < TO"),
                "{}",
                bad(from, to, step)
            );
        }
        assert!(bad(0.0, 1.0, 1e-9).contains("at most 100000"));
    }

    #[test]
    fn bad_requests_are_refused_with_their_value_and_rule() {
        let case = Case::default();
        let ok = OnsetRequest {
            tau_over_t1: vec![0.5, 1.0],
            ..OnsetRequest::of_case_defaults()
        };
        let (spec, model) = ok.prepare(&case).unwrap();
        assert_eq!((spec.gain, spec.damping), (vec![7.5], vec![0.005]));
        assert_eq!(model.modes(), DEFAULT_MODES);
        let refused = |r: OnsetRequest, case: &Case| r.prepare(case).unwrap_err().to_string();
        let e = refused(
            OnsetRequest {
                damping: Some(vec![0.01, -1.0]),
                ..ok.clone()
            },
            &case,
        );
        assert!(e.contains("damping") && e.contains("-1"), "{e}");
        let e = refused(
            OnsetRequest {
                gain: Some(vec![]),
                ..ok.clone()
            },
            &case,
        );
        assert!(e.contains("gain"), "{e}");
        let e = refused(
            OnsetRequest {
                tau_over_t1: vec![1.0, 0.5],
                ..ok.clone()
            },
            &case,
        );
        assert!(e.contains("ascending"), "{e}");
        let e = refused(
            OnsetRequest {
                speed: 0.3,
                wake_panels: 3,
                ..ok.clone()
            },
            &case,
        );
        assert!(e.contains("3 wake panels") && e.contains("10 to 1000"), "{e}");
        let e = refused(
            OnsetRequest {
                speed: 0.3,
                wake_panels: 1_000_000,
                ..ok.clone()
            },
            &case,
        );
        assert!(e.contains("1000000 wake panels"), "{e}");
        let e = refused(
            OnsetRequest {
                gain: Some(vec![7.5, -1e9]),
                ..ok.clone()
            },
            &case,
        );
        assert!(e.contains("-1000000000") && e.contains("30000 N m^2"), "{e}");
        let e = refused(
            OnsetRequest {
                tau_over_t1: vec![0.5, 1e7],
                ..ok.clone()
            },
            &case,
        );
        assert!(e.contains("10000000") && e.contains("0 to 100"), "{e}");
        let e = refused(
            OnsetRequest {
                damping: Some(vec![1e6]),
                ..ok.clone()
            },
            &case,
        );
        assert!(e.contains("0 to 1"), "{e}");
        let e = refused(
            OnsetRequest {
                tau_over_t1: (0..1_000_001).map(|k| k as f64 * 1e-4).collect(),
                ..ok.clone()
            },
            &case,
        );
        assert!(e.contains("1000001 points"), "{e}");
        // At rest the wake's model is not used, so its panels do not matter.
        assert!(
            OnsetRequest {
                wake_panels: 3,
                ..ok.clone()
            }
            .prepare(&case)
            .is_ok()
        );
        let e = refused(OnsetRequest { modes: 0, ..ok.clone() }, &case);
        assert!(e.contains("allowed: 1..="), "{e}");
        let mut heave = case.clone();
        heave.actuation.kind = ActuationKind::Heave;
        assert!(refused(ok, &heave).contains("heave"));
    }
}
