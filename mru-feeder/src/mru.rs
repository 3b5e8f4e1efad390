//! Heave from a motion reference unit: the receiver thread (UDP datagrams or stdin lines), the
//! replay of a recording, and the 1 kHz side that turns accepted fixes into samples.
//!
//! One telegram's way: received (receiver thread, `t_rx` = CLOCK_MONOTONIC at `recv`) → split
//! into lines → [`Decoder`] (format, checksum, ranges, unit status) → time-stamped (the last line
//! of a datagram at `t_rx`, earlier ones one estimated telegram interval apart before it) →
//! [`Validator`] (time order, duplicates, bursts, physical jumps) → [`Conditioning`] → a [`Fix`]
//! in a wait-free ring (rtrb, [`Ring`]) → the heave source task's estimator at 1 kHz
//! (`ahc_heave::source`, the code `ahc sim` runs) → `HeaveSample`. A dropped telegram is counted by kind in
//! [`Counters`] (atomics); [`report`] logs the counts once per kind per interval.

use ahc_config::{MruConfig, MruSource};
use ahc_heave::source::{Arrivals, LiveUnit, Sensor};
use ahc_mru::Reject;
use ahc_mru::chain::ReplayedUnit;
pub use ahc_mru::intake::Counters;
use ahc_mru::intake::{Intake, MAX_LINE};
use ahc_mru::log::TelegramLog;
use ahc_mru::signal::{Fix, SignalQuality};
use std::io::BufRead;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering::Relaxed};

/// Capacity of the receiver → loop ring: 1 s of 200 Hz telegrams plus margin.
const QUEUE: usize = 1024;

fn intake(cfg: &MruConfig, counters: Arc<Counters>) -> Intake {
    Intake::new(cfg.format, cfg.limits, cfg.conditioning, counters)
}

/// Splits a datagram into its telegrams: lines ended by LF (CR LF); blank ones skipped.
fn telegrams(buf: &[u8]) -> impl Iterator<Item = &[u8]> {
    buf.split(|&b| b == b'\n')
        .filter(|l| !l.iter().all(|b| b.is_ascii_whitespace()))
}

/// A live unit's fixes from its receiver thread: the consumer of the wait-free ring, read by the
/// heave source task at the tick each is due (`ahc_heave::source::Arrivals`).
pub struct Ring(rtrb::Consumer<Fix>);

impl Arrivals for Ring {
    fn oldest_s(&self) -> Option<f64> {
        self.0.peek().ok().map(|f| f.t_s)
    }

    fn take(&mut self) -> Option<Fix> {
        self.0.pop().ok()
    }
}

/// A real unit's receiver thread (UDP), and the flag that ends it (its log is then flushed).
/// A stdin receiver flushes every line and ends at the launcher's `STOP`: nothing to end here.
pub struct ReceiverThread(Option<(std::thread::JoinHandle<()>, Arc<AtomicBool>)>);

impl ReceiverThread {
    /// No thread to end (a recording, a stdin receiver, no unit).
    pub fn none() -> Self {
        Self(None)
    }

    /// Ends the UDP receiver (within its 100 ms read timeout), which flushes `mru.log`.
    pub fn finish(&mut self) {
        if let Some((h, quit)) = self.0.take() {
            quit.store(true, Relaxed);
            let _ = h.join();
        }
    }
}

/// Sets up a real unit (`[mru]`): the sensor of the heave source task and, live, its receiver
/// thread (stamping relative to `t0_ns`). A recording is replayed by the task itself, through
/// the chain `ahc sim` replays it with. Every allocation happens here, none at 1 kHz. A live
/// unit's telegrams are logged to `log` (`mru.log`), when given.
pub fn start(
    cfg: &MruConfig,
    t0_ns: u64,
    stop: ahc_rt::StopFlag,
    launcher_stop: Arc<AtomicBool>,
    log: Option<TelegramLog<std::fs::File>>,
    rt_core: Option<usize>,
) -> std::io::Result<(Sensor<Ring>, ReceiverThread)> {
    let counters = Arc::new(Counters::new());
    let receiver = Receiver {
        intake: intake(cfg, counters.clone()),
        log,
        next_flush: std::time::Instant::now(),
    };
    let live = |rx| {
        Sensor::Live(Box::new(LiveUnit::new(
            Ring(rx),
            &cfg.estimator,
            counters.clone(),
        )))
    };
    Ok(match &cfg.source {
        MruSource::File { replay, .. } => (
            Sensor::Replayed(Box::new(ReplayedUnit::new(
                replay.clone(),
                &cfg.receiver(),
                counters.clone(),
            ))),
            ReceiverThread::none(),
        ),
        MruSource::Udp(addr) => {
            let sock = std::net::UdpSocket::bind(addr)?;
            sock.set_read_timeout(Some(std::time::Duration::from_millis(100)))?;
            let (tx, rx) = rtrb::RingBuffer::new(QUEUE);
            let quit = Arc::new(AtomicBool::new(false));
            let q = quit.clone();
            let h = std::thread::Builder::new()
                .name("mru-udp".into())
                .spawn(move || {
                    demote("mru-udp", rt_core);
                    receive_udp(sock, t0_ns, receiver, tx, stop, q)
                })?;
            (live(rx), ReceiverThread(Some((h, quit))))
        }
        MruSource::Stdin => {
            let (tx, rx) = rtrb::RingBuffer::new(QUEUE);
            std::thread::Builder::new()
                .name("mru-stdin".into())
                .spawn(move || {
                    demote("mru-stdin", rt_core);
                    receive_stdin(t0_ns, receiver, tx, launcher_stop)
                })?;
            (live(rx), ReceiverThread::none())
        }
    })
}

/// The signal's quality for the reporter thread ([`report`]), as the 1 kHz loop saw it last.
#[inline]
pub fn store_quality(c: &Counters, q: SignalQuality) {
    let q = match q {
        SignalQuality::Good => 0,
        SignalQuality::Degraded => 1,
        SignalQuality::Invalid => 2,
    };
    c.quality.store(q, Relaxed);
}

/// A receiver runs at SCHED_OTHER off the feeder's core: a flood of datagrams must not delay
/// the 1 kHz loop (it would inherit the feeder's SCHED_FIFO and pinning).
fn demote(name: &str, rt_core: Option<usize>) {
    if let Err(e) = ahc_rt::demote_current_thread(rt_core) {
        ahc_log::warn!("the {name} thread stays real-time: {e}");
    }
}

fn since_t0(t0_ns: u64) -> f64 {
    (ahc_rt::now_ns() as i64 - t0_ns as i64) as f64 * 1e-9
}

/// The receiving thread's side of a live unit: what every telegram goes through before the ring.
struct Receiver {
    intake: Intake,
    log: Option<TelegramLog<std::fs::File>>,
    next_flush: std::time::Instant,
}

impl Receiver {
    /// A telegram that arrived `t` s after tick 0: logged, decoded, validated, handed to the loop
    /// (a full ring, the loop not having run for a second, loses it, counted). Its time is
    /// rounded to the microsecond, as `mru.log` keeps it, so that the replay uses the same.
    fn take(&mut self, t: f64, line: &[u8], tx: &mut rtrb::Producer<Fix>) {
        let t = ahc_mru::log::round_us(t);
        self.log_line(t, line);
        if let Some(f) = self.intake.line(t, line)
            && tx.push(f).is_err()
        {
            self.intake.counters.queue_full.fetch_add(1, Relaxed);
        }
    }

    /// Writes the telegram to `mru.log`, flushed about once a second. A failing log (a full
    /// disk) is given up, said once: the heave must not stop because the log cannot be written.
    fn log_line(&mut self, t: f64, line: &[u8]) {
        let Some(log) = &mut self.log else {
            return;
        };
        let now = std::time::Instant::now();
        let mut r = log.write(t, line);
        if r.is_ok() && now >= self.next_flush {
            self.next_flush = now + std::time::Duration::from_secs(1);
            r = log.flush();
        }
        if let Err(e) = r {
            ahc_log::warn!("mru.log: {e}: the telegrams are no longer logged");
            self.log = None;
        }
    }

    fn flush_log(&mut self) {
        if let Some(log) = &mut self.log
            && let Err(e) = log.flush()
        {
            ahc_log::warn!("mru.log: {e}: the telegrams are no longer logged");
            self.log = None;
        }
    }

    fn finish(&mut self) {
        self.flush_log();
    }
}

/// How long the unit's stream may be silent before another sender may take its place, s: the
/// estimator has declared the heave invalid by then (`timeout_s`, 0.5 s by default), and a unit
/// that restarts may come back from another port.
const UNIT_SILENT_S: f64 = 2.0;

/// What [`OneSender::admit`] made of a datagram.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Admit {
    /// From the unit.
    Unit,
    /// The first datagram: its sender is the unit from now on.
    Locked(std::net::SocketAddr),
    /// The unit was silent for long enough: this sender takes its place.
    Relocked { was: std::net::SocketAddr },
    /// From another sender: refused (`first_time`: the first from it, to be said once).
    Foreign { first_time: bool },
}

/// One unit, one stream (issue 25: a second stream 1 ms ahead of the genuine one won the burst
/// check, and the heave froze while the signal stayed "good"). The first sender is the unit;
/// another is refused and counted by address, unless the unit has been silent for `silent_s`.
struct OneSender {
    unit: Option<(std::net::SocketAddr, f64)>,
    silent_s: f64,
    /// Senders refused, with their datagram counts (the first [`Self::KEPT`] of them).
    foreign: Vec<(std::net::SocketAddr, u64)>,
}

impl OneSender {
    const KEPT: usize = 16;

    fn new(silent_s: f64) -> Self {
        Self {
            unit: None,
            silent_s,
            foreign: Vec::with_capacity(Self::KEPT),
        }
    }

    fn addr(&self) -> Option<std::net::SocketAddr> {
        self.unit.map(|(a, _)| a)
    }

    /// A datagram from `from` at `t_s` (s since t_0).
    fn admit(&mut self, from: std::net::SocketAddr, t_s: f64) -> Admit {
        match self.unit {
            None => {
                self.unit = Some((from, t_s));
                Admit::Locked(from)
            }
            Some((a, _)) if a == from => {
                self.unit = Some((a, t_s));
                Admit::Unit
            }
            Some((a, last)) if t_s - last >= self.silent_s => {
                self.unit = Some((from, t_s));
                Admit::Relocked { was: a }
            }
            Some(_) => {
                let seen = self.foreign.iter().position(|(f, _)| *f == from);
                match seen {
                    Some(i) => self.foreign[i].1 += 1,
                    None if self.foreign.len() < Self::KEPT => self.foreign.push((from, 1)),
                    None => {}
                }
                Admit::Foreign {
                    first_time: seen.is_none(),
                }
            }
        }
    }
}

fn receive_udp(
    sock: std::net::UdpSocket,
    t0_ns: u64,
    mut rx: Receiver,
    mut tx: rtrb::Producer<Fix>,
    stop: ahc_rt::StopFlag,
    quit: Arc<AtomicBool>,
) {
    let mut buf = [0u8; 65_536];
    let mut last_rx: Option<f64> = None;
    // Estimated telegram interval, s, for spacing the telegrams of one datagram.
    let mut interval = 0.05;
    let mut unit = OneSender::new(UNIT_SILENT_S);
    while !stop.is_set() && !quit.load(Relaxed) {
        let (n, from) = match sock.recv_from(&mut buf) {
            Ok(r) => r,
            Err(e)
                if matches!(
                    e.kind(),
                    std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut
                ) =>
            {
                // 100 ms without a datagram: what the log holds goes to disk.
                rx.flush_log();
                continue;
            }
            Err(_) => {
                rx.intake.counters.count(Reject::Malformed);
                continue;
            }
        };
        let t_rx = since_t0(t0_ns);
        match unit.admit(from, t_rx) {
            Admit::Unit => {}
            Admit::Locked(first) => ahc_log::info!("MRU stream from {first}: the unit"),
            Admit::Relocked { was } => {
                ahc_log::warn!("MRU stream now from {from}: {was} was silent for {UNIT_SILENT_S} s")
            }
            Admit::Foreign { first_time } => {
                rx.intake.counters.count(Reject::ForeignSender);
                if first_time {
                    ahc_log::warn!(
                        "datagrams from {from} refused: the unit streams from {} (one unit, one stream)",
                        unit.addr().map_or("?".into(), |a| a.to_string())
                    );
                }
                continue;
            }
        }
        let lines: Vec<&[u8]> = telegrams(&buf[..n]).collect();
        let count = lines.len().max(1);
        if let Some(prev) = last_rx {
            let per = (t_rx - prev) / count as f64;
            interval = (0.9 * interval + 0.1 * per).clamp(1e-3, 1.0);
        }
        last_rx = Some(t_rx);
        for (j, line) in lines.iter().enumerate() {
            rx.take(t_rx - (count - 1 - j) as f64 * interval, line, &mut tx);
        }
    }
    for (from, n) in &unit.foreign {
        ahc_log::warn!("{n} datagram(s) from {from} refused: not the unit's stream");
    }
    rx.finish();
}

/// Lines of the launcher's standard input (forwarded after START), until it says `STOP`.
fn receive_stdin(
    t0_ns: u64,
    mut rx: Receiver,
    mut tx: rtrb::Producer<Fix>,
    launcher_stop: Arc<AtomicBool>,
) {
    let mut line = Vec::with_capacity(MAX_LINE);
    let mut stdin = std::io::stdin().lock();
    loop {
        line.clear();
        match stdin.read_until(b'\n', &mut line) {
            Ok(0) | Err(_) => break,
            Ok(_) => {}
        }
        if line.trim_ascii() == b"STOP" {
            break;
        }
        rx.take(since_t0(t0_ns), &line, &mut tx);
        rx.flush_log();
    }
    rx.finish();
    launcher_stop.store(true, Relaxed);
}

/// Logs, every `interval_s`, the kinds of bad input seen since the last report (one line, each
/// kind once), and each change of the signal's quality (polled every 20 ms), until `done`.
pub fn report(
    counters: Arc<Counters>,
    interval_s: f64,
    timeout_s: f64,
    done: Arc<AtomicBool>,
) -> std::thread::JoinHandle<()> {
    std::thread::spawn(move || {
        demote("report", None);
        let mut last = counters.snapshot();
        let mut last_full = 0;
        let mut last_q = u32::MAX;
        let mut next = std::time::Instant::now() + std::time::Duration::from_secs_f64(interval_s);
        while !done.load(Relaxed) {
            let q = counters.quality.load(Relaxed);
            if q != last_q && q != u32::MAX {
                let what = match q {
                    0 => "good".to_string(),
                    1 => "degraded (held, settling or flagged by the unit)".to_string(),
                    _ => format!(
                        "INVALID: no usable telegram for {timeout_s} s; the controller treats heave as missing"
                    ),
                };
                ahc_log::warn!("heave signal {what}");
                last_q = q;
            }
            if std::time::Instant::now() >= next {
                next += std::time::Duration::from_secs_f64(interval_s);
                let now = counters.snapshot();
                let parts: Vec<String> = Reject::ALL
                    .iter()
                    .filter(|r| now[r.index()] > last[r.index()])
                    .map(|r| format!("{} {}", now[r.index()] - last[r.index()], r.name()))
                    .collect();
                let full = counters.queue_full.load(Relaxed);
                if !parts.is_empty() || full > last_full {
                    ahc_log::warn!(
                        "dropped in the last {interval_s} s: {}{} (total {})",
                        parts.join(", "),
                        if full > last_full {
                            format!(", {} lost to a full queue", full - last_full)
                        } else {
                            String::new()
                        },
                        counters.total()
                    );
                }
                last = now;
                last_full = full;
            }
            std::thread::sleep(std::time::Duration::from_millis(20));
        }
    })
}

/// The counts by kind as JSON (`mru.json` in the run folder).
pub fn totals_json(c: &Counters, delay_s: f64) -> String {
    let s = c.snapshot();
    let kinds: Vec<String> = Reject::ALL
        .iter()
        .map(|r| format!("\"{}\": {}", r.name(), s[r.index()]))
        .collect();
    format!(
        "{{\n  \"accepted\": {},\n  \"dropped\": {},\n  \"dropped_by_kind\": {{ {} }},\n  \"lost_to_full_queue\": {},\n  \"delay_s\": {delay_s}\n}}\n",
        c.accepted.load(Relaxed),
        c.total(),
        kinds.join(", "),
        c.queue_full.load(Relaxed)
    )
}

/// The counts by kind, for the closing line.
pub fn totals(c: &Counters) -> String {
    let s = c.snapshot();
    let parts: Vec<String> = Reject::ALL
        .iter()
        .filter(|r| s[r.index()] > 0)
        .map(|r| format!("{} {}", s[r.index()], r.name()))
        .collect();
    format!(
        "{} telegrams accepted, {} dropped{}",
        c.accepted.load(Relaxed),
        c.total(),
        if parts.is_empty() {
            String::new()
        } else {
            format!(" ({})", parts.join(", "))
        }
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_unit_one_stream() {
        let unit: std::net::SocketAddr = "10.0.0.5:4000".parse().unwrap();
        let other: std::net::SocketAddr = "10.0.0.9:4000".parse().unwrap();
        let again: std::net::SocketAddr = "10.0.0.5:4001".parse().unwrap();
        let mut s = OneSender::new(2.0);
        assert_eq!(s.admit(unit, 0.0), Admit::Locked(unit));
        assert_eq!(s.admit(other, 0.001), Admit::Foreign { first_time: true });
        assert_eq!(s.admit(unit, 0.05), Admit::Unit);
        assert_eq!(s.admit(other, 0.051), Admit::Foreign { first_time: false });
        // The unit silent for less than 2 s: still refused; for 2 s: the new stream is the unit.
        assert_eq!(s.admit(again, 2.0), Admit::Foreign { first_time: true });
        assert_eq!(s.admit(again, 2.1), Admit::Relocked { was: unit });
        assert_eq!(s.admit(unit, 2.2), Admit::Foreign { first_time: true });
        assert_eq!(s.foreign, vec![(other, 2), (again, 1), (unit, 1)]);
    }

    fn cfg(format: ahc_mru::signal::Format) -> MruConfig {
        MruConfig {
            source: MruSource::Stdin,
            format,
            conditioning: ahc_mru::signal::Conditioning {
                scale: 2.0,
                invert: true,
                offset_m: 0.0,
            },
            limits: MruConfig::DEFAULT_LIMITS,
            resample: MruConfig::DEFAULT_RESAMPLE,
            estimator: ahc_mru::chain::EstimatorConfig::Lowpass(MruConfig::DEFAULT_RESAMPLE),
            log_interval_s: 5.0,
            lever_arm: None,
        }
    }

    fn nmea(body: &str) -> String {
        format!("${body}*{:02X}", body.bytes().fold(0u8, |a, b| a ^ b))
    }

    /// Each kind of bad input is dropped and counted under its own name; good lines pass,
    /// conditioned (here ×2 and inverted).
    #[test]
    fn intake_counts_bad_input_by_kind() {
        let c = Arc::new(Counters::new());
        let mut i = intake(&cfg(ahc_mru::signal::Format::Auto), c.clone());
        let good = ahc_mru::format_psxn23(0.0, 0.0, 0.0, 0.10);
        // The first telegrams wait until three agree (counted as unconfirmed).
        assert_eq!(i.line(-0.10, good.as_bytes()), None);
        assert_eq!(i.line(-0.05, good.as_bytes()), None);
        let f = i.line(0.00, good.as_bytes()).unwrap();
        assert!((f.heave_m + 0.20).abs() < 1e-12 && !f.degraded);
        let cases: [(f64, String, Reject); 8] = [
            (0.0005, good.clone(), Reject::Duplicate),
            (
                0.05,
                "$PSXN,23,0.00,0.00,0.00,-0.10*00".into(),
                Reject::Checksum,
            ),
            (0.10, "garbage".into(), Reject::Malformed),
            (0.15, nmea("PSXN,23,0,0,0,NaN"), Reject::NotFinite),
            (0.20, nmea("PSXN,23,0,0,0,70.0"), Reject::OutOfRange),
            (0.25, nmea("PSXN,23,0,0,0,-1.5"), Reject::Outlier),
            (0.051, "x".repeat(600), Reject::Oversized),
            (0.30, ":000064 -0003X 0007 -0056".into(), Reject::Malformed),
        ];
        for (t, line, why) in &cases {
            let before = c.snapshot()[why.index()];
            assert_eq!(i.line(*t, line.as_bytes()), None, "{line}");
            assert_eq!(
                c.snapshot()[why.index()],
                before + 1,
                "{line}: {}",
                why.name()
            );
        }
        assert!(i.line(0.301, good.as_bytes()).is_some());
        assert_eq!(i.line(0.302, good.as_bytes()), None); // duplicate
        assert_eq!(i.line(0.3025, nmea("PSXN,23,0,0,0,-0.12").as_bytes()), None); // burst
        assert_eq!(i.line(0.25, good.as_bytes()), None); // time backwards
        i.line(0.35, nmea("PSXN,20,0,2,0,0").as_bytes());
        assert_eq!(i.line(0.40, good.as_bytes()), None); // the unit says invalid
        let n = c.snapshot();
        for r in [
            Reject::Checksum,
            Reject::NotFinite,
            Reject::OutOfRange,
            Reject::Outlier,
            Reject::Oversized,
            Reject::Burst,
            Reject::TimeBackwards,
            Reject::StatusInvalid,
        ] {
            assert_eq!(n[r.index()], 1, "{}", r.name());
        }
        assert_eq!(n[Reject::Malformed.index()], 2);
        assert_eq!(n[Reject::Duplicate.index()], 2);
        assert_eq!(c.accepted.load(Relaxed), 2);
        assert_eq!(n[Reject::Unconfirmed.index()], 2);
        assert_eq!(c.total(), 14);
        assert!(totals(&c).contains("2 telegrams accepted, 14 dropped"));
    }

    #[test]
    fn datagrams_split_into_telegrams() {
        let d = b":000064 -0003U 0007 -0056\r\n:000064 -0004U 0007 -0056\r\n\r\n";
        let t: Vec<_> = telegrams(d).collect();
        assert_eq!(t.len(), 2);
        assert_eq!(t[1], b":000064 -0004U 0007 -0056\r");
        assert_eq!(telegrams(b"$PSXN,23,0,0,0,0*00").count(), 1);
    }
}
