//! The body's focus box ([`WakeVelocity::focus`](crate::wake::WakeVelocity::focus)): inside the coupling
//! iterations the body is evaluated many times against the same sources, within a box that moves little, so the
//! far field over that box is computed once.
//!
//! Its own module because it is a third way to evaluate (beside the self evaluation and the point walk of
//! [`super::traversal`]), with its own state that the next `prepare` must invalidate.

use super::expansions::local_value;
use super::{C, FastSum};
use crate::wake::near_field::near_sum;
use std::f64::consts::PI;

/// Precomputed far field of the sources over a box of targets (the body inside the coupling iterations): one
/// local expansion about the box centre from every cell well separated from the box (the cell-cell criterion
/// of the self evaluation, so the same truncation error), and the particles of all other leaves gathered into
/// contiguous arrays for the near-field kernel. A target in the box then costs p complex multiply-adds and one
/// vectorised pass over the near particles, instead of a tree walk.
#[derive(Debug, Clone, Default)]
pub(super) struct Focus {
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

impl FastSum {
    /// Builds the focus box [xmin, xmax] x [ymin, ymax] (m) for the prepared sources, reusing the storage of the
    /// previous one. Does nothing for the direct paths, an empty tree or an empty box.
    pub(super) fn build_focus(&mut self, xmin: f64, xmax: f64, ymin: f64, ymax: f64) {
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

    /// Drops the box (new sources), keeping its storage for the next one.
    pub(super) fn forget_focus(&mut self) {
        if let Some(f) = &mut self.focus {
            // Keep the storage for the next focus, but no stale box.
            f.xmin = f64::INFINITY;
            f.xmax = f64::NEG_INFINITY;
        }
    }

    /// Velocity (m/s) at a point inside the focus box from its local expansion and near particles; None
    /// outside the box or with no focus.
    #[inline]
    pub(super) fn focused_velocity(&self, x: f64, y: f64) -> Option<(f64, f64)> {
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
}
