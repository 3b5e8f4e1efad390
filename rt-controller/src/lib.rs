//! The controller's tick: read the freshest heave and plant samples, check them, apply a pending
//! controller change, run the active controller, publish the valve command and a telemetry sample.
//! No allocation, locking or I/O of its own (tested with a counting allocator).
//!
//! Deadline: the whole tick must finish well inside the 300 µs between the controller's phase
//! (200 µs) and the plant's (500 µs); the controller's compute alone is ≈ 0.1 µs (see `sim_speed`).
//!
//! Safety: while an input is missing or stale for `stale_ticks` ticks (a non-finite sample counts as
//! missing) the controller commands the safe state: valve neutral (0 A) and a brake request. When
//! fresh samples return it resumes, primed from the current measurements so that it starts from
//! where the winch is. A non-finite value never reaches the valve.
//!
//! Changes (ros2_control style: prepared off this thread, applied at a tick boundary): a switch to
//! another controller of the bank, or the replacement of one by a retuned copy, arrives ready-built
//! through a wait-free queue ([`Mailbox`]) or from the prepared schedule. At the tick it takes effect
//! the incoming controller is primed bumplessly — from the current measurements and the outputs the
//! outgoing one applied last — and the bump is measured: the incoming command minus the command the
//! outgoing controller would have given (run on a copy of its state). Replaced controllers go back
//! through the queue, so nothing is freed here either.

use ahc_control::{ControlInputs, ControlOutputs, Controller, ControllerState, OperatingPoint};
use ahc_ipc::{Pub, Sub, latest, send};
use ahc_msg::{
    ChangeKind, HeaveSample, PlantSample, Plausible, Refusal, Requester, Telemetry, ValveCommand,
    check_time,
};
use ahc_node::{LOCKSTEP_TIMEOUT_NS, WaitEnd, wait_seq};
use ahc_rt::{StopFlag, now_ns};

const TICK_S: f64 = ahc_node::TICK_S;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};

/// A change, built off the real-time thread.
#[derive(Debug)]
pub struct Change {
    /// Identifies the reply.
    pub id: u64,
    pub requester: Requester,
    /// Index in the bank.
    pub target: usize,
    /// `Some`: replaces `bank[target]` (a retune); afterwards it holds the replaced controller.
    pub replacement: Option<Controller>,
}

/// The answer to a [`Change`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ack {
    pub id: u64,
    /// The tick at which it took effect.
    pub tick: u64,
    pub bump_a: f64,
    /// Why it was not applied.
    pub refused: Option<&'static str>,
}

/// The real-time end of the wait-free queues to the control thread.
pub struct Mailbox {
    pub changes: rtrb::Consumer<Box<Change>>,
    pub returned: rtrb::Producer<Box<Change>>,
    pub acks: rtrb::Producer<Ack>,
}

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
}

/// Capacity of the change queues (a burst of requests beyond it is refused by the control thread).
pub const MAILBOX: usize = 16;

/// Creates the queues: the real-time end and the control thread's end.
pub fn mailbox() -> (Mailbox, ControlEnd) {
    let (ctx, crx) = rtrb::RingBuffer::new(MAILBOX);
    let (rtx, rrx) = rtrb::RingBuffer::new(MAILBOX);
    let (atx, arx) = rtrb::RingBuffer::new(MAILBOX);
    (
        Mailbox {
            changes: crx,
            returned: rtx,
            acks: atx,
        },
        ControlEnd {
            changes: ctx,
            returned: rrx,
            acks: arx,
        },
    )
}

/// The control thread's end of the queues.
pub struct ControlEnd {
    pub changes: rtrb::Producer<Box<Change>>,
    pub returned: rtrb::Consumer<Box<Change>>,
    pub acks: rtrb::Consumer<Ack>,
}

pub struct ControllerNode {
    bank: Vec<Controller>,
    active: usize,
    state: ControllerState,
    heave: Sub<HeaveSample>,
    plant: Sub<PlantSample>,
    cmd: Pub<ValveCommand>,
    tel: Pub<Telemetry>,
    last_heave: Option<HeaveSample>,
    last_plant: Option<PlantSample>,
    /// The plant sample before `last_plant`, for the rates a swap primes with.
    prev_plant: Option<PlantSample>,
    stale_ticks: u64,
    rt_flags: u32,
    /// m of rope per rad of motor: the payout rate a swap primes with is -rope_ratio * ω.
    rope_ratio: f64,
    mailbox: Option<Mailbox>,
    /// Prepared scripted changes by tick, consumed in order.
    schedule: Vec<(u64, Option<Box<Change>>)>,
    next_scheduled: usize,
    /// Returned scripted changes (holding replaced controllers) live here until exit. Boxed on
    /// purpose: the boxes are moved here as they are, freeing nothing on the real-time thread.
    #[allow(clippy::vec_box)]
    spent: Vec<Box<Change>>,
    pub shared: Arc<Shared>,
    /// Safe state now (valve neutral, brake requested); counters reported in telemetry.
    pub safe_state: bool,
    pub rejected_nonfinite: u64,
    pub rejected_absurd: u64,
    pub rejected_time: u64,
    pub stale_inputs: u64,
    plausible: Plausible,
    changes: u64,
    last_change: (u64, u32, f64, ChangeKind, Requester),
}

/// Timing of one tick as the loop saw it.
#[derive(Debug, Clone, Copy, Default)]
pub struct TickTiming {
    pub wake_ns: u64,
    pub lateness_ns: u64,
    pub period_ns: u64,
    pub overruns: u64,
}

/// The ports of the controller.
pub struct Ports {
    pub heave: Sub<HeaveSample>,
    pub plant: Sub<PlantSample>,
    pub cmd: Pub<ValveCommand>,
    pub tel: Pub<Telemetry>,
}

impl ControllerNode {
    /// `bank[0]` is active at the start, primed at `start`. `schedule`: (tick, target, replacement).
    pub fn new(
        bank: Vec<Controller>,
        start: &OperatingPoint,
        ports: Ports,
        stale_ticks: u32,
        rt_flags: u32,
        rope_ratio: f64,
        schedule: Vec<(u64, usize, Option<Controller>)>,
    ) -> Self {
        let mut state = ControllerState::default();
        bank[0].prime(&mut state, start);
        let n = schedule.len();
        Self {
            bank,
            active: 0,
            state,
            heave: ports.heave,
            plant: ports.plant,
            cmd: ports.cmd,
            tel: ports.tel,
            last_heave: None,
            last_plant: None,
            prev_plant: None,
            stale_ticks: u64::from(stale_ticks),
            rt_flags,
            rope_ratio,
            mailbox: None,
            schedule: schedule
                .into_iter()
                .enumerate()
                .map(|(i, (tick, target, replacement))| {
                    (
                        tick,
                        Some(Box::new(Change {
                            id: i as u64,
                            requester: Requester::Schedule,
                            target,
                            replacement,
                        })),
                    )
                })
                .collect(),
            next_scheduled: 0,
            spent: Vec::with_capacity(n),
            shared: Arc::new(Shared::default()),
            safe_state: false,
            rejected_nonfinite: 0,
            rejected_absurd: 0,
            rejected_time: 0,
            stale_inputs: 0,
            // Table 2's plant; `with_plausible` sets the run's.
            plausible: Plausible::for_plant(0.010, 69.534, 0.010),
            changes: 0,
            last_change: (0, 0, 0.0, ChangeKind::None, Requester::Schedule),
        }
    }

    /// The bounds beyond which an input is a fault (see [`Plausible`]).
    pub fn with_plausible(mut self, p: Plausible) -> Self {
        self.plausible = p;
        self
    }

    /// Counts a refused input.
    #[inline]
    fn refused(&mut self, r: Refusal) {
        match r {
            Refusal::NonFinite => self.rejected_nonfinite += 1,
            Refusal::Absurd => self.rejected_absurd += 1,
            Refusal::StaleTime => self.rejected_time += 1,
        }
    }

    /// A realtime sample's values and time stamp (none checked before the first wake-up time).
    #[inline]
    fn admit(&mut self, values: Result<(), Refusal>, t_ns: u64, wake_ns: u64) -> bool {
        let max_age = self.stale_ticks * ahc_node::TICK_NS;
        let r = values.and_then(|()| {
            if wake_ns > 0 {
                check_time(t_ns, wake_ns, max_age)
            } else {
                Ok(())
            }
        });
        match r {
            Ok(()) => true,
            Err(why) => {
                self.refused(why);
                false
            }
        }
    }

    pub fn with_mailbox(mut self, m: Mailbox) -> Self {
        self.mailbox = Some(m);
        self
    }

    pub fn active(&self) -> usize {
        self.active
    }

    /// Realtime: one tick `k` at its wake-up; inputs are the freshest samples.
    #[inline]
    pub fn tick_realtime(&mut self, k: u64, t: TickTiming) {
        // A refused sample is a missing one: the last good one ages into the safe state. So is a
        // heave the feeder marks invalid (the MRU went quiet).
        if let Some(h) = latest(&self.heave)
            && self.admit(h.check(&self.plausible), h.t_ns, t.wake_ns)
            && h.is_usable()
        {
            self.last_heave = Some(h);
        }
        if let Some(p) = latest(&self.plant)
            && self.admit(p.check(&self.plausible), p.t_ns, t.wake_ns)
        {
            self.prev_plant = self.last_plant;
            self.last_plant = Some(p);
        }
        // Age in ticks of the newest good sample; a sample never received counts from the start.
        let age = |s: Option<u64>| s.map_or(k + 1, |seq| k.saturating_sub(seq));
        let (ha, pa) = (
            age(self.last_heave.map(|h| h.seq)),
            age(self.last_plant.map(|p| p.seq)),
        );
        if ha >= self.stale_ticks || pa >= self.stale_ticks {
            self.stale_inputs += 1;
            self.enter_safe_state();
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
            self.compute_and_publish(k, None, None, t);
        }
        self.shared.overruns.store(t.overruns, Ordering::Relaxed);
    }

    /// Lockstep: waits for heave(k) and plant(k), then runs the tick. A peer that is gone or
    /// stopped ends the wait: the safe state is published and the error returned.
    pub fn tick_lockstep(&mut self, k: u64, stop: &StopFlag) -> Result<(), WaitEnd> {
        let h = wait_seq(&self.heave, k, stop, LOCKSTEP_TIMEOUT_NS);
        let p = wait_seq(&self.plant, k, stop, LOCKSTEP_TIMEOUT_NS);
        let (h, p) = match (h, p) {
            (Ok(h), Ok(p)) => (h, p),
            (Err(e), _) | (_, Err(e)) => {
                self.enter_safe_state();
                self.compute_and_publish(k, None, None, TickTiming::default());
                return Err(e);
            }
        };
        // Virtual time: values checked, time stamps not.
        let (hc, pc) = (h.check(&self.plausible), p.check(&self.plausible));
        for r in [hc, pc] {
            if let Err(why) = r {
                self.refused(why);
            }
        }
        let (h, p) = (
            (hc.is_ok() && h.is_usable()).then_some(h),
            pc.is_ok().then_some(p),
        );
        if let Some(p) = p {
            self.prev_plant = self.last_plant;
            self.last_plant = Some(p);
        }
        match (h, p) {
            (Some(h), Some(p)) if self.safe_state => self.resume(&h, &p),
            (Some(_), Some(_)) => {}
            _ => self.enter_safe_state(),
        }
        self.compute_and_publish(k, h, p, TickTiming::default());
        Ok(())
    }

    fn operating_point(
        &self,
        h: &HeaveSample,
        p: &PlantSample,
        outputs: ControlOutputs,
    ) -> OperatingPoint {
        OperatingPoint {
            inputs: ControlInputs {
                heave_m: h.heave_m,
                payout_m: p.payout_m,
                winch_speed_rad_s: p.winch_speed_rad_s,
                piston_m: p.piston_m,
            },
            rates: self.rates(h, p),
            outputs,
        }
    }

    /// Rates of the inputs at a swap: heave rate from the MRU, payout rate from the drum speed,
    /// winch acceleration and piston velocity from the last two plant samples (if consecutive).
    fn rates(&self, h: &HeaveSample, p: &PlantSample) -> ControlInputs {
        let (dw, dx) = match self.prev_plant {
            Some(q) if q.seq + 1 == p.seq => (
                p.winch_speed_rad_s - q.winch_speed_rad_s,
                p.piston_m - q.piston_m,
            ),
            _ => (0.0, 0.0),
        };
        ControlInputs {
            heave_m: h.heave_rate_m_s,
            payout_m: -self.rope_ratio * p.winch_speed_rad_s,
            winch_speed_rad_s: dw / TICK_S,
            piston_m: dx / TICK_S,
        }
    }

    /// Leaves the safe state: primes the active controller at the measured operating point,
    /// continuing from the neutral valve and the winch's current speed and piston position.
    fn resume(&mut self, h: &HeaveSample, p: &PlantSample) {
        let outputs = ControlOutputs {
            valve_a: 0.0,
            winch_speed_ref_rad_s: p.winch_speed_rad_s,
            piston_ref_m: p.piston_m,
        };
        let mut op = self.operating_point(h, p, outputs);
        // The brake has just held the drum: the last two samples' difference is the brake's stop,
        // not a motion to follow (priming the ESOs with it made the winch run away in a soak).
        op.rates.winch_speed_rad_s = 0.0;
        op.rates.piston_m = 0.0;
        self.bank[self.active].prime(&mut self.state, &op);
        self.safe_state = false;
    }

    fn enter_safe_state(&mut self) {
        self.safe_state = true;
    }

    /// The next change due: the schedule's (by tick) first, else one from the mailbox.
    #[inline]
    fn take_change(&mut self, k: u64) -> Option<Box<Change>> {
        if let Some((tick, slot)) = self.schedule.get_mut(self.next_scheduled)
            && *tick <= k
        {
            self.next_scheduled += 1;
            return slot.take();
        }
        self.mailbox.as_mut().and_then(|m| m.changes.pop().ok())
    }

    /// Hands a used change back (to the control thread, or keeps a scripted one until exit).
    #[inline]
    fn give_back(&mut self, c: Box<Change>, ack: Ack) {
        if c.requester == Requester::Schedule {
            // Capacity reserved at start: no allocation.
            if self.spent.len() < self.spent.capacity() {
                self.spent.push(c);
            } else {
                core::mem::forget(c);
            }
            return;
        }
        if let Some(m) = self.mailbox.as_mut() {
            let _ = m.acks.push(ack);
            if let Err(rtrb::PushError::Full(c)) = m.returned.push(c) {
                // The control thread is not draining: keep the block rather than free it here.
                core::mem::forget(c);
            }
        }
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
        let mut cmd = ValveCommand {
            seq: k,
            brake_request: 1,
            ..Default::default()
        };
        let change = self.take_change(k);
        let running = !self.safe_state;
        match (running, h, p) {
            (true, Some(h), Some(p)) => {
                let inputs = ControlInputs {
                    heave_m: h.heave_m,
                    payout_m: p.payout_m,
                    winch_speed_rad_s: p.winch_speed_rad_s,
                    piston_m: p.piston_m,
                };
                let out = match change {
                    Some(c) => {
                        let (out, c, ack) = self.apply_change(k, c, &h, &p, &inputs);
                        self.give_back(c, ack);
                        out
                    }
                    None => self.bank[self.active].process(&mut self.state, &inputs),
                };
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
                    self.enter_safe_state();
                }
            }
            (true, _, _) => {
                // No inputs yet (start-up grace): hold the primed output.
                if let Some(c) = change {
                    let (c, ack) = self.apply_without_inputs(k, c);
                    self.give_back(c, ack);
                }
                let out = self.bank[self.active].last_output(&self.state);
                cmd = ValveCommand {
                    seq: k,
                    valve_a: out.valve_a,
                    winch_speed_ref_rad_s: out.winch_speed_ref_rad_s,
                    piston_ref_m: out.piston_ref_m,
                    brake_request: 0,
                    ..Default::default()
                };
            }
            (false, _, _) => {
                // Safe state: a change still takes effect; the controller is primed when it resumes.
                if let Some(c) = change {
                    let (c, ack) = self.apply_without_inputs(k, c);
                    self.give_back(c, ack);
                }
            }
        }
        let sent = now_ns();
        cmd.t_ns = sent;
        send(&self.cmd, cmd);
        self.telemetry(k, now, t, h, p, &cmd);
        self.shared.tick.store(k, Ordering::Relaxed);
        self.shared
            .safe_state
            .store(self.safe_state, Ordering::Relaxed);
    }

    /// Applies a change at tick `k` with inputs: primes the incoming controller bumplessly and
    /// measures the bump. Returns its first output, the change (holding what it replaced) and the ack.
    /// Checks a change and puts it in place (a switch of the active index, or the replacement
    /// swapped into the bank; the change then holds what it replaced). `Err` says why not.
    fn swap_in(&mut self, c: &mut Change) -> Result<(), &'static str> {
        if c.target >= self.bank.len() {
            return Err("no such controller");
        }
        match c.replacement.as_mut() {
            Some(new) => core::mem::swap(&mut self.bank[c.target], new),
            None if c.target == self.active => return Err("already active"),
            None => self.active = c.target,
        }
        Ok(())
    }

    /// Records an applied change and answers it.
    fn applied(&mut self, k: u64, c: &Change, from: usize, bump_a: f64) -> Ack {
        let retune = c.replacement.is_some();
        // For a retune `from` names the controller retuned.
        let from = if retune { c.target } else { from };
        let kind = if retune {
            ChangeKind::Retune
        } else {
            ChangeKind::Switch
        };
        self.record_change(k, from, bump_a, kind, c.requester);
        Ack {
            id: c.id,
            tick: k,
            bump_a,
            refused: None,
        }
    }

    /// Applies a change at tick `k` with inputs: primes the incoming controller bumplessly and
    /// measures the bump. Returns its first output, the change (holding what it replaced) and the ack.
    fn apply_change(
        &mut self,
        k: u64,
        mut c: Box<Change>,
        h: &HeaveSample,
        p: &PlantSample,
        inputs: &ControlInputs,
    ) -> (ControlOutputs, Box<Change>, Ack) {
        let from = self.active;
        // What the outgoing controller applied last, and would command now (on a copy of its state).
        let applied = self.bank[from].last_output(&self.state);
        let mut shadow = self.state;
        let would = self.bank[from].process(&mut shadow, inputs);
        if let Err(why) = self.swap_in(&mut c) {
            let out = self.bank[from].process(&mut self.state, inputs);
            let ack = Ack {
                id: c.id,
                tick: k,
                bump_a: 0.0,
                refused: Some(why),
            };
            return (out, c, ack);
        }
        let primed = c.target == self.active;
        if primed {
            let op = self.operating_point(h, p, applied);
            self.bank[self.active].prime(&mut self.state, &op);
        }
        // (A retune of a controller that is not running needs no prime.)
        let out = self.bank[self.active].process(&mut self.state, inputs);
        let bump_a = if primed {
            out.valve_a - would.valve_a
        } else {
            0.0
        };
        let ack = self.applied(k, &c, from, bump_a);
        (out, c, ack)
    }

    /// A change in the safe state or before the first inputs: takes effect, primed later.
    fn apply_without_inputs(&mut self, k: u64, mut c: Box<Change>) -> (Box<Change>, Ack) {
        let from = self.active;
        let held = self.bank[from].last_output(&self.state);
        if let Err(why) = self.swap_in(&mut c) {
            let ack = Ack {
                id: c.id,
                tick: k,
                bump_a: 0.0,
                refused: Some(why),
            };
            return (c, ack);
        }
        // Continue from what was held, at the operating point of the last good samples.
        if let (Some(h), Some(p)) = (self.last_heave, self.last_plant) {
            let op = self.operating_point(&h, &p, held);
            self.bank[self.active].prime(&mut self.state, &op);
        }
        let ack = self.applied(k, &c, from, 0.0);
        (c, ack)
    }

    fn record_change(
        &mut self,
        k: u64,
        from: usize,
        bump_a: f64,
        kind: ChangeKind,
        who: Requester,
    ) {
        self.changes += 1;
        self.last_change = (k, from as u32, bump_a, kind, who);
        let s = &self.shared;
        s.active.store(self.active as u64, Ordering::Relaxed);
        s.changes.store(self.changes, Ordering::Relaxed);
        s.last_change_tick.store(k, Ordering::Relaxed);
        s.last_change_from.store(from as u64, Ordering::Relaxed);
        s.last_bump_bits.store(bump_a.to_bits(), Ordering::Relaxed);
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
        let (ct, cfrom, cbump, ckind, cwho) = self.last_change;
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
                rejected_absurd: self.rejected_absurd,
                rejected_time: self.rejected_time,
                stale_inputs: self.stale_inputs,
                winch_speed_ref_rad_s: cmd.winch_speed_ref_rad_s,
                piston_ref_m: cmd.piston_ref_m,
                changes: self.changes,
                last_change_tick: ct,
                last_bump_a: cbump,
                last_change_from: cfrom,
                last_change_kind: ckind as u32,
                last_requester: cwho as u32,
                active_controller: self.active as u32,
                safe_state: u32::from(self.safe_state),
                rt_flags: self.rt_flags,
                _pad: 0,
            },
        );
    }
}
