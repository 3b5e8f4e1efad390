//! The remote bridge on loopback, with two zenoh sessions, the bridge's and a client's: the
//! group's windows and events reach `ahc watch`; `ahc ctl --remote` reads the bank anywhere,
//! but changes the group only through a bridge with control on, and then only with a client
//! certificate the CA signed (mutual TLS); without one the session is refused.

mod common;

use common::*;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::sync::Mutex;
use std::time::{Duration, Instant};

/// One realtime group at a time in this file (each pins its controller to core 1).
static ONE_GROUP: Mutex<()> = Mutex::new(());

/// A port that was free a moment ago.
fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port()
}

/// The CA, the bridge's and an operator's certificates (scripts/remote-certs.sh), in `dir/certs`.
fn certs(dir: &Path) -> PathBuf {
    let script = concat!(env!("CARGO_MANIFEST_DIR"), "/../../scripts/remote-certs.sh");
    let d = dir.join("certs");
    let o = Command::new("bash").arg(script).arg(&d).output().unwrap();
    assert!(
        o.status.success(),
        "remote-certs.sh: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    d
}

/// `ahc run` of a short realtime sine with `remote` appended to its run file, until the
/// launcher has started the bridge; the launcher and the group's prefix.
fn start_group(dir: &Path, remote: &str, duration_s: f64) -> (Child, String) {
    let run = run_file(dir, &short_sine(dir), duration_s, "realtime");
    let text = std::fs::read_to_string(&run).unwrap() + remote;
    std::fs::write(&run, text).unwrap();
    let prefix = format!("ahc-remote-test-{}-{}", std::process::id(), free_port());
    let launcher = spawn_group(&run, &prefix, &dir.join("out"), "started remote-bridge");
    (launcher, prefix)
}

fn ctl(args: &[&str]) -> Output {
    ahc().arg("ctl").args(args).output().unwrap()
}

fn said(o: &Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

/// `ahc ctl ARGS status` until it succeeds (the bridge opens its session after the group is
/// up), 15 s at most.
fn wait_for_bridge(args: &[&str]) {
    let t0 = Instant::now();
    loop {
        let o = ctl(&[args, &["status"]].concat());
        if o.status.success() {
            return;
        }
        assert!(
            t0.elapsed() < Duration::from_secs(15),
            "the bridge never answered: {}",
            said(&o)
        );
        std::thread::sleep(Duration::from_millis(200));
    }
}

/// "windows: N, …" of `ahc watch`'s last lines: N.
fn count(out: &str, what: &str) -> usize {
    out.lines()
        .find_map(|l| l.strip_prefix(&format!("{what}: ")))
        .and_then(|r| r.split(',').next())
        .and_then(|n| n.trim().parse().ok())
        .unwrap_or(0)
}

#[test]
fn control_over_zenoh_needs_a_client_certificate() {
    let _one = ONE_GROUP.lock().unwrap_or_else(|e| e.into_inner());
    let dir = tmp("remote-tls");
    let c = certs(&dir);
    let endpoint = format!("tls/127.0.0.1:{}", free_port());
    let remote = format!(
        "\n[remote]\nenabled = true\nlisten = [\"{endpoint}\"]\ncontrol = true\n[remote.tls]\nca = \"{0}/ca.pem\"\ncert = \"{0}/bridge.pem\"\nkey = \"{0}/bridge-key.pem\"\n",
        c.display()
    );
    let (mut launcher, _prefix) = start_group(&dir, &remote, 16.0);
    let ca = c.join("ca.pem").display().to_string();
    let cert = c.join("operator.pem").display().to_string();
    let key = c.join("operator-key.pem").display().to_string();
    let with_cert = [
        "--remote",
        &endpoint,
        "--tls-ca",
        &ca,
        "--tls-cert",
        &cert,
        "--tls-key",
        &key,
    ];
    wait_for_bridge(&with_cert);

    // No client certificate: the bridge refuses the session; so it does a plain TCP client.
    let o = ctl(&[
        "--remote",
        &endpoint,
        "--tls-ca",
        &ca,
        "switch",
        "pid-overshoot",
    ]);
    assert!(!o.status.success(), "{}", said(&o));
    assert!(said(&o).contains("could not connect"), "{}", said(&o));
    assert!(said(&o).contains("--tls-cert"), "{}", said(&o));
    let plain = endpoint.replace("tls/", "tcp/");
    let o = ctl(&["--remote", &plain, "status"]);
    assert!(!o.status.success(), "{}", said(&o));

    // With one: the switch goes through, and a second session watching sees it as an event,
    // between windows.
    let watch = ahc()
        .args(["watch", "--for", "5"])
        .args(with_cert)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_millis(2500));
    let o = ctl(&[&with_cert[..], &["switch", "pid-overshoot"]].concat());
    assert!(o.status.success(), "{}", said(&o));
    assert!(
        said(&o).contains("switched to pid-overshoot"),
        "{}",
        said(&o)
    );
    let w = watch.wait_with_output().unwrap();
    let out = said(&w);
    assert!(w.status.success(), "{out}");
    assert!(out.contains("switch adrc → pid-overshoot"), "{out}");
    assert!(count(&out, "windows") >= 3, "{out}");
    assert!(count(&out, "events") >= 1, "{out}");
    println!("{out}");

    assert!(launcher.wait().unwrap().success());
    let s = json(&dir.join("out/summary.json"));
    let events = s["group"]["events"].as_array().unwrap();
    assert!(
        events
            .iter()
            .any(|e| e["to"] == "pid-overshoot" && e["requester"] == "operator"),
        "{events:?}"
    );
}

#[test]
fn a_bridge_without_control_serves_the_figures_and_refuses_changes() {
    let _one = ONE_GROUP.lock().unwrap_or_else(|e| e.into_inner());
    let dir = tmp("remote-tcp");
    let endpoint = format!("tcp/127.0.0.1:{}", free_port());
    let remote = format!("\n[remote]\nenabled = true\nlisten = [\"{endpoint}\"]\nlive_hz = 5\n");
    let (mut launcher, prefix) = start_group(&dir, &remote, 10.0);
    let at = ["--remote", endpoint.as_str()];
    wait_for_bridge(&at);

    let o = ctl(&[&at[..], &["list"]].concat());
    assert!(o.status.success(), "{}", said(&o));
    assert!(said(&o).contains("adrc (active)"), "{}", said(&o));
    // The prefix given, or found: the same group.
    let o = ctl(&[&at[..], &["--prefix", &prefix, "status"]].concat());
    assert!(o.status.success(), "{}", said(&o));
    let o = ctl(&[&at[..], &["switch", "pid-overshoot"]].concat());
    assert!(!o.status.success(), "{}", said(&o));
    assert!(
        said(&o).contains("control over the network is off"),
        "{}",
        said(&o)
    );
    let w = ahc()
        .args(["watch", "--for", "3"])
        .args(at)
        .output()
        .unwrap();
    let out = said(&w);
    assert!(w.status.success(), "{out}");
    assert!(count(&out, "windows") >= 2, "{out}");
    println!("{out}");
    assert!(launcher.wait().unwrap().success());
    // No change reached the group.
    let s = json(&dir.join("out/summary.json"));
    assert!(
        s["group"]["events"].as_array().is_none_or(|e| e.is_empty()),
        "{s}"
    );
}

#[test]
fn a_run_file_that_offers_control_without_mutual_tls_is_refused() {
    let dir = tmp("remote-bad");
    let run = run_file(&dir, "sine", 20.0, "lockstep");
    let text = std::fs::read_to_string(&run).unwrap()
        + "\n[remote]\nenabled = true\nlisten = [\"tcp/0.0.0.0:7447\"]\ncontrol = true\n";
    std::fs::write(&run, text).unwrap();
    let o = ahc().arg("run").arg(&run).output().unwrap();
    assert!(!o.status.success());
    assert!(said(&o).contains("remote.control"), "{}", said(&o));
}
