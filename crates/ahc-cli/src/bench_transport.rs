//! Part 3 of `ahc bench`: the same sample (a `Telemetry`, the largest per-tick message) round-tripped
//! between this process and a child (`ahc bench-pong`) at 1 kHz, four ways:
//! - `iceoryx2-poll`: pub-sub, both ends busy-poll (how the group's processes read samples);
//! - `iceoryx2-event`: pub-sub plus an event, both ends block on a listener (an event-triggered
//!   design, the alternative the group does not use);
//! - `unix-socket`: a Unix datagram socket pair, blocking receive;
//! - `udp`: UDP on 127.0.0.1, blocking receive.

use crate::dist::{Dist, hist};
use ahc_ipc::{Group, send};
use ahc_msg::Telemetry;
use ahc_rt::{Periodic, now_ns};
use anyhow::{Result, bail};
use iceoryx2::prelude::*;
use std::io::{BufRead, BufReader};
use std::process::{Command, Stdio};
use std::time::Duration;

/// The transports measured, in the order of the bench's table.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Transport {
    /// iceoryx2 publish-subscribe, the receiver busy-polling (what the group uses).
    Iceoryx2Poll,
    /// iceoryx2 publish-subscribe with an event to wake the receiver.
    Iceoryx2Event,
    UnixSocket,
    Udp,
}

impl Transport {
    pub const ALL: [Transport; 4] = [
        Transport::Iceoryx2Poll,
        Transport::Iceoryx2Event,
        Transport::UnixSocket,
        Transport::Udp,
    ];

    /// As `ahc bench-pong --kind` takes it.
    pub const fn as_str(self) -> &'static str {
        match self {
            Transport::Iceoryx2Poll => "iceoryx2-poll",
            Transport::Iceoryx2Event => "iceoryx2-event",
            Transport::UnixSocket => "unix-socket",
            Transport::Udp => "udp",
        }
    }

    /// Its distribution among `all` (measured in [`Transport::ALL`] order).
    pub fn of(self, all: &[crate::dist::Dist]) -> &crate::dist::Dist {
        &all[self as usize]
    }
}

#[derive(clap::Args)]
pub struct PongArgs {
    #[arg(long)]
    pub kind: String,
    #[arg(long)]
    pub prefix: String,
}

const SIZE: usize = core::mem::size_of::<Telemetry>();

/// A datagram as long as a `Telemetry` sample, its tick in the first 8 bytes (the echo is timed,
/// not read): the socket transports carry what the iceoryx2 one carries, in size.
fn datagram(seq: u64) -> [u8; SIZE] {
    let mut b = [0u8; SIZE];
    b[..8].copy_from_slice(&seq.to_le_bytes());
    b
}

struct IoxEnds {
    _group: Group,
    publ: ahc_ipc::Pub<Telemetry>,
    sub: ahc_ipc::Sub<Telemetry>,
    notifier: Option<iceoryx2::port::notifier::Notifier<ipc::Service>>,
    listener: Option<iceoryx2::port::listener::Listener<ipc::Service>>,
}

/// `a` → `b` topic pair for one side.
fn iox(prefix: &str, side: &str, tx: &str, rx: &str, events: bool) -> Result<IoxEnds> {
    let g = Group::join(prefix, &format!("bench-{side}"))?;
    let open = |t: &str| -> Result<_> {
        let name =
            ServiceName::new(&format!("{prefix}/{t}")).map_err(|e| anyhow::anyhow!("{e:?}"))?;
        g.node
            .service_builder(&name)
            .publish_subscribe::<Telemetry>()
            .subscriber_max_buffer_size(4)
            .history_size(0)
            .enable_safe_overflow(true)
            .open_or_create()
            .map_err(|e| anyhow::anyhow!("{e:?}"))
    };
    let (ts, rs) = (open(tx)?, open(rx)?);
    let publ = ts
        .publisher_builder()
        .create()
        .map_err(|e| anyhow::anyhow!("{e:?}"))?;
    let sub = rs
        .subscriber_builder()
        .buffer_size(4)
        .create()
        .map_err(|e| anyhow::anyhow!("{e:?}"))?;
    let (notifier, listener) = if events {
        let ev = |t: &str| -> Result<_> {
            let name = ServiceName::new(&format!("{prefix}/{t}-event"))
                .map_err(|e| anyhow::anyhow!("{e:?}"))?;
            g.node
                .service_builder(&name)
                .event()
                .open_or_create()
                .map_err(|e| anyhow::anyhow!("{e:?}"))
        };
        let n = ev(tx)?
            .notifier_builder()
            .create()
            .map_err(|e| anyhow::anyhow!("{e:?}"))?;
        let l = ev(rx)?
            .listener_builder()
            .create()
            .map_err(|e| anyhow::anyhow!("{e:?}"))?;
        (Some(n), Some(l))
    } else {
        (None, None)
    };
    Ok(IoxEnds {
        _group: g,
        publ,
        sub,
        notifier,
        listener,
    })
}

impl IoxEnds {
    /// Waits for the next sample (busy poll, or block on the listener); None after `timeout`.
    fn recv(&self, timeout: Duration) -> Option<Telemetry> {
        let t0 = now_ns();
        loop {
            if let Ok(Some(s)) = self.sub.receive() {
                return Some(*s);
            }
            if let Some(l) = &self.listener {
                let _ = l.timed_wait(|_| {}, Duration::from_millis(20));
            } else {
                std::hint::spin_loop();
            }
            if now_ns() - t0 > timeout.as_nanos() as u64 {
                return None;
            }
        }
    }

    fn send(&self, t: Telemetry) {
        send(&self.publ, t);
        if let Some(n) = &self.notifier {
            let _ = n.notify();
        }
    }
}

/// The child: echoes every message until it has none for 2 s.
pub fn pong(args: PongArgs) -> Result<()> {
    let quiet = Duration::from_secs(2);
    match args.kind.as_str() {
        "iceoryx2-poll" | "iceoryx2-event" => {
            let e = iox(
                &args.prefix,
                "pong",
                "pong",
                "ping",
                args.kind == "iceoryx2-event",
            )?;
            println!("READY");
            while let Some(t) = e.recv(quiet) {
                e.send(t);
            }
        }
        "unix-socket" => {
            let path = std::env::temp_dir().join(format!("{}-pong.sock", args.prefix));
            let _ = std::fs::remove_file(&path);
            let s = std::os::unix::net::UnixDatagram::bind(&path)?;
            s.set_read_timeout(Some(quiet))?;
            println!("READY");
            let mut buf = [0u8; SIZE];
            while let Ok((n, from)) = s.recv_from(&mut buf) {
                if let Some(p) = from.as_pathname() {
                    let _ = s.send_to(&buf[..n], p);
                }
            }
            let _ = std::fs::remove_file(&path);
        }
        "udp" => {
            let s = std::net::UdpSocket::bind("127.0.0.1:0")?;
            s.set_read_timeout(Some(quiet))?;
            println!("READY {}", s.local_addr()?.port());
            let mut buf = [0u8; SIZE];
            while let Ok((n, from)) = s.recv_from(&mut buf) {
                let _ = s.send_to(&buf[..n], from);
            }
        }
        k => bail!("unknown transport {k}"),
    }
    Ok(())
}

/// Runs one transport for `seconds` at 1 kHz; the round-trip times, ns.
pub fn ping(kind: &str, seconds: f64) -> Result<Dist> {
    let prefix = format!("ahc-bench-{}-{kind}", std::process::id());
    let mut child = Command::new(std::env::current_exe()?)
        .args(["bench-pong", "--kind", kind, "--prefix", &prefix])
        .stdout(Stdio::piped())
        .spawn()?;
    let mut ready = String::new();
    BufReader::new(child.stdout.take().expect("piped")).read_line(&mut ready)?;
    if !ready.starts_with("READY") {
        bail!("bench-pong ({kind}) did not start");
    }
    let n = (seconds * 1000.0) as u64;
    let mut h = hist();
    let mut clock = Periodic::new(now_ns() + 20_000_000, 1_000_000, 0);
    let mut msg = Telemetry::default();
    let timeout = Duration::from_millis(100);
    match kind {
        "iceoryx2-poll" | "iceoryx2-event" => {
            let e = iox(&prefix, "ping", "ping", "pong", kind == "iceoryx2-event")?;
            // Wait for the child's ports.
            std::thread::sleep(Duration::from_millis(100));
            for k in 0..n {
                clock.wait();
                msg.seq = k;
                let t0 = now_ns();
                e.send(msg);
                if e.recv(timeout).is_some() {
                    h.saturating_record(now_ns() - t0);
                }
            }
        }
        "unix-socket" => {
            let me = std::env::temp_dir().join(format!("{prefix}-ping.sock"));
            let _ = std::fs::remove_file(&me);
            let s = std::os::unix::net::UnixDatagram::bind(&me)?;
            s.set_read_timeout(Some(timeout))?;
            let peer = std::env::temp_dir().join(format!("{prefix}-pong.sock"));
            let mut buf = [0u8; SIZE];
            for k in 0..n {
                clock.wait();
                let t0 = now_ns();
                s.send_to(&datagram(k), &peer)?;
                if s.recv(&mut buf).is_ok() {
                    h.saturating_record(now_ns() - t0);
                }
            }
            let _ = std::fs::remove_file(&me);
        }
        "udp" => {
            let port: u16 = ready
                .split_whitespace()
                .nth(1)
                .and_then(|p| p.parse().ok())
                .unwrap_or(0);
            let s = std::net::UdpSocket::bind("127.0.0.1:0")?;
            s.set_read_timeout(Some(timeout))?;
            s.connect(("127.0.0.1", port))?;
            let mut buf = [0u8; SIZE];
            for k in 0..n {
                clock.wait();
                let t0 = now_ns();
                s.send(&datagram(k))?;
                if s.recv(&mut buf).is_ok() {
                    h.saturating_record(now_ns() - t0);
                }
            }
        }
        _ => bail!("unknown transport {kind}"),
    }
    let _ = child.kill();
    let _ = child.wait();
    Ok(Dist {
        name: format!("transport round trip: {kind}"),
        h,
        overruns: None,
    })
}
