//! `ahc-controller`: the controller task (`ahc_task::ControllerTask`, the code rt-controller
//! runs): the staleness rule and the ride-through, the winch's envelope and trips, the safe state
//! and its brake request, the active law (three-loop ADRC or PID, a controller file).
//!
//! Its parameters are the controller file's, one FMI parameter per loop and key of the one
//! description `ahc_control::ADRC` / `ahc_control::PID` (`adrc.outer.td_r`, `pid.inner.kp`, …,
//! with their domains as min/max); the kind that does not match the file is refused if set.
//! Set before the start, they are applied to the file's controller and the result admitted as
//! a loaded file is (its domains, the plant's envelope, the closed-loop check). Set between
//! steps, each is a retune as `ahc ctl set` makes one: admitted (also from the winch's state
//! now), then swapped in bumplessly at the next step; refused, nothing changes and the call
//! returns `fmi2Error` with the reason in the log.

use crate::vars::{Causality, Value, Values, Var, Variability, Vars};
use crate::{Experiment, FmuError, Model, TaskParams, config_file, refused};
use ahc_control::{ADRC, Controller, LOOP_NAMES, Law, PID, Param, Sign, StabilityPolicy};
use ahc_plant::Plant;
use ahc_task::check::{Admission, Start};
use ahc_task::operate::OpCommand;
use ahc_task::{
    Change, ControlEnd, ControllerTask, HeaveIn, Input, Motion, PlantIn, Requester, TICK_S,
};
use std::path::{Path, PathBuf};

/// The controller files whose values are the parameters' start values.
const DEFAULT_ADRC: &str = "adrc";
const DEFAULT_PID: &str = "pid-no-overshoot";

/// The controller's value references.
#[derive(Debug, Clone)]
pub struct Io {
    controller: u32,
    plant: u32,
    task: TaskParams,
    /// In the order of [`HEAVE`] and [`SENSORS`].
    heave: [u32; 3],
    sensors: [u32; 4],
    heave_valid: u32,
    drive_watchdog: u32,
    /// In the order of [`COMMAND`].
    command: [u32; 3],
    command_tick: u32,
    brake_request: u32,
    safe_state: u32,
    operator: Operator,
    /// The tuning parameters: (kind, `<loop>.<key>`, Real reference).
    params: Vec<(&'static str, String, u32)>,
}

/// The operator's requests (`ahc ctl lower|hoist|stop|goto|engage|disengage` as FMI variables)
/// and what the task made of them.
#[derive(Debug, Clone, Copy)]
struct Operator {
    /// Inputs: a new value of `request` is a new request, of `kind` with `speed` and `wire_out`.
    request: u32,
    kind: u32,
    speed: u32,
    wire_out: u32,
    /// Outputs: the last request answered and whether it was refused; the operator's payout,
    /// the constant-tension set-point, whether the load is landed.
    answered: u32,
    refused: u32,
    payout_set: u32,
    tension_set: u32,
    landed: u32,
}

impl Operator {
    fn describe(v: &mut Vars) -> Self {
        use Causality::{Input, Output};
        let discrete = Variability::Discrete;
        let int = |v: &mut Vars, name: &str, c, doc: &str| {
            v.add(name, c, discrete, Value::Integer(0), doc)
        };
        Self {
            request: int(v, "operator_request", Input,
                "the operator's request number: each new value is a request (operator_kind with its speed and wire-out)"),
            kind: int(v, "operator_kind", Input,
                "1 lower, 2 hoist (at operator_speed_m_s), 3 stop, 4 go to operator_wire_out_m at operator_speed_m_s, 5 engage, 6 disengage"),
            speed: v.real("operator_speed_m_s", Input, Some("m/s"), "the request's speed (> 0)"),
            wire_out: v.real("operator_wire_out_m", Input, Some("m"), "a go-to's wire-out below the sheave"),
            answered: int(v, "operator_answered", Output, "the last request the task answered (taken or refused)"),
            refused: v.flag("operator_refused", Output, false,
                "the last request answered was refused (the reason is in the log, and the step returns fmi2Warning)"),
            payout_set: v.real("payout_set_m", Output, Some("m"), "the operator's payout the task runs"),
            tension_set: v.real("tension_set_n", Output, Some("N"), "the constant-tension set-point of a landed load (0 hanging)"),
            landed: v.flag("landed", Output, false, "the load is landed (the constant-tension law runs)"),
        }
    }

    /// A request asked for in step `k`'s inputs, if `request` changed since `last`.
    fn asked(&self, v: &Values, last: &mut i32) -> Result<Option<(u64, OpCommand)>, String> {
        let id = v.integer[self.request as usize];
        if id == *last {
            return Ok(None);
        }
        *last = id;
        let kind = v.integer[self.kind as usize];
        let (speed, wire_out) = (v.real[self.speed as usize], v.real[self.wire_out as usize]);
        let (a, b) = match kind {
            4 => (wire_out, speed),
            _ => (speed, 0.0),
        };
        let cmd = u32::try_from(kind)
            .ok()
            .and_then(|k| OpCommand::from_code(k, a, b));
        match cmd {
            Some(c) => Ok(Some((id as u64, c))),
            None => Err(format!(
                "operator_request {id}: operator_kind {kind} is none of 1-6: ignored"
            )),
        }
    }
}

/// The heave estimate (Real inputs): name, unit, meaning.
const HEAVE: [(&str, &str, &str); 3] = [
    ("heave_m", "m", "heave estimate at the sheave, up"),
    ("heave_rate_m_s", "m/s", "heave rate estimate"),
    ("heave_acc_m_s2", "m/s2", "heave acceleration estimate"),
];

/// The winch's sensors (Real inputs).
const SENSORS: [(&str, &str, &str); 4] = [
    ("payout_m", "m", "load payout, paying out positive"),
    (
        "winch_speed_rad_s",
        "rad/s",
        "winch speed, hauling in positive",
    ),
    ("piston_m", "m", "control piston position x_g"),
    ("tension_n", "N", "rope tension"),
];

/// The command (Real outputs).
const COMMAND: [(&str, &str, &str); 3] = [
    ("valve_a", "A", "servo-valve current commanded for the step"),
    (
        "winch_speed_ref_rad_s",
        "rad/s",
        "the middle loop's speed set-point",
    ),
    ("piston_ref_m", "m", "the inner loop's piston set-point"),
];

impl Io {
    /// The description of the controller's variables; the tuning parameters' start values are
    /// those of the shipped `adrc` and `pid-no-overshoot` files in `config`, the sensors' the
    /// shipped winch at rest (an input not yet wired reads a winch at rest, not a slack rope).
    pub fn describe(config: &Path) -> Result<(Vars, Io), FmuError> {
        use Causality::{Input, Output};
        let (adrc, pid, at_rest) = starts(config)?;
        let mut v = Vars::default();
        let controller = v.parameter("controller", Value::String(DEFAULT_ADRC.into()),
            "controller file: a name in resources/config/controllers (adrc, adrc-ff, pid-overshoot, …) or a path");
        let plant = v.parameter(
            "plant",
            Value::String(String::new()),
            "plant file the task is built for (a path; empty: resources/config/plant.toml)",
        );
        let task = TaskParams::describe(&mut v);
        let heave = HEAVE.map(|(n, u, d)| v.real(n, Input, Some(u), d));
        let mut i = 0;
        let sensors = SENSORS.map(|(n, u, d)| {
            let vr = v.real(n, Input, Some(u), d);
            v.last_mut().start = Value::Real(at_rest[i]);
            i += 1;
            vr
        });
        let heave_valid = v.flag(
            "heave_valid",
            Input,
            true,
            "the heave estimate may be used (false: the unit's output is invalid, no heave)",
        );
        let drive_watchdog = v.flag(
            "drive_watchdog",
            Input,
            false,
            "the drive's watchdog braked over the last step (the winch's drive_watchdog)",
        );
        let command = COMMAND.map(|(n, u, d)| v.real(n, Output, Some(u), d));
        let command_tick = v.add(
            "command_tick",
            Output,
            Variability::Discrete,
            Value::Integer(-1),
            "the tick the command is for (-1 before the first step)",
        );
        let brake_request = v.add(
            "brake_request",
            Output,
            Variability::Discrete,
            Value::Integer(0),
            "the command asks for the brake (the safe state): 0 no, 1 a safe stop 1 first (an input lost), 2 a halt first (a trip)",
        );
        let safe_state = v.flag("safe_state", Output, false, "the task is in its safe state");
        let operator = Operator::describe(&mut v);
        let mut params = Vec::new();
        add_params(&mut v, &mut params, "adrc", &ADRC, &adrc);
        add_params(&mut v, &mut params, "pid", &PID, &pid);
        let io = Io {
            controller,
            plant,
            task,
            heave,
            sensors,
            heave_valid,
            drive_watchdog,
            command,
            command_tick,
            brake_request,
            safe_state,
            operator,
            params,
        };
        Ok((v, io))
    }
}

/// The start values: the shipped ADRC and PID files, and the shipped winch's sensors at rest.
fn starts(config: &Path) -> Result<(Controller, Controller, [f64; 4]), FmuError> {
    let load = |name| -> Result<Controller, FmuError> {
        let file = config_file(config, "controllers", name, name)?;
        Ok(ahc_config::load_controller(&file, StabilityPolicy::Refuse)?.controller)
    };
    let winch = ahc_config::load_plant(&config.join("plant.toml"))?;
    let y = winch.outputs(&winch.equilibrium());
    let at_rest = [y.payout_m, y.winch_speed_rad_s, y.piston_m, y.tension_n];
    Ok((load(DEFAULT_ADRC)?, load(DEFAULT_PID)?, at_rest))
}

/// One Real parameter per loop and key of `table` (`kind.<loop>.<key>`), started at `c`'s values.
fn add_params<C>(
    v: &mut Vars,
    params: &mut Vec<(&'static str, String, u32)>,
    kind: &'static str,
    table: &[Param<C>],
    c: &Controller,
) {
    for l in LOOP_NAMES {
        for p in table {
            let path = format!("{l}.{}", p.key);
            let variability = match p.retune {
                true => Variability::Tunable,
                false => Variability::Fixed,
            };
            let start = c.param(&path).unwrap_or(f64::NAN);
            let unit = match p.unit {
                "" => String::new(),
                u => format!(" [{u}]"),
            };
            let doc = format!("{} loop: {}{unit}; domain {}", l, p.doc, p.range);
            let name = format!("{kind}.{path}");
            let vr = v.add(
                name,
                Causality::Parameter,
                variability,
                Value::Real(start),
                doc,
            );
            let var = v.last_mut();
            var.unit = (p.unit == "s").then_some("s");
            var.min = Some(match p.sign {
                Sign::Positive | Sign::NonNegative if p.min == 0.0 => 0.0,
                _ => p.min,
            });
            var.max = Some(p.max);
            params.push((kind, path, vr));
        }
    }
}

/// The task once started, with what a retune is admitted against.
struct Running {
    task: ControllerTask,
    end: ControlEnd,
    admission: Admission,
    /// The last plant sample and command (a retune is checked from the winch's state now).
    last: (PlantIn, f64),
    changes: u64,
    /// The operator's last request number seen.
    request: i32,
}

pub struct ControllerModel {
    io: Io,
    config: PathBuf,
    running: Option<Box<Running>>,
}

impl ControllerModel {
    pub fn new(io: Io, config: &Path) -> Self {
        Self {
            io,
            config: config.to_path_buf(),
            running: None,
        }
    }

    /// The controller file with the parameters the importer set, admitted for `plant`.
    fn controller(&self, v: &Values, admission: &Admission) -> Result<Controller, FmuError> {
        let name = &v.string[self.io.controller as usize];
        let file = config_file(&self.config, "controllers", name, DEFAULT_ADRC)?;
        let mut c = ahc_config::load_controller(&file, StabilityPolicy::Refuse)?.controller;
        if (c.period_s() - TICK_S).abs() > 1e-12 {
            return Err(refused("controller", name, "its h is not the 1 ms tick"));
        }
        for (kind, path, vr) in &self.io.params {
            if !v.real_set[*vr as usize] {
                continue;
            }
            let value = v.real[*vr as usize];
            let full = format!("{kind}.{path}");
            if *kind != c.kind() {
                let why = format!("the controller {name} is of kind {}", c.kind());
                return Err(refused(&full, &value.to_string(), &why));
            }
            if path.ends_with(".h") {
                return Err(refused(&full, &value.to_string(), "h is the file's"));
            }
            c = c
                .with_param(path, value)
                .map_err(|e| refused(&full, &value.to_string(), &e.to_string()))?;
        }
        admission
            .admit(&c)
            .map_err(|e| refused("controller", name, &e.to_string()))?;
        Ok(c)
    }

    /// The active controller's parameters into the values (the file's, as admitted).
    fn write_params(&self, v: &mut Values, c: &Controller) {
        for (kind, path, vr) in &self.io.params {
            if *kind == c.kind()
                && let Some(x) = c.param(path)
            {
                v.real[*vr as usize] = x;
            }
        }
    }

    fn write_command(&self, v: &mut Values, c: &ahc_task::Command, safe: bool) {
        let values = [c.valve_a, c.winch_speed_ref_rad_s, c.piston_ref_m];
        for (vr, x) in self.io.command.iter().zip(values) {
            v.real[*vr as usize] = x;
        }
        v.integer[self.io.command_tick as usize] = c.seq as i32;
        v.integer[self.io.brake_request as usize] = ahc_task::Stop::code(c.brake_request) as i32;
        v.boolean[self.io.safe_state as usize] = safe;
    }

    /// The operator's outputs after a tick; a refusal's reason (the importer is warned).
    fn write_operator(&self, v: &mut Values, r: &mut Running) -> Option<String> {
        let o = &self.io.operator;
        v.real[o.payout_set as usize] = r.task.operator_payout_m();
        v.real[o.tension_set as usize] = r.task.tension_set_n();
        v.boolean[o.landed as usize] =
            !matches!(r.task.mode(), ahc_task::landing::Mode::Hanging { .. });
        let (id, outcome) = r.end.operated.pop().ok()?;
        v.integer[o.answered as usize] = id as i32;
        v.boolean[o.refused as usize] = outcome.refused.is_some();
        let why = outcome.refused?;
        Some(format!(
            "operator_request {id} ({}) refused: {why}",
            outcome.command
        ))
    }

    /// The inputs of step `k` as the task takes them.
    fn inputs(&self, v: &Values, k: u64) -> (Input<HeaveIn>, Input<PlantIn>) {
        let r = |vr: u32| v.real[vr as usize];
        let heave = match v.boolean[self.io.heave_valid as usize] {
            false => Input::Invalid,
            true => Input::Admitted(HeaveIn {
                seq: k,
                t_ns: 0,
                heave: Motion {
                    pos_m: r(self.io.heave[0]),
                    vel_m_s: r(self.io.heave[1]),
                    acc_m_s2: r(self.io.heave[2]),
                },
                origin: 0,
            }),
        };
        let [payout, speed, piston, tension] = self.io.sensors;
        let plant = PlantIn {
            seq: k,
            t_ns: 0,
            payout_m: r(payout),
            winch_speed_rad_s: r(speed),
            piston_m: r(piston),
            tension_n: r(tension),
            drive_watchdog: v.boolean[self.io.drive_watchdog as usize],
            origin: 0,
        };
        (heave, Input::Admitted(plant))
    }
}

impl Model for ControllerModel {
    fn start(&mut self, v: &mut Values, _e: &Experiment) -> Result<(), FmuError> {
        let name = &v.string[self.io.plant as usize];
        let plant: Plant =
            ahc_config::load_plant(&config_file(&self.config, "", name, "plant.toml")?)?;
        let admission = Admission::for_plant(&plant);
        let c = self.controller(v, &admission)?;
        self.write_params(v, &c);
        let cfg = self.io.task.config(&plant, v)?;
        let start = ahc_task::equilibrium_operating_point(&plant);
        let (mailbox, end) = ahc_task::mailbox();
        let task = ControllerTask::new(vec![c], &start, cfg, Vec::new()).with_mailbox(mailbox);
        let first = ahc_task::Command {
            seq: 0,
            valve_a: start.outputs.valve_a,
            winch_speed_ref_rad_s: start.outputs.winch_speed_ref_rad_s,
            piston_ref_m: start.outputs.piston_ref_m,
            ..Default::default()
        };
        self.write_command(v, &first, false);
        v.integer[self.io.command_tick as usize] = -1;
        let p = PlantIn::sensed(0, &plant.outputs(&plant.equilibrium()));
        self.running = Some(Box::new(Running {
            task,
            end,
            admission,
            last: (p, plant.equilibrium_current_a()),
            changes: 0,
            request: v.integer[self.io.operator.request as usize],
        }));
        Ok(())
    }

    fn step(&mut self, v: &mut Values, k: u64) -> Result<Option<String>, FmuError> {
        let (h, p) = self.inputs(v, k);
        let mut r = self
            .running
            .take()
            .ok_or_else(|| FmuError::Model("not started".into()))?;
        let mut warning = None;
        match self.io.operator.asked(v, &mut r.request) {
            Ok(Some(asked)) => {
                let _ = r.end.operations.push(asked);
            }
            Ok(None) => {}
            Err(w) => warning = Some(w),
        }
        let c = r.task.tick(k, h, p);
        if let Input::Admitted(p) = p {
            r.last = (p, c.valve_a);
        }
        // A retune admitted between the steps took effect in this tick (or was refused there).
        let ack = r.end.acks.pop().ok();
        let _ = r.end.returned.pop();
        self.write_command(v, &c, r.task.safe_state());
        if ack.is_some() {
            self.write_params(v, r.task.active_controller());
        }
        if let Some(w) = self.write_operator(v, &mut r) {
            warning = Some(w);
        }
        self.running = Some(r);
        match ack.and_then(|a| a.refused) {
            Some(why) => Err(FmuError::Model(format!(
                "the retune was refused at tick {k}: {why}"
            ))),
            None => Ok(warning),
        }
    }

    fn tune(&mut self, _v: &Values, var: &Var, value: f64) -> Result<(), FmuError> {
        let r = self
            .running
            .as_mut()
            .ok_or_else(|| FmuError::Model("not started".into()))?;
        let (kind, path) = var.name.split_once('.').unwrap_or(("", &var.name));
        let refuse = |why: &str| refused(&var.name, &value.to_string(), why);
        let now = r.task.active_controller();
        if kind != now.kind() {
            return Err(refuse(&format!(
                "the running controller is of kind {}",
                now.kind()
            )));
        }
        let c = now.retuned(path, value).map_err(|e| refuse(&e))?;
        r.admission.admit(&c).map_err(|e| refuse(&e.to_string()))?;
        let start = Start::plant_in(r.admission.plant(), &r.last.0, r.last.1);
        r.admission
            .admit_now(&c, &start)
            .map_err(|e| refuse(&format!("from the winch's state now: {e}")))?;
        r.changes += 1;
        let change = Box::new(Change {
            id: r.changes,
            requester: Requester::Operator,
            target: r.task.active(),
            replacement: Some(c),
        });
        r.end
            .changes
            .push(change)
            .map_err(|_| refuse("too many changes pending"))
    }
}
