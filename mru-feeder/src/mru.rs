//! Heave from a motion reference unit: the receiver thread (UDP datagrams or stdin lines), the
//! replay of a recording, and the 1 kHz side that turns accepted fixes into samples.
//!
//! One telegram's way: received (receiver thread, `t_rx` = CLOCK_MONOTONIC at `recv`) → split
//! into lines → [`Decoder`] (format, checksum, ranges, unit status) → time-stamped (the last line
//! of a datagram at `t_rx`, earlier ones one estimated telegram interval apart before it) →
//! [`Validator`] (time order, duplicates, bursts, physical jumps) → [`Conditioning`] → a [`Fix`]
//! in a wait-free ring (rtrb) → the 1 kHz loop's [`Resampler`] (holdback interpolation,
//! Butterworth low-pass, quality) → `HeaveSample`. A dropped telegram is counted by kind in
//! [`Counters`] (atomics); [`report`] logs the counts once per kind per interval.

use ahc_config::{MruConfig, MruSource};
use ahc_mru::chain::Estimator;
pub use ahc_mru::intake::Counters;
use ahc_mru::intake::{Intake, MAX_LINE};
use ahc_mru::signal::{Fix, Resampled, SignalQuality};
use ahc_mru::{Reject, Replay};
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

/// Where the 1 kHz loop gets its fixes.
enum Feed {
    /// From a receiver thread.
    Live(rtrb::Consumer<Fix>),
    /// From a recording, released when the tick's time reaches a line's.
    Replay {
        replay: Arc<Replay>,
        next: usize,
        intake: Box<Intake>,
    },
}

/// The 1 kHz side of the MRU source.
pub struct MruHeave {
    feed: Feed,
    estimator: Estimator,
    pub counters: Arc<Counters>,
    /// Published with every sample, s.
    pub delay_s: f64,
}

impl MruHeave {
    /// Sets up the source; a live one starts its receiver thread (stamping relative to `t0_ns`).
    /// Every allocation happens here, none in [`MruHeave::tick`].
    pub fn start(
        cfg: &MruConfig,
        t0_ns: u64,
        stop: ahc_rt::StopFlag,
        launcher_stop: Arc<AtomicBool>,
    ) -> std::io::Result<Self> {
        let counters = Arc::new(Counters::new());
        let intake = intake(cfg, counters.clone());
        let feed = match &cfg.source {
            MruSource::File { replay, .. } => Feed::Replay {
                replay: replay.clone(),
                next: 0,
                intake: Box::new(intake),
            },
            MruSource::Udp(addr) => {
                let sock = std::net::UdpSocket::bind(addr)?;
                sock.set_read_timeout(Some(std::time::Duration::from_millis(100)))?;
                let (tx, rx) = rtrb::RingBuffer::new(QUEUE);
                std::thread::Builder::new()
                    .name("mru-udp".into())
                    .spawn(move || receive_udp(sock, t0_ns, intake, tx, stop))?;
                Feed::Live(rx)
            }
            MruSource::Stdin => {
                let (tx, rx) = rtrb::RingBuffer::new(QUEUE);
                std::thread::Builder::new()
                    .name("mru-stdin".into())
                    .spawn(move || receive_stdin(t0_ns, intake, tx, launcher_stop))?;
                Feed::Live(rx)
            }
        };
        Ok(Self {
            feed,
            estimator: Estimator::new(&cfg.estimator),
            counters,
            delay_s: cfg.estimator.delay_s(),
        })
    }

    /// Tick at `t_s` after t_0: takes in what has arrived, returns the sample. No allocation, no
    /// lock, no system call: the deadline of the feeder's 1 kHz phase holds.
    #[inline]
    pub fn tick(&mut self, t_s: f64) -> Resampled {
        match &mut self.feed {
            Feed::Live(rx) => {
                while let Ok(f) = rx.pop() {
                    self.estimator.push(f);
                }
            }
            Feed::Replay {
                replay,
                next,
                intake,
            } => {
                while let Some(l) = replay.lines.get(*next)
                    && l.t_s <= t_s
                {
                    *next += 1;
                    if let Some(f) = intake.accept(l.t_s, l.hash, l.decoded) {
                        self.estimator.push(f);
                    }
                }
            }
        }
        let s = self.estimator.sample(t_s);
        self.counters.quality.store(
            match s.quality {
                SignalQuality::Good => 0,
                SignalQuality::Degraded => 1,
                SignalQuality::Invalid => 2,
            },
            Relaxed,
        );
        s
    }
}

fn since_t0(t0_ns: u64) -> f64 {
    (ahc_rt::now_ns() as i64 - t0_ns as i64) as f64 * 1e-9
}

/// Hands a fix to the loop; a full ring (the loop has not run for a second) loses it, counted.
fn hand_over(tx: &mut rtrb::Producer<Fix>, f: Fix, c: &Counters) {
    if tx.push(f).is_err() {
        c.queue_full.fetch_add(1, Relaxed);
    }
}

fn receive_udp(
    sock: std::net::UdpSocket,
    t0_ns: u64,
    mut intake: Intake,
    mut tx: rtrb::Producer<Fix>,
    stop: ahc_rt::StopFlag,
) {
    let mut buf = [0u8; 65_536];
    let mut last_rx: Option<f64> = None;
    // Estimated telegram interval, s, for spacing the telegrams of one datagram.
    let mut interval = 0.05;
    let counters = intake.counters.clone();
    while !stop.is_set() {
        let n = match sock.recv(&mut buf) {
            Ok(n) => n,
            Err(e)
                if matches!(
                    e.kind(),
                    std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut
                ) =>
            {
                continue;
            }
            Err(_) => {
                intake.counters.count(Reject::Malformed);
                continue;
            }
        };
        let t_rx = since_t0(t0_ns);
        let lines: Vec<&[u8]> = telegrams(&buf[..n]).collect();
        let count = lines.len().max(1);
        if let Some(prev) = last_rx {
            let per = (t_rx - prev) / count as f64;
            interval = (0.9 * interval + 0.1 * per).clamp(1e-3, 1.0);
        }
        last_rx = Some(t_rx);
        for (j, line) in lines.iter().enumerate() {
            let t = t_rx - (count - 1 - j) as f64 * interval;
            if let Some(f) = intake.line(t, line) {
                hand_over(&mut tx, f, &counters);
            }
        }
    }
}

/// Lines of the launcher's standard input (forwarded after START), until it says `STOP`.
fn receive_stdin(
    t0_ns: u64,
    mut intake: Intake,
    mut tx: rtrb::Producer<Fix>,
    launcher_stop: Arc<AtomicBool>,
) {
    let counters = intake.counters.clone();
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
        if let Some(f) = intake.line(since_t0(t0_ns), &line) {
            hand_over(&mut tx, f, &counters);
        }
    }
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
                eprintln!("mru-feeder: heave signal {what}");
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
                    eprintln!(
                        "mru-feeder: dropped in the last {interval_s} s: {}{} (total {})",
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
        // The first telegram waits for a second that agrees (counted as unconfirmed).
        assert_eq!(i.line(-0.05, good.as_bytes()), None);
        let f = i.line(0.00, good.as_bytes()).unwrap();
        assert!((f.heave_m + 0.20).abs() < 1e-12 && !f.degraded);
        let cases: [(f64, String, Reject); 8] = [
            (
                0.05,
                "$PSXN,23,0.00,0.00,0.00,-0.10*00".into(),
                Reject::Checksum,
            ),
            (0.10, "garbage".into(), Reject::Malformed),
            (0.15, nmea("PSXN,23,0,0,0,NaN"), Reject::NotFinite),
            (0.20, nmea("PSXN,23,0,0,0,70.0"), Reject::OutOfRange),
            (0.25, nmea("PSXN,23,0,0,0,-1.5"), Reject::Outlier),
            (0.0005, good.clone(), Reject::Duplicate),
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
        assert_eq!(n[Reject::Unconfirmed.index()], 1);
        assert_eq!(c.total(), 13);
        assert!(totals(&c).contains("2 telegrams accepted, 13 dropped"));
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
