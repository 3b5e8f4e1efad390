//! The controller task, the winch and the heave source as FMI 2.0 co-simulation FMUs, so that a
//! vessel or crane model in the Open Simulation Platform, Simulink, Dymola, OpenModelica or FMPy
//! can run this project's controller (and its winch) in its own co-simulation.
//!
//! One shared library serves three models, each its own FMU (its `modelDescription.xml`, this
//! library as `binaries/linux64/<modelIdentifier>.so`, the configuration folder in `resources/`):
//! - `ahc-controller` ([`controller`]): `ahc_task::ControllerTask`, the code rt-controller runs,
//!   with its envelope, its safe state and its admission of a retune;
//! - `ahc-winch` ([`winch`]): the drive's rule (`ahc_task::Drive`, plant-process's) and the plant
//!   (eqs. 1-11, the brake, RK4 or the exact step);
//! - `ahc-heave` ([`heave`]): a scenario's heave source (`ahc_heave::source::HeaveSource`, the
//!   code mru-feeder runs): the true heave and what the controller gets of it.
//!
//! The communication step is the group's tick, 1 ms, and nothing else. In a step from t_k the
//! controller computes the command of tick k from the inputs the importer set at t_k, and the
//! winch integrates [t_k, t_k+1] with the command it was given: a master that steps them in that
//! order within one step (Gauss-Seidel: heave, controller, winch) runs the group's own order
//! (`ahc sim`, lockstep) and gives `ahc sim`'s trace bit for bit; a Jacobi master (every FMU
//! on the outputs of the step before) delays the command by one tick (docs/fmu.md measures it).
//!
//! [`Instance`] is the FMI state machine in safe Rust; `ffi` the C functions over it;
//! [`pack`] writes the `.fmu` files; [`describe`] their model descriptions.

pub mod controller;
pub mod describe;
mod ffi;
pub mod heave;
pub mod pack;
pub mod vars;
pub mod winch;

use std::path::{Path, PathBuf};
use vars::{Causality, Value, Values, Var, Variability, Vars};

/// The communication step every model takes, s: the group's tick.
pub const STEP_S: f64 = ahc_task::TICK_S;

/// The three models.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    Controller,
    Winch,
    Heave,
}

impl Kind {
    pub const ALL: [Kind; 3] = [Kind::Controller, Kind::Winch, Kind::Heave];

    /// The FMU's model name and file stem.
    pub fn model_name(self) -> &'static str {
        match self {
            Kind::Controller => "ahc-controller",
            Kind::Winch => "ahc-winch",
            Kind::Heave => "ahc-heave",
        }
    }

    /// `modelIdentifier`: the binary's file stem in `binaries/linux64/`.
    pub fn identifier(self) -> &'static str {
        match self {
            Kind::Controller => "ahc_controller",
            Kind::Winch => "ahc_winch",
            Kind::Heave => "ahc_heave",
        }
    }

    /// What the model is, for the description.
    pub fn description(self) -> &'static str {
        match self {
            Kind::Controller => {
                "AHC winch controller task (Li et al. 2024 three-loop ADRC or PID), with its envelope, safe state and admission of a retune; 1 ms step"
            }
            Kind::Winch => {
                "AHC hydraulic winch with a secondary component on an 18 MPa network (Li et al. 2024, eqs. 1-11) under its drive's rule; 1 ms step"
            }
            Kind::Heave => {
                "A scenario's ship heave: the truth the load moves with and what the controller gets of it (ideal or a modelled MRU); 1 ms step"
            }
        }
    }

    /// The model's variables; the parameters' start values are read from the configuration
    /// folder `config` (the FMU's `resources/config`).
    pub fn vars(self, config: &Path) -> Result<Vars, FmuError> {
        Ok(match self {
            Kind::Controller => controller::Io::describe(config)?.0,
            Kind::Winch => winch::Io::describe().0,
            Kind::Heave => heave::Io::describe().0,
        })
    }

    /// A fresh model over the configuration folder `config`.
    fn model(self, config: &Path) -> Result<(Vars, Box<dyn Model>), FmuError> {
        Ok(match self {
            Kind::Controller => {
                let (vars, io) = controller::Io::describe(config)?;
                (vars, Box::new(controller::ControllerModel::new(io, config)))
            }
            Kind::Winch => {
                let (vars, io) = winch::Io::describe();
                (vars, Box::new(winch::WinchModel::new(io, config)))
            }
            Kind::Heave => {
                let (vars, io) = heave::Io::describe();
                (vars, Box::new(heave::HeaveModel::new(io, config)))
            }
        })
    }

    /// The model's `guid`: a hash of its interface (each variable's name, type, reference,
    /// causality and variability) and this crate's version, so that a binary refuses a
    /// description it was not built for. Start values are not in it (they come from the files).
    pub fn guid(self, vars: &Vars) -> String {
        let mut text = format!("{}:{}", self.model_name(), env!("CARGO_PKG_VERSION"));
        for v in &vars.list {
            let t = vars::TYPE_NAMES[v.start.type_index()];
            text += &format!(
                ";{}:{t}:{}:{:?}:{:?}",
                v.name, v.vr, v.causality, v.variability
            );
        }
        let (a, b) = (
            fnv1a(&text, 0xcbf2_9ce4_8422_2325),
            fnv1a(&text, 0x6c62_272e_07bb_0142),
        );
        format!(
            "{{{:08x}-{:04x}-{:04x}-{:04x}-{:012x}}}",
            a >> 32,
            (a >> 16) & 0xffff,
            a & 0xffff,
            b >> 48,
            b & 0xffff_ffff_ffff
        )
    }
}

/// FNV-1a, 64 bits, from `basis`.
fn fnv1a(text: &str, basis: u64) -> u64 {
    text.bytes().fold(basis, |h, b| {
        (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3)
    })
}

/// Why a call was refused; each names what it refused.
#[derive(Debug, thiserror::Error)]
pub enum FmuError {
    #[error("no {ty} variable with value reference {vr}")]
    Unknown { ty: &'static str, vr: u32 },
    #[error("{name}: {why}")]
    NotSettable { name: String, why: &'static str },
    #[error("{name} = {value}: refused: {reason}")]
    Refused {
        name: String,
        value: String,
        reason: String,
    },
    #[error(transparent)]
    Config(#[from] ahc_config::ConfigError),
    #[error("{0}")]
    Model(String),
    #[error("{call} in the state {state:?}")]
    State { call: &'static str, state: Phase },
    #[error("a step of {h_s} s: the task runs at a {STEP_S} s tick and takes no other step")]
    StepSize { h_s: f64 },
    #[error("a step from t = {t_s} s, where the model is at {expected_s} s")]
    StepTime { t_s: f64, expected_s: f64 },
    #[error("the instance failed earlier ({0}); reset or free it")]
    Failed(String),
}

/// What a model is run for: the experiment of `fmi2SetupExperiment` and the configuration folder.
#[derive(Debug, Clone, PartialEq)]
pub struct Experiment {
    pub start_s: f64,
    pub stop_s: Option<f64>,
}

/// What each model does at the FMI calls; the values it reads and writes are the instance's.
trait Model {
    /// `fmi2ExitInitializationMode`: build from the parameters, write the outputs at the start.
    fn start(&mut self, v: &mut Values, e: &Experiment) -> Result<(), FmuError>;
    /// `fmi2DoStep` from tick `k`: read the inputs, advance, write the outputs; `Some` says
    /// what the importer should hear of (an operator's request refused: `fmi2Warning`).
    fn step(&mut self, v: &mut Values, k: u64) -> Result<Option<String>, FmuError>;
    /// A tunable parameter set between steps; `Ok` when it took effect (or will at the next step).
    fn tune(&mut self, _v: &Values, var: &Var, _value: f64) -> Result<(), FmuError> {
        Err(FmuError::NotSettable {
            name: var.name.clone(),
            why: "not tunable between steps",
        })
    }
}

/// Where an instance is in FMI 2.0's co-simulation state machine (§4.2.4).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Phase {
    Instantiated,
    Initialising,
    Stepping,
    Terminated,
    /// A call failed with `fmi2Error`: only reset or free are taken.
    Failed,
}

/// One instance of a model, the FMI calls in safe Rust.
pub struct Instance {
    pub kind: Kind,
    config: PathBuf,
    pub vars: Vars,
    pub values: Values,
    model: Box<dyn Model>,
    phase: Phase,
    experiment: Experiment,
    /// Steps taken since the start.
    k: u64,
    failure: Option<String>,
}

impl Instance {
    /// A model over the configuration folder `config`, or why not.
    pub fn new(kind: Kind, config: &Path) -> Result<Self, FmuError> {
        let (vars, model) = kind.model(config)?;
        Ok(Self {
            kind,
            config: config.to_path_buf(),
            values: Values::start(&vars),
            vars,
            model,
            phase: Phase::Instantiated,
            experiment: Experiment {
                start_s: 0.0,
                stop_s: None,
            },
            k: 0,
            failure: None,
        })
    }

    pub fn phase(&self) -> Phase {
        self.phase
    }

    /// A failed call puts the instance in [`Phase::Failed`] (FMI: after `fmi2Error` only reset
    /// or free), except a refused set, which leaves the model as it was.
    fn failed(&mut self, e: FmuError) -> FmuError {
        self.failure = Some(e.to_string());
        self.phase = Phase::Failed;
        e
    }

    fn expect(&self, call: &'static str, ok: &[Phase]) -> Result<(), FmuError> {
        match self.phase {
            Phase::Failed => Err(FmuError::Failed(self.failure.clone().unwrap_or_default())),
            p if ok.contains(&p) => Ok(()),
            state => Err(FmuError::State { call, state }),
        }
    }

    pub fn setup(&mut self, start_s: f64, stop_s: Option<f64>) -> Result<(), FmuError> {
        self.expect("fmi2SetupExperiment", &[Phase::Instantiated])?;
        self.experiment = Experiment { start_s, stop_s };
        Ok(())
    }

    pub fn enter_initialisation(&mut self) -> Result<(), FmuError> {
        self.expect("fmi2EnterInitializationMode", &[Phase::Instantiated])?;
        self.phase = Phase::Initialising;
        Ok(())
    }

    pub fn exit_initialisation(&mut self) -> Result<(), FmuError> {
        self.expect("fmi2ExitInitializationMode", &[Phase::Initialising])?;
        match self.model.start(&mut self.values, &self.experiment) {
            Ok(()) => {
                self.phase = Phase::Stepping;
                Ok(())
            }
            Err(e) => Err(self.failed(e)),
        }
    }

    /// `fmi2DoStep(t_s, h_s)`: only the 1 ms step, from where the model is; `Some`: a warning
    /// for the importer (the step was taken).
    pub fn do_step(&mut self, t_s: f64, h_s: f64) -> Result<Option<String>, FmuError> {
        self.expect("fmi2DoStep", &[Phase::Stepping])?;
        if (h_s - STEP_S).abs() > 1e-12 {
            return Err(self.failed(FmuError::StepSize { h_s }));
        }
        let expected_s = self.experiment.start_s + self.k as f64 * STEP_S;
        if (t_s - expected_s).abs() > 1e-6 {
            return Err(self.failed(FmuError::StepTime { t_s, expected_s }));
        }
        match self.model.step(&mut self.values, self.k) {
            Ok(warning) => {
                self.k += 1;
                Ok(warning)
            }
            Err(e) => Err(self.failed(e)),
        }
    }

    pub fn terminate(&mut self) -> Result<(), FmuError> {
        self.expect("fmi2Terminate", &[Phase::Stepping, Phase::Initialising])?;
        self.phase = Phase::Terminated;
        Ok(())
    }

    /// `fmi2Reset`: as just instantiated.
    pub fn reset(&mut self) -> Result<(), FmuError> {
        *self = Self::new(self.kind, &self.config.clone())?;
        Ok(())
    }

    /// The variable of type `t` with reference `vr`, settable now, or why not.
    fn settable(&self, t: usize, vr: u32) -> Result<&Var, FmuError> {
        self.expect(
            "fmi2Set*",
            &[Phase::Instantiated, Phase::Initialising, Phase::Stepping],
        )?;
        let var = self.vars.get(t, vr).ok_or(FmuError::Unknown {
            ty: vars::TYPE_NAMES[t],
            vr,
        })?;
        let before_start = self.phase != Phase::Stepping;
        let why = match (var.causality, var.variability) {
            (Causality::Output, _) => "an output is not set by the importer",
            (Causality::Parameter, Variability::Fixed) if !before_start => {
                "a fixed parameter is set before fmi2ExitInitializationMode only"
            }
            _ => return Ok(var),
        };
        Err(FmuError::NotSettable {
            name: var.name.clone(),
            why,
        })
    }

    pub fn set_real(&mut self, vr: u32, value: f64) -> Result<(), FmuError> {
        let causality = self.settable(0, vr)?.causality;
        match (causality, self.phase) {
            // A retune: the model admits it (or refuses it and nothing changes), and writes the
            // value when the task runs it (a get reads what the task runs).
            (Causality::Parameter, Phase::Stepping) => {
                let var = self
                    .vars
                    .get(0, vr)
                    .ok_or(FmuError::Unknown { ty: "Real", vr })?;
                return self.model.tune(&self.values, var, value);
            }
            (Causality::Parameter, _) => self.values.real_set[vr as usize] = true,
            _ => {}
        }
        self.values.real[vr as usize] = value;
        Ok(())
    }

    pub fn set_integer(&mut self, vr: u32, value: i32) -> Result<(), FmuError> {
        self.settable(1, vr)?;
        self.values.integer[vr as usize] = value;
        Ok(())
    }

    pub fn set_boolean(&mut self, vr: u32, value: bool) -> Result<(), FmuError> {
        self.settable(2, vr)?;
        self.values.boolean[vr as usize] = value;
        Ok(())
    }

    pub fn set_string(&mut self, vr: u32, value: &str) -> Result<(), FmuError> {
        self.settable(3, vr)?;
        self.values.string[vr as usize] = value.to_string();
        Ok(())
    }

    /// The value of type `t`'s reference `vr` (any variable, any time but after a failure).
    fn gettable(&self, t: usize, vr: u32) -> Result<usize, FmuError> {
        if self.phase == Phase::Failed {
            return Err(FmuError::Failed(self.failure.clone().unwrap_or_default()));
        }
        self.vars.get(t, vr).ok_or(FmuError::Unknown {
            ty: vars::TYPE_NAMES[t],
            vr,
        })?;
        Ok(vr as usize)
    }

    pub fn get_real(&self, vr: u32) -> Result<f64, FmuError> {
        Ok(self.values.real[self.gettable(0, vr)?])
    }

    pub fn get_integer(&self, vr: u32) -> Result<i32, FmuError> {
        Ok(self.values.integer[self.gettable(1, vr)?])
    }

    pub fn get_boolean(&self, vr: u32) -> Result<bool, FmuError> {
        Ok(self.values.boolean[self.gettable(2, vr)?])
    }

    pub fn get_string(&self, vr: u32) -> Result<&str, FmuError> {
        Ok(&self.values.string[self.gettable(3, vr)?])
    }

    /// A variable's reference by name (for tests and the packer).
    pub fn vr(&self, name: &str) -> Option<u32> {
        self.vars.named(name).map(|v| v.vr)
    }
}

/// A file a string parameter names, or the FMU's own: `""` is `default` in the configuration
/// folder; a name (`adrc`) is looked up in `kind`; a path is taken as it is.
pub(crate) fn config_file(
    config: &Path,
    kind: &'static str,
    value: &str,
    default: &str,
) -> Result<PathBuf, FmuError> {
    let dir = ahc_config::ConfigDir::new(config);
    match (value, kind) {
        ("", "") => Ok(config.join(default)),
        ("", k) => Ok(dir.resolve(k, default)?),
        (v, "") => Ok(PathBuf::from(v)),
        (v, k) => Ok(dir.resolve(k, v)?),
    }
}

/// A refusal of `name = value`.
pub(crate) fn refused(name: &str, value: &str, reason: &str) -> FmuError {
    FmuError::Refused {
        name: name.into(),
        value: value.into(),
        reason: reason.into(),
    }
}

/// The task's staleness rule and ride-through, which the controller and the winch's drive
/// share (Integer parameters, ticks).
#[derive(Debug, Clone, Copy)]
pub(crate) struct TaskParams {
    stale_ticks: u32,
    ride_through_ticks: u32,
}

impl TaskParams {
    fn describe(v: &mut Vars) -> Self {
        let stale = ahc_task::DEFAULT_STALE_TICKS as i32;
        let ride = ahc_task::DEFAULT_RIDE_THROUGH_TICKS as i32;
        Self {
            stale_ticks: v.parameter("stale_ticks", Value::Integer(stale),
                "a sample this many ticks old is not fresh"),
            ride_through_ticks: v.parameter("ride_through_ticks", Value::Integer(ride),
                "ticks a missing input (or command) is bridged before the safe state (or the brake)"),
        }
    }

    /// The task's configuration for `plant` with these parameters' values in `v`.
    fn config(
        &self,
        plant: &ahc_plant::Plant,
        v: &Values,
    ) -> Result<ahc_task::TaskConfig, FmuError> {
        let stale = v.integer[self.stale_ticks as usize];
        let ride = v.integer[self.ride_through_ticks as usize];
        if !(1..=1000).contains(&stale) {
            return Err(refused(
                "stale_ticks",
                &stale.to_string(),
                "must be in [1, 1000]",
            ));
        }
        if !(stale..=1000).contains(&ride) {
            let why = "must be in [stale_ticks, 1000]";
            return Err(refused("ride_through_ticks", &ride.to_string(), why));
        }
        Ok(ahc_task::TaskConfig::for_plant(plant, stale as u64).with_ride_through(ride as u64))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn config() -> PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../config")
    }

    fn started(kind: Kind) -> Instance {
        started_for(kind, 1.0)
    }

    fn started_for(kind: Kind, stop_s: f64) -> Instance {
        let mut i = Instance::new(kind, &config()).expect("instance");
        i.setup(0.0, Some(stop_s)).expect("setup");
        i.enter_initialisation().expect("init");
        i.exit_initialisation().expect("started");
        i
    }

    #[test]
    fn each_model_has_its_own_guid_and_the_same_one_each_time() {
        let g: Vec<String> = Kind::ALL
            .iter()
            .map(|k| k.guid(&k.vars(&config()).expect("vars")))
            .collect();
        assert!(g[0] != g[1] && g[1] != g[2] && g[0] != g[2], "{g:?}");
        let again = Kind::Winch.guid(&Kind::Winch.vars(&config()).expect("vars"));
        assert_eq!(again, g[1]);
    }

    #[test]
    fn the_state_machine_takes_its_calls_in_order_only() {
        let mut i = Instance::new(Kind::Winch, &config()).expect("instance");
        assert!(matches!(
            i.do_step(0.0, STEP_S),
            Err(FmuError::State { .. })
        ));
        let mut i = started(Kind::Winch);
        assert!(matches!(i.setup(0.0, None), Err(FmuError::State { .. })));
        i.do_step(0.0, STEP_S).expect("a 1 ms step");
        // A step from the wrong time, or of another size, fails the instance until a reset.
        assert!(matches!(
            i.do_step(0.0, STEP_S),
            Err(FmuError::StepTime { .. })
        ));
        assert!(matches!(i.get_real(0), Err(FmuError::Failed(_))));
        i.reset().expect("reset");
        assert_eq!(i.phase(), Phase::Instantiated);
        let mut i = started(Kind::Winch);
        assert!(matches!(
            i.do_step(0.0, 0.002),
            Err(FmuError::StepSize { .. })
        ));
    }

    #[test]
    fn outputs_fixed_parameters_and_unknown_references_are_not_set() {
        let mut i = started(Kind::Winch);
        let out = i.vr("payout_m").expect("payout_m");
        assert!(matches!(
            i.set_real(out, 1.0),
            Err(FmuError::NotSettable { .. })
        ));
        let plant = i.vr("plant").expect("plant");
        assert!(matches!(
            i.set_string(plant, "x.toml"),
            Err(FmuError::NotSettable { .. })
        ));
        assert!(matches!(
            i.set_real(9999, 1.0),
            Err(FmuError::Unknown { .. })
        ));
        let valve = i.vr("valve_a").expect("valve_a");
        i.set_real(valve, 1e-3).expect("an input is set any time");
    }

    #[test]
    fn a_parameter_of_the_other_kind_or_outside_its_domain_fails_the_start() {
        for (name, value, why) in [
            ("pid.inner.kp", 1.0, "is of kind adrc"),
            ("adrc.middle.c", -2.0, "must be > 0"),
            ("adrc.inner.limit", 1.0, "exceeds"),
        ] {
            let mut i = Instance::new(Kind::Controller, &config()).expect("instance");
            i.set_real(i.vr(name).expect(name), value).expect("stored");
            i.enter_initialisation().expect("init");
            let e = i.exit_initialisation().expect_err(name).to_string();
            assert!(e.contains(why), "{name}: {e}");
        }
    }

    #[test]
    fn the_heave_ends_at_the_stop_time() {
        // (The sine's scoring starts at 10 s: a shorter experiment is refused at the start.)
        let mut i = started_for(Kind::Heave, 11.0);
        for k in 0..11_000 {
            i.do_step(k as f64 * STEP_S, STEP_S)
                .expect("inside the experiment");
        }
        assert!(i.do_step(11.0, STEP_S).is_err());
    }
}
