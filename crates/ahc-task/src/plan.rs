//! The set-point buffer: with each command the task publishes the valve currents it would itself
//! publish at the next [`PLAN_TICKS`] ticks if no sample came in the meantime (the same bridging
//! as [`ControllerTask::tick`]: the heave and the plant samples extrapolated, the envelope's
//! bounds, and the ramp to neutral once the ride-through is up). A drive with cyclic synchronous
//! set-points plays such a buffer when its master is late; plant-process, standing in for the
//! drive, plays it through a stall of rt-controller and holds its last entry after it.
//!
//! The buffer carries the loops' set-points for those ticks too ([`Plan`]): the drive has no use
//! for them, but a tick the controller missed is recorded with them (the trace's set-points are
//! what the law computed for the tick, as the task itself catches up on it: [`ControllerTask::tick`]),
//! not with the last command's held, which drew a step of the set-point after every stall of the
//! controller where its law had none (issue 27: 0.10 rad/s after a 4-tick stall where the law
//! moved 0.024 rad/s a tick).
//!
//! Cost: [`PLAN_TICKS`] more runs of the controller on a copy of its state per tick: the task's
//! tick takes 1.80 µs p50 with its plan against 0.16 µs without (`ahc bench`, the two rows of
//! one run on this project's VM), far inside the 300 µs between the controller's phase and the
//! plant's. In real time, and in `ahc sim` and lockstep with faults (where the drive may play it);
//! without faults every command reaches the drive and nothing is planned.

use crate::inputs::bridged;
use crate::{Command, ControllerTask, PLAN_TICKS, ramp_to_neutral};
use ahc_control::ControlOutputs;

/// The set-point buffer published with a command of tick `seq`: entry `j` is what the task would
/// command at tick `seq + 1 + j` if no sample came meanwhile.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Plan {
    /// Servo-valve current, A (what the drive plays).
    pub valve_a: [f64; PLAN_TICKS],
    /// The middle loop's winch-speed set-point, rad/s, and the inner loop's piston set-point, m
    /// (for the record).
    pub winch_speed_ref_rad_s: [f64; PLAN_TICKS],
    pub piston_ref_m: [f64; PLAN_TICKS],
}

impl Plan {
    /// Every entry command `c`'s own (a run without faults: the buffer is never played).
    pub fn held(c: &Command) -> Self {
        Self {
            valve_a: [c.valve_a; PLAN_TICKS],
            winch_speed_ref_rad_s: [c.winch_speed_ref_rad_s; PLAN_TICKS],
            piston_ref_m: [c.piston_ref_m; PLAN_TICKS],
        }
    }

    /// What the command `c` this plan came with says for tick `k` (≥ `c.seq`): its own outputs,
    /// an entry, or past the end the last entry ([`ahc_types::plan_entry`]).
    pub fn outputs_at(&self, c: &Command, k: u64) -> ControlOutputs {
        match ahc_types::plan_entry(c.seq, k) {
            None => ControlOutputs {
                valve_a: c.valve_a,
                winch_speed_ref_rad_s: c.winch_speed_ref_rad_s,
                piston_ref_m: c.piston_ref_m,
            },
            Some(j) => ControlOutputs {
                valve_a: self.valve_a[j],
                winch_speed_ref_rad_s: self.winch_speed_ref_rad_s[j],
                piston_ref_m: self.piston_ref_m[j],
            },
        }
    }
}

/// The states a bridged tick advances (on copies in the plan): the bank's active law's and the
/// constant-tension law's; the task's mode says which one runs ([`crate::landing`]).
#[derive(Debug, Clone, Copy)]
pub(crate) struct Laws<S> {
    pub bank: S,
    pub tension: ahc_control::TensionState,
}

// The buffer's length, `ahc_types::PLAN_TICKS` (16): measured on this VM, the controller's
// stalls are mostly under 10 ms (`summary.json`'s `stall_lengths`); 16 covers them and stays
// under the default ride-through (20), after which the drive ramps to neutral on its own anyway.

impl<C: ahc_control::Law> ControllerTask<C> {
    /// One tick `k` of the active controller (state `state`) with no sample this tick: the last heave
    /// `h` and plant `p` samples carried to `k`, the reference as [`ControllerTask::tick`]
    /// makes it, the valve inside the winch's bounds and the envelope after `last_a`. The
    /// outputs (the set-points as the law gave them); `None` if one is not finite. (The plan
    /// runs it on a copy of the state; a task that missed ticks runs it on its own,
    /// [`ControllerTask::tick`].)
    #[inline]
    pub(crate) fn bridged_step(
        &self,
        states: &mut Laws<C::State>,
        k: u64,
        h: &crate::HeaveIn,
        p: &crate::PlantIn,
        last_a: f64,
        op: &crate::operate::Payout,
    ) -> Option<ControlOutputs> {
        let p = self.bridged_plant(p, k);
        let (mut inputs, _) = self.reference(k, &bridged(h, k), &p, op);
        if let Some(e) = self.engage {
            let _ = e.apply(k, &mut inputs);
        }
        let out = match self.landed() {
            None => self.bank[self.active].process(&mut states.bank, &inputs),
            Some((law, set_n)) => law.process(&mut states.tension, &inputs, set_n),
        };
        let finite = out.valve_a.is_finite()
            && out.winch_speed_ref_rad_s.is_finite()
            && out.piston_ref_m.is_finite();
        finite.then(|| {
            let (v, _) = self.cfg.winch.bound(out.valve_a, &p);
            let out = ControlOutputs { valve_a: v, ..out };
            self.cfg.envelope.apply(out, last_a).0
        })
    }

    /// Copies of the laws' states.
    pub(crate) fn laws(&self) -> Laws<C::State> {
        Laws {
            bank: self.state,
            tension: self.landing.law,
        }
    }

    /// What [`ControllerTask::tick`] would return at ticks `c.seq + 1 ..= c.seq + PLAN_TICKS`
    /// if every input were [`crate::Input::Missing`] meanwhile, `c` being the command it has just
    /// returned. Exact, except when a scheduled or requested change falls in the window (not
    /// foreseen), or when the task is in its safe state with fresh enough samples (it would
    /// resume; the plan keeps ramping to neutral). Where the law does not run (the safe state,
    /// no inputs yet, a non-finite output) the set-points are held at the last ones.
    pub fn plan(&self, c: &Command) -> Plan {
        let mut states = self.laws();
        let mut out = ControlOutputs {
            valve_a: self.last_valve_a,
            winch_speed_ref_rad_s: c.winch_speed_ref_rad_s,
            piston_ref_m: c.piston_ref_m,
        };
        let mut safe = self.safety.is_safe();
        // (In the safe state: since when the brake is asked for, as its command says.)
        let mut brake_from = self.safety.brake_from().or(safe.then_some(c.seq));
        let limit = self.cfg.safe_after_ticks();
        let slew = self.cfg.envelope.valve_slew_a;
        let controller = &self.bank[self.active];
        let mut plan = Plan::held(c);
        let mut op = self.payout;
        for j in 0..PLAN_TICKS {
            let k = c.seq + 1 + j as u64;
            self.cfg.operating.step(&mut op);
            let age = |seq: Option<u64>| seq.map_or(k + 1, |s| k.saturating_sub(s));
            safe |= age(self.last_heave.map(|h| h.seq)) >= limit
                || age(self.last_plant.map(|p| p.seq)) >= limit;
            // The safe state's as the task commands it (`safe_command`): the valve ramped to
            // neutral (the drive holds it to the bounds), the set-points on the last sample.
            let neutral = |out: ControlOutputs, from: u64| {
                let (speed, piston) = self.safe_set_points(k, from);
                ControlOutputs {
                    valve_a: ramp_to_neutral(out.valve_a, slew),
                    winch_speed_ref_rad_s: speed,
                    piston_ref_m: piston,
                }
            };
            out = match (safe, self.last_heave, self.last_plant) {
                (false, Some(h), Some(p)) => {
                    match self.bridged_step(&mut states, k, &h, &p, out.valve_a, &op) {
                        Some(o) => o,
                        None => {
                            safe = true;
                            neutral(out, *brake_from.get_or_insert(k))
                        }
                    }
                }
                (false, _, _) => {
                    let held = controller.last_output(&states.bank);
                    self.cfg.envelope.apply(held, out.valve_a).0
                }
                (true, _, _) => neutral(out, *brake_from.get_or_insert(k)),
            };
            plan.valve_a[j] = out.valve_a;
            plan.winch_speed_ref_rad_s[j] = out.winch_speed_ref_rad_s;
            plan.piston_ref_m[j] = out.piston_ref_m;
        }
        plan
    }
}
