//! Fast summation of the desingularised Biot–Savart kernel: a 2D fast multipole method on an adaptive quadtree.
//!
//! In complex form a point vortex of circulation Gamma_j at z_j induces `u - i v = Gamma_j / (2 pi i (z - z_j))`,
//! so the far field of a cell is a Laurent series in `1 / (z - c)` (multipole) and the field of far cells around
//! a target cell a Taylor series in `z - c` (local expansion), both truncated at order p.
//!
//! - **Tree**: particles are sorted by a 64-bit Morton key and split into an adaptive quadtree (a cell is split
//!   while it holds more than `leaf_size` particles); each cell's expansion centre is the centre of the tight
//!   bounding box of its particles and its radius the half diagonal of that box.
//! - **Opening criterion**: cells A and B interact through expansions when `r_A + r_B < theta d` (d the distance
//!   between centres) and, for the Gaussian core, when every pair is at least [`gaussian_cutoff`] core radii
//!   apart, where the Gaussian kernel equals the point vortex to 1% of the tolerance. In the near field, pairs
//!   closer than the cutoff take the exact Gaussian core (1 - exp(-r^2/delta^2)) / r^2 (exponential to 2 ulp,
//!   see `one_minus_exp_neg`), the others the point vortex. The error is then the truncation error plus that
//!   1%; [`FastSumParams::tolerance`] sets p through [`order_for_tolerance`].
//! - **Two uses**: [`WakeVelocity::prepare`] builds the tree and the multipoles (O(N p)). Targets that are the
//!   prepared sources themselves (wake convection) go through the full FMM: a dual-tree traversal builds the
//!   interaction lists, local expansions are accumulated top down (M2L, L2L), and each particle gets its local
//!   expansion plus its near field. Any other targets (body points, a few at a time) walk the source tree on
//!   their own (multipole-to-point, opening angle theta / (2 - theta)), costing O(p log N) each, so that
//!   evaluation stays cheap for few targets. [`WakeVelocity::add_velocity_skipping`] leaves flagged targets out
//!   (frozen particles).
//! - **Near field** in four lanes with AVX2 when the CPU has it, else portable code with the same operations in
//!   the same order (same bits).
//! - **Small sets**: below [`FastSumParams::direct_below`] sources every pair is summed directly with the same
//!   exact kernel code as the near field (vectorised; equal to [`DirectSum`] to round-off), since the tree does
//!   not pay off there (crossover measured on the development machine: `examples/wake_scaling.rs --crossover`).
//! - **Algebraic core**: the Krasny kernel differs from a point vortex by O(delta^2 / r^2) at every distance, so
//!   a point-vortex far field would not be exact; with [`KernelKind::Algebraic`] this evaluator always uses the
//!   direct sum (exact, O(N M)).
//! - **Threads**: every parallel loop runs over fixed chunks or fixed per-cell lists with sums in a fixed order,
//!   so results are bit-identical for any number of rayon threads.

use super::{DirectSum, Kernel, Particles, WakeVelocity};
use crate::config::KernelKind;
use nalgebra::Complex;
use rayon::prelude::*;
use std::f64::consts::PI;
use std::sync::Mutex;

type C = Complex<f64>;

/// Separation (in core radii) beyond which the Gaussian core equals a point vortex to round-off:
/// exp(-6.1^2) = 7e-17; the cutoff used is [`gaussian_cutoff`] of the tolerance, at most this.
pub const GAUSSIAN_CUTOFF: f64 = 6.1;

/// Separation (in core radii) beyond which a pair takes the point-vortex form at relative velocity
/// `tolerance`: the Gaussian core differs from a point vortex by exp(-c^2) relatively, so c =
/// sqrt(ln(100 / tolerance)) keeps that difference 100 times below the tolerance (4.29 at 1e-6), and at most
/// [`GAUSSIAN_CUTOFF`]. A smaller cutoff shrinks the near field, which dominates the cost of a dense wake.
pub fn gaussian_cutoff(tolerance: f64) -> f64 {
    (100.0 / tolerance).ln().sqrt().min(GAUSSIAN_CUTOFF)
}

/// Largest expansion order; orders above 40 buy nothing in double precision at the default opening angle.
pub const MAX_ORDER: usize = 40;

/// Targets per parallel task (fixed, so the split does not depend on the thread count).
const CHUNK: usize = 512;

/// Targets per parallel task when each walks the tree on its own.
const POINT_CHUNK: usize = 8;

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
    /// Largest number of particles in a leaf cell.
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
            leaf_size: 32,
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

/// Expansion order p for a relative tolerance at opening angle `theta`.
///
/// Two cells passing the opening criterion with radii r_A ~ r_B ~ theta d / 2 have an M2L truncation error of
/// about rho^p with rho = (theta / 2) / (1 - theta / 2) = theta / (2 - theta) (1/3 at theta = 0.5). On the
/// wake-like sets of [`super::sample::wake_like`] the measured max error (relative to the largest speed) at
/// theta = 0.5 is about 8e-3 rho^(0.75 p), the relative L2 error ten times less. The order is chosen so that
/// this estimate of the max error is a third of the tolerance:
/// p = ceil(ln(tolerance / 0.025) / (0.75 ln rho)), clamped to [2, MAX_ORDER]; tests/wake.rs checks that the
/// measured relative L2 and max errors stay below the tolerance from 1e-2 to 1e-10.
pub fn order_for_tolerance(tolerance: f64, theta: f64) -> usize {
    let tol = tolerance.clamp(1e-16, 0.1);
    let th = theta.clamp(0.05, 0.95);
    let rho = th / (2.0 - th);
    let p = ((tol / 0.025).ln() / (0.75 * rho.ln())).ceil();
    (p.max(2.0) as usize).min(MAX_ORDER)
}

#[derive(Debug, Clone, Copy, Default)]
struct Node {
    /// Expansion centre (m).
    cx: f64,
    cy: f64,
    /// Half diagonal of the tight bounding box (m).
    radius: f64,
    /// Tight bounding box (m).
    xmin: f64,
    xmax: f64,
    ymin: f64,
    ymax: f64,
    /// Particle range in tree order.
    begin: u32,
    end: u32,
    /// Children are nodes first_child..first_child + n_children; none for a leaf.
    first_child: u32,
    n_children: u32,
    parent: u32,
}

impl Node {
    fn is_leaf(&self) -> bool {
        self.n_children == 0
    }
    /// Squared distance (m^2) from a point to the bounding box.
    fn box_dist2(&self, x: f64, y: f64) -> f64 {
        let dx = (self.xmin - x).max(x - self.xmax).max(0.0);
        let dy = (self.ymin - y).max(y - self.ymax).max(0.0);
        dx * dx + dy * dy
    }
}

/// Scratch of the self evaluation (interaction lists, local expansions, velocities in tree order), kept between
/// steps so that evaluation allocates nothing once the sizes have been reached.
#[derive(Debug, Default)]
struct SelfWork {
    pairs_m2l: Vec<(u32, u32)>,
    pairs_p2p: Vec<(u32, u32)>,
    m2l_start: Vec<u32>,
    m2l_src: Vec<u32>,
    p2p_start: Vec<u32>,
    p2p_src: Vec<u32>,
    local: Vec<C>,
    ut: Vec<f64>,
    vt: Vec<f64>,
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
    /// Sources as prepared (original order), to recognise self evaluation.
    src_x: Vec<f64>,
    src_y: Vec<f64>,
    /// Sources in tree order.
    xs: Vec<f64>,
    ys: Vec<f64>,
    gs: Vec<f64>,
    /// Original index of each tree position.
    perm: Vec<u32>,
    /// Leaf node of each tree position.
    leaf_of: Vec<u32>,
    keys: Vec<(u64, u32)>,
    nodes: Vec<Node>,
    /// Node ranges per level (BFS order): level l is nodes level_start[l]..level_start[l + 1].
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

/// Precomputed far field of the sources over a box of targets (the body inside the coupling iterations): one
/// local expansion about the box centre from every cell well separated from the box (the cell-cell criterion
/// of the self evaluation, so the same truncation error), and the particles of all other leaves gathered into
/// contiguous arrays for the near-field kernel. A target in the box then costs p complex multiply-adds and one
/// vectorised pass over the near particles, instead of a tree walk.
#[derive(Debug, Clone, Default)]
struct Focus {
    xmin: f64,
    xmax: f64,
    ymin: f64,
    ymax: f64,
    cx: f64,
    cy: f64,
    local: Vec<C>,
    near_x: Vec<f64>,
    near_y: Vec<f64>,
    near_g: Vec<f64>,
}

const BSTRIDE: usize = 2 * MAX_ORDER + 2;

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
        let mut binom = vec![0.0; BSTRIDE * BSTRIDE];
        for n in 0..BSTRIDE {
            binom[n * BSTRIDE] = 1.0;
            for k in 1..=n {
                binom[n * BSTRIDE + k] = binom[(n - 1) * BSTRIDE + k - 1] + binom[(n - 1) * BSTRIDE + k];
            }
        }
        FastSum {
            kernel,
            params,
            order,
            cutoff,
            direct: DirectSum::new(kernel),
            use_direct: true,
            all_pairs: false,
            src_x: Vec::new(),
            src_y: Vec::new(),
            xs: Vec::new(),
            ys: Vec::new(),
            gs: Vec::new(),
            perm: Vec::new(),
            leaf_of: Vec::new(),
            keys: Vec::new(),
            nodes: Vec::new(),
            level_start: Vec::new(),
            multipole: Vec::new(),
            hankel: (0..(order + 1) * (order + 1))
                .map(|i| binom[(i / (order + 1) + i % (order + 1)) * BSTRIDE + i / (order + 1)])
                .collect(),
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

    /// Work counts of the last self evaluation: (M2L translations, near-field pair interactions), for tuning.
    pub fn last_counts(&self) -> (usize, usize) {
        let w = self.work.lock().unwrap_or_else(|e| e.into_inner());
        let p2p = w
            .pairs_p2p
            .iter()
            .map(|&(t, s)| {
                let (a, b) = (&self.nodes[t as usize], &self.nodes[s as usize]);
                (a.end - a.begin) as usize * (b.end - b.begin) as usize
            })
            .sum();
        (w.pairs_m2l.len(), p2p)
    }

    #[inline(always)]
    fn binom(&self, n: usize, k: usize) -> f64 {
        self.binom[n * BSTRIDE + k]
    }

    fn build_tree(&mut self, s: &Particles) {
        let n = s.len();
        let (mut xmin, mut xmax, mut ymin, mut ymax) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
        for i in 0..n {
            xmin = xmin.min(s.x[i]);
            xmax = xmax.max(s.x[i]);
            ymin = ymin.min(s.y[i]);
            ymax = ymax.max(s.y[i]);
        }
        let mut size = (xmax - xmin).max(ymax - ymin);
        if size.is_nan() || size <= 0.0 || !size.is_finite() {
            size = 1.0;
        }
        let scale = 4294967296.0 / (size * (1.0 + 1e-9));
        // Every parallel step below writes element i from inputs only, so the thread count cannot matter.
        (0..n)
            .into_par_iter()
            .with_min_len(4096)
            .map(|i| {
                let qx = (((s.x[i] - xmin) * scale) as u64).min(u32::MAX as u64);
                let qy = (((s.y[i] - ymin) * scale) as u64).min(u32::MAX as u64);
                (interleave(qx) | (interleave(qy) << 1), i as u32)
            })
            .collect_into_vec(&mut self.keys);
        // (key, index) pairs are distinct, so the unstable sort has one possible result.
        self.keys.par_sort_unstable();
        let keys = &self.keys;
        keys.par_iter()
            .with_min_len(4096)
            .map(|k| k.1)
            .collect_into_vec(&mut self.perm);
        let perm = &self.perm;
        perm.par_iter()
            .with_min_len(4096)
            .map(|&j| s.x[j as usize])
            .collect_into_vec(&mut self.xs);
        perm.par_iter()
            .with_min_len(4096)
            .map(|&j| s.y[j as usize])
            .collect_into_vec(&mut self.ys);
        perm.par_iter()
            .with_min_len(4096)
            .map(|&j| s.gamma[j as usize])
            .collect_into_vec(&mut self.gs);

        // Breadth-first split, so that each level is a contiguous node range.
        self.nodes.clear();
        self.level_start.clear();
        self.nodes.push(Node {
            begin: 0,
            end: n as u32,
            ..Default::default()
        });
        self.level_start.push(0);
        let leaf = self.params.leaf_size.max(1);
        let mut level = 0usize;
        let mut start = 0usize;
        loop {
            let stop = self.nodes.len();
            self.level_start.push(stop);
            if start == stop {
                break;
            }
            for id in start..stop {
                let nd = self.nodes[id];
                let count = (nd.end - nd.begin) as usize;
                if count <= leaf || level >= 31 {
                    continue;
                }
                let shift = 62 - 2 * level as u32;
                let keys = &self.keys[nd.begin as usize..nd.end as usize];
                let first = self.nodes.len() as u32;
                let mut lo = 0usize;
                for q in 0..4u64 {
                    let hi = lo + keys[lo..].partition_point(|k| (k.0 >> shift) & 3 <= q);
                    if hi > lo {
                        self.nodes.push(Node {
                            begin: nd.begin + lo as u32,
                            end: nd.begin + hi as u32,
                            parent: id as u32,
                            ..Default::default()
                        });
                    }
                    lo = hi;
                }
                let nc = self.nodes.len() as u32 - first;
                self.nodes[id].first_child = first;
                self.nodes[id].n_children = nc;
            }
            start = stop;
            level += 1;
        }
        self.level_start.dedup();

        // Tight boxes bottom up (children come after their parent).
        self.leaf_of.clear();
        self.leaf_of.resize(n, 0);
        for id in (0..self.nodes.len()).rev() {
            let nd = self.nodes[id];
            let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
            if nd.is_leaf() {
                for i in nd.begin as usize..nd.end as usize {
                    x0 = x0.min(self.xs[i]);
                    x1 = x1.max(self.xs[i]);
                    y0 = y0.min(self.ys[i]);
                    y1 = y1.max(self.ys[i]);
                    self.leaf_of[i] = id as u32;
                }
            } else {
                for c in nd.first_child..nd.first_child + nd.n_children {
                    let ch = &self.nodes[c as usize];
                    x0 = x0.min(ch.xmin);
                    x1 = x1.max(ch.xmax);
                    y0 = y0.min(ch.ymin);
                    y1 = y1.max(ch.ymax);
                }
            }
            let m = &mut self.nodes[id];
            m.xmin = x0;
            m.xmax = x1;
            m.ymin = y0;
            m.ymax = y1;
            m.cx = 0.5 * (x0 + x1);
            m.cy = 0.5 * (y0 + y1);
            m.radius = 0.5 * (x1 - x0).hypot(y1 - y0);
        }
    }

    /// Multipoles bottom up, one level at a time; each cell writes only its own coefficients.
    fn upward(&mut self) {
        let p1 = self.order + 1;
        self.multipole.clear();
        self.multipole.resize(self.nodes.len() * p1, C::new(0.0, 0.0));
        let levels = self.level_start.len() - 1;
        for l in (0..levels).rev() {
            let (a, b) = (self.level_start[l], self.level_start[l + 1]);
            let (head, deeper) = self.multipole.split_at_mut(b * p1);
            let this = &mut head[a * p1..];
            let deeper = &*deeper;
            let nodes = &self.nodes;
            let (xs, ys, gs) = (&self.xs, &self.ys, &self.gs);
            let binom = &self.binom;
            this.par_chunks_mut(p1).enumerate().with_min_len(16).for_each(|(k, m)| {
                let nd = &nodes[a + k];
                let c = C::new(nd.cx, nd.cy);
                if nd.is_leaf() {
                    for i in nd.begin as usize..nd.end as usize {
                        let w = C::new(xs[i], ys[i]) - c;
                        let mut pw = C::new(gs[i], 0.0);
                        for mk in m.iter_mut() {
                            *mk += pw;
                            pw *= w;
                        }
                    }
                } else {
                    let mut dpow = [C::new(0.0, 0.0); MAX_ORDER + 1];
                    for ch in nd.first_child..nd.first_child + nd.n_children {
                        let cn = &nodes[ch as usize];
                        let d = C::new(cn.cx, cn.cy) - c;
                        dpow[0] = C::new(1.0, 0.0);
                        for j in 1..p1 {
                            dpow[j] = dpow[j - 1] * d;
                        }
                        let off = (ch as usize - b) * p1;
                        let am = &deeper[off..off + p1];
                        for kk in 0..p1 {
                            let mut acc = C::new(0.0, 0.0);
                            for (mm, amm) in am.iter().enumerate().take(kk + 1) {
                                acc += *amm * (dpow[kk - mm] * binom[kk * BSTRIDE + mm]);
                            }
                            m[kk] += acc;
                        }
                    }
                }
            });
        }
    }

    /// Dual-tree traversal: far pairs (both directions) for M2L and near leaf pairs for P2P.
    fn traverse(&self, w: &mut SelfWork) {
        w.pairs_m2l.clear();
        w.pairs_p2p.clear();
        self.self_interact(0, w);
    }

    fn self_interact(&self, a: u32, w: &mut SelfWork) {
        let nd = self.nodes[a as usize];
        if nd.is_leaf() {
            w.pairs_p2p.push((a, a));
            return;
        }
        let (f, n) = (nd.first_child, nd.n_children);
        for c in f..f + n {
            self.self_interact(c, w);
        }
        for c in f..f + n {
            for d in c + 1..f + n {
                self.interact(c, d, w);
            }
        }
    }

    fn interact(&self, a: u32, b: u32, w: &mut SelfWork) {
        let na = &self.nodes[a as usize];
        let nb = &self.nodes[b as usize];
        let d = (na.cx - nb.cx).hypot(na.cy - nb.cy);
        let rr = na.radius + nb.radius;
        if rr < self.params.theta * d && d - rr >= self.cutoff {
            w.pairs_m2l.push((a, b));
            w.pairs_m2l.push((b, a));
            return;
        }
        match (na.is_leaf(), nb.is_leaf()) {
            (true, true) => {
                w.pairs_p2p.push((a, b));
                w.pairs_p2p.push((b, a));
            }
            (false, true) => self.split(a, b, w, true),
            (true, false) => self.split(b, a, w, false),
            (false, false) => {
                if na.radius >= nb.radius {
                    self.split(a, b, w, true)
                } else {
                    self.split(b, a, w, false)
                }
            }
        }
    }

    /// Interacts the children of `big` with `other`, keeping the argument order fixed for determinism.
    fn split(&self, big: u32, other: u32, w: &mut SelfWork, big_first: bool) {
        let nd = self.nodes[big as usize];
        for c in nd.first_child..nd.first_child + nd.n_children {
            if big_first {
                self.interact(c, other, w);
            } else {
                self.interact(other, c, w);
            }
        }
    }

    /// Local expansions top down: L2L from the parent plus M2L from the interaction list, one level at a time.
    fn downward(&self, w: &mut SelfWork) {
        let p1 = self.order + 1;
        let nn = self.nodes.len();
        csr(&w.pairs_m2l, nn, &mut w.m2l_start, &mut w.m2l_src);
        csr(&w.pairs_p2p, nn, &mut w.p2p_start, &mut w.p2p_src);
        w.local.clear();
        w.local.resize(nn * p1, C::new(0.0, 0.0));
        let levels = self.level_start.len() - 1;
        let (m2l_start, m2l_src) = (&w.m2l_start, &w.m2l_src);
        for l in 0..levels {
            let (a, b) = (self.level_start[l], self.level_start[l + 1]);
            let (upper, rest) = w.local.split_at_mut(a * p1);
            let upper = &*upper;
            let this = &mut rest[..(b - a) * p1];
            this.par_chunks_mut(p1)
                .enumerate()
                .with_min_len(8)
                .for_each(|(k, loc)| {
                    let id = a + k;
                    let nd = &self.nodes[id];
                    let c = C::new(nd.cx, nd.cy);
                    if id > 0 {
                        let par = &self.nodes[nd.parent as usize];
                        let off = nd.parent as usize * p1;
                        self.l2l(&upper[off..off + p1], c - C::new(par.cx, par.cy), loc);
                    }
                    for &s in &m2l_src[m2l_start[id] as usize..m2l_start[id + 1] as usize] {
                        let ns = &self.nodes[s as usize];
                        let off = s as usize * p1;
                        self.m2l(&self.multipole[off..off + p1], c - C::new(ns.cx, ns.cy), loc);
                    }
                });
        }
    }

    /// Shifts a parent's local expansion by d = child centre - parent centre and adds it to `out`.
    #[inline]
    fn l2l(&self, b: &[C], d: C, out: &mut [C]) {
        let p1 = b.len();
        let mut dpow = [C::new(0.0, 0.0); MAX_ORDER + 1];
        dpow[0] = C::new(1.0, 0.0);
        for j in 1..p1 {
            dpow[j] = dpow[j - 1] * d;
        }
        for (m, o) in out.iter_mut().enumerate() {
            let mut acc = C::new(0.0, 0.0);
            for l in m..p1 {
                acc += b[l] * (dpow[l - m] * self.binom(l, m));
            }
            *o += acc;
        }
    }

    /// Adds the local expansion about the target centre of a multipole `a` at offset dz = target centre - source
    /// centre: b_l = (-1)^l / dz^(l+1) sum_k C(k+l, k) a_k / dz^k.
    #[inline]
    fn m2l(&self, a: &[C], dz: C, out: &mut [C]) {
        let p1 = a.len();
        let inv = dz.inv();
        let mut t = [C::new(0.0, 0.0); MAX_ORDER + 1];
        let mut pw = C::new(1.0, 0.0);
        for k in 0..p1 {
            t[k] = a[k] * pw;
            pw *= inv;
        }
        // Column by column, so that the inner loop runs over contiguous l and vectorises; each b_l still sums
        // over k in ascending order.
        let (mut re, mut im) = ([0.0; MAX_ORDER + 1], [0.0; MAX_ORDER + 1]);
        for (k, tk) in t.iter().enumerate().take(p1) {
            let h = &self.hankel[k * p1..k * p1 + p1];
            for l in 0..p1 {
                re[l] += tk.re * h[l];
                im[l] += tk.im * h[l];
            }
        }
        let mut scale = inv;
        for (l, o) in out.iter_mut().enumerate() {
            *o += C::new(re[l], im[l]) * scale;
            scale *= -inv;
        }
    }

    /// Near-field sum of the sources of leaf `s` at (x, y) with the exact Gaussian kernel: returns
    /// (sum of -dy f, sum of dx f) with f = Gamma factor(r^2). Leaves entirely beyond the cutoff take the
    /// point-vortex form.
    #[inline]
    fn p2p(&self, s: &Node, x: f64, y: f64) -> (f64, f64) {
        let (b, e) = (s.begin as usize, s.end as usize);
        let (xs, ys, gs) = (&self.xs[b..e], &self.ys[b..e], &self.gs[b..e]);
        let cut2 = self.cutoff * self.cutoff;
        let d = self.kernel.core_radius;
        // A leaf entirely beyond the cutoff takes the point-vortex form for every pair.
        let cut2 = if s.box_dist2(x, y) < cut2 { cut2 } else { 0.0 };
        near_sum(x, y, xs, ys, gs, cut2, 1.0 / (d * d), self.avx2)
    }

    /// Velocities at the prepared sources, in tree order, into w.ut / w.vt.
    fn self_velocities(&self, w: &mut SelfWork, skip: Option<&[bool]>) {
        self.traverse(w);
        self.downward(w);
        let n = self.xs.len();
        let p1 = self.order + 1;
        w.ut.clear();
        w.ut.resize(n, 0.0);
        w.vt.clear();
        w.vt.resize(n, 0.0);
        let (local, p2p_start, p2p_src) = (&w.local, &w.p2p_start, &w.p2p_src);
        w.ut.par_chunks_mut(CHUNK)
            .zip(w.vt.par_chunks_mut(CHUNK))
            .enumerate()
            .for_each(|(ci, (uc, vc))| {
                for k in 0..uc.len() {
                    let i = ci * CHUNK + k;
                    if skip.is_some_and(|s| s[self.perm[i] as usize]) {
                        continue;
                    }
                    let (x, y) = (self.xs[i], self.ys[i]);
                    let leaf = self.leaf_of[i] as usize;
                    let nd = &self.nodes[leaf];
                    let phi = local_value(&local[leaf * p1..leaf * p1 + p1], C::new(x - nd.cx, y - nd.cy));
                    // u - i v = phi / (2 pi i): u = Im(phi) / 2 pi, v = Re(phi) / 2 pi.
                    let (mut u, mut v) = (phi.im, phi.re);
                    for &s in &p2p_src[p2p_start[leaf] as usize..p2p_start[leaf + 1] as usize] {
                        let (du, dv) = self.p2p(&self.nodes[s as usize], x, y);
                        u += du;
                        v += dv;
                    }
                    uc[k] = u * (0.5 / PI);
                    vc[k] = v * (0.5 / PI);
                }
            });
    }

    /// Velocity (m/s) at one arbitrary point by walking the source tree.
    fn point_velocity(&self, x: f64, y: f64) -> (f64, f64) {
        let p1 = self.order + 1;
        // A point has no radius: theta / (2 - theta) gives it the same truncation ratio as two cells under theta.
        let theta = self.params.theta / (2.0 - self.params.theta);
        let cut = self.cutoff;
        let mut stack = [0u32; 4 * 64];
        let mut top = 1usize;
        let (mut u, mut v) = (0.0, 0.0);
        let z = C::new(x, y);
        while top > 0 {
            top -= 1;
            let nd = &self.nodes[stack[top] as usize];
            let d = (x - nd.cx).hypot(y - nd.cy);
            if nd.radius < theta * d && d - nd.radius >= cut {
                let t = (z - C::new(nd.cx, nd.cy)).inv();
                let a = &self.multipole[stack[top] as usize * p1..stack[top] as usize * p1 + p1];
                let mut phi = C::new(0.0, 0.0);
                for ak in a.iter().rev() {
                    phi = (phi + *ak) * t;
                }
                u += phi.im;
                v += phi.re;
            } else if nd.is_leaf() {
                let (du, dv) = self.p2p(nd, x, y);
                u += du;
                v += dv;
            } else {
                // Pushed in reverse so that children are visited in order (the sum order is fixed either way).
                for c in (nd.first_child..nd.first_child + nd.n_children).rev() {
                    stack[top] = c;
                    top += 1;
                }
            }
        }
        (u * (0.5 / PI), v * (0.5 / PI))
    }

    /// Velocity (m/s) at a point inside the focus box from its local expansion and near particles; None
    /// outside the box or with no focus.
    fn focused_velocity(&self, x: f64, y: f64) -> Option<(f64, f64)> {
        let f = self.focus.as_ref()?;
        if !(x >= f.xmin && x <= f.xmax && y >= f.ymin && y <= f.ymax) {
            return None;
        }
        let phi = local_value(&f.local, C::new(x - f.cx, y - f.cy));
        let d = self.kernel.core_radius;
        let cut2 = self.cutoff * self.cutoff;
        let (du, dv) = near_sum(x, y, &f.near_x, &f.near_y, &f.near_g, cut2, 1.0 / (d * d), self.avx2);
        // u - i v = phi / (2 pi i), as in the self evaluation.
        Some(((phi.im + du) * (0.5 / PI), (phi.re + dv) * (0.5 / PI)))
    }

    fn is_self(&self, x: &[f64], y: &[f64]) -> bool {
        x.len() == self.src_x.len()
            && !x.is_empty()
            && (x.as_ptr() == self.src_x.as_ptr() || x == self.src_x.as_slice())
            && y == self.src_y.as_slice()
    }
}

/// The local expansion sum of b_l zeta^l (Horner), zeta the target's offset from the expansion centre.
#[inline]
fn local_value(b: &[C], zeta: C) -> C {
    b.iter().rev().fold(C::new(0.0, 0.0), |phi, bl| phi * zeta + *bl)
}

/// Lanes of the near-field sums: independent partial sums, so that the loop vectorises, added in a fixed order.
const LANES: usize = 4;

/// Near-field velocity sums over the sources: (sum of -dy f, sum of dx f) with f = gamma / r^2 for pairs at
/// r^2 >= `cut2` (point vortex, summed in LANES lanes, source j in lane j % LANES) and f = gamma (1 - exp(-r^2 /
/// delta^2)) / r^2 (`inv_d2` = 1 / delta^2) for pairs inside, summed apart in source order. r = 0 (the target
/// itself) adds nothing. The AVX2 and the portable versions perform the same IEEE operations in the same order,
/// so they give the same bits.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub(crate) fn near_sum(
    x: f64,
    y: f64,
    xs: &[f64],
    ys: &[f64],
    gs: &[f64],
    cut2: f64,
    inv_d2: f64,
    avx2: bool,
) -> (f64, f64) {
    #[cfg(target_arch = "x86_64")]
    let s = if avx2 {
        // SAFETY: AVX2 support was checked at construction.
        unsafe { near_lanes_avx2(x, y, xs, ys, gs, cut2, inv_d2) }
    } else {
        near_lanes(x, y, xs, ys, gs, cut2, inv_d2)
    };
    #[cfg(not(target_arch = "x86_64"))]
    let s = {
        let _ = avx2;
        near_lanes(x, y, xs, ys, gs, cut2, inv_d2)
    };
    s.finish()
}

/// Partial sums of [`near_sum`].
#[derive(Debug, Clone, Copy, PartialEq)]
struct NearSums {
    u: [f64; LANES],
    v: [f64; LANES],
    /// Pairs inside the cutoff.
    cu: f64,
    cv: f64,
}

impl NearSums {
    fn zero() -> Self {
        NearSums {
            u: [0.0; LANES],
            v: [0.0; LANES],
            cu: 0.0,
            cv: 0.0,
        }
    }

    #[inline(always)]
    fn finish(&self) -> (f64, f64) {
        let u = (self.u[0] + self.u[1]) + (self.u[2] + self.u[3]);
        let v = (self.v[0] + self.v[1]) + (self.v[2] + self.v[3]);
        (u + self.cu, v + self.cv)
    }

    /// A pair inside the cutoff, with the exact Gaussian core.
    #[inline(always)]
    fn add_close(&mut self, dx: f64, dy: f64, r2: f64, g: f64, inv_d2: f64) {
        if r2 > 0.0 {
            let f = g * one_minus_exp_neg(r2 * inv_d2) / r2;
            self.cu -= dy * f;
            self.cv += dx * f;
        }
    }

    /// The sources from `from` on (past the last whole group of lanes), in lane 0 or apart.
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    fn tail(&mut self, from: usize, x: f64, y: f64, xs: &[f64], ys: &[f64], gs: &[f64], cut2: f64, inv_d2: f64) {
        for j in from..xs.len() {
            let dx = x - xs[j];
            let dy = y - ys[j];
            let r2 = dx * dx + dy * dy;
            if r2 < cut2 {
                self.add_close(dx, dy, r2, gs[j], inv_d2);
            } else {
                let f = gs[j] / r2;
                self.u[0] -= dy * f;
                self.v[0] += dx * f;
            }
        }
    }
}

#[inline(always)]
fn near_lanes(x: f64, y: f64, xs: &[f64], ys: &[f64], gs: &[f64], cut2: f64, inv_d2: f64) -> NearSums {
    let mut s = NearSums::zero();
    let n = xs.len() / LANES * LANES;
    for ((xc, yc), gc) in xs[..n]
        .chunks_exact(LANES)
        .zip(ys[..n].chunks_exact(LANES))
        .zip(gs[..n].chunks_exact(LANES))
    {
        for l in 0..LANES {
            let dx = x - xc[l];
            let dy = y - yc[l];
            let r2 = dx * dx + dy * dy;
            let inside = r2 < cut2;
            let f = if inside { 0.0 } else { gc[l] / r2 };
            s.u[l] -= dy * f;
            s.v[l] += dx * f;
        }
        for l in 0..LANES {
            let dx = x - xc[l];
            let dy = y - yc[l];
            let r2 = dx * dx + dy * dy;
            if r2 < cut2 {
                s.add_close(dx, dy, r2, gc[l], inv_d2);
            }
        }
    }
    s.tail(xs.len() / LANES * LANES, x, y, xs, ys, gs, cut2, inv_d2);
    s
}

/// [`near_lanes`] with AVX2 intrinsics for the point-vortex lanes; the few pairs inside the cutoff are done in
/// scalar code, found from the comparison mask.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn near_lanes_avx2(x: f64, y: f64, xs: &[f64], ys: &[f64], gs: &[f64], cut2: f64, inv_d2: f64) -> NearSums {
    use std::arch::x86_64::*;
    let len = xs.len();
    assert!(ys.len() == len && gs.len() == len);
    let n = len / LANES * LANES;
    let vx = _mm256_set1_pd(x);
    let vy = _mm256_set1_pd(y);
    let vcut = _mm256_set1_pd(cut2);
    let mut au = _mm256_setzero_pd();
    let mut av = _mm256_setzero_pd();
    let (mut cu, mut cv) = (0.0, 0.0);
    let mut s = NearSums::zero();
    let mut j = 0;
    while j < n {
        // SAFETY: j + LANES <= n <= the length of every slice (asserted above).
        let (sx, sy, sg) = unsafe {
            (
                _mm256_loadu_pd(xs.as_ptr().add(j)),
                _mm256_loadu_pd(ys.as_ptr().add(j)),
                _mm256_loadu_pd(gs.as_ptr().add(j)),
            )
        };
        let dx = _mm256_sub_pd(vx, sx);
        let dy = _mm256_sub_pd(vy, sy);
        let r2 = _mm256_add_pd(_mm256_mul_pd(dx, dx), _mm256_mul_pd(dy, dy));
        let inside = _mm256_cmp_pd::<_CMP_LT_OQ>(r2, vcut);
        let f = _mm256_andnot_pd(inside, _mm256_div_pd(sg, r2));
        au = _mm256_sub_pd(au, _mm256_mul_pd(dy, f));
        av = _mm256_add_pd(av, _mm256_mul_pd(dx, f));
        let mask = _mm256_movemask_pd(inside);
        if mask != 0 {
            s.cu = cu;
            s.cv = cv;
            for l in 0..LANES {
                if mask & (1 << l) != 0 {
                    let dxl = x - xs[j + l];
                    let dyl = y - ys[j + l];
                    s.add_close(dxl, dyl, dxl * dxl + dyl * dyl, gs[j + l], inv_d2);
                }
            }
            cu = s.cu;
            cv = s.cv;
        }
        j += LANES;
    }
    // SAFETY: LANES = 4 f64 each.
    unsafe {
        _mm256_storeu_pd(s.u.as_mut_ptr(), au);
        _mm256_storeu_pd(s.v.as_mut_ptr(), av);
    }
    s.cu = cu;
    s.cv = cv;
    s.tail(xs.len() / LANES * LANES, x, y, xs, ys, gs, cut2, inv_d2);
    s
}

/// [`near_lanes`] in eight AVX-512 lanes with 1 / r^2 from the 14-bit reciprocal estimate refined by two
/// Newton steps (relative error below 2^-52, against the divider's correctly rounded 2^-53) instead of a
/// division: the divider is the bottleneck of the other versions, and this runs about three times faster.
/// Its sums agree with [`near_lanes`] to round-off, not to the bit.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
pub(crate) unsafe fn near_lanes_avx512(
    x: f64,
    y: f64,
    xs: &[f64],
    ys: &[f64],
    gs: &[f64],
    cut2: f64,
    inv_d2: f64,
) -> (f64, f64) {
    use std::arch::x86_64::*;
    const W: usize = 8;
    let len = xs.len();
    assert!(ys.len() == len && gs.len() == len);
    let n = len / W * W;
    let vx = _mm512_set1_pd(x);
    let vy = _mm512_set1_pd(y);
    let vcut = _mm512_set1_pd(cut2);
    let one = _mm512_set1_pd(1.0);
    let mut au = _mm512_setzero_pd();
    let mut av = _mm512_setzero_pd();
    let mut s = NearSums::zero();
    let mut j = 0;
    while j < n {
        // SAFETY: j + W <= n <= the length of every slice (asserted above).
        let (sx, sy, sg) = unsafe {
            (
                _mm512_loadu_pd(xs.as_ptr().add(j)),
                _mm512_loadu_pd(ys.as_ptr().add(j)),
                _mm512_loadu_pd(gs.as_ptr().add(j)),
            )
        };
        let dx = _mm512_sub_pd(vx, sx);
        let dy = _mm512_sub_pd(vy, sy);
        let r2 = _mm512_fmadd_pd(dx, dx, _mm512_mul_pd(dy, dy));
        let far = _mm512_cmp_pd_mask::<_CMP_GE_OQ>(r2, vcut);
        let mut q = _mm512_rcp14_pd(r2);
        q = _mm512_fmadd_pd(q, _mm512_fnmadd_pd(r2, q, one), q);
        q = _mm512_fmadd_pd(q, _mm512_fnmadd_pd(r2, q, one), q);
        // Lanes inside the cutoff (the target itself among them, where q is not finite) are zeroed here.
        let f = _mm512_maskz_mul_pd(far, sg, q);
        au = _mm512_fnmadd_pd(dy, f, au);
        av = _mm512_fmadd_pd(dx, f, av);
        if far != 0xff {
            for l in 0..W {
                if far & (1 << l) == 0 {
                    let dxl = x - xs[j + l];
                    let dyl = y - ys[j + l];
                    s.add_close(dxl, dyl, dxl * dxl + dyl * dyl, gs[j + l], inv_d2);
                }
            }
        }
        j += W;
    }
    let u = _mm512_reduce_add_pd(au);
    let v = _mm512_reduce_add_pd(av);
    s.tail(n, x, y, xs, ys, gs, cut2, inv_d2);
    (u + s.u[0] + s.cu, v + s.v[0] + s.cv)
}

/// Whether [`near_lanes_avx512`] can run here.
pub(crate) fn avx512_available() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::arch::is_x86_feature_detected!("avx512f")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// 1 - exp(-x) = -expm1(-x) for x in [0, 40], to within two units in the last place, without a libm call so
/// that the near-field loop stays branch-free: x = -(k ln 2 + r) with |r| <= ln 2 / 2, expm1(r) by its Taylor
/// polynomial to degree 13 (truncation 1e-17 relative), and 1 - 2^k (1 + expm1(r)) = (1 - 2^k) - 2^k expm1(r).
#[inline(always)]
pub(crate) fn one_minus_exp_neg(x: f64) -> f64 {
    const LOG2E: f64 = std::f64::consts::LOG2_E;
    const LN2_HI: f64 = 0.693_147_180_369_123_8; // 0x3fe62e42fee00000: k * LN2_HI is exact
    const LN2_LO: f64 = 1.908_214_929_270_587_7e-10; // 0x3dea39ef35793c76
    // Adding 1.5 * 2^52 rounds to an integer held in the low mantissa bits.
    const MAGIC: f64 = 6_755_399_441_055_744.0;
    let t = -x;
    let kd = t * LOG2E + MAGIC;
    let k = kd - MAGIC;
    let r = (t - k * LN2_HI) - k * LN2_LO;
    let ki = (kd.to_bits() as i64).wrapping_sub(MAGIC.to_bits() as i64);
    let two_k = f64::from_bits(((ki + 1023) as u64) << 52);
    // expm1(r) = r + r^2 (1/2 + r (1/6 + ...)).
    let mut q = 1.0 / 6_227_020_800.0;
    q = q * r + 1.0 / 479_001_600.0;
    q = q * r + 1.0 / 39_916_800.0;
    q = q * r + 1.0 / 3_628_800.0;
    q = q * r + 1.0 / 362_880.0;
    q = q * r + 1.0 / 40_320.0;
    q = q * r + 1.0 / 5_040.0;
    q = q * r + 1.0 / 720.0;
    q = q * r + 1.0 / 120.0;
    q = q * r + 1.0 / 24.0;
    q = q * r + 1.0 / 6.0;
    q = q * r + 0.5;
    let em = r + r * r * q;
    (1.0 - two_k) - two_k * em
}

pub(crate) fn avx2_available() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::arch::is_x86_feature_detected!("avx2")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// Spreads the low 32 bits of `v` to the even bits of the result.
fn interleave(v: u64) -> u64 {
    let mut x = v & 0xffff_ffff;
    x = (x | (x << 16)) & 0x0000_ffff_0000_ffff;
    x = (x | (x << 8)) & 0x00ff_00ff_00ff_00ff;
    x = (x | (x << 4)) & 0x0f0f_0f0f_0f0f_0f0f;
    x = (x | (x << 2)) & 0x3333_3333_3333_3333;
    x = (x | (x << 1)) & 0x5555_5555_5555_5555;
    x
}

/// Compressed rows of (target, source) pairs, keeping the order of the pairs within each target (a counting sort).
fn csr(pairs: &[(u32, u32)], n: usize, start: &mut Vec<u32>, src: &mut Vec<u32>) {
    start.clear();
    start.resize(n + 1, 0);
    for &(t, _) in pairs {
        start[t as usize + 1] += 1;
    }
    for i in 0..n {
        start[i + 1] += start[i];
    }
    src.clear();
    src.resize(pairs.len(), 0);
    // start[t] serves as the fill cursor of row t, ending at the start of row t + 1; then shifted back.
    for &(t, s) in pairs {
        let slot = &mut start[t as usize];
        src[*slot as usize] = s;
        *slot += 1;
    }
    for i in (1..=n).rev() {
        start[i] = start[i - 1];
    }
    start[0] = 0;
}

impl WakeVelocity for FastSum {
    fn prepare(&mut self, sources: &Particles) {
        if let Some(f) = &mut self.focus {
            // Keep the storage for the next focus, but no stale box.
            f.xmin = f64::INFINITY;
            f.xmax = f64::NEG_INFINITY;
        }
        self.use_direct = self.kernel.kind == KernelKind::Algebraic || sources.is_empty();
        self.all_pairs = !self.use_direct && sources.len() < self.params.direct_below;
        if self.use_direct {
            self.direct.prepare(sources);
            self.src_x.clear();
            self.src_y.clear();
            return;
        }
        if self.all_pairs {
            self.xs.clone_from(&sources.x);
            self.ys.clone_from(&sources.y);
            self.gs.clone_from(&sources.gamma);
            return;
        }
        self.src_x.clone_from(&sources.x);
        self.src_y.clone_from(&sources.y);
        self.build_tree(sources);
        self.upward();
    }

    fn add_velocity(&self, x: &[f64], y: &[f64], u: &mut [f64], v: &mut [f64]) {
        self.add(x, y, None, u, v);
    }

    fn focus(&mut self, xmin: f64, xmax: f64, ymin: f64, ymax: f64) {
        if self.use_direct || self.all_pairs || self.nodes.is_empty() || !(xmin <= xmax && ymin <= ymax) {
            return;
        }
        let mut f = self.focus.take().unwrap_or_default();
        let p1 = self.order + 1;
        (f.xmin, f.xmax, f.ymin, f.ymax) = (xmin, xmax, ymin, ymax);
        (f.cx, f.cy) = (0.5 * (xmin + xmax), 0.5 * (ymin + ymax));
        let radius = 0.5 * (xmax - xmin).hypot(ymax - ymin);
        f.local.clear();
        f.local.resize(p1, C::new(0.0, 0.0));
        f.near_x.clear();
        f.near_y.clear();
        f.near_g.clear();
        let mut stack = [0u32; 4 * 64];
        let mut top = 1usize;
        while top > 0 {
            top -= 1;
            let id = stack[top] as usize;
            let nd = &self.nodes[id];
            let d = (f.cx - nd.cx).hypot(f.cy - nd.cy);
            let rr = nd.radius + radius;
            if rr < self.params.theta * d && d - rr >= self.cutoff {
                let dz = C::new(f.cx - nd.cx, f.cy - nd.cy);
                self.m2l(&self.multipole[id * p1..id * p1 + p1], dz, &mut f.local);
            } else if nd.is_leaf() {
                let (b, e) = (nd.begin as usize, nd.end as usize);
                f.near_x.extend_from_slice(&self.xs[b..e]);
                f.near_y.extend_from_slice(&self.ys[b..e]);
                f.near_g.extend_from_slice(&self.gs[b..e]);
            } else {
                // Pushed in reverse so that children are visited in order (the sum order is fixed either way).
                for c in (nd.first_child..nd.first_child + nd.n_children).rev() {
                    stack[top] = c;
                    top += 1;
                }
            }
        }
        self.focus = Some(f);
    }

    fn add_velocity_skipping(&self, x: &[f64], y: &[f64], skip: &[bool], u: &mut [f64], v: &mut [f64]) {
        assert_eq!(skip.len(), x.len());
        self.add(x, y, Some(skip), u, v);
    }
}

impl FastSum {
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
            x.par_chunks(CHUNK)
                .zip(y.par_chunks(CHUNK))
                .zip(u.par_chunks_mut(CHUNK).zip(v.par_chunks_mut(CHUNK)))
                .enumerate()
                .for_each(|(c, ((x, y), (u, v)))| {
                    for i in 0..x.len() {
                        if skipped(c * CHUNK + i) {
                            continue;
                        }
                        let (du, dv) =
                            near_sum(x[i], y[i], &self.xs, &self.ys, &self.gs, cut2, 1.0 / (d * d), self.avx2);
                        u[i] += du * (0.5 / PI);
                        v[i] += dv * (0.5 / PI);
                    }
                });
            return;
        }
        if self.is_self(x, y) {
            let mut guard = self.work.lock().unwrap_or_else(|e| e.into_inner());
            let w = &mut *guard;
            self.self_velocities(w, skip);
            let (ut, vt, perm) = (&w.ut, &w.vt, &self.perm);
            // Scatter back to the caller's order; each tree position maps to one original index.
            for (i, &j) in perm.iter().enumerate() {
                if !skipped(j as usize) {
                    u[j as usize] += ut[i];
                    v[j as usize] += vt[i];
                }
            }
            return;
        }
        // Each target costs microseconds here, so small chunks already keep every thread busy.
        x.par_chunks(POINT_CHUNK)
            .zip(y.par_chunks(POINT_CHUNK))
            .zip(u.par_chunks_mut(POINT_CHUNK).zip(v.par_chunks_mut(POINT_CHUNK)))
            .enumerate()
            .for_each(|(c, ((x, y), (u, v)))| {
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_minus_exp_neg_matches_libm_to_a_few_ulp() {
        let mut worst = 0.0f64;
        for i in 0..=400_000 {
            let x = 40.0 * (i as f64 / 400_000.0).powi(3);
            let exact = -(-x).exp_m1();
            let got = one_minus_exp_neg(x);
            if exact > 0.0 {
                worst = worst.max(((got - exact) / exact).abs() / f64::EPSILON);
            } else {
                assert_eq!(got, 0.0);
            }
        }
        assert!(worst <= 3.0, "worst {worst} ulp");
        assert_eq!(one_minus_exp_neg(40.0), 1.0);
    }

    #[test]
    #[cfg(target_arch = "x86_64")]
    fn avx2_lanes_give_the_portable_bits() {
        if !avx2_available() {
            return;
        }
        let p = crate::wake::sample::wake_like(4003, 0.01);
        for (i, cut2) in [(5usize, 0.0), (1234, 3.7e-3), (3999, 1e-2), (17, 1e-6)] {
            for (x, y) in [(p.x[i] + 1e-3, p.y[i]), (p.x[i], p.y[i])] {
                let a = near_lanes(x, y, &p.x, &p.y, &p.gamma, cut2, 1e4);
                // SAFETY: AVX2 checked above.
                let b = unsafe { near_lanes_avx2(x, y, &p.x, &p.y, &p.gamma, cut2, 1e4) };
                let bits = |r: &NearSums| {
                    (
                        r.u.map(f64::to_bits),
                        r.v.map(f64::to_bits),
                        r.cu.to_bits(),
                        r.cv.to_bits(),
                    )
                };
                assert_eq!(bits(&a), bits(&b));
                assert!(a.cu != 0.0 || cut2 < 1e-5);
            }
        }
    }
}
