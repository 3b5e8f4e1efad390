//! The vessel between the sea and the sheave (issue 29): heave, pitch and roll from the waves,
//! and the vertical motion of a point on the ship (the sheave the load hangs from, the MRU).
//!
//! **Frames and signs, stated once.** Ship frame: x forward, y to port, z up, origin at the
//! motion's reference point (midships on the centreline at the waterline). Heave z is positive
//! up; roll φ is the right-hand rotation about +x (port side up); pitch θ the right-hand rotation
//! about +y (bow down). A wave travels along (cos β, sin β) in the ship frame,
//! `ζ(x, y, t) = a cos(ω t − k (x cos β + y sin β) + ε)`: β = 180° head seas (from ahead),
//! 90° beam seas from starboard, 0° following seas. So, for waves long against the hull, the ship
//! follows the surface: heave → ζ(0), pitch → −∂ζ/∂x, roll → ∂ζ/∂y.
//!
//! **Heave and pitch** are the closed-form expressions of Jensen, Mansour & Olsen, "Estimation of
//! ship motions using closed-form expressions", Ocean Eng. 31 (2004) 61-85, §2: a homogeneously
//! loaded box (the sectional breadth is C_B·B) in strip theory, with the Smith factor
//! exp(−k_e T) on the excitation and the damping from the radiated-wave amplitude ratio. The
//! paper gives their moduli; the phases here come from the same one-degree-of-freedom equation
//! read as complex (its excitation over its dynamic stiffness), so that the moduli are the
//! paper's ([`raos`]); across the breadth the wave is averaged as the paper averages it along the
//! length, so that short beam waves move the ship no more than short head waves do. **Roll** is the single-degree-of-freedom roll equation with the
//! hull's natural period and a linearised damping ratio, excited by the wave slope across the
//! beam averaged over the waterplane with its Smith factor, the form of the paper's pitch
//! across the beam ([`roll`]); the paper's own roll section (§3) was not at hand when this was
//! written, so the roll is this model's, not the paper's.
//!
//! The transfer functions were checked against a boundary-element solution (capytaine) of a box
//! barge, `scripts/vessel-rao-table.py --check`; the test `the_box_barge_is_near_its_bem_solution` keeps
//! those figures.

use crate::{HeaveError, Motion};

const G: f64 = 9.81;

/// A complex number (re, im): the few operations the transfer functions need.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct C64 {
    pub re: f64,
    pub im: f64,
}

impl C64 {
    pub const fn new(re: f64, im: f64) -> Self {
        Self { re, im }
    }

    /// |z|.
    pub fn abs(self) -> f64 {
        self.re.hypot(self.im)
    }

    fn div(self, o: C64) -> C64 {
        let d = o.re * o.re + o.im * o.im;
        C64::new(
            (self.re * o.re + self.im * o.im) / d,
            (self.im * o.re - self.re * o.im) / d,
        )
    }

    fn scale(self, k: f64) -> C64 {
        C64::new(self.re * k, self.im * k)
    }

    /// i z.
    fn times_i(self) -> C64 {
        C64::new(-self.im, self.re)
    }
}

/// The hull: what the closed-form expressions need.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Hull {
    /// Length L, m.
    pub length_m: f64,
    /// Breadth B, m.
    pub beam_m: f64,
    /// Draught T, m.
    pub draught_m: f64,
    /// Block coefficient C_B (0 < C_B ≤ 1).
    pub block_coefficient: f64,
    /// Natural roll period T_φ, s (2π √((I₄₄ + A₄₄) / (ρ g ∇ GM))).
    pub roll_period_s: f64,
    /// Roll damping as a fraction of critical (linearised; bilge keels and viscous damping).
    pub roll_damping_ratio: f64,
}

impl Hull {
    /// Checked: every dimension positive, C_B in (0, 1], the damping ratio in (0, 1).
    pub fn check(&self) -> Result<(), HeaveError> {
        let refuse = |field, reason| Err(HeaveError::Vessel { field, reason });
        for (field, v) in [
            ("length_m", self.length_m),
            ("beam_m", self.beam_m),
            ("draught_m", self.draught_m),
            ("roll_period_s", self.roll_period_s),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return refuse(field, "must be a finite number > 0");
            }
        }
        if !(self.block_coefficient > 0.0 && self.block_coefficient <= 1.0) {
            return refuse("block_coefficient", "must be in (0, 1]");
        }
        if !(self.roll_damping_ratio > 0.0 && self.roll_damping_ratio < 1.0) {
            return refuse(
                "roll_damping_ratio",
                "must be in (0, 1): a fraction of critical",
            );
        }
        Ok(())
    }
}

/// The motion of the ship per metre of wave amplitude at one frequency and heading, complex
/// against the wave at the origin `a e^{i(ω t + ε)}`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Raos {
    /// Heave, m/m.
    pub heave: C64,
    /// Pitch, rad/m (bow down).
    pub pitch: C64,
    /// Roll, rad/m (port up).
    pub roll: C64,
}

/// Encounter frequency ω_e = ω − k U cos β [rad/s] for a ship at speed `speed_m_s` ahead.
pub fn encounter_frequency(omega: f64, heading_rad: f64, speed_m_s: f64) -> f64 {
    omega - omega * omega / G * speed_m_s * heading_rad.cos()
}

/// The three transfer functions at wave frequency `omega` [rad/s], heading β [rad], speed [m/s].
pub fn raos(hull: &Hull, omega: f64, heading_rad: f64, speed_m_s: f64) -> Raos {
    let (heave, pitch) = heave_pitch(hull, omega, heading_rad, speed_m_s);
    Raos {
        heave,
        pitch,
        roll: roll(hull, omega, heading_rad, speed_m_s),
    }
}

/// Heave [m/m] and pitch [rad/m], JMO (2004) §2. With k = ω²/g, k_c = k cos β (its modulus is
/// the paper's effective wave number k_e), α = ω_e/ω = 1 − Fn √(kL) cos β, the sectional breadth
/// B = C_B B₀:
///   A = 2 sin(½ k B α²) exp(−k T α²)   (the radiated-wave amplitude ratio)
///   excitation  (1 − kT) + i A²/(k B α³),   dynamic stiffness  (1 − 2kTα²) + i A²/(k B α²)
///   (the paper's f and 1/η are their moduli), Smith factor κ = exp(−k_e T), and along the length
///   F = sin(u)/u, G = 24 (sin u − u cos u)/(k_c² L³), u = k_c L/2, and across the breadth
///   F_y = sin(v)/v, v = k sin β B/2 (this model's, not the paper's: see the code):
///   heave = κ F_y (excitation / stiffness) F,  pitch = i κ F_y (excitation / stiffness) G.
/// G is odd in k_c: pitch changes sign between head and following seas, and tends to i k_c, the
/// wave slope −∂ζ/∂x, at long waves.
fn heave_pitch(hull: &Hull, omega: f64, heading_rad: f64, speed_m_s: f64) -> (C64, C64) {
    let (l, t) = (hull.length_m, hull.draught_m);
    let b = hull.block_coefficient * hull.beam_m;
    let k = omega * omega / G;
    if k <= 0.0 {
        return (C64::new(1.0, 0.0), C64::default());
    }
    let kc = k * heading_rad.cos();
    let alpha = encounter_frequency(omega, heading_rad, speed_m_s) / omega;
    let a2 = alpha * alpha;
    let a = 2.0 * (0.5 * k * b * a2).sin() * (-k * t * a2).exp();
    let excitation = C64::new(1.0 - k * t, a * a / (k * b * a2 * alpha));
    let stiffness = C64::new(1.0 - 2.0 * k * t * a2, a * a / (k * b * a2));
    // Across the breadth the wave is averaged as F averages it along the length (not in the
    // paper, whose excitation has k_e only): without it the heave in short beam waves tends to
    // (1 − kT)/(1 − 2kT) → ½ instead of 0.
    let v = 0.5 * k * heading_rad.sin() * b;
    let across = if v.abs() < 1e-4 {
        1.0 - v * v / 6.0
    } else {
        v.sin() / v
    };
    let response = excitation
        .div(stiffness)
        .scale((-kc.abs() * t).exp() * across);
    let u = 0.5 * kc * l;
    let (f, g) = if u.abs() < 1e-4 {
        // Series: sin u / u → 1 − u²/6, 24 (sin u − u cos u)/(k_c² L³) → k_c (1 − u²/10).
        (1.0 - u * u / 6.0, kc * (1.0 - u * u / 10.0))
    } else {
        (
            u.sin() / u,
            24.0 * (u.sin() - u * u.cos()) / (kc * kc * l * l * l),
        )
    };
    (response.scale(f), response.scale(g).times_i())
}

/// Roll [rad/m], one degree of freedom: φ = S / (1 − (ω_e/ω_φ)² + 2 i ζ_φ ω_e/ω_φ), excited by
/// the effective wave slope across the beam S = −i k_y κ_y 3 (sin v − v cos v)/v³, with
/// k_y = k sin β, v = k_y B/2 (the slope averaged over the waterplane's moment, as the pitch's G
/// averages it over the length) and κ_y = exp(−|k_y| T). Long waves: φ → −i k_y, the slope
/// ∂ζ/∂y; short waves and head or following seas: 0.
fn roll(hull: &Hull, omega: f64, heading_rad: f64, speed_m_s: f64) -> C64 {
    let k = omega * omega / G;
    let ky = k * heading_rad.sin();
    let v = 0.5 * ky * hull.beam_m;
    let average = if v.abs() < 1e-3 {
        1.0 - v * v / 10.0
    } else {
        3.0 * (v.sin() - v * v.cos()) / (v * v * v)
    };
    let slope = C64::new(0.0, -ky * (-ky.abs() * hull.draught_m).exp() * average);
    let r = encounter_frequency(omega, heading_rad, speed_m_s)
        / (std::f64::consts::TAU / hull.roll_period_s);
    slope.div(C64::new(1.0 - r * r, 2.0 * hull.roll_damping_ratio * r))
}

/// A point on the ship, ship frame, m.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Point {
    pub x_m: f64,
    pub y_m: f64,
    pub z_m: f64,
}

/// The ship's motion at one instant: heave at the origin [m], pitch and roll [rad], each with
/// its rate and acceleration.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ShipMotion {
    pub heave: Motion,
    pub pitch: Motion,
    pub roll: Motion,
}

/// A point's position and its rate of change in the ship frame (a slewing crane moves its
/// sheave), m and m/s; the point's acceleration in the ship frame is left out (a slew's is
/// ≤ 0.1 m/s², its product with sin θ under 1e-3 m/s²).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Moving {
    pub at: Point,
    pub vel: Point,
}

/// The vertical motion of a point on the ship about its still-water height [m, m/s, m/s²], the
/// full rotation (roll then pitch, yaw left out: it moves no point vertically):
///   z_p = z − x sin θ + cos θ (y sin φ + h cos φ) − h,
/// and its rate and acceleration by the chain rule.
pub fn point_motion(ship: &ShipMotion, p: &Moving) -> Motion {
    let (x, y, h) = (p.at.x_m, p.at.y_m, p.at.z_m);
    let (st, ct) = ship.pitch.pos_m.sin_cos();
    let (sp, cp) = ship.roll.pos_m.sin_cos();
    let (td, tdd) = (ship.pitch.vel_m_s, ship.pitch.acc_m_s2);
    let (pd, pdd) = (ship.roll.vel_m_s, ship.roll.acc_m_s2);
    let w = y * sp + h * cp; // the point's height above the pitch axis after the roll
    let w_p = y * cp - h * sp; // ∂w/∂φ
    let f = -x * st + ct * w - h;
    let f_t = -x * ct - st * w;
    let f_p = ct * w_p;
    let f_tt = x * st - ct * w;
    let f_pp = -ct * w;
    let f_tp = -st * w_p;
    // The point's own motion in the ship frame, ∂f/∂x ẋ + ∂f/∂y ẏ + ∂f/∂h ḣ: a luff that raises
    // the sheave is the crane's motion, not the sea's (z_p is about the point's present height).
    let own = -st * p.vel.x_m + ct * sp * p.vel.y_m + (ct * cp - 1.0) * p.vel.z_m;
    Motion {
        pos_m: ship.heave.pos_m + f,
        vel_m_s: ship.heave.vel_m_s + f_t * td + f_p * pd + own,
        acc_m_s2: ship.heave.acc_m_s2
            + f_t * tdd
            + f_p * pdd
            + f_tt * td * td
            + 2.0 * f_tp * td * pd
            + f_pp * pd * pd,
    }
}

/// The heave at `to` from the heave measured at `from` and the ship's pitch and roll [rad, with
/// rates and accelerations]: the heave at the origin is the measured less the lever arm's part at
/// `from` ([`point_motion`] with no heave), and `to` moves with it and its own lever arm. What a
/// receiver does with a unit's heave, roll and pitch to have the heave at the sheave.
pub fn transfer(
    at_from: Motion,
    pitch: Motion,
    roll: Motion,
    from: &Moving,
    to: &Moving,
) -> Motion {
    let angles = ShipMotion {
        heave: Motion::default(),
        pitch,
        roll,
    };
    let lever = point_motion(&angles, from);
    let origin = Motion {
        pos_m: at_from.pos_m - lever.pos_m,
        vel_m_s: at_from.vel_m_s - lever.vel_m_s,
        acc_m_s2: at_from.acc_m_s2 - lever.acc_m_s2,
    };
    point_motion(
        &ShipMotion {
            heave: origin,
            ..angles
        },
        to,
    )
}

/// A scheduled move of the sheave (a crane that slews or luffs): from where it is at `at_s` to
/// `to` over `duration_s`, on the quintic smootherstep (rate and acceleration start and end at 0).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Slew {
    pub at_s: f64,
    pub duration_s: f64,
    pub to: Point,
}

/// Where the sheave is at `t_s` [s] after its slews, in order (each from where the last left it).
pub fn sheave_at(start: Point, slews: &[Slew], t_s: f64) -> Moving {
    let mut from = start;
    for s in slews {
        if t_s < s.at_s {
            break;
        }
        let tau = ((t_s - s.at_s) / s.duration_s).min(1.0);
        let w = tau * tau * tau * (10.0 - 15.0 * tau + 6.0 * tau * tau);
        let w1 = if tau < 1.0 {
            30.0 * tau * tau * (1.0 - tau) * (1.0 - tau) / s.duration_s
        } else {
            0.0
        };
        let lerp = |a: f64, b: f64| a + w * (b - a);
        let rate = |a: f64, b: f64| w1 * (b - a);
        let at = Point {
            x_m: lerp(from.x_m, s.to.x_m),
            y_m: lerp(from.y_m, s.to.y_m),
            z_m: lerp(from.z_m, s.to.z_m),
        };
        if tau < 1.0 {
            return Moving {
                at,
                vel: Point {
                    x_m: rate(from.x_m, s.to.x_m),
                    y_m: rate(from.y_m, s.to.y_m),
                    z_m: rate(from.z_m, s.to.z_m),
                },
            };
        }
        from = s.to;
    }
    Moving {
        at: from,
        vel: Point::default(),
    }
}

/// Live slews the sheave's schedule holds at once besides its scheduled ones (`ahc ctl set
/// sheave.*`): room reserved at the start, so that adding one on the 1 kHz path allocates
/// nothing; a slew that has ended leaves the schedule ([`compact`]), so a run may have any number
/// of them, this many under way or waiting at a time.
pub const LIVE_SLEWS: usize = 64;

/// The peak speed of a live slew, m/s: a deck crane's tip slewing or luffing (the smootherstep's
/// peak rate is 1.875 × distance / duration).
pub const SLEW_PEAK_M_S: f64 = 0.5;

/// The shortest live slew, s: a move of a few centimetres still takes this long.
pub const SLEW_MIN_S: f64 = 1.0;

/// The duration of a live slew over `from` → `to` at [`SLEW_PEAK_M_S`], s.
pub fn slew_duration_s(from: Point, to: Point) -> f64 {
    let d =
        ((to.x_m - from.x_m).powi(2) + (to.y_m - from.y_m).powi(2) + (to.z_m - from.z_m).powi(2))
            .sqrt();
    (1.875 * d / SLEW_PEAK_M_S).max(SLEW_MIN_S)
}

/// Why a live slew was not added.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum SlewRefused {
    #[error("no sheave moves here: the heave is one signal, not a point on a vessel")]
    NoSheave,
    #[error("{LIVE_SLEWS} live slews are waiting already")]
    Full,
    #[error("not a slew: its duration and target must be finite, the duration > 0")]
    Invalid,
}

/// Where a slew asked for `s.at_s` can start in `slews` at `now_s` [s]: not before now (a tick
/// already produced keeps its sheave) nor before the last slew has ended (they are in time
/// order, each from where the last left it).
pub fn slew_start_s(slews: &[Slew], s: &Slew, now_s: f64) -> f64 {
    let last_end = slews.last().map_or(0.0, |l| l.at_s + l.duration_s);
    s.at_s.max(now_s).max(last_end)
}

/// Takes the slews of `slews` that have ended by `now_s` [s] out of it, `start` moved to where
/// they left the sheave: [`sheave_at`] gives the same, to the bit, at `now_s` and after.
/// Allocation-free.
pub fn compact(start: &mut Point, slews: &mut Vec<Slew>, now_s: f64) {
    let ended = slews
        .iter()
        .take_while(|s| s.at_s + s.duration_s <= now_s)
        .count();
    if let Some(last) = ended.checked_sub(1).map(|i| slews[i]) {
        *start = last.to;
        slews.drain(..ended);
    }
}

/// `slews` with room for [`LIVE_SLEWS`] more.
pub fn with_live_room(slews: &[Slew]) -> Vec<Slew> {
    let mut v = Vec::with_capacity(slews.len() + LIVE_SLEWS);
    v.extend_from_slice(slews);
    v
}

/// Whether `slews` has room for a live slew without allocating.
pub fn has_room(slews: &Vec<Slew>) -> bool {
    slews.len() < slews.capacity()
}

/// The sheave's schedule as `ahc ctl` sees it (rt-controller's control service): where the sheave
/// starts, the slews so far (scheduled and live), and the box a target must be in. It plans a
/// live slew from where the last one leaves the sheave, by the rule `HeaveSource::slew_sheave`
/// (in `crate::source`) runs it by, so that the reply says what the feeder will do.
#[derive(Debug, Clone, PartialEq)]
pub struct SheavePlan {
    pub start: Point,
    pub slews: Vec<Slew>,
    /// Each coordinate's range, ship frame, m: x, y, z.
    pub bounds: [(f64, f64); 3],
    /// Slews the feeder's schedule holds at most: the scheduled ones and [`LIVE_SLEWS`].
    pub room: usize,
}

/// A sheave coordinate by name, in `ahc ctl set sheave.<name>`.
pub const SHEAVE_COORDS: [&str; 3] = ["x_m", "y_m", "z_m"];

impl SheavePlan {
    /// A plan from `start` and its scheduled `slews`, the targets bounded to a deck crane's
    /// working range about a hull of `length_m` × `beam_m` (30 m past the hull's ends and sides,
    /// 0-80 m above the waterline): a bound against a mistyped number, not a crane's model.
    pub fn new(start: Point, slews: Vec<Slew>, length_m: f64, beam_m: f64) -> Self {
        let (hx, hy) = (length_m / 2.0 + 30.0, beam_m / 2.0 + 30.0);
        Self {
            start,
            room: slews.len() + LIVE_SLEWS,
            slews,
            bounds: [(-hx, hx), (-hy, hy), (0.0, 80.0)],
        }
    }

    /// Where the sheave is once every slew planned has run.
    pub fn end(&self) -> Point {
        self.slews.last().map_or(self.start, |s| s.to)
    }

    /// A live slew of coordinate `coord` (`x_m`, `y_m`, `z_m`) to `value` [m], from the end of the
    /// plan, starting not before `earliest_s` [s]: checked, planned and kept. `Err` says why not.
    /// `now_s`: the controller's time, which the feeder's is at or past, so the slews this plan
    /// takes out as ended the feeder has taken out too, and a slew it has room for, so has the
    /// feeder.
    pub fn plan(
        &mut self,
        coord: &str,
        value: f64,
        earliest_s: f64,
        now_s: f64,
    ) -> Result<Slew, String> {
        let Some(i) = SHEAVE_COORDS.iter().position(|c| *c == coord) else {
            return Err(format!(
                "sheave.{coord}: no such coordinate (sheave.x_m, sheave.y_m, sheave.z_m)"
            ));
        };
        let (lo, hi) = self.bounds[i];
        if !(value.is_finite() && (lo..=hi).contains(&value)) {
            return Err(format!(
                "sheave.{coord}: {value} is outside [{lo}, {hi}] m (ship frame)"
            ));
        }
        compact(&mut self.start, &mut self.slews, now_s);
        if self.slews.len() >= self.room {
            return Err(format!("{LIVE_SLEWS} live slews are waiting already"));
        }
        let from = self.end();
        let mut to = from;
        *[&mut to.x_m, &mut to.y_m, &mut to.z_m][i] = value;
        let asked = Slew {
            at_s: earliest_s,
            duration_s: slew_duration_s(from, to),
            to,
        };
        let s = Slew {
            at_s: slew_start_s(&self.slews, &asked, earliest_s),
            ..asked
        };
        self.slews.push(s);
        Ok(s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    /// The shipped vessel's hull (config/vessels/ocv-90.toml).
    const OCV: Hull = Hull {
        length_m: 90.0,
        beam_m: 20.0,
        draught_m: 6.0,
        block_coefficient: 0.7,
        roll_period_s: 11.0,
        roll_damping_ratio: 0.1,
    };

    /// Long waves: the ship follows the surface (heave 1, pitch the slope −∂ζ/∂x = i k cos β,
    /// roll the slope ∂ζ/∂y = −i k sin β); short waves: nothing moves it. At every heading.
    #[test]
    fn the_transfer_functions_have_their_limits() {
        for deg in [0.0, 30.0, 90.0, 135.0, 180.0, 250.0] {
            let beta = f64::to_radians(deg);
            let w = 0.05;
            let k = w * w / G;
            let r = raos(&OCV, w, beta, 0.0);
            assert!(
                (r.heave.re - 1.0).abs() < 5e-3 && r.heave.im.abs() < 1e-3,
                "{deg}: {r:?}"
            );
            let slope_x = k * beta.cos();
            let slope_y = -k * beta.sin();
            let close =
                |got: C64, want: f64| got.re.abs() < 2e-2 * k && (got.im - want).abs() < 2e-2 * k;
            assert!(
                close(r.pitch, slope_x),
                "{deg}: pitch {:?} against i·{slope_x}",
                r.pitch
            );
            assert!(
                close(r.roll, slope_y),
                "{deg}: roll {:?} against i·{slope_y}",
                r.roll
            );
            let short = raos(&OCV, 4.0, beta, 0.0);
            // A 3.9 m wave against a 90 m hull: under 5 % of its height, 1 mrad per metre.
            for (what, v, most) in [
                ("heave", short.heave, 0.05),
                ("pitch", short.pitch, 1e-3),
                ("roll", short.roll, 1e-3),
            ] {
                assert!(v.abs() < most, "{deg}: {what} {v:?} at 4 rad/s");
            }
        }
        // Head and following seas do not roll the ship; beam seas do not pitch it.
        assert!(raos(&OCV, 0.6, PI, 0.0).roll.abs() < 1e-15);
        assert!(raos(&OCV, 0.6, PI / 2.0, 0.0).pitch.abs() < 1e-15);
    }

    /// The roll resonates at its natural period, amplified by 1/(2ζ) over the slope there.
    #[test]
    fn the_roll_resonates_at_its_period() {
        let wn = 2.0 * PI / OCV.roll_period_s;
        let at = |w: f64| raos(&OCV, w, PI / 2.0, 0.0).roll.abs() / (w * w / G);
        let peak = at(wn);
        assert!(
            peak > 4.0 && peak < 1.0 / (2.0 * OCV.roll_damping_ratio),
            "{peak}"
        );
        assert!(at(0.8 * wn) < peak && at(1.2 * wn) < peak);
    }

    /// A box barge 90 × 20 × 6 m (C_B 1) against capytaine's boundary-element solution of the
    /// same box (`scripts/vessel-rao-table.py --check`, 30 × 8 × 3 panels a side): heave in head and beam
    /// seas, pitch over the wave slope in head seas. At long waves (ω ≤ 0.6 rad/s) each is within
    /// 0.16 of the BEM. Over the paper's sea (JONSWAP H_s 1 m, T_p 8 s, on 0.4-1.2 rad/s, the BEM
    /// interpolated between its six frequencies) the closed form's RMS is 8 % low in beam seas
    /// (0.307 m against 0.333: the heave resonance is there) and 22-31 % low in head seas (heave
    /// 0.054 m against 0.069, pitch 0.30° against 0.43°): a design estimate, on the low side.
    #[test]
    fn the_box_barge_is_near_its_bem_solution() {
        let barge = Hull {
            block_coefficient: 1.0,
            ..OCV
        };
        let omega = [0.4, 0.6, 0.8, 0.9, 1.0, 1.2];
        let bem = [
            [0.932, 0.674, 0.155, 0.221, 0.143, 0.025], // head heave
            [0.964, 0.854, 0.571, 0.224, 0.055, 0.014], // head pitch / k
            [1.013, 1.103, 1.531, 1.520, 0.772, 0.200], // beam heave
        ];
        let closed = |w: f64| {
            let k = w * w / G;
            let (head, beam) = (raos(&barge, w, PI, 0.0), raos(&barge, w, PI / 2.0, 0.0));
            [head.heave.abs(), head.pitch.abs() / k, beam.heave.abs()]
        };
        for (i, &w) in omega.iter().enumerate().filter(|(_, w)| **w <= 0.6) {
            for (j, got) in closed(w).into_iter().enumerate() {
                assert!(
                    (got - bem[j][i]).abs() <= 0.16,
                    "{j} at {w}: {got:.3} against {}",
                    bem[j][i]
                );
            }
        }
        let sea = crate::JonswapSpec::new(1.0, 8.0, 0);
        let interp = |row: &[f64; 6], w: f64| {
            let i = omega.iter().rposition(|&o| o <= w).unwrap_or(0).min(4);
            let f = (w - omega[i]) / (omega[i + 1] - omega[i]);
            row[i] + f * (row[i + 1] - row[i])
        };
        let (mut cf, mut be) = ([0.0; 3], [0.0; 3]);
        for n in 0..=800 {
            let w = 0.4 + 0.001 * n as f64;
            let (s, k) = (sea.shape(w), w * w / G);
            let unit = [1.0, k, 1.0];
            for j in 0..3 {
                cf[j] += (closed(w)[j] * unit[j]).powi(2) * s;
                be[j] += (interp(&bem[j], w) * unit[j]).powi(2) * s;
            }
        }
        let ratio: Vec<f64> = (0..3).map(|j| (cf[j] / be[j]).sqrt()).collect();
        assert!(
            (0.69..0.8).contains(&ratio[0]),
            "head heave RMS ratio {}",
            ratio[0]
        );
        assert!(
            (0.65..0.75).contains(&ratio[1]),
            "head pitch RMS ratio {}",
            ratio[1]
        );
        assert!(
            (0.88..0.96).contains(&ratio[2]),
            "beam heave RMS ratio {}",
            ratio[2]
        );
    }

    /// For small angles the point's heave is z + y φ − x θ; its rate and acceleration are the
    /// derivatives of its position (central differences of a motion given in closed form).
    #[test]
    fn a_point_moves_with_the_lever_arm() {
        let p = Moving {
            at: Point {
                x_m: -20.0,
                y_m: -15.0,
                z_m: 12.0,
            },
            vel: Point::default(),
        };
        let ship = |t: f64| {
            let osc = |a: f64, w: f64, ph: f64| Motion {
                pos_m: a * (w * t + ph).cos(),
                vel_m_s: -a * w * (w * t + ph).sin(),
                acc_m_s2: -a * w * w * (w * t + ph).cos(),
            };
            ShipMotion {
                heave: osc(0.4, 0.7, 0.1),
                pitch: osc(0.02, 0.8, 1.0),
                roll: osc(0.05, 0.55, 2.0),
            }
        };
        let small = ShipMotion {
            heave: Motion {
                pos_m: 0.1,
                ..Default::default()
            },
            pitch: Motion {
                pos_m: 1e-4,
                ..Default::default()
            },
            roll: Motion {
                pos_m: -2e-4,
                ..Default::default()
            },
        };
        let linear = 0.1 + (-15.0) * (-2e-4) - (-20.0) * 1e-4;
        assert!((point_motion(&small, &p).pos_m - linear).abs() < 1e-6);
        let h = 1e-4;
        for t in [0.0, 1.3, 7.7] {
            let (a, m, b) = (
                point_motion(&ship(t - h), &p),
                point_motion(&ship(t), &p),
                point_motion(&ship(t + h), &p),
            );
            let rate = (b.pos_m - a.pos_m) / (2.0 * h);
            let acc = (b.pos_m - 2.0 * m.pos_m + a.pos_m) / (h * h);
            assert!(
                (rate - m.vel_m_s).abs() < 1e-7,
                "{t}: rate {rate} against {}",
                m.vel_m_s
            );
            assert!(
                (acc - m.acc_m_s2).abs() < 1e-4,
                "{t}: acc {acc} against {}",
                m.acc_m_s2
            );
        }
    }

    /// The receiver's transfer from the MRU to the sheave gives the sheave's own motion, for any
    /// point and any angles (it removes the MRU's lever arm and adds the sheave's).
    #[test]
    fn the_transfer_takes_the_mru_heave_to_the_sheave() {
        let m = |pos_m: f64, vel_m_s: f64, acc_m_s2: f64| Motion {
            pos_m,
            vel_m_s,
            acc_m_s2,
        };
        let ship = ShipMotion {
            heave: m(0.3, -0.2, 0.15),
            pitch: m(0.01, 0.004, -0.002),
            roll: m(-0.03, 0.01, 0.005),
        };
        let mru = Moving {
            at: Point {
                x_m: 3.0,
                y_m: 1.0,
                z_m: -2.0,
            },
            vel: Point::default(),
        };
        let sheave = Moving {
            at: Point {
                x_m: -20.0,
                y_m: -15.0,
                z_m: 20.0,
            },
            vel: Point {
                x_m: 0.0,
                y_m: -0.5,
                z_m: 0.0,
            },
        };
        let got = transfer(
            point_motion(&ship, &mru),
            ship.pitch,
            ship.roll,
            &mru,
            &sheave,
        );
        let want = point_motion(&ship, &sheave);
        for (g, w) in [
            (got.pos_m, want.pos_m),
            (got.vel_m_s, want.vel_m_s),
            (got.acc_m_s2, want.acc_m_s2),
        ] {
            assert!((g - w).abs() < 1e-12, "{got:?} against {want:?}");
        }
    }

    /// A live slew is planned from where the plan leaves the sheave, one coordinate changed, at
    /// the crane's speed, after the slew before it; a target off the crane's range, an unknown
    /// coordinate and one slew past the reserve are refused.
    #[test]
    fn a_sheave_plan_moves_one_coordinate_after_the_last_slew() {
        let start = Point {
            x_m: -20.0,
            y_m: -15.0,
            z_m: 20.0,
        };
        let scheduled = Slew {
            at_s: 10.0,
            duration_s: 5.0,
            to: Point { y_m: -5.0, ..start },
        };
        let mut p = SheavePlan::new(start, vec![scheduled], 90.0, 20.0);
        let s = p.plan("x_m", -10.0, 3.0, 2.8).unwrap();
        assert_eq!(
            s.to,
            Point {
                x_m: -10.0,
                ..scheduled.to
            }
        );
        assert_eq!(s.at_s, 15.0);
        assert_eq!(s.duration_s, 1.875 * 10.0 / SLEW_PEAK_M_S);
        let short = p.plan("z_m", 20.01, 100.0, 99.8).unwrap();
        assert_eq!((short.at_s, short.duration_s), (100.0, SLEW_MIN_S));
        let refused = |p: &mut SheavePlan, c: &str, v: f64| p.plan(c, v, 0.0, 0.0).unwrap_err();
        assert!(refused(&mut p, "y_m", 41.0).contains("outside [-40, 40]"));
        assert!(refused(&mut p, "z_m", f64::NAN).contains("outside"));
        assert!(refused(&mut p, "yaw", 1.0).contains("no such coordinate"));
        // The three before have ended by 120 s and leave the plan; it fills to its room (the
        // scheduled slew's place and 64), and the next is refused.
        for i in 0..p.room {
            p.plan("y_m", i as f64 / 10.0, 120.0, 120.0).unwrap();
        }
        assert_eq!(p.start, short.to);
        let full = p.plan("y_m", 1.0, 120.0, 120.0).unwrap_err();
        assert!(full.contains("waiting already"), "{full}");
        // Once they have run, there is room again.
        let end = p.slews.last().map(|s| s.at_s + s.duration_s).unwrap();
        assert!(p.plan("y_m", 1.0, end, end).is_ok());
        assert_eq!(p.slews.len(), 1);
    }

    /// Taking the ended slews out changes nowhere the sheave is from then on, to the bit.
    #[test]
    fn compacting_the_schedule_keeps_the_sheave_where_it_is() {
        let mut start = Point {
            x_m: -20.0,
            y_m: -15.0,
            z_m: 20.0,
        };
        let mut slews = Vec::new();
        for i in 0..5 {
            slews.push(Slew {
                at_s: 3.0 * i as f64,
                duration_s: 2.5,
                to: Point {
                    y_m: -15.0 + i as f64,
                    ..start
                },
            });
        }
        let at = |start, slews: &[Slew]| -> Vec<Moving> {
            (700..1600)
                .map(|i| sheave_at(start, slews, i as f64 * 0.01))
                .collect()
        };
        let before = at(start, &slews);
        compact(&mut start, &mut slews, 7.0);
        assert_eq!(slews.len(), 3);
        assert_eq!(before, at(start, &slews));
    }

    /// A slew goes from where the sheave is to where it is told, smoothly, and stays.
    #[test]
    fn a_slew_moves_the_sheave_smoothly() {
        let start = Point {
            x_m: -20.0,
            y_m: -5.0,
            z_m: 10.0,
        };
        let to = Point {
            y_m: -15.0,
            ..start
        };
        let slews = [Slew {
            at_s: 10.0,
            duration_s: 20.0,
            to,
        }];
        assert_eq!(sheave_at(start, &slews, 5.0).at, start);
        let mid = sheave_at(start, &slews, 20.0);
        assert!((mid.at.y_m + 10.0).abs() < 1e-12 && (mid.vel.y_m + 0.9375).abs() < 1e-12);
        let end = sheave_at(start, &slews, 40.0);
        assert_eq!((end.at, end.vel), (to, Point::default()));
    }
}
