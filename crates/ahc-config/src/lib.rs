//! Configuration files → validated types. Two stages, as in ripgrep: [`raw`] mirrors the TOML
//! (unknown keys refused), then `load_*` validates into the types of `ahc-plant`, `ahc-control` and
//! `ahc-sim`. Every error names the file, the key and the reason.
//!
//! Layout of a configuration folder (the repository's `config/`):
//! `plant.toml`, `controllers/<name>.toml`, `scenarios/<name>.toml`, `data/` (recordings).

mod defaults;
mod mru;
pub mod raw;

pub use defaults::{DefaultFile, default_plant, default_run, default_toml};
pub use mru::{MruConfig, MruSource};

use ahc_control::{
    AdrcConfig, Cascade, Compensation, ControlError, Controller, PidConfig, Shaping,
    StabilityPolicy, bandwidth_gains,
};
use ahc_heave::{HeaveConfig, HeaveSpec, JonswapSpec, Recording, RecordingFormat, Scale};
use ahc_plant::{Plant, PlantParams, ValveModel};
use std::path::{Path, PathBuf};

/// Why a configuration was refused.
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    #[error("{file}: cannot read: {err}")]
    Read { file: PathBuf, err: std::io::Error },
    #[error("{file}: {message}")]
    Parse { file: PathBuf, message: String },
    #[error("{file}: {key}: {reason}")]
    Invalid {
        file: PathBuf,
        key: String,
        reason: String,
    },
    #[error("no {kind} named '{name}' in {dir} (available: {available})")]
    UnknownName {
        kind: &'static str,
        name: String,
        dir: PathBuf,
        available: String,
    },
}

/// The longest run, s (30 days): a soak is hours; `1e308` is a typing error.
pub const MAX_DURATION_S: f64 = 30.0 * 86_400.0;
/// The longest the processes may take to find each other, s.
pub const MAX_CONNECT_TIMEOUT_S: f64 = 600.0;
/// The longest `prefix`: the service names under it (`<prefix>/telemetry`, the control service,
/// the launcher's node names) must stay within iceoryx2's limits.
pub const MAX_PREFIX_LEN: usize = 64;

/// A file a run file names (`key = value`): a name (looked up in the configuration folder's
/// `scenarios/` or `controllers/`) or a path to a `.toml` file, so that a run file can never make
/// a process read (and quote in its error) a file that is not configuration (`/etc/passwd`).
fn check_config_path(file: &Path, key: &str, value: &str) -> Result<(), ConfigError> {
    let p = Path::new(value);
    let why = if value.trim().is_empty() {
        Some("is empty")
    } else if (p.components().count() > 1 || p.is_absolute())
        && p.extension().is_none_or(|e| e != "toml")
    {
        Some("is not a .toml file")
    } else {
        None
    };
    match why {
        Some(w) => Err(invalid(file, key, format!("'{value}' {w}"))),
        None => Ok(()),
    }
}

fn invalid(file: &Path, key: impl Into<String>, reason: impl Into<String>) -> ConfigError {
    ConfigError::Invalid {
        file: file.to_path_buf(),
        key: key.into(),
        reason: reason.into(),
    }
}

/// Whether `file` is a run file (the one `ahc run` takes) rather than a scenario: a TOML file with
/// a top-level `scenario` or `base` key.
pub fn is_run_file(file: &Path) -> bool {
    file.extension().is_some_and(|e| e == "toml")
        && parse_file::<toml::Table>(file)
            .is_ok_and(|t| t.contains_key("scenario") || t.contains_key("base"))
}

/// Reads and parses a TOML file into its raw form.
pub fn parse_file<T: serde::de::DeserializeOwned>(file: &Path) -> Result<T, ConfigError> {
    let text = std::fs::read_to_string(file).map_err(|err| ConfigError::Read {
        file: file.to_path_buf(),
        err,
    })?;
    toml::from_str(&text).map_err(|e| ConfigError::Parse {
        file: file.to_path_buf(),
        message: e.to_string().trim_end().replace('\n', "\n    "),
    })
}

/// A run file as a TOML table, with `base = "other.toml"` resolved: the base file's table (itself
/// possibly based on another, up to 4 deep) with this file's keys laid over it, table by table.
/// The base is looked up beside the file; paths inside it are read relative to the derived file's
/// folder, so keep run files together in one folder.
fn run_table(file: &Path, depth: usize) -> Result<toml::Table, ConfigError> {
    let text = std::fs::read_to_string(file).map_err(|err| ConfigError::Read {
        file: file.to_path_buf(),
        err,
    })?;
    let mut t: toml::Table = toml::from_str(&text).map_err(|e| ConfigError::Parse {
        file: file.to_path_buf(),
        message: e.to_string().trim_end().replace('\n', "\n    "),
    })?;
    let Some(base) = t.remove("base") else {
        return Ok(t);
    };
    let Some(name) = base.as_str() else {
        return Err(invalid(file, "base", "must be a file name (a string)"));
    };
    check_config_path(file, "base", name)?;
    if depth >= 4 {
        return Err(invalid(
            file,
            "base",
            "more than 4 levels of base files (a cycle?)",
        ));
    }
    let mut merged = run_table(
        &file.parent().unwrap_or(Path::new(".")).join(name),
        depth + 1,
    )?;
    overlay(&mut merged, t);
    Ok(merged)
}

fn overlay(base: &mut toml::Table, top: toml::Table) {
    for (k, v) in top {
        match (base.get_mut(&k), v) {
            (Some(toml::Value::Table(b)), toml::Value::Table(t)) => overlay(b, t),
            (_, v) => {
                base.insert(k, v);
            }
        }
    }
}

/// A configuration folder.
#[derive(Debug, Clone)]
pub struct ConfigDir {
    pub root: PathBuf,
}

impl ConfigDir {
    pub fn new(root: impl Into<PathBuf>) -> Self {
        Self { root: root.into() }
    }

    pub fn plant_file(&self) -> PathBuf {
        self.root.join("plant.toml")
    }

    /// A controller or scenario given by name (`adrc`) or by path (`my/adrc.toml`).
    pub fn resolve(&self, kind: &'static str, name_or_path: &str) -> Result<PathBuf, ConfigError> {
        let p = Path::new(name_or_path);
        if name_or_path.ends_with(".toml") || p.components().count() > 1 {
            return Ok(p.to_path_buf());
        }
        let dir = self.root.join(kind);
        let file = dir.join(format!("{name_or_path}.toml"));
        if file.exists() {
            return Ok(file);
        }
        Err(ConfigError::UnknownName {
            kind: match kind {
                "controllers" => "controller",
                _ => "scenario",
            },
            name: name_or_path.into(),
            available: self.names(kind).join(", "),
            dir,
        })
    }

    /// The names available in `controllers/` or `scenarios/`, sorted.
    pub fn names(&self, kind: &str) -> Vec<String> {
        let mut v: Vec<String> = std::fs::read_dir(self.root.join(kind))
            .into_iter()
            .flatten()
            .flatten()
            .filter_map(|e| {
                let p = e.path();
                (p.extension()? == "toml").then(|| p.file_stem()?.to_str().map(String::from))?
            })
            .collect();
        v.sort();
        v
    }
}

/// Loads and validates a plant file.
pub fn load_plant(file: &Path) -> Result<Plant, ConfigError> {
    let r: raw::Plant = parse_file(file)?;
    let valve = match r.valve.model {
        raw::ValveKind::Proportional => ValveModel::Proportional,
        raw::ValveKind::SecondOrder => ValveModel::SecondOrder {
            omega_n: r.valve.omega_n.ok_or_else(|| {
                invalid(
                    file,
                    "valve.omega_n",
                    "required for model = \"second-order\"",
                )
            })?,
            zeta: r.valve.zeta.ok_or_else(|| {
                invalid(file, "valve.zeta", "required for model = \"second-order\"")
            })?,
        },
    };
    let params = PlantParams {
        d_max_m3_per_rev: r.d_max,
        n_max_rpm: r.n_max,
        gear_ratio: r.i_jt,
        drum_radius_m: r.r,
        p_s_pa: r.p_s,
        j_er_kg_m2: r.j_er,
        b_er: r.b_er,
        a_g_m2: r.a_g,
        x_gmax_m: r.x_gmax,
        m_g_kg: r.m_g,
        b_g_n_s_per_m: r.b_g,
        k_g_n_per_m: r.k_g,
        f_fg_n: r.f_fg,
        v_t_m3: r.v_t,
        beta_e_pa: r.beta_e,
        c_t: r.c_t,
        k_v: r.k_v,
        i_max_a: r.i_max,
        valve,
        m_eq_kg: r.m_eq,
        k_l_n_per_m: r.k_l,
        c_l_n_s_per_m: r.c_l,
        rope_length_m: r.rope_length,
        g_m_s2: r.g,
    };
    Plant::new(params).map_err(|e| {
        let msg = e.to_string();
        match msg.split_once(": ") {
            Some((key, reason)) => invalid(file, key, reason),
            None => invalid(file, "plant", msg),
        }
    })
}

/// A controller as configured: its validated form and what the file says about it.
#[derive(Debug, Clone)]
pub struct NamedController {
    pub name: String,
    pub description: String,
    pub controller: Controller,
}

/// Loads and validates a controller file. An ADRC whose discrete ESO is unstable is refused unless
/// `policy` is [`StabilityPolicy::Allow`].
pub fn load_controller(
    file: &Path,
    policy: StabilityPolicy,
) -> Result<NamedController, ConfigError> {
    let r: raw::ControllerFile = parse_file(file)?;
    let name = file
        .file_stem()
        .and_then(|s| s.to_str())
        .unwrap_or("controller")
        .to_string();
    let check_h = |h: f64| {
        if h.is_finite() && h > 0.0 {
            Ok(())
        } else {
            Err(invalid(
                file,
                "h",
                format!("must be a finite number > 0 (got {h})"),
            ))
        }
    };
    let to_err = |e: ControlError| {
        let msg = e.to_string();
        match msg.split_once(": ") {
            Some((key, reason)) => invalid(file, key, reason),
            None => invalid(file, "controller", msg),
        }
    };
    let (description, controller) = match r {
        raw::ControllerFile::Adrc(a) => {
            check_h(a.h)?;
            let compensation = match a.compensation {
                raw::CompensationKind::Han => Compensation::Han,
                raw::CompensationKind::Printed => Compensation::Printed,
            };
            let mk = |l: &raw::AdrcLoop, loop_name: &str| -> Result<AdrcConfig, ConfigError> {
                let (alpha1, alpha2) = (l.alpha1.unwrap_or(0.5), l.alpha2.unwrap_or(0.25));
                let (beta01, beta02, beta03) = match (l.eso_bandwidth, l.beta01, l.beta02, l.beta03)
                {
                    (Some(w), None, None, None) => {
                        bandwidth_gains(w, l.delta, alpha1, alpha2, l.fal_corrected.unwrap_or(true))
                    }
                    (None, Some(a), Some(b), Some(c)) => (a, b, c),
                    _ => {
                        return Err(invalid(
                            file,
                            format!("{loop_name}.eso_bandwidth"),
                            "give either eso_bandwidth (eq. 18) or all of beta01, beta02, beta03",
                        ));
                    }
                };
                Ok(AdrcConfig {
                    h: a.h,
                    td_r: l.td_r,
                    td_h0: l.td_h0.unwrap_or(a.h),
                    beta01,
                    beta02,
                    beta03,
                    alpha1,
                    alpha2,
                    delta: l.delta,
                    b0: l.b0,
                    nlsef_r: l.nlsef_r,
                    h1: l.h1,
                    c: l.c,
                    limit: l.limit,
                    compensation,
                    shaping: Shaping {
                        predict_s: l.predict_s,
                        ff: l.ff,
                    },
                })
            };
            let cfg = Cascade {
                outer: mk(&a.outer, "outer")?,
                middle: mk(&a.middle, "middle")?,
                inner: mk(&a.inner, "inner")?,
            };
            (
                a.description,
                Controller::adrc(&cfg, policy).map_err(to_err)?,
            )
        }
        raw::ControllerFile::Pid(p) => {
            check_h(p.h)?;
            let mk = |l: &raw::PidLoop| PidConfig {
                h: p.h,
                kp: l.kp,
                ki: l.ki,
                kd: l.kd,
                tf: l.tf,
                limit: l.limit,
                shaping: Shaping {
                    predict_s: l.predict_s,
                    ff: l.kff,
                },
            };
            let cfg = Cascade {
                outer: mk(&p.outer),
                middle: mk(&p.middle),
                inner: mk(&p.inner),
            };
            (p.description, Controller::pid(&cfg).map_err(to_err)?)
        }
    };
    Ok(NamedController {
        name,
        description,
        controller,
    })
}

/// A scenario as configured.
#[derive(Debug, Clone)]
pub struct Scenario {
    pub name: String,
    pub description: String,
    pub duration_s: f64,
    pub eval_start_s: f64,
    pub heave: HeaveConfig,
    /// Open-loop valve bump instead of a controller.
    pub bump: Option<(f64, f64)>,
    /// Step time for the step-response figures (a step scenario).
    pub step_at_s: Option<f64>,
    /// `[mru_model]`: the unit that measures the true heave, and the receiver set up for it
    /// (`None`: ideal sensing, the controller gets the true heave).
    pub measurement: Option<ahc_mru::chain::Measurement>,
}

/// Loads and validates a scenario file, reading a recording it names relative to the file's folder.
pub fn load_scenario(file: &Path, tick_s: f64) -> Result<Scenario, ConfigError> {
    let r: raw::Scenario = parse_file(file)?;
    let name = file
        .file_stem()
        .and_then(|s| s.to_str())
        .unwrap_or("scenario")
        .to_string();
    let pos = |key: &str, v: f64| {
        if v.is_finite() && v > 0.0 {
            Ok(v)
        } else {
            Err(invalid(
                file,
                key,
                format!("must be a finite number > 0 (got {v})"),
            ))
        }
    };
    let non_neg = |key: &str, v: f64| {
        if v.is_finite() && v >= 0.0 {
            Ok(v)
        } else {
            Err(invalid(
                file,
                key,
                format!("must be a finite number >= 0 (got {v})"),
            ))
        }
    };
    let duration_s = pos("duration_s", r.duration_s)?;
    let eval_start_s = non_neg("eval_start_s", r.eval_start_s)?;
    if eval_start_s >= duration_s {
        return Err(invalid(
            file,
            "eval_start_s",
            format!("must be before the end of the run ({duration_s} s)"),
        ));
    }
    let fade_in_s = non_neg("fade_in_s", r.fade_in_s)?;
    let scale = match (r.scale, r.target_max_m) {
        (None, None) => Scale::Factor(1.0),
        (Some(f), None) => Scale::Factor(f),
        (None, Some(m)) => Scale::TargetMax(pos("target_max_m", m)?),
        (Some(_), Some(_)) => {
            return Err(invalid(
                file,
                "target_max_m",
                "give either scale or target_max_m, not both",
            ));
        }
    };
    let mut step_at_s = None;
    let heave = raw::Heave::from_table(&r.heave).map_err(|e| invalid(file, "heave", e))?;
    let spec = match heave {
        raw::Heave::Still => HeaveSpec::Still,
        raw::Heave::Step { amplitude_m, at_s } => {
            step_at_s = Some(non_neg("heave.at_s", at_s)?);
            HeaveSpec::Step { amplitude_m, at_s }
        }
        raw::Heave::Sine {
            amplitude_m,
            period_s,
        } => HeaveSpec::Sine {
            amplitude_m,
            period_s: pos("heave.period_s", period_s)?,
        },
        raw::Heave::Jonswap(j) => {
            let mut spec = JonswapSpec::new(j.hs_m, j.tp_s, j.seed);
            spec.gamma = j.gamma.unwrap_or(spec.gamma);
            spec.sigma_a = j.sigma_a.unwrap_or(spec.sigma_a);
            spec.sigma_b = j.sigma_b.unwrap_or(spec.sigma_b);
            spec.components = j.components.unwrap_or(spec.components);
            spec.band = j.band.map(|[a, b]| (a, b)).unwrap_or(spec.band);
            HeaveSpec::Jonswap(spec)
        }
        raw::Heave::Recorded(rec) => {
            let base = file.parent().unwrap_or(Path::new("."));
            let data = base.join(&rec.file);
            let text = std::fs::read_to_string(&data).map_err(|e| {
                invalid(
                    file,
                    "heave.file",
                    format!("cannot read {}: {e}", data.display()),
                )
            })?;
            let format = match rec.format {
                raw::RecordingKind::NmeaPsxn23 => RecordingFormat::NmeaPsxn23 {
                    untimed_rate_hz: pos(
                        "heave.untimed_rate_hz",
                        rec.untimed_rate_hz.unwrap_or(1.0),
                    )?,
                },
                raw::RecordingKind::Csv => RecordingFormat::Csv,
            };
            let start_s = non_neg("heave.start_s", rec.start_s.unwrap_or(0.0))?;
            let recording = Recording::parse(
                &text,
                format,
                rec.invert.unwrap_or(false),
                rec.remove_mean.unwrap_or(true),
                start_s,
            )
            .map_err(|e| invalid(file, "heave.file", format!("{}: {e}", data.display())))?;
            HeaveSpec::Recorded(recording)
        }
    };
    let bump = match r.bump {
        Some(b) => {
            if !b.step_a.is_finite() {
                return Err(invalid(file, "bump.step_a", "must be a finite number"));
            }
            Some((b.step_a, non_neg("bump.at_s", b.at_s)?))
        }
        None => None,
    };
    let heave = HeaveConfig {
        spec,
        scale,
        fade_in_s,
        tick_s,
        duration_s,
    };
    // Catch what the heave source refuses (a recording too short, a bad JONSWAP field) now, not
    // when the run starts.
    ahc_heave::HeaveGenerator::new(&heave).map_err(|e| {
        let msg = e.to_string();
        match msg.split_once(": ") {
            Some((key, reason)) => invalid(
                file,
                format!("heave.{key}").replace("heave.jonswap.", "heave."),
                reason,
            ),
            None => invalid(file, "heave", msg),
        }
    })?;
    let measurement = r
        .mru_model
        .as_ref()
        .map(|m| mru::load_mru_model(file, m, tick_s))
        .transpose()?
        .map(|(model, receiver)| ahc_mru::chain::Measurement { model, receiver });
    Ok(Scenario {
        name,
        description: r.description,
        duration_s,
        eval_start_s,
        heave,
        bump,
        step_at_s,
        measurement,
    })
}

pub use raw::Mode;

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
    pub plant: Plant,
    pub mode: Mode,
    /// Empty: the launcher picks `ahc-<pid>`.
    pub prefix: String,
    pub out: PathBuf,
    pub stale_ticks: u32,
    pub connect_timeout_s: f64,
    /// s; see `raw::RunFile::heartbeat_timeout_s`.
    pub heartbeat_timeout_s: f64,
    pub controller_rt: raw::ControllerRt,
    /// Real-time settings of mru-feeder and plant-process.
    pub peers_rt: raw::ControllerRt,
    /// Phases within the tick, µs: feeder, controller, plant.
    pub phases_us: [u32; 3],
    /// `Some`: heave from a motion reference unit (`[mru]`), not the scenario's generator.
    pub mru: Option<MruConfig>,
    /// The ship's true heave, which moves the simulated load and against which the run is scored:
    /// the scenario's heave, or the spline through a replayed record; `None` for a live unit (or
    /// a record shorter than the run): then the group knows only what the unit measured.
    pub truth: Option<HeaveConfig>,
    /// What the launcher does when a process dies or hangs, by process name (absent: stop the
    /// group).
    pub supervision: std::collections::BTreeMap<String, Supervision>,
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
    }

    /// The policy for process `name`.
    pub fn supervision_of(&self, name: &str) -> Supervision {
        self.supervision
            .get(name)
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

impl Clone for raw::ControllerRt {
    fn clone(&self) -> Self {
        Self {
            core: self.core,
            fifo_priority: self.fifo_priority,
            lock_memory: self.lock_memory,
            dma_latency: self.dma_latency,
            timer_slack_ns: self.timer_slack_ns,
        }
    }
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
    let merged = run_table(file, 0)?;
    let r: raw::RunFile = merged
        .try_into()
        .map_err(|e: toml::de::Error| ConfigError::Parse {
            file: file.to_path_buf(),
            message: e.to_string().trim_end().replace('\n', "\n    "),
        })?;
    let dir = ConfigDir::new(file.parent().unwrap_or(Path::new(".")));
    // Names resolve in the folders beside the run file; paths are relative to the run file.
    let here = |p: PathBuf| {
        if p.is_relative() && !p.starts_with(&dir.root) {
            dir.root.join(p)
        } else {
            p
        }
    };
    check_config_path(file, "scenario", &r.scenario)?;
    check_config_path(file, "controller", &r.controller)?;
    check_config_path(file, "plant", &r.plant)?;
    for (i, c) in r.controllers.iter().enumerate() {
        check_config_path(file, &format!("controllers[{i}]"), c)?;
    }
    let exists = |key: &str, p: PathBuf| {
        if p.is_file() {
            Ok(p)
        } else {
            Err(invalid(file, key, format!("{}: no such file", p.display())))
        }
    };
    let scenario_file = exists("scenario", here(dir.resolve("scenarios", &r.scenario)?))?;
    exists("plant", dir.root.join(&r.plant))?;
    let mut scenario = load_scenario(&scenario_file, tick_s)?;
    if let Some(d) = r.duration_s {
        if !(d.is_finite() && d > scenario.eval_start_s && d <= MAX_DURATION_S) {
            return Err(invalid(
                file,
                "duration_s",
                format!(
                    "must be a number of seconds after the scenario's evaluation start ({} s) and at most {MAX_DURATION_S} s (30 days)",
                    scenario.eval_start_s
                ),
            ));
        }
        scenario.duration_s = d;
        scenario.heave.duration_s = d;
        ahc_heave::HeaveGenerator::new(&scenario.heave)
            .map_err(|e| invalid(file, "duration_s", e.to_string()))?;
    }
    if scenario.bump.is_some() {
        return Err(invalid(
            file,
            "scenario",
            "an open-loop bump scenario has no controller to run; use `ahc sim`",
        ));
    }
    let plant = load_plant(&dir.root.join(&r.plant))?;
    // Nothing a controller says may exceed the plant's limits (the task cuts to them as well).
    let envelope = ahc_task::Envelope::for_plant(plant.params());
    let controller = load_controller(
        &here(dir.resolve("controllers", &r.controller)?),
        StabilityPolicy::Refuse,
    )?;
    envelope
        .admits(&controller.controller)
        .map_err(|e| invalid(file, "controller", format!("{}: {e}", controller.name)))?;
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
            .map(here)
            .and_then(|f| load_controller(&f, StabilityPolicy::Refuse))
        {
            Ok(c) if (c.controller.period_s() - tick_s).abs() > 1e-12 => bank_refused.push((
                c.name,
                format!(
                    "period {} s differs from the 1 ms tick",
                    c.controller.period_s()
                ),
            )),
            Ok(c) => match envelope.admits(&c.controller) {
                Ok(()) => bank.push(c),
                Err(e) => bank_refused.push((c.name, e.to_string())),
            },
            Err(e) => bank_refused.push((stem.to_string(), e.to_string())),
        }
    }
    let duration_s = scenario.duration_s;
    let mut schedule: Vec<ScheduledChange> = Vec::new();
    let mut current: Vec<ahc_control::Controller> =
        bank.iter().map(|c| c.controller.clone()).collect();
    let find = |name: &str| bank.iter().position(|c| c.name == name);
    let known = bank
        .iter()
        .map(|c| c.name.as_str())
        .collect::<Vec<_>>()
        .join(", ");
    for (i, e) in r.schedule.iter().enumerate() {
        let key = |k: &str| format!("schedule[{i}].{k}");
        if !(e.at_s.is_finite() && e.at_s >= 0.0 && e.at_s < duration_s) {
            return Err(invalid(
                file,
                key("at_s"),
                format!(
                    "must be within the run (0 .. {duration_s} s), got {}",
                    e.at_s
                ),
            ));
        }
        let tick = (e.at_s / tick_s).round() as u64;
        if schedule.last().is_some_and(|s| s.tick >= tick) {
            return Err(invalid(
                file,
                key("at_s"),
                "entries must be in increasing time order",
            ));
        }
        let ch = match (&e.switch, &e.set, e.value) {
            (Some(name), None, None) => {
                let target = find(name).ok_or_else(|| {
                    invalid(
                        file,
                        key("switch"),
                        format!("'{name}' is not in the controller bank ({known})"),
                    )
                })?;
                ScheduledChange {
                    tick,
                    target,
                    replacement: None,
                    text: format!("switch {name}"),
                }
            }
            (None, Some(path), Some(value)) => {
                let (name, param) = path
                    .split_once('.')
                    .ok_or_else(|| invalid(file, key("set"), "expected NAME.loop.param"))?;
                let target = find(name).ok_or_else(|| {
                    invalid(
                        file,
                        key("set"),
                        format!("'{name}' is not in the controller bank ({known})"),
                    )
                })?;
                let new = current[target]
                    .with_param(param, value)
                    .map_err(|e| invalid(file, key("set"), e.to_string()))?;
                envelope
                    .admits(&new)
                    .map_err(|e| invalid(file, key("set"), e.to_string()))?;
                current[target] = new.clone();
                ScheduledChange {
                    tick,
                    target,
                    replacement: Some(new),
                    text: format!("set {path} = {value}"),
                }
            }
            _ => {
                return Err(invalid(
                    file,
                    key("switch"),
                    "give either switch = NAME, or set = NAME.loop.param with value",
                ));
            }
        };
        schedule.push(ch);
    }
    if r.stale_ticks == 0 {
        return Err(invalid(file, "stale_ticks", "must be at least 1"));
    }
    if !(r.connect_timeout_s.is_finite()
        && r.connect_timeout_s > 0.0
        && r.connect_timeout_s <= MAX_CONNECT_TIMEOUT_S)
    {
        return Err(invalid(
            file,
            "connect_timeout_s",
            format!("must be a finite number > 0 and at most {MAX_CONNECT_TIMEOUT_S} s"),
        ));
    }
    if r.out.trim().is_empty() {
        return Err(invalid(file, "out", "is empty: name the run folder"));
    }
    let stale_s = f64::from(r.stale_ticks) * tick_s;
    if !(r.heartbeat_timeout_s.is_finite()
        && r.heartbeat_timeout_s > stale_s
        && r.heartbeat_timeout_s <= 60.0)
    {
        return Err(invalid(
            file,
            "heartbeat_timeout_s",
            format!(
                "must be longer than stale_ticks ({stale_s} s: the peers' own detection comes first) and at most 60 s (got {})",
                r.heartbeat_timeout_s
            ),
        ));
    }
    for (table, rt) in [
        ("controller_rt", &r.controller_rt),
        ("peers_rt", &r.peers_rt),
    ] {
        if let Some(p) = rt.fifo_priority
            && !(1..=99).contains(&p)
        {
            return Err(invalid(
                file,
                format!("{table}.fifo_priority"),
                format!("must be in 1..=99 (got {p})"),
            ));
        }
        if let Some(c) = rt.core {
            let n = std::thread::available_parallelism().map_or(1, |n| n.get());
            if c >= n {
                return Err(invalid(
                    file,
                    format!("{table}.core"),
                    format!("this machine has CPUs 0..{} (got {c})", n - 1),
                ));
            }
        }
    }
    let ph = &r.phases_us;
    if !(ph.feeder < ph.controller && ph.controller < ph.plant && ph.plant < 1000) {
        return Err(invalid(
            file,
            "phases_us",
            "must be ordered feeder < controller < plant < 1000 µs",
        ));
    }
    if !r.prefix.is_empty()
        && !r
            .prefix
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_')
    {
        return Err(invalid(file, "prefix", "letters, digits, '-' and '_' only"));
    }
    if r.prefix.len() > MAX_PREFIX_LEN {
        return Err(invalid(
            file,
            "prefix",
            format!("{} characters; at most {MAX_PREFIX_LEN}", r.prefix.len()),
        ));
    }
    let mut supervision = std::collections::BTreeMap::new();
    for (name, sv) in &r.supervision {
        let key = |k: &str| format!("supervision.{name}.{k}");
        let policy = match sv.policy {
            raw::SupervisePolicy::StopGroup => {
                if sv.max_restarts.is_some() || sv.backoff_s.is_some() {
                    return Err(invalid(
                        file,
                        key("policy"),
                        "max_restarts and backoff_s apply to policy = \"restart\" only",
                    ));
                }
                Supervision::StopGroup
            }
            raw::SupervisePolicy::Restart => {
                if name == "monitor" {
                    return Err(invalid(
                        file,
                        key("policy"),
                        "the monitor holds the run's record and cannot be restarted; use stop-group",
                    ));
                }
                let max_restarts = sv.max_restarts.unwrap_or(3);
                if !(1..=100).contains(&max_restarts) {
                    return Err(invalid(file, key("max_restarts"), "must be in 1..=100"));
                }
                let backoff_s = sv.backoff_s.unwrap_or(0.2);
                if !(backoff_s.is_finite() && backoff_s > 0.0 && backoff_s <= 60.0) {
                    return Err(invalid(
                        file,
                        key("backoff_s"),
                        format!("must be a number of seconds in (0, 60] (got {backoff_s})"),
                    ));
                }
                Supervision::Restart {
                    max_restarts,
                    backoff_s,
                }
            }
        };
        if !["mru-feeder", "rt-controller", "plant-process", "monitor"].contains(&name.as_str()) {
            return Err(invalid(
                file,
                format!("supervision.{name}"),
                "not a process of the group (mru-feeder, rt-controller, plant-process, monitor)",
            ));
        }
        supervision.insert(name.clone(), policy);
    }
    let mut live = false;
    let mru = r
        .mru
        .as_ref()
        .map(|m| mru::load_mru(file, m, tick_s, &mut live))
        .transpose()?;
    if matches!(mru.as_ref().map(|m| &m.source), Some(MruSource::Stdin))
        && matches!(
            supervision.get("mru-feeder"),
            Some(Supervision::Restart { .. })
        )
    {
        return Err(invalid(
            file,
            "supervision.mru-feeder.policy",
            "a feeder reading the launcher's stdin cannot be restarted (its pipe goes with it)",
        ));
    }
    if let (Some(_), Some(_)) = (&mru, &scenario.measurement) {
        return Err(invalid(
            file,
            "mru",
            format!(
                "the scenario '{}' models its unit ([mru_model]); [mru] names a real one: use one of the two",
                scenario.name
            ),
        ));
    }
    let truth = match &mru {
        None => Some(scenario.heave.clone()),
        Some(m) => mru::record_truth(m, tick_s, scenario.duration_s),
    };
    let run = RunConfig {
        file: file.to_path_buf(),
        dir,
        scenario,
        controller,
        bank,
        bank_refused,
        schedule,
        plant,
        mode: r.mode,
        prefix: r.prefix,
        out: PathBuf::from(r.out),
        stale_ticks: r.stale_ticks,
        connect_timeout_s: r.connect_timeout_s,
        heartbeat_timeout_s: r.heartbeat_timeout_s,
        controller_rt: r.controller_rt,
        peers_rt: r.peers_rt,
        phases_us: [ph.feeder, ph.controller, ph.plant],
        mru,
        truth,
        supervision,
    };
    run.check_mode(run.mode)?;
    Ok(run)
}

#[cfg(test)]
mod tests;
