//! The loads of a solved flow, one function per [`LoadModel`](super::LoadModel) (see the module docs of
//! [`crate::fluid`] for both), their totals, and the leading-edge singularity of the pressure model.

use super::linear::DenseLu;
use super::{BodyKinematics, FluidError, PanelMethod, point_vortex};
use nalgebra::{DMatrix, DVector};
use std::f64::consts::PI;

/// Calibration factor kappa of the leading-edge vortex for `panels` equal panels: the discrete steady
/// flat-plate solution's leading node vortex is kappa * 2 A sqrt(h) where the continuous sheet's exact
/// integral over the first panel (of the effective plate, see [`le_singularity`]) is 2 A sqrt(h) to leading
/// order. The self-similar leading-edge singularity is resolved by the same discrete pattern at every panel
/// size, so kappa tends to a constant (about 0.80) instead of 1 as panels are refined.
pub fn le_calibration(panels: usize) -> f64 {
    let n = panels;
    let h = 1.0 / n as f64;
    // Unit chord along +x, stream (1, 1): angle of attack 1 in the linear theory, A = 2 U alpha sqrt(c) = 2.
    let mut a = DMatrix::zeros(n, n);
    let mut b = DVector::zeros(n);
    for j in 0..n {
        let cx = (j as f64 + 0.5) * h;
        for i in 0..n {
            let (_, v) = point_vortex(cx, 0.0, i as f64 * h, 0.0);
            a[(j, i)] = v;
        }
        b[j] = -1.0;
    }
    let mut lu = DenseLu::new(n);
    assert!(lu.factor(&a), "the steady plate system is regular");
    lu.solve_in_place(&mut b);
    b[0].abs() / (2.0 * 2.0 * h.sqrt())
}

/// Strength A of the leading-edge singularity gamma ~ A / sqrt(xi) (m^1.5/s) from the leading node vortex
/// `g0` (m^2/s), the first panel length `h0` (m) and the calibration `kappa` of [`le_calibration`].
///
/// Node vortex k stands for the sheet over [k h, (k+1) h] of an effective plate whose leading edge is a
/// quarter panel ahead of node 0 (vortices at the nodes with midpoint collocation are the classical
/// quarter/three-quarter lumped-vortex scheme shifted by a quarter panel), hence g0 = kappa 2 A sqrt(h0).
pub fn le_singularity(g0: f64, h0: f64, kappa: f64) -> f64 {
    g0 / (2.0 * kappa * h0.sqrt())
}

/// dmu_j/dt (m^2/s^2) following panel j, from the trial's and the two committed potential jumps with the
/// backward-difference weights `(c0, c1, c2)`.
#[inline(always)]
fn potential_jump_rate((c0, c1, c2): (f64, f64, f64), mu: &[f64], mu1: &[f64], mu2: &[f64], j: usize) -> f64 {
    c0 * mu[j] + c1 * mu1[j] + c2 * mu2[j]
}

impl PanelMethod {
    /// [`LoadModel::VortexForce`](super::LoadModel::VortexForce): the unsteady potential-jump term on each
    /// panel, Kutta–Joukowski on each node vortex, and the force of creating the shed particle away from the
    /// trailing-edge node, into the trial's loads (nodal forces, suction, pressure jumps).
    pub(super) fn vortex_force_loads(&mut self, body: &BodyKinematics, weights: (f64, f64, f64)) {
        let n = self.n;
        let [ux, uy] = self.p.stream_velocity;
        let kernel = self.p.kernel;
        let rho = self.p.density;
        let (c0, _, c2) = weights;
        let (w, tr, c) = (&mut self.work, &mut self.trial, &self.committed);
        let [sx, sy, gs] = tr.shed;
        let (xte, yte) = (body.x[n], body.y[n]);
        // Velocity at each node vortex relative to the node.
        w.un.fill(ux);
        w.vn.fill(uy);
        self.wake
            .add_trial_velocity(&body.x[..n], &body.y[..n], &mut w.un, &mut w.vn);
        for i in 0..n {
            let (xi, yi) = (body.x[i], body.y[i]);
            let (mut u, mut v) = kernel.velocity(xi, yi, sx, sy, gs);
            for k in 0..n {
                if k != i {
                    let (du, dv) = point_vortex(xi, yi, body.x[k], body.y[k]);
                    u += du * tr.gamma[k];
                    v += dv * tr.gamma[k];
                }
            }
            w.un[i] += u - body.u[i];
            w.vn[i] += v - body.v[i];
        }
        let loads = &mut tr.loads;
        loads.fx.fill(0.0);
        loads.fy.fill(0.0);
        let mut tangential = [0.0; 2];
        for j in 0..n {
            let dmu = potential_jump_rate(weights, &tr.mu, &c.mu1, &c.mu2, j);
            let fxj = 0.5 * rho * dmu * w.len[j] * w.nx[j];
            let fyj = 0.5 * rho * dmu * w.len[j] * w.ny[j];
            loads.fx[j] += fxj;
            loads.fy[j] += fyj;
            loads.fx[j + 1] += fxj;
            loads.fy[j + 1] += fyj;
            // Kutta-Joukowski on node vortex j, rho Gamma (w x e_z), w its velocity relative to the body.
            let g = rho * tr.gamma[j];
            let (mut kx, mut ky) = (g * w.vn[j], -g * w.un[j]);
            let ft = kx * w.tx[j] + ky * w.ty[j];
            if !self.p.leading_edge_suction {
                kx -= ft * w.tx[j];
                ky -= ft * w.ty[j];
            } else {
                tangential[0] += ft * w.tx[j];
                tangential[1] += ft * w.ty[j];
            }
            loads.fx[j] += kx;
            loads.fy[j] += ky;
            loads.pressure_jump[j] = rho * dmu + (kx * w.nx[j] + ky * w.ny[j]) / w.len[j];
        }
        // Creating the shed particle at s rather than at the trailing-edge node, where the potential-jump
        // term books the bound circulation's loss: rho (Gamma_s / dt) (r_N - s) x e_z.
        let g = rho * c0 * gs;
        let (dx, dy) = (xte - sx, yte - sy);
        let (mut cx, mut cy) = (g * dy, -g * dx);
        let [px, py, pg] = c.shed;
        let g = rho * c2 * pg;
        let (dx, dy) = (xte - px, yte - py);
        cx -= g * dy;
        cy += g * dx;
        loads.fx[n] += cx;
        loads.fy[n] += cy;
        loads.suction = tangential;
    }

    /// [`LoadModel::Pressure`](super::LoadModel::Pressure): the lumped-vortex Bernoulli pressure jump at the
    /// panel midpoints and the calibrated leading-edge suction on node 0, into the trial's loads.
    pub(super) fn pressure_loads(&mut self, weights: (f64, f64, f64)) {
        let n = self.n;
        let [ux, uy] = self.p.stream_velocity;
        let rho = self.p.density;
        let (w, tr, c) = (&self.work, &mut self.trial, &self.committed);
        let loads = &mut tr.loads;
        loads.fx.fill(0.0);
        loads.fy.fill(0.0);
        for j in 0..n {
            let mut vt = w.tx[j] * (ux + w.uw[j]) + w.ty[j] * (uy + w.vw[j]);
            for i in 0..=n {
                vt += w.tang[(j, i)] * w.sol[i];
            }
            let vbt = w.tx[j] * w.vcx[j] + w.ty[j] * w.vcy[j];
            let dmu = potential_jump_rate(weights, &tr.mu, &c.mu1, &c.mu2, j);
            let dp = rho * (dmu - (vt - vbt) * tr.gamma[j] / w.len[j]);
            loads.pressure_jump[j] = dp;
            let fxj = 0.5 * dp * w.len[j] * w.nx[j];
            let fyj = 0.5 * dp * w.len[j] * w.ny[j];
            loads.fx[j] += fxj;
            loads.fy[j] += fyj;
            loads.fx[j + 1] += fxj;
            loads.fy[j + 1] += fyj;
        }
        loads.suction = [0.0; 2];
        if self.p.leading_edge_suction {
            let a = le_singularity(tr.gamma[0], w.len[0], self.le_kappa);
            let s = 0.25 * PI * rho * a * a;
            loads.suction = [-s * w.tx[0], -s * w.ty[0]];
            loads.fx[0] += loads.suction[0];
            loads.fy[0] += loads.suction[1];
        }
    }

    /// The totals of the trial's nodal loads on `body`: force, power, circulations (`bound_circulation`
    /// m^2/s) and the nodes they act at; refuses a non-finite result.
    pub(super) fn finish_loads(
        &mut self,
        t_new: f64,
        body: &BodyKinematics,
        bound_circulation: f64,
    ) -> Result<(), FluidError> {
        let n = self.n;
        let tr = &mut self.trial;
        let loads = &mut tr.loads;
        let (mut fx, mut fy, mut power) = (0.0, 0.0, 0.0);
        for i in 0..=n {
            fx += loads.fx[i];
            fy += loads.fy[i];
            power -= loads.fx[i] * body.u[i] + loads.fy[i] * body.v[i];
        }
        loads.force = [fx, fy];
        loads.power = power;
        loads.bound_circulation = bound_circulation;
        loads.shed_circulation = tr.shed[2];
        loads.x.copy_from_slice(body.x);
        loads.y.copy_from_slice(body.y);
        if !(fx.is_finite() && fy.is_finite() && power.is_finite()) {
            return Err(FluidError::NonFiniteSolution { t: t_new });
        }
        Ok(())
    }
}
