//! One row per tick out of the group's streams: each topic's samples land in a ring by tick, and
//! tick k is complete once heave(k), plant(k), command(k), telemetry(k) (and truth(k), when the
//! group has a truth) are all there.

use ahc_ipc::{Sub, Topic};
use ahc_msg::{HeaveSample, PlantSample, Telemetry, TruthSample, ValveCommand};
use ahc_node::HasSeq;

/// Ticks held per topic (4 s): rows are assembled long before a slot is reused.
const RING: usize = 4096;
/// Safe-state and brake episodes listed in the summary (the first ones; the count is separate).
const MAX_EPISODES: usize = 100;

/// Samples by tick.
pub struct Ring<T> {
    slots: Vec<Option<T>>,
    pub newest: Option<u64>,
    pub received: u64,
}

impl<T: Copy + HasSeq + Topic> Ring<T> {
    fn new() -> Self {
        Self {
            slots: vec![None; RING],
            newest: None,
            received: 0,
        }
    }

    fn put(&mut self, v: T) {
        let s = v.seq();
        self.slots[(s as usize) % RING] = Some(v);
        self.newest = Some(self.newest.map_or(s, |n| n.max(s)));
        self.received += 1;
    }

    pub fn get(&self, k: u64) -> Option<T> {
        self.slots[(k as usize) % RING].filter(|v| v.seq() == k)
    }

    /// Takes every sample waiting on `sub`, each also shown to `see` (in arrival order).
    fn drain(&mut self, sub: &Sub<T>, mut see: impl FnMut(&T)) -> bool {
        let mut any = false;
        while let Some(v) = ahc_ipc::next(sub) {
            see(&v);
            self.put(v);
            any = true;
        }
        any
    }
}

/// On/off episodes of a flag carried by every sample of a topic (the controller's safe state, the
/// plant's brake): `[first tick on, first tick off again]`, the first [`MAX_EPISODES`] of them.
/// The flag's value at the start of an episode is counted too (the drive's brake carries its
/// cause, `BrakeCause`).
#[derive(Default)]
pub struct Episodes {
    pub list: Vec<[Option<u64>; 2]>,
    on: bool,
    pub count: u64,
    /// Episodes by the flag's value at their first tick (values above 3 counted at 3).
    pub by_value: [u64; 4],
}

impl Episodes {
    fn see(&mut self, value: u32, seq: u64) {
        let on = value != 0;
        if on && !self.on {
            self.count += 1;
            self.by_value[value.min(3) as usize] += 1;
            if self.list.len() < MAX_EPISODES {
                self.list.push([Some(seq), None]);
            }
        } else if !on
            && self.on
            && let Some(e) = self.list.last_mut()
            && e[1].is_none()
        {
            e[1] = Some(seq);
        }
        self.on = on;
    }
}

/// The monitor's subscriptions.
pub struct Subs {
    pub heave: Sub<HeaveSample>,
    pub truth: Option<Sub<TruthSample>>,
    pub plant: Sub<PlantSample>,
    pub command: Sub<ValveCommand>,
    pub telemetry: Sub<Telemetry>,
}

/// Everything of tick k.
#[derive(Debug, Clone, Copy)]
pub struct TickSamples {
    pub k: u64,
    pub heave: HeaveSample,
    pub truth: Option<TruthSample>,
    pub plant: PlantSample,
    pub command: ValveCommand,
    pub telemetry: Telemetry,
    /// Sensor-to-actuator latency of command(k), from plant(k+1) if it is there, ns (0: none).
    pub s2a_ns: u64,
    /// The controller skipped tick k (a late wake-up): `command` and `telemetry` are the ones
    /// before it, which the drive held.
    pub command_held: bool,
    /// plant(k + 1): what the drive did over tick k (`None` before it came).
    pub drive: Option<PlantSample>,
}

impl TickSamples {
    /// The current the drive applied over tick k (plant(k+1) says; `None` before it came), A.
    pub fn applied_a(&self) -> Option<f64> {
        self.drive.map(|p| p.valve_applied_a)
    }
}

/// The rings of every topic, and the episodes seen on them.
pub struct Streams {
    pub heave: Ring<HeaveSample>,
    pub truth: Option<Ring<TruthSample>>,
    pub plant: Ring<PlantSample>,
    pub command: Ring<ValveCommand>,
    pub telemetry: Ring<Telemetry>,
    pub safe: Episodes,
    pub brake: Episodes,
}

impl Streams {
    pub fn new(truth: bool) -> Self {
        Self {
            heave: Ring::new(),
            truth: truth.then(Ring::new),
            plant: Ring::new(),
            command: Ring::new(),
            telemetry: Ring::new(),
            safe: Episodes::default(),
            brake: Episodes::default(),
        }
    }

    /// Takes what has arrived; true if anything did.
    pub fn drain(&mut self, s: &Subs) -> bool {
        let truth = match (&mut self.truth, &s.truth) {
            (Some(r), Some(sub)) => r.drain(sub, |_| {}),
            _ => false,
        };
        let brake = &mut self.brake;
        let safe = &mut self.safe;
        self.heave.drain(&s.heave, |_| {})
            | truth
            | self.plant.drain(&s.plant, |p| brake.see(p.brake, p.seq))
            | self.command.drain(&s.command, |_| {})
            | self
                .telemetry
                .drain(&s.telemetry, |t| safe.see(t.safe_state, t.seq))
    }

    /// truth(k): `Some(None)` when the group has no truth, `None` while it is still missing.
    fn truth_at(&self, k: u64) -> Option<Option<TruthSample>> {
        match &self.truth {
            Some(r) => r.get(k).map(Some),
            None => Some(None),
        }
    }

    /// Whether plant(k + 1), which carries the current the drive applied over tick k, is there.
    pub fn applied_known(&self, k: u64) -> bool {
        self.plant.get(k + 1).is_some()
    }

    /// Tick k, if every sample of it is there.
    pub fn row(&self, k: u64) -> Option<TickSamples> {
        let truth = self.truth_at(k)?;
        Some(TickSamples {
            k,
            heave: self.heave.get(k)?,
            truth,
            plant: self.plant.get(k)?,
            command: self.command.get(k)?,
            telemetry: self.telemetry.get(k)?,
            s2a_ns: self.plant.get(k + 1).map_or(0, |p| p.s2a_ns),
            command_held: false,
            drive: self.plant.get(k + 1),
        })
    }

    /// Tick k as the drive ran it when the controller skipped it: the heave, truth and plant of
    /// k, the command and telemetry of `prev` (the last row), held, its set-points those its
    /// buffer has for k (what the controller's law computed for the tick, as it catches up on it;
    /// `ahc_sim` records the same).
    pub fn row_held(&self, k: u64, prev: &TickSamples) -> Option<TickSamples> {
        let truth = self.truth_at(k)?;
        let (speed, piston) = prev.command.set_points_at(k);
        Some(TickSamples {
            k,
            heave: self.heave.get(k)?,
            truth,
            plant: self.plant.get(k)?,
            command: ValveCommand {
                winch_speed_ref_rad_s: speed,
                piston_ref_m: piston,
                ..prev.command
            },
            telemetry: prev.telemetry,
            s2a_ns: 0,
            command_held: true,
            drive: self.plant.get(k + 1),
        })
    }

    /// The newest tick the feeder or the plant has published.
    pub fn newest(&self) -> Option<u64> {
        [self.heave.newest, self.plant.newest]
            .into_iter()
            .flatten()
            .max()
    }

    /// The newest tick of each topic.
    pub fn last_seq(&self) -> ahc_report::record::PerTopic {
        ahc_report::record::PerTopic {
            heave: self.heave.newest,
            truth: self.truth.as_ref().and_then(|r| r.newest),
            plant: self.plant.newest,
            command: self.command.newest,
            telemetry: self.telemetry.newest,
        }
    }

    /// How many samples each topic has delivered.
    pub fn received(&self) -> ahc_report::record::PerTopic {
        ahc_report::record::PerTopic {
            heave: Some(self.heave.received),
            truth: self.truth.as_ref().map(|r| r.received),
            plant: Some(self.plant.received),
            command: Some(self.command.received),
            telemetry: Some(self.telemetry.received),
        }
    }
}
