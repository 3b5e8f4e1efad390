//! The group while it runs: its processes in [`ProcessName::ALL`] order, their process group, the
//! spawner that starts them again, the lines they print; and the supervision loop.

use crate::heartbeat::Heartbeat;
use crate::procs::{
    Line, Proc, RemoteBridge, Spawner, describe_status, poll_children, poll_children_all, say,
    signal_group, stop_group,
};
use crate::{LaunchError, ProcessName};
use ahc_config::{Mode, RunConfig, Supervision};
use std::io::BufRead;
use std::path::PathBuf;
use std::process::ExitStatus;
use std::sync::mpsc;
use std::time::{Duration, Instant};

/// What to launch: the run, how, and where the binaries are.
pub struct Launch {
    pub run: RunConfig,
    pub mode: Mode,
    pub prefix: String,
    /// The run folder.
    pub out: PathBuf,
    /// The run file, absolute (the processes start elsewhere).
    pub cfg_abs: PathBuf,
    /// The folder of the four binaries.
    pub bin_dir: PathBuf,
    /// A binary of one's own in place of a process's: an rt-controller built around a control
    /// law of one's own (`rt-controller/examples/custom_controller.rs`).
    pub replace: Vec<(ProcessName, PathBuf)>,
    /// Called with each line a process prints (other than its READY).
    pub echo: fn(ProcessName, &str),
}

impl Launch {
    /// Where the group's work other than its real-time loops runs (the monitor, the launcher's
    /// supervisor and readers): in realtime mode, every CPU that neither the controller's nor
    /// the peers' loop is pinned to. `None` (anywhere) in lockstep, where nothing is pinned, and
    /// when no CPU is left: on two CPUs the scheduler puts the monitor beside whichever loop is
    /// idle. Crowding it beside the peers gained the controller nothing measurable, and in three
    /// alternated pairs the controller bridged more ticks for a late heave (31-40 a minute
    /// against 7-24; within the host's drift between runs, BENCHMARKS.md).
    pub fn off_core(&self) -> Option<ahc_rt::CpuSet> {
        let pinned = self.run.pinned_cores();
        (self.mode == Mode::Realtime && !pinned.is_empty())
            .then(|| ahc_rt::CpuSet::all_but(&pinned))
            .flatten()
    }
}

/// The heartbeat's timeout, s: the run file's; in lockstep at least as long as the peers' own
/// wait for a sample ([`ahc_task::LOCKSTEP_TIMEOUT_NS`]). A lockstep group has no deadline: on a
/// busy host (two CPU hogs and a build) the feeder went 0.5 s without publishing and the
/// heartbeat killed it, where its peers would have waited.
fn heartbeat_timeout_s(run: &RunConfig) -> f64 {
    match run.mode {
        Mode::Realtime => run.heartbeat_timeout_s,
        Mode::Lockstep => run
            .heartbeat_timeout_s
            .max(ahc_task::LOCKSTEP_TIMEOUT_NS as f64 * 1e-9),
    }
}

/// The supervisor's period: how often it looks at the children and the heartbeats.
const LOOK_EVERY: Duration = Duration::from_millis(2);

/// The group while it runs.
pub struct Group {
    procs: Vec<Proc>,
    pgid: i32,
    spawner: Spawner,
    rx: mpsc::Receiver<Line>,
    echo: fn(ProcessName, &str),
}

/// How the supervision ended.
#[derive(Debug, Default)]
pub struct Outcome {
    /// Why the group was stopped, if it was.
    pub failure: Option<String>,
    /// Stopped by SIGINT/SIGTERM to the launcher.
    pub signalled: bool,
    /// Restarts over the run, all processes.
    pub restarts: u32,
}

impl Group {
    /// Starts the four, the monitor first; on a failure the ones started are stopped. The
    /// calling thread first moves to [`Launch::off_core`] (if there is such a place): it spawns
    /// the readers of the processes' output and becomes their supervisor, which wakes every
    /// [`LOOK_EVERY`].
    pub fn start(l: &Launch) -> Result<Self, LaunchError> {
        let off_core = l.off_core();
        if let Some(Err(e)) = off_core.map(|set| set.apply_to_current()) {
            ahc_log::warn!("the launcher could not move off the real-time cores: {e}");
        }
        let (tx, rx) = mpsc::channel();
        let mut g = Self {
            procs: Vec::new(),
            pgid: 0,
            spawner: Spawner {
                bin_dir: l.bin_dir.clone(),
                cfg: l.cfg_abs.clone(),
                prefix: l.prefix.clone(),
                mode: l.mode,
                out: l.out.clone(),
                replace: l.replace.clone(),
                off_core,
                tx,
            },
            rx,
            echo: l.echo,
        };
        for name in ProcessName::ALL {
            match g.spawner.spawn(name, g.pgid, false) {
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

    fn proc(&self, name: ProcessName) -> &Proc {
        &self.procs[name.index()]
    }

    /// Until every process has its services connected (READY), `timeout_s` at most.
    pub fn wait_connected(
        &mut self,
        timeout_s: f64,
        stop: &ahc_rt::StopFlag,
    ) -> Result<(), LaunchError> {
        let deadline = Instant::now() + Duration::from_secs_f64(timeout_s);
        let mut ready = [false; ProcessName::ALL.len()];
        while !ready.iter().all(|&r| r) {
            let why = if let Some(failure) = poll_children(&mut self.procs) {
                Some(LaunchError::DiedStarting(failure))
            } else if stop.is_set() {
                Some(LaunchError::Interrupted)
            } else if Instant::now() > deadline {
                Some(LaunchError::ConnectTimeout(timeout_s))
            } else {
                None
            };
            if let Some(why) = why {
                stop_group(self.pgid, &mut self.procs);
                return Err(why);
            }
            match self.rx.recv_timeout(Duration::from_millis(5)) {
                Ok(Line::Ready(n)) => ready[n.index()] = true,
                Ok(Line::Text(n, t)) => (self.echo)(n, &t),
                _ => {}
            }
        }
        Ok(())
    }

    /// t_0, 100 ms from now, sent to every process (CLOCK_MONOTONIC ns).
    pub fn start_clock(&mut self) -> u64 {
        let t0 = ahc_rt::now_ns() + 100_000_000;
        for p in &mut self.procs {
            if let Some(s) = &p.stdin {
                say(s, &format!("START {t0}"));
            }
        }
        t0
    }

    /// `[mru] source = "stdin"`: the launcher's stdin lines go to the feeder as they come.
    pub fn forward_stdin(&self, run: &RunConfig) {
        if matches!(
            run.mru.as_ref().map(|m| &m.source),
            Some(ahc_config::MruSource::Stdin)
        ) && let Some(s) = self.proc(ProcessName::MruFeeder).stdin.clone()
        {
            std::thread::spawn(move || {
                for line in std::io::stdin().lock().lines().map_while(Result::ok) {
                    say(&s, &line);
                }
            });
        }
    }

    /// The bridge, started beside the group (its failure to start is logged, not an error).
    pub fn start_bridge(&self) -> Option<RemoteBridge> {
        RemoteBridge::start(&self.spawner, self.pgid)
    }

    /// Watches the group until it ends (the monitor done and the others released), fails (by a
    /// process's policy) or is interrupted; then stops the bridge, and on a failure the group.
    pub fn supervise(
        &mut self,
        l: &Launch,
        t0: u64,
        stop: &ahc_rt::StopFlag,
        mut bridge: Option<RemoteBridge>,
    ) -> Result<Outcome, LaunchError> {
        let run = &l.run;
        let ticks = (run.scenario.duration_s / ahc_task::TICK_S).round() as u64;
        let mut hb = Heartbeat::new(&l.prefix, t0, heartbeat_timeout_s(run), ticks)?;
        let mut o = Outcome::default();
        loop {
            self.take_lines(t0, &mut hb);
            if let Err(e) = self.restart_due(&mut hb, run, o.signalled) {
                o.failure = Some(e.to_string());
                break;
            }
            if stop.is_set() && !o.signalled {
                o.signalled = true;
                ahc_log::warn!("interrupted: stopping the group");
                signal_group(self.pgid, libc::SIGTERM);
            }
            let running = !o.signalled && self.monitor_status().is_none();
            for lost in self.losses(&mut hb, o.signalled) {
                self.apply_policy(run, lost, running, &mut hb, &mut o);
            }
            if o.failure.is_some() {
                break;
            }
            if self.monitor_status().is_some_and(|s| s.success()) {
                self.release();
            }
            if self.procs.iter().all(|p| p.status.is_some()) {
                break;
            }
            if let Some(b) = &mut bridge {
                b.check();
            }
            std::thread::sleep(LOOK_EVERY);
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

    /// The monitor's exit status, once it has exited.
    pub fn monitor_status(&self) -> Option<ExitStatus> {
        self.proc(ProcessName::Monitor).status
    }

    /// Whether every process exited with success.
    pub fn all_succeeded(&self) -> bool {
        self.procs
            .iter()
            .all(|p| p.status.is_some_and(|s| s.success()))
    }

    /// Each process: its name, how it ended ("exited normally"…) and its restarts.
    pub fn ends(&self) -> impl Iterator<Item = (ProcessName, String, u32)> + '_ {
        self.procs.iter().map(|p| {
            let s = p.status.map_or("?".into(), describe_status);
            (p.name, s, p.restarts)
        })
    }

    /// The monitor has written the run folder: the others are told to stop.
    fn release(&mut self) {
        for p in &mut self.procs {
            if let Some(s) = p.stdin.take() {
                say(&s, "STOP");
            }
        }
    }

    /// The children's lines: echoed, or a restarted process's READY (it joins on the original
    /// clock).
    fn take_lines(&mut self, t0: u64, hb: &mut Heartbeat) {
        while let Ok(l) = self.rx.try_recv() {
            match l {
                Line::Text(n, t) => (self.echo)(n, &t),
                Line::Ready(n) if self.procs[n.index()].awaiting_ready => {
                    let p = &mut self.procs[n.index()];
                    p.awaiting_ready = false;
                    if let Some(s) = &p.stdin {
                        say(s, &format!("START {t0}"));
                    }
                    hb.grace(n, ahc_rt::now_ns() + 1_000_000_000);
                    ahc_log::info!("{n} is back in the group");
                }
                _ => {}
            }
        }
    }

    /// Starts again the processes whose restart is due.
    fn restart_due(
        &mut self,
        hb: &mut Heartbeat,
        run: &RunConfig,
        signalled: bool,
    ) -> Result<(), LaunchError> {
        if signalled || self.monitor_status().is_some() {
            return Ok(());
        }
        for i in 0..self.procs.len() {
            if self.procs[i]
                .restart_at
                .is_some_and(|t| Instant::now() >= t)
            {
                let (restarts, name) = (self.procs[i].restarts, self.procs[i].name);
                let mut p = self.spawner.spawn(name, self.pgid, true)?;
                p.restarts = restarts;
                hb.grace(name, ahc_rt::now_ns() + restart_grace_ns(run));
                self.procs[i] = p;
            }
        }
        Ok(())
    }

    /// The processes lost since the last look: dead, or hung (then killed here: a hung process
    /// cannot stop itself cleanly, and must not wake up and publish stale ticks into the record).
    fn losses(&mut self, hb: &mut Heartbeat, signalled: bool) -> Vec<(ProcessName, String)> {
        let mut lost = poll_children_all(&mut self.procs);
        if lost.is_empty()
            && !signalled
            && let Some((n, f)) = hb.check(&self.procs)
        {
            let p = &mut self.procs[n.index()];
            // SAFETY: plain syscall on our own child.
            unsafe { libc::kill(p.child.id() as i32, libc::SIGKILL) };
            p.status = p.child.wait().ok();
            lost.push((n, format!("{f}; killed it")));
        }
        lost
    }

    /// Process `n` lost (`f` says how): restarted after its back-off if its policy and its count
    /// allow and the group still runs, else the group's failure.
    fn apply_policy(
        &mut self,
        run: &RunConfig,
        (n, f): (ProcessName, String),
        running: bool,
        hb: &mut Heartbeat,
        o: &mut Outcome,
    ) {
        let p = &mut self.procs[n.index()];
        match run.supervision_of(n) {
            Supervision::Restart {
                max_restarts,
                backoff_s,
            } if running && p.restarts < max_restarts => {
                let wait = backoff_s * f64::from(1u32 << p.restarts.min(16));
                p.restarts += 1;
                o.restarts += 1;
                p.restart_at = Some(Instant::now() + Duration::from_secs_f64(wait));
                hb.grace(
                    n,
                    ahc_rt::now_ns() + (wait * 1e9) as u64 + restart_grace_ns(run),
                );
                ahc_log::warn!(
                    "{f}: restarting it in {wait:.2} s (restart {} of {max_restarts}); the others hold their safe state",
                    p.restarts
                );
            }
            Supervision::Restart { max_restarts, .. } if running => {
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
