//! `ahc run`: the four processes as one process group: the plan checked before anything is
//! created, the processes started and connected, started on one clock, supervised (deaths and
//! hangs by each process's policy), and the run's end. The remote bridge runs beside them.

mod heartbeat;
mod procs;
mod record;

use ahc_config::{Mode, RunConfig, load_run};
use anyhow::{Context, Result, bail};
use heartbeat::Heartbeat;
use procs::{
    Line, Proc, REMOTE_BRIDGE, RemoteBridge, Spawner, describe_status, poll_children,
    poll_children_all, say, signal_group, stop_group,
};
use std::io::BufRead;
use std::path::{Path, PathBuf};
use std::sync::mpsc;
use std::time::{Duration, Instant};

/// The processes, in the order they are started; the monitor first, whose successful exit ends
/// the run ([`MONITOR`]).
use ahc_config::PROCESSES;

/// The monitor's index in [`PROCESSES`].
const MONITOR: usize = 0;

#[derive(clap::Args)]
pub struct RunArgs {
    /// Run configuration (default: config/default.toml).
    pub config: Option<PathBuf>,
    /// "realtime" or "lockstep" (default: the configuration's).
    #[arg(long)]
    pub mode: Option<String>,
    /// Run folder (default: the configuration's `out`).
    #[arg(long, short)]
    pub out: Option<PathBuf>,
    /// iceoryx2 service prefix (default: the configuration's, else ahc-<pid>).
    #[arg(long)]
    pub prefix: Option<String>,
}

pub fn main(args: RunArgs) -> Result<()> {
    let plan = Plan::resolve(&args)?;
    // Before anything is created: the prefix is free, the run folder writable, the machine fit.
    let _claim = claim_prefix(&plan.prefix)?;
    plan.check()?;
    let stop = ahc_rt::StopFlag::install()?;
    plan.say();
    let mut group = Running::start(&plan)?;
    group.wait_connected(plan.run.connect_timeout_s + 5.0, &stop)?;
    let t0 = group.start_clock();
    group.forward_stdin(&plan.run);
    ahc_log::info!("all four connected; running (Ctrl-C stops)");
    let bridge = plan
        .run
        .remote
        .as_ref()
        .and_then(|_| RemoteBridge::start(&group.spawner, group.pgid));
    let outcome = group.supervise(&plan, t0, &stop, bridge)?;
    finish(&plan, &group, outcome)
}

/// What `ahc run` runs: the run file loaded and the command line applied.
struct Plan {
    run: RunConfig,
    mode: Mode,
    prefix: String,
    out: PathBuf,
    /// The run file, absolute (the processes start elsewhere), and the binaries' folder.
    cfg_abs: PathBuf,
    bin_dir: PathBuf,
}

impl Plan {
    fn resolve(args: &RunArgs) -> Result<Self> {
        let cfg_path = args
            .config
            .clone()
            .unwrap_or_else(|| crate::sim::config_dir(None).root.join("default.toml"));
        let run = load_run(&cfg_path, crate::sim::TICK_S)?;
        let mode = match args.mode.as_deref() {
            None => run.mode,
            Some("realtime") => Mode::Realtime,
            Some("lockstep") => Mode::Lockstep,
            Some(m) => bail!("--mode {m}: must be \"realtime\" or \"lockstep\""),
        };
        run.check_mode(mode)?;
        let prefix = args.prefix.clone().unwrap_or_else(|| {
            if run.prefix.is_empty() {
                format!("ahc-{}", std::process::id())
            } else {
                run.prefix.clone()
            }
        });
        let out = args.out.clone().unwrap_or_else(|| run.out.clone());
        let cfg_abs =
            std::fs::canonicalize(&cfg_path).with_context(|| cfg_path.display().to_string())?;
        let bin_dir = std::env::current_exe()?
            .parent()
            .map(Path::to_path_buf)
            .unwrap_or_default();
        Ok(Self {
            run,
            mode,
            prefix,
            out,
            cfg_abs,
            bin_dir,
        })
    }

    /// The run folder writable, shared memory free, iceoryx2's folder ours, the binaries built,
    /// what killed groups left behind removed.
    fn check(&self) -> Result<()> {
        probe_out(&self.out)?;
        check_shm()?;
        ahc_ipc::check_root_access().map_err(anyhow::Error::msg)?;
        let bridge_bin = self.run.remote.as_ref().map(|_| REMOTE_BRIDGE);
        for name in PROCESSES.iter().chain(&bridge_bin) {
            if !self.bin_dir.join(name).exists() {
                bail!(
                    "{} not found next to ahc: build the workspace first (cargo build --release)",
                    self.bin_dir.join(name).display()
                );
            }
        }
        // A previous group killed mid-run leaves its nodes (and, if killed while creating a
        // service, an unfinished service description) behind: remove them before creating ours.
        let left = ahc_ipc::scan_leftovers(true);
        if !left.is_empty() {
            ahc_log::info!("{}", crate::doctor::describe_leftovers(&left, true));
        }
        let _ = std::fs::remove_file(self.out.join("summary.json"));
        Ok(())
    }

    fn say(&self) {
        ahc_log::info!(
            "{} with {} for {:.0} s, {} mode, prefix {}",
            self.run.scenario.name,
            self.run.controller.name,
            self.run.scenario.duration_s,
            if self.mode == Mode::Realtime {
                "realtime"
            } else {
                "lockstep"
            },
            self.prefix
        );
    }
}

/// The group while it runs: its processes (in [`PROCESSES`] order), their process group, the
/// spawner that restarts them, and the lines they print.
struct Running {
    procs: Vec<Proc>,
    pgid: i32,
    spawner: Spawner,
    rx: mpsc::Receiver<Line>,
}

/// How the supervision ended.
#[derive(Default)]
struct Outcome {
    failure: Option<String>,
    signalled: bool,
    restarts: u32,
}

impl Running {
    /// Starts the four, the monitor first; on a failure the ones started are stopped.
    fn start(plan: &Plan) -> Result<Self> {
        let (tx, rx) = mpsc::channel();
        let mut g = Self {
            procs: Vec::new(),
            pgid: 0,
            spawner: Spawner {
                bin_dir: plan.bin_dir.clone(),
                cfg: plan.cfg_abs.clone(),
                prefix: plan.prefix.clone(),
                mode: plan.mode,
                out: plan.out.clone(),
                tx,
            },
            rx,
        };
        for (i, name) in PROCESSES.iter().enumerate() {
            match g.spawner.spawn(i, name, g.pgid, false) {
                Ok(p) => {
                    if g.pgid == 0 {
                        g.pgid = p.child.id() as i32;
                    }
                    g.procs.push(p);
                }
                Err(e) => {
                    stop_group(g.pgid, &mut g.procs);
                    return Err(e);
                }
            }
        }
        Ok(g)
    }

    /// Until every process has its services connected (READY), `timeout_s` at most.
    fn wait_connected(&mut self, timeout_s: f64, stop: &ahc_rt::StopFlag) -> Result<()> {
        let deadline = Instant::now() + Duration::from_secs_f64(timeout_s);
        let mut ready = [false; PROCESSES.len()];
        while !ready.iter().all(|&r| r) {
            let why = if let Some(failure) = poll_children(&mut self.procs) {
                Some(format!("{failure} before the group was connected"))
            } else if stop.is_set() {
                Some("interrupted while starting".into())
            } else if Instant::now() > deadline {
                Some(format!(
                    "the processes did not connect within {timeout_s:.0} s"
                ))
            } else {
                None
            };
            if let Some(why) = why {
                stop_group(self.pgid, &mut self.procs);
                bail!("{why}");
            }
            match self.rx.recv_timeout(Duration::from_millis(5)) {
                Ok(Line::Ready(i)) => ready[i] = true,
                Ok(Line::Text(i, t)) => println!("[{}] {t}", PROCESSES[i]),
                _ => {}
            }
        }
        Ok(())
    }

    /// t_0, 100 ms from now, sent to every process (CLOCK_MONOTONIC ns).
    fn start_clock(&mut self) -> u64 {
        let t0 = ahc_rt::now_ns() + 100_000_000;
        for p in &mut self.procs {
            if let Some(s) = &p.stdin {
                say(s, &format!("START {t0}"));
            }
        }
        t0
    }

    /// `[mru] source = "stdin"`: this terminal's (or pipe's) lines go to the feeder as they come.
    fn forward_stdin(&self, run: &RunConfig) {
        if matches!(
            run.mru.as_ref().map(|m| &m.source),
            Some(ahc_config::MruSource::Stdin)
        ) && let Some(feeder) = self.procs.iter().find(|p| p.name == "mru-feeder")
            && let Some(s) = feeder.stdin.clone()
        {
            std::thread::spawn(move || {
                for line in std::io::stdin().lock().lines().map_while(Result::ok) {
                    say(&s, &line);
                }
            });
        }
    }

    /// Watches the group until it ends (the monitor done and the others released), fails (by a
    /// process's policy) or is interrupted; then stops the bridge, and on a failure the group.
    fn supervise(
        &mut self,
        plan: &Plan,
        t0: u64,
        stop: &ahc_rt::StopFlag,
        mut bridge: Option<RemoteBridge>,
    ) -> Result<Outcome> {
        let run = &plan.run;
        let ticks = (run.scenario.duration_s / crate::sim::TICK_S).round() as u64;
        let mut hb = Heartbeat::new(&plan.prefix, t0, run.heartbeat_timeout_s, ticks)?;
        let mut o = Outcome::default();
        loop {
            self.take_lines(t0, &mut hb);
            if let Err(e) = self.restart_due(&mut hb, run, o.signalled) {
                o.failure = Some(format!("{e:#}"));
                break;
            }
            if stop.is_set() && !o.signalled {
                o.signalled = true;
                ahc_log::warn!("interrupted: stopping the group");
                signal_group(self.pgid, libc::SIGTERM);
            }
            let running = !o.signalled && self.procs[MONITOR].status.is_none();
            for (i, f) in self.losses(&mut hb, o.signalled) {
                self.apply_policy(run, (i, f), running, &mut hb, &mut o);
            }
            if o.failure.is_some() {
                break;
            }
            if self.procs[MONITOR].status.is_some_and(|s| s.success()) {
                // The monitor has written the run folder: release the others.
                for p in &mut self.procs {
                    if let Some(s) = p.stdin.take() {
                        say(&s, "STOP");
                    }
                }
            }
            if self.procs.iter().all(|p| p.status.is_some()) {
                break;
            }
            if let Some(b) = &mut bridge {
                b.check();
            }
            std::thread::sleep(Duration::from_millis(2));
        }
        if let Some(b) = bridge {
            b.stop();
        }
        if let Some(f) = &o.failure {
            ahc_log::warn!("{f}: stopping the group");
            // Give the survivors a moment to see the loss and reach their safe state, and the
            // monitor to record it, before they are asked to stop.
            std::thread::sleep(Duration::from_millis(300));
            stop_group(self.pgid, &mut self.procs);
        }
        Ok(o)
    }

    /// The children's lines: printed, or a restarted process's READY (it joins on the original
    /// clock).
    fn take_lines(&mut self, t0: u64, hb: &mut Heartbeat) {
        while let Ok(l) = self.rx.try_recv() {
            match l {
                Line::Text(i, t) => println!("[{}] {t}", PROCESSES[i]),
                Line::Ready(i) if self.procs[i].awaiting_ready => {
                    self.procs[i].awaiting_ready = false;
                    if let Some(s) = &self.procs[i].stdin {
                        say(s, &format!("START {t0}"));
                    }
                    hb.grace(i, ahc_rt::now_ns() + 1_000_000_000);
                    ahc_log::info!("{} is back in the group", PROCESSES[i]);
                }
                _ => {}
            }
        }
    }

    /// Starts again the processes whose restart is due.
    fn restart_due(&mut self, hb: &mut Heartbeat, run: &RunConfig, signalled: bool) -> Result<()> {
        for i in 0..self.procs.len() {
            if self.procs[i]
                .restart_at
                .is_some_and(|t| Instant::now() >= t)
                && !signalled
                && self.procs[MONITOR].status.is_none()
            {
                let (restarts, name) = (self.procs[i].restarts, self.procs[i].name);
                let mut p = self.spawner.spawn(i, name, self.pgid, true)?;
                p.restarts = restarts;
                hb.grace(i, ahc_rt::now_ns() + restart_grace_ns(run));
                self.procs[i] = p;
            }
        }
        Ok(())
    }

    /// The processes lost since the last look: dead, or hung (then killed here: a hung process
    /// cannot stop itself cleanly, and must not wake up and publish stale ticks into the record).
    fn losses(&mut self, hb: &mut Heartbeat, signalled: bool) -> Vec<(usize, String)> {
        let mut lost = poll_children_all(&mut self.procs);
        if lost.is_empty()
            && !signalled
            && let Some((i, f)) = hb.check(&self.procs)
        {
            // SAFETY: plain syscall on our own child.
            unsafe { libc::kill(self.procs[i].child.id() as i32, libc::SIGKILL) };
            self.procs[i].status = self.procs[i].child.wait().ok();
            lost.push((i, format!("{f}; killed it")));
        }
        lost
    }

    /// Process i lost (`f` says how): restarted after its back-off if its policy and its count
    /// allow and the group still runs, else the group's failure.
    fn apply_policy(
        &mut self,
        run: &RunConfig,
        (i, f): (usize, String),
        running: bool,
        hb: &mut Heartbeat,
        o: &mut Outcome,
    ) {
        let p = &mut self.procs[i];
        match run.supervision_of(PROCESSES[i]) {
            ahc_config::Supervision::Restart {
                max_restarts,
                backoff_s,
            } if running && p.restarts < max_restarts => {
                let wait = backoff_s * f64::from(1u32 << p.restarts.min(16));
                p.restarts += 1;
                o.restarts += 1;
                p.restart_at = Some(Instant::now() + Duration::from_secs_f64(wait));
                hb.grace(
                    i,
                    ahc_rt::now_ns() + (wait * 1e9) as u64 + restart_grace_ns(run),
                );
                ahc_log::warn!(
                    "{f}: restarting it in {wait:.2} s (restart {} of {max_restarts}); the others hold their safe state",
                    p.restarts
                );
            }
            ahc_config::Supervision::Restart { max_restarts, .. } if running => {
                o.failure
                    .get_or_insert(format!("{f}, after {max_restarts} restart(s)"));
            }
            _ => {
                o.failure.get_or_insert(f);
            }
        }
    }
}

/// How long a restarted process may take to create its node and join, ns.
fn restart_grace_ns(run: &RunConfig) -> u64 {
    ((run.connect_timeout_s + 1.0) * 1e9) as u64
}

/// The run's end: each process's status, the record salvaged if the monitor died, the headline
/// and the report page, and the launcher's own result.
fn finish(plan: &Plan, g: &Running, o: Outcome) -> Result<()> {
    for p in &g.procs {
        let s = p.status.map_or("?".into(), describe_status);
        let r = if p.restarts > 0 {
            format!(" (restarted {} time(s))", p.restarts)
        } else {
            String::new()
        };
        ahc_log::info!("{} {s}{r}", p.name);
    }
    if o.restarts > 0 {
        ahc_log::info!("{} restart(s) during the run", o.restarts);
    }
    let out = &plan.out;
    if g.procs[MONITOR].status.is_some_and(|s| !s.success()) {
        // The monitor died: keep what it had flushed (at most a second old), marked incomplete.
        let why = o.failure.as_deref().unwrap_or("the monitor failed");
        match record::salvage_record(out, why) {
            Ok(msg) => ahc_log::info!("{msg}"),
            Err(e) => ahc_log::warn!("the record could not be salvaged: {e:#}"),
        }
    }
    let summary_path = out.join("summary.json");
    match std::fs::read_to_string(&summary_path) {
        Ok(text) => {
            record::print_headline(&text, out);
            crate::report::write_and_say(out);
        }
        Err(_) => ahc_log::warn!(
            "no summary was written ({} missing)",
            summary_path.display()
        ),
    }
    match o.failure {
        Some(f) => bail!("{f}"),
        None if o.signalled => bail!("interrupted"),
        None if g
            .procs
            .iter()
            .all(|p| p.status.is_some_and(|s| s.success())) =>
        {
            Ok(())
        }
        None => bail!("a process of the group failed (see above)"),
    }
}

/// One group per prefix: the launcher holds an exclusive lock on `/tmp/ahc-<prefix>.lock` (with
/// its pid inside) for its lifetime; the kernel releases it when the launcher dies, however it
/// dies. A second launcher with the same prefix is refused before it creates anything, naming
/// the first; so is a prefix whose control service already exists (a group started otherwise).
fn claim_prefix(prefix: &str) -> Result<PrefixClaim> {
    use std::io::{Read, Seek, Write};
    use std::os::unix::io::AsRawFd;
    if prefix.is_empty()
        || prefix.len() > ahc_config::MAX_PREFIX_LEN
        || !prefix
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_')
    {
        bail!(
            "--prefix '{prefix}': letters, digits, '-' and '_' only, 1 to {} of them",
            ahc_config::MAX_PREFIX_LEN
        );
    }
    let path = std::env::temp_dir().join(format!("ahc-{prefix}.lock"));
    let mut f = std::fs::OpenOptions::new()
        .read(true)
        .write(true)
        .create(true)
        .truncate(false)
        .open(&path)
        .or_else(|_| std::fs::File::open(&path))
        .with_context(|| format!("opening {}", path.display()))?;
    // SAFETY: plain syscall on an open descriptor.
    if unsafe { libc::flock(f.as_raw_fd(), libc::LOCK_EX | libc::LOCK_NB) } != 0 {
        let mut pid = String::new();
        let _ = f.read_to_string(&mut pid);
        bail!(
            "prefix '{prefix}' is in use by a running group (launcher pid {}; {}): choose another --prefix, or stop that group",
            pid.trim(),
            path.display()
        );
    }
    ahc_ipc::cleanup_dead_nodes();
    if ahc_ipc::running_groups().iter().any(|g| g == prefix) {
        bail!("prefix '{prefix}' is in use: a group's control service exists under it");
    }
    let _ = f.set_len(0);
    let _ = f.rewind();
    let _ = write!(f, "{}", std::process::id());
    Ok(PrefixClaim { _file: f, path })
}

/// The held lock of [`claim_prefix`]; its file is removed when the launcher ends normally (after
/// a kill the lock is released by the kernel and the file is reused).
struct PrefixClaim {
    _file: std::fs::File,
    path: PathBuf,
}

impl Drop for PrefixClaim {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.path);
    }
}

/// What a group maps in `/dev/shm` (measured: about 2.4 MB touched, 30 files, for the default
/// run), with room to spare; less free space than this is refused before start, instead of a
/// process dying of SIGBUS when a page of a full tmpfs is first touched.
const SHM_NEEDED_BYTES: u64 = 16 << 20;

fn check_shm() -> Result<()> {
    let path = std::ffi::CString::new("/dev/shm").unwrap_or_default();
    // SAFETY: statvfs fills the struct we own; a zeroed one is a valid argument.
    let mut st: libc::statvfs = unsafe { std::mem::zeroed() };
    if unsafe { libc::statvfs(path.as_ptr(), &mut st) } != 0 {
        return Ok(()); // no /dev/shm to check (iceoryx2 will say what it misses)
    }
    let free = st.f_bavail as u64 * st.f_frsize as u64;
    if free < SHM_NEEDED_BYTES {
        bail!(
            "/dev/shm has {:.1} MB free; a group maps about 3 MB of shared memory and this launcher asks for {} MB free (a full tmpfs kills a process with SIGBUS when it first touches a page): free it (`ahc clean`, or remove what fills it)",
            free as f64 / 1e6,
            SHM_NEEDED_BYTES >> 20
        );
    }
    Ok(())
}

/// The run folder can be written: created, a probe file written and removed, before any process
/// starts (an unwritable folder found by the monitor only after start-up left dead nodes behind).
fn probe_out(out: &Path) -> Result<()> {
    let probe = out.join(format!(".ahc-probe-{}", std::process::id()));
    std::fs::create_dir_all(out)
        .and_then(|()| std::fs::write(&probe, b"probe"))
        .and_then(|()| std::fs::remove_file(&probe))
        .with_context(|| format!("the run folder {} cannot be written", out.display()))
}
