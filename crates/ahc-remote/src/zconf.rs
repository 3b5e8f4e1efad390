//! zenoh configurations: the bridge's (a router listening on the run file's endpoints) and a
//! client's (one endpoint, its own certificate if it has one). Scouting is off on both: on a
//! vessel's network the endpoints are written down, not discovered by multicast.

use crate::{RemoteError, zerr};
use ahc_config::{RemoteConfig, TlsFiles};
use std::path::{Path, PathBuf};
use zenoh::Config;

/// What a client presents over TLS: the CA it trusts the bridge by, and (for control) its own
/// certificate and key.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ClientTls {
    pub ca: Option<PathBuf>,
    pub cert: Option<PathBuf>,
    pub key: Option<PathBuf>,
}

fn set(c: &mut Config, key: &str, json5: &str) -> Result<(), RemoteError> {
    c.insert_json5(key, json5)
        .map_err(|e| zerr(format!("setting {key} = {json5}: {e}")))
}

fn quoted(p: &Path) -> String {
    // JSON string of the path (a path with a quote or backslash stays one string).
    format!("{:?}", p.display().to_string())
}

fn common(c: &mut Config) -> Result<(), RemoteError> {
    set(c, "scouting/multicast/enabled", "false")?;
    // No gossip of other routers' locators to clients: they connect to the endpoint they name.
    set(c, "scouting/gossip/enabled", "false")
}

/// The bridge's session: a router on `r.listen`; with `[remote.tls]`, mutual TLS on its `tls/`
/// endpoints (a client must present a certificate the CA signed).
pub fn bridge_config(r: &RemoteConfig) -> Result<Config, RemoteError> {
    let mut c = Config::default();
    set(&mut c, "mode", "\"router\"")?;
    common(&mut c)?;
    let listen: Vec<String> = r.listen.iter().map(|e| format!("{e:?}")).collect();
    set(
        &mut c,
        "listen/endpoints",
        &format!("[{}]", listen.join(",")),
    )?;
    set(&mut c, "connect/endpoints", "[]")?;
    if let Some(TlsFiles { ca, cert, key }) = &r.tls {
        set(
            &mut c,
            "transport/link/tls/root_ca_certificate",
            &quoted(ca),
        )?;
        set(
            &mut c,
            "transport/link/tls/listen_certificate",
            &quoted(cert),
        )?;
        set(
            &mut c,
            "transport/link/tls/listen_private_key",
            &quoted(key),
        )?;
        set(&mut c, "transport/link/tls/enable_mtls", "true")?;
    }
    Ok(c)
}

/// A client's session on `endpoint` (`tcp/host:port` or `tls/host:port`).
pub fn client_config(endpoint: &str, tls: &ClientTls) -> Result<Config, RemoteError> {
    let mut c = Config::default();
    set(&mut c, "mode", "\"client\"")?;
    common(&mut c)?;
    set(&mut c, "connect/endpoints", &format!("[{endpoint:?}]"))?;
    set(&mut c, "listen/endpoints", "[]")?;
    if let Some(ca) = &tls.ca {
        set(
            &mut c,
            "transport/link/tls/root_ca_certificate",
            &quoted(ca),
        )?;
    }
    if let (Some(cert), Some(key)) = (&tls.cert, &tls.key) {
        set(
            &mut c,
            "transport/link/tls/connect_certificate",
            &quoted(cert),
        )?;
        set(
            &mut c,
            "transport/link/tls/connect_private_key",
            &quoted(key),
        )?;
        // zenoh presents the client's certificate only with mTLS on at its end too.
        set(&mut c, "transport/link/tls/enable_mtls", "true")?;
    }
    Ok(c)
}
