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

fn line(v: Verdict, what: &str, detail: String, fix: Option<&str>) -> bool {
    let (tag, bad) = match v {
        Verdict::Ok => ("ok  ", false),
        Verdict::Warn => ("WARN", false),
        Verdict::Fail => ("FAIL", true),
    };
    println!("[{tag}] {what}: {detail}");
    if let Some(f) = fix {
        println!("       fix: {f}");
    }
    bad
}

fn read(p: &str) -> Option<String> {
    std::fs::read_to_string(p)
        .ok()
        .map(|s| s.trim().to_string())
}

pub fn doctor(_: DoctorArgs) -> Result<()> {
    let mut failed = false;
    // SCHED_FIFO: try it on a throw-away thread.
    let fifo = std::thread::spawn(|| {
        let st = ahc_rt::apply(&ahc_rt::RtConfig {
            core: None,
            fifo_priority: Some(80),
            lock_memory: false,
            dma_latency: false,
            timer_slack_ns: None,
        });
        st.failures
    })
    .join()
    .unwrap_or_else(|_| vec!["the probe thread panicked".into()]);
    failed |= if fifo.is_empty() {
        line(
            Verdict::Ok,
            "SCHED_FIFO",
            "priority 80 allowed".into(),
            None,
        )
    } else {
        line(
            Verdict::Fail,
            "SCHED_FIFO",
            fifo.join("; "),
            Some(
                "run as root, or give the binaries CAP_SYS_NICE (setcap cap_sys_nice+ep target/release/rt-controller …), or raise `ulimit -r` (rtprio in /etc/security/limits.conf)",
            ),
        )
    };
    // Memory locking.
    let mut lim = libc::rlimit {
        rlim_cur: 0,
        rlim_max: 0,
    };
    // SAFETY: getrlimit fills the struct we pass.
    let ok = unsafe { libc::getrlimit(libc::RLIMIT_MEMLOCK, &mut lim) } == 0;
    let root = unsafe { libc::geteuid() } == 0;
    failed |= if !ok {
        line(Verdict::Warn, "memlock limit", "unreadable".into(), None)
    } else if lim.rlim_cur == libc::RLIM_INFINITY || root {
        line(
            Verdict::Ok,
            "memlock limit",
            if root {
                "root: mlockall allowed".into()
            } else {
                "unlimited".into()
            },
            None,
        )
    } else if lim.rlim_cur >= 256 << 20 {
        line(
            Verdict::Ok,
            "memlock limit",
            format!("{} MiB", lim.rlim_cur >> 20),
            None,
        )
    } else {
        line(
            Verdict::Warn,
            "memlock limit",
            format!(
                "{} KiB: mlockall of a process (about 20 MiB each) will fail",
                lim.rlim_cur >> 10
            ),
            Some("`ulimit -l unlimited`, or memlock in /etc/security/limits.conf"),
        )
    };
    // /dev/shm.
    let mut st: libc::statvfs = unsafe { std::mem::zeroed() };
    // SAFETY: statvfs fills the struct; the path is a valid C string.
    let ok = unsafe { libc::statvfs(c"/dev/shm".as_ptr(), &mut st) } == 0;
    let free_mib = (st.f_bavail as u64 * st.f_frsize as u64) >> 20;
    failed |= if !ok {
        line(
            Verdict::Fail,
            "/dev/shm",
            "missing".into(),
            Some("mount -t tmpfs -o size=256m tmpfs /dev/shm"),
        )
    } else if free_mib < 64 {
        line(
            Verdict::Fail,
            "/dev/shm",
            format!("{free_mib} MiB free; a group needs about 10"),
            Some("remount it larger (mount -o remount,size=256m /dev/shm) or `ahc clean`"),
        )
    } else {
        line(
            Verdict::Ok,
            "/dev/shm",
            format!("{free_mib} MiB free"),
            None,
        )
    };
    // RT throttling.
    let rt_runtime = read("/proc/sys/kernel/sched_rt_runtime_us");
    let rt_period = read("/proc/sys/kernel/sched_rt_period_us");
    failed |= match (rt_runtime.as_deref(), rt_period.as_deref()) {
        (Some("-1"), _) => line(
            Verdict::Warn,
            "RT throttling",
            "off: a runaway FIFO thread can starve the machine".into(),
            None,
        ),
        (Some(r), Some(p)) => line(
            Verdict::Ok,
            "RT throttling",
            format!(
                "FIFO threads get {r} µs per {p} µs; a loop that sleeps each tick never meets it"
            ),
            None,
        ),
        _ => line(Verdict::Warn, "RT throttling", "unknown".into(), None),
    };
    // Kernel preemption model and CPUs.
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
    let rt_kernel = preempt.contains("PREEMPT_RT") || preempt.contains("(full)");
    failed |= line(
        if rt_kernel {
            Verdict::Ok
        } else {
            Verdict::Warn
        },
        "kernel preemption",
        if rt_kernel {
            "full / PREEMPT_RT".into()
        } else {
            "not PREEMPT_RT: expect wake-up tails of a few ms (see BENCHMARKS.md)".into()
        },
        (!rt_kernel).then_some("a PREEMPT_RT kernel, or boot with preempt=full"),
    );
    let cpus = std::thread::available_parallelism().map_or(1, |n| n.get());
    failed |= line(
        if cpus >= 2 {
            Verdict::Ok
        } else {
            Verdict::Fail
        },
        "CPUs",
        format!("{cpus} (rt-controller is pinned to CPU 1, the peers to CPU 0 by default)"),
        (cpus < 2).then_some("set controller_rt.core and peers_rt.core to 0 in the run file"),
    );
    // iceoryx2's folder: another user's makes every process fail.
    failed |= match ahc_ipc::check_root_access() {
        Ok(dir) => line(
            Verdict::Ok,
            "iceoryx2 folder",
            format!("{} writable", dir.display()),
            None,
        ),
        Err(why) => line(Verdict::Fail, "iceoryx2 folder", why, None),
    };
    // Stale iceoryx2 resources.
    let l = ahc_ipc::scan_leftovers(false);
    failed |= if l.is_empty() {
        line(
            Verdict::Ok,
            "iceoryx2 resources",
            "no stale ones".into(),
            None,
        )
    } else {
        line(
            Verdict::Warn,
            "iceoryx2 resources",
            describe_leftovers(&l, false),
            Some("`ahc clean` (ahc run does it too before it starts)"),
        )
    };
    let groups = ahc_ipc::running_groups();
    if !groups.is_empty() {
        line(
            Verdict::Warn,
            "running groups",
            format!(
                "{}: a second realtime group shares the pinned CPUs (a killed one counts until `ahc clean`)",
                groups.join(", ")
            ),
            None,
        );
    }
    if failed {
        anyhow::bail!("this machine cannot run the group as configured (see FAIL above)");
    }
    Ok(())
}
