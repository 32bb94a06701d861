//! The beam's state (positions, rates, accelerations) as plain data, and the initial shapes.

use super::element;
use super::{BeamError, BeamParams};
use nalgebra::DVector;

/// Positions, velocities and accelerations of all DOFs, 3(N+1) each in the order (x_i, y_i, theta_i).
///
/// Plain data ([`crate::state`]): between steps the trial equals the committed state and the workspace holds
/// nothing, so [`Beam::state`] is all a restart needs ([`Beam::set_state`] puts them back).
/// Serialised as three arrays of f64.
///
/// [`Beam::state`]: super::Beam::state
/// [`Beam::set_state`]: super::Beam::set_state
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct BeamState {
    /// Node positions (m) and tangent angles (rad).
    #[serde(with = "dvector_as_array")]
    pub q: DVector<f64>,
    /// Their rates (m/s, rad/s).
    #[serde(with = "dvector_as_array")]
    pub v: DVector<f64>,
    /// Their second rates (m/s^2, rad/s^2).
    #[serde(with = "dvector_as_array")]
    pub a: DVector<f64>,
}

/// The serde form of a `DVector<f64>`: its values as one array (nalgebra's own adds the shape, which the
/// length already gives).
mod dvector_as_array {
    use nalgebra::DVector;
    use serde::{Deserialize, Deserializer, Serialize, Serializer};

    pub fn serialize<S: Serializer>(v: &DVector<f64>, s: S) -> Result<S::Ok, S::Error> {
        v.as_slice().serialize(s)
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<DVector<f64>, D::Error> {
        Vec::<f64>::deserialize(d).map(DVector::from_vec)
    }
}

impl BeamState {
    /// The straight beam on the x axis, head at the origin, at rest.
    pub fn straight(params: &BeamParams) -> BeamState {
        BeamState::arc(params, 0.0, 0.0)
    }

    /// An arc of length L and uniform curvature `curvature` (1/m) starting at the origin heading +x, every node
    /// moving with velocity `velocity` (m/s) towards -x (head first), at zero acceleration.
    pub fn arc(params: &BeamParams, curvature: f64, velocity: f64) -> BeamState {
        let n = params.nodes();
        let le = params.element_length();
        let mut q = DVector::zeros(3 * n);
        let mut v = DVector::zeros(3 * n);
        for i in 0..n {
            let s = i as f64 * le;
            let th = curvature * s;
            // x = sin(k s) / k, y = (1 - cos(k s)) / k, written to stay exact as k -> 0.
            let (x, y) = if curvature == 0.0 {
                (s, 0.0)
            } else {
                let h = 0.5 * th;
                (s * element::sinc3(th).0, s * h.sin() * element::sinc3(h).0)
            };
            q[3 * i] = x;
            q[3 * i + 1] = y;
            q[3 * i + 2] = th;
            v[3 * i] = -velocity;
        }
        BeamState {
            q,
            v,
            a: DVector::zeros(3 * n),
        }
    }

    /// The stretch-free shape with nodal tangent angles `theta` (rad, length N + 1) and node 0 at `head`
    /// (m), at rest. Each element's chord takes the mean of its end angles and the length of the circular
    /// arc through them, L_e sinc((theta_(i+1) - theta_i) / 2), so the axial penalty starts unloaded.
    pub fn from_tangent_angles(params: &BeamParams, head: [f64; 2], theta: &[f64]) -> Result<BeamState, BeamError> {
        let n = params.nodes();
        if theta.len() != n {
            return Err(BeamError::WrongLength {
                what: "theta",
                expected: n,
                got: theta.len(),
            });
        }
        let le = params.element_length();
        let mut q = DVector::zeros(3 * n);
        q[0] = head[0];
        q[1] = head[1];
        for i in 0..n {
            q[3 * i + 2] = theta[i];
            if i + 1 < n {
                let beta = 0.5 * (theta[i] + theta[i + 1]);
                let chord = le * element::sinc3(0.5 * (theta[i + 1] - theta[i])).0;
                q[3 * i + 3] = q[3 * i] + chord * beta.cos();
                q[3 * i + 4] = q[3 * i + 1] + chord * beta.sin();
            }
        }
        Ok(BeamState {
            q,
            v: DVector::zeros(3 * n),
            a: DVector::zeros(3 * n),
        })
    }
}
