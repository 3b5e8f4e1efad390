//! The offline simulator: plant, controller task and heave source in one loop, one control tick at
//! a time.
//!
//! One tick k (t = k h, h = 1 ms), in the order the real-time processes follow:
//! 1-2. the heave source task (`ahc_heave::source::HeaveSource`, the code mru-feeder runs) gives
//!    the ship's *true* heave at t and its acceleration at t + h/2, and the heave the controller
//!    gets: the truth itself (ideal sensing), or, with a modelled MRU ([`Measurement`]) or a
//!    recording, the estimate of the same `ahc-mru` chain a live unit's telegrams go through
//!    (model → telegram bytes → decode → validate → estimator);
//! 3. the plant's sensors are read at t;
//! 4. the controller task (`ahc_task`, the code rt-controller runs: bank, safe state, schedule)
//!    turns the measured heave and the sensors into a command (or, in a bump test, the
//!    equilibrium current plus the bump);
//! 5. the drive (`ahc_task::drive`, the code plant-process runs) applies the command to the winch
//!    on its own sensors: the winch's bounds, the slew, the brake, and its set-point buffer when
//!    no command came;
//! 6. the plant integrates from t to t + h with the current held (zero-order hold), the brake as
//!    the drive applies it, and the *true* mid-tick heave acceleration applied to the load.
//!
//! Faults (`Run::faults`, `ahc_task::fault`) are played at steps 2-5: a stalled controller, a
//! heave or plant sample or a command that does not arrive.
//!
//! The row written for tick k holds the true and the measured heave, the sensors at t, the
//! set-points commanded at t and the current applied over the tick (as the group's monitor
//! records them). ζ and Δmax are scored against the true heave (the load's height in the
//! earth frame); `zeta_measured` against the heave the controller got.

pub mod envelope;
use ahc_control::{ControlOutputs, Controller, Law};
use ahc_heave::source::{HeaveSource, NoTruth, Sensor};
use ahc_heave::{HeaveConfig, HeaveError, HeaveGenerator, Motion};
use ahc_mru::chain::LineReport;
use ahc_plant::{HeaveOverTick, Plant, PlantInput, PlantState};
use ahc_record::{Energy, Recorder, RecorderConfig};
use ahc_task::fault::Fault;
use ahc_task::{ControllerTask, HeaveIn, Input, PlantIn, Scheduled, TaskConfig};

pub use ahc_mru::chain::Measurement;
use ahc_mru::chain::{ReceiverConfig, ReplayedUnit};
use std::sync::Arc;

/// What the controller gets of the true heave.
#[derive(Debug, Clone, PartialEq)]
pub enum Sensing {
    /// The truth itself.
    Ideal,
    /// A modelled unit measures the truth (a scenario's `[mru_model]`).
    Modelled(Measurement),
    /// A recording's telegrams replayed at their time stamps (a run file's `[mru]` file source).
    /// `truth`: the run's heave (`Run::heave`) is the record itself; `false` when the record does
    /// not cover the run: then there is no truth, and the plant moves with the measured heave, as
    /// the group's plant-process does without a truth topic.
    Replayed {
        replay: Arc<ahc_mru::Replay>,
        receiver: ReceiverConfig,
        truth: bool,
    },
}

impl Sensing {
    /// Whether the run's heave is the ship's true heave (else the measured heave stands in).
    pub fn truth_known(&self) -> bool {
        !matches!(self, Self::Replayed { truth: false, .. })
    }

    /// The estimator between the telegrams and the controller (`None` under ideal sensing).
    pub fn estimator_name(&self) -> Option<&'static str> {
        match self {
            Self::Ideal => None,
            Self::Modelled(m) => Some(m.receiver.estimator.name()),
            Self::Replayed { receiver, .. } => Some(receiver.estimator.name()),
        }
    }
}

impl Sensing {
    /// The sensor the run's heave source measures with (`ahc_heave::source`, the task the
    /// group's mru-feeder runs).
    fn sensor(&self, tick_s: f64) -> Sensor {
        match self {
            Self::Ideal => Sensor::Ideal,
            Self::Modelled(m) => Sensor::modelled_or_ideal(Some(m), tick_s),
            Self::Replayed {
                replay, receiver, ..
            } => Sensor::Replayed(Box::new(ReplayedUnit::new(
                replay.clone(),
                receiver,
                Arc::new(ahc_mru::intake::Counters::new()),
            ))),
        }
    }
}

impl From<Option<Measurement>> for Sensing {
    /// A scenario's `[mru_model]`, or ideal sensing without one.
    fn from(m: Option<Measurement>) -> Self {
        m.map_or(Self::Ideal, Self::Modelled)
    }
}

pub use ahc_record::{Summary, TraceRow};
pub use ahc_task::equilibrium_operating_point;

/// What drives the valve. (Unboxed on purpose, like [`Controller`]: no allocation to build a run.)
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone, PartialEq)]
pub enum Drive<C = Controller> {
    /// Closed loop under a controller.
    Closed(C),
    /// Closed loop under a bank of controllers (the first active) and scripted changes.
    Bank {
        bank: Vec<C>,
        schedule: Vec<Scheduled<C>>,
    },
    /// Open-loop bump test: the equilibrium current plus `step_a` from `at_s` on.
    Bump { step_a: f64, at_s: f64 },
}

/// A run: what it simulates, for how long, and what it evaluates. `C`: the control law, the
/// shipped [`Controller`] or any other [`Law`].
#[derive(Debug, Clone, PartialEq)]
pub struct Run<C = Controller> {
    pub plant: Plant,
    pub drive: Drive<C>,
    pub heave: HeaveConfig,
    /// Evaluation of ζ and Δmax starts here, s (start-up excluded).
    pub eval_start_s: f64,
    /// For a step scenario: the step time, s, for the step-response figures of the payout.
    pub step_at_s: Option<f64>,
    /// How the plant is advanced over a tick.
    pub integrator: ahc_plant::Integrator,
    /// What the controller gets of the true heave (`heave`).
    pub sensing: Sensing,
    /// The controller task's staleness rule, ticks (the run file's `stale_ticks`), and its
    /// ride-through (`ride_through_s`), ticks.
    pub stale_ticks: u64,
    pub ride_through_ticks: u64,
    /// Faults played on the group's tasks (`ahc_task::fault`; a run file's `[[fault]]`).
    pub faults: Vec<Fault>,
    /// The operator's requests by tick (`ahc_task::operate`; a `[[schedule]]`'s `lower`,
    /// `hoist`, `stop`, `goto`).
    pub operations: Vec<(u64, ahc_task::operate::OpCommand)>,
}

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SimError {
    #[error("heave: {0}")]
    Heave(#[from] HeaveError),
    #[error(transparent)]
    NoTruth(#[from] NoTruth),
    #[error("the run diverged at t = {t_s:.3} s: {what}{hint}. Stopped rather than write garbage.")]
    Diverged {
        t_s: f64,
        what: String,
        hint: String,
    },
}

/// Limits beyond which a run is declared diverged (far outside anything the winch can do): the
/// payout off the operator's, m, and the drum speed against its limit.
const MAX_PAYOUT_M: f64 = 100.0;
const MAX_SPEED_FACTOR: f64 = 20.0;

/// Runs `run` for `duration_s`, handing every row to `sink`.
pub fn simulate<C: Law>(
    run: &Run<C>,
    duration_s: f64,
    sink: impl FnMut(&TraceRow),
) -> Result<Summary, SimError> {
    simulate_reporting(run, duration_s, sink).map(|(s, _)| s)
}

/// [`simulate`], and what the receiving chain made of the unit's telegrams (`None` with ideal
/// sensing).
pub fn simulate_reporting<C: Law>(
    run: &Run<C>,
    duration_s: f64,
    mut sink: impl FnMut(&TraceRow),
) -> Result<(Summary, Option<LineReport>), SimError> {
    let heave_cfg = HeaveConfig {
        duration_s,
        ..run.heave.clone()
    };
    let plant = &run.plant;
    let h = heave_cfg.tick_s;
    let n = (duration_s / h).round() as u64;
    let omega_limit = MAX_SPEED_FACTOR * plant.params().omega_max_rad_s();
    let truth = match run.sensing.truth_known() {
        true => Some(HeaveGenerator::new(&heave_cfg)?),
        false => None,
    };
    let mut source = HeaveSource::new(truth, run.sensing.sensor(h), h)?;
    let mut driver = Driver::new(run);
    let mut rec = Recorder::new(&recorder_config(run, h, n, driver.predict_s()));
    let mut x: PlantState = plant.equilibrium();
    let mut stepper = ahc_plant::Stepper::new(plant, run.integrator, h);

    for k in 0..n {
        // The ship's true heave, and what the controller gets: the truth, or the estimate of a
        // unit's telegrams. Without a truth the plant moves with the measured heave.
        let o = source.tick();
        let measured = o.measured_sample();
        let (truth, load_acc) = match &o.truth {
            Some(t) => (t.measured, t.load_acc_mid_m_s2),
            None => (measured, measured.acc_m_s2),
        };
        let moving = HeaveOverTick {
            pos_m: truth.pos_m,
            rate_m_s: truth.vel_m_s,
            acc_mid_m_s2: load_acc,
        };
        let y = plant.outputs(&x);
        let (out, brake, safe) = driver.command(k, o.t_s, o.usable().then_some(&measured), &y);
        let mut row = trace_row(o.t_s, &truth, &measured, &y, &out);
        driver.operated_row(plant, &mut row);
        row.ship = o.truth.and_then(|t| t.vessel).map(|v| ahc_record::ShipRow {
            roll_rad: v.ship.roll.pos_m,
            pitch_rad: v.ship.pitch.pos_m,
            heave_mru_m: v.at_mru.pos_m,
        });
        sink(&row);
        rec.push(&row, &measured, safe);

        // As plant-process applies a command: the drive's current and brake.
        let input = PlantInput::over_tick(out.valve_a, brake, moving, h);
        stepper.step(plant, &mut x, &input);

        if let Some(what) = diverged(&x, &out, y.payout_m - row.payout_set_m, omega_limit) {
            return Err(SimError::Diverged {
                t_s: o.t_s + h,
                what,
                hint: driver.divergence_hint(),
            });
        }
    }
    let energy = Energy {
        motor_j: x.e_motor_j,
        recovered_j: x.e_pump_j,
        dissipated_j: x.e_diss_j,
    };
    let mut summary = rec.finish(energy, n);
    driver.account(&mut summary);
    Ok((summary, source.report()))
}

/// What the recorder of `run` scores, over `n` ticks of `h` s.
fn recorder_config<C: Law>(run: &Run<C>, h: f64, n: u64, predict_s: f64) -> RecorderConfig {
    let p = run.plant.params();
    RecorderConfig {
        eval_start_s: run.eval_start_s,
        tick_s: h,
        measured_apart: run.sensing != Sensing::Ideal && run.sensing.truth_known(),
        predict_s,
        step_at_s: run.step_at_s,
        i_max_a: p.i_max_a,
        ticks: n,
        n_max_rad_s: p.omega_max_rad_s(),
        tension_min_n: p.tension_min_n,
    }
}

/// The row of a tick: the true and the measured heave, the plant's outputs at the tick and the
/// commands for it (as the monitor assembles it from the group's topics).
fn trace_row(
    t_s: f64,
    truth: &Motion,
    measured: &Motion,
    y: &ahc_plant::PlantOutputs,
    out: &ControlOutputs,
) -> TraceRow {
    TraceRow {
        t_s,
        heave_m: truth.pos_m,
        heave_measured_m: measured.pos_m,
        load_m: truth.pos_m - y.load_below_m,
        payout_m: y.payout_m,
        piston_m: y.piston_m,
        winch_speed_rad_s: y.winch_speed_rad_s,
        pressure_pa: y.pressure_pa,
        tension_n: y.tension_n,
        valve_a: out.valve_a,
        winch_speed_ref_rad_s: out.winch_speed_ref_rad_s,
        piston_ref_m: out.piston_ref_m,
        hydraulic_power_w: y.hydraulic_power_w,
        payout_set_m: 0.0,
        load_set_m: 0.0,
        tension_set_n: 0.0,
        ship: None,
    }
}

/// What commands the valve: the controller task (as rt-controller runs it) and the drive (as
/// plant-process applies it), or a bump test. (One value per run: the size difference does not
/// matter.)
#[allow(clippy::large_enum_variant)]
enum Driver<C: Law> {
    Task(Box<Closed<C>>),
    Bump { step_a: f64, at_s: f64, i_eq: f64 },
}

/// The closed loop's two tasks and the faults played on them (`ahc_task::fault`).
struct Closed<C: Law> {
    task: ControllerTask<C>,
    drive: ahc_task::Drive,
    drive_state: ahc_task::DriveState,
    faults: Vec<Fault>,
    /// The last command published and its buffer: the trace's set-points while the controller
    /// does not run are the buffer's (what its law computed for those ticks, as it catches up
    /// on them when it runs again), as the monitor records them.
    last: (ahc_task::Command, ahc_task::Plan),
    /// The drive's brake over the last tick was its watchdog's (the plant sample says so).
    watchdog: bool,
    /// The last command asked for the brake (the controller's safe state).
    safe: bool,
}

impl<C: Law> Closed<C> {
    /// Tick `k`: the controller on the heave `heave` (`None`: invalid) and the sensors `y`, as
    /// the faults let it run, then the drive on what reached it. The outputs (the valve as
    /// applied), whether the drive sets the brake, and whether the last command was the safe
    /// state's.
    fn tick(
        &mut self,
        k: u64,
        heave: Option<&Motion>,
        y: &ahc_plant::PlantOutputs,
    ) -> (ControlOutputs, bool, bool) {
        let f = ahc_task::fault::at(&self.faults, k);
        let sensed = PlantIn {
            drive_watchdog: self.watchdog,
            ..PlantIn::sensed(k, y)
        };
        let fresh = (!f.controller_stalled).then(|| {
            let (h, p) = task_inputs(k, &f, heave, sensed);
            let c = self.task.tick(k, h, p);
            self.set_point(k, &c)
        });
        let fresh = fresh.filter(|_| !f.command_dropped);
        if f.plant_restarted {
            self.drive_state = self.drive.state();
        }
        let a = match f.plant_down {
            // plant-process down: the winch de-energised and braked (`ahc_task::fault`).
            true => ahc_task::Applied::DEAD,
            false => self
                .drive
                .tick(&mut self.drive_state, k, fresh, Some(&sensed)),
        };
        self.watchdog = a.brake == Some(ahc_task::BrakeCause::NoCommand);
        let set_points = self.last.1.outputs_at(&self.last.0, k);
        let out = ControlOutputs {
            valve_a: a.valve_a,
            ..set_points
        };
        (out, a.brake_set, self.safe)
    }
}

impl<C: Law> Closed<C> {
    /// The command of tick `k` as the drive keeps it (and as the trace's set-points).
    fn set_point(&mut self, k: u64, c: &ahc_task::Command) -> ahc_task::SetPoint {
        self.safe = c.brake_request.is_some();
        // Without faults every command reaches the drive and its buffer is never played: not
        // planned (16 more runs of the law a tick), as lockstep does not.
        let plan = match self.faults.is_empty() {
            true => ahc_task::Plan::held(c),
            false => self.task.plan(c),
        };
        self.last = (*c, plan);
        ahc_task::SetPoint {
            seq: k,
            valve_a: c.valve_a,
            plan_valve_a: plan.valve_a,
            brake_request: c.brake_request,
        }
    }
}

/// What the controller is handed at tick `k` under the faults `f`: the heave (`None`: the unit's
/// output is invalid) and the sensors, or nothing for a dropped one.
fn task_inputs(
    k: u64,
    f: &ahc_task::fault::Faulted,
    heave: Option<&Motion>,
    sensed: PlantIn,
) -> (Input<HeaveIn>, Input<PlantIn>) {
    let h = match heave {
        _ if f.heave_dropped => Input::Missing,
        None => Input::Invalid,
        Some(m) => Input::Admitted(HeaveIn {
            seq: k,
            t_ns: 0,
            heave: ahc_task::Motion {
                pos_m: m.pos_m,
                vel_m_s: m.vel_m_s,
                acc_m_s2: m.acc_m_s2,
            },
            origin: 0,
        }),
    };
    let p = match f.plant_dropped {
        true => Input::Missing,
        false => Input::Admitted(sensed),
    };
    (h, p)
}

/// The primed outputs as a command of tick 0 with its buffer held: the trace's set-points of a
/// controller that has published nothing yet.
fn primed(out: &ControlOutputs) -> (ahc_task::Command, ahc_task::Plan) {
    let c = ahc_task::Command {
        valve_a: out.valve_a,
        winch_speed_ref_rad_s: out.winch_speed_ref_rad_s,
        piston_ref_m: out.piston_ref_m,
        ..Default::default()
    };
    (c, ahc_task::Plan::held(&c))
}

impl<C: Law> Driver<C> {
    fn new(run: &Run<C>) -> Self {
        let (bank, schedule) = match &run.drive {
            Drive::Closed(c) => (vec![c.clone()], Vec::new()),
            Drive::Bank { bank, schedule } => (bank.clone(), schedule.clone()),
            Drive::Bump { step_a, at_s } => {
                return Self::Bump {
                    step_a: *step_a,
                    at_s: *at_s,
                    i_eq: run.plant.equilibrium_current_a(),
                };
            }
        };
        let cfg = TaskConfig::for_plant(&run.plant, run.stale_ticks)
            .with_ride_through(run.ride_through_ticks);
        let start = equilibrium_operating_point(&run.plant);
        let drive = ahc_task::Drive::new(&cfg, run.plant.equilibrium_current_a());
        Self::Task(Box::new(Closed {
            task: ControllerTask::new(bank, &start, cfg, schedule)
                .with_operations(run.operations.clone()),
            drive_state: drive.state(),
            drive,
            faults: run.faults.clone(),
            // (Before the first command, the primed outputs.)
            last: primed(&start.outputs),
            watchdog: false,
            safe: false,
        }))
    }

    fn task(&self) -> Option<&ControllerTask<C>> {
        match self {
            Self::Task(c) => Some(&c.task),
            Self::Bump { .. } => None,
        }
    }

    /// The prediction horizon of the controller active at the start, s.
    fn predict_s(&self) -> f64 {
        self.task()
            .map_or(0.0, |t| t.active_controller().predict_s())
    }

    /// The outputs for tick `k` (the valve as applied), whether the brake is applied, and
    /// whether the controller's last command was its safe state's (the record's safe-state
    /// ticks, as the group's monitor counts them from its telemetry).
    fn command(
        &mut self,
        k: u64,
        t_s: f64,
        heave: Option<&Motion>,
        y: &ahc_plant::PlantOutputs,
    ) -> (ControlOutputs, bool, bool) {
        match self {
            Self::Task(closed) => closed.tick(k, heave, y),
            Self::Bump { step_a, at_s, i_eq } => {
                let bump = if t_s >= *at_s { *step_a } else { 0.0 };
                let out = ControlOutputs {
                    valve_a: *i_eq + bump,
                    ..Default::default()
                };
                (out, false, false)
            }
        }
    }

    /// The operator's columns of a row: the payout asked for, where the load would rest at it,
    /// the constant-tension set-point (0 without a task).
    fn operated_row(&self, plant: &Plant, row: &mut TraceRow) {
        row.payout_set_m = self.task().map_or(0.0, |t| t.operator_payout_m());
        row.load_set_m = plant.load_at_rest_below_m(row.payout_set_m);
        row.tension_set_n = self.task().map_or(0.0, |t| t.tension_set_n());
    }

    /// The task's accounts into the run's summary: safe-state episodes by cause, the winch's
    /// cuts, the compensation window's ticks and alarms (none for a bump test).
    fn account(&self, summary: &mut Summary) {
        let Some(t) = self.task() else { return };
        let c = t.counters();
        summary.safe_episodes = c.accounts.episodes_by_cause().collect();
        (
            summary.winch_cuts,
            summary.window_ticks,
            summary.window_alarms,
        ) = (c.winch_cuts, c.window_ticks, c.window_alarms);
    }

    fn divergence_hint(&self) -> String {
        match self.task().and_then(|t| t.active_controller().eso_report()) {
            Some(r) if r.iter().any(|&v| v >= 1.0) => format!(
                " (the controller's discrete ESO is unstable: spectral radii outer/middle/inner {:.2}/{:.2}/{:.2})",
                r[0], r[1], r[2]
            ),
            _ => String::new(),
        }
    }
}

fn diverged(x: &PlantState, out: &ControlOutputs, payout: f64, omega_limit: f64) -> Option<String> {
    if !x.is_finite() {
        return Some("the plant state is no longer finite".into());
    }
    if !(out.valve_a.is_finite()
        && out.piston_ref_m.is_finite()
        && out.winch_speed_ref_rad_s.is_finite())
    {
        return Some("the controller output is no longer finite".into());
    }
    if payout.abs() > MAX_PAYOUT_M {
        return Some(format!(
            "payout {payout:.1} m (off the operator's) is beyond ±{MAX_PAYOUT_M} m"
        ));
    }
    if x.omega.abs() > omega_limit {
        return Some(format!(
            "winch speed {:.0} rad/s is beyond {omega_limit:.0} rad/s",
            x.omega
        ));
    }
    None
}
