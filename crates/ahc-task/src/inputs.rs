//! What the task reads: the heave and plant samples, the controller's inputs made from them
//! (the compensation window, an engagement's blend), and a sample carried over a gap.

use crate::operate::Payout;
use crate::{ControllerTask, Motion, TICK_S};
use ahc_control::{ControlInputs, ControlOutputs, InputRates, Law, OperatingPoint};

/// A heave sample fit to control from: m positive up, m/s, m/s².
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct HeaveIn {
    /// The tick it belongs to.
    pub seq: u64,
    /// When it was published, ns on the caller's clock (0 in simulation); carried, not used.
    pub t_ns: u64,
    /// The heave: m up, m/s, m/s².
    pub heave: Motion,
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

/// The controller's inputs from a heave and a plant sample.
#[inline]
pub fn control_inputs(h: &HeaveIn, p: &PlantIn) -> ControlInputs {
    ControlInputs {
        heave_m: h.heave.pos_m,
        heave_rate_m_s: h.heave.vel_m_s,
        heave_acc_m_s2: h.heave.acc_m_s2,
        payout_m: p.payout_m,
        winch_speed_rad_s: p.winch_speed_rad_s,
        piston_m: p.piston_m,
        tension_n: p.tension_n,
    }
}

/// The compensation window (issue 25): a reference beyond ±`window_m` is held at the edge (its
/// rate and acceleration zero, so the loops hold the load there instead of chasing it); `true`
/// if it was.
#[inline]
pub(crate) fn windowed(inputs: &mut ControlInputs, window_m: f64) -> bool {
    if inputs.heave_m.abs() <= window_m {
        return false;
    }
    inputs.heave_m = inputs.heave_m.clamp(-window_m, window_m);
    inputs.heave_rate_m_s = 0.0;
    inputs.heave_acc_m_s2 = 0.0;
    true
}

/// The heave sample of an earlier tick carried to tick `k` (a gap being ridden through): its
/// position and rate extrapolated along its rate and acceleration (the same Taylor step as the
/// outer loop's prediction). The sample of tick `k` itself is returned as it is.
#[inline]
pub(crate) fn bridged(h: &HeaveIn, k: u64) -> HeaveIn {
    if h.seq >= k {
        return *h;
    }
    let dt = (k - h.seq) as f64 * TICK_S;
    let m = &h.heave;
    HeaveIn {
        heave: Motion {
            pos_m: m.pos_m + dt * (m.vel_m_s + 0.5 * dt * m.acc_m_s2),
            vel_m_s: m.vel_m_s + dt * m.acc_m_s2,
            acc_m_s2: m.acc_m_s2,
        },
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
            tension_n: y.tension_n,
        },
        rates: InputRates {
            payout_m_s: -plant.rope_ratio() * y.winch_speed_rad_s,
            ..InputRates::default()
        },
        outputs: ControlOutputs {
            valve_a,
            winch_speed_ref_rad_s: y.winch_speed_rad_s,
            piston_ref_m: y.piston_m,
        },
    }
}

/// The weight of each new difference in the smoothed plant slopes ([`ControllerTask`]'s
/// bridging): about a 5-tick average.
pub(crate) const SLOPE_WEIGHT: f64 = 0.2;

impl<C: Law> ControllerTask<C> {
    /// The controller's inputs at tick `k`: the samples', with the reference blended while an
    /// engagement is under way ([`ENGAGE_S`]) and held inside the compensation window (`true`:
    /// at its edge). Counts nothing: [`Self::run`] counts the window once a tick.
    #[inline]
    pub(crate) fn inputs_at(&mut self, k: u64, h: &HeaveIn, p: &PlantIn) -> (ControlInputs, bool) {
        self.advance_payout(k);
        let (mut inputs, at_edge) = self.reference(k, h, p, &self.payout);
        if let Some(e) = self.engage
            && e.apply(k, &mut inputs).is_none()
        {
            self.engage = None;
        }
        (inputs, at_edge)
    }

    /// The controller's inputs before an engagement's blend: the heave held inside the
    /// compensation window (`true`: at its edge), the operator's payout `op` added to it, rate
    /// and acceleration with it ([`crate::operate`]).
    #[inline]
    pub(crate) fn reference(
        &self,
        k: u64,
        h: &HeaveIn,
        p: &PlantIn,
        op: &Payout,
    ) -> (ControlInputs, bool) {
        let mut inputs = control_inputs(h, p);
        let at_edge = windowed(&mut inputs, self.cfg.window_m);
        // Disengaged, or blending (the heave's weight w at tick k and its rates).
        if let Some((w, dw, ddw)) = self.compensation.weight(k) {
            let (x, v, a) = (inputs.heave_m, inputs.heave_rate_m_s, inputs.heave_acc_m_s2);
            inputs.heave_m = w * x;
            inputs.heave_rate_m_s = w * v + dw * x;
            inputs.heave_acc_m_s2 = w * a + 2.0 * dw * v + ddw * x;
        }
        inputs.heave_m += op.pos_m;
        inputs.heave_rate_m_s += op.vel_m_s;
        inputs.heave_acc_m_s2 += op.acc_m_s2;
        (inputs, at_edge)
    }

    /// Steps the operator's profile to tick `k` (once a tick, whoever asks first).
    #[inline]
    pub(crate) fn advance_payout(&mut self, k: u64) {
        let from = self.payout_k.map_or(k, |j| j + 1);
        for _ in from..=k {
            self.cfg.operating.step(&mut self.payout);
        }
        self.payout_k = Some(self.payout_k.map_or(k, |j| j.max(k)));
    }

    /// The compensation window's ticks at its edge, and an alarm each time the edge is reached.
    #[inline]
    pub(crate) fn count_window(&mut self, at_edge: bool) {
        self.counters.window_alarms += u64::from(at_edge && !self.at_window_edge);
        self.counters.window_ticks += u64::from(at_edge);
        self.at_window_edge = at_edge;
    }

    pub(crate) fn operating_point(
        &mut self,
        k: u64,
        h: &HeaveIn,
        p: &PlantIn,
        outputs: ControlOutputs,
    ) -> OperatingPoint {
        let (inputs, _) = self.inputs_at(k, h, p);
        let mut rates = self.rates(h, p);
        // The blend's own rate and acceleration are part of the reference's.
        rates.heave_m_s = inputs.heave_rate_m_s;
        rates.heave_m_s2 = inputs.heave_acc_m_s2;
        OperatingPoint {
            inputs,
            rates,
            outputs,
        }
    }

    /// Rates of the inputs at a swap: heave rate and acceleration from the heave sample, payout
    /// rate from the drum speed, winch acceleration and piston velocity from the last two plant
    /// samples (if consecutive).
    pub(crate) fn rates(&self, h: &HeaveIn, p: &PlantIn) -> InputRates {
        let (dw, dx) = match self.prev_plant {
            Some(q) if q.seq + 1 == p.seq => (
                p.winch_speed_rad_s - q.winch_speed_rad_s,
                p.piston_m - q.piston_m,
            ),
            _ => (0.0, 0.0),
        };
        InputRates {
            heave_m_s: h.heave.vel_m_s,
            heave_m_s2: h.heave.acc_m_s2,
            payout_m_s: -self.cfg.rope_ratio * p.winch_speed_rad_s,
            winch_rad_s2: dw / TICK_S,
            piston_m_s: dx / TICK_S,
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
    pub(crate) fn bridged_plant(&self, p: &PlantIn, k: u64) -> PlantIn {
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
    pub(crate) fn track_slope(&mut self, p: &PlantIn) {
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
}
