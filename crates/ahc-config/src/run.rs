//! A run file (`ahc run`'s), validated into [`RunConfig`]: the scenario, the plant, the controller
//! bank and its schedule, the group's settings (supervision, real-time, phases, prefix) and the
//! heave sources. Each part is checked by a function of its own, errors naming file and key.

use crate::*;
use ahc_control::StabilityPolicy;
use ahc_heave::HeaveConfig;
use ahc_plant::Plant;
use ahc_rt::RtConfig;
use std::path::{Path, PathBuf};

/// A validated run configuration, and everything it names, loaded and checked.
#[derive(Debug, Clone)]
pub struct RunConfig {
    pub file: PathBuf,
    pub dir: ConfigDir,
    pub scenario: Scenario,
    /// The active controller at the start (also `bank[0]`).
    pub controller: NamedController,
    /// Every controller rt-controller holds, built and validated; the active one first.
    pub bank: Vec<NamedController>,
    /// Controllers named in `controllers` that were refused, with the reason.
    pub bank_refused: Vec<(String, String)>,
    /// Scripted changes, in time order, prepared (built and validated) at load.
    pub schedule: Vec<ScheduledChange>,
    /// The operator's scripted requests by tick, the scenario's and the run file's, each
    /// admitted against the plant's limits (`ahc_task::operate`).
    pub operations: Vec<(u64, ahc_task::operate::OpCommand)>,
    /// Faults to play (`[[fault]]`): by `ahc sim` and the group in lockstep.
    pub faults: Vec<ahc_task::fault::Fault>,
    pub plant: Plant,
    pub mode: Mode,
    /// Empty: the launcher picks `ahc-<pid>`.
    pub prefix: String,
    pub out: PathBuf,
    pub stale_ticks: u32,
    /// Ticks a process bridges missing samples before its safe state (`ride_through_s`).
    pub ride_through_ticks: u64,
    pub connect_timeout_s: f64,
    /// s; see `raw::RunFile::heartbeat_timeout_s`.
    pub heartbeat_timeout_s: f64,
    pub controller_rt: RtConfig,
    /// Real-time settings of mru-feeder and plant-process.
    pub peers_rt: RtConfig,
    /// Phases within the tick, µs, by [`Phase`] (feeder, controller, plant).
    pub phases_us: [u32; 3],
    /// `Some`: heave from a motion reference unit (`[mru]`), not the scenario's generator.
    pub mru: Option<MruConfig>,
    /// The ship's true heave, which moves the simulated load and against which the run is scored:
    /// the scenario's heave, or the spline through a replayed record; `None` for a live unit (or
    /// a record shorter than the run): then the group knows only what the unit measured.
    pub truth: Option<HeaveConfig>,
    /// What the launcher does when a process dies or hangs, by process name (absent: stop the
    /// group).
    pub supervision: std::collections::BTreeMap<ProcessName, Supervision>,
    /// How plant-process and `ahc sim` integrate the plant (`[sim] integrator`).
    pub integrator: ahc_plant::Integrator,
    /// `Some`: the launcher also starts the remote bridge (`[remote] enabled = true`).
    pub remote: Option<RemoteConfig>,
}

/// The launcher's policy for one process.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Supervision {
    /// Stop the whole group (the survivors are in their safe state by then).
    StopGroup,
    /// Start it again, at most `max_restarts` times over the run, after `backoff_s` (doubled for
    /// each further restart); the survivors hold their safe state meanwhile.
    Restart { max_restarts: u32, backoff_s: f64 },
}

impl RunConfig {
    /// Process `p`'s phase within the tick, ns: the `phases_us` entry of its slot
    /// ([`ProcessName::decl`]); `None` for a process off the tick (the monitor).
    pub fn phase_ns(&self, p: ProcessName) -> Option<u64> {
        let slot = p.decl().phase?;
        Some(u64::from(self.phases_us[slot.index()]) * 1000)
    }

    /// Process `p`'s real-time settings, by its declared class: `[controller_rt]` or
    /// `[peers_rt]`; `None` for a process that runs at normal priority off the loops' cores.
    pub fn rt_of(&self, p: ProcessName) -> Option<&RtConfig> {
        match p.decl().rt {
            RtClass::Controller => Some(&self.controller_rt),
            RtClass::Peer => Some(&self.peers_rt),
            RtClass::None => None,
        }
    }

    /// The CPUs the group's real-time loops are pinned to, each once, in process order.
    pub fn pinned_cores(&self) -> Vec<usize> {
        let mut cores: Vec<usize> = Vec::new();
        for c in ProcessName::ALL
            .into_iter()
            .filter_map(|p| self.rt_of(p)?.core)
        {
            if !cores.contains(&c) {
                cores.push(c);
            }
        }
        cores
    }

    /// The controllers of the bank, the active one first (what the controller task holds).
    pub fn task_bank(&self) -> Vec<ahc_control::Controller> {
        self.bank.iter().map(|c| c.controller.clone()).collect()
    }

    /// The `[[schedule]]` as the controller task runs it.
    pub fn task_schedule(&self) -> Vec<ahc_task::Scheduled> {
        self.schedule
            .iter()
            .map(|s| ahc_task::Scheduled {
                tick: s.tick,
                target: s.target,
                replacement: s.replacement.clone(),
            })
            .collect()
    }

    /// The controller task's settings for this run's plant.
    pub fn task_config(&self) -> ahc_task::TaskConfig {
        ahc_task::TaskConfig::for_plant(&self.plant, u64::from(self.stale_ticks))
            .with_ride_through(self.ride_through_ticks)
    }

    /// The policy for process `name`.
    pub fn supervision_of(&self, name: ProcessName) -> Supervision {
        self.supervision
            .get(&name)
            .copied()
            .unwrap_or(Supervision::StopGroup)
    }

    /// A live MRU source (UDP, stdin) and restarts run on the wall clock only.
    pub fn check_mode(&self, mode: Mode) -> Result<(), ConfigError> {
        if mode == Mode::Lockstep
            && let Some((name, _)) = self
                .supervision
                .iter()
                .find(|(_, s)| matches!(s, Supervision::Restart { .. }))
        {
            return Err(invalid(
                &self.file,
                format!("supervision.{name}.policy"),
                "restart needs mode = \"realtime\" (in lockstep every tick waits for every process)",
            ));
        }
        match &self.mru {
            Some(m) if mode == Mode::Lockstep && !matches!(m.source, MruSource::File { .. }) => {
                Err(invalid(
                    &self.file,
                    "mru.source",
                    "a live source (udp, stdin) needs mode = \"realtime\"",
                ))
            }
            _ => Ok(()),
        }
    }
}

impl RunConfig {
    /// What the group needs of the run to start it in `mode` ([`Self::check_mode`]), and no
    /// `[[fault]]` in realtime: the processes play faults in lockstep only (tick for tick as
    /// `ahc sim`); running a realtime group without the faults asked for would pass off a clean
    /// run as a faulty one.
    pub fn check_for_group(&self, mode: Mode) -> Result<(), ConfigError> {
        self.check_mode(mode)?;
        if self.faults.is_empty() || mode == Mode::Lockstep {
            return Ok(());
        }
        Err(invalid(
            &self.file,
            "fault",
            "faults are played in lockstep and by `ahc sim RUN.toml`, not in realtime (where the host deals its own)",
        ))
    }
}

/// `[controller_rt]`, `[peers_rt]`: a priority the kernel accepts, a CPU this machine has, and a
/// CPU to keep awake (`poll_idle` spins on the pinned one).
impl TryFrom<&raw::ControllerRt> for RtConfig {
    type Error = FieldError;
    fn try_from(rt: &raw::ControllerRt) -> Result<Self, FieldError> {
        if let Some(p) = rt.fifo_priority
            && !(1..=99).contains(&p)
        {
            return Err(FieldError::new(
                "fifo_priority",
                format!("must be in 1..=99 (got {p})"),
            ));
        }
        if let Some(c) = rt.core {
            let n = ahc_rt::cpus_online();
            if c >= n {
                return Err(FieldError::new(
                    "core",
                    format!("this machine has CPUs 0..{} (got {c})", n - 1),
                ));
            }
        }
        if rt.poll_idle && rt.core.is_none() {
            return Err(FieldError::new(
                "poll_idle",
                "needs `core`: it keeps the loop's own CPU awake",
            ));
        }
        Ok(RtConfig {
            core: rt.core,
            fifo_priority: rt.fifo_priority,
            lock_memory: rt.lock_memory,
            dma_latency: rt.dma_latency,
            timer_slack_ns: rt.timer_slack_ns,
            poll_idle: rt.poll_idle,
        })
    }
}

fn rt_settings(file: &Path, table: &str, rt: &raw::ControllerRt) -> Result<RtConfig, ConfigError> {
    RtConfig::try_from(rt).map_err(|e| e.under(table).in_file(file))
}

/// A scripted controller change, ready to apply.
#[derive(Debug, Clone)]
pub struct ScheduledChange {
    pub tick: u64,
    /// Index in the bank of the controller switched to or retuned.
    pub target: usize,
    /// `Some`: the retuned controller that replaces `bank[target]`; `None`: a switch.
    pub replacement: Option<ahc_control::Controller>,
    /// What it is, for people: `switch pid-overshoot`, `set adrc.outer.h1 = 0.1`.
    pub text: String,
}

/// The bank as named: not empty, holding the active controller, no name twice (a name is a file
/// stem: `adrc` and `controllers/adrc.toml` are the same controller).
fn check_bank_names(file: &Path, active: &str, bank: &[String]) -> Result<(), ConfigError> {
    let stem = |n: &str| {
        Path::new(n)
            .file_stem()
            .and_then(|s| s.to_str())
            .unwrap_or(n)
            .to_string()
    };
    if bank.is_empty() {
        return Err(invalid(
            file,
            "controllers",
            format!(
                "the bank is empty: list at least the active controller ('{}')",
                stem(active)
            ),
        ));
    }
    let stems: Vec<String> = bank.iter().map(|n| stem(n)).collect();
    if let Some((i, dup)) = stems
        .iter()
        .enumerate()
        .find(|(i, n)| stems[..*i].contains(n))
    {
        return Err(invalid(
            file,
            format!("controllers[{i}]"),
            format!("'{dup}' is in the bank twice"),
        ));
    }
    if !stems.contains(&stem(active)) {
        return Err(invalid(
            file,
            "controllers",
            format!(
                "the active controller '{}' is not in the bank",
                stem(active)
            ),
        ));
    }
    Ok(())
}

/// Loads a run file and everything it names (scenario, controller, plant, recordings), validating
/// all of it: a process calls this before it touches shared memory.
pub fn load_run(file: &Path, tick_s: f64) -> Result<RunConfig, ConfigError> {
    let r = parse_run_file(file)?;
    let dir = ConfigDir::new(file.parent().unwrap_or(Path::new(".")));
    check_config_path(file, "scenario", &r.scenario)?;
    check_config_path(file, "controller", &r.controller)?;
    check_config_path(file, "plant", &r.plant)?;
    for (i, c) in r.controllers.iter().enumerate() {
        check_config_path(file, &format!("controllers[{i}]"), c)?;
    }
    let mut scenario = run_scenario(file, &r, &dir, tick_s)?;
    if let Some(m) = &r.mru_model {
        let (model, receiver) = mru::load_mru_model(file, m, tick_s)?;
        scenario.measurement = Some(ahc_mru::chain::Measurement { model, receiver });
    }
    let plant = crate::load_plant_over(&dir.root.join(&r.plant), scenario.plant.as_ref())?;
    // Nothing a controller says may exceed the plant's limits (the task cuts to them as well), and
    // every controller, retune included, must settle on the plant (the closed-loop check).
    let admission = ahc_task::check::Admission::for_plant(&plant);
    let (controller, bank, bank_refused) = run_bank(file, &r, &dir, &admission, tick_s)?;
    let schedule = run_schedule(file, &r, &bank, &admission, scenario.duration_s, tick_s)?;
    let operations = run_operations(file, &r, &scenario, &plant, tick_s)?;
    let faults = r
        .fault
        .iter()
        .enumerate()
        .map(|(i, e)| {
            run_fault(e, scenario.duration_s, tick_s)
                .map_err(|e| e.under(&format!("fault[{i}]")).in_file(file))
        })
        .collect::<Result<Vec<_>, _>>()?;
    check_run_settings(file, &r, tick_s)?;
    let supervision = run_supervision(file, &r)?;
    let mru = r
        .mru
        .as_ref()
        .map(|m| mru::load_mru(file, m, tick_s))
        .transpose()?;
    check_sources(file, &mru, &scenario, &supervision)?;
    let truth = match &mru {
        None => Some(scenario.heave.clone()),
        Some(m) => mru::record_truth(file, m, tick_s, scenario.duration_s)?,
    };
    let ph = &r.phases_us;
    let run = RunConfig {
        file: file.to_path_buf(),
        dir,
        scenario,
        controller,
        bank,
        bank_refused,
        schedule,
        operations,
        faults,
        plant,
        mode: r.mode,
        phases_us: [ph.feeder, ph.controller, ph.plant],
        prefix: r.prefix,
        out: PathBuf::from(r.out),
        stale_ticks: r.stale_ticks,
        ride_through_ticks: (r.ride_through_s / tick_s).round() as u64,
        connect_timeout_s: r.connect_timeout_s,
        heartbeat_timeout_s: r.heartbeat_timeout_s,
        controller_rt: rt_settings(file, "controller_rt", &r.controller_rt)?,
        peers_rt: rt_settings(file, "peers_rt", &r.peers_rt)?,
        mru,
        truth,
        supervision,
        integrator: integrator(r.sim.as_ref()),
        remote: crate::remote::load_remote(file, &r.remote)?,
    };
    run.check_mode(run.mode)?;
    Ok(run)
}

/// `[sim] integrator`: the reference (RK4, 10 substeps) or the exact step (its fallback at 40).
fn integrator(sim: Option<&raw::Sim>) -> ahc_plant::Integrator {
    match sim.map(|s| s.integrator) {
        Some(raw::IntegratorName::Exact) => ahc_plant::Integrator::EXACT,
        Some(raw::IntegratorName::Rk4) | None => ahc_plant::Integrator::default(),
    }
}

/// The run file with its `base` files laid under it, as raw values. The merged table has no
/// source positions left, so a value of the wrong type or range is reported at its key path
/// (`controller_rt.fifo_priority: invalid value: integer `1000`, expected u8`).
fn parse_run_file(file: &Path) -> Result<raw::RunFile, ConfigError> {
    let merged = toml::Value::Table(run_table(file, 0)?);
    serde_path_to_error::deserialize(merged).map_err(|e| {
        let key = e.path().to_string();
        let reason = e.into_inner().to_string().trim_end().replace('\n', " ");
        // (toml's own message ends with the key too: named once, first.)
        let reason = match reason.strip_suffix(&format!(" in `{key}`")) {
            Some(r) => r.to_string(),
            None => reason,
        };
        if key == "." {
            ConfigError::Parse {
                file: file.to_path_buf(),
                message: reason,
            }
        } else {
            invalid(file, &key, &reason)
        }
    })
}

/// Names resolve in the folders beside the run file; paths are relative to the run file.
fn beside(dir: &ConfigDir, p: PathBuf) -> PathBuf {
    if p.is_relative() && !p.starts_with(&dir.root) {
        dir.root.join(p)
    } else {
        p
    }
}

/// The scenario the run file names, with its `duration_s` (not a bump test).
fn run_scenario(
    file: &Path,
    r: &raw::RunFile,
    dir: &ConfigDir,
    tick_s: f64,
) -> Result<Scenario, ConfigError> {
    let exists = |key: &str, p: PathBuf| {
        if p.is_file() {
            Ok(p)
        } else {
            Err(invalid(file, key, format!("{}: no such file", p.display())))
        }
    };
    let scenario_file = exists(
        "scenario",
        beside(dir, dir.resolve("scenarios", &r.scenario)?),
    )?;
    exists("plant", dir.root.join(&r.plant))?;
    // The scenario for the run's duration: its heave is checked over that span (a record that
    // covers the run but not the scenario's nominal length is fine).
    let scenario = match r.duration_s {
        None => load_scenario(&scenario_file, tick_s)?,
        Some(d) => {
            // The raw file first, for its evaluation start (its heave is checked below, over d).
            let eval_start_s = parse_file::<raw::Scenario>(&scenario_file)?.eval_start_s;
            if !(d.is_finite() && d > eval_start_s && d <= MAX_DURATION_S) {
                return Err(invalid(
                    file,
                    "duration_s",
                    format!(
                        "must be a number of seconds after the scenario's evaluation start ({eval_start_s} s) and at most {MAX_DURATION_S} s (30 days)"
                    ),
                ));
            }
            load_scenario_for(&scenario_file, tick_s, Some(d))
                .map_err(|e| invalid(file, "duration_s", e.to_string()))?
        }
    };
    if scenario.bump.is_some() {
        return Err(invalid(
            file,
            "scenario",
            "an open-loop bump scenario has no controller to run; use `ahc sim`",
        ));
    }
    Ok(scenario)
}

/// The active controller, the bank (the active one first), and the controllers refused from it
/// with the reason.
type Bank = (NamedController, Vec<NamedController>, Vec<(String, String)>);

/// The active controller (checked: period, admission), and the bank: the active one first, then the
/// others named; a refused one is reported, not fatal, unless the schedule needs it.
fn run_bank(
    file: &Path,
    r: &raw::RunFile,
    dir: &ConfigDir,
    admission: &ahc_task::check::Admission,
    tick_s: f64,
) -> Result<Bank, ConfigError> {
    let controller = load_controller(
        &beside(dir, dir.resolve("controllers", &r.controller)?),
        StabilityPolicy::Refuse,
    )?;
    // The period first: the closed-loop check runs the law at 1 ms, and a law written for
    // another period fails it for that reason.
    if (controller.controller.period_s() - tick_s).abs() > 1e-12 {
        return Err(invalid(
            file,
            "controller",
            format!(
                "its period h = {} s differs from the 1 ms tick",
                controller.controller.period_s()
            ),
        ));
    }
    admission
        .admit(&controller.controller)
        .map_err(|e| invalid(file, "controller", format!("{}: {e}", controller.name)))?;
    check_bank_names(file, &r.controller, &r.controllers)?;
    // The bank: the active controller, then the others named; a refused one is reported, not fatal,
    // unless the schedule needs it.
    let mut bank = vec![controller.clone()];
    let mut bank_refused = Vec::new();
    for name in &r.controllers {
        let stem = Path::new(name)
            .file_stem()
            .and_then(|s| s.to_str())
            .unwrap_or(name);
        if bank.iter().any(|c| c.name == stem) {
            continue;
        }
        match dir
            .resolve("controllers", name)
            .map(|p| beside(dir, p))
            .and_then(|f| load_controller(&f, StabilityPolicy::Refuse))
        {
            Ok(c) if (c.controller.period_s() - tick_s).abs() > 1e-12 => bank_refused.push((
                c.name,
                format!(
                    "period {} s differs from the 1 ms tick",
                    c.controller.period_s()
                ),
            )),
            Ok(c) => match admission.admit(&c.controller) {
                Ok(_) => bank.push(c),
                Err(e) => bank_refused.push((c.name, e.to_string())),
            },
            Err(e) => bank_refused.push((stem.to_string(), e.to_string())),
        }
    }
    Ok((controller, bank, bank_refused))
}

/// The `[[schedule]]`, each change prepared (a retune built and admitted).
fn run_schedule(
    file: &Path,
    r: &raw::RunFile,
    bank: &[NamedController],
    admission: &ahc_task::check::Admission,
    duration_s: f64,
    tick_s: f64,
) -> Result<Vec<ScheduledChange>, ConfigError> {
    let mut schedule: Vec<ScheduledChange> = Vec::new();
    let mut current: Vec<ahc_control::Controller> =
        bank.iter().map(|c| c.controller.clone()).collect();
    for (i, e) in r.schedule.iter().enumerate() {
        let in_file = |e: FieldError| e.under(&format!("schedule[{i}]")).in_file(file);
        if crate::operate::op_command(e).map_err(in_file)?.is_some() {
            continue;
        }
        if !(e.at_s.is_finite() && e.at_s >= 0.0 && e.at_s < duration_s) {
            return Err(in_file(FieldError::new(
                "at_s",
                format!(
                    "must be within the run (0 .. {duration_s} s), got {}",
                    e.at_s
                ),
            )));
        }
        let tick = (e.at_s / tick_s).round() as u64;
        if schedule.last().is_some_and(|s| s.tick >= tick) {
            return Err(in_file(FieldError::new(
                "at_s",
                "entries must be in increasing time order",
            )));
        }
        let ch = scheduled_change(e, tick, bank, &mut current, admission).map_err(in_file)?;
        schedule.push(ch);
    }
    Ok(schedule)
}

/// The operator's requests of the scenario and of the run file, by tick, admitted on `plant`.
fn run_operations(
    file: &Path,
    r: &raw::RunFile,
    scenario: &Scenario,
    plant: &ahc_plant::Plant,
    tick_s: f64,
) -> Result<Vec<(u64, ahc_task::operate::OpCommand)>, ConfigError> {
    let mut ops = crate::operate::admitted(&scenario.file, &scenario.operations, plant, tick_s)?;
    let own = crate::operate::operations(&r.schedule, scenario.duration_s)
        .map_err(|e| e.in_file(file))?;
    ops.extend(crate::operate::admitted(file, &own, plant, tick_s)?);
    ops.sort_by_key(|(k, _)| *k);
    Ok(ops)
}

/// One `[[fault]]`, in ticks: inside the run, lasting a whole number of ticks (at least one),
/// repeating at a period longer than itself.
fn run_fault(
    e: &raw::FaultEntry,
    duration_s: f64,
    tick_s: f64,
) -> Result<ahc_task::fault::Fault, FieldError> {
    let kind = ahc_task::fault::FaultKind::from_name(&e.kind).ok_or_else(|| {
        let names: Vec<_> = ahc_task::fault::FaultKind::NAMED.map(|(n, _)| n).into();
        FieldError::new(
            "kind",
            format!("unknown fault {:?}: one of {}", e.kind, names.join(", ")),
        )
    })?;
    let within = |key: &str, v: f64| {
        if v.is_finite() && (0.0..duration_s).contains(&v) {
            Ok((v / tick_s).round() as u64)
        } else {
            Err(FieldError::new(
                key,
                format!("must be within the run (0 .. {duration_s} s), got {v}"),
            ))
        }
    };
    // (Not at 0: the group's first tick runs every process, so that a stall has a command to
    // hold.)
    let from = within("at_s", e.at_s)?;
    if from == 0 {
        return Err(FieldError::new("at_s", "must be after the first tick"));
    }
    let ticks = (crate::field::positive("for_s", e.for_s)? / tick_s).round() as u64;
    if ticks == 0 || (ticks as f64 * tick_s - e.for_s).abs() > 1e-9 {
        return Err(FieldError::new(
            "for_s",
            format!(
                "must be a whole number of {tick_s} s ticks, got {}",
                e.for_s
            ),
        ));
    }
    let every = match e.every_s {
        None => 0,
        Some(v) => match (crate::field::positive("every_s", v)? / tick_s).round() as u64 {
            n if n > ticks => n,
            _ => {
                return Err(FieldError::new(
                    "every_s",
                    format!("must be longer than for_s ({} s), got {v}", e.for_s),
                ));
            }
        },
    };
    let until = e.until_s.map(|u| within("until_s", u)).transpose()?;
    Ok(ahc_task::fault::Fault {
        kind,
        from,
        ticks,
        every,
        until: until.unwrap_or(u64::MAX),
    })
}

/// One entry of `[[schedule]]`: a switch to a controller of the bank, or a retune of one
/// (built from its state after the entries before, and admitted).
fn scheduled_change(
    e: &raw::ScheduleEntry,
    tick: u64,
    bank: &[NamedController],
    current: &mut [ahc_control::Controller],
    admission: &ahc_task::check::Admission,
) -> Result<ScheduledChange, FieldError> {
    let find = |key: &str, name: &str| {
        bank.iter().position(|c| c.name == name).ok_or_else(|| {
            let known: Vec<&str> = bank.iter().map(|c| c.name.as_str()).collect();
            FieldError::new(
                key,
                format!(
                    "'{name}' is not in the controller bank ({})",
                    known.join(", ")
                ),
            )
        })
    };
    match (&e.switch, &e.set, e.value) {
        (Some(name), None, None) => Ok(ScheduledChange {
            tick,
            target: find("switch", name)?,
            replacement: None,
            text: format!("switch {name}"),
        }),
        (None, Some(path), Some(value)) => {
            let (name, param) = path
                .split_once('.')
                .ok_or_else(|| FieldError::new("set", "expected NAME.loop.param"))?;
            let target = find("set", name)?;
            let refused = |e: String| FieldError::new("set", e);
            let new = current[target]
                .with_param(param, value)
                .map_err(|e| refused(e.to_string()))?;
            admission.admit(&new).map_err(|e| refused(e.to_string()))?;
            current[target] = new.clone();
            Ok(ScheduledChange {
                tick,
                target,
                replacement: Some(new),
                text: format!("set {path} = {value}"),
            })
        }
        _ => Err(FieldError::new(
            "switch",
            "give either switch = NAME, or set = NAME.loop.param with value",
        )),
    }
}

/// Staleness, timeouts, the run folder, phases and prefix.
fn check_run_settings(file: &Path, r: &raw::RunFile, tick_s: f64) -> Result<(), ConfigError> {
    check_timeouts(r, tick_s)
        .and_then(|()| check_layout(r))
        .map_err(|e| e.in_file(file))
}

/// The peers' staleness and ride-through, and the launcher's timeouts beyond them.
fn check_timeouts(r: &raw::RunFile, tick_s: f64) -> Result<(), FieldError> {
    if r.stale_ticks == 0 {
        return Err(FieldError::new("stale_ticks", "must be at least 1"));
    }
    if !(r.connect_timeout_s.is_finite()
        && r.connect_timeout_s > 0.0
        && r.connect_timeout_s <= MAX_CONNECT_TIMEOUT_S)
    {
        return Err(FieldError::new(
            "connect_timeout_s",
            format!("must be a finite number > 0 and at most {MAX_CONNECT_TIMEOUT_S} s"),
        ));
    }
    if !(r.ride_through_s.is_finite() && (0.0..=0.5).contains(&r.ride_through_s)) {
        return Err(FieldError::new(
            "ride_through_s",
            format!(
                "must be a number of seconds in [0, 0.5] (got {})",
                r.ride_through_s
            ),
        ));
    }
    let stale_s = (f64::from(r.stale_ticks) * tick_s).max(r.ride_through_s);
    if !(r.heartbeat_timeout_s.is_finite()
        && r.heartbeat_timeout_s > stale_s
        && r.heartbeat_timeout_s <= 60.0)
    {
        return Err(FieldError::new(
            "heartbeat_timeout_s",
            format!(
                "must be longer than stale_ticks and ride_through_s ({stale_s} s: the peers' own detection comes first) and at most 60 s (got {})",
                r.heartbeat_timeout_s
            ),
        ));
    }
    Ok(())
}

/// The run folder, the phases within the tick, the prefix.
fn check_layout(r: &raw::RunFile) -> Result<(), FieldError> {
    if r.out.trim().is_empty() {
        return Err(FieldError::new("out", "is empty: name the run folder"));
    }
    let ph = &r.phases_us;
    if !(ph.feeder < ph.controller && ph.controller < ph.plant && ph.plant < 1000) {
        return Err(FieldError::new(
            "phases_us",
            "must be ordered feeder < controller < plant < 1000 µs",
        ));
    }
    if !r.prefix.is_empty() && !prefix_chars_valid(&r.prefix) {
        return Err(FieldError::new(
            "prefix",
            "letters, digits, '-' and '_' only",
        ));
    }
    if r.prefix.len() > MAX_PREFIX_LEN {
        return Err(FieldError::new(
            "prefix",
            format!("{} characters; at most {MAX_PREFIX_LEN}", r.prefix.len()),
        ));
    }
    Ok(())
}

/// A group's prefix is made of letters, digits, '-' and '_' (it names services and a lock file).
pub fn prefix_chars_valid(prefix: &str) -> bool {
    prefix
        .chars()
        .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_')
}

/// `[supervision]`: a policy per process of the group.
fn run_supervision(
    file: &Path,
    r: &raw::RunFile,
) -> Result<std::collections::BTreeMap<ProcessName, Supervision>, ConfigError> {
    let mut supervision = std::collections::BTreeMap::new();
    for (name, sv) in &r.supervision {
        let in_file = |e: FieldError| e.under(&format!("supervision.{name}")).in_file(file);
        let process: ProcessName = name.parse().map_err(|_: UnknownProcess| {
            invalid(
                file,
                format!("supervision.{name}"),
                format!("not a process of the group ({})", ProcessName::list()),
            )
        })?;
        let policy = Supervision::try_from(sv).map_err(in_file)?;
        if !process.decl().restartable && policy != Supervision::StopGroup {
            return Err(in_file(FieldError::new(
                "policy",
                "the monitor holds the run's record and cannot be restarted; use stop-group",
            )));
        }
        supervision.insert(process, policy);
    }
    Ok(supervision)
}

/// One process's `[supervision.NAME]`.
impl TryFrom<&raw::Supervise> for Supervision {
    type Error = FieldError;
    fn try_from(sv: &raw::Supervise) -> Result<Self, FieldError> {
        match sv.policy {
            raw::SupervisePolicy::StopGroup => {
                if sv.max_restarts.is_some() || sv.backoff_s.is_some() {
                    return Err(FieldError::new(
                        "policy",
                        "max_restarts and backoff_s apply to policy = \"restart\" only",
                    ));
                }
                Ok(Supervision::StopGroup)
            }
            raw::SupervisePolicy::Restart => {
                let max_restarts = sv.max_restarts.unwrap_or(3);
                if !(1..=100).contains(&max_restarts) {
                    return Err(FieldError::new("max_restarts", "must be in 1..=100"));
                }
                let backoff_s = sv.backoff_s.unwrap_or(0.2);
                if !(backoff_s.is_finite() && backoff_s > 0.0 && backoff_s <= 60.0) {
                    return Err(FieldError::new(
                        "backoff_s",
                        format!("must be a number of seconds in (0, 60] (got {backoff_s})"),
                    ));
                }
                Ok(Supervision::Restart {
                    max_restarts,
                    backoff_s,
                })
            }
        }
    }
}

/// The heave sources agree with each other and with the supervision.
fn check_sources(
    file: &Path,
    mru: &Option<MruConfig>,
    scenario: &Scenario,
    supervision: &std::collections::BTreeMap<ProcessName, Supervision>,
) -> Result<(), ConfigError> {
    if matches!(mru.as_ref().map(|m| &m.source), Some(MruSource::Stdin))
        && matches!(
            supervision.get(&ProcessName::MruFeeder),
            Some(Supervision::Restart { .. })
        )
    {
        return Err(invalid(
            file,
            "supervision.mru-feeder.policy",
            "a feeder reading the launcher's stdin cannot be restarted (its pipe goes with it)",
        ));
    }
    if let (Some(_), Some(_)) = (mru, &scenario.measurement) {
        return Err(invalid(
            file,
            "mru",
            format!(
                "the scenario '{}' models its unit ([mru_model]); [mru] names a real one: use one of the two",
                scenario.name
            ),
        ));
    }
    Ok(())
}
