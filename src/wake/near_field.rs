//! The exact near-field pair sums, shared by the direct sum, the fast multipole method and the body's node
//! vortices acting on the wake: at one target, the velocity sums over runs of contiguous sources, with the
//! exact Gaussian core for the pairs closer than a cutoff and the point vortex beyond it, in vector lanes
//! (AVX2, or AVX-512 for the direct sum, else portable code). The core's exponential is evaluated in the lanes
//! too ([`one_minus_exp_neg`]), for each group of lanes holding a pair inside the cutoff, so that a dense near
//! field (the slow early wake has hundreds of pairs inside the cutoff per particle) costs no scalar libm call.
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

/// Largest argument of the core's exponential that the lanes evaluate (dimensionless): lanes beyond the cutoff
/// are clamped to it before their (discarded) exponential, so that it stays finite. Above every cutoff
/// (POINT_VORTEX_BEYOND = 38 is the largest).
const EXP_ARG_MAX: f64 = 40.0;

/// Near-field velocity sums over the sources: (sum of -dy f, sum of dx f) with f = gamma / r^2 for pairs at
/// r^2 >= `cut2` (point vortex) and f = gamma (1 - exp(-r^2 / delta^2)) / r^2 (`inv_d2` = 1 / delta^2) inside;
/// r = 0 (the target itself) adds nothing. [`near_sum_runs`] over the one run of all the sources.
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
    let all = [(0, xs.len() as u32)];
    near_sum_runs(x, y, xs, ys, gs, &all, cut2, inv_d2, avx2)
}

/// [`near_sum`] over the sources in the index ranges `runs` (begin, end) of the arrays: within a run, source
/// `begin + j` goes to lane j % LANES (the last partial group padded with zero sources), the lanes of every run
/// accumulate together and are added in a fixed order at the end. Each group of LANES pairs is branch-free but
/// for one test: the core's exponential (in lanes, [`one_minus_exp_neg`]) is evaluated only for groups with a
/// pair inside the cutoff. The AVX2 and the portable versions perform the same IEEE operations in the same
/// order, so they give the same bits.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub(crate) fn near_sum_runs(
    x: f64,
    y: f64,
    xs: &[f64],
    ys: &[f64],
    gs: &[f64],
    runs: &[(u32, u32)],
    cut2: f64,
    inv_d2: f64,
    avx2: bool,
) -> (f64, f64) {
    assert!(ys.len() == xs.len() && gs.len() == xs.len());
    assert!(runs.iter().all(|&(b, e)| b <= e && e as usize <= xs.len()));
    #[cfg(target_arch = "x86_64")]
    let s = if avx2 {
        // SAFETY: the caller found AVX2 ([`avx2_available`]); the runs are inside the slices (asserted above).
        unsafe { near_runs_avx2(x, y, xs, ys, gs, runs, cut2, inv_d2) }
    } else {
        near_runs(x, y, xs, ys, gs, runs, cut2, inv_d2)
    };
    #[cfg(not(target_arch = "x86_64"))]
    let s = {
        let _ = avx2;
        near_runs(x, y, xs, ys, gs, runs, cut2, inv_d2)
    };
    s.finish()
}

/// Partial sums of [`near_sum_runs`], one per lane.
#[derive(Debug, Clone, Copy, PartialEq)]
struct NearSums {
    u: [f64; LANES],
    v: [f64; LANES],
}

impl NearSums {
    #[inline(always)]
    fn finish(&self) -> (f64, f64) {
        let u = (self.u[0] + self.u[1]) + (self.u[2] + self.u[3]);
        let v = (self.v[0] + self.v[1]) + (self.v[2] + self.v[3]);
        (u, v)
    }
}

/// The portable lanes of [`near_sum_runs`]: the operations of [`near_runs_avx2`], lane by lane.
#[allow(clippy::too_many_arguments)]
fn near_runs(
    x: f64,
    y: f64,
    xs: &[f64],
    ys: &[f64],
    gs: &[f64],
    runs: &[(u32, u32)],
    cut2: f64,
    inv_d2: f64,
) -> NearSums {
    let mut s = NearSums {
        u: [0.0; LANES],
        v: [0.0; LANES],
    };
    for &(b, e) in runs {
        let (b, e) = (b as usize, e as usize);
        let mut j = b;
        while j < e {
            let take = (e - j).min(LANES);
            let (mut sx, mut sy, mut sg) = ([0.0; LANES], [0.0; LANES], [0.0; LANES]);
            sx[..take].copy_from_slice(&xs[j..j + take]);
            sy[..take].copy_from_slice(&ys[j..j + take]);
            sg[..take].copy_from_slice(&gs[j..j + take]);
            let (mut dx, mut dy, mut r2) = ([0.0; LANES], [0.0; LANES], [0.0; LANES]);
            for l in 0..LANES {
                dx[l] = x - sx[l];
                dy[l] = y - sy[l];
                r2[l] = dx[l] * dx[l] + dy[l] * dy[l];
            }
            let inside = r2.map(|r2| r2 < cut2);
            let mut f = [0.0; LANES];
            for l in 0..LANES {
                f[l] = if r2[l] > 0.0 { sg[l] / r2[l] } else { 0.0 };
            }
            if inside.contains(&true) {
                for l in 0..LANES {
                    let a = r2[l] * inv_d2;
                    let w = one_minus_exp_neg(if a < EXP_ARG_MAX { a } else { EXP_ARG_MAX });
                    f[l] *= if inside[l] { w } else { 1.0 };
                }
            }
            for l in 0..LANES {
                s.u[l] -= dy[l] * f[l];
                s.v[l] += dx[l] * f[l];
            }
            j += take;
        }
    }
    s
}

/// [`near_runs`] with AVX2 intrinsics, the core's exponential in lanes ([`one_minus_exp_neg_avx2`]).
///
/// # Safety
/// Every run must lie inside the three slices, which have one length.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[allow(clippy::too_many_arguments)]
unsafe fn near_runs_avx2(
    x: f64,
    y: f64,
    xs: &[f64],
    ys: &[f64],
    gs: &[f64],
    runs: &[(u32, u32)],
    cut2: f64,
    inv_d2: f64,
) -> NearSums {
    use std::arch::x86_64::*;
    let vx = _mm256_set1_pd(x);
    let vy = _mm256_set1_pd(y);
    let vcut = _mm256_set1_pd(cut2);
    let vinv = _mm256_set1_pd(inv_d2);
    let vmax = _mm256_set1_pd(EXP_ARG_MAX);
    let one = _mm256_set1_pd(1.0);
    let zero = _mm256_setzero_pd();
    let lane = _mm256_set_epi64x(3, 2, 1, 0);
    let mut au = _mm256_setzero_pd();
    let mut av = _mm256_setzero_pd();
    for &(b, e) in runs {
        let (mut j, e) = (b as usize, e as usize);
        while j < e {
            let (sx, sy, sg);
            if j + LANES <= e {
                // SAFETY: j + LANES <= e <= the length of every slice (the caller's contract).
                unsafe {
                    sx = _mm256_loadu_pd(xs.as_ptr().add(j));
                    sy = _mm256_loadu_pd(ys.as_ptr().add(j));
                    sg = _mm256_loadu_pd(gs.as_ptr().add(j));
                }
            } else {
                // The last partial group: lanes past the run load zeros, as in the portable version.
                let mask = _mm256_cmpgt_epi64(_mm256_set1_epi64x((e - j) as i64), lane);
                // SAFETY: only the lanes j..e, inside every slice, are read.
                unsafe {
                    sx = _mm256_maskload_pd(xs.as_ptr().add(j), mask);
                    sy = _mm256_maskload_pd(ys.as_ptr().add(j), mask);
                    sg = _mm256_maskload_pd(gs.as_ptr().add(j), mask);
                }
            }
            let dx = _mm256_sub_pd(vx, sx);
            let dy = _mm256_sub_pd(vy, sy);
            let r2 = _mm256_add_pd(_mm256_mul_pd(dx, dx), _mm256_mul_pd(dy, dy));
            let inside = _mm256_cmp_pd::<_CMP_LT_OQ>(r2, vcut);
            // The division first: it does not wait for the exponential, whose latency bounds this loop.
            let nonzero = _mm256_cmp_pd::<_CMP_GT_OQ>(r2, zero);
            let mut f = _mm256_and_pd(nonzero, _mm256_div_pd(sg, r2));
            if _mm256_movemask_pd(inside) != 0 {
                let a = _mm256_min_pd(_mm256_mul_pd(r2, vinv), vmax);
                let w = one_minus_exp_neg_avx2(a);
                f = _mm256_mul_pd(f, _mm256_blendv_pd(one, w, inside));
            }
            au = _mm256_sub_pd(au, _mm256_mul_pd(dy, f));
            av = _mm256_add_pd(av, _mm256_mul_pd(dx, f));
            j += LANES;
        }
    }
    let mut s = NearSums {
        u: [0.0; LANES],
        v: [0.0; LANES],
    };
    // SAFETY: LANES = 4 f64 each.
    unsafe {
        _mm256_storeu_pd(s.u.as_mut_ptr(), au);
        _mm256_storeu_pd(s.v.as_mut_ptr(), av);
    }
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
    let (mut cu, mut cv) = (0.0, 0.0);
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
                    let r2l = dxl * dxl + dyl * dyl;
                    if r2l > 0.0 {
                        let f = gs[j + l] * one_minus_exp_neg(r2l * inv_d2) / r2l;
                        cu -= dyl * f;
                        cv += dxl * f;
                    }
                }
            }
        }
        j += W;
    }
    let u = _mm512_reduce_add_pd(au);
    let v = _mm512_reduce_add_pd(av);
    let (tu, tv) = near_runs(x, y, xs, ys, gs, &[(n as u32, len as u32)], cut2, inv_d2).finish();
    (u + tu + cu, v + tv + cv)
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

const EXP_LOG2E: f64 = std::f64::consts::LOG2_E;
/// ln 2 in two parts: k * EXP_LN2_HI is exact for the k of [`one_minus_exp_neg`].
const EXP_LN2_HI: f64 = 0.693_147_180_369_123_8; // 0x3fe62e42fee00000
const EXP_LN2_LO: f64 = 1.908_214_929_270_587_7e-10; // 0x3dea39ef35793c76
/// Adding 1.5 * 2^52 rounds to an integer held in the low mantissa bits.
const EXP_MAGIC: f64 = 6_755_399_441_055_744.0;
/// (expm1(r) - r) / r^2 = sum of a_i r^i, a_i = 1 / (i + 2)! for i = 0..11 (the Taylor polynomial of expm1 to
/// degree 13).
const EXPM1_TAYLOR: [f64; 12] = [
    0.5,
    1.0 / 6.0,
    1.0 / 24.0,
    1.0 / 120.0,
    1.0 / 720.0,
    1.0 / 5_040.0,
    1.0 / 40_320.0,
    1.0 / 362_880.0,
    1.0 / 3_628_800.0,
    1.0 / 39_916_800.0,
    1.0 / 479_001_600.0,
    1.0 / 6_227_020_800.0,
];

/// 1 - exp(-x) = -expm1(-x) for x in [0, 40], to within two units in the last place, without a libm call so
/// that the near-field loop stays branch-free: x = -(k ln 2 + r) with |r| <= ln 2 / 2, expm1(r) by its Taylor
/// polynomial to degree 13 (truncation 1e-17 relative), and 1 - 2^k (1 + expm1(r)) = (1 - 2^k) - 2^k expm1(r).
#[inline(always)]
pub(crate) fn one_minus_exp_neg(x: f64) -> f64 {
    let t = -x;
    let kd = t * EXP_LOG2E + EXP_MAGIC;
    let k = kd - EXP_MAGIC;
    let r = (t - k * EXP_LN2_HI) - k * EXP_LN2_LO;
    let ki = (kd.to_bits() as i64).wrapping_sub(EXP_MAGIC.to_bits() as i64);
    let two_k = f64::from_bits(((ki + 1023) as u64) << 52);
    // Estrin's scheme: a tree of depth 4 instead of Horner's chain of 11, so that the lanes of successive
    // groups overlap in the pipeline (the near field is bound by this latency, not by the arithmetic).
    let a = &EXPM1_TAYLOR;
    let (r2, r4) = (r * r, (r * r) * (r * r));
    let r8 = r4 * r4;
    let p = [0, 2, 4, 6, 8, 10].map(|i| a[i] + a[i + 1] * r);
    let q = ((p[0] + p[1] * r2) + (p[2] + p[3] * r2) * r4) + (p[4] + p[5] * r2) * r8;
    let em = r + r2 * q;
    (1.0 - two_k) - two_k * em
}

/// [`one_minus_exp_neg`] in four AVX2 lanes, the same IEEE operations in the same order (no fused
/// multiply-add), so the same bits, for x in [0, 40].
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
fn one_minus_exp_neg_avx2(x: std::arch::x86_64::__m256d) -> std::arch::x86_64::__m256d {
    use std::arch::x86_64::*;
    #[target_feature(enable = "avx2")]
    #[inline]
    fn c(v: f64) -> __m256d {
        _mm256_set1_pd(v)
    }
    let t = _mm256_xor_pd(x, c(-0.0));
    let kd = _mm256_add_pd(_mm256_mul_pd(t, c(EXP_LOG2E)), c(EXP_MAGIC));
    let k = _mm256_sub_pd(kd, c(EXP_MAGIC));
    let r = _mm256_sub_pd(
        _mm256_sub_pd(t, _mm256_mul_pd(k, c(EXP_LN2_HI))),
        _mm256_mul_pd(k, c(EXP_LN2_LO)),
    );
    let ki = _mm256_sub_epi64(_mm256_castpd_si256(kd), _mm256_castpd_si256(c(EXP_MAGIC)));
    let two_k = _mm256_castsi256_pd(_mm256_slli_epi64::<52>(_mm256_add_epi64(ki, _mm256_set1_epi64x(1023))));
    // The scalar version's Estrin scheme, operation for operation.
    let a = &EXPM1_TAYLOR;
    let r2 = _mm256_mul_pd(r, r);
    let r4 = _mm256_mul_pd(r2, r2);
    let r8 = _mm256_mul_pd(r4, r4);
    let p = [0, 2, 4, 6, 8, 10].map(|i| _mm256_add_pd(c(a[i]), _mm256_mul_pd(c(a[i + 1]), r)));
    let lo = _mm256_add_pd(
        _mm256_add_pd(p[0], _mm256_mul_pd(p[1], r2)),
        _mm256_mul_pd(_mm256_add_pd(p[2], _mm256_mul_pd(p[3], r2)), r4),
    );
    let q = _mm256_add_pd(lo, _mm256_mul_pd(_mm256_add_pd(p[4], _mm256_mul_pd(p[5], r2)), r8));
    let em = _mm256_add_pd(r, _mm256_mul_pd(r2, q));
    let one = c(1.0);
    _mm256_sub_pd(_mm256_sub_pd(one, two_k), _mm256_mul_pd(two_k, em))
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

    /// The AVX2 lanes of the exponential give the scalar function's bits, over the whole range the lanes use
    /// (and its ends), so both near-field versions share the libm comparison above.
    #[test]
    #[cfg(target_arch = "x86_64")]
    fn one_minus_exp_neg_in_lanes_gives_the_scalar_bits() {
        if !avx2_available() {
            return;
        }
        use std::arch::x86_64::*;
        let mut xs: Vec<f64> = (0..=200_000)
            .map(|i| EXP_ARG_MAX * (i as f64 / 200_000.0).powi(2))
            .collect();
        xs.extend([1e-300, 1e-20, f64::EPSILON, 0.5 * std::f64::consts::LN_2, 38.0]);
        while !xs.len().is_multiple_of(LANES) {
            xs.push(0.0);
        }
        for c in xs.chunks_exact(LANES) {
            let mut got = [0.0; LANES];
            // SAFETY: AVX2 checked above; four f64 in and out.
            unsafe { _mm256_storeu_pd(got.as_mut_ptr(), one_minus_exp_neg_avx2(_mm256_loadu_pd(c.as_ptr()))) };
            for l in 0..LANES {
                assert_eq!(got[l].to_bits(), one_minus_exp_neg(c[l]).to_bits(), "x = {}", c[l]);
            }
        }
    }

    /// A deterministic uniform sample in [0, 1).
    fn uniform(n: usize, seed: u64) -> Vec<f64> {
        let mut s = seed;
        (0..n)
            .map(|_| {
                s = s
                    .wrapping_mul(6_364_136_223_846_793_005)
                    .wrapping_add(1_442_695_040_888_963_407);
                (s >> 11) as f64 / (1u64 << 53) as f64
            })
            .collect()
    }

    type SourceSet = (&'static str, Vec<f64>, Vec<f64>, Vec<f64>);

    /// Test sets for core radius 0.01 m: uniform random in a square of 20 core radii, a sheet with neighbours
    /// 0.1 core radii apart (the slow early wake) and the wake-like sample, with circulations of both signs.
    fn source_sets() -> Vec<SourceSet> {
        let n = 1203;
        let (a, b, c) = (uniform(n, 1), uniform(n, 2), uniform(n, 3));
        let random = (
            "random",
            a.iter().map(|a| 0.2 * a).collect(),
            b.iter().map(|b| 0.2 * b).collect(),
            c.iter().map(|c| 1e-3 * (c - 0.4)).collect(),
        );
        let sheet = (
            "sheet",
            (0..n).map(|i| i as f64 * 1e-3).collect(),
            (0..n).map(|i| 0.02 * (i as f64 * 5e-3).sin() + 1e-4 * a[i]).collect(),
            (0..n).map(|i| 1e-4 * (1.0 + (i as f64 * 0.01).cos())).collect(),
        );
        let w = crate::wake::sample::wake_like(n, 0.01);
        vec![random, sheet, ("wake-like", w.x, w.y, w.gamma)]
    }

    /// Runs covering parts of 0..n in a scrambled order, of lengths 0 to 40 (every remainder modulo LANES).
    fn some_runs(n: usize) -> Vec<(u32, u32)> {
        let mut runs = Vec::new();
        let (mut b, mut len) = (0usize, 0usize);
        while b + len <= n {
            runs.push((b as u32, (b + len) as u32));
            b += len + len % 3;
            len = (len * 7 + 5) % 41;
        }
        runs.reverse();
        runs.swap(1, 4);
        runs
    }

    /// The lanes against the kernel's formula (libm's expm1) summed pair by pair over the same runs, with the
    /// exact core inside the cutoff and the point vortex outside it, at the sources themselves and between
    /// them: the difference is round-off.
    #[test]
    fn lanes_match_the_pairwise_sum_on_random_and_sheet_like_sets() {
        let delta: f64 = 0.01;
        let inv_d2 = 1.0 / (delta * delta);
        for (name, xs, ys, gs) in source_sets() {
            let runs = some_runs(xs.len());
            for cut in [0.0, gaussian_cutoff(1e-6), GAUSSIAN_CUTOFF, POINT_VORTEX_BEYOND.sqrt()] {
                let cut2 = (cut * delta).powi(2);
                let (mut worst, mut scale) = (0.0f64, 0.0f64);
                for i in (0..xs.len()).step_by(7) {
                    let (x, y) = (xs[i] + (i % 2) as f64 * 0.3 * delta, ys[i]);
                    let (mut ur, mut vr, mut mag) = (0.0, 0.0, 0.0f64);
                    for &(b, e) in &runs {
                        for j in b as usize..e as usize {
                            let (dx, dy) = (x - xs[j], y - ys[j]);
                            let r2 = dx * dx + dy * dy;
                            if r2 == 0.0 {
                                continue;
                            }
                            let core = if r2 < cut2 { -(-r2 * inv_d2).exp_m1() } else { 1.0 };
                            let f = gs[j] * core / r2;
                            ur -= dy * f;
                            vr += dx * f;
                            mag += (dx.abs() + dy.abs()) * f.abs();
                        }
                    }
                    for avx2 in [false, avx2_available()] {
                        let (u, v) = near_sum_runs(x, y, &xs, &ys, &gs, &runs, cut2, inv_d2, avx2);
                        worst = worst.max((u - ur).abs().max((v - vr).abs()) / mag);
                    }
                    scale = scale.max(mag);
                }
                assert!(scale > 0.0);
                assert!(
                    worst < 1e-14,
                    "{name}, cutoff {cut} delta: error {worst:e} of the sum of magnitudes"
                );
            }
        }
    }

    #[test]
    #[cfg(target_arch = "x86_64")]
    fn avx2_lanes_give_the_portable_bits() {
        if !avx2_available() {
            return;
        }
        for (_, xs, ys, gs) in source_sets() {
            let runs = some_runs(xs.len());
            let all = [(0, xs.len() as u32)];
            for (i, cut) in [(5usize, 0.0), (1000, 1.0), (700, 4.29), (17, 6.2)] {
                let cut2 = (cut * 0.01f64).powi(2);
                for (x, y) in [(xs[i] + 1e-3, ys[i]), (xs[i], ys[i]), (0.0, 0.0)] {
                    for r in [&runs[..], &all[..]] {
                        let a = near_runs(x, y, &xs, &ys, &gs, r, cut2, 1e4);
                        // SAFETY: AVX2 checked above; the runs lie inside the slices.
                        let b = unsafe { near_runs_avx2(x, y, &xs, &ys, &gs, r, cut2, 1e4) };
                        let bits = |s: &NearSums| (s.u.map(f64::to_bits), s.v.map(f64::to_bits));
                        assert_eq!(bits(&a), bits(&b));
                    }
                }
            }
        }
    }
}
