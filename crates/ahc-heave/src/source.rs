//! The heave source task (issue 26 item 1): the ship's true heave and what the controller gets of
//! it, one tick at a time, with no IPC and no clock. `ahc sim` steps it in its loop; mru-feeder
//! is a transport shell around the same code (it publishes [`HeaveOut::truth`] on
//! `<prefix>/truth` and [`HeaveOut::measured`] on `<prefix>/heave`), so the two give the same
//! samples tick for tick.
//!
//! Deadline: [`HeaveSource::tick`] runs in the feeder's 1 kHz phase (t_k + 0) and must not
//! allocate, lock or make a system call: everything is built in [`HeaveSource::new`].

use crate::vessel::{self, Moving, Point, Slew};
use crate::{HeaveGenerator, HeaveTick, Motion};
use ahc_mru::attitude::{AttitudeEstimate, AttitudeFilter};
use ahc_mru::chain::{
    Estimator, EstimatorConfig, LineReport, Measurement, ModelledUnit, ReplayedUnit, due,
};
use ahc_mru::intake::Counters;
use ahc_mru::signal::{Attitude, Fix, Resampled, SignalQuality};
use std::sync::Arc;

/// A live unit's fixes as its receiver thread hands them over (decoded, validated, stamped with
/// their arrival, s from t_0), oldest first. The task takes in each at the tick [`due`] gives.
pub trait Arrivals {
    /// The arrival of the oldest fix not yet taken, s.
    fn oldest_s(&self) -> Option<f64>;
    /// Takes the oldest fix.
    fn take(&mut self) -> Option<Fix>;
}

/// No live unit: the sources of a simulation.
#[derive(Debug)]
pub enum NoArrivals {}

impl Arrivals for NoArrivals {
    fn oldest_s(&self) -> Option<f64> {
        match *self {}
    }

    fn take(&mut self) -> Option<Fix> {
        match *self {}
    }
}

/// What measures the heave for the controller.
#[derive(Debug)]
pub enum Sensor<A = NoArrivals> {
    /// The truth itself.
    Ideal,
    /// A modelled unit measures the truth: its telegram bytes go through the same intake and
    /// estimator as a real unit's (a scenario's `[mru_model]`).
    Modelled(Box<ModelledUnit>),
    /// A recording's telegrams at their time stamps (a run file's `[mru]` file source).
    Replayed(Box<ReplayedUnit>),
    /// A live unit (a run file's `[mru]` over UDP or stdin): fixes from its receiver thread.
    Live(Box<LiveUnit<A>>),
}

impl<A> Sensor<A> {
    /// A scenario's `[mru_model]`, or ideal sensing without one.
    pub fn modelled_or_ideal(m: Option<&Measurement>, tick_s: f64) -> Self {
        match m {
            Some(m) => Self::Modelled(Box::new(ModelledUnit::new(m.model, &m.receiver, tick_s))),
            None => Self::Ideal,
        }
    }
}

/// A live unit's 1 kHz side: its fixes into the estimator, and their roll and pitch into the
/// attitude filter (as a modelled or replayed unit's), for a receiver that takes the heave to
/// the sheave.
#[derive(Debug)]
pub struct LiveUnit<A> {
    arrivals: A,
    estimator: Estimator,
    attitude: AttitudeFilter,
    counters: Arc<Counters>,
}

impl<A: Arrivals> LiveUnit<A> {
    /// `counters`: the receiver thread's (its intake counts what it refuses).
    pub fn new(arrivals: A, estimator: &EstimatorConfig, counters: Arc<Counters>) -> Self {
        Self {
            arrivals,
            estimator: Estimator::new(estimator),
            attitude: AttitudeFilter::new(estimator.latency_s()),
            counters,
        }
    }

    /// The tick at `t_s`: the fixes due by then, then the estimate.
    #[inline]
    fn tick(&mut self, t_s: f64) -> Resampled {
        while self.arrivals.oldest_s().is_some_and(|a| due(a, t_s))
            && let Some(f) = self.arrivals.take()
        {
            self.attitude.push(&f);
            self.estimator.push(f);
        }
        self.estimator.sample(t_s)
    }
}

/// One tick of the heave source.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HeaveOut {
    /// Tick time, s from t_0.
    pub t_s: f64,
    /// The ship's true heave at the tick and the mid-tick acceleration the load feels; `None`
    /// where there is no truth (a live unit on a vessel, a record that does not cover the run).
    pub truth: Option<HeaveTick>,
    /// What the controller gets: heave m up, rate m/s, acceleration m/s², its quality and age.
    pub measured: Resampled,
}

impl HeaveOut {
    /// The measured heave as position, rate and acceleration.
    pub fn measured_sample(&self) -> Motion {
        Motion {
            pos_m: self.measured.heave_m,
            vel_m_s: self.measured.rate_m_s,
            acc_m_s2: self.measured.acc_m_s2,
        }
    }

    /// Whether the controller may use the measured heave (an invalid one is no heave).
    pub fn usable(&self) -> bool {
        self.measured.quality != SignalQuality::Invalid
    }
}

/// What ideal sensing hands on: the value itself, good and fresh.
fn ideal(h: Motion) -> Resampled {
    Resampled {
        heave_m: h.pos_m,
        rate_m_s: h.vel_m_s,
        acc_m_s2: h.acc_m_s2,
        quality: SignalQuality::Good,
        age_s: 0.0,
    }
}

/// Ideal sensing and a modelled unit measure a truth: built without one, the source is refused.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[error(
    "no heave: ideal sensing and a modelled unit measure the scenario's heave, and there is none"
)]
pub struct NoTruth;

/// Where the receiver takes the unit's heave: from the MRU's mounting point to the sheave
/// (ship frame, m; the sheave where its slews have it at the tick).
#[derive(Debug, Clone, PartialEq)]
pub struct ReceiverLeverArm {
    pub mru: Point,
    pub sheave: Point,
    pub slews: Vec<Slew>,
}

impl ReceiverLeverArm {
    /// The heave at the sheave at `t_s` from the unit's heave and attitude estimates: the
    /// quality the worst of the three, the age the oldest.
    fn transfer(&self, t_s: f64, heave: Resampled, a: &AttitudeEstimate) -> Resampled {
        let m = |r: &Resampled| Motion {
            pos_m: r.heave_m,
            vel_m_s: r.rate_m_s,
            acc_m_s2: r.acc_m_s2,
        };
        let from = Moving {
            at: self.mru,
            vel: Point::default(),
        };
        let to = vessel::sheave_at(self.sheave, &self.slews, t_s);
        let s = vessel::transfer(m(&heave), m(&a.pitch), m(&a.roll), &from, &to);
        let worst = [heave.quality, a.pitch.quality, a.roll.quality];
        Resampled {
            heave_m: s.pos_m,
            rate_m_s: s.vel_m_s,
            acc_m_s2: s.acc_m_s2,
            quality: if worst.contains(&SignalQuality::Invalid) {
                SignalQuality::Invalid
            } else if worst.contains(&SignalQuality::Degraded) {
                SignalQuality::Degraded
            } else {
                SignalQuality::Good
            },
            age_s: heave.age_s.max(a.pitch.age_s).max(a.roll.age_s),
        }
    }
}

/// The heave source task: the truth (a generator: a scenario's sea, a record's smoothed fixes)
/// and the sensor between it and the controller.
#[derive(Debug)]
pub struct HeaveSource<A = NoArrivals> {
    truth: Option<HeaveGenerator>,
    sensor: Sensor<A>,
    /// A vessel whose receiver takes the unit's heave to the sheave.
    lever_arm: Option<ReceiverLeverArm>,
    tick_s: f64,
    k: u64,
}

impl<A: Arrivals> HeaveSource<A> {
    /// `tick_s`: the tick, s (the generator's own).
    pub fn new(
        truth: Option<HeaveGenerator>,
        sensor: Sensor<A>,
        tick_s: f64,
    ) -> Result<Self, NoTruth> {
        if truth.is_none() && matches!(sensor, Sensor::Ideal | Sensor::Modelled(_)) {
            return Err(NoTruth);
        }
        Ok(Self {
            lever_arm: truth.as_ref().and_then(HeaveGenerator::receiver_lever_arm),
            truth,
            sensor,
            tick_s,
            k: 0,
        })
    }

    /// The receiver's lever arm of a real unit (a run file's geometry, `ahc_config`'s `[mru]`):
    /// it takes the unit's heave from where the unit is mounted to the sheave with the unit's
    /// own roll and pitch, as it does a modelled unit's on a simulated vessel. `None` keeps the
    /// truth's (a simulated vessel's, or none).
    pub fn with_lever_arm(mut self, arm: Option<ReceiverLeverArm>) -> Self {
        if let Some(mut a) = arm {
            a.slews = vessel::with_live_room(&a.slews);
            self.lever_arm = Some(a);
        }
        self
    }

    /// A live move of the sheave (`ahc ctl set sheave.*`), on the ship's true sheave and on the
    /// receiver's lever arm alike: started at `s.at_s`, or at the next tick if that one is
    /// produced already, or when the slew under way ends; the slew as it will run is returned.
    /// Allocation-free (the schedules reserve [`vessel::LIVE_SLEWS`]): callable between ticks of
    /// the 1 kHz loop.
    pub fn slew_sheave(&mut self, s: Slew) -> Result<Slew, vessel::SlewRefused> {
        let finite = s.at_s.is_finite()
            && s.duration_s.is_finite()
            && [s.to.x_m, s.to.y_m, s.to.z_m].iter().all(|v| v.is_finite());
        if !finite || s.duration_s <= 0.0 {
            return Err(vessel::SlewRefused::Invalid);
        }
        let now_s = self.k as f64 * self.tick_s;
        let truth = self.truth.as_mut().and_then(HeaveGenerator::slews_mut);
        let arm = self
            .lever_arm
            .as_mut()
            .map(|a| (&mut a.sheave, &mut a.slews));
        let mut lists = [truth, arm];
        if lists.iter().all(Option::is_none) {
            return Err(vessel::SlewRefused::NoSheave);
        }
        for (start, v) in lists.iter_mut().flatten() {
            vessel::compact(start, v, now_s);
        }
        if lists.iter().flatten().any(|(_, v)| !vessel::has_room(v)) {
            return Err(vessel::SlewRefused::Full);
        }
        let first: &[Slew] = lists
            .iter()
            .flatten()
            .map(|(_, v)| &v[..])
            .next()
            .unwrap_or(&[]);
        let run = Slew {
            at_s: vessel::slew_start_s(first, &s, now_s),
            ..s
        };
        for (_, v) in lists.into_iter().flatten() {
            v.push(run);
        }
        Ok(run)
    }

    /// Whether the source has the ship's true heave.
    pub fn truth_known(&self) -> bool {
        self.truth.is_some()
    }

    /// The next tick (k = 0, 1, …). Called once for every tick, skipped ones included: the
    /// generator's and the estimator's state advance by one tick a call.
    #[inline]
    pub fn tick(&mut self) -> HeaveOut {
        let t_s = self.k as f64 * self.tick_s;
        self.k += 1;
        let truth = self.truth.as_mut().map(HeaveGenerator::next_tick);
        let h = truth.map_or(Motion::default(), |t| t.sensed);
        let ship = truth.and_then(|t| t.vessel).map(|v| v.ship);
        let attitude = ship.map_or(Attitude::default(), |s| Attitude {
            roll_rad: s.roll.pos_m,
            pitch_rad: s.pitch.pos_m,
        });
        let measured = match &mut self.sensor {
            Sensor::Ideal => ideal(h),
            Sensor::Modelled(u) => u.tick_on_ship(t_s, h.pos_m, h.acc_m_s2, attitude),
            Sensor::Replayed(u) => u.tick(t_s),
            Sensor::Live(u) => u.tick(t_s),
        };
        let measured = match &self.lever_arm {
            None => measured,
            Some(arm) => {
                let angles = match &mut self.sensor {
                    Sensor::Ideal => ship.map(|s| AttitudeEstimate {
                        roll: ideal(s.roll),
                        pitch: ideal(s.pitch),
                    }),
                    Sensor::Modelled(u) => Some(u.attitude(t_s)),
                    Sensor::Replayed(u) => Some(u.attitude(t_s)),
                    Sensor::Live(u) => Some(u.attitude.sample(t_s)),
                };
                angles.map_or(measured, |a| arm.transfer(t_s, measured, &a))
            }
        };
        HeaveOut {
            t_s,
            truth,
            measured,
        }
    }

    /// The counters of the unit's intake (none under ideal sensing).
    pub fn counters(&self) -> Option<&Arc<Counters>> {
        match &self.sensor {
            Sensor::Ideal => None,
            Sensor::Modelled(u) => Some(u.counters()),
            Sensor::Replayed(u) => Some(u.counters()),
            Sensor::Live(u) => Some(&u.counters),
        }
    }

    /// What the receiving chain made of the telegrams so far (a modelled or replayed unit).
    pub fn report(&self) -> Option<LineReport> {
        match &self.sensor {
            Sensor::Ideal | Sensor::Live(_) => None,
            Sensor::Modelled(u) => Some(u.report()),
            Sensor::Replayed(u) => Some(u.report()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{HeaveConfig, HeaveSpec};

    fn sine() -> HeaveGenerator {
        HeaveGenerator::new(&HeaveConfig {
            spec: HeaveSpec::Sine {
                amplitude_m: 1.0,
                period_s: 8.0,
            },
            scale: crate::Scale::Factor(1.0),
            fade_in_s: 0.0,
            duration_s: 1.0,
            tick_s: 1e-3,
        })
        .unwrap()
    }

    /// A live unit's fixes, each arriving at its `t_s`.
    struct Queue(std::collections::VecDeque<Fix>);
    impl Arrivals for Queue {
        fn oldest_s(&self) -> Option<f64> {
            self.0.front().map(|f| f.t_s)
        }
        fn take(&mut self) -> Option<Fix> {
            self.0.pop_front()
        }
    }

    fn vessel(slews: Vec<Slew>) -> HeaveSource {
        let g = HeaveGenerator::new(&HeaveConfig {
            spec: HeaveSpec::Vessel(Box::new(crate::VesselSpec {
                slews,
                ..crate::ship::test_spec(150.0)
            })),
            scale: crate::Scale::Factor(1.0),
            fade_in_s: 0.0,
            duration_s: 30.0,
            tick_s: 1e-3,
        })
        .unwrap();
        HeaveSource::new(Some(g), Sensor::Ideal, 1e-3).unwrap()
    }

    /// A live slew asked for a tick not produced yet runs as the same slew scheduled from the
    /// start, bit for bit, on the truth and on what the controller gets (the receiver's lever
    /// arm moves with the sheave); one asked for the past starts at the next tick, one asked
    /// while another runs after it; a heave signal has no sheave, and the room runs out.
    #[test]
    fn a_live_slew_runs_as_a_scheduled_one() {
        let slew = Slew {
            at_s: 2.0,
            duration_s: 4.0,
            // The MRU's mounting point.
            to: Point::default(),
        };
        let (mut scheduled, mut live) = (vessel(vec![slew]), vessel(Vec::new()));
        for k in 0..8000 {
            if k == 1500 {
                assert_eq!(live.slew_sheave(slew), Ok(slew));
            }
            let (a, b) = (scheduled.tick(), live.tick());
            assert_eq!(a.truth, b.truth, "tick {k}");
            assert_eq!(a.measured, b.measured, "tick {k}");
        }
        // Past the slew the sheave is over the MRU: what the controller gets is the MRU's heave.
        let o = live.tick();
        let mru = o.truth.unwrap().vessel.unwrap().at_mru;
        assert!((o.measured.heave_m - mru.pos_m).abs() < 1e-12, "{o:?}");

        let late = Slew { at_s: 1.0, ..slew };
        let run = live.slew_sheave(late).unwrap();
        assert_eq!(run.at_s, 8001.0 * 1e-3);
        let queued = live.slew_sheave(late).unwrap();
        assert_eq!(queued.at_s, run.at_s + run.duration_s);
        let bad = Slew {
            duration_s: 0.0,
            ..slew
        };
        assert_eq!(live.slew_sheave(bad), Err(vessel::SlewRefused::Invalid));
        let mut signal = HeaveSource::<NoArrivals>::new(Some(sine()), Sensor::Ideal, 1e-3).unwrap();
        assert_eq!(signal.slew_sheave(slew), Err(vessel::SlewRefused::NoSheave));
        // The first has ended and left the schedule: two wait, and room for 62 more.
        let added = (0..).take_while(|_| live.slew_sheave(slew).is_ok()).count();
        assert_eq!(added, vessel::LIVE_SLEWS - 2);
        assert_eq!(live.slew_sheave(slew), Err(vessel::SlewRefused::Full));
    }

    /// Ideal sensing hands the controller the truth, tick for tick, good and fresh.
    #[test]
    fn ideal_sensing_is_the_truth() {
        let mut s = HeaveSource::<NoArrivals>::new(Some(sine()), Sensor::Ideal, 1e-3).unwrap();
        let mut g = sine();
        for k in 0..500 {
            let o = s.tick();
            let t = g.next_tick();
            assert_eq!(o.t_s, k as f64 * 1e-3);
            assert_eq!(o.truth, Some(t));
            assert_eq!(o.measured_sample(), t.measured);
            assert!(o.usable() && o.measured.age_s == 0.0);
        }
    }

    /// A live unit's fixes are taken in at the tick `due` gives for their arrival, not before;
    /// without fixes its heave is invalid. No truth, and the source says so.
    #[test]
    fn a_live_unit_takes_in_its_fixes_when_due() {
        let fixes = (0..50).map(|i| Fix {
            t_s: 0.0105 + 0.05 * i as f64,
            heave_m: 0.5,
            acc_m_s2: Some(0.0),
            ..Fix::default()
        });
        let unit = LiveUnit::new(
            Queue(fixes.collect()),
            &EstimatorConfig::Kalman(ahc_mru::estimate::KalmanConfig::DEFAULT),
            Arc::new(Counters::new()),
        );
        let mut s = HeaveSource::new(None, Sensor::Live(Box::new(unit)), 1e-3).unwrap();
        assert!(!s.truth_known());
        let first = s.tick();
        assert!(first.truth.is_none() && !first.usable(), "{first:?}");
        let mut taken_at = None;
        for _ in 1..2000 {
            let o = s.tick();
            let Sensor::Live(u) = &s.sensor else {
                unreachable!()
            };
            if taken_at.is_none() && u.arrivals.0.len() < 50 {
                taken_at = Some(o.t_s);
            }
        }
        // Arrived at 10.5 ms: taken in at the first tick at least `TAKE_IN_S` later, 12 ms.
        assert_eq!(taken_at, Some(0.012));
        let o = s.tick();
        assert!(
            o.usable() && (o.measured.heave_m - 0.5).abs() < 1e-3,
            "{o:?}"
        );
    }

    /// A live unit on a ship (its fixes the heave at its mounting point with its roll and
    /// pitch, 20 Hz, 5 ms late) with the receiver's lever arm gives the sheave's heave, as the
    /// modelled unit does; without it, the unit's own heave, off by the lever arm's motion.
    #[test]
    fn a_live_units_heave_is_taken_to_the_sheave() {
        let spec = crate::ship::test_spec(150.0);
        let (mru, sheave) = (spec.mru, spec.sheave);
        let mut ship = HeaveGenerator::new(&HeaveConfig {
            spec: HeaveSpec::Vessel(Box::new(spec)),
            scale: crate::Scale::Factor(1.0),
            fade_in_s: 0.0,
            duration_s: 60.0,
            tick_s: 1e-3,
        })
        .unwrap();
        let latency_s = 0.005;
        let (mut fixes, mut truth) = (std::collections::VecDeque::new(), Vec::new());
        for k in 0..60_000u64 {
            let t = ship.next_tick();
            let v = t.vessel.unwrap();
            if k % 50 == 0 {
                fixes.push_back(Fix {
                    t_s: t.t_s + latency_s,
                    heave_m: v.at_mru.pos_m,
                    acc_m_s2: Some(v.at_mru.acc_m_s2),
                    attitude: Attitude {
                        roll_rad: v.ship.roll.pos_m,
                        pitch_rad: v.ship.pitch.pos_m,
                    },
                    degraded: false,
                });
            }
            truth.push(t.measured.pos_m);
        }
        let est = EstimatorConfig::Kalman(ahc_mru::estimate::KalmanConfig {
            latency_s,
            ..ahc_mru::estimate::KalmanConfig::DEFAULT
        });
        let rms_error = |arm: Option<ReceiverLeverArm>| {
            let unit = LiveUnit::new(Queue(fixes.clone()), &est, Arc::new(Counters::new()));
            let mut s = HeaveSource::new(None, Sensor::Live(Box::new(unit)), 1e-3)
                .unwrap()
                .with_lever_arm(arm);
            let mut sum = 0.0;
            for (k, x) in truth.iter().enumerate() {
                let o = s.tick();
                if k >= 10_000 {
                    sum += (o.measured.heave_m - x).powi(2);
                }
            }
            (sum / 50_000.0).sqrt()
        };
        let arm = ReceiverLeverArm {
            mru,
            sheave,
            slews: Vec::new(),
        };
        let (with, without) = (rms_error(Some(arm)), rms_error(None));
        println!("{with} m with, {without} m without");
        assert!(
            with < 0.005 && with < 0.1 * without,
            "{with} m with, {without} m without"
        );
    }

    /// Ideal sensing or a modelled unit without a truth to measure is refused.
    #[test]
    fn a_sensor_that_measures_the_truth_needs_one() {
        assert_eq!(
            HeaveSource::<NoArrivals>::new(None, Sensor::Ideal, 1e-3).unwrap_err(),
            NoTruth
        );
    }
}
