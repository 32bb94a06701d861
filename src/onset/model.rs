//! The linear model of the case's body about the straight state at rest, in its fluid-loaded modes.
//!
//! Every operator is taken from the code the time stepper runs, not from a formula:
//!
//! - the mass: the beam's lumped mass plus the fluid's added mass of the straight body
//!   ([`crate::coupling::straight_body_added_mass`]); the stiffness: the beam's tangent at the straight state
//!   ([`crate::beam::stiffness_matrix`]); the modes solve K phi = omega^2 (M + M_A) phi
//!   ([`crate::beam::modal_analysis`]), flexible bending modes only, mass-normalised;
//! - the Kelvin–Voigt damping matrix C = dF_int/dv of [`Beam::internal_force`] at the straight state, per unit
//!   eta (F_int is linear in the rates there);
//! - the feedback: the nodal active moment M_a = chi kappa(t - tau), kappa the natural-spline curvature of
//!   [`SplineCurvature`] linearised by central differences about the straight nodes (S = dkappa/dq), and its
//!   generalised force -dF_int/dM_a of the same [`Beam::internal_force`] (P). The modal feedback per unit gain
//!   is G = Phi^T P S Phi.
//!
//! In modal coordinates xi (q = Phi xi) the linearised equation of motion is
//!
//! xi'' + eta D1 xi' + Omega xi = chi G xi(t - tau),   Omega = diag(omega_n^2),
//!
//! with D1 = Phi^T C Phi / eta. For a uniform beam in the continuum the feedback moment is (chi / EI) times
//! the elastic moment, so G = Omega / EI and D1 = Omega: [`ModalProjection`] measures how far the case's
//! discretisation is from both, diagonal and off-diagonal.

use super::OnsetError;
use crate::Case;
use crate::actuation::SplineCurvature;
use crate::beam::{Beam, BeamParams, BeamState, ModeKind, modal_analysis, stiffness_matrix};
use nalgebra::{DMatrix, DVector};

/// Frequencies of the wake's table ([`LinearModel::wake_table`]): a step of about 0.3 rad/s for the default
/// case's four modes.
pub const WAKE_TABLE_POINTS: usize = 400;

/// The body's linear model in its first fluid-loaded bending modes.
#[derive(Debug, Clone)]
pub struct LinearModel {
    /// Fluid-loaded natural frequencies of the retained modes (Hz).
    pub frequencies_hz: Vec<f64>,
    /// omega_n^2 = (2 pi f_n)^2 (s^-2), the diagonal of Phi^T K Phi.
    pub omega2: DVector<f64>,
    /// Phi^T C Phi per unit eta (s^-2; multiply by eta in s to get the modal damping in s^-1).
    pub damping_per_eta: DMatrix<f64>,
    /// Phi^T P S Phi per unit gain (s^-2 per unit chi, chi in N m^2 per unit span, the case's units).
    pub feedback_per_gain: DMatrix<f64>,
    /// The mode shapes over all 3(N+1) DOFs, mass-normalised with the added mass.
    pub shapes: Vec<DVector<f64>>,
    /// The total mass M + M_A over all 3(N+1) DOFs (for projecting a deformation on the modes).
    pub mass: DMatrix<f64>,
    /// The bending stiffness EI (N m^2).
    pub bending_stiffness: f64,
    /// The measured departures from the continuum's uniform-beam projection.
    pub projection: ModalProjection,
    /// The solver's own fluid loading at rest, if measured ([`super::calibration`]): [`Self::system`] puts
    /// it into each mode's row. None from [`Self::from_case`].
    pub calibration: Option<super::calibration::Calibration>,
}

/// How the case's discretised feedback and damping project on its modes, against the uniform continuum
/// (G = Omega / EI, D1 = Omega).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct ModalProjection {
    /// G_nn EI / omega_n^2 per mode (1 for the continuum).
    pub feedback_diagonal_ratio: Vec<f64>,
    /// max over n != m of |G_nm| / sqrt(|G_nn G_mm|): the feedback's coupling of the modes.
    pub feedback_coupling: f64,
    /// The mode pair (1-based) where that maximum sits.
    pub feedback_coupling_modes: (usize, usize),
    /// D1_nn / omega_n^2 per mode (1 for Kelvin–Voigt on bending).
    pub damping_diagonal_ratio: Vec<f64>,
    /// max over n != m of |D1_nm| / sqrt(|D1_nn D1_mm|).
    pub damping_coupling: f64,
    /// max over n != m of |(Phi^T K Phi)_nm| / sqrt(omega_n^2 omega_m^2) (0 up to round-off: the modes are
    /// K-orthogonal by construction).
    pub stiffness_coupling: f64,
}

/// Relative size of the largest off-diagonal entry of `a`, and where it is (1-based).
fn coupling(a: &DMatrix<f64>) -> (f64, (usize, usize)) {
    let mut worst = (0.0, (1, 1));
    for i in 0..a.nrows() {
        for j in 0..a.ncols() {
            if i != j {
                let r = a[(i, j)].abs() / (a[(i, i)] * a[(j, j)]).abs().sqrt();
                if r > worst.0 {
                    worst = (r, (i + 1, j + 1));
                }
            }
        }
    }
    worst
}

impl LinearModel {
    /// The model of `case` in its first `modes` (>= 1) fluid-loaded bending modes.
    pub fn from_case(case: &Case, modes: usize) -> Result<LinearModel, OnsetError> {
        let params = BeamParams::from_case(case);
        let nn = params.nodes();
        let ndof = 3 * nn;
        let added = crate::coupling::straight_body_added_mass(case)?;
        let all = modal_analysis(&params, Some(&added))?;
        let bending: Vec<_> = all.into_iter().filter(|m| m.kind == ModeKind::Bending).collect();
        if modes == 0 || modes > bending.len() {
            return Err(OnsetError::Modes {
                asked: modes,
                available: bending.len(),
            });
        }
        let shapes: Vec<DVector<f64>> = bending.iter().take(modes).map(|m| m.shape.clone()).collect();
        let phi = DMatrix::from_columns(&shapes);

        let straight = BeamState::straight(&params);
        let k = stiffness_matrix(&params, &straight.q);
        let mut mass = DMatrix::from_diagonal(&params.lumped_mass());
        for i in 0..2 * nn {
            for j in 0..2 * nn {
                mass[(3 * (i / 2) + i % 2, 3 * (j / 2) + j % 2)] += added[(i, j)];
            }
        }

        // Damping per unit eta: F_int(straight, v) is linear in v, so each unit rate gives a column.
        let mut unit_eta = params.clone();
        unit_eta.damping = 1.0;
        let beam = Beam::new(unit_eta, straight.clone())?;
        let zero_moment = vec![0.0; nn];
        let mut force = vec![0.0; ndof];
        let mut rest = vec![0.0; ndof];
        beam.internal_force(&straight, &zero_moment, &mut rest)?;
        let mut c = DMatrix::zeros(ndof, ndof);
        let mut moving = straight.clone();
        for j in 0..ndof {
            moving.v.fill(0.0);
            moving.v[j] = 1.0;
            beam.internal_force(&moving, &zero_moment, &mut force)?;
            for i in 0..ndof {
                c[(i, j)] = force[i] - rest[i];
            }
        }

        // The active moment's generalised force: M_a enters the internal moment with a minus sign.
        let mut p = DMatrix::zeros(ndof, nn);
        let mut moment = vec![0.0; nn];
        for j in 0..nn {
            moment.fill(0.0);
            moment[j] = 1.0;
            beam.internal_force(&straight, &moment, &mut force)?;
            for i in 0..ndof {
                p[(i, j)] = -(force[i] - rest[i]);
            }
        }

        let s = spline_curvature_jacobian(&straight.q, nn, params.length);
        let k_modal = phi.transpose() * &k * &phi;
        let damping_per_eta = phi.transpose() * &c * &phi;
        let feedback_per_gain = phi.transpose() * &p * &s * &phi;
        let omega2 = DVector::from_fn(modes, |n, _| k_modal[(n, n)]);
        let ei = params.bending_stiffness;
        let (feedback_coupling, feedback_coupling_modes) = coupling(&feedback_per_gain);
        let projection = ModalProjection {
            feedback_diagonal_ratio: (0..modes).map(|n| feedback_per_gain[(n, n)] * ei / omega2[n]).collect(),
            feedback_coupling,
            feedback_coupling_modes,
            damping_diagonal_ratio: (0..modes).map(|n| damping_per_eta[(n, n)] / omega2[n]).collect(),
            damping_coupling: coupling(&damping_per_eta).0,
            stiffness_coupling: coupling(&k_modal).0,
        };
        Ok(LinearModel {
            frequencies_hz: bending.iter().take(modes).map(|m| m.frequency_hz).collect(),
            omega2,
            damping_per_eta,
            feedback_per_gain,
            shapes,
            mass,
            bending_stiffness: ei,
            projection,
            calibration: None,
        })
    }

    /// The wake's share Q_w(omega) of these modes ([`super::wake`]) at swimming speed `speed` (m/s, > 0),
    /// tabulated up to 1.5 times the highest retained mode's angular frequency, on `panels` panels.
    pub fn wake_table(&self, case: &Case, speed: f64, panels: usize) -> super::wake::WakeTable {
        use super::wake::{HermiteShape, Shape, WakePanels, WakeTable};
        let length = case.structure.length;
        let shapes: Vec<HermiteShape> = self.shapes.iter().map(|dofs| HermiteShape { dofs, length }).collect();
        let refs: Vec<&dyn Shape> = shapes.iter().map(|s| s as &dyn Shape).collect();
        let omega_max = 1.5 * self.omega2.max().sqrt();
        WakeTable::new(
            &WakePanels::new(length, case.fluid.density, panels),
            speed,
            &refs,
            omega_max,
            WAKE_TABLE_POINTS,
        )
    }

    /// Number of retained modes.
    pub fn modes(&self) -> usize {
        self.omega2.len()
    }

    /// The modal delay system at damping `eta` (s), gain `chi` (the case's units) and delay `tau` (s), the
    /// measured off-diagonal terms included, and the calibration's loading at `eta` if there is one.
    pub fn system(&self, eta: f64, chi: f64, tau: f64) -> super::ModalDde {
        let mut sys = super::ModalDde {
            stiffness: DMatrix::from_diagonal(&self.omega2),
            damping: &self.damping_per_eta * eta,
            feedback: &self.feedback_per_gain * chi,
            tau,
        };
        if let Some(c) = &self.calibration {
            c.apply(&mut sys, eta);
        }
        sys
    }

    /// The modal amplitudes xi = Phi^T (M + M_A) (q - q_rigid) of a deformation `dq` (3(N+1) DOFs, the
    /// rigid motion already removed).
    pub fn modal_amplitudes(&self, dq: &DVector<f64>) -> Vec<f64> {
        let mut xi = vec![0.0; self.modes()];
        self.modal_amplitudes_into(dq, &mut DVector::zeros(dq.len()), &mut xi);
        xi
    }

    /// [`LinearModel::modal_amplitudes`] into `xi` (one per mode), with `scratch` (3(N+1)) for (M + M_A) dq:
    /// no allocation, for a loop over steps.
    pub fn modal_amplitudes_into(&self, dq: &DVector<f64>, scratch: &mut DVector<f64>, xi: &mut [f64]) {
        self.mass.mul_to(dq, scratch);
        for (x, phi) in xi.iter_mut().zip(&self.shapes) {
            *x = phi.dot(scratch);
        }
    }
}

/// dkappa/dq (N+1 rows, 3(N+1) columns) of [`SplineCurvature`] at the nodes `q`, by central differences:
/// kappa is smooth in the positions and the step (1e-6 L) leaves an error of order 1e-12 relative.
fn spline_curvature_jacobian(q: &DVector<f64>, nn: usize, length: f64) -> DMatrix<f64> {
    let mut spline = SplineCurvature::new(nn);
    let mut x: Vec<f64> = (0..nn).map(|i| q[3 * i]).collect();
    let mut y: Vec<f64> = (0..nn).map(|i| q[3 * i + 1]).collect();
    let (mut plus, mut minus) = (vec![0.0; nn], vec![0.0; nn]);
    let h = 1e-6 * length;
    let mut s = DMatrix::zeros(nn, 3 * nn);
    for node in 0..nn {
        for axis in 0..2 {
            let coord = if axis == 0 { &mut x } else { &mut y };
            let keep = coord[node];
            coord[node] = keep + h;
            spline.curvature(&x, &y, &mut plus);
            let coord = if axis == 0 { &mut x } else { &mut y };
            coord[node] = keep - h;
            spline.curvature(&x, &y, &mut minus);
            let coord = if axis == 0 { &mut x } else { &mut y };
            coord[node] = keep;
            for i in 0..nn {
                s[(i, 3 * node + axis)] = (plus[i] - minus[i]) / (2.0 * h);
            }
        }
    }
    s
}
