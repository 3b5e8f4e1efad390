//! `ahc-winch`: the winch as plant-process runs it: the drive's rule (`ahc_task::Drive`: the
//! winch's bounds and the valve slew on its own sensors, the brake as asked for, its watchdog's
//! brake when the commands stop) and the plant (eqs. 1-11, the brake; RK4 in 10 substeps or the
//! exact zero-order-hold step).
//!
//! A step from t_k: the drive applies the command the importer set (for tick `command_tick`,
//! or this step's tick when the importer leaves it at −1) on the sensors at t_k; the plant
//! integrates [t_k, t_k+1] with that current held and the heave over the step (its position
//! and rate at t_k, its acceleration at mid-step); the outputs are then the sensors at t_k+1 and
//! what was applied over the step.

use crate::vars::{Causality, Value, Values, Variability, Vars};
use crate::{Experiment, FmuError, Model, STEP_S, TaskParams, config_file, refused};
use ahc_plant::{HeaveOverTick, Plant, PlantInput, PlantState, Stepper};
use ahc_task::{BrakeCause, Drive, DriveState, PlantIn, SetPoint, Stop};
use std::path::{Path, PathBuf};

/// The winch's value references.
#[derive(Debug, Clone, Copy)]
pub struct Io {
    plant: u32,
    integrator: u32,
    task: TaskParams,
    /// `valve_a`, then the heave over the step: position, rate, mid-step acceleration.
    command: u32,
    heave: [u32; 3],
    brake_request: u32,
    command_tick: u32,
    /// In the order of [`SENSORS`].
    sensors: [u32; 7],
    valve_applied_a: u32,
    brake: u32,
    drive_watchdog: u32,
}

/// The Real inputs: name, unit, meaning.
const INPUTS: [(&str, &str, &str); 4] = [
    (
        "valve_a",
        "A",
        "servo-valve current commanded for this step",
    ),
    (
        "heave_m",
        "m",
        "true heave at the sheave at the step's start, up (a seabed is met by it)",
    ),
    (
        "heave_rate_m_s",
        "m/s",
        "true heave rate at the step's start",
    ),
    (
        "heave_acc_mid_m_s2",
        "m/s2",
        "true heave acceleration at mid-step, applied to the load",
    ),
];

/// The sensors (Real outputs at the step's end): name, unit, meaning.
const SENSORS: [(&str, &str, &str); 7] = [
    ("payout_m", "m", "load payout, paying out positive"),
    (
        "winch_speed_rad_s",
        "rad/s",
        "winch (motor) speed, hauling in positive",
    ),
    ("piston_m", "m", "control piston position x_g"),
    ("tension_n", "N", "rope tension at the load"),
    (
        "pressure_pa",
        "Pa",
        "control cylinder's pressure difference",
    ),
    (
        "load_below_m",
        "m",
        "the load's distance below the sheave (the load: heave − this)",
    ),
    (
        "hydraulic_power_w",
        "W",
        "hydraulic power of the secondary unit, motoring positive",
    ),
];

impl Io {
    /// The description of the winch's variables.
    pub fn describe() -> (Vars, Io) {
        use Causality::{Input, Output};
        let mut v = Vars::default();
        let plant = v.parameter(
            "plant",
            Value::String(String::new()),
            "plant file (a path; empty: the FMU's resources/config/plant.toml)",
        );
        let integrator = v.parameter(
            "integrator",
            Value::String("rk4".into()),
            "rk4 (10 substeps a tick, the reference) or exact (the zero-order-hold step)",
        );
        let task = TaskParams::describe(&mut v);
        let [command, heave @ ..] = INPUTS.map(|(n, u, d)| v.real(n, Input, Some(u), d));
        let brake_request = v.add(
            "brake_request",
            Input,
            Variability::Discrete,
            Value::Integer(0),
            "the command asks for the brake (the controller's safe state): 0 no, 1 a safe stop 1 first (an input lost), 2 a halt first (a trip)",
        );
        let command_tick = v.add(
            "command_tick",
            Input,
            Variability::Discrete,
            Value::Integer(-1),
            "the tick the command is for (the controller's command_tick); -1: this step's",
        );
        let sensors = SENSORS.map(|(n, u, d)| v.real(n, Output, Some(u), d));
        let valve_applied_a = v.real(
            "valve_applied_a",
            Output,
            Some("A"),
            "current the drive applied over the last step",
        );
        let brake = v.flag(
            "brake",
            Output,
            false,
            "the brake was set over the last step (the drive's stop at its end)",
        );
        let drive_watchdog = v.flag("drive_watchdog", Output, false,
            "the drive's watchdog braked over the last step (no fresh command for the ride-through)");
        let io = Io {
            plant,
            integrator,
            task,
            command,
            heave,
            brake_request,
            command_tick,
            sensors,
            valve_applied_a,
            brake,
            drive_watchdog,
        };
        (v, io)
    }
}

/// The winch once started.
struct Running {
    plant: Plant,
    x: PlantState,
    stepper: Stepper,
    drive: Drive,
    state: DriveState,
    /// The drive's watchdog braked over the last step (the next sample says so).
    watchdog: bool,
}

pub struct WinchModel {
    io: Io,
    config: PathBuf,
    running: Option<Box<Running>>,
}

impl WinchModel {
    pub fn new(io: Io, config: &Path) -> Self {
        Self {
            io,
            config: config.to_path_buf(),
            running: None,
        }
    }

    fn build(&self, v: &Values) -> Result<Running, FmuError> {
        let file = config_file(
            &self.config,
            "",
            &v.string[self.io.plant as usize],
            "plant.toml",
        )?;
        let plant = ahc_config::load_plant(&file)?;
        let integrator = match v.string[self.io.integrator as usize].as_str() {
            "rk4" => ahc_plant::Integrator::default(),
            "exact" => ahc_plant::Integrator::EXACT,
            other => return Err(refused("integrator", other, "must be rk4 or exact")),
        };
        let cfg = self.io.task.config(&plant, v)?;
        let drive = Drive::new(&cfg, plant.equilibrium_current_a());
        Ok(Running {
            x: plant.equilibrium(),
            stepper: Stepper::new(&plant, integrator, STEP_S),
            state: drive.state(),
            drive,
            plant,
            watchdog: false,
        })
    }

    /// The sensors of `r` into the outputs (in the order of [`SENSORS`]).
    fn write_sensors(&self, v: &mut Values, r: &Running) {
        let y = r.plant.outputs(&r.x);
        let values = [
            y.payout_m,
            y.winch_speed_rad_s,
            y.piston_m,
            y.tension_n,
            y.pressure_pa,
            y.load_below_m,
            y.hydraulic_power_w,
        ];
        for (vr, x) in self.io.sensors.iter().zip(values) {
            v.real[*vr as usize] = x;
        }
    }

    /// The command of step `k` as the drive keeps it (its buffer held: one command a step).
    fn set_point(&self, v: &Values, k: u64) -> Result<SetPoint, FmuError> {
        let valve_a = v.real[self.io.command as usize];
        let seq = match v.integer[self.io.command_tick as usize] {
            t if t < 0 => k,
            t if t as u64 > k => {
                return Err(refused(
                    "command_tick",
                    &t.to_string(),
                    "a command for a later tick",
                ));
            }
            t => t as u64,
        };
        Ok(SetPoint {
            seq,
            valve_a,
            plan_valve_a: [valve_a; ahc_task::PLAN_TICKS],
            brake_request: Stop::from_code(v.integer[self.io.brake_request as usize].max(0) as u32),
        })
    }
}

impl Model for WinchModel {
    fn start(&mut self, v: &mut Values, _e: &Experiment) -> Result<(), FmuError> {
        let r = self.build(v)?;
        self.write_sensors(v, &r);
        v.real[self.io.valve_applied_a as usize] = r.drive.hold_a;
        self.running = Some(Box::new(r));
        Ok(())
    }

    fn step(&mut self, v: &mut Values, k: u64) -> Result<Option<String>, FmuError> {
        let sp = self.set_point(v, k)?;
        let mut r = self
            .running
            .take()
            .ok_or_else(|| FmuError::Model("not started".into()))?;
        let y = r.plant.outputs(&r.x);
        let sensed = PlantIn {
            drive_watchdog: r.watchdog,
            ..PlantIn::sensed(k, &y)
        };
        let a = r.drive.tick(&mut r.state, k, Some(sp), Some(&sensed));
        r.watchdog = a.brake == Some(BrakeCause::NoCommand);
        let [pos_m, rate_m_s, acc_mid_m_s2] = self.io.heave.map(|vr| v.real[vr as usize]);
        let heave = HeaveOverTick {
            pos_m,
            rate_m_s,
            acc_mid_m_s2,
        };
        let input = PlantInput::over_tick(a.valve_a, a.brake_set, heave, STEP_S);
        r.stepper.step(&r.plant, &mut r.x, &input);
        if !r.x.is_finite() {
            return Err(FmuError::Model(format!(
                "the plant state is no longer finite after the step from tick {k}"
            )));
        }
        self.write_sensors(v, &r);
        v.real[self.io.valve_applied_a as usize] = a.valve_a;
        v.boolean[self.io.brake as usize] = a.brake_set;
        v.boolean[self.io.drive_watchdog as usize] = r.watchdog;
        self.running = Some(r);
        Ok(None)
    }
}
