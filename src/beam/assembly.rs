//! Assembly: the residual of internal, external, inertial and added-mass forces with the consistent Newton
//! tangent, the public internal force, and the static stiffness matrix.

use super::element::{self, ElementProps};
use super::{Beam, BeamError, BeamParams, BeamState, StepLoads};
use nalgebra::{DMatrix, DVector, Matrix6};

/// What a residual evaluation includes.
#[derive(Clone, Copy)]
pub(super) struct Eval<'a> {
    pub(super) loads: &'a StepLoads<'a>,
    /// The Bossak constants of a step; `None` for a static solve (no inertia, no damping).
    pub(super) dynamic: Option<Dyn>,
    /// Fraction of the loads applied (load stepping of a static solve).
    pub(super) load_factor: f64,
}

#[derive(Clone, Copy)]
pub(super) struct Dyn {
    pub(super) dt: f64,
    pub(super) alpha: f64,
    pub(super) beta: f64,
    pub(super) gamma: f64,
}

impl Dyn {
    /// The constants of a Wood–Bossak–Zienkiewicz step `dt` (s) with `alpha` = alpha_B: gamma = 1/2 - alpha_B,
    /// beta = (1 - alpha_B)^2 / 4.
    pub(super) fn bossak(dt: f64, alpha: f64) -> Dyn {
        Dyn {
            dt,
            alpha,
            beta: 0.25 * (1.0 - alpha) * (1.0 - alpha),
            gamma: 0.5 - alpha,
        }
    }
}

impl Beam {
    /// Element DOFs of the trial, translated so node 1 is at the origin (the element is translation
    /// invariant), the chord formed from committed differences plus increment differences.
    #[inline]
    pub(super) fn element_dofs(q: &DVector<f64>, d: &DVector<f64>, e: usize) -> [f64; 6] {
        let b = 3 * e;
        [
            0.0,
            0.0,
            q[b + 2] + d[b + 2],
            (q[b + 3] - q[b]) + (d[b + 3] - d[b]),
            (q[b + 4] - q[b + 1]) + (d[b + 4] - d[b + 1]),
            q[b + 5] + d[b + 5],
        ]
    }

    /// Residual into ws.r and (if `tangent`) the Newton matrix into ws.k; returns the scaled residual norm
    /// over the free DOFs.
    pub(super) fn assemble(&mut self, eval: &Eval, tangent: bool) -> f64 {
        // A static solve has no rates, hence no damping.
        let props = if eval.dynamic.is_some() {
            self.props
        } else {
            ElementProps { eta: 0.0, ..self.props }
        };
        self.assemble_with(*eval, tangent, props)
    }

    pub(super) fn assemble_with(&mut self, eval: Eval, tangent: bool, props: ElementProps) -> f64 {
        let loads = eval.loads;
        let lf = eval.load_factor;
        let nn = self.nodes();
        let r = &mut self.ws.r;
        let k = &mut self.ws.k;
        r.fill(0.0);
        if tangent {
            k.fill(0.0);
            self.ws.step_factors = false;
        }
        let cv = match eval.dynamic {
            Some(d) => d.gamma / (d.beta * d.dt),
            None => 0.0,
        };
        let mut ke = Matrix6::zeros();
        for e in 0..self.params.elements {
            let mut ve = [0.0; 6];
            let qe = Self::element_dofs(&self.state.q, &self.ws.delta, e);
            ve.copy_from_slice(&self.trial.v.as_slice()[3 * e..3 * e + 6]);
            let ma = [lf * loads.active_moment[e], lf * loads.active_moment[e + 1]];
            let fe = element::internal_force(&props, &qe, &ve, ma, cv, tangent.then_some(&mut ke));
            for i in 0..6 {
                r[3 * e + i] += fe[i];
            }
            if tangent {
                for j in 0..6 {
                    for i in 0..6 {
                        k[(3 * e + i, 3 * e + j)] += ke[(i, j)];
                    }
                }
            }
        }
        for i in 0..nn {
            r[3 * i] -= lf * loads.force_x[i];
            r[3 * i + 1] -= lf * loads.force_y[i];
        }
        if let Some(d) = eval.dynamic {
            let w = (1.0 - d.alpha) / (d.beta * d.dt * d.dt);
            for i in 0..3 * nn {
                let m = self.mass[i];
                r[i] += m * ((1.0 - d.alpha) * self.trial.a[i] + d.alpha * self.state.a[i]);
                if tangent {
                    k[(i, i)] += m * w;
                }
            }
            if let Some(am) = &loads.added_mass {
                // M_A (a - a_ref) on the translations, as one product over the interface layout (x, y of each
                // node) scattered into the DOF layout.
                let (da, force) = (&mut self.ws.interface_change, &mut self.ws.interface_force);
                for (node, pair) in da.as_mut_slice().chunks_exact_mut(2).enumerate() {
                    pair[0] = self.trial.a[3 * node] - am.reference_acceleration[2 * node];
                    pair[1] = self.trial.a[3 * node + 1] - am.reference_acceleration[2 * node + 1];
                }
                force.gemv(1.0, am.matrix, da, 0.0);
                for (node, pair) in force.as_slice().chunks_exact(2).enumerate() {
                    r[3 * node] += pair[0];
                    r[3 * node + 1] += pair[1];
                }
                if tangent {
                    let wa = 1.0 / (d.beta * d.dt * d.dt);
                    for j in 0..2 * nn {
                        let dj = 3 * (j / 2) + j % 2;
                        for i in 0..2 * nn {
                            let di = 3 * (i / 2) + i % 2;
                            k[(di, dj)] += am.matrix[(i, j)] * wa;
                        }
                    }
                }
            }
        }
        // Scaled norm over the free DOFs.
        let p = &self.params;
        let mut fmax: f64 = 0.0;
        let mut mmax: f64 = 0.0;
        for i in 0..nn {
            fmax = fmax.max(loads.force_x[i].abs()).max(loads.force_y[i].abs());
            mmax = mmax.max(loads.active_moment[i].abs());
        }
        let fs = p.bending_stiffness / (p.length * p.length) + lf * (fmax + mmax / p.length);
        self.ws.force_scale = fs;
        let first = if loads.head.is_some() { 1 } else { 0 };
        let mut res: f64 = 0.0;
        for node in first..nn {
            res = res
                .max(r[3 * node].abs() / fs)
                .max(r[3 * node + 1].abs() / fs)
                .max(r[3 * node + 2].abs() / (fs * p.length));
        }
        if r.iter().any(|x| !x.is_finite()) {
            return f64::NAN;
        }
        res
    }

    /// Internal nodal forces F_int(q, v) under the active moment `active_moment` (length N + 1) into `out`
    /// (length 3(N+1); N per unit span for translations, N m for rotations). Damping uses `v`.
    pub fn internal_force(&self, state: &BeamState, active_moment: &[f64], out: &mut [f64]) -> Result<(), BeamError> {
        let n = self.nodes();
        if active_moment.len() != n {
            return Err(BeamError::WrongLength {
                what: "active_moment",
                expected: n,
                got: active_moment.len(),
            });
        }
        if out.len() != 3 * n || state.q.len() != 3 * n || state.v.len() != 3 * n {
            return Err(BeamError::WrongLength {
                what: "internal_force out/state",
                expected: 3 * n,
                got: out.len(),
            });
        }
        out.fill(0.0);
        for e in 0..self.params.elements {
            let mut qe = [0.0; 6];
            let mut ve = [0.0; 6];
            qe.copy_from_slice(&state.q.as_slice()[3 * e..3 * e + 6]);
            ve.copy_from_slice(&state.v.as_slice()[3 * e..3 * e + 6]);
            let fe = element::internal_force(
                &self.props,
                &qe,
                &ve,
                [active_moment[e], active_moment[e + 1]],
                0.0,
                None,
            );
            for i in 0..6 {
                out[3 * e + i] += fe[i];
            }
        }
        Ok(())
    }

    /// Static tangent stiffness dF_int/dq (no damping, no active moment) at `q`, 3(N+1) square.
    pub fn stiffness_matrix(&self, q: &DVector<f64>) -> DMatrix<f64> {
        stiffness_matrix(&self.params, q)
    }
}

/// Static tangent stiffness dF_int/dq of a beam with `params` at `q` (no damping, no active moment).
pub fn stiffness_matrix(params: &BeamParams, q: &DVector<f64>) -> DMatrix<f64> {
    let n = 3 * params.nodes();
    let mut k = DMatrix::zeros(n, n);
    let mut ke = Matrix6::zeros();
    let props = ElementProps {
        eta: 0.0,
        ..params.element_props()
    };
    {
        for e in 0..params.elements {
            let mut qe = [0.0; 6];
            qe.copy_from_slice(&q.as_slice()[3 * e..3 * e + 6]);
            element::internal_force(&props, &qe, &[0.0; 6], [0.0, 0.0], 0.0, Some(&mut ke));
            for j in 0..6 {
                for i in 0..6 {
                    k[(3 * e + i, 3 * e + j)] += ke[(i, j)];
                }
            }
        }
    }
    k
}
