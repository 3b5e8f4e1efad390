//! The drive's side of the group (issue 12): what the actuator applies at each tick from the
//! newest good command it has, whether or not a new one came. plant-process stands in for the
//! drive and runs this for every tick it integrates, including the ticks a late wake-up of its
//! own makes it catch up on; the ride-through test runs the same code in closed loop.
//!
//! The rule, with `age` = ticks since the newest good command's tick (none yet: since the start):
//! - `age` < the ride-through (`TaskConfig::safe_after_ticks`): the command's current at its own
//!   tick, then its set-point buffer ([`crate::plan`]) entry by entry, then the buffer's last
//!   entry held: a drive with cyclic synchronous set-points bridging a late master;
//! - `age` ≥ the ride-through: the drive's watchdog, [`BrakeCause::NoCommand`], a stop
//!   ([`Stop::Ramp`], below) from the current ramped to neutral;
//! - a command that asks for the brake (the controller's safe state): [`BrakeCause::Requested`],
//!   a stop of the command's kind from its current;
//! - before the first command: the current that holds the load at rest (`hold_a`), no brake.
//!
//! A stop is the drive's safe stop 1 (`crate::winch`, "Why a lost input stops the drum
//! slowly"), on its own sensors. [`Stop::Ramp`]: for the short-loss window (the brake's delay)
//! the request's current (the displacement held, or the ramp to neutral of a controller with no
//! fresh plant sample) inside the winch's bounds, so that a loss that ends there resumes without
//! a stop; then the winch's stop loop, the drum slowed at a limited deceleration, and the brake
//! set once the drum is still or after the stop's time-out. [`Stop::Halt`] (a trip: the winch
//! outside its envelope, a drum that may be running away): the halt loop from the first tick
//! and the brake at once, its grip helping the unit. The brake stays set until a fresh command
//! without a request ends the stop. The drive runs the loops itself because the
//! controller may have no plant sample to run them on; with one, it commands the same current
//! (the same functions of the same sample). With no sensors handed in: the request's current
//! and the brake at once.
//!
//! Whatever the current, the drive cuts it to the winch's envelope on its own sensors
//! ([`crate::winch::WinchEnvelope::bound`]) and slews it: a command the controller already cut
//! the same way passes unchanged (the same bound and slew from the same current), so lockstep
//! stays equal to `ahc sim`; a buffer entry planned on an extrapolated sample, or a controller
//! that misbehaves, is held to the envelope on what the winch really does.
//!
//! Deadline: called once per integrated tick inside plant-process's 1 kHz loop; a few compares,
//! no allocation.

use crate::winch::WinchEnvelope;
use crate::{BrakeCause, PLAN_TICKS, PlantIn, Stop, TaskConfig, ramp_to_neutral};

/// A command as the drive keeps it: the valve current for tick `seq` and the buffer after it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SetPoint {
    pub seq: u64,
    /// Servo-valve current for tick `seq`, A.
    pub valve_a: f64,
    /// The currents for ticks `seq + 1 ..= seq + PLAN_TICKS`, A.
    pub plan_valve_a: [f64; PLAN_TICKS],
    /// The brake asked for, and how the drum is to be stopped first.
    pub brake_request: Option<Stop>,
}

impl SetPoint {
    /// The current this set-point gives for tick `k` (≥ `seq`): its own, a buffer entry, or the
    /// buffer's last entry past its end, A.
    #[inline]
    pub fn valve_at(&self, k: u64) -> f64 {
        match ahc_types::plan_entry(self.seq, k) {
            None => self.valve_a,
            Some(j) => self.plan_valve_a[j],
        }
    }
}

/// The drive's configuration (immutable for a run).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Drive {
    /// A command this many ticks old, or none for this long, sets the brake.
    pub safe_after_ticks: u64,
    /// The ramp to neutral, A per tick.
    pub slew_a: f64,
    /// The current before the first command, A (the plant's equilibrium current).
    pub hold_a: f64,
    /// The winch's envelope (bounds and the halt loop), as the task's.
    pub winch: WinchEnvelope,
}

/// The drive's state: the newest good command, the current applied last, the stop under way.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DriveState {
    pub last: Option<SetPoint>,
    pub applied_a: f64,
    pub stop: Option<StopState>,
}

/// A stop under way: since tick `from`; whether the brake has been set in it; the drum's speed
/// where its ramp began (the short-loss window's end, on the drive's sensors), rad/s.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StopState {
    pub from: u64,
    pub brake_set: bool,
    pub ramp_from_rad_s: Option<f64>,
}

/// What the drive applies for one tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Applied {
    /// Servo-valve current, A.
    pub valve_a: f64,
    /// `Some(why)`: the brake is asked for (a stop is under way).
    pub brake: Option<BrakeCause>,
    /// Whether the brake is set (the plant's `PlantInput::brake`): the stop's end.
    pub brake_set: bool,
}

impl Applied {
    /// What the winch gets while its drive is dead (plant-process down, `crate::fault`): the valve
    /// de-energised, the spring-applied brake; recorded as the watchdog's (no command reaches it).
    pub const DEAD: Self = Self {
        valve_a: 0.0,
        brake: Some(BrakeCause::NoCommand),
        brake_set: true,
    };
}

impl Drive {
    /// The group's ride-through and valve slew (`cfg`), holding `hold_a` until the first command.
    pub fn new(cfg: &TaskConfig, hold_a: f64) -> Self {
        Self {
            safe_after_ticks: cfg.safe_after_ticks(),
            slew_a: cfg.envelope.valve_slew_a,
            hold_a,
            winch: cfg.winch,
        }
    }

    /// `valve_a` cut to the winch's envelope on the drive's sensors `sensed` and to the valve's
    /// range, and slewed from `applied_a`, A (the task's order: the winch's bound, the range,
    /// the slew). Without the range, a band that called for more than the valve gives was
    /// applied as it was: 12 mA on the 10 mA valve (`envelope.rs`, once `ahc sim` ran the drive).
    #[inline]
    pub fn guard(&self, valve_a: f64, applied_a: f64, sensed: &PlantIn) -> f64 {
        self.winch
            .limit(valve_a, sensed)
            .clamp(applied_a - self.slew_a, applied_a + self.slew_a)
    }

    /// The stop's current, `since` ticks into it, from the request's current `asked_a`, slewed
    /// from `applied_a`, on `sensed` (module docs); `ramp_from` is where its ramp began, set
    /// here at the window's end, A.
    #[inline]
    fn stop_valve(
        &self,
        kind: Stop,
        since: u64,
        ramp_from: &mut Option<f64>,
        (asked_a, applied_a): (f64, f64),
        p: &PlantIn,
    ) -> f64 {
        let window = self.winch.brake_delay_ticks;
        let target = match kind {
            Stop::Halt => self.winch.halt(p),
            Stop::Ramp if since >= window => {
                let w0 = *ramp_from.get_or_insert(p.winch_speed_rad_s);
                self.winch.stop(p, w0, since - window)
            }
            Stop::Ramp => return self.guard(asked_a, applied_a, p),
        };
        target.clamp(applied_a - self.slew_a, applied_a + self.slew_a)
    }

    /// The halt loop on `sensed`, slewed from `applied_a`, A: what a drive that must stop now
    /// applies (lockstep's plant-process with no heave to integrate on), the brake set with it.
    #[inline]
    pub fn halt(&self, applied_a: f64, sensed: &PlantIn) -> f64 {
        self.stop_valve(Stop::Halt, 0, &mut None, (applied_a, applied_a), sensed)
    }

    /// Whether the stop sets the brake this tick, `since` ticks into it (module docs).
    #[inline]
    fn sets_brake(&self, kind: Stop, since: u64, sensed: Option<&PlantIn>) -> bool {
        let window = self.winch.brake_delay_ticks;
        kind == Stop::Halt
            || since >= self.winch.stop_timeout_ticks
            || sensed.is_none_or(|p| since >= window && self.winch.still(p))
    }

    pub fn state(&self) -> DriveState {
        DriveState {
            last: None,
            applied_a: self.hold_a,
            stop: None,
        }
    }

    /// Tick `k` (module docs): `fresh` is the newest good command received for it, if one came
    /// (an older one than the state's is ignored); `sensed` the winch's sensors at tick `k`.
    #[inline]
    pub fn tick(
        &self,
        s: &mut DriveState,
        k: u64,
        fresh: Option<SetPoint>,
        sensed: Option<&PlantIn>,
    ) -> Applied {
        if let Some(c) = fresh
            && s.last.is_none_or(|l| c.seq >= l.seq)
        {
            s.last = Some(c);
        }
        let age = s.last.map_or(k + 1, |c| k.saturating_sub(c.seq));
        let request = match s.last {
            _ if age >= self.safe_after_ticks => Some((
                BrakeCause::NoCommand,
                Stop::Ramp,
                ramp_to_neutral(s.applied_a, self.slew_a),
            )),
            Some(c) => c
                .brake_request
                .map(|kind| (BrakeCause::Requested, kind, c.valve_at(k))),
            None => None,
        };
        let applied = match (request, s.last) {
            (Some((cause, kind, asked_a)), _) => {
                let applied_a = s.applied_a;
                let stop = s.stop.get_or_insert(StopState {
                    from: k,
                    brake_set: false,
                    ramp_from_rad_s: None,
                });
                let since = k - stop.from;
                stop.brake_set |= self.sets_brake(kind, since, sensed);
                let ramp = &mut stop.ramp_from_rad_s;
                Applied {
                    valve_a: sensed.map_or(asked_a, |p| {
                        self.stop_valve(kind, since, ramp, (asked_a, applied_a), p)
                    }),
                    brake: Some(cause),
                    brake_set: stop.brake_set,
                }
            }
            (None, Some(c)) => Applied {
                valve_a: match sensed {
                    Some(p) => self.guard(c.valve_at(k), s.applied_a, p),
                    None => c.valve_at(k),
                },
                brake: None,
                brake_set: false,
            },
            (None, None) => Applied {
                valve_a: self.hold_a,
                brake: None,
                brake_set: false,
            },
        };
        if applied.brake.is_none() {
            s.stop = None;
        }
        s.applied_a = applied.valve_a;
        applied
    }

    /// Whether the state's newest command is tick `k`'s own (else the tick is bridged).
    #[inline]
    pub fn fresh_at(s: &DriveState, k: u64) -> bool {
        s.last.is_some_and(|c| c.seq == k)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use ahc_plant::Plant;

    fn drive() -> Drive {
        let plant = ahc_plant::Plant::new(ahc_plant::PlantParams::table2()).expect("table 2");
        Drive {
            safe_after_ticks: 20,
            slew_a: 0.1,
            hold_a: 0.25,
            winch: WinchEnvelope::for_plant(plant.params()),
        }
    }

    fn set_point(seq: u64, valve_a: f64) -> SetPoint {
        let mut plan_valve_a = [0.0; PLAN_TICKS];
        for (j, v) in plan_valve_a.iter_mut().enumerate() {
            *v = valve_a + 0.01 * (j + 1) as f64;
        }
        SetPoint {
            seq,
            valve_a,
            plan_valve_a,
            brake_request: None,
        }
    }

    #[test]
    fn plays_the_buffer_then_holds_its_end_then_brakes_and_ramps() {
        let d = drive();
        let mut s = d.state();
        let a = d.tick(&mut s, 0, None, None);
        assert_eq!((a.valve_a, a.brake), (0.25, None));
        let a = d.tick(&mut s, 1, Some(set_point(1, 0.5)), None);
        assert_eq!((a.valve_a, a.brake), (0.5, None));
        for k in 2..=17 {
            let a = d.tick(&mut s, k, None, None);
            assert!(
                (a.valve_a - (0.5 + 0.01 * (k - 1) as f64)).abs() < 1e-12,
                "{k}"
            );
            assert_eq!(a.brake, None);
        }
        // Past the buffer: its last entry, until the ride-through is up (age 20 at tick 21).
        for k in 18..=20 {
            assert!((d.tick(&mut s, k, None, None).valve_a - 0.66).abs() < 1e-12);
        }
        let mut v = 0.66;
        for k in 21..=30 {
            let a = d.tick(&mut s, k, None, None);
            v = (v - 0.1f64).max(0.0);
            assert!((a.valve_a - v).abs() < 1e-12, "{k}: {}", a.valve_a);
            assert_eq!(a.brake, Some(BrakeCause::NoCommand));
        }
        // A fresh command releases the brake at once; an older one is ignored.
        let a = d.tick(&mut s, 31, Some(set_point(31, -0.2)), None);
        assert_eq!((a.valve_a, a.brake), (-0.2, None));
        let a = d.tick(&mut s, 32, Some(set_point(5, 0.9)), None);
        assert!((a.valve_a - (-0.19)).abs() < 1e-12);
    }

    #[test]
    fn a_command_asking_for_the_brake_gets_it_with_its_own_current() {
        let d = drive();
        let mut s = d.state();
        let mut c = set_point(3, 0.05);
        c.brake_request = Some(Stop::Ramp);
        let a = d.tick(&mut s, 3, Some(c), None);
        assert_eq!((a.valve_a, a.brake), (0.05, Some(BrakeCause::Requested)));
        // With no sensors to tell the drum's speed, the brake is set at once.
        assert!(a.brake_set);
    }

    #[test]
    fn with_no_command_at_all_the_watchdog_acts_after_the_ride_through() {
        let d = drive();
        let mut s = d.state();
        for k in 0..19 {
            assert_eq!(d.tick(&mut s, k, None, None).brake, None, "{k}");
        }
        assert_eq!(
            d.tick(&mut s, 19, None, None).brake,
            Some(BrakeCause::NoCommand)
        );
    }

    #[test]
    fn a_set_point_plays_its_buffer_then_holds_its_last_entry() {
        let mut plan = [0.0; PLAN_TICKS];
        for (j, v) in plan.iter_mut().enumerate() {
            *v = 1e-4 * (j + 1) as f64;
        }
        let c = SetPoint {
            seq: 100,
            valve_a: 5e-5,
            plan_valve_a: plan,
            brake_request: None,
        };
        assert_eq!(c.valve_at(100), 5e-5);
        assert_eq!(c.valve_at(101), 1e-4);
        assert_eq!(c.valve_at(116), plan[15]);
        assert_eq!(c.valve_at(500), plan[15]);
    }

    /// The Table 2 winch with its run's drive (the real slew and ride-through), the drum paying
    /// out at `omega` rad/s with the rope moving with it.
    fn winch_at(omega: f64) -> (Plant, Drive, ahc_plant::PlantState) {
        let plant = Plant::new(ahc_plant::PlantParams::table2()).expect("table 2");
        let cfg = TaskConfig::for_plant(&plant, crate::DEFAULT_STALE_TICKS);
        let d = Drive::new(&cfg, plant.equilibrium_current_a());
        let mut x = plant.equilibrium();
        x.omega = omega;
        x.s_dot = -plant.rope_ratio() * omega;
        (plant, d, x)
    }

    /// What a stop of `kind` asked for at tick 0 (the controller holding the current that
    /// carries the load) does to the drum at 13 rad/s over 3 s, no heave: the tick the brake was
    /// set, the tick the drum first stood still, and the rope's tension range, N.
    fn stop_from_speed(kind: Stop) -> (u64, u64, f64, f64) {
        let (plant, d, mut x) = winch_at(-13.0);
        let eq = plant.equilibrium_current_a();
        let mut s = d.state();
        let (mut set_at, mut still_at, mut t_lo, mut t_hi) = (None, None, f64::MAX, f64::MIN);
        for k in 0..3000u64 {
            let p = PlantIn::sensed(k, &plant.outputs(&x));
            let c = SetPoint {
                seq: k,
                valve_a: eq,
                plan_valve_a: [eq; PLAN_TICKS],
                brake_request: Some(kind),
            };
            let a = d.tick(&mut s, k, Some(c), Some(&p));
            if a.brake_set && set_at.is_none() {
                set_at = Some(k);
                let at = p.winch_speed_rad_s;
                assert!(kind == Stop::Halt || d.winch.still(&p), "set at {at} rad/s");
            }
            if x.omega.abs() < 1e-9 && still_at.is_none() {
                still_at = Some(k);
            }
            (t_lo, t_hi) = (t_lo.min(p.tension_n), t_hi.max(p.tension_n));
            let u = ahc_plant::PlantInput {
                valve_a: a.valve_a,
                brake: a.brake_set,
                ..Default::default()
            };
            plant.step(&mut x, &u, crate::TICK_S, 10);
        }
        let (set, still) = (set_at.expect("brake set"), still_at.expect("drum at rest"));
        (set, still, t_lo, t_hi)
    }

    /// Issue 27: a lost input's stop (a safe stop 1) holds the displacement for the short-loss
    /// window, slows the drum at about its limited deceleration and sets the brake only once it
    /// is still; the rope's tension moves by a fraction of what the halt at once gives it.
    #[test]
    fn a_lost_input_slows_the_drum_then_brakes_it_still() {
        let window = winch_at(0.0).1.winch.brake_delay_ticks;
        let (set, still, lo, hi) = stop_from_speed(Stop::Ramp);
        let (h_set, h_still, h_lo, h_hi) = stop_from_speed(Stop::Halt);
        println!(
            "ramp: brake set at {set}, still at {still}, tension {lo:.0}-{hi:.0} N; \
             halt: {h_set}, {h_still}, {h_lo:.0}-{h_hi:.0} N"
        );
        // 13 rad/s at 25 rad/s², taken up over 0.2 s: under 0.5 rad/s 0.6 s after the window
        // (measured 0.577 s; the halt at once stops it within the window).
        let slowing = (set - window) as f64 * crate::TICK_S;
        assert!((0.45..0.75).contains(&slowing), "{slowing} s");
        assert!(still >= set, "{still} {set}");
        assert_eq!(h_set, 0, "a trip's brake is set at once");
        assert!(
            hi - lo < 0.5 * (h_hi - h_lo),
            "{lo}-{hi} against {h_lo}-{h_hi}"
        );
    }

    /// A drum that does not slow (a unit that cannot hold it) gets the brake at the stop's
    /// time-out, not before; a fresh command without a request ends the stop and releases it.
    #[test]
    fn a_stop_sets_the_brake_at_its_time_out_and_a_fresh_command_releases_it() {
        let (plant, d, x) = winch_at(0.0);
        let y = plant.outputs(&x);
        let running = |k: u64| PlantIn {
            winch_speed_rad_s: -5.0,
            ..PlantIn::sensed(k, &y)
        };
        let mut s = d.state();
        let timeout = d.winch.stop_timeout_ticks;
        // No command at all: the watchdog's stop from the ride-through on.
        let from = d.safe_after_ticks - 1;
        for k in 0..from + timeout {
            let a = d.tick(&mut s, k, None, Some(&running(k)));
            assert!(!a.brake_set, "{k}");
        }
        let k = from + timeout;
        let a = d.tick(&mut s, k, None, Some(&running(k)));
        assert_eq!((a.brake, a.brake_set), (Some(BrakeCause::NoCommand), true));
        let a = d.tick(
            &mut s,
            k + 1,
            Some(set_point(k + 1, 0.0)),
            Some(&running(k)),
        );
        assert_eq!((a.brake, a.brake_set, s.stop), (None, false, None));
    }

    /// A trip's halt sets the brake at once; a lost input's stop, on a still drum, only after
    /// its short-loss window, so that a loss that ends there resumes without a stop.
    #[test]
    fn a_halt_brakes_at_once_a_ramp_after_its_window() {
        let (plant, d, x) = winch_at(0.0);
        let p = PlantIn::sensed(0, &plant.outputs(&x));
        let window = d.winch.brake_delay_ticks;
        for (kind, first) in [(Stop::Halt, 0), (Stop::Ramp, window)] {
            let mut s = d.state();
            for k in 0..=window {
                let mut c = set_point(k, plant.equilibrium_current_a());
                c.brake_request = Some(kind);
                let a = d.tick(&mut s, k, Some(c), Some(&p));
                assert_eq!(a.brake_set, k >= first, "{kind:?} {k}");
            }
        }
    }
}
