//! The valve's and the set-points' hard bounds (after every law), and the safe state's valve
//! rules, the task's and the drive's alike.

use crate::{PlantIn, TICK_S, TaskConfig};
use ahc_control::{ControlOutputs, Law};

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

/// The safe stop 1's current on plant sample `p`, `since` ticks past the short-loss window, its
/// ramp from `from_rad_s` ([`winch::WinchEnvelope::stop`]), slewed from `last_a`: the safe
/// state's valve after a lost input's window, the task's and the drive's alike.
#[inline]
pub fn stop_valve(cfg: &TaskConfig, p: &PlantIn, from_rad_s: f64, since: u64, last_a: f64) -> f64 {
    let slew = cfg.envelope.valve_slew_a;
    cfg.winch
        .stop(p, from_rad_s, since)
        .clamp(last_a - slew, last_a + slew)
}

/// `valve_a` one tick nearer neutral at the slew `slew_a` (A per tick): the safe state's valve
/// with no sensors to close the halt loop on.
#[inline]
pub fn ramp_to_neutral(valve_a: f64, slew_a: f64) -> f64 {
    valve_a - valve_a.clamp(-slew_a, slew_a)
}
