//! Configuration files → validated types. Two stages, as in ripgrep: [`raw`] mirrors the TOML
//! (unknown keys refused), then `load_*` validates into the types of `ahc-plant`, `ahc-control` and
//! `ahc-sim`. Every error names the file, the key and the reason.
//!
//! Layout of a configuration folder (the repository's `config/`):
//! `plant.toml`, `controllers/<name>.toml`, `scenarios/<name>.toml`, `data/` (recordings).

mod defaults;
mod mru;
pub mod raw;
mod remote;

pub use defaults::{DefaultFile, default_plant, default_run, default_toml};
pub use mru::{MruConfig, MruSource};
pub use remote::{LIVE_HZ, RemoteConfig, TlsFiles};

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
        brake_delay_s: r.brake_delay.unwrap_or(PlantParams::table2().brake_delay_s),
        brake_torque_nm: r
            .brake_torque
            .unwrap_or(PlantParams::table2().brake_torque_nm),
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
    load_scenario_for(file, tick_s, None)
}

/// [`load_scenario`] for a run of `duration_s` instead of the scenario's own (a run file's
/// `duration_s`, `ahc sim --duration`): the heave source is checked for that duration, so that a
/// recording that covers the run but not the scenario's nominal length is accepted.
pub fn load_scenario_for(
    file: &Path,
    tick_s: f64,
    duration_s: Option<f64>,
) -> Result<Scenario, ConfigError> {
    let mut r: raw::Scenario = parse_file(file)?;
    if let Some(d) = duration_s {
        r.duration_s = d;
    }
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

mod run;
pub use run::*;

#[cfg(test)]
mod tests;
