//! rt-controller's tick: the transport shell around [`ahc_task::ControllerTask`]. It reads the
//! freshest heave and plant samples from iceoryx2, admits them (values plausible, time stamp fresh
//! in real time; a heave the feeder marks invalid is not handed in), runs the task, and publishes
//! the valve command and a telemetry sample. Staleness, the safe state, resume and changes are the
//! task's (the same code `ahc sim` runs). No allocation, locking or I/O of its own (tested with a
//! counting allocator).
//!
//! Deadline: the whole tick must finish well inside the 300 µs between the controller's phase
//! (200 µs) and the plant's (500 µs); it takes ≈ 2 µs (`ahc bench`).

pub mod control;
pub mod process;

use ahc_control::{Controller, Law, OperatingPoint};
use ahc_ipc::{Pub, Sub, send};
use ahc_msg::{HeaveSample, PlantSample, Plausible, Refusal, Telemetry, ValveCommand, check_time};
use ahc_node::{LOCKSTEP_TIMEOUT_NS, WaitEnd, latest_upto, wait_seq};
use ahc_rt::{StopFlag, now_ns};
pub use ahc_task::{
    Ack, Change, ControlEnd, ControllerTask, HeaveIn, Input, MAILBOX, Mailbox, Plan, PlantIn,
    Scheduled, TaskConfig, mailbox,
};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};

/// What the control thread may read at any time (atomics: no lock).
#[derive(Debug, Default)]
pub struct Shared {
    pub tick: AtomicU64,
    pub active: AtomicU64,
    pub overruns: AtomicU64,
    pub safe_state: AtomicBool,
    pub changes: AtomicU64,
    pub last_change_tick: AtomicU64,
    pub last_change_from: AtomicU64,
    pub last_bump_bits: AtomicU64,
    /// The winch as the task last sensed it, and the valve current it commanded then: where a
    /// change asked for now is checked from ([`ahc_task::check::Admission::admit_now`]).
    pub winch: SharedWinch,
}

/// A plant sample and a valve current as f64 bits, one atomic each, and the sample's tick + 1
/// (0: none yet). Written every tick, read by
/// the control thread at a change: a read between two ticks' stores mixes them, harmless for
/// the start of a model check (the values of consecutive ticks differ by one tick's motion).
#[derive(Debug, Default)]
pub struct SharedWinch([AtomicU64; 6]);

impl SharedWinch {
    pub fn store(&self, p: &PlantIn, valve_a: f64) {
        let v = [
            p.payout_m,
            p.winch_speed_rad_s,
            p.piston_m,
            p.tension_n,
            valve_a,
        ];
        for (a, x) in self.0.iter().zip(v) {
            a.store(x.to_bits(), Ordering::Relaxed);
        }
        self.0[5].store(p.seq + 1, Ordering::Relaxed);
    }

    /// The sample and the valve current, `None` before the first tick with a plant sample.
    pub fn load(&self) -> Option<(PlantIn, f64)> {
        let [payout_m, winch_speed_rad_s, piston_m, tension_n, valve_a] =
            core::array::from_fn(|i| f64::from_bits(self.0[i].load(Ordering::Relaxed)));
        let seq = self.0[5].load(Ordering::Relaxed).checked_sub(1)?;
        let p = PlantIn {
            seq,
            payout_m,
            winch_speed_rad_s,
            piston_m,
            tension_n,
            ..PlantIn::default()
        };
        Some((p, valve_a))
    }
}

/// The ports of the controller.
pub struct Ports {
    pub heave: Sub<HeaveSample>,
    pub plant: Sub<PlantSample>,
    pub cmd: Pub<ValveCommand>,
    pub tel: Pub<Telemetry>,
}

/// Timing of one tick as the loop saw it.
#[derive(Debug, Clone, Copy, Default)]
pub struct TickTiming {
    pub wake_ns: u64,
    pub lateness_ns: u64,
    pub period_ns: u64,
    pub overruns: u64,
}

/// Inputs refused by kind (a refused sample is a missing one).
#[derive(Debug, Clone, Copy, Default)]
pub struct Refused {
    pub nonfinite: u64,
    pub absurd: u64,
    pub time: u64,
}

impl Refused {
    fn count(&mut self, r: Refusal) {
        match r {
            Refusal::NonFinite => self.nonfinite += 1,
            Refusal::Absurd => self.absurd += 1,
            Refusal::StaleTime => self.time += 1,
        }
    }
}

pub struct ControllerNode<C: Law = Controller> {
    pub task: ControllerTask<C>,
    ports: Ports,
    /// Samples of a later tick than the one running, held for their own ([`latest_upto`]).
    ahead: (Option<HeaveSample>, Option<PlantSample>),
    stale_ticks: u64,
    rt_flags: u32,
    plausible: Plausible,
    pub refused: Refused,
    pub shared: Arc<Shared>,
}

impl<C: Law> ControllerNode<C> {
    /// `bank[0]` is active at the start, primed at `start`.
    pub fn new(
        bank: Vec<C>,
        start: &OperatingPoint,
        ports: Ports,
        cfg: TaskConfig,
        rt_flags: u32,
        schedule: Vec<Scheduled<C>>,
    ) -> Self {
        Self {
            task: ControllerTask::new(bank, start, cfg, schedule),
            ports,
            ahead: (None, None),
            stale_ticks: cfg.stale_ticks,
            rt_flags,
            // Table 2's plant; `with_plausible` sets the run's.
            plausible: Plausible::for_plant(0.010, 69.534, 0.010),
            refused: Refused::default(),
            shared: Arc::new(Shared::default()),
        }
    }

    /// The bounds beyond which an input is a fault (see [`Plausible`]).
    pub fn with_plausible(mut self, p: Plausible) -> Self {
        self.plausible = p;
        self
    }

    pub fn with_mailbox(mut self, m: Mailbox<C>) -> Self {
        self.task = self.task.with_mailbox(m);
        self
    }

    pub fn safe_state(&self) -> bool {
        self.task.safe_state()
    }

    /// A sample's values, and in real time its time stamp (none checked before the first
    /// wake-up): `None` if admitted, else what the task is told. A sample time-stamped too long
    /// ago is late, not bad: `Missing` (a stall), counted as a time refusal all the same.
    #[inline]
    fn admit<T>(
        &mut self,
        values: Result<(), Refusal>,
        t_ns: u64,
        wake_ns: u64,
    ) -> Option<Input<T>> {
        let max_age = self.stale_ticks * ahc_task::TICK_NS;
        let r = values.and_then(|()| {
            if wake_ns > 0 {
                check_time(t_ns, wake_ns, max_age)
            } else {
                Ok(())
            }
        });
        let why = r.err()?;
        self.refused.count(why);
        Some(match why {
            Refusal::StaleTime => Input::Missing,
            Refusal::NonFinite | Refusal::Absurd => Input::Refused,
        })
    }

    /// The heave sample as the task takes it: admitted, refused, or marked invalid by the feeder.
    #[inline]
    fn heave_in(&mut self, h: Option<HeaveSample>, wake_ns: u64) -> Input<HeaveIn> {
        let Some(h) = h else {
            return Input::Missing;
        };
        if let Some(refused) = self.admit(h.check(&self.plausible), h.t_ns, wake_ns) {
            refused
        } else if !h.is_usable() {
            Input::Invalid
        } else {
            Input::Admitted(HeaveIn {
                seq: h.seq,
                t_ns: h.t_ns,
                heave: ahc_task::Motion {
                    pos_m: h.heave_m,
                    vel_m_s: h.heave_rate_m_s,
                    acc_m_s2: h.heave_acc_m_s2,
                },
                origin: h.origin,
            })
        }
    }

    #[inline]
    fn plant_in(&mut self, p: Option<PlantSample>, wake_ns: u64) -> Input<PlantIn> {
        let Some(p) = p else {
            return Input::Missing;
        };
        if let Some(refused) = self.admit(p.check(&self.plausible), p.t_ns, wake_ns) {
            return refused;
        }
        Input::Admitted(PlantIn {
            seq: p.seq,
            t_ns: p.t_ns,
            payout_m: p.payout_m,
            winch_speed_rad_s: p.winch_speed_rad_s,
            piston_m: p.piston_m,
            tension_n: p.tension_n,
            drive_watchdog: p.brake == ahc_task::BrakeCause::NoCommand as u32,
            origin: p.origin,
        })
    }

    /// Realtime: one tick `k` at its wake-up; inputs are the freshest samples.
    #[inline]
    pub fn tick_realtime(&mut self, k: u64, t: TickTiming) {
        let h = latest_upto(&self.ports.heave, k, &mut self.ahead.0);
        let p = latest_upto(&self.ports.plant, k, &mut self.ahead.1);
        let (h, p) = (self.heave_in(h, t.wake_ns), self.plant_in(p, t.wake_ns));
        let cmd = self.task.tick(k, h, p);
        self.share_winch(&p, &cmd);
        // The drive plays the buffer if the next commands are late (never in lockstep).
        let plan = self.task.plan(&cmd);
        self.publish(k, &cmd, plan, t);
        self.shared.overruns.store(t.overruns, Ordering::Relaxed);
    }

    /// Lockstep: waits for heave(k) and plant(k), then runs the tick. A peer that is gone or
    /// stopped ends the wait: the safe state is published and the error returned. `f`: what the
    /// run's faults do at tick k (`ahc_task::fault`, as `ahc sim` plays them): a dropped sample
    /// is waited for all the same (the group's step) and handed to the task as missing; `plan`:
    /// publish the set-point buffer (a run with faults, where the drive may play it).
    pub fn tick_lockstep(
        &mut self,
        k: u64,
        stop: &StopFlag,
        f: ahc_task::fault::Faulted,
        plan: bool,
    ) -> Result<(), WaitEnd> {
        let h = wait_seq(&self.ports.heave, k, stop, LOCKSTEP_TIMEOUT_NS);
        let p = wait_seq(&self.ports.plant, k, stop, LOCKSTEP_TIMEOUT_NS);
        let (h, p) = match (h, p) {
            (Ok(h), Ok(p)) => (h, p),
            (Err(e), _) | (_, Err(e)) => {
                let cmd = self.task.fail_safe(k);
                self.publish(k, &cmd, Plan::held(&cmd), TickTiming::default());
                return Err(e);
            }
        };
        // Virtual time: values checked, time stamps not.
        let h = match f.heave_dropped {
            true => Input::Missing,
            false => self.heave_in(Some(h), 0),
        };
        let p = match f.plant_dropped {
            true => Input::Missing,
            false => self.plant_in(Some(p), 0),
        };
        let cmd = self.task.tick(k, h, p);
        self.share_winch(&p, &cmd);
        let plan = match plan {
            true => self.task.plan(&cmd),
            false => Plan::held(&cmd),
        };
        self.publish(k, &cmd, plan, TickTiming::default());
        Ok(())
    }

    #[inline]
    fn publish(&mut self, k: u64, cmd: &ahc_task::Command, plan: Plan, t: TickTiming) {
        let woke = if t.wake_ns == 0 { now_ns() } else { t.wake_ns };
        let sent = now_ns();
        let msg = ValveCommand {
            seq: k,
            t_ns: sent,
            valve_a: cmd.valve_a,
            winch_speed_ref_rad_s: cmd.winch_speed_ref_rad_s,
            piston_ref_m: cmd.piston_ref_m,
            input_t_ns: cmd.from.map_or(0, |(h, p)| h.t_ns.max(p.t_ns)),
            brake_request: ahc_task::Stop::code(cmd.brake_request),
            _pad: 0,
            plan_valve_a: plan.valve_a,
            plan_winch_speed_ref_rad_s: plan.winch_speed_ref_rad_s,
            plan_piston_ref_m: plan.piston_ref_m,
        };
        send(&self.ports.cmd, msg);
        self.telemetry(k, woke, t, &msg, cmd.from);
        self.share(k);
    }

    /// The winch as sensed this tick, in the safe state too (where a change is checked from).
    #[inline]
    fn share_winch(&self, p: &Input<PlantIn>, cmd: &ahc_task::Command) {
        if let Some(p) = p.admitted() {
            self.shared.winch.store(&p, cmd.valve_a);
        }
    }

    /// What the control thread reads.
    fn share(&self, k: u64) {
        let (s, c) = (&self.shared, self.task.last_change());
        s.tick.store(k, Ordering::Relaxed);
        s.safe_state
            .store(self.task.safe_state(), Ordering::Relaxed);
        s.active.store(self.task.active() as u64, Ordering::Relaxed);
        s.changes
            .store(self.task.counters().changes, Ordering::Relaxed);
        s.last_change_tick.store(c.tick, Ordering::Relaxed);
        s.last_change_from
            .store(u64::from(c.from), Ordering::Relaxed);
        s.last_bump_bits
            .store(c.bump_a.to_bits(), Ordering::Relaxed);
    }

    #[inline]
    fn telemetry(
        &self,
        k: u64,
        woke: u64,
        t: TickTiming,
        cmd: &ValveCommand,
        from: Option<(HeaveIn, PlantIn)>,
    ) {
        let c = self.task.last_change();
        let n = self.task.counters();
        let op = self.task.last_operation();
        let op_code = op.map_or((0, 0.0, 0.0), |o| o.command.code());
        send(
            &self.ports.tel,
            Telemetry {
                seq: k,
                t_ns: cmd.t_ns,
                wake_lateness_ns: t.lateness_ns,
                period_ns: t.period_ns,
                compute_ns: cmd.t_ns.saturating_sub(woke),
                heave_age_ns: from.map_or(0, |(h, _)| woke.saturating_sub(h.t_ns)),
                plant_age_ns: from.map_or(0, |(_, p)| woke.saturating_sub(p.t_ns)),
                overruns: t.overruns,
                rejected_nonfinite: self.refused.nonfinite + n.nonfinite_outputs,
                rejected_absurd: self.refused.absurd,
                rejected_time: self.refused.time,
                stale_inputs: n.stale_inputs,
                bridged_ticks: n.bridged_ticks,
                winch_speed_ref_rad_s: cmd.winch_speed_ref_rad_s,
                piston_ref_m: cmd.piston_ref_m,
                changes: n.changes,
                last_change_tick: c.tick,
                last_bump_a: c.bump_a,
                last_change_from: c.from,
                last_change_kind: c.kind as u32,
                last_requester: c.requester as u32,
                active_controller: self.task.active() as u32,
                safe_state: u32::from(self.task.safe_state()),
                rt_flags: self.rt_flags,
                safe_episodes: n.accounts.safe_episodes,
                stall_lengths: n.accounts.stall_lengths,
                window_ticks: n.window_ticks,
                window_alarms: n.window_alarms,
                winch_cuts: n.winch_cuts,
                operator_payout_m: self.task.operator_payout_m(),
                tension_set_n: self.task.tension_set_n(),
                operations: n.operations,
                last_operation_tick: op.map_or(0, |o| o.tick),
                last_operation_kind: op_code.0,
                last_operation_refused: u32::from(op.is_some_and(|o| o.refused.is_some())),
                last_operation_values: [op_code.1, op_code.2],
            },
        );
    }
}
