//! The walks over the source tree, and the evaluation they drive.
//!
//! - **At the sources themselves** (the wake's own velocities, O(N)): a dual-tree traversal pairs cells that
//!   pass the opening criterion (`r_A + r_B < theta d`, and every pair at least the Gaussian cutoff apart, see
//!   [`crate::wake::near_field`]) into M2L interaction lists and the remaining leaf pairs into near-field (P2P)
//!   lists; local expansions are accumulated top down (L2L, M2L), and each particle gets its leaf's local
//!   expansion plus the near field of its P2P list.
//! - **At any other point** (body points, a few at a time, O(p log N) each): the point walks the tree on its own,
//!   taking a cell's multipole where `r < theta / (2 - theta) d` and the cutoff allow, else its children or,
//!   at a leaf, its particles.
//!
//! The tree is built in [`super::tree`], the translations are in [`super::expansions`]; the body's focus box,
//! which replaces the point walk inside one box, is in [`super::focus`].

use super::expansions::{local_value, multipole_value};
use super::tree::Node;
use super::{C, CHUNK, FastSum, for_chunks_mut, for_target_chunks};
use crate::wake::near_field::near_sum_runs;
use std::f64::consts::PI;

/// Scratch of the self evaluation (interaction lists, local expansions, velocities in tree order), kept between
/// steps so that evaluation allocates nothing once the sizes have been reached.
#[derive(Debug, Default)]
pub(super) struct SelfWork {
    pairs_m2l: Vec<(u32, u32)>,
    pairs_p2p: Vec<(u32, u32)>,
    m2l_start: Vec<u32>,
    m2l_src: Vec<u32>,
    p2p_start: Vec<u32>,
    p2p_src: Vec<u32>,
    /// The near sources of each leaf as runs of tree positions (begin, end): leaf t's are
    /// `near_runs[near_start[t]..near_start[t + 1]]`, the source leaves sorted and adjacent ones merged.
    near_start: Vec<u32>,
    near_runs: Vec<(u32, u32)>,
    local: Vec<C>,
    ut: Vec<f64>,
    vt: Vec<f64>,
}

impl FastSum {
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

    /// Adds the velocities at the prepared sources themselves, in their prepared order, to (u, v), leaving out
    /// the targets flagged in `skip`: the full FMM path.
    pub(super) fn add_tree_self_velocity(&self, skip: Option<&[bool]>, u: &mut [f64], v: &mut [f64]) {
        assert!(u.len() == self.xs.len() && v.len() == self.xs.len());
        let skipped = |i: usize| skip.is_some_and(|s| s[i]);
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
        let (dx, dy) = (na.cx - nb.cx, na.cy - nb.cy);
        // Not hypot: this runs for every cell pair met, and the libm call cost a few per cent of an evaluation.
        let d = (dx * dx + dy * dy).sqrt();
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
            for_chunks_mut(this, p1, 8, |k, loc| {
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

    /// Near-field sum of the sources of leaf `s` at (x, y) with the exact Gaussian kernel: returns
    /// (sum of -dy f, sum of dx f) with f = Gamma factor(r^2).
    #[inline]
    fn p2p(&self, s: &Node, x: f64, y: f64) -> (f64, f64) {
        self.near_field(x, y, &[(s.begin, s.end)])
    }

    /// Near-field sum at (x, y) of the sources in the runs of tree positions (begin, end), as [`Self::p2p`].
    #[inline]
    fn near_field(&self, x: f64, y: f64, runs: &[(u32, u32)]) -> (f64, f64) {
        let d = self.kernel.core_radius;
        let cut2 = self.cutoff * self.cutoff;
        near_sum_runs(x, y, &self.xs, &self.ys, &self.gs, runs, cut2, 1.0 / (d * d), self.avx2)
    }

    /// The near sources of every leaf as merged runs of tree positions (`near_start`, `near_runs`), from the
    /// P2P lists: a leaf's near leaves are mostly neighbours in tree order too, so a target meets a few long
    /// contiguous runs instead of many leaves.
    fn near_runs(&self, w: &mut SelfWork) {
        let nn = self.nodes.len();
        w.near_start.clear();
        w.near_start.push(0);
        w.near_runs.clear();
        for t in 0..nn {
            let row = w.near_runs.len();
            for &s in &w.p2p_src[w.p2p_start[t] as usize..w.p2p_start[t + 1] as usize] {
                let ns = &self.nodes[s as usize];
                w.near_runs.push((ns.begin, ns.end));
            }
            // Source leaves are disjoint, so sorting by start orders them; then merge the touching ones.
            let leaves = &mut w.near_runs[row..];
            leaves.sort_unstable();
            let mut merged = row;
            for k in row..w.near_runs.len() {
                let (b, e) = w.near_runs[k];
                if merged > row && w.near_runs[merged - 1].1 == b {
                    w.near_runs[merged - 1].1 = e;
                } else {
                    w.near_runs[merged] = (b, e);
                    merged += 1;
                }
            }
            w.near_runs.truncate(merged);
            w.near_start.push(merged as u32);
        }
    }

    /// Velocities at the prepared sources, in tree order, into w.ut / w.vt.
    fn self_velocities(&self, w: &mut SelfWork, skip: Option<&[bool]>) {
        self.traverse(w);
        self.downward(w);
        self.near_runs(w);
        let n = self.xs.len();
        let p1 = self.order + 1;
        w.ut.clear();
        w.ut.resize(n, 0.0);
        w.vt.clear();
        w.vt.resize(n, 0.0);
        let (local, near_start, near_runs) = (&w.local, &w.near_start, &w.near_runs);
        for_target_chunks(CHUNK, &self.xs, &self.ys, &mut w.ut, &mut w.vt, |ci, xc, yc, uc, vc| {
            for k in 0..uc.len() {
                let i = ci * CHUNK + k;
                if skip.is_some_and(|s| s[self.perm[i] as usize]) {
                    continue;
                }
                let (x, y) = (xc[k], yc[k]);
                let leaf = self.leaf_of[i] as usize;
                let nd = &self.nodes[leaf];
                let phi = local_value(&local[leaf * p1..leaf * p1 + p1], C::new(x - nd.cx, y - nd.cy));
                // u - i v = phi / (2 pi i): u = Im(phi) / 2 pi, v = Re(phi) / 2 pi.
                let runs = &near_runs[near_start[leaf] as usize..near_start[leaf + 1] as usize];
                let (du, dv) = self.near_field(x, y, runs);
                uc[k] = (phi.im + du) * (0.5 / PI);
                vc[k] = (phi.re + dv) * (0.5 / PI);
            }
        });
    }

    /// Velocity (m/s) at one arbitrary point by walking the source tree.
    #[inline]
    pub(super) fn point_velocity(&self, x: f64, y: f64) -> (f64, f64) {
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
                let phi = multipole_value(a, t);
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
