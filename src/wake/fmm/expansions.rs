//! The complex expansions of the method and their translations. A cell's far field is the Laurent series
//! sum_k a_k / (z - c)^(k+1) about its centre c (multipole), the field of far cells near a target cell the Taylor
//! series sum_l b_l (z - c)^l (local expansion), both truncated at order p:
//! - P2M and M2M ([`FastSum::upward`]): multipoles from the particles of a leaf and from the children;
//! - M2L ([`FastSum::m2l`]) and L2L ([`FastSum::l2l`]): multipole to local, and a local shifted to a child;
//! - L2P ([`local_value`]) and M2P ([`multipole_value`]): an expansion evaluated at a point.
//!
//! The order p comes from the tolerance ([`order_for_tolerance`]). Which cells meet through which translation
//! is decided in [`super::traversal`] and [`super::focus`]; this module only does the algebra.

use super::{C, FastSum, for_chunks_mut};

/// Largest expansion order; orders above 40 buy nothing in double precision at the default opening angle.
pub const MAX_ORDER: usize = 40;

/// Expansion order p for a relative tolerance at opening angle `theta`.
///
/// Two cells passing the opening criterion with radii r_A ~ r_B ~ theta d / 2 have an M2L truncation error of
/// about rho^p with rho = (theta / 2) / (1 - theta / 2) = theta / (2 - theta) (1/3 at theta = 0.5). On the
/// wake-like sets of [`crate::wake::sample::wake_like`] the measured max error (relative to the largest speed) at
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

/// Row length of the binomial table: C(n, k) for n, k up to 2 MAX_ORDER + 1, what the M2L matrix needs.
pub(super) const BSTRIDE: usize = 2 * MAX_ORDER + 2;

/// Binomial coefficients C(n, k) at n * BSTRIDE + k (Pascal's triangle, exact in f64 at these sizes).
pub(super) fn binomial_table() -> Vec<f64> {
    let mut binom = vec![0.0; BSTRIDE * BSTRIDE];
    for n in 0..BSTRIDE {
        binom[n * BSTRIDE] = 1.0;
        for k in 1..=n {
            binom[n * BSTRIDE + k] = binom[(n - 1) * BSTRIDE + k - 1] + binom[(n - 1) * BSTRIDE + k];
        }
    }
    binom
}

/// The M2L matrix of order `order`: C(k + l, k) at k (order + 1) + l, from the binomial table.
pub(super) fn m2l_matrix(binom: &[f64], order: usize) -> Vec<f64> {
    (0..(order + 1) * (order + 1))
        .map(|i| binom[(i / (order + 1) + i % (order + 1)) * BSTRIDE + i / (order + 1)])
        .collect()
}

impl FastSum {
    #[inline(always)]
    fn binom(&self, n: usize, k: usize) -> f64 {
        self.binom[n * BSTRIDE + k]
    }

    /// Multipoles bottom up, one level at a time; each cell writes only its own coefficients.
    pub(super) fn upward(&mut self) {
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
            for_chunks_mut(this, p1, 16, |k, m| {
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

    /// Shifts a parent's local expansion by d = child centre - parent centre and adds it to `out`.
    #[inline]
    pub(super) fn l2l(&self, b: &[C], d: C, out: &mut [C]) {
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
    /// centre: b_l = (-1)^l / dz^(l+1) sum_k C(k+l, k) a_k / dz^k. With AVX2 the same operations run in wider
    /// lanes (no fused multiply-add), so the bits do not depend on the CPU.
    #[inline]
    pub(super) fn m2l(&self, a: &[C], dz: C, out: &mut [C]) {
        #[cfg(target_arch = "x86_64")]
        if self.avx2 {
            // SAFETY: AVX2 support was checked at construction.
            unsafe { m2l_avx2(&self.hankel, a, dz, out) };
            return;
        }
        m2l_with(&self.hankel, a, dz, out);
    }
}

/// [`FastSum::m2l`] compiled for AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn m2l_avx2(hankel: &[f64], a: &[C], dz: C, out: &mut [C]) {
    m2l_with(hankel, a, dz, out);
}

/// [`FastSum::m2l`] with the M2L matrix `hankel`.
#[inline(always)]
fn m2l_with(hankel: &[f64], a: &[C], dz: C, out: &mut [C]) {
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
        let h = &hankel[k * p1..k * p1 + p1];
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

/// The local expansion sum of b_l zeta^l (Horner), zeta the target's offset from the expansion centre.
#[inline]
pub(super) fn local_value(b: &[C], zeta: C) -> C {
    b.iter().rev().fold(C::new(0.0, 0.0), |phi, bl| phi * zeta + *bl)
}

/// The multipole sum of a_k t^(k+1) (Horner), t = 1 / (target - expansion centre).
#[inline]
pub(super) fn multipole_value(a: &[C], t: C) -> C {
    let mut phi = C::new(0.0, 0.0);
    for ak in a.iter().rev() {
        phi = (phi + *ak) * t;
    }
    phi
}
