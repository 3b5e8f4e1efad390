//! The control service of `ahc ctl` (iceoryx2 request-response on `<prefix>/control`), on an
//! ordinary thread at SCHED_OTHER off the real-time core: everything that allocates or can fail
//! is here. It answers list and status from what the real-time thread shares (atomics), and for
//! a switch or a retune builds and admits the change, hands it to the real-time thread through
//! the wait-free mailbox, waits for the tick at which it took effect and replies.

use crate::{Ack, Change, ControlEnd, Shared};
use ahc_config::ProcessName;
use ahc_control::Law;
use ahc_heave::vessel::SheavePlan;
use ahc_ipc::{Group, Member};
use ahc_msg::{CtlOp, CtlRequest, CtlResponse, Requester, SheaveSlew};
use ahc_task::operate::OpCommand;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// Requests answered in any one second, at most.
const REQUESTS_PER_S: u32 = 100;
/// How long a change may take to be taken by the real-time thread before it is given up.
const ACK_TIMEOUT: Duration = Duration::from_secs(2);

/// What the control service knows: the bank (names, descriptions, a mirror of the controllers to
/// retune from), the controllers refused at load, and the admission a retune must pass (the
/// plant's envelope and the closed-loop check, ≈ 25 ms on this thread).
pub struct ControlService<C> {
    pub names: Vec<(String, String)>,
    pub refused: Vec<(String, String)>,
    pub mirror: Vec<C>,
    pub admission: ahc_task::check::Admission,
    /// The operator's limits (`ahc_task::operate`): a request past them is refused here.
    pub operating: ahc_task::operate::Operating,
    /// The sheave's schedule (`ahc ctl set sheave.*`); `None` when the heave is one signal.
    pub sheave: Option<SheavePlan>,
}

/// How far ahead of the controller's tick a sheave slew starts, ticks: past the most the feeder
/// can lead it (`LOCKSTEP_WINDOW` in lockstep, a stall of the controller in real time), so that
/// the feeder has not produced that tick yet and the truth and the heave the controller gets
/// move from the same tick in both modes.
pub const SHEAVE_LEAD_TICKS: u64 = ahc_ipc::LOCKSTEP_WINDOW + 136;

/// Why the control service stopped (it is logged: the group runs on without it).
#[derive(Debug, thiserror::Error)]
pub enum ServeError {
    #[error(transparent)]
    Ipc(#[from] ahc_ipc::IpcError),
    #[error("its server port: {0}")]
    Server(String),
}

/// Serves requests until `stop`; `ready` is called once the service can be found.
pub fn serve_control<C: Law>(
    prefix: &str,
    service: ControlService<C>,
    end: ControlEnd<C>,
    shared: &Shared,
    stop: &AtomicBool,
    ready: impl FnOnce(),
) -> Result<(), ServeError> {
    let group = Group::join(prefix, "rt-controller-control")?;
    // Opened before the feeder's connection check can pass: the group waits for it.
    let mut member = Member::new(&group, ProcessName::RtController);
    let sheave_out = member.publisher::<SheaveSlew>()?;
    let svc = group.control()?;
    let server = svc
        .server_builder()
        .create()
        .map_err(|e| ServeError::Server(format!("{e:?}")))?;
    ready();
    let mut s = Server {
        s: service,
        end,
        shared,
        next_id: 1,
        sheave_out,
    };
    let mut rate = RateLimit::new(REQUESTS_PER_S);
    while !stop.load(Ordering::Relaxed) {
        // Replaced controllers are dropped here, never on the real-time thread.
        while s.end.returned.pop().is_ok() {}
        while let Ok(Some(req)) = server.receive() {
            let replies = if rate.admit(Instant::now()) {
                s.respond(req.payload())
            } else {
                let why = format!("refused: more than {REQUESTS_PER_S} requests a second");
                vec![Reply::refused(s.tick(), why)]
            };
            for r in replies {
                let id = req.payload().id;
                let _ = req.send_copy(CtlResponse::new(id, r.accepted, r.last, r.tick, &r.text));
            }
        }
        std::thread::sleep(Duration::from_millis(2));
    }
    Ok(())
}

/// One reply: accepted, the last of its request's replies, the tick it speaks of, its text.
struct Reply {
    accepted: bool,
    last: bool,
    tick: u64,
    text: String,
}

impl Reply {
    fn done(tick: u64, text: impl Into<String>) -> Self {
        Self {
            accepted: true,
            last: true,
            tick,
            text: text.into(),
        }
    }

    fn refused(tick: u64, text: impl Into<String>) -> Self {
        Self {
            accepted: false,
            ..Self::done(tick, text)
        }
    }
}

/// The service's state between requests.
struct Server<'a, C> {
    s: ControlService<C>,
    end: ControlEnd<C>,
    shared: &'a Shared,
    next_id: u64,
    sheave_out: ahc_ipc::Pub<SheaveSlew>,
}

impl<C: Law> Server<'_, C> {
    fn tick(&self) -> u64 {
        self.shared.tick.load(Ordering::Relaxed)
    }

    fn active(&self) -> usize {
        self.shared.active.load(Ordering::Relaxed) as usize
    }

    /// The replies to one request.
    fn respond(&mut self, r: &CtlRequest) -> Vec<Reply> {
        let command = match CtlOp::from_u32(r.op) {
            Some(CtlOp::List) => return self.list(),
            Some(CtlOp::Status) => return vec![Reply::done(self.tick(), self.status())],
            Some(CtlOp::Switch) => return vec![self.change(r.arg(), None)],
            Some(CtlOp::Set) if r.arg().starts_with("sheave.") => {
                return vec![self.slew(r.arg(), r.value)];
            }
            Some(CtlOp::Set) => return vec![self.change(r.arg(), Some(r.value))],
            Some(CtlOp::Lower) => Some(OpCommand::Lower(r.value)),
            Some(CtlOp::Hoist) => Some(OpCommand::Hoist(r.value)),
            Some(CtlOp::Stop) => Some(OpCommand::Stop),
            Some(CtlOp::Engage) => Some(OpCommand::Engage),
            Some(CtlOp::Disengage) => Some(OpCommand::Disengage),
            Some(CtlOp::Goto) => match r.arg() {
                "" => Some(OpCommand::Goto(r.value, self.s.operating.speed_max_m_s)),
                v => v.parse().ok().map(|speed| OpCommand::Goto(r.value, speed)),
            },
            None => {
                let why = format!("unknown request op {}", r.op);
                return vec![Reply::refused(self.tick(), why)];
            }
        };
        match command {
            Some(c) => vec![self.operate(c)],
            None => vec![Reply::refused(
                self.tick(),
                format!("refused: goto's speed '{}' is not a number", r.arg()),
            )],
        }
    }

    /// An operator's request: checked against the limits here, handed to the real-time thread,
    /// and answered at the tick it took effect (or with why the task refused it: its safe state).
    fn operate(&mut self, c: OpCommand) -> Reply {
        if let Err(e) = self.s.operating.admit(c) {
            return Reply::refused(self.tick(), format!("refused: {e}"));
        }
        let id = self.next_id;
        self.next_id += 1;
        if self.end.operations.push((id, c)).is_err() {
            return Reply::refused(self.tick(), "refused: too many requests pending");
        }
        let t0 = Instant::now();
        while t0.elapsed() <= ACK_TIMEOUT {
            match self.end.operated.pop() {
                Ok((i, o)) if i == id => {
                    return match o.refused {
                        None => Reply::done(o.tick, format!("{c} from tick {}", o.tick)),
                        Some(e) => Reply::refused(o.tick, format!("refused: {e}")),
                    };
                }
                Ok(_) => {}
                Err(_) => std::thread::sleep(Duration::from_micros(200)),
            }
        }
        Reply::refused(
            self.tick(),
            "refused: the controller did not take the request within 2 s (is the run over?)",
        )
    }

    /// `sheave.<x|y|z>_m = value`: a slew planned from where the sheave's schedule leaves it,
    /// [`SHEAVE_LEAD_TICKS`] from now at the earliest, and sent to the feeder; answered with
    /// where it goes, from when and for how long.
    fn slew(&mut self, path: &str, value: f64) -> Reply {
        let now = self.tick();
        let Some(plan) = self.s.sheave.as_mut() else {
            let why = "refused: no sheave moves in this run (the heave is one signal, not a point on a vessel)";
            return Reply::refused(now, why);
        };
        let from = plan.end();
        let earliest_s = (now + SHEAVE_LEAD_TICKS) as f64 * ahc_task::TICK_S;
        let coord = path.trim_start_matches("sheave.");
        let now_s = now as f64 * ahc_task::TICK_S;
        let s = match plan.plan(coord, value, earliest_s, now_s) {
            Ok(s) => s,
            Err(e) => return Reply::refused(now, format!("refused: {e}")),
        };
        let id = self.next_id;
        self.next_id += 1;
        ahc_ipc::send(
            &self.sheave_out,
            SheaveSlew {
                id,
                at_s: s.at_s,
                duration_s: s.duration_s,
                to_m: [s.to.x_m, s.to.y_m, s.to.z_m],
                t_ns: ahc_rt::now_ns(),
            },
        );
        let at_tick = (s.at_s / ahc_task::TICK_S).ceil() as u64;
        let p = |q: ahc_heave::vessel::Point| format!("({:.2}, {:.2}, {:.2})", q.x_m, q.y_m, q.z_m);
        let text = format!(
            "sheave.{coord} = {value} m: the sheave slews from {} to {} m over {:.2} s from tick {at_tick}",
            p(from),
            p(s.to),
            s.duration_s
        );
        ahc_log::info!("{text}");
        Reply::done(at_tick, text)
    }

    /// Every controller of the bank (the active one marked), then those refused at load.
    fn list(&self) -> Vec<Reply> {
        let (names, refused, active, tick) =
            (&self.s.names, &self.s.refused, self.active(), self.tick());
        let mut out = Vec::with_capacity(names.len() + refused.len());
        for (i, ((name, desc), c)) in names.iter().zip(&self.s.mirror).enumerate() {
            let mark = if i == active { " (active)" } else { "" };
            out.push(Reply {
                last: i + 1 == names.len() && refused.is_empty(),
                ..Reply::done(
                    tick,
                    format!("{name}{mark}: {} — {desc}\n{}", c.kind(), c.describe()),
                )
            });
        }
        for (i, (name, why)) in refused.iter().enumerate() {
            out.push(Reply {
                last: i + 1 == refused.len(),
                ..Reply::done(tick, format!("{name} (not in the bank): {why}"))
            });
        }
        out
    }

    fn status(&self) -> String {
        let sh = self.shared;
        let n = sh.changes.load(Ordering::Relaxed);
        let last = if n == 0 {
            "none".to_string()
        } else {
            let from = sh.last_change_from.load(Ordering::Relaxed) as usize;
            format!(
                "tick {} from {} (valve bump {:.3e} A)",
                sh.last_change_tick.load(Ordering::Relaxed),
                self.s.names.get(from).map_or("?", |n| n.0.as_str()),
                f64::from_bits(sh.last_bump_bits.load(Ordering::Relaxed))
            )
        };
        let safe = if sh.safe_state.load(Ordering::Relaxed) {
            "yes"
        } else {
            "no"
        };
        format!(
            "active: {}\ntick: {}\noverruns: {}\nsafe state: {safe}\nchanges: {n}, last: {last}",
            self.s.names[self.active()].0,
            self.tick(),
            sh.overruns.load(Ordering::Relaxed),
        )
    }

    /// A switch to controller `arg` (`value` None), or the retune `arg` = NAME.loop.param to
    /// `value`: built, admitted, handed over, and answered at the tick it took effect.
    fn change(&mut self, arg: &str, value: Option<f64>) -> Reply {
        let name = match value {
            None => arg,
            Some(_) => arg.split_once('.').map_or(arg, |(n, _)| n),
        };
        let Some(target) = self.s.names.iter().position(|n| n.0 == name) else {
            let known: Vec<&str> = self.s.names.iter().map(|n| n.0.as_str()).collect();
            let why = format!(
                "unknown controller '{name}' (the bank: {})",
                known.join(", ")
            );
            return Reply::refused(self.tick(), why);
        };
        let replacement = match value {
            None if target == self.active() => {
                return Reply::refused(self.tick(), format!("'{name}' is already active"));
            }
            None => None,
            Some(v) => match self.retuned(target, name, arg, v) {
                Ok(c) => Some(c),
                Err(e) => return Reply::refused(self.tick(), format!("refused: {e}")),
            },
        };
        // What will run after the change: the switched-to controller, or the retuned one if
        // it is the active one (a retune of another is checked again when switched to).
        let runs = match &replacement {
            None => Some(&self.s.mirror[target]),
            Some(c) if target == self.active() => Some(c),
            Some(_) => None,
        };
        if let Some(c) = runs
            && let Err(e) = self.admitted_now(c)
        {
            return Reply::refused(self.tick(), format!("refused: {name}: {e}"));
        }
        let id = self.next_id;
        self.next_id += 1;
        let change = Box::new(Change {
            id,
            requester: Requester::Operator,
            target,
            replacement: replacement.clone(),
        });
        if self.end.changes.push(change).is_err() {
            return Reply::refused(self.tick(), "refused: too many changes pending");
        }
        match self.await_ack(id) {
            Some(a) if a.refused.is_none() => {
                if let Some(c) = replacement {
                    self.s.mirror[target] = c;
                }
                let what = match value {
                    None => format!("switched to {name}"),
                    Some(v) => format!("set {arg} = {v}"),
                };
                let text = format!("{what} at tick {} (valve bump {:.3e} A)", a.tick, a.bump_a);
                Reply::done(a.tick, text)
            }
            Some(a) => Reply::refused(a.tick, format!("refused: {}", a.refused.unwrap_or("?"))),
            None => Reply::refused(
                self.tick(),
                "refused: the controller did not take the change within 2 s (is the run over?)",
            ),
        }
    }

    /// `bank[target]` with `path` (of `arg` = NAME.path) set to `value`, admitted: the
    /// parameter's domain, the plant's envelope, the closed-loop check.
    fn retuned(&self, target: usize, name: &str, arg: &str, value: f64) -> Result<C, String> {
        let path = arg.split_once('.').map_or("", |(_, p)| p);
        let c = self.s.mirror[target]
            .retuned(path, value)
            .map_err(|e| format!("{name}.{e}"))?;
        self.s
            .admission
            .admit(&c)
            .map_err(|e| format!("{name}: {e}"))?;
        Ok(c)
    }

    /// The check of `c` from the winch's state as the real-time thread last sensed it (none
    /// before its first plant sample: the run starts from rest, where every law was checked).
    fn admitted_now(&self, c: &C) -> Result<(), ahc_task::check::NotAdmitted> {
        let Some((p, valve_a)) = self.shared.winch.load() else {
            return Ok(());
        };
        let now = ahc_task::check::Start::plant_in(self.s.admission.plant(), &p, valve_a);
        self.s.admission.admit_now(c, &now).map(|_| ())
    }

    /// The real-time thread's answer to change `id`, given at the tick boundary where it took
    /// it (at most [`ACK_TIMEOUT`]); answers to other changes are dropped.
    fn await_ack(&mut self, id: u64) -> Option<Ack> {
        let t0 = Instant::now();
        loop {
            if let Ok(a) = self.end.acks.pop()
                && a.id == id
            {
                return Some(a);
            }
            if t0.elapsed() > ACK_TIMEOUT {
                return None;
            }
            std::thread::sleep(Duration::from_micros(200));
        }
    }
}

/// At most `per_s` requests in any one-second window (a fixed window, restarted by the first
/// request after it ends): an operator types a few a second, a script in a loop is held off.
struct RateLimit {
    per_s: u32,
    window: Option<(Instant, u32)>,
}

impl RateLimit {
    fn new(per_s: u32) -> Self {
        Self {
            per_s,
            window: None,
        }
    }

    fn admit(&mut self, now: Instant) -> bool {
        match &mut self.window {
            Some((start, n)) if now.duration_since(*start) < Duration::from_secs(1) => {
                *n += 1;
                *n <= self.per_s
            }
            w => {
                *w = Some((now, 1));
                true
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn at_most_per_s_requests_in_a_second() {
        let mut r = RateLimit::new(3);
        let t0 = Instant::now();
        let admitted: Vec<bool> = (0..5)
            .map(|i| r.admit(t0 + Duration::from_millis(i)))
            .collect();
        assert_eq!(admitted, [true, true, true, false, false]);
        // The next second opens a new window.
        assert!(r.admit(t0 + Duration::from_millis(1001)));
    }
}
