//! Liveness: a process that publishes nothing for the heartbeat timeout is hung.

use crate::procs::Proc;
use ahc_config::ProcessName;

/// Liveness of the four processes through iceoryx2: each publishes on its topic at least every
/// 10 ms while it runs (heave, plant, telemetry: every tick; the monitor's progress: every drain).
/// One that publishes nothing for `heartbeat_timeout_s` is hung (stopped by a signal, stuck in a
/// loop or a lock), which its exit status would never show. The peers' own stale-sample checks
/// bring the safe state within 3 ticks; this tells the operator which process and stops the group.
pub struct Heartbeat {
    _group: ahc_ipc::Group,
    heave: ahc_ipc::Sub<ahc_msg::HeaveSample>,
    plant: ahc_ipc::Sub<ahc_msg::PlantSample>,
    telemetry: ahc_ipc::Sub<ahc_msg::Telemetry>,
    progress: ahc_ipc::Sub<ahc_msg::Progress>,
    /// Per process (in [`ProcessName::ALL`] order): last time something came, ns; its newest seq.
    seen: [(u64, u64); 4],
    timeout_ns: u64,
    ticks: u64,
}

impl Heartbeat {
    pub fn new(
        prefix: &str,
        t0: u64,
        timeout_s: f64,
        ticks: u64,
    ) -> Result<Self, ahc_ipc::IpcError> {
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
    pub fn grace(&mut self, name: ProcessName, until_ns: u64) {
        let seen = &mut self.seen[name.index()];
        seen.0 = seen.0.max(until_ns);
    }

    /// The newest sequence number `name` published since the last look, on the topic the
    /// topology declares it the publisher of (`None`: nothing new, or no watched topic is its).
    fn newest(&self, name: ProcessName) -> Option<u64> {
        fn on<T: ahc_ipc::Topic>(
            s: &ahc_ipc::Sub<T>,
            name: ProcessName,
            seq: fn(&T) -> u64,
        ) -> Option<Option<u64>> {
            (T::PUBLISHER == name).then(|| ahc_ipc::latest(s).map(|x| seq(&x)))
        }
        on(&self.heave, name, |h| h.seq)
            .or_else(|| on(&self.plant, name, |p| p.seq))
            .or_else(|| on(&self.telemetry, name, |t| t.seq))
            .or_else(|| on(&self.progress, name, |p| p.seq))
            .flatten()
    }

    /// The first process found hung, and how. `procs` in [`ProcessName::ALL`] order.
    pub fn check(&mut self, procs: &[Proc]) -> Option<(ProcessName, String)> {
        let now = ahc_rt::now_ns();
        for name in ProcessName::ALL {
            let (i, n) = (name.index(), self.newest(name));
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
                        "Z" => "dead but not all its threads exited".into(),
                        "R" => "running but not publishing".into(),
                        other => format!("state {other}"),
                    })
                    .unwrap_or_else(|| "state unknown".into());
                return Some((
                    name,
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
/// sleep) or dying (a zombie whose threads have not all exited) may stay silent before it counts
/// as hung, ns. Its peers ride through or take their safe state meanwhile, as for any silent peer.
const GRACE_NS: u64 = 10_000_000_000;

/// Whether a process silent since `t` (ns) is hung at `now`, given its state letter. Waiting on
/// the disk is not being hung: an hour's soak lost the whole group to a 0.5 s disk stall of the
/// monitor writing its record (and the record is not safety). Nor is dying: rt-controller killed
/// beside two busy processes stayed a zombie for over 0.5 s (its idle-priority spinner had to run
/// to exit), was called hung and its SIGKILL went unreported; its exit status, read once it has
/// exited, says how it ended.
fn is_hung(now: u64, t: u64, timeout_ns: u64, state: Option<&str>) -> bool {
    let grace = match state {
        Some("D" | "Z") => GRACE_NS,
        _ => 0,
    };
    now > t + timeout_ns + grace
}

/// The state letter of process `pid` (`/proc/<pid>/stat`: R, S, D, T, …).
fn proc_state(pid: u32) -> Option<String> {
    let s = std::fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
    let (_, rest) = s.rsplit_once(')')?;
    rest.split_whitespace().next().map(str::to_string)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_process_waiting_on_the_disk_or_dying_gets_longer_before_it_counts_as_hung() {
        let (t, timeout) = (1_000_000_000, 500_000_000);
        let after = |s: f64| t + (s * 1e9) as u64;
        assert!(!is_hung(after(0.4), t, timeout, Some("S")));
        assert!(is_hung(after(0.6), t, timeout, Some("S")));
        assert!(is_hung(after(0.6), t, timeout, Some("T")));
        assert!(is_hung(after(0.6), t, timeout, None));
        assert!(!is_hung(after(0.6), t, timeout, Some("D")));
        assert!(!is_hung(after(10.4), t, timeout, Some("D")));
        assert!(is_hung(after(10.6), t, timeout, Some("D")));
        assert!(!is_hung(after(10.4), t, timeout, Some("Z")));
        assert!(is_hung(after(10.6), t, timeout, Some("Z")));
    }

    /// Each process is watched on exactly one of the topics the heartbeat subscribes to.
    #[test]
    fn every_process_publishes_one_watched_topic() {
        use ahc_ipc::Topic;
        let watched = [
            ahc_msg::HeaveSample::PUBLISHER,
            ahc_msg::PlantSample::PUBLISHER,
            ahc_msg::Telemetry::PUBLISHER,
            ahc_msg::Progress::PUBLISHER,
        ];
        for p in ProcessName::ALL {
            assert_eq!(watched.iter().filter(|w| **w == p).count(), 1, "{p}");
        }
    }
}
