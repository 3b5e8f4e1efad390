//! The safe state: when the task takes it (a stale input, a trip of the winch's envelope, a
//! stall of its own, the drive's watchdog), what it commands meanwhile (the displacement held,
//! then the halt loop once the brake grips), and how it leaves it (at once after a short loss,
//! with the engagement's blend after the brake held).

use crate::{
    Change, Command, ControllerTask, HeaveIn, PlantIn, SafeCause, Stop, TICK_S, halt_valve,
    held_valve, ramp_to_neutral, stop_valve, winch,
};
use ahc_control::{ControlInputs, ControlOutputs, Law};

/// How long the controller takes to engage after its safe state, s. Resuming, the winch is where
/// the brake held it, the load `offset` (heave − payout) off its reference; the outer loop's
/// reference starts at the payout and reaches the heave along a quintic blend over this time,
/// so that the controller engages with a smooth ramp from where the winch is, never a step (a
/// heave that came back 0.7 m away after a loss of the MRU would otherwise be chased at full
/// speed). Peak added rate 1.875·offset/ENGAGE_S: 0.44 m/s for a 0.7 m offset, within the
/// winch's 0.5 m/s.
pub const ENGAGE_S: f64 = 3.0;

/// The quintic blend w(s) = 10s³ − 15s⁴ + 6s⁵ over [`ENGAGE_S`] from tick `from_k`, at tick
/// `k`: w, w' (1/s) and w'' (1/s²); `None` once it is complete. w, w' and w'' are 0 at s = 0
/// and w' and w'' again at s = 1, so what it blends starts and ends continuous to the second
/// derivative.
#[inline]
pub(crate) fn blend(from_k: u64, k: u64) -> Option<(f64, f64, f64)> {
    let s = (k.saturating_sub(from_k)) as f64 * TICK_S / ENGAGE_S;
    if s >= 1.0 {
        return None;
    }
    let w = s * s * s * (10.0 - 15.0 * s + 6.0 * s * s);
    let dw = 30.0 * s * s * (s - 1.0) * (s - 1.0) / ENGAGE_S;
    let ddw = 60.0 * s * (s - 1.0) * (2.0 * s - 1.0) / (ENGAGE_S * ENGAGE_S);
    Some((w, dw, ddw))
}

/// An engagement under way: from tick `from_k`, the load `offset_m` off its reference, m.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Engage {
    from_k: u64,
    offset_m: f64,
}

impl Engage {
    /// The reference at tick `k`: the heave less the part of the offset not yet taken up, with
    /// the rate and acceleration of the blend w(s) = 10s³ − 15s⁴ + 6s⁵ (s = elapsed / ENGAGE_S;
    /// w, w' and w'' are 0 at s = 0, so the start is continuous to the second derivative).
    /// `None` once the blend is complete.
    pub(crate) fn apply(&self, k: u64, inputs: &mut ControlInputs) -> Option<()> {
        let (w, dw, ddw) = blend(self.from_k, k)?;
        inputs.heave_m -= self.offset_m * (1.0 - w);
        inputs.heave_rate_m_s += self.offset_m * dw;
        inputs.heave_acc_m_s2 += self.offset_m * ddw;
        Some(())
    }
}

/// A trip of the winch's envelope holding the safe state: from tick `at_k`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct TripLatch {
    at_k: u64,
    /// Re-armed trips exhausted: held for the rest of the run.
    latched: bool,
}

/// The task's safe-state machine: compensating, or in the safe state with what it needs to know
/// to command it and to leave it. (An engagement's blend after it is the task's `engage`: it
/// runs on while compensating, and through a short loss inside it.)
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub(crate) enum Safety {
    /// The law runs.
    #[default]
    Compensating,
    /// The brake asked for, the valve held, then halting ([`ControllerTask::safe_command`]).
    Safe {
        /// The tick the brake was first asked for in it: by the task's first safe command, or by
        /// the drive's watchdog while the task did not run. Whether it has gripped decides how
        /// the task resumes ([`ControllerTask::resume`]).
        brake_from: Option<u64>,
        /// A trip of the winch's envelope holding it ([`ControllerTask::trip_holds`]).
        trip: Option<TripLatch>,
        /// The drum's speed where a lost input's stop ramp began (the short-loss window's end,
        /// on the task's newest plant sample), rad/s ([`winch::WinchEnvelope::stop_aim`]).
        ramp_from: Option<f64>,
    },
}

impl Safety {
    pub(crate) fn is_safe(&self) -> bool {
        matches!(self, Self::Safe { .. })
    }

    /// Into the safe state; in it already, as it is.
    fn enter(&mut self) {
        if !self.is_safe() {
            *self = Self::Safe {
                brake_from: None,
                trip: None,
                ramp_from: None,
            };
        }
    }

    /// The tick the brake was first asked for in the safe state, if it has been.
    pub(crate) fn brake_from(&self) -> Option<u64> {
        match self {
            Self::Safe { brake_from, .. } => *brake_from,
            Self::Compensating => None,
        }
    }

    /// Where the stop's ramp began, if it has.
    fn ramp_from(&self) -> Option<f64> {
        match self {
            Self::Safe { ramp_from, .. } => *ramp_from,
            Self::Compensating => None,
        }
    }

    fn trip(&self) -> Option<TripLatch> {
        match self {
            Self::Safe { trip, .. } => *trip,
            Self::Compensating => None,
        }
    }
}

impl<C: Law> ControllerTask<C> {
    /// Starts in the safe state (a process restarted into a running group: the winch is on its
    /// brake, so the first fresh inputs prime the controller where it is).
    pub fn start_safe(&mut self) {
        self.landing.restarted = true;
        self.safety.enter();
        // This process is the peer that died.
        self.book.enter(SafeCause::DeadPeer, self.origins());
    }

    /// A peer is gone (lockstep: its sample will never come): the safe state, now.
    pub fn fail_safe(&mut self, k: u64) -> Command {
        self.safety.enter();
        self.book.enter(SafeCause::DeadPeer, self.origins());
        self.safe_command(k)
    }

    /// Whether tick `k` takes the safe state, and why, in this order: `cause` (a trip of the
    /// winch's envelope, then a stale input), a stall of this task past the ride-through
    /// (`skipped` ticks it did not run), the drive's watchdog on the fresh plant sample.
    #[inline]
    pub(crate) fn enter_safe(
        &mut self,
        k: u64,
        cause: Option<SafeCause>,
        skipped: u64,
        plant: Option<&PlantIn>,
    ) {
        if let Some(cause) = cause {
            self.safety.enter();
            self.book.enter(cause, self.origins());
            return;
        }
        if self.safety.is_safe() {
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
            self.book.enter(SafeCause::Stall, self.origins());
            // The drive's watchdog asked for the brake a ride-through after the last command.
            self.safety = Safety::Safe {
                brake_from: Some(k - skipped - 1 + self.cfg.safe_after_ticks()),
                trip: None,
                ramp_from: None,
            };
        } else if plant.is_some_and(|p| p.drive_watchdog) {
            // The drive braked on its own while this task ran (not for a stall of its own,
            // above): its commands are lost on the way, and the loops have been commanding a
            // winch that did not follow. (Unseen before, a 100 ms loss of the commands every
            // 2 s on the sea kicked the valve to 9.7 mA when the drive took them again, ζ −7.9
            // points.) The brake was asked for since the last sample without it.
            self.book.enter(SafeCause::DriveWatchdog, self.origins());
            self.safety = Safety::Safe {
                brake_from: Some(self.prev_plant.map_or(k, |q| q.seq)),
                trip: None,
                ramp_from: None,
            };
        }
    }

    /// The staleness rule: `Some(why)` when the newest good heave or plant sample is as old as
    /// the ride-through at tick `k` (a sample never received counts from the start).
    #[inline]
    pub(crate) fn stale_input(&self, k: u64) -> Option<SafeCause> {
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
    pub(crate) fn check_winch(&mut self, k: u64, p: &PlantIn) -> Option<SafeCause> {
        let trip = self.guard.check(&self.cfg.winch, p, self.last_valve_a)?;
        if self.safety.is_safe() {
            return None;
        }
        self.latch_trip(k);
        Some(SafeCause::from(trip))
    }

    /// A trip at tick `k` (the winch's envelope, or a law whose output is not finite): the safe
    /// state, held for [`winch::TRIP_HOLD_S`] at least, and for good after
    /// [`winch::TRIP_REARMS`] re-arms (a broken law is not re-engaged every tick).
    pub(crate) fn latch_trip(&mut self, k: u64) {
        self.trips += 1;
        self.safety = Safety::Safe {
            brake_from: self.safety.brake_from(),
            trip: Some(TripLatch {
                at_k: k,
                latched: self.trips > winch::TRIP_REARMS,
            }),
            ramp_from: self.safety.ramp_from(),
        };
    }

    /// Whether a trip still holds the safe state at tick `k`: for [`winch::TRIP_HOLD_S`] at
    /// least, then until a fresh plant sample shows the drum at rest (under 1 % of the governor's
    /// speed: a real speed sensor is never exactly 0) inside every limit; for good once the
    /// re-arms are spent.
    #[inline]
    pub(crate) fn trip_holds(&mut self, k: u64, plant: Option<&PlantIn>) -> bool {
        let Some(t) = self.safety.trip() else {
            return false;
        };
        let at_rest = 0.01 * self.cfg.winch.governor_rad_s;
        let settled = plant.is_some_and(|p| {
            p.seq == k && p.winch_speed_rad_s.abs() < at_rest && self.cfg.winch.within(p)
        });
        if t.latched || k < t.at_k + self.cfg.winch.hold_ticks || !settled {
            return true;
        }
        if let Safety::Safe { trip, .. } = &mut self.safety {
            *trip = None;
        }
        false
    }

    /// Safe state: a change still takes effect; the controller is primed when it resumes.
    pub(crate) fn safe(&mut self, k: u64, change: Option<Box<Change<C>>>) -> Command {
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
    pub(crate) fn safe_command(&mut self, k: u64) -> Command {
        let from = match &mut self.safety {
            Safety::Safe { brake_from, .. } => *brake_from.get_or_insert(k),
            Safety::Compensating => k,
        };
        let stopping = self.stopping(k, from);
        let neutral = ramp_to_neutral(self.last_valve_a, self.cfg.envelope.valve_slew_a);
        self.last_valve_a = match (self.fresh_plant(k), stopping) {
            (Some(p), Some(Stop::Halt)) => halt_valve(&self.cfg, &p, self.last_valve_a),
            (Some(p), Some(Stop::Ramp)) => {
                let since = k - (from + self.cfg.winch.brake_delay_ticks);
                let w0 = self.ramp_from(p.winch_speed_rad_s);
                stop_valve(&self.cfg, &p, w0, since, self.last_valve_a)
            }
            (Some(p), None) => held_valve(&self.cfg, &p, neutral, self.last_valve_a),
            (None, _) => neutral,
        };
        let (speed, piston) = self.safe_set_points(k, from);
        Command {
            seq: k,
            valve_a: self.last_valve_a,
            winch_speed_ref_rad_s: speed,
            piston_ref_m: piston,
            brake_request: Some(self.stop_kind()),
            from: None,
        }
    }

    /// Where the stop's ramp began: as set, else here at drum speed `omega`, rad/s.
    fn ramp_from(&mut self, omega: f64) -> f64 {
        match &mut self.safety {
            Safety::Safe { ramp_from, .. } => *ramp_from.get_or_insert(omega),
            Safety::Compensating => omega,
        }
    }

    /// How the safe state asks the drive to stop: at once after a trip of the winch's envelope,
    /// else (an input lost) the safe stop 1 after the short-loss window (`crate::drive`).
    #[inline]
    pub(crate) fn stop_kind(&self) -> Stop {
        match self.safety.trip() {
            Some(_) => Stop::Halt,
            None => Stop::Ramp,
        }
    }

    /// Whether, and how, the safe state's command at tick `k`, the brake asked for since tick
    /// `from`, stops the drum: after a trip at once, else once the short-loss window (the
    /// brake's delay) is over; before, the displacement is held (`None`).
    #[inline]
    pub(crate) fn stopping(&self, k: u64, from: u64) -> Option<Stop> {
        let kind = self.stop_kind();
        (kind == Stop::Halt || k >= from + self.cfg.winch.brake_delay_ticks).then_some(kind)
    }

    /// The safe state's set-points at tick `k`, the brake asked for since tick `from`, on the
    /// newest plant sample: the drum speed as it runs (held), the stop's ramp (from where it
    /// began, or from the newest sample's speed for a controller that has had none since: the
    /// drive runs the stop on its own sensors), or 0 (halting), rad/s; the piston where it
    /// is, m.
    #[inline]
    pub(crate) fn safe_set_points(&self, k: u64, from: u64) -> (f64, f64) {
        let window_end = from + self.cfg.winch.brake_delay_ticks;
        self.last_plant.map_or((0.0, 0.0), |p| {
            let w = p.winch_speed_rad_s;
            let speed = match self.stopping(k, from) {
                None => w,
                Some(Stop::Ramp) => {
                    let w0 = self.safety.ramp_from().unwrap_or(w);
                    self.cfg.winch.stop_aim(w0, k - window_end)
                }
                Some(Stop::Halt) => 0.0,
            };
            (speed, p.piston_m)
        })
    }

    /// Leaves the safe state: primes the active controller at the measured operating point,
    /// continuing from the valve applied last and the winch's current speed and piston position.
    ///
    /// How depends on whether the short-loss window (the brake's delay since it was asked for)
    /// is over:
    /// - it is (or a trip held the winch, or this process restarted): the drive has stopped the
    ///   drum or is slowing it (`crate::drive`'s safe stop 1), and the load is off its reference
    ///   by the motion of the loss; the reference is blended in over
    ///   [`ENGAGE_S`] from where the winch is, and the rates are taken as zero (the last two
    ///   samples' difference is the brake's stop, not a motion to follow: priming the ESOs with
    ///   it made the winch run away in a soak);
    /// - it has not (a short loss): the drum is still running as the held displacement drives
    ///   it, and the load has moved only by the loss; the law is primed on the measured motion
    ///   and compensates at once. With the blend after every short loss, stalls of 25-100 ms
    ///   every 2 s on the sea cost 1.6 points of ζ (the load held off for 3 s each time);
    ///   without, 0.02-0.04 points (`ride_through.rs`, `a_short_loss_costs_a_short_loss`).
    pub(crate) fn resume(&mut self, k: u64, h: &HeaveIn, p: &PlantIn) {
        self.rejoin(k, h, p);
        let braked = self
            .safety
            .brake_from()
            .is_none_or(|f| k >= f + self.cfg.winch.brake_delay_ticks);
        let outputs = ControlOutputs {
            valve_a: if braked { 0.0 } else { self.last_valve_a },
            winch_speed_ref_rad_s: p.winch_speed_rad_s,
            piston_ref_m: p.piston_m,
        };
        // (A short loss inside an engagement leaves it running: dropping it would step the
        // reference by the part of its offset not yet taken up.)
        if braked {
            let (reference, _) = self.reference(k, h, p, &self.payout);
            self.engage = Some(Engage {
                from_k: k,
                offset_m: reference.heave_m - p.payout_m,
            });
        }
        let mut op = self.operating_point(k, h, p, outputs);
        if braked {
            op.rates.winch_rad_s2 = 0.0;
            op.rates.piston_m_s = 0.0;
        }
        self.bank[self.active].prime(&mut self.state, &op);
        // Landed: the tension law takes the winch where the safe state left it.
        if let Some((law, set_n)) = self.landed() {
            law.prime(&mut self.landing.law, &op.inputs, set_n, &op.outputs);
        }
        self.safety = Safety::Compensating;
        self.book.leave(self.origins());
    }
}
