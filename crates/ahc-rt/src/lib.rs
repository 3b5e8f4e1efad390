//! Real-time plumbing, Linux only: what a 1 kHz loop needs from the OS, and the clock it runs on.
//!
//! [`apply`] makes each setting and says which failed (no privilege, no such core, not a Linux-RT
//! kernel…) once, in words; the loop runs regardless and the flags go into telemetry.

pub mod doctor;

/// Which real-time settings took effect in a process ([`RtState::flags`], carried in telemetry).
pub struct RtFlags;

impl RtFlags {
    pub const AFFINITY: u32 = 1;
    pub const FIFO: u32 = 2;
    pub const MLOCKALL: u32 = 4;
    pub const DMA_LATENCY: u32 = 8;
    pub const TIMER_SLACK: u32 = 16;
    pub const POLL_IDLE: u32 = 32;

    /// Each setting by name (as a summary names it) and whether `flags` has it.
    pub fn named(flags: u32) -> [(&'static str, bool); 6] {
        [
            ("affinity", Self::AFFINITY),
            ("sched_fifo", Self::FIFO),
            ("mlockall", Self::MLOCKALL),
            ("dma_latency", Self::DMA_LATENCY),
            ("timer_slack", Self::TIMER_SLACK),
            ("poll_idle", Self::POLL_IDLE),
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
    /// Keep the pinned CPU out of its idle halt while the loop sleeps ([`PollIdle`]); needs
    /// `core`.
    pub poll_idle: bool,
}

/// What [`apply`] achieved. Keep it alive: dropping it releases the DMA-latency hold and stops
/// the idle spinner.
#[derive(Debug, Default)]
pub struct RtState {
    pub flags: u32,
    /// One line per setting that failed.
    pub failures: Vec<String>,
    _dma: Option<std::fs::File>,
    _poll: Option<PollIdle>,
}

/// Applies `cfg` to the calling thread and process, in this order: pinning, memory lock, timer
/// slack, DMA-latency hold, the idle spinner (it needs the pinning), SCHED_FIFO (last, so that
/// the spinner does not inherit it).
pub fn apply(cfg: &RtConfig) -> RtState {
    let mut st = RtState::default();
    if let Some(core) = cfg.core {
        st.note(RtFlags::AFFINITY, pin(core));
    }
    if cfg.lock_memory {
        st.note(RtFlags::MLOCKALL, lock_memory());
    }
    if let Some(ns) = cfg.timer_slack_ns {
        st.note(RtFlags::TIMER_SLACK, timer_slack(ns));
    }
    if cfg.dma_latency {
        match hold_dma_latency() {
            Ok(f) => {
                st.flags |= RtFlags::DMA_LATENCY;
                st._dma = Some(f);
            }
            Err(e) => st.failures.push(e),
        }
    }
    if cfg.poll_idle {
        match cfg.core.filter(|_| st.flags & RtFlags::AFFINITY != 0) {
            Some(core) => match PollIdle::start(core) {
                Ok(p) => {
                    st.flags |= RtFlags::POLL_IDLE;
                    st._poll = Some(p);
                }
                Err(e) => st.failures.push(format!("poll_idle on CPU {core}: {e}")),
            },
            None => st
                .failures
                .push("poll_idle needs the thread pinned (`core`)".into()),
        }
    }
    if let Some(prio) = cfg.fifo_priority {
        st.note(RtFlags::FIFO, fifo(prio));
    }
    st
}

impl RtState {
    /// Records one setting's outcome: its flag, or its failure in words.
    fn note(&mut self, flag: u32, r: Result<(), String>) {
        match r {
            Ok(()) => self.flags |= flag,
            Err(e) => self.failures.push(e),
        }
    }
}

fn pin(core: usize) -> Result<(), String> {
    // Not `core_affinity::get_core_ids()`: that is this thread's mask, and a process the
    // launcher started off the real-time core must still be able to pin to it.
    if core < cpus_online() && core_affinity::set_for_current(core_affinity::CoreId { id: core }) {
        Ok(())
    } else {
        Err(format!(
            "pinning to CPU {core} failed (not in this process's CPU set?)"
        ))
    }
}

fn lock_memory() -> Result<(), String> {
    // SAFETY: plain syscall.
    if unsafe { libc::mlockall(libc::MCL_CURRENT | libc::MCL_FUTURE) } == 0 {
        Ok(())
    } else {
        Err(format!(
            "mlockall failed: {} (needs CAP_IPC_LOCK or a memlock limit)",
            std::io::Error::last_os_error()
        ))
    }
}

fn timer_slack(ns: u64) -> Result<(), String> {
    // SAFETY: plain syscall.
    if unsafe { libc::prctl(libc::PR_SET_TIMERSLACK, ns as libc::c_ulong, 0, 0, 0) } == 0 {
        Ok(())
    } else {
        Err(format!(
            "timer slack {ns} ns: {}",
            std::io::Error::last_os_error()
        ))
    }
}

/// The hold lasts as long as the file stays open.
fn hold_dma_latency() -> Result<std::fs::File, String> {
    let mut f = std::fs::OpenOptions::new()
        .write(true)
        .open("/dev/cpu_dma_latency")
        .map_err(|e| format!("/dev/cpu_dma_latency: {e}"))?;
    f.write_all(&0i32.to_ne_bytes())
        .map_err(|e| format!("/dev/cpu_dma_latency: {e}"))?;
    Ok(f)
}

fn fifo(prio: u8) -> Result<(), String> {
    // thread-priority 3: only this call gives SCHED_FIFO; the other setters map the value to a
    // nice level and keep SCHED_OTHER.
    use thread_priority::*;
    ThreadPriorityValue::try_from(prio)
        .map_err(|e| format!("{e:?}"))
        .and_then(|v| {
            set_thread_priority_and_policy(
                thread_native_id(),
                ThreadPriority::Crossplatform(v),
                ThreadSchedulePolicy::Realtime(RealtimeThreadSchedulePolicy::Fifo),
            )
            .map_err(|e| format!("{e:?}"))
        })
        .map_err(|e| {
            format!("SCHED_FIFO priority {prio} refused: {e} (needs root or CAP_SYS_NICE)")
        })
}

/// A thread that keeps one CPU busy whenever nothing else wants it, so that the CPU never halts
/// while the real-time loop on it sleeps.
///
/// Why: on a virtual machine an idle CPU executes `HLT`, the hypervisor deschedules the vCPU, and
/// the timer that ends the loop's sleep must first bring the vCPU back. On this project's 2-vCPU
/// Firecracker VM that wake-up is most of the loop's lateness: a bare 1 kHz `clock_nanosleep`
/// loop at FIFO 80 on CPU 1 woke p99.9 91-254 µs late alone and 12-24 µs late with this spinner
/// on its CPU (five interleaved rounds of 8 s, 2026-12-18; BENCHMARKS.md). `/dev/cpu_dma_latency`
/// does not help there: it limits the guest's C-states, not the host's scheduling of a halted vCPU.
/// On bare metal it does what `idle=poll` does for one core: no exit latency from an idle state.
///
/// The cost: the CPU shows 100 % busy and draws the power of a busy core; on a core with an SMT
/// sibling the spinner takes issue slots from the sibling. The spinner is `SCHED_IDLE`, so any
/// other thread on the CPU, real-time or not, preempts it at once, and it spins on a plain load
/// (no `PAUSE`, which a hypervisor may take as a spinning lock and deschedule the vCPU for).
/// Dropping it stops and joins the thread.
#[derive(Debug)]
pub struct PollIdle {
    stop: Arc<AtomicBool>,
    /// Set by the spinner itself as its last act: the handshake that says it has left its loop
    /// (the kernel may list an exited thread in /proc for a while after it was joined).
    exited: Arc<AtomicBool>,
    thread: Option<std::thread::JoinHandle<()>>,
}

impl PollIdle {
    /// Starts the spinner pinned to `core`, at `SCHED_IDLE`. Fails (and starts nothing) if either
    /// setting is refused.
    pub fn start(core: usize) -> Result<Self, String> {
        let stop = Arc::new(AtomicBool::new(false));
        let exited = Arc::new(AtomicBool::new(false));
        let (flag, done) = (stop.clone(), exited.clone());
        let (tx, rx) = std::sync::mpsc::channel();
        let thread = std::thread::Builder::new()
            .name("ahc-poll-idle".into())
            .spawn(move || {
                let set = pin_and_idle(core);
                let ok = set.is_ok();
                let _ = tx.send(set);
                while ok && !flag.load(Ordering::Relaxed) {}
                done.store(true, Ordering::Release);
            })
            .map_err(|e| format!("spawn: {e}"))?;
        let set = rx.recv().unwrap_or_else(|_| Err("the thread died".into()));
        let p = Self {
            stop,
            exited,
            thread: Some(thread),
        };
        set.map(|()| p)
    }
}

impl PollIdle {
    /// The spinner's exit flag (set when it has left its loop), for a test to hold after drop.
    pub fn exit_flag(&self) -> Arc<AtomicBool> {
        self.exited.clone()
    }
}

impl Drop for PollIdle {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

/// Pins the calling thread to `core` and makes it `SCHED_IDLE`.
fn pin_and_idle(core: usize) -> Result<(), String> {
    if !core_affinity::set_for_current(core_affinity::CoreId { id: core }) {
        return Err("pinning refused".into());
    }
    let param = libc::sched_param { sched_priority: 0 };
    // SAFETY: plain syscall on the calling thread (pid 0).
    if unsafe { libc::sched_setscheduler(0, libc::SCHED_IDLE, &param) } != 0 {
        return Err(format!("SCHED_IDLE: {}", std::io::Error::last_os_error()));
    }
    Ok(())
}

/// Makes the calling thread an ordinary one, off the real-time core: SCHED_OTHER at nice 0, and
/// allowed on every CPU but `rt_core` (`None`: its affinity is left as it is). For the threads a
/// real-time process spawns for requests, receivers and reports, which would otherwise inherit its
/// SCHED_FIFO priority and its pinning, so that a flood of requests or datagrams, or a reporter's
/// wake-ups, could delay the 1 kHz loop. Says what failed, if anything.
///
/// Nice 0, not the lowest: these threads serve the operator (`ahc ctl`) and the unit (the MRU's
/// datagrams). thread-priority's `Crossplatform(0)` with SCHED_OTHER is nice 19, a weight of 15
/// against 1 024 for any ordinary process: beside two busy ones the control thread ran 41 ms in
/// 3 s and `ahc ctl` timed out, and the MRU's receiver read its datagrams in bursts.
pub fn demote_current_thread(rt_core: Option<usize>) -> Result<(), String> {
    let param = libc::sched_param { sched_priority: 0 };
    // SAFETY: plain syscall on the calling thread (pid 0).
    if unsafe { libc::sched_setscheduler(0, libc::SCHED_OTHER, &param) } != 0 {
        return Err(format!("SCHED_OTHER: {}", std::io::Error::last_os_error()));
    }
    // SAFETY: plain syscall; PRIO_PROCESS 0 is the calling thread on Linux (nice is per thread).
    // From FIFO the nice level is the one it had before (0); this only makes sure of it.
    if unsafe { libc::setpriority(libc::PRIO_PROCESS, 0, 0) } != 0 {
        return Err(format!("nice 0: {}", std::io::Error::last_os_error()));
    }
    match rt_core.and_then(|c| CpuSet::all_but(&[c])) {
        Some(set) => set.apply_to_current().map_err(|e| format!("affinity: {e}")),
        None => Ok(()),
    }
}

/// The CPUs this machine has online (not the calling thread's affinity mask, which is what
/// `std::thread::available_parallelism` counts: a process started off the real-time core
/// still runs on a machine with that core).
pub fn cpus_online() -> usize {
    // SAFETY: plain libc call.
    let n = unsafe { libc::sysconf(libc::_SC_NPROCESSORS_ONLN) };
    usize::try_from(n).unwrap_or(1).max(1)
}

/// A set of CPUs for a thread's affinity, built before it is needed so that applying it is one
/// system call (what may run between `fork` and `exec`).
#[derive(Clone, Copy)]
pub struct CpuSet(libc::cpu_set_t);

impl CpuSet {
    /// Every CPU of the machine ([`cpus_online`], numbered from 0) but `cores`; `None` if that
    /// leaves none. Not the calling thread's mask: a thread spawned by the pinned loop has only
    /// the loop's CPU in it, and would find nowhere else to go.
    pub fn all_but(cores: &[usize]) -> Option<Self> {
        // SAFETY: a zeroed cpu_set_t is a valid empty set; CPU_SET writes within it.
        let mut set: libc::cpu_set_t = unsafe { std::mem::zeroed() };
        let mut any = false;
        for c in (0..cpus_online()).filter(|c| !cores.contains(c)) {
            // SAFETY: as above.
            unsafe { libc::CPU_SET(c, &mut set) };
            any = true;
        }
        any.then_some(Self(set))
    }

    /// Whether `cpu` is in the set.
    pub fn contains(&self, cpu: usize) -> bool {
        // SAFETY: CPU_ISSET reads within the set (it checks the index against the set's size).
        unsafe { libc::CPU_ISSET(cpu, &self.0) }
    }

    /// Restricts the calling thread (and what it spawns or forks from now on) to this set.
    /// Async-signal-safe: one system call, no allocation.
    pub fn apply_to_current(&self) -> std::io::Result<()> {
        // SAFETY: plain syscall on the calling thread (pid 0) with a valid set.
        if unsafe { libc::sched_setaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &self.0) }
            == 0
        {
            Ok(())
        } else {
            Err(std::io::Error::last_os_error())
        }
    }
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
        // (Tick 0 is due at once; a host that delays this thread makes even the first wake skip.)
        let w0 = p.wait();
        assert_eq!(w0.overruns, w0.k, "{w0:?}");
        // Stall for 5.5 periods: the next wake skips the missed ticks and counts them (two ticks
        // run so far, whatever the host did: every other one up to w1.k skipped).
        std::thread::sleep(std::time::Duration::from_micros(5_500));
        let w1 = p.wait();
        assert!(w1.k >= w0.k + 5 && w1.overruns == w1.k - 1, "{w1:?}");
        // Lateness is measured against the tick run, so under a period whatever the stall.
        assert!(w1.lateness_ns < 1_000_000);
        // The next wake is the next tick, unless the host delayed this thread by whole periods
        // again: then exactly as many more are skipped as the clock the test reads says.
        let next_deadline = p.deadline_ns(w1.k + 1);
        let w2 = p.wait();
        let late_periods = (w2.now_ns - next_deadline) / 1_000_000;
        assert_eq!(w2.k, w1.k + 1 + late_periods, "{w2:?}");
        assert_eq!(w2.overruns, w1.overruns + late_periods, "{w2:?}");
        assert!(w2.now_ns >= p.deadline_ns(w2.k));
    }

    /// A demoted thread is an ordinary one at nice 0: not nice 19, where any busy process starves
    /// it (the control service and the MRU's receiver run so).
    #[test]
    fn a_demoted_thread_is_ordinary_at_nice_0() {
        let got = std::thread::spawn(|| {
            demote_current_thread(None).map(|()| {
                // SAFETY: plain syscalls on the calling thread.
                unsafe {
                    (
                        libc::sched_getscheduler(0),
                        libc::getpriority(libc::PRIO_PROCESS, 0),
                    )
                }
            })
        })
        .join()
        .expect("the thread ran");
        assert_eq!(got, Ok((libc::SCHED_OTHER, 0)));
    }

    /// The spinner's threads in this process, as (policy, allowed CPUs) from /proc.
    fn poll_threads() -> Vec<(u32, String)> {
        let mut found = Vec::new();
        for task in std::fs::read_dir("/proc/self/task").into_iter().flatten() {
            let dir = task.expect("task entry").path();
            let comm = std::fs::read_to_string(dir.join("comm")).unwrap_or_default();
            if comm.trim() != "ahc-poll-idle" {
                continue;
            }
            let stat = std::fs::read_to_string(dir.join("stat")).unwrap_or_default();
            // Fields after the parenthesised name; the policy is field 41 of stat(5).
            let rest = stat.rsplit_once(')').map_or("", |(_, r)| r);
            let policy = rest.split_whitespace().nth(38).and_then(|p| p.parse().ok());
            let status = std::fs::read_to_string(dir.join("status")).unwrap_or_default();
            let cpus = status
                .lines()
                .find_map(|l| l.strip_prefix("Cpus_allowed_list:"))
                .map(|c| c.trim().to_string());
            if let (Some(policy), Some(cpus)) = (policy, cpus) {
                found.push((policy, cpus));
            }
        }
        found
    }

    #[test]
    fn poll_idle_spins_at_idle_priority_on_the_pinned_cpu_until_dropped() {
        let st = std::thread::spawn(|| {
            apply(&RtConfig {
                core: Some(0),
                poll_idle: true,
                ..Default::default()
            })
        })
        .join()
        .expect("apply thread");
        assert_ne!(st.flags & RtFlags::POLL_IDLE, 0, "{:?}", st.failures);
        assert_eq!(poll_threads(), vec![(libc::SCHED_IDLE as u32, "0".into())]);
        let exited = st._poll.as_ref().expect("the spinner").exit_flag();
        assert!(!exited.load(Ordering::Acquire));
        drop(st);
        // The spinner's own handshake, not /proc: an exited, joined thread can stay listed there
        // until the kernel reaps it.
        assert!(
            exited.load(Ordering::Acquire),
            "dropping the state stops and joins the spinner"
        );
        let unpinned = apply(&RtConfig {
            poll_idle: true,
            ..Default::default()
        });
        assert_eq!(unpinned.flags & RtFlags::POLL_IDLE, 0);
        assert!(
            unpinned.failures[0].contains("core"),
            "{:?}",
            unpinned.failures
        );
    }

    /// The launcher starts the group off the controller's core; rt-controller must still pin its
    /// loop (and its spinner) there. `apply` used to check the core against the thread's mask.
    #[test]
    fn a_thread_started_off_the_core_can_still_pin_to_it() {
        if cpus_online() < 2 {
            return;
        }
        let off = CpuSet::all_but(&[1]).expect("CPU 0 is left");
        assert!(off.contains(0) && !off.contains(1));
        let n = cpus_online();
        assert_eq!(CpuSet::all_but(&[0, 1]).is_some(), n > 2);
        let (flags, failures, pinned) = std::thread::spawn(move || {
            off.apply_to_current().expect("affinity");
            let st = apply(&RtConfig {
                core: Some(1),
                ..Default::default()
            });
            let pinned = core_affinity::get_core_ids()
                .map(|ids| ids.iter().map(|c| c.id).collect::<Vec<_>>());
            (st.flags, st.failures, pinned)
        })
        .join()
        .expect("thread");
        assert_ne!(flags & RtFlags::AFFINITY, 0, "{failures:?}");
        assert_eq!(pinned, Some(vec![1]));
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
