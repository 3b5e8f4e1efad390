//! The group's processes: started (and started again) with the same arguments, their lines read,
//! their exits noticed, stopped together; and the remote bridge beside them.

use crate::LaunchError;
use ahc_config::{Mode, ProcessName};
use std::io::{BufRead, BufReader, Write};
use std::os::unix::process::{CommandExt, ExitStatusExt};
use std::path::{Path, PathBuf};
use std::process::{Child, ChildStdin, Command, ExitStatus, Stdio};
use std::sync::{Arc, Mutex, mpsc};
use std::time::{Duration, Instant};

/// What a child's stdout says to the launcher.
pub enum Line {
    /// The process's services are connected.
    Ready(ProcessName),
    /// Anything else it printed.
    Text(ProcessName, String),
    Closed,
}

/// One process of the group, as the launcher knows it.
pub struct Proc {
    pub name: ProcessName,
    /// Restarts so far, when the next is due, and whether a restarted one still owes its READY.
    pub restarts: u32,
    pub restart_at: Option<Instant>,
    pub awaiting_ready: bool,
    pub child: Child,
    /// Shared with the stdin forwarder when the feeder reads telegrams from it.
    pub stdin: Option<Arc<Mutex<ChildStdin>>>,
    pub status: Option<ExitStatus>,
}

/// Starts the processes of the group (and restarts them) with the same arguments.
pub struct Spawner {
    pub bin_dir: PathBuf,
    pub cfg: PathBuf,
    pub prefix: String,
    pub mode: Mode,
    pub out: PathBuf,
    /// A binary of one's own in place of a process's (`bin_dir/<name>` otherwise).
    pub replace: Vec<(ProcessName, PathBuf)>,
    /// [`crate::Launch::off_core`]: each process starts on these CPUs, and the loops then pin
    /// themselves to their own cores, so that nothing else of the group (the monitor, a restarted
    /// process's other threads) lands beside them.
    pub off_core: Option<ahc_rt::CpuSet>,
    pub tx: mpsc::Sender<Line>,
}

impl Spawner {
    /// The command line of process `name`, in process group `pgid`, stdio piped.
    fn command(&self, program: &Path, pgid: i32) -> Command {
        let mut cmd = Command::new(program);
        cmd.arg("--config")
            .arg(&self.cfg)
            .args(["--prefix", &self.prefix, "--mode", self.mode.as_str()])
            .arg("--out")
            .arg(&self.out)
            .args(["--parent-pid", &std::process::id().to_string()])
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::inherit())
            .process_group(pgid);
        if let Some(set) = self.off_core {
            // SAFETY: between fork and exec the closure makes one system call
            // (sched_setaffinity on a set built before the fork): async-signal-safe, no allocation.
            unsafe { cmd.pre_exec(move || set.apply_to_current()) };
        }
        cmd
    }

    pub fn spawn(
        &self,
        name: ProcessName,
        pgid: i32,
        restarted: bool,
    ) -> Result<Proc, LaunchError> {
        let program = match self.replace.iter().find(|(n, _)| *n == name) {
            Some((_, p)) => p.clone(),
            None => self.bin_dir.join(name.as_str()),
        };
        let mut cmd = self.command(&program, pgid);
        if restarted {
            cmd.arg("--restarted");
        }
        let spawn_error = |source| LaunchError::Spawn {
            name: name.as_str(),
            source,
        };
        let mut child = cmd.spawn().map_err(spawn_error)?;
        let Some(stdout) = child.stdout.take() else {
            let _ = child.kill();
            return Err(spawn_error(std::io::Error::other("no stdout pipe")));
        };
        let tx = self.tx.clone();
        std::thread::spawn(move || {
            for line in BufReader::new(stdout).lines() {
                let Ok(line) = line else { break };
                let msg = if line == "READY" {
                    Line::Ready(name)
                } else {
                    Line::Text(name, line)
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

/// The remote bridge's binary (`[remote]`): started once the four are connected, not one of them.
pub const REMOTE_BRIDGE: &str = "remote-bridge";

/// The remote bridge while the group runs. Its loss is logged, never a reason to stop the group:
/// the winch compensates whether or not the shore sees it.
pub struct RemoteBridge {
    child: Child,
    gone: bool,
}

impl RemoteBridge {
    pub fn start(spawner: &Spawner, pgid: i32) -> Option<Self> {
        let mut cmd = spawner.command(&spawner.bin_dir.join(REMOTE_BRIDGE), pgid);
        cmd.stdin(Stdio::null()).stdout(Stdio::inherit());
        match cmd.spawn() {
            Ok(child) => {
                ahc_log::info!("started {REMOTE_BRIDGE} (pid {})", child.id());
                Some(Self { child, gone: false })
            }
            Err(e) => {
                ahc_log::warn!("{REMOTE_BRIDGE} could not start ({e}); the group runs without it");
                None
            }
        }
    }

    /// Says once if it has ended.
    pub fn check(&mut self) {
        if !self.gone
            && let Ok(Some(s)) = self.child.try_wait()
        {
            self.gone = true;
            ahc_log::warn!(
                "{REMOTE_BRIDGE} {}; the group runs on without it",
                describe_status(s)
            );
        }
    }

    pub fn stop(mut self) {
        if self.gone {
            return;
        }
        // SAFETY: plain syscall on our own child.
        unsafe { libc::kill(self.child.id() as i32, libc::SIGTERM) };
        let t = Instant::now();
        while t.elapsed() < Duration::from_secs(2) {
            if let Ok(Some(s)) = self.child.try_wait() {
                ahc_log::info!("{REMOTE_BRIDGE} {}", describe_status(s));
                return;
            }
            std::thread::sleep(Duration::from_millis(5));
        }
        let _ = self.child.kill();
        let _ = self.child.wait();
        ahc_log::warn!("{REMOTE_BRIDGE} did not stop within 2 s of SIGTERM: killed");
    }
}

/// One line to a child's stdin (the handshake, STOP, forwarded telegrams); a child that is gone
/// is noticed by its exit status, not here.
pub fn say(s: &Mutex<ChildStdin>, line: &str) {
    if let Ok(mut s) = s.lock() {
        let _ = writeln!(s, "{line}").and_then(|_| s.flush());
    }
}

/// Records exits; returns every abnormal one since the last call, with its index.
pub fn poll_children_all(procs: &mut [Proc]) -> Vec<(ProcessName, String)> {
    let mut out = Vec::new();
    for p in procs.iter_mut() {
        if p.status.is_none()
            && let Some(s) = ended(&mut p.child)
        {
            p.status = Some(s);
            if !s.success() {
                out.push((
                    p.name,
                    format!("{} (pid {}) {}", p.name, p.child.id(), describe_status(s)),
                ));
            }
        }
    }
    out
}

/// Records exits; returns a description of the first abnormal one.
pub fn poll_children(procs: &mut [Proc]) -> Option<String> {
    let mut failure = None;
    for p in procs.iter_mut() {
        if p.status.is_none()
            && let Some(s) = ended(&mut p.child)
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

/// How `child` ended, if it has: its exit status once reaped, or already while it is a zombie
/// whose threads have not all exited. rt-controller killed beside two busy processes stayed so
/// for the rest of an 8 s run (its idle-priority spinner, on a CPU the busy ones shared, had to
/// run to exit): dead, publishing nothing, but not reapable, so the group ran on to a record
/// that said complete. The zombie's exit code (/proc/<pid>/stat, field 52, in waitpid's form)
/// is the status it will be reaped with.
pub fn ended(child: &mut Child) -> Option<ExitStatus> {
    match child.try_wait() {
        Ok(Some(s)) => Some(s),
        _ => zombie_status(child.id()),
    }
}

/// The status process `pid` will be reaped with, if it is a zombie.
fn zombie_status(pid: u32) -> Option<ExitStatus> {
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
    let fields: Vec<&str> = stat.rsplit_once(')')?.1.split_whitespace().collect();
    // Field 3 (the state) is the first after the name, field 52 (the exit code) the 50th.
    match (fields.first(), fields.get(49).and_then(|c| c.parse().ok())) {
        (Some(&"Z"), Some(code)) => Some(ExitStatus::from_raw(code)),
        _ => None,
    }
}

pub fn describe_status(s: ExitStatus) -> String {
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

pub fn signal_group(pgid: i32, sig: i32) {
    if pgid > 0 {
        // SAFETY: plain syscall on our own process group.
        unsafe { libc::killpg(pgid, sig) };
    }
}

/// SIGTERM to the group, up to 3 s for it to finish, then SIGKILL.
pub fn stop_group(pgid: i32, procs: &mut [Proc]) {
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

#[cfg(test)]
mod tests {
    use super::*;

    /// A child that has died but is not reaped yet says how it ended, from /proc: by a signal,
    /// or with its exit status.
    #[test]
    fn a_zombie_says_how_it_ended() {
        for (script, want) in [
            ("kill -9 $$", "was killed by signal 9 (SIGKILL)"),
            ("exit 3", "exited with status 3"),
        ] {
            let mut child = Command::new("sh").args(["-c", script]).spawn().unwrap();
            let t0 = Instant::now();
            let status = loop {
                // Not reaped (no wait): the child stays a zombie until the end of this loop.
                if let Some(s) = zombie_status(child.id()) {
                    break s;
                }
                assert!(
                    t0.elapsed() < Duration::from_secs(10),
                    "{script}: never a zombie"
                );
                std::thread::sleep(Duration::from_millis(5));
            };
            assert_eq!(describe_status(status), want, "{script}");
            assert_eq!(
                child.wait().unwrap(),
                status,
                "{script}: reaped with another status"
            );
        }
    }
}
