//! The operator's payout (issue 30): the load lowered or hoisted along an earth-frame trajectory
//! while the winch compensates. The operator asks for a speed or a wire-out; this module turns
//! each request into a payout profile `p(t)` (m, positive paying out, from the run's start) with
//! its rate and acceleration, and the task adds it to the outer loop's reference:
//! reference = heave (held inside the compensation window) + p. The load's earth-frame
//! trajectory is then `−p` below its start, and a run is scored against it.
//!
//! The profile (P1) moves `p` toward a target at most at the asked speed, accelerating and
//! braking at `acc_m_s2`: each tick the speed is slewed by `acc · h` toward
//! `v* = sign(e) · min(speed, √(2 acc |e|))` (e the distance to the target: the speed from which
//! the acceleration stops it there), and `p` advances by the mean of the two speeds. Within a
//! tick's travel of the target at a crawl it snaps to it and stops. A speed request is a target at the limit of
//! the wire-out range in its direction, so a lowering stops at the deepest allowed wire-out by
//! itself. `stop` brakes to rest at `acc`.
//!
//! Configuration ([`Operating`]) and state ([`Payout`]) apart, as the loops' are; the state is
//! `Copy` and a tick allocates nothing.

use crate::TICK_S;

/// What the operator asks (`ahc ctl lower|hoist|stop|goto`, `[[schedule]]`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum OpCommand {
    /// Pay out at this speed, m/s (> 0), until asked otherwise or the deepest wire-out.
    Lower(f64),
    /// Haul in at this speed, m/s (> 0), until asked otherwise or the shallowest wire-out.
    Hoist(f64),
    /// Come to rest.
    Stop,
    /// Go to this wire-out, m (the rope out below the sheave), at this speed, m/s (> 0).
    Goto(f64, f64),
    /// Compensate the heave again, the heave's part of the reference blended in over
    /// [`crate::ENGAGE_S`] from where the drum is.
    Engage,
    /// Stop compensating: the heave's part blended out over [`crate::ENGAGE_S`], then the drum
    /// held on the operator's trajectory alone (the load moves with the sheave).
    Disengage,
}

impl core::fmt::Display for OpCommand {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            OpCommand::Lower(v) => write!(f, "lower at {v} m/s"),
            OpCommand::Hoist(v) => write!(f, "hoist at {v} m/s"),
            OpCommand::Stop => write!(f, "stop"),
            OpCommand::Goto(d, v) => write!(f, "go to {d} m of wire at {v} m/s"),
            OpCommand::Engage => write!(f, "engage the compensation"),
            OpCommand::Disengage => write!(f, "disengage the compensation"),
        }
    }
}

impl OpCommand {
    /// The request as three numbers (a kind 1-6, a speed or a wire-out, a speed), for a topic's
    /// fixed layout; [`OpCommand::from_code`] reads it back.
    pub fn code(&self) -> (u32, f64, f64) {
        match *self {
            OpCommand::Lower(v) => (1, v, 0.0),
            OpCommand::Hoist(v) => (2, v, 0.0),
            OpCommand::Stop => (3, 0.0, 0.0),
            OpCommand::Goto(d, v) => (4, d, v),
            OpCommand::Engage => (5, 0.0, 0.0),
            OpCommand::Disengage => (6, 0.0, 0.0),
        }
    }

    /// The request of [`OpCommand::code`] (`None`: no request, kind 0, or not a kind).
    pub fn from_code(kind: u32, a: f64, b: f64) -> Option<Self> {
        Some(match kind {
            1 => OpCommand::Lower(a),
            2 => OpCommand::Hoist(a),
            3 => OpCommand::Stop,
            4 => OpCommand::Goto(a, b),
            5 => OpCommand::Engage,
            6 => OpCommand::Disengage,
            _ => return None,
        })
    }
}

/// Why an operator's request is refused, with the figures.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum OpRefusal {
    #[error(
        "a speed of {asked} m/s is past the operator's limit of {max} m/s (the rest of the winch's {rope_max} m/s is the compensation's)"
    )]
    TooFast { asked: f64, max: f64, rope_max: f64 },
    #[error("a speed must be > 0 (got {0}); `stop` stops")]
    NotPositive(f64),
    #[error(
        "a wire-out of {asked} m is outside [{min}, {max}] m (the sheave's clearance; the rope on the drum, the pull the winch holds at depth, the seabed)"
    )]
    OutOfRange { asked: f64, min: f64, max: f64 },
    #[error(
        "the winch is in its safe state: it takes no operator's motion until it compensates again"
    )]
    SafeState,
    #[error("not a finite number")]
    NonFinite,
    #[error("the compensation is {0} already")]
    Already(&'static str),
    #[error(
        "the load is landed and held at constant tension: `hoist` or a shallower `goto` lifts it off; lowering it further or disengaging is not taken"
    )]
    Landed,
}

/// Whether the heave is compensated, and the blend under way since the last engage or
/// disengage (module docs of [`crate::operate`]; `Copy`, the task's).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Compensation {
    pub engaged: bool,
    /// The tick the last engage or disengage took effect (`None`: engaged from the start).
    since_k: Option<u64>,
}

impl Default for Compensation {
    fn default() -> Self {
        Self {
            engaged: true,
            since_k: None,
        }
    }
}

impl Compensation {
    /// The heave's weight in the reference at tick `k` with its rates (1/s, 1/s²): 1 engaged,
    /// 0 disengaged, the quintic blend between. `None` once fully engaged (the reference is the
    /// heave's, to the bit).
    #[inline]
    pub fn weight(&self, k: u64) -> Option<(f64, f64, f64)> {
        let blend = self.since_k.and_then(|from| crate::safe::blend(from, k));
        match (self.engaged, blend) {
            (true, None) => None,
            (false, None) => Some((0.0, 0.0, 0.0)),
            (true, Some(b)) => Some(b),
            (false, Some((w, dw, ddw))) => Some((1.0 - w, -dw, -ddw)),
        }
    }
}

/// The operator's limits, validated once (the configuration half of [`Payout`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Operating {
    /// The operator's top speed, m/s: the share of the winch's rope speed the compensation
    /// leaves.
    pub speed_max_m_s: f64,
    /// The winch's top rope speed, m/s (for the refusal's reason).
    pub rope_speed_max_m_s: f64,
    /// The profile's acceleration and braking, m/s².
    pub acc_m_s2: f64,
    /// The wire-out range, m: the rope out below the sheave, at least `wire_min_m` (the load
    /// clear of the sheave), at most `wire_max_m` (the drum's rope, and the depth whose static
    /// pull the winch still holds with margin).
    pub wire_min_m: f64,
    pub wire_max_m: f64,
    /// The wire-out at the start, m (`rope_length` of the plant).
    pub wire_start_m: f64,
    /// The plant has a rope at depth (`[rope]`): the payout is the drum's, and the operator's
    /// trajectory is wherever the operator put it (not the paper's fixed 10 m).
    pub at_depth: bool,
}

/// Whether a run's record carries the operator's payout (the trace's `payout_set_m` and
/// `load_set_m`): it has scheduled requests, or its plant has a rope at depth, where an operator
/// lowers the load (`ahc ctl lower`). One rule for `ahc sim` and the monitor.
pub fn recorded(plant: &ahc_plant::Plant, scheduled: bool) -> bool {
    scheduled || plant.rope().is_some()
}

/// An operator's request as the task took it: at tick `tick`, applied or refused.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OpOutcome {
    pub tick: u64,
    pub command: OpCommand,
    pub refused: Option<OpRefusal>,
}

/// The operator's share of the winch's rope speed: the compensation keeps the rest (in the
/// shipped sea the heave's rate peaks near 0.3 m/s, and the winch's rope speed is 0.5 m/s).
pub const OPERATOR_SPEED_SHARE: f64 = 0.6;
/// The profile's acceleration, m/s²: 0.3 m/s reached in 3 s, gentle on a load at depth.
pub const OPERATOR_ACC_M_S2: f64 = 0.1;
/// The least wire-out, m: the load kept clear of the sheave.
pub const WIRE_MIN_M: f64 = 2.0;
/// The share of the winch's pull at full displacement the static load may take at the deepest
/// wire-out: the rest is the margin for the compensation's accelerations.
pub const PULL_SHARE: f64 = 0.9;
/// Rope left on the drum at the deepest wire-out, m (dead wraps).
pub const DEAD_WRAPS_M: f64 = 5.0;
/// How far past the seabed's depth a wire-out may be asked, m: a landing is aimed past the
/// seabed (the touchdown stops it, [`crate::landing`]), a `goto` deeper than that is refused.
pub const PAST_SEABED_M: f64 = 2.0;

/// The profile's state: payout from the start, m, its rate m/s, and what it moves toward.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Payout {
    pub pos_m: f64,
    pub vel_m_s: f64,
    /// The acceleration of the last tick, m/s² (fed forward with the rate).
    pub acc_m_s2: f64,
    /// The payout it moves toward and the speed it may take (`None`: coming to rest).
    pub(crate) target: Option<(f64, f64)>,
}

impl Payout {
    /// Whether the profile is at rest with nothing to do.
    pub fn at_rest(&self) -> bool {
        self.target.is_none() && self.vel_m_s == 0.0
    }

    /// The wire-out it is at, m.
    pub fn wire_out_m(&self, cfg: &Operating) -> f64 {
        cfg.wire_start_m + self.pos_m
    }
}

impl Operating {
    /// The limits for `plant`: the operator's share of its rope speed, and the wire-out range.
    /// With a `[rope]`, the deepest wire-out is where the rope on the drum ends
    /// ([`DEAD_WRAPS_M`] left) or where the static pull reaches [`PULL_SHARE`] of what the winch
    /// holds, whichever is shallower; with a `[seabed]` (its depth known from the survey, as a
    /// vessel knows the water depth) at most [`PAST_SEABED_M`] past it. Without a rope the rope
    /// is the paper's spring `k_l`, true only near its length: the range is that length ± the
    /// compensation window.
    pub fn for_plant(plant: &ahc_plant::Plant) -> Self {
        let start = plant.start_length_m();
        let window = plant.params().window_m;
        let wire_max_m = match plant.rope() {
            None => start + window,
            Some(rope) => {
                let w0 = plant.static_tension_n(start) - rope.weight_n_per_m * start;
                let held = match rope.weight_n_per_m > 0.0 {
                    true => (PULL_SHARE * plant.max_pull_n() - w0) / rope.weight_n_per_m,
                    false => f64::INFINITY,
                };
                let seabed = plant
                    .subsea()
                    .and_then(|s| s.seabed)
                    .map_or(f64::INFINITY, |b| b.depth_m + PAST_SEABED_M);
                (rope.on_drum_m - DEAD_WRAPS_M)
                    .min(held)
                    .min(seabed)
                    .max(start)
            }
        };
        Self {
            speed_max_m_s: OPERATOR_SPEED_SHARE * plant.max_rope_speed_m_s(),
            rope_speed_max_m_s: plant.max_rope_speed_m_s(),
            acc_m_s2: OPERATOR_ACC_M_S2,
            wire_min_m: WIRE_MIN_M.min(start),
            wire_max_m,
            wire_start_m: start,
            at_depth: plant.rope().is_some(),
        }
    }

    /// Checks `cmd` against the limits; `Ok` with what the profile will move toward.
    pub fn admit(&self, cmd: OpCommand) -> Result<OpCommand, OpRefusal> {
        let speed = |v: f64| {
            if !v.is_finite() {
                Err(OpRefusal::NonFinite)
            } else if v <= 0.0 {
                Err(OpRefusal::NotPositive(v))
            } else if v > self.speed_max_m_s {
                Err(OpRefusal::TooFast {
                    asked: v,
                    max: self.speed_max_m_s,
                    rope_max: self.rope_speed_max_m_s,
                })
            } else {
                Ok(())
            }
        };
        match cmd {
            OpCommand::Lower(v) | OpCommand::Hoist(v) => speed(v)?,
            OpCommand::Stop | OpCommand::Engage | OpCommand::Disengage => {}
            OpCommand::Goto(d, _) if !d.is_finite() => return Err(OpRefusal::NonFinite),
            OpCommand::Goto(d, _) if !(self.wire_min_m..=self.wire_max_m).contains(&d) => {
                return Err(OpRefusal::OutOfRange {
                    asked: d,
                    min: self.wire_min_m,
                    max: self.wire_max_m,
                });
            }
            OpCommand::Goto(_, v) => speed(v)?,
        }
        Ok(cmd)
    }

    /// Puts an admitted command in place (the profile moves from where it is, at its speed).
    pub fn apply(&self, state: &mut Payout, cmd: OpCommand) {
        let to_pos = |wire: f64| wire - self.wire_start_m;
        state.target = match cmd {
            OpCommand::Lower(v) => Some((to_pos(self.wire_max_m), v)),
            OpCommand::Hoist(v) => Some((to_pos(self.wire_min_m), v)),
            OpCommand::Stop => None,
            OpCommand::Goto(d, v) => Some((to_pos(d), v)),
            OpCommand::Engage | OpCommand::Disengage => state.target,
        };
    }

    /// Stops the profile where it is at once (the safe state: the winch halts; an operator asks
    /// again once it compensates).
    pub fn halt(&self, state: &mut Payout) {
        *state = Payout {
            pos_m: state.pos_m,
            ..Payout::default()
        };
    }

    /// One tick of the profile (P1). Deadline: a few flops, every tick.
    #[inline]
    pub fn step(&self, state: &mut Payout) {
        let a_h = self.acc_m_s2 * TICK_S;
        let v0 = state.vel_m_s;
        let desired = match state.target {
            None => 0.0,
            Some((goal, speed)) => {
                let e = goal - state.pos_m;
                // Within this tick's travel at a crawl: there (the sqrt law alone can hover
                // 1e-7 m short, slewing its speed about zero).
                if e.abs() <= (v0.abs() + a_h) * TICK_S && v0.abs() <= 2.0 * a_h {
                    *state = Payout {
                        pos_m: goal,
                        ..Payout::default()
                    };
                    return;
                }
                e.signum() * speed.min((2.0 * self.acc_m_s2 * e.abs()).sqrt())
            }
        };
        let v1 = v0 + (desired - v0).clamp(-a_h, a_h);
        state.pos_m += 0.5 * (v0 + v1) * TICK_S;
        state.vel_m_s = v1;
        state.acc_m_s2 = (v1 - v0) / TICK_S;
    }
}

impl<C: ahc_control::Law> crate::ControllerTask<C> {
    /// The operator's scripted requests due at tick `k`. In the safe state the profile halts
    /// where it is (the winch stops; after it the operator asks again) and a request is refused.
    #[inline]
    pub(crate) fn operate(&mut self, k: u64) {
        if self.safety.is_safe() {
            self.cfg.operating.halt(&mut self.payout);
            self.payout_k = Some(k);
        }
        while let Some(&(tick, cmd)) = self.operations.get(self.next_operation)
            && tick <= k
        {
            self.next_operation += 1;
            self.request(k, cmd);
        }
        // An operator's from the control thread: one a tick (a second waits for the next).
        let asked = self.mailbox.as_mut().and_then(|m| m.operations.pop().ok());
        if let Some((id, cmd)) = asked {
            let outcome = self.request(k, cmd);
            if let Some(m) = self.mailbox.as_mut() {
                let _ = m.operated.push((id, outcome));
            }
        }
    }

    /// An operator's request at tick `k`: checked against the limits and the task's state, and
    /// put in place from this tick on, or refused. The outcome is also [`Self::last_operation`].
    pub fn request(&mut self, k: u64, cmd: OpCommand) -> OpOutcome {
        let engaged = self.compensation.engaged;
        let refused = match (self.safety.is_safe(), cmd) {
            (true, _) => Some(OpRefusal::SafeState),
            _ if self.landed_refuses(cmd) => Some(OpRefusal::Landed),
            (_, OpCommand::Engage) if engaged => Some(OpRefusal::Already("engaged")),
            (_, OpCommand::Disengage) if !engaged => Some(OpRefusal::Already("disengaged")),
            _ => self.cfg.operating.admit(cmd).err(),
        };
        // (A landed load's request lifts it off, or cancels a lift: `landing`.)
        if refused.is_none() && !self.lift(cmd) {
            self.cfg.operating.apply(&mut self.payout, cmd);
            self.compensate(k, cmd);
        }
        let outcome = OpOutcome {
            tick: k,
            command: cmd,
            refused,
        };
        self.last_operation = Some(outcome);
        self.counters.operations += 1;
        outcome
    }
}

impl<C: ahc_control::Law> crate::ControllerTask<C> {
    /// An engage or a disengage at tick `k`: the blend starts from where the last one left the
    /// heave's weight (a disengage half-way through an engagement blends out from there).
    fn compensate(&mut self, k: u64, cmd: OpCommand) {
        let engaged = match cmd {
            OpCommand::Engage => true,
            OpCommand::Disengage => false,
            _ => return,
        };
        self.compensation = Compensation {
            engaged,
            since_k: Some(k),
        };
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cfg() -> Operating {
        Operating {
            speed_max_m_s: 0.3,
            rope_speed_max_m_s: 0.5,
            acc_m_s2: 0.1,
            wire_min_m: 2.0,
            wire_max_m: 500.0,
            wire_start_m: 10.0,
            at_depth: true,
        }
    }

    fn run(c: &Operating, s: &mut Payout, ticks: u32) -> (f64, f64) {
        let (mut v_max, mut a_max) = (0.0f64, 0.0f64);
        for _ in 0..ticks {
            c.step(s);
            v_max = v_max.max(s.vel_m_s.abs());
            a_max = a_max.max(s.acc_m_s2.abs());
        }
        (v_max, a_max)
    }

    #[test]
    fn a_goto_arrives_at_rest_within_the_speed_and_acceleration() {
        let c = cfg();
        let mut s = Payout::default();
        c.apply(&mut s, c.admit(OpCommand::Goto(40.0, 0.3)).unwrap());
        // 30 m at 0.3 m/s with 3 s ramps at each end: 103 s.
        let (v, a) = run(&c, &mut s, 105_000);
        assert!(s.at_rest(), "{s:?}");
        assert_eq!(s.wire_out_m(&c), 40.0);
        assert!(v <= 0.3 + 1e-12 && a <= 0.1 + 1e-9, "{v} {a}");
        // Not there early: the trapezoid takes its time.
        let mut s = Payout::default();
        c.apply(&mut s, OpCommand::Goto(40.0, 0.3));
        run(&c, &mut s, 100_000);
        assert!(!s.at_rest() && s.pos_m < 30.0, "{s:?}");
    }

    #[test]
    fn a_lowering_stops_at_the_deepest_wire_out_by_itself_and_stop_brakes() {
        let c = Operating {
            wire_max_m: 12.0,
            ..cfg()
        };
        let mut s = Payout::default();
        c.apply(&mut s, OpCommand::Lower(0.2));
        run(&c, &mut s, 60_000);
        assert!(s.at_rest());
        assert_eq!(s.wire_out_m(&c), 12.0);
        let mut s = Payout::default();
        c.apply(&mut s, OpCommand::Hoist(0.2));
        run(&c, &mut s, 5_000);
        assert!(s.vel_m_s < -0.19);
        c.apply(&mut s, OpCommand::Stop);
        let before = s.pos_m;
        run(&c, &mut s, 3_000);
        // From 0.2 m/s at 0.1 m/s²: 2 s and 0.2 m.
        assert!(s.at_rest());
        assert!(
            (before - s.pos_m - 0.2).abs() < 1e-3,
            "{}",
            before - s.pos_m
        );
    }

    #[test]
    fn the_limits_are_refused_with_their_figures() {
        let c = cfg();
        assert!(matches!(
            c.admit(OpCommand::Lower(0.31)),
            Err(OpRefusal::TooFast { max: 0.3, .. })
        ));
        assert_eq!(
            c.admit(OpCommand::Hoist(0.0)),
            Err(OpRefusal::NotPositive(0.0))
        );
        assert!(matches!(
            c.admit(OpCommand::Goto(500.5, 0.3)),
            Err(OpRefusal::OutOfRange { max: 500.0, .. })
        ));
        assert!(matches!(
            c.admit(OpCommand::Goto(1.0, 0.3)),
            Err(OpRefusal::OutOfRange { min: 2.0, .. })
        ));
        assert_eq!(
            c.admit(OpCommand::Goto(f64::NAN, 0.3)),
            Err(OpRefusal::NonFinite)
        );
        assert_eq!(c.admit(OpCommand::Stop), Ok(OpCommand::Stop));
    }
}
