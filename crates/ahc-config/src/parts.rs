//! Each process's own part of a validated run (issue 26 item 2): a process of the group is given
//! its place in the group ([`Placement`]) and what its task needs ([`FeederRun`],
//! [`ControllerRun`], [`PlantRun`], [`RemoteRun`]), not the whole [`RunConfig`]. The whole run
//! is validated first, by every process alike (a run file one process refuses, all refuse), and
//! then split.
//!
//! The monitor is the exception: it records the run (scenario, bank, plant, the heave's sources,
//! the scores' window), so it keeps the whole [`RunConfig`].

use crate::{ProcessName, RunConfig, Supervision};
use ahc_control::Controller;
use ahc_heave::vessel::SheavePlan;
use ahc_heave::{HeaveConfig, HeaveSpec};
use ahc_mru::chain::Measurement;
use ahc_plant::{Integrator, Plant};
use ahc_rt::RtConfig;
use ahc_task::{Scheduled, TaskConfig, fault::Fault, operate::OpCommand};

/// One process's place in the group: its declaration ([`ProcessName::decl`]) with the run file's
/// values for it.
#[derive(Debug, Clone, PartialEq)]
pub struct Placement {
    pub process: ProcessName,
    /// Its phase within the 1 ms tick, ns; `None` off the tick.
    pub phase_ns: Option<u64>,
    /// Its real-time settings (applied in realtime mode only); `None`: normal priority.
    pub rt: Option<RtConfig>,
    /// What the launcher does when it dies or hangs.
    pub supervision: Supervision,
    /// The control law's CPU (`[controller_rt] core`): the one every helper thread of the group
    /// (a reporter, the control service, the remote bridge) keeps off.
    pub controller_core: Option<usize>,
}

impl RunConfig {
    /// Process `p`'s place in the group.
    pub fn placement(&self, p: ProcessName) -> Placement {
        Placement {
            process: p,
            phase_ns: self.phase_ns(p),
            rt: self.rt_of(p).cloned(),
            supervision: self.supervision_of(p),
            controller_core: self.controller_rt.core,
        }
    }
}

impl RunConfig {
    /// The sheave's schedule where the heave is taken at a sheave that can move: a live unit's
    /// lever arm (`[mru] sheave_m`; no hull known: targets within ±100 m of the ship frame's
    /// origin across and along, 0-80 m up), or the scenario's vessel.
    pub fn sheave_plan(&self) -> Option<SheavePlan> {
        if let Some(a) = self.mru.as_ref().and_then(|m| m.lever_arm.as_ref()) {
            return Some(SheavePlan::new(a.sheave, a.slews.clone(), 140.0, 140.0));
        }
        match &self.truth.as_ref()?.spec {
            HeaveSpec::Vessel(v) => Some(SheavePlan::new(
                v.sheave,
                v.slews.clone(),
                v.hull.length_m,
                v.hull.beam_m,
            )),
            _ => None,
        }
    }
}

/// mru-feeder's part: where the heave comes from.
#[derive(Debug, Clone)]
pub struct FeederRun {
    /// `Some`: a motion reference unit (`[mru]`), not the scenario's generator.
    pub mru: Option<crate::MruConfig>,
    /// The scenario's modelled unit (`[mru_model]`), when there is no `[mru]`.
    pub measurement: Option<Measurement>,
    /// The ship's true heave (published as `truth`); `None` for a live unit.
    pub truth: Option<HeaveConfig>,
}

impl RunPart for FeederRun {
    fn part(run: RunConfig) -> Self {
        Self {
            mru: run.mru,
            measurement: run.scenario.measurement,
            truth: run.truth,
        }
    }
}

impl FeederRun {
    /// How often the signal path's rejections are logged, and after how long the signal is
    /// lost, s.
    pub fn report_intervals(&self) -> (f64, f64) {
        match (&self.mru, &self.measurement) {
            (Some(m), _) => (m.log_interval_s, m.resample.timeout_s),
            (None, Some(m)) => (5.0, m.receiver.estimator.timeout_s()),
            (None, None) => (5.0, 0.5),
        }
    }
}

/// rt-controller's part: the laws, what they run on, and the run's script of changes.
#[derive(Debug, Clone)]
pub struct ControllerRun {
    pub plant: Plant,
    pub task: TaskConfig,
    /// The bank, built and validated: (name, description, law), the active one first.
    pub bank: Vec<(String, String, Controller)>,
    /// Controllers of the run file that were refused, with the reason (`ahc ctl list`).
    pub bank_refused: Vec<(String, String)>,
    pub schedule: Vec<Scheduled>,
    pub operations: Vec<(u64, OpCommand)>,
    /// Faults played in lockstep.
    pub faults: Vec<Fault>,
    /// The sheave's schedule, for `ahc ctl set sheave.*`; `None` when the heave is one signal.
    pub sheave: Option<SheavePlan>,
}

impl RunPart for ControllerRun {
    fn part(run: RunConfig) -> Self {
        Self {
            sheave: run.sheave_plan(),
            task: run.task_config(),
            schedule: run.task_schedule(),
            bank: run
                .bank
                .into_iter()
                .map(|c| (c.name, c.description, c.controller))
                .collect(),
            plant: run.plant,
            bank_refused: run.bank_refused,
            operations: run.operations,
            faults: run.faults,
        }
    }
}

/// plant-process's part: the winch, how it is integrated, the drive's rule.
#[derive(Debug, Clone)]
pub struct PlantRun {
    pub plant: Plant,
    pub integrator: Integrator,
    /// The drive's staleness and ride-through (the task's settings, one rule for both ends).
    pub task: TaskConfig,
    /// A command older than this at the plant's phase is stale, ns.
    pub max_age_ns: u64,
    /// Whether the feeder publishes the ship's true motion (a simulated plant moves with it);
    /// otherwise the plant takes it from the heave the unit measured.
    pub truth: bool,
    /// Faults played in lockstep.
    pub faults: Vec<Fault>,
}

impl RunPart for PlantRun {
    fn part(run: RunConfig) -> Self {
        Self {
            task: run.task_config(),
            max_age_ns: u64::from(run.stale_ticks) * ahc_task::TICK_NS,
            plant: run.plant,
            integrator: run.integrator,
            truth: run.truth.is_some(),
            faults: run.faults,
        }
    }
}

/// The remote bridge's part (it is beside the group, not of it: no [`Placement`]).
#[derive(Debug, Clone)]
pub struct RemoteRun {
    /// `[remote]`, when enabled.
    pub remote: Option<crate::RemoteConfig>,
    /// The control law's CPU, which the bridge keeps off.
    pub controller_core: Option<usize>,
}

impl RunPart for RemoteRun {
    fn part(run: RunConfig) -> Self {
        Self {
            remote: run.remote,
            controller_core: run.controller_rt.core,
        }
    }
}

/// A process's part of the whole run: taken from it once it has been validated whole.
pub trait RunPart: Sized {
    fn part(run: RunConfig) -> Self;
}

/// The monitor's: the whole run (see the module's doc).
impl RunPart for RunConfig {
    fn part(run: RunConfig) -> Self {
        run
    }
}
