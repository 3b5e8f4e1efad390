//! Real-time plumbing, Linux only: what a 1 kHz loop needs from the OS, and the clock it runs on.
//!
//! [`apply`] makes each setting and says which failed (no privilege, no such core, not a Linux-RT
//! kernel…) once, in words; the loop runs regardless and the flags go into telemetry.

/// Which real-time settings took effect in a process ([`RtState::flags`], carried in telemetry).
pub struct RtFlags;

impl RtFlags {
    pub const AFFINITY: u32 = 1;
    pub const FIFO: u32 = 2;
    pub const MLOCKALL: u32 = 4;
    pub const DMA_LATENCY: u32 = 8;
    pub const TIMER_SLACK: u32 = 16;

    /// Each setting by name (as a summary names it) and whether `flags` has it.
    pub fn named(flags: u32) -> [(&'static str, bool); 5] {
        [
            ("affinity", Self::AFFINITY),
            ("sched_fifo", Self::FIFO),
            ("mlockall", Self::MLOCKALL),
            ("dma_latency", Self::DMA_LATENCY),
            ("timer_slack", Self::TIMER_SLACK),
        ]
        .map(|(name, bit)| (name, flags & bit != 0))
    }
}
use std::io::Write;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

/// What a process asks of the OS.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct RtConfig {
    /// Pin the thread to this CPU.
    pub core: Option<usize>,
    /// SCHED_FIFO at this priority (1-99).
    pub fifo_priority: Option<u8>,
    /// mlockall(MCL_CURRENT | MCL_FUTURE).
    pub lock_memory: bool,
    /// Hold /dev/cpu_dma_latency at 0 while running (as cyclictest does).
    pub dma_latency: bool,
    /// prctl(PR_SET_TIMERSLACK), ns.
    pub timer_slack_ns: Option<u64>,
}

/// What [`apply`] achieved. Keep it alive: dropping it releases the DMA-latency hold.
#[derive(Debug, Default)]
pub struct RtState {
    pub flags: u32,
    /// One line per setting that failed.
    pub failures: Vec<String>,
    _dma: Option<std::fs::File>,
}

/// Applies `cfg` to the calling thread and process.
pub fn apply(cfg: &RtConfig) -> RtState {
    let mut st = RtState::default();
    if let Some(core) = cfg.core {
        let ok = core_affinity::get_core_ids().is_some_and(|ids| ids.iter().any(|c| c.id == core))
            && core_affinity::set_for_current(core_affinity::CoreId { id: core });
        if ok {
            st.flags |= RtFlags::AFFINITY;
        } else {
            st.failures.push(format!(
                "pinning to CPU {core} failed (not in this process's CPU set?)"
            ));
        }
    }
    if cfg.lock_memory {
        // SAFETY: plain syscall.
        if unsafe { libc::mlockall(libc::MCL_CURRENT | libc::MCL_FUTURE) } == 0 {
            st.flags |= RtFlags::MLOCKALL;
        } else {
            st.failures.push(format!(
                "mlockall failed: {} (needs CAP_IPC_LOCK or a memlock limit)",
                std::io::Error::last_os_error()
            ));
        }
    }
    if let Some(ns) = cfg.timer_slack_ns {
        // SAFETY: plain syscall.
        if unsafe { libc::prctl(libc::PR_SET_TIMERSLACK, ns as libc::c_ulong, 0, 0, 0) } == 0 {
            st.flags |= RtFlags::TIMER_SLACK;
        } else {
            st.failures.push(format!(
                "timer slack {ns} ns: {}",
                std::io::Error::last_os_error()
            ));
        }
    }
    if cfg.dma_latency {
        match std::fs::OpenOptions::new()
            .write(true)
            .open("/dev/cpu_dma_latency")
        {
            Ok(mut f) => match f.write_all(&0i32.to_ne_bytes()) {
                Ok(()) => {
                    st.flags |= RtFlags::DMA_LATENCY;
                    st._dma = Some(f);
                }
                Err(e) => st.failures.push(format!("/dev/cpu_dma_latency: {e}")),
            },
            Err(e) => st.failures.push(format!("/dev/cpu_dma_latency: {e}")),
        }
    }
    if let Some(prio) = cfg.fifo_priority {
        // thread-priority 3: only this call gives SCHED_FIFO; the other setters map the value to a
        // nice level and keep SCHED_OTHER.
        use thread_priority::*;
        let r = ThreadPriorityValue::try_from(prio)
            .map_err(|e| format!("{e:?}"))
            .and_then(|v| {
                set_thread_priority_and_policy(
                    thread_native_id(),
                    ThreadPriority::Crossplatform(v),
                    ThreadSchedulePolicy::Realtime(RealtimeThreadSchedulePolicy::Fifo),
                )
                .map_err(|e| format!("{e:?}"))
            });
        match r {
            Ok(()) => st.flags |= RtFlags::FIFO,
            Err(e) => st.failures.push(format!(
                "SCHED_FIFO priority {prio} refused: {e} (needs root or CAP_SYS_NICE)"
            )),
        }
    }
    st
}

/// Makes the calling thread an ordinary one, off the real-time core: SCHED_OTHER, and allowed on
/// every CPU but `rt_core`. For the threads a real-time process spawns for requests and
/// receivers, which would otherwise inherit its SCHED_FIFO priority and its pinning, so that a
/// flood of requests or datagrams could delay the 1 kHz loop. Says what failed, if anything.
pub fn demote_current_thread(rt_core: Option<usize>) -> Result<(), String> {
    use thread_priority::*;
    set_thread_priority_and_policy(
        thread_native_id(),
        ThreadPriority::Crossplatform(
            ThreadPriorityValue::try_from(0u8).map_err(|e| format!("{e:?}"))?,
        ),
        ThreadSchedulePolicy::Normal(NormalThreadSchedulePolicy::Other),
    )
    .map_err(|e| format!("SCHED_OTHER: {e:?}"))?;
    let ids = core_affinity::get_core_ids().unwrap_or_default();
    let others: Vec<usize> = ids
        .iter()
        .map(|c| c.id)
        .filter(|&c| Some(c) != rt_core)
        .collect();
    if others.is_empty() {
        return Ok(());
    }
    // SAFETY: a zeroed cpu_set_t is a valid empty set; CPU_SET and sched_setaffinity on it.
    unsafe {
        let mut set: libc::cpu_set_t = std::mem::zeroed();
        for c in others {
            libc::CPU_SET(c, &mut set);
        }
        if libc::sched_setaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &set) != 0 {
            return Err(format!("affinity: {}", std::io::Error::last_os_error()));
        }
    }
    Ok(())
}

/// CLOCK_MONOTONIC, ns.
#[inline]
pub fn now_ns() -> u64 {
    clock_ns(libc::CLOCK_MONOTONIC)
}

/// The wall clock (CLOCK_REALTIME), ns since 1970: for time stamps read on another host. Never
/// for periods (it steps when the clock is set).
pub fn unix_ns() -> u64 {
    clock_ns(libc::CLOCK_REALTIME)
}

#[inline]
fn clock_ns(clock: libc::clockid_t) -> u64 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: clock_gettime writes into ts; both clocks exist on every Linux.
    unsafe { libc::clock_gettime(clock, &mut ts) };
    ts.tv_sec as u64 * 1_000_000_000 + ts.tv_nsec as u64
}

/// Sleeps until CLOCK_MONOTONIC reaches `t_ns` (absolute: no drift from the time spent awake).
#[inline]
pub fn sleep_until_ns(t_ns: u64) {
    let ts = libc::timespec {
        tv_sec: (t_ns / 1_000_000_000) as libc::time_t,
        tv_nsec: (t_ns % 1_000_000_000) as libc::c_long,
    };
    // SAFETY: plain syscall; retried on EINTR.
    while unsafe {
        libc::clock_nanosleep(
            libc::CLOCK_MONOTONIC,
            libc::TIMER_ABSTIME,
            &ts,
            std::ptr::null_mut(),
        )
    } == libc::EINTR
    {}
}

/// A periodic loop on absolute deadlines: tick k's deadline is `t0 + k period + phase`.
#[derive(Debug, Clone)]
pub struct Periodic {
    t0_ns: u64,
    period_ns: u64,
    phase_ns: u64,
    k: u64,
    overruns: u64,
    last_wake_ns: u64,
}

/// One wake-up of a [`Periodic`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Wake {
    /// The tick to run now.
    pub k: u64,
    pub now_ns: u64,
    /// How late the wake-up was for tick k's deadline, ns.
    pub lateness_ns: u64,
    /// Time since the previous wake-up, ns (0 for the first).
    pub period_ns: u64,
    /// Whole periods skipped so far.
    pub overruns: u64,
}

impl Periodic {
    pub fn new(t0_ns: u64, period_ns: u64, phase_ns: u64) -> Self {
        Self {
            t0_ns,
            period_ns,
            phase_ns,
            k: 0,
            overruns: 0,
            last_wake_ns: 0,
        }
    }

    pub fn deadline_ns(&self, k: u64) -> u64 {
        self.t0_ns + k * self.period_ns + self.phase_ns
    }

    /// Sleeps to the next tick's deadline. A wake-up that comes a whole period or more late skips
    /// the missed ticks (counted as overruns) instead of running them in a burst, as ros2_control does.
    #[inline]
    pub fn wait(&mut self) -> Wake {
        let deadline = self.deadline_ns(self.k);
        sleep_until_ns(deadline);
        let now = now_ns();
        let late = now.saturating_sub(deadline);
        if late >= self.period_ns {
            let missed = late / self.period_ns;
            self.k += missed;
            self.overruns += missed;
        }
        let k = self.k;
        let wake = Wake {
            k,
            now_ns: now,
            lateness_ns: now.saturating_sub(self.deadline_ns(k)),
            period_ns: if self.last_wake_ns == 0 {
                0
            } else {
                now - self.last_wake_ns
            },
            overruns: self.overruns,
        };
        self.last_wake_ns = now;
        self.k += 1;
        wake
    }
}

/// Set by SIGINT, SIGTERM or SIGHUP (a closed terminal); the loop checks it at each tick boundary
/// (an atomic load, no syscall).
#[derive(Clone)]
pub struct StopFlag(Arc<AtomicBool>);

impl StopFlag {
    pub fn install() -> std::io::Result<Self> {
        let f = Arc::new(AtomicBool::new(false));
        signal_hook::flag::register(signal_hook::consts::SIGINT, f.clone())?;
        signal_hook::flag::register(signal_hook::consts::SIGTERM, f.clone())?;
        signal_hook::flag::register(signal_hook::consts::SIGHUP, f.clone())?;
        Ok(Self(f))
    }

    #[inline]
    pub fn is_set(&self) -> bool {
        self.0.load(Ordering::Relaxed)
    }
}

/// Asks the kernel to send SIGTERM to this process when its parent dies (the launcher), so that no
/// child outlives the group. Also checks that the parent is not already gone.
pub fn die_with_parent(expected_parent: Option<u32>) -> std::io::Result<()> {
    // SAFETY: plain syscall.
    if unsafe { libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGTERM, 0, 0, 0) } != 0 {
        return Err(std::io::Error::last_os_error());
    }
    if let Some(p) = expected_parent {
        // SAFETY: plain syscall.
        if unsafe { libc::getppid() } as u32 != p {
            return Err(std::io::Error::other("the launcher is already gone"));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn periodic_skips_missed_periods() {
        let t0 = now_ns();
        let mut p = Periodic::new(t0, 1_000_000, 0);
        let w0 = p.wait();
        assert_eq!(w0.k, 0);
        // Stall for 5.5 periods: the next wake skips the missed ticks and counts them.
        std::thread::sleep(std::time::Duration::from_micros(5_500));
        let w1 = p.wait();
        assert!(w1.k >= 5 && w1.overruns == w1.k - 1, "{w1:?}");
        assert!(w1.lateness_ns < 1_000_000);
        let w2 = p.wait();
        assert_eq!(w2.k, w1.k + 1);
        assert!(w2.now_ns >= p.deadline_ns(w2.k));
    }

    #[test]
    fn failures_are_reported_in_words() {
        let st = apply(&RtConfig {
            core: Some(9999),
            ..Default::default()
        });
        assert_eq!(st.flags & RtFlags::AFFINITY, 0);
        assert!(st.failures[0].contains("CPU 9999"), "{:?}", st.failures);
    }
}
