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

use ahc_control::{ControlInputs, ControlOutputs, Controller, Law, OperatingPoint};

pub mod account;
pub mod check;
pub mod drive;
pub mod fault;
pub mod plan;
pub mod winch;
pub use account::{Accounts, Input, STALL_BINS_TICKS, SafeCause};
use account::{Bookkeeper, InputSeen};
pub use drive::{Applied, BrakeCause, Drive, DriveState, SetPoint};
pub use plan::PLAN_TICKS;

/// The control period, s, and in ns: one tick constant for every process and the simulator.
pub const TICK_S: f64 = 1e-3;
pub const TICK_NS: u64 = 1_000_000;

/// The staleness rule's default, ticks (`stale_ticks` of a run file): a sample this old, or none
/// for this long, brings the safe state.
pub const DEFAULT_STALE_TICKS: u64 = 3;

/// The ride-through's default, s (`ride_through_s` of a run file, and `ahc sim`'s): on this
/// kind of VM a peer stalls for a few ms several times a minute (BENCHMARKS.md); a drive or PLC
/// bridges a late set-point for tens of ms before its watchdog acts.
pub const DEFAULT_RIDE_THROUGH_TICKS: u64 = 20;
pub const DEFAULT_RIDE_THROUGH_S: f64 = DEFAULT_RIDE_THROUGH_TICKS as f64 * TICK_S;

/// How long the controller takes to engage after its safe state, s. Resuming, the winch is where
/// the brake held it, the load `offset` (heave − payout) off its reference; the outer loop's
/// reference starts at the payout and reaches the heave along a quintic blend over this time,
/// so that the controller engages with a smooth ramp from where the winch is, never a step (a
/// heave that came back 0.7 m away after a loss of the MRU would otherwise be chased at full
/// speed). Peak added rate 1.875·offset/ENGAGE_S: 0.44 m/s for a 0.7 m offset, within the
/// winch's 0.5 m/s.
pub const ENGAGE_S: f64 = 3.0;

/// The weight of each new difference in the smoothed plant slopes ([`ControllerTask`]'s
/// bridging): about a 5-tick average.
const SLOPE_WEIGHT: f64 = 0.2;

/// An engagement under way: from tick `from_k`, the load `offset_m` off its reference, m.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Engage {
    from_k: u64,
    offset_m: f64,
}

impl Engage {
    /// The reference at tick `k`: the heave less the part of the offset not yet taken up, with
    /// the rate and acceleration of the blend w(s) = 10s³ − 15s⁴ + 6s⁵ (s = elapsed / ENGAGE_S;
    /// w, w' and w'' are 0 at s = 0, so the start is continuous to the second derivative).
    /// `None` once the blend is complete.
    fn apply(&self, k: u64, inputs: &mut ControlInputs) -> Option<()> {
        let s = (k.saturating_sub(self.from_k)) as f64 * TICK_S / ENGAGE_S;
        if s >= 1.0 {
            return None;
        }
        let w = s * s * s * (10.0 - 15.0 * s + 6.0 * s * s);
        let dw = 30.0 * s * s * (s - 1.0) * (s - 1.0) / ENGAGE_S;
        let ddw = 60.0 * s * (s - 1.0) * (2.0 * s - 1.0) / (ENGAGE_S * ENGAGE_S);
        inputs.heave_m -= self.offset_m * (1.0 - w);
        inputs.heave_rate_m_s += self.offset_m * dw;
        inputs.heave_acc_m_s2 += self.offset_m * ddw;
        Some(())
    }
}

/// A heave sample fit to control from: m positive up, m/s, m/s².
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct HeaveIn {
    /// The tick it belongs to.
    pub seq: u64,
    /// When it was published, ns on the caller's clock (0 in simulation); carried, not used.
    pub t_ns: u64,
    pub heave_m: f64,
    pub rate_m_s: f64,
    pub acc_m_s2: f64,
    /// The process it came from (its pid; 0 in simulation): a gap after which the samples come
    /// from another process was a dead peer, restarted.
    pub origin: u32,
}

/// The winch's sensors at a tick: payout m (positive paying out), winch speed rad/s (positive
/// hauling in), control piston m.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PlantIn {
    pub seq: u64,
    /// As [`HeaveIn::t_ns`].
    pub t_ns: u64,
    pub payout_m: f64,
    pub winch_speed_rad_s: f64,
    pub piston_m: f64,
    /// Rope tension, N (the winch envelope's slack and overload limits, [`winch`]).
    pub tension_n: f64,
    /// The drive's own watchdog had the brake applied over the tick before this sample
    /// ([`BrakeCause::NoCommand`]: no fresh command reached it for the ride-through).
    pub drive_watchdog: bool,
    /// As [`HeaveIn::origin`].
    pub origin: u32,
}

impl PlantIn {
    /// The sample of tick `seq` from the plant's sensor view (simulation, the drive's own
    /// sensors; in real time the `plant` topic carries the same fields).
    pub fn sensed(seq: u64, y: &ahc_plant::PlantOutputs) -> Self {
        Self {
            seq,
            t_ns: 0,
            payout_m: y.payout_m,
            winch_speed_rad_s: y.winch_speed_rad_s,
            piston_m: y.piston_m,
            tension_n: y.tension_n,
            drive_watchdog: false,
            origin: 0,
        }
    }
}

/// What the task commands for a tick.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Command {
    pub seq: u64,
    /// Servo-valve current, A (0 in the safe state).
    pub valve_a: f64,
    pub winch_speed_ref_rad_s: f64,
    pub piston_ref_m: f64,
    pub brake_request: bool,
    /// The heave and plant samples the command was computed from (`None`: held or safe state).
    pub from: Option<(HeaveIn, PlantIn)>,
}

/// A change, built off the real-time thread.
#[derive(Debug)]
pub struct Change<C = Controller> {
    /// Identifies the reply.
    pub id: u64,
    pub requester: Requester,
    /// Index in the bank.
    pub target: usize,
    /// `Some`: replaces `bank[target]` (a retune); afterwards it holds the replaced controller.
    pub replacement: Option<C>,
}

/// Who asked for a change.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[repr(u32)]
pub enum Requester {
    #[default]
    Schedule = 1,
    Operator = 2,
}

/// What a change was.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[repr(u32)]
pub enum ChangeKind {
    #[default]
    None = 0,
    Switch = 1,
    Retune = 2,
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

/// The last change applied: tick, the controller it came from (for a retune, the one retuned),
/// valve bump A, kind, requester.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct LastChange {
    pub tick: u64,
    pub from: u32,
    pub bump_a: f64,
    pub kind: ChangeKind,
    pub requester: Requester,
}

/// Capacity of the change queues (a burst of requests beyond it is refused by the control thread).
pub const MAILBOX: usize = 16;

/// The real-time end of the wait-free queues to the control thread.
pub struct Mailbox<C = Controller> {
    pub changes: rtrb::Consumer<Box<Change<C>>>,
    pub returned: rtrb::Producer<Box<Change<C>>>,
    pub acks: rtrb::Producer<Ack>,
}

/// The control thread's end of the queues.
pub struct ControlEnd<C = Controller> {
    pub changes: rtrb::Producer<Box<Change<C>>>,
    pub returned: rtrb::Consumer<Box<Change<C>>>,
    pub acks: rtrb::Consumer<Ack>,
}

/// Creates the queues: the real-time end and the control thread's end.
pub fn mailbox<C>() -> (Mailbox<C>, ControlEnd<C>) {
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

/// A scripted change: at tick `tick`, switch to `bank[target]` or replace it by `replacement`.
#[derive(Debug, Clone, PartialEq)]
pub struct Scheduled<C = Controller> {
    pub tick: u64,
    pub target: usize,
    pub replacement: Option<C>,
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

/// The hard bounds of every command the task publishes, from the plant's limits: applied after the
/// control law, whatever a controller file or a retune says, so that nothing can widen them.
/// (A controller whose own limits exceed them is refused at load and at retune:
/// [`Envelope::admits`]; the clamp here is the last line, for a controller that misbehaves.)
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Envelope {
    /// The valve's rated current I_max, A: |valve| ≤ it.
    pub valve_a: f64,
    /// Largest change of the valve current in one tick, A. A servo valve of this size goes from
    /// neutral to full opening in about [`Envelope::VALVE_FULL_SCALE_S`]; commanding faster only
    /// excites it. (The shipped controllers use at most 0.5 % of this on the sea and 2.4 % on the
    /// paper's step, measured.) The safe state ramps to neutral at this rate too.
    pub valve_slew_a: f64,
    /// The winch speed set-point, rad/s: |ref| ≤ the motor's top speed n_max.
    pub winch_speed_rad_s: f64,
    /// The piston set-point, m: |ref| ≤ the stroke at full displacement x_gmax.
    pub piston_m: f64,
}

/// A controller whose own limits are wider than the plant's.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
#[error("{loop_name}.limit = {limit} exceeds the plant's {what} ({bound})")]
pub struct EnvelopeError {
    pub loop_name: &'static str,
    pub limit: f64,
    pub what: &'static str,
    pub bound: f64,
}

impl Envelope {
    /// Neutral to full opening, s: the step response of a servo valve of this size (5-10 ms).
    pub const VALVE_FULL_SCALE_S: f64 = 0.005;

    pub fn for_plant(p: &ahc_plant::PlantParams) -> Self {
        Self {
            valve_a: p.i_max_a,
            valve_slew_a: p.i_max_a * TICK_S / Self::VALVE_FULL_SCALE_S,
            winch_speed_rad_s: p.omega_max_rad_s(),
            piston_m: p.x_gmax_m,
        }
    }

    /// Whether the controller's own output limits lie within the envelope (a relative margin of
    /// 1e-4 for limits written out in decimal: `69.534` for n_max = 69.5339… rad/s; the clamp
    /// itself is exact).
    pub fn admits(&self, c: &impl Law) -> Result<(), EnvelopeError> {
        let [outer, middle, inner] = c.output_limits();
        let checks = [
            (
                "outer",
                outer,
                "top winch speed n_max, rad/s",
                self.winch_speed_rad_s,
            ),
            ("middle", middle, "piston stroke x_gmax, m", self.piston_m),
            ("inner", inner, "rated valve current I_max, A", self.valve_a),
        ];
        for (loop_name, limit, what, bound) in checks {
            if limit > bound * (1.0 + 1e-4) {
                return Err(EnvelopeError {
                    loop_name,
                    limit,
                    what,
                    bound,
                });
            }
        }
        Ok(())
    }

    /// `out` within the bounds, the valve current slewed from `last_valve_a`; and whether
    /// anything had to be cut.
    #[inline]
    pub fn apply(&self, out: ControlOutputs, last_valve_a: f64) -> (ControlOutputs, bool) {
        let slew = (
            last_valve_a - self.valve_slew_a,
            last_valve_a + self.valve_slew_a,
        );
        let valve = out
            .valve_a
            .clamp(-self.valve_a, self.valve_a)
            .clamp(slew.0, slew.1);
        let speed = out
            .winch_speed_ref_rad_s
            .clamp(-self.winch_speed_rad_s, self.winch_speed_rad_s);
        let piston = out.piston_ref_m.clamp(-self.piston_m, self.piston_m);
        let cut = valve != out.valve_a
            || speed != out.winch_speed_ref_rad_s
            || piston != out.piston_ref_m;
        let out = ControlOutputs {
            valve_a: valve,
            winch_speed_ref_rad_s: speed,
            piston_ref_m: piston,
        };
        (out, cut)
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
    safe_state: bool,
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
    /// The winch envelope's trips, and the trip holding the safe state now.
    guard: winch::Guard,
    trip: Option<TripLatch>,
    /// Trips so far (after [`winch::TRIP_REARMS`] the safe state latches for the run).
    trips: u32,
    /// The reference was at the compensation window's edge last tick.
    at_window_edge: bool,
    /// The tick the brake was first asked for in this safe state: by the task
    /// ([`Self::safe_command`]: it holds, then halts), or by the drive's watchdog while the task
    /// did not run. Whether it has gripped decides how the task resumes ([`Self::resume`]).
    safe_from: Option<u64>,
}

/// A trip of the winch's envelope holding the safe state: from tick `at_k`.
#[derive(Debug, Clone, Copy, PartialEq)]
struct TripLatch {
    at_k: u64,
    /// Re-armed trips exhausted: held for the rest of the run.
    latched: bool,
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
            safe_state: false,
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
            trip: None,
            trips: 0,
            at_window_edge: false,
            safe_from: None,
        }
    }

    pub fn with_mailbox(mut self, m: Mailbox<C>) -> Self {
        self.mailbox = Some(m);
        self
    }

    /// Starts in the safe state (a process restarted into a running group: the winch is on its
    /// brake, so the first fresh inputs prime the controller where it is).
    pub fn start_safe(&mut self) {
        self.safe_state = true;
        // This process is the peer that died.
        self.book.enter(SafeCause::DeadPeer, self.origins());
    }

    pub fn active(&self) -> usize {
        self.active
    }

    /// The controller running now.
    pub fn active_controller(&self) -> &C {
        &self.bank[self.active]
    }

    /// A peer is gone (lockstep: its sample will never come): the safe state, now.
    pub fn fail_safe(&mut self, k: u64) -> Command {
        self.safe_state = true;
        self.book.enter(SafeCause::DeadPeer, self.origins());
        self.safe_command(k)
    }

    pub fn safe_state(&self) -> bool {
        self.safe_state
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
        match (self.safe_state, self.last_heave, self.last_plant) {
            (false, Some(h), Some(p)) => self.run(k, h, p, change),
            (true, Some(h), Some(p)) if stale.is_none() && !held => {
                self.resume(k, &h, &p);
                self.run(k, h, p, change)
            }
            (false, _, _) => self.hold(k, change),
            (true, _, _) => self.safe(k, change),
        }
    }

    /// Whether tick `k` takes the safe state, and why, in this order: `cause` (a trip of the
    /// winch's envelope, then a stale input), a stall of this task past the ride-through
    /// (`skipped` ticks it did not run), the drive's watchdog on the fresh plant sample.
    #[inline]
    fn enter_safe(
        &mut self,
        k: u64,
        cause: Option<SafeCause>,
        skipped: u64,
        plant: Option<&PlantIn>,
    ) {
        if let Some(cause) = cause {
            self.safe_state = true;
            self.book.enter(cause, self.origins());
            return;
        }
        if self.safe_state {
            return;
        }
        if skipped >= self.cfg.safe_after_ticks() {
            // Not run for the ride-through: the drive has braked meanwhile (`drive`), and the
            // loops' states are that many ticks old. Carrying on from them after a host freeze
            // (a freeze of the whole VM: the first samples after it are fresh) threw the load
            // 60 mm off after 80 ms and 180 mm after 120 ms, where a resume keeps it within
            // 5 mm of an undisturbed run (`ride_through.rs`, `the_group_comes_back_from_a_host_freeze`).
            // So an episode, and a resume on the fresh samples once the drive has this task's
            // commands again (its plant samples no longer say its watchdog braked).
            self.safe_state = true;
            self.book.enter(SafeCause::Stall, self.origins());
            // The drive's watchdog asked for the brake a ride-through after the last command.
            self.safe_from = Some(k - skipped - 1 + self.cfg.safe_after_ticks());
        } else if plant.is_some_and(|p| p.drive_watchdog) {
            // The drive braked on its own while this task ran (not for a stall of its own,
            // above): its commands are lost on the way, and the loops have been commanding a
            // winch that did not follow. (Unseen before, a 100 ms loss of the commands every
            // 2 s on the sea kicked the valve to 9.7 mA when the drive took them again, ζ −7.9
            // points.) The brake was asked for since the last sample without it.
            self.safe_state = true;
            self.book.enter(SafeCause::DriveWatchdog, self.origins());
            self.safe_from = Some(self.prev_plant.map_or(k, |q| q.seq));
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
        if skipped == 0 || skipped >= self.cfg.safe_after_ticks() || self.safe_state {
            return;
        }
        // (The samples are as of the last tick run: not yet replaced by this tick's.)
        let (Some(h), Some(p)) = (self.last_heave, self.last_plant) else {
            return;
        };
        let mut state = self.state;
        let (mut valve, limit) = (self.last_valve_a, self.cfg.safe_after_ticks());
        for j in k - skipped..k {
            let age = |seq: u64| j.saturating_sub(seq);
            if age(h.seq) >= limit || age(p.seq) >= limit {
                return;
            }
            match self.bridged_step(&self.bank[self.active], &mut state, j, &h, &p, valve) {
                Some(v) => valve = v,
                // (Left to tick `k`'s own run to find and count.)
                None => return,
            }
        }
        self.state = state;
        self.last_valve_a = valve;
    }

    /// The staleness rule: `Some(why)` when the newest good heave or plant sample is as old as
    /// the ride-through at tick `k` (a sample never received counts from the start).
    #[inline]
    fn stale_input(&self, k: u64) -> Option<SafeCause> {
        let age = |seq: Option<u64>| seq.map_or(k + 1, |s| k.saturating_sub(s));
        let limit = self.cfg.safe_after_ticks();
        if age(self.last_heave.map(|h| h.seq)) >= limit {
            Some(self.seen[0].cause())
        } else if age(self.last_plant.map(|p| p.seq)) >= limit {
            Some(self.seen[1].cause())
        } else {
            None
        }
    }

    /// The winch's envelope on a fresh plant sample (issue 25): `Some(cause)` when a limit has
    /// tripped now, outside the safe state. (In the safe state the halt loop has the winch.)
    #[inline]
    fn check_winch(&mut self, k: u64, p: &PlantIn) -> Option<SafeCause> {
        let trip = self.guard.check(&self.cfg.winch, p, self.last_valve_a)?;
        if self.safe_state {
            return None;
        }
        self.latch_trip(k);
        Some(SafeCause::of_trip(trip))
    }

    /// A trip at tick `k` (the winch's envelope, or a law whose output is not finite): the safe
    /// state is held for [`winch::TRIP_HOLD_S`] at least, and for good after
    /// [`winch::TRIP_REARMS`] re-arms (a broken law is not re-engaged every tick).
    fn latch_trip(&mut self, k: u64) {
        self.trips += 1;
        self.trip = Some(TripLatch {
            at_k: k,
            latched: self.trips > winch::TRIP_REARMS,
        });
    }

    /// Whether a trip still holds the safe state at tick `k`: for [`winch::TRIP_HOLD_S`] at
    /// least, then until a fresh plant sample shows the drum at rest (under 1 % of the governor's
    /// speed: a real speed sensor is never exactly 0) inside every limit; for good once the
    /// re-arms are spent.
    #[inline]
    fn trip_holds(&mut self, k: u64, plant: Option<&PlantIn>) -> bool {
        let Some(t) = self.trip else {
            return false;
        };
        let at_rest = 0.01 * self.cfg.winch.governor_rad_s;
        let settled = plant.is_some_and(|p| {
            p.seq == k && p.winch_speed_rad_s.abs() < at_rest && self.cfg.winch.within(p)
        });
        if t.latched || k < t.at_k + self.cfg.winch.hold_ticks || !settled {
            return true;
        }
        self.trip = None;
        false
    }

    /// Runs the active controller (applying a change first, if one is due).
    #[inline]
    fn run(&mut self, k: u64, h: HeaveIn, p: PlantIn, change: Option<Box<Change<C>>>) -> Command {
        self.counters.bridged_ticks += u64::from(h.seq != k || p.seq != k);
        let (h, p) = (bridged(&h, k), self.bridged_plant(&p, k));
        let (inputs, at_edge) = self.inputs_at(k, &h, &p);
        self.count_window(at_edge);
        let out = match change {
            Some(c) => {
                let (out, c, ack) = self.apply_change(k, c, &h, &p, &inputs);
                self.give_back(c, ack);
                out
            }
            None => self.bank[self.active].process(&mut self.state, &inputs),
        };
        if !(out.valve_a.is_finite()
            && out.winch_speed_ref_rad_s.is_finite()
            && out.piston_ref_m.is_finite())
        {
            self.counters.nonfinite_outputs += 1;
            self.safe_state = true;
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
        self.last_plant
            .filter(|p| k.saturating_sub(p.seq) < self.cfg.stale_ticks.max(1))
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
            brake_request: false,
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

    /// Safe state: a change still takes effect; the controller is primed when it resumes.
    fn safe(&mut self, k: u64, change: Option<Box<Change<C>>>) -> Command {
        if let Some(c) = change {
            let (c, ack) = self.apply_without_inputs(k, c);
            self.give_back(c, ack);
        }
        self.safe_command(k)
    }

    /// The safe state's command: the brake asked for, and the valve, at the envelope's slew (a
    /// step would jerk the piston), on a fresh plant sample:
    /// - after a trip of the winch's envelope, or once the brake has gripped (its delay after
    ///   the safe state began): the winch's fixed halt loop (the drum stopped by the unit and
    ///   held at the displacement that carries the load; [`winch`] says why in that order);
    /// - before the brake grips, for an input lost: the displacement held (the valve ramped to
    ///   neutral) inside the winch's bounds. The governor keeps the drum under 1.03 n_max and
    ///   the tension floor the unit's torque within what the brake holds (|p_s D − (R/i) T|
    ///   ≤ 44 N·m against its 150), so holding is safe; and a short loss costs little: the drum
    ///   runs on as it was, where stopping it at once left the load to the ship for the loss
    ///   (a 50 ms freeze: peak 25.6 mm against 21.3 mm, `ride_through.rs`).
    ///
    /// With no fresh sample to close a loop on, ramped to neutral (the drive, which has the
    /// sensors, holds it to the bounds and runs the halt loop itself: [`drive`]).
    ///
    /// Its set-points say what the winch is made to do, on the newest plant sample: the drum
    /// speed as it runs (held) or 0 (halted), the piston where it is; not a 0 that the trace
    /// would show as a step of the set-point at each safe state (35 rad/s after a lost sample).
    #[inline]
    fn safe_command(&mut self, k: u64) -> Command {
        let from = *self.safe_from.get_or_insert(k);
        let gripped = k >= from + self.cfg.winch.brake_delay_ticks;
        let halting = gripped || self.trip.is_some();
        let neutral = ramp_to_neutral(self.last_valve_a, self.cfg.envelope.valve_slew_a);
        self.last_valve_a = match self.fresh_plant(k) {
            Some(p) if halting => halt_valve(&self.cfg, &p, self.last_valve_a),
            Some(p) => held_valve(&self.cfg, &p, neutral, self.last_valve_a),
            None => neutral,
        };
        let (speed, piston) = self.last_plant.map_or((0.0, 0.0), |p| {
            let speed = if halting { 0.0 } else { p.winch_speed_rad_s };
            (speed, p.piston_m)
        });
        Command {
            seq: k,
            valve_a: self.last_valve_a,
            winch_speed_ref_rad_s: speed,
            piston_ref_m: piston,
            brake_request: true,
            from: None,
        }
    }

    /// The controller's inputs at tick `k`: the samples', with the reference blended while an
    /// engagement is under way ([`ENGAGE_S`]) and held inside the compensation window (`true`:
    /// at its edge). Counts nothing: [`Self::run`] counts the window once a tick.
    #[inline]
    fn inputs_at(&mut self, k: u64, h: &HeaveIn, p: &PlantIn) -> (ControlInputs, bool) {
        let mut inputs = control_inputs(h, p);
        if let Some(e) = self.engage
            && e.apply(k, &mut inputs).is_none()
        {
            self.engage = None;
        }
        let at_edge = windowed(&mut inputs, self.cfg.window_m);
        (inputs, at_edge)
    }

    /// The compensation window's ticks at its edge, and an alarm each time the edge is reached.
    #[inline]
    fn count_window(&mut self, at_edge: bool) {
        self.counters.window_alarms += u64::from(at_edge && !self.at_window_edge);
        self.counters.window_ticks += u64::from(at_edge);
        self.at_window_edge = at_edge;
    }

    fn operating_point(
        &mut self,
        k: u64,
        h: &HeaveIn,
        p: &PlantIn,
        outputs: ControlOutputs,
    ) -> OperatingPoint {
        let (inputs, _) = self.inputs_at(k, h, p);
        let mut rates = self.rates(h, p);
        // The blend's own rate and acceleration are part of the reference's.
        rates.heave_m = inputs.heave_rate_m_s;
        rates.heave_rate_m_s = inputs.heave_acc_m_s2;
        OperatingPoint {
            inputs,
            rates,
            outputs,
        }
    }

    /// Rates of the inputs at a swap: heave rate and acceleration from the heave sample, payout
    /// rate from the drum speed, winch acceleration and piston velocity from the last two plant
    /// samples (if consecutive).
    fn rates(&self, h: &HeaveIn, p: &PlantIn) -> ControlInputs {
        let (dw, dx) = match self.prev_plant {
            Some(q) if q.seq + 1 == p.seq => (
                p.winch_speed_rad_s - q.winch_speed_rad_s,
                p.piston_m - q.piston_m,
            ),
            _ => (0.0, 0.0),
        };
        ControlInputs {
            heave_m: h.rate_m_s,
            heave_rate_m_s: h.acc_m_s2,
            heave_acc_m_s2: 0.0,
            payout_m: -self.cfg.rope_ratio * p.winch_speed_rad_s,
            winch_speed_rad_s: dw / TICK_S,
            piston_m: dx / TICK_S,
        }
    }

    /// The plant sample of an earlier tick carried to tick `k` (a gap being ridden through): the
    /// drum speed and the piston along their smoothed slopes ([`Self::track_slope`]), the
    /// payout along the drum speed (−rope_ratio·ω). Holding them instead made the loops wind up
    /// against a winch that seemed not to move: a drive playing the plan through 10-tick stalls
    /// then did worse than one holding the last command (the test
    /// `the_buffer_rides_through_a_controller_stall_better_than_holding`). The slope of the last
    /// two samples alone carries the hydraulic mode's ringing: over 15-19 ticks bridged back to
    /// back it stepped the set-point by up to 30.8 rad/s (`back_to_back_stalls_…`, 8.2 now).
    #[inline]
    fn bridged_plant(&self, p: &PlantIn, k: u64) -> PlantIn {
        if p.seq >= k {
            return *p;
        }
        let n = (k - p.seq) as f64;
        let [dw, dx] = self.slope;
        PlantIn {
            payout_m: p.payout_m
                - self.cfg.rope_ratio * n * TICK_S * (p.winch_speed_rad_s + 0.5 * n * dw),
            winch_speed_rad_s: p.winch_speed_rad_s + n * dw,
            piston_m: p.piston_m + n * dx,
            ..*p
        }
    }

    /// The drum speed's and the piston's change per tick, smoothed over the plant samples
    /// (each difference per tick between a sample and the one before it, averaged with
    /// weight [`SLOPE_WEIGHT`]; 0.1-0.3 did alike on the back-to-back stalls, 0.05 lagged
    /// at 19 of 21 ticks, 0.5 let more ringing through).
    fn track_slope(&mut self, p: &PlantIn) {
        let Some(q) = self.last_plant.filter(|q| q.seq < p.seq) else {
            return;
        };
        let n = (p.seq - q.seq) as f64;
        let d = [
            (p.winch_speed_rad_s - q.winch_speed_rad_s) / n,
            (p.piston_m - q.piston_m) / n,
        ];
        for (s, d) in self.slope.iter_mut().zip(d) {
            *s += SLOPE_WEIGHT * (d - *s);
        }
    }

    /// Leaves the safe state: primes the active controller at the measured operating point,
    /// continuing from the valve applied last and the winch's current speed and piston position.
    ///
    /// How depends on whether the brake has gripped (its delay since it was asked for):
    /// - it has (or a trip held the winch, or this process restarted): the drum is at rest and
    ///   the load off its reference by the motion of the loss; the reference is blended in over
    ///   [`ENGAGE_S`] from where the winch is, and the rates are taken as zero (the last two
    ///   samples' difference is the brake's stop, not a motion to follow: priming the ESOs with
    ///   it made the winch run away in a soak);
    /// - it has not (a short loss): the drum is still running as the held displacement drives
    ///   it, and the load has moved only by the loss; the law is primed on the measured motion
    ///   and compensates at once. With the blend after every short loss, stalls of 25-100 ms
    ///   every 2 s on the sea cost 1.6 points of ζ (the load held off for 3 s each time);
    ///   without, 0.02-0.04 points (`ride_through.rs`, `a_short_loss_costs_a_short_loss`).
    fn resume(&mut self, k: u64, h: &HeaveIn, p: &PlantIn) {
        let braked = self
            .safe_from
            .is_none_or(|f| k >= f + self.cfg.winch.brake_delay_ticks);
        let outputs = ControlOutputs {
            valve_a: if braked { 0.0 } else { self.last_valve_a },
            winch_speed_ref_rad_s: p.winch_speed_rad_s,
            piston_ref_m: p.piston_m,
        };
        // (A short loss inside an engagement leaves it running: dropping it would step the
        // reference by the part of its offset not yet taken up.)
        if braked {
            self.engage = Some(Engage {
                from_k: k,
                offset_m: h.heave_m - p.payout_m,
            });
        }
        let mut op = self.operating_point(k, h, p, outputs);
        if braked {
            op.rates.winch_speed_rad_s = 0.0;
            op.rates.piston_m = 0.0;
        }
        self.bank[self.active].prime(&mut self.state, &op);
        self.safe_state = false;
        self.safe_from = None;
        self.book.leave(self.origins());
    }

    /// The next change due: the schedule's (by tick) first, else one from the mailbox.
    #[inline]
    fn take_change(&mut self, k: u64) -> Option<Box<Change<C>>> {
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
    fn give_back(&mut self, c: Box<Change<C>>, ack: Ack) {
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

    /// Checks a change and puts it in place (a switch of the active index, or the replacement
    /// swapped into the bank; the change then holds what it replaced). `Err` says why not.
    fn swap_in(&mut self, c: &mut Change<C>) -> Result<(), &'static str> {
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
    fn applied(&mut self, k: u64, c: &Change<C>, from: usize, bump_a: f64) -> Ack {
        let retune = c.replacement.is_some();
        self.counters.changes += 1;
        self.last_change = LastChange {
            tick: k,
            // For a retune `from` names the controller retuned.
            from: if retune { c.target } else { from } as u32,
            bump_a,
            kind: if retune {
                ChangeKind::Retune
            } else {
                ChangeKind::Switch
            },
            requester: c.requester,
        };
        Ack {
            id: c.id,
            tick: k,
            bump_a,
            refused: None,
        }
    }

    fn refusal(c: &Change<C>, k: u64, why: &'static str) -> Ack {
        Ack {
            id: c.id,
            tick: k,
            bump_a: 0.0,
            refused: Some(why),
        }
    }

    /// Applies a change at tick `k` with inputs: primes the incoming controller bumplessly and
    /// measures the bump. Returns its first output, the change (holding what it replaced) and the ack.
    fn apply_change(
        &mut self,
        k: u64,
        mut c: Box<Change<C>>,
        h: &HeaveIn,
        p: &PlantIn,
        inputs: &ControlInputs,
    ) -> (ControlOutputs, Box<Change<C>>, Ack) {
        let from = self.active;
        // What the outgoing controller applied last, and would command now (on a copy of its state).
        let applied = self.bank[from].last_output(&self.state);
        let mut shadow = self.state;
        let would = self.bank[from].process(&mut shadow, inputs);
        if let Err(why) = self.swap_in(&mut c) {
            let out = self.bank[from].process(&mut self.state, inputs);
            let ack = Self::refusal(&c, k, why);
            return (out, c, ack);
        }
        // (A retune of a controller that is not running needs no prime.)
        let primed = c.target == self.active;
        if primed {
            let op = self.operating_point(k, h, p, applied);
            self.bank[self.active].prime(&mut self.state, &op);
        }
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
    fn apply_without_inputs(&mut self, k: u64, mut c: Box<Change<C>>) -> (Box<Change<C>>, Ack) {
        let from = self.active;
        let held = self.bank[from].last_output(&self.state);
        if let Err(why) = self.swap_in(&mut c) {
            let ack = Self::refusal(&c, k, why);
            return (c, ack);
        }
        // Continue from what was held, at the operating point of the last good samples.
        if let (Some(h), Some(p)) = (self.last_heave, self.last_plant) {
            let op = self.operating_point(k, &h, &p, held);
            self.bank[self.active].prime(&mut self.state, &op);
        }
        let ack = self.applied(k, &c, from, 0.0);
        (c, ack)
    }
}

/// The controller's inputs from a heave and a plant sample.
#[inline]
pub fn control_inputs(h: &HeaveIn, p: &PlantIn) -> ControlInputs {
    ControlInputs {
        heave_m: h.heave_m,
        heave_rate_m_s: h.rate_m_s,
        heave_acc_m_s2: h.acc_m_s2,
        payout_m: p.payout_m,
        winch_speed_rad_s: p.winch_speed_rad_s,
        piston_m: p.piston_m,
    }
}

/// The compensation window (issue 25): a reference beyond ±`window_m` is held at the edge (its
/// rate and acceleration zero, so the loops hold the load there instead of chasing it); `true`
/// if it was.
#[inline]
fn windowed(inputs: &mut ControlInputs, window_m: f64) -> bool {
    if inputs.heave_m.abs() <= window_m {
        return false;
    }
    inputs.heave_m = inputs.heave_m.clamp(-window_m, window_m);
    inputs.heave_rate_m_s = 0.0;
    inputs.heave_acc_m_s2 = 0.0;
    true
}

/// `valve_a` (the held displacement's current) inside the winch's bounds and the valve's range
/// on plant sample `p`, slewed from `last_a`: the safe state's valve before the brake grips.
#[inline]
pub fn held_valve(cfg: &TaskConfig, p: &PlantIn, valve_a: f64, last_a: f64) -> f64 {
    let slew = cfg.envelope.valve_slew_a;
    cfg.winch
        .limit(valve_a, p)
        .clamp(last_a - slew, last_a + slew)
}

/// The halt loop's current on plant sample `p` ([`winch::WinchEnvelope::halt`]), slewed from
/// `last_a` at the envelope's slew: the safe state's valve, the task's and the drive's alike.
#[inline]
pub fn halt_valve(cfg: &TaskConfig, p: &PlantIn, last_a: f64) -> f64 {
    let slew = cfg.envelope.valve_slew_a;
    cfg.winch.halt(p).clamp(last_a - slew, last_a + slew)
}

/// `valve_a` one tick nearer neutral at the slew `slew_a` (A per tick): the safe state's valve
/// with no sensors to close the halt loop on.
#[inline]
pub fn ramp_to_neutral(valve_a: f64, slew_a: f64) -> f64 {
    valve_a - valve_a.clamp(-slew_a, slew_a)
}

/// The heave sample of an earlier tick carried to tick `k` (a gap being ridden through): its
/// position and rate extrapolated along its rate and acceleration (the same Taylor step as the
/// outer loop's prediction). The sample of tick `k` itself is returned as it is.
#[inline]
fn bridged(h: &HeaveIn, k: u64) -> HeaveIn {
    if h.seq >= k {
        return *h;
    }
    let dt = (k - h.seq) as f64 * TICK_S;
    HeaveIn {
        heave_m: h.heave_m + dt * (h.rate_m_s + 0.5 * dt * h.acc_m_s2),
        rate_m_s: h.rate_m_s + dt * h.acc_m_s2,
        ..*h
    }
}

/// The operating point at the plant's static equilibrium, where a run starts: nothing moves, the
/// middle loop holds the piston where the load is held, the inner loop holds the leakage current.
pub fn equilibrium_operating_point(plant: &ahc_plant::Plant) -> OperatingPoint {
    let y = plant.outputs(&plant.equilibrium());
    operating_point_at(plant, &y, plant.equilibrium_current_a())
}

/// The operating point of a winch that reads `y` with `valve_a` applied and a ship at rest: the
/// middle loop holds the piston and the outer loop the drum speed where they are, the payout
/// moves with the drum.
pub fn operating_point_at(
    plant: &ahc_plant::Plant,
    y: &ahc_plant::PlantOutputs,
    valve_a: f64,
) -> OperatingPoint {
    OperatingPoint {
        inputs: ControlInputs {
            heave_m: 0.0,
            heave_rate_m_s: 0.0,
            heave_acc_m_s2: 0.0,
            payout_m: y.payout_m,
            winch_speed_rad_s: y.winch_speed_rad_s,
            piston_m: y.piston_m,
        },
        rates: ControlInputs {
            payout_m: -plant.rope_ratio() * y.winch_speed_rad_s,
            ..ControlInputs::default()
        },
        outputs: ControlOutputs {
            valve_a,
            winch_speed_ref_rad_s: y.winch_speed_rad_s,
            piston_ref_m: y.piston_m,
        },
    }
}
