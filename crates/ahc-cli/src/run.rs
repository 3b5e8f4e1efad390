//! `ahc run`: the four processes as one process group.

use ahc_config::{Mode, load_run};
use anyhow::{Context, Result, bail};
use std::io::{BufRead, BufReader, Write};
use std::os::unix::process::{CommandExt, ExitStatusExt};
use std::path::{Path, PathBuf};
use std::process::{Child, ChildStdin, Command, ExitStatus, Stdio};
use std::sync::{Arc, Mutex, mpsc};
use std::time::{Duration, Instant};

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

/// The processes, in the order they are started. The monitor's successful exit ends the run.
use ahc_config::PROCESSES;

struct Proc {
    name: &'static str,
    /// Restarts so far, when the next is due, and whether a restarted one still owes its READY.
    restarts: u32,
    restart_at: Option<Instant>,
    awaiting_ready: bool,
    child: Child,
    /// Shared with the stdin forwarder when the feeder reads telegrams from it.
    stdin: Option<Arc<Mutex<ChildStdin>>>,
    status: Option<ExitStatus>,
}

/// Starts the processes of the group (and restarts them) with the same arguments.
struct Spawner {
    bin_dir: PathBuf,
    cfg: PathBuf,
    prefix: String,
    mode: Mode,
    out: PathBuf,
    tx: mpsc::Sender<Line>,
}

impl Spawner {
    fn spawn(&self, i: usize, name: &'static str, pgid: i32, restarted: bool) -> Result<Proc> {
        let mut cmd = Command::new(self.bin_dir.join(name));
        cmd.arg("--config")
            .arg(&self.cfg)
            .args([
                "--prefix",
                &self.prefix,
                "--mode",
                if self.mode == Mode::Realtime {
                    "realtime"
                } else {
                    "lockstep"
                },
            ])
            .arg("--out")
            .arg(&self.out)
            .args(["--parent-pid", &std::process::id().to_string()])
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::inherit())
            .process_group(pgid);
        if restarted {
            cmd.arg("--restarted");
        }
        let mut child = cmd.spawn().with_context(|| format!("starting {name}"))?;
        let stdout = child.stdout.take().expect("piped");
        let tx = self.tx.clone();
        std::thread::spawn(move || {
            for line in BufReader::new(stdout).lines() {
                let Ok(line) = line else { break };
                let msg = if line == "READY" {
                    Line::Ready(i)
                } else {
                    Line::Text(i, line)
                };
                if tx.send(msg).is_err() {
                    return;
                }
            }
            let _ = tx.send(Line::Closed);
        });
        ahc_log::info!(
            "{} {name} (pid {})",
            if restarted { "restarted" } else { "started" },
            child.id()
        );
        Ok(Proc {
            name,
            restarts: 0,
            restart_at: None,
            awaiting_ready: restarted,
            stdin: child.stdin.take().map(|s| Arc::new(Mutex::new(s))),
            child,
            status: None,
        })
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

enum Line {
    Ready(usize),
    Text(usize, String),
    Closed,
}

pub fn main(args: RunArgs) -> Result<()> {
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
    // Before anything is created: the prefix is free, the run folder writable.
    let _claim = claim_prefix(&prefix)?;
    probe_out(&out)?;
    check_shm()?;
    ahc_ipc::check_root_access().map_err(anyhow::Error::msg)?;
    let cfg_abs =
        std::fs::canonicalize(&cfg_path).with_context(|| cfg_path.display().to_string())?;
    let bin_dir = std::env::current_exe()?
        .parent()
        .map(Path::to_path_buf)
        .unwrap_or_default();
    for name in PROCESSES {
        if !bin_dir.join(name).exists() {
            bail!(
                "{} not found next to ahc: build the workspace first (cargo build --release)",
                bin_dir.join(name).display()
            );
        }
    }
    // A previous group killed mid-run leaves its nodes (and, if killed while creating a service,
    // an unfinished service description) behind: remove them before creating ours.
    let left = ahc_ipc::scan_leftovers(true);
    if !left.is_empty() {
        ahc_log::info!("{}", crate::doctor::describe_leftovers(&left, true));
    }
    let _ = std::fs::remove_file(out.join("summary.json"));
    let stop = ahc_rt::StopFlag::install()?;
    ahc_log::info!(
        "{} with {} for {:.0} s, {} mode, prefix {prefix}",
        run.scenario.name,
        run.controller.name,
        run.scenario.duration_s,
        if mode == Mode::Realtime {
            "realtime"
        } else {
            "lockstep"
        }
    );

    let (tx, rx) = mpsc::channel();
    let mut procs: Vec<Proc> = Vec::new();
    let mut pgid: i32 = 0;
    let spawner = Spawner {
        bin_dir: bin_dir.clone(),
        cfg: cfg_abs.clone(),
        prefix: prefix.clone(),
        mode,
        out: out.clone(),
        tx: tx.clone(),
    };
    for (i, name) in PROCESSES.iter().enumerate() {
        match spawner.spawn(i, name, pgid, false) {
            Ok(p) => {
                if pgid == 0 {
                    pgid = p.child.id() as i32;
                }
                procs.push(p);
            }
            Err(e) => {
                stop_group(pgid, &mut procs);
                return Err(e);
            }
        }
    }

    // Wait until every process has its services connected.
    let deadline = Instant::now() + Duration::from_secs_f64(run.connect_timeout_s + 5.0);
    let mut ready = [false; 4];
    while !ready.iter().all(|&r| r) {
        if let Some(failure) = poll_children(&mut procs) {
            stop_group(pgid, &mut procs);
            bail!("{failure} before the group was connected");
        }
        if stop.is_set() {
            stop_group(pgid, &mut procs);
            bail!("interrupted while starting");
        }
        if Instant::now() > deadline {
            stop_group(pgid, &mut procs);
            bail!(
                "the processes did not connect within {:.0} s",
                run.connect_timeout_s + 5.0
            );
        }
        match rx.recv_timeout(Duration::from_millis(5)) {
            Ok(Line::Ready(i)) => ready[i] = true,
            Ok(Line::Text(i, t)) => println!("[{}] {t}", PROCESSES[i]),
            _ => {}
        }
    }
    let t0 = ahc_rt::now_ns() + 100_000_000;
    for p in &mut procs {
        if let Some(s) = &p.stdin {
            say(s, &format!("START {t0}"));
        }
    }
    if matches!(
        run.mru.as_ref().map(|m| &m.source),
        Some(ahc_config::MruSource::Stdin)
    ) && let Some(feeder) = procs.iter().find(|p| p.name == "mru-feeder")
        && let Some(s) = feeder.stdin.clone()
    {
        // `[mru] source = "stdin"`: this terminal's (or pipe's) lines go to the feeder as they come.
        std::thread::spawn(move || {
            for line in std::io::stdin().lock().lines().map_while(Result::ok) {
                say(&s, &line);
            }
        });
    }
    ahc_log::info!("all four connected; running (Ctrl-C stops)");
    let ticks = (run.scenario.duration_s / crate::sim::TICK_S).round() as u64;
    let mut heartbeat = Heartbeat::new(&prefix, t0, run.heartbeat_timeout_s, ticks)?;
    // A restarted process may take this long to create its node and join, ns.
    let restart_grace_ns = ((run.connect_timeout_s + 1.0) * 1e9) as u64;

    let mut failure: Option<String> = None;
    let mut signalled = false;
    let mut restarts_done = 0u32;
    loop {
        while let Ok(l) = rx.try_recv() {
            match l {
                Line::Text(i, t) => println!("[{}] {t}", PROCESSES[i]),
                Line::Ready(i) if procs[i].awaiting_ready => {
                    // A restarted process joins the running group on the original clock.
                    procs[i].awaiting_ready = false;
                    if let Some(s) = &procs[i].stdin {
                        say(s, &format!("START {t0}"));
                    }
                    heartbeat.grace(i, ahc_rt::now_ns() + 1_000_000_000);
                    ahc_log::info!("{} is back in the group", PROCESSES[i]);
                }
                _ => {}
            }
        }
        // Restarts that are due.
        for i in 0..procs.len() {
            if procs[i].restart_at.is_some_and(|t| Instant::now() >= t)
                && !signalled
                && procs[0].status.is_none()
            {
                let (restarts, name) = (procs[i].restarts, procs[i].name);
                match spawner.spawn(i, name, pgid, true) {
                    Ok(mut p) => {
                        p.restarts = restarts;
                        heartbeat.grace(i, ahc_rt::now_ns() + restart_grace_ns);
                        procs[i] = p;
                    }
                    Err(e) => {
                        failure = Some(format!("{e:#}"));
                        break;
                    }
                }
            }
        }
        if failure.is_some() {
            break;
        }
        if stop.is_set() && !signalled {
            signalled = true;
            ahc_log::warn!("interrupted: stopping the group");
            signal_group(pgid, libc::SIGTERM);
        }
        // A death (or a hang, which is ended here) goes by the process's supervision policy.
        let mut lost = poll_children_all(&mut procs);
        if lost.is_empty()
            && !signalled
            && let Some((i, f)) = heartbeat.check(&procs)
        {
            // A hung process cannot stop itself cleanly: end it, so that it does not wake up and
            // publish stale ticks into the record.
            // SAFETY: plain syscall on our own child.
            unsafe { libc::kill(procs[i].child.id() as i32, libc::SIGKILL) };
            procs[i].status = procs[i].child.wait().ok();
            lost.push((i, format!("{f}; killed it")));
        }
        let running = !signalled && procs[0].status.is_none();
        for (i, f) in lost {
            match run.supervision_of(PROCESSES[i]) {
                ahc_config::Supervision::Restart {
                    max_restarts,
                    backoff_s,
                } if running && procs[i].restarts < max_restarts => {
                    let wait = backoff_s * f64::from(1u32 << procs[i].restarts.min(16));
                    procs[i].restarts += 1;
                    restarts_done += 1;
                    procs[i].restart_at = Some(Instant::now() + Duration::from_secs_f64(wait));
                    heartbeat.grace(i, ahc_rt::now_ns() + (wait * 1e9) as u64 + restart_grace_ns);
                    ahc_log::warn!(
                        "{f}: restarting it in {wait:.2} s (restart {} of {max_restarts}); the others hold their safe state",
                        procs[i].restarts
                    );
                }
                ahc_config::Supervision::Restart { max_restarts, .. } if running => {
                    failure.get_or_insert(format!("{f}, after {max_restarts} restart(s)"));
                }
                _ => {
                    failure.get_or_insert(f);
                }
            }
        }
        if failure.is_some() {
            break;
        }
        if procs[0].status.is_some_and(|s| s.success()) {
            // The monitor has written the run folder: release the others.
            for p in &mut procs {
                if let Some(s) = p.stdin.take() {
                    say(&s, "STOP");
                }
            }
        }
        if procs.iter().all(|p| p.status.is_some()) {
            break;
        }
        std::thread::sleep(Duration::from_millis(2));
    }
    if let Some(f) = &failure {
        ahc_log::warn!("{f}: stopping the group");
        // Give the survivors a moment to see the loss and reach their safe state, and the monitor
        // to record it, before they are asked to stop.
        std::thread::sleep(Duration::from_millis(300));
        stop_group(pgid, &mut procs);
    }
    for p in &procs {
        let s = p.status.map_or("?".into(), describe_status);
        let r = if p.restarts > 0 {
            format!(" (restarted {} time(s))", p.restarts)
        } else {
            String::new()
        };
        ahc_log::info!("{} {s}{r}", p.name);
    }
    if restarts_done > 0 {
        ahc_log::info!("{restarts_done} restart(s) during the run");
    }
    if procs[0].status.is_some_and(|s| !s.success()) {
        // The monitor died: keep what it had flushed (at most a second old), marked incomplete.
        match salvage_record(&out, failure.as_deref().unwrap_or("the monitor failed")) {
            Ok(msg) => ahc_log::info!("{msg}"),
            Err(e) => ahc_log::warn!("the record could not be salvaged: {e:#}"),
        }
    }
    let summary_path = out.join("summary.json");
    match std::fs::read_to_string(&summary_path) {
        Ok(text) => {
            print_headline(&text, &out);
            crate::report::write_and_say(&out);
        }
        Err(_) => ahc_log::warn!(
            "no summary was written ({} missing)",
            summary_path.display()
        ),
    }
    match failure {
        Some(f) => bail!("{f}"),
        None if signalled => bail!("interrupted"),
        None if procs.iter().all(|p| p.status.is_some_and(|s| s.success())) => Ok(()),
        None => bail!("a process of the group failed (see above)"),
    }
}

/// Liveness of the four processes through iceoryx2: each publishes on its topic at least every
/// 10 ms while it runs (heave, plant, telemetry: every tick; the monitor's progress: every drain).
/// One that publishes nothing for `heartbeat_timeout_s` is hung (stopped by a signal, stuck in a
/// loop or a lock), which its exit status would never show. The peers' own stale-sample checks
/// bring the safe state within 3 ticks; this tells the operator which process and stops the group.
struct Heartbeat {
    _group: ahc_ipc::Group,
    heave: ahc_ipc::Sub<ahc_msg::HeaveSample>,
    plant: ahc_ipc::Sub<ahc_msg::PlantSample>,
    telemetry: ahc_ipc::Sub<ahc_msg::Telemetry>,
    progress: ahc_ipc::Sub<ahc_msg::Progress>,
    /// Per process (in `PROCESSES` order): last time something came, ns; its newest seq.
    seen: [(u64, u64); 4],
    timeout_ns: u64,
    ticks: u64,
}

impl Heartbeat {
    fn new(prefix: &str, t0: u64, timeout_s: f64, ticks: u64) -> Result<Self> {
        let g = ahc_ipc::Group::join(prefix, "ahc-run")?;
        let sub_heave = g.subscriber(&g.service::<ahc_msg::HeaveSample>()?)?;
        let sub_plant = g.subscriber(&g.service::<ahc_msg::PlantSample>()?)?;
        let sub_tel = g.subscriber(&g.service::<ahc_msg::Telemetry>()?)?;
        let sub_prog = g.subscriber(&g.service::<ahc_msg::Progress>()?)?;
        // Nothing is due before t_0; allow the start a second more.
        let start = t0 + 1_000_000_000;
        Ok(Self {
            _group: g,
            heave: sub_heave,
            plant: sub_plant,
            telemetry: sub_tel,
            progress: sub_prog,
            seen: [(start, 0); 4],
            timeout_ns: (timeout_s * 1e9) as u64,
            ticks,
        })
    }

    /// No heartbeat is expected from process `i` before `until_ns` (it is being restarted).
    fn grace(&mut self, i: usize, until_ns: u64) {
        self.seen[i].0 = self.seen[i].0.max(until_ns);
    }

    /// The first process found hung, if any: its index and a description.
    fn check(&mut self, procs: &[Proc]) -> Option<(usize, String)> {
        let now = ahc_rt::now_ns();
        let newest = [
            ahc_ipc::latest(&self.progress).map(|p| p.seq),
            ahc_ipc::latest(&self.plant).map(|p| p.seq),
            ahc_ipc::latest(&self.telemetry).map(|t| t.seq),
            ahc_ipc::latest(&self.heave).map(|h| h.seq),
        ];
        for (i, n) in newest.into_iter().enumerate() {
            if let Some(seq) = n {
                self.seen[i] = (now.max(self.seen[i].0), seq);
            }
            let (t, seq) = self.seen[i];
            // Near the planned end a process stops publishing by design.
            let finished = seq + 100 >= self.ticks;
            if procs[i].status.is_none() && !finished && now > t + self.timeout_ns {
                let pid = procs[i].child.id();
                let code = proc_state(pid);
                if !is_hung(now, t, self.timeout_ns, code.as_deref()) {
                    continue;
                }
                let state = code
                    .map(|c| match c.as_str() {
                        "T" | "t" => "stopped by a signal".to_string(),
                        "D" => "in uninterruptible sleep".into(),
                        "R" => "running but not publishing".into(),
                        other => format!("state {other}"),
                    })
                    .unwrap_or_else(|| "state unknown".into());
                return Some((
                    i,
                    format!(
                        "{} (pid {pid}) has published nothing for {:.2} s (heartbeat timeout; {state}): hung",
                        procs[i].name,
                        (now - t) as f64 * 1e-9
                    ),
                ));
            }
        }
        None
    }
}

/// How much longer than the heartbeat timeout a process waiting on the disk (uninterruptible
/// sleep) may stay silent before it counts as hung, ns. Its peers ride through or take their
/// safe state meanwhile, as for any silent peer.
const IO_WAIT_GRACE_NS: u64 = 10_000_000_000;

/// Whether a process silent since `t` (ns) is hung at `now`, given its state letter: waiting on
/// the disk is not being hung. An hour's soak lost the whole group to a 0.5 s disk stall of the
/// monitor writing its record (and the record is not safety).
fn is_hung(now: u64, t: u64, timeout_ns: u64, state: Option<&str>) -> bool {
    let grace = if state == Some("D") {
        IO_WAIT_GRACE_NS
    } else {
        0
    };
    now > t + timeout_ns + grace
}

/// The state letter of process `pid` (`/proc/<pid>/stat`: R, S, D, T, …).
fn proc_state(pid: u32) -> Option<String> {
    let s = std::fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
    let (_, rest) = s.rsplit_once(')')?;
    rest.split_whitespace().next().map(str::to_string)
}

/// After the monitor's death: `trace.csv.tmp` (whole rows, flushed every second) becomes
/// `trace.csv`, and `summary.json` is written from the monitor's last `status.json`, with
/// `complete: false` and why the run ended. Both by write-then-rename.
fn salvage_record(out: &Path, why: &str) -> Result<String> {
    let tmp = out.join("trace.csv.tmp");
    let rows = if tmp.exists() {
        let text = std::fs::read_to_string(&tmp)?;
        std::fs::rename(&tmp, out.join("trace.csv"))?;
        text.lines().count().saturating_sub(1)
    } else {
        0
    };
    let mut status: serde_json::Value = std::fs::read_to_string(out.join("status.json"))
        .ok()
        .and_then(|t| serde_json::from_str(&t).ok())
        .unwrap_or_else(|| serde_json::json!({}));
    let t_s = status.get("t_s").and_then(|v| v.as_f64()).unwrap_or(0.0);
    let group = serde_json::json!({
        "complete": false,
        "ended": why,
        "rows_in_trace": rows,
        "last_status": status.take(),
    });
    let summary = serde_json::json!({ "duration_s": t_s, "group": group });
    ahc_report::write_atomic(
        &out.join("summary.json"),
        serde_json::to_string_pretty(&summary)?.as_bytes(),
    )?;
    Ok(format!(
        "record salvaged: {rows} rows in trace.csv (up to t = {t_s:.1} s), summary.json marked incomplete"
    ))
}

/// One line to a child's stdin (the handshake, STOP, forwarded telegrams); a child that is gone
/// is noticed by its exit status, not here.
fn say(s: &Mutex<ChildStdin>, line: &str) {
    if let Ok(mut s) = s.lock() {
        let _ = writeln!(s, "{line}").and_then(|_| s.flush());
    }
}

/// Records exits; returns every abnormal one since the last call, with its index.
fn poll_children_all(procs: &mut [Proc]) -> Vec<(usize, String)> {
    let mut out = Vec::new();
    for (i, p) in procs.iter_mut().enumerate() {
        if p.status.is_none()
            && let Ok(Some(s)) = p.child.try_wait()
        {
            p.status = Some(s);
            if !s.success() {
                out.push((
                    i,
                    format!("{} (pid {}) {}", p.name, p.child.id(), describe_status(s)),
                ));
            }
        }
    }
    out
}

/// Records exits; returns a description of the first abnormal one.
fn poll_children(procs: &mut [Proc]) -> Option<String> {
    let mut failure = None;
    for p in procs.iter_mut() {
        if p.status.is_none()
            && let Ok(Some(s)) = p.child.try_wait()
        {
            p.status = Some(s);
            if !s.success() && failure.is_none() {
                failure = Some(format!(
                    "{} (pid {}) {}",
                    p.name,
                    p.child.id(),
                    describe_status(s)
                ));
            }
        }
    }
    failure
}

fn describe_status(s: ExitStatus) -> String {
    match (s.code(), s.signal()) {
        (Some(0), _) => "exited normally".into(),
        (Some(c), _) => format!("exited with status {c}"),
        (None, Some(sig)) => format!("was killed by signal {sig} ({})", signal_name(sig)),
        _ => "ended".into(),
    }
}

fn signal_name(sig: i32) -> &'static str {
    match sig {
        libc::SIGKILL => "SIGKILL",
        libc::SIGTERM => "SIGTERM",
        libc::SIGINT => "SIGINT",
        libc::SIGSEGV => "SIGSEGV",
        libc::SIGABRT => "SIGABRT",
        libc::SIGBUS => "SIGBUS",
        _ => "signal",
    }
}

fn signal_group(pgid: i32, sig: i32) {
    if pgid > 0 {
        // SAFETY: plain syscall on our own process group.
        unsafe { libc::killpg(pgid, sig) };
    }
}

/// SIGTERM to the group, up to 3 s for it to finish, then SIGKILL.
fn stop_group(pgid: i32, procs: &mut [Proc]) {
    for p in procs.iter_mut() {
        p.stdin.take();
    }
    signal_group(pgid, libc::SIGTERM);
    // A process stopped by SIGSTOP acts on the SIGTERM only once continued.
    signal_group(pgid, libc::SIGCONT);
    let t = Instant::now();
    while t.elapsed() < Duration::from_secs(3) {
        let _ = poll_children(procs);
        if procs.iter().all(|p| p.status.is_some()) {
            return;
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    signal_group(pgid, libc::SIGKILL);
    for p in procs.iter_mut() {
        if p.status.is_none() {
            p.status = p.child.wait().ok();
        }
    }
}

fn print_headline(text: &str, out: &Path) {
    let Ok(s) = serde_json::from_str::<ahc_report::SummaryView>(text) else {
        ahc_log::warn!("summary.json unreadable");
        return;
    };
    let nan = |v: Option<f64>| v.unwrap_or(f64::NAN);
    println!("ahc run: run folder {}", out.display());
    match s.zeta {
        Some(z) => println!(
            "  ζ = {:.2} %, Δmax = {:.4} m over {:.1} s",
            100.0 * z,
            nan(s.delta_max_m),
            s.duration_s
        ),
        None if s.truth_known == Some(false) => println!(
            "  ζ against the true heave: unknown (heave from a unit: the group has only what it measured); against the measured heave ζ = {:.2} %, Δmax = {:.4} m over {:.1} s",
            100.0 * nan(s.zeta_measured),
            nan(s.delta_max_measured_m),
            s.duration_s
        ),
        None if s.duration_s < s.eval_start_s => println!(
            "  ζ and Δmax: none, the run ended ({:.1} s) before the evaluation window (from {} s)",
            s.duration_s, s.eval_start_s
        ),
        None => println!("  ζ and Δmax: none (no evaluated samples: see summary.json)"),
    }
    if let Some(t) = &s.timing {
        let w = &t.wake_lateness;
        println!(
            "  controller wake-up lateness p50 {:.1} µs, p99 {:.1} µs, p99.9 {:.1} µs, max {:.1} µs; overruns {}; wake-ups > 500 µs {}",
            nan(w.p50_us),
            nan(w.p99_us),
            nan(w.p99_9_us),
            nan(w.max_us),
            t.overruns.unwrap_or(0),
            t.wakeups_over_500us.unwrap_or(0)
        );
    }
    let Some(g) = &s.group else { return };
    let count = |v: Option<u64>| v.map_or("?".to_string(), |n| n.to_string());
    if let Some(why) = &g.ended {
        println!(
            "  INCOMPLETE run ({why}): {} rows kept in trace.csv",
            count(g.rows_in_trace)
        );
    } else if g.complete == Some(false) {
        println!(
            "  INCOMPLETE run: {} of {} ticks recorded",
            count(g.rows_recorded),
            count(g.ticks_planned)
        );
    }
    if g.plant_brake_tick.is_some() || g.controller_safe_state_tick.is_some() {
        let tick = |v: Option<u64>| v.map_or("none".to_string(), |t| format!("tick {t}"));
        println!(
            "  safe state: controller {}, plant brake {} (first occurrence)",
            tick(g.controller_safe_state_tick),
            tick(g.plant_brake_tick)
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_process_waiting_on_the_disk_gets_longer_before_it_counts_as_hung() {
        let (t, timeout) = (1_000_000_000, 500_000_000);
        let after = |s: f64| t + (s * 1e9) as u64;
        assert!(!is_hung(after(0.4), t, timeout, Some("S")));
        assert!(is_hung(after(0.6), t, timeout, Some("S")));
        assert!(is_hung(after(0.6), t, timeout, Some("T")));
        assert!(is_hung(after(0.6), t, timeout, None));
        assert!(!is_hung(after(0.6), t, timeout, Some("D")));
        assert!(!is_hung(after(10.4), t, timeout, Some("D")));
        assert!(is_hung(after(10.6), t, timeout, Some("D")));
    }
}
