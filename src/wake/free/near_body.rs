//! The wake near the body: particles that crossed a panel within the trial step ([`Wake::first_crossing`],
//! mirrored back by [`Wake::reflect_crossings`]) and those that came to lie on a panel
//! ([`Wake::mark_absorbed`], removed at [`Wake::accept`]). A child of `free` because it works on the trial
//! wake's private arrays.

use super::{BodyNodes, Wake};
use crate::wake::far::min_max;

/// A particle marked by [`Wake::mark_absorbed`] to join the body's bound circulation at [`Wake::accept`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Absorption {
    /// Index of the particle in the wake (shedding order).
    pub particle: usize,
    /// Panel it joins (0 at the head).
    pub panel: usize,
    /// Position along the panel of the particle's nearest point on it, as a fraction of the panel from its
    /// head-side node (dimensionless, in [0, 1]).
    pub along: f64,
    /// Its circulation (m^2/s).
    pub circulation: f64,
}

/// A particle that crossed a body panel within the trial step ([`Wake::first_crossing`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Crossing {
    /// Index of the particle in the wake (shedding order).
    pub particle: usize,
    /// Panel crossed (0 at the head).
    pub panel: usize,
    /// Particle position at the committed time (m).
    pub from: [f64; 2],
    /// Particle position at the new time (m).
    pub to: [f64; 2],
    /// Its signed distance from the panel's line at the new time (m), positive on the panel's +n side.
    pub normal_offset: f64,
}

impl Wake {
    /// The first particle that crossed one of the body's panels but the last `skip_tail_panels` in the trial
    /// step from `before` (the body at the committed time) to `after` (at the new time), if any.
    ///
    /// The test: for each panel, the particle's coordinates in the panel's own frame (origin at its head-side
    /// node, axes along and normal to it) at the committed time and at the new time; the particle crossed when
    /// its normal coordinate changes sign and the tangential coordinate, interpolated to the sign change, lies
    /// within the panel. Exact for a panel that translates and a particle that moves straight; a good
    /// approximation over one small step otherwise. A bounding-box test of the particle's path against the
    /// body first keeps the cost at a few comparisons for the particles away from the body, so the check adds
    /// O(M) to a step whose wake evaluation is already O(M).
    pub fn first_crossing(&self, before: BodyNodes, after: BodyNodes, skip_tail_panels: usize) -> Option<Crossing> {
        let (k, j, e1) = self.find_crossing(before, after, skip_tail_panels, 0)?;
        Some(Crossing {
            particle: k,
            panel: j,
            from: [self.particles.x[k], self.particles.y[k]],
            to: [self.trial.x[k], self.trial.y[k]],
            normal_offset: e1,
        })
    }

    /// Mirrors every trial particle that crossed a body panel (the test of [`Wake::first_crossing`]) back
    /// across that panel's line at the new time, and returns how many. A zero-thickness body enforces no
    /// penetration only at its collocation points, so a particle of an old, slow near wake that the moving
    /// body sweeps into can jump across it in one step; mirrored, it keeps its circulation on the side it came
    /// from. The evaluator keeps the unmirrored positions for the rest of the step.
    pub fn reflect_crossings(&mut self, before: BodyNodes, after: BodyNodes, skip_tail_panels: usize) -> usize {
        let mut count = 0;
        let mut from = 0;
        while let Some((k, j, e1)) = self.find_crossing(before, after, skip_tail_panels, from) {
            let (dx, dy) = (after.x[j + 1] - after.x[j], after.y[j + 1] - after.y[j]);
            let l = dx.hypot(dy);
            let before = (self.trial.x[k], self.trial.y[k]);
            self.trial.x[k] += 2.0 * e1 * dy / l;
            self.trial.y[k] -= 2.0 * e1 * dx / l;
            // A mirror shorter than the rounding leaves the particle where the evaluator has it.
            self.trial_mirrored |= (self.trial.x[k], self.trial.y[k]) != before;
            count += 1;
            from = k + 1;
        }
        self.reflections += count;
        count
    }

    /// Marks for absorption into the bound circulation every trial particle closer to a panel of `body` (at
    /// the new time, panel lengths `lengths` (m)) than `within` times that panel's length (dimensionless; the
    /// last `skip_tail_panels` panels, and always the last one, where the near wake is shed, are not tested),
    /// and returns how many ([`Wake::absorptions`]). The particle goes to the panel nearest in units of its
    /// own length. See [`crate::fluid::PanelMethod::absorb_near_body`] for why.
    pub fn mark_absorbed(&mut self, body: BodyNodes, lengths: &[f64], within: f64, skip_tail_panels: usize) -> usize {
        self.absorbing.clear();
        if within <= 0.0 || self.trial.len() != self.particles.len() {
            return 0;
        }
        let n = lengths.len();
        // The trailing-edge node carries no vortex to lump onto: the last panel is never tested.
        let tested = n.saturating_sub(skip_tail_panels.max(1));
        if tested == 0 {
            return 0;
        }
        let (xs, ys) = (&body.x[..=tested], &body.y[..=tested]);
        let reach = within * lengths[..tested].iter().fold(0.0_f64, |a, &l| a.max(l));
        let ((lo_x, hi_x), (lo_y, hi_y)) = (min_max(xs), min_max(ys));
        for k in 0..self.trial.len() {
            let (px, py) = (self.trial.x[k], self.trial.y[k]);
            if px < lo_x - reach || px > hi_x + reach || py < lo_y - reach || py > hi_y + reach {
                continue;
            }
            // The panel nearest in units of its own length.
            let mut best: Option<(usize, f64, f64)> = None;
            for j in 0..tested {
                let (ax, ay) = (xs[j], ys[j]);
                let (dx, dy) = (xs[j + 1] - ax, ys[j + 1] - ay);
                let l2 = dx * dx + dy * dy;
                let along = (((px - ax) * dx + (py - ay) * dy) / l2).clamp(0.0, 1.0);
                let (ex, ey) = (px - ax - along * dx, py - ay - along * dy);
                let ratio = (ex * ex + ey * ey).sqrt() / l2.sqrt();
                if ratio < within && best.is_none_or(|(_, _, r)| ratio < r) {
                    best = Some((j, along, ratio));
                }
            }
            if let Some((j, along, _)) = best {
                self.absorbing.push(Absorption {
                    particle: k,
                    panel: j,
                    along,
                    circulation: self.trial.gamma[k],
                });
            }
        }
        self.absorbing.len()
    }

    /// The first particle from index `from` on that crossed one of the panels but the last `skip_tail_panels`
    /// in the trial step from `before` to `after`: (particle, panel, its normal coordinate at the new time (m)).
    pub(super) fn find_crossing(
        &self,
        before: BodyNodes,
        after: BodyNodes,
        skip_tail_panels: usize,
        from: usize,
    ) -> Option<(usize, usize, f64)> {
        let n = after.x.len() - 1;
        let tested = n.saturating_sub(skip_tail_panels);
        if tested == 0 || self.trial.len() != self.particles.len() {
            return None;
        }
        let (mut lo_x, mut lo_y) = (f64::INFINITY, f64::INFINITY);
        let (mut hi_x, mut hi_y) = (f64::NEG_INFINITY, f64::NEG_INFINITY);
        let mut margin: f64 = 0.0;
        for i in 0..=tested {
            for (x, y) in [(before.x[i], before.y[i]), (after.x[i], after.y[i])] {
                lo_x = lo_x.min(x);
                lo_y = lo_y.min(y);
                hi_x = hi_x.max(x);
                hi_y = hi_y.max(y);
            }
            if i > 0 {
                let l = (after.x[i] - after.x[i - 1]).hypot(after.y[i] - after.y[i - 1]);
                margin = margin.max(l);
            }
        }
        let (lo_x, lo_y, hi_x, hi_y) = (lo_x - margin, lo_y - margin, hi_x + margin, hi_y + margin);
        // The panel's side of (px, py): the normal coordinate times the panel's length, whose sign is the
        // normal coordinate's.
        let side = |bx: &[f64], by: &[f64], j: usize, px: f64, py: f64| {
            let (ax, ay) = (bx[j], by[j]);
            let (dx, dy) = (bx[j + 1] - ax, by[j + 1] - ay);
            let (rx, ry) = (px - ax, py - ay);
            dx * ry - dy * rx
        };
        let local = |bx: &[f64], by: &[f64], j: usize, px: f64, py: f64| {
            let (ax, ay) = (bx[j], by[j]);
            let (dx, dy) = (bx[j + 1] - ax, by[j + 1] - ay);
            let l2 = dx * dx + dy * dy;
            let (rx, ry) = (px - ax, py - ay);
            // Tangential coordinate as a fraction of the panel, normal coordinate in metres.
            ((rx * dx + ry * dy) / l2, side(bx, by, j, px, py) / l2.sqrt())
        };
        for k in from..self.particles.len() {
            let (x0, y0) = (self.particles.x[k], self.particles.y[k]);
            let (x1, y1) = (self.trial.x[k], self.trial.y[k]);
            if x0.max(x1) < lo_x || x0.min(x1) > hi_x || y0.max(y1) < lo_y || y0.min(y1) > hi_y {
                continue;
            }
            for j in 0..tested {
                // A particle that stayed on one side (or touched the panel's line) did not cross: the test
                // below needs opposite signs, which the division by the length keeps, so the coordinates are
                // computed only where the side changed, and every decision is the one they would give.
                let (side0, side1) = (side(before.x, before.y, j, x0, y0), side(after.x, after.y, j, x1, y1));
                if !((side0 < 0.0 && side1 > 0.0) || (side0 > 0.0 && side1 < 0.0)) {
                    continue;
                }
                let (s0, e0) = local(before.x, before.y, j, x0, y0);
                let (s1, e1) = local(after.x, after.y, j, x1, y1);
                if e0 * e1 < 0.0 {
                    let lambda = e0 / (e0 - e1);
                    let s = s0 + lambda * (s1 - s0);
                    if (0.0..=1.0).contains(&s) {
                        return Some((k, j, e1));
                    }
                }
            }
        }
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::KernelKind;
    use crate::wake::far::FarWakeParams;
    use crate::wake::{DirectSum, FirstStep, Kernel};

    /// The search as it was before it tested the sides first: both local coordinates on every panel.
    fn every_panel(wake: &Wake, before: BodyNodes, after: BodyNodes, tested: usize) -> Option<(usize, usize, f64)> {
        let local = |bx: &[f64], by: &[f64], j: usize, px: f64, py: f64| {
            let (ax, ay) = (bx[j], by[j]);
            let (dx, dy) = (bx[j + 1] - ax, by[j + 1] - ay);
            let l2 = dx * dx + dy * dy;
            let (rx, ry) = (px - ax, py - ay);
            ((rx * dx + ry * dy) / l2, (dx * ry - dy * rx) / l2.sqrt())
        };
        for k in 0..wake.particles.len() {
            let (x0, y0, x1, y1) = (
                wake.particles.x[k],
                wake.particles.y[k],
                wake.trial.x[k],
                wake.trial.y[k],
            );
            for j in 0..tested {
                let (s0, e0) = local(before.x, before.y, j, x0, y0);
                let (s1, e1) = local(after.x, after.y, j, x1, y1);
                if e0 * e1 < 0.0 && (0.0..=1.0).contains(&(s0 + e0 / (e0 - e1) * (s1 - s0))) {
                    return Some((k, j, e1));
                }
            }
        }
        None
    }

    /// A bent 10-panel body moving a little, and one particle at a time near it, moving by up to a panel's
    /// length (on the panels' lines, at their ends and exactly still among them): the search finds what the
    /// full test on every panel finds, to the bit, crossing or not.
    #[test]
    fn the_side_test_first_finds_what_the_full_test_finds() {
        let mut seed = 0x2545_f491_4f6c_dd1d_u64;
        let mut uniform = move || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 11) as f64 / (1u64 << 53) as f64
        };
        let kernel = Kernel::new(KernelKind::Gaussian, 0.0025);
        let evaluator = Box::new(DirectSum::new(kernel));
        let mut wake = Wake::new(
            kernel,
            [0.0, 0.0],
            FirstStep::AdamsBashforth,
            FarWakeParams::default(),
            4,
            evaluator,
        );
        let n = 10;
        let (mut crossed, mut on_line) = (0, 0);
        for trial in 0..20_000 {
            let phase = uniform();
            let shape = |t: f64| -> (Vec<f64>, Vec<f64>) {
                (0..=n)
                    .map(|i| {
                        let s = i as f64 / n as f64;
                        (s, 0.1 * s * s * (6.0 * (s - t)).sin())
                    })
                    .unzip()
            };
            let (bx, by) = shape(phase);
            let (ax, ay) = shape(phase + 0.01);
            let j = (uniform() * n as f64) as usize;
            let along = uniform();
            let (px, py) = (bx[j] + along * (bx[j + 1] - bx[j]), by[j] + along * (by[j + 1] - by[j]));
            let start = match trial % 4 {
                // On the panel's line at the old time: its side is exactly zero there.
                0 => (px, py),
                _ => (px + 0.1 * (uniform() - 0.5), py + 0.1 * (uniform() - 0.5)),
            };
            let end = match trial % 5 {
                0 => start,
                _ => (start.0 + 0.1 * (uniform() - 0.5), start.1 + 0.1 * (uniform() - 0.5)),
            };
            on_line += usize::from(trial % 4 == 0);
            wake.particles.clear();
            wake.particles.push(start.0, start.1, 1e-3);
            wake.trial.clear();
            wake.trial.push(end.0, end.1, 1e-3);
            let (before, after) = (BodyNodes { x: &bx, y: &by }, BodyNodes { x: &ax, y: &ay });
            let found = wake.find_crossing(before, after, 1, 0);
            let reference = every_panel(&wake, before, after, n - 1);
            assert_eq!(
                found.map(|(k, j, e)| (k, j, e.to_bits())),
                reference.map(|(k, j, e)| (k, j, e.to_bits())),
                "trial {trial}"
            );
            crossed += usize::from(found.is_some());
        }
        // Both outcomes are exercised.
        assert!(
            crossed > 1_000 && crossed < 19_000 && on_line > 0,
            "{crossed} crossings"
        );
    }
}
