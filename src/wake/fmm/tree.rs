//! The adaptive quadtree of the sources: particles sorted by a 64-bit Morton key and split breadth first while a
//! cell holds more than `leaf_size` of them; each cell's expansion centre is the centre of the tight bounding
//! box of its particles and its radius the half diagonal of that box.
//!
//! Only geometry and ordering live here: the expansions of the cells are built in [`super::expansions`] and the
//! walks over the tree in [`super::traversal`] and [`super::focus`].

use super::{FastSum, fill_with, one_thread};
use crate::wake::Particles;
use rayon::prelude::*;

/// A cell of the quadtree.
#[derive(Debug, Clone, Copy, Default)]
pub(super) struct Node {
    /// Expansion centre (m).
    pub(super) cx: f64,
    pub(super) cy: f64,
    /// Half diagonal of the tight bounding box (m).
    pub(super) radius: f64,
    /// Tight bounding box (m).
    pub(super) xmin: f64,
    pub(super) xmax: f64,
    pub(super) ymin: f64,
    pub(super) ymax: f64,
    /// Particle range in tree order.
    pub(super) begin: u32,
    pub(super) end: u32,
    /// Children are nodes first_child..first_child + n_children; none for a leaf.
    pub(super) first_child: u32,
    pub(super) n_children: u32,
    pub(super) parent: u32,
}

impl Node {
    #[inline]
    pub(super) fn is_leaf(&self) -> bool {
        self.n_children == 0
    }
}

impl FastSum {
    /// Sorts the sources into tree order (`xs`, `ys`, `gs`, `perm`) and builds the cells (`nodes`,
    /// `level_start`, `leaf_of`).
    pub(super) fn build_tree(&mut self, s: &Particles) {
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
        // Every step below writes element i from inputs only, so the thread count cannot matter.
        fill_with(&mut self.keys, n, |i| {
            let qx = (((s.x[i] - xmin) * scale) as u64).min(u32::MAX as u64);
            let qy = (((s.y[i] - ymin) * scale) as u64).min(u32::MAX as u64);
            (interleave(qx) | (interleave(qy) << 1), i as u32)
        });
        // (key, index) pairs are distinct, so the unstable sort has one possible result.
        if one_thread() {
            self.keys.sort_unstable();
        } else {
            self.keys.par_sort_unstable();
        }
        let keys = &self.keys;
        fill_with(&mut self.perm, n, |k| keys[k].1);
        let perm = &self.perm;
        fill_with(&mut self.xs, n, |k| s.x[perm[k] as usize]);
        fill_with(&mut self.ys, n, |k| s.y[perm[k] as usize]);
        fill_with(&mut self.gs, n, |k| s.gamma[perm[k] as usize]);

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
