//! Configuration files → validated types. Two stages, as in ripgrep: [`raw`] mirrors the TOML
//! (unknown keys refused), then `load_*` validates into the types of `ahc-plant`, `ahc-control` and
//! `ahc-sim`. Every error names the file, the key and the reason.
//!
//! Layout of a configuration folder (the repository's `config/`):
//! `plant.toml`, `controllers/<name>.toml`, `scenarios/<name>.toml`, `data/` (recordings).

mod controller;
mod defaults;
mod field;
mod mru;
pub mod operate;
mod plant;
mod raw;
mod remote;
mod scenario;
pub mod vessel;

pub use ahc_types::{Phase, ProcessDecl, ProcessName, RtClass, UnknownProcess};
pub use controller::{NamedController, load_controller};
pub use defaults::{DefaultFile, default_toml};
pub use field::FieldError;
pub use mru::{MruConfig, MruSource};
pub use plant::{load_plant, load_plant_over};
pub use remote::{LIVE_HZ, RemoteConfig, TlsFiles};
pub use scenario::{Scenario, load_scenario, load_scenario_for};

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

pub(crate) fn overlay(base: &mut toml::Table, top: toml::Table) {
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

/// How the group runs: on the wall clock, or each tick waiting for every process.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Deserialize, serde::Serialize)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
#[serde(rename_all = "kebab-case")]
pub enum Mode {
    /// 1 kHz on CLOCK_MONOTONIC, each process at its phase of the tick.
    Realtime,
    /// As fast as the slowest process: every tick waits for all (= `ahc sim`, byte for byte).
    Lockstep,
}

impl Mode {
    /// As a run file and `--mode` spell it.
    pub const fn as_str(self) -> &'static str {
        match self {
            Mode::Realtime => "realtime",
            Mode::Lockstep => "lockstep",
        }
    }
}

impl std::fmt::Display for Mode {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

mod parts;
mod run;
pub use parts::*;
pub use run::*;

#[cfg(test)]
mod tests;
