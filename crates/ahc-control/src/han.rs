//! Han's nonlinear functions: `sign`, `fsg` (eq. 14), `fal` (eqs. 16-17) and `fhan` (eq. 13).

/// Sign with `sign(0) = 0`, as the ADRC literature means it. Rust's `f64::signum(0.0)` is 1.0, which
/// would make `fsg` and `fal` wrong at exactly zero. NaN maps to 0.
#[inline]
pub fn sign(x: f64) -> f64 {
    if x > 0.0 {
        1.0
    } else if x < 0.0 {
        -1.0
    } else {
        0.0
    }
}

/// Eq. 14: `fsg(x, d) = (sign(x + d) - sign(x - d)) / 2`: 1 inside `|x| < d`, 1/2 on the edge, 0 outside.
#[inline]
pub fn fsg(x: f64, d: f64) -> f64 {
    (sign(x + d) - sign(x - d)) / 2.0
}

/// Eqs. 16-17: `fal(e, α, δ)`: linear with slope `δ^(α-1)` inside `|e| < δ`, `|e|^α sign(e)` outside.
/// Continuous at `|e| = δ` for any `α`; requires `δ > 0`.
#[inline]
pub fn fal(e: f64, alpha: f64, delta: f64) -> f64 {
    let s = fsg(e, delta);
    blend(
        e / delta.powf(1.0 - alpha),
        e.abs().powf(alpha) * sign(e),
        s,
    )
}

/// `a w + b (1 - w)` for the weights `w ∈ {0, 1/2, 1}` that `fsg` returns, without evaluating the
/// term whose weight is zero: eqs. 13 and 17 multiply by `fsg`, and `inf * 0` would be NaN for huge
/// arguments.
#[inline]
fn blend(a: f64, b: f64, w: f64) -> f64 {
    if w == 1.0 {
        a
    } else if w == 0.0 {
        b
    } else {
        w * a + (1.0 - w) * b
    }
}

/// Eq. 13: Han's discrete time-optimal synthesis function `fhan(x1, x2, r, h)`: the acceleration
/// (bounded by `r`) that brings the double integrator `(x1, x2)` to the origin fastest with step `h`.
/// Requires `r > 0`, `h > 0`.
#[inline]
pub fn fhan(x1: f64, x2: f64, r: f64, h: f64) -> f64 {
    let d = r * h * h;
    let a0 = h * x2;
    let y = x1 + a0;
    let a1 = (d * (d + 8.0 * y.abs())).sqrt();
    let a2 = a0 + sign(y) * (a1 - d) / 2.0;
    let a = blend(a0 + y, a2, fsg(y, d));
    blend(-r * (a / d), -r * sign(a), fsg(a, d))
}

/// `fal(·, α, δ)` with its constants precomputed, for the real-time path: the slope `δ^(α-1)` of
/// the linear zone, and `|e|^α` through `sqrt` for the exponents 1/2 and 1/4 of eq. 15 instead of
/// `powf`. Gives the same values as [`fal`] (to rounding; tested).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Fal {
    delta: f64,
    slope: f64,
    pow: Pow,
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Pow {
    Half,
    Quarter,
    Other(f64),
}

impl Fal {
    pub fn new(alpha: f64, delta: f64) -> Self {
        let pow = if alpha == 0.5 {
            Pow::Half
        } else if alpha == 0.25 {
            Pow::Quarter
        } else {
            Pow::Other(alpha)
        };
        Self {
            delta,
            slope: delta.powf(alpha - 1.0),
            pow,
        }
    }

    #[inline]
    pub fn eval(&self, e: f64) -> f64 {
        let s = fsg(e, self.delta);
        let a = e.abs();
        let outer = match self.pow {
            Pow::Half => a.sqrt(),
            Pow::Quarter => a.sqrt().sqrt(),
            Pow::Other(alpha) => a.powf(alpha),
        };
        blend(e * self.slope, outer * sign(e), s)
    }
}
