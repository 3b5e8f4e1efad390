//! The constant-tension law (issue 30): the load landed on the seabed, the winch holds the rope
//! at a set tension while the ship heaves above it. Not a cascade of the bank: the controller
//! task swaps to it at touchdown and back at lift-off (`ahc_task::landing`), priming each from
//! where the other left the winch.
//!
//! A landed load does not move, so the rope's length from the sheave changes with the heave:
//! `T = k (s − L)` with `s` following the ship. A position loop would hold `T` only as well as
//! it follows the heave, and at 100 m (k = EA/L = 1e5 N/m) a 10 mm error of the heave estimate
//! is 1 kN. So this law controls the drum's *torque*, not its position: the unit's torque
//! `p_s D` is set to carry the tension (with the drum's own inertia and friction fed forward),
//! and the drum turns with the rope by itself; a slow loop on the measured tension corrects what
//! the model misses. The heave estimate enters only through the feedforward of the drum's
//! inertia and friction (0.1-0.2 kN at the rope in the shipped sea), so its error costs a few
//! newtons, not kilonewtons. A passive compensator's gas spring does the same with a soft
//! spring; here the spring's stiffness is zero and its force the set-point.
//!
//! Signs as in the crate: winch speed and piston positive hauling in, the reference's rate
//! positive up (the payout the ship's rise asks for). At the motor shaft (`r_r` = R/i, m/rad;
//! `g_τ` = p_s D_max / x_gmax, N·m per m of piston):
//!
//! * (T1) The drum follows the rope: `ω_f = −ṙ / r_r`, `ω̇_f = −r̈ / r_r` for the reference's
//!   rate `ṙ` (m/s) and acceleration `r̈`.
//! * (T2) The piston whose torque carries `T*` with the drum moving so (eq. 7 solved for D,
//!   eq. 6 for the piston): `x_f = (r_r T* + B ω_f + J ω̇_f) / g_τ`.
//! * (T3) The tension loop, a PI on `e = T* − T` (N) in the same units:
//!   `x_T = r_r (k_p e + ∫ k_i e dt) / g_τ`, the integral held while the piston set-point is
//!   at the stroke (anti-windup).
//! * (T4) Damping of the drum on the rope: with the load fixed the drum's inertia seen at the
//!   rope, `J / r_r²` (232 kg for Table 2), rings on the rope at `√(k r_r² / J)` (21 rad/s at
//!   100 m, 66 rad/s at 10 m) with little damping of its own; a force `c_a` per m/s of the
//!   rope's speed against the drum's reference: `x_d = r_r² c_a (ω_f − ω) / g_τ`.
//! * (T5) The piston loop: `i = K_x (x* − x)`, `x* = clamp(x_f + x_T + x_d, ±x_gmax)`, with
//!   `K_x = ω_x A_g / K_v` (eq. 3 with the chamber pressure quasi-static: the piston's speed is
//!   `K_v i / A_g`), clamped at ±I_max. The leakage current that holds the piston against its
//!   spring (5 µA at the static piston) is left to the tension loop's integral.

use crate::{ControlInputs, ControlOutputs};

/// The law's configuration: the winch's constants it is written on and its gains.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TensionConfig {
    /// R / i, m of rope per rad of motor shaft.
    pub rope_ratio_m: f64,
    /// g_τ, N·m of the unit's torque per m of piston.
    pub torque_per_m: f64,
    /// The drum's inertia at the motor shaft J_er, kg·m², and its viscous loss B_er, N·m·s/rad.
    pub inertia_kg_m2: f64,
    pub viscous_nm_s: f64,
    /// The tension loop's proportional gain k_p (N/N) and integral gain k_i, 1/s (T3).
    pub kp: f64,
    pub ki_per_s: f64,
    /// The drum's damping on the rope c_a, N·s/m (T4).
    pub damping_n_s_per_m: f64,
    /// The piston loop's bandwidth ω_x, rad/s, and its gain K_x, A/m (T5).
    pub piston_loop_rad_s: f64,
    pub piston_gain_a_per_m: f64,
    /// The piston's stroke x_gmax, m, and the valve's rated current I_max, A.
    pub stroke_m: f64,
    pub valve_max_a: f64,
    /// The control period, s.
    pub h: f64,
}

/// The law's state (`Copy`, the task's).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct TensionState {
    /// ∫ k_i e dt, N (T3).
    pub integral_n: f64,
    /// The outputs applied last.
    pub last: ControlOutputs,
}

impl TensionConfig {
    /// (T1) The drum speed the rope asks for, rad/s, and its acceleration, rad/s².
    #[inline]
    fn follow(&self, inp: &ControlInputs) -> (f64, f64) {
        (
            -inp.heave_rate_m_s / self.rope_ratio_m,
            -inp.heave_acc_m_s2 / self.rope_ratio_m,
        )
    }

    /// (T2) + (T4): the piston set-point without the tension loop's part, m.
    #[inline]
    fn feedforward_m(&self, set_n: f64, inp: &ControlInputs) -> f64 {
        let (w, dw) = self.follow(inp);
        let rr = self.rope_ratio_m;
        let torque = rr * set_n + self.viscous_nm_s * w + self.inertia_kg_m2 * dw;
        let damping = rr * rr * self.damping_n_s_per_m * (w - inp.winch_speed_rad_s);
        (torque + damping) / self.torque_per_m
    }

    /// One tick (T1-T5) holding the tension at `set_n` N. Deadline: a few flops, inside the
    /// 1 ms period; allocates nothing.
    #[inline]
    pub fn process(
        &self,
        st: &mut TensionState,
        inp: &ControlInputs,
        set_n: f64,
    ) -> ControlOutputs {
        let e = set_n - inp.tension_n;
        let to_m = self.rope_ratio_m / self.torque_per_m;
        let free = self.feedforward_m(set_n, inp) + to_m * (self.kp * e + st.integral_n);
        let piston_ref_m = free.clamp(-self.stroke_m, self.stroke_m);
        // Anti-windup: the integral moves only while the set-point is inside the stroke, or
        // its move brings it back.
        let step = self.ki_per_s * e * self.h;
        if piston_ref_m == free || step * free.signum() < 0.0 {
            st.integral_n += step;
        }
        let valve_a = (self.piston_gain_a_per_m * (piston_ref_m - inp.piston_m))
            .clamp(-self.valve_max_a, self.valve_max_a);
        st.last = ControlOutputs {
            valve_a,
            winch_speed_ref_rad_s: self.follow(inp).0,
            piston_ref_m,
        };
        st.last
    }

    /// Starts the law where another left the winch: its piston set-point is `applied`'s, so the
    /// first tick commands what the outgoing law did (the tension loop's integral takes up the
    /// difference to the feedforward).
    pub fn prime(
        &self,
        st: &mut TensionState,
        inp: &ControlInputs,
        set_n: f64,
        applied: &ControlOutputs,
    ) {
        let e = set_n - inp.tension_n;
        let to_m = self.rope_ratio_m / self.torque_per_m;
        let x = applied.piston_ref_m.clamp(-self.stroke_m, self.stroke_m);
        *st = TensionState {
            integral_n: (x - self.feedforward_m(set_n, inp)) / to_m - self.kp * e,
            last: *applied,
        };
    }
}
