//! The controller task: everything the controller does in one tick that does not depend on where
//! its samples come from. `ahc sim` drives it with the plant's outputs in the same loop;
//! rt-controller drives it with the freshest samples of its iceoryx2 topics (copper-rs's model: the
//! same task code in simulation and in real time, only the clock and the transport differ).
//!
//! One tick, [`ControllerTask::tick`]`(k, heave, plant)`:
//! 1. The samples handed in are the ones admitted this tick (the caller has checked their values
//!    and, in real time, their time stamps); for an input with none the caller says why
//!    ([`Input`]: nothing came, refused, marked invalid), which names the cause of a safe state.
//! 2. **Staleness** (the one rule of the group, written here only): the newest good heave and
//!    plant samples are `k - seq` ticks old; when either is as old as the ride-through
//!    (`TaskConfig::safe_after_ticks`) or older, or none has come yet for that long, the task is
//!    in its safe state: the valve ramped to neutral (0 A) and a brake request. Younger gaps are
//!    bridged on the newest samples (the heave extrapolated). A task that did not run itself for
//!    the ride-through (its process woke that late) resumes as from a safe state.
//! 3. **Resume**: leaving the safe state, the active controller is primed from the current
//!    measurements (bumplessly, continuing from the neutral valve and the winch's current speed).
//! 4. **Changes** (ros2_control style: prepared off this thread, applied at a tick boundary): a
//!    switch to another controller of the bank, or its replacement by a retuned copy, arrives
//!    ready-built from the prepared schedule or through a wait-free queue ([`Mailbox`]). The
//!    incoming controller is primed from the current measurements and the outputs the outgoing
//!    one applied last; the bump (incoming command minus what the outgoing controller would have
//!    commanded, run on a copy of its state) is measured. Replaced controllers go back through the
//!    queue, so nothing is freed here.
//!
//! 5. **Accounts** ([`account`]): gaps by length, ticks bridged, safe-state episodes by cause.
//! 6. **The set-point buffer** ([`plan`]): what the task would publish over the next ticks if no
//!    sample came, for the drive to play through a stall of this process.
//!
//! Deadline: the whole tick is ≈ 0.2 µs of compute (see `ahc bench`); it allocates, locks and
//! does I/O nothing (rt-controller's counting-allocator test).

use ahc_control::{ControlOutputs, Controller, Law, OperatingPoint};
use inputs::bridged;

pub mod account;
mod change;
pub mod check;
pub mod drive;
mod envelope;
pub mod fault;
mod inputs;
pub mod landing;
pub mod operate;
pub mod plan;
mod safe;
pub mod winch;
pub use account::{Accounts, Input};
use account::{Bookkeeper, InputSeen};
pub use ahc_types::{
    BrakeCause, ChangeKind, Motion, PLAN_TICKS, Requester, STALL_BINS_TICKS, SafeCause, Stop,
};
pub use change::{Ack, Change, ControlEnd, LastChange, MAILBOX, Mailbox, Scheduled, mailbox};
pub use drive::{Applied, Drive, DriveState, SetPoint, StopState};
pub use envelope::{Envelope, EnvelopeError, halt_valve, held_valve, ramp_to_neutral, stop_valve};
pub use inputs::{
    HeaveIn, PlantIn, control_inputs, equilibrium_operating_point, operating_point_at,
};
pub use plan::Plan;
pub use safe::ENGAGE_S;
use safe::{Engage, Safety};

/// The control period, s, and in ns: one tick constant for every process and the simulator.
pub const TICK_S: f64 = 1e-3;
pub const TICK_NS: u64 = 1_000_000;

/// Lockstep waits give up after this long without a sample (a dead or stopped peer), ns; the
/// launcher's heartbeat in lockstep waits as long at least (a lockstep process on a busy host is
/// slow, not hung).
pub const LOCKSTEP_TIMEOUT_NS: u64 = 2_000_000_000;

/// The staleness rule's default, ticks (`stale_ticks` of a run file): a sample this old, or none
/// for this long, brings the safe state.
pub const DEFAULT_STALE_TICKS: u64 = 3;

/// The ride-through's default, s (`ride_through_s` of a run file, and `ahc sim`'s): on this
/// kind of VM a peer stalls for a few ms several times a minute (BENCHMARKS.md); a drive or PLC
/// bridges a late set-point for tens of ms before its watchdog acts.
pub const DEFAULT_RIDE_THROUGH_TICKS: u64 = 20;
pub const DEFAULT_RIDE_THROUGH_S: f64 = DEFAULT_RIDE_THROUGH_TICKS as f64 * TICK_S;

/// What the task commands for a tick.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Command {
    pub seq: u64,
    /// Servo-valve current, A (0 in the safe state).
    pub valve_a: f64,
    pub winch_speed_ref_rad_s: f64,
    pub piston_ref_m: f64,
    /// The brake asked for (the safe state), and how the drive is to stop the drum first.
    pub brake_request: Option<Stop>,
    /// The heave and plant samples the command was computed from (`None`: held or safe state).
    pub from: Option<(HeaveIn, PlantIn)>,
}

/// Settings of the task.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TaskConfig {
    /// A sample this many ticks old (or none after this many ticks) brings the safe state.
    pub stale_ticks: u64,
    /// m of rope per rad of motor: the payout rate a swap primes with is `-rope_ratio·ω`.
    pub rope_ratio: f64,
    /// The bounds of every command published.
    pub envelope: Envelope,
    /// Ticks a missing input is bridged before the safe state (at least `stale_ticks`): the
    /// task runs on the last heave sample, extrapolated, and the last plant sample.
    pub ride_through_ticks: u64,
    /// The winch's own envelope: speed governor, tension band, trips, the safe state's halt.
    pub winch: winch::WinchEnvelope,
    /// The compensation window, m ([`ahc_plant::PlantParams::window_m`]).
    pub window_m: f64,
    /// The operator's payout limits ([`operate`]).
    pub operating: operate::Operating,
    /// Landing and lifting off at constant tension, for a plant with a rope in water
    /// ([`landing`]; `None`: the load only hangs).
    pub landing: Option<landing::LandingConfig>,
}

impl TaskConfig {
    /// For `plant`, with the staleness rule `stale_ticks`.
    /// (No ride-through beyond `stale_ticks`: [`TaskConfig::with_ride_through`] sets it.)
    pub fn for_plant(plant: &ahc_plant::Plant, stale_ticks: u64) -> Self {
        Self {
            stale_ticks,
            rope_ratio: plant.rope_ratio(),
            envelope: Envelope::for_plant(plant.params()),
            ride_through_ticks: stale_ticks,
            winch: winch::WinchEnvelope::for_plant(plant.params()),
            window_m: plant.params().window_m,
            operating: operate::Operating::for_plant(plant),
            landing: landing::LandingConfig::for_plant(plant),
        }
    }

    pub fn with_ride_through(self, ticks: u64) -> Self {
        Self {
            ride_through_ticks: ticks,
            ..self
        }
    }

    /// The staleness rule of the group, written once: an input this many ticks old (or none for
    /// this long) brings the safe state; younger gaps are bridged. The drive (plant-process)
    /// applies the same rule to its commands.
    pub fn safe_after_ticks(&self) -> u64 {
        self.stale_ticks.max(self.ride_through_ticks)
    }
}

/// Counters the task keeps (reported in telemetry and the summary).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct TaskCounters {
    /// Ticks at which a heave or plant sample of that tick was missing.
    pub stale_inputs: u64,
    /// Controller outputs that were not finite (the safe state was taken instead).
    pub nonfinite_outputs: u64,
    /// Ticks at which the command had to be cut to the [`Envelope`] or the winch's envelope.
    pub envelope_cuts: u64,
    /// Of those, the ticks cut by the winch's envelope (its speed governor or tension band).
    pub winch_cuts: u64,
    /// Ticks the reference was held at the compensation window's edge, and the alarms (each
    /// time it reached the edge from inside).
    pub window_ticks: u64,
    pub window_alarms: u64,
    pub changes: u64,
    /// The operator's requests answered (taken or refused).
    pub operations: u64,
    /// Ticks the controller ran on an older sample than the tick's (a gap ridden through).
    pub bridged_ticks: u64,
    pub accounts: Accounts,
}

/// The controller task (module docs).
pub struct ControllerTask<C: Law = Controller> {
    bank: Vec<C>,
    active: usize,
    state: C::State,
    cfg: TaskConfig,
    last_heave: Option<HeaveIn>,
    last_plant: Option<PlantIn>,
    /// The plant sample before `last_plant`, for the rates a swap primes with.
    prev_plant: Option<PlantIn>,
    /// Compensating or in the safe state ([`safe`]).
    safety: Safety,
    mailbox: Option<Mailbox<C>>,
    /// Prepared scripted changes by tick, consumed in order.
    schedule: Vec<(u64, Option<Box<Change<C>>>)>,
    next_scheduled: usize,
    /// Returned scripted changes (holding replaced controllers) live here until exit. Boxed on
    /// purpose: the boxes are moved here as they are, freeing nothing on the real-time thread.
    #[allow(clippy::vec_box)]
    spent: Vec<Box<Change<C>>>,
    counters: TaskCounters,
    last_change: LastChange,
    /// The valve current published last tick, A (the slew bound's start).
    last_valve_a: f64,
    /// After the safe state: the engagement under way.
    engage: Option<Engage>,
    /// What came for the heave and the plant since their last good samples.
    seen: [InputSeen; 2],
    book: Bookkeeper,
    /// The drum speed's and the piston's change per tick, smoothed ([`Self::track_slope`]).
    slope: [f64; 2],
    /// The tick this task ran last (its own late wake-ups skip ticks).
    last_k: Option<u64>,
    /// The winch envelope's trips.
    guard: winch::Guard,
    /// Trips so far (after [`winch::TRIP_REARMS`] the safe state latches for the run).
    trips: u32,
    /// The reference was at the compensation window's edge last tick.
    at_window_edge: bool,
    /// The operator's payout profile, and the tick it is at ([`operate`]).
    payout: operate::Payout,
    payout_k: Option<u64>,
    /// Compensating the heave, or not, and the blend between ([`operate::Compensation`]).
    compensation: operate::Compensation,
    /// The operator's scripted requests by tick, consumed in order.
    operations: Vec<(u64, operate::OpCommand)>,
    next_operation: usize,
    last_operation: Option<operate::OpOutcome>,
    /// Hanging or landed, and the constant-tension law's state ([`landing`]).
    landing: landing::Landing,
}

impl<C: Law> ControllerTask<C> {
    /// `bank[0]` is active at the start, primed at `start`.
    pub fn new(
        bank: Vec<C>,
        start: &OperatingPoint,
        cfg: TaskConfig,
        schedule: Vec<Scheduled<C>>,
    ) -> Self {
        let mut state = C::State::default();
        bank[0].prime(&mut state, start);
        let n = schedule.len();
        let schedule = schedule
            .into_iter()
            .enumerate()
            .map(|(i, s)| {
                let c = Change {
                    id: i as u64,
                    requester: Requester::Schedule,
                    target: s.target,
                    replacement: s.replacement,
                };
                (s.tick, Some(Box::new(c)))
            })
            .collect();
        Self {
            bank,
            active: 0,
            state,
            cfg,
            last_heave: None,
            last_plant: None,
            prev_plant: None,
            safety: Safety::Compensating,
            mailbox: None,
            schedule,
            next_scheduled: 0,
            spent: Vec::with_capacity(n),
            counters: TaskCounters::default(),
            last_change: LastChange::default(),
            last_valve_a: start.outputs.valve_a,
            engage: None,
            seen: [InputSeen::default(); 2],
            book: Bookkeeper::default(),
            last_k: None,
            slope: [0.0; 2],
            guard: winch::Guard::default(),
            trips: 0,
            at_window_edge: false,
            payout: operate::Payout::default(),
            payout_k: None,
            compensation: operate::Compensation::default(),
            operations: Vec::new(),
            next_operation: 0,
            last_operation: None,
            landing: landing::Landing::default(),
        }
    }

    /// The operator's scripted requests, by tick (`[[schedule]]`'s `lower`, `hoist`, `stop`,
    /// `goto`), each checked when it falls due as a request from `ahc ctl` is.
    pub fn with_operations(mut self, mut ops: Vec<(u64, operate::OpCommand)>) -> Self {
        ops.sort_by_key(|(k, _)| *k);
        self.operations = ops;
        self
    }

    /// The operator's payout at the last tick run, m (0 without operations): the load's
    /// earth-frame trajectory is this far below its start.
    pub fn operator_payout_m(&self) -> f64 {
        self.payout.pos_m
    }

    /// Hanging, landed or lifting off ([`landing`]); the constant-tension law's set-point is
    /// [`landing::Mode::set_n`].
    pub fn mode(&self) -> landing::Mode {
        self.landing.mode
    }

    /// The constant-tension law's set-point, N (0 while the load hangs).
    pub fn tension_set_n(&self) -> f64 {
        self.landing.mode.set_n().unwrap_or(0.0)
    }

    /// The last operator's request taken or refused, with its tick.
    pub fn last_operation(&self) -> Option<operate::OpOutcome> {
        self.last_operation
    }

    pub fn with_mailbox(mut self, m: Mailbox<C>) -> Self {
        self.mailbox = Some(m);
        self
    }

    pub fn active(&self) -> usize {
        self.active
    }

    /// The controller running now.
    pub fn active_controller(&self) -> &C {
        &self.bank[self.active]
    }

    pub fn safe_state(&self) -> bool {
        self.safety.is_safe()
    }

    pub fn counters(&self) -> TaskCounters {
        TaskCounters {
            accounts: self.book.accounts,
            ..self.counters
        }
    }

    /// The processes the newest good heave and plant samples came from.
    fn origins(&self) -> [u32; 2] {
        [self.seen[0].origin, self.seen[1].origin]
    }

    pub fn last_change(&self) -> LastChange {
        self.last_change
    }

    /// One tick `k` (module docs): what the caller had for the heave and the plant this tick.
    #[inline]
    pub fn tick(&mut self, k: u64, heave: Input<HeaveIn>, plant: Input<PlantIn>) -> Command {
        // Ticks this task did not run (a late wake-up of its own process): a gap in its inputs.
        let skipped = self.last_k.map_or(0, |j| k.saturating_sub(j + 1));
        self.catch_up(k, skipped);
        self.last_k = Some(k);
        self.book.skipped(skipped);
        self.seen[0].see(&heave, |h| h.origin);
        self.seen[1].see(&plant, |p| p.origin);
        // A gap: nothing (or only an older sample) came for an input this tick.
        let late = |i: &Input<u64>| match i {
            Input::Missing => true,
            Input::Admitted(seq) => *seq != k,
            Input::Refused | Input::Invalid => false,
        };
        self.book
            .gap(late(&heave.map(|h| h.seq)) || late(&plant.map(|p| p.seq)));
        let (heave, plant) = (heave.admitted(), plant.admitted());
        if let Some(h) = heave {
            self.last_heave = Some(h);
        }
        if let Some(p) = plant {
            self.track_slope(&p);
            self.prev_plant = self.last_plant;
            self.last_plant = Some(p);
        }
        let missing = heave.is_none_or(|h| h.seq != k) || plant.is_none_or(|p| p.seq != k);
        self.counters.stale_inputs += u64::from(missing);
        let stale = self.stale_input(k);
        let change = self.take_change(k);
        let tripped = plant.and_then(|p| self.check_winch(k, &p));
        self.enter_safe(k, tripped.or(stale), skipped, plant.as_ref());
        // A trip, or the drive's watchdog on the newest plant sample, holds the safe state.
        let held =
            self.trip_holds(k, plant.as_ref()) || self.last_plant.is_some_and(|p| p.drive_watchdog);
        self.operate(k);
        // A resume primes the loops on the measured motion: on fresh samples only. (Resumed on
        // a plant sample 17 ticks old, as its process stalled, the realtime default run
        // extrapolated it and stepped the speed set-point by 75 rad/s to n_max.)
        let fresh = |s: Option<u64>| s.is_some_and(|seq| self.fresh(k, seq));
        let resumable = stale.is_none()
            && !held
            && fresh(self.last_heave.map(|h| h.seq))
            && fresh(self.last_plant.map(|p| p.seq));
        match (self.safety.is_safe(), self.last_heave, self.last_plant) {
            (false, Some(h), Some(p)) => self.run(k, h, p, change),
            (true, Some(h), Some(p)) if resumable => {
                self.resume(k, &h, &p);
                self.run(k, h, p, change)
            }
            (false, _, _) => self.hold(k, change),
            (true, _, _) => self.safe(k, change),
        }
    }

    /// Runs the active law through the `skipped` ticks before `k` that this task missed (a
    /// late wake-up of its own process), on the samples it had, carried to each tick: what its
    /// set-point buffer told the drive to play meanwhile, so its state and its last valve are
    /// the drive's again. Without it the law's observers and differentiators took the two
    /// ticks' motion as one tick's: the set-point jumped by up to 49 rad/s and the valve peaked
    /// 35 times higher than without gaps (issue 27, `ride_through.rs`). Only for a gap shorter
    /// than the ride-through while compensating (a longer one is a stall, and a resume). Cost:
    /// one of the plan's runs a tick caught up (the plan's 16 add ≈ 1.6 µs, `plan.rs`), at most
    /// `safe_after_ticks() − 1` of them; not measured on its own.
    #[inline]
    fn catch_up(&mut self, k: u64, skipped: u64) {
        if skipped == 0 || skipped >= self.cfg.safe_after_ticks() || self.safety.is_safe() {
            return;
        }
        // (The samples are as of the last tick run: not yet replaced by this tick's.)
        let (Some(h), Some(p)) = (self.last_heave, self.last_plant) else {
            return;
        };
        let mut states = self.laws();
        let mut valve = self.last_valve_a;
        for j in k - skipped..k {
            if let Some(cause) = self.stale_input(j) {
                // The ride-through ran out at tick `j`, while this task was not running: its
                // buffer took the safe state there (the valve ramped to neutral; the brake is
                // asked for by the first safe command, at `k`), so the task takes it too and
                // resumes at `k` on fresh samples, primed where the winch is. (Run on from the
                // loops' states of before the stall, the sea with the plant's samples lost for 22
                // ticks and the controller stalled over the last 8 of them gave a set-point step
                // of 12.9 rad/s and 0.20 mA.)
                (self.state, self.landing.law) = (states.bank, states.tension);
                let slew = self.cfg.envelope.valve_slew_a;
                self.last_valve_a = (j..k).fold(valve, |v, _| ramp_to_neutral(v, slew));
                self.safety = Safety::Safe {
                    brake_from: Some(k),
                    trip: None,
                    ramp_from: None,
                };
                self.book.enter(cause, self.origins());
                return;
            }
            self.advance_payout(j);
            let op = self.payout;
            match self.bridged_step(&mut states, j, &h, &p, valve, &op) {
                Some(o) => valve = o.valve_a,
                // (Left to tick `k`'s own run to find and count.)
                None => return,
            }
        }
        (self.state, self.landing.law) = (states.bank, states.tension);
        self.last_valve_a = valve;
    }

    /// Runs the active controller (applying a change first, if one is due).
    #[inline]
    fn run(&mut self, k: u64, h: HeaveIn, p: PlantIn, change: Option<Box<Change<C>>>) -> Command {
        self.counters.bridged_ticks += u64::from(h.seq != k || p.seq != k);
        let fresh = p.seq == k;
        let (h, p) = (bridged(&h, k), self.bridged_plant(&p, k));
        if fresh {
            self.land(k, &h, &p);
        }
        let (inputs, at_edge) = self.inputs_at(k, &h, &p);
        self.count_window(at_edge);
        let out = match (self.landed(), change) {
            (None, Some(c)) => {
                let (out, c, ack) = self.apply_change(k, c, &h, &p, &inputs);
                self.give_back(c, ack);
                out
            }
            (None, None) => self.bank[self.active].process(&mut self.state, &inputs),
            // Landed: a change of the bank takes effect, primed at lift-off.
            (Some((law, set_n)), c) => {
                if let Some(c) = c {
                    let (c, ack) = self.apply_without_inputs(k, c);
                    self.give_back(c, ack);
                }
                law.process(&mut self.landing.law, &inputs, set_n)
            }
        };
        if !(out.valve_a.is_finite()
            && out.winch_speed_ref_rad_s.is_finite()
            && out.piston_ref_m.is_finite())
        {
            self.counters.nonfinite_outputs += 1;
            self.latch_trip(k);
            self.book.enter(SafeCause::NonFiniteOutput, self.origins());
            return self.safe_command(k);
        }
        self.published(k, out, Some((h, p)))
    }

    /// The newest plant sample if it is fresh enough to close a loop on (younger than the
    /// staleness rule), for the winch envelope and the halt.
    #[inline]
    fn fresh_plant(&self, k: u64) -> Option<PlantIn> {
        self.last_plant.filter(|p| self.fresh(k, p.seq))
    }

    /// Whether a sample of tick `seq` is fresh enough at tick `k` to close a loop on, or to
    /// resume from: younger than the staleness rule (`stale_ticks`), where the ride-through
    /// only bridges.
    #[inline]
    fn fresh(&self, k: u64, seq: u64) -> bool {
        k.saturating_sub(seq) < self.cfg.stale_ticks.max(1)
    }

    /// The command for tick `k` from the controller's outputs, cut to the envelope.
    #[inline]
    fn published(
        &mut self,
        k: u64,
        out: ControlOutputs,
        from: Option<(HeaveIn, PlantIn)>,
    ) -> Command {
        let p = from.map(|(_, p)| p);
        let out = self.bounded(out, p.as_ref());
        Command {
            seq: k,
            valve_a: out.valve_a,
            winch_speed_ref_rad_s: out.winch_speed_ref_rad_s,
            piston_ref_m: out.piston_ref_m,
            brake_request: None,
            from,
        }
    }

    /// `out` cut to the winch's envelope on plant sample `p` (when there is one), then to the
    /// valve's, slewed from the last published valve current.
    #[inline]
    fn bounded(&mut self, mut out: ControlOutputs, p: Option<&PlantIn>) -> ControlOutputs {
        let mut winch_cut = false;
        if let Some(p) = p {
            (out.valve_a, winch_cut) = self.cfg.winch.bound(out.valve_a, p);
        }
        let (out, cut) = self.cfg.envelope.apply(out, self.last_valve_a);
        self.counters.envelope_cuts += u64::from(cut || winch_cut);
        self.counters.winch_cuts += u64::from(winch_cut);
        self.last_valve_a = out.valve_a;
        out
    }

    /// No inputs yet, but not for long (start-up grace): holds the primed output.
    fn hold(&mut self, k: u64, change: Option<Box<Change<C>>>) -> Command {
        if let Some(c) = change {
            let (c, ack) = self.apply_without_inputs(k, c);
            self.give_back(c, ack);
        }
        let out = self.bank[self.active].last_output(&self.state);
        self.published(k, out, None)
    }
}
