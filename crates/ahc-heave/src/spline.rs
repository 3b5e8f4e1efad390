//! Natural cubic spline through (t, y) samples, with first and second derivatives: C² continuous,
//! so the heave acceleration derived from a 1 Hz recording is continuous too.

use crate::Motion;

#[derive(Debug, Clone, PartialEq)]
pub struct CubicSpline {
    t: Vec<f64>,
    y: Vec<f64>,
    /// Second derivatives at the knots.
    m: Vec<f64>,
}

impl CubicSpline {
    /// `t` strictly increasing, at least two points (checked by the caller that loads the data).
    pub fn new(t: Vec<f64>, y: Vec<f64>) -> Self {
        let n = t.len();
        let mut m = vec![0.0; n];
        if n >= 3 {
            // Tridiagonal system for the interior second derivatives (Thomas algorithm).
            let mut c_prime = vec![0.0; n];
            let mut d_prime = vec![0.0; n];
            for i in 1..n - 1 {
                let h0 = t[i] - t[i - 1];
                let h1 = t[i + 1] - t[i];
                let a = h0;
                let b = 2.0 * (h0 + h1);
                let c = h1;
                let d = 6.0 * ((y[i + 1] - y[i]) / h1 - (y[i] - y[i - 1]) / h0);
                let denom = b - a * c_prime[i - 1];
                c_prime[i] = c / denom;
                d_prime[i] = (d - a * d_prime[i - 1]) / denom;
            }
            for i in (1..n - 1).rev() {
                m[i] = d_prime[i] - c_prime[i] * m[i + 1];
            }
        }
        Self { t, y, m }
    }

    pub fn start(&self) -> f64 {
        self.t[0]
    }

    pub fn end(&self) -> f64 {
        self.t[self.t.len() - 1]
    }

    /// Value and derivatives at `t` (clamped to the knot range). `cursor` is the segment index of the
    /// previous call; for increasing `t` the search is O(1).
    #[inline]
    pub fn eval(&self, t: f64, cursor: &mut usize) -> Motion {
        let n = self.t.len();
        let t = t.clamp(self.t[0], self.t[n - 1]);
        let mut i = (*cursor).min(n - 2);
        if t < self.t[i] {
            i = self
                .t
                .partition_point(|&x| x <= t)
                .saturating_sub(1)
                .min(n - 2);
        }
        while i + 2 < n && t > self.t[i + 1] {
            i += 1;
        }
        *cursor = i;
        let h = self.t[i + 1] - self.t[i];
        let a = (self.t[i + 1] - t) / h;
        let b = (t - self.t[i]) / h;
        let (m0, m1, y0, y1) = (self.m[i], self.m[i + 1], self.y[i], self.y[i + 1]);
        Motion {
            pos_m: a * y0 + b * y1 + ((a * a * a - a) * m0 + (b * b * b - b) * m1) * h * h / 6.0,
            vel_m_s: (y1 - y0) / h - (3.0 * a * a - 1.0) / 6.0 * h * m0
                + (3.0 * b * b - 1.0) / 6.0 * h * m1,
            acc_m_s2: a * m0 + b * m1,
        }
    }
}
