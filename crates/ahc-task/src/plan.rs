//! The set-point buffer: with each command the task publishes the valve currents it would itself
//! publish at the next [`PLAN_TICKS`] ticks if no sample came in the meantime (the same bridging
//! as [`ControllerTask::tick`]: the heave and the plant samples extrapolated, the envelope's
//! bounds, and the ramp to neutral once the ride-through is up). A drive with cyclic synchronous
//! set-points plays such a buffer when its master is late; plant-process, standing in for the
//! drive, plays it through a stall of rt-controller and holds its last entry after it.
//!
//! Cost: [`PLAN_TICKS`] more runs of the controller on a copy of its state per tick: the task's
//! tick takes 1.80 µs p50 with its plan against 0.16 µs without (`ahc bench`, the two rows of
//! one run on this project's VM), far inside the 300 µs between the controller's phase and the
//! plant's. In real time only: `ahc sim` and lockstep never miss a command and do not plan.

use crate::inputs::{bridged, windowed};
use crate::{ControllerTask, PLAN_TICKS, control_inputs, ramp_to_neutral};
use ahc_control::ControlOutputs;

// The buffer's length, `ahc_types::PLAN_TICKS` (16): measured on this VM, the controller's
// stalls are mostly under 10 ms (`summary.json`'s `stall_lengths`); 16 covers them and stays
// under the default ride-through (20), after which the drive ramps to neutral on its own anyway.

impl<C: ahc_control::Law> ControllerTask<C> {
    /// One tick `k` of `controller` (state `state`) with no sample this tick: the last heave
    /// `h` and plant `p` samples carried to `k`, the reference as [`ControllerTask::tick`]
    /// makes it, the output inside the winch's bounds and the envelope after `last_a`. The
    /// valve current, A; `None` if the law's output is not finite. (The plan runs it on a copy
    /// of the state; a task that missed ticks runs it on its own, [`ControllerTask::tick`].)
    #[inline]
    pub(crate) fn bridged_step(
        &self,
        controller: &C,
        state: &mut C::State,
        k: u64,
        h: &crate::HeaveIn,
        p: &crate::PlantIn,
        last_a: f64,
    ) -> Option<f64> {
        let p = self.bridged_plant(p, k);
        let mut inputs = control_inputs(&bridged(h, k), &p);
        if let Some(e) = self.engage {
            let _ = e.apply(k, &mut inputs);
        }
        let _ = windowed(&mut inputs, self.cfg.window_m);
        let out = controller.process(state, &inputs);
        let finite = out.valve_a.is_finite()
            && out.winch_speed_ref_rad_s.is_finite()
            && out.piston_ref_m.is_finite();
        finite.then(|| {
            let (v, _) = self.cfg.winch.bound(out.valve_a, &p);
            let out = ControlOutputs { valve_a: v, ..out };
            self.cfg.envelope.apply(out, last_a).0.valve_a
        })
    }

    /// The valve currents, A, that [`ControllerTask::tick`] would return at ticks
    /// `k + 1 ..= k + PLAN_TICKS` if every input were [`crate::Input::Missing`] meanwhile (called
    /// after the tick `k`). Exact, except when a scheduled or requested change falls in the window
    /// (not foreseen), or when the task is in its safe state with fresh enough samples (it would
    /// resume; the plan keeps ramping to neutral).
    pub fn plan(&self, k: u64) -> [f64; PLAN_TICKS] {
        let mut state = self.state;
        let mut valve = self.last_valve_a;
        let mut safe = self.safety.is_safe();
        let limit = self.cfg.safe_after_ticks();
        let slew = self.cfg.envelope.valve_slew_a;
        let controller = &self.bank[self.active];
        let mut plan = [0.0; PLAN_TICKS];
        for (j, slot) in plan.iter_mut().enumerate() {
            let k = k + 1 + j as u64;
            let age = |seq: Option<u64>| seq.map_or(k + 1, |s| k.saturating_sub(s));
            safe |= age(self.last_heave.map(|h| h.seq)) >= limit
                || age(self.last_plant.map(|p| p.seq)) >= limit;
            valve = match (safe, self.last_heave, self.last_plant) {
                (false, Some(h), Some(p)) => {
                    match self.bridged_step(controller, &mut state, k, &h, &p, valve) {
                        Some(v) => v,
                        None => {
                            safe = true;
                            ramp_to_neutral(valve, slew)
                        }
                    }
                }
                (false, _, _) => {
                    let out = controller.last_output(&state);
                    self.cfg.envelope.apply(out, valve).0.valve_a
                }
                (true, _, _) => ramp_to_neutral(valve, slew),
            };
            *slot = valve;
        }
        plan
    }
}
