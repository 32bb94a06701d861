//! The reference direct sum: every source on every target, O(N M), exact up to round-off.

use super::near_field::{POINT_VORTEX_BEYOND, avx2_available, avx512_available, near_sum};
use super::{Kernel, Particles, WakeVelocity};
use crate::config::KernelKind;
use rayon::prelude::*;

/// Direct summation over all sources; targets are split across threads in fixed-size chunks, so the result
/// does not depend on the thread count.
#[derive(Debug, Clone)]
pub struct DirectSum {
    kernel: Kernel,
    sources: Particles,
    avx2: bool,
    avx512: bool,
}

/// Targets per parallel task: large enough that scheduling costs nothing next to the sums.
const CHUNK: usize = 256;

impl DirectSum {
    /// A direct sum with the given kernel.
    pub fn new(kernel: Kernel) -> Self {
        DirectSum {
            kernel,
            sources: Particles::default(),
            avx2: avx2_available(),
            avx512: avx512_available(),
        }
    }

    /// The kernel in use.
    pub fn kernel(&self) -> Kernel {
        self.kernel
    }

    fn add_serial(&self, x: &[f64], y: &[f64], u: &mut [f64], v: &mut [f64]) {
        let s = &self.sources;
        let k = self.kernel;
        if k.kind == KernelKind::Gaussian {
            let d2 = k.core_radius * k.core_radius;
            let (cut2, inv_d2) = (POINT_VORTEX_BEYOND * d2, 1.0 / d2);
            for i in 0..x.len() {
                let (ui, vi) = self.gaussian_sum(x[i], y[i], cut2, inv_d2);
                u[i] += ui * (0.5 / std::f64::consts::PI);
                v[i] += vi * (0.5 / std::f64::consts::PI);
            }
            return;
        }
        for i in 0..x.len() {
            let (xi, yi) = (x[i], y[i]);
            let (mut ui, mut vi) = (0.0, 0.0);
            for ((&xs, &ys), &g) in s.x.iter().zip(&s.y).zip(&s.gamma) {
                let dx = xi - xs;
                let dy = yi - ys;
                let f = g * k.factor(dx * dx + dy * dy);
                ui -= dy * f;
                vi += dx * f;
            }
            u[i] += ui * (0.5 / std::f64::consts::PI);
            v[i] += vi * (0.5 / std::f64::consts::PI);
        }
    }

    /// (sum of -dy f, sum of dx f) over the sources at one target, f = gamma g(r) / r^2 (Gaussian).
    #[inline]
    fn gaussian_sum(&self, x: f64, y: f64, cut2: f64, inv_d2: f64) -> (f64, f64) {
        let s = &self.sources;
        #[cfg(target_arch = "x86_64")]
        if self.avx512 {
            // SAFETY: AVX-512F support was checked at construction.
            return unsafe { super::near_field::near_lanes_avx512(x, y, &s.x, &s.y, &s.gamma, cut2, inv_d2) };
        }
        near_sum(x, y, &s.x, &s.y, &s.gamma, cut2, inv_d2, self.avx2)
    }
}

impl WakeVelocity for DirectSum {
    fn prepare(&mut self, sources: &Particles) {
        // Field by field: the derived `Particles::clone_from` reallocates, Vec's reuses its storage. Room for
        // the sources' whole capacity (the wake's, in the panel method) at once, so a growing wake does not
        // reallocate step after step.
        let want = sources.x.capacity();
        for v in [&mut self.sources.x, &mut self.sources.y, &mut self.sources.gamma] {
            if v.capacity() < want {
                v.reserve_exact(want - v.len());
            }
        }
        self.sources.x.clone_from(&sources.x);
        self.sources.y.clone_from(&sources.y);
        self.sources.gamma.clone_from(&sources.gamma);
    }

    fn add_velocity(&self, x: &[f64], y: &[f64], u: &mut [f64], v: &mut [f64]) {
        assert!(x.len() == y.len() && u.len() == x.len() && v.len() == x.len());
        if x.len() * self.sources.len() < 1 << 16 {
            self.add_serial(x, y, u, v);
            return;
        }
        x.par_chunks(CHUNK)
            .zip(y.par_chunks(CHUNK))
            .zip(u.par_chunks_mut(CHUNK).zip(v.par_chunks_mut(CHUNK)))
            .for_each(|((x, y), (u, v))| self.add_serial(x, y, u, v));
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::KernelKind;

    #[test]
    fn far_field_is_a_point_vortex() {
        // A unit vortex at the origin; at r = 1 >> delta the speed is 1 / (2 pi) tangentially.
        let kernel = Kernel::new(KernelKind::Gaussian, 0.01);
        let mut sum = DirectSum::new(kernel);
        let mut p = Particles::default();
        p.push(0.0, 0.0, 1.0);
        sum.prepare(&p);
        let (mut u, mut v) = (vec![0.0], vec![0.0]);
        sum.add_velocity(&[1.0], &[0.0], &mut u, &mut v);
        assert!(u[0].abs() < 1e-15);
        assert!((v[0] - 0.5 / std::f64::consts::PI).abs() < 1e-15);
    }

    /// The vector lanes (point vortices beyond [`POINT_VORTEX_BEYOND`], AVX-512 reciprocals where available) against the
    /// kernel's own formula summed pair by pair, on a wake-like set with many close pairs, at the particles
    /// themselves and at points between them.
    #[test]
    fn lanes_agree_with_the_pairwise_formula() {
        let delta = 0.01;
        let kernel = Kernel::new(KernelKind::Gaussian, delta);
        let p = crate::wake::sample::wake_like(3001, delta);
        let mut sum = DirectSum::new(kernel);
        sum.prepare(&p);
        let x: Vec<f64> =
            p.x.iter()
                .enumerate()
                .map(|(i, &x)| x + (i % 3) as f64 * 0.7 * delta)
                .collect();
        let (mut u, mut v) = (vec![0.0; x.len()], vec![0.0; x.len()]);
        sum.add_velocity(&x, &p.y, &mut u, &mut v);
        let (mut worst, mut scale) = (0.0f64, 0.0f64);
        for i in 0..x.len() {
            let (mut ur, mut vr) = (0.0, 0.0);
            for j in 0..p.len() {
                let (a, b) = kernel.velocity(x[i], p.y[i], p.x[j], p.y[j], p.gamma[j]);
                ur += a;
                vr += b;
            }
            worst = worst.max((ur - u[i]).abs().max((vr - v[i]).abs()));
            scale = scale.max(ur.hypot(vr));
        }
        assert!(worst < 1e-13 * scale, "{worst:e} against speeds up to {scale:e}");
    }

    #[test]
    fn self_induction_is_zero_and_finite() {
        for kind in [KernelKind::Gaussian, KernelKind::Algebraic] {
            let k = Kernel::new(kind, 0.1);
            let (u, v) = k.velocity(0.3, 0.4, 0.3, 0.4, 2.0);
            assert_eq!((u, v), (0.0, 0.0));
        }
    }
}
