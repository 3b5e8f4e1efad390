//! PID loop with a filtered derivative on the measurement and conditional-integration anti-windup.

use crate::adrc::Prime;
use crate::{Loop, PID, ParamError, Reference, Shaping, check_params};

/// PID parameters. `e = r - y`; `u = kp e + ki ∫e dt - kd (filtered dy/dt)`, saturated to ±limit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PidConfig {
    /// Control period, s.
    pub h: f64,
    /// Proportional gain, [u]/[y].
    pub kp: f64,
    /// Integral gain, [u]/([y]·s).
    pub ki: f64,
    /// Derivative gain, [u]·s/[y] (on the measurement, so a reference step gives no kick).
    pub kd: f64,
    /// First-order filter time constant of the derivative, s.
    pub tf: f64,
    /// Symmetric output limit, [u].
    pub limit: f64,
    /// Prediction, and feedforward `kff` of the reference rate, [u]/([y]/s) (outer loop only).
    pub shaping: Shaping,
}

/// Time constant with which a loop without integral action (`ki = 0`) lets go of the bias that a
/// bumpless start gave it (see [`Loop::prime`]), s. Without it the bias would stay for ever.
pub const TRANSFER_BIAS_BLEED_S: f64 = 0.5;

/// Largest feedforward gain accepted, [u]/([y]/s) (the outer loop's 1/rope ratio is ≈ 200 rad/m).
pub const MAX_KFF: f64 = 1e4;

/// A validated PID loop.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pid {
    cfg: PidConfig,
}

/// State of one PID loop.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PidState {
    /// Integrator, [u].
    pub integral: f64,
    /// Filtered derivative term, [u].
    pub derivative: f64,
    /// Previous measurement, [y].
    pub y_prev: f64,
    /// Last output applied, [u].
    pub u: f64,
}

impl Pid {
    /// A loop of `cfg`, every field within its domain ([`crate::PID`]).
    pub fn new(cfg: PidConfig) -> Result<Self, ParamError> {
        check_params(&PID, &cfg)?;
        Ok(Self { cfg })
    }

    pub fn config(&self) -> &PidConfig {
        &self.cfg
    }
}

impl Loop for Pid {
    type State = PidState;

    #[inline]
    fn process(&self, st: &mut PidState, r: Reference, y: f64) -> f64 {
        let c = &self.cfg;
        let rf = r.predicted(c.shaping.predict_s);
        let e = rf.r - y;
        // Backward-Euler filtered derivative of -y.
        let a = c.tf / (c.tf + c.h);
        st.derivative = a * st.derivative - c.kd / (c.tf + c.h) * (y - st.y_prev);
        st.y_prev = y;
        let unsat = c.kp * e + st.integral + st.derivative + c.shaping.ff * rf.r_dot;
        let u = unsat.clamp(-c.limit, c.limit);
        // Anti-windup: integrate only while the output is not pushed further into saturation.
        let winding = (unsat > c.limit && e > 0.0) || (unsat < -c.limit && e < 0.0);
        if c.ki == 0.0 {
            // No integral action: what a bumpless start put here is a transfer bias, bled off.
            st.integral -= st.integral * (c.h / TRANSFER_BIAS_BLEED_S);
        } else if !winding {
            st.integral += c.ki * c.h * e;
        }
        st.u = u;
        u
    }

    fn prime(&self, st: &mut PidState, p: &Prime) {
        let c = &self.cfg;
        st.u = p.u.clamp(-c.limit, c.limit);
        st.y_prev = p.y;
        st.derivative = -c.kd * p.y_dot;
        // Back-calculate the integrator so that the first output equals the output being replaced.
        let rf = Reference {
            r: p.r,
            r_dot: p.r_dot,
            r_ddot: p.r_ddot,
        }
        .predicted(c.shaping.predict_s);
        st.integral = st.u - c.kp * (rf.r - p.y) - st.derivative - c.shaping.ff * rf.r_dot;
    }

    fn output(&self, st: &PidState) -> f64 {
        st.u
    }
}
