//! `[remote]` validated: what the remote bridge serves and to whom. Knows nothing of zenoh; the
//! bridge turns it into a zenoh configuration (`ahc-remote`).

use crate::{ConfigError, invalid, raw};
use std::path::{Path, PathBuf};

/// The rate of the monitor's `live` topic, Hz: one row in `ahc_msg::LIVE_STRIDE` at 1 kHz
/// (this crate knows nothing of IPC; `ahc-remote`'s tests hold the two equal).
pub const LIVE_HZ: f64 = 50.0;

/// A validated `[remote]` table with `enabled = true`.
#[derive(Debug, Clone, PartialEq)]
pub struct RemoteConfig {
    /// zenoh endpoints, `tcp/…` or `tls/…`.
    pub listen: Vec<String>,
    /// One `live` row in this many goes out (≥ 1).
    pub live_every: u64,
    /// Controller changes accepted from the network (then every endpoint is mutual TLS).
    pub control: bool,
    pub tls: Option<TlsFiles>,
}

/// PEM files, absolute (resolved against the run file's folder).
#[derive(Debug, Clone, PartialEq)]
pub struct TlsFiles {
    pub ca: PathBuf,
    pub cert: PathBuf,
    pub key: PathBuf,
}

/// `[remote]` of run file `file`: `None` when absent or not enabled.
pub fn load_remote(
    file: &Path,
    r: &Option<raw::Remote>,
) -> Result<Option<RemoteConfig>, ConfigError> {
    let Some(r) = r.as_ref().filter(|r| r.enabled) else {
        return Ok(None);
    };
    if r.listen.is_empty() {
        return Err(invalid(
            file,
            "remote.listen",
            "give at least one endpoint, e.g. \"tcp/0.0.0.0:7447\"",
        ));
    }
    for (i, e) in r.listen.iter().enumerate() {
        let ok = e
            .split_once('/')
            .is_some_and(|(proto, addr)| matches!(proto, "tcp" | "tls") && addr.contains(':'));
        if !ok {
            return Err(invalid(
                file,
                format!("remote.listen[{i}]"),
                format!("'{e}' is not a tcp/HOST:PORT or tls/HOST:PORT endpoint"),
            ));
        }
    }
    if !(r.live_hz.is_finite() && r.live_hz > 0.0 && r.live_hz <= LIVE_HZ) {
        return Err(invalid(
            file,
            "remote.live_hz",
            format!(
                "must be in (0, {LIVE_HZ}] Hz, the monitor's live rate (got {})",
                r.live_hz
            ),
        ));
    }
    let tls = r.tls.as_ref().map(|t| tls_files(file, t)).transpose()?;
    if r.control {
        if tls.is_none() {
            return Err(invalid(
                file,
                "remote.control",
                "control over the network needs [remote.tls] (ca, cert, key): every client must present a certificate",
            ));
        }
        if let Some(e) = r.listen.iter().find(|e| !e.starts_with("tls/")) {
            return Err(invalid(
                file,
                "remote.listen",
                format!(
                    "with control = true every endpoint must be tls/ ('{e}' would let a client in without a certificate)"
                ),
            ));
        }
    }
    Ok(Some(RemoteConfig {
        listen: r.listen.clone(),
        live_every: (LIVE_HZ / r.live_hz).round().max(1.0) as u64,
        control: r.control,
        tls,
    }))
}

fn tls_files(file: &Path, t: &raw::RemoteTls) -> Result<TlsFiles, ConfigError> {
    let dir = file.parent().unwrap_or(Path::new("."));
    let path = |key: &str, p: &str| {
        let full = dir.join(p);
        if full.is_file() {
            Ok(full)
        } else {
            Err(invalid(
                file,
                format!("remote.tls.{key}"),
                format!("{} is not a file", full.display()),
            ))
        }
    };
    Ok(TlsFiles {
        ca: path("ca", &t.ca)?,
        cert: path("cert", &t.cert)?,
        key: path("key", &t.key)?,
    })
}
