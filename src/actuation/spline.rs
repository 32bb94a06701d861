//! Curvature of the natural cubic spline through the body nodes.

/// Curvature (1/m) at each node of the parametric natural cubic spline (x(s), y(s)) through the nodes,
/// parametrised by the cumulative chord length s from the head. Natural end conditions make the curvature
/// zero at both ends, in agreement with the free-end conditions (the paper's Eq. 5 and §2).
///
/// Sign: kappa = d(theta)/ds with the tangent pointing from head to tail, positive counter-clockwise.
/// Allocation-free: the work buffers are held by the struct and sized once.
#[derive(Debug, Clone)]
pub struct SplineCurvature {
    h: Vec<f64>,
    d2x: Vec<f64>,
    d2y: Vec<f64>,
    c_prime: Vec<f64>,
    rhs_x: Vec<f64>,
    rhs_y: Vec<f64>,
}

impl SplineCurvature {
    /// Buffers for a spline through `nodes` points (at least 2).
    pub fn new(nodes: usize) -> Self {
        let n = nodes.max(2);
        SplineCurvature {
            h: vec![0.0; n - 1],
            d2x: vec![0.0; n],
            d2y: vec![0.0; n],
            c_prime: vec![0.0; n],
            rhs_x: vec![0.0; n],
            rhs_y: vec![0.0; n],
        }
    }

    /// Writes the nodal curvature of the spline through (x, y) into `kappa`.
    pub fn curvature(&mut self, x: &[f64], y: &[f64], kappa: &mut [f64]) {
        let n = x.len();
        debug_assert!(y.len() == n && kappa.len() == n && self.d2x.len() == n);
        for i in 0..n - 1 {
            self.h[i] = (x[i + 1] - x[i]).hypot(y[i + 1] - y[i]);
        }
        self.second_derivatives(x, y);
        let h = &self.h;
        for i in 0..n {
            // First derivative at node i from the spline on the segment to its right (left for the last node).
            let (dx, dy) = if i + 1 < n {
                let hi = h[i];
                (
                    (x[i + 1] - x[i]) / hi - hi * (2.0 * self.d2x[i] + self.d2x[i + 1]) / 6.0,
                    (y[i + 1] - y[i]) / hi - hi * (2.0 * self.d2y[i] + self.d2y[i + 1]) / 6.0,
                )
            } else {
                let hi = h[i - 1];
                (
                    (x[i] - x[i - 1]) / hi + hi * (self.d2x[i - 1] + 2.0 * self.d2x[i]) / 6.0,
                    (y[i] - y[i - 1]) / hi + hi * (self.d2y[i - 1] + 2.0 * self.d2y[i]) / 6.0,
                )
            };
            let speed2 = dx * dx + dy * dy;
            kappa[i] = (dx * self.d2y[i] - dy * self.d2x[i]) / (speed2 * speed2.sqrt());
        }
    }

    /// Natural-spline second derivatives of x(s) and y(s) at the nodes (Thomas algorithm, both at once).
    fn second_derivatives(&mut self, x: &[f64], y: &[f64]) {
        let n = x.len();
        let h = &self.h;
        self.d2x[0] = 0.0;
        self.d2y[0] = 0.0;
        self.d2x[n - 1] = 0.0;
        self.d2y[n - 1] = 0.0;
        if n < 3 {
            return;
        }
        // Interior equations i = 1..n-2: h[i-1] M[i-1] + 2 (h[i-1] + h[i]) M[i] + h[i] M[i+1] = 6 (slope diff).
        self.c_prime[0] = 0.0;
        self.rhs_x[0] = 0.0;
        self.rhs_y[0] = 0.0;
        for i in 1..n - 1 {
            let a = h[i - 1];
            let b = 2.0 * (h[i - 1] + h[i]);
            let c = h[i];
            let fx = 6.0 * ((x[i + 1] - x[i]) / h[i] - (x[i] - x[i - 1]) / h[i - 1]);
            let fy = 6.0 * ((y[i + 1] - y[i]) / h[i] - (y[i] - y[i - 1]) / h[i - 1]);
            let denom = b - a * self.c_prime[i - 1];
            self.c_prime[i] = c / denom;
            self.rhs_x[i] = (fx - a * self.rhs_x[i - 1]) / denom;
            self.rhs_y[i] = (fy - a * self.rhs_y[i - 1]) / denom;
        }
        for i in (1..n - 1).rev() {
            let next_x = if i + 1 < n - 1 { self.d2x[i + 1] } else { 0.0 };
            let next_y = if i + 1 < n - 1 { self.d2y[i + 1] } else { 0.0 };
            self.d2x[i] = self.rhs_x[i] - self.c_prime[i] * next_x;
            self.d2y[i] = self.rhs_y[i] - self.c_prime[i] * next_y;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Nodes on an arc of radius R traversed counter-clockwise: interior curvature tends to 1/R as the nodes
    /// are refined; the end values are zero by construction.
    fn arc_error(nodes: usize, radius: f64, span: f64) -> f64 {
        let x: Vec<f64> = (0..nodes)
            .map(|i| radius * (span * i as f64 / (nodes - 1) as f64).sin())
            .collect();
        let y: Vec<f64> = (0..nodes)
            .map(|i| radius * (1.0 - (span * i as f64 / (nodes - 1) as f64).cos()))
            .collect();
        let mut k = vec![0.0; nodes];
        SplineCurvature::new(nodes).curvature(&x, &y, &mut k);
        assert_eq!(k[0], 0.0);
        assert_eq!(k[nodes - 1], 0.0);
        // The natural end condition disturbs the ends; measure at the middle node.
        (k[nodes / 2] - 1.0 / radius).abs() * radius
    }

    #[test]
    fn arc_curvature_converges() {
        let e1 = arc_error(21, 2.0, 1.0);
        let e2 = arc_error(41, 2.0, 1.0);
        let e3 = arc_error(81, 2.0, 1.0);
        assert!(e1 < 1e-2, "{e1}");
        // The end-condition error decays geometrically away from the ends, so refinement helps fast.
        assert!(e2 < e1 / 3.0 && e3 < e2 / 3.0, "{e1} {e2} {e3}");
    }

    #[test]
    fn sign_follows_counter_clockwise_turning() {
        // A clockwise arc (turning right when walking head to tail) has negative curvature.
        let n = 21;
        let x: Vec<f64> = (0..n).map(|i| (i as f64 / 20.0).sin()).collect();
        let y: Vec<f64> = (0..n).map(|i| -(1.0 - (i as f64 / 20.0).cos())).collect();
        let mut k = vec![0.0; n];
        SplineCurvature::new(n).curvature(&x, &y, &mut k);
        assert!(k[10] < -0.9 && k[10] > -1.1, "{}", k[10]);
    }
}
