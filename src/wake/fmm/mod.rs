//! Fast summation of the desingularised Biot–Savart kernel: a 2D fast multipole method on an adaptive quadtree.
//!
//! In complex form a point vortex of circulation Gamma_j at z_j induces `u - i v = Gamma_j / (2 pi i (z - z_j))`,
//! so the far field of a cell is a Laurent series in `1 / (z - c)` (multipole) and the field of far cells around
//! a target cell a Taylor series in `z - c` (local expansion), both truncated at order p.
//!
//! - **Opening criterion**: cells A and B interact through expansions when `r_A + r_B < theta d` (d the distance
//!   between centres) and, for the Gaussian core, when every pair is at least the tree's Gaussian cutoff apart
//!   ([`gaussian_cutoff`]; the radii are stated in [`crate::wake::near_field`]). Closer pairs take the exact
//!   Gaussian core in the near field. The error is then the truncation error plus 1% of the tolerance from the
//!   cutoff; [`FastSumParams::tolerance`] sets p through [`order_for_tolerance`].
//! - **Preparation, then three ways to evaluate**: [`WakeVelocity::prepare`] builds the tree and the
//!   multipoles (O(N p)). [`WakeVelocity::add_self_velocity`] (the wake's own velocities) takes the full FMM: interaction lists,
//!   local expansions top down, and each particle's local expansion plus its near field, O(N).
//!   [`WakeVelocity::add_velocity`] at any other targets (body points, a few at a time) walks the source tree
//!   per target, O(p log N) each, or, inside the box announced by [`WakeVelocity::focus`], takes that box's
//!   precomputed local expansion and gathered near particles. The `_skipping` variants leave flagged targets
//!   out (frozen particles).
//! - **Small sets**: below [`FastSumParams::direct_below`] sources every pair is summed directly with the same
//!   exact kernel code as the near field (vectorised; equal to [`DirectSum`] to round-off), since the tree does
//!   not pay off there (crossover measured on the development machine: `examples/wake_scaling.rs --crossover`;
//!   on the swimmers' own wakes, the newest N particles of run snapshots: `examples/wake_cost.rs crossover`).
//! - **Algebraic core**: the Krasny kernel differs from a point vortex by O(delta^2 / r^2) at every distance, so
//!   a point-vortex far field would not be exact; with [`KernelKind::Algebraic`] this evaluator always uses the
//!   direct sum (exact, O(N M)).
//! - **Threads**: every parallel loop runs over fixed chunks or fixed per-cell lists with sums in a fixed order,
//!   so results are bit-identical for any number of rayon threads.
//!
//! The files follow the method's stages, each of which reads only the data of the ones before it: [`tree`]
//! (geometry and ordering), [`expansions`] (the series and their translations), [`traversal`] (which cells meet
//! how, and the evaluation at the sources and at single points), [`focus`] (the body's box); this file holds
//! the evaluator's state, its settings and the dispatch between the paths. The near-field kernels are a sibling,
//! [`crate::wake::near_field`], because the direct sum uses them too.

mod expansions;
mod focus;
mod traversal;
mod tree;

pub use expansions::{MAX_ORDER, order_for_tolerance};

use super::near_field::{GAUSSIAN_CUTOFF, avx2_available, gaussian_cutoff, near_sum};
use super::{DirectSum, Kernel, Particles, WakeVelocity};
use crate::config::KernelKind;
use focus::Focus;
use nalgebra::Complex;
use rayon::prelude::*;
use std::f64::consts::PI;
use std::sync::Mutex;
use traversal::SelfWork;
use tree::Node;

type C = Complex<f64>;

/// Targets per parallel task (fixed, so the split does not depend on the thread count).
const CHUNK: usize = 512;

/// Targets per parallel task when each walks the tree on its own.
const POINT_CHUNK: usize = 8;

/// Whether rayon runs on one thread. The parallel loops then run on the calling thread, over the same fixed
/// chunks with the same sums, instead of each being handed to the pool and waited for (a job allocation and
/// two context switches per loop, dozens per time step).
fn one_thread() -> bool {
    rayon::current_num_threads() == 1
}

/// Runs `f(chunk index, x, y, u, v)` over matching chunks of `chunk` targets, on rayon's threads (or here, see
/// [`one_thread`]).
fn for_target_chunks<F>(chunk: usize, x: &[f64], y: &[f64], u: &mut [f64], v: &mut [f64], f: F)
where
    F: Fn(usize, &[f64], &[f64], &mut [f64], &mut [f64]) + Sync + Send,
{
    type Chunks<'a> = (usize, ((&'a [f64], &'a [f64]), (&'a mut [f64], &'a mut [f64])));
    let g = |(c, ((x, y), (u, v))): Chunks| f(c, x, y, u, v);
    if one_thread() {
        x.chunks(chunk)
            .zip(y.chunks(chunk))
            .zip(u.chunks_mut(chunk).zip(v.chunks_mut(chunk)))
            .enumerate()
            .for_each(g);
    } else {
        x.par_chunks(chunk)
            .zip(y.par_chunks(chunk))
            .zip(u.par_chunks_mut(chunk).zip(v.par_chunks_mut(chunk)))
            .enumerate()
            .for_each(g);
    }
}

/// Runs `f(chunk index, chunk)` over the chunks of `chunk` elements of `data`, on rayon's threads at least
/// `min_len` chunks a task (or here, see [`one_thread`]).
fn for_chunks_mut<T: Send, F>(data: &mut [T], chunk: usize, min_len: usize, f: F)
where
    F: Fn(usize, &mut [T]) + Sync + Send,
{
    if one_thread() {
        data.chunks_mut(chunk).enumerate().for_each(|(k, c)| f(k, c));
    } else {
        data.par_chunks_mut(chunk)
            .enumerate()
            .with_min_len(min_len)
            .for_each(|(k, c)| f(k, c));
    }
}

/// Fills `out` with `f(0), ..., f(n - 1)`, on rayon's threads at least 4,096 elements a task (or here, see
/// [`one_thread`]); element i depends on i alone, so the split cannot matter.
fn fill_with<T: Send, F>(out: &mut Vec<T>, n: usize, f: F)
where
    F: Fn(usize) -> T + Sync + Send,
{
    if one_thread() {
        out.clear();
        out.extend((0..n).map(f));
    } else {
        (0..n).into_par_iter().with_min_len(4096).map(f).collect_into_vec(out);
    }
}

/// Settings of the fast summation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FastSumParams {
    /// Requested relative velocity error (dimensionless): sets the expansion order ([`order_for_tolerance`]);
    /// the measured relative L2 and max errors of a full evaluation stay below it (tests/wake.rs).
    pub tolerance: f64,
    /// Opening angle theta (dimensionless, clamped to [0.05, 0.95]): cells interact through expansions when
    /// `r_A + r_B < theta d`.
    pub theta: f64,
    /// Expansion order p; 0 (the default) derives it from `tolerance` with [`order_for_tolerance`].
    pub order: usize,
    /// Largest number of particles in a leaf cell. The default, 64, balances the near field (vector lanes,
    /// cost growing with the leaf) against the translations (M2L, cost falling with it): on the default
    /// case's own wakes at 2-20 s and on wake-like sets of 1e4-1e5 particles, 64 was at or near the lowest
    /// cost among 16-128 (32 before the near field ran in lanes).
    pub leaf_size: usize,
    /// Below this many sources every pair is summed directly (no tree); 0 always builds the tree.
    pub direct_below: usize,
}

impl Default for FastSumParams {
    fn default() -> Self {
        FastSumParams {
            tolerance: 1e-6,
            theta: 0.5,
            order: 0,
            leaf_size: 64,
            direct_below: 800,
        }
    }
}

impl FastSumParams {
    /// Default settings with the given relative tolerance.
    pub fn with_tolerance(tolerance: f64) -> Self {
        FastSumParams {
            tolerance,
            ..Default::default()
        }
    }
}

/// Fast multipole summation behind [`WakeVelocity`]; see the module docs.
#[derive(Debug)]
pub struct FastSum {
    kernel: Kernel,
    params: FastSumParams,
    order: usize,
    /// Minimum pair separation (m) for the far field: the Gaussian cutoff, or 0 for a point vortex.
    cutoff: f64,
    direct: DirectSum,
    use_direct: bool,
    /// Few sources: every pair summed with the near-field kernel code, no tree.
    all_pairs: bool,
    /// Sources in tree order (in their original order on the all-pairs path).
    xs: Vec<f64>,
    ys: Vec<f64>,
    gs: Vec<f64>,
    /// Original index of each tree position.
    perm: Vec<u32>,
    /// Leaf node of each tree position.
    leaf_of: Vec<u32>,
    keys: Vec<(u64, u32)>,
    nodes: Vec<Node>,
    /// Node ranges per level (BFS order): level l is nodes `level_start[l]..level_start[l + 1]`.
    level_start: Vec<usize>,
    multipole: Vec<C>,
    /// Binomial coefficients C(n, k) at n * (2 MAX_ORDER + 2) + k.
    binom: Vec<f64>,
    /// C(k + l, k) at k (p + 1) + l, the M2L matrix.
    hankel: Vec<f64>,
    /// Whether the near-field sums may use AVX2.
    avx2: bool,
    work: Mutex<SelfWork>,
    /// The focus box of [`WakeVelocity::focus`], if one is set for the prepared sources.
    focus: Option<Focus>,
}

impl FastSum {
    /// A fast summation with the given kernel and settings. With an algebraic kernel it always uses the direct
    /// sum (see the module docs).
    pub fn new(kernel: Kernel, mut params: FastSumParams) -> Self {
        // The expansions diverge for theta >= 1; out-of-range (or NaN) angles fall back to the nearest sane one.
        params.theta = if params.theta.is_nan() {
            0.5
        } else {
            params.theta.clamp(0.05, 0.95)
        };
        let order = if params.order > 0 {
            params.order.clamp(1, MAX_ORDER)
        } else {
            order_for_tolerance(params.tolerance, params.theta)
        };
        let cutoff = match kernel.kind {
            KernelKind::Gaussian => gaussian_cutoff(params.tolerance) * kernel.core_radius,
            KernelKind::Algebraic => 0.0,
        };
        let binom = expansions::binomial_table();
        FastSum {
            kernel,
            params,
            order,
            cutoff,
            direct: DirectSum::new(kernel),
            use_direct: true,
            all_pairs: false,
            xs: Vec::new(),
            ys: Vec::new(),
            gs: Vec::new(),
            perm: Vec::new(),
            leaf_of: Vec::new(),
            keys: Vec::new(),
            nodes: Vec::new(),
            level_start: Vec::new(),
            multipole: Vec::new(),
            hankel: expansions::m2l_matrix(&binom, order),
            binom,
            avx2: avx2_available(),
            work: Mutex::new(SelfWork::default()),
            focus: None,
        }
    }

    /// The kernel in use.
    pub fn kernel(&self) -> Kernel {
        self.kernel
    }

    /// The settings in use.
    pub fn params(&self) -> FastSumParams {
        self.params
    }

    /// Expansion order p derived from the tolerance.
    pub fn order(&self) -> usize {
        self.order
    }

    /// Whether the prepared sources are summed pair by pair without a tree (few sources, or an algebraic kernel,
    /// which uses [`DirectSum`]).
    pub fn is_direct(&self) -> bool {
        self.use_direct || self.all_pairs
    }

    /// Number of tree cells of the prepared sources (0 when the direct sum is in use).
    pub fn cell_count(&self) -> usize {
        if self.use_direct || self.all_pairs {
            0
        } else {
            self.nodes.len()
        }
    }
}

impl WakeVelocity for FastSum {
    fn prepare(&mut self, sources: &Particles) {
        self.forget_focus();
        self.use_direct = self.kernel.kind == KernelKind::Algebraic || sources.is_empty();
        self.all_pairs = !self.use_direct && sources.len() < self.params.direct_below;
        if self.use_direct {
            self.direct.prepare(sources);
            return;
        }
        if self.all_pairs {
            self.xs.clone_from(&sources.x);
            self.ys.clone_from(&sources.y);
            self.gs.clone_from(&sources.gamma);
            return;
        }
        self.build_tree(sources);
        self.upward();
    }

    fn add_velocity(&self, x: &[f64], y: &[f64], u: &mut [f64], v: &mut [f64]) {
        self.add(x, y, None, u, v);
    }

    fn focus(&mut self, xmin: f64, xmax: f64, ymin: f64, ymax: f64) {
        self.build_focus(xmin, xmax, ymin, ymax);
    }

    fn add_velocity_skipping(&self, x: &[f64], y: &[f64], skip: &[bool], u: &mut [f64], v: &mut [f64]) {
        assert_eq!(skip.len(), x.len());
        self.add(x, y, Some(skip), u, v);
    }

    fn add_self_velocity(&self, sources: &Particles, u: &mut [f64], v: &mut [f64]) {
        self.add_self(sources, None, u, v);
    }

    fn add_self_velocity_skipping(&self, sources: &Particles, skip: &[bool], u: &mut [f64], v: &mut [f64]) {
        assert_eq!(skip.len(), sources.len());
        self.add_self(sources, Some(skip), u, v);
    }
}

impl FastSum {
    /// Adds the velocity at the prepared sources themselves not flagged in `skip` (the others are left
    /// unchanged, except on the direct sum's path): the full FMM with a tree, else the pair sums at the sources'
    /// positions, which are then the targets' too.
    fn add_self(&self, sources: &Particles, skip: Option<&[bool]>, u: &mut [f64], v: &mut [f64]) {
        if self.use_direct || self.all_pairs {
            self.add(&sources.x, &sources.y, skip, u, v);
        } else {
            debug_assert_eq!(sources.len(), self.xs.len(), "not the prepared sources");
            self.add_tree_self_velocity(skip, u, v);
        }
    }

    /// Adds the velocity at the targets not flagged in `skip` (the others are left unchanged).
    fn add(&self, x: &[f64], y: &[f64], skip: Option<&[bool]>, u: &mut [f64], v: &mut [f64]) {
        assert!(x.len() == y.len() && u.len() == x.len() && v.len() == x.len());
        let skipped = |i: usize| skip.is_some_and(|s| s[i]);
        if self.use_direct {
            // The reference sum has no per-target switch; skipped targets receive their velocity too.
            self.direct.add_velocity(x, y, u, v);
            return;
        }
        if self.all_pairs {
            // All pairs are cheap enough to take the exact core wherever it differs from a point vortex.
            let cut = if self.cutoff > 0.0 {
                GAUSSIAN_CUTOFF * self.kernel.core_radius
            } else {
                0.0
            };
            let (cut2, d) = (cut * cut, self.kernel.core_radius);
            for_target_chunks(CHUNK, x, y, u, v, |c, x, y, u, v| {
                for i in 0..x.len() {
                    if skipped(c * CHUNK + i) {
                        continue;
                    }
                    let (du, dv) = near_sum(x[i], y[i], &self.xs, &self.ys, &self.gs, cut2, 1.0 / (d * d), self.avx2);
                    u[i] += du * (0.5 / PI);
                    v[i] += dv * (0.5 / PI);
                }
            });
            return;
        }
        // Each target costs microseconds here, so small chunks already keep every thread busy.
        for_target_chunks(POINT_CHUNK, x, y, u, v, |c, x, y, u, v| {
            for i in 0..x.len() {
                if skipped(c * POINT_CHUNK + i) {
                    continue;
                }
                let (du, dv) = self
                    .focused_velocity(x[i], y[i])
                    .unwrap_or_else(|| self.point_velocity(x[i], y[i]));
                u[i] += du;
                v[i] += dv;
            }
        });
    }
}
