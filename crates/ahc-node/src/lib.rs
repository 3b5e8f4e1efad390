//! The scaffold of an AHC process: parse the common arguments, load and validate the whole run
//! configuration *before* any shared memory is touched, arrange to die with the launcher, and the
//! READY / START handshake on stdin/stdout with which `ahc run` starts the group on one clock.

use ahc_config::{ConfigError, Mode, Placement, ProcessName, RunConfig, RunPart, load_run};
use ahc_ipc::{Sub, Topic};
use ahc_rt::{StopFlag, now_ns};
use std::io::{BufRead, Write};
use std::path::PathBuf;

/// Control period, ns.
pub use ahc_task::{TICK_NS, TICK_S};

/// The arguments every process takes.
#[derive(clap::Args, Debug, Clone)]
pub struct ProcessArgs {
    /// Run configuration (names and paths in it are relative to its folder).
    #[arg(long, default_value = "config/default.toml")]
    pub config: PathBuf,
    /// iceoryx2 service prefix of the group (default: the configuration's, else "ahc").
    #[arg(long)]
    pub prefix: Option<String>,
    /// Default: the configuration's.
    #[arg(long, value_enum)]
    pub mode: Option<Mode>,
    /// Run folder (monitor).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// The launcher's pid: die with it.
    #[arg(long)]
    pub parent_pid: Option<u32>,
    /// Start on our own as soon as the group is connected (no launcher handshake).
    #[arg(long)]
    pub standalone: bool,
    /// Started again by the launcher after a failure, into a running group (t_0 in the past).
    #[arg(long)]
    pub restarted: bool,
    /// Print the built-in default run file (= config/default.toml without comments) and exit.
    #[arg(long)]
    pub print_default_config: bool,
}

#[derive(Debug, thiserror::Error)]
pub enum NodeError {
    #[error(transparent)]
    Config(#[from] ConfigError),
    #[error("the launcher is gone: {0}")]
    Launcher(String),
    #[error("stdin: expected \"START <t0_ns>\", got {0:?}")]
    Handshake(String),
    #[error(transparent)]
    Ipc(#[from] ahc_ipc::IpcError),
    #[error("signal handler: {0}")]
    Signal(std::io::Error),
    /// SIGTERM, SIGINT or SIGHUP came before the launcher said STOP: the process ended its loop
    /// and wrote what it had, and exits with an error status so that the launcher acts on the
    /// loss at once (issue 25: a child that stopped on a signal used to sit lingering, seen only
    /// by the 0.5 s heartbeat, and a monitor stopped this way left the group running unrecorded
    /// with exit status 0).
    #[error("stopped by a signal before the launcher said STOP")]
    Signalled,
}

/// A process's view of the run: its own part `R` of it ([`ahc_config::RunPart`]; the monitor's
/// is the whole [`RunConfig`]), its place in the group, and the launcher's arguments.
pub struct Context<R = RunConfig> {
    pub name: &'static str,
    pub run: R,
    /// Its place in the group; `None` for a process beside it (the remote bridge).
    pub placement: Option<Placement>,
    pub prefix: String,
    pub mode: Mode,
    pub out: PathBuf,
    pub stop: StopFlag,
    pub standalone: bool,
    /// Number of ticks in the run.
    pub ticks: u64,
    /// Started again into a running group (`--restarted`).
    pub restarted: bool,
    /// How long the group may take to connect, s (`connect_timeout_s`).
    pub connect_timeout_s: f64,
}

impl<R: RunPart> Context<R> {
    /// Loads and validates the whole run (and its mode), then keeps this process's part of it;
    /// no shared memory is touched yet.
    pub fn new(name: &'static str, args: &ProcessArgs) -> Result<Self, NodeError> {
        ahc_log::init(name);
        if args.print_default_config {
            print!("{}", ahc_config::default_toml(ahc_config::DefaultFile::Run));
            std::process::exit(0);
        }
        if !args.standalone {
            ahc_rt::die_with_parent(args.parent_pid)
                .map_err(|e| NodeError::Launcher(e.to_string()))?;
        }
        let stop = StopFlag::install().map_err(NodeError::Signal)?;
        let run = load_run(&args.config, TICK_S)?;
        let mode = args.mode.unwrap_or(run.mode);
        run.check_mode(mode)?;
        let prefix = args.prefix.clone().unwrap_or_else(|| {
            if run.prefix.is_empty() {
                "ahc".into()
            } else {
                run.prefix.clone()
            }
        });
        Ok(Self {
            name,
            placement: name.parse::<ProcessName>().ok().map(|p| run.placement(p)),
            prefix,
            mode,
            out: args.out.clone().unwrap_or_else(|| run.out.clone()),
            stop,
            standalone: args.standalone,
            ticks: (run.scenario.duration_s / TICK_S).round() as u64,
            restarted: args.restarted,
            connect_timeout_s: run.connect_timeout_s,
            run: R::part(run),
        })
    }
}

impl<R> Context<R> {
    /// This process's phase within the tick, ns (0 for one off the tick).
    pub fn phase_ns(&self) -> u64 {
        self.placement
            .as_ref()
            .and_then(|p| p.phase_ns)
            .unwrap_or(0)
    }

    /// The control law's CPU, which every helper thread keeps off.
    pub fn controller_core(&self) -> Option<usize> {
        self.placement.as_ref().and_then(|p| p.controller_core)
    }

    /// Waits until `connected` holds (every service of this process has its whole group), says
    /// READY to the launcher and returns the start time t_0 it answers with (CLOCK_MONOTONIC ns).
    pub fn handshake(
        &self,
        connected: impl FnMut() -> bool,
        describe: impl Fn() -> String,
    ) -> Result<u64, NodeError> {
        let timeout = std::time::Duration::from_secs_f64(self.connect_timeout_s);
        ahc_ipc::wait_until(self.name, timeout, connected, describe)?;
        if self.standalone {
            return Ok(now_ns() + 10 * TICK_NS);
        }
        let mut out = std::io::stdout().lock();
        writeln!(out, "READY")
            .and_then(|_| out.flush())
            .map_err(|e| NodeError::Launcher(e.to_string()))?;
        let mut line = String::new();
        std::io::stdin()
            .lock()
            .read_line(&mut line)
            .map_err(|e| NodeError::Launcher(e.to_string()))?;
        line.trim()
            .strip_prefix("START ")
            .and_then(|t| t.parse().ok())
            .ok_or(NodeError::Handshake(line.trim().to_string()))
    }

    /// After the last tick: stay on the services until the launcher says STOP (or closes stdin),
    /// so that the monitor can still read what this process published. `Err(Signalled)` if a
    /// signal stopped the process, before or while it lingered (then it does not wait).
    pub fn linger(&self) -> Result<(), NodeError> {
        if !self.standalone && !self.stop.is_set() {
            // stdin is read on a thread of its own: a signal does not interrupt the read (the
            // handler restarts it), so the wait watches the stop flag beside it.
            let (tx, rx) = std::sync::mpsc::channel();
            let _reader = std::thread::Builder::new()
                .name("ahc-linger".into())
                .spawn(move || {
                    let mut line = String::new();
                    let _ = std::io::stdin().lock().read_line(&mut line);
                    let _ = tx.send(());
                });
            while !self.stop.is_set() {
                match rx.recv_timeout(std::time::Duration::from_millis(20)) {
                    Err(std::sync::mpsc::RecvTimeoutError::Timeout) => {}
                    _ => break,
                }
            }
        }
        if self.stop.is_set() && !self.standalone {
            Err(NodeError::Signalled)
        } else {
            Ok(())
        }
    }

    /// The end of a process that has no lingering to do (the monitor: it ends the run):
    /// `Err(Signalled)` if a signal stopped it before the run's end.
    pub fn finished(&self) -> Result<(), NodeError> {
        if self.stop.is_set() && !self.standalone {
            Err(NodeError::Signalled)
        } else {
            Ok(())
        }
    }

    /// Applies this process's real-time settings ([`Placement::rt`]; realtime mode only);
    /// reports each failure once.
    pub fn apply_rt(&self) -> Option<ahc_rt::RtState> {
        let rt = self.placement.as_ref()?.rt.as_ref()?;
        if self.mode != Mode::Realtime {
            return None;
        }
        let st = ahc_rt::apply(rt);
        for f in &st.failures {
            ahc_log::warn!(
                "real-time setting not applied: {f}; running anyway, timing will be worse"
            );
        }
        Some(st)
    }

    /// Guards a step that iceoryx2 can get stuck in (node creation waiting on a dead node's lock,
    /// a service another process left half-created): if the guard is not dropped within
    /// `connect_timeout_s`, the process says what it was doing and exits with status 3 instead
    /// of hanging. The launcher reports the exit.
    pub fn watchdog(&self, what: &'static str) -> Watchdog {
        let (tx, rx) = std::sync::mpsc::channel::<()>();
        let timeout = std::time::Duration::from_secs_f64(self.connect_timeout_s);
        std::thread::spawn(move || {
            if let Err(std::sync::mpsc::RecvTimeoutError::Timeout) = rx.recv_timeout(timeout) {
                ahc_log::error!(
                    "{what} did not finish within {:.0} s: iceoryx2 is stuck on a leftover of a killed process; run `ahc clean` (or `ahc doctor`) and start again",
                    timeout.as_secs_f64()
                );
                std::process::exit(3);
            }
        });
        Watchdog(tx)
    }
}

/// See [`Context::watchdog`]; dropping it disarms it.
pub struct Watchdog(#[allow(dead_code)] std::sync::mpsc::Sender<()>);

/// Why a lockstep wait ended without the sample.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum WaitEnd {
    Stopped,
    /// No sample for `timeout`: the publisher is dead or hung.
    TimedOut,
    /// A later sample came first: tick `k` was lost.
    Gap(u64),
}

/// Realtime: the newest sample on `s` of tick `k` or before, a sample of a later tick kept in
/// `ahead` for its own tick (the newest such; one a tick ahead of another is dropped). A process
/// that wakes late at tick `k` can find its peer's sample of `k + 1` already published: used at
/// `k` it is a tick from the future, and at `k + 1` it came again as if nothing had moved, which
/// jolted the controller's observers (issue 27). Allocation-free.
#[inline]
pub fn latest_upto<T: Topic + HasSeq>(s: &Sub<T>, k: u64, ahead: &mut Option<T>) -> Option<T> {
    let mut newest = ahead.take_if(|a| a.seq() <= k);
    while let Ok(Some(sample)) = s.receive() {
        let x = *sample;
        if x.seq() <= k {
            newest = Some(x);
        } else {
            *ahead = Some(x);
        }
    }
    newest
}

/// Lockstep: waits for the sample of tick `k` on `s` (spinning briefly, then yielding the CPU to the
/// other processes of the group). Allocation-free.
#[inline]
pub fn wait_seq<T: Topic + HasSeq>(
    s: &Sub<T>,
    k: u64,
    stop: &StopFlag,
    timeout_ns: u64,
) -> Result<T, WaitEnd> {
    let mut spins = 0u32;
    let mut t0 = 0u64;
    loop {
        while let Some(v) = ahc_ipc::next(s) {
            match v.seq().cmp(&k) {
                std::cmp::Ordering::Equal => return Ok(v),
                std::cmp::Ordering::Less => continue,
                std::cmp::Ordering::Greater => return Err(WaitEnd::Gap(v.seq())),
            }
        }
        spins += 1;
        if spins < 64 {
            std::hint::spin_loop();
            continue;
        }
        std::thread::yield_now();
        if spins.is_multiple_of(256) {
            if stop.is_set() {
                return Err(WaitEnd::Stopped);
            }
            let now = now_ns();
            if t0 == 0 {
                t0 = now;
            } else if now - t0 > timeout_ns {
                return Err(WaitEnd::TimedOut);
            }
        }
    }
}

/// This process's id, read once: what its samples carry as `origin` (after a gap, samples of
/// another origin mean the peer was restarted). Read once so that the 1 kHz path makes no
/// `getpid` call.
pub fn origin() -> u32 {
    static PID: std::sync::OnceLock<u32> = std::sync::OnceLock::new();
    *PID.get_or_init(std::process::id)
}

pub use ahc_task::LOCKSTEP_TIMEOUT_NS;

/// Messages that carry a tick sequence number.
pub trait HasSeq {
    fn seq(&self) -> u64;
}

macro_rules! has_seq {
    ($($t:ty),*) => { $(impl HasSeq for $t { #[inline] fn seq(&self) -> u64 { self.seq } })* };
}
has_seq!(
    ahc_msg::HeaveSample,
    ahc_msg::TruthSample,
    ahc_msg::PlantSample,
    ahc_msg::ValveCommand,
    ahc_msg::Telemetry,
    ahc_msg::Progress
);

/// For the processes' own tests: runs `bin` on a run file with a bad key and checks that it is
/// refused, naming file, key and reason, before any shared memory is touched (no READY).
#[doc(hidden)]
pub fn assert_refuses_bad_config(bin: &str, config_dir: &std::path::Path) {
    let dir = std::env::temp_dir().join(format!(
        "ahc-badcfg-{}-{}",
        std::process::id(),
        std::path::Path::new(bin)
            .file_name()
            .and_then(|n| n.to_str())
            .unwrap_or("bin")
    ));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let cfg = config_dir.display();
    let text = std::fs::read_to_string(config_dir.join("default.toml"))
        .expect("default.toml")
        .replace(
            "scenario = \"vessel-head\"",
            &format!("scenario = \"{cfg}/scenarios/sine.toml\""),
        )
        .replace(
            "controller = \"adrc\"",
            &format!("controller = \"{cfg}/controllers/adrc.toml\""),
        )
        .replace(
            "plant = \"plant.toml\"",
            &format!("plant = \"{cfg}/plant.toml\""),
        )
        .replace("stale_ticks = 3 ", "stale_ticks = 0 ");
    let bad = dir.join("bad-run.toml");
    std::fs::write(&bad, text).expect("write");
    let o = std::process::Command::new(bin)
        .args([
            "--standalone",
            "--prefix",
            "ahc-test-never-created",
            "--config",
        ])
        .arg(&bad)
        .output()
        .expect("run the process");
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("bad-run.toml: stale_ticks: must be at least 1"),
        "{err}"
    );
    assert!(
        o.stdout.is_empty(),
        "no READY: {}",
        String::from_utf8_lossy(&o.stdout)
    );
}

/// A real-time loop's on/off condition (safe state, brake), set with atomics only and reported in
/// words by [`report_episodes`] from an ordinary thread: no I/O on the 1 kHz path.
#[derive(Debug, Default)]
pub struct Episode {
    on: std::sync::atomic::AtomicBool,
    tick: std::sync::atomic::AtomicU64,
    cause: std::sync::atomic::AtomicU32,
}

impl Episode {
    /// Records the condition at tick `k` (`cause` picks the message when it comes on).
    #[inline]
    pub fn set(&self, on: bool, k: u64, cause: u32) {
        use std::sync::atomic::Ordering::{Relaxed, Release};
        if self.on.load(Relaxed) != on {
            self.tick.store(k, Relaxed);
            self.cause.store(cause, Relaxed);
            self.on.store(on, Release);
        }
    }
}

/// Prints the first five episodes of `e` (polled every 5 ms; one shorter than that may go unseen
/// here, the monitor's record counts them all) until `done` is set. The thread runs at
/// SCHED_OTHER off `rt_core` (the controller's core).
pub fn report_episodes(
    e: std::sync::Arc<Episode>,
    done: std::sync::Arc<std::sync::atomic::AtomicBool>,
    on: fn(u32) -> &'static str,
    off: &'static str,
    rt_core: Option<usize>,
) -> std::thread::JoinHandle<()> {
    use std::sync::atomic::Ordering::{Acquire, Relaxed};
    std::thread::spawn(move || {
        // A reporter prints and wakes every 5 ms: it must not inherit the loop's SCHED_FIFO (and
        // a blocked stdout), nor share the controller's CPU.
        let _ = ahc_rt::demote_current_thread(rt_core);
        let (mut last, mut episodes) = (false, 0u32);
        while !done.load(Relaxed) {
            let now = e.on.load(Acquire);
            if now != last {
                last = now;
                episodes += u32::from(now);
                if episodes <= 5 {
                    let t = e.tick.load(Relaxed);
                    if now {
                        ahc_log::warn!("tick {t}: {}", on(e.cause.load(Relaxed)));
                    } else {
                        ahc_log::info!("tick {t}: {off}");
                    }
                }
            }
            std::thread::sleep(std::time::Duration::from_millis(5));
        }
    })
}
