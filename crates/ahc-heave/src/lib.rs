//! Ship heave for the scenarios: where the disturbance of an AHC run comes from.
//!
//! A [`HeaveGenerator`] produces one [`HeaveTick`] per control tick, in order, without allocating:
//! the measured heave the controller sees at the tick, the true heave kinematics, and the heave
//! acceleration at mid-tick that the plant applies to the load over the tick. Heave is positive **up**.

mod jonswap;
pub mod rao;
mod recorded;
mod ship;
pub mod source;
mod spline;
pub mod vessel;

pub use jonswap::JonswapSpec;
pub use recorded::{Recording, RecordingError, RecordingFormat};
pub use ship::{LeverArm, VesselSpec, VesselTick};
pub use spline::CubicSpline;

/// Heave kinematics at one instant: m, m/s, m/s², positive up (the project's one motion type).
pub use ahc_types::Motion;

/// What one control tick gets from the heave source.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct HeaveTick {
    /// Tick time, s.
    pub t_s: f64,
    /// The true heave the load moves with at the tick (a vessel's: at the sheave), m.
    pub measured: Motion,
    /// Heave acceleration at mid-tick, applied to the load over the tick, m/s² (0 for a step).
    pub load_acc_mid_m_s2: f64,
    /// What the motion sensor's heave is of: `measured`, or on a vessel whose unit reports at
    /// its own mounting point ([`LeverArm::Receiver`], [`LeverArm::None`]) the MRU's heave.
    pub sensed: Motion,
    /// The ship's motion and its points (a vessel scenario).
    pub vessel: Option<VesselTick>,
}

/// The shape of the heave signal.
#[derive(Debug, Clone, PartialEq)]
pub enum HeaveSpec {
    /// No heave.
    Still,
    /// A step of the *measured* heave only (the paper's rigid-rope step): no acceleration reaches
    /// the load, the controller sees the heave jump.
    Step { amplitude_m: f64, at_s: f64 },
    /// `A sin(2π t / T)`.
    Sine { amplitude_m: f64, period_s: f64 },
    /// Irregular sea from a JONSWAP spectrum.
    Jonswap(JonswapSpec),
    /// Recorded heave, interpolated with a natural cubic spline.
    Recorded(Recording),
    /// A vessel in a JONSWAP sea: the heave at its sheave (issue 29).
    Vessel(Box<VesselSpec>),
}

/// How the heave signal is scaled.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Scale {
    Factor(f64),
    /// Rescale so that the largest |heave| on the tick grid over the run equals this, m
    /// (the paper's measured sea peaks at 0.374 m).
    TargetMax(f64),
}

/// A heave source for a run.
#[derive(Debug, Clone, PartialEq)]
pub struct HeaveConfig {
    pub spec: HeaveSpec,
    pub scale: Scale,
    /// Smooth fade-in, s (0: none). Ignored for a step.
    pub fade_in_s: f64,
    /// Control period, s.
    pub tick_s: f64,
    /// Run duration, s (a recording must cover it; `TargetMax` looks at this span).
    pub duration_s: f64,
}

/// A heave configuration refused. [`HeaveError::field`] names the field (relative to the heave's
/// configuration: `scale.target_max_m`, `jonswap.hs_m`), kept as data.
#[derive(Debug, Clone, PartialEq)]
pub enum HeaveError {
    NonFinite(&'static str),
    NotPositive(&'static str, f64),
    Negative(&'static str, f64),
    /// The run needs `duration_s` of the recording; it covers `available_s`, s.
    RecordingTooShort {
        duration_s: f64,
        available_s: f64,
    },
    /// `target_max_m` asked of a signal that is zero over the run.
    ZeroSignal,
    /// A JONSWAP field (`jonswap.<field>`).
    Jonswap {
        field: &'static str,
        reason: &'static str,
    },
    /// The heave accelerates beyond [`MAX_VESSEL_ACC_M_S2`] at `t_s` (s from the run's start):
    /// no vessel moves so, so the signal is wrong (an outlier a recording kept, a typing error).
    Implausible {
        t_s: f64,
        acc_m_s2: f64,
    },
    /// A vessel's field (`vessel.<field>`).
    Vessel {
        field: &'static str,
        reason: &'static str,
    },
}

/// The largest heave acceleration a vessel can have, m/s²: free fall. Downward a floating hull
/// cannot beat it; upward it is generous too (a wave at its steepness limit H/λ = 1/7 moves the
/// water at π g H / λ ≈ 0.45 g, and a hull heaves less than the water). A signal past it is
/// refused at load, the time named, rather than flung at the simulated load.
pub const MAX_VESSEL_ACC_M_S2: f64 = 9.81;

impl HeaveError {
    /// The field refused.
    pub fn field(&self) -> String {
        match self {
            HeaveError::NonFinite(f)
            | HeaveError::NotPositive(f, _)
            | HeaveError::Negative(f, _) => (*f).to_string(),
            HeaveError::RecordingTooShort { .. } => "duration".into(),
            HeaveError::ZeroSignal => "scale.target_max_m".into(),
            HeaveError::Jonswap { field, .. } => format!("jonswap.{field}"),
            HeaveError::Implausible { .. } => "heave".into(),
            HeaveError::Vessel { field, .. } => format!("vessel.{field}"),
        }
    }

    /// Why, without the field.
    pub fn reason(&self) -> String {
        match self {
            HeaveError::NonFinite(_) => "must be a finite number".into(),
            HeaveError::NotPositive(_, v) => format!("must be > 0 (got {v})"),
            HeaveError::Negative(_, v) => format!("must be >= 0 (got {v})"),
            HeaveError::RecordingTooShort {
                duration_s,
                available_s,
            } => format!(
                "{duration_s} s from the recording's start offset needs data the recording does not have (it covers {available_s:.3} s)"
            ),
            HeaveError::ZeroSignal => {
                "the signal is identically zero over the run, it cannot be rescaled".into()
            }
            HeaveError::Jonswap { reason, .. } | HeaveError::Vessel { reason, .. } => {
                (*reason).to_string()
            }
            HeaveError::Implausible { t_s, acc_m_s2 } => format!(
                "the heave accelerates at {acc_m_s2:.1} m/s² at t = {t_s:.3} s: no vessel heaves so (at most {MAX_VESSEL_ACC_M_S2} m/s², free fall)"
            ),
        }
    }
}

impl std::fmt::Display for HeaveError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}: {}", self.field(), self.reason())
    }
}

impl std::error::Error for HeaveError {}

/// Produces the heave of a run tick by tick.
#[derive(Debug, Clone)]
pub struct HeaveGenerator {
    source: Source,
    scale: f64,
    fade_in_s: f64,
    tick_s: f64,
    k: u64,
}

/// One per run: the size difference between the variants does not matter.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone)]
enum Source {
    Still,
    Step { amplitude_m: f64, at_s: f64 },
    Sine { amplitude_m: f64, omega: f64 },
    Jonswap(jonswap::JonswapSea),
    Recorded { spline: CubicSpline, cursor: usize },
    Ship(Ship),
}

/// A vessel's source: its sea and its two points.
#[derive(Debug, Clone)]
struct Ship {
    sea: ship::ShipSea,
    mru: vessel::Point,
    sheave: vessel::Point,
    slews: Vec<vessel::Slew>,
    lever_arm: LeverArm,
}

impl Ship {
    /// The sheave's motion now, the acceleration it has half a tick on, and the tick's record.
    fn next(&mut self, t: f64, t_mid: f64, fade_s: f64) -> (Motion, f64, Motion, VesselTick) {
        let (now, mid) = self.sea.next_pair();
        let fade_ship = |m: vessel::ShipMotion, t: f64| vessel::ShipMotion {
            heave: fade(m.heave, t, fade_s),
            pitch: fade(m.pitch, t, fade_s),
            roll: fade(m.roll, t, fade_s),
        };
        let (now, mid) = (fade_ship(now, t), fade_ship(mid, t_mid));
        let sheave = vessel::sheave_at(self.sheave, &self.slews, t);
        let sheave_mid = vessel::sheave_at(self.sheave, &self.slews, t_mid);
        let at_sheave = vessel::point_motion(&now, &sheave);
        let acc_mid = vessel::point_motion(&mid, &sheave_mid).acc_m_s2;
        let mru = vessel::Moving {
            at: self.mru,
            vel: vessel::Point::default(),
        };
        let at_mru = vessel::point_motion(&now, &mru);
        let sensed = match self.lever_arm {
            LeverArm::Unit => at_sheave,
            LeverArm::Receiver | LeverArm::None => at_mru,
        };
        let record = VesselTick {
            ship: now,
            at_mru,
            sheave: sheave.at,
        };
        (at_sheave, acc_mid, sensed, record)
    }
}

impl HeaveGenerator {
    pub fn new(cfg: &HeaveConfig) -> Result<Self, HeaveError> {
        check_times(cfg)?;
        let mut g = Self {
            source: Source::new(cfg)?,
            scale: 1.0,
            fade_in_s: cfg.fade_in_s,
            tick_s: cfg.tick_s,
            k: 0,
        };
        if matches!(cfg.spec, HeaveSpec::Vessel(_)) && cfg.scale != Scale::Factor(1.0) {
            return Err(HeaveError::Vessel {
                field: "scale",
                reason: "a vessel's motion comes from its sea: set the waves' hs_m, not a scale or target_max_m",
            });
        }
        g.scale = match cfg.scale {
            Scale::Factor(f) => {
                finite("scale.factor", f)?;
                f
            }
            Scale::TargetMax(target) => {
                finite("scale.target_max_m", target)?;
                if target <= 0.0 {
                    return Err(HeaveError::NotPositive("scale.target_max_m", target));
                }
                let n = (cfg.duration_s / cfg.tick_s).round() as u64;
                let peak = g.peak_abs(n);
                if peak == 0.0 {
                    return Err(HeaveError::ZeroSignal);
                }
                target / peak
            }
        };
        g.check_plausible((cfg.duration_s / cfg.tick_s).round() as u64)?;
        Ok(g)
    }

    /// The first tick of the first `n` whose heave acceleration (measured, or applied to the
    /// load at mid-tick) is beyond [`MAX_VESSEL_ACC_M_S2`], as an error.
    fn check_plausible(&self, n: u64) -> Result<(), HeaveError> {
        let mut probe = self.clone();
        for _ in 0..n {
            let h = probe.next_tick();
            let a = if h.load_acc_mid_m_s2.abs() > h.measured.acc_m_s2.abs() {
                h.load_acc_mid_m_s2
            } else {
                h.measured.acc_m_s2
            };
            // (A NaN is refused too.)
            if a.is_nan() || a.abs() > MAX_VESSEL_ACC_M_S2 {
                return Err(HeaveError::Implausible {
                    t_s: h.t_s,
                    acc_m_s2: a,
                });
            }
        }
        Ok(())
    }

    /// The heave of the next tick (tick 0 at t = 0).
    #[inline]
    pub fn next_tick(&mut self) -> HeaveTick {
        let k = self.k;
        self.k += 1;
        let t = k as f64 * self.tick_s;
        let t_mid = t + 0.5 * self.tick_s;
        let mut on_ship = None;
        let (now, acc_mid, applies) = match &mut self.source {
            Source::Still => (Motion::default(), 0.0, true),
            Source::Step { amplitude_m, at_s } => {
                let pos_m = if t >= *at_s { *amplitude_m } else { 0.0 };
                let s = Motion {
                    pos_m,
                    ..Default::default()
                };
                (s, 0.0, false)
            }
            Source::Sine { amplitude_m, omega } => {
                let s = sine(*amplitude_m, *omega, t);
                let s_mid = sine(*amplitude_m, *omega, t_mid);
                (
                    fade(s, t, self.fade_in_s),
                    fade(s_mid, t_mid, self.fade_in_s).acc_m_s2,
                    true,
                )
            }
            Source::Jonswap(sea) => {
                let (s, s_mid) = sea.next_pair(t_mid < self.fade_in_s);
                (
                    fade(s, t, self.fade_in_s),
                    fade(s_mid, t_mid, self.fade_in_s).acc_m_s2,
                    true,
                )
            }
            Source::Recorded { spline, cursor } => {
                let t0 = spline.start();
                let s = spline.eval(t0 + t, cursor);
                let s_mid = spline.eval(t0 + t_mid, cursor);
                (
                    fade(s, t, self.fade_in_s),
                    fade(s_mid, t_mid, self.fade_in_s).acc_m_s2,
                    true,
                )
            }
            Source::Ship(ship) => {
                let (now, acc_mid, sensed, record) = ship.next(t, t_mid, self.fade_in_s);
                on_ship = Some((sensed, record));
                (now, acc_mid, true)
            }
        };
        let k = self.scale;
        let measured = Motion {
            pos_m: k * now.pos_m,
            vel_m_s: k * now.vel_m_s,
            acc_m_s2: k * now.acc_m_s2,
        };
        HeaveTick {
            t_s: t,
            measured,
            load_acc_mid_m_s2: if applies { k * acc_mid } else { 0.0 },
            // A vessel's scale is 1 (`Self::new`).
            sensed: on_ship.map_or(measured, |(s, _)| s),
            vessel: on_ship.map(|(_, r)| r),
        }
    }

    /// The largest |measured heave| over the first `n` ticks (before scaling).
    fn peak_abs(&self, n: u64) -> f64 {
        match &self.source {
            Source::Jonswap(sea) => {
                let mut peak = 0.0f64;
                sea.positions(n, |k, pos| {
                    let t = k as f64 * self.tick_s;
                    let unit = Motion {
                        pos_m: 1.0,
                        ..Default::default()
                    };
                    let w = fade(unit, t, self.fade_in_s).pos_m;
                    peak = peak.max((w * pos).abs());
                });
                peak
            }
            _ => {
                let mut probe = self.clone();
                (0..n)
                    .map(|_| probe.next_tick().measured.pos_m.abs())
                    .fold(0.0, f64::max)
            }
        }
    }

    /// A vessel whose receiver takes the unit's heave to the sheave ([`LeverArm::Receiver`]):
    /// the MRU's mounting point, the sheave at the start and its slews.
    pub fn receiver_lever_arm(&self) -> Option<source::ReceiverLeverArm> {
        match &self.source {
            Source::Ship(s) if s.lever_arm == LeverArm::Receiver => {
                Some(source::ReceiverLeverArm {
                    mru: s.mru,
                    sheave: s.sheave,
                    slews: vessel::with_live_room(&s.slews),
                })
            }
            _ => None,
        }
    }

    /// A vessel's sheave schedule, its start and its slews (`None` for a heave signal), to add a
    /// live slew to.
    pub(crate) fn slews_mut(&mut self) -> Option<(&mut vessel::Point, &mut Vec<vessel::Slew>)> {
        match &mut self.source {
            Source::Ship(s) => Some((&mut s.sheave, &mut s.slews)),
            _ => None,
        }
    }

    /// What a stand-in unit at the MRU measures and sends (`ahc mru-sim`): over `duration_s`,
    /// a telegram every 1/`rate` s, each with the heave where the unit is mounted (on a vessel,
    /// not the sheave's), its acceleration and the ship's roll and pitch.
    pub fn unit_samples(&mut self, duration_s: f64, rate: f64) -> Vec<ahc_mru::sender::Sent> {
        let ticks = (duration_s / self.tick_s).round() as u64;
        let (mut out, mut next) = (Vec::new(), 0.0);
        for k in 0..ticks {
            let t_s = k as f64 * self.tick_s;
            let s = self.next_tick();
            if t_s + 1e-9 >= next {
                let ship = s.vessel.map(|v| v.ship);
                out.push(ahc_mru::sender::Sent {
                    t_s,
                    heave_m: s.sensed.pos_m,
                    acc_m_s2: s.sensed.acc_m_s2,
                    attitude: ship.map_or_else(Default::default, |m| ahc_mru::signal::Attitude {
                        roll_rad: m.roll.pos_m,
                        pitch_rad: m.pitch.pos_m,
                    }),
                });
                next += 1.0 / rate;
            }
        }
        out
    }

    /// The scale factor in use (after `TargetMax` resolved it).
    pub fn scale(&self) -> f64 {
        self.scale
    }
}

/// The tick, the run's duration and the fade-in.
fn check_times(cfg: &HeaveConfig) -> Result<(), HeaveError> {
    for (name, v) in [
        ("tick_s", cfg.tick_s),
        ("duration_s", cfg.duration_s),
        ("fade_in_s", cfg.fade_in_s),
    ] {
        finite(name, v)?;
    }
    if cfg.tick_s <= 0.0 {
        return Err(HeaveError::NotPositive("tick_s", cfg.tick_s));
    }
    if cfg.duration_s <= 0.0 {
        return Err(HeaveError::NotPositive("duration_s", cfg.duration_s));
    }
    if cfg.fade_in_s < 0.0 {
        return Err(HeaveError::Negative("fade_in_s", cfg.fade_in_s));
    }
    Ok(())
}

impl Source {
    /// The signal's source, checked (a recording must cover the run).
    fn new(cfg: &HeaveConfig) -> Result<Self, HeaveError> {
        Ok(match &cfg.spec {
            HeaveSpec::Still => Source::Still,
            HeaveSpec::Step { amplitude_m, at_s } => {
                finite("step.amplitude_m", *amplitude_m)?;
                finite("step.at_s", *at_s)?;
                Source::Step {
                    amplitude_m: *amplitude_m,
                    at_s: *at_s,
                }
            }
            HeaveSpec::Sine {
                amplitude_m,
                period_s,
            } => {
                finite("sine.amplitude_m", *amplitude_m)?;
                finite("sine.period_s", *period_s)?;
                if *period_s <= 0.0 {
                    return Err(HeaveError::NotPositive("sine.period_s", *period_s));
                }
                Source::Sine {
                    amplitude_m: *amplitude_m,
                    omega: 2.0 * std::f64::consts::PI / period_s,
                }
            }
            HeaveSpec::Jonswap(spec) => {
                Source::Jonswap(jonswap::JonswapSea::new(spec, cfg.tick_s)?)
            }
            HeaveSpec::Recorded(rec) => {
                let spline = rec.spline();
                let available_s = spline.end() - spline.start();
                // The last tick evaluates mid-tick acceleration half a tick past the duration.
                if cfg.duration_s + cfg.tick_s > available_s {
                    return Err(HeaveError::RecordingTooShort {
                        duration_s: cfg.duration_s,
                        available_s,
                    });
                }
                Source::Recorded { spline, cursor: 0 }
            }
            HeaveSpec::Vessel(v) => Source::Ship(Ship {
                sea: ship::ShipSea::new(v, cfg.tick_s)?,
                mru: v.mru,
                sheave: v.sheave,
                slews: vessel::with_live_room(&v.slews),
                lever_arm: v.lever_arm,
            }),
        })
    }
}

fn finite(name: &'static str, v: f64) -> Result<(), HeaveError> {
    if v.is_finite() {
        Ok(())
    } else {
        Err(HeaveError::NonFinite(name))
    }
}

#[inline]
fn sine(a: f64, w: f64, t: f64) -> Motion {
    let (s, c) = (w * t).sin_cos();
    Motion {
        pos_m: a * s,
        vel_m_s: a * w * c,
        acc_m_s2: -a * w * w * s,
    }
}

/// Multiplies a signal by the quintic smootherstep window `w(τ) = 10τ³ - 15τ⁴ + 6τ⁵`, `τ = t / T`,
/// for `t < T`, with the product rule for the derivatives. The window's first and second derivatives
/// vanish at both ends, so heave, rate and acceleration all start from zero and join the signal
/// without a jump (a raised cosine would jump in acceleration at t = 0).
#[inline]
pub(crate) fn fade(s: Motion, t: f64, fade_s: f64) -> Motion {
    if fade_s <= 0.0 || t >= fade_s {
        return s;
    }
    let x = t / fade_s;
    let w = x * x * x * (10.0 - 15.0 * x + 6.0 * x * x);
    let w1 = 30.0 * x * x * (1.0 - x) * (1.0 - x) / fade_s;
    let w2 = 60.0 * x * (1.0 - x) * (1.0 - 2.0 * x) / (fade_s * fade_s);
    Motion {
        pos_m: w * s.pos_m,
        vel_m_s: w1 * s.pos_m + w * s.vel_m_s,
        acc_m_s2: w2 * s.pos_m + 2.0 * w1 * s.vel_m_s + w * s.acc_m_s2,
    }
}

#[cfg(test)]
mod tests;
