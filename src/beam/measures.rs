//! Quantities measured on a state: nodal curvature, kinetic and strain energy, and the body's curve length.

use super::element;
use super::{Beam, BeamState};

impl Beam {
    /// Curvature (1/m) at the nodes into `out` (length N + 1): the mean of the linear element curvatures
    /// meeting at a node, the element-end value at the two ends.
    pub fn curvature_at_nodes(&self, state: &BeamState, out: &mut [f64]) {
        let n = self.nodes();
        let l0 = self.props.l0;
        out[..n].fill(0.0);
        for e in 0..self.params.elements {
            let mut qe = [0.0; 6];
            qe.copy_from_slice(&state.q.as_slice()[3 * e..3 * e + 6]);
            let d = element::local(&self.props, &qe);
            let k0 = (-4.0 * d.t1 - 2.0 * d.t2) / l0;
            let k1 = (2.0 * d.t1 + 4.0 * d.t2) / l0;
            let w0 = if e == 0 { 1.0 } else { 0.5 };
            let w1 = if e + 1 == self.params.elements { 1.0 } else { 0.5 };
            out[e] += w0 * k0;
            out[e + 1] += w1 * k1;
        }
    }

    /// Kinetic energy 1/2 v^T M v (J per unit span).
    pub fn kinetic_energy(&self, state: &BeamState) -> f64 {
        0.5 * state
            .v
            .iter()
            .zip(self.mass.iter())
            .map(|(v, m)| m * v * v)
            .sum::<f64>()
    }

    /// Length of the body curve the nodes and their tangent angles define (m): each element's chord divided
    /// by sinc((theta_(i+1) - theta_i) / 2), the arc of the circle with those end tangents. It is L for an
    /// in-extensible beam in any bent shape (the plain polygon is short by about kappa^2 L_e^2 / 24), so it
    /// measures stretch alone.
    pub fn curve_length(&self, state: &BeamState) -> f64 {
        let q = &state.q;
        (0..self.params.elements)
            .map(|e| {
                let chord = (q[3 * e + 3] - q[3 * e]).hypot(q[3 * e + 4] - q[3 * e + 1]);
                let half = 0.5 * element::wrap(q[3 * e + 5] - q[3 * e + 2]);
                chord / element::sinc3(half).0
            })
            .sum()
    }

    /// Elastic energy of bending and axial stretch (J per unit span).
    pub fn strain_energy(&self, state: &BeamState) -> f64 {
        (0..self.params.elements)
            .map(|e| {
                let mut qe = [0.0; 6];
                qe.copy_from_slice(&state.q.as_slice()[3 * e..3 * e + 6]);
                element::strain_energy(&self.props, &qe)
            })
            .sum()
    }
}
