//! The ship in the JONSWAP sea, a tick at a time (issue 29): each wave harmonic of
//! [`crate::JonswapSpec`] (the same seeded frequencies, phases and amplitudes as the sea of a
//! heave scenario) moves the ship through the transfer functions of [`crate::vessel`], at the
//! encounter frequency; the sheave's and the MRU's vertical motion follow from
//! [`vessel::point_motion`].
//!
//! Deadline: [`ShipSea::next_pair`] runs in the heave source's tick (the feeder's 1 kHz phase);
//! it does not allocate: every array is built in [`ShipSea::new`].

use crate::vessel::{self, Hull, Point, ShipMotion, Slew};
use crate::{HeaveError, JonswapSpec, Motion};

/// A vessel in a sea, and the two points on it that matter.
#[derive(Debug, Clone, PartialEq)]
pub struct VesselSpec {
    /// The sea: wave elevation (its H_s is the waves', not the ship's).
    pub sea: JonswapSpec,
    pub hull: Hull,
    /// Speed ahead, m/s (0: station keeping, the usual case for a lift).
    pub speed_m_s: f64,
    /// Where the waves go, against the bow: 180° head seas, 90° beam seas from starboard.
    pub wave_heading_deg: f64,
    /// The motion reference unit's mounting point, ship frame, m.
    pub mru: Point,
    /// The sheave the load hangs from at t = 0, ship frame, m.
    pub sheave: Point,
    /// Scheduled moves of the sheave, in time order.
    pub slews: Vec<Slew>,
    /// Where the lever arm from the MRU to the sheave is taken into account.
    pub lever_arm: LeverArm,
    /// The transfer functions from a table (`crate::rao`) in place of the hull's closed form;
    /// the hull's dimensions still bound the sheave's live slews.
    pub rao: Option<std::sync::Arc<crate::rao::RaoTable>>,
}

/// Where the lever arm from the MRU to the sheave is taken into account.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LeverArm {
    /// The receiver: the unit reports heave at its own mounting point with its roll and pitch;
    /// the receiver estimates the three and takes them to where the sheave is at the tick (a
    /// slewing crane moves it).
    Receiver,
    /// The unit: it reports heave at a monitoring point set to the sheave (the units' own
    /// lever-arm setting; it cannot follow a crane that slews).
    Unit,
    /// Nowhere: the MRU's own heave used at the sheave as if the two were one point (the naive
    /// baseline).
    None,
}

impl LeverArm {
    pub const ALL: [LeverArm; 3] = [LeverArm::Receiver, LeverArm::Unit, LeverArm::None];

    /// The name in a scenario's `[vessel] lever_arm`.
    pub fn name(self) -> &'static str {
        match self {
            LeverArm::Receiver => "receiver",
            LeverArm::Unit => "unit",
            LeverArm::None => "none",
        }
    }
}

impl VesselSpec {
    /// The vessel of a heave source, if it is one.
    pub fn of(spec: &crate::HeaveSpec) -> Option<&VesselSpec> {
        match spec {
            crate::HeaveSpec::Vessel(v) => Some(v),
            _ => None,
        }
    }

    pub(crate) fn check(&self) -> Result<(), HeaveError> {
        self.hull.check()?;
        let refuse = |field, reason| Err(HeaveError::Vessel { field, reason });
        if !(self.speed_m_s.is_finite() && self.speed_m_s >= 0.0) {
            return refuse("speed_m_s", "must be a finite number >= 0");
        }
        if !self.wave_heading_deg.is_finite() {
            return refuse("wave_heading_deg", "must be a finite number");
        }
        if let Some(t) = &self.rao {
            let (lo, hi) = t.headings_deg();
            if !(lo..=hi).contains(&self.wave_heading_deg) {
                return refuse("wave_heading_deg", "outside the headings of the rao table");
            }
            if self.speed_m_s != 0.0 {
                return refuse(
                    "speed_m_s",
                    "must be 0 with a rao table (its frequencies are the waves' at zero speed)",
                );
            }
        }
        let points = [self.mru, self.sheave]
            .into_iter()
            .chain(self.slews.iter().map(|s| s.to));
        if points
            .flat_map(|p| [p.x_m, p.y_m, p.z_m])
            .any(|v| !v.is_finite())
        {
            return refuse(
                "mru",
                "every coordinate of mru, sheave and slew.to must be a finite number",
            );
        }
        let mut end = f64::NEG_INFINITY;
        for s in &self.slews {
            if !(s.duration_s.is_finite() && s.duration_s > 0.0) {
                return refuse("slew.duration_s", "must be a finite number > 0");
            }
            if !(s.at_s.is_finite() && s.at_s >= end) {
                return refuse(
                    "slew.at_s",
                    "slews must be in time order, each after the last has ended",
                );
            }
            end = s.at_s + s.duration_s;
        }
        Ok(())
    }
}

/// The ship's motion and where it puts the sheave and the MRU, at one tick.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct VesselTick {
    /// Heave at the origin, pitch and roll.
    pub ship: ShipMotion,
    /// The MRU's own vertical motion (what a unit without a lever arm reports), m.
    pub at_mru: Motion,
    /// Where the sheave is, ship frame, m.
    pub sheave: Point,
}

/// The ship, advanced a tick at a time by rotating each harmonic's phasor at its encounter
/// frequency; re-synchronised to the exact phase every [`RESYNC_TICKS`] ticks.
#[derive(Debug, Clone)]
pub(crate) struct ShipSea {
    /// Complex amplitude a·H(ω) of each degree of freedom per harmonic: heave [m], pitch and
    /// roll [rad], against `e^{i(ω_e t + ε)}`.
    amp: [Vec<(f64, f64)>; 3],
    omega_e: Vec<f64>,
    phase: Vec<f64>,
    c: Vec<f64>,
    s: Vec<f64>,
    rc: Vec<f64>,
    rs: Vec<f64>,
    rc_half: Vec<f64>,
    rs_half: Vec<f64>,
    tick_s: f64,
    k: u64,
}

const RESYNC_TICKS: u64 = 1000;

impl ShipSea {
    pub(crate) fn new(spec: &VesselSpec, tick_s: f64) -> Result<Self, HeaveError> {
        spec.check()?;
        crate::jonswap::check(&spec.sea)?;
        let (omega, phase, a) = crate::jonswap::harmonics(&spec.sea);
        let beta = spec.wave_heading_deg.to_radians();
        let raos: Vec<_> = omega
            .iter()
            .map(|&w| match &spec.rao {
                Some(t) => t.at(w, spec.wave_heading_deg),
                None => vessel::raos(&spec.hull, w, beta, spec.speed_m_s),
            })
            .collect();
        let amp = |f: fn(&vessel::Raos) -> vessel::C64| -> Vec<(f64, f64)> {
            raos.iter()
                .zip(&a)
                .map(|(r, a)| (a * f(r).re, a * f(r).im))
                .collect()
        };
        let omega_e: Vec<f64> = omega
            .iter()
            .map(|&w| vessel::encounter_frequency(w, beta, spec.speed_m_s))
            .collect();
        let half = 0.5 * tick_s;
        let rot = |h: f64, f: fn(f64) -> f64| omega_e.iter().map(|w| f(w * h)).collect::<Vec<_>>();
        Ok(Self {
            amp: [amp(|r| r.heave), amp(|r| r.pitch), amp(|r| r.roll)],
            c: phase.iter().map(|p| p.cos()).collect(),
            s: phase.iter().map(|p| p.sin()).collect(),
            rc: rot(tick_s, f64::cos),
            rs: rot(tick_s, f64::sin),
            rc_half: rot(half, f64::cos),
            rs_half: rot(half, f64::sin),
            omega_e,
            phase,
            tick_s,
            k: 0,
        })
    }

    /// `Re Σ A e^{iψ}` with its two time derivatives, for the phasors `(c, s)` = e^{iψ}.
    fn dof(amp: &[(f64, f64)], w: &[f64], c: impl Fn(usize) -> (f64, f64)) -> Motion {
        let mut m = Motion::default();
        for (i, ((re, im), w)) in amp.iter().zip(w).enumerate() {
            let (c, s) = c(i);
            let x = re * c - im * s;
            m.pos_m += x;
            m.vel_m_s -= w * (re * s + im * c);
            m.acc_m_s2 -= w * w * x;
        }
        m
    }

    fn sample(&self, phasor: impl Fn(usize) -> (f64, f64) + Copy) -> ShipMotion {
        let w = &self.omega_e;
        ShipMotion {
            heave: Self::dof(&self.amp[0], w, phasor),
            pitch: Self::dof(&self.amp[1], w, phasor),
            roll: Self::dof(&self.amp[2], w, phasor),
        }
    }

    /// The ship at this tick and half a tick on; then advances to the next tick.
    pub(crate) fn next_pair(&mut self) -> (ShipMotion, ShipMotion) {
        let now = self.sample(|i| (self.c[i], self.s[i]));
        let mid = self.sample(|i| {
            let (hc, hs) = (self.rc_half[i], self.rs_half[i]);
            (
                self.c[i] * hc - self.s[i] * hs,
                self.s[i] * hc + self.c[i] * hs,
            )
        });
        self.k += 1;
        if self.k.is_multiple_of(RESYNC_TICKS) {
            let t = self.k as f64 * self.tick_s;
            for i in 0..self.c.len() {
                (self.s[i], self.c[i]) = (self.omega_e[i] * t + self.phase[i]).sin_cos();
            }
        } else {
            for i in 0..self.c.len() {
                let (c, s) = (self.c[i], self.s[i]);
                (self.c[i], self.s[i]) = (
                    c * self.rc[i] - s * self.rs[i],
                    s * self.rc[i] + c * self.rs[i],
                );
            }
        }
        (now, mid)
    }
}

/// The shipped 90 m vessel in the paper's kind of sea, waves from `heading` [deg], the sheave
/// 20 m aft, 15 m to starboard and 20 m up from the MRU (the tests' ship).
#[cfg(test)]
pub(crate) fn test_spec(heading: f64) -> VesselSpec {
    VesselSpec {
        sea: JonswapSpec::new(1.0, 8.0, 1),
        hull: Hull {
            length_m: 90.0,
            beam_m: 20.0,
            draught_m: 6.0,
            block_coefficient: 0.7,
            roll_period_s: 11.6,
            roll_damping_ratio: 0.1,
        },
        speed_m_s: 0.0,
        wave_heading_deg: heading,
        mru: Point::default(),
        sheave: Point {
            x_m: -20.0,
            y_m: -15.0,
            z_m: 20.0,
        },
        slews: Vec::new(),
        lever_arm: LeverArm::Receiver,
        rao: None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::vessel::{Moving, point_motion};

    fn spec(heading: f64) -> VesselSpec {
        test_spec(heading)
    }

    /// The rotated phasors give the harmonics' sum evaluated directly, now and half a tick on,
    /// across two re-synchronisations: at rest, and under way in bow seas, where each harmonic
    /// turns at its encounter frequency ω_e = ω − k U cos β (faster than ω heading into the
    /// waves) with the transfer functions at that speed.
    #[test]
    fn the_rotated_phasors_equal_the_direct_sum() {
        for speed in [0.0, 5.0] {
            let s = VesselSpec {
                speed_m_s: speed,
                ..spec(135.0)
            };
            phasors_equal_the_direct_sum(&s);
        }
        let beta = 135f64.to_radians();
        let w = 0.8;
        let we = vessel::encounter_frequency(w, beta, 5.0);
        assert!(
            (we - (w + w * w / 9.81 * 5.0 * (0.5f64).sqrt())).abs() < 1e-3,
            "{we}"
        );
    }

    fn phasors_equal_the_direct_sum(s: &VesselSpec) {
        let h = 1e-3;
        let mut sea = ShipSea::new(s, h).unwrap();
        let (w, ph, a) = crate::jonswap::harmonics(&s.sea);
        let beta = s.wave_heading_deg.to_radians();
        let direct = |t: f64| {
            let mut m = [Motion::default(); 3];
            for i in 0..w.len() {
                let r = vessel::raos(&s.hull, w[i], beta, s.speed_m_s);
                let we = vessel::encounter_frequency(w[i], beta, s.speed_m_s);
                for (j, c) in [r.heave, r.pitch, r.roll].into_iter().enumerate() {
                    let (sn, cs) = (we * t + ph[i]).sin_cos();
                    let x = a[i] * (c.re * cs - c.im * sn);
                    m[j].pos_m += x;
                    m[j].vel_m_s -= a[i] * we * (c.re * sn + c.im * cs);
                    m[j].acc_m_s2 -= we * we * x;
                }
            }
            m
        };
        for k in 0..2 * RESYNC_TICKS + 300 {
            let (now, mid) = sea.next_pair();
            let t = k as f64 * h;
            for (got, want) in [(now, direct(t)), (mid, direct(t + 0.5 * h))] {
                for (g, d) in [got.heave, got.pitch, got.roll].iter().zip(want) {
                    assert!(
                        (g.pos_m - d.pos_m).abs() < 1e-10,
                        "tick {k}: {g:?} against {d:?}"
                    );
                    assert!((g.vel_m_s - d.vel_m_s).abs() < 1e-10, "tick {k}");
                    assert!((g.acc_m_s2 - d.acc_m_s2).abs() < 1e-10, "tick {k}");
                }
            }
        }
    }

    /// The paper's kind of sea (H_s 1 m, T_p 8 s) on the shipped hull: head seas heave it
    /// 0.05 m RMS and pitch it 0.3°, which moves the sheave 20 m aft 0.12 m RMS, twice the
    /// heave; beam seas heave it 0.3 m and roll it 0.6° with no pitch (over 600 s).
    #[test]
    fn the_ship_moves_as_its_transfer_functions_say() {
        let rms = |heading: f64| {
            let s = spec(heading);
            let mut sea = ShipSea::new(&s, 1e-2).unwrap();
            let p = Moving {
                at: s.sheave,
                vel: Point::default(),
            };
            let n = 60_000;
            let mut sum = [0.0; 4];
            for _ in 0..n {
                let (m, _) = sea.next_pair();
                let z = point_motion(&m, &p).pos_m;
                for (acc, x) in sum
                    .iter_mut()
                    .zip([m.heave.pos_m, m.pitch.pos_m, m.roll.pos_m, z])
                {
                    *acc += x * x;
                }
            }
            sum.map(|x| (x / n as f64).sqrt())
        };
        let [heave, pitch, roll, sheave] = rms(180.0);
        assert!((0.04..0.07).contains(&heave), "head heave {heave}");
        assert!(
            (0.25..0.4).contains(&pitch.to_degrees()),
            "head pitch {}°",
            pitch.to_degrees()
        );
        assert!(
            roll < 1e-12 && (0.1..0.15).contains(&sheave),
            "head roll {roll}, sheave {sheave}"
        );
        let [heave, pitch, roll, _] = rms(90.0);
        assert!((0.25..0.4).contains(&heave), "beam heave {heave}");
        assert!(pitch < 1e-12, "beam pitch {pitch}");
        assert!(
            (0.4..0.9).contains(&roll.to_degrees()),
            "beam roll {}°",
            roll.to_degrees()
        );
    }
}
