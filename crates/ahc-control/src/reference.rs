//! What a loop is asked to follow, and how it may shape it: prediction and feedforward.
//!
//! Only the outer loop gets a reference with derivatives (the heave estimate's rate and
//! acceleration); the middle and inner loops get [`Reference::at`] and shape nothing.
//!
//! **Prediction** over a horizon `H` (`predict_s`) is the Taylor extrapolation of the heave
//! estimate, `r(t+H) ≈ r + ṙ H + r̈ H²/2`, `ṙ(t+H) ≈ ṙ + r̈ H`. It is the time update of the
//! feeder's Kalman filter (a Wiener-process-acceleration model, Bar-Shalom, Li & Kirubarajan,
//! *Estimation with Applications to Tracking and Navigation*, 2001, §6.3.3) carried `H` further,
//! so a predicted heave is what that filter would estimate at `t + H` with no new telegram. Its
//! error for a wave of angular frequency ω is of order (ωH)³/6 of the wave's amplitude: 0.06 % at
//! H = 0.2 s, ω = 0.8 rad/s. That covers the loop's own lag (the reason to predict: the outer
//! loop, the two loops inside it and the drum take about 0.1-0.2 s to follow a change of
//! reference). A horizon of the order of a wave period needs a wave model instead (an AR model
//! fitted online, or Küchler et al.'s oscillator bank, IFAC 2011); this one is meant for
//! `H` ≲ 0.3 s and is validated to 1 s at most.
//!
//! **Feedforward** gives the loop the reference's own rate (and acceleration) instead of only
//! the error's: for ADRC the law of eq. 19 is fed the predicted reference and its rate directly
//! (by weight `ff`, instead of the tracking differentiator's lagging copy) and eq. 20 adds the
//! reference acceleration (`u = (u0 + ff·r̈ − z3)/b0`: the loop's model `y'' = f + b0 u` asks for
//! `y'' = r̈`); for PID the rate times `kff` is added to the output.

/// A loop's reference: value [y], rate [y]/s, acceleration [y]/s².
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Reference {
    pub r: f64,
    pub r_dot: f64,
    pub r_ddot: f64,
}

impl Reference {
    /// A reference known only by its value.
    #[inline]
    pub fn at(r: f64) -> Self {
        Self {
            r,
            r_dot: 0.0,
            r_ddot: 0.0,
        }
    }

    /// The reference `h_s` later, by the Taylor extrapolation of the module docs.
    #[inline]
    pub fn predicted(&self, h_s: f64) -> Self {
        Self {
            r: self.r + h_s * (self.r_dot + 0.5 * h_s * self.r_ddot),
            r_dot: self.r_dot + h_s * self.r_ddot,
            r_ddot: self.r_ddot,
        }
    }
}

/// Longest prediction horizon accepted, s (module docs: the extrapolation is for short horizons).
pub const MAX_PREDICT_S: f64 = 1.0;

/// How a loop shapes its reference. `Shaping::NONE` is the plain loop.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Shaping {
    /// Prediction horizon, s, in [0, 1].
    pub predict_s: f64,
    /// Feedforward: for ADRC the weight in [0, 1] of the direct reference path; for PID the gain on
    /// the reference rate, [u]/([y]/s).
    pub ff: f64,
}

impl Shaping {
    pub const NONE: Self = Self {
        predict_s: 0.0,
        ff: 0.0,
    };

    pub fn is_none(&self) -> bool {
        self.predict_s == 0.0 && self.ff == 0.0
    }
}
