//! The three loops of a controller, outermost first, and the signals they read and write.

use crate::{LOOP_NAMES, Loop, Prime, Reference};

/// Three loops of one kind, outermost first.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Cascade<L> {
    pub outer: L,
    pub middle: L,
    pub inner: L,
}

impl<L> Cascade<L> {
    pub fn as_array(&self) -> [&L; 3] {
        [&self.outer, &self.middle, &self.inner]
    }

    /// The same function applied to each loop.
    pub fn map<M>(&self, mut f: impl FnMut(&L) -> M) -> Cascade<M> {
        Cascade {
            outer: f(&self.outer),
            middle: f(&self.middle),
            inner: f(&self.inner),
        }
    }

    /// Loop `i` of [`LOOP_NAMES`] (0 outer, 1 middle, 2 inner).
    pub fn loop_mut(&mut self, i: usize) -> &mut L {
        match i {
            0 => &mut self.outer,
            1 => &mut self.middle,
            _ => &mut self.inner,
        }
    }

    /// Applies a fallible conversion to each loop, tagging an error with the loop's name.
    pub fn try_map<M, E>(
        &self,
        mut f: impl FnMut(&L) -> Result<M, E>,
    ) -> Result<Cascade<M>, (&'static str, E)> {
        Ok(Cascade {
            outer: f(&self.outer).map_err(|e| (LOOP_NAMES[0], e))?,
            middle: f(&self.middle).map_err(|e| (LOOP_NAMES[1], e))?,
            inner: f(&self.inner).map_err(|e| (LOOP_NAMES[2], e))?,
        })
    }
}

/// What every controller reads each tick. SI units, signs as in the crate docs.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ControlInputs {
    /// Ship heave as the controller knows it (the heave estimate), m, positive up.
    pub heave_m: f64,
    /// Its rate, m/s, and acceleration, m/s² (used by an outer loop that predicts or feeds forward).
    pub heave_rate_m_s: f64,
    pub heave_acc_m_s2: f64,
    /// Load payout below its initial ship-relative position, m, positive paying out.
    pub payout_m: f64,
    /// Winch (motor shaft) speed, rad/s, positive hauling in.
    pub winch_speed_rad_s: f64,
    /// Control piston position, m.
    pub piston_m: f64,
    /// Rope tension at the sheave, N (the constant-tension law's measurement; the position
    /// laws do not read it).
    pub tension_n: f64,
}

/// What every controller writes each tick.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ControlOutputs {
    /// Servo-valve current command, A.
    pub valve_a: f64,
    /// Winch speed set-point from the outer loop, rad/s, positive hauling in.
    pub winch_speed_ref_rad_s: f64,
    /// Piston set-point from the middle loop, m.
    pub piston_ref_m: f64,
}

/// The rates of [`ControlInputs`] at an operating point: what each loop's TD and ESO are primed
/// with.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct InputRates {
    /// The heave reference's rate, m/s, and acceleration, m/s².
    pub heave_m_s: f64,
    pub heave_m_s2: f64,
    /// Payout rate, m/s, positive paying out.
    pub payout_m_s: f64,
    /// Winch acceleration, rad/s², positive hauling in.
    pub winch_rad_s2: f64,
    /// Control piston velocity, m/s.
    pub piston_m_s: f64,
}

/// The operating point a controller is started (or restarted) at: the inputs, their rates, and the
/// outputs of each loop to continue from.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct OperatingPoint {
    pub inputs: ControlInputs,
    pub rates: InputRates,
    pub outputs: ControlOutputs,
}

impl<L: Loop> Cascade<L> {
    /// One tick of the cascade, outer to inner.
    #[inline]
    pub fn process(&self, st: &mut Cascade<L::State>, inp: &ControlInputs) -> ControlOutputs {
        let heave = Reference {
            r: inp.heave_m,
            r_dot: inp.heave_rate_m_s,
            r_ddot: inp.heave_acc_m_s2,
        };
        let payout_speed = self.outer.process(&mut st.outer, heave, inp.payout_m);
        let winch_speed_ref_rad_s = -payout_speed;
        let piston_ref_m = self.middle.process(
            &mut st.middle,
            Reference::at(winch_speed_ref_rad_s),
            inp.winch_speed_rad_s,
        );
        let valve_a = self
            .inner
            .process(&mut st.inner, Reference::at(piston_ref_m), inp.piston_m);
        ControlOutputs {
            valve_a,
            winch_speed_ref_rad_s,
            piston_ref_m,
        }
    }

    /// Primes every loop at the operating point.
    pub fn prime(&self, st: &mut Cascade<L::State>, op: &OperatingPoint) {
        let (i, r, o) = (&op.inputs, &op.rates, &op.outputs);
        self.outer.prime(
            &mut st.outer,
            &Prime {
                r: i.heave_m,
                r_dot: r.heave_m_s,
                r_ddot: r.heave_m_s2,
                y: i.payout_m,
                y_dot: r.payout_m_s,
                u: -o.winch_speed_ref_rad_s,
            },
        );
        // The inner loops are taken to be tracking: each reference moves at its measurement's rate
        // (a primed TD rate of 0 would make the fast inner TDs jump on the first tick).
        self.middle.prime(
            &mut st.middle,
            &Prime {
                r: o.winch_speed_ref_rad_s,
                r_dot: r.winch_rad_s2,
                r_ddot: 0.0,
                y: i.winch_speed_rad_s,
                y_dot: r.winch_rad_s2,
                u: o.piston_ref_m,
            },
        );
        self.inner.prime(
            &mut st.inner,
            &Prime {
                r: o.piston_ref_m,
                r_dot: r.piston_m_s,
                r_ddot: 0.0,
                y: i.piston_m,
                y_dot: r.piston_m_s,
                u: o.valve_a,
            },
        );
    }
}
