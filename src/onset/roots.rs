//! Characteristic roots of the modal delay system xi'' + D xi' + K xi = B xi(t - tau):
//! det Delta(lambda) = 0, Delta(lambda) = lambda^2 I + lambda D + K - B e^(-lambda tau).
//!
//! Two independent methods:
//!
//! - [`ModalDde::roots`] (the one the charts use): Newton on the characteristic equation. Each mode's scalar
//!   equation g_n(lambda) = lambda^2 + D_nn lambda + K_nn = B_nn e^(-lambda tau) is solved on its branches
//!   lambda tau + Log(g_n(lambda) / B_nn) = 2 pi i j (every root lies on one branch j; on the upper half
//!   plane j >= 0), seeded on every branch that can hold a root right of those found (the branch's root
//!   tends to Re lambda = -(1/tau) ln|g_n(2 pi i j / tau) / B_nn|, which falls without bound as j grows),
//!   plus dense seeds along the imaginary axis and the roots at tau = 0 and at B = 0. When the modes are
//!   coupled (an off-diagonal entry of D or B above [`COUPLING_NEGLIGIBLE`] relative), every scalar root
//!   seeds Newton on det Delta itself (step -1 / tr(Delta^-1 Delta')), and each root is attributed to the
//!   mode that dominates its null vector.
//! - [`ModalDde::collocation_roots`]: the eigenvalues of the Chebyshev pseudospectral collocation of the
//!   delay equation's infinitesimal generator (Breda, Maset & Vermiglio 2005) on M + 1 nodes; spectrally
//!   accurate for the rightmost roots once M is large against tau |lambda|. The tests hold the two against
//!   each other, and both against the semi-discretization of [`crate::delay`].

use super::OnsetError;
use nalgebra::{Complex, DMatrix, DVector};
use std::f64::consts::PI;

/// Coupling below which the modes are solved one by one: the relative off-diagonal size of K, D and B. An
/// off-diagonal entry moves a root at second order (its first-order shift vanishes), so 1e-6 moves the roots
/// by about 1e-12 relative; `tests/onset.rs` checks the default case's coupled and decoupled roots agree.
pub const COUPLING_NEGLIGIBLE: f64 = 1e-6;

/// The modal delay system xi'' + D xi' + K xi = B xi(t - tau), K, D, B m x m (s^-2, s^-1, s^-2), tau (s).
#[derive(Debug, Clone, PartialEq)]
pub struct ModalDde {
    /// Modal stiffness K (s^-2).
    pub stiffness: DMatrix<f64>,
    /// Modal damping D (s^-1).
    pub damping: DMatrix<f64>,
    /// Modal feedback B (s^-2).
    pub feedback: DMatrix<f64>,
    /// The delay (s, >= 0).
    pub tau: f64,
}

/// One characteristic root.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Root {
    /// lambda (s^-1): growth rate Re lambda, angular frequency Im lambda >= 0.
    pub lambda: Complex<f64>,
    /// The mode (0-based) that dominates the root's null vector.
    pub mode: usize,
}

impl Root {
    /// Growth rate Re lambda (s^-1).
    pub fn growth_rate(&self) -> f64 {
        self.lambda.re
    }
    /// Frequency Im lambda / (2 pi) (Hz).
    pub fn frequency_hz(&self) -> f64 {
        self.lambda.im / (2.0 * PI)
    }
}

type C = Complex<f64>;

/// Roots closer than this (relative to 1 + |lambda|) are the same root.
const SAME_ROOT: f64 = 1e-7;
const NEWTON_TOL: f64 = 1e-14;
const NEWTON_MAX: usize = 60;

/// Newton on f with derivative df from `z`; the root if it converged (|step| <= tol (1 + |z|)).
pub(crate) fn newton(mut z: C, f: impl Fn(C) -> (C, C)) -> Option<C> {
    for _ in 0..NEWTON_MAX {
        let (v, d) = f(z);
        if !(v.re.is_finite() && v.im.is_finite()) || d.norm() == 0.0 {
            return None;
        }
        let mut step = v / d;
        // Keep a far seed from jumping across many branches at once.
        let cap = 10.0 * (1.0 + z.norm());
        if step.norm() > cap {
            step *= cap / step.norm();
        }
        z -= step;
        if !(z.re.is_finite() && z.im.is_finite()) {
            return None;
        }
        if step.norm() <= NEWTON_TOL * (1.0 + z.norm()) {
            // One more step polishes to round-off.
            let (v, d) = f(z);
            if d.norm() > 0.0 {
                z -= v / d;
            }
            return Some(z);
        }
    }
    None
}

fn push_unique(roots: &mut Vec<C>, z: C) {
    let z = if z.im < 0.0 { z.conj() } else { z };
    let z = if z.im.abs() < 1e-12 * (1.0 + z.norm()) {
        C::new(z.re, 0.0)
    } else {
        z
    };
    if !roots.iter().any(|r| (r - z).norm() <= SAME_ROOT * (1.0 + z.norm())) {
        roots.push(z);
    }
}

/// All roots with Im >= 0 of lambda^2 + c lambda + k = b e^(-lambda tau) that lie right of every branch not
/// searched (see the module docs), sorted by decreasing real part.
pub fn scalar_roots(k: f64, c: f64, b: f64, tau: f64) -> Vec<C> {
    let g = |z: C| z * z + c * z + k;
    let mut roots = Vec::new();
    let quadratic = |kk: f64| {
        let disc = C::new(c * c - 4.0 * kk, 0.0).sqrt();
        [(-c + disc) * 0.5, (-c - disc) * 0.5]
    };
    if tau == 0.0 || b == 0.0 {
        for z in quadratic(if tau == 0.0 { k - b } else { k }) {
            push_unique(&mut roots, z);
        }
        sort_right_first(&mut roots);
        return roots;
    }
    let f = |z: C| {
        let e = b * (-z * tau).exp();
        (g(z) - e, 2.0 * z + c + tau * e)
    };
    let mut seeds: Vec<C> = Vec::new();
    seeds.extend(quadratic(k));
    seeds.extend(quadratic(k - b));
    seeds.extend(quadratic(k + b));
    // Seeds along the imaginary axis up to where the oscillator can reach, half a branch apart (the branch
    // seeds below find the rest; the tests check nothing right of them is missed).
    let reach = (k.abs() + b.abs()).sqrt() + c.abs() + 1.0;
    let spacing = (PI / tau).min(0.25 * reach);
    let count = ((1.5 * reach) / spacing).ceil() as usize + 1;
    for i in 0..=count {
        seeds.push(C::new(0.0, i as f64 * spacing));
    }
    for s in seeds {
        if let Some(z) = newton(s, f) {
            push_unique(&mut roots, z);
        }
    }
    // The branches: lambda = (2 pi i j - Log(g(lambda) / b)) / tau, iterated from lambda = 2 pi i j / tau
    // (a contraction where |2 lambda + c| / |g| < tau), then Newton on the equation itself.
    let bc = C::new(b, 0.0);
    for j in 0.. {
        let w = 2.0 * PI * j as f64 / tau;
        let estimate = -(g(C::new(0.0, w)) / bc).norm().ln() / tau;
        let best = roots.iter().map(|z| z.re).fold(f64::NEG_INFINITY, f64::max);
        // Past the oscillator's reach |g(lambda)| differs from |g(i w)| by a relative 2 |Re lambda| / w, so the
        // estimate is good to a fraction of 1 1/s there, and it only falls as j grows.
        if w > 2.0 * reach && estimate < best - 1.0 || j > 100_000 {
            break;
        }
        let mut z = C::new(estimate, w);
        for _ in 0..8 {
            let next = (C::new(0.0, 2.0 * PI * j as f64) - (g(z) / bc).ln()) / tau;
            if !(next.re.is_finite() && next.im.is_finite()) {
                break;
            }
            z = next;
        }
        if let Some(z) = newton(z, f) {
            push_unique(&mut roots, z);
        }
    }
    sort_right_first(&mut roots);
    roots
}

fn sort_right_first(roots: &mut [C]) {
    roots.sort_by(|a, b| b.re.total_cmp(&a.re).then(b.im.total_cmp(&a.im)));
}

impl ModalDde {
    /// Number of modes m.
    pub fn modes(&self) -> usize {
        self.stiffness.nrows()
    }

    /// Checks shapes and values.
    pub fn validate(&self) -> Result<(), OnsetError> {
        let m = self.modes();
        for (what, a) in [("damping", &self.damping), ("feedback", &self.feedback)] {
            if a.nrows() != m || a.ncols() != m {
                return Err(OnsetError::Shape {
                    what,
                    rows: a.nrows(),
                    cols: a.ncols(),
                    modes: m,
                });
            }
        }
        let finite = |a: &DMatrix<f64>| a.iter().all(|x| x.is_finite());
        if !(finite(&self.stiffness) && finite(&self.damping) && finite(&self.feedback)) {
            return Err(OnsetError::NonFinite {
                what: "the modal matrices",
            });
        }
        if !(self.tau.is_finite() && self.tau >= 0.0) {
            return Err(OnsetError::Delay { tau: self.tau });
        }
        Ok(())
    }

    /// The largest relative off-diagonal entry of D and B (for D and B diagonal: 0).
    pub fn coupling(&self) -> f64 {
        let m = self.modes();
        let mut worst: f64 = 0.0;
        for a in [&self.damping, &self.feedback, &self.stiffness] {
            for i in 0..m {
                for j in 0..m {
                    if i != j && a[(i, j)] != 0.0 {
                        let scale = (a[(i, i)] * a[(j, j)]).abs().sqrt();
                        worst = worst.max(if scale > 0.0 {
                            a[(i, j)].abs() / scale
                        } else {
                            f64::INFINITY
                        });
                    }
                }
            }
        }
        worst
    }

    /// Delta(lambda) = lambda^2 I + lambda D + K - B e^(-lambda tau) and its derivative.
    fn characteristic(&self, z: C) -> (DMatrix<C>, DMatrix<C>) {
        let m = self.modes();
        let e = (-z * self.tau).exp();
        let delta = DMatrix::from_fn(m, m, |i, j| {
            let id = if i == j { z * z } else { C::new(0.0, 0.0) };
            id + z * self.damping[(i, j)] + self.stiffness[(i, j)] - e * self.feedback[(i, j)]
        });
        let d_delta = DMatrix::from_fn(m, m, |i, j| {
            let id = if i == j { 2.0 * z } else { C::new(0.0, 0.0) };
            id + self.damping[(i, j)] + self.tau * e * self.feedback[(i, j)]
        });
        (delta, d_delta)
    }

    /// The mode dominating the null vector of Delta(lambda) (its right singular vector of the smallest
    /// singular value).
    fn dominant_mode(&self, z: C) -> usize {
        let (delta, _) = self.characteristic(z);
        let svd = delta.svd(false, true);
        let Some(vt) = svd.v_t else { return 0 };
        let smallest = (0..svd.singular_values.len())
            .min_by(|&a, &b| svd.singular_values[a].total_cmp(&svd.singular_values[b]))
            .unwrap_or(0);
        (0..self.modes())
            .max_by(|&a, &b| vt[(smallest, a)].norm().total_cmp(&vt[(smallest, b)].norm()))
            .unwrap_or(0)
    }

    /// The characteristic roots with Im >= 0 found by Newton (module docs), right first, each attributed to a
    /// mode; mode by mode when the coupling is below [`COUPLING_NEGLIGIBLE`].
    pub fn roots(&self) -> Result<Vec<Root>, OnsetError> {
        self.roots_solved(self.coupling() > COUPLING_NEGLIGIBLE)
    }

    /// [`ModalDde::roots`], solving the coupled system (`coupled`) or mode by mode whatever the coupling.
    pub fn roots_solved(&self, coupled: bool) -> Result<Vec<Root>, OnsetError> {
        self.validate()?;
        let m = self.modes();
        let mut scalar: Vec<Root> = Vec::new();
        for n in 0..m {
            for z in scalar_roots(
                self.stiffness[(n, n)],
                self.damping[(n, n)],
                self.feedback[(n, n)],
                self.tau,
            ) {
                scalar.push(Root { lambda: z, mode: n });
            }
        }
        if !coupled {
            scalar.sort_by(|a, b| b.lambda.re.total_cmp(&a.lambda.re));
            return Ok(scalar);
        }
        let mut found: Vec<C> = Vec::new();
        for r in &scalar {
            let f = |z: C| {
                let (delta, d_delta) = self.characteristic(z);
                let lu = delta.lu();
                match lu.solve(&d_delta) {
                    // det'/det = tr(Delta^-1 Delta'): Newton on det is z -= 1 / tr.
                    Some(x) => (C::new(1.0, 0.0), x.trace()),
                    None => (C::new(0.0, 0.0), C::new(1.0, 0.0)),
                }
            };
            if let Some(z) = newton(r.lambda, f) {
                push_unique(&mut found, z);
            }
        }
        let mut roots: Vec<Root> = found
            .into_iter()
            .map(|z| Root {
                lambda: z,
                mode: self.dominant_mode(z),
            })
            .collect();
        roots.sort_by(|a, b| b.lambda.re.total_cmp(&a.lambda.re));
        Ok(roots)
    }

    /// The rightmost root of each mode (index = mode, 0-based), `None` where no root of that mode was found.
    pub fn rightmost_per_mode(&self) -> Result<Vec<Option<Root>>, OnsetError> {
        let roots = self.roots()?;
        Ok((0..self.modes())
            .map(|n| roots.iter().find(|r| r.mode == n).copied())
            .collect())
    }

    /// First-order form x' = A0 x + A1 x(t - tau), x = (xi, xi'): the matrices.
    pub fn first_order(&self) -> (DMatrix<f64>, DMatrix<f64>) {
        let m = self.modes();
        let mut a0 = DMatrix::zeros(2 * m, 2 * m);
        let mut a1 = DMatrix::zeros(2 * m, 2 * m);
        for i in 0..m {
            a0[(i, m + i)] = 1.0;
            for j in 0..m {
                a0[(m + i, j)] = -self.stiffness[(i, j)];
                a0[(m + i, m + j)] = -self.damping[(i, j)];
                a1[(m + i, j)] = self.feedback[(i, j)];
            }
        }
        (a0, a1)
    }

    /// Eigenvalues with Im >= 0 of the Chebyshev collocation of the generator on `nodes` + 1 points (module
    /// docs), right first. Independent of [`ModalDde::roots`]: no Newton, no seeds.
    pub fn collocation_roots(&self, nodes: usize) -> Result<Vec<C>, OnsetError> {
        self.validate()?;
        let (a0, a1) = self.first_order();
        let n = a0.nrows();
        if self.tau == 0.0 {
            let sum = &a0 + &a1;
            return Ok(upper_sorted(sum.complex_eigenvalues().iter().copied()));
        }
        let mm = nodes.max(2);
        let d = chebyshev_differentiation(mm);
        let dim = n * (mm + 1);
        let mut a = DMatrix::zeros(dim, dim);
        // Node j at theta_j = tau (cos(j pi / M) - 1) / 2: theta_0 = 0 (the present), theta_M = -tau.
        for r in 0..n {
            for c in 0..n {
                a[(r, c)] = a0[(r, c)];
                a[(r, mm * n + c)] += a1[(r, c)];
            }
        }
        let scale = 2.0 / self.tau;
        for j in 1..=mm {
            for k in 0..=mm {
                let v = scale * d[(j, k)];
                if v != 0.0 {
                    for r in 0..n {
                        a[(j * n + r, k * n + r)] = v;
                    }
                }
            }
        }
        Ok(upper_sorted(a.complex_eigenvalues().iter().copied()))
    }
}

fn upper_sorted(values: impl Iterator<Item = C>) -> Vec<C> {
    let mut v: Vec<C> = values.filter(|z| z.im >= -1e-12 * (1.0 + z.norm())).collect();
    for z in &mut v {
        z.im = z.im.abs();
    }
    sort_right_first(&mut v);
    v
}

/// The Chebyshev differentiation matrix on x_j = cos(j pi / M), j = 0..=M (Trefethen, Spectral Methods in
/// MATLAB, `cheb`), with the diagonal as minus the off-diagonal row sums.
fn chebyshev_differentiation(mm: usize) -> DMatrix<f64> {
    let x = DVector::from_fn(mm + 1, |j, _| (PI * j as f64 / mm as f64).cos());
    let cw = |j: usize| (if j == 0 || j == mm { 2.0 } else { 1.0 }) * if j.is_multiple_of(2) { 1.0 } else { -1.0 };
    let mut d = DMatrix::zeros(mm + 1, mm + 1);
    for i in 0..=mm {
        let mut sum = 0.0;
        for j in 0..=mm {
            if i != j {
                d[(i, j)] = cw(i) / cw(j) / (x[i] - x[j]);
                sum += d[(i, j)];
            }
        }
        d[(i, i)] = -sum;
    }
    d
}
