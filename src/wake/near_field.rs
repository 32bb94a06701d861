//! The exact near-field pair sums, shared by the direct sum and the fast multipole method: at one target, the
//! velocity sums over a contiguous run of sources, with the exact Gaussian core for the pairs closer than a
//! cutoff and the point vortex beyond it, in vector lanes (AVX2, or AVX-512 for the direct sum, else portable
//! code).
//!
//! A sibling of [`super::fmm`] and [`super::direct`] rather than part of the FMM, so that the reference direct
//! sum does not depend on the method it checks.
//!
//! **Where the exact core is taken.** This is the one place the radii are stated (delta the core radius). The
//! Gaussian core differs from a point vortex by the relative amount exp(-r^2 / delta^2), so each caller takes
//! the exact core only where that difference matters for it:
//! - the direct sum, within sqrt(38) delta = 6.16 delta ([`POINT_VORTEX_BEYOND`]): beyond it
//!   1 - exp(-r^2 / delta^2) rounds to 1 (exp(-38) = 3.1e-17 < 2^-54), so the point vortex is the kernel to
//!   the bit;
//! - the FMM's all-pairs path (few sources), within 6.1 delta ([`GAUSSIAN_CUTOFF`]): exp(-6.1^2) = 6.9e-17,
//!   the point vortex to within one unit in the last place;
//! - the FMM's tree (leaf near fields, the focus box, and the opening criterion, which keeps every pair closer
//!   than this out of the expansions), within [`gaussian_cutoff`] of the tolerance = sqrt(ln(100 / tolerance))
//!   delta, at most 6.1 delta: 4.29 delta at the default tolerance 1e-6, where the difference is 1% of the
//!   tolerance.

/// Squared separation (core radii squared) beyond which the direct sum takes the point vortex: 38, i.e.
/// sqrt(38) = 6.16 core radii (see the module docs).
pub(crate) const POINT_VORTEX_BEYOND: f64 = 38.0;

/// Separation (core radii) beyond which the Gaussian core equals a point vortex to round-off, 6.1; the FMM's
/// all-pairs path takes the exact core within it and its tree within [`gaussian_cutoff`], at most this (see the
/// module docs).
pub const GAUSSIAN_CUTOFF: f64 = 6.1;

/// Separation (core radii) beyond which the FMM's tree takes the point vortex at a relative velocity
/// `tolerance` (dimensionless): sqrt(ln(100 / tolerance)), so that the core's difference exp(-c^2) is 100 times
/// below the tolerance, and at most [`GAUSSIAN_CUTOFF`]; 4.29 at 1e-6. A smaller cutoff shrinks the near field,
/// which dominates the cost of a dense wake.
pub fn gaussian_cutoff(tolerance: f64) -> f64 {
    (100.0 / tolerance).ln().sqrt().min(GAUSSIAN_CUTOFF)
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
