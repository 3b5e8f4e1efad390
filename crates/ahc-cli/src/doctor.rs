//! `ahc doctor`: is this machine fit for the 1 kHz group, and what to change if not.
//! `ahc clean`: removes what killed groups left in iceoryx2's folders.

use anyhow::Result;

#[derive(clap::Args)]
pub struct DoctorArgs {}

#[derive(clap::Args)]
pub struct CleanArgs {}

/// One line on what was found (or removed).
pub fn describe_leftovers(l: &ahc_ipc::Leftovers, removed: bool) -> String {
    let verb = if removed { "removed" } else { "found" };
    let mut parts = Vec::new();
    if l.dead_nodes_cleaned > 0 {
        parts.push(format!(
            "the resources of {} dead node(s)",
            l.dead_nodes_cleaned
        ));
    }
    if l.dead_nodes_failed > 0 {
        parts.push(format!(
            "{} dead node(s) {}",
            l.dead_nodes_failed,
            if removed {
                "that could not be cleaned (lock held)"
            } else {
                "not cleaned yet"
            }
        ));
    }
    if !l.unfinished_services.is_empty() {
        let names: Vec<String> = l
            .unfinished_services
            .iter()
            .map(|(p, n)| n.clone().unwrap_or_else(|| p.display().to_string()))
            .collect();
        parts.push(format!(
            "{} unfinished service description(s) ({})",
            names.len(),
            names.join(", ")
        ));
    }
    if !l.empty_files.is_empty() {
        parts.push(format!("{} empty iceoryx2 file(s)", l.empty_files.len()));
    }
    if !l.orphaned_groups.is_empty() {
        parts.push(format!(
            "services of {} group(s) whose launcher is gone ({})",
            l.orphaned_groups.len(),
            l.orphaned_groups.join(", ")
        ));
    }
    if parts.is_empty() {
        "no stale iceoryx2 resources".into()
    } else {
        format!("{verb} {}", parts.join("; "))
    }
}

pub fn clean(_: CleanArgs) -> Result<()> {
    let l = ahc_ipc::scan_leftovers(true);
    println!("ahc clean: {}", describe_leftovers(&l, true));
    if l.dead_nodes_failed > 0 || !l.orphaned_groups.is_empty() {
        let g = &ahc_ipc::config().global;
        println!(
            "  what is left belongs to processes that may still be running (see `ahc doctor`); stop them, or remove the files in {} and /dev/shm ({}*) by hand",
            g.root_path(),
            g.prefix
        );
    }
    Ok(())
}

enum Verdict {
    Ok,
    Warn,
    Fail,
}

/// One line of the doctor's report: what was checked, what was found, and how to fix it.
struct Finding {
    verdict: Verdict,
    what: &'static str,
    detail: String,
    fix: Option<&'static str>,
}

impl Finding {
    fn new(verdict: Verdict, what: &'static str, detail: impl Into<String>) -> Self {
        Self {
            verdict,
            what,
            detail: detail.into(),
            fix: None,
        }
    }

    fn fix(self, fix: &'static str) -> Self {
        Self {
            fix: Some(fix),
            ..self
        }
    }

    /// Prints the line; true for a failure.
    fn print(&self) -> bool {
        let (tag, bad) = match self.verdict {
            Verdict::Ok => ("ok  ", false),
            Verdict::Warn => ("WARN", false),
            Verdict::Fail => ("FAIL", true),
        };
        println!("[{tag}] {}: {}", self.what, self.detail);
        if let Some(f) = self.fix {
            println!("       fix: {f}");
        }
        bad
    }
}

fn read(p: &str) -> Option<String> {
    std::fs::read_to_string(p)
        .ok()
        .map(|s| s.trim().to_string())
}

pub fn doctor(_: DoctorArgs) -> Result<()> {
    let checks: [fn() -> Option<Finding>; 10] = [
        || Some(fifo()),
        || Some(memlock()),
        || Some(dev_shm()),
        || Some(rt_throttling()),
        || Some(preemption()),
        || Some(cpus()),
        || Some(idle()),
        || Some(iceoryx2_folder()),
        || Some(leftovers()),
        running_groups,
    ];
    let mut failed = false;
    for check in checks {
        if let Some(f) = check() {
            failed |= f.print();
        }
    }
    if failed {
        anyhow::bail!("this machine cannot run the group as configured (see FAIL above)");
    }
    Ok(())
}

/// SCHED_FIFO: tried on a throw-away thread.
fn fifo() -> Finding {
    let failures = std::thread::spawn(|| {
        let st = ahc_rt::apply(&ahc_rt::RtConfig {
            core: None,
            fifo_priority: Some(80),
            lock_memory: false,
            dma_latency: false,
            timer_slack_ns: None,
            poll_idle: false,
        });
        st.failures
    })
    .join()
    .unwrap_or_else(|_| vec!["the probe thread panicked".into()]);
    if failures.is_empty() {
        Finding::new(Verdict::Ok, "SCHED_FIFO", "priority 80 allowed")
    } else {
        Finding::new(Verdict::Fail, "SCHED_FIFO", failures.join("; ")).fix(
            "run as root, or give the binaries CAP_SYS_NICE (setcap cap_sys_nice+ep target/release/rt-controller …), or raise `ulimit -r` (rtprio in /etc/security/limits.conf)",
        )
    }
}

fn memlock() -> Finding {
    const WHAT: &str = "memlock limit";
    let mut lim = libc::rlimit {
        rlim_cur: 0,
        rlim_max: 0,
    };
    // SAFETY: getrlimit fills the struct we pass.
    let ok = unsafe { libc::getrlimit(libc::RLIMIT_MEMLOCK, &mut lim) } == 0;
    // SAFETY: plain syscall.
    let root = unsafe { libc::geteuid() } == 0;
    if !ok {
        Finding::new(Verdict::Warn, WHAT, "unreadable")
    } else if root {
        Finding::new(Verdict::Ok, WHAT, "root: mlockall allowed")
    } else if lim.rlim_cur == libc::RLIM_INFINITY {
        Finding::new(Verdict::Ok, WHAT, "unlimited")
    } else if lim.rlim_cur >= 256 << 20 {
        Finding::new(Verdict::Ok, WHAT, format!("{} MiB", lim.rlim_cur >> 20))
    } else {
        let detail = format!(
            "{} KiB: mlockall of a process (about 20 MiB each) will fail",
            lim.rlim_cur >> 10
        );
        Finding::new(Verdict::Warn, WHAT, detail)
            .fix("`ulimit -l unlimited`, or memlock in /etc/security/limits.conf")
    }
}

fn dev_shm() -> Finding {
    // SAFETY: a zeroed statvfs is a valid argument; statvfs fills it; the path is a C string.
    let mut st: libc::statvfs = unsafe { std::mem::zeroed() };
    let ok = unsafe { libc::statvfs(c"/dev/shm".as_ptr(), &mut st) } == 0;
    let free_mib = (st.f_bavail as u64 * st.f_frsize as u64) >> 20;
    if !ok {
        Finding::new(Verdict::Fail, "/dev/shm", "missing")
            .fix("mount -t tmpfs -o size=256m tmpfs /dev/shm")
    } else if free_mib < 64 {
        let detail = format!("{free_mib} MiB free; a group needs about 10");
        Finding::new(Verdict::Fail, "/dev/shm", detail)
            .fix("remount it larger (mount -o remount,size=256m /dev/shm) or `ahc clean`")
    } else {
        Finding::new(Verdict::Ok, "/dev/shm", format!("{free_mib} MiB free"))
    }
}

fn rt_throttling() -> Finding {
    const WHAT: &str = "RT throttling";
    let rt_runtime = read("/proc/sys/kernel/sched_rt_runtime_us");
    let rt_period = read("/proc/sys/kernel/sched_rt_period_us");
    match (rt_runtime.as_deref(), rt_period.as_deref()) {
        (Some("-1"), _) => Finding::new(
            Verdict::Warn,
            WHAT,
            "off: a runaway FIFO thread can starve the machine",
        ),
        (Some(r), Some(p)) => Finding::new(
            Verdict::Ok,
            WHAT,
            format!(
                "FIFO threads get {r} µs per {p} µs; a loop that sleeps each tick never meets it"
            ),
        ),
        _ => Finding::new(Verdict::Warn, WHAT, "unknown"),
    }
}

/// The kernel's preemption model.
fn preemption() -> Finding {
    const WHAT: &str = "kernel preemption";
    let preempt = read("/sys/kernel/debug/sched/preempt")
        .or_else(|| {
            read("/proc/version").map(|v| {
                if v.contains("PREEMPT_RT") {
                    "PREEMPT_RT".into()
                } else {
                    v
                }
            })
        })
        .unwrap_or_default();
    if preempt.contains("PREEMPT_RT") || preempt.contains("(full)") {
        Finding::new(Verdict::Ok, WHAT, "full / PREEMPT_RT")
    } else {
        Finding::new(
            Verdict::Warn,
            WHAT,
            "not PREEMPT_RT: expect wake-up tails of a few ms (see BENCHMARKS.md)",
        )
        .fix("a PREEMPT_RT kernel, or boot with preempt=full")
    }
}

fn cpus() -> Finding {
    let cpus = ahc_rt::cpus_online();
    let detail =
        format!("{cpus} (rt-controller is pinned to CPU 1, the peers to CPU 0 by default)");
    if cpus >= 2 {
        Finding::new(Verdict::Ok, "CPUs", detail)
    } else {
        Finding::new(Verdict::Fail, "CPUs", detail)
            .fix("set controller_rt.core and peers_rt.core to 0 in the run file")
    }
}

/// How an idle CPU waits. On a virtual machine without a polling idle driver an idle vCPU halts,
/// and the host brings it back late when the controller's timer fires; `poll_idle` in
/// `[controller_rt]` keeps the controller's CPU from halting (ahc_rt::PollIdle).
fn idle() -> Finding {
    const WHAT: &str = "CPU idle";
    let driver = read("/sys/devices/system/cpu/cpuidle/current_driver").unwrap_or("none".into());
    let vm = read("/proc/cpuinfo").is_some_and(|c| {
        c.lines()
            .any(|l| l.starts_with("flags") && l.split_whitespace().any(|f| f == "hypervisor"))
    });
    let detail = format!(
        "driver {driver}{}",
        if vm { ", on a virtual machine" } else { "" }
    );
    if vm && driver != "haltpoll" {
        Finding::new(Verdict::Warn, WHAT, format!("{detail}: an idle vCPU halts and wakes late"))
            .fix("keep `poll_idle = true` in [controller_rt] (the default), or boot the guest with cpuidle-haltpoll")
    } else {
        Finding::new(Verdict::Ok, WHAT, detail)
    }
}

/// iceoryx2's folder: another user's makes every process fail.
fn iceoryx2_folder() -> Finding {
    match ahc_ipc::check_root_access() {
        Ok(dir) => Finding::new(
            Verdict::Ok,
            "iceoryx2 folder",
            format!("{} writable", dir.display()),
        ),
        Err(why) => Finding::new(Verdict::Fail, "iceoryx2 folder", why),
    }
}

/// Stale iceoryx2 resources (reported only: `ahc clean` removes them).
fn leftovers() -> Finding {
    let l = ahc_ipc::scan_leftovers(false);
    if l.is_empty() {
        Finding::new(Verdict::Ok, "iceoryx2 resources", "no stale ones")
    } else {
        Finding::new(
            Verdict::Warn,
            "iceoryx2 resources",
            describe_leftovers(&l, false),
        )
        .fix("`ahc clean` (ahc run does it too before it starts)")
    }
}

/// Groups running now (a second realtime group shares the pinned CPUs).
fn running_groups() -> Option<Finding> {
    let groups = ahc_ipc::running_groups();
    (!groups.is_empty()).then(|| {
        Finding::new(
            Verdict::Warn,
            "running groups",
            format!(
                "{}: a second realtime group shares the pinned CPUs (a killed one counts until `ahc clean`)",
                groups.join(", ")
            ),
        )
    })
}
