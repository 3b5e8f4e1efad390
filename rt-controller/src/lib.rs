//! The controller's tick: read the freshest heave and plant samples, check them, run the controller,
//! publish the valve command and a telemetry sample. Allocation-free, lock-free, no I/O (tested with
//! a counting allocator).
//!
//! Deadline: the whole tick must finish well inside the 300 µs between the controller's phase
//! (200 µs) and the plant's (500 µs); the controller's compute alone is ≈ 0.1 µs (see `sim_speed`).
//!
//! Safety: while an input is missing or stale for `stale_ticks` ticks (a non-finite sample counts as
//! missing) the controller commands the safe state: valve neutral (0 A) and a brake request. When
//! fresh samples return it resumes, primed from the current measurements so that it starts from
//! where the winch is. A non-finite value never reaches the valve.

use ahc_control::{ControlInputs, Controller, ControllerState, OperatingPoint};
use ahc_ipc::{Pub, Sub, latest, send};
use ahc_msg::{HeaveSample, PlantSample, Telemetry, ValveCommand};
use ahc_node::{LOCKSTEP_TIMEOUT_NS, WaitEnd, wait_seq};
use ahc_rt::{StopFlag, now_ns};

pub struct ControllerNode {
    pub controller: Controller,
    state: ControllerState,
    heave: Sub<HeaveSample>,
    plant: Sub<PlantSample>,
    cmd: Pub<ValveCommand>,
    tel: Pub<Telemetry>,
    last_heave: Option<HeaveSample>,
    last_plant: Option<PlantSample>,
    stale_ticks: u64,
    rt_flags: u32,
    /// Safe state now (valve neutral, brake requested); counters reported in telemetry.
    pub safe_state: bool,
    /// First tick of the first safe state, and how many ticks were spent in it.
    pub safe_since: Option<u64>,
    pub safe_ticks: u64,
    pub rejected_nonfinite: u64,
    pub stale_inputs: u64,
}

/// Timing of one tick as the loop saw it.
#[derive(Debug, Clone, Copy, Default)]
pub struct TickTiming {
    pub wake_ns: u64,
    pub lateness_ns: u64,
    pub period_ns: u64,
    pub overruns: u64,
}

impl ControllerNode {
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        controller: Controller,
        start: &OperatingPoint,
        heave: Sub<HeaveSample>,
        plant: Sub<PlantSample>,
        cmd: Pub<ValveCommand>,
        tel: Pub<Telemetry>,
        stale_ticks: u32,
        rt_flags: u32,
    ) -> Self {
        let mut state = ControllerState::default();
        controller.prime(&mut state, start);
        Self {
            controller,
            state,
            heave,
            plant,
            cmd,
            tel,
            last_heave: None,
            last_plant: None,
            stale_ticks: u64::from(stale_ticks),
            rt_flags,
            safe_state: false,
            safe_since: None,
            safe_ticks: 0,
            rejected_nonfinite: 0,
            stale_inputs: 0,
        }
    }

    /// Realtime: one tick `k` at its wake-up; inputs are the freshest samples.
    #[inline]
    pub fn tick_realtime(&mut self, k: u64, t: TickTiming) {
        if let Some(h) = latest(&self.heave) {
            if h.is_finite() {
                self.last_heave = Some(h);
            } else {
                self.rejected_nonfinite += 1;
            }
        }
        if let Some(p) = latest(&self.plant) {
            if p.is_finite() {
                self.last_plant = Some(p);
            } else {
                self.rejected_nonfinite += 1;
            }
        }
        // Age in ticks of the newest good sample; a sample never received counts from the start.
        let age = |s: Option<u64>| s.map_or(k + 1, |seq| k.saturating_sub(seq));
        let (ha, pa) = (
            age(self.last_heave.map(|h| h.seq)),
            age(self.last_plant.map(|p| p.seq)),
        );
        if ha >= self.stale_ticks || pa >= self.stale_ticks {
            self.stale_inputs += 1;
            self.enter_safe_state(k);
            self.compute_and_publish(k, None, None, t);
        } else if let (Some(h), Some(p)) = (self.last_heave, self.last_plant) {
            if h.seq != k || p.seq != k {
                self.stale_inputs += 1;
            }
            if self.safe_state {
                self.resume(&h, &p);
            }
            self.compute_and_publish(k, Some(h), Some(p), t);
        } else {
            // Nothing received yet, but not for long: hold the output (the primed equilibrium).
            self.stale_inputs += 1;
            self.hold(k, t);
        }
    }

    /// Publishes the controller's current output again, without running it.
    fn hold(&mut self, k: u64, t: TickTiming) {
        let out = self.controller.last_output(&self.state);
        let now = now_ns();
        let cmd = ValveCommand {
            seq: k,
            t_ns: now,
            valve_a: out.valve_a,
            winch_speed_ref_rad_s: out.winch_speed_ref_rad_s,
            piston_ref_m: out.piston_ref_m,
            input_t_ns: 0,
            brake_request: u32::from(self.safe_state),
            _pad: 0,
        };
        send(&self.cmd, cmd);
        self.telemetry(k, now, t, None, None, &cmd);
    }

    /// Lockstep: waits for heave(k) and plant(k), then runs the tick. A peer that is gone or
    /// stopped ends the wait: the safe state is published and the error returned.
    pub fn tick_lockstep(&mut self, k: u64, stop: &StopFlag) -> Result<(), WaitEnd> {
        let h = wait_seq(&self.heave, k, stop, LOCKSTEP_TIMEOUT_NS);
        let p = wait_seq(&self.plant, k, stop, LOCKSTEP_TIMEOUT_NS);
        let (h, p) = match (h, p) {
            (Ok(h), Ok(p)) => (h, p),
            (Err(e), _) | (_, Err(e)) => {
                self.enter_safe_state(k);
                self.compute_and_publish(k, None, None, TickTiming::default());
                return Err(e);
            }
        };
        let (h, p) = (h.is_finite().then_some(h), p.is_finite().then_some(p));
        match (h, p) {
            (Some(h), Some(p)) if self.safe_state => self.resume(&h, &p),
            (Some(_), Some(_)) => {}
            _ => {
                self.rejected_nonfinite += 1;
                self.enter_safe_state(k);
            }
        }
        self.compute_and_publish(k, h, p, TickTiming::default());
        Ok(())
    }

    /// Leaves the safe state: primes the controller at the measured operating point, continuing from
    /// the neutral valve and the winch's current speed and piston position.
    fn resume(&mut self, h: &HeaveSample, p: &PlantSample) {
        let op = OperatingPoint {
            inputs: ControlInputs {
                heave_m: h.heave_m,
                payout_m: p.payout_m,
                winch_speed_rad_s: p.winch_speed_rad_s,
                piston_m: p.piston_m,
            },
            rates: ControlInputs {
                heave_m: h.heave_rate_m_s,
                ..Default::default()
            },
            outputs: ahc_control::ControlOutputs {
                valve_a: 0.0,
                winch_speed_ref_rad_s: p.winch_speed_rad_s,
                piston_ref_m: p.piston_m,
            },
        };
        self.controller.prime(&mut self.state, &op);
        self.safe_state = false;
    }

    fn enter_safe_state(&mut self, k: u64) {
        self.safe_state = true;
        self.safe_since.get_or_insert(k);
    }

    #[inline]
    fn compute_and_publish(
        &mut self,
        k: u64,
        h: Option<HeaveSample>,
        p: Option<PlantSample>,
        t: TickTiming,
    ) {
        let now = if t.wake_ns == 0 { now_ns() } else { t.wake_ns };
        if self.safe_state {
            self.safe_ticks += 1;
        }
        let mut cmd = ValveCommand {
            seq: k,
            brake_request: 1,
            ..Default::default()
        };
        if let (false, Some(h), Some(p)) = (self.safe_state, h, p) {
            let inputs = ControlInputs {
                heave_m: h.heave_m,
                payout_m: p.payout_m,
                winch_speed_rad_s: p.winch_speed_rad_s,
                piston_m: p.piston_m,
            };
            let out = self.controller.process(&mut self.state, &inputs);
            if out.valve_a.is_finite() {
                cmd = ValveCommand {
                    seq: k,
                    t_ns: 0,
                    valve_a: out.valve_a,
                    winch_speed_ref_rad_s: out.winch_speed_ref_rad_s,
                    piston_ref_m: out.piston_ref_m,
                    input_t_ns: h.t_ns.max(p.t_ns),
                    brake_request: 0,
                    _pad: 0,
                };
            } else {
                self.rejected_nonfinite += 1;
                self.enter_safe_state(k);
            }
        }
        let sent = now_ns();
        cmd.t_ns = sent;
        send(&self.cmd, cmd);
        self.telemetry(k, now, t, h, p, &cmd);
    }

    #[inline]
    fn telemetry(
        &self,
        k: u64,
        woke: u64,
        t: TickTiming,
        h: Option<HeaveSample>,
        p: Option<PlantSample>,
        cmd: &ValveCommand,
    ) {
        send(
            &self.tel,
            Telemetry {
                seq: k,
                t_ns: cmd.t_ns,
                wake_lateness_ns: t.lateness_ns,
                period_ns: t.period_ns,
                compute_ns: cmd.t_ns.saturating_sub(woke),
                heave_age_ns: h.map_or(0, |h| woke.saturating_sub(h.t_ns)),
                plant_age_ns: p.map_or(0, |p| woke.saturating_sub(p.t_ns)),
                overruns: t.overruns,
                rejected_nonfinite: self.rejected_nonfinite,
                stale_inputs: self.stale_inputs,
                winch_speed_ref_rad_s: cmd.winch_speed_ref_rad_s,
                piston_ref_m: cmd.piston_ref_m,
                active_controller: 0,
                safe_state: u32::from(self.safe_state),
                rt_flags: self.rt_flags,
                _pad: 0,
            },
        );
    }
}
