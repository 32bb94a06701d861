//! The free vortex-particle wake: particles stored as structure of arrays, the desingularised kernel, the
//! velocity evaluation behind one interface ([`WakeVelocity`]) so that a fast summation can replace the
//! reference direct sum without touching the panel code, and the wake as one owner of all that ([`Wake`]).
//!
//! - [`Wake`] ([`free`]): the particles, their Adams–Bashforth velocity history, the far-wake manager and the
//!   evaluator, with the step's named operations (trial convection, reflection and absorption at the body,
//!   acceptance with shedding and far-wake management) and its committed state as plain data ([`WakeState`]).
//! - [`DirectSum`]: every pair, exact to round-off, O(N M): the reference. With the Gaussian kernel the sums run
//!   in vector lanes (AVX-512 with Newton-refined reciprocals where the CPU has it, else AVX2 or portable
//!   code); pairs farther apart than the distance where the Gaussian core rounds to a point vortex in double
//!   precision (the direct sum's one cutoff, stated in `direct.rs`) skip the exponential.
//! - [`FastSum`]: a fast multipole method (adaptive quadtree, complex Laurent/Taylor expansions of order p set
//!   by a relative tolerance), exact Gaussian kernel in the near field, whose extent is [`gaussian_cutoff`] of
//!   the tolerance (the multipole's one cutoff, stated there), O(N) for the velocity at every particle
//!   and O(p log N) per extra target; all pairs directly below 800 particles, the
//!   reference direct sum for the algebraic kernel.
//!   [`WakeVelocity::add_self_velocity`] takes the full FMM path; any other targets (body points) walk the tree
//!   one by one.
//! - [`evaluator_from_case`]: the evaluator a case file asks for (`wake.summation`, `wake.tolerance`).
//! - [`FarWake`] ([`far`]): optional freezing, removal, merging and coarsening ([`coarsen`]) of particles
//!   away from the body, with the removed circulation accounted for.
//! - [`sample`]: synthetic wake-like particle sets for tests and benchmarks.
//!
//! Every evaluator gives bit-identical results for any number of rayon threads.
//!
//! Sign convention: a vortex of circulation `gamma > 0` (m^2/s) turns counter-clockwise. The velocity it induces
//! at a distance r is gamma / (2 pi r) times the kernel's regularisation factor g(r / delta), where delta is the
//! core radius (see [`Kernel`]).

pub mod coarsen;
mod direct;
pub mod far;
mod fmm;
pub mod free;
mod near_field;
pub mod sample;

pub use coarsen::{Coarsening, Replacement, replace_run};
pub use direct::DirectSum;
pub use far::{FarWake, FarWakeParams, FarWakeReport};
pub use fmm::{FastSum, FastSumParams, MAX_ORDER, order_for_tolerance};
pub use free::{Absorption, BodyNodes, Crossing, FirstStep, Wake, WakeState, adams_bashforth_weights};
pub use near_field::{GAUSSIAN_CUTOFF, gaussian_cutoff};

use crate::Case;
use crate::config::{KernelKind, Summation};
use serde::{Deserialize, Serialize};

/// Point vortices as structure of arrays: positions (m) and circulations (m^2/s).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Particles {
    /// x positions (m).
    pub x: Vec<f64>,
    /// y positions (m).
    pub y: Vec<f64>,
    /// Circulations (m^2/s), positive counter-clockwise.
    pub gamma: Vec<f64>,
}

impl Particles {
    /// An empty set with room for `capacity` particles, so that pushing up to it allocates nothing.
    pub fn with_capacity(capacity: usize) -> Self {
        Particles {
            x: Vec::with_capacity(capacity),
            y: Vec::with_capacity(capacity),
            gamma: Vec::with_capacity(capacity),
        }
    }

    /// Number of particles.
    pub fn len(&self) -> usize {
        self.x.len()
    }

    /// Whether there are no particles.
    pub fn is_empty(&self) -> bool {
        self.x.is_empty()
    }

    /// Appends one particle.
    pub fn push(&mut self, x: f64, y: f64, gamma: f64) {
        self.x.push(x);
        self.y.push(y);
        self.gamma.push(gamma);
    }

    /// Removes every particle, keeping the allocation.
    pub fn clear(&mut self) {
        self.x.clear();
        self.y.clear();
        self.gamma.clear();
    }

    /// Total circulation (m^2/s).
    pub fn total_circulation(&self) -> f64 {
        self.gamma.iter().sum()
    }
}

/// The desingularised Biot–Savart kernel with core radius `delta` (m).
///
/// The induced velocity of a unit vortex at offset (dx, dy) = target - source is
/// `(-dy, dx) * factor(r^2) / (2 pi)`, with `factor(r^2) = g / r^2`:
/// - Gaussian: g = 1 - exp(-r^2 / delta^2), a point vortex beyond a few delta (difference < 1e-16 past 6 delta);
/// - Algebraic (Krasny): 1 / (r^2 + delta^2) in place of 1 / r^2, differing from a point vortex by O(delta^2/r^2).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Kernel {
    /// The regularisation.
    pub kind: KernelKind,
    /// Core radius delta (m).
    pub core_radius: f64,
}

impl Kernel {
    /// A kernel of the given kind and core radius (m).
    pub fn new(kind: KernelKind, core_radius: f64) -> Self {
        Kernel { kind, core_radius }
    }

    /// `g(r) / r^2` for squared distance `r2` (1/m^2); finite (zero) at r = 0.
    #[inline(always)]
    pub fn factor(&self, r2: f64) -> f64 {
        let d2 = self.core_radius * self.core_radius;
        match self.kind {
            KernelKind::Algebraic => 1.0 / (r2 + d2),
            KernelKind::Gaussian => {
                if r2 > 1e-300 {
                    -(-r2 / d2).exp_m1() / r2
                } else {
                    1.0 / d2
                }
            }
        }
    }

    /// Velocity (m/s) induced at (x, y) by a vortex of circulation `gamma` at (xs, ys).
    #[inline(always)]
    pub fn velocity(&self, x: f64, y: f64, xs: f64, ys: f64, gamma: f64) -> (f64, f64) {
        let dx = x - xs;
        let dy = y - ys;
        let k = gamma * self.factor(dx * dx + dy * dy) * (0.5 / std::f64::consts::PI);
        (-dy * k, dx * k)
    }
}

/// Velocity evaluation of a set of source vortices at target points.
///
/// `prepare` is called once per set of source positions (e.g. to build a tree); `add_self_velocity` (wake
/// convection) and `add_velocity` (body points inside the coupling iterations) may then be called many times.
pub trait WakeVelocity: Send + Sync {
    /// Takes the sources for the following evaluations.
    fn prepare(&mut self, sources: &Particles);

    /// Adds the velocity (m/s) induced by the prepared sources at each target (x, y) (m) to (u, v).
    fn add_velocity(&self, x: &[f64], y: &[f64], u: &mut [f64], v: &mut [f64]);

    /// As [`add_velocity`](Self::add_velocity), but targets with `skip[i] = true` need no velocity: an
    /// implementation may leave them unchanged or add theirs anyway (the default computes all). Lets the wake
    /// convection skip particles frozen by [`FarWake`] ([`FarWake::frozen`]) at no cost for the others.
    fn add_velocity_skipping(&self, x: &[f64], y: &[f64], skip: &[bool], u: &mut [f64], v: &mut [f64]) {
        let _ = skip;
        self.add_velocity(x, y, u, v);
    }

    /// Adds the velocity (m/s) induced by the prepared sources at the prepared sources themselves to (u, v), one
    /// entry per source in the order given to `prepare`. `sources` must be the set given to the last `prepare`
    /// (or an equal copy): the caller states that the targets are the sources, so that an implementation may
    /// take a path only valid there (the fast multipole method's O(N) self evaluation) without comparing arrays.
    /// The default evaluates at the sources' positions with [`add_velocity`](Self::add_velocity).
    fn add_self_velocity(&self, sources: &Particles, u: &mut [f64], v: &mut [f64]) {
        self.add_velocity(&sources.x, &sources.y, u, v);
    }

    /// As [`add_self_velocity`](Self::add_self_velocity), with the sources flagged in `skip` needing no velocity
    /// (as in [`add_velocity_skipping`](Self::add_velocity_skipping)). The default evaluates at the sources'
    /// positions with `add_velocity_skipping`.
    fn add_self_velocity_skipping(&self, sources: &Particles, skip: &[bool], u: &mut [f64], v: &mut [f64]) {
        self.add_velocity_skipping(&sources.x, &sources.y, skip, u, v);
    }

    /// Announces many evaluations at targets inside the box [xmin, xmax] x [ymin, ymax] (m) for the
    /// prepared sources (the body, inside the coupling iterations), so that an implementation may precompute
    /// for them; the next `prepare` forgets the box. Targets outside it are evaluated as usual. The default
    /// does nothing.
    fn focus(&mut self, xmin: f64, xmax: f64, ymin: f64, ymax: f64) {
        let _ = (xmin, xmax, ymin, ymax);
    }
}

/// The wake velocity evaluator a case asks for (`wake.kernel`, `wake.core_radius`, `wake.summation`,
/// `wake.tolerance`): a [`DirectSum`] or a [`FastSum`] (which itself uses the direct sum for few particles and
/// for the algebraic kernel).
pub fn evaluator_from_case(case: &Case) -> Box<dyn WakeVelocity> {
    let w = &case.wake;
    let kernel = Kernel::new(w.kernel, w.core_radius);
    match w.summation {
        Summation::Direct => Box::new(DirectSum::new(kernel)),
        Summation::Fast => Box::new(FastSum::new(kernel, FastSumParams::with_tolerance(w.tolerance))),
    }
}
