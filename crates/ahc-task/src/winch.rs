//! The winch's envelope (issue 25): what the *winch* may do, not only its valve. The valve sets
//! the rate of the swash plate, so a valve inside its current and slew limits can still run the
//! drum away or slacken the rope; and a valve at neutral *holds* the displacement it has, so a
//! brake request alone does not stop a drum whose unit drives it (below). Two layers, both
//! fixed, both beside the control law, as a drive's speed limit and safe torque off sit beside
//! its speed loop:
//!
//! 1. **Bounds** ([`WinchEnvelope::bound`]): every tick the valve current is cut to what keeps
//!    the piston inside a band that depends on the state: the speed governor's band (a fixed
//!    speed loop aimed at ±[`WinchEnvelope::governor_rad_s`], eq. W3) and the tension band (the
//!    displacements whose quasi-static rope tension lies in [T_min, T_max], eq. W2), inside the
//!    stroke. Far from the limits the band is wider than anything the valve can reach in a tick
//!    and nothing is cut (the README's default run and the paper's cases are unchanged).
//! 2. **Trips** ([`Trip`], [`Guard`]): overspeed, slack rope, overload, or the piston at its stop
//!    while the valve pushes it further, each for [`WinchEnvelope::trip_ticks`], bring the safe
//!    state; there [`WinchEnvelope::halt`] stops the drum by the same fixed loop aimed at zero
//!    speed, and the brake holds what it then has to hold. A safe state for a lost input stops
//!    it more gently ([`WinchEnvelope::stop`], below), the bounds cutting all the while.
//!
//! # Why the safe state stops the drum with the unit first, and brakes second (torques)
//! At the motor shaft (Table 2 plant): the unit gives p_s·D_max/2π = 18 MPa · 40 mL / 2π =
//! **114.6 N·m** at full displacement; the load hangs on it with m·g·R/i = **70.6 N·m**; the brake
//! holds **150 N·m**, and grips only 0.15 s after it is asked for. Holding the valve at neutral
//! keeps the displacement (the valve sets the piston's *rate*): a unit at full displacement in the
//! payout direction and the load pull together with 185 N·m, more than the brake, and the drum
//! runs away with the brake on (issue 25: −507 to −688 rad/s). Centring the piston first and then
//! braking leaves the drum with no torque of the unit's for the brake's 0.15 s delay: the load
//! alone accelerates it at 70.6 N·m / (J + m (R/i)²) = 1 100 rad/s² (the rope taut), 166 rad/s
//! after 0.15 s, 0.6 m of free fall. So the safe state runs the fixed speed loop to zero: the
//! unit itself decelerates the drum (the brake has not gripped yet) and then holds it at the
//! displacement that carries the load (6.16 mm, 70.6 N·m); the brake grips a drum at rest and
//! holds it with no load on its pads, and with the full 150 N·m in reserve should the unit lose
//! pressure. With no fresh sensors the loop cannot run: the valve is ramped to neutral as before
//! and the drive, which has the sensors, runs the same loop (`drive`).
//!
//! # Why a lost input stops the drum slowly and sets the brake last (a safe stop 1)
//! Stopping a drum at the sea's 13 rad/s within 0.1 s (the brake's 150 N·m on the motor's small
//! inertia, or the halt loop at the valve's slew) leaves the 1 t load running on an elastic rope:
//! it rings the rope-load mode, and the resume meets the changed tension (issue 27: 9.8 →
//! 12.3 kN, the valve to 2.2 mA). A winch whose envelope holds is in no hurry: after the
//! short-loss window the drive slows the drum at [`STOP_DECEL_RAD_S2`] and sets the brake only
//! once it is still ([`STILL_RAD_S`]), as IEC 61800-5-2's safe stop 1 does (a monitored
//! deceleration, then the safe torque off and the brake), or after [`STOP_TIMEOUT_S`]. A trip
//! (the winch outside its envelope, a drum running away) halts at once as above, the brake
//! asked for at once to help the unit.
//!
//! Everything here is a pure function of the sensors and the last valve current: the task and
//! the drive compute the same numbers from the same sample, so lockstep stays equal to `ahc sim`.

use crate::{PlantIn, TICK_S};

/// The speed governor's aim above the rated top speed, fraction of n_max: headroom for the
/// middle loop's own overshoot at its set-point limit, so that a law that holds n_max is not
/// cut (the sea runs stay under 0.9 n_max; the paper's 1 m step overshoots to 1.14 n_max under
/// the ADRC and 1.23 n_max under the PIDs: those the governor cuts, measured in BENCHMARKS).
pub const GOVERNOR_MARGIN: f64 = 0.03;
/// Overspeed trip above n_max, fraction (issue 25's bound, |ω| within n_max + 10 %), and for
/// how many ticks in a row. The governor holds a law that pushes the unit at full current
/// under 1.07 n_max (the test below) and every admitted law under the bound (the property
/// test), but it acts through the unit's displacement: a law let past the admission check
/// that rings the drum against the rope (its mode at 73 rad/s, the valve banging ±I_max)
/// swings the drum by the rope's torque, which no displacement limit stops, and reached 1.12
/// n_max before this trip stopped it. A trip nearer the governor (1.05 n_max) would have
/// caught it sooner, but the paper's step under the PIDs peaks at 1.056 n_max through the
/// governor and would trip (ζ 72.4 → 42.7 %).
pub const OVERSPEED_MARGIN: f64 = 0.10;
pub const OVERSPEED_TICKS: u32 = 2;
/// Ticks the other limits must be exceeded before they trip (a single bad reading does not).
pub const TRIP_TICKS: u32 = 5;
/// Bandwidths of the fixed loops, rad/s: the piston loop well below the piston's hydraulic mode
/// (1 479 rad/s), the speed loop well below the piston loop and the rope-load mode (73 rad/s).
pub const PISTON_LOOP_RAD_S: f64 = 200.0;
pub const SPEED_LOOP_RAD_S: f64 = 25.0;
/// How long a tripped safe state is held at least, s, before the task may engage again: the brake
/// grips after its delay (0.15 s) and the load's swing on the rope has settled.
pub const TRIP_HOLD_S: f64 = 2.0;
/// The stop after a lost input (a safe stop 1: [`WinchEnvelope::stop`], `crate::drive`): the
/// drum's deceleration, rad/s², and the speed under which the brake is set, rad/s. Stopping a
/// drum that pays out at the sea's 13 rad/s within 0.1 s (the brake gripping it, or the halt
/// loop) decelerates the load on its elastic rope at about 1 m/s² and rings the rope-load mode
/// (73 rad/s): the tension went 9.8 → 12.3 kN and the valve to 2.2 mA at the resume (issue 27,
/// BENCHMARKS). At 25 rad/s² the load slows at 0.18 m/s² (R/i = 7.2 mm/rad), 180 N on the
/// 1 t load; with the ramp's onset ([`STOP_RAMP_S`]) 13 rad/s take 0.62 s, n_max 2.9 s (the
/// governor's and the tension's bounds still cut meanwhile). 0.5 rad/s is 3.6 mm/s of rope, which the 150 N·m brake stops within a tick.
pub const STOP_DECEL_RAD_S2: f64 = 25.0;
pub const STILL_RAD_S: f64 = 0.5;
/// The stop's deceleration is taken up over this long from the end of the short-loss window, s:
/// at once, the speed loop's aim stepping away from the drum's speed gave the valve a 1.41 mA
/// kick (its piston loop's gain on the step of the piston's target); taken up over 0.2 s, the
/// valve's peak over a 200 ms loss on the paper's sea was 0.04 mA, over a 3 s one 0.15 mA.
pub const STOP_RAMP_S: f64 = 0.2;
/// A stop sets the brake after this long whatever the drum does, s (a unit that cannot slow the
/// drum: the spring brake then holds what it can), longer than a stop from n_max.
pub const STOP_TIMEOUT_S: f64 = 4.0;
/// Trips re-armed automatically in one run; after that the safe state latches (an operator must
/// restart the run), as a drive's fault auto-reset gives up after a few attempts.
pub const TRIP_REARMS: u32 = 3;

/// Why the winch's envelope tripped (a [`crate::SafeCause`] each).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Trip {
    /// |ω| beyond n_max by [`OVERSPEED_MARGIN`].
    Overspeed,
    /// Tension below T_min: the rope is slack, or nearly.
    SlackRope,
    /// Tension above T_max.
    Overload,
    /// The piston at (or past) its stroke while the valve drives it further.
    PistonAtStop,
}

impl From<Trip> for crate::SafeCause {
    /// The safe-state cause of a trip of the winch's envelope.
    fn from(t: Trip) -> Self {
        match t {
            Trip::Overspeed => Self::Overspeed,
            Trip::SlackRope => Self::SlackRope,
            Trip::Overload => Self::Overload,
            Trip::PistonAtStop => Self::PistonAtStop,
        }
    }
}

/// The winch's limits and the fixed loops' gains, from the plant (immutable for a run).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WinchEnvelope {
    /// The speed the governor holds the drum under, rad/s.
    pub governor_rad_s: f64,
    /// Overspeed trip, rad/s.
    pub overspeed_rad_s: f64,
    /// Tension band, N: below T_min the rope is (nearly) slack, above T_max overloaded.
    pub tension_min_n: f64,
    pub tension_max_n: f64,
    /// The piston's stroke at full displacement x_gmax, m.
    pub stroke_m: f64,
    /// Rated valve current I_max, A.
    pub valve_max_a: f64,
    /// Piston loop gain, A per m of piston error (eq. W4).
    pub piston_gain_a_per_m: f64,
    /// Speed loop gain, m of piston per rad/s of speed error (eq. W3).
    pub speed_gain_m_per_rad_s: f64,
    /// Piston position whose torque carries a rope tension, m per N, and the unit's viscous
    /// loss at a speed, m per rad/s (eq. W1).
    pub hold_m_per_n: f64,
    pub hold_m_per_rad_s: f64,
    /// The piston band whose quasi-static tension lies in [(m g + T_min)/2, T_max], m (eq. W2):
    /// a fast step of the unit's torque rings the rope-load mode (73 rad/s, 5 % damped) by up
    /// to the step, so the floor keeps a static tension whose full undershoot still leaves
    /// T_min: T_floor − (m g − T_floor) = T_min.
    pub piston_floor_m: f64,
    pub piston_ceiling_m: f64,
    /// Ticks a limit must be exceeded before it trips (the overspeed's, and the others').
    pub overspeed_ticks: u32,
    pub trip_ticks: u32,
    /// Ticks a trip holds the safe state at least.
    pub hold_ticks: u64,
    /// Ticks from the brake's request to its grip (the plant's `brake_delay`): a safe state
    /// for an input lost holds the displacement within the bounds that long (the short-loss
    /// window: a loss that ends inside it resumes without a stop), then stops the drum.
    pub brake_delay_ticks: u64,
    /// The stop's deceleration, rad/s², taken up over `stop_ramp_s`, s ([`STOP_DECEL_RAD_S2`],
    /// [`STOP_RAMP_S`]).
    pub stop_decel_rad_s2: f64,
    pub stop_ramp_s: f64,
    /// Below this drum speed a stop sets the brake, rad/s; after `stop_timeout_ticks` anyway.
    pub still_rad_s: f64,
    pub stop_timeout_ticks: u64,
    /// Whether [`WinchEnvelope::bound`] cuts (`false`: the trips only, for the admission check,
    /// which must see a law's own behaviour, not the envelope's).
    pub bounds: bool,
}

impl WinchEnvelope {
    /// From the plant's parameters (its tension band `t_min`, `t_max` included).
    pub fn for_plant(p: &ahc_plant::PlantParams) -> Self {
        let (t_min, t_max) = (p.tension_min_n, p.tension_max_n);
        let rr = p.drum_radius_m / p.gear_ratio;
        // eq. 6-7: torque per m of piston, N·m/m.
        let torque_per_m = p.p_s_pa * p.d_max_m3_per_rad() / p.x_gmax_m;
        // The drum and the load as one inertia at the shaft (the rope taut), kg·m².
        let j = p.j_er_kg_m2 + p.m_eq_kg * rr * rr;
        // eq. W2: with the rope rigid, J ω' = p_s D − (R/i) T and m s'' = m g − T, s'' = −(R/i) ω',
        // give T = m (g J_er + (R/i) p_s D) / J; solved for the piston at a tension.
        let piston_at =
            |t: f64| (t * j / p.m_eq_kg - p.g_m_s2 * p.j_er_kg_m2) / (rr * torque_per_m);
        Self {
            governor_rad_s: p.omega_max_rad_s() * (1.0 + GOVERNOR_MARGIN),
            overspeed_rad_s: p.omega_max_rad_s() * (1.0 + OVERSPEED_MARGIN),
            tension_min_n: t_min,
            tension_max_n: t_max,
            stroke_m: p.x_gmax_m,
            valve_max_a: p.i_max_a,
            // eq. W4: piston speed = (K_v / A_g) · i (eq. 3, the chamber pressure quasi-static).
            piston_gain_a_per_m: PISTON_LOOP_RAD_S * p.a_g_m2 / p.k_v,
            // eq. W3: ω' = torque_per_m · Δx / J for a piston offset Δx.
            speed_gain_m_per_rad_s: SPEED_LOOP_RAD_S * j / torque_per_m,
            hold_m_per_n: rr / torque_per_m,
            hold_m_per_rad_s: p.b_er / torque_per_m,
            piston_floor_m: piston_at(0.5 * (p.m_eq_kg * p.g_m_s2 + t_min)),
            piston_ceiling_m: piston_at(t_max),
            overspeed_ticks: OVERSPEED_TICKS,
            trip_ticks: TRIP_TICKS,
            hold_ticks: (TRIP_HOLD_S / TICK_S).round() as u64,
            brake_delay_ticks: (p.brake_delay_s / TICK_S).round() as u64,
            stop_decel_rad_s2: STOP_DECEL_RAD_S2,
            stop_ramp_s: STOP_RAMP_S,
            still_rad_s: STILL_RAD_S,
            stop_timeout_ticks: (STOP_TIMEOUT_S / TICK_S).round() as u64,
            bounds: true,
        }
    }

    /// The same limits with the bounds off: only the trips act.
    pub fn trips_only(self) -> Self {
        Self {
            bounds: false,
            ..self
        }
    }

    /// Eq. W1: the piston position whose torque carries tension `t_n` and the viscous loss at
    /// `omega` with no acceleration, m (p_s·D = (R/i)·T + B_er·ω, eq. 7 with ω' = 0).
    #[inline]
    fn hold_m(&self, t_n: f64, omega: f64) -> f64 {
        self.hold_m_per_n * t_n + self.hold_m_per_rad_s * omega
    }

    /// Eq. W3: the fixed speed loop's piston set-point for a speed aim `aim_rad_s` at the sensed
    /// speed and tension, m (unclamped).
    #[inline]
    fn speed_loop_m(&self, aim_rad_s: f64, p: &PlantIn) -> f64 {
        self.hold_m(p.tension_n, p.winch_speed_rad_s)
            + self.speed_gain_m_per_rad_s * (aim_rad_s - p.winch_speed_rad_s)
    }

    /// The piston band allowed at this state, m: the governor's (its speed loop aimed at
    /// ±governor), the tension band's and the stroke's, intersected. Should they not meet, the
    /// governor wins: hauling in past it with the rope near slack (the floor above the
    /// governor's piston), the drum would only snap the rope taut at speed. (The floor won
    /// before issue 30: a load landed with the compensation disengaged on 11 m of rope, its
    /// tension at 1 kN, had the floor's torque accelerate the unloaded drum to 1.10 n_max in
    /// 40 ms, a tick past the overspeed bound and too short for its trip; the slack-rope trip
    /// is behind the governor now.) Paying out past it with the rope near overload, the
    /// governor's piston is above the ceiling, and wins too.
    #[inline]
    fn band_m(&self, p: &PlantIn) -> (f64, f64) {
        let lo = self
            .speed_loop_m(-self.governor_rad_s, p)
            .max(self.piston_floor_m)
            .max(-self.stroke_m);
        let hi = self
            .speed_loop_m(self.governor_rad_s, p)
            .min(self.piston_ceiling_m)
            .min(self.stroke_m);
        match hi >= lo {
            true => (lo, hi),
            // (Hauling in: `hi` is the governor's; paying out: `lo` is.)
            false if p.winch_speed_rad_s > 0.0 => (hi, hi),
            false => (lo, lo),
        }
    }

    /// Eq. W4: the piston loop's current toward `target_m`, A (unclamped).
    #[inline]
    fn piston_loop_a(&self, target_m: f64, p: &PlantIn) -> f64 {
        self.piston_gain_a_per_m * (target_m - p.piston_m)
    }

    /// `valve_a` cut to the current range that keeps the piston in its band (the piston loop
    /// toward each edge); and whether it was cut.
    #[inline]
    pub fn bound(&self, valve_a: f64, p: &PlantIn) -> (f64, bool) {
        if !self.bounds {
            return (valve_a, false);
        }
        let (lo, hi) = self.band_m(p);
        let (a_lo, a_hi) = (self.piston_loop_a(lo, p), self.piston_loop_a(hi, p));
        let v = valve_a.clamp(a_lo, a_hi.max(a_lo));
        (v, v != valve_a)
    }

    /// The safe state's current after a trip: the fixed speed loop aimed at rest, inside the
    /// band, A (the caller slews it).
    #[inline]
    pub fn halt(&self, p: &PlantIn) -> f64 {
        self.speed_loop_a(0.0, p)
    }

    /// The safe state's current after a lost input, `since` ticks past its short-loss window (a
    /// safe stop 1): the fixed speed loop held on the stop's ramp from `from_rad_s`, the drum's
    /// speed where it began ([`Self::stop_aim`]), inside the band, A (the caller slews it).
    #[inline]
    pub fn stop(&self, p: &PlantIn, from_rad_s: f64, since: u64) -> f64 {
        self.speed_loop_a(self.stop_aim(from_rad_s, since), p)
    }

    /// Eq. W5, the stop's ramp: the speed `since` ticks past the short-loss window of a drum
    /// that ran at `from_rad_s` there, decelerated at a (`stop_decel_rad_s2`) taken up linearly
    /// over t_r (`stop_ramp_s`): |ω| = |ω₀| − a t²/(2 t_r) for t < t_r, |ω₀| − a (t − t_r/2)
    /// after, and rest once it gets there, rad/s. A ramp in time, not a step below the drum's
    /// own speed: the ship lifting the load on the rope decelerates the drum too, and a step
    /// below its speed followed it down at 65-110 rad/s² (the loop's aim never resists that).
    #[inline]
    pub fn stop_aim(&self, from_rad_s: f64, since: u64) -> f64 {
        let (t, tr, a) = (
            since as f64 * TICK_S,
            self.stop_ramp_s,
            self.stop_decel_rad_s2,
        );
        let slowed = if t < tr {
            a * t * t / (2.0 * tr)
        } else {
            a * (t - 0.5 * tr)
        };
        from_rad_s - from_rad_s.clamp(-slowed, slowed)
    }

    /// Whether the drum is slow enough for a stop to set the brake.
    #[inline]
    pub fn still(&self, p: &PlantIn) -> bool {
        p.winch_speed_rad_s.abs() < self.still_rad_s
    }

    /// Eqs. W3-W4: the valve current of the fixed loops aimed at `aim_rad_s`, the piston held
    /// to the band and the current to the valve's range, A.
    #[inline]
    fn speed_loop_a(&self, aim_rad_s: f64, p: &PlantIn) -> f64 {
        let (lo, hi) = self.band_m(p);
        let target = self.speed_loop_m(aim_rad_s, p).clamp(lo, hi);
        self.piston_loop_a(target, p)
            .clamp(-self.valve_max_a, self.valve_max_a)
    }

    /// `valve_a` cut to the band ([`Self::bound`]) and to the valve's own range, A: what may
    /// reach the valve whoever asks (the band can call for more than the valve gives).
    #[inline]
    pub fn limit(&self, valve_a: f64, p: &PlantIn) -> f64 {
        let (v, _) = self.bound(valve_a, p);
        v.clamp(-self.valve_max_a, self.valve_max_a)
    }

    /// Whether a sample is inside every limit (the piston's stop aside: it needs the valve).
    #[inline]
    pub fn within(&self, p: &PlantIn) -> bool {
        p.winch_speed_rad_s.abs() <= self.overspeed_rad_s
            && (self.tension_min_n..=self.tension_max_n).contains(&p.tension_n)
    }

    /// The limit this sample is past, if any (`valve_a`: the current applied over the tick before).
    #[inline]
    fn exceeded(&self, p: &PlantIn, valve_a: f64) -> Option<Trip> {
        let at_stop = p.piston_m.abs() >= self.stroke_m && valve_a * p.piston_m > 0.0;
        if p.winch_speed_rad_s.abs() > self.overspeed_rad_s {
            Some(Trip::Overspeed)
        } else if p.tension_n < self.tension_min_n {
            Some(Trip::SlackRope)
        } else if p.tension_n > self.tension_max_n {
            Some(Trip::Overload)
        } else if at_stop {
            Some(Trip::PistonAtStop)
        } else {
            None
        }
    }
}

/// The trips' state: how many consecutive fresh samples each limit has been past.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Guard {
    /// The limit past now and for how many samples.
    over: Option<(Trip, u32)>,
    /// The newest sample checked (a sample handed in again is not counted twice).
    seq: Option<u64>,
}

impl Guard {
    /// One fresh plant sample: `Some(trip)` once a limit has been past for `trip_ticks` samples
    /// in a row.
    #[inline]
    pub fn check(&mut self, env: &WinchEnvelope, p: &PlantIn, valve_a: f64) -> Option<Trip> {
        if self.seq.is_some_and(|s| p.seq <= s) {
            return None;
        }
        self.seq = Some(p.seq);
        self.over = match (env.exceeded(p, valve_a), self.over) {
            (Some(t), Some((was, n))) if t == was => Some((t, n + 1)),
            (Some(t), _) => Some((t, 1)),
            (None, _) => None,
        };
        self.over.and_then(|(t, n)| {
            let needed = match t {
                Trip::Overspeed => env.overspeed_ticks,
                _ => env.trip_ticks,
            };
            (n >= needed).then_some(t)
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use ahc_plant::{Plant, PlantInput, PlantParams};

    fn envelope() -> (Plant, WinchEnvelope) {
        let plant = Plant::new(PlantParams::table2()).expect("table 2");
        let env = WinchEnvelope::for_plant(plant.params());
        (plant, env)
    }

    fn sensed(plant: &Plant, x: &ahc_plant::PlantState) -> PlantIn {
        PlantIn::sensed(0, &plant.outputs(x))
    }

    #[test]
    fn the_hold_is_the_equilibrium_piston_and_the_band_is_wide_there() {
        let (plant, env) = envelope();
        let eq = plant.equilibrium();
        let p = sensed(&plant, &eq);
        assert!(
            (env.hold_m(p.tension_n, 0.0) - eq.x_g).abs() < 1e-9,
            "{}",
            eq.x_g
        );
        // At rest nothing the valve can do in a tick is cut.
        for v in [-0.01, 0.0, 0.01] {
            assert_eq!(env.bound(v, &p), (v, false));
        }
        // The slack floor (eq. W2): 2.75 mm, a static tension of 55 % of m g, whose full
        // undershoot leaves the 10 % of T_min.
        assert!(
            (env.piston_floor_m * 1e3 - 2.75).abs() < 0.02,
            "{}",
            env.piston_floor_m
        );
        assert!(env.piston_ceiling_m > env.stroke_m);
    }

    /// Issue 25 item 2: entered at full displacement paying out while paying out at full speed,
    /// the drum stops within the bound derived here, and the load falls a bounded distance.
    ///
    /// The bound. The piston reverses from −x_gmax at the valve's full rate, v = K_v I_max / A_g
    /// = 0.2 m/s, after the valve's 5 ms slew: it passes centre after t_rev = 5 ms + x_gmax / v
    /// = 55 ms. Until then the unit (114.6 N·m, falling to 0 with the piston) drives the drum
    /// further out, and the drum pays out faster than the load can fall, so the rope goes slack
    /// and the drum has only its own J_er = 0.012 kg·m²; the rope adds at most the load's 70.6
    /// N·m before it slackens. Peak ≤ 69.5 + (114.6 + 70.6) · t_rev / (2 J_er) = 494 rad/s. From
    /// t_rev the unit brakes the drum, and from 0.15 s the brake (150 N·m) too: 494 rad/s ·
    /// 0.012 kg·m² / 150 N·m = 40 ms more. So it stops within 0.3 s, and the load, at most in
    /// free fall from 0.5 m/s over that time, falls less than 0.5 · 0.3 + g · 0.3² / 2 = 0.59 m.
    #[test]
    fn the_safe_state_stops_a_drum_driven_at_full_payout() {
        let (plant, env) = envelope();
        let mut x = plant.equilibrium();
        x.x_g = -plant.params().x_gmax_m;
        x.omega = -plant.params().omega_max_rad_s();
        // The rope moving with the drum.
        x.s_dot = plant.rope_ratio() * -x.omega;
        let payout0 = plant.outputs(&x).payout_m;
        let slew = plant.params().i_max_a * TICK_S / crate::Envelope::VALVE_FULL_SCALE_S;
        let (mut valve, mut peak, mut stopped_at) = (0.0f64, 0.0f64, None);
        for k in 0..3000u64 {
            let p = sensed(&plant, &x);
            let target = env.halt(&p);
            valve = target.clamp(valve - slew, valve + slew);
            peak = peak.max(x.omega.abs());
            if stopped_at.is_none() && x.omega == 0.0 {
                stopped_at = Some(k);
            }
            let u = PlantInput {
                valve_a: valve,
                heave_acc_m_s2: 0.0,
                heave_vel_m_s: 0.0,
                heave_m: 0.0,
                brake: true,
            };
            plant.step(&mut x, &u, TICK_S, 10);
        }
        let fall = plant.outputs(&x).payout_m - payout0;
        let stopped = stopped_at.expect("the drum stops") as f64 * TICK_S;
        println!(
            "halt from full payout: peak {peak:.1} rad/s, stopped after {stopped:.3} s, fall {fall:.3} m, held at {:.2} mm",
            x.x_g * 1e3
        );
        assert!(peak < 494.0, "{peak}");
        assert!(stopped < 0.3, "{stopped}");
        assert!(fall < 0.59, "{fall}");
        // Held, the unit carries the load: the piston near the holding position.
        assert!(
            (x.x_g - plant.equilibrium().x_g).abs() < 0.5e-3,
            "{}",
            x.x_g
        );
    }

    #[test]
    fn the_governor_holds_a_drum_driven_at_full_displacement_under_the_trip() {
        let (plant, env) = envelope();
        for dir in [1.0, -1.0] {
            let mut x = plant.equilibrium();
            let slew = plant.params().i_max_a * TICK_S / crate::Envelope::VALVE_FULL_SCALE_S;
            let (mut valve, mut peak, mut min_t) =
                (plant.equilibrium_current_a(), 0.0f64, f64::MAX);
            for _ in 0..3000 {
                let p = sensed(&plant, &x);
                // A law that asks for full current in one direction for ever.
                let (v, _) = env.bound(dir * plant.params().i_max_a, &p);
                valve = v.clamp(valve - slew, valve + slew);
                peak = peak.max(x.omega.abs());
                min_t = min_t.min(p.tension_n);
                let u = PlantInput {
                    valve_a: valve,
                    heave_acc_m_s2: 0.0,
                    heave_vel_m_s: 0.0,
                    heave_m: 0.0,
                    brake: false,
                };
                plant.step(&mut x, &u, TICK_S, 10);
            }
            println!("governor {dir:+}: peak {peak:.1} rad/s, least tension {min_t:.0} N");
            // Past the overspeed trip (1.05 n_max), which is not run here: the governor alone
            // holds the bound.
            assert!(
                peak < 1.1 * plant.params().omega_max_rad_s(),
                "{dir}: {peak}"
            );
            assert!(min_t > env.tension_min_n, "{dir}: {min_t}");
        }
    }

    #[test]
    fn a_limit_trips_after_its_ticks_in_a_row_and_not_before() {
        let (_, env) = envelope();
        let mut g = Guard::default();
        let mut seq = 0;
        // Each sample a tick newer than the last.
        let mut at = |p: PlantIn| {
            seq += 1;
            PlantIn { seq, ..p }
        };
        let ok = PlantIn {
            tension_n: 9810.0,
            ..Default::default()
        };
        let slack = PlantIn {
            tension_n: 10.0,
            ..ok
        };
        for _ in 1..env.trip_ticks {
            assert_eq!(g.check(&env, &at(slack), 0.0), None);
        }
        assert_eq!(
            g.check(&env, &at(ok), 0.0),
            None,
            "a good sample resets the count"
        );
        for _ in 1..env.trip_ticks {
            assert_eq!(g.check(&env, &at(slack), 0.0), None);
        }
        let again = at(slack);
        assert_eq!(g.check(&env, &again, 0.0), Some(Trip::SlackRope));
        assert_eq!(
            g.check(&env, &again, 0.0),
            None,
            "the same sample is not counted twice"
        );
        let fast = PlantIn {
            winch_speed_rad_s: -80.0,
            ..ok
        };
        let at_stop = PlantIn {
            piston_m: -0.0101,
            ..ok
        };
        let mut g = Guard::default();
        let trips: Vec<_> = (0..env.overspeed_ticks)
            .map(|_| g.check(&env, &at(fast), 0.0))
            .collect();
        assert_eq!(
            trips,
            [
                vec![None; env.overspeed_ticks as usize - 1],
                vec![Some(Trip::Overspeed)]
            ]
            .concat()
        );
        let mut g = Guard::default();
        for _ in 0..2 * env.trip_ticks {
            // At the stop but driven back: no trip.
            assert_eq!(g.check(&env, &at(at_stop), 0.001), None);
        }
        let trips: Vec<_> = (0..env.trip_ticks)
            .map(|_| g.check(&env, &at(at_stop), -0.001))
            .collect();
        assert_eq!(trips.last(), Some(&Some(Trip::PistonAtStop)));
    }
}
