//! Linear autonomous delay systems x' = A x + B x(t - tau) and their stability (the paper's §3.4, Fig. 8).
//!
//! - [`DelaySystem`]: the system (A, B in s^-1, tau in s), with the delayed oscillator
//!   y'' + eta*delta*y' + delta*y = b*y(t - tau) of the paper's Eq. (8) as [`DelaySystem::oscillator`].
//! - [`semidiscretization`]: the semi-discretization method (Insperger & Stepan 2002; Insperger, Stepan &
//!   Turi 2008). The delay is split into r steps dt = tau/r; on each step A is integrated **exactly** (matrix
//!   exponential) and the delayed state is replaced by its Lagrange interpolant of degree `order` through
//!   the stored history. `order = 1` (linear interpolation, the "first-order semi-discretization") is the
//!   default; the characteristic multipliers, and the critical b, converge as O(dt^(order+1)) (order 0:
//!   O(dt), 1: O(dt^2), 2: O(dt^3), 3: O(dt^4); measured in `tests/delay.rs`). The result is the discrete
//!   one-step map z_{i+1} = M z_i on the history z_i = (x_i, x_{i-1}, ..., x_{i-L}), its spectral radius
//!   rho (stable iff rho < 1) and the growth rate ln(rho)/dt (s^-1, approximating the real part of the
//!   rightmost characteristic root).
//! - [`dsubdivision`]: an independent check for the oscillator: the D-subdivision curves of its
//!   characteristic equation lambda^2 + eta*delta*lambda + delta = b e^(-lambda tau), solved to machine
//!   precision, and the closed form of the undamped case.
//! - [`chart`]: stability charts in the (tau/T1, b) plane, T1 = 2 pi / sqrt(delta), as data.
//!
//! ## Example
//!
//! ```
//! use swimfsi::delay::{DelaySystem, RankOneFamily, SdConfig};
//! // The paper's oscillator, delta = 45.3 s^-2, eta*delta = 0.2 s^-1, b = 5 s^-2, tau = 0.3 s.
//! let sys = DelaySystem::oscillator(45.3, 0.2, 5.0, 0.3).unwrap();
//! let map = sys.semi_discretize(&SdConfig::new(1, 0.005)).unwrap();
//! println!("rho = {}, growth rate = {} 1/s", map.spectral_radius(), map.growth_rate());
//! // The stable interval of b around 0 at that delay.
//! let fam = RankOneFamily::oscillator(45.3, 0.2).unwrap();
//! let crit = fam.sd_critical(0.3, &SdConfig::new(1, 0.005), 453.0).unwrap();
//! assert!(crit.neg.unwrap() < 0.0 && crit.pos.unwrap() <= 45.3 + 1e-9);
//! ```
//!
//! ## What "critical b" means
//!
//! For a fixed delay, the feedback gain b is varied along the rank-one family B = b u v^T (the oscillator:
//! u = (0, 1), v = (1, 0)). `b_crit_pos` (`b_crit_neg`) is the b > 0 (b < 0) closest to 0 at which the
//! stability of x = 0 is lost: the end of the stable interval of b that starts at b = 0 on that side. It is
//! **empty** (`None`) when the small-b side itself is not stable, or when no loss of stability exists on that
//! side within the searched range.
//!
//! - Damped (eta*delta > 0): b = 0 is asymptotically stable, so both sides start stable and the stable
//!   region is the interval (b_crit_neg, b_crit_pos) around 0 (a root crosses the imaginary axis at each
//!   end). b_crit_pos <= delta always (b = delta is the static, lambda = 0, divergence).
//! - Undamped (eta*delta = 0): b = 0 is only neutral (roots +-i sqrt(delta)). Here "stable" means *no
//!   characteristic root with Re(lambda) > 0*. For tau > 0 the first-order shift of the neutral roots,
//!   Re(dlambda/db) = -sin(sqrt(delta) tau) / (2 sqrt(delta)), makes small b > 0 stable for tau/T1 in
//!   (k, k + 1/2) and small b < 0 stable for tau/T1 in (k + 1/2, k + 1); only the stable side has a
//!   critical b, the other is empty; at tau/T1 = k/2 (k >= 1) the stable band has closed and both are empty.
//!   At tau = 0 the roots +-i sqrt(delta - b) stay neutral for every b < delta, so b_crit_pos = delta and
//!   b_crit_neg is empty. These are the limits of the damped chart as eta*delta -> 0+ on the stable side.

pub mod chart;
pub mod dsubdivision;
pub mod semidiscretization;

pub use chart::{Chart, ChartError, ChartSpec, GrowthGrid, growth_grid};
pub use semidiscretization::{RankOneFamily, SdConfig, SdMap};

use nalgebra::{DMatrix, DVector};

/// Errors of the delay-system tools.
#[derive(Debug, thiserror::Error, Clone, PartialEq)]
pub enum DelayError {
    /// A is not square.
    #[error("delay system: A is {rows}x{cols}, it must be square")]
    NotSquare { rows: usize, cols: usize },
    /// B (or u, v) does not match the dimension of A.
    #[error("delay system: {what} is {rows}x{cols} but A is {n}x{n}")]
    DimensionMismatch {
        what: &'static str,
        rows: usize,
        cols: usize,
        n: usize,
    },
    /// The delay is negative or not finite.
    #[error("delay system: delay tau = {tau} s must be finite and >= 0")]
    InvalidDelay { tau: f64 },
    /// A matrix or parameter has a NaN or infinite entry.
    #[error("delay system: {what} has a non-finite entry")]
    NonFinite { what: &'static str },
    /// The semi-discretization step is not positive.
    #[error("semi-discretization: step dt = {dt} s must be finite and > 0")]
    InvalidStep { dt: f64 },
    /// The interpolation order is not implemented.
    #[error("semi-discretization: order {order} is not supported (0..={max})", max = semidiscretization::MAX_ORDER)]
    UnsupportedOrder { order: usize },
    /// The delay needs more steps than the solvers accept.
    #[error("semi-discretization: tau/dt = {steps} steps exceeds the limit {limit}; use a larger dt")]
    TooManySteps { steps: usize, limit: usize },
    /// The search range of the gain is not a positive number.
    #[error("delay system: the gain search range b_limit = {b_limit} must be finite and > 0")]
    InvalidLimit { b_limit: f64 },
    /// The QR iteration for eigenvalues did not converge.
    #[error("delay system: the eigenvalues of the {dim}x{dim} map did not converge")]
    EigenNotConverged { dim: usize },
    /// The dense one-step map would be too large to build.
    #[error(
        "semi-discretization: the one-step map would be {dim}x{dim} (tau/dt = {steps} steps), above the limit \
         {limit}; use a larger dt"
    )]
    TooLarge { dim: usize, steps: usize, limit: usize },
}

/// A linear autonomous delay system x' = A x + B x(t - tau).
#[derive(Debug, Clone, PartialEq)]
pub struct DelaySystem {
    a: DMatrix<f64>,
    b: DMatrix<f64>,
    tau: f64,
}

impl DelaySystem {
    /// Builds the system from A and B (both n x n, s^-1) and the delay tau (s, >= 0).
    pub fn new(a: DMatrix<f64>, b: DMatrix<f64>, tau: f64) -> Result<Self, DelayError> {
        if a.nrows() != a.ncols() {
            return Err(DelayError::NotSquare {
                rows: a.nrows(),
                cols: a.ncols(),
            });
        }
        let n = a.nrows();
        if b.nrows() != n || b.ncols() != n {
            return Err(DelayError::DimensionMismatch {
                what: "B",
                rows: b.nrows(),
                cols: b.ncols(),
                n,
            });
        }
        if !tau.is_finite() || tau < 0.0 {
            return Err(DelayError::InvalidDelay { tau });
        }
        if a.iter().any(|x| !x.is_finite()) {
            return Err(DelayError::NonFinite { what: "A" });
        }
        if b.iter().any(|x| !x.is_finite()) {
            return Err(DelayError::NonFinite { what: "B" });
        }
        Ok(Self { a, b, tau })
    }

    /// The delayed damped oscillator y'' + eta_delta*y' + delta*y = b*y(t - tau) (the paper's Eq. 8) with
    /// state x = (y, y'): delta in s^-2, eta_delta in s^-1, b in s^-2, tau in s.
    pub fn oscillator(delta: f64, eta_delta: f64, b: f64, tau: f64) -> Result<Self, DelayError> {
        if !b.is_finite() {
            return Err(DelayError::NonFinite { what: "b" });
        }
        let family = RankOneFamily::oscillator(delta, eta_delta)?;
        family.system(b, tau)
    }

    /// State dimension n.
    pub fn dim(&self) -> usize {
        self.a.nrows()
    }
    /// A (s^-1).
    pub fn a(&self) -> &DMatrix<f64> {
        &self.a
    }
    /// B (s^-1).
    pub fn b(&self) -> &DMatrix<f64> {
        &self.b
    }
    /// The delay tau (s).
    pub fn tau(&self) -> f64 {
        self.tau
    }

    /// The semi-discretized one-step map (see [`semidiscretization`]).
    pub fn semi_discretize(&self, cfg: &SdConfig) -> Result<SdMap, DelayError> {
        SdMap::new(self, cfg)
    }
}

/// The critical gains of one delay value: see the module docs for the precise meaning.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Critical {
    /// The b > 0 closest to 0 where stability is lost (s^-2 for the oscillator), or None.
    pub pos: Option<f64>,
    /// The b < 0 closest to 0 where stability is lost, or None.
    pub neg: Option<f64>,
}

pub(crate) fn check_vec(what: &'static str, x: &DVector<f64>, n: usize) -> Result<(), DelayError> {
    if x.len() != n {
        return Err(DelayError::DimensionMismatch {
            what,
            rows: x.len(),
            cols: 1,
            n,
        });
    }
    if x.iter().any(|v| !v.is_finite()) {
        return Err(DelayError::NonFinite { what });
    }
    Ok(())
}
