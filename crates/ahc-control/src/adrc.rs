//! One loop of Han's ADRC: tracking differentiator (eq. 12), third-order extended state observer
//! (eq. 15), nonlinear state error feedback (eq. 19) and disturbance compensation (eq. 20).

use crate::han::{Fal, fhan};
use crate::{ADRC, Loop, ParamError, Reference, Shaping, check_params};

/// Which of the two forms of eq. 20 closes the loop.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Compensation {
    /// Han's form `u = (u0 - z3) / b0`: `u0` is a desired acceleration of the loop's output.
    Han,
    /// The form printed in the paper, `u = u0 - z3 / b0`: `u0` is already in output units.
    Printed,
}

/// Parameters of one ADRC loop. Units: the loop's output `y` in its own unit [y] (m, rad/s, ...), the
/// control `u` in [u]; the loop models `y'' = f + b0 u`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AdrcConfig {
    /// Integration step h of TD and ESO, s (the control period).
    pub h: f64,
    /// TD speed factor r, [y]/s² (eq. 12).
    pub td_r: f64,
    /// TD filtering factor h0, s (eq. 12; h0 >= h reduces overshoot).
    pub td_h0: f64,
    /// ESO gains β01 [1/s], β02, β03 (eq. 15). With `fal` they act on `fal(e)`, not on `e`.
    pub beta01: f64,
    pub beta02: f64,
    pub beta03: f64,
    /// `fal` exponents of the second and third ESO equations (0.5 and 0.25 in eq. 15).
    pub alpha1: f64,
    pub alpha2: f64,
    /// `fal` linear zone δ, [y] (eqs. 16-17).
    pub delta: f64,
    /// Control gain estimate b0, [y]/(s²·[u]).
    pub b0: f64,
    /// NLSEF speed factor r, [y]/s² (eq. 19).
    pub nlsef_r: f64,
    /// NLSEF precision factor h1, s (eq. 19).
    pub h1: f64,
    /// NLSEF damping factor c (eq. 19).
    pub c: f64,
    /// Symmetric output limit: u is saturated to ±limit, [u].
    pub limit: f64,
    /// Form of eq. 20.
    pub compensation: Compensation,
    /// Prediction and feedforward of the reference (outer loop only; `Shaping::NONE` elsewhere).
    pub shaping: Shaping,
}

/// Gao's bandwidth parameterisation (eq. 18): β01 = 3ω, β02 = 3ω², β03 = ω³, for an observer whose
/// error feedback is linear. When the ESO uses `fal` (eq. 15), its slope inside the linear zone is
/// `δ^(α-1)`; `fal_corrected` divides β02 and β03 by that slope so that the linearised observer has
/// its poles at -ω (a triple pole) as eq. 18 intends. Returns (β01, β02, β03).
pub fn bandwidth_gains(
    omega: f64,
    delta: f64,
    alpha1: f64,
    alpha2: f64,
    fal_corrected: bool,
) -> (f64, f64, f64) {
    let (s1, s2) = if fal_corrected {
        (delta.powf(alpha1 - 1.0), delta.powf(alpha2 - 1.0))
    } else {
        (1.0, 1.0)
    };
    (
        3.0 * omega,
        3.0 * omega * omega / s1,
        omega * omega * omega / s2,
    )
}

impl AdrcConfig {
    /// Domain checks of every field ([`crate::ADRC`]), naming the first offending one.
    pub fn check_domain(&self) -> Result<(), ParamError> {
        check_params(&ADRC, self)
    }

    /// Spectral radius of the linearised discrete observer error dynamics.
    ///
    /// Inside the `fal` linear zone, eq. 15 with forward Euler is `z(k+1) = A z(k) + ...` with the
    /// estimation error `ε = z - x` obeying `ε(k+1) = A ε(k)`, where
    /// `A = I + h [[-β01, 1, 0], [-β02 δ^(α1-1), 0, 1], [-β03 δ^(α2-1), 0, 0]]`.
    /// Outside the zone `fal` has a smaller slope, so this is the worst case for the high-gain
    /// instability of the explicit step. The observer diverges when the radius is >= 1.
    pub fn eso_spectral_radius(&self) -> f64 {
        let l1 = self.beta01;
        let l2 = self.beta02 * self.delta.powf(self.alpha1 - 1.0);
        let l3 = self.beta03 * self.delta.powf(self.alpha2 - 1.0);
        let h = self.h;
        let a = nalgebra::Matrix3::new(1.0 - h * l1, h, 0.0, -h * l2, 1.0, h, -h * l3, 0.0, 1.0);
        a.complex_eigenvalues()
            .iter()
            .map(|e| e.norm())
            .fold(0.0, f64::max)
    }
}

/// A validated ADRC loop (domain checked; the ESO stability is checked by the cascade's policy).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Adrc {
    cfg: AdrcConfig,
    fal1: Fal,
    fal2: Fal,
}

/// State of one ADRC loop.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct AdrcState {
    /// TD: tracked reference r1 [y] and its rate r2 [y]/s.
    pub r1: f64,
    pub r2: f64,
    /// ESO: estimates of y, y' and the total disturbance f.
    pub z1: f64,
    pub z2: f64,
    pub z3: f64,
    /// The output last applied (after saturation), which the ESO sees on the next tick.
    pub u: f64,
    /// The shaped (predicted) reference of this tick, for the feedforward path.
    pub rf: Reference,
}

impl Adrc {
    pub fn new(cfg: AdrcConfig) -> Result<Self, ParamError> {
        cfg.check_domain()?;
        Ok(Self {
            cfg,
            fal1: Fal::new(cfg.alpha1, cfg.delta),
            fal2: Fal::new(cfg.alpha2, cfg.delta),
        })
    }

    pub fn config(&self) -> &AdrcConfig {
        &self.cfg
    }

    /// Control law before saturation from the current TD and ESO states: eqs. 19-20, with the
    /// feedforward of `reference.rs` by weight `w = shaping.ff` (w = 0: the paper's law).
    #[inline]
    fn law(&self, st: &AdrcState) -> (f64, f64) {
        let c = &self.cfg;
        let w = c.shaping.ff;
        let (r1, r2) = if w == 0.0 {
            (st.r1, st.r2)
        } else {
            (
                st.r1 + w * (st.rf.r - st.r1),
                st.r2 + w * (st.rf.r_dot - st.r2),
            )
        };
        let e1 = r1 - st.z1;
        let e2 = r2 - st.z2;
        let u0 = -fhan(e1, c.c * e2, c.nlsef_r, c.h1) + w * st.rf.r_ddot;
        let u = match c.compensation {
            Compensation::Han => (u0 - st.z3) / c.b0,
            Compensation::Printed => u0 - st.z3 / c.b0,
        };
        (u0, u)
    }
}

impl Loop for Adrc {
    type State = AdrcState;

    #[inline]
    fn process(&self, st: &mut AdrcState, r: Reference, y: f64) -> f64 {
        let c = &self.cfg;
        let h = c.h;
        st.rf = r.predicted(c.shaping.predict_s);
        let r = st.rf.r;
        // Eq. 12: tracking differentiator.
        let fh = fhan(st.r1 - r, st.r2, c.td_r, c.td_h0);
        st.r1 += h * st.r2;
        st.r2 += h * fh;
        // Eq. 15: ESO, fed the output applied on the previous tick.
        let e = st.z1 - y;
        let fe = self.fal1.eval(e);
        let fe1 = self.fal2.eval(e);
        let (z1, z2, z3) = (st.z1, st.z2, st.z3);
        st.z1 = z1 + h * (z2 - c.beta01 * e);
        st.z2 = z2 + h * (z3 - c.beta02 * fe + c.b0 * st.u);
        st.z3 = z3 + h * (-c.beta03 * fe1);
        // Eqs. 19-20 and saturation.
        let (_, u) = self.law(st);
        st.u = u.clamp(-c.limit, c.limit);
        st.u
    }

    fn prime(&self, st: &mut AdrcState, p: &Prime) {
        // The TD of eq. 12 assumes a reference at rest: primed at (r, r_dot) it would brake r2 at its
        // full rate r on the first tick (measured: a 0.6 rad/s jump of the outer output, 3.6 % of
        // I_max at the valve after the two inner loops). Solving eq. 13 for fhan = 0 with x2 = v gives
        // the lag at which a TD tracking a reference moving at v is undisturbed:
        // x1 = -(v|v| / (2 r_TD) + 1.5 h0 v). Prime it there.
        let c = &self.cfg;
        st.rf = Reference {
            r: p.r,
            r_dot: p.r_dot,
            r_ddot: p.r_ddot,
        }
        .predicted(c.shaping.predict_s);
        let v = st.rf.r_dot;
        st.r1 = st.rf.r - (v * v.abs() / (2.0 * c.td_r) + 1.5 * c.td_h0 * v);
        st.r2 = v;
        st.z1 = p.y;
        st.z2 = p.y_dot;
        st.z3 = 0.0;
        st.u = p.u.clamp(-self.cfg.limit, self.cfg.limit);
        // Choose z3 so that eq. 20 gives back u: the loop starts from the output it replaces.
        let (u0, _) = self.law(st);
        st.z3 = match self.cfg.compensation {
            Compensation::Han => u0 - self.cfg.b0 * st.u,
            Compensation::Printed => self.cfg.b0 * (u0 - st.u),
        };
    }

    fn output(&self, st: &AdrcState) -> f64 {
        st.u
    }
}

/// What a loop is started from: its reference, its measurement, their rates and the output to hold.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Prime {
    pub r: f64,
    pub r_dot: f64,
    pub r_ddot: f64,
    pub y: f64,
    pub y_dot: f64,
    pub u: f64,
}
