//! The wake's share: aerodynamic stiffness and damping of the modes from a linearised, frequency-domain
//! panel model of the straight body in a stream U (the body swimming head first at U), with a planar wake.
//!
//! **Model.** The body is the segment [0, L] on the x axis, head at x = 0, the stream U along +x. M panels
//! of length h = L / M each carry a point vortex Gamma_j (counter-clockwise positive) at its quarter point
//! xi_j = (j + 1/4) h and a collocation point at its three-quarter point x_i = (i + 3/4) h (the lumped-vortex
//! rule, which puts the Kutta condition at the trailing edge implicitly). The lateral motion is
//! y(x, t) = Re(y^(x) e^(s t)), s = i omega; no penetration asks the induced velocity at x_i to be
//! s y^ + U dy^/dx. The wake is the planar sheet x > L convected at U: Kelvin's theorem makes it
//! gamma_w(x) = -(s / U) Gamma_b e^(-s (x - L) / U), Gamma_b = sum Gamma_j, which induces at x_i
//! (s / (2 pi U)) e^(sigma a) E1(sigma a) Gamma_b with sigma = s / U, a = L - x_i (E1 the exponential
//! integral: the sheet integrated in closed form, no wake truncation). The lateral force on panel j is the
//! linearised unsteady Bernoulli load -rho (U Gamma_j + s int_panel dPhi dx), dPhi the potential jump
//! sum_{k<j} Gamma_k ahead of the panel's vortex and sum_{k<=j} behind it (after Katz & Plotkin §13.2).
//!
//! **The share.** As U -> 0 at fixed omega the sheet collapses onto a point vortex -Gamma_b at the trailing
//! edge, and the loads tend to the non-circulatory (added-mass) ones, which the fluid-loaded modes already
//! hold. The wake's share is the panel model's modal force at U minus the same at U -> 0:
//! Q_w(omega) = Q(omega; U) - Q(omega; 0+), the circulatory forces of Theodorsen's theory and the stream's
//! U-dependent non-circulatory terms. It is zero at U = 0, so the onset at rest is the model without wake.
//! With it, the roots solve det(Delta(lambda) - Q_w(Im lambda)) = 0, Q_w frozen at the root's own frequency
//! and updated until the root settles (the p-k method of flutter analysis), started from each mode's
//! rightmost root without the wake.
//!
//! **What it leaves out.** The wake is planar and convected at U (no roll-up, no self-induced motion, no
//! dependence on the amplitude); the stream is steady (the swimmer's surge oscillation at twice the beat
//! frequency is not there); the body is straight (the mean shape of a swimming body is not); viscous drag
//! and the friction drag of [`crate::coupling`] are absent; Q_w is evaluated at real frequency, exact only
//! on the imaginary axis (the p-k approximation, fair for |Re lambda| small against Im lambda), and
//! tabulated on a frequency grid ([`WakeTable`], linear interpolation).

use super::{ModalDde, Root};
use nalgebra::{Complex, DMatrix, DVector};
use std::f64::consts::PI;

type C = Complex<f64>;

const EULER_GAMMA: f64 = 0.577_215_664_901_532_9;

/// The exponential integral E1(z) = int_z^inf e^(-t) / t dt for Re z >= 0, z != 0 (principal branch): the
/// power series below |z| = 2, the continued fraction (modified Lentz) above; about 1e-13 relative.
pub fn exponential_integral_e1(z: C) -> C {
    if z.norm() < 2.0 {
        let mut sum = C::new(0.0, 0.0);
        let mut term = C::new(1.0, 0.0);
        for n in 1..200 {
            term *= -z / n as f64;
            let add = term / n as f64;
            sum += add;
            if add.norm() < 1e-17 * sum.norm().max(1e-300) {
                break;
            }
        }
        C::new(-EULER_GAMMA, 0.0) - z.ln() - sum
    } else {
        // e^(-z) / (z + 1 - 1 / (z + 3 - 4 / (z + 5 - ...))), a_i = -i^2, b_i = z + 2 i + 1.
        let tiny = 1e-300;
        let mut b = z + 1.0;
        let mut c = C::new(1.0 / tiny, 0.0);
        let mut d = C::new(1.0, 0.0) / b;
        let mut h = d;
        for i in 1..5000 {
            let a = -((i * i) as f64);
            b += 2.0;
            d = C::new(1.0, 0.0) / (a * d + b);
            c = b + a / c;
            let delta = c * d;
            h *= delta;
            if (delta - 1.0).norm() < 1e-15 {
                break;
            }
        }
        h * (-z).exp()
    }
}

/// Body lengths of near wake lumped into point vortices ([`WakePanels`]).
pub const LUMPED_WAKE_LENGTHS: usize = 1;

/// The lumped-vortex panel model of the module docs.
#[derive(Debug, Clone)]
pub struct WakePanels {
    length: f64,
    density: f64,
    panels: usize,
}

/// The lateral motion of the body, as the panel model reads it: displacement and slope at a point.
pub trait Shape {
    /// y and dy/dx (m, -) at x (m) for a unit modal amplitude.
    fn at(&self, x: f64) -> (f64, f64);
}

/// A beam mode interpolated between its nodes by the element's own cubic Hermite functions (nodal y and
/// theta = dy/dx about the straight body).
pub struct HermiteShape<'a> {
    /// The mode over the 3(N+1) DOFs (x_i, y_i, theta_i).
    pub dofs: &'a DVector<f64>,
    /// Body length (m).
    pub length: f64,
}

impl Shape for HermiteShape<'_> {
    fn at(&self, x: f64) -> (f64, f64) {
        let n = self.dofs.len() / 3 - 1;
        let le = self.length / n as f64;
        let e = ((x / le).floor() as usize).min(n - 1);
        let t = (x - e as f64 * le) / le;
        let (y1, r1, y2, r2) = (
            self.dofs[3 * e + 1],
            self.dofs[3 * e + 2],
            self.dofs[3 * e + 4],
            self.dofs[3 * e + 5],
        );
        let (t2, t3) = (t * t, t * t * t);
        let y = (2.0 * t3 - 3.0 * t2 + 1.0) * y1
            + (t3 - 2.0 * t2 + t) * le * r1
            + (-2.0 * t3 + 3.0 * t2) * y2
            + (t3 - t2) * le * r2;
        let dy = ((6.0 * t2 - 6.0 * t) * y1 + (-6.0 * t2 + 6.0 * t) * y2) / le
            + (3.0 * t2 - 4.0 * t + 1.0) * r1
            + (3.0 * t2 - 2.0 * t) * r2;
        (y, dy)
    }
}

impl WakePanels {
    /// `panels` (>= 2) panels on a body of `length` (m) in a fluid of `density` (kg/m^3).
    pub fn new(length: f64, density: f64, panels: usize) -> WakePanels {
        WakePanels {
            length,
            density,
            panels: panels.max(2),
        }
    }

    fn h(&self) -> f64 {
        self.length / self.panels as f64
    }
    fn vortex(&self, j: usize) -> f64 {
        (j as f64 + 0.25) * self.h()
    }
    fn collocation(&self, i: usize) -> f64 {
        (i as f64 + 0.75) * self.h()
    }

    /// The velocity induced at x (m, on the body) by the wake of a unit Gamma_b, sigma = s / U (1/m): the
    /// sheet's first [`LUMPED_WAKE_LENGTHS`] body lengths lumped like the body (the strength of each wake panel
    /// at its quarter point), the rest integrated in closed form. Lumping the near wake as the body is lumped
    /// keeps the trailing edge consistent: a continuous sheet right behind lumped bound vortices converges
    /// only as the square root of the panel length (measured: 1.4% off Theodorsen's heave damping at 200
    /// panels, k = 0.5), the lumped one at first order.
    fn wake_influence(&self, sigma: C, x: f64) -> C {
        let h = self.h();
        let lumped = LUMPED_WAKE_LENGTHS * self.panels;
        let mut w = C::new(0.0, 0.0);
        for k in 0..lumped {
            let strength = -((-sigma * (k as f64 * h)).exp() - (-sigma * ((k + 1) as f64 * h)).exp());
            w += strength / (2.0 * PI * (x - self.length - (k as f64 + 0.25) * h));
        }
        let far = self.length + lumped as f64 * h - x;
        let a = self.length - x;
        w + sigma / (2.0 * PI) * (sigma * a).exp() * exponential_integral_e1(sigma * far)
    }

    /// The lateral force on each panel (N per unit span, +y, acting at its vortex point) for the motion of
    /// each column of `shapes`, at s = i omega (omega > 0, rad/s) in the stream `u` (m/s); `u = None` is the
    /// limit U -> 0 (the wake collapsed on the trailing edge, the stream's terms gone).
    pub fn panel_forces(&self, omega: f64, u: Option<f64>, shapes: &[&dyn Shape]) -> DMatrix<C> {
        let m = self.panels;
        let s = C::new(0.0, omega);
        let mut a = DMatrix::from_fn(m, m, |i, j| {
            C::new(1.0 / (2.0 * PI * (self.collocation(i) - self.vortex(j))), 0.0)
        });
        for i in 0..m {
            let dist = self.length - self.collocation(i);
            let w = match u {
                Some(u) => self.wake_influence(s / u, self.collocation(i)),
                // The collapsed sheet: -Gamma_b where the first lumped wake vortex sits.
                None => C::new(1.0 / (2.0 * PI * (dist + 0.25 * self.h())), 0.0),
            };
            for j in 0..m {
                a[(i, j)] += w;
            }
        }
        let uu = u.unwrap_or(0.0);
        let rhs = DMatrix::from_fn(m, shapes.len(), |i, n| {
            let (y, dy) = shapes[n].at(self.collocation(i));
            s * y + uu * dy
        });
        let gamma = a.lu().solve(&rhs).unwrap_or_else(|| DMatrix::zeros(m, shapes.len()));
        let h = self.h();
        let mut forces = DMatrix::zeros(m, shapes.len());
        for n in 0..shapes.len() {
            let mut cumulative = C::new(0.0, 0.0);
            for j in 0..m {
                // The potential jump is sum_{k<j} Gamma_k ahead of the panel's vortex and adds Gamma_j behind
                // it (3/4 of the panel): its integral over the panel.
                let jump = cumulative + 0.75 * gamma[(j, n)];
                cumulative += gamma[(j, n)];
                forces[(j, n)] = -self.density * (gamma[(j, n)] * uu + s * h * jump);
            }
        }
        forces
    }

    /// The generalised forces Q_mn = sum_j phi_m(xi_j) F_j(phi_n) of the shapes on each other (N per unit
    /// span per unit amplitude), at omega in the stream u (None: U -> 0).
    pub fn generalised_forces(&self, omega: f64, u: Option<f64>, shapes: &[&dyn Shape]) -> DMatrix<C> {
        let f = self.panel_forces(omega, u, shapes);
        DMatrix::from_fn(shapes.len(), shapes.len(), |mm, n| {
            (0..self.panels)
                .map(|j| f[(j, n)] * shapes[mm].at(self.vortex(j)).0)
                .sum()
        })
    }

    /// The wake's share Q(omega; U) - Q(omega; 0+) (module docs).
    pub fn wake_share(&self, omega: f64, u: f64, shapes: &[&dyn Shape]) -> DMatrix<C> {
        self.generalised_forces(omega, Some(u), shapes) - self.generalised_forces(omega, None, shapes)
    }
}

/// Q_w(omega) of a set of modes tabulated on omega = 0..omega_max, linearly interpolated.
#[derive(Debug, Clone)]
pub struct WakeTable {
    step: f64,
    values: Vec<DMatrix<C>>,
}

impl WakeTable {
    /// Tabulates `panels.wake_share` at `points` (>= 2) frequencies from omega_max / points to omega_max
    /// (rad/s) in the stream u (m/s); the value at omega = 0 is taken as the first point's.
    pub fn new(panels: &WakePanels, u: f64, shapes: &[&dyn Shape], omega_max: f64, points: usize) -> WakeTable {
        let points = points.max(2);
        let step = omega_max / points as f64;
        let mut values: Vec<DMatrix<C>> = (1..=points)
            .map(|k| panels.wake_share(k as f64 * step, u, shapes))
            .collect();
        values.insert(0, values[0].clone());
        WakeTable { step, values }
    }

    /// Q_w at omega (rad/s), clamped to the table.
    pub fn at(&self, omega: f64) -> DMatrix<C> {
        let x = (omega.abs() / self.step).min((self.values.len() - 1) as f64);
        let k = (x.floor() as usize).min(self.values.len() - 2);
        let t = x - k as f64;
        &self.values[k] * C::new(1.0 - t, 0.0) + &self.values[k + 1] * C::new(t, 0.0)
    }
}

/// Outer (p-k) iterations at most; each freezes Q_w at the current root's frequency.
const PK_ITERATIONS: usize = 40;

/// The root of det(Delta(lambda) - Q_w(Im lambda)) = 0 reached from `seed` by the p-k iteration (module
/// docs), or None if Newton or the iteration did not settle.
pub fn root_with_wake(sys: &ModalDde, table: &WakeTable, seed: C) -> Option<C> {
    let m = sys.modes();
    let mut z = seed;
    for _ in 0..PK_ITERATIONS {
        let q = table.at(z.im);
        let f = |l: C| {
            let e = (-l * sys.tau).exp();
            let delta = DMatrix::from_fn(m, m, |i, j| {
                let id = if i == j { l * l } else { C::new(0.0, 0.0) };
                id + l * sys.damping[(i, j)] + sys.stiffness[(i, j)] - e * sys.feedback[(i, j)] - q[(i, j)]
            });
            let d_delta = DMatrix::from_fn(m, m, |i, j| {
                let id = if i == j { 2.0 * l } else { C::new(0.0, 0.0) };
                id + sys.damping[(i, j)] + sys.tau * e * sys.feedback[(i, j)]
            });
            match delta.lu().solve(&d_delta) {
                // Newton on det: the step det / det' = 1 / tr(Delta^-1 Delta').
                Some(x) => (C::new(1.0, 0.0), x.trace()),
                None => (C::new(0.0, 0.0), C::new(1.0, 0.0)),
            }
        };
        let next = super::roots::newton(z, f)?;
        let settled = (next - z).norm() <= 1e-10 * (1.0 + z.norm());
        z = if next.im < 0.0 { next.conj() } else { next };
        if settled {
            return Some(z);
        }
    }
    None
}

/// Each mode's root with the wake, continued from its rightmost root without it (`start`), keeping the mode.
pub fn rightmost_with_wake(sys: &ModalDde, table: &WakeTable, start: &[Option<Root>]) -> Vec<Option<Root>> {
    start
        .iter()
        .map(|r| r.and_then(|r| root_with_wake(sys, table, r.lambda).map(|lambda| Root { lambda, mode: r.mode })))
        .collect()
}
