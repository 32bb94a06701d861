//! The phases of a solve, each on its own: the panel geometry, the shed particle's place, the influence
//! system, its solution (LU or the paper's Newton inverse), the strengths and the time-derivative weights;
//! with the trial they fill and the workspace they use. The loads of each model are in `loads.rs`.

use super::{
    BodyKinematics, FluidError, FluidParams, Loads, PanelMethod, QUARTER_PANEL_OFFSET, Shedding, SolveStats,
    point_vortex, shedding,
};
use crate::config::LinearSolver;
use crate::cost::PhaseTimer;
use crate::fluid::linear::{DenseLu, NewtonInverse};
use crate::wake::BodyNodes;
use nalgebra::{DMatrix, DVector};

/// The results of the last solve, at its new time: what the commit accepts.
pub(super) struct Trial {
    /// (t_new, dt) (s) of the last successful solve, until the commit accepts it.
    pub(super) solved: Option<(f64, f64)>,
    /// The particle the solve would shed: (x (m), y (m), circulation (m^2/s)).
    pub(super) shed: [f64; 3],
    /// Node vortex strengths (m^2/s), nodes 0..=N (the trailing-edge entry is zero).
    pub(super) gamma: Vec<f64>,
    /// Potential jumps on the panels (m^2/s).
    pub(super) mu: Vec<f64>,
    /// The loads, and in `loads.x`, `loads.y` the node positions of the solved body (m), which the commit
    /// takes as the bound vortices' (the fluid's own copy of the body: the next step's solves see a new one).
    pub(super) loads: Loads,
    pub(super) stats: SolveStats,
}

impl Trial {
    pub(super) fn with_nodes(nodes: usize) -> Self {
        Trial {
            solved: None,
            shed: [0.0; 3],
            gamma: vec![0.0; nodes],
            mu: vec![0.0; nodes - 1],
            loads: Loads::with_nodes(nodes),
            stats: SolveStats::default(),
        }
    }

    /// The solved body's nodes (m): where the loads act and the step's crossings are tested.
    pub(super) fn solved_nodes(&self) -> BodyNodes<'_> {
        BodyNodes {
            x: &self.loads.x,
            y: &self.loads.y,
        }
    }
}

/// Scratch of a solve: the panel geometry at its time, the wake's velocities at the body, the influence
/// system and its solvers. Nothing in it outlives a solve except the Newton inverse the commit keeps.
pub(super) struct Workspace {
    /// Unit tangents of the panels (head to tail).
    pub(super) tx: Vec<f64>,
    pub(super) ty: Vec<f64>,
    /// Unit normals (the tangent rotated +90 degrees).
    pub(super) nx: Vec<f64>,
    pub(super) ny: Vec<f64>,
    /// Panel lengths (m).
    pub(super) len: Vec<f64>,
    /// Collocation points, the panel midpoints (m).
    pub(super) cx: Vec<f64>,
    pub(super) cy: Vec<f64>,
    /// Velocities of the collocation points (m/s), the mean of the end nodes'.
    pub(super) vcx: Vec<f64>,
    pub(super) vcy: Vec<f64>,
    /// The trial wake's velocity at the collocation points (m/s).
    pub(super) uw: Vec<f64>,
    pub(super) vw: Vec<f64>,
    /// Velocity relative to the node at the node vortices (m/s), for the vortex-force loads.
    pub(super) un: Vec<f64>,
    pub(super) vn: Vec<f64>,
    /// Influence matrix: N no-penetration rows (normal velocity per unit strength) and Kelvin's row.
    pub(super) a: DMatrix<f64>,
    /// Tangential velocity per unit strength at the collocation points, for the pressure loads.
    pub(super) tang: DMatrix<f64>,
    pub(super) rhs: DVector<f64>,
    /// The solution: node vortices 0..N-1 and the shed particle's circulation (m^2/s).
    pub(super) sol: DVector<f64>,
    lu: DenseLu,
    /// The inverse of `a` (Newton solver).
    pub(super) inv: DMatrix<f64>,
    newton: NewtonInverse,
    /// Wall time of the trial wake's evaluation at the collocation points, when measured.
    wake_at_body_time: PhaseTimer,
}

impl Workspace {
    pub(super) fn with_nodes(nodes: usize) -> Self {
        let n = nodes - 1;
        let m = n + 1;
        let zn = || vec![0.0; n];
        Workspace {
            tx: zn(),
            ty: zn(),
            nx: zn(),
            ny: zn(),
            len: zn(),
            cx: zn(),
            cy: zn(),
            vcx: zn(),
            vcy: zn(),
            uw: zn(),
            vw: zn(),
            un: zn(),
            vn: zn(),
            a: DMatrix::zeros(m, m),
            tang: DMatrix::zeros(n, m),
            rhs: DVector::zeros(m),
            sol: DVector::zeros(m),
            lu: DenseLu::new(m),
            inv: DMatrix::zeros(m, m),
            newton: NewtonInverse::new(m),
            wake_at_body_time: PhaseTimer::default(),
        }
    }

    /// Panel geometry of `body` at time `t` (s).
    pub(super) fn geometry(&mut self, t: f64, body: &BodyKinematics) -> Result<(), FluidError> {
        for j in 0..self.len.len() {
            let dx = body.x[j + 1] - body.x[j];
            let dy = body.y[j + 1] - body.y[j];
            let l = dx.hypot(dy);
            if l.is_nan() || l <= 0.0 {
                return Err(FluidError::DegeneratePanel { t, panel: j });
            }
            self.len[j] = l;
            self.tx[j] = dx / l;
            self.ty[j] = dy / l;
            self.nx[j] = -dy / l;
            self.ny[j] = dx / l;
            self.cx[j] = 0.5 * (body.x[j] + body.x[j + 1]);
            self.cy[j] = 0.5 * (body.y[j] + body.y[j + 1]);
            self.vcx[j] = 0.5 * (body.u[j] + body.u[j + 1]);
            self.vcy[j] = 0.5 * (body.v[j] + body.v[j + 1]);
        }
        Ok(())
    }

    /// Solves the assembled system into `sol`, by LU or by the Newton inverse refined from
    /// `previous_inverse` (column-major, the last committed step's) when there is one.
    pub(super) fn solve_linear(
        &mut self,
        p: &FluidParams,
        previous_inverse: Option<&[f64]>,
        stats: &mut SolveStats,
        t: f64,
    ) -> Result<(), FluidError> {
        match p.linear_solver {
            LinearSolver::Lu => {
                if !self.lu.factor(&self.a) {
                    return Err(FluidError::SingularSystem { t });
                }
                self.sol.copy_from(&self.rhs);
                self.lu.solve_in_place(&mut self.sol);
                stats.newton_iterations = 0;
                stats.newton_residual = 0.0;
            }
            LinearSolver::NewtonInverse => {
                let mut converged = false;
                if let Some(previous) = previous_inverse {
                    self.inv.as_mut_slice().copy_from_slice(previous);
                    let (it, res) =
                        self.newton
                            .refine(&self.a, &mut self.inv, p.newton_tolerance, p.newton_max_iterations);
                    stats.newton_iterations = it;
                    stats.newton_residual = res;
                    converged = res <= p.newton_tolerance;
                    if !converged {
                        stats.newton_fallbacks += 1;
                    }
                }
                if !converged {
                    if !self.lu.factor(&self.a) {
                        return Err(FluidError::SingularSystem { t });
                    }
                    self.lu.inverse_into(&mut self.inv, &mut self.sol);
                    // One Newton update polishes the LU inverse to the same accuracy as the iteration.
                    let (_, res) = self.newton.refine(&self.a, &mut self.inv, p.newton_tolerance, 1);
                    stats.newton_residual = res;
                }
                self.sol.gemv(1.0, &self.inv, &self.rhs, 0.0);
            }
        }
        Ok(())
    }
}

impl PanelMethod {
    /// Starts measuring (from zero) or stops measuring the wall time of the trial wake's evaluation at the
    /// collocation points in [`PanelMethod::solve`].
    pub fn measure_wake_at_body_time(&mut self, on: bool) {
        self.work.wake_at_body_time = PhaseTimer::new(on);
    }

    /// Wall time (s) of the trial wake's evaluation at the collocation points since
    /// [`PanelMethod::measure_wake_at_body_time`] (0 if off).
    pub fn wake_at_body_time(&self) -> f64 {
        self.work.wake_at_body_time.seconds()
    }

    /// `start`'s flow: the potential flow of the body's motion with zero net circulation and no Kutta
    /// condition (the geometry already computed), taken as the committed state at `t` (s).
    pub(super) fn initial_flow(&mut self, t: f64, body: &BodyKinematics) -> Result<(), FluidError> {
        let n = self.n;
        let [ux, uy] = self.p.stream_velocity;
        let w = &mut self.work;
        for j in 0..n {
            for i in 0..=n {
                let (u, v) = point_vortex(w.cx[j], w.cy[j], body.x[i], body.y[i]);
                w.a[(j, i)] = w.nx[j] * u + w.ny[j] * v;
            }
            w.rhs[j] = w.nx[j] * (w.vcx[j] - ux) + w.ny[j] * (w.vcy[j] - uy);
        }
        for i in 0..=n {
            w.a[(n, i)] = 1.0;
        }
        w.rhs[n] = 0.0;
        if !w.lu.factor(&w.a) {
            return Err(FluidError::SingularSystem { t });
        }
        w.lu.solve_in_place(&mut w.rhs);
        let c = &mut self.committed;
        let mut acc = 0.0;
        for j in 0..n {
            acc += w.rhs[j];
            c.mu1[j] = -acc;
        }
        c.mu2.copy_from_slice(&c.mu1);
        for i in 0..=n {
            c.bound_gamma[i] = w.rhs[i];
        }
        c.bound_x.copy_from_slice(body.x);
        c.bound_y.copy_from_slice(body.y);
        c.history = 1;
        c.last_dt = 0.0;
        c.trailing_edge = [body.x[n], body.y[n]];
        c.shed = [body.x[n], body.y[n], 0.0];
        c.started = true;
        Ok(())
    }

    /// Where the particle shed in a step `dt` (s) to the body `body` goes (m): `shed_fraction` of the
    /// trailing edge's path relative to the far fluid over the step behind a point ahead of the node on the
    /// last panel, a quarter panel or the lattice rule's distance ([`shedding`]).
    pub(super) fn shed_position(&self, dt: f64, body: &BodyKinematics) -> [f64; 2] {
        let n = self.n;
        let [ux, uy] = self.p.stream_velocity;
        let f = self.p.shed_fraction;
        let (xte, yte) = (body.x[n], body.y[n]);
        let w = &self.work;
        let h = w.len[n - 1];
        let te = self.committed.trailing_edge;
        // The trailing edge's path relative to the far fluid over the step, reversed.
        let (px, py) = (te[0] - xte + ux * dt, te[1] - yte + uy * dt);
        // The particle goes f of that path behind a point `ahead` ahead of the node on the last panel.
        let ahead = match self.p.shedding {
            Shedding::QuarterPanel => QUARTER_PANEL_OFFSET * h,
            Shedding::Lattice => {
                let spacing = px.hypot(py) / h;
                let first_step = self.wake.first_step_weight(dt, self.committed.last_dt);
                (0.5 + f * spacing - shedding::lattice_distance(spacing, first_step)) * h
            }
        };
        [xte + f * px - ahead * w.tx[n - 1], yte + f * py - ahead * w.ty[n - 1]]
    }

    /// The influence system of the body (the geometry already computed) with the shed particle at `shed_at`
    /// (m): no penetration at the collocation points against the free stream and the trial wake, and
    /// Kelvin's theorem with the wake's circulation (what far-wake management removed included).
    pub(super) fn assemble(&mut self, body: &BodyKinematics, shed_at: [f64; 2]) {
        let n = self.n;
        let [ux, uy] = self.p.stream_velocity;
        let [sx, sy] = shed_at;
        let w = &mut self.work;
        // Wake velocity at the collocation points (trial wake at t_new).
        w.uw.fill(0.0);
        w.vw.fill(0.0);
        let timed = w.wake_at_body_time.start();
        self.wake.add_trial_velocity(&w.cx, &w.cy, &mut w.uw, &mut w.vw);
        w.wake_at_body_time.stop(timed);

        let kernel = self.p.kernel;
        for j in 0..n {
            let (cx, cy) = (w.cx[j], w.cy[j]);
            for i in 0..n {
                let (u, v) = point_vortex(cx, cy, body.x[i], body.y[i]);
                w.a[(j, i)] = w.nx[j] * u + w.ny[j] * v;
                w.tang[(j, i)] = w.tx[j] * u + w.ty[j] * v;
            }
            let (u, v) = kernel.velocity(cx, cy, sx, sy, 1.0);
            w.a[(j, n)] = w.nx[j] * u + w.ny[j] * v;
            w.tang[(j, n)] = w.tx[j] * u + w.ty[j] * v;
            let rx = w.vcx[j] - ux - w.uw[j];
            let ry = w.vcy[j] - uy - w.vw[j];
            w.rhs[j] = w.nx[j] * rx + w.ny[j] * ry;
        }
        for i in 0..=n {
            w.a[(n, i)] = 1.0;
        }
        w.rhs[n] = -self.wake.particles().total_circulation() - self.wake.far_wake().removed_circulation();
    }

    /// The solved strengths into the trial: node vortices, the shed particle at `shed_at` (m) with its
    /// circulation, the potential jumps. Returns the bound circulation (m^2/s).
    pub(super) fn take_strengths(&mut self, t_new: f64, shed_at: [f64; 2]) -> Result<f64, FluidError> {
        let n = self.n;
        let (tr, sol) = (&mut self.trial, &self.work.sol);
        for i in 0..n {
            tr.gamma[i] = sol[i];
        }
        tr.gamma[n] = 0.0;
        let gs = sol[n];
        tr.shed = [shed_at[0], shed_at[1], gs];
        let mut acc = 0.0;
        for j in 0..n {
            acc += tr.gamma[j];
            tr.mu[j] = -acc;
        }
        if !(acc.is_finite() && gs.is_finite()) {
            return Err(FluidError::NonFiniteSolution { t: t_new });
        }
        Ok(acc)
    }

    /// Weights (c0, c1, c2) of the backward difference dmu/dt = c0 mu + c1 mu1 + c2 mu2 following the panels
    /// for a step `dt` (s): second order once two steps are known, first order on the first step.
    pub(super) fn time_derivative_weights(&self, dt: f64) -> (f64, f64, f64) {
        let c = &self.committed;
        if self.second_order() {
            let (h1, h2) = (dt, c.last_dt);
            (
                (2.0 * h1 + h2) / (h1 * (h1 + h2)),
                -(h1 + h2) / (h1 * h2),
                h1 / (h2 * (h1 + h2)),
            )
        } else {
            (1.0 / dt, -1.0 / dt, 0.0)
        }
    }

    /// The weight of the new value in the next solve's backward difference dmu/dt for a step `dt` (s), times
    /// dt (dimensionless): 1 on the first step (first order), (2 + r) / (1 + r) after a step of r dt, so 3/2
    /// at constant dt. The coupling scales the added mass by it ([`crate::coupling`]).
    pub fn new_value_weight(&self, dt: f64) -> f64 {
        if self.second_order() {
            let r = self.committed.last_dt / dt;
            (2.0 + r) / (1.0 + r)
        } else {
            1.0
        }
    }

    /// Whether the history holds two solved states and so the backward difference is second order.
    fn second_order(&self) -> bool {
        let c = &self.committed;
        c.history >= 2 && c.last_dt > 0.0
    }
}
