//! `ahc doctor`'s checks of the machine (issue 26 item 6: out of the binary, with the `unsafe`
//! libc calls they need): can a thread get SCHED_FIFO, how much memory may be locked, is there
//! room in /dev/shm, is RT throttling on, which preemption model, how many CPUs, how an idle CPU
//! waits. Each gives a [`Finding`] with its fix; the binary prints them beside its own checks
//! of iceoryx2's state.

/// How a check came out.
pub enum Verdict {
    Ok,
    Warn,
    Fail,
}

/// One line of the doctor's report: what was checked, what was found, and how to fix it.
pub struct Finding {
    pub verdict: Verdict,
    pub what: &'static str,
    pub detail: String,
    pub fix: Option<&'static str>,
}

impl Finding {
    pub fn new(verdict: Verdict, what: &'static str, detail: impl Into<String>) -> Self {
        Self {
            verdict,
            what,
            detail: detail.into(),
            fix: None,
        }
    }

    pub fn fix(self, fix: &'static str) -> Self {
        Self {
            fix: Some(fix),
            ..self
        }
    }

    /// The report's line (and the fix's, if any): `[WARN] CPU idle: driver none …`.
    pub fn text(&self) -> String {
        let tag = match self.verdict {
            Verdict::Ok => "ok  ",
            Verdict::Warn => "WARN",
            Verdict::Fail => "FAIL",
        };
        let mut s = format!("[{tag}] {}: {}", self.what, self.detail);
        if let Some(f) = self.fix {
            s += &format!("\n       fix: {f}");
        }
        s
    }

    pub fn failed(&self) -> bool {
        matches!(self.verdict, Verdict::Fail)
    }
}

fn read(p: &str) -> Option<String> {
    std::fs::read_to_string(p)
        .ok()
        .map(|s| s.trim().to_string())
}

/// SCHED_FIFO: tried on a throw-away thread.
fn fifo() -> Finding {
    let failures = std::thread::spawn(|| {
        let st = crate::apply(&crate::RtConfig {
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
    let cpus = crate::cpus_online();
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
/// `[controller_rt]` keeps the controller's CPU from halting (crate::PollIdle).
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

/// The machine's checks, in the report's order.
pub fn machine_checks() -> [Finding; 7] {
    [
        fifo(),
        memlock(),
        dev_shm(),
        rt_throttling(),
        preemption(),
        cpus(),
        idle(),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every check says what it checked, and a failure says how to fix it.
    #[test]
    fn every_check_names_itself_and_a_failure_its_fix() {
        for f in machine_checks() {
            assert!(!f.what.is_empty() && !f.detail.is_empty(), "{}", f.text());
            assert!(!f.failed() || f.fix.is_some(), "{}", f.text());
            assert!(f.text().contains(f.what));
        }
    }
}
