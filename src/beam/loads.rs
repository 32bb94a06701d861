//! What a step is loaded with: nodal forces, the active moment, the fluid added mass and the prescribed head,
//! and the check of their lengths.

use super::{Beam, BeamError};
use nalgebra::DMatrix;

/// Loads on one step, all at t_{n+1}.
#[derive(Debug, Clone, Copy)]
pub struct StepLoads<'a> {
    /// Nodal external forces along x (N per unit span), length N + 1.
    pub force_x: &'a [f64],
    /// Nodal external forces along y (N per unit span), length N + 1.
    pub force_y: &'a [f64],
    /// Active bending moment M_a at the nodes (N m per unit span), length N + 1, linear in s between nodes.
    pub active_moment: &'a [f64],
    /// Fluid added mass acting on the translational accelerations.
    pub added_mass: Option<AddedMass<'a>>,
    /// Prescribed (x (m), y (m), theta (rad)) of node 0 at t_{n+1}; `None` for a free head.
    pub head: Option<[f64; 3]>,
}

/// Fluid added mass: the residual gets + `matrix` (a_trans_{n+1} - `reference_acceleration`), the tangent
/// + `matrix` / (beta dt^2).
#[derive(Debug, Clone, Copy)]
pub struct AddedMass<'a> {
    /// 2(N+1) x 2(N+1) added mass (kg/m) over the translational DOFs (x0, y0, x1, y1, ...).
    pub matrix: &'a DMatrix<f64>,
    /// Translational accelerations (m/s^2) at which the fluid load was evaluated, same ordering.
    pub reference_acceleration: &'a [f64],
}

impl Beam {
    pub(super) fn check_loads(&self, loads: &StepLoads) -> Result<(), BeamError> {
        let n = self.nodes();
        for (what, len) in [
            ("force_x", loads.force_x.len()),
            ("force_y", loads.force_y.len()),
            ("active_moment", loads.active_moment.len()),
        ] {
            if len != n {
                return Err(BeamError::WrongLength {
                    what,
                    expected: n,
                    got: len,
                });
            }
        }
        if let Some(am) = &loads.added_mass {
            if am.matrix.nrows() != 2 * n || am.matrix.ncols() != 2 * n {
                return Err(BeamError::WrongLength {
                    what: "added_mass.matrix (rows x cols)",
                    expected: 2 * n,
                    got: if am.matrix.nrows() != 2 * n {
                        am.matrix.nrows()
                    } else {
                        am.matrix.ncols()
                    },
                });
            }
            if am.reference_acceleration.len() != 2 * n {
                return Err(BeamError::WrongLength {
                    what: "added_mass.reference_acceleration",
                    expected: 2 * n,
                    got: am.reference_acceleration.len(),
                });
            }
        }
        Ok(())
    }
}
